"""Diffuse irradiance (core/sh.py, core/irradiance.py, shaders/probe_irradiance.glsl):
white furnace, a single bright texel vs the analytic SH9 response, deringing, SH9 vs
brute-force fp64 convolution on every shipped probe, rotation, and the GPU's answer."""
from __future__ import annotations

import glob
import os

import numpy as np
import pytest

from hdribl_addon.core import cubemap, irradiance as ir, probe_io, sh
from hdribl_addon.core.scene_data import ProbeRequest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED = sorted(glob.glob(os.path.join(ROOT, "probes", "*.exr")))
DIRS = cubemap.normalize(np.random.default_rng(11).normal(size=(2000, 3)))


@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (32, 64), (512, 1024)])
def test_white_furnace_sh9(shape):
    L = sh.project_equirect(np.ones(shape + (3,)))
    assert abs(L[0, 0] - 2.0 * np.sqrt(np.pi)) < 1e-12 and np.abs(L[1:]).max() < 1e-12
    assert np.abs(sh.irradiance(L, DIRS) - np.pi).max() < 1e-12
    window, _ = sh.deringing_window(L)
    assert np.all(window == 1.0)


def test_white_furnace_convolution_and_brute_force():
    img = np.ones((64, 128, 3))
    assert np.abs(ir.brute_force(img, DIRS) - np.pi).max() < 1e-3  # texel-centre quadrature
    cube = ir.convolution_cube(img)
    assert np.abs(cube - np.pi).max() < 2e-3
    assert np.abs(ir.reduce_latlong(np.ones((512, 1024, 3)), 64, 128) - 1.0).max() < 1e-12


def test_projection_matches_texel_quadrature():
    img = probe_io.load_probe(SHIPPED[0]).pixels
    a, b = sh.project_equirect(img), sh.project_equirect_direct(img)
    assert np.abs(a - b).max() / np.abs(b).max() < 1e-4


def test_rh_matrix_form_matches_basis_form():
    L = np.random.default_rng(2).normal(size=(9, 3))
    assert np.allclose(sh.irradiance(L, DIRS), sh.irradiance_rh(L, DIRS), rtol=0, atol=2e-5 * np.abs(L).max())


def test_single_bright_texel_vs_analytic_sh9():
    """One texel of radiance P in a black probe: L_lm = P dω Y_lm(ω0) (analytic), and the SH9
    irradiance of a directional light relative to its exact peak: 1.0625 towards it, 0.09375
    at the horizon, minimum -0.0396 (R&H's known ringing)."""
    h, w = 256, 512
    img = np.zeros((h, w, 3))
    r, c = 70, 300
    img[r, c] = 1000.0
    sa = cubemap.equirect_solid_angles(h, w)[r, 0]
    w0 = cubemap.equirect_texel_dirs(h, w)[r, c]
    L = sh.project_equirect(img)
    analytic = np.outer(sh.basis(w0), [1000.0 * sa] * 3)
    assert np.abs(L - analytic).max() < 1e-3 * np.abs(analytic).max()
    peak = 1000.0 * sa
    cos = np.linspace(-1, 1, 2001)
    perp = cubemap.normalize(np.cross(w0, [0.0, 0.0, 1.0]))
    n = cos[:, None] * w0 + np.sqrt(1 - cos * cos)[:, None] * perp
    e = sh.irradiance(L, n)[:, 0] / peak
    assert abs(e[-1] - 1.0625) < 2e-3 and abs(e[1000] - 0.09375) < 2e-3 and abs(e.min() + 0.0396) < 1e-3
    exact = ir.brute_force(img, n)[:, 0] / peak
    assert abs(exact[-1] - 1.0) < 1e-5 and abs(exact[1000]) < 1e-2 and exact.min() >= 0
    # deringing: the windowed reconstruction is >= 0 everywhere and still peaks at the light
    window, cutoff = sh.deringing_window(L)
    assert 3.0 <= cutoff < 13.0 and window[1] < 1.0
    ew = sh.irradiance(L, cubemap.cube_texel_dirs(48).reshape(-1, 3), window)
    assert ew.min() >= -1e-9 * peak
    assert np.argmax(sh.irradiance(L, n, window)[:, 0]) == len(cos) - 1


