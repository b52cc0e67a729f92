"""Find where rotations are in trouble: gimbal lock, quaternion sign flips, Euler discontinuities.

The library function behind the ``rotation_doctor.analyze`` operator and the batch front end. It
changes nothing. For each target, over a frame range (each target's keyed range by default):

- the rotation is evaluated at every whole frame of the range and at every key in it;
- gimbal-lock regions: runs of those frames whose Euler middle angle is within the threshold of
  +-90 degrees, in the target's own Euler order (a quaternion or axis-angle target is judged in
  ``gimbal_order``), each with its first and last frame, its worst frame and margin;
- quaternion sign flips: consecutive keys with a negative dot product (Blender interpolates those the
  long way round);
- Euler discontinuities: whole-turn wraps and branch flips between adjacent keys that are
  implausible as motion (``rotmath.euler_discontinuities`` with the keys' frames defines both): a
  wrap between keys a frame or two apart is one, a turn over many frames between two keys is not;
- the ranking of the six Euler orders by their worst margin over the range.

Keys are the keyed frames of any channel of the rotation; where channels are keyed on different
frames, the full rotation is evaluated at each of those frames.

Findings are plain Python numbers and strings, so ``AnalysisReport.to_dict()`` is ready for JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable, NamedTuple, Optional

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan
from . import steps
from .checks import mode_animated_problem, not_keyed_problem
from .report import Code, Message, TargetOutcome, TargetsReport, plural as _plural, some_names as _names
from ..animio.keys_edit import keyed_frames_of, read_rotation_coordinates, sample_rotation
from ..animio.reading import has_bad_number
from .identifiers import DEFAULT_GIMBAL_ORDER, DEFAULT_THRESHOLD_DEG

# Frames between targets whose keys are judged as one Euler track (see _track_frames).
_GAP_BETWEEN_TARGETS = 1.0e6


@dataclass(frozen=True)
class AnalysisOptions:
    """What to analyse and how.

    Attributes
    ----------
    frame_range : (float, float) or None
        The frames to analyse; None uses each target's own keyed range.
    threshold_deg : float
        A frame is in gimbal lock when its middle Euler angle is within this many degrees of +-90.
    gimbal_order : str
        The Euler order quaternion and axis-angle targets are judged in (Euler targets use their own).
    """

    frame_range: Optional[tuple] = None
    threshold_deg: float = DEFAULT_THRESHOLD_DEG
    gimbal_order: str = DEFAULT_GIMBAL_ORDER

    def validate(self):
        if not (np.isfinite(self.threshold_deg) and 0.0 <= self.threshold_deg <= 90.0):
            raise ValueError(f"the gimbal threshold must be between 0 and 90 degrees, got {self.threshold_deg}")
        if self.gimbal_order not in rotmath.EULER_ORDERS:
            raise ValueError(f"unknown Euler order {self.gimbal_order!r}; expected one of "
                             f"{', '.join(rotmath.EULER_ORDERS)}")
        if self.frame_range is not None:
            start, end = self.frame_range
            if not (np.isfinite(start) and np.isfinite(end) and start <= end):
                raise ValueError(f"the frame range must not end before it starts, got {tuple(self.frame_range)}")
            keyplan.validate_frame_range(self.frame_range)


@dataclass(frozen=True)
class GimbalRegion:
    """Consecutive frames within the threshold of gimbal lock."""

    start: float
    end: float
    peak_frame: float
    min_margin_deg: float

    def to_dict(self) -> dict:
        return {"start": self.start, "end": self.end, "peak_frame": self.peak_frame,
                "min_margin_deg": self.min_margin_deg}


@dataclass(frozen=True)
class QuaternionFlip:
    """Two consecutive quaternion keys with a negative dot product."""

    frame_before: float
    frame: float


@dataclass(frozen=True)
class EulerDiscontinuity:
    """One channel that jumps between two adjacent keys."""

    frame_before: float
    frame: float
    channel: int
    jump_deg: float
    kind: str  # 'WRAP' (whole turns) or 'BRANCH_FLIP'

    def to_dict(self) -> dict:
        return {"frame": self.frame, "channel": self.channel, "jump_deg": self.jump_deg}


@dataclass(frozen=True)
class OrderScore:
    """How close the motion comes to gimbal lock in one Euler order."""

    order: str
    worst_margin_deg: float
    frames_in_lock: int

    def to_dict(self) -> dict:
        return {"order": self.order, "worst_margin_deg": self.worst_margin_deg,
                "frames_in_lock": self.frames_in_lock}


@dataclass
class TargetAnalysis(TargetOutcome):
    """The findings for one target (or why it was skipped): a ``report.TargetOutcome`` (status DONE,
    analysed, or SKIPPED with its reason), and

    Attributes
    ----------
    action_name : str or None
    rotation_mode : str
    frame_range : tuple of float
        (first, last) analysed frame.
    keys : int
        Keyed frames of the rotation in the range (any channel).
    frames_analyzed : int
    gimbal_order : str
        The order the gimbal regions are measured in.
    gimbal_regions, quaternion_flips, euler_discontinuities, order_ranking : list
    best_order : str
    frames_in_lock : int
        Analysed frames inside gimbal regions.
    notes : list of report.Message
        Things the user should know about this target (drivers override its keys, ...).
    """

    done_word = "analyzed"

    action_name: Optional[str]
    rotation_mode: str
    frame_range: tuple = ()
    keys: int = 0
    frames_analyzed: int = 0
    gimbal_order: str = DEFAULT_GIMBAL_ORDER
    gimbal_regions: list = field(default_factory=list)
    quaternion_flips: list = field(default_factory=list)
    euler_discontinuities: list = field(default_factory=list)
    order_ranking: list = field(default_factory=list)
    best_order: str = ""
    frames_in_lock: int = 0
    notes: list = field(default_factory=list)

    @property
    def discontinuity_frames(self) -> list:
        """Frames with an Euler discontinuity, each once, in order."""
        return sorted({d.frame for d in self.euler_discontinuities})

    def to_dict(self) -> dict:
        """The target's entry of the batch report (schema 1 of issue 7), plain JSON types only."""
        return {
            "object": self.object_name,
            "bone": self.bone_name,
            "action": self.action_name,
            "rotation_mode": self.rotation_mode,
            "frame_range": list(self.frame_range),
            "keys": self.keys,
            "frames_analyzed": self.frames_analyzed,
            "gimbal_order": self.gimbal_order,
            "gimbal_regions": [region.to_dict() for region in self.gimbal_regions],
            "quaternion_flips": [flip.frame for flip in self.quaternion_flips],
            "euler_discontinuities": [d.to_dict() for d in self.euler_discontinuities],
            "order_ranking": [score.to_dict() for score in self.order_ranking],
            "best_order": self.best_order,
        }


