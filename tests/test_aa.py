"""Geometry anti-aliasing (core/antialias.py, gpu/scene_aa.py).

The scene of issue 12: a mirror sphere under 'forest' at 96 x 96. The reference is the same
engine with AA off and point lookups (no probe filtering) at 4 x the size (384 x 384),
box-filtered 4 x 4 here in numpy; no AA or footprint code of the pipeline makes it
(core.antialias.box_resolve is 3 lines of numpy reshape + mean, and the resolve shader it
mirrors is tested against it below). The error is the mean absolute error of the scene-linear
HDR relative to the reference's mean.
"""
from __future__ import annotations

import os
from types import SimpleNamespace

import bpy
import numpy as np
import pytest

from scenes.geometry import uv_sphere
from helpers import sphere_and_monkey_scene
from hdribl_addon.core import antialias as core_aa
from hdribl_addon.core.antialias import AASettings
from hdribl_addon.core.post_settings import PostSettings
from hdribl_addon.core.scene_data import (CameraData, FrameData, InstanceData, MaterialData, ProbeRequest,
                                          look_at_view, perspective_matrix)

N = 96
CUBE = 256
POST = PostSettings(exposure_mode="MANUAL", tonemap="NONE", use_bloom=False)
SPHERE = uv_sphere(128, 64)


def _frame(path, n, aa=AASettings(), eye=(0.0, -4.0, 0.0)):
    cam = CameraData(view=look_at_view(eye, (0.0, 0.0, 0.0)),
                     projection=perspective_matrix(np.radians(40.0), 1.0, 0.05, 100.0), width=n, height=n)
    return FrameData(camera=cam, probe=ProbeRequest(path=path, cube_size=CUBE), post=POST,
                     meshes={SPHERE.key: SPHERE},
                     instances=[InstanceData(SPHERE.key, np.eye(4), (MaterialData("MIRROR"),))], aa=aa)


@pytest.fixture(scope="module")
def forest(bundled_hdris):
    return [p for p in bundled_hdris if os.path.basename(p) == "forest.exr"][0]


# --- pure maths --------------------------------------------------------------------------------
def test_offsets_are_stratified_and_match_the_supersampling_grid():
    for k in (2, 3, 4):
        got = core_aa.jitter_offsets(k * k)
        grid = sorted(((i + 0.5) / k - 0.5, (j + 0.5) / k - 0.5) for i in range(k) for j in range(k))
        # k x k = the SUPERSAMPLE positions
        assert np.abs(np.array(sorted(map(tuple, got))) - np.array(grid)).max() < 1e-12
    for n in (2, 3, 5, 8):
        got = core_aa.jitter_offsets(n)
        assert len({tuple(p) for p in got}) == n and np.abs(got).max() < 0.5
    # the first of 2 x 2 is one cell, the second the diagonal opposite one (farthest point)
    o = core_aa.jitter_offsets(4)
    assert np.abs(o[1] - o[0]).tolist() == [0.5, 0.5]
    assert core_aa.supersample_factor(8) == 2 and core_aa.supersample_factor(9) == 3
    assert AASettings("SUPERSAMPLE", 3).normalised() == AASettings("NONE", 1)
    assert AASettings("BOGUS", 9).normalised() == AASettings("NONE", 1)
    assert AASettings("JITTER", 999).normalised().samples == core_aa.MAX_SAMPLES


def test_jitter_matrix_moves_ndc_against_the_offset():
    """To sample at the pixel centre + (dx, dy), a point's NDC moves by -(2 dx / w, 2 dy / h),
    for a perspective and an orthographic camera; the background ray of NDC (x, y) becomes the
    unjittered ray of (x + 2 dx / w, y + 2 dy / h), the same scene point."""
    proj = perspective_matrix(np.radians(50.0), 1.5, 0.1, 100.0)
    ortho = np.array([[0.5, 0, 0, 0], [0, 0.75, 0, 0], [0, 0, -0.02, -1.0], [0, 0, 0, 1.0]])
    p = np.array([0.3, -0.2, -5.0, 1.0])
    for m in (proj, ortho):
        a = m @ p
        b = core_aa.jitter_matrix(0.25, -0.4, 120, 80) @ m @ p
        assert (b[:2] / b[3] - a[:2] / a[3]) == pytest.approx([-2 * 0.25 / 120, 2 * 0.4 / 80], abs=1e-12)
    basis = np.arange(9.0).reshape(3, 3) + np.eye(3)
    got = core_aa.jitter_ray_basis(basis, 0.25, -0.4, 120, 80) @ np.array([0.1, 0.2, 1.0])
    assert got == pytest.approx(basis @ np.array([0.1 + 2 * 0.25 / 120, 0.2 - 2 * 0.4 / 80, 1.0]), abs=1e-12)


