"""Scenes for screen-space reflections and refraction (issue 28), shared by
tests/test_ssr_cycles.py and bench/ssr_frame.py: Blender scenes built with bpy, each with an
fp64 mask of the pixels that show the effect (from the scene's own geometry, never from a
render).

    mirror_box     a mirror sphere beside a red diffuse box under ``forest`` (the issue's case)
    glass_wall     a glass sphere in front of a wall, red on the left, blue on the right
    glossy_floor   a metal floor of roughness 0.2 under a red diffuse box
    lone_mirror    a mirror sphere alone under the probe: nothing on screen to reflect
"""
from __future__ import annotations

import bpy
import numpy as np

import scenes.cycles_reference as cr

BOX_CENTER = np.array([1.45, -0.9, -0.2])
BOX_HALF = np.array([0.3, 0.3, 0.8])
MIRROR_CAMERA = (0.0, -6.5, 0.0)  # back from cycles_reference's, so the box is on screen whole
RED = (0.8, 0.05, 0.04)


def _material(name, kind, color=(1.0, 1.0, 1.0), roughness=0.0):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    if kind == "DIFFUSE":
        bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Color"].default_value = tuple(color) + (1.0,)
        bsdf.inputs["Roughness"].default_value = 0.0
    elif kind == "METAL":
        bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
        bsdf.inputs["Base Color"].default_value = tuple(color) + (1.0,)
        bsdf.inputs["Metallic"].default_value = 1.0
        bsdf.inputs["Roughness"].default_value = roughness
    else:
        return cr._sphere_material(kind)
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _box(scene, name, center, half, mat):
    me = bpy.data.meshes.new(name)
    c, h = np.asarray(center, float), np.asarray(half, float)
    verts = [tuple(c + h * np.array([sx, sy, sz])) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    me.from_pydata(verts, [], faces)
    me.materials.append(mat)
    obj = bpy.data.objects.new(name, me)
    scene.collection.objects.link(obj)
    return obj


def _quad(scene, name, corners, mat):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(p) for p in corners], [], [(0, 1, 2, 3)])
    me.materials.append(mat)
    obj = bpy.data.objects.new(name, me)
    scene.collection.objects.link(obj)
    return obj


def camera_rays(scene, w: int, h: int):
    """(origin (3,), unit directions (h, w, 3) through the pixel centres, rows bottom-up)."""
    cam = scene.camera
    sx = cr.SENSOR_MM
    sy = cr.SENSOR_MM * h / w
    x = ((np.arange(w) + 0.5) / w - 0.5) * sx
    y = ((np.arange(h) + 0.5) / h - 0.5) * sy
    xx, yy = np.meshgrid(x, y)
    local = np.stack([xx, yy, np.full_like(xx, -cr.FOCAL_MM)], -1)
    m = np.array(cam.matrix_basis, np.float64)
    d = local @ m[:3, :3].T
    return m[:3, 3], d / np.linalg.norm(d, axis=-1, keepdims=True)


def sphere_hit(o, d, center=(0.0, 0.0, 0.0), radius=1.0):
    """Distance along each ray to the sphere (inf for a miss)."""
    oc = np.asarray(o, float) - np.asarray(center, float)
    b = d @ oc if oc.ndim == 1 else np.sum(d * oc, -1)
    c = (oc @ oc if oc.ndim == 1 else np.sum(oc * oc, -1)) - radius * radius
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc > 0) & (t > 1e-9), t, np.inf)


