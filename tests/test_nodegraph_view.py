"""Fresnel, Layer Weight and Bump (core/node_view.py, after Cycles' kernel/svm/fresnel.h and
displace.h): the formulas against independent statements (Hecht's Fresnel equations in
core/fresnel.py; a height linear on the surface, whose bumped normal is N - d grad h exactly,
whatever the differentials), their graph shapes (the view-reading shader only where used), and a
bumped mirror plane against Cycles in the same process. Per-pixel cases against Cycles and the
GPU: tests/node_cases.py (fresnel*, layer_weight*, bump*) in test_nodegraph_cycles.py and
test_nodegraph_gpu.py."""
from __future__ import annotations

import numpy as np
import pytest

import node_cases as nc
import texture_scenes as ts
from hdribl_addon import bridge
from hdribl_addon.core import fresnel as core_fresnel
from hdribl_addon.core import node_view as ops
from hdribl_addon.core import nodegraph as ng
from hdribl_addon.gpu import materials
from hdribl_addon.gpu import nodegraph_glsl as glsl
from scenes import cycles_reference as cr
from test_materials_cycles import _hdribl_render_plain
from test_texture_inputs_cycles import _rel

HDRI = "forest.exr"
FW = 0.01
COS = np.linspace(0.0, 1.0, 41)


@pytest.mark.parametrize("eta", [1.0001, 1.45, 2.4, 0.7])
def test_fresnel_is_the_dielectric_reflectance(eta):
    """Cycles' fresnel_dielectric_cos (no refracted direction) is Hecht's unpolarised R from
    air (1) into eta, and 1 past the critical angle for eta < 1."""
    want = core_fresnel.dielectric_exact(COS, 1.0, eta)
    got = ops.fresnel_dielectric_cos(COS, eta)
    assert np.allclose(got[1:], want[1:], atol=1e-12), (eta, np.abs(got - want).max())
    assert np.allclose(ops.fresnel_dielectric_cos(-COS, eta), got)  # |cos|


def test_fresnel_and_layer_weight_nodes():
    n = np.array([[0.0, 0.0, 1.0]])
    view = np.array([[0.0, np.sin(1.0), np.cos(1.0)]])
    c = np.cos(1.0)
    front, back = np.array([False]), np.array([True])
    assert ops.fresnel(1.5, n, view, front) == pytest.approx(core_fresnel.dielectric_exact(c, 1.0, 1.5))
    assert ops.fresnel(1.5, n, view, back) == pytest.approx(core_fresnel.dielectric_exact(c, 1.5, 1.0))
    # Layer Weight's Fresnel: eta = 1 / (1 - blend) on a front face, 1 - blend on a back face
    fres, facing = ops.layer_weight(0.3, n, view, front)
    assert fres == pytest.approx(core_fresnel.dielectric_exact(c, 1.0, 1 / 0.7))
    assert ops.layer_weight(0.3, n, view, back)[0] == pytest.approx(core_fresnel.dielectric_exact(c, 1.0, 0.7))
    # Facing: 1 - |cos|^(2 blend) below 0.5, ^(0.5 / (1 - blend)) above, 1 - |cos| at 0.5
    assert facing == pytest.approx(1 - c ** 0.6)
    assert ops.layer_weight(0.8, n, view, front)[1] == pytest.approx(1 - c ** (0.5 / 0.2))
    assert ops.layer_weight(0.5, n, view, front)[1] == pytest.approx(1 - c)
    assert ops.layer_weight(1.0, n, view, front)[1] == pytest.approx(1 - c ** (0.5 / 1e-5))
    assert ops.layer_weight(-0.2, n, -view, front)[1] == pytest.approx(0.0)  # |cos|^0


def _linear_height_normal(g, d, n, a, b, **kw):
    """Bump of h = g . P (world), sampled at 0 and a, b away: exact N - d g_t for any a, b."""
    return ops.bump(kw.get("strength", 1.0), d, kw.get("invert", False), 0.0, a @ g, b @ g, n, a, b,
                    kw.get("back", False))


