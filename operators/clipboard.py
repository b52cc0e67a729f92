# SPDX-License-Identifier: GPL-3.0-or-later
"""Copy As and Paste From: the active bone's or object's rotation, in another tool's terms, on the clipboard.

Copy As writes the rotation at the current frame as the chosen tool's code (``Quaternion.Euler(10f, 20f,
30f)`` for Unity, ``new THREE.Euler(0.1, 0.2, 0.3, 'XYZ')`` for three.js...); Paste From reads such a
literal, or plain numbers, in the chosen convention and sets the rotation in the target's own rotation
mode (the Euler angles nearest the current ones, the quaternion in the current one's hemisphere). Paste
changes the current value only: keyframes are left as they are, so on an animated rotation the pasted
pose holds until the frame changes or until it is keyed.

The rotation copied is the stored one (an object's relative to its parent, a bone's relative to its rest
pose), read as if that frame had Blender's world axes; see rotmath.conventions.
"""

import bpy
import numpy as np

from .. import animio, rotmath
from ..rotmath import conventions

_LABELS = {"blender": "Blender", "gltf": "glTF", "threejs": "three.js", "unity": "Unity", "unreal": "Unreal",
           "maya": "Maya", "scipy": "SciPy"}

CONVENTION_ITEMS = tuple(
    (name, _LABELS.get(name, name), f"{_LABELS.get(name, name)}: {preset.describe()}", index)
    for index, (name, preset) in enumerate(conventions.PRESETS.items()))

_STORAGE = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}


def active_rotation_target(context):
    """``(rna, label, None)`` for the active pose bone in Pose Mode or else the active object, or
    ``(None, None, message)`` saying why there is none."""
    if getattr(context, "mode", None) == "POSE":
        bone = getattr(context, "active_pose_bone", None)
        if bone is None:
            return None, None, "No active bone: click a bone first"
        return bone, f"{bone.id_data.name} / {bone.name}", None
    obj = getattr(context, "active_object", None)
    if obj is None:
        return None, None, "No active object: select one first"
    return obj, obj.name, None


def _poll(cls, context):
    rna, _label, message = active_rotation_target(context)
    if rna is None:
        cls.poll_message_set(message)
        return False
    return True


def _stored(rna):
    mode = rna.rotation_mode
    return mode, np.array(getattr(rna, _STORAGE.get(mode, "rotation_euler")), dtype=np.float64)


def _is_animated(rna, mode):
    """True when the rotation of `mode` has F-curves in the owner's action (so a frame change resets it)."""
    owner = rna.id_data
    bone_name = None if rna == owner else rna.name
    path = animio.RotationTarget(owner, bone_name).data_path(mode)
    return any(fcurve.data_path == path for fcurve in (animio.action_compat.fcurves_of(owner) or ()))


def literal_of(rna, convention_name):
    """The tool's literal of `rna`'s current rotation (what Copy As puts on the clipboard).

    Blender stores rotations as float32 (about 7 significant digits), so the literal has as many: 5
    decimals of a degree, 7 of a radian or a quaternion component. More would only show float32 noise
    (90 degrees stored in radians reads back as 90.000003).
    """
    mode, values = _stored(rna)
    conv = conventions.convention(convention_name)
    translated = conventions.from_blender_quaternion(rotmath.to_quaternion(values, mode), conv)
    return conventions.format_literal(translated, conv, digits=5 if conv.degrees else 7)


def value_from_literal(text, convention_name, mode, current):
    """Values in Blender's `mode` of a literal in `convention_name`, nearest the `current` values."""
    q = conventions.to_blender_quaternion(conventions.parse_literal(text, convention_name), convention_name)
    if mode == "QUATERNION":
        return rotmath.quaternion_compatible(q, current)
    if mode == "AXIS_ANGLE":
        return rotmath.axis_angle_compatible(rotmath.from_quaternion(q, mode), current)
    return rotmath.euler_compatible(rotmath.from_quaternion(q, mode), mode, current)


class ROTATION_DOCTOR_OT_copy_rotation_as(bpy.types.Operator):
    """Copy the active bone's or object's rotation at the current frame to the clipboard, written as the
    chosen tool's code (its axes, Euler order or quaternion layout, and units)"""

    bl_idname = "rotation_doctor.copy_rotation_as"
    bl_label = "Copy As"
    bl_options = {"REGISTER"}

    convention: bpy.props.EnumProperty(
        name="Convention", items=CONVENTION_ITEMS, default="unity",
        description="The tool whose terms the rotation is written in")

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def execute(self, context):
        rna, label, message = active_rotation_target(context)
        if rna is None:
            self.report({"ERROR"}, message)
            return {"CANCELLED"}
        try:
            text = literal_of(rna, self.convention)
        except ValueError as error:  # a zero quaternion or axis, stored on the target
            self.report({"ERROR"}, f"{label}: cannot read its rotation ({error})")
            return {"CANCELLED"}
        context.window_manager.clipboard = text
        self.report({"INFO"}, f"Copied {label} as {_LABELS.get(self.convention, self.convention)}: {text}")
        return {"FINISHED"}


class ROTATION_DOCTOR_OT_paste_rotation_from(bpy.types.Operator):
    """Set the active bone's or object's rotation from the clipboard: another tool's code (such as
    Quaternion.Euler(10f, 20f, 30f)) or plain numbers in the chosen convention. The rotation mode stays;
    keyframes are not changed (key the pose to keep it)"""

    bl_idname = "rotation_doctor.paste_rotation_from"
    bl_label = "Paste From"
    bl_options = {"REGISTER", "UNDO"}

    convention: bpy.props.EnumProperty(
        name="Convention", items=CONVENTION_ITEMS, default="unity",
        description="The tool whose terms the pasted numbers are in")
    text: bpy.props.StringProperty(
        name="Text", options={"SKIP_SAVE"},
        description="The literal or numbers to read; empty reads the clipboard")

    @classmethod
    def poll(cls, context):
        return _poll(cls, context)

    def execute(self, context):
        rna, label, message = active_rotation_target(context)
        if rna is None:
            self.report({"ERROR"}, message)
            return {"CANCELLED"}
        if rna.id_data.library is not None:
            self.report({"ERROR"}, f"{label} is linked from a library: its rotation cannot be set")
            return {"CANCELLED"}
        text = self.text or context.window_manager.clipboard
        if not text.strip():
            self.report({"ERROR"}, "The clipboard is empty: copy a rotation (for example "
                                   "Quaternion.Euler(10f, 20f, 30f) or three numbers) first")
            return {"CANCELLED"}
        mode, current = _stored(rna)
        try:
            value = value_from_literal(text, self.convention, mode, current)
        except ValueError as error:  # names the convention and what could not be read
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        setattr(rna, _STORAGE.get(mode, "rotation_euler"), tuple(float(v) for v in value))
        self.text = text  # the redo panel shows what was read
        keys = ("keyframes unchanged: insert a key to keep it past this frame" if _is_animated(rna, mode)
                else "not animated")
        self.report({"INFO"}, f"Set {label} from {_LABELS.get(self.convention, self.convention)} "
                              f"{text.strip()[:60]} in its own mode {mode} ({keys})")
        return {"FINISHED"}


classes = (ROTATION_DOCTOR_OT_copy_rotation_as, ROTATION_DOCTOR_OT_paste_rotation_from)
register, unregister = bpy.utils.register_classes_factory(classes)
