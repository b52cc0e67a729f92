"""Planning of key frames: dense sampling, long turns, adaptive refinement."""

import numpy as np
import pytest

from rotation_doctor.curvemath import keyplan
from rotation_doctor import rotmath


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


def test_one_sided_slopes_see_a_kink():
    offsets = keyplan.slope_offsets()
    values = np.where(offsets < 0, 2.0 * offsets, -0.5 * offsets)[:, None, None]
    left, right = keyplan.one_sided_slopes(values)
    assert left[0, 0] == pytest.approx(2.0) and right[0, 0] == pytest.approx(-0.5)


def test_offset_frames_are_the_float32_frames_blender_evaluates_at():
    frames = np.array([1.0, 1000.0, 1000.5, 12345.0])
    before, after, step_before, step_after = keyplan.offset_frames(frames)
    np.testing.assert_array_equal(before, before.astype(np.float32))
    np.testing.assert_array_equal(after, after.astype(np.float32))
    np.testing.assert_array_equal(step_before, frames - before)
    np.testing.assert_array_equal(step_after, after - frames)
    assert np.all(step_before > 0) and np.all(step_after > 0)
    np.testing.assert_allclose(step_after, keyplan.SLOPE_OFFSET, rtol=0.05)
    assert step_after[3] != keyplan.SLOPE_OFFSET  # rounded far from frame 0: divide by the real step


def test_key_slopes_of_a_smooth_curve_are_one_tangent_close_to_the_true_one():
    def curve(x):
        return np.stack([np.sin(0.3 * x), 0.2 * x**3 - x], axis=-1)

    def slope(x):
        return np.stack([0.3 * np.cos(0.3 * x), 0.6 * x**2 - 1], axis=-1)

    keys = np.array([2.0, 3.5, 7.0, 1000.0])
    before, after, step_before, step_after = keyplan.offset_frames(keys)
    frames = np.unique(np.concatenate([keys, keys - 0.5, keys - 1.0, keys + 0.5, keys + 1.0]))
    bends = keyplan.side_bends(frames, curve(frames), np.searchsorted(frames, keys))
    left, right = keyplan.key_slopes(curve(keys), curve(before), curve(after), step_before, step_after, *bends)
    np.testing.assert_array_equal(left, right)  # smooth: one tangent, so ALIGNED handles stay as written
    # Off by the bends' own error (each measured half a frame from the key): at most
    # step * 0.5 * |f'''| / 2, less than a first-order difference's step * |f''| / 2.
    third_derivative = np.array([0.3**3, 1.2])
    one_sided_error = np.abs((curve(keys) - curve(before)) / step_before[:, None] - slope(keys))
    error = np.abs(left - slope(keys))
    assert np.all(error <= 1.05 * step_after[:, None] * 0.25 * third_derivative + 1e-9)
    assert np.all(error < 0.3 * one_sided_error)


def test_key_slopes_where_the_bend_jumps_are_the_tangent_not_the_central_difference():
    # Two parabolas meeting with one tangent, as Bezier segments meet at a key: the central
    # difference is off by step * (jump of f'') / 4 there; the bend-corrected sides are not.
    def curve(x):
        d = x - 10.0
        return np.where(d < 0, 0.7 * d + 0.4 * d * d, 0.7 * d - 0.3 * d * d)[..., None]

    keys = np.array([10.0])
    before, after, step_before, step_after = keyplan.offset_frames(keys)
    frames = np.array([9.0, 9.5, 10.0, 10.5, 11.0])
    bends = keyplan.side_bends(frames, curve(frames), [2])
    left, right = keyplan.key_slopes(curve(keys), curve(before), curve(after), step_before, step_after, *bends)
    central = (curve(after) - curve(before)) / (step_before + step_after)[:, None]
    assert abs(central[0, 0] - 0.7) > 1e-3
    assert left[0, 0] == right[0, 0] == pytest.approx(0.7, abs=1e-9)


