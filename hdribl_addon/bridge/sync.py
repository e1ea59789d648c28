"""The frame bridge: Blender's depsgraph -> FrameData (core/scene_data.py), through the probe,
settings, material, mesh and camera bridges beside it.

:class:`SceneBridge` is kept per engine instance so the viewport can skip re-extracting meshes
that did not change (it counts extractions).
"""
from __future__ import annotations

import itertools

import bpy
import numpy as np

from ..core.scene_data import NO_MATERIAL, CameraData, FrameData, InstanceData, MaterialData, MeshData
from .light_probes import is_sphere_probe, light_probe_settings, local_probe, probe_notes
from .lights import is_supported_lamp, sun_light
from .materials import HOLDOUT, material_data, material_note
from .meshes import curves_arrays, mesh_arrays, mesh_requests, pointcloud_arrays
from .probe import probe_request, scene_warnings
from .settings import aa_settings, ao_settings, post_settings, shadow_settings, ssr_settings

# objects drawn through their evaluated mesh (Object.to_mesh)
MESH_LIKE = {"MESH", "CURVE", "SURFACE", "META", "FONT"}
# objects drawn as generated triangles: hair curves as tubes, point clouds as spheres
GENERATED = {"CURVES": curves_arrays, "POINTCLOUD": pointcloud_arrays}
# the data-blocks of those objects (text and surface curves are Curve subclasses)
OBJECT_DATA = (bpy.types.Mesh, bpy.types.Curve, bpy.types.MetaBall, bpy.types.Curves, bpy.types.PointCloud)
# what HDR IBL does not draw, by object type: named once in the render report (unmodelled);
# of the lamps only the point, spot and area ones (Sun lamps are drawn: bridge/lights.py)
NOT_DRAWN = {"VOLUME": "volume", "LIGHT": "lamp", "LIGHT_PROBE": "plane or volume light probe"}


def camera_visibility(inst, view_layer, cache: dict) -> str:
    """How the camera sees one depsgraph instance, as in Cycles: VISIBLE; HOLDOUT (a zero-alpha
    hole: Object > Visibility > Holdout, or a view-layer collection set to Holdout); HIDDEN
    (Object > Visibility > Ray Visibility > Camera off, or a collection set to Indirect Only,
    which Cycles shows only in what other objects reflect and shadow). An instance takes the
    collection flags of the object that instances it (its base in the view layer)."""
    obj = inst.object
    src = inst.parent if inst.is_instance and inst.parent is not None else obj
    key = (src.as_pointer(), obj.as_pointer())
    hit = cache.get(key)
    if hit is None:
        orig = src.original if src.original is not None else src
        try:
            holdout, indirect = orig.holdout_get(view_layer=view_layer), orig.indirect_only_get(view_layer=view_layer)
        except (RuntimeError, TypeError):  # not in the view layer (a library override's instancer, ...)
            holdout = indirect = False
        if not (obj.visible_camera and src.visible_camera) or indirect:
            hit = "HIDDEN"
        elif obj.is_holdout or holdout:
            hit = "HOLDOUT"
        else:
            hit = "VISIBLE"
        cache[key] = hit
    return hit


