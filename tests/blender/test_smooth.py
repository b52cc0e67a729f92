"""Smooth Rotations filters the rotation Blender plays, in every mode: the jitter halves at least, no
pose moves past the cap at any quarter frame or sub-frame, pinned keys stay exactly, and no sign flip,
Euler wrap or turn is added or lost; on one axis its response is scipy's Butterworth filtered both ways
(Blender's own graph.butterworth_smooth printed beside it)."""

import os
from pathlib import Path

import bpy
import numpy as np
import pytest
from scipy import signal

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.curvemath import smoothing
from rotation_doctor.operations import smooth
from rotation_doctor.operations.report import Status

FPS = 24
FRAMES = np.arange(1, 241)
CAP_DEG = 4.0
FLOAT_NOISE_DEG = 2e-3


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 240
    empty_scene.render.fps, empty_scene.render.fps_base = FPS, 1.0
    yield empty_scene


def noisy_motion_near_gimbal_lock(mode, seed):
    """A three-axis motion whose XYZ middle angle passes within half a degree of 90, with 1.5 degrees of
    jitter, stored in `mode` continuous from frame to frame (as a capture is keyed)."""
    rng = np.random.default_rng(seed)
    t = (FRAMES - 1) / FPS
    euler = np.radians(np.stack([60 * np.sin(1.3 * t), 89.5 * np.sin(0.7 * t + 0.3), 120 * t], axis=-1))
    q = rotmath.euler_to_quaternion(euler, "XYZ")
    noise = rng.normal(scale=np.radians(1.5), size=(len(t), 3))
    angle = np.linalg.norm(noise, axis=-1, keepdims=True)
    q = rotmath.quaternion_multiply(np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * noise / angle], -1), q)
    if mode == "QUATERNION":
        return rotmath.quaternion_continuous(q)[0]
    return rotmath.continuous_track(q, mode, None if mode == "AXIS_ANGLE" else np.zeros(3))


def rig_in_every_mode(seed=5):
    rig = rigs.new_armature(rigs.ALL_MODES)
    for index, mode in enumerate(rigs.ALL_MODES):
        rigs.key_rotation(rig.pose.bones[mode], mode, FRAMES, noisy_motion_near_gimbal_lock(mode, seed + index))
    return rig, [animio.RotationTarget(rig, mode) for mode in rigs.ALL_MODES]


def stored_keys(target):
    """(frames (K,), values (K, C)) of the target's rotation keys."""
    keys = animio.read_rotation_keys(target)
    return keys.channels[0].frames.copy(), np.stack([channel.co[:, 1] for channel in keys.channels], axis=-1)


def sign_flips(values):
    return int(np.count_nonzero(np.sum(values[1:] * values[:-1], axis=-1) < 0))


def largest_step(values):
    return float(np.abs(np.diff(values, axis=0)).max())


def test_every_mode_is_smoothed_within_the_cap_with_nothing_flipped_or_wrapped():
    rig, targets = rig_in_every_mode()
    bones = [rig.pose.bones[mode] for mode in rigs.ALL_MODES]
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=24)
    before = rigs.evaluated_rotations(bones, frames)
    keys_before = {target.label: stored_keys(target) for target in targets}
    jitter_before = [smoothing.angular_acceleration_rms(q) for q in rigs.evaluated_rotations(bones, FRAMES).transpose(1, 0, 2)]

    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cutoff_hz=6.0, order=2, cap_deg=CAP_DEG))

    after = rigs.evaluated_rotations(bones, frames)
    measured = rigs.worst_angle_per_rna(before, after)
    jitter_after = [smoothing.angular_acceleration_rms(q) for q in rigs.evaluated_rotations(bones, FRAMES).transpose(1, 0, 2)]
    assert [r.status for r in report.results] == [Status.DONE] * len(targets), report.summary()
    for target, result, worst, jitter, was in zip(targets, report.results, measured, jitter_after, jitter_before):
        frames_before, values_before = keys_before[target.label]
        frames_after, values_after = stored_keys(target)
        assert target.rotation_mode == result.mode
        np.testing.assert_array_equal(frames_after, FRAMES)
        assert worst <= CAP_DEG + FLOAT_NOISE_DEG, target.label
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst, slack=5e-3)
        assert jitter < 0.5 * was, target.label  # the angular acceleration's RMS at least halved
        if target.rotation_mode == "QUATERNION":
            assert sign_flips(values_after) == sign_flips(values_before) == 0
        elif target.rotation_mode == "AXIS_ANGLE":  # the same turns, the axis kept steady
            assert np.abs(values_after[:, 0] - values_before[:, 0]).max() < np.radians(CAP_DEG + 1)
            assert largest_step(values_after) <= largest_step(values_before) + 1e-6
        else:  # no new Euler wrap or branch flip (near lock X and Z trade angle quickly, as the original's do)
            order = target.rotation_mode
            assert len(rotmath.euler_discontinuities(values_after, order).index) == len(
                rotmath.euler_discontinuities(values_before, order).index), target.label
            assert largest_step(values_after) < np.pi, target.label
    assert "Smoothed 8 targets (6 Hz, order 2, cap 4°)" in report.summary()


