"""For glTF export: Simplify, Clean Up and Convert of a file that will be exported (it keeps glTF export
settings, or --for-export) do not make the export worse without saying so. For an unsampled export the
takes they changed get keys the export plays as Blender does (three.js within 0.1 degrees), and Blender's
motion moved at most what the edit and the fix report together; for a sampled export their keys stay,
and the report names the frames where the export will play beyond the tolerance, its worst being what
three.js plays. --no-for-export leaves the keys as the edit made them, with the warning to run export-check.
"""

import json

import bpy
import numpy as np
import pytest

from rotation_doctor import rotmath
from rotation_doctor.animio import action_compat, gltf_export
from rotation_doctor.cli import batch

import rigs
import test_export_check as cases
from test_export_check import three  # noqa: F401 (the fixture: three.js installed, or the test skipped)

TOLERANCE = 0.1
UNSAMPLED, SAMPLED = {"export_force_sampling": False}, {"export_force_sampling": True}


def dense_turn_crossing_w_0():
    """LINEAR sign-continuous quaternion keys at every frame turning 250 degrees about a tilted axis with
    a wobble (w crosses 0): an unsampled export plays it within 0.003 degrees, until Simplify makes
    Bezier keys of it, which the exporter makes w >= 0 one by one and plays as a cubic spline."""
    cases.set_frames(1, 40)
    frames = np.arange(1, 41)
    angles = np.radians(np.linspace(0.0, 250.0, 40) + 20.0 * np.sin(frames / 3.0))
    values = np.stack([np.cos(angles / 2), np.zeros(40), 0.3 * np.sin(angles / 2), np.sin(angles / 2)], axis=1)
    cases.keyed_object("Turn", "QUATERNION", frames, values / np.linalg.norm(values, axis=1, keepdims=True),
                       interpolation="LINEAR")


def saved_with_export_settings(tmp_path, settings):
    if settings is not None:
        bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = dict(settings)
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def edited(command, path, tmp_path, *extra):
    """Run `command` on `path` to a new file; (its JSON report's file entry, the output path)."""
    out, report = tmp_path / f"{command}.blend", tmp_path / f"{command}.json"
    assert batch.main([command, str(path), "-o", str(out), "--json", str(report), "--quiet", *extra]) == 0
    entry, = json.loads(report.read_text())["files"]
    return entry, out


def played(frames):
    turn = bpy.data.objects["Turn"]
    return rigs.evaluated_rotations([turn], frames)[:, 0]


def threejs_worst(settings, tmp_path):
    report = cases.check(settings)
    return report, max(cases.three_worst_per_take(report, settings, tmp_path).values())


FRAMES = rigs.check_frames((), 1, 40, seed=9)


@pytest.mark.parametrize("command", ["simplify", "cleanup"])
def test_for_an_unsampled_export_the_edited_take_gets_keys_threejs_plays_as_blender_does(empty_scene, three,
                                                                                        tmp_path, command):
    dense_turn_crossing_w_0()
    original = played(FRAMES)
    path = saved_with_export_settings(tmp_path, UNSAMPLED)
    _, alone = edited(command, path, tmp_path, "--no-for-export")
    bpy.ops.wm.open_mainfile(filepath=str(alone))
    assert threejs_worst(UNSAMPLED, tmp_path)[1] > 10.0  # what the edit alone does to the export
    entry, out = edited(command, path, tmp_path)
    bpy.ops.wm.open_mainfile(filepath=str(out))
    _, worst = threejs_worst(UNSAMPLED, tmp_path)
    assert worst <= TOLERANCE
    export = entry["export"]
    assert export["sampled"] is False and export["takes"][0]["worst_deg"] <= TOLERANCE
    fixed, = export["fixed"]
    assert fixed["status"] == "fixed" and bpy.data.objects["Turn"].rotation_mode == "QUATERNION"
    assert {key.interpolation for fc in action_compat.fcurves_of(bpy.data.objects["Turn"])
            for key in fc.keyframe_points} == {"LINEAR"}
    edit_worst = max(t["worst_deviation_deg"] for t in entry["targets"] if t["worst_deviation_deg"] is not None)
    moved = rotmath.angle_between(original, played(FRAMES)).max()
    assert moved <= edit_worst + fixed["moved_deg"] + 1e-4  # what the edit and the fix say, together


def test_for_a_sampled_export_the_keys_stay_and_the_frames_beyond_the_tolerance_are_named(empty_scene, three,
                                                                                        tmp_path):
    dense_turn_crossing_w_0()
    path = saved_with_export_settings(tmp_path, SAMPLED)
    plain, _ = edited("simplify", path, tmp_path, "--no-for-export")
    entry, out = edited("simplify", path, tmp_path)
    assert [t["keys"] for t in entry["targets"]] == [t["keys"] for t in plain["targets"]]
    export = entry["export"]
    assert export["sampled"] is True and "fixed" not in export
    target, = export["takes"][0]["targets"]
    bpy.ops.wm.open_mainfile(filepath=str(out))
    _, worst = threejs_worst(SAMPLED, tmp_path)
    assert target["worst_deg"] == pytest.approx(worst, abs=max(0.01, 0.02 * worst))
    assert target["worst_deg"] > TOLERANCE and target["beyond_frames"]
    assert any(first <= target["frame"] <= last for first, last in target["beyond_frames"])
    said = " ".join(export["warnings"])
    assert "Turn: 'TurnAction' will play up to" in said and f"{target['frame']:g}" in said


