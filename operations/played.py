"""The one measurement of what an edit did to the motion Blender plays.

Every editing operation samples the rotation its targets play before it writes anything and compares
with what they play afterwards (:class:`PlayedMotion`). What is sampled is what the scene plays:

- a target whose owner plays its active action's curves as they are (no NLA strips) is evaluated from
  its curves with the numpy evaluator (``animio.RotationSource``, which matches ``FCurve.evaluate``),
  over its keyed range and, where a curve extrapolates linearly, the scene's range;
- a target whose owner plays through its NLA stack is sampled through Blender itself
  (``animio.sample_played_rotations``: ``scene.frame_set``, sub-frames included), over the scene's
  range and its strips' ranges.

The samples are every frame and half frame, refined wherever a motion turns further than
``keyplan.MAX_SAMPLE_TURN_DEG`` between two samples, and the worst deviation is the envelope of the
sampled one (``keyplan.deviation_envelope``), so that it does not under-state the peaks between samples.

Conversion and re-bake measure the targets whose curves they write, where those play them directly,
themselves, from the keys they write (faster: nothing is read back), and use this for the targets that
play through NLA and for the other targets that play the same curves (``checks.screen`` refuses a
target whose NLA stack mixes its rotation with other curves).
"""

from __future__ import annotations

import copy
from typing import Optional, Sequence

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan
from .report import Code, Message, degrees_up

# A motion sampled through frame_set costs a scene evaluation per sample: at most this many samples
# per measurement (whole frames only past it, then a coarser grid).
MAX_PLAYED_SAMPLES = 40_000


def grid_for(source, scene_range, frame_range=None, samples_per_frame=keyplan.SAMPLES_PER_FRAME) -> tuple:
    """The frames every measurement samples a motion that plays its own curves on, and its values there.

    Every frame and ``1 / samples_per_frame`` of a frame and every key (``keyplan.dense_frames``) over its
    keyed range, widened to `frame_range` and, where a curve extrapolates linearly (the scene plays that
    motion too), to `scene_range`; refined twice at most wherever its channels move further than
    ``keyplan.MAX_SAMPLE_TURN_DEG`` between two samples. Simplify plans on this grid and hands its samples
    to :class:`PlayedMotion` (``sampled``), which would sample the same.

    Parameters
    ----------
    source : animio.RotationSource
        The target's curves, attached.
    scene_range : (float, float) or None
        The frames the scene plays (the whole range of a target without keys); None where it has keys and
        no curve extrapolates linearly (it is not needed).
    frame_range : (float, float), optional
    samples_per_frame : int

    Returns
    -------
    frames : ndarray, shape (N,)
    stored : ndarray, shape (N, C)
        The curves' values there as they store them (not normalized).
    """
    keyed = source.keyed_frames
    start, end = (float(keyed[0]), float(keyed[-1])) if len(keyed) else scene_range
    if frame_range is not None:
        start, end = min(start, frame_range[0]), max(end, frame_range[1])
    if source.keys.has_linear_extrapolation:
        start, end = min(start, scene_range[0]), max(end, scene_range[1])
    if end <= start:
        end = start + 1.0
    frames = keyplan.dense_frames(keyed, start, end, samples_per_frame=samples_per_frame)
    stored = source.evaluate(frames, normalize=False)
    for _ in range(2):
        travel = keyplan.channel_travel_deg(animio.normalize_rotation(stored, source.mode), source.mode)
        refined = keyplan.refined_frames(frames, travel)
        if len(refined) == len(frames):
            break
        extra = np.setdiff1d(refined, frames)  # (only the new samples evaluated: each value is its frame's)
        merged = np.concatenate([frames, extra])
        order = np.argsort(merged, kind="stable")
        frames, stored = merged[order], np.concatenate([stored, source.evaluate(extra, normalize=False)])[order]
    return frames, stored


