# SPDX-License-Identifier: GPL-3.0-or-later
"""The result of the last Convert, Fix and Re-bake as the panels show it, kept on the scene.

Ctrl+Z restores the scene's data as it was before an operation, and Ctrl+Shift+Z as it was after: a
result kept there (``scene.rotation_doctor.result_<key>``, a ``properties.RotationDoctorResult``) is
always the one that belongs to the curves on screen. A Python dict would survive the undo and show a
result that no longer happened.

The lines are short enough for the sidebar at its default width (291 pixels at UI scale 1); the whole
story (the report's ``summary()``, what was skipped and why, the warnings) is the result's ``summary``,
which the panel shows as a tooltip.
"""

from ..operations import checks

#: The operations with a result box, and the scene setting that keeps each one's result.
RESULT_KEYS = ("convert", "fix_quaternion_flips", "euler_filter", "rebake", "simplify", "bake_visual", "clean_up")


def result_attribute(key):
    return f"result_{key}"


def stored_result(scene, key):
    """The scene's kept result of an operation, or None when it has none (or no settings)."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None or key not in RESULT_KEYS:
        return None
    result = getattr(settings, result_attribute(key))
    return result if result.has_result else None


def _short_name(label):
    """ "LeftKnee" for "Rig_Take / LeftKnee": the bone is what an animator looks for."""
    return label.rpartition(" / ")[2]


def fidelity_lines(report, verb, path="the original"):
    """The last run of convert or re-bake in a few short lines: what, how many, the worst and where.

    Parameters
    ----------
    report : conversion.ConversionReport or rebake.RebakeReport, or None
    verb : str
        "Converted" or "Re-baked".
    path : str
        What the deviation is measured from: "the original", "the SLERP path", ...

    Returns
    -------
    list of (text, icon)
    """
    if report is None:
        return []
    done = [r for r in report.results if r.status in {"CONVERTED", "REBAKED"}]
    skipped = [r for r in report.results if r.status == "SKIPPED"]
    lines = []
    if not done:
        lines.append((f"Nothing {verb.lower()}", "INFO"))
    else:
        lines.append((f"{verb} {checks.plural(len(done), 'target')}", "CHECKMARK"))
        worst = max(done, key=lambda r: r.worst_deviation_deg)
        # Keys Only may move the in-betweens: say so where it shows.
        moved = (getattr(report.options, "method", "") == "KEYS" and worst.worst_deviation_deg > 0.01
                 and getattr(worst, "worst_between_keys", False))
        lines.append((f"Worst {worst.worst_deviation_deg:.3g}° from {path}", "ERROR" if moved else "BLANK1"))
        if worst.worst_frame is not None and worst.worst_deviation_deg > 0:
            lines.append((f"at frame {worst.worst_frame:g} on {_short_name(worst.label)}", "BLANK1"))
        if moved:
            lines.append(("Between keys: Adaptive is exact", "BLANK1"))
    if skipped:
        lines.append((f"Skipped {checks.plural(len(skipped), 'target')}", "INFO"))
    if report.warnings:
        lines.append((checks.plural(len(report.warnings), "warning"), "ERROR"))
    return lines


def fix_lines(report):
    """The last run of a fix (``fixes.FixReport``) in a few short lines: what was fixed, the pose kept.

    Returns
    -------
    list of (text, icon)
    """
    if report is None:
        return []
    fixed, unchanged, skipped = report.fixed, report.unchanged, report.skipped
    lines = []
    if not fixed:
        if unchanged:
            lines.append((f"Nothing to fix on {checks.plural(len(unchanged), 'target')}", "CHECKMARK"))
        else:
            lines.append(("Nothing fixed", "INFO"))
    else:
        targets = checks.plural(len(fixed), "target")
        if report.operation == "QUATERNION_FLIPS":
            flips = sum(r.problems_fixed for r in fixed)
            lines.append((f"Removed {checks.plural(flips, 'flip')} on {targets}", "CHECKMARK"))
        else:
            wraps = sum(r.wraps_fixed for r in fixed)
            branch_flips = sum(r.branch_flips_fixed for r in fixed)
            lines.append((f"Filtered {targets}", "CHECKMARK"))
            lines.append((f"{checks.plural(wraps, 'wrap')}, {checks.plural(branch_flips, 'branch flip')}",
                          "BLANK1"))
        at_keys = max(r.worst_pose_change_deg for r in fixed)
        lines.append((f"Poses at keys kept (≤ {at_keys:.2g}°)", "BLANK1"))
        moved = max(fixed, key=lambda r: r.worst_deviation_deg)
        if moved.worst_frame is not None and moved.worst_deviation_deg > at_keys:
            lines.append((f"In-betweens ≤ {checks.degrees_up(moved.worst_deviation_deg)}° "
                          f"(frame {moved.worst_frame:g})", "BLANK1"))
    if skipped:
        lines.append((f"Skipped {checks.plural(len(skipped), 'target')}", "INFO"))
    if report.warnings:
        lines.append((checks.plural(len(report.warnings), "warning"), "ERROR"))
    return lines


def _outcome_lines(report, done, first, second, extra=()):
    """A report's lines: what was done (`first`, `second`, then `extra`), or its summary; the first skip."""
    if report is None:
        return []
    if not done:
        return [(report.summary()[:80], "INFO")]
    lines = [(first, "CHECKMARK"), (second, "BLANK1")] + [(text, "BLANK1") for text in extra]
    if report.skipped:
        lines.append((f"Skipped {len(report.skipped)}: {report.skipped[0].reason}"[:80], "ERROR"))
    return lines


