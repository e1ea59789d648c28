"""Locate OpenImageIO.

Inside Blender ``import OpenImageIO`` works directly. The ``bpy`` wheel bundles the same module
in ``bpy/<version>/python/lib/python3.11/site-packages``, which is not on ``sys.path``; we add
that folder (and only it) the first time OpenImageIO is asked for.
"""
from __future__ import annotations

import glob
import importlib
import importlib.util
import os
import sys

_module = None


def _bundled_dirs():
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        return []
    root = list(spec.submodule_search_locations)[0]
    return sorted(glob.glob(os.path.join(root, "*", "python", "lib", "python3*", "site-packages")))


def oiio():
    """Return the OpenImageIO module (raises ImportError with a clear message if absent)."""
    global _module
    if _module is not None:
        return _module
    try:
        _module = importlib.import_module("OpenImageIO")
        return _module
    except ImportError:
        pass
    for d in _bundled_dirs():
        if os.path.isdir(os.path.join(d, "OpenImageIO")):
            if d not in sys.path:
                sys.path.append(d)
            _module = importlib.import_module("OpenImageIO")
            return _module
    raise ImportError("OpenImageIO not found: run inside Blender or with the bpy 5.0.1 wheel installed")
