"""Panels draw only properties that exist, for every mode their draw code branches on.
Headless Blender has no windows, so draw() runs against a layout stand-in that checks each
property name on its owner (Blender would raise on an unknown one)."""
from __future__ import annotations

from types import SimpleNamespace

import bpy
import pytest


class Layout:
    def __init__(self, log):
        self.log = log
        self.use_property_split = self.use_property_decorate = self.active = False

    def prop(self, owner, name, **kw):
        assert hasattr(owner, name), f"{type(owner).__name__} has no property {name!r}"
        assert name in owner.bl_rna.properties, name
        self.log.append(name)

    def label(self, **kw):
        self.log.append("label:" + kw.get("text", ""))

    def column(self, **kw):
        return self

    row = box = column


@pytest.mark.parametrize("mode", ["AUTO", "MANUAL"])
def test_panels_draw(addon, mode):
    from hdribl_addon import ui

    scene = bpy.context.scene
    mat = bpy.data.materials.new("ui_test")
    scene.hdribl.exposure_mode = mode
    scene.hdribl.use_bloom = scene.hdribl.use_vignette = True
    drawn = []
    for brdf in ("MIRROR", "GLASS", "DIFFUSE", "PORCELAIN"):
        mat.hdribl.brdf = brdf
        ctx = SimpleNamespace(scene=scene, material=mat, engine="HDRIBL")
        for panel in ui.classes:
            assert panel.poll(ctx)
            fake = SimpleNamespace(layout=Layout(drawn))
            if hasattr(panel, "draw_header"):
                panel.draw_header(fake, ctx)
            panel.draw(fake, ctx)
    assert "exposure" in drawn and "tonemap" in drawn and "brdf" in drawn and "ior" in drawn
    assert ("key_base" in drawn) == (mode == "AUTO")
    assert "bloom_threshold" in drawn and "vignette_strength" in drawn
    assert not RENDER_poll_other_engine(ui)


def RENDER_poll_other_engine(ui):
    ctx = SimpleNamespace(scene=bpy.context.scene, material=None, engine="CYCLES")
    return any(p.poll(ctx) for p in ui.classes)
