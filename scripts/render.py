"""Batch renders with the HDR IBL engine.

    python scripts/render.py [ARGS]                                 (bpy 5.0.1 wheel)
    blender -b [file.blend] --python scripts/render.py -- [ARGS]

Without --blend (and without a .blend opened by Blender) a demo scene is built. The PNG is
display-referred: the engine tone-maps and Blender's 'Standard' view transform (set here)
encodes sRGB. --hdr-output writes the scene-linear HDR pass (before exposure and tone
mapping) as a float image (.exr, .hdr or .tif). Every error - a bad option, a missing, corrupt or
non-.blend --blend file, a missing or unreadable probe, an unknown or non-float output format, an
output folder that cannot be created or written - prints exactly one line
``render.py: error: ...`` on stderr and exits with status 2, writing no file: the options and
the output paths are checked before anything is rendered, and the folders made for the outputs
are removed again if the render then fails.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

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


class _Parser(argparse.ArgumentParser):
    """argparse, but an error is the one documented line (argparse prints the usage first)."""

    def error(self, message):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


# display formats Blender writes (--output) and float formats OpenImageIO writes (--hdr-output)
OUTPUT_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".exr": "OPEN_EXR", ".tif": "TIFF",
                  ".tiff": "TIFF"}
HDR_FORMATS = (".exr", ".hdr", ".tif", ".tiff")
# a .blend starts with "BLENDER", or is gzip- or zstd-compressed (Blender's "Compress" option)
BLEND_MAGIC = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = _Parser(prog="render.py", description="Render a scene with the HDR IBL engine.")
    p.add_argument("--blend", help="scene file to render (default: a demo scene)")
    p.add_argument("--scene", default="default", choices=("default", "spheres", "teapot", "suzanne"),
                   help="demo scene to build when no .blend is given")
    p.add_argument("--probe", help="light probe (.hdr/.exr) or the name of a shipped probe (e.g. 'forest')")
    p.add_argument("--resolution", nargs=2, type=int, metavar=("W", "H"), help="output size in pixels")
    p.add_argument("--output", default=os.path.join("out", "render.png"), help="display image (PNG, JPEG, ...)")
    p.add_argument("--hdr-output", help="scene-linear HDR pass as a float image (.exr, .hdr or .tif)")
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
    made: list[str] = []
    try:
        check_inputs(args)
        return run(args, made)
    except CLIError as exc:
        _remove_made(made)
        print(f"render.py: error: {exc}", file=sys.stderr)
        return 2
    finally:
        _release_gpu()


def _output_paths(args) -> list[tuple[str, str]]:
    return [(opt, os.path.abspath(path)) for opt, path in
            (("--output", args.output), ("--hdr-output", args.hdr_output), ("--stats", args.stats)) if path]


def _check_writable(opt: str, path: str) -> None:
    """``path`` can be written: it is not a folder, and its folder exists and is writable, or
    can be created (the nearest existing parent is a writable folder)."""
    if os.path.isdir(path):
        raise CLIError(f"{opt} {path!r} is a folder, not a file")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise CLIError(f"{opt} {path!r} is not writable")
    folder = os.path.dirname(path)
    parent = folder
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise CLIError(f"{opt} {path!r}: cannot create folder {folder!r} ({parent!r} is a file)")
    # os.access says yes to root on any mount: try a throw-away file instead (deleted at once)
    try:
        tempfile.TemporaryFile(dir=parent).close()
    except OSError:
        what = "folder" if parent == folder else f"cannot create folder {folder!r}: parent"
        raise CLIError(f"{opt} {path!r}: {what} {parent!r} is not writable") from None


def check_inputs(args) -> None:
    """Every check that needs no scene, before anything is loaded or rendered."""
    ext = os.path.splitext(args.output)[1].lower()
    if ext not in OUTPUT_FORMATS:
        raise CLIError(f"unsupported output format {ext!r} for --output (use .png, .jpg, .exr or .tif)")
    if args.hdr_output:
        ext = os.path.splitext(args.hdr_output)[1].lower()
        if ext not in HDR_FORMATS:
            raise CLIError(f"--hdr-output needs a float format (.exr, .hdr or .tif), not {ext or 'no extension'!r}")
    if args.resolution and (args.resolution[0] < 1 or args.resolution[1] < 1):
        raise CLIError("--resolution needs positive sizes")
    if args.cube_size is not None and args.cube_size < 1:
        raise CLIError("--cube-size needs a positive size")
    paths = _output_paths(args)
    for opt, path in paths:
        _check_writable(opt, path)
    seen: dict[str, str] = {}
    for opt, path in paths:
        if path in seen:
            raise CLIError(f"{seen[path]} and {opt} name the same file {path!r}")
        seen[path] = opt
    if args.blend:
        _check_blend(args.blend)
    if args.probe:
        resolve_probe(args.probe)


def _check_blend(path: str) -> None:
    if not os.path.isfile(path):
        raise CLIError(f".blend file not found: {path!r}")
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as exc:
        raise CLIError(f"cannot read .blend file {path!r}: {exc.strerror}") from None
    if not head.startswith(BLEND_MAGIC):
        raise CLIError(f"not a .blend file: {path!r}")


def _make_folder(opt: str, path: str, made: list[str]) -> None:
    """Create the folder of ``path`` (and its missing parents), remembering what was made."""
    folder = os.path.dirname(path)
    missing = []
    while folder and not os.path.exists(folder):
        missing.append(folder)
        folder = os.path.dirname(folder)
    for d in reversed(missing):
        try:
            os.mkdir(d)
        except OSError as exc:
            raise CLIError(f"{opt} {path!r}: cannot create folder {d!r}: {exc.strerror}") from None
        made.append(d)


def _remove_new(paths: list[str]) -> None:
    """Remove the output files a failed run wrote (only those that did not exist before it)."""
    for path in paths:
        if os.path.isfile(path):
            os.remove(path)


def _remove_made(made: list[str]) -> None:
    """Undo :func:`_make_folder` after a failed render: remove the folders it made, if empty."""
    for d in reversed(made):
        try:
            os.rmdir(d)
        except OSError:
            pass  # not empty (something else wrote there): leave it


def _release_gpu() -> None:
    """Free the engine's cached GPU objects inside a GPU context before the process exits."""
    mod = sys.modules.get("hdribl_addon.gpu.pipeline")
    if mod is None:
        return
    from hdribl_addon.headless import run_in_gpu_context

    run_in_gpu_context(mod.release_all)


