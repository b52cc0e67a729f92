"""Continuity of tracks: Euler without wraps or branch flips, quaternions in one hemisphere."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from oracle import EULER_ORDERS, random_rotations, values_in_mode
from rotation_doctor import rotmath

orders = st.sampled_from(EULER_ORDERS)


def _same_rotations(a, a_mode, b, b_mode, atol=1e-9):
    np.testing.assert_allclose(rotmath.to_matrix(a, a_mode), rotmath.to_matrix(b, b_mode), atol=atol)


def _smooth_euler_track(order, frames, turns_first, middle_swing_deg, turns_last, seed):
    """Euler angles that move smoothly, turn several times and swing the middle axis through lock."""
    t = np.linspace(0.0, 1.0, frames)
    wobble = np.random.default_rng(seed).uniform(-1, 1, size=3)
    (first, middle, last), _ = rotmath.euler_axes(order)
    euler = np.zeros((frames, 3))
    euler[:, first] = 2 * np.pi * turns_first * t + wobble[0] * np.sin(5 * t)
    euler[:, middle] = np.radians(middle_swing_deg) * np.sin(3 * t + wobble[1])
    euler[:, last] = 2 * np.pi * turns_last * t + wobble[2] * np.cos(4 * t)
    return euler


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_smooth_motion_through_gimbal_lock_and_many_turns_comes_out_without_jumps(order):
    euler = _smooth_euler_track(order, 3000, turns_first=3, middle_swing_deg=170, turns_last=-2, seed=1)
    principal = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(euler, order), order)
    assert np.abs(np.diff(principal, axis=0)).max() > np.pi  # the principal values do jump
    continuous = rotmath.euler_continuous(principal, order, reference=euler[0])
    np.testing.assert_allclose(continuous, euler, atol=1e-8)
    largest_step = np.abs(np.diff(continuous, axis=0)).max()
    assert largest_step <= np.abs(np.diff(euler, axis=0)).max() + 1e-8


def _sequential_euler_continuity(euler, order, reference):
    """What calling mathutils' to_euler(order, previous) sample by sample does, one sample at a time."""
    result = np.empty_like(euler)
    previous = reference
    for index, sample in enumerate(euler):
        previous = rotmath.euler_compatible(sample, order, previous)
        result[index] = previous
    return result


@settings(max_examples=60, deadline=None)
@given(order=orders, seed=st.integers(0, 2**32 - 1), frames=st.integers(2, 60),
       step_deg=st.floats(1.0, 120.0))
def test_track_continuity_equals_the_sample_by_sample_greedy_choice(order, seed, frames, step_deg):
    rng = np.random.default_rng(seed)
    # A random walk with large steps: branch choices are frequent and not obvious.
    euler_walk = np.cumsum(rng.normal(scale=np.radians(step_deg), size=(frames, 3)), axis=0)
    principal = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(euler_walk, order), order)
    reference = rng.uniform(-10, 10, size=3)
    expected = _sequential_euler_continuity(principal, order, reference)
    np.testing.assert_allclose(rotmath.euler_continuous(principal, order, reference), expected, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(order=orders, euler=arrays(np.float64, (30, 3), elements=st.floats(-40.0, 40.0)))
def test_continuous_track_keeps_every_rotation(order, euler):
    continuous = rotmath.euler_continuous(euler, order)
    _same_rotations(continuous, order, euler, order, atol=1e-8)
    np.testing.assert_array_equal(continuous[0], euler[0])  # no reference: the first sample is kept


@settings(max_examples=40, deadline=None)
@given(order=orders, euler=arrays(np.float64, (40, 3), elements=st.floats(-np.pi, np.pi)))
def test_no_step_of_a_continuous_track_is_a_wrap(order, euler):
    continuous = rotmath.euler_continuous(euler, order)
    assert np.all(np.abs(np.diff(continuous, axis=0)) <= np.pi + 1e-12)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_compatible_picks_the_closer_branch_and_nearest_turns(order):
    euler = values_in_mode(random_rotations(2000, seed=11), order)
    reference = np.random.default_rng(12).uniform(-20, 20, size=(2000, 3))
    result = rotmath.euler_compatible(euler, order, reference)
    _same_rotations(result, order, euler, order)
    assert np.all(np.abs(result - reference) <= np.pi + 1e-12)
    other = rotmath.euler_compatible(rotmath.euler_other_branch(euler, order), order, reference)
    np.testing.assert_allclose(other, result, atol=1e-9)  # whichever branch comes in, one answer


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_exact_gimbal_lock_splits_first_and_last_angle_by_the_neighbours(order):
    (first, middle, last), _ = rotmath.euler_axes(order)
    track = _smooth_euler_track(order, 9, turns_first=0.2, middle_swing_deg=0, turns_last=0.1, seed=2)
    track[4, middle] = np.pi / 2  # one keyed pose exactly at lock, as in glTF's AnimatedTriangle
    principal = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(track, order), order)
    continuous = rotmath.euler_continuous(principal, order, reference=track[0])
    _same_rotations(continuous, order, track, order)
    step = np.abs(np.diff(continuous, axis=0)).max()
    assert step < np.abs(np.diff(track, axis=0)).max() + np.radians(20)


