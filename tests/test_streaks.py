"""Light streaks (Kawase 2003): the fp64 twin (core/streaks.py) against closed forms, and the
GPU passes (gpu/post_streaks.py, in the post chain) against the twin."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hdribl_addon.core import streaks, tonemap
from hdribl_addon.core.luminance import REC709
from hdribl_addon.core.post_settings import PostSettings

from test_hdr_gpu import _hard_frames, _post

# MANUAL exposure 0, no curve, no bloom: the display image is hdr + streaks, exactly
LINEAR = PostSettings(exposure_mode="MANUAL", tonemap="NONE", use_bloom=False)


def _point_frame(h=96, w=128, y=48, x=64, value=50.0, base=0.01):
    img = np.full((h, w, 3), base)
    img[y:y + 4, x:x + 4] = value  # one texel of the 1/4 level at (y/4, x/4)
    return img


# --- the fp64 twin -------------------------------------------------------------------------------
@pytest.mark.parametrize("passes", [1, 2, 3])
def test_passes_compose_to_the_kernel_a_to_the_k(passes):
    """A horizontal ray (integer offsets: no interpolation) of one texel is the closed form
    a^k / sum_j a^j, k = 0..4^P - 1, towards +x: the base-4 digits of k are the passes' steps."""
    a = 0.9
    src = np.zeros((3, 300, 3))
    src[1, 10] = 1.0
    out = streaks.ray(src, 0.0, passes, a, 0.0)
    n = 4 ** passes
    k = np.arange(n)
    ref = a ** k
    # each pass is normalised on its own: the product of the pass sums, not the sum of a^k
    ref = ref / np.prod([sum(a ** (4 ** p * s) for s in range(4)) for p in range(passes)])
    np.testing.assert_allclose(out[1, 10:10 + n, 0], ref, rtol=1e-12)
    assert np.abs(out[1, 10 + n:]).max() < 1e-15 and np.abs(out[1, :10]).max() < 1e-15
    assert out[1, :, 0].sum() == pytest.approx(1.0, rel=1e-12)  # the energy is kept


def test_presets_and_rotation():
    s = PostSettings(streak_type="CROSS", streak_rotation=0.1)
    assert [round(math.degrees(t - 0.1), 9) for t in streaks.rays(s)] == [45.0, 135.0, 225.0, 315.0]
    assert len(streaks.rays(replace(s, streak_type="SNOW_CROSS"))) == 6
    assert len(streaks.rays(replace(s, streak_type="STAR"))) == 8
    assert [round(math.degrees(t), 9) for t in streaks.rays(PostSettings(streak_type="VERTICAL_SLITS"))] == [90.0, 270.0]
    assert len(streaks.rays(PostSettings(streak_type="CUSTOM", streak_rays=5))) == 5


def test_auto_resolution_follows_the_rays_cost():
    assert [streaks.downscale(PostSettings(streak_type=t)) for t in ("CROSS", "VERTICAL_SLITS", "SNOW_CROSS", "STAR")] \
        == [8, 4, 8, 8]
    # CROSS turned by 45 degrees: four rays along the axes (plain fetches) fit the budget
    assert streaks.downscale(PostSettings(streak_type="CROSS", streak_rotation=math.pi / 4)) == 4
    assert streaks.ray_cost(PostSettings(streak_type="CROSS")) == 12
    assert streaks.downscale(PostSettings(streak_type="VERTICAL_SLITS", streak_rotation=0.3)) == 4
    assert streaks.downscale(PostSettings(streak_type="STAR", streak_resolution="QUARTER")) == 4
    assert streaks.downscale(PostSettings(streak_type="CROSS", streak_resolution="EIGHTH")) == 8


def test_color_shift_keeps_each_channel_and_tints_the_tail():
    w = streaks.pass_weights(2, 0.95, 1.0)
    np.testing.assert_allclose(w.sum(axis=0), 1.0, rtol=1e-12)
    assert w[3, 2] > w[3, 0]  # the last (farthest) sample is bluer than it is red
    np.testing.assert_allclose(streaks.pass_weights(2, 0.95, 0.0)[:, 0], streaks.pass_weights(2, 0.95, 0.0)[:, 2])


# --- the GPU chain against the twin ------------------------------------------------------------
def test_streaks_off_is_the_identical_image(gpu_run):
    img = _point_frame()
    (a, sa), = gpu_run(_post, img, replace(LINEAR, use_streaks=False, streak_type="CROSS"))
    (b, sb), = gpu_run(_post, img, LINEAR)
    assert np.array_equal(a, b)  # bit for bit
    assert not any(p.startswith("streak") for p in sa.passes) and sa.streak_energy is None


@pytest.mark.parametrize("stype, res", [("STAR", "AUTO"), ("CROSS", "AUTO"), ("SNOW_CROSS", "AUTO"),
                                        ("VERTICAL_SLITS", "AUTO"), ("CUSTOM", "AUTO"), ("STAR", "QUARTER"),
                                        ("CROSS", "QUARTER")])
