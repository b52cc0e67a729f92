"""Bad input is refused with a ValueError that names the problem, and nothing warns."""

import warnings

import numpy as np
import pytest

from rotation_doctor import rotmath


@pytest.fixture(autouse=True)
def no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def test_wrong_shape_names_expected_and_actual_shape():
    with pytest.raises(ValueError, match=r"quaternions must have shape \(\.\.\., 4\), got shape \(5, 3\)"):
        rotmath.quaternion_to_matrix(np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3, 3\)"):
        rotmath.matrix_to_quaternion(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="Euler angles must have shape"):
        rotmath.euler_to_quaternion([1.0, 2.0], "XYZ")


def test_unknown_mode_and_order_list_the_valid_ones():
    with pytest.raises(ValueError, match="unknown rotation mode 'EULER'.*QUATERNION, XYZ"):
        rotmath.to_quaternion([0, 0, 0], "EULER")
    with pytest.raises(ValueError, match="unknown Euler order 'xyz'"):
        rotmath.quaternion_to_euler([1, 0, 0, 0], "xyz")
    with pytest.raises(ValueError, match="unknown Euler order 'QUATERNION'"):
        rotmath.gimbal_margin([0, 0, 0], "QUATERNION")


def test_nan_and_infinity_are_located():
    q = np.tile([1.0, 0, 0, 0], (6, 1))
    q[4, 2] = np.nan
    with pytest.raises(ValueError, match="NaN or infinity at index 4"):
        rotmath.quaternion_to_euler(q, "XYZ")
    with pytest.raises(ValueError, match="NaN or infinity"):
        rotmath.euler_to_matrix([0, np.inf, 0], "XYZ")
    with pytest.raises(ValueError, match=r"at index \(1, 0\)"):
        rotmath.euler_continuous(np.array([[[0, 0, 0]], [[np.nan, 0, 0]]]), "XYZ")


def test_zero_quaternion_and_zero_axis_are_refused():
    with pytest.raises(ValueError, match="zero quaternion at index 1 cannot be normalized"):
        rotmath.quaternion_to_matrix([[1, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(ValueError, match="zero rotation axis has no direction"):
        rotmath.to_quaternion([0.5, 0, 0, 0], "AXIS_ANGLE")
    with pytest.raises(ValueError, match="zero quaternion"):
        rotmath.slerp([0, 0, 0, 0], [1, 0, 0, 0], 0.5)


def test_scaled_or_mirrored_matrices_are_not_rotations():
    with pytest.raises(ValueError, match="not a rotation matrix.*remove scale"):
        rotmath.matrix_to_quaternion(2.0 * np.eye(3))
    with pytest.raises(ValueError, match=r"not a rotation matrix at index 1:"):
        rotmath.matrix_to_euler(np.stack([np.eye(3), np.diag([1.0, 1.0, -1.0])]), "XYZ")


def test_tracks_need_a_time_axis():
    with pytest.raises(ValueError, match=r"track must have shape \(T, \.\.\., 3\)"):
        rotmath.euler_continuous([0.0, 0.0, 0.0], "XYZ")
    with pytest.raises(ValueError, match=r"track must have shape \(T, \.\.\., 4\)"):
        rotmath.quaternion_continuous([1.0, 0.0, 0.0, 0.0])


def test_inputs_are_not_modified():
    q = np.array([[2.0, 0, 0, 0], [0, 0, 0, -3.0]])
    before = q.copy()
    rotmath.quaternion_continuous(q)
    rotmath.quaternion_to_euler(q, "YZX")
    np.testing.assert_array_equal(q, before)


def test_huge_and_tiny_quaternions_are_still_rotations():
    q = np.array([[1e200, 0, 1e200, 0], [1e-11, 0, 1e-11, 0], [3.0, 0, 3.0, 0]])
    for order in ("XYZ", "ZXY"):
        euler = rotmath.quaternion_to_euler(q, order)
        np.testing.assert_allclose(euler, np.tile(euler[2], (3, 1)), atol=1e-12)
    np.testing.assert_allclose(rotmath.quaternion_to_matrix(q), np.tile(rotmath.quaternion_to_matrix(q[2]), (3, 1, 1)), atol=1e-15)
