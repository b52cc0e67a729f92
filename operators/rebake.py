# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that re-bakes rotation curves so that Blender plays SLERP, NLERP or SQUAD between keys."""

import bpy

from ..operations import rebake
from .scope import SCOPE_ITEMS, Progress, describe_scope, finish, poll_editable_mode, targets_in_scope

INTERPOLATION_ITEMS = (
    ("SLERP", "SLERP",
     "The shortest great arc between key poses, at an even angular speed with Uniform timing"),
    ("NLERP", "NLERP",
     "Normalized linear blend between key poses: the same arcs, the speed most game engines play"),
    ("SQUAD", "SQUAD",
     "A smooth spherical spline through the key poses: no change of angular velocity at the keys"),
)

TIMING_ITEMS = (
    ("UNIFORM", "Uniform", "Even progress from key to key"),
    ("ORIGINAL", "Original",
     "Keep the original timing between keys (its ease-in and ease-out); only the path changes"),
)


class ROTATION_DOCTOR_OT_rebake(bpy.types.Operator):
    """Re-bake rotations so that the in-betweens follow SLERP, NLERP or SQUAD, keeping the key poses"""

    bl_idname = "rotation_doctor.rebake"
    bl_label = "Re-bake Rotation"
    bl_options = {"REGISTER", "UNDO"}

    interpolation: bpy.props.EnumProperty(
        name="Interpolation", items=INTERPOLATION_ITEMS, default="SLERP",
        description="The path the rotation follows between key poses")
    timing: bpy.props.EnumProperty(
        name="Timing", items=TIMING_ITEMS, default="UNIFORM",
        description="How far along the path each frame is")
    adaptive: bpy.props.BoolProperty(
        name="Adaptive", default=True,
        description="Write only as many keys as needed to stay within the tolerance of the path; "
                    "off keys every Step frames")
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=rebake.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0, precision=3,
        description="Adaptive: the largest angle, in degrees, that the playback may differ from the path "
                    "at any frame or half frame")
    step: bpy.props.IntProperty(
        name="Step", default=1, min=1, soft_max=10,
        description="Without Adaptive: frames between keys (the original key frames are always keyed)")
    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to re-bake")
    use_frame_range: bpy.props.BoolProperty(
        name="Frame Range", default=False,
        description="Re-bake only between the keys around Start and End; keys outside stay as they are. "
                    "Off re-bakes each rotation's whole keyed range")
    frame_start: bpy.props.IntProperty(
        name="Start", default=1, description="First frame to re-bake (widened to the key before it)")
    frame_end: bpy.props.IntProperty(
        name="End", default=250, description="Last frame to re-bake (widened to the key after it)")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    @classmethod
    def description(cls, context, properties):
        return "\n".join(filter(None, (cls.__doc__, describe_scope(context, properties.scope))))

    def invoke(self, context, event):
        if not self.properties.is_property_set("frame_start"):
            self.frame_start = context.scene.frame_start
        if not self.properties.is_property_set("frame_end"):
            self.frame_end = context.scene.frame_end
        return self.execute(context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "interpolation")
        layout.prop(self, "timing")
        layout.prop(self, "adaptive")
        if self.adaptive:
            layout.prop(self, "tolerance", text="Tolerance (°)")
        else:
            layout.prop(self, "step")
        layout.prop(self, "use_frame_range")
        if self.use_frame_range:
            layout.prop(self, "frame_start")
            layout.prop(self, "frame_end")
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        frame_range = (self.frame_start, self.frame_end) if self.use_frame_range else None
        options = rebake.RebakeOptions(
            interpolation=self.interpolation, timing=self.timing, step=self.step, adaptive=self.adaptive,
            tolerance_deg=self.tolerance, frame_range=frame_range)
        try:
            options.validate()
        except ValueError as error:
            message = str(error)
            self.report({"ERROR"}, message[:1].upper() + message[1:])
            return {"CANCELLED"}
        targets = targets_in_scope(context, self.scope)
        if not targets:
            where = "selected bones" if context.mode == "POSE" else "selected objects"
            self.report({"ERROR"}, f"No {where} to re-bake: select some, or set Scope to All")
            return {"CANCELLED"}

        with Progress(context, "Re-baking", len(targets)) as progress:
            report = rebake.rebake_targets(targets, options, progress=progress)

        return finish(self, context, "rebake", report, report.rebaked)


classes = (ROTATION_DOCTOR_OT_rebake,)
register, unregister = bpy.utils.register_classes_factory(classes)
