"""``render.py --reference cycles``: the same still rendered with Cycles in the same process, and
how far HDR IBL is from it (the Blender side; the statistics are hdribl_addon/core/reference_check.py).

What it renders, after render.py's own frame (whose HDR pass, before exposure and tone mapping,
is what is compared):

- **Cycles** (scenes/cycles_reference.py ``render_cycles_reference``): CPU, ``--samples`` per
  pixel (default 64), no denoising, no adaptive sampling, no clamping, seed 0, a point-sampling
  pixel filter, the render's resolution; every setting it touches is restored. The camera,
  objects and materials are the scene's. The World is the scene's when HDR IBL takes its probe
  from it (its Environment Texture, same file and rotation); otherwise (no World, a
  ``--probe`` or ``world.hdribl.probe`` file, an extra probe rotation) Cycles sees a temporary
  World with an Environment Texture of HDR IBL's probe file and rotation, removed afterwards.
- **Object and material masks** from HDR IBL itself (a few tens of ms a frame): one render with
  Film > Transparent on (objects = alpha >= 0.5: each anti-aliased edge pixel goes to the side
  that covers most of it), then, for each material used by the visible objects (the depsgraph's
  instances, as the engine draws them), one render in which every visible object that does not
  use it is set to Holdout (its pixels = alpha >= 0.5; an instanced object is set on its
  original, so all its instances follow).
  So a material's pixels are where it is seen, in front of every other object. At most
  ``MAX_MATERIALS`` (16) materials, the ones used by the most objects (the line says how many
  were left out). An object with several materials counts for each of them; objects without a
  material are "(no material)". Film > Transparent and every object's Holdout are restored.

The files, beside ``--output`` (``out/f.png`` -> ``out/f.cycles.exr``, ``out/f.error.png``): the
Cycles image (scene-linear RGBA 32-bit float EXR) and the error map (PNG: the per-pixel error
on a log colour scale 0.1 % .. 100 % with its legend; tick labels with matplotlib when it can be
imported, none without it). One line on stdout sums it up (core/reference_check.py ``summary``).
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

DEFAULT_SAMPLES = 64
MAX_SAMPLES = 1 << 24  # Cycles' own limit on samples
MAX_MATERIALS = 16
NO_MATERIAL = "(no material)"
GEOMETRY = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD"}


class CheckError(Exception):
    """A reference check that cannot run; render.py prints it as its one error line."""


def output_paths(output: str) -> tuple[str, str]:
    """(Cycles image, error map) beside ``output``: ``out/f.png`` -> ``out/f.cycles.exr``, ``out/f.error.png``."""
    root = os.path.splitext(output)[0]
    return root + ".cycles.exr", root + ".error.png"


def visible_objects(scene, bridge) -> dict:
    """The objects the camera sees, as the engine finds them (the depsgraph's instances: linked
    collections and geometry-nodes instances too, bridge.camera_visibility VISIBLE): original
    object -> the names of the materials of its instances. Holdout is set on these originals."""
    import bpy

    depsgraph = bpy.context.evaluated_depsgraph_get()
    layer, cache, out = depsgraph.view_layer, {}, {}
    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type not in GEOMETRY or bridge.camera_visibility(inst, layer, cache) != "VISIBLE":
            continue
        names = {slot.material.name for slot in ob.material_slots if slot.material is not None} or {NO_MATERIAL}
        out.setdefault(ob.original, set()).update(names)
    return out


def material_users(objects: dict) -> dict:
    """Material name -> the objects using it (``objects``: visible_objects), most used first
    (ties by name)."""
    users: dict = {}
    for ob, names in objects.items():
        for name in names:
            users.setdefault(name, []).append(ob)
    return dict(sorted(users.items(), key=lambda item: (-len(item[1]), item[0])))


def _render_hdr(cli, scene) -> np.ndarray:
    """One HDR IBL render of ``scene`` (nothing written); a copy of its HDR pass, rows bottom-up."""
    cli.render_call()
    log = cli.frames.of_scene(scene)
    if log is None or log.last is None or log.last.hdr is None:
        raise CheckError("the reference check's HDR IBL render produced no HDR pass")
    return np.array(log.last.hdr, dtype=np.float32, copy=True)


def masks(cli, scene, objects, users: dict) -> tuple[np.ndarray | None, np.ndarray, dict, int]:
    """(the frame's HDR pass with an opaque film when the scene's film is transparent, else
    None; the objects mask; material name -> mask; renders made) from HDR IBL renders with
    Film > Transparent (module docstring). Film and Holdout are restored, even on error."""
    film = scene.render.film_transparent
    objects = list(objects)
    holdout = {o.as_pointer(): o.is_holdout for o in objects}
    opaque = None
    renders = 0
    try:
        if film:  # the comparison needs the background's radiance, which a transparent film zeroes
            scene.render.film_transparent = False
            opaque = _render_hdr(cli, scene)
            renders += 1
        scene.render.film_transparent = True
        objects_mask = _render_hdr(cli, scene)[..., 3] >= 0.5
        renders += 1
        per_material = {}
        for name, used_by in list(users.items())[:MAX_MATERIALS]:
            keep = {o.as_pointer() for o in used_by}
            for o in objects:
                o.is_holdout = holdout[o.as_pointer()] or o.as_pointer() not in keep
            per_material[name] = _render_hdr(cli, scene)[..., 3] >= 0.5
            renders += 1
    finally:
        for o in objects:
            if o.is_holdout != holdout[o.as_pointer()]:
                o.is_holdout = holdout[o.as_pointer()]
        scene.render.film_transparent = film
    return opaque, objects_mask, per_material, renders


def _probe_layout(req) -> str:
    if req.layout != "AUTO":
        return req.layout
    from hdribl_addon.core.layouts import detect
    from hdribl_addon.core.oiio import oiio

    OIIO = oiio()
    inp = OIIO.ImageInput.open(req.path)
    if inp is None:
        raise CheckError(f"--reference: cannot read the probe {req.path!r}: {OIIO.geterror()}")
    spec = inp.spec()
    inp.close()
    return detect(spec.width, spec.height, req.path)[0] or "unknown"


class CyclesWorld:
    """While on: a World for Cycles that shows HDR IBL's probe (module docstring); ``note`` says
    when it is a temporary one."""

    PROJECTIONS = {"LATLONG": "EQUIRECTANGULAR", "MIRROR_BALL": "MIRROR_BALL"}

    def __init__(self, scene, bridge):
        self.scene, self.bridge = scene, bridge
        self.saved = self.temp = None
        self.images: set = set()
        self.note = ""

    def _scene_world_matches(self, req) -> bool:
        """Whether Cycles, with the scene's own World, sees the probe HDR IBL lights with."""
        world = self.scene.world
        if world is None or (world.hdribl.probe and not world.hdribl.use_world_environment):
            return False
        if req.color is not None:  # the World's own Background colour (bridge/probe.py)
            return True
        env = self.bridge.world_environment(self.scene)
        bg = self.bridge.world_background(world)
        return (env is not None and os.path.normcase(env.path) == os.path.normcase(req.path)
                and abs(math.remainder(env.rotation - req.rotation, 2.0 * math.pi)) < 1e-6
                and req.layout in ("AUTO", env.layout)
                and abs(req.strength - (bg.strength if bg is not None else 1.0)) < 1e-9)

    def __enter__(self):
        import bpy

        from scenes.nodes import make_world

        req = self.bridge.probe_request(self.scene)
        if self._scene_world_matches(req):
            return self
        layout = _probe_layout(req)
        if layout not in self.PROJECTIONS:
            raise CheckError(f"--reference cycles: the probe's layout {layout} has no Cycles Environment Texture "
                             f"projection (equirectangular or mirror ball); convert {os.path.basename(req.path)!r} "
                             "to a latlong image")
        before = set(bpy.data.images)
        self.saved = self.scene.world
        self.temp = make_world(req.path, name="hdribl_reference_world", projection=self.PROJECTIONS[layout])
        self.images = set(bpy.data.images) - before
        nt = self.temp.node_tree
        env = next(n for n in nt.nodes if n.type == "TEX_ENVIRONMENT")
        coords, mapping = nt.nodes.new("ShaderNodeTexCoord"), nt.nodes.new("ShaderNodeMapping")
        mapping.vector_type = "POINT"  # rotates the lookup by +Z: hdribl's convention (bridge/probe.py)
        mapping.inputs["Rotation"].default_value = (0.0, 0.0, req.rotation)
        nt.links.new(coords.outputs["Generated"], mapping.inputs["Vector"])
        nt.links.new(mapping.outputs["Vector"], env.inputs["Vector"])
        self.scene.world = self.temp
        self.note = f"; Cycles lit by a temporary World showing {os.path.basename(req.path)}"
        return self

    def __exit__(self, *exc):
        import bpy

        if self.temp is not None:
            self.scene.world = self.saved
            bpy.data.worlds.remove(self.temp)
            for image in self.images:
                bpy.data.images.remove(image)
            self.temp = None
        return False


