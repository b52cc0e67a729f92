"""Every frame the scene plays counts, negative ones too (issue 21, case 6).

Blender keeps ``scene.frame_start`` at 0 or above, but its preview range, the current frame, keys and
NLA strips may all be at negative frames. Each test builds such a scene, runs an operation, and compares
what Blender plays (``scene.frame_set`` with sub-frames) before and after at quarter frames and random
sub-frames over every frame the scene plays: the reported worst is at least what was measured there.
"""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.cli import batch
from rotation_doctor.operations import analysis, conversion, fixes, rebake, simplify

PREVIEW = (-15, 60)  # what the Timeline plays
TOLERANCE = 0.1


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 60
    empty_scene.use_preview_range = True
    empty_scene.frame_preview_start, empty_scene.frame_preview_end = PREVIEW
    yield empty_scene


_played = rigs.evaluated_rotations
_worst = rigs.worst_angle_per_rna


def _extrapolating_object(key_frames, seed, mode="QUATERNION", step_deg=40.0):
    obj = rigs.new_empty()
    rigs.key_rotation(obj, mode, key_frames,
                      rigs.random_smooth_values(mode, len(key_frames), np.random.default_rng(seed), step_deg))
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
        fcurve.extrapolation = 'LINEAR'
    return obj


def test_blender_keeps_the_scene_range_at_zero_or_above_but_the_preview_range_goes_below(_scene):
    _scene.frame_start = -15
    assert _scene.frame_start == 0
    assert (_scene.frame_preview_start, _scene.frame_preview_end) == PREVIEW
    assert animio.played_frame_range(()) == (-15.0, 60.0)


def test_conversion_keeps_what_linear_extrapolation_plays_at_negative_frames_of_the_preview_range():
    key_frames = np.arange(1, 42, 10)
    obj = _extrapolating_object(key_frames, seed=3)
    check = rigs.check_frames(key_frames, *PREVIEW, seed=1)
    before = _played([obj], check)
    assert rotmath.angle_between(before[0], before[check <= 1][-1]).max() > 5.0  # it moves before frame 0

    report = conversion.convert_targets([animio.RotationTarget(obj)],
                                        conversion.ConversionOptions("ZYX", "ADAPTIVE", tolerance_deg=TOLERANCE))

    result = report.converted[0]
    assert result.frame_range == (-15.0, 60.0)
    measured = _worst(before, _played([obj], check))[0]
    assert measured <= TOLERANCE + 1e-3
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, measured)


@pytest.mark.parametrize("method", ["KEYS", "ADAPTIVE"])
@pytest.mark.parametrize("from_mode, to_mode", [("QUATERNION", "XYZ"), ("ZXY", "QUATERNION"), ("XYZ", "AXIS_ANGLE")])
def test_keys_at_negative_frames_convert_as_keys_at_positive_ones(from_mode, to_mode, method):
    key_frames = np.arange(-40, 1, 5)
    obj = rigs.new_empty()
    rigs.key_rotation(obj, from_mode, key_frames,
                      rigs.random_smooth_values(from_mode, len(key_frames), np.random.default_rng(8)))
    check = rigs.check_frames(key_frames, -40, 0, seed=2)
    before = _played([obj], check)

    report = conversion.convert_targets([animio.RotationTarget(obj)],
                                        conversion.ConversionOptions(to_mode, method, tolerance_deg=TOLERANCE))

    result = report.converted[0]
    assert result.frame_range[0] <= -40.0
    measured = _worst(before, _played([obj], check))[0]
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, measured)
    if method == "ADAPTIVE":
        assert measured <= TOLERANCE + 1e-3


