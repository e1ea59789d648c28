"""The mesh bridge: an evaluated Blender mesh as the triangle-corner soup of MeshData (positions,
corner normals, UV maps, MikkTSpace tangents), sorted by material slot, with the extracted
meshes kept by fingerprint."""
from __future__ import annotations

import collections
import hashlib
from dataclasses import replace

import numpy as np

from ..core import culling
from ..core import primitives
from ..core.scene_data import MeshData


def mesh_requests(materials) -> tuple:
    """(slot, UV map names, tangent map name or None, attributes) of each slot whose material
    has a node graph (core/nodegraph.py NodeGraph: uv_maps, tangent_map, attributes): what
    mesh_arrays extracts beyond positions, normals and the default UVs, and part of the mesh's
    reuse check (a material that starts reading another map re-reads the mesh). Names are
    resolved per mesh at extraction, as Cycles does: "" and a name that is the mesh's active
    render map read the same layer."""
    out = []
    for slot, mat in enumerate(materials):
        g = getattr(mat, "graph", None)
        if g is not None and (g.uv_maps or g.tangent_map is not None or g.attributes):
            out.append((slot, tuple(g.uv_maps), g.tangent_map, tuple(g.attributes)))
    return tuple(out)


# Extracted meshes by the fingerprint of what they were extracted from (mesh_arrays): a final
# render re-reads every mesh, from a new evaluated copy each time (Blender evaluates a new
# depsgraph per render, so even the geometry key's session_uid is new), and an unchanged one
# keeps its arrays, its version (so the pipeline keeps its GPU batches, gpu/pipeline.py
# _sync_meshes) and its orientation test. Bounded by triangles, least recently used dropped
# first.
class _ExtractedMeshes:
    """MeshData by fingerprint, at most ``limit`` triangles in all, least recently used
    dropped first."""

    def __init__(self, limit: int):
        self.limit = limit
        self._by_digest: "collections.OrderedDict[bytes, MeshData]" = collections.OrderedDict()
        self._triangles = 0

    def get(self, digest: bytes) -> MeshData | None:
        hit = self._by_digest.get(digest)
        if hit is not None:
            self._by_digest.move_to_end(digest)
        return hit

    def put(self, digest: bytes, data: MeshData) -> None:
        self._by_digest[digest] = data
        self._triangles += len(data.positions) // 3
        while self._triangles > self.limit and len(self._by_digest) > 1:
            _digest, old = self._by_digest.popitem(last=False)
            self._triangles -= len(old.positions) // 3

    def clear(self) -> None:
        self._by_digest.clear()
        self._triangles = 0


_EXTRACTED = _ExtractedMeshes(4_000_000)


def clear_extracted() -> None:
    """Forget the extracted meshes (hdribl_addon.release_gpu)."""
    _EXTRACTED.clear()


