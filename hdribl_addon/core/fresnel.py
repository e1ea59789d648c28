"""Fresnel reflectance of a smooth dielectric interface, and GLSL-style reflect / refract.

fp64, vectorised (every argument broadcasts), the reference for the GPU shaders' Fresnel.
``cos_i`` is always the cosine of the angle between the incident ray (reversed) and the normal
on the side the light comes from, i.e. in [0, 1]; values outside are clipped. ``n1`` is the
index of refraction of the medium the light travels in, ``n2`` the one beyond the interface.

Sources
-------
- Schlick, C. (1994). "An Inexpensive BRDF Model for Physically-based Rendering."
  Computer Graphics Forum 13(3), 233-246, eq. (24):
      F(theta) = F0 + (1 - F0) (1 - cos theta)^5,   F0 = ((n1 - n2) / (n1 + n2))^2.
  Inside the denser medium (n1 > n2) the approximation must be evaluated with the
  transmitted angle (cos theta_t), which is symmetric under swapping the media, and total
  internal reflection (TIR) happens when (n1/n2)^2 (1 - cos^2 theta_i) > 1, where F = 1.
- Exact unpolarised Fresnel equations: Hecht, "Optics" (4th ed., 2002), sec. 4.6.2, eqs.
  (4.42)-(4.43); Pharr, Jakob & Humphreys, "Physically Based Rendering" (3rd ed.), sec. 8.2.1,
  ``FrDielectric``:
      r_par  = (n2 cos_i - n1 cos_t) / (n2 cos_i + n1 cos_t)
      r_perp = (n1 cos_i - n2 cos_t) / (n1 cos_i + n2 cos_t)
      R = (r_par^2 + r_perp^2) / 2,   cos_t = sqrt(1 - (n1/n2)^2 (1 - cos_i^2)).
  Energy: T = 1 - R for the power (not the amplitude) transmittance.
- GLSL 4.50 specification, sec. 8.5 (Geometric Functions): ``reflect`` and ``refract``.

Numbers (n = 1.5, from air): F(0) = 0.04 for both models; max |Schlick - exact| = 0.036 at
cos theta ~ 0.09 (docs/references.md: Schlick), checked in tests/test_fresnel.py.
"""
from __future__ import annotations

import numpy as np


def f0_from_ior(ior):
    """Normal-incidence reflectance against vacuum/air: F0 = ((ior - 1) / (ior + 1))^2."""
    ior = np.asarray(ior, dtype=np.float64)
    return ((ior - 1.0) / (ior + 1.0)) ** 2


def _cos_transmitted(cos_i, n1, n2):
    """(cos_t, tir) by Snell's law: sin^2 t = (n1/n2)^2 (1 - cos_i^2); TIR where sin^2 t > 1."""
    sin2_t = (n1 / n2) ** 2 * np.maximum(0.0, 1.0 - cos_i * cos_i)
    tir = sin2_t > 1.0
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin2_t))
    return cos_t, tir


def _prepare(cos_i, n1, n2):
    cos_i = np.clip(np.asarray(cos_i, dtype=np.float64), 0.0, 1.0)
    n1 = np.asarray(n1, dtype=np.float64)
    n2 = np.asarray(n2, dtype=np.float64)
    cos_i, n1, n2 = np.broadcast_arrays(cos_i, n1, n2)
    return cos_i, n1, n2


def schlick(cos_i, n1, n2):
    """Schlick's approximation F = F0 + (1 - F0)(1 - c)^5 (Schlick 1994, eq. 24).

    c = cos_i when n1 <= n2; c = cos_t (transmitted angle) when n1 > n2, and F = 1 under total
    internal reflection. F0 = ((n1 - n2) / (n1 + n2))^2.
    """
    cos_i, n1, n2 = _prepare(cos_i, n1, n2)
    f0 = ((n1 - n2) / (n1 + n2)) ** 2
    cos_t, tir = _cos_transmitted(cos_i, n1, n2)
    c = np.where(n1 > n2, cos_t, cos_i)
    f = f0 + (1.0 - f0) * (1.0 - c) ** 5
    return np.where(tir, 1.0, f)[()]


def dielectric_exact(cos_i, n1, n2):
    """Unpolarised Fresnel reflectance R = (r_par^2 + r_perp^2) / 2 (Hecht 4.42-4.43; PBRT
    ``FrDielectric``); 1 under total internal reflection, 0 when n1 == n2 (no interface).
    """
    cos_i, n1, n2 = _prepare(cos_i, n1, n2)
    cos_t, tir = _cos_transmitted(cos_i, n1, n2)
    with np.errstate(invalid="ignore", divide="ignore"):
        r_par = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t)
        r_perp = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)
        r = 0.5 * (r_par * r_par + r_perp * r_perp)
    # The only 0/0 left is grazing incidence with cos_i = cos_t = 0, i.e. n1 == n2 at
    # cos_i = 0 (limit 0, no interface) or the exact critical angle (limit 1).
    r = np.where(np.isfinite(r), r, np.where(n1 == n2, 0.0, 1.0))
    r = np.where(n1 == n2, 0.0, r)
    return np.where(tir, 1.0, r)[()]


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def reflect(i, n):
    """GLSL ``reflect(I, N) = I - 2 dot(N, I) N`` for vectors (..., 3); N must be unit length."""
    i = np.asarray(i, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    return i - 2.0 * _dot(n, i) * n


def refract(i, n, eta):
    """GLSL ``refract(I, N, eta)`` for unit I, N (..., 3) and eta = n1 / n2 (broadcasts).

    k = 1 - eta^2 (1 - dot(N, I)^2); k < 0 (total internal reflection) gives the zero vector,
    else eta I - (eta dot(N, I) + sqrt(k)) N. As in GLSL, N faces the incident side
    (dot(N, I) <= 0).
    """
    i = np.asarray(i, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    if eta.ndim:
        eta = eta[..., None]
    d = _dot(n, i)
    k = 1.0 - eta * eta * (1.0 - d * d)
    t = eta * i - (eta * d + np.sqrt(np.maximum(k, 0.0))) * n
    return np.where(k < 0.0, 0.0, t)
