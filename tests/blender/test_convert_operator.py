"""The conversion operator: scope, undo-friendly refusals, its report; and real mocap converted both ways."""

import os
from pathlib import Path

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor import animio, rotmath
from rotation_doctor.curvemath import keyplan
from rotation_doctor.settings.last_reports import LAST_REPORTS

# ../shared beside the repository (CI lays it there); SHARED overrides.
SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")) / "data"


@pytest.fixture
def registered(empty_scene):
    rotation_doctor.register()
    yield empty_scene
    rotation_doctor.unregister()


def _posed_rig():
    rig = rigs.new_armature(["Arm", "Hand", "Head"])
    rng = np.random.default_rng(5)
    for name in ("Arm", "Hand", "Head"):
        rigs.key_rotation(rig.pose.bones[name], "QUATERNION", [1, 11, 21],
                          rigs.random_smooth_values("QUATERNION", 3, rng))
    bpy.ops.object.mode_set(mode="POSE")
    return rig


def _select_bones(rig, names):
    for pose_bone in rig.pose.bones:
        selected = pose_bone.name in names
        if hasattr(pose_bone, "select"):  # 5.0+: selection lives on the pose bone
            pose_bone.select = selected
        else:
            pose_bone.bone.select = selected


def test_pose_mode_converts_only_the_selected_bones(registered):
    rig = _posed_rig()
    _select_bones(rig, {"Arm", "Head"})
    samples = np.arange(1, 21.5, 0.5)
    before = rigs.evaluated_rotations(list(rig.pose.bones), samples)
    assert bpy.ops.rotation_doctor.convert_rotation_mode(target_mode="YZX") == {"FINISHED"}
    assert [b.rotation_mode for b in rig.pose.bones] == ["YZX", "QUATERNION", "YZX"]
    after = rigs.evaluated_rotations(list(rig.pose.bones), samples)
    assert rotmath.angle_between(before, after).max() <= 0.1 + 1e-3
    report = LAST_REPORTS["convert"]
    assert sorted(r.label for r in report.converted) == ["Rig / Arm", "Rig / Head"]
    assert "Converted 2 targets to YZX (adaptive)" in report.summary()


def test_scope_all_finds_every_animated_bone_and_object(registered):
    rig = _posed_rig()
    _select_bones(rig, set())
    empty = rigs.new_empty("Prop")
    rigs.key_rotation(empty, "XYZ", [1, 5], [(0, 0, 0), (0, 1, 0)])
    assert bpy.ops.rotation_doctor.convert_rotation_mode(target_mode="QUATERNION", scope="ALL",
                                                         method="BAKE", step=2) == {"FINISHED"}
    report = LAST_REPORTS["convert"]
    assert [r.label for r in report.converted] == ["Prop"]
    assert sorted(r.reason for r in report.skipped) == ["already QUATERNION"] * 3
    assert empty.rotation_mode == "QUATERNION"


def test_nothing_selected_is_an_error_that_says_what_to_do(registered):
    _posed_rig()
    _select_bones(bpy.context.object, set())
    with pytest.raises(RuntimeError, match="No selected bones to convert: select some, or set Scope to All"):
        bpy.ops.rotation_doctor.convert_rotation_mode(target_mode="XYZ")


def test_edit_mode_greys_the_operator_out_with_a_reason(registered):
    rig = _posed_rig()
    bpy.ops.object.mode_set(mode="EDIT")
    assert not bpy.ops.rotation_doctor.convert_rotation_mode.poll()
    with pytest.raises(RuntimeError, match="Switch to Object Mode or Pose Mode first"):
        bpy.ops.rotation_doctor.convert_rotation_mode(target_mode="XYZ")
    bpy.ops.object.mode_set(mode="OBJECT")
    assert rig.pose.bones["Arm"].rotation_mode == "QUATERNION"


@pytest.mark.skipif(not (SHARED_DATA / "01_01.bvh").exists() and os.environ.get("CI") != "true",
                    reason="../shared/data/01_01.bvh is not here")
