"""Export Check against a plain export with the same settings, on CMU 01_01.bvh.

One process. The mocap file (31 bones, 2,752 frames, NATIVE rotation modes) is imported once; for each
of the `default` and `unsampled` exporter settings, a plain glTF export to a temporary folder
(``animio.gltf_export.exported_animations``, which also reads the samplers back) and the whole check
(``operations.export_check.check_export``: the same export, then Blender sampled at every quarter frame
and compared) run ``--repeat`` times, alternating; the best time of each counts (the machine is shared).
Goal (issue 23): the check costs at most 1.3 times the plain export.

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
from rotation_doctor.operations import export_check  # noqa: E402

MOCAP = "/work/shared/data/01_01.bvh"
GOAL_RATIO = 1.3


def best_time(call, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=MOCAP, rotate_mode="NATIVE")
    objects = list(bpy.context.scene.objects)
    passed = True
    for settings in ("default", "unsampled"):
        export = best_time(lambda: gltf_export.exported_animations(gltf_export.settings_from(settings)), args.repeat)
        options = export_check.ExportCheckOptions(settings=settings)
        check = best_time(lambda: export_check.check_export(objects, options), args.repeat)
        ratio = check / export
        passed &= ratio <= GOAL_RATIO
        print(f"{settings}: plain export {export:.2f} s, check {check:.2f} s: {ratio:.2f}x "
              f"(goal {GOAL_RATIO}x: {'pass' if ratio <= GOAL_RATIO else 'FAIL'})", file=sys.stderr)
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
