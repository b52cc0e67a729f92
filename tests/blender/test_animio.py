"""animio in real Blender: targets, bulk reads, the numpy evaluator against FCurve.evaluate, writes.

Rigs are built in code; Blender itself (``FCurve.evaluate``, ``scene.frame_set``, the matrices of
evaluated objects) is the oracle. Runs on bpy 4.2 (actions hold F-curves) and 4.4+ (slotted actions).
"""

import dataclasses
import os

import numpy as np
import pytest

import bpy

import rigs
from rotation_doctor import animio
from rotation_doctor.animio import action_compat
from rotation_doctor.curvemath import curve_eval
from rotation_doctor.curvemath.curve_eval import HANDLE_TYPE_VALUES, INTERPOLATION_VALUES

SLOTTED = "layers" in bpy.types.Action.bl_rna.properties  # 4.4+ slotted actions
QUOTED_BONE = 'Spine "upper" \\ back'


# ---------------------------------------------------------------------------------------------
# Building rigs


new_empty = rigs.new_empty


def new_armature(name="Rig", bone_names=("Root", QUOTED_BONE)):
    """An armature object with one bone per name (one with quotes and a backslash in its name)."""
    return rigs.new_armature(bone_names, name)


def key_rotation(rna, mode, frames_and_values, index=-1):
    """keyframe_insert each (frame, value) of the rotation property of ``mode``."""
    rna.rotation_mode = mode
    prop = animio.rotation_property(mode)
    for frame, value in frames_and_values:
        if index < 0:
            setattr(rna, prop, value)
        else:
            getattr(rna, prop)[index] = value
        rna.keyframe_insert(prop, index=index, frame=frame)


def fcurve_list(obj):
    fcurves = action_compat.fcurves_of(obj)
    return [] if fcurves is None else list(fcurves)


def property_at(target, frame, prop):
    """The rotation property's value after Blender evaluated the scene at ``frame``."""
    bpy.context.scene.frame_set(int(np.floor(frame)), subframe=float(frame - np.floor(frame)))
    return np.array(getattr(target.rna, prop), dtype=np.float64)


def curve_snapshot(fcurve):
    """Everything about a curve a write must leave alone, keys as raw bytes."""
    points = fcurve.keyframe_points
    n = len(points)
    arrays = {}
    for attribute, width in (("co", 2), ("handle_left", 2), ("handle_right", 2),
                             ("interpolation", 1), ("handle_left_type", 1),
                             ("handle_right_type", 1), ("easing", 1),
                             ("select_control_point", 1), ("select_left_handle", 1),
                             ("select_right_handle", 1)):
        buffer = np.empty(n * width, dtype=np.float32)
        points.foreach_get(attribute, buffer)
        arrays[attribute] = buffer.tobytes()
    return dict(
        path=(fcurve.data_path, fcurve.array_index),
        group=fcurve.group.name if fcurve.group else None,
        flags=(fcurve.select, fcurve.hide, fcurve.lock, fcurve.mute, fcurve.extrapolation),
        modifiers=[(m.type, m.mute) for m in fcurve.modifiers],
        keys=arrays,
    )


def add_location_curve_with_details(obj, data_path="location"):
    """A location curve with FREE handles, mixed selection and a modifier: a bystander."""
    container = action_compat.ensure_channel_container(obj)
    group = action_compat.ensure_group(container, "Bystanders")
    fcurve = action_compat.new_fcurve(container, data_path, 1, group)
    points = fcurve.keyframe_points
    points.add(4)
    points.foreach_set("co", np.array([1, 0, 5, 2, 9, -1, 13, 4], np.float32))
    fcurve.update()
    points.foreach_set("handle_left_type", np.zeros(4, np.int32))
    points.foreach_set("handle_right_type", np.zeros(4, np.int32))
    points.foreach_set("handle_left", np.array([0, 1, 4, 3, 8, -2, 12, 5], np.float32))
    points.foreach_set("handle_right", np.array([2, -1, 6, 1, 10, 0, 14, 3], np.float32))
    points.foreach_set("select_control_point", np.array([1, 0, 1, 0], bool))
    fcurve.modifiers.new('NOISE')
    group.color_set = 'THEME05'
    return fcurve


# ---------------------------------------------------------------------------------------------
# The evaluator against FCurve.evaluate


def random_curves(container, count, rng):
    """``count`` random F-curves: random key times (some fractional), values, interpolation mixes
    (mostly CONSTANT/LINEAR/BEZIER, some easing), handle types, free handles that often overlap,
    and constant or linear extrapolation."""
    easings = [INTERPOLATION_VALUES[n] for n in ("SINE", "BACK", "ELASTIC", "BOUNCE", "QUAD")]
    curves = []
    for c in range(count):
        fcurve = container.fcurves.new(f'["prop_{c}"]', index=0)
        n = int(rng.integers(1, 14))
        x = np.sort(rng.choice(np.arange(-20, 140), n, replace=False)).astype(float)
        if rng.random() < 0.5:
            x += rng.uniform(0, 0.9, n)
        y = rng.normal(0, 3, n)
        points = fcurve.keyframe_points
        points.add(n)
        points.foreach_set("co", np.column_stack([x, y]).astype(np.float32).ravel())
        interpolation = rng.integers(0, 3, n)
        some_easing = rng.random(n) < 0.08
        interpolation[some_easing] = rng.choice(easings, int(some_easing.sum()))
        points.foreach_set("interpolation", interpolation.astype(np.int32))
        points.foreach_set("easing", rng.integers(0, 4, n).astype(np.int32))
        points.foreach_set("handle_left_type", rng.integers(0, 5, n).astype(np.int32))
        points.foreach_set("handle_right_type", rng.integers(0, 5, n).astype(np.int32))
        fcurve.extrapolation = 'LINEAR' if rng.random() < 0.5 else 'CONSTANT'
        fcurve.update()
        if rng.random() < 0.4:
            # Free handles reaching up to 10 frames out: segments are 1 to ~40 frames, so many
            # handles overlap or are longer than their segment.
            rigs.set_free_handles(points, x, y, (0, 10), 3, rng)
        curves.append(fcurve)
    return curves


