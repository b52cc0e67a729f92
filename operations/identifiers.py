# SPDX-License-Identifier: GPL-3.0-or-later
"""The identifiers the library's options accept and their defaults, in one place, with no bpy: the
operations validate against them, and the sidebar's enum items (``settings/choices.py``), the operator
properties and the command line's choices and defaults are built from (or checked against) them.
"""

from ..rotmath import PATHS
from ..rotmath.conventions import PRESETS

#: How a conversion keys the new mode (``conversion.ConversionOptions.method``), in the order the
#: sidebar lists them.
METHODS = ("ADAPTIVE", "KEYS", "BAKE")
DEFAULT_METHOD = "ADAPTIVE"

#: The paths a re-bake draws between key poses (``rebake.RebakeOptions.interpolation``).
INTERPOLATIONS = PATHS  # ('SLERP', 'NLERP', 'SQUAD')
DEFAULT_INTERPOLATION = "SLERP"
#: How a re-bake times its path (``rebake.RebakeOptions.timing``).
TIMINGS = ("UNIFORM", "ORIGINAL")
DEFAULT_TIMING = "UNIFORM"

#: Frames between keys of a bake or a re-bake.
DEFAULT_STEP = 1

#: The worst deviation (degrees) an edit with a tolerance may make unless told otherwise (conversion,
#: re-bake, simplify, the visual bake).
DEFAULT_TOLERANCE_DEG = 0.1

#: The gimbal margin (degrees) below which an analysis counts frames as near lock, and the Euler order
#: in which it judges quaternion and axis-angle targets.
DEFAULT_THRESHOLD_DEG = 10.0
DEFAULT_GIMBAL_ORDER = "XYZ"

#: The rotation mode the command line imports a .bvh file's bones in (Blender's importer's ``rotate_mode``).
BVH_ROTATE_MODES = ("NATIVE", "QUATERNION")
DEFAULT_BVH_ROTATE_MODE = "NATIVE"

#: Which targets an operator works on (its ``scope``), and what every panel starts with (All: the
#: findings list shows the whole scene, and Fix, Convert and Re-bake then work on what the list
#: showed; the operators called without the panel keep Blender's convention, the selection).
SCOPES = ("SELECTED", "ALL")
DEFAULT_SCOPE = "ALL"

#: Which frames an operator works on (``operators.scope.FrameRange.range_mode``); an operation that has
#: no keys to go by (Bake Visual) offers all but KEYED.
FRAME_RANGES = ("KEYED", "SCENE", "CUSTOM")
DEFAULT_FRAME_RANGE = "KEYED"

#: Other tools' rotation conventions (``rotmath.conventions.PRESETS``): the clipboard's and translate's.
CONVENTIONS = tuple(PRESETS)
DEFAULT_CONVENTION = "unity"

#: Smooth Rotations (``smooth.SmoothOptions``): how the smoothed motion is keyed, and the filter's defaults.
SMOOTH_KEYS = ("EVERY_FRAME", "SIMPLIFY")
DEFAULT_SMOOTH_KEYS = "EVERY_FRAME"
DEFAULT_SMOOTH_CUTOFF_HZ = 6.0
DEFAULT_SMOOTH_ORDER = 2
DEFAULT_SMOOTH_CAP_DEG = 2.0

#: What Simplify's tolerance is in (``simplify.SimplifyOptions``: ``tolerance_deg``, or ``tolerance_cm`` at bone
#: tips), and the distance it starts from.
TOLERANCE_UNITS = ("DEGREES", "TIP_DISTANCE")
DEFAULT_TOLERANCE_UNIT = "DEGREES"
DEFAULT_TIP_TOLERANCE_CM = 0.1
