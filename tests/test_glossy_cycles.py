"""The GLOSSY BRDF (GGX split sum, core/ggx.py) against Cycles in the same process: Principled
BSDF spheres (scenes/cycles_reference.py scene, 96 x 96), the material's ``hdribl.brdf`` left
unset so it is derived from the nodes as a user's material is. Roughness above 0.1 reads the
fitted two-lookup lobe (GLOSSY_FIT, core/ggx_fit.py) instead of the split sum's one lookup
(issue 27 moved that from 0.3 to 0.1: the fit's 0.2 and 0.3 rows, tests/test_glossy_grazing.py).

Before GLOSSY (the report's BRDFs only: a Principled metal rendered as a perfect mirror, a
dielectric as plain diffuse) the issue measured a median error of 50 % for a metal at roughness
0.3 and 3.1 % (7.9 % at the 90th percentile) for a dielectric at roughness 0.15. After:
BOUNDS below (Blender 5.0.1, Cycles 256 spp).
"""
from __future__ import annotations

import bpy
import numpy as np
import pytest

from scenes import cycles_reference as cr
from test_materials_cycles import LUMA, SIZE, _errors, _hdribl_render_plain

SAMPLES = 256
# (name, hdri, metallic, roughness, base colour)
CASES = [
    ("metal_0.3", "forest.exr", 1.0, 0.3, (0.95, 0.64, 0.54)),
    ("metal_0.6", "city.exr", 1.0, 0.6, (0.9, 0.9, 0.9)),
    ("metal_0.45", "courtyard.exr", 1.0, 0.45, (0.95, 0.95, 0.95)),
    ("dielectric_0.15", "forest.exr", 0.0, 0.15, (0.6, 0.3, 0.2)),
    ("dielectric_0.5", "city.exr", 0.0, 0.5, (0.2, 0.4, 0.7)),
    # a Glossy BSDF node (no Fresnel in Cycles), derived as GLOSSY's metal with F0 = Color
    ("glossy_node_0.45", "courtyard.exr", None, 0.45, (0.9, 0.9, 0.9)),
]

# (ratio, median) bounds. The targets (ratio within 3 %, median <= 5 %, <= 2.5 % for
# dielectrics), met by every case. Measured (Blender 5.0.1, Cycles 256 spp; Cycles' own noise
# 1.3-2.5 % median): metal_0.3 1.0032 / 4.3 % (p90 12 %; the split sum before issue 27's 0.3 row of
# the fit: 0.9835 / 4.7 %, p90 18 %); metal_0.45 1.0028 /
# 4.7 % and metal_0.6 0.9850 / 3.9 % with the fitted two-lookup lobe (GLOSSY_FIT, core/ggx_fit.py,
# fitted on other probes than courtyard and city; the split sum gave 1.0233 / 11.7 % and
# 0.9343 / 9.0 %: its n = v = r lobe cannot follow the stretched, off-specular lobe of a rough
# surface seen at an angle); dielectric_0.15 0.9953 / 1.6 % (0.9972 / 1.6 % since issue 27: the
# fit's 0.2 row), dielectric_0.5 0.9939 / 1.3 % (GLOSSY_FIT; split sum 0.9890 / 1.4 %);
# glossy_node_0.45 (a Glossy BSDF node, derived as
# GLOSSY's metal; it was shaded as a perfect mirror before) 1.0041 / 4.8 %.
BOUNDS = {"metal_0.3": (0.03, 0.05), "metal_0.6": (0.03, 0.05), "metal_0.45": (0.03, 0.05),
          "glossy_node_0.45": (0.03, 0.05),
          "dielectric_0.15": (0.01, 0.025), "dielectric_0.5": (0.02, 0.025)}


def _principled(name, metallic, roughness, color):
    mat = bpy.data.materials.new(f"hdribl_glossy_{name}")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    if metallic is None:  # a Glossy BSDF node
        bsdf = nt.nodes.new("ShaderNodeBsdfGlossy")
        bsdf.distribution = "MULTI_GGX"
        bsdf.inputs["Color"].default_value = tuple(color) + (1.0,)
        bsdf.inputs["Roughness"].default_value = roughness
        nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
        return mat
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = tuple(color) + (1.0,)
    bsdf.inputs["Metallic"].default_value = metallic
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["IOR"].default_value = 1.5
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


@pytest.fixture(scope="module")
def renders(addon):
    previous = bpy.context.window.scene if bpy.context.window else None
    out = {}
    try:
        for name, hdri, metallic, roughness, color in CASES:
            scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "DIFFUSE", SIZE, SIZE)
            sphere, = [o for o in scene.objects if o.type == "MESH"]
            sphere.data.materials[0] = _principled(name, metallic, roughness, color)
            scene.world.hdribl.irradiance = "CONVOLUTION"
            ref = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
            out[name] = (_hdribl_render_plain(scene), ref)
    finally:
        if previous is not None:
            bpy.context.window.scene = previous
    return out


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_glossy_matches_cycles(renders, name):
    ours, ref = renders[name]
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    assert count > 2000
    print(f"GLOSSY {name}: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}, "
          f"mean {rel.mean():.4f}")
    ratio_bound, median_bound = BOUNDS[name]
    assert abs(ratio - 1.0) <= ratio_bound
    assert np.median(rel) <= median_bound


@pytest.mark.parametrize("name", ["metal_0.45", "metal_0.6"])
def test_rough_metal_error_is_the_split_sum(renders, name):
    """Where the rough metals' error came from and what closes it: the GGX layer itself,
    integrated exactly over the probe (core/ggx.py specular_reference: Schlick F, height-correlated
    Smith, the same multiple-scattering factor), agrees with Cycles' Principled metal; the split
    sum's n = v = r prefilter times the DFG albedo (fp64, core/ggx.py prefilter) is 9-12 % off it,
    the render (the fitted two-lookup lobe, GLOSSY_FIT) a third of that."""
    from hdribl_addon.core import ggx

    _n, hdri, _metallic, roughness, color = [c for c in CASES if c[0] == name][0]
    ours, ref = renders[name]
    sp = cr.specular_sphere(hdri, roughness, color, SIZE, 6)  # ~450 of the disc's pixels
    exact, idx = sp.exact, sp.idx
    split = sp.albedo * ggx.prefilter(sp.chain, sp.r, roughness)
    cyc, got = ref[idx[:, 0], idx[:, 1], :3], ours[idx[:, 0], idx[:, 1], :3]
    rel = cr.relative_error
    e_cyc, e_split, e_ours = rel(exact, cyc), rel(split, exact), rel(got, exact)
    ratio = (exact @ LUMA).sum() / (cyc @ LUMA).sum()
    print(f"{name}: exact GGX vs Cycles median {np.median(e_cyc):.4f}, ratio {ratio:.4f}; vs exact: split sum "
          f"median {np.median(e_split):.4f}, render {np.median(e_ours):.4f}")
    # measured: exact vs Cycles median 1.05 % / 1.73 % (city 0.6 / courtyard 0.45; Cycles' noise
    # at 256 spp ~1.3-2.5 %), ratio 1.003 / 1.0005; vs exact: split sum 10.3 % / 11.0 %, the
    # render 3.9 % / 4.3 %
    assert np.median(e_cyc) < 0.04 and abs(ratio - 1.0) < 0.02
    assert np.median(e_split) > 3 * np.median(e_cyc)
    assert np.median(e_ours) < 0.5 * np.median(e_split)
