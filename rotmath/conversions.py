"""Conversions between Blender's rotation modes and 3x3 rotation matrices.

Conventions (those of Blender, see DEVELOPERS.md):

- Quaternions are (w, x, y, z).
- Euler angles are radians in the x, y, z slots whatever the order. Order 'XYZ' applies X first about
  fixed axes, R = Rz @ Ry @ Rx, which is scipy's extrinsic 'xyz' with the angles in sequence order.
- Axis-angle is (angle, x, y, z), angle in radians.

All functions take any leading batch shape and return float64 arrays. Quaternion results are unit
length; Euler results from :func:`quaternion_to_euler` lie on the principal branch (middle angle in
[-pi/2, pi/2], the other two in [-pi, pi]).
"""

import numpy as np

from ._blocks import CACHE_BLOCK_ROWS
from ._checks import (
    _ZERO_NORM, EULER_ORDERS, ROTATION_MODES, _first_bad_index, as_array, as_unit_quaternions,
    as_unit_vectors, check_mode, check_order,
)

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}

# A rotation matrix whose columns are further than this from orthonormal is refused: mathutils gives
# float32 matrices (errors near 1e-7), while a scaled or sheared matrix is off by far more.
_ORTHONORMAL_TOLERANCE = 1e-5

# The half-angle factor below which an Euler decomposition is exactly at gimbal lock. The first and
# last angles are then only known through their sum or difference, and the last one is set to zero as
# Blender and scipy do. Far below float64 noise of any non-locked input, so the rotation error of that
# choice stays below 1e-12.
_LOCK_FACTOR = 1e-12


def euler_axes(order):
    """Axis indices of `order` in the order they are applied, and the order's parity.

    Returns
    -------
    (i, j, k) : tuple of int
        Slots of the first, middle and last axis (0 = X, 1 = Y, 2 = Z). ``j`` is the axis that locks.
    parity : int
        +1 when (i, j, k) is an even permutation of (0, 1, 2) (XYZ, YZX, ZXY), -1 otherwise.

    Examples
    --------
    XYZ applies X, then Y, then Z (indices 0, 1, 2), an even order:

    >>> import numpy as np
    >>> euler_axes('XYZ')
    ((0, 1, 2), 1)
    >>> euler_axes('ZYX')
    ((2, 1, 0), -1)
    """
    check_order(order)
    i, j, k = (_AXIS_INDEX[axis] for axis in order)
    parity = 1 if (j - i) % 3 == 1 else -1
    return (i, j, k), parity


def _wrap_angle(angle):
    """Angles moved by whole turns into [-pi, pi]."""
    return angle - 2.0 * np.pi * np.round(angle / (2.0 * np.pi))


# --- quaternions and matrices ----------------------------------------------------------------------

