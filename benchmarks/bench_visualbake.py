"""Visual bake: ``visualbake.bake_visual`` against ``nla.bake(visual_keying=True)``.

One run, one process. A source armature of 50 bones keyed every 10 frames over 1000 frames (smooth random
quaternions, fixed seed) drives a second armature of 50 bones, each with a Copy Rotation constraint on
its namesake (half the baked bones in QUATERNION, half in XYZ). Each contender starts from a freshly
built scene:

- Blender's: ``nla.bake(frame 1..1000, visual_keying=True, only_selected=True, bake_types={'POSE'},
  channel_types={'ROTATION'})`` in pose mode with every bone selected;
- ours: ``visualbake.bake_visual`` on the 50 bones (adaptive, tolerance 0.1 degrees).

Each contender runs ``--repeat`` times (3 by default), alternating, each time on a freshly built scene;
the best time of each counts (the machine is shared). For each: the time of the call alone, the rotation keys written, and the worst angle between what the
constraints showed (each bone's constrained matrix in local space, ``convert_space``, before the bake)
and what the bones play with their constraints muted afterwards (``matrix_basis``), at every frame.
Goals: ours at most a third of nla.bake's keys, at least 1.2x faster, within 0.1 degrees.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_visualbake.py``
(``--bones N --frames N`` for a smaller run). Exit status 0 when every goal passes, 1 otherwise.
"""

import argparse
import os
import sys
import tempfile
import time

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402

from rotation_doctor import animio, rotmath  # noqa: E402
from rotation_doctor.operations import visualbake  # noqa: E402
from rigs_for_benchmarks import build_rig, select_bones_in_pose_mode  # noqa: E402

TOLERANCE_DEG = 0.1
MEASUREMENT_NOISE_DEG = 1e-3
GOAL_KEY_SHARE = 1.0 / 3.0
GOAL_SPEED_RATIO = 1.2


def build_scene(bone_count, last_frame):
    """The source rig (keyed) and the constrained rig to bake; returns the constrained rig."""
    source, names = build_rig(bone_count, last_frame, 10, key_last_frame=True)
    armature = bpy.data.armatures.new("Baked")
    baked = bpy.data.objects.new("Baked", armature)
    bpy.context.scene.collection.objects.link(baked)
    bpy.context.view_layer.objects.active = baked
    bpy.ops.object.mode_set(mode="EDIT")
    for i, name in enumerate(names):
        bone = armature.edit_bones.new(name)
        bone.head, bone.tail = (i * 0.3, 2.0, 0.0), (i * 0.3, 2.0, 0.5)
    bpy.ops.object.mode_set(mode="OBJECT")
    for i, pose_bone in enumerate(baked.pose.bones):
        pose_bone.rotation_mode = "QUATERNION" if i % 2 == 0 else "XYZ"
        copy = pose_bone.constraints.new("COPY_ROTATION")
        copy.target, copy.subtarget = source, pose_bone.name
        copy.owner_space = copy.target_space = "LOCAL"
    return baked


def shown(rig, frames):
    """(N, bones, 4): each bone's constrained rotation in local space, through mathutils."""
    scene, result = bpy.context.scene, np.empty((len(frames), len(rig.pose.bones), 4))
    for i, frame in enumerate(frames):
        scene.frame_set(int(frame))
        for j, bone in enumerate(rig.pose.bones):
            local = rig.convert_space(pose_bone=bone, matrix=bone.matrix, from_space="POSE", to_space="LOCAL")
            result[i, j] = tuple(local.to_quaternion())
    return result


def played_without_constraints(rig, frames):
    for bone in rig.pose.bones:
        for constraint in bone.constraints:
            constraint.mute = True
    scene, result = bpy.context.scene, np.empty((len(frames), len(rig.pose.bones), 4))
    for i, frame in enumerate(frames):
        scene.frame_set(int(frame))
        for j, bone in enumerate(rig.pose.bones):
            result[i, j] = tuple(bone.matrix_basis.to_quaternion())
    return result