class _DirectTarget:
    """A target that plays its own curves: read now, evaluated from memory at any frame."""

    def __init__(self, target, frame_range, scene_range, samples_per_frame=keyplan.SAMPLES_PER_FRAME,
                 sampled=None):
        self.target = target
        if sampled is not None:  # (its curves read and sampled on these frames already)
            self.source, self.frames, self.before = sampled
            self.source.prefetch(self.frames)
            self.source.detach()
            self.source.forget_evaluator()  # (every target is measured before: memory per target stays small)
            return
        self.source = animio.RotationSource(target)
        self.frames, stored = grid_for(self.source, scene_range, frame_range, samples_per_frame)
        stored = animio.normalize_rotation(stored, self.source.mode)
        self.before = rotmath.as_quaternions(stored, self.source.mode)
        # Pairs only Blender evaluates (easings, overlapping handles), fetched while the curves exist.
        self.source.prefetch(self.frames)
        self.source.detach()
        self.source.forget_evaluator()

    def compare(self, known_keys=(), apart=None):
        """(envelope of the deviation per sample, frames) against the curves the target has now: the
        peaks between samples estimated, half turns between samples found (both tracks are evaluated
        from curves, continuous in sign). `known_keys`: the keys the curves hold, as their write gave
        them (``WriteResult.stored``), so that they are not read back. `apart` (N - 1,): the intervals
        between samples that are not neighbours (:meth:`compare_bounded`'s), not refined."""
        after_source = animio.RotationSource(self.target, known_keys=known_keys)
        after = after_source.evaluate(self.frames)
        frames, before = self.frames, self.before
        on_track = np.ones(len(frames), dtype=bool)
        travel = keyplan.channel_travel_deg(after, after_source.mode)
        if apart is not None:
            travel[apart] = 0.0
        refined = keyplan.refined_frames(frames, travel)
        if len(refined) > len(frames):
            frames, before, after, on_track = self._with_samples(np.setdiff1d(refined, frames), after_source,
                                                                 frames, before, after, on_track)
        deviation = rotmath.unit_angle_between(before, rotmath.as_quaternions(after, after_source.mode))
        # A parabola through three samples misses a little of a peak the curves' keys bend (0.01 degrees of
        # 1.6 on a jittery rig at 24 fps, sampled every eighth frame): the highest peaks sampled finely.
        finer = _around_the_highest_peaks(frames, deviation)
        if len(finer):
            frames, before, after, on_track = self._with_samples(finer, after_source, frames, before, after, on_track)
            deviation = rotmath.unit_angle_between(before, rotmath.as_quaternions(after, after_source.mode))
        after = rotmath.as_quaternions(after, after_source.mode)
        after_source.detach()
        known = np.isfinite(deviation)
        frames = frames[known]
        envelope = keyplan.with_half_turns(keyplan.deviation_envelope(frames, deviation[known]), before[known],
                                           after[known], on_track[known])
        return envelope, frames


    def _with_samples(self, extra, after_source, frames, before, after, on_track) -> tuple:
        """`frames`, `before`, `after` and `on_track` with the samples at `extra` (frames not among them) added,
        in order: the original evaluated from memory and, where only Blender could evaluate it (its curves are
        gone now), the shortest arc between the samples around it, which turn at most MAX_SAMPLE_TURN_DEG
        apart (not on the track)."""
        extra_before = rotmath.as_quaternions(self.source.evaluate(extra), self.source.mode)  # NaN where lost
        lost = ~np.isfinite(extra_before).all(axis=-1)
        if lost.any():
            extra_before[lost] = _between_samples(frames, before, extra[lost])
        frames = np.concatenate([frames, extra])
        order = np.argsort(frames, kind="stable")
        return (frames[order], np.concatenate([before, extra_before])[order],
                np.concatenate([after, after_source.evaluate(extra)])[order],
                np.concatenate([on_track, ~lost])[order])

    def compare_bounded(self, known_keys, threshold_deg) -> Optional[tuple]:
        """:meth:`compare`, sampled only where the curves now may stray further from those before than
        `threshold_deg` and than they do at their keys: Euler curves keyed on the same frames, whose
        Bezier segments have the same key and handle times (:func:`_segment_bounds`), elsewhere. None where
        it does not apply (another mode, other frames, no known keys, every segment to sample): then
        :meth:`compare`.

        In a segment whose two curves have the same times, Blender plays both at one curve parameter for
        every frame, so each channel's difference is the Bezier curve of its control points' differences,
        no larger than the largest of them; a rotation's turn is at most the sum of its three Euler angles'
        changes (one angle at a time, each a turn about one axis): the segment's bound. Where that bound is
        at most the threshold (the least of `threshold_deg` and the largest deviation at a key, measured),
        the segment needs no samples: the motion there strays no further than the figure reported, and no
        further than `threshold_deg`. Every other segment is sampled as :meth:`compare` samples it, with one
        sample more on each side; the envelope of a sample inside a bounded segment is held to the threshold (a
        parabola across a gap would overstate it), and the keys between bounded segments give their own.
        """
        bounds = _segment_bounds(self.source, known_keys)
        if bounds is None or not 0 < threshold_deg < 90:
            return None
        key_frames, bound = bounds
        at_keys = np.minimum(np.searchsorted(self.frames, key_frames), len(self.frames) - 1)
        if not np.array_equal(self.frames[at_keys], key_frames):
            return None
        values = np.repeat(np.asarray(self.source.current, dtype=np.float64)[None], len(key_frames), axis=0)
        for channel in self.source.animating:
            values[:, channel] = known_keys[channel].values
        at_key_deviation = rotmath.unit_angle_between(self.before[at_keys],
                                                      rotmath.as_quaternions(values, self.source.mode))
        threshold = min(float(at_key_deviation.max()), threshold_deg)
        to_sample = bound > threshold
        if to_sample.all():
            return None
        segment = np.clip(np.searchsorted(key_frames, self.frames, side="right") - 1, 0, len(bound) - 1)
        sampled = to_sample[segment]
        sampled[at_keys[1:]] |= to_sample  # (a segment's last key)
        sampled[1:] |= sampled[:-1].copy()  # (one sample more on each side)
        sampled[:-1] |= sampled[1:].copy()
        view = copy.copy(self)
        view.frames, view.before = self.frames[sampled], self.before[sampled]
        envelope, frames = view.compare(known_keys, apart=np.diff(np.flatnonzero(sampled)) > 1)
        segment = np.clip(np.searchsorted(key_frames, frames, side="right") - 1, 0, len(bound) - 1)
        inside = (frames > key_frames[segment]) & (frames < key_frames[segment + 1]) & ~to_sample[segment]
        envelope = np.where(inside, np.minimum(envelope, threshold), envelope)
        beside = np.concatenate([[False], to_sample, [False]])
        bounded_keys = ~beside[:-1] & ~beside[1:]  # (keys between bounded segments: their own deviation)
        frames = np.concatenate([frames, key_frames[bounded_keys]])
        order = np.argsort(frames, kind="stable")
        return np.concatenate([envelope, at_key_deviation[bounded_keys]])[order], frames[order]


