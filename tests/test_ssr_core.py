"""core/ssr.py, the fp64 statement of the screen-space march (issue 28), on synthetic depth
buffers with analytic answers: a wall at a known depth hit where the ray meets it, a floor seen
by a tilted camera, misses, the edge fade, the depth linearisation and the lobe's directions."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import ssr
from hdribl_addon.core.scene_data import look_at_view, perspective_matrix

W, H = 160, 120


def _camera(eye=(0.0, -5.0, 0.0), target=(0.0, 0.0, 0.0)):
    view = look_at_view(eye, target)
    proj = perspective_matrix(np.radians(50.0), W / H, 0.1, 100.0)
    return view, proj, proj @ view, -view[2]


def _pixel_rays(view, proj):
    """World-space unit rays through the pixel centres, (H, W, 3), rows bottom-up, and the eye."""
    inv = np.linalg.inv(proj @ view)
    x = (np.arange(W) + 0.5) / W * 2 - 1
    y = (np.arange(H) + 0.5) / H * 2 - 1
    xx, yy = np.meshgrid(x, y)
    far = np.stack([xx, yy, np.ones_like(xx), np.ones_like(xx)], -1) @ inv.T
    eye = np.linalg.inv(view)[:3, 3]
    d = far[..., :3] / far[..., 3:] - eye
    return eye, d / np.linalg.norm(d, axis=-1, keepdims=True)


def _plane_depth(view, proj, point, normal):
    """Linear view depth of the plane (point, normal) per pixel (BACKGROUND_DEPTH: not seen)."""
    eye, d = _pixel_rays(view, proj)
    n = np.asarray(normal, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((np.asarray(point) - eye) @ n) / (d @ n)
    p = eye + t[..., None] * d
    z = p @ (-view[2, :3]) - view[2, 3]
    return np.where((t > 0) & np.isfinite(t), z, ssr.BACKGROUND_DEPTH)


def _uv(vp, p):
    c = vp @ np.append(p, 1.0)
    return c[:2] / c[3] * 0.5 + 0.5


def test_linear_depth_inverts_the_projection():
    view, proj, _vp, _row = _camera()
    for z in (0.1, 0.37, 4.0, 55.0, 99.0):
        c = proj @ np.array([0.3, -0.2, -z, 1.0])
        assert ssr.linear_depth(c[2] / c[3], proj) == pytest.approx(z, rel=1e-12)
    ortho = np.diag([0.2, 0.25, -2.0 / 99.9, 1.0])
    ortho[2, 3] = -(100.0 + 0.1) / 99.9
    for z in (0.1, 7.0, 99.0):
        c = ortho @ np.array([0.0, 0.0, -z, 1.0])
        assert ssr.linear_depth(c[2] / c[3], ortho) == pytest.approx(z, rel=1e-12)


@pytest.mark.parametrize("direction", [(0.3, 1.0, 0.1), (-0.5, 1.0, -0.2), (0.0, 1.0, 0.4)])
def test_wall_hit_at_the_analytic_point(direction):
    """A wall y = 3 facing the camera; rays from points in front of it meet it at the point the
    plane equation gives: the march finds its pixel to within a pixel after 4 bisections."""
    view, proj, vp, row = _camera()
    depth = _plane_depth(view, proj, (0, 3.0, 0), (0, 1.0, 0))
    x = np.array([0.2, -1.0, -0.1])
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    t = (3.0 - x[1]) / d[1]
    want = _uv(vp, x + t * d)
    hit = ssr.march(x, d, vp, row, depth, ssr.SSRSettings(steps=32, refine=4))
    assert hit.hit and hit.weight > 0.0
    err_px = np.abs((np.array(hit.uv) - want) * [W, H])
    print(f"hit {err_px.max():.3f} px, depth {hit.depth / (row @ np.append(x + t * d, 1.0)) - 1:.2e}")
    assert err_px.max() < 1.0, (hit.uv, want)
    # measured 0.03-0.09 px and 1.9-3.4e-3 relative depth (the last bisection interval)
    assert hit.depth == pytest.approx(row @ np.append(x + t * d, 1.0), rel=1e-2)


def test_floor_seen_from_above():
    """A tilted camera over a floor z = -1: a ray from a point above it going down and away hits
    it where the ray crosses z = -1."""
    view, proj, vp, row = _camera(eye=(0.0, -5.0, 1.5), target=(0.0, 0.0, -1.0))
    depth = _plane_depth(view, proj, (0, 0, -1.0), (0, 0, 1.0))
    x = np.array([0.0, -0.5, 0.0])
    d = np.array([0.2, 0.6, -0.5])
    d /= np.linalg.norm(d)
    t = (-1.0 - x[2]) / d[2]
    hit = ssr.march(x, d, vp, row, depth, ssr.SSRSettings(steps=48, refine=5))
    assert hit.hit
    assert np.abs((np.array(hit.uv) - _uv(vp, x + t * d)) * [W, H]).max() < 1.0


def test_misses():
    view, proj, vp, row = _camera()
    wall = _plane_depth(view, proj, (0, 3.0, 0), (0, 1.0, 0))
    x = np.array([0.2, -1.0, -0.1])
    s = ssr.SSRSettings()
    # away from the wall, towards the camera: nothing on screen there
    assert not ssr.march(x, np.array([0.1, -1.0, 0.0]) / np.hypot(0.1, 1.0), vp, row, wall, s).hit
    # an empty screen
    assert not ssr.march(x, np.array([0.0, 1.0, 0.0]), vp, row, np.full((H, W), ssr.BACKGROUND_DEPTH), s).hit
    # a ray that passes further behind a thin slab than the thickness goes on
    slab = np.full((H, W), ssr.BACKGROUND_DEPTH)
    slab[:, W // 2 + 10:W // 2 + 14] = 4.0  # a strip at depth 4, 4 pixels wide, far from the ray's end depth
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    far = ssr.march(np.array([0.0, 5.0, 0.0]), d, vp, row, slab, ssr.SSRSettings(thickness=0.1, steps=256))
    assert not far.hit


def test_edge_fade():
    assert ssr.edge_weight((0.5, 0.5)) == 1.0
    assert ssr.edge_weight((0.0, 0.5)) == 0.0
    assert ssr.edge_weight((0.5 * ssr.EDGE_FADE, 0.5)) == pytest.approx(0.5)
    assert ssr.roughness_fade(0.2, 0.5) == 1.0 and ssr.roughness_fade(0.5, 0.5) == 0.0
    assert ssr.roughness_fade(0.375, 0.5) == pytest.approx(0.5)
    assert ssr.roughness_fade(0.0, 0.0) == 1.0 and ssr.roughness_fade(0.01, 0.0) == 0.0  # no 0 / 0


@pytest.mark.parametrize("alpha", [0.04, 0.25, 0.6])
def test_lobe_directions_follow_ggx(alpha):
    """The Hammersley half-vectors are unit, in the upper hemisphere, and their cos(theta) are
    GGX's quantiles: D(h) cos(theta) has the CDF F(theta) = tan^2 / (alpha^2 + tan^2) (Walter et
    al. 2007, eq. 35), so F at each direction is (i + 0.5) / N."""
    n = 16
    h = ssr.lobe_directions(n, alpha)
    assert np.allclose(np.linalg.norm(h, axis=1), 1.0) and (h[:, 2] > 0).all()
    tan2 = (1.0 - h[:, 2] ** 2) / h[:, 2] ** 2
    assert np.allclose(tan2 / (alpha * alpha + tan2), (np.arange(n) + 0.5) / n, atol=1e-12)
    assert np.array_equal(ssr.lobe_directions(1, alpha), [[0.0, 0.0, 1.0]])