def test_cmu_mocap_from_zyx_to_quaternion_and_back_keeps_every_pose_and_stays_continuous(empty_scene):
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(SHARED_DATA / "01_01.bvh"), rotate_mode="NATIVE")
    rig = bpy.context.object
    targets = list(animio.targets_with_rotation_animation([rig]))
    assert len(targets) == 31 and {t.rotation_mode for t in targets} == {"ZYX"}
    frames = animio.rotation_keyed_frames(targets[0])
    check_frames = frames[::7]
    before = rigs.evaluated_rotations([t.rna for t in targets], check_frames)

    from rotation_doctor.operations import conversion
    to_quaternion = conversion.convert_targets(targets, conversion.ConversionOptions("QUATERNION", "KEYS"))
    assert len(to_quaternion.converted) == 31
    after = rigs.evaluated_rotations([t.rna for t in targets], check_frames)
    assert rotmath.angle_between(before, after).max() < 1e-3
    for target in targets:
        q = animio.evaluate_rotation(target, frames)
        assert np.all((q[1:] * q[:-1]).sum(axis=1) > 0), f"{target.label} has a sign flip"

    back = conversion.convert_targets(targets, conversion.ConversionOptions("ZYX", "KEYS"))
    assert len(back.converted) == 31
    assert rotmath.angle_between(before, rigs.evaluated_rotations([t.rna for t in targets], check_frames)).max() < 1e-3
    for target in targets:
        euler = animio.evaluate_rotation(target, frames)
        assert np.abs(np.diff(euler, axis=0)).max() < np.pi, f"{target.label} wraps"
    assert max(r.keys_after for r in back.converted) == len(frames)  # a key on every frame, as before


def test_a_linked_action_is_reported_and_left_unchanged(registered, tmp_path):
    source = rigs.new_empty("Source")
    rigs.key_rotation(source, "XYZ", [1, 10], [(0, 0, 0), (1, 1, 1)])
    library = tmp_path / "library.blend"
    bpy.data.libraries.write(str(library), {source.animation_data.action}, fake_user=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(str(library), link=True) as (data_from, data_to):
        data_to.actions = list(data_from.actions)
    user = rigs.new_empty("User")
    user.animation_data_create()
    user.animation_data.action = data_to.actions[0]
    if hasattr(user.animation_data, "action_slot"):
        user.animation_data.action_slot = data_to.actions[0].slots[0]
    user.rotation_mode = "XYZ"
    user.select_set(True)
    bpy.context.view_layer.objects.active = user
    samples = np.arange(1, 10.5, 0.5)
    before = rigs.evaluated_rotations([user], samples)

    assert bpy.ops.rotation_doctor.convert_rotation_mode(target_mode="QUATERNION") == {"CANCELLED"}
    report = LAST_REPORTS["convert"]
    assert not report.converted and "linked" in report.skipped[0].reason
    assert "Nothing converted (User:" in report.summary()
    assert user.rotation_mode == "XYZ"
    np.testing.assert_allclose(rigs.evaluated_rotations([user], samples), before)


def test_actions_in_nla_strips_are_converted_too_so_they_keep_playing(registered):
    from rotation_doctor.operations import conversion
    dancer = rigs.new_empty("Dancer")
    rigs.key_rotation(dancer, "XYZ", [1, 21], [(0, 0, 0), (0.3, 0.2, 2.5)])
    walk = dancer.animation_data.action
    walk.name = "Walk"
    track = dancer.animation_data.nla_tracks.new()
    track.strips.new("Walk", 1, walk)
    dancer.animation_data.action = None
    rigs.key_rotation(dancer, "XYZ", [1, 21], [(0, 0, 0), (1.0, 0, 0)])  # a new active action on top
    target = animio.RotationTarget(dancer)
    frames = np.arange(1, 21.5, 0.5)
    slot = getattr(track.strips[0], "action_slot", None)

    def played(action_mode):
        with animio.action_compat.action_assigned(dancer, walk, slot):
            walk_q = rotmath.to_quaternion(animio.evaluate_rotation(target, frames, action_mode), action_mode)
        return walk_q, rotmath.to_quaternion(animio.evaluate_rotation(target, frames, action_mode), action_mode)

    walk_before, active_before = played("XYZ")
    report = conversion.convert_targets([target], conversion.ConversionOptions("QUATERNION"))
    assert sorted((r.action or "active") for r in report.converted) == ["Walk", "active"]
    assert dancer.rotation_mode == "QUATERNION"
    walk_after, active_after = played("QUATERNION")
    assert rotmath.angle_between(walk_before, walk_after).max() <= 0.1 + 1e-3
    assert rotmath.angle_between(active_before, active_after).max() <= 0.1 + 1e-3
    with animio.action_compat.action_assigned(dancer, walk, slot):
        assert {path for path, _ in rigs.fcurve_paths(dancer)} == {"rotation_quaternion"}
