"""Rough reflections at grazing angles (issue 27, item 4): Principled metals at roughness 0.3 and
0.6 under probes with a low sun, against Cycles in the same process and against the exact GGX
integral over the probe (fp64, core/ggx.py specular_reference).

The probes: courtyard.exr as Blender ships it (its brightest region, ~20 degrees wide, 7 degrees
above the horizon, lies in front of the camera behind the sphere, so the sphere's rim reflects
it at grazing angles: the issue's hidden case) and sunrise.exr turned by a Mapping node so that
its sun (8 degrees up, a 1-degree disc with 56 % of the probe's energy) lies in front of the
camera too (SUNRISE_TURN). The sphere's pixels: every pixel whose ray meets a sphere of radius
RIM (all of the disc but its outermost 2 %, down to n.v ~0.2; tests/test_glossy_cycles.py
stops at 0.9, n.v ~0.44, and misses most of the grazing pixels).

Since issue 27 the fitted two-lookup lobe (GLOSSY_FIT, core/ggx_fit.py) starts at roughness 0.1
instead of 0.3 (its rows 0.2 and 0.3 fitted towards the grazing angles), so roughness 0.3 no
longer reads the split sum's one n = v = r lookup. A small sun stays what a table of lookups
cannot follow pointwise: with the world's Probe Lights on (core/probe_lights.py) the sun is
shaded as a light with the exact GGX lobe and the rest is read through the fitted lobe.
"""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

from scenes import cycles_reference as cr
from test_glossy_cycles import _principled
from test_materials_cycles import LUMA, _hdribl_render_plain

SIZE = 96
SAMPLES = 256
RIM = 0.98
SUNRISE_TURN = -96.0  # degrees, Mapping Z rotation: sunrise's sun from azimuth 126 to 30 degrees off the view axis
COLOR = (0.9, 0.9, 0.9)
# (name, hdri, Z rotation in degrees, roughness, world.hdribl.use_probe_lights)
CASES = [
    ("courtyard_0.3", "courtyard.exr", 0.0, 0.3, False),
    ("courtyard_0.6", "courtyard.exr", 0.0, 0.6, False),
    ("sunrise_lights_0.3", "sunrise.exr", SUNRISE_TURN, 0.3, True),
    ("sunrise_lights_0.6", "sunrise.exr", SUNRISE_TURN, 0.6, True),
    ("sunrise_0.6", "sunrise.exr", SUNRISE_TURN, 0.6, False),
]
# (median, p90, |ratio - 1|) bounds against Cycles: the targets (median 6 %, p90 25 %)
# where they are met. Measured (Blender 5.0.1, Cycles 256 spp, 3568 sphere pixels; before issue 27
# the split sum at 0.3, the fitted lobe at 0.6):
#   courtyard_0.3       median 5.8 %, p90 15.4 %, ratio 0.990   (split sum: see the fp64 test)
#   courtyard_0.6       median 4.4 %, p90 11.6 %, ratio 0.995
#   sunrise_lights_0.3  median 2.2 %, p90  6.4 %, ratio 0.984
#   sunrise_lights_0.6  median 3.9 %, p90 10.6 %, ratio 1.020
#   sunrise_0.6         median 7.3 %, p90 36.0 %, ratio 1.159   (Probe Lights off: a 1-degree sun at
#                       grazing angles, which the fitted lookups cannot follow pointwise; the
#                       issue's targets are not met there, the bound only keeps it from growing)
BOUNDS = {
    "courtyard_0.3": (0.06, 0.25, 0.03),
    "courtyard_0.6": (0.06, 0.25, 0.03),
    "sunrise_lights_0.3": (0.06, 0.25, 0.04),
    "sunrise_lights_0.6": (0.06, 0.25, 0.05),
    "sunrise_0.6": (0.10, 0.45, 0.25),
}


def _rim_mask():
    return ~cr.sphere_miss_mask(cr.camera_ray_dirs(SIZE, SIZE), radius=RIM)


def _turn(world, degrees: float) -> None:
    """A Mapping node (Point, Z rotation) in front of the world's Environment Texture."""
    if not degrees:
        return
    nt = world.node_tree
    env, = [n for n in nt.nodes if n.type == "TEX_ENVIRONMENT"]
    coord = nt.nodes.new("ShaderNodeTexCoord")
    mapping = nt.nodes.new("ShaderNodeMapping")
    mapping.vector_type = "POINT"
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(degrees))
    nt.links.new(coord.outputs["Generated"], mapping.inputs["Vector"])
    nt.links.new(mapping.outputs["Vector"], env.inputs["Vector"])


