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
from typing import NamedTuple, Optional, Sequence

import numpy as np

from ..rotmath._blocks import CACHE_BLOCK_SAMPLES
# The segment kinds and the padded layout live beside this module (tests read _CUBIC, _LINEAR_X here).
from ._bezier import (_CUBIC, _FALLBACK, _LINE, _LINEAR_X, _QUADRATIC, _accepted, _berekeny, _corrected_handles_x,
                      _newton_step, _solve_cubic_first_root, _x_coefficients, _x_kinds, _y_coefficients)
from ._padding import _Layout, _PaddedKeys, _key_frame_groups, _padded, _padded_interpolations, _same_in_every_curve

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

# The key attributes a BACK (``back``) or ELASTIC (``amplitude``, ``period``) segment plays with.
EASING_PARAMETER_NAMES = ("back", "amplitude", "period")
INTERPOLATIONS_WITH_PARAMETERS = (INTERPOLATION_VALUES["BACK"], INTERPOLATION_VALUES["ELASTIC"])

CONSTANT = INTERPOLATION_VALUES["CONSTANT"]
LINEAR = INTERPOLATION_VALUES["LINEAR"]
BEZIER = INTERPOLATION_VALUES["BEZIER"]

# Blender's binary search treats a frame this close to a key as being on the key
# (BKE_fcurve_bezt_binarysearch_index_ex with threshold 0.0001 in fcurve_eval_keyframes_interpolate).
_KEY_SNAP_THRESHOLD = 0.0001
# Root acceptance window of Blender's solve_cubic (SMALL = -1e-10 and 1.000001f).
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
    easing_parameters : ndarray of float, shape (K, 3), optional
        ``back``, ``amplitude`` and ``period`` of each key: what a BACK or ELASTIC segment plays with
        (``FCurve.evaluate`` reads them; this module does not evaluate those segments). Read only where
        such a segment exists: ``keyframe_points.add()`` gives new keys zeros, not the defaults a key
        inserted in the UI gets, so a curve written again without them overshoots differently.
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
    easing_parameters: Optional[np.ndarray] = None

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
    is done once, here or (that of the Bezier segments) in the first :meth:`evaluate` with a frame in
    one; each :meth:`evaluate` then only looks segments up and solves for the frames.
    Holds copies of the key data only: it keeps working after the F-curves it was read from are gone.

    Parameters
    ----------
    curves : sequence of CurveKeys, length C
        As for :func:`evaluate_curves`.
    """

    def __init__(self, curves: Sequence[CurveKeys]):
        self.curve_count = len(curves)
        key_counts = [curve.key_count for curve in curves]
        self._keyed = [i for i, count in enumerate(key_counts) if count > 0]
        if len(self._keyed) < self.curve_count:
            curves, key_counts = [curves[i] for i in self._keyed], [key_counts[i] for i in self._keyed]
        self._table = _SegmentTable(curves, key_counts) if self._keyed else None

    @property
    def may_need_fallback(self) -> bool:
        """Whether some segment is left to ``FCurve.evaluate`` (an easing, overlapping handles, ...).

        When False, :meth:`structural_fallback` is False everywhere; :meth:`evaluate` can then still
        flag a pair only if Blender's cubic solver finds no root there, which a monotonic segment
        does not give.
        """
        return self._table is not None and self._table.has_fallback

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
    first = parts[0]
    if (len(first) and all(np.array_equal(first, part) for part in parts[1:]) and np.isfinite(first[[0, -1]]).all()
            and (first[1:] > first[:-1]).all()):
        return first.copy()  # every curve keyed on the same increasing frames (the rule): no sort
    frames = np.concatenate(parts)
    return np.unique(frames[np.isfinite(frames)])


class _BezierWork(NamedTuple):
    """What the Bezier segments' work needs, kept until a frame falls in one of them."""

    bezier: np.ndarray  # which extended segments are Bezier, shape (total,)
    keys: _PaddedKeys
    bad_curve: np.ndarray
    counts: np.ndarray


