"""Simplify: as few rotation keys as the motion needs, within a tolerance in degrees.

The library function behind the ``rotation_doctor.simplify`` operator and the batch front end. Each
target keeps its rotation mode and its curves' values (extra turns, a quaternion's signs); only keys
go. Per target:

1. the rotation is sampled as the conversion samples it (every frame and half frame of its keyed
   range and every key, refined wherever it turns further than ``keyplan.MAX_SAMPLE_TURN_DEG`` between
   two samples; the scene's range too where a curve extrapolates linearly);
2. keys start at the first and last keyed frames (and, when asked, at every frame with a selected key:
   contact poses), each with Bezier handles along the original's own slopes there (``keyplan.key_slopes``,
   ``conversion.bezier_channels``);
3. the written curves are evaluated in memory exactly as Blender will hold them, compared with the
   original at every sample (the envelope: peaks between samples estimated; on Euler curves a sample
   whose first-order angle, with a bound on what it leaves out, is well within the tolerance takes
   that estimate, every other is measured exactly: ``KeyFit._deviation``), and a key is added in
   each interval beyond the tolerance (at the worst of the original's key frames there, else at its
   worst sample), until none is; then every other key is tried without it, and dropped where its two
   neighbours still hold the tolerance (a key found needed is tried again only once a key near it
   changed); a target whose rotation hardly moves is tried with its kept keys alone first. After the
   first evaluation, each step evaluates only the segments whose curves its keys changed (a segment's
   curve depends on its two keys and one more on each side); the targets of a mode are planned in
   chunks of a bounded number of samples, all of a chunk in one pass (so memory stays bounded);
4. the keys are written once, and what the scene now plays is measured against what it played before
   (``played.PlayedMotion``, through Blender's ``frame_set`` where NLA strips play): a target whose
   measured worst is above the tolerance is planned again with a tighter one, or put back as it was.

With a tolerance at bone tips (``SimplifyOptions.tolerance_cm``), ``tip_tolerance`` gives each bone the
angle of step 3 from its reach and, after step 4, measures how far every head and tail moved through its
chain: the bones above one that moved too far are planned again tighter, or put back.

Checks are the other edits' (``checks.screen``): bad keys, linked or driven curves, modifiers, sharing
and NLA mixing refuse a target before anything is written.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from .. import animio
from . import pipeline, played, takes, tip_tolerance
from .keyfit import KeyFit
from .report import DEFAULT_TOLERANCE_DEG, EditReport, KeyedOutcome, Status, TargetsReport, plural
from ..curvemath import keyplan

# A target whose measured worst is above the tolerance is planned again at most this many times.
_MAX_RETRIES = 2
# Dense keys (motion capture) wiggle between half frames: the plan looks at every quarter frame, and so
# does the measurement of what the scene plays afterwards (a target over the tolerance there is planned
# again with a tighter one).
_SAMPLES_PER_FRAME = 4
_MEASURED_SAMPLES_PER_FRAME = 4
# Refinement starts from an original key about every this many frames.
_START_SPACING_FRAMES = 4.0
# Targets are planned together in chunks of at most this many samples (all targets' together): the
# arithmetic runs on a whole chunk at once (why it is fast), and what it holds stays bounded whatever the
# size of the rig (each sample of a chunk costs several hundred bytes while it is planned).
_CHUNK_SAMPLES = 1 << 15
# Keys are planned to this share of the tolerance: what Blender plays between the samples, and the
# float32 keys it stores, may differ from the plan by a little (measured afterwards).
_PLANNING_SHARE = 0.95


@dataclass(frozen=True)
class SimplifyOptions:
    """How far the simplified motion may stray, and which keys must stay.

    Attributes
    ----------
    tolerance_deg : float
        The largest angle between the rotation played before and after, at any time.
    keep_selected : bool
        Keep a key (its frame and pose) wherever any rotation channel has a selected key.
    all_takes : bool
        Every take of each target (``takes``: its NLA strips' actions and unused actions made for it
        too), each with rows of its own; False: the active actions (the report counts the others).
    tolerance_cm : float or None
        The tolerance at bone tips instead (``tip_tolerance``): no bone's head or tail moves further than
        this many centimetres in the scene, through its chain, at any time; objects, and bones the chain
        cannot pose as Blender does (constraints, drivers), keep ``tolerance_deg``. None: degrees.
    """

    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    keep_selected: bool = False
    all_takes: bool = False
    tolerance_cm: Optional[float] = None

    def validate(self):
        if not (np.isfinite(self.tolerance_deg) and self.tolerance_deg > 0):
            raise ValueError(f"the tolerance must be a positive number of degrees, got {self.tolerance_deg}")
        if self.tolerance_cm is not None and not (np.isfinite(self.tolerance_cm) and self.tolerance_cm > 0):
            raise ValueError(f"the tip tolerance must be a positive number of centimetres, got {self.tolerance_cm}")


@dataclass
class SimplifyResult(KeyedOutcome):
    """What simplify did to one target: a ``report.KeyedOutcome`` (status DONE, simplified, UNCHANGED
    when no key could go, or SKIPPED; the worst measured on what the scene plays, at any time), and

    Attributes
    ----------
    kept_selected : int
        Keys kept because they were selected.
    worst_tip_cm, worst_tip_frame : float or None
        With a tip tolerance, a bone's: how far its head or tail moved (cm), at any time, and where (its
        own rotation and those above it); None where not measured.
    """

    done_word = "simplified"

    kept_selected: int = 0
    _: KW_ONLY
    keys_before: int = 0
    worst_tip_cm: Optional[float] = None
    worst_tip_frame: Optional[float] = None


@dataclass
class SimplifyReport(TargetsReport, EditReport):
    """The outcome of one simplify run: the options, a result per target (``simplified``, ``unchanged``,
    ``skipped`` by status) and warnings (sharers changed with a target, refusals because of drivers); with a
    tip tolerance, the worst any bone's head or tail moved (cm), where and on which bone."""

    options: SimplifyOptions
    worst_tip_cm: Optional[float] = None
    worst_tip_frame: Optional[float] = None
    worst_tip_label: Optional[str] = None

    nothing_done = "Nothing simplified"
    simplified = property(lambda self: self.done)

    def nothing_to_do_summary(self, unchanged) -> str:
        return f"No key could go on {plural(len(unchanged), 'target')}"

    def done_summary(self, done) -> str:
        before, after = sum(r.keys_before for r in done), sum(r.keys_after for r in done)
        worst = self.worst
        takes = len({r.action for r in done})
        in_takes = f" in {takes} takes" if takes > 1 else ""
        line = (f"Simplified {plural(len({r.label for r in done}), 'target')}{in_takes}: {before} keyed frames to {after} "
                f"({100.0 * after / max(before, 1):.1f}%), worst {worst.worst_deviation_deg:.3g}°{worst.where()}")
        if self.options.tolerance_cm is None:
            return line + f" (tolerance {self.options.tolerance_deg:g}°)"
        if self.worst_tip_cm is None:
            return line + f" (tolerance {self.options.tolerance_deg:g}°: no bone tip measured)"
        return line + tip_tolerance.tips_summary(self.worst_tip_cm, self.worst_tip_frame, self.worst_tip_label,
                                                 self.options.tolerance_cm)


