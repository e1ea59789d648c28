"""Textured material inputs against Cycles in the same process, and alpha clip against the
background (tests/texture_scenes.py: a plane seen straight down by an orthographic camera;
scenes/cycles_reference.py: the unit sphere). Every material is a Principled BSDF built from
node links, its ``hdribl.brdf`` unset (derived from the nodes, as a user's material is).

- Emission through Mapping nodes: Cycles' emission is noise-free (1 spp with the point pixel
  filter is exact) and its Linear image lookup is bilinear + repeat, what Blender's mipmapped
  texture gives when magnified (lod 0), so the plane must match to float precision.
- A normal-mapped mirror plane (Glossy BSDF, roughness 0 = MIRROR): the image holds a known
  slope field; Cycles at 1 spp is deterministic for a sharp reflection.
- Roughness and metallic textures on a GGX sphere: within the glossy bounds of
  tests/test_glossy_cycles.py.
- Alpha clip: where the texture's alpha is below the threshold the pixel is the background
  exactly (the same render with the plane hidden).
"""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

from scenes import cycles_reference as cr
import texture_scenes as ts
from hdribl_addon.core import textures as core_tex
from test_materials_cycles import SIZE as SPHERE_SIZE, _errors, _hdribl_render_plain, _inner

HDRI = "forest.exr"  # one probe for the whole file (the sphere cases' too): converted once
T = 16  # test images are T x T texels, magnified 4x on the 64 x 64 plane


@pytest.fixture(scope="module", autouse=True)
def _no_anisotropic_filter():
    """docs/platform.md: with the preference's default 2x anisotropic filter lod-0 reads come
    back blurred (the emission plane measured 0.45 % median against Cycles, 4e-8 without)."""
    prefs = bpy.context.preferences.system
    saved = prefs.anisotropic_filter
    prefs.anisotropic_filter = "FILTER_0"
    yield
    prefs.anisotropic_filter = saved


def _smooth_rgba(seed: int, periods=(1, 2)) -> np.ndarray:
    """(T, T, 4) smooth periodic colours in [0.1, 0.9] (repeat-safe), alpha 1."""
    rng = np.random.default_rng(seed)
    c = (np.arange(T) + 0.5) / T
    uu, vv = np.meshgrid(c, c)
    chans = []
    for _ in range(3):
        a, b = rng.uniform(0, 2 * np.pi, 2)
        chans.append(0.5 + 0.2 * np.sin(2 * np.pi * periods[0] * uu + a) + 0.2 * np.cos(2 * np.pi * periods[1] * vv + b))
    return np.stack(chans + [np.ones_like(uu)], -1)


def _rel(a, b):
    return np.abs(a[..., :3] - b[..., :3]).sum(-1) / np.maximum(b[..., :3].sum(-1), 1e-6)


# --- emission through Mapping nodes ------------------------------------------------------------

MAPPINGS = {
    "uv": None,
    "point": ("POINT", (0.3, -0.2, 0.0), (0.0, 0.0, math.radians(30.0)), (2.0, 1.5, 1.0)),
    "texture": ("TEXTURE", (0.25, 0.1, 0.0), (0.0, 0.0, math.radians(-50.0)), (0.7, 1.3, 1.0)),
    # its Vector unlinked: Blender maps (0, 0, 0), so the plane shows one texel's colour
    "unlinked": ("POINT", (0.3, 0.6, 0.0), (0.0, 0.0, 0.5), (2.0, 2.0, 1.0)),
}


def _emission_material(img, mapping, strength=3.0):
    mat, nt, bsdf, _out = ts.principled(f"hdribl_emit_{mapping}", base=(0.0, 0.0, 0.0), specular=0.0)
    vec = None
    if MAPPINGS[mapping] is not None:
        kind, loc, rot, scale = MAPPINGS[mapping]
        node = ts.mapping_node(nt, kind, loc, rot, scale)
        if mapping == "unlinked":
            nt.links.remove(node.inputs["Vector"].links[0])
        vec = node.outputs["Vector"]
    tex = ts.image_node(nt, img, vec)
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Emission Color"])
    bsdf.inputs["Emission Strength"].default_value = strength
    return mat


