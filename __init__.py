"""Blender extension entry point of hdribl (the add-on itself lives in hdribl_addon/)."""
from . import hdribl_addon


def register():
    hdribl_addon.register()


def unregister():
    hdribl_addon.unregister()
