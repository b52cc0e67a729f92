# SPDX-License-Identifier: GPL-3.0-or-later
"""Copy As and Paste From: the active bone's or object's rotation, in another tool's terms, on the clipboard.

Copy As writes the rotation at the current frame as the chosen tool's code (``Quaternion.Euler(10f, 20f,
30f)`` for Unity, ``new THREE.Euler(0.1, 0.2, 0.3, 'XYZ')`` for three.js...); Paste From reads such a
literal, or plain numbers, in the chosen convention and sets the rotation in the target's own rotation
mode (the Euler angles nearest the current ones, the quaternion in the current one's hemisphere). Paste
changes the current value only: keyframes are left as they are, so on an animated rotation the pasted
pose holds until the frame changes or until it is keyed.

The rotation copied is an object's stored one (relative to its parent), read as if that frame had
Blender's world axes. A bone's is, for the tools whose bones come through glTF (glTF, three.js), its
joint's rotation as Blender's glTF exporter writes the node: relative to the parent joint, rest
included (the root joint relative to the armature object), from the pose matrices (so constraints and
IK count too); for the others its stored basis rotation (relative to its rest pose) in the tool's axes.
See rotmath.conventions and :func:`settings.choices.copied_rotation_label`, which the panel shows.
"""

import bpy
import numpy as np

from .. import animio, rotmath
from ..animio import action_compat
from ..rotmath import conventions
from ..settings import option_properties
from ..settings.choices import convention_label
from ..settings.targets import active_target
from .scope import poll_active_target


def _is_animated(target, mode):
    """True when the rotation of `mode` has F-curves in the owner's action (so a frame change resets it)."""
    path = target.data_path(mode)
    return any(fcurve.data_path == path for fcurve in (action_compat.fcurves_of(target.owner) or ()))


def _rotation_of(matrix):
    """Unit quaternion (w, x, y, z) of a Blender matrix's rotation, its scale taken out (a negative
    scale as ``Matrix.decompose`` takes it: the rotation of the negated matrix)."""
    u, _, vt = np.linalg.svd(np.array(matrix, dtype=np.float64)[:3, :3])
    rotation = u @ vt
    return rotmath.matrix_to_quaternion(-rotation if np.linalg.det(rotation) < 0 else rotation)


def joint_rotation(target):
    """(q, is_root) of a bone's glTF joint: its pose relative to the parent bone's pose in the armature's
    space (``parent.matrix^-1 @ matrix``), or for a root bone its pose there; see
    ``rotmath.conventions.from_blender_joint_quaternion``. The pose matrices are brought up to date
    with the values on screen first."""
    bpy.context.view_layer.update()
    pose_bone = target.pose_bone
    if pose_bone.parent is None:
        return _rotation_of(pose_bone.matrix), True
    return _rotation_of(np.linalg.inv(np.array(pose_bone.parent.matrix)) @ np.array(pose_bone.matrix)), False


def _as_joint(target, conv) -> bool:
    return target.is_bone and conv.joints


def literal_of(target, convention_name):
    """The tool's literal of the target's current rotation (what Copy As puts on the clipboard).

    Blender stores rotations as float32 (about 7 significant digits), so the literal has as many: 5
    decimals of a degree, 7 of a radian or a quaternion component. More would only show float32 noise
    (90 degrees stored in radians reads back as 90.000003).
    """
    conv = conventions.convention(convention_name)
    if _as_joint(target, conv):
        q, is_root = joint_rotation(target)
        translated = conventions.from_blender_joint_quaternion(q, conv, root=is_root)
    else:
        q = rotmath.to_quaternion(target.current_value(), target.rotation_mode)
        translated = conventions.from_blender_quaternion(q, conv)
    return conventions.format_literal(translated, conv, digits=5 if conv.degrees else 7)


