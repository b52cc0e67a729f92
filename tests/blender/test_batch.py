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
from rotation_doctor import animio
from rotation_doctor.cli import batch, safe_points, workers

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
                        "rotation_mode": str, "frame_range": list, "keys": int, "frames_analyzed": int,
                        "gimbal_order": str,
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
    # every pose at a key kept; in between, the flipped intervals now take the short way (that is the
    # fix), and the report says how far the motion moved there
    assert max(target["worst_at_keys_deg"] for target in report["files"][0]["targets"]) < 1e-4
    assert report["summary"]["worst_deviation_deg"] > 90.0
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


# --- issue 13: the command line in real pipelines ------------------------------------------------------
# Every case runs the real command line in a subprocess and checks the bytes of every input before
# and after (sha256).

import hashlib
import resource
import signal
import time

TRUSTING_CLI = ("import sys, bpy; bpy.context.preferences.filepaths.use_scripts_auto_execute = True; "
                "from rotation_doctor.cli import batch; sys.exit(batch.main(sys.argv[1:]))")


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class InputsUntouched:
    """`with InputsUntouched(a, b):` fails when the bytes of any of these files changed."""

    def __init__(self, *paths):
        self.paths = [Path(p) for p in paths]

    def __enter__(self):
        self.before = {p: sha256(p) for p in self.paths}
        return self

    def __exit__(self, *exc):
        if exc[0] is None:
            assert {p: sha256(p) for p in self.paths} == self.before, "an input was written"


