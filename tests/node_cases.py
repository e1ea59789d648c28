"""Node-graph cases on the emission plane (helper module, not a test file): each case links a
node graph into a Principled BSDF's Emission Color (base colour black, no specular layer,
strength 1), so the plane of tests/texture_scenes.py shows the graph's colour exactly, in Cycles
at 1 spp as in hdribl. The graph reads two smooth test images (A, B), the plane's UVs and a
colour attribute that is affine in the UV (so any triangulation interpolates it exactly).

:func:`reference` evaluates the bridge's graph of a material (core/nodegraph.py evaluate, fp64)
at every pixel centre: what tests/test_nodegraph_gpu.py compares hdribl with and
tests/test_nodegraph_cycles.py compares Cycles with.

A case's ``edges``: its colour jumps somewhere on the plane (Closest lookups, steps, a Constant
ramp, a hue that wraps), so fp32 and fp64 may fall on either side at a few pixels.
"""
from __future__ import annotations

import bpy  # noqa: I001  (bpy first: it puts bmesh on the path)
import bmesh
import numpy as np

import texture_scenes as ts
from hdribl_addon import bridge
from hdribl_addon.core import nodegraph as ng

SIZE = 32  # pixels per side; the T x T images are magnified 4 x (mip 0, as Cycles reads them)
T = 8


def _smooth(seed: int) -> np.ndarray:
    """(T, T, 4) periodic colours in [0.05, 0.95], alpha in [0.2, 1] (repeat-safe)."""
    rng = np.random.default_rng(seed)
    c = (np.arange(T) + 0.5) / T
    uu, vv = np.meshgrid(c, c)
    chans = []
    for _ in range(4):
        a, b = rng.uniform(0, 2 * np.pi, 2)
        chans.append(0.5 + 0.22 * np.sin(2 * np.pi * uu + a) + 0.22 * np.cos(2 * np.pi * vv + b))
    px = np.stack(chans, -1)
    px[..., 3] = 0.2 + 0.8 * px[..., 3]
    return px


PIXELS = {"A": _smooth(21), "B": _smooth(22)}


def attribute_color(uv: np.ndarray) -> np.ndarray:
    """(…, 4) the plane's colour attribute at ``uv``: affine, so exact under interpolation."""
    u, v = uv[..., 0], uv[..., 1]
    return np.stack([0.2 + 0.6 * u, 0.8 - 0.5 * v, 0.3 + 0.3 * u + 0.2 * v, 0.4 + 0.5 * u], -1)


def images() -> dict:
    return {k: ts.image(f"hdribl_nodecase_{k}", v) for k, v in PIXELS.items()}


def add_color_attribute(mesh, name: str = "Col") -> None:
    """A FLOAT_COLOR corner attribute of attribute_color at the plane's corners, the default one."""
    attr = mesh.color_attributes.new(name=name, type="FLOAT_COLOR", domain="CORNER")
    uv = np.array([loop.uv[:] for loop in mesh.uv_layers[0].data])
    attr.data.foreach_set("color", attribute_color(uv).astype(np.float32).ravel())
    mesh.color_attributes.active_color = attr
    mesh.color_attributes.render_color_index = list(mesh.color_attributes).index(attr)
    mesh.update()


# --- building blocks -----------------------------------------------------------------------------

class Case:
    """One graph: ``build(nt, bsdf, imgs)`` returns the socket to link into Emission Color.
    ``backfacing``: the plane's face reversed (its normal -Z), so the camera sees its back.
    ``tol``: the largest error against Cycles where its own differentials set it (Bump)."""

    def __init__(self, build, edges: bool = False, backfacing: bool = False, tol: float | None = None):
        self.build, self.edges, self.backfacing, self.tol = build, edges, backfacing, tol


def _tex(nt, img, vector=None, interpolation="Linear", extension="REPEAT"):
    t = ts.image_node(nt, img, vector)
    t.interpolation, t.extension = interpolation, extension
    return t


def _mix(nt, blend, a, b, fac=0.7, clamp_factor=True, clamp_result=False):
    m = nt.nodes.new("ShaderNodeMix")
    m.data_type, m.blend_type = "RGBA", blend
    m.clamp_factor, m.clamp_result = clamp_factor, clamp_result
    if isinstance(fac, float):
        m.inputs[0].default_value = fac
    else:
        nt.links.new(fac, m.inputs[0])
    nt.links.new(a, m.inputs[6])
    nt.links.new(b, m.inputs[7])
    return m.outputs[2]


