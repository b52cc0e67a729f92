"""Speed of ``rebake.rebake_targets`` (SLERP) against Blender's own ``nla.bake`` of the same rig.

One run, one process, one rig builder: a 50-bone armature (chains of 5), quaternion keys every 10
frames over 1..1000 (smooth random motion, fixed seed, written in bulk; BEZIER with auto-clamped
handles), every contender on a freshly built rig:

- Blender's ``bpy.ops.nla.bake`` (bl_operators/anim.py): pose mode, every bone selected,
  frame_start=1, frame_end=1000, step=1, only_selected=True, visual_keying=False, bake_types={'POSE'},
  channel_types={'ROTATION'} (only what we re-bake, which makes it faster, not slower);
- ours: ``rebake.rebake_targets`` with SLERP, uniform timing, a LINEAR key on every frame (the same
  density as nla.bake) and, beside it, adaptive at 0.1 degrees;
- the bare write a re-bake with a key every frame cannot do without (the 4 curves of every bone
  rewritten with a LINEAR key on every frame, smooth values that are not the frame numbers, no
  maths), whose ratio to nla.bake is the ceiling of that mode.

The contenders take turns, R rounds, each on a freshly built rig, and each keeps its best time
(``time.perf_counter`` around the call only): a noisy moment on these shared machines then costs
one round of every contender, not all of one. Goal: the operator's default re-bake (adaptive,
0.1 degrees) at least 10 times faster than nla.bake; the re-bake with a key every frame is printed
beside the ceiling of its mode. When the goal fails (or with ``--profile``) ours is profiled with
cProfile. Exit status 0 when the goal passes.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_rebake.py``
(options: ``--quick`` for 10 bones x 200 frames, ``--repeats R``, ``--profile``).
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

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402

from rotation_doctor import animio  # noqa: E402
from rotation_doctor.operations import rebake  # noqa: E402
import rigs_for_benchmarks  # noqa: E402
from rigs_for_benchmarks import RIG_NAME, SEED, clear_scene, select_bones_in_pose_mode  # noqa: E402,F401

KEY_STEP = 10
GOAL_RATIO = 10.0


def nla_bake(obj, names, last_frame):
    arguments = dict(frame_start=1, frame_end=last_frame, step=1, only_selected=True, visual_keying=False,
                     bake_types={'POSE'})
    if "channel_types" in bpy.ops.nla.bake.get_rna_type().properties:
        arguments["channel_types"] = {'ROTATION'}
    result = bpy.ops.nla.bake('EXEC_DEFAULT', **arguments)
    if result != {'FINISHED'}:
        raise RuntimeError(f"nla.bake returned {result}")
    return None


def ours(adaptive):
    def run(obj, names, last_frame):
        targets = [animio.RotationTarget(obj, name) for name in names]
        return rebake.rebake_targets(targets, rebake.RebakeOptions("SLERP", "UNIFORM", 1, adaptive, 0.1))
    return run


def bare_io_dense(obj, names, last_frame):
    """The write a re-bake with a key every frame cannot do without, and no maths: per bone, the 4
    quaternion curves rewritten in place with a LINEAR key on every frame (add, co, interpolation,
    update for the auto handles Blender gives LINEAR keys); the values are the frame numbers."""
    count = last_frame
    frames = np.arange(1, count + 1, dtype=np.float64)
    co = np.empty((4, count, 2), dtype=np.float32)
    co[:, :, 0] = frames
    co[:, :, 1] = np.sin(frames[None, :] * (0.02 + 0.01 * np.arange(4)[:, None]))  # update() has real work
    linear = np.full(count, animio.INTERPOLATION_VALUES["LINEAR"], dtype=np.uint8)  # enums: uint8 is fastest
    for name in names:
        for fcurve, values in zip(animio.rotation_fcurves(animio.RotationTarget(obj, name), 'QUATERNION'), co):
            points = fcurve.keyframe_points
            points.clear()
            points.add(count)
            points.foreach_set("co", values.reshape(-1))
            points.foreach_set("interpolation", linear)
            fcurve.update()


def run_once(rig, function, pose_mode):
    """One timed call of `function` on a freshly built rig: (seconds, result)."""
    obj, names = build_rig(*rig)
    if pose_mode:
        select_bones_in_pose_mode(obj, names)
    start = time.perf_counter()
    result = function(obj, names, rig[1])
    seconds = time.perf_counter() - start
    if bpy.context.object is not None and bpy.context.object.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')
    return seconds, result


def profile(rig, adaptive, top=20):
    obj, names = build_rig(*rig)
    profiler = cProfile.Profile()
    profiler.enable()
    ours(adaptive)(obj, names, rig[1])
    profiler.disable()
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(top)
    print(f"\ncProfile of ours ({'adaptive' if adaptive else 'a key every frame'}), top {top} by own time:")
    print("\n".join(line for line in text.getvalue().splitlines()[4:] if line.strip()))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 bones x 200 frames")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args(argv)
    rig = (10, 200) if args.quick else (50, 1000)
    print(f"bpy {bpy.app.version_string}, Python {sys.version.split()[0]}, numpy {np.__version__}")
    print(f"{rig[0]} bones x {rig[1]} frames, quaternion keys every {KEY_STEP} frames; SLERP re-bake; "
          f"best of {args.repeats} rounds")

    contenders = [("Blender nla.bake (rotation, every frame)", nla_bake, True),
                  ("ours SLERP, a LINEAR key every frame", ours(False), False),
                  ("ours SLERP, adaptive 0.1 deg", ours(True), False),
                  ("bare write of a LINEAR key every frame", bare_io_dense, False)]
    timings, notes = {label: math.inf for label, _, _ in contenders}, {}
    for _ in range(args.repeats):  # round by round: each contender once a round
        for label, function, pose_mode in contenders:
            seconds, result = run_once(rig, function, pose_mode)
            timings[label] = min(timings[label], seconds)
            if isinstance(result, rebake.RebakeReport):
                worst = result.worst
                notes[label] = (f"{len(result.rebaked)} bones, {sum(r.keys_written for r in result.rebaked)} keys "
                                f"per channel in all, worst {worst.worst_deviation_deg:.3g} deg from the path")
    baseline = timings[contenders[0][0]]
    print(f"  {'contender':<42}{'seconds':>9}{'nla.bake / this':>17}  notes")
    for label, _, _ in contenders:
        print(f"  {label:<42}{timings[label]:9.3f}{baseline / timings[label]:16.1f}x  {notes.get(label, '')}")

    dense, default, floor = (timings[contenders[i][0]] for i in (1, 2, 3))
    print(f"  a key every frame: {baseline / dense:.1f}x nla.bake; the bare write alone is {baseline / floor:.0f}x "
          f"(the ceiling of that mode), ours {dense / floor:.1f}x the bare write")
    ratio = baseline / default
    passed = ratio >= GOAL_RATIO
    print(f"  goal: the operator's default re-bake (adaptive 0.1 deg) {ratio:.1f}x faster than nla.bake "
          f"(goal >= {GOAL_RATIO:g}x)  {'PASS' if passed else 'FAIL'}")
    failed = [] if passed else [True]
    if args.quick:
        print("  (the goal is set for 50 bones x 1000 frames; --quick is a smoke test)")
    for adaptive in (set(failed) | ({False} if args.profile else set())):
        profile(rig, adaptive)
    clear_scene()
    return 1 if failed and not args.quick else 0


def build_rig(bone_count, last_frame, seed=SEED):
    """The shared rig, keyed every KEY_STEP frames and on the last frame, with wider motion."""
    return rigs_for_benchmarks.build_rig(bone_count, last_frame, KEY_STEP, seed, amplitude=0.8,
                                         key_last_frame=True)


if __name__ == "__main__":
    sys.exit(main())