def test_bump_of_a_linear_height_is_exact():
    n = np.array([0.0, 0.0, 1.0])
    g = np.array([0.3, -0.7, 0.4])  # its normal component does not tilt the normal
    want = np.array([-0.3, 0.7, 1.0]) * (1, 1, 1)
    want_unit = want / np.linalg.norm(want)
    for a, b in (((1e-3, 0, 0), (0, 1e-3, 0)), ((0.02, 0.01, 0), (-0.005, 0.03, 0)), ((0, 1e-2, 0), (1e-2, 0, 0))):
        got = _linear_height_normal(g, 1.0, n, np.array(a, float), np.array(b, float))
        assert np.allclose(got, want_unit, atol=1e-12), (a, b, got)
    a, b = np.array([0.01, 0.0, 0.0]), np.array([0.0, 0.01, 0.0])
    inv = _linear_height_normal(g, 2.0, n, a, b, invert=True)
    assert np.allclose(inv, np.array([0.6, -1.4, 1.0]) / np.linalg.norm([0.6, -1.4, 1.0]))
    back = _linear_height_normal(g, 2.0, n, a, b, back=True)  # seen from behind: the other way
    assert np.allclose(back, inv)
    half = _linear_height_normal(g, 1.0, n, a, b, strength=0.5)
    mixed = 0.5 * want_unit + 0.5 * n
    assert np.allclose(half, mixed / np.linalg.norm(mixed))
    assert np.allclose(_linear_height_normal(g, 1.0, n, a, b, strength=-1.0), n)  # strength >= 0
    assert np.allclose(_linear_height_normal(g * 0, 1.0, n, a, b), n)


def test_a_normal_output_from_the_shading_normal_is_outward():
    """sd->N faces the eye on a back face; a normal output made from it is turned outward (as a
    Normal Map's is) so the shader's own flip towards the eye (mesh_frag.glsl) is the only one."""
    b = ng.Builder()
    height = ng.out(b.node("SEPARATE_XYZ", (), (ng.out(b.uv("")),)), 0)
    normal = ng.out(b.node("SHADING_NORMAL"))
    b.output("normal", ng.out(b.node("BUMP", (False, 0.1), (b.const(1.0), b.const(0.5), height, normal))))
    g = b.build()
    uv = np.array([[0.3, 0.6]])
    for back in (False, True):
        out = ng.evaluate(g, nc.plane_surface(g, uv, [], back))["normal"][0]
        # h = u: grad h = (1/2, 0, 0) per world unit, so N' = normalize(N -+ 0.25 x) facing the eye
        facing = np.array([-0.25 if not back else 0.25, 0.0, 1.0])
        facing /= np.linalg.norm(facing)
        assert np.allclose(out, -facing if back else facing, atol=1e-9), (back, out)


def _view_graph(op: str):
    b = ng.Builder()
    uv = ng.out(b.uv(""))
    tex = b.image("img", uv)
    x = b.convert(ng.out(tex), ng.COLOR, ng.FLOAT)
    normal = ng.out(b.node("SHADING_NORMAL"))
    if op == "BUMP":
        b.output("normal", ng.out(b.node("BUMP", (False, 0.1), (b.const(1.0), b.const(0.5), x, normal))))
    else:
        b.output("color", b.convert(ng.out(b.node(op, (), (x, normal)), 0), ng.FLOAT, ng.COLOR))
    return b.build()


@pytest.mark.parametrize("op", ["FRESNEL", "LAYER_WEIGHT", "BUMP"])
def test_view_nodes_get_their_own_shader_only(op):
    """A graph with one of them reads the view (GRAPH_VIEW, node_view.glsl); the same graph
    without it does not, and its source has none of it (existing graphs compile as before)."""
    prog = glsl.program(_view_graph(op))
    assert prog.view and "node_view" not in prog.source
    assert ("node_bump(" in prog.source) == (op == "BUMP")
    if op == "BUMP":  # the height's nodes again at the UV moved along each screen axis
        assert "dFdx(v_uv0)" in prog.source and "dFdy(v_uv0)" in prog.source
    plain = ng.image_inputs({"color": ("img", "RGB")})
    assert not glsl.program(plain).view
    assert "g_V" not in glsl.program(plain).source and "g_backfacing" not in glsl.program(plain).source


