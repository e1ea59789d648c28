"""The viewport as a look-development tool: the operators (bake / keyframe exposure, fix colour
management, open a probe) with their reports and undo, the probe gallery (tone-mapped
thumbnails cached on disk, recent files, previews freed on unregister) and the exposure HUD
(its content from the frame's statistics; drawn over the viewport, never into the frame).

Undo is exercised for real: ``bpy.ops.ed.undo_push`` / ``bpy.ops.ed.undo`` work in background
mode on 4.5, 5.0 and 5.3 (global memfile undo: Python references to the scene are stale after an
undo, so each test fetches ``bpy.context.scene`` again). A Python call ``bpy.ops.x.y()`` pushes
no undo step of its own; the tests call the operators as a button does, with
``('EXEC_DEFAULT', True)`` (the second argument: push the operator's undo step).
"""
from __future__ import annotations

import math
import os
import warnings
from types import SimpleNamespace

import bpy
import numpy as np
import pytest
from helpers import camera_scene


def _scene(hdri, mode="AUTO"):
    scene = camera_scene(hdri, 64, 40, 64)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    scene.hdribl.exposure_mode, scene.hdribl.exposure = mode, 0.5
    return scene


def _forest(bundled_hdris):
    return [p for p in bundled_hdris if "forest" in p][0]


def _as_button(op, **kw):
    """Run the operator as the UI does: its own undo step is pushed when it finishes."""
    return op("EXEC_DEFAULT", True, **kw)


def _undo():
    bpy.ops.ed.undo()
    return bpy.context.scene


# --- operators -----------------------------------------------------------------------------

def test_bake_exposure_reports_and_undoes(addon, bundled_hdris, capfd):
    from hdribl_addon import frames

    scene = _scene(_forest(bundled_hdris))
    with pytest.raises(RuntimeError, match="No frame of this scene rendered yet"):
        bpy.ops.hdribl.bake_exposure()  # an ERROR report: the operator is cancelled
    bpy.ops.render.render()
    post = frames.of_scene(scene).last.stats["post"]
    assert post["target_stops"] is not None and post["exposure_stops"] != 0.5
    bpy.ops.ed.undo_push(message="before bake")
    capfd.readouterr()
    assert _as_button(bpy.ops.hdribl.bake_exposure) == {"FINISHED"}
    out = capfd.readouterr()
    assert f"Exposure baked: {post['exposure_stops']:+.2f} stops, Manual (was Automatic)" in out.out + out.err
    s = bpy.context.scene.hdribl
    assert s.exposure_mode == "MANUAL" and s.exposure == pytest.approx(post["exposure_stops"], abs=1e-6)
    # the baked manual exposure renders the frame the automatic exposure rendered
    bpy.ops.render.render()
    assert frames.of_scene(bpy.context.scene).last.stats["post"]["exposure"] == pytest.approx(post["exposure"], rel=1e-6)
    s = _undo().hdribl
    assert s.exposure_mode == "AUTO" and s.exposure == pytest.approx(0.5)


def test_keyframe_exposure_without_track_keys_the_baked_value(addon, bundled_hdris):
    from hdribl_addon import frames

    scene = _scene(_forest(bundled_hdris))
    scene.frame_start, scene.frame_end = 3, 12
    bpy.ops.render.render()
    stops = frames.of_scene(scene).last.stats["post"]["exposure_stops"]
    bpy.ops.ed.undo_push(message="before keyframes")
    assert _as_button(bpy.ops.hdribl.keyframe_exposure) == {"FINISHED"}
    scene = bpy.context.scene
    keyed, values = _exposure_keys(scene)
    assert keyed == [3, 12] and values == pytest.approx([stops, stops], abs=1e-5)
    assert scene.hdribl.exposure_mode == "MANUAL"
    scene = _undo()
    assert _exposure_keys(scene) == ([], []) and scene.hdribl.exposure_mode == "AUTO"


def _exposure_keys(scene):
    """(frames, values) of the keyframes on scene.hdribl.exposure."""
    from hdribl_addon import compat

    ad = scene.animation_data
    if ad is None or ad.action is None:
        return [], []
    for fc in compat.action_fcurves(ad.action):
        if fc.data_path == "hdribl.exposure":
            return [round(k.co[0]) for k in fc.keyframe_points], [k.co[1] for k in fc.keyframe_points]
    return [], []