def test_an_nla_strip_at_negative_frames_is_measured_where_it_plays():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "QUATERNION", [1, 15, 30],
                      rigs.random_smooth_values("QUATERNION", 3, np.random.default_rng(12), step_deg=50))
    action = obj.animation_data.action
    slot = getattr(obj.animation_data, "action_slot", None)
    obj.animation_data.action = None
    strip = obj.animation_data.nla_tracks.new().strips.new("Take", -40, action)
    if slot is not None:
        strip.action_slot = slot
    strip.frame_end = -10.0  # it plays the take faster, at frames -40 to -10 only
    check = rigs.check_frames([-40, -10], -45, 0, seed=4)
    before = _played([obj], check)

    report = conversion.convert_targets([animio.RotationTarget(obj)],
                                        conversion.ConversionOptions("XYZ", "KEYS"))

    assert obj.rotation_mode == "XYZ"
    measured = _worst(before, _played([obj], check))[0]
    assert measured > 0.5  # keys only: the in-betweens moved, and that is said
    assert report.worst.worst_deviation_deg >= measured - 2e-3


def test_a_rebake_says_how_far_linear_extrapolation_now_plays_at_negative_frames(_scene):
    _scene.frame_end = _scene.frame_preview_end = 30  # the scene plays past the keys at negative frames only
    obj = _extrapolating_object([1, 10, 20, 30], seed=31)
    before_the_keys = np.arange(PREVIEW[0], 1.0, 0.25)
    before = _played([obj], before_the_keys)

    report = rebake.rebake_targets([animio.RotationTarget(obj)], rebake.RebakeOptions("SLERP", adaptive=True))

    moved = _worst(before, _played([obj], before_the_keys))[0]
    assert moved > 1e-3  # the keys' slopes changed, and so did the motion before frame 1
    warning = next(w for w in report.warnings if "extrapolate linearly" in w)
    said = float(warning.split("up to ")[1].split("°")[0])
    assert said >= moved - 2e-3


def test_a_rebake_of_keys_at_negative_frames_reports_what_a_rebake_of_the_same_keys_later_does():
    values = rigs.random_smooth_values("QUATERNION", 5, np.random.default_rng(17), step_deg=50)
    early, late = rigs.new_empty("Early"), rigs.new_empty("Late")
    key_frames = np.array([0, 8, 16, 24, 32])
    rigs.key_rotation(early, "QUATERNION", key_frames - 100, values)
    rigs.key_rotation(late, "QUATERNION", key_frames + 100, values)

    report = rebake.rebake_targets([animio.RotationTarget(early), animio.RotationTarget(late)],
                                   rebake.RebakeOptions("SLERP"))

    by_label = {result.label: result for result in report.rebaked}
    assert by_label["Early"].frame_range == (-100.0, -68.0)
    assert by_label["Early"].keys_written == by_label["Late"].keys_written
    assert by_label["Early"].worst_deviation_deg == pytest.approx(by_label["Late"].worst_deviation_deg, abs=1e-3)
    assert by_label["Early"].worst_frame == pytest.approx(by_label["Late"].worst_frame - 200.0, abs=1e-2)


def test_simplify_holds_the_tolerance_at_negative_frames_and_in_what_they_extrapolate():
    key_frames = np.arange(-10, 21)  # keyed every frame (mocap), from frame -10; the preview from -15
    t = key_frames / 10.0
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "QUATERNION", key_frames,
                      rotmath.euler_to_quaternion(np.column_stack([0.5 * np.sin(t), 0.3 * np.cos(1.3 * t), t]), "XYZ"))
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
        fcurve.extrapolation = 'LINEAR'
    check = rigs.check_frames(key_frames, *PREVIEW, seed=6)
    before = _played([obj], check)

    report = simplify.simplify_targets([animio.RotationTarget(obj)], simplify.SimplifyOptions(TOLERANCE))

    assert report.simplified, report.summary()
    result = report.simplified[0]
    assert result.keys_after < result.keys_before
    measured = _worst(before, _played([obj], check))[0]
    assert measured <= TOLERANCE + 1e-3
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, measured)


