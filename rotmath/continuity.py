"""Continuity of rotation tracks: one representation per sample that follows on from the last.

A rotation has many stored forms: q and -q; two Euler branches, each with whole turns on every axis;
(angle, axis) and (-angle, -axis) plus whole turns. Curves interpolate the stored numbers, so a track
must use, at each sample, the form closest to the previous one. These functions do that without a
Python loop: the choice at each sample depends on the choice before, but only through a sign or a
branch bit, and a chain of bits is solved with cumulative sums.

Tracks have time along the first axis: shape (T, ..., n) holds independent tracks in the middle axes.
"""

import numpy as np

from ._checks import as_array, as_unit_quaternions, check_mode, check_order
from .conversions import (
    _wrap_angle, axis_angle_to_quaternion, euler_axes, euler_other_branch, from_quaternion,
)

# |cos(middle angle)| below which an Euler triple is exactly at gimbal lock (float64 noise of an exact
# +-90 degree angle is near 6e-17). There the first and last angle only matter through their sum or
# difference, and the split is chosen to be closest to the reference.
_LOCKED_COS = 1e-10


def _as_track(euler, name="Euler angles"):
    euler = as_array(euler, (3,), name)
    if euler.ndim < 2:
        raise ValueError(f"{name} of a track must have shape (T, ..., 3), got shape {euler.shape}")
    return euler


_TWO_PI = 2.0 * np.pi


def _l1_turn_distance(a, b):
    """Sum over the last axis (3) of |a - b|, each difference moved by whole turns into [-pi, pi].

    The same numbers as ``np.abs(_wrap_angle(a - b)).sum(axis=-1)``, with fewer passes and
    temporaries (numpy reduces a short last axis slowly).
    """
    difference = np.subtract(a, b)
    turns = np.divide(difference, _TWO_PI)
    np.rint(turns, out=turns)
    turns *= _TWO_PI
    difference -= turns
    np.abs(difference, out=difference)
    return difference[..., 0] + difference[..., 1] + difference[..., 2]


def _split_at_lock(euler, reference, order):
    """At exact lock, move the free first/last split of `euler` as close to `reference` as possible.

    At middle angle +-90 degrees only first + t * last is defined (t = +-1 by order parity and the sign
    of the middle angle). Among the triples with that combination, the one nearest `reference` in
    the least-squares sense shares the combination's offset equally between the two angles.
    """
    (i, j, k), parity = euler_axes(order)
    t = -parity * np.sign(np.sin(euler[..., j]))
    offset = _wrap_angle(euler[..., i] + t * euler[..., k] - (reference[..., i] + t * reference[..., k]))
    result = euler.copy()
    result[..., i] = reference[..., i] + 0.5 * offset
    result[..., k] = reference[..., k] + 0.5 * t * offset
    result[..., j] = reference[..., j] + _wrap_angle(euler[..., j] - reference[..., j])
    return result


def _is_locked(euler, order):
    (_, j, _), _ = euler_axes(order)
    return np.abs(np.cos(euler[..., j])) < _LOCKED_COS


def euler_compatible(euler, order, reference):
    """For each sample, the Euler triple of the same rotation closest to its reference.

    Candidates are both branches, each with every axis moved by whole turns to lie within 180 degrees
    of the reference; the closer branch (sum of absolute differences) wins, as in mathutils'
    ``to_euler(order, compat)``. At exact gimbal lock the free split of the first and last angle is
    chosen closest to the reference too.

    Parameters
    ----------
    euler : array_like, shape (..., 3)
        Radians in the x, y, z slots, on any branch.
    order : str
        One of Blender's six Euler orders.
    reference : array_like, shape broadcastable to `euler`

    Returns
    -------
    ndarray, shape (..., 3)
    """
    check_order(order)
    euler = as_array(euler, (3,), "Euler angles")
    reference = as_array(reference, (3,), "reference Euler angles")
    euler, reference = np.broadcast_arrays(euler, reference)
    other = euler_other_branch(euler, order)
    use_other = _l1_turn_distance(other, reference) < _l1_turn_distance(euler, reference)
    chosen = np.where(use_other[..., None], other, euler)
    result = reference + _wrap_angle(chosen - reference)
    locked = _is_locked(euler, order)
    if locked.any():
        result = np.where(locked[..., None], _split_at_lock(euler, reference, order), result)
    return result


