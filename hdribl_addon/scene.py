"""The one bridge: Blender's depsgraph -> plain dataclasses (core/scene_data.py).

Nothing past this module sees ``bpy``. :class:`SceneBridge` is kept per engine instance so the
viewport can skip re-extracting meshes that did not change (it counts extractions).
"""
from __future__ import annotations

import collections
import hashlib
import itertools
import math
import os
import tempfile
from dataclasses import dataclass, fields, replace

import bpy
import numpy as np

from . import compat
from .core import culling
from .core import textures
from .core.antialias import AASettings
from .core.post_settings import PostSettings
from .core.scene_data import (
    NO_MATERIAL, CameraData, FrameData, InstanceData, MaterialData, MeshData, ProbeRequest, TextureInput,
    TextureRef,
)

ADDON_DIR = os.path.dirname(os.path.abspath(__file__))
# probes/ sits beside hdribl_addon/ both in the repository and inside the built extension
SHIPPED_PROBES = os.path.join(os.path.dirname(ADDON_DIR), "probes")
DEFAULT_PROBE_NAME = "courtyard.exr"

MESH_LIKE = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES"}
# the data-blocks of those objects (text and surface curves are Curve subclasses)
OBJECT_DATA = (bpy.types.Mesh, bpy.types.Curve, bpy.types.MetaBall, bpy.types.Curves)


class BridgeError(Exception):
    """A scene the engine cannot render (no camera, unusable probe); shown to the user."""


# --- probe -----------------------------------------------------------------------------------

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
        with open(path + ".tmp", "wb") as f:
            f.write(data)
        os.replace(path + ".tmp", path)
    return path


def world_environment(scene) -> WorldEnvironment | None:
    """The World's Environment Texture (the first one with an image file), if any.

    A Mapping node feeding its Vector input contributes its Z rotation (X/Y rotation,
    location and scale are not modelled): 'POINT'/'VECTOR' mappings rotate the lookup vector
    by +Z, 'TEXTURE' mappings by the inverse. Packed images are read from a copy on disk.
    """
    world = scene.world
    if world is None or world.node_tree is None:
        return None
    for node in world.node_tree.nodes:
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
        elif scene.world.hdribl.use_world_environment and world_environment(scene) is None:
            out.append("the World has no Environment Texture with an image: "
                       f"lit by the shipped probe {os.path.splitext(DEFAULT_PROBE_NAME)[0]!r}")
    cam = scene.camera
    if cam is not None and cam.type == "CAMERA" and cam.data.type == "PANO":
        out.append(f"camera {cam.name!r} is a panorama camera: HDR IBL renders it as a perspective camera")
    return out


def probe_request(scene) -> ProbeRequest:
    """Which probe the scene asks for, from its World (``world.hdribl``): the probe file if one
    is set and ``use_world_environment`` is off, else the World's Environment Texture (its projection and Mapping rotation
    included), else the shipped default. A scene without a World gets the shipped default
    probe with the default settings (ProbeRequest's)."""
    world = scene.world
    if world is None:
        return ProbeRequest(path=os.path.normpath(default_probe_path()))
    s = world.hdribl
    rotation = float(s.probe_rotation)
    layout = s.probe_layout
    if s.probe and not s.use_world_environment:
        path = bpy.path.abspath(s.probe, library=world.library)
    else:
        env = world_environment(scene)
        if env is not None:
            path = env.path
            rotation += env.rotation
            if layout == "AUTO":
                layout = env.layout
        else:
            path = default_probe_path()
    # a NaN / Inf rotation is no rotation; a huge one is reduced to (-pi, pi] here in fp64
    # (the shaders' float32 sin/cos of 1e30 rad would be noise)
    rotation = math.remainder(rotation, 2.0 * math.pi) if math.isfinite(rotation) else 0.0
    return ProbeRequest(path=os.path.normpath(path), storage=s.storage, cube_size=int(s.cube_size),
                        rotation=rotation, layout=layout, irradiance=s.irradiance)


# --- settings and materials ------------------------------------------------------------------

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


HOLDOUT = MaterialData(brdf="HOLDOUT")


def _input(node, *names, default=None):
    for n in names:
        sock = node.inputs.get(n)
        if sock is not None:
            v = sock.default_value
            return tuple(v) if hasattr(v, "__len__") else float(v)
    return default


def _linked_from(sock):
    """(node, output socket) that feeds ``sock`` through any Reroute nodes, or None when it is
    unlinked (or its link is muted: Blender then uses the socket's own value)."""
    seen = 0
    while sock is not None and sock.is_linked and seen < 64:
        link = sock.links[0]
        if link.is_muted:
            return None
        node = link.from_node
        if node.type != "REROUTE":
            return node, link.from_socket
        sock = node.inputs[0]
        seen += 1
    return None


