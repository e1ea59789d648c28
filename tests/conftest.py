"""Shared pytest fixtures.

GPU code can only run inside ``RenderEngine.render()`` of a registered engine with
``bl_use_gpu_context = True`` (see docs/platform.md): ``gpu_run(fn, *args)`` does that
(hdribl_addon/headless.py) and returns what ``fn(*args)`` returned inside the GPU context.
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


@pytest.fixture(scope="session")
def gpu_run():
    """``gpu_run(fn, *args)``: fn's result, computed inside a GPU context."""
    from hdribl_addon import headless

    return headless.run_in_gpu_context


@pytest.fixture(scope="session", autouse=True)
def _release_gpu_at_exit():
    """After the session, free the cached GPU objects inside a GPU context (else Blender
    reports them as leaked memory at exit)."""
    yield
    pipeline = sys.modules.get("hdribl_addon.gpu.pipeline")
    if pipeline is not None:
        from hdribl_addon import headless

        headless.run_in_gpu_context(pipeline.release_all)
        headless.unregister()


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
