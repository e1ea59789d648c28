"""Principled BSDF layers over the GLOSSY base (issue 27): sheen, coat and specular tint, fp64.
shaders/material/layers.glsl mirrors every function here; core/ggx.py glossy is the base.

Layering as Cycles' Principled BSDF (svm_closure.h, Blender 4.x / 5.x): from the top, each layer
adds its own lobe and scales every layer below it by one minus the largest channel of its
directional albedo (closure_layering_weight), with the weight w = 1 at the top:

* **sheen** (Weight s, Roughness, Tint t): lobe radiance s t E(n·v, r) L_z (below),
  then w ← w (1 − max(s t E));
* **coat** (Weight c, Roughness r_c, IOR η_c, Tint τ): a dielectric GGX layer, radiance
  w c E_c P(r, r_c) with E_c = the split sum's albedo of F0 = ((η_c − 1)/(η_c + 1))²
  (core/ggx.py split_sum) and P the prefiltered radiance of r_c along the coat normal's
  reflection; then w ← w (1 − c E_c), and the tint as Beer's law over the path through a coat
  of unit thickness: w ← w mix(1, τ^(1/cos θ_t), c), cos θ_t = √(1 − (1 − (n·v)²)/η_c²);
* emission and the base (core/ggx.py glossy) are multiplied by w;
* **specular tint** (colour k): the dielectric F0 of the base is F0 · k (Cycles' generalized
  Schlick: f0 = F0(η) · 2 level · k, f90 = 1), and the base below it is weighted by one minus
  the largest channel of that layer's albedo.

Sheen lobe: Cycles' own, Zeltner, Burley and Chiang's microfiber sheen ("Practical
Multiple-Scattering Sheen Using Linearly Transformed Cosines", 2022; Cycles bsdf_sheen.h). The
BRDF times n·l is E(μ, r) D(l), μ = n·v, r = roughness clamped to [0.001, 1]: E the directional
albedo of their volumetric fibre layer and D a linearly transformed cosine, normalised over the
hemisphere, in the frame x = the view's tangent direction, z = n:

    D(l) = (1/π) max(l_z, 0) (a / |M⁻¹ l|²)²,   M⁻¹ = ((a, 0, b), (0, a, 0), (0, 0, 1)),

a(μ, r), b(μ, r) and E(μ, r) read bilinearly from the paper's fitted 32 × 32 tables
(core/sheen_ltc.py, Cycles' table_sheen_ltc). Small a stretches the cosine towards the horizon:
a broad ring of a lobe around n (its mean direction within 4° of n), lit by the probe's low
frequencies as a zonal kernel (:func:`sheen_radiance`): with g_l(n) the band-l part of the
radiance (spherical harmonics) and κ_l = ∫ D P_l(n·l) dl the lobe's zonal moments (tabulated by
:func:`sheen_table`), L_sh ≈ s t E (g_0 + κ_1 g_1(n) + κ_2 g_2(n)), the bands read from the
irradiance E(·) = π (g_0 + 2/3 g_1 + 1/4 g_2) along n, −n and the six axes. Exact for a world of
bands ≤ 2 zonal about n; the lobe's exact integral under a real probe: :func:`sheen_reference`
(forest, 96² sphere, roughness 0.5: median 11 % against it, the irradiance E(n) / π 24 %).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import ggx
from .sheen_ltc import SIZE as _LTC_SIZE, TABLE as _LTC_TABLE

SHEEN_SIZE = _LTC_SIZE  # table nodes per side: (n·v, roughness) at i / (SHEEN_SIZE - 1)
SHEEN_MIN_ROUGHNESS = 1e-3  # Cycles' clamp (bsdf_sheen_setup)
SHEEN_QUAD = (64, 128)  # Gauss-Legendre nodes in n·l, midpoint steps in φ (sheen_reference)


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


@lru_cache(maxsize=1)
def sheen_ltc_tables() -> np.ndarray:
    """(3, SHEEN_SIZE, SHEEN_SIZE) fp64: a, b and E; row = roughness, column = n·v (sheen_ltc.py)."""
    t = np.array([x for line in _LTC_TABLE.splitlines() if not line.startswith("#") for x in line.split()], np.float64)
    return t.reshape(3, SHEEN_SIZE, SHEEN_SIZE)


def _node_bilinear(t, nv, roughness) -> np.ndarray:
    """t (k, s, s) read at (n·v, roughness) as Cycles' lookup_table_read_2D reads its tables:
    bilinear between the nodes i / (s − 1), both inputs clamped to [0, 1] and the roughness to
    ≥ SHEEN_MIN_ROUGHNESS (bsdf_sheen_setup); nv and roughness broadcast. (k, ...)"""
    s = t.shape[-1]
    x = np.clip(np.asarray(nv, np.float64), 0.0, 1.0) * (s - 1)
    y = np.clip(np.asarray(roughness, np.float64), SHEEN_MIN_ROUGHNESS, 1.0) * (s - 1)
    x, y = np.broadcast_arrays(x, y)
    x0, y0 = np.minimum(np.floor(x).astype(int), s - 2), np.minimum(np.floor(y).astype(int), s - 2)
    fx, fy = x - x0, y - y0
    return (t[:, y0, x0] * (1 - fx) + t[:, y0, x0 + 1] * fx) * (1 - fy) + \
        (t[:, y0 + 1, x0] * (1 - fx) + t[:, y0 + 1, x0 + 1] * fx) * fy


def sheen_ltc(nv, roughness) -> np.ndarray:
    """(a, b, E) (3, ...) at (n·v, roughness), read as Cycles reads them (_node_bilinear)."""
    return _node_bilinear(sheen_ltc_tables(), nv, roughness)


def sheen_albedo(nv, roughness) -> np.ndarray:
    """E(n·v, r): the sheen's directional albedo (0 where Cycles skips an invalid LTC)."""
    a, _b, e = sheen_ltc(nv, roughness)
    return np.where((np.abs(a) < 1e-5) | (e < 1e-5), 0.0, e)


