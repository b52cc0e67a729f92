"""Every target is accounted for, and nothing is changed that was not measured (issue 21, round three).

Scenes that Blender allows and that the operations used to get wrong without a word: a keyed
``rotation_mode`` (the played motion switches between two modes' curves), objects animated only by
NLA strips, the takes an FBX import leaves for objects deleted since, and files with several takes
for Simplify and Clean Up. Each test judges the result by what Blender plays (``scene.frame_set``
with sub-frames) before and after, and checks refused targets' curves bit for bit.
"""

import json

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio
from rotation_doctor.animio import action_compat
from rotation_doctor.operations import (analysis, cleanup, conversion, fixes, rebake, simplify, visualbake)
from rotation_doctor.operations.report import Code, Status
from test_batch import run_module

SCENE = (1, 40)
SHARED_DATA = __import__("pathlib").Path(__file__).resolve().parents[3] / "shared" / "data"


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = SCENE
    yield empty_scene


_played = rigs.evaluated_rotations
_worst = rigs.worst_angle_per_rna


def _every_curve(obj=None):
    """Every curve of every action (data path, index, and its keys with their handles and types)."""
    found = {}
    for action in bpy.data.actions:
        slots = list(getattr(action, "slots", [None]))
        for slot in slots:
            container = action_compat.action_container(action, slot)
            for fc in (container.fcurves if container is not None else ()):
                keys = animio.read_fcurve_keys(fc)
                found[(action.name, getattr(slot, "identifier", None), fc.data_path, fc.array_index)] = (
                    keys.co.tobytes(), keys.handle_left.tobytes(), keys.handle_right.tobytes(),
                    keys.interpolation.tobytes())
    return found


# --- case 5: a keyed rotation_mode ---------------------------------------------------------------------

def _mode_switching(rna, owner):
    """`rna` keyed in XYZ and in QUATERNION (two different motions) and its rotation_mode keyed: XYZ at
    frame 1, QUATERNION from frame 20 on (a CONSTANT step, as Blender keys enums)."""
    rng = np.random.default_rng(5)
    rigs.key_rotation(rna, "QUATERNION", [1, 20, 40], rigs.random_smooth_values("QUATERNION", 3, rng))
    rigs.key_rotation(rna, "XYZ", [1, 20, 40], rigs.random_smooth_values("XYZ", 3, rng, step_deg=60))
    rna.rotation_mode = "XYZ"
    rna.keyframe_insert("rotation_mode", frame=1)
    rna.rotation_mode = "QUATERNION"
    rna.keyframe_insert("rotation_mode", frame=20)
    bpy.context.scene.frame_set(1)
    assert rna.rotation_mode == "XYZ"
    return owner


def _played_from_one_state(rna, frames):
    """What Blender plays at `frames`, one after the other, from one starting state. With a keyed mode
    what a frame plays depends on the frames played before it (setting rotation_mode converts the values
    the curves have just written): frame 10 played two poses over 80 degrees apart, before and after
    frame 30. So playback is compared from the same start only."""
    rna.rotation_mode = "XYZ"
    rna.rotation_euler, rna.rotation_quaternion = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    return _played([rna], frames)


def _edits(target):
    """Every operation there is, each as (name, run on [target])."""
    return [
        ("analyze", lambda t: analysis.analyze_targets(t)),
        ("convert", lambda t: conversion.convert_targets(t, conversion.ConversionOptions("ZXY"))),
        ("convert keys", lambda t: conversion.convert_targets(t, conversion.ConversionOptions("ZXY", "KEYS"))),
        ("flips", fixes.fix_quaternion_flips),
        ("euler", fixes.euler_filter),
        ("rebake", lambda t: rebake.rebake_targets(t, rebake.RebakeOptions("SLERP"))),
        ("simplify", lambda t: simplify.simplify_targets(t, simplify.SimplifyOptions())),
        ("bake visual", lambda t: visualbake.bake_visual(t, visualbake.BakeOptions())),
        ("cleanup", lambda t: cleanup.clean_up(t)),
    ]


