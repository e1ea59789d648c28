"""The in-memory probe cache: the GPUProbes of the last few ProbeRequests (gpu/probe_gpu.py),
rebuilt when a probe file's content changes, with the derived probes of a request: with lights
(the residual), with the World's Strength (scaled), of the World's colour (uniform). Never
imports bpy."""
from __future__ import annotations

import numpy as np

from ..core import probe_io, probe_lights, probe_store
from ..core.scene_data import ProbeRequest
from .probe_gpu import _DFG, GPUProbe


class ProbeCache:
    """Built probes by request and file content; ``conversions`` counts the cubes actually built on the GPU,
    ``decodes`` the probe files actually decoded (not found in the disk cache either)."""

    def __init__(self, capacity: int = 4):
        self.capacity = capacity
        self._items: dict[ProbeRequest, GPUProbe] = {}
        self.conversions = 0
        self.decodes = 0

    def put(self, request: ProbeRequest, probe: GPUProbe) -> None:
        """Keep ``probe`` (built by the caller) as the one ``request`` gets."""
        self._items.pop(request, None)
        self._items[request] = probe

    def get(self, request: ProbeRequest) -> GPUProbe:
        """The built probe of ``request``, rebuilt when the file's content changed since it was
        built (keyed on the request and the content hash, core/probe_store.py content_hash)."""
        hit = self._items.pop(request, None)
        if request.color is not None:  # a uniform probe (the World's colour): no file to watch
            if hit is None:
                hit = GPUProbe(probe_io.uniform_probe(request.color), request)
                self.conversions += 1
            return self._keep(request, hit)
        digest = probe_store.content_hash(request.path, request.layout)
        if hit is not None and getattr(hit, "content_digest", digest) != digest:
            hit = None  # the file was rewritten (or removed) since: read it again
        if hit is None and request.light_count > 0 and request.light_threshold > 0.0:
            hit = self._lighting_probe(request)
            hit.content_digest = digest
        if hit is None and request.strength != 1.0:  # the World's Strength: the probe at 1, scaled
            from dataclasses import replace

            base = self.get(replace(request, strength=1.0))
            hit = GPUProbe(probe_io.scaled_probe(base.image, request.strength), request)
            hit.content_digest = digest
            self.conversions += 1
        if hit is None:
            image, decoded = probe_store.load(request.path, request.layout, int(request.cube_size))
            self.decodes += int(decoded)
            hit = GPUProbe(image, request)
            hit.content_digest = digest
            self.conversions += 1
        return self._keep(request, hit)

    def _keep(self, request: ProbeRequest, hit: GPUProbe) -> GPUProbe:
        self._items[request] = hit  # most recently used last
        while len(self._items) > self.capacity:
            self._items.pop(next(iter(self._items)))
        return hit

    def _lighting_probe(self, request: ProbeRequest) -> GPUProbe:
        """The probe of a request with lights: the original probe's cube (the request without
        lights, built or found first) and the residual image (core/probe_lights.py
        extract_lights, fp64, once per request) for the irradiance and GGX levels. The
        residual's disk-cache key names the extraction, so its irradiance and levels are cached
        apart from the original's."""
        from dataclasses import replace

        base = self.get(replace(request, light_threshold=0.0, light_count=0))
        found = probe_lights.extract_lights(base.image.pixels, request.light_threshold, request.light_count)
        key = f"{base.image.key}:lights:{float(request.light_threshold)!r}:{int(request.light_count)}" \
            if base.image.key else ""
        image = replace(base.image, pixels=found.residual.astype(np.float32), key=key)
        return GPUProbe(image, request, env_of=base, direct=found.lights)

    def clear(self) -> None:
        """Drop every built probe (their GPU textures) and the DFG table; pipeline.release_all."""
        self._items.clear()
        _DFG.clear()
