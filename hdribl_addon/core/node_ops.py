"""The shader nodes' formulas in fp64: the twin of shaders/material/node_ops.glsl, evaluated per
pixel on numpy arrays by core/nodegraph.py. Pure numpy: no bpy, no gpu.

Every formula is Cycles' (Blender's intern/cycles sources, cited per function: kernel/svm/*.h
and util/math_base.h, util/color.h), so a graph means here what it means in Cycles. Floats are
(P,) arrays, colours and vectors (P, 3); the functions broadcast.

One deliberate difference from Cycles' CPU kernel: Power of 0 to a negative exponent is 0 (the
branch Cycles' own GPU kernels take in compatible_powf), not +inf, so no node graph makes an
infinite pixel; graph outputs are made finite once more at the end (core/nodegraph.py finite).
"""
from __future__ import annotations

import numpy as np

FLT_EPSILON = 1.1920928955078125e-07  # float.h, used by the Math node's Compare

# Rec. 709 luminance: Cycles' linear_rgb_to_gray with Blender's default colour configuration
LUMA = np.array([0.2126, 0.7152, 0.0722])


def _v(x):
    return np.asarray(x, np.float64)


def saturate(x):
    return np.clip(x, 0.0, 1.0)


def safe_divide(a, b):
    """util/math_base.h safe_divide: a / b, 0 where b = 0 (per component for vectors)."""
    a, b = np.broadcast_arrays(_v(a), _v(b))
    return np.divide(a, b, out=np.zeros(a.shape), where=b != 0.0)


def interp(a, b, t):
    """util/math_base.h interp: (1 - t) a + t b."""
    return (1.0 - t) * a + t * b


# --- colour spaces (util/color.h) -------------------------------------------------------------

def rgb_to_hsv(rgb):
    """util/color.h rgb_to_hsv: h in [0, 1), s = delta / max, v = max; grey (s = 0) has h = 0."""
    rgb = _v(rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    cmax, cmin = rgb.max(-1), rgb.min(-1)
    delta = cmax - cmin
    s = safe_divide(delta, cmax)
    c = (cmax[..., None] - rgb) / np.where(delta == 0.0, 1.0, delta)[..., None]
    h = np.where(r == cmax, c[..., 2] - c[..., 1], np.where(g == cmax, 2.0 + c[..., 0] - c[..., 2],
                                                             4.0 + c[..., 1] - c[..., 0])) / 6.0
    h = np.where(h < 0.0, h + 1.0, h)
    h = np.where(s != 0.0, h, 0.0)
    return np.stack([h, s, cmax], -1)


def hsv_to_rgb(hsv):
    """util/color.h hsv_to_rgb: the sextant i = floor(6 h) (h = 1 read as 0), cases 0-4 and
    every other i as the last one; s = 0 gives (v, v, v)."""
    hsv = _v(hsv)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    h = np.where(h == 1.0, 0.0, h) * 6.0
    i = np.floor(h)
    f = h - i
    p, q, t = v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f))
    cases = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v)]
    out = np.stack([v, p, q], -1)
    for k in range(4, -1, -1):
        out = np.where((i == k)[..., None], np.stack(cases[k], -1), out)
    return np.where((s != 0.0)[..., None], out, np.stack([v, v, v], -1))


