"""The pure numpy F-curve evaluator, on curves worked out by hand (no Blender here).

Agreement with Blender's own ``FCurve.evaluate`` on random curves is tested in
tests/blender/test_animio.py; these tests pin down each rule of the port on its own.
"""

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from rotation_doctor.curvemath import _bezier, curve_eval
from rotation_doctor.curvemath.curve_eval import (BEZIER, CONSTANT, INTERPOLATION_VALUES, LINEAR, CurveKeys,
                                                  PreparedCurves, evaluate_curve, evaluate_curves,
                                                  keyed_frames_union)


def curve(co, interpolation, left=None, right=None, linear_extrapolation=False):
    """Keys from (frame, value) pairs; handles default to the keys themselves (unused by LINEAR)."""
    co = np.asarray(co, dtype=np.float64)
    k = co.shape[0]
    if np.isscalar(interpolation):
        interpolation = np.full(k, interpolation)
    left = co.copy() if left is None else np.asarray(left, dtype=np.float64)
    right = co.copy() if right is None else np.asarray(right, dtype=np.float64)
    return CurveKeys(co, left, right, np.asarray(interpolation), linear_extrapolation)


def bezier_point(p0, p1, p2, p3, t):
    """A cubic Bezier point at parameter t, float64; p* are (x, y) pairs."""
    t = np.asarray(t)[:, None]
    p0, p1, p2, p3 = (np.asarray(p, dtype=np.float64) for p in (p0, p1, p2, p3))
    return ((1 - t) ** 3) * p0 + 3 * ((1 - t) ** 2) * t * p1 + 3 * (1 - t) * t * t * p2 + (t ** 3) * p3


def test_linear_segment_interpolates_in_a_straight_line():
    keys = curve([(0, 0), (10, 5)], LINEAR)
    values, fallback = evaluate_curve(keys, [2.5, 5.0, 7.5])
    np.testing.assert_allclose(values, [1.25, 2.5, 3.75], atol=1e-6)
    assert not fallback.any()


def test_constant_segment_holds_the_first_key_until_the_next():
    keys = curve([(0, 1), (10, 5), (20, -2)], CONSTANT)
    values, _ = evaluate_curve(keys, [0, 3, 9.99, 10, 15, 20, 25])
    np.testing.assert_allclose(values, [1, 1, 1, 5, 5, -2, -2])


def test_constant_extrapolation_holds_the_end_values():
    keys = curve([(0, 1), (10, 5)], LINEAR)
    values, _ = evaluate_curve(keys, [-100, -1, 11, 1000])
    np.testing.assert_allclose(values, [1, 1, 5, 5])


def test_linear_extrapolation_of_linear_ends_continues_towards_the_neighbour_key():
    keys = curve([(0, 1), (10, 5), (20, 0)], LINEAR, linear_extrapolation=True)
    values, _ = evaluate_curve(keys, [-10, 30])
    np.testing.assert_allclose(values, [1 - 4, 0 - 5], atol=1e-5)


def test_linear_extrapolation_of_bezier_ends_follows_the_outer_handles():
    co = [(0, 0), (10, 10)]
    left = [(-2, -1), (8, 10)]  # first key's left handle: slope 0.5
    right = [(2, 0), (13, 13)]  # last key's right handle: slope 1
    keys = curve(co, BEZIER, left, right, linear_extrapolation=True)
    values, _ = evaluate_curve(keys, [-4, 14])
    np.testing.assert_allclose(values, [-2, 14], atol=1e-5)


def test_linear_extrapolation_of_a_constant_end_stays_flat():
    keys = curve([(0, 3), (10, 5)], CONSTANT, linear_extrapolation=True)
    values, _ = evaluate_curve(keys, [-10, 20])
    np.testing.assert_allclose(values, [3, 5])


