"""What differs between the Blender versions hdribl supports (4.5 LTS, 5.0, 5.3), in one place.

Every version check of the project lives here; the rest of the code calls these functions.
Differences that are handled the same way on every version (so need no check) are listed too,
with the place that handles them: docs/platform.md has the measurements.

| difference                                            | versions       | handled by                           |
|-------------------------------------------------------|----------------|--------------------------------------|
| ``shared`` arrays in Python compute sources dropped   | 5.1+           | gpu/shader_lib.py ``_shared_source`` |
|   (every compute shader failed to compile)            |                |   (typedef source, all versions)     |
| ``uniform_sampler`` also writes uniform location 0    | 5.1+ (OpenGL)  | gpu/shader_lib.py ``_check_bindable``|
|   (first sampler read the last-bound texture)         |                |   (a push constant in use, all)      |
| RenderEngine class registered at exit: 4.5 leaks and  | 4.5, 5.0, 5.3  | atexit unregister in ``__init__`` and|
|   hangs, 5.0/5.3 segfault                             |                |   ``headless`` (all versions)        |
| image format: multilayer EXR needs ``media_type``     | 5.0+           | :func:`set_image_format`             |
| EEVEE's engine id ``BLENDER_EEVEE_NEXT``               | 4.2-4.5        | :func:`eevee_engine_id`              |
| extension ``blender_version_min``                     | 4.2+ (format)  | blender_manifest.toml: 4.5.0         |
| Light Probe > Sphere: type ``SPHERE`` (``CUBEMAP``    | 4.1+ / 4.0     | :func:`is_sphere_probe`              |
|   before 4.1); ``intensity`` gone with EEVEE Next;    | (4.5, 5.0, 5.3 |   :func:`light_probe_intensity`      |
|   influence/parallax/clip names the same (checked)    |   alike)       |                                      |
| ``Action.fcurves`` gone: F-curves live in the layered | 5.0+           | :func:`action_fcurves`               |
|   action's channelbags (4.4+ has both)                |                |                                      |

``bpy`` is imported lazily so gpu/ and core/ (which never import bpy) stay importable anywhere.
"""
from __future__ import annotations


def blender_version() -> tuple[int, int, int]:
    import bpy

    return tuple(bpy.app.version)


def set_image_format(image_settings, file_format: str) -> None:
    """``image_settings.file_format = file_format`` on every version.

    5.0 split the format into ``media_type`` (IMAGE, MULTI_LAYER_IMAGE, VIDEO) and
    ``file_format``; the multilayer EXR is then media type MULTI_LAYER_IMAGE with format
    OPEN_EXR_MULTILAYER, set in that order. 4.5 has no ``media_type``."""
    if blender_version() >= (5, 0, 0):
        image_settings.media_type = "MULTI_LAYER_IMAGE" if file_format == "OPEN_EXR_MULTILAYER" else "IMAGE"
    image_settings.file_format = file_format


def image_format_fields() -> tuple[str, ...]:
    """The ImageFormatSettings fields that select a format, in the order they must be set."""
    return ("media_type", "file_format") if blender_version() >= (5, 0, 0) else ("file_format",)


def eevee_engine_id() -> str:
    """EEVEE's ``scene.render.engine`` id: BLENDER_EEVEE_NEXT in 4.2-4.5, BLENDER_EEVEE again in 5.0+."""
    import bpy

    engines = {e.identifier for e in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items}
    return "BLENDER_EEVEE" if "BLENDER_EEVEE" in engines else "BLENDER_EEVEE_NEXT"


def action_fcurves(action) -> list:
    """Every F-curve of ``action``. 4.4+ actions are layered (layers -> strips -> channelbags ->
    fcurves); 5.0 removed the legacy ``Action.fcurves``, which 4.5 still has."""
    if blender_version() >= (5, 0, 0):
        return [fc for layer in action.layers for strip in layer.strips for bag in strip.channelbags
                for fc in bag.fcurves]
    return list(action.fcurves)


def blended_render_method(material) -> bool:
    """Whether the material asks to be drawn blended: ``Material.surface_render_method``
    'BLENDED' (4.2+; 'DITHERED' is the default), else the legacy ``blend_method`` 'BLEND'."""
    method = getattr(material, "surface_render_method", None)
    if method is not None:
        return method == "BLENDED"
    return getattr(material, "blend_method", "OPAQUE") == "BLEND"


def alpha_clip_threshold(material) -> float:
    """The material's alpha-clip threshold: ``Material.alpha_threshold`` (the legacy
    blend-mode setting, still on 4.5 and 5.0), 0.5 where a version lacks it."""
    return float(getattr(material, "alpha_threshold", 0.5))


def is_sphere_probe(probe) -> bool:
    """Whether LightProbe data is a sphere (reflection) probe: type SPHERE since 4.1 (CUBEMAP
    before). 4.5, 5.0 and 5.3 share influence_type, influence_distance, falloff, clip_start,
    clip_end, use_custom_parallax, parallax_type and parallax_distance (checked on each)."""
    return probe.type in ("SPHERE", "CUBEMAP")


def light_probe_intensity(probe) -> float:
    """The probe's radiance scale: ``LightProbe.intensity`` where a version has it (legacy
    EEVEE), 1 on 4.5, 5.0 and 5.3, which have none."""
    return float(getattr(probe, "intensity", 1.0))