def test_evaluator_matches_fcurve_evaluate_on_random_curves(empty_scene):
    rng = np.random.default_rng(20240601)
    obj = new_empty()
    container = action_compat.ensure_channel_container(obj)
    curves = random_curves(container, 400, rng)
    frames = np.concatenate([np.linspace(-30, 150, 1201), np.arange(-20, 140), rng.uniform(-25, 145, 300)])

    ours = animio.evaluate_fcurves(curves, frames)
    blender = np.array([[fc.evaluate(float(f)) for f in frames] for fc in curves])

    assert np.isfinite(blender).all()
    assert np.max(np.abs(ours - blender)) <= 1e-5


def _set_keys(fcurve, co, left=None, right=None, handle_type=None):
    """Replace a curve's keys in bulk: co (K, 2); handles with their type (FREE keeps them)."""
    points = fcurve.keyframe_points
    points.clear()
    points.add(len(co))
    points.foreach_set("co", np.asarray(co, np.float32).ravel())
    if handle_type is not None:
        types = np.full(len(co), HANDLE_TYPE_VALUES[handle_type], np.int32)
        points.foreach_set("handle_left_type", types)
        points.foreach_set("handle_right_type", types)
    if left is not None:
        points.foreach_set("handle_left", np.asarray(left, np.float32).ravel())
        points.foreach_set("handle_right", np.asarray(right, np.float32).ravel())
    fcurve.update()


def _kinds(fcurves):
    """The evaluator's kind of each interior segment of the curves (curve_eval internals)."""
    table = curve_eval._SegmentTable([animio.read_fcurve_keys(fc, with_types=False) for fc in fcurves])
    interior = np.ones(table.kind.shape[0], dtype=bool)
    counts = np.array([len(fc.keyframe_points) for fc in fcurves])
    interior[table.base] = False
    interior[table.base + counts] = False
    return table.kind[interior]


def _blender_values(fcurves, frames):
    return np.array([[fc.evaluate(float(f)) for f in frames] for fc in fcurves])


@pytest.mark.parametrize("start", [0.0, 1000.0, 5000.0, 20000.0])
def test_evaluator_matches_fcurve_evaluate_where_handles_sit_at_thirds(empty_scene, start):
    # Blender's automatic handles on F-curves reach a third of the way to each neighbour in time,
    # and so do Rotation Doctor's Hermite keys: x(t) is a line there, solved without Cardano.
    rng = np.random.default_rng(int(start) + 7)
    container = action_compat.ensure_channel_container(new_empty())
    curves = []
    for c in range(40):
        fcurve = container.fcurves.new(f'["prop_{c}"]', index=0)
        n = int(rng.integers(2, 60))
        x = start + np.cumsum(rng.choice([0.5, 1.0, 1.0, 2.0, 5.0, rng.uniform(0.5, 12)], n))
        y = np.cumsum(rng.normal(0, 0.5, n))
        if c % 2:  # automatic handles, evenly spaced keys or not
            _set_keys(fcurve, np.column_stack([x, y]))
            fcurve.keyframe_points.foreach_set(
                "handle_left_type", np.full(n, HANDLE_TYPE_VALUES[rng.choice(["AUTO", "AUTO_CLAMPED"])], np.int32))
            fcurve.update()
        else:  # FREE handles at thirds along random slopes, as conversion writes them
            gaps = np.diff(x)
            before, after = np.concatenate([gaps[:1], gaps]) / 3, np.concatenate([gaps, gaps[-1:]]) / 3
            slope = rng.normal(0, 1, n)
            _set_keys(fcurve, np.column_stack([x, y]), np.column_stack([x - before, y - slope * before]),
                      np.column_stack([x + after, y + slope * after]), "FREE")
        fcurve.extrapolation = 'LINEAR' if rng.random() < 0.5 else 'CONSTANT'
        curves.append(fcurve)
    first, last = start, max(fc.keyframe_points[-1].co[0] for fc in curves)
    frames = np.concatenate([np.linspace(first - 3, last + 3, 2001), rng.uniform(first, last, 500)])
    frames = np.concatenate([frames, np.round(frames * 2) / 2])  # half frames: on many keys

    kinds = _kinds(curves)
    assert np.mean(kinds == curve_eval._LINEAR_X) > (0.99 if start < 10000 else 0.9)
    ours = animio.evaluate_fcurves(curves, frames)
    assert np.max(np.abs(ours - _blender_values(curves, frames))) <= 1e-5


def test_evaluator_matches_fcurve_evaluate_where_handles_do_not_sit_at_thirds(empty_scene):
    rng = np.random.default_rng(20250101)
    container = action_compat.ensure_channel_container(new_empty())
    curves = []
    for c in range(60):
        fcurve = container.fcurves.new(f'["prop_{c}"]', index=0)
        n = int(rng.integers(2, 30))
        x = rng.choice([0.0, 500.0, 3000.0]) + np.cumsum(rng.uniform(0.5, 15, n))
        y = rng.normal(0, 2, n)
        gaps = np.diff(x)
        # handles a random share (not a third) of the way to each neighbour: no overlap, x(t) curved
        reach_left = np.concatenate([gaps[:1], gaps]) * rng.uniform(0.02, 0.49, n)
        reach_right = np.concatenate([gaps, gaps[-1:]]) * rng.uniform(0.02, 0.49, n)
        _set_keys(fcurve, np.column_stack([x, y]), np.column_stack([x - reach_left, y + rng.normal(0, 2, n)]),
                  np.column_stack([x + reach_right, y + rng.normal(0, 2, n)]), "FREE")
        curves.append(fcurve)
    frames = np.concatenate([np.linspace(-5, 3500, 6001), rng.uniform(0, 3500, 1000)])
    kinds = _kinds(curves)
    assert np.mean(kinds == curve_eval._CUBIC) > 0.9
    ours = animio.evaluate_fcurves(curves, frames)
    assert np.max(np.abs(ours - _blender_values(curves, frames))) <= 1e-5


