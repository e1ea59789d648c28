"""Bench cases of the GGX prefilter (core/ggx.py, shaders/ggx_prefilter_frag.glsl), of the fitted
GLOSSY lobe (core/ggx_fit.py) and of two-interface glass (core/glass.py, shaders/glass_two.glsl).
Imported by bench/cases.py.

    python -m bench --case ggx_prefilter ggx_level_count glass_models glossy_fit

ggx_prefilter    build time of every prefiltered level (what a first glossy render pays) on
                 the GPU and on the CPU, against the probe's cube size (the latlong the
                 levels sample is reduced to core/ggx.py PREFILTER_SOURCE first, so the cost
                 barely depends on it; the rows show it), the GPU's largest
                 difference to the fp64-accumulated CPU levels, and the time of the same
                 levels read from the disk cache (a second Blender session).
ggx_level_count  error of the prefiltered radiance that the shader interpolates linearly in
                 roughness between levels, against P at the exact roughness (core/ggx.py
                 prefilter, same samples), for level sets of 3 to 17 levels (CPU only).
glass_models     frame time of a glass sphere with two interfaces (back-face pass + exit
                 search) against the single interface and a mirror, at the bench size.
glossy_fit       frame time of a rough metal sphere (roughness 0.6, and 0.3 / 0.2: issue 27's
                 grazing-angle rows) with the fitted two-lookup lobe (GLOSSY_FIT) against
                 the split sum and a mirror, and both's fp64 error against the exact GGX
                 integral on the Cycles test's rough metals and courtyard at 0.3.
"""
from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

from bench.lib import case

CUBE_SIZES = (64, 256, 1024)
LEVEL_SETS = {
    3: (0.0, 0.5, 1.0),
    5: (0.0, 0.25, 0.5, 0.75, 1.0),
    9: None,  # core/ggx.py ROUGHNESS_LEVELS (the engine's)
    17: tuple(np.round(np.linspace(0.0, 1.0, 17), 4)),
}


def _forest() -> str:
    import bpy

    return os.path.join(bpy.utils.system_resource("DATAFILES", path="studiolights/world"), "forest.exr")


@case("ggx_prefilter")
def ggx_prefilter(ctx):
    """Every prefiltered level of 'forest', per cube size: GPU and CPU build ms (medians of
    ``--repeat``, each from an empty disk cache), GPU vs CPU max relative difference, and the
    disk-cache read ms."""
    from hdribl_addon.core import ggx, probe_store
    from hdribl_addon.core.scene_data import ProbeRequest
    from hdribl_addon.gpu import probe_gpu

    path = _forest()
    all_r = list(ggx.ROUGHNESS_LEVELS[1:])
    old = os.environ.get("HDRIBL_CACHE_DIR")
    rows = {}
    try:
        for size in CUBE_SIZES:
            image, _ = probe_store.load(path, "AUTO", size)
            req = ProbeRequest(path=path, cube_size=size)

            def build(method, cache_dir):
                os.environ["HDRIBL_CACHE_DIR"] = cache_dir
                p = probe_gpu.GPUProbe(image, req)
                probe_gpu.evaluate(p, np.array([[0.0, 0.0, 1.0]]))  # the cube build finished first
                t = time.perf_counter()
                p.ensure_glossy(all_r, method)
                probe_gpu.evaluate(p, np.array([[0.0, 0.0, 1.0]]))  # the GPU finished
                return (time.perf_counter() - t) * 1e3, p

            build("GPU", tempfile.mkdtemp())  # warm-up: shader compilation
            gpu_ms = statistics.median(build("GPU", tempfile.mkdtemp())[0] for _ in range(ctx.repeat))
            cpu_ms, cpu = build("CPU", tempfile.mkdtemp())
            warm = tempfile.mkdtemp()
            _ms, gpu = build("GPU", warm)
            disk_ms = statistics.median(build("GPU", warm)[0] for _ in range(ctx.repeat))
            a, b = gpu._pref_atlas, cpu._pref_atlas
            m = b.sum(-1) > 0
            diff = float((np.abs(a - b).sum(-1)[m] / b.sum(-1)[m]).max())
            rows[f"cube_{size}"] = dict(chain_level0=list(gpu._pref_chain[0].shape[:2]), gpu_ms=round(gpu_ms, 1),
                                        cpu_ms=round(cpu_ms, 1), cpu_over_gpu=round(cpu_ms / gpu_ms, 1),
                                        disk_ms=round(disk_ms, 1), gpu_vs_cpu_max_rel=diff)
    finally:
        if old is None:
            os.environ.pop("HDRIBL_CACHE_DIR", None)
        else:
            os.environ["HDRIBL_CACHE_DIR"] = old
    first = rows[f"cube_{CUBE_SIZES[-1]}"]
    return dict(ms=first["gpu_ms"], ref_ms=first["cpu_ms"], rows=rows)


