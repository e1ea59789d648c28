"""A fitted two-lookup model of the rough GGX lobe for the GLOSSY BRDF (GLOSSY_FIT), fp64: the
fit, its table and the fp64 twin of shaders/material/ggx_fit.glsl.

Why. The split sum (core/ggx.py) reads the prefiltered radiance once, along r with the n = v = r
lobe. A rough surface seen at an angle has another lobe: it is stretched in the plane of
incidence, cut by the horizon and bent from r towards n. Against the exact GGX integral over the
probe (ggx.specular_reference) the split sum's per-pixel median error on the GLOSSY Cycles test's
metal spheres is 11.0 / 10.3 % at roughness 0.45 / 0.6 (tools/measure_glossy_fit.py); the
dominant-direction lookup and filtered importance sampling do not fix it (docs/references.md).

Model (in the spirit of Iwanicki & Pesce, "Approximate models for physically based rendering",
SIGGRAPH 2015 course: keep the prefiltered lookups, fit where and how wide they read). The
normalised lobe average of the radiance is approximated by two lookups of the prefiltered cube
P(d, ρ) (ggx.glsl ggx_prefiltered) in the plane of incidence:

    L̄(v, n) ≈ w P(d(t1), ρ + Δ1) + (1 − w) P(d(t2), ρ + Δ2)
    d(t) = r rotated towards n by t times the angle between r and n (t = 0: r, t = 1: n)

times the DFG albedo as before (Fresnel and multiple scattering stay in the table). Lookup 1 is
the rougher one (Δ1 >= Δ2): fitted, it is a wide lobe bent towards n that carries the lobe's
tail, lookup 2 a narrower one near r that carries its peak. The five parameters (Δ1, Δ2, t1, t2,
w) are tabulated per (roughness, n·v) in :data:`FIT_TABLE` and read bilinearly.

Fit (tools/fit_glossy.py, which prints FIT_TABLE). For each cell, random surface frames
(uniform normals, views at the cell's n·v in a random azimuth) on a set of probes; the target
is the exact normalised lobe average (:func:`lobe_average`: Σ L D G2 dω / Σ D G2 dω over the
probe's texels with n·l > 0); the candidates read P from the GPU prefilter's own fp64 twin
(ggx.prefilter at a 0.05 roughness grid). A grid search minimises the mean relative error; among
the near-best candidates the one closest to the neighbouring cell's parameters is kept, so
the table interpolates smoothly. The table is fitted on forest, interior, studio and sunset
(Blender's bundled HDRIs) only: the Cycles test's rough metals (courtyard, city) are held out.
At and below FIT_ROUGHNESS[0] (0.1) the table is the split sum itself (Δ = t = 0; uses_fit then
keeps the one-lookup variant). Issue 13 fitted the rows 0.4 ... 1.0 upwards from an identity row
at 0.3; issue 27 fitted the 0.3 and 0.2 rows downwards from the 0.4 one (FIT_LOW) and moved the
identity to 0.1: at 0.2-0.3 the split sum is right where the lobe is n = v = r-like and wrong at
grazing angles under a low bright source (courtyard's sphere to the rim at 0.3: 12.7 % median,
p90 57 % against the exact integral; with the row 5.7 % / 15 %, tests/test_glossy_grazing.py).
The 0.2 row costs forest's metal at 0.2 in fp64 (2.7 -> 4.8 % median against the exact
integral, on the inner disc) but not against Cycles (4.20 -> 4.22 %, p90 18 -> 15 %, ratio
0.996 -> 1.020), and takes courtyard's 0.2 metal from 9.8 to 5.0 % (rim, Cycles). The default
arguments of tools/fit_glossy.py reproduce FIT_TABLE.

Measured (fp64 against the exact integral, the GPU levels' twin, ~450 sphere pixels; courtyard
and city held out): metal 0.45 / 0.6 median 4.2 / 4.6 % (split sum 11.0 / 10.3 %); on the GPU
against Cycles 4.7 / 3.9 % (tests/test_glossy_cycles.py). README has the sweep over every probe.
"""
from __future__ import annotations

import numpy as np

from . import ggx

