# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that converts the rotation mode of animation without changing the motion."""

import bpy

from ..operations import conversion
from ..settings import option_properties
from .long_work import StepwiseOperation
from .scope import FrameRange, ScopedOperation


class Conversion(ScopedOperation):
    """What Convert and Convert to Order share: the method and its tolerance or step, the library call."""

    verb, progress_verb, report_key, changes = "convert", "Converting", "convert", "converted"
    library_call = staticmethod(conversion.convert_targets)
    mode_property = "target_mode"

    method: option_properties.method_property()
    tolerance: option_properties.conversion_tolerance_property()
    step: option_properties.bake_step_property()

    def draw_options(self, layout):
        layout.prop(self, self.mode_property)
        layout.prop(self, "method")
        if self.method == "ADAPTIVE":
            layout.prop(self, "tolerance", text="Tolerance (°)")
        elif self.method == "BAKE":
            self.draw_bake_options(layout)

    def draw_bake_options(self, layout):
        layout.prop(self, "step")

    def conversion_options(self, **more):
        options = conversion.ConversionOptions(
            target_mode=getattr(self, self.mode_property), method=self.method, tolerance_deg=self.tolerance,
            step=self.step, **more)
        options.validate()
        return options


class ROTATION_DOCTOR_OT_convert_rotation_mode(StepwiseOperation, FrameRange, Conversion, bpy.types.Operator):
    """Change the rotation mode and convert the animation with it, keeping the motion"""

    bl_idname = "rotation_doctor.convert_rotation_mode"
    bl_label = "Convert Rotation Mode"
    # Invoked: a batch of targets per step, Esc cancels and puts everything back (long_work).
    library_steps = staticmethod(conversion.conversion_steps)
    cancel_message = "Conversion cancelled: every curve and rotation mode is as it was"

    target_mode: option_properties.target_mode_property()
    scope: option_properties.scope_property("convert")
    all_takes: bpy.props.BoolProperty(
        name="All Takes", default=True,
        description="Also convert the target's other takes (the actions of its NLA strips, and unused "
                    "actions made for it, such as an FBX file's other takes), so that they still play in "
                    "the new mode. Off: the active action alone")

    def draw_options(self, layout):
        Conversion.draw_options(self, layout)
        layout.prop(self, "all_takes")

    def draw_bake_options(self, layout):
        Conversion.draw_bake_options(self, layout)
        self.draw_frame_range(layout)

    def library_options(self, context):
        # Only Bake has a range: Keys Only and Adaptive convert whole curves (one curve, one mode).
        frames = self.frames(context) if self.method == "BAKE" else None
        return self.conversion_options(frame_range=frames, all_takes=self.all_takes)


classes = (ROTATION_DOCTOR_OT_convert_rotation_mode,)
register, unregister = bpy.utils.register_classes_factory(classes)
