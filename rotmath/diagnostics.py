"""Diagnostics of rotation tracks: gimbal-lock regions, quaternion sign flips, Euler discontinuities,
and a ranking of the six Euler orders by how close each comes to gimbal lock.

Everything is vectorized: no Python loop runs over samples. Tracks have time along the first axis.
Functions that return a variable number of findings (regions, discontinuities) take one track; the
masks they are built from take any batch.

Definitions used throughout
---------------------------
Gimbal margin
    The angle, in degrees, between an Euler triple's middle angle and +-90 degrees (0 is locked);
    see :func:`rotmath.gimbal_margin`.
Quaternion sign flip
    Consecutive quaternion samples with a negative dot product. q and -q are one rotation, but
    Blender interpolates the four channels one by one, so such a pair swings the long way round.
Euler wraps, branch flips and discontinuities: ``rotmath.euler_jumps``.
"""

from typing import NamedTuple

import numpy as np

from ._blocks import CACHE_BLOCK_ROWS
from ._checks import EULER_ORDERS, as_array, check_order
from .conversions import _EULER_SCRATCH_ROWS, _euler_rows_to_quaternion, euler_axes, euler_to_quaternion

# Worst margins closer than this (degrees) count as equal when orders are ranked: float noise of
# mathematically equal margins (an identity rotation is 90 degrees from lock in every order) must
# not decide the ranking.
_RANKING_MARGIN_RESOLUTION_DEG = 1e-6


class GimbalRegions(NamedTuple):
    """Runs of consecutive samples within the threshold of gimbal lock, in time order.

    Attributes
    ----------
    start, end : ndarray of int, shape (R,)
        Index of the first and the last sample of each run (inclusive).
    peak : ndarray of int, shape (R,)
        Index of the sample with the smallest margin in each run (the first one on a tie).
    min_margin_deg : ndarray of float, shape (R,)
        That smallest margin, in degrees.
    segment : ndarray of int, shape (R,)
        Which track each run belongs to when several tracks were given (0 for one track).
    """

    start: np.ndarray
    end: np.ndarray
    peak: np.ndarray
    min_margin_deg: np.ndarray
    segment: np.ndarray


class OrderRanking(NamedTuple):
    """How close a motion comes to gimbal lock in each Euler order.

    Attributes
    ----------
    orders : tuple of str
        :data:`rotmath.EULER_ORDERS`, the order of the first axis below.
    worst_margin_deg : ndarray of float, shape (6,)
        The smallest gimbal margin over the track, per order.
    samples_in_lock : ndarray of int, shape (6,)
        Samples whose margin is within the threshold, per order.
    best : ndarray of int, shape ()
        Index into `orders` of the best order: the largest worst margin, then the fewest samples in
        lock, then the first in `orders` (worst margins within 1e-6 degrees count as equal).
    """

    orders: tuple
    worst_margin_deg: np.ndarray
    samples_in_lock: np.ndarray
    best: np.ndarray


def _check_threshold(threshold_deg):
    threshold = float(threshold_deg)
    if not np.isfinite(threshold) or not 0.0 <= threshold <= 90.0:
        raise ValueError(f"the gimbal threshold must be between 0 and 90 degrees, got {threshold_deg!r}")
    return threshold


def _segment_starts(segment_starts, count):
    if segment_starts is None:
        return np.zeros(1, dtype=np.int64)
    starts = np.asarray(segment_starts, dtype=np.int64)
    if (starts.ndim != 1 or starts.size == 0 or starts[0] != 0 or np.any(np.diff(starts) <= 0)
            or starts[-1] >= count):
        raise ValueError("segment starts must be increasing sample indices starting at 0, each track at "
                         f"least one sample long, for {count} samples; got {starts.tolist()[:10]}")
    return starts


def _runs(inside, starts):
    """First and last index of each run of True in `inside`; runs never cross a segment start."""
    boundary = np.zeros(inside.shape[0] + 1, dtype=bool)
    boundary[starts] = True
    boundary[-1] = True
    previous_inside = np.concatenate([[False], inside[:-1]]) & ~boundary[:-1]
    next_inside = np.concatenate([inside[1:], [False]]) & ~boundary[1:]
    return np.flatnonzero(inside & ~previous_inside), np.flatnonzero(inside & ~next_inside)


