# SPDX-License-Identifier: GPL-3.0-or-later
"""Fix for Export: change the takes an Export Check finds beyond the tolerance so that the export plays
what Blender plays, and Blender still plays what it played.

Each target of a take beyond the tolerance gets sign-continuous quaternion keys with LINEAR
interpolation, planned with the glTF runtime's slerp as the model:

- unsampled export (the keys are exported as they are, LINEAR is the runtime's shortest-path slerp):
  a key at every whole frame and at the original keys, then more keys wherever the slerp between two
  keys strays from Blender's original motion by more than a quarter of the tolerance (a CONSTANT key
  becomes a turn within 1/32 frame before it), so the export follows the original;
- sampled export (the exporter writes Blender's pose at every whole frame, played as a slerp between
  them): keys at the whole frames, holding the original's pose there, and Blender follows the
  shortest-path slerp between them. Where the original's motion between two whole frames is not that
  slerp (a spin inside one frame, a key between frames, a fast Euler turn) no per-frame export can follow
  it: the fixed take then plays the slerp between the original's whole-frame poses, and the report says
  where and by how much the motion moved there.

In both, keys closer than ``MAX_KEY_TURN_DEG`` apart make Blender's per-channel NLERP agree with the
slerp within 0.01 degrees. What Blender played is measured before the write at every quarter frame and
key (refined where it turns fast, ``keyplan.refined_frames``) and compared with what it plays after
(``keyplan.deviation_envelope``), at whole frames and in between; then the export is checked again and
both checks are in the report. The fix of each take runs on the edit pipeline (``pipeline.py``: screened,
snapshotted, written, put back on a failure), measuring what Blender plays itself (``Edit.own_measurement``:
quarter frames and keys, the figures at whole frames and the stretches the export cannot follow). NLA timing is not in the export: a take played through NLA strips is
fixed at its own frames, as the export plays it, and the report says so.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass, field
from typing import ClassVar, Optional

import numpy as np

from .. import animio, rotmath
from ..animio import action_compat, gltf_export
from ..curvemath import keyplan
from . import checks, export_check, pipeline, played
from .report import DEFAULT_TOLERANCE_DEG, Code, EditOutcome, EditReport, Message, TargetsReport, degrees_up, plural

MAX_KEY_TURN_DEG = 20.0  # two keys this far apart: NLERP strays at most 0.0098 degrees from slerp
SMALLEST_KEY_GAP = 1.0 / 32  # a jump the keys cannot follow becomes a turn over this many frames
# Keys along a slerp are at least this far apart: Blender merges keys within 0.01 frame (animio.MERGED_KEY_GAP);
# a power of two, exact in float32 up to frame 262,144.
_KEY_SPACING = 1.0 / 64
_PASSES = 12
SAMPLES_PER_FRAME = 4  # every quarter frame, as the check and the tests sample


@dataclass
class ExportFixOptions:
    """What Export Check takes (the exporter settings, the tolerance, the bones to fix)."""

    settings: object = "default"
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    bones: Optional[str] = None

    def check_options(self) -> export_check.ExportCheckOptions:
        return export_check.ExportCheckOptions(self.settings, self.tolerance_deg, self.bones)


@dataclass
class FixResult(EditOutcome):
    """One target of one take: how far Blender's motion moved (``worst_deviation_deg``, at any time),
    at whole frames, and where the export cannot follow the original (``unfollowed``: (first frame,
    last frame, degrees) of each stretch where the fixed take plays the slerp between the original's
    whole-frame poses instead, or jumps within ``SMALLEST_KEY_GAP``)."""

    _: KW_ONLY
    take: str = ""
    moved_at_whole_frames_deg: float = 0.0
    unfollowed: list = field(default_factory=list)

    done_word: ClassVar[str] = "fixed"


@dataclass
class ExportFixReport(EditReport):
    """The check before (``before``), each target's fix (``results``), the check after (``after``)."""

    _: KW_ONLY
    before: export_check.ExportCheckReport
    after: Optional[export_check.ExportCheckReport] = None
    results: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    sampled: bool = True

    nothing_done: ClassVar[str] = "Nothing fixed for export"

    def nothing_to_do_summary(self, unchanged) -> Optional[str]:
        return None

    def done_summary(self, done) -> str:
        worst = self.worst
        was = self.before.worst.worst_deviation_deg if self.before.worst else 0.0
        now = self.after.worst.worst_deviation_deg if self.after and self.after.worst else 0.0
        line = (f"Fixed {plural(len(done), 'target')} for export: Blender's motion moved at most "
                f"{degrees_up(worst.worst_deviation_deg)} degrees{worst.where()}; the export plays within "
                f"{degrees_up(now)} degrees of Blender (was {degrees_up(was)})")
        unfollowed = [r for r in done if r.unfollowed]
        if unfollowed:
            line += (f"; {plural(len(unfollowed), 'target')} with motion between frames the export cannot follow "
                     + ("(it now plays the shortest path between whole frames)" if self.sampled else
                        f"(jumps, now turns within {SMALLEST_KEY_GAP:g} frame)"))
        if self.after is not None and self.after.beyond_tolerance:
            line += f"; {plural(len(self.after.beyond_tolerance), 'target')} still beyond the tolerance"
        return line

    @property
    def summary_with_check(self) -> str:
        return self.summary() if self.done else f"{self.summary()}: {self.before.summary()}"