def quaternion_multiply(p, q):
    """Hamilton product p * q (apply q first, then p).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions (w, x, y, z); they are not normalized.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    Two quarter turns about Z make a half turn:

    >>> import numpy as np
    >>> quarter = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    >>> (np.round(quaternion_multiply(quarter, quarter), 4) + 0.0).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    p = as_array(p, (4,), "quaternions")
    q = as_array(q, (4,), "quaternions")
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ], axis=-1)


def quaternion_to_matrix(q):
    """Rotation matrices of quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), normalized here (a zero quaternion is refused).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Matrices that rotate column vectors: ``v' = R @ v``.

    Examples
    --------
    A half turn about X flips Y and Z:

    >>> import numpy as np
    >>> (np.round(quaternion_to_matrix([0.0, 1.0, 0.0, 0.0]), 4) + 0.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    """
    q = as_unit_quaternions(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    matrix = np.empty(q.shape[:-1] + (3, 3))
    matrix[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    matrix[..., 0, 1] = 2.0 * (xy - wz)
    matrix[..., 0, 2] = 2.0 * (xz + wy)
    matrix[..., 1, 0] = 2.0 * (xy + wz)
    matrix[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    matrix[..., 1, 2] = 2.0 * (yz - wx)
    matrix[..., 2, 0] = 2.0 * (xz - wy)
    matrix[..., 2, 1] = 2.0 * (yz + wx)
    matrix[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return matrix


def as_rotation_matrices(m):
    """Matrices of shape (..., 3, 3), validated to be rotations (orthonormal, determinant +1).

    Examples
    --------
    A rotation passes; a mirror does not:

    >>> import numpy as np
    >>> as_rotation_matrices(np.eye(3)).shape
    (3, 3)
    >>> try:
    ...     as_rotation_matrices(np.diag([1.0, 1.0, -1.0]))
    ... except ValueError:
    ...     print('refused')
    refused
    """
    m = as_array(m, (3, 3), "rotation matrices")
    gram_error = np.abs(np.swapaxes(m, -1, -2) @ m - np.eye(3)).max(axis=(-2, -1))
    bad = (gram_error > _ORTHONORMAL_TOLERANCE) | (np.linalg.det(m) <= 0.0)
    if bad.any():
        where = "" if bad.ndim == 0 else f" at index {_first_bad_index(bad)}"
        raise ValueError(f"not a rotation matrix{where}: it must be orthonormal with determinant +1 "
                         "(remove scale and shear first)")
    return m


def matrix_to_quaternion(m):
    """Unit quaternions (w >= 0) of rotation matrices.

    Shepperd's method: each sample is computed from the largest of the trace and the diagonal, so
    that no division by a small number happens anywhere.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormal within 1e-5, determinant +1).

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    The same half turn back (w >= 0):

    >>> import numpy as np
    >>> half_turn_about_x = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    >>> (np.round(matrix_to_quaternion(half_turn_about_x), 4) + 0.0).tolist()
    [0.0, 1.0, 0.0, 0.0]
    """
    m = as_rotation_matrices(m)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    # Four candidate quaternions (each scaled by 4 times one of its components); rows are w, x, y, z.
    candidates = np.stack([
        np.stack([1.0 + trace, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                  m[..., 1, 0] - m[..., 0, 1]], axis=-1),
        np.stack([m[..., 2, 1] - m[..., 1, 2], 1.0 + m00 - m11 - m22, m[..., 0, 1] + m[..., 1, 0],
                  m[..., 0, 2] + m[..., 2, 0]], axis=-1),
        np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0], 1.0 - m00 + m11 - m22,
                  m[..., 1, 2] + m[..., 2, 1]], axis=-1),
        np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1],
                  1.0 - m00 - m11 + m22], axis=-1),
    ], axis=-2)
    best = np.argmax(np.stack([trace, m00, m11, m22], axis=-1), axis=-1)
    q = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


# --- Euler angles ----------------------------------------------------------------------------------

def euler_to_quaternion(euler, order):
    """Unit quaternions of Euler angles in one of Blender's orders.

    Parameters
    ----------
    euler : array_like, shape (..., 3)
        Angles in radians in the x, y, z slots.
    order : str
        'XYZ', 'XZY', 'YXZ', 'YZX', 'ZXY' or 'ZYX'; 'XYZ' means R = Rz @ Ry @ Rx.

    Returns
    -------
    ndarray, shape (..., 4)
        (w, x, y, z); w may be negative (as with mathutils' ``Euler.to_quaternion``).

    Examples
    --------
    A quarter turn about X:

    >>> import numpy as np
    >>> (np.round(euler_to_quaternion([np.pi / 2, 0.0, 0.0], 'XYZ'), 4) + 0.0).tolist()
    [0.7071, 0.7071, 0.0, 0.0]
    """
    euler = np.asarray(euler, dtype=np.float64)
    # One sum is finite when every angle is (a sum of huge finite angles may overflow: then the full
    # check runs, and passes); as_array, with its messages, runs only when this quick check fails.
    with np.errstate(over="ignore"):
        quick_sum = euler.sum() if euler.ndim and euler.shape[-1] == 3 else np.nan
    if not np.isfinite(quick_sum):
        euler = as_array(euler, (3,), "Euler angles")
    rows = euler.reshape(-1, 3)
    q = np.empty((rows.shape[0], 4))
    _euler_rows_to_quaternion(rows, euler_axes(order), q.T)
    return q.reshape(euler.shape[:-1] + (4,))


# Rows per block of _euler_rows_to_quaternion: its fifteen working rows of this length stay in a
# core's cache, and the per-block overhead is spread over enough rows.
_EULER_BLOCK_ROWS = CACHE_BLOCK_ROWS
# Working rows of a block of _euler_rows_to_quaternion.
_EULER_SCRATCH_ROWS = 15


def _euler_rows_to_quaternion(euler, order_axes, out, scratch=None):
    """Quaternions of finite angles `euler`, shape (n, 3), written into `out`, shape (4, n), any strides.

    Worked out a block of rows at a time, component first: each block's angles are copied into
    contiguous rows of x, y and z, so that every operation below runs on contiguous rows that stay
    in cache, in buffers reused from block to block. `scratch` may lend those buffers: a contiguous
    float64 array of at least ``_EULER_SCRATCH_ROWS * min(n, _EULER_BLOCK_ROWS)`` elements.
    """
    (i, j, k), parity = order_axes
    count = euler.shape[0]
    size = min(count, _EULER_BLOCK_ROWS)
    if scratch is None:
        scratch = np.empty(_EULER_SCRATCH_ROWS * size)
    else:
        scratch = scratch.reshape(-1)
    plus, minus = (np.add, np.subtract) if parity > 0 else (np.subtract, np.add)
    for start in range(0, count, _EULER_BLOCK_ROWS):
        stop = min(start + _EULER_BLOCK_ROWS, count)
        n = stop - start
        rows = scratch[:_EULER_SCRATCH_ROWS * n].reshape(_EULER_SCRATCH_ROWS, n)
        half, cos_h, sin_h = rows[0:3], rows[3:6], rows[6:9]
        cc_cb, sc_sb, cc_sb, sc_cb, first, second = rows[9:15]
        np.multiply(euler[start:stop].T, 0.5, out=half)
        np.cos(half, out=cos_h)
        np.sin(half, out=sin_h)
        ca, sa = cos_h[i], sin_h[i]
        cb, sb = cos_h[j], sin_h[j]
        cc, sc = cos_h[k], sin_h[k]
        # q = q_k(c) * q_j(b) * q_i(a), multiplied out once; `parity` carries the cross products. Each
        # triple product is (first two) * third, so the four pairs below are shared bit for bit.
        np.multiply(cc, cb, out=cc_cb)
        np.multiply(sc, sb, out=sc_sb)
        np.multiply(cc, sb, out=cc_sb)
        np.multiply(sc, cb, out=sc_cb)
        plus(np.multiply(cc_cb, ca, out=first), np.multiply(sc_sb, sa, out=second), out=out[0, start:stop])
        minus(np.multiply(cc_cb, sa, out=first), np.multiply(sc_sb, ca, out=second),
              out=out[1 + i, start:stop])
        plus(np.multiply(cc_sb, ca, out=first), np.multiply(sc_cb, sa, out=second),
             out=out[1 + j, start:stop])
        minus(np.multiply(sc_cb, ca, out=first), np.multiply(cc_sb, sa, out=second),
              out=out[1 + k, start:stop])


def quaternion_to_euler(q, order):
    """Euler angles of quaternions, on the principal branch.

    Computed from sums and differences of the quaternion's components (the method of Bernardes and
    Viollet, 2022, which scipy uses too), so the first and last angle stay accurate right up to gimbal
    lock. At exact lock only their sum or difference is defined and the last applied angle is set to
    zero, as Blender and scipy do.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z); normalized here, the sign does not matter.
    order : str
        One of Blender's six Euler orders.

    Returns
    -------
    ndarray, shape (..., 3)
        Radians in the x, y, z slots; the middle angle in [-pi/2, pi/2], the others in [-pi, pi].

    Examples
    --------
    A turn of 45 degrees about Y, then the same turn about X first (XYZ applies X first):

    >>> import numpy as np
    >>> q = [np.cos(np.pi / 8), 0.0, np.sin(np.pi / 8), 0.0]
    >>> (np.round(np.degrees(quaternion_to_euler(q, 'XYZ')), 4) + 0.0).tolist()
    [0.0, 45.0, 0.0]
    >>> p = quaternion_multiply(q, [np.cos(np.pi / 8), np.sin(np.pi / 8), 0.0, 0.0])
    >>> (np.round(np.degrees(quaternion_to_euler(p, 'XYZ')), 4) + 0.0).tolist()
    [45.0, 45.0, 0.0]
    """
    q = as_array(q, (4,), "quaternions")
    (i, j, k), parity = euler_axes(order)
    w, qi, qj, qk = q[..., 0], q[..., 1 + i], q[..., 1 + j], parity * q[..., 1 + k]
    # With sigma = (a + c) / 2 and delta = (c - a) / 2 (a, c: first and last angle, b: middle):
    #   w - qj = (cos b/2 - sin b/2) cos sigma,   qi + qk = (cos b/2 - sin b/2) sin sigma
    #   w + qj = (cos b/2 + sin b/2) cos delta,   qk - qi = (cos b/2 + sin b/2) sin delta
    # (times |q|). Every angle is an arctan2 of two terms scaled alike, so q needs no normalizing.
    sum_cos, sum_sin = w - qj, qi + qk
    diff_cos, diff_sin = w + qj, qk - qi
    with np.errstate(over="ignore"):
        sum_squared = sum_cos * sum_cos + sum_sin * sum_sin
        diff_squared = diff_cos * diff_cos + diff_sin * diff_sin
        norm_squared = 0.5 * (sum_squared + diff_squared)
    if not (norm_squared >= _ZERO_NORM ** 2).all() or not np.isfinite(norm_squared).all():
        # zero quaternions are refused with their index; huge ones overflowed the squares above
        return quaternion_to_euler(as_unit_quaternions(q), order)
    middle = 2.0 * np.arctan2(np.sqrt(diff_squared), np.sqrt(sum_squared)) - 0.5 * np.pi
    half_sum = np.arctan2(sum_sin, sum_cos)
    half_diff = np.arctan2(diff_sin, diff_cos)
    first = half_sum - half_diff
    last = half_sum + half_diff
    # Exact lock: keep the defined combination in the first angle and zero the last one.
    lock_squared = _LOCK_FACTOR ** 2 * norm_squared
    locked_positive = sum_squared < lock_squared   # middle = +90 degrees: only c - a is known
    locked_negative = diff_squared < lock_squared  # middle = -90 degrees: only c + a is known
    if locked_positive.any() or locked_negative.any():
        first = np.where(locked_positive, -2.0 * half_diff, np.where(locked_negative, 2.0 * half_sum, first))
        last = np.where(locked_positive | locked_negative, 0.0, last)
    euler = np.empty(q.shape[:-1] + (3,))
    euler[..., i] = _wrap_angle(first)
    euler[..., j] = middle
    euler[..., k] = _wrap_angle(parity * last)
    return euler


def euler_small_turn(middle_sine, change, order):
    """The angle between Euler angles e and ``e + change`` to first order, with what it leaves out.

    The rotation of e + d is that of e turned by the rotation vector J d (J the matrix that turns
    Euler rates into angular velocity); its length depends on e's middle angle alone. With (i, j,
    k) the axes `order` applies first, second and last, and p its parity:
    ``|J d|^2 = di^2 + dj^2 + dk^2 - 2 p sin(ej) di dk``. Near gimbal lock (sin(ej) = +-1) the
    first and last axes cancel. The exact angle differs from it by at most half the sum of the
    changes' products two by two, plus terms of third order (the product of the three turns,
    Baker-Campbell-Hausdorff): `bound` is that sum itself.

    Parameters
    ----------
    middle_sine : array_like, shape (N,)
        sin of e's middle angle (slot j).
    change : array_like, shape (N, 3)
        d, radians in the x, y, z slots.
    order : str

    Returns
    -------
    angle, bound : ndarray, shape (N,)
        Radians.

    Examples
    --------
    At rest, a change about one axis is that turn:

    >>> import numpy as np
    >>> angle, bound = euler_small_turn(np.zeros(1), np.array([[0.0, 0.0, 0.01]]), 'XYZ')
    >>> (np.round(angle, 6) + 0.0).tolist(), (bound + 0.0).tolist()
    ([0.01], [0.0])
    """
    (i, j, k), parity = euler_axes(order)
    change = np.asarray(change, dtype=np.float64)
    di, dj, dk = change[:, i], change[:, j], change[:, k]
    squared = di * di + dj * dj + dk * dk - (2.0 * parity) * np.asarray(middle_sine) * di * dk
    angle = np.sqrt(np.maximum(squared, 0.0))
    ai, aj, ak = np.abs(di), np.abs(dj), np.abs(dk)
    return angle, ai * aj + ai * ak + aj * ak


def euler_to_matrix(euler, order):
    """Rotation matrices of Euler angles, shape (..., 3) -> (..., 3, 3); see :func:`euler_to_quaternion`.

    Examples
    --------
    A quarter turn about X takes Y to Z:

    >>> import numpy as np
    >>> (np.round(euler_to_matrix([np.pi / 2, 0.0, 0.0], 'XYZ'), 4) + 0.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    """
    return quaternion_to_matrix(euler_to_quaternion(euler, order))


def matrix_to_euler(m, order):
    """Principal-branch Euler angles of rotation matrices, shape (..., 3, 3) -> (..., 3).

    Examples
    --------
    The matrix of a quarter turn about X, back to degrees:

    >>> import numpy as np
    >>> quarter_turn_about_x = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> (np.round(np.degrees(matrix_to_euler(quarter_turn_about_x, 'XYZ')), 4) + 0.0).tolist()
    [90.0, 0.0, 0.0]
    """
    return quaternion_to_euler(matrix_to_quaternion(m), order)


def euler_other_branch(euler, order):
    """The second Euler triple of the same rotation in the same order.

    (a, b, c) and (a + pi, pi - b, c + pi), for first, middle and last angle, are one rotation for every
    order. All three angles of the result are wrapped into [-pi, pi].

    Parameters
    ----------
    euler : array_like, shape (..., 3)
    order : str

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    (0, 0, 0) and (180, 180, 180) degrees are one rotation in XYZ:

    >>> import numpy as np
    >>> (np.round(np.degrees(euler_other_branch([0.0, 0.0, 0.0], 'XYZ')), 4) + 0.0).tolist()
    [180.0, 180.0, 180.0]
    """
    euler = as_array(euler, (3,), "Euler angles")
    (i, j, k), _ = euler_axes(order)
    other = np.empty_like(euler)
    other[..., i] = _wrap_angle(euler[..., i] + np.pi)
    other[..., j] = _wrap_angle(np.pi - euler[..., j])
    other[..., k] = _wrap_angle(euler[..., k] + np.pi)
    return other


# --- axis-angle ------------------------------------------------------------------------------------

def axis_angle_to_quaternion(axis_angle):
    """Unit quaternions of axis-angle rotations.

    Parameters
    ----------
    axis_angle : array_like, shape (..., 4)
        (angle, x, y, z), angle in radians; the axis is normalized here, a zero axis is refused.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    A half turn about Z:

    >>> import numpy as np
    >>> (np.round(axis_angle_to_quaternion([np.pi, 0.0, 0.0, 1.0]), 4) + 0.0).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    axis_angle = as_array(axis_angle, (4,), "axis-angle rotations")
    axis = as_unit_vectors(axis_angle[..., 1:], "zero rotation axis")
    half = 0.5 * axis_angle[..., 0]
    return np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis], axis=-1)


