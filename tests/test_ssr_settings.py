"""The screen-space rays' settings (scene.hdribl use_ssr_*, ssr_*; a marked block of
properties.py) as the bridge reads them (bridge/settings.py ssr_settings), the Render tab's
Screen-Space Rays panel, and which materials read the screen (gpu/ssr.py)."""
from __future__ import annotations

import bpy

from hdribl_addon.core import ssr as core_ssr

NAMES = ("use_ssr_reflections", "use_ssr_refraction", "ssr_quality", "ssr_steps", "ssr_thickness",
         "ssr_max_distance", "ssr_max_roughness")


def test_settings_reach_the_frame(addon):
    from hdribl_addon.bridge.settings import ssr_settings

    scene = bpy.data.scenes.new("ssr_settings")
    try:
        s = scene.hdribl
        assert s.use_ssr_reflections and not s.use_ssr_refraction and s.ssr_quality == "MEDIUM"
        assert ssr_settings(scene) == core_ssr.SSRSettings()
        s.use_ssr_refraction = True
        s.ssr_steps, s.ssr_thickness, s.ssr_max_distance, s.ssr_quality, s.ssr_max_roughness = 40, 0.125, 7.0, "HIGH", 0.25
        s.use_ssr_refraction = False
        assert ssr_settings(scene) == core_ssr.SSRSettings(refraction=False, steps=40, thickness=0.125, max_distance=7.0,
                                                          lobe_rays=8, max_roughness=0.25)
        s.use_ssr_reflections = False
        assert ssr_settings(scene) is None
    finally:
        bpy.data.scenes.remove(scene)


class _Layout:
    """Records the properties a panel draws."""

    def __init__(self, seen):
        self.seen, self.use_property_split, self.use_property_decorate, self.active = seen, True, False, True

    def prop(self, owner, name, **_kw):
        getattr(owner, name)  # a misspelled name fails, as layout.prop does
        self.seen.append(name)

    def column(self, **_kw):
        return self


def test_panel_lists_the_settings(addon):
    from types import SimpleNamespace

    from hdribl_addon import ui

    panel = ui.RENDER_PT_hdribl_ssr
    assert panel in ui.classes and panel.bl_context == "render"
    scene = bpy.data.scenes.new("ssr_panel")
    try:
        seen = []
        panel.draw(SimpleNamespace(layout=_Layout(seen)), SimpleNamespace(scene=scene))
        assert tuple(seen) == NAMES
    finally:
        bpy.data.scenes.remove(scene)


def test_which_materials_read_the_screen():
    from hdribl_addon.core.scene_data import MaterialData
    from hdribl_addon.gpu import ssr

    s = core_ssr.SSRSettings(refraction=True)
    mirror, glass = MaterialData(brdf="MIRROR"), MaterialData(brdf="GLASS")
    rough = MaterialData(brdf="GLOSSY", roughness=0.6)
    assert ssr.reflects(mirror, s) and not ssr.reflects(glass, s) and not ssr.reflects(rough, s)
    assert ssr.refracts(glass, s) and not ssr.refracts(mirror, s) and not ssr.refracts(glass, core_ssr.SSRSettings())
    assert not ssr.reflects(mirror, None) and not ssr.reflects(MaterialData(brdf="DIFFUSE"), s)
    assert dict(ssr.mesh_defines(MaterialData(brdf="GLOSSY", roughness=0.3), s))["SSR_LOBE_RAYS"] == 4
    assert dict(ssr.mesh_defines(mirror, s))["SSR_LOBE_RAYS"] == 1
    assert ssr.mesh_defines(MaterialData(brdf="DIFFUSE"), s) == ()
