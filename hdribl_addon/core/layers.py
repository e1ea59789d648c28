"""Principled BSDF layers over the GLOSSY base (issue 27): sheen, coat and specular tint, fp64.
shaders/material/layers.glsl mirrors every function here; core/ggx.py glossy is the base.

Layering as Cycles' Principled BSDF (svm_closure.h, Blender 4.x / 5.x): from the top, each layer
adds its own lobe and scales every layer below it by one minus the largest channel of its
directional albedo (closure_layering_weight), with the weight w = 1 at the top:

* **sheen** (Weight s, Roughness, Tint t): lobe radiance s t E_sh(n·v, r) E(n) / π (below),
  then w ← w (1 − max(s t E_sh));
* **coat** (Weight c, Roughness r_c, IOR η_c, Tint τ): a dielectric GGX layer, radiance
  w c E_c P(r, r_c) with E_c = the split sum's albedo of F0 = ((η_c − 1)/(η_c + 1))²
  (core/ggx.py split_sum) and P the prefiltered radiance of r_c along the coat normal's
  reflection; then w ← w (1 − c E_c), and the tint as Beer's law over the path through a coat
  of unit thickness: w ← w mix(1, τ^(1/cos θ_t), c), cos θ_t = √(1 − (1 − (n·v)²)/η_c²);
* emission and the base (core/ggx.py glossy) are multiplied by w;
* **specular tint** (colour k): the dielectric F0 of the base is F0 · k (Cycles' generalized
  Schlick: f0 = F0(η) · 2 level · k, f90 = 1), and the base below it is weighted by one minus
  the largest channel of that layer's albedo.

Sheen lobe. Cycles' sheen is Zeltner, Burley and Chiang's microfiber model ("Practical
Multiple-Scattering Sheen Using Linearly Transformed Cosines", 2022), whose albedo is a fitted
table. We use the "Charlie" sheen of Estevez and Kulla ("Production Friendly Microfacet Sheen
BRDF", 2017) with their visibility (as glTF's KHR_materials_sheen sample viewer):

    D(h) = (2 + 1/α) sin(θ_h)^(1/α) / (2π),   V = min(1, 1 / ((1 + Λ(n·v) + Λ(n·l)) 4 (n·v)(n·l))),
    f = D V,   α = max(r, SHEEN_MIN_ROUGHNESS)²  (glTF: α = sheenRoughness²)

and its directional albedo E_sh(μ, r) = ∫ f (n·l) dl, tabulated by :func:`sheen_albedo_table`
(Gauss-Legendre in n·l, midpoint in φ). The lobe is broad (backscattering at grazing), so it is
lit by the probe's irradiance: L_sh ≈ s t E_sh E(n) / π (exact for a constant environment; the
error against the lobe's exact integral under a real probe: :func:`sheen_reference`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import ggx

SHEEN_SIZE = 16  # E_sh table texels per side: (n·v, roughness) at centres (i + 0.5) / 16
SHEEN_MIN_ROUGHNESS = 0.07  # α ≥ 0.0049: the lobe stays finite (Filament's clamp)
SHEEN_QUAD = (64, 128)  # Gauss-Legendre nodes in n·l, midpoint steps in φ


@dataclass(frozen=True)
class PrincipledLayers:
    """The Principled BSDF's layers that GLOSSY shades on top of (or into) its base; each at its
    neutral value is off (no code compiled: gpu/materials.py layer_defines)."""

    coat_weight: float = 0.0
    coat_roughness: float = 0.03
    coat_ior: float = 1.5
    coat_tint: tuple = (1.0, 1.0, 1.0)
    sheen_weight: float = 0.0
    sheen_roughness: float = 0.5
    sheen_tint: tuple = (1.0, 1.0, 1.0)
    specular_tint: tuple = (1.0, 1.0, 1.0)

    @property
    def coat(self) -> bool:
        return self.coat_weight > 0.0

    @property
    def sheen(self) -> bool:
        return self.sheen_weight > 0.0 and any(c > 0.0 for c in self.sheen_tint)

    @property
    def tinted(self) -> bool:
        return tuple(self.specular_tint) != (1.0, 1.0, 1.0)

    @property
    def any(self) -> bool:
        return self.coat or self.sheen or self.tinted

    def rows(self) -> np.ndarray:
        """The four vec4 rows of the MaterialBlock's ``layer`` (shaders/material/layers.glsl):
        (coat weight, roughness, IOR, sheen weight), (coat tint, sheen roughness),
        (sheen tint, 0), (specular tint, 0)."""
        return np.array([[self.coat_weight, self.coat_roughness, self.coat_ior, self.sheen_weight],
                         [*self.coat_tint, self.sheen_roughness], [*self.sheen_tint, 0.0],
                         [*self.specular_tint, 0.0]], np.float32)


def sheen_alpha(roughness):
    return np.square(np.maximum(np.asarray(roughness, np.float64), SHEEN_MIN_ROUGHNESS))


# Estevez & Kulla 2017, table 1: the fit L(x) = a / (1 + b x^c) + d x + e of the Charlie
# lobe's log Λ, at α = 0 (first row) and α = 1 (second), interpolated by (1 − α)²
_LAMBDA_FIT = ((25.3245, 3.32435, 0.16801, -1.27393, -4.85967), (21.5473, 3.82987, 0.19823, -1.97760, -4.32054))


def _lambda_l(x, a):
    t = (1.0 - a) ** 2
    p = [p1 + (p0 - p1) * t for p0, p1 in zip(*_LAMBDA_FIT)]
    return p[0] / (1.0 + p[1] * np.power(np.maximum(x, 0.0), p[2])) + p[3] * x + p[4]


def sheen_lambda(cos_t, a):
    """Λ(θ) of the Charlie sheen (Estevez & Kulla 2017, eq. 3), mirrored about θ = 60°."""
    c = np.asarray(cos_t, np.float64)
    return np.where(c < 0.5, np.exp(_lambda_l(c, a)), np.exp(2.0 * _lambda_l(0.5, a) - _lambda_l(1.0 - c, a)))


def sheen_d(nh, roughness):
    """Charlie D (Estevez & Kulla 2017, eq. 2): (2 + 1/α) sin(θ_h)^(1/α) / (2π)."""
    a = sheen_alpha(roughness)
    sin_h = np.sqrt(np.maximum(1.0 - np.asarray(nh, np.float64) ** 2, 0.0))
    return (2.0 + 1.0 / a) * sin_h ** (1.0 / a) / (2.0 * np.pi)


def sheen_brdf(nv, nl, nh, roughness):
    """Charlie D (Estevez & Kulla 2017, eq. 2) times its height-correlated visibility
    V = 1 / ((1 + Λ(n·v) + Λ(n·l)) 4 (n·v)(n·l)), clamped to 1 (as glTF's sample viewer);
    0 below the horizon."""
    a = sheen_alpha(roughness)
    d = sheen_d(nh, roughness)
    nlc, nvc = np.maximum(nl, 1e-12), np.maximum(nv, 1e-12)
    vis = np.minimum(1.0 / ((1.0 + sheen_lambda(nvc, a) + sheen_lambda(nlc, a)) * 4.0 * nvc * nlc), 1.0)
    return np.where(nl > 0.0, d * vis, 0.0)


def _hemisphere(quad=SHEEN_QUAD):
    x, w = np.polynomial.legendre.leggauss(quad[0])
    mu = 0.5 * (x + 1.0)  # n·l in (0, 1)
    wmu = 0.5 * w
    phi = (np.arange(quad[1]) + 0.5) / quad[1] * 2.0 * np.pi
    return mu, wmu, phi, 2.0 * np.pi / quad[1]


def sheen_albedo(nv, roughness, quad=SHEEN_QUAD) -> np.ndarray:
    """E_sh(n·v, r) = ∫ f (n·l) dl by quadrature, fp64; nv and roughness broadcast."""
    nv, r = np.broadcast_arrays(np.asarray(nv, np.float64), np.asarray(roughness, np.float64))
    mu, wmu, phi, dphi = _hemisphere(quad)
    sv = np.sqrt(1.0 - nv * nv)[..., None, None]
    cv = nv[..., None, None]
    st = np.sqrt(1.0 - mu * mu)[:, None]
    # l = (st cos φ, st sin φ, μ), v = (sv, 0, cv): h = (l + v) / |l + v|
    hx, hy, hz = st * np.cos(phi) + sv, st * np.sin(phi) + 0.0 * sv, mu[:, None] + cv
    nh = hz / np.sqrt(hx * hx + hy * hy + hz * hz)
    f = sheen_brdf(cv, mu[:, None], nh, r[..., None, None])
    return np.sum(f * (mu * wmu)[:, None] * dphi, (-2, -1))


@lru_cache(maxsize=2)
def sheen_albedo_table(size: int = SHEEN_SIZE) -> np.ndarray:
    """(size, size) E_sh, row = roughness, column = n·v, both at texel centres (i + 0.5) / size
    (the layout of core/ggx.py dfg_table; shaders/material/layers.glsl reads it bilinearly)."""
    c = (np.arange(size) + 0.5) / size
    # clamped to 1: the fitted Λ lets a smooth sheen seen at grazing angles exceed it (1.16 at
    # n·v = r = 1/32), which would leave a negative weight for the layers below
    return np.clip(sheen_albedo(c[None, :], c[:, None]), 0.0, 1.0)


def sheen_lookup(nv, roughness, table: np.ndarray | None = None) -> np.ndarray:
    """E_sh read bilinearly from the table, clamped to the texel centres (layers.glsl sheen_e)."""
    t = sheen_albedo_table() if table is None else table
    s = t.shape[0]
    x = np.clip(np.asarray(nv, np.float64) * s - 0.5, 0.0, s - 1.0)
    y = np.clip(np.asarray(roughness, np.float64) * s - 0.5, 0.0, s - 1.0)
    x0, y0 = np.minimum(np.floor(x).astype(int), s - 2), np.minimum(np.floor(y).astype(int), s - 2)
    fx, fy = x - x0, y - y0
    return (t[y0, x0] * (1 - fx) + t[y0, x0 + 1] * fx) * (1 - fy) + (t[y0 + 1, x0] * (1 - fx) + t[y0 + 1, x0 + 1] * fx) * fy


def coat_f0(ior):
    ior = np.maximum(np.asarray(ior, np.float64), 1.0)
    return ((ior - 1.0) / (ior + 1.0)) ** 2


def coat_transmittance(nv, ior, tint, weight):
    """Cycles' coat tint: mix(1, τ^(1/cos θ_t), c), cos θ_t of the view ray refracted into the
    coat (no total internal reflection from outside)."""
    nv = np.asarray(nv, np.float64)[..., None]
    ior = max(float(ior), 1.0)
    cos_t = np.sqrt(1.0 - (1.0 - nv * nv) / (ior * ior))
    return 1.0 + (np.power(np.asarray(tint, np.float64), 1.0 / cos_t) - 1.0) * weight


def layered(v, n, albedo, ior, specular, roughness, metallic, layers: PrincipledLayers,
            prefiltered, irradiance, table=None, emission=None, coat_normal=None):
    """The GLOSSY BRDF with the Principled layers on top (module docstring), fp64.
    ``prefiltered(d, roughness)`` = P(d, roughness) (..., 3), ``irradiance(n)`` = E(n);
    ``emission`` (3,) is attenuated by the layers above it as Cycles does; ``coat_normal`` (..., 3):
    the Coat Normal (default n)."""
    v, n = np.asarray(v, np.float64), np.asarray(n, np.float64)
    albedo = np.asarray(albedo, np.float64)
    cos_i = np.clip(-np.sum(n * v, -1), 0.0, 1.0)
    w = np.ones(cos_i.shape + (3,))
    out = np.zeros(cos_i.shape + (3,))
    r = v - 2.0 * np.sum(n * v, -1, keepdims=True) * n
    if layers.sheen:
        e = layers.sheen_weight * np.asarray(layers.sheen_tint, np.float64) * sheen_lookup(cos_i, layers.sheen_roughness)[..., None]
        out += e * irradiance(n) / np.pi
        w *= np.clip(1.0 - e.max(-1, keepdims=True), 0.0, 1.0)
    if layers.coat:
        nc = n if coat_normal is None else np.asarray(coat_normal, np.float64)
        cos_c = np.clip(-np.sum(nc * v, -1), 0.0, 1.0)
        rc = np.full(cos_i.shape, float(np.clip(layers.coat_roughness, 0.0, 1.0)))
        ec = ggx.split_sum(coat_f0(layers.coat_ior), cos_c, rc, table)
        rcoat = v - 2.0 * np.sum(nc * v, -1, keepdims=True) * nc
        out += w * layers.coat_weight * ec * prefiltered(rcoat, float(rc.flat[0]) if rc.size else 0.0)
        w *= np.clip(1.0 - layers.coat_weight * ec, 0.0, 1.0)
        w *= coat_transmittance(cos_c, layers.coat_ior, layers.coat_tint, layers.coat_weight)
    fd = ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * specular * np.asarray(layers.specular_tint, np.float64)
    rough = np.full(cos_i.shape, float(np.clip(roughness, 0.0, 1.0)))
    spec_d = ggx.split_sum(fd, cos_i, rough, table)
    spec = spec_d * (1.0 - metallic) + ggx.split_sum(albedo, cos_i, rough, table) * metallic
    below = 1.0 - spec_d.max(-1, keepdims=True)
    base = (1.0 - metallic) * below * albedo * irradiance(n) / np.pi
    out += w * (spec * prefiltered(r, float(rough.flat[0]) if rough.size else 0.0) + base)
    if emission is not None:
        out += w * np.asarray(emission, np.float64)
    return out


def sheen_reference(env, n, v, roughness, samples: int = 96) -> np.ndarray:
    """∫ L(l) f_sh(l) (n·l) dl over the hemisphere of unit n (3,) seen along v (3,) (eye ->
    surface), by quadrature (fp64): what the irradiance approximation stands for; ``env(d)``
    gives the radiance (..., 3) for directions d (..., 3)."""
    n, v = np.asarray(n, np.float64), np.asarray(v, np.float64)
    wo = -v
    t = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(n, t)
    mu, wmu, phi, dphi = _hemisphere((samples, 2 * samples))
    st = np.sqrt(1.0 - mu * mu)[:, None]
    l = (st * np.cos(phi))[..., None] * t + (st * np.sin(phi))[..., None] * b + mu[:, None, None] * n
    h = l + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    f = sheen_brdf(float(np.dot(n, wo)), mu[:, None], h @ n, roughness)
    return np.sum(env(l) * (f * (mu * wmu)[:, None] * dphi)[..., None], (0, 1))