def test_single_key_and_empty_curve():
    single = curve([(5, 2)], BEZIER, [(4, 1)], [(6, 3)], linear_extrapolation=True)
    values, _ = evaluate_curve(single, [3, 5, 7])
    np.testing.assert_allclose(values, [0, 2, 4], atol=1e-5)  # both ends follow the handles
    empty = CurveKeys(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int))
    values, fallback = evaluate_curve(empty, [1, 2])
    np.testing.assert_array_equal(values, [0, 0])  # as FCurve.evaluate on a curve without keys
    assert not fallback.any()


def test_bezier_with_handles_on_the_chord_is_a_straight_line():
    co = [(0, 0), (9, 3)]
    keys = curve(co, BEZIER, left=[(-3, -1), (6, 2)], right=[(3, 1), (12, 4)])
    frames = np.linspace(0.5, 8.5, 17)
    values, _ = evaluate_curve(keys, frames)
    np.testing.assert_allclose(values, frames / 3, atol=1e-5)


def test_bezier_matches_the_parametric_curve():
    p0, p1, p2, p3 = (0, 0), (2, 4), (7, -3), (10, 1)
    keys = curve([p0, p3], BEZIER, left=[(-1, 0), p2], right=[p1, (11, 0)])
    t = np.linspace(0.01, 0.99, 99)
    points = bezier_point(p0, p1, p2, p3, t)
    values, fallback = evaluate_curve(keys, points[:, 0])
    assert not fallback.any()
    # The frames are rounded to float32 first, as in Blender: compare against the exact curve there.
    frames32 = points[:, 0].astype(np.float32).astype(np.float64)
    slope = np.gradient(points[:, 1], points[:, 0])
    np.testing.assert_allclose(values, points[:, 1] + slope * (frames32 - points[:, 0]), atol=2e-5)


def test_each_handle_longer_than_the_segment_is_shortened_on_its_own():
    # The right handle of the first key reaches 20 frames into a 10-frame segment: Blender scales
    # that handle alone to 10 frames (so (10, 8) here), and leaves the other one as it is.
    p0, p3 = (0, 0), (10, 0)
    long_handle, short_handle = (20, 16), (10, 0)
    keys = curve([p0, p3], BEZIER, left=[(-1, 0), short_handle], right=[long_handle, (11, 0)])
    corrected = (10, 8)
    t = np.linspace(0.05, 0.6, 12)
    points = bezier_point(p0, corrected, short_handle, p3, t)
    values, fallback = evaluate_curve(keys, points[:, 0])
    assert not fallback.any()
    np.testing.assert_allclose(values, points[:, 1], atol=1e-4)


def test_overlapping_handles_are_left_to_blender_for_that_segment_only():
    co = [(0, 0), (10, 1), (20, 0)]
    left = [(-1, 0), (2, 1), (17, 0)]  # the middle key's left handle reaches back past the right
    right = [(8, 0), (13, 1), (21, 0)]  # handle of the first key: x(t) is not monotonic there
    keys = curve(co, BEZIER, left, right)
    frames = np.array([5.0, 15.0, 0.0, 10.0, 20.0, -3.0])
    values, fallback = evaluate_curve(keys, frames)
    np.testing.assert_array_equal(fallback, [True, False, False, False, False, False])
    assert np.isnan(values[0]) and np.all(np.isfinite(values[1:]))


@pytest.mark.parametrize("name", ["SINE", "BACK", "ELASTIC", "BOUNCE", "EXPO"])
def test_easing_segments_are_left_to_blender_but_keys_and_ends_are_not(name):
    keys = curve([(0, 0), (10, 1), (20, 2)], [INTERPOLATION_VALUES[name], LINEAR, LINEAR])
    values, fallback = evaluate_curve(keys, [5, 15, 0, 10, -5])
    np.testing.assert_array_equal(fallback, [True, False, False, False, False])
    np.testing.assert_allclose(values[1:], [1.5, 0, 1, 0], atol=1e-6)


