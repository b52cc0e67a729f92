"""Re-baking rotations onto SLERP, NLERP or SQUAD paths, as Blender plays them (issue 5)."""

import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor import animio, rotmath
from rotation_doctor.curvemath import keyplan
from rotation_doctor.operations import rebake
from rotation_doctor.operations.report import Code
from rotation_doctor.settings.last_reports import LAST_REPORTS

TOLERANCE = 0.1
# Blender's pose matrices are float32: allowance for that noise when checking a tolerance, in degrees.
NOISE = 2e-3
SAMPLES = np.arange(1, 61.01, 0.5)  # every frame and half frame of 1..61


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 61
    yield empty_scene


def _about(axis, degrees):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    half = np.radians(degrees) / 2
    return np.concatenate([[np.cos(half)], np.sin(half) * axis])


AXIS = (0.3, -0.5, 0.8)
START = _about((1, 0, 0), 20)
END_170 = rotmath.quaternion_multiply(_about(AXIS, 170), START)  # 170 degrees from START


def _keyed_object(mode, frames, quaternions, name="Thing", interpolation=None):
    obj = rigs.new_empty(name)
    values = rotmath.continuous_track(np.asarray(quaternions, dtype=float), mode,
                                      np.zeros(3) if mode in rotmath.EULER_ORDERS else None)
    rigs.key_rotation(obj, mode, frames, values)
    if interpolation is not None:
        for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
            for point in fcurve.keyframe_points:
                point.interpolation = interpolation
    return obj


def _rebake(targets, **options):
    return rebake.rebake_targets(targets, rebake.RebakeOptions(**options))


def _played(rna, frames=SAMPLES):
    return rigs.evaluated_rotations([rna], frames)[:, 0]


def _turned_from(q, reference):
    return rotmath.angle_between(q, reference)


@pytest.mark.parametrize("adaptive", [False, True])
def test_uniform_slerp_turns_at_constant_speed_and_ends_on_the_keys(adaptive):
    obj = _keyed_object("QUATERNION", [1, 61], [START, END_170])  # Blender plays NLERP: uneven speed
    before = _played(obj)
    uneven = _turned_from(before, START) - 170 * (SAMPLES - 1) / 60
    assert np.abs(uneven).max() > 5  # the problem: up to 6.7 degrees off an even turn

    report = _rebake([animio.RotationTarget(obj)], interpolation="SLERP", adaptive=adaptive,
                     tolerance_deg=TOLERANCE)
    after = _played(obj)
    even = 170 * (SAMPLES - 1) / 60
    assert np.abs(_turned_from(after, START) - even).max() <= TOLERANCE + NOISE
    per_frame = rotmath.angle_between(after[2::2], after[:-2:2])  # whole frames
    np.testing.assert_allclose(per_frame, 170 / 60, atol=2 * TOLERANCE + NOISE)
    assert _turned_from(after[0], START) < NOISE and _turned_from(after[-1], END_170) < NOISE
    result = report.rebaked[0]
    assert result.worst_deviation_deg <= TOLERANCE
    assert result.worst_at_keys_deg < NOISE
    assert obj.rotation_mode == "QUATERNION"
    assert "Re-baked 1 target (SLERP, uniform timing" in report.summary()


def test_nlerp_matches_the_normalized_linear_blend_and_ends_on_the_keys():
    obj = _keyed_object("XYZ", [1, 61], [START, END_170])  # Euler: neither arc nor even
    report = _rebake([animio.RotationTarget(obj)], interpolation="NLERP", adaptive=True, tolerance_deg=TOLERANCE)
    t = ((SAMPLES - 1) / 60)[:, None]
    blend = (1 - t) * START + t * END_170
    blend /= np.linalg.norm(blend, axis=1, keepdims=True)
    after = _played(obj)
    assert rotmath.angle_between(after, blend).max() <= TOLERANCE + NOISE
    assert _turned_from(after[0], START) < NOISE and _turned_from(after[-1], END_170) < NOISE
    assert obj.rotation_mode == "XYZ" and report.rebaked[0].worst_deviation_deg <= TOLERANCE


