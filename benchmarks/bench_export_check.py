"""Export Check against a plain export with the same settings, on CMU 01_01.bvh.

One process. The mocap file (31 bones, 2,752 frames, NATIVE rotation modes) is imported once; for each
of the `default` and `unsampled` exporter settings, a plain glTF export to a temporary folder
(``animio.gltf_export.exported_animations``, which also reads the samplers back) and the whole check
(``operations.export_check.check_export``: the same export, then Blender sampled at every quarter frame
and compared) run ``--repeat`` times, alternating; the best time of each counts (the machine is shared).
Goal (issue 23): the check costs at most 1.3 times the plain export. Then ``--fix``
(``operations.export_fix.fix_for_export``: the check, the fix of every take beyond the tolerance, the
check again) on a fresh import each time, against the same plain export: goal at most 3 times.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_export_check.py``.
Exit status 0 when the goal passes for both settings, 1 otherwise.
"""

import argparse
import os
import sys
import tempfile
import time

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import bpy  # noqa: E402

from rotation_doctor.animio import gltf_export  # noqa: E402
from rotation_doctor.operations import export_check, export_fix  # noqa: E402

MOCAP = os.path.join(os.environ.get("ROTATION_DOCTOR_SHARED", "/work/shared"), "data", "01_01.bvh")  # as bench_simplify
GOAL_RATIO = 1.3
FIX_GOAL_RATIO = 3.0


def best_time(call, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def imported_mocap():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=MOCAP, rotate_mode="NATIVE")
    return list(bpy.context.scene.objects)


def fix_time(settings, repeat):
    """The best time of the fix, each run on a fresh import (the import is not timed)."""
    times = []
    for _ in range(repeat):
        objects = imported_mocap()
        start = time.perf_counter()
        report = export_fix.fix_for_export(objects, export_fix.ExportFixOptions(settings=settings))
        times.append(time.perf_counter() - start)
    print(f"  {settings} fix: {report.summary()}", file=sys.stderr)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    passed = True
    for settings in ("default", "unsampled"):
        objects = imported_mocap()
        export = best_time(lambda: gltf_export.exported_animations(gltf_export.settings_from(settings)), args.repeat)
        options = export_check.ExportCheckOptions(settings=settings)
        check = best_time(lambda: export_check.check_export(objects, options), args.repeat)
        ratio = check / export
        passed &= ratio <= GOAL_RATIO
        print(f"{settings}: plain export {export:.2f} s, check {check:.2f} s: {ratio:.2f}x "
              f"(goal {GOAL_RATIO}x: {'pass' if ratio <= GOAL_RATIO else 'FAIL'})", file=sys.stderr)
        fixed = fix_time(settings, args.repeat)
        fix_ratio = fixed / export
        passed &= fix_ratio <= FIX_GOAL_RATIO
        print(f"{settings}: plain export {export:.2f} s, --fix {fixed:.2f} s: {fix_ratio:.2f}x "
              f"(goal {FIX_GOAL_RATIO}x: {'pass' if fix_ratio <= FIX_GOAL_RATIO else 'FAIL'})", file=sys.stderr)
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
