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
from rotation_doctor import animio, rotmath
from rotation_doctor.operations import conversion, fixes, played, rebake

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


_played = rigs.evaluated_rotations
_worst = rigs.worst_angle_per_rna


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


# --- Shared actions -------------------------------------------------------------------------------

SLOTTED = "layers" in bpy.types.Action.bl_rna.properties


def _curves_of(obj):
    container = animio.action_compat.channel_container(obj)
    return {(fc.data_path, fc.array_index): animio.read_fcurve_keys(fc).co.copy() for fc in container.fcurves}


def test_an_object_that_plays_the_same_action_in_another_mode_is_never_changed_behind_its_back():
    a, b = rigs.new_empty("A"), rigs.new_empty("B")
    rng = np.random.default_rng(11)
    rigs.key_rotation(a, "QUATERNION", [1, 11, 21], rigs.random_smooth_values("QUATERNION", 3, rng))
    rigs.share_action(a, b)
    rigs.key_rotation(b, "XYZ", [1, 11, 21], rigs.random_smooth_values("XYZ", 3, rng))  # into the same action
    check = rigs.check_frames([1, 11, 21], *SCENE)
    before, curves = _played([a, b], check), _curves_of(a)

    report = conversion.convert_targets([animio.RotationTarget(a)], conversion.ConversionOptions("XYZ"))

    assert not report.converted and "B (XYZ)" in report.skipped[0].reason
    assert "Make Single User" in report.skipped[0].reason
    assert (a.rotation_mode, b.rotation_mode) == ("QUATERNION", "XYZ")
    assert _worst(before, _played([a, b], check)).max() == 0.0
    after = _curves_of(a)
    assert after.keys() == curves.keys() and all((after[k] == curves[k]).all() for k in curves)


def test_an_object_that_plays_the_same_curves_in_the_same_mode_is_converted_with_it_and_named():
    a, b = rigs.new_empty("A"), rigs.new_empty("B")
    rigs.key_rotation(a, "QUATERNION", [1, 11, 21],
                      rigs.random_smooth_values("QUATERNION", 3, np.random.default_rng(12)))
    rigs.share_action(a, b)
    b.rotation_mode = "QUATERNION"
    check = rigs.check_frames([1, 11, 21], *SCENE)
    before = _played([a, b], check)

    report = conversion.convert_targets([animio.RotationTarget(a)], conversion.ConversionOptions("XYZ"))

    assert (a.rotation_mode, b.rotation_mode) == ("XYZ", "XYZ")  # B would have stopped in QUATERNION
    assert any("B plays the same curves as A" in w and "not selected" in w for w in report.warnings)
    measured = _worst(before, _played([a, b], check))
    assert measured.max() <= 0.1 + 1e-3
    rigs.assert_reported_worst_is_honest(report.converted[0].worst_deviation_deg, measured.max())


@pytest.mark.parametrize("other_mode", ["QUATERNION", "XYZ"])
def test_fixing_flips_names_what_else_it_changed(other_mode):
    a, b = rigs.new_empty("A"), rigs.new_empty("B")
    q = rigs.random_smooth_values("QUATERNION", 4, np.random.default_rng(13))
    q[2:] *= -1.0  # a sign flip between the second and third key
    rigs.key_rotation(a, "QUATERNION", [1, 11, 21, 31], q)
    rigs.share_action(a, b)
    b.rotation_mode = other_mode
    rigs.key_rotation(b, "XYZ", [1, 31], [(0, 0, 0), (1, 0, 0)]) if other_mode == "XYZ" else None
    rigs.share_action(a, b)
    check = rigs.check_frames([1, 11, 21, 31], *SCENE)
    before = _played([a, b], check)

    report = fixes.fix_quaternion_flips([animio.RotationTarget(a)])

    assert report.fixed and report.fixed[0].label == "A"
    moved = _worst(before, _played([a, b], check))
    assert moved[0] > 1.0  # the in-betweens around the flip now take the short way
    if other_mode == "QUATERNION":  # B plays the same curves: it changed with A, and the report says so
        assert any("B plays the same curves as A" in w for w in report.warnings)
        assert [r.label for r in report.fixed] == ["A", "B"]
        rigs.assert_reported_worst_is_honest(report.fixed[1].worst_deviation_deg, moved[1])
    else:  # B plays the Euler curves, which the fix does not touch
        assert moved[1] == 0.0 and [r.label for r in report.fixed] == ["A"]
    rigs.assert_reported_worst_is_honest(report.fixed[0].worst_deviation_deg, moved[0])