# Rows: roughness (Blender's); columns: n·v at the bin centres (j + 0.5) / FIT_NV.
FIT_ROUGHNESS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
FIT_NV = 8
# Rows fitted downwards (tools/fit_glossy.py --low-rows), each cell kept close to the row above:
# FIT_ROUGHNESS[1:FIT_LOW + 1] (0.2 and 0.3, the grazing-angle rows of issue 27); the rows above
# them were fitted upwards from an identity row at FIT_ROUGHNESS[FIT_LOW] (issue 13's rows).
FIT_LOW = 2
# The search grid of tools/fit_glossy.py (roughness offsets come from a 0.05 grid).
FIT_T = tuple(np.round(np.arange(-0.2, 1.2001, 0.1), 3))
FIT_W = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
FIT_SPAN = 0.25  # |Δ| <= FIT_SPAN
IDENTITY = (0.0, 0.0, 0.0, 0.0, 0.5)

# (Δ1, Δ2, t1, t2, w) per (FIT_ROUGHNESS row, n·v bin): tools/fit_glossy.py's output.
FIT_TABLE = (  # fitted on forest, interior, studio, sunset; 96 frames per probe and cell
    (  # roughness 0.1 (the split sum: below it GLOSSY reads one lookup, uses_fit)
        (0.00, 0.00, 0.00, 0.00, 0.50), (0.00, 0.00, 0.00, 0.00, 0.50),
        (0.00, 0.00, 0.00, 0.00, 0.50), (0.00, 0.00, 0.00, 0.00, 0.50),
        (0.00, 0.00, 0.00, 0.00, 0.50), (0.00, 0.00, 0.00, 0.00, 0.50),
        (0.00, 0.00, 0.00, 0.00, 0.50), (0.00, 0.00, 0.00, 0.00, 0.50),
    ),
    (  # roughness 0.2 (issue 27: fitted downwards from the 0.3 row)
        (0.05, -0.15, 0.20, 0.00, 0.20), (0.00, -0.15, 0.20, 0.00, 0.10),
        (0.00, -0.10, 0.20, 0.00, 0.10), (0.05, -0.10, 0.20, 0.00, 0.10),
        (-0.05, -0.05, 0.20, 0.00, 0.10), (0.05, -0.05, 0.20, 0.00, 0.10),
        (0.00, -0.05, 0.00, 0.00, 0.40), (0.05, -0.05, 0.00, 0.00, 0.30),
    ),
    (  # roughness 0.3 (issue 27: fitted downwards from the 0.4 row)
        (0.20, -0.20, 0.50, 0.10, 0.20), (0.00, -0.20, 0.30, 0.00, 0.30),
        (-0.05, -0.15, 0.30, 0.00, 0.30), (0.00, -0.15, 0.20, 0.00, 0.30),
        (0.00, -0.10, 0.30, 0.00, 0.20), (0.00, -0.05, 0.40, 0.00, 0.10),
        (0.00, -0.05, 0.20, -0.10, 0.40), (0.00, -0.05, 0.10, -0.20, 0.70),
    ),
    (  # roughness 0.4
        (0.15, -0.20, 0.70, 0.20, 0.30), (0.05, -0.20, 0.50, 0.10, 0.30),
        (0.05, -0.20, 0.40, 0.10, 0.30), (0.00, -0.15, 0.40, 0.00, 0.30),
        (0.00, -0.15, 0.30, 0.00, 0.40), (0.00, -0.10, 0.30, -0.10, 0.40),
        (0.00, -0.05, 0.40, -0.10, 0.30), (0.00, -0.05, 0.20, -0.20, 0.60),
    ),
    (  # roughness 0.5
        (0.20, -0.20, 1.00, 0.30, 0.30), (0.10, -0.25, 0.70, 0.20, 0.40),
        (0.05, -0.20, 0.70, 0.20, 0.30), (0.05, -0.20, 0.60, 0.10, 0.30),
        (0.05, -0.20, 0.50, 0.00, 0.40), (0.05, -0.15, 0.50, 0.00, 0.40),
        (0.05, -0.10, 0.50, -0.10, 0.40), (0.05, -0.05, 0.40, -0.10, 0.40),
    ),
    (  # roughness 0.6
        (0.15, -0.20, 1.00, 0.40, 0.40), (0.10, -0.25, 0.90, 0.30, 0.40),
        (0.10, -0.20, 1.00, 0.30, 0.30), (0.05, -0.20, 0.80, 0.20, 0.40),
        (0.05, -0.20, 0.80, 0.10, 0.40), (0.05, -0.15, 0.90, 0.10, 0.30),
        (0.05, -0.10, 0.90, 0.00, 0.30), (0.10, -0.05, 0.80, 0.00, 0.30),
    ),
    (  # roughness 0.7
        (0.15, -0.25, 1.10, 0.40, 0.50), (0.15, -0.25, 1.00, 0.40, 0.50),
        (0.05, -0.25, 1.00, 0.30, 0.50), (0.10, -0.25, 0.90, 0.30, 0.50),
        (0.05, -0.20, 0.90, 0.20, 0.50), (0.05, -0.20, 0.90, 0.10, 0.50),
        (0.05, -0.15, 0.90, 0.00, 0.50), (0.10, -0.10, 1.00, 0.10, 0.40),
    ),
    (  # roughness 0.8
        (0.15, -0.25, 1.00, 0.40, 0.70), (0.15, -0.25, 1.00, 0.50, 0.60),
        (0.10, -0.25, 1.00, 0.40, 0.60), (0.10, -0.25, 1.00, 0.40, 0.60),
        (0.05, -0.25, 1.00, 0.30, 0.60), (0.05, -0.25, 0.90, 0.20, 0.70),
        (0.05, -0.20, 0.90, 0.10, 0.70), (0.10, -0.10, 1.00, 0.20, 0.50),
    ),
    (  # roughness 0.9
        (0.10, -0.25, 1.10, 0.50, 0.70), (0.10, -0.25, 1.10, 0.50, 0.70),
        (0.10, -0.20, 1.00, 0.60, 0.70), (0.05, -0.20, 1.00, 0.60, 0.70),
        (0.05, -0.20, 1.00, 0.50, 0.70), (0.05, -0.20, 1.00, 0.50, 0.70),
        (0.05, -0.20, 1.00, 0.50, 0.70), (0.05, -0.05, 1.00, 0.70, 0.40),
    ),
    (  # roughness 1.0
        (0.00, 0.00, 1.10, 0.70, 0.70), (0.00, 0.00, 1.00, 1.00, 0.70),
        (0.00, -0.05, 0.90, 1.20, 0.70), (0.00, -0.10, 1.00, 1.00, 0.60),
        (0.00, -0.05, 1.00, 1.00, 0.60), (0.00, -0.05, 1.00, 1.00, 0.60),
        (0.00, -0.10, 1.00, 1.00, 0.60), (0.00, -0.10, 1.00, 1.00, 0.40),
    ),
)