def _chain_states(next_state_if_0, next_state_if_1, first_state):
    """States of a chain of two-state maps, without a loop.

    ``state[0] = first_state`` and ``state[t] = f_t(state[t - 1])``, where ``f_t(0)`` and ``f_t(1)``
    are given for t >= 1 (index 0 of the inputs is ignored). A map that sends both states to one value
    resets the chain; between resets, identity and swap maps only toggle it, so the state is the
    value at the last reset XOR the parity of the swaps since.

    Parameters
    ----------
    next_state_if_0, next_state_if_1 : ndarray of bool, shape (T, ...)
    first_state : ndarray of bool, shape (...)

    Returns
    -------
    ndarray of bool, shape (T, ...)
    """
    resets = next_state_if_0 == next_state_if_1
    swaps = next_state_if_0 & ~next_state_if_1
    resets[0] = True
    swaps[0] = False
    reset_value = np.where(resets, next_state_if_0, False)
    reset_value[0] = first_state
    time = np.arange(resets.shape[0]).reshape((-1,) + (1,) * (resets.ndim - 1))
    last_reset = np.maximum.accumulate(np.where(resets, time, 0), axis=0)
    swap_count = np.cumsum(swaps, axis=0)
    swaps_since_reset = swap_count - np.take_along_axis(swap_count, last_reset, axis=0)
    return np.take_along_axis(reset_value, last_reset, axis=0) ^ (swaps_since_reset % 2 == 1)


def _forward_fill_index(valid):
    """For each sample, the index of the last valid sample at or before it (-1 if none), along axis 0."""
    time = np.arange(valid.shape[0]).reshape((-1,) + (1,) * (valid.ndim - 1))
    return np.maximum.accumulate(np.where(valid, time, -1), axis=0)


def euler_continuous(euler, order, reference=None):
    """Make an Euler track continuous: each sample the triple closest to the one before.

    The vectorized counterpart of calling mathutils' ``to_euler(order, previous)`` sample after sample:
    of all triples equal to a sample's rotation (two branches, whole turns on each axis), the one closest
    to the previous output is taken, so 180-degree wraps and branch flips disappear and turns keep
    counting. At exact gimbal lock the free split follows the last sample before it that is not locked.

    Parameters
    ----------
    euler : array_like, shape (T, ..., 3)
        Radians in the x, y, z slots, time along the first axis, on any branch (for example the
        principal values of :func:`rotmath.quaternion_to_euler`).
    order : str
        One of Blender's six Euler orders.
    reference : array_like, shape (..., 3), optional
        The first sample is made compatible with it. Without one, the first sample is kept as given.

    Returns
    -------
    ndarray, shape (T, ..., 3)
        The same rotations, continuous along the first axis.
    """
    check_order(order)
    euler = _as_track(euler)
    other = euler_other_branch(euler, order)
    branches = np.stack([euler, other])  # (2, T, ..., 3)
    locked = _is_locked(euler, order)

    # The branch choice chains over samples that are not locked; a locked sample has one rotation
    # for both branches and is placed afterwards.
    free = ~locked
    any_locked = bool(locked.any())
    if any_locked:
        previous_free = _forward_fill_index(free)
        previous_free = np.concatenate([np.full_like(previous_free[:1], -1), previous_free[:-1]])
        gather = np.maximum(previous_free, 0)[..., None]
        previous_branches = np.take_along_axis(branches, np.broadcast_to(gather, (2,) + euler.shape), axis=1)
    else:  # the usual case: the previous free sample is the previous sample
        previous_free = np.arange(-1, euler.shape[0] - 1).reshape((-1,) + (1,) * (euler.ndim - 2))
        previous_free = np.broadcast_to(previous_free, locked.shape)
        previous_branches = np.concatenate([branches[:, :1], branches[:, :-1]], axis=1)
    has_previous = previous_free >= 0
    # distance(p, q): from branch p of the previous free sample to branch q of this one.
    next_if_0 = (_l1_turn_distance(other, previous_branches[0])
                 < _l1_turn_distance(euler, previous_branches[0]))
    next_if_1 = (_l1_turn_distance(other, previous_branches[1])
                 < _l1_turn_distance(euler, previous_branches[1]))
    # Locked samples and samples with no free predecessor keep the state they are given.
    keep = locked | ~has_previous
    next_if_0 = np.where(keep, False, next_if_0)
    next_if_1 = np.where(keep, True, next_if_1)
    if reference is None:
        first_state = np.zeros(euler.shape[1:-1], dtype=bool)
    else:
        reference = np.broadcast_to(as_array(reference, (3,), "reference Euler angles"), euler.shape[1:])
        first_state = _l1_turn_distance(other[0], reference) < _l1_turn_distance(euler[0], reference)
    # A free sample without a free predecessor starts the chain afresh from its own best branch.
    starts = free & ~has_previous
    if reference is None:
        next_if_0 = np.where(starts, False, next_if_0)
        next_if_1 = np.where(starts, False, next_if_1)
    elif any_locked:
        starts_other = _l1_turn_distance(other, reference) < _l1_turn_distance(euler, reference)
        next_if_0 = np.where(starts, starts_other, next_if_0)
        next_if_1 = np.where(starts, starts_other, next_if_1)
    else:  # only the first sample starts a chain, and its state is first_state
        next_if_0[0] = next_if_1[0] = first_state
    use_other = _chain_states(next_if_0, next_if_1, first_state)
    chosen = np.where(use_other[..., None], other, euler)

    if any_locked:
        # Split each locked sample to follow the last free sample before it; before the first free
        # sample, follow the reference, or else the first free sample after it.
        source = _forward_fill_index(free)
        if reference is None:
            following = np.flip(_forward_fill_index(np.flip(free, axis=0)), axis=0)
            following = np.where(following >= 0, free.shape[0] - 1 - following, -1)
            source = np.where(source >= 0, source, following)
        anchor = np.take_along_axis(chosen, np.maximum(source, 0)[..., None], axis=0)
        if reference is not None:
            anchor = np.where((source < 0)[..., None], reference, anchor)
        chosen = np.where(locked[..., None], _split_at_lock(chosen, anchor, order), chosen)

    # Whole turns: each step is the shortest way round, added up from the first sample.
    start = chosen[:1] if reference is None else (reference + _wrap_angle(chosen[0] - reference))[None]
    steps = _wrap_angle(np.diff(chosen, axis=0))
    return np.concatenate([start, start + np.cumsum(steps, axis=0)], axis=0)


