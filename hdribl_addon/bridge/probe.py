"""The probe bridge: which light probe a scene asks for (``world.hdribl``, the World's
Environment Texture, the shipped default) as a ProbeRequest, and the warnings about it."""
from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass

import bpy

from ..core.scene_data import ProbeRequest

ADDON_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED_PROBES = os.path.join(os.path.dirname(ADDON_DIR), "probes")
DEFAULT_PROBE_NAME = "courtyard.exr"


def default_probe_path() -> str:
    """The shipped default probe, falling back to the same HDRI bundled with Blender."""
    p = os.path.join(SHIPPED_PROBES, DEFAULT_PROBE_NAME)
    if os.path.isfile(p):
        return p
    return os.path.join(bpy.utils.system_resource("DATAFILES", path="studiolights/world"), DEFAULT_PROBE_NAME)


@dataclass(frozen=True)
class WorldEnvironment:
    """What the World's Environment Texture says about the probe."""

    path: str
    rotation: float  # radians about Z, in hdribl's convention (lookup = Rz(rotation) d)
    layout: str  # LATLONG or MIRROR_BALL (the node's projection)


def _packed_image_path(image) -> str:
    """A packed image written once to the cache folder (OpenImageIO reads files)."""
    data = image.packed_file.data
    digest = hashlib.sha256(data).hexdigest()[:20]
    ext = os.path.splitext(image.filepath)[1] or (".exr" if image.file_format == "OPEN_EXR" else ".hdr")
    folder = os.path.join(tempfile.gettempdir(), "hdribl_packed")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, digest + ext)
    if not os.path.isfile(path):
        tmp = f"{path}.{os.getpid()}.tmp"  # one per process: two may unpack the same image at once
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    return path


@dataclass(frozen=True)
class WorldBackground:
    """The World's surface as Cycles reads it, where it is a Background node: ``strength`` (its
    Strength, when not linked), ``color`` (its Color when nothing feeds it, linear RGB, else
    None), ``texture`` (the Environment Texture node linked to its Color, else None) and
    ``notes``: what of it is not modelled (named in the render warning)."""

    strength: float = 1.0
    color: tuple | None = None
    texture: object = None
    notes: tuple = ()


def _finite(x: float, default: float) -> float:
    x = float(x)
    return max(x, 0.0) if math.isfinite(x) else default


def world_background(world) -> WorldBackground | None:
    """The World Output's Surface, when it is a Background node (the output active for Cycles,
    as Blender picks it), else None."""
    if world is None or world.node_tree is None:
        return None
    outs = [n for n in world.node_tree.nodes if n.type == "OUTPUT_WORLD" and n.target in ("ALL", "CYCLES")]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    surface = out.inputs.get("Surface") if out is not None else None
    if surface is None or not surface.is_linked:
        return None
    bg = surface.links[0].from_node
    if bg.type != "BACKGROUND":
        return WorldBackground(notes=(f"World surface {bg.bl_label!r} (only a Background node is modelled)",))
    notes = []
    strength_in, color_in = bg.inputs["Strength"], bg.inputs["Color"]
    strength = 1.0
    if strength_in.is_linked:
        notes.append("a linked World Background Strength (read as 1)")
    else:
        strength = _finite(strength_in.default_value, 1.0)
    if not color_in.is_linked:
        c = tuple(_finite(x, 0.0) for x in color_in.default_value[:3])
        return WorldBackground(strength=strength, color=tuple(x * strength for x in c), notes=tuple(notes))
    src = color_in.links[0].from_node
    if src.type != "TEX_ENVIRONMENT":
        notes.append(f"the World colour from {src.bl_label!r} (the first Environment Texture is used)")
        src = None
    return WorldBackground(strength=strength, texture=src, notes=tuple(notes))


def world_environment(scene) -> WorldEnvironment | None:
    """The World's Environment Texture (the one feeding the Background's Color, else the first
    one with an image file), if any.

    A Mapping node feeding its Vector input contributes its Z rotation (X/Y rotation,
    location and scale are not modelled): 'POINT'/'VECTOR' mappings rotate the lookup vector
    by +Z, 'TEXTURE' mappings by the inverse. Packed images are read from a copy on disk.
    """
    world = scene.world
    if world is None or world.node_tree is None:
        return None
    bg = world_background(world)
    first = [bg.texture] if bg is not None and bg.texture is not None else []  # the one Cycles shows
    for node in first + list(world.node_tree.nodes):
        if node.type != "TEX_ENVIRONMENT" or node.image is None:
            continue
        image = node.image
        if image.packed_file is not None:
            path = _packed_image_path(image)
        else:
            path = bpy.path.abspath(image.filepath, library=image.library)
        if not path or not os.path.isfile(path):
            continue
        rot = 0.0
        vec = node.inputs.get("Vector")
        if vec is not None and vec.is_linked:
            src = vec.links[0].from_node
            if src.type == "MAPPING":
                r = src.inputs.get("Rotation")
                if r is not None and not r.is_linked:
                    rot = float(r.default_value[2])
                    if src.vector_type == "TEXTURE":
                        rot = -rot
        layout = "MIRROR_BALL" if node.projection == "MIRROR_BALL" else "LATLONG"
        return WorldEnvironment(os.path.normpath(path), rot, layout)
    return None