@pytest.mark.parametrize("a, b, y1, y2, y3, length, t, agreement", [
    (1.0, 0.9572153155987486, 0.0, 0.0, 2.0, 7.0, 0.9375, 1e-6),  # x(t) nearly flat near the end key
    # x(t) quadratic, c3 float32 noise: Cardano's formula loses its precision, and Blender 4.2 and
    # 5.x round differently there (0.241936 and 0.243999 at frame 1.59, the exact curve 0.2424);
    # the evaluator gives 5.x's value.
    (0.0, 1 / 3, 0.0, 0.0, 1.0, 12.73542468069379, 0.5, 5e-3),
])
def test_evaluator_matches_fcurve_evaluate_on_ill_conditioned_segments(empty_scene, a, b, y1, y2, y3, length, t,
                                                                         agreement):
    # Where float32 rounding decides Blender's result (tests/core/test_curve_eval.py leaves these
    # out of its comparison with the exact curve), the evaluator must still give Blender's value.
    a, b = min(a, b), max(a, b)
    container = action_compat.ensure_channel_container(new_empty())
    fcurve = container.fcurves.new('["prop"]', index=0)
    _set_keys(fcurve, [(0.0, y1), (length, 0.0)], [(-1, y1), (b * length, y3)], [(a * length, y2), (length + 1, 0)],
              "FREE")
    frame = 3 * (1 - t) ** 2 * t * a * length + 3 * (1 - t) * t * t * b * length + t**3 * length
    frames = np.array([frame, frame * 0.999, frame * 0.5, frame * 1.0002])
    np.testing.assert_allclose(animio.evaluate_fcurves([fcurve], frames)[0], _blender_values([fcurve], frames)[0],
                               rtol=0, atol=agreement)


def test_curves_with_modifiers_are_evaluated_by_blender(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'XYZ', [(1, (0, 0, 0)), (20, (1, 2, 3))])
    fcurve = animio.rotation_fcurves(animio.RotationTarget(obj))[1]
    modifier = fcurve.modifiers.new('NOISE')
    modifier.strength = 3.0
    frames = np.linspace(0, 25, 101)
    ours = animio.evaluate_fcurves([fcurve], frames)[0]
    np.testing.assert_allclose(ours, [fcurve.evaluate(f) for f in frames], atol=1e-6)
    assert animio.inspect_rotation(animio.RotationTarget(obj)).channels_with_modifiers == (1,)


# ---------------------------------------------------------------------------------------------
# Targets


def test_targets_are_the_animated_objects_and_bones_with_escaped_paths(empty_scene):
    rig = new_armature(bone_names=("Root", QUOTED_BONE, "Still"))
    prop = new_empty("Prop")
    new_empty("Unanimated")
    key_rotation(rig.pose.bones[QUOTED_BONE], 'QUATERNION', [(1, (1, 0, 0, 0)), (10, (0, 1, 0, 0))])
    key_rotation(rig.pose.bones["Root"], 'ZXY', [(1, (0, 0, 0)), (10, (0, 1, 0))])
    key_rotation(prop, 'AXIS_ANGLE', [(1, (0, 0, 1, 0)), (10, (1, 0, 1, 0))])
    rig.keyframe_insert("location", frame=1)  # the rig object itself: location only

    targets = list(animio.targets_with_rotation_animation(bpy.data.objects))
    labels = sorted(t.label for t in targets)
    assert labels == sorted(["Prop", "Rig / Root", f"Rig / {QUOTED_BONE}"])

    bone = animio.RotationTarget(rig, QUOTED_BONE)
    assert bone.path_prefix == 'pose.bones["Spine \\"upper\\" \\\\ back"].'
    assert bone.group_name == QUOTED_BONE
    assert bone.pose_bone == rig.pose.bones[QUOTED_BONE]
    paths = {fc.data_path for fc in fcurve_list(rig)}
    assert bone.data_path('QUATERNION') in paths
    assert animio.RotationTarget(prop).group_name == "Object Transforms"
    assert animio.RotationTarget(prop).data_path('XYZ') == "rotation_euler"

    target = animio.RotationTarget(rig, "Root")
    target.set_rotation_mode('QUATERNION')
    assert rig.pose.bones["Root"].rotation_mode == 'QUATERNION'
    np.testing.assert_allclose(target.current_value('AXIS_ANGLE'), rig.pose.bones["Root"].rotation_axis_angle)
    assert [t.label for t in animio.object_and_bone_targets(rig)] == [
        "Rig", "Rig / Root", f"Rig / {QUOTED_BONE}", "Rig / Still"]


# ---------------------------------------------------------------------------------------------
# Reading


def test_reading_finds_keys_of_the_current_mode_and_reports_partial_channels(empty_scene):
    rig = new_armature()
    bone = rig.pose.bones[QUOTED_BONE]
    key_rotation(bone, 'XYZ', [(1, 0.5), (8, -0.25), (15, 1.0)], index=2)  # Z only
    target = animio.RotationTarget(rig, QUOTED_BONE)

    keys = animio.read_rotation_keys(target)
    assert keys.mode == 'XYZ' and keys.keyed_channels == (False, False, True)
    np.testing.assert_allclose(keys.channels[2].co, [(1, 0.5), (8, -0.25), (15, 1.0)], atol=1e-7)
    assert keys.channels[2].interpolation.tolist() == [INTERPOLATION_VALUES["BEZIER"]] * 3
    assert keys.channels[2].selected.dtype == bool

    info = animio.inspect_rotation(target)
    assert info.keyed_channels == (False, False, True)
    assert info.animated_properties == ("rotation_euler",)
    assert info.key_count == 3 and info.bad_keys is None
    assert info.editable and info.not_editable_reason is None


