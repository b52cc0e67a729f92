"""Every edit says what it did to the motion Blender plays, and changes nothing it did not measure (issue 12).

Each test builds a scene that real productions have (fast mocap, extrapolation, shared actions, NLA
stacks, several takes), runs an operation, and compares what Blender plays (``scene.frame_set`` with
sub-frames, the rotation of ``matrix_basis``) before and after, at every quarter frame and at random
sub-frames: unchanged, or within the tolerance, and the reported worst at least the measured worst.
"""

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, conversion, fixes, rebake, rotmath

SCENE = (1, 40)


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = SCENE
    yield empty_scene


def _fast_fingers(count, frames, seed):
    """Quaternion keys every frame of bones that turn 60 to 178 degrees from one frame to the next
    (120 fps mocap of fingers), continuous in sign."""
    rng = np.random.default_rng(seed)
    rig = rigs.new_armature([f"Finger{i}" for i in range(count)])
    for bone in rig.pose.bones:
        axes = rng.normal(size=(len(frames), 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        steps = np.radians(rng.uniform(60, 178, size=len(frames)))
        turns = np.concatenate([np.cos(steps / 2)[:, None], np.sin(steps / 2)[:, None] * axes], axis=1)
        q = [np.array([1.0, 0.0, 0.0, 0.0])]
        for turn in turns[1:]:
            q.append(rotmath.quaternion_multiply(turn, q[-1]))
        rigs.key_rotation(bone, "QUATERNION", frames, rotmath.continuous_track(np.array(q), "QUATERNION"))
    return rig


def _played(rnas, frames):
    return rigs.evaluated_rotations(rnas, frames)


def _worst(before, after):
    return rotmath.angle_between(before, after).max(axis=0)  # per rna


def test_adaptive_conversion_of_fast_mocap_holds_the_tolerance_between_frames_too():
    frames = np.arange(1, 31)
    rig = _fast_fingers(3, frames, seed=7)
    bones = list(rig.pose.bones)
    check = rigs.check_frames(frames, 1, 30, seed=1, random_count=200)
    before = _played(bones, check)

    report = conversion.convert_targets([animio.RotationTarget(rig, b.name) for b in bones],
                                        conversion.ConversionOptions("XYZ", "ADAPTIVE", tolerance_deg=0.1))

    measured = _worst(before, _played(bones, check))
    assert measured.max() <= 0.1 + 1e-3
    for result, worst in zip(report.converted, measured):
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst, slack=2e-3)


def test_slerp_rebake_reports_how_far_its_linear_keys_stray_from_the_path_between_frames():
    # NLERP between LINEAR keys and SLERP agree at half frames, where the check used to look only.
    frames = np.arange(1, 21)
    rig = _fast_fingers(2, frames, seed=3)
    bones = list(rig.pose.bones)
    check = rigs.check_frames(frames, 1, 20, seed=2)
    key_poses = _played(bones, frames.astype(float))

    report = rebake.rebake_targets([animio.RotationTarget(rig, b.name) for b in bones],
                                   rebake.RebakeOptions("SLERP", adaptive=False, step=1))

    after = _played(bones, check)
    interval = np.clip(np.floor(check).astype(int) - 1, 0, len(frames) - 2)
    share = np.clip(check - frames[interval], 0.0, 1.0)
    for column, result in enumerate(report.rebaked):
        path = rotmath.slerp(key_poses[interval, column], key_poses[interval + 1, column], share)
        measured = rotmath.angle_between(path, after[:, column]).max()
        assert measured > 1.0  # fast turns: LINEAR quaternion keys every frame are far from SLERP
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, measured, slack=2e-3)


@pytest.mark.parametrize("to_mode", ["XYZ", "ZXY", "AXIS_ANGLE"])
def test_conversion_keeps_what_linear_extrapolation_plays_before_and_after_the_keys(to_mode, _scene):
    _scene.frame_start, _scene.frame_end = 0, 90
    obj = rigs.new_empty()
    key_frames = np.arange(20, 61, 10)
    rigs.key_rotation(obj, "QUATERNION", key_frames,
                      rigs.random_smooth_values("QUATERNION", len(key_frames), np.random.default_rng(5)))
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
        fcurve.extrapolation = 'LINEAR'
    check = rigs.check_frames(key_frames, 0, 90, seed=3)
    before = _played([obj], check)
    assert rotmath.angle_between(before[0], before[check < 20][-1]).max() > 5.0  # it moves before the keys

    report = conversion.convert_targets([animio.RotationTarget(obj)],
                                        conversion.ConversionOptions(to_mode, "ADAPTIVE", tolerance_deg=0.1))

    measured = _worst(before, _played([obj], check))[0]
    assert measured <= 0.1 + 1e-3
    rigs.assert_reported_worst_is_honest(report.converted[0].worst_deviation_deg, measured)
