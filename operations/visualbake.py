"""Bake what Blender shows (constraints, IK, drivers) into each target's own rotation curves.

The library function behind the ``rotation_doctor.bake_visual`` operator and the batch front end.

1. Every frame of the range is set once (``scene.frame_set``) and the poses are read in bulk
   (``visual_pose``: all pose bones of an armature in one call, objects' ``matrix_local``); where the
   visual motion turns further than ``keyplan.MAX_SAMPLE_TURN_DEG`` between two samples, sub-frames
   are sampled too (``keyplan.refined_frames``). The local rotation that shows each pose once the
   constraints are gone is worked out in numpy, as Blender composes poses (parents, parent inverses,
   delta rotations, ``use_inherit_rotation`` and ``inherit_scale``), a block of frames at a time
   (``PoseSampler.rotations``): of each sample only that rotation and what the target showed are kept
   (a unit quaternion each), never the pose matrices of the whole range.
2. The rotations become one continuous track in the target's own rotation mode
   (``rotmath.continuous_track``: no sign flips, no wraps; a turn keeps counting, so extra turns stay).
3. Keys: by default as few as keep the baked curves within the tolerance of the visual rotation at
   every sample (simplify's planner, ``keyfit.KeyFit``: Bezier keys with slopes fitted to the track,
   on whole frames unless only a sub-frame holds it), or a key every `step` frames. The target's curves
   of its mode are replaced by them. Targets are planned and written a chunk at a time (at most
   ``_CHUNK_SAMPLES`` samples), each chunk once every target is checked and just before its first
   write, so that what the bake holds does not grow with the rig beyond the samples' quaternions; a
   failure in a later chunk puts back what the chunks before it wrote (the edit pipeline's snapshots).
4. What the keys play is measured: the baked targets' constraints are muted, the samples are set
   again and what Blender shows is compared with what it showed before (``visual_pose.PoseSampler.
   shown``: a bone's rotation relative to its parent's where it inherits it, an object's relative to
   its parent), so that the report sees an error of step 1 too. The mute flags are put back.
5. Optionally the constraints of the baked targets are removed (otherwise they still act on top of
   the new keys, as they do after Blender's own visual bake).

With a tolerance at bone tips (``BakeOptions.tolerance_cm``), ``tip_tolerance.BakeTips`` gives each baked bone
the angle of step 3 from its reach, the poses are sampled at every quarter frame at least, and after step 4
every head and tail of the baked bones' armatures is read from Blender as it plays the keys (the baked bones'
constraints muted) and compared with what it showed: the baked bones above one that moved too far are planned
again tighter (the pipeline's review), and the report gives the worst tip drift besides the worst angle.

The report gives, per target, the keys written and the worst angle between what it showed and what the
keys alone play: the larger of that measurement and the plan's envelope (the peaks between samples
estimated from the keys, ``keyplan.deviation_envelope``).

Refused, before anything is written: linked or non-editable targets, a rotation driven by a driver
(the driver would override the keys: remove it first), owners whose animation plays through NLA
strips (bake the NLA into an action first), curves shared with another object or bone, and a visual
pose no rotation key can show (it shears or mirrors, or its parent scales unevenly and its inherit_scale
mode is not FULL: ``visual_pose``).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio, rotmath
from . import checks, pipeline, tip_tolerance, visual_pose
from .keyfit import KeyFit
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
        The frames to bake; None: every frame the scene plays (``animio.played_frame_range``: its
        range and, when it is on, its preview range).
    clear_constraints : bool
        Remove the constraints of the baked targets afterwards.
    tolerance_cm : float or None
        Adaptive keys held at the bone tips instead (``tip_tolerance.BakeTips``): no head or tail of a baked
        bone's armature moves further than this many centimetres in the scene from where Blender showed it,
        at any time; objects keep ``tolerance_deg``. None: degrees.
    """

    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    step: Optional[int] = None
    frame_range: Optional[tuple] = None
    clear_constraints: bool = False
    tolerance_cm: Optional[float] = None

    def validate(self):
        if not (np.isfinite(self.tolerance_deg) and self.tolerance_deg > 0):
            raise ValueError(f"the tolerance must be a positive number of degrees, got {self.tolerance_deg}")
        if self.step is not None and (int(self.step) != self.step or self.step < 1):
            raise ValueError(f"the bake step must be a whole number of frames >= 1, got {self.step}")
        if self.tolerance_cm is not None:
            if not (np.isfinite(self.tolerance_cm) and self.tolerance_cm > 0):
                raise ValueError(f"the tip tolerance must be a positive number of centimetres, got {self.tolerance_cm}")
            if self.step is not None:
                raise ValueError("a tip tolerance chooses the keys itself: leave out the step (a key every N frames)")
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
    worst_tip_cm, worst_tip_frame : float or None
        With a tip tolerance, a bone's: how far its head or tail moved from where Blender showed it (cm), at
        any time, and where; None where not measured.
    """

    done_word = "baked"

    frames_sampled: int = 0
    constraints_removed: int = 0
    worst_tip_cm: Optional[float] = None
    worst_tip_frame: Optional[float] = None


@dataclass
class BakeReport(TargetsReport, EditReport):
    """The outcome of one visual bake: the options, the frames baked, a result per target (``baked``,
    ``skipped``) and warnings (constraints left acting on baked bones); with a tip tolerance, the worst any
    bone's head or tail moved (cm), where and on which bone."""

    options: BakeOptions
    frame_range: tuple = ()
    worst_tip_cm: Optional[float] = None
    worst_tip_frame: Optional[float] = None
    worst_tip_label: Optional[str] = None

    nothing_done = "Nothing baked"
    baked = property(lambda self: self.done)

    def done_summary(self, baked) -> str:
        worst = self.worst
        how = f"a key every {plural(self.options.step, 'frame')}" if self.options.step \
            else f"adaptive, tolerance {self.options.tolerance_deg:g}°" if self.options.tolerance_cm is None \
            else f"adaptive, tolerance {self.options.tolerance_cm:g} cm at the tips"
        line = (f"Baked {plural(len(baked), 'target')} over frames {self.frame_range[0]:g}-"
                f"{self.frame_range[1]:g} ({how}): {sum(r.keys_after for r in baked)} keys; worst "
                f"{worst.worst_deviation_deg:.3g}°{worst.where()}")
        if self.worst_tip_cm is not None:
            line += tip_tolerance.tips_summary(self.worst_tip_cm, self.worst_tip_frame, self.worst_tip_label,
                                               self.options.tolerance_cm)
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