def test_keyframe_exposure_from_an_animation_render(addon, bundled_hdris, tmp_path):
    """After an animation render the per-frame exposure (adapting while the camera turns
    towards the sun) becomes the keyframes, frame by frame."""
    from hdribl_addon import frames

    scene = _scene(_forest(bundled_hdris))
    scene.frame_start, scene.frame_end = 1, 3
    cam = scene.camera
    for f, yaw in ((1, 0.0), (3, 2.5)):
        cam.rotation_euler[2] = yaw
        cam.keyframe_insert("rotation_euler", index=2, frame=f)
    scene.render.filepath = str(tmp_path / "f")
    bpy.ops.render.render(animation=True)
    track = [(st["frame"], st["post"]["exposure_stops"]) for st in frames.of_scene(scene).history()]
    assert [f for f, _ in track] == [1, 2, 3]
    assert len({round(v, 4) for _f, v in track}) > 1  # the exposure moved over the range
    assert _as_button(bpy.ops.hdribl.keyframe_exposure) == {"FINISHED"}
    keyed, values = _exposure_keys(bpy.context.scene)
    assert keyed == [f for f, _ in track] and values == pytest.approx([v for _f, v in track], abs=1e-5)


def test_fix_color_management(addon, bundled_hdris, capfd):
    from hdribl_addon import operators

    scene = _scene(_forest(bundled_hdris))
    scene.view_settings.view_transform = "AgX"
    assert "View transform AgX" in operators.color_management_issue(scene)
    drawn = _draw_exposure_panel(scene)
    assert "op:hdribl.fix_color_management" in drawn
    bpy.ops.ed.undo_push(message="before fix")
    capfd.readouterr()
    assert _as_button(bpy.ops.hdribl.fix_color_management) == {"FINISHED"}
    assert "View transform AgX -> Standard" in "".join(capfd.readouterr())
    scene = bpy.context.scene
    assert scene.view_settings.view_transform == "Standard" and scene.view_settings.look == "None"
    assert operators.color_management_issue(scene) is None
    assert "op:hdribl.fix_color_management" not in _draw_exposure_panel(scene)
    assert bpy.ops.hdribl.fix_color_management() == {"CANCELLED"}  # nothing to fix
    scene = _undo()
    assert scene.view_settings.view_transform == "AgX"
    scene.hdribl.tonemap = "NONE"  # exposure only: AgX is then the tone mapper, no warning
    assert operators.color_management_issue(scene) is None


def _draw_exposure_panel(scene):
    from hdribl_addon import ui
    from test_ui import Layout

    drawn = []
    ui.RENDER_PT_hdribl_exposure.draw(SimpleNamespace(layout=Layout(drawn)), SimpleNamespace(scene=scene))
    return drawn


def test_every_panel_polls_only_for_hdribl(addon):
    from hdribl_addon import ui

    scene = bpy.context.scene
    mat = bpy.data.materials.new("poll")
    for engine in ("CYCLES", "BLENDER_WORKBENCH", "HDRIBL"):
        ctx = SimpleNamespace(scene=scene, world=scene.world or bpy.data.worlds.new("W"), material=mat, engine=engine)
        assert all(p.poll(ctx) == (engine == "HDRIBL") for p in ui.classes), engine


# --- gallery -------------------------------------------------------------------------------

def test_thumbnail_tone_mapping():
    from hdribl_addon.core import thumbnail as th

    rng = np.random.default_rng(1)
    img = rng.uniform(0.0, 100.0, (64, 128, 3))
    small = th.box_downsample(img, 32)
    assert small.shape == (16, 32, 3)
    assert small.mean() == pytest.approx(img.mean(), rel=1e-12)  # an area filter keeps energy
    assert small[0, 0] == pytest.approx(img[:4, :4].reshape(-1, 3).mean(0))
    # a constant image is exposed to middle grey: Reinhard 0.18 / 1.18, sRGB-encoded
    flat = th.tone_mapped(np.full((8, 16, 3), 7.0), 16)
    expect = 1.055 * (0.18 / 1.18) ** (1 / 2.4) - 0.055
    assert np.allclose(flat, expect, atol=1e-12)
    assert np.isfinite(th.tone_mapped(np.array([[[np.nan, np.inf, -1.0]]] * 2), 1)).all()