def test_box_resolve_and_accumulate_by_hand():
    img = np.arange(4 * 6 * 1, dtype=np.float64).reshape(4, 6, 1)
    assert core_aa.box_resolve(img, 2)[0, 0, 0] == (0 + 1 + 6 + 7) / 4
    mean = None
    for i, s in enumerate((2.0, 4.0, 9.0), 1):
        mean = core_aa.accumulate(mean, np.array([s]), i)
    assert mean[0] == pytest.approx(5.0)


# --- GPU: error against the 4 x 4 reference ----------------------------------------------------
MODES = (("SUPERSAMPLE", 4), ("SUPERSAMPLE", 9), ("SUPERSAMPLE", 16), ("JITTER", 2), ("JITTER", 4),
         ("JITTER", 8), ("JITTER", 16))
# measured error / AA-off error on llvmpipe (Blender 5.0; AA off: 0.240), and the bound asserted
# (about 1.3 x the measured ratio, never above 0.8: every mode must clearly help); point lookups
RATIO_BOUND = {("SUPERSAMPLE", 4): 0.55,  # measured 0.40 (0.0968); the default
               ("SUPERSAMPLE", 9): 0.25,  # measured 0.16 (0.0390)
               ("SUPERSAMPLE", 16): 0.01,  # measured 0.0000: the reference's own sample positions
               ("JITTER", 2): 0.80,  # measured 0.64 (0.1540)
               ("JITTER", 4): 0.41,  # measured 0.31 (0.0755): the rotated grid (core/antialias.py; 2 x 2 0.40)
               ("JITTER", 8): 0.35,  # measured 0.27 (0.0641)
               ("JITTER", 16): 0.01}  # measured 0.0000: the reference's own sample positions
# the same with footprint-filtered lookups (probe_filtering, core/footprint.py), over the same
# AA-off, point-lookup error; measured on 5.0 (4.5 and 5.3 pass the same bounds), bounds ~5 % above. Against
# this point-sampled reference they cannot reach 0: the 4 x 4 reference is itself 0.0175 off an
# 8 x 8 one, where the filtered 2 x 2 is 0.030 and the filtered 3 x 3 0.017 off (README).
FILTERED_BOUND = {("NONE", 1): 0.375,  # measured 0.356 (0.0855)
                  ("SUPERSAMPLE", 4): 0.163,  # measured 0.155 (0.0373); the default
                  ("SUPERSAMPLE", 9): 0.115,  # measured 0.109 (0.0261)
                  ("SUPERSAMPLE", 16): 0.064,  # measured 0.061 (0.0146)
                  ("JITTER", 2): 0.280,  # measured 0.267 (0.0641)
                  ("JITTER", 4): 0.163,  # measured 0.155 (0.0371): the 2 x 2 positions and footprints
                  ("JITTER", 8): 0.210,  # measured 0.200 (0.0480)
                  ("JITTER", 16): 0.064}  # measured 0.060 (0.0145)


def _errors(forest):
    """Errors against the reference by (mode, samples, probe_filtering), and the AA stats."""
    from hdribl_addon.gpu.pipeline import Pipeline

    pipe = Pipeline()
    ref = core_aa.box_resolve(pipe.render(_frame(forest, 4 * N), read_display=False).hdr, 4)
    out, stats = {}, {}
    for mode, n in (("NONE", 1),) + MODES:
        for filtering in (False, True):
            res = pipe.render(_frame(forest, N, AASettings(mode, n, filtering)), read_display=False)
            out[(mode, n, filtering)] = core_aa.relative_error(res.hdr, ref)
            stats[(mode, n, filtering)] = res.stats["aa"]
    return out, stats