def _runs_of_indices(inside, starts):
    """_runs from the sorted indices of the True entries instead of a mask: runs of consecutive
    indices, never crossing a segment start."""
    if inside.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    breaks = np.flatnonzero((np.diff(inside) != 1) | np.isin(inside[1:], starts)) + 1
    return inside[np.concatenate([[0], breaks])], inside[np.append(breaks - 1, inside.size - 1)]


def _regions_from_runs(margin, run_start, run_end, starts):
    """GimbalRegions of the given runs, with the minimum of `margin` over each.

    `margin` is the margin of every sample, shape (N,), or a function that gives the margins of the
    samples it is given (indices of samples inside the runs).
    """
    if run_start.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return GimbalRegions(empty, empty.copy(), empty.copy(), np.zeros(0), empty.copy())
    lengths = run_end - run_start + 1
    members = np.repeat(run_start - np.concatenate([[0], np.cumsum(lengths)[:-1]]), lengths) + np.arange(lengths.sum())
    packed = margin(members) if callable(margin) else margin[members]
    packed_start = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    min_margin = np.minimum.reduceat(packed, packed_start)
    at_minimum = np.flatnonzero(packed == np.repeat(min_margin, lengths))
    first_minimum = at_minimum[np.searchsorted(at_minimum, packed_start)]
    segment = np.searchsorted(starts, run_start, side="right") - 1
    return GimbalRegions(run_start, run_end, members[first_minimum], min_margin, segment)


def gimbal_regions(margin_deg, threshold_deg, segment_starts=None):
    """Runs of samples whose gimbal margin is within `threshold_deg` (margin <= threshold).

    Parameters
    ----------
    margin_deg : array_like, shape (N,)
        Gimbal margin of each sample in degrees (:func:`rotmath.gimbal_margin`), in time order.
    threshold_deg : float
        In [0, 90].
    segment_starts : array_like of int, shape (S,), optional
        When several tracks are concatenated: the index of each one's first sample (increasing,
        the first 0). Runs never cross from one track into the next.

    Returns
    -------
    GimbalRegions
        Arrays of shape (R,), one entry per run, indices into `margin_deg`.

    Examples
    --------
    Margins (degrees) below a threshold of 10 in two runs:

    >>> import numpy as np
    >>> found = gimbal_regions([30.0, 8.0, 5.0, 20.0, 9.0], 10.0)
    >>> found.start.tolist(), found.end.tolist(), found.peak.tolist(), found.min_margin_deg.tolist()
    ([1, 4], [2, 4], [2, 4], [5.0, 9.0])
    """
    margin = np.asarray(margin_deg, dtype=np.float64)
    if margin.ndim != 1:
        raise ValueError(f"gimbal margins must have shape (N,), got shape {margin.shape}")
    if not np.isfinite(margin).all():
        raise ValueError("gimbal margins contain NaN or infinity at index "
                         f"{int(np.flatnonzero(~np.isfinite(margin))[0])}")
    threshold = _check_threshold(threshold_deg)
    if margin.shape[0] == 0:
        return _regions_from_runs(margin, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int64))
    starts = _segment_starts(segment_starts, margin.shape[0])
    run_start, run_end = _runs(margin <= threshold, starts)
    return _regions_from_runs(margin, run_start, run_end, starts)


def quaternion_sign_flips(q):
    """Which samples have a negative dot product with the sample before.

    Parameters
    ----------
    q : array_like, shape (T, ..., 4)
        Quaternions (w, x, y, z) as stored, time along the first axis; they need not be unit length
        (the sign of a dot product does not depend on it). A zero quaternion flips nothing.

    Returns
    -------
    ndarray of bool, shape (T, ...)
        True at sample t >= 1 when ``q[t] . q[t - 1] < 0``; always False at t = 0. Negating every
        sample after an odd number of flips (``np.cumsum(flips, axis=0) % 2 == 1``) makes the track
        continuous and keeps every rotation.

    Examples
    --------
    The third sample is in the other hemisphere from the second:

    >>> import numpy as np
    >>> quaternion_sign_flips([[1.0, 0.0, 0.0, 0.0], [0.9, 0.1, 0.0, 0.0], [-0.9, -0.1, 0.0, 0.0]]).tolist()
    [False, False, True]
    """
    q = as_array(q, (4,), "quaternions")
    if q.ndim < 2:
        raise ValueError(f"quaternions of a track must have shape (T, ..., 4), got shape {q.shape}")
    flips = np.zeros(q.shape[:-1], dtype=bool)
    flips[1:] = np.einsum("...i,...i->...", q[1:], q[:-1]) < 0.0
    return flips


