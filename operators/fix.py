# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators that fix rotation curves without changing the pose at any key: quaternion sign flips and an
order-aware Euler filter."""

import bpy

from ..operations import fixes
from .analyze import RANGE_ITEMS, draw_range, frame_range_of
from .scope import SCOPE_ITEMS, Progress, describe_scope, finish, poll_editable_mode, targets_in_scope

FILTER_RANGE_ITEMS = (("ALL", "Whole Curves", "Every key of each rotation may change"),) + RANGE_ITEMS[1:]

def _no_targets(operator, context, verb):
    where = "selected bones" if context.mode == "POSE" else "selected objects"
    operator.report({"ERROR"}, f"No {where} to {verb}: select some, or set Scope to All")
    return {"CANCELLED"}


class ROTATION_DOCTOR_OT_fix_quaternion_flips(bpy.types.Operator):
    """Negate quaternion keys after each sign flip, so bones stop swinging the long way round between
    keys. The pose at every key stays the same"""

    bl_idname = "rotation_doctor.fix_quaternion_flips"
    bl_label = "Fix Quaternion Flips"
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to fix")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    @classmethod
    def description(cls, context, properties):
        return "\n".join(filter(None, (cls.__doc__, describe_scope(context, properties.scope))))

    def execute(self, context):
        targets = targets_in_scope(context, self.scope)
        if not targets:
            return _no_targets(self, context, "fix")
        with Progress(context, "Fixing sign flips", len(targets)) as progress:
            report = fixes.fix_quaternion_flips(targets, progress=progress)
        return finish(self, context, "fix_quaternion_flips", report, report.fixed)


class ROTATION_DOCTOR_OT_euler_filter(bpy.types.Operator):
    """Remove 360-degree wraps and Euler branch flips in each rotation's own order (unlike Blender's
    filter, which assumes XYZ), also when channels are keyed on different frames. The pose at every key
    stays the same"""

    bl_idname = "rotation_doctor.euler_filter"
    bl_label = "Euler Filter (Any Order)"
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to filter")
    range_mode: bpy.props.EnumProperty(
        name="Frames", items=FILTER_RANGE_ITEMS, default="ALL",
        description="Which keys may change; the first key in a range continues from the key before it")
    frame_start: bpy.props.IntProperty(name="Start", default=1, description="First frame whose keys may change")
    frame_end: bpy.props.IntProperty(name="End", default=250, description="Last frame whose keys may change")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    @classmethod
    def description(cls, context, properties):
        return "\n".join(filter(None, (cls.__doc__, describe_scope(context, properties.scope))))

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        draw_range(self, layout)
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        targets = targets_in_scope(context, self.scope)
        if not targets:
            return _no_targets(self, context, "filter")
        try:
            with Progress(context, "Euler filter", len(targets)) as progress:
                report = fixes.euler_filter(targets, frame_range_of(self, context), progress=progress)
        except ValueError as error:  # a bad range, refused before anything is written
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        return finish(self, context, "euler_filter", report, report.fixed)


classes = (ROTATION_DOCTOR_OT_fix_quaternion_flips, ROTATION_DOCTOR_OT_euler_filter)
register, unregister = bpy.utils.register_classes_factory(classes)
