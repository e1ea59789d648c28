"""The scene pass with the frame's anti-aliasing (core/antialias.py): supersampling's k x k
resolve and the jittered running mean, for :class:`gpu.pipeline.Pipeline`. Never imports bpy."""
from __future__ import annotations

import numpy as np

from ..core import antialias as core_aa
from ..core.scene_data import FrameData
from . import shader_lib as sl

AA_ACCUMULATE = sl.ShaderSpec(
    name="hdribl_aa_accumulate",
    sources=("aa_accumulate_frag.glsl",),
    samplers=((0, "FLOAT_2D", "acc"), (1, "FLOAT_2D", "sample_hdr")),
    push=(("FLOAT", "weight"),),
)


def aa_resolve_spec(k: int) -> sl.ShaderSpec:
    """The k x k box resolve of supersampling (shaders/aa/aa_resolve_frag.glsl)."""
    return sl.ShaderSpec(name="hdribl_aa_resolve", sources=("aa_resolve_frag.glsl",),
                         samplers=((0, "FLOAT_2D", "hdr_hi"),), defines=(("AA_FACTOR", int(k)),))


def accumulation_key(frame: FrameData, aa, probe_token=None) -> tuple:
    """Everything the scene pass reads, as a hashable key: while it stays the same the viewport
    adds jitter samples to its running mean instead of starting again (the view stands still).
    ``probe_token``: the identity of the GPU probe (a probe file rewritten on disk is a new
    GPUProbe for the same ProbeRequest)."""
    cam = frame.camera
    insts = tuple((i.mesh_key, np.asarray(i.matrix, np.float64).tobytes(), i.materials) for i in frame.instances)
    meshes = tuple(sorted((k, m.version) for k, m in frame.meshes.items()))
    return (np.asarray(cam.view, np.float64).tobytes(), np.asarray(cam.projection, np.float64).tobytes(),
            int(cam.width), int(cam.height), frame.probe, probe_token, insts, meshes,
            bool(frame.transparent_background), aa, tuple(frame.lights), frame.shadows, frame.ao,
            frame.light_probes, frame.ssr)


def scene_aa(pipe, frame, draws, blocks, probe_defines, samplers, w: int, h: int, progressive: bool,
             probe_token=None):
    """The scene pass with the frame's anti-aliasing -> (HDR texture, its framebuffer,
    stats['aa']).

    NONE: one pass into the frame-size target. SUPERSAMPLE: one pass at k x the size
    (k lowered until k w and k h fit the GPU's texture limit), then the k x k box resolve.
    JITTER: one pass per sub-pixel offset (core/antialias.py jitter_offsets), averaged
    (running mean) into a ping-pong pair; ``progressive`` (the viewport) adds one sample per call while accumulation_key stays
    the same, and none once all are in (post only), so the view refines while it stands
    still."""
    from .pipeline import max_texture_size  # (pipeline imports this module)

    aa = frame.aa.normalised()
    if aa.mode == "SUPERSAMPLE":
        k = core_aa.supersample_factor(aa.samples)
        while k > 1 and k * max(w, h) > max_texture_size():
            k -= 1
        if k > 1:
            hi, hi_fb = pipe._aa_target("ss", k * w, k * h, depth=True)
            pipe._scene_pass(frame, draws, blocks, probe_defines, samplers, hi_fb, k * w, k * h)
            out, out_fb = pipe._aa_target("resolved", w, h)
            sl.draw_fullscreen(sl.shader(aa_resolve_spec(k)), out_fb, w, h,
                               lambda sh: sl.bind_inputs(sh, {"hdr_hi": hi}))
            return out, out_fb, {"mode": aa.mode, "samples": k * k, "accumulated": k * k, "converged": True}
    if aa.mode != "JITTER":
        hdr, fb = pipe._targets(w, h)
        pipe._scene_pass(frame, draws, blocks, probe_defines, samplers, fb, w, h)
        return hdr, fb, {"mode": "NONE", "samples": 1, "accumulated": 1, "converged": True}
    offsets = core_aa.sample_offsets(aa)
    key = accumulation_key(frame, aa, probe_token)
    if key != pipe._accum_key or not progressive:
        pipe._accum_key, pipe._accum_count = key, 0
    todo = 1 if progressive else aa.samples
    acc = sl.shader(AA_ACCUMULATE)

    def mean_target(j):  # the running mean after an odd / even count; "mean0" takes sample 1
        return pipe._aa_target(f"mean{j}", w, h, depth=(j == 0))

    for _ in range(min(todo, aa.samples - pipe._accum_count)):
        i = pipe._accum_count  # 0-based sample index; the mean lives in "mean{i % 2}"
        if i == 0:  # sample 1 straight into the mean
            _tex, fb = mean_target(0)
            pipe._scene_pass(frame, draws, blocks, probe_defines, samplers, fb, w, h, offsets[0])
        else:
            sample, sample_fb = pipe._aa_target("sample", w, h, depth=True)
            pipe._scene_pass(frame, draws, blocks, probe_defines, samplers, sample_fb, w, h, offsets[i])
            prev, _fb = mean_target((i - 1) % 2)
            _tex, out_fb = mean_target(i % 2)
            sl.draw_fullscreen(acc, out_fb, w, h, lambda sh: sl.bind_inputs(
                sh, {"acc": prev, "sample_hdr": sample}, {"weight": 1.0 / (i + 1)}))
        pipe._accum_count += 1
    n = pipe._accum_count
    mean, mean_fb = mean_target((n - 1) % 2)
    return mean, mean_fb, {"mode": aa.mode, "samples": aa.samples, "accumulated": n, "converged": n >= aa.samples}
