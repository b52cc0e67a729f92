"""Rigs built in code for behaviour tests, and Blender's own evaluation of their poses."""

import os
from pathlib import Path

import bpy
import numpy as np

from rotation_doctor import animio, rotmath

# ../shared/data beside the repository, or $SHARED/data (tools/run_tests.sh sets SHARED, in the chroot too).
SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")).resolve() / "data"

ALL_MODES = rotmath.ROTATION_MODES


def new_armature(bone_names, name="Rig"):
    """An armature object in the scene with one bone per name, all children of nothing."""
    armature = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, armature)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for index, bone_name in enumerate(bone_names):
        bone = armature.edit_bones.new(bone_name)
        bone.head = (index * 0.5, 0.0, 0.0)
        bone.tail = (index * 0.5, 0.3, 0.2)  # a tilted rest pose: bone rotations are relative to it
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def new_empty(name="Empty"):
    obj = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def share_action(source, other):
    """`other` plays `source`'s action as its active action (and on 4.4+ its slot)."""
    other.animation_data_create()
    other.animation_data.action = source.animation_data.action
    if hasattr(other.animation_data, "action_slot"):
        other.animation_data.action_slot = source.animation_data.action_slot


def link_action_from(library_path, obj):
    """Give `obj` the first action of the .blend at `library_path`, linked (read-only), in its slot."""
    with bpy.data.libraries.load(library_path, link=True) as (data_from, data_to):
        data_to.actions = list(data_from.actions)
    linked = data_to.actions[0]
    obj.animation_data_create()
    obj.animation_data.action = linked
    if hasattr(linked, "slots"):  # 4.4+ slotted actions
        obj.animation_data.action_slot = linked.slots[0]
    return obj


def key_rotation(rna, mode, frames, values):
    """Key `rna` (an object or a pose bone) in `mode` at `frames` with `values` (K, 3 or 4)."""
    rna.rotation_mode = mode
    prop = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(mode, "rotation_euler")
    for frame, value in zip(frames, values):
        setattr(rna, prop, tuple(float(v) for v in value))
        rna.keyframe_insert(prop, frame=float(frame))


def random_smooth_values(mode, count, rng, step_deg=25.0):
    """Key values of a smooth random motion stored in `mode` (not always unit, not one hemisphere)."""
    euler = np.cumsum(rng.normal(scale=np.radians(step_deg), size=(count, 3)), axis=0)
    q = rotmath.euler_to_quaternion(euler, "XYZ")
    if mode == "QUATERNION":
        return q * rng.uniform(0.5, 2.0, size=(count, 1))  # Blender normalizes on evaluation
    if mode == "AXIS_ANGLE":
        return rotmath.continuous_track(q, "AXIS_ANGLE")
    return euler if mode == "XYZ" else rotmath.continuous_track(q, mode, np.zeros(3))


def set_free_handles(points, x, y, reach, wobble, rng):
    """FREE handles on every key of `points` (n keys at frames `x`, values `y`), Blender keeps them as
    written: each reaches a uniform `reach` = (low, high) frames out, its value `y` plus normal `wobble`."""
    n = len(x)
    for side, sign in (("left", -1.0), ("right", 1.0)):
        handle = np.column_stack([x + sign * rng.uniform(*reach, n), y + rng.normal(0, wobble, n)])
        points.foreach_set(f"handle_{side}_type", np.zeros(n, np.int32))
        points.foreach_set(f"handle_{side}", handle.astype(np.float32).ravel())


def rotations_shown(rnas, frames, matrix_of):
    """Quaternions (len(frames), len(rnas), 4) of `matrix_of(rna)` (a mathutils matrix, scale divided
    out here) for each rna at each frame, set with scene.frame_set (sub-frames included)."""
    scene = bpy.context.scene
    result = np.empty((len(frames), len(rnas), 4))
    for i, frame in enumerate(frames):
        whole = int(np.floor(frame))
        scene.frame_set(whole, subframe=float(frame - whole))
        for j, rna in enumerate(rnas):
            result[i, j] = tuple(matrix_of(rna).to_3x3().normalized().to_quaternion())
    return result


def worst_angle_per_rna(before, after):
    """The largest angle, in degrees, between two of evaluated_rotations' results, per rna: shape (R,)."""
    return rotmath.angle_between(before, after).max(axis=0)


def evaluated_rotations(rnas, frames):
    """Blender's own evaluation: the rotation part of matrix_basis of each rna at each frame.

    Returns quaternions of shape (len(frames), len(rnas), 4), from scene.frame_set, subframes included.
    """
    return rotations_shown(rnas, frames, lambda rna: rna.matrix_basis)


