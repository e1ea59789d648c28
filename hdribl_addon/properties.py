"""Settings of hdribl, one PropertyGroup per ID as Cycles does it:

* ``world.hdribl``: the light probe (file, layout, rotation, GPU storage, cube size, irradiance
  method). A probe is world data: scenes that share a World share its probe.
* ``scene.hdribl``: exposure, tone mapping and effects (camera-like settings of one scene); the
  post settings among them are declared once, in core/post_settings.py SETTINGS, and made
  into properties here.
* ``material.hdribl``: the BRDF.

A scene without a World is lit by the shipped default probe with the default settings below
(bridge/probe.py ``probe_request``); the probe panel offers to add a World.

Files saved before the probe settings moved to the World keep them in ``scene.hdribl``:
version_update.py moves them to the scene's World when such a file is opened.

These names are a contract for scripts and tests (``scripts/render.py``, the test suite):
keep them stable, add freely. Update callbacks only tag a redraw; the engine reads the values
through the bridge (``bridge/``) into plain dataclasses.
"""
from __future__ import annotations

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .core import gtao, light_probe, post_settings, probe_lights
from .core import shadows as core_shadows
from .core import ssr as core_ssr


def _tag_redraw(self, context):
    """Tag the owning ID (world, scene or material) so the depsgraph reaches view_update."""
    self.id_data.update_tag()


STORAGES = (
    ("RGBE8", "RGBE 8-bit", "Ward's RGBE in RGBA8, the report's choice: 4 bytes per texel, decoded before filtering"),
    ("RGBE16", "RGBE 16-bit", "RGBE in RGBA16: finer mantissa, 8 bytes per texel, decoded before filtering"),
    ("FP16", "Half Float", "RGBA16F: 8 bytes per texel; values above 65504 are clamped and the clamped energy reported"),
    ("FP32", "Float", "RGBA32F: exact, 16 bytes per texel"),
)
PROBE_LAYOUTS = (
    ("AUTO", "Automatic", "2:1 latitude-longitude, 4:3 / 3:4 crosses, square mirror ball, *_px files six faces"),
    ("LATLONG", "Latitude-Longitude", "Equirectangular, as Blender's Environment Texture reads it"),
    ("ANGULAR", "Angular Map", "Debevec light probe: radius proportional to the angle from the centre (-Y)"),
    ("MIRROR_BALL", "Mirror Ball", "Chrome ball seen from -Y, as Blender's Mirror Ball projection reads it"),
    ("VCROSS", "Vertical Cross", "Cube faces in a 3:4 vertical cross (Y-up faces, -Z rotated 180 degrees)"),
    ("HCROSS", "Horizontal Cross", "Cube faces in a 4:3 horizontal cross (Y-up faces)"),
    ("FACES", "Six Face Files", "Six files named *_px, *_nx, *_py, *_ny, *_pz, *_nz (or posx..., right/left...)"),
)
IRRADIANCES = (
    ("CONVOLUTION", "Convolution Cube", "The report's cosine-convolved cube map (16 texels per face): 0.2-1 % mean error on the shipped probes"),
    ("SH9", "Spherical Harmonics", "Nine coefficients (Ramamoorthi and Hanrahan), windowed so they are never negative: faster to build, 2-24 % mean error under a sun"),
)
AA_MODES = (
    ("NONE", "None", "One sample at each pixel centre: stair-stepped edges"),
    ("SUPERSAMPLE", "Supersampling", "Draw the scene at k x k the resolution (k x k = the largest square not above Samples) and average each k x k block in scene-linear HDR"),
    ("JITTER", "Jittered Accumulation", "Draw the scene once per sample, each moved by a sub-pixel offset, and average them in HDR; the viewport adds one sample per redraw while the view stands still"),
)
SSR_QUALITIES = (
    ("LOW", "Low", "One ray per pixel along the mirror direction, faded out with roughness"),
    ("MEDIUM", "Medium", "Four rays spread over the glossy lobe of rough surfaces"),
    ("HIGH", "High", "Eight rays spread over the glossy lobe of rough surfaces"),
)
AO_RESOLUTIONS = (
    ("FULL", "Full", "At the frame's size (four times the cost of half)"),
    ("HALF", "Half", "At half the frame's width and height; silhouettes take no occlusion where the coarser image saw another surface"),
    ("QUARTER", "Quarter", "At a quarter of the frame's width and height: cheapest, softest"),
)
LIGHT_PROBE_RESOLUTIONS = tuple((str(n), str(n), f"{n} x {n} texels per face") for n in light_probe.RESOLUTIONS)
BRDFS = (
    ("MIRROR", "Mirror", "Perfect mirror: the probe seen in the reflection direction, tinted by the colour"),
    ("GLASS", "Glass", "Refraction and reflection mixed by Fresnel's term"),
    ("DIFFUSE", "Diffuse", "Lambertian: colour times irradiance over pi"),
    ("PORCELAIN", "Porcelain", "Diffuse base under a Fresnel-weighted mirror coat"),
    ("GLOSSY", "Glossy", "GGX microfacet reflection with roughness (split-sum image-based lighting) over a diffuse base, or a metal"),
)


