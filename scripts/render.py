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
are removed again if the render then fails. Checked up front too: a file or folder name over
255 bytes (NAME_MAX; the temporary names beside the outputs stay short), a probe, .blend or
exposure track that is a folder or not a regular file (said so, not "not found"), and every
numeric option against the range of the Blender property it sets (``--cube-size`` 16-2048,
``--resolution`` 4-65536, ``--exposure`` -64-64, frames within Blender's). A leading ``~`` in
a path option (or a file path given with --set) is the home folder. An error the engine or
Blender reports during the render is printed once, as render.py's line (Blender's own copy
of it on stdout is left out).

Animations and render farms (docs/render-farm.md): ``--frames 1-250`` (also ``1-250:5`` and
``1,5,10-20``) renders each frame to ``--output`` with its ``#`` run replaced by the zero-padded
frame number (``out/f_####.png``; without ``#`` and several frames, ``####`` is inserted before
the extension); ``--hdr-output`` and ``--stats`` take the same patterns. With automatic exposure
and adaptation on, the exposure of every frame comes from an exposure track
(hdribl_addon/core/exposure_track.py): computed by a low-resolution pre-pass over the scene's
whole frame range, saved as JSON beside the output (or to ``--exposure-track``), and reused
when ``--exposure-track`` names an existing file; so any split of the frames over processes
renders the same pixels as one process. ``--track-only`` computes the track and renders
nothing (a farm's first step). Every file is written to a temporary name and renamed;
``--no-overwrite`` (or the scene's Output > Overwrite off) skips frames whose file exists and
``--placeholder`` (or Output > Placeholders) claims a frame with an empty file first, so
several workers can share a folder. ``--output x.exr`` writes a multilayer EXR (Combined and
HDR passes) with OpenImageIO, compressed with ``--exr-codec`` (rle: lossless) and Combined as
half floats unless ``--exr-float-combined``. ``--set KEY=VALUE`` sets any ``scene.hdribl`` or
``world.hdribl`` setting (``key_base=0.18``, ``world.storage=RGBE8``).

Reference check (scripts/render_reference.py): ``--reference cycles [--samples N]`` renders the
still again with Cycles (CPU, N = 64 samples, no denoising, seed 0) and writes, beside
``--output out/f.png``, ``out/f.cycles.exr`` (scene-linear) and ``out/f.error.png`` (the
per-pixel relative error of the HDR pass, hdribl_addon/core/reference_check.py, with a legend),
then one summary line: median and p90 over the objects and the background, the three worst
materials. Stills only: with ``--frames`` or ``--track-only`` it is an error.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from types import SimpleNamespace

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
# --exr-codec: the multilayer EXR's compression (OpenEXR, through OpenImageIO). Lossless ones keep
# the HDR pass bit for bit; the lossy ones compress every channel of the file, the HDR pass too
EXR_LOSSLESS = ("zip", "zips", "piz", "rle", "none")
EXR_LOSSY = ("pxr24", "dwaa", "dwab")
# rle with a half Combined: the fastest lossless choice that is also smaller than 32-bit zip
# (1920 x 1080 demo frame, 2-core llvmpipe machine: 0.67 s and 35 MB vs zip's 1.64 s and 46 MB;
# README "Multilayer EXR compression", bench/farm.py exr_codecs)
DEFAULT_EXR_CODEC = "rle"
# --reference cycles: samples per pixel (Cycles' own limit; render_reference.DEFAULT_SAMPLES = 64)
REFERENCE_MAX_SAMPLES = 1 << 24
REFERENCE_OUTPUTS = ("--reference (Cycles image)", "--reference (error map)")
# a .blend starts with "BLENDER", or is gzip- or zstd-compressed (Blender's "Compress" option)
BLEND_MAGIC = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = _Parser(prog="render.py", description="Render a scene with the HDR IBL engine.")
    p.add_argument("--blend", help="scene file to render (default: a demo scene)")
    p.add_argument("--scene", default="default", choices=("default", "spheres", "teapot", "suzanne", "textured"),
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
    p.add_argument("--frame", type=int, help="scene frame to render as a still (exposure at its target)")
    p.add_argument("--frames", metavar="SPEC",
                   help="frames of the animation to render: A-B, A-B:STEP, or a comma list of those and single frames")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set a scene.hdribl or world.hdribl setting (repeatable), e.g. key_base=0.18")
    p.add_argument("--exposure-track", metavar="JSON",
                   help="exposure track to read (it must exist and match the scene), or where --track-only writes it")
    p.add_argument("--track-only", action="store_true",
                   help="compute the exposure track of the scene's frame range and render nothing")
    p.add_argument("--no-overwrite", action="store_true", help="skip frames whose output file exists")
    p.add_argument("--placeholder", action="store_true",
                   help="claim each frame with an empty output file before rendering it (shared folders)")
    p.add_argument("--quiet", action="store_true", help="print errors only")
    p.add_argument("--exr-codec", choices=EXR_LOSSLESS + EXR_LOSSY, default=DEFAULT_EXR_CODEC,
                   help=f"compression of a multilayer EXR --output (default {DEFAULT_EXR_CODEC}; lossless: "
                        f"{', '.join(EXR_LOSSLESS)}; lossy, the HDR pass too: {', '.join(EXR_LOSSY)})")
    p.add_argument("--exr-float-combined", action="store_true",
                   help="store the multilayer EXR's Combined pass as 32-bit float (default: half, which holds "
                        "the tone-mapped [0, 1] image to 1/2048); the HDR pass is always 32-bit float")
    p.add_argument("--reference", choices=("cycles",),
                   help="also render the still with Cycles and write it, an error map and one summary line "
                        "(scripts/render_reference.py)")
    p.add_argument("--samples", type=int, help="Cycles samples per pixel for --reference (default 64)")
    args = p.parse_args(argv)
    expand_user_paths(args)
    if args.frames is not None and args.frame is not None:
        p.error("--frame and --frames cannot be combined")
    if args.frames is not None:
        try:
            args.frame_list = parse_frames(args.frames)
        except ValueError as exc:
            p.error(f"argument --frames: {exc}")
    else:
        args.frame_list = None
    if args.samples is not None and not args.reference:
        p.error("--samples needs --reference cycles")
    if args.samples is not None and not 1 <= args.samples <= REFERENCE_MAX_SAMPLES:
        p.error(f"argument --samples: {args.samples} is outside 1 .. {REFERENCE_MAX_SAMPLES}")
    if args.reference and (args.frames is not None or args.track_only):
        p.error(f"--reference checks a still: it cannot be combined with {'--frames' if args.frames else '--track-only'} "
                "(check one frame with --frame N)")
    return args


# the options that name files: a leading ~ is the user's home folder, as in a shell (which
# leaves ``--output=~/x.png`` and quoted paths alone)
PATH_OPTIONS = ("blend", "probe", "output", "hdr_output", "stats", "exposure_track")


def expand_user_paths(args) -> None:
    """``~`` and ``~user`` at the start of every path option -> the home folder."""
    for name in PATH_OPTIONS:
        value = getattr(args, name)
        if value:
            setattr(args, name, os.path.expanduser(value))


_FRAME_PART = re.compile(r"^(\d+)(?:-(\d+)(?::(\d+))?)?$")


def parse_frames(spec: str) -> list[int]:
    """'1-8' -> 1..8, '1-8:3' -> 1, 4, 7, '1,3,5-6' -> 1, 3, 5, 6 (order kept, repeats dropped)."""
    out: list[int] = []
    for part in spec.replace(" ", "").split(","):
        m = _FRAME_PART.match(part)
        if not m:
            raise ValueError(f"{part!r} is not a frame, A-B or A-B:STEP")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) is not None else a
        step = int(m.group(3)) if m.group(3) is not None else 1
        if b < a:
            raise ValueError(f"{part!r}: the range ends before it starts")
        if step < 1:
            raise ValueError(f"{part!r}: the step must be at least 1")
        out += [f for f in range(a, b + 1, step) if f not in out]
    return out


def frame_path(pattern: str, frame: int, several: bool) -> str:
    """``pattern`` with its last run of '#' replaced by ``frame``, zero-padded to the run's
    length (Blender's rule); without '#', '####' is inserted before the extension when
    ``several`` frames share the pattern."""
    runs = list(re.finditer(r"#+", os.path.basename(pattern)))
    if not runs:
        if not several:
            return pattern
        root, ext = os.path.splitext(pattern)
        return f"{root}{frame:04d}{ext}"
    m = runs[-1]
    head = len(pattern) - len(os.path.basename(pattern))
    return pattern[:head + m.start()] + f"{frame:0{m.end() - m.start()}d}" + pattern[head + m.end():]


def default_track_path(output: str) -> str:
    """``out/f_####.png`` -> ``out/f.exposure_track.json`` (beside the output)."""
    root = os.path.splitext(output)[0]
    folder, name = os.path.split(root)
    name = re.sub(r"[#]+", "", name).rstrip("_-. ") or "render"
    return os.path.join(folder, name + ".exposure_track.json")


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
    problem = not_a_file(value)
    if problem:
        raise CLIError(f"probe {value!r} {problem}; give a .hdr/.exr image file or a name from probes/")
    raise CLIError(f"probe not found: {value!r} (give a .hdr/.exr path or a name from probes/)")


def not_a_file(path: str) -> str | None:
    """What is at ``path`` when it exists but is not a regular file (a folder, a FIFO, a
    socket, a device), as the end of a sentence; None when it is a file or nothing is there.
    A FIFO is never opened: reading one would wait for a writer."""
    import stat

    if os.path.isdir(path):
        return "is a folder, not a file"
    if os.path.lexists(path) and not os.path.isfile(path):
        if not os.path.exists(path):
            return "is a broken symbolic link"
        mode = os.stat(path).st_mode
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "something else")
        return f"is not a regular file but {kind}"
    return None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(_argv() if argv is None else argv)
    made: list[str] = []
    quiet = _QuietStdout(args.quiet)
    try:
        # --quiet: Blender's own lines (importing bpy for the range checks, "Saved: ...") go too,
        # errors stay on stderr
        with quiet:
            check_inputs(args)
            return run(args, made)
    except CLIError as exc:
        _remove_made(made)
        print(f"render.py: error: {exc}", file=sys.stderr)
        return 2
    finally:
        _release_gpu()


class _QuietStdout:
    """Send file descriptor 1 (Python's and Blender's C-level prints) to /dev/null while on."""

    def __init__(self, on: bool):
        self.on, self.saved = on, None

    def __enter__(self):
        if self.on:
            sys.stdout.flush()
            self.saved = os.dup(1)
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 1)
            os.close(null)
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            sys.stdout.flush()
            os.dup2(self.saved, 1)
            os.close(self.saved)
            self.saved = None
        return False


