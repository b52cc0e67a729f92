"""Diagnostics: gimbal-lock regions, quaternion sign flips, Euler wraps and branch flips, order ranking."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from euler_tracks import continuous_other_branch
from oracle import EULER_ORDERS, random_rotations, values_in_mode
from rotation_doctor import rotmath

orders = st.sampled_from(EULER_ORDERS)
TURN = 2 * np.pi


def _smooth_track(order, count, seed, middle_swing_deg=75.0):
    """A continuous Euler track (no wraps, no branch flips): small steps, extra turns on the outer axes."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, count)
    (first, middle, last), _ = rotmath.euler_axes(order)
    euler = np.zeros((count, 3))
    euler[:, first] = TURN * rng.uniform(-2, 2) * t + rng.uniform(-1, 1) * np.sin(5 * t)
    euler[:, middle] = np.radians(middle_swing_deg) * np.sin(3 * t + rng.uniform(0, 6))
    euler[:, last] = TURN * rng.uniform(-2, 2) * t + rng.uniform(-1, 1) * np.cos(4 * t)
    return euler


def _inject(track, order, wraps=(), branch_flips=()):
    """Wraps (index, channel, turns) and branch flips (start, end) injected from their index on."""
    broken = track.copy()
    for index, channel, turns in wraps:
        broken[index:, channel] += TURN * turns
    for start, end in branch_flips:
        broken[start:end] = continuous_other_branch(broken[start:end], order)
    return broken


def _same_rotations(a, b, order, atol=1e-9):
    np.testing.assert_allclose(rotmath.euler_to_matrix(a, order), rotmath.euler_to_matrix(b, order), atol=atol)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_every_injected_wrap_and_branch_flip_is_found_at_its_index_and_nothing_else(order):
    track = _smooth_track(order, 400, seed=EULER_ORDERS.index(order))
    (first, middle, last), _ = rotmath.euler_axes(order)
    wraps = [(40, first, 1), (90, middle, -1), (150, last, 2), (151, first, -3)]
    flips = [(220, 260), (300, 400)]  # back to the stored branch at 260; the second runs to the end
    broken = _inject(track, order, wraps, flips)
    _same_rotations(broken, track, order)

    found = rotmath.euler_discontinuities(broken, order)
    flagged_flips = sorted(set(found.index[found.branch_flip].tolist()))
    assert flagged_flips == [220, 260, 300]
    assert rotmath.euler_branch_flips(broken, order).nonzero()[0].tolist() == [220, 260, 300]
    # a branch flip changes every channel (the middle one too, away from lock)
    for index in flagged_flips:
        assert sorted(found.channel[found.index == index].tolist()) == [0, 1, 2]
    pure_wraps = sorted(zip(found.index[~found.branch_flip].tolist(), found.channel[~found.branch_flip].tolist()))
    assert pure_wraps == sorted((index, channel) for index, channel, _ in wraps)
    for index, channel, turns in wraps:
        jump = found.jump_deg[(found.index == index) & (found.channel == channel)][0]
        assert jump == pytest.approx(360 * turns, abs=10)  # the injected turns plus one small step


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_the_filter_removes_them_all_and_keeps_every_rotation(order):
    track = _smooth_track(order, 300, seed=10 + EULER_ORDERS.index(order))
    (first, _, last), _ = rotmath.euler_axes(order)
    broken = _inject(track, order, wraps=[(30, first, -1), (31, last, 1)], branch_flips=[(100, 180), (250, 300)])
    filtered = rotmath.euler_filtered(broken, order)
    np.testing.assert_allclose(filtered, track, atol=1e-9)  # the first sample leads: the original comes back
    found = rotmath.euler_discontinuities(filtered, order)
    assert found.index.size == 0


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_clean_tracks_have_no_findings_and_pass_the_filter_bit_for_bit(order):
    track = _smooth_track(order, 500, seed=20 + EULER_ORDERS.index(order), middle_swing_deg=88.0)
    assert rotmath.euler_discontinuities(track, order).index.size == 0
    assert not rotmath.euler_wraps(track).any()
    np.testing.assert_array_equal(rotmath.euler_filtered(track, order), track)


