"""The HDR post chain on the GPU (llvmpipe) against the fp64 references in core/."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import bloom, exposure, luminance, probe_io, tonemap
from hdribl_addon.core.post_settings import PostSettings


def _upload(img):
    import gpu

    from hdribl_addon.gpu import shader_lib as sl

    img = np.asarray(img, np.float32)
    h, w = img.shape[:2]
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :3] = img[..., :3]
    buf, keep = sl.float_buffer(rgba)
    tex = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buf)
    del keep
    return tex


def _reduce(img, variant):
    from hdribl_addon.gpu.post_reduce import Reduction

    return Reduction(variant).run(_upload(img))


def _post(img, settings, dts=(0.0,), reduction=None):
    """Run the chain on ``img`` once per dt; returns [(display (h, w, 4), stats)]."""
    from hdribl_addon.gpu import shader_lib as sl
    from hdribl_addon.gpu.post import PostChain

    tex = _upload(img)
    chain = PostChain(reduction) if reduction else PostChain()
    out = []
    for dt in dts:
        disp, st = chain.run(tex, settings, dt)
        assert disp.width == tex.width and disp.height == tex.height and disp.format == "RGBA32F"
        out.append((sl.read_texture(disp), st))
    return out


@pytest.fixture(scope="module")
def frames(bundled_hdris):
    return {p.split("/")[-1].split(".")[0]: probe_io.load_probe(p).pixels for p in bundled_hdris}


@pytest.mark.parametrize("variant", ["COMPUTE", "FRAGMENT"])
def test_reduction_matches_fp64_on_real_frames(gpu_run, frames, variant):
    for name in ("city", "night", "sunrise"):
        img = frames[name]
        ref = luminance.frame_stats(img)
        got = gpu_run(_reduce, img, variant)
        assert got.valid == ref.valid and got.invalid == ref.invalid
        assert abs(got.log_avg / ref.log_avg - 1) < 1e-4, (name, got, ref)
        # min / max: fp32 luminance of the same fp32 pixels (a few ulps)
        assert got.lmin == pytest.approx(ref.lmin, rel=1e-6) and got.lmax == pytest.approx(ref.lmax, rel=1e-6)


def _hard_frames():
    rng = np.random.default_rng(3)
    base = np.exp(rng.normal(-1, 1.5, (90, 160, 3)))
    single = np.full((90, 160, 3), 0.2)
    single[45, 80] = 1e6
    half_nan = base.copy()
    half_nan[:45] = np.nan
    mixed = base.copy()
    mixed[::7, ::5] = np.inf
    mixed[1::7, ::3] = -np.inf
    mixed[2::9] = -0.5
    return {
        "black": np.zeros((90, 160, 3)),
        "constant": np.full((90, 160, 3), 0.37),
        "single_1e6": single,
        "half_nan": half_nan,
        "inf_negative": mixed,
        "1x1": np.full((1, 1, 3), 2.5),
        "7x3": np.exp(rng.normal(0, 1, (3, 7, 3))),
    }


@pytest.mark.parametrize("name", list(_hard_frames()))
@pytest.mark.parametrize("variant", ["COMPUTE", "FRAGMENT"])
def test_hard_frame_reduction(gpu_run, name, variant):
    img = _hard_frames()[name]
    ref = luminance.frame_stats(img)
    got = gpu_run(_reduce, img, variant)
    assert (got.valid, got.invalid) == (ref.valid, ref.invalid)
    for a, b in ((got.lmin, ref.lmin), (got.lmax, ref.lmax), (got.log_avg, ref.log_avg)):
        assert np.isfinite(a) and a == pytest.approx(b, rel=1e-4)


@pytest.mark.parametrize("name", list(_hard_frames()))
def test_hard_frame_full_chain_is_finite_and_sensible(gpu_run, name):
    img = _hard_frames()[name]
    s = PostSettings()  # AUTO, bloom on, Reinhard per channel
    (disp, st), = gpu_run(_post, img, s)
    assert np.isfinite(disp).all()
    assert (disp[..., :3] >= 0).all() and (disp[..., :3] <= 1).all()
    assert np.isfinite(st.exposure) and s.exposure_min <= st.exposure_stops <= s.exposure_max
    ref = luminance.frame_stats(img)
    # default key range: 1 % / 99 % percentiles (fp64 histogram of the same frame)
    ref = luminance.robust_stats(ref, luminance.histogram(img), s.percentile_low, s.percentile_high)
    _, stops = exposure.target_exposure(ref, s.key_base, s.exposure_min, s.exposure_max)
    assert st.exposure_stops == pytest.approx(stops, abs=1e-4)
    if name == "constant":  # a uniform frame maps its luminance to the key: 0.37 * 1.2/0.37
        assert disp[..., 0].std() < 1e-6
        assert st.alpha == pytest.approx(s.key_base)
    if name == "single_1e6":  # one sun pixel does not blow the frame: the rest stays visible
        assert np.median(disp[..., 1]) > 0.05
        assert st.alpha == pytest.approx(s.key_base)  # nor set the key (percentiles)


def test_4k_frame(gpu_run):
    rng = np.random.default_rng(5)
    img = np.exp(rng.normal(0, 2, (2160, 4096, 3))).astype(np.float32)
    (disp, st), = gpu_run(_post, img, PostSettings())
    ref = luminance.frame_stats(img)
    assert np.isfinite(disp).all()
    assert st.lw == pytest.approx(ref.log_avg, rel=1e-4)


def _full_reference(img, s, st):
    lw_ref = st.lw if s.exposure_mode == "AUTO" else s.key_base / st.exposure
    b = bloom.bloom_reference(img, lw_ref, st.exposure, s) if s.use_bloom else None
    return tonemap.combine(img, st.exposure, s, b)


@pytest.mark.parametrize("tonemap_mode", ["REINHARD_RGB", "REINHARD_LUMINANCE", "NONE"])
def test_full_chain_matches_fp64(gpu_run, frames, tonemap_mode):
    img = frames["sunset"][::2, ::2]  # 512 x 256
    s = PostSettings(tonemap=tonemap_mode, use_vignette=True, bloom_threshold=2.0, bloom_intensity=0.5)
    (disp, st), = gpu_run(_post, img, s)
    ref = _full_reference(img, s, st)
    err = np.abs(disp[..., :3] - ref) / np.maximum(np.abs(ref), 1e-3)
    # FP16 bloom levels (2^-11 rounding per level) dominate: measured median relative error
    # ~1e-4, max ~6e-3 relative on dark pixels where the bloom is most of the value
    assert np.median(err) < 5e-4 and err.max() < 2e-2, (np.median(err), err.max())
    assert st.bloom_energy > 0


def _blur_on_gpu(img, taps):
    """Level 1 = plain 2x2 box (threshold 0, exposure 0 => Karis weights 1), then one blur."""
    from hdribl_addon.gpu import shader_lib as sl
    from hdribl_addon.gpu.post_bloom import BloomChain

    tex = _upload(img)
    chain = BloomChain()
    chain.targets(tex.width, tex.height, 1)
    chain.prefilter(tex, 0.0, 0.0, 0.0)
    lv1 = sl.read_texture(chain.levels[0]["tex"])
    chain.blur_level(0, taps)
    return lv1, sl.read_texture(chain.levels[0]["tex"])


@pytest.mark.parametrize("taps", [5, 9])
def test_gpu_blur_equals_2d_binomial_kernel(gpu_run, taps):
    rng = np.random.default_rng(7)
    img = rng.random((75, 97, 3)) * 4
    lv1, blurred = gpu_run(_blur_on_gpu, img, taps)
    np.testing.assert_allclose(lv1[..., :3], bloom.downsample_box(img), rtol=1e-3)
    ref = bloom.blur_2d(lv1[..., :3].astype(np.float64), bloom.binomial_kernel_2d(taps))
    rel = np.abs(blurred[..., :3] - ref) / np.abs(ref)
    assert rel.max() < 1e-3, rel.max()


def test_constant_frame_stays_constant_through_gpu_bloom(gpu_run):
    img = np.full((61, 83, 3), 0.6)
    s = PostSettings(exposure_mode="MANUAL", tonemap="NONE", bloom_threshold=0.0, bloom_softness=0.0,
                     bloom_intensity=1.0, bloom_levels=6)
    (disp, st), = gpu_run(_post, img, s)
    # hdr + bloom with bloom == hdr (threshold 0): 2 x 0.6, to FP16 rounding
    np.testing.assert_allclose(disp[..., :3], 1.2, rtol=1e-3)
    assert st.bloom_energy == pytest.approx(0.6, rel=1e-3)


def test_frame_graph_runs_only_needed_passes(gpu_run):
    img = np.full((8, 8, 3), 0.5)
    (_, manual), = gpu_run(_post, img, PostSettings(exposure_mode="MANUAL", use_bloom=False))
    assert manual.passes == ["exposure", "final"]
    (_, auto), = gpu_run(_post, img, PostSettings(use_bloom=False, use_percentiles=False))
    assert auto.passes == ["luminance", "exposure", "final"]
    (_, full), = gpu_run(_post, img, PostSettings(bloom_levels=3))
    assert full.passes[:4] == ["luminance", "histogram", "exposure", "bloom_prefilter"]
    assert "bloom_blur3" in full.passes and "bloom_blur4" not in full.passes
    assert set(full.passes) == set(full.pass_ms)
    assert set(full.as_dict()) >= {"exposure", "pass_ms", "lmin", "lmax", "lw", "alpha", "target_stops",
                                   "bloom_energy"}


def _adapt_run(dark, bright, fps):
    from hdribl_addon.gpu.post import PostChain

    chain = PostChain()
    texs = _upload(dark), _upload(bright)
    s = PostSettings(use_bloom=False)
    out = []
    for i in range(int(fps * 1.5) + 1):
        t = i / fps
        _, st = chain.run(texs[1] if t >= 0.5 else texs[0], s, 0.0 if i == 0 else 1.0 / fps)
        out.append((t, st.exposure_stops, st.adapting))
    return out


def test_adaptation_in_the_chain_is_frame_rate_independent(gpu_run):
    dark = np.full((6, 10, 3), 0.01)
    bright = np.full((6, 10, 3), 5.0)
    a = gpu_run(_adapt_run, dark, bright, 24)
    b = gpu_run(_adapt_run, dark, bright, 60)
    # same exposure at the shared frame times (every 1/12 s)
    ea = {round(t * 12): e for t, e, _ in a if abs(t * 12 - round(t * 12)) < 1e-9}
    eb = {round(t * 12): e for t, e, _ in b if abs(t * 12 - round(t * 12)) < 1e-9}
    for k in ea:
        assert abs(ea[k] - eb[k]) < 1e-3
    assert a[0][1] == pytest.approx(np.log2(1.2 / (0.01 + luminance.DELTA)), abs=1e-4)  # starts at target
    assert a[-1][1] < a[12][1] and a[-1][2]  # moving down, still adapting


def test_identity_with_hard_pixels_is_finite(gpu_run):
    img = _hard_frames()["inf_negative"]
    s = PostSettings(exposure_mode="MANUAL", tonemap="NONE", use_bloom=False)
    (disp, _), = gpu_run(_post, img, s)
    assert np.isfinite(disp).all()
    ok = np.isfinite(img)
    assert np.array_equal(disp[..., :3][ok], img.astype(np.float32)[ok])  # finite values bit-exact
