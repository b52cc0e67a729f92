"""Bake Visual keys what constraints show into each target's own rotation mode: Blender's evaluation with
the constraints removed plays what it showed with them, within the tolerance at every baked frame."""

import bpy
import mathutils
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
    """Blender's own view of what each pose bone shows: its constrained matrix in local space (for a
    bone, Armature.convert_space works the local rotation out from its parent's pose as it inherits it)."""
    return rigs.rotations_shown(rnas, frames, lambda bone: bone.id_data.convert_space(
        pose_bone=bone, matrix=bone.matrix, from_space="POSE", to_space="LOCAL"))


def world_rotations(rnas, frames):
    """What Blender shows, in world terms: each object's matrix_world and each pose bone's pose matrix
    (its armature does not move), at `frames` (sub-frames included)."""
    return rigs.rotations_shown(rnas, frames, lambda rna: rna.matrix if isinstance(rna, bpy.types.PoseBone)
                                else rna.matrix_world)


def mute_constraints(rnas):
    for rna in rnas:
        for constraint in rna.constraints:
            constraint.mute = True


def assert_plays_what_it_showed(report, shown, played, tolerance=TOLERANCE_DEG):
    """Each result's measured worst (Blender before against Blender after) is within its report, and
    within the tolerance."""
    measured = rotmath.angle_between(shown, played).max(axis=0)
    for result, worst in zip(report.results, measured):
        assert result.status is Status.DONE, (result.label, result.reason)
        assert worst <= tolerance + FLOAT_NOISE_DEG, (result.label, worst)
        assert result.worst_deviation_deg >= worst - FLOAT_NOISE_DEG, (result.label, result.worst_deviation_deg, worst)
    return measured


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
    shown = world_rotations(rnas, FRAMES)
    targets = [animio.RotationTarget(follower), animio.RotationTarget(rig, "Aim")]

    report = visualbake.bake_visual(targets, visualbake.BakeOptions(step=5))

    assert [r.keys_after for r in report.results] == [13, 13]  # frames 1, 6, ..., 56 and 60
    assert animio.rotation_keyed_frames(targets[0]).tolist() == list(range(1, 60, 5)) + [60]
    for rna in rnas:  # kept, not cleared: mute them to see the keys alone
        rna.constraints[0].mute = True
    played = world_rotations(rnas, FRAMES)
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


def goal_between(start, end):
    goal = rigs.new_empty("Goal")
    for frame, location in ((1, start), (60, end)):
        goal.location = location
        goal.keyframe_insert("location", frame=frame)
    return goal


def test_objects_with_a_rotation_of_their_own_play_what_their_constraints_showed():
    """The key is the rotation that shows the constrained pose once the constraint is gone, relative to
    the parent (its parent inverse included) and after the object's delta rotation, not relative to
    the object's own rotation (which Object.convert_space(to_space='LOCAL') gives)."""
    goal = goal_between((1.0, 2.0, 0.5), (-1.0, 1.0, 2.0))
    tracking = rigs.new_empty("Tracking")  # a static rotation of 69 degrees of its own
    tracking.rotation_mode, tracking.rotation_euler = "XYZ", (0.0, 0.0, np.radians(69.0))
    tracking.constraints.new("DAMPED_TRACK").target = goal
    source = rigs.new_empty("Source")
    rigs.key_rotation(source, "XYZ", [1, 60], [(0.0, 0.0, 0.0), (1.0, 2.0, 3.0)])
    copying = rigs.new_empty("Copying")  # keyed rotation, a delta rotation, a scaled parent
    rigs.key_rotation(copying, "QUATERNION", [1, 60], [(0.8, 0.2, 0.5, 0.1), (0.3, -0.6, 0.2, 0.7)])
    copying.delta_rotation_quaternion = (0.9, 0.3, -0.2, 0.1)
    parent = rigs.new_empty("Parent")
    parent.rotation_euler, parent.scale, parent.location = (0.4, 0.2, 0.9), (1.5, 1.5, 1.5), (0.5, 0.0, 0.0)
    copying.parent = parent
    copying.matrix_parent_inverse = mathutils.Matrix.Rotation(0.7, 4, "Y") @ parent.matrix_world.inverted()
    copying.constraints.new("COPY_ROTATION").target = source
    aiming = rigs.new_empty("Aiming")
    aiming.rotation_mode, aiming.rotation_euler = "ZXY", (0.5, -0.3, 1.2)
    aiming.parent = parent
    track_to = aiming.constraints.new("TRACK_TO")
    track_to.target = goal
    rnas = [tracking, copying, aiming]
    frames = rigs.check_frames([], 1, 60, seed=4)
    shown = world_rotations(rnas, frames)

    report = visualbake.bake_visual([animio.RotationTarget(rna) for rna in rnas])

    mute_constraints(rnas)
    assert_plays_what_it_showed(report, shown, world_rotations(rnas, frames))
    assert [rna.rotation_mode for rna in rnas] == ["XYZ", "QUATERNION", "ZXY"]