@pytest.mark.parametrize("bone", [False, True], ids=["object", "bone"])
def test_a_target_whose_rotation_mode_is_keyed_is_refused_by_every_operation_and_left_as_it_was(bone):
    if bone:
        rig = rigs.new_armature(["Arm"])
        owner, rna, target = rig, rig.pose.bones["Arm"], animio.RotationTarget(rig, "Arm")
    else:
        owner = rna = rigs.new_empty("Switcher")
        target = animio.RotationTarget(owner)
    _mode_switching(rna, owner)
    check = rigs.check_frames([1, 20, 40], *SCENE, seed=5)
    before, curves = _played_from_one_state(rna, check), _every_curve(owner)
    swing = _worst(before, np.roll(before, 1, axis=0))[0]
    assert swing > 20.0  # the motion plays, and switches mode at frame 20

    for name, run in _edits(target):
        report = run([target])
        results = [r for r in report.results if r.label == target.label]
        assert results and all(r.status is Status.SKIPPED for r in results), name
        reason = results[0].reason
        assert reason.code is Code.MODE_ANIMATED, (name, reason)
        assert "rotation mode is animated" in reason and "remove that curve" in reason, name
        assert "\n" not in reason
        assert _every_curve(owner) == curves, name  # bit for bit
        assert _worst(before, _played_from_one_state(rna, check))[0] == 0.0, name


def test_the_command_line_lists_a_keyed_rotation_mode_as_skipped_with_the_reason(tmp_path):
    _mode_switching(rigs.new_empty("Switcher"), None)
    path = tmp_path / "switch.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    for command in (("analyze",), ("convert", "--to", "QUATERNION", "-o", tmp_path / "out.blend"),
                    ("simplify", "-o", tmp_path / "out.blend")):
        report = tmp_path / "report.json"
        done = run_module(command[0], path, *command[1:], "--json", report, "--quiet", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        entry, = json.loads(report.read_text())["files"][0]["targets"]
        assert entry["object"] == "Switcher" and entry["status"] == "skipped", command
        assert "rotation mode is animated" in entry["reason"], command


# --- case 8: takes left by deleted objects ---------------------------------------------------------

def _fbx_of_animated_objects(path, count):
    """`count` objects, each with its own action turning it differently, exported as Blender's FBX
    exporter does with every action (a take per object and action: count * count takes)."""
    for index in range(count):
        obj = rigs.new_empty(f"Prop{index}")
        rigs.key_rotation(obj, "XYZ", [1, 11, 21], [(0.3, 0.0, 0.0), (0.3, 0.4, np.radians(40 + 15 * index)),
                                                    (0.1, 0.2, np.radians(80 + 20 * index))])
    assert bpy.ops.export_scene.fbx(filepath=str(path), object_types={"EMPTY"}, bake_anim=True,
                                    bake_anim_use_all_actions=True, bake_anim_use_nla_strips=False) == {"FINISHED"}


def _played_in_each_take(obj, actions, frames):
    """What `obj` plays with each of `actions` assigned (its take's slot), through Blender."""
    played = {}
    for name in actions:
        take = next(t for t in action_compat.takes_of(obj, animio.rotation_paths(obj)) if t.action.name == name)
        with action_compat.action_assigned(obj, take.action, take.slot):
            played[name] = _played([obj], frames)
    return played


@pytest.mark.parametrize("kept", [2, 1])
def test_converting_after_deleting_objects_of_an_fbx_import_converts_their_own_takes_and_lists_the_orphans(
        tmp_path, kept):
    addon_utils.enable("io_scene_fbx", default_set=False)
    _fbx_of_animated_objects(tmp_path / "props.fbx", 5)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_scene_fbx", default_set=False)
    assert bpy.ops.import_scene.fbx(filepath=str(tmp_path / "props.fbx")) == {"FINISHED"}
    assert len(bpy.data.actions) == 25  # a take per object and action, "Prop0|Prop0|Prop1Action"...
    for obj in sorted(bpy.data.objects, key=lambda o: o.name)[kept:]:
        bpy.data.objects.remove(obj)
    left = sorted(o.name for o in bpy.data.objects)
    own = {name: sorted(a.name for a in bpy.data.actions if a.name.startswith(f"{name}|")) for name in left}
    orphans = sorted(a.name for a in bpy.data.actions if a.name.split("|")[0] not in left)
    path, out, report = tmp_path / "left.blend", tmp_path / "out.blend", tmp_path / "report.json"
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 21
    check = rigs.check_frames([1, 11, 21], 1, 21, seed=8)
    before = {name: _played_in_each_take(bpy.data.objects[name], own[name], check) for name in left}
    curves = _every_curve(None)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))

    done = run_module("convert", path, "--to", "QUATERNION", "-o", out, "--json", report, "--quiet", cwd=tmp_path)

    assert done.returncode == 0, done.stderr
    assert "internal error" not in done.stdout + done.stderr
    entry = json.loads(report.read_text())["files"][0]
    rows = {(t["object"], t["action"]): t for t in entry["targets"]}
    assert sorted(rows) == sorted((name, action) for name in left for action in own[name])
    assert all(row["status"] == "converted" for row in rows.values())
    assert sorted(t["action"] for t in entry["takes_left_alone"]) == orphans
    assert all("not in the file" in t["reason"] for t in entry["takes_left_alone"])
    assert f"{len(orphans)} takes left alone" in done.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    after_curves = _every_curve(None)
    assert {k: v for k, v in after_curves.items() if k[0] in orphans} == \
        {k: v for k, v in curves.items() if k[0] in orphans}  # bit for bit
    for name in left:
        obj = bpy.data.objects[name]
        assert obj.rotation_mode == "QUATERNION"
        after = _played_in_each_take(obj, own[name], check)
        for action in own[name]:
            measured = _worst(before[name][action], after[action])[0]
            reported = rows[(name, action)]["worst_deviation_deg"]
            assert reported >= measured - 2e-3 and measured <= 0.1 + 1e-3, (action, reported, measured)


