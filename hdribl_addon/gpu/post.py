"""The HDR post chain: HDR texture in, display-referred texture out, plus frame statistics.

Frame graph (gpu/post_graph.py), passes culled by what the display needs:
    luminance   GPU reduction -> Lmin, Lmax, Lw (4 floats read back)  [AUTO, or bloom in AUTO]
    histogram   GPU log2-luminance histogram (512 floats read back)   [AUTO and use_percentiles]
    exposure    CPU: key (eq. 3), target (eq. 4), adaptation (eq. 5-6) [always, trivial]
    bloom_*     prefilter (bright-pass + Karis) -> blur/down per level  [use_bloom]
    bloom_energy  reads the smallest level (a few hundred texels)         [use_bloom]
    final       sanitize + bloom + exposure + vignette + tone curve      [always]
MANUAL mode runs no reduction: the bloom threshold then uses the Lw that AUTO would map to
the same exposure with alpha = key_base (Lw_ref = key_base / exposure).

One PostChain per engine instance (final render, viewport): it owns the adaptation state and
the targets, rebuilt only when the frame size (or the bloom level count) changes.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..core import bloom as core_bloom
from ..core import exposure as core_exposure
from ..core.luminance import LumStats
from ..core.post_settings import STOPS_LIMIT, PostSettings, clamped
from ..core import luminance as core_luminance
from . import post_reduce
from . import shader_lib as sl
from .post_bloom import BloomChain
from .post_graph import FrameGraph, Pass
from .post_histogram import Histogram

MAX_BLOOM_LEVELS = 6


def final_spec(tonemap: str, bloom_levels: int, vignette: bool) -> sl.ShaderSpec:
    samplers = [(0, "FLOAT_2D", "hdr")]
    defines = [(f"TONEMAP_{tonemap}", 1)]
    push = [("FLOAT", "exposure")]
    if bloom_levels > 0:
        samplers.append((1, "FLOAT_2D", "bloom"))
        defines.append(("USE_BLOOM", 1))
        push.append(("FLOAT", "bloom_scale"))
    if vignette:
        defines.append(("USE_VIGNETTE", 1))
        push.append(("VEC4", "vignette"))
    return sl.ShaderSpec(
        name="hdribl_tonemap",
        sources=("post_common.glsl", "post_tonemap_frag.glsl"),
        samplers=tuple(samplers),
        push=tuple(push),
        defines=tuple(defines),
    )


@dataclass
class PostStats:
    exposure: float = 1.0  # linear multiplier applied (incl. compensation)
    pass_ms: dict = field(default_factory=dict)
    exposure_stops: float = 0.0  # log2(exposure)
    target_stops: float | None = None  # eq. (4) target of this frame, before adaptation (AUTO)
    alpha: float | None = None  # key of eq. (3) (AUTO)
    lmin: float | None = None  # Lmin used by eq. (3): low percentile, or the frame's min
    lmax: float | None = None  # Lmax used by eq. (3): high percentile, or the frame's max
    frame_lmin: float | None = None  # smallest positive luminance of the frame (reduction)
    frame_lmax: float | None = None  # largest luminance of the frame (reduction)
    lw: float | None = None  # log-average luminance
    valid_fraction: float | None = None  # pixels with finite luminance
    bloom_energy: float | None = None  # mean scene-linear luminance added by the bloom
    adapting: bool = False  # exposure still moving (viewport: keep redrawing)
    passes: list = field(default_factory=list)  # passes that ran, in order
    notes: list = field(default_factory=list)  # settings that were NaN and replaced (clamped())
    reduction: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


class PostChain:
    """Owns the post targets and the adaptation state of one view."""

    def __init__(self, reduction: str = post_reduce.DEFAULT):
        self.reduction = post_reduce.Reduction(reduction)
        self.bloom = BloomChain()
        self.histogram = Histogram()
        self.adaptation = core_exposure.Adaptation()
        self.sync_timing = False  # True: finish each pass before timing it (bench)
        self._size = None
        self._out = None
        self._fb = None

    def _targets(self, w: int, h: int):
        import gpu

        if self._size != (w, h):
            self._out = gpu.types.GPUTexture((w, h), format="RGBA32F")
            self._fb = gpu.types.GPUFrameBuffer(color_slots=(self._out,))
            self._size = (w, h)
        return self._out, self._fb

    def reset(self) -> None:
        """Forget the adaptation history (next frame starts at its target)."""
        self.adaptation = core_exposure.Adaptation()

    # --- the graph ------------------------------------------------------------------------
    def _graph(self, s: PostSettings, dt: float, stats: PostStats) -> FrameGraph:
        auto = s.exposure_mode == "AUTO"
        nlev = min(max(int(s.bloom_levels), 1), MAX_BLOOM_LEVELS) if s.use_bloom else 0
        taps = max(3, int(s.bloom_taps) | 1)
        passes = []

        def luminance(res):
            hdr = res["hdr"]
            res["lum"] = self.reduction.run(hdr)

        passes.append(Pass("luminance", ("hdr",), ("lum",), luminance))
        robust = auto and bool(s.use_percentiles)

        def histogram(res):
            res["hist"] = self.histogram.run(res["hdr"])

        passes.append(Pass("histogram", ("hdr",), ("hist",), histogram))

        def exposure(res):
            if auto:
                st: LumStats = res["lum"]
                stats.frame_lmin, stats.frame_lmax = st.lmin, st.lmax
                if robust:
                    st = core_luminance.robust_stats(st, res["hist"], s.percentile_low, s.percentile_high)
                alpha, target = core_exposure.target_exposure(st, s.key_base, s.exposure_min, s.exposure_max)
                if s.use_adaptation:
                    stops = self.adaptation.step(target, dt, s.adapt_speed_up, s.adapt_speed_down, s.adapt_delay)
                    stats.adapting = self.adaptation.adapting(s.adapt_delay)
                else:
                    stops = self.adaptation.reset(target)
                stops += float(s.exposure)
                stats.alpha, stats.target_stops = alpha, target
                stats.lmin, stats.lmax, stats.lw = st.lmin, st.lmax, st.log_avg
                stats.valid_fraction = st.valid / max(st.valid + st.invalid, 1)
                res["lw_ref"] = st.log_avg
            else:
                self.adaptation = core_exposure.Adaptation()
                stops = float(s.exposure)
            # automatic + compensation can reach 2 x STOPS_LIMIT: clamp the sum (NaN -> 0)
            stops = min(max(stops, -STOPS_LIMIT), STOPS_LIMIT) if stops == stops else 0.0
            stats.exposure_stops = stops
            stats.exposure = res["exposure"] = 2.0 ** stops
            if not auto:
                res["lw_ref"] = s.key_base / res["exposure"]

        exposure_reads = (("lum", "hist") if robust else ("lum",)) if auto else ()
        passes.append(Pass("exposure", exposure_reads, ("exposure", "lw_ref"), exposure))

        if nlev:
            def prefilter(res):
                w, h = res["hdr"].width, res["hdr"].height
                self.bloom.targets(w, h, nlev)
                t = max(float(s.bloom_threshold), 0.0) * res["lw_ref"]
                self.bloom.prefilter(res["hdr"], t, max(float(s.bloom_softness), 0.0) * t, res["exposure"])
                res["bloom_L1"] = self.bloom.levels[0]["tex"]

            passes.append(Pass("bloom_prefilter", ("hdr", "exposure", "lw_ref"), ("bloom_L1",), prefilter,
                               lambda: self.bloom.levels[0]["fb"]))
            for k in range(nlev):
                def blur(res, k=k):
                    self.bloom.blur_level(k, taps)
                    res[f"bloom_B{k + 1}"] = self.bloom.levels[k]["tex"]

                passes.append(Pass(f"bloom_blur{k + 1}", (f"bloom_L{k + 1}",), (f"bloom_B{k + 1}",), blur,
                                   lambda k=k: self.bloom.levels[k]["fb"]))
                if k + 1 < nlev:
                    def down(res, k=k):
                        self.bloom.down(k)
                        res[f"bloom_L{k + 2}"] = self.bloom.levels[k + 1]["tex"]

                    passes.append(Pass(f"bloom_down{k + 2}", (f"bloom_B{k + 1}",), (f"bloom_L{k + 2}",), down,
                                       lambda k=k: self.bloom.levels[k + 1]["fb"]))

            wts = core_bloom.level_weights(nlev, s.bloom_falloff)
            for k in range(nlev - 2, -1, -1):
                def up(res, k=k):
                    self.bloom.up(k, wts[k], wts[-1] if k + 2 == nlev else 1.0)
                    res[f"bloom_U{k + 1}"] = self.bloom.levels[k]["tmp"]

                coarse = f"bloom_B{k + 2}" if k + 2 == nlev else f"bloom_U{k + 2}"
                passes.append(Pass(f"bloom_up{k + 1}", (f"bloom_B{k + 1}", coarse), (f"bloom_U{k + 1}",), up,
                                   lambda k=k: self.bloom.levels[k]["tmp_fb"]))
            if nlev == 1:
                def single(res):
                    res["bloom_U1"] = self.bloom.levels[0]["tex"]

                passes.append(Pass("bloom_up1", ("bloom_B1",), ("bloom_U1",), single))

            def energy(res):
                stats.bloom_energy = self.bloom.energy(None) * float(s.bloom_intensity)
                res["bloom_energy"] = stats.bloom_energy

            passes.append(Pass("bloom_energy", (f"bloom_B{nlev}",), ("bloom_energy",), energy))

        def final(res):
            hdr = res["hdr"]
            w, h = hdr.width, hdr.height
            out, fb = self._targets(w, h)
            sh = sl.shader(final_spec(s.tonemap, nlev, bool(s.use_vignette)))
            scale = float(s.bloom_intensity)  # level weights are folded into U_1

            def bind(sh):
                sh.uniform_sampler("hdr", hdr)
                sh.uniform_float("exposure", float(res["exposure"]))
                if nlev:
                    sh.uniform_sampler("bloom", res["bloom_U1"])
                    sh.uniform_float("bloom_scale", scale)
                if s.use_vignette:
                    sl.set_float(sh, "vignette", [float(s.vignette_strength), float(s.vignette_radius),
                                                  float(s.vignette_softness), w / h])

            sl.draw_fullscreen(sh, fb, w, h, bind)
            res["display"] = out

        reads = ("hdr", "exposure") + (("bloom_U1",) if nlev else ())
        passes.append(Pass("final", reads, ("display",), final, lambda: self._fb))
        return FrameGraph(passes)

    def outputs(self, s: PostSettings) -> tuple[str, ...]:
        return ("display", "bloom_energy") if s.use_bloom else ("display",)

    def run(self, hdr_tex, settings: PostSettings, dt: float = 0.0):
        """Expose, bloom, vignette and tone-map ``hdr_tex`` (RGBA32F, scene-linear).

        ``dt``: seconds since this view's previous frame (0 = first frame / still render:
        the exposure jumps to its target). Returns (display texture RGBA32F, PostStats).
        """
        settings, notes = clamped(settings)  # core/post_settings.py RANGES: no overflow, no NaN
        stats = PostStats(reduction=self.reduction.variant, notes=notes)
        graph = self._graph(settings, float(dt) if math.isfinite(dt) else 0.0, stats)
        res = {"hdr": hdr_tex}
        outputs = self.outputs(settings)
        stats.passes = [p.name for p in graph.needed(outputs)]
        stats.pass_ms = graph.execute(res, outputs, sync=self.sync_timing)
        return res["display"], stats
