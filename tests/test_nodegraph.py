"""The shader-node graph without a GPU: core/node_ops.py's formulas against hand-computed values
and an independent statement (Python's colorsys for HSV / HSL), the image lookups of
core/textures.py sample_image on analytic images, the graph's building rules (folding,
pruning, shape: core/nodegraph.py), its GLSL program shared by shape and calling only what
shaders/material/node_ops.glsl defines (gpu/nodegraph_glsl.py), the bridge's translation of
Blender node trees (bridge/nodegraph.py: groups, muted nodes, ramps, curves, what is named), and
the normal map's tangent frame, independent of the object's scale (core/textures.py
world_tangent)."""
from __future__ import annotations

import colorsys
import math
import re

import bpy
import numpy as np
import pytest

import texture_scenes as ts
from hdribl_addon import bridge
from hdribl_addon.core import node_ops as ops
from hdribl_addon.core import nodegraph as ng
from hdribl_addon.core import textures as core_tex
from hdribl_addon.core.scene_data import MaterialData, TextureRef
from hdribl_addon.gpu import materials
from hdribl_addon.gpu import nodegraph_glsl as glsl
from hdribl_addon.gpu import shader_lib as sl


def _one(x):
    return np.asarray(x, np.float64)


# --- Mix ---------------------------------------------------------------------------------------

# each blend at factor 1, per channel, as Blender's manual and Cycles' color_util.h state it
HAND = {
    "MIX": lambda a, b: b,
    "DARKEN": min, "LIGHTEN": max,
    "MULTIPLY": lambda a, b: a * b,
    "SCREEN": lambda a, b: 1 - (1 - a) * (1 - b),
    "ADD": lambda a, b: a + b,
    "SUBTRACT": lambda a, b: a - b,
    "DIFFERENCE": lambda a, b: abs(a - b),
    "EXCLUSION": lambda a, b: max(a + b - 2 * a * b, 0.0),
    "DIVIDE": lambda a, b: a / b if b != 0 else a,
    "LINEAR_LIGHT": lambda a, b: a + 2 * b - 1,
    "OVERLAY": lambda a, b: 2 * a * b if a < 0.5 else 1 - 2 * (1 - a) * (1 - b),
    "SOFT_LIGHT": lambda a, b: (1 - a) * a * b + a * (1 - (1 - a) * (1 - b)),
    "DODGE": lambda a, b: a if a == 0 else (1.0 if 1 - b <= 0 else min(a / (1 - b), 1.0)),
    "BURN": lambda a, b: 0.0 if b <= 0 else min(max(1 - (1 - a) / b, 0.0), 1.0),
}
PAIRS = [((0.2, 0.7, 0.4), (0.9, 0.1, 0.5)), ((0.0, 0.5, 1.0), (0.25, 0.0, 0.75)), ((0.6, 0.3, 0.8), (1.0, 0.4, 0.0))]
# linear in the factor: (1 - t) a + t blend(a, b)
LINEAR_IN_T = ("MIX", "DARKEN", "LIGHTEN", "MULTIPLY", "SCREEN", "ADD", "SUBTRACT", "DIFFERENCE", "OVERLAY",
               "SOFT_LIGHT", "LINEAR_LIGHT")


def test_every_blender_blend_mode_is_modelled():
    enum = bpy.types.ShaderNodeMix.bl_rna.properties["blend_type"].enum_items
    assert {e.identifier for e in enum} == set(ops.MIX_BLENDS)


@pytest.mark.parametrize("blend", sorted(HAND))
def test_mix_blend_at_factor_one(blend):
    for a, b in PAIRS:
        got = ops.mix_color(blend, 1.0, _one([a]), _one([b]), True, False)[0]
        want = [HAND[blend](x, y) for x, y in zip(a, b)]
        assert np.allclose(got, want, atol=1e-12), (blend, a, b, got, want)
        if blend in LINEAR_IN_T:
            half = ops.mix_color(blend, 0.3, _one([a]), _one([b]), True, False)[0]
            assert np.allclose(half, 0.7 * np.asarray(a) + 0.3 * np.asarray(want), atol=1e-12)


def test_mix_hsv_blends_against_colorsys():
    a, b = (0.2, 0.7, 0.4), (0.9, 0.1, 0.5)
    ha, hb = colorsys.rgb_to_hsv(*a), colorsys.rgb_to_hsv(*b)
    expect = {"HUE": (hb[0], ha[1], ha[2]), "SATURATION": (ha[0], hb[1], ha[2]), "VALUE": (ha[0], ha[1], hb[2]),
              "COLOR": (hb[0], hb[1], ha[2])}
    for blend, hsv in expect.items():
        got = ops.mix_color(blend, 1.0, _one([a]), _one([b]), True, False)[0]
        assert np.allclose(got, colorsys.hsv_to_rgb(*hsv), atol=1e-12), blend
    grey = (0.4, 0.4, 0.4)  # no hue or saturation to take: the first colour is kept
    for blend in ("HUE", "COLOR"):
        assert np.allclose(ops.mix_color(blend, 1.0, _one([a]), _one([grey]), True, False)[0], a)
    assert np.allclose(ops.mix_color("SATURATION", 1.0, _one([grey]), _one([b]), True, False)[0], grey)


