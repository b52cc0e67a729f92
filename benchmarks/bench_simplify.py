"""Key reduction on real motion capture: ``simplify.simplify_targets`` against ``graph.decimate``.

One run, one process: ``../shared/data/01_01.bvh`` (CMU, 120 fps, 31 bones, keys on every frame) is
imported fresh for each contender (QUATERNION by default, as Blender's BVH importer offers it; its
quaternion sign flips fixed first with ``fixes.fix_quaternion_flips``, as Clean Up does, since
``graph.decimate`` turns a flipped interval the long way: 9 degrees off at any margin) and

- ours: ``simplify.simplify_targets`` on every bone, tolerance 0.1 degrees;
- Blender's: ``graph.decimate(mode='ERROR', remove_error_margin=m)`` on every rotation curve, in a
  GRAPH_EDITOR area override, for each margin given (default 0.0005 and 0.001), then at margins
  halfway between the two whose worst brackets ours (``--search``, 4 at most) until one is within 2%
  of ours: the decimate run compared is the one of least worst at or above ours.

For each: rotation keys kept (every F-curve key counted), the time of the call alone, and the worst angle
between the played rotation before and after, measured with Blender's own evaluation
(``scene.frame_set(f, subframe=s)``, ``pose_bone.matrix_basis``) at every quarter frame and at random
sub-frames (fixed seed). Goals: ours within 0.1 degrees everywhere; no more keys than a decimate run whose
measured worst is at least ours; at least 20x faster than that run. The speed: ours and that decimate run
take turns for R rounds in all (``--rounds``), each on a fresh import, and each keeps its best time (on a
shared machine a busy moment costs one round of one contender, not the ratio); each call's processor
time is printed beside it.

With ``--near-lock``, the clip is a rig built in code instead (:func:`near_lock_rig`): bones in every
Euler order keyed on every frame, three-axis motion with the middle angle 4 to 11 degrees from lock.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_simplify.py``
(options: ``--rotate-mode NATIVE``, ``--near-lock``, ``--margins 0.0005 0.001``, ``--search S``,
``--random N``, ``--rounds R``).
Exit status 0 when every goal passes, 1 otherwise.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402
import addon_utils  # noqa: E402

from rotation_doctor import animio, rotmath  # noqa: E402
from rotation_doctor.operations import fixes, simplify  # noqa: E402
from rotation_doctor.animio import action_compat  # noqa: E402
from rigs_for_benchmarks import run_on_rotation_keys  # noqa: E402

MOCAP = Path(os.environ.get("ROTATION_DOCTOR_SHARED", "/work/shared")) / "data" / "01_01.bvh"
TOLERANCE_DEG = 0.1
MEASUREMENT_NOISE_DEG = 1e-3
GOAL_SPEED_RATIO = 20.0
CPU_SECONDS = []  # per contender, in the order run: the processor time of the call (shown beside the clock's)


def load(path, rotate_mode):
    if path is None:
        return near_lock_rig()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(path), rotate_mode=rotate_mode)
    rig = bpy.context.object
    action = action_compat.action_of(rig)
    start, end = (int(round(f)) for f in action.frame_range)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = start, end
    if rotate_mode == "QUATERNION":  # the import has sign flips (16 on Hips), which decimate cannot keep
        fixes.fix_quaternion_flips(list(animio.targets_with_rotation_animation([rig])))
    return rig, (start, end)


NEAR_LOCK_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
NEAR_LOCK_SEED = 20261225


def near_lock_rig(bones_per_order=3, last_frame=2000):
    """A fresh armature keyed on every frame in Euler orders near gimbal lock, and its frame range.

    Each bone turns as a rotation, stored as an importer stores one (``rotmath.continuous_track``):
    up to about 70 degrees about its order's last and first axes (three sinusoids each, periods of 40
    to 240 frames) on either side of 83 degrees about its middle axis, with a small turn about all
    three axes in between (up to 3 degrees about each): the middle angle stays 4 to 11 degrees from
    lock (79.6 to 86.0 degrees with this seed), where the first and last angles trade quickly as the small turn
    goes round.
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, last_frame
    armature = bpy.data.armatures.new("NearLock")
    rig = bpy.data.objects.new("NearLock", armature)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for i in range(bones_per_order * len(NEAR_LOCK_ORDERS)):
        bone = armature.edit_bones.new(f"Bone.{i:03d}")
        bone.head, bone.tail = (0.5 * i, 0.0, 0.0), (0.5 * i, 0.0, 0.5)
    bpy.ops.object.mode_set(mode="OBJECT")
    rng = np.random.default_rng(NEAR_LOCK_SEED)
    frames = np.arange(1, last_frame + 1, dtype=np.float64)

    def swing(amplitude_deg, harmonics):
        period = rng.uniform(40.0, 240.0, harmonics)
        phase = rng.uniform(0.0, 2.0 * np.pi, harmonics)
        return np.radians(amplitude_deg) * np.sin(2.0 * np.pi * frames[:, None] / period + phase).sum(axis=1)

    def about(axis, angle):
        q = np.zeros((len(frames), 4))
        q[:, 0], q[:, 1 + axis] = np.cos(angle / 2.0), np.sin(angle / 2.0)
        return q

    for b, pose_bone in enumerate(rig.pose.bones):
        order = NEAR_LOCK_ORDERS[b % len(NEAR_LOCK_ORDERS)]
        (i, j, k), _ = rotmath.euler_axes(order)
        small = np.column_stack([swing(1.5, 2) for _ in range(3)])
        angle = np.linalg.norm(small, axis=1, keepdims=True)
        small_q = np.concatenate([np.cos(angle / 2.0), np.sin(angle / 2.0) * small / np.maximum(angle, 1e-12)], axis=1)
        q = about(k, swing(25.0, 3))
        for step in (about(j, np.full(len(frames), np.radians(83.0))), small_q, about(i, swing(25.0, 3))):
            q = rotmath.quaternion_multiply(q, step)
        pose_bone.rotation_mode = order
        animio.write_rotation(animio.RotationTarget(rig, pose_bone.name), order, frames,
                              rotmath.continuous_track(q, order))
    return rig, (1, last_frame)


