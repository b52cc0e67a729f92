"""Rotations of any of Blender's modes as one: quaternions of evaluated values, and the stored form of a
rotation closest to a reference, whatever the mode."""

from ._checks import check_mode
from .continuity import axis_angle_compatible, euler_compatible, quaternion_compatible
from .conversions import to_quaternion


def as_quaternions(values, mode):
    """Quaternions (w, x, y, z) of rotations evaluated in `mode`, as Blender plays them: quaternion
    values are taken as they are (an evaluation normalizes them already), the others converted.

    Parameters
    ----------
    values : array_like, shape (..., 4) or (..., 3)
        Unit quaternions, axis-angle (angle, x, y, z) or Euler angles, as `mode` says.
    mode : str
        One of :data:`ROTATION_MODES`.

    Returns
    -------
    ndarray, shape (..., 4)
        `values` itself for QUATERNION.

    Examples
    --------
    >>> import numpy as np
    >>> (np.round(as_quaternions(np.array([[0.0, 0.0, np.pi]]), 'XYZ'), 4) + 0.0).tolist()
    [[0.0, 0.0, 0.0, 1.0]]
    >>> q = np.array([[0.6, 0.0, 0.8, 0.0]])
    >>> as_quaternions(q, 'QUATERNION') is q
    True
    """
    if mode == "QUATERNION":
        return values
    return to_quaternion(values, mode)


def compatible(values, mode, reference):
    """Each rotation stored in `mode` as the stored form of it closest to its reference: quaternions in the
    reference's hemisphere (:func:`quaternion_compatible`), axis-angle and Euler angles within half a turn
    (:func:`axis_angle_compatible`, :func:`euler_compatible`).

    Parameters
    ----------
    values, reference : array_like, shape (..., 4) or (..., 3), broadcastable
        As `mode` stores rotations.
    mode : str
        One of :data:`ROTATION_MODES`.

    Returns
    -------
    ndarray, the shape of `values`

    Examples
    --------
    A whole turn more about X is the same rotation, stored nearer the reference:

    >>> import numpy as np
    >>> (np.round(compatible([2 * np.pi + 0.1, 0.0, 0.0], 'XYZ', [0.0, 0.0, 0.0]), 4) + 0.0).tolist()
    [0.1, 0.0, 0.0]
    >>> (compatible([-1.0, 0.0, 0.0, 0.0], 'QUATERNION', [1.0, 0.0, 0.0, 0.0]) + 0.0).tolist()
    [1.0, 0.0, 0.0, 0.0]
    """
    check_mode(mode)
    if mode == "QUATERNION":
        return quaternion_compatible(values, reference)
    if mode == "AXIS_ANGLE":
        return axis_angle_compatible(values, reference)
    return euler_compatible(values, mode, reference)