def test_every_mode_lowers_the_error_against_the_4x4_reference(gpu_run, forest, addon):
    err, stats = gpu_run(_errors, forest)
    base = err[("NONE", 1, False)]
    assert 0.20 < base < 0.30, base  # the "25 %" (measured 0.240 here, cube 256)
    for key, bound in RATIO_BOUND.items():
        assert err[key + (False,)] / base < bound, (key, err[key + (False,)], base)
        assert stats[key + (False,)]["converged"] and stats[key + (False,)]["mode"] == key[0]
    for key, bound in FILTERED_BOUND.items():
        assert err[key + (True,)] / base < bound, (key, err[key + (True,)], base)
        assert stats[key + (True,)]["probe_filtering"] and not stats[key + (False,)]["probe_filtering"]
    # the default of scene.hdribl (2 x 2 supersampling, point lookups: the best within 2 x the
    # 1080p time of AA off on llvmpipe, README) and its ratio: measured 0.40, so the bound stays
    # at the measured value + 10 %; with probe filtering the same 2 x 2 reaches the aim
    # of 0.35 x (measured 0.155) but costs 2.89 x AA off at 1080p on llvmpipe (README)
    from hdribl_addon.properties import HDRIBL_SceneSettings

    props = HDRIBL_SceneSettings.bl_rna.properties
    default = (props["aa_mode"].default, props["aa_samples"].default, props["probe_filtering"].default)
    assert default == ("SUPERSAMPLE", 4, False)
    assert err[default] / base <= 0.44
    assert err[("SUPERSAMPLE", 4, True)] / base <= 0.35
    # the same 4 samples jittered in the rotated pattern: measured 0.78 x the 2 x 2 grid's error
    # against this 4 x 4 reference, which holds the grid's own positions (against a 16 x 16 one
    # 0.301 / 0.383 = 0.79 x, core/antialias.py)
    assert err[("JITTER", 4, False)] / err[default] < 0.85


# --- GPU: each mode against its own definition -------------------------------------------------
def _by_definition(forest):
    """(SUPERSAMPLE 4, its 2x hi-res pass, JITTER 3, an AA-off render at 2 x the size)."""
    from hdribl_addon.gpu import shader_lib as sl
    from hdribl_addon.gpu.pipeline import Pipeline

    pipe = Pipeline()
    ss = pipe.render(_frame(forest, N, AASettings("SUPERSAMPLE", 4)), read_display=False).hdr
    hi = sl.read_texture(pipe._aa_targets["ss"][1])
    jit = pipe.render(_frame(forest, N, AASettings("JITTER", 3)), read_display=False).hdr
    plain2x = pipe.render(_frame(forest, 2 * N), read_display=False).hdr
    return ss, hi, jit, plain2x


def test_resolve_and_jitter_match_their_definitions(gpu_run, forest):
    ss, hi, jit, plain2x = gpu_run(_by_definition, forest)
    # the resolve shader is the box average of the supersampled pass (float32 sums of 4 values:
    # measured max 1.9e-8 relative to the peak; bound 1e-5)
    assert np.abs(ss - core_aa.box_resolve(hi, 2)).max() < 1e-5 * np.abs(hi).max()
    # JITTER 3: the mean of the 3 sub-pixel positions, taken here from an AA-off render at 2 x
    # (cell (i, j) of pixel (x, y) = texel (2 y + j, 2 x + i), rows bottom-up, +dy = up): a wrong
    # sign, scale or order of the offsets moves them to other cells
    cells = [(int(round((dx + 0.25) * 2)), int(round((dy + 0.25) * 2))) for dx, dy in core_aa.jitter_offsets(3)]
    want = np.mean([plain2x[j::2, i::2] for i, j in cells], axis=0)
    rel = core_aa.relative_error(jit, want)
    # measured 8.1e-6: the jittered 1x and the plain 2x rasterisations round vertices differently,
    # which flips a rare edge sample; bound 2e-4. The cells mirrored give 0.18 (next assert)
    assert rel < 2e-4, rel
    wrong = np.mean([plain2x[j::2, i::2] for i, j in [(1 - c[0], 1 - c[1]) for c in cells]], axis=0)
    assert core_aa.relative_error(jit, wrong) > 10 * rel  # the test can tell the cells apart


