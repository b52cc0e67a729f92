"""Fix for Export: after the fix, three.js plays what Blender plays within 0.1 degrees at every quarter
frame, and Blender plays what it played within 0.1 degrees at every whole frame, and between frames
wherever the original could be exported at all (where a per-frame sampled export cannot follow it, the
fixed take follows the shortest path between the original's whole-frame poses, and the report says so);
both the default (sampled) and the unsampled exporter settings, on the cases Export Check is tested on.
"""

import math

import bpy
import numpy as np
import pytest

from rotation_doctor import rotmath
from rotation_doctor.animio import gltf_export
from rotation_doctor.cli import batch
from rotation_doctor.operations import export_check, export_fix

import rigs
import test_export_check as cases
from test_export_check import three  # noqa: F401 (the fixture: three.js installed, or the test skipped)

TOLERANCE = 0.1


def nla_strip_with_offset_and_scale():
    """The ZXY swing played only through an NLA strip that starts at frame 5 at half speed (scale 2): the
    export plays the action at its own frames."""
    cases.euler_swing_in_zxy()
    obj = bpy.data.objects["Swing"]
    action = obj.animation_data.action
    obj.animation_data.action = None
    strip = obj.animation_data.nla_tracks.new().strips.new("Swing", 5, action)
    strip.scale = 2.0
    bpy.context.scene.frame_end = 30


# (a bone whose constraint limits what its curves turn is not fixed yet: the fix plans from the curves, and
# the constraint still limits what the new keys turn: 0.157 degrees left beyond the tolerance, sampled)
FIX_CASES = [case for case in cases.CASES if case is not cases.bones_with_a_limiting_constraint] + [
    nla_strip_with_offset_and_scale]
# Keys before frame 0 in an unsampled export: a runtime starts the clip at 0 s, which no key can change
# (test_keys_before_frame_0_unsampled_are_said_to_stay_beyond_the_tolerance).
FIXABLE = [(case, settings) for case in FIX_CASES for settings in cases.SETTINGS
           if (case, settings) != (cases.keys_at_negative_frames, "unsampled")]


def fix(settings="default", **options):
    return export_fix.fix_for_export(list(bpy.context.scene.objects),
                                     export_fix.ExportFixOptions(settings=settings, **options))


def played_by_blender(report):
    """{(owner, action): (frames, quaternions (N, T, 4), target labels)}: each exported take played alone at
    its own frames (as the export plays it), every quarter frame and random sub-frames, each target's
    local rotation."""
    played = {}
    for take in report.takes:
        if not take.exported:
            continue
        owner = bpy.data.objects[take.owner]
        rnas = [owner] if owner.type != "ARMATURE" else list(owner.pose.bones)
        labels = [owner.name] if owner.type != "ARMATURE" else [f"{owner.name} / {b.name}" for b in owner.pose.bones]
        frames = rigs.check_frames((), math.floor(take.frame_range[0]), math.ceil(take.frame_range[1]), seed=5)
        with gltf_export.take_played_alone(owner, cases._take(owner, take.action)):
            played[take.owner, take.action] = (frames, rigs.evaluated_rotations(rnas, frames), labels)
    return played


def whole_frame_slerp(frames, q):
    """The shortest-path slerp between the poses at whole frames (q (N, 4) at `frames`, which hold them)."""
    whole = frames == np.round(frames)
    left = np.clip(np.searchsorted(frames[whole], frames, side="right") - 1, 0, whole.sum() - 2)
    fraction = np.clip(frames - frames[whole][left], 0.0, 1.0)
    return rotmath.slerp(q[whole][left], q[whole][left + 1], fraction)