def unmodelled(scene, types) -> list[str]:
    """One line per thing the scene has that HDR IBL does not model (render report, panel):
    ``types``: {object type: [object names]} of what it holds; plus motion blur."""
    out = []
    for kind, what in NOT_DRAWN.items():
        names = sorted(types.get(kind, ()))
        if names:
            shown = ", ".join(repr(n) for n in names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
            why = {"LIGHT": "only Sun lamps and the probe light the scene",
                   "LIGHT_PROBE": "only sphere probes are captured"}.get(kind, "not drawn")
            out.append(f"{len(names)} {what}{'s' if len(names) > 1 else ''} ({shown}): {why}")
    if scene.render.use_motion_blur:
        out.append("motion blur is on: HDR IBL renders each frame at its instant, without blur")
    return out


def shadow_catcher(scene) -> MaterialData:
    """The surface of a shadow catcher (Cycles' Object > Visibility > Shadow Catcher): a white
    diffuse that receives the probe's light, the lights' shadows and the ambient occlusion, and
    shows the background times the ratio of that light to the light it would receive unoccluded
    (with Film > Transparent: one minus the ratio as alpha, over black)."""
    mode = "TRANSPARENT" if scene.render.film_transparent else "OPAQUE"
    return MaterialData(brdf="DIFFUSE", color=(1.0, 1.0, 1.0), shadow_catcher=mode)


def render_warnings(scene, object_types: dict | None = None) -> list[str]:
    """Every one-line warning of a render (engine report) or of the panel: the probe's
    (scene_warnings) and what the scene has that is not modelled (unmodelled). ``object_types``:
    what a render's depsgraph walk found (SceneBridge.object_types); None reads the scene's
    objects that render (the panel, between renders)."""
    if object_types is None:
        object_types = {}
        for obj in scene.objects:
            if obj.type in NOT_DRAWN and not obj.hide_render and not is_supported_lamp(obj):
                if not is_sphere_probe(obj):  # drawn: captured (bridge/light_probes.py)
                    object_types.setdefault(obj.type, set()).add(obj.name)
    return scene_warnings(scene) + unmodelled(scene, object_types) + probe_notes(scene)


def _geometry_key(obj) -> str:
    data = obj.data
    uid = data.session_uid if data is not None else None
    return f"{obj.name}|{uid}"


# Mesh versions are unique in the process, not per bridge: the final-render pipeline (and its
# GPU batches, keyed by object name | session_uid) is shared by every engine instance, and
# Blender makes a new engine for each render. With a count per bridge, the second render's
# first extraction had version 0 again and reused the first render's batch, even when the mesh
# had been edited in between (seen on 5.3 as a stale sphere from an earlier scene).
_MESH_VERSIONS = itertools.count()


class SceneBridge:
    """Extracts FrameData; remembers mesh keys so unchanged meshes are not re-read."""

    def __init__(self):
        self._dirty: set[str] | None = None  # None = everything is dirty
        # the last walk's (meshes, instances), reused while the depsgraph reports no update
        # (a viewport redraw of an unchanged scene re-reads nothing)
        self._last: tuple | None = None
        self._changed = True
        self.walks = 0  # depsgraph walks (tests)
        self.extractions = 0
        self.notes: list[str] = []  # material_note of the last frame's materials that ignore something
        self.object_types: dict[str, set] = {}  # the last frame's objects that are not drawn, by type
        self.lights: tuple = ()  # the last frame's Sun lamps (bridge/lights.py)
        self.light_probes: tuple = ()  # the last frame's sphere probes (bridge/light_probes.py)

    def tag_updates(self, depsgraph) -> None:
        """From ``view_update``: mark the objects whose geometry changed, and every object that
        uses an updated data-block (a mesh shared by several objects). An edit of one object's
        mesh sends two updates, the object's (geometry) and its mesh's (seen on 4.5, 5.0 and
        5.3, docs/platform.md): both name only that object, so only it is read again."""
        if len(depsgraph.updates):
            self._changed = True
        if self._dirty is None:
            return
        for u in depsgraph.updates:
            if isinstance(u.id, bpy.types.Object):
                if u.is_updated_geometry:
                    self._dirty.add(u.id.name)
            elif isinstance(u.id, OBJECT_DATA):
                data = u.id.original
                self._dirty.update(o.name for o in bpy.data.objects if o.data is not None and o.data == data)

    def tag_all(self) -> None:
        self._dirty = None
        self._changed = True

    def geometry(self, depsgraph, previous: dict[str, MeshData] | None = None):
        """(meshes by key, instances) of every visible mesh-like object; the last walk's when
        nothing was updated since (no view_update with updates, no tag_all)."""
        if not self._changed and self._last is not None and self._dirty is not None:
            return self._last
        self.walks += 1
        meshes: dict[str, MeshData] = {}
        instances: list[InstanceData] = []
        self.notes = []
        previous = previous or {}
        seen: dict = {}  # materials already translated this frame (instances share them)
        view_layer = depsgraph.view_layer
        visibility: dict = {}
        catcher = shadow_catcher(depsgraph.scene)
        self.object_types = {}  # type -> names of what is not drawn (unmodelled)
        lights, probes = [], []
        for inst in depsgraph.object_instances:
            obj = inst.object
            if is_sphere_probe(obj):
                probes.append(local_probe(obj, inst.matrix_world))
                continue
            if is_supported_lamp(obj):
                light = sun_light(obj, inst.matrix_world)
                if light is not None:
                    lights.append(light)
                continue
            if obj.type in NOT_DRAWN:
                self.object_types.setdefault(obj.type, set()).add(obj.name)
                continue
            if obj.type not in MESH_LIKE and obj.type not in GENERATED:
                continue
            seen_as = camera_visibility(inst, view_layer, visibility)
            if seen_as == "HIDDEN":
                continue
            key = _geometry_key(obj)
            if seen_as == "HOLDOUT":
                mats = (HOLDOUT,) * max(1, len(obj.material_slots))
            elif obj.is_shadow_catcher:  # Object > Visibility > Shadow Catcher: its materials do not show
                mats = (catcher,) * max(1, len(obj.material_slots))
            else:
                mats = tuple(self._material(slot.material, seen) for slot in obj.material_slots) or (NO_MATERIAL,)
            if key not in meshes:
                name = obj.original.name if obj.original is not None else obj.name
                reuse = previous.get(key)
                requests = mesh_requests(mats) if obj.type in MESH_LIKE else ()
                if (reuse is not None and self._dirty is not None and name not in self._dirty
                        and reuse.requests == requests):
                    meshes[key] = reuse
                elif obj.type in GENERATED:
                    meshes[key] = GENERATED[obj.type](obj.data, key, next(_MESH_VERSIONS))
                    self.extractions += 1
                else:
                    version = next(_MESH_VERSIONS)
                    me = obj.to_mesh()
                    try:
                        meshes[key] = mesh_arrays(me, key, version, requests)
                    finally:
                        obj.to_mesh_clear()
                    self.extractions += 1
            instances.append(InstanceData(mesh_key=key, matrix=np.array(inst.matrix_world, dtype=np.float64),
                                          materials=mats, probe_visible=not obj.hide_probe_sphere))
        self._dirty = set()
        self._changed = False
        self._last = meshes, instances
        self.lights = tuple(lights)
        self.light_probes = tuple(probes)
        return meshes, instances

    def _material(self, mat, seen: dict) -> MaterialData:
        key = mat.as_pointer() if mat is not None else 0
        if key not in seen:
            seen[key] = material_data(mat)
            if seen[key].ignored:
                self.notes.append(material_note(mat.name, seen[key]))
        return seen[key]

    def frame(self, depsgraph, camera: CameraData, previous=None, time: float = 0.0, dt: float = 0.0) -> FrameData:
        scene = depsgraph.scene
        meshes, instances = self.geometry(depsgraph, previous)
        return FrameData(camera=camera, probe=probe_request(scene), post=post_settings(scene),
                         meshes=meshes, instances=instances, time=time, dt=dt,
                         transparent_background=bool(scene.render.film_transparent),
                         aa=aa_settings(scene), lights=self.lights, shadows=shadow_settings(scene),
                         ao=ao_settings(scene), light_probes=light_probe_settings(scene, self.light_probes),
                         ssr=ssr_settings(scene))
