"""Trust audit of issue 21's fixes: scenes no test had built, each measured with Blender's own
evaluation against what the report says."""

import json

import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import animio
from rotation_doctor.cli import batch
from rotation_doctor.operations import fixes

FRAMES = np.arange(1, 41)


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 40
    yield empty_scene


def _file_of_modes(tmp_path, modes):
    """A .blend with one bone per mode keyed every frame, smooth (nothing to fix)."""
    rng = np.random.default_rng(5)
    rig = rigs.new_armature(list(modes))
    for mode in modes:
        rigs.key_rotation(rig.pose.bones[mode], mode, FRAMES,
                          rigs.random_smooth_values(mode, len(FRAMES), rng, step_deg=3.0))
    path = tmp_path / "modes.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


@pytest.mark.parametrize("fix, modes, applies_to", [
    ("--flips", ("XYZ", "ZXY", "AXIS_ANGLE"), "quaternion"),
    ("--euler", ("QUATERNION", "AXIS_ANGLE"), "Euler")])
def test_a_fix_that_applies_to_no_target_is_not_a_skip_and_strict_passes(tmp_path, capsys, fix, modes, applies_to):
    path, report_path = _file_of_modes(tmp_path, modes), tmp_path / "fix.json"
    before = path.read_bytes()

    status = batch.main(["fix", str(path), fix, "-o", str(tmp_path / "out.blend"), "--json", str(report_path),
                         "--strict"])

    assert status == 0
    assert f"{path}: Not applicable: no {applies_to} targets" in capsys.readouterr().out
    report = json.loads(report_path.read_text())
    assert report["summary"]["skipped"] == 0 and report["files"][0]["targets"] == []
    assert path.read_bytes() == before


def test_a_fix_of_a_mixed_rig_reports_the_targets_it_is_for_and_leaves_out_the_others(tmp_path):
    _file_of_modes(tmp_path, ("QUATERNION", "XYZ", "AXIS_ANGLE"))
    rig = bpy.data.objects["Rig"]
    targets = [animio.RotationTarget(rig, name) for name in ("QUATERNION", "XYZ", "AXIS_ANGLE")]

    flips, euler = fixes.fix_quaternion_flips(targets), fixes.euler_filter(targets)

    assert [(r.label, r.status.value) for r in flips.results] == [("Rig / QUATERNION", "unchanged")]
    assert [(r.label, r.status.value) for r in euler.results] == [("Rig / XYZ", "unchanged")]
    assert "skipped" not in flips.summary() + euler.summary()
    assert fixes.fix_quaternion_flips(targets[1:]).summary() == "Not applicable: no quaternion targets"


def test_fix_of_an_axis_angle_file_says_neither_fix_applies(tmp_path, capsys):
    path = _file_of_modes(tmp_path, ("AXIS_ANGLE",))

    assert batch.main(["fix", str(path), "-o", str(tmp_path / "out.blend"), "--strict", "--quiet"]) == 0
    assert "Not applicable: no quaternion or Euler targets" in capsys.readouterr().out
