"""Curves keyed on the same frames whose segments are all Bezier with the same handle times, evaluated as
Blender evaluates them, in one pass for all of them.

What a conversion writes (``conversion.bezier_block``: keys at shared frames, handles a third of the way
to the neighbouring key in time) is this case. Every curve's x(t) is then the same, so t is solved once
per frame (``_bezier``'s Newton steps from the line, Blender's float32 coefficients) and y(t) is
Blender's ``berekeny`` for every curve at once, without the per-curve segment tables of
``curve_eval.PreparedCurves`` (which gives the same numbers for any curve). Anything else (frames
outside the keys, handles Blender would correct, a segment whose x(t) is not nearly a line, a root the
steps do not find) is left to that evaluator: :func:`evaluate_shared_bezier` returns None.
"""

from typing import Optional

import numpy as np

from ._bezier import (_LINEAR_X, _accepted, _berekeny, _newton_step, _x_coefficients, _x_kinds,
                      _y_coefficients)

# Blender's binary search treats a frame this close to a key as on it (as curve_eval's).
_KEY_SNAP_THRESHOLD = 0.0001
_F32_EPSILON = np.float32(np.finfo(np.float32).eps)


def evaluate_shared_bezier(frames, co, handle_left, handle_right) -> Optional[np.ndarray]:
    """The values at `frames` of M curves keyed on the same K frames with the same handle times, every
    segment Bezier (the caller checks the interpolations), or None where this does not apply.

    Parameters
    ----------
    frames : array_like, shape (N,)
        Rounded to float32 first, as Blender evaluates.
    co, handle_left, handle_right : array_like, shape (M, K, 2)
        The keys as Blender holds them (float32 numbers).

    Returns
    -------
    ndarray of float64, shape (N, M), or None
    """
    co, left, right = (np.asarray(array, dtype=np.float32) for array in (co, handle_left, handle_right))
    frames32 = np.asarray(frames, dtype=np.float64).astype(np.float32).reshape(-1)
    key_frames, left_x, right_x = co[0, :, 0], left[0, :, 0], right[0, :, 0]
    if (co.shape[1] < 2 or not len(frames32) or not (frames32.min() >= key_frames[0])
            or not (frames32.max() <= key_frames[-1]) or not _same_times(co, left, right)):
        return None
    v1x, v2x, v3x, v4x = key_frames[:-1], right_x[:-1], left_x[1:], key_frames[1:]
    length = v4x - v1x
    if (np.abs(v1x - v2x) > length).any() or (np.abs(v4x - v3x) > length).any():
        return None  # handles Blender shortens (BKE_fcurve_correct_bezpart)
    x_rows = _x_coefficients(v1x, v2x, v3x, length)
    kind, two_steps = _x_kinds(x_rows, v1x, v2x, v3x, v4x)
    if (kind != _LINEAR_X).any():
        return None
    segment, on_key = _segments(key_frames, frames32)
    # Key-major values (K, M): a frame's row of every curve is one contiguous gather.
    key_values, left_values, right_values = (np.ascontiguousarray(array[:, :, 1].T) for array in (co, left, right))
    values = np.empty((len(frames32), co.shape[0]))
    for column, key in enumerate((segment, segment + 1)):  # frames on a key: its value
        at = np.flatnonzero(on_key[:, column])
        values[at] = key_values.take(key[at], axis=0)
    off_key = np.flatnonzero(~on_key.any(axis=1))
    if off_key.size and not _fill_between_keys(values, off_key, segment, frames32, key_frames, x_rows, two_steps,
                                               (key_values, left_values, right_values)):
        return None
    return values


def _same_times(co, left, right) -> bool:
    """Whether every curve has the first curve's key and handle times."""
    return all(bool((array[:, :, 0] == array[:1, :, 0]).all()) for array in (co, left, right))


def _segments(key_frames, frames32):
    """Per frame, the segment it is in (0 ... K - 2) and whether it is on that segment's first key or its
    last (shape (N, 2)), as Blender's search with its threshold decides (frames within the keys)."""
    count = len(key_frames)
    j = np.searchsorted(key_frames, frames32, side="right")  # keys at or before each frame
    segment = np.clip(j - 1, 0, count - 2)
    near_end = key_frames[segment + 1] - frames32 <= _KEY_SNAP_THRESHOLD  # (float32 differences, as Blender's)
    near_start = ~near_end & (frames32 - key_frames[segment] <= _KEY_SNAP_THRESHOLD)
    return segment, np.stack([near_start, near_end], axis=1)


def _fill_between_keys(values, rows, segment, frames32, key_frames, x_rows, two_steps, key_major) -> bool:
    """`values` at the frames `rows` (on no key): t solved once per frame, y(t) of every curve (from the
    key-major values of the keys and their left and right handles); False where the steps find no root
    Blender accepts."""
    seg = segment[rows]
    c1, c2, c3 = (row.take(seg).astype(np.float64) for row in x_rows)
    c0 = (key_frames.take(seg) - frames32[rows]).astype(np.float64)  # findzero's c0, a float32 difference
    t = _newton_step(-c0 / c1, c0, c1, c2, c3, 2.0 * c2, 3.0 * c3)
    again = np.flatnonzero(two_steps.take(seg))
    if again.size:
        t[again] = _newton_step(t[again], c0[again], c1[again], c2[again], c3[again], 2.0 * c2[again],
                                3.0 * c3[again])
    if not _accepted(t).all():
        return False
    # y(t) of each curve's segment, frame-major: (segments, curves) rows gathered by frame.
    key_values, left_values, right_values = key_major
    v1y, v2y = key_values.take(seg, axis=0), right_values.take(seg, axis=0)
    v3y, v4y = left_values.take(seg + 1, axis=0), key_values.take(seg + 1, axis=0)
    shape = v1y.shape
    y_rows, change = _y_coefficients(*(array.ravel() for array in (v1y, v2y, v3y, v4y)))
    y = _berekeny(*(row.reshape(shape) for row in y_rows), t.astype(np.float32)[:, None])
    # Blender's shortcut for flat segments (the four values within FLT_EPSILON): the first key's value.
    flat = ((np.abs(change) < _F32_EPSILON).reshape(shape) & (np.abs(v2y - v3y) < _F32_EPSILON)
            & (np.abs(v3y - v4y) < _F32_EPSILON))
    values[rows] = np.where(flat, v1y, y)
    return True