def test_gallery_thumbnails_cached_and_freed(addon, tmp_path, capfd):
    from hdribl_addon.core import probe_store
    from hdribl_addon.ui import gallery
    from helpers import write_image

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.world = bpy.data.worlds.new("World")
    s = scene.world.hdribl
    items = gallery.items(s)
    names = [label for _p, label, _d, _i, _n in items]
    assert names[:8] == ["City", "Courtyard", "Forest", "Interior", "Night", "Studio", "Sunrise", "Sunset"]
    folder = gallery.folder()
    assert folder == os.path.join(probe_store.cache_dir(), "thumbnails")
    thumbs = sorted(f for f in os.listdir(folder) if f.endswith(".png"))
    assert len(thumbs) >= 8 and all(p in gallery.previews() for p, *_ in items[:8])
    assert all(gallery.previews()[p].image_size[:] == (128, 64) for p, *_ in items[:8])
    stamps = {f: os.stat(os.path.join(folder, f)).st_mtime_ns for f in thumbs}
    gallery.unregister()  # a new session: thumbnails come from the disk cache, not made again
    gallery.items(s)
    assert {f: os.stat(os.path.join(folder, f)).st_mtime_ns for f in thumbs} == stamps
    # the empty probe shows the default probe; choosing an entry sets the file
    assert items[1][1] == "Courtyard"
    assert s.gallery == items[1][0]
    s.gallery = items[2][0]
    assert s.probe == items[2][0] and s.gallery == items[2][0]
    # the file browser: a probe file becomes the probe and a recent entry with its thumbnail
    hdr = write_image(tmp_path / "mine.hdr", np.full((16, 32, 3), 2.0, np.float32))
    capfd.readouterr()
    assert bpy.ops.hdribl.probe_open(filepath=hdr) == {"FINISHED"}
    assert "Probe: mine.hdr" in "".join(capfd.readouterr())
    assert s.probe == hdr and gallery.recent()[0] == os.path.normpath(hdr)
    entry = [e for e in gallery.items(s) if e[0] == os.path.normpath(hdr)]
    assert entry and entry[0][1] == "mine.hdr" and s.gallery == entry[0][0]
    png = write_image(tmp_path / "photo.png", np.zeros((4, 8, 3), np.float32))
    with pytest.raises(RuntimeError, match="Not a probe image"):
        bpy.ops.hdribl.probe_open(filepath=png)
    with pytest.raises(RuntimeError, match="No such file"):
        bpy.ops.hdribl.probe_open(filepath=str(tmp_path / "missing.exr"))
    # unregister frees the preview collection
    assert gallery._state["previews"] is not None
    addon.unregister()
    try:
        assert gallery._state["previews"] is None and not bpy.utils.previews._uuid_open
    finally:
        addon.register()


def test_use_world_environment_switch(addon, bundled_hdris):
    from hdribl_addon import bridge

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.world = bpy.data.worlds.new("World")
    with warnings.catch_warnings():  # 5.0: 'World.use_nodes' is expected to be removed in 6.0
        warnings.simplefilter("ignore", DeprecationWarning)
        scene.world.use_nodes = True
    nt = scene.world.node_tree
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(bundled_hdris[0])
    nt.links.new(env.outputs["Color"], next(n for n in nt.nodes if n.type == "BACKGROUND").inputs["Color"])
    s = scene.world.hdribl
    s.probe = bundled_hdris[1]
    assert bridge.probe_request(scene).path == os.path.normpath(bundled_hdris[1])
    s.use_world_environment = True
    assert bridge.probe_request(scene).path == os.path.normpath(bundled_hdris[0])
    assert bridge.scene_warnings(scene) == []
    nt.nodes.remove(env)
    # the new World's Background colour alone: a uniform probe of it, as in Cycles
    assert bridge.probe_request(scene).color is not None and bridge.scene_warnings(scene) == []
    nt.nodes.remove(next(n for n in nt.nodes if n.type == "BACKGROUND"))
    assert bridge.probe_request(scene).path == os.path.normpath(bridge.default_probe_path())
    assert any("no Environment Texture" in w for w in bridge.scene_warnings(scene))


# --- HUD -----------------------------------------------------------------------------------