def _angular_velocity(rna, frame, h=0.5):
    """World angular velocity (degrees per frame) just before and just after `frame`, as Blender plays."""
    q = rigs.evaluated_rotations([rna], [frame - 2 * h, frame - h, frame, frame + h, frame + 2 * h])[:, 0]
    relative = np.degrees(2 * rotmath.quaternion_log(rotmath.quaternion_continuous(
        rotmath.quaternion_multiply(q, rotmath.quaternion_conjugate(q[2])), q[2] * 0 + [1, 0, 0, 0])[0]))
    left = (4 * relative[1] - relative[0]) / (-2 * h)
    right = (4 * relative[3] - relative[4]) / (2 * h)
    return left, right


SQUAD_FRAMES = [1, 11, 31, 41, 61]
SQUAD_KEYS = [_about((1, 0, 0), 0), _about((1, 0.2, 0), 60), _about((0.2, 1, 0.3), 80),
              _about((0, 0.3, 1), -50), _about((1, 1, 0), 30)]


def test_squad_keeps_the_key_poses_and_has_no_kink_at_inner_keys():
    squad_obj = _keyed_object("QUATERNION", SQUAD_FRAMES, SQUAD_KEYS, "Squad", interpolation="LINEAR")
    slerp_obj = _keyed_object("QUATERNION", SQUAD_FRAMES, SQUAD_KEYS, "Slerp", interpolation="LINEAR")
    targets = [animio.RotationTarget(squad_obj)]
    report = _rebake(targets, interpolation="SQUAD", adaptive=True, tolerance_deg=0.01)
    _rebake([animio.RotationTarget(slerp_obj)], interpolation="SLERP", adaptive=True, tolerance_deg=0.01)
    at_keys = rigs.evaluated_rotations([squad_obj], SQUAD_FRAMES)[:, 0]
    assert rotmath.angle_between(at_keys, SQUAD_KEYS).max() < NOISE
    for frame in SQUAD_FRAMES[1:-1]:
        left, right = _angular_velocity(squad_obj, frame)
        speed = max(np.linalg.norm(left), np.linalg.norm(right))
        assert np.linalg.norm(left - right) < 0.05 * speed, frame
        slerp_left, slerp_right = _angular_velocity(slerp_obj, frame)
        assert np.linalg.norm(slerp_left - slerp_right) > 0.3 * speed  # what SQUAD smooths away
    assert report.rebaked[0].worst_deviation_deg <= 0.01


@pytest.mark.parametrize("mode", ["QUATERNION", "ZXY"])
def test_original_timing_keeps_the_slow_in_and_slow_out(mode):
    obj = _keyed_object(mode, [1, 41], [START, rotmath.quaternion_multiply(_about(AXIS, 120), START)])
    end = rigs.evaluated_rotations([obj], [41])[0, 0]
    quarter = [11.0]  # a quarter of the interval

    def progress(rna):
        return float(_turned_from(rigs.evaluated_rotations([rna], quarter)[0, 0], START)
                     / _turned_from(end, START))

    original = progress(obj)
    assert original < 0.2  # Bezier keys ease in and out
    _rebake([animio.RotationTarget(obj)], interpolation="SLERP", timing="ORIGINAL", adaptive=True)
    assert progress(obj) == pytest.approx(original, abs=0.01)
    assert abs(progress(obj) - 0.25) > 0.05
    # the path is the arc now: the pose at the quarter lies on the great arc between the keys
    on_arc = rotmath.slerp(START, end, progress(obj))
    assert rotmath.angle_between(rigs.evaluated_rotations([obj], quarter)[0, 0], on_arc) < TOLERANCE + NOISE


@pytest.mark.parametrize("mode", ["QUATERNION", "ZXY"])
def test_targets_keyed_alike_rebake_together_with_original_timing(mode):
    # Two targets on the same key frames share one batch, whose handle slopes are measured at
    # Blender's own offsets around each key (the original timing). The batch is checked at the
    # samples either target needs, so a target may get a key more or less than alone.
    poses = [START, rotmath.quaternion_multiply(_about(AXIS, 120), START), _about((0, 1, 0), 40)]
    lone = _keyed_object(mode, [1, 21, 41], poses, name="Lone")
    alone = _rebake([animio.RotationTarget(lone)], interpolation="SLERP", timing="ORIGINAL", adaptive=True)
    pair = [_keyed_object(mode, [1, 21, 41], poses[::sign], name=f"Pair{sign}") for sign in (1, -1)]
    report = _rebake([animio.RotationTarget(obj) for obj in pair], interpolation="SLERP", timing="ORIGINAL",
                     adaptive=True)
    assert len(report.rebaked) == 2
    for result in report.rebaked:
        assert result.worst_deviation_deg <= TOLERANCE and result.worst_at_keys_deg < NOISE
    assert abs(report.rebaked[0].keys_written - alone.rebaked[0].keys_written) <= 2
    np.testing.assert_allclose(rotmath.angle_between(_played(pair[0]), _played(lone)), 0.0, atol=2 * TOLERANCE + NOISE)


