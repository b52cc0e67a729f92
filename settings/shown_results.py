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

from ..operations import fixes
from ..operations.report import degrees_up


def plural(count, singular, plural_form=None):
    """ "1 key", "1,204 keyed frames": ``report.plural`` with thousands separated, for the panels."""
    return f"{count:,} {singular if count == 1 else (plural_form or singular + 's')}"

#: The operations with a result box, and the scene setting that keeps each one's result.
RESULT_KEYS = ("convert", "fix_quaternion_flips", "euler_filter", "rebake", "simplify", "bake_visual", "clean_up",
               "smooth")


def result_attribute(key):
    return f"result_{key}"


def stored_result(scene, key):
    """The scene's kept result of an operation, or None when it has none (or no settings)."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None or key not in RESULT_KEYS:
        return None
    result = getattr(settings, result_attribute(key))
    return result if result.has_result else None


def _short_name(outcome):
    """ "LeftKnee" for "Rig_Take / LeftKnee": the bone is what an animator looks for."""
    return outcome.bone_name or outcome.object_name or outcome.label


def fidelity_lines(report, verb, path="the original"):
    """The last run of convert or re-bake in a few short lines: what, how many, the worst and where.

    Parameters
    ----------
    report : report.EditReport (conversion.ConversionReport or rebake.RebakeReport), or None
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
    done = report.done
    lines = []
    if not done:
        lines.append((f"Nothing {verb.lower()}", "INFO"))
    else:
        lines.append((f"{verb} {targets_of(done)}", "CHECKMARK"))
        worst = report.worst
        # Keys Only may move the in-betweens: say so where it shows.
        moved = report.in_betweens_moved
        lines.append((f"Worst {worst.worst_deviation_deg:.3g}° from {path}", "ERROR" if moved else "BLANK1"))
        if worst.where():  # (two lines: a 4-digit sub-frame and a rig's long bone names fit then)
            lines.extend((text, "BLANK1") for text in _frame_and_name(worst))
        if moved:
            lines.append(("Between keys: Adaptive is exact", "BLANK1"))
    return lines + _skipped_and_warnings(report)


def targets_of(results) -> str:
    """ "3 targets": the objects and bones of `results`, each once (All Takes gives a row per take)."""
    return plural(len({result.names for result in results}), "target")


def takes_changed(report) -> int:
    """How many takes (actions) the report's edit changed: each other take it names (``action``), and the
    active action of each object it changed there."""
    return len({result.action or ("active", result.object_name) for result in report.done})


def takes_line(report):
    """ "3 takes changed, 11 left alone" (why: in the tooltip), or [] when the edit was of one take and
    left none alone (nothing to tell)."""
    changed, left_alone = takes_changed(report), len(report.takes_left_alone)
    several = any(result.action for result in report.results)
    if not left_alone and not several:
        return []
    return [(f"{plural(changed, 'take')} changed, {left_alone} left alone", "ACTION")]


def _skipped_and_warnings(report, warnings=True):
    """The last lines of a result: the takes changed and left alone, how many targets were skipped, how
    many warnings (both in the tooltip)."""
    lines = takes_line(report)
    if report.skipped:
        lines.append((f"Skipped {plural(len(report.skipped), 'target')}", "INFO"))
    if warnings and report.warnings:
        lines.append((plural(len(report.warnings), "warning"), "ERROR"))
    return lines


def rebake_lines(report):
    """The last Re-bake in a few short lines: how many, how far the motion moved (the worst and where),
    and how close Blender plays it to the chosen path (where: in the tooltip).

    Returns
    -------
    list of (text, icon)
    """
    if report is None or not report.done:
        return fidelity_lines(report, "Re-baked")
    moved = report.most_moved
    lines = [(f"Re-baked {targets_of(report.done)}", "CHECKMARK"),
             (f"Motion moved ≤ {degrees_up(moved.moved_deg)}°", "BLANK1")]
    if moved.moved_where():
        lines += [(text, "BLANK1") for text in _frame_and_name(moved, moved.moved_frame)]
    lines.append((f"{report.worst.worst_deviation_deg:.3g}° from the {report.options.interpolation} path", "BLANK1"))
    return lines + _skipped_and_warnings(report)


