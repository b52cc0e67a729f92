# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor export-check FILE.blend`: what a glTF runtime will play of each take, against Blender.

Runs ``operations.export_check`` (Blender's own glTF exporter in-process, its samplers played as three.js
plays them) and prints a table per take and target: the worst angle, its frame and its cause; takes the
export drops are listed with the reason. ``--json OUT`` writes the same as JSON (per take ``name``,
``exported`` with ``reason``, per target ``worst_deg``, ``frame``, ``cause``); ``--strict`` exits 1 when
an exported take plays further from Blender than ``--tolerance`` degrees. The file is not changed, except
with ``--fix`` (``operations.export_fix``): the takes beyond the tolerance are fixed for the export and
checked again, the file written to ``-o OUT.blend`` or ``--in-place``, and the JSON has the check after
the fix (``after_fix``) and each target's fix (``fixed``); ``--strict`` then judges the check after.

cli/commands.py declares the subcommand with :func:`add_arguments` and :func:`run`.
"""

import fnmatch
from pathlib import Path

from ..operations.report import degrees_up
from .errors import UsageError
from .exit_codes import EXIT_FINDINGS, EXIT_OK
from .loading import blender_output, load
from .reports import new_report
from .tables import print_table


DESCRIPTION = ("Export the file with Blender's own glTF exporter to a temporary folder, play its animations "
               "as the glTF specification and three.js do, and compare each take with what Blender plays.")


def add_arguments(sub):
    """The ``export-check`` subcommand's arguments (``commands.py`` declares it)."""
    sub.add_argument("file", type=Path, metavar="FILE", help="a .blend file (or any file the other commands read)")
    sub.add_argument("--settings", default="default", metavar="default|unsampled|scene|FILE.json",
                     help="the exporter's settings: its defaults (sampled), 'unsampled' (export_force_sampling "
                          "off), 'scene' (the scene's last-used ones, kept with Remember Export Settings), or a "
                          "JSON file of export_scene.gltf properties (default: default)")
    sub.add_argument("--tolerance", type=float, default=0.1, metavar="DEG",
                     help="largest angle the runtime may play away from Blender (default 0.1)")
    sub.add_argument("--json", metavar="OUT", type=Path, help="write the report as JSON to this file")
    sub.add_argument("--strict", action="store_true",
                     help="exit 1 when any exported take plays beyond the tolerance")
    sub.add_argument("--objects", metavar="GLOB", help="only objects whose name matches (fnmatch)")
    sub.add_argument("--bones", metavar="GLOB", help="only bones whose name matches (fnmatch)")
    sub.add_argument("--fix", action="store_true",
                     help="fix the takes beyond the tolerance for this export (sign-continuous LINEAR quaternion "
                          "keys planned with the runtime's slerp) and check again; needs -o or --in-place")
    where = sub.add_mutually_exclusive_group()
    where.add_argument("-o", "--output", metavar="OUT.blend", type=Path, help="--fix: write the fixed file here")
    where.add_argument("--in-place", action="store_true", help="--fix: overwrite the input .blend")
    sub.add_argument("--quiet", action="store_true", help="no progress on stderr")
    sub.add_argument("--verbose", action="store_true", help="also show Blender's and the exporter's own output")
    sub.set_defaults(bvh_rotate_mode="NATIVE")


def run(args):
    """Check the file's export; returns (report dict, exit status) as batch's runners do."""
    import bpy

    from ..animio.errors import AnimIOError

    if not args.tolerance >= 0:
        raise UsageError("--tolerance must be a number of degrees, 0 or more")
    written = args.output is not None or args.in_place
    if args.fix != written:
        raise UsageError("--fix writes the fixed file: give -o OUT.blend or --in-place" if args.fix else
                         "-o and --in-place write the file --fix fixed: add --fix (the check alone changes nothing)")
    if args.in_place and args.file.suffix.lower() != ".blend":
        raise UsageError(f"{args.file}: --in-place needs a .blend input; use -o OUT.blend")
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    objects = [obj for obj in bpy.context.scene.objects
               if not args.objects or fnmatch.fnmatchcase(obj.name, args.objects)]
    try:
        with blender_output(args.verbose):
            result, fixed = _checked_or_fixed(objects, args)
    except (ValueError, AnimIOError) as error:
        raise UsageError(f"{args.file}: {error}") from None
    print(f"{args.file}: {result.summary()}")
    print_table(_take_rows(result), ("take", "target", "sampler", "worst deg", "frame", "cause", "what to do"))
    for take in result.takes:
        for note in take.notes:
            print(f"note: {note}")
    entry = {"path": str(args.file), "settings": result.settings, "tolerance_deg": args.tolerance,
             "takes": [_take_entry(take) for take in result.takes]}
    if fixed is not None:
        result = _fixed_entry(fixed, entry, args, print_table)
    takes = entry["takes"] if fixed is None else entry["after_fix"]["takes"]
    report = new_report([entry], args.command)
    beyond = result.beyond_tolerance
    report["summary"] = {"files": 1, "takes": len(takes), "exported": sum(t["exported"] for t in takes),
                         "targets": len(result.results), "beyond_tolerance": len(beyond),
                         "worst_deg": max((r.worst_deviation_deg for r in result.results), default=0.0)}
    return report, (EXIT_FINDINGS if args.strict and beyond else EXIT_OK)


