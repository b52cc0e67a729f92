"""The headless front end: `python -m rotation_doctor ...` and `blender -b -c rotation_doctor ...`.

Both call :func:`main` with the same arguments, so they print the same and exit the same:
0 done (and clean), 1 findings present with --strict, 2 bad usage or a file that cannot be read, with
a one-line message and no traceback. The subcommands call the library functions the operators call
(conversion, analysis, fixes, rebake), never our own bpy.ops.

The JSON report is versioned (``"schema": 1``) and documented in README.md; keys may be added in
later schema versions, the existing ones never change meaning.
"""

import argparse
import contextlib
import fnmatch
import json
import os
import sys
import uuid
from pathlib import Path

from . import translate_cli

SCHEMA = 1
EXIT_OK, EXIT_FINDINGS, EXIT_USAGE = 0, 1, 2
READABLE = (".blend", ".bvh", ".fbx", ".gltf", ".glb")
ROTATION_MODES = ("QUATERNION", "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "AXIS_ANGLE")
EULER_ORDERS = ROTATION_MODES[1:7]


class UsageError(Exception):
    """Bad arguments or an unreadable file: exit status 2 with this one-line message."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def build_parser():
    parser = _Parser(prog="rotation_doctor",
                     description="Analyse, convert, fix and re-bake animated rotations in Blender files.")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True

    def common(sub, json_help="write the report as JSON to this file"):
        sub.add_argument("--json", metavar="OUT", type=Path, help=json_help)
        sub.add_argument("--objects", metavar="GLOB", help="only objects whose name matches (fnmatch)")
        sub.add_argument("--bones", metavar="GLOB", help="only bones whose name matches (fnmatch)")
        sub.add_argument("--quiet", action="store_true", help="no progress on stderr")
        sub.add_argument("--bvh-rotate-mode", choices=("NATIVE", "QUATERNION"), default="NATIVE",
                         help="rotation mode for imported .bvh files (default NATIVE)")

    def output(sub):
        where = sub.add_mutually_exclusive_group(required=True)
        where.add_argument("-o", "--output", metavar="OUT.blend", type=Path, help="write the result here")
        where.add_argument("--in-place", action="store_true", help="overwrite the input .blend")

    analyze = commands.add_parser("analyze", help="find gimbal lock, sign flips and Euler discontinuities")
    analyze.add_argument("files", nargs="+", type=Path, metavar="FILE", help=f"{', '.join(READABLE)} files")
    analyze.add_argument("--threshold", type=float, default=10.0, metavar="DEG",
                         help="gimbal margin, in degrees, below which frames count as near lock (default 10)")
    analyze.add_argument("--order", choices=EULER_ORDERS, default="XYZ",
                         help="Euler order in which quaternion and axis-angle targets are judged (default XYZ)")
    analyze.add_argument("--strict", action="store_true", help="exit 1 when anything is found (a lint for CI)")
    analyze.add_argument("--all-actions", action="store_true",
                         help="also analyze actions in NLA tracks and unused takes (an FBX file's other takes)")
    common(analyze)

    convert = commands.add_parser("convert", help="change the rotation mode keeping the motion")
    convert.add_argument("file", type=Path, metavar="FILE")
    convert.add_argument("--to", required=True, choices=ROTATION_MODES, dest="target_mode")
    convert.add_argument("--method", choices=("KEYS", "ADAPTIVE", "BAKE"), default="ADAPTIVE")
    convert.add_argument("--tolerance", type=float, default=0.1, metavar="DEG")
    convert.add_argument("--step", type=int, default=1, metavar="N")
    convert.add_argument("--all-actions", action=argparse.BooleanOptionalAction, default=True,
                         help="convert every take of each target (its NLA strips' actions and unused actions "
                              "made for it), so they still play in the new mode (default); "
                              "--no-all-actions: the active action alone")
    output(convert)
    common(convert)

    fix = commands.add_parser("fix", help="fix quaternion sign flips and Euler discontinuities")
    fix.add_argument("file", type=Path, metavar="FILE")
    fix.add_argument("--flips", action="store_true", help="make quaternion keys continuous")
    fix.add_argument("--euler", action="store_true", help="order-aware Euler filter")
    output(fix)
    common(fix)

    rebake = commands.add_parser("rebake", help="re-bake rotations along SLERP, NLERP or SQUAD")
    rebake.add_argument("file", type=Path, metavar="FILE")
    rebake.add_argument("--interpolation", required=True, choices=("SLERP", "NLERP", "SQUAD"))
    rebake.add_argument("--timing", choices=("UNIFORM", "ORIGINAL"), default="UNIFORM")
    rebake.add_argument("--step", type=int, default=1, metavar="N", help="frames between keys (default 1)")
    rebake.add_argument("--adaptive", action="store_true", help="only as many keys as --tolerance needs")
    rebake.add_argument("--tolerance", type=float, default=0.1, metavar="DEG")
    output(rebake)
    common(rebake)

    def file_command(name, help_text, *arguments):
        """A subcommand that edits FILE: its own (flags, options) arguments, then -o/--in-place and the rest."""
        sub = commands.add_parser(name, help=help_text)
        sub.add_argument("file", type=Path, metavar="FILE")
        for flags, options in arguments:
            sub.add_argument(*flags, **options)
        output(sub)
        common(sub)

    tolerance = (("--tolerance",), dict(type=float, default=0.1, metavar="DEG",
                                         help="largest angle the rotation may move, at any time (default 0.1)"))
    keep_selected = (("--keep-selected",), dict(action="store_true", help="keep the frames of selected keys"))
    file_command("simplify", "keep as few rotation keys as hold the motion within a tolerance", tolerance, keep_selected)
    file_command("bake", "bake what constraints show into each target's own rotation curves", tolerance,
                 (("--step",), dict(type=int, default=None, metavar="N",
                                    help="a key every N frames (default: as few keys as --tolerance allows)")),
                 (("--frames",), dict(type=int, nargs=2, default=None, metavar=("START", "END"),
                                      help="frames to bake (default: the scene's range)")),
                 (("--clear-constraints",), dict(action="store_true", help="remove the baked targets' constraints")))
    file_command("cleanup", "fix sign flips, Euler filter, then simplify", tolerance, keep_selected)

    translate_cli.add_parser(commands)  # `translate --from unity --to blender 10 20 30`: no file, no bpy
    return parser


# --- files -------------------------------------------------------------------------------------------

def _check_readable(path):
    if not path.exists():
        raise UsageError(f"{path}: no such file")
    if path.is_dir():
        raise UsageError(f"{path}: is a directory, not a file")
    if path.suffix.lower() not in READABLE:
        raise UsageError(f"{path}: unsupported file type {path.suffix or '(none)'}; "
                         f"expected one of {', '.join(READABLE)}")


def load(path, bvh_rotate_mode="NATIVE", quiet=False):
    """Open a .blend, or import a .bvh / .fbx / .gltf / .glb into an empty scene."""
    _check_readable(path)
    with blender_output_to_stderr(quiet):
        _load(path, bvh_rotate_mode)


def _load(path, bvh_rotate_mode):
    import bpy
    import addon_utils  # importable once bpy is

    suffix = path.suffix.lower()
    try:
        if suffix == ".blend":
            bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
            return
        bpy.ops.wm.read_homefile(use_empty=True)
        if suffix == ".bvh":
            addon_utils.enable("io_anim_bvh", default_set=False)
            bpy.ops.import_anim.bvh(filepath=str(path), rotate_mode=bvh_rotate_mode)
        elif suffix == ".fbx":
            addon_utils.enable("io_scene_fbx", default_set=False)
            bpy.ops.import_scene.fbx(filepath=str(path))
        else:
            addon_utils.enable("io_scene_gltf2", default_set=False)
            bpy.ops.import_scene.gltf(filepath=str(path))
    except RuntimeError as error:
        detail = str(error).strip().splitlines()[-1] if str(error).strip() else "unknown error"
        raise UsageError(f"{path}: cannot be read ({detail.removeprefix('Error: ')})") from None


@contextlib.contextmanager
def blender_output_to_stderr(quiet=False):
    """Send what Blender itself prints (file reads, saves, importers) to stderr, or nowhere.

    Blender writes from C, past sys.stdout, so the file descriptor is redirected. stdout then holds
    only the report tables, which scripts can read.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    target = os.open(os.devnull, os.O_WRONLY) if quiet else os.dup(2)
    try:
        os.dup2(target, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(target)


def _temporary_beside(path):
    """A name in the same folder (so the final rename is atomic) that nothing uses yet."""
    return path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp{path.suffix}")


def save(path, quiet=False):
    """Save the open file to `path` through a temporary name, so a stopped run leaves no half file."""
    import bpy

    path = path.resolve()
    temporary = _temporary_beside(path)
    try:
        with blender_output_to_stderr(quiet):
            bpy.ops.wm.save_as_mainfile(filepath=str(temporary), copy=True, check_existing=False)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_json(report, path):
    path = Path(path).resolve()
    temporary = _temporary_beside(path)
    try:
        temporary.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def _output_path(args):
    _check_readable(args.file)
    if args.in_place:
        if args.file.suffix.lower() != ".blend":
            raise UsageError(f"{args.file}: --in-place needs a .blend input; use -o OUT.blend")
        return args.file
    if args.output.suffix.lower() != ".blend":
        raise UsageError(f"{args.output}: the output must be a .blend file")
    if args.output.exists() and args.output.resolve() == args.file.resolve():
        raise UsageError(f"{args.output}: -o points at the input; use --in-place to overwrite it")
    if not args.output.resolve().parent.is_dir():
        raise UsageError(f"{args.output}: its folder does not exist")
    return args.output


# --- targets and reports -----------------------------------------------------------------------------

def select_targets(objects_glob=None, bones_glob=None):
    """Every target with rotation animation in the open file, narrowed by name patterns."""
    import bpy

    from . import animio

    targets = []
    for target in animio.targets_with_rotation_animation(bpy.data.objects):
        if objects_glob and not fnmatch.fnmatchcase(target.owner.name, objects_glob):
            continue
        if bones_glob and not (target.bone_name is not None and fnmatch.fnmatchcase(target.bone_name, bones_glob)):
            continue
        targets.append(target)
    return targets


def _version():
    import tomllib
    with open(Path(__file__).with_name("blender_manifest.toml"), "rb") as stream:
        return tomllib.load(stream)["version"]


def _edited_file_report(args, out, entries, changed, **counts):
    """The end of a command that edits one file: save it to `out` if anything changed, and the report.

    `counts` go into the summary between the target count and the worst deviation, in that order.
    """
    if changed:
        save(out, args.quiet)
        print(f"wrote {out}")
    report = new_report([{"path": str(args.file), "output": str(out) if changed else None, "targets": entries}])
    report["summary"] = {"files": 1, "targets": len(entries), **counts,
                         "worst_deviation_deg": max((e["worst_deviation_deg"] for e in entries), default=0.0)}
    return report, EXIT_OK


def new_report(files):
    import bpy

    return {"schema": SCHEMA, "tool": "rotation_doctor", "version": _version(),
            "blender": bpy.app.version_string.split()[0], "files": files}


def target_identity(target):
    """The report keys that say which rotation an entry is about."""
    from . import animio

    action = animio.action_compat.action_of(target.owner)
    return {"object": target.owner.name, "bone": target.bone_name,
            "action": action.name if action is not None else None}


def _progress(args):
    def show(done, total):
        if not args.quiet and total:
            print(f"\r  {done}/{total} targets", end="" if done < total else "\n", file=sys.stderr, flush=True)
    return show


def _print_table(rows, header, stream=sys.stdout):
    if not rows:
        return
    widths = [max(len(str(cell)) for cell in column) for column in zip(header, *rows)]
    pattern = "  ".join(f"{{:<{width}}}" for width in widths)
    print("  " + pattern.format(*header), file=stream)
    for row in rows:
        print("  " + pattern.format(*(str(cell) for cell in row)), file=stream)


# --- subcommands -------------------------------------------------------------------------------------

def _run_convert(args):
    from . import conversion

    if not (args.tolerance > 0 and args.step >= 1):
        raise UsageError("--tolerance must be positive and --step at least 1")
    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet)
    targets = select_targets(args.objects, args.bones)
    identities = {target.label: target_identity(target) for target in targets}
    options = conversion.ConversionOptions(args.target_mode, args.method, args.tolerance, args.step,
                                           all_takes=args.all_actions)
    result = conversion.convert_targets(targets, options, progress=_progress(args))
    entries = []
    for item in result.results:
        # (a target that plays the same curves as a selected one may be in the results unselected)
        entry = dict(identities.get(item.label) or dict(zip(("object", "bone"), (item.label.split(" / ", 1) + [None])[:2])))
        if item.action is not None:  # an action of the target's NLA strips, converted with it
            entry["action"] = item.action
        entry.update({"rotation_mode": item.to_mode if item.status == "CONVERTED" else item.from_mode,
                      "from_mode": item.from_mode, "status": item.status.lower(), "reason": item.reason,
                      "frame_range": list(item.frame_range), "keys": item.keys_after,
                      "keys_before": item.keys_before, "worst_deviation_deg": item.worst_deviation_deg,
                      "worst_frame": item.worst_frame, "worst_at_keys_deg": item.worst_at_keys_deg})
        entries.append(entry)
    print(f"{args.file}: {result.summary()}")
    _print_table([(e["object"] + (f" / {e['bone']}" if e["bone"] else ""), e["from_mode"], e["status"],
                   e["keys_before"], e["keys"], f"{e['worst_deviation_deg']:.3g}",
                   "" if e["worst_frame"] is None else f"{e['worst_frame']:g}", e["reason"])
                  for e in entries],
                 ("target", "from", "status", "keys before", "keys", "worst deg", "at frame", "note"))
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return _edited_file_report(args, out, entries, bool(result.converted), converted=len(result.converted))


def _analysis_passes(targets, all_actions):
    """(action name, targets) to analyse: the active actions, then with --all-actions each other take
    (NLA strip actions, and unused actions such as an FBX file's other takes)."""
    from . import animio

    yield None, targets
    if not all_actions:
        return
    owners = {}
    for target in targets:
        owners.setdefault(target.owner.name, target.owner)
    import bpy
    for obj in bpy.data.objects:
        paths = [target.data_path(prop) for target in animio.object_and_bone_targets(obj)
                 for prop in animio.ROTATION_PROPERTIES]
        for action, slot, kind in animio.action_compat.takes_of(obj, paths):
            if kind == animio.action_compat.TAKE_ACTIVE:
                continue
            with animio.action_compat.action_assigned(obj, action, slot):
                yield action.name, list(animio.targets_with_rotation_animation([obj]))


def _run_analyze(args):
    from . import analysis

    if not 0 <= args.threshold <= 90:
        raise UsageError("--threshold must be between 0 and 90 degrees")
    for path in args.files:
        _check_readable(path)
    options = analysis.AnalysisOptions(threshold_deg=args.threshold, gimbal_order=args.order)
    files, totals, skipped = [], {"targets": 0, "gimbal_regions": 0, "quaternion_flips": 0,
                                  "euler_discontinuities": 0}, 0
    for path in args.files:
        load(path, args.bvh_rotate_mode, args.quiet)
        targets = select_targets(args.objects, args.bones)
        entries, rows = [], []
        for action_name, pass_targets in _analysis_passes(targets, args.all_actions):
            if args.objects or args.bones:
                names = {(t.owner.name, t.bone_name) for t in targets}
                pass_targets = [t for t in pass_targets if (t.owner.name, t.bone_name) in names or
                                (action_name is not None and _matches(t, args))]
            report = analysis.analyze_targets(pass_targets, options, progress=_progress(args))
            skipped += len(report.skipped)
            for result in report.analyzed:
                entry = result.to_dict()
                entries.append(entry)
                if result.has_findings or len(report.analyzed) <= 12:
                    rows.append((result.label, entry["action"] or "", entry["rotation_mode"], entry["keys"],
                                 len(entry["gimbal_regions"]), len(entry["quaternion_flips"]),
                                 len(result.discontinuity_frames), entry["best_order"]))
            for warning in report.warnings:
                print(f"warning: {warning}", file=sys.stderr)
        counts = {"targets": len(entries),
                  "gimbal_regions": sum(len(e["gimbal_regions"]) for e in entries),
                  "quaternion_flips": sum(len(e["quaternion_flips"]) for e in entries),
                  "euler_discontinuities": sum(len({d["frame"] for d in e["euler_discontinuities"]})
                                               for e in entries)}
        for key in totals:
            totals[key] += counts[key]
        print(f"{path}: {counts['targets']} targets; {counts['gimbal_regions']} gimbal-lock regions, "
              f"{counts['quaternion_flips']} quaternion sign flips, "
              f"{counts['euler_discontinuities']} Euler discontinuities")
        _print_table(rows, ("target", "action", "mode", "keys", "gimbal regions", "sign flips",
                            "discontinuities", "best order"))
        files.append({"path": str(path), "targets": entries})
    report = new_report(files)
    report["summary"] = {"files": len(files), **totals}
    findings = totals["gimbal_regions"] + totals["quaternion_flips"] + totals["euler_discontinuities"]
    return report, (EXIT_FINDINGS if args.strict and findings else EXIT_OK)


def _matches(target, args):
    if args.objects and not fnmatch.fnmatchcase(target.owner.name, args.objects):
        return False
    if args.bones and not (target.bone_name is not None and fnmatch.fnmatchcase(target.bone_name, args.bones)):
        return False
    return True


def _fidelity_entries(results, identities, worst_key="worst_deviation_deg"):
    entries = []
    for item in results:
        # (a target that plays the same curves as a selected one may be in the results unselected)
        entry = dict(identities.get(item.label) or dict(zip(("object", "bone"), (item.label.split(" / ", 1) + [None])[:2])))
        entry.update({"status": item.status.lower(), "reason": item.reason,
                      "worst_deviation_deg": getattr(item, worst_key), "worst_frame": item.worst_frame})
        entries.append(entry)
    return entries


def _run_fix(args):
    from . import fixes

    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet)
    targets = select_targets(args.objects, args.bones)
    identities = {target.label: target_identity(target) for target in targets}
    modes = {target.label: target.rotation_mode for target in targets}
    both = not (args.flips or args.euler)
    entries, changed = [], False
    for wanted, run in (("flips", fixes.fix_quaternion_flips), ("euler", fixes.euler_filter)):
        if not (both or getattr(args, wanted)):
            continue
        result = run(targets, progress=_progress(args))
        if not both or result.fixed or result.unchanged:  # by default, each fix speaks for its own targets
            print(f"{args.file}: {result.summary()}")
        changed |= bool(result.fixed)
        for warning in result.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        for entry, item in zip(_fidelity_entries(result.results, identities), result.results):
            if item.status == "SKIPPED" and both:
                continue  # a quaternion target is not for the Euler filter, and the other way round
            entry.update({"fix": wanted, "rotation_mode": modes.get(item.label, entry.get("rotation_mode")),
                          "worst_at_keys_deg": item.worst_pose_change_deg, "problems_fixed": item.problems_fixed,
                          "keys_changed": item.keys_changed, "keys_added": item.keys_added})
            entries.append(entry)
    return _edited_file_report(args, out, entries, changed,
                               problems_fixed=sum(e["problems_fixed"] for e in entries))


