"""Bake Visual with a tolerance at bone tips (``--tolerance-cm``): no bone's head or tail moves further than the
tolerance, in centimetres in the scene, from where Blender showed it with the constraints acting, at any time;
checked with Blender's own pose evaluation (``frame_set``, then ``PoseBone.head`` / ``tail`` through the
armature's world matrix, before the bake and after it with the baked bones' constraints muted)."""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio
from rotation_doctor.cli import batch
from rotation_doctor.operations import visualbake
from rotation_doctor.operations.report import Status
from test_simplify_tips import (FLOAT_NOISE_CM, FRAMES, assert_the_object_kept_the_angle, jittery_motion,
                                keyed_chain, points_shown, registered)  # noqa: F401 (registered: a fixture)


def constrained_chain(rng, count=4):
    """A keyed chain whose third bone copies the rotation of a keyed empty (what the bake keys)."""
    rig, targets = keyed_chain(rng, count)
    leader = rigs.new_empty("Leader")
    rigs.key_rotation(leader, "QUATERNION", FRAMES, jittery_motion(rng, step_deg=30.0))
    constraint = rig.pose.bones["Bone2"].constraints.new("COPY_ROTATION")
    constraint.target = leader
    return rig, targets


def world_points_cm(rig, frames):
    """(N, B, 2, 3): every bone's head and tail in the scene (world space, cm) as Blender shows them."""
    return points_shown(rig, frames, in_the_scene=True)


def drift_after_bake_cm(rig, frames, before):
    """(N, B): how far each head or tail is from `before`, the baked bones' constraints muted (their keys alone)."""
    for bone in rig.pose.bones:
        for constraint in bone.constraints:
            constraint.mute = True
    return np.linalg.norm(world_points_cm(rig, frames) - before, axis=-1).max(axis=-1)


def test_every_bone_tip_stays_within_the_tolerance_of_what_the_constraints_showed(empty_scene):
    rig, targets = constrained_chain(np.random.default_rng(7))
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=3)
    before = world_points_cm(rig, frames)

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(tolerance_cm=0.1))
    drift = drift_after_bake_cm(rig, frames, before)
    print(f"\n{report.summary()}; Blender shows the tips within {drift.max():.4f} cm at {len(frames)} frames")
    assert all(result.status is Status.DONE for result in report.results)
    assert drift.max() <= 0.1 + FLOAT_NOISE_CM
    rigs.assert_reported_worst_is_honest(report.worst_tip_cm, drift.max(), slack=FLOAT_NOISE_CM)
    by_bone = {result.bone_name: result for result in report.results}
    for bone in range(4):  # each bone's own figure: its head and tail
        assert by_bone[f"Bone{bone}"].worst_tip_cm >= drift[:, bone].max() - FLOAT_NOISE_CM
    assert report.worst.worst_deviation_deg > 0  # both figures: the worst angle too
    summary = report.summary()
    assert "tolerance 0.1 cm at the tips" in summary and "tips moved at most" in summary and "worst" in summary
    assert not report.warnings


def test_an_animated_armature_scale_is_followed_frame_by_frame(empty_scene):
    rig, targets = constrained_chain(np.random.default_rng(8))
    for frame, scale in ((FRAMES[0], 1.0), (FRAMES[-1], 4.0)):  # four times as large at the end
        rig.scale = (scale, scale, scale)
        rig.keyframe_insert("scale", frame=int(frame))
    bpy.context.scene.unit_settings.scale_length = 0.5  # and a Blender unit is half a metre
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=5)
    before = world_points_cm(rig, frames)
    bpy.context.scene.frame_set(int(FRAMES[0]))  # (where the armature is smallest)

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(tolerance_cm=0.1))
    drift = drift_after_bake_cm(rig, frames, before)
    print(f"\n{report.summary()}; Blender shows the tips within {drift.max():.4f} cm")
    assert drift.max() <= 0.1 + FLOAT_NOISE_CM
    rigs.assert_reported_worst_is_honest(report.worst_tip_cm, drift.max(), slack=FLOAT_NOISE_CM)


def test_objects_keep_the_angle_tolerance_and_the_report_says_so(empty_scene):
    rng = np.random.default_rng(2)
    rig, targets = constrained_chain(rng, count=3)
    follower = rigs.new_empty("Follower")
    follower.constraints.new("COPY_ROTATION").target = bpy.data.objects["Leader"]
    targets.append(animio.RotationTarget(follower))

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(tolerance_deg=0.1, tolerance_cm=0.05))
    assert_the_object_kept_the_angle(report, "Follower", 0.1, "Chain / Bone2", 0.05)


@pytest.mark.parametrize("options, words", [
    (dict(tolerance_cm=0.0), "tip tolerance must be a positive number of centimetres"),
    (dict(tolerance_cm=float("nan")), "tip tolerance must be a positive number of centimetres"),
    (dict(tolerance_cm=0.1, step=2), "leave out the step"),
])
def test_a_tip_tolerance_that_cannot_apply_is_refused_before_anything_is_written(empty_scene, options, words):
    rig, targets = constrained_chain(np.random.default_rng(3), count=3)
    with pytest.raises(ValueError, match=words):
        visualbake.bake_visual(targets, visualbake.BakeOptions(**options))
    assert all(len(animio.RotationSource(t).keyed_frames) == len(FRAMES) for t in targets)


def test_the_operator_and_the_command_line_take_a_distance_at_the_tips(tmp_path, registered):
    rig, targets = constrained_chain(np.random.default_rng(5), count=3)
    assert bpy.ops.rotation_doctor.bake_visual(scope="ALL", tolerance_unit="TIP_DISTANCE", tolerance_cm=0.2,
                                               range_mode="SCENE") == {"FINISHED"}
    assert len(animio.RotationSource(targets[2]).keyed_frames) < len(FRAMES)  # Bone2, the constrained one
    assert rig.pose.bones["Bone2"].constraints[0].mute is False  # (it still acts: Clear Constraints is off)

    path, out, report_path = tmp_path / "chain.blend", tmp_path / "out.blend", tmp_path / "report.json"
    bpy.ops.wm.read_factory_settings(use_empty=True)
    constrained_chain(np.random.default_rng(6), count=3)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["bake", str(path), "--tolerance-cm", "0.2", "-o", str(out), "--json", str(report_path),
                       "--quiet"]) == 0
    report = json.loads(report_path.read_text())
    entries = report["files"][0]["targets"]
    assert [e["status"] for e in entries] == ["baked"] and entries[0]["worst_tip_cm"] <= 0.2
    assert report["files"][0]["worst_tip"]["cm"] <= 0.2
    assert report["files"][0]["worst_tip"]["target"].startswith("Chain / Bone")
    assert batch.main(["bake", str(path), "--tolerance-cm", "0.2", "--step", "2", "-o", str(out), "--quiet"]) != 0
