"""Tests of hdribl_addon/core/fresnel.py against closed forms and the numbers of docs/references.md."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import fresnel as F


# Tolerances: the fp64 identities below measured <= 3.7e-15 (Snell's law, sines from cross
# products) and <= 1.3e-15 elsewhere: bounds 1e-14, a few tens of ulps (were 1e-12); the
# closed forms at normal / grazing incidence measured 6.9e-18 against abs 1e-15.


def test_normal_incidence_glass():
    for fn in (F.schlick, F.dielectric_exact):
        assert fn(1.0, 1.0, 1.5) == pytest.approx(0.04, abs=1e-15)
        assert fn(1.0, 1.5, 1.0) == pytest.approx(0.04, abs=1e-15)
    assert F.f0_from_ior(1.5) == pytest.approx(0.04, abs=1e-15)
    assert F.f0_from_ior(1.0) == 0.0


def test_grazing_incidence_is_total_reflection():
    for fn in (F.schlick, F.dielectric_exact):
        assert fn(0.0, 1.0, 1.5) == pytest.approx(1.0, abs=1e-15)


def test_schlick_vs_exact_max_error_at_n_1_5():
    c = np.linspace(0.0, 1.0, 100001)
    d = np.abs(F.schlick(c, 1.0, 1.5) - F.dielectric_exact(c, 1.0, 1.5))
    k = int(np.argmax(d))
    # docs/references.md (Schlick): max abs error 0.036 at cos theta ~ 0.09 (measured 0.03569 at 0.0876).
    # the reference numbers are rounded to 2 and 1 significant digits: bounds their rounding
    # (5e-4, 5e-3), measured 3.1e-4 and 2.4e-3 off (were 0.003 and 0.01)
    assert d[k] == pytest.approx(0.036, abs=5e-4)
    assert c[k] == pytest.approx(0.09, abs=5e-3)


def test_total_internal_reflection():
    n1, n2 = 1.5, 1.0
    cos_crit = np.sqrt(1.0 - (n2 / n1) ** 2)          # sin theta_c = n2 / n1
    below = np.linspace(0.0, cos_crit - 1e-9, 1000)   # angles beyond the critical angle
    for fn in (F.schlick, F.dielectric_exact):
        np.testing.assert_array_equal(fn(below, n1, n2), 1.0)
        # Just inside the cone the reflectance is below 1 and tends to 1 at the critical angle.
        assert fn(cos_crit + 1e-3, n1, n2) < 1.0
        # 1e-12 in cos inside the cone: measured 8.8e-6 (Schlick), 1.06e-5 (exact), the sqrt
        # approach of cos theta_t; bound 4.7x (was 1e-3)
        assert fn(cos_crit + 1e-12, n1, n2) == pytest.approx(1.0, abs=5e-5)
    # Inside the medium Schlick uses cos theta_t, so it equals the outside value at the
    # refracted angle (Fresnel reciprocity holds exactly for the exact formula too).
    cos_i = np.linspace(cos_crit + 1e-6, 1.0, 257)
    cos_t = np.sqrt(1.0 - (n1 / n2) ** 2 * (1.0 - cos_i ** 2))
    np.testing.assert_allclose(F.schlick(cos_i, n1, n2), F.schlick(cos_t, n2, n1), atol=1e-14)  # measured 0
    np.testing.assert_allclose(F.dielectric_exact(cos_i, n1, n2),
                               F.dielectric_exact(cos_t, n2, n1), atol=1e-14)  # measured 1.7e-16


@pytest.mark.parametrize("n1,n2", [(1.0, 1.5), (1.5, 1.0), (1.0, 2.4), (1.33, 1.0), (1.0, 1.0)])
def test_reflectance_in_unit_interval(n1, n2):
    c = np.linspace(0.0, 1.0, 4097)
    for fn in (F.schlick, F.dielectric_exact):
        r = fn(c, n1, n2)
        assert np.isfinite(r).all()
        assert r.min() >= 0.0 and r.max() <= 1.0
    if n1 == n2:
        np.testing.assert_array_equal(F.dielectric_exact(c, n1, n2), 0.0)


def test_exact_matches_textbook_values():
    # Brewster angle: r_par = 0 at tan theta_B = n2 / n1, so R = r_perp^2 / 2.
    n1, n2 = 1.0, 1.5
    th = np.arctan(n2 / n1)
    ci, ct = np.cos(th), np.cos(np.pi / 2 - th)
    r_perp = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct)
    assert F.dielectric_exact(ci, n1, n2) == pytest.approx(0.5 * r_perp ** 2, abs=1e-15)
    # 45 degrees, n = 1.5: R = 0.0503 (standard table value, e.g. Hecht fig. 4.25).
    # computed 0.050240; the table's 4 digits round to +-5e-5: bound 1e-4 (was 2e-4)
    assert F.dielectric_exact(np.cos(np.pi / 4), 1.0, 1.5) == pytest.approx(0.0503, abs=1e-4)


def test_broadcasting_and_scalar_return():
    assert np.ndim(F.schlick(0.5, 1.0, 1.5)) == 0
    r = F.dielectric_exact(np.full((3, 4), 0.7), 1.0, np.array([1.2, 1.4, 1.6, 1.8]))
    assert r.shape == (3, 4)
    assert np.all(np.diff(r[0]) > 0)       # reflectance grows with the index contrast


def _random_unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_reflect_glsl_semantics():
    rng = np.random.default_rng(1)
    n = _random_unit(rng, 1000)
    i = _random_unit(rng, 1000)
    r = F.reflect(i, n)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(np.sum(r * n, 1), -np.sum(i * n, 1), atol=1e-14)
    np.testing.assert_allclose(F.reflect(r, n), i, atol=1e-14)
    np.testing.assert_allclose(F.reflect([0, 0, -1.0], [0, 0, 1.0]), [0, 0, 1.0])


@pytest.mark.parametrize("n1,n2", [(1.0, 1.5), (1.5, 1.0), (1.0, 1.33)])
def test_refract_snell(n1, n2):
    rng = np.random.default_rng(2)
    n = _random_unit(rng, 2000)
    i = _random_unit(rng, 2000)
    i = np.where(np.sum(i * n, 1, keepdims=True) > 0, -i, i)     # incident side: dot(N, I) < 0
    t = F.refract(i, n, n1 / n2)
    cos_i = -np.sum(i * n, 1)
    sin_i = np.sqrt(np.maximum(0.0, 1.0 - cos_i ** 2))
    tir = (n1 / n2) ** 2 * (1.0 - cos_i ** 2) > 1.0
    if n1 < n2:
        assert not tir.any()
    else:
        assert tir.any() and (~tir).any()
    np.testing.assert_array_equal(t[tir], 0.0)
    ok = ~tir
    tt = t[ok]
    np.testing.assert_allclose(np.linalg.norm(tt, axis=1), 1.0, atol=1e-14)
    # Snell: n1 sin theta_1 = n2 sin theta_2, with sin from the tangential component.
    sin_t = np.linalg.norm(np.cross(tt, n[ok]), axis=1)
    np.testing.assert_allclose(n1 * sin_i[ok], n2 * sin_t, atol=1e-14)
    # Transmitted ray continues through the surface, in the plane of incidence.
    assert np.all(np.sum(tt * n[ok], 1) < 0)
    plane = np.cross(i[ok], n[ok])
    np.testing.assert_allclose(np.sum(tt * plane, 1), 0.0, atol=1e-14)


def test_refract_per_ray_eta():
    i = np.array([[np.sin(0.3), 0.0, -np.cos(0.3)]] * 2)
    n = np.array([[0.0, 0.0, 1.0]] * 2)
    t = F.refract(i, n, np.array([1.0, 1 / 1.5]))
    np.testing.assert_allclose(t[0], i[0], atol=1e-15)               # eta = 1: unchanged
    assert t[1, 0] == pytest.approx(np.sin(0.3) / 1.5, abs=1e-15)
