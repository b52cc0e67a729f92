"""Euler discontinuities of rotation tracks: whole-turn wraps, branch flips, and the order-aware Euler
filter that removes them (``rotmath.diagnostics`` holds the gimbal and sign-flip findings).

Everything is vectorized: no Python loop runs over samples. Tracks have time along the first axis.

Definitions used throughout
---------------------------
Whole-turn wrap
    A channel of consecutive Euler samples that changes by more than 180 degrees: moving the later
    value by whole turns would bring it within 180 degrees of the earlier one.
Branch flip
    Every rotation has two Euler triples in one order, (a, b, c) and (a + 180, 180 - b, c + 180)
    degrees for first, middle and last angle, each with any number of whole turns per channel.
    Measure the step between consecutive samples as the sum over the three channels of the
    difference moved by whole turns into [-180, 180] degrees. For two triples of one rotation on
    different branches, the two steps add up to at least 360 degrees (the first and the last angle
    differ by 180 degrees between branches). The later sample is a *branch flip* when its other
    branch would be *much closer*: its step is smaller by more than :data:`BRANCH_FLIP_SAVING_DEG`
    (180 degrees) than the stored branch's step. For smooth motion (a summed step under 90 degrees
    between samples) this flags exactly the samples that are on the wrong branch; a large step
    between sparse keys, where neither branch is clearly right, is never flagged.
Discontinuity or deliberate turn (when the frames of the samples are given)
    Without frames, samples are taken for a dense track (each step one sample): every wrap and
    branch flip above counts. With the samples' frames, such a jump counts only where it is
    implausible as motion, which takes both:

    - the stored step is too fast: its speed (degrees per frame; per channel for a wrap, summed
      over the channels for a flip) is above :data:`WRAP_SPEED_RATIO` times the faster
      neighbouring interval's speed, and above :data:`TURN_SPEED_DEG`, and at most
      :data:`WRAP_MIN_SPEED_DEG` is asked; where the neighbours hold still or there are none (a
      missing neighbour is a hold, as Blender's constant extrapolation plays it) it must be above
      :data:`WRAP_MIN_SPEED_DEG`;
    - the short way (for a wrap) or the other branch (for a flip) agrees better with the mean
      velocity of the two neighbouring intervals.

    A neighbour's velocity is its step the short way round (on the closer branch, for a flip), so
    that the filter's result is judged as its input was. So a wrap between frames of densely keyed motion
    is a discontinuity, and so is a jump between sparse keys that is many times faster than the
    steady motion around it, while a turn of 360 degrees over 100 frames between two keys, or
    between held keys over 8 frames or more, is motion and stays.
"""

from typing import NamedTuple

import numpy as np

from ._blocks import CACHE_BLOCK_ROWS
from ._checks import as_array, check_order
from .conversions import _wrap_angle, euler_axes, euler_other_branch

#: How much smaller, in degrees, the summed channel step to the other Euler branch must be than the
#: step to the stored branch for a sample to count as a branch flip (see the module docstring).
BRANCH_FLIP_SAVING_DEG = 180.0

#: With frames given (see "Discontinuity or deliberate turn" above), degrees per frame: a jump (a
#: channel's step beyond 180 degrees, or a branch flip's summed step) no faster than this is a turn
#: where the neighbouring keys hold still or there are none: a whole turn over 8 frames or more stays.
#: A wrap between keys a frame or two apart (dense keys, bakes) is far faster.
WRAP_MIN_SPEED_DEG = 45.0

#: Where the neighbouring intervals move, a jump is too fast when it is this many times faster than
#: the faster of them (and faster than TURN_SPEED_DEG).
WRAP_SPEED_RATIO = 4.0

#: Degrees per frame: a jump no faster than this is always a turn (a whole turn over 72 frames or more).
TURN_SPEED_DEG = 5.0

# Steps per block of euler_discontinuities: its (n, 3) temporaries then fit in a core's cache.
_STEP_BLOCK = CACHE_BLOCK_ROWS