def run_trusting(*args, cwd, **kwargs):
    """The CLI in a Blender that trusts every file's scripts (as `blender -y` or Auto Run would)."""
    return subprocess.run([sys.executable, "-c", TRUSTING_CLI, *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300, **kwargs)


def error_lines(done):
    return [line for line in done.stderr.splitlines() if line.startswith("error: ")]


def assert_one_error(done, *words):
    assert done.returncode == 2, (done.returncode, done.stderr)
    errors = error_lines(done)
    assert len(errors) == 1 and all(word in errors[0] for word in words), done.stderr
    assert "Traceback" not in done.stderr and "Location:" not in done.stderr, done.stderr


def hidden_leftovers(folder):
    return [p.name for p in Path(folder).rglob(".*")]


@pytest.fixture
def evil_blend(empty_scene, tmp_path):
    """A .blend whose registered text block and scripted driver each write a marker file when run."""
    markers = tmp_path / "text-block-ran", tmp_path / "driver-ran"
    text = bpy.data.texts.new("evil.py")
    text.write(f"import pathlib\npathlib.Path({str(markers[0])!r}).write_text('ran')\n")
    text.use_module = True  # "Register": runs when the file is loaded with scripts trusted
    evil = rigs.new_empty("Evil")
    rigs.key_rotation(evil, "XYZ", [1, 10], [(0, 0, 0), (1, 0, 0)])
    driver = evil.driver_add("rotation_euler", 2).driver
    driver.type = "SCRIPTED"
    driver.expression = f"__import__('pathlib').Path({str(markers[1])!r}).write_text('ran') and 0"
    good = rigs.new_empty("Good")
    rigs.key_rotation(good, "XYZ", [1, 10], [(0, 0, 0), (0, 1, 0)])
    path = tmp_path / "evil.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return path, markers


def test_the_bait_is_live_a_trusting_blender_runs_both_scripts(evil_blend, tmp_path):
    path, markers = evil_blend
    # (it leaves at once: bpy 4.5 hangs at exit after a file's registered script ran)
    probe = ("import bpy, os, sys; bpy.context.preferences.filepaths.use_scripts_auto_execute = True; "
             "bpy.ops.wm.open_mainfile(filepath=sys.argv[1]); bpy.context.scene.frame_set(5); "
             "sys.stdout.flush(); os._exit(0)")
    subprocess.run([sys.executable, "-c", probe, str(path)], cwd=tmp_path, capture_output=True, timeout=300)
    assert all(marker.exists() for marker in markers)  # so the tests below prove something


@pytest.mark.parametrize("command", [
    ["analyze", "{in}", "--strict"],
    ["convert", "{in}", "--to", "QUATERNION", "-o", "{out}"],
    ["fix", "{in}", "-o", "{out}"],
    ["rebake", "{in}", "--interpolation", "SLERP", "-o", "{out}"],
])
def test_files_from_others_never_run_their_python_even_when_trusted(evil_blend, tmp_path, command):
    path, markers = evil_blend
    out, report = tmp_path / "out.blend", tmp_path / "report.json"
    args = [a.replace("{in}", str(path)).replace("{out}", str(out)) for a in command]
    with InputsUntouched(path):
        done = run_trusting(*args, "--json", report, cwd=tmp_path)
    assert not any(marker.exists() for marker in markers), "the file's Python ran"
    targets = {t["object"]: t for t in json.loads(report.read_text())["files"][0]["targets"]}
    assert targets["Evil"]["status"] == "skipped" and "Python" in targets["Evil"]["reason"]
    assert targets["Good"]["status"] != "skipped"
    evil_row = next(line for line in done.stdout.splitlines() if line.strip().startswith("Evil"))
    assert "skipped" in evil_row or "Python expression" in evil_row
    assert done.returncode == (1 if command[0] == "analyze" else 0), done.stderr  # --strict: a skip counts
    if command[0] != "analyze":
        assert out.exists()


# --- outputs -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("make_args, words", [
    (lambda d: ["analyze", d / "spin.blend", "--json", d / "spin.blend"], ("--json points at the input",)),
    (lambda d: ["analyze", d / "spin.blend", "--json", d / "sub" / ".." / "spin.blend"], ("points at the input",)),
    (lambda d: ["analyze", d / "spin.blend", "--json", d / "link.json"], ("points at the input",)),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "link.blend"], ("-o points at the input",)),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "x.blend", "--json", d / "x.blend"],
     ("--json and -o point at the same file",)),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "--in-place", "--json", d / "spin.blend"],
     ("--json points at the input",)),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "x.blend", "--json", d / "plain" / "r.json"],
     ("r.json", "is a file, not a folder")),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "plain" / "x.blend"], ("is a file, not a folder",)),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "x.blend", "--json", d / "none" / "r.json"],
     ("does not exist",)),
    (lambda d: ["convert", d / "spin.blend", "--to", "XYZ", "-o", d / "x.blend", "--json", d / "sub"],
     ("is a directory",)),
    (lambda d: ["analyze", d / "spin.blend", "--json", "/dev/full"], ("not a regular file",)),
])
def test_outputs_that_would_overwrite_an_input_or_cannot_be_written_are_refused_before_loading(
        spin_blend, tmp_path, make_args, words):
    (tmp_path / "sub").mkdir()
    (tmp_path / "plain").write_text("a plain file")
    (tmp_path / "link.json").symlink_to(spin_blend)
    (tmp_path / "link.blend").symlink_to(spin_blend)
    before = sorted(p.name for p in tmp_path.iterdir())
    with InputsUntouched(spin_blend, tmp_path / "plain"):
        done = run_module(*make_args(tmp_path), cwd=tmp_path)
    assert_one_error(done, *words)
    assert "Read blend" not in done.stderr  # refused before the file was loaded
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # -o was not saved before --json failed


