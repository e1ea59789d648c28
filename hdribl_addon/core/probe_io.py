"""Reading light probes with OpenImageIO and turning them into latitude-longitude radiance.

Every layout (core/layouts.py) becomes one latlong in Blender's Environment Texture mapping
(core/cubemap.py), which the GPU turns into the cube. Files: anything OpenImageIO reads —
.hdr (RGBE), .exr (half/float, any channel names: R/G/B, <layer>.R/G/B, Y, or the first
three), .pfm, float .tif; 8/16-bit images (PNG, JPEG, integer TIFF) are accepted with a
warning as sRGB-encoded LDR and decoded to linear.

Hard cases: NaN, Inf and negative channels become 0 and are counted (``ProbeImage.bad``);
probes larger than the cube needs are box-reduced while they are read, a strip of scanlines
at a time — latlongs to :func:`latlong_width_for` (solid-angle weighted), balls and angular
maps to half that side, crosses and face files to a quarter of it per face (in image space:
:func:`_source_size_for`) — so a 16384-pixel probe of any layout never sits in memory as
float (nor goes to the GPU: a 16384 x 8192 upload alone would be 2 GiB). Errors are
:class:`ProbeError` with a one-line message.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field

import numpy as np

from . import cubemap, layouts, rgbe
from .oiio import oiio

LAYOUT_CHOICES = ("AUTO",) + layouts.LAYOUTS
# Widest latlong uploaded: 8 latlong texels per cube texel along the equator is more than the
# cube can use (a face's centre texel spans 2/n rad, a latlong texel 2π/w); never above 8192
# (8192 x 4096 RGBA32F = 512 MiB).
MAX_LATLONG_WIDTH = 8192
STRIP_ROWS = 256  # input scanlines per read when reducing while reading


class ProbeError(Exception):
    """A probe file that cannot be used; the message is shown to the user as it is."""


@dataclass
class ProbeImage:
    """A probe as radiance in latitude-longitude layout (rows top-first, Blender's mapping)."""

    pixels: np.ndarray  # (h, w, 3) float32, finite, >= 0
    path: str
    layout: str = "LATLONG"
    source_size: tuple[int, int] = (0, 0)  # (width, height) of the file
    sanitized: int = 0  # texels that had a NaN, Inf or negative channel (set to 0)
    warnings: list[str] = field(default_factory=list)
    bad: dict = field(default_factory=dict)  # channel counts: {'nan': .., 'inf': .., 'negative': ..}
    stats: dict = field(default_factory=dict)  # see probe_stats()
    key: str = ""  # content hash + settings (core/probe_store.py); "" if not cached


def _name(path: str) -> str:
    return os.path.basename(path) or path


def _first_line(msg: str, default: str) -> str:
    msg = (msg or "").strip()
    return msg.splitlines()[0] if msg else default


def _rgb_channels(spec) -> list[int]:
    """Indices of R, G, B (or Y / the first channel, repeated) among the file's channels."""
    names = [str(n) for n in spec.channelnames]
    short = [n.rsplit(".", 1)[-1].upper() for n in names]
    for want in (("R", "G", "B"), ("X", "Y", "Z")):
        if all(w in short for w in want):
            return [short.index(w) for w in want]
    if "Y" in short:
        return [short.index("Y")] * 3
    if len(names) >= 3:
        return [0, 1, 2]
    return [0, 0, 0]


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB decoding."""
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.0) + 0.055) / 1.055) ** 2.4).astype(np.float32)


def sanitize(rgb: np.ndarray, counts: dict | None = None, inplace: bool = False) -> tuple[np.ndarray, int]:
    """Replace NaN, Inf and negative channels by 0. Returns (clean, count of texels); adds the
    channel counts per kind to ``counts`` if given. ``inplace``: ``rgb`` (a float array the
    caller owns) may be overwritten instead of copied.

    Fast: the clean case is decided by min and max alone (NaN propagates through both), and
    the kinds are counted over the bad channels only (a few on real probes: DWAB-compressed
    EXRs have some slightly negative ones)."""
    if rgb.size == 0:
        return rgb, 0
    lo, hi = rgb.min(), rgb.max()
    if lo >= 0.0 and hi < np.inf:  # False for NaN
        return rgb, 0
    if np.isfinite(lo) and hi < np.inf:
        bad = rgb < 0.0  # only negatives (the common case): one comparison
    else:
        bad = ~((rgb >= 0.0) & (rgb < np.inf))  # per channel; True for NaN
    vals = rgb[bad]
    count = int(np.count_nonzero(bad.any(axis=-1)))
    if counts is not None:
        inf = np.isinf(vals)
        counts["nan"] = counts.get("nan", 0) + int(np.isnan(vals).sum())
        counts["inf"] = counts.get("inf", 0) + int(inf.sum())
        counts["negative"] = counts.get("negative", 0) + int(((vals < 0.0) & ~inf).sum())
    if not (inplace and rgb.flags.writeable and rgb.dtype == np.float32):
        rgb = np.array(rgb, dtype=np.float32)
    rgb[bad] = 0.0
    return rgb, count


def _open_config(OIIO):
    """Hints for ImageInput.open: rows top-first in every format. PFM stores its rows
    bottom-up (the format's definition) and OpenImageIO 3.0 returns them in file order unless
    ``pnm:pfmflip`` is set (measured: without it a PFM reads upside down, its sky row 0.56
    where the same data as EXR reads 0.94)."""
    cfg = OIIO.ImageSpec()
    cfg.attribute("pnm:pfmflip", 1)
    return cfg


# The image as displayed, from the stored one, for each EXIF / TIFF Orientation value (the
# spec's words: 5 "0th row = visual left-hand side, 0th column = visual top" is the plain
# transpose; 7 "0th row = visual right-hand side, 0th column = visual bottom" the
# anti-transpose). Done here rather than by ImageBufAlgo.reorient: OpenImageIO 3.0.9 returns
# orientations 5 and 7 the other way round (measured on a 3 x 2 TIFF).
_DISPLAYED = {
    1: lambda a: a,
    2: lambda a: a[:, ::-1],  # mirrored horizontally
    3: lambda a: a[::-1, ::-1],  # rotated 180 degrees
    4: lambda a: a[::-1],  # mirrored vertically
    5: lambda a: a.transpose(1, 0, 2),
    6: lambda a: np.rot90(a, -1),  # to show: turn 90 degrees clockwise
    7: lambda a: a[::-1, ::-1].transpose(1, 0, 2),
    8: lambda a: np.rot90(a, 1),  # to show: turn 90 degrees counter-clockwise
}


class _Reader:
    """An open image: its spec, and reading all of it or a strip of scanlines, rows top-first.

    Orientation: files whose ``Orientation`` metadata (EXIF/TIFF convention, 1-8; Radiance
    .hdr files with a ``+Y`` or ``-X`` resolution line report it too) is not 1 (top-left) are
    read whole and reoriented (:data:`_DISPLAYED`) when opened, so every layout sees the image
    as displayed; ``width`` / ``height`` are then the displayed ones."""

    def __init__(self, path: str):
        if not path or not os.path.isfile(path):
            raise ProbeError(f"probe file not found: {path!r}")
        OIIO = oiio()
        self.OIIO = OIIO
        self.path = path
        self._full = None
        self.inp = OIIO.ImageInput.open(path, _open_config(OIIO))
        if self.inp is None:
            raise ProbeError(f"cannot read probe {_name(path)!r}: {_first_line(OIIO.geterror(), 'not an image')}")
        spec = self.inp.spec()
        self.width, self.height, self.nch = spec.width, spec.height, spec.nchannels
        if self.width < 1 or self.height < 1 or self.nch < 1:
            self.close()
            raise ProbeError(f"cannot read probe {_name(path)!r}: empty image")
        self.orientation = int(spec.get_int_attribute("Orientation", 1))
        if self.orientation != 1:
            try:
                self._full = self._reoriented()
            except ProbeError:
                self.close()
                raise
            self.height, self.width = self._full.shape[:2]
        self.channels = _rgb_channels(spec)
        base = spec.format.basetype
        self.ldr = base not in (OIIO.BASETYPE.HALF, OIIO.BASETYPE.FLOAT, OIIO.BASETYPE.DOUBLE)
        cs = str(spec.getattribute("oiio:ColorSpace") or "").lower()
        self.srgb = self.ldr and ("lin" not in cs)

    def _reoriented(self) -> np.ndarray:
        px = self._check(self.inp.read_image(0, 0, 0, self.nch, self.OIIO.FLOAT), "pixels")
        px = np.asarray(px, np.float32).reshape(self.height, self.width, self.nch)
        return np.ascontiguousarray(_DISPLAYED.get(self.orientation, _DISPLAYED[1])(px))

    def close(self):
        if self.inp is not None:
            self.inp.close()
            self.inp = None

    def _check(self, px, what):
        if px is None or self.inp.has_error or getattr(px, "size", 0) == 0:
            msg = _first_line(self.inp.geterror() if self.inp is not None else "", "no pixels")
            raise ProbeError(f"cannot read probe {_name(self.path)!r} ({what}): {msg}")
        return px

    def rows(self, y0: int, y1: int) -> np.ndarray:
        if self._full is not None:
            return self._rgb(self._full[y0:y1])
        px = self.inp.read_scanlines(0, 0, y0, y1, 0, 0, self.nch, self.OIIO.FLOAT)
        px = self._check(px, f"rows {y0}-{y1}")
        px = np.asarray(px, np.float32).reshape(y1 - y0, self.width, self.nch)
        return self._rgb(px)

    def all(self) -> np.ndarray:
        if self._full is not None:
            return self._rgb(self._full)
        px = self._check(self.inp.read_image(0, 0, 0, self.nch, self.OIIO.FLOAT), "pixels")
        return self._rgb(np.asarray(px, np.float32).reshape(self.height, self.width, self.nch))

    def _rgb(self, px: np.ndarray) -> np.ndarray:
        if self.nch == 3 and self.channels == [0, 1, 2]:
            rgb = np.ascontiguousarray(px, dtype=np.float32)
        else:
            rgb = np.ascontiguousarray(px[..., self.channels], dtype=np.float32)
        if self.srgb:
            rgb = _srgb_to_linear(rgb)
        return rgb


def read_image(path: str) -> np.ndarray:
    """Read an image file as float32 (h, w, 3) with OpenImageIO, rows top-first (LDR decoded
    from sRGB), not sanitised."""
    r = _Reader(path)
    try:
        return r.all()
    finally:
        r.close()


def _reduced_latlong(r: _Reader, ow: int, counts: dict) -> tuple[np.ndarray, int]:
    """Read a latlong a strip at a time, sanitising and box-reducing to width ``ow`` (radiance
    averaged over solid angle; core/irradiance.py reduce_latlong does the same in one go)."""
    oh = max(1, int(round(ow * r.height / r.width)))
    return _reduced(r, oh, ow, counts, solid_angle=True)


def _reduced(r: _Reader, oh: int, ow: int, counts: dict, solid_angle: bool) -> tuple[np.ndarray, int]:
    """Read an image a strip of scanlines at a time, sanitising and box-reducing it to
    (oh, ow): output texel (j, i) is the mean of input rows [floor(j h / oh), floor((j + 1) h
    / oh)) x columns [floor(i w / ow), ...), rows weighted by their latlong solid angle if
    ``solid_angle`` (a latlong), else plainly (a ball, angular map, cross or face, averaged in
    image space). Memory: the output plus one strip of ``STRIP_ROWS`` input rows."""
    w, h = r.width, r.height
    rows = (np.arange(oh + 1) * h) // oh  # output row j = input rows [rows[j], rows[j+1])
    cols = (np.arange(ow) * w) // ow
    cnt = np.diff(np.append(cols, w)).astype(np.float64)
    sa = cubemap.equirect_solid_angles(h, 1)[:, 0] if solid_angle else np.ones(h)
    out = np.empty((oh, ow, 3), np.float32)
    bad = 0
    j = 0
    while j < oh:
        k = j + 1
        while k < oh and rows[k + 1] - rows[j] <= STRIP_ROWS:
            k += 1
        y0, y1 = int(rows[j]), int(rows[k])
        strip, b = sanitize(r.rows(y0, y1), counts, inplace=True)
        bad += b
        local = rows[j:k] - y0
        wgt = sa[y0:y1]
        if w % ow == 0:  # columns first, in float32 (a plain reshape when the factor is whole)
            kx = w // ow
            colsum = strip[:, 0::kx].copy()
            for i in range(1, kx):
                colsum += strip[:, i::kx]
            colsum = colsum.astype(np.float64)
        else:
            colsum = np.add.reduceat(strip, cols, axis=1).astype(np.float64)
        a = np.add.reduceat(colsum * wgt[:, None, None], local, axis=0)
        a /= np.add.reduceat(wgt, local)[:, None, None]
        out[j:k] = a / cnt[None, :, None]
        j = k
    return out, bad


def latlong_width_for(cube_size: int | None) -> int:
    """Widest latlong worth keeping for a cube of ``cube_size`` (None: MAX_LATLONG_WIDTH)."""
    if not cube_size:
        return MAX_LATLONG_WIDTH
    return int(min(MAX_LATLONG_WIDTH, max(8 * int(cube_size), 256)))


def _layout_mismatch(path: str, w: int, h: int, layout: str) -> ProbeError:
    cw, ch = layouts.ASPECT[layout]
    return ProbeError(f"probe {_name(path)!r} is {w}x{h}, but the {layouts.LABELS[layout]} layout needs a "
                      f"{cw}:{ch} image; set Probe Layout to match the file")


def load_probe(path: str, layout: str = "AUTO", cube_size: int | None = None) -> ProbeImage:
    """Load a probe file in any layout as a sanitised latitude-longitude ProbeImage.

    ``layout``: 'AUTO' (from the aspect ratio: 2:1 latlong, 4:3 / 3:4 crosses, square = mirror
    ball with a warning, or six face files by name; else an error) or one of
    core/layouts.py LAYOUTS. ``cube_size``: the cube it will feed; a latlong wider than
    :func:`latlong_width_for` is reduced while it is read.
    """
    layout = (layout or "AUTO").upper()
    if layout not in LAYOUT_CHOICES:
        raise ProbeError(f"unknown probe layout {layout!r} (use one of {', '.join(LAYOUT_CHOICES)})")
    r = _Reader(path)
    warnings: list[str] = []
    counts: dict = {}
    try:
        w, h = r.width, r.height
        if layout == "AUTO":
            found, warn = layouts.detect(w, h, path)
            if found is None:
                raise ProbeError(f"cannot tell the layout of probe {_name(path)!r} ({w}x{h}): "
                                 "set Probe Layout (latlong needs 2:1, crosses 4:3 or 3:4)")
            layout = found
            if warn:
                warnings.append(warn)
        if r.ldr:
            warnings.append(f"{_name(path)} is a low-dynamic-range image: decoded as sRGB, "
                            "so its lights are clipped at 1 and lighting will be flat")
        if layout == "LATLONG":
            target = latlong_width_for(cube_size)
            if w > target and w > 1:
                px, bad = _reduced_latlong(r, target, counts)
                warnings.append(f"{w}x{h} probe reduced to {px.shape[1]}x{px.shape[0]} for a {cube_size or 'default'} cube")
            else:
                px, bad = sanitize(r.all(), counts, inplace=True)
        elif layout == "FACES":
            px, bad = _load_faces(path, r, counts, cube_size, warnings)
        else:
            cw, ch = layouts.ASPECT[layout]
            if w * ch != h * cw or (layout in ("VCROSS", "HCROSS") and w % cw):
                raise _layout_mismatch(path, w, h, layout)
            ow, oh = _source_size_for(layout, w, h, cube_size)
            if (ow, oh) != (w, h):
                src, bad = _reduced(r, oh, ow, counts, solid_angle=False)
                warnings.append(f"{w}x{h} {layouts.LABELS[layout].lower()} reduced to {ow}x{oh} while read "
                                f"for a {cube_size or 'default'} cube")
            else:
                src, bad = sanitize(r.all(), counts, inplace=True)
            px = layouts.to_latlong(src, layout, dtype=np.float32)
    finally:
        r.close()
    px = np.ascontiguousarray(px, dtype=np.float32)  # sanitised (>= 0) and bilinear resampling keeps it so
    if bad:
        kinds = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        warnings.append(f"{bad} texels with invalid values set to 0 ({kinds} channels)")
    return ProbeImage(pixels=px, path=os.path.abspath(path), layout=layout, source_size=(w, h), sanitized=bad,
                      warnings=warnings, bad=counts, stats=probe_stats(px))


def _source_size_for(layout: str, w: int, h: int, cube_size: int | None) -> tuple[int, int]:
    """(width, height) a ball, angular map or cross is box-reduced to while it is read, so it
    converts to a latlong no wider than :func:`latlong_width_for` (layouts.latlong_size_for:
    a ball of side s gives an s x 2s latlong, a cross of face f a 2f x 4f one): side <= W/2,
    face <= W/4. Crosses keep whole faces (the face edge is reduced, the cells stay aligned)."""
    target = latlong_width_for(cube_size)
    if layout in ("MIRROR_BALL", "ANGULAR"):
        side = min(w, max(1, target // 2))
        return side, side
    cw, ch = layouts.ASPECT[layout]
    f = min(w // cw, max(1, target // 4))
    return cw * f, ch * f


def _load_faces(path: str, first: _Reader, counts: dict, cube_size: int | None = None,
                warnings: list | None = None) -> tuple[np.ndarray, int]:
    files = layouts.face_files(path)
    if not files:
        raise ProbeError(f"probe {_name(path)!r}: the Six Face Files layout needs a face name such as "
                         "name_px.exr (px/nx/py/ny/pz/nz, posx/negx..., right/left/top/bottom/front/back)")
    faces = []
    bad = 0
    size = None
    fmax = max(1, latlong_width_for(cube_size) // 4)  # as _source_size_for: face <= W/4
    for f in files:
        if os.path.abspath(f) == os.path.abspath(path):
            r, own = first, False
        else:
            if not os.path.isfile(f):
                raise ProbeError(f"probe {_name(path)!r}: face file {_name(f)!r} not found")
            r, own = _Reader(f), True
        try:
            if r.width != r.height or (size is not None and (r.width, r.height) != size):
                raise ProbeError(f"probe {_name(path)!r}: face {_name(f)!r} is {r.width}x{r.height}; "
                                 "faces must be square and the same size")
            size = (r.width, r.height)
            if r.width > fmax:
                img, b = _reduced(r, fmax, fmax, counts, solid_angle=False)
            else:
                img, b = sanitize(r.all(), counts, inplace=True)
        finally:
            if own:
                r.close()
        bad += b
        faces.append(img)
    if size[0] > fmax and warnings is not None:
        warnings.append(f"{size[0]}x{size[1]} faces reduced to {fmax}x{fmax} while read for a "
                        f"{cube_size or 'default'} cube")
    return layouts.to_latlong(np.stack(faces), "FACES", dtype=np.float32), bad


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Rec. 709 luminance (Blender's default scene-linear primaries)."""
    rgb = np.asarray(rgb)
    return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]


def scaled_probe(image: ProbeImage, strength: float) -> ProbeImage:
    """``image`` with its radiance times ``strength`` (the World's Background Strength, >= 0):
    the probe Cycles sees, so the cube, irradiance, GGX levels, lights and statistics built from
    it all scale alike. The disk-cache key names the factor."""
    from dataclasses import replace

    px = image.pixels * np.float32(strength)
    key = f"{image.key}:strength:{float(strength)!r}" if image.key else ""
    return replace(image, pixels=px, stats=probe_stats(px), key=key)


def uniform_probe(color, width: int = 64) -> ProbeImage:
    """A uniform probe of linear RGB ``color`` (finite, >= 0): the World's Background colour
    when no texture feeds it, as Cycles shows it. ``width`` x ``width / 2`` latlong texels are
    plenty: every lookup, the irradiance and every GGX level of a constant are that constant."""
    c = np.asarray(color, np.float32)[:3]
    px = np.empty((width // 2, width, 3), np.float32)
    px[...] = c
    key = hashlib.sha256(f"uniform:{[float(x) for x in c]!r}:{width}".encode()).hexdigest()
    return ProbeImage(pixels=px, path="", layout="LATLONG", source_size=(width, width // 2),
                      stats=probe_stats(px), key=key)


def probe_stats(px: np.ndarray) -> dict:
    """Facts for the probe's info: peak channel, luminance range in stops (max / smallest
    positive; and the 1st-99th percentile range, Banterle's robust variant), the fraction of
    the energy FP16 would clamp away, and Σ L dω of luminance.

    Luminance per texel in float32 (relative rounding 6e-8, far below anything reported);
    every sum accumulates in float64, per row first, then weighted by the row's solid angle,
    so no float64 copy of the image is made."""
    h, w = px.shape[:2]
    px = np.asarray(px, dtype=np.float32)
    lum = px @ np.array([0.2126, 0.7152, 0.0722], np.float32)  # luminance(), Rec. 709
    peak = float(px.max()) if px.size else 0.0
    out = {"peak": peak, "mean_luminance": float(lum.mean(dtype=np.float64)) if lum.size else 0.0}
    pos = lum[lum > 0.0]
    if pos.size:
        out["dynamic_range_stops"] = float(np.log2(float(pos.max()) / float(pos.min())))
        lo, hi = np.percentile(pos, [1.0, 99.0])
        out["dynamic_range_stops_p1_p99"] = float(np.log2(hi / lo)) if lo > 0 else 0.0
    else:
        out["dynamic_range_stops"] = out["dynamic_range_stops_p1_p99"] = 0.0
    sa = cubemap.equirect_solid_angles(h, w)
    out["fp16_clamped_energy"] = rgbe.fp16_clamped_energy(px, sa) if peak > rgbe.FP16_MAX else 0.0
    out["energy"] = float(lum.sum(axis=1, dtype=np.float64) @ sa[:, 0])
    return out
