"""Material variants of the scene pass: which shader a material compiles, the named parameters
it reads, and what a frame must prepare for it.

Never imports bpy. A material (core/scene_data.py MaterialData, from bridge/materials.py) is
drawn by one mesh shader variant (:func:`mesh_spec`): only the code its BRDF needs is compiled
(shaders/material/brdf.glsl and the files beside it), with exactly the samplers, push constants
and uniform blocks that code reads. Its scalar parameters travel as :class:`MaterialParams`,
one meaning per field, in named push constants (PARAM_VECTORS; GLSL names:
shaders/material/material_params.glsl), and its node graph's constants and emission in the
MaterialBlock (:func:`material_block`); the graph's program depends on its shape only
(gpu/nodegraph_glsl.py), so materials of one shape share a variant. What the probe must build for the drawn materials
(irradiance, GGX levels) follows from NEEDS_IRRADIANCE and :func:`glossy_roughness`.

To add a BRDF: its MaterialData fields (core/scene_data.py) and bridge/materials.py, its
branch of shade() in brdf.glsl (with an fp64 twin in core/brdf.py), and here the textures it
reads (NEEDS_*) and the parameter vector it declares (PARAM_VECTORS).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import ggx_fit
from ..core import glass as core_glass
from ..core import layers as core_layers
from ..core.ggx import ROUGHNESS_LEVELS
from ..core import nodegraph as ng
from ..core.scene_data import NO_MATERIAL, MaterialData
from . import nodegraph_glsl as graph_glsl
from . import ao as ao_gpu
from . import probe_gpu
from . import shader_lib as sl
from . import shadows
from . import ssr as ssr_gpu
from .meshes import OBJECT_BLOCK



@dataclass(frozen=True)
class MaterialParams:
    """The scalar parameters a mesh shader reads, one meaning per field. GLSL reads them by the
    same names in capitals (MAT_IOR, MAT_ROUGHNESS, ...: shaders/material/material_params.glsl)
    from the push constant of its BRDF (PARAM_VECTORS)."""

    ior: float  # index of refraction of the dielectric (glass, porcelain's coat, GLOSSY's layer)
    specular: float  # Principled's Specular IOR Level: F0 = ((ior - 1) / (ior + 1))^2 * 2 * specular
    roughness: float  # GLOSSY's GGX roughness (alpha = roughness^2)
    metallic: float  # GLOSSY's blend from the dielectric layer to a metal (F0 = the colour)
    exact_fresnel: float  # 1: exact dielectric Fresnel, 0: Schlick's (GLASS, PORCELAIN)
    glass_roughness: float  # rough glass: the reflection's GGX roughness (0 = smooth)
    transmission_roughness: float  # rough glass: the transmitted lookups' roughness (core/glass.py)

    @classmethod
    def of(cls, material: MaterialData) -> "MaterialParams":
        return cls(ior=float(material.ior), specular=float(material.specular), roughness=float(material.roughness),
                   metallic=float(material.metallic), exact_fresnel=float(bool(material.use_exact_fresnel)),
                   glass_roughness=float(material.glass_roughness),
                   transmission_roughness=glass_lookup_roughness(material))

    def vector(self, name: str) -> list[float]:
        """The push constant ``name`` of PARAM_VECTORS: its four fields, in order."""
        return [float(getattr(self, f)) for f in PARAM_VECTORS[name][0]]


# The push constants that carry MaterialParams: name -> (its four fields in xyzw order, the
# BRDFs that declare it). One vec4 per BRDF family keeps the largest variant (two-interface
# glass: viewproj, cam_pos, color, dielectric, back_rect) at the 128 bytes of push constants.
PARAM_VECTORS = {
    "ggx_layer": (("ior", "specular", "roughness", "metallic"), ("GLOSSY",)),
    "dielectric": (("ior", "exact_fresnel", "glass_roughness", "transmission_roughness"), ("GLASS", "PORCELAIN")),
}


def param_vector(brdf: str) -> str | None:
    """The name of the push constant that carries a BRDF's MaterialParams, None for none."""
    return next((name for name, (_f, brdfs) in PARAM_VECTORS.items() if brdf in brdfs), None)


