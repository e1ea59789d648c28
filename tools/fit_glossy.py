"""Fit core/ggx_fit.py's FIT_TABLE (the GLOSSY_FIT two-lookup model) in fp64 and print it.

For every (roughness, n·v) cell of the table: random frames on the fitting probes (Blender's
bundled HDRIs, reduced to 64 x 128), the exact normalised GGX lobe average as the target
(ggx_fit.lobe_average), the candidates' lookups read from ggx.prefilter maps at a 0.05 roughness
grid (the GPU prefilter's fp64 twin), the grid search of ggx_fit.search.

    python3 scripts/blender_env.py run 5.0 -m tools.fit_glossy [--probes forest,interior,studio,sunset]   (repo root)

The rows --rows (0.3 ... 1.0) are fitted upwards from an identity row at the first (issue 13's
table), then --low-rows (0.3, 0.2) downwards from the second, each cell kept close to the row
above, and the identity row moves one step below the last (0.1): issue 27's grazing-angle rows. The defaults
print core/ggx_fit.py's FIT_TABLE (~6 minutes on the loaded 2-core machine).
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from hdribl_addon.core import cubemap, ggx, ggx_fit, irradiance
from scenes import cycles_reference as cr

GRID = np.round(np.arange(0.05, 1.0001, 0.05), 3)
MAP = (64, 128)


def probe_maps(name: str):
    """(prefiltered maps (len(GRID), 64, 128, 3), the 64 x 128 probe) of a bundled HDRI."""
    src = cr.load_hdri(cr.bundled_hdri(name + ".exr"))
    chain = ggx.latlong_chain(src)
    dirs = cubemap.equirect_texel_dirs(*MAP).reshape(-1, 3)
    maps = np.stack([ggx.prefilter(chain, dirs, r).reshape(MAP + (3,)) for r in GRID])
    return maps, irradiance.reduce_latlong(src, *MAP)


def read_maps(maps, d):
    u, v = cubemap.dir_to_equirect_uv(d.reshape(-1, 3))
    return np.stack([ggx._bilinear(m, u, v) for m in maps]).reshape((len(maps),) + d.shape[:-1] + (3,))


def format_table(table: np.ndarray, note: str) -> str:
    """FIT_TABLE as core/ggx_fit.py holds it: one row per roughness, two cells a line."""
    out = [f"FIT_TABLE = (  # {note}"]
    for rough, row in zip(ggx_fit.FIT_ROUGHNESS, table):
        cells = ["(" + ", ".join(f"{x:.2f}" for x in c) + ")" for c in row]
        out.append(f"    (  # roughness {rough}")
        out += ["        " + ", ".join(cells[k:k + 2]) + "," for k in range(0, len(cells), 2)]
        out.append("    ),")
    return "\n".join(out + [")"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--probes", default="forest,interior,studio,sunset")
    ap.add_argument("--frames", type=int, default=96, help="random frames per probe and cell")
    ap.add_argument("--nv-bins", type=int, default=ggx_fit.FIT_NV)
    ap.add_argument("--span", type=float, default=ggx_fit.FIT_SPAN)
    ap.add_argument("--rows", default=",".join(str(r) for r in ggx_fit.FIT_ROUGHNESS[ggx_fit.FIT_LOW:]),
                    help="roughness rows fitted upwards, each cell kept close to the row below; the first is the "
                    "split sum's identity while they are fitted")
    ap.add_argument("--low-rows", default=",".join(str(r) for r in ggx_fit.FIT_ROUGHNESS[ggx_fit.FIT_LOW:0:-1]),
                    help="rows fitted downwards afterwards, the first of them from the second of --rows, each kept "
                    "close to the row above (the grazing-angle rows of issue 27: the first of --rows is refitted "
                    "and the identity row moves one step below the last)")
    args = ap.parse_args(argv)
    # the table to print
    ggx_fit.FIT_NV, ggx_fit.FIT_SPAN = args.nv_bins, args.span
    up = tuple(float(r) for r in args.rows.split(","))
    low = tuple(float(r) for r in args.low_rows.split(",")) if args.low_rows else ()
    probes = [probe_maps(p) for p in args.probes.split(",")]
    nb = ggx_fit.FIT_NV
    table = {up[0]: np.tile(np.asarray(ggx_fit.IDENTITY, np.float64), (nb, 1))}

    def fit_row(rough, above, seed0):
        sel = np.nonzero(np.abs(GRID - rough) <= ggx_fit.FIT_SPAN + 1e-9)[0]
        row = np.zeros((nb, 5))
        for j in reversed(range(nb)):
            t0 = time.time()
            rng = np.random.default_rng(seed0 + j)
            ps, ts = [], []
            for maps, img in probes:
                v, n = ggx_fit.random_frames((j / nb, (j + 1) / nb), args.frames, rng)
                ts.append(ggx_fit.lobe_average(img, v, n, rough))
                r = v - 2.0 * np.sum(n * v, -1, keepdims=True) * n
                d = np.stack([ggx_fit.toward_normal(r, n, t) for t in ggx_fit.FIT_T])
                ps.append(read_maps(maps[sel], d))
            prev = above[j] if j == nb - 1 else 0.5 * (above[j] + row[j + 1])
            err, params = ggx_fit.search(np.concatenate(ps, 2), np.concatenate(ts), GRID[sel] - rough, prev)
            row[j] = params
            print(f"# roughness {rough} n.v bin {j}: mean error {err:.4f} {np.round(params, 3)} [{time.time() - t0:.1f} s]",
                  file=sys.stderr, flush=True)
        return row

    for i, rough in enumerate(up[1:], 1):  # upwards, each row kept close to the one below
        table[rough] = fit_row(rough, table[up[i - 1]], 1000 * i)
    above = up[0]
    for k, rough in enumerate(low):  # downwards from the identity row, each close to the one above
        table[rough] = fit_row(rough, table[up[1]] if k == 0 else table[above], 90000 + 1000 * k)
        above = rough
    rows = tuple(sorted(table))
    if low:  # the identity row moves below the lowest fitted one
        rows = (round(low[-1] - (up[1] - up[0]), 3),) + rows
        table[rows[0]] = np.tile(np.asarray(ggx_fit.IDENTITY, np.float64), (nb, 1))
    ggx_fit.FIT_ROUGHNESS = rows
    print(format_table(np.stack([table[r] for r in rows]),
                       f"fitted on {', '.join(args.probes.split(','))}; {args.frames} frames per probe and cell"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
