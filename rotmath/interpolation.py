"""Interpolation between rotations: SLERP and NLERP, the short way round.

One implementation of each: :func:`slerp` and :func:`nlerp` of pairs of quaternions and the paths
through many keys (``splines.interpolate_keys``, SQUAD's quadrangles) share the arc set-up
(:func:`_arcs`), the point on an arc (:func:`_points_on_arcs`) and the normalized blend
(:func:`_blends`). They work component first, on (4, ...) arrays: numpy runs an operation that
broadcasts a per-sample weight against a last axis of 4 many times slower.
"""

import numpy as np

from ._checks import as_array, as_unit_quaternions
from .continuity import _sum_of_products

# Arcs that turn less than this (radians, between the quaternions) take linear weights.
_STILL_ARC = 1e-6


def _arcs(start, end, short_way=True):
    """The great arcs from unit quaternions `start` to `end`, both component first (4, ...).

    Returns `end` (negated into start's hemisphere where `short_way`), the angle theta between the
    quaternions (...) and the unit quaternion `across` (4, ...) orthogonal to the start in the plane of
    the arc, (end - cos(theta) start) / sin(theta): the point at fraction t is then
    cos(t theta) start + sin(t theta) across, of unit length without a division (it equals the usual
    sin((1 - t) theta) / sin(theta) start + sin(t theta) / sin(theta) end, to a few ulps). The angle is
    2 atan2(|start - end|, |start + end|), accurate near 0 and near 180 degrees alike. Where an arc
    hardly turns (theta <= _STILL_ARC) `across` is (end - start) / theta: the linear blend of its
    ends, off unit length by theta squared, below 1e-12.
    """
    if short_way:
        end = np.where(_sum_of_products(start, end) < 0.0, -end, end)
    difference, total = start - end, start + end
    theta = 2.0 * np.arctan2(np.sqrt(_sum_of_products(difference, difference)),
                             np.sqrt(_sum_of_products(total, total)))
    still = ~(theta > _STILL_ARC)
    with np.errstate(divide="ignore", invalid="ignore"):  # (the other branch's values are not taken)
        across = np.where(still, np.where(theta > 0.0, difference / -theta, 0.0),
                          (end - np.cos(theta) * start) / np.sin(theta))
    return end, theta, across


def _points_on_arcs(start, across, angle, gather, out):
    """``out[..., c] = cos(angle) gather(start[c]) + sin(angle) gather(across[c])`` for c = 0..3.

    `start` and `across` as from :func:`_arcs`; `angle` is t theta per sample (overwritten);
    ``gather(values)`` returns a new array of the samples' values of one component.
    """
    cosine, sine = np.cos(angle), np.sin(angle, out=angle)
    for component in range(4):
        part = gather(start[component])
        part *= cosine
        other = gather(across[component])
        other *= sine
        np.add(part, other, out=out[..., component])


def _blends(start, end, t, gather, out):
    """``out[..., c]``: the normalized blend (1 - t) start + t end, component by component.

    `start` and `end` are unit quaternions component first (4, ...), end in start's hemisphere;
    ``gather`` as for :func:`_points_on_arcs`. The squares of the norm are added in sequence, as
    np.linalg.norm adds a last axis of 4: the same numbers as ``as_unit_quaternions`` of the blend.
    """
    weight0 = np.subtract(1.0, t)
    parts = []
    for component in range(4):
        part = gather(start[component])
        part *= weight0
        other = gather(end[component])
        other *= t
        part += other
        parts.append(part)
    norm = np.sqrt(_sum_of_products(parts, parts))
    for component, part in enumerate(parts):
        np.divide(part, norm, out=out[..., component])


def _unit_pairs(q0, q1, t):
    """Normalized ends broadcast to one shape, component first (4, ...), the fractions (...), the shape."""
    q0 = as_unit_quaternions(q0)
    q1 = as_unit_quaternions(q1)
    q0, q1 = np.broadcast_arrays(q0, q1)
    shape = np.broadcast_shapes(q0.shape[:-1], np.shape(t))
    t = np.broadcast_to(as_array(t, (), "interpolation fractions"), shape)
    start = np.moveaxis(np.broadcast_to(q0, shape + (4,)), -1, 0)
    end = np.moveaxis(np.broadcast_to(q1, shape + (4,)), -1, 0)
    return start, end, t, shape


def _slerp_unit(start, end, t, shape, short_way):
    """SLERP of unit ends (4, ...) at fractions t (...), into a new array of shape + (4,)."""
    end, theta, across = _arcs(start, end, short_way)
    result = np.empty(shape + (4,))
    _points_on_arcs(start, across, np.multiply(theta, t, out=np.empty(shape)), np.array, result)
    return result


def _slerp_as_given(q0, q1, t):
    """SLERP from q0 to q1 as given, without negating q1 into q0's hemisphere; shapes as slerp's."""
    start, end, t, shape = _unit_pairs(q0, q1, t)
    return _slerp_unit(start, end, t, shape, short_way=False)


def slerp(q0, q1, t):
    """Spherical linear interpolation: constant angular speed along the shortest great arc.

    Stable for every angle: the point at fraction t is cos(t w) q0 + sin(t w) u, u the unit
    quaternion orthogonal to q0 towards q1 (w the angle between them, at most 90 degrees once q1 is in
    q0's hemisphere), so no weight divides by a small sin(w); ends less than 1e-6 radians apart blend
    linearly.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        End quaternions (w, x, y, z), normalized here; q1 is negated where needed to take the short way.
    t : array_like, shape (...)
        Fractions, broadcast against the quaternions' batch shape; 0 gives q0, 1 gives q1 (or -q1).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (to 1e-12) in q0's hemisphere.

    Examples
    --------
    A quarter of the way from no turn to a quarter turn about z is a turn of 22.5 degrees:

    >>> import numpy as np
    >>> half = np.radians(90.0) / 2
    >>> q = slerp([1, 0, 0, 0], [np.cos(half), 0, 0, np.sin(half)], 0.25)
    >>> print(np.round(q, 4))
    [0.9808 0.     0.     0.1951]
    """
    start, end, t, shape = _unit_pairs(q0, q1, t)
    return _slerp_unit(start, end, t, shape, short_way=True)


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

    Examples
    --------
    Half way between a turn and its negated twin is the turn itself (the short way round):

    >>> import numpy as np
    >>> half = np.radians(90.0) / 2
    >>> q = nlerp([np.cos(half), 0, 0, np.sin(half)], [-np.cos(half), 0, 0, -np.sin(half)], 0.5)
    >>> print(np.round(q, 4))
    [0.7071 0.     0.     0.7071]
    """
    start, end, t, shape = _unit_pairs(q0, q1, t)
    end = np.where(_sum_of_products(start, end) < 0.0, -end, end)
    result = np.empty(shape + (4,))
    _blends(start, end, t, np.array, result)
    return result


__all__ = ["slerp", "nlerp"]