def push_values(material: MaterialData, spec: sl.ShaderSpec, common: dict) -> dict:
    """The values of exactly the push constants ``spec`` declares: ``common`` (viewproj,
    cam_pos, back_rect: the pass's), the material's colour and its parameter vector."""
    values = dict(common, color=list(material.color) + [1.0])
    vector = param_vector(material.brdf)
    if vector is not None:
        values[vector] = MaterialParams.of(material).vector(vector)
    return {name: values[name] for _typ, name in spec.push}


def draw_samplers(material: MaterialData, spec: sl.ShaderSpec, probe: dict, back: dict, images: dict,
                  shadow: dict | None = None, ao: dict | None = None, ssr: dict | None = None) -> dict:
    """The textures of one draw by sampler name: the probe's (``probe``: GPUProbe.samplers by
    whether the shader reads the irradiance, and "glossy"), the back-face pass's (``back``) for
    two-interface glass, and the images of the material's node graph (``images`` by
    TextureRef key: img0 .. imgK) that its variant declares."""
    textures = probe[material.brdf in NEEDS_IRRADIANCE]
    if glossy_roughness(material):
        textures = {**textures, **probe["glossy"]}
    if two_interface_glass(material):
        textures = {**textures, **back}
    declared = {name for _slot, _typ, name in spec.samplers}
    if shadow and "shadow_map" in declared:  # the frame's shadow atlas (gpu/shadows.py)
        textures = {**textures, **shadow}
    if ao and "ao_tex" in declared:  # the AO pass's texture (gpu/ao.py)
        textures = {**textures, **ao}
    if ssr and "ssr_color" in declared:  # the screen's colour and depth (gpu/ssr.py)
        textures = {**textures, **ssr}
    return {**textures, **{f"img{k}": images[t.key] for k, t in enumerate(material.images()) if f"img{k}" in declared}}


# BRDFs whose shader calls probe_irradiance(n) (shaders/material/brdf.glsl): the probe builds its
# irradiance only when one of them is visible.
NEEDS_IRRADIANCE = ("DIFFUSE", "PORCELAIN", "GLOSSY")
# BRDFs that receive the frame's directional lights (shaders/material/shadow.glsl direct_lights):
# MIRROR and GLASS read the original probe, sun included, in their lookups instead.
RECEIVES_LIGHTS = ("DIFFUSE", "PORCELAIN", "GLOSSY")
# BRDFs whose shader reads the GGX split sum (shaders/material/ggx.glsl): the probe builds its
# prefiltered levels only when one of them is visible.
NEEDS_GLOSSY = ("GLOSSY",)


def glass_lookup_roughness(material: MaterialData) -> float:
    """The roughness of rough glass's transmitted lookups (core/glass.py
    transmission_roughness; params.w of its shader)."""
    return float(core_glass.transmission_roughness(material.glass_roughness, material.ior,
                                                   two_interface_glass(material) or thin_glass(material)))


def on_mesh(material: MaterialData, open_surface: bool) -> MaterialData:
    """The material as drawn on a mesh (Pipeline._draw_list): two-interface glass on an open
    surface (core/culling.py has_open_edges: no back faces to leave through) is thin-walled
    (glass_model THIN, core/glass.py thin_walled); every other material as it is."""
    if open_surface and material.brdf == "GLASS" and material.glass_model == "TWO_INTERFACE":
        from dataclasses import replace

        return replace(material, glass_model="THIN")
    return material


def thin_glass(material: MaterialData) -> bool:
    """Whether the material is thin-walled glass (GLASS_THIN, shaders/material/glass_thin.glsl)."""
    return material.brdf == "GLASS" and material.glass_model == "THIN"


def two_interface_glass(material: MaterialData) -> bool:
    """Whether the material is glass seen through both of its surfaces (core/glass.py): its
    shader reads the back-face pass, which a frame renders only when one such draw exists."""
    return material.brdf == "GLASS" and material.glass_model == "TWO_INTERFACE"


GLASS_BACK_SAMPLERS = ("back",)