@pipeline.edit_function
def fix_for_export(objects, options: Optional[ExportFixOptions] = None) -> ExportFixReport:
    """Check the export of `objects`, fix every take beyond the tolerance, and check again.

    Raises ValueError (bad settings or tolerance) and AnimIOError (the exporter failed) before anything
    is written, with one sentence saying what to do."""
    options = options or ExportFixOptions()
    before = export_check.check_export(objects, options.check_options())
    sampled = export_check.settings_sampled(before.settings)
    report = ExportFixReport(before=before, tolerance_deg=options.tolerance_deg, sampled=sampled)
    by_name = {obj.name: obj for obj in objects}
    for take in before.takes:
        beyond = [r for r in take.results if r.worst_deviation_deg > options.tolerance_deg and not r.reason]
        if not take.exported or not beyond:
            continue
        owner = by_name[take.owner]
        report.results.extend(_fix_take(owner, take, beyond, sampled, options.tolerance_deg, report.warnings))
    if report.done:
        report.after = export_check.check_export(objects, options.check_options())
        report.warnings.extend(_still_beyond(report.after))
    report.warnings.extend(_unfollowed_warnings(report.done, sampled))
    return report


def _still_beyond(after) -> list:
    """What the check after the fix still finds, and what to do (keys before frame 0, say: the runtime
    starts the clip at 0 s)."""
    return [Message(Code.OTHER, f"{r.label}: '{r.take}' still plays {degrees_up(r.worst_deviation_deg)} degrees away "
                    f"in the export at frame {r.worst_frame:g} ({r.cause}): {r.advice}",
                    r.label) for r in after.beyond_tolerance]


def _unfollowed_warnings(done, sampled) -> list:
    how = ("a per-frame sampled export cannot follow it; it now plays the shortest path between the original's "
           "whole-frame poses (export unsampled to keep it)" if sampled else
           f"it jumps there; it now turns within {SMALLEST_KEY_GAP:g} frame before the jump")
    return [Message(Code.OTHER, f"{r.label}: '{r.take}' moved up to {degrees_up(r.worst_deviation_deg)} degrees "
                    f"between frames {', '.join(f'{a:g}-{b:g}' for a, b in r.unfollowed[:5])}"
                    f"{' and more' if len(r.unfollowed) > 5 else ''}: {how}", r.label)
            for r in done if r.unfollowed]