def test_ungrouped_curves_are_read(empty_scene):
    obj = new_empty()
    container = action_compat.ensure_channel_container(obj)
    for index in range(3):  # what 4.2's keyframe_insert makes for pose bones: no group
        fcurve = action_compat.new_fcurve(container, "rotation_euler", index)
        fcurve.keyframe_points.add(1)
        fcurve.keyframe_points.foreach_set("co", np.array([1, index], np.float32))
    obj.rotation_mode = 'XYZ'
    info = animio.inspect_rotation(animio.RotationTarget(obj))
    assert info.keyed_channels == (True, True, True) and info.key_count == 3


def test_nan_keys_and_drivers_are_reported(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'XYZ', [(1, (0, 0, 0)), (10, (1, 1, 1))])
    fcurve = animio.rotation_fcurves(animio.RotationTarget(obj))[0]
    fcurve.keyframe_points.foreach_set("co", np.array([1, np.nan, 10, 1], np.float32))
    obj.driver_add("rotation_euler", 1)
    info = animio.inspect_rotation(animio.RotationTarget(obj))
    assert info.bad_keys.startswith("rotation_euler[0]: key 0 at frame 1 has the value NaN")
    assert info.driven_channels == (1,)


# ---------------------------------------------------------------------------------------------
# Evaluating rotations


def test_channels_keyed_on_different_frames_evaluate_like_blender(empty_scene):
    rig = new_armature()
    bone = rig.pose.bones[QUOTED_BONE]
    bone.rotation_mode = 'YZX'
    bone.rotation_euler = (0.0, 0.3, 0.0)  # Y is never keyed: it keeps this value
    key_rotation(bone, 'YZX', [(1, 0.0), (7, 1.0), (30, -0.5)], index=0)
    key_rotation(bone, 'YZX', [(4, 2.0), (18, 0.5)], index=2)
    target = animio.RotationTarget(rig, QUOTED_BONE)

    frames = np.array([0, 1, 2.5, 4, 7, 11.25, 18, 24, 31])
    ours = animio.evaluate_rotation(target, frames)
    blender = np.array([property_at(target, f, "rotation_euler") for f in frames])
    np.testing.assert_allclose(ours, blender, atol=1e-5)
    assert ours.shape == (9, 3)
    np.testing.assert_array_equal(animio.rotation_keyed_frames(target), [1, 4, 7, 18, 30])


def test_a_rotation_source_evaluates_from_memory_after_its_curves_are_gone(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'XYZ', [(1, (0, 0, 0)), (11, (1.0, -0.5, 2.0)), (21, (0.2, 0.4, -1.0))])
    fcurves = animio.rotation_fcurves(animio.RotationTarget(obj))
    fcurves[1].keyframe_points[0].interpolation = 'SINE'  # left to FCurve.evaluate: frames 1 to 11 on Y
    target = animio.RotationTarget(obj)
    frames = np.linspace(0, 22, 89)
    expected = animio.evaluate_rotation(target, frames)
    source = animio.RotationSource(target)
    np.testing.assert_array_equal(source.keyed_frames, [1, 11, 21])
    assert [channel.key_count for channel in source.keys.channels] == [3, 3, 3]
    fetched = frames[::2]
    source.prefetch(fetched)

    animio.write_rotation(target, 'QUATERNION', [1, 21], [(1, 0, 0, 0), (0, 1, 0, 0)], set_mode=True)
    del fcurves
    assert all(fc is None for fc in animio.rotation_fcurves(target, 'XYZ'))
    source.detach()
    assert not source.attached
    after = source.evaluate(frames)
    np.testing.assert_allclose(after[::2], expected[::2], atol=1e-12)  # fetched in time
    easing = (frames[1::2] > 1) & (frames[1::2] < 11)
    assert np.isnan(after[1::2][easing, 1]).all()  # needed Blender, not fetched: NaN, not a guess
    np.testing.assert_allclose(after[1::2][~easing], expected[1::2][~easing], atol=1e-12)
    np.testing.assert_allclose(after[1::2][:, [0, 2]], expected[1::2][:, [0, 2]], atol=1e-12)


def test_a_source_group_evaluates_every_target_as_evaluate_rotation_does(empty_scene):
    rig = new_armature(bone_names=("A", "B", "C"))
    rng = np.random.default_rng(5)
    for name in ("A", "B", "C"):
        key_rotation(rig.pose.bones[name], 'QUATERNION',
                     [(f, tuple(rng.normal(size=4))) for f in (1, 6, 9, 20)])
    bone = rig.pose.bones["B"]
    animio.rotation_fcurves(animio.RotationTarget(rig, "B"))[2].mute = True  # keeps its current value
    bone.rotation_quaternion[2] = 0.7
    container = action_compat.channel_container(rig)
    action_compat.remove_fcurve(container, animio.rotation_fcurves(animio.RotationTarget(rig, "C"))[3])
    targets = [animio.RotationTarget(rig, name) for name in ("A", "B", "C")]
    frames = np.linspace(0, 22, 45)
    group = animio.RotationSourceGroup([animio.RotationSource(t) for t in targets])
    values = group.evaluate(frames)
    assert values.shape == (45, 3, 4)
    for column, target in enumerate(targets):
        np.testing.assert_allclose(values[:, column], animio.evaluate_rotation(target, frames), atol=1e-12)
        np.testing.assert_allclose(group.evaluate(frames, normalize=False)[:, column],
                                   animio.evaluate_rotation(target, frames, normalize=False), atol=1e-12)