def test_rotation_of_sh_matches_rotated_probe():
    img = ir.reduce_latlong(probe_io.load_probe(SHIPPED[3]).pixels, 64, 128)
    a = 0.7
    rot = ir.sh9(img, a)
    e_rot = sh.basis(DIRS) @ rot["coeffs"]
    e_ref = sh.basis(cubemap.rotate_z(DIRS, a)) @ ir.sh9(img)["coeffs"]
    assert np.abs(e_rot - e_ref).max() < 1e-9 * np.abs(e_ref).max()


def _report(path):
    img = probe_io.load_probe(path).pixels
    data = ir.sh9(img)
    return ir.error_report(img, data, ir.convolution_cube(img), count=512)


def test_sh9_vs_brute_force_on_every_shipped_probe(capsys):
    """Measured (printed with -s; the closing note lists them). Bounds are loose upper
    limits of what was measured: SH9 is a 9-coefficient approximation of a sun-lit sky."""
    rows = []
    for path in SHIPPED:
        r = _report(path)
        rows.append((os.path.basename(path), r))
        assert r["sh9_raw"]["mean_of_mean"] < 0.15 and r["sh9_windowed"]["mean_of_mean"] < 0.15
        assert r["convolution"]["mean"] < 0.02, r["convolution"]
    with capsys.disabled():
        for name, r in rows:
            print(f"\n{name:14s}" + "".join(f" {k}: mean {v['mean']:.4f} max {v['max']:.3f} (of mean E: {v['mean_of_mean']:.4f}/{v['max_of_mean']:.3f})"
                                           for k, v in r.items()))


def _gpu_irradiance(path, rotation):
    from hdribl_addon.gpu import probe_gpu

    img = probe_io.load_probe(path)
    p = probe_gpu.GPUProbe(img, ProbeRequest(path=path, cube_size=64, rotation=rotation))
    out = {}
    for method in ("SH9", "CONVOLUTION"):
        p.ensure_irradiance(method)
        out[method] = (probe_gpu.evaluate(p, DIRS, irradiance=True).astype(np.float64), p.irradiance_data, p.info)
    return img.pixels, out


@pytest.mark.parametrize("rotation", [0.0, 1.1])
def test_gpu_probe_irradiance_matches_core(gpu_run, rotation):
    path = [p for p in SHIPPED if "courtyard" in p][0]
    px, out = gpu_run(_gpu_irradiance, path, rotation)
    g_sh, data, info = out["SH9"]
    assert np.abs(g_sh - np.maximum(sh.basis(DIRS) @ data["coeffs"], 0)).max() < 1e-5 * g_sh.max()
    g_cv, data_cv, _ = out["CONVOLUTION"]
    assert np.abs(g_cv - cubemap.sample_cube(data_cv["cube"], DIRS)).max() < 1e-5 * g_cv.max()
    ref = ir.brute_force(ir.reduce_latlong(px, 128, 256), cubemap.rotate_z(DIRS, rotation))
    assert np.median(ir.relative_error(g_cv, ref)) < 0.01
    assert np.median(ir.relative_error(g_sh, ref)) < 0.1
    assert info["irradiance"]["method"] == "SH9" or info["irradiance"]["method"] == "CONVOLUTION"


def _gpu_furnace():
    from hdribl_addon.gpu import probe_gpu

    img = probe_io.ProbeImage(pixels=np.ones((8, 16, 3), np.float32), path="furnace")
    out = {}
    for st in ("FP32", "FP16", "RGBE16", "RGBE8"):
        p = probe_gpu.GPUProbe(img, ProbeRequest(path="furnace", storage=st, cube_size=16))
        res = {"radiance": probe_gpu.evaluate(p, DIRS)}
        for m in ("SH9", "CONVOLUTION"):
            p.ensure_irradiance(m)
            res[m] = probe_gpu.evaluate(p, DIRS, irradiance=True)
        out[st] = res
    return out


def test_gpu_white_furnace_every_storage(gpu_run):
    for st, res in gpu_run(_gpu_furnace).items():
        tol = 0.0040 if st == "RGBE8" else 1e-4
        assert np.abs(res["radiance"] - 1.0).max() < tol, st
        assert np.abs(res["SH9"] - np.pi).max() < 1e-5, st
        assert np.abs(res["CONVOLUTION"] - np.pi).max() < 2e-3, st
