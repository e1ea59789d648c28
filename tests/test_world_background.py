"""The World's Background node as Cycles reads it (bridge/probe.py world_background): with *Use
World Environment Texture*, the Background's Strength scales the probe, and a Background colour
without a texture is a uniform probe of that colour (before, the Strength was ignored and a
plain colour lit the scene with the shipped `courtyard`).

References: linearity (the probe at Strength s is s times the probe at 1, every pass being
linear in the radiance: measured max relative difference 1.2e-6 on the sphere and background),
the analytic uniform world (a convex diffuse object under a uniform radiance L shows albedo x L,
a mirror L, the background L) and Cycles in the same process (zero variance under a uniform
world: a constant integrand, so 4 samples suffice)."""
from __future__ import annotations

import bpy
import numpy as np
import pytest

import scenes.cycles_reference as cr
from tests.helpers import render_frame

W = H = 48


def _scene(material: str = "DIFFUSE", hdri: str | None = None):
    scene = cr.make_sphere_world_scene(cr.bundled_hdri(hdri or "forest.exr"), material, W, H,
                                       name="hdribl_world_background")
    scene.render.engine = "HDRIBL"
    scene.world.hdribl.use_world_environment = True
    scene.world.hdribl.cube_size = 64
    scene.hdribl.aa_mode = "NONE"
    return scene


def _background(scene):
    return next(n for n in scene.world.node_tree.nodes if n.type == "BACKGROUND")


def _plain_colour(scene, color, strength):
    """The World's Background with its texture unlinked: a plain ``color`` at ``strength``."""
    nt = scene.world.node_tree
    bg = _background(scene)
    for link in list(bg.inputs["Color"].links):
        nt.links.remove(link)
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength


def _hdr(scene):
    return np.asarray(render_frame(scene).hdr, np.float64)[..., :3]


def test_world_strength_scales_the_probe(addon):
    scene = _scene("DIFFUSE")
    one = _hdr(scene)
    _background(scene).inputs["Strength"].default_value = 2.5
    from hdribl_addon import bridge

    assert bridge.probe_request(scene).strength == 2.5
    scaled = _hdr(scene)
    assert np.isfinite(scaled).all()
    # every pass is linear in the probe's radiance: measured 1.2e-6 relative (fp32 rounding)
    lit = one > 1e-4
    assert lit.mean() > 0.9
    np.testing.assert_allclose(scaled[lit], 2.5 * one[lit], rtol=5e-6)
    # a probe file chosen in the panel (not the World's) is not the World's: no strength
    scene.world.hdribl.use_world_environment = False
    scene.world.hdribl.probe = cr.bundled_hdri("forest.exr")
    assert bridge.probe_request(scene).strength == 1.0


@pytest.mark.parametrize("material", ["DIFFUSE", "MIRROR"])
def test_world_colour_is_a_uniform_probe(addon, material):
    from hdribl_addon import bridge

    scene = _scene(material)
    color, strength = (0.2, 0.4, 0.8), 1.5
    _plain_colour(scene, color, strength)
    req = bridge.probe_request(scene)
    assert req.color == pytest.approx(tuple(c * strength for c in color)) and req.path == ""
    assert bridge.scene_warnings(scene) == []
    hdr = _hdr(scene)
    L = np.array(color) * strength
    dirs = cr.camera_ray_dirs(W, H)
    miss = cr.sphere_miss_mask(dirs, margin=0.02)
    hit = ~cr.sphere_miss_mask(dirs, radius=0.95)
    # the background is the colour; the white sphere (albedo 1, mirror or diffuse) shows it
    # too: measured 4e-8 (background) and 6e-8 (diffuse and mirror)
    np.testing.assert_allclose(hdr[miss], np.broadcast_to(L, hdr[miss].shape), rtol=3e-7)
    np.testing.assert_allclose(hdr[hit], np.broadcast_to(L, hdr[hit].shape), rtol=3e-7)
    # Cycles, the same World, in the same process: the same (zero variance), measured 7e-7
    ref = cr.render_cycles_reference(scene, 4, W, H)[..., :3].astype(np.float64)
    np.testing.assert_allclose(hdr[hit | miss], ref[hit | miss], rtol=3e-6)


def test_black_world_and_zero_strength_render_black_not_nan(addon):
    scene = _scene("DIFFUSE")
    _background(scene).inputs["Strength"].default_value = 0.0
    hdr = _hdr(scene)
    assert np.isfinite(hdr).all() and hdr.max() == 0.0
    _plain_colour(scene, (0.0, 0.0, 0.0), 1.0)
    frame = render_frame(scene)
    assert np.isfinite(frame.hdr).all() and np.isfinite(frame.display).all()
    # a NaN / negative Strength reads as 1 / 0 (Blender clamps the field; scripts can write anything)
    from hdribl_addon.bridge.probe import _finite

    assert _finite(float("nan"), 1.0) == 1.0 and _finite(-3.0, 1.0) == 0.0


def test_what_the_world_does_not_model_is_named(addon):
    from hdribl_addon import bridge

    scene = _scene("DIFFUSE")
    nt = scene.world.node_tree
    bg = _background(scene)
    # a Sky Texture for the colour: the first Environment Texture lights it, and the warning says so
    sky = nt.nodes.new("ShaderNodeTexSky")
    nt.links.new(sky.outputs["Color"], bg.inputs["Color"])
    value = nt.nodes.new("ShaderNodeValue")
    nt.links.new(value.outputs["Value"], bg.inputs["Strength"])
    warnings = bridge.scene_warnings(scene)
    assert any("Sky Texture" in w and "Background Strength" in w for w in warnings), warnings
    assert bridge.probe_request(scene).path.endswith("forest.exr")
    # another surface shader than Background
    out = next(n for n in nt.nodes if n.type == "OUTPUT_WORLD")
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    assert any("World surface 'Emission'" in w for w in bridge.scene_warnings(scene))
    # no Background at all: the shipped probe, named
    nt.links.remove(out.inputs["Surface"].links[0])
    nt.nodes.remove(next(n for n in nt.nodes if n.type == "TEX_ENVIRONMENT"))
    import os

    assert bridge.probe_request(scene).path == os.path.normpath(bridge.default_probe_path())
    assert any("no Environment Texture" in w for w in bridge.scene_warnings(scene))
