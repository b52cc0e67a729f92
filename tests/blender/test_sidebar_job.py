"""The sidebar in the order of an animator's clean-up: Diagnose first, with the fixes of what it found
right under its counts, then Fix, Convert, Re-bake and Clean Up, and Inspect last and closed; after an
edit the findings are counted again, so the panel says what is left.

The panels are drawn with test_panels' recording stand-in; the order is Blender's (``bl_order``, then
registration), read from the registered panel classes.
"""

import bpy
import pytest

from rotation_doctor.animio import action_compat
from rotation_doctor.panels import common, diagnose, operations
from test_panels import buttons, draw, panel, registered, texts, troubled_rig  # noqa: F401


def tab_panels(space_prefix="VIEW3D"):
    """The top-level panels of the Rotation tab in one editor, in the order Blender draws them."""
    found = [cls for cls in bpy.types.Panel.__subclasses__()
             if getattr(cls, "bl_category", "") == common.CATEGORY and cls.__name__.startswith(f"{space_prefix}_PT_")
             and not getattr(cls, "bl_parent_id", "")]
    return sorted(found, key=lambda cls: getattr(cls, "bl_order", 0))


@pytest.mark.parametrize("space", [prefix for _, prefix in common.SPACES])
def test_the_tab_starts_with_diagnose_then_the_fixes_and_ends_with_inspect(registered, space):
    labels = [cls.bl_label for cls in tab_panels(space)]
    assert labels[:5] == ["Diagnose", "Fix", "Convert", "Re-bake", "Clean Up"]
    assert labels[-1] == "Inspect"


def test_diagnose_and_fix_are_open_and_inspect_is_closed_by_default(registered):
    options = {cls.bl_label: getattr(cls, "bl_options", set()) for cls in tab_panels()}
    assert "DEFAULT_CLOSED" not in options["Diagnose"] and "DEFAULT_CLOSED" not in options["Fix"]
    assert "DEFAULT_CLOSED" in options["Inspect"]


def test_the_fixes_of_what_was_found_are_right_under_the_counts_and_fix_it(registered):
    troubled_rig()  # Spine: 4 sign flips; Head: a whole-turn wrap (an Euler jump)
    assert buttons(draw(panel(diagnose, "diagnose")))["rotation_doctor.analyze"].run() == {"FINISHED"}
    record = draw(panel(diagnose, "diagnose"))
    calls = [(item.call, getattr(item, "text", "")) for item in record]
    counts_at = max(i for i, (call, _) in enumerate(calls) if call == "prop_enum")
    fix_flips, filter_jumps = calls[counts_at + 1:counts_at + 3]
    assert fix_flips == ("operator", "Fix 4 Flips") and filter_jumps == ("operator", "Filter 1 Jump")
    fix = buttons(record)["rotation_doctor.fix_quaternion_flips"]
    assert fix.properties == {"scope": "ALL", "all_takes": False}  # what was analysed
    assert fix.run() == {"FINISHED"}
    labels = texts(draw(panel(diagnose, "diagnose")))
    assert "Counted again after Fix Quaternion Flips" in labels
    assert "Animation changed since the analysis" not in labels
    counts = {item.value: item.text for item in draw(panel(diagnose, "diagnose")) if item.call == "prop_enum"}
    assert counts["FLIP"] == "0" and counts["DISCONTINUITY"] == "1"
    assert "Fix 0 Flips" not in [b.text for b in buttons(draw(panel(diagnose, "diagnose"))).values()]


def test_a_hand_edit_still_says_the_animation_changed_as_no_edit_of_ours_counted_again(registered):
    rig = troubled_rig()
    assert buttons(draw(panel(diagnose, "diagnose")))["rotation_doctor.analyze"].run() == {"FINISHED"}
    fcurve = next(f for f in action_compat.fcurves_of(rig) if "Head" in f.data_path)
    fcurve.keyframe_points[1].co[1] += 0.5
    bpy.context.view_layer.update()
    assert "Animation changed since the analysis" in texts(draw(panel(diagnose, "diagnose")))


def test_fix_says_the_rotation_now_turns_the_short_way_not_that_in_betweens_moved(registered):
    troubled_rig()
    fix = buttons(draw(panel(operations, "fix")))["rotation_doctor.fix_quaternion_flips"]
    assert fix.run() == {"FINISHED"}
    labels = texts(draw(panel(operations, "fix")))
    assert not any("In-betweens" in text for text in labels)
    at = labels.index("Now turns the short way")
    assert labels[at + 1].startswith("(≤ ") and " at frame " in labels[at + 1]


