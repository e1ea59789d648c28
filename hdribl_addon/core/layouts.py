"""Probe layouts and their conventions (fp64); every layout converts to the same latlong.

World directions are Blender's (Z up). Image coordinates: u to the right, v_top downwards
from the top row of the file (OpenImageIO row 0), both in [0, 1] over the whole image.

LATLONG (equirectangular): Blender's Environment Texture 'Equirectangular' (core/cubemap.py).

MIRROR_BALL: Blender's Environment Texture 'Mirror Ball' (Cycles ``direction_to_mirrorball``):
a chrome ball photographed from -Y (looking along +Y), image right = +X, image up = +Z. For a
world direction D the ball's normal is N = (D - Y) / |D - Y|, u = (N.x + 1) / 2,
v_top = (1 - N.z) / 2. The centre reflects -Y (back towards the camera), the rim is +Y.

ANGULAR (Debevec's light probe): chosen to agree with the mirror ball (as HDRShop's
ball -> angular conversion does): the centre is -Y, right +X, up +Z, the rim +Y, and the
radius is proportional to the angle from -Y: r = acos(-D.y) / π,
(s, t) = r (D.x, D.z) / |(D.x, D.z)|, u = (s + 1) / 2, v_top = (1 - t) / 2.

VCROSS, HCROSS, FACES: cube faces in the OpenGL cube-map convention of a **Y-up** world (what
cmft, CubeMapGen, HDRShop and most game tools write), turned into Blender's Z-up world by the
usual Y-up -> Z-up change (as Blender's glTF importer does): Blender (x, y, z) = (x_gl, -z_gl,
y_gl), so the cross's top face (+Y_gl) is the sky (+Z), and its centre face (+Z_gl) looks
along Blender's -Y, like the mirror ball's centre. Face images are stored as GL reads them
(cubemap.py: s right, t down).

    HCROSS (4:3)        VCROSS (3:4)
       +Y                  +Y
    -X +Z +X -Z         -X +Z +X
       -Y                  -Y
                           -Z   (rotated 180°, as CubeMapGen writes it)

FACES: six files named by a token in the file name — px/nx/py/ny/pz/nz, posx/negx/...,
+x/-x/..., or right/left/top/bottom/front/back (= +X/-X/+Y/-Y/+Z/-Z in GL Y-up).
"""
from __future__ import annotations

import os
import re

import numpy as np

from . import cubemap

LAYOUTS = ("LATLONG", "ANGULAR", "MIRROR_BALL", "VCROSS", "HCROSS", "FACES")
ASPECT = {"LATLONG": (2, 1), "ANGULAR": (1, 1), "MIRROR_BALL": (1, 1), "VCROSS": (3, 4), "HCROSS": (4, 3)}
LABELS = {"LATLONG": "Latitude-Longitude", "ANGULAR": "Angular Map", "MIRROR_BALL": "Mirror Ball",
          "VCROSS": "Vertical Cross", "HCROSS": "Horizontal Cross", "FACES": "Six Face Files"}
# face index (GL order +X -X +Y -Y +Z -Z) -> (column, row, rotated 180°) in the cross grid
CROSS_CELLS = {
    "HCROSS": {0: (2, 1, False), 1: (0, 1, False), 2: (1, 0, False), 3: (1, 2, False), 4: (1, 1, False), 5: (3, 1, False)},
    "VCROSS": {0: (2, 1, False), 1: (0, 1, False), 2: (1, 0, False), 3: (1, 2, False), 4: (1, 1, False), 5: (1, 3, True)},
}
FACE_TOKENS = (
    ("px", "nx", "py", "ny", "pz", "nz"),
    ("posx", "negx", "posy", "negy", "posz", "negz"),
    ("+x", "-x", "+y", "-y", "+z", "-z"),
    ("right", "left", "top", "bottom", "front", "back"),
)


# --- Y-up cube faces <-> Blender directions -----------------------------------------------------

def blender_to_gl(d: np.ndarray) -> np.ndarray:
    d = np.asarray(d, dtype=np.float64)
    return np.stack([d[..., 0], d[..., 2], -d[..., 1]], axis=-1)


def gl_to_blender(d: np.ndarray) -> np.ndarray:
    d = np.asarray(d, dtype=np.float64)
    return np.stack([d[..., 0], -d[..., 2], d[..., 1]], axis=-1)


# --- direction <-> image coordinates ----------------------------------------------------------

