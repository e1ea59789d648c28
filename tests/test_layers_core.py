"""The Principled layers' fp64 statement (core/layers.py) against independent derivations: the
sheen albedo table against a midpoint quadrature in (θ, φ) of the Charlie lobe, the lobe's
normalisation (∫ D (n·h) dh = 1), the layer stack's white furnace (no more light leaves than
arrives, and the layers' weights as Cycles' closure_layering_weight), the coat tint as Beer's
law, and specular tint as a tinted F0."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import ggx
from hdribl_addon.core import layers as L


def _midpoint_albedo(nv: float, r: float, n: int = 600) -> float:
    th = (np.arange(n) + 0.5) / n * (np.pi / 2)
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * (2 * np.pi)
    t, p = np.meshgrid(th, ph, indexing="ij")
    l = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    dw = np.sin(t) * (np.pi / 2 / n) * (2 * np.pi / (2 * n))
    v = np.array([np.sqrt(1 - nv * nv), 0.0, nv])
    h = l + v
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    return float(np.sum(L.sheen_brdf(nv, l[..., 2], h[..., 2], r) * l[..., 2] * dw))


@pytest.mark.parametrize("nv,r", [(0.9, 0.3), (0.5, 0.5), (0.2, 0.8), (0.7, 1.0)])
def test_sheen_albedo_quadrature(nv, r):
    ours = float(L.sheen_albedo(nv, r))
    ref = _midpoint_albedo(nv, r)
    # measured relative differences below 1e-4 (Gauss-Legendre 64 x 128 against midpoint 600 x 1200)
    assert ours == pytest.approx(ref, rel=1e-3)


def test_charlie_distribution_is_normalised():
    """∫ D(h) (n·h) dω_h = 1 over the hemisphere (Estevez & Kulla 2017, eq. 2), any roughness."""
    n = 4000
    th = (np.arange(n) + 0.5) / n * (np.pi / 2)
    for r in (0.3, 0.6, 1.0):
        d = L.sheen_d(np.cos(th), r)
        total = np.sum(d * np.cos(th) * np.sin(th)) * (np.pi / 2 / n) * 2 * np.pi
        assert total == pytest.approx(1.0, abs=1e-4)


def test_sheen_table_is_the_albedo_bilinear():
    t = L.sheen_albedo_table()
    c = (np.arange(L.SHEEN_SIZE) + 0.5) / L.SHEEN_SIZE
    assert t.shape == (L.SHEEN_SIZE, L.SHEEN_SIZE) and (t >= 0).all() and (t <= 1).all()
    # at texel centres the lookup is the table; between them within the table's interpolation
    assert L.sheen_lookup(c[5], c[9]) == pytest.approx(t[9, 5])
    nv, r = 0.55, 0.62
    ref = float(L.sheen_albedo(nv, r))
    # measured 1.1 % (bilinear on 16 x 16 where the albedo is smooth); bound 3 %
    assert float(L.sheen_lookup(nv, r)) == pytest.approx(ref, rel=0.03)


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
    stands for) in a constant white world is the directional albedo, from any view."""
    n = np.array([0.0, 0.0, 1.0])
    for nv, r in ((0.8, 0.4), (0.3, 0.7)):
        v = np.array([np.sqrt(1 - nv * nv), 0.0, -nv])
        out = L.sheen_reference(lambda d: np.ones(d.shape[:-1] + (3,)), n, v, r)
        assert out == pytest.approx([float(L.sheen_albedo(nv, r))] * 3, rel=1e-6)
