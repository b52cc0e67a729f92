"""Where to put keys: pure numpy planning shared by conversion and re-baking.

A rotation is resampled on a dense grid of frames (every frame and half frame of its range, plus its
keys), and new keys are chosen among those samples: the original key frames, extra keys where one
interval turns too far for a quaternion to follow, and, in adaptive mode, keys where the written
curves stray from the original by more than a tolerance. No bpy here.
"""

import numpy as np

from .. import rotmath
from ..rotmath._blocks import CACHE_BLOCK_SAMPLES

SAMPLES_PER_FRAME = 2  # every frame and half frame: the resolution of the fidelity check


# Bounds on the frames one job may sample. Blender stores frames as float32 numbers, which hold no
# half frame from 2**23 (8,388,608) on; and every frame and half frame of a range is sampled, so a
# range's length is what a job allocates.
LARGEST_FRAME = 8_000_000
MAX_FRAME_SPAN = 1_000_000


def frame_range_problem(start, end, what="the frame range", plural=False) -> "str | None":
    """Why frames `start` to `end` cannot be sampled, in a sentence about `what`, or None.

    Finite, at most :data:`LARGEST_FRAME` from frame 0 (float32 still holds half frames there) and
    at most :data:`MAX_FRAME_SPAN` frames long (each frame and half frame becomes a sample).
    `plural` says `what` takes a plural verb ("its keys span").
    """
    start, end = float(start), float(end)
    if not (np.isfinite(start) and np.isfinite(end)):
        return f"{what} must be finite numbers, got {start:g} to {end:g}"
    if max(abs(start), abs(end)) > LARGEST_FRAME:
        return (f"{what} {'reach' if plural else 'reaches'} beyond frame {LARGEST_FRAME:,} from frame 0 "
                f"(frames {start:g} to {end:g}): Blender stores frames as 32-bit floats, which cannot hold "
                "the half frames checked there; "
                + ("move the keys nearer to frame 0" if plural else f"use a range within {LARGEST_FRAME:,} frames of 0"))
    if end - start > MAX_FRAME_SPAN:
        return (f"{what} {'span' if plural else 'spans'} frames {start:g} to {end:g} ({end - start:,.0f} "
                f"frames), more than the {MAX_FRAME_SPAN:,} frames one run samples (every frame and half "
                "frame): " + ("split the animation into several actions" if plural
                            else "use a smaller range, or split the job into several ranges"))
    return None


def validate_frame_range(frame_range, what="the frame range", one_frame=True):
    """Raise ValueError with :func:`frame_range_problem`'s sentence when `frame_range` cannot be sampled,
    or when it ends before it starts; one frame is a range unless `one_frame` is False (an edit of the
    motion between frames: a conversion's bake, a re-bake, a smooth)."""
    if frame_range is None:
        return
    problem = frame_range_problem(*frame_range, what=what)
    start, end = float(frame_range[0]), float(frame_range[1])
    if problem is None and end < start:
        problem = f"{what} must not end before it starts, got {start:g} to {end:g}"
    if problem is None and end == start and not one_frame:
        problem = f"{what} must start before it ends, got {start:g} to {end:g}"
    if problem is not None:
        raise ValueError(problem)


def as_float32_frames(frames):
    """Frames as Blender stores them: rounded to float32 (returned as float64), shape kept."""
    return np.asarray(frames, dtype=np.float64).astype(np.float32).astype(np.float64)


def dense_frames(key_frames, start, end, samples_per_frame=SAMPLES_PER_FRAME, bake_step=None):
    """Sorted unique frames: every 1/samples_per_frame of a frame in [start, end], plus the keys.

    Parameters
    ----------
    key_frames : array_like, shape (K,)
        Float32 numbers (frames read from Blender are).
    start, end : float
        Range to sample; the grid starts at floor(start) and ends at ceil(end).
    bake_step : int, optional
        Also the frames :func:`bake_frames` gives for this range and step, so that they are samples.

    Returns
    -------
    ndarray, shape (N,)
        Float32 numbers (half frames are, up to :data:`LARGEST_FRAME`), in float64.
    """
    first, last = np.floor(start), np.ceil(end)
    count = int(round((last - first) * samples_per_frame)) + 1
    grid = first + np.arange(count) / samples_per_frame
    keys = np.asarray(key_frames, dtype=np.float64)
    keys = keys[(keys >= start) & (keys <= end)]
    parts = [grid[(grid >= start) & (grid <= end)], keys]
    if bake_step is not None:
        parts.append(bake_frames(start, end, bake_step, key_frames))
    return np.unique(np.concatenate(parts))


# Planned frames closer than this to a key are the key's frame (Blender snaps frames within 0.0001 of a
# key onto it).
_SAME_FRAME = 1e-4


def bake_frames(start, end, step, key_frames=None):
    """Frames start, start + step, ... and always `end` itself, so the last pose is kept.

    Worked out in float64 (a start such as 1.99999 plus 358 steps is not a float32 number), then
    rounded to the float32 frames keys are stored at; frames that round to one float32 frame, or that
    fall within 0.0001 of one of `key_frames`, become one frame (that key's). `end` is kept.

    Parameters
    ----------
    start, end : float
    step : float
        Positive.
    key_frames : array_like, shape (K,), optional
        Float32 frames of the keys already there (sorted).

    Returns
    -------
    ndarray, shape (M,)
        Strictly increasing float32 numbers, in float64, distinct as float32.
    """
    if step <= 0:
        raise ValueError(f"the bake step must be positive, got {step}")
    start, end = float(start), float(end)
    count = int(np.floor((end - start) / step + 1e-9)) + 1
    frames = start + np.arange(count, dtype=np.float64) * step
    frames = frames[frames < end - _SAME_FRAME]  # `end` itself is appended below
    if key_frames is not None and len(key_frames) and len(frames):
        keys = np.asarray(key_frames, dtype=np.float64)
        nearest = np.clip(np.searchsorted(keys, frames), 1, max(len(keys) - 1, 1))
        for candidate in (nearest - 1, np.minimum(nearest, len(keys) - 1)):
            close = np.abs(keys[candidate] - frames) <= _SAME_FRAME
            frames = np.where(close, keys[candidate], frames)
    frames = as_float32_frames(np.append(frames, end))
    return np.unique(frames)