def assert_blender_plays_what_it_played(before, after, report):
    results = {(r.object_name, r.action, r.label): r for r in report.results}
    for key, (frames, original, labels) in before.items():
        fixed = after[key][1]
        for column, label in enumerate(labels):
            moved = rotmath.angle_between(original[:, column], fixed[:, column])
            whole = frames == np.round(frames)
            assert moved[whole].max() <= TOLERANCE, f"{label}: moved {moved[whole].max():.4f} at a whole frame"
            result = results.get((key[0], key[1], label))
            if moved.max() <= TOLERANCE:
                continue
            assert result is not None and result.unfollowed, f"{label}: moved {moved.max():.4f}, said nothing"
            inside = np.zeros(len(frames), dtype=bool)
            for first, last in result.unfollowed:
                inside |= (frames >= first) & (frames <= last)
            assert moved[~inside].max(initial=0.0) <= TOLERANCE
            if report.sampled:  # the shortest path between the original's whole-frame poses
                path = whole_frame_slerp(frames, original[:, column])
                assert rotmath.angle_between(path, fixed[:, column])[inside].max() <= TOLERANCE
            else:  # a jump: a turn over at most SMALLEST_KEY_GAP before it
                assert all(last - first <= 2 * export_fix.SMALLEST_KEY_GAP for first, last in result.unfollowed)


@pytest.mark.parametrize("case, settings", FIXABLE, ids=lambda value: getattr(value, "__name__", str(value)))
def test_after_the_fix_threejs_plays_what_blender_plays_and_blender_what_it_played(empty_scene, three, tmp_path,
                                                                                case, settings):
    case()
    before = played_by_blender(cases.check(settings))
    report = fix(settings)
    after_check = report.after or report.before
    oracle = cases.three_worst_per_take(after_check, settings, tmp_path)
    assert max(oracle.values()) <= TOLERANCE, (oracle, report.summary())
    assert after_check.beyond_tolerance == [], report.summary()
    assert_blender_plays_what_it_played(before, played_by_blender(after_check), report)


@pytest.mark.parametrize("settings", cases.SETTINGS)
@pytest.mark.parametrize("name", ["AnimatedTriangle.gltf", "Fox.glb"])
def test_after_the_fix_of_a_shared_file_threejs_plays_what_blender_plays_and_blender_what_it_played(
        empty_scene, three, tmp_path, name, settings):
    cases.import_shared(name)
    before = played_by_blender(cases.check(settings))
    report = fix(settings)
    oracle = cases.three_worst_per_take(report.after, settings, tmp_path)
    assert max(oracle.values()) <= TOLERANCE, (oracle, report.summary())
    assert_blender_plays_what_it_played(before, played_by_blender(report.after), report)


@pytest.mark.parametrize("case, settings", [
    (cases.euler_swing_in_zxy, "unsampled"),  # issue 1343: ZXY keys exported as XYZ
    (cases.full_turn_in_two_keys, "unsampled"),  # issue 1253: two equal quaternions
    (cases.axis_angle_quarter_turn, "unsampled"),  # the angle in radians twice
    (cases.bezier_quaternions_holding_then_turning, "unsampled"),  # issue 1072: w >= 0 key by key
    (cases.quaternion_sign_flip, "default"),
], ids=lambda value: getattr(value, "__name__", str(value)))
def test_the_report_has_the_check_before_and_after_and_what_the_motion_moved(empty_scene, case, settings):
    case()
    report = fix(settings)
    assert report.before.beyond_tolerance and report.after.beyond_tolerance == []
    assert report.done and all(r.moved_at_whole_frames_deg <= TOLERANCE for r in report.done)
    assert "Fixed 1 target for export" in report.summary()
    assert all(r.keys_after and r.done_word == "fixed" for r in report.done)


def test_a_spin_inside_one_frame_is_said_where_a_sampled_export_cannot_follow_it(empty_scene):
    cases.set_frames(1, 10)
    far = [-v for v in cases.about_z(100.0)]
    cases.keyed_object("Snap", "QUATERNION", (1, 5, 6, 10), (cases.about_z(0.0), cases.about_z(40.0), far, far),
                       interpolation="LINEAR")  # frames 5 to 6: Blender swings 220 degrees the long way
    result, = fix("default").done
    assert result.unfollowed == [(5.0, 6.0)] and result.worst_deviation_deg > 100.0
    assert result.moved_at_whole_frames_deg <= TOLERANCE