def _next_slot(samplers: tuple) -> int:
    """The first sampler slot after those of ``samplers`` (slots may have gaps: a rough
    glass has the glossy samplers' fixed slots without the irradiance's)."""
    return max(slot for slot, _typ, _name in samplers) + 1


MATERIAL_BLOCK = "struct MaterialBlock {\n  vec4 emission;\n  vec4 misc;\n  vec4 g[%d];\n};\n"
# with Principled layers (layered): their four rows between misc and the graph's (layers.glsl)
LAYERED_BLOCK = "struct MaterialBlock {\n  vec4 emission;\n  vec4 misc;\n  vec4 layer[4];\n  vec4 g[%d];\n};\n"


def layered(material: MaterialData):
    """The material's Principled layers (core/layers.py) when GLOSSY shades any, else None."""
    lay = material.layers
    return lay if material.brdf == "GLOSSY" and lay is not None and lay.any else None


def layer_defines(material: MaterialData) -> list:
    """PRINCIPLED_LAYERS and one define per layer in use (shaders/material/layers.glsl)."""
    lay = layered(material)
    if lay is None:
        return []
    return [("PRINCIPLED_LAYERS", 1)] + [(f"LAYER_{k}", 1) for k, on in
                                         (("COAT", lay.coat), ("SHEEN", lay.sheen), ("SPEC_TINT", lay.tinted)) if on]


def sheen_table_source() -> str:
    """shaders/material/layers.glsl's SHEEN_T: core/layers.py sheen_table (the albedo and the
    lobe's zonal moments), one vec3 per node, row-major (row = roughness)."""
    t = core_layers.sheen_table()
    vals = ", ".join("vec3(" + ", ".join(f"{float(x):.7g}" for x in node) + ")" for node in t.reshape(3, -1).T)
    return f"#define SHEEN_SIZE {t.shape[-1]}\nconst vec3 SHEEN_T[{t[0].size}] = vec3[]({vals});\n"


def _graph(material: MaterialData):
    """The material's node graph as its variant reads it: none for a holdout."""
    return None if material.brdf == "HOLDOUT" else material.graph


def material_block(material: MaterialData) -> np.ndarray | None:
    """The MaterialBlock (std140 float32) of a material with a node graph or emission, None for
    one with neither (its variant declares no block): the emission (colour x strength, or the
    strength alone when the graph gives the colour), misc = (alpha threshold, 0, 0, 0), then the
    graph's constants, one vec4 row each (core/nodegraph.py NodeGraph.const_block; one zero row
    without a graph)."""
    graph = _graph(material)
    lay = layered(material)
    if graph is None and not material.has_emission and lay is None and not material.alpha_blend:
        return None
    k = float(material.emission_strength) if material.has_emission else 0.0
    emission = (k, k, k) if material.has_input("emission") else tuple(k * c for c in material.emission_color)
    # misc = (alpha threshold, the constant alpha of a blended material without an alpha graph, 0, 0)
    alpha = float(material.alpha) if material.alpha_blend else 0.0
    head = np.array([*emission, 0.0, material.alpha_threshold, alpha, 0.0, 0.0], np.float32)
    rows = graph.const_block() if graph is not None else np.zeros((1, 4), np.float32)
    if lay is not None:
        rows = np.concatenate([lay.rows(), rows])
    return np.concatenate([head, rows.ravel()])


