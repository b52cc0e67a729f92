# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor bake FILE -o OUT.blend`: bake what constraints show into each target's own rotation
curves."""

from . import arguments
from .edits import edited_file_report, keys_entries, opened_for_edit, tip_figures, validated
from .errors import UsageError
from .safe_points import progress
from .tables import keys_table, said


def add_arguments(sub):
    arguments.edited_file(sub)
    arguments.tolerance(sub)
    arguments.tip_tolerance(sub, "objects keep --tolerance")
    sub.add_argument("--step", type=int, default=None, metavar="N",
                     help="a key every N frames (default: as few keys as --tolerance allows)")
    sub.add_argument("--frames", type=int, nargs=2, default=None, metavar=("START", "END"),
                     help="frames to bake (default: every frame the scene plays: its range "
                          "and, when it is on, its preview range)")
    sub.add_argument("--clear-constraints", action="store_true", help="remove the baked targets' constraints")
    arguments.edit_options(sub)


def run(args):
    from ..operations import visualbake

    if args.step is not None and args.step < 1:
        raise UsageError("--step must be at least 1")
    options = visualbake.BakeOptions(args.tolerance, args.step, tuple(args.frames) if args.frames else None,
                                     args.clear_constraints, tolerance_cm=args.tolerance_cm)
    if options.tolerance_cm is not None:  # (before anything is loaded)
        validated(options)
    out, targets, known = opened_for_edit(args, constrained=True)
    try:
        result = visualbake.bake_visual(targets, options, progress=progress(args))
    except ValueError as error:
        raise UsageError(str(error)) from None
    said(args, result)
    entries = keys_entries(result.results, known)
    for entry, item in zip(entries, result.results):
        entry.update({"frames": item.frames_sampled, "constraints_removed": item.constraints_removed})
        if item.worst_tip_cm is not None:
            entry["worst_tip_cm"], entry["worst_tip_frame"] = item.worst_tip_cm, item.worst_tip_frame
    keys_table(entries, before=False)
    report, status = edited_file_report(args, out, entries, bool(result.baked), baked=len(result.baked))
    tip_figures(report, result)
    return report, status
