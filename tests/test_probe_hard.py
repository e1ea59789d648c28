"""Hard probes, each through every storage format: nothing ever becomes NaN or Inf, bad files
give one-line ProbeErrors, and what was repaired or clamped is reported in the info."""
from __future__ import annotations

import os
import time

import numpy as np
import pytest

from hdribl_addon.core import cubemap, probe_io
from hdribl_addon.core.oiio import oiio
from hdribl_addon.core.scene_data import ProbeRequest

STORAGES = ("FP32", "FP16", "RGBE16", "RGBE8")
DIRS = cubemap.normalize(np.random.default_rng(9).normal(size=(4000, 3)))


def _write(path, img, fmt=None):
    OIIO = oiio()
    img = np.ascontiguousarray(img)
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], img.shape[2], fmt or OIIO.FLOAT)
    if str(path).endswith(".exr"):
        spec.attribute("compression", "zip")
    out = OIIO.ImageOutput.create(str(path))
    assert out is not None, OIIO.geterror()
    out.open(str(path), spec)
    out.write_image(img)
    out.close()
    return str(path)


def _cases(tmp):
    h, w = 64, 128
    sun = np.full((h, w, 3), 0.05, np.float32)
    sun[10:12, 40:42] = 1e6
    bad = np.ones((h, w, 3), np.float32)
    bad[0, 0] = np.nan
    bad[1, 1, 1] = np.inf
    bad[2, 2] = -5.0
    bad[3, 3, 2] = -np.inf
    return {
        "black": _write(tmp / "black.exr", np.zeros((h, w, 3), np.float32)),
        "constant": _write(tmp / "constant.exr", np.full((h, w, 3), 2.0, np.float32)),
        "sun": _write(tmp / "sun.exr", sun),
        "bad": _write(tmp / "bad.exr", bad),
        "one": _write(tmp / "one.exr", np.full((1, 1, 3), 3.0, np.float32)),
    }


def _run_all(paths):
    from hdribl_addon.gpu import probe_gpu

    out = {}
    for name, path in paths.items():
        for st in STORAGES:
            cache = probe_gpu.ProbeCache()
            p = cache.get(ProbeRequest(path=path, storage=st, cube_size=32, layout="AUTO"))
            res = {"rad": probe_gpu.evaluate(p, DIRS)}
            for m in ("SH9", "CONVOLUTION"):
                p.ensure_irradiance(m)
                res[m] = probe_gpu.evaluate(p, DIRS, irradiance=True)
            res["info"] = p.info
            out[name, st] = res
    return out


def test_hard_probes_every_storage(gpu_run, tmp_path):
    res = gpu_run(_run_all, _cases(tmp_path))
    for (name, st), r in res.items():
        for k in ("rad", "SH9", "CONVOLUTION"):
            assert np.isfinite(r[k]).all() and (r[k] >= 0).all(), (name, st, k)
        info = r["info"]
        if name == "black":
            assert np.all(r["rad"] == 0) and np.all(r["SH9"] == 0) and np.all(r["CONVOLUTION"] == 0)
            assert info["dynamic_range_stops"] == 0.0 and info["peak"] == 0.0
        if name in ("constant", "one"):
            c = 2.0 if name == "constant" else 3.0
            # radiance: measured 0.0039 (RGBE8: its 0.39 % round-trip bound), 1.5e-5 (RGBE16,
            # bound 3.3x), 0 (FP16, FP32); irradiance (built from the float probe): SH9 1.2e-7
            # (one fp32 ulp), convolution 0; bound 1e-6. Were 1e-3 and 2e-3 for all but RGBE8.
            tol = 0.004 if st == "RGBE8" else 5e-5
            assert np.abs(r["rad"] / c - 1).max() < tol, (name, st)
            assert np.abs(r["SH9"] / (np.pi * c) - 1).max() < 1e-6, (name, st)
            assert np.abs(r["CONVOLUTION"] / (np.pi * c) - 1).max() < 1e-6, (name, st)
        if name == "sun":
            assert info["peak"] == pytest.approx(1e6, rel=1e-6)  # 1e6 is exact in float32: measured exact
            assert info["fp16_clamped_energy"] > 0.9  # the sun is almost all of the energy: measured 0.934
            assert info["clamped_energy"] == (info["fp16_clamped_energy"] if st == "FP16" else 0.0)
            if st == "FP16":
                assert r["rad"].max() <= 65504.0
            assert info["dynamic_range_stops"] > 20  # measured 24.25
        if name == "bad":
            assert info["sanitized_texels"] == 4
            assert any("invalid values" in w for w in info["warnings"])