def quaternion_to_axis_angle(q):
    """Axis-angle rotations of quaternions, keeping the quaternion's hemisphere.

    The angle is ``2 * atan2(|v|, w)`` in [0, 2 pi], so q and -q give angles that add up to a whole turn
    about opposite axes (one rotation). Where the angle is zero the axis is +Y, Blender's default.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), normalized here.

    Returns
    -------
    ndarray, shape (..., 4)
        (angle, x, y, z) with a unit axis.

    Examples
    --------
    A quarter turn about Y, as (angle, x, y, z):

    >>> import numpy as np
    >>> q = [np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]
    >>> (np.round(quaternion_to_axis_angle(q), 4) + 0.0).tolist()
    [1.5708, 0.0, 1.0, 0.0]
    """
    q = as_unit_quaternions(q)
    vector = q[..., 1:]
    sin_half = np.linalg.norm(vector, axis=-1)
    angle = 2.0 * np.arctan2(sin_half, q[..., 0])
    has_axis = sin_half > 0.0
    axis = np.where(has_axis[..., None], vector / np.where(has_axis, sin_half, 1.0)[..., None],
                    np.array([0.0, 1.0, 0.0]))
    return np.concatenate([angle[..., None], axis], axis=-1)


# --- any mode --------------------------------------------------------------------------------------