def simplify_lines(report):
    """The last Simplify (or Clean Up's simplify step) in a few lines: keys before and after, the worst."""
    done = report.simplified if report is not None else []
    if not done:
        return _outcome_lines(report, done, "", "")
    worst = report.worst
    where = [f"at frame {worst.worst_frame:g} on {worst.label}"] if worst.worst_frame is not None else []
    return _outcome_lines(
        report, done, f"Simplified {checks.plural(len(done), 'target')}: {sum(r.keys_before for r in done)} to "
        f"{sum(r.keys_after for r in done)} keys",
        f"Worst {worst.worst_deviation_deg:.3g}° (tolerance {report.options.tolerance_deg:g}°)", where)


def bake_lines(report):
    """The last Bake Visual: keys written, the worst from what was shown, constraints removed."""
    done = report.baked if report is not None else []
    if not done:
        return _outcome_lines(report, done, "", "")
    worst = max(done, key=lambda r: r.worst_deviation_deg)
    removed = sum(r.constraints_removed for r in done)
    return _outcome_lines(report, done, f"Baked {checks.plural(len(done), 'target')}: {sum(r.keys_after for r in done)} keys",
                          f"Worst {worst.worst_deviation_deg:.3g}° from what was shown",
                          [f"Removed {checks.plural(removed, 'constraint')}"] if removed else [])


def cleanup_lines(report):
    if report is None:
        return []
    flips, euler = report.step("flips"), report.step("euler")
    return ([(f"Sign flips fixed: {sum(r.problems_fixed for r in flips.fixed)}", "BLANK1"),
             (f"Euler discontinuities fixed: {sum(r.problems_fixed for r in euler.fixed)}", "BLANK1")]
            + simplify_lines(report.step("simplify")))


def lines_of(key, report):
    """The panel's lines for the report of operation ``key``."""
    if key == "convert":
        return fidelity_lines(report, "Converted")
    if key == "rebake":
        return fidelity_lines(report, "Re-baked", f"the {report.options.interpolation} path")
    if key == "simplify":
        return simplify_lines(report)
    if key == "bake_visual":
        return bake_lines(report)
    if key == "clean_up":
        return cleanup_lines(report)
    return fix_lines(report)


def _results_of(report):
    """Every per-target result of a report (a Clean Up report's of all its steps)."""
    if hasattr(report, "steps"):
        return [result for _, step in report.steps for result in step.results]
    return list(report.results)


def details_of(report):
    """The long form: the report's summary, then each skipped target's reason and each warning."""
    lines = [report.summary()]
    lines += [f"Skipped {r.label}: {r.reason}" for r in _results_of(report) if r.status == "SKIPPED"]
    lines += list(report.warnings)
    return "\n".join(lines)


def _changed_and_worst(report):
    """(changed results, worst result, its worst angle) of any of the report types."""
    changed = [r for r in _results_of(report) if r.status in {"CONVERTED", "REBAKED", "FIXED", "SIMPLIFIED", "BAKED"}]
    if not changed:
        return changed, None, 0.0
    angle = lambda r: r.worst_deviation_deg  # noqa: E731  (what the motion did, at any time, for every kind)
    worst = max(changed, key=angle)
    return changed, worst, angle(worst)


def store_result(scene, key, report):
    """Keep what the panel of operation ``key`` shows of ``report`` on the scene (replacing the last)."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None:
        return
    result = getattr(settings, result_attribute(key))
    result.lines.clear()
    for text, icon in lines_of(key, report):
        line = result.lines.add()
        line.text, line.icon = text, icon
    changed, worst, worst_deg = _changed_and_worst(report)
    result.summary = details_of(report)
    result.changed = len(changed)
    result.skipped = sum(r.status == "SKIPPED" for r in _results_of(report))
    result.worst_deg = worst_deg
    result.has_worst_frame = worst is not None and worst.worst_frame is not None
    result.worst_frame = worst.worst_frame if result.has_worst_frame else 0.0
    result.worst_label = worst.label if worst is not None else ""
    result.has_result = True


def clear_results(scene):
    settings = getattr(scene, "rotation_doctor", None)
    for key in RESULT_KEYS if settings is not None else ():
        result = getattr(settings, result_attribute(key))
        result.lines.clear()
        result.has_result = False
        result.summary = result.worst_label = ""