def test_mix_clamp_flags_and_the_float_and_vector_mixes():
    a, b = _one([(0.6, 0.5, 0.9)]), _one([(0.7, 0.2, 0.4)])
    assert np.allclose(ops.mix_color("MIX", 1.5, a, b, True, False), b)  # factor clamped to 1
    assert np.allclose(ops.mix_color("MIX", 1.5, a, b, False, False), a + 1.5 * (b - a))
    assert np.allclose(ops.mix_color("ADD", 1.0, a, b, True, True), [(1.0, 0.7, 1.0)])  # result clamped
    assert np.allclose(ops.mix_color("ADD", 1.0, a, b, True, False), a + b)
    assert np.allclose(ops.mix_float(_one([0.25]), 2.0, 6.0, True), [3.0])
    assert np.allclose(ops.mix_float(_one([-1.0]), 2.0, 6.0, False), [-2.0])
    t3 = _one([(0.0, 0.5, 1.0)])
    assert np.allclose(ops.mix_vector(t3, a, b, True), [(0.6, 0.35, 0.4)])


def test_hsv_and_hsl_against_colorsys():
    rng = np.random.default_rng(7)
    rgb = rng.uniform(0.0, 1.0, (200, 3))
    rgb[:5] = [(0.3, 0.3, 0.3), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0)]
    hsv = ops.rgb_to_hsv(rgb)
    hls = np.array([colorsys.rgb_to_hls(*c) for c in rgb])
    assert np.allclose(hsv, [colorsys.rgb_to_hsv(*c) for c in rgb], atol=1e-12)
    assert np.allclose(ops.hsv_to_rgb(hsv), rgb, atol=1e-12)
    assert np.allclose(ops.rgb_to_hsl(rgb), hls[:, [0, 2, 1]], atol=1e-12)
    assert np.allclose(ops.hsl_to_rgb(hls[:, [0, 2, 1]]), rgb, atol=1e-12)


# --- Math, Vector Math -----------------------------------------------------------------------------

MATH_CASES = [  # (operation, a, b, c, expected): the node's definition, and its safe cases
    ("ADD", 1.5, 2.0, 0, 3.5), ("SUBTRACT", 1.5, 2.0, 0, -0.5), ("MULTIPLY", 1.5, 2.0, 0, 3.0),
    ("DIVIDE", 3.0, 2.0, 0, 1.5), ("DIVIDE", 3.0, 0.0, 0, 0.0), ("MULTIPLY_ADD", 2.0, 3.0, 1.0, 7.0),
    ("POWER", 2.0, 3.0, 0, 8.0), ("POWER", -2.0, 3.0, 0, -8.0), ("POWER", -2.0, 2.0, 0, 4.0),
    ("POWER", -2.0, 0.5, 0, 0.0), ("POWER", 0.0, 0.0, 0, 1.0), ("POWER", 0.0, -1.0, 0, 0.0),
    ("LOGARITHM", 8.0, 2.0, 0, 3.0), ("LOGARITHM", -8.0, 2.0, 0, 0.0), ("LOGARITHM", 8.0, 1.0, 0, 0.0),
    ("SQRT", 9.0, 0, 0, 3.0), ("SQRT", -9.0, 0, 0, 0.0), ("INVERSE_SQRT", 4.0, 0, 0, 0.5), ("INVERSE_SQRT", 0.0, 0, 0, 0.0),
    ("ABSOLUTE", -2.5, 0, 0, 2.5), ("EXPONENT", 1.0, 0, 0, math.e), ("MINIMUM", 1.0, -2.0, 0, -2.0),
    ("MAXIMUM", 1.0, -2.0, 0, 1.0), ("LESS_THAN", 1.0, 2.0, 0, 1.0), ("GREATER_THAN", 1.0, 2.0, 0, 0.0),
    ("SIGN", -3.0, 0, 0, -1.0), ("SIGN", 0.0, 0, 0, 0.0), ("COMPARE", 1.0, 1.05, 0.1, 1.0), ("COMPARE", 1.0, 1.2, 0.1, 0.0),
    ("SMOOTH_MIN", 1.0, 2.0, 0.0, 1.0), ("SMOOTH_MIN", 1.0, 1.0, 1.0, 1.0 - 1.0 / 6.0),
    ("SMOOTH_MAX", 1.0, 1.0, 1.0, 1.0 + 1.0 / 6.0),
    ("ROUND", 2.5, 0, 0, 3.0), ("ROUND", -2.5, 0, 0, -2.0), ("FLOOR", -1.5, 0, 0, -2.0), ("CEIL", -1.5, 0, 0, -1.0),
    ("TRUNC", -1.7, 0, 0, -1.0), ("FRACT", -1.25, 0, 0, 0.75), ("MODULO", -5.0, 3.0, 0, -2.0), ("MODULO", 5.0, 0.0, 0, 0.0),
    ("FLOORED_MODULO", -5.0, 3.0, 0, 1.0), ("WRAP", 1.25, 1.0, 0.0, 0.25), ("WRAP", -0.25, 1.0, 0.0, 0.75),
    ("WRAP", 5.0, 2.0, 2.0, 2.0), ("SNAP", 7.0, 3.0, 0, 6.0), ("PINGPONG", 1.25, 1.0, 0, 0.75),
    ("PINGPONG", 2.25, 1.0, 0, 0.25), ("PINGPONG", 1.0, 0.0, 0, 0.0),
    ("SINE", math.pi / 2, 0, 0, 1.0), ("COSINE", 0.0, 0, 0, 1.0), ("TANGENT", math.pi / 4, 0, 0, 1.0),
    ("SINH", 1.0, 0, 0, math.sinh(1.0)), ("COSH", 1.0, 0, 0, math.cosh(1.0)), ("TANH", 1.0, 0, 0, math.tanh(1.0)),
    ("ARCSINE", 2.0, 0, 0, math.pi / 2), ("ARCCOSINE", -2.0, 0, 0, math.pi), ("ARCTANGENT", 1.0, 0, 0, math.pi / 4),
    ("ARCTAN2", 1.0, -1.0, 0, 3 * math.pi / 4), ("ARCTAN2", 0.0, 0.0, 0, 0.0),
    ("RADIANS", 180.0, 0, 0, math.pi), ("DEGREES", math.pi, 0, 0, 180.0),
]


