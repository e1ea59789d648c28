"""Back-face culling of closed meshes, decided in fp64 on the CPU (never imports bpy or gpu).

The scene pass draws both sides of every triangle (mesh_frag.glsl shades a surface seen from
inside, for open meshes and a camera inside a closed one). For a *closed* mesh whose shells are
all oriented the same way, seen by a perspective camera from outside, the nearest surface along
every ray is a front face (the ray enters the solid there), so dropping the other faces changes
no pixel and saves their rasterisation and shading (measured in scripts/bench.py
``viewport_frame``). :func:`closed_orientation` classifies a mesh once, when it is read;
:func:`cull_face` decides per instance and frame.
"""
from __future__ import annotations

import numpy as np

# meshes above this many triangles are not analysed (never culled): the analysis sorts 6 n
# edges, ~44 ms for 16k triangles on a loaded 2-core machine, and runs on every edit
MAX_TRIANGLES = 1 << 20


def _components(tris: np.ndarray, n: int) -> np.ndarray:
    """Connected component (a vertex label: the smallest vertex index of its component) of each
    vertex over the triangles' edges. Each step gives every vertex the smallest label among
    itself and its neighbours (a segmented minimum over the edges sorted once by vertex), then
    jumps pointers (label = label[label]) until stable. Labels only decrease, so it ends; at
    the end both ends of every edge carry the same label."""
    src = np.concatenate([tris.ravel(), np.roll(tris, -1, axis=1).ravel()])
    dst = np.concatenate([np.roll(tris, -1, axis=1).ravel(), tris.ravel()])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    starts = np.flatnonzero(np.r_[True, src[1:] != src[:-1]])
    heads = src[starts]
    label = np.arange(n)
    while True:
        new = label.copy()
        new[heads] = np.minimum(label[heads], np.minimum.reduceat(label[dst], starts))
        while True:  # pointer jumping: every vertex points at its root
            nxt = new[new]
            if np.array_equal(nxt, new):
                break
            new = nxt
        if np.array_equal(new, label):
            return label
        label = new


def closed_orientation(points: np.ndarray, tris: np.ndarray) -> int:
    """+1 (-1) if the triangles (vertex indices (n, 3) into ``points``) form closed surfaces
    with every shell oriented outwards (inwards: counter-clockwise seen from inside), 0 if not
    closed, not consistently wound, degenerate, with shells of both orientations, or above
    MAX_TRIANGLES triangles.

    Closed and consistently wound: every directed edge (a, b) occurs once and its reverse
    (b, a) occurs once too. Orientation of a shell: the sign of its signed volume, the sum of
    v0 . (v1 x v2) / 6 over its triangles (divergence theorem)."""
    t = np.asarray(tris, np.int64).reshape(-1, 3)
    if len(t) == 0 or len(t) > MAX_TRIANGLES:
        return 0
    a, b = t.ravel(), np.roll(t, -1, axis=1).ravel()
    if np.any(a == b):
        return 0
    n = int(t.max()) + 1
    fwd = np.sort(a * n + b)
    if np.any(fwd[1:] == fwd[:-1]) or not np.array_equal(fwd, np.sort(b * n + a)):
        return 0  # a directed edge twice (non-manifold or flipped neighbour), or an open edge
    p = np.asarray(points, np.float64)
    six_vol = np.einsum("ij,ij->i", p[t[:, 0]], np.cross(p[t[:, 1]], p[t[:, 2]]))
    shell = _components(t, n)[t[:, 0]]
    vol = np.bincount(shell, weights=six_vol)[np.unique(shell)]
    extent = float(np.ptp(p[np.unique(t)], axis=0).max())
    if not np.all(np.abs(vol) > 1e-9 * max(extent, 1e-30) ** 3):
        return 0  # a flat or self-cancelling shell
    if np.all(vol > 0):
        return 1
    return -1 if np.all(vol < 0) else 0