def test_quaternions_evaluate_normalized_and_a_zero_quaternion_turns_180_about_x(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'QUATERNION', [(1, (2, 0, 0, 2)), (11, (0, 0, 3, 0)), (21, (0, 0, 0, 0))])
    target = animio.RotationTarget(obj)
    frames = np.array([1, 4, 11, 16, 21])
    ours = animio.evaluate_rotation(target, frames)
    for frame, quaternion in zip(frames, ours):
        property_at(target, frame, "rotation_quaternion")
        world = np.array(obj.matrix_world.to_quaternion())
        assert abs(abs(np.dot(world, quaternion)) - 1.0) < 1e-5, (frame, quaternion, world)
    np.testing.assert_allclose(ours[-1], (0, 1, 0, 0))
    raw = animio.evaluate_rotation(target, [1], normalize=False)
    np.testing.assert_allclose(raw[0], (2, 0, 0, 2), atol=1e-6)


def test_axis_angle_evaluates_with_a_unit_axis_and_a_zero_axis_is_identity(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'AXIS_ANGLE', [(1, (1.0, 0, 0, 3)), (11, (0.5, 0, 0, 0))], )
    target = animio.RotationTarget(obj)
    ours = animio.evaluate_rotation(target, [1, 11])
    np.testing.assert_allclose(ours, [(1.0, 0, 0, 1), (0, 0, 1, 0)], atol=1e-6)
    for frame, expected_quaternion in ((1, (np.cos(0.5), 0, 0, np.sin(0.5))), (11, (1, 0, 0, 0))):
        property_at(target, frame, "rotation_axis_angle")
        np.testing.assert_allclose(obj.matrix_world.to_quaternion(), expected_quaternion, atol=1e-5)


# ---------------------------------------------------------------------------------------------
# Writing


def test_round_trip_gives_back_the_same_keys_handles_and_types(empty_scene):
    obj = new_empty()
    target = animio.RotationTarget(obj)
    k = 6
    co = np.column_stack([np.arange(k) * 5.0 + 1, np.linspace(-1, 1, k)])
    free = np.full(k, HANDLE_TYPE_VALUES["FREE"])
    keys = animio.CurveKeys(
        co=co, handle_left=co - (1.5, 0.25), handle_right=co + (1.5, -0.5),
        interpolation=np.array([2, 1, 0, 2, 2, 1]),
        handle_left_type=free, handle_right_type=free,
        easing=np.zeros(k, int), selected=np.array([1, 0, 0, 1, 0, 1], bool))
    auto = animio.keys_from_arrays([1, 3, 9], [0.0, 0.5, 0.25], "LINEAR")
    result = animio.write_rotation_channels(target, 'XZY', [keys, None, auto], set_mode=True)
    assert result.keys_written == 9

    back = animio.read_rotation_keys(target)
    assert obj.rotation_mode == 'XZY' and back.keyed_channels == (True, False, True)
    for name in ("co", "handle_left", "handle_right"):
        np.testing.assert_allclose(getattr(back.channels[0], name), getattr(keys, name), atol=1e-6)
    for name in ("interpolation", "handle_left_type", "handle_right_type", "selected"):
        np.testing.assert_array_equal(getattr(back.channels[0], name), getattr(keys, name))
    np.testing.assert_allclose(back.channels[2].co, auto.co, atol=1e-7)
    assert set(back.channels[2].handle_left_type.tolist()) == {HANDLE_TYPE_VALUES["AUTO_CLAMPED"]}


@pytest.mark.parametrize("handle_types", [("FREE", "FREE"), ("ALIGNED", "ALIGNED"), ("ALIGNED", "FREE"),
                                          ("AUTO_CLAMPED", "AUTO_CLAMPED"), ("AUTO", "VECTOR"), ("mixed", "mixed")])
@pytest.mark.parametrize("key_count", [1, 2, 40])
def test_the_writer_says_exactly_which_keys_blender_now_holds(empty_scene, handle_types, key_count):
    """WriteResult.stored is what evaluation needs without a read-back: checked against one."""
    rng = np.random.default_rng(key_count)
    obj = new_empty()
    obj.rotation_mode = 'QUATERNION'
    target = animio.RotationTarget(obj)
    frames = 1000.0 + np.cumsum(rng.uniform(0.5, 7.0, key_count))  # far from 0: float32 rounding shows
    channels = []
    for channel in range(4):
        values = rng.normal(size=key_count)
        co = np.column_stack([frames, values])
        reach = rng.uniform(0.1, 2.5, (key_count, 1))
        slope_left, slope_right = rng.normal(size=(2, key_count, 1))
        if channel % 2:  # smooth keys: collinear handles of different lengths
            slope_right = slope_left * (1 + rng.normal(scale=1e-4, size=(key_count, 1)))
        left = co - reach * np.column_stack([np.ones(key_count), slope_left[:, 0]])
        right = co + reach[::-1] * np.column_stack([np.ones(key_count), slope_right[:, 0]])
        if handle_types[0] == "mixed":
            types = rng.choice(list(HANDLE_TYPE_VALUES.values()), size=(2, key_count))
        else:
            types = np.array([np.full(key_count, HANDLE_TYPE_VALUES[name]) for name in handle_types])
        interpolation = rng.choice([0, 1, 2, 2, 2], size=key_count) if channel == 3 else np.full(key_count, 2)
        channels.append(animio.CurveKeys(co=co, handle_left=left, handle_right=right,
                                         interpolation=interpolation.astype(np.int32),
                                         handle_left_type=types[0].astype(np.int32),
                                         handle_right_type=types[1].astype(np.int32)))
    result = animio.write_rotation_channels(target, 'QUATERNION', channels)
    rigs.assert_stored_is_what_blender_holds(target, 'QUATERNION', result.stored)
    # Rewritten in place, on a curve with linear extrapolation: the stored keys say so too.
    fcurve = animio.rotation_fcurves(target, 'QUATERNION')[0]
    fcurve.extrapolation = 'LINEAR'
    del fcurve
    result = animio.write_rotation_channels(target, 'QUATERNION', [channels[1], None, None, channels[3]])
    assert result.stored[1] is None and result.stored[0].linear_extrapolation
    rigs.assert_stored_is_what_blender_holds(target, 'QUATERNION', result.stored)


