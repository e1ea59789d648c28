"""Run Python code inside a GPU context in background Blender (tests, benchmarks, tools).

Headless, ``gpu`` drawing works only inside ``RenderEngine.render()`` of a registered engine
with ``bl_use_gpu_context = True`` (docs/platform.md). :func:`run_in_gpu_context` registers such an
engine once per process, renders a 4 x 4 frame with it in the current scene and returns what
``fn(*args, **kwargs)`` returned inside that context, re-raising its exception if any. The
scene's engine and resolution are restored afterwards.
"""
from __future__ import annotations

import bpy

_job: dict = {}
_exit_hook: list = []


class HDRIBL_GPUContextEngine(bpy.types.RenderEngine):
    bl_idname = "HDRIBL_GPU_CONTEXT"
    bl_label = "hdribl GPU context"
    bl_use_gpu_context = True

    def render(self, depsgraph):
        try:
            _job["result"] = _job["fn"](*_job["args"], **_job["kwargs"])
        except BaseException as exc:  # handed back to the caller, which re-raises it
            _job["error"] = exc


def run_in_gpu_context(fn, *args, **kwargs):
    if not HDRIBL_GPUContextEngine.is_registered:
        bpy.utils.register_class(HDRIBL_GPUContextEngine)
        _unregister_at_exit()
    scene = bpy.context.scene
    r = scene.render
    old = r.engine, r.resolution_x, r.resolution_y, r.resolution_percentage
    _job.clear()
    _job.update(fn=fn, args=args, kwargs=kwargs)
    r.engine = HDRIBL_GPUContextEngine.bl_idname
    r.resolution_x = r.resolution_y = 4
    r.resolution_percentage = 100
    try:
        bpy.ops.render.render()
    finally:
        r.engine, r.resolution_x, r.resolution_y, r.resolution_percentage = old
    if "error" in _job:
        raise _job.pop("error")
    return _job.pop("result", None)


def _unregister_at_exit() -> None:
    """A RenderEngine class still registered when the process exits makes Blender 4.5 report
    leaked memory and hang, and 5.0 crash (docs/platform.md, "Clean exit"): unregister it first.
    Python runs atexit handlers last-registered first, so this runs before bpy's own."""
    import atexit

    if not _exit_hook:
        atexit.register(unregister)
        _exit_hook.append(unregister)


def unregister() -> None:
    """Remove the helper engine (tests check that the add-on leaves nothing behind)."""
    if HDRIBL_GPUContextEngine.is_registered:
        bpy.utils.unregister_class(HDRIBL_GPUContextEngine)
