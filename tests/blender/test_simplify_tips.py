"""Simplify with a tolerance at bone tips (``--tolerance-cm``): no bone's head or tail moves further than the
tolerance, in centimetres in the scene, through its whole chain, at any time, checked with Blender's own
pose evaluation (``frame_set``, then ``PoseBone.head`` / ``tail`` in armature space, before and after)."""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.cli import batch
from rotation_doctor.operations import simplify
from rotation_doctor.operations.report import Code, Status

CMU_01_01 = str(rigs.SHARED_DATA / "01_01.bvh")
# CMU's BVH skeletons are in units of about 5.6 cm (the one commonly used to import them in metres).
CMU_METRES_PER_UNIT = 0.056444
# Blender's pose matrices are float32: a head or tail 27 units from the origin is read to about 2e-6 units.
FLOAT_NOISE_CM = 1e-3
FRAMES = np.arange(1, 121)


@pytest.fixture
def registered(empty_scene):
    import rotation_doctor

    rotation_doctor.register()
    yield
    rotation_doctor.unregister()


def new_chain(count, length=1.0, name="Chain"):
    """An armature of `count` connected bones in a line along +Y, each the child of the one before."""
    armature = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, armature)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    parent = None
    for index in range(count):
        bone = armature.edit_bones.new(f"Bone{index}")
        bone.head, bone.tail = (0.0, index * length, 0.0), (0.0, (index + 1) * length, 0.0)
        if parent is not None:
            bone.parent, bone.use_connect = parent, True
        parent = bone
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def jittery_motion(rng, count=len(FRAMES), step_deg=20.0, jitter_deg=0.002):
    """Quaternion keys of a smooth random motion with a little jitter, one a frame (as motion capture is)."""
    coarse = rigs.random_smooth_values("XYZ", count // 10 + 2, rng, step_deg=step_deg)
    t = np.linspace(0, len(coarse) - 1, count)
    euler = np.stack([np.interp(t, np.arange(len(coarse)), coarse[:, i]) for i in range(3)], axis=1)
    euler = euler + np.radians(jitter_deg) * rng.standard_normal(euler.shape)
    return rotmath.euler_to_quaternion(euler, "XYZ")


def keyed_chain(rng, count=4):
    """A chain of `count` bones, each keyed on every frame of the scene's range (FRAMES)."""
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = int(FRAMES[0]), int(FRAMES[-1])
    rig = new_chain(count)
    for bone in rig.pose.bones:
        rigs.key_rotation(bone, "QUATERNION", FRAMES, jittery_motion(rng))
    return rig, [animio.RotationTarget(rig, bone.name) for bone in rig.pose.bones]


def points_shown(rig, frames, in_the_scene=False):
    """(N, B, 2, 3): every bone's head and tail as Blender poses them (armature space) at `frames`; or, with
    `in_the_scene`, through the armature's world matrix at each frame, in scene cm (its unit scale applied)."""
    scene, count = bpy.context.scene, len(rig.pose.bones)
    buffer = np.empty(count * 3, dtype=np.float32)
    points = np.empty((len(frames), count, 2, 3))
    for i, frame in enumerate(frames):
        whole = int(np.floor(frame))
        scene.frame_set(whole, subframe=float(frame - whole))
        world = np.array(rig.matrix_world) if in_the_scene else np.eye(4)
        for end, name in enumerate(("head", "tail")):
            rig.pose.bones.foreach_get(name, buffer)
            points[i, :, end] = buffer.reshape(count, 3) @ world[:3, :3].T + world[:3, 3]
    return points * (100.0 * scene.unit_settings.scale_length if in_the_scene else 1.0)


def assert_the_object_kept_the_angle(report, label, degrees, bone_label, cm):
    """The warning names the object `label`, which held `degrees` and has no tip figure; the bone `bone_label`
    held `cm` at its tips."""
    warning, = [w for w in report.warnings if w.code is Code.TIPS_NOT_MEASURED]
    assert label in warning
    by_label = {result.label: result for result in report.results}
    assert by_label[label].worst_tip_cm is None and by_label[label].worst_deviation_deg <= degrees
    assert by_label[bone_label].worst_tip_cm <= cm


def cm_per_unit(rig):
    scale = np.linalg.norm(np.array(rig.matrix_world)[:3, :3], axis=0).max()
    return 100.0 * bpy.context.scene.unit_settings.scale_length * scale


def drift_cm_shown(rig, frames, before):
    """(N, B): how far each bone's head or tail moved (cm), Blender's poses now against `before`."""
    return np.linalg.norm(points_shown(rig, frames) - before, axis=-1).max(axis=-1) * cm_per_unit(rig)


def test_the_angle_mode_lets_errors_add_up_down_a_chain_where_the_tip_mode_holds_the_distance(empty_scene):
    tolerance_deg = 0.1
    tolerance_cm = 100.0 * np.radians(tolerance_deg)  # 0.1 degrees at one bone's length (1 m): 0.175 cm
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=3)
    rig, targets = keyed_chain(np.random.default_rng(7))
    before = points_shown(rig, frames)

    by_angle = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_deg))
    angle_drift = drift_cm_shown(rig, frames, before)
    print(f"\n4-bone chain, 1 m bones: angle mode at {tolerance_deg} deg keeps "
          f"{sum(r.keys_after for r in by_angle.results)} keys, its tips moved up to {angle_drift.max():.3f} cm "
          f"(the end of the chain), {tolerance_deg} deg at 1 m being {tolerance_cm:.3f} cm")
    assert angle_drift.max() > tolerance_cm  # local errors add up down the chain

    bpy.ops.wm.read_factory_settings(use_empty=True)
    rig, targets = keyed_chain(np.random.default_rng(7))
    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_cm=tolerance_cm))
    tip_drift = drift_cm_shown(rig, frames, before)
    print(f"tip mode at {tolerance_cm:.3f} cm keeps {sum(r.keys_after for r in report.results)} keys, its tips "
          f"moved up to {tip_drift.max():.3f} cm; reported {report.worst_tip_cm:.3f} cm: {report.summary()}")
    assert all(result.status is Status.DONE for result in report.results)
    assert tip_drift.max() <= tolerance_cm + FLOAT_NOISE_CM
    assert report.worst_tip_cm <= tolerance_cm
    rigs.assert_reported_worst_is_honest(report.worst_tip_cm, tip_drift.max(), slack=FLOAT_NOISE_CM)
    by_bone = {result.bone_name: result for result in report.results}
    for bone in range(4):  # each bone's own figure: its head and tail
        shown = tip_drift[:, bone].max()
        assert by_bone[f"Bone{bone}"].worst_tip_cm >= shown - FLOAT_NOISE_CM
    # The root reaches four bones, the last bone one: the root keeps more keys.
    assert by_bone["Bone0"].keys_after > by_bone["Bone3"].keys_after
    assert "tips moved at most" in report.summary() and f"(tolerance {tolerance_cm:g} cm)" in report.summary()


