"""The Inspect panel shows what an animator needs, and never fails to draw.

The bpy module cannot draw a panel, so each draw() is called with a stand-in whose layout records the
labels (text, icon, and whether the row is red), with the real context of a scene built in code.
"""

import math
from types import SimpleNamespace

import bpy
import pytest

from rotation_doctor.panels import inspect

ALL_PANELS = inspect.classes  # the same panels in the 3D Viewport, the Graph Editor and the Dope Sheet
SUB_PANELS = [panel for panel in ALL_PANELS if getattr(panel, "bl_parent_id", "")]


ICONS = set(bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys())


class Layout:
    """Records ``label`` calls; every other layout call returns a child layout that records too."""

    def __init__(self, labels, parent_alert=False):
        self._labels = labels
        self.alert = parent_alert

    def label(self, text="", icon="NONE"):
        assert icon in ICONS, f"Blender has no icon {icon!r}"  # the real label() would raise
        self._labels.append(SimpleNamespace(text=text, icon=icon, alert=self.alert))

    def __getattr__(self, name):  # row(), column(), box(), split(), separator(), ...
        return lambda *args, **kwargs: Layout(self._labels, self.alert)


def draw(panel_class, context=None):
    labels = []
    panel_class.draw(SimpleNamespace(layout=Layout(labels)), context or bpy.context)
    return labels


def texts(labels):
    return [label.text for label in labels]


def add_object(name="Thing", data=None):
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj


def add_rig():
    rig = add_object("Rig", bpy.data.armatures.new("Rig"))
    bpy.ops.object.mode_set(mode="EDIT")
    bone = rig.data.edit_bones.new("Forearm")
    bone.tail = (0.0, 1.0, 0.0)
    bpy.ops.object.mode_set(mode="OBJECT")
    return rig


def test_no_active_object_says_so_and_hides_the_details(empty_scene):
    assert texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect)) == [
        "No active object: select one first"]
    assert not any(panel.poll(bpy.context) for panel in SUB_PANELS)


def test_quaternion_object_shows_every_mode(empty_scene):
    obj = add_object()
    obj.rotation_mode = "QUATERNION"
    half = math.radians(45.0) / 2.0
    obj.rotation_quaternion = (math.cos(half), 0.0, 0.0, math.sin(half))  # 45 degrees about Z
    empty_scene.frame_set(7)

    main = texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect))
    assert main[:3] == ["Thing", "Frame 7", "Mode: Quaternion (WXYZ)"]
    assert main[3:] == ["W 0.9239", "X 0.0000", "Y 0.0000", "Z 0.3827", "Relative to the world"]

    euler = draw(inspect.VIEW3D_PT_rotation_doctor_inspect_euler)
    rows = [label.text for label in euler]
    assert rows[:5] == ["Order", "X\u00b0", "Y\u00b0", "Z\u00b0", "Margin"]  # degrees: "-175.0" fits, "-175.0°" not
    xyz = rows[5:10]
    assert xyz == ["\u25cb XYZ", "0.0", "0.0", "45.0", "90.0\u00b0"]  # hollow: not the object's mode
    assert [label.text[2:] for label in euler[5::5]] == list(bpy.types.Object.bl_rna.properties[
        "rotation_mode"].enum_items.keys())[1:7]
    assert not any(label.alert for label in euler)

    assert texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect_axis_angle)) == [
        "Angle 45.00\u00b0", "X 0.000", "Y 0.000", "Z 1.000"]
    assert texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect_quaternion)) == main[3:7]
    c, s = f"{math.cos(math.radians(45)):.3f}", f"{math.sin(math.radians(45)):.3f}"
    assert texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect_matrix)) == [
        "X axis", c, s, "0.000", "Y axis", f"-{s}", c, "0.000", "Z axis", "0.000", "0.000", "1.000"]