def fix_lines(report):
    """The last run of a fix (``fixes.FixReport``) in a few short lines: what was fixed, the pose kept.

    Returns
    -------
    list of (text, icon)
    """
    if report is None:
        return []
    fixed, unchanged = report.fixed, report.unchanged
    lines = []
    if not fixed:
        if unchanged:
            lines.append((f"Nothing to fix on {targets_of(unchanged)}", "CHECKMARK"))
        elif not report.results:  # every target in a mode this fix is not for
            lines.append((f"Not applicable: no {fixes.APPLIES_TO[report.operation][0]} targets", "INFO"))
        else:
            lines.append(("Nothing fixed", "INFO"))
    else:
        targets = targets_of(fixed)
        if report.operation == "QUATERNION_FLIPS":
            flips = sum(r.problems_fixed for r in fixed)
            lines.append((f"Removed {plural(flips, 'flip')} on {targets}", "CHECKMARK"))
        else:
            wraps = sum(r.wraps_fixed for r in fixed)
            branch_flips = sum(r.branch_flips_fixed for r in fixed)
            lines.append((f"Filtered {targets}", "CHECKMARK"))
            lines.append((f"{plural(wraps, 'wrap')}, {plural(branch_flips, 'branch flip')}",
                          "BLANK1"))
        at_keys = report.worst_pose_change_deg
        lines.append((f"Poses at keys kept (≤ {at_keys:.2g}°)", "BLANK1"))
        moved = report.worst
        if moved.worst_frame is not None and moved.worst_deviation_deg > at_keys:
            # The correction, not damage: where the rotation went the long way round between two keys
            # it now turns the short way, so the in-betweens differ by up to this much. Two lines, as
            # Convert's: both fit the default sidebar width with a 5-digit sub-frame.
            lines.append(("Now turns the short way", "BLANK1"))
            lines.append((f"(≤ {degrees_up(moved.worst_deviation_deg)}° at frame {round(moved.worst_frame, 2):g})",
                          "BLANK1"))
    return lines + _skipped_and_warnings(report)


def _outcome_lines(report, done, lines, with_skipped=True):
    """A report's lines: what was done (`lines`, the first with a check mark), or why nothing was; then how
    many were skipped (their reasons are in the tooltip: a reason does not fit the sidebar)."""
    if report is None:
        return []
    if done:
        lines = [(lines[0], "CHECKMARK")] + [(text, "BLANK1") for text in lines[1:]]
    else:  # "No key could go on 4 targets", or "Nothing baked"
        unchanged = report.nothing_to_do_summary(report.unchanged) if report.unchanged else None
        lines = [(unchanged or report.nothing_done, "INFO")]
    if with_skipped:
        lines += _skipped_and_warnings(report, warnings=False)
    return lines


def _frame_and_name(outcome, frame=None):
    """Where the worst is, in two lines as Fix's: "at frame 2081.25" and "on LeftForeArm" (the bone), or [].
    `frame`: another figure's frame than the outcome's worst (a re-bake's motion moved)."""
    frame = outcome.worst_frame if frame is None else frame
    if frame is None:
        return []
    return [f"at frame {round(frame, 2):g}", f"on {_short_name(outcome)}"]


def simplify_lines(report, with_skipped=True):
    """The last Simplify (or Clean Up's simplify step) in a few lines: keys before and after, the worst;
    then how many were skipped, unless not `with_skipped` (Clean Up counts its steps' skips together)."""
    done = report.done if report is not None else []
    if not done:
        return _outcome_lines(report, done, [], with_skipped)
    worst = report.worst
    at_tips = report.options.tolerance_cm is not None
    angle_tolerance = "" if at_tips else f" (tolerance {report.options.tolerance_deg:g}°)"
    return _outcome_lines(
        report, done, [f"Simplified {targets_of(done)}",
                       f"{sum(r.keys_before for r in done):,} to "
                       f"{plural(sum(r.keys_after for r in done), 'keyed frame')}",
                       f"Worst {worst.worst_deviation_deg:.3g}°{angle_tolerance}"]
        + _frame_and_name(worst) + _tip_lines(report, report.options.tolerance_cm), with_skipped)


def _tip_lines(report, tolerance_cm, word="tolerance") -> list:
    """With a tip tolerance (`tolerance_cm`): how far the tips moved at most, and on which bone."""
    if tolerance_cm is None or report.worst_tip_cm is None:
        return []
    return [f"Tips within {report.worst_tip_cm:.3g} cm ({word} {tolerance_cm:g} cm)", f"on {report.worst_tip_label}"]


def bake_lines(report):
    """The last Bake Visual: keys written, the worst from what was shown, constraints removed."""
    done = report.done if report is not None else []
    if not done:
        return _outcome_lines(report, done, [])
    removed = sum(r.constraints_removed for r in done)
    return _outcome_lines(report, done, [f"Baked {plural(len(done), 'target')}",
                                         plural(sum(r.keys_after for r in done), "keyed frame"),
                                         f"Worst {report.worst.worst_deviation_deg:.3g}° from what was shown"]
                          + _tip_lines(report, report.options.tolerance_cm) + ([f"Removed {plural(removed, 'constraint')}"] if removed else []))