def jittery_euler_rig(seed=3):
    """A bone in each Euler order, keyed on every frame with a slow swing far from gimbal lock and 0.7 degrees
    of jitter, as a motion capture is."""
    orders = sorted(rotmath.EULER_ORDERS)
    rig = rigs.new_armature(orders)
    rng = np.random.default_rng(seed)
    t = (FRAMES - 1) / FPS
    for order in orders:
        swing = np.radians(40.0) * np.sin(rng.uniform(0.3, 1.2, 3) * t[:, None] + rng.uniform(0, 6, 3))
        values = swing + rng.normal(scale=np.radians(0.7), size=swing.shape)
        rigs.key_rotation(rig.pose.bones[order], order, FRAMES, values)
    return rig, [animio.RotationTarget(rig, order) for order in orders]


def test_euler_curves_rewritten_on_their_frames_are_measured_only_where_they_may_stray_as_blender_plays_them():
    """Smooth's own measurement of Euler curves keyed on the frames they had, with the same handle times
    (``played.compare_bounded``): a segment whose control points differ so little that its turn from the
    original is bounded within the cap and the deviation at the keys is not sampled; the worst is what
    sampling every segment gives, and no less than what Blender plays at any quarter or sub-frame."""
    rig, targets = jittery_euler_rig()
    bones = [target.rna for target in targets]
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=7, random_count=400)
    before = rigs.evaluated_rotations(bones, frames)
    motions = [smooth._sampled_before(target, animio.RotationSource(target), bpy.context.scene) for target in targets]

    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cutoff_hz=6.0, order=2, cap_deg=CAP_DEG))

    assert len(report.smoothed) == len(targets), report.summary()
    played_worst = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations(bones, frames))
    for target, motion, worst in zip(targets, motions, played_worst):
        held = animio.RotationSource(target).keys.channels  # (what Blender holds, read back)
        bounded_envelope, bounded_frames = motion.compare_bounded(held, CAP_DEG)
        full_envelope, full_frames = motion.compare(held)
        assert len(bounded_frames) < 0.8 * len(full_frames), target.label  # (fewer samples)
        assert abs(bounded_envelope.max() - full_envelope.max()) < 1e-9, target.label  # (the same worst)
        # (sampled every eighth frame, a parabola missed up to 0.01° of what Blender plays just before a key,
        # where the jitter bends the curves: the highest peaks are sampled finer, and no slack is given here)
        rigs.assert_reported_worst_is_honest(bounded_envelope.max(), worst)


