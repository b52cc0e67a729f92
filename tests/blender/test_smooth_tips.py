"""Smooth Rotations with its cap at bone tips (``--cap-cm``): no bone's head or tail moves further than the cap,
in centimetres in the scene, from the original, through its whole chain, at any time; checked with Blender's
own pose evaluation (``frame_set``, then ``PoseBone.head`` / ``tail``, before and after)."""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio
from rotation_doctor.cli import batch
from rotation_doctor.operations import smooth
from rotation_doctor.operations.report import Status
from test_simplify_tips import (FLOAT_NOISE_CM, FRAMES, assert_the_object_kept_the_angle, jittery_motion,
                                new_chain, points_shown, registered)  # noqa: F401 (registered: a fixture)


def jittery_chain(rng, count=4):
    """A chain of `count` 1 m bones keyed every frame with a smooth motion and a jitter of about a degree."""
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = int(FRAMES[0]), int(FRAMES[-1])
    rig = new_chain(count)
    for bone in rig.pose.bones:
        rigs.key_rotation(bone, "QUATERNION", FRAMES, jittery_motion(rng, jitter_deg=1.0))
    return rig, [animio.RotationTarget(rig, bone.name) for bone in rig.pose.bones]


def tip_drift_cm(rig, frames, before):
    return np.linalg.norm(points_shown(rig, frames, in_the_scene=True) - before, axis=-1).max(axis=-1)


def test_the_angle_cap_lets_the_tips_move_further_down_a_chain_where_the_cap_at_the_tips_holds(empty_scene):
    cap_cm = 1.0
    cap_deg = float(np.degrees(cap_cm / 100.0))  # the same 1 cm at one bone's length (1 m)
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=3)
    rig, targets = jittery_chain(np.random.default_rng(7))
    before = points_shown(rig, frames, in_the_scene=True)
    by_angle = smooth.smooth_targets(targets, smooth.SmoothOptions(cap_deg=cap_deg))
    angle_drift = tip_drift_cm(rig, frames, before)
    print(f"\nangle cap {cap_deg:.3f} deg: {by_angle.summary()}; the tips moved up to {angle_drift.max():.3f} cm")
    assert angle_drift.max() > cap_cm  # each bone's own cap adds up down the chain

    bpy.ops.wm.read_factory_settings(use_empty=True)
    rig, targets = jittery_chain(np.random.default_rng(7))
    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cap_cm=cap_cm))
    drift = tip_drift_cm(rig, frames, before)
    print(f"cap at the tips {cap_cm} cm: {report.summary()}; Blender shows the tips within {drift.max():.4f} cm")
    assert all(result.status is Status.DONE for result in report.results)
    assert drift.max() <= cap_cm + FLOAT_NOISE_CM
    rigs.assert_reported_worst_is_honest(report.worst_tip_cm, drift.max(), slack=FLOAT_NOISE_CM)
    assert all(r.jitter_after_deg < r.jitter_before_deg for r in report.results)  # it smoothed still
    assert report.worst.worst_deviation_deg > 0 and "tips moved at most" in report.summary()  # both figures
    assert "cap 1 cm at the tips" in report.summary()


def test_objects_keep_the_angle_cap_and_the_report_says_so(empty_scene):
    rng = np.random.default_rng(2)
    rig, targets = jittery_chain(rng, count=2)
    empty = rigs.new_empty()
    rigs.key_rotation(empty, "QUATERNION", FRAMES, jittery_motion(rng, jitter_deg=1.0))
    targets.append(animio.RotationTarget(empty))

    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cap_deg=1.0, cap_cm=0.5))
    assert_the_object_kept_the_angle(report, "Empty", 1.0, "Chain / Bone1", 0.5)


@pytest.mark.parametrize("options, words", [
    (dict(cap_cm=0.0), "cap at the tips must be a positive number of centimetres"),
    (dict(cap_cm=float("inf")), "cap at the tips must be a positive number of centimetres"),
    (dict(cap_cm=0.5, keys="SIMPLIFY"), "simplify --tolerance-cm"),
])
def test_a_cap_at_the_tips_that_cannot_apply_is_refused_before_anything_is_written(empty_scene, options, words):
    rig, targets = jittery_chain(np.random.default_rng(3), count=2)
    before = [animio.RotationSource(t).keys.channels[0].co.copy() for t in targets]
    with pytest.raises(ValueError, match=words):
        smooth.smooth_targets(targets, smooth.SmoothOptions(**options))
    after = [animio.RotationSource(t).keys.channels[0].co for t in targets]
    assert all(np.array_equal(a, b) for a, b in zip(before, after))


def test_the_operator_and_the_command_line_take_a_cap_at_the_tips(tmp_path, registered):
    rig, targets = jittery_chain(np.random.default_rng(5), count=3)
    assert bpy.ops.rotation_doctor.smooth(scope="ALL", cap_unit="TIP_DISTANCE", cap_cm=0.5) == {"FINISHED"}
    assert all(len(animio.RotationSource(t).keyed_frames) == len(FRAMES) for t in targets)  # (a key every frame)

    path, out, report_path = tmp_path / "chain.blend", tmp_path / "out.blend", tmp_path / "report.json"
    bpy.ops.wm.read_factory_settings(use_empty=True)
    jittery_chain(np.random.default_rng(6), count=3)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["smooth", str(path), "--cap-cm", "0.5", "-o", str(out), "--json", str(report_path),
                       "--quiet"]) == 0
    report = json.loads(report_path.read_text())
    entries = report["files"][0]["targets"]
    assert all(e["status"] == "smoothed" and e["worst_tip_cm"] <= 0.5 for e in entries)
    assert report["files"][0]["worst_tip"]["cm"] <= 0.5
