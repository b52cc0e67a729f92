"""Simplify keeps as few rotation keys as hold the played motion within the tolerance, in every mode,
measured with Blender's own evaluation (frame_set, sub-frames included)."""

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.cli import batch
from rotation_doctor.operations import simplify
from rotation_doctor.operations.report import Status
from rotation_doctor.animio import action_compat

TOLERANCE_DEG = 0.1
# float32 curves and Blender's float32 matrices: what "within the tolerance" may be off by when measured
FLOAT_NOISE_DEG = 2e-3
FRAMES = np.arange(1, 121)


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 120
    yield empty_scene


def dense_motion(mode, rng, count=len(FRAMES)):
    """A smooth random motion in `mode` keyed every frame (as mocap is), with a little jitter."""
    coarse = rigs.random_smooth_values("XYZ", count // 10 + 2, rng, step_deg=25.0)
    t = np.linspace(0, len(coarse) - 1, count)
    euler = np.stack([np.interp(t, np.arange(len(coarse)), coarse[:, i]) for i in range(3)], axis=1)
    euler = euler + np.radians(0.02) * rng.standard_normal(euler.shape)
    euler = np.stack([np.convolve(np.pad(euler[:, i], 3, mode="edge"), np.ones(7) / 7, "valid")
                      for i in range(3)], axis=1)
    q = rotmath.euler_to_quaternion(euler, "XYZ")
    if mode == "QUATERNION":
        return q
    if mode == "AXIS_ANGLE":
        return rotmath.continuous_track(q, "AXIS_ANGLE")
    return rotmath.continuous_track(q, mode, np.zeros(3))


def keyed_frames(target):
    return animio.rotation_keyed_frames(target)


def rig_in_every_mode(rng):
    rig = rigs.new_armature(rigs.ALL_MODES)
    for mode in rigs.ALL_MODES:
        rigs.key_rotation(rig.pose.bones[mode], mode, FRAMES, dense_motion(mode, rng))
    return rig, [animio.RotationTarget(rig, mode) for mode in rigs.ALL_MODES]


def played(rnas, frames):
    return rigs.evaluated_rotations(rnas, frames)


def test_every_mode_keeps_far_fewer_keys_within_the_tolerance_as_blender_plays_it():
    rig, targets = rig_in_every_mode(np.random.default_rng(1))
    bones = [rig.pose.bones[mode] for mode in rigs.ALL_MODES]
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1])
    before = played(bones, frames)

    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_deg=TOLERANCE_DEG))

    measured = rotmath.angle_between(before, played(bones, frames)).max(axis=0)
    assert [r.status for r in report.results] == [Status.DONE] * len(targets)
    for target, result, worst in zip(targets, report.results, measured):
        assert target.rotation_mode == result.mode  # the mode stays
        assert result.keys_before == len(FRAMES)
        assert result.keys_after == len(keyed_frames(target)) < len(FRAMES) / 2
        assert keyed_frames(target)[[0, -1]].tolist() == [FRAMES[0], FRAMES[-1]]
        assert worst <= TOLERANCE_DEG + FLOAT_NOISE_DEG, result.label
        assert result.worst_deviation_deg <= TOLERANCE_DEG
        # (dense keys wiggle between quarter frames: the estimate there may be a few thousandths short)
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst, slack=5e-3)
    assert "Simplified 8 targets" in report.summary() and "tolerance 0.1°" in report.summary()


@pytest.mark.parametrize("mode", ["ZYX", "QUATERNION"])
def test_a_720_degree_spin_keeps_both_turns(mode):
    obj = rigs.new_empty()
    angle = np.linspace(0.0, 4.0 * np.pi, len(FRAMES)) + 0.3 * np.sin(np.linspace(0, 3, len(FRAMES)))
    q = np.stack([np.cos(angle / 2), np.zeros_like(angle), np.zeros_like(angle), np.sin(angle / 2)], axis=1)
    values = q if mode == "QUATERNION" else rotmath.continuous_track(q, mode, np.zeros(3))
    rigs.key_rotation(obj, mode, FRAMES, values)
    target = animio.RotationTarget(obj)
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1])
    before = played([obj], frames)

    report = simplify.simplify_targets([target])

    after = played([obj], frames)
    assert report.results[0].status is Status.DONE
    assert rotmath.angle_between(before, after).max() <= TOLERANCE_DEG + FLOAT_NOISE_DEG
    turned = np.sum(rotmath.angle_between(after[:-1, 0], after[1:, 0]))
    assert turned == pytest.approx(np.sum(rotmath.angle_between(before[:-1, 0], before[1:, 0])), rel=1e-3)
    assert 720.0 < turned < 800.0
    if mode == "ZYX":  # the stored turns stay: Z still ends two turns (and a bit) on
        assert animio.evaluate_rotation(target, [FRAMES[-1]])[0, 2] == pytest.approx(angle[-1], abs=1e-5)