def indices_of(frames, subset):
    """Indices into sorted `frames` of the frames in `subset` (each must be present)."""
    frames = np.asarray(frames)
    index = np.searchsorted(frames, subset)
    index = np.clip(index, 0, len(frames) - 1)
    # An absolute tolerance only: a relative one would match frames a whole frame apart near 1e5.
    if not np.allclose(frames[index], subset, rtol=0.0, atol=1e-6):
        raise ValueError("key frames must be among the sampled frames")
    return index


def cumulative_turn(q):
    """Angle turned from the first sample, in degrees, summed step by step along a quaternion track.

    Parameters
    ----------
    q : array_like, shape (N, 4)

    Returns
    -------
    ndarray, shape (N,)
    """
    steps = rotmath.angle_between(q[:-1], q[1:])
    return np.concatenate([[0.0], np.cumsum(steps)])


def split_long_turns(key_index, q, limit_deg=180.0, piece_deg=90.0, beyond_the_short_way=False):
    """Sample indices to add so that no interval between keys turns by more than `limit_deg`.

    Two quaternion keys cannot say which way round, or how many times, a rotation went between them:
    an interval that turns further than half a turn is cut into pieces of at most `piece_deg` (two at
    least), at the samples closest to equal shares of the turn.

    Parameters
    ----------
    key_index : array_like of int, shape (K,)
        Sorted indices of the keys among the samples.
    q : array_like, shape (N, 4)
        The dense quaternion track.
    beyond_the_short_way : bool
        Measure each interval's turn beyond the short way between its two keys: a path between the
        keys (a re-bake's) takes the short way, and only a detour of more than `limit_deg` (an Euler
        spin from 0 to 360 degrees: two identical poses) is cut; smaller detours are the path's to
        straighten.

    Returns
    -------
    ndarray of int
        Sorted sample indices of the extra keys (none of them an existing key).
    """
    key_index = np.asarray(key_index)
    if len(key_index) < 2:
        return np.zeros(0, dtype=int)
    start, end = key_index[:-1], key_index[1:]
    turned = cumulative_turn(q)
    interval_turn = turned[end] - turned[start]
    beyond = interval_turn - rotmath.angle_between(q[start], q[end]) if beyond_the_short_way else interval_turn
    long_ones = np.flatnonzero(beyond > limit_deg)
    if len(long_ones) == 0:
        return np.zeros(0, dtype=int)
    pieces = np.maximum(np.ceil(interval_turn[long_ones] / piece_deg).astype(int), 2)
    interval_of_cut = np.repeat(long_ones, pieces - 1)
    # m-th cut of an interval: 1..pieces-1, as a running count within each interval
    offsets = np.cumsum(pieces - 1) - (pieces - 1)
    share = np.arange(len(interval_of_cut)) - np.repeat(offsets, pieces - 1) + 1
    goal = turned[start[interval_of_cut]] + share * interval_turn[interval_of_cut] / np.repeat(pieces, pieces - 1)
    cuts = np.clip(np.searchsorted(turned, goal), start[interval_of_cut] + 1, end[interval_of_cut] - 1)
    return np.setdiff1d(cuts, key_index)


def worst_point(frames, deviation_deg):
    """(worst angle in degrees, its frame) of a deviation track; (0.0, None) when empty."""
    if len(deviation_deg) == 0:
        return 0.0, None
    index = int(np.argmax(deviation_deg))
    return float(deviation_deg[index]), float(frames[index])


def refinement(key_index, deviation_deg, tolerance_deg):
    """Sample indices to key next: the worst sample of each interval that strays beyond tolerance.

    Parameters
    ----------
    key_index : array_like of int, shape (K,)
        Sorted sample indices of the current keys.
    deviation_deg : array_like, shape (N,)
        Angle between the written curves and the original at each sample.
    tolerance_deg : float

    Returns
    -------
    ndarray of int
        Sorted new key indices, at most one per interval, none an existing key.
    """
    key_index = np.asarray(key_index)
    deviation = np.array(deviation_deg, dtype=np.float64)
    deviation[key_index] = -1.0  # a key already sits there
    bad = deviation > tolerance_deg
    if not bad.any():
        return np.zeros(0, dtype=int)
    # Intervals are numbered by the key before them; samples before the first key form interval -1.
    interval = np.searchsorted(key_index, np.arange(len(deviation)), side="right") - 1
    candidates = np.flatnonzero(bad)
    order = np.lexsort((-deviation[candidates], interval[candidates]))
    candidates = candidates[order]
    first_of_interval = np.ones(len(candidates), dtype=bool)
    first_of_interval[1:] = interval[candidates[1:]] != interval[candidates[:-1]]
    return np.sort(candidates[first_of_interval])


# Offsets, in frames, at which a rotation is sampled around each key to measure its slopes. Small
# enough to see the curve's own tangent, large enough that float32 curve values still resolve it
# (Blender also snaps frames within 0.0001 of a key onto the key).
SLOPE_OFFSET = 0.01