def _output_paths(args, frame: int | None = None) -> list[tuple[str, str]]:
    """(option, absolute path) of every output; with --frames, the paths of ``frame`` (default:
    the first frame of the list)."""
    several = bool(args.frame_list) and len(args.frame_list) > 1
    if args.frame_list and frame is None:
        frame = args.frame_list[0]
    out = []
    for opt, path in (("--output", args.output), ("--hdr-output", args.hdr_output), ("--stats", args.stats)):
        if path:
            out.append((opt, os.path.abspath(frame_path(path, frame, several) if args.frame_list else path)))
    if getattr(args, "reference", None):  # a still only (parse_args): beside --output
        root = os.path.splitext(os.path.abspath(args.output))[0]
        out += list(zip(REFERENCE_OUTPUTS, (root + ".cycles.exr", root + ".error.png")))
    return out


# the longest name of one file or folder, in bytes: 255 on Linux (ext4, tmpfs, NFS: NAME_MAX),
# macOS (APFS) and Windows (NTFS, in UTF-16 units); a longer --output name would fail only when
# the file is written, after the render
NAME_MAX = 255


def check_name_lengths(opt: str, path: str) -> None:
    """CLIError when a file or folder name in ``path`` is longer than NAME_MAX bytes."""
    for part in path.split(os.sep):
        n = len(os.fsencode(part))
        if n > NAME_MAX:
            short = part if len(part) <= 40 else f"{part[:20]}...{part[-16:]}"
            raise CLIError(f"{opt}: the name {short!r} is {n} bytes long; a file or folder name has at most "
                           f"{NAME_MAX} bytes")