def lobe_average(img: np.ndarray, v: np.ndarray, n: np.ndarray, roughness: float) -> np.ndarray:
    """The exact normalised GGX lobe average (k, 3) of the latlong ``img`` for eye rays v (k, 3)
    (eye -> surface) at unit normals n (k, 3), fp64: Σ L(l) D(h) G2(n·v, n·l) dω / Σ D G2 dω over
    every texel with n·l > 0 (F = 1: what the DFG albedo multiplies)."""
    a = float(ggx.alpha(roughness))
    ld, sa, L = ggx._latlong_texels(img)
    v = np.asarray(v, np.float64).reshape(-1, 3)
    n = np.asarray(n, np.float64).reshape(-1, 3)
    out = np.zeros((len(v), 3))
    for i in range(0, len(v), 64):  # (64, texels) at a time
        wo, nn = -v[i:i + 64], n[i:i + 64]
        nv = np.maximum(np.sum(nn * wo, -1), 1e-4)[:, None]
        nl = nn @ ld.T
        h = ld[None] + wo[:, None]
        h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
        nh = np.clip(np.einsum("kmc,kc->km", h, nn), 0.0, 1.0)
        w = np.where(nl > 0.0, ggx.d_ggx(nh, a) * ggx.smith_g2(nv, np.maximum(nl, 1e-300), a) * sa, 0.0)
        out[i:i + 64] = (w @ L) / w.sum(-1, keepdims=True)
    return out