def test_key_slopes_keep_each_side_of_a_kink_to_second_order():
    def curve(x):  # slope 2 before frame 10, -0.5 after, each side bending differently
        d = x - 10.0
        return np.where(d < 0, 2.0 * d + 0.3 * d * d, -0.5 * d - 0.2 * d * d)[..., None]

    keys = np.array([10.0])
    before, after, step_before, step_after = keyplan.offset_frames(keys)
    frames = np.array([9.0, 9.5, 10.0, 10.5, 11.0])
    bends = keyplan.side_bends(frames, curve(frames), [2])
    np.testing.assert_allclose(np.concatenate(bends)[:, 0], [0.6, -0.4])  # each side's own
    left, right = keyplan.key_slopes(curve(keys), curve(before), curve(after), step_before, step_after, *bends)
    # first-order differences would be 0.003 and 0.002 off; corrected by each side's bend
    assert left[0, 0] == pytest.approx(2.0, abs=1e-9) and right[0, 0] == pytest.approx(-0.5, abs=1e-9)


def test_side_bends_of_a_parabola_are_twice_its_leading_coefficient_and_zero_past_the_ends():
    frames = np.array([0.0, 0.5, 1.0, 1.25, 2.0, 3.0])
    track = np.stack([1.5 * frames**2 - frames, -0.25 * frames**2], axis=1)
    before, after = keyplan.side_bends(frames, track, [0, 1, 2, 3, 5])
    np.testing.assert_allclose(before, [[0, 0], [0, 0], [3.0, -0.5], [3.0, -0.5], [3.0, -0.5]], rtol=1e-12)
    np.testing.assert_allclose(after, [[3.0, -0.5], [3.0, -0.5], [3.0, -0.5], [3.0, -0.5], [0, 0]], rtol=1e-12)


def test_bake_frames_are_distinct_float32_numbers_worked_out_in_float64():
    frames = keyplan.bake_frames(np.float32(1.99999), 360.0, 1)
    assert frames[-1] == 360.0 and len(frames) == 359
    assert np.array_equal(frames, frames.astype(np.float32).astype(np.float64))
    assert (np.diff(frames.astype(np.float32)) > 0).all()
    keys = np.array([1.0, 3.0, 5.0])
    np.testing.assert_array_equal(keyplan.bake_frames(1.00002, 5.0, 2, keys), keys)  # snapped onto the keys


def test_slope_offsets_far_from_frame_0_are_steps_float32_can_take():
    frames = np.array([1.0, 1000.0, 262_144.0, 500_000.5, 1_000_000.0])
    before, after, step_before, step_after = keyplan.offset_frames(frames)
    assert (step_before > 0).all() and (step_after > 0).all()
    assert np.array_equal(after, after.astype(np.float32).astype(np.float64))
    offsets = keyplan.slope_offsets(frames)
    assert np.array_equal(frames + offsets, (frames + offsets).astype(np.float32).astype(np.float64))
    assert (np.diff(offsets, axis=0) > 0).all()
    # the one-sided differences are exact on parabolas whatever the steps
    values = (2.0 * offsets + 3.0 * offsets ** 2)[:, :, None]
    left, right = keyplan.one_sided_slopes(values, offsets)
    np.testing.assert_allclose(left, 2.0, rtol=1e-9)
    np.testing.assert_allclose(right, 2.0, rtol=1e-9)


def test_frame_ranges_past_float32_half_frames_or_longer_than_a_run_samples_are_refused_in_words():
    assert keyplan.frame_range_problem(-500_000, 499_999) is None
    assert "beyond frame 8,000,000 from frame 0" in keyplan.frame_range_problem(-2e9, 2e9)
    assert "must be finite" in keyplan.frame_range_problem(0, float("inf"))
    assert keyplan.frame_range_problem(1, 1_500_001, what="its keys", plural=True).startswith(
        "its keys span frames 1 to 1.5e+06 (1,500,000 frames), more than the 1,000,000")
    with pytest.raises(ValueError, match="spans frames 0 to 2e"):
        keyplan.validate_frame_range((0, 2e6))
    keyplan.validate_frame_range(None)
    keyplan.validate_frame_range((5, 5))  # one frame is a range
    with pytest.raises(ValueError, match="must not end before it starts, got 30 to 20"):
        keyplan.validate_frame_range((30, 20))
    with pytest.raises(ValueError, match="must start before it ends, got 5 to 5"):
        keyplan.validate_frame_range((5, 5), one_frame=False)  # an edit between frames needs two
    with pytest.raises(ValueError, match="must not end before it starts"):
        keyplan.validate_frame_range((30, 20), one_frame=False)


