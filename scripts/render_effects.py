"""The README picture of the optional effects: the demo scene rendered with each one, in a grid.

    python scripts/render_effects.py [--output docs/effects.png] [--size 640 360]

Rows top to bottom, left to right: no effect; light streaks (STAR); light streaks (CROSS,
rotated 10 degrees; both at 1/8 resolution by AUTO); white balance for a 3200 K light (the scene's
daylight turns blue, as a tungsten white balance does outdoors); the 'night' probe without and
with the night blue shift. The probe is 'sunset' (its sun is in the mirror sphere) except for
the last two
(2 stops under the automatic exposure, for a night look). Each tile is the engine's display image (Reinhard), sRGB-encoded here.
"""
from __future__ import annotations

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for p in (ROOT, HERE):
    if p not in sys.path:
        sys.path.insert(0, p)

import numpy as np  # noqa: E402

TILES = (
    ("sunset", {}),
    ("sunset", dict(use_streaks=True, streak_type="STAR", streak_threshold=6.0, streak_intensity=1.0)),
    ("sunset", dict(use_streaks=True, streak_type="CROSS", streak_rotation=0.1745, streak_threshold=6.0,
                    streak_intensity=1.0)),
    ("sunset", dict(use_white_balance=True, white_balance_temperature=3200.0)),
    ("night", dict(blue_shift_nits=1.0, exposure=-2.0)),
    ("night", dict(use_blue_shift=True, blue_shift_nits=1.0, exposure=-2.0)),
)


def _srgb(c):
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", default=os.path.join(ROOT, "docs", "effects.png"))
    ap.add_argument("--size", nargs=2, type=int, default=(640, 360))
    args = ap.parse_args(argv)

    import bpy

    import demo_scenes
    import hdribl_addon
    from hdribl_addon import frames
    from hdribl_addon.core.oiio import oiio

    hdribl_addon.register()
    try:
        scene = demo_scenes.build_demo("default")
        scene.render.engine = "HDRIBL"
        scene.render.resolution_x, scene.render.resolution_y = args.size
        scene.view_settings.view_transform = "Standard"
        scene.world = bpy.data.worlds.new("World")
        frames.capture_images(True)
        tiles, stats = [], []
        for probe, settings in TILES:
            scene.world.hdribl.probe = os.path.join(ROOT, "probes", probe + ".exr")
            for f in ("use_streaks", "use_white_balance", "use_blue_shift"):
                setattr(scene.hdribl, f, False)
            scene.hdribl.exposure = 0.0
            for k, v in settings.items():
                setattr(scene.hdribl, k, v)
            bpy.ops.render.render()
            last = frames.of_scene(scene).last
            tiles.append(_srgb(last.display[::-1, :, :3]))  # rows top-first
            post = last.stats["post"]
            stats.append({k: post[k] for k in ("streak_energy", "blue_shift", "adapted_luminance")})
        grid = np.concatenate([np.concatenate(tiles[i:i + 2], axis=1) for i in range(0, len(tiles), 2)], axis=0)
        OIIO = oiio()
        img = np.ascontiguousarray((grid * 255.0 + 0.5).astype(np.uint8))
        spec = OIIO.ImageSpec(img.shape[1], img.shape[0], 3, OIIO.UINT8)
        os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
        out = OIIO.ImageOutput.create(args.output)
        if out is None or not out.open(args.output, spec):
            print(f"render_effects.py: error: cannot write {args.output}: {OIIO.geterror()}", file=sys.stderr)
            return 2
        out.write_image(img)
        out.close()
        for (probe, settings), st in zip(TILES, stats):
            print(f"{probe:8s} {settings}  ->  {st}")
        print(f"render_effects.py: wrote {args.output} ({img.shape[1]}x{img.shape[0]})")
    finally:
        from hdribl_addon import headless
        from hdribl_addon.gpu import pipeline

        headless.run_in_gpu_context(pipeline.release_all)
        hdribl_addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