def test_a_big_move_between_sparse_keys_is_not_called_a_branch_flip():
    # 100 degrees summed over the channels between two keys: neither branch is clearly right.
    euler = np.radians([[0.0, 0.0, 0.0], [50.0, 30.0, 20.0]])
    assert not rotmath.euler_branch_flips(euler, "XYZ").any()
    # The other branch of a nearby triple is a flip: 180 + (180 - 2 * 30) + 180 degrees away.
    near = np.radians([10.0, 30.0, -5.0])
    flipped = np.stack([np.zeros(3), rotmath.euler_other_branch(near, "XYZ")])
    assert rotmath.euler_branch_flips(flipped, "XYZ").tolist() == [False, True]


def _explicit_branch_flips(euler, order):
    """The definition, literally: other branch's summed wrapped step smaller by more than 180 degrees."""
    def summed(a, b):
        d = b - a
        return np.abs(d - TURN * np.round(d / TURN)).sum(axis=-1)
    previous, current = euler[:-1], euler[1:]
    own = summed(previous, current)
    other = summed(previous, rotmath.euler_other_branch(current, order))
    return np.concatenate([[False], other < own - np.pi])


@settings(max_examples=80, deadline=None)
@given(order=orders, seed=st.integers(0, 2**32 - 1), count=st.integers(2, 80), step_deg=st.floats(1.0, 150.0))
def test_branch_flips_follow_their_definition_and_the_filter_leaves_none(order, seed, count, step_deg):
    rng = np.random.default_rng(seed)
    euler = np.cumsum(rng.normal(scale=np.radians(step_deg), size=(count, 3)), axis=0)
    # principal values and random extra turns: as messy as stored keys get
    euler = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(euler, order), order)
    euler += TURN * rng.integers(-2, 3, size=euler.shape)
    flags = rotmath.euler_branch_flips(euler, order)
    explicit = _explicit_branch_flips(euler, order)
    np.testing.assert_array_equal(flags, explicit)
    filtered = rotmath.euler_filtered(euler, order)
    _same_rotations(filtered, euler, order, atol=1e-8)
    assert np.abs(np.diff(filtered, axis=0)).max(initial=0) <= np.pi + 1e-9
    assert not rotmath.euler_branch_flips(filtered, order).any()
    assert rotmath.euler_discontinuities(filtered, order).index.size == 0
    np.testing.assert_array_equal(filtered[0], euler[0])


# --- a jump with the keys' frames: discontinuity or deliberate turn --------------------------------

def test_a_whole_turn_between_two_keys_100_frames_apart_is_motion_and_stays():
    turn = np.radians([[0.0, 0.0, 0.0], [0.0, 0.0, 360.0]])
    frames = [1.0, 101.0]
    assert rotmath.euler_discontinuities(turn, "XYZ", frames).index.size == 0
    assert not rotmath.euler_wraps(turn, frames).any()
    np.testing.assert_array_equal(rotmath.euler_filtered(turn, "XYZ", frames), turn)  # 360 degrees of travel kept
    # Without frames the two samples are taken for a dense track: there the jump is a wrap.
    assert rotmath.euler_discontinuities(turn, "XYZ").index.tolist() == [1]


def test_a_turn_between_holds_over_many_frames_stays_and_one_between_frames_does_not():
    held_turn = np.radians([[0, 0, 0], [0, 0, 0], [0, 0, 360], [0, 0, 360]])
    assert rotmath.euler_discontinuities(held_turn, "ZXY", [1, 11, 21, 31]).index.size == 0
    # The same values one frame apart: 360 degrees in a frame is a wrap (a bake flickering at 180).
    found = rotmath.euler_discontinuities(held_turn, "ZXY", [1, 2, 3, 4])
    assert (found.index.tolist(), found.channel.tolist()) == ([2], [2])
    np.testing.assert_allclose(rotmath.euler_filtered(held_turn, "ZXY", [1, 2, 3, 4]), 0.0, atol=1e-12)
    # The floor between the two: a whole turn is motion from 360 / WRAP_MIN_SPEED_DEG frames on.
    frames_for_a_turn = 360.0 / rotmath.WRAP_MIN_SPEED_DEG
    assert rotmath.euler_wraps(held_turn, [1, 2, 2 + frames_for_a_turn, 3 + frames_for_a_turn]).sum() == 0
    assert rotmath.euler_wraps(held_turn, [1, 2, 1.9 + frames_for_a_turn, 3 + frames_for_a_turn]).sum() == 1


