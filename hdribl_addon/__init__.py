"""hdribl: a real-time HDR image-based-lighting render engine for Blender.

``register()`` / ``unregister()`` add and remove every class and property of the add-on.
With the repository root on ``sys.path``: ``import hdribl_addon; hdribl_addon.register()``.
"""
from __future__ import annotations

import importlib

_MODULES = ("properties", "engine", "ui")


def _modules():
    return [importlib.import_module(f"{__package__}.{name}") for name in _MODULES]


def register():
    for m in _modules():
        m.register()


def unregister():
    for m in reversed(_modules()):
        m.unregister()
