"""Fix what the analysis finds without changing the pose at any key: quaternion sign flips and Euler
discontinuities (whole-turn wraps and branch flips, in the rotation's own Euler order).

The library functions behind ``rotation_doctor.fix_quaternion_flips`` and
``rotation_doctor.euler_filter`` and the batch front end. Both check every target before the first
write (the conversion's checks: keys, an editable action, no driver, no NaN key, no curve modifier;
and no muted rotation curve), then edit keys in place (``animio.keys_edit``): every other property of
a key (its type, easing, selection) is kept.

Channels keyed on different frames
----------------------------------
A rotation is only defined where all its channels have values, so both fixes work on the *keyed
frames of any channel* (the union), evaluating each channel there. A channel that must change and
lacks a key at one of those frames gets a key there, with the value the fix gives it: without it,
its curve between its own keys would move and the pose at the other channels' keys would change
with it. A channel the fix leaves alone is not touched at all.

Handles
-------
A key that moves by whole turns (or, for a quaternion, is negated) takes its handles with it, so the
curve keeps its shape wherever both ends of a segment moved alike. A key whose value changed
otherwise (an Euler branch flip) gets AUTO_CLAMPED handles, which Blender recomputes; so do keys
with automatic handles anyway.

After writing, each target's pose at its keyed frames is evaluated again and compared with the pose
before: the worst angle is in the report, measured, not assumed. So is the worst change of the motion at
any time (``played.PlayedMotion``): a fixed sign flip turns its interval's in-betweens the short way,
which is the point, and the report says how far. Other objects that play the same curves in the same
mode change with the target and are named; one that plays them in another mode stops the fix.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan
from ..animio.keys_edit import edit_rotation_keys
from . import pipeline
from .checks import MUTED, edit_problem, mode_animated_problem
from .report import EditOutcome, EditReport, Message, TargetsReport, plural as _plural, \
    some_names as _names

#: The rotation modes each fix is for, with their name in a sentence. A target in another mode is not
#: applicable: it is left out of the fix's report (not skipped: nothing is wrong with it), as Clean Up's
#: steps leave it out of theirs, so that ``--strict`` passes a clean file of any modes.
APPLIES_TO = {"QUATERNION_FLIPS": ("quaternion", ("QUATERNION",)), "EULER_FILTER": ("Euler", rotmath.EULER_ORDERS)}

_AUTO_CLAMPED = animio.HANDLE_TYPE_VALUES["AUTO_CLAMPED"]
_KEEPS_ITS_HANDLES = (animio.HANDLE_TYPE_VALUES["FREE"], animio.HANDLE_TYPE_VALUES["ALIGNED"])
_TURN = 2.0 * np.pi


@dataclass
class FixResult(EditOutcome):
    """What a fix did to one target: a ``report.EditOutcome`` (status DONE, fixed, UNCHANGED with nothing
    to fix, or SKIPPED; the worst angle between the rotation played before and after at any time: the
    in-betweens of a flipped interval now take the short way, for example), and

    Attributes
    ----------
    problems_fixed : int
        Sign flips, or Euler discontinuities (wraps and branch flips) removed.
    wraps_fixed, branch_flips_fixed : int
        Euler filter: the two kinds separately (a step may have both).
    keys_changed : int
        Keyed frames whose values changed (negated quaternions, moved Euler keys).
    keys_added : int
        Keys added to channels keyed on fewer frames than the others.
    worst_pose_change_deg : float
        Largest angle between the pose before and after at the keyed frames, measured (a fix keeps
        them: this is a check).
    """

    done_word = "fixed"

    problems_fixed: int = 0
    wraps_fixed: int = 0
    branch_flips_fixed: int = 0
    keys_changed: int = 0
    keys_added: int = 0
    worst_pose_change_deg: float = 0.0


@dataclass
class FixReport(TargetsReport, EditReport):
    """The outcome of one fix run: a ``report.TargetsReport`` of FixResult's (``fixed``, ``unchanged``,
    ``skipped``)."""

    operation: str  # 'QUATERNION_FLIPS' or 'EULER_FILTER'
    frame_range: Optional[tuple] = None

    nothing_done = "Nothing to fix"
    fixed = property(lambda self: self.done)

    def summary(self) -> str:
        if not self.results:  # every target was in another mode (or there were none)
            return self.with_takes(f"Not applicable: no {APPLIES_TO[self.operation][0]} targets")
        return super().summary()

    @property
    def worst_pose_change_deg(self) -> float:
        return max((r.worst_pose_change_deg for r in self.fixed), default=0.0)

    def nothing_to_do_summary(self, unchanged) -> str:
        what = "quaternion sign flips" if self.operation == "QUATERNION_FLIPS" else "Euler discontinuities"
        return f"No {what} found on {_plural(len(unchanged), 'target')}"

    def done_summary(self, fixed) -> str:
        changed = sum(r.keys_changed for r in fixed)
        added = sum(r.keys_added for r in fixed)
        if self.operation == "QUATERNION_FLIPS":
            line = (f"Removed {_plural(sum(r.problems_fixed for r in fixed), 'sign flip')} on "
                    f"{_names(fixed)}: {_plural(changed, 'key')} negated")
        else:
            wraps = sum(r.wraps_fixed for r in fixed)
            flips = sum(r.branch_flips_fixed for r in fixed)
            line = (f"Euler filter fixed {_names(fixed)}: {_plural(wraps, 'wrap')}, "
                    f"{_plural(flips, 'branch flip')}, {_plural(changed, 'key')} changed")
        if added:
            line += f", {_plural(added, 'key')} added"
        at_keys = self.worst_pose_change_deg
        worst = self.worst
        line += f"; pose at keys moved at most {at_keys:.2g}°"
        if worst.worst_frame is not None and worst.worst_deviation_deg > at_keys:
            line += (f", in-betweens up to {worst.worst_deviation_deg:.3g}° "
                     f"(frame {worst.worst_frame:g} on {worst.label})")
        return line


def applies(operation, target) -> bool:
    """Whether the fix `operation` ('QUATERNION_FLIPS' or 'EULER_FILTER') is for `target`'s rotation mode."""
    return target.rotation_mode in APPLIES_TO[operation][1]


