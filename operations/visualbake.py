"""Bake what Blender shows (constraints, IK, drivers) into each target's own rotation curves.

The library function behind the ``rotation_doctor.bake_visual`` operator and the batch front end.

1. Every frame of the range is set once (``scene.frame_set``) and the poses are read in bulk: all
   pose bones of an armature with one ``pose.bones.foreach_get("matrix", ...)``, objects through
   ``convert_space`` (world to local). A bone's local rotation is worked out in numpy from its
   armature-space pose matrix, its parent's and the rest matrices
   (``pose = parent_pose @ (parent_rest^-1 @ rest) @ basis``, so ``basis = (parent_rest^-1 @ rest)^-1
   @ parent_pose^-1 @ pose``; on the rotation parts, with each matrix's scale divided out, the inverses
   are transposes). Bones that do not inherit their parent's rotation, or whose parents scale unevenly,
   are not worked out that way: bake those through Blender's own bake.
2. The rotations become one continuous track in the target's own rotation mode
   (``rotmath.continuous_track``: no sign flips, no wraps; a turn keeps counting, so extra turns stay).
3. Keys: by default as few as keep the baked curves within the tolerance of the visual rotation at
   every baked frame (simplify's planner, ``simplify.KeyFit``: Bezier keys with slopes fitted to the
   track), or a key every `step` frames. The target's curves of its mode are replaced by them.
4. Optionally the constraints of the baked targets are removed (otherwise they still act on top of
   the new keys, as they do after Blender's own visual bake).

The report gives, per target, the keys written and the worst angle between the visual rotation and
the baked curves at the baked frames (the curves as Blender will evaluate them, from the keys written).

Refused, before anything is written: linked or non-editable targets, a rotation driven by a driver
(the driver would override the keys: remove it first), owners whose animation plays through NLA
strips (bake the NLA into an action first), and curves shared with another object or bone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio, rotmath
from . import checks, simplify
from .report import DEFAULT_TOLERANCE_DEG, Code, EditReport, KeyedOutcome, Message, Status, TargetsReport, \
    plural, some_names
from ..curvemath import keyplan


@dataclass(frozen=True)
class BakeOptions:
    """How to bake.

    Attributes
    ----------
    tolerance_deg : float
        Adaptive keys (step None): the largest angle the baked curves may differ from the visual
        rotation at a baked frame.
    step : int or None
        A key every `step` frames instead (and at the last frame).
    frame_range : (int, int) or None
        The frames to bake; None: the scene's range.
    clear_constraints : bool
        Remove the constraints of the baked targets afterwards.
    """

    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    step: Optional[int] = None
    frame_range: Optional[tuple] = None
    clear_constraints: bool = False

    def validate(self):
        if not (np.isfinite(self.tolerance_deg) and self.tolerance_deg > 0):
            raise ValueError(f"the tolerance must be a positive number of degrees, got {self.tolerance_deg}")
        if self.step is not None and (int(self.step) != self.step or self.step < 1):
            raise ValueError(f"the bake step must be a whole number of frames >= 1, got {self.step}")
        if self.frame_range is not None:
            start, end = self.frame_range
            if end <= start:
                raise ValueError(f"the frames to bake must start before they end, got {start} to {end}")
            keyplan.validate_frame_range(self.frame_range, "the frames to bake")


@dataclass
class BakeResult(KeyedOutcome):
    """What the bake did to one target: a ``report.KeyedOutcome`` (status DONE, baked, or SKIPPED; the
    worst angle between the visual rotation and the baked curves at the baked frames; no keys before:
    the bake replaces them), and

    Attributes
    ----------
    frames_sampled : int
    constraints_removed : int
    """

    done_word = "baked"

    frames_sampled: int = 0
    constraints_removed: int = 0


@dataclass
class BakeReport(TargetsReport, EditReport):
    """The outcome of one visual bake: the options, the frames baked, a result per target (``baked``,
    ``skipped``) and warnings (constraints left acting on baked bones)."""

    options: BakeOptions
    frame_range: tuple = ()

    nothing_done = "Nothing baked"
    baked = property(lambda self: self.done)

    def done_summary(self, baked) -> str:
        worst = self.worst
        how = f"a key every {plural(self.options.step, 'frame')}" if self.options.step \
            else f"adaptive, tolerance {self.options.tolerance_deg:g}°"
        line = (f"Baked {plural(len(baked), 'target')} over frames {self.frame_range[0]:g}-"
                f"{self.frame_range[1]:g} ({how}): {sum(r.keys_after for r in baked)} keys; worst "
                f"{worst.worst_deviation_deg:.3g}°{worst.where()}")
        removed = sum(r.constraints_removed for r in baked)
        if removed:
            line += f"; removed {plural(removed, 'constraint')}"
        return line


def _problem(target) -> Optional[Message]:
    if not target.is_editable:
        return checks.LINKED
    if animio.plays_through_nla(target.owner):
        return Message(Code.NLA, "its animation plays through NLA strips: bake the NLA into one action first "
                       "(Object > Animation > Bake Action), then bake the constraints")
    mode_animated = checks.mode_animated_problem(target)
    if mode_animated is not None:
        return mode_animated
    info = animio.inspect_rotation(target)
    if info.is_keyed and not info.editable:
        return Message(Code.NOT_EDITABLE, info.not_editable_reason or "its action cannot be edited")
    if info.driven_channels:
        return Message(Code.DRIVEN, "its rotation is driven by a driver, which would override the baked keys: "
                       "remove the driver first")
    return None


def _constraints(target):
    return target.pose_bone.constraints if target.is_bone else target.owner.constraints


def _sample_visual_rotations(targets, frames, scene):
    """(N, T, 4): the local rotation each target shows at each frame (constraints and all), unit quaternions."""
    armatures = {}
    objects = []
    for column, target in enumerate(targets):
        if target.is_bone:
            armatures.setdefault(target.owner.name_full, (target.owner, []))[1].append((column, target.bone_name))
        else:
            objects.append((column, target.owner))
    buffers = {name: np.empty((len(frames), len(owner.pose.bones) * 16), dtype=np.float32)
               for name, (owner, _) in armatures.items()}
    object_matrices = np.empty((len(frames), len(objects), 3, 3))
    previous = scene.frame_current, scene.frame_subframe
    try:
        for i, frame in enumerate(frames):
            whole = int(np.floor(frame))
            scene.frame_set(whole, subframe=float(frame - whole))
            for name, (owner, _) in armatures.items():
                owner.pose.bones.foreach_get("matrix", buffers[name][i])
            for j, (_, obj) in enumerate(objects):
                local = obj.convert_space(matrix=obj.matrix_world, from_space="WORLD", to_space="LOCAL")
                object_matrices[i, j] = np.array(local)[:3, :3]
    finally:
        scene.frame_set(previous[0], subframe=previous[1])
    rotations = np.empty((len(frames), len(targets), 3, 3))
    for j, (column, _) in enumerate(objects):
        rotations[:, column] = object_matrices[:, j]
    for name, (owner, wanted) in armatures.items():
        bones = owner.pose.bones
        # foreach_get gives each matrix column by column; the rotation part has the scale divided out.
        index = {bone.name: i for i, bone in enumerate(bones)}
        parent = np.array([index[bone.parent.name] if bone.parent is not None else -1 for bone in bones])
        columns = [column for column, _ in wanted]
        chosen = np.array([index[bone_name] for _, bone_name in wanted])
        # Only the matrices of the chosen bones and their parents (float64 from here).
        needed = np.zeros(len(bones), dtype=bool)
        needed[chosen] = True
        needed[parent[chosen][parent[chosen] >= 0]] = True
        pose = np.zeros((len(frames), len(bones), 3, 3))
        pose[:, needed] = buffers[name].reshape(len(frames), len(bones), 4, 4)[:, needed, :3, :3].transpose(0, 1, 3, 2)
        pose[:, needed] /= np.linalg.norm(pose[:, needed], axis=-2, keepdims=True)
        rest = np.array([np.array(bone.bone.matrix_local)[:3, :3] for bone in bones])  # rigid
        has_parent = parent[chosen] >= 0
        # basis = rest^T @ parent_rest @ parent_pose^T @ pose (rotations: inverses are transposes)
        parent_rest = np.where(has_parent[:, None, None], rest[parent[chosen]], np.eye(3))
        offset = np.swapaxes(rest[chosen], -1, -2) @ parent_rest  # (T, 3, 3)
        local = pose[:, chosen]
        if has_parent.any():  # (a root's parent pose is the identity)
            parent_pose = np.where(has_parent[None, :, None, None], pose[:, parent[chosen]], np.eye(3))
            local = np.swapaxes(parent_pose, -1, -2) @ local
        rotations[:, columns] = offset[None] @ local
    return rotmath.matrix_to_quaternion(rotations)


# Refinement starts from a key about every this many frames (then drops those not needed). Baked
# constraints keep about one key in eight frames at 0.1 degrees: starting near that leaves less to drop
# (every 4 frames: 2% fewer keys, a quarter more planning).
_START_SPACING_FRAMES = 8


class _Job:
    """One target's keys, planned by simplify.KeyFit."""

    def __init__(self, target, frame_count, options):
        self.target = target
        self.linear_extrapolation = False
        self.tolerance_deg = 0.98 * options.tolerance_deg  # (float32 keys)
        self.is_key_sample = np.ones(frame_count, dtype=bool)
        self.protected = np.array([0, frame_count - 1]) if frame_count > 1 else np.array([0])
        self.key_index = self.start_keys()

    def start_keys(self):
        last = self.protected[-1]
        return np.union1d(self.protected, np.arange(0, last, _START_SPACING_FRAMES))


