# SPDX-License-Identifier: GPL-3.0-or-later
"""The identifiers the library's options accept and their defaults, in one place, with no bpy: the
operations validate against them, and the sidebar's enum items (``settings/choices.py``), the operator
properties and the command line's choices and defaults are built from (or checked against) them.
"""

from ..rotmath import PATHS

#: How a conversion keys the new mode (``conversion.ConversionOptions.method``).
METHODS = ("KEYS", "ADAPTIVE", "BAKE")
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

#: Smooth Rotations (``smooth.SmoothOptions``): how the smoothed motion is keyed, and the filter's defaults.
SMOOTH_KEYS = ("EVERY_FRAME", "SIMPLIFY")
DEFAULT_SMOOTH_KEYS = "EVERY_FRAME"
DEFAULT_SMOOTH_CUTOFF_HZ = 6.0
DEFAULT_SMOOTH_ORDER = 2
DEFAULT_SMOOTH_CAP_DEG = 2.0
