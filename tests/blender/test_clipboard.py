"""Copy As and Paste From in the Inspect panel: the active rotation in another tool's terms, and back.

The operators run with the real context of scenes built in code. In background mode Blender has no
system clipboard (``window_manager.clipboard`` reads back empty), so what Copy As copied is read from
its report (printed to stdout in background, as the status bar shows it), and Paste From is given the
text through its ``text`` property, which it reads instead of the clipboard when set.
"""

import math
import re
import tomllib
from pathlib import Path
from types import SimpleNamespace

import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor import animio, rotmath
from rotation_doctor.panels import common, inspect
from rotation_doctor.rotmath import PRESETS, Convention, parse_literal, translate

BLENDER_EULER = {order: Convention(f"Blender {order}", "euler", euler_sequence=order) for order in rotmath.EULER_ORDERS}
COPIED = re.compile(r"Info: Copied (?P<target>.+) as (?P<tool>[^:]+): (?P<literal>.+)")


@pytest.fixture
def registered(empty_scene):
    rotation_doctor.register()
    yield empty_scene
    rotation_doctor.unregister()


def active_empty(name="Thing"):
    obj = rigs.new_empty(name)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def copy_as(convention, capfd):
    """Run Copy As; returns (target label, tool label, literal) from its report."""
    capfd.readouterr()
    assert bpy.ops.rotation_doctor.copy_rotation_as(convention=convention) == {"FINISHED"}
    lines = [COPIED.match(line) for line in capfd.readouterr().out.splitlines()]
    found = [match for match in lines if match]
    assert len(found) == 1
    return found[0]["target"], found[0]["tool"], found[0]["literal"]


def quaternion_of(rna):
    mode = rna.rotation_mode
    storage = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(mode, "rotation_euler")
    return rotmath.to_quaternion(tuple(getattr(rna, storage)), mode)


def assert_same_rotation(q, expected, atol=1e-6):
    q, expected = np.asarray(q), np.asarray(expected)
    assert np.abs(q - np.sign(q @ expected) * expected).max() < atol, (q, expected)


def key_values(obj):
    """Every key of the object's curves: (path, index, frame, value, handles)."""
    return sorted((fcurve.data_path, fcurve.array_index, tuple(point.co), tuple(point.handle_left),
                   tuple(point.handle_right))
                  for fcurve in (animio.action_compat.fcurves_of(obj) or ()) for point in fcurve.keyframe_points)


# --- Copy As -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("preset", list(PRESETS))
def test_copy_as_writes_the_tools_literal_of_the_rotation_at_the_current_frame(registered, capfd, preset):
    obj = active_empty()
    rigs.key_rotation(obj, "QUATERNION", [1, 11], [(1, 0, 0, 0), (0.5, 0.5, -0.5, 0.5)])
    registered.frame_set(6)  # half way: neither key's value
    now = np.array(obj.rotation_quaternion)
    assert np.abs(now - [1, 0, 0, 0]).max() > 0.1

    target, _tool, literal = copy_as(preset, capfd)

    assert target == "Thing"
    digits = 5 if PRESETS[preset].degrees else 7  # as many as float32 storage has
    assert literal == rotmath.format_literal(translate(now, "blender", preset), preset, digits=digits)
    np.testing.assert_allclose(parse_literal(literal, preset), translate(now, "blender", preset), atol=1e-6)


def test_copy_as_unity_and_threejs_read_like_their_code(registered, capfd):
    obj = active_empty()
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (0.0, 0.0, math.radians(90))  # a quarter turn to the left about Blender's up axis
    assert copy_as("unity", capfd)[1:] == ("Unity", "Quaternion.Euler(0f, -90f, 0f)")
    assert copy_as("unreal", capfd)[1:] == ("Unreal", "FRotator(0, -90, 0)")
    # (A quarter turn about the up axis is three.js XYZ's gimbal lock: a smaller turn reads plainly.)
    obj.rotation_euler = (0.0, 0.0, math.radians(30))
    assert copy_as("threejs", capfd)[1:] == ("three.js", "new THREE.Euler(0, 0.5235988, 0, 'XYZ')")


