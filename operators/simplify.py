# SPDX-License-Identifier: GPL-3.0-or-later
"""The operators of the Clean Up panel: Simplify (as few rotation keys as hold the motion within a
tolerance in degrees), Clean Up (fix sign flips, Euler filter, then simplify) and Bake Visual (what
constraints show, keyed in each target's own mode)."""

import bpy

from ..operations import cleanup, simplify, visualbake
from .fix import _no_targets
from .scope import SCOPE_ITEMS, finish, poll_editable_mode, targets_in_scope


def _scope_property(verb):
    return bpy.props.EnumProperty(name="Scope", items=SCOPE_ITEMS, default="SELECTED",
                                  description=f"Which objects and bones to {verb}")


def _tolerance_property(what):
    return bpy.props.FloatProperty(
        name="Tolerance", default=simplify.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0, precision=3,
        description=f"The largest angle, in degrees, {what}")


class _KeyReducing:
    """What Simplify and Clean Up share: the tolerance, kept keys and scope, drawn in the redo panel."""

    bl_options = {"REGISTER", "UNDO"}
    verb = "simplify"

    tolerance: _tolerance_property("the played rotation may differ from the original at any time")
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False,
        description="Keep every frame where a rotation channel has a selected key, with its pose (contacts)")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    def draw(self, context):
        self.layout.use_property_split = True
        for name in ("tolerance", "keep_selected"):
            self.layout.prop(self, name)
        self.layout.prop(self, "scope", expand=True)

    def execute(self, context):
        targets = targets_in_scope(context, self.scope)
        if not targets:
            return _no_targets(self, context, self.verb)
        report = self.run(targets, simplify.SimplifyOptions(self.tolerance, self.keep_selected))
        return finish(self, context, self.report_key, report, self.changed(report))


def _key_reducing_operator(name, label, verb, run, changed, doc):
    """A Blender operator class of :class:`_KeyReducing`: `run(targets, options)` makes its report,
    `changed(report)` lists what it changed."""
    return type(f"ROTATION_DOCTOR_OT_{name}", (_KeyReducing, bpy.types.Operator), {
        "__doc__": doc, "__module__": __name__, "__annotations__": {"scope": _scope_property(verb)},
        "bl_idname": f"rotation_doctor.{name}", "bl_label": label, "report_key": name, "verb": verb,
        "run": staticmethod(run), "changed": staticmethod(changed)})


ROTATION_DOCTOR_OT_simplify = _key_reducing_operator(
    "simplify", "Simplify Rotation Keys", "simplify", simplify.simplify_targets, lambda report: report.simplified,
    "Remove rotation keys that the motion does not need: the rotation Blender plays stays within the "
    "tolerance (degrees) of the original at any time, in each target's own rotation mode; the first and "
    "last keys (and, when asked, the selected ones) stay")
ROTATION_DOCTOR_OT_clean_up = _key_reducing_operator(
    "clean_up", "Clean Up Rotations", "clean up", cleanup.clean_up, lambda report: report.changed,
    "Fix quaternion sign flips, remove Euler discontinuities (in each rotation's own order), then "
    "simplify within the tolerance: one click for motion capture")


class ROTATION_DOCTOR_OT_bake_visual(bpy.types.Operator):
    """Key the rotation Blender shows (constraints, IK, drivers) in each target's own rotation mode,
    continuous (no flips, no wraps), with as few keys as the tolerance allows or a key every Step frames"""

    bl_idname = "rotation_doctor.bake_visual"
    bl_label = "Bake Visual Rotation"
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to bake (All: those with constraints, and the bones IK moves)")
    step: bpy.props.IntProperty(
        name="Step", default=0, min=0, soft_max=10,
        description="A key every this many frames; 0 keys only where the tolerance needs one")
    tolerance: _tolerance_property("the keys may differ from what is shown at a frame (with Step 0)")
    use_frame_range: bpy.props.BoolProperty(
        name="Custom Range", default=False, description="Bake Start to End instead of the scene's range")
    frame_start: bpy.props.IntProperty(name="Start", default=1, description="First frame to bake")
    frame_end: bpy.props.IntProperty(name="End", default=250, description="Last frame to bake")
    clear_constraints: bpy.props.BoolProperty(
        name="Clear Constraints", default=False,
        description="Remove the constraints of the baked objects and bones afterwards")

    poll = _KeyReducing.poll

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "step")
        tolerance = layout.row()
        tolerance.active = self.step == 0
        tolerance.prop(self, "tolerance")
        layout.prop(self, "use_frame_range")
        if self.use_frame_range:
            column = layout.column(align=True)
            for name in ("frame_start", "frame_end"):
                column.prop(self, name)
        layout.prop(self, "clear_constraints")
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        targets = (visualbake.constrained_targets(context.scene.objects) if self.scope == "ALL"
                   else targets_in_scope(context, self.scope))
        if not targets:
            return _no_targets(self, context, "bake")
        frames = (self.frame_start, self.frame_end) if self.use_frame_range else None
        try:
            report = visualbake.bake_visual(targets, visualbake.BakeOptions(
                self.tolerance, self.step or None, frames, self.clear_constraints), scene=context.scene)
        except ValueError as error:  # a bad range, refused before anything is written
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        return finish(self, context, "bake_visual", report, report.baked)


classes = (ROTATION_DOCTOR_OT_simplify, ROTATION_DOCTOR_OT_clean_up, ROTATION_DOCTOR_OT_bake_visual)
register, unregister = bpy.utils.register_classes_factory(classes)
