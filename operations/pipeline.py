"""The one edit pipeline: what every editing operation does around its own plan and write.

:func:`edit_steps` is the recipe, in order:

1. **screen** every target given (``checks.screen``: validation, the targets that play the same curves,
   NLA stacks that mix them); a refused one is skipped with the reason, before anything is written;
2. **plan** each group of targets that share their curves (its first target: the others play its curves);
3. **measure before**: ``played.PlayedMotion`` of every target that may change, before the first write;
4. **snapshot** each planned target's curves and mode (``animio.snapshot_rotation``);
5. **write** each plan; a write that fails puts its target back and skips it with the error, and any other
   exception, or a stop (the generator closed between its steps), puts back every target written;
6. **review**: the edit may write again, or put back, what measured too far (simplify's tolerance);
7. **compare** what every target plays now with what it played (``PlayedMotion.compare``) and
   **report**: per target its own result with its own figure, a target that plays another's curves a
   ``report.sharer_outcomes`` copy of that one's result (``shares_with``).

A :attr:`Edit.chunked` edit runs steps 2 to 6 chunk by chunk (groups of sharers of at most :data:`CHUNK_KEYS`
keys), so that what it holds does not grow with the rig; what puts back the chunks written stays.

How an operation plugs in
-------------------------
An editing operation is a subclass of :class:`Edit` that supplies its plan and its write::

    class _FlipFix(pipeline.Edit):
        def problem_of(self, target):          # why `target` cannot be edited (a report.Message), or None
            return checks.edit_problem(target)
        def new_result(self, target):          # its (still empty) report.EditOutcome
            return FixResult.of(target)
        def plan(self, target, result):        # everything it will write, worked out; None: the result
            ...                                # says why nothing is to be done (leave_unchanged, skip)
        def write(self, plan):                 # write it (raise animio.AnimIOError to skip the target)
            ...

    @pipeline.edit_function
    def fix_quaternion_flips(targets, progress=None):
        return pipeline.run(_FlipFix(), targets, FixReport("QUATERNION_FLIPS"), progress)

Optional hooks (see :class:`Edit`): ``applies`` (a target the edit is not for is left out of the report),
``new_mode`` (a conversion's: screened for it), ``frame_range`` and ``measurement_options`` (what
``PlayedMotion`` covers and how), ``snapshot_keys`` (keys already read, to spare a read), ``batches`` and
``write_batch`` (plans planned or written together, or left out), ``measured_by_itself`` and
``own_measurement`` (targets whose motion the operation measures itself from the keys it wrote, faster),
``take_measurement`` (where the measured figure goes), ``review`` (write again or put back what measured
too far), ``finish`` (results and warnings once all is measured), ``shared_fields`` (what a sharer copies
of a result that is not DONE), ``has_curves`` and ``group_problem`` (targets without an action, groups of
sharers refused). Every public editing function is decorated with :func:`edit_function`
(tests/core/test_pipeline.py finds every public function that runs an Edit and holds that each is
registered, that curves are written only inside an Edit, and that no other module of operations/ screens,
snapshots or measures by itself).
"""

from __future__ import annotations

from typing import Callable, Iterable, Optional

from .. import animio
from . import checks
from .played import PlayedMotion
from .report import Status, TargetsReport, sharer_outcomes
from .steps import run_steps

#: Every public editing function of operations/, by qualified name ("fixes.euler_filter"): each goes
#: through this pipeline (tests/core/test_pipeline.py).
EDIT_FUNCTIONS = {}


def edit_function(function):
    """Register `function` as one of the editing operations that go through this pipeline."""
    EDIT_FUNCTIONS[f"{function.__module__.rsplit('.', 1)[-1]}.{function.__name__}"] = function
    return function


