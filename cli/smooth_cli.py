# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor smooth FILE --cutoff HZ --order N --cap DEG [--pin-frames F ...] -o OUT`: Smooth Rotations.

Runs ``operations.smooth.smooth_targets`` (the rotation low-passed forwards and backwards, no pose
further than the cap from the original, pinned frames kept) and prints a table per target: its mode,
keys before and after, the worst angle the motion moved and the angular acceleration's RMS before and
after. ``--json OUT`` writes the same (per target ``worst_deviation_deg``, ``worst_frame``, ``keys``,
``keys_before``, ``pinned_keys``, ``jitter_before_deg``, ``jitter_after_deg``).

cli/batch.py adds the subcommand with :func:`add_parser` (its own arguments, then batch's output and
common ones, handed over) and runs :func:`run` with batch's helpers for an edited file (handed over,
so that this module imports nothing of batch).
"""

from pathlib import Path

from ..operations import identifiers
from .errors import UsageError


def add_parser(commands, output, common):
    """Add the ``smooth`` subcommand to batch's subparsers; `output` and `common` add batch's arguments."""
    sub = commands.add_parser(
        "smooth", help="low-pass the rotations (zero phase) within a cap, pinned frames kept",
        description="Smooth the rotation itself (not its channels) with a Butterworth filter run forwards and "
                    "backwards at the scene's frame rate: no pose moves further than --cap from the original, "
                    "pinned frames keep their keys, and no sign flip, Euler wrap or turn is added or lost.")
    sub.add_argument("file", type=Path, metavar="FILE")
    sub.add_argument("--cutoff", type=float, default=identifiers.DEFAULT_SMOOTH_CUTOFF_HZ, metavar="HZ",
                     help=f"the filter's cutoff in Hz, below half the frame rate (default "
                          f"{identifiers.DEFAULT_SMOOTH_CUTOFF_HZ:g})")
    sub.add_argument("--order", type=int, default=identifiers.DEFAULT_SMOOTH_ORDER, metavar="N",
                     help=f"the Butterworth filter's order (default {identifiers.DEFAULT_SMOOTH_ORDER})")
    sub.add_argument("--cap", type=float, default=identifiers.DEFAULT_SMOOTH_CAP_DEG, metavar="DEG",
                     help="no pose moves further than this from the original, at any time (default "
                          f"{identifiers.DEFAULT_SMOOTH_CAP_DEG:g})")
    sub.add_argument("--pin-frames", type=float, nargs="+", default=(), metavar="F",
                     help="frames that keep their pose exactly (contacts, extremes)")
    sub.add_argument("--keep-selected", action="store_true", help="also pin the frames of selected keys")
    sub.add_argument("--frames", type=float, nargs=2, default=None, metavar=("START", "END"),
                     help="frames to smooth, widened to the keys around them (default: every target's keys)")
    sub.add_argument("--simplify", action="store_true",
                     help="then remove the keys Simplify can within --tolerance (part of the cap)")
    sub.add_argument("--tolerance", type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG",
                     help=f"--simplify's tolerance (default {identifiers.DEFAULT_TOLERANCE_DEG:g})")
    output(sub)
    common(sub)
    return sub


def run(args, edit):
    """Smooth the file's rotations; returns (report dict, exit status) as batch's runners do.

    `edit` holds batch's helpers for a command that edits one file: ``opened_for_edit``, ``progress``,
    ``said``, ``keys_entries``, ``keys_table``, ``edited_file_report``."""
    from ..operations import smooth

    out, targets, identities = edit.opened_for_edit(args)
    options = smooth.SmoothOptions(
        cutoff_hz=args.cutoff, order=args.order, cap_deg=args.cap, pinned=tuple(args.pin_frames),
        keep_selected=args.keep_selected, frame_range=tuple(args.frames) if args.frames else None,
        keys="SIMPLIFY" if args.simplify else "EVERY_FRAME", tolerance_deg=args.tolerance)
    try:
        result = smooth.smooth_targets(targets, options, progress=edit.progress(args))
    except ValueError as error:  # refused before anything is written
        raise UsageError(f"{args.file}: {error}") from None
    edit.said(args, result)
    entries = edit.keys_entries(result.results, identities)
    for entry, item in zip(entries, result.results):
        entry.update({"pinned_keys": item.pinned_keys, "jitter_before_deg": item.jitter_before_deg,
                      "jitter_after_deg": item.jitter_after_deg})
    edit.keys_table(entries)
    return edit.edited_file_report(args, out, entries, bool(result.smoothed), smoothed=len(result.smoothed))
