# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor convert FILE --to MODE -o OUT.blend`: change the rotation mode keeping the motion."""

import argparse

from ..operations import identifiers
from ..operations.report import Status, plural
from ..rotmath import ROTATION_MODES
from . import arguments
from .edits import edited_file_report, validated
from .loading import load
from .safe_points import progress
from .staging import output_path
from .tables import blank_if_skipped, name_cells, note, print_table, warn
from .targets import PYTHON_DRIVER_REASON, identities, identity_of, python_driven, select_targets


def add_arguments(sub):
    arguments.edited_file(sub)
    sub.add_argument("--to", required=True, choices=ROTATION_MODES, dest="target_mode")
    sub.add_argument("--method", choices=identifiers.METHODS, default=identifiers.DEFAULT_METHOD)
    sub.add_argument("--tolerance", type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG")
    sub.add_argument("--step", type=int, default=identifiers.DEFAULT_STEP, metavar="N")
    sub.add_argument("--all-actions", action=argparse.BooleanOptionalAction, default=True,
                     help="convert every take of each target (its NLA strips' actions and unused actions "
                          "made for it), so they still play in the new mode (default); "
                          "--no-all-actions: the active action alone")
    arguments.for_export(sub)
    arguments.edit_options(sub)


def run(args):
    from ..operations import conversion

    options = validated(conversion.ConversionOptions(args.target_mode, args.method, args.tolerance, args.step,
                                                     all_takes=args.all_actions))
    out = output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    known, scripted = identities(targets), python_driven(targets)
    flips_in_source = _quaternion_flips_of(targets) if args.method == "KEYS" else {}
    result = conversion.convert_targets(targets, options, progress=progress(args))
    entries = [_entry(item, known, scripted) for item in result.results]
    print(f"{args.file}: {_keys_advice(result, flips_in_source)}")
    header, names = name_cells(entries)
    print_table([(*names(e), e["from_mode"], e["status"], blank_if_skipped(e, e["keys_before"]),
                  blank_if_skipped(e, e["keys"]), blank_if_skipped(e, f"{e['worst_deviation_deg']:.3g}"),
                  "" if e["worst_frame"] is None else f"{e['worst_frame']:g}", note(e))
                 for e in entries],
                (*header, "from", "status", "keys before", "keys", "worst deg", "at frame", "note"))
    warn(args, result.warnings, targets, scripted)
    return edited_file_report(args, out, entries, bool(result.converted), result.takes_left_alone,
                              changed_results=result.converted, converted=len(result.converted))


def _entry(item, identities, scripted):
    """One conversion result's report entry (``conversion.ConversionResult``)."""
    entry = identity_of(item, identities)
    if item.action is not None:  # an action of the target's NLA strips, converted with it
        entry["action"] = item.action
    skipped_for_python = item.names in scripted and item.status is Status.SKIPPED
    entry.update({"rotation_mode": item.to_mode if item.status is Status.DONE else item.from_mode,
                  "from_mode": item.from_mode, "status": item.status_word,
                  "reason": PYTHON_DRIVER_REASON if skipped_for_python else item.reason,
                  "frame_range": list(item.frame_range), "keys": item.keys_after,
                  "keys_before": item.keys_before, "worst_deviation_deg": item.worst_deviation_deg,
                  "worst_frame": item.worst_frame, "worst_at_keys_deg": item.worst_at_keys_deg,
                  "shares_with": item.shares_with, "played_by": item.played_by})
    return entry


def _quaternion_flips_of(targets):
    """(object, bone) names -> sign flips in the keys of each quaternion target (a KEYS conversion keeps them)."""
    from ..operations import analysis

    quaternions = [target for target in targets if target.rotation_mode == "QUATERNION"]
    if not quaternions:
        return {}
    report = analysis.analyze_targets(quaternions, analysis.AnalysisOptions())
    return {result.names: len(result.quaternion_flips) for result in report.analyzed if result.quaternion_flips}


def _keys_advice(result, flips_in_source):
    """The conversion's summary, with advice that fits the cause of a half-turn deviation.

    A KEYS conversion of quaternion keys with sign flips (q then -q) swings the long way between
    them: the deviation of about 180 degrees comes from the source, and Adaptive or Bake only hide it.
    """
    flipped = [item for item in result.converted
               if item.names in flips_in_source and item.worst_deviation_deg > 90.0]
    if not flipped:
        return result.summary()
    flips = sum(flips_in_source[item.names] for item in flipped)
    names = sorted({item.label for item in flipped})
    return result.summary(advice=f"the half turns come from {plural(flips, 'quaternion sign flip')} in the source "
                          f"({', '.join(names[:3])}{f' and {len(names) - 3} more' if len(names) > 3 else ''}): "
                          "run `fix --flips` first, then convert")
