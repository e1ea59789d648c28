"""The fp64 node-graph evaluator (core/nodegraph.py, core/node_ops.py) against Cycles in the same
process, on every case of tests/node_cases.py: the emission planes side by side in one render at
1 spp (Cycles' emission is noise-free and its point-sampling pixel filter reads the pixel centre,
so a case matches to float precision where our formulas are Cycles'). What the bridge makes of
Blender's nodes is what is evaluated, so this checks the translation too."""
from __future__ import annotations

import numpy as np
import pytest

import scenes.cycles_reference as cr
import node_cases as nc

HDRI = "forest.exr"


@pytest.fixture(scope="module")
def cycles_grid(addon):
    scene, tiles = nc.grid_scene(HDRI, nc.CASES)
    ref = cr.render_cycles_reference(scene, 1, scene.render.resolution_x, scene.render.resolution_y)
    return {name: (np.asarray(ref, np.float64)[rs, cs], mat) for name, (mat, (rs, cs)) in tiles.items()}


@pytest.mark.parametrize("name", list(nc.CASES))
def test_fp64_graph_is_what_cycles_renders(cycles_grid, name):
    cycles, mat = cycles_grid[name]
    err = nc.errors(cycles, nc.reference(mat))
    wrong = float((err > 1e-3).mean())
    print(f"\nCYCLES {name}: median {np.median(err):.1e}, p99 {np.percentile(err, 99):.1e}, max {err.max():.1e}, "
          f"> 1e-3: {wrong:.3%}")
    # measured (Blender 5.0.1 Cycles, 101 cases): median <= 3.8e-7 (Wrap), max <= 8.3e-5 (Wrap,
    # Divide, Pingpong: fp32 quotients near a jump), no pixel above 1e-3 (one case per render
    # instead: max 2.1e-4, one vector_WRAP pixel of 1024 at 2.2e-3, at a wrap). Bounds: median
    # 2e-6 (5x), max 5e-4 (6x), edge cases 2 % of the pixels above 1e-3.
    case = nc.CASES[name]
    if case.tol is not None:  # Bump at Blender's filter width: Cycles' own finite differences
        assert err.max() <= case.tol
        return
    assert np.median(err) <= 2e-6
    if case.edges:
        assert wrong <= 0.02
    else:
        assert err.max() <= 5e-4
