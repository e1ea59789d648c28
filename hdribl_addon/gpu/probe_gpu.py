"""Probe cube maps and diffuse irradiance on the GPU.

:class:`GPUProbe` holds what one :class:`ProbeRequest` needs on the GPU:

* ``cube``: the radiance cube, a 6-face atlas n x 6n (face f = rows f n .. (f + 1) n - 1) in
  the request's storage (core/rgbe.py: RGBE8 in RGBA8, RGBE16 in RGBA16, FP16, FP32), built by
  one full-screen pass from the uploaded latitude-longitude image. Shaders read it through
  ``probe_radiance(d)`` (shaders/probe/probe_sample.glsl), which decodes before filtering; a shader
  using it merges ``PROBE_SOURCES``, ``PROBE_SAMPLERS`` and ``probe_defines(storage)`` (or
  ``probe.defines``) into its ShaderSpec and binds ``probe.samplers()`` (shader_lib.bind_inputs).
* ``irr`` (built only by :meth:`GPUProbe.ensure_irradiance`, i.e. when a visible material is
  diffuse): the report's convolution cube (m x 6m atlas, the default) or SH9 (9 x 1 texels),
  read through ``probe_irradiance(n)`` (shaders/probe/probe_irradiance.glsl): merge
  ``IRRADIANCE_SOURCES`` after ``PROBE_SOURCES`` and ``IRRADIANCE_SAMPLERS``. Both methods
  share one shader (the texture's height tells them apart), so no define is needed.
* ``pref`` (built only by :meth:`GPUProbe.ensure_glossy`, i.e. when a visible material reads
  the GGX split sum): the prefiltered levels' atlas (core/ggx.py), built on the GPU
  (shaders/probe/ggx_prefilter_frag.glsl) or the CPU and cached on disk level by level.
* ``mips`` (built only by :meth:`GPUProbe.ensure_mips`, i.e. when probe filtering is on): levels
  1 .. L of the radiance cube's mip chain in one atlas in the cube's storage
  (core/footprint.py), read by ``probe_radiance`` when a shader is built with
  ``footprint_defines(bias)`` and ``FOOTPRINT_SAMPLERS`` (shaders/probe/probe_sample.glsl).

:class:`ProbeCache` keeps built probes per request (memory); the CPU side (decode, layout
conversion, SH9, convolution) is also cached on disk by core/probe_store.py, keyed by the
file's content hash and the settings.
"""
from __future__ import annotations

import time

import numpy as np

from ..core import footprint, ggx
from ..core import irradiance as core_irr
from ..core import probe_io, probe_lights, probe_store, rgbe
from ..core.scene_data import ProbeRequest
from . import shader_lib as sl


def padded_rows(k: int) -> int:
    """First row of GGX level k >= 1 in the padded levels (``pref`` as the shaders read it:
    shaders/probe/cube_common.glsl "Padded atlases")."""
    return sum(6 * (n + 2) for n in ggx.LEVEL_SIZES[1:k])


# What a shader that calls probe_radiance() must declare (merge into its ShaderSpec), plus
# probe_defines(storage) in its defines.
PROBE_SAMPLERS = ((0, "FLOAT_2D", "env"),)
PROBE_SOURCES = ("cube_common.glsl", "rgbe.glsl", "probe_sample.glsl")
# ... and what one that calls probe_irradiance(n) adds (sources go after PROBE_SOURCES).
IRRADIANCE_SAMPLERS = ((1, "FLOAT_2D", "irr"),)
IRRADIANCE_SOURCES = ("probe_irradiance.glsl",)
# ... and what one that reads the GGX split sum adds (brdf.glsl GLOSSY): the prefiltered
# levels (core/ggx.py prefilter_atlas) and the DFG table; slots after the irradiance's.
GLOSSY_SAMPLERS = ((2, "FLOAT_2D", "pref"), (3, "FLOAT_2D", "dfg"))
# the level layout, as GLSL constants (ggx.glsl ggx_level_face: face sizes, first rows)
GLOSSY_DEFINES = (("GGX_LEVELS", len(ggx.ROUGHNESS_LEVELS)),
                  ("GGX_SIZES", "int[{0}]({1})".format(len(ggx.LEVEL_SIZES) - 1, ", ".join(str(n) for n in ggx.LEVEL_SIZES[1:]))),
                  ("GGX_ROWS", "int[{0}]({1})".format(len(ggx.LEVEL_SIZES) - 1, ", ".join(str(padded_rows(k)) for k in range(1, len(ggx.LEVEL_SIZES))))),
                  ("GGX_ROUGHNESS", "float[{0}]({1})".format(len(ggx.ROUGHNESS_LEVELS), ", ".join(repr(float(r)) for r in ggx.ROUGHNESS_LEVELS))))