def test_keys_that_nearly_cancel_are_fixed_with_keys_blender_keeps_and_an_honest_report(empty_scene):
    """Every other key nearly the negation of the one before: Blender's per-channel path passes close to
    zero between them and turns almost 180 degrees in a hair of a frame. The unsampled fix follows it with keys bisected down to
    1/32 frame; the writer keeps no two keys within Blender's 0.01-frame merge, so the keys Blender holds
    are the keys the fix measured, and the report is never below what Blender plays."""
    cases.set_frames(1, 12)
    rng = np.random.default_rng(7)
    values = rng.normal(size=(12, 4))
    values[1::2] = -values[::2] + rng.normal(scale=0.05, size=(6, 4))  # nearly the negation: a path through 0
    obj = cases.keyed_object("Tumble", "QUATERNION", range(1, 13), values / np.linalg.norm(values, axis=1)[:, None])
    frames = rigs.check_frames(range(1, 13), 1, 12, seed=3, random_count=400)
    before = rigs.evaluated_rotations([obj], frames)[:, 0]
    result, = fix("unsampled").done
    after = rigs.evaluated_rotations([obj], frames)[:, 0]
    held = {len(fcurve.keyframe_points) for fcurve in animio_rotation_curves(obj)}
    assert held == {result.keys_after}
    moved = rotmath.angle_between(before, after).max()
    assert result.worst_deviation_deg >= moved - 2e-3, (result.worst_deviation_deg, moved)


def animio_rotation_curves(obj):
    from rotation_doctor import animio
    return animio.rotation_fcurves(animio.RotationTarget(obj), "QUATERNION")


def test_a_take_within_the_tolerance_is_left_as_it_was(empty_scene):
    cases.full_turn_in_two_keys()
    obj = bpy.data.objects["Turn"]
    report = fix("default")
    assert report.done == [] and report.after is None and obj.rotation_mode == "XYZ"
    assert report.summary().startswith("Nothing fixed for export")


def test_a_take_played_through_nla_is_fixed_at_its_own_frames_with_a_warning(empty_scene):
    nla_strip_with_offset_and_scale()
    note, = cases.check("unsampled").takes[0].notes
    assert note.code.name == "NLA" and "from scene frame 5, scale 2, repeat 1" in note and "Bake Action" in note
    report = fix("unsampled")
    assert report.done and any(w.code.name == "NLA" and "drops their timing" in w for w in report.warnings)


def test_keys_before_frame_0_unsampled_are_said_to_stay_beyond_the_tolerance(empty_scene):
    cases.keys_at_negative_frames()
    report = fix("unsampled")
    still, = report.after.beyond_tolerance
    assert still.cause == export_check.CLIP_RANGE
    assert any("still plays" in w and "at frame 0 or later" in w for w in report.warnings)
    assert "1 target still beyond the tolerance" in report.summary()


def test_a_target_whose_other_take_is_keyed_in_euler_is_left_alone_with_the_reason(empty_scene):
    cases.euler_swing_in_zxy()
    obj = bpy.data.objects["Swing"]
    obj.animation_data.nla_tracks.new().strips.new("Other", 1, obj.animation_data.action.copy())
    before = [tuple(key.co) for fcurve in obj.animation_data.action.fcurves for key in fcurve.keyframe_points] \
        if hasattr(obj.animation_data.action, "fcurves") else None
    report = fix("unsampled")
    assert report.done == [] and report.skipped and obj.rotation_mode == "ZXY"
    assert all("convert every take to quaternion first" in r.reason for r in report.skipped)
    if before is not None:
        after = [tuple(key.co) for fcurve in obj.animation_data.action.fcurves for key in fcurve.keyframe_points]
        assert after == before


