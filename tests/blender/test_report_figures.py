"""What a report says is what Blender plays, for every target it changed (issue 21, case 13).

- a re-bake says how far the played motion moved, beside how close it plays to the chosen path;
- every object or bone that plays a shared action's curves, and changed with the target, is a row of
  its own with its own figure;
- a rotation curve with no keys is said to be one, never a mode mismatch;
- a message suggests "set Scope to All" only where the scope is not All already.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio
from rotation_doctor.operations import analysis, cleanup, conversion, fixes, rebake, simplify
from rotation_doctor.operations.report import Code, Status
from rotation_doctor.settings import shown_results, targets

SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")).resolve() / "data"
needs_mocap = pytest.mark.skipif(not (SHARED_DATA / "01_01.bvh").exists() and os.environ.get("CI") != "true",
                                 reason="../shared/data/01_01.bvh is not here")
SLOTTED = "layers" in bpy.types.Action.bl_rna.properties
SCENE = (1, 241)


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = SCENE
    yield empty_scene


_worst_per_rna = rigs.worst_angle_per_rna


MOCAP_BONES = ("LeftArm", "LeftForeArm", "RightUpLeg", "Hips")


def _mocap_keyed_every_8_frames():
    """Four bones of CMU 01_01 (its own Euler order, ZYX) keyed with its poses every 8 frames of 1..241,
    Bezier as Blender keys them: real motion, whose in-betweens a re-bake changes."""
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(SHARED_DATA / "01_01.bvh"), rotate_mode="NATIVE")
    mocap = bpy.context.object
    frames = np.arange(SCENE[0], SCENE[1] + 1, 8.0)
    poses = {name: (mocap.pose.bones[name].rotation_mode,
                    animio.RotationSource(animio.RotationTarget(mocap, name)).evaluate(frames, normalize=False))
             for name in MOCAP_BONES}
    bpy.data.objects.remove(mocap)
    rig = rigs.new_armature(MOCAP_BONES)
    for name, (mode, values) in poses.items():
        rigs.key_rotation(rig.pose.bones[name], mode, frames, values)
    return rig, frames


@needs_mocap
@pytest.mark.parametrize("interpolation, adaptive, frame_range", [
    ("SLERP", True, None), ("SQUAD", True, None), ("NLERP", False, None), ("SLERP", True, (60, 150))])
def test_a_rebake_of_mocap_says_how_far_the_played_motion_moved_and_how_close_it_is_to_the_path(
        interpolation, adaptive, frame_range):
    rig, key_frames = _mocap_keyed_every_8_frames()
    bones = [rig.pose.bones[name] for name in MOCAP_BONES]
    check = rigs.check_frames(key_frames, *SCENE, seed=5, random_count=400)
    before = rigs.evaluated_rotations(bones, check)

    report = rebake.rebake_targets([animio.RotationTarget(rig, name) for name in MOCAP_BONES],
                                   rebake.RebakeOptions(interpolation, adaptive=adaptive, tolerance_deg=0.1,
                                                        step=2, frame_range=frame_range))

    measured = _worst_per_rna(before, rigs.evaluated_rotations(bones, check))
    # the new path is another motion between the keys, and the report says so
    assert measured.max() > (5.0 if frame_range is None else 0.1)
    for result, moved in zip(report.rebaked, measured):
        rigs.assert_reported_worst_is_honest(result.moved_deg, moved)
        if adaptive:  # and it is the path asked for, within the tolerance
            assert result.worst_deviation_deg <= 0.1 + 2e-3
    most = report.most_moved
    assert most.moved_deg == max(r.moved_deg for r in report.rebaked)
    summary = report.summary()
    assert f"the motion moved up to {rebake.degrees_up(most.moved_deg)}° at frame {most.moved_frame:g} " \
           f"on {most.label}" in summary
    assert f"from the {interpolation} path" in summary
    lines = [text for text, _ in shown_results.lines_of("rebake", report)]
    assert lines[:4] == ["Re-baked 4 targets", f"Motion moved ≤ {rebake.degrees_up(most.moved_deg)}°",
                         f"at frame {round(most.moved_frame, 2):g}", f"on {most.label.rpartition(' / ')[2]}"]
    assert lines[4] == f"{report.worst.worst_deviation_deg:.3g}° from the {interpolation} path"


def _plays_twice_as_fast_from_frame_5(obj, source, action_frame_end=None):
    """`obj` plays `source`'s action in an NLA strip from frame 5, twice as fast (up to `action_frame_end`)."""
    obj.animation_data_create()
    strip = obj.animation_data.nla_tracks.new().strips.new("Shared", 5, source.animation_data.action)
    if SLOTTED:
        strip.action_slot = source.animation_data.action_slot
    if action_frame_end is not None:
        strip.action_frame_end = action_frame_end
    strip.scale = 0.5