def matplotlib_labels():
    """The tick labels' renderer for core.reference_check.error_map (matplotlib's Agg canvas,
    no pyplot, headless), or None when matplotlib cannot be imported (a bar without labels)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return None

    def draw(width: int, height: int, ticks) -> np.ndarray:
        fig = Figure(figsize=(width / 100.0, height / 100.0), dpi=100, facecolor="black")
        canvas = FigureCanvasAgg(fig)
        for x, label, align in ticks:
            fig.text((x + 0.5) / width, 0.45, label, color="white", ha=align, va="center",
                     fontsize=0.7 * height * 72.0 / 100.0)  # pixels -> points at 100 dpi
        canvas.draw()
        red = np.asarray(canvas.buffer_rgba())[..., 0].astype(np.float64) / 255.0
        out = np.zeros((height, width))
        out[:min(height, red.shape[0]), :min(width, red.shape[1])] = red[:height, :width]
        return out

    return draw


def write_png(cli, path: str, img: np.ndarray) -> None:
    """``img`` (uint8 (h, w, 3), rows top-first) as an 8-bit PNG with OpenImageIO."""
    from hdribl_addon.core.oiio import oiio

    OIIO = oiio()
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], img.shape[2], OIIO.UINT8)
    cli.oiio_write(OIIO, path, spec, np.ascontiguousarray(img))


def run_check(cli, scene, hdr: np.ndarray, samples: int, cycles_path: str, error_path: str):
    """Render the Cycles reference and the masks, write the Cycles image to ``cycles_path`` and
    the error map to ``error_path``; returns (core Check, the summary's text after "render.py: ")."""
    from hdribl_addon.core import reference_check as rc
    from scenes.cycles_reference import render_cycles_reference

    test = np.array(hdr, dtype=np.float32, copy=True)  # before any other render
    h, w = test.shape[:2]
    if scene.render.use_border:
        raise CheckError("--reference: the scene renders a border (Output > Format > Render Region); "
                         "the check compares whole frames, turn the border off")
    t0 = time.perf_counter()
    with CyclesWorld(scene, cli.bridge) as world, cli.quiet():  # Cycles' "Saved: <temporary file>" line
        try:
            reference = render_cycles_reference(scene, samples, w, h)
        except RuntimeError as exc:
            message = str(exc).strip().splitlines()[-1] if str(exc).strip() else "failed"
            raise CheckError(f"--reference cycles: the Cycles render failed: {message}") from None
    t_cycles = time.perf_counter() - t0
    if reference.shape != test.shape:
        raise CheckError(f"--reference: Cycles rendered {reference.shape[1]}x{reference.shape[0]}, "
                         f"HDR IBL {w}x{h}")
    objects = visible_objects(scene, cli.bridge)
    users = material_users(objects)
    t1 = time.perf_counter()
    opaque, objects_mask, per_material, renders = masks(cli, scene, objects, users)
    t_masks = time.perf_counter() - t1
    result, err = rc.check(test if opaque is None else opaque, reference, objects_mask, per_material)
    cli.write_float_image(cycles_path, reference)
    write_png(cli, error_path, rc.error_map(err, matplotlib_labels()))
    left = len(users) - len(per_material)
    note = world.note + (f"; {left} of {len(users)} materials not checked (the {MAX_MATERIALS} used by the most "
                         "objects are)" if left > 0 else "")
    text = (f"reference cycles {samples} spp ({t_cycles:.1f} s; masks: {renders} HDR IBL renders, "
            f"{t_masks:.1f} s): {rc.summary(result)}{note}")
    return result, text
