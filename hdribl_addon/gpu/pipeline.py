"""The frame pipeline: FrameData in, scene-linear HDR and display-referred images out.

Never imports bpy. One :class:`Pipeline` per engine instance (final render or viewport) keeps
its GPU resources between frames: probe cubes (:class:`ProbeCache`), mesh batches (rebuilt only
when a mesh's version changes), render targets (rebuilt only when the size changes).

Frame graph of one frame:
    scene pass   background from the cube, then meshes with depth      -> HDR (RGBA32F)
    post chain   exposure / bloom / vignette / tone mapping (gpu/post)  -> display (RGBA32F)
"""
from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.scene_data import FrameData, MaterialData, MeshData
from . import probe_gpu
from . import shader_lib as sl
from .post import PostChain

BACKGROUND = sl.ShaderSpec(
    name="hdribl_background",
    sources=probe_gpu.PROBE_SOURCES + ("background_frag.glsl",),
    samplers=probe_gpu.PROBE_SAMPLERS,
    push=(("MAT4", "ray_basis"), ("FLOAT", "bg_alpha")),
)

OBJECT_BLOCK = "struct ObjectBlock {\n  mat4 model;\n  mat4 normal_matrix;\n};\n"


# BRDFs whose shader calls probe_irradiance(n) (shaders/brdf.glsl): the probe builds its
# irradiance only when one of them is visible.
NEEDS_IRRADIANCE = ("DIFFUSE", "PORCELAIN")


def mesh_spec(material: MaterialData, probe_defines: tuple = ()) -> sl.ShaderSpec:
    """Shader variant for one BRDF: only the code a material needs is compiled (the diffuse
    BRDFs add the probe's irradiance, see NEEDS_IRRADIANCE)."""
    irr = material.brdf in NEEDS_IRRADIANCE
    return sl.ShaderSpec(
        name="hdribl_mesh",
        sources=probe_gpu.PROBE_SOURCES + (probe_gpu.IRRADIANCE_SOURCES if irr else ())
        + ("brdf.glsl", "mesh_frag.glsl"),
        vertex=("mesh_vert.glsl",),
        vertex_in=((0, "VEC3", "pos"), (1, "VEC3", "nor")),
        varyings=(("VEC3", "world_pos"), ("VEC3", "world_nor")),
        samplers=probe_gpu.PROBE_SAMPLERS + (probe_gpu.IRRADIANCE_SAMPLERS if irr else ()),
        push=(("MAT4", "viewproj"), ("VEC4", "cam_pos"), ("VEC4", "color"), ("VEC4", "params")),
        defines=((f"BRDF_{material.brdf}", 1),) + tuple(probe_defines),
        typedef=OBJECT_BLOCK,
        uniform_bufs=((0, "ObjectBlock", "obj"),),
    )


def normal_matrix(model: np.ndarray) -> np.ndarray | None:
    """4 x 4 with the inverse transpose of ``model``'s 3 x 3, or None when the instance is
    degenerate: a non-finite matrix, or one that flattens the mesh (an axis scaled to 0, so
    |det| of the column-normalised 3 x 3 below 1e-9; such a mesh covers no area and is not
    drawn)."""
    m = np.asarray(model, dtype=np.float64)
    if not np.isfinite(m).all():
        return None
    a = m[:3, :3]
    axes = np.linalg.norm(a, axis=0)
    if not axes.min() > 1e-12 * max(axes.max(), 1e-300) or abs(np.linalg.det(a / axes)) < 1e-9:
        return None
    normal = np.eye(4)
    normal[:3, :3] = np.linalg.inv(a).T
    return normal if np.isfinite(normal).all() else None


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


def _gl_matrix(m: np.ndarray) -> list[float]:
    """Row-major numpy (4, 4) -> column-major flat list, as GLSL reads a mat4."""
    return [float(x) for x in np.asarray(m, dtype=np.float64).T.ravel()]


@dataclass
class FrameResult:
    """What one frame produced; arrays are (h, w, 4) float32, rows bottom-up."""

    hdr: np.ndarray | None
    display: np.ndarray | None
    stats: dict = field(default_factory=dict)
    camera: object = None  # the CameraData the frame was rendered with


class _MeshBatches:
    """GPU batches of one mesh, one per material range."""

    def __init__(self, mesh: MeshData):
        import gpu

        fmt = gpu.types.GPUVertFormat()
        fmt.attr_add(id="pos", comp_type="F32", len=3, fetch_mode="FLOAT")
        fmt.attr_add(id="nor", comp_type="F32", len=3, fetch_mode="FLOAT")
        self.version = mesh.version
        self.ranges = []
        for slot, first, count in mesh.ranges:
            if count <= 0:
                continue
            vbo = gpu.types.GPUVertBuf(fmt, count)
            vbo.attr_fill("pos", np.ascontiguousarray(mesh.positions[first:first + count], np.float32))
            vbo.attr_fill("nor", np.ascontiguousarray(mesh.normals[first:first + count], np.float32))
            self.ranges.append((slot, gpu.types.GPUBatch(type="TRIS", buf=vbo)))


def max_texture_size() -> int:
    """The GPU's largest texture side (gpu.capabilities.max_texture_size_get; 16384 on
    llvmpipe): every render target is one texture of the frame's size."""
    import gpu

    return int(gpu.capabilities.max_texture_size_get())


_SHARED_PROBES = []
_SHARED_PIPELINES: dict = {}
_LIVE_PIPELINES: "weakref.WeakSet[Pipeline]" = weakref.WeakSet()  # viewport sessions' too