def rotation_size(mode):
    """Number of values of one rotation in `mode`: 4 for QUATERNION and AXIS_ANGLE, 3 for Euler.

    Examples
    --------

    >>> import numpy as np
    >>> rotation_size('QUATERNION'), rotation_size('XYZ')
    (4, 3)
    """
    return 3 if check_mode(mode) in EULER_ORDERS else 4


def to_quaternion(values, mode):
    """Unit quaternions (w, x, y, z) of rotations stored in any of Blender's modes.

    Parameters
    ----------
    values : array_like, shape (..., 4) or (..., 3)
        Quaternions, axis-angle (angle, x, y, z) or Euler angles, as `mode` says.
    mode : str
        One of :data:`ROTATION_MODES`.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    A quarter turn about Z, from Euler angles and from axis-angle:

    >>> import numpy as np
    >>> (np.round(to_quaternion([0.0, 0.0, np.pi / 2], 'XYZ'), 4) + 0.0).tolist()
    [0.7071, 0.0, 0.0, 0.7071]
    >>> (np.round(to_quaternion([np.pi / 2, 0.0, 0.0, 1.0], 'AXIS_ANGLE'), 4) + 0.0).tolist()
    [0.7071, 0.0, 0.0, 0.7071]
    """
    return _per_mode(mode, values, as_unit_quaternions, axis_angle_to_quaternion, euler_to_quaternion)