# --- NLA stacks -----------------------------------------------------------------------------------

def _nla_object(blend_types, active_blend, mode="QUATERNION", seed=21):
    """An object whose rotation is played by NLA strips (one track each, blend types as given) under
    an active action blending as `active_blend`."""
    obj = rigs.new_empty("Stacked")
    rng = np.random.default_rng(seed)
    strips = []
    for index, blend in enumerate(blend_types):
        rigs.key_rotation(obj, mode, [1, 20, 40], rigs.random_smooth_values(mode, 3, rng))
        action = obj.animation_data.action
        action.name = f"Take{index}"
        track = obj.animation_data.nla_tracks.new()
        strip = track.strips.new(action.name, 1, action)
        strip.blend_type = blend
        strips.append(strip)
        obj.animation_data.action = None
    rigs.key_rotation(obj, mode, [1, 20, 40], rigs.random_smooth_values(mode, 3, rng))
    obj.animation_data.action_blend_type = active_blend
    return obj, strips


@pytest.mark.parametrize("blend_types, active_blend, mode", [
    (("REPLACE", "ADD"), "COMBINE", "QUATERNION"),
    (("REPLACE",), "MULTIPLY", "XYZ"),
])
def test_an_nla_stack_that_mixes_the_rotation_is_refused_and_left_as_it_is(blend_types, active_blend, mode):
    obj, _ = _nla_object(blend_types, active_blend, mode)
    check = rigs.check_frames([1, 20, 40], *SCENE)
    before = _played([obj], check)
    to_mode = "XYZ" if mode == "QUATERNION" else "QUATERNION"

    report = conversion.convert_targets([animio.RotationTarget(obj)], conversion.ConversionOptions(to_mode))

    assert not report.converted
    assert "mixes its rotation" in report.skipped[0].reason and "Bake Action" in report.skipped[0].reason
    assert obj.rotation_mode == mode
    assert _worst(before, _played([obj], check))[0] == 0.0


def test_replace_strips_at_full_influence_are_converted_and_what_the_nla_plays_is_measured():
    obj, strips = _nla_object(("REPLACE", "REPLACE"), "REPLACE")
    strips[1].frame_start, strips[1].frame_end = 15.0, 33.0  # the top strip plays part of the time
    strips[1].scale = 0.45  # and faster than its action
    obj.animation_data.action = None  # the strips alone play
    check = rigs.check_frames([1, 15, 20, 33, 40], *SCENE)
    before = _played([obj], check)

    report = conversion.convert_targets([animio.RotationTarget(obj)],
                                        conversion.ConversionOptions("ZXY", "ADAPTIVE", tolerance_deg=0.1))

    assert obj.rotation_mode == "ZXY"
    # the strips' actions, and the action that was active, now unused but made for it: every take
    assert sorted(r.action for r in report.converted) == ["StackedAction", "Take0", "Take1"]
    measured = _worst(before, _played([obj], check))[0]
    assert measured <= 0.1 + 1e-3
    assert report.worst.worst_deviation_deg >= measured - 2e-3


# --- All or nothing -------------------------------------------------------------------------------

def _every_curve(obj):
    """(action, data_path, index) -> (co, handles, types, extrapolation) of every action the object plays."""
    actions = [(obj.animation_data.action, animio.action_compat.active_slot(obj))]
    actions += animio.action_compat.nla_actions(obj)
    found = {}
    for action, slot in actions:
        with animio.action_compat.action_assigned(obj, action, slot):
            for fcurve in animio.action_compat.fcurves_of(obj):
                keys = animio.read_fcurve_keys(fcurve)
                found[(action.name, fcurve.data_path, fcurve.array_index)] = (
                    keys.co.tobytes(), keys.handle_left.tobytes(), keys.handle_right.tobytes(),
                    keys.interpolation.tobytes(), keys.handle_left_type.tobytes(), fcurve.extrapolation)
    return found