def slope_offset_at(frames, offset=SLOPE_OFFSET):
    """Per frame, the offset to sample either side of it: `offset`, or one float32 step of the frame
    where that is larger (from frame 262,144 on, frame + 0.01 rounds back to the frame in float32).

    Parameters
    ----------
    frames : array_like, shape (K,)

    Returns
    -------
    ndarray, shape (K,)
    """
    frames = np.asarray(frames, dtype=np.float64)
    float32_step = np.spacing(np.abs(frames).astype(np.float32)).astype(np.float64)
    return np.maximum(offset, float32_step)


def slope_offsets(frames=None):
    """Frame offsets around a key for :func:`one_sided_slopes`: -2d, -d, 0, d, 2d.

    Without `frames`, shape (5,) with d = SLOPE_OFFSET (for a path evaluated in float64). With
    `frames` (K,), shape (5, K): the offsets Blender's float32 evaluation actually takes around each
    frame (d from :func:`slope_offset_at`, each frame + offset rounded to float32), for curves
    evaluated as Blender does; pass them on to :func:`one_sided_slopes`.
    """
    factors = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    if frames is None:
        return SLOPE_OFFSET * factors
    frames = np.asarray(frames, dtype=np.float64)
    around = frames[None, :] + factors[:, None] * slope_offset_at(frames)[None, :]
    return as_float32_frames(around) - frames[None, :]


def one_sided_slopes(values_around, offsets=None):
    """Slopes per frame on the left and on the right of keys, second-order one-sided differences.

    Parameters
    ----------
    values_around : array_like, shape (5, K, C) or (5, K, T, C)
        Values at the offsets of :func:`slope_offsets` around each of K keys, C channels (of T
        targets), continuous.
    offsets : array_like, shape (5,) or (5, K), optional
        The offsets the values were taken at, when they are not the default ones (non-uniform
        steps are fine: three-point differences on each side).

    Returns
    -------
    left, right : ndarray, shape (K, C) or (K, T, C)
        Slopes of the curve arriving at and leaving each key (they differ at a kink).
    """
    v = np.asarray(values_around, dtype=np.float64)
    if offsets is None:
        left = (3.0 * v[2] - 4.0 * v[1] + v[0]) / (2.0 * SLOPE_OFFSET)
        right = (-3.0 * v[2] + 4.0 * v[3] - v[4]) / (2.0 * SLOPE_OFFSET)
        return left, right
    # (5, K or 1, 1, ...): one offset per key, the same for every channel (and every target)
    h = np.asarray(offsets, dtype=np.float64).reshape((5, -1) + (1,) * (v.ndim - 2))

    def side(near, far, v_near, v_far):
        """f'(0) from f(0), f(near), f(far): the derivative of the parabola through the three points."""
        return (-(near + far) / (near * far) * v[2] + far / (near * (far - near)) * v_near
                - near / (far * (far - near)) * v_far)

    return side(h[1], h[0], v[1], v[0]), side(h[3], h[4], v[3], v[4])


def offset_frames(frames, offset=SLOPE_OFFSET):
    """The frames `offset` before and after each frame, as Blender sees them (rounded to float32).

    Blender evaluates at float32 frames: far from frame 0 an offset of 0.01 frame is rounded by
    up to a few tenths of a percent, so slopes must divide by the steps actually taken; from frame
    262,144 on it would round to nothing, so the offset there is one float32 step of the frame
    (:func:`slope_offset_at`).

    Parameters
    ----------
    frames : array_like, shape (K,)
        Frames that are float32 numbers (key frames and half frames are).

    Returns
    -------
    before, after : ndarray, shape (K,)
        The float32 frames just before and just after.
    step_before, step_after : ndarray, shape (K,)
        frames - before and after - frames (positive).
    """
    frames = np.asarray(frames, dtype=np.float64)
    offset = slope_offset_at(frames, offset)
    before = as_float32_frames(frames - offset)
    after = as_float32_frames(frames + offset)
    return before, after, frames - before, after - frames


