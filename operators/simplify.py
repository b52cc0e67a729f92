# SPDX-License-Identifier: GPL-3.0-or-later
"""The operators that keep as few rotation keys as hold the motion within a tolerance in degrees: Simplify,
and Clean Up (fix sign flips, Euler filter, then simplify)."""

import bpy

from .. import cleanup, simplify
from .scope import SCOPE_ITEMS, finish, poll_editable_mode, targets_in_scope


class ROTATION_DOCTOR_OT_simplify(bpy.types.Operator):
    """Remove rotation keys that the motion does not need: the rotation Blender plays stays within the
    tolerance (degrees) of the original at any time, in each target's own rotation mode; the first and
    last keys (and, when asked, the selected ones) stay"""

    bl_idname = "rotation_doctor.simplify"
    bl_label = "Simplify Rotation Keys"
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to simplify")
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=simplify.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0, precision=3,
        description="The largest angle, in degrees, the played rotation may differ from the original at any time")
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False,
        description="Keep every frame where a rotation channel has a selected key, with its pose (contacts)")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "tolerance")
        layout.prop(self, "keep_selected")
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        targets = targets_in_scope(context, self.scope)
        if not targets:
            where = "selected bones" if context.mode == "POSE" else "selected objects"
            self.report({"ERROR"}, f"No {where} to simplify: select some, or set Scope to All")
            return {"CANCELLED"}
        options = simplify.SimplifyOptions(tolerance_deg=self.tolerance, keep_selected=self.keep_selected)
        report = simplify.simplify_targets(targets, options)
        return finish(self, context, "simplify", report, report.simplified)


class ROTATION_DOCTOR_OT_clean_up(bpy.types.Operator):
    """Fix quaternion sign flips, remove Euler discontinuities (in each rotation's own order), then
    simplify within the tolerance: one click for motion capture"""

    bl_idname = "rotation_doctor.clean_up"
    bl_label = "Clean Up Rotations"
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED", description="Which objects and bones to clean up")
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=simplify.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0, precision=3,
        description="Simplify: the largest angle, in degrees, the played rotation may differ at any time")
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False, description="Simplify: keep the frames of selected keys")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    def draw(self, context):
        ROTATION_DOCTOR_OT_simplify.draw(self, context)

    def execute(self, context):
        targets = targets_in_scope(context, self.scope)
        if not targets:
            where = "selected bones" if context.mode == "POSE" else "selected objects"
            self.report({"ERROR"}, f"No {where} to clean up: select some, or set Scope to All")
            return {"CANCELLED"}
        options = simplify.SimplifyOptions(tolerance_deg=self.tolerance, keep_selected=self.keep_selected)
        report = cleanup.clean_up(targets, options)
        return finish(self, context, "clean_up", report, report.changed)


classes = (ROTATION_DOCTOR_OT_simplify, ROTATION_DOCTOR_OT_clean_up)
register, unregister = bpy.utils.register_classes_factory(classes)
