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
    from hdribl_addon import frames, ui

    frames.record(SimpleNamespace(stats={
        "exposure": 2.0,
        "probe": {"resolution": (1024, 512), "layout": "LATLONG", "storage": "RGBE8", "cube_size": 256,
                  "dynamic_range_stops": 14.2, "peak": 3.1e4, "clamped_energy": 0.0, "memory_bytes": 1572864,
                  "warnings": ["a warning"], "irradiance": {"method": "SH9", "error": 0.05}},
        "post": {"exposure_stops": 1.0, "target_stops": 1.2, "lw": 0.2, "lmin": 1e-3, "lmax": 30.0},
    }))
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
            fake = SimpleNamespace(layout=Layout(drawn), toggle=getattr(panel, "toggle", ""),
                                   fields=getattr(panel, "fields", ()))
            if hasattr(panel, "draw_header"):
                panel.draw_header(fake, ctx)
            panel.draw(fake, ctx)
    assert "exposure" in drawn and "tonemap" in drawn and "brdf" in drawn and "ior" in drawn
    assert ("key_base" in drawn) == (mode == "AUTO")
    assert "bloom_threshold" in drawn and "vignette_strength" in drawn
    assert "label:Irradiance SH9: est. error 5.0%" in drawn and "label:GPU memory: 1.5 MiB" in drawn
    assert not RENDER_poll_other_engine(ui)


def RENDER_poll_other_engine(ui):
    ctx = SimpleNamespace(scene=bpy.context.scene, material=None, engine="CYCLES")
    return any(p.poll(ctx) for p in ui.classes)