def hinge_rig(inherit_scale="FULL", parent_scale=(1.0, 1.0, 1.0)):
    """Root (keyed, scaled) > Hinge (no inherited rotation, a Damped Track) > Child (keyed)."""
    rig = rigs.new_armature(["Root", "Hinge", "Child"])
    bpy.ops.object.mode_set(mode="EDIT")
    bones = rig.data.edit_bones
    bones["Hinge"].parent, bones["Child"].parent = bones["Root"], bones["Hinge"]
    bpy.ops.object.mode_set(mode="OBJECT")
    rig.data.bones["Hinge"].use_inherit_rotation = False
    rig.data.bones["Hinge"].inherit_scale = inherit_scale
    rig.data.bones["Hinge"].use_local_location = False
    root = rig.pose.bones["Root"]
    rigs.key_rotation(root, "XYZ", [1, 60], [(0.0, 0.0, 0.0), (1.0, 0.5, 2.0)])
    root.scale = parent_scale
    rigs.key_rotation(rig.pose.bones["Child"], "XYZ", [1, 60], [(0.2, 0.0, 0.0), (0.0, 0.7, 0.3)])
    hinge = rig.pose.bones["Hinge"]
    hinge.rotation_mode = "YXZ"
    hinge.constraints.new("DAMPED_TRACK").target = goal_between((1.0, 2.0, 0.5), (-1.0, 1.0, 2.0))
    return rig


@pytest.mark.parametrize("inherit_scale, parent_scale", [("FULL", (1.0, 1.0, 1.0)), ("FULL", (1.2, 1.2, 1.2)),
                                                         ("NONE", (1.5, 1.5, 1.5)), ("ALIGNED", (0.7, 0.7, 0.7))])
def test_a_bone_that_does_not_inherit_rotation_and_its_child_play_what_they_showed(inherit_scale, parent_scale):
    rig = hinge_rig(inherit_scale, parent_scale)
    bones = [rig.pose.bones["Hinge"], rig.pose.bones["Child"]]
    frames = rigs.check_frames([], 1, 60, seed=5)
    shown = world_rotations(bones, frames)

    report = visualbake.bake_visual([animio.RotationTarget(rig, "Hinge")], visualbake.BakeOptions(clear_constraints=True))

    played = world_rotations(bones, frames)
    measured = assert_plays_what_it_showed(report, shown[:, :1], played[:, :1])
    # The child, not baked, follows: it is off by no more than its baked parent.
    assert rotmath.angle_between(shown[:, 1], played[:, 1]).max() <= measured[0] + FLOAT_NOISE_DEG


@pytest.mark.parametrize("inherit_scale, reason", [("NONE", "scales unevenly"), ("FULL", "shears")])
def test_a_bone_under_an_unevenly_scaling_parent_that_no_rotation_can_follow_is_refused_and_left_alone(
        inherit_scale, reason):
    """Its own rotation turns in its parent's uneven scale: it would shear (FULL), or Blender takes the
    parent's rotation out in a way that depends on that scale (the other inherit_scale modes)."""
    rig = hinge_rig(inherit_scale, (1.0, 2.5, 0.6))
    hinge = rig.pose.bones["Hinge"]
    hinge.rotation_euler = (0.1, 0.2, 0.3)
    target = animio.RotationTarget(rig, "Hinge")

    report = visualbake.bake_visual([target], visualbake.BakeOptions(clear_constraints=True))

    assert report.results[0].status is Status.SKIPPED
    assert reason in report.results[0].reason and "Bake Action" in report.results[0].reason
    assert len(hinge.constraints) == 1 and animio.action_compat.channel_container(rig) is not None
    assert len(animio.rotation_keyed_frames(target)) == 0 and tuple(hinge.rotation_euler) == pytest.approx((0.1, 0.2, 0.3))