def test_every_math_operation_has_a_case():
    enum = {e.identifier for e in bpy.types.ShaderNodeMath.bl_rna.properties["operation"].enum_items}
    assert enum == set(ops.MATH), enum ^ set(ops.MATH)
    assert {c[0] for c in MATH_CASES} == set(ops.MATH)


@pytest.mark.parametrize("op,a,b,c,want", MATH_CASES)
def test_math(op, a, b, c, want):
    assert ops.math(op, _one([a]), _one([b]), _one([c]), False)[0] == pytest.approx(want, abs=1e-12)


def test_math_clamp():
    assert ops.math("MULTIPLY", _one([3.0]), _one([2.0]), _one([0.0]), True)[0] == 1.0
    assert ops.math("SUBTRACT", _one([0.0]), _one([2.0]), _one([0.0]), True)[0] == 0.0


def test_vector_math():
    a, b, c = _one([(1.0, -2.0, 3.0)]), _one([(0.5, 4.0, -1.0)]), _one([(2.0, 2.0, 2.0)])
    s = _one([2.0])

    def vm(op):
        return ops.vector_math(op, a, b, c, s)

    assert np.allclose(vm("CROSS_PRODUCT")[0], np.cross(a, b)) and np.allclose(vm("CROSS_PRODUCT")[1], 0.0)
    assert vm("DOT_PRODUCT")[1][0] == pytest.approx(0.5 - 8.0 - 3.0) and np.allclose(vm("DOT_PRODUCT")[0], 0.0)
    assert vm("LENGTH")[1][0] == pytest.approx(math.sqrt(14.0))
    assert vm("DISTANCE")[1][0] == pytest.approx(np.linalg.norm(a - b))
    assert np.allclose(vm("SCALE")[0], 2.0 * a) and np.allclose(vm("MULTIPLY_ADD")[0], a * b + c)
    assert np.allclose(vm("NORMALIZE")[0], a / math.sqrt(14.0))
    assert np.allclose(ops.vector_math("NORMALIZE", np.zeros((1, 3)), b, c, s)[0], 0.0)  # safe
    assert np.allclose(ops.vector_math("DIVIDE", a, _one([(2.0, 0.0, -1.0)]), c, s)[0], [(0.5, 0.0, -3.0)])
    assert np.allclose(vm("PROJECT")[0], (np.sum(a * b) / np.sum(b * b)) * b)
    assert np.allclose(vm("SNAP")[0], np.floor(a / b) * b)
    assert np.allclose(vm("MODULO")[0], np.fmod(a, b)) and np.allclose(vm("FRACTION")[0], a - np.floor(a))
    # wrap(value, max, min) = value - (max - min) floor((value - min) / (max - min)), per component
    assert np.allclose(vm("WRAP")[0], [(1.0, 2.0, 0.0)])


# --- colour adjustments, Clamp, Map Range -----------------------------------------------------------

def test_invert_gamma_bright_contrast():
    c = _one([(0.2, 0.5, -0.1)])
    assert np.allclose(ops.invert(_one([1.0]), c), 1.0 - c) and np.allclose(ops.invert(_one([0.25]), c), 0.75 * c + 0.25 * (1 - c))
    assert np.allclose(ops.gamma(c, _one([2.0])), [(0.04, 0.25, -0.1)])  # a negative channel is kept
    assert np.allclose(ops.gamma(c, _one([0.0])), 1.0)
    # (1 + k) c + b - k / 2, clamped at 0
    assert np.allclose(ops.bright_contrast(c, _one([0.1]), _one([0.5])), [(0.15, 0.6, 0.0)])


def test_hue_saturation_value_against_colorsys():
    c = (0.8, 0.3, 0.2)
    h, s, v = colorsys.rgb_to_hsv(*c)
    got = ops.hue_sat(_one([0.6]), _one([0.5]), _one([1.2]), _one([1.0]), _one([c]))[0]
    assert np.allclose(got, colorsys.hsv_to_rgb((h + 0.1) % 1.0, s * 0.5, v * 1.2), atol=1e-12)
    half = ops.hue_sat(_one([0.6]), _one([0.5]), _one([1.2]), _one([0.5]), _one([c]))[0]
    assert np.allclose(half, 0.5 * got + 0.5 * np.asarray(c))
    # Hue 0.5 is no shift
    assert np.allclose(ops.hue_sat(_one([0.5]), _one([1.0]), _one([1.0]), _one([1.0]), _one([c]))[0], c)