def value_from_literal(text, convention_name, mode, current, target=None):
    """Values in Blender's `mode` of a literal in `convention_name`, nearest the `current` values.

    For a bone `target` in a convention of joints the literal is the joint's rotation: the bone's new
    basis B' = B J^-1 J' turns its joint from J (now) to J' (read), which is exact where the pose is
    the rest chain's (the parent's pose, the rest offset, then the basis); constraints come after.
    """
    conv = conventions.convention(convention_name)
    values = conventions.parse_literal(text, convention_name)
    if target is not None and _as_joint(target, conv):
        joint_now, is_root = joint_rotation(target)
        joint_read = conventions.to_blender_joint_quaternion(values, conv, root=is_root)
        turn = rotmath.quaternion_multiply(rotmath.quaternion_conjugate(joint_now), joint_read)
        q = rotmath.quaternion_multiply(rotmath.to_quaternion(current, mode), turn)
    else:
        q = conventions.to_blender_quaternion(values, conv)
    if mode == "QUATERNION":
        return rotmath.quaternion_compatible(q, current)
    if mode == "AXIS_ANGLE":
        return rotmath.axis_angle_compatible(rotmath.from_quaternion(q, mode), current)
    return rotmath.euler_compatible(rotmath.from_quaternion(q, mode), mode, current)


class _ActiveTargetRotation:
    """What Copy As and Paste From share: the active bone or object, refused with a reason when none."""

    @classmethod
    def poll(cls, context):
        return poll_active_target(cls, context)

    def execute(self, context):
        target, message = active_target(context)
        if target is None:
            self.report({"ERROR"}, message)
            return {"CANCELLED"}
        return self.execute_on(context, target)


class ROTATION_DOCTOR_OT_copy_rotation_as(_ActiveTargetRotation, bpy.types.Operator):
    """Copy the active bone's or object's rotation at the current frame to the clipboard, written as the
    chosen tool's code (its axes, Euler order or quaternion layout, and units)"""

    bl_idname = "rotation_doctor.copy_rotation_as"
    bl_label = "Copy As"
    bl_options = {"REGISTER"}

    convention: option_properties.convention_property("The tool whose terms the rotation is written in")

    def execute_on(self, context, target):
        label = target.label
        try:
            text = literal_of(target, self.convention)
        except ValueError as error:  # a zero quaternion or axis, stored on the target
            self.report({"ERROR"}, f"{label}: cannot read its rotation ({error})")
            return {"CANCELLED"}
        context.window_manager.clipboard = text
        self.report({"INFO"}, f"Copied {label} as {convention_label(self.convention)}: {text}")
        return {"FINISHED"}


class ROTATION_DOCTOR_OT_paste_rotation_from(_ActiveTargetRotation, bpy.types.Operator):
    """Set the active bone's or object's rotation from the clipboard: another tool's code (such as
    Quaternion.Euler(10f, 20f, 30f)) or plain numbers in the chosen convention. The rotation mode stays;
    keyframes are not changed (key the pose to keep it)"""

    bl_idname = "rotation_doctor.paste_rotation_from"
    bl_label = "Paste From"
    bl_options = {"REGISTER", "UNDO"}

    convention: option_properties.convention_property("The tool whose terms the pasted numbers are in")
    text: bpy.props.StringProperty(
        name="Text", options={"SKIP_SAVE"},
        description="The literal or numbers to read; empty reads the clipboard")

    def execute_on(self, context, target):
        label = target.label
        if target.owner.library is not None:
            self.report({"ERROR"}, f"{label} is linked from a library: its rotation cannot be set")
            return {"CANCELLED"}
        text = self.text or context.window_manager.clipboard
        if not text.strip():
            self.report({"ERROR"}, "The clipboard is empty: copy a rotation (for example "
                                   "Quaternion.Euler(10f, 20f, 30f) or three numbers) first")
            return {"CANCELLED"}
        mode, current = target.rotation_mode, target.current_value()
        try:
            value = value_from_literal(text, self.convention, mode, current, target)
        except ValueError as error:  # names the convention and what could not be read
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        setattr(target.rna, animio.rotation_property(mode), tuple(float(v) for v in value))
        self.text = text  # the redo panel shows what was read
        keys = ("keyframes unchanged: insert a key to keep it past this frame" if _is_animated(target, mode)
                else "not animated")
        self.report({"INFO"}, f"Set {label} from {convention_label(self.convention)} "
                              f"{text.strip()[:60]} in its own mode {mode} ({keys})")
        return {"FINISHED"}


classes = (ROTATION_DOCTOR_OT_copy_rotation_as, ROTATION_DOCTOR_OT_paste_rotation_from)
register, unregister = bpy.utils.register_classes_factory(classes)