@pytest.mark.parametrize("rotate_mode", ["QUATERNION", "NATIVE"])
def test_cmu_01_01_holds_a_tenth_of_a_centimetre_at_every_bone_tip_at_every_quarter_frame(empty_scene, rotate_mode):
    scene = empty_scene
    bpy.ops.import_anim.bvh(filepath=CMU_01_01, rotate_mode=rotate_mode)
    scene.unit_settings.scale_length = CMU_METRES_PER_UNIT  # one Blender unit is one of CMU's
    rig = bpy.context.object
    targets = [animio.RotationTarget(rig, bone.name) for bone in rig.pose.bones]
    first, last = (float(f) for f in animio.RotationSource(targets[0]).keyed_frames[[0, -1]])
    frames = rigs.check_frames([], first, last, seed=11, random_count=400)
    before = points_shown(rig, frames)

    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_cm=0.1))
    drift = drift_cm_shown(rig, frames, before)
    kept = sum(r.keys_after for r in report.results) / sum(r.keys_before for r in report.results)
    print(f"\n01_01 ({rotate_mode}): {report.summary()}; Blender shows the tips within {drift.max():.4f} cm "
          f"at {len(frames)} quarter and random frames")
    assert all(result.status is Status.DONE for result in report.results)
    assert kept < 0.5
    assert drift.max() <= 0.1 + FLOAT_NOISE_CM
    rigs.assert_reported_worst_is_honest(report.worst_tip_cm, drift.max(), slack=FLOAT_NOISE_CM)
    assert report.worst.worst_deviation_deg > 0  # both figures: the worst angle too
    assert not report.warnings  # every bone measured