@dataclass
class AnalysisReport(TargetsReport):
    """The outcome of one analysis run, for the operator's message, the panel and the batch report: a
    ``report.TargetsReport`` of TargetAnalysis results (``analyzed``, ``skipped``)."""

    options: AnalysisOptions

    nothing_done = "Nothing analysed"
    analyzed = property(lambda self: self.done)

    def counts(self) -> dict:
        analyzed = self.analyzed
        return {
            "targets": len(analyzed),
            "gimbal_regions": sum(len(r.gimbal_regions) for r in analyzed),
            "quaternion_flips": sum(len(r.quaternion_flips) for r in analyzed),
            "euler_discontinuities": sum(len(r.discontinuity_frames) for r in analyzed),
        }

    def done_summary(self, analyzed) -> str:
        counts = self.counts()
        parts = []
        if counts["gimbal_regions"]:
            frames = sum(r.frames_in_lock for r in analyzed)
            on = sum(bool(r.gimbal_regions) for r in analyzed)
            parts.append(f"{_plural(counts['gimbal_regions'], 'gimbal-lock region')} "
                         f"({_plural(frames, 'frame')}) on {_plural(on, 'target')}")
        if counts["quaternion_flips"]:
            on = [r for r in analyzed if r.quaternion_flips]
            parts.append(f"{_plural(counts['quaternion_flips'], 'quaternion sign flip')} on "
                         + _names(on))
        if counts["euler_discontinuities"]:
            on = [r for r in analyzed if r.euler_discontinuities]
            parts.append(f"{_plural(counts['euler_discontinuities'], 'Euler discontinuity', 'Euler discontinuities')}"
                         " on " + _names(on))
        line = f"Analysed {_plural(len(analyzed), 'target')}: "
        line += "; ".join(parts) if parts else f"no gimbal lock within {self.options.threshold_deg:g}°, no flips, no jumps"
        return line

    def to_dict(self) -> dict:
        """Plain JSON types: ``{"targets": [...], "summary": {...}, "skipped": [...]}``."""
        return {
            "targets": [r.to_dict() for r in self.analyzed],
            "summary": self.counts(),
            "skipped": [{"object": r.object_name, "bone": r.bone_name, "reason": r.reason}
                        for r in self.skipped],
        }


