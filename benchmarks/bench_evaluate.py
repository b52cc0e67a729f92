"""Speed of animio's numpy F-curve evaluator against a loop of ``FCurve.evaluate``, in one process.

Goal: evaluating whole motions (200 curves x 2000 frames) at least 10 times faster than calling
``FCurve.evaluate`` per curve and frame, with the same values (max difference <= 1e-5).

The curves look like keyed rotation channels: 60 to 200 keys each, every 2 to 12 frames, mostly
BEZIER with Blender's auto handles, some LINEAR and CONSTANT keys, a quarter of them with FREE
handles (some of which overlap, so a few frames fall back to ``FCurve.evaluate``), half of them with
linear extrapolation. Frames run from before the first key to after the last, at fractional steps.

What is timed (best of several runs, time.perf_counter):

- animio: ``evaluate_fcurves(curves, frames)``: the bulk ``foreach_get`` of every curve's keys, the
  vectorized evaluation, and the ``FCurve.evaluate`` fallback calls, all included;
- the numpy core alone: ``curve_eval.evaluate_curves`` on keys read beforehand;
- Blender: ``[[fc.evaluate(f) for f in frames] for fc in curves]``.

The results are compared before the ratio is printed: a fast wrong answer fails the run (exit 1).

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_evaluate.py``
(options: ``--curves C``, ``--frames N``, ``--repeats R``).
"""

import argparse
import os
import sys
import tempfile
import time

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402

from rotation_doctor import animio  # noqa: E402
from rotation_doctor.animio import action_compat  # noqa: E402
from rotation_doctor.curvemath import curve_eval  # noqa: E402
from rigs_for_benchmarks import set_free_handles  # noqa: E402

AGREEMENT = 1e-5


def build_curves(count, rng):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = bpy.data.objects.new("Bench", None)
    bpy.context.scene.collection.objects.link(obj)
    container = action_compat.ensure_channel_container(obj)
    curves = []
    for c in range(count):
        fcurve = action_compat.new_fcurve(container, f'["channel_{c}"]', 0)
        n = int(rng.integers(60, 200))
        x = np.cumsum(rng.integers(2, 13, n)).astype(float)
        y = np.cumsum(rng.normal(0, 0.3, n))
        points = fcurve.keyframe_points
        points.add(n)
        points.foreach_set("co", np.column_stack([x, y]).astype(np.float32).ravel())
        interpolation = rng.choice([0, 1, 2], n, p=[0.05, 0.15, 0.8]).astype(np.int32)
        points.foreach_set("interpolation", interpolation)
        fcurve.extrapolation = 'LINEAR' if c % 2 else 'CONSTANT'
        fcurve.update()
        if c % 4 == 0:
            set_free_handles(points, x, y, (0.5, 5), 0.3, rng)
        curves.append(fcurve)
    return curves


def best_of(repeats, function):
    best, result = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curves", type=int, default=200)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(12345)
    curves = build_curves(args.curves, rng)
    last_key = max(fc.keyframe_points[-1].co.x for fc in curves)
    frames = np.linspace(-10.0, last_key + 10.0, args.frames)

    keys = [animio.read_fcurve_keys(fc, with_types=False) for fc in curves]
    _, fallback = curve_eval.evaluate_curves(keys, frames)

    blender_time, blender = best_of(max(1, args.repeats // 2),
                                    lambda: np.array([[fc.evaluate(f) for f in frames.tolist()] for fc in curves]))
    ours_time, ours = best_of(args.repeats, lambda: animio.evaluate_fcurves(curves, frames))
    core_time, _ = best_of(args.repeats, lambda: curve_eval.evaluate_curves(keys, frames))

    error = float(np.max(np.abs(ours - blender)))
    print(f"bpy {bpy.app.version_string}, numpy {np.__version__}: {args.curves} curves x {args.frames} frames "
          f"({sum(k.key_count for k in keys)} keys; {fallback.mean() * 100:.2f}% of the samples fall back "
          "to FCurve.evaluate)")
    print(f"  loop of FCurve.evaluate      {blender_time * 1e3:9.1f} ms")
    print(f"  animio.evaluate_fcurves      {ours_time * 1e3:9.1f} ms   ratio {blender_time / ours_time:6.1f}x")
    print(f"  curve_eval core (keys read)  {core_time * 1e3:9.1f} ms   ratio {blender_time / core_time:6.1f}x")
    print(f"  max |difference|             {error:.2e} (allowed {AGREEMENT:g})")
    if not error <= AGREEMENT:
        print("FAILED: the evaluator disagrees with FCurve.evaluate", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
