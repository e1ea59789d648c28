"""The README picture of the light probes (docs/light_probe.png; issue 28, item 3): the room of
scenes/light_probe_room.py (six emitting walls, a sphere, a Light Probe > Sphere at the room's
centre), left to right: the mirror sphere without the probe (it shows the world outside the
room), with it (the room, parallax-corrected to the probe's box), and a white diffuse sphere
with it (lit by the room: the bright floor under it, the red and green walls at its sides).

    python3 scripts/blender_env.py run 5.0 -m tools.light_probe_picture [--output PNG] [--size 240 180]

Each tile is the engine's display image at its default settings, sRGB-encoded here.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TILES = (("MIRROR", False), ("MIRROR", True), ("DIFFUSE", True))
LENS_MM = 16.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", default=os.path.join(ROOT, "docs", "light_probe.png"))
    ap.add_argument("--size", nargs=2, type=int, default=(240, 180))
    args = ap.parse_args(argv)
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)

    import bpy

    import hdribl_addon
    from hdribl_addon import frames
    from hdribl_addon.core.oiio import oiio
    from scenes import light_probe_room as room
    from tools.render_effects import _srgb

    hdribl_addon.register()
    try:
        frames.capture_images(True)
        tiles = []
        for material, probe in TILES:
            scene = room.make_room_scene(material, *args.size, name=f"lp_picture_{material.lower()}")
            scene.render.engine = "HDRIBL"
            scene.camera.data.lens = LENS_MM  # wider than the test's 50 mm: the room around the sphere
            scene.hdribl.use_light_probes = probe
            bpy.ops.render.render(scene=scene.name)
            tiles.append(_srgb(frames.of_scene(scene).last.display[::-1, :, :3]))  # rows top-first
        img = np.ascontiguousarray((np.concatenate(tiles, axis=1) * 255.0 + 0.5).astype(np.uint8))
        OIIO = oiio()
        out = OIIO.ImageOutput.create(args.output)
        if out is None or not out.open(args.output, OIIO.ImageSpec(img.shape[1], img.shape[0], 3, OIIO.UINT8)):
            print(f"light_probe_picture.py: error: cannot write {args.output}: {OIIO.geterror()}", file=sys.stderr)
            return 2
        out.write_image(img)
        out.close()
        print(f"light_probe_picture.py: wrote {args.output} ({img.shape[1]}x{img.shape[0]})")
    finally:
        from hdribl_addon import headless
        from hdribl_addon.gpu import pipeline

        headless.run_in_gpu_context(pipeline.release_all)
        hdribl_addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