def _problem(target, coordinates, curves, frame_range=None) -> Optional[Message]:
    """Why `target` cannot be analysed, in a sentence, or None. Reading is allowed where editing is not,
    but not from keys that are NaN, infinite (values or handles), out of time order or repeated: the
    findings are about consecutive keys, and Blender does not play such keys as keyed; nor where the
    rotation mode itself is animated (the curves analysed are not what plays at every frame)."""
    mode_animated = mode_animated_problem(target)
    if mode_animated is not None:
        return mode_animated
    if not any(co is not None and len(co) for co in coordinates):
        return not_keyed_problem(animio.inspect_rotation(target))
    keyed = [(index, co, fcurve) for index, (co, fcurve) in enumerate(zip(coordinates, curves))
             if co is not None and len(co)]
    keys_every_frame = _keys_on_every_frame([co for _, co, _ in keyed], frame_range)
    if not keys_every_frame or has_bad_number(
            keyed[0][1] if len(keyed) == 1 else np.concatenate([co for _, co, _ in keyed])):
        for index, co, fcurve in keyed:
            handles = (None, None) if keys_every_frame else \
                (_read_handles(fcurve, "left", len(co)), _read_handles(fcurve, "right", len(co)))
            bad = animio.bad_keys(f"{fcurve.data_path}[{index}]", co, *handles)
            if bad is not None:
                return Message(Code.BAD_KEYS, bad.sentence)
    if frame_range is None:
        first = min(float(co[0, 0]) for _, co, _ in keyed)
        last = max(float(co[-1, 0]) for _, co, _ in keyed)
        span = keyplan.frame_range_problem(first, last, what="its keys", plural=True)
        return None if span is None else Message(Code.BAD_KEYS, span)
    return None


def _keys_on_every_frame(coordinates, frame_range) -> bool:
    """Whether every channel is keyed on the same whole frames one after the other (motion capture),
    over all the frames analysed.

    Every frame analysed is then a key, whose value is the key's own: the handles do not enter the
    analysis (and need not be read), and the keys are in time order."""
    frames = coordinates[0][:, 0]
    count = len(frames)
    if count < 2 or frames[-1] - frames[0] != count - 1 or not float(frames[0]).is_integer():
        return False
    if frame_range is not None and not frames[0] <= frame_range[0] <= frame_range[1] <= frames[-1]:
        return False
    if not ((frames[1:] - frames[:-1]) == 1.0).all():
        return False
    return all(len(co) == count and (co[:, 0] == frames).all() for co in coordinates[1:])


def _read_handles(fcurve, side, count):
    """One handle of every key, float32 (K, 2): a foreach_get on the fast float32 path."""
    buffer = np.empty(2 * count, dtype=np.float32)
    fcurve.keyframe_points.foreach_get(f"handle_{side}", buffer)
    return buffer.reshape(count, 2)


def _notes(target, curves) -> list:
    notes = []
    animation_data = target.owner.animation_data
    data_path = target.data_path(target.rotation_mode)
    # Most owners have no driver at all: one length test spares a search per channel.
    if animation_data is not None and len(animation_data.drivers) and any(
            animation_data.drivers.find(data_path, index=i) is not None for i in range(len(curves))):
        notes.append(Message(Code.DRIVEN, "its rotation is driven by a driver: the keys analysed here are overridden"))
    if any(fc is not None and fc.mute for fc in curves):
        notes.append(Message(Code.MUTED, "some of its rotation curves are muted"))
    return notes


def _frames_to_analyse(keyed, frame_range):
    """Every whole frame of the range and every keyed frame in it, sorted; and the range."""
    start, end = (float(keyed[0]), float(keyed[-1])) if frame_range is None else map(float, frame_range)
    whole = np.arange(np.ceil(start), np.floor(end) + 1.0)
    # The keyed range holds every (sorted, finite) keyed frame: no mask needed.
    keys_in = keyed if frame_range is None else keyed[(keyed >= start) & (keyed <= end)]
    if len(keys_in) == len(whole) and (keys_in == whole).all():
        frames = keys_in  # a key on every frame (motion capture): nothing to merge
    else:
        frames = np.union1d(whole, keys_in) if len(keys_in) else whole
    if frames.size == 0:  # a range between two whole frames without a key: analyse its start
        frames = np.array([start])
    return frames, keys_in, (start, end)