def rotation_keys(rig):
    return sum(len(fc.keyframe_points) for t in animio.object_and_bone_targets(rig)
               for fc in animio.rotation_fcurves(t) if fc is not None)


def run_nla_bake(rig, last_frame):
    select_bones_in_pose_mode(rig, [bone.name for bone in rig.pose.bones])
    started = time.perf_counter()
    bpy.ops.nla.bake(frame_start=1, frame_end=last_frame, only_selected=True, visual_keying=True,
                     bake_types={"POSE"}, channel_types={"ROTATION"})
    elapsed = time.perf_counter() - started
    bpy.ops.object.mode_set(mode="OBJECT")
    return elapsed


def run_ours(rig):
    targets = [animio.RotationTarget(rig, bone.name) for bone in rig.pose.bones]
    started = time.perf_counter()
    report = visualbake.bake_visual(targets, visualbake.BakeOptions(tolerance_deg=TOLERANCE_DEG))
    return time.perf_counter() - started, report


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bones", type=int, default=50)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs of each contender, alternating, each on a fresh scene; the best time counts")
    args = parser.parse_args()
    frames = np.arange(1, args.frames + 1, dtype=float)

    rig = build_scene(args.bones, args.frames)
    reference = shown(rig, frames)
    times_nla, times_ours = [], []
    repeat = max(1, args.repeat)
    for run in range(repeat):
        rig = build_scene(args.bones, args.frames)
        times_nla.append(run_nla_bake(rig, args.frames))
        if run == repeat - 1:  # (every run bakes the same keys: measured once)
            keys_nla = rotation_keys(rig)
            worst_nla = float(rotmath.angle_between(reference, played_without_constraints(rig, frames)).max())
        rig = build_scene(args.bones, args.frames)
        seconds, report = run_ours(rig)
        times_ours.append(seconds)
    keys_ours = rotation_keys(rig)
    worst_ours = float(rotmath.angle_between(reference, played_without_constraints(rig, frames)).max())
    seconds_nla, seconds_ours = min(times_nla), min(times_ours)

    print(f"{args.bones} bones x {args.frames} frames, a Copy Rotation constraint on each")
    pairs = [n / o for n, o in zip(times_nla, times_ours)]
    print(f"  best of {len(times_nla)} alternating runs each; per-run ratios {min(pairs):.2f}-{max(pairs):.2f}")
    print(f"  ours: {report.summary()}")
    print(f"  {'contender':28s} {'keys':>8s} {'worst deg':>10s} {'seconds':>8s}")
    print(f"  {'nla.bake(visual_keying)':28s} {keys_nla:8d} {worst_nla:10.4f} {seconds_nla:8.3f}")
    print(f"  {'ours (bake_visual 0.1°)':28s} {keys_ours:8d} {worst_ours:10.4f} {seconds_ours:8.3f}")
    share, ratio = keys_ours / keys_nla, seconds_nla / seconds_ours
    ok_keys, ok_speed = share <= GOAL_KEY_SHARE, ratio >= GOAL_SPEED_RATIO
    ok_fidelity = worst_ours <= TOLERANCE_DEG + MEASUREMENT_NOISE_DEG
    print(f"goal: at most a third of nla.bake's keys: {share:.3f}: {'PASS' if ok_keys else 'FAIL'}")
    print(f"goal: >= {GOAL_SPEED_RATIO}x faster than nla.bake: {ratio:.2f}x: {'PASS' if ok_speed else 'FAIL'}")
    print(f"goal: within {TOLERANCE_DEG}° of the visual motion with the constraints muted: {worst_ours:.4f}°: "
          f"{'PASS' if ok_fidelity else 'FAIL'}")
    return 0 if ok_keys and ok_speed and ok_fidelity else 1


if __name__ == "__main__":
    sys.exit(main())
