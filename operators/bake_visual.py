# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that bakes what constraints show into each target's own rotation curves."""

import bpy

from .. import visualbake
from .scope import SCOPE_ITEMS, finish, poll_editable_mode, targets_in_scope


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
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=visualbake.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0, precision=3,
        description="With Step 0: the largest angle, in degrees, the keys may differ from what is shown at a frame")
    use_frame_range: bpy.props.BoolProperty(
        name="Custom Range", default=False, description="Bake Start to End instead of the scene's range")
    frame_start: bpy.props.IntProperty(name="Start", default=1, description="First frame to bake")
    frame_end: bpy.props.IntProperty(name="End", default=250, description="Last frame to bake")
    clear_constraints: bpy.props.BoolProperty(
        name="Clear Constraints", default=False,
        description="Remove the constraints of the baked objects and bones afterwards")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "step")
        row = layout.row()
        row.active = self.step == 0
        row.prop(self, "tolerance")
        layout.prop(self, "use_frame_range")
        if self.use_frame_range:
            column = layout.column(align=True)
            column.prop(self, "frame_start")
            column.prop(self, "frame_end")
        layout.prop(self, "clear_constraints")
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        if self.scope == "ALL":
            targets = visualbake.constrained_targets(context.scene.objects)
        else:
            targets = targets_in_scope(context, self.scope)
        if not targets:
            where = "selected bones" if context.mode == "POSE" else "selected objects"
            self.report({"ERROR"}, f"No {where} to bake: select some, or set Scope to All")
            return {"CANCELLED"}
        try:
            options = visualbake.BakeOptions(
                tolerance_deg=self.tolerance, step=self.step or None, clear_constraints=self.clear_constraints,
                frame_range=(self.frame_start, self.frame_end) if self.use_frame_range else None)
            report = visualbake.bake_visual(targets, options, scene=context.scene)
        except ValueError as error:  # a bad range, refused before anything is written
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        return finish(self, context, "bake_visual", report, report.baked)


classes = (ROTATION_DOCTOR_OT_bake_visual,)
register, unregister = bpy.utils.register_classes_factory(classes)