@pytest.mark.parametrize("handle_types", ["FREE", "AUTO_CLAMPED"])
def test_keys_closer_than_blender_keeps_apart_are_written_as_blender_will_hold_them(empty_scene, handle_types):
    """Blender merges keys within 0.01 frame when a curve gets update(): on a curve the writer updates (handles
    Blender computes), such keys are written as one, so what it stored (and the edit measured) is what Blender
    holds; a curve whose handles are all given and kept (FREE) gets no update() and holds them as written."""
    obj = new_empty()
    obj.rotation_mode = 'QUATERNION'
    target = animio.RotationTarget(obj)
    frames = np.array([1.0, 1.004, 1.009, 2.0, 1000.0, 1000.005, 1000.02, 1001.0, 1001.006])
    values = np.linspace(0.0, 1.0, len(frames))
    kind = HANDLE_TYPE_VALUES[handle_types]
    keys = animio.CurveKeys(np.column_stack([frames, values]), np.column_stack([frames - 0.1, values]),
                            np.column_stack([frames + 0.1, values]), np.full(len(frames), 1, dtype=np.int32),
                            handle_left_type=np.full(len(frames), kind, dtype=np.int32),
                            handle_right_type=np.full(len(frames), kind, dtype=np.int32))
    result = animio.write_rotation_channels(target, 'QUATERNION', [keys, None, None, None])
    stored = result.stored[0]
    if handle_types == "FREE":
        np.testing.assert_array_equal(stored.frames, np.float32(frames))
    else:  # 1.004 and 1.009 are within 0.01 of 1, 1000.005 of 1000; the last key ends the curve (1001 goes)
        np.testing.assert_array_equal(stored.frames, np.float32([1.0, 2.0, 1000.0, 1000.02, 1001.006]))
        np.testing.assert_array_equal(stored.co[:, 1], np.float32(values[[0, 3, 4, 6, 8]]))
    rigs.assert_stored_is_what_blender_holds(target, 'QUATERNION', result.stored)
    # In a block, a target with keys that close is written as it would be alone.
    other = animio.RotationTarget(new_empty("Other"))
    block = animio.KeyBlock(np.broadcast_to(keys.co, (1, 4) + keys.co.shape).copy())
    block_result, = animio.write_rotation_block([other], 'QUATERNION', block, set_mode=True)
    for channel in block_result.stored:
        np.testing.assert_array_equal(channel.frames, np.float32([1.0, 2.0, 1000.0, 1000.02, 1001.006]))
    rigs.assert_stored_is_what_blender_holds(other, 'QUATERNION', block_result.stored)


def random_key_block(rng, target_count, key_count, handle_types):
    """A KeyBlock of quaternion keys (T, 4, K, 2): per-target frames far from 0, random handles, every
    interpolation (easings too) and the given handle types ('mixed': any, per key and side)."""
    frames = 1000.0 + np.cumsum(rng.uniform(0.5, 7.0, (target_count, 1, key_count)), axis=-1)
    co = np.stack(np.broadcast_arrays(frames, rng.normal(size=(target_count, 4, key_count))), axis=-1)
    reach = rng.uniform(0.1, 2.5, co.shape)
    left, right = co - reach, co + reach[..., ::-1, :]
    interpolation = rng.choice(list(INTERPOLATION_VALUES.values()), size=key_count).astype(np.int32)
    if handle_types == "mixed":
        types = rng.choice(list(HANDLE_TYPE_VALUES.values()), size=(2, target_count, 4, key_count)).astype(np.int32)
    else:
        types = np.full((2, key_count), HANDLE_TYPE_VALUES[handle_types], dtype=np.int32)
    return animio.KeyBlock(co, left, right, interpolation, types[0], types[1])


@pytest.mark.parametrize("handle_types", ["FREE", "ALIGNED", "AUTO_CLAMPED", "mixed"])
def test_a_block_write_leaves_what_writing_each_target_leaves(empty_scene, handle_types):
    """write_rotation_block and write_rotation_channels give the same curves and the same stored keys;
    curves are created or rewritten in place alike."""
    rng = np.random.default_rng(len(handle_types))
    block = random_key_block(rng, 3, 25, handle_types)
    pairs = []
    for t in range(3):
        both = [new_empty(f"Block{t}"), new_empty(f"One{t}")]
        for obj in both:
            if t == 0:  # curves that exist already: rewritten in place
                key_rotation(obj, 'QUATERNION', [(1, (1, 0, 0, 0)), (5, (0, 1, 0, 0))])
            obj.rotation_mode = 'QUATERNION'
        pairs.append([animio.RotationTarget(obj) for obj in both])
    results = animio.write_rotation_block([pair[0] for pair in pairs], 'QUATERNION', block,
                                          remove_other_modes=False)
    for t, (in_block, alone) in enumerate(pairs):
        one = animio.write_rotation_channels(alone, 'QUATERNION', [block.channel(t, c) for c in range(4)],
                                             remove_other_modes=False)
        assert results[t].keys_written == one.keys_written == 100
        rigs.assert_stored_is_what_blender_holds(in_block, 'QUATERNION', results[t].stored)
        for ours, theirs in zip(results[t].stored, one.stored):
            for name in ("co", "handle_left", "handle_right", "interpolation"):
                np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=name)
        read_block = animio.read_rotation_keys(in_block, 'QUATERNION', with_types=True)
        read_one = animio.read_rotation_keys(alone, 'QUATERNION', with_types=True)
        for ours, theirs in zip(read_block.channels, read_one.channels):
            for name in ("co", "handle_left", "handle_right", "interpolation", "handle_left_type",
                         "handle_right_type", "easing"):
                np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=name)
        np.testing.assert_array_equal(read_block.channels[1].interpolation, block.interpolation)


