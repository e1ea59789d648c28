"""Blender shader nodes -> core/nodegraph.py's NodeGraph: the graph behind a material's followed
inputs (bridge/materials.py shader_graph), with what it does not follow named per input.

Followed, with Cycles' meaning (core/node_ops.py): Image Texture (Flat projection, every
interpolation and extension), Texture Coordinate (UV; Object of its own object; Normal), UV Map, Mapping, Normal Map (tangent
space), Color Attribute and Attribute (geometry), Mix (float, vector, colour with every blend)
and the legacy MixRGB, Math, Vector Math (the common operations), Separate / Combine Color (RGB,
HSV, HSL) and XYZ and their legacy RGB / HSV nodes, Invert, Gamma, Bright/Contrast,
Hue/Saturation/Value, Clamp, Map Range (float and vector), Color Ramp and RGB Curves (Cycles'
257-entry tables), Fresnel and Layer Weight (both outputs; an unlinked Normal is the surface's),
Bump (Strength, Distance, Invert, Height, Normal; a fixed Filter Width), RGB and Value, Reroute, muted nodes and links (Blender's pass-through), and
group nodes (inlined). A link between sockets of different types converts as Cycles does
(CONVERT). Anything else raises NotFollowed with a phrase that says what.
"""
from __future__ import annotations

import math

import numpy as np

from ..core import node_ops
from ..core import nodegraph as ng
from ..core import textures
from ..core.scene_data import TextureRef

SOCKET_TYPES = {"VALUE": ng.FLOAT, "INT": ng.FLOAT, "BOOLEAN": ng.FLOAT, "RGBA": ng.COLOR, "VECTOR": ng.VECTOR}
RAMP_TABLE_SIZE = 256  # Cycles' RAMP_TABLE_SIZE: tables of 257 entries, i / 256 for i = 0 .. 256


class NotFollowed(Exception):
    """A node chain the translator does not model: its message says why (one phrase)."""


def linked_from(sock, links=None):
    """(node, output socket) that feeds ``sock`` through any Reroute nodes, or None when it is
    unlinked (or its link is muted or invalid: Blender then uses the socket's own value).
    ``links``: a LinkIndex (``NodeSocket.links`` scans every link of the tree in Python)."""
    seen = 0
    while sock is not None and sock.is_linked and seen < 64:
        link = links.link(sock) if links is not None else sock.links[0]
        if link.is_muted or not link.is_valid:
            return None
        node = link.from_node
        if node.type != "REROUTE":
            return node, link.from_socket
        sock = node.inputs[0]
        seen += 1
    return None


def label(node) -> str:
    return node.bl_label or node.type


def _sock(sockets, identifier: str):
    """The socket with this identifier (names differ between Blender versions, identifiers do not)."""
    return next((s for s in sockets if s.identifier == identifier), None)


def _type(sock) -> str:
    t = SOCKET_TYPES.get(sock.type)
    if t is None:
        raise NotFollowed(f"a {sock.type.lower()} socket ({sock.name})")
    return t


def _default(sock, typ: str):
    v = sock.default_value
    vals = [float(x) for x in v] if hasattr(v, "__len__") else [float(v)]
    if typ == ng.FLOAT:
        return vals[0]
    if len(vals) == 1:
        return vals * 3
    return vals[:3]


class LinkIndex:
    """The link into each input socket, per node tree, read once (Blender's ``socket.links``
    walks all of a tree's links per call: a glTF material's translation measured 1.39 -> 0.84 ms)."""

    def __init__(self):
        self._trees: dict = {}

    def link(self, sock):
        tree = sock.id_data
        key = tree.as_pointer()
        by_socket = self._trees.get(key)
        if by_socket is None:
            by_socket = self._trees[key] = {lk.to_socket.as_pointer(): lk for lk in tree.links}
        return by_socket[sock.as_pointer()]


