# SPDX-License-Identifier: GPL-3.0-or-later
"""The properties an operator and the scene setting behind its panel share, declared once.

A panel keeps the animator's choice on the scene and hands it to the operator's property of the same
meaning: both are made here, from one name, one range and one tooltip, so that they cannot drift apart.
Each function returns a ``bpy.props`` declaration; ``extra`` keyword arguments go to it (a scene setting
that follows a preference passes its ``get`` and ``set``).
"""

import bpy

from ..operations import analysis, conversion, identifiers, rebake, simplify
from . import choices


def _with_default(default, extra):
    """A property with a getter has no stored default of its own."""
    return extra if "get" in extra else {"default": default, **extra}


def scope_property(verb, default="SELECTED", **extra):
    return bpy.props.EnumProperty(name="Scope", items=choices.SCOPE_ITEMS, default=default,
                                  description=f"Which objects and bones to {verb}", **extra)


def all_takes_property(verb, default=False, **extra):
    """Whether an operation works on every take of its targets, as ``--all-actions`` on the command line."""
    return bpy.props.BoolProperty(
        name="All Takes", default=default,
        description=f"Also {verb} the targets' other takes (the actions of their NLA strips, and unused actions "
                    "made for them, such as an FBX or glTF file's other animations), each on its own, as "
                    "--all-actions does on the command line. Off: the active action alone (the result says "
                    "how many other takes were left alone)", **extra)


def target_mode_property():
    return bpy.props.EnumProperty(name="Mode", items=choices.CONVERT_MODE_ITEMS, default="QUATERNION",
                                  description="Rotation mode to convert the animation to (or each target to "
                                              "its best Euler order)")


def euler_order_property(name, description, default="XYZ"):
    return bpy.props.EnumProperty(name=name, items=choices.EULER_ORDER_ITEMS, default=default,
                                  description=description)


def method_property():
    return bpy.props.EnumProperty(name="Method", items=choices.METHOD_ITEMS, default=identifiers.DEFAULT_METHOD,
                                  description="Which frames get keys in the new mode")


def tolerance_property(what, default, **extra):
    """The largest angle, in degrees, `what` ("the converted motion may differ from the original")."""
    return bpy.props.FloatProperty(
        name="Tolerance", min=0.001, soft_max=5.0, precision=3,
        description=f"The largest angle, in degrees, that {what}", **_with_default(default, extra))


def conversion_tolerance_property(**extra):
    return tolerance_property("the converted motion may differ from the original at any frame or half "
                              "frame (Adaptive)", conversion.DEFAULT_TOLERANCE_DEG, **extra)


def rebake_tolerance_property(**extra):
    return tolerance_property("the playback may differ from the path at any frame or half frame "
                              "(Adaptive)", rebake.DEFAULT_TOLERANCE_DEG, **extra)


def simplify_tolerance_property(what="the played rotation may differ from the original at any time"):
    return tolerance_property(what, simplify.DEFAULT_TOLERANCE_DEG)


def bake_step_property():
    return bpy.props.IntProperty(name="Step", default=identifiers.DEFAULT_STEP, min=1, soft_max=10,
                                 description="Bake: frames between keys")


def interpolation_property():
    return bpy.props.EnumProperty(name="Interpolation", items=choices.INTERPOLATION_ITEMS,
                                  default=identifiers.DEFAULT_INTERPOLATION,
                                  description="The path the rotation follows between key poses")


def timing_property():
    return bpy.props.EnumProperty(name="Timing", items=choices.TIMING_ITEMS, default=identifiers.DEFAULT_TIMING,
                                  description="How far along the path each frame is")


def adaptive_property():
    return bpy.props.BoolProperty(
        name="Adaptive", default=True,
        description="Write only as many keys as needed to stay within the tolerance of the path; off keys "
                    "every Step frames")


def rebake_step_property():
    return bpy.props.IntProperty(
        name="Step", default=identifiers.DEFAULT_STEP, min=1, soft_max=10,
        description="Without Adaptive: frames between keys (the original key frames are always keyed)")


def threshold_property(name, **extra):
    return bpy.props.FloatProperty(
        name=name, min=0.0, max=90.0, soft_max=30.0, precision=1,
        description="A frame counts as gimbal lock when the middle Euler angle is within this many "
                    "degrees of +-90 (two rotation axes almost line up)",
        **_with_default(analysis.DEFAULT_THRESHOLD_DEG, extra))


