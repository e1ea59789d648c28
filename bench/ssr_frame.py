"""Bench case of screen-space reflections and refraction (issue 28; core/ssr.py, gpu/ssr.py):
the final frame (``bpy.ops.render.render()``, default settings: 2 x 2 supersampling, AUTO
exposure, bloom, AO) of the bench scene (bench/frame.py frame_scene: the demo's mirror sphere
and glass Suzanne) with SSR off, reflections only, refraction only and both (the default),
renders alternating with the order rotated (bench/frame.py alternating_renders), at 720p (the
viewport's size here) and 1080p; and the error against ray steps on the mirror-beside-box scene
(scenes/ssr_scenes.py), against 256 steps, with each step count's CPU time. Imported by
bench/cases.py:

    python scripts/blender_env.py run 5.0 -m bench --case ssr_frame
"""
from __future__ import annotations

import time

import numpy as np

from bench.lib import case, section

STEPS = (8, 16, 24, 32, 48, 64)


def _variants(s):
    def setup(refl, refr):
        def apply():
            s.use_ssr_reflections, s.use_ssr_refraction = refl, refr
        return apply

    return {"off": setup(False, False), "reflections": setup(True, False), "refraction": setup(False, True),
            "both": setup(True, True)}


def _steps_curve(size: int, steps=STEPS) -> dict:
    """Median relative error of the reflected box against 256 steps, per step count, and the CPU
    ms of each render (one sample, no post)."""
    import bpy

    import scenes.ssr_scenes as ss
    from hdribl_addon import frames

    scene, masks = ss.mirror_box(size, size)
    scene.render.engine = "HDRIBL"
    s = scene.hdribl
    s.exposure_mode, s.exposure, s.tonemap, s.use_bloom, s.aa_mode = "MANUAL", 0.0, "NONE", False, "NONE"
    frames.capture_images(True)

    def render(steps):
        s.ssr_steps = steps
        bpy.ops.render.render(scene=scene.name)  # warm (a new variant compiles)
        c = time.process_time()
        bpy.ops.render.render(scene=scene.name)
        return np.asarray(frames.of_scene(scene).last.hdr, np.float64), (time.process_time() - c) * 1e3

    ref, ref_ms = render(256)
    box = masks["reflected_box"]
    out = {"pixels": int(box.sum()), "256": dict(cpu_ms=ref_ms)}
    for n in steps:
        img, ms = render(n)
        rel = np.abs(img[..., :3] - ref[..., :3]).sum(-1) / np.maximum(np.abs(ref[..., :3]).sum(-1), 1e-6)
        out[str(n)] = dict(median=float(np.median(rel[box])), p90=float(np.percentile(rel[box], 90)), cpu_ms=ms)
    frames.capture_images(False)
    return out


@case("ssr_frame", gpu=False)
def ssr_frame(ctx) -> dict:
    """SSR off / reflections / refraction / both on the bench frame, per size: wall and CPU ms
    and the per-round ratio to off; the error against steps."""
    from bench import frame as bench_frame

    sizes = ((320, 180),) if ctx.quick else ((1280, 720), (1920, 1080))
    rounds = 1 if ctx.quick else max(3, ctx.repeat)
    out = dict(ref_ms=None)
    for w, h in sizes:
        scene = bench_frame.frame_scene(w, h)
        labels = _variants(scene.hdribl)
        if ctx.quick:  # a smoke run: off and both
            labels = {k: labels[k] for k in ("off", "both")}
        row = bench_frame.alternating_renders(scene, {k: "HDRIBL" for k in labels}, rounds, setups=labels)
        out[f"{w}x{h}"] = {k: dict(ms=row[k]["ms"], cpu_ms=row[k]["cpu_ms"],
                                   ratio=1.0 if k == "off" else row["ratios"][k]["median"],
                                   cpu_ratio=row[k]["cpu_ms"] / row["off"]["cpu_ms"]) for k in labels}
    out["steps"] = _steps_curve(48, (8, 24)) if ctx.quick else _steps_curve(192)
    last = out[f"{sizes[-1][0]}x{sizes[-1][1]}"]
    out["ms"], out["ref_ms"] = last["both"]["ms"], last["off"]["ms"]
    return out


@section("Screen-space reflections and refraction", 48, ("ssr_frame",))
def _section_ssr(results, rep) -> str:
    r = results.get("ssr_frame")
    if r is None:
        return ""
    rows = [(size, k, v["ms"], v["cpu_ms"], v["ratio"], v["cpu_ratio"])
            for size in (k for k in r if "x" in k and isinstance(r[k], dict)) for k, v in r[size].items()]
    st = r["steps"]
    srows = [(n, st[n]["median"], st[n]["p90"], st[n]["cpu_ms"]) for n in st if n.isdigit() and n != "256"]
    return ("The bench frame (mirror sphere, glass Suzanne), default settings, SSR variants alternating "
            "render by render (medians; ratio: per round, to SSR off):\n\n"
            + rep.table(["size", "SSR", "wall ms", "CPU ms", "x off", "CPU x off"], rows)
            + f"\nError against ray steps: the mirror-beside-box scene, its {st['pixels']} reflected-box "
              "pixels against 256 steps (256 steps: "
            + f"{st['256']['cpu_ms']:.0f} CPU ms):\n\n"
            + rep.table(["steps", "median rel. error", "p90", "CPU ms"], srows)
            + "\nThe budget: the defaults at most 1.4 x the frame without them.\n")