def _lock_ratios(q, orders):
    """Per order, min(S^2, D^2) / max(S^2, D^2) of quaternions: the gimbal margin is 2 atan(sqrt(ratio)).

    S and D are the sum and difference factors of :func:`rotmath.quaternion_to_euler`; the middle
    angle is ``2 atan2(D, S) - 90`` degrees, so the margin ``90 - |middle|`` is
    ``2 atan2(min(S, D), max(S, D))``. The ratio is monotonic in the margin, cheap, free of
    cancellation near lock and independent of the quaternion's length. Shape (len(orders), ...).
    """
    components = np.ascontiguousarray(np.moveaxis(q, -1, 0))
    ratios = np.empty((len(orders),) + q.shape[:-1])
    for row, order in enumerate(orders):
        (i, j, k), parity = euler_axes(order)
        w, qi, qj, qk = components[0], components[1 + i], components[1 + j], components[1 + k]
        if parity < 0:
            qk = -qk
        sum_squared = np.square(w - qj)
        sum_squared += np.square(qi + qk)
        diff_squared = np.square(w + qj)
        diff_squared += np.square(qk - qi)
        low = np.minimum(sum_squared, diff_squared)
        low /= np.maximum(sum_squared, diff_squared)
        ratios[row] = low
    return ratios


def _ratio_to_margin_deg(ratio):
    return np.degrees(2.0 * np.arctan(np.sqrt(ratio)))


def _as_rotation_quaternions(q):
    q = as_array(q, (4,), "quaternions")
    if not np.einsum("...i,...i->...", q, q).all():
        raise ValueError("a zero quaternion has no rotation: its gimbal margin is undefined")
    return q


def gimbal_margins_by_order(q, orders=EULER_ORDERS):
    """Gimbal margin, in degrees, of quaternion rotations in several Euler orders at once.

    The same values as :func:`rotmath.gimbal_margin_of_quaternion`, computed straight from the
    quaternion's components without an Euler decomposition, accurate up to lock.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z) of any length but zero (only their direction matters).
    orders : sequence of str, length M
        Euler orders; all six of :data:`rotmath.EULER_ORDERS` by default.

    Returns
    -------
    ndarray, shape (M, ...)
        Degrees in [0, 90], one row per order.

    Examples
    --------
    A turn of 80 degrees about Y, in the six orders of EULER_ORDERS:

    >>> import numpy as np
    >>> q = [np.cos(np.radians(40.0)), 0.0, np.sin(np.radians(40.0)), 0.0]
    >>> (np.round(gimbal_margins_by_order(q), 4) + 0.0).tolist()
    [10.0, 90.0, 90.0, 90.0, 90.0, 10.0]
    """
    orders = tuple(check_order(order) for order in orders)
    return _ratio_to_margin_deg(_lock_ratios(_as_rotation_quaternions(q), orders))


class GimbalAnalysis(NamedTuple):
    """Gimbal lock of one or many quaternion tracks: every order scored, regions in one order each.

    Attributes
    ----------
    worst_margin_deg : ndarray, shape (6, S)
        Per order of :data:`rotmath.EULER_ORDERS` and track, the smallest gimbal margin.
    samples_in_lock : ndarray of int, shape (6, S)
        Per order and track, the samples with a margin <= the threshold.
    best : ndarray of int, shape (S,)
        Per track, the index of its best order (see :func:`best_euler_order`).
    regions : GimbalRegions
        Each track's regions in its own region order; ``segment`` says which track.
    """

    worst_margin_deg: np.ndarray
    samples_in_lock: np.ndarray
    best: np.ndarray
    regions: GimbalRegions


# Samples per chunk of gimbal_analysis: its (6, n) working arrays then fit in a core's cache.
_GIMBAL_CHUNK_SAMPLES = CACHE_BLOCK_ROWS

