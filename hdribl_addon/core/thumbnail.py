"""Tone-mapped thumbnails of light probes for the probe gallery (ui/gallery.py); no bpy, no gpu.

A thumbnail is the probe image box-filtered to ``width`` pixels wide (aspect kept), exposed so
its log-average luminance maps to middle grey (Reinhard's key 0.18 with the frame's Lw:
``exposure = 0.18 / Lw``, the report's eq. (3)-(4) with a fixed key), tone-mapped with Reinhard per
channel (core/tonemap.py ``reinhard_rgb``) and encoded with the sRGB transfer curve (IEC
61966-2-1), so it looks as a probe does under HDR IBL's default automatic exposure. It is
written as an 8-bit PNG with OpenImageIO and cached by file content (core/probe_store.py
``file_hash``), so a probe edited in place gets a new thumbnail.
"""
from __future__ import annotations

import os

import numpy as np

from . import probe_io, probe_store
from .luminance import REC709
from .tonemap import reinhard_rgb

THUMB_WIDTH = 128
VERSION = 1  # bump when the look of the thumbnails changes: old cached files are not reused
KEY = 0.18


def box_downsample(rgb: np.ndarray, width: int) -> np.ndarray:
    """(h, w, 3) -> (round(h * width / w), width, 3): the mean of each output pixel's source
    rectangle (an area filter, so a sun of a few pixels keeps its energy), fp64."""
    rgb = np.asarray(rgb, np.float64)
    h, w = rgb.shape[:2]
    width = max(1, min(int(width), w))
    height = max(1, int(round(h * width / w)))
    ys = np.linspace(0, h, height + 1).round().astype(int)
    xs = np.linspace(0, w, width + 1).round().astype(int)
    # sum over rows then columns with cumulative sums: exact means over uneven rectangles
    c = np.zeros((h + 1, w + 1, 3))
    c[1:, 1:] = rgb.cumsum(0).cumsum(1)
    s = c[ys[1:]][:, xs[1:]] - c[ys[:-1]][:, xs[1:]] - c[ys[1:]][:, xs[:-1]] + c[ys[:-1]][:, xs[:-1]]
    area = np.outer(np.diff(ys), np.diff(xs))[..., None]
    return s / np.maximum(area, 1)


def srgb_encode(c: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1] (IEC 61966-2-1 piecewise curve)."""
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def tone_mapped(rgb: np.ndarray, width: int = THUMB_WIDTH) -> np.ndarray:
    """The thumbnail of a scene-linear image: (h', width, 3) sRGB-encoded values in [0, 1]."""
    small = box_downsample(np.nan_to_num(np.maximum(np.asarray(rgb, np.float64), 0.0),
                                         nan=0.0, posinf=0.0), width)
    lum = small @ np.asarray(REC709)
    pos = lum[lum > 0]
    lw = float(np.exp(np.mean(np.log(pos)))) if pos.size else 1.0  # log-average (eq. 1 of Reinhard 2002)
    return srgb_encode(reinhard_rgb(small * (KEY / lw)))


def thumbnail_file(path: str, folder: str, width: int = THUMB_WIDTH) -> str:
    """The cached thumbnail PNG of the probe file ``path`` in ``folder`` (made if missing)."""
    out = os.path.join(folder, f"{probe_store.file_hash(path)}-w{width}-v{VERSION}.png")
    if os.path.isfile(out):
        return out
    img = tone_mapped(probe_io.read_image(path), width)
    os.makedirs(folder, exist_ok=True)
    from .oiio import oiio

    OIIO = oiio()
    px = np.ascontiguousarray(np.round(img * 255.0).astype(np.uint8))
    spec = OIIO.ImageSpec(px.shape[1], px.shape[0], 3, OIIO.UINT8)
    tmp = out + f".{os.getpid()}.png"
    o = OIIO.ImageOutput.create(tmp)
    if o is None or not o.open(tmp, spec):
        raise OSError(f"cannot write thumbnail {tmp}: {OIIO.geterror()}")
    o.write_image(px)
    o.close()
    os.replace(tmp, out)  # atomic: a second Blender never reads half a file
    return out
