"""Probe cube maps on the GPU.

:class:`GPUProbe` holds the cube built from one :class:`ProbeImage` for one
:class:`ProbeRequest`; shaders read it through ``probe_radiance(d)`` (shaders/probe_sample.glsl)
after :meth:`GPUProbe.bind`. :class:`ProbeCache` keeps built probes per request so a second
frame with the same probe converts nothing.
"""
from __future__ import annotations

import time

import numpy as np

from ..core import probe_io
from ..core.scene_data import ProbeRequest
from . import shader_lib as sl

CUBE_FROM_LATLONG = sl.ShaderSpec(
    name="hdribl_cube_from_latlong",
    sources=("cube_common.glsl", "probe_sample.glsl", "cube_from_latlong_frag.glsl"),
    samplers=((0, "FLOAT_2D", "src"), (1, "FLOAT_2D", "env")),
    push=(("INT", "face_size"), ("FLOAT", "rotation")),
)

# What a shader that calls probe_radiance() must declare (merge into its ShaderSpec).
PROBE_SAMPLERS = ((0, "FLOAT_2D", "env"),)
PROBE_SOURCES = ("cube_common.glsl", "probe_sample.glsl")


class GPUProbe:
    """A probe's cube map (and, later, its irradiance and prefiltered levels)."""

    def __init__(self, image: probe_io.ProbeImage, request: ProbeRequest):
        import gpu

        t0 = time.perf_counter()
        self.request = request
        self.image = image
        n = int(request.cube_size)
        h, w = image.pixels.shape[:2]
        rgba = np.concatenate([image.pixels, np.ones((h, w, 1), np.float32)], -1)
        buf, keep = sl.float_buffer(rgba)
        src = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buf)
        del keep
        # the cube: a 6-face atlas n x 6n (face f = rows f n .. (f + 1) n - 1)
        self.cube = gpu.types.GPUTexture((n, 6 * n), format="RGBA32F")
        fb = gpu.types.GPUFrameBuffer(color_slots=(self.cube,))
        sh = sl.shader(CUBE_FROM_LATLONG)

        def bind(s):
            s.uniform_sampler("src", src)
            s.uniform_int("face_size", n)
            s.uniform_float("rotation", float(request.rotation))

        sl.draw_fullscreen(sh, fb, n, 6 * n, bind)
        self.build_ms = (time.perf_counter() - t0) * 1e3

    def bind(self, sh) -> None:
        """Bind the probe's textures to a shader built with PROBE_SAMPLERS."""
        sh.uniform_sampler("env", self.cube)

    @property
    def info(self) -> dict:
        """Facts for the UI and statistics."""
        w, h = self.image.source_size
        return {
            "path": self.image.path,
            "layout": self.image.layout,
            "resolution": (w, h),
            "storage": self.request.storage,
            "cube_size": self.request.cube_size,
            "sanitized_texels": self.image.sanitized,
            "build_ms": self.build_ms,
            "warnings": list(self.image.warnings),
        }


class ProbeCache:
    """Built probes by request; ``conversions`` counts the cubes actually built."""

    def __init__(self, capacity: int = 4):
        self.capacity = capacity
        self._items: dict[ProbeRequest, GPUProbe] = {}
        self.conversions = 0

    def get(self, request: ProbeRequest) -> GPUProbe:
        hit = self._items.pop(request, None)
        if hit is None:
            image = probe_io.load_probe(request.path)
            hit = GPUProbe(image, request)
            self.conversions += 1
        self._items[request] = hit  # most recently used last
        while len(self._items) > self.capacity:
            self._items.pop(next(iter(self._items)))
        return hit
