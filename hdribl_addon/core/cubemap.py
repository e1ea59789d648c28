"""Directions, latitude-longitude images and cube maps: the conventions of hdribl (fp64).

World space is Blender's: right-handed, Z up.

Latitude-longitude (equirectangular), exactly as Blender's Environment Texture node reads it
(checked against Cycles): for a unit direction (x, y, z)

    u = 0.5 - atan2(y, x) / (2 pi),     v = acos(z) / pi

with v = 0 at the *top* row of the image as stored in the file (OpenImageIO row 0). Texel
(row r, column c) of an H x W image has its centre at u = (c + 0.5) / W, v = (r + 0.5) / H.
Bilinear sampling wraps in u and clamps in v.

Cube maps use the OpenGL face selection rule applied directly to world directions (no axis
swap), so ``texture(samplerCube, world_dir)`` on the GPU returns the radiance arriving from
``world_dir``. Faces are ordered +X, -X, +Y, -Y, +Z, -Z (GL layer 0..5). On face f the
texel in column i, row j (row 0 = first row in memory) has its centre at
s = (i + 0.5) / N, t = (j + 0.5) / N; with sc = 2 s - 1, tc = 2 t - 1 its direction is

    +X: ( 1, -tc, -sc)    -X: (-1, -tc,  sc)
    +Y: (sc,   1,  tc)    -Y: (sc,  -1, -tc)
    +Z: (sc, -tc,   1)    -Z: (-sc, -tc, -1)

(OpenGL 4.5 core spec, table 8.19, inverted).
"""
from __future__ import annotations

import numpy as np

FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def normalize(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0.0, n, 1.0)


# --- latitude-longitude ---------------------------------------------------------------------

