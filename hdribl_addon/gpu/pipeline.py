"""The frame pipeline: FrameData in, scene-linear HDR and display-referred images out.

Never imports bpy. One :class:`Pipeline` per engine instance (final render or viewport) keeps
its GPU resources between frames: probe cubes (:class:`ProbeCache`), mesh batches (rebuilt only
when a mesh's version changes), render targets (rebuilt only when the size changes).

The passes of one frame (:meth:`Pipeline.render`, read it top to bottom):
    meshes     upload changed meshes and the instances' matrices; the draw list
    probe      radiance cube; irradiance / GGX levels only when a drawn BRDF reads them
               (gpu/materials.py NEEDS_IRRADIANCE, glossy_roughness); the cube's mip chain
               when probe filtering is on (footprint-filtered lookups, core/footprint.py)
    shadows    the directional lights and their shadow maps (gpu/shadows.py)
    ao         (frame.ao, issue 26) GTAO of the probe's light at the frame's size (gpu/ao.py):
               a normal + depth pre-pass of the opaque draws, then the AO pass -> (visibility,
               bent normal), read by the receiving mesh shaders (shaders/material/ao.glsl)
    scene      background from the cube, then meshes with depth             -> HDR (RGBA32F)
               anti-aliased (core/antialias.py): SUPERSAMPLE draws it at k x the size and
               box-resolves it (aa_resolve); JITTER draws it once per sub-pixel offset and
               averages in HDR (aa_accumulate), before the luminance reduction of the post;
               with screen-space rays (frame.ssr, issue 28) glass and the reflecting draws come
               after the opaque ones and read a copy of the screen (gpu/ssr.py phases)
    post       exposure / bloom / vignette / tone mapping (gpu/post.py)     -> display (RGBA32F)
    readback   the HDR and display images, each only when asked for
"""
from __future__ import annotations

import weakref
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..core import antialias as core_aa
from ..core import culling
from ..core import footprint as core_footprint
from ..core import irradiance as core_irr
from ..core.scene_data import FrameData
from . import ao as ao_gpu
from . import background as bg_pass
from . import blend_pass, depth_prepass
from . import glass_pass
from . import instancing
from . import light_probes as lp_gpu
from . import materials as mats
from . import probe_gpu
from . import scene_aa
from . import shader_lib as sl
from .scene_aa import accumulation_key  # noqa: F401  (the engine reads it from here)
from .meshes import MeshBatches, gl_matrix, normal_matrix
from . import shadows as gpu_shadows
from . import ssr as ssr_gpu
from ..core import shadows as core_shadows
from .passes import PassClock
from .post import PostChain

def irradiance_defines(method: str) -> tuple:
    """The define that compiles only ``method``'s lookup into probe_irradiance (SH9 or
    CONVOLUTION, core/irradiance.py IRRADIANCE_METHODS): one decision per frame, where the
    shader would otherwise tell them apart per pixel by the texture's height and run both."""
    if method not in core_irr.IRRADIANCE_METHODS:
        raise ValueError(f"unknown irradiance method {method!r} (use SH9 or CONVOLUTION)")
    return ((f"PROBE_IRR_{method}", 1),)


def check_camera(cam) -> None:
    """ValueError (one line) for a camera the pipeline cannot render: a size outside 1 ..
    max_texture_size(), a non-finite matrix, or a singular view (a camera scaled to 0)."""
    w, h = int(cam.width), int(cam.height)
    limit = max_texture_size()
    if not (1 <= w <= limit and 1 <= h <= limit):
        raise ValueError(f"frame size {w} x {h} is outside 1 .. {limit} (this GPU's texture limit) per side")
    view, proj = np.asarray(cam.view, np.float64), np.asarray(cam.projection, np.float64)
    if not (np.isfinite(view).all() and np.isfinite(proj).all()):
        raise ValueError("the camera's view or projection matrix is not finite")
    a = view[:3, :3]
    axes = np.linalg.norm(a, axis=0)
    if not axes.min() > 1e-12 * max(axes.max(), 1e-300) or abs(np.linalg.det(a / axes)) < 1e-9:
        raise ValueError("the camera's view matrix is singular (a camera scaled to 0?)")
    if not cam.is_orthographic and abs(np.linalg.det(proj[[0, 1, 3]][:, :3])) < 1e-300:
        raise ValueError("the camera's projection has no field of view")