def test_frames_within_a_ten_thousandth_of_a_key_snap_to_it():
    keys = curve([(0, 0), (10, 10), (20, 0)], LINEAR)
    values, _ = evaluate_curve(keys, [10 - 5e-5, 10 + 5e-5, 10 + 5e-4])
    np.testing.assert_allclose(values[:2], [10, 10], atol=1e-7)
    assert abs(values[2] - (10 - 5e-4)) < 1e-5


def test_frames_are_rounded_to_float32_as_blender_does():
    keys = curve([(0, 0), (2000, 2000)], LINEAR)
    frame = 1000.00001  # float32(frame) == 1000.0
    values, _ = evaluate_curve(keys, [frame])
    assert values[0] == pytest.approx(1000.0, abs=1e-9)


def test_curves_with_unusable_key_frames_are_flagged_whole():
    nan_frame = curve([(0, 0), (np.nan, 1), (10, 2)], LINEAR)
    values, fallback = evaluate_curve(nan_frame, [1, 5])
    assert fallback.all() and np.isnan(values).all()


def test_many_curves_at_once_equal_one_at_a_time():
    rng = np.random.default_rng(7)
    curves = []
    for _ in range(25):
        k = int(rng.integers(1, 8))
        x = np.sort(rng.choice(np.arange(-30, 60), k, replace=False)).astype(float)
        y = rng.normal(size=k)
        left = np.column_stack([x - rng.uniform(0.1, 3, k), y + rng.normal(size=k)])
        right = np.column_stack([x + rng.uniform(0.1, 3, k), y + rng.normal(size=k)])
        curves.append(curve(np.column_stack([x, y]), rng.integers(0, 3, k), left, right,
                            bool(rng.integers(0, 2))))
    frames = np.linspace(-40, 70, 301)
    together, together_fallback = evaluate_curves(curves, frames)
    for i, keys in enumerate(curves):
        alone, alone_fallback = evaluate_curve(keys, frames)
        np.testing.assert_array_equal(together_fallback[i], alone_fallback)
        np.testing.assert_array_equal(together[i], alone)


def _blender_x_cubic(p0, p1, p2, p3):
    """x(s) of a Bezier segment as Blender's findzero sets it up (float32 points and coefficients),
    and its coefficients (c1, c2, c3)."""
    x0, x1, x2, x3 = (np.float32(p[0]) for p in (p0, p1, p2, p3))
    three, two = np.float32(3.0), np.float32(2.0)
    c1, c2, c3 = three * (x1 - x0), three * (x0 - two * x1 + x2), x3 - x0 + three * (x1 - x2)
    return (lambda s: float(x0) + float(c1) * s + float(c2) * s * s + float(c3) * s ** 3), (c1, c2, c3)


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0),
    y1=st.floats(-5, 5), y2=st.floats(-5, 5), y3=st.floats(-5, 5),
    length=st.floats(0.5, 50.0), t=st.floats(0.02, 0.98),
)
# x(t) nearly flat near the end key (its left handle sits on it): the float32 rounding of Blender's
# cubic coefficients moves the root by 1e-5 there; FCurve.evaluate gives 0.32956409454345703.
@example(a=1.0, b=0.9572153155987486, y1=0.0, y2=0.0, y3=2.0, length=7.0, t=0.9375)
def test_any_monotonic_bezier_segment_is_solved(a, b, y1, y2, y3, length, t):
    # Handles that point into the segment and do not cross in time: x(t) is monotonic, so the
    # frame x(t) has exactly one parameter and the evaluator must return y(t).
    a, b = min(a, b), max(a, b)
    p0, p1, p2, p3 = (0.0, y1), (a * length, y2), (b * length, y3), (length, 0.0)
    keys = curve([p0, p3], BEZIER, left=[(-1, y1), p2], right=[p1, (length + 1, 0)])
    point = bezier_point(p0, p1, p2, p3, [t])[0]
    frame32 = float(np.float32(point[0]))
    assume(1e-3 < frame32 < length - 1e-3)  # nearer a key than 0.0001, Blender returns the key
    values, fallback = evaluate_curve(keys, [point[0]])
    assert not fallback[0]
    # Compare at the float32 frame: solve x(s) = frame32 by bisection in float64, on the cubic
    # Blender solves (float32 control points and coefficients), and take the exact y there.
    x_of, (_, c2, c3) = _blender_x_cubic(p0, p1, p2, p3)
    # Where x(t) is really quadratic but float32 leaves c3 at rounding noise beside c2, Blender's
    # Cardano formula (in double) loses its precision: its value, which the evaluator reproduces
    # (tests/blender/test_animio.py checks such segments against FCurve.evaluate), is not the
    # exact curve's there.
    assume(c3 == 0 or abs(c3) > 1e-4 * abs(c2))
    low, high = 0.0, 1.0
    for _ in range(80):
        mid = 0.5 * (low + high)
        if x_of(mid) < frame32:
            low = mid
        else:
            high = mid
    expected = bezier_point(p0, p1, p2, p3, [low])[0, 1]
    assert values[0] == pytest.approx(expected, abs=2e-5)


