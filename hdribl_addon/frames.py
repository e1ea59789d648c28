"""The last rendered frame, for scripts, tests and the UI (never imports bpy or gpu).

Statistics (exposure, luminance, pass times, probe info) are always kept. Image arrays are
kept only while :func:`capture_images` is on (``scripts/render.py --hdr-output`` and the tests
turn it on), so a 4K render does not hold two extra float frames in memory by default.
"""
from __future__ import annotations

from collections import deque

HISTORY = 1024  # statistics of this many recent frames are kept (an animation's exposure curve)
_state = {"capture": False, "last": None, "count": 0, "history": deque(maxlen=HISTORY)}


def capture_images(on: bool = True) -> None:
    """Keep the HDR and display arrays of each frame (rows bottom-up, float32 RGBA)."""
    _state["capture"] = bool(on)


def capturing() -> bool:
    return _state["capture"]


def record(result) -> None:
    """Called by the engine after each frame with a gpu.pipeline.FrameResult."""
    _state["last"] = result
    _state["count"] += 1
    _state["history"].append(result.stats)


def last_frame():
    """The FrameResult of the most recent frame (``.stats`` dict, ``.hdr``/``.display`` or None)."""
    return _state["last"]


def frame_count() -> int:
    return _state["count"]


def history() -> list[dict]:
    """Statistics of the recent frames, oldest first (at most HISTORY)."""
    return list(_state["history"])
