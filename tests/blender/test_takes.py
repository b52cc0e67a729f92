"""Every take of a target: its active action, its NLA strips' actions, and the unused actions made for it.

An FBX file with several takes imports as one action per take: one assigned, none in NLA tracks, the
others unused. ``animio.action_compat.takes_of`` lists them all; ``analyze --all-actions`` sees them.
Runs on bpy 4.2 (actions hold F-curves) and 4.4+ (slotted actions).
"""

import json

import addon_utils
import bpy
import numpy as np
import pytest

from rotation_doctor import animio, rotmath
from rotation_doctor.animio import action_compat
from rotation_doctor.animio.action_compat import TAKE_ACTIVE, TAKE_NLA, TAKE_UNUSED
from test_batch import run_module

ROTATION = ["rotation_euler", "rotation_quaternion", "rotation_axis_angle"]
TAKES = {"Walk": 30.0, "Run": 60.0, "Jump": 90.0}  # each take turns Z from 0 to this many degrees


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    addon_utils.enable("io_scene_fbx", default_set=False)
    yield empty_scene


def new_empty(name):
    obj = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def keyed_action(obj, name, z_deg, path="rotation_euler"):
    """A new action `name` assigned to `obj`, turning Z from 0 to `z_deg` over frames 1 to 11."""
    obj.animation_data_create()
    action = bpy.data.actions.new(name)
    obj.animation_data.action = action
    for frame, z in ((1, 0.0), (11, np.radians(z_deg))):
        if path == "rotation_euler":
            obj.rotation_euler = (0.0, 0.0, z)
        else:
            obj.location = (0.0, 0.0, z)
        obj.keyframe_insert(path, frame=frame)
    return action


def unassigned(obj, action):
    """Take the action off the object: nothing uses it any more but its fake user (as importers leave takes)."""
    action.use_fake_user = True
    obj.animation_data.action = None
    return action


def last_z_deg(obj, take):
    """The Z angle of the take's last key, read through the I/O layer with the take assigned for a while."""
    with action_compat.action_assigned(obj, take.action, take.slot):
        keys = animio.read_rotation_keys(animio.RotationTarget(obj), "XYZ")
    return float(np.degrees(keys.channels[2].co[-1, 1]))


def export_three_takes(path):
    """An object with three actions, written by Blender's FBX exporter as three takes."""
    dancer = new_empty("Dancer")
    dancer.rotation_mode = "XYZ"
    for name, z_deg in TAKES.items():
        unassigned(dancer, keyed_action(dancer, name, z_deg))
    dancer.animation_data.action = bpy.data.actions["Walk"]
    assert bpy.ops.export_scene.fbx(filepath=str(path), object_types={"EMPTY"}, bake_anim=True,
                                    bake_anim_use_all_actions=True, bake_anim_use_nla_strips=False) == {"FINISHED"}