# ... and what one with footprint-filtered lookups adds (probe_sample.glsl PROBE_FOOTPRINT): the
# mip chain. Slot 15, the last of the 16 units GL 4.5 guarantees, so it never meets the slots
# that the material samplers take in order after the probe's (gpu/materials.py mesh_spec).
FOOTPRINT_SAMPLERS = ((15, "FLOAT_2D", "env_mip"),)


def footprint_defines(bias: float) -> tuple:
    """ShaderSpec defines of footprint-filtered probe_radiance with level bias ``bias``
    (core/footprint.py lod_bias)."""
    return (("PROBE_FOOTPRINT", repr(float(bias))),)


def probe_mips_spec(storage: str, store: bool) -> sl.ShaderSpec:
    """A pass of the mip chain build (shaders/probe/probe_mips_frag.glsl): MIP_DOWN decodes ``storage``
    (the cube; FP32 for the float levels), MIP_STORE encodes it."""
    return sl.ShaderSpec(
        name="hdribl_probe_mips",
        sources=("cube_common.glsl", "rgbe.glsl", "probe_mips_frag.glsl"),
        samplers=((0, "FLOAT_2D", "src"),),
        push=(("IVEC2", "mip_origin"),) if store else (("INT", "level_size"),),
        defines=probe_defines(storage) + ((("MIP_STORE", 1),) if store else ()),
    )


_DFG: list = []  # the DFG table's texture, one per process (it does not depend on the probe)

_STORAGE_DEFINES = {
    "RGBE8": (("PROBE_RGBE8", 1),),
    "RGBE16": (("PROBE_RGBE16", 1),),
    "FP16": (("PROBE_FP16", 1),),
    "FP32": (),
}


def probe_defines(storage: str) -> tuple:
    """ShaderSpec defines that select the cube's storage decoder in shaders/probe/rgbe.glsl."""
    try:
        return _STORAGE_DEFINES[storage]
    except KeyError:
        raise ValueError(f"unknown probe storage {storage!r} (use one of {', '.join(rgbe.STORAGES)})") from None


def cube_from_latlong_spec(storage: str) -> sl.ShaderSpec:
    return sl.ShaderSpec(
        name="hdribl_cube_from_latlong",
        sources=("cube_common.glsl", "rgbe.glsl", "cube_from_latlong_frag.glsl"),
        samplers=((0, "FLOAT_2D", "src"),),
        push=(("INT", "face_size"), ("FLOAT", "rotation")),
        defines=probe_defines(storage),
    )


CUBE_FROM_LATLONG = cube_from_latlong_spec("FP32")


# The GPU prefilter (shaders/probe/ggx_prefilter_frag.glsl)
PREFILTER = sl.ShaderSpec(
    name="hdribl_ggx_prefilter",
    sources=("cube_common.glsl", "ggx_prefilter_frag.glsl"),
    samplers=((0, "FLOAT_2D", "chain"), (1, "FLOAT_2D", "table")),
    push=(("INT", "face_size"), ("INT", "level_row"), ("INT", "sample_count"), ("INT", "chain_levels"),
          ("FLOAT", "rotation")),
)
PREFILTER_METHODS = ("GPU", "CPU")  # GPUProbe.ensure_glossy: where the levels are built


