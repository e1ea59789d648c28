"""Afterimage (Kawase's rthdribl): bright lights leave a trail that fades with time. fp64
reference of gpu/post_afterimage.py.

* Source: the bright-pass of the frame at 1/4 resolution, exactly the streaks' source
  (core/streaks.py prefilter with ds = 4: the 4x4 mean, then the bright-pass against
  T = afterimage_threshold * Lw).
* State A (1/4 resolution), per view, follows the source exponentially in *scene time*:
      A_i = S_(i-1) + (A_(i-1) - S_(i-1)) * 2^(-dt / afterimage_half_life)
  the exact solution of dA/dt = (S - A) ln 2 / half_life with the previous frame's source held
  over the step (as the adaptation holds its previous target, core/exposure.py Adaptation), so
  a 24 fps and a 144 fps render of the same animation agree at the same times (up to float
  rounding). A still (dt = 0, or the first frame) starts at A = S. A static light therefore
  adds a steady glow of intensity * S (from its second frame on); a moving one leaves a trail
  that halves every half-life.
* The final pass adds intensity * bilinear(A) at each full-resolution pixel (k = 2).
"""
from __future__ import annotations

import math

import numpy as np

from . import bloom as core_bloom
from . import streaks as core_streaks


def decay(dt: float, half_life: float) -> float:
    """The factor 2^(-dt / half_life) of one step (0 for a zero half-life, 1 for dt = 0)."""
    dt = float(dt) if math.isfinite(dt) else 0.0
    if dt <= 0.0:
        return 1.0
    hl = float(half_life)
    return 2.0 ** (-dt / hl) if hl > 0.0 else 0.0


def source(hdr, lw_ref: float, settings) -> np.ndarray:
    return core_streaks.prefilter(hdr, settings.afterimage_threshold * lw_ref, 4)


def step(state, held, src, dt: float, half_life: float):
    """A after one step: ``held`` (the previous frame's source) decays towards over dt;
    ``state`` None (first frame) or dt = 0 starts at this frame's ``src``."""
    if state is None or not float(dt) > 0.0:
        return np.array(src, np.float64)
    held = np.asarray(held, np.float64)
    return held + (np.asarray(state, np.float64) - held) * decay(dt, half_life)


def image(state, width: int, height: int, intensity: float) -> np.ndarray:
    """What the final pass adds: intensity * bilinear(A) at the full-resolution pixel centres."""
    return float(intensity) * core_bloom.upsample_bilinear(state, 2, width, height)