def test_a_block_write_checks_every_target_before_writing_any(empty_scene):
    targets, before = [], []
    for t in range(3):
        obj = new_empty(f"Target{t}")
        key_rotation(obj, 'QUATERNION', [(1, (1, 0, 0, 0)), (5, (0, 1, 0, 0))])
        targets.append(animio.RotationTarget(obj))
    before = [[curve_snapshot(fc) for fc in fcurve_list(target.owner)] for target in targets]
    block = random_key_block(np.random.default_rng(3), 3, 6, "FREE")
    co = block.co.copy()
    co[1, 2, 4, 1] = np.nan
    with pytest.raises(animio.InvalidKeysError, match=r"Target1: rotation_quaternion\[2\]: 1 of 6 keys have a NaN"):
        animio.write_rotation_block(targets, 'QUATERNION', dataclasses.replace(block, co=co))
    co = block.co.copy()
    co[2, 0, 3, 0] = co[2, 0, 2, 0]
    with pytest.raises(animio.InvalidKeysError, match=r"Target2: rotation_quaternion\[0\]: key frames must be strictly"):
        animio.write_rotation_block(targets, 'QUATERNION', dataclasses.replace(block, co=co))
    with pytest.raises(animio.InvalidKeysError, match="interpolation holds values outside"):
        animio.write_rotation_block(targets, 'QUATERNION', dataclasses.replace(block, interpolation=np.full(6, 99)))
    with pytest.raises(animio.InvalidKeysError, match=r"need shape \(3, 4, K, 2\)"):
        animio.write_rotation_block(targets, 'QUATERNION', dataclasses.replace(block, co=block.co[:2]))
    with pytest.raises(animio.InvalidKeysError, match=r"handle_left needs shape"):
        animio.write_rotation_block(targets, 'QUATERNION', dataclasses.replace(block, handle_left=block.co[..., :1]))
    assert [[curve_snapshot(fc) for fc in fcurve_list(target.owner)] for target in targets] == before


def test_mode_change_write_leaves_other_curves_byte_identical_and_keeps_the_group(empty_scene):
    rig = new_armature(bone_names=("Root", QUOTED_BONE))
    bone = rig.pose.bones[QUOTED_BONE]
    key_rotation(bone, 'QUATERNION', [(1, (1, 0, 0, 0)), (10, (0.7, 0.7, 0, 0)), (20, (0, 1, 0, 0))])
    key_rotation(rig.pose.bones["Root"], 'XYZ', [(1, (0, 0, 0)), (5, (1, 0, 0))])
    bystander_path = f'{animio.RotationTarget(rig, QUOTED_BONE).path_prefix}location'
    add_location_curve_with_details(rig, bystander_path)
    target = animio.RotationTarget(rig, QUOTED_BONE)
    rotation_group = animio.rotation_fcurves(target)[0].group
    if rotation_group is None:  # 4.2's keyframe_insert leaves bone curves ungrouped
        container = action_compat.channel_container(rig)
        rotation_group = action_compat.ensure_group(container, QUOTED_BONE)
        for fcurve in animio.rotation_fcurves(target):
            fcurve.group = rotation_group
    rotation_group.color_set = 'THEME09'
    del rotation_group

    rotation_paths = {target.data_path(p) for p in animio.ROTATION_PROPERTIES}
    before = [curve_snapshot(fc) for fc in fcurve_list(rig) if fc.data_path not in rotation_paths]
    groups_before = [g.name for g in action_compat.groups_of(rig)]

    frames = np.array([1.0, 10.0, 20.0])
    euler = np.array([(0, 0, 0), (np.pi / 2, 0, 0), (np.pi, 0, 0)])
    result = animio.write_rotation(target, 'XYZ', frames, euler, set_mode=True)

    after = [curve_snapshot(fc) for fc in fcurve_list(rig) if fc.data_path not in rotation_paths]
    assert after == before
    assert [g.name for g in action_compat.groups_of(rig)] == groups_before
    group = action_compat.find_group(action_compat.channel_container(rig), QUOTED_BONE)
    assert group.color_set == 'THEME09'
    rotation_curves = animio.rotation_fcurves(target, 'XYZ')
    assert all(fc.group.name == QUOTED_BONE for fc in rotation_curves)
    assert animio.rotation_fcurves(target, 'QUATERNION') == [None] * 4
    assert animio.inspect_rotation(target).animated_properties == ("rotation_euler",)
    np.testing.assert_allclose([property_at(target, f, "rotation_euler") for f in frames], euler, atol=1e-6)


def test_rewriting_the_same_mode_replaces_keys_in_place(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'ZYX', [(1, (0, 0, 0)), (10, (1, 1, 1)), (20, (0, 2, 0))])
    obj.keyframe_insert("location", frame=1)
    target = animio.RotationTarget(obj)
    animio.rotation_fcurves(target)[2].modifiers.new('CYCLES')
    others_before = [curve_snapshot(fc) for fc in fcurve_list(obj) if fc.data_path != "rotation_euler"]
    count_before = len(fcurve_list(obj))

    result = animio.write_rotation(target, 'ZYX', [2, 4], [(0.1, 0.2, 0.3), (0.4, 0.5, 0.6)],
                                   interpolation="LINEAR")

    assert len(fcurve_list(obj)) == count_before  # the curves rewritten in place, none created or removed
    assert [curve_snapshot(fc) for fc in fcurve_list(obj) if fc.data_path != "rotation_euler"] == others_before
    z_curve = animio.rotation_fcurves(target)[2]
    assert [m.type for m in z_curve.modifiers] == ['CYCLES']
    np.testing.assert_allclose(animio.read_rotation_keys(target).channels[1].co, [(2, 0.2), (4, 0.5)], atol=1e-7)


def test_mode_is_set_only_when_asked(empty_scene):
    obj = new_empty()
    obj.rotation_mode = 'QUATERNION'
    animio.write_rotation(animio.RotationTarget(obj), 'XYZ', [1, 5], np.zeros((2, 3)))
    assert obj.rotation_mode == 'QUATERNION'