class Edit:
    """One editing operation as the pipeline runs it: its checks, its plan and its write.

    Attributes
    ----------
    new_mode : str or None
        The rotation mode the edit sets (a conversion): ``checks.screen`` screens for it.
    frame_range : (float, float) or None
        Frames the measurement covers besides the targets' keys.
    """

    new_mode: Optional[str] = None
    frame_range: Optional[tuple] = None
    #: Whether the edit calls ``progress`` itself (the pipeline then does not).
    counts_progress_itself = False
    #: Whether the pipeline may run the edit chunk by chunk (:data:`CHUNK_KEYS`): plan, :meth:`batches`,
    #: measure, write, :meth:`after_writes` and :meth:`review` each chunk of groups before the next one is
    #: planned, then :meth:`finish` once. An edit that keeps nothing of one chunk's plans that the next
    #: needs says True (and lets go of a chunk's plans in :meth:`forget`); False: every group at once.
    chunked = False

    def applies(self, target) -> bool:
        """Whether the edit is for `target` at all; one it is not for is left out of the report."""
        return True

    def problem_of(self, target):
        """Why `target` cannot be edited (a ``report.Message``), or None."""
        raise NotImplementedError

    def has_curves(self, target) -> bool:
        """Whether `target` may have curves to share (``checks.screen`` groups it); an edit that also takes
        targets without an action (the visual bake) says False for those: each is a group of its own."""
        return True

    def group_problem(self, group):
        """Why a group of targets that play the same curves (``checks.screen``'s) cannot be edited, or None:
        its asked members are skipped with it."""
        return None

    def new_result(self, target):
        """The ``report.EditOutcome`` of `target`, before anything is done."""
        raise NotImplementedError

    def plan(self, target, result):
        """Everything the edit of `target` (the first of its group) will write, or None with `result` saying
        why nothing will be (``leave_unchanged``, ``skip``)."""
        raise NotImplementedError

    def write(self, plan) -> None:
        """Write `plan`; raise ``animio.AnimIOError`` to have its target put back and skipped."""
        raise NotImplementedError

    def batches(self, plans) -> list:
        """`plans` in the batches to write together (lists of plans), in order: one each by default. A plan
        left out is not written (its result says why). Called once everything is planned, before the
        motion is measured."""
        return [[plan] for plan in plans]

    def measurement_options(self, plans) -> dict:
        """Keyword arguments of ``played.PlayedMotion`` for the targets of `plans` (``samples_per_frame``,
        ``sampled``), besides the targets and ``frame_range``."""
        return {}

    def review(self, moved, attempt) -> tuple:
        """(plans to write again, plans to put back as they were), having seen what was written play:
        `moved`, per plan whose result is DONE, (plan, the worst degrees any target of its group moved, the
        frame there);
        `attempt` counts from 1. The pipeline does both and measures again, until nothing is to be written
        again. By default nothing is, at once."""
        return (), ()

    def write_batch(self, plans):
        """Write a batch of :meth:`batches`; an ``animio.AnimIOError`` puts back and skips all of them. It may
        be a generator: the pipeline's steps then stop where it yields."""
        for plan in plans:
            self.write(plan)

    def needs_snapshot(self, plan) -> bool:
        """Whether `plan`'s target is snapshotted before its first write, to be put back on a failure or a
        stop (an edit whose one validated write changes nothing when refused, and that cannot be stopped,
        may spare that)."""
        return True

    def other_takes(self, plan) -> list:
        """(action, slot) of each take of `plan`'s target the edit writes besides its active action (a
        conversion's NLA actions): snapshotted and put back with it."""
        return []

    def after_writes(self, written) -> list:
        """Once every batch is written, before anything is measured, given (plan, the group of targets
        that play its curves) of each plan: the plans to put back as they were (their results say why)."""
        return []

    def snapshot_keys(self, plan):
        """The keys of `plan`'s target as read for the plan (``animio.RotationKeys`` with types), or None."""
        return None

    def measured_by_itself(self, plan) -> bool:
        """Whether the edit measures `plan`'s target itself (:meth:`own_measurement`), not ``PlayedMotion``."""
        return False

    def own_measurement(self, plan) -> tuple:
        """(worst degrees, frame or None) of `plan`'s target, measured by the edit after its write."""
        raise NotImplementedError

    def take_measurement(self, result, degrees, frame) -> None:
        """Put a target's measured change of the played motion in its `result`."""
        result.worst_deviation_deg, result.worst_frame = degrees, frame

    def finish(self, report) -> None:
        """Last words, once everything is written and measured, before the results get their figures
        (results of targets put back, warnings about what was measured)."""

    def forget(self, plans) -> None:
        """Once the chunk of `plans` is written and measured (a :attr:`chunked` edit's): let go of what they
        hold that :meth:`finish` and the report do not need, before the next chunk is planned."""

    #: What a target that plays the curves of a first target whose result is not DONE takes of it; None:
    #: all of it (``report.sharer_outcomes``).
    shared_fields = ("status", "reason")


