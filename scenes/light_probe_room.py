"""A closed room with a Light Probe > Sphere (issue 28, item 3): the test against Cycles, the
bench case and the README picture.

The room is the box [-2, 2] x [-2, 2] x [-1.5, 1.5], one plane per wall, each wall a pure
emitter (Principled BSDF: black base, Specular IOR Level 0, emission): its radiance is the
same in Cycles and hdribl whatever lights it, so what a sphere inside reflects and receives
depends only on the walls (the world outside is never seen in Cycles; without the local probe
hdribl shows the world instead). The floor is the brightest surface: a diffuse sphere's
underside is lit by it. A sphere of radius SPHERE_RADIUS rests above the floor at
SPHERE_CENTER, hidden from the probe's capture (Object > Visibility > Light Probes > Sphere off,
as EEVEE users do for the object a probe sits in); the probe sits at the room's centre, its
influence and parallax the room's box (influence distance 2, scale (1, 1, 0.75)).
"""
from __future__ import annotations

import math

import bpy

import scenes.cycles_reference as cr

HALF = (2.0, 2.0, 1.5)
SPHERE_CENTER = (0.0, 0.0, -0.8)
SPHERE_RADIUS = 0.6
# (name, emission colour x strength): radiance of each wall
WALLS = {
    "+X": (1.0, 0.12, 0.08),
    "-X": (0.1, 0.75, 0.15),
    "+Y": (0.25, 0.3, 0.9),
    "-Y": (0.6, 0.6, 0.6),
    "+Z": (1.2, 1.2, 1.2),
    "-Z": (2.0, 1.7, 1.3),
}
CAM_LOCATION = (0.0, -1.9, -0.35)
CAM_ROTATION = (math.pi / 2 - 0.23, 0.0, 0.0)


def _emitter(name, radiance):
    mat = bpy.data.materials.new(f"room_{name}")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    bsdf = next(n for n in nt.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    bsdf.inputs["Specular IOR Level"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Emission Color"].default_value = tuple(radiance) + (1.0,)
    bsdf.inputs["Emission Strength"].default_value = 1.0
    return mat


def _wall(scene, name, radiance):
    axis, sign = "XYZ".index(name[1]), 1.0 if name[0] == "+" else -1.0
    u, v = [a for a in range(3) if a != axis]
    corners = []
    for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        p = [0.0, 0.0, 0.0]
        p[axis], p[u], p[v] = sign * HALF[axis], a * HALF[u], b * HALF[v]
        corners.append(tuple(p))
    me = bpy.data.meshes.new(f"wall{name}")
    me.from_pydata(corners, [], [(0, 1, 2, 3)])
    me.materials.append(_emitter(name, radiance))
    ob = bpy.data.objects.new(f"Wall{name}", me)
    scene.collection.objects.link(ob)
    return ob


GLOSSY_ROUGHNESS = 0.15


def _glossy_metal():
    """A Principled BSDF metal (base 0.9, roughness GLOSSY_ROUGHNESS): hdribl derives GLOSSY."""
    mat = bpy.data.materials.new("room_glossy_metal")
    if mat.node_tree is None:
        mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (0.9, 0.9, 0.9, 1.0)
    bsdf.inputs["Metallic"].default_value = 1.0
    bsdf.inputs["Roughness"].default_value = GLOSSY_ROUGHNESS
    return mat


def make_room_scene(material: str = "MIRROR", width: int = 96, height: int = 96, probe: bool = True,
                    name: str = "hdribl_light_probe_room", hdri: str = "city.exr"):
    """The room (module docstring) with a white ``material`` sphere ('MIRROR' or 'DIFFUSE',
    scenes/cycles_reference.py's, or 'GLOSSY': a rough metal), a camera inside it and, with
    ``probe``, the sphere probe."""
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri), "DIFFUSE" if material == "GLOSSY" else material,
                                       width, height, name=name)
    sphere, = [o for o in scene.objects if o.type == "MESH"]
    if material == "GLOSSY":
        sphere.data.materials[0] = _glossy_metal()
    sphere.location = SPHERE_CENTER
    sphere.scale = (SPHERE_RADIUS,) * 3
    sphere.hide_probe_sphere = True
    for wall, radiance in WALLS.items():
        _wall(scene, wall, radiance)
    scene.camera.location = CAM_LOCATION
    scene.camera.rotation_euler = CAM_ROTATION
    if probe:
        add_probe(scene)
    return scene


def add_probe(scene, influence_type: str = "BOX", falloff: float = 0.05):
    data = bpy.data.lightprobes.new("RoomProbe", "SPHERE")
    data.influence_type = influence_type
    data.influence_distance = HALF[0]
    data.falloff = falloff
    data.clip_start = 0.05
    data.clip_end = 10.0
    ob = bpy.data.objects.new("RoomProbe", data)
    ob.scale = (1.0, 1.0, HALF[2] / HALF[0])
    scene.collection.objects.link(ob)
    return ob