class Translator:
    """Builds one material's graph: :meth:`add` one followed input after another (each either
    followed whole or named in ``ignored``), then :meth:`build`."""

    def __init__(self):
        self.b = ng.Builder()
        self._memo: dict = {}
        self.links = LinkIndex()

    def add(self, name: str, sock) -> None:
        """The graph behind ``sock`` as the output ``name``; NotFollowed names what is not followed
        (the builder keeps nodes made before the failure; build drops them, nothing reads them)."""
        ref = self.input(sock, ng.OUTPUT_TYPES[name], ())
        self._check_limits()
        self.b.output(name, ref)

    def build(self) -> ng.NodeGraph | None:
        return self.b.build()

    def _check_limits(self) -> None:
        b = self.b
        if len(b.images) > ng.MAX_IMAGES:
            raise NotFollowed(f"more than {ng.MAX_IMAGES} images in one material")
        if len(b.uv_maps) > ng.MAX_UV_MAPS:
            raise NotFollowed(f"more than {ng.MAX_UV_MAPS} UV maps in one material")
        if len(b.attributes) > ng.MAX_ATTRIBUTES:
            raise NotFollowed(f"more than {ng.MAX_ATTRIBUTES} attributes in one material")
        if sum(ng.const_rows(c) for c in b.consts) > ng.MAX_CONST_ROWS:
            raise NotFollowed("more constants (ramps, curves) than one uniform block holds")

    # --- sockets -----------------------------------------------------------------------------
    def input(self, sock, want: str, ctx: tuple):
        """The value of an input socket as a reference of type ``want``: its link's source
        (converted from that socket's type), or its own value."""
        node, out_sock, inner_ctx = self._source(sock, ctx)
        if node is None:  # out_sock: the socket whose own value applies (maybe a group node's)
            return self.b.const(_default(out_sock, want)) if out_sock.type in SOCKET_TYPES else self._no_value(out_sock)
        ref = self.output(node, out_sock, inner_ctx)
        return self.b.convert(ref, _type(out_sock), want)

    def _no_value(self, sock):
        raise NotFollowed(f"a {sock.type.lower()} socket ({sock.name})")

    def _source(self, sock, ctx: tuple):
        """(node, output socket, group context) feeding ``sock``, through Reroutes, group
        inputs (to the group node's socket outside) and muted nodes; (None, the socket whose own
        value applies, its context) when the chain ends unlinked."""
        for _ in range(64):
            src = linked_from(sock, self.links)
            if src is None:
                return None, sock, ctx
            node, out_sock = src
            if node.type == "GROUP_INPUT":
                if not ctx:
                    raise NotFollowed("a Group Input outside a group")
                group = ctx[-1]
                outer = _sock(group.inputs, out_sock.identifier)
                if outer is None:
                    raise NotFollowed(f"group input {out_sock.name!r} has no socket on the group node")
                sock, ctx = outer, ctx[:-1]
                continue
            if node.mute:
                inner = next((lk.from_socket for lk in node.internal_links if lk.to_socket == out_sock), None)
                if inner is None:
                    raise NotFollowed(f"muted {label(node)} without a pass-through")
                sock = inner
                continue
            return node, out_sock, ctx
        raise NotFollowed("links nested too deeply")

    def output(self, node, out_sock, ctx: tuple):
        """A node's output socket as a reference (one translation per node output and context)."""
        key = (node.as_pointer(), out_sock.identifier, tuple(g.as_pointer() for g in ctx))
        if key not in self._memo:
            self._memo[key] = self._translate(node, out_sock, ctx)
        return self._memo[key]

    def _in(self, node, identifier: str, want: str, ctx: tuple):
        sock = _sock(node.inputs, identifier)
        if sock is None:
            raise NotFollowed(f"{label(node)} has no input {identifier!r} in this Blender")
        return self.input(sock, want, ctx)

    def _port(self, node, out_sock) -> int:
        return [s.identifier for s in node.outputs].index(out_sock.identifier)

    # --- nodes -------------------------------------------------------------------------------
    def _translate(self, node, out_sock, ctx: tuple):
        t, b = node.type, self.b
        F, C, V = ng.FLOAT, ng.COLOR, ng.VECTOR
        if t == "GROUP":
            return self._group(node, out_sock, ctx)
        if t in ("VALUE", "RGB"):
            return b.const(_default(out_sock, F if t == "VALUE" else C))
        if t == "TEX_COORD":
            ident = out_sock.identifier
            if ident == "Object" and getattr(node, "object", None) is None:
                return ng.out(b.node("OBJECT_POSITION"))
            if ident == "Normal":
                return ng.out(b.node("OBJECT_NORMAL"))
            if ident != "UV":
                raise NotFollowed(f"Texture Coordinate {out_sock.name} (only UV, Object, Normal)")
            return ng.out(b.uv(""))
        if t == "UVMAP":
            if getattr(node, "from_instancer", False):
                raise NotFollowed("UV Map from the instancer")
            return ng.out(b.uv(str(node.uv_map)))
        if t == "TEX_IMAGE":
            return self._image(node, out_sock, ctx)
        if t == "NORMAL_MAP":
            return self._normal_map(node, ctx)
        if t == "MAPPING":
            return self._mapping(node, ctx)
        if t == "MIX":
            return self._mix(node, ctx)
        if t == "MIX_RGB":
            i = b.node("MIX_COLOR", (node.blend_type, True, bool(node.use_clamp)),
                       (self._in(node, "Fac", F, ctx), self._in(node, "Color1", C, ctx), self._in(node, "Color2", C, ctx)))
            return ng.out(i)
        if t == "MATH":
            if node.operation not in node_ops.MATH:
                raise NotFollowed(f"Math {node.operation}")
            args = tuple(self.input(s, F, ctx) for s in list(node.inputs)[:3])
            return ng.out(b.node("MATH", (node.operation, bool(node.use_clamp)), args))
        if t == "VECT_MATH":
            if node.operation not in node_ops.VECTOR_MATH:
                raise NotFollowed(f"Vector Math {node.operation}")
            ins = list(node.inputs)
            args = tuple(self.input(s, V, ctx) for s in ins[:3]) + (self.input(ins[3], F, ctx),)
            return ng.out(b.node("VECTOR_MATH", (node.operation,), args), self._port(node, out_sock))
        if t in ("SEPARATE_COLOR", "SEPRGB", "SEPHSV"):
            mode = node.mode if t == "SEPARATE_COLOR" else ("RGB" if t == "SEPRGB" else "HSV")
            i = b.node("SEPARATE_COLOR", (mode,), (self.input(node.inputs[0], C, ctx),))
            return ng.out(i, self._port(node, out_sock))
        if t in ("COMBINE_COLOR", "COMBRGB", "COMBHSV"):
            mode = node.mode if t == "COMBINE_COLOR" else ("RGB" if t == "COMBRGB" else "HSV")
            args = tuple(self.input(s, F, ctx) for s in list(node.inputs)[:3])
            return ng.out(b.node("COMBINE_COLOR", (mode,), args))
        if t == "SEPXYZ":
            return ng.out(b.node("SEPARATE_XYZ", (), (self.input(node.inputs[0], V, ctx),)), self._port(node, out_sock))
        if t == "COMBXYZ":
            return ng.out(b.node("COMBINE_XYZ", (), tuple(self.input(s, F, ctx) for s in list(node.inputs)[:3])))
        if t == "INVERT":
            return ng.out(b.node("INVERT", (), (self._in(node, "Fac", F, ctx), self._in(node, "Color", C, ctx))))
        if t == "GAMMA":
            return ng.out(b.node("GAMMA", (), (self._in(node, "Color", C, ctx), self._in(node, "Gamma", F, ctx))))
        if t == "BRIGHTCONTRAST":
            args = (self._in(node, "Color", C, ctx), self._in(node, "Bright", F, ctx), self._in(node, "Contrast", F, ctx))
            return ng.out(b.node("BRIGHT_CONTRAST", (), args))
        if t == "HUE_SAT":
            args = tuple(self._in(node, k, F, ctx) for k in ("Hue", "Saturation", "Value", "Fac"))
            return ng.out(b.node("HUE_SAT", (), args + (self._in(node, "Color", C, ctx),)))
        if t == "CLAMP":
            args = tuple(self.input(s, F, ctx) for s in list(node.inputs)[:3])
            return ng.out(b.node("CLAMP", (node.clamp_type,), args))
        if t == "MAP_RANGE":
            return self._map_range(node, ctx)
        if t == "VALTORGB":
            return self._color_ramp(node, out_sock, ctx)
        if t == "CURVE_RGB":
            return self._curves(node, ctx)
        if t == "BUMP":
            return self._bump(node, ctx)
        if t in ("FRESNEL", "LAYER_WEIGHT"):
            return self._view_node(node, out_sock, ctx)
        if t == "VERTEX_COLOR":
            port = {"Color": 0, "Alpha": 3}[out_sock.identifier]
            return ng.out(b.attribute("COLOR", str(node.layer_name)), port)
        if t == "ATTRIBUTE":
            if node.attribute_type != "GEOMETRY":
                raise NotFollowed(f"Attribute of type {node.attribute_type} (only Geometry)")
            return ng.out(b.attribute("GEOMETRY", str(node.attribute_name)), self._port(node, out_sock))
        raise NotFollowed(f"{label(node)} ({out_sock.name}): not followed")

    def _normal_in(self, node, ctx: tuple):
        """A node's Normal input, or, unlinked, the shading normal (sd->N, not the socket's value)."""
        nsock = _sock(node.inputs, "Normal")
        if nsock is None or self._source(nsock, ctx)[0] is None:
            return ng.out(self.b.node("SHADING_NORMAL"))
        return self.input(nsock, ng.VECTOR, ctx)

    def _bump(self, node, ctx: tuple):
        """Cycles' svm_node_set_bump; an unlinked Height makes it a no-op (its Normal). The Filter
        Width (Blender 4.2+; before, Cycles' full differential: 1) is a fixed value there too."""
        normal = self._normal_in(node, ctx)
        hsock = _sock(node.inputs, "Height")
        if hsock is None or self._source(hsock, ctx)[0] is None:
            return normal
        fw = 1.0
        fsock = _sock(node.inputs, "Filter Width")
        if fsock is not None:
            src = self._source(fsock, ctx)
            if src[0] is not None:
                raise NotFollowed("Bump Filter Width from a link (Blender takes a fixed value)")
            fw = float(src[1].default_value)
            if not math.isfinite(fw):
                raise NotFollowed("Bump Filter Width not finite")
        args = (self._in(node, "Strength", ng.FLOAT, ctx), self._in(node, "Distance", ng.FLOAT, ctx),
                self.input(hsock, ng.FLOAT, ctx), normal)
        return ng.out(self.b.node("BUMP", (bool(node.invert), fw), args))

    def _view_node(self, node, out_sock, ctx: tuple):
        """Fresnel (IOR) or Layer Weight (Blend; outputs Fresnel, Facing): Cycles' svm_node_fresnel /
        svm_node_layer_weight, with the Normal input or, unlinked, the shading normal (sd->N)."""
        fresnel = node.type == "FRESNEL"
        x = self._in(node, "IOR" if fresnel else "Blend", ng.FLOAT, ctx)
        normal = self._normal_in(node, ctx)
        if fresnel:
            return ng.out(self.b.node("FRESNEL", (), (x, normal)))
        return ng.out(self.b.node("LAYER_WEIGHT", (), (x, normal)), 0 if out_sock.identifier == "Fresnel" else 1)

    def _group(self, node, out_sock, ctx: tuple):
        tree = node.node_tree
        if tree is None:
            raise NotFollowed("a group node without a node group")
        if len(ctx) >= 16:
            raise NotFollowed("groups nested too deeply")
        outputs = [n for n in tree.nodes if n.type == "GROUP_OUTPUT"]
        group_out = next((n for n in outputs if n.is_active_output), outputs[0] if outputs else None)
        sock = _sock(group_out.inputs, out_sock.identifier) if group_out is not None else None
        if sock is None:
            raise NotFollowed(f"group {tree.name!r} has no output {out_sock.name!r}")
        want = _type(out_sock)
        return self.input(sock, want, ctx + (node,))

    def _image(self, node, out_sock, ctx: tuple):
        image = node.image
        if image is None:
            raise NotFollowed("no image")
        if 0 in tuple(image.size):  # reading the size loads the image, as the upload would
            raise NotFollowed(f"image {image.name!r} has no pixels (file missing or unreadable)")
        if node.projection != "FLAT":
            raise NotFollowed(f"{node.projection} projection (only Flat)")
        if image.source == "TILED":
            raise NotFollowed(f"image {image.name!r} is tiled (UDIM)")
        vec_sock = _sock(node.inputs, "Vector")  # unlinked: the default UV map
        vec = ng.out(self.b.uv("")) if linked_from(vec_sock, self.links) is None else self.input(vec_sock, ng.VECTOR, ctx)
        ref = TextureRef(key=f"{image.name}|{image.session_uid}", image=image)
        i = self.b.image(ref, vec, str(node.interpolation), str(node.extension))
        return ng.out(i, 0 if out_sock.identifier == "Color" else 1)

    def _normal_map(self, node, ctx: tuple):
        if node.space != "TANGENT":
            raise NotFollowed(f"Normal Map space {node.space} (only Tangent Space)")
        name = str(node.uv_map)
        b = self.b
        if b.tangent_map is not None and b.tangent_map != name:
            raise NotFollowed(f"Normal Map on UV map {name or 'default'!r}, another one on "
                              f"{b.tangent_map or 'default'!r} (one tangent map per material)")
        args = (self._in(node, "Strength", ng.FLOAT, ctx), self._in(node, "Color", ng.COLOR, ctx))
        b.tangent_map = name
        # Blender 5.3's DirectX convention: the green channel points down (Cycles negates c.y)
        return ng.out(b.node("NORMAL_MAP", (getattr(node, "convention", "OPENGL") == "DIRECTX",), args))

    def _mapping(self, node, ctx: tuple):
        kind = node.vector_type
        names = {"POINT": ("Location", "Rotation", "Scale"), "TEXTURE": ("Location", "Rotation", "Scale"),
                 "VECTOR": ("Rotation", "Scale"), "NORMAL": ("Rotation", "Scale")}[kind]
        vec = self._in(node, "Vector", ng.VECTOR, ctx)
        socks = {n: _sock(node.inputs, n) for n in ("Location", "Rotation", "Scale")}
        ends = {n: self._source(socks[n], ctx) for n in ("Location", "Rotation", "Scale")}
        if all(ends[n][0] is None for n in names):  # each one's own value (a group node's, maybe)
            vals = [tuple(float(x) for x in ends[n][1].default_value) for n in ("Location", "Rotation", "Scale")]
            m = (textures.normal_mapping_matrix(vals[1], vals[2]) if kind == "NORMAL"
                 else textures.mapping_matrix(kind, *vals))
            if not np.isfinite(m).all():
                raise NotFollowed("Mapping values not finite")
            return ng.out(self.b.node("AFFINE", (kind == "NORMAL",), (vec, self.b.const(m.ravel()))))
        args = (vec,) + tuple(self.input(socks[n], ng.VECTOR, ctx) for n in ("Location", "Rotation", "Scale"))
        return ng.out(self.b.node("MAPPING", (kind,), args))

    def _mix(self, node, ctx: tuple):
        ins = list(node.inputs)
        F, C, V = ng.FLOAT, ng.COLOR, ng.VECTOR
        dt = node.data_type
        if dt == "FLOAT":
            args = (self.input(ins[0], F, ctx), self.input(ins[2], F, ctx), self.input(ins[3], F, ctx))
            return ng.out(self.b.node("MIX_FLOAT", (bool(node.clamp_factor),), args))
        if dt == "VECTOR":
            uniform = node.factor_mode == "UNIFORM"
            fac = self.input(ins[0], F, ctx) if uniform else self.input(ins[1], V, ctx)
            args = (fac, self.input(ins[4], V, ctx), self.input(ins[5], V, ctx))
            return ng.out(self.b.node("MIX_VECTOR" if uniform else "MIX_VECTOR_NU", (bool(node.clamp_factor),), args))
        if dt == "RGBA":
            if node.blend_type not in node_ops.MIX_BLENDS:
                raise NotFollowed(f"Mix blend {node.blend_type}")
            args = (self.input(ins[0], F, ctx), self.input(ins[6], C, ctx), self.input(ins[7], C, ctx))
            props = (node.blend_type, bool(node.clamp_factor), bool(node.clamp_result))
            return ng.out(self.b.node("MIX_COLOR", props, args))
        raise NotFollowed(f"Mix of type {dt}")

    def _map_range(self, node, ctx: tuple):
        kind = node.interpolation_type
        ins = list(node.inputs)
        if node.data_type == "FLOAT":
            args = tuple(self.input(s, ng.FLOAT, ctx) for s in ins[:6])
            return ng.out(self.b.node("MAP_RANGE", (kind, bool(node.clamp)), args))
        args = tuple(self.input(s, ng.VECTOR, ctx) for s in ins[6:12])
        return ng.out(self.b.node("MAP_RANGE_VECTOR", (kind, bool(node.clamp)), args))

    def _color_ramp(self, node, out_sock, ctx: tuple):
        ramp = node.color_ramp
        table = [tuple(ramp.evaluate(i / RAMP_TABLE_SIZE)) for i in range(RAMP_TABLE_SIZE + 1)]
        if not np.isfinite(table).all():
            raise NotFollowed("Color Ramp values not finite")
        fac = self._in(node, "Fac", ng.FLOAT, ctx)
        i = self.b.node("COLOR_RAMP", (ramp.interpolation != "CONSTANT",), (fac, self.b.const(np.ravel(table))))
        return ng.out(i, 0 if out_sock.identifier == "Color" else 1)

    def _curves(self, node, ctx: tuple):
        """Cycles' curvemapping_color_to_array: x over the curves' joint range, each of R, G, B
        after the combined (C) curve."""
        cm = node.mapping
        curves = list(cm.curves)
        min_x = min(c.points[0].location[0] for c in curves[:4])
        max_x = max(c.points[len(c.points) - 1].location[0] for c in curves[:4])
        if not (math.isfinite(min_x) and math.isfinite(max_x)) or max_x <= min_x:
            raise NotFollowed("RGB Curves with an empty range")
        cm.update()
        cm.initialize()
        rows = []
        for i in range(RAMP_TABLE_SIZE + 1):
            t = min_x + i / RAMP_TABLE_SIZE * (max_x - min_x)
            c = cm.evaluate(curves[3], t)
            rows.append((cm.evaluate(curves[0], c), cm.evaluate(curves[1], c), cm.evaluate(curves[2], c), 0.0))
        args = (self._in(node, "Fac", ng.FLOAT, ctx), self._in(node, "Color", ng.COLOR, ctx),
                self.b.const(np.ravel(rows)), self.b.const((min_x, max_x)))
        return ng.out(self.b.node("CURVE_RGB", (cm.extend == "EXTRAPOLATED",), args))