def _problem(target) -> Optional[Message]:
    """Why `target` cannot be fixed, in a sentence, or None."""
    problem = edit_problem(target)
    if problem is not None:
        return problem
    if animio.inspect_rotation(target).muted_channels:
        return MUTED
    return None


@dataclass
class _FixPlan:
    """Everything one target's fix will write, worked out before anything is written."""

    target: object
    result: FixResult
    mode: str
    keys: animio.RotationKeys
    existing: list
    added: list
    check_frames: np.ndarray
    pose_before: np.ndarray


def _channel_edits(keys, frames, new_values, shift_is_whole, changed_channels, negate_handles=None):
    """Per channel: the existing keys' new state and the keys to add, for the frames of a fix.

    Parameters
    ----------
    keys : RotationKeys
        The channels as read (with handle types).
    frames : ndarray, shape (S,)
        The frames the fix worked on (keyed frames of any channel), sorted.
    new_values : ndarray, shape (S, C)
        Each channel's value after the fix at those frames.
    shift_is_whole : ndarray of bool, shape (S, C)
        Where the new value is the old one moved by whole turns (or negated, for quaternions), so
        the handles can follow.
    changed_channels : sequence of bool, length C
    negate_handles : ndarray of bool, shape (S,), optional
        Quaternions: the frames whose keys are negated (handles are negated, not shifted).

    Returns
    -------
    existing, added : lists of CurveKeys or None, length C; keys_changed, keys_added : int
    """
    existing, added = [], []
    keys_changed = keys_added = 0
    for channel, curve in enumerate(keys.channels):
        if not changed_channels[channel]:
            existing.append(None)
            added.append(None)
            continue
        if curve is None or curve.key_count == 0:
            key_frames = np.zeros(0)
        else:
            key_frames = curve.frames
        position = np.searchsorted(frames, key_frames)
        inside = (position < len(frames)) & (frames[np.minimum(position, len(frames) - 1)] == key_frames)
        if curve is not None and curve.key_count:
            rows = position[inside]
            co = curve.co.copy()
            left, right = curve.handle_left.copy(), curve.handle_right.copy()
            left_type = np.asarray(curve.handle_left_type).copy()
            right_type = np.asarray(curve.handle_right_type).copy()
            old = co[inside, 1]
            new = new_values[rows, channel]
            moved = new != old
            if negate_handles is not None:
                flip = negate_handles[rows]
                left[inside, 1] = np.where(flip, -left[inside, 1], left[inside, 1])
                right[inside, 1] = np.where(flip, -right[inside, 1], right[inside, 1])
            else:
                offset = new - old
                left[inside, 1] += offset
                right[inside, 1] += offset
                reshaped = moved & ~shift_is_whole[rows, channel]
                # Branch flips: the old handle shape means nothing at the new value; let Blender decide.
                index = np.flatnonzero(inside)[reshaped]
                left_type[index] = np.where(np.isin(left_type[index], _KEEPS_ITS_HANDLES), _AUTO_CLAMPED,
                                            left_type[index])
                right_type[index] = np.where(np.isin(right_type[index], _KEEPS_ITS_HANDLES), _AUTO_CLAMPED,
                                             right_type[index])
            co[inside, 1] = new
            keys_changed += int(np.count_nonzero(moved))
            existing.append(animio.CurveKeys(co, left, right, curve.interpolation,
                                             handle_left_type=left_type, handle_right_type=right_type))
        else:
            existing.append(None)
        missing = np.ones(len(frames), dtype=bool)
        missing[position[inside]] = False
        if missing.any():
            interpolation = _interpolation_before(curve, frames[missing])
            added.append(animio.CurveKeys(np.column_stack([frames[missing], new_values[missing, channel]]),
                                          None, None, interpolation))
            keys_added += int(np.count_nonzero(missing))
        else:
            added.append(None)
    return existing, added, keys_changed, keys_added