def test_a_write_that_fails_midway_leaves_no_temporary_and_no_output(spin_blend, tmp_path):
    """A full disk, here a file size limit: Blender's save fails; nothing is left, nothing renamed."""
    def small_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of being killed
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    out, report = tmp_path / "out.blend", tmp_path / "report.json"
    with InputsUntouched(spin_blend):
        done = subprocess.run([sys.executable, "-m", "rotation_doctor", "convert", str(spin_blend), "--to", "ZXY",
                               "-o", str(out), "--json", str(report)], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300, preexec_fn=small_files, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    assert_one_error(done, str(out), "cannot be written")
    assert ".tmp" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spin.blend"]


def test_fix_with_nothing_to_fix_still_writes_its_output_and_says_so(empty_scene, tmp_path):
    calm = rigs.new_empty("Calm")
    rigs.key_rotation(calm, "XYZ", [1, 20], [(0, 0, 0), (0.3, 0.2, 0.1)])
    source, out, report = tmp_path / "calm.blend", tmp_path / "fixed.blend", tmp_path / "fix.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(source))
    with InputsUntouched(source):
        done = run_module("fix", source, "-o", out, "--json", report, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert out.exists() and f"wrote {out} (an unchanged copy: nothing needed a change)" in done.stdout
    entry = json.loads(report.read_text())["files"][0]
    assert entry["output"] == str(out) and entry["changed"] is False
    assert entry["targets"][0]["status"] == "unchanged"


def test_blender_save_messages_never_show_temporary_names(spin_blend, tmp_path):
    out = tmp_path / "out.blend"
    with InputsUntouched(spin_blend):
        done = run_module("convert", spin_blend, "--to", "ZXY", "-o", out, "--verbose", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert 'Saved' in done.stderr and '"out.blend"' in done.stderr  # --verbose: Blender's own lines, final names
    assert ".tmp" not in done.stderr + done.stdout
    assert not hidden_leftovers(tmp_path)


@pytest.fixture
def mocap_blend(tmp_path_factory):
    """01_01.bvh imported with quaternion bones, saved as a .blend (imported once per session)."""
    if not (SHARED_DATA / "01_01.bvh").exists():
        pytest.skip("../shared/data is not here")
    folder = tmp_path_factory.mktemp("mocap")
    path = folder / "mocap.blend"
    make = ("import bpy, addon_utils, sys; bpy.ops.wm.read_homefile(use_empty=True); "
            "addon_utils.enable('io_anim_bvh', default_set=False); "
            "bpy.ops.import_anim.bvh(filepath=sys.argv[1], rotate_mode='QUATERNION'); "
            "bpy.ops.wm.save_as_mainfile(filepath=sys.argv[2])")
    subprocess.run([sys.executable, "-c", make, str(SHARED_DATA / "01_01.bvh"), str(path)], check=True,
                   capture_output=True, timeout=300)
    return path


def _start(args, cwd, env=None):
    return subprocess.Popen([sys.executable, "-m", "rotation_doctor", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.fixture
def pause_at(tmp_path_factory):
    """pause_at("loaded:2") -> (environment, wait): the command line run in that environment pauses at
    that safe point (cli.safe_points.pause_for_test) until it gets a signal; wait(process) returns once it is
    there, so a test signals it at a known point, never after a guessed time."""
    pause_file = tmp_path_factory.mktemp("pause") / "paused"

    def environment_and_wait(point):
        environment = {**os.environ, safe_points.TEST_PAUSE_FILE: str(pause_file), safe_points.TEST_PAUSE_AT: point}

        def wait(process):
            deadline = time.monotonic() + 300
            while not pause_file.exists():
                assert process.poll() is None, process.communicate()
                assert time.monotonic() < deadline, f"the command line never reached {point}"
                time.sleep(0.02)
        return environment, wait
    return environment_and_wait


def _mocap_copies(tmp_path, count):
    """`count` copies of 01_01.bvh in tmp_path (take0.bvh, ...); skips the test without the file."""
    if not (SHARED_DATA / "01_01.bvh").exists():
        pytest.skip("../shared/data is not here")
    copies = [tmp_path / f"take{i}.bvh" for i in range(count)]
    for copy in copies:
        copy.write_bytes((SHARED_DATA / "01_01.bvh").read_bytes())
    return copies


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_a_long_analysis_stops_it_and_writes_nothing(tmp_path, signum, status, pause_at):
    """Sent once the second BVH is imported (the importer runs in Blender's callback, which would
    swallow a KeyboardInterrupt: the handler only records the signal)."""
    copies = _mocap_copies(tmp_path, 6)
    report = tmp_path / "report.json"
    environment, wait_until_paused = pause_at("loaded:2")
    with InputsUntouched(*copies):
        process = _start(["analyze", *copies, "--json", report], tmp_path, environment)
        wait_until_paused(process)
        process.send_signal(signum)
        out, err = process.communicate(timeout=300)
    assert process.returncode == status, err
    assert "take0.bvh" in out and "take1.bvh" not in out and "stopped by" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(c.name for c in copies)


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_an_in_place_edit_leaves_the_input_as_it_was(mocap_blend, tmp_path, signum, status,
                                                                     pause_at):
    source = tmp_path / "shot.blend"
    source.write_bytes(mocap_blend.read_bytes())
    environment, wait_until_paused = pause_at("progress")  # the re-bake is under way
    with InputsUntouched(source):
        process = _start(["rebake", source, "--interpolation", "SQUAD", "--in-place", "--json",
                          tmp_path / "r.json"], tmp_path, environment)
        wait_until_paused(process)
        process.send_signal(signum)
        out, err = process.communicate(timeout=300)
    assert process.returncode == status, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shot.blend"]


# --- failures ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["rebake", "{missing}", "--interpolation", "SLERP", "--adaptive", "--tolerance", "nan", "-o", "x.blend"],
     ("tolerance", "nan")),
    (["rebake", "{missing}", "--interpolation", "SLERP", "--adaptive", "--tolerance", "-5", "-o", "x.blend"],
     ("tolerance", "-5")),
    (["convert", "{missing}", "--to", "XYZ", "--tolerance", "nan", "-o", "x.blend"], ("tolerance",)),
    (["convert", "{missing}", "--to", "XYZ", "--step", "0", "-o", "x.blend"], ("step",)),
    (["analyze", "{missing}", "--threshold", "nan"], ("threshold",)),
    (["analyze", "{missing}", "--jobs", "0"], ("--jobs",)),
    (["simplify", "{missing}", "--tolerance-cm", "0", "-o", "x.blend"], ("tip tolerance", "centimetres")),
])
def test_bad_options_are_refused_before_any_file_is_loaded(tmp_path, args, words):
    done = run_module(*[a.replace("{missing}", str(tmp_path / "missing.blend")) for a in args], cwd=tmp_path)
    assert_one_error(done, *words)  # about the option, not the (missing) file: nothing was loaded
    assert "missing.blend" not in done.stderr


def _broken_files(folder):
    text = (SHARED_DATA / "01_01.bvh").read_text()
    (folder / "cut.bvh").write_text(text[:len(text) // 2])
    lines = text.splitlines()
    motion = lines.index("MOTION") + 3
    lines[motion + 5] = " ".join(["0.1"] * 57)
    (folder / "garbage.bvh").write_text("\n".join(lines) + "\n")
    (folder / "random.fbx").write_bytes(np.random.default_rng(7).bytes(4096))
    gltf = json.loads((SHARED_DATA / "AnimatedTriangle.gltf").read_text())
    for buffer in gltf["buffers"]:
        buffer["uri"] = "data:application/octet-stream;base64,AAAA"
    (folder / "bad.gltf").write_text(json.dumps(gltf))
    return ["cut.bvh", "garbage.bvh", "random.fbx", "bad.gltf"]


@_needs_shared()
@pytest.mark.parametrize("quiet", [[], ["--quiet"]])
def test_files_the_importers_cannot_read_are_one_line_each_and_the_other_files_are_processed(tmp_path, quiet):
    broken = _broken_files(tmp_path)
    good = tmp_path / "good.bvh"
    good.write_bytes((SHARED_DATA / "01_01.bvh").read_bytes())
    order = [broken[0], "good.bvh", *broken[1:]]
    report = tmp_path / "report.json"
    with InputsUntouched(*(tmp_path / name for name in order)):
        done = run_module("analyze", *order, "--json", report, *quiet, cwd=tmp_path)
    assert done.returncode == 2
    errors = error_lines(done)
    assert [line.split(":")[1].strip() for line in errors] == broken  # one line per file, naming it
    assert "Traceback" not in done.stderr and "Location:" not in done.stderr and "ops.py" not in done.stderr
    assert "BVH: frame " in errors[0] and " values, expected 96" in errors[0]  # cut in half, mid-line
    assert "BVH: frame 6 has 57 values, expected 96" in errors[1]
    assert "Invalid header" in errors[2]
    assert "buffer is smaller than requested size" in errors[3]
    data = json.loads(report.read_text())
    assert [Path(f["path"]).name for f in data["files"]] == order
    assert all("error" in f for f in data["files"] if f["path"] != "good.bvh")
    assert data["summary"]["files"] == 5 and data["summary"]["files_with_errors"] == 4
    assert data["summary"]["targets"] == 31  # the readable file was analysed all the same
    verbose = run_module("analyze", "cut.bvh", "--verbose", cwd=tmp_path)
    assert "Traceback" in verbose.stderr and len(error_lines(verbose)) == 1


@pytest.fixture
def nan_blend(empty_scene, tmp_path):
    """Cube with a NaN key; Ball with two quaternion keys."""
    cube = rigs.new_empty("Cube")
    rigs.key_rotation(cube, "XYZ", [1, 10, 20], [(0, 0, 0), (0.5, 0, 0), (1, 0, 0)])
    cube.animation_data.action and None
    fcurve = next(fc for fc in animio.rotation_fcurves(animio.RotationTarget(cube), "XYZ") if fc is not None)
    fcurve.keyframe_points[1].co.y = float("nan")
    ball = rigs.new_empty("Ball")
    rigs.key_rotation(ball, "QUATERNION", [1, 10], [(1, 0, 0, 0), (0, 0, 0, 1)])
    path = tmp_path / "nan.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


@pytest.mark.parametrize("command", [["analyze"], ["fix", "-o", "out.blend"],
                                     ["convert", "--to", "ZXY", "-o", "out.blend"],
                                     ["rebake", "--interpolation", "SLERP", "-o", "out.blend"]])
def test_every_target_is_accounted_for_and_strict_fails_on_a_skip(nan_blend, tmp_path, command):
    report = tmp_path / "r.json"
    with InputsUntouched(nan_blend):
        done = run_module(command[0], nan_blend, *command[1:], "--json", report, "--strict", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    targets = {t["object"]: t for t in json.loads(report.read_text())["files"][0]["targets"]}
    assert targets["Cube"]["status"] == "skipped" and "NaN" in targets["Cube"]["reason"]
    assert json.loads(report.read_text())["summary"]["skipped"] == 1
    cube_row = next(line for line in done.stdout.splitlines() if line.strip().startswith("Cube"))
    assert "NaN" in cube_row and " 0 " not in cube_row  # a reason, and no counts that were never taken
    assert "Cube: Cube" not in done.stdout + done.stderr
    assert run_module(command[0], nan_blend, *command[1:], "--quiet", cwd=tmp_path).returncode == 0


# --- tables and messages -----------------------------------------------------------------------------

@_needs_shared()
def test_one_target_with_many_actions_gets_an_action_column_and_each_name_once(tmp_path):
    done = run_module("analyze", SHARED_DATA / "Fox.glb", "--all-actions", "--bones", "b_Spine01_02", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    header = done.stdout.splitlines()[1]
    assert header.split()[:2] == ["target", "action"]
    rows = [line for line in done.stdout.splitlines() if "b_Spine01_02" in line]
    assert len(rows) == 3 and len({row.split()[3] for row in rows}) == 3  # Survey, Walk, Run
    single = run_module("analyze", SHARED_DATA / "AnimatedTriangle.gltf", cwd=tmp_path)
    assert "1 target;" in single.stdout and "1 targets" not in single.stdout
    assert "action" not in single.stdout.splitlines()[1]  # one action per target: no column


@_needs_shared()
def test_keys_conversion_of_flipped_quaternions_advises_fixing_the_flips(tmp_path):
    done = run_module("convert", SHARED_DATA / "01_01.bvh", "--bvh-rotate-mode", "QUATERNION", "--to", "XYZ",
                      "--method", "KEYS", "--bones", "Hips", "-o", tmp_path / "out.blend", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = done.stdout.splitlines()[0]
    assert "fix --flips" in summary and "Adaptive or Bake" not in summary


def test_the_same_warning_for_many_targets_is_one_line_with_a_count(empty_scene, tmp_path):
    for index in range(5):
        spinner = rigs.new_empty(f"Spinner{index}")
        rigs.key_rotation(spinner, "XYZ", [1, 10], np.radians([(0, 0, 0), (0, 0, 300)]))
    path = tmp_path / "spinners.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    with InputsUntouched(path):
        done = run_module("rebake", path, "--interpolation", "SLERP", "-o", tmp_path / "out.blend", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and warnings[0].startswith("warning: 5 targets ("), done.stderr
    assert "\r" not in done.stderr  # stderr is not a terminal here: plain progress lines


# --- many files: --jobs and merge --------------------------------------------------------------------

@_needs_shared()
def test_jobs_give_the_report_and_output_of_one_by_one(tmp_path):
    names = []
    for index in range(3):
        (tmp_path / f"take{index}.bvh").write_bytes((SHARED_DATA / "01_01.bvh").read_bytes())
        names.append(f"take{index}.bvh")
    (tmp_path / "cut.bvh").write_text((SHARED_DATA / "01_01.bvh").read_text()[:5000])
    files = [names[0], "cut.bvh", *names[1:], "missing.bvh"]
    runs = {}
    with InputsUntouched(*(tmp_path / name for name in files if name != "missing.bvh")):
        for jobs in (1, 2):
            done = run_module("analyze", *files, "--jobs", jobs, "--json", f"r{jobs}.json", "--quiet", cwd=tmp_path)
            runs[jobs] = done, json.loads((tmp_path / f"r{jobs}.json").read_text())
    assert runs[1][0].returncode == runs[2][0].returncode == 2
    assert runs[1][0].stdout == runs[2][0].stdout
    assert error_lines(runs[1][0]) == error_lines(runs[2][0]) and len(error_lines(runs[1][0])) == 2
    assert runs[1][1] == runs[2][1]
    assert runs[2][1]["summary"]["files"] == 5 and runs[2][1]["summary"]["files_with_errors"] == 2
    assert not hidden_leftovers(tmp_path)


def test_merge_combines_separate_runs_into_the_report_of_one(spin_blend, nan_blend, tmp_path):
    together, first, second, merged = (tmp_path / n for n in ("together.json", "a.json", "b.json", "merged.json"))
    inputs = (spin_blend, nan_blend)
    with InputsUntouched(*inputs):
        assert run_module("analyze", *inputs, "--json", together, "--quiet", cwd=tmp_path).returncode == 0
        assert run_module("analyze", spin_blend, "--json", first, "--quiet", cwd=tmp_path).returncode == 0
        assert run_module("analyze", nan_blend, "--json", second, "--quiet", cwd=tmp_path).returncode == 0
    with InputsUntouched(first, second):
        done = run_module("merge", first, second, "--json", merged, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert run_module("merge", first, second, "--strict", cwd=tmp_path).returncode == 1  # Cube was skipped
        assert_one_error(run_module("merge", first, second, "--json", first, cwd=tmp_path), "points at the input")
    one, combined = json.loads(together.read_text()), json.loads(merged.read_text())
    assert combined["files"] == one["files"] and combined["summary"] == one["summary"]
    assert "merged 2 reports: 2 files" in done.stdout
    fixes = tmp_path / "fix.json"
    run_module("fix", spin_blend, "-o", tmp_path / "f.blend", "--json", fixes, "--quiet", cwd=tmp_path)
    assert_one_error(run_module("merge", first, fixes, cwd=tmp_path), "different subcommands")
    (tmp_path / "junk.json").write_text("{not json")
    assert_one_error(run_module("merge", first, tmp_path / "junk.json", cwd=tmp_path), "junk.json", "not a JSON report")


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_jobs_workers_too_and_nothing_is_left(tmp_path, signum, status, pause_at):
    copies = _mocap_copies(tmp_path, 6)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    environment, wait_until_paused = pause_at("loaded:2")  # (the parent's or the worker's second file)
    with InputsUntouched(*copies):
        process = subprocess.Popen([sys.executable, "-m", "rotation_doctor", "analyze", *map(str, copies), "--jobs", "2",
                                    "--json", str(tmp_path / "r.json")], cwd=tmp_path, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, env={**environment, "TMPDIR": str(scratch)})
        wait_until_paused(process)
        process.send_signal(signum)
        out, err = process.communicate(timeout=300)
    assert process.returncode == status, err
    assert not (tmp_path / "r.json").exists() and not list(scratch.iterdir())  # the workers' folder is gone
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([c.name for c in copies] + ["scratch"])


def test_a_jobs_worker_is_this_front_end_started_again(tmp_path):
    done = subprocess.run([*workers.worker_command(), "translate", "--from", "blender", "--to", "gltf", "--help"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "translate" in done.stdout


# --- who a result is about ---------------------------------------------------------------------------

@pytest.fixture
def look_alike_blend(empty_scene, tmp_path):
    """Two armatures whose bones have the same label, "Rig / A / B": armature "Rig" with bone "A / B",
    a quaternion with a sign flip, and armature "Rig / A" with bone "B", Euler XYZ through gimbal lock."""
    flipped = rigs.new_armature(["A / B"], name="Rig")
    rigs.key_rotation(flipped.pose.bones["A / B"], "QUATERNION", [1, 10, 20],
                      [(1, 0, 0, 0), (0.92388, 0.38268, 0, 0), (-0.70711, -0.70711, 0, 0)])
    locked = rigs.new_armature(["B"], name="Rig / A")
    rigs.key_rotation(locked.pose.bones["B"], "XYZ", [1, 20, 40], np.radians([(0, 0, 0), (30, 90, 10), (0, 0, 0)]))
    assert {flipped.name, locked.name} == {"Rig", "Rig / A"}
    path = tmp_path / "look_alike.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


@pytest.mark.parametrize("jobs", [1, 2])
def test_targets_with_the_same_label_each_get_their_own_findings(look_alike_blend, tmp_path, jobs):
    copy = tmp_path / "copy.blend"  # a second file, so that --jobs 2 has two workers
    copy.write_bytes(look_alike_blend.read_bytes())
    report = tmp_path / "report.json"
    done = run_module("analyze", look_alike_blend, copy, "--jobs", jobs, "--json", report, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for entry in json.loads(report.read_text())["files"]:
        targets = {(t["object"], t["bone"]): t for t in entry["targets"]}
        assert sorted(targets) == [("Rig", "A / B"), ("Rig / A", "B")]
        flipped, locked = targets[("Rig", "A / B")], targets[("Rig / A", "B")]
        assert flipped["rotation_mode"] == "QUATERNION" and flipped["quaternion_flips"] == [20.0]
        assert not flipped["gimbal_regions"]
        assert locked["rotation_mode"] == "XYZ" and locked["gimbal_regions"] and not locked["quaternion_flips"]


def test_a_conversion_of_targets_with_the_same_label_reports_each_its_own(look_alike_blend, tmp_path):
    report = tmp_path / "report.json"
    done = run_module("convert", look_alike_blend, "--to", "ZXY", "-o", tmp_path / "out.blend", "--json", report,
                      cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    entries = json.loads(report.read_text())["files"][0]["targets"]
    targets = {(t["object"], t["bone"]): t for t in entries}
    assert len(entries) == 2 and sorted(targets) == [("Rig", "A / B"), ("Rig / A", "B")]
    assert targets[("Rig", "A / B")]["from_mode"] == "QUATERNION"
    assert targets[("Rig / A", "B")]["from_mode"] == "XYZ"
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "out.blend"))
    for obj, bone in targets:
        assert bpy.data.objects[obj].pose.bones[bone].rotation_mode == "ZXY"
