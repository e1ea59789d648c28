"""Probe layouts (core/layouts.py): every layout made from one latlong converts back to the
same probe, crosses are continuous across their seams, and detection / overrides work."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import cubemap, layouts, probe_io
from hdribl_addon.core.oiio import oiio

DIRS = cubemap.normalize(np.random.default_rng(4).normal(size=(5000, 3)))


def _smooth_latlong(h=128, w=256):
    """A smooth, asymmetric probe: every axis and orientation error shows."""
    d = cubemap.equirect_texel_dirs(h, w)
    return np.stack([1.5 + d[..., 0] + 0.3 * d[..., 1] * d[..., 2],
                     1.5 + d[..., 1] + 0.2 * d[..., 0] ** 2,
                     1.5 + d[..., 2] - 0.4 * d[..., 0] * d[..., 1]], -1)


def _write(path, img):
    OIIO = oiio()
    img = np.ascontiguousarray(img, np.float32)
    spec = OIIO.ImageSpec(img.shape[1], img.shape[0], img.shape[2], OIIO.FLOAT)
    out = OIIO.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(img)
    out.close()


@pytest.mark.parametrize("layout,size", [("MIRROR_BALL", 512), ("ANGULAR", 512), ("HCROSS", 128),
                                         ("VCROSS", 128), ("FACES", 128)])
def test_every_layout_converts_to_the_same_probe(tmp_path, layout, size):
    """Built from one latlong, written to disk, loaded with AUTO detection: agrees with the
    source within 0.2 % (99th percentile; a smooth probe, so only resampling separates them,
    the mirror ball's rim being the worst-sampled region)."""
    ll = _smooth_latlong()
    img = layouts.from_latlong(ll, layout, size)
    if layout == "FACES":
        for tok, face in zip(layouts.FACE_TOKENS[0], img):
            _write(tmp_path / f"sky_{tok}.exr", face)
        path = tmp_path / "sky_px.exr"
    else:
        path = tmp_path / f"probe_{layout}.exr"
        _write(path, img)
    forced = "ANGULAR" if layout == "ANGULAR" else "AUTO"  # square images default to mirror ball
    probe = probe_io.load_probe(str(path), forced)
    assert probe.layout == layout
    got = cubemap.sample_equirect(probe.pixels, DIRS)
    ref = cubemap.sample_equirect(ll, DIRS)
    err = np.abs(got - ref).max(-1) / ref.max(-1)
    # measured worst: 99th percentile 6.6e-4 (mirror ball), median 1.9e-5 (crosses, faces);
    # bounds ~3x (were 5e-3 and 1e-3)
    assert np.percentile(err, 99) < 2e-3 and np.median(err) < 6e-5, (layout, np.median(err), np.percentile(err, 99))


def test_cross_cells_are_continuous():
    """Across every seam between adjacent cells of a cross, neighbouring pixels agree (faces
    oriented as the cross shows them)."""
    ll = _smooth_latlong()
    f = 64
    for layout in ("HCROSS", "VCROSS"):
        img = layouts.from_latlong(ll, layout, f)
        cells = layouts.CROSS_CELLS[layout]
        occupied = {(c, r) for c, r, _ in cells.values()}
        seams = 0
        for c, r in occupied:
            if (c + 1, r) in occupied:
                a, b = img[r * f:(r + 1) * f, (c + 1) * f - 1], img[r * f:(r + 1) * f, (c + 1) * f]
                # neighbouring texels of the smooth probe differ by its gradient: measured <= 0.0143
                # (a face turned the wrong way is off by O(1)); bound 2.1x (was 0.05)
                assert np.abs(a - b).max() < 0.03, (layout, c, r, "right")
                seams += 1
            if (c, r + 1) in occupied:
                a, b = img[(r + 1) * f - 1, c * f:(c + 1) * f], img[(r + 1) * f, c * f:(c + 1) * f]
                assert np.abs(a - b).max() < 0.03, (layout, c, r, "down")  # measured <= 0.0119
                seams += 1
        assert seams == 5


def test_conventions_of_ball_and_crosses():
    """Mirror ball (Cycles): the centre reflects -Y, the top is +Z; angular map likewise; the
    cross's top face is the sky (+Z) and its centre looks along -Y."""
    # closed-form mappings of exact directions: measured exact in fp64 (allclose's default
    # rtol 1e-5 / approx's rel 1e-6 are rounding room only)
    u, v = layouts.dir_to_mirrorball(np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]))
    assert np.allclose([u[0], v[0]], 0.5) and abs(u[1] - 0.5) < 1e-12 and v[1] < 0.5
    u, v = layouts.dir_to_angular(np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]))
    assert np.allclose([u[0], v[0]], 0.5) and u[1] == pytest.approx(0.75) and v[1] == pytest.approx(0.5)
    assert np.allclose(layouts.gl_to_blender(np.array([0.0, 1.0, 0.0])), [0, 0, 1])
    assert np.allclose(layouts.gl_to_blender(np.array([0.0, 0.0, 1.0])), [0, -1, 0])


def test_detection_and_overrides(tmp_path):
    assert layouts.detect(1024, 512)[0] == "LATLONG"
    assert layouts.detect(1, 1)[0] == "LATLONG"
    assert layouts.detect(400, 300)[0] == "HCROSS" and layouts.detect(300, 400)[0] == "VCROSS"
    lay, warn = layouts.detect(256, 256)
    assert lay == "MIRROR_BALL" and "Angular" in warn
    assert layouts.detect(3, 2)[0] is None
    assert layouts.face_files("/a/sky_posx.hdr")[1] == "/a/sky_negx.hdr"
    assert layouts.face_files("/a/right.exr")[3] == "/a/bottom.exr"
    assert layouts.face_files("/a/sky.exr") is None
    p = tmp_path / "ll.exr"
    _write(p, _smooth_latlong(32, 64))
    with pytest.raises(probe_io.ProbeError, match="2:1|4:3|Horizontal Cross"):
        probe_io.load_probe(str(p), "HCROSS")  # a 2:1 probe mislabeled as a cross
    with pytest.raises(probe_io.ProbeError, match="Six Face Files"):
        probe_io.load_probe(str(p), "FACES")
    with pytest.raises(probe_io.ProbeError, match="unknown probe layout"):
        probe_io.load_probe(str(p), "SPHERE")
    assert probe_io.load_probe(str(p), "LATLONG").layout == "LATLONG"
