"""The viewport path (ViewportSession) with a simulated region: same pipeline as the final
render, so the same view gives the same image; unchanged meshes are not re-extracted."""
from __future__ import annotations

import math
from types import SimpleNamespace

import bpy
import numpy as np
from mathutils import Matrix


def _scene(hdri):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.0, -5.0, 0.5), (math.radians(85), 0.0, 0.0)
    scene.camera = cam
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, location=(-1.1, 0, 0))
    bpy.ops.mesh.primitive_monkey_add(location=(1.1, 0, 0))
    scene.render.engine = "HDRIBL"
    scene.render.resolution_x, scene.render.resolution_y = 96, 64
    scene.render.resolution_percentage = 100
    scene.world = bpy.data.worlds.new("World")
    scene.world.hdribl.probe = hdri
    scene.world.hdribl.cube_size = 128
    s = scene.hdribl
    s.exposure_mode, s.exposure, s.tonemap = "MANUAL", 0.5, "REINHARD_RGB"
    s.use_bloom = s.use_vignette = False
    return scene


def _viewport(region, w, h):
    from hdribl_addon.engine import ViewportSession
    from hdribl_addon.gpu import shader_lib as sl

    depsgraph = bpy.context.evaluated_depsgraph_get()
    session = ViewportSession()
    tex, _ = session.draw(depsgraph, region, w, h, now=0.0)
    first = sl.read_texture(tex)
    n0 = session.bridge.extractions
    session.draw(depsgraph, region, w, h, now=0.1)  # nothing changed: no re-extraction
    n1 = session.bridge.extractions
    monkey = bpy.data.objects["Suzanne"]
    session.update(SimpleNamespace(updates=[SimpleNamespace(id=monkey, is_updated_geometry=True)]))
    session.draw(depsgraph, region, w, h, now=0.2)
    return first, n0, n1, session.bridge.extractions


def test_viewport_matches_final_render(addon, gpu_run, bundled_hdris):
    from hdribl_addon import frames
    from hdribl_addon import scene as bridge

    scene = _scene(bundled_hdris[0])
    frames.capture_images(True)
    bpy.ops.render.render()
    final = frames.of_scene(scene).last.display
    cam = bridge.render_camera(bpy.context.evaluated_depsgraph_get(), 96, 64)
    region = SimpleNamespace(view_matrix=Matrix(cam.view.tolist()), window_matrix=Matrix(cam.projection.tolist()))
    view, n0, n1, n2 = gpu_run(_viewport, region, 96, 64)
    assert scene.render.engine == "HDRIBL"
    assert np.abs(view - final).max() < 1e-6
    assert n0 == 2 and n1 == 2 and n2 == 3  # only the tagged object was read again


def test_viewport_pixel_size(addon):
    from hdribl_addon.engine import viewport_pixel_size

    scene = bpy.context.scene
    scene.render.preview_pixel_size = "AUTO"
    assert viewport_pixel_size(scene, 1.0) == 1 and viewport_pixel_size(scene, 2.0) == 2
    scene.render.preview_pixel_size = "4"
    assert viewport_pixel_size(scene, 2.0) == 4
