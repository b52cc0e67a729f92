"""Evaluate keyframed F-curves at many frames at once, the way Blender does (numpy only).

This is a numpy port of Blender's keyframe evaluation (``fcurve_eval_keyframes`` in
``blenkernel/intern/fcurve.cc``): CONSTANT, LINEAR and BEZIER segments, constant or linear
extrapolation, the 0.0001-frame snapping to keys, and Blender's own cubic solver for Bezier
segments. The arithmetic Blender does in single precision is done in float32 here as well, so the
results agree with ``FCurve.evaluate`` to a few float32 ulps.

What is not ported is reported instead of guessed: every (curve, frame) pair that falls in a
segment this module cannot reproduce exactly (easing interpolations such as SINE, BACK or ELASTIC;
Bezier segments whose handles overlap in time or point backwards, where x(t) is not monotonic and
Blender takes whichever root its solver finds first) is flagged in a ``needs_fallback`` mask, and
the caller evaluates those pairs with ``FCurve.evaluate``.

This module must not import bpy: it is tested without Blender.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = [
    "INTERPOLATION_VALUES",
    "HANDLE_TYPE_VALUES",
    "EASING_VALUES",
    "CONSTANT",
    "LINEAR",
    "BEZIER",
    "CurveKeys",
    "evaluate_curve",
    "evaluate_curves",
    "keyed_frames_union",
]

# Integer values of the enums as ``foreach_get`` / ``foreach_set`` exchange them (Blender's DNA
# values, checked on 4.2 and 5.0). They are not the order of the enum items in the UI.
INTERPOLATION_VALUES = {
    "CONSTANT": 0, "LINEAR": 1, "BEZIER": 2, "BACK": 3, "BOUNCE": 4, "CIRC": 5, "CUBIC": 6,
    "ELASTIC": 7, "EXPO": 8, "QUAD": 9, "QUART": 10, "QUINT": 11, "SINE": 12,
}
HANDLE_TYPE_VALUES = {"FREE": 0, "AUTO": 1, "VECTOR": 2, "ALIGNED": 3, "AUTO_CLAMPED": 4}
EASING_VALUES = {"AUTO": 0, "EASE_IN": 1, "EASE_OUT": 2, "EASE_IN_OUT": 3}

CONSTANT = INTERPOLATION_VALUES["CONSTANT"]
LINEAR = INTERPOLATION_VALUES["LINEAR"]
BEZIER = INTERPOLATION_VALUES["BEZIER"]

# Blender's binary search treats a frame this close to a key as being on the key
# (BKE_fcurve_bezt_binarysearch_index_ex with threshold 0.0001 in fcurve_eval_keyframes_interpolate).
_KEY_SNAP_THRESHOLD = 0.0001
# Root acceptance window of Blender's solve_cubic (SMALL = -1e-10 and 1.000001f).
_ROOT_MIN = np.float32(-1.0e-10)
_ROOT_MAX = np.float32(1.000001)
_F32_EPSILON = np.float32(np.finfo(np.float32).eps)


@dataclass(frozen=True)
class CurveKeys:
    """The keyframes of one F-curve as arrays, in key order.

    Parameters
    ----------
    co : ndarray, shape (K, 2)
        (frame, value) of each key.
    handle_left, handle_right : ndarray, shape (K, 2)
        (frame, value) of each key's handles.
    interpolation : ndarray of int, shape (K,)
        Interpolation of the segment that starts at each key, as ``INTERPOLATION_VALUES``.
    linear_extrapolation : bool
        True when the curve's ``extrapolation`` is ``'LINEAR'``.
    handle_left_type, handle_right_type : ndarray of int, shape (K,), optional
        As ``HANDLE_TYPE_VALUES``. Not needed for evaluation.
    easing : ndarray of int, shape (K,), optional
        As ``EASING_VALUES``. Not needed for evaluation.
    selected : ndarray of bool, shape (K,), optional
        ``select_control_point`` of each key. Not needed for evaluation.
    """

    co: np.ndarray
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: np.ndarray
    linear_extrapolation: bool = False
    handle_left_type: Optional[np.ndarray] = None
    handle_right_type: Optional[np.ndarray] = None
    easing: Optional[np.ndarray] = None
    selected: Optional[np.ndarray] = None

    @property
    def key_count(self) -> int:
        return int(self.co.shape[0])

    @property
    def frames(self) -> np.ndarray:
        """Frames of the keys, shape (K,)."""
        return self.co[:, 0]

    @property
    def values(self) -> np.ndarray:
        """Values of the keys, shape (K,)."""
        return self.co[:, 1]


def evaluate_curve(curve: CurveKeys, frames) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate one curve at many frames.

    Parameters
    ----------
    curve : CurveKeys
    frames : array_like, shape (N,)

    Returns
    -------
    values : ndarray of float64, shape (N,)
        The curve's value at each frame; NaN where ``needs_fallback`` is True.
    needs_fallback : ndarray of bool, shape (N,)
        Frames this module cannot reproduce exactly (see the module docstring).
    """
    values, needs_fallback = evaluate_curves([curve], frames)
    return values[0], needs_fallback[0]