def test_euler_order_near_gimbal_lock_is_red(empty_scene):
    obj = add_object()
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (math.radians(400.0), math.radians(85.0), 0.0)  # an extra turn on X

    main = texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect))
    assert main[2:] == ["Mode: XYZ Euler", "X 400.00\u00b0", "Y 85.00\u00b0", "Z 0.00\u00b0", "Relative to the world"]
    euler = draw(inspect.VIEW3D_PT_rotation_doctor_inspect_euler)
    xyz = [label for label in euler if label.text.endswith("XYZ")][0]
    row = euler[euler.index(xyz):euler.index(xyz) + 5]
    # The object's own order (filled mark), the stored angles, extra turn kept, and 5 degrees from lock:
    # flagged.
    assert [label.text for label in row] == ["\u25cf XYZ", "400.0", "85.0", "0.0", "5.0\u00b0"]
    assert all(label.alert for label in row)
    assert euler[-1].text == "Red: within 10\u00b0 of gimbal lock" and euler[-1].icon == "ERROR"


def test_armature_in_edit_mode_shows_the_object(empty_scene):
    add_rig()
    bpy.ops.object.mode_set(mode="EDIT")
    assert bpy.context.mode == "EDIT_ARMATURE"
    for panel in ALL_PANELS:
        assert draw(panel), panel
    assert "Bone rotations show in Pose Mode" in texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect))


def test_pose_mode_shows_the_active_bone(empty_scene):
    rig = add_rig()
    bpy.ops.object.mode_set(mode="POSE")
    assert texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect)) == [
        "No active bone: click a bone first"]

    rig.data.bones.active = rig.data.bones["Forearm"]
    bone = rig.pose.bones["Forearm"]
    bone.rotation_mode = "AXIS_ANGLE"
    bone.rotation_axis_angle = (math.radians(30.0), 0.0, 0.0, 2.0)  # the stored axis need not be unit
    main = texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect))
    assert main[0] == "Forearm" and main[2] == "Mode: Axis Angle"
    assert main[3:] == ["Angle 30.00\u00b0", "X 0.000", "Y 0.000", "Z 2.000",
                        "Relative to the bone's rest pose"]
    assert texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect_quaternion)) == [
        f"W {math.cos(math.radians(15)):.4f}", "X 0.0000", "Y 0.0000", f"Z {math.sin(math.radians(15)):.4f}"]


@pytest.mark.parametrize("mode", ["QUATERNION", "AXIS_ANGLE"])
def test_degenerate_stored_values_draw_a_message_not_a_traceback(empty_scene, mode):
    obj = add_object()
    obj.rotation_mode = mode
    obj.rotation_quaternion = (0.0, 0.0, 0.0, 0.0)
    obj.rotation_axis_angle = (0.0, 0.0, 0.0, 0.0)
    for panel in ALL_PANELS:
        draw(panel)  # must not raise, whatever rotmath makes of a zero quaternion or axis


class CallsLayout:
    """Records the name of every layout call (row, column, label, prop, ...), children's too, in order."""

    def __init__(self, calls):
        self._calls = calls

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self._calls.append(name)
            return CallsLayout(self._calls)
        return call


def draw_calls(panel_class):
    calls = []
    panel_class.draw(SimpleNamespace(layout=CallsLayout(calls)), bpy.context)
    return calls


def test_inspect_keeps_its_height_when_the_active_target_changes_between_an_object_and_a_bone(empty_scene):
    """Blender slides a panel's sub-panels to their new place when the panel's height changes, a step
    per redraw: in a real window the first redraw after the change drew the Euler Orders header over
    the Copy As / Paste From row. A click on a finding selects a bone: the panel keeps its height."""
    rig = add_rig()
    thing = add_object()
    thing.parent = rig
    thing.rotation_mode = rig.pose.bones["Forearm"].rotation_mode = "QUATERNION"
    bpy.context.view_layer.objects.active = thing
    for_object = draw_calls(inspect.VIEW3D_PT_rotation_doctor_inspect)
    assert "Relative to its parent" in texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect))

    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="POSE")
    rig.data.bones.active = rig.data.bones["Forearm"]
    for_bone = draw_calls(inspect.VIEW3D_PT_rotation_doctor_inspect)

    assert "Relative to the bone's rest pose" in texts(draw(inspect.VIEW3D_PT_rotation_doctor_inspect))
    assert for_bone == for_object and for_object.count("label") >= 5  # the same rows, one for one