def test_convert_for_an_unsampled_export_gives_keys_the_export_plays_as_blender_does(empty_scene, three, tmp_path):
    cases.euler_swing_in_zxy()  # issue 1343: an unsampled export plays non-XYZ Euler keys as XYZ
    path = saved_with_export_settings(tmp_path, UNSAMPLED)
    entry, out = edited("convert", path, tmp_path, "--to", "YXZ")
    bpy.ops.wm.open_mainfile(filepath=str(out))
    assert threejs_worst(UNSAMPLED, tmp_path)[1] <= TOLERANCE
    assert entry["export"]["fixed"][0]["status"] == "fixed"
    assert bpy.data.objects["Swing"].rotation_mode == "QUATERNION"  # (what the unsampled export plays)


def test_for_export_is_off_without_export_settings_and_on_when_asked(empty_scene, tmp_path):
    dense_turn_crossing_w_0()
    path = saved_with_export_settings(tmp_path, None)
    entry, _ = edited("simplify", path, tmp_path)
    assert "export" not in entry
    entry, _ = edited("simplify", path, tmp_path, "--for-export")  # the exporter's defaults: sampled
    assert entry["export"]["sampled"] is True


def test_no_for_export_keeps_the_edit_and_warns_to_run_export_check(empty_scene, tmp_path):
    dense_turn_crossing_w_0()
    path = saved_with_export_settings(tmp_path, UNSAMPLED)
    entry, out = edited("simplify", path, tmp_path, "--no-for-export")
    assert "export" not in entry
    assert any("run export-check on the output" in warning for warning in entry["warnings"])
    bpy.ops.wm.open_mainfile(filepath=str(out))
    assert {key.interpolation for fc in action_compat.fcurves_of(bpy.data.objects["Turn"])
            for key in fc.keyframe_points} == {"BEZIER"}


def test_bad_remembered_export_settings_are_one_line_and_leave_no_output(empty_scene, tmp_path, capsys):
    dense_turn_crossing_w_0()
    path = saved_with_export_settings(tmp_path, {"export_no_such_setting": 1})
    out = tmp_path / "out.blend"
    assert batch.main(["simplify", str(path), "-o", str(out), "--quiet"]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--for-export" in error and "export_no_such_setting" in error
    assert not out.exists()


@pytest.fixture
def registered(empty_scene):
    import rotation_doctor

    rotation_doctor.register()
    yield empty_scene
    rotation_doctor.unregister()


@pytest.mark.parametrize("operator", ["simplify", "clean_up"])
def test_the_sidebars_edit_of_a_file_for_an_unsampled_export_gives_keys_threejs_plays_as_blender_does(
        registered, three, tmp_path, operator):
    dense_turn_crossing_w_0()
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = dict(UNSAMPLED)
    bpy.context.view_layer.objects.active = bpy.data.objects["Turn"]
    assert getattr(bpy.ops.rotation_doctor, operator)(scope="ALL") == {"FINISHED"}
    assert threejs_worst(UNSAMPLED, tmp_path)[1] <= TOLERANCE
    assert {key.interpolation for fc in action_compat.fcurves_of(bpy.data.objects["Turn"])
            for key in fc.keyframe_points} == {"LINEAR"}


def test_the_sidebars_edit_with_for_export_off_keeps_its_bezier_keys(registered):
    dense_turn_crossing_w_0()
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = dict(UNSAMPLED)
    bpy.context.view_layer.objects.active = bpy.data.objects["Turn"]
    assert bpy.ops.rotation_doctor.simplify(scope="ALL", for_export=False) == {"FINISHED"}
    assert {key.interpolation for fc in action_compat.fcurves_of(bpy.data.objects["Turn"])
            for key in fc.keyframe_points} == {"BEZIER"}


def test_the_sidebars_edit_refuses_remembered_settings_the_exporter_has_not_and_changes_nothing(registered):
    dense_turn_crossing_w_0()
    bpy.context.scene[gltf_export.SCENE_SETTINGS_KEY] = {"export_no_such_setting": 1}
    bpy.context.view_layer.objects.active = bpy.data.objects["Turn"]
    keys = len(action_compat.fcurves_of(bpy.data.objects["Turn"])[0].keyframe_points)
    with pytest.raises(RuntimeError, match="export_no_such_setting"):
        bpy.ops.rotation_doctor.simplify(scope="ALL")
    assert len(action_compat.fcurves_of(bpy.data.objects["Turn"])[0].keyframe_points) == keys
