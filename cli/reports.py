# SPDX-License-Identifier: GPL-3.0-or-later
"""The JSON report of the command line: its shape (schema 1, README.md), its summary and exit status,
and its text (strict JSON: never NaN or Infinity).

Shared by one run, ``--jobs`` and ``merge``, so that their reports agree.
"""

import json
import math
from pathlib import Path

from .exit_codes import EXIT_FINDINGS, EXIT_OK, EXIT_USAGE

SCHEMA = 1


def version():
    import tomllib
    with open(Path(__file__).resolve().parent.parent / "blender_manifest.toml", "rb") as stream:
        return tomllib.load(stream)["version"]


def new_report(files, command=None):
    import bpy

    report = {"schema": SCHEMA, "tool": "rotation_doctor", "version": version(),
              "blender": bpy.app.version_string.split()[0]}
    if command is not None:
        report["command"] = command
    report["files"] = files
    return report


def summarize(command, files, counts=None):
    """The summary of a report's file entries: the same for one run, for --jobs and for merge.

    Parameters
    ----------
    command : str
    files : list of dict
        File entries of the report (with ``targets``, or an ``error``).
    counts : dict, optional
        Command-specific counts already known (one run), or to be combined (merge: summed; worst
        figures: the largest). Analysis counts are always recomputed from the targets.
    """
    entries = [entry for file in files for entry in file.get("targets", ())]
    summary = {"files": len(files)}
    if command == "analyze":
        analyzed = [e for e in entries if e.get("status", "analyzed") == "analyzed"]
        summary.update({
            "targets": len(analyzed),
            "gimbal_regions": sum(len(e["gimbal_regions"]) for e in analyzed),
            "quaternion_flips": sum(len(e["quaternion_flips"]) for e in analyzed),
            "euler_discontinuities": sum(len({d["frame"] for d in e["euler_discontinuities"]}) for e in analyzed)})
    else:
        summary["targets"] = len(entries)
        summary.update(counts or {})
        summary["worst_deviation_deg"] = max((e.get("worst_deviation_deg") or 0.0 for e in entries), default=0.0)
    summary["skipped"] = sum(e.get("status") == "skipped" for e in entries)
    summary["files_with_errors"] = sum("error" in file for file in files)
    return summary


def analysis_status(report, strict, keep_going=False):
    """0, 1 (with `strict`: something found or skipped) or 2 (a file could not be read; with
    `keep_going` that file's error is in the report and the run still counts as done)."""
    summary = report["summary"]
    if summary["files_with_errors"] and not keep_going:
        return EXIT_USAGE
    findings = summary["gimbal_regions"] + summary["quaternion_flips"] + summary["euler_discontinuities"]
    return EXIT_FINDINGS if strict and (findings or summary["skipped"]) else EXIT_OK


NOT_A_NUMBER_REASON = "not a finite number (JSON has no NaN or Infinity): written as null"


def report_text(report):
    """The report as strict JSON text (``allow_nan=False``): a NaN or infinite number, which JSON
    cannot hold, is written as null and named, with its place, in the report's ``nulls``."""
    nulls = []
    clean = _finite_or_null(report, "", nulls)
    if nulls:
        clean["nulls"] = [{"where": where, "was": was, "reason": NOT_A_NUMBER_REASON} for where, was in nulls]
    return json.dumps(clean, indent=2, allow_nan=False) + "\n"


def _finite_or_null(value, where, nulls):
    if isinstance(value, float) and not math.isfinite(value):
        nulls.append((where, repr(value)))
        return None
    if isinstance(value, dict):
        return {key: _finite_or_null(item, f"{where}.{key}" if where else str(key), nulls)
                for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_null(item, f"{where}[{index}]", nulls) for index, item in enumerate(value)]
    return value