def test_clamp_and_map_range():
    assert ops.clamp("MINMAX", _one([2.0]), 0.0, 1.0)[0] == 1.0
    assert ops.clamp("MINMAX", _one([0.5]), 1.0, 0.0)[0] == 0.0  # min then max: max wins
    assert ops.clamp("RANGE", _one([0.5]), 1.0, 0.0)[0] == 0.5  # the range swapped
    mr = ops.map_range
    assert mr("LINEAR", False, _one([0.5]), 0.0, 2.0, 10.0, 20.0, 4.0)[0] == 12.5
    assert mr("LINEAR", False, _one([3.0]), 0.0, 2.0, 10.0, 20.0, 4.0)[0] == 25.0
    assert mr("LINEAR", True, _one([3.0]), 0.0, 2.0, 20.0, 10.0, 4.0)[0] == 10.0  # clamped to the swapped range
    assert mr("LINEAR", False, _one([3.0]), 1.0, 1.0, 10.0, 20.0, 4.0)[0] == 0.0  # empty source range
    assert mr("STEPPED", False, _one([0.3]), 0.0, 1.0, 0.0, 1.0, 4.0)[0] == pytest.approx(0.25)
    assert mr("SMOOTHSTEP", False, _one([0.25]), 0.0, 1.0, 0.0, 1.0, 4.0)[0] == pytest.approx(3 * 0.0625 - 2 * 0.015625)
    assert mr("SMOOTHSTEP", True, _one([2.0]), 0.0, 1.0, 0.0, 1.0, 4.0)[0] == 1.0
    x = 0.25
    assert mr("SMOOTHERSTEP", False, _one([x]), 0.0, 1.0, 0.0, 1.0, 4.0)[0] == pytest.approx(x ** 3 * (x * (x * 6 - 15) + 10))
    v = ops.map_range_vector("LINEAR", False, _one([(0.5, 1.0, 3.0)]), 0.0, _one([(1.0, 0.0, 2.0)]), 0.0, 10.0, 1.0)
    assert np.allclose(v, [(5.0, 0.0, 15.0)])  # safe_divide: an empty range component gives to_min


def test_ramp_lookup_and_curves():
    table = np.stack([np.linspace(0.0, 1.0, 257)] * 4, -1)  # a linear ramp black -> white
    f = _one([0.0, 0.3, 0.55, 1.0, -0.5, 1.5, np.nan])
    assert np.allclose(ops.ramp_lookup(table, f, True, False)[:, 0], [0.0, 0.3, 0.55, 1.0, 0.0, 1.0, 0.0])
    assert np.allclose(ops.ramp_lookup(table, f[:4], False, False)[:, 0], np.floor(f[:4] * 256) / 256)
    assert np.allclose(ops.ramp_lookup(table, _one([-0.5, 1.5]), True, True)[:, 0], [-0.5, 1.5])  # extrapolated
    color, alpha = ops.color_ramp(table, _one([0.3]), True)
    assert np.allclose(color, 0.3) and alpha[0] == pytest.approx(0.3)
    constant, _alpha = ops.color_ramp(table, _one([0.3]), False)  # a Constant ramp: the entry below
    assert np.allclose(constant, np.floor(0.3 * 256) / 256)
    sq = np.stack([np.linspace(0.0, 1.0, 257) ** 2] * 3 + [np.zeros(257)], -1)  # x^2 on [0, 1]
    out = ops.curve_rgb(sq, 0.0, 1.0, False, _one([1.0]), _one([(0.5, 0.25, 1.0)]))
    assert np.allclose(out, [(0.25, 0.0625, 1.0)], atol=2e-5)  # linear between 257 entries: 1 / 256^2 / 4
    assert np.allclose(ops.curve_rgb(sq, 0.0, 1.0, False, _one([0.0]), _one([(0.5, 0.25, 1.0)])), [(0.5, 0.25, 1.0)])


def test_mapping_per_pixel_is_the_constant_matrix():
    args = ((0.2, -0.4, 0.1), (0.3, -0.2, 1.1), (1.5, 0.5, 2.0))
    v = np.random.default_rng(3).uniform(-1, 1, (20, 3))
    for kind in ("POINT", "TEXTURE", "VECTOR"):
        m = core_tex.mapping_matrix(kind, *args)
        assert np.allclose(ops.mapping(kind, v, *(np.asarray(a) for a in args)), ops.affine(m, v, False))
    m = core_tex.normal_mapping_matrix(args[1], args[2])
    assert np.allclose(ops.mapping("NORMAL", v, *(np.asarray(a) for a in args)), ops.affine(m, v, True))
    assert np.allclose(ops.euler_xyz(np.array([args[1]]))[0], core_tex.euler_xyz(args[1]))


def test_conversions():
    c = _one([(0.2, 0.5, 0.8)])
    assert ops.convert("COLOR", "FLOAT", c)[0] == pytest.approx(0.2126 * 0.2 + 0.7152 * 0.5 + 0.0722 * 0.8)
    assert ops.convert("VECTOR", "FLOAT", c)[0] == pytest.approx(0.5)  # the average
    assert np.allclose(ops.convert("FLOAT", "COLOR", _one([0.3])), 0.3)
    assert np.allclose(ops.convert("COLOR", "VECTOR", c), c)


