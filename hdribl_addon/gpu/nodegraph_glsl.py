"""A material's node graph (core/nodegraph.py) as GLSL: one function, ``surface_graph()``, that
computes every followed input of the material per fragment, node by node in the graph's order,
with the operations of shaders/material/node_ops.glsl (fp64 twin: core/nodegraph.py evaluate).

Never imports bpy. The program depends on the graph's shape only (NodeGraph.shape: its
structure, not its constants, images or UV map names): constants are read from the
MaterialBlock's rows (GRAPH_CONST(row), gpu/materials.py material_block), images from samplers
img0 .. imgK, UV maps and attributes from varyings v_uv0 .., v_col0 .. (shaders/material/
mesh_vert.glsl), so materials of one shape compile one shader (:func:`program` is cached by
shape).

What ``surface_graph()`` reads and writes (shaders/material/surface_inputs.glsl declares them):
g_N (the unit interpolated world normal) and g_T (world_tan) for Normal Map nodes; it sets
g_color, g_roughness, g_metallic, g_emission, g_alpha, g_normal for the outputs the graph has
(defines GRAPH_COLOR, ...), each made finite (graph_finite), the colour clamped to >= 0 and
the normal normalised (g_N where it is zero). A graph with Fresnel or Layer Weight nodes
(GraphProgram.view: GRAPH_VIEW) also reads g_V and g_backfacing (shaders/material/node_view.glsl).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

from ..core import nodegraph as ng

GLSL_TYPE = {ng.FLOAT: "float", ng.COLOR: "vec3", ng.VECTOR: "vec3"}
MAP_KINDS = {"LINEAR": 0, "STEPPED": 1, "SMOOTHSTEP": 2, "SMOOTHERSTEP": 3}


@dataclass(frozen=True)
class GraphProgram:
    """The GLSL of one graph shape: ``source`` (defines nothing; gpu/materials.py declares
    the defines, samplers, attributes and varyings from the counts here), ``name`` (a file
    name unique to the source, for gpu/shader_lib.py), the graph's output names, and how many
    vec4 constant rows, images, UV maps and attributes it reads, whether it reads tangents, and
    whether it reads the view (Fresnel, Layer Weight: node_view.glsl)."""

    source: str
    name: str
    outputs: tuple
    const_rows: int
    images: int
    uv_maps: int
    attributes: int
    tangent: bool
    view: bool = False
    object_coords: bool = False


def _b(x) -> str:
    return "true" if x else "false"


# operations whose GLSL is in node_view.glsl (GraphProgram.view)
VIEW_NODES = ng.VIEW_OPS | {"BUMP", "OBJECT_NORMAL"}
# operations that read the object-space position and normal (GraphProgram.object_coords)
OBJECT_NODES = {"OBJECT_POSITION", "OBJECT_NORMAL"}


def _f(x: float) -> str:
    return repr(float(x))


class _Writer:
    def __init__(self, graph: ng.NodeGraph):
        self.graph = graph
        self.offsets = graph.const_offsets()
        self.lines: list[str] = []
        self.tag = ""  # a Bump's copies of its height's nodes: n<i>_<port><tag>
        self.shift = None  # (axis "x" / "y", filter width) in those copies
        self.index = 0  # the node being written

    def ref(self, r, want: str | None = None) -> str:
        """GLSL expression of a reference (a constant row or a node output)."""
        if r[0] == "c":
            row = self.offsets[r[1]]
            typ = ng.ref_type(self.graph, r)
            if typ == ng.TABLE:
                return str(row)
            return f"GRAPH_CONST({row}).x" if typ == ng.FLOAT else f"GRAPH_CONST({row}).xyz"
        return f"n{r[1]}_{r[2]}{self.tag}"

    def emit(self, i: int, node: ng.Node) -> None:
        if node.op == "BUMP" and self.shift is None:
            self._bump_heights(i, node)
        a = [self.ref(r) for r in node.args]
        p = node.props
        outs = ng.out_types(node)
        exprs = self._exprs(node, a, p)
        t = self.tag
        if node.op in ("TEX_IMAGE", "COLOR_RAMP"):  # one lookup, read twice
            self.lines.append(f"  vec4 t{i}{t} = {exprs[0].rsplit('.', 1)[0]};")
            exprs = [f"t{i}{t}.rgb", f"t{i}{t}.a"]
        for port, (typ, e) in enumerate(zip(outs, exprs)):
            self.lines.append(f"  {GLSL_TYPE[typ]} n{i}_{port}{t} = {e};")

    def _bump_heights(self, i: int, node: ng.Node) -> None:
        """The nodes of Bump ``i``'s height again, once per screen axis, at the varyings moved by
        the filter width times their derivative (core/nodegraph.py _height_at)."""
        for axis in ("x", "y"):
            self.tag, self.shift = f"_b{i}{axis}", (axis, node.props[1])
            for j in ng._cone(self.graph, node.args[2]):
                self.emit(j, self.graph.nodes[j])
        self.tag, self.shift = "", None

    def _exprs(self, node, a, p) -> list[str]:
        op = node.op
        sh = self.shift
        if op == "UV":
            uv = f"v_uv{p[0]}"
            return [f"vec3({uv} + {_f(sh[1])} * dFd{sh[0]}({uv}), 0.0)" if sh else f"vec3({uv}, 0.0)"]
        if op == "ATTRIBUTE":
            c = f"v_col{p[0]}"
            c = f"({c} + {_f(sh[1])} * dFd{sh[0]}({c}))" if sh else c
            return [f"{c}.rgb", f"{c}.rgb", f"(({c}.r + {c}.g + {c}.b) / 3.0)", f"{c}.a"]
        if op == "TEX_IMAGE":
            call = f"image_{p[1]}_{p[2]}(img{p[0]}, ({a[0]}).xy)"
            return [f"{call}.rgb", f"{call}.a"]
        if op == "NORMAL_MAP":
            rgb = f"(vec3(0.0, 1.0, 0.0) + vec3(1.0, -1.0, 1.0) * {a[1]})" if p[0] else a[1]  # DirectX: green down
            return [f"normal_mapped(g_N, g_T, {rgb}, {a[0]})"]
        if op == "MAPPING":
            return [f"node_mapping_{p[0]}({a[0]}, {a[1]}, {a[2]}, {a[3]})"]
        if op == "AFFINE":
            e = f"node_affine({a[1]}, {a[0]})"
            return [f"vsafe_normalize({e})" if p[0] else e]
        if op == "MIX_COLOR":
            t = f"clamp({a[0]}, 0.0, 1.0)" if p[1] else a[0]
            e = f"mix_blend_{p[0]}({t}, {a[1]}, {a[2]})"
            return [f"clamp({e}, 0.0, 1.0)" if p[2] else e]
        if op in ("MIX_FLOAT", "MIX_VECTOR", "MIX_VECTOR_NU"):
            t = f"clamp({a[0]}, 0.0, 1.0)" if p[0] else a[0]
            return [f"mix({a[1]}, {a[2]}, {t})"]
        if op == "MATH":
            e = f"math_{p[0]}({a[0]}, {a[1]}, {a[2]})"
            return [f"clamp({e}, 0.0, 1.0)" if p[1] else e]
        if op == "VECTOR_MATH":
            e = f"vmath_{p[0]}({a[0]}, {a[1]}, {a[2]}, {a[3]})"
            value_op = p[0] in ("DOT_PRODUCT", "DISTANCE", "LENGTH")
            return ["vec3(0.0)", e] if value_op else [e, "0.0"]
        if op in ("SEPARATE_COLOR", "SEPARATE_XYZ"):
            v = a[0]
            if op == "SEPARATE_COLOR" and p[0] != "RGB":
                v = f"rgb_to_{p[0].lower()}({v})"
            return [f"({v}).x", f"({v}).y", f"({v}).z"]
        if op == "COMBINE_COLOR":
            v = f"vec3({a[0]}, {a[1]}, {a[2]})"
            return [f"{p[0].lower()}_to_rgb({v})" if p[0] != "RGB" else v]
        if op == "COMBINE_XYZ":
            return [f"vec3({a[0]}, {a[1]}, {a[2]})"]
        if op == "INVERT":
            return [f"node_invert({a[0]}, {a[1]})"]
        if op == "GAMMA":
            return [f"node_gamma({a[0]}, {a[1]})"]
        if op == "BRIGHT_CONTRAST":
            return [f"node_bright_contrast({a[0]}, {a[1]}, {a[2]})"]
        if op == "HUE_SAT":
            return [f"node_hue_sat({a[0]}, {a[1]}, {a[2]}, {a[3]}, {a[4]})"]
        if op == "CLAMP":
            return [f"node_clamp_{p[0]}({a[0]}, {a[1]}, {a[2]})"]
        if op == "MAP_RANGE":
            return [f"node_map_range({MAP_KINDS[p[0]]}, {_b(p[1])}, {', '.join(a)})"]
        if op == "MAP_RANGE_VECTOR":
            return [f"node_map_range_vector({MAP_KINDS[p[0]]}, {_b(p[1])}, {', '.join(a)})"]
        if op == "COLOR_RAMP":
            n = ng.const_rows(self.graph.consts[node.args[1][1]])
            call = f"ramp_lookup({a[1]}, {n}, {a[0]}, {_b(p[0])}, false)"
            return [f"{call}.rgb", f"{call}.a"]
        if op == "CURVE_RGB":
            n = ng.const_rows(self.graph.consts[node.args[2][1]])
            return [f"node_curve_rgb({a[2]}, {n}, GRAPH_CONST({a[3]}).xy, {_b(p[0])}, {a[0]}, {a[1]})"]
        if op == "BUMP":
            if sh:  # a Bump inside another's height: its normal (as on a surface without offsets)
                return [a[3]]
            fw = _f(p[1])
            h = f"n{node.args[2][1]}_{node.args[2][2]}" if node.args[2][0] == "n" else a[2]
            hx, hy = ((f"{h}_b{self.index}{ax}" if node.args[2][0] == "n" else a[2]) for ax in ("x", "y"))
            return [f"node_bump({a[0]}, {a[1]}, {_b(p[0])}, {a[2]}, {hx}, {hy}, {a[3]}, "
                    f"{fw} * dFdx(world_pos), {fw} * dFdy(world_pos))"]
        if op == "OBJECT_POSITION":  # the object-space position and normal (mesh_vert.glsl, GRAPH_OBJECT)
            return [f"(v_obj_pos + {_f(sh[1])} * dFd{sh[0]}(v_obj_pos))" if sh else "v_obj_pos"]
        if op == "OBJECT_NORMAL":
            return ["(g_backfacing ? -normalize(v_obj_nor) : normalize(v_obj_nor))"]
        if op == "SHADING_NORMAL":
            return ["(g_backfacing ? -g_N : g_N)"]
        if op == "FRESNEL":
            return [f"node_fresnel({a[0]}, {a[1]})"]
        if op == "LAYER_WEIGHT":
            return [f"node_layer_weight_fresnel({a[0]}, {a[1]})", f"node_layer_weight_facing({a[0]}, {a[1]})"]
        if op == "CONVERT":
            src, dst = p
            if dst == ng.FLOAT:
                return [f"dot({a[0]}, vec3(0.2126, 0.7152, 0.0722))" if src == ng.COLOR
                        else f"(({a[0]}).x + ({a[0]}).y + ({a[0]}).z) / 3.0"]
            return [f"vec3({a[0]})"]
        raise ValueError(f"no GLSL for node operation {op!r}")


OUTPUT_GLOBALS = {"color": "g_color", "roughness": "g_roughness", "metallic": "g_metallic",
                  "emission": "g_emission", "alpha": "g_alpha", "normal": "g_normal", "coat_normal": "g_coat_normal"}


def _source(graph: ng.NodeGraph) -> str:
    w = _Writer(graph)
    for i, node in enumerate(graph.nodes):
        w.index = i
        w.emit(i, node)
    for name, r in graph.outputs:
        e = f"graph_finite({w.ref(r)})"
        if name == "color":
            e = f"max({e}, vec3(0.0))"
        elif name in ng.NORMAL_OUTPUTS:
            if ng.reads_shading_normal(graph, r):  # towards the eye on a back face: outward, as g_N
                e = f"(g_backfacing ? -{e} : {e})"
            w.lines.append(f"  vec3 {name}_out = {e};")
            e = f"length({name}_out) > 1e-20 ? normalize({name}_out) : g_N"
        w.lines.append(f"  {OUTPUT_GLOBALS[name]} = {e};")
    body = "\n".join(w.lines)
    return ("/* generated by gpu/nodegraph_glsl.py from a node graph of %d nodes (core/nodegraph.py) */\n"
            "void surface_graph()\n{\n%s\n}\n" % (len(graph.nodes), body))


def _program(graph: ng.NodeGraph) -> GraphProgram:
    src = _source(graph)
    digest = hashlib.blake2b(src.encode(), digest_size=8).hexdigest()
    return GraphProgram(source=src, name=f"graph_{digest}.glsl", outputs=graph.names,
                        const_rows=int(graph.const_block().shape[0]), images=len(graph.images),
                        uv_maps=len(graph.uv_maps), attributes=len(graph.attributes),
                        tangent=graph.tangent_map is not None,
                        view=any(n.op in VIEW_NODES for n in graph.nodes),
                        object_coords=any(n.op in OBJECT_NODES for n in graph.nodes))


_BY_SHAPE: dict = {}


def program(graph: ng.NodeGraph) -> GraphProgram:
    """The GLSL program of ``graph``, one per graph shape (materials of one shape share it)."""
    shape = graph.shape()
    hit = _BY_SHAPE.get(shape)
    if hit is None:
        if len(_BY_SHAPE) > 4096:
            _BY_SHAPE.clear()
        hit = _BY_SHAPE[shape] = _program(graph)
    return hit