@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "ZXY", "YZX", "AXIS_ANGLE"])
def test_every_kind_of_target_plays_slerp_in_its_own_mode(mode, monkeypatch):
    writes = rigs.recording_writes(monkeypatch)
    rig = rigs.new_armature(["Bone"])
    bone = rig.pose.bones["Bone"]
    values = rotmath.continuous_track(np.stack([START, END_170]), mode,
                                      np.zeros(3) if mode in rotmath.EULER_ORDERS else None)
    rigs.key_rotation(bone, mode, [1, 61], values)
    report = _rebake([animio.RotationTarget(rig, "Bone")], interpolation="SLERP", adaptive=True)
    after = _played(bone)
    assert np.abs(_turned_from(after, START) - 170 * (SAMPLES - 1) / 60).max() <= TOLERANCE + NOISE
    assert bone.rotation_mode == mode
    prop = animio.rotation_property(mode)
    assert {path for path, _ in rigs.fcurve_paths(rig)} == {f'pose.bones["Bone"].{prop}'}
    assert report.rebaked[0].keys_written < 20
    rigs.assert_last_writes_are_what_blender_holds(writes)


def test_a_sign_flip_between_keys_takes_the_short_way():
    short = rotmath.quaternion_multiply(_about(AXIS, 100), START)
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "QUATERNION", [1, 61], [START, -short])  # Blender swings 260 degrees
    assert rotmath.angle_between(_played(obj)[1:], _played(obj)[:-1]).sum() > 250
    _rebake([animio.RotationTarget(obj)], interpolation="SLERP", adaptive=True)
    after = _played(obj)
    assert rotmath.angle_between(after[1:], after[:-1]).sum() == pytest.approx(100, abs=0.5)
    assert _turned_from(after[-1], short) < NOISE


def test_identical_neighbouring_poses_stay_still():
    poses = [START, END_170, END_170, START]
    for interpolation in rebake.INTERPOLATIONS:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        obj = _keyed_object("QUATERNION", [1, 21, 41, 61], poses)
        _rebake([animio.RotationTarget(obj)], interpolation=interpolation, adaptive=True)
        held = rigs.evaluated_rotations([obj], np.arange(21, 41.01, 0.5))[:, 0]
        assert rotmath.angle_between(held, END_170).max() < TOLERANCE + NOISE, interpolation


def test_adaptive_writes_fewer_keys_than_dense_for_the_same_tolerance(monkeypatch):
    writes = rigs.recording_writes(monkeypatch)
    frames = [1, 11, 21, 31, 41, 51, 61]
    rng = np.random.default_rng(7)
    poses = rotmath.to_quaternion(rigs.random_smooth_values("XYZ", len(frames), rng, step_deg=20), "XYZ")
    dense_obj = _keyed_object("QUATERNION", frames, poses, "Dense")
    adaptive_obj = _keyed_object("QUATERNION", frames, poses, "Adaptive")
    dense = _rebake([animio.RotationTarget(dense_obj)], interpolation="SQUAD", step=1).rebaked[0]
    adaptive = _rebake([animio.RotationTarget(adaptive_obj)], interpolation="SQUAD", adaptive=True,
                       tolerance_deg=TOLERANCE).rebaked[0]
    # a LINEAR key on every frame is not even enough where the spline curves most (NLERP chords)...
    assert dense.worst_deviation_deg > TOLERANCE
    # ...while Bezier keys along the path's own slopes stay within the tolerance with far fewer keys
    assert adaptive.keys_written < dense.keys_written / 3
    assert adaptive.worst_deviation_deg <= TOLERANCE
    played_dense, played_adaptive = _played(dense_obj), _played(adaptive_obj)
    assert rotmath.angle_between(played_dense, played_adaptive).max() <= TOLERANCE + dense.worst_deviation_deg + NOISE
    assert len(animio.rotation_keyed_frames(animio.RotationTarget(dense_obj))) == 61
    # the reports evaluate the keys the writer says Blender holds: Blender's, bit for bit
    rigs.assert_last_writes_are_what_blender_holds(writes)


