# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators that fix rotation curves without changing the pose at any key: quaternion sign flips and an
order-aware Euler filter."""

import bpy

from ..operations import fixes
from ..settings import option_properties
from .scope import AllTakes, FrameRange, ScopedOperation


class ROTATION_DOCTOR_OT_fix_quaternion_flips(AllTakes, ScopedOperation, bpy.types.Operator):
    """Negate quaternion keys after each sign flip, so bones stop swinging the long way round between
    keys. The pose at every key stays the same"""

    bl_idname = "rotation_doctor.fix_quaternion_flips"
    bl_label = "Fix Quaternion Flips"
    verb, progress_verb, report_key, changes = "fix", "Fixing sign flips", "fix_quaternion_flips", "fixed"
    library_call = staticmethod(lambda targets, _options, progress: fixes.fix_quaternion_flips(targets,
                                                                                                 progress=progress))

    scope: option_properties.scope_property("fix")
    all_takes: option_properties.all_takes_property("fix")

    def draw_options(self, layout):
        layout.prop(self, "all_takes")


class ROTATION_DOCTOR_OT_euler_filter(AllTakes, FrameRange, ScopedOperation, bpy.types.Operator):
    """Remove 360-degree wraps and Euler branch flips in each rotation's own order (unlike Blender's
    filter, which assumes XYZ), also when channels are keyed on different frames. The pose at every key
    stays the same. With a frame range, only its keys change; the first continues from the key before it"""

    bl_idname = "rotation_doctor.euler_filter"
    bl_label = "Euler Filter (Any Order)"
    verb, progress_verb, report_key, changes = "filter", "Euler filter", "euler_filter", "fixed"
    library_call = staticmethod(fixes.euler_filter)

    scope: option_properties.scope_property("filter")
    all_takes: option_properties.all_takes_property("filter")

    def draw_options(self, layout):
        self.draw_frame_range(layout)
        layout.prop(self, "all_takes")

    def library_options(self, context):
        return self.frames(context)


classes = (ROTATION_DOCTOR_OT_fix_quaternion_flips, ROTATION_DOCTOR_OT_euler_filter)
register, unregister = bpy.utils.register_classes_factory(classes)
