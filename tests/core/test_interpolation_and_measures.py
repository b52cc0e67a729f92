"""SLERP, NLERP, the geodesic angle and the gimbal margin."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation, Slerp

from oracle import EULER_ORDERS, random_rotations, rotation_from_mode, values_in_mode
from rotation_doctor import rotmath


def _about_z(degrees):
    half = np.radians(degrees) / 2
    return np.array([np.cos(half), 0.0, 0.0, np.sin(half)])


def test_slerp_ends_on_its_keys_and_matches_scipy_in_between():
    rotations = random_rotations(2, seed=21)
    q0, q1 = values_in_mode(rotations, "QUATERNION")
    t = np.linspace(0, 1, 101)
    ours = rotmath.slerp(q0, q1, t)
    theirs = Slerp([0, 1], rotations)(t)
    np.testing.assert_allclose(rotmath.quaternion_to_matrix(ours), theirs.as_matrix(), atol=1e-12)
    assert rotmath.angle_between(ours[0], q0) < 1e-9 and rotmath.angle_between(ours[-1], q1) < 1e-9


def test_slerp_turns_at_constant_angular_speed_the_short_way():
    path = rotmath.slerp(_about_z(0), -_about_z(170), np.linspace(0, 1, 18))  # sign flip on the end key
    steps = rotmath.angle_between(path[:-1], path[1:])
    np.testing.assert_allclose(steps, 10.0, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), t=st.floats(0, 1))
def test_slerp_double_angle_identity(seed, t):
    q0, q1 = values_in_mode(random_rotations(2, seed=seed), "QUATERNION")
    half_way = rotmath.slerp(q0, q1, 0.5)
    np.testing.assert_allclose(rotmath.angle_between(rotmath.slerp(q0, half_way, t), rotmath.slerp(q0, q1, t / 2)),
                               0.0, atol=1e-7)


@pytest.mark.parametrize("degrees", [0.0, 1e-10, 1e-6, 179.999999, 180.0])
def test_slerp_is_stable_near_zero_and_half_a_turn(degrees):
    path = rotmath.slerp(_about_z(0), _about_z(degrees), np.linspace(0, 1, 11))
    assert np.all(np.isfinite(path))
    np.testing.assert_allclose(np.linalg.norm(path, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(rotmath.angle_between(path[0], path[1:]), degrees * np.linspace(0.1, 1, 10),
                               atol=1e-6)


def test_nlerp_is_blenders_normalized_channel_blend():
    # identity to 170 degrees about Z at a quarter: Blender's per-channel interpolation gives 35.77 degrees
    quarter = rotmath.nlerp(_about_z(0), _about_z(170), 0.25)
    assert rotmath.angle_between(_about_z(0), quarter) == pytest.approx(35.77, abs=0.01)
    assert rotmath.angle_between(_about_z(0), rotmath.slerp(_about_z(0), _about_z(170), 0.25)) == pytest.approx(42.5)
    flipped = rotmath.nlerp(_about_z(0), -_about_z(170), 0.25)
    np.testing.assert_allclose(flipped, quarter, atol=1e-15)


def test_angle_between_matches_scipy_and_is_accurate_near_zero_and_180():
    a, b = random_rotations(1000, seed=22), random_rotations(1000, seed=23)
    expected = np.degrees((a.inv() * b).magnitude())
    np.testing.assert_allclose(rotmath.angle_between(values_in_mode(a, "QUATERNION"), values_in_mode(b, "QUATERNION")),
                               expected, atol=1e-9)
    assert rotmath.angle_between(_about_z(0), _about_z(1e-7)) == pytest.approx(1e-7, rel=1e-6)
    assert rotmath.angle_between(_about_z(0), _about_z(180 - 1e-7)) == pytest.approx(180 - 1e-7, abs=1e-9)
    assert rotmath.angle_between(_about_z(30), -_about_z(30)) == 0.0


def test_unit_angle_between_is_angle_between_for_unit_quaternions():
    """The unchecked form for the package's own unit quaternions: the same angles, in blocks or not."""
    rng = np.random.default_rng(5)
    a = Rotation.random(30000, random_state=6).as_quat(scalar_first=True).reshape(100, 300, 4)
    b = Rotation.from_rotvec(rng.normal(scale=1e-3, size=(100, 300, 3))).as_quat(scalar_first=True)
    b = rotmath.quaternion_multiply(a, b)
    b[::3] *= -1.0  # the other hemisphere is the same rotation
    b[5, 7], b[6, 8] = a[5, 7], -a[6, 8]
    np.testing.assert_allclose(rotmath.unit_angle_between(a, b), rotmath.angle_between(a, b), rtol=1e-12, atol=1e-12)
    assert rotmath.unit_angle_between(a, b)[5, 7] == 0.0 and rotmath.unit_angle_between(a, b)[6, 8] == 0.0
    np.testing.assert_allclose(rotmath.unit_angle_between(a[:, :1], b), rotmath.angle_between(a[:, :1], b),
                               rtol=1e-12, atol=1e-12)  # broadcast
    assert rotmath.unit_angle_between(a[0, 0], b[0, 0]).shape == ()


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_gimbal_margin_is_the_middle_angles_distance_from_lock(order):
    (_, middle, _), _ = rotmath.euler_axes(order)
    euler = np.zeros((5, 3))
    euler[:, middle] = np.radians([0, 45, 85, -89, 90])
    np.testing.assert_allclose(rotmath.gimbal_margin(euler, order), [90, 45, 5, 1, 0], atol=1e-9)
    # the other branch and whole turns do not change it
    np.testing.assert_allclose(rotmath.gimbal_margin(rotmath.euler_other_branch(euler, order) + 2 * np.pi, order),
                               [90, 45, 5, 1, 0], atol=1e-9)


def test_gimbal_margin_of_a_rotation_depends_on_the_order():
    q = rotmath.euler_to_quaternion([0.0, np.radians(88), 0.0], "XYZ")  # Y is XYZ's middle axis
    assert rotmath.gimbal_margin_of_quaternion(q, "XYZ") == pytest.approx(2.0)
    assert rotmath.gimbal_margin_of_quaternion(q, "YXZ") == pytest.approx(90.0)
    rotation = rotation_from_mode(np.array([0.1, 0.2, 0.3]), "ZYX")
    assert rotation.as_euler("zyx")[1] == pytest.approx(0.2)