@case("ggx_level_count", gpu=False)
def ggx_level_count(ctx):
    """Median / max relative error of the interpolated P(d, r) over roughness 0.05 .. 0.95 (19
    values, 64 random directions, 'forest'), per number of levels."""
    from hdribl_addon.core import cubemap, ggx, probe_io

    chain = ggx.latlong_chain(probe_io.load_probe(_forest()).pixels)
    d = cubemap.normalize(np.random.default_rng(7).normal(size=(64, 3)))
    memo = {}

    def p(r):
        r = round(float(r), 4)
        if r not in memo:
            memo[r] = chain_lookup(d) if r == 0.0 else ggx.prefilter(chain, d, r)
        return memo[r]

    def chain_lookup(dirs):  # roughness 0: the radiance itself (chain level 0)
        u, v = cubemap.dir_to_equirect_uv(dirs)
        return ggx._bilinear(chain[0], u, v)

    t = time.perf_counter()
    test_r = np.round(np.arange(0.05, 1.0, 0.05), 4)
    rows = {}
    for count, levels in LEVEL_SETS.items():
        levels = ggx.ROUGHNESS_LEVELS if levels is None else levels
        errs = []
        for r in test_r:
            k = int(np.searchsorted(levels, r, side="left")) - 1
            k = min(max(k, 0), len(levels) - 2)
            f = (r - levels[k]) / (levels[k + 1] - levels[k])
            got = (1 - f) * p(levels[k]) + f * p(levels[k + 1])
            exact = p(r)
            errs.append(np.median(np.abs(got - exact).sum(-1) / exact.sum(-1)))
        rows[f"levels_{count}"] = dict(median_err=round(float(np.median(errs)), 4), max_err=round(float(np.max(errs)), 4),
                                       worst_roughness=float(test_r[int(np.argmax(errs))]))
    return dict(ms=(time.perf_counter() - t) * 1e3, ref_ms=None, rows=rows)


def _sphere_times(ctx, mats: dict, setup=None) -> dict:
    """Median full-frame wall ms per row of a sphere filling ~a third of the frame
    (bench.aa.mirror_sphere_frame, AA off) with each row's material (one Pipeline each): every
    row warmed once, then ``--repeat`` rounds that run every row once. ``setup(name)``, if
    given, is a context manager around each of that row's renders."""
    import contextlib
    from dataclasses import replace

    from bench.aa import mirror_sphere_frame
    from hdribl_addon.core.antialias import AASettings
    from hdribl_addon.core.scene_data import InstanceData
    from hdribl_addon.gpu.pipeline import Pipeline

    frames = {}
    for name, mat in mats.items():
        f = mirror_sphere_frame(ctx.width, ctx.height, AASettings("NONE", 1))
        inst = f.instances[0]
        frames[name] = (Pipeline(), replace(f, instances=[InstanceData(inst.mesh_key, inst.matrix, (mat,))]))

    def render(name):
        pipe, frame = frames[name]
        with (setup(name) if setup else contextlib.nullcontext()):
            t = time.perf_counter()
            pipe.render(frame, read_hdr=False)
            return (time.perf_counter() - t) * 1e3

    for name in frames:
        render(name)  # warm: shaders, targets, probe
    times = {k: [] for k in frames}
    for _ in range(ctx.repeat):
        for name in frames:
            times[name].append(render(name))
    return {k: statistics.median(v) for k, v in times.items()}


@case("glass_models")
def glass_models(ctx):
    """Full frame (scene + post + display read-back) of a glass sphere filling ~a third of the
    frame: two interfaces, single interface, mirror; wall ms medians of ``--repeat`` rounds
    that run every row once, and the ratios to the mirror."""
    from hdribl_addon.core.scene_data import MaterialData

    ms = _sphere_times(ctx, {"two_interface": MaterialData("GLASS"), "single": MaterialData("GLASS", glass_model="SINGLE"),
                             "mirror": MaterialData("MIRROR")})
    rows = {k: dict(ms=round(v, 1), over_mirror=round(v / ms["mirror"], 2)) for k, v in ms.items()}
    rows["two_interface"]["over_single"] = round(ms["two_interface"] / ms["single"], 2)
    return dict(ms=ms["two_interface"], ref_ms=None, rows=rows)


