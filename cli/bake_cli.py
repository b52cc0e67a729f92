# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor bake FILE -o OUT.blend`: bake what constraints show into each target's own rotation
curves."""

from . import arguments
from .edits import edited_file_report, keys_entries, opened_for_edit
from .errors import UsageError
from .safe_points import progress
from .tables import keys_table, said


def add_arguments(sub):
    arguments.edited_file(sub)
    arguments.tolerance(sub)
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
    out, targets, known = opened_for_edit(args, constrained=True)
    try:
        options = visualbake.BakeOptions(args.tolerance, args.step, tuple(args.frames) if args.frames else None,
                                         args.clear_constraints)
        result = visualbake.bake_visual(targets, options, progress=progress(args))
    except ValueError as error:
        raise UsageError(str(error)) from None
    said(args, result)
    entries = keys_entries(result.results, known)
    for entry, item in zip(entries, result.results):
        entry.update({"frames": item.frames_sampled, "constraints_removed": item.constraints_removed})
    keys_table(entries, before=False)
    return edited_file_report(args, out, entries, bool(result.baked), baked=len(result.baked))