def mesh_spec(material: MaterialData, probe_defines: tuple = (), light_defines: tuple = (),
              ao_defines: tuple = (), ssr_defines: tuple = ()) -> sl.ShaderSpec:
    """Shader variant for one BRDF: only the code a material needs is compiled (the diffuse
    BRDFs add the probe's irradiance, see NEEDS_IRRADIANCE), and it declares exactly
    the push constants that its code reads (shaders/material/brdf.glsl, mesh_frag.glsl): a
    holdout reads only ``viewproj``, one whose graph gives the colour no ``color``, GLOSSY adds
    ``ggx_layer`` and the Fresnel BRDFs ``dielectric`` (PARAM_VECTORS).

    Node graph (core/nodegraph.py): its GLSL program (gpu/nodegraph_glsl.py, one per graph
    shape) between surface_inputs.glsl and brdf.glsl with node_ops.glsl, a define per output
    (GRAPH_COLOR, GRAPH_ROUGHNESS, GRAPH_METALLIC, GRAPH_EMISSION, GRAPH_ALPHA, GRAPH_NORMAL),
    a sampler per image (img0 ..), the vertex attributes and varyings of its UV maps (uv0 ..,
    GRAPH_UV<k>), attributes (col0 .., GRAPH_COL<k>) and tangents (tan, GRAPH_TANGENT). A
    material with a graph or emission reads the MaterialBlock (material_block, EMISSION when it
    emits). A material with neither compiles exactly what it did before node graphs.

    ``light_defines``: the frame's directional lights (gpu/shadows.py FrameLights.defines): a
    receiving BRDF (RECEIVES_LIGHTS) adds shadow.glsl, the LightBlock and, with shadowed
    lights, the atlas's sampler. ``ao_defines`` (gpu/ao.py mesh_defines; () for AO off): a
    receiving BRDF (gpu/ao.py RECEIVERS) adds them and the AO texture's sampler
    (shaders/material/ao.glsl). A shadow catcher (MaterialData.shadow_catcher) compiles
    SHADOW_CATCHER. ``ssr_defines`` (gpu/ssr.py mesh_defines): the material's screen-space
    reflection or refraction variant (ssr.glsl, its samplers and SSRBlock). () and an ordinary
    material compile what they did before."""
    irr = material.brdf in NEEDS_IRRADIANCE
    glossy = bool(glossy_roughness(material))
    holdout = material.brdf == "HOLDOUT"
    graph = _graph(material)
    prog = graph_glsl.program(graph) if graph is not None else None
    names = set(prog.outputs) if prog is not None else set()
    lay = layered(material)
    block = not holdout and (prog is not None or material.has_emission or lay is not None or material.alpha_blend)
    push = (("MAT4", "viewproj"),)
    if not holdout:
        push += (("VEC4", "cam_pos"),) + (() if "color" in names or material.shadow_catcher else (("VEC4", "color"),))
    vector = param_vector(material.brdf)
    if vector is not None:  # the BRDF's named parameters (MaterialParams)
        push += (("VEC4", vector),)
    if two_interface_glass(material):  # the back-face pass's valid texels (Pipeline._back_face_pass)
        push += (("VEC4", "back_rect"),)
    samplers = probe_gpu.PROBE_SAMPLERS + (probe_gpu.IRRADIANCE_SAMPLERS if irr else ())
    samplers += probe_gpu.GLOSSY_SAMPLERS if glossy else ()
    two = two_interface_glass(material)
    if two:  # the back-face pass (glass_two.glsl)
        samplers += tuple((_next_slot(samplers) + i, "FLOAT_2D", name) for i, name in enumerate(GLASS_BACK_SAMPLERS))
    defines = [(f"BRDF_{material.brdf}", 1)]
    if two:
        defines += [("GLASS_TWO_INTERFACE", 1), ("GLASS_EXIT_STEPS", core_glass.EXIT_STEPS)]
    thin = thin_glass(material)
    if thin:
        defines.append(("GLASS_THIN", 1))
    if glossy and material.brdf == "GLASS":
        defines.append(("GLASS_ROUGH", 1))
    fit = glossy_fit(material)
    if fit:
        defines += ggx_fit.glsl_defines()
    if glossy and glossy_skips_level0(material):
        defines.append(("GGX_NO_LEVEL0", 1))
    if material.alpha_blend and not holdout:  # premultiplied output (mesh_frag.glsl, gpu/blend_pass.py)
        defines.append(("ALPHA_BLEND", 1))
    ldefs = layer_defines(material)
    sheen = ("LAYER_SHEEN", 1) in ldefs
    defines += ldefs
    if sheen:
        sl.register_source("sheen_table.glsl", sheen_table_source())
    if prog is not None:
        samplers += tuple((_next_slot(samplers) + k, "FLOAT_2D", f"img{k}") for k in range(prog.images))
        defines += [(f"GRAPH_{n.upper()}", 1) for n in prog.outputs]
    ssr = None
    if ssr_defines and _next_slot(samplers) + len(ssr_gpu.SSR_SAMPLER_NAMES) <= shadows.SHADOW_SAMPLERS[0][0]:
        ssr = ssr_gpu.spec_parts(_next_slot(samplers))  # screen-space rays (issue 28), below the shadow map's slot
        samplers += ssr["samplers"]
        defines += list(ssr_defines)
    ao = bool(ao_defines) and ao_gpu.receives_ao(material)
    if ao:  # ambient occlusion (issue 26): the AO texture and its depth row (shaders/material/ao.glsl)
        samplers += ao_gpu.AO_SAMPLERS
        defines += list(ao_defines)
        push += (("VEC4", "ao_depth"),)
    # footprint filtering: probe_defines carries PROBE_FOOTPRINT (Pipeline.render)
    samplers += probe_gpu.FOOTPRINT_SAMPLERS if reads_footprint(probe_defines) else ()
    lit = bool(light_defines) and material.brdf in RECEIVES_LIGHTS
    if lit:
        defines += list(light_defines)
        if dict(light_defines).get("SHADOW_COUNT", 0):
            samplers += shadows.SHADOW_SAMPLERS
    if material.shadow_catcher:  # mesh_frag.glsl: the background times the light's ratio
        defines.append(("SHADOW_CATCHER", 1))
        if material.shadow_catcher == "TRANSPARENT":
            defines.append(("SHADOW_CATCHER_TRANSPARENT", 1))
    vertex_in = ((0, "VEC3", "pos"), (1, "VEC3", "nor"))
    varyings = (("VEC3", "world_pos"), ("VEC3", "world_nor"))
    if prog is not None:
        defines.append(("USE_GRAPH", 1))
        defines += [(f"GRAPH_UV{k}", 1) for k in range(prog.uv_maps)]
        defines += [(f"GRAPH_COL{k}", 1) for k in range(prog.attributes)]
        vertex_in += tuple((2 + k, "VEC2", f"uv{k}") for k in range(prog.uv_maps))
        varyings += tuple(("VEC2", f"v_uv{k}") for k in range(prog.uv_maps))
        if prog.view:  # Fresnel, Layer Weight, Bump (node_view.glsl)
            defines.append(("GRAPH_VIEW", 1))
        if prog.object_coords:  # Texture Coordinate Object / Normal (mesh_vert.glsl)
            defines.append(("GRAPH_OBJECT", 1))
            varyings += (("VEC3", "v_obj_pos"), ("VEC3", "v_obj_nor"))
        if prog.tangent:
            defines.append(("GRAPH_TANGENT", 1))
            vertex_in += ((2 + ng.MAX_UV_MAPS, "VEC4", "tan"),)
            varyings += (("VEC4", "world_tan"),)
        vertex_in += tuple((3 + ng.MAX_UV_MAPS + k, "VEC4", f"col{k}") for k in range(prog.attributes))
        varyings += tuple(("VEC4", f"v_col{k}") for k in range(prog.attributes))
    if block:
        defines.append(("MATERIAL_BLOCK", 1))
    if block and material.has_emission:
        defines.append(("EMISSION", 1))
    graph_sources = ()
    if prog is not None:
        sl.register_source(prog.name, prog.source)
        graph_sources = ("node_ops.glsl",) + (("node_view.glsl",) if prog.view else ()) + (prog.name,)
    return sl.ShaderSpec(
        name="hdribl_mesh",
        sources=probe_gpu.PROBE_SOURCES + (probe_gpu.IRRADIANCE_SOURCES if irr else ())
        + (("ggx.glsl",) if glossy else ()) + (("ggx_fit.glsl",) if fit else ())
        + ("material_params.glsl", "surface_inputs.glsl") + graph_sources
        + (("ao_common.glsl",) if ao else ()) + ("ao.glsl",) + ((ssr["source"],) if ssr else ())
        + (("sheen_table.glsl",) if sheen else ()) + ("layers.glsl", "brdf.glsl")
        + (("glass_two.glsl",) if two else ()) + (("glass_thin.glsl",) if thin else ()) + (("shadow.glsl",) if lit else ()) + ("mesh_frag.glsl",),
        vertex=("mesh_vert.glsl",),
        vertex_in=vertex_in,
        varyings=varyings,
        samplers=samplers,
        push=push,
        defines=tuple(defines) + (probe_gpu.GLOSSY_DEFINES if glossy else ()) + tuple(probe_defines),
        typedef=OBJECT_BLOCK + ((LAYERED_BLOCK if lay is not None else MATERIAL_BLOCK)
                                % (prog.const_rows if prog is not None else 1) if block else "")
        + (shadows.LIGHT_BLOCK if lit else "") + (ssr["typedef"] if ssr else ""),
        uniform_bufs=((0, "ObjectBlock", "obj"),) + (((1, "MaterialBlock", "mblock"),) if block else ())
        + ((shadows.LIGHT_UBO,) if lit else ()) + ((ssr["ubo"],) if ssr else ()),
    )


