"""Plain data the pipeline renders: what the bridge (``bridge/``) extracts from Blender's depsgraph.

The GPU pipeline sees only these dataclasses (and numpy arrays), never ``bpy``; tests can build
them by hand.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .antialias import AASettings
from .shadows import DirectLight, ShadowSettings
from .post_settings import PostSettings


@dataclass(frozen=True)
class TextureRef:
    """An image that a material's node graph samples. ``key`` names the image:
    materials that use one image share one GPU texture. ``image`` is an opaque handle the GPU
    side uploads (a ``bpy.types.Image``, for ``gpu.texture.from_image``, which gives the
    scene-linear colour whatever the image's colour space); it is not part of the key."""

    key: str
    image: object = field(default=None, compare=False, hash=False, repr=False)


# The followed inputs of a material, the outputs of its node graph (core/nodegraph.py
# OUTPUT_TYPES; gpu/nodegraph_glsl.py sets one global per output).
TEXTURE_INPUTS = ("color", "roughness", "metallic", "emission", "alpha", "normal", "coat_normal")


@dataclass(frozen=True)
class MaterialData:
    """One material slot as the engine shades it (``material.hdribl``)."""

    brdf: str = "MIRROR"  # MIRROR | GLASS | DIFFUSE | PORCELAIN | GLOSSY | HOLDOUT (objects set as holdout)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ior: float = 1.5
    use_exact_fresnel: bool = False  # GLASS / PORCELAIN: dielectric equations, not Schlick
    # GLASS (core/glass.py): TWO_INTERFACE refracts in and out of the mesh (a back-face pass),
    # SINGLE is the report's one refraction straight into the probe
    glass_model: str = "TWO_INTERFACE"
    # Object > Visibility > Shadow Catcher (Cycles' is_shadow_catcher): "" (an ordinary surface),
    # "OPAQUE" (the background darkened by the shadows and occlusion other objects cast on it) or
    # "TRANSPARENT" (Film > Transparent: that darkening as alpha over a black, for compositing)
    shadow_catcher: str = ""
    # GLASS: GGX roughness of its reflection and transmission (0: smooth; above, both read the
    # prefiltered radiance levels at this roughness, core/ggx.py)
    glass_roughness: float = 0.0
    # GLOSSY (core/ggx.py): GGX roughness (alpha = roughness^2), metallic blend, and the
    # dielectric layer's Specular IOR Level (0.5: F0 from ior; 0: no specular layer)
    roughness: float = 0.5
    metallic: float = 0.0
    specular: float = 0.5
    # the node graph behind the inputs that vary over the surface (core/nodegraph.py NodeGraph:
    # images, UV maps, colour attributes, normal maps and the nodes between them), one output
    # per input it replaces (TEXTURE_INPUTS: the colour, roughness and metallic (GLOSSY), the
    # emission colour, alpha (clip) and the normal); None: the plain values, and the shader
    # variant compiles no graph code
    graph: object = None
    # emitted radiance = emission colour (or its graph) x strength, added to the BRDF's
    emission_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emission_strength: float = 0.0
    alpha_threshold: float = 0.5  # alpha clip: fragments with alpha below it are not drawn
    # alpha blend (gpu/blend_pass.py): drawn over what is behind it, after the opaque draws,
    # sorted back to front by object; the alpha is the graph's (has_input("alpha")) or ``alpha``
    alpha_blend: bool = False
    alpha: float = 1.0
    # GLOSSY: the Principled layers on top of (or in) its base, core/layers.py PrincipledLayers
    # (sheen, coat, specular tint); None: none, the variant compiles no layer code
    layers: object = None
    # what the material translator could not follow (bridge/materials.py derived_material), one phrase each
    ignored: tuple[str, ...] = field(default=(), compare=False)

    def has_input(self, name: str) -> bool:
        """Whether the graph gives the input ``name`` (TEXTURE_INPUTS) per pixel."""
        return self.graph is not None and name in self.graph.names

    def images(self) -> tuple:
        """The TextureRef of every image the graph reads, in its sampler order."""
        return () if self.graph is None else tuple(self.graph.images)

    @property
    def needs_uvs(self) -> bool:
        """Whether the graph reads a UV map (or a normal map's tangents)."""
        return self.graph is not None and (bool(self.graph.uv_maps) or self.graph.tangent_map is not None)

    @property
    def has_emission(self) -> bool:
        return self.emission_strength > 0.0 and (self.has_input("emission") or any(self.emission_color))

    def without_textures(self, normal_only: bool = False) -> "MaterialData":
        """This material with no graph (a mesh without UV map: the inputs' plain values), or
        without its normal output (a mesh without tangents)."""
        from dataclasses import replace

        if self.graph is None:
            return self
        if normal_only:
            names = [k for k in ("normal", "coat_normal") if k in self.graph.names]
            return replace(self, graph=self.graph.without(*names) if len(names) < len(self.graph.names) else None)
        return replace(self, graph=None)

    @property
    def has_normal_graph(self) -> bool:
        """Whether the graph gives a normal (the base's or the coat's) per pixel."""
        return self.has_input("normal") or self.has_input("coat_normal")


# The one rule for "no material" (an empty slot, an object without slots, a slot index past the
# object's slots): light-grey diffuse, as Blender's own default surface looks.
NO_MATERIAL = MaterialData(brdf="DIFFUSE", color=(0.8, 0.8, 0.8))


@dataclass
class MeshData:
    """Triangle soup of one evaluated mesh, one vertex per triangle corner (so flat, smooth
    and custom split normals, and UV seams, are all exact). ``ranges`` lists (slot, first vertex, count),
    one per material slot used. ``key`` names the geometry (instances share it) and
    ``version`` changes whenever the geometry does."""

    key: str
    version: int
    positions: np.ndarray  # (n, 3) float32, object space
    normals: np.ndarray  # (n, 3) float32, object space
    ranges: tuple[tuple[int, int, int], ...]
    uvs: np.ndarray | None = None  # (n, 2) float32, the default (active render) UV map; None: none
    # what the materials of the mesh's slots asked for (bridge/meshes.py mesh_requests): (slot, UV
    # map names, tangent map name or None, attributes); the bridge re-reads the mesh when this changes
    requests: tuple = ()
    # UV map name ("" = the default) -> (n, 2) float32, the maps asked for, each resolved on this
    # mesh (bridge/meshes.py _uv_layer: a name the mesh lacks reads the default map)
    uv_layers: dict = field(default_factory=dict)
    # UV map name -> (n, 4) float32 tangents (xyz, object space) and bitangent sign (w),
    # MikkTSpace from Blender's mesh API, for the normal-mapped slots
    tangents: dict = field(default_factory=dict)
    # (kind, name) -> (n, 4) float32 RGBA per corner (core/nodegraph.py NodeGraph.attributes;
    # zeros where the mesh lacks it, as Cycles reads a missing attribute)
    attributes: dict = field(default_factory=dict)

    # core/culling.py closed_orientation: +1 / -1 closed (outward / inward), 0 open (never culled)
    orientation: int = 0
    # core/culling.py has_open_edges: an open surface (its two-interface glass is thin-walled)
    open_surface: bool = False

    def slot_attributes(self, slot: int, first: int, count: int) -> dict:
        """The extra vertex attributes of one material range by attribute name (gpu/materials.py
        mesh_spec): uv0 .. for the UV maps its slot's material reads (the default map when it
        reads none), tan for its tangent map, col0 .. for its attributes; {} without UVs."""
        req = next((r for r in self.requests if r[0] == slot), (slot, ("",), None, ()))
        _slot, uv_maps, tangent_map, attributes = req
        sl = slice(first, first + count)
        out = {}
        if self.uvs is not None:
            for i, name in enumerate(uv_maps or ("",)):
                out[f"uv{i}"] = self.uv_layers.get(name, self.uvs)[sl]
            if tangent_map is not None and tangent_map in self.tangents:
                out["tan"] = self.tangents[tangent_map][sl]
        for i, key in enumerate(attributes):
            if key in self.attributes:
                out[f"col{i}"] = self.attributes[key][sl]
        return out


@dataclass
class InstanceData:
    """One visible instance of a mesh: world matrix and the materials of its slots."""

    mesh_key: str
    matrix: np.ndarray  # (4, 4) float64, object -> world
    materials: tuple[MaterialData, ...]
    # seen by sphere light probes' captures (Object > Visibility > Light Probes > Sphere)
    probe_visible: bool = True


@dataclass
class CameraData:
    """Camera for one frame. Matrices are numpy (4, 4) float64, OpenGL clip conventions."""

    view: np.ndarray  # world -> camera
    projection: np.ndarray  # camera -> clip
    width: int
    height: int

    @property
    def is_orthographic(self) -> bool:
        return abs(self.projection[3, 3] - 1.0) < 1e-9 and abs(self.projection[3, 2]) < 1e-12

    @property
    def position(self) -> np.ndarray:
        return np.linalg.inv(self.view)[:3, 3]

    def ray_basis(self) -> np.ndarray:
        """(3, 3) world matrix B with the ray through NDC (x, y) along B @ (x, y, 1), for the
        background pass (no depth unprojection, so any clip range works).

        Perspective: a camera-frame point d maps to clip (x w, y w, w) = M d with M the
        projection's rows 0, 1, 3 and columns 0-2 (its translation column is 0 in those rows);
        M holds only the focal lengths and the lens shift, never near or far. So the ray is
        d = M^-1 (x, y, 1) (w = -z = 1: in front of the camera), and B = R M^-1 with R the
        camera -> world 3 x 3. inv(P V) instead mixes near ~1e-3 and far ~1e5 and, in the
        shader's float32, gives NaN at such ranges. Orthographic: every ray is R (0, 0, -1),
        B = [0, 0, R (0, 0, -1)]."""
        r = np.linalg.inv(np.asarray(self.view, np.float64)[:3, :3])
        if self.is_orthographic:
            b = np.zeros((3, 3))
            b[:, 2] = r @ np.array([0.0, 0.0, -1.0])
            return b
        m = np.asarray(self.projection, np.float64)[[0, 1, 3]][:, :3]
        return r @ np.linalg.inv(m)

    def ray_directions(self) -> np.ndarray:
        """World-space unit ray directions through every pixel centre, (h, w, 3), rows bottom-up
        (the GPU's read-back order). fp64 reference of the background pass."""
        return self.rays()[1]

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """(origins on the near plane, unit directions), each (h, w, 3), for perspective and
        orthographic cameras alike."""
        h, w = self.height, self.width
        x = (np.arange(w) + 0.5) / w * 2.0 - 1.0
        y = (np.arange(h) + 0.5) / h * 2.0 - 1.0
        xx, yy = np.meshgrid(x, y)
        inv = np.linalg.inv(self.projection @ self.view)
        near = np.stack([xx, yy, -np.ones_like(xx), np.ones_like(xx)], -1) @ inv.T
        o = near[..., :3] / near[..., 3:]
        d = np.stack([xx, yy, np.ones_like(xx)], -1) @ self.ray_basis().T  # see ray_basis
        return o, d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass(frozen=True)
class ProbeRequest:
    """Which probe to light the frame with, and how to store it. Hashable: a cache key."""

    path: str
    storage: str = "FP32"  # RGBE8 | RGBE16 | FP16 | FP32
    cube_size: int = 1024
    rotation: float = 0.0  # radians about world Z
    layout: str = "AUTO"  # AUTO | LATLONG | ANGULAR | MIRROR_BALL | VCROSS | HCROSS | FACES
    # SH9 | CONVOLUTION. Not part of the key: one cube serves both, each GPUProbe builds the
    # irradiance it is asked for (GPUProbe.ensure_irradiance).
    irradiance: str = field(default="CONVOLUTION", compare=False)
    # lights taken out of the probe (core/probe_lights.py extract_lights; world.hdribl
    # use_probe_lights, sun_threshold, light_count): light_count 0 = none. With lights, the
    # irradiance and GGX levels come from the residual probe and the lights are drawn as
    # directional lights (core/shadows.py); the background and the mirror / glass lookups
    # still read the original probe (gpu/probe_gpu.py ProbeCache.get).
    light_threshold: float = 0.0
    light_count: int = 0
    # the World's Background node (use_world_environment, bridge/probe.py world_background), as
    # Cycles reads it: ``strength`` scales the probe's radiance; ``color`` (linear RGB, already
    # times the strength) makes a uniform probe of that colour, ``path`` unused (core/probe_io.py
    # uniform_probe, scaled_probe)
    strength: float = 1.0
    color: tuple | None = None


@dataclass
class FrameData:
    """Everything one frame needs."""

    camera: CameraData
    probe: ProbeRequest
    post: PostSettings
    meshes: dict[str, MeshData] = field(default_factory=dict)
    instances: list[InstanceData] = field(default_factory=list)
    time: float = 0.0  # seconds (scene time in renders, wall clock in the viewport)
    dt: float = 0.0  # seconds since the previous frame of the same view (0 = first frame)
    transparent_background: bool = False  # Blender's Film > Transparent: background alpha 0
    # geometry anti-aliasing (core/antialias.py); NONE here, on by default in scene.hdribl
    aa: AASettings = AASettings()
    # AUTO exposure: this frame's adapted exposure (stops) from an exposure track
    # (core/exposure_track.py) instead of the view's own adaptation; None: adapt live
    track_stops: float | None = None
    # the deterministic afterimage of a tracked animation (core/afterimage.py Window); None: live
    afterimage: object = None
    # Blender's Sun lamps (bridge/lights.py); the probe's own lights join them in the pipeline
    lights: tuple[DirectLight, ...] = ()
    shadows: ShadowSettings = ShadowSettings()
    # --- ambient occlusion of the probe's light (issue 26): core/gtao.py AOSettings; None: off
    ao: object = None
    # --- Light Probe > Sphere objects captured from the scene (issue 28): core/light_probe.py
    # LightProbeSettings; None: none (the frame renders as without the feature, bit for bit)
    light_probes: object = None
    # --- screen-space reflections and refraction (issue 28): core/ssr.py SSRSettings; None: off
    ssr: object = None


def perspective_matrix(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (camera looks down -Z), fov_y in radians."""
    f = 1.0 / np.tan(fov_y / 2.0)
    return np.array(
        [
            [f / aspect, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ],
        dtype=np.float64,
    )


def look_at_view(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World -> camera matrix of a camera at ``eye`` looking at ``target`` (Blender Z-up)."""
    eye = np.asarray(eye, np.float64)
    f = np.asarray(target, np.float64) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m