# The order (index into EULER_ORDERS) of each row of gimbal_analysis' sines: rows 0-2 are
# w q_j - q_i q_k for middle axis j = x, y, z (the even orders), rows 3-5 w q_j + q_i q_k (the odd ones).
_SINE_ROW_ORDERS = np.array([
    next(row for row, order in enumerate(EULER_ORDERS)
         if euler_axes(order)[0][1] == j and (euler_axes(order)[1] < 0) == add)
    for add in (False, True) for j in range(3)])


def _track_chunks(starts, count, samples_per_chunk):
    """Consecutive whole tracks of about `samples_per_chunk` samples together (at least one each).

    Returns a list of (first sample, end sample, first track, end track), ends exclusive.
    """
    ends = np.append(starts[1:], count)
    chunks, first_track = [], 0
    for track in range(starts.size):
        is_last = track + 1 == starts.size
        if is_last or ends[track + 1] - starts[first_track] > samples_per_chunk:
            chunks.append((int(starts[first_track]), int(ends[track]), first_track, track + 1))
            first_track = track + 1
    return chunks


def gimbal_analysis(samples, threshold_deg, segment_starts=None, region_orders=None, mode="QUATERNION"):
    """Score the six Euler orders and find gimbal-lock regions, for one or many rotation tracks.

    For each order, ``|sin(middle angle)| = |2 (w q_j - parity q_i q_k)|`` of unit quaternions is
    computed once for all samples: its largest value per track gives the worst margin (its arccos,
    exact to 1e-6 degrees even at lock), the samples where it reaches cos(threshold) are in lock, and
    where a track's region order is this order, the samples near and inside the threshold get exact
    margins (:func:`gimbal_margins_by_order`) from which the regions are cut.

    Parameters
    ----------
    samples : array_like, shape (N, 4) or (N, 3)
        Quaternions (w, x, y, z) of any length but zero, or, when `mode` is an Euler order, Euler
        angles in radians in that order (converted chunk by chunk as they are analysed: the same
        result, bit for bit, as ``euler_to_quaternion`` first); several tracks may be concatenated.
    threshold_deg : float
        In [0, 90]: a sample is in lock when its margin is <= this.
    segment_starts : array_like of int, shape (S,), optional
        The index of each track's first sample (increasing, the first 0); one track by default.
    region_orders : sequence of str, length S, optional
        The Euler order each track's regions are measured in; 'XYZ' by default.
    mode : str
        'QUATERNION' (the default) or one of :data:`rotmath.EULER_ORDERS`: what the samples are.

    Returns
    -------
    GimbalAnalysis

    Examples
    --------
    A turn of 85 degrees about Y is 5 degrees from lock in XYZ and ZYX (Y is their middle axis) and
    far from it in the other orders; a threshold of 10 degrees finds one region, one sample long:

    >>> import numpy as np
    >>> euler = np.radians([[0.0, 0.0, 0.0], [0.0, 85.0, 0.0], [0.0, 40.0, 0.0]])
    >>> found = gimbal_analysis(euler, 10.0, mode="XYZ")
    >>> print(EULER_ORDERS, np.round(found.worst_margin_deg[:, 0], 3))
    ('XYZ', 'XZY', 'YXZ', 'YZX', 'ZXY', 'ZYX') [ 5. 90. 90. 90. 90.  5.]
    >>> print(EULER_ORDERS[int(found.best[0])], found.samples_in_lock[:, 0])
    XZY [1 0 0 0 0 1]
    >>> print(found.regions.start, found.regions.end, np.round(found.regions.min_margin_deg, 3))
    [1] [1] [5.]
    """
    threshold = _check_threshold(threshold_deg)
    samples, check_samples = _checked_gimbal_samples(samples, mode)
    try:
        starts = _segment_starts(segment_starts, samples.shape[0])
        region_orders = ("XYZ",) * starts.size if region_orders is None else tuple(region_orders)
        if len(region_orders) != starts.size:
            raise ValueError(f"{starts.size} tracks but {len(region_orders)} region orders were given")
        for order in set(region_orders):
            check_order(order)
    except ValueError:
        check_samples(samples)  # bad samples are named first, before bad tracks
        raise
    chunk_components, quaternions_at = (_quaternion_chunks(samples) if mode == "QUATERNION"
                                        else _euler_chunks(samples, mode))
    return _gimbal_analysis(samples.shape[0], chunk_components, quaternions_at, lambda: check_samples(samples),
                            threshold, starts, region_orders)