def _gallery_items(self, context):
    from .ui import gallery

    return gallery.items(self, context)


def _gallery_get(self) -> int:
    from .ui import gallery

    return gallery.index_of(self)


def _gallery_set(self, value: int) -> None:
    from .ui import gallery

    gallery.choose(self, value)


class HDRIBL_WorldSettings(bpy.types.PropertyGroup):
    use_world_environment: BoolProperty(
        name="Use World Environment Texture",
        description="Light the scene with the World's Environment Texture image (its projection and Mapping rotation included), as Cycles and EEVEE show it, instead of the probe file",
        default=False,
        update=_tag_redraw,
    )
    gallery: EnumProperty(
        name="Probe Gallery",
        description="The shipped probes and recently used probe files; choosing one sets the probe file",
        items=_gallery_items,
        get=_gallery_get,
        set=_gallery_set,
        options={"SKIP_SAVE"},
    )
    probe: StringProperty(
        name="Probe",
        description="Light probe image (.hdr, .exr). Empty: the World's Environment Texture image if there is one, else the default shipped probe",
        subtype="FILE_PATH",
        default="",
        update=_tag_redraw,
    )
    storage: EnumProperty(
        name="Storage",
        description="How the probe's cube map is stored on the GPU",
        items=STORAGES,
        default="FP32",
        update=_tag_redraw,
    )
    cube_size: IntProperty(
        name="Cube Size",
        description="Edge length in texels of each cube face. 1024 keeps the background within 0.2 % of the latitude-longitude image for probes up to 4K wide; 512 builds 3x faster at about 1 % error",
        default=1024,
        min=16,
        max=2048,
        update=_tag_redraw,
    )
    probe_layout: EnumProperty(
        name="Probe Layout",
        description="How the probe image maps to directions (Automatic: from the aspect ratio and file name)",
        items=PROBE_LAYOUTS,
        default="AUTO",
        update=_tag_redraw,
    )
    probe_rotation: FloatProperty(
        name="Probe Rotation",
        description="Rotation of the probe about the vertical axis (added to the World's Mapping rotation)",
        subtype="ANGLE",
        default=0.0,
        update=_tag_redraw,
    )
    irradiance: EnumProperty(
        name="Irradiance",
        description="How diffuse and porcelain materials get the probe's irradiance",
        items=IRRADIANCES,
        default="CONVOLUTION",
        update=_tag_redraw,
    )
    # --- lights out of the probe (issue 26, core/probe_lights.py) -----------------------------
    use_probe_lights: BoolProperty(
        name="Probe Lights",
        description="Take the probe's dominant suns and lamps out of it (its light above the threshold, in concentrated regions) and light the scene with them as directional lights that cast shadows; the probe keeps the rest for its diffuse and glossy light, the background still shows the whole probe",
        default=False,
        update=_tag_redraw,
    )
    sun_threshold: FloatProperty(
        name="Threshold",
        description="Radiance above which a texel's excess goes into a light, compared with its largest channel as EEVEE's World > Settings > Sun threshold is (same default, 10); the probe keeps the texel clamped to this value",
        default=probe_lights.DEFAULT_THRESHOLD,
        min=0.0,
        soft_max=1000.0,
        update=_tag_redraw,
    )
    light_count: IntProperty(
        name="Lights",
        description="Most lights taken out of the probe, the most energetic first; each one costs a shadow map (up to 4 with the Sun lamps; more light unshadowed)",
        default=probe_lights.DEFAULT_COUNT,
        min=0,
        max=probe_lights.MAX_COUNT,
        update=_tag_redraw,
    )
    # --- end of the probe lights ---------------------------------------------------------------


