# SPDX-License-Identifier: GPL-3.0-or-later
"""The Smooth Rotations operator: the rotation itself low-passed (zero phase), within a cap of the
original, selected keys kept when asked."""

import bpy

from ..operations import smooth
from ..settings import option_properties
from .scope import FrameRange, ScopedOperation


class ROTATION_DOCTOR_OT_smooth(FrameRange, ScopedOperation, bpy.types.Operator):
    """Smooth the jitter of rotations (motion capture, video capture) with a Butterworth filter run forwards
    and backwards on the rotation itself: no flips or wraps, no pose further than the cap from the original,
    selected keys kept when asked; a key on every frame of the range"""

    bl_idname = "rotation_doctor.smooth"
    bl_label = "Smooth Rotations"
    verb, progress_verb, report_key, changes = "smooth", "Smoothing", "smooth", "smoothed"

    cutoff: option_properties.smooth_cutoff_property()
    order: option_properties.smooth_order_property()
    cap: option_properties.smooth_cap_property()
    cap_unit: option_properties.smooth_cap_unit_property()
    cap_cm: option_properties.smooth_cap_cm_property()
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False,
        description="Pin every frame where a rotation channel has a selected key: its keys stay exactly, and the "
                    "smoothed motion blends into it without a kink")
    scope: option_properties.scope_property("smooth")
    all_takes: option_properties.all_takes_property("smooth")

    def draw_options(self, layout):
        for name in ("cutoff", "order"):
            layout.prop(self, name)
        layout.row().prop(self, "cap_unit", expand=True)
        if self.cap_unit == "TIP_DISTANCE":
            layout.prop(self, "cap_cm")
        for name in ("cap", "keep_selected"):
            layout.prop(self, name)
        self.draw_frame_range(layout)
        layout.prop(self, "all_takes")

    def library_options(self, context):
        scene = context.scene
        options = smooth.SmoothOptions(cutoff_hz=self.cutoff, order=self.order, cap_deg=self.cap,
                                       keep_selected=self.keep_selected, frame_range=self.frames(context),
                                       all_takes=self.all_takes,
                                       cap_cm=self.cap_cm if self.cap_unit == "TIP_DISTANCE" else None)
        options.validate(scene.render.fps / scene.render.fps_base)
        return options

    def run(self, context, targets, options, progress):
        return smooth.smooth_targets(targets, options, progress=progress, scene=context.scene)


classes = (ROTATION_DOCTOR_OT_smooth,)
register, unregister = bpy.utils.register_classes_factory(classes)
