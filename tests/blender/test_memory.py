"""Memory: the edits work a rig in bounded chunks of targets (``pipeline.CHUNK_KEYS``), so that what they
hold above the open file per rotation key stays low and does not grow with the rig (issue 26;
``benchmarks/bench_memory.py`` measures every subcommand at crowd sizes, through the command line). In
chunks, an edit does what it does at once, measures every target that plays the curves it writes, and a
failure in a later chunk puts back what the chunks before it wrote.

Measured with ``tracemalloc`` in this process (Python's and numpy's allocations, which are what grows
with the planning): the peak while simplifying, above what was allocated before, per rotation key
(keyframe point). Loose bounds, far below what planning every target at once held (about 680 bytes per
key), so that only a plan that holds the whole rig again fails; nothing is timed.
"""

import tracemalloc

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.animio import action_compat
from rotation_doctor.operations import (conversion, export_fix, pipeline, rebake, simplify, smooth, visual_pose,
                                         visualbake)

GOAL_BYTES_PER_KEY = 64
FRAMES = 1000


def _rig_of(bone_count, frame_count=FRAMES):
    """`bone_count` bones with smooth quaternion keys on every frame (a mocap take's density): most can go."""
    names = [f"Bone.{i:03d}" for i in range(bone_count)]
    rig = rigs.new_armature(names)
    rng = np.random.default_rng(26)
    frames = np.arange(1.0, frame_count + 1.0)
    for name in names:
        periods, phases = rng.uniform(60.0, 300.0, size=3), rng.uniform(0.0, 2.0 * np.pi, size=3)
        angles = 0.8 * np.sin(2.0 * np.pi * frames[:, None] / periods + phases)
        rig.pose.bones[name].rotation_mode = "QUATERNION"
        animio.write_rotation(animio.RotationTarget(rig, name), "QUATERNION", frames,
                              rotmath.euler_to_quaternion(angles, "XYZ"))
    return [animio.RotationTarget(rig, name) for name in names]


#: Each edit, run on every target given; its report's targets that it changed.
EDITS = {
    "simplify": (lambda targets: simplify.simplify_targets(targets), lambda report: report.simplified),
    "convert": (lambda targets: conversion.convert_targets(targets, conversion.ConversionOptions("XYZ")),
                lambda report: report.converted),
    "rebake": (lambda targets: rebake.rebake_targets(targets, rebake.RebakeOptions(interpolation="SLERP")),
               lambda report: report.rebaked),
    "smooth": (lambda targets: smooth.smooth_targets(targets), lambda report: report.smoothed),
    # (per rotation key of the rig it bakes: the keys the bake replaces, not the fewer it writes)
    "bake": (lambda targets: visualbake.bake_visual(_constrained(targets)), lambda report: report.baked),
}


def _constrained(targets):
    """`targets`, each bone with a Limit Rotation constraint it never reaches: the bake bakes the keyed motion."""
    for target in targets:
        limit = target.pose_bone.constraints.new("LIMIT_ROTATION")
        limit.use_limit_x, limit.min_x, limit.max_x = True, -3.0, 3.0
    return targets


def _peak_bytes_per_key(edit, bone_count):
    targets = _rig_of(bone_count)
    run, changed = EDITS[edit]
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        start, _ = tracemalloc.get_traced_memory()
        report = run(targets)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(changed(report)) == bone_count
    return (peak - start) / (bone_count * FRAMES * 4)


@pytest.mark.parametrize("edit", list(EDITS))
def test_an_edit_holds_a_few_times_the_goal_per_key_and_no_more_on_a_bigger_rig(empty_scene, edit):
    small = _peak_bytes_per_key(edit, 20)
    bpy.ops.wm.read_factory_settings(use_empty=True)  # (an empty scene again, for the bigger rig)
    big = _peak_bytes_per_key(edit, 60)
    assert big < 4 * GOAL_BYTES_PER_KEY, f"{big:.0f} bytes per key at 60 bones x {FRAMES} frames"
    # Chunks of a bounded size: a bigger rig costs no more per key (planning every target at once grew).
    assert big <= 1.1 * small, f"{big:.0f} bytes per key at 60 bones against {small:.0f} at 20"