@dataclass
class FrameResult:
    """What one frame produced; arrays are (h, w, 4) float32, rows bottom-up."""

    hdr: np.ndarray | None
    display: np.ndarray | None
    stats: dict = field(default_factory=dict)
    camera: object = None  # the CameraData the frame was rendered with
    # core/irradiance.py ErrorEstimate of the frame's irradiance (None: no diffuse material):
    # call it for the estimate, which no frame computes (CPU only, safe outside a GPU context)
    irradiance_error: object = None
    # core/probe_lights.py LightsEstimate of the frame's probe: call it with (threshold, count)
    # for its lights, which no frame computes (CPU only, safe outside a GPU context)
    probe_lights: object = None


def max_texture_size() -> int:
    """The GPU's largest texture side (gpu.capabilities.max_texture_size_get; 16384 on
    llvmpipe): every render target is one texture of the frame's size."""
    import gpu

    return int(gpu.capabilities.max_texture_size_get())


_SHARED_PROBES = []
_SHARED_PIPELINES: dict = {}
_LIVE_PIPELINES: "weakref.WeakSet[Pipeline]" = weakref.WeakSet()  # viewport sessions' too


def shared_probe_cache() -> probe_gpu.ProbeCache:
    """One probe cache per process: GPU textures outlive a render() call (docs/platform.md), so a
    second render with the same probe and settings converts nothing."""
    if not _SHARED_PROBES:
        _SHARED_PROBES.append(probe_gpu.ProbeCache())
    return _SHARED_PROBES[0]


def shared_pipeline(name: str) -> "Pipeline":
    """A process-wide pipeline (the final renders use one). Its GPU objects are created and
    freed only inside render(), where a GPU context is active: an engine instance owning them
    would free them outside any context when Blender deletes it after the render, which
    crashes later renders."""
    if name not in _SHARED_PIPELINES:
        _SHARED_PIPELINES[name] = Pipeline()
    return _SHARED_PIPELINES[name]


def release_all() -> None:
    """Free every cached GPU object (pipelines, viewport sessions' included, probes, shaders,
    batches). ``hdribl_addon.unregister`` calls it, also at process exit (hdribl_addon's atexit
    handler), so no GPU object outlives Blender's GPU backend."""
    import gc

    for p in list(_LIVE_PIPELINES):
        p.release()
    for cache in _SHARED_PROBES:
        cache.clear()
    _SHARED_PIPELINES.clear()
    _SHARED_PROBES.clear()
    sl.release_caches()
    gc.collect()