def evaluate_curves(curves: Sequence[CurveKeys], frames) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate several curves at the same frames, in one vectorized pass.

    Parameters
    ----------
    curves : sequence of CurveKeys, length C
        Keys sorted by frame (as ``FCurve.update()`` leaves them). A curve without keys evaluates
        to 0.0, as ``FCurve.evaluate`` does. A curve whose key frames are NaN or not increasing is
        flagged for fallback at every frame.
    frames : array_like, shape (N,)
        Frames to evaluate at. They are rounded to float32 first, as ``FCurve.evaluate`` does.

    Returns
    -------
    values : ndarray of float64, shape (C, N)
        NaN where ``needs_fallback`` is True.
    needs_fallback : ndarray of bool, shape (C, N)
    """
    frames32 = np.asarray(frames, dtype=np.float64).astype(np.float32).reshape(-1)
    curve_count, frame_count = len(curves), frames32.shape[0]
    values = np.zeros((curve_count, frame_count), dtype=np.float64)
    needs_fallback = np.zeros((curve_count, frame_count), dtype=bool)
    keyed = [i for i, curve in enumerate(curves) if curve.key_count > 0]
    if not keyed or frame_count == 0:
        return values, needs_fallback  # curves without keys stay 0.0, like FCurve.evaluate
    table = _SegmentTable([curves[i] for i in keyed])
    keyed_values, keyed_fallback = table.evaluate(frames32)
    values[keyed] = keyed_values
    needs_fallback[keyed] = keyed_fallback
    return values, needs_fallback


def keyed_frames_union(curves: Sequence[Optional[CurveKeys]]) -> np.ndarray:
    """Sorted unique frames keyed in any of the curves.

    Parameters
    ----------
    curves : sequence of CurveKeys or None

    Returns
    -------
    ndarray of float64, shape (M,)
    """
    parts = [np.asarray(c.co, dtype=np.float64)[:, 0] for c in curves if c is not None]
    if not parts:
        return np.zeros(0, dtype=np.float64)
    frames = np.concatenate(parts)
    return np.unique(frames[np.isfinite(frames)])


# Kinds of segment in _SegmentTable.
_LINE, _CUBIC, _QUADRATIC, _FALLBACK = 0, 1, 2, 3


class _SegmentTable:
    """Everything about each segment that does not depend on the frame, computed once.

    A curve with K keys has K + 1 *extended segments*, indexed by the number j of its keys at or
    before the frame (``searchsorted(..., side='right')``): j = 0 is before the first key, j = K at
    or after the last key, and 1 <= j < K the segment that starts at key j - 1. Per pair (curve,
    frame) there is then only a lookup and a few array operations; Blender's per-segment work
    (handle correction, the cubic's coefficients and what only depends on them) is done here.
    """

    def __init__(self, curves: Sequence[CurveKeys]):
        counts = np.array([c.key_count for c in curves], dtype=np.int64)
        self.curve_count = len(curves)
        self.key_frames = [np.asarray(c.co, dtype=np.float32)[:, 0] for c in curves]
        co = np.concatenate([np.asarray(c.co, dtype=np.float32) for c in curves])
        left = np.concatenate([np.asarray(c.handle_left, dtype=np.float32) for c in curves])
        right = np.concatenate([np.asarray(c.handle_right, dtype=np.float32) for c in curves])
        ipo = np.concatenate([np.asarray(c.interpolation, dtype=np.int64) for c in curves])
        linear_extrapolation = np.array([bool(c.linear_extrapolation) for c in curves])

        key_start = np.concatenate([[0], np.cumsum(counts)[:-1]])  # first key of each curve
        self.base = key_start + np.arange(self.curve_count)  # first extended segment of each curve
        total = int(counts.sum()) + self.curve_count
        curve_of_key = np.repeat(np.arange(self.curve_count), counts)
        first_key, last_key = key_start, key_start + counts - 1

        # Curves Blender must evaluate itself: NaN key frames, or keys not in increasing order.
        x, y = co[:, 0], co[:, 1]
        bad_key = ~np.isfinite(x)
        not_increasing = np.diff(x) <= 0
        not_increasing &= curve_of_key[1:] == curve_of_key[:-1]
        bad_key[1:] |= not_increasing
        bad_curve = np.zeros(self.curve_count, dtype=bool)
        np.logical_or.at(bad_curve, curve_of_key, bad_key)

        self.kind = np.full(total, _LINE, dtype=np.int8)
        self.x_start = np.zeros(total, dtype=np.float32)
        # Segments that are lines: value = change * (frame - x_start) / duration + line_value, all
        # in float32 and in that order, because that is how Blender rounds (duration 1 off the keys).
        self.line_value = np.zeros(total, dtype=np.float32)
        self.line_change = np.zeros(total, dtype=np.float32)
        self.line_duration = np.ones(total, dtype=np.float32)
        self.interior = np.zeros(total, dtype=bool)
        self.x_end = np.full(total, np.nan, dtype=np.float32)  # the key ending the segment, if any
        self.y_end = np.zeros(total, dtype=np.float32)

        # Before the first key and after the last: fcurve_eval_keyframes_extrapolate.
        before, after = self.base, self.base + counts
        for entry, end, neighbour, handles in ((before, first_key, first_key + 1, left),
                                               (after, last_key, last_key - 1, right)):
            self.x_start[entry] = x[end]
            self.line_value[entry] = y[end]
            slope = np.zeros(self.curve_count, dtype=np.float32)
            extrapolate = linear_extrapolation & (ipo[end] != CONSTANT)
            with np.errstate(divide="ignore", invalid="ignore"):
                # LINEAR end key: towards the neighbouring key (a single key has none: flat).
                lin = extrapolate & (ipo[end] == LINEAR) & (counts > 1)
                nb = np.where(lin, neighbour, end)
                span = x[nb] - x[end]
                slope = np.where(lin & (span != 0), (y[nb] - y[end]) / span, slope)
                # Any other interpolation (BEZIER and the easings): the outer handle's slope.
                other = extrapolate & (ipo[end] != LINEAR)
                span = x[end] - handles[end, 0]
                slope = np.where(other & (span != 0), (y[end] - handles[end, 1]) / span, slope)
            self.line_change[entry] = slope

        # Interior segments: from key i to key i + 1 of the same curve.
        start = np.nonzero(curve_of_key[:-1] == curve_of_key[1:])[0] if co.shape[0] > 1 else np.zeros(0, int)
        stop = start + 1
        entry = start + curve_of_key[start] + 1
        self.interior[entry] = True
        self.x_start[entry] = x[start]
        self.line_value[entry] = y[start]
        self.x_end[entry] = x[stop]
        self.y_end[entry] = y[stop]
        duration = x[stop] - x[start]
        seg_ipo = ipo[start]
        kind = np.full(start.shape[0], _FALLBACK, dtype=np.int8)  # the easings, unless below
        kind[(seg_ipo == CONSTANT) | (duration == 0)] = _LINE  # slope 0: the first key's value
        linear = (seg_ipo == LINEAR) & (duration != 0)
        kind[linear] = _LINE
        self.line_change[entry[linear]] = (y[stop] - y[start])[linear]
        self.line_duration[entry[linear]] = duration[linear]
        bezier = np.nonzero((seg_ipo == BEZIER) & (duration != 0))[0]
        kind[bezier] = self._prepare_bezier(entry[bezier], co, left, right, start[bezier], stop[bezier])
        self.kind[entry] = kind
        self.kind[np.repeat(bad_curve, counts + 1)] = _FALLBACK

    def _prepare_bezier(self, entry, co, left, right, start, stop):
        """Blender's per-segment Bezier work, in float32 like Blender; returns each segment's kind."""
        v1x, v1y = co[start, 0], co[start, 1]
        v2x, v2y = right[start, 0], right[start, 1]
        v3x, v3y = left[stop, 0], left[stop, 1]
        v4x, v4y = co[stop, 0], co[stop, 1]

        flat = ((np.abs(v1y - v4y) < _F32_EPSILON) & (np.abs(v2y - v3y) < _F32_EPSILON)
                & (np.abs(v3y - v4y) < _F32_EPSILON))

        # BKE_fcurve_correct_bezpart: each handle on its own is shortened to the segment's length.
        h1x, h1y = v1x - v2x, v1y - v2y
        h2x, h2y = v4x - v3x, v4y - v3y
        length = v4x - v1x
        len1, len2 = np.abs(h1x), np.abs(h2x)
        has_length = (len1 + len2) != 0
        shorten1 = has_length & (len1 > length)
        shorten2 = has_length & (len2 > length)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # where() drops those lanes
            fac1 = length / len1
            fac2 = length / len2
            v2x = np.where(shorten1, v1x - fac1 * h1x, v2x)
            v2y = np.where(shorten1, v1y - fac1 * h1y, v2y)
            v3x = np.where(shorten2, v4x - fac2 * h2x, v3x)
            v3y = np.where(shorten2, v4y - fac2 * h2y, v3y)

        # x(t) is monotonic when both handles point into the segment and do not cross in time.
        # Otherwise Blender takes the first root its solver happens to find: leave those to it.
        monotonic = (v2x >= v1x) & (v3x <= v4x) & (v2x <= v3x)

        # findzero's coefficients, in float32 as Blender computes them (c0 depends on the frame).
        c1 = (np.float32(3.0) * (v2x - v1x)).astype(np.float64)
        c2 = (np.float32(3.0) * (v1x - np.float32(2.0) * v2x + v3x)).astype(np.float64)
        c3 = (v4x - v1x + np.float32(3.0) * (v2x - v3x)).astype(np.float64)
        # What solve_cubic computes from them before it needs the frame (c3 != 0):
        # a = c2 / (3 c3), p = c1 / (3 c3) - a^2, q = (2 a^3 - a c1 / c3) / 2 + c0 / (2 c3).
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            a = c2 / c3 / 3.0
            b = c1 / c3
            p = b / 3.0 - a * a
            self._store(entry, cubic_a=a, cubic_q_base=(2.0 * a * a * a - a * b) / 2.0,
                        cubic_half_inv_c3=0.5 / c3, cubic_p3=p * p * p,
                        cubic_inv_sqrt_neg_p3=1.0 / np.sqrt(-(p * p * p)),
                        cubic_sqrt_neg_p=np.sqrt(-p), quad_c1=c1, quad_c2=c2)
        self._store(entry, x_first=v1x)
        # berekeny's coefficients of y(t), in float32.
        self._store(entry, y0=v1y, y1=np.float32(3.0) * (v2y - v1y),
                    y2=np.float32(3.0) * (v1y - np.float32(2.0) * v2y + v3y),
                    y3=v4y - v1y + np.float32(3.0) * (v2y - v3y))

        kind = np.where(c3 != 0.0, _CUBIC, _QUADRATIC).astype(np.int8)
        kind[~monotonic] = _FALLBACK
        kind[flat] = _LINE  # Blender's shortcut: the first key's value
        return kind

    def _store(self, entry, **arrays):
        total = self.kind.shape[0]
        for name, values in arrays.items():
            if not hasattr(self, name):
                setattr(self, name, np.zeros(total, dtype=values.dtype))
            getattr(self, name)[entry] = values

    def evaluate(self, frames32: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and fallback flags of every curve at every frame, shape (C, N) each."""
        frame_count = frames32.shape[0]
        entry = np.empty((self.curve_count, frame_count), dtype=np.int64)
        for c, key_frames in enumerate(self.key_frames):  # one O(N log K) call per curve
            entry[c] = np.searchsorted(key_frames, frames32, side="right")
        entry += self.base[:, None]
        entry = entry.ravel()
        f32 = np.broadcast_to(frames32, (self.curve_count, frame_count)).ravel()

        kind = self.kind[entry]
        from_start = f32 - self.x_start[entry]  # float32, as Blender's `time`
        values = (self.line_change[entry] * from_start / self.line_duration[entry]
                  + self.line_value[entry]).astype(np.float64)

        # On a key (Blender's 0.0001-frame binary-search threshold): that key's value, exactly.
        near_end = np.abs(f32 - self.x_end[entry]) <= _KEY_SNAP_THRESHOLD  # NaN x_end: False
        near_start = ~near_end & self.interior[entry] & (np.abs(from_start) <= _KEY_SNAP_THRESHOLD)
        on_key = near_end | near_start
        fallback = (kind == _FALLBACK) & ~on_key

        for solver, solver_kind in ((self._solve_cubic, _CUBIC), (self._solve_quadratic, _QUADRATIC)):
            pairs = np.nonzero((kind == solver_kind) & ~on_key)[0]
            if pairs.size:
                seg = entry[pairs]
                # findzero's c0 = q0 - x, a float32 difference in Blender.
                c0 = (self.x_first[seg] - f32[pairs]).astype(np.float64)
                t, found = solver(seg, c0)
                values[pairs] = self._y(seg, t.astype(np.float32))
                fallback[pairs[~found]] = True

        values[near_end] = self.y_end[entry[near_end]]
        values[near_start] = self.line_value[entry[near_start]]
        values[fallback] = np.nan
        shape = (self.curve_count, frame_count)
        return values.reshape(shape), fallback.reshape(shape)

    def _y(self, seg, t):
        """berekeny: y(t) in float32, as Blender evaluates it."""
        return (self.y0[seg] + t * self.y1[seg] + t * t * self.y2[seg]
                + t * t * t * self.y3[seg]).astype(np.float64)

    def _solve_cubic(self, seg, c0):
        """solve_cubic's c3 != 0 branch, with its per-segment parts taken from the table.

        Returns the first root Blender would accept (0.0 where none), shape (P,), and whether
        there was one. Each branch's transcendental functions run on its own pairs only.
        """
        a = self.cubic_a[seg]
        q = self.cubic_q_base[seg] + c0 * self.cubic_half_inv_c3[seg]
        d = q * q + self.cubic_p3[seg]
        root = np.empty_like(q)

        one = np.nonzero(d > 0.0)[0]  # one real root: Cardano
        if one.size:
            q_one = q[one]
            sqrt_d = np.sqrt(d[one])
            root[one] = np.cbrt(-q_one + sqrt_d) + np.cbrt(-q_one - sqrt_d) - a[one]

        three = np.nonzero(~(d > 0.0))[0]  # three real roots: trigonometric form, Blender's order
        if three.size:
            s3 = seg[three]
            a3 = a[three]
            with np.errstate(invalid="ignore"):
                phi = np.arccos(np.clip(-q[three] * self.cubic_inv_sqrt_neg_p3[s3], -1.0, 1.0))
                t = self.cubic_sqrt_neg_p[s3]
                cos_third = np.cos(phi / 3.0)
                q3 = np.sqrt(3.0 - 3.0 * cos_third * cos_third)
            r0 = 2.0 * t * cos_third - a3
            r1 = -t * (cos_third + q3) - a3
            r2 = -t * (cos_third - q3) - a3
            root[three] = np.where(_accepted(r0), r0, np.where(_accepted(r1), r1, r2))

        found = _accepted(root)
        return np.where(found, root, 0.0), found

    def _solve_quadratic(self, seg, c0):
        """solve_cubic when c3 == 0 (handles at exact thirds, for example): the general port."""
        zeros = np.zeros_like(c0)
        return _solve_cubic_first_root(c0, self.quad_c1[seg], self.quad_c2[seg], zeros)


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
