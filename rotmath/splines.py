"""Paths through key rotations: SQUAD (a smooth spherical spline), piecewise SLERP and NLERP, and timing.

A path through K key rotations is evaluated at fractional *positions*: position 2.25 is a quarter of the
way from key 2 to key 3. How positions follow time is the timing: :func:`uniform_positions` gives even
progress between keys, :func:`turn_positions` the share of the turn a sampled motion makes at each time.

SQUAD (Shoemake 1987) joins the keys with spherical quadrangles

    squad(q_i, q_i+1, s_i, s_i+1, t) = slerp(slerp(q_i, q_i+1, t), slerp(s_i, s_i+1, t), 2 t (1 - t))

whose intermediate control points s_i = q_i exp(-(log(q_i^-1 q_i+1) + log(q_i^-1 q_i-1)) / 4) make the
angular velocity continuous across inner keys when the keys are evenly spaced in time. For keys that
are not (``key_times``), each inner key gets an incoming and an outgoing control point chosen so that
the angular velocity *per unit of time* is continuous; with even spacing both are Shoemake's s_i. End
keys are their own control points (a mirrored neighbour gives the same). A key next to an identical
one gets zero angular velocity, so the spline holds still between identical keys instead of
swinging out and back.

Quaternions are (w, x, y, z); keys are made continuous in hemisphere first, so every segment takes the
short way. Tracks have time (keys) along the first axis: shape (K, ..., 4) holds independent tracks in
the middle axes.
"""

import numpy as np

from ._checks import as_array, as_unit_quaternions
from ._blocks import CACHE_BLOCK_SAMPLES
from .continuity import _quaternion_rows_by_time_blocks, _sum_of_products, quaternion_continuous
from .conversions import quaternion_multiply
from .interpolation import _arcs, _blends, _points_on_arcs, _slerp_as_given
from .measures import angle_between

PATHS = ("SLERP", "NLERP", "SQUAD")

# Below this half angle (radians) a quaternion is identity to float64 precision: its log has no axis.
_NO_AXIS = 1e-300
# Neighbouring keys closer than this half angle (radians; 2e-4 degrees, above float32 noise of keys
# read from F-curves) are one pose: SQUAD holds still between them.
_HOLD_HALF_ANGLE = 2e-6


def quaternion_conjugate(q):
    """Conjugates (w, -x, -y, -z): the inverse rotation of a unit quaternion.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), used as they are (not normalized).

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------

    >>> import numpy as np
    >>> (np.round(quaternion_conjugate([0.5, 0.5, 0.5, 0.5]), 4) + 0.0).tolist()
    [0.5, -0.5, -0.5, -0.5]
    """
    q = as_array(q, (4,), "quaternions")
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quaternion_log(q):
    """Logarithm of unit quaternions: the vector v with q = exp(v), |v| half the rotation angle.

    ``v = atan2(|u|, w) * u / |u|`` for q = (w, u). Near identity the factor atan2(|u|, w) / |u| is
    taken as 1 / sinc, which has no division by a small number; near half angle pi (q close to -1,
    a full turn) it is the plain quotient, and q = -1 exactly, which has no axis, gives (pi, 0, 0).
    Quaternions in the w >= 0 hemisphere (rotations up to 180 degrees) give |v| <= pi / 2.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z); each is made unit length first, and a zero one is refused.

    Returns
    -------
    ndarray, shape (..., 3)
        Half rotation vectors: half the angle along the axis.

    Examples
    --------
    A quarter turn about Z has half its angle, pi / 4, along Z:

    >>> import numpy as np
    >>> (np.round(quaternion_log([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]), 4) + 0.0).tolist()
    [0.0, 0.0, 0.7854]
    """
    q = as_unit_quaternions(q)
    w, u = q[..., 0], q[..., 1:]
    sine = np.linalg.norm(u, axis=-1)
    half = np.arctan2(sine, w)  # in [0, pi]
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(half < 1.0, 1.0 / np.sinc(np.minimum(half, 1.0) / np.pi),
                         half / np.maximum(sine, _NO_AXIS))
    result = scale[..., None] * u
    minus_one = (sine < _NO_AXIS) & (w < 0.0)
    if np.any(minus_one):
        result = np.where(minus_one[..., None], np.array([np.pi, 0.0, 0.0]), result)
    return result


