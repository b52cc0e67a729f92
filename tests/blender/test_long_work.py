"""Long work in steps, with Esc to cancel: a conversion or an analysis stopped between two steps leaves
the file exactly as it was; run to its end it does exactly what it does at once; the operator's event
handler runs a step per timer tick and stops on Esc with a message."""

from types import SimpleNamespace

import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor import animio
from rotation_doctor.animio import action_compat
from rotation_doctor.operations import analysis, conversion, steps
from rotation_doctor.operators import long_work
from rotation_doctor.operators.scope import Progress
from rotation_doctor.settings.last_reports import LAST_REPORTS

# Bones of different modes and keyed frames: each is a batch of its own, a step of the conversion.
BONES = {"Arm": ("XYZ", [1, 11, 21]), "Hand": ("QUATERNION", [1, 6, 21]), "Head": ("ZXY", [1, 31]),
         "Tail": ("AXIS_ANGLE", [1, 15, 40])}


def _rig():
    rig = rigs.new_armature(list(BONES))
    rng = np.random.default_rng(3)
    for name, (mode, frames) in BONES.items():
        rigs.key_rotation(rig.pose.bones[name], mode, frames, rigs.random_smooth_values(mode, len(frames), rng))
    bpy.context.scene.frame_set(7)
    return rig


def _targets(rig):
    return [animio.RotationTarget(rig, name) for name in BONES]


def _state(rig):
    """Everything a conversion may change: every curve's keys with handles, types, easing and selection,
    the curves' paths, the bones' rotation modes and the current frame."""
    keys = []
    for fcurve in sorted(action_compat.fcurves_of(rig), key=lambda f: (f.data_path, f.array_index)):
        keys.append((fcurve.data_path, fcurve.array_index, fcurve.extrapolation, tuple(
            (tuple(p.co), tuple(p.handle_left), tuple(p.handle_right), p.handle_left_type, p.handle_right_type,
             p.interpolation, p.easing, p.select_control_point) for p in fcurve.keyframe_points)))
    modes = tuple(rig.pose.bones[name].rotation_mode for name in BONES)
    return keys, modes, bpy.context.scene.frame_current


def _stop_after(count):
    asked = []

    def should_stop():
        asked.append(True)
        return len(asked) >= count
    return should_stop, asked


@pytest.mark.parametrize("method", ["ADAPTIVE", "KEYS", "BAKE"])
def test_a_conversion_stopped_after_any_step_leaves_everything_as_it_was(empty_scene, method):
    rig = _rig()
    before = _state(rig)
    options = conversion.ConversionOptions(target_mode="QUATERNION", method=method)
    stopped = 0
    for count in range(1, 20):
        should_stop, asked = _stop_after(count)
        try:
            conversion.convert_targets(_targets(rig), options, should_stop=should_stop)
        except steps.Cancelled:
            stopped += 1
            assert _state(rig) == before, f"stopped after step {count}"
            continue
        assert len(asked) < count  # it ran to its end before being asked to stop
        break
    assert stopped >= len(BONES)  # a step per batch (a bone each here), and one before any write
    assert _state(rig) != before


def _curves_of_every_action(obj):
    """Every action's curves as :func:`_state` sees them, the NLA strip's included."""
    found = []
    for action in sorted(bpy.data.actions, key=lambda a: a.name):
        strip_slot = next((strip.action_slot for track in obj.animation_data.nla_tracks for strip in track.strips
                           if strip.action == action and hasattr(strip, "action_slot")), None)
        with action_compat.action_assigned(obj, action, strip_slot):
            found.append((action.name, _state_of_object(obj)))
    return found, obj.rotation_mode, obj.animation_data.action.name


def _state_of_object(obj):
    return [(f.data_path, f.array_index, tuple((tuple(p.co), tuple(p.handle_left), tuple(p.handle_right),
                                                 p.handle_left_type, p.interpolation) for p in f.keyframe_points))
            for f in sorted(action_compat.fcurves_of(obj) or (), key=lambda f: (f.data_path, f.array_index))]