class EulerDiscontinuities(NamedTuple):
    """Discontinuous channels between consecutive Euler samples of one track, in time order.

    Attributes
    ----------
    index : ndarray of int, shape (F,)
        Index of the later sample of the pair (>= 1).
    channel : ndarray of int, shape (F,)
        0, 1 or 2 for the x, y, z slot.
    jump_deg : ndarray of float, shape (F,)
        The stored value's change in that channel, later minus earlier, in degrees.
    branch_flip : ndarray of bool, shape (F,)
        True where the later sample is a branch flip; False for a whole-turn wrap alone.
    """

    index: np.ndarray
    channel: np.ndarray
    jump_deg: np.ndarray
    branch_flip: np.ndarray


def _as_euler_track(euler):
    euler = np.asarray(euler, dtype=np.float64)
    # One sum is finite when every angle is (a sum of huge finite angles may overflow: then the full
    # check runs, and passes); as_array, with its messages, runs only when this quick check fails.
    with np.errstate(over="ignore"):
        quick_sum = euler.sum() if euler.ndim and euler.shape[-1] == 3 else np.nan
    if not np.isfinite(quick_sum):
        euler = as_array(euler, (3,), "Euler angles")
    if euler.ndim < 2:
        raise ValueError(f"Euler angles of a track must have shape (T, ..., 3), got shape {euler.shape}")
    return euler


def _abs_wrapped(difference):
    """|difference| moved by whole turns into [0, pi]; only the rare entries beyond pi are wrapped."""
    size = np.abs(difference)
    beyond = size > np.pi
    if beyond.any():
        size[beyond] = np.abs(_wrap_angle(difference[beyond]))
    return size


def _branch_flip_steps(previous, current, order, step=None):
    """Branch-flip test of each step from `previous` to `current`, shape (..., 3) -> (...).

    With w() moving an angle by whole turns into [-pi, pi], the stored branch's summed step is
    ``|w(d_i)| + |w(d_j)| + |w(d_k)|`` (d = current - previous; i, j, k first, middle, last axis).
    The other branch adds pi to the first and last angle and maps the middle angle b to pi - b, and
    ``|w(x + pi)| = pi - |w(x)|``, so its summed step is
    ``3 pi - |w(d_i)| - |w(d_k)| - |w(previous_j + current_j)|``. The step is a flip when the second
    is smaller than the first by more than pi:
    ``2 |w(d_i)| + 2 |w(d_k)| + |w(d_j)| + |w(previous_j + current_j)| > 4 pi``. The last term is at
    most pi, so it is only worked out where the other three exceed 3 pi. `step` may pass
    ``_abs_wrapped(current - previous)`` if the caller has it.
    """
    (i, j, k), _ = euler_axes(order)
    if step is None:
        step = _abs_wrapped(current - previous)
    partial = step[..., i] + step[..., k]
    partial *= 2.0
    partial += step[..., j]
    limit = 3.0 * np.pi + np.radians(BRANCH_FLIP_SAVING_DEG)
    flips = np.zeros(partial.shape, dtype=bool)
    close = partial > limit - np.pi
    if close.any():
        middle_sum = np.abs(_wrap_angle(previous[..., j][close] + current[..., j][close]))
        flips[close] = partial[close] + middle_sum > limit
    return flips


def _track_gaps(frames, euler):
    """Frames between consecutive samples, shape (T - 1, ...) like ``euler.shape[:-1]``; None stays None.

    `frames` has shape (T,) (shared by every track of a batch) or the track's (T, ...); it must be
    finite and strictly increasing along the first axis.
    """
    if frames is None:
        return None
    frames = np.asarray(frames, dtype=np.float64)
    lead = euler.shape[:-1]
    if frames.ndim == 1 and len(lead) > 1:
        frames = frames.reshape(frames.shape + (1,) * (len(lead) - 1))
    try:
        frames = np.broadcast_to(frames, lead)
    except ValueError:
        raise ValueError(f"frames of an Euler track of shape {euler.shape} must have shape ({lead[0]},) "
                         f"or {lead}, got shape {np.shape(frames)}") from None
    if not np.isfinite(frames).all():
        raise ValueError("frames contain NaN or infinity")
    gaps = np.diff(frames, axis=0)
    if (gaps <= 0.0).any():
        raise ValueError("frames must be strictly increasing along the track")
    return gaps


