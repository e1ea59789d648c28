"""The viewport path (ViewportSession) with a simulated region: same pipeline as the final
render, so the same view gives the same image; unchanged meshes are not re-extracted."""
from __future__ import annotations

from types import SimpleNamespace

import bpy
import numpy as np
from mathutils import Matrix

from helpers import sphere_and_monkey_scene


def _scene(hdri):
    scene = sphere_and_monkey_scene(hdri, 96, 64, 128)
    s = scene.hdribl
    # AA off: the hand-written matrices below differ from render_camera's by float rounding, and
    # with AA that flips whole sub-samples at edges (viewport vs final with AA: tests/test_aa.py)
    s.aa_mode = "NONE"
    # the full look: automatic exposure (percentile key), bloom, vignette, Reinhard
    s.exposure_mode, s.exposure, s.tonemap = "AUTO", 0.5, "REINHARD_RGB"
    s.use_bloom = s.use_vignette = True
    s.bloom_threshold = 0.5  # low enough that the bloom is a visible part of the frame
    return scene


def _view_matrix(cam):
    """World -> camera: the inverse of the camera object's matrix_world (no scale here)."""
    return cam.matrix_world.inverted()


def _perspective(cam, w, h):
    """OpenGL projection of a Blender camera, written out: horizontal sensor fit when w >= h,
    focal length f over the half sensor width gives the x scale, y scaled by the aspect."""
    d = cam.data
    assert d.type == "PERSP" and d.sensor_fit == "AUTO" and d.shift_x == d.shift_y == 0.0 and w >= h
    sx = 2.0 * d.lens / d.sensor_width
    sy = sx * w / h
    n, f = d.clip_start, d.clip_end
    return Matrix(((sx, 0.0, 0.0, 0.0), (0.0, sy, 0.0, 0.0),
                   (0.0, 0.0, (f + n) / (n - f), 2.0 * f * n / (n - f)), (0.0, 0.0, -1.0, 0.0)))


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
    stats = frames.of_scene(scene).last.stats
    assert stats["post"]["bloom_energy"] > 0 and stats["post"]["exposure"] != 2.0 ** 0.5
    # the region's matrices written by hand from the camera object, not by render_camera
    region = SimpleNamespace(view_matrix=_view_matrix(scene.camera), window_matrix=_perspective(scene.camera, 96, 64))
    view, n0, n1, n2 = gpu_run(_viewport, region, 96, 64)
    assert scene.render.engine == "HDRIBL"
    # they differ from render_camera's by float rounding (1.2e-7 in one projection entry), which
    # moves a few interpolated values: measured max 1.35e-5, median 0; bound 5e-5 = 3.7x
    assert np.abs(view - final).max() < 5e-5, np.abs(view - final).max()
    # with render_camera's own matrices the viewport is the final render bit for bit (measured 0)
    cam = bridge.render_camera(bpy.context.evaluated_depsgraph_get(), 96, 64)
    same = SimpleNamespace(view_matrix=Matrix(cam.view.tolist()), window_matrix=Matrix(cam.projection.tolist()))
    assert np.abs(gpu_run(_viewport, same, 96, 64)[0] - final).max() < 1e-6
    assert n0 == 2 and n1 == 2 and n2 == 3  # only the tagged object was read again


def test_viewport_pixel_size(addon):
    from hdribl_addon.engine import viewport_pixel_size

    scene = bpy.context.scene
    scene.render.preview_pixel_size = "AUTO"
    assert viewport_pixel_size(scene, 1.0) == 1 and viewport_pixel_size(scene, 2.0) == 2
    scene.render.preview_pixel_size = "4"
    assert viewport_pixel_size(scene, 2.0) == 4
