"""The fitted two-lookup GGX lobe (GLOSSY_FIT: core/ggx_fit.py, shaders/material/ggx_fit.glsl): the table's
identity rows are the split sum, the fp64 model against the exact GGX integral on a probe held
out of the fit, and the GPU against its fp64 twin (the same levels, read as ggx_prefiltered
reads them). Against Cycles: tests/test_glossy_cycles.py."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import cubemap, ggx, ggx_fit, irradiance
from hdribl_addon.core.scene_data import MaterialData
from test_materials_gpu import CUBE, _camera, _geometry, _rel, _render


def _sphere_rays(k: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    v, n = ggx_fit.random_frames((0.02, 1.0), k, rng)
    return v, n


def test_split_sum_below_the_table():
    """At roughness <= FIT_ROUGHNESS[0] (0.1 since issue 27) the model reads the split sum's one lookup along r at the
    surface's roughness (both lookups), so it is not used there (uses_fit)."""
    v, n = _sphere_rays(50)
    r = v - 2.0 * np.sum(n * v, -1, keepdims=True) * n
    calls = []

    def fake(d, rough):
        calls.append((d, rough))
        return np.concatenate([d, rough[:, None]], -1)[:, 1:]

    for rough in (0.05, 0.1):
        calls.clear()
        ggx_fit.radiance(v, n, rough, fake)
        for d, rr in calls:
            np.testing.assert_allclose(d, r, atol=1e-12)
            np.testing.assert_allclose(rr, rough, atol=1e-12)
    assert not ggx_fit.uses_fit(0.1) and ggx_fit.uses_fit(0.11) and ggx_fit.uses_fit(0.0, textured=True)
    # the directions: t = 0 is r, t = 1 is n, and they stay unit
    np.testing.assert_allclose(ggx_fit.toward_normal(r, n, 1.0), n, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ggx_fit.toward_normal(r, n, 0.7), axis=-1), 1.0, atol=1e-12)


@pytest.mark.parametrize("wide", [False, True])
def test_levels_cover_every_lookup(monkeypatch, wide):
    """lookup_roughness spans what the model reads at any n.v, so ggx.levels_for builds every level
    ggx_prefiltered touches: with the fitted table, and with one whose offsets sweep 0 .. +-0.4 over
    n.v (the levels between the lowest and the highest lookup must be built too)."""
    if wide:
        tab = ggx_fit.table().copy()
        tab[1:, :, 0], tab[1:, :, 1] = np.linspace(0.0, 0.4, ggx_fit.FIT_NV), np.linspace(0.0, -0.4, ggx_fit.FIT_NV)
        monkeypatch.setattr(ggx_fit, "FIT_TABLE", tab)
    for rough in (0.35, 0.45, 0.5, 0.6, 0.9, 1.0):
        built = set(ggx.levels_for(ggx_fit.lookup_roughness(rough))) | {0}
        p = ggx_fit.params(np.full(101, rough), np.linspace(0, 1, 101))
        for rr in np.clip(rough + p[:, :2], 0.0, 1.0).ravel():
            assert set(ggx.levels_for([rr])) <= built, (rough, rr)


def test_fit_beats_split_sum_on_a_held_out_probe(bundled_hdris):
    """courtyard.exr is not one of the fit's probes: the model's lobe average against the exact one
    (fp64, ggx_fit.lobe_average) on random frames, against the split sum's lookup along r."""
    path = [p for p in bundled_hdris if "courtyard" in p][0]
    from scenes import cycles_reference as cr

    src = cr.load_hdri(path)
    img = irradiance.reduce_latlong(src, 64, 128)
    lookup = ggx.prefiltered_lookup(ggx.latlong_chain(src))
    v, n = _sphere_rays(120)
    r = v - 2.0 * np.sum(n * v, -1, keepdims=True) * n
    exact = ggx_fit.lobe_average(img, v, n, 0.6)
    fit = ggx_fit.radiance(v, n, 0.6, lookup)
    split = lookup(r, np.full(len(r), 0.6))
    e_fit, e_split = np.median(_rel(fit, exact)), np.median(_rel(split, exact))
    print(f"roughness 0.6, courtyard, 120 random frames: median error fit {e_fit:.4f}, split sum {e_split:.4f}")
    # measured: fit 6.9 %, split sum 27.6 % (random frames include grazing views of the sun); bound:
    # the fit at most 0.6x the split sum (measured 0.25x)
    assert e_fit < 0.6 * e_split