def quaternion_compatible(q, reference):
    """Each quaternion, negated where that brings it into its reference's hemisphere.

    Parameters
    ----------
    q, reference : array_like, shape (..., 4), broadcastable
        Quaternions (w, x, y, z); `q` is normalized here.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    q = as_unit_quaternions(q)
    reference = as_array(reference, (4,), "reference quaternions")
    flip = (q * reference).sum(axis=-1) < 0.0
    return np.where(flip[..., None], -q, q)


def quaternion_continuous(q, reference=None):
    """Make a quaternion track continuous: each sample in the hemisphere of the one before.

    Blender interpolates quaternion channels one by one, so consecutive keys with a negative dot
    product make the rotation swing the long way round. Negating the right samples keeps every pose
    and removes that.

    Parameters
    ----------
    q : array_like, shape (T, ..., 4)
        Quaternions (w, x, y, z), time along the first axis; normalized here.
    reference : array_like, shape (..., 4), optional
        The first sample is brought into its hemisphere. Without one, the first sample keeps its sign.

    Returns
    -------
    continuous : ndarray, shape (T, ..., 4)
    flipped : ndarray of bool, shape (T, ...)
        Which samples were negated.
    """
    q = as_unit_quaternions(q)
    if q.ndim < 2:
        raise ValueError(f"quaternions of a track must have shape (T, ..., 4), got shape {q.shape}")
    crossings = np.empty(q.shape[:-1], dtype=bool)
    crossings[1:] = (q[1:] * q[:-1]).sum(axis=-1) < 0.0
    if reference is None:
        crossings[0] = False
    else:
        reference = as_array(reference, (4,), "reference quaternions")
        crossings[0] = (q[0] * reference).sum(axis=-1) < 0.0
    flipped = np.cumsum(crossings, axis=0) % 2 == 1
    return np.where(flipped[..., None], -q, q), flipped


def axis_angle_compatible(axis_angle, reference):
    """For each sample, the stored axis-angle of the same rotation closest to its reference.

    (angle, axis), (-angle, -axis) and (angle + 2 pi n, axis) are one rotation: the axis sign is
    the one closer to the reference axis, then the angle the one within half a turn of the
    reference angle, as one step of :func:`axis_angle_continuous` from the reference would choose.
    Where the angle is a whole number of turns the axis does not matter and the reference's is taken.

    Parameters
    ----------
    axis_angle : array_like, shape (..., 4)
        (angle, x, y, z); axes are normalized here (a zero axis is refused).
    reference : array_like, shape broadcastable to `axis_angle`
        (angle, x, y, z) to be close to.

    Returns
    -------
    ndarray, shape (..., 4)
        With unit axes.
    """
    axis_angle = as_array(axis_angle, (4,), "axis-angle rotations")
    reference = as_array(reference, (4,), "reference axis-angle")
    axis_angle, reference = np.broadcast_arrays(axis_angle, reference)
    axis_angle_to_quaternion(axis_angle)  # refuses zero axes and non-finite values with their index
    angle = axis_angle[..., 0]
    axis = axis_angle[..., 1:] / np.linalg.norm(axis_angle[..., 1:], axis=-1, keepdims=True)
    reference_axis = reference[..., 1:]
    reference_norm = np.linalg.norm(reference_axis, axis=-1, keepdims=True)
    no_axis = (np.abs(np.sin(0.5 * angle)) <= 1e-9) & (reference_norm[..., 0] > 0.0)
    if no_axis.any():
        axis = np.where(no_axis[..., None], reference_axis / np.where(reference_norm > 0.0, reference_norm, 1.0),
                        axis)
    sign = np.where((axis * reference_axis).sum(axis=-1) < 0.0, -1.0, 1.0)
    angle = reference[..., 0] + _wrap_angle(sign * angle - reference[..., 0])
    return np.concatenate([angle[..., None], axis * sign[..., None]], axis=-1)


def axis_angle_continuous(axis_angle, reference=None):
    """Make an axis-angle track continuous: unit axes that do not jump, angles that keep counting.

    (angle, axis), (-angle, -axis) and (angle + 2 pi n, axis) are one rotation. Each sample takes the
    axis sign closest to the sample before and the angle by the shortest way round from it, so a turn
    that passes through zero keeps its axis and a spin keeps counting past 360 degrees. Where the angle
    is a whole number of turns the axis does not matter and the previous one is kept.

    Parameters
    ----------
    axis_angle : array_like, shape (T, ..., 4)
        (angle, x, y, z), time along the first axis; axes are normalized here (a zero axis is refused).
    reference : array_like, shape (..., 4), optional
        The first sample takes the axis sign and turn closest to it; without one it is kept as given
        (with a unit axis).

    Returns
    -------
    ndarray, shape (T, ..., 4)
    """
    axis_angle = as_array(axis_angle, (4,), "axis-angle rotations")
    if axis_angle.ndim < 2:
        raise ValueError(f"axis-angle rotations of a track must have shape (T, ..., 4), "
                         f"got shape {axis_angle.shape}")
    axis_angle_to_quaternion(axis_angle)  # refuses zero axes and non-finite values with their index
    angle = axis_angle[..., 0]
    axis = axis_angle[..., 1:] / np.linalg.norm(axis_angle[..., 1:], axis=-1, keepdims=True)
    # Samples at a whole turn carry no axis: give them the axis of the last sample that has one.
    has_axis = np.abs(np.sin(0.5 * angle)) > 1e-9
    source = _forward_fill_index(has_axis)
    first_with_axis = np.argmax(has_axis, axis=0)
    source = np.where(source >= 0, source, first_with_axis)
    axis = np.where(has_axis[..., None], axis, np.take_along_axis(axis, source[..., None], axis=0))
    if reference is not None:
        reference = np.broadcast_to(as_array(reference, (4,), "reference axis-angle"), axis_angle.shape[1:])
    crossings = np.empty(angle.shape, dtype=bool)
    crossings[1:] = (axis[1:] * axis[:-1]).sum(axis=-1) < 0.0
    crossings[0] = False if reference is None else (axis[0] * reference[..., 1:]).sum(axis=-1) < 0.0
    negate = np.cumsum(crossings, axis=0) % 2 == 1
    sign = np.where(negate, -1.0, 1.0)
    axis = axis * sign[..., None]
    angle = angle * sign
    # Angles are periodic with 2 pi only together with the axis: unwrap them by whole turns.
    if reference is None:
        start = angle[:1]
    else:
        start = (reference[..., 0] + _wrap_angle(angle[0] - reference[..., 0]))[None]
    steps = _wrap_angle(np.diff(angle, axis=0))
    angle = np.concatenate([start, start + np.cumsum(steps, axis=0)], axis=0)
    return np.concatenate([angle[..., None], axis], axis=-1)




def continuous_track(q, mode, reference=None):
    """A quaternion track expressed in `mode`, continuous along the first axis.

    The stored values that Blender's per-channel interpolation should see: Euler angles that keep
    counting turns without branch flips, quaternions in one hemisphere, axis-angle with a steady axis.
    The track should be sampled densely enough that no step turns by 180 degrees or more, or turns
    between samples cannot be told apart.

    Parameters
    ----------
    q : array_like, shape (T, ..., 4)
        Quaternions (w, x, y, z), time along the first axis.
    mode : str
        One of :data:`rotmath.ROTATION_MODES`.
    reference : array_like, optional
        A value in `mode` (shape (..., 3) or (..., 4)) that the first sample should be closest to,
        for example the target's current value; without one the first sample takes the principal
        form (Euler middle angle within +-90 degrees, w >= 0 for quaternions).

    Returns
    -------
    ndarray, shape (T, ..., 3) or (T, ..., 4)
    """
    check_mode(mode)
    q = as_unit_quaternions(q)
    if mode == "QUATERNION":
        if reference is None:
            reference = np.where(q[:1, ..., :1] < 0.0, -q[:1], q[:1])[0]
        return quaternion_continuous(q, reference)[0]
    if mode == "AXIS_ANGLE":
        return axis_angle_continuous(from_quaternion(q, mode), reference)
    return euler_continuous(from_quaternion(q, mode), mode, reference)


__all__ = ["euler_compatible", "euler_continuous", "quaternion_compatible", "quaternion_continuous",
           "axis_angle_compatible", "axis_angle_continuous", "continuous_track"]
