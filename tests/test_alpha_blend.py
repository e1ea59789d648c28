"""Alpha blend (issue 27): a Principled Alpha below 1 is drawn blended over what is behind it
(gpu/blend_pass.py: after the opaque draws and the background, sorted back to front by object,
a closed mesh's far side before its near side), as Cycles renders alpha (transparency); an alpha
graph stays a clip unless the material's Render Method is Blended. Against Cycles in the same
process (the sphere scene of tests/test_materials_cycles.py), directly and through a glTF round
trip (alphaMode BLEND)."""
from __future__ import annotations

import bpy
import numpy as np
import pytest

from scenes import cycles_reference as cr
from hdribl_addon import bridge
from hdribl_addon.gpu import blend_pass
from test_materials_cycles import SIZE, _errors, _hdribl_render_plain

HDRI = "forest.exr"
SAMPLES = 128
ALPHA = 0.45


def test_back_to_front_order():
    """Objects sorted by the view depth of their boxes' centres, farthest first; the material
    ranges of one object keep their order (stable)."""
    from types import SimpleNamespace as NS

    box = (np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))

    def item(name, z, slot):
        m = np.eye(4)
        m[2, 3] = z
        return ((NS(mesh_key="k", matrix=m, name=name), None, None, None), slot, None)

    view = np.eye(4)  # camera at the origin looking down -Z
    items = [item("near", -2.0, 0), item("far", -9.0, 0), item("near", -2.0, 1), item("mid", -5.0, 0)]
    order = blend_pass.back_to_front(items, {"k": box}, view)
    assert [(it[0][0].name, it[1]) for it in order] == [("far", 0), ("mid", 0), ("near", 0), ("near", 1)]


def _material(name: str, alpha=ALPHA, graph=False, blended=False):
    mat = bpy.data.materials.new(f"hdribl_alpha_{name}")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    bsdf = nt.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (0.8, 0.35, 0.1, 1.0)
    bsdf.inputs["Specular IOR Level"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = 0.5
    if graph:
        sep = nt.nodes.new("ShaderNodeSeparateXYZ")  # alpha = u
        nt.links.new(nt.nodes.new("ShaderNodeTexCoord").outputs["UV"], sep.inputs[0])
        nt.links.new(sep.outputs["X"], bsdf.inputs["Alpha"])
    else:
        bsdf.inputs["Alpha"].default_value = alpha
    if blended and hasattr(mat, "surface_render_method"):
        mat.surface_render_method = "BLENDED"
    return mat


def test_alpha_modes(addon):
    d = bridge.material_data(_material("const"))
    assert d.alpha_blend and d.alpha == pytest.approx(ALPHA) and d.ignored == ()
    assert not bridge.material_data(_material("opaque", alpha=1.0)).alpha_blend
    clip = bridge.material_data(_material("clip", graph=True))
    assert clip.has_input("alpha") and not clip.alpha_blend
    blend = bridge.material_data(_material("graph_blended", graph=True, blended=True))
    assert blend.has_input("alpha") and blend.alpha_blend


def _scene(mat):
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(HDRI), "DIFFUSE", SIZE, SIZE, name="hdribl_alpha_scene")
    sphere, = [o for o in scene.objects if o.type == "MESH"]
    sphere.data.materials[0] = mat
    scene.world.hdribl.irradiance = "CONVOLUTION"
    return scene, sphere


@pytest.fixture(scope="module")
def renders(addon, tmp_path_factory):
    previous = bpy.context.window.scene if bpy.context.window else None
    try:
        mat = _material("sphere", blended=True)
        scene, sphere = _scene(mat)
        ours = _hdribl_render_plain(scene)
        ref = cr.render_cycles_reference(scene, SAMPLES, SIZE, SIZE).astype(np.float64)
        sphere.data.materials[0] = _material("sphere_opaque", alpha=1.0)
        opaque = _hdribl_render_plain(scene)
        # the glTF round trip: alphaMode BLEND
        from test_layers_cycles import _export

        path = str(tmp_path_factory.mktemp("alpha_gltf") / "alpha.glb")
        _export(_material("gltf_src", blended=True), path)
        scene2, _s = _scene(_material("unused"))
        for o in [o for o in scene2.objects if o.type == "MESH"]:
            bpy.data.objects.remove(o)
        bpy.context.window.scene = scene2
        assert "FINISHED" in bpy.ops.import_scene.gltf(filepath=path)
        obj, = [o for o in scene2.objects if o.type == "MESH"]
        obj.location, obj.rotation_euler, obj.scale = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
        imported = bridge.material_data(obj.active_material)
        gltf = _hdribl_render_plain(scene2)
    finally:
        if previous is not None:
            bpy.context.window.scene = previous
    return ours, ref, opaque, gltf, imported


def test_alpha_blend_matches_cycles(renders):
    ours, ref, opaque, _gltf, _imported = renders
    assert np.isfinite(ours).all()
    rel, ratio, count = _errors(ours, ref)
    rel_o, ratio_o, _ = _errors(opaque, ref)
    print(f"ALPHA blend vs Cycles: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}; "
          f"opaque (before) ratio {ratio_o:.4f}, median {np.median(rel_o):.4f}")
    assert count > 2000
    assert abs(ratio - 1.0) <= BOUNDS[0] and np.median(rel) <= BOUNDS[1]


def test_alpha_blend_gltf_round_trip(renders):
    ours, ref, _opaque, gltf, imported = renders
    assert imported.alpha_blend and imported.ignored == (), imported.ignored
    rel, ratio, _count = _errors(gltf, ref)
    print(f"ALPHA glTF vs Cycles: ratio {ratio:.4f}, median {np.median(rel):.4f}")
    assert abs(ratio - 1.0) <= BOUNDS[0] and np.median(rel) <= BOUNDS[1]


# measured (Blender 5.0.1, forest, Cycles 128 spp): ratio 1.107, median 9.9 %, p90 27 % (the glTF
# import the same pixels); drawn opaque, as before, ratio 1.479, median 51 %; one draw of both
# faces unsorted 1.155 / 13.8 %. What is left: the far side's inner face reads the probe's
# irradiance without the sphere's own occlusion (Cycles: the 55 % opaque sphere shades it).
# Bounds 1.5x: ratio 15 %, median 15 %.
BOUNDS = (0.15, 0.15)