def from_quaternion(q, mode):
    """Rotations in `mode` from quaternions (Euler on the principal branch, axis-angle as quaternion_to_axis_angle).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), normalized here.
    mode : str
        One of Blender's rotation modes (``ROTATION_MODES``).

    Returns
    -------
    ndarray, shape (..., 4) or (..., 3)

    Examples
    --------
    The same quarter turn about Z as XYZ Euler angles (radians) and as axis-angle:

    >>> import numpy as np
    >>> q = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    >>> (np.round(np.degrees(from_quaternion(q, 'XYZ')), 4) + 0.0).tolist()
    [0.0, 0.0, 90.0]
    >>> (np.round(from_quaternion(q, 'AXIS_ANGLE'), 4) + 0.0).tolist()
    [1.5708, 0.0, 0.0, 1.0]
    """
    return _per_mode(mode, q, as_unit_quaternions, quaternion_to_axis_angle, quaternion_to_euler)


def _per_mode(mode, values, quaternion, axis_angle, euler):
    """`values` through the function of `mode`: quaternion(values), axis_angle(values) or euler(values, mode)."""
    check_mode(mode)
    if mode == "QUATERNION":
        return quaternion(values)
    if mode == "AXIS_ANGLE":
        return axis_angle(values)
    return euler(values, mode)