def _label(node) -> str:
    return node.bl_label or node.type


class _NotFollowed(Exception):
    """A node chain the translator does not model: its message says why (one phrase)."""


def _uv_source(tex_node) -> tuple[str, np.ndarray, bool]:
    """(UV map name, 3 x 4 mapping, source is the constant 0) of an Image Texture's Vector
    input: unlinked (the default UV map), a Texture Coordinate node's UV output, a UV Map node
    (its named map), and any chain of Mapping nodes (POINT / TEXTURE / VECTOR, with unlinked
    Location, Rotation and Scale; core/textures.py mapping_matrix) in between. A Mapping whose
    Vector is unlinked maps the constant (0, 0, 0), as in Blender. _NotFollowed otherwise."""
    m = np.eye(3, 4)
    sock = tex_node.inputs.get("Vector")
    for depth in range(16):
        src = _linked_from(sock)
        if src is None:
            # the Image Texture's own Vector: the default UV map; a Mapping's: (0, 0, 0)
            return "", m, depth > 0
        node, out = src
        if node.type == "TEX_COORD" and out.name == "UV":
            return "", m, False
        if node.type == "UVMAP":
            return str(node.uv_map), m, False
        if node.type != "MAPPING":
            raise _NotFollowed(f"Vector <- {_label(node)} ({out.name}): only UV, UV Map and Mapping are followed")
        if node.vector_type not in textures.MAPPING_TYPES:
            raise _NotFollowed(f"Mapping type {node.vector_type} is not followed")
        linked = [s.name for s in node.inputs if s.name != "Vector" and s.is_linked]
        if linked:
            raise _NotFollowed(f"Mapping {', '.join(linked)} linked")
        values = [tuple(node.inputs[n].default_value) for n in ("Location", "Rotation", "Scale")]
        if not np.isfinite(values).all():
            raise _NotFollowed("Mapping values not finite")
        m = textures.compose(m, textures.mapping_matrix(node.vector_type, *values))
        sock = node.inputs["Vector"]
    raise _NotFollowed("Mapping chain too long")


def _image_input(tex_node, out_name: str, channel: str) -> TextureInput:
    """The TextureInput of an Image Texture node read through its output ``out_name``."""
    if tex_node.image is None:
        raise _NotFollowed("no image")
    if 0 in tuple(tex_node.image.size):  # reading the size loads the image, as the upload would
        raise _NotFollowed(f"image {tex_node.image.name!r} has no pixels (file missing or unreadable)")
    if tex_node.projection != "FLAT":
        raise _NotFollowed(f"{tex_node.projection} projection (only Flat)")
    uv_map, m, zero = _uv_source(tex_node)
    image = tex_node.image
    ref = TextureRef(key=f"{image.name}|{image.session_uid}", image=image)
    return TextureInput(ref, channel=channel, uv_map=uv_map, uv_transform=textures.uv_affine(m, zero))


def texture_input(sock, kind: str) -> TextureInput | None:
    """The TextureInput feeding a material input socket, None when the socket is unlinked.
    ``kind``: COLOR (an Image Texture's Color output), FLOAT (its Color output, read as the
    luminance, or Alpha, or one channel through a Separate Color / Separate RGB node) or
    NORMAL (a tangent-space Normal Map node whose Color comes from an Image Texture).
    _NotFollowed names any other link."""
    src = _linked_from(sock)
    if src is None:
        return None
    node, out = src
    if kind == "NORMAL":
        if node.type != "NORMAL_MAP":
            raise _NotFollowed(f"{_label(node)}: only a Normal Map node is followed")
        if node.space != "TANGENT":
            raise _NotFollowed(f"Normal Map space {node.space} (only Tangent Space)")
        if node.inputs["Strength"].is_linked:
            raise _NotFollowed("Normal Map Strength linked")
        inner = _linked_from(node.inputs["Color"])
        if inner is None:
            return None  # the Normal Map's own flat colour: the unperturbed normal
        tex_node, tex_out = inner
        if tex_node.type != "TEX_IMAGE" or tex_out.name != "Color":
            raise _NotFollowed(f"Normal Map Color <- {_label(tex_node)}: not an Image Texture's Color")
        tin = _image_input(tex_node, "Color", "RGB")
        if node.uv_map and node.uv_map != tin.uv_map:
            raise _NotFollowed(f"Normal Map on UV map {node.uv_map!r}, its image on {tin.uv_map or 'the default'!r}")
        return tin
    if kind == "FLOAT" and node.type in ("SEPARATE_COLOR", "SEPRGB"):
        if node.type == "SEPARATE_COLOR" and node.mode != "RGB":
            raise _NotFollowed(f"Separate Color mode {node.mode} (only RGB)")
        channel = {"Red": "R", "Green": "G", "Blue": "B", "R": "R", "G": "G", "B": "B"}[out.name]
        inner = _linked_from(node.inputs[0])
        if inner is None:
            raise _NotFollowed("Separate Color with no input")
        node, out = inner
    else:
        channel = {"COLOR": "RGB", "FLOAT": "LUMA"}[kind]
    if node.type != "TEX_IMAGE":
        raise _NotFollowed(f"{_label(node)} ({out.name}): not an Image Texture")
    if out.name == "Alpha":
        if kind != "FLOAT" or channel != "LUMA":
            raise _NotFollowed("an Image Texture's Alpha on a colour input")
        channel = "A"
    return _image_input(node, out.name, channel)