def test_copy_as_takes_the_active_bone_in_pose_mode(registered, capfd):
    rig = rigs.new_armature(["Arm", "Leg"])
    bpy.ops.object.mode_set(mode="POSE")
    rig.data.bones.active = rig.data.bones["Leg"]
    leg = rig.pose.bones["Leg"]
    leg.rotation_mode = "ZXY"
    leg.rotation_euler = (0.3, -0.2, 1.0)

    target, _tool, literal = copy_as("maya", capfd)

    assert target == "Rig / Leg"
    np.testing.assert_allclose(parse_literal(literal, "maya"),
                               translate((0.3, -0.2, 1.0), BLENDER_EULER["ZXY"], "maya"), atol=1e-5)


def test_copy_as_needs_an_active_object(registered):
    assert not bpy.ops.rotation_doctor.copy_rotation_as.poll()
    assert not bpy.ops.rotation_doctor.paste_rotation_from.poll()


# --- Paste From --------------------------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "ZXY", "AXIS_ANGLE"])
def test_paste_from_sets_the_rotation_in_the_targets_own_mode_and_leaves_keys(registered, capfd, mode):
    obj = active_empty()
    rigs.key_rotation(obj, mode, [1, 10], rigs.random_smooth_values(mode, 2, np.random.default_rng(1)))
    keys_before = key_values(obj)
    capfd.readouterr()

    done = bpy.ops.rotation_doctor.paste_rotation_from(convention="unity", text="Quaternion.Euler(10f, 20f, 30f)")

    assert done == {"FINISHED"}
    assert obj.rotation_mode == mode
    assert_same_rotation(quaternion_of(obj), translate([10, 20, 30], "unity", "blender"))
    assert key_values(obj) == keys_before
    assert (f"Info: Set Thing from Unity Quaternion.Euler(10f, 20f, 30f) in its own mode {mode} "
            "(keyframes unchanged: insert a key to keep it past this frame)") in capfd.readouterr().out


def test_paste_from_sets_the_active_bone_in_pose_mode(registered, capfd):
    rig = rigs.new_armature(["Arm", "Leg"])
    rigs.key_rotation(rig.pose.bones["Leg"], "XYZ", [1, 10], [(0, 0, 0), (1, 0, 0)])  # another bone's keys
    bpy.ops.object.mode_set(mode="POSE")
    rig.data.bones.active = rig.data.bones["Arm"]
    arm = rig.pose.bones["Arm"]
    arm.rotation_mode = "YZX"
    capfd.readouterr()

    bpy.ops.rotation_doctor.paste_rotation_from(convention="unreal", text="FRotator(10, 20, 30)")

    assert_same_rotation(quaternion_of(arm), translate([10, 20, 30], "unreal", "blender"))
    assert arm.rotation_mode == "YZX"
    assert "Info: Set Rig / Arm from Unreal FRotator(10, 20, 30) in its own mode YZX (not animated)" in \
        capfd.readouterr().out


def test_paste_from_reads_plain_numbers_and_keeps_the_extra_turns_of_euler(registered):
    obj = active_empty()
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (0.0, 0.0, 2 * math.pi + 0.1)  # one extra turn about Z
    half = (math.pi / 2 + 0.3) / 2
    bpy.ops.rotation_doctor.paste_rotation_from(convention="gltf", text=f"0 {math.sin(half)} 0 {math.cos(half)}")
    np.testing.assert_allclose(tuple(obj.rotation_euler), (0.0, 0.0, 2 * math.pi + math.pi / 2 + 0.3), atol=1e-6)


@pytest.mark.parametrize("preset", list(PRESETS))
def test_what_copy_as_copies_paste_from_restores(registered, capfd, preset):
    source = active_empty("Source")
    source.rotation_mode = "QUATERNION"
    q = np.array([0.3, -0.5, 0.7, 0.4])
    source.rotation_quaternion = tuple(q / np.linalg.norm(q))
    _target, _tool, literal = copy_as(preset, capfd)
    copy = active_empty("Copy")
    copy.rotation_mode = "YXZ"

    bpy.ops.rotation_doctor.paste_rotation_from(convention=preset, text=literal)

    assert_same_rotation(quaternion_of(copy), quaternion_of(source), atol=2e-6)


