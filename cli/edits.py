# SPDX-License-Identifier: GPL-3.0-or-later
"""What every subcommand that edits one file shares.

Its options dataclass through :func:`validated` (before anything is loaded; the outputs were checked
already), ``loading.load`` and ``targets.select_targets`` (or :func:`opened_for_edit`), the library
function with ``progress=safe_points.progress(args)`` (a safe point for signals), entries with status
and reason for every target (:func:`fidelity_entries`, :func:`keys_entries`), a table
(``tables``), warnings (``tables.warn``), and :func:`edited_file_report`, which stages the output;
``main`` writes the JSON and renames both into place.
"""

from ..operations.report import Status
from .errors import UsageError
from .export_check_cli import ready_for_export, warn_of_export
from .exit_codes import EXIT_FINDINGS, EXIT_OK
from .loading import load
from .reports import new_report, summarize
from .staging import output_path
from .targets import PYTHON_DRIVER_REASON, identities, identity_of, name_matches, select_targets


def validated(options):
    """The options, checked by the same validation the operators use; bad ones are a usage error."""
    try:
        options.validate()
    except ValueError as error:
        raise UsageError(str(error)) from None
    return options


def opened_for_edit(args, constrained=False):
    """Check the tolerance, load the file; (output path, targets, their report identities).
    `constrained`: the targets are what constraints move (``visualbake.constrained_targets``)."""
    import bpy

    from ..operations import visualbake

    if not args.tolerance > 0:
        raise UsageError("--tolerance must be positive")
    out = output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = ([t for t in visualbake.constrained_targets(bpy.data.objects)
                if name_matches(t, args.objects, args.bones)] if constrained
               else select_targets(args.objects, args.bones))
    return out, targets, identities(targets)


def edited_file_report(args, out, entries, changed, takes_left_alone=(), changed_results=None, **counts):
    """The end of a command that edits one file: stage `out` and build the report.

    `-o` always gets its file (an unchanged copy when nothing changed); `--in-place` leaves an
    unchanged input alone. `counts` go into the summary after the target count, in that order.
    `takes_left_alone` (``report.TakeLeftAlone``'s) are listed in the file's entry, each with why.
    `changed_results`: the edit's results that changed a target, for --for-export (the file entry's
    "export": ``export_check_cli.ready_for_export``), run before the file is staged.
    """
    export, fixed = ready_for_export(args, changed_results) if changed_results is not None else (None, False)
    changed = changed or fixed
    written = not (args.in_place and not changed)
    if written:
        note = "" if changed else " (an unchanged copy: nothing needed a change)"
        args.outputs.stage_blend(out, note, getattr(args, "verbose", False))
    file_entry = {"path": str(args.file), "output": str(out) if written else None, "changed": bool(changed),
                  "targets": entries}
    if getattr(args, "file_warnings", None):
        file_entry["warnings"] = args.file_warnings
    if takes_left_alone:
        file_entry["takes_left_alone"] = takes_as_json(takes_left_alone)
    if export is not None:
        file_entry["export"] = export
    else:
        warn_of_export(file_entry, changed)  # the file keeps glTF export settings: say to check it
    report = new_report([file_entry], args.command)
    report["summary"] = summarize(args.command, report["files"], counts)
    return report, (EXIT_FINDINGS if args.strict and report["summary"]["skipped"] else EXIT_OK)


def failed_file_report(args, error):
    """The report of a one-file command whose file could not be read: the error, and nothing written."""
    files = [{"path": str(error.path), "error": error.reason, "targets": []}]
    report = new_report(files, args.command)
    report["summary"] = summarize(args.command, files)
    return report


def takes_as_json(takes):
    return [{"action": take.action, "reason": take.reason} for take in takes]


def takes_left_alone(targets, all_actions):
    """The takes a run over `targets` leaves alone (``report.TakeLeftAlone``'s): the other takes, or
    with --all-actions those of no object or of several."""
    from .. import animio
    from ..operations import checks

    return checks.takes_left_alone(targets, all_actions, animio.takes_in_file() if all_actions else None)


def take_passes(targets, all_actions):
    """(action name, targets) per pass: the active actions (name None), then with --all-actions every
    other take of the targets' objects (NLA strip actions, unused actions such as an FBX file's other
    takes), each assigned for its pass (``takes.take_passes``)."""
    from ..operations import takes

    return takes.take_passes(targets, all_actions)


def pass_label(action_name, args, step=None):
    """What a progress count is of when a command makes several passes, or None for a single one."""
    take = (action_name or "active actions") if getattr(args, "all_actions", False) else None
    return ", ".join(part for part in (take, step) if part) or None


def fidelity_entries(results, identities, python_driven_names=(), action_name=None):
    """The report entries of an edit's results (``report.EditOutcome``'s): who, status, reason, the
    worst, and whose curves it plays. `action_name`: the take of the pass (None: the active actions)."""
    entries = []
    for item in results:
        entry = identity_of(item, identities)
        if action_name is not None:
            entry["action"] = action_name
        reason = item.reason
        if item.status is Status.SKIPPED and item.names in python_driven_names:
            reason = PYTHON_DRIVER_REASON
        entry.update({"status": item.status_word, "reason": reason,
                      "worst_deviation_deg": item.worst_deviation_deg, "worst_frame": item.worst_frame,
                      "shares_with": item.shares_with})
        entries.append(entry)
    return entries


def keys_entries(results, identities):
    """:func:`fidelity_entries` with each target's mode and key counts (``report.KeyedOutcome``'s)."""
    entries = fidelity_entries(results, identities)
    for entry, item in zip(entries, results):
        if item.action is not None:  # a take other than the active action (--all-actions)
            entry["action"] = item.action
        entry.update({"rotation_mode": item.mode, "keys": item.keys_after})
        if item.keys_before is not None:  # (the visual bake replaces the keys: it does not count them)
            entry["keys_before"] = item.keys_before
    return entries


def tip_figures(report, result) -> None:
    """With a tip tolerance, the JSON report's worst tip drift (cm, frame, target) of a library report."""
    if result.worst_tip_cm is not None:
        report["files"][0]["worst_tip"] = {"cm": result.worst_tip_cm, "frame": result.worst_tip_frame,
                                           "target": result.worst_tip_label}