# Principled BSDF inputs the translator follows: (socket, MaterialData field, kind)
_TEXTURED = (("Base Color", "color", "COLOR"), ("Color", "color", "COLOR"), ("Roughness", "roughness", "FLOAT"),
             ("Metallic", "metallic", "FLOAT"), ("Emission Color", "emission", "COLOR"),
             ("Alpha", "alpha", "FLOAT"), ("Normal", "normal", "NORMAL"))
# which of them each shader type has that hdribl shades (the others: their value only)
_FOLLOWED = {"BSDF_PRINCIPLED": {"Base Color", "Roughness", "Metallic", "Emission Color", "Alpha", "Normal"},
             "BSDF_DIFFUSE": {"Color", "Normal"}, "BSDF_GLOSSY": {"Color", "Roughness", "Normal"},
             "BSDF_ANISOTROPIC": {"Color", "Roughness", "Normal"}, "BSDF_GLASS": {"Color", "Normal"},
             "BSDF_REFRACTION": {"Color", "Normal"}}


def shader_textures(shader, output) -> tuple[dict, tuple[str, ...]]:
    """({field + "_texture": TextureInput} of the shader's followed inputs, what was ignored:
    one phrase per input whose link is not followed, which then takes its default value).
    Every other linked input of the shader (and the output's Displacement) is named too; all
    textures of a material read one UV map (the first one's), a texture on another is named."""
    found, ignored = {}, []
    followed = _FOLLOWED.get(shader.type, set())
    for sock in shader.inputs:
        if not sock.is_linked or not sock.enabled:
            continue
        src = _linked_from(sock)
        if src is None:
            continue
        spec = next(((f, k) for n, f, k in _TEXTURED if n == sock.name), None)
        if sock.name not in followed or spec is None:
            ignored.append(f"{sock.name} <- {_label(src[0])}: not followed")
            continue
        try:
            tin = texture_input(sock, spec[1])
        except _NotFollowed as exc:
            ignored.append(f"{sock.name} <- {_label(src[0])}: {exc}")
            continue
        if tin is None:
            continue
        first = next(iter(found.values()), None)
        if first is not None and first.uv_map != tin.uv_map:
            ignored.append(f"{sock.name}: UV map {tin.uv_map or 'default'!r}, other textures on "
                           f"{first.uv_map or 'default'!r}")
            continue
        found[spec[0] + "_texture"] = tin
    if output is not None:
        disp = output.inputs.get("Displacement")
        if disp is not None and disp.is_linked:
            ignored.append("Displacement: not modelled")
    return found, tuple(ignored)


def _only_glossy_reads(extra: dict, brdf: str) -> dict:
    """``extra`` without roughness and metallic textures, which only GLOSSY reads; each one
    dropped is named in ``ignored``."""
    out = dict(extra)
    dropped = [k for k in ("roughness_texture", "metallic_texture") if out.pop(k, None) is not None]
    if dropped:
        out["ignored"] = tuple(out["ignored"]) + tuple(
            f"{k.split('_')[0].capitalize()} texture: not read by {brdf}" for k in dropped)
    return out


def glossy_node_notes(shader) -> tuple[str, ...]:
    """What a rough Glossy BSDF node has that GLOSSY does not model: anisotropy, and a
    distribution other than GGX (GLOSSY is multiple-scattering GGX)."""
    notes = []
    sock = shader.inputs.get("Anisotropy")
    if sock is not None and (sock.is_linked or float(sock.default_value) != 0.0):
        notes.append("Anisotropy: not modelled (isotropic GGX)")
    dist = getattr(shader, "distribution", "GGX")
    if dist not in ("GGX", "MULTI_GGX"):
        notes.append(f"distribution {dist}: shaded as multiple-scattering GGX")
    return tuple(notes)


