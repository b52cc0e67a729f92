"""Pure rotation maths for Rotation Doctor: numpy arrays in, numpy arrays out.

Nothing here imports bpy or mathutils, warns or prints; bad input raises ValueError with a message
that names the problem. Arrays are float64 and batch-first: any leading shape is accepted, and track
functions take time along the first axis. See DEVELOPERS.md for Blender's conventions.
"""

from ._checks import EULER_ORDERS, ROTATION_MODES
from .conventions import (
    PRESETS, Convention, format_literal, from_blender_joint_quaternion, from_blender_quaternion, parse_literal,
    to_blender_joint_quaternion, to_blender_quaternion, translate,
)
from .continuity import (
    axis_angle_compatible, axis_angle_continuous, continuous_track, euler_compatible, euler_continuous,
    quaternion_compatible, quaternion_continuous,
)
from .conversions import (
    as_rotation_matrices, axis_angle_to_quaternion, convert, euler_axes, euler_other_branch,
    euler_small_turn, euler_to_matrix, euler_to_quaternion, from_matrix, from_quaternion, matrix_to_euler,
    matrix_to_quaternion, quaternion_multiply, quaternion_to_axis_angle, quaternion_to_euler,
    quaternion_to_matrix, rotation_size, to_matrix, to_quaternion,
)
from .diagnostics import (
    GimbalAnalysis, GimbalRegions, OrderRanking, best_euler_order, gimbal_analysis, gimbal_margins_by_order,
    gimbal_regions, quaternion_sign_flips, rank_euler_orders,
)
from .euler_jumps import (
    BRANCH_FLIP_SAVING_DEG, TURN_SPEED_DEG, WRAP_MIN_SPEED_DEG, WRAP_SPEED_RATIO, EulerDiscontinuities,
    euler_branch_flips, euler_discontinuities, euler_filtered, euler_wraps,
)
from .interpolation import nlerp, slerp
from .modes import as_quaternions, compatible
from .measures import angle_between, gimbal_margin, gimbal_margin_of_quaternion, unit_angle_between
from .splines import (
    PATHS, interpolate_keys, quaternion_conjugate, quaternion_exp, quaternion_log, squad,
    squad_control_points, squad_segment, turn_positions, uniform_positions,
)

__all__ = [
    "EULER_ORDERS", "ROTATION_MODES",
    # other tools' conventions
    "Convention", "PRESETS", "translate", "to_blender_quaternion", "from_blender_quaternion", "format_literal",
    "parse_literal", "from_blender_joint_quaternion", "to_blender_joint_quaternion",
    # conversions
    "to_quaternion", "from_quaternion", "to_matrix", "from_matrix", "convert", "rotation_size",
    "quaternion_to_matrix", "matrix_to_quaternion", "as_rotation_matrices", "euler_to_quaternion",
    "quaternion_to_euler", "euler_to_matrix", "matrix_to_euler", "euler_other_branch", "euler_axes",
    "euler_small_turn",
    "axis_angle_to_quaternion", "quaternion_to_axis_angle", "quaternion_multiply",
    # continuity
    "euler_compatible", "euler_continuous", "quaternion_compatible", "quaternion_continuous",
    "axis_angle_compatible", "axis_angle_continuous", "continuous_track",
    # any mode as one
    "as_quaternions", "compatible",
    # interpolation and measures
    "slerp", "nlerp", "angle_between", "unit_angle_between", "gimbal_margin", "gimbal_margin_of_quaternion",
    # paths through keys and their timing
    "PATHS", "quaternion_conjugate", "quaternion_log", "quaternion_exp", "squad_control_points",
    "squad_segment", "squad", "interpolate_keys", "uniform_positions", "turn_positions",
    # diagnostics: gimbal regions, sign flips, Euler discontinuities, order ranking
    "BRANCH_FLIP_SAVING_DEG", "WRAP_MIN_SPEED_DEG", "WRAP_SPEED_RATIO", "TURN_SPEED_DEG", "GimbalRegions",
    "EulerDiscontinuities", "OrderRanking", "GimbalAnalysis",
    "gimbal_regions", "gimbal_analysis", "quaternion_sign_flips", "euler_branch_flips", "euler_wraps",
    "euler_filtered", "euler_discontinuities", "gimbal_margins_by_order", "rank_euler_orders",
    "best_euler_order",
]
