"""The CPU side of a probe, cached on disk: decoded latlong, SH9, convolution cube.

Key: SHA-256 of the file's bytes (all six files for a FACES probe) + the settings that change
the result (layout, latlong width from the cube size; irradiance method and rotation) + a
format version. Folder: ``$HDRIBL_CACHE_DIR`` if set (``off`` disables the disk cache), else
``$XDG_CACHE_HOME/hdribl`` or ``~/.cache/hdribl``. Entries are ``.npz`` files written
atomically; an unreadable entry is recomputed and replaced. Nothing is evicted: each entry is
the latlong (~6 MB for a 1024 x 512 probe) or a few KB of irradiance.

``STATS`` counts decodes (files actually read), disk hits and irradiance computations, for
tests and the benchmark.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
import zipfile

import numpy as np

from . import irradiance as irr
from . import layouts
from .probe_io import ProbeImage, latlong_width_for, load_probe

VERSION = 1
STATS = {"decodes": 0, "disk_hits": 0, "irradiance_builds": 0, "irradiance_hits": 0}
_hash_memo: dict = {}


def cache_dir() -> str | None:
    """The disk cache folder (created on demand), or None when disabled."""
    d = os.environ.get("HDRIBL_CACHE_DIR")
    if d is not None:
        if d.strip().lower() in ("", "off", "0", "none"):
            return None
        return d
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "hdribl")


def file_hash(path: str) -> str:
    """SHA-256 of a file's bytes, remembered per (path, size, mtime)."""
    st = os.stat(path)
    memo_key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    hit = _hash_memo.get(memo_key)
    if hit is None:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        hit = _hash_memo[memo_key] = h.hexdigest()
    return hit


def _content_hash(path: str, layout: str) -> str | None:
    files = [path]
    if layout in ("FACES", "AUTO"):
        faces = layouts.face_files(path)
        if faces and all(os.path.isfile(f) for f in faces):
            files = faces
    try:
        return hashlib.sha256("".join(file_hash(f) for f in files).encode()).hexdigest()
    except OSError:
        return None


def _entry(key: str) -> str | None:
    d = cache_dir()
    return None if d is None else os.path.join(d, key[:2], key + ".npz")


def _read(key: str) -> dict | None:
    p = _entry(key)
    if p is None or not os.path.isfile(p):
        return None
    try:
        with np.load(p, allow_pickle=False) as z:
            out = {k: z[k] for k in z.files}
        out["meta"] = json.loads(str(out["meta"]))
        return out
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError):
        return None


def _write(key: str, arrays: dict, meta: dict) -> None:
    p = _entry(key)
    if p is None:
        return
    try:
        os.makedirs(os.path.dirname(p), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(p), suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, p)
    except OSError:  # a read-only or full cache folder only costs speed
        try:
            os.unlink(tmp)
        except (OSError, UnboundLocalError):
            pass


def load(path: str, layout: str = "AUTO", cube_size: int | None = None) -> tuple[ProbeImage, bool]:
    """(ProbeImage, decoded): from the disk cache if the same file and settings were seen
    before (decoded False), else :func:`probe_io.load_probe` (decoded True) and stored."""
    digest = _content_hash(path, layout) if os.path.isfile(path) else None
    key = None
    if digest is not None:
        key = hashlib.sha256(f"probe:{VERSION}:{digest}:{layout}:{latlong_width_for(cube_size)}".encode()).hexdigest()
        hit = _read(key)
        if hit is not None and "pixels" in hit:
            m = hit["meta"]
            STATS["disk_hits"] += 1
            img = ProbeImage(pixels=np.ascontiguousarray(hit["pixels"], np.float32), path=os.path.abspath(path),
                             layout=m["layout"], source_size=tuple(m["source_size"]), sanitized=m["sanitized"],
                             warnings=list(m["warnings"]), bad=dict(m["bad"]), stats=dict(m["stats"]), key=key)
            return img, False
    img = load_probe(path, layout, cube_size)
    STATS["decodes"] += 1
    if key is not None:
        img.key = key
        _write(key, {"pixels": img.pixels}, {
            "layout": img.layout, "source_size": list(img.source_size), "sanitized": img.sanitized,
            "warnings": img.warnings, "bad": img.bad, "stats": img.stats, "path": img.path, "time": time.time()})
    return img, True


def irradiance(image: ProbeImage, method: str, rotation: float = 0.0) -> dict:
    """Irradiance data for the shader: {'coeffs': (9, 3)} for SH9 or {'cube': (6, m, m, 3)}
    for CONVOLUTION, plus 'error' (core/irradiance.py error_report, 256 normals: an estimate
    for the probe's info), from the disk cache when possible."""
    key = None
    if image.key:
        key = hashlib.sha256(f"irr:{VERSION}:{image.key}:{method}:{float(rotation)!r}".encode()).hexdigest()
        hit = _read(key)
        if hit is not None:
            STATS["irradiance_hits"] += 1
            out = {k: v for k, v in hit.items() if k != "meta"}
            out.update(hit["meta"])
            return out
    STATS["irradiance_builds"] += 1
    sh_data = irr.sh9(image.pixels, rotation)
    if method == "SH9":
        arrays = {"coeffs": sh_data["coeffs"]}
        err = irr.error_report(image.pixels, sh_data, count=256, reference=(64, 128), rotation=rotation)
        meta = {"error": err, "cutoff": sh_data["cutoff"], "window": [float(x) for x in sh_data["window"]]}
    else:
        cube = irr.convolution_cube(image.pixels, rotation=rotation)
        arrays = {"cube": cube}
        err = irr.error_report(image.pixels, sh_data, cube, count=256, reference=(64, 128), rotation=rotation)
        meta = {"error": err, "size": int(cube.shape[1])}
    if key is not None:
        _write(key, arrays, meta)
    out = dict(arrays)
    out.update(meta)
    return out
