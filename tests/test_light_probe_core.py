"""Sphere light probes in fp64 (core/light_probe.py, issue 28): the parallax correction against
the geometry it claims (the corrected direction's point lies on the ray and on the parallax
sphere or box), the influence against Blender's distances, and the capture's resampling of six
views against an analytic environment."""
from __future__ import annotations

import numpy as np
import pytest

from hdribl_addon.core import cubemap
from hdribl_addon.core import light_probe as lp


def _probe(kind="ELIPSOID", parallax=None, scale=(1.0, 1.0, 1.0), at=(0.3, -0.2, 0.5), dist=2.0, falloff=0.2,
           pdist=None):
    m = np.diag(list(scale) + [1.0])
    m[:3, 3] = at
    return lp.LocalProbe(name="p", matrix=tuple(m.ravel()), influence_type=kind, influence_distance=dist,
                         falloff=falloff, parallax_type=parallax or kind, parallax_distance=pdist or dist)


def _rays(n=2000, seed=3, spread=0.8):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-spread, spread, (n, 3))
    d = cubemap.normalize(rng.normal(size=(n, 3)))
    return p, d


@pytest.mark.parametrize("kind,scale", [("ELIPSOID", (1, 1, 1)), ("ELIPSOID", (1, 0.5, 2)),
                                        ("BOX", (1, 1, 1)), ("BOX", (2, 1, 0.75))])
def test_parallax_hit_lies_on_ray_and_volume(kind, scale):
    probe = _probe(kind, scale=scale)
    p, d = _rays()
    p = p + probe.position  # every origin inside the volume (spread < the smallest half-axis)
    hit = lp.parallax_direction(probe, p, d) + probe.position
    # on the ray, ahead of the origin
    along = np.sum((hit - p) * d, -1)
    assert (along > 0).all()
    off = np.linalg.norm(hit - p - along[:, None] * d, axis=-1)
    assert off.max() < 1e-9
    # on the volume's surface, in its own frame: |q| = 1 (sphere) or max |q_i| = 1 (box)
    q = (hit - probe.position) / (np.asarray(scale, float) * probe.parallax_distance)
    surf = np.abs(q).max(-1) if kind == "BOX" else np.linalg.norm(q, axis=-1)
    assert np.abs(surf - 1.0).max() < 1e-9


def test_parallax_at_probe_centre_is_the_ray():
    probe = _probe("BOX")
    _p, d = _rays(200)
    got = lp.parallax_direction(probe, np.broadcast_to(probe.position, d.shape), d)
    assert np.abs(cubemap.normalize(got) - d).max() < 1e-12


def test_parallax_rough_moves_back_to_the_ray():
    probe = _probe("ELIPSOID")
    p, d = _rays(100)
    p = p + probe.position
    assert np.abs(lp.parallax_direction(probe, p, d, roughness=1.0) - d).max() < 1e-12  # f = 1: R itself
    sharp = lp.parallax_direction(probe, p, d, roughness=0.5)  # f = 0: the hit (EEVEE's mix)
    assert np.abs(sharp - lp.parallax_direction(probe, p, d)).max() < 1e-12


def test_custom_parallax_volume():
    probe = _probe("ELIPSOID", parallax="BOX", pdist=3.0)
    p, d = _rays(300)
    hit = lp.parallax_direction(probe, p + probe.position, d)
    assert np.abs(np.abs(hit / 3.0).max(-1) - 1.0).max() < 1e-9


@pytest.mark.parametrize("kind", ["ELIPSOID", "BOX"])
def test_influence_ends_at_blender_distance(kind):
    """Weight 0 from influence_distance (x the object's scale) outward, 1 inside
    (1 - falloff) of it, linear between (EEVEE's probe_attenuation_cube)."""
    scale = (1.0, 2.0, 0.5)
    probe = _probe(kind, scale=scale, dist=2.0, falloff=0.25)
    axis = np.array([0.0, 1.0, 0.0])
    reach = 2.0 * 2.0  # influence distance x the Y scale
    for frac, want in ((1.0, 0.0), (1.001, 0.0), (1.5, 0.0), (0.999, 0.004), (0.875, 0.5), (0.75, 1.0), (0.2, 1.0)):
        w = float(lp.influence_weight(probe, probe.position + axis * reach * frac))
        assert w == pytest.approx(want, abs=1e-9), (frac, w)
    # a diagonal point: the ellipsoid's |p| or the box's largest axis decides
    q = probe.position + np.array([0.9 * 2.0, 0.0, 0.9 * 1.0])  # 0.9 of the X and of the Z reach
    w = float(lp.influence_weight(probe, q))
    want = np.clip((1 - 0.9 * np.sqrt(2.0)) / 0.25, 0, 1) if kind == "ELIPSOID" else np.clip((1 - 0.9) / 0.25, 0, 1)
    assert w == pytest.approx(want, abs=1e-9)


def test_best_probe_picks_largest_weight():
    a, b = _probe(at=(0, 0, 0), dist=1.0), _probe(at=(1.5, 0, 0), dist=1.0)
    assert lp.best_probe((a, b), (0.1, 0, 0))[0] == 0
    assert lp.best_probe((a, b), (1.4, 0, 0))[0] == 1
    assert lp.best_probe((a, b), (5, 0, 0)) == (-1, 0.0)


def _env(d):
    """A smooth analytic environment (radiance by direction)."""
    return np.stack([1.0 + d[..., 0], 1.0 + 0.5 * d[..., 1] * d[..., 2], 2.0 + d[..., 2] ** 3], -1)


def test_faces_to_latlong_reads_each_view_through_its_camera():
    """Six views rendered analytically through face_cameras' matrices (the pixel centres' rays,
    core/scene_data.py CameraData.ray_directions, rows bottom-up as read back) resample to the
    latitude-longitude image of the same environment (bilinear at 64 texels per face: measured
    max 2.3e-3 relative, bound 1e-2 = 4x)."""
    probe = _probe()
    cams = lp.face_cameras(probe, 64)
    faces = [_env(c.ray_directions()) for c in cams]
    got = lp.faces_to_latlong(faces, cams, 96)
    want = _env(cubemap.equirect_texel_dirs(96, 192))
    err = np.abs(got - want).max() / np.abs(want).max()
    assert err < 1e-2, err


def test_invalid_probe():
    assert not _probe(dist=0.0).is_valid()
    assert not _probe(scale=(1.0, 0.0, 1.0)).is_valid()
    assert _probe().is_valid()
