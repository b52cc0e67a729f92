"""The sidebar stays honest: after Ctrl+Z it shows what it showed before the operation, after Ctrl+Shift+Z
the result again; the analysis knows when the curves changed since it ran; one scope for every button,
shown beside it; the findings list starts with nothing chosen and sorts the way Blender's lists do;
a finding's frames are brought into view; long work shows its progress.

Undo here is Blender's own (``ed.undo_push`` / ``ed.undo`` / ``ed.redo``), with the operators called as a
button click calls them: with an undo step of their own (``'EXEC_DEFAULT', True``). The panels are drawn
with the recording stand-in of test_panels.py.
"""

import bpy
import numpy as np
import pytest

from rotation_doctor import animio
from rotation_doctor.operators import findings as findings_operators
from rotation_doctor.settings import freshness
from rotation_doctor.operators.scope import Progress
from rotation_doctor.panels import diagnose, operations, timeline
from test_panels import buttons, draw, list_stand_in, panel, registered, texts, troubled_rig  # noqa: F401


def sidebar_texts():
    """Every label of Diagnose, Rotation Order, Convert, Fix and Re-bake, and the rows of the list."""
    shown = {}
    for module, name in ((diagnose, "diagnose"), (diagnose, "diagnose_order"), (operations, "convert"),
                         (operations, "fix"), (operations, "rebake")):
        record = draw(panel(module, name))
        shown[name] = texts(record)
        lists = [item for item in record if item.call == "template_list"]
        if lists:
            shown[name + " list"] = [(f.label, f.kind, f.frame_start) for f in lists[0].items]
    return shown


def curves():
    """Every rotation key of the rig: {(bone, property, index): co array}."""
    rig = bpy.context.scene.objects["Rig"]
    keys = {}
    for bone in rig.pose.bones:
        target = animio.RotationTarget(rig, bone.name)
        for prop in ("rotation_quaternion", "rotation_euler", "rotation_axis_angle"):
            for index, fcurve in enumerate(animio.rotation_fcurves(target, prop)):
                if fcurve is not None:
                    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
                    fcurve.keyframe_points.foreach_get("co", co)
                    keys[(bone.name, prop, index)] = co
    return keys