class Pipeline:
    def __init__(self, probes: probe_gpu.ProbeCache | None = None, late_stats: bool = False):
        """``late_stats``: the post chain reads its statistics one frame late (the viewport,
        gpu/post.py)."""
        self.probes = probes if probes is not None else shared_probe_cache()
        self.display_texture = None
        self.late_stats = late_stats
        self.post = PostChain(late_stats=late_stats)
        self._meshes: dict[str, MeshBatches] = {}
        self._size = None
        self._hdr = self._depth = self._fb = None
        self._aa_targets: dict = {}  # name -> (size, texture, framebuffer), see _aa_target
        self._accum_key = None  # accumulation_key of the running jitter mean
        self._accum_count = 0  # jitter samples in that mean
        self.hdr_texture = None  # the frame's scene-linear HDR after the AA resolve
        self.background_filtered = False  # whether the last scene pass's background read the mip chain
        self._ubos: list = []  # ObjectBlock uniform buffers, one per instance, reused across frames
        self._material_ubos: dict = {}  # MaterialData -> its MaterialBlock buffer (_material_blocks)
        self.mesh_uploads = 0
        self.back_face_passes = 0  # back-face passes drawn (two-interface glass, _back_face_pass)
        # the texels of the last back-face pass that glass may read, (x0, y0, x1, y1) (_back_face_pass)
        self.back_rect = [0.0, 0.0, 0.0, 0.0]
        self.culling = True  # back-face culling of closed meshes seen from outside (core/culling.py)
        self.culled_draws = 0  # draws of the last scene pass that culled a side
        self.blended_draws = 0  # alpha-blended draw calls of the last scene pass (gpu/blend_pass.py)
        self.uploads_by_mesh: Counter = Counter()  # mesh key -> times its batches were built
        self.sync_timing = False  # True: finish each pass before its clock stops (bench per-pass times)
        # the scene pass lays the depth of its opaque draws first (_depth_prepass), so each mesh
        # shader runs once per pixel; False: shade every fragment that passes (bench A/B)
        self.depth_prepass = True
        self._arrays: dict = {}  # read-back arrays kept between frames (render(reuse_arrays=True))
        self.shadows = gpu_shadows.ShadowPass()  # the shadow atlas and the LightBlock
        self.frame_lights = gpu_shadows.FrameLights()  # the last frame's lights (gpu/shadows.py)
        self.ao = ao_gpu.AOPass()  # ambient occlusion's targets (issue 26)
        self.light_probes = lp_gpu.LightProbePass(lambda: Pipeline(probes=self.probes))  # issue 28
        self.ssr = ssr_gpu.SSRPass()  # screen-space reflections and refraction's copies (issue 28)
        _LIVE_PIPELINES.add(self)

    def release(self) -> None:
        """Drop every GPU object of this pipeline (release_all); the next frame rebuilds them
        (the adaptation state of its post chain starts again)."""
        self.display_texture = None
        self.post = PostChain(late_stats=self.late_stats)
        self._meshes.clear()
        self._size = None
        self._hdr = self._depth = self._fb = None
        self._aa_targets.clear()
        self._accum_key, self._accum_count = None, 0
        self.hdr_texture = None
        self._ubos.clear()
        self._material_ubos.clear()
        self._arrays.clear()
        self.shadows.release()
        self.frame_lights = gpu_shadows.FrameLights()
        self.ao.release()
        self.light_probes.release()
        self.ssr.release()
        self.probes.clear()

    # --- resources ------------------------------------------------------------------------
    def _array(self, name: str, w: int, h: int, reuse: bool):
        """The kept read-back array ``name`` (h, w, 4) float32 when ``reuse``, else None (a
        new one)."""
        if not reuse:
            self._arrays.pop(name, None)
            return None
        a = self._arrays.get(name)
        if a is None or a.shape != (h, w, 4):
            a = self._arrays[name] = np.empty((h, w, 4), np.float32)
        return a

    def _targets(self, w: int, h: int):
        import gpu

        if self._size != (w, h):
            self._hdr = gpu.types.GPUTexture((w, h), format="RGBA32F")
            self._depth = gpu.types.GPUTexture((w, h), format="DEPTH_COMPONENT32F")
            self._fb = gpu.types.GPUFrameBuffer(depth_slot=self._depth, color_slots=(self._hdr,))
            self._size = (w, h)
        return self._hdr, self._fb

    def _aa_target(self, name: str, w: int, h: int, depth: bool = False):
        """(texture, framebuffer) of the AA target ``name`` (RGBA32F, a depth buffer when
        ``depth``), rebuilt only when its size changes."""
        import gpu

        hit = self._aa_targets.get(name)
        if hit is None or hit[0] != (w, h):
            tex = gpu.types.GPUTexture((w, h), format="RGBA32F")
            # the depth texture is kept with the framebuffer: a GPUFrameBuffer holds no
            # reference to its attachments, and a freed depth buffer tests against garbage
            dep = gpu.types.GPUTexture((w, h), format="DEPTH_COMPONENT32F") if depth else None
            fb = (gpu.types.GPUFrameBuffer(depth_slot=dep, color_slots=(tex,)) if depth
                  else gpu.types.GPUFrameBuffer(color_slots=(tex,)))
            hit = self._aa_targets[name] = ((w, h), tex, fb, dep)
        return hit[1], hit[2]

    def _sync_meshes(self, frame: FrameData) -> None:
        """Batches for every mesh of the frame: kept while its version is the same, also
        under a new key (a final render's meshes are new evaluated copies, with new keys, and
        an unchanged one keeps its version: bridge/meshes.py mesh_arrays)."""
        by_version = {b.version: b for b in self._meshes.values()}
        for key, mesh in frame.meshes.items():
            hit = self._meshes.get(key)
            if hit is None or hit.version != mesh.version or hit.arrays is not mesh.positions:
                # a version is reused only with the very arrays it was made from: MeshData made
                # with a version of its own (tests, scripts) may repeat one
                old = by_version.get(mesh.version)
                if old is not None and old.arrays is mesh.positions:
                    self._meshes[key] = old
                    continue
                self._meshes[key] = MeshBatches(mesh)
                self.mesh_uploads += 1
                self.uploads_by_mesh[key] += 1
        for key in list(self._meshes):
            if key not in frame.meshes:
                del self._meshes[key]

    def _object_blocks(self, frame: FrameData) -> tuple[dict, list]:
        """(ObjectBlocks, instance groups): the instances that share a mesh and its materials
        in numbers are drawn instanced (gpu/instancing.py group_instances: their matrices in one
        texture each); every other drawable instance has an ObjectBlock (model and normal
        matrix), by id(instance). A degenerate one (normal_matrix None: scaled to 0 on an axis,
        or not finite) has none and is not drawn. One GPUUniformBuf per block, created when a
        frame has more than any before it and updated in place otherwise. Two-interface glass is
        never instanced (its back-face pass bounds each instance)."""
        import gpu

        def cull(mesh_key, models):
            batches = self._meshes.get(mesh_key)
            if batches is None or not self.culling:
                return [None] * len(models)
            return culling.cull_faces(batches.orientation, batches.bbox, models, frame.camera)

        singles, groups = instancing.group_instances(
            frame.instances, predicate=lambda m: not any(mats.two_interface_glass(x) for x in m), cull=cull)
        for group in groups:
            instancing.upload(group)
        out = {}
        for inst in singles:
            model = np.asarray(inst.matrix, dtype=np.float64)
            normal = normal_matrix(model)
            if normal is None:
                continue
            block = np.array(gl_matrix(model) + gl_matrix(normal), dtype=np.float32)
            i = len(out)
            if i < len(self._ubos):
                self._ubos[i].update(block)
            else:
                self._ubos.append(gpu.types.GPUUniformBuf(block))
            out[id(inst)] = self._ubos[i]
        return out, groups

    def _draw_list(self, frame: FrameData, blocks: dict, groups: list = ()) -> list:
        """(instance, batch, material, cull) of every draw of the scene pass, in order: each
        material range of each instance that has a mesh and an ObjectBlock, then of each
        instance group (gpu/instancing.py InstanceGroup: one draw for all, its culled face). A
        material whose node graph reads UVs, on a mesh without UV map, draws its plain values (a
        normal-mapped one without tangents, its plain normal). ``cull``: the face to cull
        (core/culling.py cull_face; None: both sides)."""
        draws = []
        for inst in list(frame.instances) + list(groups):
            batches = self._meshes.get(inst.mesh_key)
            grouped = isinstance(inst, instancing.InstanceGroup)
            if batches is not None and (grouped or id(inst) in blocks):
                if grouped:
                    cull = inst.cull
                else:
                    cull = (culling.cull_face(batches.orientation, batches.bbox, inst.matrix, frame.camera)
                            if self.culling else None)
                for slot, batch in batches.ranges:
                    mat = mats.material_of(inst, slot)
                    if mat.needs_uvs and not batches.has_uvs:
                        mat = mat.without_textures()
                    elif mat.has_normal_graph and mat.graph.tangent_map is not None \
                            and slot not in batches.tangent_slots:
                        mat = mat.without_textures(normal_only=True)
                    draws.append((inst, batch, mats.on_mesh(mat, batches.open_surface), cull))
        return draws

    @staticmethod
    def _image_textures(draws: list) -> dict:
        """The GPU texture of every image the draws sample, by TextureRef key: one per image,
        however many materials use it. ``gpu.texture.from_image`` returns Blender's own
        texture of the image (mipmapped, trilinear, repeat; cached by Blender and rebuilt when
        the image changes), holding scene-linear colour: sRGB 8-bit images decode in the
        sampler (SRGB8_A8), Non-Color ones are read as stored, float images are linear."""
        import gpu

        out = {}
        for _inst, _batch, mat, *_cull in draws:  # (instance, batch, material[, cull])
            for ref in mat.images():
                if ref.key not in out:
                    out[ref.key] = gpu.texture.from_image(ref.image)
        return out

    def _material_blocks(self, draws: list) -> dict:
        """The MaterialBlock uniform buffer of every drawn material that has one (material_block),
        by MaterialData: one per distinct material, kept across frames (at most 4096; the cache
        starts again past that, as the viewport makes a new material per edit)."""
        import gpu

        if len(self._material_ubos) > 4096:  # a scene's many graph materials each have a block
            self._material_ubos.clear()
        out = {}
        for _inst, _batch, mat, _cull in draws:
            if mat in out:
                continue
            ubo = self._material_ubos.get(mat)
            if ubo is None:
                block = mats.material_block(mat)
                if block is None:
                    continue
                ubo = self._material_ubos[mat] = gpu.types.GPUUniformBuf(block)
            out[mat] = ubo
        return out

    # --- passes ---------------------------------------------------------------------------
    def _scene_pass(self, frame: FrameData, draws: list, blocks: dict, probe_defines: tuple,
                    samplers: dict, fb, w: int, h: int, jitter=(0.0, 0.0)) -> None:
        """Every draw with depth, then the background from the probe where no mesh was drawn
        (the full-screen triangle on the far plane, depth-tested, so a pixel under a mesh is
        shaded once; each pixel holds what the background-first order gave), into ``fb``. ``blocks``: the
        instances' ObjectBlocks (:meth:`_object_blocks`); ``samplers``: the probe's textures by
        whether a shader reads the irradiance (GPUProbe.samplers); ``jitter``: the sub-pixel
        offset (dx, dy) of this pass, in pixels of ``w`` x ``h`` (core/antialias.py). A frame
        with screen-space rays and a material that reads them (gpu/ssr.py SSRPass.plan) draws
        its opaque draws here, then gpu/ssr.py phases the glass and the reflections."""
        import gpu

        # what the shaders read, prepared on the CPU first (matrices as numpy (4, 4): bind_inputs
        # sends them column-major)
        lights = self.frame_lights
        ao_defines, ao_samplers = self.ao.inputs(w)
        specs = [instancing.variant(self.light_probes.spec(mats.mesh_spec(mat, probe_defines, lights.defines, ao_defines),
                                                           inst, mat), inst) for inst, _batch, mat, _cull in draws]
        cam = frame.camera
        dx, dy = float(jitter[0]), float(jitter[1])
        vp = core_aa.jitter_matrix(dx, dy, w, h) @ cam.projection @ cam.view
        if cam.is_orthographic:  # parallel rays: pass the view direction, w = 0
            cam_pos = list(-cam.view[2, :3] / np.linalg.norm(cam.view[2, :3])) + [0.0]
        else:
            cam_pos = list(cam.position) + [1.0]
        basis = np.zeros((4, 4))
        basis[:3, :3] = core_aa.jitter_ray_basis(cam.ray_basis(), dx, dy, w, h)
        face = probe_gpu.padded_face_size(samplers[False]["env"])  # the cube's face size
        bg_spec = bg_pass.background_spec(bg_pass.background_defines(probe_defines, basis, w, h, face))
        # whether this pass's background read the mip chain (stats['aa']['background_filtered'])
        self.background_filtered = mats.reads_footprint(bg_spec.defines)
        background = {"ray_basis": basis, "bg_alpha": 0.0 if frame.transparent_background else 1.0}
        bg = sl.shader(bg_spec)  # compiled once per process
        back = self._back_face_pass(draws, blocks, vp, cam_pos, w, h)
        common = {"viewproj": vp, "cam_pos": cam_pos, "back_rect": self.back_rect,
                  "ao_depth": [float(x) for x in -np.asarray(cam.view, np.float64)[2]]}  # world -> view depth
        inputs = (blocks, samplers, back, self._image_textures(draws), self._material_blocks(draws), ao_samplers, common)
        plan = self.ssr.plan(frame, draws)  # screen-space rays (gpu/ssr.py): None draws as before
        opaque = list(range(len(draws))) if plan is None else plan.opaque
        blended = {i for i, d in enumerate(draws) if d[2].alpha_blend}  # drawn last (gpu/blend_pass.py)
        with fb.bind():  # no colour clear: the meshes and the background write every pixel
            fb.clear(depth=1.0)
            gpu.state.viewport_set(0, 0, w, h)
            self.culled_draws = 0
            self._draw_meshes([(draws[i], specs[i]) for i in opaque if i not in blended], inputs, vp)
        bg_textures = {name: samplers[False][name] for _slot, _typ, name in bg_spec.samplers}
        sl.draw_fullscreen(bg, fb, w, h, lambda s: sl.bind_inputs(s, bg_textures, background),
                           depth_test="LESS_EQUAL")
        if plan is not None:  # glass reading the opaque scene, then the reflections (gpu/ssr.py)
            ssr_gpu.phases(self, frame, plan, draws, inputs, probe_defines, ao_defines, fb, vp, w, h)
        # the alpha-blended draws last, back to front over everything (gpu/blend_pass.py)
        bboxes = {k: bt.bbox for k, bt in self._meshes.items()}
        self.blended_draws = blend_pass.draw_blended(
            fb, w, h, [(draws[i], specs[i], None) for i in sorted(blended)],
            lambda item, cull: self._draw_one(item[0], item[1], inputs, cull), bboxes, cam.view)

    def _draw_meshes(self, pairs: list, inputs: tuple, vp, prepass: bool = True, depth_write: bool = True,
                     ssr=None, count: bool = True) -> None:
        """Into the bound scene framebuffer: the depth pre-pass of ``pairs`` ((draw, spec)), then
        each shaded with its variant; ``ssr``: (SSRBlock, its textures) of SSR variants;
        ``count``: the draws count in culled_draws (not a second draw of the same objects)."""
        import gpu

        gpu.state.depth_test_set("LESS_EQUAL")
        gpu.state.depth_mask_set(True)
        if self.depth_prepass and prepass:
            self._depth_prepass([d for d, _spec in pairs], inputs[0], vp)
        gpu.state.depth_mask_set(depth_write)
        for draw, spec in pairs:
            self.culled_draws += count and draw[3] is not None
            self._draw_one(draw, spec, inputs, draw[3], ssr)
        gpu.state.face_culling_set("NONE")
        gpu.state.depth_test_set("NONE")
        gpu.state.depth_mask_set(False)

    def _draw_one(self, draw: tuple, spec, inputs: tuple, cull, ssr=None) -> None:
        """One draw ((instance, batch, material, cull)) with its variant ``spec`` and the face
        ``cull`` culled (None: both sides), into the bound framebuffer with the current depth and
        blend state."""
        import gpu

        blocks, samplers, back, images, material_ubos, ao_samplers, common = inputs
        inst, batch, mat, _cull = draw
        lights = self.frame_lights
        sh = sl.shader(spec)  # compiled once per process
        gpu.state.face_culling_set(cull or "NONE")
        sh.bind()
        own = {**instancing.bind_object(sh, inst, blocks), **self.light_probes.bind(sh, spec, inst)}
        ubos = {name for _slot, _typ, name in spec.uniform_bufs}
        if "mblock" in ubos:
            sh.uniform_block("mblock", material_ubos[mat])
        if "lblock" in ubos:
            sh.uniform_block("lblock", lights.block)
        if "sblock" in ubos:
            sh.uniform_block("sblock", ssr[0])
        # the variant's samplers, then exactly the push constants it declares (and reads)
        sl.bind_inputs(sh, {**mats.draw_samplers(mat, spec, samplers, back, images, lights.samplers, ao_samplers,
                                                 ssr[1] if ssr else None), **own},
                       mats.push_values(mat, spec, common))
        instancing.draw(batch, sh, inst)

    @staticmethod
    def _depth_prepass(draws: list, blocks: dict, vp) -> None:
        """The depth of every opaque draw first (gpu/depth_prepass.py)."""
        depth_prepass.depth_prepass(draws, blocks, vp)

    @property
    def ao_passes(self) -> int:
        """AO passes run (a progressive view that stands still runs one; gpu/ao.py AOPass)."""
        return self.ao.passes

    def _back_face_pass(self, draws: list, blocks: dict, vp, cam_pos, w: int, h: int) -> dict:
        """The two-interface glass's back faces (gpu/glass_pass.py back_face_pass)."""
        return glass_pass.back_face_pass(self, draws, blocks, vp, cam_pos, w, h)

    def _lights_pass(self, frame: FrameData, probe, draws: list, blocks: dict) -> "gpu_shadows.FrameLights":
        """The frame's directional lights: the probe's extracted ones (GPUProbe.direct, turned
        into the world as the cube is, core/shadows.py probe_direct_lights), then the Sun lamps
        (frame.lights); a shadow map for each that casts one (gpu/shadows.py ShadowPass),
        fitted to the boxes of the drawn instances within the camera's view. Nothing is drawn for a frame without a
        receiving material (no shader would read it)."""
        lights = core_shadows.probe_direct_lights(probe.direct, frame.probe.rotation) + tuple(frame.lights)
        if not lights or not any(mat.brdf in mats.RECEIVES_LIGHTS for _i, _b, mat, _c in draws):
            return gpu_shadows.FrameLights()
        boxes = instancing.instance_boxes(self._meshes, draws)
        return self.shadows.prepare(lights, frame.shadows, draws, blocks, boxes,
                                    core_shadows.view_corners(frame.camera, boxes))

    # --- frame ----------------------------------------------------------------------------
    def _scene_aa(self, frame, draws, blocks, probe_defines, samplers, w: int, h: int, progressive: bool,
                  probe_token=None):
        """The scene pass with the frame's anti-aliasing (gpu/scene_aa.py scene_aa)."""
        return scene_aa.scene_aa(self, frame, draws, blocks, probe_defines, samplers, w, h, progressive, probe_token)

    def render(self, frame: FrameData, read_hdr: bool = True, read_display: bool = True,
               progressive: bool = False, history_only: bool = False, reuse_arrays: bool = False) -> FrameResult:
        """Render one frame: the passes below, in this order, each timed by one PassClock
        (stats['pass_ms']; the post chain's own passes are in stats['post']). ``progressive``
        (the viewport): JITTER adds one sample per call while the view stands still
        (:meth:`_scene_aa`; stats['aa']['converged'] says when all are in). ``history_only``:
        a warm-up frame of the deterministic afterimage (``frame.afterimage``): the scene, then
        only what the post chain keeps for later frames; no display, no read-back.
        ``reuse_arrays``: read back into arrays this pipeline keeps (the result's arrays are
        valid until its next frame) instead of new ones: a large new array is fresh memory the
        kernel must zero and map page by page (4K RGBA32F, 133 MB: 36 ms against 20 ms reused)."""
        clock = PassClock(self.sync_timing)
        self.post.sync_timing = self.sync_timing
        w, h = int(frame.camera.width), int(frame.camera.height)
        check_camera(frame.camera)
        with clock("meshes"):  # upload the meshes that changed, the instances' matrices; the draws
            self._sync_meshes(frame)
            blocks, groups = self._object_blocks(frame)
            draws = self._draw_list(frame, blocks, groups)
        needs_irradiance = any(mat.brdf in mats.NEEDS_IRRADIANCE for _inst, _batch, mat, _cull in draws)
        rough = [r for _inst, _batch, mat, _cull in draws for r in mats.glossy_roughness(mat)]
        needs_glossy = bool(rough)
        aa = frame.aa.normalised()
        with clock("probe"):  # the radiance cube; irradiance / GGX levels only if a visible BRDF reads them
            probe = self.probes.get(frame.probe)
            if needs_irradiance:
                probe.ensure_irradiance(frame.probe.irradiance)
            if needs_glossy:
                probe.ensure_glossy(rough)
            defines = probe.defines
            if needs_irradiance:  # only the method built is compiled (probe_irradiance.glsl)
                defines += irradiance_defines(probe.irradiance_method)
            if aa.probe_filtering:  # footprint-filtered lookups read the mip chain
                probe.ensure_mips()
                defines += probe_gpu.footprint_defines(core_footprint.lod_bias(aa.mode, aa.samples))
            fp = aa.probe_filtering
            samplers = {False: probe.samplers(False, fp), True: probe.samplers(True, fp) if needs_irradiance else None,
                        "glossy": probe.glossy_samplers() if needs_glossy else None}
            self.light_probes.prepare(frame, probe)  # sphere probes (gpu/light_probes.py)
        with clock("shadows"):  # the directional lights (probe's and Sun lamps) and their shadow maps
            self.frame_lights = self._lights_pass(frame, probe, draws, blocks)
        with clock("ao", lambda: self.ao.framebuffer if self.ao.in_use else None):  # GTAO of the probe's light, when frame.ao asks (gpu/ao.py)
            self.ao.frame_pass(frame, draws, blocks, w, clock,
                               accumulation_key(frame, frame.aa.normalised()) if progressive else None)
        with clock("scene", lambda: hdr_fb):  # background, then meshes with depth, anti-aliased -> HDR (RGBA32F)
            hdr, hdr_fb, aa_stats = self._scene_aa(frame, draws, blocks, defines, samplers, w, h, progressive,
                                           id(probe))
            self.hdr_texture = hdr
            aa_stats["probe_filtering"] = aa.probe_filtering
            aa_stats["background_filtered"] = self.background_filtered
        with clock("post"):  # exposure, bloom, vignette, tone mapping -> display (gpu/post.py)
            display, post_stats = self.post.run(hdr, frame.post, frame.dt, frame.track_stops, frame.afterimage,
                                                history_only)
            if history_only:
                return FrameResult(hdr=None, display=None, stats={"pass_ms": clock.ms, "post": post_stats.as_dict()},
                                   camera=frame.camera)
            self.display_texture = display
        with clock("readback"):  # only the images asked for
            hdr_np = sl.read_framebuffer(hdr_fb, w, h, self._array("hdr", w, h, reuse_arrays)) if read_hdr else None
            disp_np = (sl.read_framebuffer(self.post.framebuffer, w, h, self._array("display", w, h, reuse_arrays))
                       if read_display else None)
        stats = {"pass_ms": clock.ms, "exposure": post_stats.exposure, "probe": probe.info,
                 "lights": [(li.source, li.name, li.direction, li.color, li.angle) for li in self.frame_lights.lights],
                 "shadow_maps": len(self.frame_lights.frames),
                 "read_back": [name for name, a in (("hdr", hdr_np), ("display", disp_np)) if a is not None],
                 "post": post_stats.as_dict(), "aa": aa_stats, "light_probes": self.light_probes.stats,
                 # the scene pass's draw calls; instanced: of those, the instance groups' (one
                 # call per material range for all their instances, gpu/instancing.py)
                 "draws": {"calls": len(draws), "instanced": sum(isinstance(d[0], instancing.InstanceGroup) for d in draws),
                           "instances": len(frame.instances)}}
        return FrameResult(hdr=hdr_np, display=disp_np, stats=stats, camera=frame.camera,
                           irradiance_error=probe.irradiance_error if needs_irradiance else None,
                           probe_lights=probe.lights)