class _SegmentTable:
    """Everything about each segment that does not depend on the frame, computed once.

    A curve with K keys has K + 1 *extended segments*, indexed by the number j of its keys at or
    before the frame (``searchsorted(..., side='right')``): j = 0 is before the first key, j = K at
    or after the last key, and 1 <= j < K the segment that starts at key j - 1. Per pair (curve,
    frame) there is then only a lookup and a few array operations; Blender's per-segment work
    (handle correction, the cubic's coefficients and what only depends on them) is done here.

    The keys are laid out *padded*: row base[c] is a placeholder (a copy of the first key, 0 for
    the interpolations) and rows base[c] + 1 ... base[c] + K hold curve c's keys, so that extended
    segment j starts at row j and ends at row j + 1, and the work on all segments is done on
    contiguous slices (no gathers).

    What a pair reads together is stored together, one row per quantity and one column per segment
    (``take(seg, axis=1)`` gathers them in one pass, much faster than one gather per quantity):
    ``_line_rows`` (x_start, line_value, line_change, line_duration), ``_y_rows`` (berekeny's four
    coefficients), ``_x_rows`` (c1, c2, c3 of x(t)) and ``_cubic_rows`` (what solve_cubic computes
    before it needs the frame).
    """

    def __init__(self, curves: Sequence[CurveKeys], key_counts: Optional[Sequence[int]] = None):
        if key_counts is None:
            key_counts = [c.key_count for c in curves]
        layout = _Layout.of(key_counts)
        self.curve_count = len(curves)
        self.base = layout.base  # first extended segment of each curve
        keys = self._read_keys(curves, layout)
        is_key = np.ones(layout.total + 1, dtype=bool)
        is_key[layout.base] = False
        is_key[layout.total] = False
        interior = is_key[:-1] & is_key[1:]  # segment j runs from the key at row j to row j + 1
        # Curves keyed on the same frames (the channels of one rotation, often whole rigs) share
        # the search for each frame's segment and the test for frames on keys.
        self.key_frame_groups = _key_frame_groups(keys.px, layout.base, layout.counts, layout.same_count)
        bad_curve = self._bad_curves(keys.px, is_key, interior)
        kind, bezier = self._prepare_interior_segments(keys, interior, layout.total)
        self.period = int(layout.counts[0]) + 1 if layout.same_count else 0  # extended segments of each curve
        # The Bezier segments' own work waits until a frame falls in one (_prepare_bezier_segments):
        # curves are often evaluated at their keys alone. Until then their kind is _FALLBACK, and
        # what the work needs is kept (the padded copies of the keys).
        self.shared_x = False
        self._unprepared_bezier = _BezierWork(bezier, keys, bad_curve, layout.counts) \
            if bezier is not None and bezier.any() else None
        self._prepare_extrapolation(kind, keys, layout, np.array([bool(c.linear_extrapolation) for c in curves]))
        self._has_bad_curve = bool(bad_curve.any())
        if self._has_bad_curve:
            kind[np.repeat(bad_curve, layout.counts + 1)] = _FALLBACK
        self._kind = kind  # see the kind property
        self.all_lines = bool(np.all(kind == _LINE))
        self._has_fallback = bool(np.any(kind == _FALLBACK))

    def _read_keys(self, curves, layout) -> _PaddedKeys:
        """The keys of every curve, padded, in float32 (rounded here, as Blender stores them); the
        line table's first two rows are the padded keys themselves."""
        # Segments that are lines: value = change * (frame - x_start) / duration + line_value, all
        # in float32 and in that order, because that is how Blender rounds (duration 1 off the keys).
        # x_start and line_value are the keys' frames and values themselves (the first key's before
        # it: the placeholders), so the padded keys are the table's first two rows.
        line_rows = np.empty((4, layout.total + 1), dtype=np.float32)
        px, py = _padded(curves, "co", layout, line_rows[:2])
        self._line_rows = line_rows[:, :-1]
        self.x_start, self.line_value, self.line_change, self.line_duration = self._line_rows  # views
        pipo = _padded_interpolations(curves, layout)
        # Handles shape only Bezier segments and the extrapolation past an end key that is neither
        # LINEAR nor CONSTANT: curves of LINEAR and CONSTANT keys alone (dense bakes) never read them.
        lines_only = pipo.min() >= CONSTANT and pipo.max() <= LINEAR  # (CONSTANT is 0, LINEAR 1)
        if not lines_only:
            plx, ply = _padded(curves, "handle_left", layout)
            prx, pry = _padded(curves, "handle_right", layout)
        else:
            plx, ply = prx, pry = px, py
        return _PaddedKeys(px, py, plx, ply, prx, pry, pipo, bool(lines_only))

    def _bad_curves(self, px, is_key, interior) -> np.ndarray:
        """Curves Blender must evaluate itself, shape (C,) of bool: NaN key frames, or keys not in
        increasing order."""
        curve_count, base = self.curve_count, self.base
        if len(self.key_frame_groups) == 1 and curve_count > 1:
            # Several curves on the same frames (NaN frames would have split them): all bad or none.
            key_frames = self.key_frame_groups[0][0]
            return np.full(curve_count, not (np.isfinite(key_frames).all() and (key_frames[1:] > key_frames[:-1]).all()))
        with np.errstate(invalid="ignore"):
            bad_row = (is_key & ~np.isfinite(px))
            bad_row[1:] |= interior & ~(px[1:] > px[:-1])
        bad_curve = np.zeros(curve_count, dtype=bool)
        bad_curve[np.searchsorted(base, np.flatnonzero(bad_row[:-1]), side="right") - 1] = True  # their curves
        return bad_curve

    def _prepare_interior_segments(self, keys, interior, total):
        """The line table and the kinds of the segments between two keys of a curve; returns the
        kinds of every extended segment (the extrapolation's and the Bezier ones still to be set)
        and which segments are Bezier (None when no curve has a Bezier key)."""
        px, py = keys.px, keys.py
        v1x, v1y, v4x, v4y = px[:-1], py[:-1], px[1:], py[1:]
        ipo = keys.pipo[:-1]
        self.line_change.fill(0.0)
        self.y_end = v4y  # a view: py is not written to
        if len(self.key_frame_groups) > 1:
            # For frames on keys, pair by pair when curves are keyed on different frames: the key
            # ending an interior segment and the one starting it (NaN elsewhere).
            self.x_end = np.where(interior, v4x, np.float32(np.nan))
            self.snap_start = np.where(interior, v1x, np.float32(np.nan))

        with np.errstate(invalid="ignore"):  # (segments from a curve's last key to the next curve's)
            duration = np.subtract(v4x, v1x, out=self.line_duration)  # made 1 off the LINEAR segments below
        has_duration = duration != 0  # (NaN too)
        linear = interior & (ipo == LINEAR) & has_duration
        # LINE: CONSTANT and zero durations (slope 0: the first key's value) and LINEAR; FALLBACK:
        # the easings; Bezier segments get theirs in _prepare_bezier, the extrapolation later.
        if keys.lines_only:  # (the segments not interior are the extrapolation's)
            bezier = None
            kind = np.full(total, _LINE, dtype=np.int8)
        else:
            bezier = interior & (ipo == BEZIER) & has_duration
            kind = np.where((ipo == CONSTANT) | ~has_duration | linear, np.int8(_LINE), np.int8(_FALLBACK))
        np.subtract(v4y, v1y, out=self.line_change, where=linear)
        np.copyto(self.line_duration, np.float32(1.0), where=~linear)
        return kind, bezier

    def _prepare_extrapolation(self, kind, keys, layout, linear_extrapolation):
        """Before the first key and after the last, both ends of every curve at once:
        fcurve_eval_keyframes_extrapolate. Lines from the end key, flat or along a slope."""
        px, py, pipo = keys.px, keys.py, keys.pipo
        base, counts = layout.base, layout.counts
        first_key, last_key = base + 1, base + counts  # their rows
        entry = np.concatenate([base, last_key])  # the extended segments before and after the keys
        end = np.concatenate([first_key, last_key])  # their end keys
        neighbour = np.concatenate([first_key + 1, last_key - 1])
        handle_x = np.concatenate([keys.plx[first_key], keys.prx[last_key]])  # the outer handles
        handle_y = np.concatenate([keys.ply[first_key], keys.pry[last_key]])
        kind[entry] = _LINE  # (x_start and line_value: the end key's already, see above; duration 1)
        end_interpolation = pipo[end]
        extrapolate = np.tile(linear_extrapolation, 2) & (end_interpolation != CONSTANT)
        slope = np.zeros(2 * self.curve_count, dtype=np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            # LINEAR end key: towards the neighbouring key (a single key has none: flat).
            lin = extrapolate & (end_interpolation == LINEAR) & np.tile(counts > 1, 2)
            nb = np.where(lin, neighbour, end)
            span = px[nb] - px[end]
            slope = np.where(lin & (span != 0), (py[nb] - py[end]) / span, slope)
            # Any other interpolation (BEZIER and the easings): the outer handle's slope.
            other = extrapolate & (end_interpolation != LINEAR)
            span = px[end] - handle_x
            slope = np.where(other & (span != 0), (py[end] - handle_y) / span, slope)
        self.line_change[entry] = slope

    @property
    def kind(self) -> np.ndarray:
        """The kind of every extended segment (_LINE, _CUBIC, ...), shape (total,)."""
        self._prepare_bezier_segments()
        return self._kind

    @property
    def has_fallback(self) -> bool:
        """Whether some segment is left to Blender (_FALLBACK)."""
        self._prepare_bezier_segments()
        return self._has_fallback

    def _prepare_bezier_segments(self):
        """The Bezier segments' work (_prepare_bezier), once, when it is still to be done.

        Until then _kind holds _FALLBACK for them (the other segments' kinds are final): code that
        reads _kind, _has_fallback, all_lines or shared_x for a pair in a Bezier segment must call
        this first.
        """
        if self._unprepared_bezier is None:
            return
        bezier, keys, bad_curve, counts = self._unprepared_bezier
        self._unprepared_bezier = None
        kind, curve_count, period = self._kind, self.curve_count, self.period
        # Curves keyed on the same frames with their handles at the same times and the same
        # interpolations (auto handles, Hermite keys at thirds) have the same x(t) in every segment:
        # they share the solve for t at each frame, and x(t) is prepared on the first curve alone.
        self.shared_x = bool(
            period and curve_count > 1 and len(self.key_frame_groups) == 1 and not bad_curve.any()
            and all(_same_in_every_curve(a, curve_count, period) for a in (keys.pipo, keys.prx, keys.plx)))
        self._prepare_bezier(kind, bezier, keys, period if self.shared_x else 0)
        if bad_curve.any():
            kind[np.repeat(bad_curve, counts + 1)] = _FALLBACK
        self.all_lines = bool(np.all(kind == _LINE))
        self._has_fallback = bool(np.any(kind == _FALLBACK))

    def _prepare_bezier(self, kind, bezier, keys, shared_period):
        """Blender's per-segment Bezier work, in float32 like Blender, for the `bezier` segments.

        Segment i runs from the key at row i (v1; v2 its right handle) to the key at row i + 1 (v4;
        v3 its left handle). Sets the segments' `kind` and the tables of x(t) and y(t).

        The x(t) work covers the first `shared_period` segments alone when the curves share x(t)
        (``shared_x``: those are the first curve's, and the shared solve reads no other), else every
        segment. Either is done on all segments at once (contiguous slices) when most are Bezier,
        else on the Bezier ones alone; the results of the others are not used.
        """
        self.x_kind = None  # the first curve's kinds as x(t) alone decides them (shared_x only)
        self._y_rows = self._x_rows = self._cubic_rows = None
        px, plx, prx = keys.px, keys.plx, keys.prx
        x_size = shared_period or kind.shape[0]  # segments the x(t) tables cover
        x_bezier = bezier[:x_size]
        x_work = _rows_to_work_on(x_bezier)
        if x_work is None:
            return  # no Bezier segment
        v1x, v2x, v3x, v4x = (a[x_work] for a in (px[:x_size], prx[:x_size], plx[1:x_size + 1], px[1:x_size + 1]))
        is_bezier = x_bezier[x_work]  # all True unless working on every segment
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            v2x, v3x, length, shortened = _corrected_handles_x(v1x, v2x, v3x, v4x, is_bezier)
            x_rows = _x_coefficients(v1x, v2x, v3x, length)
            segment_kind, two_steps = _x_kinds(x_rows, v1x, v2x, v3x, v4x)
            # Whether _solve_linear_x ever takes a second step (handles at thirds far from frame 0).
            self._two_steps_anywhere = bool(np.any(two_steps & is_bezier))
            self._prepare_cubic_rows(x_rows, segment_kind, is_bezier, x_work, x_size)
        self._x_rows = _scattered(x_rows, x_work, x_size)
        self.x_c1, self.x_c2, _ = self._x_rows  # views (x_c3 is read through _x_rows)
        self.x_two_steps = _scattered(two_steps, x_work, x_size)
        flat = self._prepare_y(keys, bezier, x_work, shortened, shared_period)

        # The kinds as x(t) alone decides them, then Blender's flat shortcut (which depends on y).
        x_kind = _scattered(segment_kind, x_work, x_size, fill=-1)
        x_kind[~x_bezier] = -1
        if shared_period:
            self.x_kind = x_kind
            np.copyto(kind.reshape(self.curve_count, shared_period), x_kind, where=x_kind >= 0)
        else:
            np.copyto(kind, x_kind, where=bezier)
        kind[flat] = _LINE  # slope 0, duration 1: the first key's value

    def _prepare_cubic_rows(self, x_rows, segment_kind, is_bezier, x_work, x_size):
        """What solve_cubic computes from x(t)'s coefficients before it needs the frame (c3 != 0),
        for the segments that need Cardano's formula:
        a = c2 / (3 c3), p = c1 / (3 c3) - a^2, q = (2 a^3 - a c1 / c3) / 2 + c0 / (2 c3)."""
        cubic = np.flatnonzero((segment_kind == _CUBIC) & is_bezier)
        if not cubic.size:
            return
        c1, c2, c3 = (c.take(cubic).astype(np.float64) for c in x_rows)
        a = c2 / c3 / 3.0
        b = c1 / c3
        p = b / 3.0 - a * a
        self._cubic_rows = np.zeros((6, x_size))
        self._cubic_rows[:, _absolute(x_work, cubic)] = (
            a, (2.0 * a * a * a - a * b) / 2.0, 0.5 / c3, p * p * p, 1.0 / np.sqrt(-(p * p * p)), np.sqrt(-p))

    def _prepare_y(self, keys, bezier, x_work, shortened, shared_period):
        """The table of y(t) per curve (berekeny's coefficients), for the Bezier segments; returns the
        flat segments Blender evaluates as their first key's value.

        The shortened handles' values move by the same factors as their times (for shared x(t),
        those of the first curve's segment in every curve)."""
        py, ply, pry = keys.py, keys.ply, keys.pry
        v2y, v3y = pry[:-1], ply[1:]
        corrected = []
        for handle, (rows, fac), key_y in ((v2y, shortened[0], py[:-1]), (v3y, shortened[1], py[1:])):
            if rows.size:
                rows = _absolute(x_work, rows)
                if shared_period:
                    rows = (rows[None, :] + self.base[:, None]).ravel()
                    fac = np.tile(fac, self.curve_count)
                handle = handle.copy()
                with np.errstate(invalid="ignore", over="ignore"):
                    handle[rows] = key_y[rows] - fac * (key_y[rows] - handle[rows])
            corrected.append(handle)
        y_work = _rows_to_work_on(bezier)
        v1y, v4y = py[:-1][y_work], py[1:][y_work]
        v2y, v3y = corrected[0][y_work], corrected[1][y_work]
        with np.errstate(invalid="ignore", over="ignore"):
            y_rows, change = _y_coefficients(v1y, v2y, v3y, v4y)
            # Blender's shortcut for flat segments (all four values within FLT_EPSILON, its handles
            # as they were before the correction): the first key's value. Tested on few candidates.
            flat = np.flatnonzero(np.abs(change, out=change) < _F32_EPSILON)
            flat = flat[bezier[_absolute(y_work, flat)]]
            v2y_flat, v3y_flat = pry[:-1][_absolute(y_work, flat)], ply[1:][_absolute(y_work, flat)]
            flat = flat[(np.abs(v2y_flat - v3y_flat) < _F32_EPSILON) & (np.abs(v3y_flat - v4y[flat]) < _F32_EPSILON)]
        self._y_rows = _scattered(y_rows, y_work, bezier.shape[0])
        return _absolute(y_work, flat)

    def _entries(self, frames32: np.ndarray):
        """Every (curve, frame) pair, flattened: its extended segment, its frame, and whether the
        frame is on the key that ends (near_end) or else starts (near_start) an interior segment.

        Blender's binary search treats a frame within 0.0001 of a key as on it. When every curve is
        keyed on the same frames they share the search and the test, and the pairs are in frame-major
        order; otherwise in curve-major order. Returns (entry, frame, near_end, near_start, frame_major).
        """
        if len(self.key_frame_groups) == 1:
            j, on_end, on_start = self._frame_segments(frames32)
            return ((j[:, None] + self.base[None, :]).ravel(), np.repeat(frames32, self.curve_count),
                    np.repeat(on_end, self.curve_count), np.repeat(on_start, self.curve_count), True)
        entry = np.empty((self.curve_count, frames32.shape[0]), dtype=np.int64)
        for key_frames, members in self.key_frame_groups:
            entry[members] = np.searchsorted(key_frames, frames32, side="right") + self.base[members, None]
        entry = entry.ravel()
        f32 = np.tile(frames32, self.curve_count)
        near_end = np.abs(f32 - self.x_end.take(entry)) <= _KEY_SNAP_THRESHOLD  # NaN: not an interior segment
        near_start = ~near_end & (np.abs(f32 - self.snap_start.take(entry)) <= _KEY_SNAP_THRESHOLD)
        return entry, f32, near_end, near_start, False

    def _frame_segments(self, frames32):
        """For curves all keyed on the same frames: each frame's extended segment j (shape (N,)),
        and whether the frame is on the key that ends (on_end) or else starts (on_start) it."""
        key_frames, _ = self.key_frame_groups[0]
        j = np.searchsorted(key_frames, frames32, side="right")  # keys at or before each frame
        count = key_frames.shape[0]
        interior = (j >= 1) & (j < count)
        with np.errstate(invalid="ignore"):
            on_end = interior & (key_frames[np.minimum(j, count - 1)] - frames32 <= _KEY_SNAP_THRESHOLD)
            on_start = interior & ~on_end & (frames32 - key_frames[np.maximum(j - 1, 0)] <= _KEY_SNAP_THRESHOLD)
        return j, on_end, on_start

    def structural_fallback(self, frames32: np.ndarray) -> np.ndarray:
        """Pairs in segments left to Blender (not on a key), shape (N, C)."""
        entry, _, near_end, near_start, frame_major = self._entries(frames32)
        fallback = (self.kind[entry] == _FALLBACK) & ~near_end & ~near_start
        frame_count = frames32.shape[0]
        return fallback.reshape(frame_count, self.curve_count) if frame_major else \
            fallback.reshape(self.curve_count, frame_count).T

    def evaluate(self, frames32: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and fallback flags of every curve at every frame, shape (N, C) each (views).

        On a key: that key's value, exactly, and no solve; the other pairs by the kind of their
        segment.
        """
        if len(self.key_frame_groups) == 1:
            return self._evaluate_frame_major(frames32)
        entry, f32, near_end, near_start, _ = self._entries(frames32)
        values = np.empty(entry.shape[0], dtype=np.float64)
        needs_fallback = np.zeros(entry.shape[0], dtype=bool)
        on_end = np.flatnonzero(near_end)
        values[on_end] = self.y_end.take(entry.take(on_end))
        on_start = np.flatnonzero(near_start)
        values[on_start] = self.line_value.take(entry.take(on_start))
        off_key = np.flatnonzero(~(near_end | near_start))
        seg, pair_frames = entry.take(off_key), f32.take(off_key)
        if self._unprepared_bezier is not None and self._unprepared_bezier.bezier.take(seg).any():
            self._prepare_bezier_segments()
        if self.all_lines:  # LINEAR and CONSTANT curves (dense bakes): the line formula, no dispatch
            values[off_key] = self._line(seg, pair_frames)
        else:
            values[off_key], needs_fallback[off_key] = self._pair_values(seg, pair_frames, self._kind.take(seg))
        frame_count = frames32.shape[0]
        return (values.reshape(self.curve_count, frame_count).T,
                needs_fallback.reshape(self.curve_count, frame_count).T)

    def _by_curve(self, table):
        """A per-segment table of curves all keyed on the same frames as (..., C, K + 1): curve c's
        extended segment j at [..., c, j]."""
        return table.reshape(table.shape[:-1] + (self.curve_count, -1))

    def _pair_entries(self, table, seg):
        """For curves all keyed on the same frames: every curve's entries of per-segment `table`
        (last axis the segments) in extended segments `seg` (shape (R,)), one row per segment,
        shape (..., R, C), gathered pair by pair."""
        return table.take(seg[:, None] + self.base, axis=-1)

    def _row_blocks(self, table, seg):
        """For curves all keyed on the same frames: every curve's entries of per-segment `table`
        (last axis the segments) in extended segments `seg` (shape (R,)), block by block. Yields
        (at, rows): `at` indexes `seg` (a slice when `seg` is sorted, as it is for sorted frames,
        else an index array), `rows` (shape (..., number of seg[at], C), contiguous) has one row
        per segment seg[at].

        The blocks go in the order of the segments, so that each reads a few neighbouring segments
        of every curve: those columns of the table are laid out frame-major (a small transposed
        copy, in cache) and each row is then one copy. Blocks of frames sparser than the segments
        are gathered pair by pair. No large array is made: fresh memory costs page faults.
        """
        by_curve = self._by_curve(table)
        in_order = bool(np.all(seg[:-1] <= seg[1:]))
        order = None if in_order else np.argsort(seg, kind="stable")
        for block in _blocks(seg.shape[0], self.curve_count):
            at = block if in_order else order[block]
            block_seg = seg[at]
            first, last = int(block_seg[0]), int(block_seg[-1])
            if last - first < block_seg.shape[0]:
                columns = np.ascontiguousarray(np.swapaxes(by_curve[..., first:last + 1], -1, -2))
                yield at, columns.take(block_seg - first, axis=-2)
            else:
                yield at, self._pair_entries(table, block_seg)

    def _evaluate_frame_major(self, frames32):
        """:meth:`evaluate` for curves all keyed on the same frames: each frame is in the same
        extended segment j of every curve. Frames on keys take the keys' values, whole rows."""
        frame_count, curve_count = frames32.shape[0], self.curve_count
        j, on_end, on_start = self._frame_segments(frames32)
        if self._unprepared_bezier is not None and np.any(~(on_end | on_start) & (j >= 1) & (j < self.period - 1)):
            self._prepare_bezier_segments()  # a frame in an interior segment, on no key
        values = np.empty((frame_count, curve_count), dtype=np.float64)
        needs_fallback = np.zeros((frame_count, curve_count), dtype=bool)
        if self.all_lines:  # the frames on keys with the others: their values are in the line table
            self._frame_major_lines(values, None, j, frames32, on_end, on_start)
            return values, needs_fallback
        # Frames before the first key or after the last are LINE in every curve, unless some curve
        # has bad keys (then all of its segments are FALLBACK): the line formula alone.
        outside = np.zeros(frame_count, dtype=bool) if self._has_bad_curve else (j == 0) | (j == self.period - 1)
        if outside.any():
            self._frame_major_lines(values, np.flatnonzero(outside), j, frames32, on_end, on_start)
        off_key = np.flatnonzero(~(on_end | on_start | outside))
        if off_key.size:
            if self.shared_x:
                self._frame_major_shared_x(values, needs_fallback, off_key, j, frames32)
            else:
                self._frame_major_pairs(values, needs_fallback, off_key, j, frames32)
        for rows, on_key_values in ((on_end, self.y_end), (on_start, self.line_value)):
            rows = np.flatnonzero(rows)
            if rows.size:
                for at, key_values in self._row_blocks(on_key_values, j[rows]):
                    values[rows[at]] = key_values
        return values, needs_fallback

    def _frame_major_lines(self, values, rows, j, frames32, on_end, on_start):
        """The `rows` of `values` (frames; None: every frame) where every curve's segment is a line
        (always for curves of LINEAR and CONSTANT keys alone, dense bakes): the line formula of
        _line, no dispatch; frames on keys take the keys' values.

        The formula runs on the frames on keys too (their rows are replaced before the block is
        written: one pass over the values, in order), where it may overflow or divide 0 by 0: its
        warnings are silenced.
        """
        seg = j if rows is None else j[rows]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for at, (x_start, start_value, change, duration) in self._row_blocks(self._line_rows, seg):
                frames_at = at if rows is None else rows[at]
                value = np.subtract(frames32[frames_at, None], x_start, out=x_start)  # float32, as Blender's `time`
                value *= change  # change * (frame - x_start) (the product commutes exactly)
                value /= duration
                value += start_value
                # Frames on keys: the value of the key starting the segment (its line_value), or
                # of the key ending it.
                at_start = np.flatnonzero(on_start[frames_at])
                value[at_start] = start_value[at_start]
                at_end = np.flatnonzero(on_end[frames_at])
                if at_end.size:
                    value[at_end] = self._pair_entries(self.y_end, seg[at][at_end])
                values[frames_at] = value

    def _frame_major_shared_x(self, values, needs_fallback, off_key, j, frames32):
        """The `off_key` rows (frames in interior segments, on no key) of `values` and
        `needs_fallback` for curves sharing x(t) (``shared_x``): t is solved once per frame on the
        first curve's segment, y(t) for every curve at once, then the LINE pairs (flat segments)
        are put in.

        Every pair has its frame's x(t) kind (the first curve's) or is LINE (Blender's flat
        shortcut): kind alone tells which pairs the frame's t is for.
        """
        seg, frames = j[off_key], frames32[off_key]
        frame_x_kind = self.x_kind.take(seg)  # the first curve's extended segments are 0 ... K: j itself
        t_by_frame = np.zeros(seg.shape[0])
        found_by_frame = np.ones(seg.shape[0], dtype=bool)
        for solver, solver_kind in ((self._solve_linear_x, _LINEAR_X), (self._solve_cubic, _CUBIC),
                                    (self._solve_quadratic, _QUADRATIC)):
            at = np.flatnonzero(frame_x_kind == solver_kind)
            if at.size:
                c0 = (self.x_start.take(seg[at]) - frames[at]).astype(np.float64)  # a float32 difference
                t_by_frame[at], found_by_frame[at] = solver(seg[at], c0)
        # _berekeny's powers of t, in float32, once per frame: t, t * t, and that times t.
        t = t_by_frame.astype(np.float32)[:, None]
        t2 = t * t
        t3 = t2 * t
        # y(t) for every pair (the LINE pairs are replaced below; their tables' values are harmless
        # numbers), in _berekeny's order: t y1 + y0, + t^2 y2, + t^3 y3, block by block.
        with np.errstate(invalid="ignore", over="ignore"):
            for at, (y0, value, y2, y3) in self._row_blocks(self._y_rows, seg):
                value *= t[at]  # (the product commutes exactly)
                value += y0
                y2 *= t2[at]
                value += y2
                y3 *= t3[at]
                value += y3
                values[off_key[at]] = value
        # The LINE pairs, pair by pair, in the frames whose segment is LINE in some curve.
        with_line = np.flatnonzero((self._by_curve(self._kind) == _LINE).any(axis=0).take(seg))
        if with_line.size:
            at, curve = np.nonzero(self._pair_entries(self._kind, seg[with_line]) == _LINE)
            rows = off_key[with_line[at]]
            values[rows, curve] = self._line(self.base[curve] + j[rows], frames32[rows])
        if self._has_fallback:
            needs_fallback[off_key] = self._pair_entries(self._kind, seg) == _FALLBACK
        if not found_by_frame.all():  # the solver found no root: the frame's pairs of its kind
            unsolved = np.flatnonzero(~found_by_frame)
            needs_fallback[off_key[unsolved]] |= self._pair_entries(self._kind, seg[unsolved]) == frame_x_kind[unsolved, None]
        if (self._has_fallback or not found_by_frame.all()) and needs_fallback.any():
            values[needs_fallback] = np.nan

    def _frame_major_pairs(self, values, needs_fallback, off_key, j, frames32):
        """The `off_key` rows (frames on no key) of `values` and `needs_fallback` for curves keyed on
        the same frames that do not share x(t): pair by pair, taken in frame-major order (the
        results are the rows)."""
        seg = (j[off_key, None] + self.base).ravel()
        pair_values, pair_fallback = self._pair_values(seg, np.repeat(frames32[off_key], self.curve_count),
                                                       self._kind.take(seg))
        values[off_key] = pair_values.reshape(off_key.shape[0], self.curve_count)
        needs_fallback[off_key] = pair_fallback.reshape(off_key.shape[0], self.curve_count)

    def _pair_values(self, seg, pair_frames, kind):
        """Values (float64, NaN where Blender must evaluate) and fallback flags of pairs whose frame
        is on no key, pair by pair (flat arrays: their segments, frames and kinds), each solved on
        its own."""
        pair_count = seg.shape[0]
        values = np.empty(pair_count, dtype=np.float64)
        needs_fallback = kind == _FALLBACK if self._has_fallback else np.zeros(pair_count, dtype=bool)

        def pairs_of(segment_kind):
            """Index array of the pairs of that kind, or None when there is none; a slice when all are."""
            of_kind = kind == segment_kind
            count = np.count_nonzero(of_kind)
            return None if count == 0 else slice(None) if count == pair_count else np.flatnonzero(of_kind)

        lines = pairs_of(_LINE)
        if lines is not None:
            values[lines] = self._line(seg[lines], pair_frames[lines])
        for solver, solver_kind in ((self._solve_linear_x, _LINEAR_X), (self._solve_cubic, _CUBIC),
                                    (self._solve_quadratic, _QUADRATIC)):
            pairs = pairs_of(solver_kind)
            if pairs is None:
                continue
            pair_seg = seg[pairs]
            # findzero's c0 = q0 - x, a float32 difference in Blender.
            c0 = (self.x_start.take(pair_seg) - pair_frames[pairs]).astype(np.float64)
            t, found = solver(pair_seg, c0)
            values[pairs] = _berekeny(*self._y_rows.take(pair_seg, axis=1), t.astype(np.float32))
            if not found.all():
                unsolved = np.flatnonzero(~found)
                needs_fallback[unsolved if isinstance(pairs, slice) else pairs[unsolved]] = True
        if needs_fallback.any():
            values[needs_fallback] = np.nan
        return values, needs_fallback

    def _line(self, seg, frames):
        """A LINE segment's value: change * (frame - x_start) / duration + line_value, in float32."""
        x_start, start_value, change, duration = self._line_rows.take(seg, axis=1)
        from_start = frames - x_start  # float32, as Blender's `time`
        return change * from_start / duration + start_value

    def _solve_cubic(self, seg, c0):
        """solve_cubic's c3 != 0 branch, with its per-segment parts taken from the table.

        Returns the first root Blender would accept (0.0 where none), shape (P,), and whether
        there was one. Each branch's transcendental functions run on its own pairs only.
        """
        a, q_base, half_inv_c3, p3, inv_sqrt_neg_p3, sqrt_neg_p = self._cubic_rows.take(seg, axis=1)
        q = q_base + c0 * half_inv_c3
        d = q * q + p3
        root = np.empty_like(q)

        one = np.flatnonzero(d > 0.0)  # one real root: Cardano
        if one.size:
            q_one = q[one]
            sqrt_d = np.sqrt(d[one])
            root[one] = np.cbrt(-q_one + sqrt_d) + np.cbrt(-q_one - sqrt_d) - a[one]

        three = np.flatnonzero(~(d > 0.0))  # three real roots: trigonometric form, Blender's order
        if three.size:
            a3 = a[three]
            with np.errstate(invalid="ignore"):
                phi = np.arccos(np.clip(-q[three] * inv_sqrt_neg_p3[three], -1.0, 1.0))
                t = sqrt_neg_p[three]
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
        return _solve_cubic_first_root(c0, self.x_c1.take(seg).astype(np.float64),
                                       self.x_c2.take(seg).astype(np.float64), zeros)

    def _solve_linear_x(self, seg, c0):
        """The root of Blender's cubic where x(t) is nearly a line: Newton from the line.

        The same cubic as solve_cubic's (the float32 coefficients), so the same root, within 1e-8
        (see _LINEAR_X_NONLINEARITY): one step, two where the segment needs them. Pairs whose root
        is outside [0, 1] take solve_cubic.
        """
        c1, c2, c3 = self._x_rows.take(seg, axis=1).astype(np.float64)
        d2, d3 = 2.0 * c2, 3.0 * c3
        t = _newton_step(-c0 / c1, c0, c1, c2, c3, d2, d3)
        if self._two_steps_anywhere:
            again = np.flatnonzero(self.x_two_steps.take(seg))
            if again.size:
                t[again] = _newton_step(t[again], c0[again], c1[again], c2[again], c3[again], d2[again], d3[again])
        found = _accepted(t)
        if not found.all():
            rest = np.flatnonzero(~found)
            t[rest], found[rest] = _solve_cubic_first_root(c0[rest], c1[rest], c2[rest], c3[rest])
        return np.where(found, t, 0.0), found


# Pairs worked on at once in frame-major evaluation: a block's few temporaries (float32) stay in the
# L2 cache, and the loop's overhead is small.
_BLOCK_PAIRS = CACHE_BLOCK_SAMPLES


def _blocks(row_count, curve_count):
    """Slices of `row_count` rows of `curve_count` pairs each, about _BLOCK_PAIRS pairs a slice."""
    step = max(1, _BLOCK_PAIRS // max(curve_count, 1))
    return [slice(start, min(start + step, row_count)) for start in range(0, row_count, step)]


def _rows_to_work_on(selected):
    """Where to do per-segment work for the `selected` segments: slice(None) (every segment, on
    contiguous slices) when most are selected, else their indices; None when none is."""
    count = np.count_nonzero(selected)
    if count == 0:
        return None
    return slice(None) if count * 2 >= selected.shape[0] else np.flatnonzero(selected)


def _absolute(work, positions):
    """Segment indices of `positions` in the arrays worked on with `work` (see _rows_to_work_on)."""
    return positions if isinstance(work, slice) else work[positions]


def _scattered(values, work, size, fill=0):
    """Per-segment `values` (last axis) worked out on `work`, as a table of all `size` segments."""
    if isinstance(work, slice):
        return values
    table = np.full(values.shape[:-1] + (size,), fill, dtype=values.dtype)
    table[..., work] = values
    return table
