"""Speed of ``analysis.analyze_targets`` on real motion capture, against only reading the same curves.

../shared/data/01_01.bvh (CMU, 31 bones, 2752 frames) is imported twice with Blender's BVH importer:
``rotate_mode='NATIVE'`` (ZYX Euler, 93 curves) and ``'QUATERNION'`` (124 curves). For each:

- the bare read: for every rotation target, find its rotation curves and ``foreach_get`` the ``co`` of
  every key into a float32 buffer (nothing else);
- the analysis: ``analysis.analyze_targets`` with default options (every frame of each keyed range,
  threshold 10 degrees, quaternions judged in XYZ): gimbal regions, sign flips, Euler discontinuities
  and the six-order ranking of every target.

Both are timed best of R (``time.perf_counter``), interleaved so that the machine's noise hits both
alike. Goal: the analysis within 3 times the bare read. When the goal fails (or with ``--profile``)
the analysis is profiled with cProfile.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_analysis.py``
(options: ``--repeats R``, ``--profile``). Exit status 0 when the goal passes for both imports.
"""

import argparse
import cProfile
import io
import math
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402
import addon_utils  # noqa: E402  (on sys.path once bpy is imported)

from rotation_doctor.operations import analysis  # noqa: E402
from rotation_doctor import animio  # noqa: E402

GOAL_RATIO = 3.0
SHARED = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[2] / "shared"))
MOCAP = SHARED / "data" / "01_01.bvh"


def import_mocap(rotate_mode):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(MOCAP), rotate_mode=rotate_mode)
    rig = bpy.context.object
    return list(animio.targets_with_rotation_animation([rig]))


def bare_read(targets):
    """Find every target's rotation curves and read the co of all their keys: the I/O floor."""
    keys = 0
    for target in targets:
        for fcurve in animio.rotation_fcurves(target):
            if fcurve is None:
                continue
            points = fcurve.keyframe_points
            buffer = np.empty(2 * len(points), dtype=np.float32)
            points.foreach_get("co", buffer)
            keys += len(points)
    return keys


def run_analysis(targets):
    return analysis.analyze_targets(targets, analysis.AnalysisOptions())


def best_interleaved(functions, repeats):
    best = [math.inf] * len(functions)
    results = [None] * len(functions)
    for _ in range(repeats):
        for index, function in enumerate(functions):
            start = time.perf_counter()
            results[index] = function()
            best[index] = min(best[index], time.perf_counter() - start)
    return best, results


def profile(targets, top=20):
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(5):
        run_analysis(targets)
    profiler.disable()
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(top)
    print("\n  cProfile of 5 analyses, top by own time:")
    print("\n".join("  " + line for line in text.getvalue().splitlines()[4:] if line.strip()))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="best of R")
    parser.add_argument("--profile", action="store_true", help="always profile the analysis")
    args = parser.parse_args(argv)
    if not MOCAP.exists():
        print(f"{MOCAP} not found; set SHARED to the shared/ folder", file=sys.stderr)
        return 2

    print(f"bpy {bpy.app.version_string}, Python {sys.version.split()[0]}, numpy {np.__version__}; "
          f"{MOCAP.name}, best of {args.repeats}, interleaved")
    print(f"  {'import':<12}{'curves':>7}{'keys':>9}{'bare read ms':>14}{'analysis ms':>13}{'ratio':>8}  "
          f"goal <= {GOAL_RATIO:g}x   findings")
    failed = False
    for rotate_mode in ("NATIVE", "QUATERNION"):
        targets = import_mocap(rotate_mode)
        curves = sum(fc is not None for t in targets for fc in animio.rotation_fcurves(t))
        (read_s, analysis_s), (keys, report) = best_interleaved(
            [lambda: bare_read(targets), lambda: run_analysis(targets)], args.repeats)
        ratio = analysis_s / read_s
        passed = ratio <= GOAL_RATIO
        failed |= not passed
        counts = report.counts()
        findings = (f"{counts['targets']} targets, {counts['gimbal_regions']} regions "
                    f"({sum(r.frames_in_lock for r in report.analyzed)} frames), {counts['quaternion_flips']} flips, "
                    f"{counts['euler_discontinuities']} discontinuities")
        print(f"  {rotate_mode:<12}{curves:>7}{keys:>9}{read_s * 1e3:14.2f}{analysis_s * 1e3:13.2f}{ratio:7.2f}x  "
              f"{'PASS' if passed else 'FAIL':<12}{findings}")
        if args.profile or not passed:
            profile(targets)
    sys.stdout.flush()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
