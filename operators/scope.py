# SPDX-License-Identifier: GPL-3.0-or-later
"""Which targets an operator works on, how it ends (its result kept for the panels), and its progress."""

import time

import bpy

from .. import animio

SCOPE_ITEMS = (
    ("SELECTED", "Selected",
     "In Pose Mode the selected bones, in Object Mode the selected objects"),
    ("ALL", "All",
     "Every object and bone in the scene that has rotation animation"),
)

#: The scope every panel starts with, for every operation. All: the findings list shows the whole
#: scene, and Fix, Convert and Re-bake then work on what the list showed; clicking a finding selects
#: one bone, which must not narrow the next Fix without a word. The operators called without the
#: panel (F3, scripts) keep Blender's convention, the selection; each redo panel shows its scope.
DEFAULT_SCOPE = "ALL"

#: The last report of each operation ("analyze", "convert", ...) in this session, for scripts and tests.
#: Undo does not touch it, so the panels never draw from it: they draw what ``results.store_result``
#: and ``properties.store_analysis`` keep on the scene.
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


def describe_scope(context, scope):
    """What a scope means right now, for a tooltip: "All: 21 targets with rotation animation"."""
    try:
        count = len(targets_in_scope(context, scope))
    except (AttributeError, ReferenceError, KeyError):  # no scene or view layer in this context
        return ""
    if scope == "ALL":
        return f"Scope All: {count} target{'s' * (count != 1)} with rotation animation"
    what = "bone" if getattr(context, "mode", None) == "POSE" else "object"
    return f"Scope Selected: {count} selected {what}{'s' * (count != 1)}"


def finish(operator, context, key, report, changed):
    """End an operator: keep its result for the panel and the script, say what it did, return its result set.

    `changed` lists what the operation changed (converted, fixed, re-baked targets). The result goes on
    the scene (``results.store_result``), so that undo and redo bring back what the panel showed.
    Findings of an earlier analysis are not touched: their fingerprints tell the panels whether they
    still describe the curves (``freshness``), which stays right through undo and redo.
    """
    from ..settings import freshness, shown_results as results

    LAST_REPORTS[key] = report
    results.store_result(context.scene, key, report)
    freshness.forget()
    for warning in report.warnings:
        operator.report({"WARNING"}, warning)
    if not changed:
        nothing_to_do = bool(report.unchanged)
        operator.report({"INFO"} if nothing_to_do else {"WARNING"}, report.summary())
        return {"CANCELLED"}
    operator.report({"INFO"}, report.summary())
    return {"FINISHED"}


class Progress:
    """The progress cursor and a status-bar line ("Converting: target 3 of 21") while an operator works.

    Use as a context manager around a library call, passing the object as its ``progress(done, total)``
    callback. The library counts its own steps (a fix checks every target, then writes): they are
    turned into the target being worked on. Blender does not redraw while Python runs, so the status
    bar is redrawn at most every ``REDRAW_SECONDS``; in the background nothing is drawn.
    """

    REDRAW_SECONDS = 0.2

    def __init__(self, context, verb, target_count):
        self.window_manager = context.window_manager
        self.workspace = getattr(context, "workspace", None)
        self.window = getattr(context, "window", None)
        self.verb, self.target_count = verb, max(1, target_count)
        self.text = ""
        self._last_redraw = 0.0

    def __enter__(self):
        self.window_manager.progress_begin(0, self.target_count)
        self(0, self.target_count)
        return self

    def __call__(self, done, total):
        count = self.target_count
        if total == 2 * count and total:  # a fix: every target checked first, then written
            phase, done = ("checking", done) if done < count else ("writing", done - count)
            step = f"{phase} target {min(done + 1, count)} of {count}"
        else:
            at = min(count, int(done * count / total) + 1) if total else count
            step = f"target {at} of {count}"
        self.text = f"{self.verb}: {step}"
        self.window_manager.progress_update(min(count, done if total == count else done * count / max(total, 1)))
        if self.workspace is not None:
            self.workspace.status_text_set(self.text)
        self._redraw()

    def _redraw(self):
        if bpy.app.background or self.window is None:
            return
        now = time.monotonic()
        if now - self._last_redraw < self.REDRAW_SECONDS:
            return
        self._last_redraw = now
        try:  # Blender's way to draw the window now, while the operator still runs
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
        except RuntimeError:
            pass

    def __exit__(self, *_exc):
        self.window_manager.progress_end()
        if self.workspace is not None:
            self.workspace.status_text_set(None)
        return False
