"""Every target is accounted for, and nothing is changed that was not measured (issue 21, round three).

Scenes that Blender allows and that the operations used to get wrong without a word: a keyed
``rotation_mode`` (the played motion switches between two modes' curves), objects animated only by
NLA strips, the takes an FBX import leaves for objects deleted since, and files with several takes
for Simplify and Clean Up. Each test judges the result by what Blender plays (``scene.frame_set``
with sub-frames) before and after, and checks refused targets' curves bit for bit.
"""

import json

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio, rotmath
from rotation_doctor.animio import action_compat
from rotation_doctor.operations import (analysis, cleanup, conversion, fixes, rebake, simplify, visualbake)
from rotation_doctor.operations.report import Code, Status
from test_batch import run_module

SCENE = (1, 40)
SHARED_DATA = __import__("pathlib").Path(__file__).resolve().parents[3] / "shared" / "data"


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = SCENE
    yield empty_scene


def _played(rnas, frames):
    return rigs.evaluated_rotations(rnas, frames)


def _worst(before, after):
    return rotmath.angle_between(before, after).max(axis=0)  # per rna


def _every_curve(obj):
    """Every curve of every action (data path, index, and its keys with their handles and types)."""
    found = {}
    for action in bpy.data.actions:
        slots = list(getattr(action, "slots", [None]))
        for slot in slots:
            container = action_compat.action_container(action, slot)
            for fc in (container.fcurves if container is not None else ()):
                keys = animio.read_fcurve_keys(fc)
                found[(action.name, getattr(slot, "identifier", None), fc.data_path, fc.array_index)] = (
                    keys.co.tobytes(), keys.handle_left.tobytes(), keys.handle_right.tobytes(),
                    keys.interpolation.tobytes())
    return found


# --- case 5: a keyed rotation_mode ---------------------------------------------------------------------

def _mode_switching(rna, owner):
    """`rna` keyed in XYZ and in QUATERNION (two different motions) and its rotation_mode keyed: XYZ at
    frame 1, QUATERNION from frame 20 on (a CONSTANT step, as Blender keys enums)."""
    rng = np.random.default_rng(5)
    rigs.key_rotation(rna, "QUATERNION", [1, 20, 40], rigs.random_smooth_values("QUATERNION", 3, rng))
    rigs.key_rotation(rna, "XYZ", [1, 20, 40], rigs.random_smooth_values("XYZ", 3, rng, step_deg=60))
    rna.rotation_mode = "XYZ"
    rna.keyframe_insert("rotation_mode", frame=1)
    rna.rotation_mode = "QUATERNION"
    rna.keyframe_insert("rotation_mode", frame=20)
    bpy.context.scene.frame_set(1)
    assert rna.rotation_mode == "XYZ"
    return owner


def _played_from_one_state(rna, frames):
    """What Blender plays at `frames`, one after the other, from one starting state. With a keyed mode
    what a frame plays depends on the frames played before it (setting rotation_mode converts the values
    the curves have just written): frame 10 played two poses over 80 degrees apart, before and after
    frame 30. So playback is compared from the same start only."""
    rna.rotation_mode = "XYZ"
    rna.rotation_euler, rna.rotation_quaternion = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    return _played([rna], frames)


def _edits(target):
    """Every operation there is, each as (name, run on [target])."""
    return [
        ("analyze", lambda t: analysis.analyze_targets(t)),
        ("convert", lambda t: conversion.convert_targets(t, conversion.ConversionOptions("ZXY"))),
        ("convert keys", lambda t: conversion.convert_targets(t, conversion.ConversionOptions("ZXY", "KEYS"))),
        ("flips", fixes.fix_quaternion_flips),
        ("euler", fixes.euler_filter),
        ("rebake", lambda t: rebake.rebake_targets(t, rebake.RebakeOptions("SLERP"))),
        ("simplify", lambda t: simplify.simplify_targets(t, simplify.SimplifyOptions())),
        ("bake visual", lambda t: visualbake.bake_visual(t, visualbake.BakeOptions())),
        ("cleanup", lambda t: cleanup.clean_up(t)),
    ]


@pytest.mark.parametrize("bone", [False, True], ids=["object", "bone"])
def test_a_target_whose_rotation_mode_is_keyed_is_refused_by_every_operation_and_left_as_it_was(bone):
    if bone:
        rig = rigs.new_armature(["Arm"])
        owner, rna, target = rig, rig.pose.bones["Arm"], animio.RotationTarget(rig, "Arm")
    else:
        owner = rna = rigs.new_empty("Switcher")
        target = animio.RotationTarget(owner)
    _mode_switching(rna, owner)
    check = rigs.check_frames([1, 20, 40], *SCENE, seed=5)
    before, curves = _played_from_one_state(rna, check), _every_curve(owner)
    swing = _worst(before, np.roll(before, 1, axis=0))[0]
    assert swing > 20.0  # the motion plays, and switches mode at frame 20

    for name, run in _edits(target):
        report = run([target])
        results = [r for r in report.results if r.label == target.label]
        assert results and all(r.status is Status.SKIPPED for r in results), name
        reason = results[0].reason
        assert reason.code is Code.MODE_ANIMATED, (name, reason)
        assert "rotation mode is animated" in reason and "remove that curve" in reason, name
        assert "\n" not in reason
        assert _every_curve(owner) == curves, name  # bit for bit
        assert _worst(before, _played_from_one_state(rna, check))[0] == 0.0, name


def test_the_command_line_lists_a_keyed_rotation_mode_as_skipped_with_the_reason(tmp_path):
    _mode_switching(rigs.new_empty("Switcher"), None)
    path = tmp_path / "switch.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    for command in (("analyze",), ("convert", "--to", "QUATERNION", "-o", tmp_path / "out.blend"),
                    ("simplify", "-o", tmp_path / "out.blend")):
        report = tmp_path / "report.json"
        done = run_module(command[0], path, *command[1:], "--json", report, "--quiet", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        entry, = json.loads(report.read_text())["files"][0]["targets"]
        assert entry["object"] == "Switcher" and entry["status"] == "skipped", command
        assert "rotation mode is animated" in entry["reason"], command
