"""The shader nodes that read the view or the surface's neighbourhood, in fp64: Fresnel, Layer
Weight and Bump (Cycles' kernel/svm/fresnel.h, displace.h; closure/bsdf_util.h). The twin of
shaders/material/node_view.glsl, evaluated per pixel by core/nodegraph.py (which also gives
Bump its height at the offset points). Pure numpy: no bpy, no gpu. Floats are (P,) arrays,
vectors (P, 3); the functions broadcast."""
from __future__ import annotations

import numpy as np


def _v(x):
    return np.asarray(x, np.float64)


# --- Fresnel and Layer Weight (kernel/svm/fresnel.h, closure/bsdf_util.h) ----------------------

def fresnel_dielectric_cos(cos_i, eta):
    """closure/bsdf_util.h fresnel_dielectric_cos: the unpolarised dielectric reflectance at
    |cos_i| for the relative index ``eta``, without the refracted direction; 1 under total
    internal reflection (g <= 0)."""
    c = np.abs(_v(cos_i))
    eta = _v(eta)
    g2 = eta * eta - 1.0 + c * c
    g = np.sqrt(np.maximum(g2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (g - c) / (g + c)
        b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
        f = 0.5 * a * a * (1.0 + b * b)
    return np.where(g2 > 0.0, f, 1.0)


def _cos_view(normal, view):
    """dot(sd->wi, N): the normal as given (Cycles does not normalise a linked Normal input)."""
    return np.sum(_v(normal) * _v(view), -1)


def fresnel(ior, normal, view, backfacing):
    """svm_node_fresnel: eta = max(IOR, 1e-5), inverted on a back face; F(dot(wi, N), eta) with
    ``view`` wi (unit, surface -> eye) and ``normal`` N (the Normal input, or sd->N: the shading
    normal turned towards the eye on a back face)."""
    eta = np.maximum(_v(ior), 1e-5)
    eta = np.where(backfacing, 1.0 / eta, eta)
    return fresnel_dielectric_cos(_cos_view(normal, view), eta)


def layer_weight(blend, normal, view, backfacing):
    """svm_node_layer_weight -> (Fresnel, Facing). Fresnel: eta = max(1 - blend, 1e-5), 1 / eta
    on a front face (eta on a back face). Facing: 1 - |dot(wi, N)|^e with e = 2 blend below 0.5,
    0.5 / (1 - blend) above (blend clamped to [0, 1 - 1e-5]; e = 1 at exactly 0.5)."""
    blend = _v(blend)
    eta = np.maximum(1.0 - blend, 1e-5)
    eta = np.where(backfacing, eta, 1.0 / eta)
    cos = _cos_view(normal, view)
    fres = fresnel_dielectric_cos(cos, eta)
    b = np.clip(blend, 0.0, 1.0 - 1e-5)
    e = np.where(b < 0.5, 2.0 * b, 0.5 / (1.0 - b))
    e = np.where(blend == 0.5, 1.0, e)
    with np.errstate(divide="ignore", invalid="ignore"):
        facing = 1.0 - np.power(np.abs(cos), e)
    return fres, facing


# --- Bump (kernel/svm/displace.h svm_node_set_bump) -----------------------------------------

def bump(strength, distance, invert: bool, h_c, h_x, h_y, normal, dpdx, dpdy, backfacing=False):
    """svm_node_set_bump: the height ``h_c`` at the point and ``h_x``, ``h_y`` at the points
    ``dpdx``, ``dpdy`` away on the surface (Cycles: its ray differentials times the filter
    width); with R_x = dP_y x N, R_y = N x dP_x and det = dP_x . R_x (Mikkelsen's surface
    gradient), N' = normalize(|det| N - d sign(det) ((h_x - h_c) R_x + (h_y - h_c) R_y)), d the
    Distance (negated by Invert); then normalize(s N' + (1 - s) N) for the strength s = max(s,
    0). N: the Normal input (sd->N, towards the eye on a back face, where it is unlinked); N'
    = N where the first normalisation has nothing to normalise. For a height linear on the
    surface, N' = normalize(N - d grad h) whatever the differentials. On a back face d changes
    sign (measured in Cycles; EEVEE's node_bump does the same): the height is along the outward
    normal, so seen from behind the bump turns the other way."""
    n = _v(normal)
    a, b = _v(dpdx), _v(dpdy)
    rx, ry = np.cross(b, n), np.cross(n, a)
    det = np.sum(a * rx, -1)
    surfgrad = (_v(h_x) - h_c)[..., None] * rx + (_v(h_y) - h_c)[..., None] * ry
    d = -_v(distance) if invert else _v(distance)
    d = np.where(backfacing, -d, d)
    s = np.maximum(_v(strength), 0.0)
    m = np.abs(det)[..., None] * n - (d * np.sign(det))[..., None] * surfgrad
    length = np.linalg.norm(m, axis=-1, keepdims=True)
    zero = length[..., 0] == 0.0  # safe_normalize's zero: the input normal
    m = np.where(zero[..., None], n, m / np.where(length > 0.0, length, 1.0))
    mixed = s[..., None] * m + (1.0 - s[..., None]) * n
    mixed = mixed / np.linalg.norm(mixed, axis=-1, keepdims=True)
    return np.where(zero[..., None], n, mixed)
