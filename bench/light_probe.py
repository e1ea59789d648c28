"""Bench case of the light probes captured from the scene (issue 28, item 3; gpu/light_probes.py):
the room of scenes/light_probe_room.py (a mirror sphere in a closed room of emitting walls with
a Light Probe > Sphere) as the final frame (``bpy.ops.render.render()``, default settings), at
720p and 1080p, renders alternating with the order rotated (bench/frame.py alternating_renders):

    off        light probes off (the world probe only)
    kept       the probe read, its capture kept (nothing changed since: the usual frame)

and then the probe captured again in every render (Bake before each), at the default 128
texels per face and at 256, against off's time: the frame's ms and the capture's own

and the capture's own time (six views, read-back, resampling, the cube) from the frame's stats.
Imported by bench/cases.py:

    python3 scripts/blender_env.py run 5.0 -m bench --case light_probe
"""
from __future__ import annotations

import statistics
import time

from bench.lib import case, section


@case("light_probe", gpu=False)
def light_probe(ctx) -> dict:
    """Per size: off / kept alternating (wall and CPU ms, the per-round ratio's median), then a
    capture in every frame at 128 and 256 texels per face (the frame's ms and the capture's,
    each over off's ms)."""
    import bpy

    from bench import frame as bench_frame
    from scenes import light_probe_room as room

    if not hasattr(bpy.types.Scene, "hdribl"):
        import hdribl_addon

        hdribl_addon.register()
    from hdribl_addon import frames

    sizes = ((320, 180),) if ctx.quick else ((1280, 720), (1920, 1080))
    rounds = 1 if ctx.quick else max(3, ctx.repeat)
    out = dict(ref_ms=None)
    for w, h in sizes:
        scene = room.make_room_scene("MIRROR", w, h, name="bench_light_probe")
        scene.render.engine = "HDRIBL"
        s = scene.hdribl

        def setup(on):
            def apply():
                s.use_light_probes, s.light_probe_resolution = on, "128"
            return apply

        labels = {"off": setup(False), "kept": setup(True)}
        row = bench_frame.alternating_renders(scene, {k: "HDRIBL" for k in labels}, rounds, setups=labels)
        res = out[f"{w}x{h}"] = dict(off_ms=row["off"]["ms"], off_cpu_ms=row["off"]["cpu_ms"],
                                     kept=dict(ms=row["kept"]["ms"], cpu_ms=row["kept"]["cpu_ms"],
                                               ratio=row["ratios"]["kept"]["median"],
                                               per_round=row["ratios"]["kept"]["per_round"]))
        for n in ("128",) if ctx.quick else ("128", "256"):  # a capture in every frame: Bake before each render
            s.use_light_probes, s.light_probe_resolution = True, n
            bpy.ops.render.render()
            wall, cap = [], []
            for _ in range(rounds):
                s.light_probe_bake = s.light_probe_bake % 1_000_000 + 1
                t = time.perf_counter()
                bpy.ops.render.render()
                wall.append((time.perf_counter() - t) * 1e3)
                cap.append(frames.of_scene(scene).last.stats["light_probes"]["capture_ms"])
            res[f"capture_{n}"] = dict(ms=statistics.median(wall), ratio=statistics.median(wall) / row["off"]["ms"],
                                       capture_ms=statistics.median(cap),
                                       capture_ratio=statistics.median(cap) / row["off"]["ms"])
    last = out[f"{sizes[-1][0]}x{sizes[-1][1]}"]
    out["ms"] = last["kept"]["ms"]
    return out


@section("Light probes captured from the scene", 48, ("light_probe",))
def _section_light_probe(results, rep) -> str:
    r = results["light_probe"]
    rows = []
    for size, v in r.items():
        if isinstance(v, dict) and "off_ms" in v:
            rows.append((size, "off", v["off_ms"], 1.0, ""))
            rows.append((size, "kept", v["kept"]["ms"], v["kept"]["ratio"], ""))
            rows += [(size, k, v[k]["ms"], v[k]["ratio"], v[k]["capture_ms"]) for k in ("capture_128", "capture_256") if k in v]
    return ("The light-probe room (a mirror sphere, six emitting walls, one sphere probe), final frames "
            "alternating (medians; ratio per round to light probes off):\n\n"
            + rep.table(["size", "frame", "wall ms", "x off", "capture ms"], rows))