class KeysEdit(Edit):
    """An edit of keyed curves that reads each target's once, with key types (``sources``: for the checks, the
    plan and the snapshot), leaves muted curves alone, and starts each result as a ``result_type``."""

    result_type = None  #: the ``report.EditOutcome`` subclass of the edit's results
    #: the targets' curves as read for the checks, ``SourcesRead(with_types=True)`` (made in ``__init__``):
    #: ``sources.take(target)`` gives a plan its target's
    sources: "SourcesRead"

    def problem_of(self, target):
        source = self.sources.read(target)
        problem = checks.edit_problem(target, keys=source.keys)
        if problem is None and animio.inspect_rotation(target, source.keys).muted_channels:
            return checks.MUTED
        return problem

    def new_result(self, target):
        return self.result_type.of(target, target.rotation_mode)


class _Planned:
    """A plan, the target it edits first and the group of targets that play its curves."""

    def __init__(self, plan, group, result):
        self.plan, self.group, self.result = plan, group, result
        self.target = group[0]


def run(edit: Edit, targets: Iterable, report: TargetsReport,
        progress: Optional[Callable[[int, int], None]] = None) -> TargetsReport:
    """Run `edit` on `targets` at once (:func:`edit_steps`) and return `report`, filled in."""
    return run_steps(edit_steps(edit, targets, report, progress))


def edit_steps(edit: Edit, targets: Iterable, report: TargetsReport,
               progress: Optional[Callable[[int, int], None]] = None):
    """The pipeline as steps (``operations.steps``): a generator that yields once everything is checked, then
    after each batch written (and where the edit's ``write_batch`` yields), and returns `report` with a
    result per target; closed early, it puts back every curve and mode it changed.

    A :attr:`Edit.chunked` edit is planned, measured, written and checked chunk by chunk (groups of sharers
    of at most :data:`CHUNK_KEYS` keys in all), so that what it holds does not grow with the rig: of a chunk
    done, only the results and the snapshots of what was written (float32, to put it back should a later
    chunk fail or be stopped) are kept.

    Progress counts every target given twice (each is checked, then written), unless the edit counts it
    itself (``Edit.counts_progress_itself``).
    """
    given = list(targets)
    position = {target: index for index, target in enumerate(given)}
    if edit.counts_progress_itself:
        progress = None
    results, groups = _screened(edit, given, report, progress)
    snapshots, worst = {}, {}
    yield  # nothing written yet
    try:
        for chunk in _chunks(edit, groups):
            batches = _batches(edit, _plans(edit, chunk, results))
            measured = _played_motion(edit, [item for batch in batches for item in batch])
            for batch in batches:
                if progress is not None:
                    progress(len(given) + position.get(batch[0].target, 0), 2 * len(given))
                for item in batch:
                    if item.target not in snapshots and edit.needs_snapshot(item.plan):
                        snapshots[item.target] = _snapshot(edit, item)
                yield from _write(edit, batch, snapshots)
                yield
            written = {id(item.plan): item for batch in batches for item in batch}.values()
            for plan in edit.after_writes([(item.plan, item.group) for item in written]):
                _put_back(snapshots, _item_of(batches, plan).target)
            worst.update(_reviewed(edit, batches, measured, snapshots))
            if edit.chunked:
                edit.forget([item.plan for item in written])
            del batches, measured, written  # (the chunk's plans and samples go before the next is planned)
            batch = item = plan = None  # (nor its last batch, item and plan, through the loops' names)
    except BaseException:  # (GeneratorExit too: a stop) put back everything written, then go on stopping
        for target in reversed(list(snapshots)):
            _put_back(snapshots, target)
        raise
    edit.finish(report)
    _report_figures(edit, groups, results, worst)
    if progress is not None:
        progress(2 * len(given), 2 * len(given))
    return report