def derived_material(mat) -> MaterialData:
    """A plausible BRDF from the material's nodes, for materials whose ``hdribl.brdf`` was
    never set: Principled BSDF metallic at roughness 0 -> MIRROR, transmission -> GLASS, coat ->
    PORCELAIN, else GLOSSY (its roughness, metallic, Specular IOR Level and IOR: a GGX layer
    over the diffuse base colour, or a metal), DIFFUSE when it has neither metallic nor a
    specular level; Glossy/Glass/Diffuse BSDF nodes map directly. A roughness or metallic
    texture makes it GLOSSY (the BRDF that reads them per pixel).

    Image Textures (shader_textures) replace the base colour, roughness, metallic, emission
    colour and alpha (clip), and a Normal Map node's image perturbs the normal; an emission
    strength above 0 adds the emission colour. Any other link falls back to the input's
    default value and is named in ``ignored``, as is a Surface shader hdribl does not have
    (Mix Shader, Emission, ...: the tree's first Principled BSDF is shaded instead, else a
    diffuse of the viewport colour)."""
    nodes = list(mat.node_tree.nodes) if mat.node_tree is not None else []
    output = next((n for n in nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
    shader = None
    pre = []
    if output is not None and output.inputs["Surface"].is_linked:
        shader = output.inputs["Surface"].links[0].from_node
        if shader.type not in _FOLLOWED:
            pre.append(f"Surface <- {_label(shader)}: not followed")
            shader = None
    if shader is None:
        shader = next((n for n in nodes if n.type == "BSDF_PRINCIPLED"), None)
        if shader is not None and pre:
            pre[-1] += f" (the Principled BSDF {shader.name!r} is shaded instead)"
    if shader is None:
        c = tuple(mat.diffuse_color)[:3]
        return MaterialData(brdf="DIFFUSE", color=c, ignored=tuple(pre))
    color = tuple(_input(shader, "Base Color", "Color", default=(0.8, 0.8, 0.8, 1.0))[:3])
    ior = float(_input(shader, "IOR", default=1.5))
    tex, ignored = shader_textures(shader, output)
    extra = dict(tex, ignored=tuple(pre) + ignored)
    if "normal_texture" in tex:
        nm = _linked_from(shader.inputs["Normal"])[0]
        strength = float(nm.inputs["Strength"].default_value)
        extra["normal_strength"] = min(max(strength, 0.0), 1e30) if math.isfinite(strength) else 1.0
    if shader.type == "BSDF_PRINCIPLED":
        rough = min(max(float(_input(shader, "Roughness", default=0.5)), 0.0), 1.0)
        metal = min(max(float(_input(shader, "Metallic", default=0.0)), 0.0), 1.0)
        spec = max(float(_input(shader, "Specular IOR Level", default=0.5)), 0.0)
        strength = float(_input(shader, "Emission Strength", default=0.0))
        if math.isfinite(strength) and strength > 0.0:
            extra["emission_strength"] = min(strength, 1e30)  # float32 in the shader
            extra["emission_color"] = tuple(max(float(x), 0.0) for x in
                                            _input(shader, "Emission Color", "Emission", default=(0.0,) * 4)[:3])
        else:
            extra.pop("emission_texture", None)
        if "alpha_texture" in tex:
            extra["alpha_threshold"] = min(max(compat.alpha_clip_threshold(mat), 0.0), 1.0)
        per_pixel = "roughness_texture" in tex or "metallic_texture" in tex
        if metal >= 0.5 and rough == 0.0 and not per_pixel:
            return MaterialData("MIRROR", color, ior, **extra)
        if _input(shader, "Transmission Weight", "Transmission", default=0.0) >= 0.5:
            return MaterialData("GLASS", color, ior, glass_roughness=rough, **_only_glossy_reads(extra, "GLASS"))
        if _input(shader, "Coat Weight", default=0.0) >= 0.5:
            return MaterialData("PORCELAIN", color, float(_input(shader, "Coat IOR", default=1.5)),
                                **_only_glossy_reads(extra, "PORCELAIN"))
        if metal == 0.0 and spec == 0.0 and not per_pixel:
            return MaterialData("DIFFUSE", color, ior, **extra)
        # a GGX specular layer (split sum, core/ggx.py) over the diffuse base, or a metal
        return MaterialData("GLOSSY", color, ior, roughness=rough, metallic=metal, specular=spec, **extra)
    if shader.type in ("BSDF_GLOSSY", "BSDF_ANISOTROPIC"):
        rough = min(max(float(_input(shader, "Roughness", default=0.5)), 0.0), 1.0)
        if rough > 0.0 or "roughness_texture" in tex:
            # a rough Glossy BSDF: GLOSSY's metal with F0 = Color (Cycles' Glossy BSDF has no
            # Fresnel: the same at normal incidence, Schlick brightens it towards white at grazing)
            notes = glossy_node_notes(shader)
            return MaterialData("GLOSSY", color, ior, roughness=rough, metallic=1.0,
                                **dict(extra, ignored=tuple(extra["ignored"]) + notes))
    kind = {"BSDF_GLOSSY": "MIRROR", "BSDF_ANISOTROPIC": "MIRROR", "BSDF_GLASS": "GLASS",
            "BSDF_REFRACTION": "GLASS", "BSDF_DIFFUSE": "DIFFUSE"}.get(shader.type, "DIFFUSE")
    extra = _only_glossy_reads(extra, kind)
    if kind == "GLASS":  # a Glass / Refraction BSDF's roughness: rough glass (GLASS_ROUGH)
        extra["glass_roughness"] = min(max(float(_input(shader, "Roughness", default=0.0)), 0.0), 1.0)
    return MaterialData(kind, color, ior, **extra)


def material_note(name: str, data: MaterialData) -> str:
    """The one line that names what the translator ignored in a material (the material panel
    and the render report show it)."""
    return f"material {name!r} ignores " + "; ".join(data.ignored)


def material_notes(mat) -> str | None:
    """material_note of a material, None when nothing is ignored (or its BRDF is set by hand,
    so its node tree is not read)."""
    if mat is None:
        return None
    data = material_data(mat)
    return material_note(mat.name, data) if data.ignored else None


def material_data(mat) -> MaterialData:
    """The material as the engine shades it: ``material.hdribl`` once its BRDF was chosen,
    else derived from the node tree (so existing scenes render plausibly at once)."""
    if mat is None:
        return NO_MATERIAL
    m = mat.hdribl
    if not m.is_property_set("brdf"):
        return derived_material(mat)
    return MaterialData(brdf=m.brdf, color=tuple(float(x) for x in m.color), ior=float(m.ior),
                        use_exact_fresnel=bool(m.use_exact_fresnel), glass_model=str(m.glass_model),
                        glass_roughness=float(m.glass_roughness),
                        roughness=float(m.roughness),
                        metallic=float(m.metallic))


# --- geometry --------------------------------------------------------------------------------

def mesh_requests(materials) -> tuple:
    """(slot, UV map name, needs tangents) of each slot whose material reads image textures:
    the UV map its textures read ("" = the default) and whether it has a normal map. What
    mesh_arrays extracts beyond positions, normals and the default UVs, and part of the
    mesh's reuse check (a material that starts reading another map re-reads the mesh)."""
    out = []
    for slot, mat in enumerate(materials):
        if mat.uv_map is not None:
            out.append((slot, mat.uv_map, mat.normal_texture is not None))
    return tuple(out)


# Extracted meshes by the fingerprint of what they were extracted from (mesh_arrays): a final
# render re-reads every mesh, from a new evaluated copy each time (Blender evaluates a new
# depsgraph per render, so even the geometry key's session_uid is new), and an unchanged one
# keeps its arrays, its version (so the pipeline keeps its GPU batches, gpu/pipeline.py
# _sync_meshes) and its orientation test. Bounded by triangles, least recently used dropped
# first.
class _ExtractedMeshes:
    """MeshData by fingerprint, at most ``limit`` triangles in all, least recently used
    dropped first."""

    def __init__(self, limit: int):
        self.limit = limit
        self._by_digest: "collections.OrderedDict[bytes, MeshData]" = collections.OrderedDict()
        self._triangles = 0

    def get(self, digest: bytes) -> MeshData | None:
        hit = self._by_digest.get(digest)
        if hit is not None:
            self._by_digest.move_to_end(digest)
        return hit

    def put(self, digest: bytes, data: MeshData) -> None:
        self._by_digest[digest] = data
        self._triangles += len(data.positions) // 3
        while self._triangles > self.limit and len(self._by_digest) > 1:
            _digest, old = self._by_digest.popitem(last=False)
            self._triangles -= len(old.positions) // 3

    def clear(self) -> None:
        self._by_digest.clear()
        self._triangles = 0


_EXTRACTED = _ExtractedMeshes(4_000_000)


def clear_extracted() -> None:
    """Forget the extracted meshes (hdribl_addon.release_gpu)."""
    _EXTRACTED.clear()


def mesh_arrays(mesh, key: str, version: int, requests: tuple = ()) -> MeshData:
    """Triangle-corner soup of an evaluated mesh, sorted by material slot; ``requests``
    (mesh_requests) adds the named UV maps and the tangents the slots' materials read.
    The raw arrays read from Blender are fingerprinted (BLAKE2b of their bytes, the requests
    and the UV maps' names): when the mesh under ``key`` was extracted from the same ones
    before (by any key), that MeshData (its arrays and version, under ``key``) is returned
    instead of a new one."""
    mesh.calc_loop_triangles()
    tris = mesh.loop_triangles
    nt = len(tris)
    if nt == 0:
        return MeshData(key, version, np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), (),
                        requests=tuple(requests))
    loops = np.empty(nt * 3, np.int32)
    tris.foreach_get("loops", loops)
    n_loops = len(mesh.loops)
    # each triangle corner's vertex and each triangle's slot through the mesh's attribute arrays
    # (_corner_verts, _triangle_slots): the same values as loop_triangles' "vertices" and
    # "material_index", which go through a wrapper per triangle (1.8 + 1.4 ms against ~0.7 ms
    # for the 16k-triangle bench sphere)
    verts = _corner_verts(mesh, n_loops)[loops]
    mat_idx = _triangle_slots(mesh, nt)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    cn = np.empty(n_loops * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", cn)  # smooth, flat and custom split normals
    raw_uvs = {}  # UV map name ("" the default map) -> (its layer, per-loop UVs); None: no UVs
    for name in [""] + [name for _slot, name, _t in requests]:
        if name not in raw_uvs:
            layer = _uv_layer(mesh, name)
            raw_uvs[name] = None if layer is None else (layer, _loop_uvs(layer, n_loops))
    h = hashlib.blake2b(repr((tuple(requests), [(n, u and u[0].name) for n, u in raw_uvs.items()])).encode(),
                        digest_size=20)
    for a in (loops, verts, mat_idx, co, cn) + tuple(u[1] for u in raw_uvs.values() if u is not None):
        h.update(a.tobytes())
    digest = h.digest()
    hit = _EXTRACTED.get(digest)
    if hit is not None:
        return hit if hit.key == key else replace(hit, key=key)
    order = np.argsort(mat_idx, kind="stable")
    corner = (order[:, None] * 3 + np.arange(3)).ravel()
    pos = co.reshape(-1, 3)[verts[corner]]
    nor = cn.reshape(-1, 3)[loops[corner]]
    slots, counts = np.unique(mat_idx[order], return_counts=True)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]) * 3
    ranges = tuple((int(s), int(a), int(c) * 3) for s, a, c in zip(slots, starts, counts))
    corner_loops = loops[corner]
    # each map's UVs per triangle corner, once however many slots read it
    uvs = {name: np.ascontiguousarray(u[1][corner_loops]) for name, u in raw_uvs.items() if u is not None}
    layers = {name: uvs[name] for _slot, name, _t in requests if name and name in uvs}
    tangents = {}
    for _slot, name, tangent in requests:
        if tangent and name in uvs and name not in tangents:
            tangents[name] = _corner_tangents(mesh, raw_uvs[name][0], corner_loops, pos, nor, uvs[name])
    data = MeshData(key, version, np.ascontiguousarray(pos), np.ascontiguousarray(nor), ranges,
                    uvs=uvs.get(""),
                    requests=tuple(requests), uv_layers=layers, tangents=tangents,
                    orientation=culling.closed_orientation(co.reshape(-1, 3), verts.reshape(-1, 3)))
    _EXTRACTED.put(digest, data)
    return data


