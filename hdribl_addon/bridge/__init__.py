"""The bridge: Blender's data -> the plain dataclasses of core/scene_data.py.

Nothing past this package sees ``bpy``; the GPU pipeline (``gpu/``) sees only what it returns.
One module per concern, as Cycles' ``intern/cycles/blender/`` keeps them:

- ``probe``: which light probe a scene asks for (World settings, Environment Texture, default);
- ``settings``: ``scene.hdribl`` as AASettings / PostSettings;
- ``materials``: a material's ``hdribl`` settings or node tree as MaterialData;
- ``meshes``: evaluated meshes as triangle-corner arrays (MeshData), kept by fingerprint;
- ``cameras``: the render camera, the viewport's view, render size and border;
- ``lights``: Sun lamps as directional lights (DirectLight);
- ``sync``: SceneBridge, the depsgraph walk that assembles a FrameData from all of them.

The names below are the bridge's public surface (what engine, ui, tests and scripts use).
"""
from __future__ import annotations


class BridgeError(Exception):
    """A scene the engine cannot render (no camera, unusable probe); shown to the user."""


# the submodules import BridgeError from here, so they come after it
from .cameras import border_rect, render_camera, render_size, viewport_camera  # noqa: E402
from .materials import HOLDOUT, derived_material, material_data, material_note, material_notes  # noqa: E402
from .meshes import clear_extracted, mesh_arrays, mesh_requests  # noqa: E402
from .probe import (  # noqa: E402
    DEFAULT_PROBE_NAME, SHIPPED_PROBES, default_probe_path, missing_world_image, probe_request, scene_warnings,
    world_background,
    world_environment,
)
from .settings import aa_settings, post_settings, shadow_settings  # noqa: E402
from .sync import SceneBridge, camera_visibility, render_warnings  # noqa: E402

__all__ = [
    "BridgeError", "DEFAULT_PROBE_NAME", "HOLDOUT", "SHIPPED_PROBES", "SceneBridge", "aa_settings", "border_rect",
    "clear_extracted", "default_probe_path", "derived_material", "material_data", "material_note",
    "material_notes", "mesh_arrays", "mesh_requests", "missing_world_image", "render_warnings", "camera_visibility", "post_settings", "probe_request",
    "render_camera", "render_size", "scene_warnings", "shadow_settings", "viewport_camera", "world_background", "world_environment",
]