def test_bones_with_constraints_and_objects_keep_the_angle_and_the_report_says_so(empty_scene):
    rng = np.random.default_rng(2)
    rig, targets = keyed_chain(rng, count=3)
    rig.pose.bones["Bone1"].constraints.new("COPY_LOCATION")
    empty = rigs.new_empty()
    rigs.key_rotation(empty, "QUATERNION", FRAMES, jittery_motion(rng))
    targets.append(animio.RotationTarget(empty))
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=4)
    before = rigs.evaluated_rotations([rig.pose.bones["Bone1"], rig.pose.bones["Bone2"], empty], frames)

    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_deg=0.1, tolerance_cm=0.05))
    warning, = [w for w in report.warnings if w.code is Code.TIPS_NOT_MEASURED]
    print(f"\n{warning}")
    assert "Chain / Bone1 (has constraints)" in warning and "Empty" in warning
    assert "Chain / Bone2 (it is below Bone1, which has constraints)" in warning
    by_label = {result.label: result for result in report.results}
    assert by_label["Chain / Bone0"].worst_tip_cm is not None
    assert by_label["Chain / Bone1"].worst_tip_cm is None and by_label["Empty"].worst_tip_cm is None
    after = rigs.evaluated_rotations([rig.pose.bones["Bone1"], rig.pose.bones["Bone2"], empty], frames)
    assert rigs.worst_angle_per_rna(before, after).max() <= 0.1 + 2e-3  # they kept the angle tolerance


def test_a_tip_tolerance_that_is_not_a_positive_distance_is_refused_before_anything_is_written(empty_scene):
    rig, targets = keyed_chain(np.random.default_rng(3), count=2)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="tip tolerance must be a positive number of centimetres"):
            simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_cm=bad))
    assert all(len(animio.RotationSource(t).keyed_frames) == len(FRAMES) for t in targets)


def test_the_operator_and_the_command_line_take_a_distance_at_the_tips(tmp_path, registered):
    rig, targets = keyed_chain(np.random.default_rng(5), count=3)
    assert bpy.ops.rotation_doctor.simplify(scope="ALL", tolerance_unit="TIP_DISTANCE", tolerance_cm=0.2) == {"FINISHED"}
    assert all(len(animio.RotationSource(t).keyed_frames) < len(FRAMES) for t in targets)

    path, out, report_path = tmp_path / "chain.blend", tmp_path / "out.blend", tmp_path / "report.json"
    bpy.ops.wm.read_factory_settings(use_empty=True)
    keyed_chain(np.random.default_rng(6), count=3)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["simplify", str(path), "--tolerance-cm", "0.2", "-o", str(out), "--json", str(report_path),
                       "--quiet"]) == 0
    report = json.loads(report_path.read_text())
    entries = report["files"][0]["targets"]
    assert all(e["status"] == "simplified" and e["worst_tip_cm"] <= 0.2 for e in entries)
    assert report["files"][0]["worst_tip"]["cm"] <= 0.2
    assert report["files"][0]["worst_tip"]["target"].startswith("Chain / Bone")


def test_an_animated_armature_scale_is_followed_frame_by_frame(empty_scene):
    tolerance_cm = 0.2
    rig, targets = keyed_chain(np.random.default_rng(9), count=3)
    for frame, scale in ((FRAMES[0], 1.0), (FRAMES[-1], 4.0)):  # four times as large at the end
        rig.scale = (scale, scale, scale)
        rig.keyframe_insert("scale", frame=int(frame))
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=6)
    before = points_shown(rig, frames, in_the_scene=True)
    bpy.context.scene.frame_set(int(FRAMES[0]))  # (where the armature is smallest: its scale now says little)

    report = simplify.simplify_targets(targets, simplify.SimplifyOptions(tolerance_cm=tolerance_cm))
    drift = np.linalg.norm(points_shown(rig, frames, in_the_scene=True) - before, axis=-1).max(axis=-1)
    print(f"\n{report.summary()}; Blender shows the tips within {drift.max():.4f} cm in the scene")
    assert report.simplified and not report.skipped  # (bones whose every key is needed stay unchanged)
    assert drift.max() <= tolerance_cm + FLOAT_NOISE_CM
    rigs.assert_reported_worst_is_honest(report.worst_tip_cm, drift.max(), slack=FLOAT_NOISE_CM)
    assert not report.warnings