def test_keyed_frames_union_merges_channels_keyed_on_different_frames():
    x = curve([(1, 0), (5, 0)], LINEAR)
    y = curve([(3, 0), (5, 0), (9, 0)], LINEAR)
    np.testing.assert_array_equal(keyed_frames_union([x, None, y]), [1, 3, 5, 9])
    assert keyed_frames_union([None]).shape == (0,)


def hermite_curve(frames, values, slopes):
    """Bezier keys with handles at a third of each segment in time, along the given slopes, as
    Rotation Doctor writes them and as Blender's auto handles place them (FREE: no recalculation)."""
    frames, values, slopes = (np.asarray(a, dtype=np.float64) for a in (frames, values, slopes))
    gaps = np.diff(frames)
    before = np.concatenate([gaps[:1], gaps]) / 3
    after = np.concatenate([gaps, gaps[-1:]]) / 3
    left = np.column_stack([frames - before, values - slopes * before])
    right = np.column_stack([frames + after, values + slopes * after])
    return curve(np.column_stack([frames, values]), BEZIER, left, right)


def segment_kinds(keys):
    return curve_eval._SegmentTable([keys]).kind[1:-1]  # the interior segments


@pytest.mark.parametrize("start", [0.0, 1000.0, 2000.5])
def test_handles_at_thirds_solve_without_the_cubic_formula_and_agree_with_it(start, monkeypatch):
    rng = np.random.default_rng(int(start))
    frames = start + np.cumsum(rng.choice([0.5, 1.0, 3.0, 7.25, 20.0], 40))
    keys = hermite_curve(frames, rng.normal(size=40), rng.normal(size=40))
    assert np.all(segment_kinds(keys) == curve_eval._LINEAR_X)
    samples = np.concatenate([np.linspace(frames[0] - 2, frames[-1] + 2, 3001), frames, frames + 1e-3])
    samples = samples.astype(np.float32).astype(np.float64)  # Blender's frames are float32
    fast, fast_fallback = evaluate_curve(keys, samples)
    # The same segments through Blender's own solve_cubic (Cardano), as they were evaluated before:
    monkeypatch.setattr(_bezier, "_LINEAR_X_NONLINEARITY", -1.0)  # (the segment maths' own)
    assert not np.any(segment_kinds(keys) == curve_eval._LINEAR_X)
    general, general_fallback = evaluate_curve(keys, samples)
    assert not fast_fallback.any() and not general_fallback.any()
    np.testing.assert_allclose(fast, general, rtol=0, atol=2e-7)  # float32 rounding of t at most
    if start:
        return  # far from frame 0 float32 keys and handles move the curve itself by 1e-4 frames
    # and x(t) is the line: y is the cubic Hermite segment through the keys
    segment = np.clip(np.searchsorted(frames, samples, side="right") - 1, 0, len(frames) - 2)
    inside = (samples > frames[0]) & (samples < frames[-1])
    t = (samples - frames[segment]) / (frames[segment + 1] - frames[segment])
    p0, p1 = keys.co[segment, 1], keys.handle_right[segment, 1]
    p2, p3 = keys.handle_left[segment + 1, 1], keys.co[segment + 1, 1]
    hermite = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t * t * p2 + t**3 * p3
    np.testing.assert_allclose(fast[inside], hermite[inside], atol=2e-5)