# Sub-frames are sampled where the visual motion turns fast or bends sharply: at most this many rounds
# of refinement. Turns take one or two (each cuts every interval that still turns further than
# keyplan.MAX_SAMPLE_TURN_DEG, as PlayedMotion does); a kink is halved in on, one round a halving, down
# to keyplan.KINK_SMALLEST_STEP.
_REFINEMENT_ROUNDS = 12
# A sample is a kink where the cubic through its neighbours misses it by more than this share of the
# tolerance: keys fitted to the samples would miss the motion between them by about that much.
_KINK_SHARE_OF_TOLERANCE = 0.0625


def _sample(sampler, start, end, tolerance_deg, samples_per_frame=1):
    """Blender's poses at every frame of the range (every 1/`samples_per_frame` of one) and, where the motion
    turns fast or bends sharply, at sub-frames: (frames (N,), what the targets showed (float32 unit quaternions
    (N, T, 4), ``PoseSampler.rotations``), local rotations (N, T, 4), a problem per target or None)."""
    frames = keyplan.bake_frames(start, end, 1) if samples_per_frame == 1 \
        else keyplan.dense_frames(np.zeros(0), start, end, samples_per_frame, bake_step=1)
    visual, shown, problems = sampler.rotations(frames)
    for _ in range(_REFINEMENT_ROUNDS):
        refined = _refined(frames, visual, _KINK_SHARE_OF_TOLERANCE * tolerance_deg)
        if len(refined) == len(frames):
            break
        extra = np.setdiff1d(refined, frames)
        extra_visual, extra_shown, extra_problems = sampler.rotations(extra)  # (each sample on its own)
        problems = [problem or extra_problem for problem, extra_problem in zip(problems, extra_problems)]
        frames, (visual, shown) = sampler.merged(frames, [visual, shown], extra, [extra_visual, extra_shown])
    return frames, shown, visual, problems