def test_pinned_frames_keep_their_keys_exactly_and_are_met_without_a_kink():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", FRAMES, noisy_motion_near_gimbal_lock("XYZ", 11))
    target = animio.RotationTarget(obj)
    _, values_before = stored_keys(target)
    pins = (1.0, 60.0, 61.0, 130.0, 240.0)
    near = np.array([129.5, 129.75, 130.25, 130.5, 121.0, 122.0, 123.0, 137.0, 138.0, 139.0])
    before = rigs.evaluated_rotations([obj], near)

    report = smooth.smooth_targets([target], smooth.SmoothOptions(cutoff_hz=4.0, cap_deg=CAP_DEG, pinned=pins))

    frames_after, values_after = stored_keys(target)
    at_pins = np.searchsorted(FRAMES, pins)
    np.testing.assert_array_equal(values_after[at_pins], values_before[at_pins])
    assert report.results[0].pinned_keys == len(pins)
    # Met flat: the motion leaves the original's gradually (the blend's weight has no slope at a pin)
    moved = rotmath.angle_between(before, rigs.evaluated_rotations([obj], near))[:, 0]
    away = moved[4:].max()  # 7 to 9 frames away, smoothed in full
    assert away > 0.2 and np.all(moved[:4] <= 0.2 * away), moved


def test_a_frame_range_keeps_every_key_outside_it():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "QUATERNION", FRAMES, noisy_motion_near_gimbal_lock("QUATERNION", 2))
    target = animio.RotationTarget(obj)
    frames_before, values_before = stored_keys(target)
    outside = (frames_before < 80) | (frames_before > 160)

    report = smooth.smooth_targets([target], smooth.SmoothOptions(cutoff_hz=6.0, cap_deg=CAP_DEG,
                                                                  frame_range=(80.0, 160.0)))

    frames_after, values_after = stored_keys(target)
    np.testing.assert_array_equal(frames_after, frames_before)
    np.testing.assert_array_equal(values_after[outside | (frames_after == 80) | (frames_after == 160)],
                                  values_before[outside | (frames_before == 80) | (frames_before == 160)])
    assert np.abs(values_after[~outside] - values_before[~outside]).max() > 1e-3
    assert report.results[0].frame_range == (80.0, 160.0)


def test_a_turn_already_under_way_at_the_first_and_last_key_is_smoothed_without_an_ease_at_the_ends():
    """Quarter turns at a steady pace, LINEAR, from the first key to the last (as glTF's AnimatedTriangle
    plays): Blender would flatten auto-clamped handles at the curve's ends (an ease over the first and last
    frame, 2.3 degrees behind the turn at 24 fps: past a 2-degree cap, and the target was put back); the
    ends keep the pace instead, and the cap holds as Blender plays it."""
    obj = rigs.new_empty()
    quarter_turns = [(np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)) for a in np.radians([0, 90, 180, 270, 360])]
    rigs.key_rotation(obj, "QUATERNION", [1, 7, 13, 19, 25], quarter_turns)
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj), "QUATERNION"):
        for key in fcurve.keyframe_points:
            key.interpolation = "LINEAR"
    frames = rigs.check_frames(range(1, 26), 1, 25, seed=4)
    before = rigs.evaluated_rotations([obj], frames)

    result, = smooth.smooth_targets([animio.RotationTarget(obj)], smooth.SmoothOptions(cap_deg=2.0)).results

    worst = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations([obj], frames))[0]
    assert result.status is Status.DONE, result.reason
    assert worst <= 2.0 and result.keys_after == 25
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst, slack=5e-3)


@pytest.mark.parametrize("passes", [smooth.MAX_CAP_PASSES, 2])
def test_where_the_curves_stray_past_the_cap_between_frames_it_smooths_again_or_puts_back_as_it_was(passes,
                                                                                                  monkeypatch):
    """A cutoff near half the frame rate at order 4: Blender's curves between the keys stray past a 1 degree
    cap on every target; those are smoothed again within a tighter cap, and any that still strays when the
    passes run out (one more pass only, here: some do) is put back as it was, skipped with the reason; every
    other holds the cap as Blender plays it."""
    monkeypatch.setattr(smooth, "MAX_CAP_PASSES", passes)
    rig, targets = rig_in_every_mode()
    bones = [rig.pose.bones[mode] for mode in rigs.ALL_MODES]
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=25)
    before = rigs.evaluated_rotations(bones, frames)
    keys_before = {target.label: stored_keys(target) for target in targets}

    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cutoff_hz=11.0, order=4, cap_deg=1.0))

    measured = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations(bones, frames))
    skipped = [r for r in report.results if r.status is Status.SKIPPED]
    assert (len(skipped) > 0) == (passes == 2), report.summary()
    assert all("past the cap of 1°: left as it was; raise the cap or the cutoff" in r.reason for r in skipped)
    for target, result, worst in zip(targets, report.results, measured):
        if result.status is Status.SKIPPED:
            assert worst == 0.0
            np.testing.assert_array_equal(stored_keys(target)[1], keys_before[target.label][1])
        else:
            assert result.status is Status.DONE and worst <= 1.0 + FLOAT_NOISE_DEG, target.label
            rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst, slack=5e-3)