def test_hud_content_matches_the_frame(addon, bundled_hdris):
    from hdribl_addon import frames
    from hdribl_addon.core.luminance import HIST_LOG2_MAX, HIST_LOG2_MIN, HUD_BINS
    from hdribl_addon.ui import hud

    scene = _scene(_forest(bundled_hdris))
    bpy.ops.render.render()
    stats = frames.of_scene(scene).last.stats
    post = stats["post"]
    c = hud.content(stats)
    assert c.lines[0] == f"EV {post['exposure_stops']:+.2f}  target {post['target_stops']:+.2f}"
    assert c.lines[1] == (f"Lw {post['lw']:.3g}  Lmin {post['lmin']:.3g}  Lmax {post['lmax']:.3g}  "
                          f"\u03b1 {post['alpha']:.3g}")
    pipe, chain = stats["pass_ms"], post["pass_ms"]
    assert c.lines[2] == "  ".join(f"{g} {pipe[g]:.1f}" for g in ("meshes", "probe", "scene", "post", "readback")) + " ms"
    bloom = sum(v for k, v in chain.items() if k.startswith("bloom_"))  # the bloom's passes, one group
    assert c.lines[3] == (f"post: lum {chain['luminance']:.1f}  hist {chain['histogram']:.1f}  "
                          f"bloom {bloom:.1f}  final {chain['final']:.1f} ms")
    hist = post["histogram"]
    assert len(hist) == HUD_BINS and sum(hist) > 0.9 * 64 * 40  # nearly every pixel is in the key population
    # the bars are the frame's histogram over the shown span, the tallest 1
    width = (HIST_LOG2_MAX - HIST_LOG2_MIN) / HUD_BINS
    first = round((c.span[0] - HIST_LOG2_MIN) / width)
    assert c.bars == pytest.approx([v / max(hist) for v in hist[first:first + len(c.bars)]])
    assert sum(v > 0 for v in c.bars) == sum(v > 0 for v in hist)  # no occupied bin is cropped
    # the markers sit at log2 of Lmin <= Lw <= Lmax on the span
    lo, hi = c.span
    for key in ("lmin", "lw", "lmax"):
        assert c.markers[key] == pytest.approx((math.log2(post[key]) - lo) / (hi - lo))
    assert 0 <= c.markers["lmin"] <= c.markers["lw"] <= c.markers["lmax"] <= 1
    # manual exposure: no key statistics, no histogram
    scene.hdribl.exposure_mode = "MANUAL"
    bpy.ops.render.render()
    m = hud.content(frames.of_scene(scene).last.stats)
    assert m.lines[0] == "EV +0.50  (manual)" and m.bars == [] and len(m.lines) == 3


def _draw_with_hud(depsgraph, w, h):
    """A viewport frame, then the HUD drawn over it in an offscreen 'region' as view_draw does."""
    import gpu
    from mathutils import Matrix
    from hdribl_addon.engine import ViewportSession, draw_hud
    from hdribl_addon.gpu import shader_lib as sl
    from hdribl_addon import bridge

    cam = bridge.render_camera(depsgraph, w, h)
    region = SimpleNamespace(view_matrix=Matrix(cam.view.tolist()), window_matrix=Matrix(cam.projection.tolist()))
    session = ViewportSession()
    tex, stats = session.draw(depsgraph, region, w, h, now=0.0)
    before = sl.read_texture(tex).copy()
    off = gpu.types.GPUOffScreen(w, h, format="RGBA16F")
    with off.bind():
        fb = gpu.state.active_framebuffer_get()
        fb.clear(color=(0.0, 0.0, 0.0, 0.0))
        with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
            gpu.matrix.load_identity()  # region pixel space, as Blender sets it up for view_draw
            gpu.matrix.load_projection_matrix(Matrix(((2 / w, 0, 0, -1), (0, 2 / h, 0, -1), (0, 0, -1, 0), (0, 0, 0, 1))))
            rect = draw_hud(stats, w, h)
        px = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
    px.dimensions = w * h * 4
    hud_px = np.asarray(px, np.float32).reshape(h, w, 4).copy()
    off.free()
    after = sl.read_texture(tex)
    return before, after, hud_px, rect


def test_hud_draws_over_the_viewport_never_into_the_frame(addon, gpu_run, bundled_hdris):
    from hdribl_addon import frames

    scene = _scene(_forest(bundled_hdris))
    scene.render.resolution_x, scene.render.resolution_y = 480, 270
    frames.capture_images(True)
    bpy.ops.render.render()
    plain = frames.of_scene(scene).last.display.copy()
    scene.hdribl.show_hud = True
    before, after, hud_px, (x0, y0, x1, y1) = gpu_run(_draw_with_hud, bpy.context.evaluated_depsgraph_get(), 480, 270)
    assert np.array_equal(before, after)  # the HUD did not touch the viewport's frame
    inside = hud_px[y0 + 1:y1 - 1, x0 + 1:x1 - 1]
    assert inside[..., 3].min() > 0.5  # the HUD's backdrop covers its rectangle
    assert inside[..., :3].max() > 0.5  # and has bright marks (text, bars)
    assert hud_px[y1 + 2:, :, 3].max() == 0 and hud_px[:, x1 + 2:, 3].max() == 0  # the rest untouched
    bpy.ops.render.render()  # a final render with the HUD on is the render without it
    assert np.array_equal(frames.of_scene(scene).last.display, plain)
    frames.capture_images(False)