def _refined(frames, visual, kink_limit_deg):
    """`frames` with the sub-frames where the motion of any target (columns of `visual` (N, T, 4)) turns
    further than ``keyplan.MAX_SAMPLE_TURN_DEG`` or bends sharper than `kink_limit_deg`: worked out a
    few targets at a time (the largest turn kept), so that its workings stay small."""
    travel, refined = np.zeros(max(len(frames) - 1, 0)), frames
    for columns in _column_chunks(range(visual.shape[1]), len(frames)):
        part = visual[:, columns]
        travel = np.maximum(travel, keyplan.rotation_travel_deg(part).max(axis=1, initial=0.0))
        # (a kink's intervals are halved whichever targets bend there: the chunks' halvings together are all's)
        refined = np.union1d(refined, keyplan.refined_at_kinks(frames, rotmath.quaternion_continuous(part)[0],
                                                               kink_limit_deg))
    return np.union1d(keyplan.refined_frames(frames, travel), refined)


# Planning and measuring take targets a few at a time: at most this many samples (frames times targets,
# the plan's midpoints counted) at once. Planning holds about a kilobyte a sample (tracks, slopes,
# quaternions, the fit's workings): some tens of megabytes, whatever the rig and range.
_CHUNK_SAMPLES = 1 << 14