def run(args, made: list[str]) -> int:
    """Render after :func:`check_inputs`; ``made`` collects the folders created for the outputs."""
    import bpy

    addon = _load_addon()
    frames = _sub(addon, "frames")
    bridge = _sub(addon, "scene")

    if args.blend:
        try:
            bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
        except RuntimeError as exc:  # corrupt or truncated file
            msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else "unreadable"
            raise CLIError(f"cannot open .blend file {args.blend!r}: {msg.removeprefix('Error: ')}") from None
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
    scene.render.filepath = out
    scene.render.image_settings.file_format = OUTPUT_FORMATS[os.path.splitext(out)[1].lower()]
    scene.render.use_file_extension = False
    for opt, path in _output_paths(args):
        _make_folder(opt, path, made)
    frames.capture_images(bool(args.hdr_output))
    before = frames.of_scene(scene)
    new = [path for _, path in _output_paths(args) if not os.path.exists(path)]
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as exc:  # the engine's report({'ERROR'}): a bad probe, no camera, ...
        _remove_new(new)
        message = str(exc).strip().splitlines()[-1] if str(exc).strip() else "render failed"
        raise CLIError(message.removeprefix("Error: ").removeprefix("HDR IBL: ")) from None
    log = frames.of_scene(scene)
    if log is before or not os.path.isfile(out):
        _remove_new(new)
        raise CLIError("the engine produced no frame (see the messages above)")
    last = log.last
    try:
        if args.hdr_output:
            write_float_image(os.path.abspath(args.hdr_output), last.hdr)
        if args.stats:
            if last.irradiance_error is not None:  # the fp64 estimate, computed on demand (not in the frame)
                last.stats["probe"]["irradiance"]["error"] = last.irradiance_error()
            with open(args.stats, "w", encoding="utf-8") as f:
                json.dump(last.stats, f, indent=2, default=float)
    except (CLIError, OSError) as exc:  # checked before the render; a full disk still lands here
        _remove_new(new)
        raise CLIError(str(exc) if isinstance(exc, CLIError) else f"cannot write output: {exc}") from None
    ms = sum(last.stats.get("pass_ms", {}).values())
    print(f"render.py: wrote {out} ({scene.render.resolution_x}x{scene.render.resolution_y}, "
          f"probe {os.path.basename(req.path)}, GPU passes {ms:.0f} ms)")
    return 0


def write_float_image(path: str, rgba) -> None:
    """Write a (h, w, 4) float32 array, rows bottom-up, as a float image with OpenImageIO:
    .exr and .tif keep RGBA in 32-bit float; .hdr (Radiance RGBE) holds RGB only."""
    import numpy as np

    from hdribl_addon.core.oiio import oiio  # pure module: the repository copy is fine

    OIIO = oiio()
    img = np.ascontiguousarray(rgba[::-1], dtype=np.float32)
    if path.lower().endswith(".hdr"):
        img = np.ascontiguousarray(img[..., :3])
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], img.shape[2], OIIO.FLOAT)
    spec.channelnames = ("R", "G", "B", "A")[:img.shape[2]]
    out = OIIO.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise CLIError(f"cannot write {path!r}: {OIIO.geterror()}")
    ok = out.write_image(img)
    out.close()
    if not ok:
        raise CLIError(f"cannot write {path!r}: {OIIO.geterror()}")


if __name__ == "__main__":
    code = main()
    if code:
        sys.exit(code)