def test_bad_options_and_bad_targets_leave_the_file_unchanged():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "XYZ", FRAMES[:5], noisy_motion_near_gimbal_lock("XYZ", 1)[:5])
    target = animio.RotationTarget(obj)
    with pytest.raises(ValueError, match="half the frame rate"):
        smooth.smooth_targets([target], smooth.SmoothOptions(cutoff_hz=12.0))
    with pytest.raises(ValueError, match="smaller than the cap"):
        smooth.smooth_targets([target], smooth.SmoothOptions(keys="SIMPLIFY", cap_deg=0.1, tolerance_deg=0.1))
    frames, values = stored_keys(target)

    report = smooth.smooth_targets([target], smooth.SmoothOptions(order=4))

    assert report.results[0].status is Status.SKIPPED and "too few to smooth" in report.results[0].reason
    np.testing.assert_array_equal(stored_keys(target)[1], values)


def test_simplify_after_smoothing_keeps_the_pins_and_the_cap():
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "QUATERNION", FRAMES, noisy_motion_near_gimbal_lock("QUATERNION", 8))
    target = animio.RotationTarget(obj)
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=3)
    before = rigs.evaluated_rotations([obj], frames)
    _, values_before = stored_keys(target)

    report = smooth.smooth_targets([target], smooth.SmoothOptions(cutoff_hz=3.0, cap_deg=8.0, pinned=(100.0,),
                                                                  keys="SIMPLIFY", tolerance_deg=0.2))

    frames_after, values_after = stored_keys(target)
    result = report.results[0]
    assert result.keys_after == len(frames_after) < len(FRAMES) / 2
    assert 100.0 in frames_after
    np.testing.assert_array_equal(values_after[frames_after == 100.0], values_before[FRAMES == 100])
    worst = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations([obj], frames))[0]
    assert worst <= 8.0 + FLOAT_NOISE_DEG
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst, slack=5e-3)


def select_keys_at(target, frames):
    """Select the target's rotation keys at `frames` (every channel) and no other."""
    for fcurve in animio.rotation_fcurves(target):
        for point in fcurve.keyframe_points:
            point.select_control_point = point.co[0] in frames


def test_the_operator_keeps_the_selected_keys_and_says_what_it_did(registered):
    rig, targets = rig_in_every_mode(seed=9)
    contacts = (40.0, 41.0, 200.0)
    for target in targets:
        select_keys_at(target, contacts)
    before = {target.label: stored_keys(target)[1] for target in targets}

    result = bpy.ops.rotation_doctor.smooth(scope="ALL", cutoff=5.0, order=3, cap=CAP_DEG, keep_selected=True)

    assert result == {"FINISHED"}
    from rotation_doctor.settings import last_reports
    report = last_reports.LAST_REPORTS["smooth"]
    assert len(report.smoothed) == len(targets)
    for target in targets:
        frames, values = stored_keys(target)
        at = np.isin(frames, contacts)
        np.testing.assert_array_equal(values[at], before[target.label][np.isin(FRAMES, contacts)])
        assert not np.array_equal(values, before[target.label])
    assert report.worst.worst_deviation_deg <= CAP_DEG
    lines = [line.text for line in bpy.context.scene.rotation_doctor.result_smooth.lines]
    assert lines[0] == "Smoothed 8 targets, 1,920 keyed frames" and lines[2].startswith("Moved up to")