def test_dense_keys_every_step_frames_are_linear_and_include_the_original_keys():
    obj = _keyed_object("XYZ", [1, 24, 61], [START, END_170, START])
    result = _rebake([animio.RotationTarget(obj)], interpolation="SLERP", step=5).rebaked[0]
    keyed = animio.rotation_keyed_frames(animio.RotationTarget(obj))
    np.testing.assert_array_equal(keyed, sorted(set(range(1, 62, 5)) | {24}))
    keys = animio.read_rotation_keys(animio.RotationTarget(obj))
    assert all(set(c.interpolation.tolist()) == {animio.INTERPOLATION_VALUES["LINEAR"]} for c in keys.channels)
    assert result.keys_written == len(keyed)
    at_keys = rigs.evaluated_rotations([obj], [1, 24, 61])[:, 0]
    assert rotmath.angle_between(at_keys, [START, END_170, START]).max() < NOISE


def test_a_single_key_leaves_the_target_unchanged():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", [5], [(0.1, 0.2, 0.3)])
    before = animio.read_rotation_keys(animio.RotationTarget(obj))
    report = _rebake([animio.RotationTarget(obj)], interpolation="SQUAD")
    assert report.unchanged[0].reason.startswith("a single key")
    assert report.summary().startswith("Nothing re-baked (Thing: a single key") or "single key" in report.summary()
    after = animio.read_rotation_keys(animio.RotationTarget(obj))
    for a, b in zip(before.channels, after.channels):
        np.testing.assert_array_equal(a.co, b.co)
        np.testing.assert_array_equal(a.handle_right, b.handle_right)


@pytest.mark.parametrize("adaptive", [True, False], ids=["adaptive", "a key every frame"])
def test_a_frame_range_keeps_the_keys_and_the_motion_outside_it(monkeypatch, adaptive):
    writes = rigs.recording_writes(monkeypatch)
    frames = [1, 11, 21, 31, 41, 51, 61]
    rng = np.random.default_rng(3)
    poses = rotmath.to_quaternion(rigs.random_smooth_values("XYZ", len(frames), rng, step_deg=40), "XYZ")
    obj = _keyed_object("XYZ", frames, poses)
    target = animio.RotationTarget(obj)
    before_keys = animio.read_rotation_keys(target)
    before = _played(obj)
    result = _rebake([target], interpolation="SLERP", adaptive=adaptive, frame_range=(25, 35)).rebaked[0]
    assert result.frame_range == (21, 41)
    after = _played(obj)
    outside = (SAMPLES <= 21) | (SAMPLES >= 41)
    assert rotmath.angle_between(before[outside], after[outside]).max() < NOISE
    after_keys = animio.read_rotation_keys(target)
    for a, b in zip(before_keys.channels, after_keys.channels):
        kept = (a.frames < 21) | (a.frames > 41)
        kept_after = (b.frames < 21) | (b.frames > 41)
        np.testing.assert_allclose(a.co[kept], b.co[kept_after], atol=1e-6)
    # inside, SLERP between the key poses at 21, 31 and 41
    inside = (SAMPLES >= 21) & (SAMPLES <= 41)
    t = np.where(SAMPLES[inside] <= 31, (SAMPLES[inside] - 21) / 10, (SAMPLES[inside] - 31) / 10)
    k = np.where(SAMPLES[inside] <= 31, 2, 3)
    expected = np.array([rotmath.slerp(poses[i], poses[i + 1], s) for i, s in zip(k, t)])
    assert rotmath.angle_between(after[inside], expected).max() <= TOLERANCE + NOISE
    rigs.assert_last_writes_are_what_blender_holds(writes)  # spliced: kept keys, FREE boundary handles


def test_bad_targets_are_skipped_and_bad_options_refused():
    still = rigs.new_empty("Still")
    driven = _keyed_object("XYZ", [1, 11], [START, END_170], "Driven")
    driven.driver_add("rotation_euler", 0)
    report = _rebake([animio.RotationTarget(still), animio.RotationTarget(driven)])
    reasons = {r.label: r.reason for r in report.skipped}
    assert reasons["Still"] == "no rotation keys" and "driver" in reasons["Driven"]
    assert report.summary().startswith("Nothing re-baked")
    for options in [dict(interpolation="CUBIC"), dict(timing="FAST"), dict(step=0), dict(tolerance_deg=0),
                    dict(frame_range=(10, 5))]:
        with pytest.raises(ValueError):
            _rebake([animio.RotationTarget(driven)], **options)


