"""Converting the rotation mode of animation keeps the motion Blender plays (issue: conversion)."""

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.operations import conversion
from rotation_doctor.operations.report import Code
from rotation_doctor.curvemath import keyplan

MODES = rotmath.ROTATION_MODES
FRAMES = (1, 61)


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = FRAMES
    yield empty_scene


def _rig_with_one_bone_per_mode(seed):
    """An armature whose 8 bones are keyed, every 10 frames, in the 8 modes (bone name = mode)."""
    rig = rigs.new_armature(MODES)
    rng = np.random.default_rng(seed)
    key_frames = np.arange(FRAMES[0], FRAMES[1] + 1, 10)
    for mode in MODES:
        rigs.key_rotation(rig.pose.bones[mode], mode, key_frames, rigs.random_smooth_values(mode, len(key_frames), rng))
    return rig, key_frames


def _convert(targets, mode, method, **options):
    return conversion.convert_targets(targets, conversion.ConversionOptions(mode, method, **options))


def _angles(before, after):
    return rotmath.angle_between(before, after)


@pytest.mark.parametrize("method", ["BAKE", "KEYS", "ADAPTIVE"])
@pytest.mark.parametrize("to_mode", MODES)
def test_every_mode_pair_keeps_the_evaluated_pose(to_mode, method, monkeypatch):
    rig, key_frames = _rig_with_one_bone_per_mode(seed=MODES.index(to_mode))
    writes = rigs.recording_writes(monkeypatch)
    bones = [rig.pose.bones[mode] for mode in MODES]
    samples = rigs.check_frames(key_frames, *FRAMES, seed=MODES.index(to_mode))
    whole_frames = samples[samples == np.round(samples)]
    before = rigs.evaluated_rotations(bones, samples)

    report = _convert([animio.RotationTarget(rig, mode) for mode in MODES], to_mode, method)

    assert [r.label.split(" / ")[1] for r in report.skipped] == [to_mode]
    assert report.skipped[0].reason == f"already {to_mode}"
    assert all(bone.rotation_mode == to_mode for bone in bones)
    after = rigs.evaluated_rotations(bones, samples)
    deviation = _angles(before, after)  # (samples, bones)
    if method == "BAKE":
        assert deviation[np.isin(samples, whole_frames)].max() < 0.01
    elif method == "KEYS":
        assert deviation[np.isin(samples, key_frames)].max() < 1e-4
    else:
        assert deviation.max() <= 0.1 + 1e-3  # the tolerance, everywhere, sub-frames included
    # the report tells the truth about what Blender now plays: it evaluates the keys the writer
    # says Blender holds (no read-back), and those are Blender's, bit for bit
    rigs.assert_last_writes_are_what_blender_holds(writes)
    for result in report.converted:
        column = MODES.index(result.label.split(" / ")[1])
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, deviation[:, column].max())
    if method == "ADAPTIVE":
        baked_keys = len(keyplan.bake_frames(*FRAMES, 1))
        assert max(r.keys_after for r in report.converted) < baked_keys / 2


def _mixed_rig(seed):
    """Bones in several modes; most keyed on the same frames (converted together), some not."""
    names = ["Q1", "Q2", "Q3", "Qodd", "E", "AA"]
    rig = rigs.new_armature(names)
    rng = np.random.default_rng(seed)
    shared = np.arange(FRAMES[0], FRAMES[1] + 1, 6)
    for name, mode, frames in [("Q1", "QUATERNION", shared), ("Q2", "QUATERNION", shared),
                               ("Q3", "QUATERNION", shared), ("Qodd", "QUATERNION", np.array([1, 4, 30, 61])),
                               ("E", "XYZ", shared), ("AA", "AXIS_ANGLE", shared)]:
        rigs.key_rotation(rig.pose.bones[name], mode, frames, rigs.random_smooth_values(mode, len(frames), rng))
    return rig, names


def _rotation_keys(rig, name, mode):
    keys = animio.read_rotation_keys(animio.RotationTarget(rig, name), mode)
    return [(k.co, k.handle_left, k.handle_right, k.interpolation, k.handle_left_type) for k in keys.channels]


