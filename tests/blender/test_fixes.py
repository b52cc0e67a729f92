"""Fixing sign flips and Euler discontinuities removes them all and keeps the pose at every key."""

import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor.operations import analysis, fixes
from rotation_doctor import animio, rotmath
from rotation_doctor.settings.last_reports import LAST_REPORTS
from test_analysis import (KEY_FRAMES, ORDERS, QUATERNION_FLIP_KEYS, UNEVEN_CHANNEL_FRAMES, UNEVEN_FRAMES,
                           WRAP_KEY, broken_euler, by_bone, import_mocap, needs_mocap, rig_with_injected_problems,
                           smooth_euler, unevenly_keyed_object)
from euler_tracks import continuous_other_branch

POSE_TOLERANCE_DEG = 1e-4


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 61
    yield empty_scene


def analyze(targets):
    return analysis.analyze_targets(targets, analysis.AnalysisOptions())


def keys_of(target, mode=None):
    return animio.read_rotation_keys(target, mode)


def pose_change(rnas, frames, before):
    return rotmath.angle_between(before, rigs.evaluated_rotations(rnas, frames))


def test_the_euler_filter_fixes_every_order_and_keeps_every_pose_at_the_keys():
    rig = rig_with_injected_problems()
    targets = [animio.RotationTarget(rig, order) for order in ORDERS]
    bones = [rig.pose.bones[order] for order in ORDERS]
    before = rigs.evaluated_rotations(bones, KEY_FRAMES)
    counts_before = [sum(c.key_count for c in keys_of(t).channels) for t in targets]

    report = fixes.euler_filter(targets + [animio.RotationTarget(rig, "Quat")])

    assert [r.label for r in report.fixed] == [t.label for t in targets]
    assert report.skipped == [] and len(report.results) == len(targets)  # a quaternion: not applicable
    assert pose_change(bones, KEY_FRAMES, before).max() < POSE_TOLERANCE_DEG
    for target, result, count in zip(targets, report.fixed, counts_before):
        assert (result.wraps_fixed, result.branch_flips_fixed, result.problems_fixed) == (1, 2, 3)
        assert result.keys_added == 0
        assert sum(c.key_count for c in keys_of(target).channels) == count
        assert result.worst_pose_change_deg < POSE_TOLERANCE_DEG
    after = analyze(targets)
    assert all(r.euler_discontinuities == [] for r in after.analyzed)
    # the first key leads: the clean start of the motion is exactly as it was
    for target, order in zip(targets, ORDERS):
        values = animio.evaluate_rotation(target, KEY_FRAMES[:WRAP_KEY])
        np.testing.assert_allclose(values, broken_euler(order, ORDERS.index(order))[:WRAP_KEY], atol=1e-6)
    assert "Euler filter fixed" in report.summary() and "pose at keys moved at most" in report.summary()


def test_keys_that_only_move_by_whole_turns_take_their_handles_along():
    obj = rigs.new_empty()
    euler = smooth_euler("YZX", 12, seed=2)
    euler[6:, 1] += 2 * np.pi  # a wrap of Y (slot 1) between keys 5 and 6
    rigs.key_rotation(obj, "YZX", np.arange(1, 61, 5), euler)
    target = animio.RotationTarget(obj)
    y_curve = animio.rotation_fcurves(target)[1]
    for point in y_curve.keyframe_points:  # hand-made handles that Blender must not recompute
        point.handle_left_type = point.handle_right_type = "FREE"
        point.handle_left.y += 0.3
        point.handle_right.y -= 0.2
    before = keys_of(target).channels[1]
    fixes.euler_filter([target])
    after = keys_of(target).channels[1]
    np.testing.assert_allclose(after.co[6:, 1], before.co[6:, 1] - 2 * np.pi, atol=1e-5)
    np.testing.assert_array_equal(after.co[:6], before.co[:6])
    for name in ("handle_left", "handle_right"):  # handles relative to their key: the curve's shape
        np.testing.assert_allclose(getattr(after, name)[:, 1] - after.co[:, 1],
                                   getattr(before, name)[:, 1] - before.co[:, 1], atol=1e-5)
    assert after.handle_left_type.tolist() == before.handle_left_type.tolist()