# --- a constant probe stays constant -----------------------------------------------------------
def _constant(path):
    from hdribl_addon.gpu.pipeline import Pipeline

    pipe = Pipeline()
    return {aa + (f,): pipe.render(_frame(path, 48, AASettings(*aa, f)), read_display=False).hdr
            for aa in (("NONE", 1), ("SUPERSAMPLE", 4), ("SUPERSAMPLE", 9), ("JITTER", 3), ("JITTER", 8))
            for f in (False, True)}


def test_constant_probe_stays_constant_with_any_aa(gpu_run, tmp_path):
    """A mirror sphere in a constant world reflects the constant: every pixel, background and
    sphere, edges included, is c with alpha 1, whatever the AA and with or without probe
    filtering, whose lookups read every mip level from the centre (fine) to the silhouette
    (coarsest) (a wrong resolve normalisation, accumulation weight or mip weight would scale
    the edges or the whole frame)."""
    from helpers import write_image

    c = 2.5
    path = str(tmp_path / "constant.exr")
    write_image(path, np.full((16, 32, 3), c, np.float32))
    for aa, img in gpu_run(_constant, path).items():
        # measured 0 (every sample is exactly c; the mip levels' weights sum to 1 in float32);
        # bound 1e-5 for float32 running means and weight sums
        assert np.abs(img[..., :3] - c).max() < 1e-5 * c, aa
        assert np.abs(img[..., 3] - 1.0).max() < 1e-6, aa


# --- viewport and final render agree with AA on -------------------------------------------------
def _scene(hdri, mode, samples, filtering):
    scene = sphere_and_monkey_scene(hdri, 64, 40, 64)
    scene.hdribl.aa_mode, scene.hdribl.aa_samples = mode, samples
    scene.hdribl.probe_filtering = filtering
    return scene


def _viewport(region, w, h, draws, move):
    from hdribl_addon.engine import ViewportSession
    from hdribl_addon.gpu import shader_lib as sl

    depsgraph = bpy.context.evaluated_depsgraph_get()
    session = ViewportSession()
    seen = []
    for i in range(draws):
        _tex, stats = session.draw(depsgraph, region, w, h, now=0.1 * i)
        seen.append(dict(stats["aa"]))
    hdr = sl.read_texture(session.pipeline.hdr_texture)
    moved = SimpleNamespace(view_matrix=move, window_matrix=region.window_matrix)
    _tex, stats = session.draw(depsgraph, moved, w, h, now=0.1 * draws)
    return hdr, seen, dict(stats["aa"])


@pytest.mark.parametrize("mode,samples,filtering",
                         [("JITTER", 4, True), ("JITTER", 4, False), ("SUPERSAMPLE", 9, False)])
