"""Every take of the targets, one pass each, for the edits that work on one action at a time.

A target's takes are its active action, the actions of its NLA strips and the unused actions made for
it (``animio.action_compat.takes_of``: an FBX or glTF file's other animations). An edit asked for every
take runs once on the active actions, then once per other take with that take assigned for the pass
(the targets' curves are then the take's), and reports each take's targets as rows of their own. Asked
for the active actions only, it says how many other takes it left alone; asked for all, which takes it
left alone because they are no object's or could be several objects' (``checks.takes_left_alone``).
"""

from __future__ import annotations

from typing import Callable, Iterable

from .. import animio
from . import checks


def _keyed_in_active_action(targets) -> list:
    """The targets whose rotation has curves in their active action."""
    paths_of = {}
    for target in targets:
        if target.owner not in paths_of:
            fcurves = animio.action_compat.fcurves_of(target.owner)
            paths_of[target.owner] = {fcurve.data_path for fcurve in (fcurves or ())}
    return [target for target in targets
            if any(target.data_path(prop) in paths_of[target.owner] for prop in animio.ROTATION_PROPERTIES)]


def take_passes(targets: Iterable, all_takes: bool, file_takes=None):
    """(action name, targets) of each pass: None and the targets first (with `all_takes`, those whose
    active action animates them), then with `all_takes` each other take of their owners, assigned
    while its pass runs (the generator puts the active action back when it goes on or is closed), with
    the targets it animates. Takes that could be several objects' are left out (`file_takes`, an
    ``animio.TakesInFile``: ``checks.ambiguous_takes``)."""
    targets = list(targets)
    if not all_takes:
        yield None, targets
        return
    yield None, _keyed_in_active_action(targets)
    ambiguous = checks.ambiguous_takes(file_takes or animio.takes_in_file())
    owned = {}
    for target in targets:
        owned.setdefault(target.owner, []).append(target)
    for owner, of_owner in owned.items():
        paths = [target.data_path(prop) for target in of_owner for prop in animio.ROTATION_PROPERTIES]
        for take in animio.action_compat.takes_of(owner, paths):
            if take.kind == animio.action_compat.TAKE_ACTIVE or checks.take_key(take.action, take.slot) in ambiguous:
                continue
            with animio.action_compat.action_assigned(owner, take.action, take.slot):
                yield take.action.name, _keyed_in_active_action(of_owner)


def over_takes(run: Callable, targets: Iterable, all_takes: bool):
    """`run(targets)` (a library call that returns a ``report.TargetsReport``) once per take pass
    (:func:`take_passes`), as one report of the same kind: every pass's results (those of a take other
    than the active action with ``action`` set to its name) and warnings, and the takes left alone."""
    targets = list(targets)
    file_takes = animio.takes_in_file() if all_takes else None
    merged = None
    for action_name, pass_targets in take_passes(targets, all_takes, file_takes):
        report = run(pass_targets)
        if action_name is not None:
            for result in report.results:
                result.action = action_name
        if merged is None:
            merged = report
        else:
            merged.results.extend(report.results)
            merged.warnings.extend(report.warnings)
    merged.takes_left_alone = checks.takes_left_alone(targets, all_takes, file_takes)
    return merged


def over_other_takes(run: Callable, targets: Iterable) -> list:
    """``[(take name, run(targets))]`` for each take of the targets other than their active actions
    (:func:`take_passes` with every take, its first pass left out), each assigned while it runs: what
    an analysis of the active actions adds to cover every take, as --all-actions does."""
    passes = take_passes(list(targets), True)
    next(passes)  # the active actions: the caller's own run
    return [(name, run(pass_targets)) for name, pass_targets in passes if pass_targets]
