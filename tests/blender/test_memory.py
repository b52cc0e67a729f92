"""Memory: Simplify plans a rig in bounded chunks of targets, so that what it holds above the open file
per rotation key stays low and does not grow with the rig (issue 26; ``benchmarks/bench_memory.py``
measures every subcommand at crowd sizes, through the command line).

Measured with ``tracemalloc`` in this process (Python's and numpy's allocations, which are what grows
with the planning): the peak while simplifying, above what was allocated before, per rotation key
(keyframe point). Loose bounds, far below what planning every target at once held (about 680 bytes per
key), so that only a plan that holds the whole rig again fails; nothing is timed.
"""

import tracemalloc

import bpy
import numpy as np

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.operations import simplify

GOAL_BYTES_PER_KEY = 64
FRAMES = 1000


def _rig_of(bone_count):
    """`bone_count` bones with smooth quaternion keys on every frame (a mocap take's density): most can go."""
    names = [f"Bone.{i:03d}" for i in range(bone_count)]
    rig = rigs.new_armature(names)
    rng = np.random.default_rng(26)
    frames = np.arange(1.0, FRAMES + 1.0)
    for name in names:
        periods, phases = rng.uniform(60.0, 300.0, size=3), rng.uniform(0.0, 2.0 * np.pi, size=3)
        angles = 0.8 * np.sin(2.0 * np.pi * frames[:, None] / periods + phases)
        rig.pose.bones[name].rotation_mode = "QUATERNION"
        animio.write_rotation(animio.RotationTarget(rig, name), "QUATERNION", frames,
                              rotmath.euler_to_quaternion(angles, "XYZ"))
    return [animio.RotationTarget(rig, name) for name in names]


def _simplify_peak_bytes_per_key(bone_count):
    targets = _rig_of(bone_count)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        start, _ = tracemalloc.get_traced_memory()
        report = simplify.simplify_targets(targets)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(report.simplified) == bone_count
    return (peak - start) / (bone_count * FRAMES * 4)


def test_simplify_holds_a_few_times_the_goal_per_key_and_no_more_on_a_bigger_rig(empty_scene):
    small = _simplify_peak_bytes_per_key(20)
    bpy.ops.wm.read_factory_settings(use_empty=True)  # (an empty scene again, for the bigger rig)
    big = _simplify_peak_bytes_per_key(60)
    assert big < 4 * GOAL_BYTES_PER_KEY, f"{big:.0f} bytes per key at 60 bones x {FRAMES} frames"
    # Chunks of a bounded size: a bigger rig costs no more per key (planning every target at once grew).
    assert big <= 1.1 * small, f"{big:.0f} bytes per key at 60 bones against {small:.0f} at 20"
