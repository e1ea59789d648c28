"""A small frame graph for the post chain: passes declared with what they read and write, run
only when the requested outputs need them, each one timed.

A pass's ``run(res)`` reads and writes entries of the resource dict ``res`` (GPU textures or
plain CPU values such as the luminance statistics). :meth:`FrameGraph.execute` culls, from the
requested outputs backwards, every pass nobody needs, then runs the rest in declaration order.
With ``sync=True`` each pass is finished before its clock stops (a 1-pixel read of the
framebuffer its ``finish`` returns): exact per-pass GPU times, at the cost of a pipeline stall
per pass; without it the times are CPU submission times (still exact for CPU passes and for
passes that read back).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable


@dataclass
class Pass:
    name: str
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    run: Callable[[dict], None]
    finish: Callable[[], object] | None = None  # -> a GPUFrameBuffer to finish on (sync timing)


class FrameGraph:
    def __init__(self, passes: list[Pass]):
        self.passes = list(passes)

    def needed(self, outputs) -> list[Pass]:
        """Passes that contribute to ``outputs``, in declaration order."""
        want = set(outputs)
        keep = []
        for p in reversed(self.passes):
            if want.intersection(p.writes):
                keep.append(p)
                want.update(p.reads)
        missing = want - {w for p in keep for w in p.writes} - set(outputs)
        del missing  # external inputs (e.g. "hdr") are provided by the caller
        return list(reversed(keep))

    def execute(self, res: dict, outputs, sync: bool = False) -> dict[str, float]:
        pass_ms = {}
        for p in self.needed(outputs):
            t0 = time.perf_counter()
            p.run(res)
            if sync and p.finish is not None:
                fb = p.finish()
                if fb is not None:
                    fb.read_color(0, 0, 1, 1, 4, 0, "FLOAT")
            pass_ms[p.name] = (time.perf_counter() - t0) * 1e3
        return pass_ms
