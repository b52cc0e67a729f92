# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that converts the rotation mode of animation without changing the motion."""

import bpy

from ..operations import conversion
from .scope import SCOPE_ITEMS, Progress, describe_scope, finish, poll_editable_mode, targets_in_scope

MODE_ITEMS = (
    ("QUATERNION", "Quaternion (WXYZ)", "No gimbal lock; interpolates the shortest way between keys"),
    ("XYZ", "XYZ Euler", "X first, then Y, then Z, about the parent's axes; Y locks at +-90 degrees"),
    ("XZY", "XZY Euler", "X first, then Z, then Y; Z locks at +-90 degrees"),
    ("YXZ", "YXZ Euler", "Y first, then X, then Z; X locks at +-90 degrees"),
    ("YZX", "YZX Euler", "Y first, then Z, then X; Z locks at +-90 degrees"),
    ("ZXY", "ZXY Euler", "Z first, then X, then Y; X locks at +-90 degrees"),
    ("ZYX", "ZYX Euler", "Z first, then Y, then X; Y locks at +-90 degrees"),
    ("AXIS_ANGLE", "Axis Angle", "An angle about an axis (W is the angle)"),
)

METHOD_ITEMS = (
    ("ADAPTIVE", "Adaptive",
     "Keep the keyed frames and add keys only where the motion would stray beyond the tolerance"),
    ("KEYS", "Keys Only",
     "Convert at the keyed frames only, keeping their timing and interpolation; in-betweens may move"),
    ("BAKE", "Bake",
     "Key every Step frames over the frame range; exact at the baked frames"),
)


class ROTATION_DOCTOR_OT_convert_rotation_mode(bpy.types.Operator):
    """Change the rotation mode and convert the animation with it, keeping the motion"""

    bl_idname = "rotation_doctor.convert_rotation_mode"
    bl_label = "Convert Rotation Mode"
    bl_options = {"REGISTER", "UNDO"}

    target_mode: bpy.props.EnumProperty(
        name="Mode", items=MODE_ITEMS, default="QUATERNION",
        description="Rotation mode to convert the animation to")
    method: bpy.props.EnumProperty(
        name="Method", items=METHOD_ITEMS, default="ADAPTIVE",
        description="Which frames get keys in the new mode")
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=conversion.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0,
        precision=3, subtype="NONE", unit="NONE",
        description="Adaptive: the largest angle, in degrees, that the converted motion may differ "
                    "from the original at any frame or half frame")
    step: bpy.props.IntProperty(
        name="Step", default=1, min=1, soft_max=10,
        description="Bake: frames between keys")
    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to convert")
    all_takes: bpy.props.BoolProperty(
        name="All Takes", default=True,
        description="Also convert the target's other takes (the actions of its NLA strips, and unused "
                    "actions made for it, such as an FBX file's other takes), so that they still play in "
                    "the new mode. Off: the active action alone")
    use_scene_range: bpy.props.BoolProperty(
        name="Scene Range", default=False,
        description="Bake: bake the scene's frame range instead of each rotation's keyed range")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    @classmethod
    def description(cls, context, properties):
        return "\n".join(filter(None, (cls.__doc__, describe_scope(context, properties.scope))))

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "target_mode")
        layout.prop(self, "method")
        if self.method == "ADAPTIVE":
            layout.prop(self, "tolerance", text="Tolerance (°)")
        elif self.method == "BAKE":
            layout.prop(self, "step")
            layout.prop(self, "use_scene_range")
        layout.prop(self, "all_takes")
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        scene = context.scene
        frame_range = (scene.frame_start, scene.frame_end) if self.use_scene_range else None
        options = conversion.ConversionOptions(
            target_mode=self.target_mode, method=self.method, tolerance_deg=self.tolerance,
            step=self.step, frame_range=frame_range, all_takes=self.all_takes)
        targets = targets_in_scope(context, self.scope)
        if not targets:
            where = "selected bones" if context.mode == "POSE" else "selected objects"
            self.report({"ERROR"}, f"No {where} to convert: select some, or set Scope to All")
            return {"CANCELLED"}

        try:
            with Progress(context, "Converting", len(targets)) as progress:
                report = conversion.convert_targets(targets, options, progress=progress)
        except ValueError as error:  # bad options, refused before anything is written
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}

        return finish(self, context, "convert", report, report.converted)


classes = (ROTATION_DOCTOR_OT_convert_rotation_mode,)
register, unregister = bpy.utils.register_classes_factory(classes)