def _corner_verts(mesh, n_loops: int) -> np.ndarray:
    """(n_loops,) int32 vertex index of each corner: the mesh's ``.corner_vert`` attribute (one
    copy), or the loops' ``vertex_index`` where a mesh lacks it."""
    out = np.empty(n_loops, np.int32)
    attr = mesh.attributes.get(".corner_vert")
    if attr is not None and attr.domain == "CORNER" and attr.data_type == "INT":
        attr.data.foreach_get("value", out)
    else:
        mesh.loops.foreach_get("vertex_index", out)
    return out


def _triangle_slots(mesh, nt: int) -> np.ndarray:
    """(nt,) int32 material slot of each loop triangle: its face's ``material_index`` attribute
    (a mesh without one has every face in slot 0, as Blender reads it)."""
    attr = mesh.attributes.get("material_index")
    if attr is None or attr.domain != "FACE" or attr.data_type != "INT":
        return np.zeros(nt, np.int32)
    face = np.empty(len(mesh.polygons), np.int32)
    attr.data.foreach_get("value", face)
    tri_face = np.empty(nt, np.int32)
    mesh.loop_triangle_polygons.foreach_get("value", tri_face)
    return face[tri_face]


def _uv_layer(mesh, name: str):
    """The UV map ``name`` of the mesh ("" or a name it lacks: the default one); None: no UVs."""
    layers = mesh.uv_layers
    if len(layers) == 0:
        return None
    hit = layers.get(name) if name else None
    return hit or next((l for l in layers if l.active_render), None) or layers.active or layers[0]


