# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor simplify FILE -o OUT.blend`: keep as few rotation keys as hold the motion within a
tolerance (degrees, or centimetres at bone tips with --tolerance-cm)."""

from . import arguments
from .edits import edited_file_report, keys_entries, opened_for_edit, tip_figures, validated
from .safe_points import progress
from .tables import keys_table, said


def add_arguments(sub):
    arguments.keys_edit(sub)
    arguments.tip_tolerance(sub, "objects, and bones with constraints or drivers, keep --tolerance")


def run(args):
    from ..operations import simplify

    options = simplify.SimplifyOptions(args.tolerance, args.keep_selected, args.all_actions,
                                       tolerance_cm=args.tolerance_cm)
    if options.tolerance_cm is not None:  # (before anything is loaded)
        validated(options)
    out, targets, known = opened_for_edit(args)
    result = simplify.simplify_targets(targets, options, progress=progress(args))
    said(args, result)
    entries = entries_of(result.results, known)
    keys_table(entries)
    report, status = edited_file_report(args, out, entries, bool(result.simplified), result.takes_left_alone,
                                        changed_results=result.simplified, simplified=len(result.simplified))
    tip_figures(report, result)
    return report, status


def entries_of(results, known):
    """The report entries of a simplify's results: keys, the selected keys kept (--keep-selected) and, with
    --tolerance-cm, how far each bone's head or tail moved."""
    entries = keys_entries(results, known)
    for entry, item in zip(entries, results):
        entry["kept_selected"] = item.kept_selected
        if item.worst_tip_cm is not None:
            entry["worst_tip_cm"], entry["worst_tip_frame"] = item.worst_tip_cm, item.worst_tip_frame
    return entries
