"""Sphere light probes on the GPU (issue 28, item 3): a scene whose probe reaches nothing renders
bit for bit as without it, the influence ends where Blender says (the GPU's blend weight against
core/light_probe.py's distances), and a capture runs only when something it sees changed."""
from __future__ import annotations

import bpy
import numpy as np
import pytest

import scenes.cycles_reference as cr
import scenes.light_probe_room as room

W = H = 48


def _render(scene):
    from hdribl_addon import frames
    from test_materials_cycles import _hdribl_render_plain

    img = _hdribl_render_plain(scene)
    return img, frames.of_scene(scene).last.stats["light_probes"]


def _floor_scene():
    """A 10 x 10 diffuse floor at z = -1 under the city probe, seen from above; a sphere probe
    (ELIPSOID, influence 2, falloff 0.5) half a metre over it."""
    scene = cr.make_sphere_world_scene(cr.bundled_hdri("city.exr"), "DIFFUSE", W, H, name="hdribl_lp_floor")
    sphere, = [o for o in scene.objects if o.type == "MESH"]
    bpy.data.objects.remove(sphere)
    me = bpy.data.meshes.new("lp_floor")
    me.from_pydata([(-5, -5, -1), (5, -5, -1), (5, 5, -1), (-5, 5, -1)], [], [(0, 1, 2, 3)])
    me.materials.append(cr._sphere_material("DIFFUSE"))
    scene.collection.objects.link(bpy.data.objects.new("Floor", me))
    scene.camera.location = (0.0, 0.0, 5.0)
    scene.camera.rotation_euler = (0.0, 0.0, 0.0)  # straight down
    return scene


def _floor_points(scene):
    """World point on the floor of every pixel (rows bottom-up), fp64 camera rays."""
    sx = cr.SENSOR_MM
    x = ((np.arange(W) + 0.5) / W - 0.5) * sx
    xx, yy = np.meshgrid(x, x)
    m = np.array(scene.camera.matrix_basis, np.float64)
    d = np.stack([xx, yy, np.full_like(xx, -cr.FOCAL_MM)], -1) @ m[:3, :3].T
    o = m[:3, 3]
    t = (-1.0 - o[2]) / d[..., 2]
    return o + t[..., None] * d


def test_probe_that_reaches_nothing_changes_nothing(addon):
    """A probe far from every surface: the frame is the one without it, bit for bit (and so
    is the one with light probes off: both draw the plain variants)."""
    scene = room.make_room_scene("MIRROR", W, H, probe=False, name="hdribl_lp_none")
    plain, _ = _render(scene)
    ob = room.add_probe(scene)
    ob.location = (50.0, 0.0, 0.0)  # its influence (2) reaches no object
    far, stats = _render(scene)
    assert stats["readers"] == 0
    assert np.array_equal(plain, far)
    scene.hdribl.use_light_probes = False
    ob.location = (0.0, 0.0, 0.0)
    off, stats = _render(scene)
    assert stats["active"] == [] and np.array_equal(plain, off)


def test_influence_ends_where_blender_says(addon):
    scene = _floor_scene()
    scene.hdribl.light_probe_resolution = "64"
    off, _ = _render(scene)
    data = bpy.data.lightprobes.new("FloorProbe", "SPHERE")
    data.influence_type, data.influence_distance, data.falloff = "ELIPSOID", 2.0, 0.5
    data.clip_start, data.clip_end = 0.1, 20.0
    probe = bpy.data.objects.new("FloorProbe", data)
    probe.location = (0.0, 0.0, -0.5)  # half a metre above the floor
    scene.collection.objects.link(probe)
    on, stats = _render(scene)
    assert stats["readers"] == 1
    r = np.linalg.norm(_floor_points(scene) - (0.0, 0.0, -0.5), axis=-1)  # distance from the probe
    diff = np.abs(on[..., :3] - off[..., :3]).sum(-1)
    px = 6.0 * cr.SENSOR_MM / cr.FOCAL_MM / W  # a pixel's size on the floor (6 m away): 0.09 m
    outside = r > 2.0 + px
    assert outside.sum() > 300 and np.array_equal(on[outside], off[outside])
    inside = r < 1.0 - px  # weight 1: the local probe alone
    assert inside.sum() > 100
    rel = diff[inside] / off[inside, :3].sum(-1)
    assert rel.min() > 0.05  # the captured floor and sky light it, not the world's ground (measured min 0.21)
    # between: the weight falls linearly from 1 at r = 1 to 0 at r = 2 (fp64 influence_weight)
    band = (r > 1.0 + px) & (r < 2.0 - px)
    w_gpu = diff[band] / np.median(diff[inside])
    w_ref = np.clip((1.0 - r[band] / 2.0) / 0.5, 0.0, 1.0)
    # (the floor's irradiance from the capture is the same at every point: the GPU's blend weight
    # is read off directly; measured median 1.4e-7 over 936 pixels, bound 1e-3)
    assert np.median(np.abs(w_gpu - w_ref)) < 1e-3