def cube_pad_spec(unpad: bool = False) -> sl.ShaderSpec:
    """The copy into (or, ``unpad``, out of) the padded atlas layout (shaders/probe/cube_pad_frag.glsl)."""
    return sl.ShaderSpec(
        name="hdribl_cube_pad",
        sources=("cube_common.glsl", "cube_pad_frag.glsl"),
        samplers=((0, "FLOAT_2D", "src"),),
        push=(("INT", "face_size"), ("INT", "src_row"), ("INT", "dst_row")),
        defines=(("CUBE_UNPAD", 1),) if unpad else (),
    )


def padded_face_size(tex) -> int:
    """The face size n of a padded one-atlas texture (the cube ``env``: (n + 2) x 6 (n + 2))."""
    return int(tex.width) - 2


def pad_atlases(src, levels, fmt: str = "RGBA32F", unpad: bool = False):
    """A new texture (format ``fmt``, as ``src``'s: texels are copied as stored) holding the
    6-face atlases ``levels`` of ``src`` padded (cube_common.glsl "Padded atlases") or, with
    ``unpad``, the padded ones of ``src`` without their border. ``levels``: (face size n, first
    row in src, first row in the new texture) of each atlas; the new texture is as wide as the
    widest atlas and as high as its last one's end."""
    import gpu

    e = 0 if unpad else 2
    width = max(n + e for n, _src_row, _dst_row in levels)
    height = max(dst_row + 6 * (n + e) for n, _src_row, dst_row in levels)
    out = gpu.types.GPUTexture((width, height), format=fmt)
    fb = gpu.types.GPUFrameBuffer(color_slots=(out,))
    sh = sl.shader(cube_pad_spec(unpad))
    for n, src_row, dst_row in levels:
        sl.draw_fullscreen(sh, fb, n + e, 6 * (n + e),
                           lambda s, n=n, a=src_row, b=dst_row: (s.uniform_sampler("src", src), s.uniform_int("face_size", n),
                                                                 s.uniform_int("src_row", a), s.uniform_int("dst_row", b)),
                           y=dst_row)
    return out


def _upload_rgba32f(rgb: np.ndarray):
    """A float32 RGBA texture of an (h, w, 3) array (rows in memory order); an (h, w, 4) one
    keeps its fourth channel, else alpha is 1."""
    import gpu

    h, w = rgb.shape[:2]
    rgba = np.empty((h, w, 4), np.float32)
    rgba[..., :rgb.shape[2]] = rgb
    if rgb.shape[2] == 3:
        rgba[..., 3] = 1.0
    buf, keep = sl.float_buffer(rgba)
    tex = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buf)
    del keep
    return tex


