"""Re-bake rotation curves so that Blender plays a spherical path between the key poses.

The library function behind the ``rotation_doctor.rebake`` operator and the batch front end. Blender
interpolates a quaternion's four curves one by one and normalizes (NLERP in effect) and Euler curves
channel by channel, so its in-betweens neither follow the shortest arc nor move at an even speed. For
each target:

1. the pose at every originally keyed frame of the range is read (Blender's evaluation of the curves);
   those *key poses* are kept exactly;
2. in between, the orientation follows the chosen *path* through them: SLERP (shortest great arcs),
   NLERP (normalized linear blends along the same arcs, what many engines do) or SQUAD (a spherical
   spline whose angular velocity is continuous across keys), see ``rotmath.interpolate_keys``.
   Neighbours in opposite hemispheres (a sign flip) are joined the short way; identical neighbours
   give a still pose;
3. the *timing* says how far along the path each frame is: UNIFORM gives even progress between keys
   (SLERP turns at constant angular speed); ORIGINAL gives, within each interval between keys, the
   share of the interval's accumulated turn (the sum of the angles the original motion turns from
   half frame to half frame) that the original motion has made by that frame, so its ease-in and
   ease-out are kept and only the path changes (``rotmath.turn_positions``);
4. the path is written in the target's own rotation mode as one continuous track
   (``rotmath.continuous_track``, starting from the stored value at the first key): keys every `step`
   frames and at every original key, LINEAR; or, with `adaptive`, keys at the original key frames with
   Bezier handles along the path's own slopes, then more keys where Blender's evaluation of the
   written curves strays from the path by more than the tolerance, until it stays within it at every
   frame and half frame (LINEAR quaternion keys give NLERP between them, which needs a key every few
   frames to pass for SLERP; Hermite handles follow the path to fourth order and need far fewer);
5. the written curves are evaluated again at every frame and half frame (refined wherever the path,
   its track or the original turns fast) and compared with the path, and with the original motion
   there: per target, the worst angle from the path (``worst_deviation_deg``) and how far the played
   motion moved (``moved_deg``), each with the peaks between samples estimated
   (``keyplan.deviation_envelope``) and where it is. They are evaluated from the keys the writer says
   Blender now holds (``WriteResult.stored``), not read back. A target whose owner plays its curves
   through NLA strips, and every other target that plays the same curves (each a result of its own),
   is measured on what the scene plays (``played.PlayedMotion``).

A frame range limits the re-bake to the intervals between keys that overlap it (the range is widened to
the keys around it); keys outside stay exactly as they are, the boundary keys keep their value and
their outer handle. Where that splice cannot be exact (a channel not keyed at the boundary, or the path
arriving at the far boundary key in another sign or turn of the stored value) the range is widened to
the curve's start or end and a warning says so.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio, rotmath
from . import checks, conversion, keyfit, pipeline, played
from .report import DEFAULT_TOLERANCE_DEG, Code, EditReport, KeyedOutcome, Message, Status, TargetsReport, \
    at_frame_on, degrees_up, plural
from ..curvemath import keyplan
from .identifiers import DEFAULT_INTERPOLATION, DEFAULT_STEP, DEFAULT_TIMING, INTERPOLATIONS, TIMINGS

_MAX_REFINEMENT_PASSES = 12
# Targets that share mode, range and key frames are re-baked together in chunks of at most this many
# samples (all targets' together): fast (the maths is vectorised over a chunk) and bounded in memory.
_CHUNK_SAMPLES = 1 << 15
# Frames closer than this are one frame (Blender snaps frames within 0.0001 of a key onto it).
_SAME_FRAME = 1e-4
# Stored values that differ by less than this (radians or quaternion units) are one value.
_SAME_VALUE = 1e-4


@dataclass(frozen=True)
class RebakeOptions:
    """How to re-bake.

    Attributes
    ----------
    interpolation : str
        'SLERP', 'NLERP' or 'SQUAD': the path between key poses.
    timing : str
        'UNIFORM' (even progress between keys) or 'ORIGINAL' (the original motion's share of each turn).
    step : int
        Without `adaptive`: frames between keys.
    adaptive : bool
        Write only as many keys as needed to stay within `tolerance_deg` of the path.
    tolerance_deg : float
        Adaptive: the largest angle Blender's playback may differ from the path at any frame or
        half frame.
    frame_range : (float, float) or None
        The frames to re-bake, widened to the keys around them; None re-bakes each target's whole
        keyed range.
    """

    interpolation: str = DEFAULT_INTERPOLATION
    timing: str = DEFAULT_TIMING
    step: int = DEFAULT_STEP
    adaptive: bool = False
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    frame_range: Optional[tuple] = None

    def validate(self):
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"unknown interpolation {self.interpolation!r}; expected one of "
                             f"{', '.join(INTERPOLATIONS)}")
        if self.timing not in TIMINGS:
            raise ValueError(f"unknown timing {self.timing!r}; expected one of {', '.join(TIMINGS)}")
        if int(self.step) != self.step or self.step < 1:
            raise ValueError(f"the step must be a whole number of frames >= 1, got {self.step}")
        if not self.tolerance_deg > 0:
            raise ValueError(f"the tolerance must be a positive number of degrees, got {self.tolerance_deg}")
        keyplan.validate_frame_range(self.frame_range, one_frame=False)

    @property
    def description(self) -> str:
        """"SLERP, uniform timing, adaptive 0.1°" or "..., a key every 2 frames"."""
        keys = (f"adaptive {self.tolerance_deg:g}°" if self.adaptive
                else "a key every frame" if self.step == 1 else f"a key every {self.step} frames")
        return f"{self.interpolation}, {self.timing.lower()} timing, {keys}"


@dataclass
class RebakeResult(KeyedOutcome):
    """What happened to one target: a ``report.KeyedOutcome`` (its mode, which the re-bake keeps; status
    DONE, re-baked, UNCHANGED with nothing to re-bake, e.g. a single key, or SKIPPED; its
    ``worst_deviation_deg`` is the worst angle between Blender's playback of the written curves and the
    chosen path, over every frame and half frame of the range, refined where it turns fast, and every
    key; keys after: the kept keys outside the range included), and

    Attributes
    ----------
    moved_deg : float
        How far the motion it plays moved: the worst angle between what it played before the re-bake
        and what it plays after, at any time (every frame and half frame, refined where either turns
        fast, peaks between samples estimated; through ``played.PlayedMotion`` where it plays the curves
        through NLA strips or plays another target's curves).
    moved_frame : float or None
        Where that is.
    keys_written : int
        Keys written per channel in the re-baked range.
    worst_at_keys_deg : float
        Largest angle between the playback and the original key poses, at the original key frames.
    frame_range : tuple
        (first, last) frame re-baked.
    """

    done_word = "rebaked"

    _: KW_ONLY
    keys_before: int = 0
    keys_written: int = 0
    worst_at_keys_deg: float = 0.0
    frame_range: tuple = ()
    moved_deg: float = 0.0
    moved_frame: Optional[float] = None

    def moved_where(self) -> str:
        """" at frame 12 on Rig / Bone" for the motion moved, "" where nothing moved."""
        return at_frame_on(self.moved_deg, self.moved_frame, self.label)


@dataclass
class RebakeReport(TargetsReport, EditReport):
    """The outcome of one re-bake run, for the operator's message, the panel and the batch report: a
    ``report.TargetsReport`` of RebakeResult's (``rebaked``, ``unchanged``, ``skipped``)."""

    options: RebakeOptions

    nothing_done = "Nothing re-baked"
    rebaked = property(lambda self: self.done)

    @property
    def most_moved(self) -> Optional[RebakeResult]:
        """The re-baked target whose played motion moved the most, or None."""
        return max(self.done, key=lambda r: r.moved_deg, default=None)

    def done_summary(self, rebaked) -> str:
        worst, moved = self.worst, self.most_moved
        # (each set of curves is written once: a target that shares another's wrote no keys of its own)
        keys = sum(r.keys_written for r in rebaked if r.shares_with is None)
        line = (f"Re-baked {plural(len(rebaked), 'target')} ({self.options.description}), {keys} keys; "
                f"the motion moved up to {degrees_up(moved.moved_deg)}°{moved.moved_where()}; "
                f"worst {worst.worst_deviation_deg:.2g}° from the {self.options.interpolation} path{worst.where()}")
        if self.unchanged:
            line += f"; {len(self.unchanged)} unchanged"
        return line


def _same_stored_value(a, b, mode):
    """Whether two stored values of `mode` (shape (C,)) are one value, not just one rotation."""
    a, b = (animio.normalize_rotation(np.asarray(v, dtype=np.float64)[None], mode)[0] for v in (a, b))
    return bool(np.abs(a - b).max() < _SAME_VALUE)


def _channel_keyed_at(keys: animio.CurveKeys, frame) -> bool:
    return keys is None or keys.key_count == 0 or bool(np.any(np.abs(keys.frames - frame) < _SAME_FRAME))


@dataclass
class _RebakeJob:
    """One target to re-bake over [lo, hi] (the whole keyed range is [first, last])."""

    target: object
    mode: str
    keyed: np.ndarray
    lo: float
    hi: float
    first: float
    last: float
    original: Optional[object] = None  # animio.RotationKeys with types, read when splicing
    source: Optional[object] = None  # animio.RotationSource of the original curves, read once
    original_key_count: int = 0  # keyed frames before poses were added for long turns

    @property
    def key_frames(self):
        keyed = self.keyed
        return keyed[(keyed >= self.lo - _SAME_FRAME) & (keyed <= self.hi + _SAME_FRAME)]

    @property
    def group_key(self):
        return (self.mode, self.lo, self.hi, self.key_frames.tobytes())


def _stored_values(jobs, frames, normalize):
    """Stored values of the jobs' original curves at frames, shape (N, T, C), as
    ``animio.evaluate_rotation`` gives them, from the keys each job read once (``_RebakeJob.source``)."""
    return animio.RotationSourceGroup([job.source for job in jobs]).evaluate(frames, normalize=normalize)


def _original_quaternions(jobs, frames):
    """Blender's evaluation of the jobs' original rotations at frames as quaternions, shape (N, T, 4)."""
    values = _stored_values(jobs, frames, normalize=True)
    if jobs[0].mode == "QUATERNION" and np.isfinite(values).all():
        return values  # unit already (normalized as Blender does); to_quaternion would only check that
    return rotmath.to_quaternion(values, jobs[0].mode)


class _RebakePath:
    """The path of jobs that share mode, range and key frames: samples, key poses, the path (batched
    over the jobs, one column each), and slopes on demand."""

    def __init__(self, jobs, options):
        job = jobs[0]
        self.mode, self.options = job.mode, options
        self.key_frames = job.key_frames
        stored = _stored_values(jobs, self.key_frames, normalize=False)  # (K, T, C)
        self.stored_lo, self.stored_hi = stored[0], stored[-1]
        self.key_poses = rotmath.to_quaternion(
            animio.normalize_rotation(stored.reshape(-1, stored.shape[-1]), self.mode), self.mode
        ).reshape(stored.shape[:2] + (4,))
        frames = keyplan.dense_frames(self.key_frames, job.lo, job.hi,
                                      bake_step=None if options.adaptive else options.step)
        # Checked wherever the path or its track turns further than keyplan.MAX_SAMPLE_TURN_DEG
        # between two samples, more finely there (SLERP and NLERP agree at the middle of an interval).
        for refinements_left in (2, 1, 0):
            self._sample(jobs, frames)
            if not refinements_left:
                break
            least = keyplan.MAX_SAMPLE_TURN_DEG
            if self.path_sign is not None:  # the track is the path, signed: one travel for both
                travel = keyplan.channel_travel_deg(self.track, self.mode, at_least=least, unit=True)
            else:
                travel = np.maximum(keyplan.rotation_travel_deg(self.path, at_least=least),
                                    keyplan.channel_travel_deg(self.track, self.mode, at_least=least, unit=True))
            refined = keyplan.refined_frames(frames, travel)
            if len(refined) == len(frames):
                break
            frames = refined
        self.moved_frames, self.original = self._original_on(jobs, self.frames)

    def _original_on(self, jobs, frames):
        """(frames, unit quaternions (N, T, 4)) of the original motion, which how far the motion moved is
        measured from: the samples, refined where the original turns further than
        keyplan.MAX_SAMPLE_TURN_DEG between two (the path and its track are refined already)."""
        for refinements_left in (2, 1, 0):
            stored = _stored_values(jobs, frames, normalize=True)  # (N, T, C)
            if not refinements_left:
                break
            refined = keyplan.refined_frames(frames, keyplan.channel_travel_deg(
                stored, self.mode, at_least=keyplan.MAX_SAMPLE_TURN_DEG, unit=True))
            if len(refined) == len(frames):
                break
            frames = refined
        return frames, stored if self.mode == "QUATERNION" else rotmath.to_quaternion(stored, self.mode)

    def _sample(self, jobs, frames):
        """The path and its track at `frames`."""
        options = self.options
        self.frames = frames
        self.key_index = keyplan.indices_of(self.frames, self.key_frames)
        self.grid_positions = self.grid_offsets = None
        if options.timing == "UNIFORM":
            positions = rotmath.uniform_positions(self.key_frames, self.frames)
        else:
            # The original motion's share of each turn, measured now (the curves are rewritten
            # later) on every sample and, for the handles of adaptive keys, around every sample.
            # (offsets as Blender's float32 evaluation of the original takes them, also far from frame 0)
            offsets = keyplan.slope_offsets(self.frames) if options.adaptive else np.zeros((1, len(self.frames)))
            self.grid_offsets = offsets if options.adaptive else None
            grid = self.frames[None, :] + offsets
            times, where = np.unique(grid.ravel(), return_inverse=True)
            turned = rotmath.turn_positions(self.key_frames, times, _original_quaternions(jobs, times))  # (M, T)
            self.grid_positions = turned[where.reshape(-1)].reshape(grid.shape + (len(jobs),))
            positions = self.grid_positions[len(offsets) // 2]
        self.path = self._path(self.key_poses, positions)  # (N, T, 4)
        # A SLERP or NLERP path joins key poses made continuous in hemisphere by short arcs: it is
        # continuous sample to sample already, and a quaternion track of it needs only the sign
        # (per job) that brings its first sample next to the stored value it starts from.
        self.path_sign = None
        if self.mode == "QUATERNION" and options.interpolation != "SQUAD":
            self.path_sign = np.where(np.einsum("ti,ti->t", self.path[0], self.stored_lo) < 0.0, -1.0, 1.0)
            # the path itself where no job needs the other sign (a new large array costs page faults);
            # neither is written to
            self.track = self.path if (self.path_sign > 0.0).all() else self.path * self.path_sign[:, None]
        else:
            self.track = rotmath.continuous_track(self.path, self.mode, self.stored_lo)  # (N, T, C)

    def _path(self, key_poses, positions):
        return rotmath.interpolate_keys(key_poses, positions, self.options.interpolation,
                                        key_times=self.key_frames)

    def _track_around(self, around, reference, sign):
        """The track at samples `around` (5, M, ..., 4) of the path near samples whose track values
        are `reference` (M, ..., C); `sign` (...) is the path's sign in the track when it has one."""
        if sign is not None:
            return around * sign[..., None]
        return rotmath.continuous_track(around, self.mode, reference)

    def slopes_all(self, indices):
        """Left and right slopes per frame of every job's track at samples `indices`, (M, T, C) each."""
        offsets = keyplan.slope_offsets()
        if self.grid_positions is None:
            times = self.frames[indices][None, :] + offsets[:, None]  # (5, M)
            positions = rotmath.uniform_positions(self.key_frames, times.ravel())
        else:
            positions = self.grid_positions[:, indices].reshape(len(offsets) * len(indices), -1)
        around = self._path(self.key_poses, positions).reshape((len(offsets), len(indices)) + self.key_poses.shape[1:])
        return keyplan.one_sided_slopes(self._track_around(around, self.track[indices], self.path_sign),
                                        self._offsets_at(indices))

    def slopes(self, column, indices):
        """Left and right slopes per frame of job `column`'s track at samples `indices`, (M, C) each."""
        offsets = keyplan.slope_offsets()
        if self.grid_positions is None:
            times = self.frames[indices][None, :] + offsets[:, None]  # (5, M)
            positions = rotmath.uniform_positions(self.key_frames, times.ravel())
        else:
            positions = self.grid_positions[:, indices, column].ravel()
        around = self._path(self.key_poses[:, column], positions).reshape(len(offsets), len(indices), 4)
        return keyplan.one_sided_slopes(self._track_around(
            around, self.track[indices, column], None if self.path_sign is None else self.path_sign[column]),
            self._offsets_at(indices))

    def _offsets_at(self, indices):
        """The offsets the slopes at samples `indices` were sampled at, (5, M); None: the default ones."""
        return None if self.grid_offsets is None else self.grid_offsets[:, indices]


def _linear_channels(frames, values):
    """LINEAR keys of one target, one animio.CurveKeys per channel, with auto-clamped handles at the
    keys (unused by LINEAR keys; a spliced boundary key takes its outer handle from the original).

    frames (K,) and values (K, C)."""
    block = _linear_block(frames[None], values[None], handles_at_keys=True)
    return [block.channel(0, channel) for channel in range(values.shape[1])]


def _linear_block(frames, values, handles_at_keys=False):
    """LINEAR keys of many targets as one animio.KeyBlock of shape (T, C, K, 2), from frames (T, K)
    and values (T, K, C). Handles are left to Blender (auto-clamped, computed by ``FCurve.update()``
    from the keys alone; LINEAR keys never use them), or with `handles_at_keys` given at the keys,
    auto-clamped, for a splice that replaces some of them."""
    co = np.empty((values.shape[0], values.shape[2], values.shape[1], 2), dtype=np.float32)
    co[..., 0] = frames[:, None]
    co[..., 1] = values.transpose(0, 2, 1)
    linear = np.full(values.shape[1], animio.INTERPOLATION_VALUES["LINEAR"], dtype=np.int32)
    if not handles_at_keys:
        return animio.KeyBlock(co, interpolation=linear)
    auto = np.full(values.shape[1], animio.HANDLE_TYPE_VALUES["AUTO_CLAMPED"], dtype=np.int32)
    return animio.KeyBlock(co, co, co, linear, auto, auto)


def _prepare(target, options, warnings, source=None) -> tuple:
    """(job, None) for a target to re-bake, or (None, result) for one left unchanged.

    Where an Euler or axis-angle original spins whole extra turns between two keys, a path between
    those two poses alone would take the short way (a spin of 360 degrees would stand still), so the
    original's own poses are added as key poses there, at most a quarter turn apart.
    """
    job, unchanged = _prepare_range(target, options, warnings, source)
    if job is None:
        return job, unchanged
    job.original_key_count = len(job.keyed)
    if job.mode == "QUATERNION":
        return job, None  # quaternion keys cannot mean an extra turn: a long way there is a sign flip
    key_frames = job.key_frames
    frames = keyplan.dense_frames(key_frames, job.lo, job.hi)
    extra = keyplan.split_long_turns(keyplan.indices_of(frames, key_frames), _original_quaternions([job], frames)[:, 0],
                                     beyond_the_short_way=True)
    if len(extra):
        job.keyed = np.union1d(job.keyed, frames[extra])
        warnings.append(Message.about(target, Code.TURNS_KEPT, f"{target.label}: spins more than half a turn further than the "
                                f"short way between some keys; {len(extra)} of its own poses were kept as key "
                                "poses so that it still does"))
    return job, None


def _prepare_range(target, options, warnings, source=None) -> tuple:
    """The job over the keys the frame range reaches, or (None, result) for a target left unchanged.

    `source` is the target's RotationSource when it was read already."""
    mode = target.rotation_mode
    if source is None or source.mode != mode or not source.attached:
        source = animio.RotationSource(target, mode)
    keyed = source.keyed_frames
    if len(keyed) < 2:
        return None, RebakeResult.of(target, mode, status=Status.UNCHANGED,
                                  reason="a single key: there is nothing in between to re-bake",
                                  keys_before=len(keyed), keys_after=len(keyed))
    first, last = float(keyed[0]), float(keyed[-1])
    job = _RebakeJob(target, mode, keyed, first, last, first, last, source=source)
    if options.frame_range is None:
        return job, None
    start, end = (float(frame) for frame in options.frame_range)
    if end <= first or start >= last:
        return None, RebakeResult.of(
            target, mode, status=Status.UNCHANGED,
            reason=f"no keyed interval in frames {start:g} to {end:g} (keys from {first:g} to {last:g})",
            keys_before=len(keyed), keys_after=len(keyed))
    job.lo = float(keyed[keyed <= start + _SAME_FRAME].max()) if start > first else first
    job.hi = float(keyed[keyed >= end - _SAME_FRAME].min()) if end < last else last
    job.original = animio.read_rotation_keys(target, mode, with_types=True)
    for side in ("lo", "hi"):
        boundary, edge = getattr(job, side), (first if side == "lo" else last)
        if boundary != edge and not all(_channel_keyed_at(c, boundary) for c in job.original.channels):
            warnings.append(Message.about(target, Code.WIDENED, f"{target.label}: its channels are not all keyed at frame "
                                    f"{boundary:g}; re-baked to frame {edge:g} instead"))
            setattr(job, side, edge)
    return job, None


def _rebake_group(jobs, options, warnings) -> list:
    """Re-bake jobs that share mode, range and key frames; one RebakeResult per job, in order."""
    plan = _RebakePath(jobs, options)
    misfits = _far_boundary_misfits(jobs, plan)
    if misfits:
        return _rebake_misfits_apart(jobs, misfits, options, warnings)
    return _RebakeGroup(jobs, options, plan).run()


def _far_boundary_misfits(jobs, plan) -> list:
    """The columns whose spliced range would not arrive at its far boundary on the stored value the
    kept keys continue from (the path reaches it in another turn or sign)."""
    return [column for column, job in enumerate(jobs)
            if job.hi != job.last and not _same_stored_value(plan.track[-1, column], plan.stored_hi[column],
                                                              job.mode)]


def _rebake_misfits_apart(jobs, misfits, options, warnings) -> list:
    """Each misfit re-baked on its own to its curve's end, the other jobs together again; in order."""
    results = {}
    for column in misfits:
        job = jobs[column]
        warnings.append(Message.about(job.target, Code.WIDENED, f"{job.target.label}: the new path reaches frame {job.hi:g} in "
                                f"another turn or sign than the keys after it; re-baked to frame {job.last:g} "
                                "instead"))
        job.hi = job.last
        results[column] = _rebake_group([job], options, warnings)[0]
    rest = [column for column in range(len(jobs)) if column not in results]
    if rest:
        for column, result in zip(rest, _rebake_group([jobs[c] for c in rest], options, warnings)):
            results[column] = result
    return [results[column] for column in range(len(jobs))]


class _RebakeGroup:
    """The re-bake of jobs that share mode, range and key frames, one column each: the values of
    their path at the plan's samples, the samples each job keys, the keys Blender holds after each
    write, and the deviation of Blender's playback of them from the path.

    ``run`` writes every job's first keys, checks them, and with `adaptive` adds keys where the
    playback strays from the path until it stays within the tolerance.
    """

    def __init__(self, jobs, options, plan):
        self.jobs, self.options, self.plan = jobs, options, plan
        self.frames = plan.frames
        self.spliced = [job.lo != job.first or job.hi != job.last for job in jobs]
        self.values = self._values_to_write()  # (N, T, C)
        self.stored = [()] * len(jobs)  # per column, the keys of its last write as Blender holds them
        self.key_indices = [self._first_keys()] * len(jobs)  # per column, the samples it keys
        self.deviation_by_column = [None] * len(jobs)  # per column, the playback's angle from the path (N,)
        self.played_by_column = [None] * len(jobs)  # per column, the playback of its last keys (N, 4)

    def _values_to_write(self):
        """The track at every sample, with a spliced job's boundary keys on their stored values (exact:
        the kept curve before lo arrives at it, the one after hi leaves from it)."""
        plan = self.plan
        values = plan.track.copy() if any(self.spliced) else plan.track
        for column, job in enumerate(self.jobs):
            if job.lo != job.first:
                values[0, column] = plan.stored_lo[column]
            if job.hi != job.last:
                values[-1, column] = plan.stored_hi[column]
        return values

    def _first_keys(self):
        """The samples of the first write: the key frames (adaptive) or those and every `step` frames."""
        plan, options = self.plan, self.options
        if options.adaptive:
            return plan.key_index
        job = self.jobs[0]
        return np.union1d(keyplan.indices_of(self.frames, keyplan.bake_frames(
            job.lo, job.hi, options.step, plan.key_frames)), plan.key_index)

    def run(self) -> list:
        for job in self.jobs:
            job.source.detach()  # the original curves are rewritten from here on
        every = range(len(self.jobs))
        first_keys = self.key_indices[0]
        self._write(every, self.plan.slopes_all(first_keys) if self.options.adaptive else None)  # all slopes at once
        self._check(every)  # one pass for all
        if self.options.adaptive:
            self._refine()
        # How far the motion moved: the original against the playback of the last keys, all at once
        # (on the samples, as played already, unless the original turns fast between two of them).
        frames = self.plan.moved_frames
        played = (np.stack(self.played_by_column, axis=1) if frames is self.frames
                  else self._played(every, frames))
        moved = keyplan.with_half_turns(keyplan.deviation_envelope(
            frames, rotmath.unit_angle_between(self.plan.original, played)), self.plan.original, played)
        return [self._result(column, *keyplan.worst_point(frames, moved[:, column])) for column in every]

    def _write(self, columns, first_slopes=None):
        """Write key_indices[column] of each of `columns`: a spliced job on its own, the others in one
        block per key count (the writer's numpy work is then done once for many curves).
        `first_slopes`: the slopes of every job at the first keys, (K, T, C) each, when those are the keys."""
        blocks = {}
        for column in columns:
            if self.spliced[column]:
                self._write_spliced(column)
            else:
                blocks.setdefault(len(self.key_indices[column]), []).append(column)
        for block_columns in blocks.values():
            self._write_block(block_columns, first_slopes)

    def _write_block(self, columns, first_slopes):
        """Write the keys of unspliced `columns` that key the same number of samples, as one block."""
        plan, frames = self.plan, self.frames
        indices = np.stack([self.key_indices[column] for column in columns])  # (M, K)
        block_values = self.values[indices, np.array(columns)[:, None]]  # (M, K, C)
        if self.options.adaptive:
            if first_slopes is not None:
                left_slope, right_slope = (slope.transpose(1, 0, 2)[columns] for slope in first_slopes)
            else:
                left_slope, right_slope = (np.stack(side) for side in zip(
                    *(plan.slopes(column, self.key_indices[column]) for column in columns)))
            bezier = np.full(indices.shape[1], animio.INTERPOLATION_VALUES["BEZIER"], dtype=np.int32)
            block = conversion.bezier_block(frames[indices], block_values, left_slope, right_slope, bezier)
        else:
            block = _linear_block(frames[indices], block_values)
        results = animio.write_rotation_block([self.jobs[column].target for column in columns], plan.mode,
                                              block, set_mode=False, remove_other_modes=False)
        for column, result in zip(columns, results):
            self.stored[column] = result.stored

    def _write_spliced(self, column):
        """Write the keys of a spliced job between lo and hi, joined to its original keys outside."""
        job, indices, frames = self.jobs[column], self.key_indices[column], self.frames
        if self.options.adaptive:
            bezier = np.full(len(indices), animio.INTERPOLATION_VALUES["BEZIER"], dtype=np.int32)
            left_slope, right_slope = self.plan.slopes(column, indices)
            ours = conversion.bezier_channels(frames[indices], self.values[indices, column], left_slope,
                                              right_slope, bezier)
        else:
            ours = _linear_channels(frames[indices], self.values[indices, column])
        channels = keyfit.spliced_channels(ours, job.original, job.lo, job.hi, job.lo != job.first,
                                      job.hi != job.last)
        self.stored[column] = animio.write_rotation_channels(job.target, job.mode, channels, set_mode=False,
                                                             remove_other_modes=False).stored

    def _played(self, columns, frames=None):
        """What Blender now plays for `columns` at every sample (or at `frames`), as quaternions (N, M, 4):
        the keys the writer says Blender holds, evaluated without reading them back."""
        jobs = self.jobs
        sources = [animio.RotationSource(jobs[c].target, jobs[c].mode, known_keys=self.stored[c]) for c in columns]
        values = animio.RotationSourceGroup(sources).evaluate(self.frames if frames is None else frames)
        for source in sources:
            source.detach()
        mode = jobs[0].mode
        return values if mode == "QUATERNION" else rotmath.to_quaternion(values, mode)

    def _rewrite_and_check(self, columns):
        """Write the key_indices of `columns`, then check Blender's playback of them in one pass."""
        self._write(columns)
        self._check(columns)

    def _check(self, columns):
        """Blender's playback of the last keys of `columns` at every sample, and its angle from the path."""
        played = self._played(columns)
        path = self.plan.path if len(columns) == len(self.jobs) else self.plan.path[:, columns]
        checked = rotmath.unit_angle_between(path, played)
        for at, column in enumerate(columns):
            self.deviation_by_column[column] = checked[:, at]
            self.played_by_column[column] = played[:, at]

    def _envelope(self, column):
        """The deviation of `column` with the peaks between samples estimated."""
        return keyplan.deviation_envelope(self.frames, self.deviation_by_column[column])

    def _out_of_tolerance(self, column):
        """The samples refinement would add to `column`'s keys (none when it is within the tolerance)."""
        return keyplan.refinement(self.key_indices[column], self._envelope(column), self.options.tolerance_deg)

    def _refine(self):
        """Every target refines on its own (up to _MAX_REFINEMENT_PASSES passes, each adding the worst
        sample of every interval out of tolerance); the targets of one pass are checked together."""
        pending = list(range(len(self.jobs)))
        for _ in range(_MAX_REFINEMENT_PASSES):
            still = []
            for column in pending:
                extra = self._out_of_tolerance(column)
                if len(extra):
                    self.key_indices[column] = np.union1d(self.key_indices[column], extra)
                    still.append(column)
            pending = still
            if not pending:
                break
            self._rewrite_and_check(pending)
        self._key_every_sample_still_out(pending)

    def _key_every_sample_still_out(self, columns):
        """For `columns` (refined in every pass and maybe still out), a key on every sample of each
        interval still out of tolerance: exact there."""
        stubborn_columns = []
        for column in columns:
            key_index = self.key_indices[column]
            stubborn = self._out_of_tolerance(column)
            if len(stubborn):
                interval = np.searchsorted(self.frames[key_index], self.frames, side="right") - 1
                bad = np.unique(interval[stubborn])
                self.key_indices[column] = np.union1d(key_index, np.flatnonzero(np.isin(interval, bad)))
                stubborn_columns.append(column)
        if stubborn_columns:
            self._rewrite_and_check(stubborn_columns)

    def _result(self, column, moved_deg, moved_frame) -> RebakeResult:
        job, key_index = self.jobs[column], self.key_indices[column]
        worst, worst_frame = keyplan.worst_point(self.frames, self._envelope(column))
        kept = 0
        if job.original is not None and self.spliced[column]:
            kept = int(np.count_nonzero((job.keyed < job.lo - _SAME_FRAME) | (job.keyed > job.hi + _SAME_FRAME)))
        return RebakeResult.of(
            job.target, job.mode, keys_before=job.original_key_count, keys_written=len(key_index),
            keys_after=kept + len(key_index), worst_deviation_deg=worst, worst_frame=worst_frame,
            moved_deg=moved_deg, moved_frame=moved_frame,
            worst_at_keys_deg=float(self.deviation_by_column[column][self.plan.key_index].max()),
            frame_range=(job.lo, job.hi))


class _Rebake(pipeline.Edit):
    """The re-bake as the edit pipeline runs it: a plan (``_RebakeJob``) per target, written in batches of the
    targets that share mode, range and key frames (one path's maths for all); a target that plays its own
    curves is measured from the keys written (``_RebakeGroup``), the others by the pipeline."""

    shared_fields = None  # (a sharer of a target left unchanged is left unchanged alike, with its counts)
    chunked = True

    def __init__(self, options, report):
        self.options, self.report = options, report
        # each target's curves, read for the checks (the first chunk's kept for the re-bake and a snapshot)
        self.sources = pipeline.SourcesRead(with_types=True)
        self.results = {}  # each job's target's result, filled in when its batch is written
        self.outside = []  # per chunk, what its curves play outside their keys

    def problem_of(self, target):
        return checks.edit_problem(target, keys=self.sources.read(target).keys)

    def new_result(self, target):
        return RebakeResult.of(target, target.rotation_mode)

    def plan(self, target, result):
        job, unchanged = _prepare(target, self.options, self.report.warnings, self.sources.take(target))
        if job is None:
            pipeline.fill_in(result, unchanged)
            return None
        self.results[target] = result
        return job

    def snapshot_keys(self, job):
        return job.source.keys if job.source.mode == job.mode else None

    def batches(self, jobs) -> list:
        # (everything is planned and measured: what the keys play outside them is sampled before any write)
        self.outside.append(played.OutsideTheKeys([(job.target, job.source, job.first, job.last) for job in jobs]))
        groups = {}
        for job in jobs:
            groups.setdefault(job.group_key, []).append(job)
        chunks = []  # (of at most _CHUNK_SAMPLES samples)
        for group in groups.values():
            job = group[0]
            samples = len(keyplan.dense_frames(job.key_frames, job.lo, job.hi,
                                               bake_step=None if self.options.adaptive else self.options.step))
            size = max(1, _CHUNK_SAMPLES // max(samples, 1))
            chunks += [group[start:start + size] for start in range(0, len(group), size)]
        return chunks

    def write_batch(self, jobs) -> None:
        for job, result in zip(jobs, _rebake_group(jobs, self.options, self.report.warnings)):
            pipeline.fill_in(self.results[job.target], result)

    def measured_by_itself(self, job) -> bool:
        return not animio.plays_through_nla(job.target.owner)

    def own_measurement(self, job) -> tuple:
        result = self.results[job.target]
        return result.moved_deg, result.moved_frame

    def take_measurement(self, result, degrees, frame) -> None:
        result.moved_deg, result.moved_frame = degrees, frame

    def finish(self, report) -> None:
        for outside in self.outside:
            report.warnings.extend(outside.changes())


@pipeline.edit_function
def rebake_targets(targets: Iterable, options: RebakeOptions,
                   progress: Optional[Callable[[int, int], None]] = None) -> RebakeReport:
    """Re-bake the rotation animation of many targets; the shared function of operator and batch.

    Every target is checked before the first one is written; targets that cannot be re-baked are
    skipped with their reason. Targets whose curves are the same curves (an action shared without
    slots, or other objects and bones that play the same action and slot in the same mode) are
    re-baked once, and each has its own result (``shares_with`` names the one whose curves it plays).
    What every target plays is sampled before the first write and compared afterwards
    (``played.PlayedMotion``): each result's ``moved_deg``. `targets` are animio.RotationTarget's;
    `progress(done, total)`, when given, hears how far it got. Returns a RebakeReport; raises
    ValueError for bad options, before anything is written.
    """
    options.validate()
    report = RebakeReport(options)
    return pipeline.run(_Rebake(options, report), targets, report, progress)