def two_jittery_takes():
    """An empty with two takes of jittery motion: "Dancer|Walk" unused (as an FBX importer leaves a take),
    "Dancer|Run" assigned."""
    obj = rigs.new_empty("Dancer")
    for index, name in enumerate(("Dancer|Walk", "Dancer|Run")):
        if index:
            obj.animation_data.action.use_fake_user = True
            obj.animation_data.action = None
        rigs.key_rotation(obj, "XYZ", FRAMES, noisy_motion_near_gimbal_lock("XYZ", 20 + index))
        obj.animation_data.action.name = name
    return obj


def take_values(obj, name):
    with animio.action_compat.action_assigned(obj, bpy.data.actions[name], None):
        return stored_keys(animio.RotationTarget(obj))[1]


@pytest.mark.parametrize("all_takes", [False, True])
def test_all_takes_smooths_every_take_and_without_it_says_how_many_it_left_alone(all_takes, registered):
    obj = two_jittery_takes()
    walk_before = take_values(obj, "Dancer|Walk")

    result = bpy.ops.rotation_doctor.smooth(scope="ALL", cutoff=4.0, cap=CAP_DEG, all_takes=all_takes)

    assert result == {"FINISHED"}
    from rotation_doctor.settings import last_reports
    report = last_reports.LAST_REPORTS["smooth"]
    assert obj.animation_data.action.name == "Dancer|Run"  # the active action is put back
    assert [r.action for r in report.smoothed] == ([None, "Dancer|Walk"] if all_takes else [None])
    assert all(r.worst_deviation_deg <= CAP_DEG for r in report.smoothed)
    walk_changed = not np.array_equal(take_values(obj, "Dancer|Walk"), walk_before)
    assert walk_changed == all_takes
    assert (len(report.takes_left_alone) == 1) != all_takes
    if not all_takes:
        assert "1 take left alone" in report.summary()


def test_clean_up_smooths_only_when_asked_in_one_report(tmp_path, registered):
    rig, targets = rig_in_every_mode(seed=12)
    # (jittery every frame: without smoothing no key can go)
    assert bpy.ops.rotation_doctor.clean_up(scope="ALL", tolerance=0.2) == {"CANCELLED"}
    from rotation_doctor.settings import last_reports
    assert not last_reports.LAST_REPORTS["clean_up"].has_step("smooth")

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = FPS
    rig, targets = rig_in_every_mode(seed=12)
    assert bpy.ops.rotation_doctor.clean_up(scope="ALL", tolerance=0.2, smooth=True, smooth_cutoff=4.0,
                                            smooth_cap=CAP_DEG) == {"FINISHED"}
    report = last_reports.LAST_REPORTS["clean_up"]
    assert [name for name, _ in report.steps] == ["flips", "euler", "smooth", "simplify"]
    assert len(report.step("smooth").smoothed) == len(targets)
    assert "Smoothed 8 targets" in report.summary()
    assert all(result.keys_after < len(FRAMES) for result in report.step("simplify").simplified)


def test_the_command_line_smooths_a_file_with_pinned_frames(tmp_path):
    import json
    from rotation_doctor.cli import batch

    obj = rigs.new_empty()
    rigs.key_rotation(obj, "ZXY", FRAMES, noisy_motion_near_gimbal_lock("ZXY", 4))
    _, values_before = stored_keys(animio.RotationTarget(obj))
    path, out, report_path = tmp_path / "take.blend", tmp_path / "out.blend", tmp_path / "report.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))

    assert batch.main(["smooth", str(path), "--cutoff", "6", "--order", "2", "--cap", "3", "--pin-frames", "10", "120",
                       "-o", str(out), "--json", str(report_path), "--quiet"]) == 0

    entry = json.loads(report_path.read_text())["files"][0]["targets"][0]
    assert entry["status"] == "smoothed" and entry["pinned_keys"] == 2 and entry["worst_deviation_deg"] <= 3.0
    assert entry["jitter_after_deg"] < 0.5 * entry["jitter_before_deg"]
    bpy.ops.wm.open_mainfile(filepath=str(out))
    _, values = stored_keys(animio.RotationTarget(bpy.data.objects["Empty"]))
    np.testing.assert_array_equal(values[[9, 119]], values_before[[9, 119]])
    assert batch.main(["smooth", str(path), "--cutoff", "13", "-o", str(out), "--quiet"]) == 2  # above Nyquist