def mesh_arrays(mesh, key: str, version: int, requests: tuple = ()) -> MeshData:
    """Triangle-corner soup of an evaluated mesh, sorted by material slot; ``requests``
    (mesh_requests) adds the named UV maps and the tangents the slots' materials read.
    The raw arrays read from Blender are fingerprinted (BLAKE2b of their bytes, the requests
    and the UV maps' names): when the mesh under ``key`` was extracted from the same ones
    before (by any key), that MeshData (its arrays and version, under ``key``) is returned
    instead of a new one."""
    mesh.calc_loop_triangles()
    tris = mesh.loop_triangles
    nt = len(tris)
    if nt == 0:
        return MeshData(key, version, np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), (),
                        requests=tuple(requests))
    loops = np.empty(nt * 3, np.int32)
    tris.foreach_get("loops", loops)
    n_loops = len(mesh.loops)
    # each triangle corner's vertex and each triangle's slot through the mesh's attribute arrays
    # (_corner_verts, _triangle_slots): the same values as loop_triangles' "vertices" and
    # "material_index", which go through a wrapper per triangle (1.8 + 1.4 ms against ~0.7 ms
    # for the 16k-triangle bench sphere)
    verts = _corner_verts(mesh, n_loops)[loops]
    mat_idx = _triangle_slots(mesh, nt)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    cn = np.empty(n_loops * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", cn)  # smooth, flat and custom split normals
    # UV map name ("" the default map) -> (its layer, per-loop UVs); None: no UVs. Each name
    # is resolved on this mesh (_uv_layer), and a layer read under two names is read once
    raw_uvs, by_layer = {}, {}
    names = [""] + [n for r in requests for n in r[1]] + [r[2] for r in requests if r[2] is not None]
    for name in names:
        if name not in raw_uvs:
            layer = _uv_layer(mesh, name)
            if layer is not None and layer.name not in by_layer:
                by_layer[layer.name] = (layer, _loop_uvs(layer, n_loops))
            raw_uvs[name] = None if layer is None else by_layer[layer.name]
    raw_attrs = {key: _loop_attribute(mesh, key, n_loops)
                 for key in dict.fromkeys(k for r in requests for k in r[3])}
    h = hashlib.blake2b(repr((tuple(requests), [(n, u and u[0].name) for n, u in raw_uvs.items()])).encode(),
                        digest_size=20)
    for a in (loops, verts, mat_idx, co, cn) + tuple(u[1] for u in by_layer.values()) + tuple(raw_attrs.values()):
        h.update(a.tobytes())
    digest = h.digest()
    hit = _EXTRACTED.get(digest)
    if hit is not None:
        return hit if hit.key == key else replace(hit, key=key)
    order = np.argsort(mat_idx, kind="stable")
    corner = (order[:, None] * 3 + np.arange(3)).ravel()
    pos = co.reshape(-1, 3)[verts[corner]]
    nor = cn.reshape(-1, 3)[loops[corner]]
    slots, counts = np.unique(mat_idx[order], return_counts=True)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]) * 3
    ranges = tuple((int(s), int(a), int(c) * 3) for s, a, c in zip(slots, starts, counts))
    corner_loops = loops[corner]
    # each layer's UVs and tangents per triangle corner, once however many names and slots read it
    corner_uvs = {lname: np.ascontiguousarray(u[1][corner_loops]) for lname, u in by_layer.items()}
    uvs = {name: corner_uvs[u[0].name] for name, u in raw_uvs.items() if u is not None}
    layers = {name: uvs[name] for r in requests for name in r[1] if name and name in uvs}
    tangents, by_layer_tan = {}, {}
    for r in requests:
        name = r[2]
        if name is not None and name in uvs and name not in tangents:
            lname = raw_uvs[name][0].name
            if lname not in by_layer_tan:
                by_layer_tan[lname] = _corner_tangents(mesh, raw_uvs[name][0], corner_loops, pos, nor, uvs[name])
            tangents[name] = by_layer_tan[lname]
    attrs = {key: np.ascontiguousarray(a[corner_loops]) for key, a in raw_attrs.items()}
    data = MeshData(key, version, np.ascontiguousarray(pos), np.ascontiguousarray(nor), ranges,
                    uvs=uvs.get(""),
                    requests=tuple(requests), uv_layers=layers, tangents=tangents, attributes=attrs,
                    orientation=culling.closed_orientation(co.reshape(-1, 3), verts.reshape(-1, 3)),
                    open_surface=culling.has_open_edges(verts.reshape(-1, 3)))
    _EXTRACTED.put(digest, data)
    return data


def _corner_verts(mesh, n_loops: int) -> np.ndarray:
    """(n_loops,) int32 vertex index of each corner: the mesh's ``.corner_vert`` attribute (one
    copy), or the loops' ``vertex_index`` where a mesh lacks it."""
    out = np.empty(n_loops, np.int32)
    attr = mesh.attributes.get(".corner_vert")
    if attr is not None and attr.domain == "CORNER" and attr.data_type == "INT":
        attr.data.foreach_get("value", out)
    else:
        mesh.loops.foreach_get("vertex_index", out)
    return out


def _triangle_slots(mesh, nt: int) -> np.ndarray:
    """(nt,) int32 material slot of each loop triangle: its face's ``material_index`` attribute
    (a mesh without one has every face in slot 0, as Blender reads it)."""
    attr = mesh.attributes.get("material_index")
    if attr is None or attr.domain != "FACE" or attr.data_type != "INT":
        return np.zeros(nt, np.int32)
    face = np.empty(len(mesh.polygons), np.int32)
    attr.data.foreach_get("value", face)
    tri_face = np.empty(nt, np.int32)
    mesh.loop_triangle_polygons.foreach_get("value", tri_face)
    return face[tri_face]


def _uv_layer(mesh, name: str):
    """The UV map ``name`` of the mesh ("" or a name it lacks: the default one); None: no UVs."""
    layers = mesh.uv_layers
    if len(layers) == 0:
        return None
    hit = layers.get(name) if name else None
    return hit or next((l for l in layers if l.active_render), None) or layers.active or layers[0]


