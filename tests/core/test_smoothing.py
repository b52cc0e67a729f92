"""Smoothing maths: the Butterworth design and the zero-phase filter are scipy's, the rotation smoother
bends no rotation, holds its cap and keeps its pins (scipy is the oracle, never imported by the product)."""

import numpy as np
import pytest
from scipy import signal
from scipy.spatial.transform import Rotation

from rotation_doctor.curvemath import smoothing
from rotation_doctor import rotmath


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5, 8])
@pytest.mark.parametrize("cutoff, rate", [(6.0, 24.0), (6.0, 120.0), (0.5, 30.0), (11.0, 24.0)])
def test_the_design_is_scipys_butterworth(order, cutoff, rate):
    ours = smoothing.butterworth_sos(order, cutoff, rate)
    theirs = signal.butter(order, cutoff, fs=rate, output="sos")
    frequencies = np.linspace(0, rate / 2, 200)
    _, ours_response = signal.sosfreqz(ours, worN=frequencies, fs=rate)
    _, their_response = signal.sosfreqz(theirs, worN=frequencies, fs=rate)
    np.testing.assert_allclose(ours_response, their_response, atol=1e-9)
    np.testing.assert_allclose(signal.sosfilt_zi(ours), smoothing._steady_state(ours), atol=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_the_forward_backward_filter_is_scipys_on_many_tracks_at_once(order):
    rng = np.random.default_rng(24)
    x = np.cumsum(rng.normal(size=(300, 5, 4)), axis=0) + 3.0  # a drift, an offset: the ends matter
    sos = smoothing.butterworth_sos(order, 4.0, 30.0)
    ours = smoothing.filtfilt(sos, x)
    np.testing.assert_allclose(ours, signal.sosfiltfilt(signal.butter(order, 4.0, fs=30.0, output="sos"), x,
                                                        axis=0), atol=1e-9)
    b, a = signal.butter(order, 4.0, fs=30.0)
    np.testing.assert_allclose(ours, signal.filtfilt(b, a, x, axis=0), atol=1e-7)


def test_a_constant_and_a_straight_line_come_through_unchanged():
    sos = smoothing.butterworth_sos(4, 6.0, 24.0)
    line = np.linspace(-2.0, 5.0, 100)[:, None]
    np.testing.assert_allclose(smoothing.filtfilt(sos, np.full((100, 1), 1.5)), 1.5, atol=1e-12)
    np.testing.assert_allclose(smoothing.filtfilt(sos, line), line, atol=1e-4)  # (a start-up transient)


def test_bad_filters_are_refused_with_what_to_do():
    with pytest.raises(ValueError, match="half the frame rate"):
        smoothing.butterworth_sos(2, 12.0, 24.0)
    with pytest.raises(ValueError, match="order must be 1 or more"):
        smoothing.butterworth_sos(0, 6.0, 24.0)
    with pytest.raises(ValueError, match="too short"):
        smoothing.filtfilt(smoothing.butterworth_sos(2, 6.0, 24.0), np.zeros((5, 1)))


def _about_z(degrees):
    half = np.radians(degrees) / 2
    return np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=-1)


def test_on_one_axis_the_rotation_smoother_is_the_filter_of_the_angle():
    rng = np.random.default_rng(7)
    frames = np.arange(400.0)
    angle = 200.0 * np.sin(frames / 60.0) + rng.normal(scale=3.0, size=len(frames))  # past half a turn
    q = _about_z(angle)[:, None]
    q[::7] *= -1  # sign flips in the input do not matter
    smoothed = smoothing.smooth_rotations(q, 24.0, 3.0, order=2)
    expected = signal.sosfiltfilt(signal.butter(2, 3.0, fs=24.0, output="sos"), angle)
    got = np.degrees(2 * np.arctan2(smoothed[:, 0, 3], smoothed[:, 0, 0]))
    np.testing.assert_allclose((got - expected + 180) % 360 - 180, 0.0, atol=0.02)
    np.testing.assert_array_equal(np.sum(smoothed[:, 0] * q[:, 0], axis=-1) >= 0, True)


