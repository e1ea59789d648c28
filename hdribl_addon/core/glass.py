"""Glass seen through both of its surfaces (GLASS, glass_model 'TWO_INTERFACE'), fp64: the
reference of shaders/material/glass_two.glsl.

Model (Wyman, "An Approximate Image-Space Approach for Interactive Refraction", SIGGRAPH 2005):
the eye ray v meets the front surface at P (normal n, air -> ior), is reflected (r1) and
refracted (t1 = refract(v, n, 1/ior)); t1 leaves the mesh at the exit point E = P + d t1 on a
back face (outward normal m), where it is refracted again (t2 = refract(t1, -m, ior/1)) or
internally reflected (r2 = reflect(t1, -m)). With Fresnel's term at both surfaces (F1 air ->
glass at cos θi = -n·v, F2 glass -> air at cos θ2 = m·t1):

    L = F1 L(r1) + (1 - F1) color [(1 - F2) L(t2) + F2 L2]

L2, the internally reflected light, is followed for one more chord through the *local
sphere* of the exit (the sphere tangent to the back face at E whose chord along t1 has the
exit's angle): a chord of a sphere meets the surface again at the same angle, and the next
exit normal is m2 = m + 2 cos θ2 r2 (unit: |m|² + 4 c m·r2 + 4 c² = 1 with m·r2 = -c), so
L2 = (1 - F2) L(t3) + F2 L(reflect(r2, -m2)), t3 = refract(r2, -m2, ior): the light still
inside after two internal reflections is looked up along its direction. Every weight is a
Fresnel split, so the weights sum to 1 (energy is conserved). Under total internal reflection
at E (not possible for a sphere entered from air; possible for other shapes) F2 = 1 and L2 is
the probe along r2.

Measured against Cycles (Glass BSDF, 128 spp, unit sphere of scenes/cycles_reference.py,
96 x 96, inside radius 0.9 of its disc): this model evaluated exactly on the sphere has a
median error of 1.0 % (interior.exr) / 1.8 % (courtyard.exr) and ratios 0.999 / 0.999; looking
L2 up along r2 instead (no second chord) 6.3 % / 8.4 %, ratios 0.882 / 1.018; following 8
internal reflections instead of 2 changes little (1.0 % / 1.7 %): two are enough. ``color``
tints the transmitted path once, as the single-interface model (core/brdf.py glass) does.

The GPU finds E in image space: a back-face pass stores the outward normal of the nearest
back face per pixel and its distance s along the pixel's eye ray (:func:`back_face_distance`;
one RGBA32F texel, so one texture serves the normal, the distance and the coverage), and d is
iterated as d <- |B(P + d t1) - P| (B: the back-face point in the pixel where X = P + d t1
projects, rebuilt as :func:`back_face_point` on the eye ray through X), from d_V = |B(pixel) - P|
(Wyman's distance along the view ray). Where the bilinear footprint is fully covered the
normal and s are interpolated (B then lies on the ray through X, as the interpolated position
of the four texels' points does to second order in the texel spacing); elsewhere the nearest
texel's are used. For a sphere the exit is known exactly:
|P + d t1 - c| = r with P on the sphere gives d = -2 (P - c)·t1 = 2 r cos θt, which
:func:`sphere_exit_distance` returns and the tests compare with. Measured (unit sphere seen from
distance 4, 201 x 201 rays, scripts not kept): the iteration's relative error in d after 8
steps is 2e-10 median, 1.4e-3 max (near the silhouette, where it converges slowest).
"""
from __future__ import annotations

import numpy as np

from . import brdf, fresnel

GLASS_MODELS = ("TWO_INTERFACE", "SINGLE")
EXIT_STEPS = 8  # shaders/material/glass_two.glsl GLASS_EXIT_STEPS: fixed-point steps of the exit search
# the back-face pass's distance where no back face was drawn (shaders/material/glass_two.glsl
# GLASS_BACK_EMPTY): any bilinear weight above ~1e-15 on such a texel lifts the interpolated
# distance above 1e15, far above any scene distance, so one read says whether all four
# texels are covered
BACK_EMPTY = 1e30


def _f64(x):
    return np.asarray(x, dtype=np.float64)