# --- the response on one axis, beside scipy's and Blender's own Butterworth ------------------------------

SWEEP_FPS, SWEEP_CUTOFF, SWEEP_ORDER = 30, 6.0, 2
SWEEP_HZ = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0)
SWEEP_FRAMES = np.arange(1, 301)


def sine_gain_db(values, hz, inside=slice(60, 240)):
    """The amplitude, in dB of `SWEEP_AMPLITUDE`, of the sine at `hz` in `values` (radians) on SWEEP_FRAMES,
    fitted on the middle frames (away from the ends)."""
    t = (SWEEP_FRAMES[inside] - 1) / SWEEP_FPS
    basis = np.stack([np.sin(2 * np.pi * hz * t), np.cos(2 * np.pi * hz * t), np.ones_like(t)], axis=1)
    (s, c, _), *_ = np.linalg.lstsq(basis, values[inside], rcond=None)
    return 20 * np.log10(np.hypot(s, c) / SWEEP_AMPLITUDE)


SWEEP_AMPLITUDE = np.radians(10.0)


def blender_butterworth_smooth(objects, cutoff, order):
    """Blender's own graph.butterworth_smooth on every rotation curve of `objects` (a Graph Editor area)."""
    rigs.run_graph_operator(objects, "butterworth_smooth", cutoff_frequency=cutoff, filter_order=order, blend=1.0,
                            blend_in_out=0)


def test_on_one_axis_the_response_is_scipys_butterworth_both_ways(capsys):
    bpy.context.scene.render.fps = SWEEP_FPS
    t = (SWEEP_FRAMES - 1) / SWEEP_FPS
    signals = {hz: 0.4 + SWEEP_AMPLITUDE * np.sin(2 * np.pi * hz * t) for hz in SWEEP_HZ}
    ours, theirs = [], []
    for hz, z in signals.items():
        for copies, name in ((ours, "Smooth"), (theirs, "Blender")):
            obj = rigs.new_empty(f"{name} {hz:g} Hz")
            rigs.key_rotation(obj, "XYZ", SWEEP_FRAMES, np.stack([0 * z, 0 * z, z], axis=1))
            copies.append(obj)

    report = smooth.smooth_targets([animio.RotationTarget(obj) for obj in ours],
                                   smooth.SmoothOptions(cutoff_hz=SWEEP_CUTOFF, order=SWEEP_ORDER, cap_deg=90.0))
    blender_butterworth_smooth(theirs, SWEEP_CUTOFF, SWEEP_ORDER)

    assert len(report.smoothed) == len(SWEEP_HZ)
    sos = signal.butter(SWEEP_ORDER, SWEEP_CUTOFF, fs=SWEEP_FPS, output="sos")
    rows = []
    for hz, mine, blenders in zip(SWEEP_HZ, ours, theirs):
        expected = sine_gain_db(signal.sosfiltfilt(sos, signals[hz]), hz)
        got = sine_gain_db(stored_keys(animio.RotationTarget(mine))[1][:, 2], hz)
        blender = sine_gain_db(stored_keys(animio.RotationTarget(blenders))[1][:, 2], hz)
        rows.append((hz, expected, got, blender))
        assert abs(got - expected) <= (0.5 if hz <= SWEEP_CUTOFF else 1.0), (hz, got, expected)
    with capsys.disabled():
        print(f"\nResponse at {SWEEP_CUTOFF:g} Hz cutoff, order {SWEEP_ORDER}, {SWEEP_FPS} fps (dB):")
        print("   Hz   scipy butter+filtfilt   smooth   graph.butterworth_smooth")
        for hz, expected, got, blender in rows:
            print(f"{hz:5g}   {expected:21.2f}   {got:6.2f}   {blender:24.2f}")


# --- motion capture: CMU 01_01 (31 bones, 2,752 frames at 120 fps) with seeded jitter -------------------

SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")) / "data"
MOCAP_NOISE_DEG = 0.7


