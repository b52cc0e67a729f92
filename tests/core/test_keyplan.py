"""Planning of key frames: dense sampling, long turns, adaptive refinement."""

import numpy as np
import pytest

from rotation_doctor import keyplan, rotmath


def _spin_about_z(turn_degrees):
    half = np.radians(turn_degrees) / 2
    return np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=-1)


def test_dense_frames_cover_every_half_frame_and_every_key():
    frames = keyplan.dense_frames([1.0, 3.25, 5.0], 1.0, 5.0)
    assert frames[0] == 1.0 and frames[-1] == 5.0
    assert 3.25 in frames and 4.5 in frames
    assert len(frames) == 10


def test_bake_frames_end_on_the_last_frame():
    np.testing.assert_array_equal(keyplan.bake_frames(1, 10, 4), [1, 5, 9, 10])


def test_a_720_degree_interval_is_cut_into_quarter_turns():
    frames = np.arange(0, 101, 1.0)
    q = _spin_about_z(7.2 * frames)  # 720 degrees from frame 0 to 100
    extra = keyplan.split_long_turns([0, 100], q)
    np.testing.assert_array_equal(extra, [13, 25, 38, 50, 63, 75, 88])  # 8 pieces of 90 degrees
    keys = np.union1d([0, 100], extra)
    turned = keyplan.cumulative_turn(q)
    assert np.diff(turned[keys]).max() <= 90.0 + 7.2


def test_short_turns_need_no_extra_keys():
    q = _spin_about_z(np.linspace(0, 170, 50))
    assert len(keyplan.split_long_turns([0, 49], q)) == 0


def test_refinement_adds_the_worst_sample_of_each_bad_interval():
    deviation = np.array([0, 0.5, 0.2, 0, 0.05, 0.08, 0, 0.3, 0.9, 0.4, 0])
    keys = np.array([0, 3, 6, 10])
    np.testing.assert_array_equal(keyplan.refinement(keys, deviation, 0.1), [1, 8])
    assert len(keyplan.refinement(keys, deviation, 1.0)) == 0


def test_worst_point():
    assert keyplan.worst_point(np.array([1.0, 1.5, 2.0]), np.array([0.1, 0.7, 0.2])) == (0.7, 1.5)
    assert keyplan.worst_point(np.zeros(0), np.zeros(0)) == (0.0, None)


def test_cumulative_turn_counts_whole_turns():
    q = rotmath.quaternion_continuous(_spin_about_z(np.linspace(0, 1000, 400)))[0]
    assert keyplan.cumulative_turn(q)[-1] == pytest.approx(1000.0)


def test_hermite_handles_reproduce_a_cubic_between_keys():
    def cubic(x):
        return 0.3 * x**3 - x**2 + 2 * x - 1

    def slope(x):
        return 0.9 * x**2 - 2 * x + 2

    frames = np.array([0.0, 1.5, 4.0])
    values = cubic(frames)[:, None]
    left, right = keyplan.hermite_handles(frames, values, slope(frames)[:, None], slope(frames)[:, None])
    # evaluate the Bezier segment 1.5 -> 4.0 by its parameter: x(t) must be linear, y(t) the cubic
    t = np.linspace(0, 1, 11)
    points = [np.array([1.5, values[1, 0]]), right[1, 0], left[2, 0], np.array([4.0, values[2, 0]])]
    bezier = sum(c * p for c, p in zip([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t**2 * (1 - t), t**3],
                                       [p[:, None] for p in points]))
    np.testing.assert_allclose(bezier[0], 1.5 + 2.5 * t, atol=1e-12)
    np.testing.assert_allclose(bezier[1], cubic(bezier[0]), atol=1e-12)


def test_one_sided_slopes_see_a_kink():
    offsets = keyplan.slope_offsets()
    values = np.where(offsets < 0, 2.0 * offsets, -0.5 * offsets)[:, None, None]
    left, right = keyplan.one_sided_slopes(values)
    assert left[0, 0] == pytest.approx(2.0) and right[0, 0] == pytest.approx(-0.5)
