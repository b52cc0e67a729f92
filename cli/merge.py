# SPDX-License-Identifier: GPL-3.0-or-later
"""``merge``: the JSON reports of separate runs (a farm's tasks, a CI matrix) as the report of one.

A farm's merge step sees a folder of parts, some missing when tasks failed: ``merge FOLDER`` reads
every ``*.json`` in it (sorted by name; hidden files, such as a killed task's temporary, are not
parts), and ``--expect N`` (or ``--expect FILES/PER_TASK``, what a farm knows at submission) names
the parts that are not there, in the merged report (``missing_parts``) and in the exit status (3).
A part that is not a report of ours is refused with its name and what is wrong with it.
"""

import json
import math
import os
import re
import stat
import sys
from pathlib import Path

from ..operations.report import plural
from .errors import UsageError
from .exit_codes import EXIT_FINDINGS, EXIT_OK, EXIT_PARTS_MISSING, EXIT_USAGE
from .reports import SCHEMA, analysis_status, summarize, version

_GENERIC_SUMMARY_KEYS = ("files", "targets", "skipped", "files_with_errors", "worst_deviation_deg")
_COMMAND_OF_SUMMARY = (("gimbal_regions", "analyze"), ("converted", "convert"), ("problems_fixed", "fix"),
                       ("rebaked", "rebake"))


def part_name(index):
    """The file name of a farm task's part (`index` counts the tasks from 0): merge --expect looks for it."""
    return f"part-{index:05d}.json"


def add_arguments(merge):
    """The ``merge`` subcommand's arguments (``commands.py`` declares it)."""
    merge.add_argument("files", nargs="+", type=Path, metavar="REPORT",
                       help="JSON reports of one subcommand, or folders of them (a farm's parts)")
    merge.add_argument("--expect", metavar="N", type=_expected_parts,
                       help="N parts are expected (part-00000.json ...), or FILES/PER_TASK: those missing are "
                            "named and the exit status is 3")
    merge.add_argument("--json", metavar="OUT", type=Path, help="write the combined report here")
    merge.add_argument("--strict", action="store_true", help="exit 1 as --strict would have for one run")
    merge.add_argument("--keep-going", action="store_true",
                       help="a file that could not be read is in the report, and does not make the status 2")
    merge.add_argument("--quiet", action="store_true", help="nothing on stderr but errors")


def _expected_parts(text):
    """``N`` parts, or ``FILES/PER_TASK``: as many parts as tasks of PER_TASK files take FILES."""
    match = re.fullmatch(r"\s*(\d+)\s*(?:/\s*(\d+)\s*)?", text)
    if match is None or (match.group(2) is not None and int(match.group(2)) < 1):
        raise UsageError(f"merge: --expect takes a number of parts, or FILES/PER_TASK (such as 20/4), got {text!r}")
    files, per_task = int(match.group(1)), match.group(2)
    return files if per_task is None else math.ceil(files / int(per_task))


def _reports_given(paths):
    """The report files: each path given, and every ``*.json`` of each folder given (sorted)."""
    found = []
    for path in paths:
        if path.is_dir():
            found.extend(sorted(p for p in path.glob("*.json") if not p.name.startswith(".")))
        else:
            found.append(path)
    return found


class _NotJsonNumber(ValueError):
    pass


def _refuse_constant(name):
    raise _NotJsonNumber(name)


def read_report(path):
    """(report, its subcommand) of one report file; UsageError naming the file and what is wrong."""
    try:
        mode = path.stat().st_mode
    except OSError:
        raise UsageError(f"{path}: no such file") from None
    if not stat.S_ISREG(mode):
        raise UsageError(f"{path}: not a regular file (a folder, FIFO or device): not a report")
    try:
        report = json.loads(path.read_text(encoding="utf-8"), parse_constant=_refuse_constant)
    except _NotJsonNumber as error:
        raise UsageError(f"{path}: not a JSON report ({error} is not a JSON number, and this version never writes "
                         "it: make the report again)") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise UsageError(f"{path}: not a JSON report ({error})") from None
    if not (isinstance(report, dict) and report.get("tool") == "rotation_doctor" and isinstance(report.get("files"), list)):
        raise UsageError(f"{path}: not a rotation_doctor report")
    if report.get("schema") != SCHEMA:
        raise UsageError(f"{path}: report schema {report.get('schema')!r}; this version reads schema {SCHEMA}")
    if not isinstance(report.get("summary", {}), dict):
        raise UsageError(f"{path}: a malformed report: its summary is not an object")
    command = report.get("command") or next(
        (name for key, name in _COMMAND_OF_SUMMARY if key in report.get("summary", {})), None)
    problem = _shape_problem(report, command)
    if problem is not None:
        raise UsageError(f"{path}: a malformed report: {problem}")
    return report, command


