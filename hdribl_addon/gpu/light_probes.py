"""Light probes captured from the scene (issue 28, item 3): Blender's Light Probe > Sphere
objects, captured through our own pipeline and read by the surfaces in their influence.

Never imports bpy. core/light_probe.py holds the maths (influence, parallax, the six views and
their resampling to a latitude-longitude image).

A capture (:meth:`LightProbePass.capture`) renders the frame six times from the probe's
position (90 degree square views, near / far = the probe's clip start / end) through a
pipeline of its own (so the frame's AA targets and exposure state are not touched), without
any local probe (one bounce, as EEVEE's capture sees surfaces lit by the world only), reads the
scene-linear HDR of each view back, resamples the six views to a latitude-longitude image
(core/light_probe.py faces_to_latlong) and makes it a GPUProbe exactly as the world probe is
made from its file (gpu/probe_gpu.py: the cube, irradiance, GGX levels, all on demand): the
same code prefilters both, and the disk cache keeps what it builds by the capture's content.

Re-capture happens only when what a capture sees changed: its fingerprint holds the probe, the
capture size, the world probe request, the lights, the shadow and AO settings, and the mesh
version, matrix and materials of every instance whose box comes within the probe's clip_end
(core/light_probe.py instance_in_range). ``captures`` counts them. With ``auto_update`` off a
kept capture stays until the Bake operator (a new ``bake_token``) asks for a new one.

Each drawn single instance reads the probe with the largest influence weight at its box's
centre (none: its variant is the plain one, bit for bit); its shader variant
(:meth:`LightProbePass.spec`) adds the local lookups (shaders/material/local_probe.glsl), which
blend with the world probe per fragment over the falloff.
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import replace

import numpy as np

from ..core import light_probe as core_lp
from ..core.antialias import AASettings
from ..core.probe_io import ProbeImage, probe_stats
from ..core.scene_data import ProbeRequest
from . import materials as mats
from . import probe_gpu
from . import shader_lib as sl

LOCAL_PROBE_BLOCK = ("struct LocalProbeBlock {\n  mat4 influence;\n  mat4 parallax;\n  vec4 position;\n"
                     "  vec4 params;\n};\n")
LOCAL_UBO = (4, "LocalProbeBlock", "lpblock")  # after ObjectBlock, MaterialBlock, LightBlock, SSRBlock (gpu/ssr.py)
LOCAL_SAMPLER_NAMES = ("lp_env", "lp_irr", "lp_pref")
# BRDFs that read a local probe (a holdout and a shadow catcher show the world behind them)
READERS = ("MIRROR", "GLASS", "GLOSSY", "DIFFUSE", "PORCELAIN")
LAST_FREE_SLOT = 12  # 13: shadow map, 14: AO, 15: the mip chain (gpu/shadows.py, ao.py, probe_gpu.py)

_DEF = re.compile(r"^(?:const\s+)?(?:vec[234]|ivec[234]|float|int|bool|void)(?:\[\w*\])?\s+(\w+)\s*[\(\[=]", re.M)
_RENAMED_SAMPLERS = {"env": "lp_env", "irr": "lp_irr", "pref": "lp_pref", "env_mip": "lp_env_mip",
                     "PROBE_FOOTPRINT": "LP_NO_FOOTPRINT"}  # the local copy reads level 0 only


def local_source(irradiance: bool, glossy: bool) -> str:
    """The name of the generated source with the lp_ copy of the world probe's lookups
    (probe_sample.glsl, and probe_irradiance.glsl / ggx.glsl when the variant reads them): every
    function and constant they define and every sampler they read renamed with lp_."""
    files = ("probe_sample.glsl",) + (("probe_irradiance.glsl",) if irradiance else ()) \
        + (("ggx.glsl",) if glossy else ())
    text = "\n".join(sl.glsl(f) for f in files)
    names = dict(_RENAMED_SAMPLERS)
    names.update({n: "lp_" + n for n in _DEF.findall(text) if n != "main"})
    pattern = re.compile(r"\b(" + "|".join(sorted(map(re.escape, names), key=len, reverse=True)) + r")\b")
    out = pattern.sub(lambda m: names[m.group(1)], text)
    name = f"lp_copy_{int(irradiance)}{int(glossy)}.glsl"
    sl.register_source(name, out)
    return name


def local_spec(spec: sl.ShaderSpec) -> sl.ShaderSpec | None:
    """A mesh variant ``spec`` with the local probe's lookups (module docstring), or None where
    its samplers leave no three free slots below the shadow map's."""
    slots = [s for s, _t, _n in spec.samplers if s <= LAST_FREE_SLOT]
    base = max(slots, default=-1) + 1
    if base + len(LOCAL_SAMPLER_NAMES) - 1 > LAST_FREE_SLOT:
        return None
    src = spec.sources
    irr = "probe_irradiance.glsl" in src
    glossy = "ggx.glsl" in src
    at = src.index("material_params.glsl")
    if "ggx_fit.glsl" in src:
        at = min(at, src.index("ggx_fit.glsl"))
    names = LOCAL_SAMPLER_NAMES[:1] + (LOCAL_SAMPLER_NAMES[1:2] if irr else ()) + (LOCAL_SAMPLER_NAMES[2:] if glossy else ())
    samplers = spec.samplers + tuple((base + i, "FLOAT_2D", n) for i, n in enumerate(names))
    defines = spec.defines + (("LOCAL_PROBE", 1),) + ((("LOCAL_PROBE_IRRADIANCE", 1),) if irr else ()) \
        + ((("LOCAL_PROBE_GLOSSY", 1),) if glossy else ())
    return replace(spec, sources=src[:at] + (local_source(irr, glossy), "local_probe.glsl") + src[at:],
                   samplers=samplers, defines=defines, typedef=spec.typedef + LOCAL_PROBE_BLOCK,
                   uniform_bufs=spec.uniform_bufs + (LOCAL_UBO,))