def bake_visual(targets: Iterable, options: BakeOptions = BakeOptions(),
                progress: Optional[Callable[[int, int], None]] = None, scene=None) -> BakeReport:
    """Bake the rotation each target (animio.RotationTarget) shows in `scene` (the context's by default)
    into keys of its own rotation mode, as `options` say; `progress(done, total)` hears how far it got.
    Returns a BakeReport (see the module docstring for what is refused)."""
    import bpy

    options.validate()
    scene = scene or bpy.context.scene
    start, end = options.frame_range or (scene.frame_start, scene.frame_end)
    report = BakeReport(options, (float(start), float(end)))
    targets = list(dict.fromkeys(targets))
    results = {target: BakeResult(target.label, target.rotation_mode) for target in targets}
    report.results.extend(results.values())
    # Targets without an action share no curves; the others are screened for sharing as every edit is.
    unanimated = [t for t in targets if animio.action_compat.channel_container(t.owner) is None]
    groups, refused, report.warnings = checks.screen([t for t in targets if t not in unanimated], _problem)
    for target in unanimated:
        problem = _problem(target)
        if problem is None:
            groups.append([target])
        else:
            refused.append((target, problem))
    for target, problem in refused:
        results[target].skip(problem)
    chosen = []
    for group in groups:
        if len(group) > 1:  # each shows its own motion: one set of curves cannot hold both
            for member in group:
                if member in results:
                    results[member].skip(Message(Code.SHARED_CURVES, f"its curves are also played by "
                                                 f"{some_names(group[1:])}: give each its own action first"))
            continue
        chosen.append(group[0])
    # (a sharer is refused above, not changed with the target)
    report.warnings = [w for w in report.warnings if w.code is not Code.SHARER_INCLUDED]
    if not chosen:
        return report
    frames = keyplan.bake_frames(start, end, 1)
    if progress is not None:
        progress(0, 3)
    visual = _sample_visual_rotations(chosen, frames, scene)  # (N, T, 4)
    if progress is not None:
        progress(1, 3)
    by_mode = {}
    for column, target in enumerate(chosen):
        by_mode.setdefault(target.rotation_mode, []).append(column)
    planned = []
    for mode, columns in by_mode.items():
        reference = np.zeros(3) if mode in rotmath.EULER_ORDERS else None
        track = rotmath.continuous_track(visual[:, columns], mode, reference)  # (N, B, C)
        # Slopes from the neighbouring frames (the ends mirror their one neighbour).
        before = np.concatenate([2.0 * track[:1] - track[1:2], track[:-1]]) if len(frames) > 1 else track
        after = np.concatenate([track[1:], 2.0 * track[-1:] - track[-2:-1]]) if len(frames) > 1 else track
        steps = np.ones(len(frames))
        left, right = keyplan.sample_slopes(frames, track, before, after, steps, steps)
        jobs = [_Job(chosen[column], len(frames), options) for column in columns]
        count = track.shape[-1]
        fit = simplify.KeyFit(jobs, mode, frames, track, left, right,
                              [np.full(len(frames), animio.INTERPOLATION_VALUES["BEZIER"], dtype=np.int32)] * len(jobs),
                              np.zeros((len(jobs), count)), [tuple(range(count))] * len(jobs))
        if options.step is None:
            fit.run(range(len(jobs)))
        else:
            key_index = keyplan.indices_of(frames, keyplan.bake_frames(start, end, options.step))
            for job in jobs:
                job.key_index = key_index
        envelopes = [fit.planned_envelope(b) for b in range(len(jobs))]  # (the plan's own, when it ran)
        if any(envelope is None for envelope in envelopes):
            deviation = keyplan.deviation_envelope(frames, fit.deviation(range(len(jobs)), [j.key_index for j in jobs]))
            envelopes = [deviation[:, b] for b in range(len(jobs))]
        slopes = fit.all_slopes(range(len(jobs)), [job.key_index for job in jobs])
        for b, job in enumerate(jobs):
            planned.append((fit, b, job, keyplan.worst_point(frames, envelopes[b]), slopes[b]))
    if progress is not None:
        progress(2, 3)
    for fit, b, job, (worst_deg, worst_frame), slopes in planned:
        target, result = job.target, results[job.target]
        try:
            animio.write_rotation_channels(target, fit.mode, fit.channels(b, job.key_index, slopes), set_mode=False,
                                           remove_other_modes=False, extrapolation="CONSTANT")
        except animio.AnimIOError as error:  # checked before, so only a surprise gets here
            result.skip(str(error))
            continue
        result.frames_sampled, result.keys_after = len(frames), len(job.key_index)
        result.worst_deviation_deg, result.worst_frame = worst_deg, worst_frame
    if options.clear_constraints:
        for target in chosen:
            result = results[target]
            if result.status is not Status.DONE:
                continue
            constraints = _constraints(target)
            result.constraints_removed = len(constraints)
            for constraint in list(constraints):
                constraints.remove(constraint)
        report.warnings.extend(_constraints_left_acting(chosen))
    if progress is not None:
        progress(3, 3)
    return report


