"""Node graphs on the GPU against their fp64 twin (tests/node_cases.py: the emission plane, each
case's graph as Blender's nodes, translated by the bridge; core/nodegraph.py evaluate): every
Mix blend, the Math and Vector Math operations, every Image Texture interpolation and
extension, the colour adjustments, Clamp, Map Range, Color Ramp, RGB Curves, Mapping with a
linked rotation, colour attributes and a node group, rendered by hdribl and compared per pixel;
no pixel is NaN. And the variants: materials of one shape compile one shader."""
from __future__ import annotations

import bpy
import numpy as np
import pytest

import node_cases as nc
from test_materials_cycles import _hdribl_render_plain

HDRI = "forest.exr"


@pytest.fixture(scope="module", autouse=True)
def _no_anisotropic_filter():
    """Magnified lod-0 reads only (docs/platform.md: the 2x anisotropic default blurs them)."""
    prefs = bpy.context.preferences.system
    saved = prefs.anisotropic_filter
    prefs.anisotropic_filter = "FILTER_0"
    yield
    prefs.anisotropic_filter = saved


@pytest.mark.parametrize("name", list(nc.CASES))
def test_graph_on_the_gpu_is_its_fp64_twin(addon, name):
    scene, mat = nc.scene(HDRI, name)
    ours = _hdribl_render_plain(scene)
    assert np.isfinite(ours).all()
    ref = nc.reference(mat)
    err = nc.errors(ours, ref)
    wrong = float((err > 1e-3).mean())
    print(f"\nGPU {name}: median {np.median(err):.1e}, p99 {np.percentile(err, 99):.1e}, max {err.max():.1e}, "
          f"> 1e-3: {wrong:.3%}")
    # measured (llvmpipe, Blender 5.0.1, 101 cases): median <= 7.2e-7 (Arctan2; 1e-8 .. 1e-7 for
    # most), max <= 6.0e-5 (Logarithm, Divide, Modulo: fp32 quotients), 0 pixels above 1e-3
    # except mapping_linked_rotation (0.49 %, max 1.5e-3: the mip level, see node_cases.py).
    # Bounds: median 3e-6 (4x), max 2e-4 (3x), edge cases 2 % of the pixels above 1e-3 (4x).
    if nc.CASES[name].tol is not None:
        # Bump: its height's differences over 0.01 pixel in fp32, measured max 1.6e-4 (bound 3x)
        assert err.max() <= 5e-4
        return
    assert np.median(err) <= 3e-6
    if nc.CASES[name].edges:
        assert wrong <= 0.02
    else:
        assert err.max() <= 2e-4


def test_materials_of_one_shape_compile_one_shader(addon):
    """Two materials of one graph shape (a Multiply factor over a texture, with other factors and
    another image): one ShaderSpec, one shader compiled for both, each drawn with its own
    constants and image (each picture is its own fp64 twin, and they differ)."""
    from hdribl_addon import bridge
    from hdribl_addon.gpu import materials, shader_lib as sl
    import texture_scenes as ts

    pictures, specs = [], []
    before = sum(1 for spec in sl._shader_cache if spec.name == "hdribl_mesh")
    for k, (img, factor) in enumerate((("A", (0.9, 0.5, 0.2)), ("B", (0.3, 0.8, 1.0)))):
        mat, nt, bsdf, _out = ts.principled(f"hdribl_shape_{k}", base=(0.0, 0.0, 0.0), specular=0.0)
        bsdf.inputs["Emission Strength"].default_value = 2.0
        imgs = nc.images()
        nt.links.new(nc._mix(nt, "MULTIPLY", nc._tex(nt, imgs[img]).outputs["Color"],
                             nc._combine(nt, *factor), 1.0), bsdf.inputs["Emission Color"])
        scene, _plane = ts.plane_scene(HDRI, mat, size=nc.SIZE, name=f"hdribl_shape_scene_{k}")
        ours = _hdribl_render_plain(scene)
        assert np.abs(ours[..., :3] - nc.reference(mat)).max() <= 2e-4 * 2.0  # measured 1.1e-7
        pictures.append(ours)
        specs.append(materials.mesh_spec(bridge.material_data(mat)))
    after = sum(1 for spec in sl._shader_cache if spec.name == "hdribl_mesh")
    assert specs[0] == specs[1] and after - before <= 1
    assert np.abs(pictures[0] - pictures[1]).mean() > 0.05