def _noisy_three_axis_track(count=240, seed=3):
    """A motion through gimbal lock of XYZ (Y reaches 90 degrees) with noise on every axis."""
    rng = np.random.default_rng(seed)
    t = np.arange(count) / 24.0
    euler = np.stack([60 * np.sin(1.3 * t), 89.5 * np.sin(0.7 * t + 0.3), 120 * t], axis=-1)
    clean = Rotation.from_euler("xyz", euler, degrees=True)
    noise = Rotation.from_rotvec(np.radians(rng.normal(scale=1.5, size=(count, 3))))
    noisy = noise * clean
    q = noisy.as_quat()[:, [3, 0, 1, 2]]
    return q[:, None], clean


def _angular_acceleration_rms(q):
    step = rotmath.quaternion_multiply(q[:-1] * [1, -1, -1, -1], q[1:])  # (T-1, M, 4) body increments
    step *= np.where(step[..., :1] < 0, -1.0, 1.0)
    velocity = Rotation.from_quat(step.reshape(-1, 4)[:, [1, 2, 3, 0]]).as_rotvec().reshape(step.shape[:-1] + (3,))
    return float(np.sqrt(np.mean(np.sum(np.diff(velocity, axis=0) ** 2, axis=-1))))


def test_the_cap_holds_everywhere_and_the_weights_change_smoothly():
    q, _ = _noisy_three_axis_track()
    free = smoothing.smooth_rotations(q, 24.0, 2.0)
    assert rotmath.unit_angle_between(q, free).max() > 2.0  # the cap has work to do
    capped = smoothing.smooth_rotations(q, 24.0, 2.0, cap_deg=1.0)
    assert rotmath.unit_angle_between(q, capped).max() <= 1.0 + 1e-9
    assert _angular_acceleration_rms(capped) < _angular_acceleration_rms(q)


def test_pinned_samples_are_exact_and_met_without_a_kink():
    q, _ = _noisy_three_axis_track()
    pinned = np.zeros(len(q), dtype=bool)
    pinned[[0, 60, 61, 150]] = True
    smoothed = smoothing.smooth_rotations(q, 24.0, 4.0, cap_deg=3.0, pinned=pinned)
    np.testing.assert_array_equal(smoothed[pinned], q[pinned])
    weights = smoothing.pin_weights(np.arange(240.0), [60.0, 61.0, 150.0], 6.0)
    assert weights[150] == 0 and weights[151] < 0.08 and np.all(np.abs(np.diff(weights)) <= 1.5 / 6)  # flat at the pin
    np.testing.assert_allclose(weights[[149, 151]], weights[[151, 149]])


def test_smoothing_near_gimbal_lock_halves_the_angular_acceleration():
    q, clean = _noisy_three_axis_track()
    smoothed = smoothing.smooth_rotations(q, 24.0, 6.0, cap_deg=5.0)
    assert _angular_acceleration_rms(smoothed) < 0.5 * _angular_acceleration_rms(q)
    truth = clean.as_quat()[:, [3, 0, 1, 2]][:, None]
    assert (rotmath.unit_angle_between(truth, smoothed).mean() < rotmath.unit_angle_between(truth, q).mean())


@pytest.mark.parametrize("mode", ["XYZ", "ZXY", "AXIS_ANGLE"])
def test_values_near_keep_the_references_turns_and_branch(mode):
    q, _ = _noisy_three_axis_track()
    q = q[:, 0]
    reference = rotmath.continuous_track(q, mode, None if mode == "AXIS_ANGLE" else np.zeros(3))
    reference[100:] += 2 * np.pi * np.eye(reference.shape[-1])[0]  # a wrap (or a whole turn more) from 100 on
    turned = rotmath.quaternion_multiply(_about_z(np.full(len(q), 2.0)), q)  # every pose 2 degrees on
    near = smoothing.values_near(turned, reference, mode)
    assert np.abs(near - reference).max() < np.radians(60)  # no branch or turn changed (near lock X and Z trade)
    reached = rotmath.angle_between(rotmath.to_quaternion(near, mode), turned)
    assert np.median(reached) < 1e-4 and reached.max() < 1.0  # (degrees) exact but right at gimbal lock