_BEZIER = animio.INTERPOLATION_VALUES["BEZIER"]


def _segment_bounds(source, known_keys) -> Optional[tuple]:
    """(key frames (K,), per segment the most the rotation of the curves `known_keys` can turn from that of
    `source`'s anywhere in it, degrees (K - 1,), infinite where the two segments' times differ or one is not
    Bezier) for Euler curves keyed on the same frames (every channel alike); None for any other."""
    channels = source.keys.channels
    known = tuple(known_keys) + (None,) * (len(channels) - len(known_keys))
    if (source.mode not in rotmath.EULER_ORDERS or not source.animating or source.whole_curve_fallback.any()
            or any(known[i] is not None for i in range(len(channels)) if i not in source.animating)):
        return None
    frames, alike, differences = None, True, 0.0
    for channel in source.animating:
        before, after = channels[channel], known[channel]
        if (after is None or after.key_count < 2 or after.key_count != before.key_count or after.linear_extrapolation
                or before.linear_extrapolation or not np.array_equal(after.frames, before.frames)
                or (frames is not None and not np.array_equal(frames, before.frames))):
            return None
        frames = before.frames
        alike = alike & _same_times(before, after)
        differences = differences + np.abs(_controls(after) - _controls(before))
    return frames, np.where(alike, np.degrees(np.max(differences, axis=0)), np.inf)


