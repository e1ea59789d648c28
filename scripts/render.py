"""Batch renders with the HDR IBL engine.

    python scripts/render.py [ARGS]                                 (bpy 5.0.1 wheel)
    blender -b [file.blend] --python scripts/render.py -- [ARGS]

Without --blend (and without a .blend opened by Blender) a demo scene is built. The PNG is
display-referred: the engine tone-maps and Blender's 'Standard' view transform (set here)
encodes sRGB. --hdr-output writes the scene-linear HDR pass (before exposure and tone
mapping) as a float EXR. Errors print one line and exit with status 2.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def _argv() -> list[str]:
    argv = sys.argv
    if "--" in argv:
        return argv[argv.index("--") + 1:]
    if os.path.basename(sys.executable).lower().startswith("blender") or "--python" in argv:
        return []
    return argv[1:]


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="render.py", description="Render a scene with the HDR IBL engine.")
    p.add_argument("--blend", help="scene file to render (default: a demo scene)")
    p.add_argument("--scene", default="default", choices=("default", "spheres", "teapot", "suzanne"),
                   help="demo scene to build when no .blend is given")
    p.add_argument("--probe", help="light probe (.hdr/.exr) or the name of a shipped probe (e.g. 'forest')")
    p.add_argument("--resolution", nargs=2, type=int, metavar=("W", "H"), help="output size in pixels")
    p.add_argument("--output", default=os.path.join("out", "render.png"), help="display image (PNG, JPEG, ...)")
    p.add_argument("--hdr-output", help="scene-linear HDR pass as a float EXR")
    p.add_argument("--stats", help="write the frame statistics as JSON")
    p.add_argument("--exposure-mode", choices=("AUTO", "MANUAL"))
    p.add_argument("--exposure", type=float, help="manual exposure in stops (implies --exposure-mode MANUAL)")
    p.add_argument("--tonemap", choices=("REINHARD_RGB", "REINHARD_LUMINANCE", "NONE"))
    p.add_argument("--storage", choices=("RGBE8", "RGBE16", "FP16", "FP32"))
    p.add_argument("--cube-size", type=int)
    p.add_argument("--no-bloom", action="store_true", help="turn bloom off")
    p.add_argument("--vignette", action="store_true", help="turn the vignette on")
    p.add_argument("--frame", type=int, help="scene frame to render")
    return p.parse_args(argv)


class CLIError(Exception):
    pass


def _load_addon():
    """The registered hdribl package: an installed extension if Blender has one enabled,
    else this repository's hdribl_addon, registered here."""
    import importlib

    import bpy

    for cls in bpy.types.RenderEngine.__subclasses__():
        if getattr(cls, "bl_idname", "") == "HDRIBL":
            return importlib.import_module(cls.__module__.rsplit(".", 1)[0])
    import hdribl_addon

    hdribl_addon.register()
    return hdribl_addon


def _sub(addon, name: str):
    import importlib

    return importlib.import_module(f"{addon.__name__}.{name}")


def resolve_probe(value: str) -> str:
    """A path, or the name of a shipped probe (probes/index.json or probes/<name>.exr|.hdr)."""
    if os.path.isfile(value):
        return os.path.abspath(value)
    probes = os.path.join(ROOT, "probes")
    for ext in (".exr", ".hdr", ""):
        cand = os.path.join(probes, value + ext)
        if os.path.isfile(cand):
            return cand
    raise CLIError(f"probe not found: {value!r} (give a .hdr/.exr path or a name from probes/)")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(_argv() if argv is None else argv)
    try:
        return run(args)
    except CLIError as exc:
        print(f"render.py: error: {exc}", file=sys.stderr)
        return 2
    finally:
        _release_gpu()


def _release_gpu() -> None:
    """Free the engine's cached GPU objects inside a GPU context before the process exits."""
    mod = sys.modules.get("hdribl_addon.gpu.pipeline")
    if mod is None:
        return
    from hdribl_addon.headless import run_in_gpu_context

    run_in_gpu_context(mod.release_all)