def _check_writable(opt: str, path: str) -> None:
    """``path`` can be written: its names are not too long, it is not a folder, and its folder
    exists and is writable, or can be created (the nearest existing parent is a writable folder)."""
    check_name_lengths(opt, path)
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
    check_ranges(args)
    frames = args.frame_list or [None]
    paths = [] if args.track_only else _output_paths(args, frames[0])
    for opt, path in paths + ([] if args.track_only else _output_paths(args, frames[-1])):
        _check_writable(opt, path)
    seen: dict[str, str] = {}
    for opt, path in paths:
        if path in seen:
            raise CLIError(f"{seen[path]} and {opt} name the same file {path!r}")
        seen[path] = opt
    if args.exposure_track and not args.track_only:
        problem = not_a_file(args.exposure_track)
        if problem:
            raise CLIError(f"exposure track {args.exposure_track!r} {problem}")
        if not os.path.isfile(args.exposure_track):
            raise CLIError(f"exposure track not found: {args.exposure_track!r} (make it with --track-only)")
        from hdribl_addon.core import exposure_track

        try:
            args.track = exposure_track.load(args.exposure_track)
        except exposure_track.TrackError as exc:
            raise CLIError(str(exc)) from None
    if args.track_only:  # the track spans the scene's frame range whatever frames are asked
        _check_writable("--exposure-track", os.path.abspath(_track_path(args)))
    for text in args.set:
        if "=" not in text or not text.partition("=")[0].strip():
            raise CLIError(f"--set needs KEY=VALUE, not {text!r}")
    if args.blend:
        _check_blend(args.blend)
    if args.probe:
        resolve_probe(args.probe)