@case("glossy_fit")
def glossy_fit(ctx):
    """A rough metal sphere (roughness 0.6; and 0.3 / 0.2, the fit's grazing-angle rows of issue
    27, rows ``*_0.3`` / ``*_0.2``) with the fitted two-lookup lobe (GLOSSY_FIT, core/ggx_fit.py) against the
    split sum's one lookup (the fit switched off for the split_sum rows) and a mirror: full frame
    wall ms, medians of ``--repeat`` rounds that run every row once, the ratios; and the specular
    layer's fp64 error against the exact GGX integral on the GLOSSY Cycles test's rough metals
    and courtyard at 0.3 (glossy_errors below, every 12th pixel; --quick: 0.6 only, every 36th;
    tools/measure_glossy_fit.py prints the same for every case and probe)."""
    import contextlib

    from hdribl_addon.core.scene_data import MaterialData
    from hdribl_addon.gpu import materials

    metal = MaterialData("GLOSSY", (0.9, 0.9, 0.9), 1.5, roughness=0.6, metallic=1.0)
    metal3 = MaterialData("GLOSSY", (0.9, 0.9, 0.9), 1.5, roughness=0.3, metallic=1.0)
    metal2 = MaterialData("GLOSSY", (0.9, 0.9, 0.9), 1.5, roughness=0.2, metallic=1.0)

    @contextlib.contextmanager
    def split_sum(name):
        real = materials.glossy_fit
        if name.startswith("split_sum"):
            materials.glossy_fit = lambda material: False  # the split sum's variant
        try:
            yield
        finally:
            materials.glossy_fit = real

    ms = _sphere_times(ctx, {"fit": metal, "split_sum": metal, "fit_0.3": metal3, "split_sum_0.3": metal3,
                             "fit_0.2": metal2, "split_sum_0.2": metal2, "mirror": MaterialData("MIRROR")}, split_sum)
    base = lambda k: "split_sum" + k[k.index("_0."):] if "_0." in k else "split_sum"  # noqa: E731
    rows = {k: dict(ms=round(v, 1), over_split_sum=round(v / ms[base(k)], 2)) for k, v in ms.items()}
    cases = [c for c in GLOSSY_CASES
             if c[0] in (("metal_0.6",) if ctx.quick else ("metal_0.3", "metal_0.3_courtyard", "metal_0.45", "metal_0.6"))]
    for c in cases:
        for label, (med, p90, ratio) in glossy_errors(c, 36 if ctx.quick else 12).items():
            rows[f"{c[0]}_{label.replace(' ', '_')}"] = dict(median_err=round(med, 4), p90_err=round(p90, 4),
                                                             ratio=round(ratio, 4))
    return dict(ms=ms["fit"], ref_ms=ms["split_sum"], rows=rows)


# The fitted two-lookup lobe's fp64 error on the GLOSSY Cycles test's spheres: the specular layer
# (DFG albedo times the lookups, read from the GPU's prefiltered levels' fp64 twin
# ggx.prefiltered_lookup) against the exact GGX integral over the probe (ggx.specular_reference,
# which matches Cycles at 1.05-1.7 % median). (name, hdri, roughness, F0):
# tests/test_glossy_cycles.py's spheres (a dielectric's F0 0.04), and courtyard at 0.3 (issue 27)
GLOSSY_CASES = [("metal_0.3", "forest.exr", 0.3, (0.95, 0.64, 0.54)),
                ("metal_0.3_courtyard", "courtyard.exr", 0.3, (0.9, 0.9, 0.9)),  # tests/test_glossy_grazing.py
                ("metal_0.45", "courtyard.exr", 0.45, (0.95, 0.95, 0.95)),
                ("metal_0.6", "city.exr", 0.6, (0.9, 0.9, 0.9)),
                ("dielectric_0.15", "forest.exr", 0.15, (0.04, 0.04, 0.04)),
                ("dielectric_0.5", "city.exr", 0.5, (0.04, 0.04, 0.04))]
GLOSSY_SIZE = 96


def glossy_errors(case, stride: int) -> dict:
    """{method: (median, p90, ratio)} of one (name, hdri, roughness, F0) case against
    specular_reference, for the split sum and the fit."""
    from hdribl_addon.core import ggx, ggx_fit
    from scenes import cycles_reference as cr

    _name, hdri, rough, f0 = case
    sp = cr.specular_sphere(hdri, rough, f0, GLOSSY_SIZE, stride)
    exact = sp.exact
    lookup = ggx.prefiltered_lookup(sp.chain)
    out = {}
    for label, est in (("split sum", sp.albedo * lookup(sp.r, np.full(len(sp.r), rough))),
                       ("fit", sp.albedo * ggx_fit.radiance(sp.v, sp.n, rough, lookup))):
        e = cr.relative_error(est, exact)
        out[label] = (float(np.median(e)), float(np.percentile(e, 90)), float(est.sum() / exact.sum()))
    return out
