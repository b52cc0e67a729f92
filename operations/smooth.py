"""Smooth Rotations: zero-phase low-pass filtering of the rotation itself, within a cap, around pins.

The library function behind ``rotation_doctor.smooth``, Clean Up's smooth step and ``smooth FILE``.
For each target:

1. the rotation Blender evaluates from its curves is read on every frame of its keyed range (or of the
   keys around the frame range asked for), and at its first and last keys;
2. it is smoothed as a rotation (``curvemath.smoothing.smooth_rotations``): the sign-continuous
   quaternion track filtered forwards and backwards by a Butterworth low-pass of the order and cutoff
   asked for, at the scene's frame rate, and normalized; so Euler gimbal lock and quaternion sign
   flips do not bend it;
3. wherever it would move further than the cap from the original, it is pulled back toward it with a
   smooth weight; pinned frames (frames given, the selected keys with ``keep_selected``, the ends of a
   frame range inside the keys) keep their stored values exactly and the motion is blended into them
   flat (no kink);
4. it is written in the target's own mode, one key a frame (BEZIER, auto-clamped), each value the one
   of that rotation nearest the original's stored value on that frame: Euler angles keep the
   original's turns and branch, quaternions its signs, axis-angle its axis and turns (no new sign flip,
   wrap or lost turn). With ``keys='SIMPLIFY'`` Simplify then removes the keys it can within its
   tolerance (the pins kept), and the smoothing's cap is the cap less that tolerance.

It runs on the edit pipeline (``pipeline.py``): everything is checked before the first write
(``checks.screen``); what every target plays is sampled then (quarter frames, refined where it turns
fast) and compared afterwards: the report's worst. A target that plays its own curves is measured from the
keys its write says they hold (``played.direct_motion``, nothing read back; Euler curves rewritten on their
frames only in the segments whose control points do not bound the change, ``compare_bounded``), one played through NLA
strips, and every other target that plays the same curves, by ``played.PlayedMotion``. Where a target's
motion between frames strays past the cap (the same measurement, peaks between samples included), it is
smoothed again within a tighter cap; one that still does is put back as it was and skipped, with the reason.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass, replace
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan, smoothing
from . import keyfit, pipeline, played, simplify, takes, tip_tolerance
from .identifiers import (DEFAULT_SMOOTH_CAP_DEG, DEFAULT_SMOOTH_CUTOFF_HZ, DEFAULT_SMOOTH_KEYS,
                          DEFAULT_SMOOTH_ORDER, SMOOTH_KEYS)
from .report import (DEFAULT_TOLERANCE_DEG, Code, EditReport, KeyedOutcome, Message, Status, TargetsReport,
                     degrees_up, plural)

#: The samples per frame the measurement takes before refinement (quarter frames, as Simplify's: every frame
#: is keyed, and the curves between the keys of jittery motion wiggle between half frames; the envelope
#: estimates the peaks between the samples).
MEASURED_SAMPLES_PER_FRAME = 8
#: Passes with a tighter cap for a target whose in-betweens stray past the cap.
MAX_CAP_PASSES = 5
# The smoothing aims this far inside the cap: Blender's curves between the keys stray a little.
_CAP_MARGIN = 0.9
_SAME_FRAME = 1e-4


@dataclass(frozen=True)
class SmoothOptions:
    """How to smooth.

    Attributes
    ----------
    cutoff_hz : float
        The low-pass filter's cutoff (-6 dB after both passes), below half the frame rate.
    order : int
        The Butterworth filter's order (per pass).
    cap_deg : float
        No pose moves further than this from the original, at any time.
    pinned : tuple of float
        Frames that keep their pose on every target.
    keep_selected : bool
        Also pin each target's selected keys (any rotation channel).
    frame_range : (float, float) or None
        The frames to smooth, widened to the keys around them; None: each target's keyed range.
    keys : str
        'EVERY_FRAME' (a key on every frame, what the filter produced) or 'SIMPLIFY' (then Simplify
        within `tolerance_deg`).
    tolerance_deg : float
        SIMPLIFY: Simplify's tolerance, taken from the cap (it must be smaller).
    frame_rate : float or None
        Frames per second; None: the scene's.
    all_takes : bool
        Also every other take of the targets (their NLA strips' actions, unused actions made for them), each
        in a pass of its own (``takes.over_takes``); off, the report says how many were left alone.
    cap_cm : float or None
        The cap at bone tips instead (``tip_tolerance``): no bone's head or tail moves further than this many
        centimetres in the scene from the original, through its chain, at any time; objects, and bones the
        chain cannot pose as Blender does, keep ``cap_deg``. None: degrees.
    """

    cutoff_hz: float = DEFAULT_SMOOTH_CUTOFF_HZ
    order: int = DEFAULT_SMOOTH_ORDER
    cap_deg: float = DEFAULT_SMOOTH_CAP_DEG
    pinned: tuple = ()
    keep_selected: bool = False
    frame_range: Optional[tuple] = None
    keys: str = DEFAULT_SMOOTH_KEYS
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    frame_rate: Optional[float] = None
    all_takes: bool = False
    cap_cm: Optional[float] = None

    def validate(self, frame_rate=None):
        """Raise ValueError for options that cannot work (at `frame_rate`, when known)."""
        if self.keys not in SMOOTH_KEYS:
            raise ValueError(f"unknown keys {self.keys!r}; expected one of {', '.join(SMOOTH_KEYS)}")
        if not (np.isfinite(self.cap_deg) and self.cap_deg > 0):
            raise ValueError(f"the cap must be a positive number of degrees, got {self.cap_deg}")
        if self.keys == "SIMPLIFY" and not (0 < self.tolerance_deg < self.cap_deg):
            raise ValueError(f"Simplify's tolerance ({self.tolerance_deg:g}°) must be positive and smaller than "
                             f"the cap ({self.cap_deg:g}°), which it is part of")
        if self.cap_cm is not None and not (np.isfinite(self.cap_cm) and self.cap_cm > 0):
            raise ValueError(f"the cap at the tips must be a positive number of centimetres, got {self.cap_cm}")
        if self.cap_cm is not None and self.keys == "SIMPLIFY":
            raise ValueError("a cap at the tips is not measured with Simplify's step yet: smooth, then simplify "
                             "with a tolerance at the tips (simplify --tolerance-cm)")
        if not np.all(np.isfinite(np.asarray(self.pinned, dtype=np.float64))):
            raise ValueError("pinned frames must be finite numbers")
        keyplan.validate_frame_range(self.frame_range, one_frame=False)
        smoothing.butterworth_sos(self.order, self.cutoff_hz, frame_rate or self.frame_rate or 1e9)

    @property
    def description(self) -> str:
        """"6 Hz, order 2, cap 2°" (", simplified within 0.1°")."""
        cap = f"{self.cap_deg:g}°" if self.cap_cm is None else f"{self.cap_cm:g} cm at the tips"
        line = f"{self.cutoff_hz:g} Hz, order {self.order}, cap {cap}"
        return line + (f", simplified within {self.tolerance_deg:g}°" if self.keys == "SIMPLIFY" else "")


@dataclass
class SmoothResult(KeyedOutcome):
    """What Smooth did to one target: a ``report.KeyedOutcome`` (status DONE, smoothed, UNCHANGED, or
    SKIPPED; the worst angle between what it played before and after at any time, never above the
    cap), and

    Attributes
    ----------
    pinned_keys : int
        Frames kept exactly.
    jitter_before_deg, jitter_after_deg : float
        The angular acceleration's RMS over the smoothed frames (degrees per frame squared), before and
        after (at the keys written).
    frame_range : tuple
        (first, last) frame smoothed.
    worst_tip_cm, worst_tip_frame : float or None
        With a cap at the tips, a bone's: how far its head or tail moved (cm), at any time, and where; None
        where not measured.
    """

    done_word = "smoothed"

    _: KW_ONLY
    keys_before: int = 0
    pinned_keys: int = 0
    jitter_before_deg: float = 0.0
    jitter_after_deg: float = 0.0
    frame_range: tuple = ()
    worst_tip_cm: Optional[float] = None
    worst_tip_frame: Optional[float] = None


@dataclass
class SmoothReport(TargetsReport, EditReport):
    """The outcome of one smooth run: a ``report.TargetsReport`` of SmoothResult's; with a cap at the tips, the
    worst any bone's head or tail moved (cm), where and on which bone."""

    options: SmoothOptions
    worst_tip_cm: Optional[float] = None
    worst_tip_frame: Optional[float] = None
    worst_tip_label: Optional[str] = None

    nothing_done = "Nothing smoothed"
    smoothed = property(lambda self: self.done)

    def done_summary(self, smoothed) -> str:
        worst = self.worst
        before = max(r.jitter_before_deg for r in smoothed)
        after = max(r.jitter_after_deg for r in smoothed)
        keys = sum(r.keys_after for r in smoothed if r.shares_with is None)
        line = (f"Smoothed {plural(len(smoothed), 'target')} ({self.options.description}), {keys} keys; "
                f"angular acceleration RMS up to {before:.3g} now {after:.3g}°/frame²; "
                f"the motion moved up to {degrees_up(worst.worst_deviation_deg)}°{worst.where()}")
        if self.worst_tip_cm is not None:
            line += tip_tolerance.tips_summary(self.worst_tip_cm, self.worst_tip_frame, self.worst_tip_label,
                                               self.options.cap_cm, "cap")
        if self.unchanged:
            line += f"; {len(self.unchanged)} unchanged"
        return line


@dataclass
class _Job:
    """One target to smooth: its frames on [lo, hi], the pins among them, the original there."""

    target: object
    source: object
    result: SmoothResult
    frames: np.ndarray
    pinned: np.ndarray
    stored: np.ndarray  # (T, C) the original's stored values
    original: np.ndarray  # (T, 4) unit quaternions
    splice: tuple  # (splice_lo, splice_hi): keys kept outside the range
    cap_deg: float = 0.0
    ends: Optional[np.ndarray] = None  # (4, C) stored values at the first frame, just after, just before the last, it
    values: Optional[np.ndarray] = None
    smoothed: Optional[np.ndarray] = None
    motion: object = None  # ``played.direct_motion`` of its curves: the original on the measurement's grid
    written: tuple = ()  # the keys its curves hold since its last write (``WriteResult.stored``); (): read them
    measured: Optional[tuple] = None  # (envelope per sample, frames) of its curves now against the original

    @property
    def mode(self):
        return self.source.mode


def _pinned_frames(source, options) -> np.ndarray:
    """The frames to keep: the options' and, with keep_selected, those of selected keys."""
    pinned = [np.asarray(options.pinned, dtype=np.float64).reshape(-1)]
    if options.keep_selected:
        pinned += [channel.frames[channel.selected] for channel in source.keys.channels
                   if channel is not None and channel.key_count and channel.selected is not None]
    return np.unique(np.concatenate(pinned))


def _smoothed_range(keyed, keys, frame_range, label, warnings):
    """(lo, hi, splice_lo, splice_hi): the keys around `frame_range` (or all), widened to the keyed
    range where a channel has no key to splice at (a warning says so)."""
    first, last = float(keyed[0]), float(keyed[-1])
    if frame_range is None:
        return first, last, False, False
    lo = float(keyed[keyed <= frame_range[0] + _SAME_FRAME][-1]) if keyed[0] <= frame_range[0] else first
    hi = float(keyed[keyed >= frame_range[1] - _SAME_FRAME][0]) if keyed[-1] >= frame_range[1] else last
    keyed_at = [all(channel is None or channel.key_count == 0 or np.any(np.abs(channel.frames - frame) < _SAME_FRAME)
                    for channel in keys.channels) for frame in (lo, hi)]
    if not all(keyed_at):
        warnings.append(Message(Code.WIDENED, f"{label}: not every rotation channel is keyed at the range's ends: "
                                f"smoothed from its first key to its last", label))
        return first, last, False, False
    return lo, hi, lo > first, hi < last


def _prepare(target, source, result, options, rate, warnings):
    """The job of a target to smooth, or None for one left as it is (`result` says why)."""
    keyed = source.keyed_frames
    result.keys_before = result.keys_after = len(keyed)
    if len(keyed) < 2:
        result.leave_unchanged("a single key: nothing to smooth")
        return None
    lo, hi, splice_lo, splice_hi = _smoothed_range(keyed, source.keys, options.frame_range, target.label, warnings)
    pins = _pinned_frames(source, options)
    pins = pins[(pins >= lo) & (pins <= hi)]
    frames = np.unique(np.concatenate([np.arange(np.ceil(lo), np.floor(hi) + 1.0), [lo, hi], pins]))
    pad = smoothing.pad_length(smoothing.butterworth_sos(options.order, options.cutoff_hz, rate))
    if len(frames) <= pad:
        result.skip(Message(Code.OTHER, f"{len(frames)} frames are too few to smooth at order "
                            f"{options.order}: it needs more than {pad}; lower the order or smooth a longer range",
                            target.label))
        return None
    pinned = np.isin(frames, pins)
    pinned[0] |= splice_lo
    pinned[-1] |= splice_hi
    stored = _stored_at(source, frames)
    original = rotmath.to_quaternion(animio.normalize_rotation(stored, source.mode), source.mode)
    result.pinned_keys, result.frame_range = int(pinned.sum()), (lo, hi)
    # (the curves just inside the ends, for the end keys' slopes: evaluated while the source's evaluator is built)
    ends = source.evaluate(np.array([lo, lo + _END_STEP, hi - _END_STEP, hi]), normalize=False)
    return _Job(target, source, result, frames, pinned, stored, original, (splice_lo, splice_hi), ends=ends)


def _stored_at(source, frames) -> np.ndarray:
    """The source's stored values at `frames` (T, C): its keys' own where every curve it plays is keyed on
    exactly those frames (motion capture, baked takes: nothing to evaluate), else its curves evaluated."""
    channels = source.keys.channels
    if source.whole_curve_fallback.any() or not all(
            channels[i].key_count == len(frames) and np.array_equal(channels[i].frames, frames)
            for i in source.animating):
        return source.evaluate(frames, normalize=False)
    stored = np.repeat(np.asarray(source.current, dtype=np.float64)[None], len(frames), axis=0)
    for i in source.animating:
        stored[:, i] = channels[i].values
    return stored


def _values_in_mode(mode, q, stored, pinned) -> np.ndarray:
    """Smoothed quaternions (T, M, 4) of M tracks in one mode as stored values (T, M, C): quaternions in
    the original's sign frame by frame; Euler angles and axis-angle each moved as little as it can from
    the original's own stored value on its frame (``smoothing.values_near``: its branch through gimbal
    lock, its wraps and turns kept, none added); the pinned frames (T, M) exactly as stored."""
    values = q.copy() if mode == "QUATERNION" else smoothing.values_near(q, stored, mode)
    values[pinned] = stored[pinned]
    return values


def _smooth_jobs(jobs, options, rate):
    """Smooth the jobs (those keyed on the same frames at once) within each one's cap."""
    for batch in _grouped(jobs, lambda job: job.frames.tobytes()):
        q = np.stack([job.original for job in batch], axis=1)  # (T, M, 4)
        pinned = np.stack([job.pinned for job in batch], axis=1)
        caps = np.stack([np.broadcast_to(job.cap_deg, job.frames.shape) for job in batch], axis=1)  # (T, M)
        smoothed = smoothing.smooth_rotations(q, rate, options.cutoff_hz, options.order, caps, pinned,
                                              batch[0].frames)
        for column, job in enumerate(batch):
            job.smoothed = smoothed[:, column]
        for mode in {job.mode for job in batch}:
            columns = [column for column, job in enumerate(batch) if job.mode == mode]
            values = _values_in_mode(mode, smoothed[:, columns], np.stack([batch[c].stored for c in columns], axis=1),
                                     pinned[:, columns])
            for at, column in enumerate(columns):
                batch[column].values = values[:, at]


def _channels(job):
    """The job's keys per channel: one a frame, BEZIER with auto-clamped handles (but at the curve's ends:
    :func:`_ends_as_the_original`), the pins selected; joined to the original keys outside a frame range."""
    count = len(job.frames)
    bezier = np.full(count, animio.INTERPOLATION_VALUES["BEZIER"], dtype=np.int32)
    auto = np.full(count, animio.HANDLE_TYPE_VALUES["AUTO_CLAMPED"], dtype=np.int32)
    ours = []
    for channel in range(job.values.shape[1]):
        co = np.column_stack([job.frames, job.values[:, channel]])
        ours.append(animio.CurveKeys(co, co.copy(), co.copy(), bezier, handle_left_type=auto,
                                     handle_right_type=auto, easing=np.zeros(count, dtype=np.int32),
                                     selected=job.pinned.copy()))
    lo, hi = job.result.frame_range
    spliced = keyfit.spliced_channels(ours, job.source.keys, lo, hi, *job.splice)
    slopes = _end_slopes(job)
    return [keys if keys is None else _ends_as_the_original(keys, slopes[:, channel],
                                                            keys.frames[0] == job.frames[0],
                                                            keys.frames[-1] == job.frames[-1])
            for channel, keys in enumerate(spliced)]


_FREE = animio.HANDLE_TYPE_VALUES["FREE"]
_END_STEP = 1.0 / 64  # the original's slope at its ends, over this much of a frame


def _end_slopes(job) -> np.ndarray:
    """Per channel, the slope (value per frame) of the original's curves just inside the first and the last
    smoothed frame, shape (2, C), signed as the smoothed values are (a quaternion may be the other sign)."""
    raw = job.ends
    slopes = np.stack([raw[1] - raw[0], raw[3] - raw[2]]) / _END_STEP
    if job.mode == "QUATERNION":
        slopes *= np.sign(np.sum(raw[[0, 3]] * job.values[[0, -1]], axis=-1, keepdims=True) + 1e-300)
    return slopes


def _ends_as_the_original(keys, slopes, first: bool, last: bool):
    """`keys` whose first and last key (where they are the smoothed ones, `first`, `last`) leave and reach the
    curve at the original's slope there, with FREE handles: Blender flattens an auto-clamped handle at a
    curve's end (an ease over the first and last frame), which a motion already under way there lacks."""
    if keys.key_count < 2 or not (first or last):
        return keys
    co = np.asarray(keys.co, dtype=np.float64)
    left, right = np.array(keys.handle_left, dtype=np.float64), np.array(keys.handle_right, dtype=np.float64)
    left_type, right_type = np.array(keys.handle_left_type), np.array(keys.handle_right_type)
    for end, neighbour, slope, is_smoothed in ((0, 1, slopes[0], first), (-1, -2, slopes[1], last)):
        if is_smoothed:
            reach = abs(co[neighbour, 0] - co[end, 0]) / 3.0
            left[end], right[end] = co[end] - (reach, reach * slope), co[end] + (reach, reach * slope)
            left_type[end] = right_type[end] = _FREE
    return replace(keys, handle_left=left, handle_right=right, handle_left_type=left_type,
                   handle_right_type=right_type)


def _sampled_before(target, source, scene):
    """``played.direct_motion`` of the target's curves (the original sampled as every measurement samples it,
    on quarter frames; the scene's range too where a curve extrapolates linearly)."""
    scene_range = animio.played_frame_range([target], scene) if source.keys.has_linear_extrapolation else None
    frames, stored = played.grid_for(source, scene_range, samples_per_frame=MEASURED_SAMPLES_PER_FRAME)
    before = rotmath.as_quaternions(animio.normalize_rotation(stored, source.mode), source.mode)
    return played.direct_motion(target, (source, frames, before))


def _measured(job, limit) -> tuple:
    """(envelope of the deviation per sample, frames): the job's curves now against the original, from the
    keys its last write says they hold (measured once per write); sampled only where they may stray past
    `limit` or the deviation at their keys (``compare_bounded``), where that applies."""
    if job.measured is None:
        job.measured = job.motion.compare_bounded(job.written, limit) or job.motion.compare(job.written)
    return job.measured


def _write_batches(jobs) -> list:
    """The jobs in the batches written together: those of one mode keyed on the same frames, with no key
    kept outside a frame range, in one block (:func:`_key_block`); one joined to kept keys alone."""
    return _grouped(jobs, lambda job: id(job) if any(job.splice) else (job.mode, job.frames.tobytes()))


def _grouped(jobs, key) -> list:
    """The jobs in lists of equal `key(job)`, in the order each key first comes."""
    groups = {}
    for job in jobs:
        groups.setdefault(key(job), []).append(job)
    return list(groups.values())


def _key_block(jobs):
    """The keys of jobs of one mode keyed on the same frames (none joined to kept keys) as one
    ``animio.KeyBlock``: :func:`_channels`' keys (one a frame, BEZIER, auto-clamped but at the ends, the pins
    selected)."""
    frames = jobs[0].frames
    values = np.stack([job.values for job in jobs], axis=1)  # (T, M, C)
    co = np.empty(values.shape[1:] + values.shape[:1] + (2,))  # (M, C, T, 2)
    co[..., 0] = frames
    co[..., 1] = values.transpose(1, 2, 0)
    selected = np.broadcast_to(np.stack([job.pinned for job in jobs])[:, None], co.shape[:3])
    types = np.full(len(frames), animio.HANDLE_TYPE_VALUES["AUTO_CLAMPED"], dtype=np.int32)
    left, right = co.copy(), co.copy()
    if len(frames) > 1:  # the curves' ends at the original's slope there (_ends_as_the_original)
        types[[0, -1]] = _FREE
        slopes = np.stack([_end_slopes(job) for job in jobs])  # (M, 2, C)
        for end, neighbour, side in ((0, 1, 0), (-1, -2, 1)):
            reach = abs(frames[neighbour] - frames[end]) / 3.0
            step = np.stack(np.broadcast_arrays(reach, reach * slopes[:, side, :]), axis=-1)  # (M, C, 2)
            left[..., end, :], right[..., end, :] = co[..., end, :] - step, co[..., end, :] + step
    return animio.KeyBlock(co, left, right, np.full(len(frames), animio.INTERPOLATION_VALUES["BEZIER"], dtype=np.int32),
                           handle_left_type=types, handle_right_type=types,
                           easing=np.zeros(len(frames), dtype=np.int32), selected=selected)


def _excess_near(job, limit, period):
    """Per frame of the job (T,), how far its played motion strays past `limit` degrees within about half a
    period of the cutoff of it: the measurement of its curves now (:func:`_measured`), peaks between samples
    included."""
    envelope, frames = _measured(job, limit)
    per_frame = np.zeros(len(job.frames))
    np.maximum.at(per_frame, np.clip(np.searchsorted(job.frames, frames), 0, len(job.frames) - 1), envelope)
    reach = int(np.ceil(max(1.0, period / 2)))
    windows = np.lib.stride_tricks.sliding_window_view(np.pad(per_frame, reach), 2 * reach + 1)
    return np.maximum(windows.max(axis=-1) - limit, 0.0)


@pipeline.edit_function
def smooth_targets(targets: Iterable, options: SmoothOptions = SmoothOptions(),
                   progress: Optional[Callable[[int, int], None]] = None, scene=None) -> SmoothReport:
    """Smooth the rotation animation of many targets (animio.RotationTarget's); see the module docstring.

    Every target is checked before the first write; targets that play the same curves change together,
    each with its own result. With ``options.all_takes`` every take of the targets is smoothed in a pass of
    its own (``takes``). Returns a SmoothReport; raises ValueError for bad options, before anything is
    written.
    """
    import bpy  # only here: the module's pure parts stay importable without Blender

    scene = scene or bpy.context.scene
    rate = options.frame_rate or scene.render.fps / scene.render.fps_base
    options.validate(rate)
    return takes.over_takes(lambda pass_targets: _smooth_pass(pass_targets, options, rate, scene, progress),
                            targets, options.all_takes)


def _smooth_pass(targets, options, rate, scene, progress) -> SmoothReport:
    """:func:`smooth_targets` on the targets' active actions."""
    report = SmoothReport(options)
    return pipeline.run(_Smooth(options, rate, scene, report), targets, report, progress)


class _Smooth(pipeline.KeysEdit):
    """Smooth as the edit pipeline runs it: a ``_Job`` per target, smoothed together with the others keyed on
    the same frames, written; where Blender's curves stray past the cap between the keys, smoothed again
    within a tighter cap there (:meth:`review`, up to ``MAX_CAP_PASSES`` writes), else put back and skipped;
    with ``keys='SIMPLIFY'`` then simplified (the last write), and measured again."""

    result_type = SmoothResult
    @property
    def chunked(self) -> bool:
        """Chunk by chunk (``pipeline.CHUNK_KEYS``): a chunk's jobs, their samples and measurements go once it
        is written and reviewed (:meth:`forget`), so that what Smooth holds does not grow with the rig; but a
        cap at the tips measures each armature's chains whole, so it is not chunked."""
        return self.options.cap_cm is None

    def __init__(self, options, rate, scene, report):
        self.options, self.rate, self.scene, self.report = options, rate, scene, report
        self.limit = options.cap_deg - (options.tolerance_deg if options.keys == "SIMPLIFY" else 0.0)
        self.sources, self.jobs = pipeline.SourcesRead(with_types=True), []
        self.detached, self.pending = False, set()
        self.to_simplify = None  # the jobs Simplify is to write, once the cap holds
        self.tips, self.tip_passes = None, 0  # with a cap at the tips: tip_tolerance.JobsTips, passes made

    def plan(self, target, result):
        job = _prepare(target, self.sources.take(target), result, self.options, self.rate, self.report.warnings)
        if job is not None:
            job.cap_deg = self.limit * _CAP_MARGIN
            job.motion = _sampled_before(target, job.source, self.scene)
            self.jobs.append(job)
        return job

    def batches(self, jobs) -> list:
        if self.options.cap_cm is not None:  # each bone's cap its budget from its chain
            self.tips = tip_tolerance.JobsTips(jobs, self.options.cap_cm, self.scene)
            for job, budget in self.tips.budgets():
                job.cap_deg = min(budget, self.limit) * _CAP_MARGIN
        _smooth_jobs(jobs, self.options, self.rate)
        self.pending = {id(job) for job in jobs}  # the jobs to check for straying after their write
        return _write_batches(jobs)

    def measurement_options(self, jobs) -> dict:
        return {"samples_per_frame": MEASURED_SAMPLES_PER_FRAME, "scene": self.scene}

    def snapshot_keys(self, job):
        return job.source.keys

    def measured_by_itself(self, job) -> bool:
        return not animio.plays_through_nla(job.target.owner)

    def own_measurement(self, job) -> tuple:
        envelope, frames = _measured(job, self.limit)
        return keyplan.worst_point(frames, envelope)

    def write(self, job) -> None:
        if self.to_simplify is not None:  # Simplify writes every smoothed target at once, at the first
            if self.to_simplify:
                _simplified(self.to_simplify, self.options, self.report)
                self.to_simplify = []
            return
        self._detach_sources()
        job.written = animio.write_rotation_channels(job.target, job.mode, _channels(job), set_mode=False,
                                                     remove_other_modes=False).stored
        job.measured = None

    def write_batch(self, jobs) -> None:
        if self.to_simplify is not None or len(jobs) == 1:
            for job in jobs:
                self.write(job)
            return
        self._detach_sources()
        written = animio.write_rotation_block([job.target for job in jobs], jobs[0].mode, _key_block(jobs),
                                              set_mode=False, remove_other_modes=False)
        for job, result in zip(jobs, written):
            job.written, job.measured = result.stored, None

    def _detach_sources(self):
        if not self.detached:  # the curves are rewritten from here on
            for each in self.jobs:
                each.source.detach()
            self.detached = True

    def review(self, moved, attempt) -> tuple:
        if self.to_simplify is not None:  # simplified and measured again: done
            return (), ()
        written = [job for job, _, _ in moved]
        if attempt < MAX_CAP_PASSES:  # (only the jobs written last: the others' curves held the cap already)
            tightened = _tightened([job for job in written if id(job) in self.pending], self.limit,
                                   self.rate / self.options.cutoff_hz)
            self.pending = {id(job) for job in tightened}
            if tightened:
                _smooth_jobs(tightened, self.options, self.rate)
                return tightened, ()
        tips_again = self._tips_tightened(written)
        if tips_again:
            return tips_again, ()
        over = [(job, degrees, frame) for job, degrees, frame in moved if degrees > self.limit]
        for job, degrees, frame in over:
            job.result.skip(Message(Code.OTHER, "between frames its curves would stray up to "
                                    f"{degrees_up(degrees)}° (frame {frame:g}), past the cap of {self.limit:g}°: left "
                                    "as it was; raise the cap or the cutoff", job.target.label))
        put_back = [job for job, _, _ in over] + self._tips_over(put_back=[job for job, _, _ in over])
        if self.options.keys == "SIMPLIFY":
            self.to_simplify = [job for job in written if job not in put_back]
            return self.to_simplify[:1], put_back
        return (), put_back

    def _tips_tightened(self, written) -> list:
        """With a cap at the tips: the bones above a head or tail that moved past it, their caps tightened and
        smoothed again (at most ``MAX_CAP_PASSES`` times), to be written again."""
        if self.tips is None or self.tip_passes >= MAX_CAP_PASSES:
            return []
        factors = self.tips.measure({id(job) for job in written})
        again = [job for job in written if id(job) in factors]
        for job in again:
            job.cap_deg = job.cap_deg * factors[id(job)]
        if again:
            self.tip_passes += 1
            self.pending = {id(job) for job in again}
            _smooth_jobs(again, self.options, self.rate)
        return again

    def _tips_over(self, put_back) -> list:
        """The bones whose head or tail still moves past the cap at the tips, skipped (to be put back)."""
        if self.tips is None:
            return []
        left = {id(job) for job in put_back}
        self.tips.measure({id(job) for job in self.jobs if job.result.status is Status.DONE and id(job) not in left})
        over = [(job, cm, frame) for job, cm, frame in self.tips.over() if job.result.status is Status.DONE
                and id(job) not in left]
        for job, cm, frame in over:
            job.result.skip(Message.about(job.target, Code.OTHER, f"its head or tail would move up to {cm:.3g} cm "
                                          f"(frame {frame:g}), past the cap of {self.options.cap_cm:g} cm at the tips: "
                                          "left as it was; raise the cap or the cutoff"))
        return [job for job, _, _ in over]

    def forget(self, jobs) -> None:
        self._final_figures()  # (the chunk's results are final)
        self.jobs, self.pending, self.detached, self.to_simplify = [], set(), False, None

    def finish(self, report) -> None:
        self._final_figures()

    def _final_figures(self) -> None:
        """The jitter figures and key counts of the jobs smoothed (those of the chunk), and with a cap at the
        tips their tip figures (a tip cap is never chunked: an armature's chains are measured whole)."""
        if self.tips is not None:
            done = {id(job) for job in self.jobs if job.result.status is Status.DONE}
            self.tips.measure(done)  # (as the curves are now: some may have been put back)
            self.tips.figures(self.report, lambda job: job.result)
            self.tips = None
        done = [job for job in self.jobs if job.result.status is Status.DONE]
        _jitter_figures(done)
        if self.options.keys == "EVERY_FRAME":
            for job in done:
                job.result.keys_after = _keys_after(job)


def _tightened(jobs, limit, period) -> list:
    """The jobs whose curves stray past `limit` between the keys (checked from the keys, :func:`_excess_near`),
    each with its cap tightened around there."""
    tightened = []
    for job in jobs:
        excess = _excess_near(job, limit, period)
        if excess.max() > 0:
            job.cap_deg = np.maximum(job.cap_deg - 3.0 * excess - (1 - _CAP_MARGIN) * limit, 0.05 * limit)
            tightened.append(job)
    return tightened


def _jitter_figures(jobs) -> None:
    """Each job's angular acceleration RMS before and after, those keyed on the same frames at once."""
    for batch in _grouped(jobs, lambda job: job.frames.tobytes()):
        before, after = (smoothing.angular_acceleration_rms(np.stack(tracks, axis=1), per_track=True)
                         for tracks in ([job.original for job in batch], [job.smoothed for job in batch]))
        for job, was, now in zip(batch, before, after):
            job.result.jitter_before_deg, job.result.jitter_after_deg = float(was), float(now)


def _keys_after(job) -> int:
    kept_outside = 0
    keyed = job.source.keyed_frames
    lo, hi = job.result.frame_range
    if any(job.splice):
        kept_outside = int(np.count_nonzero((keyed < lo - _SAME_FRAME) | (keyed > hi + _SAME_FRAME)))
    return kept_outside + len(job.frames)


def _simplified(jobs, options, report) -> None:
    """Simplify the smoothed targets within the tolerance, the pins (selected now) kept."""
    simplified = simplify.simplify_targets([job.target for job in jobs],
                                           simplify.SimplifyOptions(options.tolerance_deg, keep_selected=True))
    report.warnings.extend(simplified.warnings)
    keys_after = {result.names: result.keys_after for result in simplified.results}
    for job in jobs:
        job.written, job.measured = (), None  # (Simplify's keys: read back to be measured)
        job.result.keys_after = keys_after.get((job.target.owner.name, job.target.bone_name), len(job.frames))
