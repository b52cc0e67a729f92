# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that re-bakes rotation curves so that Blender plays SLERP, NLERP or SQUAD between keys."""

import bpy

from ..operations import rebake
from ..settings import option_properties
from .scope import AllTakes, FrameRange, ScopedOperation


class ROTATION_DOCTOR_OT_rebake(AllTakes, FrameRange, ScopedOperation, bpy.types.Operator):
    """Re-bake rotations so that the in-betweens follow SLERP, NLERP or SQUAD, keeping the key poses.
    With a frame range, only between the keys around its Start and End; keys outside stay as they are"""

    bl_idname = "rotation_doctor.rebake"
    bl_label = "Re-bake Rotation"
    verb, progress_verb, report_key, changes = "re-bake", "Re-baking", "rebake", "rebaked"
    library_call = staticmethod(rebake.rebake_targets)

    interpolation: option_properties.interpolation_property()
    timing: option_properties.timing_property()
    adaptive: option_properties.adaptive_property()
    tolerance: option_properties.rebake_tolerance_property()
    step: option_properties.rebake_step_property()
    scope: option_properties.scope_property("re-bake")
    all_takes: option_properties.all_takes_property("re-bake")

    def draw_options(self, layout):
        for name in ("interpolation", "timing", "adaptive"):
            layout.prop(self, name)
        if self.adaptive:
            layout.prop(self, "tolerance", text="Tolerance (°)")
        else:
            layout.prop(self, "step")
        self.draw_frame_range(layout)
        layout.prop(self, "all_takes")

    def library_options(self, context):
        options = rebake.RebakeOptions(
            interpolation=self.interpolation, timing=self.timing, step=self.step, adaptive=self.adaptive,
            tolerance_deg=self.tolerance, frame_range=self.frames(context))
        options.validate()
        return options


classes = (ROTATION_DOCTOR_OT_rebake,)
register, unregister = bpy.utils.register_classes_factory(classes)
