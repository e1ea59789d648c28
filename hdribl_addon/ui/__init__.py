"""Panels of the HDR IBL engine: World properties (light probe), Render properties (exposure,
effects) and Material properties (BRDF). Blender's generic panels (output, format, colour management, material
slots, world surface) are opened to the engine through their COMPAT_ENGINES."""
from __future__ import annotations

import bpy

from .. import frames
from .. import scene as bridge

ENGINE = "HDRIBL"

# Built-in panels of other engines that make sense with ours too.
EXTRA_COMPAT = {
    "EEVEE_MATERIAL_PT_context_material",
    "EEVEE_MATERIAL_PT_surface",
    "EEVEE_WORLD_PT_surface",
    "MATERIAL_PT_preview",
}
EXCLUDE_COMPAT = {"EEVEE_MATERIAL_PT_viewport_settings", "RENDER_PT_gpencil", "RENDER_PT_simplify_greasepencil"}


def _compat_panels():
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if engines is None or panel.__name__ in EXCLUDE_COMPAT:
            continue
        if "BLENDER_RENDER" in engines or panel.__name__ in EXTRA_COMPAT:
            yield panel


class HDRIBLPanel:
    COMPAT_ENGINES = {ENGINE}
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class WORLD_PT_hdribl_probe(HDRIBLPanel, bpy.types.Panel):
    """The World's light probe (world.hdribl) and what the last frame of the scene made of it."""

    bl_label = "Light Probe"
    bl_context = "world"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        if context.world is None:
            layout.label(text="No World: lit by the shipped default probe", icon="INFO")
            layout.template_ID(context.scene, "world", new="world.new")
            for w in bridge.scene_warnings(context.scene):
                layout.label(text=w, icon="ERROR")
            return
        s = context.world.hdribl
        layout.prop(s, "probe")
        if not s.probe:
            layout.label(text="Empty: the World's Environment Texture, else the default probe", icon="INFO")
        for w in bridge.scene_warnings(context.scene):
            layout.label(text=w, icon="ERROR")
        _props(layout, s, ("probe_layout", "probe_rotation"))
        _props(layout.column(), s, ("storage", "cube_size", "irradiance"))
        last = _last_frame(context.scene)
        if last is not None:
            info = last.stats["probe"]  # gpu/probe_gpu.py GPUProbe.info
            box = layout.box()
            w, h = info["resolution"]
            box.label(text=f"{w} x {h} {info['layout']}, {info['storage']} {info['cube_size']}²")
            box.label(text=f"Dynamic range: {info['dynamic_range_stops']:.1f} stops")
            box.label(text=f"Peak: {info['peak']:.4g}")
            box.label(text=f"Clamped energy: {info['clamped_energy']:.3%}")
            box.label(text=f"GPU memory: {info['memory_bytes'] / 2**20:.1f} MiB")
            if last.irradiance_error is not None:  # computed here, on the panel's first draw
                err = last.irradiance_error()["mean"]
                box.label(text=f"Irradiance {info['irradiance']['method']}: est. error {err:.1%}")
            for w in info["warnings"]:
                box.label(text=w, icon="ERROR")


def _last_frame(scene):
    """The last frame rendered of ``scene`` (by its final render or its viewport), or None."""
    log = frames.of_scene(scene)
    return None if log is None else log.last


def _props(layout, owner, names) -> None:
    """Draw the properties ``names`` of ``owner`` (an unknown name raises, as layout.prop does)."""
    for name in names:
        layout.prop(owner, name)


class RENDER_PT_hdribl_exposure(HDRIBLPanel, bpy.types.Panel):
    bl_label = "Exposure and Tone Mapping"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.prop(s, "exposure_mode")
        if s.exposure_mode == "MANUAL":
            layout.prop(s, "exposure")
        else:
            layout.prop(s, "exposure", text="Compensation")
            col = layout.column()
            _props(col, s, ("key_base", "exposure_min", "exposure_max", "use_percentiles"))
            if s.use_percentiles:
                _props(col, s, ("percentile_low", "percentile_high"))
            col.prop(s, "use_adaptation")
            if s.use_adaptation:
                sub = layout.column()
                _props(sub, s, ("adapt_speed_up", "adapt_speed_down", "adapt_delay"))
        layout.prop(s, "tonemap")
        last = _last_frame(context.scene)
        if last is not None:
            post = last.stats["post"]  # gpu/post.py PostStats.as_dict()
            box = layout.box()
            box.label(text=f"Last frame: exposure {post['exposure_stops']:+.2f} stops"
                      + (f", target {post['target_stops']:+.2f}" if post["target_stops"] is not None else ""),
                      icon="INFO")
            if post["lw"] is not None:  # AUTO frames only
                box.label(text=f"Log-average {post['lw']:.4g}, min {post['lmin']:.3g}, max {post['lmax']:.4g}")


class _EffectPanel(HDRIBLPanel):
    """A Render-properties sub-panel with an on/off toggle in its header."""

    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}
    toggle = ""
    fields: tuple = ()

    def draw_header(self, context):
        self.layout.prop(context.scene.hdribl, self.toggle, text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.active = getattr(s, self.toggle)
        _props(layout, s, self.fields)


class RENDER_PT_hdribl_bloom(_EffectPanel, bpy.types.Panel):
    bl_label = "Bloom"
    toggle = "use_bloom"
    fields = ("bloom_threshold", "bloom_softness", "bloom_intensity", "bloom_levels", "bloom_falloff", "bloom_taps")


class RENDER_PT_hdribl_vignette(_EffectPanel, bpy.types.Panel):
    bl_label = "Vignette"
    toggle = "use_vignette"
    fields = ("vignette_strength", "vignette_radius", "vignette_softness")


class RENDER_PT_hdribl_antialiasing(HDRIBLPanel, bpy.types.Panel):
    bl_label = "Anti-Aliasing"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.prop(s, "aa_mode")
        if s.aa_mode != "NONE":
            layout.prop(s, "aa_samples")


class RENDER_PT_hdribl_performance(HDRIBLPanel, bpy.types.Panel):
    bl_label = "Performance"
    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(context.scene.render, "preview_pixel_size", text="Viewport Pixel Size")


class MATERIAL_PT_hdribl(HDRIBLPanel, bpy.types.Panel):
    bl_label = "HDR IBL"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.material is not None

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        m = context.material.hdribl
        layout.prop(m, "brdf")
        layout.prop(m, "color")
        if m.brdf in {"GLASS", "PORCELAIN"}:
            _props(layout, m, ("ior", "use_exact_fresnel"))


classes = (WORLD_PT_hdribl_probe, RENDER_PT_hdribl_exposure, RENDER_PT_hdribl_bloom, RENDER_PT_hdribl_vignette,
           RENDER_PT_hdribl_antialiasing, RENDER_PT_hdribl_performance, MATERIAL_PT_hdribl)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    for panel in _compat_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def unregister():
    for panel in _compat_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
