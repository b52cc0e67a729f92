"""`make demo`: the headless front end on the demo data in demo/, as a TD would run it.

1. CMU mocap 01_01 imported with quaternions (the BVH importer leaves sign flips in): analyze, fix,
   analyze the fixed file again; the before and after tables show the flips gone.
2. glTF's AnimatedTriangle (a full turn in five quaternion keys; converting each key on its own lands
   on gimbal lock twice and loses the turn) converted to XYZ Euler with the turn kept, and the
   worst deviation of the motion reported.

Every step is `rotation_doctor SUBCOMMAND ...`, the same command as `python -m rotation_doctor` and
`blender -b -c rotation_doctor`. The fixed and converted .blend files and the JSON reports are left in
the output folder (default: demo-output/).
"""

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-demo-"))

from rotation_doctor.cli import batch, tables  # noqa: E402  (after BLENDER_USER_RESOURCES, which bpy reads)

DEMO = Path(__file__).resolve().parent.parent / "demo"


def step(title, arguments):
    print(f"\n$ rotation_doctor {' '.join(str(a) for a in arguments)}    # {title}")
    sys.stdout.flush()
    status = batch.main([str(a) for a in arguments])
    if status not in (batch.EXIT_OK, batch.EXIT_FINDINGS):
        raise SystemExit(f"demo: the step '{title}' failed with exit status {status}")
    return status


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("demo-output"), help="folder for the results")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    mocap, triangle = DEMO / "01_01.bvh", DEMO / "AnimatedTriangle.gltf"

    print("Rotation Doctor demo: analyze, fix and re-analyze CMU mocap; convert a full turn to Euler.")
    step("before: what is wrong", ["analyze", mocap, "--bvh-rotate-mode", "QUATERNION", "--strict", "--quiet",
                                   "--json", out / "01_01_before.json"])
    step("fix the sign flips", ["fix", mocap, "--bvh-rotate-mode", "QUATERNION", "--flips", "--quiet",
                                "-o", out / "01_01_fixed.blend", "--json", out / "01_01_fix.json"])
    step("after: the same check on the fixed file", ["analyze", out / "01_01_fixed.blend", "--strict", "--quiet",
                                                     "--json", out / "01_01_after.json"])
    step("a full quaternion turn to XYZ Euler", ["convert", triangle, "--to", "XYZ", "--quiet",
                                                 "-o", out / "animated_triangle_xyz.blend",
                                                 "--json", out / "animated_triangle_convert.json"])

    before = json.loads((out / "01_01_before.json").read_text())["summary"]
    after = json.loads((out / "01_01_after.json").read_text())["summary"]
    fix_report = json.loads((out / "01_01_fix.json").read_text())
    fixed = fix_report["summary"]
    at_keys = max((target.get("worst_at_keys_deg", 0.0) for entry in fix_report["files"]
                   for target in entry["targets"] if target["status"] == "fixed"), default=0.0)
    print("\n== before and after the fix ==")
    tables.print_table([(name, before[key], after[key]) for name, key in (
        ("gimbal-lock regions", "gimbal_regions"), ("quaternion sign flips", "quaternion_flips"),
        ("Euler discontinuities", "euler_discontinuities"))], ("CMU 01_01 (quaternion import)", "before", "after"))
    print(f"  The fix kept every pose at its keys (moved by at most {at_keys:.2g} degrees); in between, the "
          f"flipped intervals\n  now turn the short way (up to {fixed['worst_deviation_deg']:.3g} degrees from "
          "the long way they took). The gimbal-lock regions stay:\n  they are where the motion itself passes "
          "near lock in XYZ; see each target's best order in the report.")
    print(f"\nResults in {out}:")
    for path in sorted(out.iterdir()):
        print(f"  {path.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