def cleanup_lines(report):
    """The last Clean Up: the fixes of its first two steps, then its simplify step's lines."""
    if report is None:
        return []
    flips, euler = report.step("flips"), report.step("euler")
    fixes = [(f"Sign flips fixed: {sum(r.problems_fixed for r in flips.fixed):,}", "CHECKMARK"),
             (f"Euler jumps fixed: {sum(r.problems_fixed for r in euler.fixed):,}", "BLANK1")]
    # One check mark, on the first line: the simplify step's lines go on below it, then the targets any
    # step skipped (a fix step that does not apply to a target's mode leaves it out: no skip).
    if report.has_step("smooth"):
        smoothed = report.step("smooth").done
        fixes.append((f"Smoothed: {plural(len(smoothed), 'target')}", "BLANK1"))
    reduced = [(text, "BLANK1" if icon == "CHECKMARK" else icon)
               for text, icon in simplify_lines(report.step("simplify"), with_skipped=False)]
    skipped = report.skipped_targets
    return (fixes + reduced + takes_line(report)
            + ([(f"Skipped {plural(len(skipped), 'target')}", "INFO")] if skipped else []))


def lines_of(key, report):
    """The panel's lines for the report of operation ``key``."""
    if key == "convert":
        return fidelity_lines(report, "Converted")
    if key == "rebake":
        return rebake_lines(report)
    if key == "simplify":
        return simplify_lines(report)
    if key == "bake_visual":
        return bake_lines(report)
    if key == "clean_up":
        return cleanup_lines(report)
    if key == "smooth":
        return smooth_lines(report)
    return fix_lines(report)


def smooth_lines(report):
    """The last Smooth Rotations: how many, the jitter before and after, the worst move and where."""
    if report is None:
        return []
    done = report.done
    if not done:
        return [("Nothing smoothed", "INFO")] + ([(f"Skipped {plural(len(report.skipped), 'target')}", "INFO")]
                                                 if report.skipped else [])
    worst = report.worst
    keyed = plural(sum(r.keys_after for r in done), 'keyed frame')
    lines = [(f"Smoothed {plural(len(done), 'target')}, {keyed}", "CHECKMARK"),
             (f"Jitter {max(r.jitter_before_deg for r in done):.3g} → {max(r.jitter_after_deg for r in done):.3g}°/f²",
              "BLANK1"),
             (f"Moved up to {degrees_up(worst.worst_deviation_deg)}° (cap {report.options.cap_deg:g}°)", "BLANK1")]
    if worst.worst_frame is not None:
        lines.append((f"at frame {worst.worst_frame:g} on {_short_name(worst)}", "BLANK1"))
    lines.extend((line, "BLANK1") for line in _tip_lines(report, report.options.cap_cm, "cap"))
    if report.skipped:
        lines.append((f"Skipped {plural(len(report.skipped), 'target')}", "INFO"))
    return lines


def details_of(report):
    """The long form: the report's summary, then each skipped target's reason and each warning."""
    lines = [report.summary()]
    lines += [f"Skipped {r.label}: {r.reason}" for r in report.skipped]
    lines += list(report.warnings)
    return "\n".join(lines)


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
    # (what the motion did, at any time, for every kind of report: ``report.EditReport``)
    worst = report.worst
    result.summary = details_of(report)
    result.changed = len(report.done)
    result.skipped = len(report.skipped)
    result.worst_deg = 0.0 if worst is None else worst.worst_deviation_deg
    result.has_worst_frame = worst is not None and worst.worst_frame is not None
    result.worst_frame = worst.worst_frame if result.has_worst_frame else 0.0
    result.has_result = True


def other_take_line(take_name, report):
    """What an analysis found in one other take, short: "Run: 2 gimbal, 12 flips, 1 jump" or "Run: no
    lock, flips or jumps" (``analysis.AnalysisReport``)."""
    counts = report.counts()
    found = [plural(counts[key], word) for key, word in (("gimbal_regions", "gimbal region"),
                                                         ("quaternion_flips", "flip"),
                                                         ("euler_discontinuities", "jump")) if counts[key]]
    return f"{take_name}: {', '.join(found) if found else 'no lock, flips or jumps'}"


def other_takes_text(other_takes, left_alone):
    """The Diagnose panel's lines about the takes other than the active one, joined by newlines: a line
    per take analysed (`other_takes`, ``[(name, AnalysisReport)]``), or how many were left alone."""
    if other_takes:
        return "\n".join(other_take_line(name, report) for name, report in other_takes)
    if left_alone:
        return f"{plural(len(left_alone), 'other take')} not analysed (All Takes)"
    return ""