# --- image lookups -----------------------------------------------------------------------------------

def test_image_lookups_on_analytic_images():
    rng = np.random.default_rng(11)
    img = rng.uniform(0.0, 1.0, (4, 6, 4))
    uv = rng.uniform(-1.5, 2.5, (300, 2))
    lin = core_tex.sample_image(img, uv, "Linear", "REPEAT")
    assert np.allclose(lin, core_tex.sample_bilinear_repeat(img, uv))
    # EXTEND is bilinear on the UV held half a texel inside; MIRROR reflects it at each edge
    half = 0.5 / np.array([6, 4])
    assert np.allclose(core_tex.sample_image(img, uv, "Linear", "EXTEND"),
                       core_tex.sample_bilinear_repeat(img, np.clip(uv, half, 1 - half)))
    mirrored = 1.0 - np.abs(1.0 - np.mod(uv, 2.0))
    assert np.allclose(core_tex.sample_image(img, uv, "Linear", "MIRROR"),
                       core_tex.sample_bilinear_repeat(img, np.clip(mirrored, half, 1 - half)))
    # CLIP: zero a texel away from the image, the edge texel faded to half on the edge itself
    clip = core_tex.sample_image(img, np.array([[-0.2, 0.5], [1.0 + 1.0 / 6, 0.5], [0.0, 0.125]]), "Linear", "CLIP")
    assert np.allclose(clip[:2], 0.0)
    assert np.allclose(clip[2], 0.5 * img[0, 0])
    # Closest: the texel under the point; REPEAT wraps it
    assert np.allclose(core_tex.sample_image(img, np.array([[0.2, 0.6], [1.2, -0.4]]), "Closest", "REPEAT"),
                       [img[2, 1], img[2, 1]])
    # Cubic (B-spline): a constant image stays constant, a linear ramp is reproduced in the interior
    assert np.allclose(core_tex.sample_image(np.full((5, 5, 4), 0.7), uv, "Cubic", "REPEAT"), 0.7)
    x = (np.arange(8) + 0.5) / 8
    ramp = np.broadcast_to(x[None, :, None], (8, 8, 4))
    inner = np.array([[0.31, 0.5], [0.5, 0.2], [0.62, 0.77]])
    assert np.allclose(core_tex.sample_image(ramp, inner, "Cubic", "EXTEND")[:, 0], inner[:, 0])
    assert np.allclose(core_tex.sample_image(ramp, inner, "Smart", "EXTEND"), core_tex.sample_image(ramp, inner, "Cubic", "EXTEND"))


# --- the graph: building, folding, shape -----------------------------------------------------------

def _factor_graph(factor, key="img", blend="MULTIPLY", folded_factor=False):
    b = ng.Builder()
    tex = ng.out(b.image(TextureRef(key), ng.out(b.uv(""))))
    if folded_factor:  # the factor made by a Math node of two constants
        fac = ng.out(b.node("MATH", ("MULTIPLY", False), (b.const(factor), b.const(1.0), b.const(0.0))))
    else:
        fac = b.const(factor)
    b.output("color", ng.out(b.node("MIX_COLOR", (blend, True, False), (b.const(1.0), tex, fac))))
    b.output("roughness", ng.out(b.node("MATH", ("ADD", False), (b.const(0.25), b.const(0.25), b.const(0.0)))))
    return b.build()


def test_constants_fold_and_the_shape_ignores_values():
    g = _factor_graph((0.5, 0.25, 1.0))
    assert [n.op for n in g.nodes] == ["UV", "TEX_IMAGE", "MIX_COLOR"]
    assert ng.constant_outputs(g) == {"roughness": 0.5}  # the Math node of constants: one constant
    other = _factor_graph((0.9, 0.1, 0.2), key="other")
    assert other.shape() == g.shape() and other != g
    # a factor computed from constants folds to the same shape (one constant, whatever made it)
    assert _factor_graph(0.5, folded_factor=True).shape() == _factor_graph(0.7).shape()
    assert _factor_graph((0.5, 0.25, 1.0), blend="SCREEN").shape() != g.shape()
    # unread nodes are dropped, and the rest renumbered
    assert g.without("color").nodes == () and g.without("color").names == ("roughness",)
    assert g.without("color", "roughness") is None
    block = g.const_block()
    assert block.shape == (3, 4) and np.allclose(block[1, :3], (0.5, 0.25, 1.0))  # mix factor, colour, 0.5


def test_evaluate_is_the_composition_of_the_formulas():
    g = _factor_graph((0.5, 0.25, 1.0))
    rng = np.random.default_rng(2)
    uv, img = rng.uniform(0, 1, (50, 2)), rng.uniform(0, 1, (4, 4, 4))
    out = ng.evaluate(g, ng.Surface(50, uv=[uv], images=[img]))
    assert np.allclose(out["color"], core_tex.sample_bilinear_repeat(img, uv)[:, :3] * (0.5, 0.25, 1.0))
    assert np.allclose(out["roughness"], 0.5)


