"""Chromatic adaptation: white balance (von Kries / Bradford) and the scotopic blue shift
(Krawczyk et al. 2005). The fp64 twin (core/chromatic.py) against published values, and the
final pass on the GPU against the twin."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hdribl_addon.core import chromatic, tonemap
from hdribl_addon.core.post_settings import PostSettings

from test_hdr_gpu import _hard_frames, _post, _upload

LINEAR = PostSettings(exposure_mode="MANUAL", tonemap="NONE", use_bloom=False)


def _frame(h=40, w=56):
    rng = np.random.default_rng(3)
    return np.exp(rng.normal(0.0, 1.5, (h, w, 3)))


# --- the fp64 twin ---------------------------------------------------------------------------
@pytest.mark.parametrize("t, xy", [(6504, (0.31271, 0.32902)), (5003, (0.34567, 0.35850)),
                                   (7504, (0.29902, 0.31485)), (5503, (0.33242, 0.34743))])
def test_daylight_locus_gives_the_cie_d_illuminants(t, xy):
    """D65, D50, D75, D55 chromaticities as tabulated by the CIE (15:2004, Table T.3)."""
    x, y = chromatic.white_xy(t)
    # measured <= 1.26e-4 (D75's y; the tabulated D illuminants predate the 1968 c2); bound 3e-4
    assert abs(x - xy[0]) < 3e-4 and abs(y - xy[1]) < 3e-4, (x, y)


def test_locus_is_continuous_and_warm_below_4000k():
    a, b = chromatic.locus_xy(3999.999), chromatic.locus_xy(4000.0)
    assert abs(a[0] - b[0]) < 1e-6 and abs(a[1] - b[1]) < 1e-6
    xs = [chromatic.locus_xy(t)[0] for t in (1667, 2000, 2856, 3500, 4000, 6504, 10000, 25000)]
    assert xs == sorted(xs, reverse=True)  # warmer = redder = larger x


def test_bradford_rows_and_reference_identity():
    # Bradford's LMS of the equal-energy white is (1, 1, 1) (Lam 1985): rows sum to 1
    np.testing.assert_allclose(chromatic.BRADFORD.sum(axis=1), 1.0, atol=1.5e-4)
    m = chromatic.white_balance_matrix(chromatic.REFERENCE_K, 0.0)
    assert np.abs(m - np.eye(3)).max() < 1e-12  # measured 3.6e-16


def test_bradford_d50_to_d65_matches_the_published_matrix():
    """In XYZ, our 5003 K -> reference transform is Bradford's D50 -> D65 adaptation; Lindbloom's
    published matrix (brucelindbloom.com, 'Chromatic Adaptation'). A von Kries in XYZ or with
    another cone space also maps the white but misses these off-diagonal terms."""
    lindbloom = np.array([[0.9555766, -0.0230393, 0.0631636],
                          [-0.0282895, 1.0099416, 0.0210077],
                          [0.0122982, -0.0204830, 1.3299098]])
    m = chromatic.RGB_TO_XYZ @ chromatic.white_balance_matrix(5003.0) @ np.linalg.inv(chromatic.RGB_TO_XYZ)
    # our whites are the locus at 5003 / 6504 K, within 1.3e-4 of D50 / D65: measured 6.3e-5;
    # bound 3e-4 (von Kries in XYZ is off by 0.063)
    assert np.abs(m - lindbloom).max() < 3e-4, np.abs(m - lindbloom).max()


@pytest.mark.parametrize("t, tint", [(3200, 0.0), (2000, 0.0), (9000, 0.0), (5000, 40.0), (6504, -60.0)])
def test_white_balance_maps_the_light_to_the_reference_white(t, tint):
    """The white of (t, tint), in linear Rec. 709 with Y = 1, becomes the reference white."""
    to_rgb = np.linalg.inv(chromatic.RGB_TO_XYZ)

    def rgb_of(xy):
        x, y = xy
        return to_rgb @ np.array([x / y, 1.0, (1 - x - y) / y])

    got = chromatic.white_balance_matrix(t, tint) @ rgb_of(chromatic.white_xy(t, tint))
    np.testing.assert_allclose(got, rgb_of(chromatic.white_xy(chromatic.REFERENCE_K)), rtol=1e-12)
    if tint > 0:  # a greener light: its correction takes green away from a grey
        g, g0 = chromatic.white_balance(np.ones(3), t, tint), chromatic.white_balance(np.ones(3), t)
        assert g[1] / g[0] < g0[1] / g0[0] and g[1] / g[2] < g0[1] / g0[2]
    if t == 3200:  # a tungsten light: the correction is blue
        g = chromatic.white_balance(np.ones(3), t)
        assert g[2] > 2 * g[0]


def test_rod_share_and_blue_colour():
    assert chromatic.rod_share(chromatic.SIGMA_ROD) == pytest.approx(0.5)
    assert chromatic.rod_share(0.0) == 1.0 and chromatic.rod_share(1e4) < 1e-5
    lum = np.dot(chromatic.BLUE, (0.2126, 0.7152, 0.0722))
    assert lum == pytest.approx(1.0, abs=0.01)  # 1.0087: the shift keeps the luminance to 1 %


# --- the final pass on the GPU ---------------------------------------------------------------
def test_effects_off_and_white_balance_at_the_reference_are_the_identical_image(gpu_run):
    img = _frame()
    (ref, _), = gpu_run(_post, img, LINEAR)
    (off, _), = gpu_run(_post, img, replace(LINEAR, white_balance_temperature=3000.0, blue_shift_nits=1e-3))
    assert np.array_equal(off, ref)
    for tm in ("NONE", "REINHARD_RGB"):
        s = replace(LINEAR, tonemap=tm)
        (a, _), = gpu_run(_post, img, s)
        (b, _), = gpu_run(_post, img, replace(s, use_white_balance=True))  # 6504 K, tint 0
        assert np.array_equal(a, b)  # the fp64 matrix is I to 4e-16: exactly I in float32


@pytest.mark.parametrize("tm", ["NONE", "REINHARD_RGB"])
@pytest.mark.parametrize("t, tint", [(3200.0, 0.0), (9000.0, 25.0)])
def test_white_balance_matches_fp64(gpu_run, tm, t, tint):
    img = _frame()
    s = replace(LINEAR, tonemap=tm, exposure=-1.0, use_white_balance=True, white_balance_temperature=t,
                white_balance_tint=tint)
    (disp, _), = gpu_run(_post, img, s)
    ref = tonemap.combine(img.astype(np.float32), 0.5, s)
    got = disp[..., :3].astype(np.float64)
    assert np.abs(got - tonemap.combine(img, 0.5, replace(s, use_white_balance=False))).max() > 0.05
    # float32 3x3 matrix with negative terms (cancellation on saturated pixels): measured max
    # 4.3e-6 to 7.3e-6 relative, median ~5e-8; bound 3e-5
    err = np.abs(got - ref) / np.maximum(np.abs(ref), 1e-3)
    assert err.max() < 3e-5, err.max()


@pytest.mark.parametrize("exposure_stops", [4.0, 10.0])
def test_blue_shift_follows_the_adapted_luminance(gpu_run, exposure_stops):
    """MANUAL: the adapted luminance is key_base / exposure; sigma = 0.04 / (0.04 + nits Y)."""
    img = _frame() * 0.01
    s = replace(LINEAR, tonemap="REINHARD_RGB", exposure=exposure_stops, use_blue_shift=True, blue_shift_nits=3.0)
    (disp, st), = gpu_run(_post, img, s)
    e = 2.0 ** exposure_stops
    y = 3.0 * s.key_base / e
    assert st.adapted_luminance == pytest.approx(s.key_base / e, rel=1e-12)
    assert st.blue_shift == pytest.approx(0.04 / (0.04 + y), rel=1e-12)
    ref = tonemap.combine(img.astype(np.float32), e, s, blue_sigma=st.blue_shift)
    got = disp[..., :3].astype(np.float64)
    # measured 2.3e-7 relative (4 stops), 1.4e-7 (10 stops); bound 1e-6
    assert (np.abs(got - ref) / np.maximum(ref, 1e-3)).max() < 1e-6
    # a grey turns blue: b / r = (1 - sigma + 1.27 sigma) / (1 - sigma + 1.05 sigma) > 1
    (grey, _), = gpu_run(_post, np.full((4, 4, 3), 0.01), replace(s, tonemap="NONE"))
    ratio = (1 + 0.27 * st.blue_shift) / (1 + 0.05 * st.blue_shift)
    assert grey[0, 0, 2] / grey[0, 0, 0] == pytest.approx(ratio, rel=1e-6)  # measured <= 1.9e-7


def test_auto_adapted_luminance_is_the_log_average_once_adapted(gpu_run):
    from hdribl_addon.core import luminance

    img = _frame()
    s = PostSettings(use_bloom=False, use_percentiles=False, use_blue_shift=True)
    (_, st), = gpu_run(_post, img, s)
    # measured 4.3e-8 relative (the GPU log-average); bound 1e-6
    assert st.adapted_luminance == pytest.approx(luminance.frame_stats(img).log_avg, rel=1e-6)


def _blue_run(fps):
    from hdribl_addon.gpu.post import PostChain

    chain = PostChain()
    dark, bright = _upload(np.full((6, 10, 3), 0.001)), _upload(np.full((6, 10, 3), 2.0))
    s = PostSettings(use_bloom=False, use_blue_shift=True, blue_shift_nits=10.0)
    out = {}
    for i in range(int(fps * 1.5) + 1):
        _, st = chain.run(dark if i / fps < 0.5 else bright, s, 0.0 if i == 0 else 1.0 / fps)
        out[round(i * 12 / fps, 9)] = st.blue_shift
    return out


def test_blue_shift_is_frame_rate_independent(gpu_run):
    a, b = gpu_run(_blue_run, 24), gpu_run(_blue_run, 144)
    shared = [k for k in a if float(k).is_integer() and k in b]
    assert len(shared) == 19
    # the adaptation's own bound (test_hdr_gpu: same sub-step grid): measured 0.0; bound 1e-9
    assert max(abs(a[k] - b[k]) for k in shared) < 1e-9
    assert a[0.0] > 0.5 > a[18.0]  # dark: rods; 1 s after the light came on: cones
    # ... and the rods fade as the eye adapts, not at once: measured 0.59 and 0.15 at 1/12 s
    # and 1/2 s after the switch (the bright frame's own luminance would give 0.002)
    assert a[7.0] > 0.5 and a[12.0] > 0.1


@pytest.mark.parametrize("name", ["black", "single_1e6"])
def test_hard_frames_stay_finite(gpu_run, name):
    s = PostSettings(use_white_balance=True, white_balance_temperature=1667.0, white_balance_tint=100.0,
                     use_blue_shift=True, use_streaks=True)
    (disp, st), = gpu_run(_post, _hard_frames()[name], s)
    assert np.isfinite(disp).all() and 0.0 <= st.blue_shift <= 1.0
    assert (disp[..., :3] >= 0).all() and (disp[..., :3] <= 1).all()
