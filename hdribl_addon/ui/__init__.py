"""Panels of the HDR IBL engine: World properties (light probe gallery, probe information),
Render properties (exposure, effects), Material properties (BRDF) and the 3D viewport's
sidebar (look development: probe, exposure, HUD, bake). Every panel polls for the HDRIBL engine.
Blender's generic panels (output, format, colour management, material slots, world surface)
are opened to the engine through their COMPAT_ENGINES."""
from __future__ import annotations

import os

import bpy

from .. import frames
from .. import operators
from .. import bridge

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
    """The World's light probe (world.hdribl): the gallery of shipped and recent probes, the
    file browser, or the World's Environment Texture; layout, rotation and GPU settings."""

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
        draw_probe_choice(layout, context.world.hdribl, context.scene)
        _props(layout.column(), context.world.hdribl, ("storage", "cube_size", "irradiance"))


def draw_probe_choice(layout, s, scene) -> None:
    """Gallery, file, World-texture switch, layout and rotation (World tab and 3D view N-panel)."""
    layout.prop(s, "use_world_environment")
    if s.use_world_environment:
        env = bridge.world_environment(scene)
        bg = bridge.world_background(scene.world)
        if bg is not None and bg.color is not None:
            text = "The World's Background colour (a uniform probe)"
        elif env is not None:
            text = f"Environment Texture: {os.path.basename(env.path)}"
            if bg is not None and bg.strength != 1.0:
                text += f" x {bg.strength:g}"
        else:
            text = "No Environment Texture with an image in the World's nodes"
        layout.label(text=text, icon="WORLD")
    else:
        layout.template_icon_view(s, "gallery", show_labels=True, scale=5.0, scale_popup=4.0)
        row = layout.row(align=True)
        row.prop(s, "probe")
        row.operator("hdribl.probe_open", text="", icon="FILEBROWSER")
        if not s.probe:
            layout.label(text="Empty: the World's Environment Texture, else the default probe", icon="INFO")
    for w in bridge.scene_warnings(scene):
        layout.label(text=w, icon="ERROR")
    _props(layout, s, ("probe_layout", "probe_rotation"))


class WORLD_PT_hdribl_probe_info(HDRIBLPanel, bpy.types.Panel):
    """What the last frame of the scene made of the probe (gpu/probe_gpu.py GPUProbe.info)."""

    bl_label = "Probe Information"
    bl_context = "world"
    bl_parent_id = "WORLD_PT_hdribl_probe"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.world is not None

    def draw(self, context):
        layout = self.layout
        last = _last_frame(context.scene)
        if last is None:
            layout.label(text="Render the scene or open the Rendered viewport to see the probe's statistics")
            return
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


