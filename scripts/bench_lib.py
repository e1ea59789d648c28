"""The bench library: the case registry, the run context and the post-chain helpers that
scripts/bench.py, bench_probe.py and bench_knobs.py share (each imports this, none another).

A case is ``@case("name", gpu=True)`` on ``fn(ctx) -> dict`` (ms, ref_ms and error numbers);
``default=False`` makes it opt-in (run only when named with ``--case``).
"""
from __future__ import annotations

import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

CASES: dict = {}
OPT_IN: set = set()  # slow cases, run only when named with --case


def case(name: str, gpu: bool = True, default: bool = True):
    """Register a bench case ``fn(ctx) -> dict`` (``default=False``: only run when named)."""
    def deco(fn):
        CASES[name] = (fn, gpu)
        if not default:
            OPT_IN.add(name)
        return fn
    return deco


def run_gpu(jobs):
    """``jobs()`` inside a GPU context (hdribl_addon/headless.py), returning its result; the
    cached GPU objects are freed there too, before the process exits (docs/platform.md)."""
    from hdribl_addon.gpu import pipeline
    from hdribl_addon.headless import run_in_gpu_context

    def run():
        try:
            return jobs()
        finally:
            pipeline.release_all()

    return run_in_gpu_context(run)


class Ctx:
    def __init__(self, width: int, height: int, repeat: int):
        self.width, self.height, self.repeat = width, height, repeat
        self._frame = None
        self._tex = None

    def frame(self) -> np.ndarray:
        """A real HDRI (Blender's bundled 'sunset', peaks ~ 1e4) resized to the bench size."""
        if self._frame is None:
            import bpy

            from hdribl_addon.core import probe_io

            d = bpy.utils.system_resource("DATAFILES", path="studiolights/world")
            img = probe_io.load_probe(os.path.join(d, "sunset.exr")).pixels
            ys = (np.arange(self.height) * img.shape[0] // self.height)
            xs = (np.arange(self.width) * img.shape[1] // self.width)
            self._frame = np.ascontiguousarray(img[ys][:, xs, :3], np.float32)
        return self._frame

    def texture(self):
        if self._tex is None:
            import gpu

            from hdribl_addon.gpu import shader_lib as sl

            rgba = np.ones((self.height, self.width, 4), np.float32)
            rgba[..., :3] = self.frame()
            buf, keep = sl.float_buffer(rgba)
            self._tex = gpu.types.GPUTexture((self.width, self.height), format="RGBA32F", data=buf)
            del keep
        return self._tex

    def release(self) -> None:
        """Drop the GPU texture (inside the GPU context, before the process exits)."""
        self._tex = None

    def time(self, fn, repeat=None):
        """Median wall time (ms) of ``fn()`` after one warm-up run; returns (ms, last result)."""
        res = fn()
        ts = []
        for _ in range(repeat or self.repeat):
            t = time.perf_counter()
            res = fn()
            ts.append((time.perf_counter() - t) * 1e3)
        return statistics.median(ts), res


def finish(fb) -> None:
    """Wait for the GPU work that writes ``fb`` (a 1-pixel read-back)."""
    fb.read_color(0, 0, 1, 1, 4, 0, "FLOAT")


# --- the post chain against its fp64 reference (bench.py post_*, bench_knobs.py bloom sweeps) ---
def chain(ctx, settings, sync=False, compute_levels=None):
    from hdribl_addon.gpu import shader_lib as sl
    from hdribl_addon.gpu.post import PostChain

    tex = ctx.texture()
    chain = PostChain()
    chain.sync_timing = sync
    if compute_levels is not None:
        chain.bloom.compute_levels = compute_levels

    def run():
        disp, st = chain.run(tex, settings, 0.0)
        chain.finish()
        return disp, st

    ms, (disp, st) = ctx.time(run)
    return ms, sl.read_texture(disp), st


def reference(ctx, s, st):
    from hdribl_addon.core import bloom, luminance, streaks, tonemap

    img = ctx.frame()
    lum = luminance.frame_stats(img) if s.exposure_mode == "AUTO" else None
    lw_ref = lum.log_avg if lum else s.key_base / st.exposure
    b = bloom.bloom_reference(img, lw_ref, st.exposure, s) if s.use_bloom else None
    k = streaks.streaks_reference(img, lw_ref, s) if s.use_streaks else None
    return tonemap.combine(img, st.exposure, s, b, k, st.blue_shift or 0.0)


def errors(disp, ref):
    d = disp[..., :3].astype(np.float64)
    rel = np.abs(d - ref) / np.maximum(np.abs(ref), 1e-3)
    return dict(median_rel_err=float(np.median(rel)), p999_rel_err=float(np.percentile(rel, 99.9)),
                max_abs_err=float(np.abs(d - ref).max()))