def check_ranges(args) -> None:
    """Every numeric option inside the range of the Blender property it sets (its hard
    minimum and maximum, as the property's own field enforces them in the interface), so a
    value Blender would clamp silently (``--cube-size 100000`` -> 2048) is an error instead."""
    import bpy

    _load_addon()  # the add-on's properties, with their ranges
    render = bpy.types.RenderSettings.bl_rna.properties
    scene = bpy.types.Scene.bl_rna.properties
    hd_scene = bpy.types.Scene.hdribl.keywords["type"].bl_rna.properties
    hd_world = bpy.types.World.hdribl.keywords["type"].bl_rna.properties
    checks = []  # (option, value, RNA property, its name for the message)
    if args.resolution:
        checks += [("--resolution", args.resolution[0], render["resolution_x"], "render.resolution_x"),
                   ("--resolution", args.resolution[1], render["resolution_y"], "render.resolution_y")]
    if args.cube_size is not None:
        checks.append(("--cube-size", args.cube_size, hd_world["cube_size"], "world.hdribl.cube_size"))
    if args.exposure is not None:
        checks.append(("--exposure", args.exposure, hd_scene["exposure"], "scene.hdribl.exposure"))
    if args.frame is not None:
        checks.append(("--frame", args.frame, scene["frame_current"], "scene.frame_current"))
    if args.frame_list:
        checks += [("--frames", f, scene["frame_current"], "scene.frame_current")
                   for f in (min(args.frame_list), max(args.frame_list))]
    for opt, value, prop, name in checks:
        if value != value or not prop.hard_min <= value <= prop.hard_max:  # NaN too
            raise CLIError(f"{opt} {_number(value)} is outside {_number(prop.hard_min)} .. {_number(prop.hard_max)} "
                           f"(the range of {name})")


def _number(v) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def _track_path(args) -> str:
    return args.exposure_track or default_track_path(args.output)


def _check_blend(path: str) -> None:
    problem = not_a_file(path)
    if problem:
        raise CLIError(f".blend file {path!r} {problem}")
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


def _say(args, text: str) -> None:
    if not args.quiet:
        print(text, flush=True)


def _parse_value(prop, name: str, text: str):
    """``text`` as a value of the RNA property ``prop``; CLIError for a bad one."""
    t = prop.type
    if t == "BOOLEAN":
        low = text.strip().lower()
        if low in ("1", "true", "on", "yes"):
            return True
        if low in ("0", "false", "off", "no"):
            return False
        raise CLIError(f"--set {name}: {text!r} is not a boolean (use true or false)")
    if t == "ENUM":
        ids = [item.identifier for item in prop.enum_items]
        if text not in ids:
            raise CLIError(f"--set {name}: {text!r} is not one of {', '.join(ids)}")
        return text
    if t in ("INT", "FLOAT"):
        try:
            value = int(text) if t == "INT" else float(text)
        except ValueError:
            raise CLIError(f"--set {name}: {text!r} is not {'an integer' if t == 'INT' else 'a number'}") from None
        if value != value or not (prop.hard_min <= value <= prop.hard_max):
            raise CLIError(f"--set {name}: {text!r} is outside {prop.hard_min:g} .. {prop.hard_max:g}")
        return value
    if t == "STRING":  # a file path setting (world.probe, flare_dirt_image) expands ~ as the path options do
        return os.path.expanduser(text) if prop.subtype in ("FILE_PATH", "DIR_PATH") else text
    raise CLIError(f"--set {name}: settings of type {t} cannot be set from the command line")


def apply_settings(scene, items: list[str]) -> None:
    """--set KEY=VALUE: KEY a property of scene.hdribl or world.hdribl, optionally prefixed
    ``scene.`` / ``world.``."""
    import bpy

    for text in items:
        key, _, value = text.partition("=")
        key = key.strip()
        owner, _, name = key.rpartition(".")
        kinds = {"scene": bpy.types.Scene.hdribl, "world": bpy.types.World.hdribl}
        if owner and owner not in kinds:
            raise CLIError(f"--set {key}: unknown prefix {owner!r} (use scene. or world.)")
        found = None
        for kind in ([owner] if owner else ["scene", "world"]):
            rna = kinds[kind].keywords["type"].bl_rna
            if name in rna.properties and name not in ("rna_type", "name"):
                found = kind, rna.properties[name]
                break
        if found is None:
            names = sorted(p.identifier for kind in kinds.values()
                           for p in kind.keywords["type"].bl_rna.properties if p.identifier not in ("rna_type", "name"))
            raise CLIError(f"--set: unknown setting {key!r} (known: {', '.join(names)})")
        kind, prop = found
        if kind == "world" and scene.world is None:
            scene.world = bpy.data.worlds.new("World")
        group = scene.hdribl if kind == "scene" else scene.world.hdribl
        setattr(group, name, _parse_value(prop, key, value))