class GPUProbe:
    """A probe's radiance cube and (on demand) its diffuse irradiance.

    ``env_of``: the lighting probe of a request with lights (ProbeCache.get): ``image`` is the
    residual (core/probe_lights.py), from which the irradiance and the GGX levels are built,
    while the radiance cube (and its mip chain) is ``env_of``'s, the original probe's: the
    background, mirrors and glass see the probe with its sun. ``direct``: the lights taken
    out (core/probe_lights.py ProbeLight, probe frame), () for none."""

    def __init__(self, image: probe_io.ProbeImage, request: ProbeRequest, env_of: "GPUProbe | None" = None,
                 direct: tuple = ()):
        import gpu

        t0 = time.perf_counter()
        self.request = request
        self.image = image
        self.storage = request.storage
        self.defines = probe_defines(request.storage)
        self.direct = tuple(direct)
        self._env_of = env_of
        self._init_state(env_of.image if env_of is not None else image, request)
        if env_of is not None:  # the original probe's cube (and its lights' report): nothing to convert
            self.env, self._cube, self.lights = env_of.env, None, env_of.lights
            self.build_ms = (time.perf_counter() - t0) * 1e3
            return
        n = int(request.cube_size)
        src = _upload_rgba32f(image.pixels)
        self._cube = gpu.types.GPUTexture((n, 6 * n), format=rgbe.GPU_FORMAT[request.storage])
        fb = gpu.types.GPUFrameBuffer(color_slots=(self._cube,))
        sh = sl.shader(cube_from_latlong_spec(request.storage))

        def bind(s):
            s.uniform_sampler("src", src)
            s.uniform_int("face_size", n)
            s.uniform_float("rotation", float(request.rotation))

        sl.draw_fullscreen(sh, fb, n, 6 * n, bind)
        # what the lookups read: the cube padded (cube_common.glsl "Padded atlases"); the
        # unpadded one is dropped and made again only when asked for (the `cube` property)
        self.env = pad_atlases(self._cube, ((n, 0, 0),), rgbe.GPU_FORMAT[request.storage])
        self._cube = None
        self.build_ms = (time.perf_counter() - t0) * 1e3

    def _init_state(self, original: probe_io.ProbeImage, request: ProbeRequest) -> None:
        self.irr = None
        self.irradiance_method = None
        self.irradiance_data = None
        self.irradiance_ms = 0.0
        # core/irradiance.py ErrorEstimate of the irradiance in use: call it for the estimate
        # (computed once, on demand; info shows it once it exists)
        self.irradiance_error = None
        self._irr_by_method: dict = {}
        self.pref = None  # GGX prefiltered levels (ensure_glossy), built only when asked for
        self.pref_padded = None  # ... and padded, as ggx.glsl reads them
        self._pref_atlas = None  # their fp64 atlas (core/ggx.py prefilter_atlas)
        self._pref_chain = None
        self.glossy_levels: set = set()
        self.glossy_ms = 0.0
        self.glossy_built = 0  # prefiltered levels built (ensure_glossy) ...
        self.glossy_cached = 0  # ... and read from the disk cache
        self.mips = None  # the mip chain's atlas (ensure_mips), built only when asked for
        self.mips_ms = 0.0
        # core/probe_lights.py LightsEstimate: call it with (threshold, count) for the probe's
        # lights (computed on demand, CPU only; info shows the last one asked for)
        self.lights = probe_lights.LightsEstimate(original.pixels, request.rotation)

    @property
    def cube(self):
        """The radiance cube unpadded (n x 6n, the probe's storage): the mip chain's source and
        what tests read; made from the padded ``env`` the first time it is asked for."""
        if self._cube is None:
            n = int(self.request.cube_size)
            self._cube = pad_atlases(self.env, ((n, 0, 0),), rgbe.GPU_FORMAT[self.storage], unpad=True)
        return self._cube

    # --- mip chain ------------------------------------------------------------------------
    def ensure_mips(self):
        """Build (once) levels 1 .. L of the radiance cube's mip chain (core/footprint.py
        mip_chain) on the GPU: each level from the one above it into a float texture
        (MIP_DOWN; the cube decoded first), then stored into the atlas in the cube's storage
        (MIP_STORE). Cheap when already built."""
        import gpu

        if self.mips is None and self._env_of is not None:  # the original cube's chain
            self.mips = self._env_of.ensure_mips()
        if self.mips is None:
            t0 = time.perf_counter()
            n = int(self.request.cube_size)
            offsets, (w, h) = footprint.mip_layout(n)
            atlas = gpu.types.GPUTexture((w, h), format=rgbe.GPU_FORMAT[self.storage])
            atlas_fb = gpu.types.GPUFrameBuffer(color_slots=(atlas,))
            kept = self._cube is not None  # the unpadded cube: made for this build only
            src, storage = self.cube, self.storage
            for (x, y), m in zip(offsets, footprint.level_sizes(n)[1:]):
                level = gpu.types.GPUTexture((m, 6 * m), format="RGBA32F")
                fb = gpu.types.GPUFrameBuffer(color_slots=(level,))
                sl.draw_fullscreen(sl.shader(probe_mips_spec(storage, False)), fb, m, 6 * m,
                                   lambda s, src=src, m=m: (s.uniform_sampler("src", src), s.uniform_int("level_size", m)))
                sl.draw_fullscreen(sl.shader(probe_mips_spec(self.storage, True)), atlas_fb, m, 6 * m,
                                   lambda s, level=level, o=(x, y): (s.uniform_sampler("src", level),
                                                                     s.uniform_int("mip_origin", o)), x=x, y=y)
                src, storage = level, "FP32"
            self.mips = atlas
            if not kept:
                self._cube = None
            self.mips_ms = (time.perf_counter() - t0) * 1e3
        return self.mips

    # --- irradiance -----------------------------------------------------------------------
    def ensure_irradiance(self, method: str | None = None):
        """Build (once per method) the diffuse irradiance that ``probe_irradiance(n)`` reads
        and make it the one :meth:`bind` binds. ``method``: 'CONVOLUTION' (the report's
        cosine-convolved cube, computed on the CPU in fp64, then uploaded) or 'SH9'; None =
        the request's (ProbeRequest.irradiance, CONVOLUTION unless set). Cheap when already built."""
        method = method or self.request.irradiance
        if method not in core_irr.IRRADIANCE_METHODS:
            raise ValueError(f"unknown irradiance method {method!r} (use SH9 or CONVOLUTION)")
        hit = self._irr_by_method.get(method)
        if hit is None:
            t0 = time.perf_counter()
            rotation = float(self.request.rotation)
            data = probe_store.irradiance(self.image, method, rotation)
            if method == "SH9":
                tex = _upload_rgba32f(np.asarray(data["coeffs"], np.float32).reshape(1, 9, 3))
            else:
                cube = np.asarray(data["cube"], np.float32)  # (6, m, m, 3)
                m = cube.shape[1]
                tex = pad_atlases(_upload_rgba32f(cube.reshape(6 * m, m, 3)), ((m, 0, 0),))  # padded
            estimate = core_irr.ErrorEstimate(self.image.pixels, method, data, rotation)
            hit = self._irr_by_method[method] = (tex, data, (time.perf_counter() - t0) * 1e3, estimate)
        self.irr, self.irradiance_data, self.irradiance_ms, self.irradiance_error = hit
        self.irradiance_method = method
        return self.irr

    # --- glossy ---------------------------------------------------------------------------
    def ensure_glossy(self, roughness=(), method: str = "GPU"):
        """Build the GGX prefiltered radiance levels that these roughnesses read (core/ggx.py
        levels_for: the two around each), once per level, and the DFG table (once per
        process); cheap when already built. Each level comes from the disk cache
        (core/probe_store.py load_prefiltered, keyed with the probe's own key) or is built
        by ``method``: 'GPU' (shaders/probe/ggx_prefilter_frag.glsl, one pass per level) or 'CPU'
        (core/ggx.py prefilter_levels, fp64 accumulation), rotated like the cube, and then
        written to the disk cache. ``glossy_built`` / ``glossy_cached`` count the levels
        built and read from disk."""
        if method not in PREFILTER_METHODS:
            raise ValueError(f"unknown prefilter method {method!r} (use GPU or CPU)")
        need = set(ggx.levels_for(roughness)) - self.glossy_levels
        if need or self.pref is None:
            t0 = time.perf_counter()
            rotation = float(self.request.rotation)
            levels = {}
            for k in sorted(need):
                hit = probe_store.load_prefiltered(self.image, rotation, k, method)
                if hit is not None:
                    levels[k] = hit
            self.glossy_cached += len(levels)
            todo = sorted(need - set(levels))
            if todo and self._pref_chain is None:
                self._pref_chain = ggx.latlong_chain(self.image.pixels)
            if todo and method == "CPU":
                built = ggx.prefilter_levels(self.image.pixels, rotation, todo, chain=self._pref_chain)
                levels.update(built)
                for k in todo:
                    probe_store.store_prefiltered(self.image, rotation, k, method, built[k])
            self._pref_atlas = ggx.prefilter_atlas(levels, self._pref_atlas)
            self.pref = _upload_rgba32f(self._pref_atlas.astype(np.float32))
            if todo and method == "GPU":
                self._prefilter_gpu(todo)
            # what the lookups read: every level padded (cube_common.glsl "Padded atlases")
            self.pref_padded = pad_atlases(self.pref, [(ggx.LEVEL_SIZES[k], ggx.atlas_rows(k), padded_rows(k))
                                                       for k in range(1, len(ggx.LEVEL_SIZES))])
            self.glossy_built += len(todo)
            self.glossy_levels |= need
            self.glossy_ms += (time.perf_counter() - t0) * 1e3
        if not _DFG:
            table = ggx.dfg_table()
            _DFG.append(_upload_rgba32f(np.concatenate([table, np.zeros(table.shape[:2] + (1,))], -1)
                                        .astype(np.float32)))
        return self.pref

    def _prefilter_gpu(self, levels) -> None:
        """Draw the prefiltered ``levels`` into their rows of ``self.pref`` (one full-screen
        pass each, the viewport on the level's rows), read them back into the CPU atlas
        (which the next upload starts from) and write them to the disk cache."""
        import gpu

        chain, chain_rows = ggx.chain_atlas(self._pref_chain)
        chain_tex = _upload_rgba32f(chain)
        fb = gpu.types.GPUFrameBuffer(color_slots=(self.pref,))
        sh = sl.shader(PREFILTER)
        tables = []  # the tables stay alive until the passes are read back
        for k in levels:
            n, row = ggx.LEVEL_SIZES[k], ggx.atlas_rows(k)
            rows = ggx.prefilter_samples(ggx.ROUGHNESS_LEVELS[k], self._pref_chain[0].shape[:2])
            table = np.zeros((3, max(len(rows), len(chain_rows)), 4), np.float32)
            table[0, :len(rows)], table[1, :len(rows), 0] = rows[:, :4], rows[:, 4]
            table[2, :len(chain_rows), :3] = [(r, lv.shape[0], lv.shape[1]) for r, lv in zip(chain_rows, self._pref_chain)]
            tables.append(_upload_rgba32f(table))
            with fb.bind():
                gpu.state.viewport_set(0, row, n, 6 * n)
                gpu.state.depth_test_set("NONE")
                gpu.state.blend_set("NONE")
                sh.bind()
                sh.uniform_sampler("chain", chain_tex)
                sh.uniform_sampler("table", tables[-1])
                # push constants after the samplers (shader_lib._check_bindable)
                for name, value in (("face_size", n), ("level_row", row), ("sample_count", len(rows)),
                                    ("chain_levels", len(chain_rows))):
                    sh.uniform_int(name, value)
                sh.uniform_float("rotation", float(self.request.rotation))
                sl.fullscreen_batch(sh).draw(sh)
        atlas = sl.read_texture(self.pref)[..., :3]
        for k in levels:
            n, row = ggx.LEVEL_SIZES[k], ggx.atlas_rows(k)
            level = np.ascontiguousarray(atlas[row:row + 6 * n, :n].reshape(6, n, n, 3))
            self._pref_atlas[row:row + 6 * n, :n] = level.reshape(6 * n, n, 3)
            probe_store.store_prefiltered(self.image, float(self.request.rotation), k, "GPU", level)

    # --- shaders --------------------------------------------------------------------------
    def glossy_samplers(self) -> dict:
        """The textures of GLOSSY_SAMPLERS (after :meth:`ensure_glossy`)."""
        if self.pref is None or not _DFG:
            raise RuntimeError("probe glossy levels not built: call ensure_glossy() first")
        return {"pref": self.pref_padded, "dfg": _DFG[0]}

    def samplers(self, irradiance: bool = False, footprint: bool = False) -> dict:
        """The textures of a shader built with PROBE_SAMPLERS, by sampler name, and with
        ``irradiance`` (a shader that also has IRRADIANCE_SAMPLERS: its caller built the spec,
        so it knows) the irradiance that :meth:`ensure_irradiance` built. Only samplers a
        shader declares are ever bound: GPUShader.uniform_sampler does not check the name and
        binds slot -1 for a missing one, which can crash Blender. ``footprint``: a shader with
        FOOTPRINT_SAMPLERS, which also gets the mip chain (after :meth:`ensure_mips`)."""
        out = {"env": self.env}
        if footprint:
            if self.mips is None:
                raise RuntimeError("probe mip chain not built: call ensure_mips() first")
            out["env_mip"] = self.mips
        if not irradiance:
            return out
        if self.irr is None:
            raise RuntimeError("probe irradiance not built: call ensure_irradiance() first")
        return {**out, "irr": self.irr}

    @property
    def memory_bytes(self) -> int:
        n = int(self.request.cube_size)
        irr = 0
        for tex, _data, _ms, _estimate in self._irr_by_method.values():
            irr += tex.width * tex.height * 16
        for tex in (self.pref, self.pref_padded):
            if tex is not None:
                irr += tex.width * tex.height * 16
        bpt = rgbe.BYTES_PER_TEXEL[self.storage]
        if self.mips is not None:
            irr += self.mips.width * self.mips.height * bpt
        if self._cube is not None:  # the unpadded cube, once asked for (mip chain, tests)
            irr += rgbe.cube_bytes(n, self.storage)
        return self.env.width * self.env.height * bpt + irr

    @property
    def info(self) -> dict:
        """Facts for the UI and statistics (see core/probe_io.py ProbeImage.stats)."""
        w, h = self.image.source_size
        st = self.image.stats
        out = {
            "path": self.image.path,
            "layout": self.image.layout,
            "resolution": (w, h),
            "latlong_resolution": (self.image.pixels.shape[1], self.image.pixels.shape[0]),
            "storage": self.storage,
            "cube_size": self.request.cube_size,
            "memory_bytes": self.memory_bytes,
            "peak": st.get("peak", 0.0),
            "dynamic_range_stops": st.get("dynamic_range_stops", 0.0),
            "fp16_clamped_energy": st.get("fp16_clamped_energy", 0.0),
            "clamped_energy": st.get("fp16_clamped_energy", 0.0) if self.storage == "FP16" else 0.0,
            "sanitized_texels": self.image.sanitized,
            "build_ms": self.build_ms,
            "mips_ms": self.mips_ms,
            "warnings": list(self.image.warnings),
            "irradiance": None,
            "lights": self.lights.last,  # None until someone asked for them
        }
        out["glossy"] = None
        if self.pref is not None:
            out["glossy"] = {"levels": sorted(self.glossy_levels), "build_ms": self.glossy_ms,
                             "built": self.glossy_built, "cached": self.glossy_cached}
        if self.irradiance_data is not None:
            out["irradiance"] = {
                "method": self.irradiance_method,
                "build_ms": self.irradiance_ms,
                "error": self.irradiance_error.value,  # None until someone asked for it
            }
        return out