def rotation_key_count(rig):
    targets = animio.targets_with_rotation_animation([rig])
    return sum(len(fc.keyframe_points) for t in targets for fc in animio.rotation_fcurves(t) if fc is not None)


def check_frames(frame_range, random_count, seed=0):
    start, end = frame_range
    quarters = np.arange(start, end + 1e-9, 0.25)
    random = np.random.default_rng(seed).uniform(start, end, random_count)
    return np.unique(np.concatenate([quarters, random]))


def played(rig, frames):
    """(N, bones, 4): the local rotation of every bone at each frame, as Blender plays it."""
    scene, bones = bpy.context.scene, rig.pose.bones
    buffer = np.empty(len(bones) * 16, dtype=np.float32)
    result = np.empty((len(frames), len(bones), 4))
    for i, frame in enumerate(frames):
        whole = int(np.floor(frame))
        scene.frame_set(whole, subframe=float(frame - whole))
        bones.foreach_get("matrix_basis", buffer)
        matrices = buffer.reshape(len(bones), 4, 4).transpose(0, 2, 1)[:, :3, :3].astype(np.float64)
        result[i] = rotmath.matrix_to_quaternion(matrices)
    return result


def run_ours(rig):
    targets = list(animio.targets_with_rotation_animation([rig]))
    started, cpu = time.perf_counter(), time.process_time()
    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_deg=TOLERANCE_DEG))
    elapsed = time.perf_counter() - started
    CPU_SECONDS.append(time.process_time() - cpu)
    return elapsed, report


def run_decimate(rig, margin):
    seconds, cpu_seconds = run_on_rotation_keys(rig, "decimate", mode="ERROR", remove_error_margin=margin)
    CPU_SECONDS.append(cpu_seconds)
    return seconds


