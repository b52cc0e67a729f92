# SPDX-License-Identifier: GPL-3.0-or-later
"""The operators of the Clean Up panel: Simplify (as few rotation keys as hold the motion within a
tolerance in degrees), Clean Up (fix sign flips, Euler filter, then simplify) and Bake Visual (what
constraints show, keyed in each target's own mode)."""

import bpy

from ..operations import cleanup, simplify, visualbake
from ..settings import choices
from ..settings import option_properties as shared
from .scope import FrameRange, ScopedOperation


class _KeyReducing(ScopedOperation):
    """What Simplify and Clean Up share: the tolerance, kept keys and scope, drawn in the redo panel."""

    tolerance: shared.simplify_tolerance_property()
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False,
        description="Keep every frame where a rotation channel has a selected key, with its pose (contacts)")

    def draw_options(self, layout):
        for name in ("tolerance", "keep_selected"):
            layout.prop(self, name)

    def library_options(self, context):
        options = simplify.SimplifyOptions(self.tolerance, self.keep_selected)
        options.validate()
        return options


class ROTATION_DOCTOR_OT_simplify(_KeyReducing, bpy.types.Operator):
    """Remove rotation keys that the motion does not need: the rotation Blender plays stays within the
    tolerance (degrees) of the original at any time, in each target's own rotation mode; the first and
    last keys (and, when asked, the selected ones) stay"""

    bl_idname = "rotation_doctor.simplify"
    bl_label = "Simplify Rotation Keys"
    verb, progress_verb, report_key = "simplify", "Simplifying", "simplify"

    scope: shared.scope_property("simplify")

    def run(self, context, targets, options, progress):
        return simplify.simplify_targets(targets, options, progress=progress)

    def changed(self, report):
        return report.simplified


class ROTATION_DOCTOR_OT_clean_up(_KeyReducing, bpy.types.Operator):
    """Fix quaternion sign flips, remove Euler discontinuities (in each rotation's own order), then
    simplify within the tolerance: one click for motion capture"""

    bl_idname = "rotation_doctor.clean_up"
    bl_label = "Clean Up Rotations"
    verb, progress_verb, report_key = "clean up", "Cleaning up", "clean_up"

    scope: shared.scope_property("clean up")

    def run(self, context, targets, options, progress):
        return cleanup.clean_up(targets, options, progress=progress)

    def changed(self, report):
        return report.changed


class ROTATION_DOCTOR_OT_bake_visual(FrameRange, ScopedOperation, bpy.types.Operator):
    """Key the rotation Blender shows (constraints, IK, drivers) in each target's own rotation mode,
    continuous (no flips, no wraps), with as few keys as the tolerance allows or a key every Step frames"""

    bl_idname = "rotation_doctor.bake_visual"
    bl_label = "Bake Visual Rotation"
    verb, progress_verb, report_key = "bake", "Baking", "bake_visual"

    scope: shared.scope_property("bake (All: those with constraints, and the bones IK moves)")
    step: bpy.props.IntProperty(
        name="Step", default=0, min=0, soft_max=10,
        description="A key every this many frames; 0 keys only where the tolerance needs one")
    tolerance: shared.simplify_tolerance_property("the keys may differ from what is shown at a frame (with Step 0)")
    # What constraints show has no keys to take a range from: the scene's range, or Start to End.
    range_mode: shared.range_mode_property(choices.FRAME_RANGE_ITEMS_WITHOUT_KEYS, "SCENE")
    clear_constraints: bpy.props.BoolProperty(
        name="Clear Constraints", default=False,
        description="Remove the constraints of the baked objects and bones afterwards")

    def draw_options(self, layout):
        layout.prop(self, "step")
        tolerance = layout.row()
        tolerance.active = self.step == 0
        tolerance.prop(self, "tolerance")
        self.draw_frame_range(layout)
        layout.prop(self, "clear_constraints")

    def targets(self, context):
        if self.scope == "ALL":
            return visualbake.constrained_targets(context.scene.objects)
        return super().targets(context)

    def library_options(self, context):
        options = visualbake.BakeOptions(self.tolerance, self.step or None, self.frames(context),
                                         self.clear_constraints)
        options.validate()
        return options

    def run(self, context, targets, options, progress):
        return visualbake.bake_visual(targets, options, progress=progress, scene=context.scene)

    def changed(self, report):
        return report.baked


classes = (ROTATION_DOCTOR_OT_simplify, ROTATION_DOCTOR_OT_clean_up, ROTATION_DOCTOR_OT_bake_visual)
register, unregister = bpy.utils.register_classes_factory(classes)