def _checked_gimbal_samples(samples, mode):
    """The samples of gimbal_analysis as a float64 array of shape (N, 4) or (N, 3), and the check
    that names what is wrong with them (run in full only when a quick test fails)."""
    if mode == "QUATERNION":
        size, what, check_samples = 4, "quaternion samples", _as_rotation_quaternions
    else:
        size, what = 3, "Euler angle samples"
        check_order(mode)

        def check_samples(values):
            return as_array(values, (3,), "Euler angles")
    samples = np.asarray(samples, dtype=np.float64)
    if samples.ndim != 2 or samples.shape[-1] != size:
        samples = check_samples(samples)  # refuses a wrong shape with the message every function gives
    if samples.ndim != 2 or samples.shape[0] == 0:
        raise ValueError(f"{what} must have shape (N, {size}) with N >= 1, got shape {samples.shape}")
    return samples, check_samples


def _quaternion_chunks(samples):
    """chunk_components and quaternions_at of _gimbal_analysis for quaternion samples (N, 4)."""
    # Component-first samples (a transposed view of a (4, N) array) are read in place; otherwise
    # each chunk's w, x, y, z are copied into contiguous rows first.
    by_component = samples.T if samples.T.flags.c_contiguous else None

    def chunk_components(first, last, buffer, scratch):
        if by_component is not None:
            return by_component[:, first:last]
        chunk = buffer[:, :last - first]
        chunk[...] = samples[first:last].T
        return chunk

    def quaternions_at(indices):
        return samples[indices]
    return chunk_components, quaternions_at


def _euler_chunks(samples, order):
    """chunk_components and quaternions_at of _gimbal_analysis for Euler samples (N, 3) in `order`:
    without the (N, 4) quaternions, each chunk of samples is converted into the analysis' own
    buffer (while it is in cache), and the few samples near lock again."""
    order_axes = euler_axes(order)

    def chunk_components(first, last, buffer, scratch):
        chunk = buffer[:, :last - first]
        _euler_rows_to_quaternion(samples[first:last], order_axes, chunk, scratch)
        return chunk

    def quaternions_at(indices):
        return euler_to_quaternion(samples[indices], order)
    return chunk_components, quaternions_at


def _gimbal_analysis(count, chunk_components, quaternions_at, check_quaternions, threshold, starts,
                     region_orders):
    """The work of gimbal_analysis on `count` samples given chunk by chunk.

    ``chunk_components(first, last, buffer, scratch)`` returns the samples first:last component
    first, shape (4, last - first), possibly written into `buffer` (shape (4, at least last - first)),
    with `scratch` for its working rows (see _euler_rows_to_quaternion);
    ``quaternions_at(samples)`` returns the quaternions of some samples, shape (n, 4);
    ``check_quaternions()`` raises the error of bad samples (called when a chunk's quaternions hold a
    zero or non-finite one).
    """
    cos_threshold = np.cos(np.radians(threshold))
    # Screening bound for exact margins: a little looser than the threshold itself, so the samples it
    # lets through include every one in lock. They are few: counts and regions come from them alone.
    cos_screen = np.cos(np.radians(min(threshold + 0.01, 90.0))) - 1e-9
    largest, (order_row, sample, sine) = _screened_sines(count, chunk_components, check_quaternions, starts,
                                                         cos_screen)
    worst = np.degrees(np.arccos(np.minimum(largest, 1.0)))
    track = np.searchsorted(starts, sample, side="right") - 1
    locked = sine >= cos_threshold
    in_lock = np.bincount(order_row[locked] * starts.size + track[locked],
                          minlength=len(EULER_ORDERS) * starts.size).reshape(len(EULER_ORDERS), starts.size)
    regions = _regions_of_candidates(order_row, sample, track, starts, region_orders, quaternions_at, threshold)
    return GimbalAnalysis(worst, in_lock, best_euler_order(worst, in_lock), regions)