def _read(target, coordinates, curves, options):
    """Everything read from Blender for one target: frames, rotation samples and key positions."""
    mode = target.rotation_mode
    keyed = keyed_frames_of(coordinates)
    frames, keys_in, frame_range = _frames_to_analyse(keyed, options.frame_range)
    if mode == "QUATERNION":
        # The maths normalizes for itself and sign tests do not care about length; only an all-zero
        # quaternion needs Blender's meaning (a half turn about X).
        values = sample_rotation(target, frames, mode, normalize=False, coordinates=coordinates,
                                 curves=curves)
        zero = np.einsum("ij,ij->i", values, values) == 0.0
        if zero.any():
            values[zero] = (0.0, 1.0, 0.0, 0.0)
    else:
        values = sample_rotation(target, frames, mode, normalize=True, coordinates=coordinates, curves=curves)
    if frames is keys_in or (len(frames) == len(keys_in) and np.array_equal(frames, keys_in)):
        key_index = np.arange(len(frames))  # a key on every analysed frame
    else:
        key_index = np.searchsorted(frames, keys_in)
    return frames, values, key_index, frame_range


def analyze_targets(targets: Iterable, options: AnalysisOptions = AnalysisOptions(),
                    progress: Optional[Callable[[int, int], None]] = None,
                    should_stop: Optional[Callable[[], bool]] = None) -> AnalysisReport:
    """Analyse the rotation animation of many targets; changes nothing.

    `targets` are animio.RotationTarget's; `progress(done, total)`, when given, hears how far it got;
    `should_stop()`, when given, is asked after each target is read: True stops the analysis and raises
    steps.Cancelled. Returns an AnalysisReport, one TargetAnalysis per target in the order given
    (skipped ones with their reason); bad options raise ValueError before anything is read.
    """
    return steps.run_steps(analysis_steps(targets, options, progress), should_stop)


def analysis_steps(targets: Iterable, options: AnalysisOptions = AnalysisOptions(),
                   progress: Optional[Callable[[int, int], None]] = None):
    """:func:`analyze_targets` in steps (see ``steps``): a generator that reads a target per step, then
    finds the problems of all of them at once, and returns the AnalysisReport. Bad options raise
    ValueError at once, before the first step."""
    options.validate()
    return _analysis_steps(list(targets), options, progress)


def _analysis_steps(targets, options, progress):
    report = AnalysisReport(options)
    pending = []  # a _Read per target to analyse
    for done, target in enumerate(targets):
        if done:
            yield  # stopping changes nothing: the analysis writes nothing
        if progress is not None:
            progress(done, len(targets))
        action = animio.action_compat.action_of(target.owner)
        result = TargetAnalysis.of(target, action_name=None if action is None else action.name,
                                   rotation_mode=target.rotation_mode)
        report.results.append(result)
        mode = target.rotation_mode
        curves = animio.rotation_fcurves(target, mode)
        coordinates = read_rotation_coordinates(target, mode, curves=curves)
        problem = _problem(target, coordinates, curves, options.frame_range)
        if problem is None:
            frames, values, key_index, frame_range = _read(target, coordinates, curves, options)
            # One finite sum means every value is finite; only when it is not (a NaN, or an overflow
            # of huge values) are the values looked at one by one.
            if not np.isfinite(values.sum()) and not np.isfinite(values).all():
                problem = Message(Code.OTHER, "its rotation evaluates to NaN (a curve modifier or a driver?)")
        if problem is not None:
            result.skip(problem)
            continue
        result.notes = _notes(target, curves)
        for note in result.notes:
            if note.code is Code.DRIVEN:
                report.warnings.append(Message.about(target, Code.DRIVEN, f"{target.label}: {note}"))
        result.frame_range = frame_range
        result.keys = int(len(key_index))
        result.frames_analyzed = int(len(frames))
        result.gimbal_order = mode if mode in rotmath.EULER_ORDERS else options.gimbal_order
        pending.append(_Read(result, frames, values, key_index, mode))

    yield
    if pending:
        _find_everything(pending, options)
    if progress is not None:
        progress(len(targets), len(targets))
    return report