@pytest.mark.parametrize("method", ["KEYS", "ADAPTIVE"])
def test_converting_many_targets_together_gives_what_converting_each_alone_gives_within_the_checks_precision(method):
    rig, names = _mixed_rig(seed=3)
    together = _convert([animio.RotationTarget(rig, name) for name in names], "ZXY", method)
    keys_together = {name: _rotation_keys(rig, name, "ZXY") for name in names}
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    for action in list(bpy.data.actions):
        bpy.data.actions.remove(action)
    rig, names = _mixed_rig(seed=3)
    alone = [_convert([animio.RotationTarget(rig, name)], "ZXY", method).converted[0] for name in names]
    assert len(together.converted) == len(names)
    # A batch is checked at the samples any of its targets needs (more where one of them turns fast),
    # and slopes are measured from neighbouring samples: a target converted with others may get a key
    # more or less (ADAPTIVE) and handles a hair apart, never a result outside what it was asked for.
    for result, single in zip(together.converted, alone):
        assert result.label == single.label
        if method == "KEYS":
            assert result.worst_deviation_deg == pytest.approx(single.worst_deviation_deg, abs=1e-3)
            assert result.keys_after == single.keys_after
        else:
            assert abs(result.keys_after - single.keys_after) <= max(2, 0.1 * single.keys_after)
            assert max(result.worst_deviation_deg, single.worst_deviation_deg) <= 0.1 + 1e-3
    if method == "KEYS":
        for name in names:
            for channel_together, channel_alone in zip(keys_together[name], _rotation_keys(rig, name, "ZXY")):
                for array_together, array_alone, atol in zip(channel_together, channel_alone, (1e-6, 1e-3, 1e-3, 0, 0)):
                    np.testing.assert_allclose(array_together, array_alone, rtol=0, atol=atol)


@pytest.mark.parametrize("from_mode, to_mode", [("XYZ", "ZXY"), ("QUATERNION", "YXZ"), ("XYZ", "AXIS_ANGLE")])
def test_adaptive_keys_follow_an_original_that_only_blender_can_evaluate(from_mode, to_mode):
    # Easing segments are left to FCurve.evaluate; refinement keys come after the original curves
    # were rewritten (Euler to Euler: the same curves) or removed, so what they need is fetched first.
    obj = rigs.new_empty()
    key_frames = np.arange(1, 62, 15)
    rigs.key_rotation(obj, from_mode, key_frames,
                      rigs.random_smooth_values(from_mode, len(key_frames), np.random.default_rng(8), step_deg=40))
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
        for point, easing in zip(fcurve.keyframe_points, ["SINE", "BACK", "ELASTIC", "BEZIER", "QUAD"]):
            point.interpolation = easing
    samples = rigs.check_frames(key_frames, *FRAMES)
    before = rigs.evaluated_rotations([obj], samples)
    report = _convert([animio.RotationTarget(obj)], to_mode, "ADAPTIVE", tolerance_deg=0.05)
    deviation = _angles(before, rigs.evaluated_rotations([obj], samples))[:, 0]
    assert obj.rotation_mode == to_mode
    assert deviation.max() <= 0.05 + 1e-3
    rigs.assert_reported_worst_is_honest(report.converted[0].worst_deviation_deg, deviation.max())
    assert report.converted[0].keys_after > len(key_frames)  # easings need more keys than there were


def test_progress_counts_every_target_once_and_ends_at_the_total():
    rig, names = _mixed_rig(seed=4)
    calls = []
    conversion.convert_targets([animio.RotationTarget(rig, name) for name in names],
                               conversion.ConversionOptions("ZYX", "KEYS"), progress=lambda *c: calls.append(c))
    assert calls[-1] == (6, 6) and all(total == 6 for _, total in calls)
    done = [d for d, _ in calls]
    assert done == sorted(done) and set(range(7)) <= set(done)


def _blender_evaluated_turn(rna, frames):
    q = rigs.evaluated_rotations([rna], frames)[:, 0]
    return keyplan.cumulative_turn(q)[-1]


@pytest.mark.parametrize("method", ["KEYS", "ADAPTIVE"])
def test_an_euler_spin_of_720_degrees_still_turns_twice_as_quaternions(method):
    spinner = rigs.new_empty("Spinner")
    rigs.key_rotation(spinner, "XYZ", [1, 61], [(0, 0, 0), (0, 0, 4 * np.pi)])
    report = _convert([animio.RotationTarget(spinner)], "QUATERNION", method)
    assert spinner.rotation_mode == "QUATERNION"
    assert _blender_evaluated_turn(spinner, np.arange(1, 62, 0.5)) == pytest.approx(720, abs=1.0)
    assert report.converted[0].keys_after > 2  # two quaternion keys cannot turn twice
    quaternions = animio.evaluate_rotation(animio.RotationTarget(spinner), keyplan.dense_frames([], 1, 61))
    assert np.all((quaternions[1:] * quaternions[:-1]).sum(axis=1) > 0)  # one hemisphere


