"""The settings bridge: ``scene.hdribl`` as the frozen settings of the pipeline (AASettings,
PostSettings)."""
from __future__ import annotations

from dataclasses import fields

import bpy

from ..core.antialias import AASettings
from ..core.gtao import AOSettings
from ..core.ssr import QUALITY_RAYS, SSRSettings
from ..core.post_settings import PostSettings
from ..core.shadows import ShadowSettings


def aa_settings(scene) -> AASettings:
    """``scene.hdribl.aa_mode`` / ``aa_samples`` / ``probe_filtering`` as AASettings
    (core/antialias.py)."""
    s = scene.hdribl
    return AASettings(mode=s.aa_mode, samples=int(s.aa_samples), probe_filtering=bool(s.probe_filtering))


def post_settings(scene) -> PostSettings:
    """Every PostSettings field from the ``scene.hdribl`` property of the same name
    (tests/test_hdr_settings.py checks that each one exists, with the same default)."""
    s = scene.hdribl
    values = {f.name: getattr(s, f.name) for f in fields(PostSettings)}
    if values["flare_dirt_image"]:  # a blend-relative path ("//dirt.png") as a file path
        values["flare_dirt_image"] = bpy.path.abspath(values["flare_dirt_image"])
    return PostSettings(**values)


def shadow_settings(scene) -> ShadowSettings:
    """``scene.hdribl``'s shadow settings (use_shadows, shadow_map_size, shadow_soft,
    shadow_samples, shadow_bias) as ShadowSettings (core/shadows.py)."""
    s = scene.hdribl
    return ShadowSettings(use_shadows=bool(s.use_shadows), map_size=int(s.shadow_map_size), soft=bool(s.shadow_soft),
                          samples=int(s.shadow_samples), bias=float(s.shadow_bias))
def ao_distance(scene) -> float:
    """The AO radius: Blender's World > Ambient Occlusion > Distance
    (``world.light_settings.distance``, what Cycles' AO reads), or ``scene.hdribl.ao_distance``
    when the scene overrides it or has no World."""
    s = scene.hdribl
    if s.ao_use_world_distance and scene.world is not None:
        return float(scene.world.light_settings.distance)
    return float(s.ao_distance)


AO_RESOLUTIONS = {"FULL": 1, "HALF": 2, "QUARTER": 4}  # scene.hdribl.ao_resolution -> AOSettings.resolution


def ao_settings(scene) -> AOSettings | None:
    """``scene.hdribl.use_ao`` and the AO settings as core/gtao.py AOSettings; None when off."""
    s = scene.hdribl
    if not s.use_ao:
        return None
    return AOSettings(distance=ao_distance(scene), slices=int(s.ao_slices), steps=int(s.ao_steps),
                      bent_normal=bool(s.ao_bent_normal), multibounce=bool(s.ao_multibounce),
                      resolution=AO_RESOLUTIONS[s.ao_resolution])


def ssr_settings(scene) -> SSRSettings | None:
    """``scene.hdribl`` screen-space reflections / refraction as core/ssr.py SSRSettings; None
    when both are off."""
    s = scene.hdribl
    if not (s.use_ssr_reflections or s.use_ssr_refraction):
        return None
    return SSRSettings(reflections=bool(s.use_ssr_reflections), refraction=bool(s.use_ssr_refraction),
                       steps=int(s.ssr_steps), thickness=float(s.ssr_thickness),
                       max_distance=float(s.ssr_max_distance), lobe_rays=QUALITY_RAYS[s.ssr_quality],
                       max_roughness=float(s.ssr_max_roughness))