def _loop_uvs(layer, n_loops: int) -> np.ndarray:
    """(n_loops, 2) float32 UVs of a UV map, one per loop."""
    uv = np.empty(n_loops * 2, np.float32)
    # the attribute's own vectors (MeshUVLoopLayer.uv, a plain float2 array): one copy, where
    # layer.data's "uv" goes through the per-loop wrapper (18 ms against ~1 ms for Suzanne at
    # subdivision 2 with 5.0; bench_frame.py frame_passes)
    layer.uv.foreach_get("vector", uv)
    return uv.reshape(-1, 2)


def _corner_tangents(mesh, layer, corner_loops, pos, nor, uv) -> np.ndarray:
    """(n, 4) float32 tangent (object space) and bitangent sign per corner: MikkTSpace from
    ``mesh.calc_tangents(uvmap=...)`` (loop.tangent, loop.bitangent_sign), as Cycles and
    EEVEE use. Blender computes them for triangles and quads only; a mesh with n-gons gets
    per-triangle tangents from its UV derivatives instead (flat across each triangle,
    Gram-Schmidt against the corner normal)."""
    try:
        mesh.calc_tangents(uvmap=layer.name)
    except RuntimeError:
        return _triangle_tangents(pos, nor, uv)
    n = len(mesh.loops)
    t = np.empty(n * 3, np.float32)
    sign = np.empty(n, np.float32)
    mesh.loops.foreach_get("tangent", t)
    mesh.loops.foreach_get("bitangent_sign", sign)
    mesh.free_tangents()
    out = np.concatenate([t.reshape(-1, 3)[corner_loops], sign[corner_loops, None]], 1)
    return np.ascontiguousarray(out, np.float32)