def gimbal_order_property(name):
    return euler_order_property(
        name, "The Euler order in which quaternion and axis-angle rotations are checked for gimbal lock "
              "(Euler rotations always use their own order)", analysis.DEFAULT_GIMBAL_ORDER)


def convention_property(description):
    return bpy.props.EnumProperty(name="Convention", items=choices.CONVENTION_ITEMS,
                                  default=identifiers.DEFAULT_CONVENTION, description=description)


# --- the frame range: one enum and a custom Start and End --------------------------------------------

def range_mode_property(items=choices.FRAME_RANGE_ITEMS, default=identifiers.DEFAULT_FRAME_RANGE):
    return bpy.props.EnumProperty(
        name="Frames", items=items, default=default,
        description="Which frames: " + "; ".join(f"{name}, {text[0].lower()}{text[1:]}" for _, name, text in items))


def frame_start_property():
    return bpy.props.IntProperty(name="Start", default=1, description="Custom: the first frame")


def frame_end_property():
    return bpy.props.IntProperty(name="End", default=250, description="Custom: the last frame")


FRAME_RANGE_NAMES = ("range_mode", "frame_start", "frame_end")


def frame_range_values(data):
    """``{range_mode, frame_start, frame_end}`` of a scene setting, for the operator's button."""
    return {name: getattr(data, name) for name in FRAME_RANGE_NAMES}


def draw_frame_range(layout, data):
    """The frame-range choice of an operator or a scene setting, with Start and End when Custom."""
    layout.prop(data, "range_mode")
    if data.range_mode == "CUSTOM":
        column = layout.column(align=True)
        column.prop(data, "frame_start")
        column.prop(data, "frame_end")


# --- Smooth Rotations ----------------------------------------------------------------------------------

def smooth_cutoff_property(default=identifiers.DEFAULT_SMOOTH_CUTOFF_HZ, min_hz=0.01, what=""):
    return bpy.props.FloatProperty(
        name="Cutoff (Hz)", default=default, min=min_hz, soft_max=30.0, precision=2,
        description="Smooth Rotations: the low-pass filter's cutoff in Hz at the scene's frame rate (below half "
                    "of it): motion faster than this is smoothed away" + what)


def smooth_order_property():
    return bpy.props.IntProperty(name="Order", default=identifiers.DEFAULT_SMOOTH_ORDER, min=1, max=8,
                                 description="Smooth Rotations: the Butterworth filter's order (steeper when higher)")


def smooth_cap_property():
    return bpy.props.FloatProperty(
        name="Cap (°)", default=identifiers.DEFAULT_SMOOTH_CAP_DEG, min=0.01, soft_max=20.0, precision=2,
        description="Smooth Rotations: no pose moves further than this many degrees from the original, at any "
                    "time (where the filter would, the result is pulled back smoothly)")


# --- Simplify's tolerance at bone tips ---------------------------------------------------------------------

def tolerance_unit_property(name="Tolerance In",
                            description="Simplify and Bake Visual: an angle per rotation, or a distance at the bones' "
                                        "tips"):
    return bpy.props.EnumProperty(name=name, items=choices.TOLERANCE_UNIT_ITEMS,
                                  default=identifiers.DEFAULT_TOLERANCE_UNIT, description=description)


def smooth_cap_unit_property():
    return tolerance_unit_property("Cap In", "Smooth Rotations: the cap as an angle per rotation, or as a "
                                             "distance at the bones' tips")


def smooth_cap_cm_property():
    return tip_tolerance_property("Cap at Tips (cm)", "Smooth Rotations with Distance at Tips", " from the original")


def tip_tolerance_property(name="Tip Tolerance (cm)", what="Simplify and Bake Visual with Distance at Tips", since=""):
    return bpy.props.FloatProperty(
        name=name, default=identifiers.DEFAULT_TIP_TOLERANCE_CM, min=0.0001, soft_max=10.0, precision=3,
        description=f"{what}: the farthest, in centimetres in the scene (its unit scale applied), any bone's head "
                    f"or tail may move{since} through its chain, at any time")