@pytest.fixture(scope="module")
def emission_renders(addon):
    img = ts.image("hdribl_emit_tex", _smooth_rgba(1))
    out = {}
    for mapping in MAPPINGS:
        scene, _plane = ts.plane_scene(HDRI, _emission_material(img, mapping))
        ref = cr.render_cycles_reference(scene, 1, ts.SIZE, ts.SIZE).astype(np.float64)
        out[mapping] = (_hdribl_render_plain(scene), ref)
    return out


@pytest.mark.parametrize("mapping", list(MAPPINGS))
def test_emission_texture_with_mapping_matches_cycles(emission_renders, mapping):
    ours, ref = emission_renders[mapping]
    assert np.isfinite(ours).all()
    rel = _rel(ours, ref)
    print(f"EMISSION {mapping}: median {np.median(rel):.2e}, max {rel.max():.2e}")
    # measured (FILTER_0) median 7.8e-8 / 2.0e-7 / 1.3e-7, max 1.5e-6 (uv, point, texture; unlinked
    # 8e-8: Cycles too shows the texel at the Mapping's location);
    # bound 1e-5 median, 1e-4 max. With the 2x anisotropic filter: 0.45 % median.
    assert np.median(rel) <= 1e-5 and rel.max() <= 1e-4


def test_emission_mapping_is_the_core_affine(emission_renders):
    """The same render against the fp64 statement: strength x bilinear(image, affine(uv))
    with core/textures.py's Mapping matrix (so the bridge's affine is what Cycles computes)."""
    ours, _ref = emission_renders["point"]
    kind, loc, rot, scale = MAPPINGS["point"]
    affine = core_tex.uv_affine(core_tex.mapping_matrix(kind, loc, rot, scale))
    expected = 3.0 * core_tex.sample_bilinear_repeat(_smooth_rgba(1), core_tex.apply_uv_affine(affine, ts.pixel_uvs()))
    rel = _rel(ours, expected)
    print(f"EMISSION point vs fp64: median {np.median(rel):.2e}, max {rel.max():.2e}")
    assert np.median(rel) <= 1e-5 and rel.max() <= 1e-4  # measured 1.0e-7, max 7.6e-7


def test_mapping_changes_the_picture(emission_renders):
    """The three mappings differ (a Mapping node dropped would pass the UV case only)."""
    uv, point = emission_renders["uv"][0], emission_renders["point"][0]
    assert np.median(_rel(point, uv)) > 0.05


# --- a normal-mapped mirror plane ----------------------------------------------------------------

