"""The headless front end: same arguments, output and exit codes through python -m and the CLI handler."""

import json
import os
import subprocess
import sys
from pathlib import Path

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, batch

# Absolute: the commands below run in a temporary folder, and make passes SHARED=../shared.
SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")).resolve() / "data"


@pytest.fixture
def spin_blend(empty_scene, tmp_path):
    """A .blend with an XYZ spin of 720 degrees on an empty and a quaternion bone."""
    spinner = rigs.new_empty("Spinner")
    rigs.key_rotation(spinner, "XYZ", [1, 50, 100], np.radians([(20, 10, 0), (20, 10, 360), (20, 10, 720)]))
    rig = rigs.new_armature(["Arm", "Leg"])
    rigs.key_rotation(rig.pose.bones["Arm"], "QUATERNION", [1, 30], [(1, 0, 0, 0), (0.7, 0.7, 0, 0)])
    path = tmp_path / "spin.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def run_module(*args, cwd):
    """`python -m rotation_doctor ARGS` in a fresh interpreter of this venv."""
    return subprocess.run([sys.executable, "-m", "rotation_doctor", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_convert_through_python_m_writes_the_output_and_a_report(spin_blend, tmp_path):
    out, report = tmp_path / "out.blend", tmp_path / "report.json"
    before = spin_blend.read_bytes()
    done = run_module("convert", spin_blend, "--to", "ZXY", "-o", out, "--json", report, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Converted 2 targets to ZXY (adaptive)" in done.stdout
    assert "Read blend" not in done.stdout  # Blender's own chatter goes to stderr
    assert spin_blend.read_bytes() == before  # the input is never written without --in-place
    data = json.loads(report.read_text())
    assert data["schema"] == 1 and data["tool"] == "rotation_doctor" and data["blender"] == bpy.app.version_string.split()[0]
    targets = {(t["object"], t["bone"]): t for t in data["files"][0]["targets"]}
    assert targets[("Spinner", None)]["rotation_mode"] == "ZXY"
    assert targets[("Spinner", None)]["worst_deviation_deg"] <= 0.1
    assert targets[("Rig", "Arm")]["from_mode"] == "QUATERNION"
    assert data["summary"] == {"files": 1, "targets": 2, "converted": 2,
                               "worst_deviation_deg": max(t["worst_deviation_deg"] for t in targets.values()),
                               "skipped": 0, "files_with_errors": 0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.blend", "report.json", "spin.blend"]

    bpy.ops.wm.open_mainfile(filepath=str(out))
    spinner = animio.RotationTarget(bpy.data.objects["Spinner"])
    assert spinner.rotation_mode == "ZXY"
    z_turn = np.degrees(np.ptp(animio.evaluate_rotation(spinner, np.arange(1, 101))[:, 2]))
    assert z_turn == pytest.approx(720, abs=0.5)


def test_the_cli_handler_gives_the_same_report_as_python_m(spin_blend, tmp_path):
    module_report, handler_report = tmp_path / "m.json", tmp_path / "h.json"
    assert run_module("convert", spin_blend, "--to", "QUATERNION", "-o", tmp_path / "m.blend",
                      "--json", module_report, "--quiet", cwd=tmp_path).returncode == 0
    assert batch.cli_command(["convert", str(spin_blend), "--to", "QUATERNION", "-o", str(tmp_path / "h.blend"),
                              "--json", str(handler_report), "--quiet"]) == 0
    first, second = json.loads(module_report.read_text()), json.loads(handler_report.read_text())
    for report in (first, second):
        report["files"][0].pop("output")
    assert first == second


def test_in_place_overwrites_the_input_atomically(spin_blend, tmp_path):
    assert batch.main(["convert", str(spin_blend), "--to", "AXIS_ANGLE", "--in-place", "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spin.blend"]
    bpy.ops.wm.open_mainfile(filepath=str(spin_blend))
    assert bpy.data.objects["Spinner"].rotation_mode == "AXIS_ANGLE"


@pytest.mark.parametrize("make_args, message", [
    (lambda d: ["convert", d / "missing.blend", "--to", "XYZ", "--in-place"], "no such file"),
    (lambda d: ["convert", d, "--to", "XYZ", "-o", d / "x.blend"], "is a directory"),
    (lambda d: ["convert", d / "empty.blend", "--to", "XYZ", "-o", d / "x.blend"], "cannot be read"),
    (lambda d: ["convert", d / "corrupt.blend", "--to", "XYZ", "-o", d / "x.blend"], "cannot be read"),
    (lambda d: ["convert", d / "notes.txt", "--to", "XYZ", "-o", d / "x.blend"], "unsupported file type .txt"),
    (lambda d: ["convert", d / "spin.blend", "--to", "EULER", "-o", d / "x.blend"], "invalid choice: 'EULER'"),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "spin.blend"], "-o points at the input"),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ"], "one of the arguments -o/--output --in-place is required"),
    (lambda d: ["frobnicate", d / "spin.blend"], "invalid choice: 'frobnicate'"),
])
def test_bad_input_is_one_line_on_stderr_and_exit_2(spin_blend, tmp_path, make_args, message):
    (tmp_path / "empty.blend").write_bytes(b"")
    (tmp_path / "corrupt.blend").write_bytes(b"BLENDER-v500 but not really" * 10)
    (tmp_path / "notes.txt").write_text("hello")
    before = spin_blend.read_bytes()
    done = run_module(*make_args(tmp_path), cwd=tmp_path)
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and message in errors[0], done.stderr
    assert "Traceback" not in done.stderr
    assert spin_blend.read_bytes() == before
    assert not (tmp_path / "x.blend").exists()


@pytest.mark.skipif(not (SHARED_DATA / "01_01.bvh").exists() and os.environ.get("CI") != "true",
                    reason="../shared/data is not here")
def test_convert_imports_a_bvh_and_writes_a_blend(tmp_path):
    out = tmp_path / "mocap.blend"
    done = run_module("convert", SHARED_DATA / "01_01.bvh", "--to", "QUATERNION", "--method", "KEYS",
                      "--bones", "*Arm*", "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Converted 4 targets to QUATERNION (keys)" in done.stdout  # LeftArm, LeftForeArm, RightArm, RightForeArm
    assert out.exists()


# --- analyze, fix, rebake, and the documented report schema ------------------------------------------

NUMBER = (int, float)
ANALYSIS_TARGET_KEYS = {"object": str, "bone": (str, type(None)), "action": (str, type(None)),
                        "rotation_mode": str, "frame_range": list, "keys": int, "gimbal_order": str,
                        "gimbal_regions": list, "quaternion_flips": list, "euler_discontinuities": list,
                        "order_ranking": list, "best_order": str}


def check_schema(report, target_keys, summary_keys):
    """The report's shape as README.md documents it (schema 1): keys present with the right types."""
    assert report["schema"] == 1 and report["tool"] == "rotation_doctor"
    assert isinstance(report["version"], str) and isinstance(report["blender"], str)
    assert set(summary_keys) <= set(report["summary"]) and report["summary"]["files"] == len(report["files"])
    for entry in report["files"]:
        assert isinstance(entry["path"], str)
        for target in entry["targets"]:
            for key, kind in target_keys.items():
                assert isinstance(target[key], kind), (key, target[key])
            for region in target.get("gimbal_regions", []):
                assert set(region) == {"start", "end", "peak_frame", "min_margin_deg"}
                assert region["start"] <= region["peak_frame"] <= region["end"]
            for jump in target.get("euler_discontinuities", []):
                assert {"frame", "channel", "jump_deg"} <= set(jump) and jump["channel"] in (0, 1, 2)
            for score in target.get("order_ranking", []):
                assert set(score) == {"order", "worst_margin_deg", "frames_in_lock"}
            if "order_ranking" in target:
                assert [s["order"] for s in target["order_ranking"]][0] == target["best_order"]


def _needs_shared():
    return pytest.mark.skipif(not (SHARED_DATA / "01_01.bvh").exists() and os.environ.get("CI") != "true",
                              reason="../shared/data is not here")


@_needs_shared()
@pytest.mark.parametrize("rotate_mode, flips, regions", [("QUATERNION", 16, True), ("NATIVE", 0, True)])
def test_analyze_mocap_in_both_rotate_modes_with_strict(tmp_path, rotate_mode, flips, regions):
    report_path = tmp_path / "analysis.json"
    done = run_module("analyze", SHARED_DATA / "01_01.bvh", "--bvh-rotate-mode", rotate_mode,
                      "--json", report_path, "--strict", "--quiet", cwd=tmp_path)
    assert done.returncode == 1, done.stderr  # findings present, and --strict makes that a failure
    report = json.loads(report_path.read_text())
    check_schema(report, ANALYSIS_TARGET_KEYS,
                 ("targets", "gimbal_regions", "quaternion_flips", "euler_discontinuities"))
    assert report["summary"]["targets"] == 31
    assert report["summary"]["quaternion_flips"] == flips
    hips = next(t for t in report["files"][0]["targets"] if t["bone"] == "Hips")
    assert len(hips["quaternion_flips"]) == flips
    assert bool(report["summary"]["gimbal_regions"]) == regions
    assert f"{flips} quaternion sign flips" in done.stdout
    without_strict = run_module("analyze", SHARED_DATA / "01_01.bvh", "--bvh-rotate-mode", rotate_mode,
                                "--quiet", cwd=tmp_path)
    assert without_strict.returncode == 0


@_needs_shared()
def test_analyze_all_actions_of_a_gltf_with_several_animations(tmp_path):
    only_active = tmp_path / "active.json"
    every_action = tmp_path / "all.json"
    assert run_module("analyze", SHARED_DATA / "Fox.glb", "--json", only_active, "--quiet", cwd=tmp_path).returncode == 0
    assert run_module("analyze", SHARED_DATA / "Fox.glb", "--all-actions", "--json", every_action, "--quiet",
                      cwd=tmp_path).returncode == 0
    active = json.loads(only_active.read_text())["files"][0]["targets"]
    every = json.loads(every_action.read_text())["files"][0]["targets"]
    assert len({t["action"] for t in active}) == 1
    assert len({t["action"] for t in every}) == 3  # Survey, Walk and Run
    assert len(every) > len(active)
    check_schema(json.loads(every_action.read_text()), ANALYSIS_TARGET_KEYS, ("targets",))


@_needs_shared()
def test_analyze_the_animated_triangle_finds_its_two_locked_keys(tmp_path):
    done = run_module("analyze", SHARED_DATA / "AnimatedTriangle.gltf", "--json", tmp_path / "t.json",
                      "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    target = json.loads((tmp_path / "t.json").read_text())["files"][0]["targets"][0]
    assert target["rotation_mode"] == "QUATERNION" and target["gimbal_order"] == "XYZ"
    assert len(target["gimbal_regions"]) == 2
    assert min(r["min_margin_deg"] for r in target["gimbal_regions"]) < 1e-3


@_needs_shared()
def test_fix_removes_the_mocap_sign_flips_and_keeps_every_pose(tmp_path):
    fixed, report_path = tmp_path / "fixed.blend", tmp_path / "fix.json"
    done = run_module("fix", SHARED_DATA / "01_01.bvh", "--bvh-rotate-mode", "QUATERNION", "--flips",
                      "-o", fixed, "--json", report_path, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Removed 16 sign flips on 01_01 / Hips" in done.stdout
    report = json.loads(report_path.read_text())
    check_schema(report, {"object": str, "worst_deviation_deg": NUMBER}, ("targets", "worst_deviation_deg"))
    assert report["summary"]["problems_fixed"] == 16
    assert report["summary"]["worst_deviation_deg"] < 1e-4
    again = run_module("analyze", fixed, "--strict", "--quiet", "--json", tmp_path / "again.json", cwd=tmp_path)
    assert json.loads((tmp_path / "again.json").read_text())["summary"]["quaternion_flips"] == 0


def test_rebake_writes_slerp_curves_and_reports_the_deviation(spin_blend, tmp_path):
    out, report_path = tmp_path / "slerp.blend", tmp_path / "rebake.json"
    done = run_module("rebake", spin_blend, "--interpolation", "SLERP", "--step", "2", "-o", out,
                      "--json", report_path, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    report = json.loads(report_path.read_text())
    check_schema(report, {"object": str, "worst_deviation_deg": NUMBER, "worst_frame": (float, int, type(None))},
                 ("targets", "rebaked"))
    arm = next(t for t in report["files"][0]["targets"] if t["bone"] == "Arm")
    assert arm["status"] == "rebaked" and arm["worst_deviation_deg"] < 0.1
    assert out.exists()


def test_bad_analysis_options_exit_2(spin_blend, tmp_path):
    for args in (["analyze", spin_blend, "--threshold", "120"], ["analyze", spin_blend, "--order", "QUATERNION"],
                 ["analyze", spin_blend, tmp_path / "missing.bvh"]):
        done = run_module(*args, cwd=tmp_path)
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr


@_needs_shared()
def test_convert_a_gltf_converts_the_actions_in_its_nla_strips_too(tmp_path):
    out, report_path, again = tmp_path / "fox.blend", tmp_path / "convert.json", tmp_path / "again.json"
    done = run_module("convert", SHARED_DATA / "Fox.glb", "--to", "ZXY", "-o", out, "--json", report_path,
                      "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "with 2 NLA actions" in done.stdout
    targets = json.loads(report_path.read_text())["files"][0]["targets"]
    animation = lambda t: t["action"].split("_")[0]  # the 4.2 importer names them "Walk_root"
    assert {animation(t) for t in targets} == {"Survey", "Walk", "Run"}
    assert all(t["status"] == "converted" and t["worst_deviation_deg"] <= 0.1 + 1e-3 for t in targets)
    assert run_module("analyze", out, "--all-actions", "--json", again, "--quiet", cwd=tmp_path).returncode == 0
    analysed = json.loads(again.read_text())["files"][0]["targets"]
    assert {animation(t) for t in analysed} == {"Survey", "Walk", "Run"}
    assert {t["rotation_mode"] for t in analysed} == {"ZXY"}