def fcurve_paths(obj):
    """(data_path, index) of every F-curve of the object's action, through the I/O layer."""
    from rotation_doctor.animio import action_compat
    return sorted((fc.data_path, fc.array_index) for fc in action_compat.fcurves_of(obj) or ())


def _as_read(fcurve):
    keys = animio.read_fcurve_keys(fcurve, with_types=False)
    return {"co": keys.co, "handle_left": keys.handle_left, "handle_right": keys.handle_right,
            "interpolation": keys.interpolation, "linear_extrapolation": keys.linear_extrapolation}


def assert_stored_is_what_blender_holds(target, mode, stored):
    """Every written channel's WriteResult.stored equals a read-back, bit for bit, where it matters.

    Handles of a curve without Bezier segments are never evaluated: stored gives the keys there.
    """
    for index, (fcurve, keys) in enumerate(zip(animio.rotation_fcurves(target, mode), stored)):
        if keys is None:
            continue
        back = _as_read(fcurve)
        where = f"{mode}[{index}]"
        np.testing.assert_array_equal(keys.co, back["co"], err_msg=where)
        np.testing.assert_array_equal(keys.interpolation, back["interpolation"], err_msg=where)
        assert keys.linear_extrapolation == back["linear_extrapolation"], where
        if (back["interpolation"] == animio.INTERPOLATION_VALUES["BEZIER"]).any():
            np.testing.assert_array_equal(keys.handle_left, back["handle_left"], err_msg=where)
            np.testing.assert_array_equal(keys.handle_right, back["handle_right"], err_msg=where)


def recording_writes(monkeypatch):
    """Record every animio.write_rotation_channels and write_rotation_block call (the library
    modules call them through the animio package): a list of (target, mode, result), one per target."""
    calls = []
    write, write_block = animio.write_rotation_channels, animio.write_rotation_block

    def recorded(target, mode, channels, **options):
        result = write(target, mode, channels, **options)
        calls.append((target, mode, result))
        return result

    def recorded_block(targets, mode, block, **options):
        targets = list(targets)
        results = write_block(targets, mode, block, **options)
        calls.extend((target, mode, result) for target, result in zip(targets, results))
        return results

    monkeypatch.setattr(animio, "write_rotation_channels", recorded)
    monkeypatch.setattr(animio, "write_rotation_block", recorded_block)
    return calls


def assert_last_writes_are_what_blender_holds(calls):
    """The last write of each target's curves, as the writer reported it, is what Blender holds."""
    last = {}
    for target, mode, result in calls:
        last[(target.label, mode)] = (target, mode, result)
    assert last
    for target, mode, result in last.values():
        assert_stored_is_what_blender_holds(target, mode, result.stored)


def check_frames(key_frames, start, end, seed=0, random_count=60):
    """Frames at which a test compares Blender's playback: every key, every quarter frame of [start,
    end], and random sub-frames (the report must hold between the samples it looks at too)."""
    quarters = np.arange(np.floor(start), np.ceil(end) + 1e-9, 0.25)
    random = np.random.default_rng(seed).uniform(start, end, random_count)
    frames = np.concatenate([quarters, random, np.asarray(key_frames, dtype=np.float64)])
    return np.unique(frames[(frames >= start) & (frames <= end)])


def assert_reported_worst_is_honest(reported_deg, measured_deg, slack=2e-3):
    """The reported worst is at least what Blender was measured to play (within float32 noise), and no
    more than a little above it (the estimate of peaks between samples)."""
    assert reported_deg >= measured_deg - slack, (reported_deg, measured_deg)
    assert reported_deg <= 1.1 * measured_deg + slack, (reported_deg, measured_deg)


def run_graph_operator(objects, operator, **properties):
    """Run a Graph Editor operator (``bpy.ops.graph.<operator>``) on every key of every F-curve of
    `objects` (all selected, the first active, in a Graph Editor area); asserts it finished."""
    for other in bpy.context.scene.objects:
        other.select_set(other in objects)
    bpy.context.view_layer.objects.active = objects[0]
    from rotation_doctor.animio import action_compat
    for obj in objects:
        for fcurve in action_compat.fcurves_of(obj):
            fcurve.select = True
            for point in fcurve.keyframe_points:
                point.select_control_point = True
    window = bpy.context.window_manager.windows[0]
    area = window.screen.areas[0]
    area.type = "GRAPH_EDITOR"
    region = next(r for r in area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
        result = getattr(bpy.ops.graph, operator)(**properties)
    assert result == {"FINISHED"}, result
