"""Operators of hdribl (``bpy.ops.hdribl``): keep a look found in the viewport, fix the colour
management the tone mapper needs, pick a probe file. Each reports what it did (INFO) or why it
did nothing (ERROR, CANCELLED) and is undoable (``bl_options`` UNDO: Blender pushes one undo step
per call; tests/test_operators.py undoes each).

* ``hdribl.bake_exposure``: the exposure of the scene's last frame (automatic exposure after
  adaptation, compensation included: ``PostStats.exposure_stops``) becomes the manual exposure.
* ``hdribl.keyframe_exposure``: keyframes on ``scene.hdribl.exposure`` (manual mode) over the
  frame range. The track is the last animation render's per-frame exposure when the scene's
  last frames came from one (``stats["frame"]``, engine.py) and covers two or more frames of
  the range; else the baked exposure of the last frame, keyed at the first and last frame.
* ``hdribl.fix_color_management``: the view transform becomes Standard (look None), the one
  under which HDRIBL's tone-mapped display values reach the screen unchanged.
* ``hdribl.probe_open``: a file browser filtered to probe images; the file becomes the World's
  probe and a recent file of the gallery.
"""
from __future__ import annotations

import os

import bpy
from bpy.props import StringProperty

from . import frames


def last_exposure_stops(scene) -> float | None:
    """The exposure in stops of the last frame rendered of ``scene`` (viewport or final)."""
    log = frames.of_scene(scene)
    if log is None or log.last is None:
        return None
    return float(log.last.stats["post"]["exposure_stops"])


def exposure_track(scene) -> dict[int, float]:
    """frame -> exposure stops of the last final (animation) render of ``scene`` within its
    frame range; empty when the scene's last frames were not a final render."""
    log = frames.of_scene(scene)
    if log is None or log.kind != "final":
        return {}
    track = {}
    for st in log.history():
        f = st.get("frame")
        if f is not None and scene.frame_start <= f <= scene.frame_end:
            track[int(f)] = float(st["post"]["exposure_stops"])
    return track


def color_management_issue(scene) -> str | None:
    """Why the screen does not show HDRIBL's tone-mapped image as is, or None: a tone curve is
    on (not None) and the view transform is not Standard (AgX or Filmic would tone-map again)."""
    if scene.hdribl.tonemap == "NONE":
        return None
    vt = scene.view_settings.view_transform
    if vt != "Standard":
        return f"View transform {vt} tone-maps HDRIBL's tone-mapped image again: use Standard"
    return None


class _SceneOperator:
    """Operators that act on the context's scene: poll for one; ``last_stops`` is the last
    frame's exposure, or None after reporting why there is none."""
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def last_stops(self, scene) -> float | None:
        stops = last_exposure_stops(scene)
        if stops is None:
            self.report({"ERROR"}, "No frame of this scene rendered yet: render it or open the Rendered viewport")
        return stops


class HDRIBL_OT_bake_exposure(_SceneOperator, bpy.types.Operator):
    bl_idname = "hdribl.bake_exposure"
    bl_label = "Bake Exposure"
    bl_description = ("Set Manual exposure to the exposure of the last frame rendered (the automatic, adapted "
                      "exposure with its compensation), so the look stays fixed")

    def execute(self, context):
        scene = context.scene
        stops = self.last_stops(scene)
        if stops is None:
            return {"CANCELLED"}
        s = scene.hdribl
        was = s.bl_rna.properties["exposure_mode"].enum_items[s.exposure_mode].name
        s.exposure_mode = "MANUAL"
        s.exposure = stops
        self.report({"INFO"}, f"Exposure baked: {stops:+.2f} stops, Manual (was {was})")
        return {"FINISHED"}