def test_a_target_whose_last_write_is_refused_is_put_back_whole(monkeypatch):
    # Its NLA action converts fine, then the active action's write is refused (a surprise: everything
    # was checked): nothing of the target may stay converted.
    obj, _ = _nla_object(("REPLACE",), "REPLACE")
    active = obj.animation_data.action
    before = _every_curve(obj)
    real_write = animio.write_rotation_channels

    def refuse_the_active_action(target, *args, **kwargs):
        if animio.action_compat.action_of(target.owner) == active:
            raise animio.InvalidKeysError("refused here for the test")
        return real_write(target, *args, **kwargs)

    monkeypatch.setattr(animio, "write_rotation_channels", refuse_the_active_action)
    report = conversion.convert_targets([animio.RotationTarget(obj)], conversion.ConversionOptions("XYZ"))
    monkeypatch.undo()

    assert not report.converted
    assert "refused here for the test" in report.skipped[0].reason
    assert "nothing of it was changed" in report.skipped[0].reason
    assert obj.rotation_mode == "QUATERNION" and obj.animation_data.action == active
    assert _every_curve(obj) == before


def test_a_batch_whose_write_is_refused_after_it_wrote_is_put_back_whole(monkeypatch):
    # Two targets keyed on the same frames re-bake as one batch, one block write; a refusal that comes
    # once the block is written (a surprise) must leave neither changed.
    rng = np.random.default_rng(8)
    objects = [rigs.new_empty(name) for name in ("First", "Second")]
    for obj in objects:
        rigs.key_rotation(obj, "XYZ", [1, 10, 20, 30], rigs.random_smooth_values("XYZ", 4, rng, step_deg=40.0))
    before = [_every_curve(obj) for obj in objects]
    real_write = animio.write_rotation_block

    def refuse_once_written(*args, **kwargs):
        real_write(*args, **kwargs)
        raise animio.InvalidKeysError("refused here for the test")

    monkeypatch.setattr(animio, "write_rotation_block", refuse_once_written)
    report = rebake.rebake_targets([animio.RotationTarget(obj) for obj in objects], rebake.RebakeOptions("SLERP"))
    monkeypatch.undo()

    assert not report.rebaked and len(report.skipped) == 2
    assert all("nothing of it was changed" in result.reason for result in report.skipped)
    assert [_every_curve(obj) for obj in objects] == before


# --- Several takes --------------------------------------------------------------------------------

