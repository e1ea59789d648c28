"""Robust key range: Lmin / Lmax of eq. (3) as percentiles of a GPU log2-luminance histogram
(core/luminance.py histogram / histogram_percentile / robust_range; gpu/post_histogram.py)."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import exposure, luminance, probe_io
from hdribl_addon.core.post_settings import PostSettings

from test_hdr_gpu import _hard_frames, _post, _upload

BIN_STOPS = (luminance.HIST_LOG2_MAX - luminance.HIST_LOG2_MIN) / luminance.HIST_BINS


def _hist(img):
    from hdribl_addon.gpu.post_histogram import Histogram

    return Histogram().run(_upload(img))


def _stops(a, b):
    return abs(float(np.log2(a / b)))


def test_binned_percentile_is_within_one_bin():
    rng = np.random.default_rng(11)
    img = np.exp(rng.normal(-1.0, 2.5, (120, 200, 3)))
    hist = luminance.histogram(img)
    exact = luminance.percentiles(img, 1.0, 99.0)
    for p, ref in zip((1.0, 99.0), exact):
        est = luminance.histogram_percentile(hist, p)
        assert _stops(est, ref) < BIN_STOPS  # the design bound (one bin); measured 0.0050 / 0.0066
    # a log-uniform population is linear in log2 L inside every bin: the estimate is ~exact
    lum = 2.0 ** np.linspace(-8, 8, 100001)
    grey = np.repeat(lum[:, None], 3, axis=1)[None]
    h = luminance.histogram(grey)
    assert _stops(luminance.histogram_percentile(h, 25.0), 2.0 ** -4) < 1e-4  # measured 2.4e-5 (was 1e-3)
    assert luminance.histogram_percentile(np.zeros(luminance.HIST_BINS), 50.0) is None


@pytest.fixture(scope="module")
def real_frames(bundled_hdris):
    keep = ("city", "interior", "studio")  # sun peaks ~3e4, a dim interior, a 2e-6 floor
    return {n: probe_io.load_probe(p).pixels.astype(np.float32) for p in bundled_hdris
            if (n := p.split("/")[-1].split(".")[0]) in keep}


def test_gpu_histogram_and_percentiles_match_fp64_on_real_frames(gpu_run, real_frames):
    for name, img in real_frames.items():
        got = gpu_run(_hist, img)
        ref = luminance.histogram(img)
        assert got.sum() == ref.sum()  # same population
        # fp32 vs fp64 log2 moves a few pixels across bin edges: measured 8 / 6 / 2 of 524288
        # (city / interior / studio; 14 seen before); bound 6e-5 = 31 pixels (was 1e-4)
        assert np.abs(got - ref).sum() <= 6e-5 * ref.sum(), name
        st = luminance.frame_stats(img)
        lo, hi = luminance.robust_range(st, got, 1.0, 99.0)
        p1, p99 = luminance.percentiles(img, 1.0, 99.0)
        # measured <= 0.0058 stops (interior); bound 3.4x, a quarter of a bin (0.078 stops)
        assert _stops(lo, p1) < 0.02 and _stops(hi, p99) < 0.02, (name, lo, p1, hi, p99)
        assert hi < st.lmax / 100  # the sun / lamps are far above the 99th percentile (measured <= 5e-4 Lmax)


def test_sampled_histogram_of_a_large_frame(gpu_run, real_frames):
    """2048 x 512 (1 Mpx > 2^19): sampled with stride 2; percentiles vs np.percentile of every pixel."""
    img = np.concatenate([real_frames["city"], real_frames["interior"]], axis=1)
    assert luminance.hist_stride(img.shape[1], img.shape[0]) == 2
    got = gpu_run(_hist, img)
    ref = luminance.histogram(img)  # the same sampling grid
    assert got.sum() == ref.sum() == np.count_nonzero(luminance.luminance(img[::2, ::2]) > 0)
    assert np.abs(got - ref).sum() <= 6e-5 * ref.sum()  # measured 1.5e-5 (was 1e-4)
    lo, hi = luminance.robust_range(luminance.frame_stats(img), got, 1.0, 99.0)
    p1, p99 = luminance.percentiles(img, 1.0, 99.0)
    # sampling (stride 2) + binning: measured 2.9e-4 / 5.5e-4 stops; bound 3.6x (was 0.02)
    assert _stops(lo, p1) < 2e-3 and _stops(hi, p99) < 2e-3, (lo, p1, hi, p99)


def _eq3(lw, lmin, lmax, base=1.2):
    """alpha of eq. (3) written out here (not core/exposure.py), ratio clamped to [-1, 1]."""
    r = (2 * np.log2(lw) - np.log2(lmin) - np.log2(lmax)) / (np.log2(lmax) - np.log2(lmin))
    return base * 4.0 ** float(np.clip(r, -1.0, 1.0))


def _sun_frames():
    rng = np.random.default_rng(21)
    base = np.exp(rng.normal(-1.0, 1.0, (90, 160, 3)))
    sun = base.copy()
    sun[30, 100] = 1e6
    return base, sun


def test_one_sun_pixel_does_not_set_the_percentile_key(gpu_run):
    base, sun = _sun_frames()
    (_, st_base), = gpu_run(_post, base, PostSettings(use_bloom=False))
    (_, st_sun), = gpu_run(_post, sun, PostSettings(use_bloom=False))
    (_, st_mm), = gpu_run(_post, sun, PostSettings(use_bloom=False, use_percentiles=False))
    # percentile key: the sun moves the 99th percentile by one rank of 14400 and Lw by
    # (ln 1e6 - ln L) / 14400 -> both well under 0.01 stop: measured 6.6e-4 and 2.1e-3;
    # bounds ~3x (were 0.01)
    assert _stops(st_sun.alpha, st_base.alpha) < 2e-3
    assert abs(st_sun.target_stops - st_base.target_stops) < 6e-3
    assert st_sun.lmax < 100 and st_sun.frame_lmax == pytest.approx(1e6, rel=1e-6)
    # min / max key: Lmax = 1e6 stretches the range, the log-average sits low in it
    ref = luminance.frame_stats(sun)
    alpha_mm = _eq3(ref.log_avg, ref.lmin, ref.lmax)
    assert st_mm.alpha == pytest.approx(alpha_mm, rel=3e-8)  # measured 5.7e-9 (was 1e-4)
    assert st_mm.lmax == pytest.approx(1e6, rel=1e-6)
    assert np.log2(st_sun.alpha / st_mm.alpha) > 0.5  # the sun darkens the min/max key a lot (measured 1.24)
    # both match the fp64 path (GPU histogram vs numpy histogram of the same frame)
    rob = luminance.robust_stats(ref, luminance.histogram(sun), 1.0, 99.0)
    stops_ref = np.log2(_eq3(rob.log_avg, rob.lmin, rob.lmax) / rob.log_avg)  # eq. (4), in range here
    assert st_sun.target_stops == pytest.approx(stops_ref, abs=5e-8)  # measured 1.0e-8 (was 1e-3)


@pytest.mark.parametrize("name", ["black", "constant", "single_1e6", "half_nan", "inf_negative", "1x1", "7x3"])
def test_hard_frames_do_not_poison_the_histogram(gpu_run, name):
    img = _hard_frames()[name]
    got = gpu_run(_hist, img)
    ref = luminance.histogram(img)
    # NaN / Inf / <= 0 left out: same population; fp32 log2 may move a pixel across a bin edge
    assert np.isfinite(got).all() and got.sum() == ref.sum()
    # measured 2 (half_nan: one pixel moved a bin), 0 elsewhere; bound 2 + 1e-4 n (was 2 + 1e-3 n)
    assert np.abs(got - ref).sum() <= 2 + 1e-4 * ref.sum()
    st = luminance.frame_stats(img)
    lo, hi = luminance.robust_range(st, got, 1.0, 99.0)
    assert np.isfinite([lo, hi]).all() and 0 < lo <= hi
    alpha, stops = exposure.target_exposure(luminance.robust_stats(st, got), 1.2)
    assert np.isfinite([alpha, stops]).all()
    if name in ("constant", "single_1e6", "black"):  # uniform (to 1 pixel): the 0/0 limit
        assert alpha == pytest.approx(1.2)  # exact: the limit r = 0
    if name == "half_nan":
        pa, pb = luminance.percentiles(img, 1.0, 99.0)
        assert _stops(lo, pa) < BIN_STOPS and _stops(hi, pb) < BIN_STOPS  # design bound; measured 0.017 / 0.0095


def test_histogram_pass_runs_only_for_the_robust_auto_key(gpu_run):
    img = np.full((8, 8, 3), 0.5)
    (_, rob), = gpu_run(_post, img, PostSettings(use_bloom=False))
    assert rob.passes == ["luminance", "histogram", "exposure", "final"]
    (_, mm), = gpu_run(_post, img, PostSettings(use_bloom=False, use_percentiles=False))
    assert mm.passes == ["luminance", "exposure", "final"]
    (_, man), = gpu_run(_post, img, PostSettings(exposure_mode="MANUAL", use_bloom=False))
    assert man.passes == ["exposure", "final"]