def _run_rebake(args):
    from . import rebake

    if args.step < 1:
        raise UsageError("--step must be at least 1")
    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet)
    targets = select_targets(args.objects, args.bones)
    identities = {target.label: target_identity(target) for target in targets}
    options = rebake.RebakeOptions(interpolation=args.interpolation, timing=args.timing, step=args.step,
                                   adaptive=args.adaptive, tolerance_deg=args.tolerance)
    result = rebake.rebake_targets(targets, options, progress=_progress(args))
    print(f"{args.file}: {result.summary()}")
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    entries = _fidelity_entries(result.results, identities)
    for entry, item in zip(entries, result.results):
        entry.update({"rotation_mode": item.mode, "frame_range": list(item.frame_range),
                      "keys": item.keys_after, "keys_before": item.keys_before,
                      "worst_at_keys_deg": item.worst_at_keys_deg})
    _print_table([(e["object"] + (f" / {e['bone']}" if e["bone"] else ""), e["rotation_mode"], e["status"],
                   e["keys_before"], e["keys"], f"{e['worst_deviation_deg']:.3g}", e["reason"]) for e in entries],
                 ("target", "mode", "status", "keys before", "keys", "worst deg", "note"))
    return _edited_file_report(args, out, entries, bool(result.rebaked), rebaked=len(result.rebaked))


