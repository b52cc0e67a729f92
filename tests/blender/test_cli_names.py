"""The command line tells targets apart by their names, never by their labels: armature "Rig" with bone
"A / B" and armature "Rig / A" with bone "B" share the label "Rig / A / B", and each gets its own
findings and its own fix."""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.cli import batch

FLIP_FRAMES = [1, 10, 20]
JUMP_FRAMES = [1, 10, 20]


@pytest.fixture
def same_labels_blend(empty_scene, tmp_path):
    """'Rig' / 'A / B': quaternion keys with one sign flip; 'Rig / A' / 'B': XYZ keys with a 360-degree jump."""
    flipped = rigs.new_armature(["A / B"], name="Rig")
    half = np.radians([0.0, 20.0, 40.0]) / 2
    quaternions = np.stack([np.cos(half), np.sin(half), 0 * half, 0 * half], axis=1)
    quaternions[2] *= -1  # the same rotation, the other sign: the bone swings the long way
    rigs.key_rotation(flipped.pose.bones["A / B"], "QUATERNION", FLIP_FRAMES, quaternions)
    jumping = rigs.new_armature(["B"], name="Rig / A")
    rigs.key_rotation(jumping.pose.bones["B"], "XYZ", JUMP_FRAMES, np.radians([(0, 0, 150), (0, 0, 170),
                                                                                (0, 0, 190 - 360)]))
    assert animio.RotationTarget(flipped, "A / B").label == animio.RotationTarget(jumping, "B").label
    path = tmp_path / "same_labels.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def entries_by_names(report_path):
    report = json.loads(report_path.read_text())
    return {(t["object"], t["bone"], t.get("fix")): t for t in report["files"][0]["targets"]}


def test_analysis_gives_each_of_two_same_labelled_targets_its_own_findings(same_labels_blend, tmp_path):
    report_path = tmp_path / "analysis.json"
    assert batch.main(["analyze", str(same_labels_blend), "--json", str(report_path), "--quiet"]) == 0
    entries = entries_by_names(report_path)
    assert set(entries) == {("Rig", "A / B", None), ("Rig / A", "B", None)}
    flipped, jumping = entries[("Rig", "A / B", None)], entries[("Rig / A", "B", None)]
    assert (flipped["rotation_mode"], len(flipped["quaternion_flips"]), flipped["euler_discontinuities"]) == \
        ("QUATERNION", 1, [])
    assert (jumping["rotation_mode"], jumping["quaternion_flips"]) == ("XYZ", [])
    assert {jump["frame"] for jump in jumping["euler_discontinuities"]} == {20.0}


def test_fixes_go_to_the_target_that_has_the_problem(same_labels_blend, tmp_path):
    out, report_path = tmp_path / "fixed.blend", tmp_path / "fix.json"
    assert batch.main(["fix", str(same_labels_blend), "-o", str(out), "--json", str(report_path), "--quiet"]) == 0
    entries = entries_by_names(report_path)
    assert set(entries) == {("Rig", "A / B", "flips"), ("Rig / A", "B", "euler")}
    assert entries[("Rig", "A / B", "flips")]["status"] == "fixed"
    assert entries[("Rig", "A / B", "flips")]["problems_fixed"] == 1
    assert entries[("Rig / A", "B", "euler")]["status"] == "fixed"

    bpy.ops.wm.open_mainfile(filepath=str(out))
    flipped = animio.RotationTarget(bpy.data.objects["Rig"], "A / B")
    jumping = animio.RotationTarget(bpy.data.objects["Rig / A"], "B")
    quaternions = animio.evaluate_rotation(flipped, np.array(FLIP_FRAMES, dtype=float))
    assert np.all(np.sum(quaternions[1:] * quaternions[:-1], axis=1) > 0)  # continuous: no long way round
    angles = np.degrees(animio.evaluate_rotation(jumping, np.array(JUMP_FRAMES, dtype=float)))
    assert angles[:, 2].tolist() == pytest.approx([150, 170, 190], abs=1e-3)  # the same poses, no jump
    assert rotmath.angle_between(rotmath.euler_to_quaternion(np.radians(angles[-1]), "XYZ"),
                                 rotmath.euler_to_quaternion(np.radians([0, 0, -170]), "XYZ")) < 1e-4