def has_open_edges(tris: np.ndarray) -> bool:
    """Whether the triangles (vertex indices (n, 3)) leave an edge with one triangle only: an
    open surface (a plane, a car window), whose glass is thin-walled (core/glass.py
    thin_walled). False above MAX_TRIANGLES (not classified: glass keeps its model)."""
    t = np.asarray(tris, np.int64).reshape(-1, 3)
    if len(t) == 0 or len(t) > MAX_TRIANGLES:
        return False
    a, b = t.ravel(), np.roll(t, -1, axis=1).ravel()
    n = int(t.max()) + 1
    _keys, counts = np.unique(np.minimum(a, b) * n + np.maximum(a, b), return_counts=True)
    return bool(np.any(counts == 1))


def _near_radius(projection: np.ndarray) -> float:
    """Radius about the eye of a sphere holding the perspective frustum's near rectangle. For
    an OpenGL projection P: near n = P23 / (P22 - 1), half extents n (1 + |P02|) / |P00| and
    n (1 + |P12|) / |P11| (lens shift included)."""
    p = np.asarray(projection, np.float64)
    n = abs(p[2, 3] / (p[2, 2] - 1.0))
    hx = (1.0 + abs(p[0, 2])) / abs(p[0, 0])
    hy = (1.0 + abs(p[1, 2])) / abs(p[1, 1])
    return float(n * np.sqrt(1.0 + hx * hx + hy * hy))


def cull_face(orientation: int, bbox: tuple, model: np.ndarray, camera) -> str | None:
    """The face to cull ("BACK" / "FRONT", as gpu.state.face_culling_set takes it) for one
    instance of a mesh with :func:`closed_orientation` ``orientation`` and object-space
    bounding box ``bbox`` (min, max), or None to draw both sides.

    None unless: the mesh is closed and consistently oriented, the camera is perspective (an
    orthographic near plane can cut through anything), and the camera's near rectangle stays
    clear of the instance's world bounding box (distance from the eye > 2 x the near radius),
    so the eye is outside the solid and the near plane opens no hole into it. The winding seen
    on screen flips with a mirroring model or view matrix (negative determinant)."""
    if orientation == 0 or camera.is_orthographic:
        return None
    m = np.asarray(model, np.float64)
    lo, hi = (np.asarray(v, np.float64) for v in bbox)
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    world = corners @ m.T
    wlo, whi = world[:, :3].min(0), world[:, :3].max(0)
    eye = np.asarray(camera.position, np.float64)
    dist = float(np.linalg.norm(np.maximum(np.maximum(wlo - eye, eye - whi), 0.0)))
    if not dist > 2.0 * _near_radius(camera.projection):
        return None
    sign = orientation * np.sign(np.linalg.det(m[:3, :3])) * np.sign(np.linalg.det(np.asarray(camera.view)[:3, :3]))
    return "BACK" if sign > 0 else "FRONT"


def cull_faces(orientation: int, bbox: tuple, models: np.ndarray, camera) -> list:
    """:func:`cull_face` of many instances of one mesh at once (models (n, 4, 4)): the same
    rule, vectorised (gpu/instancing.py splits an instance group by it)."""
    m = np.asarray(models, np.float64).reshape(-1, 4, 4)
    if orientation == 0 or camera.is_orthographic:
        return [None] * len(m)
    lo, hi = (np.asarray(v, np.float64) for v in bbox)
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    world = np.einsum("kj,nij->nki", corners, m)[..., :3]  # (n, 8, 3)
    wlo, whi = world.min(1), world.max(1)
    eye = np.asarray(camera.position, np.float64)
    dist = np.linalg.norm(np.maximum(np.maximum(wlo - eye, eye - whi), 0.0), axis=1)
    clear = dist > 2.0 * _near_radius(camera.projection)
    sign = orientation * np.sign(np.linalg.det(m[:, :3, :3])) * np.sign(np.linalg.det(np.asarray(camera.view)[:3, :3]))
    return [None if not c else ("BACK" if s > 0 else "FRONT") for c, s in zip(clear, sign)]