def _fix_take(owner, checked, beyond, sampled, tolerance_deg, warnings) -> list:
    take = next(t for t in export_check._rotation_takes(owner) if t.action.name == checked.action)
    with gltf_export.take_played_alone(owner, take):
        targets = [t for t in animio.object_and_bone_targets(owner) if t.label in {r.label for r in beyond}]
        fixed = pipeline.run(_ExportFix(take, checked, beyond, sampled, tolerance_deg), targets, TargetsReport())
    # (a group of targets that share curves is refused, so none is ever included as a sharer)
    warnings.extend(w for w in fixed.warnings if w.code is not Code.SHARER_INCLUDED)
    if take.kind == action_compat.TAKE_NLA and export_check.strips_timed_otherwise(owner, take.action):
        warnings.append(Message(Code.NLA, f"{owner.name}: '{take.action.name}' plays in the scene through NLA strips, "
                                "and the export drops their timing (offset, scale, repeats): it was fixed at its "
                                "own frames, as the export plays it; bake the NLA into one action to export "
                                "what the scene plays", owner.name))
    return fixed.results


@dataclass
class _Plan:
    """The keys to write on one target, and where its motion before them was sampled."""

    target: object
    result: FixResult
    frames: np.ndarray
    before: np.ndarray
    key_frames: np.ndarray
    key_values: np.ndarray
    outside: played.OutsideTheKeys = None  # what linear extrapolation played before the first key and after the last
    written: object = None


class _ExportFix(pipeline.Edit):
    """The fix of one take's targets beyond the tolerance as the edit pipeline runs it (inside
    ``gltf_export.take_played_alone``): each planned from the export's model, written as LINEAR quaternion
    keys, and measured by itself at the quarter frames, keys and middles it planned on (:meth:`own_measurement`:
    the figures at whole frames and the stretches the export cannot follow too)."""

    new_mode = "QUATERNION"
    # Nothing of a chunk's plans is needed by the next (each target is measured by itself from the keys it
    # wrote): a chunk of targets is planned, written and measured, then let go of (pipeline.CHUNK_KEYS).
    chunked = True

    def __init__(self, take, checked, beyond, sampled, tolerance_deg):
        self.take, self.checked, self.sampled, self.tolerance_deg = take, checked, sampled, tolerance_deg
        self.check_of = {r.label: r for r in beyond}
        self.outside = []  # per target planned, what its curves played outside their keys

    def problem_of(self, target):
        return _why_not_fixed(target, self.take, self.check_of[target.label], self.sampled)

    def new_result(self, target):
        return FixResult.of(target, take=self.checked.name, action=self.checked.action)

    def plan(self, target, result) -> _Plan:
        plan = _planned(target, result, self.sampled, self.tolerance_deg)
        self.outside.append(plan.outside)
        return plan

    def write(self, plan) -> None:
        plan.written = animio.write_rotation(plan.target, "QUATERNION", plan.key_frames, plan.key_values,
                                             interpolation="LINEAR", set_mode=True, remove_other_modes=True)
        plan.result.keys_after = len(plan.written.stored[0].co)  # keys within 0.01 frame are written as one

    def measured_by_itself(self, plan) -> bool:
        return True

    def own_measurement(self, plan) -> tuple:
        after = animio.RotationSource(plan.target, known_keys=plan.written.stored).evaluate(plan.frames)
        return _measured(plan.result, plan.frames, plan.before, after, self.sampled, self.tolerance_deg)

    def finish(self, report) -> None:
        for outside in self.outside:  # (of the targets still written: a target put back plays as it did)
            report.warnings.extend(outside.changes())


def _why_not_fixed(target, take, check, sampled) -> Optional[Message]:
    if sampled and check.cause == export_check.AT_KEYS:
        return Message(Code.OTHER, "the export's own samples are not Blender's pose (a constraint or driver the "
                       "exporter does not sample): not a problem of its keys", target.label)
    mode = target.rotation_mode
    problem = checks.edit_problem(target, None if mode == "QUATERNION" else "QUATERNION", nla_converted_too=True)
    if problem is None:
        followers, conflicts = checks.curve_players(target, "QUATERNION")
        if followers or conflicts:
            problem = Message(Code.SHARED_CURVES, "other targets play the same curves: not fixed for export yet")
    return problem or _other_takes_problem(target, take)


