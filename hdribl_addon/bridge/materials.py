"""The material bridge: a Blender material (``material.hdribl``, or its node tree) as the
MaterialData the engine shades, with what it ignores named once."""
from __future__ import annotations

import math
from dataclasses import replace

from .. import compat
from ..core import nodegraph
from ..core.layers import PrincipledLayers
from ..core.scene_data import NO_MATERIAL, MaterialData
from .nodegraph import NotFollowed, Translator
from .nodegraph import label as _label
from .nodegraph import linked_from as _linked_from


HOLDOUT = MaterialData(brdf="HOLDOUT")


def _input(node, *names, default=None):
    for n in names:
        sock = node.inputs.get(n)
        if sock is not None:
            v = sock.default_value
            return tuple(v) if hasattr(v, "__len__") else float(v)
    return default


# Shader inputs the translator follows: (socket, graph output; core/nodegraph.py OUTPUT_TYPES)
_GRAPHED = (("Base Color", "color"), ("Color", "color"), ("Roughness", "roughness"), ("Metallic", "metallic"),
            ("Emission Color", "emission"), ("Alpha", "alpha"), ("Normal", "normal"), ("Coat Normal", "coat_normal"))
# which of them each shader type has that hdribl shades (the others: their value only)
_FOLLOWED = {"BSDF_PRINCIPLED": {"Base Color", "Roughness", "Metallic", "Emission Color", "Alpha", "Normal", "Coat Normal"},
             "BSDF_DIFFUSE": {"Color", "Normal"}, "BSDF_GLOSSY": {"Color", "Roughness", "Normal"},
             "BSDF_ANISOTROPIC": {"Color", "Roughness", "Normal"}, "BSDF_GLASS": {"Color", "Normal"},
             "BSDF_REFRACTION": {"Color", "Normal"}}


def _flat_normal_map(node, links) -> bool:
    """A Normal Map node whose Color is unlinked: its own flat colour, the unperturbed normal."""
    return (node.type == "NORMAL_MAP" and not node.mute and _linked_from(node.inputs["Color"], links) is None
            and _linked_from(node.inputs["Strength"], links) is None)


def _plain_normals(graph) -> tuple:
    """The normal outputs that are the surface's own normal (a Bump without a height): what the
    shader does without them."""
    return tuple(n for n, r in graph.outputs if n in nodegraph.NORMAL_OUTPUTS and r[0] == "n"
                 and graph.nodes[r[1]].op == "SHADING_NORMAL")


def shader_graph(shader, output) -> tuple:
    """(node graph of the shader's followed inputs or None, {input: constant} of the inputs
    whose graph is one value, what was ignored): each linked followed input becomes an output of
    one NodeGraph (bridge/nodegraph.py), or, where its chain is not followed, takes its
    default value and is named (one phrase per input). Every other linked input of the shader
    (and the output's Displacement) is named too."""
    tr = Translator()
    ignored = []
    followed = _FOLLOWED.get(shader.type, set())
    for sock in shader.inputs:
        if not sock.is_linked or not sock.enabled:
            continue
        src = _linked_from(sock, tr.links)
        if src is None:
            continue
        name = next((f for n, f in _GRAPHED if n == sock.name), None)
        if sock.name not in followed or name is None:
            ignored.append(f"{sock.name} <- {_label(src[0])}: not followed")
            continue
        if name in ("normal", "coat_normal") and _flat_normal_map(src[0], tr.links):
            continue
        try:
            tr.add(name, sock)
        except NotFollowed as exc:
            ignored.append(f"{sock.name} <- {_label(src[0])}: {exc}")
    if output is not None:
        disp = output.inputs.get("Displacement")
        if disp is not None and disp.is_linked:
            ignored.append("Displacement: not modelled")
    graph = tr.build()
    consts = {}
    if graph is not None:
        consts = {k: v for k, v in nodegraph.constant_outputs(graph).items() if k not in nodegraph.NORMAL_OUTPUTS}
        drop = tuple(consts) + _plain_normals(graph)
        graph = graph.without(*drop) if drop else graph
    return graph, consts, tuple(ignored)


