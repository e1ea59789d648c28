"""Light probes captured from the scene (issue 28, item 3): Blender's Light Probe > Sphere
objects (EEVEE's reflection probes), in fp64. Never imports bpy or gpu.

A sphere probe is a cube map of the scene seen from the probe's position (six 90 degree views,
near / far = the probe's clip start / end), prefiltered like the world probe
(gpu/probe_gpu.py), which surfaces inside its influence read instead of the world probe.

Influence (EEVEE, ``lightprobe_lib.glsl probe_attenuation_cube`` and ``eevee_lightprobes.c``
of Blender 2.8-4.1, which 4.2+ keeps for sphere probes): with the influence matrix
M = (object matrix x scale(influence_distance))^-1 and p = M P the surface point in the
probe's unit frame, the weight is

    ELIPSOID:  w = clamp((1 - |p|) / falloff, 0, 1)
    BOX:       w = min over the axes of clamp((1 - |p_i|) / falloff, 0, 1)

so the influence ends exactly at influence_distance (times the object's scale) and fades in
over the last ``falloff`` fraction of it. Surfaces blend the local probe with the world probe by
w: L = mix(L_world, L_local, w).

Parallax correction (Lagarde & Zanuttini 2012, "Local image-based lighting with parallax-
corrected cubemaps"; EEVEE ``probe_evaluate_cube``): a reflection ray P + t R (world) is
intersected with the parallax volume, the unit sphere or box in the frame of
Mp = (object matrix x scale(parallax distance))^-1 (the influence distance and type unless
``use_custom_parallax``). Mp is affine, so the ray's parameter t is the same in both frames:
with o = Mp P, r = Mp R (not normalised),

    sphere:  |o + t r|^2 = 1  ->  t = (-b + sqrt(b^2 - a c)) / a,  a = r.r, b = o.r, c = o.o - 1
    box:     t = min over the axes of max((1 - o_i) / r_i, (-1 - o_i) / r_i)   (the exit face)

and the cube is read in the direction of the hit point seen from the probe,
d = P + t R - C. From inside the volume (c < 0) a hit always exists; from outside the larger
root is taken as EEVEE does (behind-the-volume rays clamp to t >= 0: d = P - C + ...). For rough
reflections EEVEE moves d back towards R as roughness grows: d' = mix(d, R, f^2),
f = clamp(2 roughness - 1, 0, 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene_data import CameraData, look_at_view, perspective_matrix

INFLUENCE_TYPES = ("ELIPSOID", "BOX")  # Blender's spelling (LightProbe.influence_type)
RESOLUTIONS = (64, 128, 256, 512)  # face sizes of a capture (scene.hdribl.light_probe_resolution)
DEFAULT_RESOLUTION = 128


@dataclass(frozen=True)
class LocalProbe:
    """One Light Probe > Sphere object (bridge/light_probes.py from its LightProbe data)."""

    name: str
    matrix: tuple  # object -> world, 16 floats row-major (hashable)
    influence_type: str = "ELIPSOID"
    influence_distance: float = 2.5
    falloff: float = 0.2
    clip_start: float = 0.8
    clip_end: float = 20.0
    parallax_type: str = "ELIPSOID"  # the influence's unless use_custom_parallax
    parallax_distance: float = 2.5
    intensity: float = 1.0  # the capture's radiance scale (LightProbe.intensity where it exists)

    @property
    def world(self) -> np.ndarray:
        return np.asarray(self.matrix, np.float64).reshape(4, 4)

    @property
    def position(self) -> np.ndarray:
        return self.world[:3, 3].copy()

    def influence_matrix(self) -> np.ndarray:
        """World -> the influence's unit frame, (object matrix x scale(influence_distance))^-1."""
        return _unit_frame(self.world, self.influence_distance)

    def parallax_matrix(self) -> np.ndarray:
        return _unit_frame(self.world, self.parallax_distance)

    def is_valid(self) -> bool:
        """A probe that can be captured and read: finite, invertible, positive distances."""
        m = self.world
        return bool(np.isfinite(m).all() and abs(np.linalg.det(m[:3, :3])) > 1e-12
                    and self.influence_distance > 0.0 and self.parallax_distance > 0.0
                    and 0.0 < self.clip_start < self.clip_end and self.influence_type in INFLUENCE_TYPES
                    and self.parallax_type in INFLUENCE_TYPES)


@dataclass(frozen=True)
class LightProbeSettings:
    """scene.hdribl's light-probe settings and the frame's sphere probes (None in FrameData: off)."""

    probes: tuple = ()  # LocalProbe
    resolution: int = DEFAULT_RESOLUTION  # face size of each capture
    auto_update: bool = True  # re-capture when something in a probe's range changed; False: keep the bake
    bake_token: int = 0  # scene.hdribl.light_probe_bake: a new value forces a capture (Bake operator)


def _unit_frame(world: np.ndarray, distance: float) -> np.ndarray:
    s = np.diag([distance, distance, distance, 1.0])
    return np.linalg.inv(world @ s)