def _four_players_of_one_action(mode):
    """A keyed in `mode`; B and C play its action as theirs; D plays its first 14 frames in an NLA
    strip, twice as fast from frame 5 (so D's motion, and what an edit does to it, is D's own)."""
    a, b, c, d = (rigs.new_empty(name) for name in "ABCD")
    rigs.key_rotation(a, mode, [1, 15, 30, 40], rigs.random_smooth_values(mode, 4, np.random.default_rng(3),
                                                                        step_deg=50.0))
    for other in (b, c):
        rigs.share_action(a, other)
    _plays_twice_as_fast_from_frame_5(d, a, action_frame_end=14.0)
    for other in (b, c, d):
        other.rotation_mode = mode
    return [a, b, c, d]


def _flip_the_sign_of_the_key_at(obj, frame):
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
        for point in fcurve.keyframe_points:
            if point.co[0] == frame:
                point.co[1], point.handle_left[1], point.handle_right[1] = (
                    -point.co[1], -point.handle_left[1], -point.handle_right[1])
        fcurve.update()


@pytest.mark.parametrize("edit", ["rebake", "convert", "fix flips"])
def test_every_object_that_plays_a_shared_action_is_a_row_with_its_own_measured_figure(edit):
    players = _four_players_of_one_action("QUATERNION")
    _flip_the_sign_of_the_key_at(players[0], 40)  # (for the fix: 30..40 swings the long way; D plays 1..14)
    check = rigs.check_frames([1, 5, 12, 15, 19.5, 30, 40], 1, 60, seed=9, random_count=300)
    bpy.context.scene.frame_end = 60
    before = rigs.evaluated_rotations(players, check)

    if edit == "rebake":
        report = rebake.rebake_targets([animio.RotationTarget(players[0])], rebake.RebakeOptions("SLERP"))
        figures = {r.label: r.moved_deg for r in report.done}
    elif edit == "convert":
        report = conversion.convert_targets([animio.RotationTarget(players[0])],
                                            conversion.ConversionOptions("XYZ", "KEYS"))
        figures = {r.label: r.worst_deviation_deg for r in report.done}
    else:
        report = fixes.fix_quaternion_flips([animio.RotationTarget(players[0])])
        figures = {r.label: r.worst_deviation_deg for r in report.done}

    measured = _worst_per_rna(before, rigs.evaluated_rotations(players, check))
    assert [r.label for r in report.done] == ["A", "B", "C", "D"]
    assert [r.shares_with for r in report.done] == [None, "A", "A", "A"]
    for player, moved in zip(players, measured):
        rigs.assert_reported_worst_is_honest(figures[player.name], moved, slack=3e-3)
    assert abs(measured[3] - measured[0]) > 1.0  # D's own figure, not A's
    assert {"rebake": "Re-baked 4 targets", "convert": "Converted 4 targets",
            "fix flips": "on A, B, C and 1 more"}[edit] in report.summary()


