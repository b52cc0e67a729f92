"""Euler tracks for the tests of the maths and of the library functions (numpy only)."""

import numpy as np

from rotation_doctor import rotmath

TURN = 2 * np.pi


def continuous_other_branch(euler, order):
    """The other branch of a continuous segment (N, 3), itself continuous (no wraps inside the segment)."""
    other = rotmath.euler_other_branch(euler, order)
    steps = np.diff(other, axis=0)
    steps -= TURN * np.round(steps / TURN)
    return np.concatenate([other[:1], other[0] + np.cumsum(steps, axis=0)])