class WORLD_PT_hdribl_probe_lights(HDRIBLPanel, bpy.types.Panel):
    """The probe's lights (world.hdribl use_probe_lights, sun_threshold, light_count;
    core/probe_lights.py): what the last frame's probe holds above the threshold in
    concentrated regions, found on the panel's first draw for these settings."""

    bl_label = "Probe Lights"
    bl_context = "world"
    bl_parent_id = "WORLD_PT_hdribl_probe"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.world is not None

    def draw_header(self, context):
        self.layout.prop(context.world.hdribl, "use_probe_lights", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.world.hdribl
        layout.active = s.use_probe_lights
        _props(layout, s, ("sun_threshold", "light_count"))
        if not s.use_probe_lights:
            return
        last = _last_frame(context.scene)
        if last is None or last.probe_lights is None:
            layout.label(text="Render the scene or open the Rendered viewport to find the probe's lights")
            return
        found = last.probe_lights(s.sun_threshold, s.light_count)  # core/probe_lights.py report
        box = layout.box()
        if not found["lights"]:
            box.label(text=f"No concentrated light above {found['threshold']:.4g}")
        for i, li in enumerate(found["lights"], 1):
            box.label(text=f"{i}: elevation {li['elevation_deg']:.1f}°, azimuth {li['azimuth_deg']:.0f}°, "
                           f"{li['angle_deg']:.2f}° wide, {li['share']:.1%} of the light")
        box.label(text=f"Left in the probe: {1.0 - found['share']:.1%} of the light")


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
                _props(sub, s, ("adapt_speed_up", "adapt_speed_down", "adapt_delay", "use_animation_track",
                                "use_camera_cuts"))
        layout.prop(s, "tonemap")
        draw_color_management_check(layout, context.scene)
        row = layout.row(align=True)
        row.operator("hdribl.bake_exposure", icon="CHECKMARK")
        row.operator("hdribl.keyframe_exposure", icon="KEY_HLT")
        layout.prop(s, "show_hud")
        last = _last_frame(context.scene)
        if last is not None:
            post = last.stats["post"]  # gpu/post.py PostStats.as_dict()
            box = layout.box()
            box.label(text=f"Last frame: exposure {post['exposure_stops']:+.2f} stops"
                      + (f", target {post['target_stops']:+.2f}" if post["target_stops"] is not None else ""),
                      icon="INFO")
            if post["lw"] is not None:  # AUTO frames only
                box.label(text=f"Log-average {post['lw']:.4g}, min {post['lmin']:.3g}, max {post['lmax']:.4g}")


class RENDER_PT_hdribl_unmodelled(HDRIBLPanel, bpy.types.Panel):
    """What the scene has that HDR IBL does not model (lamps, volumes, motion blur): the same
    lines as the render report's warnings (bridge/sync.py unmodelled)."""

    bl_label = "Not Modelled"
    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        lines = bridge.render_warnings(context.scene)
        for line in lines:
            self.layout.label(text=line, icon="ERROR")
        if not lines:
            self.layout.label(text="Everything in this scene is modelled", icon="CHECKMARK")


def draw_color_management_check(layout, scene) -> None:
    """The warning and one-click fix when the view transform would tone-map a second time."""
    issue = operators.color_management_issue(scene)
    if issue is not None:
        col = layout.column()
        col.alert = True
        col.label(text=issue, icon="ERROR")
        col.operator("hdribl.fix_color_management", icon="COLOR")


class VIEW3D_PT_hdribl(HDRIBLPanel, bpy.types.Panel):
    """The look-development controls in the 3D viewport's sidebar (N), tab HDR IBL."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "HDR IBL"
    bl_label = "Look Development"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        scene = context.scene
        if scene.world is not None:
            draw_probe_choice(layout, scene.world.hdribl, scene)
        else:
            layout.label(text="No World: lit by the shipped default probe", icon="INFO")
        s = scene.hdribl
        _props(layout, s, ("exposure_mode", "exposure", "tonemap", "show_hud"))
        draw_color_management_check(layout, scene)
        row = layout.row(align=True)
        row.operator("hdribl.bake_exposure", icon="CHECKMARK")
        row.operator("hdribl.keyframe_exposure", icon="KEY_HLT")


class _EffectPanel(HDRIBLPanel):
    """A Render-properties sub-panel with an on/off toggle in its header."""

    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}
    toggle = ""
    fields: tuple = ()

    def draw_header(self, context):
        self.layout.prop(context.scene.hdribl, self.toggle, text="")

    def draw(self, context):
        _draw_effect(self.layout, context.scene.hdribl, self.toggle, self.fields)


def _draw_effect(layout, s, toggle: str, fields) -> None:
    """An effect panel's body: its settings, greyed out while the effect is off."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    layout.active = getattr(s, toggle)
    _props(layout, s, fields)


class RENDER_PT_hdribl_bloom(_EffectPanel, bpy.types.Panel):
    bl_label = "Bloom"
    toggle = "use_bloom"
    fields = ("bloom_threshold", "bloom_softness", "bloom_intensity", "bloom_levels", "bloom_falloff", "bloom_taps",
              "bloom_resolution")


class RENDER_PT_hdribl_streaks(_EffectPanel, bpy.types.Panel):
    bl_label = "Light Streaks"
    toggle = "use_streaks"
    fields = ("streak_type", "streak_rotation", "streak_threshold", "streak_intensity", "streak_attenuation",
              "streak_passes", "streak_color_shift", "streak_resolution")

    def draw(self, context):
        s = context.scene.hdribl
        _draw_effect(self.layout, s, self.toggle, self.fields)
        if s.streak_type == "CUSTOM":
            self.layout.prop(s, "streak_rays")
        last = _last_frame(context.scene)
        if last is not None and last.stats["post"]["streak_energy"] is not None:
            self.layout.label(text=f"Last frame: streaks added {last.stats['post']['streak_energy']:.4g} (mean luminance)",
                              icon="INFO")


class RENDER_PT_hdribl_flare(_EffectPanel, bpy.types.Panel):
    bl_label = "Lens Flare"
    toggle = "use_flare"
    fields = ("flare_threshold", "flare_intensity", "flare_ghosts", "flare_ghost_spacing", "flare_halo_radius",
              "flare_halo_width", "flare_halo_intensity", "flare_chromatic", "flare_dirt_amount", "flare_dirt_image")

    def draw(self, context):
        _draw_effect(self.layout, context.scene.hdribl, self.toggle, self.fields)
        last = _last_frame(context.scene)
        if last is not None and last.stats["post"]["flare_energy"] is not None:
            self.layout.label(text=f"Last frame: flare added {last.stats['post']['flare_energy']:.4g} (mean luminance)",
                              icon="INFO")


class RENDER_PT_hdribl_afterimage(_EffectPanel, bpy.types.Panel):
    bl_label = "Afterimage"
    toggle = "use_afterimage"
    fields = ("afterimage_threshold", "afterimage_intensity", "afterimage_half_life")


class RENDER_PT_hdribl_white_balance(_EffectPanel, bpy.types.Panel):
    bl_label = "White Balance"
    toggle = "use_white_balance"
    fields = ("white_balance_temperature", "white_balance_tint")


class RENDER_PT_hdribl_blue_shift(_EffectPanel, bpy.types.Panel):
    bl_label = "Night Blue Shift"
    toggle = "use_blue_shift"
    fields = ("blue_shift_nits",)

    def draw(self, context):
        s = context.scene.hdribl
        _draw_effect(self.layout, s, self.toggle, self.fields)
        last = _last_frame(context.scene)
        if last is not None and last.stats["post"]["blue_shift"] is not None:
            post = last.stats["post"]
            self.layout.label(text=f"Last frame: adapted {post['adapted_luminance'] * s.blue_shift_nits:.3g} cd/m2, "
                              f"rods {post['blue_shift']:.0%}", icon="INFO")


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
        layout.prop(s, "probe_filtering")


class RENDER_PT_hdribl_shadows(HDRIBLPanel, bpy.types.Panel):
    """Shadows of the directional lights (scene.hdribl use_shadows, shadow_*; core/shadows.py):
    the probe's lights (World > Probe Lights) and the Sun lamps."""

    bl_label = "Shadows"
    bl_context = "render"

    def draw_header(self, context):
        self.layout.prop(context.scene.hdribl, "use_shadows", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.active = s.use_shadows
        _props(layout, s, ("shadow_map_size", "shadow_soft", "shadow_samples", "shadow_bias"))
        world = context.scene.world
        if world is not None and not world.hdribl.use_probe_lights:
            layout.label(text="The probe's lights are off (World > Probe Lights): only Sun lamps cast shadows",
                         icon="INFO")


class RENDER_PT_hdribl_ao(HDRIBLPanel, bpy.types.Panel):
    """Ambient occlusion of the probe's light (scene.hdribl use_ao, ao_*; core/gtao.py)."""

    bl_label = "Ambient Occlusion"
    bl_context = "render"

    def draw_header(self, context):
        self.layout.prop(context.scene.hdribl, "use_ao", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.active = s.use_ao
        world = context.scene.world
        layout.prop(s, "ao_use_world_distance")
        if s.ao_use_world_distance and world is not None:
            layout.prop(world.light_settings, "distance")
        else:
            layout.prop(s, "ao_distance")
        _props(layout, s, ("ao_slices", "ao_steps", "ao_resolution", "ao_bent_normal", "ao_multibounce"))


class RENDER_PT_hdribl_light_probes(HDRIBLPanel, bpy.types.Panel):
    """Light Probe > Sphere objects captured from the scene (scene.hdribl use_light_probes,
    light_probe_*; gpu/light_probes.py), with EEVEE's Bake / Delete."""

    bl_label = "Light Probes"
    bl_context = "render"

    def draw_header(self, context):
        self.layout.prop(context.scene.hdribl, "use_light_probes", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        layout.active = s.use_light_probes
        _props(layout, s, ("light_probe_resolution", "light_probe_auto_update"))
        row = layout.row(align=True)
        row.operator("hdribl.light_probes_bake", icon="RENDER_STILL")
        row.operator("hdribl.light_probes_delete", icon="TRASH", text="Delete")
        if not s.light_probe_auto_update and s.light_probe_bake == 0:
            layout.label(text="Nothing baked: surfaces read the world probe only", icon="INFO")


class RENDER_PT_hdribl_ssr(HDRIBLPanel, bpy.types.Panel):
    """Screen-space reflections and refraction (scene.hdribl use_ssr_*, ssr_*; core/ssr.py)."""

    bl_label = "Screen-Space Rays"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hdribl
        _props(layout, s, ("use_ssr_reflections", "use_ssr_refraction"))
        col = layout.column()
        col.active = s.use_ssr_reflections or s.use_ssr_refraction
        _props(col, s, ("ssr_quality", "ssr_steps", "ssr_thickness", "ssr_max_distance", "ssr_max_roughness"))


class OBJECT_PT_hdribl_visibility(HDRIBLPanel, bpy.types.Panel):
    """Object > Visibility as HDR IBL reads it, as Cycles does (bridge/sync.py camera_visibility,
    shadow_catcher): seen by the camera, holdout, shadow catcher."""

    bl_label = "Visibility"
    bl_context = "object"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        ob = getattr(context, "object", None)  # the Object tab always has one
        if ob is not None:
            _props(layout, ob, ("visible_camera", "is_holdout", "is_shadow_catcher"))


class RENDER_PT_hdribl_performance(HDRIBLPanel, bpy.types.Panel):
    bl_label = "Performance"
    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(context.scene.render, "preview_pixel_size", text="Viewport Pixel Size")
        layout.prop(context.scene.hdribl, "use_hdr_pass")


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
        note = bridge.material_notes(context.material)  # what the translator ignores, one line
        if note is not None:
            layout.label(text=note, icon="INFO")
        if hasattr(context.material, "surface_render_method"):  # Blended: partial alpha blends a graph's alpha too
            layout.prop(context.material, "surface_render_method")
        layout.prop(m, "brdf")
        layout.prop(m, "color")
        if m.brdf in {"GLASS", "PORCELAIN"}:
            _props(layout, m, ("ior", "use_exact_fresnel"))
        if m.brdf == "GLASS":
            _props(layout, m, ("glass_model", "glass_roughness"))
        if m.brdf == "GLOSSY":
            _props(layout, m, ("roughness", "metallic", "ior"))


classes = (WORLD_PT_hdribl_probe, WORLD_PT_hdribl_probe_info, WORLD_PT_hdribl_probe_lights,
           VIEW3D_PT_hdribl, RENDER_PT_hdribl_exposure, RENDER_PT_hdribl_unmodelled,
           RENDER_PT_hdribl_bloom, RENDER_PT_hdribl_streaks, RENDER_PT_hdribl_flare, RENDER_PT_hdribl_afterimage,
           RENDER_PT_hdribl_white_balance, RENDER_PT_hdribl_blue_shift, RENDER_PT_hdribl_vignette,
           RENDER_PT_hdribl_antialiasing, RENDER_PT_hdribl_shadows, RENDER_PT_hdribl_ao, RENDER_PT_hdribl_light_probes,
           RENDER_PT_hdribl_ssr,
           RENDER_PT_hdribl_performance,
           OBJECT_PT_hdribl_visibility, MATERIAL_PT_hdribl)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    for panel in _compat_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def unregister():
    from . import gallery

    gallery.unregister()  # the preview collection and its thumbnails
    for panel in _compat_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