def transmission_roughness(roughness, ior, two_interface: bool = True):
    """The roughness whose GGX reflection lobe is as wide as the light transmitted by rough
    glass of ``roughness`` (what rough glass's transmitted lookups read, GLASS_ROUGH).

    A microfacet tilted by δ turns a reflected ray by 2δ but a refracted one by much less: into
    the glass by δ (1 - 1/η), which the exit (nearly normal) magnifies by η, so δ (η - 1) in
    air; out of the glass by δ (η - 1) too (small angles, Snell linearised). Two independent
    rough interfaces spread the light by √2 (η - 1) δ, one by (1 - 1/η) δ, against 2 δ for the
    reflection; the lobe width of GGX grows with α = roughness², so the transmitted lookups use
    α_t = k α, roughness_t = √k roughness, k = √2 (η - 1) / 2 (two interfaces) or (1 - 1/η) / 2
    (one), clamped to [0, 1].
    """
    eta = np.maximum(_f64(ior), 1.0)
    k = np.sqrt(2.0) * (eta - 1.0) / 2.0 if two_interface else (1.0 - 1.0 / eta) / 2.0
    return np.clip(np.sqrt(np.minimum(k, 1.0)) * _f64(roughness), 0.0, 1.0)[()]


def thin_walled(v, n, color, ior, radiance, exact: bool = False, transmitted=None):
    """Thin-walled glass (an open surface: a window pane of no thickness, glTF's default for
    transmission): radiance towards the eye (..., 3) for eye rays v on a surface of normal n
    (the eye's side). The light passes two parallel interfaces without a net bend; summing the
    pane's internal reflections (incoherently, F at the incidence angle at both interfaces,
    Stokes 1862) gives R = F + F (1 − F)² / (1 − F²) = 2F / (1 + F) and T = (1 − F)² / (1 − F²)
    = (1 − F) / (1 + F), R + T = 1; the colour tints the transmission once (Cycles' Principled
    tints each interface by its square root):  L = R L(reflect(v, n)) + T color L(v).
    ``transmitted``: what the transmitted lookup reads (rough glass), default ``radiance``."""
    v, n = _f64(v), _f64(n)
    through = radiance if transmitted is None else transmitted
    f = brdf.fresnel_term(brdf.cos_incident(v, n), 1.0, ior, exact)[..., None]
    return 2.0 * f / (1.0 + f) * radiance(fresnel.reflect(v, n)) + (1.0 - f) / (1.0 + f) * _f64(color) * through(v)


def back_face_distance(b, eye, orthographic: bool = False):
    """What the back-face pass stores for a back-face point b (..., 3): its distance |b - eye|
    from the eye (perspective), or b.k along the unit view direction k = ``eye``
    (orthographic) (shaders/material/glass_back_frag.glsl)."""
    b, eye = _f64(b), _f64(eye)
    if orthographic:
        return np.sum(b * eye, -1)
    return np.linalg.norm(b - eye, axis=-1)


def back_face_point(x, s, eye, orthographic: bool = False):
    """The point at stored distance s (:func:`back_face_distance`) on the eye ray through the
    world point x: eye + s (x - eye) / |x - eye| (perspective), or x + (s - x.k) k
    (orthographic, k = ``eye`` the unit view direction) (shaders/material/glass_two.glsl
    glass_back_point)."""
    x, s, eye = _f64(x), _f64(s)[..., None], _f64(eye)
    if orthographic:
        return x + (s - np.sum(x * eye, -1, keepdims=True)) * eye
    ray = x - eye
    return eye + s * ray / np.linalg.norm(ray, axis=-1, keepdims=True)


def back_face_rect(boxes, viewproj, width: int, height: int, margin: int = 2):
    """The pixels the back-face pass clears and draws, (x0, y0, x1, y1) (x1, y1 exclusive): the
    union of the bounding boxes ``boxes`` ((lo, hi) in object space, model matrix) projected
    with ``viewproj`` into a ``width`` x ``height`` target, grown by ``margin`` pixels and
    clipped to it; the whole target when a box reaches to or behind the eye's plane (clip
    w <= 0, where projecting its corners says nothing), (0, 0, 0, 0) when none is in view. A
    fragment's centre lies inside its triangle's projection, which lies inside its box's: no
    drawn pixel is outside the rect without its margin."""
    vp = _f64(viewproj)
    x0, y0, x1, y1 = np.inf, np.inf, -np.inf, -np.inf
    for (lo, hi), model in boxes:
        lo, hi = _f64(lo), _f64(hi)
        corners = np.array([[(hi if i & 1 else lo)[0], (hi if i & 2 else lo)[1], (hi if i & 4 else lo)[2], 1.0]
                            for i in range(8)])
        c = corners @ (vp @ _f64(model)).T
        if not np.isfinite(c).all() or (c[:, 3] <= 1e-9).any():
            return 0, 0, int(width), int(height)
        x = (c[:, 0] / c[:, 3] * 0.5 + 0.5) * width
        y = (c[:, 1] / c[:, 3] * 0.5 + 0.5) * height
        x0, x1 = min(x0, x.min()), max(x1, x.max())
        y0, y1 = min(y0, y.min()), max(y1, y.max())
    if not np.isfinite([x0, y0, x1, y1]).all():
        return 0, 0, 0, 0
    rx0, ry0 = max(int(np.floor(x0)) - margin, 0), max(int(np.floor(y0)) - margin, 0)
    rx1, ry1 = min(int(np.ceil(x1)) + margin, int(width)), min(int(np.ceil(y1)) + margin, int(height))
    if rx1 <= rx0 or ry1 <= ry0:
        return 0, 0, 0, 0
    return rx0, ry0, rx1, ry1