def test_an_unused_take_that_could_be_either_of_two_objects_is_left_alone_and_listed():
    maker, a, b = rigs.new_empty("Maker"), rigs.new_empty("A"), rigs.new_empty("B")
    rigs.key_rotation(maker, "XYZ", [1, 21], [(0.0, 0.0, 0.0), (0.5, 0.2, 1.5)])
    anonymous = maker.animation_data.action
    anonymous.name, anonymous.use_fake_user = "Anonymous", True
    bpy.data.objects.remove(maker)  # (its slot, on 4.4+, now names nobody: nothing tells whose it is)
    rng = np.random.default_rng(3)
    for obj in (a, b):
        rigs.key_rotation(obj, "XYZ", [1, 11, 21], rigs.random_smooth_values("XYZ", 3, rng))
    assert all(anonymous in [t.action for t in action_compat.takes_of(obj, animio.rotation_paths(obj))]
               for obj in (a, b))
    curves = _every_curve(None)
    targets = [animio.RotationTarget(a), animio.RotationTarget(b)]

    report = conversion.convert_targets(targets, conversion.ConversionOptions("QUATERNION"))

    assert sorted(r.label for r in report.converted) == ["A", "B"] and all(r.action is None for r in report.converted)
    take, = report.takes_left_alone
    assert take.action == "Anonymous" and "A, B" in take.reason
    assert "1 take left alone" in report.summary()
    assert {k: v for k, v in _every_curve(None).items() if k[0] == "Anonymous"} == \
        {k: v for k, v in curves.items() if k[0] == "Anonymous"}


# --- case 12: Simplify and Clean Up on every take --------------------------------------------------

def _import_gltf(path):
    addon_utils.enable("io_scene_gltf2", default_set=False)
    assert bpy.ops.import_scene.gltf(filepath=str(path)) == {"FINISHED"}


def _rig_and_takes():
    rig = next(obj for obj in bpy.data.objects if obj.type == "ARMATURE")
    takes = action_compat.takes_of(rig, animio.rotation_paths(rig))
    return rig, takes


def _played_takes(rig, takes, frames):
    """Per take name, what every pose bone plays with that take assigned, through Blender."""
    bones = list(rig.pose.bones)
    played = {}
    for take in takes:
        with action_compat.action_assigned(rig, take.action, take.slot):
            played[take.action.name] = _played(bones, frames)
    return played


