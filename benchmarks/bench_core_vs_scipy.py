"""Speed of rotmath's quaternion <-> Euler conversions against scipy's Rotation, in one process.

Goal: rotmath at least as fast as scipy for quaternion to Euler (all six orders).

Both libraries get the same one million random quaternions (fixed seed, not unit length: both
normalize) and the same Euler angles. Each figure is the best of several runs (time.perf_counter), the
two libraries taking turns. What is timed:

- rotmath, q -> Euler: ``quaternion_to_euler(q_wxyz, order)``, validation and normalization included;
  angles come out in the x, y, z slots.
- scipy, q -> Euler: ``Rotation.from_quat(q_xyzw).as_euler(order.lower())``; from_quat (which
  normalizes) is included. The scalar-last copy of the input is made before timing, and the angles are
  left in sequence order (reordering them into x, y, z slots is not timed), both in scipy's favour.
- Euler -> q: ``euler_to_quaternion(euler, order)`` against
  ``Rotation.from_euler(order.lower(), angles_in_sequence_order).as_quat()``.

The results are checked against each other before anything is timed, so a fast wrong answer fails the
run (exit status 1). Blender's order 'XYZ' is scipy's extrinsic 'xyz' with the angles in sequence order.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_core_vs_scipy.py``
(options: ``--samples N``, ``--repeats R``).
"""

import argparse
import sys
import time

import numpy as np
import scipy
from scipy.spatial.transform import Rotation

from rotation_doctor import rotmath

# Both sides compute in float64 with the same half-angle method: they agree far below float32 noise.
# Near gimbal lock the first and last angle are ill-conditioned, so angles are also compared as matrices.
ANGLE_AGREEMENT = 1e-6
MATRIX_AGREEMENT = 1e-12
QUATERNION_AGREEMENT = 1e-12


def best_times(functions, repeats):
    """Shortest wall time, in seconds, of `repeats` calls of each function.

    The calls alternate between the functions, so a slow spell of the machine hits both sides alike.
    """
    best = [float("inf")] * len(functions)
    for _ in range(repeats):
        for index, function in enumerate(functions):
            start = time.perf_counter()
            function()
            best[index] = min(best[index], time.perf_counter() - start)
    return best


def sequence_to_slots(angles, order):
    """Angles in the order of the axis sequence (scipy's) moved into the x, y, z slots (rotmath's)."""
    (i, j, k), _ = rotmath.euler_axes(order)
    slots = np.empty_like(angles)
    slots[:, i], slots[:, j], slots[:, k] = angles[:, 0], angles[:, 1], angles[:, 2]
    return slots


def slots_to_sequence(angles, order):
    (i, j, k), _ = rotmath.euler_axes(order)
    return np.ascontiguousarray(angles[:, [i, j, k]])


def wrapped(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def check_agreement(q_wxyz, q_xyzw, order):
    """Worst differences between rotmath and scipy for `order`; raises SystemExit on disagreement."""
    ours = rotmath.quaternion_to_euler(q_wxyz, order)
    theirs = sequence_to_slots(Rotation.from_quat(q_xyzw).as_euler(order.lower()), order)
    angle_error = np.abs(wrapped(ours - theirs)).max()
    matrix_error = np.abs(rotmath.euler_to_matrix(ours, order) - rotmath.euler_to_matrix(theirs, order)).max()

    euler = ours
    ours_q = rotmath.euler_to_quaternion(euler, order)
    theirs_q = Rotation.from_euler(order.lower(), slots_to_sequence(euler, order)).as_quat()[:, [3, 0, 1, 2]]
    sign = np.where((ours_q * theirs_q).sum(axis=-1) < 0.0, -1.0, 1.0)[:, None]
    quaternion_error = np.abs(ours_q - sign * theirs_q).max()
    unit_q = q_wxyz / np.linalg.norm(q_wxyz, axis=-1, keepdims=True)
    round_trip_error = np.abs(np.abs((ours_q * unit_q).sum(axis=-1)) - 1.0).max()

    problems = []
    if angle_error > ANGLE_AGREEMENT:
        problems.append(f"Euler angles differ by {angle_error:.3g} rad")
    if matrix_error > MATRIX_AGREEMENT:
        problems.append(f"Euler matrices differ by {matrix_error:.3g}")
    if quaternion_error > QUATERNION_AGREEMENT:
        problems.append(f"quaternions differ by {quaternion_error:.3g}")
    if round_trip_error > QUATERNION_AGREEMENT:
        problems.append(f"q -> Euler -> q is off by {round_trip_error:.3g}")
    if problems:
        print(f"DISAGREEMENT for {order}: " + "; ".join(problems))
        raise SystemExit(1)
    return angle_error, matrix_error, quaternion_error


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=5)
    options = parser.parse_args(argv)
    n, repeats = options.samples, options.repeats

    rng = np.random.default_rng(20240601)
    q_wxyz = rng.normal(size=(n, 4))  # uniform directions, random lengths: both sides normalize
    q_xyzw = np.ascontiguousarray(q_wxyz[:, [1, 2, 3, 0]])

    print(f"rotmath vs scipy {scipy.__version__} (numpy {np.__version__}, Python {sys.version.split()[0]}): "
          f"{n:,} rotations, best of {repeats}")
    print("q -> Euler: rotmath quaternion_to_euler (validates and normalizes) vs scipy from_quat (normalizes)"
          " + as_euler")
    print("Euler -> q: rotmath euler_to_quaternion vs scipy from_euler + as_quat")
    print("agreement is checked first (max |angle difference|, max |matrix difference|, max |q difference|)")
    print()
    header = (f"{'order':5}  {'direction':10}  {'rotmath M/s':>11}  {'scipy M/s':>9}  {'rotmath/scipy':>13}  "
              "agreement")
    print(header)
    print("-" * len(header))

    ratios_to_euler = {}
    for order in rotmath.EULER_ORDERS:
        angle_error, matrix_error, quaternion_error = check_agreement(q_wxyz, q_xyzw, order)
        euler = rotmath.quaternion_to_euler(q_wxyz, order)
        euler_sequence = slots_to_sequence(euler, order)
        seq = order.lower()

        rows = [
            ("q -> Euler",
             lambda: rotmath.quaternion_to_euler(q_wxyz, order),
             lambda: Rotation.from_quat(q_xyzw).as_euler(seq),
             f"angles {angle_error:.1e} rad, matrices {matrix_error:.1e}"),
            ("Euler -> q",
             lambda: rotmath.euler_to_quaternion(euler, order),
             lambda: Rotation.from_euler(seq, euler_sequence).as_quat(),
             f"quaternions {quaternion_error:.1e} (up to sign)"),
        ]
        for direction, ours, theirs, agreement in rows:
            ours_time, theirs_time = best_times([ours, theirs], repeats)
            ours_rate, theirs_rate = n / ours_time / 1e6, n / theirs_time / 1e6
            ratio = ours_rate / theirs_rate
            if direction == "q -> Euler":
                ratios_to_euler[order] = ratio
            print(f"{order:5}  {direction:10}  {ours_rate:11.1f}  {theirs_rate:9.1f}  {ratio:13.2f}  "
                  f"{agreement}")

    print()
    slowest = min(ratios_to_euler, key=ratios_to_euler.get)
    worst = ratios_to_euler[slowest]
    verdict = "MET" if worst >= 1.0 else "NOT MET"
    print(f"Goal 'rotmath at least as fast as scipy for quaternion to Euler': {verdict} "
          f"(worst ratio {worst:.2f}, order {slowest}; ratio > 1 means rotmath is faster)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