def test_capture_only_on_change(addon):
    scene = room.make_room_scene("MIRROR", 16, 16, name="hdribl_lp_count")
    scene.hdribl.light_probe_resolution = "64"
    far = bpy.data.objects.new("FarBox", bpy.data.meshes.new("far"))
    far.data.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    far.location = (40.0, 0.0, 0.0)  # beyond the probe's clip_end (10)
    scene.collection.objects.link(far)

    def captures():
        return _render(scene)[1]["captures"]

    n0 = captures()
    assert captures() == n0  # nothing changed: the kept capture
    far.location = (45.0, 0.0, 0.0)
    assert captures() == n0  # out of range: still kept
    wall = next(o for o in scene.objects if o.name.startswith("Wall+X"))  # names repeat across scenes
    wall.location = (0.01, 0.0, 0.0)
    n1 = captures()
    assert n1 == n0 + 1  # something it sees moved
    scene.hdribl.light_probe_auto_update = False
    wall.location = (0.0, 0.0, 0.0)
    assert captures() == n1  # baked: kept until Bake
    with bpy.context.temp_override(scene=scene):
        bpy.ops.hdribl.light_probes_bake()
    assert captures() == n1 + 1
    with bpy.context.temp_override(scene=scene):
        bpy.ops.hdribl.light_probes_delete()
    img, stats = _render(scene)
    assert stats["active"] == [] and stats["captures"] == n1 + 1  # deleted: the world probe only


def test_bridge_reads_blender_probe_settings(addon):
    """Light Probe > Sphere settings as Blender names them (the same on 4.5, 5.0 and 5.3), custom
    parallax included; a plane probe is named in the render warning, a sphere probe is not."""
    from hdribl_addon.bridge import sync
    from hdribl_addon.bridge.light_probes import local_probe

    scene = room.make_room_scene("MIRROR", 16, 16, probe=False, name="hdribl_lp_bridge")
    ob = room.add_probe(scene, "ELIPSOID", 0.3)
    ob.location = (0.5, 0.0, 0.25)
    data = ob.data
    data.use_custom_parallax, data.parallax_type, data.parallax_distance = True, "BOX", 3.5
    data.clip_start, data.clip_end = 0.2, 7.0
    lp = local_probe(ob, np.array(ob.matrix_basis))
    assert (lp.influence_type, lp.influence_distance, lp.falloff) == ("ELIPSOID", 2.0, pytest.approx(0.3))
    assert (lp.parallax_type, lp.parallax_distance) == ("BOX", 3.5)
    assert (lp.clip_start, lp.clip_end) == (pytest.approx(0.2), 7.0)
    assert np.allclose(lp.position, (0.5, 0.0, 0.25))
    data.use_custom_parallax = False
    assert local_probe(ob, np.array(ob.matrix_basis)).parallax_type == "ELIPSOID"
    assert not any("probe" in w for w in sync.render_warnings(scene))
    data.visibility_collection = bpy.data.collections.new("lp_vis")
    assert any("visibility collection" in w and repr(ob.name) in w for w in sync.render_warnings(scene))
    data.visibility_collection = None
    plane = bpy.data.objects.new("PlaneProbe", bpy.data.lightprobes.new("PlaneProbe", "PLANE"))
    scene.collection.objects.link(plane)
    assert any("'PlaneProbe'" in w and "sphere probes" in w for w in sync.render_warnings(scene))