# settings of scene.hdribl that change the pre-pass's targets or the adaptation: the track's key
TRACK_SETTINGS = ("exposure_mode", "key_base", "exposure_min", "exposure_max", "use_percentiles", "percentile_low",
                  "percentile_high", "use_adaptation", "adapt_speed_up", "adapt_speed_down", "adapt_delay",
                  "use_camera_cuts")


def _file_sha256(path: str) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def track_key(args, scene, req, prepass: tuple[int, int]) -> dict:
    """What an exposure track depends on (core/exposure_track.py): the scene (its .blend's
    content, or the demo scene's name), the probe file and its storage, the exposure and
    adaptation settings, the frame range, the frame rate and the pre-pass size."""
    import bpy

    s = scene.hdribl
    blend = args.blend or bpy.data.filepath  # --blend, or the file Blender opened (blender -b x.blend)
    key = {"scene": scene.name,
           "source": (f"blend {os.path.basename(blend)} sha256 {_file_sha256(blend)}" if blend
                      else f"demo {args.scene}"),
           "probe": (f"{os.path.basename(req.path)} sha256 {_file_sha256(req.path)}" if req.color is None
                     else f"uniform {[round(c, 9) for c in req.color]}"),
           "probe_settings": [req.storage, req.cube_size, round(req.rotation, 9), req.layout, round(req.strength, 9)],
           "frame_range": [scene.frame_start, scene.frame_end],
           "fps": scene.render.fps / scene.render.fps_base,
           "prepass": list(prepass)}
    for name in TRACK_SETTINGS:
        v = getattr(s, name)
        key[name] = round(v, 9) if isinstance(v, float) else v
    return key


def compute_track(args, scene, frames_mod, track_mod, key: dict):
    """The low-resolution pre-pass over the scene's whole frame range -> an exposure Track."""
    import bpy

    r = scene.render
    old = r.resolution_x, r.resolution_y, r.resolution_percentage, scene.frame_current
    r.resolution_x, r.resolution_y = key["prepass"]
    r.resolution_percentage = 100
    track_mod.use(scene.name, None)
    targets, cameras = [], []
    t0 = time.perf_counter()
    try:
        for f in range(scene.frame_start, scene.frame_end + 1):
            scene.frame_set(f)  # also switches to the camera of a marker bound to one
            cameras.append(scene.camera.name if scene.camera is not None else None)
            before = frames_mod.of_scene(scene)
            count = before.count if before is not None else 0
            _render_call(bpy, write=False)
            log = frames_mod.of_scene(scene)
            if log is None or (log is before and log.count == count):
                raise CLIError(f"the exposure pre-pass produced no frame {f} (see the messages above)")
            target = log.last.stats["post"]["target_stops"]
            if target is None:
                raise CLIError("the exposure pre-pass needs automatic exposure")
            targets.append(float(target))
    finally:
        r.resolution_x, r.resolution_y, r.resolution_percentage = old[:3]
        scene.frame_set(old[3])
    s = scene.hdribl
    cuts = track_mod.cut_indices(cameras) if s.use_camera_cuts else ()  # a camera cut starts again
    stops = track_mod.adapt(targets, key["fps"], s.adapt_speed_up, s.adapt_speed_down, s.adapt_delay,
                            s.use_adaptation, cuts)
    ms = (time.perf_counter() - t0) * 1000.0
    return track_mod.Track(key=key, frame_start=scene.frame_start, targets=targets, stops=stops, prepass_ms=ms)


def _render_call(bpy, write: bool) -> None:
    with _OperatorReports() as reports:
        try:
            bpy.ops.render.render(write_still=write)
        except RuntimeError as exc:  # the engine's report({'ERROR'}): a bad probe, no camera, ...
            reports.raised(exc)
            message = str(exc).strip().splitlines()[-1] if str(exc).strip() else "render failed"
            raise CLIError(message.removeprefix("Error: ").removeprefix("HDR IBL: ")) from None