def dir_to_mirrorball(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = cubemap.normalize(d)
    nrm = d - np.array([0.0, 1.0, 0.0])
    ln = np.linalg.norm(nrm, axis=-1, keepdims=True)
    nrm = nrm / np.where(ln > 0, ln, 1.0)
    return 0.5 * (nrm[..., 0] + 1.0), 0.5 * (1.0 - nrm[..., 2])


def mirrorball_to_dir(u: np.ndarray, v_top: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(directions, inside-the-ball mask) (Cycles ``mirrorball_to_direction``)."""
    x = 2.0 * np.asarray(u, np.float64) - 1.0
    z = 1.0 - 2.0 * np.asarray(v_top, np.float64)
    r2 = x * x + z * z
    y = -np.sqrt(np.maximum(1.0 - r2, 0.0))
    n = np.stack([x, y, z], -1)
    d = -2.0 * y[..., None] * n + np.array([0.0, 1.0, 0.0])  # reflect I = -Y about n
    return cubemap.normalize(d), r2 <= 1.0


def dir_to_angular(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = cubemap.normalize(d)
    r = np.arccos(np.clip(-d[..., 1], -1.0, 1.0)) / np.pi
    q = np.hypot(d[..., 0], d[..., 2])
    q = np.where(q > 0, q, 1.0)
    s, t = r * d[..., 0] / q, r * d[..., 2] / q
    return 0.5 * (s + 1.0), 0.5 * (1.0 - t)


def angular_to_dir(u: np.ndarray, v_top: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = 2.0 * np.asarray(u, np.float64) - 1.0
    t = 1.0 - 2.0 * np.asarray(v_top, np.float64)
    r = np.hypot(s, t)
    th = np.pi * np.minimum(r, 1.0)
    q = np.where(r > 0, r, 1.0)
    d = np.stack([np.sin(th) * s / q, -np.cos(th), np.sin(th) * t / q], -1)
    return d, r <= 1.0


# --- sampling -------------------------------------------------------------------------------

def sample_image(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear lookup, clamped at the borders, texel centres at (i + 0.5) / size."""
    img = np.asarray(img)  # gathered texels are promoted to float64; the image is not copied
    h, w = img.shape[:2]
    x = np.asarray(u) * w - 0.5
    y = np.asarray(v) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    xa = np.clip(x0, 0, w - 1).astype(np.int64)
    xb = np.clip(x0 + 1, 0, w - 1).astype(np.int64)
    ya = np.clip(y0, 0, h - 1).astype(np.int64)
    yb = np.clip(y0 + 1, 0, h - 1).astype(np.int64)
    return (img[ya, xa] * (1 - fx) + img[ya, xb] * fx) * (1 - fy) + (img[yb, xa] * (1 - fx) + img[yb, xb] * fx) * fy


def cross_faces(img: np.ndarray, layout: str) -> np.ndarray:
    """The six GL (Y-up) faces (6, f, f, c) cut out of a cross image."""
    h, w = img.shape[:2]
    cw, ch = ASPECT[layout]
    f = w // cw
    if f < 1 or f * cw != w or f * ch != h:
        raise ValueError(f"a {LABELS[layout]} needs a {cw}:{ch} image with square faces, got {w}x{h}")
    faces = []
    for k in range(6):
        c, r, rot = CROSS_CELLS[layout][k]
        tile = img[r * f:(r + 1) * f, c * f:(c + 1) * f]
        faces.append(tile[::-1, ::-1] if rot else tile)
    return np.stack(faces)


def faces_to_cross(faces: np.ndarray, layout: str) -> np.ndarray:
    """Inverse of :func:`cross_faces` (empty cells black)."""
    f = faces.shape[1]
    cw, ch = ASPECT[layout]
    out = np.zeros((ch * f, cw * f) + faces.shape[3:], faces.dtype)
    for k in range(6):
        c, r, rot = CROSS_CELLS[layout][k]
        out[r * f:(r + 1) * f, c * f:(c + 1) * f] = faces[k][::-1, ::-1] if rot else faces[k]
    return out


def latlong_size_for(layout: str, shape: tuple[int, ...]) -> tuple[int, int]:
    """(h, w) of the latlong a layout image converts to: about as dense as the source."""
    h, w = shape[:2]
    if layout in ("MIRROR_BALL", "ANGULAR"):
        side = max(w, h)
        return max(side, 1), max(2 * side, 2)
    if layout in ("VCROSS", "HCROSS"):
        f = w // ASPECT[layout][0]
        return max(2 * f, 1), max(4 * f, 2)
    raise ValueError(layout)


def to_latlong(img: np.ndarray, layout: str, size: tuple[int, int] | None = None,
               dtype=np.float64, strip_texels: int = 16384) -> np.ndarray:
    """Resample a probe image in ``layout`` (for FACES: the (6, f, f, c) faces) to a latlong
    (h, w, c) of ``dtype``: each latlong texel centre's direction is looked up in the source
    (bilinear; crosses and faces seamlessly across faces, cubemap.sample_cube). Computed
    about ``strip_texels`` output texels (whole rows) at a time, so the fp64 temporaries stay
    a few MB whatever the size, and the source is never copied to fp64."""
    if layout == "LATLONG":
        return np.asarray(img, dtype=dtype)
    img = np.asarray(img)
    if img.dtype not in (np.float32, np.float64):
        img = img.astype(np.float64)
    if layout == "FACES":
        f = img.shape[1]
        size = size or (2 * f, 4 * f)
        faces = img
    else:
        size = size or latlong_size_for(layout, img.shape)
        faces = cross_faces(img, layout) if layout in ("VCROSS", "HCROSS") else None
    h, w = size
    out = np.empty((h, w, img.shape[-1]), dtype)
    u = (np.arange(w) + 0.5) / w
    rows = max(1, strip_texels // w)
    for y0 in range(0, h, rows):
        y1 = min(y0 + rows, h)
        uu, vv = np.meshgrid(u, (np.arange(y0, y1) + 0.5) / h)
        d = cubemap.equirect_uv_to_dir(uu, vv)  # = cubemap.equirect_texel_dirs rows y0..y1
        if layout == "MIRROR_BALL":
            out[y0:y1] = sample_image(img, *dir_to_mirrorball(d))
        elif layout == "ANGULAR":
            out[y0:y1] = sample_image(img, *dir_to_angular(d))
        else:
            out[y0:y1] = cubemap.sample_cube(faces, blender_to_gl(d))
    return out


def from_latlong(latlong: np.ndarray, layout: str, size: int) -> np.ndarray:
    """Make a probe in ``layout`` from a latlong (tests, tools): ``size`` is the ball diameter
    or the face edge. FACES returns (6, size, size, c); pixels outside a ball are black."""
    ll = np.asarray(latlong, dtype=np.float64)
    c = (np.arange(size) + 0.5) / size
    uu, vv = np.meshgrid(c, c)
    if layout in ("MIRROR_BALL", "ANGULAR"):
        d, inside = (mirrorball_to_dir if layout == "MIRROR_BALL" else angular_to_dir)(uu, vv)
        return np.where(inside[..., None], cubemap.sample_equirect(ll, d), 0.0)
    faces = np.stack([cubemap.sample_equirect(ll, gl_to_blender(cubemap.normalize(cubemap.face_st_to_dir(k, uu, vv))))
                      for k in range(6)])
    if layout == "FACES":
        return faces
    return faces_to_cross(faces, layout)


# --- six face files -------------------------------------------------------------------------

def face_files(path: str) -> list[str] | None:
    """The six face paths (GL order) if ``path``'s name carries a face token, else None."""
    folder, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    for tokens in FACE_TOKENS:
        for tok in tokens:
            pat = re.compile(r"(^|[_\-. ])(" + re.escape(tok) + r")$", re.IGNORECASE)
            m = pat.search(stem)
            if m:
                base = stem[:m.start(2)]
                return [os.path.join(folder, base + t + ext) for t in tokens]
    return None


def detect(width: int, height: int, path: str = "") -> tuple[str | None, str]:
    """(layout or None, warning) from the aspect ratio (and a face token in the name)."""
    if path and width == height and face_files(path) and all(os.path.isfile(p) for p in face_files(path)):
        return "FACES", ""
    if width == 2 * height or (width == 1 and height == 1):
        return "LATLONG", ""
    if width == height:
        return "MIRROR_BALL", ("square probe taken as a mirror ball (Blender's convention); "
                               "set Probe Layout to Angular Map for a Debevec light probe")
    if 3 * width == 4 * height:
        return "HCROSS", ""
    if 4 * width == 3 * height:
        return "VCROSS", ""
    return None, ""
