# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor simplify FILE -o OUT.blend`: keep as few rotation keys as hold the motion within a
tolerance."""

from .edits import edited_file_report, keys_entries, opened_for_edit
from .safe_points import progress
from .tables import keys_table, said


def run(args):
    from ..operations import simplify

    out, targets, known = opened_for_edit(args)
    result = simplify.simplify_targets(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected,
                                                                         args.all_actions),
                                       progress=progress(args))
    said(args, result)
    entries = entries_of(result.results, known)
    keys_table(entries)
    return edited_file_report(args, out, entries, bool(result.simplified), result.takes_left_alone,
                              changed_results=result.simplified, simplified=len(result.simplified))


def entries_of(results, known):
    """The report entries of a simplify's results: keys, and the selected keys kept (--keep-selected)."""
    entries = keys_entries(results, known)
    for entry, item in zip(entries, results):
        entry["kept_selected"] = item.kept_selected
    return entries