def same_curves(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def click(idname, **properties):
    """What a click on a button does: the operator with an undo step of its own."""
    module, name = idname.split(".")
    return getattr(getattr(bpy.ops, module), name)("EXEC_DEFAULT", True, **properties)


def analysed_rig_with_undo_steps():
    troubled_rig()
    bpy.ops.ed.undo_push(message="rig")
    analyze = buttons(draw(panel(diagnose, "diagnose")))["rotation_doctor.analyze"]
    assert click("rotation_doctor.analyze", **analyze.properties) == {"FINISHED"}


OPERATIONS = {
    "fix": ("fix", "rotation_doctor.fix_quaternion_flips", "Removed 4 flips on 1 target"),
    "convert": ("convert", "rotation_doctor.convert_rotation_mode", "Converted 2 targets"),
    "rebake": ("rebake", "rotation_doctor.rebake", "Re-baked 3 targets"),
}


@pytest.mark.parametrize("operation", sorted(OPERATIONS))
def test_undo_shows_what_the_panels_showed_before_and_redo_the_result(registered, operation):
    analysed_rig_with_undo_steps()
    before, curves_before = sidebar_texts(), curves()
    assert "3 targets analysed" in before["diagnose"] and len(before["diagnose list"]) == 6

    panel_name, idname, result_line = OPERATIONS[operation]
    button = buttons(draw(panel(operations, panel_name)))[idname]
    assert click(idname, **button.properties) == {"FINISHED"}
    after, curves_after = sidebar_texts(), curves()
    assert result_line in after[panel_name]
    # the findings are counted again after the edit, in its undo step: what is left, not "analyse again"
    label = getattr(bpy.types, idname.replace("rotation_doctor.", "ROTATION_DOCTOR_OT_")).bl_label
    assert f"Counted again after {label}" in after["diagnose"]
    assert "Animation changed since the analysis" not in after["diagnose"]
    assert after.get("diagnose list", []) != before["diagnose list"]
    assert not same_curves(curves_before, curves_after)

    bpy.ops.ed.undo()
    assert sidebar_texts() == before
    assert same_curves(curves(), curves_before)

    bpy.ops.ed.redo()
    assert sidebar_texts() == after
    assert same_curves(curves(), curves_after)


def test_undo_after_analysing_twice_brings_back_the_first_analysis_not_nothing(registered):
    analysed_rig_with_undo_steps()
    first = sidebar_texts()
    assert click("rotation_doctor.fix_quaternion_flips", scope="ALL") == {"FINISHED"}
    assert click("rotation_doctor.analyze", scope="ALL") == {"FINISHED"}
    assert "diagnose list" in sidebar_texts() and len(sidebar_texts()["diagnose list"]) == 2
    bpy.ops.ed.undo()  # the second analysis
    bpy.ops.ed.undo()  # the fix
    assert sidebar_texts() == first


def test_the_analysis_knows_the_curves_changed_by_hand_and_back(registered):
    rig = troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    assert freshness.changed_targets(registered) == frozenset()
    [fcurve] = [f for f in animio.rotation_fcurves(animio.RotationTarget(rig, "Head"), "rotation_euler")
                if f is not None][2:3]
    key = fcurve.keyframe_points[1]
    old = key.co[1]
    key.co[1] = old + 0.5
    bpy.context.view_layer.update()  # as after any edit: a depsgraph update of the action
    assert freshness.changed_targets(registered) == {("Rig", "Head")}
    labels = texts(draw(panel(diagnose, "diagnose")))
    assert labels[1:3] == ["Animation changed since the analysis", "1 target changed: analyse again"]
    # The timeline marks only what the analysis still describes.
    everything = type("Space", (), {"dopesheet": type("Sheet", (), {"show_only_selected": False})()})()
    assert {f.bone_name for f in timeline.findings_in_view(bpy.context, everything)} == {"Arm", "Spine"}
    key.co[1] = old
    bpy.context.view_layer.update()
    assert freshness.changed_targets(registered) == frozenset()
    assert "3 targets analysed" in texts(draw(panel(diagnose, "diagnose")))


def test_a_fix_that_changes_nothing_leaves_the_findings_current(registered):
    troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    assert bpy.ops.rotation_doctor.fix_quaternion_flips(scope="ALL") == {"FINISHED"}
    assert bpy.ops.rotation_doctor.analyze(scope="ALL") == {"FINISHED"}
    assert bpy.ops.rotation_doctor.fix_quaternion_flips(scope="ALL") == {"CANCELLED"}  # no flips left
    assert freshness.changed_targets(registered) == frozenset()
    assert "diagnose list" in sidebar_texts()


# --- scopes and labels -------------------------------------------------------------------------------

def test_every_operation_starts_with_scope_all_shown_beside_its_button(registered):
    troubled_rig()
    settings = registered.rotation_doctor
    for module, name, scope_name, idname in (
            (diagnose, "diagnose", "analysis_scope", "rotation_doctor.analyze"),
            (operations, "convert", "convert_scope", "rotation_doctor.convert_rotation_mode"),
            (operations, "fix", "fix_scope", "rotation_doctor.fix_quaternion_flips"),
            (operations, "fix", "fix_scope", "rotation_doctor.euler_filter"),
            (operations, "rebake", "rebake_scope", "rotation_doctor.rebake")):
        assert getattr(settings, scope_name) == "ALL", scope_name
        record = draw(panel(module, name))
        calls = [(item.call, getattr(item, "idname", getattr(item, "name", None))) for item in record]
        at = calls.index(("operator", idname))
        assert calls[at + 1] == ("prop", scope_name), name  # the scope drop-down, right after the button
        assert buttons(record)[idname].properties["scope"] == "ALL"
    # The button's tooltip says how many targets that is.
    description = bpy.types.ROTATION_DOCTOR_OT_fix_quaternion_flips.description(
        bpy.context, type("Properties", (), {"scope": "ALL"})())
    assert description.endswith("Scope All: 3 targets with rotation animation")


def test_rotation_order_in_object_mode_says_to_select_a_bone_in_pose_mode(registered):
    troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    bpy.ops.object.mode_set(mode="OBJECT")
    assert texts(draw(panel(diagnose, "diagnose_order"))) == ["Select a bone in Pose Mode",
                                                               "to rank its Euler orders"]


def test_a_clean_analysis_and_a_timeline_that_hides_everything_say_so(registered):
    rig = troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    bpy.ops.object.mode_set(mode="OBJECT")
    rig.select_set(False)
    timeline_area = next(a for a in bpy.context.screen.areas if a.type == "DOPESHEET_EDITOR")
    assert timeline_area.spaces.active.dopesheet.show_only_selected  # the Timeline's default
    labels = texts(draw(panel(diagnose, "diagnose")))
    assert labels[-2:] == ["Timeline: Only Show Selected", "Select bones to see their marks"]
    rig.select_set(True)
    assert "Timeline: Only Show Selected" not in texts(draw(panel(diagnose, "diagnose")))


# --- the findings list -------------------------------------------------------------------------------

def order_of(settings, **list_settings):
    flags, order = diagnose.ROTATION_DOCTOR_UL_findings.filter_items(
        list_stand_in(**list_settings), bpy.context, settings, "findings")
    shown = sorted((position, index) for index, position in enumerate(order) if flags[index])
    return [settings.findings[index] for _position, index in shown]


def test_the_list_starts_with_nothing_chosen_ordered_by_target_then_frame(registered):
    troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    settings = registered.rotation_doctor
    assert settings.findings_index == -1
    rows = [(f.label, f.frame_start) for f in order_of(settings)]
    assert rows == sorted(rows) and [label for label, _ in rows] == ["Rig / Arm", "Rig / Head"] + ["Rig / Spine"] * 4


def test_the_list_sorts_by_frame_severity_and_name(registered):
    troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    settings = registered.rotation_doctor
    by_frame = [f.frame_start for f in order_of(settings, sort_by="FRAME")]
    assert by_frame == sorted(by_frame)
    by_severity = [f.kind for f in order_of(settings, sort_by="SEVERITY")]
    assert by_severity == ["FLIP"] * 4 + ["DISCONTINUITY", "GIMBAL"]
    by_name = [f.bone_name for f in order_of(settings, use_filter_sort_alpha=True)]
    assert by_name == ["Arm", "Head"] + ["Spine"] * 4
    # Kind toggles still filter a sorted list.
    settings.findings_filter = {"GIMBAL", "DISCONTINUITY"}
    assert [f.kind for f in order_of(settings, sort_by="SEVERITY")] == ["DISCONTINUITY", "GIMBAL"]
    assert "sort_by" in diagnose.ROTATION_DOCTOR_UL_findings.bl_rna.properties


def test_clicking_a_finding_makes_its_row_the_active_one(registered):
    troubled_rig()
    bpy.ops.rotation_doctor.analyze(scope="ALL")
    settings = registered.rotation_doctor
    index = next(i for i, f in enumerate(settings.findings) if f.kind == "DISCONTINUITY")
    assert bpy.ops.rotation_doctor.jump_to_finding(index=index) == {"FINISHED"}
    assert settings.findings_index == index and registered.frame_current == 50


# --- a finding's frames in view ----------------------------------------------------------------------

def test_a_finding_in_view_leaves_the_view_alone():
    assert findings_operators.view_change(0.0, 250.0, 1000, 100.0, 120.0) is None


def test_a_finding_out_of_view_pans_the_view_keeping_its_zoom():
    kind, pixels = findings_operators.view_change(0.0, 250.0, 1000, 2081.0, 2095.0)
    assert kind == "PAN"
    # 4 pixels a frame: the middle of 2080.5..2095.5 comes to the middle of the view.
    assert pixels == pytest.approx((2088.0 - 125.0) * 4.0)
    kind, pixels = findings_operators.view_change(1000.0, 1250.0, 1000, 20.0, 20.0)
    assert kind == "PAN" and pixels == pytest.approx((20.0 - 1125.0) * 4.0)


def test_a_finding_wider_than_the_view_zooms_out_to_it_with_a_margin():
    kind, (x0, x1) = findings_operators.view_change(0.0, 250.0, 1000, 100.0, 700.0)
    assert kind == "ZOOM"
    margin = 0.05 * 250.0
    assert x0 == pytest.approx((99.5 - margin) * 4.0) and x1 == pytest.approx((700.5 + margin) * 4.0)


def test_in_the_background_no_editor_is_moved(registered):
    assert findings_operators.frame_in_editors(bpy.context, 2000.0, 2010.0) == []


# --- progress ----------------------------------------------------------------------------------------

class RecordedProgress(Progress):
    """Progress as the operators use it, keeping each status-bar line it set."""

    lines = []

    def __call__(self, done, total):
        super().__call__(done, total)
        RecordedProgress.lines.append(self.text)


@pytest.mark.parametrize("operation", ["analyze", "fix", "convert"])
def test_long_work_says_which_target_of_how_many(registered, monkeypatch, operation):
    from rotation_doctor.operators import scope
    troubled_rig()
    monkeypatch.setattr(scope, "Progress", RecordedProgress)  # every operator's progress comes from there
    RecordedProgress.lines = []
    run = {"analyze": lambda: bpy.ops.rotation_doctor.analyze(scope="ALL"),
           "fix": lambda: bpy.ops.rotation_doctor.fix_quaternion_flips(scope="ALL"),
           "convert": lambda: bpy.ops.rotation_doctor.convert_rotation_mode(scope="ALL", target_mode="ZXY")}
    assert run[operation]() == {"FINISHED"}
    lines = RecordedProgress.lines
    verb = {"analyze": "Analysing", "fix": "Fixing sign flips", "convert": "Converting"}[operation]
    assert lines and all(line.startswith(verb + ": ") for line in lines)
    assert any(line.endswith("target 1 of 3") for line in lines) and lines[-1].endswith("target 3 of 3")
    if operation == "fix":
        assert "Fixing sign flips: checking target 2 of 3" in lines