class _OperatorReports:
    """One line per error: an operator that fails (``bpy.ops``) raises its error reports as a
    RuntimeError and, headless, Blender prints the same reports on stdout too ("Error: HDR IBL:
    render size ..."), so without this the user reads each error twice, Blender's line and
    render.py's. While on, file descriptor 1 goes to a temporary file; on exit its lines go
    back to stdout in order, less the lines of the error that was raised (:meth:`raised`),
    which render.py prints once, on stderr. Everything else Blender prints ("Saved: ...",
    warnings) is kept."""

    def __init__(self):
        self.saved = self.file = None
        self.drop: set[str] = set()

    def raised(self, exc: BaseException) -> None:
        self.drop |= {line.strip() for line in str(exc).splitlines() if line.strip()}

    def __enter__(self):
        sys.stdout.flush()
        self.file = tempfile.TemporaryFile()
        self.saved = os.dup(1)
        os.dup2(self.file.fileno(), 1)
        return self

    def __exit__(self, *exc):
        sys.stdout.flush()
        _flush_c_stdout()  # Blender's printf lines still in the C library's buffer
        os.dup2(self.saved, 1)
        os.close(self.saved)
        self.file.seek(0)
        keep = [line for line in self.file.read().decode("utf-8", "replace").splitlines(keepends=True)
                if line.strip() not in self.drop]
        self.file.close()
        if keep:
            sys.stdout.write("".join(keep))
            sys.stdout.flush()
        return False


def _flush_c_stdout() -> None:
    """fflush(NULL): C-level output of Blender still buffered goes to the current descriptor."""
    import ctypes

    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to load by name (Windows): Blender flushes its reports
        pass


def _temp_name(path: str) -> str:
    """A hidden name beside ``path`` for writing it before the rename (same folder: same disk).
    Short whatever the final name's length (at most 32 bytes of it, the process id, a CRC-32 of
    the whole name so that two outputs with the same start differ, the extension): a final name
    of up to NAME_MAX bytes always has a temporary name that fits."""
    import zlib

    folder, name = os.path.split(path)
    root, ext = os.path.splitext(name)  # the extension stays last: writers pick the format by it
    if len(os.fsencode(ext)) > 16:
        ext = ""  # not an image extension (a --stats name): no writer picks a format by it
    head = os.fsdecode(os.fsencode(root)[:32])  # surrogateescape: a cut UTF-8 sequence round-trips
    tag = zlib.crc32(os.fsencode(name))
    return os.path.join(folder, f".{head}.{os.getpid()}.{tag:08x}.tmp{ext}")


def _claim(path: str) -> bool:
    """Create an empty placeholder at ``path`` unless a file is there (False: another worker
    has the frame). O_EXCL makes the claim atomic between workers sharing a folder."""
    try:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
    except FileExistsError:
        return False
    return True