def _triangle_tangents(pos, nor, uv) -> np.ndarray:
    """Per-triangle tangents of a corner soup (three corners per triangle): T = dP/du from
    the UV derivatives (Lengyel 2001), made orthogonal to each corner normal, with the sign
    of (N x T) . dP/dv."""
    p = pos.reshape(-1, 3, 3).astype(np.float64)
    w = uv.reshape(-1, 3, 2).astype(np.float64)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = w[:, 1] - w[:, 0], w[:, 2] - w[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = np.where(np.abs(det) > 1e-20, 1.0 / np.where(det == 0.0, 1.0, det), 0.0)[:, None]
    t = (e1 * d2[:, 1:] - e2 * d1[:, 1:]) * r
    b = (e2 * d1[:, :1] - e1 * d2[:, :1]) * r
    t, b = np.repeat(t, 3, 0), np.repeat(b, 3, 0)
    n = nor.astype(np.float64)
    t = t - n * np.sum(n * t, 1, keepdims=True)
    length = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(length > 1e-20, t / np.maximum(length, 1e-300), np.array([1.0, 0.0, 0.0]))
    sign = np.where(np.sum(np.cross(n, t) * b, 1) < 0.0, -1.0, 1.0)
    return np.ascontiguousarray(np.concatenate([t, sign[:, None]], 1), np.float32)


def _geometry_key(obj) -> str:
    data = obj.data
    uid = data.session_uid if data is not None else None
    return f"{obj.name}|{uid}"


# Mesh versions are unique in the process, not per bridge: the final-render pipeline (and its
# GPU batches, keyed by object name | session_uid) is shared by every engine instance, and
# Blender makes a new engine for each render. With a count per bridge, the second render's
# first extraction had version 0 again and reused the first render's batch, even when the mesh
# had been edited in between (seen on 5.3 as a stale sphere from an earlier scene).
_MESH_VERSIONS = itertools.count()


class SceneBridge:
    """Extracts FrameData; remembers mesh keys so unchanged meshes are not re-read."""

    def __init__(self):
        self._dirty: set[str] | None = None  # None = everything is dirty
        self.extractions = 0
        self.notes: list[str] = []  # material_note of the last frame's materials that ignore something

    def tag_updates(self, depsgraph) -> None:
        """From ``view_update``: mark the objects whose geometry changed, and every object that
        uses an updated data-block (a mesh shared by several objects). An edit of one object's
        mesh sends two updates, the object's (geometry) and its mesh's (seen on 4.5, 5.0 and
        5.3, docs/platform.md): both name only that object, so only it is read again."""
        if self._dirty is None:
            return
        for u in depsgraph.updates:
            if isinstance(u.id, bpy.types.Object):
                if u.is_updated_geometry:
                    self._dirty.add(u.id.name)
            elif isinstance(u.id, OBJECT_DATA):
                data = u.id.original
                self._dirty.update(o.name for o in bpy.data.objects if o.data is not None and o.data == data)

    def tag_all(self) -> None:
        self._dirty = None

    def geometry(self, depsgraph, previous: dict[str, MeshData] | None = None):
        """(meshes by key, instances) of every visible mesh-like object."""
        meshes: dict[str, MeshData] = {}
        instances: list[InstanceData] = []
        self.notes = []
        previous = previous or {}
        seen: dict = {}  # materials already translated this frame (instances share them)
        for inst in depsgraph.object_instances:
            obj = inst.object
            if obj.type not in MESH_LIKE:
                continue
            key = _geometry_key(obj)
            if obj.is_holdout:  # Object > Visibility > Holdout
                mats = (HOLDOUT,) * max(1, len(obj.material_slots))
            else:
                mats = tuple(self._material(slot.material, seen) for slot in obj.material_slots) or (NO_MATERIAL,)
            if key not in meshes:
                name = obj.original.name if obj.original is not None else obj.name
                reuse = previous.get(key)
                requests = mesh_requests(mats)
                if (reuse is not None and self._dirty is not None and name not in self._dirty
                        and reuse.requests == requests):
                    meshes[key] = reuse
                else:
                    version = next(_MESH_VERSIONS)
                    me = obj.to_mesh()
                    try:
                        meshes[key] = mesh_arrays(me, key, version, requests)
                    finally:
                        obj.to_mesh_clear()
                    self.extractions += 1
            instances.append(InstanceData(mesh_key=key, matrix=np.array(inst.matrix_world, dtype=np.float64),
                                          materials=mats))
        self._dirty = set()
        return meshes, instances

    def _material(self, mat, seen: dict) -> MaterialData:
        key = mat.as_pointer() if mat is not None else 0
        if key not in seen:
            seen[key] = material_data(mat)
            if seen[key].ignored:
                self.notes.append(material_note(mat.name, seen[key]))
        return seen[key]

    def frame(self, depsgraph, camera: CameraData, previous=None, time: float = 0.0, dt: float = 0.0) -> FrameData:
        scene = depsgraph.scene
        meshes, instances = self.geometry(depsgraph, previous)
        return FrameData(camera=camera, probe=probe_request(scene), post=post_settings(scene),
                         meshes=meshes, instances=instances, time=time, dt=dt,
                         transparent_background=bool(scene.render.film_transparent),
                         aa=aa_settings(scene))


# --- cameras ---------------------------------------------------------------------------------

def render_size(scene) -> tuple[int, int]:
    r = scene.render
    return (max(1, int(r.resolution_x * r.resolution_percentage / 100)),
            max(1, int(r.resolution_y * r.resolution_percentage / 100)))


def border_rect(scene) -> tuple[int, int, int, int]:
    """Pixel rectangle (x0, y0, x1, y1), origin bottom-left, that the render result covers:
    the render border when enabled (Blender truncates both edges to whole pixels), else the
    whole frame. The result's own coordinates start at (x0, y0)."""
    w, h = render_size(scene)
    r = scene.render
    if not r.use_border:
        return 0, 0, w, h
    x0, x1 = int(math.floor(r.border_min_x * w)), int(math.floor(r.border_max_x * w))
    y0, y1 = int(math.floor(r.border_min_y * h)), int(math.floor(r.border_max_y * h))
    x0, y0 = min(max(x0, 0), w - 1), min(max(y0, 0), h - 1)
    return x0, y0, min(max(x1, x0 + 1), w), min(max(y1, y0 + 1), h)


def render_camera(depsgraph, width: int, height: int) -> CameraData:
    """The scene camera for a final render: sensor fit, lens shift, ortho and clipping come
    from Blender's own ``calc_matrix_camera``."""
    scene = depsgraph.scene
    cam = scene.camera
    if cam is None:
        raise BridgeError("the scene has no active camera")
    cam = cam.evaluated_get(depsgraph)
    r = scene.render
    proj = cam.calc_matrix_camera(depsgraph, x=width, y=height,
                                  scale_x=r.pixel_aspect_x, scale_y=r.pixel_aspect_y)
    world = np.array(cam.matrix_world, dtype=np.float64)
    axes = np.linalg.norm(world[:3, :3], axis=0)
    if not np.isfinite(world).all() or not (axes.min() > 1e-8 * max(axes.max(), 1e-30)) \
            or abs(np.linalg.det(world[:3, :3] / axes)) < 1e-6:
        raise BridgeError(f"camera {cam.name!r} has a zero (or non-finite) scale; "
                          "give it a non-zero scale on every axis")
    # Blender renders with the camera's scale removed (Cycles transform_clear_scale, EEVEE
    # normalize_m4): the view is the inverse of the column-normalised matrix (in mathutils'
    # float32, as the viewport's view_matrix is).
    view = np.array(cam.matrix_world.normalized().inverted(), dtype=np.float64)
    if not np.isfinite(proj).all():
        raise BridgeError(f"camera {cam.name!r} gives a non-finite projection (check its lens and clip range)")
    return CameraData(view=view, projection=np.array(proj, dtype=np.float64), width=width, height=height)


def viewport_camera(region_data, width: int, height: int) -> CameraData:
    """The 3D viewport's view (``context.region_data``) as CameraData."""
    return CameraData(view=np.array(region_data.view_matrix, dtype=np.float64),
                      projection=np.array(region_data.window_matrix, dtype=np.float64),
                      width=width, height=height)