@pytest.mark.parametrize("command", ["simplify", "cleanup"])
def test_simplify_and_cleanup_say_how_many_takes_they_left_alone_and_do_every_take_when_asked(tmp_path, command):
    source = SHARED_DATA / "Fox.glb"
    _import_gltf(source)
    rig, takes = _rig_and_takes()
    assert len(takes) == 3  # Survey, Walk, Run
    bones = {bone.name for bone in rig.pose.bones}
    scene = bpy.context.scene
    end = max(take.action.frame_range[1] for take in takes)
    check = rigs.check_frames([], 1, end, seed=12, random_count=40)
    before = _played_takes(rig, takes, check)
    other_takes = sorted(take.action.name for take in takes[1:])

    report = tmp_path / "active.json"
    done = run_module(command, source, "-o", tmp_path / "active.blend", "--json", report, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 takes left alone (other takes of the targets: turn on All Takes (--all-actions)" in done.stdout
    entry = json.loads(report.read_text())["files"][0]
    assert sorted(t["action"] for t in entry["takes_left_alone"]) == other_takes

    report, out = tmp_path / "all.json", tmp_path / "all.blend"
    done = run_module(command, source, "--all-actions", "-o", out, "--json", report, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    entry = json.loads(report.read_text())["files"][0]
    assert "takes_left_alone" not in entry and "left alone" not in done.stdout
    rows = [t for t in entry["targets"] if t.get("step", "simplify") == "simplify"]
    assert {t["action"] for t in rows} == {take.action.name for take in takes}  # each take its own rows
    simplified = {(t["action"], t["bone"]): t for t in rows if t["status"] == "simplified"}
    assert {action for action, _ in simplified} == {take.action.name for take in takes}

    bpy.ops.wm.open_mainfile(filepath=str(out))
    scene = bpy.context.scene
    rig, takes_after = _rig_and_takes()
    after = _played_takes(rig, takes_after, check)
    names = [bone.name for bone in rig.pose.bones]
    for take in takes_after:
        name = take.action.name
        measured = _worst(before[name], after[name])
        assert measured.max() <= 0.1 + 2e-3, name  # within the tolerance at any time
        for column, bone in enumerate(names):
            row = simplified.get((name, bone))
            if row is None:
                continue
            if command == "simplify":  # (cleanup's fixes may move the motion on their own, each reported)
                assert row["worst_deviation_deg"] >= measured[column] - 2e-3, (name, bone)
    assert bones == set(names)


def test_the_simplify_and_clean_up_operators_take_all_takes_and_say_what_they_left_alone(empty_scene):
    import rotation_doctor
    from rotation_doctor.settings.last_reports import LAST_REPORTS

    _import_gltf(SHARED_DATA / "greenman.glb")
    rig, takes = _rig_and_takes()
    assert len(takes) == 4
    rotation_doctor.register()
    try:
        assert bpy.ops.rotation_doctor.simplify(scope="ALL") == {"FINISHED"}
        assert "3 takes left alone" in LAST_REPORTS["simplify"].summary()
        assert {r.action for r in LAST_REPORTS["simplify"].results} == {None}
        assert bpy.ops.rotation_doctor.clean_up(scope="ALL", all_takes=True) in ({"FINISHED"}, {"CANCELLED"})
        report = LAST_REPORTS["clean_up"]
        assert "left alone" not in report.summary()
        assert {r.action for r in report.step("simplify").results} == {None} | {t.action.name for t in takes[1:]}
    finally:
        rotation_doctor.unregister()


# --- case 7: objects animated only through NLA strips ----------------------------------------------

def _pushed_down(name, how, rng):
    """An object whose action was pushed down into an NLA strip (no active action), then changed `how`."""
    obj = rigs.new_empty(name)
    rigs.key_rotation(obj, "XYZ", [1, 11, 21, 31], rigs.random_smooth_values("XYZ", 4, rng, step_deg=50))
    action = obj.animation_data.action
    action.name = f"{name}Walk"
    track = obj.animation_data.nla_tracks.new()
    strip = track.strips.new(action.name, 1, action)
    obj.animation_data.action = None
    if how == "muted track":
        track.mute = True
    elif how == "muted strip":
        strip.mute = True
    elif how == "solo track":
        other = obj.animation_data.nla_tracks.new()
        rigs.key_rotation(obj, "XYZ", [1, 40], [(0.0, 0.0, 0.0), (1.0, 0.5, 2.0)])
        other_action = obj.animation_data.action
        other.strips.new("Other", 1, other_action)
        obj.animation_data.action = None
        track.is_solo = True
    elif how == "repeated":
        strip.repeat = 1.5
    elif how == "reversed":
        strip.use_reverse = True
    elif how == "animated time":
        strip.use_animated_time = True
        for frame, time in ((1, 1.0), (20, 25.0), (40, 8.0)):
            strip.strip_time = time
            strip.keyframe_insert("strip_time", frame=frame)
    return obj


NLA_CASES = ["replace", "muted track", "muted strip", "solo track", "repeated", "reversed", "animated time"]


@pytest.mark.parametrize("how", NLA_CASES)
def test_an_object_animated_only_by_nla_strips_is_listed_converted_and_measured_through_blender(how):
    obj = _pushed_down("Pushed", how, np.random.default_rng(7))
    check = rigs.check_frames([1, 11, 21, 31], *SCENE, seed=7, random_count=100)
    before = _played([obj], check)
    targets = list(animio.targets_with_rotation_animation(bpy.data.objects, every_take=True))
    assert targets == [animio.RotationTarget(obj)]

    report = conversion.convert_targets(targets, conversion.ConversionOptions("QUATERNION"))

    assert report.converted and not report.skipped, report.summary()
    assert obj.rotation_mode == "QUATERNION"
    measured = _worst(before, _played([obj], check))[0]
    reported = max(r.worst_deviation_deg for r in report.converted)
    # At least what plays, and no more than the tolerance: a strip that does not play (muted, or not
    # solo) has its action's own check, what it would play (the strip's time mapped onto its curves).
    assert measured <= reported + 2e-3 and reported <= 0.1 + 1e-3, (reported, measured)
    strips = [strip for track in obj.animation_data.nla_tracks for strip in track.strips]
    assert all(len(action_compat.action_container(s.action, getattr(s, "action_slot", None)).fcurves.find(
        "rotation_quaternion", index=0).keyframe_points) for s in strips)  # every strip's action converted


@pytest.mark.parametrize("how", ["replace", "muted strip", "repeated", "reversed", "animated time"])
def test_simplify_lists_an_object_animated_only_by_nla_strips_and_simplifies_its_strips_with_all_takes(how):
    obj = _pushed_down("Pushed", how, np.random.default_rng(9))
    check = rigs.check_frames([1, 11, 21, 31], *SCENE, seed=9, random_count=100)
    before, curves = _played([obj], check), _every_curve()
    targets = list(animio.targets_with_rotation_animation(bpy.data.objects, every_take=True))

    active_only = simplify.simplify_targets(targets, simplify.SimplifyOptions())
    result, = active_only.results
    assert result.status is Status.SKIPPED and "keyed only in other takes" in result.reason
    assert "--all-actions" in result.reason and _every_curve() == curves

    every_take = simplify.simplify_targets(targets, simplify.SimplifyOptions(all_takes=True))
    assert [r.action for r in every_take.results] == ["PushedWalk"]
    assert every_take.results[0].status in (Status.DONE, Status.UNCHANGED)
    measured = _worst(before, _played([obj], check))[0]
    assert measured <= 0.1 + 1e-3 and every_take.results[0].worst_deviation_deg >= measured - 2e-3
    assert obj.animation_data.action is None  # the strip's action put back where it was


def test_the_command_line_converts_an_object_animated_only_by_nla_strips(tmp_path):
    _pushed_down("Pushed", "replace", np.random.default_rng(7))
    path, report = tmp_path / "pushed.blend", tmp_path / "report.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    done = run_module("convert", path, "--to", "QUATERNION", "-o", tmp_path / "out.blend", "--json", report,
                      "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Nothing converted" not in done.stdout
    rows = json.loads(report.read_text())["files"][0]["targets"]
    assert [(t["object"], t["action"], t["status"]) for t in rows] == [("Pushed", "PushedWalk", "converted")]