def _screened_sines(count, chunk_components, check_quaternions, starts, cos_screen):
    """|sin(middle angle)| of every sample in the six orders, a few whole tracks at a time: the largest
    per order and track, shape (6, S), and (order row, sample, sine) of the sines >= `cos_screen`.

    |sin(middle angle)| = |2 (w q_j - parity q_i q_k)| / |q|^2 in each order. Orders come in pairs
    with one middle axis j and opposite parities (XYZ and ZYX share Y): per middle axis, w q_j and
    the product of the other two components give both orders' sines, one the difference, one the
    sum. All six rows are worked out together, in buffers reused from chunk to chunk: they stay in
    cache and fresh memory is not touched page by page.
    """
    largest = np.empty((len(EULER_ORDERS), starts.size))
    screened = []  # per chunk: (order row, sample, sine) of the sines that pass the screen
    chunks = _track_chunks(starts, count, _GIMBAL_CHUNK_SAMPLES)
    buffer_size = max(last - first for first, last, _, _ in chunks)
    components = np.empty((4, buffer_size))  # the chunk's w, x, y, z, each contiguous (if not read in place)
    norm_squared = np.empty(buffer_size)
    # Working rows, lent to chunk_components first (one allocation, reused: it stays in cache):
    # rows 0-5 of `products` hold w q_j for j = x, y, z, then the product of the two components other
    # than q_j; the sines, in _SINE_ROW_ORDERS, are rows 0-2 w q_j - q_i q_k, rows 3-5 w q_j + q_i q_k.
    work = np.empty(max(12, _EULER_SCRATCH_ROWS) * buffer_size)
    products = work[:6 * buffer_size].reshape(6, buffer_size)
    sines_buffer = work[6 * buffer_size:12 * buffer_size].reshape(6, buffer_size)
    for first, last, first_track, end_track in chunks:
        n = last - first
        chunk = chunk_components(first, last, components, work)
        np.einsum("cn,cn->n", chunk, chunk, out=norm_squared[:n])  # w^2 + x^2 + y^2 + z^2, in that order
        # |q|^2 is finite and non-zero exactly when every component is finite and q is not zero (or
        # when huge components overflowed, which the full check lets through as well): the full
        # check, with its messages, only runs when this quick one fails.
        if not (np.isfinite(norm_squared[:n]).all() and norm_squared[:n].all()):
            check_quaternions()
        sines = _sines_of_chunk(chunk, norm_squared[:n], products[:, :n], sines_buffer[:, :n])
        chunk_largest = np.maximum.reduceat(sines, starts[first_track:end_track] - first, axis=1)
        largest[_SINE_ROW_ORDERS, first_track:end_track] = chunk_largest
        # Only rows where some track's largest sine reaches the screen (or is NaN) can have hits.
        rows = np.flatnonzero(~(chunk_largest < cos_screen).all(axis=1))
        if rows.size:
            candidates = sines[rows]
            hits = np.flatnonzero(candidates >= cos_screen)
            row, sample = np.divmod(hits, n)
            screened.append((_SINE_ROW_ORDERS[rows[row]], sample + first, candidates.reshape(-1)[hits]))
    if screened:
        return largest, tuple(np.concatenate(parts) for parts in zip(*screened))
    return largest, (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))


def _sines_of_chunk(chunk, norm_squared, product, sines):
    """The six |sin(middle angle)| rows (in _SINE_ROW_ORDERS) of a chunk's quaternions (4, n), in
    `sines` (6, n), with `product` (6, n) for the working rows; returns `sines`."""
    w, x, y, z = chunk
    np.multiply(w, chunk[1:], out=product[:3])
    np.multiply(y, z, out=product[3])
    np.multiply(x, z, out=product[4])
    np.multiply(x, y, out=product[5])
    np.subtract(product[:3], product[3:], out=sines[:3])
    np.add(product[:3], product[3:], out=sines[3:])
    np.abs(sines, out=sines)
    # w q_j - parity q_i q_k is quadratic in q: scaling it by 2 / |q|^2 normalizes it.
    sines *= 2.0 / norm_squared
    return sines


def _regions_of_candidates(order_row, sample, track, starts, region_orders, quaternions_at, threshold):
    """The gimbal regions, cut from the screened samples in their track's region order.

    Exact margins for the candidates in their track's region order (each sample is a candidate of
    one order at most), kept in sample order. Every other sample is beyond the screening bound, so
    outside every region: the regions are cut from the candidates alone.
    """
    region_row = np.array([EULER_ORDERS.index(order) for order in region_orders])
    in_region_order = order_row == region_row[track]
    region_candidates = sample[in_region_order]
    by_sample = np.argsort(region_candidates, kind="stable")
    region_candidates = region_candidates[by_sample]
    candidate_margin = np.empty(region_candidates.size)
    candidate_row = order_row[in_region_order][by_sample]
    for row in np.unique(candidate_row).tolist():
        of_row = candidate_row == row
        candidate_margin[of_row] = gimbal_margins_by_order(quaternions_at(region_candidates[of_row]),
                                                           (EULER_ORDERS[row],))[0]
    inside = region_candidates[candidate_margin <= threshold]
    run_start, run_end = _runs_of_indices(inside, starts)
    return _regions_from_runs(
        lambda members: candidate_margin[np.searchsorted(region_candidates, members)], run_start, run_end, starts)