def test_a_jump_between_sparse_keys_many_times_faster_than_the_steady_motion_around_it_is_a_wrap():
    # 120, 170, -170, -140 degrees at frames 1, 30, 50, 80: about 1.5 degrees a frame, and -340 over 20
    # frames (17 a frame) where the short way (+20) goes on at the same speed.
    track = np.zeros((4, 3))
    track[:, 2] = np.radians([120.0, 170.0, -170.0, -140.0])
    frames = [1.0, 30.0, 50.0, 80.0]
    found = rotmath.euler_discontinuities(track, "XYZ", frames)
    assert (found.index.tolist(), found.channel.tolist()) == ([2], [2])
    np.testing.assert_allclose(np.degrees(rotmath.euler_filtered(track, "XYZ", frames)[:, 2]), [120, 170, 190, 220])


def test_a_whole_turn_over_100_frames_stays_between_keys_that_move_slowly_too():
    track = np.zeros((4, 3))
    track[:, 0] = np.radians([0.0, 5.0, 365.0, 370.0])  # 0.5 degrees a frame, 3.6 in the turn
    frames = [1.0, 11.0, 111.0, 121.0]
    assert 360.0 / 100.0 <= rotmath.TURN_SPEED_DEG
    assert rotmath.euler_discontinuities(track, "XYZ", frames).index.size == 0
    np.testing.assert_array_equal(rotmath.euler_filtered(track, "XYZ", frames), track)


@pytest.mark.parametrize("key_spacing", [1.0, 0.25, 2.0])
def test_a_wrap_between_frames_of_dense_keys_is_still_found_and_fixed(key_spacing):
    degrees = np.linspace(150.0, 210.0, 31)  # 2 degrees a key, wrapped into [-180, 180] at key 16
    wrapped = np.where(degrees > 180.0, degrees - 360.0, degrees)
    track = np.zeros((31, 3))
    track[:, 0] = np.radians(wrapped)
    frames = 1.0 + key_spacing * np.arange(31)
    found = rotmath.euler_discontinuities(track, "XYZ", frames)
    assert (found.index.tolist(), found.channel.tolist()) == ([16], [0])
    assert found.jump_deg[0] == pytest.approx(-358.0)
    np.testing.assert_allclose(np.degrees(rotmath.euler_filtered(track, "XYZ", frames)[:, 0]), degrees, atol=1e-9)


def test_a_fast_spin_keeps_its_steps_beyond_180_degrees_where_they_agree_with_its_neighbours():
    # 100 degrees a frame, and one frame of 200: the short way (-160) would turn the spin round.
    z = np.cumsum([0.0, 100, 100, 100, 200, 100, 100])
    track = np.radians(np.stack([np.zeros(7), np.zeros(7), z], axis=1))
    frames = np.arange(7.0)
    assert rotmath.euler_discontinuities(track, "XYZ", frames).index.size == 0
    np.testing.assert_array_equal(rotmath.euler_filtered(track, "XYZ", frames), track)


def test_a_single_key_off_by_a_whole_turn_in_dense_keys_is_put_back():
    track = np.zeros((9, 3))
    track[:, 1] = np.radians(np.linspace(0.0, 16.0, 9))
    spiked = track.copy()
    spiked[4, 1] += TURN
    frames = np.arange(9.0)
    assert rotmath.euler_discontinuities(spiked, "YXZ", frames).index.tolist() == [4, 5]
    np.testing.assert_allclose(rotmath.euler_filtered(spiked, "YXZ", frames), track, atol=1e-12)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_injected_wraps_and_branch_flips_of_a_track_keyed_every_frame_are_found_with_its_frames(order):
    track = _smooth_track(order, 400, seed=EULER_ORDERS.index(order))
    (first, middle, last), _ = rotmath.euler_axes(order)
    broken = _inject(track, order, [(40, first, 1), (90, middle, -1), (150, last, 2), (151, first, -3)],
                     [(220, 260), (300, 400)])
    frames = 1.0 + np.arange(400)
    with_frames, without = (rotmath.euler_discontinuities(broken, order, f) for f in (frames, None))
    for part in range(4):
        np.testing.assert_array_equal(with_frames[part], without[part])
    np.testing.assert_allclose(rotmath.euler_filtered(broken, order, frames), track, atol=1e-9)
    np.testing.assert_array_equal(rotmath.euler_branch_flips(broken, order, frames),
                                  rotmath.euler_branch_flips(broken, order))


