"""Conversions between Blender's rotation modes agree with scipy, to 1e-9, on every pair of modes."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from oracle import (
    ALL_MODES, EULER_ORDERS, random_rotations, rotation_from_mode, sequence_to_slots, values_in_mode,
)
from rotation_doctor import rotmath

COUNT = 10_000
TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def rotations():
    return random_rotations(COUNT, seed=20261212)


@pytest.mark.parametrize("source", ALL_MODES)
@pytest.mark.parametrize("target", ALL_MODES)
def test_every_pair_of_modes_keeps_the_rotation(rotations, source, target):
    values = values_in_mode(rotations, source)
    converted = rotmath.convert(values, source, target)
    assert converted.shape == (COUNT, rotmath.rotation_size(target))
    np.testing.assert_allclose(rotmath.to_matrix(converted, target), rotations.as_matrix(), atol=TOLERANCE)
    np.testing.assert_allclose(rotation_from_mode(converted, target).as_matrix(), rotations.as_matrix(),
                               atol=TOLERANCE)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_quaternion_to_euler_gives_scipys_principal_angles(rotations, order):
    quaternions = values_in_mode(rotations, "QUATERNION")
    expected = sequence_to_slots(rotations.as_euler(order.lower()), order)
    np.testing.assert_allclose(rotmath.quaternion_to_euler(quaternions, order), expected, atol=TOLERANCE)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_euler_to_matrix_matches_scipy_on_unbounded_angles(order):
    rng = np.random.default_rng(7)
    euler = rng.uniform(-4 * np.pi, 4 * np.pi, size=(COUNT, 3))
    expected = rotation_from_mode(euler, order).as_matrix()
    np.testing.assert_allclose(rotmath.euler_to_matrix(euler, order), expected, atol=TOLERANCE)


def test_blender_xyz_means_x_applied_first_about_fixed_axes():
    x, y, z = 0.3, -0.7, 1.1
    rx = Rotation.from_rotvec([x, 0, 0]).as_matrix()
    ry = Rotation.from_rotvec([0, y, 0]).as_matrix()
    rz = Rotation.from_rotvec([0, 0, z]).as_matrix()
    np.testing.assert_allclose(rotmath.euler_to_matrix([x, y, z], "XYZ"), rz @ ry @ rx, atol=1e-15)
    np.testing.assert_allclose(rotmath.euler_to_matrix([x, y, z], "ZXY"), ry @ rx @ rz, atol=1e-15)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_other_branch_is_the_same_rotation(rotations, order):
    euler = values_in_mode(rotations, order)
    other = rotmath.euler_other_branch(euler, order)
    middle = "XYZ".index(order[1])
    assert np.all(np.abs(other[:, middle] - euler[:, middle]) > 1e-6)
    np.testing.assert_allclose(rotmath.euler_to_matrix(other, order), rotations.as_matrix(), atol=TOLERANCE)


def _hard_cases():
    """Rotations where conversions are singular or ambiguous, as (label, rotations)."""
    cases = []
    for order in EULER_ORDERS:
        middle = "XYZ".index(order[1])
        for sign in (1.0, -1.0):
            euler = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(50, 3))
            euler[:, middle] = sign * np.pi / 2
            cases.append((f"{order} middle {sign * 90:+.0f}", rotation_from_mode(euler, order)))
    axes = np.vstack([np.eye(3), -np.eye(3), np.random.default_rng(4).normal(size=(50, 3))])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    cases.append(("180-degree turns", Rotation.from_rotvec(np.pi * axes)))
    cases.append(("identity", Rotation.identity(3)))
    cases.append(("tiny turns", Rotation.from_rotvec(1e-9 * axes)))
    return cases


HARD_CASES = _hard_cases()


@pytest.mark.parametrize("label, rotations", HARD_CASES, ids=[label for label, _ in HARD_CASES])
@pytest.mark.parametrize("source", ALL_MODES)
@pytest.mark.parametrize("target", ALL_MODES)
def test_hard_cases_compared_as_matrices(label, rotations, source, target):
    values = values_in_mode(rotations, source)
    converted = rotmath.convert(values, source, target)
    np.testing.assert_allclose(rotmath.to_matrix(converted, target), rotations.as_matrix(), atol=TOLERANCE)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_exact_gimbal_lock_sets_the_last_applied_angle_to_zero(order):
    middle = "XYZ".index(order[1])
    last = "XYZ".index(order[2])
    euler = np.zeros(3)
    euler["XYZ".index(order[0])], euler[middle], euler[last] = 0.4, np.pi / 2, 0.25
    result = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(euler, order), order)
    assert result[last] == 0.0
    assert result[middle] == pytest.approx(np.pi / 2, abs=1e-12)
    np.testing.assert_allclose(rotmath.euler_to_matrix(result, order), rotmath.euler_to_matrix(euler, order),
                               atol=1e-12)


def test_antipodal_quaternions_give_one_rotation_and_one_euler_triple():
    q = values_in_mode(random_rotations(1000, seed=5), "QUATERNION")
    for order in EULER_ORDERS:
        np.testing.assert_allclose(rotmath.quaternion_to_euler(-q, order), rotmath.quaternion_to_euler(q, order),
                                   atol=1e-12)
    np.testing.assert_allclose(rotmath.quaternion_to_matrix(-q), rotmath.quaternion_to_matrix(q), atol=1e-15)


def test_matrix_to_quaternion_has_non_negative_w():
    q = rotmath.matrix_to_quaternion(random_rotations(COUNT, seed=6).as_matrix())
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)


def test_non_unit_quaternions_mean_their_normalized_rotation():
    rotations = random_rotations(100, seed=8)
    q = values_in_mode(rotations, "QUATERNION") * np.linspace(0.01, 50, 100)[:, None]
    np.testing.assert_allclose(rotmath.quaternion_to_matrix(q), rotations.as_matrix(), atol=TOLERANCE)


def test_axis_angle_keeps_the_hemisphere_and_defaults_to_y_at_zero():
    assert rotmath.quaternion_to_axis_angle([1, 0, 0, 0]).tolist() == [0.0, 0.0, 1.0, 0.0]
    angle, *axis = rotmath.quaternion_to_axis_angle([-np.cos(0.1), 0, 0, -np.sin(0.1)])
    assert angle == pytest.approx(2 * np.pi - 0.2)
    np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-15)  # the same rotation as 0.2 about +Z


def test_axis_angle_axis_need_not_be_unit():
    np.testing.assert_allclose(rotmath.to_matrix([0.5, 0, 0, 7.0], "AXIS_ANGLE"),
                               Rotation.from_rotvec([0, 0, 0.5]).as_matrix(), atol=1e-15)


def test_any_leading_shape_is_kept():
    q = values_in_mode(random_rotations(24, seed=9), "QUATERNION").reshape(2, 3, 4, 4)
    assert rotmath.quaternion_to_euler(q, "ZXY").shape == (2, 3, 4, 3)
    assert rotmath.quaternion_to_matrix(q).shape == (2, 3, 4, 3, 3)
    assert rotmath.to_quaternion(q[0, 0, 0], "QUATERNION").shape == (4,)
    assert rotmath.convert(np.zeros(3), "XYZ", "AXIS_ANGLE").shape == (4,)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_a_small_change_of_euler_angles_turns_by_the_first_order_angle_within_its_bound(order):
    """Random angles (half of them within 10 degrees of gimbal lock) changed by up to 0.1 radian in
    all, a third with the first and last axes' changes nearly cancelling there: the angle between the
    two rotations (scipy's) is ``euler_small_turn``'s angle give or take half its bound (the terms of
    second order), and nearly the same angle (1e-3 of it in the median)."""
    rng = np.random.default_rng(20261225)
    (i, j, k), parity = rotmath.euler_axes(order)
    euler = rng.uniform(-np.pi, np.pi, (COUNT, 3))
    half = COUNT // 2
    euler[:half, j] = rng.choice([-1.0, 1.0], half) * np.radians(rng.uniform(80.0, 90.0, half))
    change = rng.normal(size=(COUNT, 3))
    change *= rng.uniform(0.0, 0.1, (COUNT, 1)) / np.abs(change).sum(axis=1, keepdims=True)
    cancelling = slice(0, COUNT, 3)
    change[cancelling, k] = (-parity * np.sin(euler[cancelling, j]) * change[cancelling, i]
                             * rng.uniform(0.9, 1.1, len(change[cancelling])))
    keep = np.abs(change).sum(axis=1) < 0.1
    euler, change = euler[keep], change[keep]
    before = rotation_from_mode(euler, order)
    exact = (rotation_from_mode(euler + change, order) * before.inv()).magnitude()
    angle, bound = rotmath.euler_small_turn(np.sin(euler[:, j]), change, order)
    assert np.all(np.abs(exact - angle) <= 0.5 * bound + 1e-12)  # (about 0.1 of it at worst here)
    assert np.median(np.abs(exact - angle) / exact) < 1e-3
