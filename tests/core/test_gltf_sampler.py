"""What a glTF runtime plays of a rotation sampler (curvemath.gltf_sampler), against hand-worked cases
and scipy's Slerp: the glTF specification's interpolation as three.js's AnimationMixer does it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from rotation_doctor.curvemath import gltf_sampler


def about_z(degrees):
    """(x, y, z, w) of a turn about z."""
    half = np.radians(np.asarray(degrees, dtype=np.float64)) / 2.0
    return np.stack([0 * half, 0 * half, np.sin(half), np.cos(half)], axis=-1)


def turn_about_z(q):
    return np.degrees(2.0 * np.arctan2(q[:, 2], q[:, 3]))


def test_linear_takes_the_shortest_path_even_when_the_second_key_has_the_other_sign():
    keys = np.stack([about_z(0.0), -about_z(120.0)])  # -q: the same pose, the far side of the sphere
    played = gltf_sampler.sample_rotation([0.0, 1.0], keys, "LINEAR", [0.25, 0.5, 0.75])
    assert np.allclose(np.abs(turn_about_z(played)), [30.0, 60.0, 90.0], atol=1e-9)


def test_linear_agrees_with_scipy_slerp_on_random_keys():
    rng = np.random.default_rng(7)
    keys = Rotation.random(6, random_state=11)
    times = np.array([0.0, 0.3, 0.5, 1.25, 1.5, 2.0], dtype=np.float32)
    at = rng.uniform(0.0, 2.0, 200)
    played = gltf_sampler.sample_rotation(times, keys.as_quat(), "LINEAR", at)
    expected = Slerp(times.astype(np.float64), keys)(at)
    assert np.degrees((Rotation.from_quat(played) * expected.inv()).magnitude()).max() < 1e-5


def test_step_holds_each_key_until_the_next_compared_as_float32_times():
    key_at = np.float32(13 / 24)  # stored a little later than 13/24
    assert float(key_at) > 13 / 24
    keys = np.stack([about_z(0.0), about_z(90.0)])
    played = gltf_sampler.sample_rotation([0.0, key_at], keys, "STEP", [13 / 24, float(key_at), 1.0])
    assert np.allclose(turn_about_z(played), [0.0, 90.0, 90.0], atol=1e-9)


def test_the_clip_is_clamped_outside_its_keys():
    keys = np.stack([about_z(10.0), about_z(50.0)])
    for interpolation in ("LINEAR", "STEP"):
        played = gltf_sampler.sample_rotation([1.0, 2.0], keys, interpolation, [0.0, 0.5, 2.5, 9.0])
        assert np.allclose(turn_about_z(played), [10.0, 10.0, 50.0, 50.0], atol=1e-9)


def test_cubic_spline_is_a_hermite_per_component_then_normalised_with_no_sign_handling():
    # Zero tangents: at the middle each component is the average of the two keys. With the second key
    # negated the average passes near zero: the runtime swings through the opposite pose.
    q0, q1 = about_z(0.0), about_z(170.0)
    zero = np.zeros(4)
    same_side = np.stack([zero, q0, zero, zero, q1, zero])
    other_side = np.stack([zero, q0, zero, zero, -q1, zero])
    middle = gltf_sampler.sample_rotation([0.0, 1.0], same_side, "CUBICSPLINE", [0.5])
    flipped = gltf_sampler.sample_rotation([0.0, 1.0], other_side, "CUBICSPLINE", [0.5])
    assert np.allclose(middle, (q0 + q1) / np.linalg.norm(q0 + q1))
    assert np.allclose(flipped, (q0 - q1) / np.linalg.norm(q0 - q1))
    assert abs(turn_about_z(flipped)[0]) == pytest.approx(180.0 - 85.0)


def test_cubic_spline_tangents_are_scaled_by_the_interval():
    # Worked by hand: value 0 -> 0 of x with out-tangent 1 per second over a 2-second interval; at
    # p = 0.5 the Hermite basis of the out-tangent is p^3 - 2p^2 + p = 0.125, times m0 = 1 * 2 s.
    values = np.zeros((6, 4))
    values[1, 3] = values[4, 3] = 1.0  # both keys identity
    values[2, 0] = 1.0  # out-tangent of key 0, x
    played = gltf_sampler.sample_rotation([0.0, 2.0], values, "CUBICSPLINE", [1.0])
    raw = np.array([0.25, 0.0, 0.0, 1.0])
    assert np.allclose(played[0], raw / np.linalg.norm(raw))


def test_an_unknown_interpolation_is_refused():
    with pytest.raises(ValueError, match="unknown glTF interpolation 'BEZIER'"):
        gltf_sampler.sample_rotation([0.0], [[0, 0, 0, 1]], "BEZIER", [0.0])


def test_the_examples_in_the_docstrings_give_what_they_show():
    import doctest
    result = doctest.testmod(gltf_sampler, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0