def _sep(nt, color, mode="RGB"):
    s = nt.nodes.new("ShaderNodeSeparateColor")
    s.mode = mode
    nt.links.new(color, s.inputs[0])
    return s.outputs


def _math(nt, op, a, b=0.5, c=0.0, clamp=False):
    m = nt.nodes.new("ShaderNodeMath")
    m.operation, m.use_clamp = op, clamp
    for i, x in enumerate((a, b, c)):
        if isinstance(x, float):
            m.inputs[i].default_value = x
        else:
            nt.links.new(x, m.inputs[i])
    return m.outputs[0]


def _spread(nt, x, lo=-2.0, hi=2.0):
    """x in [0, 1] mapped to [lo, hi] (Map Range, Linear): the Math cases see negatives too."""
    m = nt.nodes.new("ShaderNodeMapRange")
    m.clamp = False
    m.inputs[3].default_value, m.inputs[4].default_value = lo, hi
    nt.links.new(x, m.inputs[0])
    return m.outputs[0]


def _combine(nt, r, g, b, mode="RGB"):
    c = nt.nodes.new("ShaderNodeCombineColor")
    c.mode = mode
    for i, x in enumerate((r, g, b)):
        if isinstance(x, float):
            c.inputs[i].default_value = x
        else:
            nt.links.new(x, c.inputs[i])
    return c.outputs[0]


def _wide_uv(nt, lo=-0.5, hi=1.5):
    """The UV mapped to [lo, hi] (Mapping, Point), so the image's extension shows."""
    m = nt.nodes.new("ShaderNodeMapping")
    m.inputs["Location"].default_value = (lo, lo, 0.0)
    m.inputs["Scale"].default_value = (hi - lo, hi - lo, 1.0)
    nt.links.new(nt.nodes.new("ShaderNodeTexCoord").outputs["UV"], m.inputs["Vector"])
    return m.outputs[0]


def _math_case(op, spread=True):
    def build(nt, bsdf, imgs):
        r, g, _b = _sep(nt, _tex(nt, imgs["A"]).outputs["Color"])
        a, b = (_spread(nt, r), _spread(nt, g, -1.5, 2.5)) if spread else (r, g)
        x = _math(nt, op, a, b, _spread(nt, _sep(nt, _tex(nt, imgs["B"]).outputs["Color"])[0], 0.0, 1.0))
        return _combine(nt, x, _math(nt, "MULTIPLY", x, 0.5), 0.25)
    return build


def _vector_math_case(op):
    def build(nt, bsdf, imgs):
        vm = nt.nodes.new("ShaderNodeVectorMath")
        vm.operation = op
        nt.links.new(_tex(nt, imgs["A"]).outputs["Color"], vm.inputs[0])
        nt.links.new(_tex(nt, imgs["B"]).outputs["Color"], vm.inputs[1])
        vm.inputs[2].default_value = (0.3, 0.6, 0.9)
        vm.inputs[3].default_value = 1.7
        value = op in ("DOT_PRODUCT", "DISTANCE", "LENGTH")
        return vm.outputs[1 if value else 0]
    return build


def _blend_case(blend):
    return lambda nt, bsdf, imgs: _mix(nt, blend, _tex(nt, imgs["A"]).outputs["Color"], _tex(nt, imgs["B"]).outputs["Color"])


def _image_case(interpolation, extension):
    return lambda nt, bsdf, imgs: _tex(nt, imgs["A"], _wide_uv(nt), interpolation, extension).outputs["Color"]


def _node(nt, kind, inputs: dict, **props):
    n = nt.nodes.new(kind)
    for k, v in props.items():
        setattr(n, k, v)
    for ident, x in inputs.items():
        sock = next(s for s in n.inputs if s.identifier == ident)
        if isinstance(x, (float, tuple)):
            sock.default_value = x
        else:
            nt.links.new(x, sock)
    return n