@pytest.mark.parametrize("method", ["ADAPTIVE", "KEYS"])
def test_a_cancel_puts_back_the_actions_of_nla_strips_too(empty_scene, method):
    dancer = rigs.new_empty("Dancer")
    rigs.key_rotation(dancer, "XYZ", [1, 21], [(0, 0, 0), (0.3, 0.2, 2.5)])
    walk = dancer.animation_data.action
    walk.name = "Walk"
    dancer.animation_data.nla_tracks.new().strips.new("Walk", 1, walk)
    dancer.animation_data.action = None
    rigs.key_rotation(dancer, "XYZ", [1, 21], [(0, 0, 0), (1.0, 0, 0)])  # a new active action on top
    before = _curves_of_every_action(dancer)
    options = conversion.ConversionOptions("QUATERNION", method=method)
    for count in (1, 2):  # before any write, after the strip's action
        with pytest.raises(steps.Cancelled):
            conversion.convert_targets([animio.RotationTarget(dancer)], options, should_stop=_stop_after(count)[0])
        assert _curves_of_every_action(dancer) == before, f"stopped after step {count}"
    report = conversion.convert_targets([animio.RotationTarget(dancer)], options, should_stop=lambda: False)
    assert sorted((r.action or "active") for r in report.converted) == ["Walk", "active"]


@pytest.mark.parametrize("method", ["ADAPTIVE", "KEYS"])
def test_a_conversion_run_in_steps_to_its_end_is_the_conversion_run_at_once(empty_scene, method):
    options = conversion.ConversionOptions(target_mode="YXZ", method=method)
    at_once = _rig()
    report = conversion.convert_targets(_targets(at_once), options)
    in_steps = _rig()
    stepped = conversion.convert_targets(_targets(in_steps), options, should_stop=lambda: False)
    assert _state(in_steps)[0] == _state(at_once)[0] and _state(in_steps)[1] == _state(at_once)[1]
    assert stepped.summary().replace("Rig.001", "Rig") == report.summary()


def test_an_analysis_stops_between_targets_and_changes_nothing(empty_scene):
    rig = _rig()
    before = _state(rig)
    should_stop, asked = _stop_after(2)
    with pytest.raises(steps.Cancelled):
        analysis.analyze_targets(_targets(rig), should_stop=should_stop)
    assert len(asked) == 2 and _state(rig) == before
    full = analysis.analyze_targets(_targets(rig), should_stop=lambda: False)
    assert full.summary() == analysis.analyze_targets(_targets(rig)).summary()


def test_bad_options_are_refused_before_the_first_step(empty_scene):
    rig = _rig()
    with pytest.raises(ValueError):
        conversion.conversion_steps(_targets(rig), conversion.ConversionOptions(target_mode="NOPE"))
    with pytest.raises(ValueError):
        analysis.analysis_steps(_targets(rig), analysis.AnalysisOptions(threshold_deg=-1))


# --- the operator's event handler, with events made up (a headless Blender has no window) -----------

class _Operator:
    """What long_work.handle_event uses of an operator: its work, its timer, its reports."""

    cancel_message = long_work.StepwiseOperation.cancel_message

    def __init__(self, work):
        self._work, self._timer, self.reports = work, None, []

    def report(self, kinds, text):
        self.reports.append((kinds, text))


def _event(kind, value="NOTHING"):
    return SimpleNamespace(type=kind, value=value)


def _converting_operator(rig, concluded, tick_budget=0.0):
    context = bpy.context
    options = conversion.ConversionOptions(target_mode="QUATERNION")
    progress = Progress(context, "Converting", len(BONES))
    work = long_work.Work(conversion.conversion_steps(_targets(rig), options, progress=progress), progress,
                          lambda context, report: concluded.append(report) or {"FINISHED"}, tick_budget=tick_budget)
    progress.__enter__()
    return _Operator(work)


def test_a_tick_goes_on_stepping_for_its_budget_so_short_work_ends_in_one_tick_and_one_redraw(empty_scene):
    rig = _rig()
    concluded = []
    operator = _converting_operator(rig, concluded, tick_budget=60.0)
    assert long_work.handle_event(operator, bpy.context, _event("TIMER")) == {"FINISHED"}
    assert len(concluded) == 1 and operator._work.ended