def _local(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def influence_weight(probe: LocalProbe, points: np.ndarray) -> np.ndarray:
    """The blend weight w of the local probe at world points (..., 3) (module docstring)."""
    p = _local(probe.influence_matrix(), points)
    k = 1.0 / max(float(probe.falloff), 1e-8)
    if probe.influence_type == "BOX":
        return np.clip((1.0 - np.abs(p)) * k, 0.0, 1.0).min(axis=-1)
    return np.clip((1.0 - np.linalg.norm(p, axis=-1)) * k, 0.0, 1.0)


def intersect_unit_sphere(o: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The larger root t of |o + t r| = 1 (0 where the line misses: no correction)."""
    a = np.sum(r * r, -1)
    b = np.sum(o * r, -1)
    c = np.sum(o * o, -1) - 1.0
    disc = b * b - a * c
    t = (-b + np.sqrt(np.maximum(disc, 0.0))) / np.maximum(a, 1e-300)
    return np.where(disc >= 0.0, np.maximum(t, 0.0), 0.0)


def intersect_unit_box(o: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The exit parameter t of the line o + t r from the box [-1, 1]^3 (the nearest exit plane)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(np.abs(r) > 1e-30, r, 1e-30)
        t = np.maximum((1.0 - o) / safe, (-1.0 - o) / safe)
    return np.maximum(t.min(axis=-1), 0.0)


def parallax_direction(probe: LocalProbe, points: np.ndarray, dirs: np.ndarray,
                       roughness: float = 0.0) -> np.ndarray:
    """The (unnormalised) cube direction a surface at ``points`` reads for rays ``dirs``
    (module docstring: hit point of the parallax volume minus the probe's position)."""
    m = probe.parallax_matrix()
    p = np.asarray(points, np.float64)
    d = np.asarray(dirs, np.float64)
    o = _local(m, p)
    r = d @ m[:3, :3].T
    t = intersect_unit_box(o, r) if probe.parallax_type == "BOX" else intersect_unit_sphere(o, r)
    hit = p + d * t[..., None] - probe.position
    f = np.clip(2.0 * roughness - 1.0, 0.0, 1.0)
    return hit + (d - hit) * (f * f)


# --- capture -------------------------------------------------------------------------------------
# The six views of a capture: the axis each looks along and its up vector. Any set of six 90
# degree views that cover the sphere works (faces_to_latlong reads them through their own
# matrices); these avoid an up vector parallel to the view.
FACE_VIEWS = (((1, 0, 0), (0, 0, 1)), ((-1, 0, 0), (0, 0, 1)), ((0, 1, 0), (0, 0, 1)),
              ((0, -1, 0), (0, 0, 1)), ((0, 0, 1), (0, 1, 0)), ((0, 0, -1), (0, 1, 0)))


def face_cameras(probe: LocalProbe, size: int) -> list[CameraData]:
    """The six CameraData of a capture at the probe's position: 90 degrees, square, the probe's
    clip distances."""
    eye = probe.position
    proj = perspective_matrix(np.pi / 2.0, 1.0, float(probe.clip_start), float(probe.clip_end))
    return [CameraData(view=look_at_view(eye, eye + np.asarray(f, np.float64), up), projection=proj,
                       width=int(size), height=int(size)) for f, up in FACE_VIEWS]


def faces_to_latlong(faces: list, cameras: list, height: int) -> np.ndarray:
    """A latitude-longitude image (height x 2 height x 3, rows top-first, core/cubemap.py's
    mapping) of six captured faces ((n, n, >=3) arrays, rows bottom-up as read back), each
    seen through its camera: every texel's direction is projected into the face it lies in
    most (the largest dot with the view axis) and read bilinearly there."""
    from .cubemap import equirect_texel_dirs

    d = equirect_texel_dirs(height, 2 * height)
    out = np.zeros(d.shape, np.float64)
    forward = np.array([-np.asarray(c.view, np.float64)[2, :3] for c in cameras])
    best = np.argmax(d @ forward.T, axis=-1)
    for k, (img, cam) in enumerate(zip(faces, cameras)):
        sel = best == k
        if not sel.any():
            continue
        c = d[sel] @ np.asarray(cam.view, np.float64)[:3, :3].T
        w = np.maximum(-c[:, 2], 1e-12)
        x, y = c[:, 0] / w, c[:, 1] / w  # NDC in [-1, 1] (90 degrees: tan 45 = 1)
        out[sel] = _bilinear(np.asarray(img, np.float64)[..., :3], (x + 1.0) * 0.5, (y + 1.0) * 0.5)
    return out


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear read of ``img`` (rows bottom-up) at u, v in [0, 1], texel centres at (i + .5) / n,
    clamped at the borders."""
    h, w = img.shape[:2]
    x = np.clip(u * w - 0.5, 0.0, w - 1.0)
    y = np.clip(v * h - 0.5, 0.0, h - 1.0)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bot = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
    return top * (1 - fy) + bot * fy


def instance_in_range(probe: LocalProbe, box_min: np.ndarray, box_max: np.ndarray) -> bool:
    """Whether a world-space box comes within the probe's clip_end (what a capture can see)."""
    c = probe.position
    nearest = np.clip(c, box_min, box_max)
    return bool(np.linalg.norm(nearest - c) <= probe.clip_end)


def best_probe(probes: tuple, point: np.ndarray) -> tuple[int, float]:
    """(index, weight) of the probe with the largest influence weight at ``point`` (-1, 0 for none)."""
    best, wbest = -1, 0.0
    for i, p in enumerate(probes):
        w = float(influence_weight(p, np.asarray(point, np.float64)))
        if w > wbest:
            best, wbest = i, w
    return best, wbest


def block(probe: LocalProbe) -> np.ndarray:
    """The LocalProbeBlock (std140 float32) the mesh shader reads (shaders/material/local_probe.glsl):
    the influence and parallax matrices (column-major), the probe's position, then
    (1 / falloff, influence is a box, parallax is a box, 0)."""
    infl = probe.influence_matrix().astype(np.float32)
    par = probe.parallax_matrix().astype(np.float32)
    pos = np.array(list(probe.position) + [1.0], np.float32)
    params = np.array([1.0 / max(float(probe.falloff), 1e-8), float(probe.influence_type == "BOX"),
                       float(probe.parallax_type == "BOX"), 0.0], np.float32)
    return np.concatenate([infl.T.ravel(), par.T.ravel(), pos, params])

