# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor simplify FILE -o OUT.blend`: keep as few rotation keys as hold the motion within a
tolerance."""

from . import arguments
from .edits import edited_file_report, keys_entries, opened_for_edit
from .safe_points import progress
from .tables import keys_table, said


def add_arguments(sub):
    arguments.edited_file(sub)
    arguments.tolerance(sub)
    arguments.keep_selected(sub)
    arguments.all_actions(sub)
    arguments.edit_options(sub)


def run(args):
    from ..operations import simplify

    out, targets, known = opened_for_edit(args)
    result = simplify.simplify_targets(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected,
                                                                         args.all_actions),
                                       progress=progress(args))
    said(args, result)
    entries = keys_entries(result.results, known)
    keys_table(entries)
    return edited_file_report(args, out, entries, bool(result.simplified), result.takes_left_alone,
                              simplified=len(result.simplified))