def run(args, made: list[str]) -> int:
    """Render after :func:`check_inputs`; ``made`` collects the folders created for the outputs."""
    import bpy

    addon = _load_addon()
    frames_mod = _sub(addon, "frames")
    bridge = _sub(addon, "bridge")
    track_mod = _sub(addon, "core.exposure_track")

    if args.blend:
        with _OperatorReports() as reports:
            try:
                bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
            except RuntimeError as exc:  # corrupt or truncated file
                reports.raised(exc)
                msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else "unreadable"
                raise CLIError(f"cannot open .blend file {args.blend!r}: {msg.removeprefix('Error: ')}") from None
    elif not bpy.data.filepath:
        from scenes import demo

        demo.build_demo(args.scene)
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
    apply_settings(scene, args.set)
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
    animation = args.frame_list is not None
    if animation:
        outside = [f for f in args.frame_list if not scene.frame_start <= f <= scene.frame_end]
        if outside:
            raise CLIError(f"frames {args.frames} are outside the scene's frame range "
                           f"{scene.frame_start}-{scene.frame_end} (first outside: {outside[0]})")

    req = bridge.probe_request(scene)
    # an exposure track: automatic exposure with adaptation, in an animation (or asked for)
    track = None
    wants_track = ((animation or args.track_only or args.exposure_track) and s.exposure_mode == "AUTO"
                   and (s.use_adaptation or args.track_only or args.exposure_track))
    if wants_track:
        w, h = bridge.render_size(scene)
        key = track_key(args, scene, req, track_mod.prepass_size(w, h))
        track = getattr(args, "track", None)
        if track is not None:
            try:
                track_mod.check_key(track, key, args.exposure_track)
            except track_mod.TrackError as exc:
                raise CLIError(str(exc)) from None
    elif args.track_only:
        raise CLIError("--track-only needs automatic exposure (--exposure-mode AUTO)")

    several = animation and len(args.frame_list) > 1
    todo = args.frame_list if animation else [scene.frame_current]
    out_ext = os.path.splitext(args.output)[1].lower()
    multilayer = out_ext == ".exr"
    scene.render.image_settings.file_format = OUTPUT_FORMATS[out_ext]
    scene.render.use_file_extension = False
    overwrite = scene.render.use_overwrite and not args.no_overwrite
    placeholder = args.placeholder or scene.render.use_placeholder
    if not args.track_only:
        for f in todo:
            for opt, path in _output_paths(args, f if animation else None):
                _make_folder(opt, path, made)
    if wants_track and track is None:
        path = os.path.abspath(_track_path(args))
        check_name_lengths("--exposure-track (the track beside --output)" if not args.exposure_track
                           else "--exposure-track", path)
        _make_folder("--exposure-track", path, made)
        track = compute_track(args, scene, frames_mod, track_mod, key)
        try:
            track.save(path)
        except OSError as exc:
            raise CLIError(f"cannot write exposure track {path!r}: {exc.strerror}") from None
        _say(args, f"render.py: exposure track of frames {track.frame_start}-{track.frame_end} "
                   f"({key['prepass'][0]}x{key['prepass'][1]} pre-pass, {track.prepass_ms / 1000:.1f} s) -> {path}")
    if args.track_only:
        return 0
    track_mod.use(scene.name, track)
    frames_mod.capture_images(bool(args.hdr_output) or multilayer or bool(args.reference))
    t_start = time.perf_counter()
    done = skipped = 0
    for i, f in enumerate(todo):
        t0 = time.perf_counter()
        paths = dict(_output_paths(args, f if animation else None))
        out = paths["--output"]
        if not overwrite and os.path.exists(out):
            skipped += 1
            _say(args, f"render.py: frame {i + 1}/{len(todo)} (scene frame {f}): skipped, {out} exists")
            continue
        if placeholder and not (_claim(out) if not overwrite else _touch(out)):
            skipped += 1
            _say(args, f"render.py: frame {i + 1}/{len(todo)} (scene frame {f}): skipped, claimed by another worker")
            continue
        claimed = out if placeholder else None
        temps = {opt: _temp_name(p) for opt, p in paths.items()}
        try:
            last = _render_frame(args, scene, frames_mod, bpy, f, animation, temps["--output"], multilayer)
            if args.hdr_output:
                write_float_image(temps["--hdr-output"], last.hdr)
            check = _reference_check(args, scene, frames_mod, bridge, last, temps) if args.reference else None
            if args.stats:
                _write_stats(temps["--stats"], last, f, track, check)
            for opt, p in paths.items():
                os.replace(temps[opt], p)
        except (CLIError, OSError) as exc:
            for p in temps.values():
                if os.path.exists(p):
                    os.remove(p)
            if claimed and os.path.isfile(claimed) and os.path.getsize(claimed) == 0:
                os.remove(claimed)  # give the frame back: a later run renders it
            # the final names were never written (only renamed to once complete): frames
            # finished before this one, and files of earlier runs, stay as they are
            if isinstance(exc, CLIError):
                raise
            raise CLIError(f"cannot write output: {exc}") from None
        done += 1
        now = time.perf_counter()
        left = len(todo) - i - 1
        eta = (now - t_start) / (i + 1) * left
        ms = sum(last.stats.get("pass_ms", {}).values())
        if animation:
            _say(args, f"render.py: frame {i + 1}/{len(todo)} (scene frame {f}) {now - t0:.2f} s, "
                       f"ETA {eta:.1f} s, exposure {last.stats['post']['exposure_stops']:+.2f} stops -> {out}")
        else:
            _say(args, f"render.py: wrote {out} ({scene.render.resolution_x}x{scene.render.resolution_y}, "
                       f"probe {os.path.basename(req.path)}, GPU passes {ms:.0f} ms)")
            if check is not None:
                _say(args, f"render.py: {check[1]} -> {paths[REFERENCE_OUTPUTS[0]]}, {paths[REFERENCE_OUTPUTS[1]]}")
    if animation:
        _say(args, f"render.py: {done} frames in {time.perf_counter() - t_start:.1f} s"
                   + (f", {skipped} skipped" if skipped else ""))
    return 0


def _touch(path: str) -> bool:
    with open(path, "wb"):
        pass
    return True


