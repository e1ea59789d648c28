"""Screen-space reflections and refraction (issue 28): the fp64 statement of the march in
shaders/material/ssr.glsl.

Never imports bpy or gpu. The scene pass (gpu/ssr.py) copies the frame's HDR colour and its
linear view depth (``linear_depth``) after the opaque draws; a reflecting or refracting
fragment then marches its ray through that depth and reads the colour where it hits, with the
probe as the fallback where it misses or leaves the screen.

The march (McGuire and Mara 2014, "Efficient GPU Screen-Space Ray Tracing", JCGT 3(4): a
perspective-correct walk along the ray's projection in screen space):

    h(t) = VP (x + t d, 1)                       clip position, linear in t
    s(u) = s0 + u (s1 - s0),  s = h.xy / h.w     the projected segment, linear in screen space
    z(u) = lerp(z0 / w0, z1 / w1, u) / lerp(1 / w0, 1 / w1, u)
                                                 the ray's view depth at screen parameter u
                                                 (z / w and 1 / w are affine in screen space)

The segment ends at ``max_distance`` along the ray, earlier where it would come within 10 % of
the eye's plane (w1 >= 0.1 w0), and is clipped to the screen. It is walked in ``steps`` equal
screen steps of at least one pixel. A step hits where the ray has gone behind the depth buffer
by less than the thickness: 0 < z(u) - Z(s(u)) <= thickness + |z(u) - z(u - du)| (the
surface's assumed thickness plus the ray's own depth extent over the step: the model of
McGuire and Mara's section 3, with the step's span standing in for their pixel's). ``refine``
bisection steps then find the crossing between the last two steps. The hit's weight fades
linearly to 0 within ``edge`` (a fraction of the screen) of its border, so a reflection that
leaves the screen blends into the probe with no seam; a miss weighs 0.

Rough surfaces (Stachowiak 2015, "Stochastic Screen-Space Reflections", SIGGRAPH course):
``lobe_rays`` rays per pixel along a fixed set of GGX half-vectors (Hammersley points through
GGX's inverse CDF, ``lobe_directions``), the same set in every pixel and frame, so a still
render has no noise: L = L_probe + sum_i w_i (L_i - L_probe) / N. The weight fades to 0 between
half ``max_roughness`` and ``max_roughness`` (rougher surfaces read only the probe).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_STEPS = 24  # docs/measurements.md, "Screen-space reflections": error against steps
DEFAULT_REFINE = 4
DEFAULT_THICKNESS = 0.25  # metres of surface behind the depth buffer
DEFAULT_MAX_DISTANCE = 50.0  # metres along the ray
EDGE_FADE = 0.08  # fraction of the screen over which a hit fades out at its border
MIN_MAX_ROUGHNESS = 1e-6  # the fade's divisor at least this (a max roughness of 0: no 0 / 0)
DEPTH_BIAS = 1e-4  # relative: a ray must lie this far behind the buffer to hit (no self-hits)
BACKGROUND_DEPTH = 1e30  # the linear depth of a texel no mesh covers (never hit)
# scene.hdribl.ssr_quality -> rays per pixel on a rough surface
QUALITY_RAYS = {"LOW": 1, "MEDIUM": 4, "HIGH": 8}


@dataclass(frozen=True)
class SSRSettings:
    """Screen-space reflections and refraction of one frame (bridge/settings.py ssr_settings;
    FrameData.ssr None: both off)."""

    reflections: bool = True
    refraction: bool = False  # off by default: scene.hdribl.use_ssr_refraction (properties.py)
    steps: int = DEFAULT_STEPS
    refine: int = DEFAULT_REFINE
    thickness: float = DEFAULT_THICKNESS
    max_distance: float = DEFAULT_MAX_DISTANCE
    lobe_rays: int = QUALITY_RAYS["MEDIUM"]
    max_roughness: float = 0.5


def linear_depth(ndc_z, projection) -> np.ndarray:
    """View depth (positive in front of the eye) of an NDC depth in [-1, 1] under the OpenGL
    ``projection`` (perspective or orthographic): clip z = P22 zv + P23, clip w = P32 zv + P33
    (zv the view-space z), so ndc (P32 zv + P33) = P22 zv + P23 and
    zv = (P23 - ndc P33) / (ndc P32 - P22); depth = -zv."""
    p = np.asarray(projection, np.float64)
    n = np.asarray(ndc_z, np.float64)
    return -(p[2, 3] - n * p[3, 3]) / (n * p[3, 2] - p[2, 2])


def lobe_directions(count: int, alpha: float) -> np.ndarray:
    """``count`` GGX half-vectors in the tangent frame (z = normal), (count, 3): Hammersley
    points (i + 0.5) / N, radical inverse of i, through GGX's inverse CDF
    tan^2 theta = alpha^2 xi / (1 - xi) (Walter et al. 2007, eq. 35), phi = 2 pi xi2. One
    ray (count 1) is the normal itself: the mirror direction."""
    if count <= 1:
        return np.array([[0.0, 0.0, 1.0]])
    i = np.arange(count)
    xi1 = (i + 0.5) / count
    xi2 = np.array([_radical_inverse(k) for k in i])
    cos_t = np.sqrt((1.0 - xi1) / (1.0 + (alpha * alpha - 1.0) * xi1))
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * np.pi * xi2
    return np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=1)


def _radical_inverse(k: int) -> float:
    """Van der Corput's base-2 radical inverse of k (the second Hammersley coordinate)."""
    r, f = 0.0, 0.5
    while k:
        r += f * (k & 1)
        k >>= 1
        f *= 0.5
    return r