@pytest.fixture
def registered(_scene):
    rotation_doctor.register()
    yield _scene
    rotation_doctor.unregister()


def test_the_operator_rebakes_selected_bones_and_reports(registered):
    rig = rigs.new_armature(["Arm", "Hand"])
    for name in ("Arm", "Hand"):
        rigs.key_rotation(rig.pose.bones[name], "QUATERNION", [1, 61], [START, END_170])
    bpy.ops.object.mode_set(mode="POSE")
    for pose_bone in rig.pose.bones:
        selected = pose_bone.name == "Arm"
        if hasattr(pose_bone, "select"):
            pose_bone.select = selected
        else:
            pose_bone.bone.select = selected
    hand_before = _played(rig.pose.bones["Hand"])
    assert bpy.ops.rotation_doctor.rebake(interpolation="SLERP", adaptive=True) == {"FINISHED"}
    report = LAST_REPORTS["rebake"]
    assert [r.label for r in report.rebaked] == ["Rig / Arm"]
    assert np.abs(_turned_from(_played(rig.pose.bones["Arm"]), START)
                  - 170 * (SAMPLES - 1) / 60).max() <= TOLERANCE + NOISE
    assert rotmath.angle_between(_played(rig.pose.bones["Hand"]), hand_before).max() < 1e-6
    assert "Re-baked 1 target (SLERP, uniform timing, adaptive 0.1°)" in report.summary()
    with pytest.raises(RuntimeError, match="The frame range must not end before it starts, got 30 to 20"):
        bpy.ops.rotation_doctor.rebake(range_mode="CUSTOM", frame_start=30, frame_end=20)
    with pytest.raises(RuntimeError, match="The frame range must start before it ends"):  # a re-bake needs two frames
        bpy.ops.rotation_doctor.rebake(range_mode="CUSTOM", frame_start=20, frame_end=20)


def test_a_frame_range_keeps_an_almost_whole_spin_and_the_keys_outside():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", [1, 11, 21], np.radians([(0, 0, 0), (350, 0, 0), (360, 0, 0)]))
    report = _rebake([animio.RotationTarget(obj)], interpolation="SLERP", adaptive=True, frame_range=(2, 9))
    assert report.rebaked[0].frame_range == (1, 11)  # widened to the keys around the range only
    assert any("spins more than half a turn" in warning for warning in report.warnings)
    assert [(w.code, w.label) for w in report.warnings] == [(Code.TURNS_KEPT, obj.name)]
    played = _played(obj, np.arange(1, 21.01, 0.5))
    assert rotmath.angle_between(played[1:], played[:-1]).sum() == pytest.approx(360, abs=0.5)  # not -10 and back


def test_a_frame_range_widens_to_the_end_when_the_new_path_would_arrive_in_another_turn():
    obj = rigs.new_empty()
    # 0 -> -190 -> -180 about X: SLERP straightens the first interval into +170 degrees the short way,
    # which is -190 in another turn, so the key kept at 21 could not continue from it.
    rigs.key_rotation(obj, "XYZ", [1, 11, 21], np.radians([(0, 0, 0), (-190, 0, 0), (-180, 0, 0)]))
    report = _rebake([animio.RotationTarget(obj)], interpolation="SLERP", adaptive=True, frame_range=(2, 9))
    assert report.rebaked[0].frame_range == (1, 21)
    assert "re-baked to frame 21 instead" in report.warnings[0]
    assert (report.warnings[0].code, report.warnings[0].label) == (Code.WIDENED, obj.name)


def test_a_spin_between_two_identical_poses_keeps_turning():
    """Keys at 0 and 360 degrees are one pose: a path between them alone would stand still."""
    spinner = rigs.new_empty("Spinner")
    rigs.key_rotation(spinner, "XYZ", [1, 41], [(0, 0, 0), (0, 0, 2 * np.pi)])
    samples = np.arange(1, 41.5, 0.5)
    report = rebake.rebake_targets([animio.RotationTarget(spinner)], rebake.RebakeOptions("SLERP", step=1))
    assert report.rebaked and any("half a turn" in warning for warning in report.warnings)
    after = rigs.evaluated_rotations([spinner], samples)[:, 0]
    assert keyplan.cumulative_turn(after)[-1] == pytest.approx(360, abs=1.0)
    steps = rotmath.angle_between(after[:-1], after[1:])
    assert steps.max() < 10  # an even spin (4.5 degrees a half frame), not a jump
    assert report.rebaked[0].keys_before == 2