def _hermite_track(frames, key_frames, values, slopes):
    """Cubic Hermite segments through (key_frames, values) with `slopes` at the keys, sampled at frames."""
    segment = np.clip(np.searchsorted(key_frames, frames, side="right") - 1, 0, len(key_frames) - 2)
    gap = key_frames[segment + 1] - key_frames[segment]
    t = ((frames - key_frames[segment]) / gap)[:, None]
    h00, h01, h10, h11 = 2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, t**3 - 2 * t**2 + t, t**3 - t**2
    return (h00 * values[segment] + h01 * values[segment + 1]
            + gap[:, None] * (h10 * slopes[segment] + h11 * slopes[segment + 1]))


def test_fitted_slopes_recover_the_slopes_of_a_track_made_of_hermite_segments():
    rng = np.random.default_rng(4)
    frames = np.arange(0.0, 60.25, 0.25)
    key_index = np.array([0, 9, 30, 31, 57, 120, 160, 200, 240])  # (one segment with no sample inside)
    values, slopes = rng.normal(size=(len(key_index), 3)), rng.normal(size=(len(key_index), 3))
    track = _hermite_track(frames, frames[key_index], values, slopes)
    smooth = np.ones_like(slopes, dtype=bool)
    # The track's own slopes are where the fit rests: the keys' values and slopes give the track back.
    left, right, curves = keyplan.fitted_track(frames, key_index, track, slopes, slopes, smooth)
    np.testing.assert_allclose(left, slopes, atol=1e-9)
    np.testing.assert_allclose(right, slopes, atol=1e-9)
    np.testing.assert_allclose(curves, track, atol=1e-9)
    # From a poor guess, the samples decide (the ridge towards the guess weighs a thousandth).
    wrong = slopes + rng.normal(size=slopes.shape)
    left, right, curves = keyplan.fitted_track(frames, key_index, track, wrong, wrong, smooth)
    sampled = [0, 1, 4, 5, 6, 7, 8]  # (keys 2 and 3 bound the segment without samples: the guess stays there)
    np.testing.assert_allclose(right[sampled[:-1]], slopes[sampled[:-1]], atol=0.03)
    np.testing.assert_allclose(left[sampled[1:]], slopes[sampled[1:]], atol=0.03)
    np.testing.assert_allclose(curves[120:], track[120:], atol=0.05)


@pytest.mark.parametrize("block_rows", [1, 5, 37])
def test_fitted_track_does_not_depend_on_its_blocks(monkeypatch, block_rows):
    rng = np.random.default_rng(block_rows)
    frames = np.unique(np.round(rng.uniform(0.0, 80.0, 400), 2))
    key_index = np.unique(np.concatenate([[3, len(frames) - 5], rng.choice(len(frames), 40)]))
    track = np.cumsum(rng.normal(size=(len(frames), 4)), axis=0)
    left, right = rng.normal(size=(2, len(key_index), 4))
    smooth = rng.random((len(key_index), 4)) < 0.5
    constant = rng.random(len(key_index)) < 0.2
    whole = keyplan.fitted_track(frames, key_index, track, left, right, smooth, constant=constant,
                                 linear_extrapolation=True)
    monkeypatch.setattr(keyplan, "_FIT_BLOCK_ROWS", block_rows)
    blocked = keyplan.fitted_track(frames, key_index, track, left, right, smooth, constant=constant,
                                   linear_extrapolation=True)
    for expected, got in zip(whole, blocked):
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(blocked[2][key_index], track[key_index])  # keys exactly
    holds = np.flatnonzero(constant[:-1])
    for k in holds:  # a CONSTANT key holds its value up to (not at) the next key
        np.testing.assert_array_equal(blocked[2][key_index[k]:key_index[k + 1]], track[key_index[k]][None].repeat(
            key_index[k + 1] - key_index[k], axis=0))


