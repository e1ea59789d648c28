"""Shader-node graphs as plain data, and their fp64 evaluation per pixel. Pure numpy: no bpy, no gpu.

A material's followed inputs (the Principled BSDF's Base Color, Roughness, Metallic, Emission
Color, Alpha, Normal; the other BSDFs' Color) are one :class:`NodeGraph`: a topologically
ordered tuple of :class:`Node` (an operation, its structural options, its arguments) with the
graph's constants apart, and one output per input. The bridge (bridge/nodegraph.py) builds it
from Blender's nodes with :class:`Builder`; gpu/nodegraph_glsl.py turns it into one GLSL
function per material; :func:`evaluate` here is that function's fp64 twin (the formulas:
core/node_ops.py, after Cycles).

Arguments are references: ``("c", k)`` constant k of ``NodeGraph.consts``, or ``("n", i, port)``
output ``port`` of node i. Each value has a socket type: FLOAT (a float per pixel), COLOR or
VECTOR (three; they differ only in how they turn into a float, core/node_ops.py convert).

Shape: :meth:`NodeGraph.shape` is everything but the constants' values and which images, UV
maps and attributes are read: the GLSL of a graph depends on its shape alone (constants go in
a uniform block), so materials of one shape share one shader.

The operations (``OPS``: argument types, output types) and their options (``props``):
    UV (uv index)                          -> VECTOR (u, v, 0): a UV map of the mesh
    ATTRIBUTE (attribute index)            -> COLOR rgb, VECTOR rgb, FLOAT average, FLOAT alpha
    TEX_IMAGE (image index, interpolation, extension)  VECTOR -> COLOR, FLOAT alpha
    NORMAL_MAP (DirectX green)             FLOAT strength, COLOR -> VECTOR (world normal)
    MAPPING (type)                         VECTOR x4 (vector, location, rotation, scale) -> VECTOR
    AFFINE (normalize)                     VECTOR, matrix (12 floats) -> VECTOR: a constant Mapping
    MIX_COLOR (blend, clamp factor, clamp result)  FLOAT, COLOR, COLOR -> COLOR
    MIX_FLOAT (clamp factor), MIX_VECTOR (clamp factor, non-uniform)
    MATH (operation, clamp)                FLOAT x3 -> FLOAT
    VECTOR_MATH (operation)                VECTOR x3, FLOAT -> VECTOR, FLOAT
    SEPARATE_COLOR (mode) / COMBINE_COLOR (mode), SEPARATE_XYZ / COMBINE_XYZ
    INVERT, GAMMA, BRIGHT_CONTRAST, HUE_SAT, CLAMP (type), MAP_RANGE / MAP_RANGE_VECTOR (kind, clamp)
    COLOR_RAMP (interpolate)               FLOAT, table (n x 4) -> COLOR, FLOAT alpha
    CURVE_RGB (extrapolate)                FLOAT, COLOR, table (n x 4), range (min x, max x) -> COLOR
    CONVERT (from type, to type)           a link between sockets of different types
    SHADING_NORMAL                         -> VECTOR: Cycles' sd->N (the unit normal, towards the eye on a back face)
    FRESNEL                                FLOAT ior, VECTOR normal -> FLOAT
    LAYER_WEIGHT                           FLOAT blend, VECTOR normal -> FLOAT fresnel, FLOAT facing
The last three read the view direction and the back-facing flag (VIEW_OPS; Surface.view).
    OBJECT_POSITION, OBJECT_NORMAL         -> VECTOR: Texture Coordinate Object / Normal (object space;
                                           the normal towards the eye on a back face, as sd->N)
    BUMP (invert, filter width)            FLOAT strength, FLOAT distance, FLOAT height, VECTOR normal -> VECTOR
BUMP reads its height at the point and at two points a filter width of a pixel away along the
image's axes (Surface.offset; the shader: the height's nodes again at the UVs and attributes
moved by that much of their screen derivatives), as Cycles evaluates it at its differentials.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import node_ops as ops
from . import node_view
from . import textures

FLOAT, COLOR, VECTOR = "FLOAT", "COLOR", "VECTOR"
F, C, V = FLOAT, COLOR, VECTOR
TABLE = "TABLE"  # a constant read as a table of vec4 rows (ramps, curves, matrices)

# The graph outputs a material can have (core/scene_data.py TEXTURE_INPUTS) and their types
OUTPUT_TYPES = {"color": COLOR, "roughness": FLOAT, "metallic": FLOAT, "emission": COLOR, "alpha": FLOAT,
                "normal": VECTOR, "coat_normal": VECTOR}
NORMAL_OUTPUTS = ("normal", "coat_normal")  # unit vectors (the unperturbed normal where zero)

# op -> (argument types, output types); MAPPING / AFFINE's last arguments are constants
OPS = {
    "UV": ((), (V,)),
    "ATTRIBUTE": ((), (C, V, F, F)),
    "TEX_IMAGE": ((V,), (C, F)),
    "NORMAL_MAP": ((F, C), (V,)),
    "MAPPING": ((V, V, V, V), (V,)),
    "AFFINE": ((V, TABLE), (V,)),
    "MIX_COLOR": ((F, C, C), (C,)),
    "MIX_FLOAT": ((F, F, F), (F,)),
    "MIX_VECTOR": ((F, V, V), (V,)),
    "MIX_VECTOR_NU": ((V, V, V), (V,)),
    "MATH": ((F, F, F), (F,)),
    "VECTOR_MATH": ((V, V, V, F), (V, F)),
    "SEPARATE_COLOR": ((C,), (F, F, F)),
    "COMBINE_COLOR": ((F, F, F), (C,)),
    "SEPARATE_XYZ": ((V,), (F, F, F)),
    "COMBINE_XYZ": ((F, F, F), (V,)),
    "INVERT": ((F, C), (C,)),
    "GAMMA": ((C, F), (C,)),
    "BRIGHT_CONTRAST": ((C, F, F), (C,)),
    "HUE_SAT": ((F, F, F, F, C), (C,)),
    "CLAMP": ((F, F, F), (F,)),
    "MAP_RANGE": ((F, F, F, F, F, F), (F,)),
    "MAP_RANGE_VECTOR": ((V, V, V, V, V, V), (V,)),
    "COLOR_RAMP": ((F, TABLE), (C, F)),
    "CURVE_RGB": ((F, C, TABLE, TABLE), (C,)),
    "CONVERT": ((None,), (None,)),
    "SHADING_NORMAL": ((), (V,)),
    "FRESNEL": ((F, V), (F,)),
    "LAYER_WEIGHT": ((F, V), (F, F)),
    "BUMP": ((F, F, F, V), (V,)),
    "OBJECT_POSITION": ((), (V,)),
    "OBJECT_NORMAL": ((), (V,)),
}
# operations whose value varies over the surface (what constant folding must keep)
VARYING = {"UV", "ATTRIBUTE", "TEX_IMAGE", "NORMAL_MAP", "SHADING_NORMAL", "FRESNEL", "LAYER_WEIGHT", "BUMP",
           "OBJECT_POSITION", "OBJECT_NORMAL"}
# operations that read the view direction / back-facing flag (the shader's GRAPH_VIEW)
VIEW_OPS = {"SHADING_NORMAL", "FRESNEL", "LAYER_WEIGHT"}
# the largest number of each per material: the mesh shader's attribute slots (gpu/materials.py)
MAX_UV_MAPS = 4
MAX_ATTRIBUTES = 4
MAX_IMAGES = 8
MAX_CONST_ROWS = 1024  # vec4 rows of constants: 16 KiB, GL's smallest uniform block limit


def const(k: int) -> tuple:
    return ("c", int(k))


def out(i: int, port: int = 0) -> tuple:
    return ("n", int(i), int(port))


@dataclass(frozen=True)
class Node:
    op: str
    props: tuple = ()
    args: tuple = ()


def const_rows(values: tuple) -> int:
    """vec4 rows a constant of ``values`` occupies in the uniform block (a float or a vec3: one)."""
    return max(1, -(-len(values) // 4))


@dataclass(frozen=True)
class NodeGraph:
    """The followed inputs of one material as one graph (see the module text). ``images``:
    the images its TEX_IMAGE nodes read (core/scene_data.py TextureRef, by index);
    ``uv_maps``: the UV map names its UV nodes read ("" the mesh's default: the active render
    map); ``attributes``: (kind, name) of its ATTRIBUTE nodes (kind COLOR: a colour attribute,
    "" the mesh's default one; GEOMETRY: any attribute by name); ``tangent_map``: the UV map
    whose MikkTSpace tangents its Normal Map nodes read (None: no normal map)."""

    nodes: tuple = ()
    consts: tuple = ()
    outputs: tuple = ()  # ((input name, ref), ...) in OUTPUT_TYPES order
    images: tuple = ()
    uv_maps: tuple = ()
    attributes: tuple = ()
    tangent_map: str | None = None

    def __hash__(self) -> int:
        """Computed once: a MaterialData keys the pipeline's caches every frame, and a graph's
        ramp tables are 1028 floats each (200 ramp materials: 4.8 ms per hash pass uncached)."""
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash((self.nodes, self.consts, self.outputs, self.images, self.uv_maps, self.attributes,
                      self.tangent_map))
            object.__setattr__(self, "_hash", h)
        return h

    def shape(self) -> tuple:
        """The graph without its constants' values and its images', UV maps' and attributes'
        identities: what its GLSL depends on (gpu/nodegraph_glsl.py caches programs by it)."""
        return (self.nodes, tuple(const_rows(c) for c in self.consts), self.outputs, len(self.images),
                len(self.uv_maps), len(self.attributes), self.tangent_map is not None)

    def output(self, name: str):
        return next((r for n, r in self.outputs if n == name), None)

    @property
    def names(self) -> tuple:
        return tuple(n for n, _r in self.outputs)

    def const_offsets(self) -> list[int]:
        """The first vec4 row of each constant in the uniform block."""
        rows = [const_rows(c) for c in self.consts]
        return [int(x) for x in np.concatenate([[0], np.cumsum(rows)[:-1]])] if rows else []

    def const_block(self) -> np.ndarray:
        """(rows, 4) float32 of every constant, each from its row (const_offsets), zero-padded."""
        rows = [const_rows(c) for c in self.consts]
        block = np.zeros((max(1, sum(rows)), 4), np.float32)
        for off, c, n in zip(self.const_offsets(), self.consts, rows):
            block.ravel()[4 * off:4 * off + len(c)] = np.asarray(c, np.float32)
        return block

    def without(self, *names: str) -> "NodeGraph | None":
        """This graph without the outputs ``names`` (and the nodes only they read); None when
        no output is left."""
        kept = tuple((n, r) for n, r in self.outputs if n not in names)
        return prune(NodeGraph(self.nodes, self.consts, kept, self.images, self.uv_maps, self.attributes,
                               self.tangent_map)) if kept else None


def arg_types(node: Node) -> tuple:
    if node.op == "CONVERT":
        return (node.props[0],)
    return OPS[node.op][0]


def out_types(node: Node) -> tuple:
    if node.op == "CONVERT":
        return (node.props[1],)
    return OPS[node.op][1]


def ref_type(graph: NodeGraph, ref) -> str:
    if ref[0] == "c":
        n = len(graph.consts[ref[1]])
        return FLOAT if n == 1 else VECTOR if n == 3 else TABLE
    return out_types(graph.nodes[ref[1]])[ref[2]]


# --- building ----------------------------------------------------------------------------------

class Builder:
    """Appends nodes (arguments first, so the order is topological), collects constants,
    images, UV maps and attributes by first use, and ends with :meth:`build` (constant nodes
    folded, unread nodes dropped)."""

    def __init__(self):
        self.nodes: list[Node] = []
        self.consts: list[tuple] = []
        self.outputs: list[tuple] = []
        self.images: list = []
        self.uv_maps: list[str] = []
        self.attributes: list[tuple] = []
        self.tangent_map: str | None = None
        self._memo: dict = {}

    def const(self, values) -> tuple:
        """A constant (a float, or a sequence of 3 or 4·k floats) -> its reference."""
        v = (float(values),) if np.ndim(values) == 0 else tuple(float(x) for x in np.ravel(values))
        self.consts.append(v)
        return const(len(self.consts) - 1)

    def node(self, op: str, props: tuple = (), args: tuple = ()) -> int:
        """Append a node (the same op, options and arguments give the same node) -> its index."""
        n = Node(op, tuple(props), tuple(args))
        if n not in self._memo:
            self.nodes.append(n)
            self._memo[n] = len(self.nodes) - 1
        return self._memo[n]

    def convert(self, ref, src: str, dst: str):
        """``ref`` (of type ``src``) as a ``dst`` (a CONVERT node where they differ)."""
        if src == dst:
            return ref
        return out(self.node("CONVERT", (src, dst), (ref,)))

    def _index(self, items: list, item) -> int:
        if item not in items:
            items.append(item)
        return items.index(item)

    def uv(self, name: str) -> int:
        return self.node("UV", (self._index(self.uv_maps, str(name)),))

    def attribute(self, kind: str, name: str) -> int:
        return self.node("ATTRIBUTE", (self._index(self.attributes, (kind, str(name))),))

    def image(self, texture_ref, vector, interpolation: str = "Linear", extension: str = "REPEAT") -> int:
        """A TEX_IMAGE node reading ``texture_ref`` (an image, by its key) at ``vector``."""
        keys = [getattr(t, "key", t) for t in self.images]
        key = getattr(texture_ref, "key", texture_ref)
        if key not in keys:
            self.images.append(texture_ref)
            keys.append(key)
        return self.node("TEX_IMAGE", (keys.index(key), interpolation, extension), (vector,))

    def output(self, name: str, ref) -> None:
        self.outputs.append((name, ref))

    def build(self) -> NodeGraph | None:
        """The graph (outputs in OUTPUT_TYPES order, constant nodes folded, unread ones dropped),
        None without outputs."""
        if not self.outputs:
            return None
        order = list(OUTPUT_TYPES)
        outputs = tuple(sorted(self.outputs, key=lambda o: order.index(o[0])))
        g = NodeGraph(tuple(self.nodes), tuple(self.consts), outputs, tuple(self.images), tuple(self.uv_maps),
                      tuple(self.attributes), self.tangent_map)
        return prune(fold_constants(g))


def _varying(graph: NodeGraph) -> list[bool]:
    vary = []
    for node in graph.nodes:
        vary.append(node.op in VARYING or any(a[0] == "n" and vary[a[1]] for a in node.args))
    return vary


def fold_constants(graph: NodeGraph) -> NodeGraph:
    """Every node whose value is the same on the whole surface (no UV, attribute, image or
    normal map upstream) evaluated once in fp64 and replaced by constants: a Value node through
    a Math node is one constant, so the shape does not depend on how a constant was made."""
    vary = _varying(graph)
    consts = list(graph.consts)
    value_of: dict = {}
    remap: dict = {}
    for i, node in enumerate(graph.nodes):
        if vary[i]:
            continue
        results = _eval_node(graph, node, lambda r: value_of[r] if r in value_of else _const_value(graph, r), 1)
        for port, (typ, val) in enumerate(zip(out_types(node), results)):
            v = np.asarray(val, np.float64).reshape(-1)
            consts.append(tuple(float(x) for x in (v[:1] if typ == FLOAT else v[:3])))
            remap[out(i, port)] = const(len(consts) - 1)
            value_of[out(i, port)] = np.asarray(val, np.float64)
    if not remap:
        return graph

    def sub(r):
        return remap.get(r, r)

    nodes = tuple(Node(n.op, n.props, tuple(sub(a) for a in n.args)) for n in graph.nodes)
    outputs = tuple((n, sub(r)) for n, r in graph.outputs)
    return NodeGraph(nodes, tuple(consts), outputs, graph.images, graph.uv_maps, graph.attributes, graph.tangent_map)


def prune(graph: NodeGraph) -> NodeGraph:
    """The graph with only the nodes, constants, images, UV maps and attributes its outputs
    read, renumbered in their order (so two graphs of one structure have one shape)."""
    live = set()
    stack = [r for _n, r in graph.outputs]
    used_consts = set()
    while stack:
        r = stack.pop()
        if r[0] == "c":
            used_consts.add(r[1])
        elif r[1] not in live:
            live.add(r[1])
            stack.extend(graph.nodes[r[1]].args)
    node_map = {old: new for new, old in enumerate(sorted(live))}
    const_order: list[int] = []
    for i in sorted(live):
        for a in graph.nodes[i].args:
            if a[0] == "c" and a[1] not in const_order:
                const_order.append(a[1])
    for _n, r in graph.outputs:
        if r[0] == "c" and r[1] not in const_order:
            const_order.append(r[1])
    const_map = {old: new for new, old in enumerate(const_order)}

    def sub(r):
        return const(const_map[r[1]]) if r[0] == "c" else out(node_map[r[1]], r[2])

    nodes, images, uvs, attrs = [], [], [], []
    for i in sorted(live):
        n = graph.nodes[i]
        props = n.props
        if n.op == "UV":
            props = (_reindex(uvs, graph.uv_maps[props[0]]),)
        elif n.op == "ATTRIBUTE":
            props = (_reindex(attrs, graph.attributes[props[0]]),)
        elif n.op == "TEX_IMAGE":
            props = (_reindex(images, graph.images[props[0]]),) + props[1:]
        nodes.append(Node(n.op, props, tuple(sub(a) for a in n.args)))
    tangent = graph.tangent_map if any(n.op == "NORMAL_MAP" for n in nodes) else None
    return NodeGraph(tuple(nodes), tuple(graph.consts[i] for i in const_order),
                     tuple((n, sub(r)) for n, r in graph.outputs), tuple(images), tuple(uvs), tuple(attrs), tangent)


def _reindex(items: list, item) -> int:
    key = getattr(item, "key", item)
    keys = [getattr(x, "key", x) for x in items]
    if key not in keys:
        items.append(item)
        return len(items) - 1
    return keys.index(key)


# --- evaluation ----------------------------------------------------------------------------------

@dataclass
class Surface:
    """What a graph reads per pixel, for :func:`evaluate` (all (P, …) float64): ``uv`` by UV map
    index of NodeGraph.uv_maps (P, 2); ``attributes`` by attribute index (P, 4) RGBA; ``images``
    by image index (h, w, 4) texels, rows bottom-up; ``normal`` the unit world normal (P, 3);
    ``tangent`` the world tangent frame (P, 4) (core/textures.py world_tangent); ``view`` the
    unit direction surface -> eye (P, 3) (Cycles' sd->wi) and ``backfacing`` (P,) bool, for
    Fresnel and Layer Weight (None: the eye along the normal, front faces); ``dpdx``, ``dpdy``
    the world position's change over one pixel along the image's x and y (P, 3), and
    ``offset(axis, t)`` the Surface at the points t pixels away along that axis (0: x, 1: y),
    for Bump (None: a Bump passes its normal through); ``object_position``, ``object_normal``
    (P, 3) the point and the unit smooth normal in object space (Texture Coordinate)."""

    size: int
    uv: list = field(default_factory=list)
    attributes: list = field(default_factory=list)
    images: list = field(default_factory=list)
    normal: np.ndarray | None = None
    tangent: np.ndarray | None = None
    view: np.ndarray | None = None
    backfacing: np.ndarray | None = None
    dpdx: np.ndarray | None = None
    dpdy: np.ndarray | None = None
    offset: object = None
    object_position: np.ndarray | None = None
    object_normal: np.ndarray | None = None


def _const_value(graph: NodeGraph, ref) -> np.ndarray:
    v = np.asarray(graph.consts[ref[1]], np.float64)
    return v[0] if v.size == 1 else v


def _eval_node(graph: NodeGraph, node: Node, value, size: int, surface: Surface | None = None) -> tuple:
    """The outputs of one node, its arguments read through ``value(ref)`` and broadcast to
    ``size`` pixels (a float (size,), a colour or vector (size, 3); tables as they are)."""
    full = (size,)
    a = []
    for r, typ in zip(node.args, arg_types(node)):
        v = np.asarray(value(r), np.float64)
        a.append(v if typ == TABLE else np.broadcast_to(v, full if typ == FLOAT else full + (3,)))
    op, p = node.op, node.props
    if op == "UV":
        uv = surface.uv[p[0]]
        return (np.concatenate([uv, np.zeros((len(uv), 1))], 1),)
    if op == "ATTRIBUTE":
        rgba = surface.attributes[p[0]]
        return rgba[:, :3], rgba[:, :3], rgba[:, :3].mean(-1), rgba[:, 3]
    if op == "TEX_IMAGE":
        rgba = textures.sample_image(surface.images[p[0]], a[0][..., :2], p[1], p[2])
        return rgba[..., :3], rgba[..., 3]
    if op == "NORMAL_MAP":
        t = surface.tangent
        rgb = a[1] * (1.0, -1.0, 1.0) + (0.0, 1.0, 0.0) if p[0] else a[1]  # DirectX: green down
        return (textures.normal_map(rgb, t[:, :3], t[:, 3], surface.normal, a[0]),)
    if op == "MAPPING":
        return (ops.mapping(p[0], *a),)
    if op == "AFFINE":
        return (ops.affine(a[1], a[0], p[0]),)
    if op == "MIX_COLOR":
        return (ops.mix_color(p[0], a[0], a[1], a[2], p[1], p[2]),)
    if op == "MIX_FLOAT":
        return (ops.mix_float(a[0], a[1], a[2], p[0]),)
    if op in ("MIX_VECTOR", "MIX_VECTOR_NU"):
        return (ops.mix_vector(a[0] if op == "MIX_VECTOR_NU" else a[0][:, None], a[1], a[2], p[0]),)
    if op == "MATH":
        return (ops.math(p[0], a[0], a[1], a[2], p[1]),)
    if op == "VECTOR_MATH":
        return ops.vector_math(p[0], *a)
    if op == "SEPARATE_COLOR":
        return ops.separate_color(p[0], a[0])
    if op == "COMBINE_COLOR":
        return (ops.combine_color(p[0], *a),)
    if op == "SEPARATE_XYZ":
        v = np.asarray(a[0])
        return v[..., 0], v[..., 1], v[..., 2]
    if op == "COMBINE_XYZ":
        return (np.stack(np.broadcast_arrays(*(np.asarray(x, np.float64) for x in a)), -1),)
    if op == "INVERT":
        return (ops.invert(*a),)
    if op == "GAMMA":
        return (ops.gamma(*a),)
    if op == "BRIGHT_CONTRAST":
        return (ops.bright_contrast(*a),)
    if op == "HUE_SAT":
        return (ops.hue_sat(*a),)
    if op == "CLAMP":
        return (ops.clamp(p[0], *a),)
    if op == "MAP_RANGE":
        return (ops.map_range(p[0], p[1], *a),)
    if op == "MAP_RANGE_VECTOR":
        return (ops.map_range_vector(p[0], p[1], *a),)
    if op == "COLOR_RAMP":
        return ops.color_ramp(a[1].reshape(-1, 4), a[0], p[0])
    if op == "CURVE_RGB":
        return (ops.curve_rgb(a[2].reshape(-1, 4), a[3][0], a[3][1], p[0], a[0], a[1]),)
    if op == "CONVERT":
        return (ops.convert(p[0], p[1], a[0]),)
    if op == "OBJECT_POSITION":
        return (np.broadcast_to(surface.object_position, full + (3,)),)
    if op == "BUMP":
        n = a[3]
        if surface.offset is None or surface.dpdx is None:
            return (n,)
        fw = p[1]
        hx, hy = (_height_at(graph, node.args[2], surface.offset(axis, fw), size) for axis in (0, 1))
        back = False if surface.backfacing is None else np.broadcast_to(surface.backfacing, full)
        return (node_view.bump(a[0], a[1], p[0], a[2], hx, hy, n, fw * surface.dpdx, fw * surface.dpdy, back),)
    if op in VIEW_OPS or op == "OBJECT_NORMAL":
        n = np.broadcast_to(surface.object_normal if op == "OBJECT_NORMAL" else surface.normal, full + (3,))
        view = n if surface.view is None else np.broadcast_to(surface.view, full + (3,))
        back = np.zeros(full, bool) if surface.backfacing is None else np.broadcast_to(surface.backfacing, full)
        if op in ("SHADING_NORMAL", "OBJECT_NORMAL"):  # sd->N, towards the eye on a back face
            return (np.where(back[:, None], -n, n),)
        if op == "FRESNEL":
            return (node_view.fresnel(a[0], a[1], view, back),)
        return node_view.layer_weight(a[0], a[1], view, back)
    raise ValueError(f"unknown node operation {op!r}")


def _cone(graph: NodeGraph, ref) -> list[int]:
    """The nodes ``ref`` reads, directly or not, in graph order."""
    seen, stack = set(), [ref]
    while stack:
        r = stack.pop()
        if r[0] == "n" and r[1] not in seen:
            seen.add(r[1])
            stack.extend(graph.nodes[r[1]].args)
    return sorted(seen)


def reads_shading_normal(graph: NodeGraph, ref) -> bool:
    """Whether ``ref`` reads the shading normal (sd->N, towards the eye on a back face): a
    normal output that does is turned outward on back faces, like the Normal Map's, before the
    shader turns the normal towards the eye (mesh_frag.glsl)."""
    return any(graph.nodes[i].op == "SHADING_NORMAL" for i in _cone(graph, ref))


def _height_at(graph: NodeGraph, ref, surface: Surface, size: int) -> np.ndarray:
    """A Bump's height ``ref`` on another ``surface`` (its nodes evaluated again there; a Bump
    among them, on a surface without offsets, passes its normal through)."""
    values: dict = {}

    def value(r):
        return values[r] if r[0] == "n" else _const_value(graph, r)

    for i in _cone(graph, ref):
        for port, v in enumerate(_eval_node(graph, graph.nodes[i], value, size, surface)):
            values[out(i, port)] = np.asarray(v, np.float64)
    return np.broadcast_to(value(ref), (size,))


def finite(x: np.ndarray, lo: float = -1e30, hi: float = 1e30) -> np.ndarray:
    """A graph output made finite (NaN -> 0, then clamped to [lo, hi]), as the shader does
    (node_ops.glsl graph_finite): no node graph makes a NaN or infinite pixel."""
    return np.clip(np.nan_to_num(np.asarray(x, np.float64), nan=0.0, posinf=hi, neginf=lo), lo, hi)


def evaluate(graph: NodeGraph, surface: Surface) -> dict:
    """Every output of ``graph`` per pixel of ``surface``: {input name: (P,) or (P, 3)},
    finite (:func:`finite`); the colour output clamped to >= 0 and the normal normalised (the
    unperturbed normal where it is zero), as the shader reads them."""
    values: dict = {}
    size = int(surface.size)

    def value(r):
        return values[r] if r[0] == "n" else _const_value(graph, r)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # made finite below
        for i, node in enumerate(graph.nodes):
            for port, v in enumerate(_eval_node(graph, node, value, size, surface)):
                values[out(i, port)] = np.asarray(v, np.float64)
    result = {}
    for name, r in graph.outputs:
        shape = (size,) if OUTPUT_TYPES[name] == FLOAT else (size, 3)
        v = np.broadcast_to(value(r), shape).astype(np.float64)
        v = finite(v)
        if name == "color":
            v = np.maximum(v, 0.0)
        elif name in NORMAL_OUTPUTS:
            if surface.backfacing is not None and reads_shading_normal(graph, r):
                v = np.where(np.broadcast_to(surface.backfacing, (size,))[:, None], -v, v)  # outward
            length = np.linalg.norm(v, axis=-1, keepdims=True)
            v = np.where(length > 1e-20, v / np.maximum(length, 1e-300), surface.normal)
        result[name] = v
    return result


def constant_outputs(graph: NodeGraph) -> dict:
    """{input name: value} of the outputs that are constants after folding (a float, or an
    RGB tuple), as evaluate would give them."""
    out_ = {}
    for name, r in graph.outputs:
        if r[0] == "c":
            v = np.asarray(graph.consts[r[1]], np.float64)
            v = finite(v)
            if name == "color":
                v = np.maximum(v, 0.0)
            out_[name] = float(v[0]) if v.size == 1 else tuple(float(x) for x in v[:3])
    return out_


def image_inputs(inputs: dict, uv_map: str = "") -> NodeGraph | None:
    """A graph of image textures read straight into inputs, for tests and benchmarks:
    {input name: (texture ref, channel)} with channel RGB (the colour; for "normal" through a
    Normal Map node of strength 1), R / G / B (a Separate Color output), A (the Alpha output)
    or LUMA (the colour on a float input), all on ``uv_map``."""
    b = Builder()
    uv = out(b.uv(uv_map))
    for name, (ref, channel) in inputs.items():
        tex = b.image(ref, uv)
        if channel == "A":
            ref_ = out(tex, 1)
        elif channel in ("R", "G", "B"):
            ref_ = out(b.node("SEPARATE_COLOR", ("RGB",), (out(tex),)), "RGB".index(channel))
        elif channel == "LUMA":
            ref_ = b.convert(out(tex), COLOR, FLOAT)
        elif name == "normal":
            b.tangent_map = uv_map
            ref_ = out(b.node("NORMAL_MAP", (False,), (b.const(1.0), out(tex))))
        else:
            ref_ = out(tex)
        b.output(name, ref_)
    return b.build()