def _other_branch_unwrapped(euler, order):
    """(a + pi, pi - b, c + pi) for first, middle, last angle, without wrapping: whole turns of a
    track survive the change of branch (see :func:`rotmath.euler_other_branch`)."""
    (i, j, k), _ = euler_axes(order)
    other = np.empty_like(euler)
    other[..., i] = euler[..., i] + np.pi
    other[..., j] = np.pi - euler[..., j]
    other[..., k] = euler[..., k] + np.pi
    return other


class _Steps(NamedTuple):
    """What the plausibility test needs of steps between consecutive samples, shape (S, ...)."""

    change: np.ndarray       # (S, ..., 3) stored change per channel
    short: np.ndarray        # (S, ..., 3) the change moved by whole turns into [-pi, pi]
    travel: np.ndarray       # (S, ...) summed |stored change| over the channels
    other_branch: np.ndarray  # (S, ...) summed short-way step to the other branch of the later sample
    gap: np.ndarray          # (S, ...) frames


def _steps(previous, current, gap, order):
    (i, j, k), _ = euler_axes(order)
    change = current - previous
    short = _wrap_angle(change)
    size = np.abs(short)
    other = 3.0 * np.pi - size[..., i] - size[..., k] - np.abs(_wrap_angle(previous[..., j] + current[..., j]))
    return _Steps(change, short, np.abs(change).sum(axis=-1), other, gap)


def _short_velocities(steps):
    """Each step's velocity the short way round, per channel (S, ..., 3), and its speed summed over the
    channels on the closer branch (S, ...), per frame. Neither changes when the filter moves samples
    by whole turns or changes their branch: the filter's result is judged as its input was."""
    same_branch = np.abs(steps.short).sum(axis=-1)
    return steps.short / steps.gap[..., None], np.minimum(same_branch, steps.other_branch) / steps.gap


def _implausible_jumps(euler, gaps, order):
    """Which steps would be discontinuities if they jump: (wraps (T - 1, ..., 3), flips (T - 1, ...)).

    The test of the module docstring ("Discontinuity or deliberate turn") on every step of the
    track as given. True only says the step is too fast to be motion and the other choice fits its
    neighbours better; whether the step jumps at all is tested elsewhere.
    """
    steps = _steps(euler[:-1], euler[1:], gaps, order)
    velocity, speed = _short_velocities(steps)
    # The neighbours' velocity before and after each step; a missing neighbour is a hold (0).
    before_v, after_v = np.zeros_like(velocity), np.zeros_like(velocity)
    before_v[1:], after_v[:-1] = velocity[:-1], velocity[1:]
    before_s, after_s = np.zeros_like(speed), np.zeros_like(speed)
    before_s[1:], after_s[:-1] = speed[:-1], speed[1:]
    gap = steps.gap[..., None]
    wraps = (np.abs(steps.change) / gap > _too_fast(np.maximum(np.abs(before_v), np.abs(after_v)))) & (
        np.abs(steps.short / gap - 0.5 * (before_v + after_v)) <
        np.abs(steps.change / gap - 0.5 * (before_v + after_v)))
    mean_speed = 0.5 * (before_s + after_s)
    flips = (steps.travel / steps.gap > _too_fast(np.maximum(before_s, after_s))) & (
        np.abs(steps.other_branch / steps.gap - mean_speed) < np.abs(steps.travel / steps.gap - mean_speed))
    return wraps, flips


