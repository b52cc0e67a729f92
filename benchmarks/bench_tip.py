"""Where Simplify's keys go with a tolerance at bone tips, against the angle mode, on real motion capture.

One run, one process: ``../shared/data/01_01.bvh`` (CMU, 120 fps, 31 bones, keys on every frame) is
imported fresh for each mode (QUATERNION by default, its sign flips fixed first as Clean Up does; the scene's
unit scale set to CMU's 0.056444 m per unit, ``--metres-per-unit``), then simplified

- by angle: ``SimplifyOptions(tolerance_deg=0.1)``;
- at the tips: ``SimplifyOptions(tolerance_cm=0.1)``.

For each: the keys kept per bone, the time of the call, the worst angle it reported, and how far every
bone's head and tail moved, measured with Blender's own pose evaluation (``scene.frame_set(f,
subframe=s)``, then ``PoseBone.matrix``: the head and the tail, armature space, in centimetres) at every
quarter frame and at random sub-frames (fixed seed). Goals: at the tips, every head and tail within 0.1 cm as Blender
shows it; fewer keys than the angle mode at the ends of the chains (feet, hands, fingers, head) and more
on the bones that carry the most below them (the hips and the spine).

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_tip.py``
(options: ``--rotate-mode NATIVE``, ``--tolerance-cm 0.1``, ``--tolerance-deg 0.1``, ``--random N``).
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

from rotation_doctor import animio  # noqa: E402
from rotation_doctor.operations import fixes, simplify  # noqa: E402

MOCAP = Path(os.environ.get("ROTATION_DOCTOR_SHARED", "/work/shared")) / "data" / "01_01.bvh"
FLOAT_NOISE_CM = 1e-3
CHAIN_ENDS = ("LeftToeBase", "RightToeBase", "Head", "LFingers", "RFingers", "LThumb", "RThumb", "LeftHand",
              "RightHand")
CARRIERS = ("Hips", "LowerBack", "Spine", "Spine1")


def load(rotate_mode, metres_per_unit):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(MOCAP), rotate_mode=rotate_mode)
    bpy.context.scene.unit_settings.scale_length = metres_per_unit
    rig = bpy.context.object
    targets = [animio.RotationTarget(rig, bone.name) for bone in rig.pose.bones]
    if rotate_mode == "QUATERNION":
        fixes.fix_quaternion_flips(targets)
    return rig, targets


def points_shown(rig, frames):
    """(N, B, 2, 3): each bone's head and tail as Blender poses them at `frames` (armature space), from its
    pose matrix (``PoseBone.matrix``: the head its translation, the tail its Y axis at the bone's length)."""
    scene, count = bpy.context.scene, len(rig.pose.bones)
    lengths = np.array([bone.length for bone in rig.pose.bones])
    matrices = np.empty(count * 16, dtype=np.float32)
    points = np.empty((len(frames), count, 2, 3))
    for i, frame in enumerate(frames):
        scene.frame_set(int(np.floor(frame)), subframe=float(frame - np.floor(frame)))
        rig.pose.bones.foreach_get("matrix", matrices)
        columns = matrices.reshape(count, 4, 4)  # (foreach_get gives each matrix column by column)
        points[i, :, 0] = columns[:, 3, :3]
        points[i, :, 1] = columns[:, 3, :3] + columns[:, 1, :3] * lengths[:, None]
    return points


def run_mode(args, options):
    rig, targets = load(args.rotate_mode, args.metres_per_unit)
    keyed = animio.RotationSource(targets[0]).keyed_frames
    first, last = float(keyed[0]), float(keyed[-1])
    frames = np.unique(np.concatenate([np.arange(first, last + 1e-9, 0.25),
                                       np.random.default_rng(0).uniform(first, last, args.random)]))
    before = points_shown(rig, frames)
    start = time.perf_counter()
    report = simplify.simplify_targets(targets, options)
    seconds = time.perf_counter() - start
    cm_per_unit = 100.0 * args.metres_per_unit * max(rig.scale)
    drift = np.linalg.norm(points_shown(rig, frames) - before, axis=-1).max(axis=(0, 2)) * cm_per_unit
    keys = {result.bone_name: result.keys_after for result in report.results}
    print(f"  {report.summary()}")
    print(f"  {seconds:.2f} s; Blender shows the heads and tails within {drift.max():.4f} cm "
          f"({len(frames)} quarter and random frames)")
    return keys, dict(zip([bone.name for bone in rig.pose.bones], drift)), report


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--rotate-mode", default="QUATERNION", choices=("QUATERNION", "NATIVE"))
    parser.add_argument("--tolerance-cm", type=float, default=0.1)
    parser.add_argument("--tolerance-deg", type=float, default=0.1)
    parser.add_argument("--metres-per-unit", type=float, default=0.056444)
    parser.add_argument("--random", type=int, default=2000)
    args = parser.parse_args(argv)
    print(f"{MOCAP.name} ({args.rotate_mode}), {args.metres_per_unit} m per unit")
    print(f"by angle, {args.tolerance_deg} degrees:")
    angle_keys, angle_drift, _ = run_mode(args, simplify.SimplifyOptions(args.tolerance_deg))
    print(f"at the tips, {args.tolerance_cm} cm:")
    tip_keys, tip_drift, tip_report = run_mode(args, simplify.SimplifyOptions(tolerance_cm=args.tolerance_cm))
    print(f"\n  {'bone':<16}{'keys by angle':>14}{'at tips':>9}{'tips moved by angle':>21}{'at tips (cm)':>14}")
    for name in angle_keys:
        print(f"  {name:<16}{angle_keys[name]:>14}{tip_keys[name]:>9}{angle_drift[name]:>21.4f}{tip_drift[name]:>14.4f}")
    total = sum(r.keys_before for r in tip_report.results)
    print(f"  {'all':<16}{sum(angle_keys.values()):>14}{sum(tip_keys.values()):>9}"
          f"{max(angle_drift.values()):>21.4f}{max(tip_drift.values()):>14.4f}   of {total} keys")
    goals = {
        f"at the tips, every head and tail within {args.tolerance_cm} cm as Blender shows it":
            max(tip_drift.values()) <= args.tolerance_cm + FLOAT_NOISE_CM,
        "fewer keys than by angle at the ends of the chains":
            sum(tip_keys[name] for name in CHAIN_ENDS) < sum(angle_keys[name] for name in CHAIN_ENDS),
        "more keys than by angle on the hips and the spine":
            sum(tip_keys[name] for name in CARRIERS) > sum(angle_keys[name] for name in CARRIERS),
    }
    for goal, held in goals.items():
        print(f"{'PASS' if held else 'FAIL'}: {goal}")
    return 0 if all(goals.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