def _other_takes_problem(target, take) -> Optional[Message]:
    """Why the fix's QUATERNION mode would stop another take of the target (one keyed in Euler or
    axis-angle: the mode is the target's, not the take's), or None."""
    paths = {target.data_path(prop) for prop in animio.ROTATION_PROPERTIES if prop != "rotation_quaternion"}
    for other in export_check._rotation_takes(target.owner):
        if other.action == take.action and other.slot == take.slot:
            continue
        curves = [fcurve for slot, container in action_compat.action_slots(other.action)
                  if other.slot is None or slot == other.slot for fcurve in container.fcurves]
        if any(fcurve.data_path in paths for fcurve in curves):
            return Message(Code.NLA, f"its take '{other.action.name}' keys it in Euler or axis-angle, which the "
                           "fix's quaternion mode would stop: convert every take to quaternion first (Convert with "
                           "All Takes), then fix", target.label)
    return None


def _planned(target, result, sampled, tolerance_deg) -> _Plan:
    """The keys of `target`'s fix, and what Blender plays of its original where it is to be measured."""
    source = animio.RotationSource(target)
    keyed = source.keyed_frames
    start, end = float(keyed[0]), float(keyed[-1])
    frames, before = _sampled_original(source, start, end)
    if sampled:
        key_frames, key_values = _sampled_plan(source, start, end)
    else:
        key_frames, key_values = _unsampled_plan(source, frames, before, start, end, tolerance_deg)
    # The original also at the new keys and in the middle of each of their intervals (measured there too).
    extra = np.setdiff1d(np.concatenate([key_frames, (key_frames[1:] + key_frames[:-1]) / 2]), frames)
    frames = np.concatenate([frames, extra])
    order = np.argsort(frames, kind="stable")
    frames = frames[order]
    before = np.concatenate([before, _quaternions(source, extra)])[order]
    outside = played.OutsideTheKeys([(target, source, start, end)])  # (new keys, new end slopes)
    source.prefetch(frames)
    source.detach()
    result.keys_before = result.keys_after = len(keyed)
    return _Plan(target, result, frames, before, key_frames, key_values, outside)


def _measured(result, frames, before, after, sampled, tolerance_deg) -> tuple:
    """(worst degrees, frame) Blender's motion moved, at any time; `result` gets how far at whole frames
    and the stretches the export cannot follow."""
    moved = rotmath.unit_angle_between(before, after)
    envelope = np.minimum(keyplan.deviation_envelope(frames, moved), 180.0)
    worst = int(np.argmax(envelope))
    whole = frames == np.round(frames)
    result.moved_at_whole_frames_deg = float(moved[whole].max()) if whole.any() else 0.0
    # Where the motion moved beyond the tolerance, the original is not what the export can play: it now
    # plays the slerp between the original's whole-frame poses (sampled), or turns within
    # SMALLEST_KEY_GAP before a jump (unsampled).
    result.unfollowed = _stretches(frames, moved > tolerance_deg, sampled)
    return float(envelope[worst]), float(frames[worst])


def _stretches(frames, mask, whole_frames) -> list:
    """(first frame, last frame) of each run of `mask`: widened to the whole frames around it, or to the
    samples around it."""
    if not mask.any():
        return []
    if whole_frames:
        starts = np.floor(frames[mask])
        ends = np.maximum(np.ceil(frames[mask]), starts + 1)
    else:
        index = np.flatnonzero(mask)
        starts, ends = frames[np.maximum(index - 1, 0)], frames[np.minimum(index + 1, len(frames) - 1)]
    merged = []
    for first, last in zip(starts, ends):
        if merged and first <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], last)
        else:
            merged.append([first, last])
    return [(float(a), float(b)) for a, b in merged]


def _quaternions(source, frames) -> np.ndarray:
    values = source.evaluate(frames)
    return values if source.mode == "QUATERNION" else rotmath.to_quaternion(values, source.mode)


def _sampled_original(source, start, end):
    """(frames, unit quaternions) of what Blender plays of the original: every quarter frame and key,
    refined wherever it turns fast."""
    frames = keyplan.dense_frames(source.keyed_frames, np.floor(start), np.ceil(end),
                                  samples_per_frame=SAMPLES_PER_FRAME)
    for _ in range(2):
        stored = source.evaluate(frames)
        refined = keyplan.refined_frames(frames, keyplan.channel_travel_deg(stored, source.mode))
        if len(refined) == len(frames):
            break
        frames = refined
    return frames, _quaternions(source, frames)