def _too_fast(neighbour_speed):
    """The speed (radians per frame) above which a jump is too fast to be motion, given the faster
    neighbour's speed: WRAP_SPEED_RATIO times it within [TURN_SPEED_DEG, WRAP_MIN_SPEED_DEG], and
    WRAP_MIN_SPEED_DEG next to holds."""
    ratio = np.clip(WRAP_SPEED_RATIO * neighbour_speed, np.radians(TURN_SPEED_DEG), np.radians(WRAP_MIN_SPEED_DEG))
    return np.where(neighbour_speed > 0.0, ratio, np.radians(WRAP_MIN_SPEED_DEG))


def _continuity_plan(euler, gaps, order):
    """What the filter does to a track with frames: (flips (T, ...), chosen (T, ..., 3), wrapping (T - 1, ..., 3)).

    `flips` are the branch flips implausible as motion; `chosen` holds each sample on the branch the
    flips lead to (unwrapped, so that whole turns of deliberate turns survive); `wrapping` the
    channels whose step in `chosen` jumps by more than 180 degrees and is implausible as motion,
    judged on `chosen`, where every neighbour is measured on the branch the filter gives it.
    """
    flips = np.zeros(euler.shape[:-1], dtype=bool)
    flips[1:] = _branch_flip_steps(euler[:-1], euler[1:], order)
    if flips.any():
        flips[1:] &= _implausible_jumps(euler, gaps, order)[1]
    on_other_branch = np.cumsum(flips, axis=0) % 2 == 1
    chosen = np.where(on_other_branch[..., None], _other_branch_unwrapped(euler, order), euler)
    wrapping = np.abs(np.diff(chosen, axis=0)) > np.pi
    if wrapping.any():
        wrapping &= _implausible_jumps(chosen, gaps, order)[0]
    return flips, chosen, wrapping


def _plan_around(euler, frames, order, steps):
    """The filter's plan (``_continuity_plan``) at some steps of one track: (flips (S,), wrapping (S, 3)).

    Each step is judged in a window of six samples, from two before the step to three after it: the
    flips of the step and of its neighbours (each judged against its own neighbours) set the
    branches of the four samples that the wrap test of the step looks at, and the plan does not
    change when every sample of a window changes branch. A window running past an end of the track
    repeats the end sample: a hold, as a missing neighbour is taken to be.
    """
    index = np.clip(steps[None, :] + np.arange(-2, 4)[:, None], 0, euler.shape[0] - 1)  # (6, S)
    gaps = np.diff(frames[index], axis=0)
    gaps[gaps == 0.0] = 1.0  # a repeated end sample: a step of zero change, any gap
    flips, _, wrapping = _continuity_plan(euler[index], gaps, order)
    return flips[3], wrapping[2]


def euler_branch_flips(euler, order, frames=None):
    """Which Euler samples are branch flips relative to the sample before (see the module docstring).

    Parameters
    ----------
    euler : array_like, shape (T, ..., 3)
        Radians in the x, y, z slots as stored (any branch, any number of turns).
    order : str
        One of Blender's six Euler orders.
    frames : array_like, shape (T,) or (T, ...), optional
        The samples' frames, strictly increasing. When given, a flip counts only where it is
        implausible as motion (module docstring: "Discontinuity or deliberate turn").

    Returns
    -------
    ndarray of bool, shape (T, ...)
        True at sample t >= 1 when its other branch is closer to sample t - 1 by more than
        :data:`BRANCH_FLIP_SAVING_DEG` (and, with frames, the flip is no plausible motion); always
        False at t = 0.

    Examples
    --------
    (10, 170, 10) degrees and (-170, 10, -170) are one rotation in XYZ; between them is a branch
    flip:

    >>> import numpy as np
    >>> euler = np.radians([[10.0, 170.0, 10.0], [-170.0, 10.0, -170.0]])
    >>> euler_branch_flips(euler, 'XYZ').tolist()
    [False, True]
    """
    check_order(order)
    euler = _as_euler_track(euler)
    gaps = _track_gaps(frames, euler)
    if gaps is not None:
        return _continuity_plan(euler, gaps, order)[0]
    flips = np.zeros(euler.shape[:-1], dtype=bool)
    flips[1:] = _branch_flip_steps(euler[:-1], euler[1:], order)
    return flips


