"""Issue 3: on the GPU, filtering the *encoded* RGBE8 texels (the hardware bilinear filter on
the RGBA8 atlas, then decode: PROBE_RGBE_NAIVE_FILTER, tests/bench only) is far worse than
the engine's decode-then-filter probe_radiance on a probe with sharp edges (the report's
exponent-toggling problem). test_probe_rgbe.py shows the same in numpy.

The probe: a latlong image that is A where (y > 0) == (z > 0) and B elsewhere. On the +X
face of its cube the two edges (y = 0 and z = 0) are a horizontal and a vertical line through
the face centre, between texel rows / columns n/2 - 1 and n/2; the latlong (8n x 4n) is fine
enough that the cube texels next to the edges are pure A or B, so the edges are one texel
sharp. Directions sample +/- 3 texels around the face centre at sub-texel offsets (both edges
and their crossing, far from the face's borders, where the naive atlas filter has no seams).

Both GPU paths are compared with cubemap.sample_cube (fp64 bilinear) of the cube read back
from the GPU and decoded in numpy, and the default also with the exact (unquantised) cube.
The naive path is also modelled in fp64 (sample_cube of the encoded texels, then
rgbe.filter_encoded_naive's decode): what a GPU with an exact filter would give. llvmpipe's
filter of an RGBA8 texture returns 8-bit results (the blended exponent is rounded to about an
integer: measured 4.98 where the fp64 model gives 5.91, a quarter texel into a 1 -> 1000
edge), so on llvmpipe the naive path is even worse than the model; the assertions hold for
both.
"""
from __future__ import annotations

import numpy as np

from hdribl_addon.core import cubemap, probe_io, rgbe
from hdribl_addon.core.scene_data import ProbeRequest

N = 32  # cube size
# (name, A, B): a bright edge, and two where the exponent toggles at 1.0 = 2^0
CASES = (
    ("1->1000", (1.0, 0.9, 0.8), (1000.0, 700.0, 500.0)),
    ("0.9->1.1", (0.9, 0.9, 0.9), (1.1, 1.1, 1.1)),
    ("0.99->1.01", (0.99, 0.99, 0.99), (1.01, 1.01, 1.01)),
)
BOUND = 0.5 / 128  # RGBE8 decode error relative to the texel's largest channel (0.39 %)


def edge_latlong(a, b, n: int = N) -> np.ndarray:
    h, w = 4 * n, 8 * n
    d = cubemap.equirect_texel_dirs(h, w)
    img = np.where(((d[..., 1] > 0) == (d[..., 2] > 0))[..., None], np.asarray(a), np.asarray(b))
    return img.astype(np.float32)


def edge_dirs(n: int = N, k: int = 3, m: int = 61) -> np.ndarray:
    """m x m directions on the +X face, s and t within k texels of the face centre; the
    offsets (step 2k / (m - 1) texels, m odd) fall at many sub-texel positions."""
    c = 0.5 + np.linspace(-k, k, m) / n
    s, t = np.meshgrid(c, c)
    d = cubemap.normalize(cubemap.face_st_to_dir(0, s, t)).reshape(-1, 3)
    return d.astype(np.float32).astype(np.float64)  # what the GPU gets


def _read_rgbe8_cube(probe) -> np.ndarray:
    import gpu  # noqa: F401

    buf = probe.cube.read()
    n = probe.cube.width
    buf.dimensions = n * 6 * n * 4
    q = np.asarray(buf, dtype=np.float64).reshape(6 * n, n, 4)
    if q.max() <= 1.0:  # normalised floats
        q = np.round(q * 255.0)
    return q.reshape(6, n, n, 4)


