"""scipy as an independent oracle for the pure tests: Blender's modes expressed through Rotation."""

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
ALL_MODES = ("QUATERNION",) + EULER_ORDERS + ("AXIS_ANGLE",)
_SLOT = {"X": 0, "Y": 1, "Z": 2}


def sequence_to_slots(angles_in_sequence, order):
    """scipy's angles (in sequence order) put into Blender's x, y, z slots."""
    slots = np.empty_like(angles_in_sequence)
    for position, axis in enumerate(order):
        slots[..., _SLOT[axis]] = angles_in_sequence[..., position]
    return slots


def slots_to_sequence(euler, order):
    return np.stack([euler[..., _SLOT[axis]] for axis in order], axis=-1)


def rotation_from_mode(values, mode):
    """A scipy Rotation from values stored in one of Blender's modes."""
    values = np.asarray(values, dtype=float)
    if mode == "QUATERNION":
        return Rotation.from_quat(values[..., [1, 2, 3, 0]])
    if mode == "AXIS_ANGLE":
        axis = values[..., 1:] / np.linalg.norm(values[..., 1:], axis=-1, keepdims=True)
        return Rotation.from_rotvec(axis * values[..., :1])
    # Blender's 'XYZ' is scipy's extrinsic 'xyz' with the angles in sequence order.
    return Rotation.from_euler(mode.lower(), slots_to_sequence(values, mode))


def values_in_mode(rotation, mode):
    """Values in Blender's storage of `mode` for a scipy Rotation."""
    if mode == "QUATERNION":
        return rotation.as_quat()[..., [3, 0, 1, 2]]
    if mode == "AXIS_ANGLE":
        rotvec = rotation.as_rotvec()
        angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
        axis = np.where(angle > 0, rotvec / np.where(angle > 0, angle, 1), [0.0, 1.0, 0.0])
        return np.concatenate([angle, axis], axis=-1)
    with warnings.catch_warnings():  # scipy warns at gimbal lock; the tests compare those as matrices
        warnings.simplefilter("ignore", UserWarning)
        return sequence_to_slots(rotation.as_euler(mode.lower()), mode)


def random_rotations(count, seed):
    return Rotation.random(count, random_state=seed)
