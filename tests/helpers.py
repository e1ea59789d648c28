"""Helpers shared by test modules: float probe files written with OpenImageIO, and one frame
rendered through the registered engine with its statistics log."""
from __future__ import annotations

import bpy
import numpy as np

from hdribl_addon.core.oiio import oiio


def write_image(path, img, orientation=None):
    """``img`` (h, w, 3) rows top-first, written with OpenImageIO as float (any format it
    writes, by extension); ``orientation``: the EXIF/TIFF Orientation attribute to store."""
    OIIO = oiio()
    img = np.ascontiguousarray(img, np.float32)
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], 3, OIIO.FLOAT)
    if orientation is not None:
        spec.attribute("Orientation", int(orientation))
    out = OIIO.ImageOutput.create(str(path))
    assert out is not None, OIIO.geterror()
    assert out.open(str(path), spec), out.geterror()
    out.write_image(img)
    out.close()
    return str(path)


def render_frame(scene):
    """Render ``scene`` once with bpy.ops.render.render and return the frame it produced (its
    images captured); fails if the engine produced no frame for that scene."""
    from hdribl_addon import frames

    frames.capture_images(True)
    before = frames.of_scene(scene)
    bpy.ops.render.render()
    log = frames.of_scene(scene)
    assert log is not before and log.count == 1
    return log.last