def edge_errors(n: int = N) -> dict:
    """For each case: errors of the default and the naive GPU path. Inside a GPU context."""
    from hdribl_addon.gpu import probe_gpu

    d = edge_dirs(n)
    out = {}
    for name, a, b in CASES:
        img = probe_io.ProbeImage(pixels=edge_latlong(a, b, n), path=f"synthetic edge {name}")
        p = probe_gpu.GPUProbe(img, ProbeRequest(path=img.path, storage="RGBE8", cube_size=n))
        q = _read_rgbe8_cube(p)
        decoded = rgbe.decode(q, 8)
        exact_cube = cubemap.cube_from_equirect(img.pixels.astype(np.float64), n)
        ref = cubemap.sample_cube(decoded, d)  # fp64 bilinear of the decoded texels
        exact = cubemap.sample_cube(exact_cube, d)
        good = probe_gpu.evaluate(p, d).astype(np.float64)
        naive = probe_gpu.evaluate(p, d, naive_filter=True).astype(np.float64)
        blend = cubemap.sample_cube(q, d)  # bilinear of the encoded texels, fp64 weights
        model = rgbe.filter_encoded_naive(blend[None], np.ones((1, len(d))), 8)
        peak = float(np.max(b))
        norm = ref.max(-1)
        # samples whose footprint holds both A and B texels (the edge itself)
        qa, qb = rgbe.quantize(np.asarray(a), "RGBE8"), rgbe.quantize(np.asarray(b), "RGBE8")
        straddle = (np.abs(ref - qa).max(-1) > 1e-4 * peak) & (np.abs(ref - qb).max(-1) > 1e-4 * peak)
        e_good = np.abs(good - ref).max(-1) / norm
        e_naive = np.abs(naive - ref).max(-1) / norm
        e_model = np.abs(model - ref).max(-1) / norm
        out[name] = dict(
            samples=int(len(d)), straddling=int(straddle.sum()),
            # the cube really is sharp: texels next to the edges are pure A or B
            cube_pure=bool(np.all(np.isclose(exact_cube[0], a).all(-1) | np.isclose(exact_cube[0], b).all(-1))),
            cube_vs_core=float(np.abs(decoded - rgbe.quantize(exact_cube, "RGBE8")).max()),
            default_vs_decoded_max=float(e_good.max()),
            # float rounding: weights in fp32 times the contrast |B - A|, against the peak
            default_vs_decoded_abs_over_peak=float((np.abs(good - ref).max(-1) / peak).max()),
            default_vs_exact_over_bound=float((np.abs(good - exact).max(-1) / (BOUND * exact.max(-1) + 1e-5 * peak)).max()),
            naive_vs_decoded_max=float(e_naive.max()),
            naive_vs_decoded_median_at_edge=float(np.median(e_naive[straddle])),
            naive_vs_decoded_min_at_edge=float(e_naive[straddle].min()),
            naive_vs_decoded_median_flat=float(np.median(e_naive[~straddle])),
            naive_finite=bool(np.isfinite(naive).all()),
            naive_fp64_model_max=float(e_model.max()),
            naive_fp64_model_median_at_edge=float(np.median(e_model[straddle])),
        )
    return out


def test_gpu_naive_rgbe_filter_is_worse_on_sharp_edges(gpu_run):
    errs = gpu_run(edge_errors)
    for name, e in errs.items():
        print(name, {k: (round(v, 6) if isinstance(v, float) else v) for k, v in e.items()})
    for name, e in errs.items():
        assert e["cube_pure"] and e["cube_vs_core"] == 0.0, (name, e)
        assert e["straddling"] > 1000 and e["naive_finite"], (name, e)
        # the default: the decoded texels filtered in fp32 == the fp64 reference up to rounding,
        # and within the RGBE8 quantisation bound (0.39 %) of the exact cube
        # measured 1e-6 (1->1000) and 0 (others); bound 4x (was 1e-5)
        assert e["default_vs_decoded_abs_over_peak"] < 4e-6, (name, e)
        # the analytic RGBE8 bound; measured 0.43-0.54 of it
        assert e["default_vs_exact_over_bound"] <= 1.0, (name, e)
        # away from the edge (one exponent under the footprint) the naive path is also right:
        # measured 0.0 (was < 1e-4)
        assert e["naive_vs_decoded_median_flat"] < 1e-6, (name, e)
    big = errs["1->1000"]
    assert big["default_vs_decoded_max"] < 1.5e-5, big  # measured 4e-6 (was 1e-3)
    # the naive path at the 1 -> 1000 edge: off by far more than 20 % almost everywhere
    # (measured median 0.916, max 0.981, min 0.471; fp64 model 0.933, 0.980)
    assert big["naive_vs_decoded_median_at_edge"] > 0.5 and big["naive_vs_decoded_max"] > 0.9, big
    assert big["naive_vs_decoded_min_at_edge"] > 0.2, big
    assert big["naive_fp64_model_median_at_edge"] > 0.5 and big["naive_fp64_model_max"] > 0.9, big
    # exponent toggling at a power of two: a visible error, >> the 0.39 % of RGBE8 itself
    # (measured naive max 0.45 / 0.49, fp64 model 0.026 / 0.058, i.e. > 6.7 x BOUND)
    for name in ("0.9->1.1", "0.99->1.01"):
        e = errs[name]
        assert e["default_vs_decoded_max"] < 1e-6, (name, e)  # measured 0.0 (was 1e-5)
        assert e["naive_vs_decoded_max"] > 5 * BOUND and e["naive_fp64_model_max"] > 5 * BOUND, (name, e)