def test_outputs_are_finite():
    b = ng.Builder()
    x = ng.out(b.node("SEPARATE_XYZ", (), (ng.out(b.uv("")),)))
    big = ng.out(b.node("MATH", ("EXPONENT", False), (b.convert(ng.out(b.uv("")), ng.VECTOR, ng.FLOAT),
                                                      b.const(0.0), b.const(0.0))))
    b.output("roughness", ng.out(b.node("MATH", ("DIVIDE", False), (x, b.const(0.0), b.const(0.0)))))
    b.output("metallic", ng.out(b.node("MATH", ("MULTIPLY", False), (big, b.const(1e300), b.const(0.0)))))
    g = b.build()
    out = ng.evaluate(g, ng.Surface(3, uv=[np.array([[0.5, 0.5], [1e3, 1e3], [0.0, 0.0]])]))
    assert all(np.isfinite(v).all() for v in out.values())
    assert np.allclose(out["roughness"], 0.0) and out["metallic"].max() == 1e30


# --- GLSL -------------------------------------------------------------------------------------------

def _glsl_functions() -> set:
    text = "".join(sl.glsl(f) for f in ("node_ops.glsl", "surface_inputs.glsl"))
    return set(re.findall(r"^\w+\s+(\w+)\(", text, re.M))


BUILTINS = {"vec2", "vec3", "vec4", "clamp", "max", "min", "dot", "length", "normalize", "mix", "float",
            "GRAPH_CONST"}  # a macro (surface_inputs.glsl)


def test_glsl_program_is_shared_by_shape_and_calls_only_defined_functions():
    a, b = _factor_graph((0.5, 0.25, 1.0)), _factor_graph((0.9, 0.1, 0.2), key="other")
    assert glsl.program(a) is glsl.program(b)
    assert glsl.program(a).name != glsl.program(_factor_graph((0.5, 0.25, 1.0), blend="SCREEN")).name
    defined = _glsl_functions() | BUILTINS
    for blend in ops.MIX_BLENDS:
        assert f"mix_blend_{blend}" in defined, blend
    for op in ops.MATH:
        assert f"math_{op}" in defined, op
    for op in ops.VECTOR_MATH:
        assert f"vmath_{op}" in defined, op
    for interp in ("Closest", "Linear", "Cubic"):
        for ext in core_tex.EXTENSIONS:
            assert f"image_{interp}_{ext}" in defined
    calls = set(re.findall(r"(\w+)\(", glsl.program(a).source)) - {"surface_graph"}
    assert calls <= defined, calls - defined


def test_two_hundred_materials_of_one_shape_are_one_variant():
    rng = np.random.default_rng(5)
    specs, blocks = set(), set()
    for i in range(200):
        g = _factor_graph(tuple(rng.uniform(0, 1, 3)), key=f"img{i % 7}")
        m = MaterialData("GLOSSY", roughness=0.4, graph=g.without("roughness"))
        specs.add(materials.mesh_spec(m))
        blocks.add(materials.material_block(m).tobytes())
    assert len(specs) == 1 and len(blocks) == 200


# --- the tangent frame: the normal map does not depend on the object's scale ------------------------