def decimate_rows(args, rows, reference, frames):
    """graph.decimate at each of ``--margins``, then (``--search`` times at most) at the margin halfway
    between the tightest one measured looser than ours and the loosest one measured tighter, until one
    is within 2% of ours: rows appended to `rows` (ours first); returns their margins."""
    ours_worst, margins = rows[0][2], []

    def run_at(margin):
        rig, _ = load(args.file, args.rotate_mode)
        seconds = run_decimate(rig, margin)
        rows.append((f"graph.decimate {margin:.6g}", rotation_key_count(rig),
                     float(rotmath.angle_between(reference, played(rig, frames)).max()), seconds))
        margins.append(margin)

    for margin in args.margins:
        run_at(margin)
    for _ in range(args.search):
        measured = list(zip(margins, (row[2] for row in rows[1:])))
        looser = [m for m in measured if m[1] >= ours_worst]
        tighter = [m for m in measured if m[1] < ours_worst]
        if not looser or not tighter or min(w for _, w in looser) <= 1.02 * ours_worst:
            break
        run_at(0.5 * (min(looser, key=lambda m: m[1])[0] + max(tighter, key=lambda m: m[1])[0]))
    return margins


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rotate-mode", choices=("QUATERNION", "NATIVE"), default="QUATERNION")
    parser.add_argument("--margins", type=float, nargs="+", default=[0.0005, 0.001])
    parser.add_argument("--random", type=int, default=4000, help="random sub-frames checked")
    parser.add_argument("--file", type=Path, default=MOCAP)
    parser.add_argument("--near-lock", action="store_true", help="the rig near gimbal lock instead of --file")
    parser.add_argument("--rounds", type=int, default=3, help="turns of ours and the decimate run compared")
    parser.add_argument("--search", type=int, default=4,
                        help="decimate margins tried between the two whose worst brackets ours, halving the gap")
    args = parser.parse_args()
    if args.near_lock:
        args.file = None  # load() builds the rig, fresh for every contender
    elif not args.file.exists():
        print(f"{args.file} not found", file=sys.stderr)
        return 1

    rig, frame_range = load(args.file, args.rotate_mode)
    frames = check_frames(frame_range, args.random)
    keys_before = rotation_key_count(rig)
    print(f"{args.file.name if args.file else 'near-lock rig'} ({'EULER' if args.near_lock else args.rotate_mode}): {len(rig.pose.bones)} bones, frames {frame_range[0]}..{frame_range[1]}, "
          f"{keys_before} rotation keys; checked at {len(frames)} frames (quarter frames and random sub-frames)")
    reference = played(rig, frames)

    rows = []
    seconds, report = run_ours(rig)
    worst = float(rotmath.angle_between(reference, played(rig, frames)).max())
    reported = max(r.worst_deviation_deg for r in report.results)
    rows.append(("ours (simplify 0.1°)", rotation_key_count(rig), worst, seconds))
    print(f"  ours: {report.summary()}; reported worst {reported:.4f}°")
    margins = decimate_rows(args, rows, reference, frames)

    print(f"  {'contender':26s} {'keys':>8s} {'kept':>7s} {'worst deg':>10s} {'seconds':>8s}")
    for name, keys, worst_deg, secs in rows:
        print(f"  {name:26s} {keys:8d} {100.0 * keys / keys_before:6.1f}% {worst_deg:10.4f} {secs:8.2f}")
    ours = rows[0]
    ok = ours[2] <= TOLERANCE_DEG + MEASUREMENT_NOISE_DEG
    print(f"goal: ours within {TOLERANCE_DEG}° at every checked frame: {'PASS' if ok else 'FAIL'} ({ours[2]:.4f}°)")
    looser = [row for row in rows[1:] if row[2] >= ours[2]]
    if not looser:
        print("goal: no decimate run measured as loose as ours: add a larger --margins value: FAIL")
        return 1
    closest = min(looser, key=lambda row: row[2])
    fewer = ours[1] <= closest[1]
    print(f"goal: no more keys than {closest[0]} (worst {closest[2]:.4f}°): {ours[1]} vs {closest[1]} "
          f"(ratio {closest[1] / max(ours[1], 1):.2f}): {'PASS' if fewer else 'FAIL'}")
    margin = margins[rows.index(closest) - 1]
    clock = {"ours": [ours[3]], "decimate": [closest[3]]}
    cpu = {"ours": [CPU_SECONDS[0]], "decimate": [CPU_SECONDS[rows.index(closest)]]}
    for _ in range(args.rounds - 1):  # the same work again, taking turns (the keys must not change)
        rig, _ = load(args.file, args.rotate_mode)
        clock["ours"].append(run_ours(rig)[0])
        cpu["ours"].append(CPU_SECONDS[-1])
        same = rotation_key_count(rig) == ours[1]
        rig, _ = load(args.file, args.rotate_mode)
        clock["decimate"].append(run_decimate(rig, margin))
        cpu["decimate"].append(CPU_SECONDS[-1])
        if not same or rotation_key_count(rig) != closest[1]:
            print("a later round kept other keys than the first: FAIL")
            return 1
    for name, times in clock.items():
        print(f"  {name:9s} seconds by round: {' '.join(f'{t:.2f}' for t in times)}; processor: "
              f"{' '.join(f'{t:.2f}' for t in cpu[name])}")
    ratio = min(clock["decimate"]) / min(clock["ours"])
    print(f"  (best processor times: {min(cpu['decimate']) / max(min(cpu['ours']), 1e-9):.1f}x; the clock's "
          "ratio below is the goal's)")
    print(f"goal: >= {GOAL_SPEED_RATIO:g}x faster than {closest[0]} (best of {len(clock['ours'])} rounds each): "
          f"{ratio:.1f}x: {'PASS' if ratio >= GOAL_SPEED_RATIO else 'FAIL'}")
    return 0 if ok and fewer and ratio >= GOAL_SPEED_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