def test_an_fbx_file_with_three_takes_imports_as_three_actions_and_all_are_takes_of_its_object(tmp_path):
    path = tmp_path / "three_takes.fbx"
    export_three_takes(path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_scene_fbx", default_set=False)
    assert bpy.ops.import_scene.fbx(filepath=str(path)) == {"FINISHED"}
    made = list(bpy.data.actions)
    dancer = bpy.data.objects["Dancer"]

    takes = action_compat.takes_of(dancer, ROTATION)

    assert len(made) == 3  # one action per take
    assert sorted(take.action.name for take in takes) == sorted(action.name for action in made)
    assert [take.kind for take in takes] == [TAKE_ACTIVE, TAKE_UNUSED, TAKE_UNUSED]
    assert takes[0].action == dancer.animation_data.action
    assert [a.name for a in sorted(made, key=lambda a: a.name) if a != takes[0].action] == \
        [take.action.name for take in takes[1:]]  # the unused ones by name
    assert all(take.action.users == take.action.use_fake_user for take in takes[1:])  # really unused
    # Each take holds its own motion: its last key turns Z by the take's angle.
    by_take = {name: z_deg for name, z_deg in TAKES.items()}
    for take in takes:
        name = next(n for n in TAKES if n in take.action.name)
        assert last_z_deg(dancer, take) == pytest.approx(by_take[name], abs=1e-3)
    assert dancer.animation_data.action == takes[0].action  # put back after each read
    assert [a.users - a.use_fake_user for a in made].count(0) == 2
    assert action_compat.takes_of(dancer, ROTATION) == takes  # a stable order


def test_the_takes_of_an_armature_from_fbx_are_found_by_its_bones_paths(tmp_path):
    armature = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", armature)
    bpy.context.scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for name, z in (("Hip", 0.0), ("Arm", 1.0)):
        bone = armature.edit_bones.new(name)
        bone.head, bone.tail = (0.0, 0.0, z), (0.0, 0.0, z + 1.0)
    bpy.ops.object.mode_set(mode="OBJECT")
    arm = rig.pose.bones["Arm"]
    arm.rotation_mode = "XYZ"
    rig.animation_data_create()
    for name, z_deg in TAKES.items():
        rig.animation_data.action = bpy.data.actions.new(name)
        for frame, z in ((1, 0.0), (11, np.radians(z_deg))):
            arm.rotation_euler = (0.0, 0.0, z)
            arm.keyframe_insert("rotation_euler", frame=frame)
        unassigned(rig, rig.animation_data.action)
    rig.animation_data.action = bpy.data.actions["Walk"]
    path = tmp_path / "rig.fbx"
    assert bpy.ops.export_scene.fbx(filepath=str(path), object_types={"ARMATURE"}, add_leaf_bones=False,
                                    bake_anim=True, bake_anim_use_all_actions=True,
                                    bake_anim_use_nla_strips=False) == {"FINISHED"}
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_scene_fbx", default_set=False)
    bpy.ops.import_scene.fbx(filepath=str(path))
    rig = bpy.data.objects["Rig"]
    paths = [target.data_path(prop) for target in animio.object_and_bone_targets(rig)
             for prop in animio.ROTATION_PROPERTIES]

    takes = action_compat.takes_of(rig, paths)

    assert len(takes) == len(bpy.data.actions) == 3
    assert [take.kind for take in takes] == [TAKE_ACTIVE, TAKE_UNUSED, TAKE_UNUSED]
    for take in takes:  # each take turns the arm by its own angle
        z_deg = next(z_deg for name, z_deg in TAKES.items() if name in take.action.name)
        with action_compat.action_assigned(rig, take.action, take.slot):
            assert "Arm" in [t.bone_name for t in animio.targets_with_rotation_animation([rig])]
            arm = animio.RotationTarget(rig, "Arm")
            turn = rotmath.to_quaternion(animio.evaluate_rotation(arm, [1.0, 11.0]), arm.rotation_mode)
        assert rotmath.angle_between(turn[0], turn[1]) == pytest.approx(z_deg, abs=0.01)  # degrees
    assert action_compat.takes_of(rig, ['pose.bones["Nobody"].rotation_quaternion']) == []


def test_unused_actions_are_takes_only_of_the_id_they_are_for():
    target, other = new_empty("Target"), new_empty("Other")
    spare = unassigned(target, keyed_action(target, "TargetAction", 45.0))  # Blender's name for Target's action
    only_location = unassigned(target, keyed_action(target, "TargetAction.001", 1.0, path="location"))
    for_other = unassigned(other, keyed_action(other, "Other|Take 2", 20.0))  # the FBX importer's name
    playing = keyed_action(other, "OtherPlays", 10.0)  # used by Other: nobody else's take
    strip_action = keyed_action(target, "InStrip", 15.0)
    target.animation_data.action = None
    track = target.animation_data.nla_tracks.new()
    strip = track.strips.new("InStrip", 1, strip_action)
    active = keyed_action(target, "Active", 5.0)

    takes = action_compat.takes_of(target, ROTATION)

    assert [(take.action.name, take.kind) for take in takes] == [
        ("Active", TAKE_ACTIVE), ("InStrip", TAKE_NLA), ("TargetAction", TAKE_UNUSED)]
    assert [take.slot for take in takes[:2]] == [getattr(target.animation_data, "action_slot", None),
                                                 getattr(strip, "action_slot", None)]
    assert last_z_deg(target, takes[2]) == pytest.approx(45.0, abs=1e-3)
    assert target.animation_data.action == active and spare.users == 1  # only its fake user again
    assert [(take.action, take.kind) for take in action_compat.takes_of(other, ROTATION)] == [
        (playing, TAKE_ACTIVE), (for_other, TAKE_UNUSED)]
    assert only_location not in [take.action for take in takes]  # no curve on the paths asked for
    assert [take.action for take in action_compat.takes_of(target, ["location"])] == [only_location]
    assert action_compat.takes_of(new_empty("Bystander"), ROTATION) == []  # every unused take names another


def test_an_unused_action_named_for_nobody_is_told_apart_by_its_slot_and_before_4_4_cannot_be():
    target, other = new_empty("Target"), new_empty("Other")
    for_other = unassigned(other, keyed_action(other, "Anonymous", 20.0))
    spare = unassigned(target, keyed_action(target, "AlsoAnonymous", 30.0))
    takes_of_target = [t.action for t in action_compat.takes_of(target, ROTATION)]
    takes_of_other = [t.action for t in action_compat.takes_of(other, ROTATION)]
    if action_compat.uses_slotted_actions(spare):
        assert takes_of_target == [spare] and takes_of_other == [for_other]
        assert action_compat.takes_of(target, ROTATION)[0].slot.identifier == "OBTarget"  # the slot naming it
    else:  # only the curve paths and id_root say whose it is: both are takes of both
        assert takes_of_target == takes_of_other == [spare, for_other]


def test_an_unused_action_with_a_slot_for_each_of_two_objects_is_a_take_of_each_with_its_own_slot():
    target, other = new_empty("Target"), new_empty("Other")
    shared = keyed_action(target, "Shared", 40.0)
    if not action_compat.uses_slotted_actions(shared):
        pytest.skip("before 4.4 an action has no slots")
    other.animation_data_create()
    other.animation_data.action = shared
    action_compat.ensure_channel_container(other)  # a slot of its own
    for frame, z_deg in ((1, 0.0), (11, 70.0)):
        other.rotation_euler = (0.0, 0.0, np.radians(z_deg))
        other.keyframe_insert("rotation_euler", frame=frame)
    unassigned(other, shared)
    target.animation_data.action = None
    assert shared.users == 1

    take_of_target, = action_compat.takes_of(target, ROTATION)
    take_of_other, = action_compat.takes_of(other, ROTATION)

    assert (take_of_target.slot.identifier, take_of_other.slot.identifier) == ("OBTarget", "OBOther")
    assert last_z_deg(target, take_of_target) == pytest.approx(40.0, abs=1e-3)
    assert last_z_deg(other, take_of_other) == pytest.approx(70.0, abs=1e-3)
    # Without a slot, action_assigned takes the one naming the ID.
    assert last_z_deg(other, take_of_other._replace(slot=None)) == pytest.approx(70.0, abs=1e-3)
    assert target.animation_data.action is None and shared.users == 1


def test_analyze_all_actions_sees_every_take_of_an_fbx_file(tmp_path):
    path = tmp_path / "three_takes.fbx"
    export_three_takes(path)
    only_active, every_take = tmp_path / "active.json", tmp_path / "all.json"
    done = run_module("analyze", path, "--json", only_active, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    done = run_module("analyze", path, "--all-actions", "--json", every_take, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    active = json.loads(only_active.read_text())["files"][0]["targets"]
    every = json.loads(every_take.read_text())["files"][0]["targets"]
    assert len({t["action"] for t in active}) == 1
    assert len({t["action"] for t in every}) == 3
    assert {t["object"] for t in every} == {"Dancer"}


@pytest.mark.parametrize("command", [("rebake", "--interpolation", "SLERP", "--adaptive"), ("fix",),
                                     ("convert", "--to", "QUATERNION"), ("smooth", "--cutoff", "4")])
def test_every_subcommand_takes_every_take_with_all_actions(tmp_path, command):
    # One meaning everywhere: the active action, its NLA strips' actions and the unused takes made for it.
    # Convert does them all by default (the new mode would stop the others); fix, rebake and smooth when asked.
    path = tmp_path / "three_takes.fbx"
    export_three_takes(path)
    report = tmp_path / "report.json"
    flags = () if command[0] == "convert" else ("--all-actions",)
    done = run_module(*command[:1], path, *command[1:], *flags, "-o", tmp_path / "out.blend", "--json", report,
                      "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    targets = json.loads(report.read_text())["files"][0]["targets"]
    assert {t["object"] for t in targets} == {"Dancer"}
    taken = sorted(t["action"] for t in targets)
    assert len(taken) == len(set(taken)) == len(TAKES)  # each take once
    assert [action.rsplit("|", 1)[-1] for action in taken] == sorted(TAKES)
    assert all(t["status"] in ("rebaked", "unchanged", "converted", "smoothed") for t in targets)
    table = next(line for line in done.stdout.splitlines() if line.strip().startswith("target"))
    assert "action" in table.split()  # one row per take: the table names them
