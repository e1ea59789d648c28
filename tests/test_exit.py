"""A process that rendered with hdribl exits with status 0 within seconds, with no leak report,
whatever its script did: the forms users write, each in its own process with this venv's
Blender (the suite runs on every supported version, scripts/blender_env.py).

Before the atexit handlers of hdribl_addon/__init__.py and headless.py, 4.5 printed "Not freed
memory blocks: 31546" and hung, and 5.0 / 5.3 exited with SIGSEGV (139), whenever the script
did not unregister the add-on (docs/platform.md, "Clean exit").
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# exit latency after the script's last line: measured 0.1-0.6 s on 2 cores; 15 s leaves room
# for a loaded CI machine and is far below the hang that this guards against (forever)
EXIT_S = 15.0

PRELUDE = f"""
import sys, time
sys.path.insert(0, {ROOT!r})
import bpy
import hdribl_addon
hdribl_addon.register()
scene = bpy.context.scene
scene.render.engine = "HDRIBL"
scene.render.resolution_x, scene.render.resolution_y = 48, 32
scene.render.resolution_percentage = 100
scene.world.hdribl.cube_size = 64  # the startup scene has a World
"""

END = """
print("SCRIPT-END", time.time(), flush=True)
"""

SCRIPTS = {
    "still": """
scene.render.filepath = OUT + "/still.png"
bpy.ops.render.render(write_still=True)
""",
    "animation": """
scene.frame_start, scene.frame_end = 1, 3
scene.render.filepath = OUT + "/anim_####.png"
bpy.ops.render.render(animation=True)
""",
    "still_then_unregister": """
scene.render.filepath = OUT + "/still.png"
bpy.ops.render.render(write_still=True)
hdribl_addon.unregister()
""",
    "viewport_session": """
from types import SimpleNamespace
from mathutils import Matrix
from hdribl_addon import headless
from hdribl_addon.engine import ViewportSession
KEEP = []
def draw():
    s = ViewportSession()
    KEEP.append(s)  # a live viewport session (its own GPU pipeline) at exit
    region = SimpleNamespace(view_matrix=Matrix.Translation((0, 0, -5)),
                             window_matrix=Matrix(((1, 0, 0, 0), (0, 1.5, 0, 0), (0, 0, -1, -0.2), (0, 0, -1, 0))))
    tex, _ = s.draw(bpy.context.evaluated_depsgraph_get(), region, 48, 32, now=0.0)
    open(OUT + "/viewport.ok", "w").write(str(tex.width))
headless.run_in_gpu_context(draw)
""",
    "blend_animation": """
bpy.ops.mesh.primitive_uv_sphere_add()
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location, cam.rotation_euler = (0.0, -6.0, 0.0), (1.5708, 0.0, 0.0)
scene.camera = cam
scene.frame_start, scene.frame_end = 1, 2
scene.render.filepath = OUT + "/blend_####.png"
bpy.ops.wm.save_as_mainfile(filepath=OUT + "/scene.blend")
bpy.ops.wm.open_mainfile(filepath=OUT + "/scene.blend")  # as `blender -b scene.blend -a` would
bpy.ops.render.render(animation=True)
""",
}

WRITES = {
    "still": ["still.png"],
    "animation": ["anim_0001.png", "anim_0002.png", "anim_0003.png"],
    "still_then_unregister": ["still.png"],
    "viewport_session": ["viewport.ok"],
    "blend_animation": ["blend_0001.png", "blend_0002.png"],
}


def run_script(body: str, out: str, timeout: float = 300) -> tuple[subprocess.CompletedProcess, float]:
    """Run PRELUDE + body + END in a fresh interpreter; returns (process, exit latency in s)."""
    code = f"OUT = {out!r}\n" + PRELUDE + textwrap.dedent(body) + END
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
                       env=dict(os.environ, HDRIBL_CACHE_DIR=os.path.join(out, "cache")))
    done = time.time()
    ends = [line for line in r.stdout.splitlines() if line.startswith("SCRIPT-END")]
    latency = done - float(ends[-1].split()[1]) if ends else float("inf")
    return r, latency


@pytest.mark.parametrize("form", sorted(SCRIPTS))
def test_process_exits_cleanly(form, tmp_path):
    r, latency = run_script(SCRIPTS[form], str(tmp_path))
    log = (r.stdout + r.stderr)[-4000:]
    assert r.returncode == 0, f"exit status {r.returncode}\n{log}"
    assert "Not freed memory" not in r.stdout + r.stderr, log
    assert latency < EXIT_S, f"exit took {latency:.1f} s\n{log}"
    for name in WRITES[form]:
        assert (tmp_path / name).is_file(), f"{name} not written\n{log}"