def evaluate(probe: GPUProbe, dirs: np.ndarray, irradiance: bool = False, naive_filter: bool = False,
             lod: float | None = None, footprint: str | None = None, bias: float = 0.0) -> np.ndarray:
    """``probe_radiance(d)`` (or ``probe_irradiance(d)``) on the GPU at directions (..., 3):
    the shaders' own answer, for tests and the benchmark. Returns (..., 3) float32.

    ``naive_filter`` (RGBE storages only; never used by the engine): probe_radiance built with
    PROBE_RGBE_NAIVE_FILTER, which lets the hardware filter blend the *encoded* texels and
    decodes the blend (shaders/probe/probe_sample.glsl); valid only away from face edges.

    ``lod``: probe_radiance_lod(d, lod), the trilinear lookup of the mip chain at that level.
    ``footprint`` (``dirs`` an (h, w, 3) grid, one direction per pixel, rows in gl_FragCoord.y
    order, so dFdx / dFdy see its neighbours as a scene pass sees a pixel's): 'RADIANCE' =
    probe_radiance with PROBE_FOOTPRINT at level bias ``bias``, 'LOD' = probe_footprint_lod(d)
    (unclamped, without bias) in every channel."""
    import gpu

    if naive_filter and (irradiance or probe.storage not in rgbe.MANTISSA_BITS):
        raise ValueError("naive_filter needs an RGBE probe and probe_radiance (irradiance=False)")

    d = np.asarray(dirs, np.float32)
    flat = d.reshape(-1, 3)
    w = min(len(flat), 1024)
    h = -(-len(flat) // w)
    if footprint is not None:
        if footprint not in ("RADIANCE", "LOD") or d.ndim != 3:
            raise ValueError("footprint needs 'RADIANCE' or 'LOD' and an (h, w, 3) grid of directions")
        h, w = d.shape[:2]
    filtered = lod is not None or footprint is not None
    if filtered:
        probe.ensure_mips()
    pad = np.zeros((h * w, 3), np.float32)
    pad[:len(flat)] = flat
    src = _upload_rgba32f(pad.reshape(h, w, 3))
    out = gpu.types.GPUTexture((w, h), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(out,))
    defines = probe.defines + ((("EVAL_IRRADIANCE", 1),) if irradiance else ())
    defines += (("PROBE_RGBE_NAIVE_FILTER", 1),) if naive_filter else ()
    if filtered:
        defines += footprint_defines(bias) + ((("EVAL_LOD", 1),) if lod is not None else ()) \
            + ((("EVAL_FOOTPRINT_LOD", 1),) if footprint == "LOD" else ())
    spec = sl.ShaderSpec(
        name="hdribl_probe_eval",
        sources=PROBE_SOURCES + (IRRADIANCE_SOURCES if irradiance else ()) + ("probe_eval_frag.glsl",),
        samplers=PROBE_SAMPLERS + (IRRADIANCE_SAMPLERS if irradiance else ()) + ((2, "FLOAT_2D", "dirs"),)
        + (FOOTPRINT_SAMPLERS if filtered else ()),
        defines=defines,
        # eval_scale is used, so sampler binds cannot hit a sampler (shader_lib._check_bindable)
        push=(("FLOAT", "eval_scale"),) + ((("FLOAT", "eval_lod"),) if lod is not None else ()),
    )
    if irradiance and probe.irr is None:
        probe.ensure_irradiance()
    sh = sl.shader(spec)

    def bind(s):
        sl.bind_inputs(s, probe.samplers(irradiance, filtered))
        s.uniform_sampler("dirs", src)
        s.uniform_float("eval_scale", 1.0)  # after the samplers (shader_lib._check_bindable)
        if lod is not None:
            s.uniform_float("eval_lod", float(lod))

    sl.draw_fullscreen(sh, fb, w, h, bind)
    res = sl.read_texture(out)  # rows bottom-up = row index order of gl_FragCoord.y
    return res.reshape(-1, 4)[:len(flat), :3].reshape(d.shape)


from .probe_cache import ProbeCache  # noqa: E402,F401  (it builds GPUProbes; pipeline.py and the tests name it here)
