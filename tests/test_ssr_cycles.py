"""Screen-space reflections and refraction (issue 28) against Cycles in the same process."""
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


def test_glass_before_wall(addon):
    scene, m = ss.glass_wall(128, 128)
    ref = cr.render_cycles_reference(scene, SAMPLES, 128, 128).astype(np.float64)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    _dump("glass_wall", ref=ref, off=off, on=on, **m)
    g = m["glass"]
    print(f"glass pixels {g.sum()}: off {_median(off, ref, g):.4f} on {_median(on, ref, g):.4f}")


def test_glossy_floor(addon):
    scene, m = ss.glossy_floor(128, 96)
    ref = cr.render_cycles_reference(scene, SAMPLES, 128, 96).astype(np.float64)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    _dump("glossy_floor", ref=ref, off=off, on=on, **m)
    b = m["reflected_box"]
    print(f"floor box pixels {b.sum()}: off {_median(off, ref, b):.4f} on {_median(on, ref, b):.4f}; "
          f"rest off {_median(off, ref, m['floor_rest']):.4f} on {_median(on, ref, m['floor_rest']):.4f}")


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
