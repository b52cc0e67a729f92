"""The sidebar on a file with several takes: every panel names the take its buttons work on, every
operation offers All Takes with the meaning of --all-actions on the command line, and the result says
how many takes were changed and how many left alone.

The panels are drawn with test_panels' recording stand-in and their buttons run with the properties
the panel gave them (what a click does); the motion is judged by what Blender plays of each take.
"""

import bpy
import numpy as np

import rigs
from rotation_doctor import animio
from rotation_doctor.animio import action_compat
from rotation_doctor.operations import analysis
from rotation_doctor.panels import cleanup, diagnose, operations
from rotation_doctor.settings.last_reports import LAST_REPORTS
from test_panels import buttons, draw, panel, registered, texts  # noqa: F401  (registered: a fixture)

TAKE_NAMES = ("Walk", "Run", "Jump")  # Walk is assigned; Run and Jump are unused takes (as an importer leaves them)
KEY_FRAMES = (1, 11, 21)


def flipping_take(obj, name, turn_deg):
    """A new action `name` on `obj` whose quaternion keys turn about Z by `turn_deg` per key, the last
    key stored with the other sign (a sign flip: Blender plays the long way round between the last two)."""
    obj.animation_data_create()
    action = bpy.data.actions.new(name)
    obj.animation_data.action = action
    for number, frame in enumerate(KEY_FRAMES):
        half = np.radians(turn_deg * number) / 2
        sign = -1.0 if number == len(KEY_FRAMES) - 1 else 1.0
        obj.rotation_quaternion = [sign * v for v in (np.cos(half), 0.0, 0.0, np.sin(half))]
        obj.keyframe_insert("rotation_quaternion", frame=frame)
    return action


def dancer_with_three_takes():
    """A quaternion empty "Dancer" whose three takes each have one sign flip; Walk is active."""
    dancer = rigs.new_empty("Dancer")
    dancer.rotation_mode = "QUATERNION"
    for number, name in enumerate(TAKE_NAMES):
        action = flipping_take(dancer, name, 40.0 + 10 * number)
        action.use_fake_user = True
        dancer.animation_data.action = None
    dancer.animation_data.action = bpy.data.actions["Walk"]
    bpy.context.view_layer.objects.active = dancer
    dancer.select_set(True)
    return dancer


def flips_in_each_take(obj):
    """{take name: quaternion sign flips the analysis finds}, each take assigned for a while."""
    found = {}
    paths = [animio.RotationTarget(obj).data_path(p) for p in animio.ROTATION_PROPERTIES]
    for take in action_compat.takes_of(obj, paths):
        with action_compat.action_assigned(obj, take.action, take.slot):
            result = analysis.analyze_targets([animio.RotationTarget(obj)]).results[0]
            found[take.action.name] = len(result.quaternion_flips)
    return found


def pressed(module, name, operator, all_takes):
    """Press `operator`'s button on panel `name` (having checked that it hands on the panel's All Takes as
    `all_takes`); the panel's lines after."""
    button = buttons(draw(panel(module, name)))[operator]
    assert button.properties["all_takes"] is all_takes
    assert button.run() == {"FINISHED"}
    return texts(draw(panel(module, name)))


def test_every_operation_panel_names_the_active_take_among_the_takes_of_the_active_object(registered):
    dancer_with_three_takes()
    for module, name in ((diagnose, "diagnose"), (operations, "fix"), (operations, "convert"),
                         (operations, "rebake"), (cleanup, "cleanup")):
        assert "Action: Walk, 1 of 3 takes" in texts(draw(panel(module, name))), name


def test_a_take_caption_says_when_there_is_only_one_take_or_no_action(registered):
    dancer = rigs.new_empty("Solo")
    dancer.rotation_mode = "QUATERNION"
    bpy.context.view_layer.objects.active = dancer
    assert "No action" in texts(draw(panel(operations, "fix")))
    flipping_take(dancer, "Solo_Take", 30.0)
    assert "Action: Solo_Take, its only take" in texts(draw(panel(operations, "fix")))


