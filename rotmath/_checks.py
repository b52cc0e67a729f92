"""Input validation shared by the rotation maths.

Every public function of :mod:`rotmath` turns its inputs into float64 arrays here, so that a wrong
shape, an unknown mode or a non-finite value is refused with a message that names the problem before
any arithmetic runs. Nothing here warns or prints.
"""

import numpy as np

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
ROTATION_MODES = ("QUATERNION",) + EULER_ORDERS + ("AXIS_ANGLE",)

# Below this norm a quaternion or an axis has no direction worth trusting.
_ZERO_NORM = 1e-12


def check_order(order):
    """Return `order` if it is one of Blender's six Euler orders, else raise ValueError."""
    if order not in EULER_ORDERS:
        raise ValueError(
            f"unknown Euler order {order!r}; expected one of {', '.join(EULER_ORDERS)}")
    return order


def check_mode(mode):
    """Return `mode` if it is one of Blender's rotation modes, else raise ValueError."""
    if mode not in ROTATION_MODES:
        raise ValueError(
            f"unknown rotation mode {mode!r}; expected one of {', '.join(ROTATION_MODES)}")
    return mode


def _first_bad_index(mask):
    """Index (as a tuple for nd batches, an int for 1-d) of the first True in `mask`."""
    flat = int(np.flatnonzero(mask)[0])
    index = np.unravel_index(flat, mask.shape)
    return index[0] if len(index) == 1 else tuple(int(i) for i in index)


def as_array(values, last_shape, what):
    """`values` as a float64 array whose trailing dimensions are `last_shape`, all finite.

    Parameters
    ----------
    values : array_like
    last_shape : tuple of int
        Required trailing shape, e.g. ``(4,)`` for quaternions or ``(3, 3)`` for matrices.
    what : str
        Plural noun used in error messages ("quaternions").
    """
    array = np.asarray(values, dtype=np.float64)
    n = len(last_shape)
    if array.ndim < n or array.shape[array.ndim - n:] != tuple(last_shape):
        expected = ", ".join(["..."] + [str(d) for d in last_shape])
        raise ValueError(f"{what} must have shape ({expected}), got shape {array.shape}")
    finite = np.isfinite(array)
    if not finite.all():
        sample_ok = finite.reshape(array.shape[:array.ndim - n] + (-1,)).all(axis=-1)
        if sample_ok.ndim == 0:
            raise ValueError(f"{what} contain NaN or infinity")
        raise ValueError(f"{what} contain NaN or infinity at index {_first_bad_index(~sample_ok)}")
    return array


def as_unit_quaternions(q):
    """Quaternions (w, x, y, z) of shape (..., 4), validated and normalized to unit length.

    A non-unit quaternion stands for the same rotation as its normalized self, which is also how
    Blender evaluates quaternion curves. A zero quaternion has no rotation and is refused.
    """
    q = as_array(q, (4,), "quaternions")
    with np.errstate(over="ignore"):
        norm = np.linalg.norm(q, axis=-1)
    if not np.isfinite(norm).all():  # components beyond 1e154 overflow their squares: scale first
        q = q / np.abs(q).max(axis=-1, keepdims=True)
        norm = np.linalg.norm(q, axis=-1)
    _refuse_zero(norm, "zero quaternion", "cannot be normalized")
    return q / norm[..., None]


def as_unit_vectors(v, what):
    """Vectors of shape (..., 3), validated and normalized; a zero vector is refused."""
    norm = np.linalg.norm(v, axis=-1)
    _refuse_zero(norm, what, "has no direction")
    return v / norm[..., None]


def _refuse_zero(norm, what, why):
    zero = norm < _ZERO_NORM
    if zero.any():
        if zero.ndim == 0:
            raise ValueError(f"{what} {why}")
        raise ValueError(f"{what} at index {_first_bad_index(zero)} {why}")