def dir_to_equirect_uv(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Blender's Environment Texture 'Equirectangular' mapping; v = 0 is the top row."""
    d = normalize(d)
    u = 0.5 - np.arctan2(d[..., 1], d[..., 0]) / (2.0 * np.pi)
    v = np.arccos(np.clip(d[..., 2], -1.0, 1.0)) / np.pi
    return u, v


def equirect_uv_to_dir(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Inverse of :func:`dir_to_equirect_uv`."""
    phi = (0.5 - np.asarray(u, dtype=np.float64)) * 2.0 * np.pi
    theta = np.asarray(v, dtype=np.float64) * np.pi
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def equirect_texel_dirs(h: int, w: int) -> np.ndarray:
    """Directions of the texel centres of an h x w latitude-longitude image, shape (h, w, 3)."""
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    return equirect_uv_to_dir(uu, vv)


def equirect_solid_angles(h: int, w: int) -> np.ndarray:
    """Exact solid angle of each texel of an h x w latitude-longitude image, shape (h, 1)."""
    theta = np.arange(h + 1) * np.pi / h
    band = np.cos(theta[:-1]) - np.cos(theta[1:])  # integral of sin(theta) over the row
    return (band * (2.0 * np.pi / w))[:, None]


def sample_equirect(img: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Bilinear lookup of a latitude-longitude image (h, w, c) in directions d (..., 3).

    Wraps horizontally, clamps vertically; texel centres at (i + 0.5) / size. This is the
    reference for the GPU's cube-building pass, which does the same arithmetic.
    """
    img = np.asarray(img, dtype=np.float64)
    h, w = img.shape[:2]
    u, v = dir_to_equirect_uv(d)
    x = u * w - 0.5
    y = v * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    xa = np.mod(x0, w)
    xb = np.mod(x0 + 1, w)
    ya = np.clip(y0, 0, h - 1)
    yb = np.clip(y0 + 1, 0, h - 1)
    top = img[ya, xa] * (1.0 - fx) + img[ya, xb] * fx
    bot = img[yb, xa] * (1.0 - fx) + img[yb, xb] * fx
    return top * (1.0 - fy) + bot * fy


# --- cube maps ------------------------------------------------------------------------------

def face_st_to_dir(face: int, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Unnormalised direction of cube coordinates (s, t) in [0, 1] on ``face``."""
    sc = 2.0 * np.asarray(s, dtype=np.float64) - 1.0
    tc = 2.0 * np.asarray(t, dtype=np.float64) - 1.0
    one = np.ones_like(sc)
    table = {
        0: (one, -tc, -sc),
        1: (-one, -tc, sc),
        2: (sc, one, tc),
        3: (sc, -one, -tc),
        4: (sc, -tc, one),
        5: (-sc, -tc, -one),
    }
    return np.stack(table[int(face)], axis=-1)


def cube_texel_dirs(n: int) -> np.ndarray:
    """Unit directions of all texel centres, shape (6, n, n, 3), indexed [face, row, col]."""
    c = (np.arange(n) + 0.5) / n
    s, t = np.meshgrid(c, c)  # s varies along columns, t along rows
    return np.stack([normalize(face_st_to_dir(f, s, t)) for f in range(6)])


def cube_texel_solid_angles(n: int) -> np.ndarray:
    """Exact solid angle of each texel of an n x n face, shape (n, n) (same on every face).

    The solid angle of the rectangle [0, x] x [0, y] on the plane at distance 1 is
    atan2(x y, sqrt(x^2 + y^2 + 1)); a texel is the signed sum over its four corners.
    """
    e = np.linspace(-1.0, 1.0, n + 1)
    x, y = np.meshgrid(e, e)
    a = np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))
    return a[1:, 1:] - a[:-1, 1:] - a[1:, :-1] + a[:-1, :-1]


def dir_to_face_st(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """OpenGL face selection: returns (face, s, t) for directions d (..., 3)."""
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    face = np.where(
        (ax >= ay) & (ax >= az),
        np.where(x >= 0, 0, 1),
        np.where(ay >= az, np.where(y >= 0, 2, 3), np.where(z >= 0, 4, 5)),
    )
    sc = np.select(
        [face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
        [-z, z, x, x, x, -x],
    )
    tc = np.select(
        [face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
        [-y, -y, z, -z, -y, -y],
    )
    ma = np.select([face <= 1, face <= 3], [ax, ay], az)
    ma = np.where(ma > 0, ma, 1.0)
    return face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


def cube_from_equirect(img: np.ndarray, n: int) -> np.ndarray:
    """fp64 reference of the GPU cube build: bilinear point-sampling of the latlong at each
    cube texel centre. Returns (6, n, n, c)."""
    return sample_equirect(img, cube_texel_dirs(n))


def sample_cube(cube: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Seamless bilinear lookup of a cube (6, n, n, c) in directions d (..., 3).

    Each of the four texels around the sample point is located by its own direction (the
    texel centre extended past the face edge is re-projected onto the neighbouring face), the
    same scheme the GPU uses for RGBE cubes, which are filtered by hand after decoding.
    """
    cube = np.asarray(cube)  # gathered texels are promoted to float64; the cube is not copied
    n = cube.shape[1]
    face, s, t = dir_to_face_st(d)
    x = s * n - 0.5
    y = t * n - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]

    def fetch(ix, iy):
        out = np.empty(ix.shape + (cube.shape[-1],))
        for f in range(6):
            m = face == f
            if not np.any(m):
                continue
            dd = face_st_to_dir(f, (ix[m] + 0.5) / n, (iy[m] + 0.5) / n)
            f2, s2, t2 = dir_to_face_st(dd)
            c2 = np.clip(np.floor(s2 * n), 0, n - 1).astype(np.int64)
            r2 = np.clip(np.floor(t2 * n), 0, n - 1).astype(np.int64)
            out[m] = cube[f2, r2, c2]
        return out

    a = fetch(x0, y0)
    b = fetch(x0 + 1, y0)
    c = fetch(x0, y0 + 1)
    e = fetch(x0 + 1, y0 + 1)
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + e * fx) * fy


def rotate_z(d: np.ndarray, angle: float) -> np.ndarray:
    """Rotate directions about the world Z axis by ``angle`` radians (right-handed)."""
    c, s = np.cos(angle), np.sin(angle)
    d = np.asarray(d, dtype=np.float64)
    return np.stack([c * d[..., 0] - s * d[..., 1], s * d[..., 0] + c * d[..., 1], d[..., 2]], axis=-1)