def shared_probe_cache() -> probe_gpu.ProbeCache:
    """One probe cache per process: GPU textures outlive a render() call (PLATFORM.md), so a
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
    def __init__(self, probes: probe_gpu.ProbeCache | None = None):
        self.probes = probes if probes is not None else shared_probe_cache()
        self.display_texture = None
        self.post = PostChain()
        self._meshes: dict[str, _MeshBatches] = {}
        self._size = None
        self._hdr = self._depth = self._fb = None
        self.mesh_uploads = 0
        _LIVE_PIPELINES.add(self)

    def release(self) -> None:
        """Drop every GPU object of this pipeline (release_all); the next frame rebuilds them
        (the adaptation state of its post chain starts again)."""
        self.display_texture = None
        self.post = PostChain()
        self._meshes.clear()
        self._size = None
        self._hdr = self._depth = self._fb = None
        self.probes.clear()

    # --- resources ------------------------------------------------------------------------
    def _targets(self, w: int, h: int):
        import gpu

        if self._size != (w, h):
            self._hdr = gpu.types.GPUTexture((w, h), format="RGBA32F")
            self._depth = gpu.types.GPUTexture((w, h), format="DEPTH_COMPONENT32F")
            self._fb = gpu.types.GPUFrameBuffer(depth_slot=self._depth, color_slots=(self._hdr,))
            self._size = (w, h)
        return self._hdr, self._fb

    def _sync_meshes(self, frame: FrameData) -> None:
        for key, mesh in frame.meshes.items():
            hit = self._meshes.get(key)
            if hit is None or hit.version != mesh.version:
                self._meshes[key] = _MeshBatches(mesh)
                self.mesh_uploads += 1
        for key in list(self._meshes):
            if key not in frame.meshes:
                del self._meshes[key]

    # --- passes ---------------------------------------------------------------------------
    def _scene_pass(self, frame: FrameData, probe, fb, w: int, h: int) -> None:
        import gpu

        cam = frame.camera
        viewproj = cam.projection @ cam.view
        bg = sl.shader(replace(BACKGROUND, defines=BACKGROUND.defines + probe.defines))
        basis = np.zeros((4, 4))
        basis[:3, :3] = cam.ray_basis()

        def bind_bg(s):
            probe.bind(s)
            s.uniform_float("ray_basis", _gl_matrix(basis))
            s.uniform_float("bg_alpha", 0.0 if frame.transparent_background else 1.0)

        with fb.bind():
            fb.clear(depth=1.0)  # no colour clear: the background pass writes every pixel
        sl.draw_fullscreen(bg, fb, w, h, bind_bg)
        if not frame.instances:
            return
        if cam.is_orthographic:  # parallel rays: pass the view direction, w = 0
            cam_pos = list(-cam.view[2, :3] / np.linalg.norm(cam.view[2, :3])) + [0.0]
        else:
            cam_pos = list(cam.position) + [1.0]
        vp = _gl_matrix(viewproj)
        with fb.bind():
            gpu.state.viewport_set(0, 0, w, h)
            gpu.state.depth_test_set("LESS_EQUAL")
            gpu.state.depth_mask_set(True)
            gpu.state.face_culling_set("NONE")
            for inst in frame.instances:
                batches = self._meshes.get(inst.mesh_key)
                if batches is None:
                    continue
                model = np.asarray(inst.matrix, dtype=np.float64)
                normal = normal_matrix(model)
                if normal is None:
                    continue  # scaled to 0 on an axis (or non-finite): nothing to draw
                block = np.array(_gl_matrix(model) + _gl_matrix(normal), dtype=np.float32)
                ubo = gpu.types.GPUUniformBuf(block)
                for slot, batch in batches.ranges:
                    mat = inst.materials[slot] if slot < len(inst.materials) else MaterialData()
                    sh = sl.shader(mesh_spec(mat, probe.defines))
                    sh.bind()
                    probe.bind(sh)
                    sh.uniform_block("obj", ubo)
                    sl.set_float(sh, "viewproj", vp)
                    sl.set_float(sh, "cam_pos", cam_pos)
                    sl.set_float(sh, "color", list(mat.color) + [1.0])
                    sl.set_float(sh, "params", [float(mat.ior), float(bool(mat.use_exact_fresnel)), 0.0, 0.0])
                    batch.draw(sh)
            gpu.state.depth_test_set("NONE")
            gpu.state.depth_mask_set(False)

    # --- frame ----------------------------------------------------------------------------
    def render(self, frame: FrameData, read_hdr: bool = True, read_display: bool = True) -> FrameResult:
        """Render one frame; reads back only the images asked for."""
        times = {}
        t = time.perf_counter()
        w, h = int(frame.camera.width), int(frame.camera.height)
        check_camera(frame.camera)
        probe = self.probes.get(frame.probe)
        if any(m.brdf in NEEDS_IRRADIANCE for inst in frame.instances for m in inst.materials):
            probe.ensure_irradiance(frame.probe.irradiance)
        times["probe"] = (time.perf_counter() - t) * 1e3
        t = time.perf_counter()
        self._sync_meshes(frame)
        hdr, fb = self._targets(w, h)
        self._scene_pass(frame, probe, fb, w, h)
        times["scene"] = (time.perf_counter() - t) * 1e3
        t = time.perf_counter()
        display, post_stats = self.post.run(hdr, frame.post, frame.dt)
        self.display_texture = display
        times["post"] = (time.perf_counter() - t) * 1e3
        t = time.perf_counter()
        hdr_np = sl.read_texture(hdr) if read_hdr else None
        disp_np = sl.read_texture(display) if read_display else None
        times["readback"] = (time.perf_counter() - t) * 1e3
        stats = {"pass_ms": times, "exposure": post_stats.exposure, "probe": probe.info,
                 "post": post_stats.as_dict()}
        return FrameResult(hdr=hdr_np, display=disp_np, stats=stats, camera=frame.camera)
