# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor smooth FILE --cutoff HZ --order N --cap DEG [--pin-frames F ...] -o OUT`: Smooth Rotations.

Runs ``operations.smooth.smooth_targets`` (the rotation low-passed forwards and backwards, no pose
further than the cap from the original, pinned frames kept) and prints a table per target: its mode,
keys before and after, the worst angle the motion moved and the angular acceleration's RMS before and
after. ``--json OUT`` writes the same (per target ``worst_deviation_deg``, ``worst_frame``, ``keys``,
``keys_before``, ``pinned_keys``, ``jitter_before_deg``, ``jitter_after_deg``).

"""


from ..operations import identifiers
from . import arguments
from .edits import edited_file_report, keys_entries, opened_for_edit, tip_figures
from .errors import UsageError
from .safe_points import progress
from .tables import keys_table, said

DESCRIPTION = ("Smooth the rotation itself (not its channels) with a Butterworth filter run forwards and "
               "backwards at the scene's frame rate: no pose moves further than --cap from the original, "
               "pinned frames keep their keys, and no sign flip, Euler wrap or turn is added or lost.")


def add_arguments(sub):
    arguments.edited_file(sub)
    sub.add_argument("--cutoff", type=float, default=identifiers.DEFAULT_SMOOTH_CUTOFF_HZ, metavar="HZ",
                     help=f"the filter's cutoff in Hz, below half the frame rate (default "
                          f"{identifiers.DEFAULT_SMOOTH_CUTOFF_HZ:g})")
    sub.add_argument("--order", type=int, default=identifiers.DEFAULT_SMOOTH_ORDER, metavar="N",
                     help=f"the Butterworth filter's order (default {identifiers.DEFAULT_SMOOTH_ORDER})")
    sub.add_argument("--cap", type=float, default=identifiers.DEFAULT_SMOOTH_CAP_DEG, metavar="DEG",
                     help="no pose moves further than this from the original, at any time (default "
                          f"{identifiers.DEFAULT_SMOOTH_CAP_DEG:g})")
    sub.add_argument("--cap-cm", type=float, default=None, metavar="CM",
                     help="no bone's head or tail moves further than this (centimetres in the scene) from the "
                          "original through its chain instead; objects, and bones with constraints or drivers, "
                          "keep --cap")
    sub.add_argument("--pin-frames", type=float, nargs="+", default=(), metavar="F",
                     help="frames that keep their pose exactly (contacts, extremes)")
    sub.add_argument("--keep-selected", action="store_true", help="also pin the frames of selected keys")
    sub.add_argument("--frames", type=float, nargs=2, default=None, metavar=("START", "END"),
                     help="frames to smooth, widened to the keys around them (default: every target's keys)")
    sub.add_argument("--simplify", action="store_true",
                     help="then remove the keys Simplify can within --tolerance (part of the cap)")
    sub.add_argument("--tolerance", type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG",
                     help=f"--simplify's tolerance (default {identifiers.DEFAULT_TOLERANCE_DEG:g})")
    arguments.all_actions(sub, "also smooth every other take of each target (its NLA strips' actions, unused "
                               "actions made for it), each on its own; default: the active actions")
    arguments.edit_options(sub)


def run(args):
    """Smooth the file's rotations; returns (report dict, exit status)."""
    from ..operations import smooth

    out, targets, identities = opened_for_edit(args)
    options = smooth.SmoothOptions(
        cutoff_hz=args.cutoff, order=args.order, cap_deg=args.cap, pinned=tuple(args.pin_frames),
        keep_selected=args.keep_selected, frame_range=tuple(args.frames) if args.frames else None,
        keys="SIMPLIFY" if args.simplify else "EVERY_FRAME", tolerance_deg=args.tolerance,
        all_takes=args.all_actions, cap_cm=args.cap_cm)
    try:
        result = smooth.smooth_targets(targets, options, progress=progress(args))
    except ValueError as error:  # refused before anything is written
        raise UsageError(f"{args.file}: {error}") from None
    said(args, result)
    entries = keys_entries(result.results, identities)
    for entry, item in zip(entries, result.results):
        entry.update({"pinned_keys": item.pinned_keys, "jitter_before_deg": item.jitter_before_deg,
                      "jitter_after_deg": item.jitter_after_deg})
        if item.worst_tip_cm is not None:
            entry["worst_tip_cm"], entry["worst_tip_frame"] = item.worst_tip_cm, item.worst_tip_frame
    keys_table(entries)
    report, status = edited_file_report(args, out, entries, bool(result.smoothed), result.takes_left_alone,
                                        smoothed=len(result.smoothed))
    tip_figures(report, result)
    return report, status