def euler_wraps(euler, frames=None):
    """Which channels change by more than 180 degrees from the sample before.

    Parameters
    ----------
    euler : array_like, shape (T, ..., 3)
    frames : array_like, shape (T,) or (T, ...), optional
        The samples' frames, strictly increasing. When given, a wrap counts only where it is
        implausible as motion (module docstring: "Discontinuity or deliberate turn"); the test of
        the neighbours' velocity does not depend on the Euler order.

    Returns
    -------
    ndarray of bool, shape (T, ..., 3)
        False for every channel at t = 0.

    Examples
    --------
    The Z channel wraps from 170 to -170 degrees:

    >>> import numpy as np
    >>> euler_wraps(np.radians([[0.0, 0.0, 170.0], [0.0, 0.0, -170.0]])).tolist()
    [[False, False, False], [False, False, True]]
    """
    euler = _as_euler_track(euler)
    gaps = _track_gaps(frames, euler)
    wraps = np.zeros(euler.shape, dtype=bool)
    wraps[1:] = np.abs(np.diff(euler, axis=0)) > np.pi
    if gaps is not None and wraps.any():
        wraps[1:] &= _implausible_jumps(euler, gaps, "XYZ")[0]
    return wraps


def euler_filtered(euler, order, frames=None):
    """An Euler track without whole-turn wraps and branch flips: the same rotations, continuous.

    The first sample is kept as it is. Every branch flip (see the module docstring) toggles the
    branch used from that sample on, so the samples after a flip follow the sample before it; then
    each channel that wraps moves from the sample before by the shortest way round (whole turns keep
    counting). Samples that need neither change are returned bit for bit as given.

    Parameters
    ----------
    euler : array_like, shape (T, ..., 3)
        Radians in the x, y, z slots, time along the first axis.
    order : str
    frames : array_like, shape (T,) or (T, ...), optional
        The samples' frames, strictly increasing. Without them every jump is removed (a dense track);
        with them only the jumps that are implausible as motion (module docstring: "Discontinuity or
        deliberate turn"): a turn over many frames between two keys stays.

    Returns
    -------
    ndarray, shape (T, ..., 3)
        No wrap and no branch flip left that the same test would report; without frames, every
        channel of consecutive samples within 180 degrees.

    Examples
    --------
    A branch flip is removed: the second sample, the same rotation as the first, becomes its triple:

    >>> import numpy as np
    >>> euler = np.radians([[10.0, 170.0, 10.0], [-170.0, 10.0, -170.0]])
    >>> print(np.round(np.degrees(euler_filtered(euler, 'XYZ')), 4) + 0.0)
    [[ 10. 170.  10.]
     [ 10. 170.  10.]]
    """
    check_order(order)
    euler = _as_euler_track(euler)
    gaps = _track_gaps(frames, euler)
    if gaps is None:
        flips = euler_branch_flips(euler, order)
        on_other_branch = np.cumsum(flips, axis=0) % 2 == 1
        chosen = np.where(on_other_branch[..., None], euler_other_branch(euler, order), euler)
        # Whole turns to add to each sample so that every step is the shortest way round.
        turns = np.zeros(euler.shape)
        turns[1:] = -np.cumsum(np.round(np.diff(chosen, axis=0) / (2.0 * np.pi)), axis=0)
        return np.where(turns != 0.0, chosen + 2.0 * np.pi * turns, chosen)
    flips, chosen, wrapping = _continuity_plan(euler, gaps, order)
    corrected = wrapping | flips[1:, ..., None]  # a flip's step takes the short way on every channel
    turns = np.zeros(euler.shape)
    turns[1:] = -np.cumsum(np.where(corrected, np.round(np.diff(chosen, axis=0) / (2.0 * np.pi)), 0.0), axis=0)
    return np.where(turns != 0.0, chosen + 2.0 * np.pi * turns, chosen)


