"""`make demo`: Rotation Doctor's conversion on the demo data in demo/, headless.

1. glTF's AnimatedTriangle spins a full turn in five quaternion keys. Converting each key on its own
   (what a per-key script does) lands exactly on gimbal lock at two keys and loses the turn; Rotation
   Doctor converts it to XYZ Euler keeping the whole turn, and says how far the in-betweens moved.
2. CMU mocap 01_01 (31 bones, 2752 frames, ZYX Euler) is converted to quaternions and back, with the
   worst deviation of every pose, measured at every frame and half frame.

The converted scenes are saved as .blend files in the output folder (default: demo-output/).
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-demo-"))

import bpy  # noqa: E402  (after BLENDER_USER_RESOURCES, which it reads on import)
import addon_utils  # noqa: E402  (importable once bpy is)
import numpy as np  # noqa: E402

from rotation_doctor import animio, conversion, rotmath  # noqa: E402

DEMO = Path(__file__).resolve().parent.parent / "demo"


def table(rows, header):
    widths = [max(len(str(x)) for x in column) for column in zip(header, *rows)]
    line = "  ".join("{:<%d}" % w for w in widths)
    print("  " + line.format(*header))
    for row in rows:
        print("  " + line.format(*row))


def triangle(out):
    print("\n== 1. AnimatedTriangle.gltf: a full turn in five quaternion keys ==")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_scene_gltf2")
    bpy.ops.import_scene.gltf(filepath=str(DEMO / "AnimatedTriangle.gltf"))
    node = next(obj for obj in bpy.context.scene.objects if obj.animation_data)
    target = animio.RotationTarget(node)
    frames = animio.rotation_keyed_frames(target)
    q = animio.evaluate_rotation(target, frames)
    naive = np.degrees(rotmath.from_quaternion(q, "XYZ"))
    print("  Each key on its own (principal XYZ values; Y = +-90 is gimbal lock):")
    table([(f"{f:g}", *(f"{v:8.2f}" for v in row)) for f, row in zip(frames, naive)], ("frame", "X", "Y", "Z"))
    print(f"  From first to last key these values turn Z by {naive[-1, 2] - naive[0, 2]:.0f} degrees: the turn is lost.")

    report = conversion.convert_targets([target], conversion.ConversionOptions("XYZ", "ADAPTIVE"))
    result = report.converted[0]
    converted = np.degrees(animio.evaluate_rotation(target, frames))
    print("\n  Rotation Doctor, QUATERNION -> XYZ (adaptive, tolerance 0.1 degrees), at the same frames:")
    table([(f"{f:g}", *(f"{v:8.2f}" for v in row)) for f, row in zip(frames, converted)], ("frame", "X", "Y", "Z"))
    print(f"  {report.summary()}")
    print(f"  Keys: {result.keys_before} before, {result.keys_after} after; the whole turn is kept.")
    save(out / "animated_triangle_xyz.blend")


def mocap(out):
    print("\n== 2. CMU mocap 01_01.bvh: 31 bones, ZYX Euler -> QUATERNION -> ZYX ==")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(DEMO / "01_01.bvh"), rotate_mode="NATIVE")
    rig = bpy.context.object
    targets = list(animio.targets_with_rotation_animation([rig]))
    frames = animio.rotation_keyed_frames(targets[0])
    margins = np.stack([rotmath.gimbal_margin(animio.evaluate_rotation(t, frames), "ZYX") for t in targets])
    print(f"  {len(targets)} bones, {len(frames)} keyed frames; {int((margins < 10).any(axis=0).sum())} frames "
          f"have a bone within 10 degrees of ZYX gimbal lock (closest: {margins.min():.2f} degrees).")
    rows = []
    for mode in ("QUATERNION", "ZYX"):
        start = time.perf_counter()
        report = conversion.convert_targets(targets, conversion.ConversionOptions(mode, "KEYS"))
        seconds = time.perf_counter() - start
        worst = report.worst
        at_keys = max(r.worst_at_keys_deg for r in report.converted)
        rows.append((f"-> {mode}", len(report.converted), sum(r.keys_after for r in report.converted),
                     f"{at_keys:.1e}", f"{worst.worst_deviation_deg:.2f}",
                     f"{worst.label} @ {worst.worst_frame:g}", f"{seconds:.2f} s"))
    table(rows, ("conversion", "bones", "keys", "worst at keys", "worst anywhere", "where", "time"))
    print("  Degrees, over every bone at every frame and half frame, as Blender evaluates the curves.")
    worst_target = next(t for t in targets if t.label == worst.label)
    around = np.array([np.floor(worst.worst_frame), np.ceil(worst.worst_frame)])
    jump = rotmath.angle_between(*rotmath.to_quaternion(animio.evaluate_rotation(worst_target, around), "ZYX"))
    print(f"  Keys are exact. Between frames {around[0]:g} and {around[1]:g} {worst.label} turns {jump:.0f} degrees in one"
          "\n  frame: across a jump that large, Euler and quaternion curves cannot take the same path.")
    save(out / "cmu_01_01_roundtrip.blend")


def save(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".blend.tmp")
    bpy.ops.wm.save_as_mainfile(filepath=str(temporary), check_existing=False, compress=True)
    temporary.replace(path)
    print(f"  saved {path}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("demo-output"), help="folder for the results")
    args = parser.parse_args(argv)
    print(f"Rotation Doctor demo on Blender {bpy.app.version_string}")
    triangle(args.out.resolve())
    mocap(args.out.resolve())
    print(f"\nResults in {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