def test_a_branch_flip_between_sparse_keys_is_motion_and_one_between_frames_is_not():
    near = np.radians([10.0, 30.0, -5.0])
    flipped = np.stack([np.zeros(3), rotmath.euler_other_branch(near, "XYZ")])
    assert rotmath.euler_branch_flips(flipped, "XYZ", [1.0, 2.0]).tolist() == [False, True]
    assert rotmath.euler_branch_flips(flipped, "XYZ", [1.0, 101.0]).tolist() == [False, False]
    np.testing.assert_array_equal(rotmath.euler_filtered(flipped, "XYZ", [1.0, 101.0]), flipped)
    _same_rotations(rotmath.euler_filtered(flipped, "XYZ", [1.0, 2.0]), flipped, "XYZ")


def test_frames_may_be_shared_by_a_batch_of_tracks():
    turn = np.radians([[0.0, 0.0, 0.0], [0.0, 0.0, 360.0]])
    batch = np.stack([turn, turn[:, ::-1]], axis=1)  # (2 samples, 2 tracks, 3)
    assert not rotmath.euler_wraps(batch, [1.0, 101.0]).any()
    assert rotmath.euler_wraps(batch, [[1.0, 1.0], [101.0, 2.0]])[1].tolist() == [[False] * 3, [True, False, False]]
    np.testing.assert_array_equal(rotmath.euler_filtered(batch, "XYZ", [1.0, 101.0]), batch)


@st.composite
def random_keys(draw):
    """(order, Euler keys (N, 3), their frames): principal values of a random walk plus random extra
    turns, keys a quarter frame to 20 frames apart."""
    order, seed = draw(orders), draw(st.integers(0, 2**32 - 1))
    count, step_deg = draw(st.integers(2, 60)), draw(st.floats(1.0, 150.0))
    spacing = draw(st.sampled_from([0.25, 1.0, 3.0, 20.0]))
    rng = np.random.default_rng(seed)
    euler = np.cumsum(rng.normal(scale=np.radians(step_deg), size=(count, 3)), axis=0)
    euler = rotmath.quaternion_to_euler(rotmath.euler_to_quaternion(euler, order), order)
    euler += TURN * rng.integers(-2, 3, size=euler.shape)
    return order, euler, np.cumsum(rng.uniform(0.5, 1.5, size=count) * spacing)


def with_random_keys(test):
    return settings(max_examples=80, deadline=None)(given(keys=random_keys())(test))


@with_random_keys
def test_with_frames_the_filter_keeps_every_rotation_and_leaves_nothing_the_test_would_report(keys):
    order, euler, frames = keys
    filtered = rotmath.euler_filtered(euler, order, frames)
    _same_rotations(filtered, euler, order, atol=1e-8)
    np.testing.assert_array_equal(filtered[0], euler[0])
    assert rotmath.euler_discontinuities(filtered, order, frames).index.size == 0
    assert not rotmath.euler_branch_flips(filtered, order, frames).any()


@with_random_keys
def test_with_frames_the_discontinuities_reported_are_exactly_what_the_filter_changes(keys):
    order, euler, frames = keys
    found = rotmath.euler_discontinuities(euler, order, frames)
    flips = rotmath.euler_branch_flips(euler, order, frames)
    assert sorted(set(found.index[found.branch_flip].tolist())) == np.flatnonzero(flips).tolist()
    # Away from flips, the filter moves a step by whole turns exactly on the channels reported as wraps
    # (a change of branch before the step keeps the size of its steps).
    filtered = rotmath.euler_filtered(euler, order, frames)
    turned = np.abs(np.abs(np.diff(filtered, axis=0)) - np.abs(np.diff(euler, axis=0))) > 1e-6
    turned[flips[1:]] = False
    wraps = ~found.branch_flip
    assert sorted(zip((found.index[wraps] - 1).tolist(), found.channel[wraps].tolist())) == \
        sorted(zip(*(part.tolist() for part in np.nonzero(turned))))