def test_bridge_follows_and_the_shader_reads_the_view(addon):
    mat, nt, bsdf, _out = ts.principled("hdribl_view_mix", base=(0.0, 0.0, 0.0), specular=0.0)
    imgs = nc.images()
    lw = nt.nodes.new("ShaderNodeLayerWeight")
    nt.links.new(nc._mix(nt, "MIX", nc._tex(nt, imgs["A"]).outputs["Color"], nc._combine(nt, 0.9, 0.4, 0.1),
                         lw.outputs["Facing"]), bsdf.inputs["Base Color"])
    bump = nt.nodes.new("ShaderNodeBump")
    nt.links.new(nc._tex(nt, imgs["B"]).outputs["Alpha"], bump.inputs["Height"])
    nt.links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    data = bridge.material_data(mat)
    assert data.ignored == () and {"color", "normal"} <= set(data.graph.names)
    assert {n.op for n in data.graph.nodes} >= {"LAYER_WEIGHT", "BUMP", "SHADING_NORMAL"}
    spec = materials.mesh_spec(data)
    assert ("GRAPH_VIEW", 1) in spec.defines and "node_view.glsl" in spec.sources
    # an unlinked Height: the Bump is a no-op (its Normal), so the plain normal: no normal output
    nt.links.remove(bump.inputs["Height"].links[0])
    assert bridge.material_data(mat).graph.names == ("color",)


def _bump_mirror(name: str, height: bool = True):
    mat, nt, bsdf, _out = ts.node_material(name, "ShaderNodeBsdfGlossy")
    bsdf.distribution = "GGX"
    bsdf.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    if height:
        nt.links.new(nc._bump(nt, nc._uv_height(nt), distance=0.4, filter_width=FW), bsdf.inputs["Normal"])
    return mat


@pytest.mark.parametrize("back", [False, True])
def test_bumped_mirror_plane_matches_cycles(addon, back):
    """A mirror plane (Glossy, roughness 0) with a Bump of a smooth height of the UV, as Cycles
    renders it at 1 spp (a sharp reflection is deterministic), and far from the flat mirror;
    also seen from behind (the face reversed: the bumped normal turned towards the eye once)."""
    scene, plane = ts.plane_scene(HDRI, _bump_mirror("hdribl_bump_mirror"), size=ts.SIZE)
    if back:
        nc.reverse_face(plane.data)
    ref = cr.render_cycles_reference(scene, 1, ts.SIZE, ts.SIZE).astype(np.float64)
    ours = _hdribl_render_plain(scene)
    assert np.isfinite(ours).all()
    rel = _rel(ours, ref)
    flat_scene, _p = ts.plane_scene(HDRI, _bump_mirror("hdribl_flat_mirror", False), size=ts.SIZE,
                                    name="hdribl_flat_mirror_scene")
    flat = _rel(_hdribl_render_plain(flat_scene), ref)
    print(f"\nBUMP mirror (back {back}): median {np.median(rel):.2e}, p90 {np.percentile(rel, 90):.2e}; "
          f"flat mirror: median {np.median(flat):.2e}")
    # measured (forest, Blender 5.0.1, 64 x 64): median 1.14e-2, p90 8.9e-2 at a filter width of
    # 0.01 (2.8e-2 at Blender's 0.1: a mirror turns Cycles' finite differences, 1.7e-3 in the
    # normal, into whole texels of the forest); seen from behind 1.89e-2, p90 0.12; the flat
    # mirror 2.0. Bounds 3 % and 5 % (2.6x).
    assert np.median(rel) <= (0.05 if back else 0.03)
    assert np.median(flat) > 10 * np.median(rel)


def _bump_diffuse(name: str, invert: bool):
    mat, nt, bsdf, _out = ts.node_material(name, "ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (0.8, 0.8, 0.8, 1.0)
    nt.links.new(nc._bump(nt, nc._uv_height(nt), distance=0.6, invert=invert, filter_width=FW), bsdf.inputs["Normal"])
    return mat


def test_a_bump_seen_from_behind_is_the_inverted_bump_from_the_front(addon):
    """Cycles turns a bump seen from behind the other way (bump_backfacing in node_cases.py), so
    a diffuse plane whose face is reversed shades as the unreversed one with Invert on: the same
    normal, towards the eye, in both (flipped twice, it would face the ground)."""
    front, _p = ts.plane_scene(HDRI, _bump_diffuse("hdribl_bump_front", True), size=32, name="hdribl_bump_front")
    back, plane = ts.plane_scene(HDRI, _bump_diffuse("hdribl_bump_back", False), size=32, name="hdribl_bump_back")
    nc.reverse_face(plane.data)
    a, b = _hdribl_render_plain(front), _hdribl_render_plain(back)
    rel = _rel(b, a)
    print(f"\nBUMP from behind vs inverted from the front: median {np.median(rel):.1e}, max {rel.max():.1e}")
    # measured max 0 (the same normal and irradiance lookups); bound 1e-4 (fp32 of the mirrored derivatives)
    assert rel.max() <= 1e-4