def _loop_attribute(mesh, key: tuple, n_loops: int) -> np.ndarray:
    """(n_loops, 4) float32 RGBA per loop of the attribute ``key`` = (kind, name) (a Color
    Attribute node: kind COLOR, "" the mesh's default colour attribute, the one Blender
    renders; an Attribute node: kind GEOMETRY, any attribute by name, then a UV map by name):
    colour attributes in scene-linear RGBA (``color``: Blender decodes byte colours), floats as
    (f, f, f, 1), vectors as (x, y, z, 1), 2-D vectors and UV maps as (u, v, 0, 1), on the point,
    corner or face domain. Zeros where the mesh has no such attribute, as Cycles reads one."""
    kind, name = key
    if kind == "COLOR" and not name:
        name = getattr(mesh.color_attributes, "default_color_name", "") or ""
        if not name:
            ca = mesh.color_attributes
            idx = getattr(ca, "render_color_index", -1)
            name = ca[idx].name if 0 <= idx < len(ca) else ""
    attr = mesh.attributes.get(name) if name else None
    if kind == "COLOR" and attr is not None and attr.data_type not in ("FLOAT_COLOR", "BYTE_COLOR"):
        attr = None
    if attr is None and kind == "GEOMETRY" and name and mesh.uv_layers.get(name) is not None:
        uv = _loop_uvs(mesh.uv_layers[name], n_loops)
        return np.concatenate([uv, np.zeros((n_loops, 1), np.float32), np.ones((n_loops, 1), np.float32)], 1)
    if attr is None:
        return np.zeros((n_loops, 4), np.float32)
    comps = {"FLOAT_COLOR": ("color", 4), "BYTE_COLOR": ("color", 4), "FLOAT": ("value", 1),
             "FLOAT_VECTOR": ("vector", 3), "FLOAT2": ("vector", 2), "INT": ("value", 1), "BOOLEAN": ("value", 1)}
    prop, k = comps.get(attr.data_type, (None, 0))
    if prop is None or attr.domain not in ("POINT", "CORNER", "FACE"):
        return np.zeros((n_loops, 4), np.float32)
    raw = np.empty(len(attr.data) * k, np.int32 if attr.data_type in ("INT", "BOOLEAN") else np.float32)
    if attr.data_type == "BOOLEAN":
        raw = np.empty(len(attr.data), bool)
    attr.data.foreach_get(prop, raw)
    vals = raw.astype(np.float32).reshape(-1, k)
    if attr.domain == "POINT":
        vals = vals[_corner_verts(mesh, n_loops)]
    elif attr.domain == "FACE":
        face_of_loop = np.repeat(np.arange(len(mesh.polygons)), _loop_totals(mesh))
        vals = vals[face_of_loop]
    out = np.zeros((n_loops, 4), np.float32)
    out[:, 3] = 1.0
    if k == 1:
        out[:, :3] = vals
    else:
        out[:, :k] = vals
    return out


def _loop_totals(mesh) -> np.ndarray:
    n = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_total", n)
    return n


def _loop_uvs(layer, n_loops: int) -> np.ndarray:
    """(n_loops, 2) float32 UVs of a UV map, one per loop."""
    uv = np.empty(n_loops * 2, np.float32)
    # the attribute's own vectors (MeshUVLoopLayer.uv, a plain float2 array): one copy, where
    # layer.data's "uv" goes through the per-loop wrapper (18 ms against ~1 ms for Suzanne at
    # subdivision 2 with 5.0; bench_frame.py frame_passes)
    layer.uv.foreach_get("vector", uv)
    return uv.reshape(-1, 2)


def _corner_tangents(mesh, layer, corner_loops, pos, nor, uv) -> np.ndarray:
    """(n, 4) float32 tangent (object space) and bitangent sign per corner: MikkTSpace from
    ``mesh.calc_tangents(uvmap=...)`` (loop.tangent, loop.bitangent_sign), as Cycles and
    EEVEE use. Blender computes them for triangles and quads only; a mesh with n-gons gets
    per-triangle tangents from its UV derivatives instead (flat across each triangle,
    Gram-Schmidt against the corner normal)."""
    try:
        mesh.calc_tangents(uvmap=layer.name)
    except RuntimeError:
        return _triangle_tangents(pos, nor, uv)
    n = len(mesh.loops)
    t = np.empty(n * 3, np.float32)
    sign = np.empty(n, np.float32)
    mesh.loops.foreach_get("tangent", t)
    mesh.loops.foreach_get("bitangent_sign", sign)
    mesh.free_tangents()
    out = np.concatenate([t.reshape(-1, 3)[corner_loops], sign[corner_loops, None]], 1)
    return np.ascontiguousarray(out, np.float32)


