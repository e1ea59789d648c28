"""Settings of hdribl: ``scene.hdribl`` and ``material.hdribl``.

These names are a contract for scripts and tests (``scripts/render.py``, the test suite):
keep them stable, add freely. Update callbacks only tag a redraw; the engine reads the values
through ``scene.py`` into plain dataclasses.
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


def _tag_redraw(self, context):
    """Tag the owning ID (scene or material) so the depsgraph reaches view_update."""
    self.id_data.update_tag()


EXPOSURE_MODES = (
    ("AUTO", "Automatic", "Reinhard's automatic key and exposure from the frame's luminance, adapted over time"),
    ("MANUAL", "Manual", "A fixed exposure in stops"),
)
TONEMAPS = (
    ("REINHARD_RGB", "Reinhard per Channel", "RGB / (RGB + 1) on each channel (the report's eq. 2, more saturated)"),
    ("REINHARD_LUMINANCE", "Reinhard Luminance", "L / (L + 1) on luminance with colour ratios kept (eq. 1)"),
    ("NONE", "None", "Exposure only: leave the scene-linear image to Blender's view transform (AgX, Filmic)"),
)
STORAGES = (
    ("RGBE8", "RGBE 8-bit", "Ward's RGBE in RGBA8, the report's choice: 4 bytes per texel, decoded before filtering"),
    ("RGBE16", "RGBE 16-bit", "RGBE in RGBA16: finer mantissa, 8 bytes per texel, decoded before filtering"),
    ("FP16", "Half Float", "RGBA16F: 8 bytes per texel; values above 65504 are clamped and the clamped energy reported"),
    ("FP32", "Float", "RGBA32F: exact, 16 bytes per texel"),
)
BRDFS = (
    ("MIRROR", "Mirror", "Perfect mirror: the probe seen in the reflection direction, tinted by the colour"),
    ("GLASS", "Glass", "Refraction and reflection mixed by Fresnel's term"),
    ("DIFFUSE", "Diffuse", "Lambertian: colour times irradiance over pi"),
    ("PORCELAIN", "Porcelain", "Diffuse base under a Fresnel-weighted mirror coat"),
)


class HDRIBL_SceneSettings(bpy.types.PropertyGroup):
    # --- probe -----------------------------------------------------------------------------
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
        description="Edge length in texels of each face of the probe's cube map",
        default=512,
        min=16,
        max=2048,
        update=_tag_redraw,
    )
    # --- exposure and tone mapping ---------------------------------------------------------
    exposure_mode: EnumProperty(
        name="Exposure",
        description="How the exposure of the frame is chosen",
        items=EXPOSURE_MODES,
        default="AUTO",
        update=_tag_redraw,
    )
    exposure: FloatProperty(
        name="Exposure",
        description="Exposure in stops for manual mode (0 = scene-linear radiance unchanged)",
        default=0.0,
        soft_min=-10.0,
        soft_max=10.0,
        step=10,
        update=_tag_redraw,
    )
    tonemap: EnumProperty(
        name="Tone Mapping",
        description="Curve that maps exposed radiance to display values",
        items=TONEMAPS,
        default="REINHARD_RGB",
        update=_tag_redraw,
    )
    use_bloom: BoolProperty(
        name="Bloom",
        description="Glow around bright regions (bright-pass and binomial blur on a mip chain)",
        default=True,
        update=_tag_redraw,
    )
    use_vignette: BoolProperty(
        name="Vignette",
        description="Darken the frame towards its corners",
        default=False,
        update=_tag_redraw,
    )
    # --- post (HDR pipeline) settings are added below this line ------------------------------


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


classes = (HDRIBL_SceneSettings, HDRIBL_MaterialSettings)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.hdribl = PointerProperty(type=HDRIBL_SceneSettings)
    bpy.types.Material.hdribl = PointerProperty(type=HDRIBL_MaterialSettings)


def unregister():
    del bpy.types.Material.hdribl
    del bpy.types.Scene.hdribl
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
