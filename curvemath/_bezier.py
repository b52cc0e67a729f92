"""Blender's Bezier segment maths in float32, as ``fcurve.cc`` does it: the handles' times corrected
(``BKE_fcurve_correct_bezpart``), the coefficients of x(t) and y(t), the kind of each segment as x(t)
decides it, Newton steps, and Blender's solver for the first root of the cubic (``solve_cubic``).
``curve_eval._SegmentTable`` builds its segments and solves its frames with these (numpy only).
"""

import numpy as np

# Kinds of segment in _SegmentTable. _LINEAR_X: a Bezier segment whose x(t) is a straight line but
# for float32 rounding (its handles sit at a third of the segment in time, as Blender's auto
# handles on F-curves and Rotation Doctor's Hermite keys do); t then needs no cubic formula.
_LINE, _CUBIC, _QUADRATIC, _FALLBACK, _LINEAR_X = 0, 1, 2, 3, 4
# x(t) = x0 + c1 t + c2 t^2 + c3 t^3 counts as a line when r = (|c2| + |c3|) / c1 <= this. Newton
# steps from t = (frame - x0) / c1 then converge at once: the first error is below 1.01 r, and
# each step leaves about 3 r times the square of the error before it, so one step is within 1e-8
# of the root for r <= 1e-3 and two for r <= 3e-2 (Blender rounds t to float32 after its solve).
# Handles at thirds give c2 and c3 of float32 rounding size, about 1e-7 of the frame number: so
# segments down to 0.03 frames long near frame 2000, 0.3 near frame 20000.
_LINEAR_X_NONLINEARITY = 3e-2
_ONE_NEWTON_STEP = 1e-3
_ROOT_MIN = np.float32(-1.0e-10)
_ROOT_MAX = np.float32(1.000001)


def _corrected_handles_x(v1x, v2x, v3x, v4x, is_bezier):
    """BKE_fcurve_correct_bezpart on the handles' times: each handle on its own is shortened to the
    segment's length (a handle longer than it has a length; Blender's test that one of them does is
    implied). Returns v2x and v3x (copies where changed) and, per handle, (positions, factors) of
    the shortened ones, for their values."""
    length = v4x - v1x
    len1, len2 = np.abs(v1x - v2x), np.abs(v4x - v3x)
    shorten1 = np.flatnonzero((len1 > length) & is_bezier)
    shorten2 = np.flatnonzero((len2 > length) & is_bezier)
    fac1 = length[shorten1] / len1[shorten1]
    fac2 = length[shorten2] / len2[shorten2]
    if shorten1.size:
        v2x = v2x.copy()
        v2x[shorten1] = v1x[shorten1] - fac1 * (v1x[shorten1] - v2x[shorten1])
    if shorten2.size:
        v3x = v3x.copy()
        v3x[shorten2] = v4x[shorten2] - fac2 * (v4x[shorten2] - v3x[shorten2])
    return v2x, v3x, length, ((shorten1, fac1), (shorten2, fac2))


def _x_coefficients(v1x, v2x, v3x, length):
    """findzero's coefficients c1, c2, c3 of x(t) = x0 + c1 t + c2 t^2 + c3 t^3, shape (3, n), in
    float32 as Blender computes them (c0 depends on the frame), worked out in place in the same order
    of operations. Kept as float32: the solvers take them as float64, which holds them exactly."""
    x_rows = np.empty((3, v1x.shape[0]), dtype=np.float32)
    c1, c2, c3 = x_rows  # views
    np.subtract(v2x, v1x, out=c1)
    c1 *= np.float32(3.0)  # 3 (v2x - v1x)
    np.multiply(np.float32(2.0), v2x, out=c2)
    np.subtract(v1x, c2, out=c2)
    c2 += v3x
    c2 *= np.float32(3.0)  # 3 (v1x - 2 v2x + v3x)
    np.subtract(v2x, v3x, out=c3)
    c3 *= np.float32(3.0)
    np.add(length, c3, out=c3)  # v4x - v1x + 3 (v2x - v3x)
    return x_rows


def _x_kinds(x_rows, v1x, v2x, v3x, v4x):
    """The kind of each segment as x(t) decides it (_CUBIC, _QUADRATIC, _LINEAR_X or _FALLBACK), and
    whether its linear solve needs two Newton steps."""
    c1, c2, c3 = x_rows
    # x(t) is monotonic when both handles point into the segment and do not cross in time.
    # Otherwise Blender takes the first root its solver happens to find: leave those to it.
    monotonic = (v2x >= v1x) & (v3x <= v4x) & (v2x <= v3x)
    nonlinearity = np.add(np.abs(c2), np.abs(c3), dtype=np.float64)  # |c2| + |c3|, in float64
    c1_64 = c1.astype(np.float64)
    two_steps = nonlinearity > _ONE_NEWTON_STEP * c1_64
    segment_kind = np.where(c3 != 0.0, np.int8(_CUBIC), np.int8(_QUADRATIC))
    # Handles at a third of the segment in time: x(t) is (nearly) the line x0 + c1 t.
    np.copyto(segment_kind, _LINEAR_X, where=nonlinearity <= _LINEAR_X_NONLINEARITY * c1_64)
    np.copyto(segment_kind, _FALLBACK, where=~monotonic)
    return segment_kind, two_steps