def random_frames(nv_range, k: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """k random (v, n): uniform unit normals, n·(−v) uniform in ``nv_range``, random azimuth."""
    n = rng.normal(size=(k, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    t, b = ggx._frame(n)
    phi = rng.uniform(0.0, 2.0 * np.pi, k)
    c = rng.uniform(nv_range[0], nv_range[1], k)
    s = np.sqrt(1.0 - c * c)
    wo = c[:, None] * n + s[:, None] * (np.cos(phi)[:, None] * t + np.sin(phi)[:, None] * b)
    return -wo, n


def toward_normal(r: np.ndarray, n: np.ndarray, t) -> np.ndarray:
    """r (k, 3) rotated towards n (k, 3) in their plane by t (scalar or (k,)) times the angle
    between them (ggx_fit.glsl glossy_fit_dir); r where r = n."""
    c = np.clip(np.sum(r * n, -1), -1.0, 1.0)
    th = np.arccos(c) * np.asarray(t, np.float64)
    u = n - c[..., None] * r
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-12)
    return np.cos(th)[..., None] * r + np.sin(th)[..., None] * u


def search(P: np.ndarray, target: np.ndarray, offsets: np.ndarray, prev=None, tol: float = 0.02):
    """One cell's grid search. P (R, T, k, 3): the candidates' lookups for the roughness
    ``offsets`` (R,) and the directions FIT_T (T,); ``target`` (k, 3). Returns (error, params)
    with params (Δ1, Δ2, t1, t2, w), Δ1 >= Δ2, of minimal mean relative error, or among those
    within ``tol`` of it the one nearest ``prev``."""
    den = target.sum(-1)
    ts = np.asarray(FIT_T)
    cand = []  # (err, params)
    for w in FIT_W:
        for i1 in range(len(offsets)):
            est = w * P[i1][None, :, None] + (1.0 - w) * P[:i1 + 1][:, None, :]  # (i2, t1, t2, k, 3)
            e = (np.abs(est - target).sum(-1) / den).mean(-1)
            for i2, j1, j2 in np.argwhere(e <= e.min() * (1.0 + tol) + 1e-12):
                cand.append((float(e[i2, j1, j2]), (float(offsets[i1]), float(offsets[i2]), float(ts[j1]), float(ts[j2]), w)))
    best = min(c[0] for c in cand)
    near = [c for c in cand if c[0] <= best * (1.0 + tol)]
    if prev is None:
        return min(near)
    scale = np.array([FIT_SPAN, FIT_SPAN, 1.0, 1.0, 0.5])
    return min(near, key=lambda c: (np.sum(((np.array(c[1]) - prev) / scale) ** 2), c[0]))


# --- the model (the fp64 twin of shaders/material/ggx_fit.glsl) -----------------------------------------

def table() -> np.ndarray:
    """FIT_TABLE as a (len(FIT_ROUGHNESS), FIT_NV, 5) fp64 array."""
    return np.asarray(FIT_TABLE, np.float64)


def params(roughness, nv) -> np.ndarray:
    """(..., 5) parameters (Δ1, Δ2, t1, t2, w) at (roughness, n·v), bilinear between the cells
    (rows FIT_ROUGHNESS, columns the n·v bin centres), clamped at the borders: below
    FIT_ROUGHNESS[0] the split sum's own lookup (IDENTITY row)."""
    tab = table()
    rows = np.asarray(FIT_ROUGHNESS)
    rough = np.clip(np.asarray(roughness, np.float64), rows[0], rows[-1])
    i = np.clip(np.searchsorted(rows, rough, side="right") - 1, 0, len(rows) - 2)
    fy = ((rough - rows[i]) / (rows[i + 1] - rows[i]))[..., None]
    x = np.clip(np.asarray(nv, np.float64) * FIT_NV - 0.5, 0.0, FIT_NV - 1.0)
    j = np.minimum(np.floor(x).astype(int), FIT_NV - 2)
    fx = (x - j)[..., None]
    row = lambda k: tab[k, j] * (1.0 - fx) + tab[k, j + 1] * fx  # noqa: E731
    return row(i) * (1.0 - fy) + row(i + 1) * fy


def uses_fit(roughness: float, textured: bool = False) -> bool:
    """Whether a GLOSSY surface reads the fitted model (GLOSSY_FIT): a roughness texture (any
    roughness may come), or a roughness above FIT_ROUGHNESS[0] (0.1), where the table starts to
    differ from the split sum (below it the model is the split sum at twice the cost)."""
    return bool(textured) or float(roughness) > FIT_ROUGHNESS[0]


def lookup_roughness(roughness: float) -> tuple[float, ...]:
    """Every roughness that the model may read at this surface roughness, over all n·v: its
    lowest and highest, the surface's own and the prefiltered levels between them (so that
    ggx.levels_for builds every level in that span)."""
    p = params(np.full(4 * FIT_NV + 1, float(roughness)), np.linspace(0.0, 1.0, 4 * FIT_NV + 1))
    r = np.clip(float(roughness) + p[:, :2], 0.0, 1.0)
    lo, hi = float(r.min()), float(r.max())
    return tuple(sorted({lo, hi, float(roughness)} | {x for x in ggx.ROUGHNESS_LEVELS if lo < x < hi}))


def glsl_defines() -> tuple:
    """The GLSL constants of shaders/material/ggx_fit.glsl: the table, its rows and its n·v bins."""
    cells = table().ravel()
    return (("GLOSSY_FIT", 1), ("GLOSSY_FIT_ROWS", len(FIT_ROUGHNESS)), ("GLOSSY_FIT_NV", FIT_NV),
            ("GLOSSY_FIT_ROUGHNESS", "float[{0}]({1})".format(len(FIT_ROUGHNESS), ", ".join(repr(float(r)) for r in FIT_ROUGHNESS))),
            ("GLOSSY_FIT_TABLE", "float[{0}]({1})".format(len(cells), ", ".join(repr(float(x)) for x in cells))))


def radiance(v, n, roughness: float, prefiltered) -> np.ndarray:
    """The model's lobe average (k, 3) for eye rays v (k, 3) (eye -> surface) at unit normals
    n (k, 3): w P(d(t1), ρ + Δ1) + (1 − w) P(d(t2), ρ + Δ2) (module docstring), with
    ``prefiltered(d, r)`` = P for directions (m, 3) and roughnesses (m,) (ggx.prefiltered_lookup)."""
    v = np.asarray(v, np.float64).reshape(-1, 3)
    n = np.asarray(n, np.float64).reshape(-1, 3)
    nv = np.clip(-np.sum(n * v, -1), 0.0, 1.0)
    rough = float(np.clip(roughness, 0.0, 1.0))
    p = params(np.full(len(v), rough), nv)
    r = v - 2.0 * np.sum(n * v, -1, keepdims=True) * n
    look = lambda k: prefiltered(toward_normal(r, n, p[:, 2 + k]), np.clip(rough + p[:, k], 0.0, 1.0))  # noqa: E731
    return p[:, 4:5] * look(0) + (1.0 - p[:, 4:5]) * look(1)


def cube_lookup(levels: dict):
    """``prefiltered(d, r)`` as ggx.glsl ggx_prefiltered reads the GPU's levels, fp64: linear in
    roughness between the two ggx.ROUGHNESS_LEVELS around each r, each level a cube (6, n, n, 3)
    of ``levels`` (level 0: the radiance cube) read by cubemap.sample_cube (seamless bilinear)."""
    from . import cubemap

    rows = np.asarray(ggx.ROUGHNESS_LEVELS)

    def lookup(d, r):
        d = np.asarray(d, np.float64).reshape(-1, 3)
        r = np.clip(np.asarray(r, np.float64).reshape(-1), 0.0, 1.0)
        k = np.clip(np.searchsorted(rows, r, side="left") - 1, 0, len(rows) - 2)
        f = ((r - rows[k]) / (rows[k + 1] - rows[k]))[:, None]
        out = np.zeros((len(d), 3))
        for j in np.unique(k):
            s = k == j
            out[s] = (1.0 - f[s]) * cubemap.sample_cube(levels[j], d[s])
            up = s & (f[:, 0] > 0.0)
            if up.any():
                out[up] += f[up] * cubemap.sample_cube(levels[j + 1], d[up])
        return out
    return lookup