def to_matrix(values, mode):
    """Rotation matrices (..., 3, 3) of rotations stored in `mode`.

    Examples
    --------
    A quarter turn about Z takes X to Y:

    >>> import numpy as np
    >>> (np.round(to_matrix([0.0, 0.0, np.pi / 2], 'XYZ'), 4) + 0.0).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return quaternion_to_matrix(to_quaternion(values, mode))


def from_matrix(m, mode):
    """Rotations in `mode` from rotation matrices (..., 3, 3).

    Examples
    --------
    The matrix of a quarter turn about Z, back to Euler angles in degrees:

    >>> import numpy as np
    >>> m = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    >>> (np.round(np.degrees(from_matrix(m, 'XYZ')), 4) + 0.0).tolist()
    [0.0, 0.0, 90.0]
    """
    return from_quaternion(matrix_to_quaternion(m), mode)


def convert(values, from_mode, to_mode):
    """Rotations stored in `from_mode` expressed in `to_mode`, sample by sample.

    This keeps every rotation; for a track that must stay continuous in time, pass the result through
    :func:`rotmath.euler_continuous`, :func:`rotmath.quaternion_continuous` or
    :func:`rotmath.axis_angle_continuous`.

    Examples
    --------
    Euler angles in XYZ to the same rotation in ZYX (degrees):

    >>> import numpy as np
    >>> zyx = convert(np.radians([90.0, 0.0, 90.0]), 'XYZ', 'ZYX')
    >>> (np.round(np.degrees(zyx), 4) + 0.0).tolist()
    [0.0, 90.0, 90.0]
    """
    return from_quaternion(to_quaternion(values, from_mode), to_mode)


__all__ = [
    "EULER_ORDERS", "ROTATION_MODES", "euler_axes", "quaternion_multiply", "quaternion_to_matrix",
    "matrix_to_quaternion", "as_rotation_matrices", "euler_to_quaternion", "quaternion_to_euler",
    "euler_to_matrix", "matrix_to_euler", "euler_other_branch", "axis_angle_to_quaternion",
    "quaternion_to_axis_angle", "rotation_size", "to_quaternion", "from_quaternion", "to_matrix",
    "from_matrix", "convert",
]
