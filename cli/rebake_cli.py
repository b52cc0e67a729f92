# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor rebake FILE --interpolation SLERP|NLERP|SQUAD -o OUT.blend`: re-bake rotations
along a path, in each take's pass."""

from ..operations import identifiers
from ..operations.report import degrees_up, takes_left_alone_in_short
from . import arguments
from .edits import edited_file_report, fidelity_entries, pass_label, take_passes, takes_left_alone, validated
from .loading import load
from .safe_points import progress
from .staging import output_path
from .tables import blank_if_skipped, name_cells, note, print_table, warn
from .targets import identities, python_driven, select_targets


def add_arguments(sub):
    arguments.edited_file(sub)
    sub.add_argument("--interpolation", required=True, choices=identifiers.INTERPOLATIONS)
    sub.add_argument("--timing", choices=identifiers.TIMINGS, default=identifiers.DEFAULT_TIMING)
    sub.add_argument("--step", type=int, default=identifiers.DEFAULT_STEP, metavar="N",
                     help=f"frames between keys (default {identifiers.DEFAULT_STEP})")
    sub.add_argument("--adaptive", action="store_true", help="only as many keys as --tolerance needs")
    sub.add_argument("--tolerance", type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG")
    arguments.all_actions(sub, "also re-bake every other take of each target (its NLA strips' actions, unused "
                               "actions made for it); default: the active actions")
    arguments.edit_options(sub)


def run(args):
    from ..operations import rebake

    options = validated(rebake.RebakeOptions(interpolation=args.interpolation, timing=args.timing, step=args.step,
                                             adaptive=args.adaptive, tolerance_deg=args.tolerance))
    out = output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    known, scripted = identities(targets), python_driven(targets)
    entries, warnings, rebaked = [], [], 0
    for action_name, pass_targets in take_passes(targets, args.all_actions):
        result = rebake.rebake_targets(pass_targets, options,
                                       progress=progress(args, label=pass_label(action_name, args)))
        print(f"{args.file}: {result.summary()}" + (f" (in {action_name})" if action_name else ""))
        warnings.extend(result.warnings)
        rebaked += len(result.rebaked)
        entries.extend(_entries(result, known, scripted, action_name))
    left_alone = takes_left_alone(targets, args.all_actions)
    if left_alone:
        print(f"{args.file}: {takes_left_alone_in_short(left_alone)}")
    _print_rebaked(entries)
    warn(args, warnings, targets, scripted)
    # (worst_*: merge keeps the largest of each report's)
    return edited_file_report(args, out, entries, bool(rebaked), left_alone, rebaked=rebaked,
                              worst_moved_deg=max((e["moved_deg"] for e in entries), default=0.0))


def _entries(result, known, scripted, action_name):
    entries = fidelity_entries(result.results, known, scripted, action_name)
    for entry, item in zip(entries, result.results):
        entry.update({"rotation_mode": item.mode, "frame_range": list(item.frame_range),
                      "keys": item.keys_after, "keys_before": item.keys_before,
                      "worst_at_keys_deg": item.worst_at_keys_deg,
                      "moved_deg": item.moved_deg, "moved_frame": item.moved_frame})
    return entries


def _print_rebaked(entries):
    header, names = name_cells(entries)
    print_table([(*names(e), e["rotation_mode"], e["status"], blank_if_skipped(e, e["keys_before"]),
                  blank_if_skipped(e, e["keys"]), blank_if_skipped(e, degrees_up(e["moved_deg"])),
                  "" if e["moved_frame"] is None else f"{e['moved_frame']:g}",
                  blank_if_skipped(e, f"{e['worst_deviation_deg']:.3g}"), note(e)) for e in entries],
                (*header, "mode", "status", "keys before", "keys", "moved deg", "at frame", "path deg", "note"))