def run(args) -> int:
    import bpy

    addon = _load_addon()
    frames = _sub(addon, "frames")
    bridge = _sub(addon, "scene")

    if args.blend:
        if not os.path.isfile(args.blend):
            raise CLIError(f".blend file not found: {args.blend!r}")
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
    elif not bpy.data.filepath:
        sys.path.insert(0, HERE)
        import demo_scenes

        demo_scenes.build_demo(args.scene)
    scene = bpy.context.scene
    s = scene.hdribl  # exposure and effects; the probe settings live on the World
    if (args.probe or args.storage or args.cube_size) and scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    if args.probe:
        scene.world.hdribl.probe = resolve_probe(args.probe)
    if args.exposure is not None:
        s.exposure_mode, s.exposure = "MANUAL", args.exposure
    if args.exposure_mode:
        s.exposure_mode = args.exposure_mode
    if args.tonemap:
        s.tonemap = args.tonemap
    if args.storage:
        scene.world.hdribl.storage = args.storage
    if args.cube_size:
        scene.world.hdribl.cube_size = args.cube_size
    if args.no_bloom:
        s.use_bloom = False
    if args.vignette:
        s.use_vignette = True
    if args.frame is not None:
        scene.frame_set(args.frame)
    if args.resolution:
        w, h = args.resolution
        if w < 1 or h < 1:
            raise CLIError("--resolution needs positive sizes")
        scene.render.resolution_x, scene.render.resolution_y = w, h
        scene.render.resolution_percentage = 100
    scene.render.engine = "HDRIBL"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    if scene.camera is None:
        raise CLIError("the scene has no active camera")

    req = bridge.probe_request(scene)

    out = os.path.abspath(args.output)
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    scene.render.filepath = out
    ext = os.path.splitext(out)[1].lower()
    fmt = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".exr": "OPEN_EXR", ".tif": "TIFF", ".tiff": "TIFF"}.get(ext)
    if fmt is None:
        raise CLIError(f"unsupported output format {ext!r} (use .png, .jpg, .exr or .tif)")
    scene.render.image_settings.file_format = fmt
    scene.render.use_file_extension = False
    frames.capture_images(bool(args.hdr_output))
    before = frames.of_scene(scene)
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as exc:  # the engine's report({'ERROR'}): a bad probe, no camera, ...
        message = str(exc).strip().splitlines()[-1] if str(exc).strip() else "render failed"
        raise CLIError(message.removeprefix("Error: ").removeprefix("HDR IBL: ")) from None
    log = frames.of_scene(scene)
    if log is before:
        raise CLIError("the engine produced no frame (see the messages above)")
    last = log.last
    if args.hdr_output:
        write_exr(os.path.abspath(args.hdr_output), last.hdr)
    if args.stats:
        if last.irradiance_error is not None:  # the fp64 estimate, computed on demand (not in the frame)
            last.stats["probe"]["irradiance"]["error"] = last.irradiance_error()
        with open(args.stats, "w", encoding="utf-8") as f:
            json.dump(last.stats, f, indent=2, default=float)
    ms = sum(last.stats.get("pass_ms", {}).values())
    print(f"render.py: wrote {out} ({scene.render.resolution_x}x{scene.render.resolution_y}, "
          f"probe {os.path.basename(req.path)}, GPU passes {ms:.0f} ms)")
    return 0


def write_exr(path: str, rgba) -> None:
    """Write a (h, w, 4) float32 array, rows bottom-up, as a float EXR with OpenImageIO."""
    import numpy as np

    from hdribl_addon.core.oiio import oiio  # pure module: the repository copy is fine

    OIIO = oiio()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    img = np.ascontiguousarray(rgba[::-1], dtype=np.float32)
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], 4, OIIO.FLOAT)
    spec.channelnames = ("R", "G", "B", "A")
    out = OIIO.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise CLIError(f"cannot write {path!r}: {OIIO.geterror()}")
    out.write_image(img)
    out.close()


if __name__ == "__main__":
    code = main()
    if code:
        sys.exit(code)
