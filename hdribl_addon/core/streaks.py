"""Light streaks / star glare (Kawase 2003, "Frame Buffer Postprocessing Effects in
DOUBLE-S.T.E.A.L (Wreckless)", GDC): fp64 reference of gpu/post_streaks.py.

* Source: the frame's 4x4 block means, then their bright-pass (core/bloom.py bright_pass,
  threshold T = streak_threshold * Lw, soft knee KNEE * T): the streaks run at 1/4 resolution,
  as Kawase's did, and in his order (downscale, then bright-pass); 1/8 with streak_resolution
  AUTO when the rays would cost more than the budget (DOWNSCALES, AUTO_QUARTER_BUDGET). Sizes that are not a multiple of
  the reduction clamp to the edge (ceil(n / ds) texels).
* One ray in direction d (unit vector at angle theta, in texels of the level, y up):
  P passes, pass p = 0..P-1 with step b^p (b = SAMPLES = 4 samples per pass):
      out_p(x) = sum_{s=0}^{b-1} w_{p,s} in_p(x - s b^p d),   w_{p,s} ~ a^(b^p s)
  (Kawase's weights a^(b^pass * s), a = streak_attenuation), sampled bilinearly with
  clamp-to-edge. Because the offsets s b^p of the P passes are the base-b digits of
  k = 0..b^P - 1, the P passes together are exactly the 1-D kernel a^k, k = 0..b^P - 1 along
  the ray (tests/test_streaks.py checks this against the closed form): a streak b^P texels
  long (64 at P = 3: 256 full-resolution pixels at 1/4, 512 at 1/8) that decays
  exponentially from the source.
  The light spreads *towards* +d: the ray points away from the highlight at angle theta.
* Each pass's weights are normalised to sum 1, so a ray keeps the energy of its source (up to
  what leaves the frame); the streak image is the mean of the rays, so it carries the source's
  energy once, times streak_intensity: the bookkeeping reported as PostStats.streak_energy.
* Colour shift: in the last pass (the streak's far segments) sample s is tinted with
  mix(1, TINTS[s], streak_color_shift) and the weights are normalised per channel (energy is
  kept in each channel): white at the highlight, warm, then purple and blue along the streak,
  the colour fringes of Kawase's star filters.
* Presets (streak_type) after Kawase's glare types: rays and base angle (degrees); the user's
  streak_rotation is added. CUSTOM uses streak_rays.
* The final pass adds intensity * bilinear(streaks) at each full-resolution pixel centre
  (core/bloom.py upsample_bilinear with k = log2(ds)).
"""
from __future__ import annotations

import math

import numpy as np

from . import bloom as core_bloom
from .luminance import REC709

SAMPLES = 4  # b: samples per pass (Kawase: 4); the step of pass p is b^p texels
# the streak level is 1/downscale of the frame: 4 (Kawase's) or 8. streak_resolution AUTO takes
# 1/4 while the rays' cost stays within AUTO_QUARTER_BUDGET, else 1/8, so every type costs less
# than the bloom chain on llvmpipe (bench.py effects_vs_bloom, 1080p, in one run: STAR at 1/4
# 1.4-1.5x the bloom, CROSS (4 diagonal rays) at 1/4 0.8-1.1x). A ray along x or y costs 1 (plain
# fetches), any other ray FILTERED_COST (llvmpipe's filtered fetch costs ~3 plain ones, README).
DOWNSCALES = {"QUARTER": 4, "EIGHTH": 8}
FILTERED_COST = 3
AUTO_QUARTER_BUDGET = 6  # two oblique rays, or up to six along the axes
KNEE = 0.5  # soft knee half-width as a fraction of the threshold (as the bloom's default)
# per-sample tints of the last pass (the far segments of the streak), at colour shift 1
TINTS = ((1.0, 1.0, 1.0), (1.0, 0.6, 0.35), (0.7, 0.4, 1.0), (0.35, 0.6, 1.0))
# streak_type -> (rays, base angle in degrees); CUSTOM: (streak_rays, 0)
PRESETS = {
    "CROSS": (4, 45.0),  # the cross-screen filter: two diagonal lines
    "SNOW_CROSS": (6, 90.0),  # a six-pointed snowflake with one vertical line
    "STAR": (8, 0.0),  # Kawase's "sunny cross": horizontal, vertical and diagonals
    "VERTICAL_SLITS": (2, 90.0),  # a vertical slit aperture: one line up and down
}


def rays(settings) -> list[float]:
    """Ray angles in radians (y up, counter-clockwise from +x) of ``settings``."""
    n, base = PRESETS.get(settings.streak_type, (int(settings.streak_rays), 0.0))
    n = min(max(int(n), 1), 16)
    rot = float(settings.streak_rotation)
    rot = math.remainder(rot, 2.0 * math.pi) if math.isfinite(rot) else 0.0
    return [math.radians(base) + rot + 2.0 * math.pi * r / n for r in range(n)]