def test_viewport_and_final_render_agree_with_aa(addon, gpu_run, forest, mode, samples, filtering):
    """The viewport refines JITTER one sample per redraw while the view stands still and then
    equals the final render, which takes every sample in one frame; a moved view starts again
    (with probe filtering: the same levels in both).
    SUPERSAMPLE k x k is refined the same way in the viewport (core/antialias.py progressive:
    k x k jittered samples at the supersampling grid's positions), so it converges to the
    final render's supersampled image."""
    from mathutils import Matrix

    from hdribl_addon import frames
    from hdribl_addon import bridge

    scene = _scene(forest, mode, samples, filtering)
    frames.capture_images(True)
    bpy.ops.render.render()
    last = frames.of_scene(scene).last
    assert last.stats["aa"]["mode"] == mode and last.stats["aa"]["converged"]
    assert last.stats["aa"]["probe_filtering"] == filtering
    cam = bridge.render_camera(bpy.context.evaluated_depsgraph_get(), 64, 40)
    region = SimpleNamespace(view_matrix=Matrix(cam.view.tolist()), window_matrix=Matrix(cam.projection.tolist()))
    moved = Matrix(cam.view.tolist()) @ Matrix.Translation((0.05, 0.0, 0.0))
    hdr, seen, after_move = gpu_run(_viewport, region, 64, 40, samples + 1, moved)
    assert all(s["mode"] == "JITTER" for s in seen)
    assert [s["accumulated"] for s in seen] == list(range(1, samples + 1)) + [samples]
    assert [s["converged"] for s in seen] == [False] * (samples - 1) + [True, True]
    assert after_move["accumulated"] == 1 and not after_move["converged"]
    if mode == "JITTER":
        # the same arithmetic in the same order: measured 0 difference; bound 1e-6 of the peak
        assert np.abs(hdr - last.hdr).max() <= 1e-6 * np.abs(last.hdr).max()
    else:
        # same sample positions; the jittered 1x and the 3x rasterisations round vertices
        # differently, which flips a rare edge sample (as in the test above), and the AO (on by
        # default) is read at each fragment's own position: a 3x fragment between AO texels,
        # a jittered 1x one at its pixel's centre, so the bilateral upsample weighs the texels
        # differently. Measured 6.3e-4 relative, 49 % of the pixels off by more than 1e-6 of the
        # peak (without AO: 7.3e-5 and 0.5 %); bounds 2e-3 and 0.7
        rel = core_aa.relative_error(hdr, last.hdr)
        assert rel < 2e-3, rel
        differ = np.abs(hdr - last.hdr).max(-1) > 1e-6 * np.abs(last.hdr).max()
        assert differ.mean() < 0.7, differ.mean()


# --- the 4-sample pattern of JITTER: the 2 x 2 grid turned by atan(1/4) (core/antialias.py) ---------
GRID4 = core_aa.jitter_offsets(4)
RGSS4 = np.array([(1, 3), (-1, -3), (3, -1), (-3, 1)]) / 8.0  # atan(1/2), the one it was measured against


def _ratio(pts, lo, hi):
    return core_aa.edge_error(pts, lo, hi) / core_aa.edge_error(((0.0, 0.0),), lo, hi)


def test_halfplane_coverage_is_the_exact_area():
    """The fp64 reference of the edge tests against counting 1024 x 1024 points of the pixel
    (measured max difference 5.7e-6: the counting's own resolution; bound 2e-5)."""
    rng = np.random.default_rng(7)
    th, d = rng.uniform(0, 2 * np.pi, 24), rng.uniform(-0.75, 0.75, 24)
    xs = (np.arange(1024) + 0.5) / 1024 - 0.5
    x, y = np.meshgrid(xs, xs)
    counted = np.array([((np.cos(a) * x + np.sin(a) * y) <= e).mean() for a, e in zip(th, d)])
    assert np.abs(counted - core_aa.halfplane_coverage(np.cos(th), np.sin(th), d)).max() < 2e-5
    # by hand: an axis-aligned edge 0.1 right of the centre, a diagonal one through it, a corner
    assert core_aa.halfplane_coverage(1.0, 0.0, 0.1) == pytest.approx(0.6, abs=1e-15)
    assert core_aa.halfplane_coverage(-np.sqrt(0.5), np.sqrt(0.5), 0.0) == pytest.approx(0.5, abs=1e-15)
    assert core_aa.halfplane_coverage(np.sqrt(0.5), np.sqrt(0.5), -np.sqrt(0.5) + 0.1) == pytest.approx(0.01, abs=1e-12)


