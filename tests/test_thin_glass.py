"""Thin-walled glass (issue 27: car windows, open single-sided meshes): an open mesh's
two-interface glass is drawn as a pane of no thickness (core/glass.py thin_walled,
shaders/material/glass_thin.glsl). fp64: the pane's series of internal reflections; open-edge
detection (core/culling.py has_open_edges); against Cycles in the same process: the open pane
in hdribl, and in Cycles the pane made a closed slab 2 mm thick (a Solidify modifier: what a
thin window is), the scene camera of tests/test_materials_cycles.py."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

from scenes import cycles_reference as cr
from hdribl_addon.core import brdf, culling
from hdribl_addon.core import glass as core_glass
from test_materials_cycles import SIZE, _hdribl_render_plain

HDRI = "courtyard.exr"
SAMPLES = 64
ROTATION = (math.pi / 2, 0.0, math.radians(40.0))  # facing the camera, then turned 40° about Z
HALF = 1.2  # the pane's half size


@pytest.mark.parametrize("cos_i", [1.0, 0.6, 0.2])
def test_thin_pane_is_the_series_of_its_reflections(cos_i):
    """R = F + (1 − F)² Σ F^(2k+1), T = (1 − F)² Σ F^(2k) (every internal bounce, summed
    explicitly) is what thin_walled gives in a world that is 1 behind and 0 in front; R + T = 1."""
    f = float(brdf.fresnel_term(np.array(cos_i), 1.0, 1.5))
    k = np.arange(200)
    r_series = f + (1 - f) ** 2 * np.sum(f ** (2 * k + 1))
    t_series = (1 - f) ** 2 * np.sum(f ** (2 * k))
    v = np.array([[math.sqrt(1 - cos_i ** 2), 0.0, -cos_i]])
    n = np.array([[0.0, 0.0, 1.0]])
    behind = lambda d: np.where(d[..., 2:3] < 0.0, 1.0, 0.0) * np.ones(3)
    front = lambda d: np.where(d[..., 2:3] > 0.0, 1.0, 0.0) * np.ones(3)
    t = core_glass.thin_walled(v, n, (1.0, 1.0, 1.0), 1.5, behind)[0, 0]
    r = core_glass.thin_walled(v, n, (1.0, 1.0, 1.0), 1.5, front)[0, 0]
    assert t == pytest.approx(t_series, rel=1e-12) and r == pytest.approx(r_series, rel=1e-12)
    assert r + t == pytest.approx(1.0, abs=1e-12)


def test_open_edges():
    plane = np.array([[0, 1, 2], [0, 2, 3]])
    tetra = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert culling.has_open_edges(plane) and not culling.has_open_edges(tetra)
    assert not culling.has_open_edges(np.zeros((0, 3), int))


def _pane_mesh():
    me = bpy.data.meshes.new("hdribl_thin_pane")
    h = HALF
    me.from_pydata([(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)], [], [(0, 1, 2, 3)])
    me.update()
    return me


def _pane_pixels():
    """Pixels whose eye ray meets the pane within 0.85 of its half size (no edge pixels)."""
    dirs = cr.camera_ray_dirs(SIZE, SIZE)
    rot = np.array(__import__("mathutils").Euler(ROTATION, "XYZ").to_matrix())
    o = np.asarray(cr.CAMERA_LOCATION, np.float64)
    nw = rot @ np.array([0.0, 0.0, 1.0])
    t = -(o @ nw) / (dirs @ nw)
    local = (o + t[..., None] * dirs) @ rot
    return (t > 0) & (np.abs(local[..., 0]) < 0.85 * HALF) & (np.abs(local[..., 1]) < 0.85 * HALF)


@pytest.fixture(scope="module")
def pane(addon):
    from hdribl_addon import bridge

    scene = cr.make_sphere_world_scene(cr.bundled_hdri(HDRI), "DIFFUSE", SIZE, SIZE, name="hdribl_thin_glass")
    obj, = [o for o in scene.objects if o.type == "MESH"]
    obj.data = _pane_mesh()
    obj.rotation_mode, obj.rotation_euler = "XYZ", ROTATION
    mat = bpy.data.materials.new("hdribl_thin_glass")
    if mat.node_tree is None:
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (0.85, 0.95, 0.9, 1.0)
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["Roughness"].default_value = 0.0
    bsdf.inputs["IOR"].default_value = 1.5
    obj.data.materials.append(mat)
    assert bridge.material_data(mat).glass_model == "TWO_INTERFACE"
    ours = _hdribl_render_plain(scene)
    from hdribl_addon.gpu import materials as gm

    saved = gm.on_mesh
    gm.on_mesh = lambda material, open_surface: material  # as before: two interfaces, no exit found
    try:
        before = _hdribl_render_plain(scene)
    finally:
        gm.on_mesh = saved
    mod = obj.modifiers.new("slab", "SOLIDIFY")
    mod.thickness, mod.offset = 0.002, 0.0
    ref = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
    obj.modifiers.remove(mod)
    return ours, ref, before


def test_thin_pane_matches_cycles(pane):
    ours, ref, before = pane
    m = _pane_pixels()
    assert m.sum() > 2000 and np.isfinite(ours).all()
    b = ref[..., :3][m]
    for name, img in (("thin", ours), ("before (two interfaces, no exit)", before)):
        a = img[..., :3][m]
        rel = np.abs(a - b).sum(-1) / np.maximum(b.sum(-1), 1e-6)
        ratio = a.sum() / b.sum()
        print(f"THIN pane {name} vs Cycles slab: ratio {ratio:.4f}, median {np.median(rel):.4f}, "
              f"p90 {np.percentile(rel, 90):.4f}")
        if name == "thin":
            # measured (Blender 5.0.1, courtyard, 64 spp): ratio 0.979, median 1.85 %, p90 9.3 %;
            # before (the two-interface path's fallback on an open mesh: refracted, one
            # interface) ratio 0.604, median 58.6 %, p90 160 %. Bounds 2x: ratio 4 %, median 4 %.
            assert abs(ratio - 1.0) <= 0.04 and np.median(rel) <= 0.04