def test_quaternion_sign_flips_are_found_where_injected_and_negating_fixes_them():
    rng = np.random.default_rng(3)
    euler = np.cumsum(rng.normal(scale=0.05, size=(500, 3)), axis=0)
    q = rotmath.continuous_track(rotmath.euler_to_quaternion(euler, "XYZ"), "QUATERNION")
    assert not rotmath.quaternion_sign_flips(q).any()
    broken = q.copy()
    for index in (17, 18, 200, 333):
        broken[index:] *= -1
    broken *= rng.uniform(0.5, 2.0, size=(500, 1))  # stored quaternions need not be unit
    flips = rotmath.quaternion_sign_flips(broken)
    assert np.flatnonzero(flips).tolist() == [17, 18, 200, 333]
    fixed = np.where((np.cumsum(flips) % 2 == 1)[:, None], -broken, broken)
    assert not rotmath.quaternion_sign_flips(fixed).any()
    np.testing.assert_allclose(rotmath.angle_between(fixed, q), 0, atol=1e-6)


def test_quaternion_sign_flips_work_on_batches_of_tracks():
    q = np.tile([1.0, 0.0, 0.0, 0.0], (6, 2, 1))
    q[3:, 1] *= -1
    assert np.argwhere(rotmath.quaternion_sign_flips(q)).tolist() == [[3, 1]]


def test_gimbal_regions_are_runs_with_their_worst_frame():
    margin = np.array([50, 8, 3, 9, 40, 2, 2, 50, 1.0, 10.0])
    regions = rotmath.gimbal_regions(margin, 10)
    assert regions.start.tolist() == [1, 5, 8]
    assert regions.end.tolist() == [3, 6, 9]
    assert regions.peak.tolist() == [2, 5, 8]  # the first of equal minima
    assert regions.min_margin_deg.tolist() == [3, 2, 1]
    empty = rotmath.gimbal_regions(np.full(5, 45.0), 10)
    assert empty.start.size == 0 and empty.min_margin_deg.size == 0


def test_gimbal_regions_never_cross_from_one_track_into_the_next():
    margin = np.array([1.0, 2.0, 3.0, 1.5, 60.0, 0.5])
    regions = rotmath.gimbal_regions(margin, 10, segment_starts=[0, 2, 5])
    assert regions.start.tolist() == [0, 2, 5]
    assert regions.end.tolist() == [1, 3, 5]
    assert regions.segment.tolist() == [0, 1, 2]
    assert regions.peak.tolist() == [0, 3, 5]


def _loop_regions(margin, threshold):
    regions, start = [], None
    for index, value in enumerate(margin):
        if value <= threshold and start is None:
            start = index
        if start is not None and (value > threshold or index == len(margin) - 1):
            end = index if value <= threshold else index - 1
            peak = start + int(np.argmin(margin[start:end + 1]))
            regions.append((start, end, peak, margin[peak]))
            start = None
    return regions


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(1, 200), threshold=st.floats(0, 90))
def test_gimbal_regions_agree_with_a_plain_loop(seed, count, threshold):
    margin = np.round(np.random.default_rng(seed).uniform(0, 90, count), 1)
    regions = rotmath.gimbal_regions(margin, threshold)
    assert list(zip(*(part.tolist() for part in regions[:4]))) == _loop_regions(margin, threshold)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_a_sample_exactly_at_the_threshold_is_in_lock(order):
    """The threshold is inclusive (margin <= threshold): drawn from the samples' own margins, each such
    threshold puts its sample inside a region, and a hair less leaves it out."""
    q = values_in_mode(random_rotations(300, 11), "QUATERNION")
    margin = rotmath.gimbal_margins_by_order(q, (order,))[0]
    for threshold in np.sort(margin)[[0, 5, 40, 150]]:
        for limit, inside in ((threshold, margin <= threshold), (np.nextafter(threshold, 0.0), margin < threshold)):
            found = rotmath.gimbal_analysis(q, limit, region_orders=[order])
            members = np.zeros(len(q), dtype=bool)
            for start, end in zip(found.regions.start.tolist(), found.regions.end.tolist()):
                members[start:end + 1] = True
            assert members.tolist() == inside.tolist()