def _viewport_draws(region, w, h):
    from hdribl_addon.engine import ViewportSession
    from hdribl_addon.gpu import shader_lib as sl

    depsgraph = bpy.context.evaluated_depsgraph_get()
    session = ViewportSession()
    tex, _ = session.draw(depsgraph, region, w, h, now=0.0)
    first = sl.read_texture(tex)
    n0 = session.pipeline.light_probes.captures
    session.draw(depsgraph, region, w, h, now=0.1)
    return first, n0, session.pipeline.light_probes.captures


def test_viewport_reads_the_probe_as_the_final_render(addon, gpu_run):
    """The viewport (a simulated region with the render camera's matrices) captures once, draws
    the final render's image (AA off: one sample each), and captures nothing more on a redraw."""
    from types import SimpleNamespace

    from mathutils import Matrix

    from hdribl_addon import bridge, frames

    scene = room.make_room_scene("MIRROR", W, H, name="hdribl_lp_viewport")
    if bpy.context.window is not None:
        bpy.context.window.scene = scene
    scene.render.engine = "HDRIBL"
    s = scene.hdribl
    s.aa_mode, s.exposure_mode, s.exposure, s.tonemap = "NONE", "MANUAL", 0.0, "NONE"
    s.use_bloom = s.use_vignette = False
    frames.capture_images(True)
    bpy.ops.render.render()
    final = frames.of_scene(scene).last.display
    cam = bridge.render_camera(bpy.context.evaluated_depsgraph_get(), W, H)
    region = SimpleNamespace(view_matrix=Matrix(cam.view.tolist()), window_matrix=Matrix(cam.projection.tolist()))
    view, n0, n1 = gpu_run(_viewport_draws, region, W, H)
    assert n0 == 1 and n1 == 1
    assert np.abs(view - final).max() < 1e-6  # measured 0


def test_identical_capture_reads_its_levels_from_the_disk_cache(addon):
    """A capture is keyed by its content: Bake of an unchanged scene captures again and reads
    the GGX levels the first capture built from the probe disk cache (core/probe_store.py)."""
    scene = room.make_room_scene("GLOSSY", 16, 16, name="hdribl_lp_disk")
    scene.hdribl.light_probe_resolution = "64"
    _img, first = _render(scene)
    name, = first["active"]
    with bpy.context.temp_override(scene=scene):
        bpy.ops.hdribl.light_probes_bake()
    _img, again = _render(scene)
    assert again["captures"] == first["captures"] + 1
    assert again["glossy_cached"][name] >= 2  # the two levels around 0.15, from disk


def test_viewport_accumulation_restarts_when_a_probe_changes():
    """The viewport's accumulation key (gpu/scene_aa.py) holds the frame's sphere probes: a
    moved probe, another influence or a Bake restarts the jittered mean."""
    from dataclasses import replace

    from hdribl_addon.core import light_probe as core_lp
    from hdribl_addon.core.post_settings import PostSettings
    from hdribl_addon.core.scene_data import CameraData, FrameData, ProbeRequest, look_at_view, perspective_matrix
    from hdribl_addon.gpu.scene_aa import accumulation_key

    cam = CameraData(view=look_at_view((0, -4, 0), (0, 0, 0)), projection=perspective_matrix(0.7, 1.0, 0.1, 100.0),
                     width=8, height=8)
    frame = FrameData(camera=cam, probe=ProbeRequest("x.exr"), post=PostSettings())
    probe = core_lp.LocalProbe(name="p", matrix=tuple(np.eye(4).ravel()))
    with_probe = replace(frame, light_probes=core_lp.LightProbeSettings(probes=(probe,)))
    keys = {accumulation_key(f, f.aa) for f in (frame, with_probe,
                                                 replace(with_probe, light_probes=replace(with_probe.light_probes, bake_token=2)),
                                                 replace(with_probe, light_probes=core_lp.LightProbeSettings(
                                                     probes=(replace(probe, influence_distance=3.0),))))}
    assert len(keys) == 4
    assert accumulation_key(with_probe, with_probe.aa) == accumulation_key(replace(with_probe), with_probe.aa)