def quaternion_exp(v):
    """Exponential of pure quaternions: (cos|v|, sin|v| v / |v|), a unit quaternion turning by 2|v|.

    Written with sinc, so v near zero needs no special case.

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    The inverse of quaternion_log:

    >>> import numpy as np
    >>> (np.round(quaternion_exp([0.0, 0.0, np.pi / 4]), 4) + 0.0).tolist()
    [0.7071, 0.0, 0.0, 0.7071]
    """
    v = as_array(v, (3,), "quaternion logarithms")
    half = np.linalg.norm(v, axis=-1)
    return np.concatenate([np.cos(half)[..., None], np.sinc(half / np.pi)[..., None] * v], axis=-1)


def _as_key_track(keys):
    keys = as_unit_quaternions(keys)
    if keys.ndim < 2 or keys.shape[0] < 1:
        raise ValueError(f"key quaternions must have shape (K, ..., 4) with K >= 1, got shape {keys.shape}")
    return keys


def _continuous_key_track(keys):
    """``quaternion_continuous(_as_key_track(keys))[0]``: the keys as every path joins them.

    The same numbers in one pass over the keys instead of two with their own checks: the blocks of
    _quaternion_rows_by_time_blocks normalize as as_unit_quaternions does, then once more as
    quaternion_continuous does. Keys that are refused, or so large that their squares overflow, take
    the two functions themselves.
    """
    array = as_array(keys, (4,), "quaternions")
    if array.ndim >= 2:
        rows = array.reshape(array.shape[0], int(np.prod(array.shape[1:-1], dtype=np.intp)), 4)
        solved = _quaternion_rows_by_time_blocks(rows, None, renormalize=True)
        if solved is not None:
            return solved[0].reshape(array.shape)
    return quaternion_continuous(_as_key_track(keys))[0]


def _as_key_times(key_times, count=None):
    """Key times as a strictly increasing float64 array of shape (K,), K = `count` when given."""
    times = as_array(key_times, (), "key times")
    if times.ndim != 1 or times.shape[0] < 1 or (count is not None and times.shape[0] != count):
        expected = "K" if count is None else str(count)
        raise ValueError(f"key times must have shape ({expected},), got shape {times.shape}")
    if not np.all(np.diff(times) > 0):
        raise ValueError("key times must be strictly increasing")
    return times


def squad_control_points(keys, key_times=None):
    """SQUAD's intermediate control points for a track of keys.

    Parameters
    ----------
    keys : array_like, shape (K, ..., 4)
        Key quaternions (w, x, y, z), time along the first axis; normalized here and made continuous
        in hemisphere (the returned keys may differ from these by sign).
    key_times : array_like, shape (K,), optional
        Strictly increasing times of the keys. Without them the keys are taken as evenly spaced and
        the control points are exactly Shoemake's; with them the angular velocity per unit of time is
        continuous at inner keys, its value there a spacing-weighted blend of the two neighbouring arcs
        (second-order accurate for a smooth motion sampled unevenly).

    Returns
    -------
    keys : ndarray, shape (K, ..., 4)
        The keys, continuous in hemisphere.
    incoming : ndarray, shape (K, ..., 4)
        Control point of each key for the segment that ends at it.
    outgoing : ndarray, shape (K, ..., 4)
        Control point of each key for the segment that starts at it. Equal to `incoming` for evenly
        spaced keys; the end keys are their own control points.

    Examples
    --------
    Keys turning about Z at an even pace need no correction: the control points are the keys:

    >>> import numpy as np
    >>> angles = np.radians([0.0, 30.0, 60.0])
    >>> keys = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, np.sin(angles / 2)], axis=-1)
    >>> keys, incoming, outgoing = squad_control_points(keys)
    >>> (np.round(incoming[1] - keys[1], 4) + 0.0).tolist()
    [0.0, 0.0, 0.0, 0.0]
    """
    keys = _as_key_track(keys)
    count = keys.shape[0]
    times = None if key_times is None else _as_key_times(key_times, count)
    keys, _ = quaternion_continuous(keys)
    incoming, outgoing = keys.copy(), keys.copy()
    if count < 3:
        return keys, incoming, outgoing
    # forward[i] = log(q_i^-1 q_i+1): half the rotation vector of segment i, in q_i's frame.
    forward = quaternion_log(quaternion_multiply(quaternion_conjugate(keys[:-1]), keys[1:]))
    after, before = forward[1:], forward[:-1]  # log(q_i^-1 q_i+1) and -log(q_i^-1 q_i-1), inner keys
    if times is None:
        # Shoemake: -(log(q_i^-1 q_i+1) + log(q_i^-1 q_i-1)) / 4
        log_in = log_out = (before - after) / 4.0
    else:
        gaps = np.diff(times).reshape((-1,) + (1,) * (keys.ndim - 1))
        gap_before, gap_after = gaps[:-1], gaps[1:]
        # Velocity (in log units per unit of time) at the key: the two arcs' velocities weighted by
        # the other side's spacing, then control points that give both segments that velocity.
        velocity = (gap_before * after / gap_after + gap_after * before / gap_before) / (gap_before + gap_after)
        log_out = (velocity * gap_after - after) / 2.0
        log_in = (before - velocity * gap_before) / 2.0
    # A key next to an identical one must not move: zero angular velocity there holds the pose still
    # between the two and eases in and out of it (continuous too).
    holds = (np.linalg.norm(after, axis=-1) < _HOLD_HALF_ANGLE) | (np.linalg.norm(before, axis=-1) < _HOLD_HALF_ANGLE)
    if np.any(holds):
        log_out = np.where(holds[..., None], -after / 2.0, log_out)
        log_in = np.where(holds[..., None], before / 2.0, log_in)
    inner = keys[1:-1]
    outgoing[1:-1] = quaternion_multiply(inner, quaternion_exp(log_out))
    incoming[1:-1] = quaternion_multiply(inner, quaternion_exp(log_in))
    return keys, incoming, outgoing