class HDRIBL_SceneSettings(bpy.types.PropertyGroup):
    # The post settings (exposure, adaptation, bloom, vignette, tone mapping, effects) are made
    # from their one declaration, core/post_settings.py SETTINGS: _add_post_settings below.
    show_hud: BoolProperty(
        name="Exposure HUD",
        description="Show the automatic exposure at work in the corner of the Rendered viewport: current and target EV, log-average, key range and key, a log-luminance histogram and the time of each pass group. Never part of a render",
        default=False,
        update=_tag_redraw,
    )
    use_hdr_pass: BoolProperty(
        name="HDR Pass",
        description="Also write the scene-linear radiance (before exposure and tone mapping) as a render pass named HDR. Off (the default, as Blender's own passes), a final render reads back and writes only the Combined image",
        default=False,
    )
    use_animation_track: BoolProperty(
        name="Exposure Track",
        description="Animation renders (Render Animation, Ctrl+F12) first compute the exposure track: a "
                    "low-resolution pre-pass over the scene's frame range, adapted once, so every frame equals "
                    "the same frame of a scripts/render.py or render-farm render of the range",
        default=True,
    )
    # --- geometry anti-aliasing (core/antialias.py; README: Anti-aliasing) --------------------
    # default 2 x 2 supersampling: the best quality whose 1080p frame stays within 2 x the time
    # of AA off on llvmpipe (scripts/bench.py case aa: 1.68 x CPU time; 3 x 3 costs 3.1 x)
    aa_mode: EnumProperty(
        name="Anti-Aliasing",
        description="How edges are smoothed (in scene-linear HDR, before the exposure and tone mapping)",
        items=AA_MODES,
        default="SUPERSAMPLE",
        update=_tag_redraw,
    )
    aa_samples: IntProperty(
        name="Samples",
        description="Samples per pixel (supersampling uses the largest square grid not above it: 4 = 2 x 2, 9 = 3 x 3)",
        default=4,
        min=1,
        max=64,
        soft_max=16,
        update=_tag_redraw,
    )
    # footprint-filtered probe lookups (core/footprint.py; README: Probe Filtering). Off by
    # default: with the default 2 x 2 supersampling a 1080p frame on llvmpipe costs 2.89 x the
    # CPU time of AA off (scripts/bench.py case aa; 2.04 x without) for 0.28 % -> 0.27 % error
    # at 1080p, above the 2 x rule; small or distant mirrors gain most (96 x 96: 0.40 x -> 0.155 x)
    probe_filtering: BoolProperty(
        name="Probe Filtering",
        description="Mirror, glass and background lookups read the probe's mip level that matches the pixel's footprint, so small or distant curved mirrors do not shimmer or show moire (off: every lookup reads the finest level). Costs about two lookups per lookup on a software renderer, little on a GPU",
        default=False,
        update=_tag_redraw,
    )
    # --- issue 25, Blender's render contract: camera cuts (core/exposure_track.py cut_indices) --
    use_camera_cuts: BoolProperty(
        name="Camera Cuts",
        description="When the active camera changes (a timeline marker bound to a camera, a script setting the scene's camera), the automatic exposure starts again at the new shot's target, as on a render's first frame, instead of adapting from the previous shot's (animation renders, exposure tracks, the viewport's camera view)",
        default=True,
        update=_tag_redraw,
    )
    # --- shadows of the directional lights (issue 26, core/shadows.py; README: Shadows) --------
    use_shadows: BoolProperty(
        name="Shadows",
        description="The probe's lights and the Sun lamps cast shadows (one shadow map each, up to 4); off, they light every surface unshadowed",
        default=True,
        update=_tag_redraw,
    )
    shadow_map_size: EnumProperty(
        name="Map Size",
        description="Texels per side of each light's shadow map, fitted to the bounds of the visible objects: larger maps give sharper, more exact shadows in a large scene",
        items=(("512", "512", ""), ("1024", "1024", ""), ("2048", "2048", ""), ("4096", "4096", "")),
        default="2048",
        update=_tag_redraw,
    )
    shadow_soft: BoolProperty(
        name="Soft Shadows",
        description="Penumbrae that widen with the distance to the blocker and the light's angular size (percentage-closer soft shadows); off, every shadow has the same one-texel edge",
        default=True,
        update=_tag_redraw,
    )
    shadow_samples: IntProperty(
        name="Samples",
        description="Shadow-map taps per pixel and light, each reading 2 x 2 texels, for the blocker search and again for the filter: more gives smoother penumbrae and costs time",
        default=core_shadows.ShadowSettings().samples,
        min=1,
        max=64,
        soft_max=32,
        update=_tag_redraw,
    )
    shadow_bias: FloatProperty(
        name="Bias",
        description="How far (in shadow-map texels) a receiver is moved towards the light and along its normal before the test: too little shows acne (stripes on lit surfaces), too much lifts shadows off their contact",
        default=core_shadows.ShadowSettings().bias,
        min=0.0,
        soft_max=4.0,
        update=_tag_redraw,
    )
    # --- end of the shadows ---------------------------------------------------------------------
    # --- ambient occlusion of the probe's light (issue 26, core/gtao.py; README: Ambient Occlusion)
    # On by default at quarter resolution: the 1080p bench frame (scripts/bench.py case ao_frame,
    # demo) costs 1.00-1.06 x the CPU time of AO off on llvmpipe (half resolution 1.11-1.14 x); a
    # frame that is all AO-receiving diffuse surfaces (case ao_frame, contact) 1.38-1.44 x (half
    # 1.85-1.97 x; docs/measurements.md, Ambient occlusion)
    use_ao: BoolProperty(
        name="Ambient Occlusion",
        description="Darken the probe's light where the scene hides the sky: contacts, creases and the undersides of objects resting on others (screen-space horizon-based AO, GTAO). Viewport and final render alike",
        default=True,
        update=_tag_redraw,
    )
    ao_use_world_distance: BoolProperty(
        name="World Distance",
        description="Use the World's Ambient Occlusion Distance (World properties, what Cycles' AO uses) as the radius within which other surfaces occlude; off: the Distance below",
        default=True,
        update=_tag_redraw,
    )
    ao_distance: FloatProperty(
        name="Distance",
        description="Radius within which other surfaces occlude, when the World's distance is not used (or the scene has no World)",
        default=gtao.DEFAULT_DISTANCE,
        min=0.0,
        soft_max=100.0,
        subtype="DISTANCE",
        unit="LENGTH",
        update=_tag_redraw,
    )
    ao_slices: IntProperty(
        name="Slices",
        description="Directions searched per pixel (each both ways); more are smoother and cost more",
        default=gtao.DEFAULT_SLICES,
        min=1,
        max=8,
        update=_tag_redraw,
    )
    ao_steps: IntProperty(
        name="Steps",
        description="Depth samples per direction; more find thinner occluders and cost more",
        default=gtao.DEFAULT_STEPS,
        min=1,
        max=16,
        update=_tag_redraw,
    )
    ao_bent_normal: BoolProperty(
        name="Bent Normals",
        description="Look the diffuse light up along the mean unoccluded direction instead of the normal",
        default=True,
        update=_tag_redraw,
    )
    ao_resolution: EnumProperty(
        name="Resolution",
        description="The size at which the occlusion is computed, against the frame's",
        items=AO_RESOLUTIONS,
        default="QUARTER",
        update=_tag_redraw,
    )
    ao_multibounce: BoolProperty(
        name="Bounces Approximation",
        description="Brighten the occlusion of light surfaces by the light they bounce between them (GTAO's multi-bounce fit with the material's colour)",
        default=True,
        update=_tag_redraw,
    )
    # --- end of ambient occlusion ---------------------------------------------------------------
    # --- light probes captured from the scene (issue 28, core/light_probe.py; README: Light Probes)
    # Blender's Light Probe > Sphere objects, captured at 128 texels per face by default: a
    # capture is six renders of that size (bench case light_probe, docs/measurements.md), and
    # 128 is what a room's reflections on a sphere need at the frame sizes
    use_light_probes: BoolProperty(
        name="Light Probes",
        description="Capture each Light Probe > Sphere object (EEVEE's reflection probes) from the scene and let the surfaces within its influence reflect and be lit by it, blended with the world over its falloff. Viewport and final render alike",
        default=True,
        update=_tag_redraw,
    )
    light_probe_resolution: EnumProperty(
        name="Resolution",
        description="Texels per cube face of each capture (six renders of this size each)",
        items=LIGHT_PROBE_RESOLUTIONS,
        default=str(light_probe.DEFAULT_RESOLUTION),
        update=_tag_redraw,
    )
    light_probe_auto_update: BoolProperty(
        name="Auto Update",
        description="Capture again whenever something within a probe's clip distance changed (meshes, transforms, materials, the world, the lights); off: keep the baked capture until Bake Light Probes",
        default=True,
        update=_tag_redraw,
    )
    light_probe_bake: IntProperty(
        name="Bake",
        description="Set by Bake Light Probes (a new value captures again) and Delete Light Probes (0: nothing baked)",
        default=1,
        min=0,
        options={"HIDDEN"},
    )
    # --- end of the light probes ----------------------------------------------------------------
    # --- screen-space reflections and refraction (issue 28, core/ssr.py; README: Reflections)
    # Defaults from the speed-against-error curves (docs/measurements.md, "Screen-space reflections
    # and refraction"; python -m bench --case ssr_frame, the bench frame, CPU time / wall time
    # against both off, Blender 5.0.1 on llvmpipe, two runs): reflections alone 1.20-1.29 /
    # 1.18-1.36 x: on (budget 1.4 x). Refraction alone 1.27-1.62 / 1.31-1.33 x, with the
    # reflections 1.71-1.95 / 1.60-2.03 x (each glass pixel marches two rays at the 2 x 2
    # supersampled size):
    # refraction is off by default. Ray Steps 24: the reflected box's median error against 256
    # steps is 0.9 % (p90 24 %); 16 steps 1.5 % (p90 96 %: rays that miss), 32 steps 0.36 % (7 %)
    use_ssr_reflections: BoolProperty(
        name="Screen-Space Reflections",
        description="Mirror, glossy and porcelain surfaces reflect the objects on screen (traced through the depth buffer); where a ray leaves the screen or hits nothing they reflect the probe. Viewport and final render alike",
        default=True,
        update=_tag_redraw,
    )
    use_ssr_refraction: BoolProperty(
        name="Screen-Space Refraction",
        description="Glass shows the objects behind it along its refracted rays (and, with reflections on, the objects it reflects), the probe where a ray leaves the screen; off by default: it about doubles the cost of glass",
        default=False,
        update=_tag_redraw,
    )
    ssr_quality: EnumProperty(
        name="Quality",
        description="Rays per pixel on rough surfaces",
        items=SSR_QUALITIES,
        default="MEDIUM",
        update=_tag_redraw,
    )
    ssr_steps: IntProperty(
        name="Ray Steps",
        description="Depth samples along each ray on screen; more find thinner objects and cost more",
        default=core_ssr.DEFAULT_STEPS,
        min=1,
        max=256,
        soft_max=96,
        update=_tag_redraw,
    )
    ssr_thickness: FloatProperty(
        name="Thickness",
        description="How deep each surface is assumed to be behind what the camera sees: a ray that passes further behind it goes on",
        default=core_ssr.DEFAULT_THICKNESS,
        min=0.0,
        soft_max=5.0,
        subtype="DISTANCE",
        unit="LENGTH",
        update=_tag_redraw,
    )
    ssr_max_distance: FloatProperty(
        name="Max Distance",
        description="How far along a ray objects are searched",
        default=core_ssr.DEFAULT_MAX_DISTANCE,
        min=0.0,
        soft_max=1000.0,
        subtype="DISTANCE",
        unit="LENGTH",
        update=_tag_redraw,
    )
    ssr_max_roughness: FloatProperty(
        name="Max Roughness",
        description="Surfaces rougher than this reflect only the probe (the screen's reflections fade out from half of it)",
        default=core_ssr.SSRSettings().max_roughness,
        min=0.0,
        max=1.0,
        update=_tag_redraw,
    )