def _selected_frames(keys) -> np.ndarray:
    """Frames with a selected key in any channel, sorted (keys read with types)."""
    frames = [channel.frames[channel.selected] for channel in keys.channels
              if channel is not None and channel.key_count and channel.selected is not None]
    return np.unique(np.concatenate(frames)) if frames else np.zeros(0)


def _plan_in_chunks(jobs) -> None:
    """Plan `jobs` together by mode and sample frames, in chunks of at most ``_CHUNK_SAMPLES`` samples (one
    job at least), one chunk after another: the arithmetic runs on a whole chunk at once."""
    groups = {}
    for job in jobs:
        alone = id(job) if job.linear_extrapolation else None  # (its samples reach beyond its keys)
        groups.setdefault((job.from_mode, len(job.frames), job.frames.tobytes(), alone), []).append(job)
    for group in groups.values():
        size = max(1, _CHUNK_SAMPLES // max(len(group[0].frames), 1))
        for start in range(0, len(group), size):
            _plan_chunk(group[start:start + size])


def _plan_chunk(jobs) -> None:
    """Plan the keys of `jobs` (sampled on the same frames) together, and keep of the plan only what each
    writes (``channels``) and its original's rotation at the samples (``before``, for the measurement):
    the chunk's arrays go with it."""
    fit = KeyFit.from_sources(jobs)
    fit.run(range(len(jobs)))
    for b, job in enumerate(jobs):
        job.channels = fit.channels(b, job.key_index)
        job.stored = None  # (a plan again evaluates the original's curves, as read, on the same frames)
        if job.before is None:
            job.before = np.ascontiguousarray(fit.before[:, b])


class _SimplifyJob:
    """One target: its original curves (read once), its samples (as stored, and as rotations once planned),
    and its keys (``channels``: the curves to write, once planned)."""

    def __init__(self, target, source, options: SimplifyOptions):
        self.target, self.source = target, source
        self.from_mode = source.mode  # (_Simplify.batches plans the jobs of one mode together)
        self.keyed = source.keyed_frames
        self.linear_extrapolation = source.keys.has_linear_extrapolation
        # The scene plays the extrapolated motion of linear curves (and their NLA strips'): kept too.
        scene_range = animio.played_frame_range([target]) if self.linear_extrapolation else None
        frames, self.stored = played.grid_for(source, scene_range, samples_per_frame=_SAMPLES_PER_FRAME)
        source.forget_evaluator()  # (each chunk evaluates its sources together: what one holds goes with it)
        self.selected = _selected_frames(source.keys) if options.keep_selected else np.zeros(0)
        self.tolerance_deg = _PLANNING_SHARE * options.tolerance_deg
        self.angle_limit_deg = options.tolerance_deg  # (a bone held at its tips: by them, not an angle)
        self.before = self.channels = None
        self.sample_at(frames)

    def sample_at(self, frames):
        """Plan on these sample frames: the keys to keep, where to start, which samples are key frames."""
        self.frames = frames
        kept = [self.keyed[0], self.keyed[-1]]
        self.protected = np.union1d(keyplan.indices_of(frames, kept),
                                    keyplan.indices_of(frames, self.selected))
        self.key_index = self.start_keys()
        self.is_key_sample = np.zeros(len(frames), dtype=bool)
        self.is_key_sample[keyplan.indices_of(frames, self.keyed)] = True


    def start_keys(self):
        """Where refinement starts: the kept keys and an original key every few frames (refinement then
        needs a few passes, not one per doubling of the keys; dropping takes out those not needed)."""
        gap = np.median(np.diff(self.keyed)) if len(self.keyed) > 1 else 1.0
        every = max(1, int(round(_START_SPACING_FRAMES / max(gap, 1e-6))))
        return np.union1d(self.protected, keyplan.indices_of(self.frames, self.keyed[::every]))


@pipeline.edit_function
def simplify_targets(targets: Iterable, options: SimplifyOptions = SimplifyOptions(),
                     progress: Optional[Callable[[int, int], None]] = None) -> SimplifyReport:
    """Reduce each target's rotation keys (animio.RotationTarget's) to as few as keep the played motion
    within ``options.tolerance_deg``; `progress(done, total)` hears how far it got. Returns a
    SimplifyReport.

    Every target is checked before the first write (``checks.screen``: bad keys, linked, driven or
    modified curves, sharing and NLA mixing); targets that play the same curves change together. The
    mode, the first and last keys and (with ``keep_selected``) the selected keys' frames and poses are
    kept. The report's worst is measured on what the scene plays (``played.PlayedMotion``), never above
    the tolerance: a target that would exceed it is planned again, or left as it was. With
    ``options.all_takes`` every take of the targets is simplified in a pass of its own (``takes``).
    """
    options.validate()
    return takes.over_takes(lambda pass_targets: _simplify_pass(pass_targets, options, progress), targets,
                            options.all_takes)


def _simplify_pass(targets, options, progress) -> SimplifyReport:
    """:func:`simplify_targets` on the targets' active actions."""
    return pipeline.run(_Simplify(options), targets, SimplifyReport(options), progress)


class _Simplify(pipeline.KeysEdit):
    """Simplify as the edit pipeline runs it: a ``_SimplifyJob`` per target, planned together by mode and sample
    frames in bounded chunks (``KeyFit``), written where keys can go, and planned again tighter where what the scene plays
    went beyond the tolerance (or put back as it was, so that the report never exceeds it)."""

    shared_fields = ("status", "reason", "keys_before", "keys_after", "kept_selected")
    result_type = SimplifyResult

    @property
    def chunked(self) -> bool:
        # A tip tolerance plans and measures each armature's chains whole: its bones are not split in chunks.
        return self.options.tolerance_cm is None

    def __init__(self, options):
        self.options = options
        # each target's curves, read for the checks (the first chunk's kept for the plan and a snapshot)
        self.sources = pipeline.SourcesRead(with_types=True)
        self.jobs, self.results = [], {}  # (the chunk's)
        self.written, self.reviewed = set(), []
        self.tips = None  # with a tip tolerance: the tip_tolerance.JobsTips of the bones planned

    def plan(self, target, result):
        job = _SimplifyJob(target, self.sources.take(target), self.options)
        result.keys_before, result.kept_selected = len(job.keyed), len(job.selected)
        self.jobs.append(job)
        self.results[target] = result
        return job

    def batches(self, jobs) -> list:
        if self.options.tolerance_cm is not None:
            self._give_tip_budgets(jobs)
        _plan_in_chunks(jobs)
        self.reviewed = [job for job in jobs if len(job.key_index) < len(job.keyed)]  # only those lose keys
        return [[job] for job in self.reviewed]

    def measurement_options(self, jobs) -> dict:
        # The planned targets' originals were sampled as the measurement samples them: not sampled twice.
        sampled = {}
        if _MEASURED_SAMPLES_PER_FRAME == _SAMPLES_PER_FRAME:
            for job in jobs:
                if not job.linear_extrapolation and not animio.plays_through_nla(job.target.owner):
                    sampled[job.target] = (job.source, job.frames, job.before)
        return {"samples_per_frame": _MEASURED_SAMPLES_PER_FRAME, "sampled": sampled}

    def snapshot_keys(self, job):
        return job.source.keys

    def write(self, job) -> None:
        if job.source.attached:  # the chunk's original curves are rewritten from here on
            for each in self.jobs:
                each.source.detach()
        self.written.add(job.target)
        animio.write_rotation_channels(job.target, job.from_mode, job.channels, set_mode=False,
                                       remove_other_modes=False,
                                       extrapolation="LINEAR" if job.linear_extrapolation else None)

    def _give_tip_budgets(self, jobs) -> None:
        """Plan each bone held at its tips within its angle budget (``tip_tolerance``), its armature's tips
        posed before anything is written; the others keep the angle tolerance (a warning says which)."""
        import bpy  # only here: the module's pure parts stay importable without Blender

        self.tips = tip_tolerance.JobsTips(jobs, self.options.tolerance_cm, bpy.context.scene)
        for job, budget in self.tips.budgets():
            job.tolerance_deg = _PLANNING_SHARE * budget
            job.angle_limit_deg = np.inf

    def _written_jobs(self) -> set:
        return {id(job) for job in self.jobs if job.target in self.written}

    def _tightening(self, moved) -> dict:
        """id(job) -> the factor its tolerance needs (below 1): an angle beyond its limit, or (with a tip
        tolerance) a head or tail below it that moved too far."""
        factors = {id(job): 0.9 * job.angle_limit_deg / degrees for job, degrees, _ in moved
                   if degrees > job.angle_limit_deg}
        if self.tips is not None:
            for key, factor in self.tips.measure(self._written_jobs()).items():
                factors[key] = min(factors.get(key, 1.0), factor)
        return factors

    def review(self, moved, attempt) -> tuple:
        factors = self._tightening(moved)
        over = [(job, factors[id(job)]) for job in self.reviewed if id(job) in factors]
        if not over:
            return (), ()
        if attempt > _MAX_RETRIES:  # put back as it was: the report never exceeds the tolerance
            return (), self._put_back([job for job, _ in over])
        # Plan those again, tighter by how far they went over (what Blender plays decides).
        for job, factor in over:
            job.tolerance_deg *= factor
            job.key_index = job.start_keys()
        _plan_in_chunks([job for job, _ in over])
        # No key can go at the tighter tolerance: put back as it was.
        stuck = self._put_back([job for job, _ in over if len(job.key_index) >= len(job.keyed)])
        self.reviewed = [job for job, _ in over if job not in stuck]
        return self.reviewed, stuck

    def _put_back(self, jobs) -> list:
        self.written.difference_update(job.target for job in jobs)
        return jobs

    def forget(self, jobs) -> None:
        self.finish(None)  # (the chunk's results are final)
        self.jobs, self.reviewed = [], []

    def _tip_figures(self, report) -> None:
        """The tips' figures, as the curves now are: each measured bone's in its result, the worst of any
        bone in the report."""
        if self.tips is not None:
            self.tips.measure(self._written_jobs())  # (as the curves are now: some may have been put back)
            self.tips.figures(report, lambda job: self.results[job.target])

    def finish(self, report) -> None:
        if report is not None:  # (None: a chunk's results made final; a tip tolerance is never chunked)
            self._tip_figures(report)
        for job in self.jobs:
            result = self.results[job.target]
            if result.status is Status.DONE and job.target not in self.written:
                result.leave_unchanged("every key is needed to hold the tolerance"
                                       if len(job.key_index) >= len(job.keyed)
                                       else "no simpler curves held the tolerance as Blender plays them")
            result.keys_after = len(job.key_index) if result.status is Status.DONE else result.keys_before