def test_locked_samples_before_any_free_one_follow_the_reference():
    locked = np.array([[0.7, np.pi / 2, 0.0], [0.7, np.pi / 2, 0.0], [0.5, 1.0, 0.1]])
    result = rotmath.euler_continuous(locked, "XYZ", reference=[0.45, 1.5, 0.05])
    # XYZ at +90 degrees only x - z is defined (0.7 here, 0.4 in the reference): the 0.3 is shared out
    np.testing.assert_allclose(result[0], [0.45 + 0.15, np.pi / 2, 0.05 - 0.15], atol=1e-12)
    _same_rotations(result, "XYZ", locked, "XYZ")


def test_independent_tracks_in_the_middle_axes():
    euler = np.stack([_smooth_euler_track("ZXY", 200, 2, 150, 1, seed=s) for s in range(3)], axis=1)
    principal = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(euler, "ZXY"), "ZXY")
    together = rotmath.euler_continuous(principal, "ZXY", reference=euler[0])
    for track in range(3):
        alone = rotmath.euler_continuous(principal[:, track], "ZXY", reference=euler[0, track])
        np.testing.assert_allclose(together[:, track], alone, atol=1e-12)
    np.testing.assert_allclose(together, euler, atol=1e-8)


# --- quaternions -----------------------------------------------------------------------------------

def _smooth_quaternion_track(frames, seed):
    rng = np.random.default_rng(seed)
    euler = np.cumsum(rng.normal(scale=0.05, size=(frames, 3)), axis=0)
    q = rotmath.euler_to_quaternion(euler, "XYZ")
    return rotmath.quaternion_continuous(q)[0]


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), flips=arrays(bool, 200))
def test_injected_sign_flips_are_found_and_removed(seed, flips):
    smooth = _smooth_quaternion_track(200, seed)
    flips[0] = False
    signs = np.where(flips, -1.0, 1.0)[:, None]
    continuous, flipped = rotmath.quaternion_continuous(smooth * signs)
    np.testing.assert_allclose(continuous, smooth, atol=1e-12)
    np.testing.assert_array_equal(flipped, flips)


def test_quaternion_reference_sets_the_first_hemisphere():
    track = _smooth_quaternion_track(10, seed=3)
    continuous, flipped = rotmath.quaternion_continuous(track, reference=-track[0])
    np.testing.assert_allclose(continuous, -track, atol=1e-12)
    assert flipped.all()


def test_quaternion_compatible_matches_hemisphere_per_sample():
    q = values_in_mode(random_rotations(500, seed=13), "QUATERNION")
    reference = values_in_mode(random_rotations(500, seed=14), "QUATERNION")
    result = rotmath.quaternion_compatible(q, reference)
    assert np.all((result * reference).sum(axis=1) >= 0)
    np.testing.assert_allclose(np.abs(result), np.abs(q), atol=1e-15)


# --- axis-angle ------------------------------------------------------------------------------------

def test_axis_angle_spin_keeps_counting_and_keeps_its_axis():
    angles = np.linspace(0, 6 * np.pi, 500)  # three whole turns about -Z
    q = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, -np.sin(angles / 2)], axis=1)
    stored = rotmath.quaternion_to_axis_angle(q)  # angle in [0, 2 pi], axis flips at every turn
    continuous = rotmath.axis_angle_continuous(stored, reference=[0.0, 0.0, 0.0, -1.0])
    np.testing.assert_allclose(continuous[:, 0], angles, atol=1e-9)
    np.testing.assert_allclose(continuous[:, 1:], np.tile([0, 0, -1.0], (500, 1)), atol=1e-9)