def reads_footprint(probe_defines: tuple) -> bool:
    """Whether shaders with these probe defines read the mip chain (PROBE_FOOTPRINT)."""
    return any(name == "PROBE_FOOTPRINT" for name, _value in probe_defines)


def glossy_roughness(material: MaterialData) -> tuple[float, ...]:
    """The roughnesses at which a material reads the prefiltered levels (ggx.glsl; the probe
    builds the GGX levels around them), () for none: GLOSSY its own, or with a roughness
    graph every level's (core/ggx.py ROUGHNESS_LEVELS; the graph's values are not read on
    the CPU); rough GLASS (glass_roughness > 0, GLASS_ROUGH) its reflection's and its
    transmission's (glass_lookup_roughness)."""
    if material.brdf in NEEDS_GLOSSY:
        lay = layered(material)
        coat = (float(min(max(lay.coat_roughness, 0.0), 1.0)),) if lay is not None and lay.coat else ()
        if material.has_input("roughness"):
            return tuple(ROUGHNESS_LEVELS)
        if glossy_fit(material):
            return tuple(ggx_fit.lookup_roughness(material.roughness)) + coat
        return (float(material.roughness),) + coat
    if material.brdf == "GLASS" and material.glass_roughness > 0.0:
        return float(material.glass_roughness), glass_lookup_roughness(material)
    return ()