def test_sanitize_counts_kinds():
    x = np.array([[[np.nan, 1, 1], [np.inf, -np.inf, 1], [-1, 0, 2], [1, 1, 1]]], np.float32)
    clean, n = probe_io.sanitize(x, counts := {})
    assert n == 3 and np.isfinite(clean).all() and (clean >= 0).all()
    assert counts == {"nan": 1, "inf": 2, "negative": 1}


def test_3x2_needs_a_layout_and_then_works(tmp_path):
    p = _write(tmp_path / "tiny.exr", np.full((2, 3, 3), 1.0, np.float32))
    with pytest.raises(probe_io.ProbeError, match="cannot tell the layout") as e:
        probe_io.load_probe(p)
    assert "\n" not in str(e.value)
    img = probe_io.load_probe(p, "LATLONG")
    assert img.pixels.shape == (2, 3, 3)


def test_bad_files_give_one_line_errors(tmp_path):
    good = _write(tmp_path / "good.exr", np.ones((64, 128, 3), np.float32))
    data = open(good, "rb").read()
    trunc = tmp_path / "trunc.exr"
    trunc.write_bytes(data[: len(data) // 3])
    text = tmp_path / "notes.hdr"
    text.write_text("not an image at all\n")
    empty = tmp_path / "empty.exr"
    empty.write_bytes(b"")
    for p in (trunc, text, empty, tmp_path / "missing.exr"):
        with pytest.raises(probe_io.ProbeError) as e:
            probe_io.load_probe(str(p))
        msg = str(e.value)
        assert "\n" not in msg and len(msg) < 300, msg


def test_ldr_png_accepted_with_warning_and_srgb_decoding(tmp_path):
    OIIO = oiio()
    img = np.zeros((32, 64, 3), np.uint8)
    img[..., 0] = 255
    img[..., 1] = 188  # sRGB 188/255 -> linear 0.5029
    p = _write(tmp_path / "ldr.png", img, OIIO.UINT8)
    probe = probe_io.load_probe(p)
    assert any("low-dynamic-range" in w for w in probe.warnings)
    assert probe.pixels[..., 0].max() == pytest.approx(1.0)
    # float32 storage of the decoded value: measured 2.7e-7 relative (was 1e-5)
    assert probe.pixels[0, 0, 1] == pytest.approx(((188 / 255 + 0.055) / 1.055) ** 2.4, rel=1e-6)


def test_16k_probe_is_reduced_while_read(tmp_path):
    """A 16384 x 8192 half EXR (constant sky + a sun) for a 512 cube: reduced while reading to
    4096 x 2048, energy kept; the peak is averaged down (documented)."""
    OIIO = oiio()
    w, h = 16384, 8192
    path = str(tmp_path / "huge.exr")
    spec = OIIO.ImageSpec(w, h, 3, OIIO.HALF)
    spec.attribute("compression", "zip")
    out = OIIO.ImageOutput.create(path)
    out.open(path, spec)
    row = np.full((64, w, 3), 0.5, np.float16)
    for y in range(0, h, 64):
        block = row.copy()
        if y == 2048:
            block[:8, 1000:1008] = 60000.0
        out.write_scanlines(y, y + 64, 0, block)
    out.close()
    t0 = time.perf_counter()
    img = probe_io.load_probe(path, "AUTO", 512)
    secs = time.perf_counter() - t0
    assert img.pixels.shape == (2048, 4096, 3)
    assert img.source_size == (w, h)
    assert any("reduced" in x for x in img.warnings)
    sa_big = cubemap.equirect_solid_angles(h, w)[2048:2056, 0].sum() * 8
    sun_energy = (60000.0 - 0.5) * sa_big
    sky = 0.5 * 4 * np.pi
    total = (img.pixels[..., 0].astype(np.float64) * cubemap.equirect_solid_angles(2048, 4096)).sum()
    # the reduction averages exact FP16 values with solid-angle weights: energy kept to fp64
    # rounding, measured 2.2e-16; bound n eps for 8.4 M texels (was 1e-4)
    assert total == pytest.approx(sky + sun_energy, rel=1e-9)
    print(f"\n16384x8192 half EXR -> 4096x2048 in {secs:.2f} s; latlong {img.pixels.nbytes / 2**20:.0f} MiB")