def _adjust_cases() -> dict:
    A = lambda nt, imgs: _tex(nt, imgs["A"]).outputs["Color"]  # noqa: E731
    B = lambda nt, imgs: _tex(nt, imgs["B"]).outputs["Color"]  # noqa: E731
    def alpha(nt, imgs):
        return _tex(nt, imgs["B"]).outputs["Alpha"]
    return {
        "invert": Case(lambda nt, b, i: _node(nt, "ShaderNodeInvert", {"Fac": alpha(nt, i), "Color": A(nt, i)}).outputs[0]),
        "gamma": Case(lambda nt, b, i: _node(nt, "ShaderNodeGamma", {"Color": A(nt, i),
                                                                      "Gamma": _spread(nt, alpha(nt, i), 0.3, 3.0)}).outputs[0]),
        "bright_contrast": Case(lambda nt, b, i: _node(nt, "ShaderNodeBrightContrast", {
            "Color": A(nt, i), "Bright": 0.1, "Contrast": _spread(nt, alpha(nt, i), -0.5, 1.5)}).outputs[0]),
        "hue_saturation_value": Case(lambda nt, b, i: _node(nt, "ShaderNodeHueSaturation", {
            "Hue": alpha(nt, i), "Saturation": 1.4, "Value": 0.9, "Fac": 0.8, "Color": A(nt, i)}).outputs[0], edges=True),
        "clamp_minmax": Case(lambda nt, b, i: _combine(nt, _node(nt, "ShaderNodeClamp", {
            "Value": _spread(nt, alpha(nt, i)), "Min": -0.5, "Max": 0.75}).outputs[0], 0.5, 0.5)),
        "clamp_range_swapped": Case(lambda nt, b, i: _combine(nt, _node(nt, "ShaderNodeClamp", {
            "Value": _spread(nt, alpha(nt, i)), "Min": 0.75, "Max": -0.5}, clamp_type="RANGE").outputs[0], 0.5, 0.5)),
        "map_range_clamped": Case(lambda nt, b, i: _combine(nt, _node(nt, "ShaderNodeMapRange", {
            "Value": alpha(nt, i), "From Min": 0.3, "From Max": 0.8, "To Min": 1.0, "To Max": 0.2}, clamp=True).outputs[0],
            0.5, 0.5)),
        "map_range_stepped": Case(lambda nt, b, i: _combine(nt, _node(nt, "ShaderNodeMapRange", {
            "Value": alpha(nt, i), "Steps": 3.0}, interpolation_type="STEPPED").outputs[0], 0.5, 0.5), edges=True),
        "map_range_smootherstep": Case(lambda nt, b, i: _combine(nt, _node(nt, "ShaderNodeMapRange", {
            "Value": alpha(nt, i), "From Min": 0.8, "From Max": 0.3}, interpolation_type="SMOOTHERSTEP").outputs[0],
            0.5, 0.5)),
        "map_range_vector": Case(lambda nt, b, i: _node(nt, "ShaderNodeMapRange", {
            "Vector": A(nt, i), "From_Min_FLOAT3": (0.2, 0.3, 0.1), "To_Max_FLOAT3": (2.0, -1.0, 0.5)},
            data_type="FLOAT_VECTOR", interpolation_type="SMOOTHSTEP").outputs[1]),
        "separate_hsv_combine_hsl": Case(lambda nt, b, i: _combine(nt, *_sep(nt, A(nt, i), "HSV"), mode="HSL")),
        "separate_hsl_combine_hsv": Case(lambda nt, b, i: _combine(nt, *_sep(nt, A(nt, i), "HSL"), mode="HSV")),
        "xyz": Case(lambda nt, b, i: _node(nt, "ShaderNodeCombineXYZ", {
            "X": _math(nt, "SINE", _node(nt, "ShaderNodeSeparateXYZ", {"Vector": _wide_uv(nt)}).outputs[1], 1.0),
            "Y": _node(nt, "ShaderNodeSeparateXYZ", {"Vector": B(nt, i)}).outputs[0], "Z": 0.3}).outputs[0]),
        "mix_float_and_vector": Case(lambda nt, b, i: _node(nt, "ShaderNodeMix", {
            "Factor_Vector": B(nt, i), "A_Vector": A(nt, i), "B_Vector": (1.0, 0.2, 0.0)},
            data_type="VECTOR", factor_mode="NON_UNIFORM").outputs[1]),
        "mix_unclamped_factor": Case(lambda nt, b, i: _mix(nt, "MIX", A(nt, i), B(nt, i),
                                                            _spread(nt, alpha(nt, i), -0.5, 1.5), clamp_factor=False)),
        "mix_add_clamped_result": Case(lambda nt, b, i: _mix(nt, "ADD", A(nt, i), B(nt, i), 1.0, clamp_result=True)),
        "mixrgb_legacy_overlay": Case(lambda nt, b, i: _node(nt, "ShaderNodeMixRGB", {
            "Fac": _spread(nt, alpha(nt, i), 0.0, 1.5), "Color1": A(nt, i), "Color2": B(nt, i)},
            blend_type="OVERLAY").outputs[0]),
        "color_ramp_linear": Case(lambda nt, b, i: _ramp(nt, alpha(nt, i), "LINEAR")),
        "color_ramp_constant": Case(lambda nt, b, i: _ramp(nt, alpha(nt, i), "CONSTANT"), edges=True),
        "color_ramp_alpha": Case(lambda nt, b, i: _combine(nt, _ramp(nt, alpha(nt, i), "B_SPLINE", out="Alpha"), 0.2, 0.2)),
        "rgb_curves": Case(lambda nt, b, i: _curves(nt, A(nt, i))),
        # the rotation varies per pixel, so the UV's screen derivatives, and with them the sampler's
        # mip level, jump where it changes fastest (Cycles reads mip 0): a few pixels blur
        "mapping_linked_rotation": Case(lambda nt, b, i: _tex(nt, i["B"], _node(nt, "ShaderNodeMapping", {
            "Vector": nt.nodes.new("ShaderNodeTexCoord").outputs["UV"],
            "Rotation": _node(nt, "ShaderNodeCombineXYZ", {"Z": _spread(nt, alpha(nt, i), -1.0, 1.0)}).outputs[0],
            "Scale": (1.5, 0.8, 1.0)}).outputs[0]).outputs["Color"], edges=True),
        "mapping_texture": Case(lambda nt, b, i: _tex(nt, i["B"], _node(nt, "ShaderNodeMapping", {
            "Vector": nt.nodes.new("ShaderNodeTexCoord").outputs["UV"], "Location": (0.2, -0.1, 0.0),
            "Rotation": (0.0, 0.0, 0.6), "Scale": (0.7, 1.3, 1.0)}, vector_type="TEXTURE").outputs[0]).outputs["Color"]),
        "vertex_color": Case(lambda nt, b, i: _mix(nt, "MULTIPLY", A(nt, i),
                                                   nt.nodes.new("ShaderNodeVertexColor").outputs["Color"], 1.0)),
        "vertex_color_alpha_named": Case(lambda nt, b, i: _combine(
            nt, _node(nt, "ShaderNodeVertexColor", {}, layer_name="Col").outputs["Alpha"], 0.3, 0.6)),
        "attribute_node": Case(lambda nt, b, i: _node(nt, "ShaderNodeAttribute", {}, attribute_name="Col").outputs["Color"]),
        "group_screen": Case(lambda nt, b, i: _group(nt, A(nt, i), alpha(nt, i))),
    }