def test_selected_keys_are_kept_exactly_when_asked():
    rig, targets = rig_in_every_mode(np.random.default_rng(2))
    contacts = (23.0, 57.0, 58.0, 90.0)
    for target in targets:
        for fcurve in animio.rotation_fcurves(target):
            for point in fcurve.keyframe_points:
                point.select_control_point = point.co[0] in contacts
    values_before = [animio.evaluate_rotation(t, contacts, normalize=False) for t in targets]

    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(keep_selected=True))

    for target, result, values in zip(targets, report.results, values_before):
        assert result.status is Status.DONE and result.kept_selected == len(contacts)
        assert set(contacts) <= set(keyed_frames(target).tolist())
        np.testing.assert_array_equal(animio.evaluate_rotation(target, contacts, normalize=False), values)
    unkept = simplify.simplify_targets(targets)  # without the option the contacts may go
    assert all(r.status in (Status.DONE, Status.UNCHANGED) for r in unkept.results)


def curves_as_they_are(obj):
    return repr([(fc.data_path, fc.array_index, tuple(p.co[:]) + tuple(p.handle_left[:]) + tuple(p.handle_right[:]))
                 for fc in action_compat.fcurves_of(obj) for p in fc.keyframe_points])  # (repr: NaN equals NaN)


def test_bad_input_is_refused_with_a_reason_and_nothing_changes():
    rng = np.random.default_rng(3)
    broken = rigs.new_empty("Broken")
    rigs.key_rotation(broken, "XYZ", FRAMES, dense_motion("XYZ", rng))
    fcurve = animio.rotation_fcurves(animio.RotationTarget(broken))[1]
    fcurve.keyframe_points[40].co.y = float("nan")
    driven = rigs.new_empty("Driven")
    rigs.key_rotation(driven, "XYZ", FRAMES, dense_motion("XYZ", rng))
    driven.driver_add("rotation_euler", 0)
    unkeyed = rigs.new_empty("Still")
    before = {obj.name: curves_as_they_are(obj) for obj in (broken, driven)}

    report = simplify.simplify_targets([animio.RotationTarget(o) for o in (broken, driven, unkeyed)])

    reasons = {r.label: r.reason for r in report.skipped}
    assert "nan" in reasons["Broken"].lower() and "rotation_euler[1]" in reasons["Broken"]
    assert "driver" in reasons["Driven"] and reasons["Still"] == "no rotation keys"
    assert {obj.name: curves_as_they_are(obj) for obj in (broken, driven)} == before
    assert report.summary().startswith("Nothing simplified")
    with pytest.raises(ValueError, match="tolerance"):
        simplify.simplify_targets([], simplify.SimplifyOptions(tolerance_deg=0.0))


def test_objects_that_play_the_same_action_are_simplified_together():
    rng = np.random.default_rng(4)
    first = rigs.new_empty("First")
    rigs.key_rotation(first, "YXZ", FRAMES, dense_motion("YXZ", rng))
    second = rigs.new_empty("Second")
    second.rotation_mode = "YXZ"
    second.animation_data_create()
    second.animation_data.action = first.animation_data.action
    if hasattr(second.animation_data, "action_slot"):  # 4.4+: the same slot plays the same curves
        second.animation_data.action_slot = first.animation_data.action_slot

    report = simplify.simplify_targets([animio.RotationTarget(first)])

    assert [r.label for r in report.simplified] == ["First", "Second"]
    assert report.results[1].shares_with == "First"
    assert any("Second plays the same curves" in w for w in report.warnings)


def test_the_operator_simplifies_every_bone_and_the_cli_writes_a_report(tmp_path, registered):
    rig, targets = rig_in_every_mode(np.random.default_rng(5))
    result = bpy.ops.rotation_doctor.simplify(scope="ALL", tolerance=0.2)
    assert result == {"FINISHED"}
    assert all(len(keyed_frames(t)) < len(FRAMES) for t in targets)

    path = tmp_path / "rig.blend"
    bpy.ops.wm.read_factory_settings(use_empty=True)
    rig_in_every_mode(np.random.default_rng(6))
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    out, report_path = tmp_path / "out.blend", tmp_path / "report.json"
    assert batch.main(["simplify", str(path), "--tolerance", "0.1", "-o", str(out), "--json", str(report_path),
                       "--bones", "Z*", "--quiet"]) == 0
    import json
    report = json.loads(report_path.read_text())
    entries = report["files"][0]["targets"]
    assert {e["bone"] for e in entries} == {"ZXY", "ZYX"}
    assert all(e["status"] == "simplified" and e["keys"] < e["keys_before"] for e in entries)
    assert report["summary"]["worst_deviation_deg"] <= 0.1