def _curves(obj):
    """Every rotation curve of `obj` as Blender holds it (keys, handles, types, easing, selection), and the
    rotation modes: what a put-back must give again, bit for bit."""
    found = []
    for fcurve in sorted(action_compat.fcurves_of(obj), key=lambda f: (f.data_path, f.array_index)):
        points = fcurve.keyframe_points
        arrays = []
        for attribute, width, dtype in (("co", 2, np.float32), ("handle_left", 2, np.float32),
                                        ("handle_right", 2, np.float32), ("interpolation", 1, np.uint8),
                                        ("handle_left_type", 1, np.uint8), ("handle_right_type", 1, np.uint8),
                                        ("easing", 1, np.uint8), ("select_control_point", 1, bool)):
            buffer = np.empty(len(points) * width, dtype=dtype)
            points.foreach_get(attribute, buffer)
            arrays.append(buffer.tobytes())
        found.append((fcurve.data_path, fcurve.array_index, fcurve.extrapolation, tuple(arrays)))
    modes = [bone.rotation_mode for bone in obj.pose.bones] if obj.pose else [obj.rotation_mode]
    return found, modes


def _small_rig():
    """Bones of a take's density, few enough for a test to run every edit on them often."""
    return _rig_of(6, frame_count=120)


#: Each edit's own bound on the targets it plans together (what it plans can depend on its company).
PLANNED_TOGETHER = {"simplify": (simplify, "_CHUNK_SAMPLES"), "convert": (conversion, "_BATCH_SAMPLES"),
                    "rebake": (rebake, "_CHUNK_SAMPLES"), "smooth": None}  # (smooth: each target alone)


@pytest.mark.parametrize("edit", [edit for edit in EDITS if edit in PLANNED_TOGETHER])
def test_in_chunks_of_one_target_an_edit_writes_and_reports_what_it_does_at_once(empty_scene, monkeypatch, edit):
    run, _ = EDITS[edit]
    if PLANNED_TOGETHER[edit] is not None:
        monkeypatch.setattr(*PLANNED_TOGETHER[edit], 1)  # (planned one by one in both runs)
    targets = _small_rig()
    at_once = run(targets)
    curves_at_once = _curves(targets[0].owner)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    monkeypatch.setattr(pipeline, "CHUNK_KEYS", 1)  # (every target a chunk of its own)
    targets = _small_rig()
    in_chunks = run(targets)
    assert _curves(targets[0].owner) == curves_at_once
    assert in_chunks.summary() == at_once.summary()
    assert [(r.label, r.status, r.worst_deviation_deg) for r in in_chunks.results] == \
        [(r.label, r.status, r.worst_deviation_deg) for r in at_once.results]


def test_a_bake_sampled_a_frame_at_a_time_writes_and_reports_what_it_does_at_once(
        empty_scene, monkeypatch):
    run, _ = EDITS["bake"]
    monkeypatch.setattr(visualbake, "_CHUNK_SAMPLES", 1)  # (planned one by one in both runs, as above)
    targets = _small_rig()
    at_once = run(targets)
    curves_at_once = _curves(targets[0].owner)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    monkeypatch.setattr(visual_pose, "BLOCK_SAMPLES", 1)  # (sampled and measured a frame of the rig at a time)
    targets = _small_rig()
    in_chunks = run(targets)
    assert _curves(targets[0].owner) == curves_at_once
    assert in_chunks.summary() == at_once.summary()
    assert [(r.label, r.status, r.worst_deviation_deg, r.worst_frame) for r in in_chunks.results] == \
        [(r.label, r.status, r.worst_deviation_deg, r.worst_frame) for r in at_once.results]


def _failing_on_the_third_call(monkeypatch, owner, name):
    real, calls = getattr(owner, name), []

    def failing(*args, **kwargs):
        calls.append(True)
        if len(calls) == 3:
            raise RuntimeError("the rig was removed between two chunks")
        return real(*args, **kwargs)
    monkeypatch.setattr(owner, name, failing)
    return calls


@pytest.mark.parametrize("edit, owner, name", [("simplify", simplify._Simplify, "write"),
                                               ("convert", conversion, "_convert_batches"),
                                               ("rebake", rebake, "_rebake_group"),
                                               ("smooth", smooth._Smooth, "write_batch"),
                                               ("bake", visualbake._VisualBake, "write")])