def squad_segment(q0, q1, s0, s1, t):
    """Shoemake's spherical quadrangle: slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2 t (1 - t)).

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        The segment's end keys, in one hemisphere.
    s0, s1 : array_like, shape (..., 4)
        The outgoing control point of q0 and the incoming one of q1 (in their hemispheres, as
        :func:`squad_control_points` gives them). No sign is changed along the way.
    t : array_like, shape (...)
        Fractions in [0, 1], broadcast against the quaternions' batch shape.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions; t = 0 gives q0 and t = 1 gives q1 (up to sign).

    Examples
    --------
    With the ends as their own control points, SQUAD is SLERP:

    >>> import numpy as np
    >>> q0, q1 = [1.0, 0.0, 0.0, 0.0], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    >>> (np.round(squad_segment(q0, q1, q0, q1, 0.5), 4) + 0.0).tolist()
    [0.9239, 0.0, 0.0, 0.3827]
    """
    t = as_array(t, (), "interpolation fractions")
    # No short-way flips inside: the two arcs' points may drift more than 90 degrees apart in a long
    # segment, and flipping one of them there would make the path jump.
    return _slerp_as_given(_slerp_as_given(q0, q1, t), _slerp_as_given(s0, s1, t), 2.0 * t * (1.0 - t))


def _segments(positions, count):
    """Segment index (K - 1 segments) and fraction within it of each position in [0, K - 1]."""
    positions = as_array(positions, (), "key positions")
    if positions.ndim < 1:
        raise ValueError(f"key positions must have shape (N, ...), got shape {positions.shape}")
    if np.any(positions < 0.0) or np.any(positions > count - 1):
        raise ValueError(f"key positions must lie in [0, {count - 1}] for {count} keys, "
                         f"got values from {positions.min():g} to {positions.max():g}")
    if count == 1:
        return np.zeros(positions.shape, dtype=np.intp), np.zeros(positions.shape)
    segment = np.minimum(np.floor(positions).astype(np.intp), count - 2)
    return segment, positions - segment


def _gather(track, index):
    """track[index] along the first axis; `index` is (N,) or (N, ...) matching track's middle axes."""
    if index.ndim == 1:
        return track[index]
    index = np.broadcast_to(index.reshape(index.shape + (1,) * (track.ndim - index.ndim)),
                            index.shape + track.shape[index.ndim:])
    return np.take_along_axis(track, index, axis=0)


