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
    assert 0.05 < img[..., :3].mean() < 0.95  # neither black nor saturated
    hdr = _read(str(exr))
    assert hdr.shape == (90, 160, 4) and np.isfinite(hdr).all() and hdr[..., :3].max() > 1.0
    s = json.loads(stats.read_text())
    assert s["probe"]["path"].endswith("forest.exr") and "pass_ms" in s


@pytest.mark.parametrize("args,message", [
    (("--probe", "/nonexistent/probe.exr"), "probe not found"),
    (("--blend", "/nonexistent/scene.blend"), ".blend file not found"),
    (("--resolution", "0", "10"), "positive"),
    (("--output", "x.bmpx"), "unsupported output format"),
])
def test_bad_input_gives_one_line_and_status_2(tmp_path, args, message):
    r = _run("--resolution", "32", "18", "--output", str(tmp_path / "o.png"), *args)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    errors = [line for line in r.stderr.splitlines() if line.startswith("render.py: error:")]
    assert len(errors) == 1 and message in errors[0], r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "o.png").exists()


def test_unreadable_probe_file(tmp_path):
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr at all")
    r = _run("--probe", str(bad), "--resolution", "32", "18", "--output", str(tmp_path / "o.png"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "render.py: error:" in r.stderr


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