def missing_world_image(scene) -> str | None:
    """The path of the World's Environment Texture image when it names a file that does not
    exist (and no other Environment Texture has one), i.e. when the shipped default probe is
    used instead of what the user sees in Cycles; else None."""
    world = scene.world
    if world is None or world.node_tree is None:
        return None
    missing = None
    for node in world.node_tree.nodes:  # as world_environment() picks, without unpacking anything
        if node.type != "TEX_ENVIRONMENT" or node.image is None:
            continue
        if node.image.packed_file is not None:
            return None
        path = bpy.path.abspath(node.image.filepath, library=node.image.library)
        if path and os.path.isfile(path):
            return None
        missing = missing or path or node.image.name
    return missing


def scene_warnings(scene) -> list[str]:
    """One-line warnings about a scene that renders, but not as the user may expect: a World
    image that is missing (the fallback probe is named), a panorama camera (rendered as a
    perspective one). The engine reports them (WARNING) and the probe panel shows them."""
    out = []
    if scene.world is not None and (not scene.world.hdribl.probe or scene.world.hdribl.use_world_environment):
        missing = missing_world_image(scene)
        if missing is not None:
            out.append(f"World image {os.path.basename(missing) or missing!r} not found ({missing}): "
                       f"lit by the shipped probe {os.path.splitext(DEFAULT_PROBE_NAME)[0]!r} instead")
        elif scene.world.hdribl.use_world_environment:
            bg = world_background(scene.world)
            if bg is not None and bg.notes:
                out.append("not modelled: " + "; ".join(bg.notes))
            if world_environment(scene) is None and (bg is None or bg.color is None):
                out.append("the World has no Environment Texture with an image: "
                           f"lit by the shipped probe {os.path.splitext(DEFAULT_PROBE_NAME)[0]!r}")
    cam = scene.camera
    if cam is not None and cam.type == "CAMERA" and cam.data.type == "PANO":
        out.append(f"camera {cam.name!r} is a panorama camera: HDR IBL renders it as a perspective camera")
    return out


def probe_request(scene) -> ProbeRequest:
    """Which probe the scene asks for, from its World (``world.hdribl``): the probe file if one
    is set and ``use_world_environment`` is off, else the World's Environment Texture (its projection and Mapping rotation
    included; with ``use_world_environment``, times the Background's Strength, and a Background
    colour without a texture is a uniform probe of that colour, as in Cycles), else the shipped default. A scene without a World gets the shipped default
    probe with the default settings (ProbeRequest's)."""
    world = scene.world
    if world is None:
        return ProbeRequest(path=os.path.normpath(default_probe_path()))
    s = world.hdribl
    rotation = float(s.probe_rotation)
    layout = s.probe_layout
    strength, color, cube_size = 1.0, None, int(s.cube_size)
    if s.probe and not s.use_world_environment:
        path = bpy.path.abspath(s.probe, library=world.library)
    else:
        bg = world_background(world)
        env = world_environment(scene)
        if s.use_world_environment and bg is not None and bg.color is not None:
            # a plain colour, as Cycles shows it (an Environment Texture not linked to it is not seen)
            path, color, cube_size = "", bg.color, min(cube_size, 16)  # a constant needs no texels
        elif env is not None:
            path = env.path
            rotation += env.rotation
            if layout == "AUTO":
                layout = env.layout
            strength = bg.strength if bg is not None else 1.0
        else:
            path = default_probe_path()
    # a NaN / Inf rotation is no rotation; a huge one is reduced to (-pi, pi] here in fp64
    # (the shaders' float32 sin/cos of 1e30 rad would be noise)
    rotation = math.remainder(rotation, 2.0 * math.pi) if math.isfinite(rotation) else 0.0
    lights = bool(s.use_probe_lights) and s.light_count > 0 and s.sun_threshold > 0.0
    return ProbeRequest(path=os.path.normpath(path) if path else "", storage=s.storage, cube_size=cube_size,
                        rotation=rotation, layout=layout, irradiance=s.irradiance,
                        light_threshold=float(s.sun_threshold) if lights else 0.0,
                        light_count=int(s.light_count) if lights else 0, strength=strength, color=color)
