"""Clean Up: sign flips fixed, Euler discontinuities filtered, then simplified, one report per step; from
the sidebar's Clean Up panel and from `cleanup FILE`."""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.cli import batch
from rotation_doctor.operations import cleanup, simplify
from rotation_doctor.operations.report import Status
from rotation_doctor.settings.last_reports import LAST_REPORTS
from rotation_doctor.panels import cleanup as cleanup_panel
from test_panels import buttons, draw, panel, registered, texts  # noqa: F401  (registered: a fixture)
from test_simplify import FRAMES, dense_motion


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 120
    yield empty_scene


def troubled_mocap():
    """Spine (quaternion, keyed every frame) with its keys negated from frame 40 on (a sign flip), Head
    (XYZ, every frame) with Z a whole turn higher from frame 70 on (a wrap)."""
    rng = np.random.default_rng(7)
    rig = rigs.new_armature(["Spine", "Head"])
    spine = dense_motion("QUATERNION", rng)
    spine[39:] *= -1.0
    head = dense_motion("XYZ", rng)
    head[69:, 2] += 2.0 * np.pi
    rigs.key_rotation(rig.pose.bones["Spine"], "QUATERNION", FRAMES, spine)
    rigs.key_rotation(rig.pose.bones["Head"], "XYZ", FRAMES, head)
    return rig, [animio.RotationTarget(rig, "Spine"), animio.RotationTarget(rig, "Head")]


def test_clean_up_fixes_the_flip_and_the_wrap_then_simplifies_keeping_every_key_pose_close():
    rig, targets = troubled_mocap()
    bones = [rig.pose.bones["Spine"], rig.pose.bones["Head"]]
    poses_at_keys = rigs.evaluated_rotations(bones, FRAMES)

    report = cleanup.clean_up(targets)

    flips, euler, reduced = (report.step(name) for name in ("flips", "euler", "simplify"))
    assert [r.label for r in flips.fixed] == ["Rig / Spine"] and flips.fixed[0].problems_fixed == 1
    assert [r.label for r in euler.fixed] == ["Rig / Head"] and euler.fixed[0].wraps_fixed == 1
    assert [r.status for r in reduced.results] == [Status.DONE, Status.DONE]
    assert all(len(animio.rotation_keyed_frames(t)) < len(FRAMES) / 2 for t in targets)
    # the key poses are what they were, within the tolerance (the fixes keep them, simplify stays within)
    moved = rotmath.angle_between(poses_at_keys, rigs.evaluated_rotations(bones, FRAMES)).max()
    assert moved <= simplify.DEFAULT_TOLERANCE_DEG + 2e-3
    q = animio.evaluate_rotation(targets[0], FRAMES, normalize=False)
    assert (np.einsum("ij,ij->i", q[:-1], q[1:]) > 0).all()  # no flip left between frames
    line = report.summary()
    assert line.startswith("Clean Up: 1 sign flips fixed; 1 Euler discontinuities fixed; Simplified 2 targets")