def test_channels_keyed_on_different_frames_get_keys_where_they_must_change():
    obj = unevenly_keyed_object()
    target = animio.RotationTarget(obj)
    before = rigs.evaluated_rotations([obj], UNEVEN_FRAMES)
    report = fixes.euler_filter([target])
    result = report.fixed[0]
    assert result.branch_flips_fixed == 1
    assert pose_change([obj], UNEVEN_FRAMES, before).max() < POSE_TOLERANCE_DEG
    # a branch flip changes every channel from frame 21 on: the sparse ones are keyed on every frame now
    channels = keys_of(target).channels
    assert [c.frames.tolist() for c in channels] == [UNEVEN_FRAMES.astype(float).tolist()] * 3
    added = sum(len(UNEVEN_FRAMES) - len(frames) for frames in UNEVEN_CHANNEL_FRAMES)
    assert result.keys_added == added
    assert analyze([target]).results[0].euler_discontinuities == []


def test_a_frame_range_changes_only_the_keys_inside_it_continuing_from_the_key_before():
    rig = rig_with_injected_problems()
    target = animio.RotationTarget(rig, "ZYX")
    before_keys = keys_of(target)
    before = rigs.evaluated_rotations([rig.pose.bones["ZYX"]], KEY_FRAMES)
    report = fixes.euler_filter([target], frame_range=(25, 40))  # holds the flip at 31, not 11 or 45
    result = report.fixed[0]
    assert (result.branch_flips_fixed, result.wraps_fixed) == (1, 0)
    after_keys = keys_of(target)
    outside = (KEY_FRAMES < 25) | (KEY_FRAMES > 40)
    for old, new in zip(before_keys.channels, after_keys.channels):
        np.testing.assert_array_equal(new.co[outside], old.co[outside])
    assert pose_change([rig.pose.bones["ZYX"]], KEY_FRAMES, before).max() < POSE_TOLERANCE_DEG
    euler = animio.evaluate_rotation(target, KEY_FRAMES)
    inside = np.flatnonzero(~outside)
    steps = np.abs(np.diff(euler[inside[0] - 1:inside[-1] + 1], axis=0))
    assert steps.max() < np.radians(60)  # continuous from the key before the range to the last inside
    with pytest.raises(ValueError, match="must not end before it starts"):
        fixes.euler_filter([target], frame_range=(40, 25))


def test_fixing_quaternion_flips_negates_keys_and_handles_and_keeps_every_pose():
    rig = rig_with_injected_problems()
    target = animio.RotationTarget(rig, "Quat")
    bone = rig.pose.bones["Quat"]
    before_keys = keys_of(target)
    before = rigs.evaluated_rotations([bone], KEY_FRAMES)
    report = fixes.fix_quaternion_flips([target, animio.RotationTarget(rig, "XYZ")])
    result = report.fixed[0]
    assert result.problems_fixed == 3
    # keys 8 and 20 on are negated once or three times, key 9..19 twice: 1 + (31 - 20) keys
    assert result.keys_changed == 1 + (31 - QUATERNION_FLIP_KEYS[2])
    assert [r.label for r in report.results] == ["Rig / Quat"]  # XYZ is not applicable, not skipped
    assert pose_change([bone], KEY_FRAMES, before).max() < POSE_TOLERANCE_DEG
    assert result.worst_pose_change_deg < POSE_TOLERANCE_DEG
    assert analyze([target]).results[0].quaternion_flips == []
    after_keys = keys_of(target)
    negated = (np.cumsum(np.isin(np.arange(31), QUATERNION_FLIP_KEYS)) % 2 == 1)
    sign = np.where(negated, -1.0, 1.0)
    for old, new in zip(before_keys.channels, after_keys.channels):
        np.testing.assert_array_equal(new.co[:, 1], sign * old.co[:, 1])
    assert "Removed 3 sign flips on Rig / Quat: 12 keys negated" in report.summary()
    assert fixes.fix_quaternion_flips([target]).summary() == "No quaternion sign flips found on 1 target"


