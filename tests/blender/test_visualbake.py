"""Bake Visual keys what constraints show into each target's own rotation mode: Blender's evaluation with
the constraints removed plays what it showed with them, within the tolerance at every baked frame."""

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.operations import visualbake
from rotation_doctor.operations.report import Status

FRAMES = np.arange(1, 61, dtype=float)
TOLERANCE_DEG = 0.1
FLOAT_NOISE_DEG = 2e-3


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 60
    yield empty_scene


def moving_empty(name, rng):
    target = rigs.new_empty(name)
    phase, speed = rng.uniform(0, 2 * np.pi, 3), rng.uniform(0.05, 0.15, 3)
    path = np.array([1.0, 1.0, 0.5]) + 0.6 * np.sin(FRAMES[:, None] * speed + phase)  # a smooth path
    for frame, location in zip(FRAMES, path):
        target.location = location
        target.keyframe_insert("location", frame=frame)
    return target


def visual_rotations(rnas, frames):
    """Blender's own view of what each object or pose bone shows: its constrained matrix in local space."""
    scene = bpy.context.scene
    result = np.empty((len(frames), len(rnas), 4))
    for i, frame in enumerate(frames):
        scene.frame_set(int(frame))
        for j, rna in enumerate(rnas):
            if isinstance(rna, bpy.types.PoseBone):
                local = rna.id_data.convert_space(pose_bone=rna, matrix=rna.matrix, from_space="POSE", to_space="LOCAL")
            else:
                local = rna.convert_space(matrix=rna.matrix_world, from_space="WORLD", to_space="LOCAL")
            result[i, j] = tuple(local.to_quaternion())
    return result


def ik_rig(rng, modes=("XYZ", "QUATERNION", "ZXY")):
    rig = rigs.new_armature(["Upper", "Lower", "Hand"])
    bpy.ops.object.mode_set(mode="EDIT")
    bones = rig.data.edit_bones
    bones["Lower"].parent, bones["Hand"].parent = bones["Upper"], bones["Lower"]
    bones["Lower"].use_connect = bones["Hand"].use_connect = False
    bpy.ops.object.mode_set(mode="OBJECT")
    goal = moving_empty("Goal", rng)
    hand = rig.pose.bones["Hand"]
    ik = hand.constraints.new("IK")
    ik.target, ik.chain_count = goal, 3
    for name, mode in zip(("Upper", "Lower", "Hand"), modes):
        rig.pose.bones[name].rotation_mode = mode
    return rig


def test_an_ik_chain_bakes_into_each_bones_own_mode_and_plays_without_the_constraint():
    rig = ik_rig(np.random.default_rng(1))
    bones = [rig.pose.bones[name] for name in ("Upper", "Lower", "Hand")]
    shown = visual_rotations(bones, FRAMES)
    targets = [animio.RotationTarget(rig, bone.name) for bone in bones]

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(clear_constraints=True))

    assert [r.status for r in report.results] == [Status.DONE] * 3
    assert [bone.rotation_mode for bone in bones] == ["XYZ", "QUATERNION", "ZXY"]
    assert len(rig.pose.bones["Hand"].constraints) == 0 and report.results[2].constraints_removed == 1
    played = rigs.evaluated_rotations(bones, FRAMES)
    measured = rotmath.angle_between(shown, played).max(axis=0)
    for result, worst in zip(report.results, measured):
        assert worst <= TOLERANCE_DEG + FLOAT_NOISE_DEG, result.label
        assert result.worst_deviation_deg >= worst - FLOAT_NOISE_DEG
        assert 2 <= result.keys_after < len(FRAMES)
    assert "Baked 3 targets over frames 1-60" in report.summary() and "removed 1 constraint" in report.summary()


def test_damped_track_on_an_object_and_a_bone_with_a_key_every_few_frames():
    rng = np.random.default_rng(2)
    goal = moving_empty("Goal", rng)
    follower = rigs.new_empty("Follower")
    follower.rotation_mode = "YZX"
    follower.constraints.new("DAMPED_TRACK").target = goal
    rig = rigs.new_armature(["Aim"])
    rig.pose.bones["Aim"].rotation_mode = "AXIS_ANGLE"
    rig.pose.bones["Aim"].constraints.new("DAMPED_TRACK").target = goal
    rnas = [follower, rig.pose.bones["Aim"]]
    shown = visual_rotations(rnas, FRAMES)
    targets = [animio.RotationTarget(follower), animio.RotationTarget(rig, "Aim")]

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(step=5))

    assert [r.keys_after for r in report.results] == [13, 13]  # frames 1, 6, ..., 56 and 60
    assert animio.rotation_keyed_frames(targets[0]).tolist() == list(range(1, 60, 5)) + [60]
    for rna in rnas:  # kept, not cleared: mute them to see the keys alone
        rna.constraints[0].mute = True
    played = rigs.evaluated_rotations(rnas, FRAMES)
    assert rotmath.angle_between(shown[::5], played[::5]).max() < 1e-3  # exact at the keys
    reported = max(r.worst_deviation_deg for r in report.results)
    assert reported >= rotmath.angle_between(shown, played).max() - FLOAT_NOISE_DEG