def _interpolation_before(curve, frames):
    """The interpolation of the segment each new key splits (the key at or before it), else BEZIER."""
    bezier = animio.INTERPOLATION_VALUES["BEZIER"]
    if curve is None or curve.key_count == 0:
        return np.full(len(frames), bezier, dtype=np.int32)
    index = np.clip(np.searchsorted(curve.frames, frames, side="right") - 1, 0, curve.key_count - 1)
    return np.asarray(curve.interpolation, dtype=np.int32)[index]


def _poses_at(target, frames, mode):
    """The target's rotations at `frames` as unit quaternions, evaluated from its curves now."""
    return rotmath.to_quaternion(animio.evaluate_rotation(target, frames, mode), mode)


def _plan_quaternion_flips(target, result) -> Optional[_FixPlan]:
    keys = animio.read_rotation_keys(target, "QUATERNION")
    frames = animio.keyed_frames_union(keys.channels)
    raw = animio.evaluate_rotation(target, frames, "QUATERNION", normalize=False)
    flips = rotmath.quaternion_sign_flips(raw)
    if not flips.any():
        result.leave_unchanged("no sign flips")
        return None
    negate = np.cumsum(flips) % 2 == 1
    new_values = np.where(negate[:, None], -raw, raw)
    changed = [bool(np.any(new_values[:, c] != raw[:, c])) for c in range(4)]
    existing, added, changed_keys, added_keys = _channel_edits(
        keys, frames, new_values, np.ones_like(new_values, dtype=bool), changed, negate_handles=negate)
    result.problems_fixed = int(np.count_nonzero(flips))
    result.keys_changed = int(np.count_nonzero(negate))
    result.keys_added = added_keys
    return _FixPlan(target, result, "QUATERNION", keys, existing, added, frames,
                    _poses_at(target, frames, "QUATERNION"))


def _plan_euler_filter(target, result, frame_range) -> Optional[_FixPlan]:
    order = target.rotation_mode
    keys = animio.read_rotation_keys(target, order)
    keyed = animio.keyed_frames_union(keys.channels)
    if frame_range is None:
        first, last = 0, len(keyed)
    else:
        inside = np.flatnonzero((keyed >= frame_range[0]) & (keyed <= frame_range[1]))
        if inside.size == 0:
            result.leave_unchanged("no keys in the frame range")
            return None
        first, last = int(inside[0]), int(inside[-1]) + 1
    # The last keyed frame before the range leads the way: the range continues from it, unchanged.
    lead = max(first - 1, 0)
    frames = keyed[lead:last]
    euler = animio.evaluate_rotation(target, frames, order)
    # With the keys' frames, only jumps implausible as motion are discontinuities: a turn over many
    # frames between two keys is kept.
    filtered = rotmath.euler_filtered(euler, order, frames)
    found = rotmath.euler_discontinuities(euler, order, frames)
    if not np.any(filtered != euler):
        result.leave_unchanged("no wraps or branch flips")
        return None
    offset = filtered - euler
    whole = np.abs(offset - _TURN * np.round(offset / _TURN)) < 1e-9
    changed = [bool(np.any(offset[:, c] != 0.0)) for c in range(3)]
    # Only frames in the range get keys or new values; the lead frame is there to be followed.
    in_range = np.ones(len(frames), dtype=bool)
    if first > 0:
        in_range[0] = False
    existing, added, changed_keys, added_keys = _channel_edits(
        keys, frames[in_range], filtered[in_range], whole[in_range], changed)
    steps = np.unique(found.index)
    result.branch_flips_fixed = int(np.count_nonzero(rotmath.euler_branch_flips(euler, order, frames)))
    result.wraps_fixed = int(len(np.unique(found.index[~found.branch_flip])))
    result.problems_fixed = int(len(steps))
    result.keys_changed = changed_keys
    result.keys_added = added_keys
    all_keyed = keyed  # the pose is checked at every keyed frame, inside the range and out
    return _FixPlan(target, result, order, keys, existing, added, all_keyed, _poses_at(target, all_keyed, order))