def side_bends(frames, track, index):
    """How a dense track bends on each side of some of its samples: second divided differences.

    On the left of sample i from samples i - 2, i - 1, i; on the right from i, i + 1, i + 2: each
    side's own bend, so a kink at the sample itself does not enter it. Zero where the track has no
    two samples on that side.

    Parameters
    ----------
    frames : array_like, shape (N,)
        Increasing sample frames.
    track : array_like, shape (N, C)
        Continuous values at the samples.
    index : array_like of int, shape (K,)

    Returns
    -------
    before, after : ndarray, shape (K, C)
        Per frame squared.
    """
    frames = np.asarray(frames, dtype=np.float64)
    track = np.asarray(track, dtype=np.float64)
    index = np.asarray(index, dtype=np.int64)
    count = len(frames)

    def bend(first):
        """Second divided difference of samples first, first + 1, first + 2 (zero out of range)."""
        valid = (first >= 0) & (first + 2 < count)
        a = np.clip(first, 0, max(count - 3, 0))
        b, c = np.minimum(a + 1, count - 1), np.minimum(a + 2, count - 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            h0, h1 = frames[b] - frames[a], frames[c] - frames[b]
            second = 2.0 * ((track[c] - track[b]) / h1[:, None] - (track[b] - track[a]) / h0[:, None]) \
                / (h0 + h1)[:, None]
        return np.where(valid[:, None], second, 0.0)

    return bend(index - 2), bend(index)


def key_slopes(values, before, after, step_before, step_after, bend_before, bend_after):
    """Slopes per frame on the left and on the right of keys, from one value on each side.

    Each side's first-order difference is corrected to second order by that side's bend
    (f' = (f(x + h) - f(x)) / h - h f'' / 2). The raw differences differ by about step * bend where
    the curve is smooth, and by the kink where it has one. Where they differ by no more than
    smoothness explains (2 * step * bend, plus 0.1% of the slope, plus 1e-6), both sides get the
    mean of the corrected ones (the central difference where both sides bend alike, and right too
    where the bend jumps, as at a curve's flat first key); at a kink each side keeps its own.

    Parameters
    ----------
    values, before, after : array_like, shape (K, C)
        Continuous values at the keys and at the frames just before and after (:func:`offset_frames`).
    step_before, step_after : array_like, shape (K,)
        The frame steps to those samples (positive).
    bend_before, bend_after : array_like, shape (K, C)
        Second derivatives of the curve on each side of the keys (:func:`side_bends`).

    Returns
    -------
    left, right : ndarray, shape (K, C)
        Slopes of the curve arriving at and leaving each key.
    """
    values, before, after = (np.asarray(v, dtype=np.float64) for v in (values, before, after))
    bend_before, bend_after = (np.asarray(v, dtype=np.float64) for v in (bend_before, bend_after))
    step_before = np.asarray(step_before, dtype=np.float64)[:, None]
    step_after = np.asarray(step_after, dtype=np.float64)[:, None]
    left = (values - before) / step_before
    right = (after - values) / step_after
    central = (after - before) / (step_before + step_after)  # only to scale the test
    bend = np.maximum(np.abs(bend_before), np.abs(bend_after))
    smooth = np.abs(right - left) <= 2.0 * np.maximum(step_before, step_after) * bend + 1e-3 * np.abs(central) + 1e-6
    left = left + 0.5 * step_before * bend_before
    right = right - 0.5 * step_after * bend_after
    mean = 0.5 * (left + right)
    return np.where(smooth, mean, left), np.where(smooth, mean, right)


def track_derivative(frames, track):
    """The derivative of a dense track at each sample, per frame, from the parabola through the sample
    and its two neighbours (the end samples: the chord to their one neighbour).

    Second-order accurate where the track is smooth over the three samples, as inside a curve's
    segment; at a key, where a curve may have a kink, :func:`key_slopes` gives each side its own.

    Parameters
    ----------
    frames : array_like, shape (N,)
        Increasing sample frames.
    track : array_like, shape (N, ...)

    Returns
    -------
    ndarray, shape of `track`
    """
    frames = np.asarray(frames, dtype=np.float64)
    track = np.asarray(track, dtype=np.float64)
    derivative = np.zeros_like(track)
    if len(frames) < 2:
        return derivative
    shape = (-1,) + (1,) * (track.ndim - 1)
    chords = np.diff(track, axis=0) / np.diff(frames).reshape(shape)  # (N - 1, ...)
    derivative[0], derivative[-1] = chords[0], chords[-1]
    if len(frames) > 2:
        h0, h1 = np.diff(frames)[:-1].reshape(shape), np.diff(frames)[1:].reshape(shape)
        # The parabola's slope at the middle sample: the chords weighted by the other side's step.
        derivative[1:-1] = (h1 * chords[:-1] + h0 * chords[1:]) / (h0 + h1)
    return derivative


# The sample grid of every fidelity check: every frame and half frame, and, wherever a motion turns
# faster than this between two samples, as many more samples as it takes to bring each step below it.
# Between samples a smooth motion that turns at most this far cannot hide a deviation the samples miss
# by more than a small fraction of it; the worst between samples is estimated from a parabola through
# the samples around each peak (:func:`deviation_envelope`).
MAX_SAMPLE_TURN_DEG = 5.0
# An interval between two samples is cut into at most this many pieces per refinement.
MAX_PIECES_PER_INTERVAL = 256


# Axis-angle axes shorter than this have no direction (rotmath refuses them): the identity.
_NO_AXIS = 1e-12


def channel_travel_deg(values, mode, at_least=0.0, unit=False):
    """How far a stored rotation track moves between consecutive samples, in degrees, at most.

    Measured on the stored channels, not on the rotations they give: an Euler track that swings two
    axes against each other near gimbal lock, or a quaternion track whose sign flips, moves far between
    two samples whose rotations are close, and Blender's per-channel interpolation follows the
    channels. Euler: the sum of the three angle steps (a bound of the rotation's turn). Quaternion: twice
    the angle of the 4D step (the turn of the normalized blend). Axis-angle: through its quaternion,
    plus the step of the angle.

    Parameters
    ----------
    values : array_like, shape (N, ..., C)
        Continuous stored values in `mode`, samples first.
    mode : str
    at_least : float
        Steps shorter than this many degrees may be given as 0 (they are not worked out exactly).
    unit : bool
        Quaternions only: the values are unit already.

    Returns
    -------
    ndarray, shape (N - 1, ...)
    """
    values = np.asarray(values, dtype=np.float64)
    if mode in rotmath.EULER_ORDERS:
        return np.degrees(np.abs(np.diff(values, axis=0)).sum(axis=-1))
    if mode == "AXIS_ANGLE":
        # A zero axis is the identity, as Blender plays it (nothing has set the property yet, say).
        no_axis = np.linalg.norm(values[..., 1:], axis=-1) < _NO_AXIS
        axis_angle = np.where(no_axis[..., None], (0.0, 0.0, 0.0, 1.0), values) if no_axis.any() else values
        q = rotmath.to_quaternion(axis_angle, "AXIS_ANGLE")
        return _quaternion_step_deg(q, at_least) + np.degrees(np.abs(np.diff(values[..., 0], axis=0)))
    if not unit:
        norm = np.linalg.norm(values, axis=-1, keepdims=True)
        values = values / np.where(norm > 0.0, norm, 1.0)
    return _quaternion_step_deg(values, at_least)


def _quaternion_step_deg(unit, at_least=0.0):
    """Twice the 4D angle between consecutive unit quaternions (the sign counts), in degrees; steps
    below `at_least` degrees may be 0 (only the squared chord is worked out for them)."""
    step = np.diff(unit, axis=0)
    chord_squared = np.einsum("...i,...i->...", step, step)
    travel = np.zeros(chord_squared.shape)
    if at_least >= 360.0:  # no step of unit quaternions is longer
        return travel
    longer = chord_squared > (2.0 * np.sin(np.radians(at_least) / 4.0)) ** 2 if at_least > 0.0 \
        else np.ones(chord_squared.shape, dtype=bool)
    if longer.any():
        travel[longer] = np.degrees(4.0 * np.arcsin(np.clip(0.5 * np.sqrt(chord_squared[longer]), 0.0, 1.0)))
    return travel


def rotation_travel_deg(q, at_least=0.0):
    """The angle each unit-quaternion track turns between consecutive samples (either sign), degrees;
    steps below `at_least` degrees may be 0 (only their dot product is worked out).

    Parameters
    ----------
    q : array_like, shape (N, ..., 4)

    Returns
    -------
    ndarray, shape (N - 1, ...)
    """
    q = np.asarray(q, dtype=np.float64)
    dot = np.abs(np.einsum("...i,...i->...", q[:-1], q[1:]))
    travel = np.zeros(dot.shape)
    if at_least >= 180.0:  # no turn between two rotations is longer
        return travel
    longer = dot < np.cos(np.radians(at_least) / 2.0) if at_least > 0.0 else np.ones(dot.shape, dtype=bool)
    if longer.any():
        travel[longer] = np.degrees(2.0 * np.arccos(np.clip(dot[longer], 0.0, 1.0)))
    return travel


def refined_frames(frames, travel_deg, max_turn_deg=None):
    """`frames` with every interval cut into equal pieces that each turn at most `max_turn_deg`.

    Parameters
    ----------
    frames : array_like, shape (N,)
        Increasing sample frames.
    travel_deg : array_like, shape (N - 1, ...)
        How far the motions measured turn over each interval (the largest over the trailing axes
        counts), from :func:`channel_travel_deg` or :func:`rotation_travel_deg`.

    Returns
    -------
    ndarray, shape (M,)
        The same array when no interval turns too far.
    """
    max_turn_deg = MAX_SAMPLE_TURN_DEG if max_turn_deg is None else max_turn_deg
    frames = np.asarray(frames, dtype=np.float64)
    travel = np.asarray(travel_deg, dtype=np.float64).reshape(len(frames) - 1, -1) if len(frames) > 1 \
        else np.zeros((0, 1))
    travel = np.where(np.isfinite(travel), travel, 0.0).max(axis=1, initial=0.0)
    pieces = np.clip(np.ceil(travel / max_turn_deg), 1, MAX_PIECES_PER_INTERVAL).astype(np.int64)
    long_intervals = np.flatnonzero(pieces > 1)
    if len(long_intervals) == 0:
        return frames
    counts = pieces[long_intervals] - 1
    interval = np.repeat(long_intervals, counts)
    share = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + 1) \
        / np.repeat(pieces[long_intervals], counts)
    extra = frames[interval] + share * (frames[interval + 1] - frames[interval])
    # Blender evaluates at float32 frames: keep the new samples distinct once rounded.
    extra = extra.astype(np.float32).astype(np.float64)
    return np.unique(np.concatenate([frames, extra]))


