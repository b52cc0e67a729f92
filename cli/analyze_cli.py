# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor analyze FILE...`: gimbal lock, quaternion sign flips and Euler discontinuities, per
target, in one process or in ``--jobs`` workers (``workers.py``); the file is not changed."""

import sys
import traceback

from ..operations import identifiers
from ..operations.report import Status, TakeLeftAlone, plural, takes_left_alone_in_short
from ..rotmath import EULER_ORDERS
from . import arguments, farm, workers
from .edits import take_passes, pass_label, takes_as_json, takes_left_alone, validated
from .errors import FileError, Stopped, UsageError
from .exit_codes import EXIT_OK
from .loading import load
from .reports import analysis_status, new_report, summarize
from .safe_points import checkpoint, progress
from .tables import blank_if_skipped, name_cells, print_table, warnings_in_short
from .targets import PYTHON_DRIVER_REASON, python_driven, select_targets, target_identity


def add_arguments(sub):
    arguments.input_files(sub)
    sub.add_argument("--threshold", type=float, default=identifiers.DEFAULT_THRESHOLD_DEG, metavar="DEG",
                     help="gimbal margin, in degrees, below which frames count as near lock (default "
                          f"{identifiers.DEFAULT_THRESHOLD_DEG:g})")
    sub.add_argument("--order", choices=EULER_ORDERS, default=identifiers.DEFAULT_GIMBAL_ORDER,
                     help="Euler order in which quaternion and axis-angle targets are judged (default "
                          f"{identifiers.DEFAULT_GIMBAL_ORDER})")
    sub.add_argument("--all-actions", action="store_true",
                     help="also analyze actions in NLA tracks and unused takes (an FBX file's other takes)")
    sub.add_argument("--jobs", type=int, default=1, metavar="N",
                     help="analyse the files in N worker processes (default 1: one by one)")
    arguments.suppressed_worker_folder(sub)
    arguments.common(sub, json_help="write the report as JSON to this file")


def run(args):
    options = _options(args)

    def entry_of(path, of):
        return entry_or_error(path, of, options)
    if args.worker_folder is not None:
        farm.watch_parent()
        workers.work_as_worker(args, args.worker_folder, entry_of)
        return new_report([], "analyze"), EXIT_OK
    if args.workers is not None:
        files = workers.analyze_in_workers(args, args.workers, entry_of, print_analyzed_file)
    else:
        files = []
        for path in args.files:
            checkpoint()
            files.append(entry_of(path, args))
            print_analyzed_file(files[-1])
    report = new_report(files, "analyze")
    report["summary"] = summarize("analyze", files)
    return report, analysis_status(report, args.strict, args.keep_going)


def _options(args):
    from ..operations import analysis

    return validated(analysis.AnalysisOptions(threshold_deg=args.threshold, gimbal_order=args.order))


def entry_or_error(path, args, options):
    """The report entry of one file's analysis, or an entry with the error when the file fails."""
    try:
        return _analyze_file(path, args, options)
    except FileError as error:
        return {"path": str(path), "error": error.reason, "targets": []}
    except (Stopped, UsageError):
        raise
    except Exception as error:  # our bug or Blender's: this file fails, the others are still processed
        if args.verbose:
            traceback.print_exc()
        return {"path": str(path), "error": f"internal error ({type(error).__name__}: {error})", "targets": []}


def _analyze_file(path, args, options):
    """One file's report entry: its targets (analysed or skipped with a reason) and warnings."""
    load(path, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    entries, warnings, labels = [], [], set()
    for action_name, pass_targets in take_passes(targets, args.all_actions):
        labels.update(t.label for t in pass_targets)
        pass_entries, pass_warnings = _analyzed_pass(pass_targets, options,
                                                     progress(args, label=pass_label(action_name, args)))
        entries.extend(pass_entries)
        warnings.extend(pass_warnings)
    entry = {"path": str(path), "targets": entries}
    left_alone = takes_left_alone(targets, args.all_actions)
    if left_alone:
        entry["takes_left_alone"] = takes_as_json(left_alone)
    short = warnings_in_short(warnings, labels)
    if short:
        entry["warnings"] = short
    return entry


def _analyzed_pass(targets, options, show_progress):
    """The entries and warnings of one pass's analysis; a target whose Python driver is not run is
    skipped: nothing true can be said of its motion."""
    from ..operations import analysis

    scripted = python_driven(targets)
    report = analysis.analyze_targets([t for t in targets if t.names not in scripted], options,
                                      progress=show_progress)
    results = {result.names: result for result in report.results}
    entries = []
    for target in targets:
        result = results.get(target.names)
        if result is None:
            result = analysis.TargetAnalysis.of(target, action_name=target_identity(target)["action"],
                                                rotation_mode=target.rotation_mode, status=Status.SKIPPED,
                                                reason=PYTHON_DRIVER_REASON)
        entry = result.to_dict()
        entry.update({"status": result.status_word, "reason": result.reason})
        entries.append(entry)
    return entries, report.warnings


def print_analyzed_file(entry):
    """What one file's analysis prints: the same one by one and from --jobs workers' reports."""
    if "error" in entry:
        print(f"error: {entry['path']}: {entry['error']}", file=sys.stderr, flush=True)
        return
    print(_file_line(entry))
    targets = entry["targets"]
    analyzed = [t for t in targets if t["status"] == "analyzed"]
    shown = [t for t in targets if t["status"] == "skipped" or len(analyzed) <= 12 or
             t["gimbal_regions"] or t["quaternion_flips"] or t["euler_discontinuities"]]
    header, names = name_cells(targets)
    print_table([(*names(t), t["rotation_mode"], blank_if_skipped(t, t["keys"]),
                  blank_if_skipped(t, len(t["gimbal_regions"])), blank_if_skipped(t, len(t["quaternion_flips"])),
                  blank_if_skipped(t, len({d["frame"] for d in t["euler_discontinuities"]})),
                  t["best_order"], t["reason"]) for t in shown],
                (*header, "mode", "keys", "gimbal regions", "sign flips", "discontinuities", "best order", "note"))
    sys.stdout.flush()
    for warning in entry.get("warnings", ()):
        print(f"warning: {warning}", file=sys.stderr, flush=True)


def _file_line(entry):
    """The file's line: its counts, what was skipped and the takes left alone."""
    counts = summarize("analyze", [entry])
    line = (f"{entry['path']}: {plural(counts['targets'], 'target')}; "
            f"{plural(counts['gimbal_regions'], 'gimbal-lock region')}, "
            f"{plural(counts['quaternion_flips'], 'quaternion sign flip')}, "
            f"{plural(counts['euler_discontinuities'], 'Euler discontinuity', 'Euler discontinuities')}")
    if counts["skipped"]:
        line += f"; {counts['skipped']} skipped"
    left_alone = takes_left_alone_in_short([TakeLeftAlone(t["action"], t["reason"])
                                            for t in entry.get("takes_left_alone", ())])
    return line + (f"; {left_alone}" if left_alone else "")
