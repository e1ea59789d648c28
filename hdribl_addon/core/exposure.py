"""Automatic key, exposure and time-based temporal adaptation (Jorge & Frishert 2007, eq. 3-6).

These scalar functions run on the CPU every frame (only the reduction's few numbers come back
from the GPU), so this module is both the reference and the implementation.

Eq. (3), automatic key (Reinhard 2002/2006, "Parameter estimation for photographic tone
reproduction"):
    alpha = key_base * 4 ^ ((2 log2 Lw - log2 Lmin - log2 Lmax) / (log2 Lmax - log2 Lmin))
The seed uses key_base = 1.2 (our default); Reinhard uses 0.18. Since Lmin <= Lw <= Lmax the
exponent ratio r lies in [-1, 1], so alpha in [key_base / 4, 4 key_base]; we clamp r to [-1, 1]
(delta in Lw can push Lw a hair outside [Lmin, Lmax]). Limit Lmax = Lmin (uniform or black
frame): the ratio is 0/0; a uniform frame is symmetric about its log-mean, so we define
r = 0 -> alpha = key_base whenever log2 Lmax - log2 Lmin < 1e-6 stops.
Eq. (4): exposure = alpha / Lw, clamped to [2^exposure_min, 2^exposure_max].

Eq. (5)-(6), adaptation. The seed: delta = (Exp_correct + Exp_base)/2 - Exp_prev and
Exp_cur = Exp_prev + delta * 0.1 per frame, Exp_base = the exposure of half a second ago. A fixed
per-frame ratio is frame-rate dependent, so we integrate the same law in time:
    dE/dt = k * ((C(t) + E(t - d)) / 2 - E(t)),  k = speed * ln 2   (ratio 1 - 2^(-speed dt))
on a fixed clock of 1/720 s (the LCM of 24, 30, 60, 144 fps frame periods): each frame's dt is
cut into ceil(dt * 720) sub-steps, each solved exactly for a target held constant over it
(E <- T + (E - T) 2^(-speed h)), so 24/30/60/144 fps land on the same grid and agree to
rounding. E is in stops (log2 of the linear exposure): the seed averages linear exposures; we
average stops so dark->bright and bright->dark transitions take the same time (documented
deviation). The target measured at a frame is held from that frame on (zero-order hold): the
exposure shown at time t depends only on targets seen before t, which makes it independent of
where the frames fall. Each exact sub-step moves E monotonically towards T without passing it,
so no dt spike overshoots. dt <= 0 (first frame, still render) resets to the target.

How fast it converges (the true behaviour of eq. 5-6, not a bug): with e = E - C after a step
of the target, de/dt = k (e(t - d) / 2 - e), a delay equation whose slowest mode e ~ exp(lambda t)
solves lambda = k (exp(-lambda d) / 2 - 1). Defaults (k = 4.56 ln 2 = 3.16/s, d = 0.5 s):
lambda = -0.80/s, i.e. the error shrinks ~0.67x per half second and a 4-stop step needs ~3.5 s
to come within 1/4 stop (docs/exposure_curve.png; the seed's literal per-frame law at 30 fps,
:func:`seed_per_frame`, does the same - tests/test_hdr_core.py). Raising the speed barely helps:
as k -> inf, E = (C + E(t - d)) / 2 halves the error every d, so lambda >= -ln 2 / d = -1.39/s.
The delayed base is the limit; ``adapt_delay`` is the knob for a snappier eye (0.25 s ->
-1.09/s at the default speed). The defaults stay the seed's (0.1 per frame at 30 fps, half a
second), comparable to UE4's default "speed down" of 1 (half-life 1 s).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

from .luminance import LumStats

TICK_HZ = 720.0
MAX_SUBSTEPS = 1440  # a dt spike beyond 2 s uses longer (still exact, still monotone) sub-steps


def auto_key(lw: float, lmin: float, lmax: float, key_base: float = 1.2) -> float:
    """alpha of eq. (3), with the ratio clamped to [-1, 1] and the Lmax = Lmin limit defined."""
    lw, lmin, lmax = (max(float(x), 1e-30) for x in (lw, lmin, lmax))
    lo, hi, lg = math.log2(lmin), math.log2(lmax), math.log2(lw)
    span = hi - lo
    if not (span > 1e-6) or not math.isfinite(span):
        r = 0.0
    else:
        r = min(max((2.0 * lg - lo - hi) / span, -1.0), 1.0)
    return float(key_base) * 4.0 ** r


def target_exposure(stats: LumStats, key_base: float = 1.2, exposure_min: float = -10.0,
                    exposure_max: float = 10.0) -> tuple[float, float]:
    """(alpha, exposure in stops) of eq. (3)-(4), exposure clamped to [min, max] stops."""
    alpha = auto_key(stats.log_avg, stats.lmin, stats.lmax, key_base)
    stops = math.log2(max(alpha, 1e-30) / max(stats.log_avg, 1e-30))
    lo, hi = min(exposure_min, exposure_max), max(exposure_min, exposure_max)
    return alpha, min(max(stops, lo), hi)


@dataclass
class Adaptation:
    """State of eq. (5)-(6): current exposure (stops), held target, history for Exp_base."""

    time: float = 0.0
    stops: float | None = None
    held_target: float = 0.0
    _t: list = field(default_factory=list)
    _e: list = field(default_factory=list)

    def reset(self, target_stops: float) -> float:
        self.time = 0.0
        self.stops = self.held_target = float(target_stops)
        self._t, self._e = [0.0], [self.stops]
        return self.stops

    def _past(self, t: float) -> float:
        """E(t) from the history, linear between samples, the oldest value before it."""
        ts = self._t
        if t <= ts[0]:
            return self._e[0]
        i = bisect.bisect_right(ts, t)
        if i >= len(ts):
            return self._e[-1]
        t0, t1 = ts[i - 1], ts[i]
        f = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        return self._e[i - 1] + f * (self._e[i] - self._e[i - 1])

    def step(self, target_stops: float, dt: float, speed_up: float = 4.56,
             speed_down: float = 4.56, delay: float = 0.5) -> float:
        """Advance by ``dt`` seconds and return the exposure (stops) for this frame; the
        new ``target_stops`` is held from now on. dt <= 0 or no state: reset to the target."""
        target_stops = float(target_stops)
        if self.stops is None or not (dt > 0.0) or not math.isfinite(dt):
            return self.reset(target_stops)
        n = min(max(int(math.ceil(dt * TICK_HZ - 1e-6)), 1), MAX_SUBSTEPS)
        h = dt / n
        e = self.stops
        c = self.held_target
        for _ in range(n):
            base = self._past(self.time - delay)  # Exp_base: the exposure `delay` s ago
            tgt = 0.5 * (c + base)  # eq. (5): midway between the correct and the base exposure
            speed = speed_up if tgt > e else speed_down
            e = tgt + (e - tgt) * 2.0 ** (-max(speed, 0.0) * h)  # eq. (6), exact over h
            self.time += h
            self._t.append(self.time)
            self._e.append(e)
        # keep just enough history for the delayed lookup
        cut = bisect.bisect_left(self._t, self.time - delay - 2.0 * h) - 1
        if cut > 0:
            del self._t[:cut], self._e[:cut]
        self.stops = e
        self.held_target = target_stops
        return e

    def adapting(self, delay: float = 0.5, tol_stops: float = 1e-3) -> bool:
        """True while the exposure still moves (the viewport keeps redrawing)."""
        if self.stops is None:
            return False
        return (abs(self.stops - self.held_target) > tol_stops
                or abs(self._past(self.time - delay) - self.stops) > tol_stops)


def seed_per_frame(targets, fps: float, ratio: float = 0.1, delay: float = 0.5) -> list[float]:
    """The seed's eq. (5)-(6) literally, per frame, in stops: Exp += ratio * ((Exp_correct +
    Exp_base) / 2 - Exp), Exp_base = the exposure round(delay * fps) frames ago; the target of
    frame i is used at frame i. Frame-rate dependent (the check of :class:`Adaptation` at 30 fps,
    where 1 - 2^(-4.56 / 30) = 0.0999)."""
    lag = max(int(round(delay * fps)), 0)
    out: list[float] = []
    for i, c in enumerate(targets):
        if i == 0:
            out.append(float(c))
            continue
        prev = out[-1]
        base = out[max(i - lag, 0)]
        out.append(prev + ratio * ((float(c) + base) / 2.0 - prev))
    return out