def test_sign_flips_at_negative_frames_are_fixed_and_the_change_is_measured():
    obj = rigs.new_empty()
    key_frames = np.arange(-30, -9, 4)
    values = rotmath.continuous_track(
        rigs.random_smooth_values("QUATERNION", len(key_frames), np.random.default_rng(5)), "QUATERNION")
    values[3:] *= -1.0  # a sign flip between frames -22 and -18
    rigs.key_rotation(obj, "QUATERNION", key_frames, values)
    check = rigs.check_frames(key_frames, -30, -10, seed=7)
    before = _played([obj], check)

    found = analysis.analyze_targets([animio.RotationTarget(obj)])
    report = fixes.fix_quaternion_flips([animio.RotationTarget(obj)])

    assert [flip.frame for flip in found.analyzed[0].quaternion_flips] == [-18.0]
    result = report.fixed[0]
    assert result.problems_fixed == 1 and result.worst_pose_change_deg < 1e-4
    moved = _worst(before, _played([obj], check))[0]
    assert moved > 10.0  # the flipped interval no longer swings the long way
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, moved)


def test_the_euler_filter_works_in_a_custom_range_of_negative_frames():
    obj = rigs.new_empty()
    key_frames = np.arange(-40, 1)
    z = np.radians(np.linspace(0.0, 95.0, len(key_frames)))
    z[25:] += 2.0 * np.pi  # a whole-turn wrap between frames -16 and -15
    rigs.key_rotation(obj, "ZXY", key_frames, np.column_stack([0.3 * np.sin(z), 0.2 * np.cos(z), z]))
    check = rigs.check_frames(key_frames, -40, 0, seed=5)
    before = _played([obj], check)

    found = analysis.analyze_targets([animio.RotationTarget(obj)], analysis.AnalysisOptions(frame_range=(-30, -5)))
    report = fixes.euler_filter([animio.RotationTarget(obj)], frame_range=(-30, -5))

    analysed = found.analyzed[0]
    assert analysed.frame_range == (-30.0, -5.0)
    assert analysed.discontinuity_frames == [-15.0]
    result = report.fixed[0]
    assert result.wraps_fixed == 1 and result.worst_pose_change_deg < 1e-4
    moved = _worst(before, _played([obj], check))[0]
    assert moved > 90.0
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, moved)


@pytest.mark.parametrize("range_mode, expected", [("CUSTOM", (-35.0, -5.0)), ("SCENE", (-15.0, 60.0))])
def test_analyze_looks_at_negative_frames_of_a_custom_range_and_of_the_preview_range(range_mode, expected):
    import rotation_doctor
    from rotation_doctor.settings.last_reports import LAST_REPORTS
    rotation_doctor.register()
    try:
        obj = rigs.new_empty()
        # near lock at frame -10
        rigs.key_rotation(obj, "XYZ", [-40, -10, 0], np.radians([[0, 0, 0], [10, 86, 5], [0, 0, 0]]))
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        assert bpy.ops.rotation_doctor.analyze(scope="SELECTED", range_mode=range_mode,
                                               frame_start=-35, frame_end=-5) == {"FINISHED"}
        analysed = LAST_REPORTS["analyze"].analyzed[0]
        assert analysed.frame_range == expected
        assert [region.peak_frame for region in analysed.gimbal_regions] == [-10.0]
    finally:
        rotation_doctor.unregister()


def test_the_command_line_converts_and_reports_the_negative_frames_a_file_plays(tmp_path):
    key_frames = np.arange(1, 42, 10)
    obj = _extrapolating_object(key_frames, seed=3)
    check = rigs.check_frames(key_frames, *PREVIEW, seed=9)
    before, name = _played([obj], check), obj.name
    path, out, report = tmp_path / "negative.blend", tmp_path / "out.blend", tmp_path / "report.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))

    assert batch.main(["convert", str(path), "--to", "ZYX", "-o", str(out), "--json", str(report), "--quiet"]) == 0

    entry = json.loads(report.read_text())["files"][0]["targets"][0]
    assert entry["frame_range"] == [-15.0, 60.0]
    bpy.ops.wm.open_mainfile(filepath=str(out))
    measured = _worst(before, _played([bpy.data.objects[name]], check))[0]
    assert measured <= TOLERANCE + 1e-3
    rigs.assert_reported_worst_is_honest(entry["worst_deviation_deg"], measured)