def test_rotated_pattern_edge_error_fp64():
    """Exact coverage of straight edges (core/antialias.py edge_error), ratio to one sample at
    the centre. Measured: near-axis edges (0-10 deg) grid 0.426, this pattern 0.325, RGSS 0.265;
    worst 5-degree band grid 0.460, this 0.374, RGSS 0.439; all directions grid 0.352, this
    0.350, RGSS 0.359. Deterministic (midpoint sampling): bounds a few thousandths off."""
    rot = np.array(core_aa.ROTATED_GRID_4)
    # 4 distinct x and y (N-rooks), centred, the grid turned by atan(1/4) and scaled sqrt(34)/16 / (sqrt(2)/4)
    assert len(set(rot[:, 0])) == 4 and len(set(rot[:, 1])) == 4 and np.abs(rot.mean(0)).max() < 1e-15
    assert np.abs(rot[0] + rot[1]).max() < 1e-15  # the first two opposite: the viewport's prefix is centred
    turned = np.degrees(np.arctan2(rot[:, 1], rot[:, 0]) - np.arctan2(GRID4[[1, 0, 2, 3], 1], GRID4[[1, 0, 2, 3], 0]))
    assert np.allclose(np.mod(turned, 360.0), np.degrees(np.arctan(0.25))), turned
    axis = {name: _ratio(p, 0.0, 10.0) for name, p in (("grid", GRID4), ("rot", rot), ("rgss", RGSS4))}
    assert axis["rot"] < 0.33 < 0.42 < axis["grid"] and axis["rgss"] < axis["rot"], axis
    worst = {name: max(_ratio(p, lo, lo + 5.0) for lo in range(0, 45, 5))
             for name, p in (("grid", GRID4), ("rot", rot), ("rgss", RGSS4))}
    assert worst["rot"] < 0.38 < 0.43 < worst["rgss"] < worst["grid"], worst
    every = {name: _ratio(p, 0.0, 45.0) for name, p in (("grid", GRID4), ("rot", rot), ("rgss", RGSS4))}
    assert every["rot"] <= every["grid"] < every["rgss"], every
    assert 0.345 < every["rot"] < 0.355  # no 4-sample pattern does much better over all directions


def test_which_positions_four_samples_take():
    """Jittered 4 with point lookups: the rotated pattern; with probe filtering, the grid
    (its half-pixel footprints tile the pixel); the viewport's progressive Supersampling 4:
    the 2 x 2 grid, as the final render's supersampling."""
    rot = np.array(core_aa.ROTATED_GRID_4)
    assert np.array_equal(core_aa.sample_offsets(AASettings("JITTER", 4).normalised()), rot)
    assert np.array_equal(core_aa.sample_offsets(AASettings("JITTER", 4, True).normalised()), GRID4)
    ss = core_aa.progressive(AASettings("SUPERSAMPLE", 4))
    assert np.array_equal(core_aa.sample_offsets(ss.normalised()), GRID4)
    for n in (2, 3, 8, 9, 16):  # other counts as before
        assert np.array_equal(core_aa.sample_offsets(AASettings("JITTER", n).normalised()), core_aa.jitter_offsets(n))


EDGE_N = 96
# degrees off the vertical, the bands' midpoints, each turned either way: a turned pattern is
# not its own mirror image (an edge along its rows, +14 deg, is its worst, -14 deg a good one)
EDGE_ANGLES = tuple(s * (2.5 + 5.0 * i) for i in range(9) for s in (1.0, -1.0))


def _ortho(s):
    return np.array([[1 / s, 0, 0, 0], [0, 1 / s, 0, 0], [0, 0, -2 / 99.9, -100.1 / 99.9], [0, 0, 0, 1.0]])


def _edge_frame(probe, deg, aa, p0=(0.013, 0.021)):
    """A black quad whose edge passes by p0 at ``deg`` off the vertical, over a constant
    background of 1, seen by an orthographic camera (world X, Z -> NDC x, y); (frame, unit
    normal into the black side, p0)."""
    from hdribl_addon.core.scene_data import MeshData

    phi = np.radians(90.0 + deg)
    e, nrm, p0 = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)]), np.asarray(p0)
    c = [p0 + s * e + t * nrm for s, t in ((-10, 0), (10, 0), (10, 10), (-10, 10))]
    pos = np.array([(q[0], 0.0, q[1]) for q in (c[0], c[1], c[2], c[0], c[2], c[3])], np.float32)
    mesh = MeshData(key=f"edge_{deg}", version=50_000 + int(round(deg * 10)), positions=pos,
                    normals=np.tile(np.array([0, -1, 0], np.float32), (6, 1)), ranges=((0, 0, 6),))
    cam = CameraData(view=look_at_view((0.0, -4.0, 0.0), (0.0, 0.0, 0.0)), projection=_ortho(1.0),
                     width=EDGE_N, height=EDGE_N)
    return FrameData(camera=cam, probe=ProbeRequest(path=probe, cube_size=16), post=POST, meshes={mesh.key: mesh},
                     instances=[InstanceData(mesh.key, np.eye(4), (MaterialData("DIFFUSE", color=(0.0, 0.0, 0.0)),))],
                     aa=aa), nrm, p0