def test_a_failure_in_a_later_chunk_puts_back_what_the_chunks_before_it_wrote(empty_scene, monkeypatch, edit,
                                                                            owner, name):
    monkeypatch.setattr(pipeline, "CHUNK_KEYS", 1)
    monkeypatch.setattr(visualbake, "_CHUNK_SAMPLES", 1)
    targets = _small_rig()
    before = _curves(targets[0].owner)
    calls = _failing_on_the_third_call(monkeypatch, owner, name)
    with pytest.raises(RuntimeError, match="between two chunks"):
        EDITS[edit][0](targets)
    assert len(calls) == 3  # (two chunks were written before)
    assert _curves(targets[0].owner) == before


def test_in_chunks_every_object_that_plays_the_curves_is_measured(empty_scene, monkeypatch):
    monkeypatch.setattr(pipeline, "CHUNK_KEYS", 1)
    rng = np.random.default_rng(7)
    frames = np.arange(1.0, 121.0)
    first, alone = rigs.new_empty("First"), rigs.new_empty("Alone")
    for obj in (first, alone):
        periods, phases = rng.uniform(30.0, 90.0, size=3), rng.uniform(0.0, 2.0 * np.pi, size=3)
        angles = 0.7 * np.sin(2.0 * np.pi * frames[:, None] / periods + phases)
        rigs.key_rotation(obj, "XYZ", frames, angles)
    second = rigs.new_empty("Second")
    second.rotation_mode = "XYZ"
    rigs.share_action(first, second)
    check = rigs.check_frames(frames, 1, 120, seed=7)
    before = rigs.evaluated_rotations([first, second, alone], check)

    report = simplify.simplify_targets([animio.RotationTarget(alone), animio.RotationTarget(first)])

    assert [r.label for r in report.simplified] == ["Alone", "First", "Second"]
    measured = rigs.worst_angle_per_rna(before, rigs.evaluated_rotations([first, second, alone], check))
    reported = {r.label: r.worst_deviation_deg for r in report.results}
    for label, degrees in zip(("First", "Second", "Alone"), measured):
        rigs.assert_reported_worst_is_honest(reported[label], degrees)


def _rig_whose_export_flips():
    """Six bones whose quaternion keys change sign between keys (Blender turns the long way there): an
    unsampled export plays the short way (the exporter makes each key's w positive), so Fix for Export
    fixes every bone."""
    names = [f"Bone.{i}" for i in range(6)]
    rig = rigs.new_armature(names)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 21
    for i, name in enumerate(names):
        axis = np.array([np.cos(i), np.sin(i), 0.5])
        axis /= np.linalg.norm(axis)
        half = np.radians([0.0, 50.0 + 10.0 * i, 80.0 + 10.0 * i])
        values = np.column_stack([np.cos(half), np.sin(half)[:, None] * axis]) * np.array([[1.0], [-1.0], [1.0]])
        rig.pose.bones[name].rotation_mode = "QUATERNION"
        animio.write_rotation(animio.RotationTarget(rig, name), "QUATERNION", [1.0, 11.0, 21.0], values)
    return rig


def _fixed_for_export(rig):
    return export_fix.fix_for_export([rig], export_fix.ExportFixOptions(settings="unsampled"))


def test_in_chunks_of_one_target_fix_for_export_writes_and_reports_what_it_does_at_once(empty_scene, monkeypatch):
    rig = _rig_whose_export_flips()
    at_once = _fixed_for_export(rig)
    curves_at_once = _curves(rig)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    monkeypatch.setattr(pipeline, "CHUNK_KEYS", 1)  # (every target a chunk of its own)
    rig = _rig_whose_export_flips()
    in_chunks = _fixed_for_export(rig)
    assert len(in_chunks.done) == 6
    assert _curves(rig) == curves_at_once
    assert in_chunks.summary_with_check == at_once.summary_with_check
    assert [(r.label, r.status, r.worst_deviation_deg) for r in in_chunks.results] == \
        [(r.label, r.status, r.worst_deviation_deg) for r in at_once.results]


def test_a_failure_in_a_later_chunk_of_fix_for_export_puts_back_what_the_chunks_before_it_wrote(empty_scene,
                                                                                               monkeypatch):
    monkeypatch.setattr(pipeline, "CHUNK_KEYS", 1)
    rig = _rig_whose_export_flips()
    before = _curves(rig)
    calls = _failing_on_the_third_call(monkeypatch, export_fix._ExportFix, "write")
    with pytest.raises(RuntimeError, match="between two chunks"):
        _fixed_for_export(rig)
    assert len(calls) == 3  # (two chunks were written before)
    assert _curves(rig) == before