def test_a_spinning_quaternion_bake_has_no_sign_flips_and_an_euler_bake_keeps_the_turns():
    spinner = rigs.new_empty("Spinner")
    spin = np.linspace(0.0, 4.0 * np.pi, len(FRAMES))  # 720 degrees, 12 a frame
    rigs.key_rotation(spinner, "XYZ", FRAMES, np.stack([0.3 * np.ones_like(spin), 0.2 * np.sin(spin), spin], axis=1))
    rig = rigs.new_armature(["Quat", "Euler"])
    for name, mode in (("Quat", "QUATERNION"), ("Euler", "XYZ")):
        bone = rig.pose.bones[name]
        bone.rotation_mode = mode
        copy = bone.constraints.new("COPY_ROTATION")
        copy.target = spinner
    bones = [rig.pose.bones["Quat"], rig.pose.bones["Euler"]]
    half_frames = np.arange(1, 60.01, 0.5)
    targets = [animio.RotationTarget(rig, "Quat"), animio.RotationTarget(rig, "Euler")]

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(clear_constraints=True))

    assert [r.status for r in report.results] == [Status.DONE, Status.DONE]
    q = animio.evaluate_rotation(targets[0], FRAMES, normalize=False)
    assert (np.einsum("ij,ij->i", q[:-1], q[1:]) > 0).all()  # one hemisphere from key to key
    played = rigs.evaluated_rotations(bones, half_frames)
    turned = rotmath.angle_between(played[:-1], played[1:]).sum(axis=0)
    assert turned == pytest.approx([720.0, 720.0], rel=0.02)
    euler = animio.evaluate_rotation(targets[1], FRAMES)
    assert np.abs(np.diff(euler, axis=0)).max() < np.radians(30)  # no wraps from frame to frame
    assert np.abs(euler[-1] - euler[0]).max() > 2 * np.pi  # the turns count on


def test_driven_rotation_and_nla_are_refused_and_nothing_is_written():
    driven = rigs.new_empty("Driven")
    driven.driver_add("rotation_euler", 2)
    stacked = rigs.new_empty("Stacked")
    rigs.key_rotation(stacked, "XYZ", [1, 30], [(0, 0, 0), (0, 0, 1)])
    track = stacked.animation_data.nla_tracks.new()
    track.strips.new("Take", 1, stacked.animation_data.action)

    report = visualbake.bake_visual([animio.RotationTarget(driven), animio.RotationTarget(stacked)])

    reasons = [r.reason for r in report.skipped]
    assert "driven by a driver" in reasons[0] and "NLA" in reasons[1]
    assert report.summary().startswith("Nothing baked")
    assert len(animio.rotation_keyed_frames(animio.RotationTarget(stacked))) == 2
    with pytest.raises(ValueError, match="step"):
        visualbake.bake_visual([], visualbake.BakeOptions(step=0))


def test_bake_on_the_command_line_bakes_what_constraints_move_and_clears_them(tmp_path):
    import json

    from rotation_doctor.cli import batch

    rig = ik_rig(np.random.default_rng(3))
    path, out, report_path = tmp_path / "ik.blend", tmp_path / "baked.blend", tmp_path / "baked.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["bake", str(path), "--step", "2", "--clear-constraints", "-o", str(out),
                       "--json", str(report_path), "--quiet"]) == 0
    report = json.loads(report_path.read_text())
    entries = report["files"][0]["targets"]
    assert [e["bone"] for e in entries] == ["Upper", "Lower", "Hand"]  # the IK chain
    assert all(e["status"] == "baked" and e["keys"] == 31 for e in entries)
    assert [e["constraints_removed"] for e in entries] == [0, 0, 1]
    bpy.ops.wm.open_mainfile(filepath=str(out))
    assert len(bpy.data.objects["Rig"].pose.bones["Hand"].constraints) == 0