def _tilted_normal(nt):
    """A unit world normal that tilts with the UV, from facing the camera (0, 0, 1) at the
    centre to 73 degrees off it at the corners (Vector Math Normalize of (2u-1, 2v-1, 0.3)·k)."""
    sep = _node(nt, "ShaderNodeSeparateXYZ", {"Vector": nt.nodes.new("ShaderNodeTexCoord").outputs["UV"]})
    xyz = _node(nt, "ShaderNodeCombineXYZ", {"X": _spread(nt, sep.outputs[0], -1.0, 1.0),
                                             "Y": _spread(nt, sep.outputs[1], -1.0, 1.0), "Z": 0.3})
    return _node(nt, "ShaderNodeVectorMath", {"Vector": xyz.outputs[0]}, operation="NORMALIZE").outputs[0]


def _view_cases() -> dict:
    """Fresnel and Layer Weight: the orthographic camera's view is (0, 0, 1) on the whole plane,
    so the angle comes from a tilted Normal input, or is 0 with the plane's own normal."""
    alpha = lambda nt, i: _tex(nt, i["B"]).outputs["Alpha"]  # noqa: E731  in [0.2, 1]
    A = lambda nt, i: _tex(nt, i["A"]).outputs["Color"]  # noqa: E731

    def fresnel(nt, i, normal=True):
        n = _node(nt, "ShaderNodeFresnel", {"IOR": _spread(nt, alpha(nt, i), 0.6, 3.0)})
        if normal:
            nt.links.new(_tilted_normal(nt), n.inputs["Normal"])
        return n.outputs[0]

    def layer(nt, i, out, normal=True):
        n = _node(nt, "ShaderNodeLayerWeight", {"Blend": _spread(nt, alpha(nt, i), -0.1, 1.1)})
        if normal:
            nt.links.new(_tilted_normal(nt), n.inputs["Normal"])
        return n.outputs[out]

    def mixed(nt, i, out, normal=True):  # a Layer Weight output as a Mix factor between two colours
        return _mix(nt, "MIX", A(nt, i), _combine(nt, 0.9, 0.4, 0.1), layer(nt, i, out, normal))

    return {
        "fresnel": Case(lambda nt, b, i: _combine(nt, fresnel(nt, i), 0.3, 0.1)),
        "fresnel_plane_normal": Case(lambda nt, b, i: _mix(nt, "MULTIPLY", A(nt, i),
                                                           _combine(nt, fresnel(nt, i, False), 0.5, 0.5), 1.0)),
        "fresnel_backfacing": Case(lambda nt, b, i: _combine(nt, fresnel(nt, i), 0.3, fresnel(nt, i, False)),
                                   backfacing=True),
        "layer_weight_fresnel": Case(lambda nt, b, i: _combine(nt, layer(nt, i, "Fresnel"), 0.3, 0.1)),
        "layer_weight_facing": Case(lambda nt, b, i: _combine(nt, layer(nt, i, "Facing"), 0.3, 0.1)),
        "layer_weight_mix": Case(lambda nt, b, i: mixed(nt, i, "Facing")),
        "layer_weight_backfacing": Case(lambda nt, b, i: _combine(nt, layer(nt, i, "Fresnel"), layer(nt, i, "Facing"),
                                                                  layer(nt, i, "Fresnel", False)), backfacing=True),
    }


