"""Order-2 (9-coefficient) spherical harmonics irradiance (Ramamoorthi & Hanrahan 2001), fp64.

Real SH basis in R&H's order [L00, L1-1, L10, L11, L2-2, L2-1, L20, L21, L22] for a unit
direction (x, y, z) (Blender's Z-up world: z is the pole of the zonal terms):

    Y00 = 0.282095
    Y1-1 = 0.488603 y      Y10 = 0.488603 z      Y11 = 0.488603 x
    Y2-2 = 1.092548 xy     Y2-1 = 1.092548 yz    Y21 = 1.092548 xz
    Y20 = 0.315392 (3 z^2 - 1)                   Y22 = 0.546274 (x^2 - y^2)

Radiance coefficients ``L_lm = ∫ L(ω) Y_lm(ω) dω`` (projection with exact texel solid angles,
so a constant L = 1 gives L00 = 4π · 0.282095 = 2√π ≈ 3.5449). Irradiance is the convolution
with the clamped cosine, whose zonal coefficients are Â0 = π, Â1 = 2π/3, Â2 = π/4 (R&H eq. 8):
``E(n) = Σ Â_l L_lm Y_lm(n)`` — for L = 1 exactly π for every normal (white furnace). The same
polynomial in R&H's matrix form (eq. 13) uses c1 = 0.429043, c2 = 0.511664, c3 = 0.743125,
c4 = 0.886227, c5 = 0.247708, where c5 multiplies L20 (:func:`irradiance_rh`, a cross-check).

Ringing: a bright light gives a negative lobe (a single directional light: 1.0625 of the exact
peak towards it, 0.094 at the horizon, minimum -0.040). :func:`deringing_window` does what
Filament's ``CubemapSH::windowSH`` does: a sinc^4 window per band, its cutoff found by
bisection until the reconstruction is non-negative; the smallest cutoff of the three channels
is used for all three so colours do not shift.
"""
from __future__ import annotations

import numpy as np

from . import cubemap

# Basis normalisations, exact: 1/(2√π), √(3/4π), √(15/π)/2, √(5/π)/4, √(15/π)/4.
K0, K1, K2, K20, K22 = (0.5 / np.sqrt(np.pi), np.sqrt(3.0 / (4.0 * np.pi)), 0.5 * np.sqrt(15.0 / np.pi),
                        0.25 * np.sqrt(5.0 / np.pi), 0.25 * np.sqrt(15.0 / np.pi))
AHAT = np.array([np.pi, 2.0 * np.pi / 3.0, 2.0 * np.pi / 3.0, 2.0 * np.pi / 3.0] + [np.pi / 4.0] * 5)
BAND = np.array([0, 1, 1, 1, 2, 2, 2, 2, 2])
C1, C2, C3, C4, C5 = 0.429043, 0.511664, 0.743125, 0.886227, 0.247708


def basis(d: np.ndarray) -> np.ndarray:
    """The 9 real SH basis functions at unit directions d (..., 3) -> (..., 9)."""
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            np.full_like(x, K0),
            K1 * y,
            K1 * z,
            K1 * x,
            K2 * x * y,
            K2 * y * z,
            K20 * (3.0 * z * z - 1.0),
            K2 * x * z,
            K22 * (x * x - y * y),
        ],
        axis=-1,
    )


def project_equirect(img: np.ndarray) -> np.ndarray:
    """Radiance SH coefficients (9, c) of a latitude-longitude image (h, w, c), integrated
    exactly for box texels (each texel's radiance constant over its cell), so a constant
    image of any size, even 1 x 1, gives exactly L00 = 2√π and 0 elsewhere.

    With μ = cos θ, dω = dμ dφ and x = sin θ cos φ, y = sin θ sin φ, z = μ, every Y_lm is
    f(μ) g(φ) with g one of 1, cos φ, sin φ, cos 2φ, sin 2φ: each column is summed against
    the rows' exact ∫ f dμ (antiderivatives below), then weighted by the column average of g.
    """
    img = np.asarray(img)
    if img.dtype not in (np.float32, np.float64):
        img = img.astype(np.float64)
    h, w, c = img.shape
    # columns: φ = (0.5 - u) 2π (cubemap.equirect_uv_to_dir); column c spans u in [c, c+1]/w
    pa = (0.5 - np.arange(w) / w) * 2.0 * np.pi
    pb = (0.5 - (np.arange(w) + 1) / w) * 2.0 * np.pi
    dp = pa - pb
    g = np.stack(
        [
            np.ones(w),
            (np.sin(pa) - np.sin(pb)) / dp,
            (np.cos(pb) - np.cos(pa)) / dp,
            (np.sin(2 * pa) - np.sin(2 * pb)) / (2 * dp),
            (np.cos(2 * pb) - np.cos(2 * pa)) / (2 * dp),
        ],
        -1,
    )  # (w, 5): mean of each g over the column
    # rows: row r spans θ in [r, r+1] π / h, μ from cos θ1 up to cos θ0
    mu0 = np.cos(np.arange(h) * np.pi / h)
    mu1 = np.cos((np.arange(h) + 1) * np.pi / h)
    sq = lambda m: np.sqrt(np.maximum(1.0 - m * m, 0.0))  # noqa: E731  sin θ
    antider = {
        "1": lambda m: m,
        "st": lambda m: 0.5 * (m * sq(m) + np.arcsin(np.clip(m, -1.0, 1.0))),  # ∫ sqrt(1-μ²)
        "ct": lambda m: 0.5 * m * m,
        "stct": lambda m: -((1.0 - m * m) ** 1.5) / 3.0,  # ∫ μ sqrt(1-μ²)
        "st2": lambda m: m - m ** 3 / 3.0,  # ∫ (1-μ²)
        "p2": lambda m: m ** 3 - m,  # ∫ (3μ² - 1)
    }
    kinds = list(antider)
    f = np.stack([F(mu0) - F(mu1) for F in antider.values()])  # (6, h): ∫ f dμ per row
    # The sum over rows first, as one matrix product per strip of rows (float64, a strip at a
    # time: a float32 image is never copied whole), then over columns against g.
    a = np.zeros((len(kinds), w * c))
    flat = img.reshape(h, w * c)
    for y0, y1 in _row_strips(h, w, c):
        a += f[:, y0:y1] @ flat[y0:y1].astype(np.float64)
    b = np.einsum("kwc,wj->kjc", a.reshape(len(kinds), w, c), g) * (2.0 * np.pi / w)  # (6, 5, c)
    r = lambda k, col: b[kinds.index(k), col]  # noqa: E731
    return np.stack(
        [
            K0 * r("1", 0),
            K1 * r("st", 2),
            K1 * r("ct", 0),
            K1 * r("st", 1),
            K2 * 0.5 * r("st2", 4),  # xy = sin^2 θ sin 2φ / 2
            K2 * r("stct", 2),
            K20 * r("p2", 0),
            K2 * r("stct", 1),
            K22 * r("st2", 3),  # x^2 - y^2 = sin^2 θ cos 2φ
        ]
    )