def _only_glossy_reads(extra: dict, brdf: str) -> dict:
    """``extra`` without the roughness and metallic graphs, which only GLOSSY reads; each one
    dropped is named in ``ignored``."""
    out = dict(extra)
    g = out.get("graph")
    dropped = [k for k in ("roughness", "metallic") if g is not None and k in g.names]
    if dropped:
        out["graph"] = g.without(*dropped)
        out["ignored"] = tuple(out["ignored"]) + tuple(f"{k.capitalize()} texture: not read by {brdf}" for k in dropped)
    return out


def _rgb(node, name, default=(1.0, 1.0, 1.0)) -> tuple:
    v = _input(node, name, default=default)
    return tuple(min(max(float(x), 0.0), 1e6) if math.isfinite(float(x)) else 1.0 for x in tuple(v)[:3])


def _unit(node, name, default) -> float:
    x = float(_input(node, name, default=default))
    return min(max(x, 0.0), 1.0) if math.isfinite(x) else float(default)


def principled_layers(shader) -> PrincipledLayers:
    """The Principled BSDF's coat (Weight, Roughness, IOR, Tint), sheen (Weight, Roughness,
    Tint) and Specular Tint as GLOSSY shades them (core/layers.py); their values only (a link
    into them is named by shader_graph). Cycles clamps the weights to >= 0, the roughnesses to
    [0, 1], the coat IOR to >= 1 and the tints to >= 0."""
    if shader.type != "BSDF_PRINCIPLED":
        return PrincipledLayers()
    coat_ior = float(_input(shader, "Coat IOR", default=1.5))
    return PrincipledLayers(
        coat_weight=_unit(shader, "Coat Weight", 0.0), coat_roughness=_unit(shader, "Coat Roughness", 0.03),
        coat_ior=max(coat_ior, 1.0) if math.isfinite(coat_ior) else 1.5, coat_tint=_rgb(shader, "Coat Tint"),
        sheen_weight=_unit(shader, "Sheen Weight", 0.0), sheen_roughness=_unit(shader, "Sheen Roughness", 0.5),
        sheen_tint=_rgb(shader, "Sheen Tint"), specular_tint=_rgb(shader, "Specular Tint"))


# Principled inputs hdribl does not model, named when they differ from the value that turns
# them off (their links are named by shader_graph)
_UNMODELLED = (("Subsurface Weight", 0.0, "subsurface"), ("Anisotropic", 0.0, "anisotropy"),
               ("Thin Film Thickness", 0.0, "thin film"), ("Diffuse Roughness", 0.0, "Oren-Nayar diffuse roughness"))


def principled_notes(shader, metal: float, layers: PrincipledLayers) -> tuple[str, ...]:
    """What a Principled BSDF sets that GLOSSY does not model, one phrase each: subsurface,
    anisotropy, thin film, diffuse roughness, a partial transmission weight, a metal's
    Specular Tint (Cycles' F82 tint), and a sheen's tilt towards a linked Coat Normal."""
    notes = []
    for name, off, what in _UNMODELLED:
        sock = shader.inputs.get(name)
        if sock is not None and not sock.is_linked and float(sock.default_value) != off:
            notes.append(f"{name} {float(sock.default_value):g}: {what} not modelled")
    tw = float(_input(shader, "Transmission Weight", "Transmission", default=0.0))
    if 0.0 < tw < 0.5:
        notes.append(f"Transmission Weight {tw:g}: partial transmission not modelled (opaque)")
    if metal > 0.0 and layers.tinted:
        notes.append("Specular Tint on metal: F82 tint not modelled")
    cn = shader.inputs.get("Coat Normal")
    if layers.sheen and layers.coat and cn is not None and cn.is_linked:
        # Cycles' sheen normal: N mixed towards the Coat Normal by the coat weight (svm/closure.h)
        notes.append("Sheen under a Coat Normal: the sheen's tilt towards it not modelled (sheen on Normal)")
    return tuple(notes)


