"""Trust audit of issue 21's fixes: scenes no test had built, each measured with Blender's own
evaluation against what the report says."""

import json

import bpy
import mathutils
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.cli import batch
from rotation_doctor.operations import conversion, fixes, visualbake
from rotation_doctor.settings import shown_results
from rotation_doctor.settings.last_reports import LAST_REPORTS
from test_panels import registered  # noqa: F401  (a fixture)

FRAMES = np.arange(1, 41)


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 40
    yield empty_scene


def _file_of_modes(tmp_path, modes):
    """A .blend with one bone per mode keyed every frame, smooth (nothing to fix)."""
    rng = np.random.default_rng(5)
    rig = rigs.new_armature(list(modes))
    for mode in modes:
        rigs.key_rotation(rig.pose.bones[mode], mode, FRAMES,
                          rigs.random_smooth_values(mode, len(FRAMES), rng, step_deg=3.0))
    path = tmp_path / "modes.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


@pytest.mark.parametrize("fix, modes, applies_to", [
    ("--flips", ("XYZ", "ZXY", "AXIS_ANGLE"), "quaternion"),
    ("--euler", ("QUATERNION", "AXIS_ANGLE"), "Euler")])
def test_a_fix_that_applies_to_no_target_is_not_a_skip_and_strict_passes(tmp_path, capsys, fix, modes, applies_to):
    path, report_path = _file_of_modes(tmp_path, modes), tmp_path / "fix.json"
    before = path.read_bytes()

    status = batch.main(["fix", str(path), fix, "-o", str(tmp_path / "out.blend"), "--json", str(report_path),
                         "--strict"])

    assert status == 0
    assert f"{path}: Not applicable: no {applies_to} targets" in capsys.readouterr().out
    report = json.loads(report_path.read_text())
    assert report["summary"]["skipped"] == 0 and report["files"][0]["targets"] == []
    assert path.read_bytes() == before


def test_a_fix_of_a_mixed_rig_reports_the_targets_it_is_for_and_leaves_out_the_others(tmp_path):
    _file_of_modes(tmp_path, ("QUATERNION", "XYZ", "AXIS_ANGLE"))
    rig = bpy.data.objects["Rig"]
    targets = [animio.RotationTarget(rig, name) for name in ("QUATERNION", "XYZ", "AXIS_ANGLE")]

    flips, euler = fixes.fix_quaternion_flips(targets), fixes.euler_filter(targets)

    assert [(r.label, r.status.value) for r in flips.results] == [("Rig / QUATERNION", "unchanged")]
    assert [(r.label, r.status.value) for r in euler.results] == [("Rig / XYZ", "unchanged")]
    assert "skipped" not in flips.summary() + euler.summary()
    assert fixes.fix_quaternion_flips(targets[1:]).summary() == "Not applicable: no quaternion targets"


def test_fix_of_an_axis_angle_file_says_neither_fix_applies(tmp_path, capsys):
    path = _file_of_modes(tmp_path, ("AXIS_ANGLE",))

    assert batch.main(["fix", str(path), "-o", str(tmp_path / "out.blend"), "--strict", "--quiet"]) == 0
    assert "Not applicable: no quaternion or Euler targets" in capsys.readouterr().out


def _tracking_an_orbit(name="Tracking"):
    """An empty whose Damped Track follows a goal orbiting it from frame -40 to 40 (keyed, linear)."""
    goal = rigs.new_empty("Goal")
    for frame in range(-40, 41, 5):
        angle = np.radians(9.0 * frame)
        goal.location = (np.cos(angle), np.sin(angle), 0.3)
        goal.keyframe_insert("location", frame=frame)
    tracking = rigs.new_empty(name)
    tracking.rotation_mode = "XYZ"
    tracking.constraints.new("DAMPED_TRACK").target = goal
    return tracking


def _world_rotations(rnas, frames):
    return rigs.rotations_shown(rnas, frames, lambda rna: rna.matrix_world)