def noisy_mocap(seed=1):
    """01_01.bvh imported (its own Euler orders, the scene at its 120 fps), every bone's rotation jittered
    by MOCAP_NOISE_DEG (a random turn per frame), written back continuous with its keys."""
    bpy.ops.import_anim.bvh(filepath=str(SHARED_DATA / "01_01.bvh"), rotate_mode="NATIVE", update_scene_fps=True)
    rig = bpy.context.view_layer.objects.active
    rng = np.random.default_rng(seed)
    targets = list(animio.targets_with_rotation_animation([rig]))
    for target in targets:
        frames, values = stored_keys(target)
        mode = target.rotation_mode
        noise = rng.normal(scale=np.radians(MOCAP_NOISE_DEG), size=(len(frames), 3))
        angle = np.linalg.norm(noise, axis=-1, keepdims=True)
        turn = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * noise / angle], axis=-1)
        q = rotmath.quaternion_multiply(turn, rotmath.to_quaternion(values, mode))
        animio.write_rotation(target, mode, frames, smoothing.values_near(q, values, mode), remove_other_modes=False)
    return rig, targets


def test_noisy_motion_capture_loses_its_jitter_within_the_cap_with_its_pins():
    rig, targets = noisy_mocap()
    assert bpy.context.scene.render.fps == 120 and len(targets) == 31, len(targets)
    rnas = [target.rna for target in targets]
    keyed = stored_keys(targets[0])[0]
    frames = rigs.check_frames(keyed, keyed[0], keyed[-1], seed=1, random_count=400)
    before = rigs.evaluated_rotations(rnas, frames)
    at_frames = rigs.evaluated_rotations(rnas, keyed)
    keys_before = {target.label: stored_keys(target)[1] for target in targets}
    pins = (500.0, 1200.0, 1201.0, 2000.0)

    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cutoff_hz=6.0, order=2, cap_deg=3.0, pinned=pins))

    assert len(report.smoothed) == 31, report.summary()
    measured = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations(rnas, frames))
    after = rigs.evaluated_rotations(rnas, keyed)
    for column, (target, result) in enumerate(zip(targets, report.results)):
        assert measured[column] <= 3.0 + FLOAT_NOISE_DEG, target.label  # the cap, at every quarter frame
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, measured[column], slack=5e-3)
        # (each bone's jitter at least a third less; the rig's, below, at least half)
        jitter_before = smoothing.angular_acceleration_rms(at_frames[:, column])
        assert smoothing.angular_acceleration_rms(after[:, column]) < 2 / 3 * jitter_before, target.label
        values_before, values = keys_before[target.label], stored_keys(target)[1]
        at_pins = np.isin(keyed, pins)
        np.testing.assert_array_equal(values[at_pins], values_before[at_pins])
        order = target.rotation_mode
        assert len(rotmath.euler_discontinuities(values, order, keyed).index) <= len(
            rotmath.euler_discontinuities(values_before, order, keyed).index), target.label
    ratio = smoothing.angular_acceleration_rms(after) / smoothing.angular_acceleration_rms(at_frames)
    print(f"01_01 with {MOCAP_NOISE_DEG}° jitter: angular acceleration RMS x{ratio:.3f}, worst "
          f"{report.worst.worst_deviation_deg:.3f}° (cap 3°)")
    assert ratio < 0.5


def test_the_report_is_never_below_what_blender_plays_at_a_peak_the_keys_bend():
    """On a jittery rig at 24 fps every target's reported worst is at least what Blender plays at any quarter or
    random sub-frame (a parabola through samples every eighth frame missed 0.0102° of 1.6353° on the XZY bone)."""
    rig, targets = jittery_euler_rig()
    bones = [target.rna for target in targets]
    frames = rigs.check_frames(FRAMES, FRAMES[0], FRAMES[-1], seed=7, random_count=400)
    before = rigs.evaluated_rotations(bones, frames)

    report = smooth.smooth_targets(targets, smooth.SmoothOptions(cutoff_hz=6.0, order=2, cap_deg=CAP_DEG))

    played_worst = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations(bones, frames))
    for result, worst in zip(report.results, played_worst):
        rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, worst)
