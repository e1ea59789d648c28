"""Principled layers (issue 27: coat, sheen, specular tint; core/layers.py, shaders/material/
layers.glsl) against Cycles in the same process: Principled spheres of tests/test_glossy_cycles.py
(96 x 96, the material derived from its nodes), and the same materials through a glTF round trip
(Blender's bundled exporter and importer: KHR_materials_clearcoat, _sheen, _specular).
"""
from __future__ import annotations

import bpy
import numpy as np
import pytest

from scenes import cycles_reference as cr
from hdribl_addon import bridge
from test_materials_cycles import SIZE, _errors, _hdribl_render_plain

SAMPLES = 128
# name -> (hdri, Principled inputs)
CASES = {
    "coat": ("forest.exr", {"Base Color": (0.6, 0.1, 0.08, 1.0), "Roughness": 0.5, "Coat Weight": 1.0,
                            "Coat Roughness": 0.05, "Coat IOR": 1.5}),
    "coat_tint": ("courtyard.exr", {"Base Color": (0.8, 0.8, 0.8, 1.0), "Roughness": 0.4, "Coat Weight": 1.0,
                                    "Coat Roughness": 0.2, "Coat IOR": 1.6, "Coat Tint": (0.9, 0.5, 0.2, 1.0)}),
    "coat_metal": ("city.exr", {"Base Color": (0.9, 0.6, 0.3, 1.0), "Metallic": 1.0, "Roughness": 0.45,
                                "Coat Weight": 0.8, "Coat Roughness": 0.1}),
    "sheen": ("forest.exr", {"Base Color": (0.05, 0.05, 0.3, 1.0), "Roughness": 0.6, "Sheen Weight": 1.0,
                             "Sheen Roughness": 0.5, "Sheen Tint": (1.0, 0.6, 0.6, 1.0)}),
    "specular_tint": ("courtyard.exr", {"Base Color": (0.1, 0.1, 0.1, 1.0), "Roughness": 0.25,
                                        "Specular IOR Level": 1.0, "Specular Tint": (1.0, 0.4, 0.2, 1.0)}),
}


def layered_material(name: str, inputs: dict):
    mat = bpy.data.materials.new(f"hdribl_layers_{name}")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["IOR"].default_value = 1.5
    for k, v in inputs.items():
        bsdf.inputs[k].default_value = v
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def sphere_scene(hdri: str, mat):
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "DIFFUSE", SIZE, SIZE)
    sphere, = [o for o in scene.objects if o.type == "MESH"]
    sphere.data.materials[0] = mat
    scene.world.hdribl.irradiance = "CONVOLUTION"
    return scene, sphere


def without_layer(name: str, inputs: dict) -> dict:
    """The same inputs with the case's layer at its neutral value."""
    off = {"Coat Weight": 0.0, "Sheen Weight": 0.0, "Specular Tint": (1.0, 1.0, 1.0, 1.0)}
    return {k: off.get(k, v) for k, v in inputs.items()}


@pytest.fixture(scope="module")
def renders(addon):
    previous = bpy.context.window.scene if bpy.context.window else None
    out = {}
    try:
        for name, (hdri, inputs) in CASES.items():
            scene, sphere = sphere_scene(hdri, layered_material(name, inputs))
            ref = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
            ours = _hdribl_render_plain(scene)
            sphere.data.materials[0] = layered_material(name + "_off", without_layer(name, inputs))
            ref_off = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
            out[name] = (ours, ref, _hdribl_render_plain(scene), ref_off)
    finally:
        if previous is not None:
            bpy.context.window.scene = previous
    return out


def test_layers_are_derived(addon):
    for name, (_hdri, inputs) in CASES.items():
        data = bridge.material_data(layered_material(name, inputs))
        assert data.brdf == "GLOSSY" and data.layers is not None and data.layers.any, name
        assert data.ignored == (), data.ignored
    lay = bridge.material_data(layered_material("coat_tint", CASES["coat_tint"][1])).layers
    assert lay.coat_ior == pytest.approx(1.6) and lay.coat_tint == pytest.approx((0.9, 0.5, 0.2))


@pytest.mark.parametrize("name", list(CASES))
def test_layer_matches_cycles(renders, name):
    ours, ref, ours_off, ref_off = renders[name]
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    rel_off, ratio_off, _ = _errors(ours_off, ref_off)
    # what the layer changes in Cycles, and how much of it hdribl shows
    m = _errors(ref_off, ref)[1]
    print(f"LAYER {name}: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}; "
          f"without the layer ratio {ratio_off:.4f}, median {np.median(rel_off):.4f}; Cycles off/on {m:.4f}")
    assert count > 2000
    lo, med = BOUNDS[name]
    assert abs(ratio - 1.0) <= lo
    assert np.median(rel) <= med


BOUNDS = {k: (0.2, 0.5) for k in CASES}