def test_the_clean_up_panel_runs_its_buttons_with_its_settings_and_shows_each_report(registered):
    rig, targets = troubled_mocap()
    goal = rigs.new_empty("Goal")
    rigs.key_rotation(goal, "XYZ", [1, 120], [(0, 0, 0), (0, 0, 2.0)])
    copy = rig.pose.bones["Head"].constraints.new("COPY_ROTATION")
    copy.target = goal
    settings = registered.rotation_doctor_cleanup
    settings.tolerance, settings.scope, settings.bake_clear_constraints = 0.2, "ALL", True
    view3d = panel(cleanup_panel, "cleanup")
    record = draw(view3d)
    assert [item.name for item in record if item.call == "prop"] == [
        "tolerance", "keep_selected", "scope", "all_takes", "tolerance_unit", "smooth_cutoff", "smooth_order",
        "smooth_cap", "cleanup_smooth", "smooth_cap_unit", "bake_step", "bake_clear_constraints"]
    pressed = buttons(record)
    assert pressed["rotation_doctor.simplify"].properties["tolerance_unit"] == "DEGREES"
    settings.tolerance_unit, settings.tolerance_cm = "TIP_DISTANCE", 0.3  # Simplify at the tips: its distance too
    at_tips = draw(view3d)
    assert "tolerance_cm" in [item.name for item in at_tips if item.call == "prop"]
    assert buttons(at_tips)["rotation_doctor.simplify"].properties["tolerance_cm"] == pytest.approx(0.3)
    settings.tolerance_unit = "DEGREES"
    assert set(pressed) == {"rotation_doctor.clean_up", "rotation_doctor.simplify", "rotation_doctor.bake_visual",
                            "rotation_doctor.smooth"}
    assert pressed["rotation_doctor.clean_up"].properties == {
        "tolerance": pytest.approx(0.2), "keep_selected": False, "scope": "ALL", "all_takes": False, "smooth": False,
        "smooth_cutoff": pytest.approx(6.0), "smooth_order": 2, "smooth_cap": pytest.approx(2.0)}
    assert pressed["rotation_doctor.smooth"].properties == {
        "cutoff": pytest.approx(6.0), "order": 2, "cap": pytest.approx(2.0), "keep_selected": False, "scope": "ALL",
        "all_takes": False, "cap_unit": "DEGREES", "cap_cm": pytest.approx(0.1)}

    assert pressed["rotation_doctor.clean_up"].run() == {"FINISHED"}
    labels = texts(draw(view3d))
    assert labels[0] == "Action: RigAction, its only take"  # the take it worked on
    labels = labels[1:]
    assert labels[:2] == ["Sign flips fixed: 1", "Euler jumps fixed: 1"]
    # Short lines, as Convert's and Fix's: the count, the keys, the worst, then its frame and its bone.
    simplified = LAST_REPORTS["clean_up"].step("simplify")
    worst = simplified.worst
    assert labels[2:7] == ["Simplified 2 targets", f"240 to {sum(r.keys_after for r in simplified.done)} keyed frames",
                           f"Worst {worst.worst_deviation_deg:.3g}° (tolerance 0.2°)",
                           f"at frame {round(worst.worst_frame, 2):g}", f"on {worst.label.rpartition(' / ')[2]}"]

    assert pressed["rotation_doctor.bake_visual"].run() == {"FINISHED"}
    report = LAST_REPORTS["bake_visual"]
    assert [r.label for r in report.baked] == ["Rig / Head"]  # All: what constraints move
    assert len(rig.pose.bones["Head"].constraints) == 0
    assert "Removed 1 constraint" in texts(draw(view3d))
    assert pressed["rotation_doctor.simplify"].run() in ({"FINISHED"}, {"CANCELLED"})
    assert any(label.startswith(("Simplified", "No key could go")) for label in texts(draw(view3d)))


def test_bake_visual_with_nothing_constrained_says_so_with_scope_all(registered):
    troubled_mocap()  # keyed, but no constraints
    with pytest.raises(RuntimeError, match="Nothing to bake: no object or bone has constraints"):
        bpy.ops.rotation_doctor.bake_visual(scope="ALL")


def test_cleanup_on_the_command_line_writes_each_steps_report(tmp_path):
    troubled_mocap()
    path, out, report_path = tmp_path / "mocap.blend", tmp_path / "clean.blend", tmp_path / "clean.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["cleanup", str(path), "-o", str(out), "--json", str(report_path), "--quiet"]) == 0
    report = json.loads(report_path.read_text())
    steps = report["files"][0]["steps"]
    assert list(steps) == ["flips", "euler", "simplify"]
    # each fix step has the rows of the targets it applies to: Spine's sign flip, Head's wrap
    assert [(e["bone"], e["status"]) for e in steps["flips"]["targets"]] == [("Spine", "fixed")]
    assert [(e["bone"], e["status"]) for e in steps["euler"]["targets"]] == [("Head", "fixed")]
    assert report["summary"]["skipped"] == 0
    assert [e["status"] for e in steps["simplify"]["targets"]] == ["simplified", "simplified"]
    assert report["summary"]["problems_fixed"] == 2 and report["summary"]["simplified"] == 2
    # a fixed sign flip turns the short way where the original swung the long way round: half a turn
    # apart from it somewhere in that frame, which the report says
    assert 90.0 < report["summary"]["worst_deviation_deg"] <= 180.0
    bpy.ops.wm.open_mainfile(filepath=str(out))
    rig = bpy.data.objects["Rig"]
    assert all(len(animio.rotation_keyed_frames(t)) < len(FRAMES) / 2
               for t in animio.targets_with_rotation_animation([rig]))