def test_quaternion_motion_that_turns_three_times_becomes_euler_that_keeps_counting():
    spinner = rigs.new_empty("Spinner")
    frames = np.arange(1, 62, 5)
    angles = np.radians(np.linspace(0, 1080, len(frames)))
    rigs.key_rotation(spinner, "QUATERNION", frames,
                      np.stack([np.cos(angles / 2), np.sin(angles / 2), 0 * angles, 0 * angles], axis=1))
    before = _blender_evaluated_turn(spinner, np.arange(1, 62, 0.5))
    _convert([animio.RotationTarget(spinner)], "ZXY", "ADAPTIVE")
    x_curve = animio.evaluate_rotation(animio.RotationTarget(spinner), [1, 61])[:, 0]
    assert np.degrees(x_curve[1] - x_curve[0]) == pytest.approx(1080, abs=0.5)
    assert _blender_evaluated_turn(spinner, np.arange(1, 62, 0.5)) == pytest.approx(before, abs=1.0)


def test_euler_order_change_keeps_the_pose_where_rigify_only_sets_the_mode():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", [1, 21, 41], np.radians([(10, 80, 30), (-40, 95, 170), (60, -30, -150)]))
    samples = np.arange(1, 42, 0.5)
    before = rigs.evaluated_rotations([obj], samples)
    report = _convert([animio.RotationTarget(obj)], "ZXY", "ADAPTIVE", tolerance_deg=0.05)
    assert obj.rotation_mode == "ZXY"
    assert _angles(before, rigs.evaluated_rotations([obj], samples)).max() <= 0.05 + 1e-3
    assert report.converted[0].worst_deviation_deg <= 0.05
    euler = animio.evaluate_rotation(animio.RotationTarget(obj), samples)
    assert np.abs(np.diff(euler, axis=0)).max() < np.radians(90)  # no wraps, no branch flips


def test_channels_keyed_on_different_frames_and_partial_channels():
    obj = rigs.new_empty()
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (0.2, 0.0, 0.0)
    for frame, value in [(1, 0.0), (30, 1.2)]:
        obj.rotation_euler[2] = value
        obj.keyframe_insert("rotation_euler", index=2, frame=frame)
    for frame, value in [(10, 0.5), (20, -0.4)]:
        obj.rotation_euler[1] = value
        obj.keyframe_insert("rotation_euler", index=1, frame=frame)
    obj.rotation_euler[0] = 0.2  # X is not keyed: it keeps this value
    key_frames = np.array([1.0, 10, 20, 30])
    before = rigs.evaluated_rotations([obj], key_frames)
    report = _convert([animio.RotationTarget(obj)], "QUATERNION", "KEYS")
    assert report.converted[0].keys_before == 4
    assert _angles(before, rigs.evaluated_rotations([obj], key_frames)).max() < 1e-4
    assert [path for path, _ in rigs.fcurve_paths(obj)] == ["rotation_quaternion"] * 4


def test_only_the_rotation_curves_change():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", [1, 11], [(0, 0, 0), (1, 2, 3)])
    obj.location = (1, 2, 3)
    obj.keyframe_insert("location", frame=5)
    location_keys = animio.read_fcurve_keys(animio.action_compat.find_fcurve(
        animio.action_compat.channel_container(obj), "location", 1))
    _convert([animio.RotationTarget(obj)], "AXIS_ANGLE", "ADAPTIVE")
    after = animio.read_fcurve_keys(animio.action_compat.find_fcurve(
        animio.action_compat.channel_container(obj), "location", 1))
    np.testing.assert_array_equal(after.co, location_keys.co)
    np.testing.assert_array_equal(after.handle_left, location_keys.handle_left)
    assert sorted({path for path, _ in rigs.fcurve_paths(obj)}) == ["location", "rotation_axis_angle"]