_PROPERTY = {"FLOAT": FloatProperty, "INT": IntProperty, "BOOL": BoolProperty, "ENUM": EnumProperty,
             "STRING": StringProperty}


def _add_post_settings(cls) -> None:
    """One property of ``cls`` per core/post_settings.py SETTINGS entry, from its declaration
    (name, default, ranges, label, description); a change redraws the viewport unless the
    setting says not to."""
    for setting in post_settings.SETTINGS:
        options = setting.property_options()
        if setting.redraw:
            options["update"] = _tag_redraw
        cls.__annotations__[setting.name] = _PROPERTY[setting.kind](**options)


_add_post_settings(HDRIBL_SceneSettings)


GLASS_MODELS = (
    ("TWO_INTERFACE", "Two Interfaces",
     "Refract into the mesh and out through its back faces (a back-face pass, Wyman 2005), with Fresnel's term and total internal reflection at both surfaces"),
    ("SINGLE", "Single Interface", "The report's model: one refraction at the visible surface, looked up in the probe directly (cheaper; a thin shell)"),
    ("THIN", "Thin Walled", "A pane of no thickness: reflection and transmission through two parallel interfaces, seen straight through (what Two Interfaces does on an open mesh)"),
)


class HDRIBL_MaterialSettings(bpy.types.PropertyGroup):
    brdf: EnumProperty(
        name="BRDF",
        description="How the probe lights this material",
        items=BRDFS,
        default="MIRROR",
        update=_tag_redraw,
    )
    color: FloatVectorProperty(
        name="Color",
        description="Tint of the reflection (mirror), transmission (glass) or diffuse albedo",
        subtype="COLOR",
        size=3,
        min=0.0,
        max=1.0,
        default=(1.0, 1.0, 1.0),
        update=_tag_redraw,
    )
    ior: FloatProperty(
        name="IOR",
        description="Index of refraction, for glass refraction and the Fresnel term",
        default=1.5,
        min=1.0,
        soft_max=3.0,
        update=_tag_redraw,
    )
    use_exact_fresnel: BoolProperty(
        name="Exact Fresnel",
        description="Use the exact dielectric Fresnel equations instead of Schlick's approximation (glass and porcelain; differs mostly at grazing angles)",
        default=False,
        update=_tag_redraw,
    )
    glass_model: EnumProperty(
        name="Glass Model",
        description="How glass refracts the probe",
        items=GLASS_MODELS,
        default="TWO_INTERFACE",
        update=_tag_redraw,
    )
    glass_roughness: FloatProperty(
        name="Roughness",
        description="GGX roughness of the glass's reflection and transmission: above 0 both read the prefiltered radiance (frosted glass)",
        default=0.0,
        min=0.0,
        max=1.0,
        update=_tag_redraw,
    )
    roughness: FloatProperty(
        name="Roughness",
        description="GGX roughness of the glossy reflection (0 is a mirror, 1 fully rough)",
        default=0.5,
        min=0.0,
        max=1.0,
        update=_tag_redraw,
    )
    metallic: FloatProperty(
        name="Metallic",
        description="Blend from a dielectric (specular layer from the IOR over a diffuse base) to a metal tinted by the colour",
        default=0.0,
        min=0.0,
        max=1.0,
        update=_tag_redraw,
    )


classes = (HDRIBL_WorldSettings, HDRIBL_SceneSettings, HDRIBL_MaterialSettings)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.World.hdribl = PointerProperty(type=HDRIBL_WorldSettings)
    bpy.types.Scene.hdribl = PointerProperty(type=HDRIBL_SceneSettings)
    bpy.types.Material.hdribl = PointerProperty(type=HDRIBL_MaterialSettings)


def unregister():
    del bpy.types.Material.hdribl
    del bpy.types.Scene.hdribl
    del bpy.types.World.hdribl
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
