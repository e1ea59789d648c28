"""scripts/render.py as users run it: a subprocess with the wheel's Python."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hdribl_addon.core.oiio import oiio

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "scripts", "render.py")


def _run(*args, timeout=300):
    env = dict(os.environ)
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT, env=env)


def _read(path):
    OIIO = oiio()
    buf = OIIO.ImageBuf(path)
    assert not buf.has_error, buf.geterror()
    spec = buf.spec()
    return np.asarray(buf.get_pixels(OIIO.FLOAT)).reshape(spec.height, spec.width, spec.nchannels)


def test_demo_render_writes_png_exr_and_stats(tmp_path):
    png, exr, stats = tmp_path / "d.png", tmp_path / "d.exr", tmp_path / "s.json"
    r = _run("--scene", "default", "--probe", "forest", "--resolution", "160", "90", "--output", str(png),
             "--hdr-output", str(exr), "--stats", str(stats))
    assert r.returncode == 0, r.stderr[-2000:]
    img = _read(str(png))
    assert img.shape[:2] == (90, 160)
    assert np.isfinite(img).all()
    assert 0.05 < img[..., :3].mean() < 0.95  # neither black nor saturated (measured mean 0.665)
    hdr = _read(str(exr))
    # scene-linear, not clipped: measured max 211 (the forest's sky)
    assert hdr.shape == (90, 160, 4) and np.isfinite(hdr).all() and hdr[..., :3].max() > 1.0
    s = json.loads(stats.read_text())
    assert s["probe"]["path"].endswith("forest.exr") and "pass_ms" in s


# Blender itself prints these on stderr whenever a GPU context is made headless (PLATFORM.md:
# "stderr prints harmless EGL_BAD_MATCH lines"); they are the only lines left out of the count.
BLENDER_NOISE = ("EGL Error (0x3009): EGL_BAD_MATCH",)


def _stderr_lines(stderr):
    return [line for line in stderr.splitlines() if not line.startswith(BLENDER_NOISE)]


def _files(folder):
    return sorted(os.path.relpath(os.path.join(d, f), folder) for d, _, fs in os.walk(folder) for f in fs) + \
        sorted(os.path.relpath(os.path.join(d, x), folder) + "/" for d, xs, _ in os.walk(folder) for x in xs)


def _check_one_error(r, message, folder, before):
    """Exactly one stderr line (besides Blender's EGL noise), the documented one, status 2, and
    nothing new under ``folder``: no image, no EXR, no stats, no folder."""
    lines = _stderr_lines(r.stderr)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert len(lines) == 1, r.stderr[-2000:]
    assert lines[0].startswith("render.py: error: ") and message in lines[0], lines
    assert _files(folder) == before, (_files(folder), before)


def _make_bad_files(tmp):
    (tmp / "bad.exr").write_bytes(b"not an exr at all")
    (tmp / "notes.txt").write_text("hello")
    (tmp / "notes.blend").write_text("a text file named .blend")
    (tmp / "corrupt.blend").write_bytes(b"BLENDER-v500REND" + bytes(200))  # the header, then garbage
    (tmp / "afile").write_text("a file where a folder should be")
    (tmp / "folder.png").mkdir()


# (name, args, expected part of the message). "{t}" is the test's folder; "{outs}" stands for a
# full set of outputs there (image in a folder still to be made, EXR, stats), none of which
# may appear.
OUTS = ("--output", "{t}/new/o.png", "--hdr-output", "{t}/h.exr", "--stats", "{t}/s.json")
BAD_INPUTS = [
    ("missing_probe", ("--probe", "/nonexistent/probe.exr", *OUTS), "probe not found"),
    ("unreadable_probe", ("--probe", "{t}/bad.exr", *OUTS), "cannot read probe"),
    ("missing_blend", ("--blend", "/nonexistent/scene.blend", *OUTS), ".blend file not found"),
    ("non_blend_txt", ("--blend", "{t}/notes.txt", *OUTS), "not a .blend file"),
    ("non_blend_named_blend", ("--blend", "{t}/notes.blend", *OUTS), "not a .blend file"),
    ("corrupt_blend", ("--blend", "{t}/corrupt.blend", *OUTS), "cannot open .blend file"),
    ("zero_resolution", ("--resolution", "0", "10", *OUTS), "positive"),
    ("zero_cube_size", ("--cube-size", "0", *OUTS), "--cube-size needs a positive size"),
    ("unknown_format", ("--output", "{t}/o.bmpx"), "unsupported output format"),
    ("hdr_output_png", ("--output", "{t}/o.png", "--hdr-output", "{t}/h.png"), "float format (.exr, .hdr or .tif)"),
    ("output_under_a_file", ("--output", "{t}/afile/o.png", "--stats", "{t}/s.json"), "--output"),
    ("output_in_proc", ("--output", "/proc/hdribl_test/o.png", "--stats", "{t}/s.json"), "not writable"),
    ("output_is_a_folder", ("--output", "{t}/folder.png", "--stats", "{t}/s.json"), "is a folder"),
    ("hdr_output_unwritable", ("--output", "{t}/o.png", "--hdr-output", "{t}/afile/h.exr"), "--hdr-output"),
    ("stats_unwritable", ("--output", "{t}/o.png", "--stats", "{t}/afile/sub/s.json"), "--stats"),
    ("same_file_twice", ("--output", "{t}/o.exr", "--hdr-output", "{t}/o.exr"), "same file"),
    ("unknown_option", (*OUTS, "--bogus"), "unrecognized arguments: --bogus"),
    ("bad_option_value", (*OUTS, "--exposure", "abc"), "invalid float value"),
    ("bad_choice", (*OUTS, "--storage", "RGBE9"), "invalid choice"),
]


@pytest.mark.parametrize("args,message", [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_gives_one_line_status_2_and_writes_nothing(tmp_path, args, message):
    _make_bad_files(tmp_path)
    before = _files(tmp_path)
    r = _run("--resolution", "32", "18", *(a.replace("{t}", str(tmp_path)) for a in args))
    _check_one_error(r, message, tmp_path, before)
    assert not os.path.exists("/proc/hdribl_test")


def test_help_is_argparse_usage():
    r = _run("--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: render.py [-h]"), r.stdout[:500]
    assert "--hdr-output" in r.stdout and not _stderr_lines(r.stderr)


@pytest.mark.parametrize("ext", [".exr", ".hdr", ".tif"])
def test_hdr_output_writes_float(tmp_path, ext):
    """The --hdr-output writer keeps values above 1 in every float format it accepts."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("hdribl_render_cli", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rgba = np.ones((3, 5, 4), np.float32)
    rgba[..., 0] = np.arange(15, dtype=np.float32).reshape(3, 5) * 100.0 + 0.25  # up to 1400.25
    path = str(tmp_path / ("h" + ext))
    mod.write_float_image(path, rgba)
    got = _read(path)
    # rows come back top-first; RGBE (.hdr) rounds to 8 mantissa bits: <= 0.39 % (REFERENCES.md),
    # the float formats are exact
    tol = 0.004 if ext == ".hdr" else 0.0
    np.testing.assert_allclose(got[::-1, :, 0], rgba[..., 0], rtol=tol)
    assert got.shape[2] == (3 if ext == ".hdr" else 4)


def test_renders_a_blend_file_with_its_world(tmp_path, bundled_hdris):
    """--blend: the scene's own camera and World environment (no --probe) are used."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=False)  # the default cube, camera, light
    world = bpy.context.scene.world or bpy.data.worlds.new("World")
    bpy.context.scene.world = world
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load([p for p in bundled_hdris if "night" in p][0])
    world.node_tree.links.new(env.outputs["Color"], world.node_tree.nodes["Background"].inputs["Color"])
    blend = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    stats = tmp_path / "s.json"
    r = _run("--blend", str(blend), "--resolution", "64", "36", "--output", str(tmp_path / "b.png"),
             "--stats", str(stats))
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(stats.read_text())["probe"]["path"].endswith("night.exr")
    assert np.isfinite(_read(str(tmp_path / "b.png"))).all()