def alpha_mode(mat, shader, names, consts) -> dict:
    """The MaterialData fields of the Principled Alpha (Cycles: transparency, always). An alpha
    below 1 that is one value (unlinked, or a graph that folds to one) is blended
    (gpu/blend_pass.py). An alpha graph is clipped at the material's threshold, as the glTF
    importer's MASK cutoff and EEVEE's Dithered method leave hard edges, unless the material's
    Render Method is Blended (Material > Settings; the glTF importer sets it for BLEND)."""
    if "alpha" in names:
        if compat.blended_render_method(mat):
            return {"alpha_blend": True}
        return {"alpha_threshold": min(max(compat.alpha_clip_threshold(mat), 0.0), 1.0)}
    a = float(consts.get("alpha", _input(shader, "Alpha", default=1.0)))
    a = min(max(a, 0.0), 1.0) if math.isfinite(a) else 1.0
    return {"alpha_blend": True, "alpha": a} if a < 1.0 else {}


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
    never set: Principled BSDF transmission -> GLASS, sheen, coat or a specular tint -> GLOSSY with
    its layers (core/layers.py), metallic at roughness 0 -> MIRROR, else GLOSSY (its roughness, metallic, Specular IOR Level and IOR: a GGX layer
    over the diffuse base colour, or a metal), DIFFUSE when it has neither metallic nor a
    specular level; Glossy/Glass/Diffuse BSDF nodes map directly. A roughness or metallic
    texture makes it GLOSSY (the BRDF that reads them per pixel).

    The node graph behind the base colour, roughness, metallic, emission colour, alpha (clip)
    and normal (shader_graph: image textures, vertex colours, normal maps and the nodes between
    them) replaces those inputs per pixel, or, when it is one value, their values; an emission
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
    graph, consts, ignored = shader_graph(shader, output)
    color = tuple(consts.get("color") or _input(shader, "Base Color", "Color", default=(0.8, 0.8, 0.8, 1.0))[:3])
    ior = float(_input(shader, "IOR", default=1.5))
    extra = dict(graph=graph, ignored=tuple(pre) + ignored)
    names = graph.names if graph is not None else ()
    if shader.type == "BSDF_PRINCIPLED":
        rough = min(max(float(consts.get("roughness", _input(shader, "Roughness", default=0.5))), 0.0), 1.0)
        metal = min(max(float(consts.get("metallic", _input(shader, "Metallic", default=0.0))), 0.0), 1.0)
        spec = max(float(_input(shader, "Specular IOR Level", default=0.5)), 0.0)
        strength = float(_input(shader, "Emission Strength", default=0.0))
        if math.isfinite(strength) and strength > 0.0:
            extra["emission_strength"] = min(strength, 1e30)  # float32 in the shader
            emission = consts.get("emission") or _input(shader, "Emission Color", "Emission", default=(0.0,) * 4)[:3]
            extra["emission_color"] = tuple(max(float(x), 0.0) for x in emission)
        elif "emission" in names:
            extra["graph"] = graph = graph.without("emission")
            names = graph.names if graph is not None else ()
        extra.update(alpha_mode(mat, shader, names, consts))
        per_pixel = "roughness" in names or "metallic" in names
        layers = principled_layers(shader)
        if spec == 0.0:  # no dielectric layer to tint
            layers = replace(layers, specular_tint=(1.0, 1.0, 1.0))
        if metal >= 0.5 and rough == 0.0 and not per_pixel and not layers.any:
            return MaterialData("MIRROR", color, ior, **dict(extra, ignored=tuple(extra["ignored"]) + principled_notes(shader, metal, layers)))
        if _input(shader, "Transmission Weight", "Transmission", default=0.0) >= 0.5:
            return MaterialData("GLASS", color, ior, glass_roughness=rough, **_only_glossy_reads(extra, "GLASS"))
        extra["ignored"] = tuple(extra["ignored"]) + principled_notes(shader, metal, layers)
        if layers.any:
            # sheen, coat or specular tint: GLOSSY with its layers (core/layers.py), at any
            # metallic and roughness (GLOSSY at roughness 0 is the mirror)
            return MaterialData("GLOSSY", color, ior, roughness=rough, metallic=metal, specular=spec,
                                layers=layers, **extra)
        if metal == 0.0 and spec == 0.0 and not per_pixel:
            return MaterialData("DIFFUSE", color, ior, **extra)
        # a GGX specular layer (split sum, core/ggx.py) over the diffuse base, or a metal
        return MaterialData("GLOSSY", color, ior, roughness=rough, metallic=metal, specular=spec, **extra)
    if shader.type in ("BSDF_GLOSSY", "BSDF_ANISOTROPIC"):
        rough = min(max(float(consts.get("roughness", _input(shader, "Roughness", default=0.5))), 0.0), 1.0)
        if rough > 0.0 or "roughness" in names:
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