class _Fix(pipeline.Edit):
    """A fix as the edit pipeline runs it: a plan of the keys to change and add, written in place."""

    chunked = True

    def __init__(self, operation, planner, frame_range=None):
        self.operation, self.planner, self.frame_range = operation, planner, frame_range

    def applies(self, target) -> bool:
        # (a target in another mode is checked still if its mode is animated: it may be this fix's at other frames)
        return applies(self.operation, target) or mode_animated_problem(target) is not None

    def problem_of(self, target) -> Optional[Message]:
        return _problem(target) if applies(self.operation, target) else mode_animated_problem(target)

    def new_result(self, target) -> FixResult:
        return FixResult.of(target)

    def plan(self, target, result) -> Optional[_FixPlan]:
        return self.planner(target, result)

    def snapshot_keys(self, plan):
        return plan.keys

    def write(self, plan) -> None:
        edit_rotation_keys(plan.target, plan.mode, plan.existing, plan.added)
        after = _poses_at(plan.target, plan.check_frames, plan.mode)
        plan.result.worst_pose_change_deg = float(rotmath.angle_between(plan.pose_before, after).max())

    shared_fields = ("status", "reason")


@pipeline.edit_function
def fix_quaternion_flips(targets: Iterable,
                         progress: Optional[Callable[[int, int], None]] = None) -> FixReport:
    """Make each quaternion target's keys continuous by negating the keys after each sign flip.

    q and -q are one rotation, so the pose at every key stays; the interpolation between two keys
    that had a negative dot product now takes the short way. The first key keeps its sign. Handles
    are negated with their keys, so curves keep their shapes.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
        Those in another rotation mode are not applicable: left out of the report (see ``APPLIES_TO``).
    progress : callable(done, total), optional

    Returns
    -------
    FixReport
        Per target: sign flips removed, keys negated, keys added (channels keyed on fewer frames),
        and the measured worst pose change at the keyed frames.
    """
    return pipeline.run(_Fix("QUATERNION_FLIPS", _plan_quaternion_flips), targets, FixReport("QUATERNION_FLIPS"),
                        progress)


@pipeline.edit_function
def euler_filter(targets: Iterable, frame_range: Optional[tuple] = None,
                 progress: Optional[Callable[[int, int], None]] = None) -> FixReport:
    """Remove whole-turn wraps and branch flips from Euler targets, in each target's own order.

    Works on the keyed frames of any channel (see the module docstring for channels keyed on
    different frames). The first key (or, with a range, the last key before it) is kept; from there
    each key takes the other Euler branch where the stored one is a branch flip
    (``rotmath.euler_branch_flips``) and whole turns where a channel wraps by more than 180
    degrees. Only jumps that are implausible as motion count (``rotmath.euler_filtered`` with the
    keys' frames): a wrap between keys a frame or two apart is removed, a turn over many frames
    between two keys stays. The pose at every key is unchanged.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
        Those in another rotation mode are not applicable: left out of the report (see ``APPLIES_TO``).
    frame_range : (float, float), optional
        Only keys in this range change; the first key inside continues from the last key before it.
        Keys outside are not touched (a range's end can leave a jump to the first key after it).
    progress : callable(done, total), optional

    Returns
    -------
    FixReport

    Raises
    ------
    ValueError
        A frame range that ends before it starts, before anything is read.
    """
    if frame_range is not None:
        start, end = (float(f) for f in frame_range)
        if not (np.isfinite(start) and np.isfinite(end) and start <= end):
            raise ValueError(f"the frame range must not end before it starts, got {tuple(frame_range)}")
        keyplan.validate_frame_range((start, end))
        frame_range = (start, end)
    planner = lambda target, result: _plan_euler_filter(target, result, frame_range)  # noqa: E731
    return pipeline.run(_Fix("EULER_FILTER", planner, frame_range), targets, FixReport("EULER_FILTER", frame_range),
                        progress)