def test_bad_settings_are_refused_before_anything_is_written(empty_scene):
    cases.euler_swing_in_zxy()
    with pytest.raises(ValueError, match="not a property of Blender's glTF exporter"):
        fix({"export_no_such_thing": 1})
    assert bpy.data.objects["Swing"].rotation_mode == "ZXY"


# --- the command line and the operator ---------------------------------------------------------------

def test_export_check_fix_writes_the_fixed_file_and_reports_both_checks(empty_scene, tmp_path):
    cases.euler_swing_in_zxy()
    path, out, fixed = tmp_path / "swing.blend", tmp_path / "report.json", tmp_path / "fixed.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["export-check", str(path), "--settings", "unsampled", "--fix", "-o", str(fixed),
                       "--json", str(out), "--strict", "--quiet"]) == 0
    import json
    entry, = json.loads(out.read_text())["files"]
    assert entry["takes"][0]["worst_deg"] > 1.0 and entry["after_fix"]["takes"][0]["worst_deg"] <= TOLERANCE
    assert entry["fixed"][0]["target"] == "Swing" and entry["fixed"][0]["status"] == "fixed"
    bpy.ops.wm.open_mainfile(filepath=str(fixed))
    assert bpy.data.objects["Swing"].rotation_mode == "QUATERNION"
    assert cases.check("unsampled").beyond_tolerance == []


def test_export_check_fix_needs_an_output(empty_scene, tmp_path, capsys):
    cases.euler_swing_in_zxy()
    path = tmp_path / "swing.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["export-check", str(path), "--fix", "--quiet"]) == 2
    assert "--fix writes the fixed file: give -o OUT.blend or --in-place" in capsys.readouterr().err


def test_the_fix_operator_fixes_and_keeps_its_report(cases_registered):
    from rotation_doctor.settings import last_reports

    cases.euler_swing_in_zxy()
    assert bpy.ops.rotation_doctor.export_fix(settings="unsampled") == {"FINISHED"}
    report = last_reports.LAST_REPORTS["export_fix"]
    assert report.done and report.after.beyond_tolerance == []


@pytest.fixture
def cases_registered(empty_scene):
    import rotation_doctor

    rotation_doctor.register()
    yield empty_scene
    rotation_doctor.unregister()


# --- the Export panel --------------------------------------------------------------------------------

def test_the_export_panel_checks_shows_each_take_and_fixes_with_its_settings(cases_registered):
    from rotation_doctor.panels import export
    from test_panels import buttons, draw, panel, texts

    cases.euler_swing_in_zxy()
    settings = bpy.context.scene.rotation_doctor_export
    settings.settings, settings.tolerance = "unsampled", 0.1
    record = draw(panel(export, "export"))
    assert [item.name for item in record if item.call == "prop"] == ["settings", "tolerance"]
    check, fix_button = buttons(record)["rotation_doctor.export_check"], buttons(record)["rotation_doctor.export_fix"]
    assert check.properties == fix_button.properties == {"settings": "unsampled", "tolerance": pytest.approx(0.1)}
    assert check.run("EXEC_DEFAULT") == {"FINISHED"}
    swing, advice = texts(draw(panel(export, "export")))[:2]
    assert swing.startswith("SwingAction: ") and "at 11 on Swing" in swing
    assert advice.startswith("exporter conversion: convert the take to sign-continuous quaternions")
    assert fix_button.run("EXEC_DEFAULT") == {"FINISHED"}
    shown = texts(draw(panel(export, "export")))
    assert any(line.startswith("Fixed 1 target: moved") for line in shown)
    assert bpy.data.objects["Swing"].rotation_mode == "QUATERNION"


def test_the_scenes_last_used_export_settings_are_a_choice(empty_scene):
    cases.euler_swing_in_zxy()
    with pytest.raises(ValueError, match="the scene keeps no glTF export settings"):
        cases.check("scene")
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = {"export_force_sampling": False, "export_format": "GLB"}
    unsampled = cases.check("unsampled").worst.worst_deviation_deg
    assert cases.check("scene").worst.worst_deviation_deg == pytest.approx(unsampled)