def _triangle_tangents(pos, nor, uv) -> np.ndarray:
    """Per-triangle tangents of a corner soup (three corners per triangle): T = dP/du from
    the UV derivatives (Lengyel 2001), made orthogonal to each corner normal, with the sign
    of (N x T) . dP/dv."""
    p = pos.reshape(-1, 3, 3).astype(np.float64)
    w = uv.reshape(-1, 3, 2).astype(np.float64)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = w[:, 1] - w[:, 0], w[:, 2] - w[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = np.where(np.abs(det) > 1e-20, 1.0 / np.where(det == 0.0, 1.0, det), 0.0)[:, None]
    t = (e1 * d2[:, 1:] - e2 * d1[:, 1:]) * r
    b = (e2 * d1[:, :1] - e1 * d2[:, :1]) * r
    t, b = np.repeat(t, 3, 0), np.repeat(b, 3, 0)
    n = nor.astype(np.float64)
    t = t - n * np.sum(n * t, 1, keepdims=True)
    length = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(length > 1e-20, t / np.maximum(length, 1e-300), np.array([1.0, 0.0, 0.0]))
    sign = np.where(np.sum(np.cross(n, t) * b, 1) < 0.0, -1.0, 1.0)
    return np.ascontiguousarray(np.concatenate([t, sign[:, None]], 1), np.float32)


# --- objects Blender does not hand over as meshes ---------------------------------------------

def _attribute(data, name: str, domain: str, dtype, n: int, width: int = 1, default=0):
    """The ``name`` attribute of ``domain`` as an (n,) or (n, width) array, ``default`` where the
    data has none."""
    attr = data.attributes.get(name)
    if attr is None or attr.domain != domain or len(attr.data) != n:
        return np.full((n, width) if width > 1 else n, default, dtype)
    out = np.empty(n * width, dtype)
    attr.data.foreach_get("vector" if width > 1 else "value", out)
    return out.reshape(n, width) if width > 1 else out


def _generated(key: str, version: int, parts: tuple, build) -> MeshData:
    """MeshData of generated triangles (``build()`` -> positions, normals, slot per triangle),
    kept by the fingerprint of the arrays it is built from, as mesh_arrays keeps meshes."""
    h = hashlib.blake2b(digest_size=20)
    for a in parts:
        h.update(np.ascontiguousarray(a).tobytes())
    digest = h.digest()
    hit = _EXTRACTED.get(digest)
    if hit is not None:
        return hit if hit.key == key else replace(hit, key=key)
    pos, nor, slot = build()
    order = np.argsort(slot, kind="stable")
    corner = (order[:, None] * 3 + np.arange(3)).ravel()
    slots, counts = np.unique(slot[order], return_counts=True)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]) * 3
    data = MeshData(key, version, np.ascontiguousarray(pos[corner], np.float32),
                    np.ascontiguousarray(nor[corner], np.float32),
                    tuple((int(s), int(a), int(c) * 3) for s, a, c in zip(slots, starts, counts)))
    _EXTRACTED.put(digest, data)
    return data


def curves_arrays(curves, key: str, version: int) -> MeshData:
    """A hair Curves data-block as round tubes (core/primitives.py tubes) of its points'
    radius, each curve in the slot of its ``material_index`` (curve domain, 0 without one)."""
    n, nc = len(curves.points), len(curves.curves)
    pos = _attribute(curves, "position", "POINT", np.float32, n, 3)
    radius = np.empty(n, np.float32)
    curves.points.foreach_get("radius", radius)  # the attribute, or Blender's default radius
    first = np.empty(nc, np.int32)
    count = np.empty(nc, np.int32)
    curves.curves.foreach_get("first_point_index", first)
    curves.curves.foreach_get("points_length", count)
    slot = _attribute(curves, "material_index", "CURVE", np.int32, nc)

    def build():
        p, nor, owner = primitives.tubes(pos, radius, first, count)
        return p, nor, slot[owner] if len(owner) else owner

    return _generated(key, version, (b"curves", pos, radius, first, count, slot), build)


def pointcloud_arrays(cloud, key: str, version: int) -> MeshData:
    """A point cloud as spheres of its points' radius (core/primitives.py spheres, as EEVEE
    draws point clouds), each point in the slot of its ``material_index`` (0 without one)."""
    n = len(cloud.points)
    pos = _attribute(cloud, "position", "POINT", np.float32, n, 3)
    radius = _attribute(cloud, "radius", "POINT", np.float32, n, default=0.01)  # Blender's default radius
    slot = _attribute(cloud, "material_index", "POINT", np.int32, n)
    level = primitives.sphere_level(n)

    def build():
        keep = np.isfinite(pos).all(1) & np.isfinite(radius) & (radius > 0)
        p, nor = primitives.spheres(pos, radius, level)
        per = 20 * 4 ** level
        return p, nor, np.repeat(slot[keep], per)

    return _generated(key, version, (b"points", pos, radius, slot, np.int32(level)), build)
