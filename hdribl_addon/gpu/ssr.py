"""Screen-space reflections and refraction (issue 28): the scene pass's extra phases.

Never imports bpy. A frame whose FrameData.ssr is on and that draws a material reading the
screen (``reflects`` / ``refracts``) runs its scene pass (gpu/pipeline.py Pipeline._scene_pass)
in this order; any other frame draws exactly as before:

    opaque     depth pre-pass and shading of every draw but the refracting glass (reflecting
               ones read the probe here), then the background          -> HDR + depth
    copy       HDR colour and linear view depth -> ssr colour / depth (shaders/ssr/ssr_copy_frag.glsl)
    glass      the refracting glass (depth pre-pass, then shading): its transmitted rays march
               the copy of the opaque scene (shaders/material/ssr.glsl SCREEN_REFRACT)
    copy       again, with the glass, when reflecting draws follow
    reflect    the reflecting draws again with their SSR variant, depth-tested against the
               buffer (LESS_EQUAL, no depth writes: only their visible fragments), their
               reflected rays marching the copy (SCREEN_REFLECT): a mirror shows the glass,
               the glass the mirror as the probe lit it

core/ssr.py is the fp64 statement of the march.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import ssr as core_ssr
from . import shader_lib as sl

SSR_BLOCK = "struct SSRBlock {\n  vec4 size;\n  vec4 depth_row;\n  vec4 params;\n};\n"
SSR_UBO = (3, "SSRBlock", "sblock")  # after ObjectBlock (0), MaterialBlock (1), LightBlock (2)
SSR_SAMPLER_NAMES = ("ssr_color", "ssr_depth")
REFLECTORS = ("MIRROR", "PORCELAIN", "GLOSSY")
# GLOSSY at most this rough traces the mirror direction alone (one ray: the lobe is narrower
# than a few pixels of the march)
ONE_RAY_ROUGHNESS = 0.05

COPY = sl.ShaderSpec(
    name="hdribl_ssr_copy",
    sources=("ssr_copy_frag.glsl",),
    samplers=((0, "FLOAT_2D", "scene_color"), (1, "FLOAT_2D", "scene_depth")),
    push=(("VEC4", "proj_z"),),
    outputs=((0, "VEC4", "out_color"), (1, "VEC4", "out_depth")),
    defines=(("SSR_BACKGROUND_DEPTH", repr(core_ssr.BACKGROUND_DEPTH)),),
)


def reflects(material, settings) -> bool:
    """Whether ``material`` reads screen-space reflections under ``settings`` (SSRSettings or
    None): mirror, porcelain, and GLOSSY no rougher than max_roughness (any, with a roughness
    graph: the shader fades per pixel)."""
    if settings is None or not settings.reflections or material.brdf not in REFLECTORS or material.shadow_catcher:
        return False
    if material.brdf == "GLOSSY" and not material.has_input("roughness"):
        return float(material.roughness) < settings.max_roughness
    return True


def refracts(material, settings) -> bool:
    """Whether ``material`` is glass whose transmitted rays read the screen."""
    return settings is not None and settings.refraction and material.brdf == "GLASS" and not material.shadow_catcher


def mesh_defines(material, settings) -> tuple:
    """The defines of ``material``'s SSR variant (() for none): SSR_REFLECT and / or SSR_REFRACT, the
    march's step counts and, for rough GLOSSY, the lobe's rays and their Hammersley angles."""
    refl, refr = reflects(material, settings), refracts(material, settings)
    if not (refl or refr):
        return ()
    rays = 1
    if material.brdf == "GLOSSY" and (material.has_input("roughness") or material.roughness > ONE_RAY_ROUGHNESS):
        rays = max(1, int(settings.lobe_rays))
    # refracting glass reflects the screen too (one ray), in its own phase
    kinds = [("SSR_REFLECT", 1)] if refl or (refr and settings.reflections) else []
    kinds += [("SSR_REFRACT", 1)] if refr else []
    out = kinds + [("SSR_STEPS", max(1, int(settings.steps))),
           ("SSR_REFINE", max(0, int(settings.refine))), ("SSR_LOBE_RAYS", rays),
           ("SSR_EDGE_FADE", repr(core_ssr.EDGE_FADE)), ("SSR_DEPTH_BIAS", repr(core_ssr.DEPTH_BIAS))]
    if rays > 1:
        xi2 = ", ".join(repr(core_ssr._radical_inverse(i)) for i in range(rays))
        out.append(("SSR_XI2", f"float[{rays}]({xi2})"))
    return tuple(out)


def spec_parts(first_slot: int) -> dict:
    """What an SSR variant adds to its mesh spec (gpu/materials.py mesh_spec): its two samplers
    from ``first_slot``, the SSRBlock, the source (before brdf.glsl)."""
    return {"samplers": tuple((first_slot + i, "FLOAT_2D", n) for i, n in enumerate(SSR_SAMPLER_NAMES)),
            "typedef": SSR_BLOCK, "ubo": SSR_UBO, "source": "ssr.glsl"}


@dataclass
class Plan:
    """The draws of one scene pass by phase (indices into the pass's draw list)."""

    opaque: list
    glass: list
    reflect: list


def fb_textures(pipe, fb):
    """(colour, depth) textures of the scene framebuffer ``fb`` of ``pipe`` (its frame target or
    an AA target, gpu/pipeline.py)."""
    if fb is pipe._fb:
        return pipe._hdr, pipe._depth
    for _size, tex, tfb, dep in pipe._aa_targets.values():
        if tfb is fb:
            return tex, dep
    raise ValueError("screen-space rays: the scene framebuffer is not one of the pipeline's targets")


class SSRPass:
    """The copy targets (per size) and the SSRBlock; counters for tests."""

    def __init__(self):
        self._targets: dict = {}
        self._ubo = None
        self.copies = 0  # copy passes drawn (tests: a frame without SSR materials draws none)
        self.redraws = 0  # SSR variant draws

    def release(self) -> None:
        self._targets.clear()
        self._ubo = None

    def plan(self, frame, draws: list) -> Plan | None:
        """The phases of this frame's scene pass, None when no draw reads the screen (the pass
        then draws as it always did)."""
        s = getattr(frame, "ssr", None)
        if s is None:
            return None
        # alpha-blended draws are drawn last, over all of this (gpu/blend_pass.py), never here
        glass = [i for i, d in enumerate(draws) if refracts(d[2], s) and not d[2].alpha_blend]
        refl = [i for i, d in enumerate(draws) if reflects(d[2], s) and not d[2].alpha_blend]
        if not glass and not refl:
            return None
        gset = set(glass)
        return Plan(opaque=[i for i in range(len(draws)) if i not in gset], glass=glass, reflect=refl)

    def target(self, w: int, h: int):
        import gpu

        hit = self._targets.get((w, h))
        if hit is None:
            color = gpu.types.GPUTexture((w, h), format="RGBA32F")
            depth = gpu.types.GPUTexture((w, h), format="R32F")
            fb = gpu.types.GPUFrameBuffer(color_slots=(color, depth))
            self._targets.clear()  # one size at a time (the frame's, or the supersampled one)
            hit = self._targets[(w, h)] = (color, depth, fb)
        return hit

    def block(self, frame, w: int, h: int):
        """The SSRBlock of this pass (size, depth row, parameters), updated in place."""
        import gpu

        s = frame.ssr
        row = -np.asarray(frame.camera.view, np.float64)[2]
        data = np.array([w, h, 1.0 / w, 1.0 / h, *row, max(s.thickness, 0.0), max(s.max_distance, 0.0),
                         max(s.max_roughness, core_ssr.MIN_MAX_ROUGHNESS), 0.0],
                        np.float32)
        if self._ubo is None:
            self._ubo = gpu.types.GPUUniformBuf(data)
        else:
            self._ubo.update(data)
        return self._ubo

    def copy(self, pipe, frame, fb, w: int, h: int) -> dict:
        """Copy the scene target's colour and linear depth -> {ssr_color, ssr_depth}."""
        color, depth = fb_textures(pipe, fb)
        out_c, out_d, out_fb = self.target(w, h)
        p = np.asarray(frame.camera.projection, np.float64)
        proj_z = [float(p[2, 2]), float(p[2, 3]), float(p[3, 2]), float(p[3, 3])]
        sl.draw_fullscreen(sl.shader(COPY), out_fb, w, h, lambda sh: sl.bind_inputs(
            sh, {"scene_color": color, "scene_depth": depth}, {"proj_z": proj_z}))
        self.copies += 1
        return {"ssr_color": out_c, "ssr_depth": out_d}


def phases(pipe, frame, plan: Plan, draws: list, inputs: tuple, probe_defines: tuple, ao_defines: tuple, fb, vp,
           w: int, h: int) -> None:
    """After the opaque draws and the background of ``pipe``'s scene pass into ``fb`` (module
    docstring): copy, the refracting glass, copy again, the reflecting draws' SSR variants
    (gpu/pipeline.py Pipeline._draw_meshes draws each phase)."""
    import gpu

    from . import instancing
    from . import materials as mats  # (materials imports this module)

    ubo = pipe.ssr.block(frame, w, h)

    def variants(idx):
        # each with the local probe's lookups where its instance reads one (gpu/light_probes.py):
        # the screen's rays fall back to that probe
        return [(draws[i], instancing.variant(pipe.light_probes.spec(mats.mesh_spec(
            draws[i][2], probe_defines, pipe.frame_lights.defines, ao_defines,
            mesh_defines(draws[i][2], frame.ssr)), draws[i][0], draws[i][2]), draws[i][0])) for i in idx]

    textures = pipe.ssr.copy(pipe, frame, fb, w, h)
    for idx, reflecting in ((plan.glass, False), (plan.reflect, True)):
        if not idx:
            continue
        if reflecting and plan.glass:  # the reflections see the glass
            textures = pipe.ssr.copy(pipe, frame, fb, w, h)
        with fb.bind():
            gpu.state.viewport_set(0, 0, w, h)
            # glass: its own depth pre-pass and depth writes; reflections: only the visible
            # fragments of what the opaque phase drew (LESS_EQUAL, no depth writes)
            pipe._draw_meshes(variants(idx), inputs, vp, prepass=not reflecting, depth_write=not reflecting,
                              ssr=(ubo, textures), count=not reflecting)
        pipe.ssr.redraws += len(idx)