def _at_keys(samples, key_index):
    """The samples at the keys; no copy when every sample is a key (motion capture)."""
    if len(key_index) == len(samples):
        return samples  # key_index is then 0, 1, ..., N - 1: frames are sorted and unique
    return samples[key_index]


def _concatenated(parts, width):
    """Arrays of shape (n_i, width) stacked, and the index where each one starts."""
    lengths = np.array([len(p) for p in parts], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    stacked = np.concatenate(parts) if parts else np.zeros((0, width))
    return stacked, starts, lengths


def _track_frames(frames_of_members):
    """The keyed frames of targets whose keys are concatenated into one track, strictly increasing.

    Each target's frames are shifted past the previous target's by a gap so long that the step
    across targets is a slow turn (never a discontinuity) and, to its neighbours, a hold: the
    Euler test of plausible motion then judges each target's keys by its own.
    """
    shifted, end = [], 0.0
    for frames in frames_of_members:
        offset = end - float(frames[0]) + _GAP_BETWEEN_TARGETS if shifted else 0.0
        shifted.append(frames + offset)
        end = float(shifted[-1][-1])
    return np.concatenate(shifted)


class _Read(NamedTuple):
    """One target read from Blender and waiting for the maths (see _find_everything)."""

    result: TargetAnalysis  # where the findings go
    frames: np.ndarray  # the frames analysed, shape (N,)
    values: np.ndarray  # the rotation at them in `mode`, shape (N, C)
    key_index: np.ndarray  # where the keys are among the frames, shape (K,)
    mode: str

    @property
    def key_frames(self):
        return _at_keys(self.frames, self.key_index)

    @property
    def key_values(self):
        return _at_keys(self.values, self.key_index)

    @property
    def keyed_on_every_sample(self) -> bool:
        return len(self.key_index) == len(self.frames)


class _ModeBlock(NamedTuple):
    """The targets of one rotation mode, side by side in the concatenated samples."""

    members: list  # their positions in the sorted reads
    samples: np.ndarray  # their values, concatenated, shape (sum of N, C)


def _find_everything(pending, options):
    """The maths of every target at once, batched by mode: one numpy pass per kind of finding.

    ``pending`` holds a _Read per target.
    """
    # Targets of one mode side by side (their order within a mode kept): each mode's samples are then
    # one block of the concatenated track, converted in one call (which works in cache-sized blocks).
    pending = sorted(pending, key=lambda read: read.mode)
    sample_counts = np.array([len(read.frames) for read in pending], dtype=np.int64)
    sample_starts = np.concatenate([[0], np.cumsum(sample_counts)[:-1]]).astype(np.int64)
    blocks = _mode_blocks(pending)
    found = _gimbal_of_all(pending, blocks, sample_starts, options.threshold_deg)
    _record_order_scores(pending, found)
    _record_gimbal_regions(pending, found.regions, sample_starts)
    # Key-to-key findings, all targets of one mode in one track; steps across targets are dropped.
    for mode, block in blocks.items():
        if mode == "QUATERNION" or mode in rotmath.EULER_ORDERS:
            _KeySteps(pending, block, sample_starts).record(mode)


def _mode_blocks(pending) -> dict:
    """mode -> _ModeBlock, in the order the (sorted) reads give the modes."""
    modes = [read.mode for read in pending]
    blocks = {}
    for mode in dict.fromkeys(modes):
        members = [n for n, m in enumerate(modes) if m == mode]
        blocks[mode] = _ModeBlock(members, np.concatenate([pending[n].values for n in members]))
    return blocks


def _gimbal_of_all(pending, blocks, sample_starts, threshold):
    """rotmath.gimbal_analysis of every target's samples, one track each, in one call."""
    region_orders = [read.result.gimbal_order for read in pending]
    first_mode = pending[0].mode
    if len(blocks) == 1 and first_mode in rotmath.EULER_ORDERS:
        # One Euler mode (the usual case): converted to quaternions chunk by chunk inside the analysis,
        # the same bits as through to_quaternion. The samples are finite (checked target by target).
        return rotmath.gimbal_analysis(blocks[first_mode].samples, threshold, sample_starts, region_orders,
                                       mode=first_mode)
    quaternions = [block.samples if mode == "QUATERNION" else rotmath.to_quaternion(block.samples, mode)
                   for mode, block in blocks.items()]
    # One mode needs no second copy.
    quaternions = quaternions[0] if len(quaternions) == 1 else np.concatenate(quaternions)
    return rotmath.gimbal_analysis(quaternions, threshold, sample_starts, region_orders)


def _record_order_scores(pending, found):
    """Each target's ranking of the six orders and its best order."""
    # Python floats and ints, target by target (the values float() and int() give).
    worst, in_lock, best = found.worst_margin_deg.T.tolist(), found.samples_in_lock.T.tolist(), found.best.tolist()
    for n, read in enumerate(pending):
        result = read.result
        scores = [OrderScore(order, margin, frames_in_lock)
                  for order, margin, frames_in_lock in zip(rotmath.EULER_ORDERS, worst[n], in_lock[n])]
        result.best_order = rotmath.EULER_ORDERS[best[n]]
        # A ranking reads best first: the best order (by rotmath's tie rule), then most margin.
        result.order_ranking = sorted(scores, key=lambda score: (
            score.order != result.best_order, -score.worst_margin_deg, score.frames_in_lock,
            rotmath.EULER_ORDERS.index(score.order)))
        result.gimbal_regions, result.frames_in_lock = [], 0


def _record_gimbal_regions(pending, regions, sample_starts):
    """Each region of the concatenated samples as a GimbalRegion of its target, in frames."""
    for start, end, peak, margin, segment in zip(*(part.tolist() for part in regions)):
        result, frames = pending[segment].result, pending[segment].frames
        offset = sample_starts[segment]
        result.gimbal_regions.append(GimbalRegion(float(frames[start - offset]), float(frames[end - offset]),
                                                  float(frames[peak - offset]), margin))
        result.frames_in_lock += end - start + 1


class _KeySteps:
    """The keys of one mode's targets as one track, for findings between consecutive keys."""

    def __init__(self, pending, block, sample_starts):
        self.pending, self.members = pending, block.members
        reads = [pending[n] for n in block.members]
        if all(read.keyed_on_every_sample for read in reads):
            # A key on every sample (motion capture): the keys are the samples, already concatenated.
            self.keys = block.samples
            self.key_starts = sample_starts[block.members] - sample_starts[block.members[0]]
        else:
            self.keys, self.key_starts, _ = _concatenated([read.key_values for read in reads],
                                                          reads[0].values.shape[1])
        self._key_frames = {}  # member -> its keyed frames, for the members with findings, looked up once each

    def record(self, mode):
        if len(self.keys) < 2:
            return
        if mode == "QUATERNION":
            self._record_quaternion_flips()
        else:
            self._record_euler_discontinuities(mode)

    def _owners(self, index):
        """The member that owns each key step `index` of the concatenation (its later key)."""
        return np.searchsorted(self.key_starts, index, side="right") - 1

    def _result(self, member) -> TargetAnalysis:
        return self.pending[self.members[member]].result

    def _frames_of_step(self, member, index):
        """The frames before and at key `index` of the concatenation, a key of `member` (not its first)."""
        if member not in self._key_frames:
            self._key_frames[member] = self.pending[self.members[member]].key_frames
        frames, position = self._key_frames[member], index - int(self.key_starts[member])
        return float(frames[position - 1]), float(frames[position])

    def _record_quaternion_flips(self):
        later = np.flatnonzero(rotmath.quaternion_sign_flips(self.keys))
        later = later[~np.isin(later, self.key_starts)]
        for member, index in zip(self._owners(later).tolist(), later.tolist()):
            self._result(member).quaternion_flips.append(QuaternionFlip(*self._frames_of_step(member, index)))

    def _record_euler_discontinuities(self, mode):
        found = rotmath.euler_discontinuities(self.keys, mode, _track_frames(
            [self.pending[n].key_frames for n in self.members]))
        keep = ~np.isin(found.index, self.key_starts)
        for member, index, channel, jump, branch in zip(
                self._owners(found.index[keep]).tolist(), found.index[keep].tolist(), found.channel[keep].tolist(),
                found.jump_deg[keep].tolist(), found.branch_flip[keep].tolist()):
            self._result(member).euler_discontinuities.append(EulerDiscontinuity(
                *self._frames_of_step(member, index), channel, jump, "BRANCH_FLIP" if branch else "WRAP"))
