"""The GPU march (shaders/material/ssr.glsl) against its fp64 twin (core/ssr.py march) in the
same process: the mirror-beside-box scene rendered with SSR off and on, the screen copy the
reflections read (colour and linear depth) read back, and each mirror pixel's reflected ray
marched in fp64 through that very depth buffer: the GPU pixel must be the probe's value plus
the twin's weight times (the copy's colour at the twin's hit - the probe's value)."""
from __future__ import annotations

import numpy as np

import scenes.ssr_scenes as ss
from hdribl_addon.core import ssr as core_ssr

N = 96


def _bilinear(img, uv):
    h, w = img.shape[:2]
    x, y = uv[0] * w - 0.5, uv[1] * h - 0.5
    x0, y0 = int(np.floor(x)), int(np.floor(y))
    fx, fy = x - x0, y - y0
    def t(i, j):
        return img[min(max(j, 0), h - 1), min(max(i, 0), w - 1)]
    return ((1 - fx) * (1 - fy) * t(x0, y0) + fx * (1 - fy) * t(x0 + 1, y0)
            + (1 - fx) * fy * t(x0, y0 + 1) + fx * fy * t(x0 + 1, y0 + 1))


def test_gpu_march_matches_fp64_twin(addon, gpu_run):
    from test_ssr_cycles import _hdribl

    from hdribl_addon import frames
    from hdribl_addon.engine import final_pipeline
    from hdribl_addon.gpu import shader_lib as sl

    scene, masks = ss.mirror_box(N, N)
    off = _hdribl(scene, False, False)
    on = _hdribl(scene)
    cam = frames.of_scene(scene).last.camera
    pipe = final_pipeline()

    def read():
        (color, depth, _fb), = pipe.ssr._targets.values()
        return sl.read_texture(color).astype(np.float64), sl.read_texture(depth, 1)[..., 0].astype(np.float64)

    color, depth = gpu_run(read)
    vp = np.asarray(cam.projection, np.float64) @ np.asarray(cam.view, np.float64)
    row = -np.asarray(cam.view, np.float64)[2]
    s = core_ssr.SSRSettings(steps=scene.hdribl.ssr_steps, thickness=scene.hdribl.ssr_thickness,
                             max_distance=scene.hdribl.ssr_max_distance)
    o, d = ss.camera_rays(scene, N, N)
    sphere = masks["reflected_box"] | masks["sphere_rest"]
    ys, xs = np.nonzero(sphere)
    ok = hits = gpu_hits = 0
    for y, x in zip(ys, xs):
        t = ss.sphere_hit(o, d[y, x])
        p = o + t * d[y, x]
        r = d[y, x] - 2.0 * (d[y, x] @ p) * p
        hit = core_ssr.march(p, r, vp, row, depth, s)
        want = off[y, x, :3] + hit.weight * (_bilinear(color[..., :3], hit.uv) - off[y, x, :3]) if hit.hit else off[y, x, :3]
        hits += hit.weight > 0
        gpu_hits += bool(np.any(np.abs(on[y, x, :3] - off[y, x, :3]) > 1e-6 * np.abs(off[y, x, :3]).max()))
        ok += np.abs(on[y, x, :3] - want).max() <= 0.02 * max(np.abs(want).max(), 1e-3)
    n = len(ys)
    print(f"{n} mirror pixels: {hits} fp64 hits, {gpu_hits} GPU pixels changed, {ok} agree to 2 %")
    assert hits > 30
    assert abs(gpu_hits - hits) <= AGREE_HITS * hits
    assert ok >= AGREE_FRACTION * n


# 96 x 96, Blender 5.0.1: the fp64 rays start on the analytic sphere, the GPU's on its
# 128 x 64 tessellation with interpolated normals (a direction ~1e-3 rad off), so pixels where a
# ray grazes the box's edge may fall either side
AGREE_HITS = 0.25  # measured 97 fp64 hits, 85 GPU pixels changed (0.12)
AGREE_FRACTION = 0.97  # measured 1344 of 1356 (0.991)


def test_extreme_settings_stay_finite(addon):
    """Settings at their limits (1 step, no thickness, no distance, max roughness 0; and many
    steps with a long reach) give finite pixels, never NaN."""
    from test_ssr_cycles import _hdribl

    scene, _m = ss.mirror_box(48, 48)
    for kw in (dict(ssr_steps=1, ssr_thickness=0.0, ssr_max_distance=0.0, ssr_max_roughness=0.0),
               dict(ssr_steps=256, ssr_thickness=100.0, ssr_max_distance=1e6, ssr_max_roughness=1.0)):
        img = _hdribl(scene, **kw)
        assert np.isfinite(img).all(), kw


def test_mirror_shows_the_glass(addon):
    """The reflections read a second copy of the screen made after the glass (gpu/ssr.py): the
    mirror beside a red glass box shows the box red, as the glass draws it, where the first copy
    (the opaque scene only) has the probe behind it."""
    import bpy

    from test_ssr_cycles import _hdribl

    scene, masks = ss.mirror_box(64, 64)
    box = [o for o in scene.objects if o.name.startswith("RedBox")][0]
    glass = bpy.data.materials.new("ssr_red_glass")
    glass.hdribl.brdf, glass.hdribl.color = "GLASS", (0.9, 0.05, 0.05)
    box.data.materials[0] = glass
    refl = masks["reflected_box"]
    off = _hdribl(scene, False, False)
    on = _hdribl(scene, True, True)

    def redness(img):
        c = img[refl, :3].mean(0)
        return c[0] / max(c[1] + c[2], 1e-6)

    print(f"reflected glass box ({refl.sum()} px): redness off {redness(off):.3f}, on {redness(on):.3f}")
    assert redness(on) > RED_GAIN * redness(off)


RED_GAIN = 1.1  # measured 0.746 against 0.604 (1.24 x); without the second copy 0.604 (1.00 x)
