"""Curves keyed alike with Bezier segments of one timing (what Convert writes), evaluated in one pass: the
numbers of the evaluator (``curve_eval.PreparedCurves``, which tests/blender/test_animio.py holds to
Blender's ``FCurve.evaluate``), bit for bit, or None where that shortcut does not apply."""

import numpy as np
import pytest

from rotation_doctor.curvemath.curve_eval import BEZIER, CurveKeys, PreparedCurves
from rotation_doctor.curvemath.shared_bezier import evaluate_shared_bezier


def written_curves(rng, key_frames, curve_count):
    """Keys as Convert writes them: at `key_frames`, handles a third of the way to the neighbouring key
    along random slopes; a third of the curves flat (one value), float32 as Blender holds them."""
    count = len(key_frames)
    values = rng.normal(size=(curve_count, count))
    values[:curve_count // 3] = values[:curve_count // 3, :1]
    slopes = rng.normal(size=(curve_count, count))
    gaps = np.diff(key_frames)
    before, after = np.r_[gaps[:1], gaps] / 3.0, np.r_[gaps, gaps[-1:]] / 3.0
    co, left, right = (np.empty((curve_count, count, 2), dtype=np.float32) for _ in range(3))
    co[..., 0], co[..., 1] = key_frames, values
    left[..., 0], left[..., 1] = key_frames - before, values - slopes * before
    right[..., 0], right[..., 1] = key_frames + after, values + slopes * after
    return co, left, right


def evaluator(frames, co, left, right):
    curves = [CurveKeys(co[m].astype(np.float64), left[m].astype(np.float64), right[m].astype(np.float64),
                        np.full(co.shape[1], BEZIER)) for m in range(co.shape[0])]
    values, fallback = PreparedCurves(curves).evaluate(frames, frame_major=True)
    assert not fallback.any()
    return values


@pytest.mark.parametrize("seed", range(12))
def test_the_values_are_the_evaluators_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    start = float(rng.choice([-50.0, 1.0, 1000.0]))
    key_frames = start + np.cumsum(np.r_[0.0, rng.choice([0.25, 0.5, 1.0, 2.0, 5.0], int(rng.integers(1, 300)))])
    co, left, right = written_curves(rng, key_frames, int(rng.integers(1, 40)))
    # Keys, quarter frames, random frames, and frames just off the keys (within Blender's snap and not).
    frames = np.unique(np.concatenate([key_frames, np.arange(key_frames[0], key_frames[-1], 0.25),
                                       rng.uniform(key_frames[0], key_frames[-1], 200),
                                       key_frames[1:] - 5e-5, key_frames[:-1] + 3e-3]))
    values = evaluate_shared_bezier(frames, co, left, right)
    assert values is not None
    np.testing.assert_array_equal(values, evaluator(frames, co, left, right))


def test_it_leaves_to_the_evaluator_what_it_does_not_cover():
    rng = np.random.default_rng(7)
    key_frames = np.arange(1.0, 21.0)
    co, left, right = written_curves(rng, key_frames, 3)
    inside = np.arange(1.0, 20.0, 0.5)
    assert evaluate_shared_bezier(np.r_[0.5, inside], co, left, right) is None  # before the first key
    assert evaluate_shared_bezier(np.r_[inside, 20.5], co, left, right) is None  # after the last
    other_times = right.copy()
    other_times[1, 4, 0] += 0.1  # one curve's handle at another time
    assert evaluate_shared_bezier(inside, co, left, other_times) is None
    long_handles = right.copy()
    long_handles[:, 4, 0] = key_frames[4] + 0.9  # x(t) not nearly a line
    assert evaluate_shared_bezier(inside, co, left, long_handles) is None
    overlong = right.copy()
    overlong[:, 4, 0] = key_frames[4] + 1.5  # longer than its segment: Blender shortens it
    assert evaluate_shared_bezier(inside, co, left, overlong) is None