def rgb_to_hsl(rgb):
    """util/color.h rgb_to_hsl."""
    rgb = _v(rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    cmax, cmin = rgb.max(-1), rgb.min(-1)
    light = np.minimum(1.0, (cmax + cmin) / 2.0)
    d = cmax - cmin
    grey = cmax == cmin
    dd = np.where(grey, 1.0, d)
    s = np.where(light > 0.5, d / np.where(grey, 1.0, 2.0 - cmax - cmin), d / np.where(grey, 1.0, cmax + cmin))
    h = np.where(cmax == r, (g - b) / dd + np.where(g < b, 6.0, 0.0),
                 np.where(cmax == g, (b - r) / dd + 2.0, (r - g) / dd + 4.0))
    return np.stack([np.where(grey, 0.0, h) / 6.0, np.where(grey, 0.0, s), light], -1)


def hsl_to_rgb(hsl):
    """util/color.h hsl_to_rgb."""
    hsl = _v(hsl)
    h, s, light = hsl[..., 0], hsl[..., 1], hsl[..., 2]
    nr = saturate(np.abs(h * 6.0 - 3.0) - 1.0)
    ng = saturate(2.0 - np.abs(h * 6.0 - 2.0))
    nb = saturate(2.0 - np.abs(h * 6.0 - 4.0))
    chroma = (1.0 - np.abs(2.0 * light - 1.0)) * s
    return np.stack([(c - 0.5) * chroma + light for c in (nr, ng, nb)], -1)


# --- Mix (kernel/svm/color_util.h svm_mix_*, kernel/svm/mix.h) --------------------------------

def _mix_burn(t, a, b):
    tmp = (1.0 - t) + t * b
    q = 1.0 - (1.0 - a) / np.where(tmp <= 0.0, 1.0, tmp)
    return np.where(tmp <= 0.0, 0.0, saturate(q))


def _mix_dodge(t, a, b):
    tmp = 1.0 - t * b
    q = a / np.where(tmp <= 0.0, 1.0, tmp)
    return np.where(a == 0.0, a, np.where(tmp <= 0.0, 1.0, np.minimum(q, 1.0)))


def _mix_overlay(t, a, b):
    tm = 1.0 - t
    return np.where(a < 0.5, a * (tm + 2.0 * t * b), 1.0 - (tm + 2.0 * t * (1.0 - b)) * (1.0 - a))


def _mix_divide(t, a, b):
    q = a / np.where(b == 0.0, 1.0, b)
    return np.where(b != 0.0, (1.0 - t) * a + t * q, a)


def _mix_hue(t, a, b):
    hsv2 = rgb_to_hsv(b)
    hsv = rgb_to_hsv(a)
    hsv[..., 0] = hsv2[..., 0]
    return np.where((hsv2[..., 1] != 0.0)[..., None], interp(a, hsv_to_rgb(hsv), t), a)


def _mix_saturation(t, a, b):
    hsv = rgb_to_hsv(a)
    hsv2 = rgb_to_hsv(b)
    s = hsv[..., 1].copy()
    hsv[..., 1] = (1.0 - t[..., 0]) * s + t[..., 0] * hsv2[..., 1]
    return np.where((s != 0.0)[..., None], hsv_to_rgb(hsv), a)


def _mix_value(t, a, b):
    hsv = rgb_to_hsv(a)
    hsv[..., 2] = (1.0 - t[..., 0]) * hsv[..., 2] + t[..., 0] * rgb_to_hsv(b)[..., 2]
    return hsv_to_rgb(hsv)


def _mix_color(t, a, b):
    hsv2 = rgb_to_hsv(b)
    hsv = rgb_to_hsv(a)
    hsv[..., :2] = hsv2[..., :2]
    return np.where((hsv2[..., 1] != 0.0)[..., None], interp(a, hsv_to_rgb(hsv), t), a)


def _mix_soft_light(t, a, b):
    scr = 1.0 - (1.0 - b) * (1.0 - a)
    return (1.0 - t) * a + t * ((1.0 - a) * b * a + a * scr)


# Blender's blend_type -> Cycles' svm_mix_* (a = the first colour, b = the second, t = factor)
MIX_BLENDS = {
    "MIX": lambda t, a, b: interp(a, b, t),
    "DARKEN": lambda t, a, b: interp(a, np.minimum(a, b), t),
    "MULTIPLY": lambda t, a, b: interp(a, a * b, t),
    "BURN": _mix_burn,
    "LIGHTEN": lambda t, a, b: interp(a, np.maximum(a, b), t),
    "SCREEN": lambda t, a, b: 1.0 - ((1.0 - t) + t * (1.0 - b)) * (1.0 - a),
    "DODGE": _mix_dodge,
    "ADD": lambda t, a, b: interp(a, a + b, t),
    "OVERLAY": _mix_overlay,
    "SOFT_LIGHT": _mix_soft_light,
    "LINEAR_LIGHT": lambda t, a, b: a + t * (2.0 * b - 1.0),
    "DIFFERENCE": lambda t, a, b: interp(a, np.abs(a - b), t),
    "EXCLUSION": lambda t, a, b: np.maximum(interp(a, a + b - 2.0 * a * b, t), 0.0),
    "SUBTRACT": lambda t, a, b: interp(a, a - b, t),
    "DIVIDE": _mix_divide,
    "HUE": _mix_hue,
    "SATURATION": _mix_saturation,
    "COLOR": _mix_color,
    "VALUE": _mix_value,
}


def mix_color(blend: str, t, a, b, clamp_factor: bool, clamp_result: bool):
    """The Mix node on colours (kernel/svm/mix.h svm_node_mix_color; the legacy MixRGB node is
    this with its factor always clamped, svm_node_mix / svm_mix_clamped_factor): the factor
    clamped to [0, 1] if asked, the blend, the result clamped to [0, 1] if asked."""
    t = _v(t)
    t = saturate(t) if clamp_factor else t
    out = MIX_BLENDS[blend](t[..., None], _v(a), _v(b))
    return saturate(out) if clamp_result else out


def mix_float(t, a, b, clamp_factor: bool):
    """svm_node_mix_float: a (1 - t) + b t."""
    t = saturate(_v(t)) if clamp_factor else _v(t)
    return _v(a) * (1.0 - t) + _v(b) * t


def mix_vector(t, a, b, clamp_factor: bool):
    """svm_node_mix_vector (a float factor, given as (…, 1)) and svm_node_mix_vector_non_uniform
    (a vector factor (…, 3)): a (1 - t) + b t."""
    t = _v(t)
    t = saturate(t) if clamp_factor else t
    return _v(a) * (1.0 - t) + _v(b) * t


# --- Math (kernel/svm/math_util.h svm_math, util/math_base.h) ---------------------------------

def _fmod(a, b):
    return np.where(b != 0.0, np.fmod(a, np.where(b == 0.0, 1.0, b)), 0.0)


def _wrap(value, vmax, vmin):
    """util/math_base.h wrapf(value, max, min)."""
    rng = vmax - vmin
    return np.where(rng != 0.0, value - rng * np.floor((value - vmin) / np.where(rng == 0.0, 1.0, rng)), vmin)


def _pingpong(a, b):
    """util/math_base.h pingpongf."""
    bb = np.where(b == 0.0, 1.0, b)
    x = (a - b) / (bb * 2.0)
    return np.where(b != 0.0, np.abs((x - np.floor(x)) * bb * 2.0 - b), 0.0)


def _smoothmin(a, b, k):
    """util/math_base.h smoothminf."""
    kk = np.where(k == 0.0, 1.0, k)
    h = np.maximum(k - np.abs(a - b), 0.0) / kk
    return np.where(k != 0.0, np.minimum(a, b) - h * h * h * k * (1.0 / 6.0), np.minimum(a, b))


def _powf(a, b):
    """util/math_base.h safe_powf: 0 for a negative base and a non-integer exponent; otherwise
    compatible_powf's GPU branch (x^0 = 1, 0^y = 0, (-x)^y = +-x^y by the parity of y)."""
    integer = b == np.round(b)
    neg = a < 0.0
    mag = np.power(np.abs(a), b, out=np.zeros(np.broadcast(a, b).shape), where=np.abs(a) > 0.0)
    odd = np.fmod(np.abs(b), 2.0) == 1.0
    out = np.where(neg, np.where(odd, -mag, mag), mag)
    out = np.where(neg & ~integer, 0.0, out)
    return np.where(b == 0.0, 1.0, np.where(a == 0.0, 0.0, out))


def _logf(a, b):
    """safe_logf: 0 unless both are positive, then safe_divide(log a, log b)."""
    ok = (a > 0.0) & (b > 0.0)
    la = np.log(np.where(ok, a, 1.0))
    lb = np.log(np.where(ok, b, 1.0))
    return np.where(ok, safe_divide(la, lb), 0.0)


def _sign(a):
    return np.sign(a)  # compatible_signf: 0 at 0, else -1 / 1


MATH = {
    "ADD": lambda a, b, c: a + b,
    "SUBTRACT": lambda a, b, c: a - b,
    "MULTIPLY": lambda a, b, c: a * b,
    "DIVIDE": lambda a, b, c: safe_divide(a, b),
    "MULTIPLY_ADD": lambda a, b, c: a * b + c,
    "POWER": lambda a, b, c: _powf(a, b),
    "LOGARITHM": lambda a, b, c: _logf(a, b),
    "SQRT": lambda a, b, c: np.sqrt(np.maximum(a, 0.0)),
    "INVERSE_SQRT": lambda a, b, c: np.where(a > 0.0, 1.0 / np.sqrt(np.where(a > 0.0, a, 1.0)), 0.0),
    "ABSOLUTE": lambda a, b, c: np.abs(a),
    "EXPONENT": lambda a, b, c: np.exp(np.minimum(a, 700.0)),
    "MINIMUM": lambda a, b, c: np.minimum(a, b),
    "MAXIMUM": lambda a, b, c: np.maximum(a, b),
    "LESS_THAN": lambda a, b, c: (a < b).astype(np.float64),
    "GREATER_THAN": lambda a, b, c: (a > b).astype(np.float64),
    "SIGN": lambda a, b, c: _sign(a),
    "COMPARE": lambda a, b, c: ((a == b) | (np.abs(a - b) <= np.maximum(c, FLT_EPSILON))).astype(np.float64),
    "SMOOTH_MIN": lambda a, b, c: _smoothmin(a, b, c),
    "SMOOTH_MAX": lambda a, b, c: -_smoothmin(-a, -b, c),
    "ROUND": lambda a, b, c: np.floor(a + 0.5),
    "FLOOR": lambda a, b, c: np.floor(a),
    "CEIL": lambda a, b, c: np.ceil(a),
    "TRUNC": lambda a, b, c: np.trunc(a),
    "FRACT": lambda a, b, c: a - np.floor(a),
    "MODULO": lambda a, b, c: _fmod(a, b),
    "FLOORED_MODULO": lambda a, b, c: np.where(b != 0.0, a - np.floor(safe_divide(a, b)) * b, 0.0),
    "WRAP": lambda a, b, c: _wrap(a, b, c),
    "SNAP": lambda a, b, c: np.floor(safe_divide(a, b)) * b,
    "PINGPONG": lambda a, b, c: _pingpong(a, b),
    "SINE": lambda a, b, c: np.sin(a),
    "COSINE": lambda a, b, c: np.cos(a),
    "TANGENT": lambda a, b, c: np.tan(a),
    "SINH": lambda a, b, c: np.sinh(np.clip(a, -700.0, 700.0)),
    "COSH": lambda a, b, c: np.cosh(np.clip(a, -700.0, 700.0)),
    "TANH": lambda a, b, c: np.tanh(a),
    "ARCSINE": lambda a, b, c: np.arcsin(np.clip(a, -1.0, 1.0)),
    "ARCCOSINE": lambda a, b, c: np.arccos(np.clip(a, -1.0, 1.0)),
    "ARCTANGENT": lambda a, b, c: np.arctan(a),
    "ARCTAN2": lambda a, b, c: np.arctan2(a, b),  # 0 at (0, 0), as compatible_atan2
    "RADIANS": lambda a, b, c: a * (np.pi / 180.0),
    "DEGREES": lambda a, b, c: a * (180.0 / np.pi),
}


def math(op: str, a, b, c, use_clamp: bool):
    """The Math node (svm_math), its result clamped to [0, 1] with Clamp on."""
    a, b, c = np.broadcast_arrays(_v(a), _v(b), _v(c))
    out = MATH[op](a, b, c)
    return saturate(out) if use_clamp else out


# --- Vector Math (svm_vector_math): (vector, value); the output an operation does not set is 0 --

def _length(a):
    return np.linalg.norm(a, axis=-1)


def _safe_normalize(a):
    n = _length(a)[..., None]
    return np.divide(a, n, out=np.zeros(np.broadcast(a, n).shape), where=n != 0.0)


def _project(a, b):
    bb = np.sum(b * b, -1)
    k = np.divide(np.sum(a * b, -1), bb, out=np.zeros(bb.shape), where=bb != 0.0)
    return k[..., None] * b


VECTOR_MATH = {  # op -> (vector or None, value or None) from (a, b, c, scale)
    "ADD": lambda a, b, c, s: (a + b, None),
    "SUBTRACT": lambda a, b, c, s: (a - b, None),
    "MULTIPLY": lambda a, b, c, s: (a * b, None),
    "DIVIDE": lambda a, b, c, s: (safe_divide(a, b), None),
    "MULTIPLY_ADD": lambda a, b, c, s: (a * b + c, None),
    "CROSS_PRODUCT": lambda a, b, c, s: (np.cross(a, b), None),
    "PROJECT": lambda a, b, c, s: (_project(a, b), None),
    "DOT_PRODUCT": lambda a, b, c, s: (None, np.sum(a * b, -1)),
    "DISTANCE": lambda a, b, c, s: (None, _length(a - b)),
    "LENGTH": lambda a, b, c, s: (None, _length(a)),
    "SCALE": lambda a, b, c, s: (a * s[..., None], None),
    "NORMALIZE": lambda a, b, c, s: (_safe_normalize(a), None),
    "ABSOLUTE": lambda a, b, c, s: (np.abs(a), None),
    "MINIMUM": lambda a, b, c, s: (np.minimum(a, b), None),
    "MAXIMUM": lambda a, b, c, s: (np.maximum(a, b), None),
    "FLOOR": lambda a, b, c, s: (np.floor(a), None),
    "CEIL": lambda a, b, c, s: (np.ceil(a), None),
    "FRACTION": lambda a, b, c, s: (a - np.floor(a), None),
    "MODULO": lambda a, b, c, s: (_fmod(a, b), None),
    "WRAP": lambda a, b, c, s: (_wrap(a, b, c), None),
    "SNAP": lambda a, b, c, s: (np.floor(safe_divide(a, b)) * b, None),
    "SINE": lambda a, b, c, s: (np.sin(a), None),
    "COSINE": lambda a, b, c, s: (np.cos(a), None),
    "TANGENT": lambda a, b, c, s: (np.tan(a), None),
}


def vector_math(op: str, a, b, c, scale):
    """The Vector Math node: (vector (P, 3), value (P,))."""
    a, b, c = np.broadcast_arrays(_v(a), _v(b), _v(c))
    s = np.broadcast_to(_v(scale), a.shape[:-1])
    vec, val = VECTOR_MATH[op](a, b, c, s)
    return (np.zeros(a.shape) if vec is None else vec), (np.zeros(a.shape[:-1]) if val is None else val)


# --- colour adjustments ------------------------------------------------------------------------

def invert(fac, color):
    """kernel/svm/invert.h: fac (1 - c) + (1 - fac) c per channel."""
    f = _v(fac)[..., None]
    c = _v(color)
    return f * (1.0 - c) + (1.0 - f) * c


def gamma(color, g):
    """kernel/svm/math_util.h svm_math_gamma_color: c^g where c > 0; gamma 0 gives white."""
    c = _v(color)
    g = np.broadcast_to(_v(g)[..., None], c.shape)
    powered = np.power(np.where(c > 0.0, c, 1.0), g)
    return np.where(g == 0.0, 1.0, np.where(c > 0.0, powered, c))


def bright_contrast(color, bright, contrast):
    """kernel/svm/color_util.h svm_brightness_contrast: max((1 + k) c + b - k / 2, 0)."""
    k = _v(contrast)[..., None]
    return np.maximum((1.0 + k) * _v(color) + (_v(bright)[..., None] - 0.5 * k), 0.0)


def hue_sat(hue, sat, val, fac, color):
    """kernel/svm/hsv.h svm_node_hsv: h = fract(h + hue + 0.5), s = saturate(s sat), v *= val,
    mixed with the input by fac, negatives clamped to 0."""
    c = _v(color)
    hsv = rgb_to_hsv(c)
    h = hsv[..., 0] + _v(hue) + 0.5
    hsv[..., 0] = h - np.floor(h)
    hsv[..., 1] = saturate(hsv[..., 1] * _v(sat))
    hsv[..., 2] = hsv[..., 2] * _v(val)
    f = _v(fac)[..., None]
    return np.maximum(f * hsv_to_rgb(hsv) + (1.0 - f) * c, 0.0)


def separate_color(mode: str, color):
    """kernel/svm/color_util.h svm_separate_color (RGB, HSV, HSL) -> three floats."""
    c = _v(color)
    c = rgb_to_hsv(c) if mode == "HSV" else rgb_to_hsl(c) if mode == "HSL" else c
    return c[..., 0], c[..., 1], c[..., 2]


def combine_color(mode: str, r, g, b):
    """svm_combine_color (RGB, HSV, HSL)."""
    c = np.stack(np.broadcast_arrays(_v(r), _v(g), _v(b)), -1)
    return hsv_to_rgb(c) if mode == "HSV" else hsl_to_rgb(c) if mode == "HSL" else c


# --- Clamp, Map Range (kernel/svm/clamp.h, kernel/svm/map_range.h) -----------------------------

def clamp(clamp_type: str, value, vmin, vmax):
    """svm_node_clamp: min(max(value, lo), hi); RANGE swaps lo and hi when min > max."""
    value, vmin, vmax = np.broadcast_arrays(_v(value), _v(vmin), _v(vmax))
    swap = (clamp_type == "RANGE") & (vmin > vmax)
    lo, hi = np.where(swap, vmax, vmin), np.where(swap, vmin, vmax)
    return np.minimum(np.maximum(value, lo), hi)


def _map_factor(kind: str, t, steps):
    if kind == "STEPPED":
        return np.where(steps > 0.0, np.floor(t * (steps + 1.0)) / np.where(steps > 0.0, steps, 1.0), 0.0)
    if kind == "SMOOTHSTEP":
        x = saturate(t)
        return (3.0 - 2.0 * x) * x * x
    if kind == "SMOOTHERSTEP":
        x = saturate(t)
        return x * x * x * (x * (x * 6.0 - 15.0) + 10.0)
    return t


def map_range(kind: str, use_clamp: bool, value, from_min, from_max, to_min, to_max, steps):
    """svm_node_map_range (floats): factor (value - from_min) / (from_max - from_min) by
    LINEAR / STEPPED / SMOOTHSTEP / SMOOTHERSTEP (the smooth ones clamp the factor, so a reversed
    source range needs no case), result to_min + factor (to_max - to_min), 0 for an empty
    source range; Clamp (Cycles' MapRangeNode::expand adds a RANGE Clamp node) on the result
    for LINEAR and STEPPED only."""
    value, from_min, from_max, to_min, to_max, steps = np.broadcast_arrays(
        *(_v(x) for x in (value, from_min, from_max, to_min, to_max, steps)))
    span = from_max - from_min
    t = (value - from_min) / np.where(span == 0.0, 1.0, span)
    out = np.where(span != 0.0, to_min + _map_factor(kind, t, steps) * (to_max - to_min), 0.0)
    if use_clamp and kind in ("LINEAR", "STEPPED"):
        out = clamp("RANGE", out, to_min, to_max)
    return out


def map_range_vector(kind: str, use_clamp: bool, value, from_min, from_max, to_min, to_max, steps):
    """svm_node_vector_map_range: per component, safe_divide for the factor (an empty source
    range gives to_min), Clamp for LINEAR and STEPPED only."""
    value, from_min, from_max, to_min, to_max, steps = np.broadcast_arrays(
        *(_v(x) for x in (value, from_min, from_max, to_min, to_max, steps)))
    t = safe_divide(value - from_min, from_max - from_min)
    out = to_min + _map_factor(kind, t, steps) * (to_max - to_min)
    if use_clamp and kind in ("LINEAR", "STEPPED"):
        out = clamp("RANGE", out, to_min, to_max)
    return out


# --- lookup tables: Color Ramp, RGB Curves (kernel/svm/ramp.h, ramp_util.h) --------------------

def ramp_lookup(table, f, interpolate: bool, extrapolate: bool):
    """rgb_ramp_lookup / float_ramp_lookup of a table (n, k): f in [0, 1] over its n entries,
    linear between them when ``interpolate``; outside [0, 1] the end value, or with
    ``extrapolate`` the end segment's slope continued. A NaN factor reads entry 0."""
    table = _v(table)
    n = table.shape[0]
    f = np.nan_to_num(_v(f), nan=0.0)
    x = saturate(f) * (n - 1)
    i = np.clip(np.floor(x).astype(np.int64), 0, n - 1)
    t = (x - i)[..., None]
    a = table[i]
    if interpolate:
        a = np.where(t > 0.0, (1.0 - t) * a + t * table[np.minimum(i + 1, n - 1)], a)
    if extrapolate:
        lo = table[0] + (table[0] - table[1]) * (-f)[..., None] * (n - 1)
        hi = table[n - 1] + (table[n - 1] - table[n - 2]) * (f - 1.0)[..., None] * (n - 1)
        a = np.where((f < 0.0)[..., None], lo, np.where((f > 1.0)[..., None], hi, a))
    return a


def color_ramp(table, fac, interpolate: bool):
    """svm_node_rgb_ramp: (colour, alpha) from the ramp's table (Cycles: 257 entries of
    ColorRamp.evaluate(i / 256), interpolated unless the ramp is CONSTANT, never extrapolated)."""
    rgba = ramp_lookup(table, fac, interpolate, False)
    return rgba[..., :3], rgba[..., 3]


def curve_rgb(table, min_x, max_x, extrapolate: bool, fac, color):
    """svm_node_curves: each channel through its column of the table (r, g, b per entry, over
    [min_x, max_x]; Cycles' curvemapping_color_to_array with the C curve applied first), mixed
    with the input by fac."""
    c = _v(color)
    rel = (c - min_x) / (max_x - min_x)
    out = np.stack([ramp_lookup(table, rel[..., k], True, extrapolate)[..., k] for k in range(3)], -1)
    f = _v(fac)[..., None]
    return (1.0 - f) * c + f * out


# --- Mapping (kernel/svm/mapping_util.h svm_mapping) -------------------------------------------

def euler_xyz(rotation):
    """Blender's XYZ Euler rotation Rz Ry Rx per pixel (Cycles euler_to_transform): (P, 3, 3)."""
    r = _v(rotation)
    cx, sx = np.cos(r[..., 0]), np.sin(r[..., 0])
    cy, sy = np.cos(r[..., 1]), np.sin(r[..., 1])
    cz, sz = np.cos(r[..., 2]), np.sin(r[..., 2])
    return np.stack([
        np.stack([cy * cz, sy * sx * cz - cx * sz, sy * cx * cz + sx * sz], -1),
        np.stack([cy * sz, sy * sx * sz + cx * cz, sy * cx * sz - sx * cz], -1),
        np.stack([-sy, cy * sx, cy * cx], -1)], -2)


def mapping(kind: str, vector, location, rotation, scale):
    """svm_mapping: POINT R (v s) + L, TEXTURE R^T (v - L) / s (safe divide), VECTOR R (v s),
    NORMAL safe_normalize(R (v / s))."""
    v, loc, rot, s = np.broadcast_arrays(*(_v(x) for x in (vector, location, rotation, scale)))
    r = euler_xyz(rot)
    if kind == "TEXTURE":
        return safe_divide(np.einsum("...ji,...j->...i", r, v - loc), s)
    if kind == "NORMAL":
        return _safe_normalize(np.einsum("...ij,...j->...i", r, safe_divide(v, s)))
    out = np.einsum("...ij,...j->...i", r, v * s)
    return out + loc if kind == "POINT" else out


def affine(matrix, vector, normalize: bool):
    """A constant Mapping as its 3 x 4 matrix [M | t] (core/textures.py mapping_matrix; NORMAL:
    normal_mapping_matrix): M v + t, normalised for NORMAL."""
    m = _v(matrix).reshape(3, 4)
    out = _v(vector) @ m[:, :3].T + m[:, 3]
    return _safe_normalize(out) if normalize else out


# --- conversions between socket types (kernel/svm/convert.h) -----------------------------------

def convert(src: str, dst: str, x):
    """A link between sockets of different types: colour -> float the luminance
    (linear_rgb_to_gray), vector -> float the average, float -> colour / vector (f, f, f),
    colour <-> vector unchanged."""
    x = _v(x)
    if src == dst or {src, dst} == {"COLOR", "VECTOR"}:
        return x
    if dst == "FLOAT":
        return x @ LUMA if src == "COLOR" else x.mean(-1)
    return np.repeat(x[..., None], 3, -1)
