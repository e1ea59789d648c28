"""The Principled layers' fp64 statement (core/layers.py) against independent derivations: the
sheen's linearly transformed cosine (Zeltner et al. 2022, Cycles' table) integrated by a midpoint
quadrature in (θ, φ) (normalised: the BRDF's albedo is the table's E) and sampled as Cycles samples
it (the eval is the density of the transformed cosine), its table read as Cycles reads it, the
layer stack's white furnace (no more light leaves than arrives, and the layers' weights as Cycles'
closure_layering_weight), the coat tint as Beer's law, and specular tint as a tinted F0."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import ggx
from hdribl_addon.core import layers as L


def _midpoint_hemisphere(n: int = 600):
    th = (np.arange(n) + 0.5) / n * (np.pi / 2)
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * (2 * np.pi)
    t, p = np.meshgrid(th, ph, indexing="ij")
    l = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    return l, np.sin(t) * (np.pi / 2 / n) * (2 * np.pi / (2 * n))


# (n·v, roughness): smooth to rough, normal to grazing, on and between the table's nodes
SHEEN_POINTS = [(0.9, 0.3), (0.5, 0.5), (0.2, 0.8), (0.7, 1.0), (0.05, 0.15), (1.0, 0.5)]


@pytest.mark.parametrize("nv,r", SHEEN_POINTS)
def test_sheen_albedo_quadrature(nv, r):
    """The sheen BRDF E D integrated over the hemisphere is the table's E: the transformed cosine
    of every fitted (a, b) is normalised and stays above the horizon."""
    l, dw = _midpoint_hemisphere()
    ours = float(L.sheen_albedo(nv, r))
    v_local = np.array([np.sqrt(1 - nv * nv), 0.0, nv])
    assert np.sum(L.sheen_brdf(nv, l, r) * dw) == pytest.approx(ours, rel=2e-3)  # measured < 1.4e-4 (midpoint 600 x 1200)
    a, b, e = L.sheen_ltc(nv, r)
    assert np.sum(L.sheen_ltc_d(l, a, b) * dw) == pytest.approx(1.0, abs=2e-3)
    assert v_local[0] >= 0.0 and 0.0 < ours < 1.0 and e == pytest.approx(ours)


def test_sheen_ltc_eval_is_the_density_of_cycles_sampling():
    """Cycles samples the sheen as a cosine-distributed direction o transformed by M
    (bsdf_sheen_sample: (o_x − o_z b, o_y, o_z a), normalised); the eval D must be that
    distribution's density: the moments of seeded samples match D's quadrature."""
    rng = np.random.default_rng(27)
    l_q, dw = _midpoint_hemisphere(400)
    for nv, r in ((0.5, 0.5), (0.2, 0.3), (0.9, 0.9)):
        a, b, _e = (float(x) for x in L.sheen_ltc(nv, r))
        u1, u2 = rng.random(200_000), rng.random(200_000)
        rad, phi = np.sqrt(u1), 2 * np.pi * u2
        ox, oy = rad * np.cos(phi), rad * np.sin(phi)
        oz = np.sqrt(np.maximum(1 - ox * ox - oy * oy, 0.0))
        s = np.stack([ox - oz * b, oy, oz * a], -1)
        s /= np.linalg.norm(s, axis=-1, keepdims=True)
        d = L.sheen_ltc_d(l_q, a, b) * dw
        for g in (lambda w: w[..., 0], lambda w: w[..., 2], lambda w: w[..., 2] ** 2, lambda w: w[..., 1] ** 2):
            mc = g(s)
            # measured |difference| / standard error at most 2.0 (seed 27, 12 moments); bound 5 standard errors
            assert np.sum(g(l_q) * d) == pytest.approx(mc.mean(), abs=5 * mc.std() / np.sqrt(mc.size) + 1e-4)


def test_sheen_table_is_read_as_cycles_reads_it():
    """Bilinear between the nodes i / 31 (Cycles' lookup_table_read_2D): the nodes themselves,
    the midpoint of four nodes, and the clamps (n·v and roughness to [0, 1], roughness ≥ 1e-3)."""
    t = L.sheen_ltc_tables()
    assert t.shape == (3, 32, 32) and (t[2] >= 0).all() and (t[2] < 1).all()
    assert L.sheen_ltc(5 / 31, 9 / 31) == pytest.approx(t[:, 9, 5])
    assert L.sheen_ltc(5.5 / 31, 9.5 / 31) == pytest.approx(t[:, 9:11, 5:7].mean((1, 2)))
    assert L.sheen_ltc(1.3, 2.0) == pytest.approx(t[:, 31, 31])
    assert L.sheen_ltc(-0.2, 0.0) == pytest.approx(t[:, 0, 0] + (t[:, 1, 0] - t[:, 0, 0]) * 31e-3)
    # the albedo rises towards grazing and with roughness (the paper's figure 9)
    e = L.sheen_albedo(np.linspace(0.125, 1.0, 8)[:, None], np.array([0.3, 0.6, 1.0]))
    assert (np.diff(e, axis=0) < 0).all() and (np.diff(e, axis=1) > 0).all()


@pytest.mark.parametrize("nv,r", [(10 / 31, 16 / 31), (25 / 31, 8 / 31), (3 / 31, 30 / 31)])
def test_sheen_zonal_moments_quadrature(nv, r):
    """κ_1, κ_2 of sheen_table (Gauss-Legendre) at table nodes against a midpoint quadrature of
    ∫ D P_l(n·l) dl of the same LTC; E is Cycles' albedo."""
    l, dw = _midpoint_hemisphere()
    a, b, e = L.sheen_ltc(nv, r)
    d = L.sheen_ltc_d(l, a, b) * dw
    z = l[..., 2]
    ref = (np.sum(d * z) / d.sum(), np.sum(d * (1.5 * z * z - 0.5)) / d.sum())
    e2, k1, k2 = L.sheen_lookup(nv, r)
    assert e2 == pytest.approx(e) and 0.0 < k1 < 2.0 / 3.0 and k2 < 0.25
    # measured differences below 2e-6
    assert (k1, k2) == pytest.approx(ref, abs=1e-4)


def test_sheen_radiance_is_exact_in_a_zonal_world():
    """In a world of bands ≤ 2, zonal about n, L(l) = 1 + 0.5 (n·l) + 0.8 (n·l)², the zonal
    kernel (sheen_radiance, from the world's irradiance in closed form: E(m) / π = Σ κ_l^cos f_l
    P_l(n·m), κ^cos = (1, 2/3, 1/4)) is the lobe's exact integral (sheen_reference), any view."""
    n = np.array([0.0, 0.6, 0.8])
    f = (1.0 + 0.8 / 3.0, 0.5, 1.6 / 3.0)  # the world's Legendre coefficients about n

    def env(d):
        c = d @ n
        return np.repeat((1.0 + 0.5 * c + 0.8 * c * c)[..., None], 3, -1)

    def irradiance(m):
        c = np.asarray(m) @ n
        return np.repeat((np.pi * (f[0] + 2.0 / 3.0 * f[1] * c + 0.25 * f[2] * (1.5 * c * c - 0.5)))[..., None], 3, -1)

    t = np.cross(n, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    for nv, r in ((10 / 31, 16 / 31), (25 / 31, 8 / 31), (0.5, 0.5), (0.15, 0.9)):
        v = np.sqrt(1 - nv * nv) * t - nv * n
        ref = L.sheen_reference(env, n, v, r)
        e, k1, k2 = L.sheen_lookup(nv, r)
        ours = e * L.sheen_radiance(n, k1, k2, irradiance)
        # measured at the nodes 1e-14 relative, between them (κ interpolated) 8e-5
        assert ours == pytest.approx(ref, rel=1e-3)


def _furnace(layers, albedo=(1.0, 1.0, 1.0), metallic=0.0, roughness=0.5, specular=0.5):
    """The layered BRDF's reflected radiance under a constant white environment: P = 1, E = π."""
    v = np.array([[0.0, np.sin(t), -np.cos(t)] for t in np.linspace(0.0, 1.4, 8)])
    n = np.broadcast_to([0.0, 0.0, 1.0], v.shape)
    return L.layered(v, n, albedo, 1.5, specular, roughness, metallic, layers,
                     lambda d, r: np.ones(d.shape[:-1] + (3,)), lambda n: np.full(n.shape[:-1] + (3,), np.pi))


def test_white_furnace_of_the_layers():
    """A white base under any layer stack reflects at most what arrives (and the plain GLOSSY
    exactly what core/ggx.py glossy gives: the layers off are the identity)."""
    plain = _furnace(L.PrincipledLayers())
    v = np.array([[0.0, np.sin(t), -np.cos(t)] for t in np.linspace(0.0, 1.4, 8)])
    n = np.broadcast_to([0.0, 0.0, 1.0], v.shape)
    ref = ggx.glossy(v, n, (1.0, 1.0, 1.0), 1.5, 0.5, 0.5, 0.0, lambda d: np.ones(d.shape[:-1] + (3,)),
                     lambda n: np.full(n.shape[:-1] + (3,), np.pi))
    np.testing.assert_allclose(plain, ref, rtol=1e-12)
    for lay in (L.PrincipledLayers(coat_weight=1.0, coat_roughness=0.1),
                L.PrincipledLayers(sheen_weight=1.0, sheen_roughness=0.4),
                L.PrincipledLayers(coat_weight=1.0, sheen_weight=1.0, coat_ior=2.0)):
        out = _furnace(lay)
        assert (out <= 1.0 + 1e-9).all() and (out > 0.9 * plain.min()).all()


def test_layering_weights_are_cycles():
    """Each layer scales those below by 1 − its albedo (Cycles' closure_layering_weight): a coat
    of weight c and albedo E_c over a base shows c E_c plus (1 − c E_c) of the base alone."""
    cos_v = 0.8
    v = np.array([[0.0, np.sqrt(1 - cos_v ** 2), -cos_v]])
    n = np.array([[0.0, 0.0, 1.0]])
    one = lambda d, r: np.ones(d.shape[:-1] + (3,))
    irr = lambda n: np.full(n.shape[:-1] + (3,), np.pi)
    lay = L.PrincipledLayers(coat_weight=0.7, coat_roughness=0.2, coat_ior=1.5)
    ec = ggx.split_sum(L.coat_f0(1.5), np.array([cos_v]), np.array([0.2]))[0, 0]
    top = 0.7 * ec
    for albedo in ((0.0, 0.0, 0.0), (0.5, 0.5, 0.5)):
        base = L.layered(v, n, albedo, 1.0, 0.0, 0.5, 0.0, L.PrincipledLayers(), one, irr)
        both = L.layered(v, n, albedo, 1.0, 0.0, 0.5, 0.0, lay, one, irr)
        assert both[0] == pytest.approx(top + (1.0 - 0.7 * ec) * base[0], rel=1e-12)
    # emission under the coat: scaled the same
    black = L.layered(v, n, (0.0, 0.0, 0.0), 1.0, 0.0, 0.5, 0.0, lay, one, irr)
    em = L.layered(v, n, (0.0, 0.0, 0.0), 1.0, 0.0, 0.5, 0.0, lay, one, irr, emission=(2.0, 2.0, 2.0))
    assert em[0] == pytest.approx(black[0] + (1.0 - 0.7 * ec) * 2.0, rel=1e-12)


def test_coat_tint_is_beer_through_the_coat():
    tint = (0.9, 0.5, 0.2)
    # at normal incidence the path is the coat's thickness: the tint itself (weight 1)
    assert L.coat_transmittance(1.0, 1.5, tint, 1.0) == pytest.approx(tint)
    # at 60 degrees the refracted path is 1 / cos θ_t long, sin θ_t = sin 60° / 1.5
    cos_t = np.sqrt(1.0 - (0.75 / 2.25))
    assert L.coat_transmittance(0.5, 1.5, tint, 1.0) == pytest.approx(np.power(tint, 1.0 / cos_t))
    # half a weight mixes halfway to no tint
    assert L.coat_transmittance(1.0, 1.5, tint, 0.5) == pytest.approx([0.95, 0.75, 0.6])


def test_specular_tint_scales_f0():
    """Specular tint k: the dielectric layer's F0 is F0 k (Cycles' generalized Schlick, f90 = 1),
    the base weighted by 1 − the largest channel of that layer's albedo."""
    cos_v = 0.9
    v = np.array([[0.0, np.sqrt(1 - cos_v ** 2), -cos_v]])
    n = np.array([[0.0, 0.0, 1.0]])
    one = lambda d, r: np.ones(d.shape[:-1] + (3,))
    irr = lambda n: np.full(n.shape[:-1] + (3,), np.pi)
    k = (1.0, 0.4, 0.2)
    out = L.layered(v, n, (0.0, 0.0, 0.0), 1.5, 0.5, 0.3, 0.0, L.PrincipledLayers(specular_tint=k), one, irr)
    f0 = 0.04 * np.array(k)
    spec = ggx.split_sum(f0, np.array([cos_v]), np.array([0.3]))[0]
    assert out[0] == pytest.approx(spec, rel=1e-12)
    # a white base under it: weighted by 1 - the layer's largest channel (Cycles' layering), so
    # no channel leaves more than arrives
    white = L.layered(v, n, (1.0, 1.0, 1.0), 1.5, 0.5, 0.3, 0.0, L.PrincipledLayers(specular_tint=k), one, irr)
    assert white[0] == pytest.approx(spec + (1.0 - spec.max()), rel=1e-12)
    assert (white[0] <= 1.0 + 1e-12).all()


def test_sheen_reference_in_a_constant_world_is_the_albedo():
    """sheen_reference (the lobe integrated over a world, what the irradiance approximation
    stands for) in a constant white world is the directional albedo, from any view and normal."""
    n = np.array([0.0, 0.6, 0.8])
    for nv, r in ((0.8, 0.4), (0.3, 0.7), (1.0, 0.5)):
        t = np.cross(n, [1.0, 0.0, 0.0])
        t /= np.linalg.norm(t)
        v = np.sqrt(1 - nv * nv) * t - nv * n
        out = L.sheen_reference(lambda d: np.ones(d.shape[:-1] + (3,)), n, v, r)
        assert out == pytest.approx([float(L.sheen_albedo(nv, r))] * 3, rel=1e-6)
