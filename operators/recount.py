# SPDX-License-Identifier: GPL-3.0-or-later
"""The findings the sidebar shows, kept on the scene: after Analyze, and counted again after every edit.

The analysis is fast (0.2 s for 21 bones over 3,000 frames), so an edit of the curves the findings
describe counts them again at its end, in its own undo step, with the Diagnose panel's settings: the
panel then shows how many flips and jumps are left instead of "analyse again". Ctrl+Z brings back the
findings of before with the curves of before.
"""

from .. import animio
from ..operations import analysis, checks, takes
from ..settings import choices, shown_results
from ..settings.freshness import curves_fingerprint
from ..settings.properties import store_analysis


def keep_analysis(scene, targets, report, all_takes, counted_after=""):
    """Keep `report` (an ``analysis.AnalysisReport`` of `targets`, the active actions) as the scene's
    findings, with the fingerprints of the curves analysed and, with `all_takes`, a line per other take;
    without it how many other takes were left alone. `counted_after`: the edit it was counted again for."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None:
        return
    fingerprints = {(t.owner.name, t.bone_name or ""): curves_fingerprint(t) for t in targets}
    store_analysis(scene, report, fingerprints)
    settings.analysis_other_takes = _other_takes_text(targets, report.options, all_takes)
    settings.analysis_counted_after = counted_after


def _other_takes_text(targets, options, all_takes):
    if not all_takes:
        return shown_results.other_takes_text([], checks.takes_left_alone(targets, False))
    other = takes.over_other_takes(lambda pass_targets: analysis.analyze_targets(pass_targets, options), targets)
    return shown_results.other_takes_text(other, [])


def _analysed_targets(scene):
    """The targets of the scene's stored analysis that still exist."""
    found = []
    for stored in scene.rotation_doctor.analyzed_targets:
        owner = scene.objects.get(stored.object_name)
        if owner is None or (stored.bone_name and (owner.pose is None or stored.bone_name not in owner.pose.bones)):
            continue
        found.append(animio.RotationTarget(owner, stored.bone_name or None))
    return found


def count_findings_again(scene, after):
    """After the edit `after` ("Fix Sign Flips"), the scene's findings counted again on the targets of its
    last analysis with the Diagnose panel's settings; nothing when the scene has no analysis, or when
    the panel's frame range is refused (the panel then says the animation changed)."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None or not settings.has_analysis:
        return
    frames = settings.analysis_frames
    try:
        frame_range = choices.frames_of(frames.range_mode, scene, frames.frame_start, frames.frame_end)
        options = analysis.AnalysisOptions(frame_range=frame_range, threshold_deg=settings.analysis_threshold,
                                           gimbal_order=settings.analysis_gimbal_order)
        options.validate()
    except ValueError:
        return
    targets = _analysed_targets(scene)
    keep_analysis(scene, targets, analysis.analyze_targets(targets, options), settings.analysis_all_takes, after)