def test_converting_an_object_converts_every_take_an_fbx_file_gave_it(tmp_path):
    import addon_utils
    from test_takes import TAKES, export_three_takes

    addon_utils.enable("io_scene_fbx", default_set=False)
    path = tmp_path / "three_takes.fbx"
    export_three_takes(path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_scene_fbx", default_set=False)
    assert bpy.ops.import_scene.fbx(filepath=str(path)) == {"FINISHED"}
    dancer = bpy.data.objects["Dancer"]
    paths = [animio.RotationTarget(dancer).data_path(prop) for prop in animio.ROTATION_PROPERTIES]
    takes = animio.action_compat.takes_of(dancer, paths)
    assert len(takes) == len(TAKES) == len(bpy.data.actions)
    check = rigs.check_frames([1, 11], 1, 11)

    def played_by_each_take():
        played = []
        for take in takes:
            with animio.action_compat.action_assigned(dancer, take.action, take.slot):
                played.append(_played([dancer], check)[:, 0])
        return np.stack(played, axis=1)

    before = played_by_each_take()

    report = conversion.convert_targets([animio.RotationTarget(dancer)],
                                        conversion.ConversionOptions("QUATERNION", "ADAPTIVE"))

    assert dancer.rotation_mode == "QUATERNION"
    assert len(report.converted) == len(TAKES)  # the assigned one and the two the importer left unused
    measured = _worst(before, played_by_each_take())
    assert measured.max() <= 0.1 + 1e-3
    assert report.worst.worst_deviation_deg >= measured.max() - 2e-3
    for take in takes:  # each take now plays in the new mode: its curves are quaternion curves
        with animio.action_compat.action_assigned(dancer, take.action, take.slot):
            assert {fc.data_path for fc in animio.action_compat.fcurves_of(dancer)} >= {"rotation_quaternion"}
            assert "rotation_euler" not in {fc.data_path for fc in animio.action_compat.fcurves_of(dancer)}


def test_keeping_a_conversion_to_the_active_action_leaves_the_other_takes_alone():
    obj = rigs.new_empty("Dancer")
    rigs.key_rotation(obj, "XYZ", [1, 11], [(0, 0, 0), (0, 0, 1)])
    other = obj.animation_data.action
    other.name, other.use_fake_user = "Dancer|Run", True
    obj.animation_data.action = None
    rigs.key_rotation(obj, "XYZ", [1, 11], [(0, 0, 0), (1, 0, 0)])
    report = conversion.convert_targets([animio.RotationTarget(obj)],
                                        conversion.ConversionOptions("QUATERNION", all_takes=False))
    assert [r.action for r in report.converted] == [None]
    take = next(t for t in animio.action_compat.takes_of(obj, ["rotation_euler"]) if t.action == other)
    with animio.action_compat.action_assigned(obj, take.action, take.slot):
        assert {fc.data_path for fc in animio.action_compat.fcurves_of(obj)} == {"rotation_euler"}


def test_a_rebake_says_how_far_linear_extrapolation_now_plays_outside_the_keys(_scene):
    _scene.frame_start, _scene.frame_end = 0, 60
    obj = rigs.new_empty()
    rigs.key_rotation(obj, "QUATERNION", [10, 20, 30, 40],
                      rigs.random_smooth_values("QUATERNION", 4, np.random.default_rng(31), step_deg=40))
    for fcurve in animio.rotation_fcurves(animio.RotationTarget(obj)):
        fcurve.extrapolation = 'LINEAR'
    outside = np.concatenate([np.arange(0, 10, 0.5), np.arange(40.5, 60.01, 0.5)])
    before = _played([obj], outside)

    report = rebake.rebake_targets([animio.RotationTarget(obj)], rebake.RebakeOptions("SLERP", adaptive=True))

    moved = _worst(before, _played([obj], outside))[0]
    warning = next((w for w in report.warnings if "extrapolate linearly" in w), None)
    if moved > 1e-3:
        assert warning is not None
        said = float(warning.split("up to ")[1].split("°")[0])
        assert said >= moved - 2e-3
    else:
        assert warning is None


def test_an_object_that_plays_the_action_in_an_nla_strip_is_converted_with_it_and_measured_through_blender():
    a, b = rigs.new_empty("A"), rigs.new_empty("B")
    rigs.key_rotation(a, "QUATERNION", [1, 20, 40],
                      rigs.random_smooth_values("QUATERNION", 3, np.random.default_rng(41)))
    action = a.animation_data.action
    b.animation_data_create()
    b.rotation_mode = "QUATERNION"
    strip = b.animation_data.nla_tracks.new().strips.new("Shared", 5, action)
    if SLOTTED:
        strip.action_slot = a.animation_data.action_slot
    strip.scale = 0.5  # B plays it twice as fast, from frame 5
    check = rigs.check_frames([1, 5, 20, 24.5, 40], *SCENE)
    before = _played([a, b], check)

    report = conversion.convert_targets([animio.RotationTarget(a)],
                                        conversion.ConversionOptions("XYZ", "ADAPTIVE", tolerance_deg=0.1))

    assert (a.rotation_mode, b.rotation_mode) == ("XYZ", "XYZ")
    assert any("B plays the same curves as A" in w for w in report.warnings)
    measured = _worst(before, _played([a, b], check))
    assert measured.max() <= 0.1 + 1e-3
    assert report.worst.worst_deviation_deg >= measured.max() - 2e-3


def test_the_euler_filter_reports_how_far_it_moved_the_in_betweens():
    # A wrap between keys one frame apart (dense keys): the filter removes it; the in-betweens of that
    # interval no longer spin the long way round, and the report says how far they moved.
    obj = rigs.new_empty()
    frames = np.arange(1, 21)
    z = np.radians(np.linspace(0.0, 95.0, len(frames)))
    z[10:] += 2.0 * np.pi  # a whole-turn wrap between frames 10 and 11
    rigs.key_rotation(obj, "ZXY", frames, np.column_stack([0.3 * np.sin(z), 0.2 * np.cos(z), z]))
    check = rigs.check_frames(frames, 1, 20, seed=5)
    before = _played([obj], check)

    report = fixes.euler_filter([animio.RotationTarget(obj)])

    result = report.fixed[0]
    assert result.wraps_fixed == 1 and result.worst_pose_change_deg < 1e-4
    moved = _worst(before, _played([obj], check))[0]
    assert moved > 90.0  # the interval with the wrap used to spin a whole turn
    rigs.assert_reported_worst_is_honest(result.worst_deviation_deg, moved)
    assert "in-betweens up to" in report.summary()


@pytest.mark.parametrize("room", [None, 40])
def test_the_measurement_through_the_nla_follows_an_edit_that_swings_the_long_way_between_samples(monkeypatch, room):
    """A sign flip written into a strip's keys makes Blender's blend swing the long way between two keys;
    the strip is time-scaled, so the swing's peak falls between the half frames sampled before the edit.
    With room for only a few more samples (`room`), they go to the swing first."""
    obj = rigs.new_empty("Flipped")
    frames = np.arange(1, 41)
    rng = np.random.default_rng(5)
    rigs.key_rotation(obj, "QUATERNION", frames, rigs.random_smooth_values("QUATERNION", len(frames), rng, 8.0))
    action = obj.animation_data.action
    strip = obj.animation_data.nla_tracks.new().strips.new(action.name, 1, action)
    strip.scale = 0.77
    obj.animation_data.action = None
    # the swing is between the action's keys 19 and 20: scene frames 14.86 to 15.63, through 180 degrees
    # within a few thousandths of a frame there
    fine = np.union1d(np.arange(1.0, 32.0, 0.01), np.arange(14.8, 15.7, 0.0002))
    before = _played([obj], fine)
    measurement = played.PlayedMotion([animio.RotationTarget(obj)])

    with animio.action_compat.action_assigned(obj, action, None):
        for fcurve in animio.action_compat.fcurves_of(obj):
            for key in fcurve.keyframe_points:
                if key.co[0] >= 20:
                    key.co[1] = -key.co[1]
                    key.handle_left[1], key.handle_right[1] = -key.handle_left[1], -key.handle_right[1]
            fcurve.update()
    measured = _worst(before, _played([obj], fine))[0]

    if room is not None:
        monkeypatch.setattr(played, "MAX_PLAYED_SAMPLES", len(measurement._played_frames) + room)
    reported, _frame = measurement.compare()[animio.RotationTarget(obj)]
    assert measured > 90.0  # the swing is real
    # (near 180 degrees the deviation peaks in a cusp, which the envelope's parabolas round off by a degree)
    rigs.assert_reported_worst_is_honest(reported, measured, slack=1.5)


def test_a_rotation_between_samples_is_the_shortest_arc_between_them_and_a_sample_itself_at_its_frame():
    half = np.radians([0.0, 10.0, 40.0]) / 2  # turns about Z at frames 0, 1 and 3
    samples = np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=-1)
    frames = np.array([0.0, 1.0, 3.0])
    at = played._between_samples(frames, samples, np.array([1.0, 2.0, 2.5, -1.0, 4.0]))
    turned = np.degrees(2 * np.arctan2(at[:, 3], at[:, 0]))
    np.testing.assert_allclose(turned, [10.0, 25.0, 32.5, 0.0, 40.0], atol=1e-9)  # clamped past the ends
    np.testing.assert_array_equal(at[0], samples[1])
    columns = played._between_samples(frames, np.stack([samples, samples[:, [0, 3, 2, 1]]], axis=1), np.array([2.0]))
    np.testing.assert_allclose(np.degrees(2 * np.arctan2(columns[0, :, 3] + columns[0, :, 1], columns[0, :, 0])),
                               [25.0, 25.0], atol=1e-9)  # (N, T, 4): each target its own arc