def test_bad_targets_are_skipped_before_anything_is_written():
    rig = rig_with_injected_problems()
    driven = animio.RotationTarget(rig, "XYZ")
    rig.pose.bones["XYZ"].driver_add("rotation_euler", 0)
    modified = animio.RotationTarget(rig, "YXZ")
    animio.rotation_fcurves(modified)[1].modifiers.new("NOISE")
    muted = animio.RotationTarget(rig, "ZXY")
    animio.rotation_fcurves(muted)[2].mute = True
    before = {t.bone_name: keys_of(t).channels[0].co.copy() for t in (driven, modified, muted)}
    report = fixes.euler_filter([driven, modified, muted])
    reasons = [r.reason for r in report.skipped]
    assert "driver" in reasons[0] and "modifiers" in reasons[1] and "muted" in reasons[2]
    assert not report.fixed and report.summary().startswith("Nothing to fix")
    assert any("driver" in w for w in report.warnings)
    for t in (driven, modified, muted):
        np.testing.assert_array_equal(keys_of(t).channels[0].co, before[t.bone_name])


# --- deliberate turns stay, wraps between frames of dense keys go ----------------------------------

def test_a_360_degree_turn_between_two_keys_100_frames_apart_is_kept_by_the_filter_and_not_reported():
    obj = rigs.new_empty("Turn")
    rigs.key_rotation(obj, "XYZ", [1, 101], np.radians([[0.0, 0.0, 0.0], [0.0, 0.0, 360.0]]))
    frames = np.concatenate([np.arange(1.0, 102.0), np.arange(1.0, 101.0) + 0.37])  # frames and in-betweens
    before = rigs.evaluated_rotations([obj], frames)
    target = animio.RotationTarget(obj)

    assert analyze([target]).results[0].euler_discontinuities == []
    report = fixes.euler_filter([target])

    assert report.fixed == [] and report.unchanged[0].reason == "no wraps or branch flips"
    assert pose_change([obj], frames, before).max() < POSE_TOLERANCE_DEG  # in-betweens too
    bpy.context.scene.frame_set(51)
    assert np.degrees(obj.rotation_euler.z) == pytest.approx(180.0, abs=1e-3)  # halfway round, still turning
    assert keys_of(target).channels[2].co[:, 1].tolist() == pytest.approx([0.0, 2 * np.pi])


def test_a_wrap_between_consecutive_frames_of_dense_keys_is_still_fixed_and_every_key_keeps_its_pose():
    obj = rigs.new_empty("Dense")
    degrees = np.linspace(150.0, 210.0, 31)  # 2 degrees a frame, wrapped into [-180, 180] from frame 17
    euler = np.zeros((31, 3))
    euler[:, 0] = np.radians(np.where(degrees > 180.0, degrees - 360.0, degrees))
    euler[:, 1] = np.radians(np.linspace(0.0, 20.0, 31))
    frames = np.arange(1.0, 32.0)
    rigs.key_rotation(obj, "YZX", frames, euler)
    before = rigs.evaluated_rotations([obj], frames)
    target = animio.RotationTarget(obj)
    assert [d.frame for d in analyze([target]).results[0].euler_discontinuities] == [17.0]

    report = fixes.euler_filter([target])

    assert report.fixed[0].wraps_fixed == 1 and report.fixed[0].branch_flips_fixed == 0
    assert pose_change([obj], frames, before).max() < POSE_TOLERANCE_DEG
    np.testing.assert_allclose(np.degrees(keys_of(target).channels[0].co[:, 1]), degrees, atol=1e-4)
    assert analyze([target]).results[0].euler_discontinuities == []


# --- Blender's own Euler filter, headless --------------------------------------------------------

def blender_euler_filter(obj):
    """Run graph.euler_filter on every rotation curve of `obj` (selected, with a Graph Editor area)."""
    rigs.run_graph_operator([obj], "euler_filter")


def two_copies(order, euler, frames):
    objects = []
    for name in ("Blender", "Ours"):
        obj = rigs.new_empty(name)
        rigs.key_rotation(obj, order, frames, euler)
        objects.append(obj)
    return objects


XYZ_CASES = {
    "wrap": lambda track: np.concatenate([track[:10], track[10:] + [0, 0, 2 * np.pi]]),
    "two wraps": lambda track: np.concatenate([track[:8], track[8:] - [2 * np.pi, 0, 0], ]) + np.where(
        np.arange(len(track))[:, None] >= 20, [0, 0, 4 * np.pi], 0),
    "branch flip": lambda track: np.concatenate([track[:12], continuous_other_branch(track[12:], "XYZ")]),
    "flip and back": lambda track: np.concatenate([track[:6], continuous_other_branch(track[6:18], "XYZ"),
                                                   track[18:]]),
}