_COMMANDS = {"analyze": _run_analyze, "convert": _run_convert, "fix": _run_fix, "rebake": _run_rebake}


def _opened_for_edit(args, constrained=False):
    """Check the tolerance, load the file; (output path, targets, their report identities).
    `constrained`: the targets are what constraints move (``visualbake.constrained_targets``)."""
    import bpy

    from . import visualbake

    if not args.tolerance > 0:
        raise UsageError("--tolerance must be positive")
    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet)
    targets = ([t for t in visualbake.constrained_targets(bpy.data.objects) if _matches(t, args)] if constrained
               else select_targets(args.objects, args.bones))
    return out, targets, {target.label: target_identity(target) for target in targets}


def _said(args, result, step=None):
    """Print a library report's summary line (of one `step`) and its warnings."""
    print(f"{args.file}: {step + ': ' if step else ''}{result.summary()}")
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)


def _keys_entries(results, identities):
    entries = _fidelity_entries(results, identities)
    for entry, item in zip(entries, results):
        entry.update({"rotation_mode": item.mode, "keys": item.keys_after})
        if hasattr(item, "keys_before"):
            entry["keys_before"] = item.keys_before
    return entries


def _keys_table(entries, before=True):
    rows = [(e["object"] + (f" / {e['bone']}" if e["bone"] else ""), e["rotation_mode"], e["status"])
            + ((e["keys_before"],) if before else ()) + (e["keys"], f"{e['worst_deviation_deg']:.3g}", e["reason"])
            for e in entries]
    _print_table(rows, ("target", "mode", "status") + (("keys before",) if before else ())
                 + ("keys", "worst deg", "note"))