def euler_discontinuities(euler, order, frames=None):
    """Whole-turn wraps and branch flips between consecutive samples of one Euler track.

    A channel is reported at sample t when the continuous choice for sample t (the other branch if
    t is a branch flip, and each channel moved by whole turns to within 180 degrees of sample
    t - 1) differs from the stored value in that channel. A pure wrap reports the channels that
    jump by more than 180 degrees; a branch flip reports every channel the flip changes (all three,
    except the middle one at exact lock).

    Parameters
    ----------
    euler : array_like, shape (T, 3)
        Radians, time along the first axis (for example the keys of a rotation).
    order : str
    frames : array_like, shape (T,), optional
        The samples' frames, strictly increasing. When given, only jumps that are implausible as
        motion count (module docstring: "Discontinuity or deliberate turn"): a turn over many frames
        between two keys is no discontinuity.

    Returns
    -------
    EulerDiscontinuities

    Examples
    --------
    One wrap, in the Z channel (2) at sample 1, a jump of -340 degrees:

    >>> import numpy as np
    >>> found = euler_discontinuities(np.radians([[0.0, 0.0, 170.0], [0.0, 0.0, -170.0]]), 'XYZ')
    >>> found.index.tolist(), found.channel.tolist(), found.branch_flip.tolist()
    ([1], [2], [False])
    >>> (np.round(found.jump_deg, 3) + 0.0).tolist()
    [-340.0]
    """
    check_order(order)
    euler = _as_euler_track(euler)
    if euler.ndim != 2:
        raise ValueError(f"Euler angles of one track must have shape (T, 3), got shape {euler.shape}")
    gaps = _track_gaps(frames, euler)
    previous, current = euler[:-1], euler[1:]
    # Steps are screened in blocks: the temporaries stay in cache. Only the few suspect steps (a
    # wrap or a branch flip) are kept, and worked out in full below.
    suspect_parts, flip_parts, wrapped_parts = [], [], []
    for first in range(0, previous.shape[0], _STEP_BLOCK):
        block = slice(first, first + _STEP_BLOCK)
        difference = current[block] - previous[block]
        step = np.abs(difference)
        wrapped = step > np.pi  # (n, 3)
        if wrapped.any():
            step[wrapped] = np.abs(_wrap_angle(difference[wrapped]))
        branch = _branch_flip_steps(previous[block], current[block], order, step)  # (n,)
        suspect = np.flatnonzero(branch | wrapped[:, 0] | wrapped[:, 1] | wrapped[:, 2])
        suspect_parts.append(suspect + first)
        flip_parts.append(branch[suspect])
        wrapped_parts.append(wrapped[suspect])
    suspects = np.concatenate(suspect_parts) if suspect_parts else np.zeros(0, dtype=np.int64)
    flip = np.concatenate(flip_parts) if flip_parts else np.zeros(0, dtype=bool)
    wrapped_suspects = np.concatenate(wrapped_parts) if wrapped_parts else np.zeros((0, 3), dtype=bool)
    if gaps is not None and suspects.size:
        flip, wrapping = _plan_around(euler, np.asarray(frames, dtype=np.float64), order, suspects)
        wrapped_suspects = wrapped_suspects & wrapping
    before, after = previous[suspects], current[suspects]
    candidate = np.where(flip[:, None], euler_other_branch(after, order), after)
    continuous = before + _wrap_angle(candidate - before)
    # At the boundary of [-pi, pi] a step of exactly 180 degrees is not a wrap.
    differs = (np.abs(continuous - after) > 1e-9) & (flip[:, None] | wrapped_suspects)
    row, channel = np.nonzero(differs)
    step = suspects[row]
    jump = np.degrees(current[step, channel] - previous[step, channel])
    return EulerDiscontinuities(step + 1, channel, jump, flip[row])


__all__ = [
    "BRANCH_FLIP_SAVING_DEG", "WRAP_MIN_SPEED_DEG", "WRAP_SPEED_RATIO", "TURN_SPEED_DEG", "EulerDiscontinuities",
    "euler_branch_flips", "euler_wraps", "euler_filtered", "euler_discontinuities",
]