def sphere_exit_distance(p, t, center, radius):
    """Distance d from a point p on the sphere (center, radius) along the unit direction t
    (pointing inside) to where it leaves the sphere: d = -2 (p - c)·t = 2 r cos θt."""
    return np.maximum(-2.0 * np.sum((_f64(p) - _f64(center)) * _f64(t), -1), 0.0)


def two_interface(v, n, t1, m, color, ior, radiance, exact: bool = False, transmitted=None):
    """Radiance towards the eye (..., 3) for eye rays v hitting the front surface (normal n,
    from air), refracted into t1 and leaving through a back face of outward normal m (module
    docstring). ``transmitted``: what the transmitted lookups read (rough glass: the
    prefiltered radiance at :func:`transmission_roughness`), default ``radiance``. Returns
    (L, F1, F2)."""
    v, n, t1, m = _f64(v), _f64(n), _f64(t1), _f64(m)
    reflected, radiance = radiance, (radiance if transmitted is None else transmitted)
    cos_i = brdf.cos_incident(v, n)
    f1 = brdf.fresnel_term(cos_i, 1.0, ior, exact)[..., None]
    lr = reflected(fresnel.reflect(v, n))
    inner_n = -m  # the exit surface's normal on the ray's side
    cos_2 = brdf.cos_incident(t1, inner_n)
    f2 = brdf.fresnel_term(cos_2, ior, 1.0, exact)
    t2 = fresnel.refract(t1, inner_n, ior)
    tir = np.all(t2 == 0.0, axis=-1)
    f2 = np.where(tir, 1.0, f2)[..., None]
    t2 = np.where(tir[..., None], t1, t2)  # any direction: its weight 1 - F2 is 0
    r2 = fresnel.reflect(t1, inner_n)
    # the next chord of the local sphere: the same angle again, m2 = m + 2 cos θ2 r2
    m2 = m + 2.0 * cos_2[..., None] * r2
    t3 = fresnel.refract(r2, -m2, ior)
    t3 = np.where(tir[..., None], r2, t3)  # TIR at E: the light stays inside, seen along r2
    l2 = np.where(tir[..., None], radiance(r2),
                  (1.0 - f2) * radiance(t3) + f2 * radiance(fresnel.reflect(r2, -m2)))
    inner = (1.0 - f2) * radiance(t2) + f2 * l2
    return f1 * lr + (1.0 - f1) * _f64(color) * inner, f1[..., 0], f2[..., 0]


def sphere(origin, dirs, center, radius, color, ior, radiance, exact: bool = False, transmitted=None):
    """The analytic two-interface glass sphere: for eye rays origin + s dirs (unit (..., 3);
    one origin (3,) or one per ray, as an orthographic camera's), (hit mask, L (..., 3)) with
    L as :func:`two_interface` and the exact exit point. Rays that miss (or start inside) have
    hit False and L 0."""
    o, d, c = _f64(origin), _f64(dirs), _f64(center)
    oc = o - c
    b = np.sum(d * oc, -1)
    q = np.sum(oc * oc, -1) - radius * radius
    disc = b * b - q
    hit = (disc > 0.0) & (q > 0.0) & (b < 0.0)
    s = -b - np.sqrt(np.where(hit, disc, 0.0))
    p = o + s[..., None] * d
    n = (p - c) / radius
    t1 = fresnel.refract(d, n, 1.0 / float(ior))
    e = p + sphere_exit_distance(p, t1, c, radius)[..., None] * t1
    m = (e - c) / radius
    out = two_interface(d, n, t1, m, color, ior, radiance, exact, transmitted)[0]
    return hit, np.where(hit[..., None], out, 0.0)
