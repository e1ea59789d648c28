"""core/brdf.py (the fp64 statement of the four BRDFs) without a GPU: furnace tests, limits,
total internal reflection and energy conservation."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import brdf, fresnel


def _views(count=2000, seed=3):
    """Random unit normals n and eye rays v with -n.v in (0, 1]."""
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(count, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    v = rng.normal(size=(count, 3))
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    v = np.where((v * n).sum(-1, keepdims=True) > 0, -v, v)
    return v, n


def white(d):
    return np.ones(np.shape(d)[:-1] + (3,))


def white_irradiance(n):
    return np.full(np.shape(n)[:-1] + (3,), np.pi)  # E = π for L = 1 (white furnace)


@pytest.mark.parametrize("name", brdf.BRDFS)
@pytest.mark.parametrize("exact", [False, True])
def test_white_furnace(name, exact):
    """L = 1 everywhere and a white material: every BRDF returns exactly 1 (nothing created,
    nothing lost), from outside and, for glass, from inside."""
    v, n = _views()
    for inside in ((False, True) if name == "GLASS" else (False,)):
        out = brdf.shade(name, v, n, (1.0, 1.0, 1.0), 1.5, white, white_irradiance, inside, exact)
        # fp64: measured exactly 0 for every BRDF; 1e-12 = a few thousand ulps of rounding room,
        # nothing a wrong term could hide in (a dropped 1 - F is off by F >= 0.04)
        np.testing.assert_allclose(out, 1.0, atol=1e-12)


def test_porcelain_energy_conserving_and_limits():
    v, n = _views()
    c = np.array([0.8, 0.5, 0.2])
    out, f = brdf.porcelain(v, n, c, 1.5, white, white_irradiance)
    # between base and coat; this and the two equalities below measured exactly 0 (fp64)
    assert (out <= 1.0 + 1e-12).all() and (out >= c - 1e-12).all()
    np.testing.assert_allclose(out, (1 - f[:, None]) * c + f[:, None], atol=1e-12)
    # no interface (exact Fresnel, ior 1): the plain diffuse BRDF
    np.testing.assert_allclose(brdf.porcelain(v, n, c, 1.0, white, white_irradiance, exact=True)[0],
                               brdf.diffuse(n, c, white_irradiance), atol=1e-12)


def test_glass_total_internal_reflection_from_inside():
    n = np.array([[0.0, 0.0, 1.0]] * 3)
    # sin θi = 0.5, 1/1.5 (critical), 0.8
    s = np.array([0.5, 1.0 / 1.5 + 1e-9, 0.8])
    v = np.stack([s, np.zeros(3), -np.sqrt(1 - s * s)], -1)

    def sky(d):  # radiance depends on direction: 1 above the surface plane, 5 below
        return np.where(d[..., 2:3] > 0, 1.0, 5.0) * np.ones(3)

    out, f = brdf.glass(v, n, (1.0, 1.0, 1.0), 1.5, sky, inside=True)
    assert f[0] < 1.0 and f[1] == 1.0 and f[2] == 1.0
    np.testing.assert_allclose(out[1:], 1.0)  # only the reflection (upwards) is seen: measured exact
    # below the critical angle: Schlick with cos θt (core/fresnel.py)
    cos_t = np.sqrt(1 - (1.5 * 0.5) ** 2)
    assert f[0] == pytest.approx(0.04 + 0.96 * (1 - cos_t) ** 5)  # default rel 1e-6; measured 2e-17 abs
    assert f[0] == pytest.approx(float(fresnel.schlick(np.sqrt(1 - 0.25), 1.5, 1.0)))


def test_glass_refraction_direction_follows_snell():
    n = np.array([0.0, 0.0, 1.0])
    v = np.array([np.sin(0.6), 0.0, -np.cos(0.6)])
    seen = []
    brdf.glass(v, n, (1.0, 1.0, 1.0), 1.5, lambda d: seen.append(np.array(d)) or white(d))
    t = seen[1]  # [reflection, refraction]
    assert np.linalg.norm(t) == pytest.approx(1.0)  # default rel 1e-6; measured 0 and 5.6e-17 (Snell)
    assert np.hypot(t[0], t[1]) == pytest.approx(np.sin(0.6) / 1.5)  # Snell: sin θt = sin θi / n


def test_unknown_brdf():
    with pytest.raises(ValueError, match="unknown BRDF"):
        brdf.shade("VELVET", np.zeros(3), np.zeros(3), (1, 1, 1), 1.5, white)