def _edge_model(nrm, p0, offsets):
    """fp64 per pixel (rows bottom-up): (exact 1 - coverage, 1 - the pattern's black fraction)."""
    px = (np.arange(EDGE_N) + 0.5) / EDGE_N * 2 - 1
    x, z = np.meshgrid(px, px)
    delta = ((x - p0[0]) * nrm[0] + (z - p0[1]) * nrm[1]) / (2.0 / EDGE_N)  # pixels into the black side
    exact = 1.0 - core_aa.halfplane_coverage(-nrm[0], -nrm[1], delta)
    o = np.asarray(offsets, np.float64)
    return exact, 1.0 - np.mean([(q[0] * nrm[0] + q[1] * nrm[1]) >= -delta for q in o], axis=0)


def _edges(probe):
    from hdribl_addon.gpu.pipeline import Pipeline

    pipe = Pipeline()
    out = {}
    for deg in EDGE_ANGLES:
        for name, aa in (("none", AASettings()), ("grid", AASettings("SUPERSAMPLE", 4)),
                         ("rot", AASettings("JITTER", 4))):
            frame, nrm, p0 = _edge_frame(probe, deg, aa)
            out[(deg, name)] = (pipe.render(frame, read_display=False).hdr[..., 0].astype(np.float64), nrm, p0)
    return out


def test_rotated_pattern_on_rendered_edges(gpu_run, tmp_path):
    """Straight edges of a black quad over a constant background at 18 angles, rendered with
    AA off, Supersampling 4 (the 2 x 2 grid) and Jittered 4 (the rotated pattern): each image
    is the fp64 model of its sample positions, and its error against the exact coverage, as a
    ratio to AA off, per 5-degree band (the two edges turned either way averaged), is the
    analytic measure's (core/antialias.py edge_error). Measured, bands 0-5 ... 40-45 deg:
    grid 0.455 0.386 0.331 0.309 0.294 0.297 0.314 0.333 0.361,
    rotated 0.315 0.327 0.379 0.376 0.364 0.373 0.365 0.333 0.316 (worst 0.379 against the
    grid's 0.455); within 0.009 of the analytic bands except the grid's 40-45 deg, 0.025 (bound
    0.04: one edge per orientation samples a band at one angle, where the grid's error climbs
    steeply towards 45 deg)."""
    from helpers import write_image

    probe = str(tmp_path / "one.exr")
    write_image(probe, np.full((16, 32, 3), 1.0, np.float32))
    got = gpu_run(_edges, probe)
    err = {}
    for (deg, name), (img, nrm, p0) in got.items():
        offsets = {"none": [(0.0, 0.0)], "grid": GRID4, "rot": core_aa.ROTATED_GRID_4}[name]
        exact, model = _edge_model(nrm, p0, offsets)
        # the rasteriser samples where the model says (a sample exactly on the edge may fall
        # either way: measured at most 1 pixel of 9216 off, by one sample; bound 4 pixels)
        assert np.count_nonzero(np.abs(img - model) > 1e-6) <= 4, (deg, name)
        err[(deg, name)] = np.abs(img - exact).sum()
    bands = sorted({abs(d) for d in EDGE_ANGLES})
    band = {(b, name): np.mean([err[(s * b, name)] / err[(s * b, "none")] for s in (1.0, -1.0)])
            for b in bands for name in ("grid", "rot")}
    for b in bands:
        for name, pts in (("grid", GRID4), ("rot", core_aa.ROTATED_GRID_4)):
            want = (core_aa.edge_error(pts, b - 2.5, b + 2.5, 60, 200)
                    / core_aa.edge_error(((0, 0),), b - 2.5, b + 2.5, 60, 200))
            assert abs(band[(b, name)] - want) < 0.04, (b, name, band[(b, name)], want)
    assert all(band[(b, "rot")] < band[(b, "grid")] for b in bands if b < 10.0), band  # near the axes
    worst = {name: max(band[(b, name)] for b in bands) for name in ("grid", "rot")}
    assert worst["rot"] < 0.40 < 0.44 < worst["grid"], worst
