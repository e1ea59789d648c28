"""The light-probe bridge: Blender's Light Probe > Sphere objects (EEVEE's reflection probes) as
core/light_probe.py LocalProbe, and scene.hdribl's light-probe settings (issue 28).

A sphere probe's influence is its ``influence_type`` (ELIPSOID or BOX) of radius
``influence_distance`` with ``falloff``, in the object's frame (its scale stretches it, as in
EEVEE); its parallax volume the same, or ``parallax_type`` / ``parallax_distance`` with
``use_custom_parallax``; ``clip_start`` / ``clip_end`` are the capture's near and far. The
version differences (the type's name, intensity) go through compat.py. Plane and volume probes
are not modelled (sync.py names them in the render warning).
"""
from __future__ import annotations

import numpy as np

from .. import compat
from ..core.light_probe import LightProbeSettings, LocalProbe


def is_sphere_probe(obj) -> bool:
    return obj.type == "LIGHT_PROBE" and obj.data is not None and compat.is_sphere_probe(obj.data)


def local_probe(obj, matrix) -> LocalProbe:
    """The LocalProbe of a sphere probe instance with world matrix ``matrix``."""
    lp = obj.data
    infl = float(lp.influence_distance)
    custom = bool(lp.use_custom_parallax)
    name = obj.original.name if obj.original is not None else obj.name
    return LocalProbe(name=name, matrix=tuple(float(x) for x in np.asarray(matrix, np.float64).ravel()),
                      influence_type=str(lp.influence_type), influence_distance=infl, falloff=float(lp.falloff),
                      clip_start=float(lp.clip_start), clip_end=float(lp.clip_end),
                      parallax_type=str(lp.parallax_type if custom else lp.influence_type),
                      parallax_distance=float(lp.parallax_distance) if custom else infl,
                      intensity=compat.light_probe_intensity(lp))


def light_probe_settings(scene, probes: tuple) -> LightProbeSettings | None:
    """scene.hdribl's light-probe settings with the frame's sphere probes; None when off or
    when the scene has none (the frame then renders as without the feature)."""
    s = scene.hdribl
    if not s.use_light_probes or not probes:
        return None
    return LightProbeSettings(probes=tuple(probes), resolution=int(s.light_probe_resolution),
                              auto_update=bool(s.light_probe_auto_update), bake_token=int(s.light_probe_bake))


def probe_notes(scene) -> list[str]:
    """What the scene's sphere probes set that is not modelled, one line (render warning): a
    Visibility Collection (the captures see every object not hidden from sphere probes by its
    own Object > Visibility > Light Probes > Sphere)."""
    names = sorted(o.name for o in scene.objects if is_sphere_probe(o) and not o.hide_render
                   and getattr(o.data, "visibility_collection", None) is not None)
    if not names:
        return []
    return [f"light probe visibility collection ({', '.join(repr(n) for n in names[:3])}): not modelled, "
            "the capture sees every object that Object > Visibility > Light Probes > Sphere does not hide"]