def test_simplify_holds_each_player_of_a_shared_action_within_the_tolerance_as_it_plays():
    """A keyed on every frame, B playing its action as its own, D playing it twice as fast from frame 5
    (an NLA strip): the keys Simplify keeps hold every player within the tolerance, each as Blender plays
    it (D samples the action between A's frames), and each says its own figure."""
    players = [rigs.new_empty(name) for name in "ABD"]
    a, b, d = players
    frames = np.arange(1.0, 61.0)
    rigs.key_rotation(a, "XYZ", frames, np.stack([0.9 * np.sin(frames / 7), 0.6 * np.sin(frames / 11 + 1),
                                                 1.2 * np.cos(frames / 5)], axis=-1))
    rigs.share_action(a, b)
    _plays_twice_as_fast_from_frame_5(d, a)
    b.rotation_mode = d.rotation_mode = "XYZ"
    check = rigs.check_frames(list(frames), 1, 70, seed=11, random_count=400)
    before = rigs.evaluated_rotations(players, check)

    tolerance = 0.3
    report = simplify.simplify_targets([animio.RotationTarget(a)], simplify.SimplifyOptions(tolerance))

    measured = _worst_per_rna(before, rigs.evaluated_rotations(players, check))
    figures = {r.label: r.worst_deviation_deg for r in report.done}
    assert sorted(figures) == ["A", "B", "D"] and report.done[0].keys_after < len(frames)
    for player, moved in zip(players, measured):
        assert figures[player.name] <= tolerance, player.name
        rigs.assert_reported_worst_is_honest(figures[player.name], moved, slack=3e-3)


