"""Meshes on the GPU: the vertex batches of each mesh (one per material range) and the
matrices of an instance (model and normal matrix, std140 column-major). Never imports bpy.
"""
from __future__ import annotations

import numpy as np

from ..core.scene_data import MeshData

# the std140 block of one instance's matrices that mesh_vert.glsl reads (without INSTANCED)
OBJECT_BLOCK = "struct ObjectBlock {\n  mat4 model;\n  mat4 normal_matrix;\n};\n"


def normal_matrix(model: np.ndarray) -> np.ndarray | None:
    """4 x 4 with the inverse transpose of ``model``'s 3 x 3, or None when the instance is
    degenerate: a non-finite matrix, or one that flattens the mesh (an axis scaled to 0, so
    |det| of the column-normalised 3 x 3 below 1e-9; such a mesh covers no area and is not
    drawn)."""
    m = np.asarray(model, dtype=np.float64)
    if not np.isfinite(m).all():
        return None
    a = m[:3, :3]
    axes = np.linalg.norm(a, axis=0)
    if not axes.min() > 1e-12 * max(axes.max(), 1e-300) or abs(np.linalg.det(a / axes)) < 1e-9:
        return None
    normal = np.eye(4)
    normal[:3, :3] = np.linalg.inv(a).T
    return normal if np.isfinite(normal).all() else None


def gl_matrix(m: np.ndarray) -> list[float]:
    """Row-major numpy (4, 4) -> column-major flat list, as GLSL reads a mat4."""
    return [float(x) for x in np.asarray(m, dtype=np.float64).T.ravel()]


class MeshBatches:
    """GPU batches of one mesh, one per material range: positions and normals, and the
    attributes of the slot's material's node graph: its UV maps (uv0 ..; the default map
    otherwise), tangents (tan) and attributes (col0 ..; MeshData.slot_attributes). A shader
    ignores attributes it does not read."""

    def __init__(self, mesh: MeshData):
        import gpu

        self.has_uvs = mesh.uvs is not None
        self.version = mesh.version
        self.arrays = mesh.positions  # the arrays these batches were made from (Pipeline._sync_meshes)
        self.orientation = int(mesh.orientation)  # core/culling.py: closed meshes may be culled
        self.open_surface = bool(mesh.open_surface)  # its two-interface glass is thin-walled
        n = len(mesh.positions)
        self.bbox = ((mesh.positions.min(0), mesh.positions.max(0)) if n else (np.zeros(3), np.zeros(3)))
        self.ranges = []
        self.tangent_slots = set()
        for slot, first, count in mesh.ranges:
            if count <= 0:
                continue
            extra = mesh.slot_attributes(slot, first, count)
            fmt = gpu.types.GPUVertFormat()
            fmt.attr_add(id="pos", comp_type="F32", len=3, fetch_mode="FLOAT")
            fmt.attr_add(id="nor", comp_type="F32", len=3, fetch_mode="FLOAT")
            for name, a in extra.items():
                fmt.attr_add(id=name, comp_type="F32", len=int(a.shape[1]), fetch_mode="FLOAT")
            if "tan" in extra:
                self.tangent_slots.add(slot)
            vbo = gpu.types.GPUVertBuf(fmt, count)
            vbo.attr_fill("pos", np.ascontiguousarray(mesh.positions[first:first + count], np.float32))
            vbo.attr_fill("nor", np.ascontiguousarray(mesh.normals[first:first + count], np.float32))
            for name, a in extra.items():
                vbo.attr_fill(name, np.ascontiguousarray(a, np.float32))
            self.ranges.append((slot, gpu.types.GPUBatch(type="TRIS", buf=vbo)))