def _slopes() -> np.ndarray:
    """(T, T, 4) tangent-space normal map: slopes up to ~0.35 in x and 0.25 in y, encoded
    rgb = (n + 1) / 2 (Non-Color)."""
    c = (np.arange(T) + 0.5) / T
    uu, vv = np.meshgrid(c, c)
    n = np.stack([0.35 * np.sin(2 * np.pi * uu), 0.25 * np.cos(2 * np.pi * vv), np.ones_like(uu)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.concatenate([(n + 1.0) / 2.0, np.ones_like(uu)[..., None]], -1)


def _normal_map_material(img, strength=1.0, use_map=True):
    mat, nt, bsdf, _out = ts.node_material("hdribl_nmap", "ShaderNodeBsdfGlossy")
    bsdf.distribution = "GGX"
    bsdf.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    if use_map:
        nm = nt.nodes.new("ShaderNodeNormalMap")
        nm.inputs["Strength"].default_value = strength
        nt.links.new(ts.image_node(nt, img).outputs["Color"], nm.inputs["Color"])
        nt.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    return mat


# (name, strength, object rotation about Z, object scale): a rotated and a mirrored plane check
# that tangents go to world space with the object (and the bitangent flips with a mirror)
NORMAL_CASES = [("plain", 1.0, 0.0, (1, 1, 1)), ("half", 0.5, 0.0, (1, 1, 1)),
                ("rotated", 1.0, 90.0, (1, 1, 1)), ("mirrored", 1.0, 0.0, (-1, 1, 1))]


@pytest.fixture(scope="module")
def normal_renders(addon):
    img = ts.image("hdribl_nmap_tex", _slopes())
    out = {}
    for name, strength, rot, scale in NORMAL_CASES + [("flat", 1.0, 0.0, (1, 1, 1))]:
        scene, plane = ts.plane_scene(HDRI, _normal_map_material(img, strength, name != "flat"))
        plane.rotation_euler = (0.0, 0.0, math.radians(rot))
        plane.scale = scale
        ref = cr.render_cycles_reference(scene, 1, ts.SIZE, ts.SIZE).astype(np.float64)
        out[name] = (_hdribl_render_plain(scene), ref)
    out["flat"] = (out["flat"][0], out["plain"][1])  # what a plane without the normal map shows
    return out


@pytest.mark.parametrize("name", [c[0] for c in NORMAL_CASES])
def test_normal_map_matches_cycles(normal_renders, name):
    ours, ref = normal_renders[name]
    assert np.isfinite(ours).all()
    rel = _rel(ours, ref)
    print(f"NORMAL MAP {name}: median {np.median(rel):.2e}, p90 {np.percentile(rel, 90):.2e}")
    # measured (forest, Blender 5.0.1) median 1.96e-3 / 1.24e-3 / 2.06e-3 for plain, rotated,
    # mirrored: bound 0.6 % (3x). At strength 0.5, 1.01e-2 (p90 7 %): Cycles blends
    # N + s (N' - N) as we do (scaling the tangent-space c.xy instead measured 9.8 % on
    # courtyard), the rest is not explained yet; bound 3 %. Without the normal map: 405 %.
    assert np.median(rel) <= (0.03 if name == "half" else 0.006)


def test_without_the_normal_map_is_far_off(normal_renders):
    ours, ref = normal_renders["flat"]
    rel = _rel(ours, ref)
    print(f"NORMAL MAP ignored: median {np.median(rel):.2e}")
    assert np.median(rel) > 0.1


# --- roughness and metallic textures on a GGX sphere ---------------------------------------------

def _sphere_pattern(lo: float, hi: float) -> np.ndarray:
    """(T, T, 4) grey values in [lo, hi]: one period around the sphere, one pole to pole."""
    c = (np.arange(T) + 0.5) / T
    uu, vv = np.meshgrid(c, c)
    g = lo + (hi - lo) * (0.5 + 0.5 * np.sin(2 * np.pi * uu) * np.sin(np.pi * vv))
    return np.stack([g, g, g, np.ones_like(g)], -1)


SPHERE_CASES = {  # name: (hdri, input textured, texture range, metallic, roughness, base colour)
    "roughness": ("forest.exr", "Roughness", (0.05, 0.3), 1.0, 0.5, (0.95, 0.64, 0.54)),
    "metallic": ("forest.exr", "Metallic", (0.0, 1.0), 0.0, 0.2, (0.9, 0.6, 0.3)),
}
SPHERE_SAMPLES = 128


@pytest.fixture(scope="module")
def sphere_renders(addon):
    out = {}
    for name, (hdri, socket, (lo, hi), metal, rough, base) in SPHERE_CASES.items():
        img = ts.image(f"hdribl_{name}_tex", _sphere_pattern(lo, hi))
        scene, bsdf = ts.textured_sphere_scene(hdri, img, socket, metal, rough, base)
        ref = cr.render_cycles_reference(scene, SPHERE_SAMPLES, SPHERE_SIZE, SPHERE_SIZE).astype(np.float64)
        out[name] = _hdribl_render_plain(scene), ref
        # the texture link removed: the input's plain value, what hdribl showed before
        for link in list(bsdf.id_data.links):
            if link.to_socket == bsdf.inputs[socket]:
                bsdf.id_data.links.remove(link)
        out[name + "_untextured"] = _hdribl_render_plain(scene), ref
    return out


def _blocks(img: np.ndarray) -> np.ndarray:
    """2 x 2 block means (halves Cycles' per-pixel noise at the same cost)."""
    h, w = img.shape[:2]
    return img.reshape(h // 2, 2, w // 2, 2, -1).mean(axis=(1, 3))


def _block_errors(ours, ref):
    """(per-block relative errors, luminance ratio) over the 2 x 2 blocks wholly inside
    radius 0.9 of the sphere's disc (test_materials_cycles._inner)."""
    m = _inner().reshape(SPHERE_SIZE // 2, 2, SPHERE_SIZE // 2, 2).all(axis=(1, 3))
    a, b = _blocks(ours)[..., :3][m], _blocks(ref)[..., :3][m]
    rel = np.abs(a - b).sum(-1) / np.maximum(b.sum(-1), 1e-6)
    luma = np.array([0.2126, 0.7152, 0.0722])
    return rel, float((a @ luma).sum() / (b @ luma).sum()), int(m.sum())


@pytest.mark.parametrize("name", list(SPHERE_CASES))
def test_textured_glossy_sphere_matches_cycles(sphere_renders, name):
    ours, ref = sphere_renders[name]
    assert np.isfinite(ours).all()
    rel, ratio, count = _block_errors(ours, ref)
    assert count > 500
    print(f"TEXTURED {name}: ratio {ratio:.4f}, median {np.median(rel):.4f}, p90 {np.percentile(rel, 90):.4f}")
    # the glossy bounds (ratio within 3 %, median <= 5 %), on 2 x 2 blocks at 128 spp:
    # measured ratio 0.9889 / 0.9935, median 4.1 % / 2.9 % (roughness / metallic); per pixel
    # at 256 spp 4.6 % / 3.4 %. Untextured (the inputs' plain values): 41 % / 166 %. Since issue
    # 27's 0.2 / 0.3 rows of the fitted lobe (core/ggx_fit.py) roughness measures 1.0100 / 3.4 %.
    assert abs(ratio - 1.0) <= 0.03
    assert np.median(rel) <= 0.05


@pytest.mark.parametrize("name", list(SPHERE_CASES))
def test_untextured_sphere_is_off(sphere_renders, name):
    ours, ref = sphere_renders[name + "_untextured"]
    rel, ratio, _ = _errors(ours, ref)
    print(f"UNTEXTURED {name}: ratio {ratio:.4f}, median {np.median(rel):.4f}")
    assert np.median(rel) > 0.08


# --- alpha clip ----------------------------------------------------------------------------------

def test_alpha_clip_shows_the_background_exactly(addon):
    """Alpha from an Image Texture's Alpha output (a 4 x 4-texel checker of alpha 0 / 1):
    where the fp64 bilinear alpha is clearly below the material's threshold (0.5) the pixel is
    the background of the same scene with the plane hidden, bit for bit; where it is clearly
    above, the plane is drawn."""
    c = np.arange(T)
    alpha = (((c[None, :] // 4) + (c[:, None] // 4)) % 2).astype(np.float64)
    px = _smooth_rgba(3)
    px[..., 3] = alpha
    img = ts.image("hdribl_alpha_tex", px)
    mat, nt, bsdf, _out = ts.principled("hdribl_alpha", roughness=0.3)
    tex = ts.image_node(nt, img)
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    nt.links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    scene, plane = ts.plane_scene(HDRI, mat)
    ours = _hdribl_render_plain(scene)
    plane.hide_render = True
    background = _hdribl_render_plain(scene)
    a = core_tex.sample_bilinear_repeat(alpha[..., None], ts.pixel_uvs())[..., 0]
    holes, solid = a < 0.45, a > 0.55
    assert holes.sum() > 500 and solid.sum() > 500
    assert np.array_equal(ours[holes], background[holes])
    assert np.median(_rel(ours[solid], background[solid])) > 0.05