def _run_module(*args, cwd):
    """`python -m rotation_doctor ARGS` in a fresh interpreter of this venv."""
    return subprocess.run([sys.executable, "-m", "rotation_doctor", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_the_command_line_gives_each_sharer_its_row_and_a_rebake_its_moved_figure(tmp_path):
    players = _four_players_of_one_action("QUATERNION")
    bpy.context.scene.frame_end = 60
    check = rigs.check_frames([1, 5, 12, 15, 19.5, 30, 40], 1, 60, seed=4, random_count=300)
    before = rigs.evaluated_rotations(players, check)
    source, out, report_path = tmp_path / "shared.blend", tmp_path / "out.blend", tmp_path / "rebake.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(source))

    done = _run_module("rebake", source, "--interpolation", "SLERP", "--objects", "A", "-o", out,
                       "--json", report_path, cwd=tmp_path)

    assert done.returncode == 0, done.stderr
    report = json.loads(report_path.read_text())
    rows = report["files"][0]["targets"]
    action = players[0].animation_data.action.name
    assert [(r["object"], r["action"], r["status"], r["shares_with"]) for r in rows] == [
        ("A", action, "rebaked", None), ("B", action, "rebaked", "A"), ("C", action, "rebaked", "A"),
        ("D", action, "rebaked", "A")]
    bpy.ops.wm.open_mainfile(filepath=str(out))
    after = rigs.evaluated_rotations([bpy.data.objects[name] for name in "ABCD"], check)
    for row, moved in zip(rows, _worst_per_rna(before, after)):
        rigs.assert_reported_worst_is_honest(row["moved_deg"], moved, slack=3e-3)
        assert row["worst_deviation_deg"] < 0.05  # the path's figure stays what it was
    assert report["summary"]["worst_moved_deg"] == max(r["moved_deg"] for r in rows)
    table = done.stdout.splitlines()
    assert table[1].split() == ["target", "mode", "status", "keys", "before", "keys", "moved", "deg", "at", "frame",
                                "path", "deg", "note"]
    for name in "BCD":
        row = next(line for line in table if line.split()[0] == name)
        assert row.endswith("plays the same curves as A")


def _with_empty_rotation_curves(mode, indices, keyed_location=True):
    """An object in `mode` whose action has rotation curves of `mode` at `indices` with no keys (as a
    script leaves them with ``fcurves.new`` and no keys), and a location key."""
    obj = rigs.new_empty("Empty Curves")
    obj.rotation_mode = mode
    if keyed_location:
        obj.keyframe_insert("location", frame=1)
    container = animio.action_compat.channel_container(obj)
    for index in indices:
        container.fcurves.new(animio.rotation_property(mode), index=index)
    return obj


EMPTY_CURVES_OF_EVERY_OPERATION = {
    "analyze": lambda targets: analysis.analyze_targets(targets),
    "convert": lambda targets: conversion.convert_targets(targets, conversion.ConversionOptions("QUATERNION")),
    "fix flips": lambda targets: fixes.fix_quaternion_flips(targets),
    "euler filter": lambda targets: fixes.euler_filter(targets),
    "rebake": lambda targets: rebake.rebake_targets(targets, rebake.RebakeOptions()),
    "simplify": lambda targets: simplify.simplify_targets(targets),
    "clean up": lambda targets: cleanup.clean_up(targets).step("simplify"),
}


@pytest.mark.parametrize("operation", EMPTY_CURVES_OF_EVERY_OPERATION)
@pytest.mark.parametrize("mode, indices, message", [
    ("XYZ", [0, 1, 2], "its rotation curves rotation_euler[0], rotation_euler[1], rotation_euler[2] have no keys: "
                       "delete the empty curves (Graph Editor: select, X), or key them"),
    ("QUATERNION", [0], "its rotation curve rotation_quaternion[0] has no keys: delete the empty curve "
                        "(Graph Editor: select, X), or key it"),
])
def test_rotation_curves_with_no_keys_are_said_to_have_none_never_a_mode_mismatch(operation, mode, indices, message):
    obj = _with_empty_rotation_curves(mode, indices)
    target = animio.RotationTarget(obj)
    assert [t.label for t in animio.targets_with_rotation_animation([obj])] == ["Empty Curves"]

    report = EMPTY_CURVES_OF_EVERY_OPERATION[operation]([target])

    if (operation, mode) in (("fix flips", "XYZ"), ("euler filter", "QUATERNION")):
        # a fix leaves out a target it is not for (fixes.APPLIES_TO): not applicable, not a skip
        assert report.results == [] and report.summary().startswith("Not applicable")
        return
    assert [(r.status, str(r.reason)) for r in report.results] == [(Status.SKIPPED, message)]
    assert report.results[0].reason.code is Code.NOT_KEYED
    assert report.summary() == f"{report.nothing_done} (Empty Curves: {message})"
    assert targets.target_problem(target) == message[0].upper() + message[1:]  # the panels' note
    assert len(animio.action_compat.channel_container(obj).fcurves) == len(indices) + 3  # nothing changed


def test_an_empty_rotation_curve_of_another_mode_beside_keyed_ones_changes_nothing_of_what_plays():
    obj = _with_empty_rotation_curves("XYZ", [0])  # a stale Euler curve; the keys are quaternions
    rigs.key_rotation(obj, "QUATERNION", [1, 20, 40], rigs.random_smooth_values("QUATERNION", 3,
                                                                              np.random.default_rng(8)))
    check = rigs.check_frames([1, 20, 40], 1, 40)
    before = rigs.evaluated_rotations([obj], check)

    report = conversion.convert_targets([animio.RotationTarget(obj)], conversion.ConversionOptions("ZXY"))

    measured = _worst_per_rna(before, rigs.evaluated_rotations([obj], check))[0]
    assert report.converted and measured <= 0.1 + 1e-3
    rigs.assert_reported_worst_is_honest(report.converted[0].worst_deviation_deg, measured)


SCOPED_OPERATORS = {"analyze": "analyse", "convert_rotation_mode": "convert", "fix_quaternion_flips": "fix",
                    "euler_filter": "filter", "rebake": "re-bake", "simplify": "simplify", "clean_up": "clean up"}


@pytest.fixture
def registered(_scene):
    import rotation_doctor

    rotation_doctor.register()
    yield _scene
    rotation_doctor.unregister()


@pytest.mark.parametrize("name", SCOPED_OPERATORS)
def test_nothing_to_work_on_suggests_scope_all_only_where_the_scope_is_not_all(registered, name):
    still = rigs.new_empty("Still")  # selected, but nothing in the scene has rotation animation
    still.select_set(True)
    bpy.context.view_layer.objects.active = still
    operator, verb = getattr(bpy.ops.rotation_doctor, name), SCOPED_OPERATORS[name]

    with pytest.raises(RuntimeError) as with_all:
        operator(scope="ALL")
    still.select_set(False)
    with pytest.raises(RuntimeError) as with_selected:
        operator(scope="SELECTED")

    assert str(with_all.value).strip().endswith(
        f"Nothing to {verb}: no object or bone of the scene has rotation animation")
    assert "Scope" not in str(with_all.value)
    assert str(with_selected.value).strip().endswith(f"No selected objects to {verb}: select some, or set Scope to All")


def test_bake_visual_with_scope_all_and_nothing_constrained_says_so(registered):
    with pytest.raises(RuntimeError) as raised:
        bpy.ops.rotation_doctor.bake_visual(scope="ALL")
    assert str(raised.value).strip().endswith("Nothing to bake: no object or bone has constraints")
