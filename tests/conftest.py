"""Shared pytest fixtures.

GPU code can only run inside ``RenderEngine.render()`` of a registered engine with
``bl_use_gpu_context = True`` (see PLATFORM.md). ``gpu_run(fn, *args)`` registers a tiny engine
once per session, renders a 4x4 frame with it and returns what ``fn(*args)`` returned inside
that GPU context (re-raising its exception, if any).
"""
from __future__ import annotations

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import bpy  # noqa: E402  (bpy must come after the path set-up)

# The probe disk cache (core/probe_store.py) goes to a throw-away folder, never ~/.cache.
if "HDRIBL_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["HDRIBL_CACHE_DIR"] = tempfile.mkdtemp(prefix="hdribl_cache_")


class _Job:
    fn = None
    args = ()
    kwargs = {}
    result = None
    error = None


class HDRIBL_TEST_ENGINE(bpy.types.RenderEngine):
    bl_idname = "HDRIBL_TEST_GPU"
    bl_label = "hdribl test GPU context"
    bl_use_gpu_context = True

    def render(self, depsgraph):
        try:
            _Job.result = _Job.fn(*_Job.args, **_Job.kwargs)
        except BaseException as exc:  # handed back to the test, which re-raises it
            _Job.error = exc


def _run_in_gpu_context(fn, *args, **kwargs):
    scene = bpy.context.scene
    old = scene.render.engine, scene.render.resolution_x, scene.render.resolution_y
    _Job.fn, _Job.args, _Job.kwargs, _Job.result, _Job.error = fn, args, kwargs, None, None
    scene.render.engine = HDRIBL_TEST_ENGINE.bl_idname
    scene.render.resolution_x = scene.render.resolution_y = 4
    scene.render.resolution_percentage = 100
    try:
        bpy.ops.render.render()
    finally:
        scene.render.engine, scene.render.resolution_x, scene.render.resolution_y = old
    if _Job.error is not None:
        raise _Job.error
    return _Job.result


@pytest.fixture(scope="session")
def gpu_run():
    bpy.utils.register_class(HDRIBL_TEST_ENGINE)
    yield _run_in_gpu_context
    bpy.utils.unregister_class(HDRIBL_TEST_ENGINE)


@pytest.fixture(scope="session")
def bundled_hdris():
    """Paths of the CC0 HDRIs that ship inside bpy (1024x512 EXR)."""
    d = bpy.utils.system_resource("DATAFILES", path="studiolights/world")
    return sorted(os.path.join(d, f) for f in os.listdir(d) if f.endswith(".exr"))


@pytest.fixture(scope="session")
def addon():
    """hdribl registered from the repository (once per test session)."""
    import hdribl_addon

    if not hasattr(bpy.types.Scene, "hdribl"):
        hdribl_addon.register()
    return hdribl_addon