@pytest.mark.parametrize("case", sorted(XYZ_CASES))
def test_on_xyz_blenders_euler_filter_and_ours_give_the_same_keys(case):
    frames = np.arange(1, 61, 2)
    euler = XYZ_CASES[case](0.6 * smooth_euler("XYZ", len(frames), seed=11))
    theirs, ours = two_copies("XYZ", euler, frames)
    blender_euler_filter(theirs)
    report = fixes.euler_filter([animio.RotationTarget(ours)])
    assert report.fixed, case
    for mine, blenders in zip(keys_of(animio.RotationTarget(ours)).channels,
                              keys_of(animio.RotationTarget(theirs)).channels):
        np.testing.assert_allclose(mine.co, blenders.co, atol=1e-4)
        np.testing.assert_allclose(mine.handle_left, blenders.handle_left, atol=1e-3)
        np.testing.assert_allclose(mine.handle_right, blenders.handle_right, atol=1e-3)


def test_on_zxy_blenders_euler_filter_changes_the_pose_and_ours_does_not():
    frames = np.arange(1, 61, 2)
    track = 0.6 * smooth_euler("ZXY", len(frames), seed=12)
    euler = np.concatenate([track[:12], continuous_other_branch(track[12:], "ZXY")])
    theirs, ours = two_copies("ZXY", euler, frames)
    before = rigs.evaluated_rotations([theirs, ours], frames)
    blender_euler_filter(theirs)
    fixes.euler_filter([animio.RotationTarget(ours)])
    change = pose_change([theirs, ours], frames, before)
    assert change[:, 0].max() > 10.0  # Blender did XYZ maths on a ZXY rotation
    assert change[:, 1].max() < POSE_TOLERANCE_DEG
    assert analyze([animio.RotationTarget(ours)]).results[0].euler_discontinuities == []


# --- the operators -------------------------------------------------------------------------------

@pytest.fixture
def registered(_scene):
    rotation_doctor.register()
    yield _scene
    rotation_doctor.unregister()


def test_the_operators_fix_what_is_selected_and_say_what_they_did(registered):
    rig = rig_with_injected_problems()
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="POSE")
    for pose_bone in rig.pose.bones:
        selected = pose_bone.name in ("Quat", "ZXY")
        if hasattr(pose_bone, "select"):
            pose_bone.select = selected
        else:
            pose_bone.bone.select = selected
    assert bpy.ops.rotation_doctor.fix_quaternion_flips() == {"FINISHED"}
    assert LAST_REPORTS["fix_quaternion_flips"].fixed[0].label == "Rig / Quat"
    assert bpy.ops.rotation_doctor.euler_filter() == {"FINISHED"}
    report = LAST_REPORTS["euler_filter"]
    assert [r.label for r in report.fixed] == ["Rig / ZXY"]
    assert bpy.ops.rotation_doctor.euler_filter(range_mode="CUSTOM", frame_start=1, frame_end=61) == {"CANCELLED"}
    assert "UNDO" in bpy.types.ROTATION_DOCTOR_OT_euler_filter.bl_options
    assert "UNDO" in bpy.types.ROTATION_DOCTOR_OT_fix_quaternion_flips.bl_options
    after = analyze([animio.RotationTarget(rig, name) for name in ("Quat", "ZXY", "XYZ")])
    found = by_bone(after)
    assert found["Quat"].quaternion_flips == [] and found["ZXY"].euler_discontinuities == []
    assert found["XYZ"].euler_discontinuities != []  # not selected: untouched


@needs_mocap
def test_cmu_mocap_quaternion_sign_flips_are_all_fixed_and_every_key_keeps_its_pose():
    rig = import_mocap("QUATERNION")
    targets = list(animio.targets_with_rotation_animation([rig]))
    hips = rig.pose.bones["Hips"]
    frames = np.arange(1.0, 2753.0)
    before = rigs.evaluated_rotations([hips], frames)
    report = fixes.fix_quaternion_flips(targets)
    assert [r.label for r in report.fixed] == [f"{rig.name} / Hips"]
    assert report.fixed[0].problems_fixed == 16
    assert len(report.unchanged) == 30
    after = analyze(targets)
    assert sum(len(r.quaternion_flips) for r in after.analyzed) == 0
    assert pose_change([hips], frames, before).max() < POSE_TOLERANCE_DEG
    assert report.fixed[0].worst_pose_change_deg < POSE_TOLERANCE_DEG
