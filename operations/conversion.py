"""Convert the rotation mode of animation without changing the motion.

The library function behind the ``rotation_doctor.convert_rotation_mode`` operator and the batch
front end. For each target the original rotation is evaluated densely (every frame and half frame of
its range, and every key), expressed in the new mode as one continuous track (no wraps, no branch or
sign flips, extra turns kept), and keyed:

- KEYS: at the original key frames, with their interpolation; quaternion targets also get a key
  wherever one interval turns by more than half a turn, which two quaternion keys cannot express;
- ADAPTIVE: those keys, then more keys where Blender's evaluation of the written curves strays from
  the original by more than the tolerance, until it stays within it at every sample;
- BAKE: every `step` frames over the range.

Then the written curves are evaluated at every sample again and compared with the original: the
worst angle and where it is, per target, is the fidelity report. They are evaluated from the keys the
writer says Blender now holds (``WriteResult.stored``), not read back.

How, for speed: each target's original curves are read once and evaluated from memory with the
numpy evaluator (``animio.RotationSource``), so keys added after the first write still see the
original. New keys get handles along the original's slopes, measured only where keys go, a
hundredth of a frame to each side. Targets of one mode sampled on the same frames are worked on
together, as one batch of arrays; only reading and writing F-curves is per target.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio, rotmath
from . import checks, pipeline, steps
from .report import DEFAULT_TOLERANCE_DEG, Code, EditOutcome, EditReport, Message, TargetsReport, plural
from ..curvemath import keyplan, shared_bezier
from .identifiers import DEFAULT_METHOD, DEFAULT_STEP, METHODS

# Adaptive refinement adds at most one key per bad interval and pass; past this many passes the
# intervals still out of tolerance are keyed on every sample.
_MAX_REFINEMENT_PASSES = 12


@dataclass(frozen=True)
class ConversionOptions:
    """What to convert to and how.

    Attributes
    ----------
    target_mode : str
        One of rotmath.ROTATION_MODES.
    method : str
        'KEYS', 'ADAPTIVE' or 'BAKE'.
    tolerance_deg : float
        ADAPTIVE: the largest angle the result may differ from the original at any sample.
    step : int
        BAKE: frames between keys.
    frame_range : (float, float) or None
        BAKE: the frames to bake; None uses each target's own keyed range. KEYS and ADAPTIVE always
        convert the whole curves (one curve cannot be in two modes).
    all_takes : bool
        Also convert the target's other takes: the actions of its NLA strips and the unused actions
        made for it (an FBX or glTF file's other takes), which would not play in the new mode. False
        converts the active action alone (refused where NLA strips animate the rotation).
    """

    target_mode: str
    method: str = DEFAULT_METHOD
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    step: int = DEFAULT_STEP
    frame_range: Optional[tuple] = None
    all_takes: bool = True

    def validate(self):
        if self.target_mode not in rotmath.ROTATION_MODES:
            raise ValueError(f"unknown target mode {self.target_mode!r}; expected one of "
                             f"{', '.join(rotmath.ROTATION_MODES)}")
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; expected one of {', '.join(METHODS)}")
        if not self.tolerance_deg > 0:
            raise ValueError(f"the tolerance must be a positive number of degrees, got {self.tolerance_deg}")
        if int(self.step) != self.step or self.step < 1:
            raise ValueError(f"the bake step must be a whole number of frames >= 1, got {self.step}")
        keyplan.validate_frame_range(self.frame_range, one_frame=False)


@dataclass
class TargetResult(EditOutcome):
    """What happened to one target: a ``report.EditOutcome`` (status DONE, converted, or SKIPPED; the
    worst angle between the original and the converted rotation over every sample), and

    Attributes
    ----------
    from_mode, to_mode : str
    worst_between_keys : bool
        The worst sample is not on a key of the result.
    worst_at_keys_deg : float
        Largest angle over the key frames of the result alone.
    action : str or None
        The action converted, when it is one in the target's NLA strips (None: the active action).
    played_by : str or None
        Where the worst is what the NLA stack plays (measured through Blender), the target (or
        sharer) that plays it; None where it is the converted curves' own.
    """

    done_word = "converted"

    from_mode: str
    to_mode: str
    _: KW_ONLY
    keys_before: int = 0
    keys_after: int = 0
    worst_between_keys: bool = False
    worst_at_keys_deg: float = 0.0
    frame_range: tuple = ()
    action: Optional[str] = None
    played_by: Optional[str] = None


#: What the summary of a KEYS conversion whose in-betweens moved advises, unless told otherwise.
EXACT_RESULT_ADVICE = "use Adaptive or Bake for an exact result"


@dataclass
class ConversionReport(TargetsReport, EditReport):
    """The outcome of one conversion run, for the operator's message, the panel and the batch report: a
    ``report.TargetsReport`` of TargetResult's (``converted``, ``skipped``)."""

    options: ConversionOptions
    nothing_done = "Nothing converted"
    converted = property(lambda self: self.done)

    @property
    def in_betweens_moved(self) -> bool:
        """A KEYS conversion whose worst, between keys, is more than a hundredth of a degree."""
        worst = self.worst
        return (self.options.method == "KEYS" and worst is not None and worst.worst_between_keys
                and worst.worst_deviation_deg > 0.01)

    def summary(self, advice: Optional[str] = None) -> str:
        """One line for the status bar. `advice`: what to do where a KEYS conversion moved the in-betweens,
        in place of ``EXACT_RESULT_ADVICE`` (and at the end where the summary gives no advice)."""
        if advice is None or not self.done:
            return super().summary()
        line = self.with_skipped(self.done_summary(self.done, advice))
        return line if self.in_betweens_moved else f"{line}; {advice}"

    def done_summary(self, converted, advice=EXACT_RESULT_ADVICE) -> str:
        worst = self.worst
        targets = len({r.names for r in converted})
        nla_actions = len({r.action for r in converted if r.action is not None})
        line = (f"Converted {plural(targets, 'target')} to "
                f"{self.options.target_mode} ({self.options.method.lower()})"
                + (f", with {plural(nla_actions, 'NLA action')}" if nla_actions else "")
                + f", {sum(r.keys_after for r in converted if r.shares_with is None)} keys; worst {worst.worst_deviation_deg:.3g}°")
        if worst.where():
            line += worst.where()
            if worst.action is not None:
                line += f" in {worst.action}"
            if worst.worst_between_keys and worst.worst_deviation_deg > 0.01:
                at_keys = max(r.worst_at_keys_deg for r in converted)
                line += f", between keys (at keys {at_keys:.2g}°)"
                if self.in_betweens_moved:
                    line += ": " + advice
        return line


# CONSTANT, LINEAR and BEZIER are 0, 1 and 2; the easings (SINE ... ELASTIC) come after them.
_LAST_PLAIN_INTERPOLATION = max(animio.INTERPOLATION_VALUES[name] for name in ("CONSTANT", "LINEAR", "BEZIER"))


def _split_easings_as_bezier(interpolation, key_frames, original_key_frames):
    """The interpolation of new keys: the original's, but BEZIER for a key that starts a piece of an
    eased segment (SINE ... ELASTIC) that new keys split, whose easing would span only that piece.

    Parameters
    ----------
    interpolation : ndarray of int, shape (K,)
        Per new key, the original's interpolation at its frame (``RotationKeys.interpolation_at``).
    key_frames : ndarray, shape (K,)
    original_key_frames : ndarray, shape (M,)
    """
    plain = interpolation <= _LAST_PLAIN_INTERPOLATION
    if len(key_frames) < 2 or plain.all():
        return interpolation
    following = np.searchsorted(original_key_frames, key_frames[:-1] + 1e-4, side="left")
    next_original = original_key_frames[np.minimum(following, len(original_key_frames) - 1)]
    split = np.append(key_frames[1:] < next_original - 1e-4, False)
    return np.where(split & ~plain, animio.INTERPOLATION_VALUES["BEZIER"], interpolation).astype(interpolation.dtype)


def _eased_segments(keys):
    """(starts, ends) of the segments of any channel whose interpolation is an easing (SINE ... ELASTIC)."""
    starts, ends = [], []
    for channel in keys.channels:
        if channel is None or channel.key_count < 2 or channel.interpolation is None:
            continue
        eased = np.asarray(channel.interpolation[:-1]) > _LAST_PLAIN_INTERPOLATION
        if eased.any():
            starts.append(channel.frames[:-1][eased])
            ends.append(channel.frames[1:][eased])
    if not starts:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(starts), np.concatenate(ends)


def bezier_channels(key_frames, values, left_slope, right_slope, interpolation):
    """One animio.CurveKeys per channel, with handles along the given slopes: ``bezier_block`` of
    one target.

    Parameters
    ----------
    key_frames : array_like, shape (K,)
    values, left_slope, right_slope : array_like, shape (K, C)
    interpolation : array_like of int, shape (K,)
    """
    block = bezier_block(key_frames, np.asarray(values, dtype=np.float64)[None],
                         np.asarray(left_slope, dtype=np.float64)[None],
                         np.asarray(right_slope, dtype=np.float64)[None], interpolation)
    return [block.channel(0, channel) for channel in range(block.co.shape[1])]


def bezier_block(key_frames, values, left_slope, right_slope, interpolation):
    """The keys of many targets' channels with handles along the given slopes, as one animio.KeyBlock.

    Handles are ALIGNED where the curve is smooth (one slope, the mean, on both sides) and FREE where
    it has a kink (the slopes on the two sides differ), so that Blender keeps them as written. Each
    handle reaches a third of the way to the neighbouring key in time, which makes a Bezier segment's
    time linear in its parameter: the value between two keys is the cubic Hermite segment with the
    given end values and slopes. An end key's outer handle mirrors its inner one. Built for all
    curves at once as the float32 arrays the writer passes to Blender.

    Parameters
    ----------
    key_frames : array_like, shape (K,) or (T, K)
        The key frames, the same for every target or per target.
    values, left_slope, right_slope : array_like, shape (T, K, C)
    interpolation : array_like of int, shape (K,)

    Returns
    -------
    animio.KeyBlock
        Keys of shape (T, C, K, 2).
    """
    values = np.asarray(values, dtype=np.float64)
    frames = np.broadcast_to(np.asarray(key_frames, dtype=np.float64), values.shape[:2])  # (T, K)
    left_slope = np.asarray(left_slope, dtype=np.float64)
    right_slope = np.asarray(right_slope, dtype=np.float64)
    if frames.shape[1] > 1:
        gaps = np.diff(frames, axis=-1)
        before = np.concatenate([gaps[:, :1], gaps], axis=1) / 3.0  # each handle reaches a third of the way
        after = np.concatenate([gaps, gaps[:, -1:]], axis=1) / 3.0
    else:  # a single key: handles a third of a frame away
        before = after = np.full(frames.shape, 1.0 / 3.0)
    # np.isclose(left_slope, right_slope, rtol=1e-3, atol=1e-6), for finite slopes. Smooth keys get
    # one slope on both sides, so that their ALIGNED handles are collinear as Blender keeps them.
    smooth = np.abs(left_slope - right_slope) <= 1e-6 + 1e-3 * np.abs(right_slope)
    if smooth.any():
        mean = 0.5 * (left_slope + right_slope)
        left_slope, right_slope = np.where(smooth, mean, left_slope), np.where(smooth, mean, right_slope)
    # One byte per type, as Blender stores it: the writer hands it to foreach_set as it is.
    handle_type = np.where(smooth, animio.HANDLE_TYPE_VALUES["ALIGNED"],
                           animio.HANDLE_TYPE_VALUES["FREE"]).astype(np.uint8).transpose(0, 2, 1).copy()
    # Channel-major (T, C, K, 2), so that each curve's arrays are contiguous views.
    shape = values.shape[:1] + values.shape[2:] + values.shape[1:2] + (2,)
    co, handle_left, handle_right = (np.empty(shape, dtype=np.float32) for _ in range(3))
    co[..., 0], co[..., 1] = frames[:, None], values.transpose(0, 2, 1)
    handle_left[..., 0] = (frames - before)[:, None]
    handle_left[..., 1] = (values - left_slope * before[:, :, None]).transpose(0, 2, 1)
    handle_right[..., 0] = (frames + after)[:, None]
    handle_right[..., 1] = (values + right_slope * after[:, :, None]).transpose(0, 2, 1)
    return animio.KeyBlock(co, handle_left, handle_right, np.asarray(interpolation, dtype=np.int32),
                           handle_type, handle_type)


def _reference_value(mode):
    """Where a continuous track starts: the Euler triple closest to zero, like ``to_euler()``."""
    return np.zeros(3) if mode in rotmath.EULER_ORDERS else None


# The identity rotation as each mode stores it.
_IDENTITY = {"QUATERNION": (1.0, 0.0, 0.0, 0.0), "AXIS_ANGLE": (0.0, 0.0, 1.0, 0.0),
             **{order: (0.0, 0.0, 0.0) for order in rotmath.EULER_ORDERS}}


# At most this many samples (targets x dense frames) are worked on at once, which keeps a batch's
# arrays to some tens of megabytes.
_BATCH_SAMPLES = 1 << 14


class _ConversionJob:
    """One target's conversion: its original curves (read once, at the start) and its plan."""

    def __init__(self, target, options: ConversionOptions, set_mode=True, source=None, dense=None):
        self.target = target
        self.set_mode = set_mode  # False for NLA actions: the mode changes with the active action, last
        self.from_mode = target.rotation_mode
        if source is None or source.mode != self.from_mode or not source.attached:
            source = animio.RotationSource(target, self.from_mode)
        self.source = source
        self.keyed = self.source.keyed_frames
        start, end = float(self.keyed[0]), float(self.keyed[-1])
        # Curves that extrapolate linearly keep moving before the first key and after the last: the
        # scene plays that, so it is converted and checked over the scene's range (and NLA strips').
        self.linear_extrapolation = self.source.keys.has_linear_extrapolation
        if self.linear_extrapolation:
            played_start, played_end = animio.played_frame_range([target])
            start, end = min(start, played_start), max(end, played_end)
        if options.method == "BAKE" and options.frame_range is not None:
            start, end = (float(frame) for frame in options.frame_range)
        if start == end:
            end = start + 1.0  # one key: a constant pose; sample a frame past it to have a range
        self.start, self.end = start, end
        # (A rig's targets are mostly keyed on the same frames: their samples are worked out once.)
        dense = {} if dense is None else dense
        plan = (self.keyed.tobytes(), start, end)
        if plan not in dense:
            dense[plan] = keyplan.dense_frames(self.keyed, start, end,
                                               bake_step=options.step if options.method == "BAKE" else None)
        self.frames = dense[plan]
        eased = _eased_segments(self.source.keys)
        if len(eased[0]):
            fine = keyplan.segment_frames(*eased)
            self.frames = np.union1d(self.frames, fine[(fine >= start) & (fine <= end)])
        self.to_mode = options.target_mode
        self.key_index = None
        self.interpolation = None
        self.deviation = None
        self.envelope = None  # the deviation with its peaks between samples estimated
        self.stored = ()  # the keys of the last write, as Blender holds them
        self.error = None

    def result(self) -> TargetResult:
        deviation, key_index = self.deviation, self.key_index
        worst_deg, worst_frame = keyplan.worst_point(self.frames, self.envelope)
        worst_between = worst_frame is not None and not (key_index == np.argmax(deviation)).any()
        return TargetResult.of(self.target, from_mode=self.from_mode, to_mode=self.to_mode,
                            keys_before=len(self.keyed), keys_after=len(key_index),
                            worst_deviation_deg=worst_deg, worst_frame=worst_frame,
                            worst_between_keys=bool(worst_between),
                            worst_at_keys_deg=float(deviation[key_index].max()),
                            frame_range=(self.start, self.end))


class _Batch:
    """Targets of one original mode sampled on the same frames, converted together.

    The arithmetic runs on all of them at once (samples x targets); only reading and writing
    F-curves is per target. Per target and sample, the original is evaluated once ('before'), and
    expressed in the new mode as one continuous track; the keys get handles along the original's
    slopes (:meth:`slopes`); after each write the curves Blender now holds are evaluated at every
    sample ('after') for the fidelity report and the adaptive refinement.
    """

    def __init__(self, jobs, options: ConversionOptions, sampled):
        self.jobs, self.options = jobs, options
        self.from_mode, self.to_mode = jobs[0].from_mode, options.target_mode
        self.sources, self.before, self.track = sampled  # the jobs' sources; (N, B, 4), (N, B, C)
        self.frames = frames = jobs[0].frames
        self.left = np.zeros(self.track.shape)
        self.right = np.zeros(self.track.shape)
        self.measured = np.zeros(len(frames), dtype=bool)
        at_keys = {}  # key frames -> their samples, for targets keyed alike
        for b, job in enumerate(jobs):
            if options.method == "BAKE":
                job.key_index = keyplan.indices_of(frames, keyplan.bake_frames(job.start, job.end, options.step,
                                                                              job.keyed))
            else:
                keyed = job.keyed.tobytes()
                if keyed not in at_keys:
                    at_keys[keyed] = keyplan.indices_of(frames, job.keyed)
                job.key_index = at_keys[keyed]
                if self.to_mode == "QUATERNION":
                    job.key_index = np.union1d(job.key_index, keyplan.split_long_turns(job.key_index, self.before[:, b]))
            job.interpolation = job.source.keys.interpolation_at(frames)
            if options.method == "BAKE":
                job.interpolation[:] = animio.INTERPOLATION_VALUES["BEZIER"]

    def run(self, progress):
        options, jobs = self.options, self.jobs
        # The original curves are gone (or rewritten) after a target's first write: measure the
        # slopes at the keys, and fetch what only Blender can evaluate where refinement may key.
        self.slopes(np.unique(np.concatenate([job.key_index for job in jobs])))
        if options.method == "ADAPTIVE":
            before, after, _, _ = keyplan.offset_frames(self.frames)
            for job in jobs:
                job.source.prefetch(np.concatenate([before, after]))
        for job in jobs:
            job.source.detach()

        for _ in jobs:
            progress()
        written = self._write_many(range(len(jobs)))
        self._measure_deviation(written)
        if options.method != "ADAPTIVE":
            return
        pending = written
        for _ in range(_MAX_REFINEMENT_PASSES):
            extra = {b: keyplan.refinement(jobs[b].key_index, jobs[b].envelope, options.tolerance_deg)
                     for b in pending}
            pending = [b for b in pending if len(extra[b])]
            if not pending:
                return
            for b in pending:
                jobs[b].key_index = np.union1d(jobs[b].key_index, extra[b])
            self.slopes(np.unique(np.concatenate([extra[b] for b in pending])))
            pending = self._write_many(pending)
            self._measure_deviation(pending)
        stubborn_jobs = []
        for b in pending:
            job = jobs[b]
            stubborn = keyplan.refinement(job.key_index, job.envelope, options.tolerance_deg)
            if len(stubborn):
                # Key every sample of the intervals that are still out: exact there by construction.
                interval = np.searchsorted(self.frames[job.key_index], self.frames, side="right") - 1
                bad_intervals = np.unique(interval[stubborn])
                job.key_index = np.union1d(job.key_index, np.flatnonzero(np.isin(interval, bad_intervals)))
                stubborn_jobs.append(b)
        if stubborn_jobs:
            self.slopes(np.unique(np.concatenate([jobs[b].key_index for b in stubborn_jobs])))
            self._measure_deviation(self._write_many(stubborn_jobs))

    def slopes(self, indices):
        """The original's (left, right) slopes in the new mode at sample `indices`, (K, B, C) each.

        New keys get handles along them, so that Blender's Bezier segments follow the original
        motion instead of the shape auto handles would guess. Measured once per sample for every
        target of the batch: the original is evaluated a hundredth of a frame before and after,
        from the keys read at the start (so this works after the original curves are gone), each
        value expressed in the new mode next to the track's value at the sample.
        """
        missing = indices[~self.measured[indices]]
        if len(missing):
            count = len(missing)
            before, after, step_before, step_after = keyplan.offset_frames(self.frames[missing])
            around = self.sources.evaluate(np.concatenate([before, after]))  # (2K, B, C of the original)
            # NaN: Blender's own evaluation was needed there and the curves are gone (it was not
            # fetched in time). Those samples take the slopes of the dense track instead.
            lost = ~np.isfinite(around).all(axis=-1)
            if lost.any():
                around[lost] = _IDENTITY[self.from_mode]
            lost = lost[:count] | lost[count:]  # (K, B)
            values = self.track[missing]  # (K, B, C)
            around = rotmath.as_quaternions(around, self.from_mode)
            around = rotmath.compatible(rotmath.from_quaternion(around, self.to_mode).reshape((2,) + values.shape),
                                        self.to_mode, values[None])
            flat = (count, -1)
            track = self.track.reshape(len(self.frames), -1)
            left, right = keyplan.key_slopes(values.reshape(flat), around[0].reshape(flat),
                                             around[1].reshape(flat), step_before, step_after,
                                             *keyplan.side_bends(self.frames, track, missing))
            if lost.any():
                lost = np.repeat(lost, values.shape[-1], axis=1)  # per channel, as (K, B * C)
                dense_left, dense_right = _dense_slopes(self.frames, track, missing)
                left, right = np.where(lost, dense_left, left), np.where(lost, dense_right, right)
            self.left[missing] = left.reshape(values.shape)
            self.right[missing] = right.reshape(values.shape)
            self.measured[missing] = True
        return self.left[indices], self.right[indices]

    def _write_many(self, members) -> list:
        """Key each target `b` of `members` at its ``key_index``; the members written, in order.

        Targets keyed alike (the same samples, interpolations and mode setting) are written as one
        block (``animio.write_rotation_block``: one validation and conversion for all their curves);
        where a block is refused, its targets are written one by one, so only the culprit keeps the error.
        """
        jobs, frames = self.jobs, self.frames
        alike = {}
        for b in members:
            job = jobs[b]
            interpolation = _split_easings_as_bezier(job.interpolation[job.key_index], frames[job.key_index],
                                                     job.keyed)
            key = (job.key_index.tobytes(), interpolation.tobytes(), job.set_mode, job.linear_extrapolation)
            alike.setdefault(key, (interpolation, []))[1].append(b)
        written = set()
        for interpolation, columns in alike.values():
            if len(columns) > 1:
                indices = jobs[columns[0]].key_index
                block = bezier_block(frames[indices], *(array[indices][:, columns].transpose(1, 0, 2)
                                                        for array in (self.track, self.left, self.right)),
                                     interpolation)
                job = jobs[columns[0]]
                try:
                    results = animio.write_rotation_block(
                        [jobs[b].target for b in columns], self.to_mode, block, set_mode=job.set_mode,
                        remove_other_modes=True, extrapolation='LINEAR' if job.linear_extrapolation else None)
                except animio.AnimIOError:
                    pass  # one of them is refused: find which, writing each alone
                else:
                    for b, result in zip(columns, results):
                        jobs[b].stored = result.stored
                    written.update(columns)
                    continue
            written.update(b for b in columns if self._write(b, jobs[b].key_index))
        return [b for b in members if b in written]

    def _write(self, b, indices) -> bool:
        """Key target `b` at sample `indices`; False (and the error kept) if the write is refused."""
        job = self.jobs[b]
        key_frames = self.frames[indices]
        try:
            job.stored = animio.write_rotation_channels(job.target, self.to_mode, bezier_channels(
                key_frames, self.track[indices, b], self.left[indices, b], self.right[indices, b],
                _split_easings_as_bezier(job.interpolation[indices], key_frames, job.keyed)),
                set_mode=job.set_mode, remove_other_modes=True,
                extrapolation='LINEAR' if job.linear_extrapolation else None).stored
        except animio.AnimIOError as error:  # checked before, so only a surprise gets here
            job.error = error
            return False
        return True

    def _measure_deviation(self, members):
        """Evaluate the curves Blender now has for targets `members` and compare at every sample.

        The keys are those the writer says Blender holds (``WriteResult.stored``: what was written,
        as float32, and any handles Blender computed), so nothing is read back.
        """
        if not members:
            return
        written = [animio.RotationSource(self.jobs[b].target, self.to_mode, known_keys=self.jobs[b].stored)
                   for b in members]
        after = _written_rotations(written, self.frames)
        if after is None:
            after = animio.RotationSourceGroup(written).evaluate(self.frames)
        after = rotmath.as_quaternions(after, self.to_mode)
        for source in written:
            source.detach()  # rewritten in place by the next pass
        deviation = rotmath.unit_angle_between(self.before[:, members], after)  # (N, M)
        envelope = keyplan.deviation_envelope(self.frames, deviation)
        for column, b in enumerate(members):
            self.jobs[b].deviation = deviation[:, column]
            self.jobs[b].envelope = envelope[:, column]


def _written_rotations(written, frames) -> Optional[np.ndarray]:
    """What Blender plays of the curves just written (RotationSource's of their stored keys) at `frames`,
    (N, M, C), where every curve is a chain of Bezier segments keyed on the same frames with the same
    handle times, as ``bezier_block`` writes them: t solved once per frame for all of them
    (``shared_bezier``, the numbers of the evaluator); None otherwise (the evaluator's turn)."""
    channels = len(written[0].current)
    curves = [keys for source in written for keys in source.keys.channels]
    if (any(len(source.animating) != channels or source.whole_curve_fallback.any() for source in written)
            or len({keys.key_count for keys in curves}) != 1):
        return None
    interpolation = np.stack([keys.interpolation for keys in curves])
    if not (interpolation[:, :-1] == animio.INTERPOLATION_VALUES["BEZIER"]).all():
        return None
    values = shared_bezier.evaluate_shared_bezier(frames, *(np.stack([getattr(keys, name) for keys in curves])
                                                            for name in ("co", "handle_left", "handle_right")))
    if values is None:
        return None
    values = values.reshape(len(frames) * len(written), channels)
    return animio.normalize_rotation_in_place(values, written[0].mode).reshape(len(frames), len(written), channels)


def _dense_slopes(frames, track, indices):
    """One-sided slopes at sample `indices` from the neighbouring samples of a (N, C) track."""
    previous = np.maximum(indices - 1, 0)
    following = np.minimum(indices + 1, len(frames) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        left = (track[indices] - track[previous]) / (frames[indices] - frames[previous])[:, None]
        right = (track[following] - track[indices]) / (frames[following] - frames[indices])[:, None]
    return np.nan_to_num(left), np.nan_to_num(right)


def _batches(jobs):
    """Jobs grouped by original mode and sample frames, in order, at most _BATCH_SAMPLES samples each."""
    groups = {}
    for job in jobs:
        groups.setdefault((job.from_mode, len(job.frames), job.frames.tobytes()), []).append(job)
    for group in groups.values():
        size = max(1, _BATCH_SAMPLES // len(group[0].frames))
        for first in range(0, len(group), size):
            yield group[first:first + size]


def _sampled_batches(jobs, options):
    """(jobs, (sources, before, track)) per batch of jobs sampled on the same frames: their
    RotationSourceGroup, the original as quaternions (N, B, 4) and its continuous track in the new mode
    (N, B, C) at the jobs' frames.

    The frames are refined (twice at most) wherever the original or its track, for any job of the
    batch, moves further than keyplan.MAX_SAMPLE_TURN_DEG between two samples: each target is checked
    at least as finely as it needs, and a target converted with others may be checked at more samples.
    """
    frames = jobs[0].frames
    sources = animio.RotationSourceGroup([job.source for job in jobs])
    from_mode, to_mode = jobs[0].from_mode, options.target_mode
    stored = sources.evaluate(frames)  # (N, B, C of the original)
    before = rotmath.as_quaternions(stored, from_mode)
    track = rotmath.continuous_track(before, to_mode, _reference_value(to_mode))
    for _ in range(2):
        least = keyplan.MAX_SAMPLE_TURN_DEG  # (evaluated quaternions are unit: Blender's normalization)
        travel = np.maximum(keyplan.channel_travel_deg(stored, from_mode, at_least=least, unit=True),
                            keyplan.channel_travel_deg(track, to_mode, at_least=least, unit=True))
        refined = keyplan.refined_frames(frames, travel)
        if len(refined) == len(frames):
            break
        # Only the new samples are evaluated, then merged in frame order.
        is_new = ~np.isin(refined, frames, assume_unique=True)
        merged = np.empty((len(refined),) + stored.shape[1:])
        merged[~is_new] = stored
        merged[is_new] = sources.evaluate(refined[is_new])
        frames, stored = refined, merged
        before = rotmath.as_quaternions(stored, from_mode)
        track = _track_with_new_samples(before, track, is_new, to_mode)
    for job in jobs:
        job.frames = frames
    yield jobs, (sources, before, track)


def _track_with_new_samples(before, old_track, is_new, to_mode):
    """The continuous track in `to_mode` of `before` (M, B, 4), where the samples not `is_new` keep their
    values of `old_track` (N, B, C): each new sample is the stored form closest to the sample before it,
    as ``rotmath.continuous_track`` chooses them, worked out for the new samples only. Where the old
    sample after a run of new ones would now be chosen otherwise (a branch or turn it took next to its old
    neighbour), the whole track is worked out again."""
    track = np.empty(before.shape[:2] + old_track.shape[2:])
    track[~is_new] = old_track
    new = np.flatnonzero(is_new)
    starts_run = np.ones(len(new), dtype=bool)
    starts_run[1:] = new[1:] != new[:-1] + 1
    run_start = np.repeat(new[starts_run], np.diff(np.append(np.flatnonzero(starts_run), len(new))))
    place_in_run = new - run_start
    for place in range(int(place_in_run.max()) + 1 if len(new) else 0):
        at = new[place_in_run == place]
        track[at] = rotmath.compatible(rotmath.from_quaternion(before[at], to_mode), to_mode, track[at - 1])
    after_runs = np.flatnonzero(np.append(is_new[:-1] & ~is_new[1:], False)) + 1
    if len(after_runs):
        again = rotmath.compatible(rotmath.from_quaternion(before[after_runs], to_mode), to_mode, track[after_runs - 1])
        if not np.allclose(again, track[after_runs], rtol=0.0, atol=1e-9):
            return rotmath.continuous_track(before, to_mode, _reference_value(to_mode))
    return track


def _convert_all(targets, options: ConversionOptions, progress=None, set_mode=True, sources=None) -> list:
    """Convert targets (validated, with distinct curves); per target a TargetResult or an AnimIOError.

    `sources` may hold targets' RotationSource of their current curves, read before (not read again).
    """
    return steps.run_steps(_convert_batches(targets, options, progress, set_mode, sources))


def _convert_batches(targets, options, progress=None, set_mode=True, sources=None):
    """:func:`_convert_all` in steps: yields the targets of each batch once they are written; returns
    its list."""
    sources, dense = sources or {}, {}
    jobs = [_ConversionJob(target, options, set_mode, sources.get(target), dense) for target in targets]
    done = [0]

    def advance():
        if progress is not None:
            progress(done[0], len(jobs))
        done[0] += 1

    for base_batch in _batches(jobs):
        for batch_jobs, sampled in _sampled_batches(base_batch, options):
            _Batch(batch_jobs, options, sampled).run(advance)
            for job in batch_jobs:
                job.source.forget_evaluator()  # (the edit may keep the source, for its snapshot)
                job.source = None  # the keys are not needed any more
            yield [job.target for job in batch_jobs]
    return [job.error if job.error is not None else job.result() for job in jobs]


@pipeline.edit_function
def convert_targets(targets: Iterable, options: ConversionOptions,
                    progress: Optional[Callable[[int, int], None]] = None,
                    should_stop: Optional[Callable[[], bool]] = None) -> ConversionReport:
    """Convert the rotation animation of many targets; the shared function of operator and batch.

    Every target is checked before the first one is written. Targets that cannot be converted are
    skipped with their reason in the report; targets whose curves are the same curves (an action
    shared by several objects without slots) are converted once and all get the new mode. A target's
    other takes that animate its rotation (the actions of its NLA strips, unused actions made for it)
    are converted too unless ``options.all_takes`` is off (the new mode would stop their old curves),
    each reported as a result of its own with ``action`` set.

    `targets` are animio.RotationTarget's; `progress(done, total)`, when given, hears how far it got;
    `should_stop()`, when given, is asked between batches of targets: True stops the conversion, puts
    back everything it changed and raises steps.Cancelled. Returns a ConversionReport; bad options
    raise ValueError before anything is read.
    """
    return steps.run_steps(conversion_steps(targets, options, progress, cancellable=should_stop is not None),
                           should_stop)


@pipeline.edit_function
def conversion_steps(targets: Iterable, options: ConversionOptions,
                     progress: Optional[Callable[[int, int], None]] = None, cancellable: bool = True):
    """:func:`convert_targets` in steps (see ``steps``): a generator that converts a batch of targets
    (or one NLA action) per step and returns the ConversionReport; closed before its end, it puts back
    every curve and rotation mode it changed. ``cancellable`` False: no snapshots are taken for that
    (the caller runs every step). Bad options raise ValueError at once, before the first step.
    """
    options.validate()
    targets = list(targets)
    report = ConversionReport(options)
    conversion = _Conversion(options, progress, cancellable)
    report.takes_left_alone = checks.takes_left_alone(targets, options.all_takes, conversion.file_takes)
    return pipeline.edit_steps(conversion, targets, report)


class _Conversion(pipeline.Edit):
    """The conversion as the edit pipeline runs it: per target its NLA actions first (each owner's action
    once, while the targets keep their old mode), then the active actions in batches that share mode and
    sample frames, which set the new mode. A target that plays its own curves is measured from the keys
    written; a failure after a first write puts the target back whole (all or nothing)."""

    counts_progress_itself = True
    shared_fields = None  # (a sharer's result is a copy of its group's first one)
    chunked = True

    def __init__(self, options, progress, cancellable):
        self.options, self.progress, self.new_mode = options, progress, options.target_mode
        # One validated write per target (KEYS, BAKE) changes nothing when it is refused; adaptive passes
        # and NLA actions write several times, and a refusal after the first must put everything back; so
        # must a cancel after some targets are written.
        self.snapshot_needed = options.method == "ADAPTIVE" or cancellable
        self.file_takes = animio.takes_in_file() if options.all_takes else None
        self.ambiguous = checks.ambiguous_takes(self.file_takes) if options.all_takes else {}
        # with types: what a snapshot of the curves needs, should the conversion have to be undone
        self.sources = pipeline.SourcesRead(with_types=self.snapshot_needed)  # read for the checks
        self.planned = {}  # the chunk's targets' curves (those read for the checks, if kept)
        self.strips = {}  # each target's NLA actions to convert
        self.strips_only = set()  # targets whose rotation only NLA strips animate: their actions are converted
        self.results, self.outcomes, self.failed = {}, {}, {}
        self.writes = iter(())

    def problem_of(self, target):
        options = self.options
        source = self.sources.read(target)
        if not options.all_takes:  # the active action alone; NLA strips that animate it refuse that
            self.strips[target] = []
            return checks.edit_problem(target, options.target_mode, keys=source.keys)
        self.strips[target], strip_problem = _nla_plan(target, options.target_mode, self.ambiguous)
        if self.strips[target] and not len(source.keyed_frames) and strip_problem is None:
            if target.rotation_mode == options.target_mode:
                return checks.already_problem(options.target_mode)
            if not target.is_editable:
                return checks.LINKED
            self.strips_only.add(target)
            return None
        return checks.edit_problem(target, options.target_mode, nla_converted_too=True, keys=source.keys) \
            or strip_problem

    def group_problem(self, group):
        # A sharer with takes of its own (beside the shared action) would keep them in the old mode.
        shared_action = animio.action_compat.action_of(group[0].owner)
        for player in group[1:]:
            if any(action != shared_action for action, _ in _nla_plan(player, self.new_mode, self.ambiguous)[0]):
                return Message(Code.SHARED_CURVES, f"{player.label} plays the same curves and has other takes of "
                               "its own that animate its rotation: convert it on its own first")
        return None

    def new_result(self, target):
        return TargetResult.of(target, target.rotation_mode, self.new_mode)

    def plan(self, target, result):
        self.results[target], self.outcomes[target] = result, []
        self.planned[target] = self.sources.take(target)
        return target

    def batches(self, firsts) -> list:
        passes = _nla_passes(firsts, self.strips)
        self.writes = iter([("nla", each) for each in passes] + [("actives", None)])
        return [owned for _, _, owned in passes] + [list(firsts)]

    def needs_snapshot(self, target) -> bool:
        return self.snapshot_needed or bool(self.strips.get(target))

    def other_takes(self, target) -> list:
        return list(self.strips.get(target, ()))

    def snapshot_keys(self, target):
        return self.planned[target].keys

    def write_batch(self, targets):
        kind, nla_pass = next(self.writes)
        if kind == "nla":
            self._convert_nla_action(*nla_pass)
            return None
        return self._convert_active_actions(targets)

    def _convert_nla_action(self, owner, take, owned) -> None:
        action, slot = take
        with animio.action_compat.action_assigned(owner, action, slot):
            converted = _convert_all(owned, self.options, set_mode=False)
        for target, outcome in zip(owned, converted):
            if isinstance(outcome, animio.AnimIOError):
                self.failed[target] = f"its NLA action {action.name} could not be converted: {outcome}"
                continue
            outcome.action = action.name
            self.outcomes[target].append(outcome)

    def _convert_active_actions(self, firsts):
        actives = [target for target in firsts if target not in self.failed and target not in self.strips_only]
        batches = _convert_batches(actives, self.options, self.progress, sources=self.planned)
        while True:
            try:
                next(batches)
            except StopIteration as end:
                converted = end.value
                break
            yield
        for target, outcome in zip(actives, converted):
            if isinstance(outcome, animio.AnimIOError):
                self.failed[target] = str(outcome)
            else:
                self.outcomes[target].append(outcome)

    def after_writes(self, written) -> list:
        for target, _ in written:  # a surprise (everything was checked): all or nothing
            if target in self.failed:
                self.results[target].skip(f"{self.failed[target]}; nothing of it was changed")
        for target, group in written:
            if target not in self.failed:
                # (the active action's write set the target's; one that only NLA strips animate plays
                # its converted strips only once its mode is set: before the measurement, then)
                for member in group:
                    if member.rotation_mode != self.new_mode:  # (the write set it for the first)
                        member.set_rotation_mode(self.new_mode)
        return [target for target, _ in written if target in self.failed]

    def forget(self, targets) -> None:
        self.planned = {}

    def measured_by_itself(self, target) -> bool:
        return not animio.plays_through_nla(target.owner)

    def own_measurement(self, target) -> tuple:
        result = self.results[target]
        return result.worst_deviation_deg, result.worst_frame

    def take_measurement(self, result, degrees, frame) -> None:
        if result.shares_with is None:  # what the NLA plays, beside each action's own check
            _include_played(result, degrees, frame, result.label)
        else:
            result.worst_deviation_deg, result.worst_frame, result.played_by = degrees, frame, None

    def finish(self, report) -> None:
        """Each converted target's result: its active action's (or, where only strips animate it, its
        worst NLA action's), after the results of its NLA actions."""
        for target, result in self.results.items():
            outcomes = self.outcomes[target]
            if target in self.failed or not outcomes:
                continue
            main = next((outcome for outcome in outcomes if outcome.action is None),
                        max(outcomes, key=lambda outcome: outcome.worst_deviation_deg))
            pipeline.fill_in(result, main)
            at = next(index for index, each in enumerate(report.results) if each is result)
            report.results[at:at + 1] = [result if outcome is main else outcome for outcome in outcomes]
        if self.progress is not None:
            self.progress(len(self.results), len(self.results))


def _include_played(result, worst_deg, worst_frame, label):
    """Make `result`'s worst the worst of its own check and of what the target `label` plays through the NLA."""
    if worst_frame is not None and worst_deg > result.worst_deviation_deg:
        result.worst_deviation_deg, result.worst_frame = worst_deg, worst_frame
        result.worst_between_keys = True
        result.played_by = label


def _nla_plan(target, to_mode, ambiguous=()):
    """The target's other takes that animate its rotation (the actions of its NLA strips, and unused
    actions made for it, such as an FBX file's other takes), each checked as the active one is:
    (list of (action, slot), problem). Unused takes in `ambiguous` (``checks.take_key``'s), which could
    be other objects' as well, are left out (the report lists them as left alone)."""
    owner = target.owner
    takes = animio.action_compat.takes_of(owner, [target.data_path(prop) for prop in animio.ROTATION_PROPERTIES])
    pairs = [(take.action, take.slot) for take in takes if take.kind != animio.action_compat.TAKE_ACTIVE
             and checks.take_key(take.action, take.slot) not in ambiguous]
    for action, slot in pairs:
        try:
            with animio.action_compat.action_assigned(owner, action, slot):
                problem = checks.edit_problem(target, to_mode, nla_converted_too=True)
        except animio.AnimIOError as error:
            problem = Message(Code.OTHER, str(error))
        if problem is not None and problem.code is not Code.ALREADY_IN_MODE:
            return pairs, Message(Code.NLA, f"in its NLA action {action.name}: {problem}")
        others = animio.other_players_of_action(action, slot, owner)
        if others:
            return pairs, Message(Code.NLA, f"its NLA action {action.name} is also played by "
                                  f"{', '.join(o.name for o in others[:3])}: converting it would change them too; "
                                  "give each its own copy of the action first")
    return pairs, None


def _nla_passes(targets, strips):
    """(owner, (action, slot), targets of that owner the action animates), each action of an owner once."""
    passes = {}
    for target in targets:
        for action, slot in strips.get(target, ()):
            key = (target.owner.name_full, action.name_full, getattr(slot, "identifier", None))
            passes.setdefault(key, (target.owner, (action, slot), []))[2].append(target)
    return list(passes.values())
