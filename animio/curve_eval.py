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
    "PreparedCurves",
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
    values, needs_fallback = PreparedCurves(curves).evaluate(frames)
    return np.ascontiguousarray(values), np.ascontiguousarray(needs_fallback)


class PreparedCurves:
    """Curves made ready once for evaluation at many sets of frames.

    The per-segment work of :func:`evaluate_curves` (handle correction, the cubic's coefficients)
    is done here once; each :meth:`evaluate` then only looks segments up and solves for the frames.
    Holds copies of the key data only: it keeps working after the F-curves it was read from are gone.

    Parameters
    ----------
    curves : sequence of CurveKeys, length C
        As for :func:`evaluate_curves`.
    """

    def __init__(self, curves: Sequence[CurveKeys]):
        self.curve_count = len(curves)
        self._keyed = [i for i, curve in enumerate(curves) if curve.key_count > 0]
        self._table = _SegmentTable([curves[i] for i in self._keyed]) if self._keyed else None

    @property
    def may_need_fallback(self) -> bool:
        """Whether some segment is left to ``FCurve.evaluate`` (an easing, overlapping handles, ...).

        When False, :meth:`structural_fallback` is False everywhere; :meth:`evaluate` can then still
        flag a pair only if Blender's cubic solver finds no root there, which a monotonic segment
        does not give.
        """
        return self._table is not None and bool(np.any(self._table.kind == _FALLBACK))

    def evaluate(self, frames, *, frame_major: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Values and fallback flags at `frames`, as :func:`evaluate_curves` returns them.

        Parameters
        ----------
        frames : array_like, shape (N,)
        frame_major : bool
            Return arrays of shape (N, C) instead (one row per frame).

        Returns
        -------
        values : ndarray of float64, shape (C, N)
            NaN where ``needs_fallback`` is True. Either shape may be a transposed view (C-contiguous
            as (N, C) when every curve is keyed on the same frames, as (C, N) otherwise).
        needs_fallback : ndarray of bool, shape (C, N)
        """
        frames32 = np.asarray(frames, dtype=np.float64).astype(np.float32).reshape(-1)
        shape = (frames32.shape[0], self.curve_count)
        if self._table is None or frames32.shape[0] == 0:
            # curves without keys stay 0.0, like FCurve.evaluate
            values, needs_fallback = np.zeros(shape), np.zeros(shape, dtype=bool)
        elif len(self._keyed) == self.curve_count:
            values, needs_fallback = self._table.evaluate(frames32)
        else:
            values, needs_fallback = np.zeros(shape), np.zeros(shape, dtype=bool)
            values[:, self._keyed], needs_fallback[:, self._keyed] = self._table.evaluate(frames32)
        return (values, needs_fallback) if frame_major else (values.T, needs_fallback.T)

    def structural_fallback(self, frames) -> np.ndarray:
        """Which (curve, frame) pairs fall in a segment this module leaves to Blender, shape (C, N).

        The cheap part of :meth:`evaluate`: no value is computed. Use it to evaluate those pairs
        with ``FCurve.evaluate`` while the F-curves still exist.
        """
        frames32 = np.asarray(frames, dtype=np.float64).astype(np.float32).reshape(-1)
        mask = np.zeros((frames32.shape[0], self.curve_count), dtype=bool)
        if self.may_need_fallback and frames32.shape[0]:
            mask[:, self._keyed] = self._table.structural_fallback(frames32)
        return mask.T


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


class _SegmentTable:
    """Everything about each segment that does not depend on the frame, computed once.

    A curve with K keys has K + 1 *extended segments*, indexed by the number j of its keys at or
    before the frame (``searchsorted(..., side='right')``): j = 0 is before the first key, j = K at
    or after the last key, and 1 <= j < K the segment that starts at key j - 1. Per pair (curve,
    frame) there is then only a lookup and a few array operations; Blender's per-segment work
    (handle correction, the cubic's coefficients and what only depends on them) is done here.

    The keys are laid out *padded*: row base[c] is a placeholder and rows base[c] + 1 ... base[c] + K
    hold curve c's keys, so that extended segment j starts at row j and ends at row j + 1, and the
    work on all segments is done on contiguous slices (no gathers).
    """

    def __init__(self, curves: Sequence[CurveKeys]):
        counts = np.array([c.key_count for c in curves], dtype=np.int64)
        self.curve_count = curve_count = len(curves)
        key_start = np.concatenate([[0], np.cumsum(counts)[:-1]])  # first key of each curve
        self.base = base = key_start + np.arange(curve_count)  # first extended segment of each curve
        total = int(counts.sum()) + curve_count

        starts = (base + 1).tolist()

        same_count = curve_count > 0 and bool(np.all(counts == counts[0]))

        def padded(name, dtype):
            """The (frame, value) columns of one array of every curve, padded, as `dtype`."""
            columns = np.zeros((2, total + 1), dtype=dtype)
            if same_count:  # one block copy: rows (C, K + 1), the first of each the placeholder
                k = int(counts[0])
                block = columns[:, :total].reshape(2, curve_count, k + 1)
                block[:, :, 1:] = np.stack([np.asarray(getattr(curve, name)) for curve in curves]).transpose(2, 0, 1)
                return columns
            for first, curve in zip(starts, curves):  # slices: faster than a scatter
                columns[:, first:first + curve.key_count] = np.asarray(getattr(curve, name)).T
            return columns  # float32: rounded here, as Blender stores them

        px, py = padded("co", np.float32)
        pipo = np.zeros(total + 1, dtype=np.int64)
        if same_count:
            pipo[:total].reshape(curve_count, int(counts[0]) + 1)[:, 1:] = np.stack(
                [np.asarray(curve.interpolation) for curve in curves])
        else:
            for first, curve in zip(starts, curves):
                pipo[first:first + curve.key_count] = curve.interpolation
        # Handles shape only Bezier segments and the extrapolation past an end key that is neither
        # LINEAR nor CONSTANT: curves of LINEAR and CONSTANT keys alone (dense bakes) never read them.
        if np.any((pipo != LINEAR) & (pipo != CONSTANT)):
            plx, ply = padded("handle_left", np.float32)
            prx, pry = padded("handle_right", np.float32)
        else:
            plx, ply = prx, pry = px, py
        is_key = np.ones(total + 1, dtype=bool)
        is_key[base] = False
        is_key[total] = False
        # Curves keyed on the same frames (the channels of one rotation, often whole rigs) share
        # the search for each frame's segment and the test for frames on keys.
        self.key_frame_groups = []  # (key frames, indices of the curves keyed on them)
        if same_count:
            k = int(counts[0])
            frames_by_curve = px[:total].reshape(curve_count, k + 1)[:, 1:]
            if np.array_equal(frames_by_curve, np.broadcast_to(frames_by_curve[0], frames_by_curve.shape)):
                self.key_frame_groups.append((px[1:1 + k], list(range(curve_count))))
        for c, (b, k) in enumerate(zip(base.tolist(), counts.tolist())):
            if self.key_frame_groups and same_count and len(self.key_frame_groups[0][1]) == curve_count:
                break
            key_frames = px[b + 1:b + 1 + k]
            for group_frames, members in self.key_frame_groups:
                if group_frames.shape == key_frames.shape and np.array_equal(group_frames, key_frames):
                    members.append(c)
                    break
            else:
                self.key_frame_groups.append((key_frames, [c]))
        self.key_frame_groups = [(frames, np.array(members)) for frames, members in self.key_frame_groups]
        linear_extrapolation = np.array([bool(c.linear_extrapolation) for c in curves])

        # Curves Blender must evaluate itself: NaN key frames, or keys not in increasing order.
        interior = is_key[:-1] & is_key[1:]  # segment j runs from the key at row j to row j + 1
        with np.errstate(invalid="ignore"):
            bad_row = (is_key & ~np.isfinite(px))
            bad_row[1:] |= interior & ~(px[1:] > px[:-1])
        bad_curve = np.add.reduceat(bad_row[:-1], base) > 0 if curve_count else np.zeros(0, dtype=bool)

        # Segments that are lines: value = change * (frame - x_start) / duration + line_value, all
        # in float32 and in that order, because that is how Blender rounds (duration 1 off the keys).
        v1x, v1y, v4x, v4y = px[:-1], py[:-1], px[1:], py[1:]
        ipo = pipo[:-1]
        self.x_start = v1x.copy()
        self.line_value = v1y.copy()
        self.line_change = np.zeros(total, dtype=np.float32)
        self.line_duration = np.ones(total, dtype=np.float32)
        self.y_end = v4y.copy()
        # For frames on keys, pair by pair when curves are keyed on different frames: the key ending
        # an interior segment and the one starting it (NaN elsewhere).
        self.x_end = np.where(interior, v4x, np.float32(np.nan))
        self.snap_start = np.where(interior, v1x, np.float32(np.nan))

        # Interior segments: from key i to key i + 1 of the same curve.
        duration = v4x - v1x
        kind = np.full(total, _FALLBACK, dtype=np.int8)  # the easings, unless below
        kind[(ipo == CONSTANT) | (duration == 0)] = _LINE  # slope 0: the first key's value
        linear = interior & (ipo == LINEAR) & (duration != 0)
        kind[linear] = _LINE
        np.copyto(self.line_change, v4y - v1y, where=linear)
        np.copyto(self.line_duration, duration, where=linear)
        bezier = interior & (ipo == BEZIER) & (duration != 0)
        self._prepare_bezier(kind, bezier, v1x, v1y, prx[:-1], pry[:-1], plx[1:], ply[1:], v4x, v4y)

        # Before the first key and after the last: fcurve_eval_keyframes_extrapolate.
        first_key, last_key = base + 1, base + counts  # their rows
        before, after = base, base + counts
        for entry, end, neighbour, hx, hy in ((before, first_key, first_key + 1, plx, ply),
                                              (after, last_key, last_key - 1, prx, pry)):
            kind[entry] = _LINE
            self.x_start[entry] = px[end]
            self.line_value[entry] = py[end]
            self.line_duration[entry] = 1.0
            slope = np.zeros(curve_count, dtype=np.float32)
            extrapolate = linear_extrapolation & (pipo[end] != CONSTANT)
            with np.errstate(divide="ignore", invalid="ignore"):
                # LINEAR end key: towards the neighbouring key (a single key has none: flat).
                lin = extrapolate & (pipo[end] == LINEAR) & (counts > 1)
                nb = np.where(lin, neighbour, end)
                span = px[nb] - px[end]
                slope = np.where(lin & (span != 0), (py[nb] - py[end]) / span, slope)
                # Any other interpolation (BEZIER and the easings): the outer handle's slope.
                other = extrapolate & (pipo[end] != LINEAR)
                span = px[end] - hx[end]
                slope = np.where(other & (span != 0), (py[end] - hy[end]) / span, slope)
            self.line_change[entry] = slope
        if bad_curve.any():
            kind[np.repeat(bad_curve, counts + 1)] = _FALLBACK
        self.kind = kind
        self.all_lines = bool(np.all(kind == _LINE))
        # Curves keyed on the same frames whose Bezier segments have the same x(t) (handles at the
        # same times: auto handles, Hermite keys at thirds) share the solve for t at each frame.
        self.shared_x = False
        if (same_count and curve_count > 1 and len(self.key_frame_groups) == 1 and hasattr(self, "x_kind")
                and not bad_curve.any()):
            shape = (curve_count, int(counts[0]) + 1)
            x_kind = self.x_kind.reshape(shape)
            if np.array_equal(x_kind, np.broadcast_to(x_kind[:1], shape)):
                bezier_column = x_kind[0] >= 0  # other segments hold no x(t) of their own
                self.shared_x = all(
                    np.array_equal(rows, np.broadcast_to(rows[:1], rows.shape))
                    for rows in (a.reshape(shape)[:, bezier_column] for a in (
                        self.x_start, self.x_c1, self.x_c2, self.x_c3, self.x_two_steps)))

    def _prepare_bezier(self, kind, bezier, v1x, v1y, v2x, v2y, v3x, v3y, v4x, v4y):
        """Blender's per-segment Bezier work, in float32 like Blender, for the `bezier` segments.

        Sets their `kind`. Works on all segments at once (contiguous) when most are Bezier, else on
        those alone; the results of the others are not used.
        """
        total = kind.shape[0]
        selection = np.nonzero(bezier)[0]
        if selection.size == 0:
            return
        if selection.size * 2 < total:
            v1x, v1y, v2x, v2y, v3x, v3y, v4x, v4y = (
                v[selection] for v in (v1x, v1y, v2x, v2y, v3x, v3y, v4x, v4y))
            select = selection
        else:
            select = slice(None)

        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            # Blender's shortcut for flat segments (all four values within FLT_EPSILON): the first
            # key's value. Tested on the few candidates only.
            flat = np.nonzero(np.abs(v1y - v4y) < _F32_EPSILON)[0]
            flat = flat[(np.abs(v2y[flat] - v3y[flat]) < _F32_EPSILON) & (np.abs(v3y[flat] - v4y[flat]) < _F32_EPSILON)]

            # BKE_fcurve_correct_bezpart: each handle on its own is shortened to the segment's length
            # (a handle longer than it has a length; Blender's test that one of them does is implied).
            length = v4x - v1x
            len1, len2 = np.abs(v1x - v2x), np.abs(v4x - v3x)
            shorten1 = np.nonzero(len1 > length)[0]
            shorten2 = np.nonzero(len2 > length)[0]
            if shorten1.size:
                fac = length[shorten1] / len1[shorten1]
                v2x, v2y = v2x.copy(), v2y.copy()
                v2x[shorten1] = v1x[shorten1] - fac * (v1x[shorten1] - v2x[shorten1])
                v2y[shorten1] = v1y[shorten1] - fac * (v1y[shorten1] - v2y[shorten1])
            if shorten2.size:
                fac = length[shorten2] / len2[shorten2]
                v3x, v3y = v3x.copy(), v3y.copy()
                v3x[shorten2] = v4x[shorten2] - fac * (v4x[shorten2] - v3x[shorten2])
                v3y[shorten2] = v4y[shorten2] - fac * (v4y[shorten2] - v3y[shorten2])

            # x(t) is monotonic when both handles point into the segment and do not cross in time.
            # Otherwise Blender takes the first root its solver happens to find: leave those to it.
            monotonic = (v2x >= v1x) & (v3x <= v4x) & (v2x <= v3x)
            # findzero's coefficients, in float32 as Blender computes them (c0 depends on the frame).
            c1 = (np.float32(3.0) * (v2x - v1x)).astype(np.float64)
            c2 = (np.float32(3.0) * (v1x - np.float32(2.0) * v2x + v3x)).astype(np.float64)
            c3 = (v4x - v1x + np.float32(3.0) * (v2x - v3x)).astype(np.float64)
            nonlinearity = np.abs(c2) + np.abs(c3)
            self._store(select, total, x_c1=c1, x_c2=c2, x_c3=c3, x_d2=2.0 * c2, x_d3=3.0 * c3,
                        x_two_steps=nonlinearity > _ONE_NEWTON_STEP * c1)
            segment_kind = np.where(c3 != 0.0, _CUBIC, _QUADRATIC).astype(np.int8)
            # Handles at a third of the segment in time: x(t) is (nearly) the line x0 + c1 t.
            segment_kind[nonlinearity <= _LINEAR_X_NONLINEARITY * c1] = _LINEAR_X
            segment_kind[~monotonic] = _FALLBACK
            # What solve_cubic computes from them before it needs the frame (c3 != 0), for the
            # segments that need Cardano's formula:
            # a = c2 / (3 c3), p = c1 / (3 c3) - a^2, q = (2 a^3 - a c1 / c3) / 2 + c0 / (2 c3).
            cubic = np.nonzero(segment_kind == _CUBIC)[0]
            if cubic.size:
                c1, c2, c3 = c1[cubic], c2[cubic], c3[cubic]
                a = c2 / c3 / 3.0
                b = c1 / c3
                p = b / 3.0 - a * a
                self._store(np.arange(total)[select][cubic], total, cubic_a=a,
                            cubic_q_base=(2.0 * a * a * a - a * b) / 2.0, cubic_half_inv_c3=0.5 / c3,
                            cubic_p3=p * p * p, cubic_inv_sqrt_neg_p3=1.0 / np.sqrt(-(p * p * p)),
                            cubic_sqrt_neg_p=np.sqrt(-p))
            # berekeny's coefficients of y(t), in float32.
            self._store(select, total, y0=v1y, y1=np.float32(3.0) * (v2y - v1y),
                        y2=np.float32(3.0) * (v1y - np.float32(2.0) * v2y + v3y),
                        y3=v4y - v1y + np.float32(3.0) * (v2y - v3y))
        # The kind as x(t) alone decides it (before the flat shortcut, which depends on y).
        self.x_kind = np.full(total, -1, dtype=np.int8)
        if isinstance(select, slice):
            self.x_kind[bezier] = segment_kind[bezier]
        else:
            self.x_kind[select] = segment_kind
        segment_kind[flat] = _LINE  # Blender's shortcut: the first key's value
        if isinstance(select, slice):
            kind[bezier] = segment_kind[bezier]
        else:
            kind[select] = segment_kind

    def _store(self, select, total, **arrays):
        for name, values in arrays.items():
            if isinstance(select, slice):
                setattr(self, name, values)  # computed for every segment already
            else:
                array = np.zeros(total, dtype=values.dtype)
                array[select] = values
                setattr(self, name, array)

    def _entries(self, frames32: np.ndarray):
        """Every (curve, frame) pair, flattened: its extended segment, its frame, and whether the
        frame is on the key that ends (near_end) or else starts (near_start) an interior segment.

        Blender's binary search treats a frame within 0.0001 of a key as on it. When every curve is
        keyed on the same frames they share the search and the test, and the pairs are in frame-major
        order; otherwise in curve-major order. Returns (entry, frame, near_end, near_start, frame_major).
        """
        if len(self.key_frame_groups) == 1:
            key_frames, _ = self.key_frame_groups[0]
            j = np.searchsorted(key_frames, frames32, side="right")  # keys at or before each frame
            count = key_frames.shape[0]
            interior = (j >= 1) & (j < count)
            with np.errstate(invalid="ignore"):
                on_end = interior & (key_frames[np.minimum(j, count - 1)] - frames32 <= _KEY_SNAP_THRESHOLD)
                on_start = interior & ~on_end & (frames32 - key_frames[np.maximum(j - 1, 0)] <= _KEY_SNAP_THRESHOLD)
            return ((j[:, None] + self.base[None, :]).ravel(), np.repeat(frames32, self.curve_count),
                    np.repeat(on_end, self.curve_count), np.repeat(on_start, self.curve_count), True)
        entry = np.empty((self.curve_count, frames32.shape[0]), dtype=np.int64)
        for key_frames, members in self.key_frame_groups:
            entry[members] = np.searchsorted(key_frames, frames32, side="right") + self.base[members, None]
        entry = entry.ravel()
        f32 = np.tile(frames32, self.curve_count)
        near_end = np.abs(f32 - self.x_end[entry]) <= _KEY_SNAP_THRESHOLD  # NaN: not an interior segment
        near_start = ~near_end & (np.abs(f32 - self.snap_start[entry]) <= _KEY_SNAP_THRESHOLD)
        return entry, f32, near_end, near_start, False

    def _as_frame_major(self, flat, frame_major, frame_count):
        """A flat per-pair array from :meth:`_entries` as shape (N, C)."""
        return flat.reshape(frame_count, self.curve_count) if frame_major else \
            flat.reshape(self.curve_count, frame_count).T

    def structural_fallback(self, frames32: np.ndarray) -> np.ndarray:
        """Pairs in segments left to Blender (not on a key), shape (N, C)."""
        entry, _, near_end, near_start, frame_major = self._entries(frames32)
        fallback = (self.kind[entry] == _FALLBACK) & ~near_end & ~near_start
        return self._as_frame_major(fallback, frame_major, frames32.shape[0])

    def evaluate(self, frames32: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and fallback flags of every curve at every frame, shape (N, C) each (views)."""
        entry, f32, near_end, near_start, frame_major = self._entries(frames32)
        frame_count = frames32.shape[0]
        if self.all_lines:  # LINEAR and CONSTANT curves (dense bakes): the line formula, no dispatch
            values = (self.line_change[entry] * (f32 - self.x_start[entry]) / self.line_duration[entry]
                      + self.line_value[entry]).astype(np.float64)
            on_end = np.nonzero(near_end)[0]
            values[on_end] = self.y_end[entry[on_end]]
            on_start = np.nonzero(near_start)[0]
            values[on_start] = self.line_value[entry[on_start]]
            needs_fallback = np.zeros(entry.shape[0], dtype=bool)
            return (self._as_frame_major(values, frame_major, frame_count),
                    self._as_frame_major(needs_fallback, frame_major, frame_count))
        kind = self.kind[entry]
        values = np.empty(entry.shape[0], dtype=np.float64)

        # On a key: that key's value, exactly, and no solve. (Index arrays, not masks, from here:
        # numpy's masked indexing is slow on patterns such as every other frame.)
        off_key = ~(near_end | near_start)
        fallback = np.nonzero((kind == _FALLBACK) & off_key)[0]
        lines = np.nonzero(kind == _LINE)[0]
        if lines.size:
            seg = entry[lines]
            from_start = f32[lines] - self.x_start[seg]  # float32, as Blender's `time`
            values[lines] = self.line_change[seg] * from_start / self.line_duration[seg] + self.line_value[seg]
        unsolved = []
        for solver, solver_kind in ((self._solve_linear_x, _LINEAR_X), (self._solve_cubic, _CUBIC),
                                    (self._solve_quadratic, _QUADRATIC)):
            pairs = np.nonzero((kind == solver_kind) & off_key)[0]
            if pairs.size:
                seg = entry[pairs]
                if self.shared_x and frame_major:
                    # The same t for every curve at a frame: solved once per frame, on the first curve.
                    t, found = self._shared_solve(solver, solver_kind, entry, frames32, pairs)
                else:
                    # findzero's c0 = q0 - x, a float32 difference in Blender.
                    c0 = (self.x_start[seg] - f32[pairs]).astype(np.float64)
                    t, found = solver(seg, c0)
                values[pairs] = self._y(seg, t.astype(np.float32))
                unsolved.append(pairs[~found])

        on_end = np.nonzero(near_end)[0]
        values[on_end] = self.y_end[entry[on_end]]
        on_start = np.nonzero(near_start)[0]
        values[on_start] = self.line_value[entry[on_start]]
        fallback = np.concatenate([fallback] + unsolved)
        values[fallback] = np.nan
        needs_fallback = np.zeros(entry.shape[0], dtype=bool)
        needs_fallback[fallback] = True
        return (self._as_frame_major(values, frame_major, frame_count),
                self._as_frame_major(needs_fallback, frame_major, frame_count))

    def _shared_solve(self, solver, solver_kind, entry, frames32, pairs):
        """`solver`'s t and found for frame-major `pairs`, solved once per frame on the first curve
        (valid when every curve has the first one's x(t) in every segment: ``shared_x``)."""
        first_segment = entry[::self.curve_count]  # (N,): the first curve's segment at each frame
        frame_count = frames32.shape[0]
        t_by_frame = np.zeros(frame_count)
        found_by_frame = np.zeros(frame_count, dtype=bool)
        at = np.nonzero(self.x_kind[first_segment] == solver_kind)[0]
        if at.size:
            seg = first_segment[at]
            c0 = (self.x_start[seg] - frames32[at]).astype(np.float64)
            t_by_frame[at], found_by_frame[at] = solver(seg, c0)
        frame = pairs // self.curve_count
        return t_by_frame[frame], found_by_frame[frame]

    def _y(self, seg, t):
        """berekeny: y(t) in float32, as Blender evaluates it."""
        coefficients = getattr(self, "_y_rows", None)
        if coefficients is None:  # one gather of four float32 per pair beats four gathers
            coefficients = self._y_rows = np.stack([self.y0, self.y1, self.y2, self.y3], axis=1)
        y0, y1, y2, y3 = coefficients.take(seg, axis=0).T
        t2 = t * t
        return (y0 + t * y1 + t2 * y2 + t2 * t * y3).astype(np.float64)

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
        """solve_cubic when c3 == 0: the general port."""
        zeros = np.zeros_like(c0)
        return _solve_cubic_first_root(c0, self.x_c1[seg], self.x_c2[seg], zeros)

    def _solve_linear_x(self, seg, c0):
        """The root of Blender's cubic where x(t) is nearly a line: Newton from the line.

        The same cubic as solve_cubic's (the float32 coefficients), so the same root, within 1e-8
        (see _LINEAR_X_NONLINEARITY): one step, two where the segment needs them. Pairs whose root
        is outside [0, 1] take solve_cubic.
        """
        c1, c2, c3 = self.x_c1[seg], self.x_c2[seg], self.x_c3[seg]
        d2, d3 = self.x_d2[seg], self.x_d3[seg]
        t = _newton_step(-c0 / c1, c0, c1, c2, c3, d2, d3)
        again = np.nonzero(self.x_two_steps[seg])[0]
        if again.size:
            t[again] = _newton_step(t[again], c0[again], c1[again], c2[again], c3[again], d2[again], d3[again])
        found = _accepted(t)
        if not found.all():
            rest = np.nonzero(~found)[0]
            t[rest], found[rest] = _solve_cubic_first_root(c0[rest], c1[rest], c2[rest], c3[rest])
        return np.where(found, t, 0.0), found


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