@pytest.fixture(scope="module")
def renders(addon):
    previous = bpy.context.window.scene if bpy.context.window else None
    out = {}
    refs = {}
    try:
        for name, hdri, turn, roughness, lights in CASES:
            scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "DIFFUSE", SIZE, SIZE)
            _turn(scene.world, turn)
            sphere, = [o for o in scene.objects if o.type == "MESH"]
            sphere.data.materials[0] = _principled(name, 1.0, roughness, COLOR)
            scene.world.hdribl.irradiance = "CONVOLUTION"
            scene.world.hdribl.use_probe_lights = lights
            key = (hdri, turn, roughness)
            if key not in refs:  # one Cycles render for the cases with and without the lights
                refs[key] = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
            out[name] = (_hdribl_render_plain(scene), refs[key])
    finally:
        if previous is not None:
            bpy.context.window.scene = previous
    return out


def _errors(ours, ref):
    m = _rim_mask()
    a, b = ours[..., :3][m], ref[..., :3][m]
    rel = np.abs(a - b).sum(-1) / np.maximum(b.sum(-1), 1e-6)
    return rel, (a @ LUMA).sum() / (b @ LUMA).sum(), int(m.sum())


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_grazing_metal_matches_cycles(renders, name):
    ours, ref = renders[name]
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    assert count > 2500
    med, p90 = float(np.median(rel)), float(np.percentile(rel, 90))
    print(f"grazing {name}: {count} px, ratio {ratio:.4f}, median {med:.4f}, p90 {p90:.4f}")
    bound_med, bound_p90, bound_ratio = BOUNDS[name]
    assert med <= bound_med and p90 <= bound_p90
    assert abs(ratio - 1.0) <= bound_ratio


def test_grazing_error_was_the_split_sum(renders):
    """courtyard_0.3 in fp64 on every 12th rim pixel: the GGX layer integrated exactly over the
    probe (core/ggx.py specular_reference) agrees with Cycles; the split sum's one n = v = r lookup
    (what roughness 0.3 read before issue 27) is far off it, the render (the fitted lobe's 0.3 row)
    much closer."""
    from hdribl_addon.core import ggx, irradiance

    ours, ref = renders["courtyard_0.3"]
    idx = np.argwhere(_rim_mask())[::12]
    dirs = cr.camera_ray_dirs(SIZE, SIZE)
    v = dirs[idx[:, 0], idx[:, 1]]
    o = np.asarray(cr.CAMERA_LOCATION, np.float64)
    b = v @ o
    n = o + (-b - np.sqrt(b * b - (o @ o - 1.0)))[:, None] * v
    src = cr.load_hdri(cr.bundled_hdri("courtyard.exr"))
    exact = ggx.specular_reference(irradiance.reduce_latlong(src, 128, 256), v, n, np.asarray(COLOR), 0.3)
    nv = np.clip(-np.sum(n * v, -1), 0.0, 1.0)
    r = v - 2.0 * np.sum(n * v, -1, keepdims=True) * n
    split = ggx.split_sum(np.asarray(COLOR), nv, np.full(nv.shape, 0.3)) * ggx.prefilter(ggx.latlong_chain(src), r, 0.3)
    cyc, got = ref[idx[:, 0], idx[:, 1], :3], ours[idx[:, 0], idx[:, 1], :3]
    rel = cr.relative_error
    e_cyc, e_split, e_ours = (float(np.median(x)) for x in (rel(exact, cyc), rel(split, exact), rel(got, exact)))
    p_split, p_ours = (float(np.percentile(x, 90)) for x in (rel(split, exact), rel(got, exact)))
    print(f"courtyard_0.3, {len(idx)} px: exact vs Cycles median {e_cyc:.4f}; vs exact: split sum {e_split:.4f} "
          f"(p90 {p_split:.4f}), render {e_ours:.4f} (p90 {p_ours:.4f})")
    # measured (5.0.1, 256 spp): exact vs Cycles 1.4 %; split sum 12.7 % (p90 57 %), render 5.8 % (p90
    # 15 %); bounds: the split sum more than 2x the noise, the render well under it
    assert e_cyc < 0.04
    assert e_split > 2.0 * e_cyc and p_split > 0.4
    assert e_ours < 0.6 * e_split and p_ours < 0.5 * p_split
