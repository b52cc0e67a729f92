"""animio: the one F-curve I/O layer of Rotation Doctor.

Find, read, evaluate and write the rotation curves of objects and pose bones, in bulk and
numpy-first. Operators and the batch front end use these functions; only ``action_compat`` knows
how Blender versions store F-curves.

Public API
----------
Targets (``targets``)
    RotationTarget, object_and_bone_targets, targets_with_rotation_animation,
    rotation_property, channel_count, ROTATION_MODES, EULER_ORDERS, rotation_paths, takes_in_file
Reading (``reading``)
    read_fcurve_keys, rotation_fcurves, rotation_key_count, read_rotation_keys, RotationKeys,
    inspect_rotation, RotationAnimationInfo, rotation_mode_animation, bad_keys, BadKeys
Evaluation (``evaluation``, pure numpy core in ``curvemath.curve_eval``)
    evaluate_fcurves, evaluate_rotation, normalize_rotation, rotation_keyed_frames,
    RotationSource, RotationSourceGroup, CurveKeys, PreparedCurves, evaluate_curves
Playback (``playback``)
    plays_through_nla, nla_mixing, players_of_curves, played_frame_range, sample_played_rotations,
    sample_played_channels, played_rotations
Writing (``writing``)
    write_rotation, write_rotation_channels, write_rotation_block, KeyBlock, keys_from_arrays,
    WriteResult, RotationSnapshot, snapshot_rotation, restore_rotation
Bone chains (``bone_chains``)
    ArmatureChains
Errors (``errors``)
    AnimIOError, NotEditableError, InvalidKeysError
"""

import importlib

# The pure parts are imported at once; the parts that need bpy only on first use, so that these names
# can be imported and tested without Blender.
from ..curvemath.curve_eval import (EASING_VALUES, HANDLE_TYPE_VALUES, INTERPOLATION_VALUES, CurveKeys,
                                    PreparedCurves, evaluate_curve, evaluate_curves, keyed_frames_union)
from .errors import AnimIOError, InvalidKeysError, NotEditableError

_BPY_MODULE_OF = {
    **dict.fromkeys(("evaluate_fcurves", "evaluate_rotation", "normalize_rotation",
                     "rotation_keyed_frames", "RotationSource", "RotationSourceGroup",
                     "normalize_rotation_in_place"), "evaluation"),
    **dict.fromkeys(("RotationAnimationInfo", "RotationKeys", "inspect_rotation", "rotation_mode_animation",
                     "bad_keys", "BadKeys",
                     "read_fcurve_keys", "read_rotation_keys", "rotation_fcurves", "rotation_key_count"), "reading"),
    **dict.fromkeys(("AXIS_ANGLE", "EULER_ORDERS", "OBJECT_TRANSFORMS_GROUP", "QUATERNION",
                     "ROTATION_MODES", "ROTATION_PROPERTIES", "RotationTarget", "channel_count",
                     "object_and_bone_targets", "rotation_property",
                     "targets_with_rotation_animation", "rotation_paths", "TakesInFile",
                     "takes_in_file"), "targets"),
    **dict.fromkeys(("plays_through_nla", "nla_mixing", "players_of_curves", "played_frame_range",
                     "sample_played_rotations", "sample_played_channels", "played_rotations",
                     "other_players_of_action"), "playback"),
    **dict.fromkeys(("ArmatureChains",), "bone_chains"),
    **dict.fromkeys(("WriteResult", "KeyBlock", "RotationSnapshot", "snapshot_rotation", "restore_rotation",
                     "keys_from_arrays", "write_rotation",
                     "write_rotation_channels", "write_rotation_block"), "writing"),
}


def __getattr__(name):
    module_name = _BPY_MODULE_OF.get(name)
    if module_name is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module_name}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_BPY_MODULE_OF))


__all__ = [
    "AnimIOError", "NotEditableError", "InvalidKeysError",
    "CurveKeys", "PreparedCurves", "evaluate_curve", "evaluate_curves", "keyed_frames_union",
    "INTERPOLATION_VALUES", "HANDLE_TYPE_VALUES", "EASING_VALUES",
    "evaluate_fcurves", "evaluate_rotation", "normalize_rotation", "normalize_rotation_in_place",
    "rotation_keyed_frames",
    "RotationSource", "RotationSourceGroup",
    "RotationAnimationInfo", "RotationKeys", "inspect_rotation", "rotation_mode_animation", "bad_keys", "BadKeys", "read_fcurve_keys",
    "read_rotation_keys", "rotation_fcurves", "rotation_key_count",
    "QUATERNION", "AXIS_ANGLE", "EULER_ORDERS", "ROTATION_MODES", "ROTATION_PROPERTIES",
    "OBJECT_TRANSFORMS_GROUP", "RotationTarget", "channel_count", "object_and_bone_targets",
    "rotation_property", "targets_with_rotation_animation", "rotation_paths", "TakesInFile", "takes_in_file",
    "plays_through_nla", "nla_mixing", "players_of_curves", "played_frame_range", "sample_played_rotations",
    "sample_played_channels", "played_rotations", "other_players_of_action",
    "WriteResult", "KeyBlock", "RotationSnapshot", "snapshot_rotation", "restore_rotation",
    "keys_from_arrays", "write_rotation", "write_rotation_channels",
    "write_rotation_block", "ArmatureChains",
]