def _column_chunks(columns, frame_count) -> list:
    """`columns` (targets) in consecutive chunks of at most :data:`_CHUNK_SAMPLES` samples over
    `frame_count` frames (one target at least)."""
    columns = list(columns)
    size = max(1, _CHUNK_SAMPLES // max(frame_count, 1))
    return [columns[start:start + size] for start in range(0, len(columns), size)]


# Refinement starts from a key about every this many frames (then drops those not needed). Baked
# constraints keep about one key in eight frames at 0.1 degrees: starting near that leaves less to drop
# (every 4 frames: 2% fewer keys, a quarter more planning).
_START_SPACING_FRAMES = 8


class _BakeJob:
    """One target's keys, planned by keyfit.KeyFit: on whole frames where it can (the sub-frames
    sampled where the motion turns fast are checked, and get a key only where no frame can hold it)."""

    def __init__(self, target, frames, tolerance_deg):
        self.target = target
        self.linear_extrapolation = False
        self.tolerance_deg = 0.98 * tolerance_deg  # (float32 keys)
        self.is_key_sample = frames == np.round(frames)
        self.protected = np.array([0, len(frames) - 1]) if len(frames) > 1 else np.array([0])
        self.start_at = keyplan.indices_of(frames, keyplan.bake_frames(frames[0], frames[-1], _START_SPACING_FRAMES))
        self.key_index = self.start_keys()

    def start_keys(self):
        return np.union1d(self.protected, self.start_at)


@pipeline.edit_function
def bake_visual(targets: Iterable, options: BakeOptions = BakeOptions(),
                progress: Optional[Callable[[int, int], None]] = None, scene=None) -> BakeReport:
    """Bake the rotation each target (animio.RotationTarget) shows in `scene` (the context's by default)
    into keys of its own rotation mode, as `options` say; `progress(done, total)` hears how far it got.
    Returns a BakeReport (see the module docstring for what is refused)."""
    import bpy

    options.validate()
    scene = scene or bpy.context.scene
    # Without a range, every frame the scene plays, as every measurement counts them (the preview
    # range too when it is on, negative frames included).
    start, end = options.frame_range or animio.played_frame_range((), scene)
    report = BakeReport(options, (float(start), float(end)))
    return pipeline.run(_VisualBake(options, scene, (float(start), float(end))), targets, report, progress)


class _VisualBake(pipeline.Edit):
    """The visual bake as the edit pipeline runs it: every target's visual rotation sampled through Blender
    at once (a block of frames at a time), keys planned per rotation mode a chunk of targets at a time
    (``KeyFit``), written, and measured here: what Blender plays with the constraints muted against what
    the scene showed (a target that plays another's curves is refused: each shows its own motion)."""

    def __init__(self, options, scene, frame_range):
        self.options, self.scene, self.frame_range = options, scene, frame_range
        self.results, self.chosen, self.written = {}, [], []
        self.measured = False
        self.tips, self.tolerances, self.drifts = None, {}, []  # (with a tip tolerance: tip_tolerance.BakeTips)

    def problem_of(self, target):
        return _problem(target)

    def has_curves(self, target) -> bool:
        # Targets without an action share no curves; the others are screened for sharing as every edit is.
        return animio.action_compat.channel_container(target.owner) is not None

    def group_problem(self, group):
        if len(group) > 1:  # each shows its own motion: one set of curves cannot hold both
            return Message(Code.SHARED_CURVES, f"its curves are also played by {some_names(group[1:])}: give "
                           "each its own action first")
        return None

    def new_result(self, target):
        return BakeResult.of(target, target.rotation_mode)

    def plan(self, target, result):
        self.results[target] = result
        self.chosen.append(target)
        return target

    def batches(self, chosen) -> list:
        # Every target sampled through Blender at once (a frame set is the whole scene's), kept compact:
        # each target's local rotation and what it showed, a block of frames at a time.
        self.sampler = visual_pose.PoseSampler(chosen, self.scene)
        if self.options.tolerance_cm is not None:
            self.tips = tip_tolerance.BakeTips(chosen, self.options.tolerance_cm, self.scene)
        for target in chosen:
            budget = self.tips.budget_deg(target) if self.tips is not None else None
            self.tolerances[target] = self.options.tolerance_deg if budget is None else budget
        # (tips are held at every quarter frame at least: the keys are planned on what Blender shows there)
        self.frames, self.shown, self.visual, problems = _sample(
            self.sampler, *self.frame_range, self.options.tolerance_deg,
            1 if self.tips is None else tip_tolerance.SAMPLES_PER_FRAME)
        by_mode = {}
        for column, (target, problem) in enumerate(zip(chosen, problems)):
            if problem is not None:
                self.results[target].skip(problem)
            else:
                by_mode.setdefault(target.rotation_mode, []).append(column)
        if self.tips is not None:  # (before anything is written: every head and tail as the scene shows them)
            self.tips.sample_before(self.frames, *self.frame_range)
        # Planned a chunk of targets at a time, each chunk when its first target is written (everything is
        # checked by then: the problems above are every refusal), so that only one chunk's plan is held.
        self.chunks = [(mode, chunk) for mode, columns in by_mode.items()
                       for chunk in _column_chunks(columns, 2 * len(self.frames))]
        self.chunk_of = {chosen[column]: index for index, (_, chunk) in enumerate(self.chunks) for column in chunk}
        self.planned, self.planned_worst, self.columns = {}, {}, {}
        return [[chosen[column]] for _, chunk in self.chunks for column in chunk]

    def snapshot_keys(self, target):
        return None

    def write(self, target) -> None:
        if target not in self.planned:
            self.planned = self._planned_chunk(*self.chunks[self.chunk_of[target]])
        fit, b, job, slopes = self.planned[target]
        animio.write_rotation_channels(target, fit.mode, fit.channels(b, job.key_index, slopes), set_mode=False,
                                       remove_other_modes=False, extrapolation="CONSTANT")
        self.results[target].frames_sampled, self.results[target].keys_after = len(self.frames), len(job.key_index)

    def _planned_chunk(self, mode, columns) -> dict:
        """Keys for the targets of `columns` (all of one `mode`): per target (fit, b, job, slopes); each
        one's worst by the plan (its envelope on the samples and midpoints, the midpoints' uncertainty
        added) kept in ``planned_worst``."""
        continuous = rotmath.quaternion_continuous(self.visual[:, columns])[0]
        plan_frames, plan_visual, is_sample = keyplan.with_midpoints(self.frames, continuous)
        uncertainty = _midpoint_uncertainty(self.frames, continuous, plan_frames, is_sample)
        planned = {}
        targets = [self.chosen[c] for c in columns]
        for fit, b, job, column, envelope, slopes in _plan(mode, targets, columns, plan_frames, plan_visual,
                                                           self.options, [self.tolerances[t] for t in targets]):
            planned[job.target] = (fit, b, job, slopes)
            self.planned_worst[job.target] = keyplan.worst_point(plan_frames, envelope + uncertainty[:, b])
            self.columns[job.target] = column
        return planned

    def measured_by_itself(self, target) -> bool:
        return True

    def own_measurement(self, target) -> tuple:
        if not self.measured:  # every written target at once, through Blender
            self.measured = True
            self.planned = {}  # (every plan is written)
            if self.tips is None:  # (with a tip tolerance, bones may be planned again: see review)
                self.visual = None
            written = [each for each in self.columns if self.results[each].status is Status.DONE]
            _measure_played(self.sampler, self.frames, self.shown, written, self.columns, self.results,
                            self.planned_worst)
        result = self.results[target]
        return result.worst_deviation_deg, result.worst_frame

    def review(self, moved, attempt) -> tuple:
        """With a tip tolerance: the heads and tails measured as Blender plays the keys, and the baked bones
        above one that moved too far planned again tighter (at most ``_TIP_RETRIES`` times)."""
        if self.tips is None:
            return (), ()
        done = [target for target in self.columns if self.results[target].status is Status.DONE]
        with _constraints_muted(done, self.scene):
            self.drifts = self.tips.drift_cm()
        factors = self.tips.tightening(self.drifts)
        again = [target for target in done if (target.owner, target.bone_name) in factors]
        if not again or attempt > _TIP_RETRIES:
            return (), ()
        for target in again:
            self.tolerances[target] *= factors[(target.owner, target.bone_name)]
        by_mode = {}
        for target in again:  # (planned again on their own: a plan of others with them could change theirs)
            by_mode.setdefault(target.rotation_mode, []).append(self.columns[target])
        for mode, columns in by_mode.items():
            self.planned.update(self._planned_chunk(mode, columns))
        self.measured = False  # (what the new keys play is measured again)
        return again, ()

    def _tip_figures(self, report) -> None:
        """Each baked bone's worst tip drift in its result, the worst of any bone in the report, and the
        warnings: objects kept the angle; a tip beyond the tolerance after every retry."""
        report.warnings.extend(tip_tolerance.unmeasured_warning([], self.tips.objects))
        for target, result in self.results.items():
            if result.status is Status.DONE:
                result.worst_tip_cm, result.worst_tip_frame = self.tips.worst_of(self.drifts, target)
        report.worst_tip_cm, report.worst_tip_frame, report.worst_tip_label = self.tips.worst(self.drifts)
        if report.worst_tip_cm is not None and report.worst_tip_cm > self.options.tolerance_cm:
            report.warnings.append(Message(Code.TIPS_BEYOND, f"{report.worst_tip_label} moved "
                                           f"{report.worst_tip_cm:.3g} cm at frame {report.worst_tip_frame:g}, "
                                           f"beyond the tip tolerance, however tight its keys: bake it with a "
                                           "key on every frame (Step 1) or widen the tolerance"))

    def finish(self, report) -> None:
        # (a sharer is refused, not changed with the target)
        report.warnings = [w for w in report.warnings if w.code is not Code.SHARER_INCLUDED]
        if self.tips is not None:
            self._tip_figures(report)
        if self.options.clear_constraints:
            _clear_constraints([target for target in self.chosen if self.results[target].status is Status.DONE],
                               self.results)
            report.warnings.extend(_constraints_left_acting(self.chosen))


# Bones whose tips moved too far are planned again at most this many times.
_TIP_RETRIES = 3


@contextlib.contextmanager
def _constraints_muted(targets, scene):
    """The constraints of `targets` muted meanwhile (what their keys alone play), then as they were."""
    muted = [(constraint, constraint.mute) for target in targets for constraint in _constraints(target)]
    try:
        for constraint, _ in muted:
            constraint.mute = True
        yield
    finally:
        for constraint, mute in muted:
            constraint.mute = mute
        scene.frame_set(scene.frame_current, subframe=scene.frame_subframe)


def _clear_constraints(baked, results):
    for target in baked:
        constraints = _constraints(target)
        results[target].constraints_removed = len(constraints)
        for constraint in list(constraints):
            constraints.remove(constraint)


def _plan(mode, targets, columns, frames, visual, options, tolerances):
    """Keys for `targets` of one mode (their visual rotations (N, B, 4)), each within its tolerance (degrees):
    a list of (fit, b, job, column, the plan's deviation envelope (N,), slopes) per target."""
    reference = np.zeros(3) if mode in rotmath.EULER_ORDERS else None
    track = rotmath.continuous_track(visual, mode, reference)  # (N, B, C)
    slopes = keyplan.track_derivative(frames, track)  # (sampled unevenly where the motion turns fast)
    jobs = [_BakeJob(target, frames, tolerance) for target, tolerance in zip(targets, tolerances)]
    count = track.shape[-1]
    fit = KeyFit(jobs, mode, frames, track, slopes, slopes.copy(),
                 [np.full(len(frames), animio.INTERPOLATION_VALUES["BEZIER"], dtype=np.int32)] * len(jobs),
                 np.zeros((len(jobs), count)), [tuple(range(count))] * len(jobs))
    if options.step is None:
        fit.run(range(len(jobs)))
    else:
        key_index = keyplan.indices_of(frames, keyplan.bake_frames(frames[0], frames[-1], options.step))
        for job in jobs:
            job.key_index = key_index
    envelopes = [fit.planned_envelope(b) for b in range(len(jobs))]  # (the plan's own, when it ran)
    if any(envelope is None for envelope in envelopes):
        deviation = keyplan.deviation_envelope(frames, fit.deviation(range(len(jobs)), [j.key_index for j in jobs]))
        envelopes = [deviation[:, b] for b in range(len(jobs))]
    all_slopes = fit.all_slopes(range(len(jobs)), [job.key_index for job in jobs])
    return [(fit, b, job, column, envelopes[b], all_slopes[b]) for b, (job, column) in enumerate(zip(jobs, columns))]


def _midpoint_uncertainty(frames, continuous, plan_frames, is_sample):
    """(len(plan_frames), T): how far the motion may be from the plan's midpoints, which are
    interpolated, not sampled: the larger kink miss (``keyplan.kink_misses``) of the two samples
    around each, which bounds it (the cubic misses a midpoint by less than a sample its neighbours
    leave out); 0 at the samples."""
    misses = keyplan.kink_misses(frames, continuous)  # (N, T)
    uncertainty = np.zeros((len(is_sample),) + misses.shape[1:])
    if not is_sample.all():
        before = np.searchsorted(frames, plan_frames[~is_sample]) - 1  # the sample each midpoint follows
        uncertainty[~is_sample] = np.maximum(misses[before], misses[before + 1])
    return uncertainty


def _measure_played(sampler, frames, shown, written, columns, results, planned_worst):
    """Each written target's worst: what Blender plays with its constraints muted, against what the
    scene showed before (`shown`, both sampled through Blender at `frames`), or the plan's worst
    (`planned_worst`: its envelope, which estimates the peaks between samples from the keys) where
    that is larger."""
    muted = [(constraint, constraint.mute) for target in written for constraint in _constraints(target)]
    try:
        for constraint, _ in muted:
            constraint.mute = True
        played = sampler.rotations(frames, with_local=False)[1]
    finally:
        for constraint, mute in muted:
            constraint.mute = mute
        sampler.scene.frame_set(sampler.scene.frame_current, subframe=sampler.scene.frame_subframe)
    for chunk in _column_chunks(written, len(frames)):
        at = [columns[target] for target in chunk]
        deviation = keyplan.deviation_envelope(frames, rotmath.unit_angle_between(shown[:, at], played[:, at]))
        for w, target in enumerate(chunk):
            result = results[target]
            worst_deg, result.worst_frame = max(planned_worst[target], keyplan.worst_point(frames, deviation[:, w]))
            # (no two rotations are more than 180 degrees apart, however unsure the estimates between samples)
            result.worst_deviation_deg = min(worst_deg, 180.0)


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