def test_a_chain_of_50_copy_rotations_bakes_despite_the_drift_of_float32_pose_matrices():
    """Each bone copies the one before it in local space (mix ADD, influence 0.3): 45 levels deep the
    float32 pose matrices are no longer orthonormal within 1e-5, but nothing in the rig scales or shears."""
    rig = rigs.new_armature([f"Bone{i}" for i in range(50)])
    bpy.ops.object.mode_set(mode="EDIT")
    for i in range(1, 50):
        rig.data.edit_bones[f"Bone{i}"].parent = rig.data.edit_bones[f"Bone{i - 1}"]
    bpy.ops.object.mode_set(mode="OBJECT")
    source = rigs.new_empty("Source")
    rigs.key_rotation(source, "XYZ", [1, 60], [(0.0, 0.0, 0.0), (1.0, 2.0, 3.0)])
    rig.pose.bones["Bone0"].constraints.new("COPY_ROTATION").target = source
    for i in range(1, 50):
        copy = rig.pose.bones[f"Bone{i}"].constraints.new("COPY_ROTATION")
        copy.target, copy.subtarget = rig, f"Bone{i - 1}"
        copy.mix_mode, copy.influence, copy.owner_space, copy.target_space = "ADD", 0.3, "LOCAL", "LOCAL"
    bones = list(rig.pose.bones)
    frames = rigs.check_frames([], 1, 60, seed=6, random_count=20)
    shown = visual_rotations(bones, frames)  # (Blender's own pose-to-local, for bones)

    report = visualbake.bake_visual([animio.RotationTarget(rig, bone.name) for bone in bones])

    mute_constraints(bones)
    assert_plays_what_it_showed(report, shown, rigs.evaluated_rotations(bones, frames))


def test_the_report_measures_what_blender_plays_not_the_rotations_it_worked_out(monkeypatch):
    """Were the local rotations worked out wrong (here: turned 30 degrees about Z), the report says so:
    its worst is measured from what Blender plays with the constraints muted."""
    from rotation_doctor.operations import visual_pose

    goal = goal_between((1.0, 2.0, 0.5), (-1.0, 1.0, 2.0))
    follower = rigs.new_empty("Follower")
    follower.constraints.new("DAMPED_TRACK").target = goal
    worked_out = visual_pose.PoseSampler.local
    turn = rotmath.euler_to_quaternion(np.array([0.0, 0.0, np.radians(30.0)]), "XYZ")

    def turned(self, frames, samples):
        q, problems = worked_out(self, frames, samples)
        return rotmath.quaternion_multiply(q, turn), problems

    monkeypatch.setattr(visual_pose.PoseSampler, "local", turned)
    frames = rigs.check_frames([], 1, 60, seed=7)
    shown = world_rotations([follower], frames)

    report = visualbake.bake_visual([animio.RotationTarget(follower)])

    follower.constraints[0].mute = True
    measured = rotmath.angle_between(shown, world_rotations([follower], frames)).max()
    assert measured == pytest.approx(30.0, abs=0.2)
    rigs.assert_reported_worst_is_honest(report.results[0].worst_deviation_deg, measured)