def test_an_action_shared_by_two_objects_is_converted_once_and_each_has_its_row():
    first, second = rigs.new_empty("First"), rigs.new_empty("Second")
    rigs.key_rotation(first, "XYZ", [1, 11], [(0, 0, 0), (0.5, 0.5, 0.5)])
    second.animation_data_create()
    second.animation_data.action = first.animation_data.action
    if hasattr(first.animation_data, "action_slot"):  # 4.4+: share the slot too, or nothing animates
        second.animation_data.action_slot = first.animation_data.action_slot
    second.rotation_mode = "XYZ"
    before = rigs.evaluated_rotations([first, second], [1, 6, 11])
    report = _convert([animio.RotationTarget(first), animio.RotationTarget(second)], "QUATERNION", "ADAPTIVE")
    assert [(r.label, r.shares_with) for r in report.converted] == [("First", None), ("Second", "First")]
    assert f", {report.converted[0].keys_after} keys;" in report.summary()  # its curves written once
    assert "Second plays the same curves as First" in report.warnings[0]
    assert (report.warnings[0].code, report.warnings[0].label) == (Code.SHARER_INCLUDED, "Second")
    assert first.rotation_mode == second.rotation_mode == "QUATERNION"
    assert _angles(before, rigs.evaluated_rotations([first, second], [1, 6, 11])).max() < 0.1


def test_bad_targets_are_skipped_with_a_reason_and_left_unchanged():
    still = rigs.new_empty("Still")
    driven = rigs.new_empty("Driven")
    rigs.key_rotation(driven, "XYZ", [1, 11], [(0, 0, 0), (1, 1, 1)])
    driven.driver_add("rotation_euler", 0)
    broken = rigs.new_empty("Broken")
    rigs.key_rotation(broken, "XYZ", [1, 11], [(0, 0, 0), (1, 1, 1)])
    animio.action_compat.find_fcurve(animio.action_compat.channel_container(broken),
                                     "rotation_euler", 1).keyframe_points[1].co[1] = float("nan")
    stale = rigs.new_empty("Stale")
    rigs.key_rotation(stale, "QUATERNION", [1, 11], [(1, 0, 0, 0), (0, 1, 0, 0)])
    stale.rotation_mode = "XYZ"  # the curves stay quaternion: they no longer animate
    report = _convert([animio.RotationTarget(o) for o in (still, driven, broken, stale)], "QUATERNION", "KEYS")
    reasons = {r.label: r.reason for r in report.skipped}
    assert reasons["Still"] == "no rotation keys"
    assert "driver" in reasons["Driven"] and any("Driven" in w for w in report.warnings)
    # What the code decides on is the problem's code, not its words.
    assert [(r.reason.code, r.label) for r in report.skipped] == [
        (Code.NOT_KEYED, "Still"), (Code.DRIVEN, "Driven"), (Code.BAD_KEYS, "Broken"), (Code.NOT_KEYED, "Stale")]
    assert [(w.code, w.label) for w in report.warnings] == [(Code.DRIVEN, "Driven")]
    assert reasons["Broken"].startswith("rotation_euler[1]: key 1 at frame 11 has the value NaN")
    assert "only rotation_quaternion is keyed" in reasons["Stale"]
    assert not report.converted and report.summary().startswith("Nothing converted")
    assert [o.rotation_mode for o in (still, driven, broken, stale)] == ["XYZ"] * 4


def test_bad_options_are_refused_before_anything_is_written():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", [1, 11], [(0, 0, 0), (1, 1, 1)])
    for options in [dict(target_mode="EULER"), dict(target_mode="XYZ", method="FAST"),
                    dict(target_mode="QUATERNION", tolerance_deg=0), dict(target_mode="QUATERNION", step=0)]:
        with pytest.raises(ValueError):
            conversion.convert_targets([animio.RotationTarget(obj)], conversion.ConversionOptions(**options))
    assert obj.rotation_mode == "XYZ"


def test_bezier_keys_along_slopes_reproduce_a_cubic_between_keys():
    def cubic(x):
        return 0.3 * x**3 - x**2 + 2 * x - 1

    def slope(x):
        return 0.9 * x**2 - 2 * x + 2

    frames = np.array([0.0, 1.5, 4.0])
    values = cubic(frames)[None, :, None]  # one target, one channel
    slopes = slope(frames)[None, :, None]
    block = conversion.bezier_block(frames, values, slopes, slopes, np.zeros(3, dtype=np.int32))
    co, left, right = (array[0, 0].astype(np.float64) for array in (block.co, block.handle_left, block.handle_right))
    # evaluate the Bezier segment 1.5 -> 4.0 by its parameter: x(t) must be linear, y(t) the cubic
    t = np.linspace(0, 1, 11)
    points = [co[1], right[1], left[2], co[2]]
    bezier = sum(c * p for c, p in zip([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t**2 * (1 - t), t**3],
                                       [p[:, None] for p in points]))
    np.testing.assert_allclose(bezier[0], 1.5 + 2.5 * t, atol=1e-6)  # (float32 keys)
    np.testing.assert_allclose(bezier[1], cubic(bezier[0]), atol=1e-5)
