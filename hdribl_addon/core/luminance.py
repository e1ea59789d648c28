"""Luminance statistics of an HDR frame (fp64 reference of the GPU reduction, gpu/post_reduce.py).

* Luminance: Rec. 709 / sRGB primaries, L = 0.2126 R + 0.7152 G + 0.0722 B (ITU-R BT.709).
* Log-average (Reinhard et al. 2002, eq. 1; the seed's Lw): Lw = exp(mean(ln(delta + L))), with
  delta = 1e-5 as in Reinhard's own code (others use 1e-6 or 1e-9). delta keeps black pixels
  finite; a black frame gives Lw = delta.
* Lmin: the smallest *positive* luminance (Reinhard's code skips zeros); Lmax: the largest.
  A frame without a positive pixel has Lmin = Lmax = delta.
* Hard pixels: a pixel whose luminance is NaN or +-Inf is left out of every statistic (and
  counted in ``invalid``); negative channels (lossy EXR compression) are clamped to 0 before the
  luminance, so they count as black.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REC709 = (0.2126, 0.7152, 0.0722)
DELTA = 1e-5
# empty-min sentinel shared with the GLSL (finite, so no Inf travels through the reduction)
BIG = 3.0e38


@dataclass(frozen=True)
class LumStats:
    lmin: float  # smallest positive luminance
    lmax: float  # largest luminance
    log_avg: float  # Lw = exp(mean(ln(delta + L)))
    valid: int  # pixels with finite luminance
    invalid: int  # NaN / Inf pixels left out

    @property
    def dynamic_range_stops(self) -> float:
        return float(np.log2(self.lmax / self.lmin))


def luminance(rgb) -> np.ndarray:
    """Rec. 709 luminance of (..., >=3) scene-linear RGB in fp64 (raw: NaN/negatives kept)."""
    c = np.asarray(rgb, dtype=np.float64)[..., :3]
    return c @ np.asarray(REC709)


def finalize(sum_log: float, lmin: float, lmax: float, valid: float, total: int) -> LumStats:
    """Turn reduction partials (sum of ln(delta+L), min positive, max, count) into LumStats;
    shared by the fp64 reference and the GPU read-back so both define the same limits."""
    valid = int(round(valid))
    if valid <= 0:
        return LumStats(DELTA, DELTA, DELTA, 0, int(total))
    log_avg = float(np.exp(sum_log / valid))
    if not (lmax > 0.0) or not np.isfinite(lmax):
        lmin = lmax = DELTA
    elif not (0.0 < lmin < BIG):
        lmin = lmax
    return LumStats(float(lmin), float(lmax), log_avg, valid, int(total) - valid)


def partials(rgb):
    """(sum ln(delta+L), min positive L, max L, valid count) of a frame, fp64."""
    raw = luminance(rgb)
    ok = np.isfinite(raw)
    lum = np.maximum(np.asarray(rgb, np.float64)[..., :3], 0.0) @ np.asarray(REC709)
    lum = np.maximum(lum[ok], 0.0)
    if lum.size == 0:
        return 0.0, BIG, 0.0, 0
    pos = lum[lum > 0.0]
    return (float(np.log(DELTA + lum).sum()), float(pos.min()) if pos.size else BIG,
            float(lum.max()), int(lum.size))


def frame_stats(rgb) -> LumStats:
    """fp64 statistics of a (h, w, >=3) frame (the reference of the GPU reduction)."""
    rgb = np.asarray(rgb)
    s, lo, hi, n = partials(rgb)
    return finalize(s, lo, hi, n, rgb.shape[0] * rgb.shape[1])
