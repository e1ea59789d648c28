"""Build a small asset in bpy, export it with Blender's bundled glTF exporter, import it back
with its importer into a scene of its own (camera, nothing else) and save that .blend: the
README's picture of an imported asset (docs/gltf_asset.png), rendered with scripts/render.py.

The asset: a toy-car-like body (a flattened sphere, red paint under a clear coat), a velvet
cushion (sheen), a tinted glazed pot (specular tint), a half-transparent bead (alpha blend), on a
tiled floor (base colour texture x factor, a normal map). (A thin glass pane is left out: glass
shows the probe along the view, not the floor behind it.) Run with the wheel's Python:

    python scripts/blender_env.py run 5.0 scripts/gltf_asset_demo.py /tmp/asset.blend
    python scripts/blender_env.py run 5.0 scripts/render.py --blend /tmp/asset.blend \
        --probe courtyard --resolution 480 270 --output docs/gltf_asset.png
"""
from __future__ import annotations

import math
import os
import sys
import tempfile

import bpy
import numpy as np


def _principled(name, **inputs):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    b = mat.node_tree.nodes.get("Principled BSDF")
    for k, v in inputs.items():
        b.inputs[k.replace("_", " ")].default_value = v
    return mat, b


def _image(name, px, colorspace):
    h, w = px.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=True)
    img.colorspace_settings.name = colorspace
    img.pixels.foreach_set(np.ascontiguousarray(px, np.float32).ravel())
    img.pack()
    return img


def _floor_material():
    n = 256
    c = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(c, c)
    tile = ((np.floor(u * 8) + np.floor(v * 8)) % 2)[..., None]
    col = np.concatenate([0.55 + 0.3 * tile, 0.5 + 0.25 * tile, 0.45 + 0.2 * tile, np.ones((n, n, 1))], -1)
    fu, fv = (u * 8) % 1.0, (v * 8) % 1.0
    nx = np.where(fu < 0.08, -0.6, np.where(fu > 0.92, 0.6, 0.0))
    ny = np.where(fv < 0.08, -0.6, np.where(fv > 0.92, 0.6, 0.0))
    nrm = np.stack([nx, ny, np.ones_like(nx)], -1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    nrm = np.concatenate([(nrm + 1) / 2, np.ones((n, n, 1))], -1)
    mat, b = _principled("floor", Roughness=0.45)
    nt = mat.node_tree
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = _image("floor_col", col, "sRGB")
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "MULTIPLY"
    mix.inputs[0].default_value = 1.0
    mix.inputs[7].default_value = (0.9, 0.85, 0.8, 1.0)
    nt.links.new(tex.outputs["Color"], mix.inputs[6])
    nt.links.new(mix.outputs[2], b.inputs["Base Color"])
    ntex = nt.nodes.new("ShaderNodeTexImage")
    ntex.image = _image("floor_nrm", nrm, "Non-Color")
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(ntex.outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], b.inputs["Normal"])
    return mat


def _object(scene, name, mesh_op, mat, location, scale=(1, 1, 1), rotation=(0, 0, 0), **kw):
    mesh_op(location=location, rotation=rotation, **kw)
    ob = bpy.context.active_object
    ob.name = name
    ob.scale = scale
    if hasattr(ob.data, "shade_smooth"):
        ob.data.shade_smooth()
    ob.data.materials.append(mat)
    return ob


def build_asset(scene):
    body, _ = _principled("car_paint", Base_Color=(0.55, 0.03, 0.02, 1.0), Roughness=0.4, Coat_Weight=1.0,
                          Coat_Roughness=0.03)
    velvet, _ = _principled("velvet", Base_Color=(0.12, 0.03, 0.2, 1.0), Roughness=0.8, Sheen_Weight=1.0,
                            Sheen_Roughness=0.4, Sheen_Tint=(0.9, 0.6, 1.0, 1.0))
    glaze, _ = _principled("glaze", Base_Color=(0.05, 0.12, 0.1, 1.0), Roughness=0.2, Specular_IOR_Level=1.0,
                           Specular_Tint=(0.6, 1.0, 0.8, 1.0))
    bead, _ = _principled("bead", Base_Color=(0.9, 0.7, 0.2, 1.0), Roughness=0.3, Alpha=0.5)
    if hasattr(bead, "surface_render_method"):
        bead.surface_render_method = "BLENDED"
    ops = bpy.ops.mesh
    obs = [
        _object(scene, "floor", ops.primitive_plane_add, _floor_material(), (0, 0, 0), size=6.0),
        _object(scene, "body", ops.primitive_uv_sphere_add, body, (-0.9, 0.3, 0.45), (1.2, 0.7, 0.45),
                segments=64, ring_count=32),
        _object(scene, "cushion", ops.primitive_torus_add, velvet, (1.1, 0.6, 0.2), major_radius=0.45,
                minor_radius=0.2),
        _object(scene, "pot", ops.primitive_cylinder_add, glaze, (0.45, -0.5, 0.3), vertices=48, radius=0.28, depth=0.6),
        _object(scene, "bead", ops.primitive_uv_sphere_add, bead, (1.4, -0.6, 0.25), (1, 1, 1), radius=0.25),
    ]
    return obs


def main(out_blend: str) -> int:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    src = bpy.context.scene
    build_asset(src)
    path = os.path.join(tempfile.mkdtemp(prefix="hdribl_gltf_demo_"), "asset.glb")
    for o in src.objects:
        o.select_set(True)
    bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", use_selection=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.import_scene.gltf(filepath=path)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location, cam.rotation_euler = (0.6, -4.6, 2.1), (math.radians(67), 0.0, math.radians(6))
    cam.data.lens = 40.0
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.world = bpy.data.worlds.new("World")
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(out_blend))
    print(f"saved {out_blend}: {len([o for o in scene.objects if o.type == 'MESH'])} imported meshes")
    return 0


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(args[0] if args else "/tmp/hdribl_gltf_asset.blend"))
