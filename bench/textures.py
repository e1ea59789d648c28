"""Bench case of textured materials (issue 13): frame time with image textures on a GLOSSY
sphere against the same material untextured, as ratios within one run.

The scene: a UV sphere (128 x 64, Blender's own UVs and MikkTSpace tangents through the
bridge's mesh_arrays) filling the frame under the bundled 'forest' HDRI, a Principled-like
GLOSSY material (roughness 0.3, metallic 0.5). Rows: untextured; base colour; base colour +
roughness + metallic; those + a normal map (all of them); base colour mixed by a Layer Weight,
and base colour with a Bump normal (issue 27's view nodes; against the base colour row). The textures are 1024 x 1024 float
images holding constant values equal to the untextured inputs (a flat normal map), so every
row must render the untextured picture: ``err`` is each row's mean absolute HDR difference
relative to the untextured frame's mean (the texture path's own error; a wrong channel, UV
transform or tangent frame shows here). Imported by bench/cases.py.
"""
from __future__ import annotations

import statistics

import numpy as np

from bench.aa import _timed
from bench.lib import case

TEX = 1024
ROWS = (("untextured", ()), ("color", ("color",)), ("color_rough_metal", ("color", "roughness", "metallic")),
        ("all_with_normal_map", ("color", "roughness", "metallic", "normal")),
        # the view nodes (issue 27): the colour texture mixed with itself by a Layer Weight's Facing,
        # and the colour texture with a Bump of the (constant) roughness image: its height's
        # nodes run three times per pixel; both must render the "color" row's picture
        ("color_layer_weight", "layer_weight"), ("color_bump", "bump"))


def _images():
    import bpy

    values = {"color": (0.6, 0.4, 0.2), "roughness": (0.3,) * 3, "metallic": (0.5,) * 3, "normal": (0.5, 0.5, 1.0)}
    out = {}
    for name, rgb in values.items():
        img = bpy.data.images.get(f"hdribl_bench_{name}") or bpy.data.images.new(
            f"hdribl_bench_{name}", TEX, TEX, float_buffer=True)
        img.colorspace_settings.name = "Non-Color"
        img.use_half_precision = False  # full float on the GPU (docs/platform.md)
        px = np.empty((TEX, TEX, 4), np.float32)
        px[...] = (*rgb, 1.0)
        img.pixels.foreach_set(px.ravel())
        img.update()
        out[name] = img
    return out


def _sphere_mesh(requests):
    import bmesh
    import bpy

    from hdribl_addon import bridge

    me = bpy.data.meshes.new("hdribl_bench_sphere")
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")
    bmesh.ops.create_uvsphere(bm, u_segments=128, v_segments=64, radius=1.0, calc_uvs=True)
    bm.to_mesh(me)
    bm.free()
    me.shade_smooth()
    data = bridge.mesh_arrays(me, f"bench_sphere_{len(requests)}", 0, requests)
    bpy.data.meshes.remove(me)
    return data


def _view_graph(kind, images):
    """The colour texture through a Layer Weight mix, or with a Bump normal (ROWS)."""
    from hdribl_addon.core import nodegraph as ng
    from hdribl_addon.core.scene_data import TextureRef

    b = ng.Builder()
    uv = ng.out(b.uv(""))
    color = ng.out(b.image(TextureRef("bench|color", images["color"]), uv))
    normal = ng.out(b.node("SHADING_NORMAL"))
    if kind == "layer_weight":
        facing = ng.out(b.node("LAYER_WEIGHT", (), (b.const(0.3), normal)), 1)
        b.output("color", ng.out(b.node("MIX_COLOR", ("MIX", True, False), (facing, color, color))))
    else:
        b.output("color", color)
        height = ng.out(b.node("SEPARATE_COLOR", ("RGB",), (ng.out(b.image(TextureRef("bench|roughness",
                                                                                    images["roughness"]), uv)),)))
        b.output("normal", ng.out(b.node("BUMP", (False, 0.1), (b.const(1.0), b.const(0.1), height, normal))))
    return b.build()


def _frame(w, h, inputs, images):
    import bpy

    from hdribl_addon import bridge
    from hdribl_addon.core.post_settings import PostSettings
    from hdribl_addon.core import nodegraph
    from hdribl_addon.core.scene_data import (CameraData, FrameData, InstanceData, MaterialData, ProbeRequest,
                                              TextureRef, look_at_view, perspective_matrix)

    if isinstance(inputs, str):
        graph = _view_graph(inputs, images)
    else:
        graph = nodegraph.image_inputs({n: (TextureRef(f"bench|{n}", images[n]), "RGB" if n in ("color", "normal") else "R")
                                        for n in inputs})
    mat = MaterialData("GLOSSY", (0.6, 0.4, 0.2), 1.5, roughness=0.3, metallic=0.5, graph=graph)
    sphere = _sphere_mesh(bridge.mesh_requests((mat,)))
    forest = bpy.utils.system_resource("DATAFILES", path="studiolights/world") + "/forest.exr"
    cam = CameraData(view=look_at_view((0.0, -3.2, 0.0), (0.0, 0.0, 0.0)),
                     projection=perspective_matrix(np.radians(40.0), w / h, 0.05, 100.0), width=w, height=h)
    post = PostSettings(exposure_mode="MANUAL", tonemap="NONE", use_bloom=False)
    return FrameData(camera=cam, probe=ProbeRequest(path=forest), post=post, meshes={sphere.key: sphere},
                     instances=[InstanceData(sphere.key, np.eye(4), (mat,))])


@case("textured_materials")
def textured_materials(ctx):
    """Frame time (scene + post + display read-back; wall and process CPU ms, medians of
    ``--repeat`` rounds that run every row once) of each row, over the untextured one, and
    each row's HDR difference from the untextured frame (constant textures: must be ~0)."""
    from hdribl_addon.gpu.pipeline import Pipeline

    w, h = ctx.width, ctx.height
    images = _images()
    pipes = {name: (Pipeline(), _frame(w, h, inputs, images)) for name, inputs in ROWS}
    hdr = {name: pipe.render(frame, read_hdr=True, read_display=True).hdr for name, (pipe, frame) in pipes.items()}
    base = np.asarray(hdr["untextured"], np.float64)[..., :3]
    times = {name: [] for name in pipes}
    for _ in range(ctx.repeat):
        for name, (pipe, frame) in pipes.items():
            times[name].append(_timed(lambda: pipe.render(frame, read_hdr=False, read_display=True)))
    rows = {}
    wall0, cpu0 = (statistics.median(t[i] for t in times["untextured"]) for i in (0, 1))
    for name in pipes:
        wall, cpu = (statistics.median(t[i] for t in times[name]) for i in (0, 1))
        diff = np.abs(np.asarray(hdr[name], np.float64)[..., :3] - base).mean() / max(base.mean(), 1e-12)
        rows[name] = dict(ms=round(wall, 1), cpu_ms=round(cpu, 1), over_untextured=round(wall / wall0, 3),
                          cpu_over_untextured=round(cpu / cpu0, 3), err=float(f"{diff:.2e}"))
    return dict(ms=rows["untextured"]["ms"], ref_ms=None, rows=rows)
