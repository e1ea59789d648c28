"""Alpha-blended draws of the scene pass (issue 27): a material with partial alpha
(core/scene_data.py MaterialData.alpha_blend, bridge/materials.py alpha_mode) is drawn after the
opaque draws and the background, over them, premultiplied (shaders/material/mesh_frag.glsl
ALPHA_BLEND: radiance x alpha, alpha), depth-tested against the opaque depth without writing its
own, the objects sorted back to front by the view depth of their bounding boxes' centres (the
per-object order EEVEE's Blended render method uses). A closed mesh draws its far side first,
then its near side (its culled face, then the other), so it shows its back through its front;
an open one draws once, both sides. Never imports bpy; ``import gpu`` only in draw_blended."""
from __future__ import annotations

import numpy as np


def split(items: list) -> tuple[list, list]:
    """(opaque, blended) of the scene pass's items ((instance, batch, material, cull), spec,
    shader), each in its draw order."""
    opaque = [it for it in items if not it[0][2].alpha_blend]
    return opaque, [it for it in items if it[0][2].alpha_blend]


def view_depth(bbox, model, view) -> float:
    """View-space z (negative in front of the camera) of the world centre of an object-space box."""
    c = 0.5 * (np.asarray(bbox[0], np.float64) + np.asarray(bbox[1], np.float64))
    p = np.asarray(view, np.float64) @ (np.asarray(model, np.float64) @ np.append(c, 1.0))
    return float(p[2])


def back_to_front(items: list, bboxes: dict, view) -> list:
    """The blended items, farthest object first (ascending view z); a stable sort, so the
    material ranges of one object keep their order."""
    def key(it):
        inst = it[0][0]
        box = bboxes.get(inst.mesh_key)
        return view_depth(box, inst.matrix, view) if box is not None else 0.0
    return sorted(items, key=key)


OPPOSITE = {"BACK": "FRONT", "FRONT": "BACK"}


def draw_blended(fb, w: int, h: int, items: list, draw, bboxes: dict, view) -> int:
    """Draw the blended ``items`` into ``fb`` (after the background), back to front;
    ``draw(item, cull)`` binds and draws one item with that face culled. Returns the draw calls."""
    if not items:
        return 0
    import gpu

    calls = 0
    with fb.bind():
        gpu.state.viewport_set(0, 0, w, h)
        gpu.state.depth_test_set("LESS_EQUAL")
        gpu.state.depth_mask_set(False)
        gpu.state.blend_set("ALPHA_PREMULT")
        try:
            for it in back_to_front(items, bboxes, view):
                cull = it[0][3]
                for face in ((OPPOSITE[cull], cull) if cull in OPPOSITE else (None,)):
                    draw(it, face)
                    calls += 1
        finally:
            gpu.state.blend_set("NONE")
            gpu.state.face_culling_set("NONE")
            gpu.state.depth_test_set("NONE")
    return calls