def _fraction_axes(fraction, ndim):
    """Fractions of shape (N,) or (N, ...) shaped to broadcast against a batch of ndim - 1 axes."""
    return fraction.reshape(fraction.shape + (1,) * (ndim - 1 - fraction.ndim))


def squad(keys, positions, key_times=None):
    """Evaluate the SQUAD spline through key quaternions at fractional key positions.

    Parameters
    ----------
    keys : array_like, shape (K, ..., 4)
        Key quaternions (w, x, y, z), time along the first axis.
    positions : array_like, shape (N,) or (N, ...)
        Fractional key indices in [0, K - 1]; with middle axes they are per track.
    key_times : array_like, shape (K,), optional
        See :func:`squad_control_points`.

    Returns
    -------
    ndarray, shape (N, ..., 4)
        Unit quaternions in the hemisphere of the continuous keys; a whole position gives its key.

    Examples
    --------
    Half way between keys 0 and 1 of three keys turning about Z by 0, 30 and 60 degrees:

    >>> import numpy as np
    >>> angles = np.radians([0.0, 30.0, 60.0])
    >>> keys = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, np.sin(angles / 2)], axis=-1)
    >>> q = squad(keys, [0.5])
    >>> (np.round(np.degrees(2 * np.arctan2(q[:, 3], q[:, 0])), 4) + 0.0).tolist()
    [15.0]
    """
    keys, incoming, outgoing = squad_control_points(keys, key_times)
    segment, fraction = _segments(positions, keys.shape[0])
    if keys.shape[0] == 1:
        return np.broadcast_to(keys[0], segment.shape + keys.shape[1:]).copy()
    fraction = _fraction_axes(fraction, keys.ndim)
    return squad_segment(_gather(keys, segment), _gather(keys, segment + 1),
                         _gather(outgoing, segment), _gather(incoming, segment + 1), fraction)


def interpolate_keys(keys, positions, path="SLERP", key_times=None):
    """A path through key quaternions evaluated at fractional key positions.

    Parameters
    ----------
    keys : array_like, shape (K, ..., 4)
        Key quaternions (w, x, y, z), time along the first axis; neighbours in opposite hemispheres
        (a sign flip) are joined the short way, identical neighbours give a still pose.
    positions : array_like, shape (N,) or (N, ...)
        Fractional key indices in [0, K - 1].
    path : str
        'SLERP' (shortest great arcs at constant speed in the position), 'NLERP' (normalized linear
        blends along the same arcs) or 'SQUAD' (a spline with continuous angular velocity).
    key_times : array_like, shape (K,), optional
        SQUAD only: the keys' times, see :func:`squad_control_points`.

    Returns
    -------
    ndarray, shape (N, ..., 4)

    Examples
    --------
    A track of two keys, turning 0 and 90 degrees about Z, at positions 0, 0.5 and 1:

    >>> import numpy as np
    >>> keys = [[1.0, 0.0, 0.0, 0.0], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]]
    >>> path = interpolate_keys(keys, [0.0, 0.5, 1.0], 'SLERP')
    >>> (np.round(np.degrees(2 * np.arctan2(path[:, 3], path[:, 0])), 4) + 0.0).tolist()
    [0.0, 45.0, 90.0]
    """
    if path not in PATHS:
        raise ValueError(f"unknown path {path!r}; expected one of {', '.join(PATHS)}")
    if path == "SQUAD":
        return squad(keys, positions, key_times)
    keys = _continuous_key_track(keys)
    segment, fraction = _segments(positions, keys.shape[0])
    if keys.shape[0] == 1:
        return np.broadcast_to(keys[0], segment.shape + keys.shape[1:]).copy()
    if segment.ndim > 1 and segment.shape[1:] != keys.shape[1:-1]:  # positions that broadcast to the tracks
        shape = segment.shape[:1] + keys.shape[1:-1]
        try:
            segment, fraction = np.broadcast_to(segment, shape), np.broadcast_to(fraction, shape)
        except ValueError:
            raise ValueError(f"key positions of shape {np.shape(positions)} do not fit tracks of keys of "
                             f"shape {keys.shape}") from None
    if path == "SLERP":
        return _slerp_segments(keys, segment, fraction)
    return _nlerp_segments(keys, segment, fraction)


