"""Screen-space reflections and refraction (issue 28) against Cycles in the same process.

Each scene (scenes/ssr_scenes.py) comes with an fp64 mask of the pixels that show the effect,
from its geometry: the mirror sphere's pixels whose reflected ray meets the red box, the glass
sphere's pixels whose refracted ray (both interfaces) meets the wall, the metal floor's pixels
whose mirror ray meets the box. The error is the per-pixel relative error (RGB L1) against
Cycles at 64 spp, its median over the mask; with SSR off those pixels show the probe.
Measured (Blender 5.0.1, llvmpipe), SSR off -> on:
    mirror beside box  146 px at 128 x 128   0.953 -> 0.304 (rest of the sphere 0.0030 -> 0.0030)
    glass before wall  3488 px               0.799 -> 0.0715
    metal floor r 0.2  856 px at 128 x 96    1.421 -> 0.262 (rest of the floor 0.127 -> 0.127)
What is left on the mirror is what the screen cannot show: the box's face towards the sphere
is seen edge-on by the camera (Cycles reflects it; SSR reads the front face beside it).
"""
from __future__ import annotations

import os

import bpy
import numpy as np
import pytest

import scenes.cycles_reference as cr
import scenes.ssr_scenes as ss

SAMPLES = 64
DUMP = os.environ.get("HDRIBL_SSR_DUMP")  # a folder: save the images (tuning)


def _hdribl(scene, reflections=True, refraction=True, **kw):
    from test_materials_cycles import _hdribl_render_plain

    s = scene.hdribl
    s.use_ssr_reflections, s.use_ssr_refraction = reflections, refraction
    for k, v in kw.items():
        setattr(s, k, v)
    return _hdribl_render_plain(scene)


def _median(img, ref, mask):
    return float(np.median(cr.relative_error(img[..., :3], ref[..., :3])[mask]))


def _dump(name, **imgs):
    if DUMP:
        np.savez(os.path.join(DUMP, name + ".npz"), **imgs)


def test_mirror_beside_box(addon):
    scene, m = ss.mirror_box(128, 128)
    ref = cr.render_cycles_reference(scene, SAMPLES, 128, 128).astype(np.float64)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    _dump("mirror_box", ref=ref, off=off, on=on, **m)
    box, rest = m["reflected_box"], m["sphere_rest"]
    print(f"reflected box pixels {box.sum()}, rest {rest.sum()}")
    print(f"reflected box median error: off {_median(off, ref, box):.4f} on {_median(on, ref, box):.4f}")
    print(f"rest of sphere: off {_median(off, ref, rest):.4f} on {_median(on, ref, rest):.4f}")
    print(f"box itself: {_median(on, ref, m['box']):.4f}")
    assert box.sum() > 100
    assert _median(off, ref, box) > 0.8  # SSR off shows the probe there (measured 0.953)
    # each switch alone: refraction on, reflections off draws the mirror as off does
    refr_only = _hdribl(scene, False, True)
    assert np.abs(refr_only - off).max() <= 1e-6 * np.abs(off).max()
    assert _median(on, ref, box) < MIRROR_BOUND
    # the rest of the sphere reflects the probe as before (no hit: bit for bit the probe's)
    assert _median(on, ref, rest) <= _median(off, ref, rest) + 1e-4


MIRROR_BOUND = 0.45  # measured 0.304 (off: 0.953); 1.5 x, the remainder being the box's hidden face


def test_glass_before_wall(addon):
    scene, m = ss.glass_wall(128, 128)
    ref = cr.render_cycles_reference(scene, SAMPLES, 128, 128).astype(np.float64)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    _dump("glass_wall", ref=ref, off=off, on=on, **m)
    g = m["glass"]
    print(f"glass pixels {g.sum()}: off {_median(off, ref, g):.4f} on {_median(on, ref, g):.4f}")
    assert g.sum() > 2000
    assert _median(on, ref, g) < GLASS_BOUND


GLASS_BOUND = 0.2  # measured 0.0715 (off: 0.799); ~3 x


def test_glossy_floor(addon):
    scene, m = ss.glossy_floor(128, 96)
    ref = cr.render_cycles_reference(scene, SAMPLES, 128, 96).astype(np.float64)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    _dump("glossy_floor", ref=ref, off=off, on=on, **m)
    b = m["reflected_box"]
    print(f"floor box pixels {b.sum()}: off {_median(off, ref, b):.4f} on {_median(on, ref, b):.4f}; "
          f"rest off {_median(off, ref, m['floor_rest']):.4f} on {_median(on, ref, m['floor_rest']):.4f}")
    assert b.sum() > 500
    assert _median(on, ref, b) < FLOOR_BOUND
    assert _median(on, ref, m["floor_rest"]) < _median(off, ref, m["floor_rest"]) + 0.01


FLOOR_BOUND = 0.5  # measured 0.262 (off: 1.421); ~2 x (four fixed lobe rays against Cycles' lobe)


def test_nothing_to_reflect_is_unchanged(addon):
    """A mirror sphere alone: every ray misses, so SSR on draws the probe's reflection as off
    does (the SSR variant adds 0 x the ray's difference)."""
    scene = ss.lone_mirror(96, 96)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    rel = np.abs(on - off) / np.maximum(np.abs(off), 1e-6)
    print(f"lone mirror: max relative difference {rel.max():.3e}, pixels differing {(on != off).any(-1).sum()}")
    assert rel.max() <= 1e-6


AA_SLACK = 0.05  # measured (64 x 64, 38 pixels): one sample 0.72, supersampled 0.47, jittered 0.45


@pytest.fixture(scope="module")
def small_box(addon):
    scene, m = ss.mirror_box(64, 64)
    ref = cr.render_cycles_reference(scene, SAMPLES, 64, 64).astype(np.float64)
    return scene, m, ref, _hdribl(scene)


@pytest.mark.parametrize("mode", ["SUPERSAMPLE", "JITTER"])
def test_aa_paths(small_box, mode):
    """Supersampling (the pass at k x the size) and jittered passes trace at their own size and
    projection: the reflected box is there, as close to Cycles as with one sample."""
    from hdribl_addon import frames

    scene, m, ref, plain = small_box
    r, s = scene.render, scene.hdribl
    r.engine = "HDRIBL"
    s.aa_mode, s.aa_samples = mode, 4
    frames.capture_images(True)
    try:
        bpy.ops.render.render(scene=scene.name)
    finally:
        r.engine = "CYCLES"
        s.aa_mode = "NONE"
    img = np.asarray(frames.of_scene(scene).last.hdr, np.float64)
    box = m["reflected_box"]
    assert np.isfinite(img).all()
    e_aa, e_one = _median(img, ref, box), _median(plain, ref, box)
    print(f"{mode}: reflected box {box.sum()} px, median error {e_aa:.4f} (one sample {e_one:.4f})")
    assert e_aa < e_one + AA_SLACK
