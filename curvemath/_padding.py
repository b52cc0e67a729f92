"""The keys of many F-curves laid out in padded float32 rows, one placeholder row before each curve's
keys (``curve_eval._SegmentTable``'s layout): where each curve's keys sit, the padded copies of their
frames, values, handles and interpolations, and the curves grouped by their key frames (numpy only).
"""

from typing import NamedTuple

import numpy as np

_FLOAT_DTYPES = {np.dtype(np.float32), np.dtype(np.float64)}


class _Layout(NamedTuple):
    """Where each curve's keys sit in the padded rows of a _SegmentTable."""

    counts: np.ndarray  # keys of each curve, shape (C,)
    base: np.ndarray  # each curve's first extended segment (its placeholder row), shape (C,)
    total: int  # extended segments of all curves
    same_count: bool  # every curve has as many keys
    key_rows: list  # (first, end) rows of each curve's keys

    @classmethod
    def of(cls, key_counts):
        counts = np.array(key_counts, dtype=np.int64)
        curve_count = counts.shape[0]
        key_start = np.concatenate([[0], np.cumsum(counts)[:-1]])  # first key of each curve
        base = key_start + np.arange(curve_count)
        same_count = curve_count > 0 and bool(np.all(counts == counts[0]))
        key_rows = list(zip((base + 1).tolist(), (base + 1 + counts).tolist()))
        return cls(counts, base, int(counts.sum()) + curve_count, same_count, key_rows)


class _PaddedKeys(NamedTuple):
    """The keys of every curve, padded (see _SegmentTable), float32 rows of shape (total + 1,):
    frames and values of the keys and of their left and right handles (the keys' own when no key
    is BEZIER or an easing), and the interpolations."""

    px: np.ndarray
    py: np.ndarray
    plx: np.ndarray
    ply: np.ndarray
    prx: np.ndarray
    pry: np.ndarray
    pipo: np.ndarray
    lines_only: bool  # every key is CONSTANT or LINEAR


def _padded(curves, name, layout, columns=None):
    """The (frame, value) columns of one array of every curve, padded, as float32 (rounded
    here, as Blender stores them), into `columns` (2, total + 1) when given."""
    total = layout.total
    if columns is None:
        columns = np.empty((2, total + 1), dtype=np.float32)
    arrays = [getattr(curve, name) for curve in curves]
    columns[:, total] = 0.0
    if layout.same_count and _stackable(arrays, (int(layout.counts[0]), 2), _FLOAT_DTYPES):
        # (float32 and float64 keys concatenate exactly: the same rounding to float32)
        by_curve = columns[:, :total].reshape(2, len(arrays), -1)
        _fill_by_curve(by_curve.transpose(1, 2, 0), arrays)
        by_curve[:, :, 0] = by_curve[:, :, 1]  # the placeholders
    else:  # one slice per curve
        for (first, end), array in zip(layout.key_rows, arrays):
            columns[:, first:end] = np.asarray(array).T
        columns[:, layout.base] = columns[:, layout.base + 1]  # the placeholders
    return columns


def _padded_interpolations(curves, layout):
    """The interpolation of every key, padded (placeholders 0), shape (total + 1,)."""
    total = layout.total
    interpolations = [curve.interpolation for curve in curves]
    # int32 holds every interpolation exactly when they come as integers of 32 bits or fewer (as
    # foreach_get gives them): half the memory of the int64 used otherwise.
    dtypes = {np.asarray(a).dtype for a in interpolations}
    fits_int32 = all(d.kind == "i" and d.itemsize <= 4 or d.kind == "u" and d.itemsize <= 2 for d in dtypes)
    pipo = np.zeros(total + 1, dtype=np.int32 if fits_int32 else np.int64)
    # (integers of one kind or of 32 bits or fewer concatenate exactly)
    if (layout.same_count and (fits_int32 or len(dtypes) == 1)
            and _stackable(interpolations, (int(layout.counts[0]),), dtypes)):
        _fill_by_curve(pipo[:total].reshape(len(interpolations), -1), interpolations)  # (placeholders left 0)
    else:
        for (first, end), interpolation in zip(layout.key_rows, interpolations):
            pipo[first:end] = interpolation
    return pipo


def _key_frame_groups(px, base, counts, same_count):
    """The curves grouped by their key frames: [(key frames, indices of the curves keyed on them)],
    in order of first appearance, as ``np.array_equal`` tells frames apart (NaN frames match no
    curve, not even their own)."""
    curve_count = base.shape[0]
    if same_count:  # the common case first: every curve keyed on the same frames
        k = int(counts[0])
        frames_by_curve = px[:curve_count * (k + 1)].reshape(curve_count, k + 1)[:, 1:]
        if (frames_by_curve[1:] == frames_by_curve[0]).all():  # (NaN != NaN)
            return [(px[1:1 + k], np.arange(curve_count))]
    # Else by the bytes of the frames (-0.0 made 0.0, as they compare equal): one dict lookup per
    # curve instead of a comparison with every group.
    has_nan = np.logical_or.reduceat(np.isnan(px[:-1]), base)
    comparable = px + np.float32(0.0)
    groups = {}
    for c, (b, k) in enumerate(zip(base.tolist(), counts.tolist())):
        key = ("NaN", c) if has_nan[c] else comparable[b + 1:b + 1 + k].tobytes()
        groups.setdefault(key, (px[b + 1:b + 1 + k], []))[1].append(c)
    return [(frames, np.array(members)) for frames, members in groups.values()]


# Curves that all have as many keys are copied into the padded tables a few at a time, by one
# np.concatenate of at most _STACKED_KEYS keys (few Python steps, and the stacked copy stays small:
# in cache, no fresh pages), or one by one when they have more than _PER_CURVE_KEYS keys (the
# overhead of a copy per curve is then small beside the copying itself).
_STACKED_KEYS = 8192
_PER_CURVE_KEYS = 500


def _stackable(arrays, shape, dtypes):
    """Whether `arrays` are all arrays of `shape` and of one of `dtypes` (a set): then
    _fill_by_curve takes them."""
    try:
        return all(a.shape == shape for a in arrays) and {a.dtype for a in arrays} <= dtypes
    except AttributeError:  # not arrays
        return False


def _fill_by_curve(by_curve, arrays):
    """Copy arrays[c] (all of shape (K, ...)) into by_curve[c, 1:] (shape (C, K + 1, ...));
    by_curve[:, 0] (the placeholders) is left as it was."""
    curve_count, key_count = by_curve.shape[0], by_curve.shape[1] - 1
    if key_count > _PER_CURVE_KEYS:
        for keys, array in zip(by_curve, arrays):
            keys[1:] = array
        return
    step = max(1, _STACKED_KEYS // max(key_count, 1))
    for start in range(0, curve_count, step):
        stop = min(start + step, curve_count)
        stacked = np.concatenate(arrays[start:stop])
        by_curve[start:stop, 1:] = stacked.reshape((stop - start, key_count) + by_curve.shape[2:])


def _same_in_every_curve(padded, curve_count, period):
    """Whether the first curve_count * period rows of `padded` repeat the first curve's (NaN never does)."""
    rows = padded[:curve_count * period].reshape(curve_count, period)
    return bool((rows[1:] == rows[0]).all())
