"""Interpolation between rotations: SLERP and NLERP, the short way round."""

import numpy as np

from ._checks import as_array, as_unit_quaternions


def _shortest_pair(q0, q1):
    q0 = as_unit_quaternions(q0)
    q1 = as_unit_quaternions(q1)
    q0, q1 = np.broadcast_arrays(q0, q1)
    q1 = np.where(((q0 * q1).sum(axis=-1) < 0.0)[..., None], -q1, q1)
    return q0, q1


def _fractions(t, shape):
    t = as_array(t, (), "interpolation fractions")
    return np.broadcast_to(t, shape)[..., None]


def slerp(q0, q1, t):
    """Spherical linear interpolation: constant angular speed along the shortest great arc.

    Stable for every angle: the weights sin((1 - t) w) / sin(w) and sin(t w) / sin(w) are written with
    sinc, which has no division by a small number near w = 0, and w (half the rotation angle between
    the ends) is at most 90 degrees once q1 is in q0's hemisphere, so nothing is singular near 180
    degrees either.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        End quaternions (w, x, y, z), normalized here; q1 is negated where needed to take the short way.
    t : array_like, shape (...)
        Fractions, broadcast against the quaternions' batch shape; 0 gives q0, 1 gives q1 (or -q1).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions in q0's hemisphere.
    """
    q0, q1 = _shortest_pair(q0, q1)
    shape = np.broadcast_shapes(q0.shape[:-1], np.shape(t))
    q0 = np.broadcast_to(q0, shape + (4,))
    q1 = np.broadcast_to(q1, shape + (4,))
    t = _fractions(t, shape)
    # Half-angle between the ends, accurate near 0 and near 90 degrees alike.
    half_angle = 2.0 * np.arctan2(np.linalg.norm(q0 - q1, axis=-1), np.linalg.norm(q0 + q1, axis=-1))
    half_angle = half_angle[..., None]
    # sin(s * w) / sin(w) == s * sinc(s * w) / sinc(w), with numpy's sinc(x) = sin(pi x) / (pi x).
    denominator = np.sinc(half_angle / np.pi)
    weight0 = (1.0 - t) * np.sinc((1.0 - t) * half_angle / np.pi) / denominator
    weight1 = t * np.sinc(t * half_angle / np.pi) / denominator
    result = weight0 * q0 + weight1 * q1
    return result / np.linalg.norm(result, axis=-1, keepdims=True)


def nlerp(q0, q1, t):
    """Normalized linear interpolation along the short way round.

    What Blender does between two quaternion keys in one hemisphere, and what many engines use: cheaper
    than SLERP, same path, but not constant speed. Once q1 is in q0's hemisphere the blend never
    passes through zero, so every fraction has a result.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        End quaternions (w, x, y, z), normalized here.
    t : array_like, shape (...)

    Returns
    -------
    ndarray, shape (..., 4)
    """
    q0, q1 = _shortest_pair(q0, q1)
    shape = np.broadcast_shapes(q0.shape[:-1], np.shape(t))
    t = _fractions(t, shape)
    blend = (1.0 - t) * q0 + t * q1
    return as_unit_quaternions(blend)


__all__ = ["slerp", "nlerp"]