def test_streaks_on_match_fp64(gpu_run, stype, res):
    """Every preset, rotated off the texel grid (bilinear samples), with a colour shift; CUSTOM
    has 5 rays, which (unlike the symmetric presets) tells a ray from its opposite. AUTO is
    1/4 for the slits, 1/8 for the others."""
    img = _point_frame()
    s = replace(LINEAR, use_streaks=True, streak_type=stype, streak_rays=5, streak_rotation=0.2, streak_threshold=2.0,
                streak_intensity=2.0, streak_passes=3, streak_color_shift=0.8, streak_resolution=res)
    (disp, st), = gpu_run(_post, img, s)
    lw_ref = s.key_base  # MANUAL, exposure 0 stops: Lw_ref = key_base / 1
    add = streaks.streaks_reference(img, lw_ref, s)
    ref = tonemap.combine(img, 1.0, s, None, add)
    got = disp[..., :3].astype(np.float64)
    assert np.abs(add).max() > 0.05  # the streaks are really there (measured peak 3.6)
    # max error against the largest streak value (4.9 at 1/4, 1.2 at 1/8): measured 4.2e-7 to
    # 6.3e-7 at 1/4, 1.8e-6 to 1.9e-6 at 1/8 (float32 sums of 3 chained bilinear passes); bound
    # 5e-6 (2.6x)
    err = np.abs(got - ref).max() / np.abs(add).max()
    assert err < 5e-6, err
    # the image changed where (and only where) the twin says it does
    assert np.abs(got - img).max() > 0.05
    # energy bookkeeping: reported = intensity x mean luminance of the streak level (fp64 twin)
    _, level = streaks.streaks_reference(img, lw_ref, s, return_level=True)
    # measured |rel| <= 2.9e-7 (CUSTOM); bound 2e-6
    assert st.streak_energy == pytest.approx(s.streak_intensity * streaks.energy(level), rel=2e-6)


def test_streak_energy_is_the_bright_pass_energy(gpu_run):
    """Far from the edges no light leaves the frame: the streaks add exactly the bright-pass's
    energy (x intensity), and the image's mean luminance grows by that much."""
    img = _point_frame(h=512, w=512, y=256, x=256, value=400.0)
    # STAR: 1/8 (AUTO), a 64 x 64 level; 2 passes = 16 texels long: the rays stay inside
    s = replace(LINEAR, use_streaks=True, streak_type="STAR", streak_threshold=2.0, streak_intensity=1.5,
                streak_passes=2, streak_attenuation=0.9)
    (disp, st), = gpu_run(_post, img, s)
    bright = streaks.prefilter(img, s.streak_threshold * s.key_base, streaks.downscale(s))
    expect = s.streak_intensity * streaks.energy(bright)
    # measured 1.0e-8 relative (float32 sums; 1.5e-7 at 1/4); bound 2e-6
    assert st.streak_energy == pytest.approx(expect, rel=2e-6)
    added = (disp[..., :3].astype(np.float64) - img) @ np.asarray(REC709)
    # measured 7.6e-9 relative: the bilinear upsample keeps the mean; bound 2e-6
    assert added.mean() == pytest.approx(expect, rel=2e-6)


@pytest.mark.parametrize("name", ["black", "single_1e6"])
def test_hard_frames_stay_finite(gpu_run, name):
    frames = _hard_frames()
    img = frames[name]
    s = PostSettings(use_streaks=True, streak_intensity=5.0, streak_passes=4)
    (disp, st), = gpu_run(_post, img, s)
    assert np.isfinite(disp).all() and np.isfinite(st.streak_energy)
    assert (disp[..., :3] >= 0).all() and (disp[..., :3] <= 1).all()


def test_odd_sized_real_looking_frame_matches_fp64(gpu_run):
    """75 x 97 (not a multiple of 4: the edge clamps of the 4x4 mean and of the rays), log-normal
    radiance with many bright texels, the default STAR type."""
    rng = np.random.default_rng(16)
    img = np.exp(rng.normal(0.0, 2.0, (75, 97, 3))).astype(np.float32)  # what the GPU is given
    s = replace(LINEAR, use_streaks=True, streak_threshold=4.0)
    (disp, st), = gpu_run(_post, img, s)
    add = streaks.streaks_reference(img, s.key_base, s)
    ref = tonemap.combine(img, 1.0, s, None, add)
    got = disp[..., :3].astype(np.float64)
    # per pixel, against the value (float32 rounding of hdr + streaks) plus the largest streak
    # value (the streak sums): measured max 1.7e-6, median 2.8e-8; bound 5e-6 (2.9x)
    err = np.abs(got - ref) / (np.abs(ref) + np.abs(add).max())
    assert np.abs(add).max() > 1.0 and err.max() < 5e-6, err.max()