def test_axis_angle_swing_through_zero_keeps_the_axis():
    angles = np.radians(np.linspace(-40, 40, 81))
    stored = rotmath.quaternion_to_axis_angle(
        np.stack([np.cos(angles / 2), np.sin(angles / 2), 0 * angles, 0 * angles], axis=1))
    continuous = rotmath.axis_angle_continuous(stored)
    assert np.all(np.abs(np.diff(continuous, axis=0)) < np.radians(1.01))
    _same_rotations(continuous, "AXIS_ANGLE", stored, "AXIS_ANGLE")


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_axis_angle_continuity_keeps_rotations(seed):
    q = _smooth_quaternion_track(100, seed)
    stored = rotmath.quaternion_to_axis_angle(q * np.where(np.random.default_rng(seed).random(100) < 0.3, -1, 1)[:, None])
    continuous = rotmath.axis_angle_continuous(stored)
    _same_rotations(continuous, "AXIS_ANGLE", stored, "AXIS_ANGLE", atol=1e-8)
    # the axis never reverses and the angle moves by small steps, as the rotation does
    assert np.all((continuous[1:, 1:] * continuous[:-1, 1:]).sum(axis=1) >= 0)
    assert np.abs(np.diff(continuous[:, 0])).max() < 0.5


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_axis_angle_compatible_keeps_rotations_and_comes_closest_to_the_reference(seed):
    rng = np.random.default_rng(seed)
    stored = values_in_mode(random_rotations(50, seed), "AXIS_ANGLE")
    stored[:, 0] += 2 * np.pi * rng.integers(-3, 4, 50)  # whole turns
    stored[rng.random(50) < 0.5] *= -1.0  # the same rotation with the axis and angle negated
    stored[:, 1:] *= rng.uniform(0.5, 2.0, (50, 1))  # axes need not be unit
    reference = values_in_mode(random_rotations(50, (seed + 1) % 2**32), "AXIS_ANGLE")
    reference[:, 0] += 2 * np.pi * rng.integers(-3, 4, 50)
    result = rotmath.axis_angle_compatible(stored, reference)
    _same_rotations(result, "AXIS_ANGLE", stored, "AXIS_ANGLE", atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(result[:, 1:], axis=1), 1.0)
    assert np.all((result[:, 1:] * reference[:, 1:]).sum(axis=1) >= 0)  # the axis sign nearer the reference
    assert np.all(np.abs(result[:, 0] - reference[:, 0]) <= np.pi + 1e-12)  # the nearest turn
    # one step of the continuous track from the reference chooses the same
    for sample, ref in zip(stored[:5], reference[:5]):
        np.testing.assert_allclose(rotmath.axis_angle_compatible(sample, ref),
                                   rotmath.axis_angle_continuous(np.stack([ref, sample]))[1], atol=1e-12)


def test_axis_angle_compatible_of_a_whole_turn_takes_the_reference_axis_and_broadcasts():
    reference = np.array([2 * np.pi + 0.3, 0.0, 0.6, 0.8])
    whole_turns = np.array([[0.0, 1.0, 0.0, 0.0], [4 * np.pi, 0.0, 0.0, -2.0]])  # identity, any axis
    result = rotmath.axis_angle_compatible(whole_turns, reference)
    np.testing.assert_allclose(result, [[2 * np.pi, 0.0, 0.6, 0.8], [2 * np.pi, 0.0, 0.6, 0.8]], atol=1e-12)
    tracks = values_in_mode(random_rotations(12, 5), "AXIS_ANGLE").reshape(3, 4, 4)
    assert rotmath.axis_angle_compatible(tracks, tracks[0]).shape == (3, 4, 4)
    np.testing.assert_allclose(rotmath.axis_angle_compatible(tracks, tracks[0])[0], tracks[0], atol=1e-12)
    with pytest.raises(ValueError):
        rotmath.axis_angle_compatible([1.0, 0.0, 0.0, 0.0], reference)  # a zero axis is no rotation


@pytest.mark.parametrize("mode", ("QUATERNION", "AXIS_ANGLE") + EULER_ORDERS)
def test_continuous_track_in_any_mode_keeps_rotations_and_steps_small(mode):
    q = _smooth_quaternion_track(400, seed=31) * np.where(np.arange(400) % 7 == 3, -1.0, 1.0)[:, None]
    values = rotmath.continuous_track(q, mode)
    _same_rotations(values, mode, q, "QUATERNION", atol=1e-8)
    if mode in EULER_ORDERS:  # near lock Euler angles move fast, but never wrap or flip branch
        principal = rotmath.quaternion_to_euler(q, mode)
        np.testing.assert_allclose(values, _sequential_euler_continuity(principal, mode, principal[0]), atol=1e-9)
    else:
        assert np.abs(np.diff(values, axis=0)).max() < 0.5


def test_continuous_track_counts_turns_of_a_quaternion_spin():
    angles = np.linspace(0, 4 * np.pi, 200)  # two whole turns about X
    q = np.stack([np.cos(angles / 2), np.sin(angles / 2), 0 * angles, 0 * angles], axis=1)
    np.testing.assert_allclose(rotmath.continuous_track(q, "XYZ", reference=np.zeros(3))[:, 0], angles, atol=1e-9)
    np.testing.assert_allclose(rotmath.continuous_track(q, "AXIS_ANGLE")[:, 0], angles, atol=1e-9)
    quaternions = rotmath.continuous_track(q, "QUATERNION")
    np.testing.assert_allclose(quaternions, q, atol=1e-12)  # w goes negative: the second turn is kept