def test_margins_of_every_order_match_the_euler_decomposition():
    rng = np.random.default_rng(4)
    q = rotmath.euler_to_quaternion(rng.uniform(-4, 4, size=(2000, 3)), "XYZ") * rng.uniform(0.3, 3, (2000, 1))
    expected = np.stack([rotmath.gimbal_margin_of_quaternion(q, order) for order in EULER_ORDERS])
    np.testing.assert_allclose(rotmath.gimbal_margins_by_order(q), expected, atol=1e-9)
    # exactly at lock the margin is zero
    locked = rotmath.euler_to_quaternion(np.radians([[90.0, 30.0, -20.0]]), "ZXY")  # X is its middle axis
    assert rotmath.gimbal_margins_by_order(locked, ("ZXY",))[0, 0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_a_motion_through_lock_in_one_order_gets_regions_and_loses_the_ranking(order):
    frames = 240
    t = np.linspace(0, 1, frames)
    (first, middle, last), _ = rotmath.euler_axes(order)
    euler = np.zeros((frames, 3))
    euler[:, first] = 0.8 * np.sin(4 * t)
    euler[:, middle] = np.radians(60 + 27 * np.sin(np.pi * t))  # peaks at 87 degrees: 3 from lock
    euler[:, last] = 0.5 * t
    q = rotmath.euler_to_quaternion(euler, order)
    ranking = rotmath.rank_euler_orders(q, 10.0)
    row = EULER_ORDERS.index(order)
    margins = 90 - np.degrees(euler[:, middle])
    assert ranking.worst_margin_deg[row] == pytest.approx(margins.min(), abs=1e-6)
    assert margins.min() == pytest.approx(3.0, abs=1e-3)
    assert ranking.samples_in_lock[row] == np.count_nonzero(margins <= 10)
    assert EULER_ORDERS[int(ranking.best)] != order
    assert ranking.worst_margin_deg[int(ranking.best)] == ranking.worst_margin_deg.max()

    found = rotmath.gimbal_analysis(q, 10.0, region_orders=[order])
    assert found.regions.start.size == 1
    inside = np.flatnonzero(margins <= 10)
    assert (found.regions.start[0], found.regions.end[0]) == (inside[0], inside[-1])
    assert found.regions.min_margin_deg[0] == pytest.approx(margins.min(), abs=1e-6)
    assert found.regions.peak[0] == np.argmin(margins)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), threshold=st.floats(0.5, 45.0), region_order=orders)
def test_gimbal_analysis_of_many_tracks_equals_each_track_on_its_own(seed, threshold, region_order):
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, 60, size=rng.integers(1, 6))
    tracks = [rotmath.euler_to_quaternion(np.cumsum(rng.normal(scale=0.3, size=(n, 3)), axis=0), "XYZ")
              for n in lengths]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    found = rotmath.gimbal_analysis(np.concatenate(tracks), threshold, starts, [region_order] * len(tracks))
    for number, q in enumerate(tracks):
        margins = np.stack([rotmath.gimbal_margin_of_quaternion(q, order) for order in EULER_ORDERS])
        np.testing.assert_allclose(found.worst_margin_deg[:, number], margins.min(axis=1), atol=1e-6)
        own = margins[EULER_ORDERS.index(region_order)]
        clear = np.abs(own - threshold) > 1e-6  # float noise decides exactly at the threshold
        if clear.all():
            assert found.samples_in_lock[EULER_ORDERS.index(region_order), number] == np.count_nonzero(own <= threshold)
            mine = found.regions.segment == number
            expected = _loop_regions(own, threshold)
            assert (found.regions.start[mine] - starts[number]).tolist() == [r[0] for r in expected]
            assert (found.regions.end[mine] - starts[number]).tolist() == [r[1] for r in expected]
            np.testing.assert_allclose(found.regions.min_margin_deg[mine], [r[3] for r in expected], atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), threshold=st.floats(0.5, 45.0), order=orders)