@pytest.mark.parametrize("front_end", ["library", "cli"])
def test_bake_visual_without_a_range_bakes_the_preview_range_below_frame_0_too(tmp_path, front_end):
    scene = bpy.context.scene
    scene.use_preview_range, scene.frame_preview_start, scene.frame_preview_end = True, -30, -5
    tracking = _tracking_an_orbit()
    frames = np.concatenate([rigs.check_frames([], -30, -5, seed=3), rigs.check_frames([], 1, 40, seed=4)])
    shown = _world_rotations([tracking], frames)

    if front_end == "library":
        report = visualbake.bake_visual([animio.RotationTarget(tracking)])
        reported = report.results[0].worst_deviation_deg
        assert report.frame_range == (-30.0, 40.0)
    else:
        path, out, report_path = tmp_path / "orbit.blend", tmp_path / "baked.blend", tmp_path / "bake.json"
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
        assert batch.main(["bake", str(path), "-o", str(out), "--json", str(report_path), "--quiet"]) == 0
        reported = json.loads(report_path.read_text())["files"][0]["targets"][0]["worst_deviation_deg"]
        bpy.ops.wm.open_mainfile(filepath=str(out))
        tracking = bpy.data.objects["Tracking"]

    tracking.constraints[0].mute = True
    measured = rotmath.angle_between(shown, _world_rotations([tracking], frames))[:, 0]
    assert measured.max() <= 0.1 + 2e-3
    rigs.assert_reported_worst_is_honest(reported, measured.max())


def _copy_rotation_mixing(keyed_parent_and_inverses=False):
    """An object (YZX, with a delta rotation) under a rotated parent, its Copy Rotation (ADD) following
    a keyed source over frames 1-60; optionally the parent keyed and both with parent inverses (one
    scaled). Returns (object, constraint)."""
    source = rigs.new_empty("Source")
    rigs.key_rotation(source, "XYZ", [1, 60], [(0, 0, 0), (1, 2, 3)])
    grandparent, parent = rigs.new_empty("Grandparent"), rigs.new_empty("Parent")
    grandparent.rotation_euler = (0.3, 0.8, -0.4)
    parent.parent = grandparent
    mixing = rigs.new_empty("Mixing")
    mixing.parent = parent
    if keyed_parent_and_inverses:
        parent.matrix_parent_inverse = mathutils.Matrix.Rotation(1.1, 4, "Z")
        rigs.key_rotation(parent, "ZXY", [1, 60], [(0.2, 0.1, 0), (1, -1, 2)])
        mixing.matrix_parent_inverse = mathutils.Matrix.Rotation(-0.7, 4, "Y") @ mathutils.Matrix.Scale(1.3, 4)
    mixing.rotation_mode, mixing.rotation_euler = "YZX", (0.5, 0.5, 0.5)
    mixing.delta_rotation_euler = (0.4, -0.2, 0.9)
    copy = mixing.constraints.new("COPY_ROTATION")
    copy.target, copy.mix_mode = source, "ADD"
    bpy.context.scene.frame_end = 60
    return mixing, copy


def test_bake_visual_of_a_pose_that_jumps_between_two_float32_frames_bakes_it_and_reports_honestly():
    """Copy Rotation mixing (ADD) onto an object with a delta rotation under a rotated parent: what
    Blender shows jumps by 59 degrees near frame 52.7675, back and forth between neighbouring float32
    frames (it used to end in 'Euler angles contain NaN': the plan's midpoint of two samples one
    float32 step apart was one of them). No keys follow that flicker: the report says how far off
    they may be there, and everywhere else they hold the tolerance."""
    mixing, copy = _copy_rotation_mixing()
    frames = np.union1d(rigs.check_frames([], 1, 60, seed=8, random_count=500),
                        np.linspace(52.76, 52.775, 31))  # (around the jump)
    shown = _world_rotations([mixing], frames)

    report = visualbake.bake_visual([animio.RotationTarget(mixing)])

    copy.mute = True
    measured = rotmath.angle_between(shown, _world_rotations([mixing], frames))[:, 0]
    result = report.results[0]
    assert result.status.value == "done", result.reason
    flicker = (frames > 52.76) & (frames < 52.775)
    assert measured[~flicker].max() <= 0.1 + 2e-3
    assert result.worst_deviation_deg >= measured.max() - 2e-3
    # Whether keys can follow what Blender shows there depends on its float32 arithmetic (4.2 to 5.0
    # flicker between two poses 59 degrees apart; 5.2 and 5.3 play the keys within 0.003 there): where
    # they cannot, the report's worst is there.
    if measured[flicker].max() > 0.1 + 2e-3:
        assert 52.76 < result.worst_frame < 52.775