def pass_weights(p: int, attenuation: float, color_shift: float = 0.0) -> np.ndarray:
    """(SAMPLES, 3) weights of pass ``p``: a^(b^p s), tinted when ``color_shift`` > 0 (the
    caller passes it for the last pass only), normalised per channel to sum 1."""
    a = min(max(float(attenuation), 0.0), 1.0)
    w = np.array([a ** (SAMPLES ** p * s) for s in range(SAMPLES)], np.float64)
    t = 1.0 + (np.asarray(TINTS, np.float64) - 1.0) * min(max(float(color_shift), 0.0), 1.0)
    w = w[:, None] * t
    return w / w.sum(axis=0, keepdims=True)


def along_axis(theta: float) -> bool:
    """True for a ray along +-x or +-y: its steps 4^p (cos, sin) are whole texels, so its
    bilinear samples sit on texel centres (the GPU's plain-fetch path, TEXEL_STEP)."""
    c, s = math.cos(theta), math.sin(theta)
    return all(abs(v - round(v)) < 1e-6 for v in (c, s))


def ray_cost(settings) -> int:
    return sum(1 if along_axis(t) else FILTERED_COST for t in rays(settings))


def downscale(settings) -> int:
    """4 or 8: the streak level's reduction (streak_resolution; AUTO by the rays' cost)."""
    if settings.streak_resolution in DOWNSCALES:
        return DOWNSCALES[settings.streak_resolution]
    return 4 if ray_cost(settings) <= AUTO_QUARTER_BUDGET else 8


def level_size(width: int, height: int, ds: int = 4) -> tuple[int, int]:
    return -(-int(width) // ds), -(-int(height) // ds)


def prefilter(hdr, threshold: float, ds: int = 4) -> np.ndarray:
    """The ds x ds block mean (edge-clamped) of the frame, then the bright-pass (soft knee
    KNEE * threshold) of that mean: rthdribl's order (downscale 4x4, then bright-pass), one
    bright-pass per texel of the 1/4 level. Non-finite texels make their block's mean NaN or
    +-Inf, which the bright-pass's sanitize turns into 0 or 1e30 (as on the GPU)."""
    img = np.asarray(hdr, np.float64)[..., :3]
    h, w = img.shape[:2]
    lw, lh = level_size(w, h, ds)
    out = np.zeros((lh, lw, 3))
    with np.errstate(invalid="ignore", over="ignore"):
        for dy in range(ds):
            yi = np.minimum(np.arange(lh) * ds + dy, h - 1)
            for dx in range(ds):
                xi = np.minimum(np.arange(lw) * ds + dx, w - 1)
                out += img[yi][:, xi]
    return core_bloom.bright_pass(out / ds ** 2, threshold, KNEE)


def sample_bilinear(img, dx: float, dy: float) -> np.ndarray:
    """``img`` sampled bilinearly (clamp to edge) at every texel centre shifted by (dx, dy)
    texels: what texture(src, (gl_FragCoord.xy + (dx, dy)) / size) returns."""
    h, w = img.shape[:2]

    def axis(n, d):
        p = np.arange(n) + d  # (centre + d) - 0.5 in texel-index space
        i0 = np.floor(p).astype(np.int64)
        f = p - i0
        return np.clip(i0, 0, n - 1), np.clip(i0 + 1, 0, n - 1), f

    y0, y1, fy = axis(h, dy)
    x0, x1, fx = axis(w, dx)
    fx, fy = fx[None, :, None], fy[:, None, None]
    top = img[y0][:, x0] * (1 - fx) + img[y0][:, x1] * fx
    bot = img[y1][:, x0] * (1 - fx) + img[y1][:, x1] * fx
    return top * (1 - fy) + bot * fy


def ray(src, theta: float, passes: int, attenuation: float, color_shift: float) -> np.ndarray:
    """One ray: ``passes`` directional passes of ``src`` (the streak level)."""
    cur = np.asarray(src, np.float64)
    d = (math.cos(theta), math.sin(theta))
    for p in range(passes):
        w = pass_weights(p, attenuation, color_shift if p == passes - 1 else 0.0)
        step = float(SAMPLES ** p)
        out = np.zeros_like(cur)
        for s in range(SAMPLES):
            out += w[s] * sample_bilinear(cur, -s * step * d[0], -s * step * d[1])
        cur = out
    return cur


def streak_level(src, settings) -> np.ndarray:
    """Mean of the rays at the level's resolution (before intensity)."""
    angles = rays(settings)
    passes = int(settings.streak_passes)
    acc = np.zeros_like(np.asarray(src, np.float64))
    for theta in angles:
        acc += ray(src, theta, passes, settings.streak_attenuation, settings.streak_color_shift) / len(angles)
    return acc


def energy(level) -> float:
    """Mean luminance of a level (what PostStats.streak_energy reports, times intensity)."""
    return float((np.asarray(level, np.float64)[..., :3] @ np.asarray(REC709)).mean())


def streaks_reference(hdr, lw_ref: float, settings, return_level: bool = False):
    """fp64 streak image (h, w, 3), already times streak_intensity, of an HDR frame."""
    hdr = np.asarray(hdr)
    h, w = hdr.shape[:2]
    ds = downscale(settings)
    level = streak_level(prefilter(hdr, settings.streak_threshold * lw_ref, ds), settings)
    out = float(settings.streak_intensity) * core_bloom.upsample_bilinear(level, ds.bit_length() - 1, w, h)
    return (out, level) if return_level else out