VIEW_CASES = tuple(_view_cases())


def _uv_height(nt):
    """A smooth height of the UV: 0.08 sin(4 pi u) + 0.05 cos(2 pi (u + v)) (Math nodes)."""
    sep = _node(nt, "ShaderNodeSeparateXYZ", {"Vector": nt.nodes.new("ShaderNodeTexCoord").outputs["UV"]})
    u, v = sep.outputs[0], sep.outputs[1]
    a = _math(nt, "MULTIPLY", _math(nt, "SINE", _math(nt, "MULTIPLY", u, 4 * np.pi)), 0.08)
    b = _math(nt, "MULTIPLY", _math(nt, "COSINE", _math(nt, "MULTIPLY", _math(nt, "ADD", u, v), 2 * np.pi)), 0.05)
    return _math(nt, "ADD", a, b)


def _as_color(nt, n):
    """A unit normal shown as a colour: 0.5 + 0.5 n (Vector Math Multiply Add)."""
    return _node(nt, "ShaderNodeVectorMath", {"Vector": n, "Vector_001": (0.5, 0.5, 0.5), "Vector_002": (0.5, 0.5, 0.5)},
                 operation="MULTIPLY_ADD").outputs[0]


def _bump(nt, height, strength=1.0, distance=1.0, invert=False, filter_width=0.01, normal=None):
    inputs = {"Strength": strength, "Distance": distance, "Height": height}
    n = _node(nt, "ShaderNodeBump", inputs, invert=invert)
    fw = next((s for s in n.inputs if s.identifier == "Filter Width"), None)
    if fw is not None:
        fw.default_value = filter_width
    if normal is not None:
        nt.links.new(normal, n.inputs["Normal"])
    return n.outputs[0]