def sheen_ltc_d(l, a, b) -> np.ndarray:
    """D(l) of the module docstring: l (..., 3) unit, in the frame x = the view's tangent
    direction, z = n; a, b broadcast against l[..., 0]."""
    l = np.asarray(l, np.float64)
    x, y, z = l[..., 0], l[..., 1], l[..., 2]
    len_sq = (a * x + b * z) ** 2 + (a * y) ** 2 + z * z
    return np.maximum(z, 0.0) * (a / len_sq) ** 2 / np.pi


def sheen_brdf(nv, l, roughness) -> np.ndarray:
    """The sheen's f (n·l) = E D(l) for the view at n·v (v in the xz plane, x > 0) and roughness."""
    a, b, _e = sheen_ltc(nv, roughness)
    return sheen_albedo(nv, roughness) * sheen_ltc_d(l, a, b)


@lru_cache(maxsize=1)
def sheen_table() -> np.ndarray:
    """(3, SHEEN_SIZE, SHEEN_SIZE) fp64 at the nodes of sheen_ltc_tables: the albedo E and the
    LTC's zonal moments κ_1 = ∫ D (n·l) dl, κ_2 = ∫ D P_2(n·l) dl (Gauss-Legendre in n·l,
    midpoint in φ, over ∫ D of the same quadrature); where the fit is degenerate (a ≈ 0, E ≈ 0)
    the cosine's (2/3, 1/4). shaders/material/layers.glsl reads it as SHEEN_T."""
    a, b, e = sheen_ltc_tables()
    mu, wmu, phi, dphi = _hemisphere((64, 128))
    st = np.sqrt(1.0 - mu * mu)[:, None]
    l = np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi), mu[:, None]), -1)
    out = np.empty((3,) + e.shape)
    out[0] = e
    p1, p2 = mu[:, None], 1.5 * mu[:, None] ** 2 - 0.5
    w = (mu * wmu)[:, None] / np.maximum(l[..., 2], 1e-300)  # D's own cosine is in the weight
    for j in range(e.shape[0]):  # one roughness row at a time, its n·v nodes at once
        d = sheen_ltc_d(l[None], a[j, :, None, None], b[j, :, None, None]) * w
        norm = d.sum((1, 2))
        ok = (np.abs(a[j]) >= 1e-5) & (norm > 0.5)
        safe = np.where(ok, norm, 1.0)
        out[1, j] = np.where(ok, (d * p1).sum((1, 2)) / safe, 2.0 / 3.0)
        out[2, j] = np.where(ok, (d * p2).sum((1, 2)) / safe, 0.25)
    return out


def sheen_lookup(nv, roughness) -> np.ndarray:
    """(E, κ_1, κ_2) (3, ...) from :func:`sheen_table`, read as :func:`sheen_ltc` reads Cycles'
    tables (layers.glsl sheen_t)."""
    return _node_bilinear(sheen_table(), nv, roughness)


_AXES = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])


def sheen_radiance(n, k1, k2, irradiance) -> np.ndarray:
    """The sheen lobe's radiance per unit albedo, g_0 + κ_1 g_1(n) + κ_2 g_2(n) (module
    docstring), from ``irradiance(d)`` = E(d) (..., 3): E(n) / π ± E(−n) / π = 2 g_0 + g_2 / 2 ±
    4/3 g_1, and g_0 the mean of E / π over the six axes (band 2 sums to zero over them)."""
    n = np.asarray(n, np.float64)
    e_p, e_m = irradiance(n) / np.pi, irradiance(-n) / np.pi
    g0 = sum(irradiance(np.broadcast_to(ax, n.shape)) for ax in _AXES) / (6.0 * np.pi)
    g1 = 0.75 * (e_p - e_m)
    g2 = 2.0 * (e_p + e_m) - 4.0 * g0
    k1, k2 = np.asarray(k1, np.float64)[..., None], np.asarray(k2, np.float64)[..., None]
    return g0 + k1 * g1 + k2 * g2


def _hemisphere(quad=SHEEN_QUAD):
    x, w = np.polynomial.legendre.leggauss(quad[0])
    mu = 0.5 * (x + 1.0)  # n·l in (0, 1)
    wmu = 0.5 * w
    phi = (np.arange(quad[1]) + 0.5) / quad[1] * 2.0 * np.pi
    return mu, wmu, phi, 2.0 * np.pi / quad[1]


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
        e_sh, k1, k2 = sheen_lookup(cos_i, layers.sheen_roughness)
        e = layers.sheen_weight * np.asarray(layers.sheen_tint, np.float64) * e_sh[..., None]
        out += e * sheen_radiance(n, k1, k2, irradiance)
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
    nv = float(np.clip(np.dot(n, wo), 0.0, 1.0))
    t = wo - nv * n  # the view's tangent direction: the LTC frame's x (Cycles' T)
    if np.linalg.norm(t) < 1e-6:
        t = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(n, t)
    mu, wmu, phi, dphi = _hemisphere((samples, 2 * samples))
    st = np.sqrt(1.0 - mu * mu)[:, None]
    local = np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi), mu[:, None]), -1)
    l = local @ np.stack([t, b, n])
    f = sheen_brdf(nv, local, roughness) / mu[:, None]  # f = E D / (n·l)
    return np.sum(env(l) * (f * (mu * wmu)[:, None] * dphi)[..., None], (0, 1))
