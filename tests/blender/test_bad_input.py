"""Bad input and frame arithmetic (issue 12 items 5, 6 and 10; issue 13 items 8 and 9).

Keys no edit may start from (NaN or infinite values, frames or handles; keys out of time order or on
one frame) are refused by every editing operation and by the analysis, with a sentence that names the
curve, the key, its frame and the fix, and the file's curves stay bit for bit as they were. Frames far
from 0 and fractional frames plan, sample and key in float64, float32 only in the written keys.
Frame ranges are bounded, with a clear message, before anything is read or written.
"""

import warnings

import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor.operations import analysis, conversion, fixes, rebake
from rotation_doctor.operations.report import Status
from rotation_doctor import animio, rotmath
from rotation_doctor.animio import action_compat

NOISE = 2e-3  # degrees: Blender's pose matrices are float32
TOLERANCE = 0.1


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    yield empty_scene


# ---------------------------------------------------------------------------------------------
# Helpers: every curve of a file, bit for bit; every operation that may edit or read rotation keys


def _curves_bit_for_bit():
    """Every F-curve of every object, as bytes: keys (positions, handles, types, easing, selection),
    the curve's flags, and each object's rotation mode."""
    state = {}
    for obj in bpy.data.objects:
        state[(obj.name, "mode")] = obj.rotation_mode
        for fcurve in action_compat.fcurves_of(obj) or ():
            keys = animio.read_fcurve_keys(fcurve, with_types=True)
            state[(obj.name, fcurve.data_path, fcurve.array_index)] = (
                tuple(np.asarray(getattr(keys, name)).tobytes() for name in (
                    "co", "handle_left", "handle_right", "interpolation", "handle_left_type",
                    "handle_right_type", "easing", "selected")),
                fcurve.extrapolation, fcurve.mute)
    return state


def _every_operation(targets, euler):
    """Each editing operation that applies to the targets' mode, and the analysis: name -> report."""
    other = "QUATERNION" if euler else "XYZ"
    reports = {f"convert {method}": conversion.convert_targets(targets, conversion.ConversionOptions(other, method))
               for method in conversion.METHODS}
    reports["rebake"] = rebake.rebake_targets(targets, rebake.RebakeOptions())
    reports["rebake adaptive"] = rebake.rebake_targets(targets, rebake.RebakeOptions(adaptive=True))
    if euler:
        reports["euler filter"] = fixes.euler_filter(targets)
    else:
        reports["fix flips"] = fixes.fix_quaternion_flips(targets)
    reports["analyze"] = analysis.analyze_targets(targets)
    return reports


def _assert_refused_everywhere(targets, euler, *fragments):
    """Every operation skips every target with a reason holding all `fragments`; nothing changes."""
    before = _curves_bit_for_bit()
    for name, report in _every_operation(targets, euler).items():
        assert len(report.results) == len(targets), name
        for result in report.results:
            assert result.status is Status.SKIPPED, (name, result.label, result.reason)
            for fragment in fragments:
                assert fragment in result.reason, (name, result.label, result.reason)
        assert _curves_bit_for_bit() == before, name


def _keyed_object(name, mode, frames=(1, 11, 21, 31)):
    obj = rigs.new_empty(name)
    values = rigs.random_smooth_values(mode, len(frames), np.random.default_rng(3))
    rigs.key_rotation(obj, mode, frames, values)
    return obj


def _poke(obj, index, attribute, key, coordinate, value):
    """Set one coordinate of one key's `co` or handle with foreach_set, as a script or an importer
    does (RNA item assignment would clamp an infinity to the largest float)."""
    fcurve = animio.rotation_fcurves(animio.RotationTarget(obj))[index]
    points = fcurve.keyframe_points
    buffer = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get(attribute, buffer)
    buffer[2 * key + coordinate] = value
    points.foreach_set(attribute, buffer)


# ---------------------------------------------------------------------------------------------
# Issue 12 item 5: NaN and infinite values, frames and handles