def _constraints_left_acting(baked) -> list:
    """Warnings for IK constraints on bones not baked whose chain moves a baked bone."""
    baked_bones = {(t.owner.name_full, t.bone_name) for t in baked if t.is_bone}
    warnings = []
    for owner in {t.owner for t in baked if t.is_bone}:
        for pose_bone in owner.pose.bones:
            if (owner.name_full, pose_bone.name) in baked_bones:
                continue
            for constraint in pose_bone.constraints:
                if constraint.type != "IK" or constraint.mute:
                    continue
                chain, bone = [], pose_bone
                while bone is not None and (constraint.chain_count == 0 or len(chain) < constraint.chain_count):
                    chain.append(bone.name)
                    bone = bone.parent
                moved = [name for name in chain if (owner.name_full, name) in baked_bones]
                if moved:
                    warnings.append(Message(Code.CONSTRAINT_LEFT, f"the IK constraint {constraint.name} of "
                                            f"{owner.name} / {pose_bone.name} still moves {', '.join(moved[:3])}: "
                                            f"bake and clear {pose_bone.name} too"))
    return warnings


def constrained_targets(objects) -> list:
    """The targets among `objects` whose rotation constraints may change: objects and pose bones with
    constraints, and the bones an IK constraint moves (its chain), in object and bone order."""
    targets = []
    for obj in objects:
        if len(obj.constraints):
            targets.append(animio.RotationTarget(obj))
        if obj.type != "ARMATURE" or obj.pose is None:
            continue
        moved = set()
        for pose_bone in obj.pose.bones:
            if len(pose_bone.constraints):
                moved.add(pose_bone.name)
            for constraint in pose_bone.constraints:
                if constraint.type == "IK":
                    bone, count = pose_bone, 0
                    while bone is not None and (constraint.chain_count == 0 or count < constraint.chain_count):
                        moved.add(bone.name)
                        bone, count = bone.parent, count + 1
        targets.extend(animio.RotationTarget(obj, bone.name) for bone in obj.pose.bones if bone.name in moved)
    return targets