def _y_coefficients(v1y, v2y, v3y, v4y):
    """berekeny's coefficients of y(t), shape (4, n), in float32, worked out in place (in the same
    order of operations as 3 (v2y - v1y), 3 (v1y - 2 v2y + v3y), v4y - v1y + 3 (v2y - v3y)); and
    v4y - v1y, a new array."""
    y_rows = np.empty((4, v1y.shape[0]), dtype=np.float32)
    y0, y1, y2, y3 = y_rows  # views
    y0[:] = v1y
    np.subtract(v2y, v1y, out=y1)
    y1 *= np.float32(3.0)
    np.multiply(np.float32(2.0), v2y, out=y2)
    np.subtract(v1y, y2, out=y2)
    y2 += v3y
    y2 *= np.float32(3.0)
    np.subtract(v2y, v3y, out=y3)
    y3 *= np.float32(3.0)
    change = np.subtract(v4y, v1y)
    np.add(change, y3, out=y3)
    return y_rows, change


def _berekeny(y0, y1, y2, y3, t):
    """Blender's berekeny: y0 + t y1 + t^2 y2 + t^3 y3 in float32, evaluated in that order (t float32,
    broadcast against the coefficients). Works in place on y2 and y3: pass new arrays."""
    t2 = t * t
    y = t * y1  # each sum commutes exactly: the same as y0 + t * y1 + t2 * y2 + t2 * t * y3
    y += y0
    y2 *= t2
    y += y2
    y3 *= t2 * t
    y += y3
    return y


def _newton_step(t, c0, c1, c2, c3, d2, d3):
    """t - x(t) / x'(t) for x(t) = c0 + c1 t + c2 t^2 + c3 t^3 (d2 = 2 c2, d3 = 3 c3); t is reused."""
    value = c3 * t
    value += c2
    value *= t
    value += c1
    value *= t
    value += c0
    slope = d3 * t
    slope += d2
    slope *= t
    slope += c1
    value /= slope
    t -= value
    return t


def _accepted(root):
    """solve_cubic's test of a root: float32(root) in [-1e-10, 1.000001] (NaN fails)."""
    as_float = root.astype(np.float32)
    return (as_float >= _ROOT_MIN) & (as_float <= _ROOT_MAX)


def _cbrt_like_blender(d):
    """Blender's sqrt3d (the real cube root, sign kept); np.cbrt computes the same, rounded better."""
    return np.cbrt(d)


def _solve_cubic_first_root(c0, c1, c2, c3):
    """Vectorized port of Blender's ``solve_cubic`` returning its first accepted root.

    Solves c0 + c1 t + c2 t^2 + c3 t^3 = 0 case by case exactly as Blender does (Cardano /
    trigonometric / quadratic / linear) and keeps, in Blender's order, the first root r with
    float32(r) in [-1e-10, 1.000001].

    Parameters
    ----------
    c0, c1, c2, c3 : ndarray of float64, shape (P,)

    Returns
    -------
    root : ndarray of float64, shape (P,)
    found : ndarray of bool, shape (P,)
    """
    count = c0.shape[0]
    candidates = np.full((count, 3), np.nan, dtype=np.float64)

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cubic = c3 != 0.0
        a = c2 / c3 / 3.0
        b = c1 / c3
        c = c0 / c3
        p = b / 3.0 - a * a
        q = (2.0 * a * a * a - a * b + c) / 2.0
        d = q * q + p * p * p

        one = cubic & (d > 0.0)
        sqrt_d = np.sqrt(np.where(one, d, 0.0))
        candidates[one, 0] = (_cbrt_like_blender(-q + sqrt_d) + _cbrt_like_blender(-q - sqrt_d) - a)[one]

        double = cubic & (d == 0.0)
        t_double = _cbrt_like_blender(-q)
        candidates[double, 0] = (2.0 * t_double - a)[double]
        candidates[double, 1] = (-t_double - a)[double]

        three = cubic & (d < 0.0)
        phi = np.arccos(np.clip(-q / np.sqrt(-(p * p * p)), -1.0, 1.0))
        t_three = np.sqrt(-p)
        cos_third = np.cos(phi / 3.0)
        q_three = np.sqrt(3.0 - 3.0 * cos_third * cos_third)
        candidates[three, 0] = (2.0 * t_three * cos_third - a)[three]
        candidates[three, 1] = (-t_three * (cos_third + q_three) - a)[three]
        candidates[three, 2] = (-t_three * (cos_third - q_three) - a)[three]

        quadratic = ~cubic & (c2 != 0.0)
        disc = c1 * c1 - 4.0 * c2 * c0
        two_roots = quadratic & (disc > 0.0)
        sqrt_disc = np.sqrt(np.where(two_roots, disc, 0.0))
        candidates[two_roots, 0] = ((-c1 - sqrt_disc) / (2.0 * c2))[two_roots]
        candidates[two_roots, 1] = ((-c1 + sqrt_disc) / (2.0 * c2))[two_roots]
        touching = quadratic & (disc == 0.0)
        candidates[touching, 0] = (-c1 / (2.0 * c2))[touching]

        linear = ~cubic & (c2 == 0.0) & (c1 != 0.0)
        candidates[linear, 0] = (-c0 / c1)[linear]
        degenerate = ~cubic & (c2 == 0.0) & (c1 == 0.0) & (c0 == 0.0)
        candidates[degenerate, 0] = 0.0

    as_float = candidates.astype(np.float32)
    accepted = (as_float >= _ROOT_MIN) & (as_float <= _ROOT_MAX)  # NaN compares False
    found = accepted.any(axis=1)
    first = np.argmax(accepted, axis=1)
    root = candidates[np.arange(count), first]
    return np.where(found, root, 0.0), found