def box_hit(o, d, center, half):
    """Distance along each ray (origins (..., 3) or (3,)) to the axis-aligned box (inf: miss)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0 = (center - half - o) * inv
        t1 = (center + half - o) * inv
    tn = np.max(np.minimum(t0, t1), -1)
    tf = np.min(np.maximum(t0, t1), -1)
    return np.where((tf >= np.maximum(tn, 0.0)) & (tn > 1e-6), tn, np.inf)


def mirror_box(w: int = 128, h: int = 128, hdri: str = "forest.exr"):
    """The mirror sphere (cycles_reference's) with the red box beside it -> (scene, masks):
    ``reflected_box``: sphere pixels whose mirror ray hits the box first (fp64); ``sphere_rest``:
    the other sphere pixels; ``box``: the box seen directly."""
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "MIRROR", w, h, name="hdribl_ssr_mirror_box")
    _box(scene, "RedBox", BOX_CENTER, BOX_HALF, _material("ssr_red", "DIFFUSE", RED))
    scene.camera.location = MIRROR_CAMERA
    o, d = camera_rays(scene, w, h)
    ts = sphere_hit(o, d)
    tb = box_hit(o, d, BOX_CENTER, BOX_HALF)
    sphere = np.isfinite(ts) & (ts < tb)
    p = o + np.where(np.isfinite(ts), ts, 0.0)[..., None] * d
    n = p / np.linalg.norm(p, axis=-1, keepdims=True)
    r = d - 2.0 * np.sum(d * n, -1, keepdims=True) * n
    refl = np.isfinite(box_hit(p + 1e-6 * n, r, BOX_CENTER, BOX_HALF))
    return scene, {"reflected_box": sphere & refl, "sphere_rest": sphere & ~refl,
                   "box": np.isfinite(tb) & (tb < ts)}


WALL_Y = 2.5


def glass_wall(w: int = 128, h: int = 128, hdri: str = "forest.exr"):
    """A glass sphere (radius 1 at the origin, IOR 1.5) before a wall at y = WALL_Y: red for
    x < 0, blue for x > 0, 8 x 8 -> (scene, masks): ``glass``: sphere pixels whose refracted ray
    through both interfaces hits the wall (fp64)."""
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "GLASS", w, h, name="hdribl_ssr_glass_wall")
    y = WALL_Y
    _quad(scene, "WallRed", [(-4, y, -4), (0, y, -4), (0, y, 4), (-4, y, 4)], _material("ssr_wall_r", "DIFFUSE", RED))
    _quad(scene, "WallBlue", [(0, y, -4), (4, y, -4), (4, y, 4), (0, y, 4)],
          _material("ssr_wall_b", "DIFFUSE", (0.05, 0.1, 0.8)))
    o, d = camera_rays(scene, w, h)
    ts = sphere_hit(o, d)
    hit = np.isfinite(ts)
    p = o + np.where(hit, ts, 0.0)[..., None] * d
    n = p / np.linalg.norm(p, axis=-1, keepdims=True)
    t1 = _refract(d, n, 1.0 / 1.5)
    # the exit: the chord of the unit sphere from p along t1
    t_exit = -2.0 * np.sum(p * t1, -1)
    q = p + t_exit[..., None] * t1
    m = q / np.linalg.norm(q, axis=-1, keepdims=True)
    t2 = _refract(t1, -m, 1.5)
    ok = hit & np.all(np.isfinite(t2), -1) & (np.linalg.norm(t2, axis=-1) > 0.5)
    with np.errstate(divide="ignore", invalid="ignore"):
        tw = (y - q[..., 1]) / t2[..., 1]
        xw = q[..., 0] + tw * t2[..., 0]
        zw = q[..., 2] + tw * t2[..., 2]
    wall = ok & (tw > 0) & (np.abs(xw) < 4) & (np.abs(zw) < 4) & (np.abs(xw) > 0.15)
    return scene, {"glass": wall}


def _refract(d, n, eta):
    c = -np.sum(d * n, -1, keepdims=True)
    k = 1.0 - eta * eta * (1.0 - c * c)
    t = eta * d + (eta * c - np.sqrt(np.maximum(k, 0.0))) * n
    return np.where(k >= 0, t, np.nan)


FLOOR_Z = -1.0


def glossy_floor(w: int = 128, h: int = 96, hdri: str = "forest.exr", roughness: float = 0.2):
    """A metal floor (Principled, metallic 1, grey 0.9, ``roughness``) at z = FLOOR_Z with the
    red box standing on it, the camera raised and tilted down -> (scene, masks):
    ``reflected_box``: floor pixels whose mirror ray hits the box (fp64)."""
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "MIRROR", w, h, name="hdribl_ssr_glossy_floor")
    sphere, = [ob for ob in scene.objects if ob.type == "MESH"]
    bpy.data.objects.remove(sphere)
    center, half = np.array([0.0, 1.0, FLOOR_Z + 0.6]), np.array([0.5, 0.5, 0.6])
    _box(scene, "RedBox", center, half, _material("ssr_red_f", "DIFFUSE", RED))
    _quad(scene, "Floor", [(-6, -6, FLOOR_Z), (6, -6, FLOOR_Z), (6, 8, FLOOR_Z), (-6, 8, FLOOR_Z)],
          _material("ssr_floor", "METAL", (0.9, 0.9, 0.9), roughness))
    scene.camera.location = (0.0, -4.0, 0.6)
    scene.camera.rotation_euler = (np.pi / 2 - 0.2, 0.0, 0.0)
    o, d = camera_rays(scene, w, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = (FLOOR_Z - o[2]) / d[..., 2]
    tb = box_hit(o, d, center, half)
    floor = (tf > 0) & (tf < tb) & np.isfinite(tf)
    p = o + np.where(floor, tf, 0.0)[..., None] * d
    r = d * np.array([1.0, 1.0, -1.0])
    refl = np.isfinite(box_hit(p + np.array([0, 0, 1e-6]), r, center, half))
    return scene, {"reflected_box": floor & refl, "floor_rest": floor & ~refl}


def lone_mirror(w: int = 96, h: int = 96, hdri: str = "forest.exr"):
    """cycles_reference's mirror sphere alone: every reflected ray leaves the screen or misses."""
    return cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "MIRROR", w, h, name="hdribl_ssr_lone")
