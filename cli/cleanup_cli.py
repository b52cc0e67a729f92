# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor cleanup FILE -o OUT.blend`: fix sign flips, Euler filter, smooth (with --smooth HZ),
then simplify; the report has each step's entries."""

from . import arguments, simplify_cli
from .edits import edited_file_report, fidelity_entries, keys_entries, opened_for_edit
from .errors import UsageError
from .safe_points import progress
from .tables import keys_table, said


def add_arguments(sub):
    """Simplify's arguments, and --smooth HZ for the optional smooth step."""
    arguments.edited_file(sub)
    arguments.tolerance(sub)
    arguments.keep_selected(sub)
    arguments.all_actions(sub)
    arguments.for_export(sub)
    sub.add_argument("--smooth", type=float, default=None, metavar="HZ",
                     help="also smooth the rotations at this cutoff before simplifying (smooth's default order "
                          "and cap; default: no smoothing)")
    arguments.edit_options(sub)


def run(args):
    from ..operations import cleanup, simplify, smooth

    out, targets, known = opened_for_edit(args)
    smoothing = None if args.smooth is None else smooth.SmoothOptions(cutoff_hz=args.smooth,
                                                                      keep_selected=args.keep_selected)
    try:
        result = cleanup.clean_up(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected,
                                                                    args.all_actions),
                                  progress=progress(args), smooth_options=smoothing)
    except ValueError as error:  # (a smooth step's cutoff the frame rate cannot have)
        raise UsageError(f"{args.file}: {error}") from None
    steps, entries = {}, []
    for name, report in result.steps:
        said(args, report, name)
        step_entries = _step_entries(name, report, known)
        steps[name] = {"summary": report.summary(), "targets": step_entries}
        entries.extend(step_entries)
    keys_table([e for e in steps["simplify"]["targets"] if e["status"] == "simplified"])
    report, status = edited_file_report(args, out, entries, bool(result.changed), result.takes_left_alone,
                                        changed_results=result.changed,
                                        problems_fixed=sum(e.get("problems_fixed", 0) for e in entries),
                                        simplified=len(result.step("simplify").simplified))
    report["files"][0]["steps"] = steps
    return report, status


def _step_entries(name, report, known):
    """The entries of one step: the simplify's with keys, a fix's with what it fixed."""
    if name == "simplify":
        entries = simplify_cli.entries_of(report.results, known)
    elif name == "smooth":
        entries = keys_entries(report.results, known)
    else:
        entries = fidelity_entries(report.results, known)
        for entry, item in zip(entries, report.results):
            if item.action is not None:
                entry["action"] = item.action
            entry.update({"problems_fixed": item.problems_fixed, "keys_changed": item.keys_changed})
    for entry in entries:
        entry["step"] = name
    return entries
