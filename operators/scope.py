# SPDX-License-Identifier: GPL-3.0-or-later
"""Which targets an operator works on, and the last report of each operation for the panels."""

from .. import animio

SCOPE_ITEMS = (
    ("SELECTED", "Selected",
     "In Pose Mode the selected bones, in Object Mode the selected objects"),
    ("ALL", "All",
     "Every object and bone in the scene that has rotation animation"),
)

# The last report of each operation ("convert", ...), kept for the sidebar to show.
LAST_REPORTS = {}


def targets_in_scope(context, scope):
    """The rotation targets an operator should work on, as a list of animio.RotationTarget.

    SELECTED: in Pose Mode the selected pose bones, in Object Mode the selected objects (the
    objects' own rotation). ALL: every object of the scene and every bone with rotation animation.
    """
    if scope == "ALL":
        return list(animio.targets_with_rotation_animation(context.scene.objects))
    if context.mode == "POSE":
        return [animio.RotationTarget(pose_bone.id_data, pose_bone.name)
                for pose_bone in (context.selected_pose_bones or ())]
    return [animio.RotationTarget(obj) for obj in (context.selected_objects or ())]


def poll_editable_mode(operator_class, context):
    """Common poll: Object or Pose Mode with a scene; says why otherwise."""
    if context.scene is None:
        operator_class.poll_message_set("No scene")
        return False
    if context.mode not in {"OBJECT", "POSE"}:
        operator_class.poll_message_set("Switch to Object Mode or Pose Mode first")
        return False
    return True


def finish(operator, context, key, report, changed, keep_analysis=False):
    """End an operator: keep its report for the sidebar, say what it did, and return its result set.

    `changed` lists what the operation changed (converted, fixed, re-baked targets). When it changed
    animation, findings of an earlier analysis no longer describe the curves and are cleared, so
    the sidebar and the timeline do not show problems that were just fixed (or hide new ones);
    `keep_analysis` keeps them for an operation the panel marks as done since the analysis.
    """
    LAST_REPORTS[key] = report
    for warning in report.warnings:
        operator.report({"WARNING"}, warning)
    if not changed:
        nothing_to_do = bool(getattr(report, "unchanged", ()))
        operator.report({"INFO"} if nothing_to_do else {"WARNING"}, report.summary())
        return {"CANCELLED"}
    if not keep_analysis and (LAST_REPORTS.pop("analyze", None) is not None or _has_findings(context.scene)):
        from ..properties import clear_analysis
        clear_analysis(context.scene)
    operator.report({"INFO"}, report.summary())
    return {"FINISHED"}


def _has_findings(scene):
    settings = getattr(scene, "rotation_doctor", None)
    return settings is not None and bool(settings.has_analysis)
