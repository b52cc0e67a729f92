"""Continuity of rotation tracks: one representation per sample that follows on from the last.

A rotation has many stored forms: q and -q; two Euler branches, each with whole turns on every axis;
(angle, axis) and (-angle, -axis) plus whole turns. Curves interpolate the stored numbers, so a track
must use, at each sample, the form closest to the previous one. These functions do that without a
Python loop: the choice at each sample depends on the choice before, but only through a sign or a
branch bit, and a chain of bits is solved with cumulative sums.

Tracks have time along the first axis: shape (T, ..., n) holds independent tracks in the middle axes.

How it is made fast, with the same results to the last bit as the straightforward formulation:

- Tracks are worked on in blocks of about 16 000 samples (:func:`_by_track_blocks`), and inside a
  block component first, as (c, T, n) (:func:`_components`): numpy runs an operation that broadcasts
  a per-sample value (a sign, a branch mask, a norm) against a short last axis in inner loops of 3 or 4
  elements, many times slower than on whole slabs, and it is slow on temporaries that do not stay in
  the processor's cache. The arithmetic is that of the (T, ..., c) layout, operation for operation.
- Quaternion tracks, whose chain of signs is easily carried from one block to the next, are worked
  on in blocks of consecutive samples of all tracks instead (:func:`_quaternion_rows_by_time_blocks`):
  each block is one contiguous piece of the track and of the result, and nothing is copied whole.
- Euler tracks that come from quaternions (no exact lock, angles within [-pi, pi]) decide each step
  from two distances instead of four (:func:`_euler_continuous_free`).
- Slow functions (cos, sin) are only taken where their value can matter.
"""

import numpy as np

