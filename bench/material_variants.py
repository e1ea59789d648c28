"""Bench case of shader variants (issue 27): a scene of 200 materials, each its own values, of
eight graph shapes and layer sets (plain Principled, texture x factor, vertex colour x factor,
a normal map, coat, sheen, specular tint, alpha blend), on 200 small spheres in one frame: how
many mesh shader variants the frame compiles, the first render's time (cold: every variant
compiled, and the probe's first build) against the next ones' (warm, median of 3). The
shader cache is the process's (gpu/shader_lib.py), so the case (opt-in: about 90 s) runs in its own process:

    python scripts/blender_env.py run 5.0 -m bench --case material_variants
"""
from __future__ import annotations

import time

import numpy as np

from bench.lib import case, section

COUNT = 200
SHAPES = ("plain", "texture_factor", "vertex_factor", "normal_map", "coat", "sheen", "specular_tint", "alpha")


def _material(k: int, shape: str, img):
    import bpy

    rng = np.random.default_rng(k)
    mat = bpy.data.materials.new(f"bench_variant_{k:03d}")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    b = nt.nodes.get("Principled BSDF")
    b.inputs["Base Color"].default_value = (*rng.uniform(0.1, 0.9, 3), 1.0)
    b.inputs["Roughness"].default_value = float(rng.uniform(0.05, 0.9))
    b.inputs["Metallic"].default_value = float(rng.integers(0, 2))
    if shape in ("texture_factor", "vertex_factor"):
        m = nt.nodes.new("ShaderNodeMix")
        m.data_type, m.blend_type = "RGBA", "MULTIPLY"
        m.inputs[0].default_value = 1.0
        src = nt.nodes.new("ShaderNodeTexImage") if shape == "texture_factor" else nt.nodes.new("ShaderNodeVertexColor")
        if shape == "texture_factor":
            src.image = img
        nt.links.new(src.outputs["Color"], m.inputs[6])
        m.inputs[7].default_value = (*rng.uniform(0.3, 1.0, 3), 1.0)
        nt.links.new(m.outputs[2], b.inputs["Base Color"])
    elif shape == "normal_map":
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = img
        nm = nt.nodes.new("ShaderNodeNormalMap")
        nt.links.new(tex.outputs["Color"], nm.inputs["Color"])
        nt.links.new(nm.outputs["Normal"], b.inputs["Normal"])
    elif shape == "coat":
        b.inputs["Coat Weight"].default_value = float(rng.uniform(0.2, 1.0))
        b.inputs["Coat Roughness"].default_value = float(rng.uniform(0.0, 0.3))
    elif shape == "sheen":
        b.inputs["Sheen Weight"].default_value = float(rng.uniform(0.2, 1.0))
    elif shape == "specular_tint":
        b.inputs["Specular Tint"].default_value = (*rng.uniform(0.3, 1.0, 3), 1.0)
    elif shape == "alpha":
        b.inputs["Alpha"].default_value = float(rng.uniform(0.2, 0.9))
    return mat


def _scene(width: int, height: int):
    import bmesh
    import bpy

    from bench import frame as bench_frame

    scene = bench_frame.frame_scene(width, height)
    for o in [o for o in scene.objects if o.type == "MESH"]:
        bpy.data.objects.remove(o)
    img = bpy.data.images.new("bench_variant_tex", 64, 64, float_buffer=True)
    img.pixels.foreach_set(np.random.default_rng(0).uniform(0.2, 0.8, 64 * 64 * 4).astype(np.float32))
    me0 = bpy.data.meshes.new("bench_variant_sphere")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=0.1)
    bm.to_mesh(me0)
    bm.free()
    me0.uv_layers.new(name="UVMap")
    me0.color_attributes.new("Col", "FLOAT_COLOR", "POINT")
    mats = []
    for k in range(COUNT):
        mat = _material(k, SHAPES[k % len(SHAPES)], img)
        me = me0.copy()
        me.materials.append(mat)
        ob = bpy.data.objects.new(f"bench_variant_{k:03d}", me)
        ob.location = ((k % 20) * 0.25 - 2.4, 2.0, (k // 20) * 0.25 - 1.2)
        scene.collection.objects.link(ob)
        mats.append(mat)
    scene.render.engine = "HDRIBL"
    return scene, mats


@case("material_variants", gpu=False, default=False)
def material_variants(ctx) -> dict:
    """Variant count and compile time for 200 materials (module docstring)."""
    import bpy

    from hdribl_addon import bridge
    from hdribl_addon.gpu import materials as gm
    from hdribl_addon.gpu import shader_lib as sl

    scene, mats = _scene(640, 360)
    datas = [bridge.material_data(m) for m in mats]
    specs = {gm.mesh_spec(d) for d in datas}
    before = len(sl._shader_cache)
    t0 = time.perf_counter()
    bpy.ops.render.render(scene=scene.name)
    cold = (time.perf_counter() - t0) * 1e3
    compiled = len(sl._shader_cache) - before
    warm = []
    for _ in range(3):
        t0 = time.perf_counter()
        bpy.ops.render.render(scene=scene.name)
        warm.append((time.perf_counter() - t0) * 1e3)
    warm_ms = float(np.median(warm))
    return dict(materials=len(mats), shapes=len(SHAPES), mesh_specs=len(specs), shaders_compiled=compiled,
                cold_ms=round(cold, 1), warm_ms=round(warm_ms, 1), compile_ms=round(cold - warm_ms, 1),
                per_variant_ms=round((cold - warm_ms) / max(compiled, 1), 1))


@section("Shader variants", 48, ("material_variants",))
def _section_variants(results, rep) -> str:
    r = results.get("material_variants")
    if r is None:
        return ""
    return ("A frame of 200 Principled materials of 8 shapes and layer sets (each its own values; "
            "`material_variants`):\n\n" + rep.table(
                ["materials", "mesh variants", "shaders compiled", "cold ms", "warm ms", "cold - warm ms", "per shader ms"],
                [(r["materials"], r["mesh_specs"], r["shaders_compiled"], r["cold_ms"], r["warm_ms"], r["compile_ms"],
                  r["per_variant_ms"])]))