def test_world_tangent_is_independent_of_the_object_scale():
    rng = np.random.default_rng(4)
    n = rng.normal(size=(100, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = rng.normal(size=(100, 3))
    t -= np.sum(t * n, 1, keepdims=True) * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    tan = np.concatenate([t, np.where(rng.uniform(size=(100, 1)) < 0.5, -1.0, 1.0)], 1)
    rgb = np.stack([0.5 + 0.3 * rng.uniform(-1, 1, 100), 0.5 + 0.3 * rng.uniform(-1, 1, 100), np.full(100, 0.9)], 1)
    rot = core_tex.euler_xyz((0.4, -0.3, 1.2))
    results, before = [], []
    for s in (0.01, 1.0, 100.0):
        model = np.eye(4)
        model[:3, :3] = rot * s
        wt = core_tex.world_tangent(model, tan, n)
        nw = n @ np.linalg.inv(model[:3, :3])
        nw /= np.linalg.norm(nw, axis=1, keepdims=True)
        results.append(core_tex.normal_map(rgb, wt[:, :3], wt[:, 3], nw))
        # the frame before the fix: the model-matrix tangent against the unit normal
        before.append(core_tex.normal_map(rgb, tan[:, :3] @ model[:3, :3].T, tan[:, 3], nw))
    assert np.abs(results[0] - results[1]).max() < 1e-12 and np.abs(results[2] - results[1]).max() < 1e-12
    # measured before: the map's slopes gone at 0.01 (normal within 1e-2 rad of n), steep at 100
    assert np.abs(before[0] - before[1]).max() > 0.1 and np.abs(before[2] - before[1]).max() > 0.1
    # a mirroring and non-uniform transform: a unit tangent orthogonal to n, the sign flipped.
    # (M t is orthogonal to M^-T n whenever t is to n; a tangent that is not, as against a custom
    # corner normal, is made so)
    model = np.diag([-2.0, 0.5, 3.0, 1.0])
    tan = tan.copy()
    tan[:, :3] += 0.3 * n
    wt = core_tex.world_tangent(model, tan, n)
    nw = n @ np.linalg.inv(model[:3, :3])
    nw /= np.linalg.norm(nw, axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(wt[:, :3], axis=1), 1.0) and np.abs(np.sum(wt[:, :3] * nw, 1)).max() < 1e-12
    assert np.array_equal(wt[:, 3], -tan[:, 3])


# --- the bridge: Blender node trees -------------------------------------------------------------------

def _emission_material(name):
    mat, nt, bsdf, _out = ts.principled(name, base=(0.0, 0.0, 0.0), specular=0.0)
    bsdf.inputs["Emission Strength"].default_value = 1.0
    return mat, nt, bsdf


def test_gltf_chain_is_followed(addon):
    """What the glTF importer builds: a Mix (Multiply) for the base-colour factor over the
    texture times the vertex colour, Separate Color for roughness and metallic, a Normal Map
    node naming "UVMap"."""
    img = ts.image("hdribl_ng_gltf", np.full((4, 4, 4), 0.5))
    mat, nt, bsdf, _out = ts.principled("hdribl_ng_gltf")
    tex = ts.image_node(nt, img)
    vc = nt.nodes.new("ShaderNodeVertexColor")
    mix_vc = nt.nodes.new("ShaderNodeMix")
    mix_vc.data_type, mix_vc.blend_type = "RGBA", "MULTIPLY"
    mix_vc.inputs[0].default_value = 1.0
    nt.links.new(tex.outputs["Color"], mix_vc.inputs[6])
    nt.links.new(vc.outputs["Color"], mix_vc.inputs[7])
    factor = nt.nodes.new("ShaderNodeMix")
    factor.data_type, factor.blend_type = "RGBA", "MULTIPLY"
    factor.inputs[0].default_value = 1.0
    factor.inputs[7].default_value = (0.8, 0.6, 0.4, 1.0)
    nt.links.new(mix_vc.outputs[2], factor.inputs[6])
    nt.links.new(factor.outputs[2], bsdf.inputs["Base Color"])
    sep = nt.nodes.new("ShaderNodeSeparateColor")
    nt.links.new(ts.image_node(nt, img).outputs["Color"], sep.inputs[0])
    nt.links.new(sep.outputs[1], bsdf.inputs["Roughness"])
    nt.links.new(sep.outputs[2], bsdf.inputs["Metallic"])
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nm.uv_map = "UVMap"
    nt.links.new(ts.image_node(nt, img).outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    m = bridge.material_data(mat)
    assert m.ignored == () and m.brdf == "GLOSSY"
    assert m.graph.names == ("color", "roughness", "metallic", "normal")
    assert m.graph.uv_maps == ("",) and m.graph.tangent_map == "UVMap" and m.graph.attributes == (("COLOR", ""),)
    assert [n.op for n in m.graph.nodes].count("MIX_COLOR") == 2 and len(m.images()) == 1
    assert bridge.mesh_requests((m,)) == ((0, ("",), "UVMap", (("COLOR", ""),)),)


def test_groups_muted_nodes_and_reroutes_inline(addon):
    """A node group (inputs linked and unlinked, nested once) gives the graph its flat twin
    gives; a muted node passes its first input through; a Reroute is transparent."""
    img = ts.image("hdribl_ng_group", np.full((4, 4, 4), 0.5))
    inner = bpy.data.node_groups.new("hdribl_ng_inner", "ShaderNodeTree")
    inner.interface.new_socket("Color", in_out="INPUT", socket_type="NodeSocketColor")
    inner.interface.new_socket("Amount", in_out="INPUT", socket_type="NodeSocketFloat")
    inner.interface.new_socket("Result", in_out="OUTPUT", socket_type="NodeSocketColor")
    gi, go = inner.nodes.new("NodeGroupInput"), inner.nodes.new("NodeGroupOutput")
    mix = inner.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "SCREEN"
    inner.links.new(gi.outputs[1], mix.inputs[0])
    inner.links.new(gi.outputs[0], mix.inputs[6])
    mix.inputs[7].default_value = (0.2, 0.4, 0.9, 1.0)
    inner.links.new(mix.outputs[2], go.inputs[0])
    outer = bpy.data.node_groups.new("hdribl_ng_outer", "ShaderNodeTree")
    outer.interface.new_socket("Color", in_out="INPUT", socket_type="NodeSocketColor")
    outer.interface.new_socket("Result", in_out="OUTPUT", socket_type="NodeSocketColor")
    ogi, ogo = outer.nodes.new("NodeGroupInput"), outer.nodes.new("NodeGroupOutput")
    g_in = outer.nodes.new("ShaderNodeGroup")
    g_in.node_tree = inner
    g_in.inputs[1].default_value = 0.6  # unlinked in the outer group: its value
    outer.links.new(ogi.outputs[0], g_in.inputs[0])
    outer.links.new(g_in.outputs[0], ogo.inputs[0])

    mat, nt, bsdf = _emission_material("hdribl_ng_grouped")
    group = nt.nodes.new("ShaderNodeGroup")
    group.node_tree = outer
    reroute = nt.nodes.new("NodeReroute")
    muted = nt.nodes.new("ShaderNodeInvert")
    muted.mute = True
    nt.links.new(ts.image_node(nt, img).outputs["Color"], muted.inputs["Color"])
    nt.links.new(muted.outputs["Color"], reroute.inputs[0])
    nt.links.new(reroute.outputs[0], group.inputs[0])
    nt.links.new(group.outputs[0], bsdf.inputs["Emission Color"])

    flat, fnt, fbsdf = _emission_material("hdribl_ng_flat")
    fmix = fnt.nodes.new("ShaderNodeMix")
    fmix.data_type, fmix.blend_type = "RGBA", "SCREEN"
    fmix.inputs[0].default_value = 0.6
    fmix.inputs[7].default_value = (0.2, 0.4, 0.9, 1.0)
    fnt.links.new(ts.image_node(fnt, img).outputs["Color"], fmix.inputs[6])
    fnt.links.new(fmix.outputs[2], fbsdf.inputs["Emission Color"])
    a, b = bridge.material_data(mat), bridge.material_data(flat)
    assert a.ignored == () and a.graph is not None
    assert a.graph == b.graph


def test_ramps_and_curves_are_blenders_tables(addon):
    mat, nt, bsdf = _emission_material("hdribl_ng_ramp")
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.1, 0.2, 0.9, 1.0)
    ramp.color_ramp.elements.new(0.4).color = (1.0, 0.5, 0.0, 0.5)
    ramp.color_ramp.interpolation = "EASE"
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    nt.links.new(nt.nodes.new("ShaderNodeTexCoord").outputs["UV"], sep.inputs[0])
    nt.links.new(sep.outputs[0], ramp.inputs[0])
    curves = nt.nodes.new("ShaderNodeRGBCurve")
    curves.mapping.curves[3].points.new(0.3, 0.6)
    curves.mapping.curves[0].points.new(0.5, 0.2)
    nt.links.new(ramp.outputs["Color"], curves.inputs["Color"])
    nt.links.new(curves.outputs["Color"], bsdf.inputs["Emission Color"])
    m = bridge.material_data(mat)
    assert m.ignored == ()
    g = m.graph
    rnode, = [n for n in g.nodes if n.op == "COLOR_RAMP"]
    table = np.asarray(g.consts[rnode.args[1][1]]).reshape(-1, 4)
    assert table.shape == (257, 4) and rnode.props == (True,)
    assert np.allclose(table[100], ramp.color_ramp.evaluate(100 / 256))
    # the whole graph against Blender's own evaluation of the ramp and the curves at some u
    u = np.array([0.05, 0.3, 0.41, 0.77])
    uv = np.stack([u, np.zeros_like(u)], 1)
    got = ng.evaluate(g, ng.Surface(len(u), uv=[uv]))["emission"]
    cm = curves.mapping
    cm.initialize()
    for i, x in enumerate(u):
        c = ramp.color_ramp.evaluate(float(x))[:3]
        want = [cm.evaluate(cm.curves[k], cm.evaluate(cm.curves[3], c[k])) for k in range(3)]
        # measured 4e-6 (the 257-entry tables' linear interpolation of Blender's curves)
        assert np.allclose(got[i], want, atol=1e-4), (x, got[i], want)


def test_what_is_not_followed_is_named(addon):
    mat, nt, bsdf = _emission_material("hdribl_ng_named")
    vm = nt.nodes.new("ShaderNodeVectorMath")
    vm.operation = "REFRACT"
    nt.links.new(vm.outputs[0], bsdf.inputs["Emission Color"])
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    nt.links.new(nt.nodes.new("ShaderNodeTexChecker").outputs["Color"], mix.inputs[6])
    nt.links.new(mix.outputs[2], bsdf.inputs["Base Color"])
    nt.links.new(nt.nodes.new("ShaderNodeWireframe").outputs[0], bsdf.inputs["Roughness"])
    m = bridge.material_data(mat)
    text = " | ".join(m.ignored)
    for what in ("Emission Color <- Vector Math: Vector Math REFRACT", "Base Color <- Mix: Checker Texture (Color)",
                 "Roughness <- Wireframe"):
        assert what in text, (what, text)
    assert len(m.ignored) == 3 and m.graph is None


def test_constant_graphs_become_plain_values(addon):
    """An RGB node through a Gamma node, a Value through Math: one value each, so the
    material is the plain variant (no graph)."""
    mat, nt, bsdf, _out = ts.principled("hdribl_ng_const")
    rgb = nt.nodes.new("ShaderNodeRGB")
    rgb.outputs[0].default_value = (0.5, 0.25, 1.0, 1.0)
    gamma = nt.nodes.new("ShaderNodeGamma")
    gamma.inputs["Gamma"].default_value = 2.0
    nt.links.new(rgb.outputs[0], gamma.inputs["Color"])
    nt.links.new(gamma.outputs[0], bsdf.inputs["Base Color"])
    math_node = nt.nodes.new("ShaderNodeMath")
    math_node.operation = "MULTIPLY"
    math_node.inputs[1].default_value = 0.5
    nt.links.new(nt.nodes.new("ShaderNodeValue").outputs[0], math_node.inputs[0])
    nt.nodes["Value"].outputs[0].default_value = 0.8
    nt.links.new(math_node.outputs[0], bsdf.inputs["Roughness"])
    m = bridge.material_data(mat)
    assert m.graph is None and m.ignored == ()
    assert m.color == pytest.approx((0.25, 0.0625, 1.0)) and m.roughness == pytest.approx(0.4)