def _bump_cases() -> dict:
    """Bump's normal shown as the emission colour (_as_color), of a smooth height: Math of the
    UV, or an image read with Cubic interpolation (smooth between texels). A filter width of
    0.01 pixel (0.1: Blender's default) keeps Cycles' finite differences, taken along other
    axes than ours, within 1e-3 of the derivative."""
    red = lambda nt, i: _sep(nt, _tex(nt, i["A"], interpolation="Cubic").outputs["Color"])[0]  # noqa: E731
    # measured against Cycles (Blender 5.0.1): max 2.8e-4 at a filter width of 0.01 (1.0e-3 seen
    # from behind), 1.7e-3 at 0.1 (the finite differences' own error); bounds 3x
    tol = 1e-3
    return {
        "bump": Case(lambda nt, b, i: _as_color(nt, _bump(nt, _uv_height(nt))), tol=tol),
        "bump_invert_strength": Case(lambda nt, b, i: _as_color(nt, _bump(nt, _uv_height(nt), 0.6, 0.5, True)),
                                     tol=tol),
        "bump_image": Case(lambda nt, b, i: _as_color(nt, _bump(nt, red(nt, i), distance=0.3)), tol=tol),
        "bump_normal_input": Case(lambda nt, b, i: _as_color(nt, _bump(nt, _uv_height(nt), 0.8, 0.7,
                                                                       normal=_tilted_normal(nt))), tol=tol),
        "bump_backfacing": Case(lambda nt, b, i: _as_color(nt, _bump(nt, _uv_height(nt))), backfacing=True, tol=3e-3),
        "bump_filter_width_default": Case(lambda nt, b, i: _as_color(nt, _bump(nt, _uv_height(nt), filter_width=0.1)),
                                          tol=5e-3),
    }


BUMP_CASES = tuple(_bump_cases())


def _coord(nt, out):
    return nt.nodes.new("ShaderNodeTexCoord").outputs[out]


def _texcoord_cases() -> dict:
    """Texture Coordinate Object (the plane's own coordinates, x, y in [-1, 1]) and Normal (its
    object-space normal, towards the eye on a back face), as colours and as a Bump's height."""
    def obj_height(nt):
        x = _node(nt, "ShaderNodeSeparateXYZ", {"Vector": _coord(nt, "Object")}).outputs[0]
        return _math(nt, "MULTIPLY", _math(nt, "SINE", _math(nt, "MULTIPLY", x, 5.0)), 0.1)
    return {
        "texcoord_object": Case(lambda nt, b, i: _as_color(nt, _coord(nt, "Object"))),
        "texcoord_normal": Case(lambda nt, b, i: _as_color(nt, _coord(nt, "Normal"))),
        "texcoord_normal_backfacing": Case(lambda nt, b, i: _as_color(nt, _coord(nt, "Normal")), backfacing=True),
        "bump_object_height": Case(lambda nt, b, i: _as_color(nt, _bump(nt, obj_height(nt))), tol=1e-3),
    }


TEXCOORD_CASES = tuple(_texcoord_cases())


def _ramp(nt, fac, interpolation, out="Color"):
    n = nt.nodes.new("ShaderNodeValToRGB")
    ramp = n.color_ramp
    ramp.interpolation = interpolation
    ramp.elements[0].position, ramp.elements[0].color = 0.25, (0.9, 0.1, 0.2, 0.3)
    ramp.elements[1].position, ramp.elements[1].color = 0.85, (0.1, 0.7, 1.0, 1.0)
    ramp.elements.new(0.55).color = (1.0, 0.9, 0.1, 0.6)
    nt.links.new(fac, n.inputs[0])
    return n.outputs[out]


def _curves(nt, color):
    n = nt.nodes.new("ShaderNodeRGBCurve")
    n.mapping.curves[3].points.new(0.4, 0.55)
    n.mapping.curves[0].points.new(0.5, 0.2)
    n.mapping.curves[2].points[1].location = (0.8, 0.6)
    n.inputs["Fac"].default_value = 0.9
    nt.links.new(color, n.inputs["Color"])
    return n.outputs[0]


def _group(nt, color, fac):
    tree = bpy.data.node_groups.get("hdribl_nodecase_group")
    if tree is None:
        tree = bpy.data.node_groups.new("hdribl_nodecase_group", "ShaderNodeTree")
        tree.interface.new_socket("Color", in_out="INPUT", socket_type="NodeSocketColor")
        tree.interface.new_socket("Fac", in_out="INPUT", socket_type="NodeSocketFloat")
        tree.interface.new_socket("Result", in_out="OUTPUT", socket_type="NodeSocketColor")
        gi, go = tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")
        m = tree.nodes.new("ShaderNodeMix")
        m.data_type, m.blend_type = "RGBA", "SCREEN"
        m.inputs[7].default_value = (0.2, 0.4, 0.9, 1.0)
        tree.links.new(gi.outputs[0], m.inputs[6])
        tree.links.new(gi.outputs[1], m.inputs[0])
        tree.links.new(m.outputs[2], go.inputs[0])
    g = nt.nodes.new("ShaderNodeGroup")
    g.node_tree = tree
    nt.links.new(color, g.inputs[0])
    nt.links.new(fac, g.inputs[1])
    return g.outputs[0]


