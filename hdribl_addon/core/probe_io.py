"""Reading light probes with OpenImageIO and turning them into latitude-longitude radiance.

Errors are :class:`ProbeError` with a one-line message meant for users.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .oiio import oiio


class ProbeError(Exception):
    """A probe file that cannot be used; the message is shown to the user as it is."""


@dataclass
class ProbeImage:
    """A probe as radiance in latitude-longitude layout (rows top-first, Blender's mapping)."""

    pixels: np.ndarray  # (h, w, 3) float32, finite, >= 0
    path: str
    layout: str = "LATLONG"
    source_size: tuple[int, int] = (0, 0)  # (width, height) of the file
    sanitized: int = 0  # texels that were NaN, Inf or negative and were set to 0
    warnings: list[str] = field(default_factory=list)


def read_image(path: str) -> np.ndarray:
    """Read an image file as float32 (h, w, 3) with OpenImageIO, rows top-first."""
    if not path or not os.path.isfile(path):
        raise ProbeError(f"probe file not found: {path!r}")
    OIIO = oiio()
    buf = OIIO.ImageBuf(path)
    if buf.has_error:
        raise ProbeError(f"cannot read probe {os.path.basename(path)!r}: {buf.geterror().strip().splitlines()[0] if buf.geterror().strip() else 'unknown error'}")
    spec = buf.spec()
    px = buf.get_pixels(OIIO.FLOAT)
    if buf.has_error or px is None or getattr(px, "size", 0) == 0:
        raise ProbeError(f"cannot read probe {os.path.basename(path)!r}: {buf.geterror().strip() or 'no pixels'}")
    px = np.asarray(px, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    if spec.nchannels >= 3:
        rgb = px[..., :3]
    else:
        rgb = np.repeat(px[..., :1], 3, axis=-1)
    return np.ascontiguousarray(rgb)


def sanitize(rgb: np.ndarray) -> tuple[np.ndarray, int]:
    """Replace NaN, Inf and negative texels' channels by 0. Returns (clean, count of texels)."""
    bad = ~np.isfinite(rgb) | (rgb < 0.0)
    count = int(np.count_nonzero(bad.any(axis=-1)))
    if count:
        rgb = np.where(bad, np.float32(0.0), rgb).astype(np.float32)
    return rgb, count


def load_probe(path: str) -> ProbeImage:
    """Load a latitude-longitude probe file."""
    rgb = read_image(path)
    h, w = rgb.shape[:2]
    rgb, bad = sanitize(rgb)
    return ProbeImage(pixels=rgb, path=os.path.abspath(path), source_size=(w, h), sanitized=bad)