def test_unreadable_text_is_refused_saying_why_and_changes_nothing(registered):
    obj = active_empty()
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (0.1, 0.2, 0.3)
    with pytest.raises(RuntimeError, match=r"unity: expected 3 numbers \(x, y, z\), found 2 in "
                                           r"'Quaternion.Euler\(10f, 20f\)'"):
        bpy.ops.rotation_doctor.paste_rotation_from(convention="unity", text="Quaternion.Euler(10f, 20f)")
    with pytest.raises(RuntimeError, match=r"gltf: zero quaternion is no rotation"):
        bpy.ops.rotation_doctor.paste_rotation_from(convention="gltf", text="[0, 0, 0, 0]")
    with pytest.raises(RuntimeError, match=r"The clipboard is empty"):
        bpy.ops.rotation_doctor.paste_rotation_from(convention="unity")  # background Blender has no clipboard
    np.testing.assert_allclose(tuple(obj.rotation_euler), (0.1, 0.2, 0.3), atol=1e-7)


def test_paste_from_is_undoable(registered):
    obj = active_empty()
    obj.rotation_mode = "XYZ"
    bpy.ops.ed.undo_push(message="before paste")
    bpy.ops.rotation_doctor.paste_rotation_from("EXEC_DEFAULT", True, convention="unity", text="10 20 30")
    assert tuple(obj.rotation_euler) != (0.0, 0.0, 0.0)
    bpy.ops.ed.undo()
    assert tuple(bpy.data.objects["Thing"].rotation_euler) == (0.0, 0.0, 0.0)


# --- the panel, the setting and the manifest ---------------------------------------------------------

class Recorder:
    """A stand-in layout that records prop and operator calls (see test_panels.py for the full one)."""

    def __init__(self, record):
        self.__dict__["record"] = record

    def __setattr__(self, name, value):
        pass

    def prop(self, data, name, text=None, **_kwargs):
        assert data.bl_rna.properties[name].description
        self.record.append(("prop", name))

    def operator(self, idname, text="", icon="NONE", **_kwargs):
        button = SimpleNamespace(idname=idname)
        self.record.append(("operator", idname, text, button))
        return button

    def __getattr__(self, name):  # label, row, column, ...
        return lambda *args, **kwargs: Recorder(self.record)


def test_the_inspect_panel_has_the_convention_and_both_buttons(registered, capfd):
    obj = active_empty()
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (0.0, 0.0, math.radians(90))
    registered.rotation_doctor.clipboard_convention = "unreal"
    record = []
    panel = getattr(inspect, common.panel_idname("VIEW3D", "inspect"))
    panel.draw(SimpleNamespace(layout=Recorder(record)), bpy.context)

    assert ("prop", "clipboard_convention") in record
    buttons = {item[2]: item[3] for item in record if item[0] == "operator"}
    assert set(buttons) >= {"Copy As", "Paste From"}
    assert buttons["Copy As"].convention == buttons["Paste From"].convention == "unreal"
    assert copy_as(buttons["Copy As"].convention, capfd)[2] == "FRotator(0, -90, 0)"


def test_the_manifest_declares_the_clipboard_permission():
    manifest = tomllib.loads((Path(rotation_doctor.__file__).parent / "blender_manifest.toml").read_text())
    reason = manifest["permissions"]["clipboard"]
    assert 0 < len(reason) <= 64 and reason[-1].isalnum()


@pytest.mark.parametrize("convention, expected", [
    ("gltf", "glTF node rotation (rest included)"), ("threejs", "glTF node rotation (rest included)"),
    ("unity", "Blender basis, in Unity axes"), ("blender", "Blender basis, in Blender axes")])
def test_the_inspect_panel_says_which_rotation_copy_as_copies_of_a_bone(registered, convention, expected):
    rig = rigs.new_armature(["Arm"])
    bpy.ops.object.mode_set(mode="POSE")
    rig.data.bones.active = rig.data.bones["Arm"]
    registered.rotation_doctor.clipboard_convention = convention
    labels = []

    class Labels(Recorder):
        def label(self, text="", **_kwargs):
            labels.append(text)

        def __getattr__(self, name):
            return lambda *args, **kwargs: Labels(self.record)

    panel = getattr(inspect, common.panel_idname("VIEW3D", "inspect"))
    panel.draw(SimpleNamespace(layout=Labels([])), bpy.context)
    assert expected in labels
    bpy.ops.object.mode_set(mode="OBJECT")
    panel.draw(SimpleNamespace(layout=Labels([])), bpy.context)
    assert "Rotation relative to the parent" in labels