def _run_simplify(args):
    from . import simplify

    out, targets, identities = _opened_for_edit(args)
    result = simplify.simplify_targets(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected),
                                       progress=_progress(args))
    _said(args, result)
    entries = _keys_entries(result.results, identities)
    _keys_table(entries)
    return _edited_file_report(args, out, entries, bool(result.simplified), simplified=len(result.simplified))


_COMMANDS["simplify"] = _run_simplify


def _run_bake(args):
    from . import visualbake

    if args.step is not None and args.step < 1:
        raise UsageError("--step must be at least 1")
    out, targets, identities = _opened_for_edit(args, constrained=True)
    try:
        options = visualbake.BakeOptions(args.tolerance, args.step, tuple(args.frames) if args.frames else None,
                                         args.clear_constraints)
        result = visualbake.bake_visual(targets, options, progress=_progress(args))
    except ValueError as error:
        raise UsageError(str(error)) from None
    _said(args, result)
    entries = _keys_entries(result.results, identities)
    for entry, item in zip(entries, result.results):
        entry.update({"frames": item.frames_sampled, "constraints_removed": item.constraints_removed})
    _keys_table(entries, before=False)
    return _edited_file_report(args, out, entries, bool(result.baked), baked=len(result.baked))


_COMMANDS["bake"] = _run_bake


