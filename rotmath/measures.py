"""Measures of rotations: the angle between two of them, and how close an Euler order is to lock."""

import numpy as np

from ._blocks import CACHE_BLOCK_ROWS
from ._checks import as_array, as_unit_quaternions
from .conversions import euler_axes, quaternion_to_euler


def angle_between(q_a, q_b):
    """Geodesic angle between rotations, in degrees: how far one must turn to get to the other.

    ``2 * atan2(|a - b|, |a + b|)`` with b in a's hemisphere, accurate near 0 and near 180 degrees
    (an arccos of the dot product loses half the digits near 0).

    Parameters
    ----------
    q_a, q_b : array_like, shape (..., 4)
        Quaternions (w, x, y, z), normalized here; broadcast against each other.

    Returns
    -------
    ndarray, shape (...)
        Degrees in [0, 180].

    Examples
    --------
    A quaternion and its negation are one rotation; a quarter turn is 90 degrees away:

    >>> import numpy as np
    >>> identity = [1.0, 0.0, 0.0, 0.0]
    >>> others = [[-1.0, 0.0, 0.0, 0.0], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]]
    >>> (np.round(angle_between(identity, others), 4) + 0.0).tolist()
    [0.0, 90.0]
    """
    q_a = as_unit_quaternions(q_a)
    q_b = as_unit_quaternions(q_b)
    q_b = np.where(((q_a * q_b).sum(axis=-1) < 0.0)[..., None], -q_b, q_b)
    half = np.arctan2(np.linalg.norm(q_a - q_b, axis=-1), np.linalg.norm(q_a + q_b, axis=-1))
    return np.degrees(4.0 * half)


def unit_angle_between(q_a, q_b):
    """:func:`angle_between` of unit quaternions already known finite and of unit length (this
    package's own results, Blender's normalized evaluation): not validated again.

    The same formula, component by component, on blocks of samples that stay in the processor's
    cache: several times faster on large batches than the validated function.

    Parameters
    ----------
    q_a, q_b : array_like, shape (..., 4)
        Broadcast against each other.

    Returns
    -------
    ndarray, shape (...)
        Degrees in [0, 180], the values angle_between gives.

    Examples
    --------
    Unit quaternions a quarter turn apart:

    >>> import numpy as np
    >>> q_a = np.array([[1.0, 0.0, 0.0, 0.0]])
    >>> q_b = np.array([[np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]])
    >>> (np.round(unit_angle_between(q_a, q_b), 4) + 0.0).tolist()
    [90.0]
    """
    q_a, q_b = np.broadcast_arrays(np.asarray(q_a, dtype=np.float64), np.asarray(q_b, dtype=np.float64))
    shape = q_a.shape[:-1]
    q_a, q_b = q_a.reshape(-1, 4), q_b.reshape(-1, 4)
    degrees = np.empty(q_a.shape[0])
    for start in range(0, q_a.shape[0], _ANGLE_BLOCK):
        block = slice(start, start + _ANGLE_BLOCK)
        degrees[block] = _unit_angle_deg(q_a[block], q_b[block])
    return degrees.reshape(shape)


# Quaternions per block of unit_angle_between: its temporaries (a few arrays of this many floats) stay
# in the processor's cache.
_ANGLE_BLOCK = CACHE_BLOCK_ROWS


def _unit_angle_deg(a, b):
    """4 atan2(|a - b|, |a + b|) in degrees, b negated where it is not in a's hemisphere; (M, 4) -> (M,).

    For unit quaternions |a - b|^2 + |a + b|^2 = 4: only the (small, exactly computed) distance apart
    is summed; the distance together, at least sqrt(2) once b is in a's hemisphere, follows from it.
    """
    a = [a[:, i] for i in range(4)]
    b = [b[:, i] for i in range(4)]
    dot = a[0] * b[0]
    for i in range(1, 4):
        dot += a[i] * b[i]
    sign = np.where(dot < 0.0, -1.0, 1.0)
    apart = None
    for i in range(4):
        difference = b[i] * sign
        np.subtract(a[i], difference, out=difference)
        difference *= difference
        if apart is None:
            apart = difference
        else:
            apart += difference
    together = np.subtract(4.0, apart, out=dot)
    np.maximum(together, 0.0, out=together)
    np.sqrt(together, out=together)
    np.sqrt(apart, out=apart)
    half = np.arctan2(apart, together, out=apart)
    half *= 4.0 * 180.0 / np.pi
    return half


def gimbal_margin(euler, order):
    """Degrees between the middle angle of Euler samples and gimbal lock (+-90 degrees).

    Works on any branch and any number of turns: it is the angle of |cos(middle)| as a sine, which is
    90 - |middle| for a middle angle in [-90, 90] degrees.

    Parameters
    ----------
    euler : array_like, shape (..., 3)
        Radians in the x, y, z slots.
    order : str
        One of Blender's six Euler orders; its middle axis is the one that locks.

    Returns
    -------
    ndarray, shape (...)
        Degrees in [0, 90]; 0 is exactly locked.

    Examples
    --------
    A middle (Y) angle of 80 degrees in XYZ is 10 degrees from lock:

    >>> import numpy as np
    >>> (np.round(gimbal_margin(np.radians([[0.0, 80.0, 30.0]]), 'XYZ'), 4) + 0.0).tolist()
    [10.0]
    """
    euler = as_array(euler, (3,), "Euler angles")
    (_, middle, _), _ = euler_axes(order)
    angle = euler[..., middle]
    return np.degrees(np.arctan2(np.abs(np.cos(angle)), np.abs(np.sin(angle))))


def gimbal_margin_of_quaternion(q, order):
    """Gimbal margin, in degrees, of rotations given as quaternions, were they expressed in `order`.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), normalized here; q and -q, one rotation,
        have one margin.
    order : str
        The Euler order whose middle axis locks.

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    A turn of 80 degrees about Y: 10 degrees from lock in XYZ, 90 in ZXY:

    >>> import numpy as np
    >>> q = [np.cos(np.radians(40.0)), 0.0, np.sin(np.radians(40.0)), 0.0]
    >>> (np.round(gimbal_margin_of_quaternion(q, 'XYZ'), 4) + 0.0).tolist()
    10.0
    >>> (np.round(gimbal_margin_of_quaternion(q, 'ZXY'), 4) + 0.0).tolist()
    90.0
    """
    return gimbal_margin(quaternion_to_euler(q, order), order)


__all__ = ["angle_between", "unit_angle_between", "gimbal_margin", "gimbal_margin_of_quaternion"]
