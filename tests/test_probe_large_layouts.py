"""Large non-latlong probes are box-reduced while they are read (core/probe_io.py
_source_size_for): a mirror ball, an angular map, a cross and six face files, each much larger
than the cube needs, load with bounded memory (the numpy peak, tracemalloc, stays below the
size of the whole image as float32) and still convert to the same probe."""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from hdribl_addon.core import cubemap, layouts, probe_io
from test_probe_layouts import _smooth_latlong, _write  # the same synthetic probe and writer

DIRS = cubemap.normalize(np.random.default_rng(9).normal(size=(4000, 3)))


@pytest.mark.parametrize("layout,size,rep,reduced", [("MIRROR_BALL", 512, 4, (128, 128)),
                                                     ("ANGULAR", 512, 4, (128, 128)),
                                                     ("HCROSS", 256, 2, (256, 192)),
                                                     ("FACES", 128, 8, (64, 64))])
def test_large_layout_is_reduced_while_read(tmp_path, monkeypatch, layout, size, rep, reduced):
    """For a 16 cube (latlong width 256): balls to 128², faces to 64², 32 scanlines a strip.
    The files are made at ``size`` and enlarged ``rep`` times by texel replication (cheap to
    make; box-reducing a replicated image is exactly box-reducing the original)."""
    monkeypatch.setattr(probe_io, "STRIP_ROWS", 32)
    ll = _smooth_latlong()
    img = layouts.from_latlong(ll, layout, size).astype(np.float32)
    img = np.repeat(np.repeat(img, rep, axis=-3), rep, axis=-2)
    whole = img.nbytes  # what reading it whole as float32 takes (all six faces for FACES)
    if layout == "FACES":
        for tok, face in zip(layouts.FACE_TOKENS[0], img):
            _write(tmp_path / f"sky_{tok}.exr", face)
        path = str(tmp_path / "sky_px.exr")
    else:
        path = str(tmp_path / "probe.exr")
        _write(path, img)
    del img
    tracemalloc.start()
    try:
        probe = probe_io.load_probe(path, layout, cube_size=16)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert probe.layout == layout
    assert probe.pixels.shape == (128, 256, 3)  # latlong_width_for(16) = 256
    assert any(f"reduced to {reduced[0]}x{reduced[1]}" in w for w in probe.warnings), probe.warnings
    assert peak < 0.25 * whole, (peak, whole)  # measured 0.086 (ball, angular, faces), 0.179 (cross)
    print(f"\n{layout}: numpy peak {peak / 2**20:.1f} MiB, whole image {whole / 2**20:.0f} MiB")
    got = cubemap.sample_equirect(probe.pixels, DIRS)
    ref = cubemap.sample_equirect(ll, DIRS)
    err = np.abs(got - ref).max(-1) / ref.max(-1)
    if layout == "MIRROR_BALL":
        # the outer texel ring of a 128² ball spans the 20° around its singular direction +Y,
        # where bilinear lookups blend in the black outside the ball: left out
        err = err[DIRS[:, 1] < 0.9]
    # a smooth probe: box-averaging in image space changes it little
    # measured worst: median 2.2e-4 (angular), 99th percentile 2.2e-3 (mirror ball); bounds
    # 3.2x (were 2e-3 and 2e-2)
    assert np.median(err) < 7e-4 and np.percentile(err, 99) < 7e-3, (np.median(err), np.percentile(err, 99))