def test_gimbal_analysis_of_euler_angles_is_that_of_their_quaternions_bit_for_bit(seed, threshold, order):
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, 60, size=rng.integers(1, 6))
    euler = np.cumsum(rng.normal(scale=0.3, size=(int(lengths.sum()), 3)), axis=0)
    euler[::5, rng.integers(3)] = np.pi / 2 + rng.normal(scale=0.05, size=euler[::5].shape[0])  # near lock
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    region_orders = [EULER_ORDERS[n % 6] for n in range(lengths.size)]
    of_euler = rotmath.gimbal_analysis(euler, threshold, starts, region_orders, mode=order)
    of_quaternions = rotmath.gimbal_analysis(rotmath.euler_to_quaternion(euler, order), threshold, starts,
                                             region_orders)
    for name in ("worst_margin_deg", "samples_in_lock", "best"):
        np.testing.assert_array_equal(getattr(of_euler, name), getattr(of_quaternions, name))
    for name in rotmath.GimbalRegions._fields:
        np.testing.assert_array_equal(getattr(of_euler.regions, name), getattr(of_quaternions.regions, name))


def test_ties_go_to_more_margin_then_fewer_frames_then_the_first_order():
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (10, 1))
    ranking = rotmath.rank_euler_orders(identity, 10)
    assert ranking.worst_margin_deg.tolist() == pytest.approx([90.0] * 6)
    assert int(ranking.best) == 0  # all equal: XYZ, the first
    worst = np.array([[50.0, 50.0 + 1e-9, 49.0, 50.0, 10.0, 50.0]]).T
    in_lock = np.array([[3, 5, 0, 2, 0, 2]]).T
    assert rotmath.best_euler_order(worst, in_lock).tolist() == [3]  # 50 ~ 50 + 1e-9; fewest frames; first


@pytest.mark.parametrize("call, message", [
    (lambda: rotmath.gimbal_regions(np.zeros((2, 2)), 10), "shape"),
    (lambda: rotmath.gimbal_regions([1.0, np.nan], 10), "NaN"),
    (lambda: rotmath.gimbal_regions([1.0], 95), "between 0 and 90"),
    (lambda: rotmath.gimbal_regions([1.0, 2.0], 10, segment_starts=[1]), "segment starts"),
    (lambda: rotmath.quaternion_sign_flips(np.ones(4)), "shape"),
    (lambda: rotmath.quaternion_sign_flips(np.ones((3, 3))), "shape"),
    (lambda: rotmath.euler_discontinuities(np.zeros((3, 2, 3)), "XYZ"), "one track"),
    (lambda: rotmath.euler_discontinuities(np.zeros((3, 3)), "XYY"), "unknown Euler order"),
    (lambda: rotmath.euler_filtered(np.zeros(3), "XYZ"), "shape"),
    (lambda: rotmath.euler_branch_flips([[0, 0, np.inf], [0, 0, 0]], "XYZ"), "NaN or infinity"),
    (lambda: rotmath.euler_filtered(np.zeros((3, 3)), "XYZ", frames=[1, 2]), "frames of an Euler track"),
    (lambda: rotmath.euler_discontinuities(np.zeros((3, 3)), "XYZ", frames=[1, 3, 3]), "strictly increasing"),
    (lambda: rotmath.euler_wraps(np.zeros((2, 3)), frames=[1, np.nan]), "frames contain NaN"),
    (lambda: rotmath.gimbal_margins_by_order(np.zeros((2, 4))), "zero quaternion"),
    (lambda: rotmath.rank_euler_orders(np.zeros((0, 4)), 10), "N >= 1"),
    (lambda: rotmath.gimbal_analysis(np.ones((3, 4)), 10, [0], ["XYZ", "XYZ"]), "region orders"),
    (lambda: rotmath.gimbal_analysis(np.ones((3, 4)), 10, mode="XYZ"), "shape"),
    (lambda: rotmath.gimbal_analysis([[0, 0, np.nan]], 10, mode="ZYX"), "NaN or infinity"),
    (lambda: rotmath.gimbal_analysis(np.ones((3, 3)), 10, mode="AXIS_ANGLE"), "unknown Euler order"),
    (lambda: rotmath.gimbal_analysis(np.zeros((0, 3)), 10, mode="XYZ"), "N >= 1"),
    (lambda: rotmath.best_euler_order(np.zeros(5), np.zeros(5)), "shape"),
])
def test_bad_input_is_refused_with_a_message_that_names_the_problem(call, message):
    with pytest.raises(ValueError, match=message):
        call()