# How far above ROUGHNESS_LEVELS[1] every roughness a material reads must lie for its shader to
# leave out the level-0 side of ggx_prefiltered (GGX_NO_LEVEL0): far above the fp32 rounding of
# the shader's roughness (the fitted lobe's bilinear parameters, ~1e-7).
LEVEL0_MARGIN = 1e-3


def glossy_skips_level0(material: MaterialData) -> bool:
    """Whether every roughness at which a GLOSSY material reads ggx_prefiltered lies above
    ROUGHNESS_LEVELS[1] (by LEVEL0_MARGIN), so that no pixel reads level 0 (probe_radiance) and
    its shader is compiled without that side (ggx.glsl GGX_NO_LEVEL0: the same values, one
    probe lookup fewer per prefiltered read on llvmpipe, which runs both sides of a ?:). Never
    with a roughness graph (any roughness) nor for glass (its lookups are left as they are)."""
    if material.brdf not in NEEDS_GLOSSY or material.has_input("roughness"):
        return False
    r = glossy_roughness(material)
    return bool(r) and min(r) > ROUGHNESS_LEVELS[1] + LEVEL0_MARGIN


def glossy_fit(material: MaterialData) -> bool:
    """Whether a material reads the fitted two-lookup lobe (GLOSSY_FIT, shaders/material/ggx_fit.glsl)
    instead of the split sum's lookup: GLOSSY with a roughness graph or a roughness above
    core/ggx_fit.py FIT_ROUGHNESS[0] (uses_fit)."""
    return material.brdf in NEEDS_GLOSSY and ggx_fit.uses_fit(material.roughness, material.has_input("roughness"))


def material_of(inst, slot: int) -> MaterialData:
    """The material of an instance's slot. A face whose material index lies past the object's
    slots takes the last slot, as Cycles and EEVEE draw it; an object without slots (and an
    empty slot, bridge/sync.py) draws NO_MATERIAL (core/scene_data.py)."""
    if not inst.materials:
        return NO_MATERIAL
    return inst.materials[min(slot, len(inst.materials) - 1)]