def _shape_problem(report, command):
    """What in a report is not as schema 1 says (what merge relies on), or None."""
    if report.get("command") is not None and not isinstance(report["command"], str):
        return "its command is not a string"
    for index, file in enumerate(report["files"]):
        where = f"files[{index}]"
        if not isinstance(file, dict):
            return f"{where} is not an object"
        if not isinstance(file.get("path"), str):
            return f"{where} has no path"
        if "error" in file and not isinstance(file["error"], str):
            return f"{where}.error is not a string"
        targets = file.get("targets")
        if not isinstance(targets, list) or not all(isinstance(target, dict) for target in targets):
            return f"{where}.targets is not a list of objects"
        for number, target in enumerate(targets):
            problem = _target_problem(target, command)
            if problem is not None:
                return f"{where}.targets[{number}]{problem}"
    return None


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _target_problem(target, command):
    """What in one target entry summarize() could not count, or None."""
    if not isinstance(target.get("status", ""), str):
        return ".status is not a string"
    if command == "analyze" and target.get("status", "analyzed") == "analyzed":
        for key in ("gimbal_regions", "quaternion_flips", "euler_discontinuities"):
            if not isinstance(target.get(key), list):
                return f".{key} is not a list"
        if not all(isinstance(jump, dict) and _is_number(jump.get("frame")) for jump in target["euler_discontinuities"]):
            return ".euler_discontinuities has an entry without a frame"
    deviation = target.get("worst_deviation_deg")
    if deviation is not None and not _is_number(deviation):
        return ".worst_deviation_deg is not a number"
    return None


def merge_reports(reports):
    """One report of the files of many (same subcommand), in the order given, its summary recomputed.

    Parameters
    ----------
    reports : list of (path, report dict, command)
    """
    commands = {command for _, _, command in reports}
    if len(commands) > 1:
        raise UsageError("the reports are of different subcommands (" + ", ".join(
            f"{path}: {command}" for path, _, command in reports) + "); merge the reports of one subcommand")
    command = commands.pop() if commands else None
    files = [file for _, report, _ in reports for file in report["files"]]
    counts = {}
    if command != "analyze":
        for _, report, _ in reports:
            for key, value in report.get("summary", {}).items():
                if key in _GENERIC_SUMMARY_KEYS or isinstance(value, bool) or not isinstance(value, (int, float)):
                    continue
                counts[key] = max(counts.get(key, value), value) if key.startswith("worst") else counts.get(key, 0) + value
    blenders = sorted({str(report.get("blender", "")) for _, report, _ in reports})
    merged = {"schema": SCHEMA, "tool": "rotation_doctor", "version": version(), "blender": ", ".join(blenders)}
    if command is not None:
        merged["command"] = command
    merged["files"] = files
    merged["summary"] = summarize(command, files, counts)
    return merged


def _same_place(file, folder):
    return Path(os.path.realpath(file)).parent == Path(os.path.realpath(folder))


def missing_parts(expected, paths):
    """The names of the `expected` farm parts (``part_name(0)`` ...) not among `paths`."""
    present = {path.name for path in paths}
    return [part_name(index) for index in range(expected) if part_name(index) not in present]


def run_merge(args):
    paths = _reports_given(args.files)
    if args.json is not None and any(_same_place(args.json, path) for path in args.files if path.is_dir()):
        raise UsageError(f"{args.json}: --json is in a folder of parts being merged; the next merge would read "
                         "it as a part: write it elsewhere")
    missing = missing_parts(args.expect, paths) if args.expect is not None else []
    if not paths and not missing:
        raise UsageError(f"merge: no report in {', '.join(map(str, args.files))}")
    reports = [(path, *read_report(path)) for path in paths]
    merged = merge_reports(reports)
    if missing:
        merged["missing_parts"] = missing
    _print_merged(merged, len(reports))
    if missing:
        shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
        print(f"error: {plural(len(missing), 'part')} of {args.expect} missing (their tasks failed or did not "
              f"run): {shown}", file=sys.stderr)
        return merged, EXIT_PARTS_MISSING
    return merged, _merged_status(merged, args)


def _print_merged(merged, report_count):
    summary = merged["summary"]
    details = ", ".join(f"{key} {value:.3g}" if isinstance(value, float) else f"{key} {value}"
                        for key, value in summary.items() if key != "files")
    print(f"merged {plural(report_count, 'report')}: {plural(summary['files'], 'file')}; {details}")
    for file in merged["files"]:
        if "error" in file:
            print(f"error: {file['path']}: {file['error']}", file=sys.stderr)


def _merged_status(merged, args):
    """The exit status one run over every file would have had."""
    summary = merged["summary"]
    if summary["files_with_errors"] and not args.keep_going:
        return EXIT_USAGE
    if merged.get("command") == "analyze":
        return analysis_status(merged, args.strict, keep_going=True)
    return EXIT_FINDINGS if args.strict and summary["skipped"] else EXIT_OK