from ._blocks import CACHE_BLOCK_SAMPLES
from ._checks import _ZERO_NORM, as_array, as_unit_quaternions, as_unit_vectors, check_mode, check_order
from .conversions import (
    _wrap_angle, axis_angle_to_quaternion, euler_axes, euler_other_branch, from_quaternion,
    quaternion_to_axis_angle, quaternion_to_euler, rotation_size,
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


# |cos(angle)| >= 2.6e-8 wherever |angle| <= 1.5707963: far above _LOCKED_COS, no cos is needed there.
_SURELY_FREE_ANGLE = 1.5707963


def _is_locked(euler, order):
    """Which Euler triples (..., 3) are at exact gimbal lock, |cos(middle angle)| < _LOCKED_COS."""
    (_, j, _), _ = euler_axes(order)
    middle = euler[..., j]
    locked = np.zeros(middle.shape, dtype=bool)
    near_lock = np.abs(middle) > _SURELY_FREE_ANGLE  # cos is slow: take it only where it can be small
    if near_lock.any():
        locked[near_lock] = np.abs(np.cos(middle[near_lock])) < _LOCKED_COS
    return locked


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

    Examples
    --------
    A Z angle of -170 degrees next to a reference of 170 becomes 190 (the same rotation):

    >>> import numpy as np
    >>> near = euler_compatible(np.radians([0.0, 0.0, -170.0]), 'XYZ', np.radians([0.0, 0.0, 170.0]))
    >>> (np.round(np.degrees(near), 4) + 0.0).tolist()
    [0.0, 0.0, 190.0]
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


# --- the component-first layout --------------------------------------------------------------------

def _track_count(values):
    """Number of independent tracks in a (T, ..., c) array: the product of its middle axes."""
    return int(np.prod(values.shape[1:-1], dtype=np.intp))


def _components(values):
    """A (T, ..., c) track as a new C-contiguous array (c, T, n), n the number of tracks."""
    # a block of tracks (strided) is copied whole first: numpy copies its components one by one slowly
    rows = np.ascontiguousarray(values).reshape(values.shape[0], _track_count(values), values.shape[-1])
    # always a copy (callers work on it in place), made of 2-d slices: numpy copies those fastest
    return np.stack([rows[..., component] for component in range(rows.shape[-1])])


def _new_track(time_count, track_count, size):
    """A new (T, n, size) result and its components (T, n) as views, to be written one by one.

    numpy writes a strided component several times faster one at a time than all of them at once
    through a transposed view.
    """
    track = np.empty((time_count, track_count, size))
    return track, [track[..., component] for component in range(size)]


def _reference_rows(reference, shape, name, q=None):
    """A validated reference broadcast to a track's sample shape (..., c), as rows (n, c).

    Given the track's quaternions `q`, a zero one among them is reported before a bad reference.
    """
    try:
        reference = np.broadcast_to(as_array(reference, shape[-1:], name), shape)
    except ValueError:
        if q is not None:
            as_unit_quaternions(q)
        raise
    return reference.reshape(-1, shape[-1])


def _sum_of_products(a, b):
    """Sum over the first axis (the components) of a * b, added in sequence.

    numpy adds a short last axis in sequence too, so these are the sums that ``(a * b).sum(axis=-1)``
    and ``np.linalg.norm(a, axis=-1)`` (under its square root) make in the (..., c) layout.
    """
    total = a[0] * b[0]
    for component in range(1, len(a)):
        total += a[component] * b[component]
    return total


def _normalized(components):
    """Components (c, T, n) divided by their norm: what as_unit_quaternions or as_unit_vectors give."""
    return components / np.sqrt(_sum_of_products(components, components))


def _unit_quaternion_components(rows, q):
    """as_unit_quaternions of rows (T, m, 4) of the validated track `q`, as components (4, T, m)."""
    components = _components(rows)
    with np.errstate(over="ignore"):
        norm = np.sqrt(_sum_of_products(components, components))
    if not (norm >= _ZERO_NORM).all() or not np.isfinite(norm).all():
        # rare: the shared check refuses a zero quaternion (with its index in `q`) or scales huge ones
        as_unit_quaternions(q)
        return _components(as_unit_quaternions(rows))
    components /= norm
    return components


# Samples per block of tracks: see _by_track_blocks.
_BLOCK_SAMPLES = CACHE_BLOCK_SAMPLES


def _by_track_blocks(solve, rows, reference, *args):
    """``solve(rows, reference, *args)`` of rows (T, n, c), reference rows (n, c) or None, by tracks.

    Tracks are independent. numpy is several times faster on blocks of some ten thousand samples, whose
    temporaries stay in the processor's cache and in memory the allocator keeps, than on a wide batch
    at once; much smaller blocks would pay numpy's cost per call too often. The results, arrays (T, m, ...)
    or tuples of them, are gathered along the tracks.
    """
    time_count, track_count = rows.shape[:2]
    per_block = max(1, _BLOCK_SAMPLES // max(time_count, 1))
    if track_count <= per_block:
        return solve(rows, reference, *args)
    outputs = None
    for start in range(0, track_count, per_block):
        tracks = slice(start, start + per_block)
        parts = solve(rows[:, tracks], None if reference is None else reference[tracks], *args)
        parts = parts if isinstance(parts, tuple) else (parts,)
        if outputs is None:
            outputs = [np.empty((time_count, track_count) + part.shape[2:], part.dtype) for part in parts]
        for output, part in zip(outputs, parts):
            output[:, tracks] = part
    return tuple(outputs) if len(outputs) > 1 else outputs[0]


# --- chains of branch and sign choices -------------------------------------------------------------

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
    resets[0] = True
    swaps = next_state_if_0 > next_state_if_1  # f(0) = 1 and f(1) = 0
    swaps[0] = False
    swap_parity = np.logical_xor.accumulate(swaps, axis=0)  # of the swaps up to and including t
    # With r the last reset at or before t, state[t] = value[r] ^ parity[t] ^ parity[r]. Carry
    # value[r] ^ parity[r] forward from every reset: in the lowest bit of 2 r + bit, so that a running
    # maximum keeps the last reset's (a gather by the index of the last reset is several times slower).
    carried = next_state_if_0 ^ swap_parity
    carried[0] = first_state
    twice_time = np.arange(0, 2 * len(resets), 2).reshape((-1,) + (1,) * (resets.ndim - 1))
    tagged = np.where(resets, twice_time + carried, 0)
    np.maximum.accumulate(tagged, axis=0, out=tagged)
    return (tagged & 1).astype(bool) ^ swap_parity


def _forward_fill_index(valid):
    """For each sample, the index of the last valid sample at or before it (-1 if none), along axis 0."""
    time = np.arange(valid.shape[0]).reshape((-1,) + (1,) * (valid.ndim - 1))
    return np.maximum.accumulate(np.where(valid, time, -1), axis=0)


# --- Euler -----------------------------------------------------------------------------------------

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

    Examples
    --------
    A Z channel that wraps from 170 to -170 degrees keeps counting instead:

    >>> import numpy as np
    >>> track = euler_continuous(np.radians([[0.0, 0.0, 170.0], [0.0, 0.0, -170.0]]), 'XYZ')
    >>> (np.round(np.degrees(track), 4) + 0.0).tolist()
    [[0.0, 0.0, 170.0], [0.0, 0.0, 190.0]]
    """
    check_order(order)
    euler = _as_track(euler)
    if reference is not None:
        reference = _reference_rows(reference, euler.shape[1:], "reference Euler angles")
    rows = euler.reshape(euler.shape[0], _track_count(euler), 3)
    return _by_track_blocks(_euler_continuous, rows, reference, order).reshape(euler.shape)


def _euler_continuous(euler, reference, order):
    """euler_continuous of validated angles (T, n, 3) and reference rows (n, 3) or None, as (T, n, 3).

    Tracks within [-pi, pi] without a sample at exact lock (as quaternion_to_euler gives them, but for
    rare exact locks) take :func:`_euler_continuous_free`, the others :func:`_euler_continuous_general`.
    """
    general = np.abs(euler).max(axis=0, initial=0.0).max(axis=-1) > np.pi  # (n,)
    if not general.all():
        general |= _is_locked(euler, order).any(axis=0)
    if general.all():
        return _euler_continuous_general(euler, order, reference)
    result = _euler_continuous_free(euler, order, reference)
    general_tracks = np.flatnonzero(general)
    if general_tracks.size:
        result[:, general_tracks] = _euler_continuous_general(
            euler[:, general_tracks], order, None if reference is None else reference[general_tracks])
    return result


# Where the two candidate distances of a step differ by less than this, _euler_continuous_free
# compares them as computed; rounding makes them differ from their exact values by a few 1e-15.
_NEAR_TIE = 1e-9


def _euler_continuous_free(euler, order, reference):
    """euler_continuous of tracks (T, n, 3) within [-pi, pi] and without lock; reference (n, 3) or None.

    The general solution compares four distances per step (_l1_turn_distance from either branch of the
    sample before to either branch of this one). In exact arithmetic they are two: the other branch
    adds pi to the first and last angle and turns the middle one b into pi - b, so staying on a branch
    costs `stay` and changing it `switch` whichever branch the track is on. Each step then keeps or
    swaps the branch, and the chain is a running parity. Only near a tie, where rounding could decide,
    are the four distances computed as the general solution computes them.
    """
    (i, j, k), _ = euler_axes(order)
    time_count, track_count, _ = euler.shape
    angles = np.moveaxis(euler, -1, 0)  # (3, T, n) strided: only read a few times, not worth a copy
    delta = np.subtract(angles[:, 1:], angles[:, :-1])  # (3, T - 1, n): the steps on the given branch
    # each axis' shortest way round: |delta| <= 2 pi here, so it is min(|delta|, 2 pi - |delta|)
    size = np.abs(delta)
    folded = np.subtract(_TWO_PI, size)
    np.minimum(size, folded, out=size)
    stay = size[0] + size[1]
    stay += size[2]
    middle_sum = np.add(angles[j, 1:], angles[j, :-1])
    switch = np.add(size[i], size[k], out=folded[0])
    np.subtract(_TWO_PI, switch, out=switch)
    switch += np.abs(_wrap_angle(np.subtract(np.pi, middle_sum, out=middle_sum)))
    swaps = np.empty((time_count, track_count), dtype=bool)  # swaps[t]: sample t changes branch
    np.less(switch, stay, out=swaps[1:])
    stay -= switch
    near_tie = np.abs(stay, out=stay) <= _NEAR_TIE
    if reference is None:
        first_state = np.zeros(track_count, dtype=bool)
    else:
        first_branches = np.stack([angles[:, 0], _other_branch(angles[:, 0], order)])  # (2, 3, n)
        to_reference = _l1_turn_distance(first_branches.transpose(0, 2, 1), reference)
        first_state = to_reference[1] < to_reference[0]
    if near_tie.any():
        use_other = _chain_states(*_exact_branch_maps(euler, order, swaps, near_tie), first_state)
    else:
        swaps[0] = first_state
        use_other = np.logical_xor.accumulate(swaps, axis=0)

    # Whole turns: each step is the shortest way round, added up from the first sample.
    if use_other.any():
        chosen = np.where(use_other, _other_branch(angles, order), angles)
        steps = np.subtract(chosen[:, 1:], chosen[:, :-1], out=delta)
    else:  # every sample keeps the given branch
        chosen, steps = angles, delta
    turns = np.divide(steps, _TWO_PI, out=folded)
    np.rint(turns, out=turns)
    turns *= _TWO_PI
    steps -= turns  # as _wrap_angle
    np.cumsum(steps, axis=1, out=steps)
    start = chosen[:, 0]
    if reference is not None:
        start = reference.T + _wrap_angle(start - reference.T)
    result, result_components = _new_track(time_count, track_count, 3)
    for component, (track, first) in enumerate(zip(result_components, start)):
        np.add(first, steps[component], out=track[1:])
        track[0] = first
    return result


def _other_branch(angles, order):
    """euler_other_branch of component-first angles (3, ...): the same numbers in fewer numpy calls."""
    (_, j, _), _ = euler_axes(order)
    other = np.add(angles, np.pi)
    np.subtract(np.pi, angles[j], out=other[j])
    return _wrap_angle(other)


def _exact_branch_maps(euler, order, swaps, near_tie):
    """The branch maps of a chain of steps (T, n) that swap or keep the branch, exact at near ties.

    Returns next_if_0 and next_if_1 for _chain_states: `swaps` where stay and switch are clearly apart,
    and at the near ties (T - 1, n) the comparisons of _euler_continuous_general, which may send both
    branches to one.
    """
    next_if_0, next_if_1 = swaps.copy(), ~swaps
    later, track = np.nonzero(near_tie)
    later += 1
    current, previous = euler[later, track], euler[later - 1, track]
    current_other, previous_other = euler_other_branch(current, order), euler_other_branch(previous, order)
    next_if_0[later, track] = (_l1_turn_distance(current_other, previous)
                               < _l1_turn_distance(current, previous))
    next_if_1[later, track] = (_l1_turn_distance(current_other, previous_other)
                               < _l1_turn_distance(current, previous_other))
    return next_if_0, next_if_1


def _euler_continuous_general(euler, order, reference):
    """euler_continuous of any tracks (T, n, 3), reference (n, 3) or None: at exact gimbal lock too."""
    other = euler_other_branch(euler, order)
    branches = np.stack([euler, other])  # (2, T, n, 3)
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


# --- quaternions -----------------------------------------------------------------------------------

def quaternion_compatible(q, reference):
    """Each quaternion, negated where that brings it into its reference's hemisphere.

    Parameters
    ----------
    q, reference : array_like, shape (..., 4), broadcastable
        Quaternions (w, x, y, z); `q` is normalized here.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    -q is the same rotation as q, brought into the reference's hemisphere:

    >>> import numpy as np
    >>> (np.round(quaternion_compatible([-1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]), 4) + 0.0).tolist()
    [1.0, 0.0, 0.0, 0.0]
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

    Examples
    --------
    The second sample is negated: it was in the other hemisphere:

    >>> import numpy as np
    >>> track, flipped = quaternion_continuous([[1.0, 0.0, 0.0, 0.0], [-0.9, 0.0, 0.0, -0.1]])
    >>> (np.round(track, 4) + 0.0).tolist()
    [[1.0, 0.0, 0.0, 0.0], [0.9939, 0.0, 0.0, 0.1104]]
    >>> flipped.tolist()
    [False, True]
    """
    q = as_array(q, (4,), "quaternions")
    if q.ndim < 2:
        as_unit_quaternions(q)  # a zero quaternion is refused first
        raise ValueError(f"quaternions of a track must have shape (T, ..., 4), got shape {q.shape}")
    if reference is not None:
        reference = _reference_rows(reference, q.shape[1:], "reference quaternions", q)
    rows = q.reshape(q.shape[0], _track_count(q), 4)
    solved = _quaternion_rows_by_time_blocks(rows, reference)
    if solved is None:  # a zero quaternion (refused with its index) or one so large its square overflows
        solved = _by_track_blocks(_unit_quaternion_continuous, rows, reference, q)
    continuous, flipped = solved
    return continuous.reshape(q.shape), flipped.reshape(q.shape[:-1])


def _unit_quaternion_continuous(rows, reference, q):
    """quaternion_continuous of rows (T, m, 4) of the validated track `q`, reference rows or None."""
    unit = np.moveaxis(_unit_quaternion_components(rows, q), 0, -1)  # (T, m, 4), a view
    return _quaternion_rows_by_time_blocks(unit, reference, normalize=False)


def _sum_components(terms, out):
    """Sum over the first axis of `terms` (c, ...), c >= 2, into `out`, added in sequence as _sum_of_products."""
    np.add(terms[0], terms[1], out=out)
    for component in range(2, len(terms)):
        out += terms[component]
    return out


def _xor_accumulate_rows(flags):
    """np.logical_xor.accumulate(flags, axis=0, out=flags) for flags (t, n)."""
    if 32 * flags.shape[0] < flags.shape[1]:
        # numpy accumulates along the first axis with one short inner loop per column: row after row
        # is faster for a few long rows
        for row in range(1, flags.shape[0]):
            np.not_equal(flags[row - 1], flags[row], out=flags[row])
    else:
        np.logical_xor.accumulate(flags, axis=0, out=flags)
    return flags


def _quaternion_rows_by_time_blocks(rows, reference, principal_start=False, renormalize=False,
                                    normalize=True):
    """quaternion_continuous of rows (T, n, 4), reference rows (n, 4) or None, by blocks of samples.

    The one sign-chain solver of quaternion tracks: a crossing where a sample's dot product with the
    one before is negative, and the sign flips at every crossing. Returns the track (T, n, 4) and which
    samples were negated (T, n). With `normalize` (the default) the rows are normalized here, and None
    is returned where the callers' general path must decide: for no samples or tracks, a zero or
    non-finite quaternion (refused there, with its index), or components so large that their squares
    overflow (scaled there, with the other tracks of their block, see _unit_quaternion_components);
    without it the rows are unit quaternions already (that path's) and are taken as they are.

    With `principal_start` and no reference, the first sample is brought to w >= 0 as
    continuous_track does; with `renormalize`, the unit quaternions are normalized once more first
    (see _continuous_rows).

    Blocks hold consecutive samples of all tracks rather than all samples of some tracks: a block of
    rows (t, n, 4) is one contiguous piece of the input and of the result, so neither is copied
    whole, and the chain of signs continues from one block to the next through the last sample's
    quaternion and sign. Per sample the arithmetic is that of the track blocks, operation for operation.
    """
    time_count, track_count = rows.shape[:2]
    if time_count == 0 or track_count == 0:
        return None if normalize else (np.empty(rows.shape), np.empty(rows.shape[:2], dtype=bool))
    per_block = max(1, _BLOCK_SAMPLES // track_count)
    block_shape = (min(per_block, time_count), track_count)
    # work arrays, reused by every block: the block's components, products of them, a norm or a dot
    unit_buffer, products_buffer = np.empty((4,) + block_shape), np.empty((4,) + block_shape)
    sums_buffer = np.empty(block_shape)
    result = np.empty(rows.shape)
    flipped = np.empty(rows.shape[:2], dtype=bool)
    before = None if reference is None else reference.T  # (4, n): the sample each block's first follows
    flipped_before = None
    for start in range(0, time_count, per_block):
        block = rows[start:start + per_block]
        count = block.shape[0]
        unit, products, sums = unit_buffer[:, :count], products_buffer[:, :count], sums_buffer[:count]
        np.copyto(unit, block.transpose(2, 0, 1))
        if normalize:  # as _unit_quaternion_components
            with np.errstate(over="ignore", invalid="ignore"):  # (such tracks are left to the general path)
                np.multiply(unit, unit, out=products)
                norm = np.sqrt(_sum_components(products, out=sums), out=sums)
                normalizable = norm.min() >= _ZERO_NORM and norm.max() < np.inf  # NaN fails both
            if not normalizable:
                return None
            np.divide(unit, norm, out=unit)
        if start == 0 and before is None and principal_start:
            before = unit[:, 0] * np.where(unit[0, 0] < 0.0, -1.0, 1.0)
        if renormalize:  # as _normalized
            np.multiply(unit, unit, out=products)
            np.divide(unit, np.sqrt(_sum_components(products, out=sums), out=sums), out=unit)
        # a crossing where a sample's dot with the one before is negative
        np.multiply(unit[:, 1:], unit[:, :-1], out=products[:, 1:])
        dots = _sum_components(products[:, 1:], out=sums[1:])
        block_flipped = flipped[start:start + count]
        np.less(dots, 0.0, out=block_flipped[1:])
        block_flipped[0] = False if before is None else _sum_of_products(unit[:, 0], before) < 0.0
        if flipped_before is not None:  # the chain goes on from the sign of the sample before
            block_flipped[0] ^= flipped_before
        _xor_accumulate_rows(block_flipped)
        flipped_before = block_flipped[-1]
        before = unit[:, -1].copy()  # the buffer is overwritten by the next block
        sign = np.where(block_flipped, -1.0, 1.0)  # negation is exact
        np.multiply(unit, sign, out=result[start:start + count].transpose(2, 0, 1))
    return result, flipped


# --- axis-angle ------------------------------------------------------------------------------------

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

    Examples
    --------
    A turn of 90 degrees about -Z, next to one about +Z, is a turn of -90 about +Z:

    >>> import numpy as np
    >>> near = axis_angle_compatible([np.pi / 2, 0.0, 0.0, -1.0], [np.pi / 2, 0.0, 0.0, 1.0])
    >>> (np.round(near, 4) + 0.0).tolist()
    [-1.5708, 0.0, 0.0, 1.0]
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

    Examples
    --------
    The axis that jumps from +Z to -Z at the second sample is kept, the angle negated:

    >>> import numpy as np
    >>> (np.round(axis_angle_continuous([[0.5, 0.0, 0.0, 1.0], [0.5, 0.0, 0.0, -1.0]]), 4) + 0.0).tolist()
    [[0.5, 0.0, 0.0, 1.0], [-0.5, 0.0, 0.0, 1.0]]
    """
    axis_angle = as_array(axis_angle, (4,), "axis-angle rotations")
    if axis_angle.ndim < 2:
        raise ValueError(f"axis-angle rotations of a track must have shape (T, ..., 4), "
                         f"got shape {axis_angle.shape}")
    # refuses zero axes with their index, as axis_angle_to_quaternion does (values are finite)
    axis = as_unit_vectors(axis_angle[..., 1:], "zero rotation axis")
    if reference is not None:
        reference = _reference_rows(reference, axis_angle.shape[1:], "reference axis-angle")
    rows = np.concatenate([axis_angle[..., :1], axis], axis=-1).reshape(
        axis_angle.shape[0], _track_count(axis_angle), 4)
    return _by_track_blocks(_axis_angle_rows_continuous, rows, reference).reshape(axis_angle.shape)


def _axis_angle_rows_continuous(rows, reference):
    """axis_angle_continuous of rows (T, m, 4) with unit axes, reference rows (m, 4) or None."""
    components = _components(rows)
    return _axis_angle_continuous(components[0], components[1:], reference)


def _has_axis(angle):
    """|sin(angle / 2)| > 1e-9: the angle is not a whole number of turns, and the axis matters."""
    half = np.abs(0.5 * angle)
    # |sin(x)| >= 6e-7 wherever 1e-6 <= |x| <= pi - 1e-6, and sin is slow: take it only elsewhere
    uncertain = (half < 1e-6) | (half > np.pi - 1e-6)
    has_axis = np.ones(angle.shape, dtype=bool)
    if uncertain.any():
        has_axis[uncertain] = np.abs(np.sin(0.5 * angle[uncertain])) > 1e-9
    return has_axis


def _axis_angle_continuous(angle, axis, reference):
    """axis_angle_continuous of angles (T, n), unit axes (3, T, n), reference rows (n, 4) or None.

    Returns (T, n, 4).
    """
    # Samples at a whole turn carry no axis: give them the axis of the last sample that has one.
    has_axis = _has_axis(angle)
    if not has_axis.all():
        source = _forward_fill_index(has_axis)
        first_with_axis = np.argmax(has_axis, axis=0)
        source = np.where(source >= 0, source, first_with_axis)
        axis = np.where(has_axis, axis, np.take_along_axis(axis, source[None], axis=1))
    crossings = np.empty(angle.shape, dtype=bool)
    np.less(_sum_of_products(axis[:, 1:], axis[:, :-1]), 0.0, out=crossings[1:])
    crossings[0] = False if reference is None else _sum_of_products(axis[:, 0], reference.T[1:]) < 0.0
    sign = np.where(np.logical_xor.accumulate(crossings, axis=0), -1.0, 1.0)
    result, result_components = _new_track(angle.shape[0], angle.shape[1], 4)
    for component, track in enumerate(result_components[1:]):
        np.multiply(axis[component], sign, out=track)
    angle = angle * sign
    # Angles are periodic with 2 pi only together with the axis: unwrap them by whole turns.
    if reference is None:
        start = angle[0]
    else:
        start = reference[:, 0] + _wrap_angle(angle[0] - reference[:, 0])
    steps = _wrap_angle(np.diff(angle, axis=0))
    np.cumsum(steps, axis=0, out=steps)
    np.add(start, steps, out=result_components[0][1:])
    result_components[0][0] = start
    return result


# --- any mode --------------------------------------------------------------------------------------

_REFERENCE_NAMES = {"QUATERNION": "reference quaternions", "AXIS_ANGLE": "reference axis-angle"}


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

    Examples
    --------
    Quarter-turn steps about Z as continuous XYZ Euler angles (degrees) keep counting:

    >>> import numpy as np
    >>> angles = np.radians([0.0, 90.0, 180.0, 270.0])
    >>> q = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, np.sin(angles / 2)], axis=-1)
    >>> (np.round(np.degrees(continuous_track(q, 'XYZ'))[:, 2], 4) + 0.0).tolist()
    [0.0, 90.0, 180.0, 270.0]
    """
    check_mode(mode)
    if mode == "QUATERNION":
        track = _continuous_quaternion_track(q, reference)
        if track is not None:
            return track
    q = as_array(q, (4,), "quaternions")
    if q.ndim < 2:  # not a track: refused by the function for the mode, with its message
        q = as_unit_quaternions(q)
        if mode == "QUATERNION":
            return quaternion_continuous(q, reference)[0]
        if mode == "AXIS_ANGLE":
            return axis_angle_continuous(from_quaternion(q, mode), reference)
        return euler_continuous(from_quaternion(q, mode), mode, reference)
    if q.shape[0] == 0:
        raise ValueError("a track needs at least one sample; got none")
    size = rotation_size(mode)
    if reference is not None:
        reference = _reference_rows(reference, q.shape[1:-1] + (size,),
                                    _REFERENCE_NAMES.get(mode, "reference Euler angles"), q)
    rows = q.reshape(q.shape[0], _track_count(q), 4)
    return _by_track_blocks(_continuous_rows, rows, reference, mode, q).reshape(q.shape[:-1] + (size,))


def _continuous_quaternion_track(q, reference):
    """continuous_track(q, 'QUATERNION', reference) by blocks of samples, or None to leave it to the rest.

    The same numbers as _continuous_rows (see _quaternion_rows_by_time_blocks). None for anything that
    is not a track of finite quaternions that can be normalized: the general path then refuses it, or
    handles it, with its messages. A non-finite value makes a norm non-finite, so the separate check
    of every value that as_array makes is left out (one pass less over the track); a bad reference is
    reported after a bad track, as there.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.ndim < 2 or q.shape[-1] != 4 or q.shape[0] == 0:
        return None
    if reference is not None:
        reference = _reference_rows(reference, q.shape[1:], "reference quaternions", q)
    rows = q.reshape(q.shape[0], _track_count(q), 4)
    solved = _quaternion_rows_by_time_blocks(rows, reference, principal_start=True, renormalize=True)
    return None if solved is None else solved[0].reshape(q.shape)


def _continuous_rows(rows, reference, mode, q):
    """continuous_track of rows (T, m, 4) of the validated track `q`, reference rows (m, c) or None."""
    unit = _unit_quaternion_components(rows, q)  # (4, T, m)
    # These tracks are quaternion_continuous and axis_angle_continuous of the converted track, and those
    # normalize their input again: a unit vector normalized again changes in its last bit in about a
    # third of the samples, so the second normalization stays, for the same numbers.
    if mode == "QUATERNION":  # without a reference, the first sample takes the principal form, w >= 0
        return _quaternion_rows_by_time_blocks(np.moveaxis(unit, 0, -1), reference, principal_start=True,
                                               renormalize=True, normalize=False)[0]
    if mode == "AXIS_ANGLE":
        axis_angle = _components(quaternion_to_axis_angle(np.moveaxis(unit, 0, -1)))
        return _axis_angle_continuous(axis_angle[0], _normalized(axis_angle[1:]), reference)
    return _euler_continuous(quaternion_to_euler(np.moveaxis(unit, 0, -1), mode), reference, mode)


__all__ = ["euler_compatible", "euler_continuous", "quaternion_compatible", "quaternion_continuous",
           "axis_angle_compatible", "axis_angle_continuous", "continuous_track"]