def _run_cleanup(args):
    from . import cleanup, simplify

    out, targets, identities = _opened_for_edit(args)
    result = cleanup.clean_up(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected),
                              progress=_progress(args))
    steps, entries = {}, []
    for name, report in result.steps:
        _said(args, report, name)
        if name == "simplify":
            step_entries = _keys_entries(report.results, identities)
        else:
            step_entries = _fidelity_entries(report.results, identities)
            for entry, item in zip(step_entries, report.results):
                entry.update({"problems_fixed": item.problems_fixed, "keys_changed": item.keys_changed})
        for entry in step_entries:
            entry["step"] = name
        steps[name] = {"summary": report.summary(), "targets": step_entries}
        entries.extend(step_entries)
    _keys_table([e for e in steps["simplify"]["targets"] if e["status"] == "simplified"])
    report, status = _edited_file_report(args, out, entries, bool(result.changed),
                                         problems_fixed=sum(e.get("problems_fixed", 0) for e in entries),
                                         simplified=len(result.step("simplify").simplified))
    report["files"][0]["steps"] = steps
    return report, status


_COMMANDS["cleanup"] = _run_cleanup
_COMMANDS["translate"] = translate_cli.run


def main(argv=None):
    """Run one subcommand; returns the exit status (never raises for bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        runner = _COMMANDS.get(args.command)
        if runner is None:
            raise UsageError(f"rotation_doctor {args.command}: not available yet")
        report, status = runner(args)
        if args.json is not None:
            write_json(report, args.json)
            if not args.quiet:
                print(f"report: {args.json}", file=sys.stderr)
        return status
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # the reader of stdout went away (`| head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_FINDINGS
    except SystemExit as exit_request:  # --help
        return int(exit_request.code or 0)


def cli_command(argv):
    """Handler for ``bpy.utils.register_cli_command("rotation_doctor", ...)``."""
    return main(argv)