def _whole_frame_keys(source, start, end):
    whole = np.arange(np.floor(start), np.ceil(end) + 1.0)
    return whole, rotmath.quaternion_continuous(_quaternions(source, whole))[0]


def _sampled_plan(source, start, end):
    return _keys_along_slerp(*_whole_frame_keys(source, start, end))


def _unsampled_plan(source, frames, before, start, end, tolerance_deg):
    """Keys whose slerp stays within a quarter of the tolerance of the original at every sample and in
    the middle of every interval, bisecting the intervals that stray (down to ``SMALLEST_KEY_GAP``)."""
    key_frames = np.union1d(np.arange(np.floor(start), np.ceil(end) + 1.0), source.keyed_frames)
    key_frames = np.unique(key_frames.astype(np.float32).astype(np.float64))
    for _ in range(_PASSES):
        values = rotmath.quaternion_continuous(_quaternions(source, key_frames))[0]
        middles = (key_frames[1:] + key_frames[:-1]) / 2
        at = np.concatenate([frames, middles])
        original = np.concatenate([before, _quaternions(source, middles)])
        astray = rotmath.unit_angle_between(_slerp_path(key_frames, values, at), original) > tolerance_deg / 4
        interval = np.clip(np.searchsorted(key_frames, at[astray], side="right") - 1, 0, len(middles) - 1)
        interval = np.unique(interval)
        interval = interval[np.diff(key_frames)[interval] > SMALLEST_KEY_GAP]
        if not len(interval):
            break
        key_frames = np.unique(np.concatenate([key_frames, middles[interval]]).astype(np.float32).astype(np.float64))
    values = rotmath.quaternion_continuous(_quaternions(source, key_frames))[0]
    return _keys_along_slerp(key_frames, values)


def _slerp_path(key_frames, values, frames) -> np.ndarray:
    """What a glTF runtime plays of LINEAR keys at `frames`: the shortest-path slerp, clamped at the ends."""
    if len(key_frames) == 1:
        return np.broadcast_to(values[0], (len(frames), 4)).copy()
    after = np.clip(np.searchsorted(key_frames, frames, side="right"), 1, len(key_frames) - 1)
    fraction = np.clip((frames - key_frames[after - 1]) / (key_frames[after] - key_frames[after - 1]), 0.0, 1.0)
    return rotmath.slerp(values[after - 1], values[after], fraction)


def _keys_along_slerp(key_frames, values):
    """The keys, and in each interval turning further than ``MAX_KEY_TURN_DEG`` more keys evenly along the
    slerp between its two, so that Blender's NLERP between keys is the slerp within 0.01 degrees (as many as fit
    ``_KEY_SPACING`` apart: in a jump the keys cannot follow, Blender's path and the slerp may part there)."""
    if len(key_frames) == 1:
        return key_frames, values
    turn = rotmath.unit_angle_between(values[:-1], values[1:])
    room = np.floor(np.diff(key_frames) / _KEY_SPACING)  # a short interval turning far gets fewer keys
    pieces = np.maximum(1, np.minimum(np.ceil(turn / MAX_KEY_TURN_DEG), room)).astype(int)
    interval = np.repeat(np.arange(len(pieces)), pieces)
    step = np.arange(len(interval)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    fraction = step / pieces[interval]
    frames = key_frames[interval] + fraction * (key_frames[interval + 1] - key_frames[interval])
    inner = rotmath.slerp(values[interval], values[interval + 1], fraction)
    frames = np.append(frames, key_frames[-1])
    inner = np.concatenate([inner, values[-1:]])
    frames32 = frames.astype(np.float32).astype(np.float64)
    keep = np.concatenate([[True], np.diff(frames32) > 0])  # keys one float32 frame apart are one key
    return frames32[keep], rotmath.quaternion_continuous(inner[keep])[0]


__all__ = ["ExportFixOptions", "ExportFixReport", "FixResult", "fix_for_export"]