def _clean_file(tmp_path, modes=("QUATERNION", "XYZ", "ZXY", "AXIS_ANGLE")):
    """A .blend with one bone per mode, keyed every frame, without flips or wraps."""
    rng = np.random.default_rng(11)
    rig = rigs.new_armature(list(modes))
    for mode in modes:
        rigs.key_rotation(rig.pose.bones[mode], mode, FRAMES, dense_motion(mode, rng))
    path = tmp_path / "clean.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def test_strict_cleanup_passes_a_clean_file_whose_modes_each_step_does_not_all_apply_to(tmp_path, capsys):
    path, report_path = _clean_file(tmp_path), tmp_path / "clean.json"

    status = batch.main(["cleanup", str(path), "-o", str(tmp_path / "out.blend"), "--json", str(report_path),
                         "--strict", "--quiet"])

    assert status == 0
    report = json.loads(report_path.read_text())
    steps = report["files"][0]["steps"]
    assert [e["bone"] for e in steps["flips"]["targets"]] == ["QUATERNION"]
    assert sorted(e["bone"] for e in steps["euler"]["targets"]) == ["XYZ", "ZXY"]
    assert len(steps["simplify"]["targets"]) == 4
    assert all(e["status"] != "skipped" for step in steps.values() for e in step["targets"])
    assert report["summary"]["skipped"] == 0
    assert "skipped" not in capsys.readouterr().out


def test_strict_cleanup_fails_where_a_target_really_is_skipped(tmp_path, capsys):
    path = _clean_file(tmp_path, modes=("QUATERNION", "XYZ"))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    target = animio.RotationTarget(bpy.data.objects["Rig"], "XYZ")
    next(fc for fc in animio.rotation_fcurves(target, "XYZ")).keyframe_points[5].co.y = float("nan")
    bpy.ops.wm.save_mainfile()
    report_path = tmp_path / "nan.json"

    status = batch.main(["cleanup", str(path), "-o", str(tmp_path / "out.blend"), "--json", str(report_path),
                         "--strict", "--quiet"])

    assert status == 1
    steps = json.loads(report_path.read_text())["files"][0]["steps"]
    assert [(e["bone"], e["status"]) for e in steps["flips"]["targets"]] == [("QUATERNION", "unchanged")]
    skipped = [(name, e["bone"]) for name, step in steps.items() for e in step["targets"] if e["status"] == "skipped"]
    assert skipped == [("euler", "XYZ"), ("simplify", "XYZ")]
    assert all("NaN" in e["reason"] for step in steps.values() for e in step["targets"] if e["status"] == "skipped")
    assert batch.main(["cleanup", str(path), "-o", str(tmp_path / "out.blend"), "--quiet"]) == 0  # not strict


def test_a_fix_step_that_applies_to_no_target_says_so_on_the_command_line(tmp_path, capsys):
    path, report_path = _clean_file(tmp_path, modes=("XYZ",)), tmp_path / "euler.json"

    assert batch.main(["cleanup", str(path), "-o", str(tmp_path / "out.blend"), "--json", str(report_path),
                       "--strict"]) == 0

    said = capsys.readouterr().out
    assert f"{path}: flips: Not applicable: no quaternion targets" in said
    steps = json.loads(report_path.read_text())["files"][0]["steps"]
    assert steps["flips"] == {"summary": "Not applicable: no quaternion targets", "targets": []}


def test_the_panels_clean_up_lines_count_only_real_skips():
    from rotation_doctor.settings import shown_results
    rng = np.random.default_rng(3)
    rig = rigs.new_armature(["Spine", "Head", "Broken"])
    for name, mode in (("Spine", "QUATERNION"), ("Head", "XYZ"), ("Broken", "XYZ")):
        rigs.key_rotation(rig.pose.bones[name], mode, FRAMES, dense_motion(mode, rng))
    broken = animio.RotationTarget(rig, "Broken")
    next(fc for fc in animio.rotation_fcurves(broken, "XYZ")).keyframe_points[5].co.y = float("nan")
    targets = [animio.RotationTarget(rig, name) for name in ("Spine", "Head")] + [broken]

    report = cleanup.clean_up(targets)

    lines = shown_results.cleanup_lines(report)
    assert [text for text, _ in lines if text.startswith("Skipped")] == ["Skipped 1 target"]  # Broken, once
    assert report.skipped_targets == ["Rig / Broken"]