def warn_of_export(file_entry, changed) -> None:
    """After an edit command: when the file keeps glTF export settings, say that its changed takes will play
    differently in the export and to run export-check (in the file's warnings and on stderr)."""
    import sys

    from ..animio import gltf_export

    if not changed or gltf_export.scene_settings() is None:
        return
    warning = ("this file keeps glTF export settings: the takes changed will play differently in the export; run "
               "export-check on the output before exporting (--fix makes keys the export plays as Blender does)")
    file_entry["warnings"] = list(file_entry.get("warnings", [])) + [warning]
    print(f"warning: {warning}", file=sys.stderr)


def ready_for_export(args, changed_results):
    """After an edit (simplify, cleanup, convert) with --for-export (by default where the file keeps glTF
    export settings): fix the changed takes for an unsampled export, or check a sampled one
    (``operations.export_safe``); prints what the export plays. Returns (the file entry's "export", whether
    the fix changed the file), or (None, False) when off or nothing changed."""
    import bpy

    from ..animio.errors import AnimIOError
    from ..operations import export_safe

    wanted = args.for_export if args.for_export is not None else export_safe.for_export_by_default()
    if not wanted or not changed_results:
        return None, False
    try:
        export_safe.export_settings()  # (before the fix writes anything: the settings are the exporter's)
    except ValueError as error:
        raise UsageError(f"{args.file}: --for-export: {error}") from None
    owners = [bpy.data.objects[name] for name in dict.fromkeys(r.object_name for r in changed_results)]
    try:
        with blender_output(args.verbose):
            readiness = export_safe.ready_for_export(owners, args.tolerance)
    except (ValueError, AnimIOError) as error:
        raise UsageError(f"{args.file}: --for-export: {error}") from None
    print(f"{args.file}: {readiness.summary()}")
    for warning in readiness.warnings:
        print(f"warning: {warning}")
    entry = {"sampled": readiness.sampled, "settings": readiness.check.settings, "summary": readiness.summary(),
             "warnings": [str(w) for w in readiness.warnings],
             "takes": [_take_entry(take) for take in readiness.check.takes]}
    if readiness.fix is not None:
        entry["fixed"] = [_fix_entry(r) for r in readiness.fix.results]
    return entry, readiness.changed


def _checked_or_fixed(objects, args):
    """(the check, None), or with --fix (the check before the fix, the fix's report)."""
    from ..operations import export_check, export_fix

    if not args.fix:
        options = export_check.ExportCheckOptions(settings=args.settings, tolerance_deg=args.tolerance,
                                                  bones=args.bones)
        return export_check.check_export(objects, options), None
    fixed = export_fix.fix_for_export(objects, export_fix.ExportFixOptions(
        settings=args.settings, tolerance_deg=args.tolerance, bones=args.bones))
    return fixed.before, fixed


def _fixed_entry(fixed, entry, args, print_table):
    """Print and add to `entry` what --fix did and the check after it; stage the file. Returns the
    check that now describes the file."""
    print(f"{args.file}: {fixed.summary()}")
    rows = [(r.take, r.label, r.status_word, degrees_up(r.worst_deviation_deg),
             "" if r.worst_frame is None else f"{r.worst_frame:g}", degrees_up(r.moved_at_whole_frames_deg),
             r.keys_after if r.keys_after is not None else "", r.reason) for r in fixed.results]
    print_table(rows, ("take", "target", "status", "moved deg", "at frame", "at whole frames", "keys", "why not"))
    for warning in fixed.warnings:
        print(f"warning: {warning}")
    after = fixed.after or fixed.before
    entry["fixed"] = [_fix_entry(r) for r in fixed.results]
    entry["warnings"] = [str(w) for w in fixed.warnings]
    entry["after_fix"] = {"takes": [_take_entry(take) for take in after.takes]}
    out = args.file if args.in_place else args.output
    entry["output"], entry["changed"] = str(out), bool(fixed.done)
    if fixed.done or not args.in_place:
        args.outputs.stage_blend(out, "" if fixed.done else " (an unchanged copy: nothing needed a fix)",
                                 args.verbose)
    return after


def _fix_entry(r):
    return {"target": r.label, "take": r.take, "status": r.status_word, "reason": r.reason or None,
            "moved_deg": r.worst_deviation_deg, "moved_frame": r.worst_frame,
            "moved_at_whole_frames_deg": r.moved_at_whole_frames_deg,
            "unfollowed": [list(stretch) for stretch in r.unfollowed],
            "keys_before": r.keys_before, "keys_after": r.keys_after}


def _target_entry(result):
    return {"target": result.label, "status": result.status_word, "reason": result.reason or None,
            "worst_deg": result.worst_deviation_deg, "frame": result.worst_frame,
            "cause": result.cause, "advice": result.advice or None, "interpolation": result.interpolation,
            "frames_checked": result.frames_checked, "beyond_frames": [list(stretch) for stretch in result.beyond]}


def _take_entry(take):
    worst = take.worst
    return {"name": take.name, "action": take.action, "owner": take.owner, "exported": take.exported,
            "reason": take.reason or None, "frame_range": list(take.frame_range) if take.frame_range else None,
            "worst_deg": worst.worst_deviation_deg if worst else None, "notes": [str(n) for n in take.notes],
            "targets": [_target_entry(result) for result in take.results]}


def _take_rows(result):
    rows = []
    for take in result.takes:
        if not take.exported:
            rows.append((take.name, take.owner, "not exported", "", "", "", take.reason))
            continue
        for item in take.results:
            if item.reason:  # skipped: why
                rows.append((take.name, item.label, "skipped", "", "", "", item.reason))
                continue
            rows.append((take.name, item.label, item.interpolation, degrees_up(item.worst_deviation_deg),
                         f"{item.worst_frame:g}", item.cause or "", item.advice))
    return rows
