"""The scene pass's depth pre-pass: the depth of every opaque draw before the shading draws, so
each pixel is shaded once (gpu/pipeline.py Pipeline._scene_pass). Never imports bpy."""
from __future__ import annotations

from . import instancing
from . import shader_lib as sl
from .meshes import OBJECT_BLOCK

DEPTH_ONLY = sl.ShaderSpec(  # depth_prepass
    name="hdribl_depth_only",
    sources=("depth_only_frag.glsl",),
    vertex=("mesh_vert.glsl",),
    vertex_in=((0, "VEC3", "pos"), (1, "VEC3", "nor")),
    varyings=(("VEC3", "world_pos"), ("VEC3", "world_nor")),
    outputs=((0, "VEC4", "out_color"),),
    push=(("MAT4", "viewproj"),),
    typedef=OBJECT_BLOCK,
    uniform_bufs=((0, "ObjectBlock", "obj"),),
)


def depth_prepass(draws: list, blocks: dict, vp) -> None:
    """Into the bound scene framebuffer (depth cleared, depth test LESS_EQUAL, depth writes
    on): the depth of every draw that writes all its fragments (not alpha-clipped), with its
    cull side and the colour writes masked off. The shading draws then pass the depth test
    only on the nearest surface: a pixel covered by k surfaces is shaded once, not up to k
    times; the same vertex shader gives the same depth, and among equal depths the last
    draw wins as without it, so every value stays the same (tests/test_frame_path.py)."""
    import gpu

    bound = None
    gpu.state.color_mask_set(False, False, False, False)
    try:
        for inst, batch, mat, cull in draws:
            if not mat.has_input("alpha") and not mat.alpha_blend:
                sh = sl.shader(instancing.variant(DEPTH_ONLY, inst))
                grouped = isinstance(inst, instancing.InstanceGroup)
                if sh is not bound or grouped:  # a group's own matrices; singles share one binding
                    sh.bind()
                    sl.bind_inputs(sh, instancing.bind_object(sh, inst, blocks) if grouped else {},
                                   {"viewproj": vp})
                    bound = sh
                if not grouped:
                    sh.uniform_block("obj", blocks[id(inst)])
                gpu.state.face_culling_set(cull or "NONE")
                instancing.draw(batch, sh, inst)
    finally:
        gpu.state.color_mask_set(True, True, True, True)