def test_fix_with_all_takes_removes_the_flips_of_every_take_and_says_how_many_takes_it_changed(registered):
    dancer = dancer_with_three_takes()
    assert flips_in_each_take(dancer) == {"Walk": 1, "Run": 1, "Jump": 1}
    registered.rotation_doctor.fix_all_takes = True
    labels = pressed(operations, "fix", "rotation_doctor.fix_quaternion_flips", all_takes=True)
    assert flips_in_each_take(dancer) == {"Walk": 0, "Run": 0, "Jump": 0}
    assert dancer.animation_data.action.name == "Walk"  # the active take is put back
    assert "Removed 3 flips on 1 target" in labels  # one object, three takes
    assert "3 takes changed, 0 left alone" in labels


def test_fix_without_all_takes_changes_the_active_take_only_and_says_which_it_left_alone(registered):
    dancer = dancer_with_three_takes()
    labels = pressed(operations, "fix", "rotation_doctor.fix_quaternion_flips", all_takes=False)
    assert flips_in_each_take(dancer) == {"Walk": 0, "Run": 1, "Jump": 1}
    assert "1 take changed, 2 left alone" in labels


def test_rebake_with_all_takes_rebakes_every_take_within_what_it_reports(registered):
    dancer = dancer_with_three_takes()
    registered.rotation_doctor.rebake_all_takes = True
    labels = pressed(operations, "rebake", "rotation_doctor.rebake", all_takes=True)
    assert flips_in_each_take(dancer) == {"Walk": 0, "Run": 0, "Jump": 0}  # SLERP takes the short way
    report = LAST_REPORTS["rebake"]
    assert sorted(r.action or "Walk" for r in report.rebaked) == sorted(TAKE_NAMES)
    assert "3 takes changed, 0 left alone" in labels


def test_clean_up_with_all_takes_cleans_every_take(registered):
    dancer = dancer_with_three_takes()
    registered.rotation_doctor_cleanup.all_takes = True
    labels = pressed(cleanup, "cleanup", "rotation_doctor.clean_up", all_takes=True)
    assert flips_in_each_take(dancer) == {"Walk": 0, "Run": 0, "Jump": 0}
    assert "3 takes changed, 0 left alone" in labels


def test_convert_offers_all_takes_in_the_panel_and_converts_every_take(registered):
    dancer = dancer_with_three_takes()
    settings = registered.rotation_doctor
    settings.convert_target_mode, settings.convert_method = "XYZ", "ADAPTIVE"
    convert = buttons(draw(panel(operations, "convert")))["rotation_doctor.convert_rotation_mode"]
    assert convert.properties["all_takes"] is True  # as the operator's default: the other takes still play
    assert convert.run("EXEC_DEFAULT") == {"FINISHED"}
    paths = [animio.RotationTarget(dancer).data_path(p) for p in animio.ROTATION_PROPERTIES]
    for take in action_compat.takes_of(dancer, paths):
        with action_compat.action_assigned(dancer, take.action, take.slot):
            assert {f.data_path for f in action_compat.fcurves_of(dancer)} == {"rotation_euler"}, take.action.name
    assert "3 takes changed, 0 left alone" in texts(draw(panel(operations, "convert")))


def test_analyze_with_all_takes_counts_the_findings_of_every_other_take(registered):
    dancer_with_three_takes()
    settings = registered.rotation_doctor
    settings.analysis_all_takes = True
    analyze = buttons(draw(panel(diagnose, "diagnose")))["rotation_doctor.analyze"]
    assert analyze.properties["all_takes"] is True
    assert analyze.run() == {"FINISHED"}
    labels = texts(draw(panel(diagnose, "diagnose")))
    assert "Run: 1 flip" in labels and "Jump: 1 flip" in labels
    assert [f.kind for f in settings.findings] == ["FLIP"]  # the list: the active take's, a click shows it
    assert bpy.context.object.animation_data.action.name == "Walk"


def test_analyze_without_all_takes_says_how_many_takes_it_left_alone(registered):
    dancer_with_three_takes()
    assert buttons(draw(panel(diagnose, "diagnose")))["rotation_doctor.analyze"].run() == {"FINISHED"}
    assert "2 other takes not analysed (All Takes)" in texts(draw(panel(diagnose, "diagnose")))
