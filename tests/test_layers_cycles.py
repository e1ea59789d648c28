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
            out[name] = (ours, ref, _hdribl_render_plain(scene))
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
    ours, ref, ours_off = renders[name]
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    rel_before, ratio_before, _ = _errors(ours_off, ref)  # the layer dropped, as before issue 27
    print(f"LAYER {name}: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}; "
          f"layer dropped: ratio {ratio_before:.4f}, median {np.median(rel_before):.4f}")
    assert count > 2000
    lo, med = BOUNDS[name]
    assert abs(ratio - 1.0) <= lo
    assert np.median(rel) <= med
    assert np.percentile(rel, 90) <= P90.get(name, 1.0)


# (ratio, median) bounds, about 2x the measured error (Blender 5.0.1, Cycles 128 spp, Cycles'
# noise ~1.5-2.5 % median here); the measurements: docs/measurements.md#principled-layers.
# sheen (Cycles' microfiber LTC, its zonal moments over the irradiance): ratio 0.997, median
# 3.9 %, p90 10.6 % (the Charlie lobe before: 1.123, 7.7 %; Cycles' albedo lit by the irradiance
# E(n) / π: 1.006, 5.6 %, p90 23 %)
BOUNDS = {"coat": (0.04, 0.06), "coat_tint": (0.03, 0.07), "coat_metal": (0.03, 0.08),
          "sheen": (0.03, 0.07), "specular_tint": (0.08, 0.08)}
# p90 bounds: the sheen's 10.6 % (its lobe lit by the irradiance alone: 23 %), 1.5x
P90 = {"sheen": 0.16}


# --- the same layers through a glTF round trip ---------------------------------------------------

# the glTF extensions carry: clearcoat (weight, roughness; its IOR is 1.5, no tint), sheen
# (colour = tint, roughness; weight 1), specular (level and tint)
GLTF_CASES = {
    "coat": ("forest.exr", {"Base Color": (0.6, 0.1, 0.08, 1.0), "Roughness": 0.5, "Coat Weight": 1.0,
                            "Coat Roughness": 0.05}),
    "sheen": CASES["sheen"],
    "specular_tint": CASES["specular_tint"],
}


def _export(mat, path: str) -> None:
    src = cr._new_empty_scene("hdribl_layers_gltf_source")
    obj = bpy.data.objects.new("hdribl_layers_gltf_asset", cr._uv_sphere_mesh("hdribl_layers_gltf_mesh"))
    obj.data.materials.append(mat)
    src.collection.objects.link(obj)
    for sc in bpy.data.scenes:  # the exporter reads every view layer's selection (test_assets_cycles.py)
        for vl in sc.view_layers:
            for o in sc.objects:
                o.select_set(o == obj, view_layer=vl)
    bpy.context.window.scene = src
    assert "FINISHED" in bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", use_selection=True,
                                                   use_active_scene=True)


@pytest.fixture(scope="module")
def gltf_renders(renders, tmp_path_factory):
    """(hdribl render of the imported asset, the Cycles reference of the source material on the
    same sphere (renders: the exported mesh is that sphere), imported and source MaterialData)."""
    previous = bpy.context.window.scene if bpy.context.window else None
    out = {}
    try:
        for name, (hdri, inputs) in GLTF_CASES.items():
            path = str(tmp_path_factory.mktemp("layers_gltf") / f"{name}.glb")
            source = layered_material(f"gltf_{name}", inputs)
            _export(source, path)
            scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "DIFFUSE", SIZE, SIZE, name="hdribl_layers_gltf")
            for o in [o for o in scene.objects if o.type == "MESH"]:
                bpy.data.objects.remove(o)
            bpy.context.window.scene = scene
            assert "FINISHED" in bpy.ops.import_scene.gltf(filepath=path)
            obj, = [o for o in scene.objects if o.type == "MESH"]
            obj.location, obj.rotation_euler, obj.scale = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
            scene.world.hdribl.irradiance = "CONVOLUTION"
            data = bridge.material_data(obj.active_material)
            ref = renders[name][1] if name != "coat" else cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE)
            out[name] = (_hdribl_render_plain(scene), np.asarray(ref, np.float64), data, bridge.material_data(source))
    finally:
        if previous is not None:
            bpy.context.window.scene = previous
    return out


@pytest.mark.parametrize("name", list(GLTF_CASES))
def test_gltf_layers_round_trip(gltf_renders, name):
    ours, ref, data, source = gltf_renders[name]
    assert data.brdf == "GLOSSY" and data.ignored == (), data.ignored
    a, b = data.layers, source.layers
    for f in ("coat_weight", "coat_roughness", "sheen_weight", "sheen_roughness"):
        assert getattr(a, f) == pytest.approx(getattr(b, f), abs=1e-3), f
    assert a.sheen_tint == pytest.approx(b.sheen_tint, abs=2e-3)
    # the importer may move the level into the tint (level 1, tint k -> level 0.5, tint 2 k): the
    # same F0 = F0(ior) 2 level k
    assert np.multiply(a.specular_tint, data.specular) == pytest.approx(np.multiply(b.specular_tint, source.specular),
                                                                        abs=2e-3)
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    print(f"GLTF LAYER {name}: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}")
    assert count > 2000
    lo, med = BOUNDS[name]
    assert abs(ratio - 1.0) <= lo
    assert np.median(rel) <= med