def _row_strips(h: int, w: int, c: int):
    """Row ranges of about 2 MB of float64 each (see core/irradiance.py reduce_latlong)."""
    k = max(1, (1 << 18) // max(w * c, 1))
    return ((y, min(y + k, h)) for y in range(0, h, k))


def project_equirect_direct(img: np.ndarray) -> np.ndarray:
    """Texel-centre quadrature of the projection (slow; the test's cross-check: it agrees
    with :func:`project_equirect` to O(texel²))."""
    img = np.asarray(img, dtype=np.float64)
    h, w = img.shape[:2]
    y = basis(cubemap.equirect_texel_dirs(h, w)) * cubemap.equirect_solid_angles(h, w)[:, :, None]
    return np.einsum("hwk,hwc->kc", y, img)


def irradiance_coeffs(L: np.ndarray, window: np.ndarray | None = None) -> np.ndarray:
    """Â_l (times the window, if any) · L_lm: what the shader evaluates against the basis."""
    k = AHAT[:, None] * np.asarray(L, dtype=np.float64)
    if window is not None:
        k = k * np.asarray(window, dtype=np.float64)[BAND][:, None]
    return k


def irradiance(L: np.ndarray, n: np.ndarray, window: np.ndarray | None = None) -> np.ndarray:
    """Irradiance E(n) (..., 3) from radiance SH coefficients L (9, 3)."""
    return basis(n) @ irradiance_coeffs(L, window)


def irradiance_rh(L: np.ndarray, n: np.ndarray) -> np.ndarray:
    """R&H 2001 eq. 13 (the c1..c5 form); equals :func:`irradiance` without a window."""
    L = np.asarray(L, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    x, y, z = (n[..., i:i + 1] for i in range(3))
    return (C1 * L[8] * (x * x - y * y) + C3 * L[6] * z * z + C4 * L[0] - C5 * L[6]
            + 2.0 * C1 * (L[4] * x * y + L[7] * x * z + L[5] * y * z)
            + 2.0 * C2 * (L[3] * x + L[1] * y + L[2] * z))


def sinc4_window(cutoff: float) -> np.ndarray:
    """Filament's window per band l = 0, 1, 2: (sin(π l / w) / (π l / w))^4, 0 for l >= w."""
    out = np.ones(3)
    for l in (1, 2):
        if l >= cutoff:
            out[l] = 0.0
        else:
            x = np.pi * l / cutoff
            out[l] = (np.sin(x) / x) ** 4
    return out


def _check_dirs() -> np.ndarray:
    """Directions where the reconstruction's minimum is searched: a 24x24-per-face cube."""
    global _CHECK
    if _CHECK is None:
        _CHECK = cubemap.cube_texel_dirs(24).reshape(-1, 3)
    return _CHECK


_CHECK = None


def deringing_window(L: np.ndarray, iterations: int = 16) -> tuple[np.ndarray, float]:
    """(window per band, cutoff): window = 1, cutoff = inf if the unwindowed irradiance is
    already >= 0 everywhere; else the largest sinc^4 cutoff in [3, 13] found by bisection
    (Filament: start at 4 · bands + 1) whose reconstruction is >= 0 in every channel."""
    y = basis(_check_dirs())

    def min_e(window):
        return (y @ irradiance_coeffs(L, window)).min(axis=0)  # per channel

    if np.all(min_e(None) >= 0.0):
        return np.ones(3), float("inf")
    cutoff = 13.0
    for c in range(np.asarray(L).shape[1]):
        lo, hi = 3.0, 13.0
        for _ in range(iterations):
            if lo + 0.01 >= hi:
                break
            mid = 0.5 * (lo + hi)
            if min_e(sinc4_window(mid))[c] < 0.0:
                hi = mid
            else:
                lo = mid
        cutoff = min(cutoff, lo)
    return sinc4_window(cutoff), cutoff


def rotation_z(angle: float) -> np.ndarray:
    """(9, 9) matrix M with basis(Rz(angle) d) = basis(d) @ M for every d (exact: each band
    is closed under rotation; solved by least squares on 64 directions). A probe rotated as
    the cube is (lookup = Rz(angle) d) has coefficients ``M @ L``."""
    d = np.random.default_rng(3).normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    m, *_ = np.linalg.lstsq(basis(d), basis(cubemap.rotate_z(d, angle)), rcond=None)
    return m
