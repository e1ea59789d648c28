"""Texture inputs without Cycles: the fp64 statements of core/textures.py on analytic cases,
what the bridge (bridge/materials.py) follows and names as ignored, the shader variants it leads to
(only what a material links), tangents and named UV maps from the mesh, one GPU texture per
image, and the ignored-input line in the render report and the material panel."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

import texture_scenes as ts
from hdribl_addon import bridge
from hdribl_addon.core import textures as core_tex
from hdribl_addon.gpu import materials, pipeline


# --- core/textures.py: analytic cases ----------------------------------------------------------

def _map_uv(kind, loc=(0, 0, 0), rot=(0, 0, 0), scale=(1, 1, 1), uv=(0.3, 0.7)):
    return core_tex.apply_uv_affine(core_tex.uv_affine(core_tex.mapping_matrix(kind, loc, rot, scale)),
                                    np.array(uv))


def test_mapping_analytic():
    u, v = 0.3, 0.7
    assert np.allclose(_map_uv("POINT", scale=(2, 3, 1)), (2 * u, 3 * v))
    assert np.allclose(_map_uv("POINT", rot=(0, 0, math.pi / 2)), (-v, u))  # +90 degrees about Z
    assert np.allclose(_map_uv("POINT", loc=(0.5, -1, 7)), (u + 0.5, v - 1))
    assert np.allclose(_map_uv("VECTOR", loc=(0.5, -1, 7), scale=(2, 2, 2)), (2 * u, 2 * v))  # no location
    assert np.allclose(_map_uv("TEXTURE", loc=(0.5, 0, 0), scale=(2, 4, 1)), ((u - 0.5) / 2, v / 4))
    # TEXTURE undoes POINT (same location, rotation, scale)
    args = ((0.2, -0.4, 0.1), (0.3, -0.2, 1.1), (1.5, 0.5, 2.0))
    both = core_tex.compose(core_tex.mapping_matrix("TEXTURE", *args), core_tex.mapping_matrix("POINT", *args))
    assert np.allclose(both, np.eye(3, 4))
    # a zero scale component divides to 0 (Blender's safe_divide), never to inf / NaN
    assert np.allclose(_map_uv("TEXTURE", scale=(0, 1, 1)), (0.0, v))
    with pytest.raises(ValueError):
        core_tex.mapping_matrix("NORMAL", *args)
    # a Mapping with its Vector unlinked maps (0, 0, 0): only the location is left
    a = core_tex.uv_affine(core_tex.mapping_matrix("POINT", (0.25, 0.5, 0), (0, 0, 1), (3, 3, 3)), True)
    assert np.allclose(core_tex.apply_uv_affine(a, np.array([[0.9, 0.1], [0.2, 0.3]])), (0.25, 0.5))


def test_normal_map_analytic():
    t, n = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    assert np.allclose(core_tex.normal_map([0.5, 0.5, 1.0], t, 1.0, n), n)  # the flat colour
    assert np.allclose(core_tex.normal_map([1.0, 0.5, 0.5], t, 1.0, n), t)  # +x: the tangent
    assert np.allclose(core_tex.normal_map([0.5, 1.0, 0.5], t, 1.0, n), (0, 1, 0))  # +y: N x T
    assert np.allclose(core_tex.normal_map([0.5, 1.0, 0.5], t, -1.0, n), (0, -1, 0))  # sign flips it
    slope = core_tex.normal_map([0.75, 0.5, 1.0], t, 1.0, n)
    assert np.allclose(slope, np.array([0.5, 0, 1]) / math.sqrt(1.25))
    assert np.allclose(core_tex.normal_map([0.75, 0.5, 1.0], t, 1.0, n, 0.0), n)  # strength 0
    half = core_tex.normal_map([0.75, 0.5, 1.0], t, 1.0, n, 0.5)
    assert np.allclose(half, (n + 0.5 * (slope - n)) / np.linalg.norm(n + 0.5 * (slope - n)))


def test_channels_and_bilinear():
    px = np.array([0.2, 0.5, 0.8, 0.4])
    assert core_tex.channel(px, "G") == 0.5 and core_tex.channel(px, "A") == 0.4
    assert abs(core_tex.channel(px, "LUMA") - (0.2126 * 0.2 + 0.7152 * 0.5 + 0.0722 * 0.8)) < 1e-12
    img = np.arange(8.0).reshape(2, 4, 1)  # rows bottom-up: row 0 = v near 0
    assert np.allclose(core_tex.sample_bilinear_repeat(img, np.array([0.125, 0.25])), 0.0)  # texel centre
    assert np.allclose(core_tex.sample_bilinear_repeat(img, np.array([0.25, 0.25])), 0.5)  # between 0 and 1
    assert np.allclose(core_tex.sample_bilinear_repeat(img, np.array([1.125, 1.25])), 0.0)  # repeat
    assert np.allclose(core_tex.sample_bilinear_repeat(img, np.array([0.0, 0.25])), 1.5)  # wraps 3 -> 0


# --- the bridge ----------------------------------------------------------------------------------

def _full_material(img, name="hdribl_full"):
    """Every followed input linked, as a glTF import links them: base colour, roughness (the
    Green of a Separate Color), metallic (its Blue), emission, alpha (the Alpha output), a
    normal map (its tangents from "Second" too), all on the UV map "Second" through a UV Map
    node."""
    mat, nt, bsdf, _out = ts.principled(name)
    uv = nt.nodes.new("ShaderNodeUVMap")
    uv.uv_map = "Second"
    tex = ts.image_node(nt, img, uv.outputs["UV"])
    sep = nt.nodes.new("ShaderNodeSeparateColor")
    nt.links.new(tex.outputs["Color"], sep.inputs["Color"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    nt.links.new(sep.outputs["Green"], bsdf.inputs["Roughness"])
    nt.links.new(sep.outputs["Blue"], bsdf.inputs["Metallic"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Emission Color"])
    bsdf.inputs["Emission Strength"].default_value = 2.0
    nt.links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nm.inputs["Strength"].default_value = 0.7
    nm.uv_map = "Second"
    nt.links.new(ts.image_node(nt, img, uv.outputs["UV"]).outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    mat.alpha_threshold = 0.3
    return mat


def test_every_followed_input(addon):
    img = ts.image("hdribl_full_tex", np.full((4, 4, 4), 0.5))
    m = bridge.material_data(_full_material(img))
    assert m.ignored == (), m.ignored
    assert m.brdf == "GLOSSY"
    g = m.graph
    assert g.names == ("color", "roughness", "metallic", "emission", "alpha", "normal")
    assert g.uv_maps == ("Second",) and g.tangent_map == "Second" and g.attributes == ()
    assert len(m.images()) == 1  # one image, one key: both Image Texture nodes read it at one UV
    # the channels: Separate Color's Green and Blue, the Alpha output, the Normal Map's strength
    sep = [n for n in g.nodes if n.op == "SEPARATE_COLOR"]
    assert len(sep) == 1 and (g.output("roughness"), g.output("metallic")) == (("n", g.nodes.index(sep[0]), 1),
                                                                              ("n", g.nodes.index(sep[0]), 2))
    tex = next(i for i, n in enumerate(g.nodes) if n.op == "TEX_IMAGE")
    assert g.output("alpha") == ("n", tex, 1) and g.output("color") == g.output("emission") == ("n", tex, 0)
    nmap, = [n for n in g.nodes if n.op == "NORMAL_MAP"]
    assert g.consts[nmap.args[0][1]] == pytest.approx((0.7,))
    assert (m.emission_strength, m.alpha_threshold) == (2.0, pytest.approx(0.3))
    spec = materials.mesh_spec(m)
    defines = dict(spec.defines)
    for d in ("GRAPH_COLOR", "GRAPH_ROUGHNESS", "GRAPH_METALLIC", "GRAPH_EMISSION", "GRAPH_ALPHA", "GRAPH_NORMAL",
              "MATERIAL_BLOCK", "EMISSION", "USE_GRAPH", "GRAPH_UV0", "GRAPH_TANGENT"):
        assert d in defines, d
    assert [name for _s, _t, name in spec.vertex_in] == ["pos", "nor", "uv0", "tan"]
    assert [name for _s, _t, name in spec.samplers][-1] == "img0"
    block = materials.material_block(m)
    assert block.size % 4 == 0 and block[0:3].tolist() == [2.0, 2.0, 2.0]  # strength x the graph's colour
    assert block[4] == pytest.approx(0.3)  # the alpha threshold, then the graph's constants
    assert block[8:].tolist() == pytest.approx([0.7, 0.0, 0.0, 0.0])  # the one constant: the strength


def test_untextured_material_compiles_nothing_extra(addon):
    """A material that links no texture and does not emit: the variant it had before texture
    inputs (no UV or tangent attribute, no MaterialBlock, no texture sampler)."""
    mat, _nt, _bsdf, _out = ts.principled("hdribl_plain_glossy", metallic=1.0, roughness=0.4)
    m = bridge.material_data(mat)
    spec = materials.mesh_spec(m)
    names = {d for d, _v in spec.defines}
    assert not names & {"USE_GRAPH", "MATERIAL_BLOCK", "EMISSION", "GRAPH_COLOR", "GRAPH_NORMAL"}
    assert len(spec.vertex_in) == 2 and len(spec.uniform_bufs) == 1
    assert not any(n.startswith("img") for _s, _t, n in spec.samplers)
    assert not any(src.startswith("graph_") or src == "node_ops.glsl" for src in spec.sources)
    assert materials.material_block(m) is None and bridge.mesh_requests((m,)) == ()
    # a plain emission adds the block (its colour x strength) and nothing else
    _mat2, _nt2, bsdf2, _ = ts.principled("hdribl_plain_emit")
    bsdf2.inputs["Emission Color"].default_value = (1.0, 0.5, 0.25, 1.0)
    bsdf2.inputs["Emission Strength"].default_value = 4.0
    e = bridge.material_data(_mat2)
    assert "EMISSION" in dict(materials.mesh_spec(e).defines) and len(materials.mesh_spec(e).vertex_in) == 2
    assert materials.material_block(e)[0:3].tolist() == [4.0, 2.0, 1.0]


def test_tangents_and_named_uv_maps(addon):
    img = ts.image("hdribl_tan_tex", np.full((4, 4, 4), 0.5))
    me = ts.plane_mesh("hdribl_tan_plane")
    second = me.uv_layers.new(name="Second")
    for loop in second.data:
        loop.uv = (loop.uv[1], loop.uv[0])  # u and v swapped: the tangent is +Y, the sign -1
    m = bridge.material_data(_full_material(img, "hdribl_tan_mat"))
    requests = bridge.mesh_requests((m,))
    assert requests == ((0, ("Second",), "Second", ()),)
    data = bridge.mesh_arrays(me, "plane", 0, requests)
    extra = data.slot_attributes(0, 0, 6)
    assert sorted(extra) == ["tan", "uv0"]
    assert np.allclose(extra["uv0"], data.uvs[:, ::-1])  # the named map, not the default one
    assert np.allclose(extra["tan"], (0.0, 1.0, 0.0, -1.0), atol=1e-6)
    default = bridge.mesh_arrays(me, "plane", 0, ((0, ("",), "", ()),))
    assert np.allclose(default.slot_attributes(0, 0, 6)["tan"], (1.0, 0.0, 0.0, 1.0), atol=1e-6)
    # "UVMap" is this mesh's active render map: the same layer as "" (Cycles resolves a named
    # map to the mesh's layer of that name, an unnamed one to the active render map)
    named = bridge.mesh_arrays(me, "plane", 0, ((0, ("UVMap",), "UVMap", ()),))
    assert np.array_equal(named.slot_attributes(0, 0, 6)["uv0"], default.slot_attributes(0, 0, 6)["uv0"])
    assert np.array_equal(named.tangents["UVMap"], default.tangents[""])
    # a name the mesh lacks reads the default map too
    missing = bridge.mesh_arrays(me, "plane", 0, ((0, ("Nope",), "Nope", ()),))
    assert np.array_equal(missing.slot_attributes(0, 0, 6)["tan"], default.tangents[""])
    assert bridge.mesh_arrays(me, "plane", 0).tangents == {}  # asked for nothing: no tangents
    # an n-gon (Blender's MikkTSpace refuses it): per-triangle tangents from the UVs
    ngon = bpy.data.meshes.new("hdribl_ngon")
    ngon.from_pydata([(math.cos(a), math.sin(a), 0) for a in np.linspace(0, 2 * math.pi, 6)[:-1]], [],
                     [tuple(range(5))])
    layer = ngon.uv_layers.new(name="UVMap")
    for li, loop in enumerate(ngon.loops):
        co = ngon.vertices[loop.vertex_index].co
        layer.data[li].uv = (0.5 + 0.5 * co.x, 0.5 + 0.5 * co.y)
    tan = bridge.mesh_arrays(ngon, "ngon", 0, ((0, ("",), "", ()),)).tangents[""]
    assert np.allclose(tan, (1.0, 0.0, 0.0, 1.0), atol=1e-5)


def _ignoring_material():
    mat, nt, bsdf, out = ts.principled("hdribl_ignoring")
    nt.links.new(nt.nodes.new("ShaderNodeTexNoise").outputs["Color"], bsdf.inputs["Base Color"])
    bump = nt.nodes.new("ShaderNodeBump")  # followed, but not its height here
    nt.links.new(nt.nodes.new("ShaderNodeTexNoise").outputs["Fac"], bump.inputs["Height"])
    nt.links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    nt.links.new(nt.nodes.new("ShaderNodeValue").outputs["Value"], bsdf.inputs["Coat Weight"])
    img = ts.image("hdribl_ignored_tex", np.full((4, 4, 4), 0.5))
    generated = nt.nodes.new("ShaderNodeTexCoord").outputs["Generated"]
    nt.links.new(ts.image_node(nt, img, generated).outputs["Color"], bsdf.inputs["Roughness"])
    nt.links.new(nt.nodes.new("ShaderNodeDisplacement").outputs["Displacement"], out.inputs["Displacement"])
    return mat


def test_ignored_inputs_are_named(addon):
    mat = _ignoring_material()
    m = bridge.material_data(mat)
    assert m.graph is None
    assert m.color == pytest.approx((0.8, 0.8, 0.8))  # the input's default value instead
    text = " | ".join(m.ignored)
    for what in ("Base Color <- Noise Texture", "Normal <- Bump", "Coat Weight <- Value", "Roughness <- Image Texture",
                 "Texture Coordinate Generated (only UV, Object, Normal)", "Displacement"):
        assert what in text, (what, text)
    assert len(m.ignored) == 5
    note = bridge.material_notes(mat)
    assert note.startswith("material 'hdribl_ignoring' ignores ") and "\n" not in note
    mat.hdribl.brdf = "DIFFUSE"  # set by hand: the node tree is not read, nothing to name
    assert bridge.material_notes(mat) is None


def test_glossy_bsdf_node_roughness(addon):
    """A Glossy BSDF node is GLOSSY's metal (F0 = Color) at its roughness, a mirror only at
    roughness 0; its roughness texture is followed; anisotropy and a non-GGX distribution are
    named (GLOSSY is isotropic multiple-scattering GGX)."""
    mat = bpy.data.materials.new("hdribl_glossy_node")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out, bsdf = nt.nodes.new("ShaderNodeOutputMaterial"), nt.nodes.new("ShaderNodeBsdfGlossy")
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    bsdf.inputs["Color"].default_value = (0.9, 0.6, 0.3, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.4
    m = bridge.material_data(mat)
    assert (m.brdf, m.metallic, m.roughness, m.ignored) == ("GLOSSY", 1.0, pytest.approx(0.4), ())
    assert m.color == pytest.approx((0.9, 0.6, 0.3))
    bsdf.inputs["Roughness"].default_value = 0.0
    assert bridge.material_data(mat).brdf == "MIRROR"
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.new("hdribl_glossy_node_rough", 4, 4, float_buffer=True)
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Roughness"])
    m = bridge.material_data(mat)
    assert m.brdf == "GLOSSY" and m.has_input("roughness")
    # a roughness texture reads any level: the probe builds them all (not only the fit's
    # lookups around the scalar roughness)
    from hdribl_addon.core import ggx
    assert materials.glossy_roughness(m) == tuple(ggx.ROUGHNESS_LEVELS)
    bsdf.inputs["Anisotropy"].default_value = 0.5
    bsdf.distribution = "BECKMANN"
    assert bridge.material_data(mat).ignored == ("Anisotropy: not modelled (isotropic GGX)",
                                                 "distribution BECKMANN: shaded as multiple-scattering GGX")


def test_ignored_inputs_in_the_report_and_the_panel(addon, capfd):
    from hdribl_addon import frames, ui
    from test_ui import Layout

    mat = _ignoring_material()
    scene, _plane = ts.plane_scene("forest.exr", mat, size=16, name="hdribl_ignored_scene")
    scene.render.engine = "HDRIBL"
    bpy.ops.render.render(scene=scene.name)
    stats = frames.of_scene(scene).last.stats
    assert stats["material_notes"] == [bridge.material_notes(mat)]
    assert f"Info: HDR IBL: {bridge.material_notes(mat)}" in capfd.readouterr().out
    log = []
    ui.MATERIAL_PT_hdribl.draw(type("P", (), {"layout": Layout(log)})(), type("C", (), {"material": mat})())
    assert log[0] == "label:" + bridge.material_notes(mat)


def test_one_gpu_texture_per_image(addon, gpu_run):
    """Two materials (and several inputs of one) on one image: one GPU texture."""
    img = ts.image("hdribl_shared_tex", np.full((4, 4, 4), 0.5))
    a = bridge.material_data(_full_material(img, "hdribl_shared_a"))
    b_mat, nt, bsdf, _ = ts.principled("hdribl_shared_b")
    nt.links.new(ts.image_node(nt, img).outputs["Color"], bsdf.inputs["Base Color"])
    b = bridge.material_data(b_mat)
    textures = gpu_run(lambda: pipeline.Pipeline._image_textures([(None, None, a), (None, None, b)]))
    assert len(textures) == 1


def test_unusable_inputs_fall_back(addon):
    """A missing image file: named, the input's default value, the rest of the material kept;
    a Mapping rotation of inf (Blender stores FLT_MAX) still gives a finite UV transform."""
    missing = bpy.data.images.new("hdribl_missing_tex", 4, 4)
    missing.source = "FILE"
    missing.filepath = "/nonexistent/hdribl_missing.png"
    mat, nt, bsdf, _out = ts.principled("hdribl_missing", base=(0.2, 0.3, 0.4))
    nt.links.new(ts.image_node(nt, missing).outputs["Color"], bsdf.inputs["Base Color"])
    good = ts.image("hdribl_ok_tex", np.full((4, 4, 4), 0.5))
    mapping = ts.mapping_node(nt, rotation=(0.0, 0.0, float("inf")))
    nt.links.new(ts.image_node(nt, good, mapping.outputs["Vector"]).outputs["Color"], bsdf.inputs["Roughness"])
    m = bridge.material_data(mat)
    assert not m.has_input("color") and m.color == pytest.approx((0.2, 0.3, 0.4))
    assert len(m.ignored) == 1 and "has no pixels" in m.ignored[0]
    assert m.has_input("roughness") and np.isfinite(m.graph.const_block()).all()


def test_viewport_rereads_a_mesh_whose_material_starts_normal_mapping(addon):
    """The viewport reuses unchanged meshes (SceneBridge previous=); a material that now needs
    tangents (or another UV map) re-reads its mesh, so the normal map is not dropped."""
    img = ts.image("hdribl_vp_tex", np.full((4, 4, 4), 0.5))
    mat, nt, bsdf, _out = ts.principled("hdribl_vp_mat")
    scene, plane = ts.plane_scene("forest.exr", mat, size=16, name="hdribl_vp_scene")
    bpy.context.window.scene = scene
    b = bridge.SceneBridge()
    meshes, _ = b.geometry(bpy.context.evaluated_depsgraph_get())
    key, = meshes
    assert meshes[key].tangents == {} and b.extractions == 1
    again, _ = b.geometry(bpy.context.evaluated_depsgraph_get(), meshes)
    assert again[key] is meshes[key] and b.extractions == 1  # unchanged: reused
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(ts.image_node(nt, img).outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    # the material's update, as view_update reports it (the bridge walks again only after one)
    from types import SimpleNamespace

    b.tag_updates(SimpleNamespace(updates=[SimpleNamespace(id=mat, is_updated_geometry=False)]))
    third, _ = b.geometry(bpy.context.evaluated_depsgraph_get(), again)
    assert b.extractions == 2 and "" in third[key].tangents