def test_handles_off_thirds_take_the_cubic_formula():
    frames = np.array([0.0, 10.0, 20.0])
    keys = curve(np.column_stack([frames, [0.0, 1.0, 0.0]]), BEZIER,
                 left=[(-3, 0), (7.0, 1), (20 - 10 / 3, 0)], right=[(3.5, 0), (10 + 10 / 3, 1), (23, 0)])
    assert segment_kinds(keys).tolist() == [curve_eval._CUBIC, curve_eval._LINEAR_X]


def test_frames_on_keys_take_the_key_value_without_a_solve(monkeypatch):
    rng = np.random.default_rng(3)
    frames = np.cumsum(rng.uniform(0.5, 5.0, 30))
    keys = hermite_curve(frames, rng.normal(size=30), rng.normal(size=30))
    for solver in ("_solve_linear_x", "_solve_cubic", "_solve_quadratic"):
        monkeypatch.setattr(curve_eval._SegmentTable, solver, lambda *args: pytest.fail("solved on a key"))
    on_keys = np.concatenate([frames, frames[1:-1] + 5e-5, frames[1:-1] - 5e-5])
    values, fallback = evaluate_curve(keys, on_keys)
    np.testing.assert_array_equal(values, np.concatenate([keys.values, keys.values[1:-1], keys.values[1:-1]])
                                  .astype(np.float32))
    assert not fallback.any()


def test_prepared_curves_evaluate_again_and_again_like_evaluate_curves():
    rng = np.random.default_rng(11)
    shared = np.arange(0.0, 40.0, 2.5)
    curves = []
    for i in range(12):  # curves keyed on the same frames, and curves keyed on their own
        x = shared if i % 3 else np.sort(rng.choice(np.arange(-10, 50), 9, replace=False)).astype(float)
        y = rng.normal(size=len(x))
        ipo = rng.choice([CONSTANT, LINEAR, BEZIER, INTERPOLATION_VALUES["SINE"]], len(x), p=[0.1, 0.2, 0.6, 0.1])
        left = np.column_stack([x - rng.uniform(0.1, 2, len(x)), y + rng.normal(size=len(x))])
        right = np.column_stack([x + rng.uniform(0.1, 2, len(x)), y + rng.normal(size=len(x))])
        curves.append(curve(np.column_stack([x, y]), ipo, left, right, bool(i % 2)))
    curves.insert(4, CurveKeys(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int)))
    prepared = PreparedCurves(curves)
    assert prepared.may_need_fallback  # the SINE segments
    for frames in (np.linspace(-15, 55, 401), shared, rng.uniform(-15, 55, 77)):
        values, fallback = prepared.evaluate(frames)
        expected, expected_fallback = evaluate_curves(curves, frames)
        np.testing.assert_array_equal(values, expected)
        np.testing.assert_array_equal(fallback, expected_fallback)
        for i, keys in enumerate(curves):
            alone, alone_fallback = evaluate_curve(keys, frames)
            np.testing.assert_array_equal(values[i], alone)
            np.testing.assert_array_equal(fallback[i], alone_fallback)
        by_frame, by_frame_fallback = prepared.evaluate(frames, frame_major=True)
        np.testing.assert_array_equal(by_frame, values.T)
        np.testing.assert_array_equal(by_frame_fallback, fallback.T)
        # every pair left to Blender here is in an easing segment: found without evaluating
        np.testing.assert_array_equal(prepared.structural_fallback(frames), fallback)
    assert not PreparedCurves([hermite_curve([0.0, 1.0, 3.0], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0])]).may_need_fallback