def _only_in_an_nla_strip(obj, start, **strip_settings):
    """Push `obj`'s action down into an NLA strip at `start` (no active action left)."""
    action = obj.animation_data.action
    strip = obj.animation_data.nla_tracks.new().strips.new("Take", start, action)
    for name, value in strip_settings.items():
        setattr(strip, name, value)
    obj.animation_data.action = None
    return strip


def test_converting_to_axis_angle_an_object_its_strip_leaves_unposed_before_it_starts():
    """Before a HOLD_FORWARD strip starts nothing plays: the axis-angle property Blender holds there has
    a zero axis (the identity), which the measurement refused ('zero rotation axis has no direction',
    an internal error)."""
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = -30, 150
    spinning = rigs.new_empty("Spinning")
    key_frames = np.arange(1, 41, 3)
    rigs.key_rotation(spinning, "XYZ", key_frames,
                      rigs.random_smooth_values("XYZ", len(key_frames), np.random.default_rng(3)))
    _only_in_an_nla_strip(spinning, 1, scale=0.6, repeat=3.0, extrapolation="HOLD_FORWARD",
                          blend_in=0.0, blend_out=0.0)
    frames = rigs.check_frames(key_frames, -30, 150, seed=9, random_count=500)
    before = _world_rotations([spinning], frames)

    report = conversion.convert_targets([animio.RotationTarget(spinning)],
                                        conversion.ConversionOptions(target_mode="AXIS_ANGLE"))

    result = report.results[0]
    assert result.status.value == "done", result.reason
    measured = rotmath.angle_between(before, _world_rotations([spinning], frames))[:, 0].max()
    assert measured <= 0.1 + 2e-3
    assert result.worst_deviation_deg >= measured - 2e-3


def test_bake_visual_never_reports_more_than_180_degrees():
    """Where the pose flickers between samples the estimate between them (the plan's, with how sharply
    the motion bends) added up to 208.6 degrees, an angle no two rotations are apart."""
    mixing, copy = _copy_rotation_mixing(keyed_parent_and_inverses=True)
    frames = rigs.check_frames([], 1, 60, seed=10, random_count=500)
    shown = _world_rotations([mixing], frames)

    report = visualbake.bake_visual([animio.RotationTarget(mixing)])

    copy.mute = True
    measured = rotmath.angle_between(shown, _world_rotations([mixing], frames))[:, 0].max()
    assert measured <= 0.1 + 2e-3
    assert measured - 2e-3 <= report.results[0].worst_deviation_deg <= 180.0


def test_the_sidebars_fix_on_a_rig_it_is_not_for_says_not_applicable(registered, tmp_path):
    _file_of_modes(tmp_path, ("XYZ", "AXIS_ANGLE"))

    assert bpy.ops.rotation_doctor.fix_quaternion_flips(scope="ALL") == {"CANCELLED"}  # nothing to change

    report = LAST_REPORTS["fix_quaternion_flips"]
    assert report.results == [] and report.summary() == "Not applicable: no quaternion targets"
    assert shown_results.fix_lines(report) == [("Not applicable: no quaternion targets", "INFO")]