def test_result_counts_say_keyed_frames_with_thousands_separated(registered):
    from rotation_doctor.settings import shown_results
    assert shown_results.plural(12345, "keyed frame") == "12,345 keyed frames"
    assert shown_results.plural(1, "keyed frame") == "1 keyed frame"


def test_a_short_gimbal_band_keeps_a_minimum_width_on_screen_in_a_long_view(registered):
    from rotation_doctor.panels import timeline
    from test_panels import _finding

    def frame_to_x(frame):  # 3,000 frames over 1,000 pixels: a 4-frame region is 1.3 pixels wide
        return frame / 3.0

    [band, _peak] = timeline.timeline_rectangles([_finding("GIMBAL", 1500, 1503, 1501)], {"GIMBAL"}, frame_to_x,
                                                 width=1000, height=200, top=36)
    assert band.x1 - band.x0 == pytest.approx(timeline.MIN_BAND_WIDTH)
    middle = (frame_to_x(1499.5) + frame_to_x(1503.5)) / 2
    assert (band.x0 + band.x1) / 2 == pytest.approx(middle)  # grown about its own middle
    [wide, _peak] = timeline.timeline_rectangles([_finding("GIMBAL", 1500, 1503, 1501)], {"GIMBAL"}, lambda f: 10 * f,
                                                 width=100000, height=200, top=36)
    assert wide.x1 - wide.x0 == pytest.approx(40.0)  # wide enough already: its frames exactly


def test_a_finding_is_framed_in_the_graph_editor_with_a_margin_of_half_its_length_at_least_3_frames(registered):
    from rotation_doctor.operators import findings
    assert findings.graph_frames(12, 13) == (8.5, 16.5)  # a flip between keys 12 and 13
    assert findings.graph_frames(1000, 1039) == (979.5, 1059.5)  # a 40-frame gimbal region: 20 either side


def test_a_gimbal_finding_on_a_quaternion_says_it_matters_only_in_the_euler_order_named(registered):
    import math

    import rigs
    from rotation_doctor import animio
    from rotation_doctor.operations import analysis
    from rotation_doctor.settings import properties

    turner = rigs.new_empty("Turner")  # a turn about Y through 88 degrees: near lock in XYZ, as a quaternion
    rigs.key_rotation(turner, "QUATERNION", [1, 20, 40],
                      [(math.cos(math.radians(a) / 2), 0, math.sin(math.radians(a) / 2), 0) for a in (0, 88, 0)])
    properties.store_analysis(registered, analysis.analyze_targets([animio.RotationTarget(turner)]))
    [gimbal] = [f for f in registered.rotation_doctor.findings if f.kind == "GIMBAL"]
    assert gimbal.severity_text.endswith(
        "from lock in XYZ only: as a quaternion it cannot lock; it would if converted to XYZ")


def test_convert_each_to_its_best_order_converts_every_bone_to_its_own_best_order_in_one_click(registered):
    from rotation_doctor import animio
    from rotation_doctor.operations import analysis
    from rotation_doctor.settings import last_reports

    rig = troubled_rig()  # Arm (XYZ) near lock in XYZ, Head (XYZ) turning about Z, Spine a quaternion
    bones = [animio.RotationTarget(rig, bone.name) for bone in rig.pose.bones]
    best = {r.bone_name: r.best_order for r in analysis.analyze_targets(bones).results}
    to_change = sum(bone.rotation_mode != best[bone.name] for bone in rig.pose.bones)
    assert best["Arm"] != "XYZ"
    settings = registered.rotation_doctor
    settings.convert_target_mode, settings.convert_scope = "BEST_ORDER", "ALL"
    convert = buttons(draw(panel(operations, "convert")))["rotation_doctor.convert_rotation_mode"]
    assert convert.properties["target_mode"] == "BEST_ORDER"
    assert convert.run() == {"FINISHED"}
    assert {bone.name: bone.rotation_mode for bone in rig.pose.bones} == best
    report = last_reports.LAST_REPORTS["convert"]
    assert report.worst.worst_deviation_deg <= settings.convert_tolerance + 1e-3  # Adaptive: within tolerance
    assert f"Converted {to_change} targets" in texts(draw(panel(operations, "convert")))  # (one is in it already)
