"""Bench case of the Principled sheen (issue 27; core/layers.py, shaders/material/layers.glsl):
the final frame (``bpy.ops.render.render()``, default settings) of a Principled sphere under
'forest' (tests/test_layers_cycles.py's sheen case) with the sheen on against the
same material with Sheen Weight 0 (no layer code compiled), alternating render by render
(bench/frame.py alternating_renders). The sheen reads its table and eight irradiance lookups per
fragment (n, -n and the six axes: its zonal kernel).

    python scripts/blender_env.py run 5.0 -m bench --case sheen_frame
"""
from __future__ import annotations

from bench.lib import case, section


def sheen_scene(width: int, height: int):
    """The sheen case's sphere (dark blue base, roughness 0.6, sheen roughness 0.5, tint
    (1, 0.6, 0.6)) from the test's camera (its disc about 40 % of a square frame); returns
    (scene, the Principled node)."""
    import bpy

    from scenes import cycles_reference as cr

    if not hasattr(bpy.types.Scene, "hdribl"):
        import hdribl_addon

        hdribl_addon.register()
    scene = cr.make_sphere_world_scene(cr.bundled_hdri("forest.exr"), "DIFFUSE", width, height, name="bench_sheen")
    sphere, = [o for o in scene.objects if o.type == "MESH"]
    mat = bpy.data.materials.new("bench_sheen")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    for k, v in {"Base Color": (0.05, 0.05, 0.3, 1.0), "Roughness": 0.6, "IOR": 1.5, "Sheen Weight": 1.0,
                 "Sheen Roughness": 0.5, "Sheen Tint": (1.0, 0.6, 0.6, 1.0)}.items():
        bsdf.inputs[k].default_value = v
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    sphere.data.materials[0] = mat
    scene.world.hdribl.irradiance = "CONVOLUTION"
    scene.render.engine = "HDRIBL"
    return scene, bsdf


@case("sheen_frame", gpu=False, default=False)
def sheen_frame(ctx) -> dict:
    """Sheen off / on, the whole frame at 640 x 640 and 1024 x 1024: wall and CPU ms and the
    per-round ratio's median."""
    from bench import frame as bench_frame

    sizes = ((256, 256),) if ctx.quick else ((640, 640), (1024, 1024))
    rounds = 2 if ctx.quick else max(3, ctx.repeat)
    out = dict(ref_ms=None)
    for w, h in sizes:
        scene, bsdf = sheen_scene(w, h)

        def weight(x, bsdf=bsdf):
            def setup():
                bsdf.inputs["Sheen Weight"].default_value = x
            return setup

        labels = {"off": weight(0.0), "sheen": weight(1.0)}
        row = bench_frame.alternating_renders(scene, {k: "HDRIBL" for k in labels}, rounds, setups=labels)
        out[f"{w}x{h}"] = dict(off_ms=row["off"]["ms"], ms=row["sheen"]["ms"], ratio=row["ratios"]["sheen"]["median"],
                               cpu_ratio=row["sheen"]["cpu_ms"] / row["off"]["cpu_ms"])
    out["ms"] = out[f"{sizes[-1][0]}x{sizes[-1][1]}"]["ms"]
    return out


@section("Principled sheen", 49, ("sheen_frame",))
def _section_sheen(results, rep) -> str:
    r = results["sheen_frame"]
    rows = [(k, v["off_ms"], v["ms"], v["ratio"], v["cpu_ratio"]) for k, v in r.items() if isinstance(v, dict)]
    return ("A Principled sphere (about 40 % of the frame) with its sheen on against Sheen Weight 0 (`sheen_frame`, "
            "alternating render by render):\n\n"
            + rep.table(["size", "off ms", "sheen ms", "x off", "CPU x off"], rows))