BAD_VALUES = {
    # +inf and -inf on one curve: their sum is NaN, which the old check took for "no bad key"
    "plus and minus infinity": ([("co", 1, 1, np.inf), ("co", 2, 1, -np.inf)], "key 1 at frame 11 has the value inf"),
    "one infinity": ([("co", 2, 1, -np.inf)], "key 2 at frame 21 has the value -inf"),
    "NaN value": ([("co", 1, 1, np.nan)], "key 1 at frame 11 has the value NaN"),
    "NaN frame": ([("co", 1, 0, np.nan)], "key 1 has the frame NaN"),
    "infinite left handle": ([("handle_left", 2, 1, np.inf)], "key 2 at frame 21 has its left handle at (17.6667, inf)"),
    "NaN right handle": ([("handle_right", 1, 0, np.nan)], "key 1 at frame 11 has its right handle at (NaN,"),
}


@pytest.mark.parametrize("mode", ["XYZ", "QUATERNION"])
@pytest.mark.parametrize("case", sorted(BAD_VALUES))
def test_nan_and_infinite_keys_are_refused_by_every_operation_naming_curve_key_and_fix(case, mode):
    pokes, where = BAD_VALUES[case]
    obj = _keyed_object("Broken", mode)
    for attribute, key, coordinate, value in pokes:
        _poke(obj, 1, attribute, key, coordinate, value)
    curve = "rotation_euler[1]" if mode == "XYZ" else "rotation_quaternion[1]"
    fix = "Handle Type" if "handle" in case else "type a number into it"
    _assert_refused_everywhere([animio.RotationTarget(obj)], mode == "XYZ", f"{curve}: {where}", fix)


def test_an_infinity_set_through_rna_is_refused_too():
    """Blender stores float("inf") assigned through RNA as the largest float32; evaluating it overflows."""
    obj = _keyed_object("Clamped", "XYZ")
    fcurve = animio.rotation_fcurves(animio.RotationTarget(obj))[2]
    fcurve.keyframe_points[1].co[1] = float("inf")
    fcurve.keyframe_points[3].handle_right[1] = float("-inf")
    assert fcurve.keyframe_points[1].co[1] == np.finfo(np.float32).max
    _assert_refused_everywhere([animio.RotationTarget(obj)], True,
                               "rotation_euler[2]: key 1 at frame 11 has the value inf (stored as the largest float)",
                               "(2 keys of this curve are NaN or infinite)")