BLENDS = ("MIX", "DARKEN", "MULTIPLY", "BURN", "LIGHTEN", "SCREEN", "DODGE", "ADD", "OVERLAY", "SOFT_LIGHT",
          "LINEAR_LIGHT", "DIFFERENCE", "EXCLUSION", "SUBTRACT", "DIVIDE", "HUE", "SATURATION", "COLOR", "VALUE")
MATH_OPS = ("ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "POWER", "LOGARITHM", "SQRT", "INVERSE_SQRT",
            "ABSOLUTE", "EXPONENT", "MINIMUM", "MAXIMUM", "SMOOTH_MIN", "SMOOTH_MAX", "FRACT", "MODULO",
            "FLOORED_MODULO", "WRAP", "PINGPONG", "SINE", "ARCTAN2", "TANH", "ARCSINE", "ARCCOSINE", "LESS_THAN",
            "ROUND", "SNAP",
            "SIGN", "COMPARE", "TRUNC")
STEPPY = {"LESS_THAN", "ROUND", "SNAP", "SIGN", "COMPARE", "TRUNC", "FRACT", "MODULO", "FLOORED_MODULO", "WRAP",
          "PINGPONG", "ARCTAN2", "LOGARITHM", "DIVIDE", "INVERSE_SQRT"}
VECTOR_OPS = ("CROSS_PRODUCT", "PROJECT", "DOT_PRODUCT", "DISTANCE", "LENGTH", "NORMALIZE", "SCALE", "SNAP", "WRAP",
              "MULTIPLY_ADD", "MINIMUM", "SINE")

CASES: dict = {}
CASES.update({f"blend_{b}": Case(_blend_case(b), edges=b in ("HUE", "COLOR", "SATURATION", "OVERLAY")) for b in BLENDS})
CASES.update({f"math_{op}": Case(_math_case(op), edges=op in STEPPY) for op in MATH_OPS})
CASES.update({f"vector_{op}": Case(_vector_math_case(op), edges=op in ("SNAP", "WRAP")) for op in VECTOR_OPS})
CASES.update({f"image_{i}_{e}": Case(_image_case(i, e), edges=i == "Closest" or e == "REPEAT" and i != "Linear")
              for i in ("Closest", "Linear", "Cubic") for e in ("REPEAT", "EXTEND", "CLIP", "MIRROR")})
CASES.update(_adjust_cases())
CASES.update(_view_cases())
CASES.update(_bump_cases())
CASES.update(_texcoord_cases())


def scene(hdri: str, name: str):
    """(scene, material) of case ``name`` on the plane, with the colour attribute."""
    mat = _case_material(name, images())
    sc, plane = ts.plane_scene(hdri, mat, size=SIZE, name="hdribl_nodecase_scene")
    add_color_attribute(plane.data)
    if CASES[name].backfacing:
        reverse_face(plane.data)
    return sc, mat


def reverse_face(mesh) -> None:
    """The plane's face reversed (normal -Z; each corner keeps its UV and colour)."""
    bm = bmesh.new()
    bm.from_mesh(mesh)
    bmesh.ops.reverse_faces(bm, faces=bm.faces[:])
    bm.to_mesh(mesh)
    bm.free()
    mesh.update()


def reference(mat) -> np.ndarray:
    """(SIZE, SIZE, 3) fp64 emission of the material's graph at every pixel centre, rows bottom-up."""
    data = bridge.material_data(mat)
    assert data.ignored == (), data.ignored
    g = data.graph
    uv = ts.pixel_uvs(SIZE).reshape(-1, 2)
    imgs = [PIXELS[ref.key.split("|")[0].rsplit("_", 1)[1]] for ref in g.images]
    back = bool(mat.get("hdribl_case_backfacing", False))  # the name may have a .001 suffix
    out = ng.evaluate(g, plane_surface(g, uv, imgs, back))
    e = out["emission"] if "emission" in out else np.broadcast_to(data.emission_color, (len(uv), 3))
    return e.reshape(SIZE, SIZE, 3) * data.emission_strength