# Kinks are looked for down to this spacing of samples (a twelfth bisection of a frame): below it a
# motion that still bends is a jump, which no keys follow.
KINK_SMALLEST_STEP = 1.0 / 4096.0


def kink_misses(frames, q):
    """Per sample, how far the cubic through its two neighbours on each side misses it, in degrees
    (0 for the two samples at each end): how sharply the motion bends there, beyond what the samples
    around it show. A smooth motion's cubic misses by its fourth derivative times the fourth power of
    the spacing; a kink's (an IK chain reaching full stretch, a constraint's limit) by its change of
    speed times the spacing.

    Parameters
    ----------
    frames : array_like, shape (N,)
        Increasing sample frames.
    q : array_like, shape (N, ..., 4)
        Unit quaternions, each in the hemisphere of the one before (``rotmath.quaternion_continuous``).

    Returns
    -------
    ndarray, shape (N, ...)
    """
    frames = np.asarray(frames, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    misses = np.zeros(q.shape[:-1])
    if len(frames) < 5:
        return misses
    around = np.arange(2, len(frames) - 2)[:, None] + np.array([-2, -1, 1, 2])  # (N - 4, 4)
    predicted = _cubic_through(frames, q, around, frames[2:-2])
    misses[2:-2] = rotmath.angle_between(predicted, q[2:-2])  # (normalises the cubic's values)
    return misses


def refined_at_kinks(frames, q, limit_deg):
    """`frames` with the intervals on both sides of each kink halved: of each sample that the cubic
    through its neighbours misses by more than `limit_deg` (:func:`kink_misses`; each halving halves a
    kink's miss).

    Parameters
    ----------
    frames, q : as for :func:`kink_misses`
    limit_deg : float

    Returns
    -------
    ndarray, shape (M,)
        The same array when there is no kink (or the intervals are down to :data:`KINK_SMALLEST_STEP`).
    """
    frames = np.asarray(frames, dtype=np.float64)
    misses = kink_misses(frames, q).reshape(len(frames), -1).max(axis=1, initial=0.0)
    kinks = np.flatnonzero(misses > limit_deg)
    if len(kinks) == 0:
        return frames
    intervals = np.unique(np.concatenate([kinks - 1, kinks]))
    intervals = intervals[np.diff(frames)[intervals] > 2.0 * KINK_SMALLEST_STEP]
    extra = 0.5 * (frames[intervals] + frames[intervals + 1])
    extra = extra.astype(np.float32).astype(np.float64)  # (Blender evaluates at float32 frames)
    return np.unique(np.concatenate([frames, extra]))


def _cubic_through(frames, values, nodes, at):
    """The cubic through `values` (N, ...) at the samples `nodes` (M, 4), evaluated at `at` (M,)."""
    x = frames[nodes]  # (M, 4)
    result = 0.0
    for k in range(4):
        weight = np.ones(len(at))
        for m in range(4):
            if m != k:
                weight = weight * (at - x[:, m]) / (x[:, k] - x[:, m])
        result = result + weight.reshape((-1,) + (1,) * (values.ndim - 1)) * values[nodes[:, k]]
    return result


def with_midpoints(frames, q):
    """The samples with the midpoint of every interval added, the rotation there from the cubic
    through the two samples on each side (normalised): between samples no coarser than
    :func:`refined_frames` and :func:`refined_at_kinks` leave them, it is the motion within a small
    share of a kink's limit (a smooth motion's cubic misses by its fourth derivative times the fourth
    power of the spacing).

    Parameters
    ----------
    frames : array_like, shape (N,)
    q : array_like, shape (N, ..., 4)
        Unit quaternions, each in the hemisphere of the one before.

    Returns
    -------
    frames : ndarray, shape (N + M,)
        M = N - 1 midpoints, fewer where two samples are one float32 step apart (no frame between).
    q : ndarray, shape (N + M, ..., 4)
    is_sample : ndarray of bool, shape (N + M,)
        Where the given samples are.
    """
    frames = np.asarray(frames, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if len(frames) < 4:
        return frames, q, np.ones(len(frames), dtype=bool)
    middle = (0.5 * (frames[:-1] + frames[1:])).astype(np.float32).astype(np.float64)
    # Samples one float32 step apart (a jump resolved as far as Blender's frames go) have no midpoint.
    interval = np.flatnonzero((middle > frames[:-1]) & (middle < frames[1:]))
    first = np.clip(interval - 1, 0, len(frames) - 4)
    between = _cubic_through(frames, q, first[:, None] + np.arange(4), middle[interval])
    between /= np.linalg.norm(between, axis=-1, keepdims=True)
    # Each midpoint goes after the sample that starts its interval.
    order = np.argsort(np.concatenate([2 * np.arange(len(frames)), 2 * interval + 1]), kind="stable")
    all_frames = np.concatenate([frames, middle[interval]])[order]
    all_q = np.concatenate([q, between])[order]
    is_sample = np.concatenate([np.ones(len(frames), dtype=bool), np.zeros(len(interval), dtype=bool)])[order]
    return all_frames, all_q, is_sample


def deviation_envelope(frames, deviation_deg):
    """Per sample, the deviation there or the peak a parabola through it and its neighbours reaches.

    Sampled deviations miss the top of a peak that falls between two samples; a parabola through the
    three samples around each local maximum estimates it. Each estimate is at least the sample's own
    value, so the worst of the envelope never under-states the worst of the samples.

    Parameters
    ----------
    frames : array_like, shape (N,)
    deviation_deg : array_like, shape (N, ...)

    Returns
    -------
    ndarray, shape (N, ...)
    """
    d = np.asarray(deviation_deg, dtype=np.float64)
    envelope = d.copy()
    if len(d) < 3:
        return envelope
    x = np.asarray(frames, dtype=np.float64).reshape((-1,) + (1,) * (d.ndim - 1))
    h0, h1 = x[1:-1] - x[:-2], x[2:] - x[1:-1]
    left, middle, right = d[:-2], d[1:-1], d[2:]
    peak = (middle >= left) & (middle >= right) & ((middle > left) | (middle > right))
    with np.errstate(invalid="ignore", divide="ignore"):
        slope0, slope1 = (middle - left) / h0, (right - middle) / h1
        curvature = (slope1 - slope0) / (h0 + h1)  # half the second derivative, negative at a peak
        # The vertex of the parabola through the three samples, relative to the middle one.
        shift = -(slope0 * h1 + slope1 * h0) / (h0 + h1) / (2.0 * curvature)
        top = middle + (slope0 * h1 + slope1 * h0) / (h0 + h1) * shift + curvature * shift ** 2
    usable = peak & (curvature < 0.0) & np.isfinite(top) & (np.abs(shift) <= np.maximum(h0, h1))
    envelope[1:-1] = np.where(usable, np.maximum(top, middle), middle)
    return envelope


# A track's step between two samples is steady below a turn of 90 degrees: a unit quaternion's dot with
# the next above cos(45 degrees).
_STEADY_STEP_DOT = float(np.cos(np.radians(45.0)))


def with_half_turns(envelope, before, after, trusted=None):
    """`envelope` (N, ...) of the angle between two tracks of unit quaternions, raised to 180 degrees next
    to every interval between samples where half a turn lies between them.

    Each track continuous in sign from sample to sample, their signed dot product is continuous too:
    where it changes sign between two samples, the rotations are half a turn apart somewhere in between.
    The angle there (2 acos |dot|) has a cusp, which no parabola through the samples reaches (at 0.25
    frame spacing a swing of 18 degrees a frame showed 178.0 where 179.98 played). The sample of the
    two with the larger envelope gets 180. Only where both tracks move steadily between the two samples
    (each within 90 degrees of turn): a jump (CONSTANT keys; q to -q, one rotation) is no crossing.

    Parameters
    ----------
    envelope : array_like, shape (N, ...)
        From :func:`deviation_envelope`.
    before, after : array_like, shape (N, ..., 4)
        The two tracks, each continuous in sign.
    trusted : array_like of bool, shape (N,), optional
        Samples that are on their track (False: an estimate, whose sign may be another); intervals that
        end on one are left as they are.

    Returns
    -------
    ndarray, shape (N, ...)
    """
    envelope = np.asarray(envelope, dtype=np.float64)
    before, after = np.asarray(before, dtype=np.float64), np.asarray(after, dtype=np.float64)
    dot = np.einsum("...i,...i->...", before, after)
    steady = ((np.einsum("...i,...i->...", before[:-1], before[1:]) > _STEADY_STEP_DOT)
              & (np.einsum("...i,...i->...", after[:-1], after[1:]) > _STEADY_STEP_DOT))
    crossing = (dot[:-1] * dot[1:] < 0.0) & steady  # (N - 1, ...)
    if trusted is not None:
        trusted = np.asarray(trusted, dtype=bool)
        crossing &= (trusted[:-1] & trusted[1:]).reshape((-1,) + (1,) * (crossing.ndim - 1))
    if not crossing.any():
        return envelope
    left_larger = envelope[:-1] >= envelope[1:]
    half_turn = np.zeros(envelope.shape, dtype=bool)
    half_turn[:-1] |= crossing & left_larger
    half_turn[1:] |= crossing & ~left_larger
    return np.where(half_turn, np.maximum(envelope, 180.0), envelope)


# Samples per frame inside segments whose shape no sample chord reveals (easing interpolations such as
# ELASTIC and BOUNCE wiggle between half frames).
EASED_SAMPLES_PER_FRAME = 8


def segment_frames(segment_starts, segment_ends, samples_per_frame=EASED_SAMPLES_PER_FRAME):
    """Every 1/samples_per_frame of a frame inside each segment [start, end], ends included.

    Parameters
    ----------
    segment_starts, segment_ends : array_like, shape (S,)

    Returns
    -------
    ndarray, shape (M,), sorted and unique
    """
    starts = np.asarray(segment_starts, dtype=np.float64)
    ends = np.asarray(segment_ends, dtype=np.float64)
    if len(starts) == 0:
        return np.zeros(0)
    counts = np.maximum(np.ceil((ends - starts) * samples_per_frame).astype(np.int64), 1)
    owner = np.repeat(np.arange(len(starts)), counts + 1)
    share = (np.arange(owner.size) - np.repeat(np.cumsum(counts + 1) - (counts + 1), counts + 1)) \
        / np.repeat(counts, counts + 1)
    frames = starts[owner] + share * (ends[owner] - starts[owner])
    return np.unique(frames.astype(np.float32).astype(np.float64))


def _hermite_basis(t):
    """(h00, h01, h10, h11) of cubic Hermite segments at parameters t in [0, 1]."""
    t2, t3 = t * t, t * t * t
    return 2.0 * t3 - 3.0 * t2 + 1.0, -2.0 * t3 + 3.0 * t2, t3 - 2.0 * t2 + t, t3 - t2


class _Segments:
    """Where the samples from the first key to the last (N_span, the keys included) fall: per sample,
    its segment (a key starts its own; the last key ends the last one), that segment's length in
    frames and the cubic Hermite basis at its position (at a key, exactly its value and no slope)."""

    def __init__(self, frames, key_index):
        first, last = int(key_index[0]), int(key_index[-1])
        self.span = slice(first, last + 1)
        self.key_frames = frames[key_index]
        self.at_key = np.zeros(last + 1 - first, dtype=bool)
        self.at_key[key_index - first] = True
        # The keys up to each sample, counted in one pass (key_index is sorted: the same as a search).
        self.segment = np.cumsum(self.at_key, dtype=np.int64)
        self.segment -= 1
        self.segment[-1] -= 1  # the last key: the end (t = 1) of the last segment
        self.gap = self.key_frames[1:] - self.key_frames[:-1]  # (K - 1,)
        span_gap = np.take(self.gap, self.segment)
        self.span_gap = span_gap[:, None]
        t = (frames[self.span] - np.take(self.key_frames, self.segment)) / span_gap
        self.h00, self.h01, self.h10, self.h11 = (basis[:, None] for basis in _hermite_basis(t))

    def key_part(self, key_values):
        """The segments' values at their samples with zero slopes at the keys, (N_span, C)."""
        values = self.h00 * np.take(key_values, self.segment, axis=0)
        values += self.h01 * np.take(key_values, self.segment + 1, axis=0)
        return values

    def cubic(self, key_part, left, right):
        """The segments' values at their samples, (N_span, C), from their :meth:`key_part`."""
        # (np.take along axis 0 gathers rows several times faster than fancy indexing)
        slopes = self.h10 * np.take(right, self.segment, axis=0)
        slopes += self.h11 * np.take(left, self.segment + 1, axis=0)
        slopes *= self.span_gap
        slopes += key_part
        return slopes

    def fit_sums(self, key_part, track):
        """Per segment, the sums its least-squares slopes need, (K - 1, 3 + 2 C): a a, a b, b b, then
        a r and b r per channel (a and b the slopes' weights at each sample, r the track's residual
        from the cubic with zero slopes, its :meth:`key_part`)."""
        residual = track[self.span] - key_part  # (zero at the keys, whose a and b are too)
        a, b = (self.span_gap * self.h10)[:, 0], (self.span_gap * self.h11)[:, 0]
        count, channels = len(self.gap), track.shape[1]
        sums = np.empty((count, 3 + 2 * channels))
        for column, weights in enumerate([a * a, a * b, b * b] + [a * residual[:, c] for c in range(channels)]
                                         + [b * residual[:, c] for c in range(channels)]):
            sums[:, column] = np.bincount(self.segment, weights=weights, minlength=count)[:count]
        return sums


# Samples (rows of every channel) per block of fitted_track: its temporaries stay in the processor's cache.
_FIT_BLOCK_ROWS = CACHE_BLOCK_SAMPLES // 4


def _key_blocks(key_index, rows=None):
    """Runs of keys (first, last; indices into `key_index`) whose samples, from the first key to the
    last, are about `rows` or fewer (a longer segment is a block of its own); neighbours share a key."""
    rows = _FIT_BLOCK_ROWS if rows is None else rows
    ends = [0]
    while ends[-1] < len(key_index) - 1:
        reach = np.searchsorted(key_index, key_index[ends[-1]] + rows, side="right") - 1
        ends.append(max(int(reach), ends[-1] + 1))
    return list(zip(ends[:-1], ends[1:]))


def _fit(sums, gap, left, right, smooth):
    """:func:`fitted_slopes` from each segment's sums (:meth:`_Segments.fit_sums`)."""
    channels = left.shape[1]
    aa, ab, bb = sums[:, 0:1], sums[:, 1:2], sums[:, 2:3]
    ar, br = sums[:, 3:3 + channels], sums[:, 3 + channels:]
    # Ridge towards the track's own slopes: weight a small share of the segment's own.
    weight = 1e-3 * (aa + bb) + 1e-9 * gap[:, None] ** 2
    aa, bb = aa + weight, bb + weight
    ar, br = ar + weight * right[:-1], br + weight * left[1:]
    determinant = aa * bb - ab * ab
    new_right, new_left = right.copy(), left.copy()
    new_right[:-1] = (bb * ar - ab * br) / determinant
    new_left[1:] = (aa * br - ab * ar) / determinant
    mean = 0.5 * (new_left + new_right)
    interior = np.zeros(len(left), dtype=bool)
    interior[1:-1] = True
    one_tangent = np.asarray(smooth) & interior[:, None]
    return np.where(one_tangent, mean, new_left), np.where(one_tangent, mean, new_right)


def fitted_slopes(frames, key_index, track, left, right, smooth):
    """Slopes at keys that make the Hermite segments between them follow a dense track best.

    For each segment, its two inner slopes are the least-squares fit of the segment's cubic to the
    samples inside it (values at the keys fixed), drawn a little towards the given slopes so that a
    segment with few samples stays determined; at a key where the track is smooth the two sides get
    their mean (one tangent, no kink). The first key's left slope and the last key's right slope are
    the given ones (what extrapolation follows).

    Parameters
    ----------
    frames : array_like, shape (N,)
    key_index : array_like of int, shape (K,)
    track : array_like, shape (N, C)
    left, right : array_like, shape (K, C)
        The track's own slopes at the keys (:func:`key_slopes`).
    smooth : array_like of bool, shape (K, C)
        Where the track has one tangent at the key.

    Returns
    -------
    left, right : ndarray, shape (K, C)
    """
    return fitted_track(frames, key_index, track, left, right, smooth, values=False)[:2]


def fitted_track(frames, key_index, track, left, right, smooth, constant=None, linear_extrapolation=False,
                 values=True):
    """:func:`fitted_slopes`, and the curves their keys give at every sample: keys at samples
    `key_index` with Bezier handles along the slopes reaching a third of the way (segments that are
    cubic Hermite segments, as ``conversion.bezier_block`` writes them).

    Parameters
    ----------
    frames, key_index, track, left, right, smooth
        As for :func:`fitted_slopes`.
    constant : array_like of bool, shape (K,), optional
        Keys whose segment holds its value (CONSTANT interpolation).
    linear_extrapolation : bool
        Before the first and after the last key the curves go on along the end slopes (else they hold).

    Returns
    -------
    left, right : ndarray, shape (K, C)
    curves : ndarray, shape (N, C)
        (None when `values` is False.)
    """
    frames = np.asarray(frames, dtype=np.float64)
    track = np.asarray(track, dtype=np.float64)
    key_index = np.asarray(key_index)
    left, right = np.array(left, dtype=np.float64), np.array(right, dtype=np.float64)
    key_values = track[key_index]
    blocks = []
    if len(key_index) >= 2:
        # Block by block of keys: the sums of each segment, then the slopes of all, then the curves.
        blocks = []
        for first, last in _key_blocks(key_index):
            segments = _Segments(frames, key_index[first:last + 1])
            blocks.append((first, last, segments, segments.key_part(key_values[first:last + 1])))
        sums = np.concatenate([segments.fit_sums(key_part, track) for _, _, segments, key_part in blocks])
        left, right = _fit(sums, np.diff(frames[key_index]), left, right, smooth)
    if not values:
        return left, right, None
    curves = np.empty_like(track)
    curves[key_index] = key_values
    holding = constant is not None and np.any(constant)
    for first, last, segments, key_part in blocks:
        keys = slice(first, last + 1)
        span = curves[segments.span]
        span[:] = segments.cubic(key_part, left[keys], right[keys])
        if holding:
            holds = np.asarray(constant)[keys][segments.segment] & ~segments.at_key
            span[holds] = key_values[keys][segments.segment[holds]]
    key_frames = frames[key_index]
    before, after = np.flatnonzero(frames < key_frames[0]), np.flatnonzero(frames > key_frames[-1])
    curves[before] = key_values[0] + (left[0] * (frames[before] - key_frames[0])[:, None]
                                      if linear_extrapolation else 0.0)
    curves[after] = key_values[-1] + (right[-1] * (frames[after] - key_frames[-1])[:, None]
                                      if linear_extrapolation else 0.0)
    return left, right, curves