def test_a_bad_bone_key_names_the_bone_curve_and_the_others_are_still_edited():
    rig = rigs.new_armature(["Arm", "Hand"])
    for name in ("Arm", "Hand"):
        rigs.key_rotation(rig.pose.bones[name], "QUATERNION", [1, 11, 21],
                          rigs.random_smooth_values("QUATERNION", 3, np.random.default_rng(8)))
    hand = animio.RotationTarget(rig, "Hand")
    fcurve = animio.rotation_fcurves(hand)[3]
    co = np.empty(6, dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    co[3] = np.inf
    fcurve.keyframe_points.foreach_set("co", co)
    report = conversion.convert_targets([animio.RotationTarget(rig, "Arm"), hand],
                                        conversion.ConversionOptions("XYZ", "ADAPTIVE"))
    assert [r.label for r in report.converted] == ["Rig / Arm"]
    assert report.skipped[0].reason.startswith(
        'pose.bones["Hand"].rotation_quaternion[3]: key 1 at frame 11 has the value inf')
    assert rig.pose.bones["Hand"].rotation_mode == "QUATERNION"


def test_inspect_rotation_names_the_first_key_with_a_bad_value_or_handle():
    obj = _keyed_object("Broken", "XYZ")
    _poke(obj, 0, "co", 1, 1, np.inf)
    _poke(obj, 0, "co", 2, 1, -np.inf)
    _poke(obj, 2, "handle_left", 3, 0, np.nan)
    info = animio.inspect_rotation(animio.RotationTarget(obj))
    assert info.bad_keys.startswith("rotation_euler[0]: key 1 at frame 11 has the value inf")
    assert info.key_frame_range == ()
    clean = _keyed_object("Clean", "XYZ")
    info = animio.inspect_rotation(animio.RotationTarget(clean))
    assert info.bad_keys is None and info.key_frame_range == (1.0, 31.0)


# ---------------------------------------------------------------------------------------------
# Issue 12 item 6: keys out of time order or on one frame


def _scripted_curves(name, frames_per_channel, values):
    """Euler curves made as scripts make them: keyframe_points.add and foreach_set, no update()."""
    obj = rigs.new_empty(name)
    container = action_compat.ensure_channel_container(obj)
    for index, frames in enumerate(frames_per_channel):
        fcurve = action_compat.new_fcurve(container, "rotation_euler", index)
        fcurve.keyframe_points.add(len(frames))
        co = np.stack([np.asarray(frames, dtype=np.float32),
                       np.asarray(values[index], dtype=np.float32)], axis=1)
        fcurve.keyframe_points.foreach_set("co", co.reshape(-1))
    obj.rotation_mode = "XYZ"
    return obj


def test_keys_out_of_order_are_refused_and_sorting_them_as_the_message_says_makes_them_editable():
    frames = [1, 21, 11, 31]
    values = [[0.0, 1.0, 0.5, 0.2], [0.0, 0.3, 0.1, 0.0], [0.0, -0.4, 0.9, 0.3]]
    obj = _scripted_curves("Unsorted", [frames] * 3, values)
    target = animio.RotationTarget(obj)
    _assert_refused_everywhere([target], True,
                               "rotation_euler[0]: key 2 at frame 11 comes after key 1 at frame 21",
                               "Blender plays such keys as stored", "fcurve.update()")
    for fcurve in animio.rotation_fcurves(target):
        fcurve.update()
    samples = np.arange(1, 31.5, 0.5)
    played = rigs.evaluated_rotations([obj], samples)
    report = conversion.convert_targets([target], conversion.ConversionOptions("QUATERNION", "ADAPTIVE"))
    assert len(report.converted) == 1
    assert rotmath.angle_between(played, rigs.evaluated_rotations([obj], samples)).max() <= TOLERANCE + NOISE


def test_repeated_key_frames_are_refused_naming_both_keys():
    frames = [[1, 11, 21, 31], [1, 11, 11, 31], [1, 11, 21, 31]]
    values = [[0.0, 1.0, 0.5, 0.2], [0.0, 0.3, 0.1, 0.0], [0.0, -0.4, 0.9, 0.3]]
    obj = _scripted_curves("Repeated", frames, values)
    _assert_refused_everywhere([animio.RotationTarget(obj)], True,
                               "rotation_euler[1]: keys 1 and 2 are both at frame 11", "fcurve.update()")


# ---------------------------------------------------------------------------------------------
# Issue 12 item 10: BAKE frames from a fractional first key


def _fbx_like_object(name="Imported"):
    """Keys as an FBX import leaves them: the first on frame 1.99999, then every frame (float32
    frames: 358.99999 is 359 in float32, so only the early ones stay fractional), the last on 360."""
    frames = np.append(1.99999 + np.arange(358), 360.0).astype(np.float32)
    obj = rigs.new_empty(name)
    euler = np.radians(np.stack([np.linspace(0, 200, len(frames)), 30 * np.sin(np.arange(len(frames)) / 40),
                                 np.linspace(0, -90, len(frames))], axis=1))
    rigs.key_rotation(obj, "XYZ", frames, euler)
    return obj, frames


def test_bake_from_a_fractional_first_key_keys_the_original_frames_once_each():
    obj, frames = _fbx_like_object()
    keyed = animio.rotation_keyed_frames(animio.RotationTarget(obj))
    samples = np.concatenate([keyed[:5], np.arange(10, 360, 7.5), keyed[-2:]])
    played = rigs.evaluated_rotations([obj], samples)
    report = conversion.convert_targets([animio.RotationTarget(obj)], conversion.ConversionOptions("QUATERNION", "BAKE"))
    assert len(report.converted) == 1, report.summary()
    baked = animio.rotation_keyed_frames(animio.RotationTarget(obj))
    # every bake frame (1.99999 + k, worked out in float64) became the key it falls on: no two keys
    # collide in float32, none is a hair's breadth from another
    np.testing.assert_array_equal(baked, keyed)
    assert np.diff(baked).min() > 0.5
    after = rigs.evaluated_rotations([obj], samples)
    assert rotmath.angle_between(played, after).max() <= report.converted[0].worst_deviation_deg + NOISE
    assert report.converted[0].worst_deviation_deg < TOLERANCE


@pytest.mark.parametrize("frame_range", [None, (1.25, 30.0)])
def test_bake_and_rebake_step_frames_from_fractional_frames_are_increasing_float32_keys(frame_range):
    obj, _ = _fbx_like_object("Converted")
    report = conversion.convert_targets([animio.RotationTarget(obj)], conversion.ConversionOptions(
        "QUATERNION", "BAKE", step=2, frame_range=frame_range))
    assert len(report.converted) == 1, report.summary()
    other, _ = _fbx_like_object("Rebaked")
    report = rebake.rebake_targets([animio.RotationTarget(other)], rebake.RebakeOptions(step=2, frame_range=frame_range))
    assert len(report.rebaked) == 1, report.summary()
    for thing in (obj, other):
        for fcurve in animio.rotation_fcurves(animio.RotationTarget(thing)):
            written = animio.read_fcurve_keys(fcurve).frames
            assert np.diff(written).min() > 1e-4


# ---------------------------------------------------------------------------------------------
# Issue 13 item 8: large frame numbers


def _shifted_rig(first_frame):
    """An object and a bone keyed every 5 frames from `first_frame`, the same motion whatever the frame."""
    frames = first_frame + np.arange(0, 60, 5, dtype=np.float64)
    obj = rigs.new_empty(f"Object{first_frame:g}")
    rigs.key_rotation(obj, "XYZ", frames, rigs.random_smooth_values("XYZ", len(frames), np.random.default_rng(4)))
    rig = rigs.new_armature(["Bone"], name=f"Rig{first_frame:g}")
    rigs.key_rotation(rig.pose.bones["Bone"], "QUATERNION", frames,
                      rigs.random_smooth_values("QUATERNION", len(frames), np.random.default_rng(5)))
    return [obj, rig.pose.bones["Bone"]], [animio.RotationTarget(obj), animio.RotationTarget(rig, "Bone")]


@pytest.mark.parametrize("first_frame", [500_000.0, 999_940.0])
def test_keys_near_frame_500000_and_1e6_convert_and_rebake_keeping_the_motion(first_frame):
    samples = first_frame + np.concatenate([np.arange(0, 55.5, 0.5), [0.25, 17.75, 33.125]])
    for method in conversion.METHODS:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        rnas, targets = _shifted_rig(first_frame)
        played = rigs.evaluated_rotations(rnas, samples)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no "invalid value encountered in divide"
            report = conversion.convert_targets(targets, conversion.ConversionOptions("ZXY", method))
        assert len(report.converted) == 2, (method, report.summary())
        deviation = rotmath.angle_between(played, rigs.evaluated_rotations(rnas, samples))
        keyed = np.isin(samples, first_frame + np.arange(0, 60, 5))
        assert deviation[keyed].max() < 1e-3, method
        if method == "ADAPTIVE":
            assert deviation.max() <= TOLERANCE + NOISE
        worst = max(r.worst_deviation_deg for r in report.converted)
        assert deviation[np.isin(samples, first_frame + np.arange(0, 55.5, 0.5))].max() <= worst + NOISE, method

    for timing in rebake.TIMINGS:
        results = {}
        for start in (first_frame, 1.0):  # the same motion from frame 1: the same result, shifted
            bpy.ops.wm.read_factory_settings(use_empty=True)
            rnas, targets = _shifted_rig(start)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                report = rebake.rebake_targets(targets, rebake.RebakeOptions(adaptive=True, timing=timing))
            assert len(report.rebaked) == 2, (timing, report.summary())
            results[start] = (rigs.evaluated_rotations(rnas, samples - first_frame + start), report)
        (far, far_report), (near, near_report) = results[first_frame], results[1.0]
        assert [r.keys_written for r in far_report.rebaked] == pytest.approx(
            [r.keys_written for r in near_report.rebaked], rel=0.25), timing
        assert rotmath.angle_between(far, near).max() <= 2 * TOLERANCE + NOISE, timing


# ---------------------------------------------------------------------------------------------
# Issue 13 item 9: frame ranges are bounded


HUGE_RANGE = (-2e9, 2e9)


def test_huge_frame_ranges_are_refused_by_every_option_before_anything_is_read():
    obj = _keyed_object("Thing", "XYZ")
    target = animio.RotationTarget(obj)
    before = _curves_bit_for_bit()
    calls = {
        "convert": lambda r: conversion.convert_targets([target], conversion.ConversionOptions("QUATERNION", "BAKE", frame_range=r)),
        "rebake": lambda r: rebake.rebake_targets([target], rebake.RebakeOptions(frame_range=r)),
        "euler filter": lambda r: fixes.euler_filter([target], r),
        "analyze": lambda r: analysis.analyze_targets([target], analysis.AnalysisOptions(frame_range=r)),
    }
    for name, call in calls.items():
        with pytest.raises(ValueError, match="beyond frame 8,000,000 from frame 0"):
            call(HUGE_RANGE)
        with pytest.raises(ValueError, match=r"spans frames 0 to 2e\+06 \(2,000,000 frames\), more than the 1,000,000"):
            call((0.0, 2e6))
        assert _curves_bit_for_bit() == before, name


def test_keys_spread_over_more_frames_than_one_run_samples_are_refused():
    obj = rigs.new_empty("Sparse")
    rigs.key_rotation(obj, "XYZ", [1, 1_500_001], [(0, 0, 0), (1, 1, 1)])
    _assert_refused_everywhere([animio.RotationTarget(obj)], True,
                               "its keys span frames 1 to 1.5e+06 (1,500,000 frames), more than the 1,000,000")


def test_operators_refuse_a_huge_frame_range_with_the_message(registered):
    obj = _keyed_object("Thing", "XYZ")
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    before = _curves_bit_for_bit()
    with pytest.raises(RuntimeError, match="beyond frame 8,000,000"):
        bpy.ops.rotation_doctor.rebake(range_mode="CUSTOM", frame_start=-2_000_000_000,
                                       frame_end=2_000_000_000, scope="ALL")
    with pytest.raises(RuntimeError, match="beyond frame 8,000,000"):
        bpy.ops.rotation_doctor.analyze(range_mode="CUSTOM", frame_start=-2_000_000_000,
                                        frame_end=2_000_000_000, scope="ALL")
    assert _curves_bit_for_bit() == before


def test_keys_on_every_frame_are_analysed_by_their_values_alone_and_a_bad_one_is_still_refused():
    """Motion capture keys every frame: the analysis reads only the keys' own values, so their
    handles, which no analysed frame uses, are not read; an edit, which keeps or rewrites them, refuses."""
    obj = _keyed_object("Mocap", "XYZ", frames=range(1, 41))
    _poke(obj, 0, "handle_right", 5, 1, np.nan)
    target = animio.RotationTarget(obj)
    assert analysis.analyze_targets([target]).analyzed
    assert conversion.convert_targets([target], conversion.ConversionOptions("QUATERNION")).skipped[0].reason \
        .startswith("rotation_euler[0]: key 5 at frame 6 has its right handle at (")
    _poke(obj, 2, "co", 7, 1, -np.inf)
    assert analysis.analyze_targets([target]).skipped[0].reason.startswith(
        "rotation_euler[2]: key 7 at frame 8 has the value -inf")