def orbit_and_ik_rig():
    """Root (keyed) > Aim (a Damped Track at a target orbiting twice) and Root > Upper > Lower (a
    2-bone IK chain at a moving goal, which it reaches and loses: the chain straightens with a kink)."""
    hub = rigs.new_empty("Hub")
    rigs.key_rotation(hub, "XYZ", [1, 60], [(0.0, 0.0, 0.0), (0.0, 0.0, 4.0 * np.pi)])
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(hub)):
        for key in fcurve.keyframe_points:
            key.interpolation = "LINEAR"
    orbiting = rigs.new_empty("Orbiting")
    orbiting.parent, orbiting.location = hub, (2.0, 0.0, 1.0)
    goal = rigs.new_empty("Goal")
    for frame in range(1, 61, 6):
        goal.location = (1.0 + 0.5 * np.sin(frame * 0.3), 0.8 * np.cos(frame * 0.2), 0.4 + 0.3 * np.sin(frame * 0.5))
        goal.keyframe_insert("location", frame=frame)
    rig = rigs.new_armature(["Root", "Aim", "Upper", "Lower"])
    bpy.ops.object.mode_set(mode="EDIT")
    bones = rig.data.edit_bones
    bones["Aim"].parent = bones["Upper"].parent = bones["Root"]
    bones["Lower"].parent = bones["Upper"]
    bpy.ops.object.mode_set(mode="OBJECT")
    rigs.key_rotation(rig.pose.bones["Root"], "QUATERNION", [1, 30, 60],
                      [(1.0, 0.0, 0.0, 0.0), (0.9, 0.1, 0.3, 0.2), (1.0, 0.0, 0.0, 0.0)])
    rig.pose.bones["Aim"].constraints.new("DAMPED_TRACK").target = orbiting
    ik = rig.pose.bones["Lower"].constraints.new("IK")
    ik.target, ik.chain_count = goal, 2
    return rig


def test_between_the_baked_frames_the_keys_hold_the_tolerance_where_the_motion_turns_fast_or_kinks():
    """Blender shows the constraints at sub-frames too: the bake samples them where the motion turns
    further than MAX_SAMPLE_TURN_DEG or bends more sharply than the samples show, and plans the keys so
    that they hold the tolerance there (at random sub-frames the old bake was 9 to 12 degrees off)."""
    rig = orbit_and_ik_rig()
    bones = [rig.pose.bones[name] for name in ("Aim", "Upper", "Lower")]
    frames = rigs.check_frames([], 1, 60, seed=8, random_count=1000)
    shown = visual_rotations(bones, frames)

    report = visualbake.bake_visual([animio.RotationTarget(rig, bone.name) for bone in bones])

    mute_constraints(bones)
    assert_plays_what_it_showed(report, shown, rigs.evaluated_rotations(bones, frames))
    assert all(result.frames_sampled > 60 for result in report.results)  # sub-frames were sampled


def test_a_bone_that_inherits_an_uneven_scale_and_an_object_parented_to_a_bone_play_what_they_showed():
    """A Copy Rotation in local space turns a bone within its parent's uneven scale, which a rotation
    key can do (pose = parent pose @ offset @ basis, inverted exactly); an object parented to a bone
    is relative to that bone's matrix."""
    rig = rigs.new_armature(["Root", "Child", "Holder"])
    bpy.ops.object.mode_set(mode="EDIT")
    rig.data.edit_bones["Child"].parent = rig.data.edit_bones["Root"]
    bpy.ops.object.mode_set(mode="OBJECT")
    root = rig.pose.bones["Root"]
    rigs.key_rotation(root, "XYZ", [1, 60], [(0.0, 0.0, 0.0), (1.0, 0.5, 2.0)])
    root.scale = (1.0, 2.5, 0.6)
    source = rigs.new_empty("Source")
    rigs.key_rotation(source, "XYZ", [1, 60], [(0.0, 0.0, 0.0), (1.0, 2.0, 3.0)])
    child = rig.pose.bones["Child"]
    copy = child.constraints.new("COPY_ROTATION")
    copy.target, copy.owner_space, copy.target_space = source, "LOCAL", "LOCAL"
    rigs.key_rotation(rig.pose.bones["Holder"], "XYZ", [1, 60], [(0.0, 0.0, 0.0), (0.5, -1.0, 1.5)])
    held = rigs.new_empty("Held")
    held.parent, held.parent_type, held.parent_bone = rig, "BONE", "Holder"
    held.rotation_euler = (0.3, 0.4, 0.5)
    held.constraints.new("DAMPED_TRACK").target = goal_between((2.0, 1.0, 0.0), (-1.0, 2.0, 1.0))
    rnas = [child, held]
    frames = rigs.check_frames([], 1, 60, seed=9)
    shown = world_rotations(rnas, frames)

    report = visualbake.bake_visual([animio.RotationTarget(rig, "Child"), animio.RotationTarget(held)])

    mute_constraints(rnas)
    assert_plays_what_it_showed(report, shown, world_rotations(rnas, frames))