def plane_surface(g, uv: np.ndarray, imgs: list, back: bool, offsets: bool = True) -> ng.Surface:
    """What the graph reads on the plane at ``uv`` (P, 2): the camera looks down -Z, so the eye
    is along +Z; the plane's normal is +Z (-Z reversed); one pixel is 2 / SIZE along X or Y in
    the world and 1 / SIZE in u or v, so the Surface t pixels away is the one at uv + t / SIZE."""
    p = len(uv)
    step = 2.0 / SIZE

    def offset(axis, t):
        moved = uv.copy()
        moved[:, axis] += t / SIZE
        return plane_surface(g, moved, imgs, back, offsets=False)

    return ng.Surface(p, uv=[uv] * len(g.uv_maps), attributes=[attribute_color(uv) for _a in g.attributes],
                      images=imgs, normal=np.broadcast_to((0.0, 0.0, -1.0 if back else 1.0), (p, 3)),
                      view=np.broadcast_to((0.0, 0.0, 1.0), (p, 3)), backfacing=np.full(p, back),
                      dpdx=np.broadcast_to((step, 0.0, 0.0), (p, 3)), dpdy=np.broadcast_to((0.0, step, 0.0), (p, 3)),
                      offset=offset if offsets else None,
                      object_position=np.stack([2 * uv[:, 0] - 1, 2 * uv[:, 1] - 1, np.zeros(p)], -1),
                      object_normal=np.broadcast_to((0.0, 0.0, -1.0 if back else 1.0), (p, 3)))


def errors(ours: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Per-pixel absolute RGB error over the larger of 1 and the reference's magnitude."""
    return np.abs(ours[..., :3] - ref).max(-1) / np.maximum(np.abs(ref).max(-1), 1.0)



def _case_material(name: str, imgs: dict):
    mat, nt, bsdf, _out = ts.principled(f"hdribl_nodecase_{name}", base=(0.0, 0.0, 0.0), specular=0.0)
    bsdf.inputs["Emission Strength"].default_value = 1.0
    nt.links.new(CASES[name].build(nt, bsdf, imgs), bsdf.inputs["Emission Color"])
    mat["hdribl_case_backfacing"] = CASES[name].backfacing
    return mat


def grid_scene(hdri: str, names) -> tuple:
    """(scene, {name: (material, (row slice, column slice))}): every case on its own plane, side by
    side, under one orthographic camera that gives each plane exactly SIZE x SIZE pixels at
    the single plane's pixel centres (one Cycles render for all of them)."""
    names = list(names)
    cols = int(np.ceil(np.sqrt(len(names))))
    rows = int(np.ceil(len(names) / cols))
    imgs = images()  # once: a new image of a name replaces the old one under every material
    mats = [_case_material(name, imgs) for name in names]
    sc, plane0 = ts.plane_scene(hdri, mats[0], size=SIZE, name="hdribl_nodecase_grid")
    sc.collection.objects.unlink(plane0)
    tiles = {}
    for k, (name, mat) in enumerate(zip(names, mats)):
        me = ts.plane_mesh(f"hdribl_nodecase_plane_{k}")
        add_color_attribute(me)
        if CASES[name].backfacing:
            reverse_face(me)
        me.materials.append(mat)
        ob = bpy.data.objects.new(f"hdribl_nodecase_{name}", me)
        i, j = k % cols, k // cols
        ob.location = (2 * i - (cols - 1), 2 * j - (rows - 1), 0.0)
        sc.collection.objects.link(ob)
        tiles[name] = (mat, (slice(j * SIZE, (j + 1) * SIZE), slice(i * SIZE, (i + 1) * SIZE)))
    cam = sc.camera
    cam.data.ortho_scale = 2.0 * max(cols, rows)
    cam.data.sensor_fit = "HORIZONTAL" if cols >= rows else "VERTICAL"
    sc.render.resolution_x, sc.render.resolution_y = cols * SIZE, rows * SIZE
    return sc, tiles