def test_esc_between_two_steps_cancels_and_puts_everything_back(empty_scene):
    rig = _rig()
    before = _state(rig)
    concluded = []
    operator = _converting_operator(rig, concluded)
    for _ in range(3):  # nothing written, then the first bones
        assert long_work.handle_event(operator, bpy.context, _event("TIMER")) == {"RUNNING_MODAL"}
    assert _state(rig) != before
    # Anything but its timer and Esc waits: nothing may change the file between two steps.
    assert long_work.handle_event(operator, bpy.context, _event("LEFTMOUSE", "PRESS")) == {"RUNNING_MODAL"}
    assert long_work.handle_event(operator, bpy.context, _event("ESC", "PRESS")) == {"CANCELLED"}
    assert _state(rig) == before and not concluded
    assert operator.reports == [({"WARNING"}, long_work.StepwiseOperation.cancel_message)]


def test_blender_ending_the_operator_itself_puts_everything_back(empty_scene):
    rig = _rig()
    before = _state(rig)
    operator = _converting_operator(rig, [])
    for _ in range(3):
        long_work.handle_event(operator, bpy.context, _event("TIMER"))
    assert _state(rig) != before
    long_work.StepwiseOperation.cancel(operator, bpy.context)  # a file loaded, the window closed
    assert _state(rig) == before and operator._work.ended


def test_a_step_that_fails_puts_back_what_the_steps_before_it_wrote(empty_scene, monkeypatch):
    real = conversion._convert_batches

    def failing_after_one_batch(*args, **kwargs):
        batches = real(*args, **kwargs)
        yield next(batches)
        raise RuntimeError("the rig was removed between two steps")

    monkeypatch.setattr(conversion, "_convert_batches", failing_after_one_batch)
    rig = _rig()
    before = _state(rig)
    operator = _converting_operator(rig, [])
    with pytest.raises(RuntimeError, match="removed between two steps"):
        for _ in range(10):
            long_work.handle_event(operator, bpy.context, _event("TIMER"))
    assert _state(rig) == before and operator._work.ended


def test_timer_ticks_run_the_steps_to_the_operators_result(empty_scene):
    rig = _rig()
    concluded = []
    operator = _converting_operator(rig, concluded)
    results = []
    while not results or results[-1] == {"RUNNING_MODAL"}:
        results.append(long_work.handle_event(operator, bpy.context, _event("TIMER")))
    assert results[-1] == {"FINISHED"} and len(results) > len(BONES) // 2 and len(concluded) == 1
    assert concluded[0].summary().startswith("Converted 3 targets")  # Hand is a quaternion already
    assert all(rig.pose.bones[name].rotation_mode == "QUATERNION" for name in BONES)


def test_the_operators_run_at_once_without_a_window(empty_scene):
    rotation_doctor.register()
    try:
        rig = _rig()
        bpy.context.view_layer.objects.active = rig
        # INVOKE_DEFAULT with no window (background): the work is done at once, as execute does.
        assert bpy.ops.rotation_doctor.analyze("INVOKE_DEFAULT", scope="ALL") == {"FINISHED"}
        assert LAST_REPORTS["analyze"].analyzed
        assert bpy.ops.rotation_doctor.convert_rotation_mode("INVOKE_DEFAULT", scope="ALL") == {"FINISHED"}
        assert all(rig.pose.bones[name].rotation_mode == "QUATERNION" for name in BONES)
    finally:
        rotation_doctor.unregister()


def test_a_refusal_in_a_step_ends_the_operator_with_the_librarys_message(empty_scene):
    def refusing_steps():
        raise ValueError("frame range 10 to 5 is empty")
        yield

    context = bpy.context
    progress = Progress(context, "Converting", 1)
    operator = _Operator(long_work.Work(refusing_steps(), progress, lambda context, report: {"FINISHED"}))
    progress.__enter__()
    assert long_work.handle_event(operator, context, _event("TIMER")) == {"CANCELLED"}
    assert operator.reports == [({"ERROR"}, "Frame range 10 to 5 is empty")]