#: A chunked edit's chunks hold groups of at most this many rotation keys in all (one group at least): its
#: plans and measurement hold some hundreds of bytes per key of a chunk, a few tens of megabytes.
CHUNK_KEYS = 1 << 17


def _chunks(edit, groups) -> list:
    """`groups` in the chunks the edit is run in, in order: all of them at once unless it is chunked."""
    if not edit.chunked:
        return [groups]
    chunks, keys = [], 0
    for group in groups:
        count = animio.rotation_key_count(group[0])
        if not chunks or keys + count > CHUNK_KEYS:
            chunks.append([])
            keys = 0
        chunks[-1].append(group)
        keys += count
    return chunks


class SourcesRead:
    """Targets' curves read when they are screened (``animio.RotationSource``), kept for their plan while
    they hold at most :data:`CHUNK_KEYS` keys in all (the first chunk's): the others are read again when
    planned, so that what screening reads does not stay for the whole rig.

    Parameters
    ----------
    source_options
        Keyword arguments of ``animio.RotationSource`` (``with_types``).
    """

    def __init__(self, **source_options):
        self.options, self.kept, self.keys = source_options, {}, 0

    def read(self, target):
        """`target`'s curves, read now (kept if there is room)."""
        source = animio.RotationSource(target, **self.options)
        count = sum(channel.key_count for channel in source.keys.channels if channel is not None)
        if self.keys + count <= CHUNK_KEYS:
            self.kept[target] = source
            self.keys += count
        return source

    def take(self, target):
        """`target`'s curves as read for screening if they were kept (no longer kept), else read again."""
        source = self.kept.pop(target, None)
        if source is not None and source.attached:
            return source
        return animio.RotationSource(target, **self.options)


def _screened(edit, given, report, progress):
    """(results by target, groups of ``checks.screen``): every target the edit is for checked, refused ones
    skipped with the reason, a result for each (those that play a group's curves unasked added)."""
    total = 2 * len(given)
    problems = {}
    for index, target in enumerate(given):
        if progress is not None:
            progress(index, total)
        if edit.applies(target):
            problems[target] = edit.problem_of(target)
    results = {target: edit.new_result(target) for target in problems}
    report.results.extend(results.values())
    alone = [target for target in problems if not edit.has_curves(target)]
    groups, refused, report.warnings = checks.screen([target for target in problems if target not in alone],
                                                     problems.__getitem__, new_mode=edit.new_mode)
    for target in alone:  # (no action: nothing shares its curves)
        if problems[target] is None:
            groups.append([target])
        else:
            refused.append((target, problems[target]))
    for target, problem in refused:
        results[target].skip(problem)
    kept = []
    for group in groups:
        problem = edit.group_problem(group)
        if problem is not None:
            for member in group:
                if member in results:
                    results[member].skip(problem)
            continue
        kept.append(group)
        for member in group:
            if member not in results:  # plays the same curves without being asked: changes with them
                results[member] = edit.new_result(member)
                report.results.append(results[member])
    return results, kept


def _plans(edit, groups, results) -> list:
    planned = []
    for group in groups:
        plan = edit.plan(group[0], results[group[0]])
        if plan is not None:
            planned.append(_Planned(plan, group, results[group[0]]))
    return planned


def _batches(edit, planned) -> list:
    """The edit's batches of `planned` (lists of _Planned), the plans it leaves out dropped."""
    item_of = {id(item.plan): item for item in planned}
    return [[item_of[id(plan)] for plan in batch] for batch in edit.batches([item.plan for item in planned])]