def _same_times(before, after) -> np.ndarray:
    """Per segment (K - 1,), whether both are Bezier with handles at the same times (float32, as stored)."""
    return ((before.interpolation[:-1] == _BEZIER) & (after.interpolation[:-1] == _BEZIER)
            & (np.float32(before.handle_right[:-1, 0]) == np.float32(after.handle_right[:-1, 0]))
            & (np.float32(before.handle_left[1:, 0]) == np.float32(after.handle_left[1:, 0])))


def _controls(keys) -> np.ndarray:
    """The values of each segment's four control points (4, K - 1): key, its right handle, the next key's left
    handle, the next key."""
    return np.stack([keys.co[:-1, 1], keys.handle_right[:-1, 1], keys.handle_left[1:, 1], keys.co[1:, 1]])


# Peaks of the deviation within this share of the highest are sampled this much finer on each side.
_PEAK_SHARE = 0.95
_PEAK_SUBDIVISION = 16


def _around_the_highest_peaks(frames, deviation_deg) -> np.ndarray:
    """Frames between the samples on each side of every local peak of `deviation_deg` (N,) within
    ``_PEAK_SHARE`` of the highest, ``_PEAK_SUBDIVISION`` to an interval, not among `frames`."""
    finite = np.where(np.isfinite(deviation_deg), deviation_deg, -np.inf)
    if len(frames) < 3 or not np.isfinite(finite).any() or finite.max() <= 0.0:
        return np.zeros(0)
    middle = finite[1:-1]
    peaks = 1 + np.flatnonzero((middle >= finite[:-2]) & (middle >= finite[2:]) & (middle >= _PEAK_SHARE * finite.max()))
    steps = np.arange(1, _PEAK_SUBDIVISION) / _PEAK_SUBDIVISION
    finer = np.concatenate([frames[p - 1] + (frames[p + 1] - frames[p - 1]) * steps for p in peaks[:64]]) \
        if len(peaks) else np.zeros(0)
    return np.setdiff1d(finer, frames)


def direct_motion(target, sampled) -> _DirectTarget:
    """What `target`, which plays its own curves (no NLA strips), plays now, for an edit that measures it
    itself from the keys it writes (``Edit.own_measurement``): `sampled` as :class:`PlayedMotion` takes it
    (its ``animio.RotationSource``, still attached; the frames :func:`grid_for` gives; the unit quaternions
    there). Its ``compare(known_keys)`` is what :meth:`PlayedMotion.compare` measures of it, per sample."""
    return _DirectTarget(target, None, None, sampled=sampled)


