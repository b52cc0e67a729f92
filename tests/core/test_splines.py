"""SQUAD and piecewise paths through key rotations, quaternion log/exp, and the timing of paths."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from oracle import random_rotations, values_in_mode
from rotation_doctor import rotmath


def _about_z(degrees):
    half = np.radians(degrees) / 2
    return np.array([np.cos(half), 0.0, 0.0, np.sin(half)])


def _random_keys(count, seed, step_deg=60.0):
    """Keys of a wandering motion, signs scrambled (the spline must not care)."""
    rng = np.random.default_rng(seed)
    rotvec = np.cumsum(rng.normal(scale=np.radians(step_deg) / np.sqrt(3), size=(count, 3)), axis=0)
    q = values_in_mode(Rotation.from_rotvec(rotvec), "QUATERNION")
    return q * rng.choice([-1.0, 1.0], size=(count, 1))


def _angular_velocity(path, t, h=1e-4):
    """World-frame angular velocity (radians per unit of t) just left and just right of t.

    Second-order one-sided differences of the rotation vector relative to the pose at t.
    """
    def relative(offset):
        q = path(t + offset)
        q0 = path(t)
        return 2.0 * rotmath.quaternion_log(rotmath.quaternion_multiply(q, rotmath.quaternion_conjugate(q0)))
    left = (4.0 * relative(-h) - relative(-2 * h)) / (-2.0 * h)  # rotation vector at 0 is zero
    right = (4.0 * relative(h) - relative(2 * h)) / (2.0 * h)
    return left, right


def test_log_and_exp_are_inverse_and_match_scipy_rotation_vectors():
    rotations = random_rotations(500, seed=3)
    q = values_in_mode(rotations, "QUATERNION")
    log = rotmath.quaternion_log(q)
    np.testing.assert_allclose(rotmath.quaternion_exp(log), q / np.linalg.norm(q, axis=-1, keepdims=True),
                               atol=1e-12)
    w_positive = np.where(q[:, :1] < 0, -q, q)
    np.testing.assert_allclose(2.0 * rotmath.quaternion_log(w_positive), rotations.as_rotvec(), atol=1e-12)


@pytest.mark.parametrize("half_angle", [0.0, 1e-300, 1e-170, 1e-12, 1e-8, 1e-4])
def test_log_and_exp_stay_accurate_near_identity(half_angle):
    axis = np.array([0.36, -0.48, 0.8])
    v = half_angle * axis
    q = rotmath.quaternion_exp(v)
    assert np.all(np.isfinite(q)) and abs(np.linalg.norm(q) - 1.0) < 1e-15
    np.testing.assert_allclose(rotmath.quaternion_log(q), v, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("degrees_short_of_180", [1e-6, 1e-3, 0.5])
def test_log_and_exp_stay_accurate_near_180_degrees_and_beyond(degrees_short_of_180):
    axis = np.array([0.0, 0.6, 0.8])
    for angle in (180.0 - degrees_short_of_180, 180.0 + degrees_short_of_180, 360.0 - degrees_short_of_180):
        v = np.radians(angle) / 2 * axis
        np.testing.assert_allclose(rotmath.quaternion_log(rotmath.quaternion_exp(v)), v, rtol=1e-9)
    np.testing.assert_allclose(rotmath.quaternion_log([-1.0, 0.0, 0.0, 0.0]), [np.pi, 0, 0])


@pytest.mark.parametrize("spaced", [False, True])
def test_squad_passes_through_every_key(spaced):
    keys = _random_keys(7, seed=11)
    times = np.array([0.0, 3, 4, 10, 12, 20, 21]) if spaced else None
    path = rotmath.squad(keys, np.arange(7.0), times)
    assert rotmath.angle_between(path, keys).max() < 1e-9


def test_squad_control_points_are_shoemakes_for_evenly_spaced_keys():
    keys = _random_keys(5, seed=2)
    continuous, incoming, outgoing = rotmath.squad_control_points(keys)
    log = rotmath.quaternion_log
    multiply, conjugate = rotmath.quaternion_multiply, rotmath.quaternion_conjugate
    for i in range(1, 4):
        q = continuous[i]
        expected = multiply(q, rotmath.quaternion_exp(-(log(multiply(conjugate(q), continuous[i + 1]))
                                                         + log(multiply(conjugate(q), continuous[i - 1]))) / 4))
        np.testing.assert_allclose(outgoing[i], expected, atol=1e-12)
        np.testing.assert_allclose(incoming[i], expected, atol=1e-12)
    np.testing.assert_allclose(outgoing[[0, 4]], continuous[[0, 4]])
    # evenly spaced times change nothing
    _, incoming_timed, outgoing_timed = rotmath.squad_control_points(keys, [0.0, 5, 10, 15, 20])
    np.testing.assert_allclose(incoming_timed, incoming, atol=1e-12)
    np.testing.assert_allclose(outgoing_timed, outgoing, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_squad_angular_velocity_is_continuous_at_inner_keys_where_slerp_kinks(seed):
    key_times = np.array([0.0, 7, 10, 24, 30, 31])
    keys = _random_keys(len(key_times), seed=seed)

    def squad_path(t):
        return rotmath.squad(keys, rotmath.uniform_positions(key_times, np.atleast_1d(t)), key_times)[0]

    def slerp_path(t):
        return rotmath.interpolate_keys(keys, rotmath.uniform_positions(key_times, np.atleast_1d(t)))[0]

    for t in key_times[1:-1]:
        left, right = _angular_velocity(squad_path, t)
        scale = np.linalg.norm(left) + np.linalg.norm(right)
        assert np.linalg.norm(left - right) < 1e-5 * max(scale, 1.0)
        slerp_left, slerp_right = _angular_velocity(slerp_path, t)
        assert np.linalg.norm(slerp_left - slerp_right) > 1e-3  # the kink SQUAD removes


def test_squad_without_key_times_is_smooth_in_positions():
    keys = _random_keys(5, seed=4)
    for position in (1.0, 2.0, 3.0):
        left, right = _angular_velocity(lambda p: rotmath.squad(keys, np.atleast_1d(p))[0], position)
        assert np.linalg.norm(left - right) < 1e-5 * max(np.linalg.norm(left), 1.0)


def test_squad_of_two_keys_is_slerp():
    q0, q1 = _about_z(10), -_about_z(150)  # sign flip: still the short way
    positions = np.linspace(0, 1, 41)
    np.testing.assert_allclose(rotmath.angle_between(rotmath.squad([q0, q1], positions),
                                                     rotmath.slerp(q0, q1, positions)), 0.0, atol=1e-9)
    steps = rotmath.angle_between(rotmath.squad([q0, q1], positions)[1:],
                                  rotmath.squad([q0, q1], positions)[:-1])
    np.testing.assert_allclose(steps, 140.0 / 40, atol=1e-9)


def test_squad_between_identical_keys_stays_still():
    q = _about_z(40)
    keys = np.stack([_about_z(0), q, -q, q, _about_z(90)])
    path = rotmath.squad(keys, np.linspace(1, 3, 21))
    assert rotmath.angle_between(path, q).max() < 1e-7


def test_paths_take_the_short_way_across_a_sign_flip():
    keys = np.stack([_about_z(0), -_about_z(170)])
    positions = np.linspace(0, 1, 18)
    for path in rotmath.PATHS:
        track = rotmath.interpolate_keys(keys, positions, path)
        assert rotmath.angle_between(track[:-1], track[1:]).sum() == pytest.approx(170.0, abs=1e-9)


@pytest.mark.parametrize("path", ["SLERP", "NLERP"])
def test_slerp_and_nlerp_paths_are_continuous_quaternion_tracks(path):
    """Re-bake keys a quaternion track straight from these paths (with one sign per track): they
    must already be continuous in hemisphere, whatever the signs of the keys, and unit length."""
    keys = np.stack([_random_keys(12, seed=s, step_deg=80) for s in range(6)], axis=1)  # (12, 6, 4)
    keys[4] = keys[3]  # a still interval
    positions = np.linspace(0.0, 11.0, 400)
    track = rotmath.interpolate_keys(keys, positions, path)
    assert (np.einsum("nti,nti->nt", track[1:], track[:-1]) > 0.0).all()
    np.testing.assert_allclose(np.linalg.norm(track, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(track, rotmath.continuous_track(track, "QUATERNION", track[0]), rtol=0, atol=1e-15)


def test_nlerp_path_is_the_normalized_linear_blend():
    keys = _random_keys(4, seed=9, step_deg=40)
    continuous, _ = rotmath.quaternion_continuous(keys)
    positions = np.array([0.0, 0.3, 1.5, 2.75, 3.0])
    index = np.minimum(positions.astype(int), 2)
    t = (positions - index)[:, None]
    blend = (1 - t) * continuous[index] + t * continuous[index + 1]
    expected = blend / np.linalg.norm(blend, axis=1, keepdims=True)
    np.testing.assert_allclose(rotmath.interpolate_keys(keys, positions, "NLERP"), expected, atol=1e-12)


def test_paths_work_on_batches_of_tracks_with_their_own_positions():
    keys = np.stack([_random_keys(4, seed=s) for s in range(3)], axis=1)  # (K=4, 3 tracks, 4)
    positions = np.array([[0.0, 1.0, 2.5], [0.5, 3.0, 1.25]])  # (N=2, 3 tracks)
    for path in rotmath.PATHS:
        batch = rotmath.interpolate_keys(keys, positions, path)
        assert batch.shape == (2, 3, 4)
        for track in range(3):
            alone = rotmath.interpolate_keys(keys[:, track], positions[:, track], path)
            np.testing.assert_allclose(rotmath.angle_between(batch[:, track], alone), 0.0, atol=1e-7)
        # positions (N, 1) are every track's
        shared = rotmath.interpolate_keys(keys, positions[:, :1], path)
        np.testing.assert_allclose(shared, rotmath.interpolate_keys(keys, np.repeat(positions[:, :1], 3, axis=1), path),
                                   atol=1e-12)
    with pytest.raises(ValueError, match="do not fit"):
        rotmath.interpolate_keys(keys, np.zeros((2, 4)), "SLERP")


def test_uniform_positions_are_linear_between_keys():
    np.testing.assert_allclose(rotmath.uniform_positions([1.0, 5, 7], [0.0, 1, 2, 5, 6, 7, 9]),
                               [0.0, 0.0, 0.25, 1.0, 1.5, 2.0, 2.0])


def test_turn_positions_follow_an_eased_motion():
    times = np.linspace(0.0, 10.0, 101)
    eased = 0.5 - 0.5 * np.cos(np.pi * times / 10.0)  # slow in, slow out
    motion = rotmath.slerp(_about_z(0), _about_z(120), eased)
    positions = rotmath.turn_positions([0.0, 10.0], times, motion)
    np.testing.assert_allclose(positions, eased, atol=1e-9)
    # an interval without a turn progresses evenly; a batch axis is kept
    still = np.repeat(_about_z(30)[None], len(times), axis=0)
    batch = rotmath.turn_positions([0.0, 10.0], times, np.stack([motion, still], axis=1))
    np.testing.assert_allclose(batch[:, 1], times / 10.0, atol=1e-12)


def test_bad_input_is_refused_with_a_message():
    keys = _random_keys(3, seed=1)
    with pytest.raises(ValueError, match=r"key positions must lie in \[0, 2\]"):
        rotmath.squad(keys, [0.0, 2.5])
    with pytest.raises(ValueError, match="strictly increasing"):
        rotmath.squad(keys, [0.5], key_times=[0.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="unknown path"):
        rotmath.interpolate_keys(keys, [0.5], "CUBIC")
    with pytest.raises(ValueError, match="shape"):
        rotmath.squad(keys[0], [0.0])
    with pytest.raises(ValueError, match="not among the sample times"):
        rotmath.turn_positions([0.0, 1.5], [0.0, 1.0, 2.0], np.stack([_about_z(0)] * 3))
    with pytest.raises(ValueError, match="zero quaternion"):
        rotmath.quaternion_log([0.0, 0.0, 0.0, 0.0])


def test_squad_stays_continuous_in_a_long_segment():
    """A 147-degree segment between keys: the inner arcs drift apart, and the path must not jump."""
    keys = rotmath.euler_to_quaternion(np.cumsum(np.random.default_rng(7).normal(
        scale=np.radians(40), size=(7, 3)), axis=0), "XYZ")
    key_times = np.arange(1.0, 62.0, 10.0)
    path = rotmath.squad(keys, rotmath.uniform_positions(key_times, np.arange(1, 61.01, 0.25)), key_times)
    assert rotmath.angle_between(path[1:], path[:-1]).max() < 6.0  # 14.7 degrees a frame at most