def _played_motion(edit, items) -> Optional[PlayedMotion]:
    """What every target that may change plays now, but those the edit measures itself."""
    targets = [member for item in items for member in item.group
               if not (member is item.target and edit.measured_by_itself(item.plan))]
    if not targets:
        return None
    return PlayedMotion(targets, edit.frame_range, **edit.measurement_options([item.plan for item in items]))


def _snapshot(edit, item) -> list:
    """What puts the target of `item` back: (action, slot, ``animio.RotationSnapshot``) of its active
    action (None, None) and of each other take the edit writes (``Edit.other_takes``)."""
    target = item.target
    found = [(None, None, animio.snapshot_rotation(target, edit.snapshot_keys(item.plan)))]
    for action, slot in edit.other_takes(item.plan):
        with animio.action_compat.action_assigned(target.owner, action, slot):
            found.append((action, slot, animio.snapshot_rotation(target)))
    return found


def _put_back(snapshots, target) -> None:
    """Put back every take of `target` as its snapshots say (if it has any); the active one last (it sets
    the mode)."""
    found = snapshots.get(target)
    if found is None:
        return
    for action, slot, snapshot in found[1:]:
        with animio.action_compat.action_assigned(target.owner, action, slot):
            animio.restore_rotation(snapshot)
    animio.restore_rotation(found[0][2])


def _item_of(batches, plan):
    return next(item for batch in batches for item in batch if item.plan is plan)


def _write(edit, batch, snapshots):
    """Write one batch (in the steps of a ``write_batch`` that yields); one that Blender refuses (checked
    before, so only a surprise) is put back and skipped."""
    try:
        steps = edit.write_batch([item.plan for item in batch])
        if steps is not None:
            yield from steps
    except animio.AnimIOError as error:
        for item in batch:
            _put_back(snapshots, item.target)
            item.result.skip(f"{error}; nothing of it was changed")


def _reviewed(edit, batches, measured, snapshots) -> dict:
    """Per target, (worst degrees, frame) it moved, once the edit is content with what it wrote
    (:meth:`Edit.review`: plans written again, plans put back as they were)."""
    items = [item for batch in batches for item in batch]
    for attempt in range(1, _MAX_REVIEWS + 1):
        worst = measured.compare() if measured is not None else {}
        for item in items:
            if item.result.status is Status.DONE and edit.measured_by_itself(item.plan):
                worst[item.target] = edit.own_measurement(item.plan)
        moved = [(item.plan, *max((worst[member] for member in item.group), key=lambda found: found[0]))
                 for item in items if item.result.status is Status.DONE]
        again, put_back = edit.review(moved, attempt)
        for plan in put_back:
            _put_back(snapshots, _item_of(batches, plan).target)
        if not again:
            return worst
        for plan in again:
            for _ in _write(edit, [_item_of(batches, plan)], snapshots):
                pass
    raise RuntimeError(f"an edit reviewed its writes {_MAX_REVIEWS} times")


# An edit that keeps asking to write again (a bug) stops here.
_MAX_REVIEWS = 20


def _report_figures(edit, groups, results, worst) -> None:
    """Each changed target's own measured change; a sharer's result what it shares of its group's first
    (once that one has its figure)."""
    for first, *sharers in groups:
        if results[first].status is Status.DONE:
            edit.take_measurement(results[first], *worst[first])
        for member in sharers:
            _share(edit, results[first], results[member], member)
            if results[member].status is Status.DONE:
                edit.take_measurement(results[member], *worst[member])


def _share(edit, first, result, member) -> None:
    """Make `member`'s `result` what it shares of `first`'s (the curves it plays are `first`'s)."""
    if first.status is not Status.DONE and edit.shared_fields is not None:
        for name in edit.shared_fields:
            setattr(result, name, getattr(first, name))
        return
    shared = sharer_outcomes(first, [member])[0]
    result.__dict__.update(shared.__dict__)  # (in place: the report lists this result where it was asked for)


def fill_in(result, outcome) -> None:
    """Make the pipeline's `result` of a target the `outcome` an operation worked out for it (same target)."""
    result.__dict__.update(outcome.__dict__)