def _render_frame(args, scene, frames_mod, bpy, frame: int, animation: bool, temp: str, multilayer: bool):
    """Render ``frame`` with the display image written to ``temp``; the frame's FrameResult."""
    if animation:
        scene.frame_set(frame)
    before = frames_mod.of_scene(scene)
    count = before.count if before is not None else 0
    scene.render.filepath = temp
    _render_call(bpy, write=not multilayer)
    log = frames_mod.of_scene(scene)
    if log is None or (log is before and log.count == count) or (not multilayer and not os.path.isfile(temp)):
        raise CLIError("the engine produced no frame (see the messages above)")
    last = log.last
    if multilayer:
        write_multilayer_exr(temp, {"Combined": last.display, "HDR": last.hdr}, scene.view_layers[0].name,
                             args.exr_codec, () if args.exr_float_combined else ("Combined",))
    return last


def _reference_check(args, scene, frames_mod, bridge, last, temps: dict):
    """--reference cycles (scripts/render_reference.py) on the frame just rendered: the Cycles
    image and the error map to their temporary names; (core Check, the summary's text)."""
    import importlib.util

    import bpy

    spec = importlib.util.spec_from_file_location("hdribl_render_reference", os.path.join(HERE, "render_reference.py"))
    ref = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ref)
    # what run_check calls back into render.py for: renders, quiet stdout, the writers
    cli = SimpleNamespace(frames=frames_mod, bridge=bridge, render_call=lambda: _render_call(bpy, write=False),
                      quiet=lambda: _QuietStdout(True), write_float_image=write_float_image, oiio_write=_oiio_write)
    try:
        return ref.run_check(cli, scene, last.hdr, args.samples or ref.DEFAULT_SAMPLES,
                             temps[REFERENCE_OUTPUTS[0]], temps[REFERENCE_OUTPUTS[1]])
    except ref.CheckError as exc:
        raise CLIError(str(exc)) from None


def _write_stats(path: str, last, frame: int, track, check=None) -> None:
    stats = dict(last.stats)
    if last.irradiance_error is not None:  # the fp64 estimate, computed on demand (not in the frame)
        stats["probe"] = dict(stats["probe"])
        stats["probe"]["irradiance"] = dict(stats["probe"]["irradiance"], error=last.irradiance_error())
    stats["frame"] = frame
    stats["process"] = {"rss_mb": _rss_mb()}  # resident memory after the frame (long runs stay flat)
    if check is not None:  # --reference: the statistics of the summary line, fractions (0.01 = 1 %)
        stats["reference"] = check[0].as_dict()
    if track is not None:
        stats["exposure_track"] = {"fingerprint": _fingerprint(track),
                                   "target_stops": track.targets[frame - track.frame_start]}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(stats, f, indent=2, default=float)


def _rss_mb() -> float | None:
    """The process's resident memory in MB (Linux /proc; None elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return None


def _fingerprint(track) -> str:
    from hdribl_addon.core.exposure_track import fingerprint

    return fingerprint(track.key)


def write_multilayer_exr(path: str, passes: dict, layer: str = "ViewLayer", codec: str = DEFAULT_EXR_CODEC,
                         half: tuple = ("Combined",)) -> None:
    """Every pass (name -> (h, w, 4) float32, rows bottom-up) in one multilayer EXR with
    OpenImageIO, channels named ``<layer>.<pass>.R/G/B/A`` as Blender's own multilayer files
    (Blender's writer drops our HDR pass: docs/platform.md). ``codec``: the OpenEXR compression
    (EXR_LOSSLESS, EXR_LOSSY); the passes named in ``half`` are stored as half floats, the
    others as 32-bit floats (bench/farm.py measures the choices)."""
    import numpy as np

    from hdribl_addon.core.oiio import oiio

    OIIO = oiio()
    arrays = [np.asarray(a, dtype=np.float32)[::-1] for a in passes.values()]
    img = np.ascontiguousarray(np.concatenate(arrays, axis=2))
    names = [f"{layer}.{name}.{c}" for name, a in zip(passes, arrays) for c in "RGBA"[:a.shape[2]]]
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], img.shape[2], OIIO.FLOAT)
    spec.channelnames = tuple(names)
    if any(name in half for name in passes):
        spec.channelformats = tuple(OIIO.HALF if name in half else OIIO.FLOAT
                                    for name, a in zip(passes, arrays) for _c in range(a.shape[2]))
    spec.attribute("compression", codec)
    _oiio_write(OIIO, path, spec, img)


def _oiio_write(OIIO, path: str, spec, img) -> None:
    """Write ``img`` with ``spec`` through OpenImageIO; a failure is a one-line CLIError."""
    out = OIIO.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise CLIError(f"cannot write {path!r}: {OIIO.geterror()}")
    ok = out.write_image(img)
    out.close()
    if not ok:
        raise CLIError(f"cannot write {path!r}: {OIIO.geterror()}")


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
    _oiio_write(OIIO, path, spec, img)


if __name__ == "__main__":
    code = main()
    if code:
        sys.exit(code)