def roughness_fade(roughness: float, max_roughness: float) -> float:
    """The SSR weight of a surface of ``roughness``: 1 below max/2, 0 above max, linear between;
    the shader divides by max(max_roughness, MIN_MAX_ROUGHNESS) (gpu/ssr.py SSRPass.block), so a
    max of 0 keeps the perfectly smooth surfaces only."""
    m = max(float(max_roughness), MIN_MAX_ROUGHNESS)
    return float(np.clip(2.0 - 2.0 * roughness / m, 0.0, 1.0))


def edge_weight(uv) -> float:
    """1 inside the screen, falling linearly to 0 within EDGE_FADE of its border."""
    e = min(uv[0], uv[1], 1.0 - uv[0], 1.0 - uv[1])
    return float(np.clip(e / EDGE_FADE, 0.0, 1.0))


@dataclass
class Hit:
    hit: bool
    uv: tuple  # where the ray was found, in [0, 1]^2 of the screen (the hit texel's colour)
    weight: float  # edge fade (0 for a miss)
    depth: float  # the ray's view depth there


def march(x, d, viewproj, depth_row, depth_map, settings: SSRSettings) -> Hit:
    """The ray x + t d (world space, d unit) through ``depth_map`` ((h, w) linear view depth,
    rows bottom-up as the GPU's texture; BACKGROUND_DEPTH where nothing is), projected by
    ``viewproj``; ``depth_row``: world -> view depth, depth = row . (p, 1). The shader's
    ssr_march, step for step, in fp64."""
    vp = np.asarray(viewproj, np.float64)
    row = np.asarray(depth_row, np.float64)
    x = np.asarray(x, np.float64)
    d = np.asarray(d, np.float64)
    hgt, wid = depth_map.shape
    size = np.array([wid, hgt], np.float64)
    h0 = vp @ np.append(x, 1.0)
    hd = vp @ np.append(d, 0.0)
    z0 = row @ np.append(x, 1.0)
    zd = row[:3] @ d
    length = settings.max_distance
    if hd[3] < 0.0:
        length = min(length, 0.9 * h0[3] / -hd[3])
    h1 = h0 + length * hd
    z1 = z0 + length * zd
    s0, s1 = h0[:2] / h0[3], h1[:2] / h1[3]
    ds = s1 - s0
    u_max = 1.0
    for a in range(2):
        if ds[a] > 0.0:
            u_max = min(u_max, (1.0 - s0[a]) / ds[a])
        elif ds[a] < 0.0:
            u_max = min(u_max, (-1.0 - s0[a]) / ds[a])
    full_px = float(np.linalg.norm(ds * 0.5 * size))
    du = max(u_max / settings.steps, 1.0 / max(full_px, 1e-30))
    k0, k1 = 1.0 / h0[3], 1.0 / h1[3]

    def at(u):
        z = (z0 * k0 + u * (z1 * k1 - z0 * k0)) / (k0 + u * (k1 - k0))
        uv = (s0 + u * ds) * 0.5 + 0.5
        p = np.clip(np.floor(uv * size).astype(int), 0, [wid - 1, hgt - 1])
        return z, uv, float(depth_map[p[1], p[0]])

    z_prev = z0
    for i in range(1, settings.steps + 1):
        u = i * du
        if u > u_max:
            break
        z, uv, zs = at(u)
        if z - zs > DEPTH_BIAS * zs and z - zs <= settings.thickness + abs(z - z_prev):
            lo, hi = u - du, u
            for _ in range(settings.refine):
                mid = 0.5 * (lo + hi)
                zm, _uvm, zsm = at(mid)
                if zm - zsm > DEPTH_BIAS * zsm:
                    hi = mid
                else:
                    lo = mid
            z, uv, _zs = at(hi)
            return Hit(True, (float(uv[0]), float(uv[1])), edge_weight(uv), float(z))
        z_prev = z
    return Hit(False, (0.0, 0.0), 0.0, 0.0)