def _sample_blocks(segment, fraction, track_count):
    """Blocks of consecutive samples: (rows, gather, t) for each.

    `segment` and `fraction` are (N,), shared by all tracks, or (N, ...) with one per track (T tracks
    in all). `rows` is the block's slice of the N samples; ``gather(values)`` takes per-interval values
    (K - 1, T) at the block's segments, as a new (n, T) array; `t` is the block's fractions, (n, T).

    numpy is several times faster on blocks of some ten thousand samples, whose temporaries stay in
    the processor's cache, than on all N x T samples at once (see continuity._by_track_blocks); and a
    block of consecutive samples is one contiguous piece of the (N, T, 4) result.
    """
    per_block = max(1, CACHE_BLOCK_SAMPLES // max(track_count, 1))
    shared = segment.ndim == 1
    if not shared:
        shape = (segment.shape[0], track_count)
        segment, fraction = segment.reshape(shape), fraction.reshape(shape)
        columns = np.arange(track_count)
    for start in range(0, segment.shape[0], per_block):
        rows = slice(start, start + per_block)
        if shared:
            # the fractions spread over the tracks once: numpy broadcasts an (n, 1) operand slowly
            yield rows, _rows_gather(segment[rows]), np.repeat(fraction[rows, None], track_count, axis=1)
        else:
            yield rows, _flat_gather(segment[rows] * track_count + columns), fraction[rows]


def _rows_gather(index):
    """gather of _sample_blocks for segments shared by the tracks: whole rows of (K - 1, T) values."""
    return lambda values: values.take(index, axis=0)


def _flat_gather(index):
    """gather of _sample_blocks for a segment per track: `index` (n, T) into the flattened (K - 1, T)."""
    return lambda values: values.reshape(-1).take(index)


def _interval_components(keys):
    """Start and end keys of every interval of keys (K, ..., 4), as new components (4, K - 1, T)."""
    track_count = int(np.prod(keys.shape[1:-1], dtype=np.intp))
    components = np.moveaxis(keys.reshape(keys.shape[0], track_count, 4), -1, 0)
    return np.ascontiguousarray(components[:, :-1]), np.ascontiguousarray(components[:, 1:])


def _slerp_segments(keys, segment, fraction):
    """slerp(keys[segment], keys[segment + 1], fraction) on validated unit keys, unchecked.

    `segment` and `fraction` are (N,) or (N, ...) with the keys' middle axes. Per key interval, once:
    the short way and the arc (:func:`interpolation._arcs`); per sample, the point on it
    (:func:`interpolation._points_on_arcs`): the one SLERP of rotmath, made by blocks of samples
    (:func:`_sample_blocks`).
    """
    start, end = _interval_components(keys)  # (4, K - 1, T)
    _, theta, across = _arcs(start, end)  # (K - 1, T) and (4, K - 1, T)
    track_count = theta.shape[1]
    result = np.empty(segment.shape[:1] + keys.shape[1:])
    rows_result = result.reshape(segment.shape[0], track_count, 4)  # a view
    for rows, gather, t in _sample_blocks(segment, fraction, track_count):
        angle = gather(theta)
        angle *= t
        _points_on_arcs(start, across, angle, gather, rows_result[rows])
    return result


def _nlerp_segments(keys, segment, fraction):
    """nlerp(keys[segment], keys[segment + 1], fraction) on validated unit keys, unchecked.

    `segment` and `fraction` as for :func:`_slerp_segments`. The same numbers as nlerp of the gathered
    keys, operation for operation (it normalizes its ends once more, takes the short way and blends
    them with :func:`interpolation._blends`), by blocks of samples.
    """
    start, end = _interval_components(as_unit_quaternions(keys))  # (4, K - 1, T)
    end = np.where(_sum_of_products(start, end) < 0.0, -end, end)
    track_count = start.shape[2]
    result = np.empty(segment.shape[:1] + keys.shape[1:])
    rows_result = result.reshape(segment.shape[0], track_count, 4)  # a view
    for rows, gather, t in _sample_blocks(segment, fraction, track_count):
        _blends(start, end, t, gather, rows_result[rows])
    return result


def uniform_positions(key_times, times):
    """Key positions for even progress between keys: linear in time within each interval.

    Parameters
    ----------
    key_times : array_like, shape (K,)
        Strictly increasing.
    times : array_like, shape (N,)
        Times outside [key_times[0], key_times[-1]] are clamped to the ends.

    Returns
    -------
    ndarray, shape (N,)
        Fractional key indices in [0, K - 1].

    Examples
    --------
    Keys at frames 1, 11 and 31:

    >>> import numpy as np
    >>> (np.round(uniform_positions([1.0, 11.0, 31.0], [1.0, 6.0, 21.0, 40.0]), 4) + 0.0).tolist()
    [0.0, 0.5, 1.5, 2.0]
    """
    key_times = _as_key_times(key_times)
    times = as_array(times, (), "times")
    if key_times.shape[0] == 1:
        return np.zeros(times.shape)
    return np.interp(times, key_times, np.arange(key_times.shape[0], dtype=np.float64))


def turn_positions(key_times, times, q):
    """Key positions that follow how far a sampled motion has turned within each interval.

    Within the interval from key k to key k + 1 the position is k plus the share of the interval's
    accumulated turn (the sum of the angles between consecutive samples) made by each sample's time.
    It rises from 0 to 1 however the motion turns (it never runs backwards), so an eased motion gives
    eased positions. An interval in which the motion does not turn gets even progress.

    Parameters
    ----------
    key_times : array_like, shape (K,)
        Strictly increasing; every key time must be among `times`.
    times : array_like, shape (N,)
        Strictly increasing sample times; the motion is treated as turning along the shortest arc
        between consecutive samples, so sample densely (every half frame, say).
    q : array_like, shape (N, ..., 4)
        The motion at each sample, time along the first axis.

    Returns
    -------
    ndarray, shape (N, ...)
        Fractional key indices in [0, K - 1]; samples before the first key get 0, after the last K - 1.

    Examples
    --------
    A motion that turns only in the second half of its interval (degrees about Z):

    >>> import numpy as np
    >>> times = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    >>> angles = np.radians([0.0, 0.0, 0.0, 45.0, 90.0])
    >>> q = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, np.sin(angles / 2)], axis=-1)
    >>> (np.round(turn_positions([0.0, 4.0], times, q), 4) + 0.0).tolist()
    [0.0, 0.0, 0.0, 0.5, 1.0]
    """
    key_times = _as_key_times(key_times)
    times = as_array(times, (), "times")
    q = as_unit_quaternions(q)
    if times.ndim != 1 or q.ndim < 2 or q.shape[0] != times.shape[0]:
        raise ValueError(f"times of shape (N,) and a motion of shape (N, ..., 4) are needed, got "
                         f"shapes {times.shape} and {q.shape}")
    if times.shape[0] > 1 and not np.all(np.diff(times) > 0):
        raise ValueError("sample times must be strictly increasing")
    batch = q.shape[1:-1]
    count = key_times.shape[0]
    if count == 1:
        return np.zeros(times.shape + batch)
    key_index = np.searchsorted(times, key_times)
    found = key_index < times.shape[0]
    found[found] = np.abs(times[key_index[found]] - key_times[found]) <= 1e-9 * np.maximum(
        1.0, np.abs(key_times[found]))
    if not found.all():
        raise ValueError(f"key time {key_times[np.argmin(found)]:g} is not among the sample times")
    turned = np.concatenate([np.zeros((1,) + batch), np.cumsum(angle_between(q[:-1], q[1:]), axis=0)])
    interval = np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, count - 2)
    start = turned[key_index[interval]]
    total = turned[key_index[interval + 1]] - start
    even = np.clip((times - key_times[interval]) / (key_times[interval + 1] - key_times[interval]), 0.0, 1.0)
    even = _fraction_axes(even, len(batch) + 2)
    still = total <= 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(still, even, (turned - start) / np.where(still, 1.0, total))
    positions = interval.reshape(even.shape) + np.clip(share, 0.0, 1.0)
    positions = np.where(_fraction_axes(times < key_times[0], len(batch) + 2), 0.0, positions)
    return np.where(_fraction_axes(times > key_times[-1], len(batch) + 2), float(count - 1), positions)


__all__ = ["PATHS", "quaternion_conjugate", "quaternion_log", "quaternion_exp", "squad_control_points",
           "squad_segment", "squad", "interpolate_keys", "uniform_positions", "turn_positions"]