class PlayedMotion:
    """The rotation that targets play, sampled now, to compare with what they play after an edit.

    Parameters
    ----------
    targets : sequence of animio.RotationTarget
        Every target the edit may change, and every other one that plays the same curves.
    frame_range : (float, float), optional
        Frames to cover besides the targets' keys (an operation's range).
    scene : bpy.types.Scene, optional
    samples_per_frame : int
        The grid before refinement (every half frame by default; an edit of dense keys, which wiggle
        between half frames, may ask for quarter frames).
    sampled : dict, optional
        Per target that plays its own curves and extrapolates them constantly, (its
        ``animio.RotationSource``, still attached; the frames this would sample, that is
        ``keyplan.dense_frames`` over its keyed range refined twice as here; the unit quaternions
        there): an edit that sampled them so already (simplify) is not sampled twice.
    """

    def __init__(self, targets: Sequence, frame_range: Optional[tuple] = None, scene=None,
                 samples_per_frame: int = keyplan.SAMPLES_PER_FRAME, sampled: Optional[dict] = None):
        import bpy  # only here: the module's pure parts stay importable without Blender

        self.scene = scene or bpy.context.scene
        scene_range = animio.played_frame_range((), self.scene)  # the preview range too
        targets = list(dict.fromkeys(targets))
        self._direct = {}
        played = []
        for target in targets:
            if animio.plays_through_nla(target.owner):
                played.append(target)
            else:
                known = (sampled or {}).get(target) if frame_range is None else None
                self._direct[target] = _DirectTarget(target, frame_range, scene_range, samples_per_frame, known)
        self._played = played
        if played:
            start, end = animio.played_frame_range(played, self.scene)
            for target in played:
                keyed = animio.RotationSource(target).keyed_frames
                if len(keyed):
                    start, end = min(start, float(keyed[0])), max(end, float(keyed[-1]))
            if frame_range is not None:
                start, end = min(start, frame_range[0]), max(end, frame_range[1])
            per_frame = samples_per_frame
            while per_frame > 1 and (end - start) * per_frame > MAX_PLAYED_SAMPLES:
                per_frame //= 2
            frames = keyplan.dense_frames(np.zeros(0), start, end, samples_per_frame=per_frame)
            if len(frames) > MAX_PLAYED_SAMPLES:
                frames = np.linspace(start, end, MAX_PLAYED_SAMPLES)
            frames, channels = self._sample_refined(frames)
            self._played_frames = frames
            self._played_before = animio.played_rotations(played, channels)

    @property
    def targets(self) -> list:
        return list(self._direct) + self._played

    def compare(self) -> dict:
        """Per target, (worst angle in degrees between before and now, at any time; its frame or None).

        The worst is the envelope of the sampled deviation (peaks between samples estimated).
        """
        worst = {}
        for target, direct in self._direct.items():
            envelope, frames = direct.compare()
            worst[target] = keyplan.worst_point(frames, envelope)
        if self._played:
            frames, before, after = self._played_after()
            deviation = rotmath.unit_angle_between(before, after)  # (N, T)
            envelope = keyplan.deviation_envelope(frames, deviation)
            for column, target in enumerate(self._played):
                worst[target] = keyplan.worst_point(frames, envelope[:, column])
        return worst

    def _sample_refined(self, frames):
        """(frames, channels) of the NLA-played targets: sampled at `frames`, then again wherever
        their channels move further than ``keyplan.MAX_SAMPLE_TURN_DEG`` between two samples; past
        ``MAX_PLAYED_SAMPLES`` in all, the samples go to the intervals that move furthest first.
        Channels, not rotations: a quaternion sign flip between two keys swings the blend the long way
        between samples whose rotations are close."""
        channels = animio.sample_played_channels(self._played, frames, self.scene)
        travel = np.max([keyplan.channel_travel_deg(values, target.rotation_mode)
                         for target, values in zip(self._played, channels)], axis=0)
        extra = np.setdiff1d(keyplan.refined_frames(frames, travel), frames)
        room = MAX_PLAYED_SAMPLES - len(frames)
        if len(extra) > room:  # the furthest-moving intervals' samples first (a swing, not a slow drift)
            interval = np.clip(np.searchsorted(frames, extra) - 1, 0, len(travel) - 1)
            extra = np.sort(extra[np.argsort(-travel[interval], kind="stable")[:max(room, 0)]])
        if not len(extra):
            return frames, channels
        extra_channels = animio.sample_played_channels(self._played, extra, self.scene)
        merged = np.concatenate([frames, extra])
        order = np.argsort(merged, kind="stable")
        return merged[order], [np.concatenate([now, more])[order] for now, more in zip(channels, extra_channels)]

    def _played_after(self):
        """(frames, before, after) of the targets played through the NLA, on a grid refined for both.

        The grid was refined for the motion before the edit; where the channels after it move further
        between two samples (an edit that swings the long way between frames), more are taken. Blender
        can no longer play the motion before at those frames, so it is taken along the shortest arc
        between its two neighbouring samples: it turns at most ``keyplan.MAX_SAMPLE_TURN_DEG`` between
        them, which bounds that estimate, while the motion after is played as it is.
        """
        frames, after_channels = self._sample_refined(self._played_frames)
        after = animio.played_rotations(self._played, after_channels)
        before_frames, before = self._played_frames, self._played_before
        if len(frames) == len(before_frames):
            return frames, before, after
        return frames, _across_jumps(before_frames, before, frames, after), after