class HDRIBL_OT_keyframe_exposure(_SceneOperator, bpy.types.Operator):
    bl_idname = "hdribl.keyframe_exposure"
    bl_label = "Keyframe Exposure"
    bl_description = ("Keyframe the Manual exposure over the frame range: the per-frame exposure of the last "
                      "animation render, else the last frame's exposure at the first and last frame")

    def execute(self, context):
        scene = context.scene
        track = exposure_track(scene)
        source = "the last animation render"
        if len(track) < 2:
            stops = self.last_stops(scene)
            if stops is None:
                return {"CANCELLED"}
            track = {scene.frame_start: stops, scene.frame_end: stops}
            source = "the last frame"
        s = scene.hdribl
        s.exposure_mode = "MANUAL"
        for f in sorted(track):
            s.exposure = track[f]
            s.keyframe_insert("exposure", frame=f)
        lo, hi = min(track), max(track)
        self.report({"INFO"}, f"Exposure keyframed at {len(track)} frames ({lo}-{hi}) from {source}, Manual")
        return {"FINISHED"}


class HDRIBL_OT_fix_color_management(_SceneOperator, bpy.types.Operator):
    bl_idname = "hdribl.fix_color_management"
    bl_label = "Use Standard View Transform"
    bl_description = ("Set the view transform to Standard (look None): HDRIBL's tone mapper already maps the "
                      "image to display values, AgX or Filmic would compress it a second time")

    def execute(self, context):
        vs = context.scene.view_settings
        if color_management_issue(context.scene) is None:
            self.report({"INFO"}, f"Colour management already fits: view transform {vs.view_transform}")
            return {"CANCELLED"}
        was = vs.view_transform
        vs.view_transform = "Standard"
        vs.look = "None"
        self.report({"INFO"}, f"View transform {was} -> Standard")
        return {"FINISHED"}


class HDRIBL_OT_probe_open(bpy.types.Operator):
    bl_idname = "hdribl.probe_open"
    bl_label = "Open Probe"
    bl_description = "Choose a light probe image (.hdr, .exr, .pfm, .tif) for the World"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(subtype="FILE_PATH", options={"SKIP_SAVE"})
    filter_glob: StringProperty(default="*.hdr;*.exr;*.pfm;*.tif;*.tiff", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.scene.world is not None

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from .ui import gallery

        path = bpy.path.abspath(self.filepath)
        if not os.path.isfile(path):
            self.report({"ERROR"}, f"No such file: {path}")
            return {"CANCELLED"}
        if not path.lower().endswith(gallery.PROBE_EXTENSIONS):
            self.report({"ERROR"}, f"Not a probe image ({', '.join(gallery.PROBE_EXTENSIONS)}): {path}")
            return {"CANCELLED"}
        s = context.scene.world.hdribl
        s.probe = self.filepath
        s.use_world_environment = False
        gallery.remember(path)
        self.report({"INFO"}, f"Probe: {os.path.basename(path)}")
        return {"FINISHED"}


class HDRIBL_OT_light_probes_bake(_SceneOperator, bpy.types.Operator):
    bl_idname = "hdribl.light_probes_bake"
    bl_label = "Bake Light Probes"
    bl_description = ("Capture every Light Probe > Sphere of the scene again at the next frame and keep that "
                      "capture (with Auto Update off, until the next bake)")

    def execute(self, context):
        s = context.scene.hdribl
        s.light_probe_bake = s.light_probe_bake % 1_000_000 + 1  # a new value: captured again (gpu/light_probes.py)
        context.scene.update_tag()
        self.report({"INFO"}, "Light probes are captured again at the next frame")
        return {"FINISHED"}


class HDRIBL_OT_light_probes_delete(_SceneOperator, bpy.types.Operator):
    bl_idname = "hdribl.light_probes_delete"
    bl_label = "Delete Light Probes"
    bl_description = ("Drop the baked light-probe captures and turn Auto Update off: surfaces read the world probe "
                      "only until the next Bake Light Probes")

    def execute(self, context):
        s = context.scene.hdribl
        s.light_probe_auto_update = False
        s.light_probe_bake = 0  # nothing baked (gpu/light_probes.py drops the kept captures)
        context.scene.update_tag()
        return {"FINISHED"}


classes = (HDRIBL_OT_bake_exposure, HDRIBL_OT_keyframe_exposure, HDRIBL_OT_light_probes_bake,
           HDRIBL_OT_light_probes_delete, HDRIBL_OT_fix_color_management,
           HDRIBL_OT_probe_open)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