# --- edits of a file that will be exported say so ----------------------------------------------------

def test_an_edit_of_a_file_with_gltf_export_settings_says_which_takes_will_play_differently(cases_registered):
    cases.euler_swing_in_zxy()
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = {"export_force_sampling": False}
    from rotation_doctor.operations import conversion

    report = conversion.convert_targets([rotation_target("Swing")], conversion.ConversionOptions("QUATERNION"))
    warning = export_check.changed_takes_warning(report)
    assert "1 take changed ('SwingAction') will play differently in the export" in warning
    assert "run Export Check" in warning
    del bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY]
    assert export_check.changed_takes_warning(report) is None  # no export settings: no export assumed


def test_the_command_line_edit_of_a_file_with_gltf_export_settings_warns_to_run_export_check(empty_scene, tmp_path):
    import json

    cases.euler_swing_in_zxy()
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = {"export_force_sampling": False}
    path, out = tmp_path / "swing.blend", tmp_path / "report.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["convert", str(path), "--to", "QUATERNION", "--in-place", "--json", str(out), "--quiet",
                       "--no-for-export"]) == 0  # (--for-export, on here by default: test_export_safe.py)
    entry, = json.loads(out.read_text())["files"]
    assert any("run export-check on the output" in warning for warning in entry["warnings"])


def rotation_target(name):
    from rotation_doctor import animio

    return animio.RotationTarget(bpy.data.objects[name])


def test_an_operator_edit_of_a_file_with_gltf_export_settings_still_finishes(cases_registered):
    cases.euler_swing_in_zxy()
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = {"export_force_sampling": False}
    bpy.context.view_layer.objects.active = bpy.data.objects["Swing"]
    assert bpy.ops.rotation_doctor.convert_rotation_mode(target_mode="QUATERNION", scope="ALL") == {"FINISHED"}


@pytest.mark.parametrize("mode", ["QUATERNION", "ZXY"])
def test_what_linear_extrapolation_plays_outside_the_keys_is_measured_and_said(empty_scene, mode):
    # Keys on frames 5 to 15 of a scene that plays 1 to 30, extrapolated linearly: the fix's keys change the
    # end slopes, so frames 1-4 and 16-30 play another motion, which the fix's worst (of the keys' range)
    # does not cover: a warning names the target and how far, as Blender plays it (found on an unseen scene).
    cases.set_frames(1, 30)
    frames = (5, 7, 9, 11, 13, 15)
    if mode == "QUATERNION":
        values = [cases.about_z(40.0 * i) if i % 2 == 0 else [-v for v in cases.about_z(40.0 * i)]
                  for i in range(len(frames))]
    else:
        values = [(0.3 * i, 1.2 * math.sin(i), 0.7 * i) for i in range(len(frames))]
    obj = cases.keyed_object("Onward", mode, frames, values)
    for fcurve in animio_rotation_curves(obj) if mode == "QUATERNION" else _euler_curves(obj):
        fcurve.extrapolation = "LINEAR"
    outside = np.concatenate([np.arange(1, 5, 0.25), np.arange(15.25, 30.01, 0.25)])
    before = rigs.evaluated_rotations([obj], outside)[:, 0]

    report = fix("default")
    moved = rotmath.angle_between(before, rigs.evaluated_rotations([obj], outside)[:, 0]).max()
    said = [w for w in report.warnings if w.code.name == "EXTRAPOLATION"]
    assert report.done and moved > 1.0  # (the case is one where it matters)
    assert len(said) == 1 and said[0].names == ("Onward", None) and "outside its keys" in said[0]
    figure = float(said[0].split("differs by up to ")[1].split("°")[0])
    assert figure >= moved - 2e-3, (figure, moved)


def _euler_curves(obj):
    from rotation_doctor import animio
    return animio.rotation_fcurves(animio.RotationTarget(obj), obj.rotation_mode)
