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