def test_gpu_matches_fp64_twin(gpu_run, bundled_hdris):
    """Rough metal spheres (GLOSSY_FIT) on the GPU against the fp64 model reading the fp64 twins
    of the same prefiltered levels and radiance cube, times the DFG albedo."""
    path = [p for p in bundled_hdris if "city" in p][0]
    mats = [MaterialData("GLOSSY", (0.9, 0.7, 0.5), 1.5, roughness=r, metallic=1.0) for r in (0.45, 0.8)]
    cam = _camera()
    imgs, probe_img, _ = gpu_run(_render, path, cam, mats)
    hit, v, n, _ = _geometry(cam)
    levels = ggx.prefilter_levels(probe_img, 0.0, range(1, len(ggx.ROUGHNESS_LEVELS)))
    levels[0] = cubemap.cube_from_equirect(probe_img, CUBE)
    lookup = ggx_fit.cube_lookup(levels)
    vh, nh = v[hit], n[hit]
    nv = np.clip(-np.sum(nh * vh, -1), 0.0, 1.0)
    for mat, img in zip(mats, imgs):
        assert np.isfinite(img).all()
        ref = ggx.split_sum(np.asarray(mat.color), nv, np.full(nv.shape, mat.roughness)) \
            * ggx_fit.radiance(vh, nh, mat.roughness, lookup)
        err = _rel(img[hit], ref)
        print(f"GLOSSY_FIT {mat.roughness} GPU vs fp64: median {np.median(err):.5f}, p90 {np.percentile(err, 90):.5f}")
        # measured median 0.031 % / 0.018 %, p90 0.14 % / 0.046 % (0.45 / 0.8; fp32 and the 128 x 64
        # tessellation's normals); bound ~3x the 0.45 median
        assert np.median(err) < 0.001


def test_level0_side_left_out_only_where_no_lookup_reads_it():
    """GGX_NO_LEVEL0 (shaders/material/ggx.glsl, gpu/pipeline.py glossy_skips_level0) compiles
    ggx_prefiltered without its probe_radiance side: only for a GLOSSY material whose every
    read roughness, over a fine n.v sweep of the fp64 fit parameters (the split sum: its own
    roughness), is above ROUGHNESS_LEVELS[1], so no pixel's k is 0. A roughness texture, glass
    and the low roughnesses keep the level-0 side."""
    from hdribl_addon.core import nodegraph
    from hdribl_addon.core.scene_data import TextureRef
    from hdribl_addon.gpu import materials, pipeline

    nv = np.linspace(0.0, 1.0, 1001)
    skipped = 0
    for r in np.linspace(0.0, 1.0, 101):
        mat = MaterialData("GLOSSY", roughness=float(r))
        if ggx_fit.uses_fit(float(r), False):
            lowest = float(np.clip(r + ggx_fit.params(np.full(nv.shape, r), nv)[:, :2], 0.0, 1.0).min())
        else:
            lowest = float(r)
        skip = materials.glossy_skips_level0(mat)
        defined = any(d[0] == "GGX_NO_LEVEL0" for d in materials.mesh_spec(mat).defines)
        assert skip == defined, r
        # never left out where a lookup reads level 0 (k = 0 for roughness <= 0.1), and left out
        # wherever every lookup stays LEVEL0_MARGIN above it
        assert not skip or lowest > ggx.ROUGHNESS_LEVELS[1], (r, lowest)
        assert skip or lowest <= ggx.ROUGHNESS_LEVELS[1] + materials.LEVEL0_MARGIN + 1e-6, (r, lowest)
        skipped += skip
    # every roughness above ~0.31 (issue 27's 0.2 and 0.3 rows of the fit read down to 0.05 / 0.1;
    # before them: every roughness above ~0.11), Blender's default 0.5 among them
    assert skipped >= 65
    assert materials.glossy_skips_level0(MaterialData("GLOSSY", roughness=0.5))
    tex = MaterialData("GLOSSY", roughness=0.5, graph=nodegraph.image_inputs({"roughness": (TextureRef("img"), "R")}))
    assert not materials.glossy_skips_level0(tex)
    assert not materials.glossy_skips_level0(MaterialData("GLASS", glass_roughness=0.5))