class LightProbePass:
    """The frame's captured sphere probes and which instance reads which (module docstring)."""

    def __init__(self, make_pipeline):
        self._make_pipeline = make_pipeline  # () -> a Pipeline for the captures (gpu/pipeline.py)
        self._pipe = None
        self._kept: dict = {}  # probe name -> (fingerprint, bake token, GPUProbe)
        self._bbox: dict = {}  # (mesh key, version) -> (min, max) of its positions
        self.captures = 0  # captures run (six views each)
        self.capture_ms = 0.0  # the last capture's time
        self._active: list = []  # (LocalProbe, GPUProbe, LocalProbeBlock buffer) of this frame
        self._assign: dict = {}  # id(instance) -> index into _active
        self._inside: set = set()  # id(instance) of those whose whole box has weight 1
        self._ubos: dict = {}  # LocalProbe -> its LocalProbeBlock buffer

    def release(self) -> None:
        if self._pipe is not None:
            self._pipe.release()
        self._pipe = None
        self._kept.clear()
        self._ubos.clear()
        self._active, self._assign = [], {}

    # --- what a capture sees -------------------------------------------------------------
    def _box(self, frame, inst):
        mesh = frame.meshes.get(inst.mesh_key)
        if mesh is None:
            return None
        key = (inst.mesh_key, mesh.version)
        hit = self._bbox.get(key)
        if hit is None or hit[2] is not mesh.positions:
            pos = np.asarray(mesh.positions, np.float64).reshape(-1, 3)
            if not len(pos):
                return None
            hit = self._bbox[key] = (pos.min(0), pos.max(0), mesh.positions)
        lo, hi = hit[0], hit[1]
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        m = np.asarray(inst.matrix, np.float64)
        world = corners @ m[:3, :3].T + m[:3, 3]
        return world.min(0), world.max(0)

    def fingerprint(self, frame, probe: core_lp.LocalProbe, size: int) -> int:
        """A hash of everything the probe's capture sees (module docstring)."""
        parts = [probe, size, frame.probe, tuple(frame.lights), frame.shadows, frame.ao]
        for inst in frame.instances:
            box = self._box(frame, inst)
            if box is None or not core_lp.instance_in_range(probe, *box):
                continue
            mesh = frame.meshes[inst.mesh_key]
            # the version, not the key: a final render's evaluated meshes have new keys, and an
            # unchanged one keeps its version (bridge/meshes.py), which is unique in the process
            parts.append((mesh.version, np.asarray(inst.matrix, np.float64).tobytes(),
                          inst.materials, inst.probe_visible))
        return hash(tuple(parts))

    # --- the frame -----------------------------------------------------------------------
    def prepare(self, frame, world) -> None:
        """Capture (when changed) and prepare every probe of ``frame.light_probes`` that some
        drawn instance reads, as the world probe ``world`` is prepared for the frame: its
        irradiance and GGX levels only when an instance that reads it has a BRDF that needs them
        (gpu/materials.py NEEDS_IRRADIANCE, glossy_roughness)."""
        import gpu

        self._active, self._assign = [], {}
        settings = getattr(frame, "light_probes", None)
        if settings is None or not settings.probes:
            return
        probes = tuple(p for p in settings.probes if p.is_valid())
        for name in set(self._kept) - {p.name for p in probes}:  # a probe deleted or made invalid
            del self._kept[name]
        if len(self._bbox) > 4096 or len(self._ubos) > 256:  # the viewport's edits make new versions
            self._bbox.clear()
            self._ubos.clear()
        chosen, readers, inside = {}, {}, set()
        for inst in frame.instances:
            if not any(m.brdf in READERS and not m.shadow_catcher for m in inst.materials):
                continue
            box = self._box(frame, inst)
            if box is None:
                continue
            i, _w = core_lp.best_probe(probes, (box[0] + box[1]) * 0.5)
            if i >= 0:
                chosen[id(inst)] = i
                corners = np.array([[x, y, z] for x in (box[0][0], box[1][0]) for y in (box[0][1], box[1][1])
                                    for z in (box[0][2], box[1][2])])
                if core_lp.influence_weight(probes[i], corners).min() >= 1.0:
                    inside.add(id(inst))
                readers.setdefault(i, []).extend(inst.materials)
        index = {}
        for i in sorted(readers):
            lp = probes[i]
            gp = self._probe(frame, lp, settings)
            if gp is None:
                continue
            if any(m.brdf in mats.NEEDS_IRRADIANCE for m in readers[i]):
                gp.ensure_irradiance(world.irradiance_method or frame.probe.irradiance)
            rough = [r for m in readers[i] for r in mats.glossy_roughness(m)]
            if rough:
                gp.ensure_glossy(rough)
            index[i] = len(self._active)
            if lp not in self._ubos:
                self._ubos[lp] = gpu.types.GPUUniformBuf(core_lp.block(lp))
            self._active.append((lp, gp, self._ubos[lp]))
        self._assign = {k: index[i] for k, i in chosen.items() if i in index}
        self._inside = inside

    def _probe(self, frame, lp: core_lp.LocalProbe, settings) -> probe_gpu.GPUProbe | None:
        size = int(settings.resolution)
        if not settings.auto_update and settings.bake_token == 0:  # deleted, not baked again
            self._kept.pop(lp.name, None)
            return None
        kept = self._kept.get(lp.name)
        if kept is not None and kept[1] == settings.bake_token and not settings.auto_update:
            return kept[2]
        fp = self.fingerprint(frame, lp, size)
        if kept is not None and kept[0] == fp and kept[1] == settings.bake_token:
            return kept[2]
        gp = self.capture(frame, lp, size)
        self._kept[lp.name] = (fp, settings.bake_token, gp)
        return gp

    def capture(self, frame, lp: core_lp.LocalProbe, size: int) -> probe_gpu.GPUProbe:
        """Six views of the scene from the probe (module docstring) -> a GPUProbe."""
        import time

        t0 = time.perf_counter()
        if self._pipe is None:
            self._pipe = self._make_pipeline()
        cams = core_lp.face_cameras(lp, size)
        seen = [inst for inst in frame.instances if inst.probe_visible]  # Visibility > Light Probes > Sphere
        faces = []
        for cam in cams:
            view = replace(frame, camera=cam, aa=AASettings(), light_probes=None, transparent_background=False,
                           track_stops=None, afterimage=None, dt=0.0, instances=seen)
            faces.append(np.array(self._pipe.render(view, read_hdr=True, read_display=False).hdr[..., :3]))
        pixels = core_lp.faces_to_latlong(faces, cams, 2 * size) * float(lp.intensity)
        pixels = np.nan_to_num(np.maximum(pixels, 0.0), nan=0.0, posinf=0.0).astype(np.float32)
        # keyed by its content: the irradiance and GGX levels built from it go to the probe disk
        # cache (core/probe_store.py), so an identical capture (the same scene in a later
        # session, a Bake that changed nothing) reads them back instead of building them
        key = "capture:" + hashlib.sha256(pixels.tobytes()).hexdigest()
        image = ProbeImage(pixels=pixels, path=f"light probe {lp.name}", layout="LATLONG",
                           source_size=(4 * size, 2 * size), stats=probe_stats(pixels), key=key)
        request = ProbeRequest(path=image.path, storage=frame.probe.storage, cube_size=int(size),
                               irradiance=frame.probe.irradiance)
        gp = probe_gpu.GPUProbe(image, request)
        self.captures += 1
        self.capture_ms = (time.perf_counter() - t0) * 1e3
        return gp

    # --- the draws -----------------------------------------------------------------------
    def spec(self, spec: sl.ShaderSpec, inst, material) -> sl.ShaderSpec:
        """The variant of one draw: ``spec`` with the local lookups where the instance reads a
        probe and its BRDF is a reader; else ``spec`` itself."""
        if id(inst) not in self._assign or material.brdf not in READERS or material.shadow_catcher:
            return spec
        out = local_spec(spec)
        if out is None:
            return spec
        # the whole box at weight 1 (influence is convex: its corners bound it): no world lookup
        return replace(out, defines=out.defines + (("LOCAL_PROBE_INSIDE", 1),)) if id(inst) in self._inside else out

    def bind(self, sh, spec: sl.ShaderSpec, inst) -> dict:
        """Bind the LocalProbeBlock of a local variant; its samplers, to go with the draw's."""
        if not any(u[2] == "lpblock" for u in spec.uniform_bufs):
            return {}
        _lp, gp, ubo = self._active[self._assign[id(inst)]]
        sh.uniform_block("lpblock", ubo)
        declared = {n for _s, _t, n in spec.samplers}
        out = {"lp_env": gp.env}
        if "lp_irr" in declared:
            out["lp_irr"] = gp.irr
        if "lp_pref" in declared:
            out["lp_pref"] = gp.pref_padded
        return out

    @property
    def stats(self) -> dict:
        return {"captures": self.captures, "capture_ms": self.capture_ms,
                "active": [lp.name for lp, _g, _u in self._active], "readers": len(self._assign),
                # each read probe's irradiance and GGX levels (built once per capture, on demand)
                "build_ms": {lp.name: gp.irradiance_ms + gp.glossy_ms for lp, gp, _u in self._active},
                "glossy_cached": {lp.name: gp.glossy_cached for lp, gp, _u in self._active}}
