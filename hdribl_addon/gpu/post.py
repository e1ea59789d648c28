"""The HDR post chain: HDR texture in, display-referred texture out, plus frame statistics."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..core.post_settings import PostSettings
from . import shader_lib as sl


def _tonemap_spec(tonemap: str) -> sl.ShaderSpec:
    return sl.ShaderSpec(
        name="hdribl_tonemap",
        sources=("post_tonemap_frag.glsl",),
        samplers=((0, "FLOAT_2D", "hdr"),),
        push=(("FLOAT", "exposure"),),
        defines=((f"TONEMAP_{tonemap}", 1),),
    )


@dataclass
class PostStats:
    exposure: float = 1.0  # linear multiplier applied
    pass_ms: dict = field(default_factory=dict)


class PostChain:
    """Owns the post targets (rebuilt only when the size changes)."""

    def __init__(self):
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

    def run(self, hdr_tex, settings: PostSettings, dt: float = 0.0):
        """Expose and tone-map ``hdr_tex``; returns (display texture, PostStats)."""
        w, h = hdr_tex.width, hdr_tex.height
        out, fb = self._targets(w, h)
        exposure = 2.0 ** float(settings.exposure)
        sh = sl.shader(_tonemap_spec(settings.tonemap))

        def bind(s):
            s.uniform_sampler("hdr", hdr_tex)
            s.uniform_float("exposure", exposure)

        sl.draw_fullscreen(sh, fb, w, h, bind)
        return out, PostStats(exposure=exposure)
