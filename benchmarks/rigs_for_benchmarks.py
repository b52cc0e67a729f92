"""The rig the speed benchmarks share: a chain armature with smooth random quaternion keys, in bulk.

Not a benchmark itself (`make bench` runs benchmarks/bench_*.py). Import after bpy.
"""

import sys
from pathlib import Path

import bpy
import numpy as np

from rotation_doctor import animio

# The tests' helpers (tests/blender/rigs.py), shared so that a benchmark builds and measures as the tests
# do: what Blender plays of each rna at each frame, FREE handles written as Blender keeps them.
sys.path.append(str(Path(__file__).resolve().parents[1] / "tests" / "blender"))
from rigs import evaluated_rotations, set_free_handles  # noqa: E402,F401

SEED = 20240917
RIG_NAME = "BenchRig"


def smooth_quaternions(rng, bone_count, frames, amplitude=0.6):
    """Smooth random bone rotations: a rotation vector made of three sinusoids per axis.

    Returns
    -------
    ndarray of float64, shape (B, N, 4): (w, x, y, z), continuous in time (the exponential map is
    smooth everywhere, so there is no sign flip).
    """
    harmonics = 3
    amplitudes = rng.uniform(-amplitude, amplitude, (bone_count, harmonics, 3))
    period = rng.uniform(60.0, 300.0, (bone_count, harmonics, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, (bone_count, harmonics, 3))
    t = np.asarray(frames, dtype=np.float64)[None, :, None, None]
    rotvec = (amplitudes[:, None] * np.sin(2.0 * np.pi * t / period[:, None] + phase[:, None])).sum(axis=2)
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    axis = np.divide(rotvec, angle, out=np.zeros_like(rotvec), where=angle > 0)
    return np.concatenate([np.cos(angle / 2.0), np.sin(angle / 2.0) * axis], axis=-1)


def clear_scene():
    obj = bpy.context.view_layer.objects.active
    if obj is not None and obj.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')
    for collection in (bpy.data.objects, bpy.data.armatures, bpy.data.actions):
        for item in list(collection):
            collection.remove(item)


def build_rig(bone_count, last_frame, step, seed=SEED, amplitude=0.6, key_last_frame=False):
    """A fresh armature of `bone_count` bones (chains of 5) with quaternion keys every `step` frames.

    Keys are written in bulk through ``animio.write_rotation`` (BEZIER, auto-clamped handles), in
    the bone's own group; `key_last_frame` adds a key on `last_frame` when the step misses it.
    Returns (armature object, bone names).
    """
    clear_scene()
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, last_frame
    armature = bpy.data.armatures.new(RIG_NAME)
    obj = bpy.data.objects.new(RIG_NAME, armature)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode='EDIT')
    names, previous = [], None
    for i in range(bone_count):
        edit_bone = armature.edit_bones.new(f"Bone.{i:03d}")
        column, row = divmod(i, 5)
        edit_bone.head = (column * 0.5, 0.0, row * 0.5)
        edit_bone.tail = (column * 0.5, 0.0, row * 0.5 + 0.5)
        if row and previous is not None:
            edit_bone.parent = previous
        previous = edit_bone
        names.append(edit_bone.name)
    bpy.ops.object.mode_set(mode='OBJECT')

    frames = np.arange(1, last_frame + 1, step, dtype=np.float64)
    if key_last_frame and frames[-1] != last_frame:
        frames = np.append(frames, float(last_frame))
    rotations = smooth_quaternions(np.random.default_rng(seed), bone_count, frames, amplitude)
    for name, quaternions in zip(names, rotations):
        obj.pose.bones[name].rotation_mode = 'QUATERNION'
        animio.write_rotation(animio.RotationTarget(obj, name), 'QUATERNION', frames, quaternions)
    scene.frame_set(1)
    return obj, names


def select_bones_in_pose_mode(obj, names):
    """Pose mode with every bone selected: PoseBone.select on 5.0+, Bone.select before."""
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode='POSE')
    pose_bone_select = "select" in bpy.types.PoseBone.bl_rna.properties
    for name in names:
        pose_bone = obj.pose.bones[name]
        if pose_bone_select:
            pose_bone.select = True
        else:
            pose_bone.bone.select = True
    selected = bpy.context.selected_pose_bones or []
    if len(selected) != len(names):
        raise RuntimeError(f"{len(selected)} of {len(names)} bones are selected in pose mode")


def run_on_rotation_keys(rig, operator, **properties):
    """Wall and CPU seconds of a Graph Editor operator (``bpy.ops.graph.<operator>``) alone, run on every
    rotation key of the rig's bones (pose mode, every bone selected, in a Graph Editor area); asserts it
    finished."""
    import time

    from rotation_doctor.animio import action_compat

    select_bones_in_pose_mode(rig, [bone.name for bone in rig.pose.bones])
    for fcurve in action_compat.fcurves_of(rig):
        fcurve.select = "rotation" in fcurve.data_path
        for point in fcurve.keyframe_points:
            point.select_control_point = fcurve.select
    window = bpy.context.window_manager.windows[0]
    area = window.screen.areas[0]
    area.type = "GRAPH_EDITOR"
    region = next(r for r in area.regions if r.type == "WINDOW")
    started, cpu = time.perf_counter(), time.process_time()
    with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
        result = getattr(bpy.ops.graph, operator)(**properties)
    seconds, cpu_seconds = time.perf_counter() - started, time.process_time() - cpu
    bpy.ops.object.mode_set(mode="OBJECT")
    assert result == {"FINISHED"}, result
    return seconds, cpu_seconds

