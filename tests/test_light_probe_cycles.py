"""A sphere in a closed room with a Light Probe > Sphere against Cycles (issue 28, item 3;
scenes/light_probe_room.py): the walls are pure emitters, so Cycles' image is what the sphere
reflects (MIRROR, GLOSSY) and receives (DIFFUSE) from the room. Without the probe hdribl shows the world
outside the room; with it, the room captured from the probe's position, parallax-corrected to
the room's box (mirror) and its irradiance (diffuse: taken at the probe's centre, 0.8 above the
sphere's, which is what is left of the error: EEVEE's sphere probes do the same).

Measured at 64 x 64 (Cycles: mirror 16 spp, exact here, every sample of a pixel hits the same
uniform wall; diffuse and glossy 64 spp, ~4 % noise per pixel), the per-pixel relative error (RGB L1) over
the sphere's pixels (fp64 ray-sphere), probe off -> on; see the constants below.
"""
from __future__ import annotations

import numpy as np
import pytest

import scenes.cycles_reference as cr
import scenes.light_probe_room as room

W = H = 64
SAMPLES = {"MIRROR": 16, "DIFFUSE": 64, "GLOSSY": 64}


def sphere_pixels(scene):
    """(mask of the sphere's pixels, their world normals), rows bottom-up, fp64 camera rays."""
    cam = scene.camera
    x = ((np.arange(W) + 0.5) / W - 0.5) * cr.SENSOR_MM
    xx, yy = np.meshgrid(x, x * H / W)
    m = np.array(cam.matrix_basis, np.float64)
    d = np.stack([xx, yy, np.full_like(xx, -cr.FOCAL_MM)], -1) @ m[:3, :3].T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = m[:3, 3] - np.asarray(room.SPHERE_CENTER)
    b = d @ o
    disc = b * b - (o @ o - room.SPHERE_RADIUS ** 2)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    n = (o + t[..., None] * d) / room.SPHERE_RADIUS
    return disc > 0, n


_CACHE: dict = {}


def _renders(material):
    from test_materials_cycles import _hdribl_render_plain

    if material not in _CACHE:
        scene = room.make_room_scene(material, W, H, name=f"hdribl_lp_room_{material.lower()}")
        ref = cr.render_cycles_reference(scene, SAMPLES[material], W, H).astype(np.float64)
        on = _hdribl_render_plain(scene)
        scene.hdribl.use_light_probes = False
        off = _hdribl_render_plain(scene)
        _CACHE[material] = (sphere_pixels(scene), ref, on, off)
    return _CACHE[material]


# (median bound with the probe, p90 bound with it, median without it at least): measured
#   MIRROR   median 0.826 -> 2.2e-8, p90 2.33 -> 8.2e-8 over 2590 pixels (fp32 rounding: a uniform
#            wall's radiance through the FP32 cube; the walls' edges land on the same pixels)
#   DIFFUSE  median 0.733 -> 0.087, p90 1.81 -> 0.202 (the irradiance at the probe's centre
#            against each point's own; Cycles' noise ~0.04)
#   GLOSSY   (a metal of roughness 0.15: the local probe's GGX levels) median 0.79 -> 0.018,
#            p90 2.15 -> 0.082
BOUNDS = {"MIRROR": (1e-6, 1e-6, 0.5), "DIFFUSE": (0.12, 0.27, 0.5), "GLOSSY": (0.04, 0.16, 0.5)}


@pytest.mark.parametrize("material", ["MIRROR", "DIFFUSE", "GLOSSY"])
def test_sphere_in_room_matches_cycles(addon, material):
    (mask, _n), ref, on, off = _renders(material)
    assert mask.sum() > 1500
    e_on = cr.relative_error(on[..., :3], ref[..., :3])[mask]
    e_off = cr.relative_error(off[..., :3], ref[..., :3])[mask]
    print(f"{material}: median {np.median(e_off):.4f} -> {np.median(e_on):.3g}, "
          f"p90 {np.percentile(e_off, 90):.4f} -> {np.percentile(e_on, 90):.3g} over {mask.sum()} pixels")
    med, p90, off_at_least = BOUNDS[material]
    assert np.median(e_on) < med and np.percentile(e_on, 90) < p90
    assert np.median(e_off) > off_at_least  # the probe is what closes the gap
    # the walls themselves (pure emitters, seen directly) are the same with and without it
    assert np.array_equal(on[~mask], off[~mask])


def test_underside_lit_by_bright_floor(addon):
    """The diffuse sphere's underside (normals within 60 degrees of down) receives the floor's
    light: its mean luminance against Cycles', measured 0.347 without the probe (the world's
    ground under a closed room) -> 0.733 with it (the floor seen from the probe's centre, 0.8
    above the sphere's, fills less of the sky than it does for the underside itself)."""
    (mask, n), ref, on, off = _renders("DIFFUSE")
    under = mask & (n[..., 2] < -0.5)
    assert under.sum() > 80
    luma = np.array([0.2126, 0.7152, 0.0722])
    r_on = (on[..., :3] @ luma)[under].mean() / (ref[..., :3] @ luma)[under].mean()
    r_off = (off[..., :3] @ luma)[under].mean() / (ref[..., :3] @ luma)[under].mean()
    print(f"underside: {under.sum()} pixels, mean luminance over Cycles' {r_off:.3f} -> {r_on:.3f}")
    assert 0.65 < r_on < 1.1 and r_off < 0.45