def rank_euler_orders(q, threshold_deg):
    """Rank the six Euler orders for a motion by how close each comes to gimbal lock.

    Parameters
    ----------
    q : array_like, shape (T, 4)
        Quaternion samples of the motion (every frame, say), in time order.
    threshold_deg : float
        A sample is in lock for an order when its margin is <= this, in [0, 90].

    Returns
    -------
    OrderRanking
        ``worst_margin_deg`` and ``samples_in_lock`` of shape (6,), ``best`` of shape ().

    Examples
    --------
    A motion that turns up to 85 degrees about Y: 5 degrees from lock where Y is the middle axis:

    >>> import numpy as np
    >>> angles = np.radians(np.linspace(0.0, 85.0, 18))
    >>> q = np.stack([np.cos(angles / 2), 0 * angles, np.sin(angles / 2), 0 * angles], axis=-1)
    >>> ranking = rank_euler_orders(q, 10.0)
    >>> (np.round(ranking.worst_margin_deg, 3) + 0.0).tolist()
    [5.0, 90.0, 90.0, 90.0, 90.0, 5.0]
    >>> ranking.samples_in_lock.tolist(), EULER_ORDERS[int(ranking.best)]
    ([2, 0, 0, 0, 0, 2], 'XZY')
    """
    found = gimbal_analysis(q, threshold_deg)
    return OrderRanking(EULER_ORDERS, found.worst_margin_deg[:, 0], found.samples_in_lock[:, 0],
                        found.best[0])


def best_euler_order(worst_margin_deg, samples_in_lock):
    """The best of the six Euler orders from their scores, with a deterministic tie rule.

    The largest worst margin wins; worst margins within 1e-6 degrees count as equal (float noise of
    equal margins must not decide), then the fewest samples in lock, then the first order of
    :data:`rotmath.EULER_ORDERS`.

    Parameters
    ----------
    worst_margin_deg : array_like, shape (6, ...)
    samples_in_lock : array_like of int, shape (6, ...)

    Returns
    -------
    ndarray of int, shape (...)
        Index into :data:`rotmath.EULER_ORDERS`.

    Examples
    --------
    Equal worst margins: the fewer samples in lock win:

    >>> import numpy as np
    >>> best_euler_order([10.0, 40.0, 40.0, 5.0, 5.0, 5.0], [9, 3, 1, 9, 9, 9]).tolist()
    2
    """
    worst = np.asarray(worst_margin_deg, dtype=np.float64)
    in_lock = np.asarray(samples_in_lock)
    if worst.ndim < 1 or worst.shape[0] != len(EULER_ORDERS) or in_lock.shape != worst.shape:
        raise ValueError(f"order scores must both have shape (6, ...), got {worst.shape} and {in_lock.shape}")
    if not np.isfinite(worst).all():
        raise ValueError("worst margins contain NaN or infinity")
    position = np.broadcast_to(np.arange(len(EULER_ORDERS)).reshape((-1,) + (1,) * (worst.ndim - 1)),
                               worst.shape)
    coarse = np.round(worst / _RANKING_MARGIN_RESOLUTION_DEG)
    # lexsort sorts by the last key first: most margin, then fewest samples in lock, then position.
    keys = np.stack([np.moveaxis(position, 0, -1), np.moveaxis(in_lock, 0, -1), np.moveaxis(-coarse, 0, -1)])
    return np.lexsort(keys, axis=-1)[..., 0]


__all__ = [
    "GimbalRegions", "OrderRanking", "gimbal_regions", "GimbalAnalysis", "gimbal_analysis", "quaternion_sign_flips",
    "gimbal_margins_by_order", "rank_euler_orders", "best_euler_order",
]