def _across_jumps(sample_frames, samples, frames, after):
    """:func:`_between_samples`, except between two samples more than ``keyplan.MAX_SAMPLE_TURN_DEG``
    apart even after refinement: there the motion jumps (the end of a repeated or held NLA strip, a
    CONSTANT key), and an arc between them is no estimate of it. Each frame there takes the one of the
    two samples nearer to the motion `after` (N, T, 4) at it: a jump kept where it was compares as
    unchanged, a pose that strays from both as far as it strays."""
    estimated = _between_samples(sample_frames, samples, frames)
    right = np.clip(np.searchsorted(sample_frames, frames), 1, len(sample_frames) - 1)
    left = right - 1
    jump = rotmath.unit_angle_between(samples[left], samples[right]) > keyplan.MAX_SAMPLE_TURN_DEG  # (N, T)
    if not jump.any():
        return estimated
    nearer_left = (rotmath.unit_angle_between(samples[left], after)
                   <= rotmath.unit_angle_between(samples[right], after))
    nearer = np.where(nearer_left[..., None], samples[left], samples[right])
    estimated[jump] = nearer[jump]
    return estimated


def _between_samples(sample_frames, samples, frames):
    """Unit quaternions `samples` (N, ...) at sorted `sample_frames`, at `frames`: the sample itself where
    a frame is one, else the shortest arc between the two samples around it (clamped at the ends)."""
    right = np.clip(np.searchsorted(sample_frames, frames), 1, len(sample_frames) - 1)
    left = right - 1
    fraction = np.clip((frames - sample_frames[left]) / (sample_frames[right] - sample_frames[left]), 0.0, 1.0)
    estimated = rotmath.slerp(samples[left], samples[right], np.broadcast_to(
        fraction.reshape(fraction.shape + (1,) * (samples.ndim - 2)), samples[left].shape[:-1]))
    sampled = sample_frames[right] == frames
    estimated[sampled] = samples[right[sampled]]
    return estimated


class OutsideTheKeys:
    """What curves that extrapolate linearly play before their first key and after their last, in the frames the
    scene plays (``animio.played_frame_range``), sampled before an edit writes; :meth:`changes` says how far that
    moved after it.

    An edit that changes the path between keys (a re-bake) or the keys themselves (Fix for Export) changes the
    end keys' slopes, which a linear extrapolation follows, so the scene's frames outside the keys may play
    another motion: measured, and said (the edits' worst is of their keys' range).
    """

    def __init__(self, sources):
        """`sources`: (target, its ``animio.RotationSource`` as its curves are now, first key frame, last key
        frame) each."""
        self._before = {}
        for target, source, first, last in sources:
            if not source.keys.has_linear_extrapolation:
                continue
            start, end = animio.played_frame_range([target])
            frames = np.concatenate([keyplan.dense_frames(np.zeros(0), start, first)[:-1] if start < first
                                     else np.zeros(0),
                                     keyplan.dense_frames(np.zeros(0), last, end)[1:] if end > last
                                     else np.zeros(0)])
            if len(frames):
                self._before[target] = (frames, _as_quaternions(source.evaluate(frames), source.mode))

    def changes(self) -> list:
        """A warning per target whose motion outside its keys moved by more than a thousandth of a degree."""
        warnings = []
        for target, (frames, before) in self._before.items():
            mode = target.rotation_mode
            after = _as_quaternions(animio.RotationSource(target, mode).evaluate(frames), mode)
            worst, frame = keyplan.worst_point(frames, rotmath.angle_between(before, after))
            if worst > 1e-3:
                warnings.append(Message.about(
                    target, Code.EXTRAPOLATION, f"{target.label}: its curves extrapolate linearly, and outside its keys the "
                    f"motion now differs by up to {degrees_up(worst)}° (frame {frame:g}): set its extrapolation to "
                    "Constant, or key the scene's range first"))
        return warnings


def _as_quaternions(values, mode: str) -> np.ndarray:
    return values if mode == "QUATERNION" else rotmath.to_quaternion(values, mode)