def test_layers_off_are_the_identical_image(addon, monkeypatch):
    """A plain Principled material (no layer) renders the image it rendered before the layers:
    its variant compiles no layer code (no PRINCIPLED_LAYERS, no layer rows), and the layer
    hooks at their neutral values (every layer compiled, weights 0, tints white) are the
    identity to the bit."""
    from hdribl_addon.core.layers import PrincipledLayers
    from hdribl_addon.gpu import materials as gm

    hdri, inputs = CASES["specular_tint"]
    scene, sphere = sphere_scene(hdri, layered_material("plain", without_layer("specular_tint", inputs)))
    data = bridge.material_data(sphere.active_material)
    assert data.brdf == "GLOSSY" and data.layers is None
    spec = gm.mesh_spec(data)
    assert not any(k.startswith(("PRINCIPLED", "LAYER")) for k, _v in spec.defines) and "layer[" not in spec.typedef
    plain = _hdribl_render_plain(scene)
    neutral = PrincipledLayers()
    monkeypatch.setattr(gm, "layered", lambda m: neutral if m.brdf == "GLOSSY" else None)
    monkeypatch.setattr(gm, "layer_defines", lambda m: [("PRINCIPLED_LAYERS", 1), ("LAYER_COAT", 1), ("LAYER_SHEEN", 1),
                                                        ("LAYER_SPEC_TINT", 1)] if m.brdf == "GLOSSY" else [])
    assert "LAYER_COAT" in dict(gm.mesh_spec(data).defines)
    hooked = _hdribl_render_plain(scene)
    assert np.isfinite(plain).all() and np.array_equal(plain, hooked)


def test_coat_normal_matches_cycles(addon):
    """The coat's own normal (a Normal Map on Coat Normal, the base's Normal unlinked): the coat
    reflects along the mapped normal, the base below keeps the smooth one."""
    import texture_scenes as ts
    from test_texture_inputs_cycles import _slopes

    hdri, inputs = CASES["coat"]
    mat = layered_material("coat_normal", dict(inputs, **{"Base Color": (0.05, 0.05, 0.08, 1.0)}))
    nt = mat.node_tree
    bsdf = nt.nodes.get("Principled BSDF")
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(ts.image_node(nt, ts.image("hdribl_coat_slopes", _slopes())).outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], bsdf.inputs["Coat Normal"])
    data = bridge.material_data(mat)
    assert data.ignored == () and data.graph.names == ("coat_normal",) and data.layers.coat
    scene, sphere = sphere_scene(hdri, mat)
    sphere.data = ts.uv_sphere_with_uvs()
    sphere.data.materials.append(mat)
    ours = _hdribl_render_plain(scene)
    ref = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
    nt.links.remove(nm.outputs["Normal"].links[0])  # the coat on the smooth normal, as before
    smooth = _hdribl_render_plain(scene)
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    rel_s, ratio_s, _ = _errors(smooth, ref)
    print(f"LAYER coat_normal: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}; "
          f"smooth coat: ratio {ratio_s:.4f}, median {np.median(rel_s):.4f}")
    assert count > 2000
    # measured (Blender 5.0.1, forest, 128 spp): ratio 0.961, median 3.9 %, p90 11 %; the coat on
    # the smooth normal (Coat Normal not followed, as before): 1.025, 11.5 %. Bounds 2x.
    assert abs(ratio - 1.0) <= 0.08 and np.median(rel) <= 0.08


def test_what_principled_does_not_model_is_named(addon):
    inputs = {"Metallic": 1.0, "Roughness": 0.4, "Subsurface Weight": 0.3, "Anisotropic": 0.5,
              "Thin Film Thickness": 120.0, "Specular Tint": (1.0, 0.5, 0.5, 1.0)}
    data = bridge.material_data(layered_material("unmodelled", inputs))
    text = " | ".join(data.ignored)
    for what in ("subsurface not modelled", "anisotropy not modelled", "thin film not modelled",
                 "Specular Tint on metal: F82 tint not modelled"):
        assert what in text, (what, text)
    assert len(data.ignored) == 4


def test_sheen_under_a_coat_normal_is_named(addon):
    """Cycles tilts the sheen's normal towards a linked Coat Normal by the coat weight; hdribl's
    sheen keeps the Normal, and says so (the same material without the coat: no note)."""
    nodes = {"Sheen Weight": 1.0, "Coat Weight": 0.5}
    for inputs, named in ((nodes, True), (dict(nodes, **{"Coat Weight": 0.0}), False)):
        mat = layered_material("sheen_coat_normal", inputs)
        nt = mat.node_tree
        nm = nt.nodes.new("ShaderNodeNormalMap")
        nt.links.new(nm.outputs["Normal"], nt.nodes.get("Principled BSDF").inputs["Coat Normal"])
        text = " | ".join(bridge.material_data(mat).ignored)
        assert ("Sheen under a Coat Normal" in text) == named, text
