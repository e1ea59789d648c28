"""Panels of the HDR IBL engine: Render properties (probe, exposure, effects) and Material
properties (BRDF). Blender's generic panels (output, format, colour management, material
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


class RENDER_PT_hdribl_probe(HDRIBLPanel, bpy.types.Panel):
    bl_label = "Light Probe"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.prop(s, "probe")
        if not s.probe:
            layout.label(text="Empty: the World's Environment Texture, else the default probe", icon="INFO")
        for w in bridge.scene_warnings(context.scene):
            layout.label(text=w, icon="ERROR")
        for name in ("probe_layout", "probe_rotation"):
            if hasattr(s, name):
                layout.prop(s, name)
        col = layout.column()
        col.prop(s, "storage")
        col.prop(s, "cube_size")
        if hasattr(s, "irradiance"):
            col.prop(s, "irradiance")
        last = frames.last_frame()
        info = last.stats.get("probe") if last is not None else None
        if info:
            box = layout.box()
            w, h = info.get("resolution", (0, 0))
            box.label(text=f"{w} x {h} {info.get('layout', '')}, {info.get('storage', '')} {info.get('cube_size', '')}²")
            for key, label in (("dynamic_range_stops", "Dynamic range: {:.1f} stops"), ("peak", "Peak: {:.4g}"),
                               ("clamped_energy", "Clamped energy: {:.3%}"),
                               ("memory_bytes", "GPU memory: {:.1f} MiB")):
                value = info.get(key)
                if isinstance(value, (int, float)):
                    box.label(text=label.format(value / 2**20 if key == "memory_bytes" else value))
            irr = info.get("irradiance")
            if irr and isinstance(irr.get("error"), (int, float)):
                box.label(text=f"Irradiance {irr.get('method', '')}: est. error {irr['error']:.1%}")
            for w in info.get("warnings", ()):
                box.label(text=w, icon="ERROR")


def _props(layout, owner, names) -> None:
    """Draw the properties of ``names`` that ``owner`` has (settings added by later versions
    appear without touching the panels)."""
    for name in names:
        if hasattr(owner, name):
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
            _props(col, s, ("key_base", "exposure_min", "exposure_max"))
            _props(col, s, ("use_percentiles",))
            if getattr(s, "use_percentiles", False):
                _props(col, s, ("percentile_low", "percentile_high"))
            _props(col, s, ("use_adaptation",))
            if getattr(s, "use_adaptation", False):
                sub = layout.column()
                _props(sub, s, ("adapt_speed_up", "adapt_speed_down", "adapt_delay"))
        layout.prop(s, "tonemap")
        last = frames.last_frame()
        post = last.stats.get("post") if last is not None else None
        if post:
            box = layout.box()
            box.label(text=f"Last frame: exposure {post.get('exposure_stops', 0.0):+.2f} stops"
                      + (f", target {post['target_stops']:+.2f}" if post.get("target_stops") is not None else ""),
                      icon="INFO")
            if post.get("lw") is not None:
                box.label(text=f"Log-average {post['lw']:.4g}, min {post.get('lmin', 0):.3g}, max {post.get('lmax', 0):.4g}")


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
            layout.prop(m, "ior")
        if hasattr(m, "use_exact_fresnel") and m.brdf in {"GLASS", "PORCELAIN"}:
            layout.prop(m, "use_exact_fresnel")


classes = (RENDER_PT_hdribl_probe, RENDER_PT_hdribl_exposure, RENDER_PT_hdribl_bloom, RENDER_PT_hdribl_vignette,
           RENDER_PT_hdribl_performance, MATERIAL_PT_hdribl)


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