def test_writing_to_an_object_without_action_animates_it(empty_scene):
    obj = new_empty("Fresh")
    target = animio.RotationTarget(obj)
    quaternions = np.array([(1, 0, 0, 0), (0.5, 0.5, 0.5, 0.5)])
    animio.write_rotation(target, 'QUATERNION', [1, 9], quaternions, set_mode=True)
    assert obj.animation_data.action.name == "FreshAction"
    np.testing.assert_allclose(property_at(target, 9, "rotation_quaternion"), quaternions[1], atol=1e-6)
    assert [fc.group.name for fc in animio.rotation_fcurves(target)] == ["Object Transforms"] * 4


def test_bad_keys_are_refused_with_a_clear_message_and_nothing_changes(empty_scene):
    obj = new_empty()
    key_rotation(obj, 'XYZ', [(1, (0, 0, 0)), (10, (1, 1, 1))])
    target = animio.RotationTarget(obj)
    before = [curve_snapshot(fc) for fc in fcurve_list(obj)]
    with pytest.raises(animio.InvalidKeysError, match="NaN"):
        animio.write_rotation(target, 'QUATERNION', [1, 2], [(1, 0, 0, 0), (np.nan, 0, 0, 0)])
    with pytest.raises(animio.InvalidKeysError, match="strictly increasing"):
        animio.write_rotation(target, 'XYZ', [2, 1], np.zeros((2, 3)))
    with pytest.raises(animio.InvalidKeysError, match=r"shape \(N, 4\)"):
        animio.write_rotation(target, 'AXIS_ANGLE', [1, 2], np.zeros((2, 3)))
    with pytest.raises(animio.InvalidKeysError, match="Unknown rotation mode"):
        animio.write_rotation(target, 'EULER', [1], np.zeros((1, 3)))
    assert [curve_snapshot(fc) for fc in fcurve_list(obj)] == before
    assert obj.rotation_mode == 'XYZ'


def test_a_linked_action_is_never_written(empty_scene, tmp_path):
    source = new_empty("Source")
    key_rotation(source, 'XYZ', [(1, (0, 0, 0)), (10, (1, 1, 1))])
    action = source.animation_data.action
    library_path = os.fspath(tmp_path / "library.blend")
    bpy.data.libraries.write(library_path, {action}, fake_user=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)

    obj = rigs.link_action_from(library_path, new_empty("User"))
    obj.rotation_mode = 'XYZ'
    target = animio.RotationTarget(obj)
    assert animio.read_rotation_keys(target).keyed_channels == (True, True, True)
    before = [curve_snapshot(fc) for fc in fcurve_list(obj)]

    info = animio.inspect_rotation(target)
    assert not info.editable and "linked from the library" in info.not_editable_reason
    with pytest.raises(animio.NotEditableError, match="make it local"):
        animio.write_rotation(target, 'QUATERNION', [1], [(1, 0, 0, 0)], set_mode=True)
    # In a block after a local target: refused before the local one is written.
    local = new_empty("Local")
    key_rotation(local, 'QUATERNION', [(1, (1, 0, 0, 0)), (5, (0, 1, 0, 0))])
    local_before = [curve_snapshot(fc) for fc in fcurve_list(local)]
    with pytest.raises(animio.NotEditableError, match="make it local"):
        animio.write_rotation_block([animio.RotationTarget(local), target], 'QUATERNION',
                                    random_key_block(np.random.default_rng(0), 2, 3, "FREE"))
    assert [curve_snapshot(fc) for fc in fcurve_list(local)] == local_before
    assert [curve_snapshot(fc) for fc in fcurve_list(obj)] == before
    assert obj.rotation_mode == 'XYZ'


@pytest.mark.skipif(not SLOTTED, reason="4.2/4.3 actions have no slots: sharing IDs share curves")
def test_an_action_shared_by_two_objects_gives_each_its_own_slot(empty_scene):
    first = new_empty("First")
    key_rotation(first, 'XYZ', [(1, (0, 0, 0)), (10, (1, 0, 0))])
    second = new_empty("Second")
    second.animation_data_create()
    second.animation_data.action = first.animation_data.action
    assert action_compat.channel_container(second) is None  # no slot yet: nothing animates it

    second_target = animio.RotationTarget(second)
    animio.write_rotation(second_target, 'XYZ', [1, 10], [(0, 0, 0), (0, 0, 2)], set_mode=True)

    assert second.animation_data.action == first.animation_data.action
    assert second.animation_data.action_slot != first.animation_data.action_slot
    np.testing.assert_allclose(animio.evaluate_rotation(animio.RotationTarget(first), [10]), [(1, 0, 0)], atol=1e-6)
    np.testing.assert_allclose(animio.evaluate_rotation(second_target, [10]), [(0, 0, 2)], atol=1e-6)
    np.testing.assert_allclose(property_at(second_target, 10, "rotation_euler"), (0, 0, 2), atol=1e-6)
    np.testing.assert_allclose(np.array(first.rotation_euler), (1, 0, 0), atol=1e-6)


def test_bulk_written_bone_rotation_evaluates_like_blender_between_keys(empty_scene):
    rig = new_armature()
    target = animio.RotationTarget(rig, QUOTED_BONE)
    rng = np.random.default_rng(3)
    frames = np.arange(1, 60, 4, dtype=float)
    quaternions = rng.normal(size=(frames.size, 4))  # deliberately not unit length
    animio.write_rotation(target, 'QUATERNION', frames, quaternions, set_mode=True)
    sample = np.linspace(0, 62, 125)
    ours = animio.evaluate_rotation(target, sample, normalize=False)
    blender = np.array([property_at(target, f, "rotation_quaternion") for f in sample])
    np.testing.assert_allclose(ours, blender, atol=1e-5)