def test_track_derivative_is_exact_on_a_parabola_and_second_order_on_a_cubic():
    frames = np.array([0.0, 0.25, 0.5, 1.0, 1.1, 2.0, 2.25])
    parabola = np.stack([3.0 * frames**2 - frames + 2.0, -0.5 * frames**2], axis=1)
    derivative = keyplan.track_derivative(frames, parabola)
    np.testing.assert_allclose(derivative[1:-1], np.stack([6.0 * frames - 1.0, -frames], axis=1)[1:-1], atol=1e-12)
    np.testing.assert_allclose(derivative[[0, -1]], [(parabola[1] - parabola[0]) / 0.25,
                                                     (parabola[-1] - parabola[-2]) / 0.25])  # the end chords
    for step in (0.5, 0.25, 0.125):  # a cubic: the error shrinks with the square of the step
        x = np.arange(0.0, 4.0 + step, step)
        error = np.abs(keyplan.track_derivative(x, (x**3)[:, None])[1:-1, 0] - 3.0 * x[1:-1]**2).max()
        assert error == pytest.approx(step**2, rel=1e-9)  # h0 = h1 = h: f''' h^2 / 6 = h^2


def test_a_kink_is_halved_in_on_and_a_smooth_turn_is_left_alone():
    frames = np.arange(0.0, 20.0)
    kinked = np.where(frames < 10.3, 3.0 * frames, 30.9 + 0.2 * (frames - 10.3))  # 3 then 0.2 degrees a frame
    refined = keyplan.refined_at_kinks(frames, _spin_about_z(kinked), 0.025)
    assert set(refined) - set(frames) == {8.5, 9.5, 10.5, 11.5, 12.5}  # around the samples next to it
    smooth = 0.3 * frames ** 2  # up to 11 degrees a frame, evenly accelerating
    np.testing.assert_array_equal(keyplan.refined_at_kinks(frames, _spin_about_z(smooth), 0.025), frames)


def test_midpoints_follow_a_smooth_motion_by_its_cubic():
    frames = np.arange(0.0, 20.0)
    turn = 0.3 * frames ** 2 + 10.0 * np.sin(0.5 * frames)
    all_frames, q, is_sample = keyplan.with_midpoints(frames, _spin_about_z(turn))
    np.testing.assert_array_equal(all_frames[is_sample], frames)
    middle = all_frames[~is_sample]
    truth = _spin_about_z(0.3 * middle ** 2 + 10.0 * np.sin(0.5 * middle))
    assert rotmath.angle_between(truth, q[~is_sample]).max() < 0.05


def test_a_half_turn_between_two_samples_is_found_where_a_parabola_misses_its_cusp():
    # before turns about X at 18 degrees a frame, after stands still: half a turn apart at frame 10.135,
    frames = np.arange(0.0, 20.0, 0.25) + 0.01
    half = np.radians(18.0 * (frames - 0.135)) / 2.0  # (between the samples at 10.01 and 10.26)
    before = np.stack([np.cos(half), np.sin(half), np.zeros_like(half), np.zeros_like(half)], axis=-1)
    after = np.tile([1.0, 0.0, 0.0, 0.0], (len(frames), 1))
    angle = np.degrees(2.0 * np.arccos(np.clip(np.abs(before @ after[0]), 0.0, 1.0)))
    envelope = keyplan.deviation_envelope(frames, angle)
    assert envelope.max() < 179.0  # the parabola through the samples around the cusp falls short
    raised = keyplan.with_half_turns(envelope, before, after)
    assert raised.max() == 180.0 and np.count_nonzero(raised != envelope) == 1
    # an estimate off its track, and a jump from q to -q (one rotation), are no half turn
    assert keyplan.with_half_turns(envelope, before, after, trusted=frames < 9.0).max() == envelope.max()
    jump = np.where((frames > 5.0)[:, None], -after, after)
    still = np.zeros(len(frames))
    assert keyplan.with_half_turns(still, after, jump).max() == 0.0


def test_samples_one_float32_step_apart_get_no_midpoint_and_the_frames_stay_increasing():
    """A jump of the motion is sampled down to neighbouring float32 frames: nothing plays between them."""
    jump_at = np.float64(np.float32(52.7675))
    next_frame = np.float64(np.nextafter(np.float32(jump_at), np.float32(60.0)))
    frames = np.array([50.0, 51.0, 52.0, jump_at, next_frame, 53.0, 54.0])
    turn = np.where(frames > jump_at, 60.0, 0.0) + frames
    all_frames, q, is_sample = keyplan.with_midpoints(frames, _spin_about_z(turn))
    assert np.all(np.diff(all_frames) > 0)
    np.testing.assert_array_equal(all_frames[is_sample], frames)
    assert np.count_nonzero(~is_sample) == len(frames) - 2  # every interval's but the jump's
    np.testing.assert_array_equal(q[is_sample], _spin_about_z(turn))
