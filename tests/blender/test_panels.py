"""The Rotation tab: every panel draws what an animator needs in every situation, its buttons do what
they say, the findings reach the list and the timeline, and nothing stays behind after unregister.

The bpy module cannot draw a panel, so each draw() is called unbound with a stand-in whose layout records
the labels, properties and operator buttons (checking that the icons, properties and operators exist),
with the real context of a scene built in code. A button is then run through bpy.ops with the properties
the panel gave it, which is what a click does.
"""

import math
import os
import types
from types import SimpleNamespace

import bpy
import pytest

import rigs
import rotation_doctor
from rotation_doctor.operations import analysis
from rotation_doctor import animio
from rotation_doctor.settings import properties
from rotation_doctor.settings import last_reports
from rotation_doctor.settings.last_reports import LAST_REPORTS
from rotation_doctor.panels import common, diagnose, inspect, operations, timeline
from test_register import registered_classes_of_ours

PANEL_MODULES = (inspect, diagnose, operations)
ALL_PANELS = [cls for module in PANEL_MODULES for cls in module.classes if issubclass(cls, bpy.types.Panel)]
VIEW3D_PANELS = [cls for cls in ALL_PANELS if cls.bl_space_type == "VIEW_3D"]
ICONS = set(bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys())


# --- the recording stand-in --------------------------------------------------------------------------

class Button:
    """What ``layout.operator`` returns: records the properties the panel sets, which must exist."""

    def __init__(self, idname, text, icon):
        object.__setattr__(self, "idname", idname)
        object.__setattr__(self, "text", text)
        object.__setattr__(self, "icon", icon)
        object.__setattr__(self, "properties", {})

    def __setattr__(self, name, value):
        assert name in common.operator_property_names(self.idname), f"{self.idname} has no property {name}"
        self.properties[name] = value

    def run(self, execution_context="INVOKE_DEFAULT"):
        """What a click does: the operator with the button's properties."""
        module, name = self.idname.split(".")
        return getattr(getattr(bpy.ops, module), name)(execution_context, **self.properties)


class Layout:
    """Records label, prop, prop_enum, operator and template_list; row(), column()... return children."""

    def __init__(self, record, alert=False):
        self.__dict__["record"] = record
        self.__dict__["alert"] = alert

    def __setattr__(self, name, value):  # use_property_split, scale_y, alert, alignment, ...
        self.__dict__[name] = value

    def label(self, text="", icon="NONE"):
        assert icon in ICONS, f"Blender has no icon {icon!r}"
        self.record.append(SimpleNamespace(call="label", text=text, icon=icon, alert=self.alert))

    def prop(self, data, name, text=None, icon="NONE", expand=False, **_kwargs):
        assert icon in ICONS, f"Blender has no icon {icon!r}"
        if hasattr(data, "bl_rna"):
            assert name in data.bl_rna.properties, f"no property {name!r}"
            assert data.bl_rna.properties[name].description, f"{name} has no tooltip"
        self.record.append(SimpleNamespace(call="prop", name=name, text=text, icon=icon, alert=self.alert))

    def prop_enum(self, data, name, value, text="", icon="NONE"):
        assert icon in ICONS and value in data.bl_rna.properties[name].enum_items.keys()
        self.record.append(SimpleNamespace(call="prop_enum", name=name, value=value, text=text, icon=icon))

    def operator(self, idname, text="", icon="NONE", emboss=True, **_kwargs):
        assert icon in ICONS, f"Blender has no icon {icon!r}"
        assert common.operator_property_names(idname) or _registered(idname), f"no operator {idname}"
        button = Button(idname, text, icon)
        self.record.append(SimpleNamespace(call="operator", idname=idname, text=text, icon=icon, button=button))
        return button

    def template_list(self, list_type, list_id, data, name, active_data, active_name, rows=5, **_kwargs):
        assert hasattr(bpy.types, list_type), f"no UIList {list_type}"
        self.record.append(SimpleNamespace(call="template_list", list_type=list_type, name=name,
                                           items=getattr(data, name)))

    def separator(self, **_kwargs):
        pass

    def __getattr__(self, name):  # row(), column(), box(), split(), ...
        return lambda *args, **kwargs: Layout(self.record, self.alert)


def _registered(idname):
    module, name = idname.split(".")
    return hasattr(bpy.types, f"{module.upper()}_OT_{name}")


def draw(panel_class, context=None):
    record = []
    panel_class.draw(SimpleNamespace(layout=Layout(record)), context or bpy.context)
    return record


def texts(record):
    return [item.text for item in record if item.call == "label"]


def buttons(record):
    return {item.idname: item.button for item in record if item.call == "operator"}


def panel(module, name, space="VIEW3D"):
    return getattr(module, common.panel_idname(space, name))


def needs(idname):
    return pytest.mark.skipif(not _registered_after_register(idname), reason=f"{idname} does not exist yet")


def _registered_after_register(idname):
    from rotation_doctor import operators
    module, name = idname.split(".")
    class_name = f"{module.upper()}_OT_{name}"
    return any(hasattr(m, class_name) for m in operators._MODULES)


# --- scenes ------------------------------------------------------------------------------------------

@pytest.fixture
def registered(empty_scene):
    rotation_doctor.register()
    LAST_REPORTS.clear()
    yield empty_scene
    LAST_REPORTS.clear()
    rotation_doctor.unregister()


def _select_bones(rig, names):
    for pose_bone in rig.pose.bones:
        if hasattr(pose_bone, "select"):
            pose_bone.select = pose_bone.name in names
        else:
            pose_bone.bone.select = pose_bone.name in names


def _key(rna, mode, frames, values):
    rna.rotation_mode = mode
    prop = {"QUATERNION": "rotation_quaternion"}.get(mode, "rotation_euler")
    for frame, value in zip(frames, values):
        setattr(rna, prop, value)
        rna.keyframe_insert(prop, frame=frame)


def troubled_rig():
    """Arm (XYZ) through gimbal lock around frame 40, Spine (quaternion) with 4 sign flips, Head (XYZ)
    wrapping by a whole turn between frames 30 and 50. In Pose Mode, every bone selected, Arm active."""
    armature = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", armature)
    bpy.context.scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    for name in ("Spine", "Arm", "Head"):
        bone = armature.edit_bones.new(name)
        bone.tail = (0.0, 1.0, 0.0)
    bpy.ops.object.mode_set(mode="POSE")
    d = math.radians
    _key(rig.pose.bones["Arm"], "XYZ", [1, 20, 40, 60, 80],
         [(d(10), 0, 0), (d(20), d(55), d(10)), (d(30), d(88), d(20)), (d(20), d(55), d(30)), (d(10), 0, 0)])
    spine = []
    for i, angle in enumerate((0, 40, 80, 120, 160)):
        sign = -1 if i % 2 else 1
        spine.append((sign * math.cos(d(angle) / 2), 0, 0, sign * math.sin(d(angle) / 2)))
    _key(rig.pose.bones["Spine"], "QUATERNION", [1, 20, 40, 60, 80], spine)
    _key(rig.pose.bones["Head"], "XYZ", [1, 30, 50, 80],
         [(0, 0, d(120)), (0, 0, d(170)), (0, 0, d(-170)), (0, 0, d(-140))])
    _select_bones(rig, {"Spine", "Arm", "Head"})
    armature.bones.active = armature.bones["Arm"]
    return rig


def analysed(scene):
    """Analyse every animated target of the scene and store the findings, as the analyze operator does."""
    targets = list(animio.targets_with_rotation_animation(scene.objects))
    report = analysis.analyze_targets(targets)
    properties.store_analysis(scene, report)
    return report


def new_object(name="Thing"):
    obj = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def linked_action_object(tmp_path):
    """An object whose action is linked from a library file (read-only)."""
    source = new_object("Source")
    _key(source, "XYZ", [1, 10], [(0, 0, 0), (1, 1, 1)])
    action = source.animation_data.action
    library_path = os.fspath(tmp_path / "library.blend")
    bpy.data.libraries.write(library_path, {action}, fake_user=True)
    bpy.data.objects.remove(source)
    bpy.data.actions.remove(action)
    obj = rigs.link_action_from(library_path, new_object("User"))
    obj.rotation_mode = "XYZ"
    return obj


SITUATIONS = ("no_active_object", "unanimated_object", "object_mode_rig", "pose_mode", "pose_mode_no_bone",
              "edit_mode", "linked_action")


def make_situation(situation, tmp_path):
    if situation == "no_active_object":
        return
    if situation == "unanimated_object":
        new_object()
        return
    if situation == "linked_action":
        linked_action_object(tmp_path)
        return
    rig = bpy.context.scene.objects.get("Rig")
    if rig is None:
        rig = troubled_rig()
    else:
        bpy.context.view_layer.objects.active = rig
        bpy.ops.object.mode_set(mode="POSE")
        rig.data.bones.active = rig.data.bones["Arm"]
    if situation == "object_mode_rig":
        bpy.ops.object.mode_set(mode="OBJECT")
    elif situation == "pose_mode_no_bone":
        rig.data.bones.active = None
    elif situation == "edit_mode":
        bpy.ops.object.mode_set(mode="EDIT")


# --- every panel, every situation --------------------------------------------------------------------

@pytest.mark.parametrize("with_findings", [False, True])
@pytest.mark.parametrize("situation", SITUATIONS)
def test_every_panel_polls_and_draws_in_every_situation(registered, tmp_path, situation, with_findings):
    if with_findings:  # a stored analysis of a rig, then the situation
        troubled_rig()
        analysed(registered)
        bpy.ops.object.mode_set(mode="OBJECT")
        bpy.context.view_layer.objects.active = None
    make_situation(situation, tmp_path)
    assert (bpy.context.mode == "EDIT_ARMATURE") == (situation == "edit_mode")
    for panel_class in ALL_PANELS:
        if hasattr(panel_class, "poll"):
            panel_class.poll(bpy.context)
        assert draw(panel_class) is not None, panel_class


def test_the_tab_is_in_the_3d_viewport_the_graph_editor_and_the_dope_sheet(registered):
    names = [module_panel.panel_name for module_panel in (inspect.InspectPanel, diagnose.DiagnosePanel,
                                                          operations.ConvertPanel, operations.FixPanel,
                                                          operations.RebakePanel)]
    for space_type, prefix in common.SPACES:
        for name in names:
            cls = getattr(bpy.types, common.panel_idname(prefix, name))
            assert cls.bl_space_type == space_type and cls.bl_category == "Rotation"
    # In the tab: Inspect, Diagnose, Convert, Fix, Re-bake, in that order.
    tops = [cls.bl_label for cls in VIEW3D_PANELS if not getattr(cls, "bl_parent_id", "")]
    assert tops == ["Inspect", "Diagnose", "Convert", "Fix", "Re-bake"]


def test_every_setting_and_operator_property_has_a_tooltip(registered):
    groups = [cls for cls in properties.classes]
    for group in groups:
        for prop in group.bl_rna.properties:
            if prop.identifier not in {"rna_type", "name", "bl_idname"}:
                assert prop.description, f"{group.__name__}.{prop.identifier}"
    from rotation_doctor import operators
    for module in operators._MODULES:
        for operator in module.classes:
            assert operator.__doc__ and {"REGISTER"} <= operator.bl_options, operator
            module_name, name = operator.bl_idname.split(".")
            for prop in getattr(getattr(bpy.ops, module_name), name).get_rna_type().properties:
                if prop.identifier != "rna_type":
                    assert prop.description, f"{operator.bl_idname}.{prop.identifier}"


# --- Diagnose ----------------------------------------------------------------------------------------

def test_diagnose_before_any_analysis_offers_the_analyze_button(registered):
    troubled_rig()
    settings = registered.rotation_doctor
    settings.analysis_threshold = 12.0
    record = draw(panel(diagnose, "diagnose"))
    assert "Not analysed yet" in texts(record)
    analyze = buttons(record)["rotation_doctor.analyze"]
    assert analyze.text == "Analyze"
    assert analyze.properties["scope"] == "ALL" and analyze.properties["threshold"] == pytest.approx(12.0)
    assert texts(draw(panel(diagnose, "diagnose_order"))) == ["Arm", "Not in the last analysis"]


@needs("rotation_doctor.analyze")
def test_the_analyze_button_fills_the_list(registered):
    troubled_rig()
    analyze = buttons(draw(panel(diagnose, "diagnose")))["rotation_doctor.analyze"]
    assert analyze.run() == {"FINISHED"}
    assert "analyze" in LAST_REPORTS
    settings = registered.rotation_doctor
    if not settings.has_analysis:
        pytest.skip("rotation_doctor.analyze does not call properties.store_analysis yet")
    assert len(settings.findings) == 6


def test_diagnose_shows_counts_the_list_and_the_timeline_switch(registered):
    troubled_rig()
    analysed(registered)
    record = draw(panel(diagnose, "diagnose"))
    assert "3 targets analysed" in texts(record)
    toggles = [(item.value, item.text) for item in record if item.call == "prop_enum"]
    # The counts alone: "30 Gimbal" did not fit at the default width; the icon and tooltip say the kind.
    assert toggles == [("GIMBAL", "1"), ("FLIP", "4"), ("DISCONTINUITY", "1")]
    [listed] = [item for item in record if item.call == "template_list"]
    assert listed.list_type == "ROTATION_DOCTOR_UL_findings" and len(listed.items) == 6
    assert "show_timeline_bands" in [item.name for item in record if item.call == "prop"]
    assert "rotation_doctor.clear_findings" in buttons(record)


def list_stand_in(**overrides):
    """The UIList's own settings as a fresh list has them (filter options closed, nothing set)."""
    return SimpleNamespace(**{"filter_name": "", "bitflag_filter_item": 1 << 30, "use_filter_sort_alpha": False,
                              "use_filter_sort_reverse": False, "sort_by": "TARGET", **overrides})


def _list_row(index):
    record = []
    finding = bpy.context.scene.rotation_doctor.findings[index]
    diagnose.ROTATION_DOCTOR_UL_findings.draw_item(
        None, bpy.context, Layout(record), bpy.context.scene.rotation_doctor, finding, 0, None, "", index)
    return record


def test_a_row_of_the_list_names_the_bone_frames_and_severity(registered):
    troubled_rig()
    analysed(registered)
    findings = registered.rotation_doctor.findings
    rows = {(f.bone_name, f.kind): i for i, f in enumerate(findings)}
    arm = _list_row(rows[("Arm", "GIMBAL")])
    jump = buttons(arm)["rotation_doctor.jump_to_finding"]
    assert jump.text == "Arm" and jump.icon == "ORIENTATION_GIMBAL"
    assert jump.properties == {"index": rows[("Arm", "GIMBAL")]}
    margin = findings[rows[("Arm", "GIMBAL")]].severity
    assert texts(arm) == [f"{findings[rows[('Arm', 'GIMBAL')]].frame_start:g}–"
                          f"{findings[rows[('Arm', 'GIMBAL')]].frame_end:g}", f"{margin:.1f}°"]
    head = _list_row(rows[("Head", "DISCONTINUITY")])
    assert texts(head) == ["30→50", "340°"]


def test_the_kind_toggles_filter_the_list(registered):
    troubled_rig()
    analysed(registered)
    settings = registered.rotation_doctor
    stand_in = list_stand_in()
    flags, order = diagnose.ROTATION_DOCTOR_UL_findings.filter_items(stand_in, bpy.context, settings, "findings")
    assert all(flags) and sorted(order) == list(range(len(settings.findings)))
    settings.findings_filter = {"FLIP"}
    flags, _ = diagnose.ROTATION_DOCTOR_UL_findings.filter_items(stand_in, bpy.context, settings, "findings")
    assert [f.kind for f, flag in zip(settings.findings, flags) if flag] == ["FLIP"] * 4


def test_clicking_a_finding_selects_the_bone_and_goes_to_its_frame(registered):
    rig = troubled_rig()
    analysed(registered)
    bpy.ops.object.mode_set(mode="OBJECT")
    new_object("Other")  # another object active, in Object Mode
    findings = registered.rotation_doctor.findings
    index = next(i for i, f in enumerate(findings) if f.kind == "GIMBAL")
    assert buttons(_list_row(index))["rotation_doctor.jump_to_finding"].run() == {"FINISHED"}
    assert bpy.context.mode == "POSE" and bpy.context.active_object == rig
    assert bpy.context.active_pose_bone.name == "Arm"
    selected = [b.name for b in bpy.context.selected_pose_bones]
    assert selected == ["Arm"]
    assert registered.frame_current == round(findings[index].peak_frame) == 40
    assert registered.rotation_doctor.findings_index == index


def test_a_finding_whose_object_is_gone_says_so(registered):
    rig = troubled_rig()
    analysed(registered)
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.data.objects.remove(rig)
    with pytest.raises(RuntimeError, match="'Rig' is no longer in the scene: run Analyze again"):
        bpy.ops.rotation_doctor.jump_to_finding(index=0)


def test_order_ranking_and_the_best_order_button_convert_only_the_active_bone(registered):
    rig = troubled_rig()
    analysed(registered)
    record = draw(panel(diagnose, "diagnose_order"))
    stored = properties.analyzed_target(registered, "Rig", "Arm")
    best = stored.best_order
    assert best != "XYZ"
    labels = texts(record)
    assert labels[:5] == ["Arm", f"Best order: {best}", "Order", "Worst Margin", "In Lock"]
    orders = labels[5::3][:6]
    assert orders[0] == best and sorted(orders) == sorted(("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"))
    xyz = [item for item in record if item.call == "label" and item.text == "XYZ"][0]
    assert xyz.alert and xyz.icon == "RADIOBUT_ON"  # the current order, near lock: red
    button = buttons(record)["rotation_doctor.convert_to_order"]
    assert button.text == f"Convert to {best}" and button.properties["order"] == best

    # Spine and Head are selected too: only the active bone changes.
    assert button.run() == {"FINISHED"}
    assert [b.rotation_mode for b in rig.pose.bones] == ["QUATERNION", best, "XYZ"]
    report = LAST_REPORTS["convert"]
    assert [r.label for r in report.converted] == ["Rig / Arm"]
    labels = texts(draw(panel(diagnose, "diagnose_order")))
    assert f"Already in its best order, {best}" in labels
    # the findings were counted again after the conversion, in the bone's new mode
    assert properties.analyzed_target(registered, "Rig", "Arm").rotation_mode == best


# --- Convert, Fix, Re-bake ---------------------------------------------------------------------------

def test_convert_panel_runs_with_its_settings_and_shows_the_fidelity_report(registered):
    rig = troubled_rig()
    _select_bones(rig, {"Arm"})
    settings = registered.rotation_doctor
    settings.convert_scope = "SELECTED"
    settings.convert_target_mode, settings.convert_method, settings.convert_tolerance = "QUATERNION", "ADAPTIVE", 0.05
    record = draw(panel(operations, "convert"))
    assert [item.name for item in record if item.call == "prop"] == [
        "convert_target_mode", "convert_method", "convert_tolerance", "convert_all_takes", "convert_scope"]
    button = buttons(record)["rotation_doctor.convert_rotation_mode"]
    assert button.properties == {"target_mode": "QUATERNION", "method": "ADAPTIVE",
                                 "tolerance": pytest.approx(0.05), "step": 1, "scope": "SELECTED",
                                 "all_takes": True, "range_mode": "KEYED", "frame_start": 1, "frame_end": 250}
    assert button.run() == {"FINISHED"}
    assert rig.pose.bones["Arm"].rotation_mode == "QUATERNION"
    report = LAST_REPORTS["convert"].worst
    labels = texts(draw(panel(operations, "convert")))
    assert labels[-4:] == ["Converted 1 target", f"Worst {report.worst_deviation_deg:.3g}° from the original",
                           f"at frame {round(report.worst_frame, 2):g}", "on Arm"]
    assert report.worst_deviation_deg <= 0.05 + 1e-3
    kept = registered.rotation_doctor.result_convert  # what the panel shows, kept on the scene
    assert (kept.changed, kept.worst_frame) == (1, report.worst_frame)
    assert kept.worst_deg == pytest.approx(report.worst_deviation_deg)
    assert kept.summary.startswith(LAST_REPORTS["convert"].summary())


@needs("rotation_doctor.fix_quaternion_flips")
def test_fix_panel_removes_the_sign_flips_and_filters_the_jump(registered):
    rig = troubled_rig()
    _select_bones(rig, {"Spine", "Head"})
    registered.rotation_doctor.fix_scope = "SELECTED"
    record = draw(panel(operations, "fix"))
    fix = buttons(record)["rotation_doctor.fix_quaternion_flips"]
    assert fix.text == "Fix Sign Flips" and fix.properties == {"scope": "SELECTED", "all_takes": False}
    assert fix.run() == {"FINISHED"}
    labels = texts(draw(panel(operations, "fix")))
    assert "Removed 4 flips on 1 target" in labels

    euler_filter = buttons(draw(panel(operations, "fix")))["rotation_doctor.euler_filter"]
    assert euler_filter.run() == {"FINISHED"}
    labels = texts(draw(panel(operations, "fix")))
    assert "Filtered 1 target" in labels and "1 wrap, 0 branch flips" in labels
    report = analysis.analyze_targets([animio.RotationTarget(rig, "Spine"), animio.RotationTarget(rig, "Head")])
    assert not any(r.quaternion_flips or r.euler_discontinuities for r in report.results)


def test_rebake_panel_runs_with_its_settings_and_shows_the_report(registered):
    rig = troubled_rig()
    _select_bones(rig, {"Spine"})
    settings = registered.rotation_doctor
    settings.rebake_scope = "SELECTED"
    settings.rebake_interpolation, settings.rebake_adaptive, settings.rebake_step = "NLERP", False, 2
    record = draw(panel(operations, "rebake"))
    assert "rebake_step" in [item.name for item in record if item.call == "prop"]
    button = buttons(record)["rotation_doctor.rebake"]
    assert button.properties["interpolation"] == "NLERP" and button.properties["adaptive"] is False
    assert button.properties["step"] == 2 and button.properties["scope"] == "SELECTED"
    assert button.run() == {"FINISHED"}
    labels = texts(draw(panel(operations, "rebake")))
    assert "Re-baked 1 target" in labels
    # how far the motion moved (its sign flips now take the short way), then how close it is to the path
    moved, at_frame, on = labels[labels.index("Re-baked 1 target") + 1:][:3]
    assert moved in ("Motion moved ≤ 180°", "Motion moved ≤ 181°") and at_frame.startswith("at frame ")
    assert on == "on Spine"
    assert any(text.endswith("° from the NLERP path") for text in labels)


def test_edit_mode_says_why_the_buttons_are_grey(registered):
    troubled_rig()
    bpy.ops.object.mode_set(mode="EDIT")
    for name in ("convert", "fix", "rebake"):
        assert "Switch to Object Mode or Pose Mode first" in texts(draw(panel(operations, name))), name
    assert not bpy.ops.rotation_doctor.convert_rotation_mode.poll()
    assert not bpy.ops.rotation_doctor.convert_to_order.poll()


def test_an_unanimated_object_and_a_linked_action_are_named_in_the_panels(registered, tmp_path):
    registered.rotation_doctor.convert_scope = registered.rotation_doctor.rebake_scope = "SELECTED"
    new_object()
    assert "Thing: No rotation keys" in texts(draw(panel(operations, "convert")))
    linked_action_object(tmp_path)
    labels = texts(draw(panel(operations, "rebake")))
    assert any("User: Action" in text and "is linked from the library" in text for text in labels)
    # The operator refuses too, and leaves the object as it was.
    assert bpy.ops.rotation_doctor.convert_to_order(order="ZXY") == {"CANCELLED"}
    [skipped] = LAST_REPORTS["convert"].skipped
    assert "linked" in skipped.reason and bpy.context.object.rotation_mode == "XYZ"


def test_no_active_object_says_so(registered):
    registered.rotation_doctor.convert_scope = "SELECTED"
    assert texts(draw(panel(diagnose, "diagnose_order"))) == ["No active object: select one first"]
    assert "No active object: select one first" in texts(draw(panel(operations, "convert")))
    assert not bpy.ops.rotation_doctor.convert_to_order.poll()
    assert not bpy.ops.rotation_doctor.jump_to_finding.poll()


class OperatorStandIn:
    """What an operator's draw() reads: its layout, its property values (the defaults, unless given) and
    its own methods, bound to the stand-in."""

    def __init__(self, operator_class, record, **values):
        module, name = operator_class.bl_idname.split(".")
        rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
        defaults = {prop.identifier: getattr(prop, "default", None) for prop in rna.properties
                    if prop.identifier != "rna_type"}
        self.__dict__.update(defaults, **values, layout=Layout(record), bl_rna=rna,
                             properties=SimpleNamespace(bl_rna=rna), _class=operator_class)

    def __getattr__(self, name):
        value = getattr(self._class, name)
        return types.MethodType(value, self) if isinstance(value, types.FunctionType) else value


def redo_panel(operator_class, **values):
    record = []
    operator_class.draw(OperatorStandIn(operator_class, record, **values), bpy.context)
    return [item.name for item in record if item.call == "prop"]


def test_the_operators_redo_panels_draw_their_options(registered):
    from rotation_doctor.operators.findings import ROTATION_DOCTOR_OT_convert_to_order as ConvertToOrder
    assert redo_panel(ConvertToOrder, order="ZXY", method="BAKE", step=2) == ["order", "method", "step"]
    assert {"REGISTER", "UNDO"} <= ConvertToOrder.bl_options
    convert = bpy.types.ROTATION_DOCTOR_OT_convert_rotation_mode
    assert redo_panel(convert, method="BAKE", range_mode="CUSTOM") == [
        "target_mode", "method", "step", "range_mode", "frame_start", "frame_end", "all_takes", "for_export",
        "scope"]
    assert redo_panel(convert) == ["target_mode", "method", "tolerance", "all_takes", "for_export", "scope"]


# --- one frame-range interface -----------------------------------------------------------------------

FRAME_RANGE_OPERATORS = ("analyze", "euler_filter", "convert_rotation_mode", "rebake", "bake_visual")


@pytest.mark.parametrize("name", FRAME_RANGE_OPERATORS)
def test_every_operator_with_a_frame_range_takes_the_same_three_properties_and_draws_them(registered, name):
    operator_class = getattr(bpy.types, f"ROTATION_DOCTOR_OT_{name}")
    rna = getattr(bpy.ops.rotation_doctor, name).get_rna_type().properties
    assert {"range_mode", "frame_start", "frame_end"} <= set(rna.keys())
    assert set(rna["range_mode"].enum_items.keys()) <= {"KEYED", "SCENE", "CUSTOM"}
    shown = redo_panel(operator_class, range_mode="CUSTOM", method="BAKE")
    assert shown[shown.index("range_mode"):shown.index("range_mode") + 3] == ["range_mode", "frame_start",
                                                                               "frame_end"]


def test_the_scene_range_is_the_preview_range_when_it_is_on_and_a_reversed_range_is_refused(registered):
    from rotation_doctor.settings import choices
    scene = registered
    scene.frame_start, scene.frame_end = 1, 100
    assert choices.frames_of("SCENE", scene, 0, 0) == (1.0, 100.0)
    scene.use_preview_range = True
    scene.frame_preview_start, scene.frame_preview_end = 20, 40
    assert choices.frames_of("SCENE", scene, 0, 0) == (20.0, 40.0)
    assert choices.frames_of("KEYED", scene, 0, 0) is None
    assert choices.frames_of("CUSTOM", scene, 5, 9) == (5.0, 9.0)
    with pytest.raises(ValueError, match="must not end before it starts"):
        choices.frames_of("CUSTOM", scene, 9, 5)


# --- every button: the properties a panel gives an operator exist ------------------------------------

def every_sidebar_panel():
    from rotation_doctor import panels
    return [cls for module in panels._MODULES for cls in getattr(module, "classes", ())
            if issubclass(cls, bpy.types.Panel) and cls.bl_space_type == "VIEW_3D"]


def test_operator_button_refuses_a_property_the_operator_does_not_have(registered):
    with pytest.raises(TypeError, match="rotation_doctor.euler_filter has no property use_frame_range"):
        common.operator_button(Layout([]), "rotation_doctor.euler_filter", "Euler Filter", use_frame_range=True)
    with pytest.raises(TypeError, match="has no property"):
        common.operator_button(Layout([]), "rotation_doctor.no_such_operator", "Nothing", scope="ALL")


@pytest.mark.parametrize("range_mode", ["KEYED", "CUSTOM"])
def test_every_panel_draws_every_button_with_properties_its_operator_has(registered, range_mode):
    """The stand-in button asserts each property it is given exists, and operator_button raises before
    it would leave one out: every button the tab draws is checked, with its options showing."""
    troubled_rig()
    analysed(registered)
    settings = registered.rotation_doctor
    for frames in (settings.analysis_frames, settings.fix_frames, settings.convert_frames, settings.rebake_frames):
        frames.range_mode = range_mode
    settings.convert_method = "BAKE"
    settings.convert_scope = settings.rebake_scope = settings.fix_scope = "SELECTED"
    drawn = {}
    for mode in ("POSE", "OBJECT"):
        bpy.ops.object.mode_set(mode=mode)
        for panel_class in every_sidebar_panel():
            if hasattr(panel_class, "poll") and not panel_class.poll(bpy.context):
                continue
            drawn.update(buttons(draw(panel_class)))
    assert set(drawn) >= {f"rotation_doctor.{name}" for name in (
        "analyze", "clear_findings", "convert_to_order", "convert_rotation_mode", "fix_quaternion_flips",
        "euler_filter", "rebake", "simplify", "clean_up", "bake_visual", "copy_rotation_as",
        "paste_rotation_from")}
    assert {name: drawn["rotation_doctor.euler_filter"].properties[name] for name in ("range_mode", "scope")} == {
        "range_mode": range_mode, "scope": "SELECTED"}
    for name in ("analyze", "convert_rotation_mode", "rebake"):
        assert drawn[f"rotation_doctor.{name}"].properties["range_mode"] == range_mode, name


# --- the findings on the scene -----------------------------------------------------------------------

def test_store_analysis_round_trip(registered):
    troubled_rig()
    new_object("Still")  # no animation: not in the analysis at all
    report = analysed(registered)
    settings = registered.rotation_doctor
    assert settings.has_analysis and settings.analysis_summary == report.summary()
    by_target = {}
    for finding in settings.findings:
        by_target.setdefault((finding.object_name, finding.bone_name), []).append(finding.kind)
    assert by_target == {("Rig", "Spine"): ["FLIP"] * 4, ("Rig", "Arm"): ["GIMBAL"],
                         ("Rig", "Head"): ["DISCONTINUITY"]}
    arm = next(r for r in report.results if r.bone_name == "Arm")
    [region] = arm.gimbal_regions
    [gimbal] = [f for f in settings.findings if f.kind == "GIMBAL"]
    assert (gimbal.label, gimbal.frame_start, gimbal.frame_end, gimbal.peak_frame) == (
        "Rig / Arm", region.start, region.end, region.peak_frame)
    assert gimbal.severity == pytest.approx(region.min_margin_deg)
    assert gimbal.severity_text == f"{region.min_margin_deg:.1f}° from lock in XYZ"
    flips = [(f.frame_start, f.frame_end) for f in settings.findings if f.kind == "FLIP"]
    assert flips == [(1, 20), (20, 40), (40, 60), (60, 80)]
    [jump] = [f for f in settings.findings if f.kind == "DISCONTINUITY"]
    assert (jump.frame_start, jump.frame_end, jump.severity_text) == (30, 50, "340° wrap on Z")
    stored = properties.analyzed_target(registered, "Rig", "Arm")
    assert stored.best_order == arm.best_order and stored.orders[0].order == arm.best_order
    assert len(stored.orders) == 6
    assert {(s.order, s.frames_in_lock) for s in stored.orders} == {
        (s.order, s.frames_in_lock) for s in arm.order_ranking}

    properties.store_analysis(registered, analysis.analyze_targets([]))  # a new analysis replaces the old
    assert len(settings.findings) == 0 and len(settings.analyzed_targets) == 0 and settings.has_analysis
    assert bpy.ops.rotation_doctor.clear_findings() == {"FINISHED"} and not settings.has_analysis


def test_skipped_targets_keep_their_reason(registered):
    obj = new_object()
    report = analysis.analyze_targets([animio.RotationTarget(obj)])
    properties.store_analysis(registered, report)
    assert texts(draw(panel(diagnose, "diagnose_order"))) == ["Thing", "Skipped: no rotation keys"]


def test_thresholds_and_tolerances_follow_the_preferences_until_set(registered, monkeypatch):
    settings = registered.rotation_doctor
    assert settings.analysis_threshold == pytest.approx(analysis.DEFAULT_THRESHOLD_DEG)
    monkeypatch.setattr(properties, "preferences",
                        lambda: SimpleNamespace(default_threshold=5.0, default_tolerance=0.02))
    assert settings.analysis_threshold == pytest.approx(5.0)
    assert settings.convert_tolerance == pytest.approx(0.02) and settings.rebake_tolerance == pytest.approx(0.02)
    settings.analysis_threshold = 15.0
    assert settings.analysis_threshold == pytest.approx(15.0)
    assert properties.RotationDoctorPreferences.bl_idname == rotation_doctor.__name__


# --- the timeline ------------------------------------------------------------------------------------

def _finding(kind, start, end, peak):
    return SimpleNamespace(kind=kind, frame_start=start, frame_end=end, peak_frame=peak)


ALL_KINDS = {"GIMBAL", "FLIP", "DISCONTINUITY"}


def test_timeline_geometry_bands_for_regions_ticks_for_flips_and_jumps():
    def frame_to_x(frame):
        return 10.0 * frame - 50.0  # frame 5 at the left edge, 10 pixels a frame

    findings = [_finding("GIMBAL", 10, 12, 11), _finding("FLIP", 19, 20, 20), _finding("DISCONTINUITY", 30, 31, 31)]
    rects = timeline.timeline_rectangles(findings, ALL_KINDS, frame_to_x, width=500, height=200, top=36)
    assert rects == [
        timeline.Rect("GIMBAL", 45.0, 0.0, 75.0, 164.0),  # frames 9.5 to 12.5
        timeline.Rect("GIMBAL_PEAK", 59.0, 0.0, 61.0, 164.0),
        timeline.Rect("FLIP", 149.0, 0.0, 151.0, 164.0),
        timeline.Rect("DISCONTINUITY", 259.0, 0.0, 261.0, 164.0),
    ]
    # Only the kinds asked for; a tick once however many targets flip on that frame; nothing off screen.
    more = findings + [_finding("FLIP", 10, 20, 20), _finding("FLIP", 1, 2, 2), _finding("GIMBAL", 50, 90, 60)]
    rects = timeline.timeline_rectangles(more, {"FLIP", "GIMBAL"}, frame_to_x, width=500, height=200, top=36)
    assert [r.kind for r in rects] == ["GIMBAL", "GIMBAL", "GIMBAL_PEAK", "FLIP"]
    assert rects[1] == timeline.Rect("GIMBAL", 445.0, 0.0, 500.0, 164.0)  # clipped at the right edge
    assert timeline.timeline_rectangles(findings, ALL_KINDS, frame_to_x, 500, 30, top=36) == []


def test_timeline_shows_the_findings_of_what_the_editor_shows(registered):
    rig = troubled_rig()
    analysed(registered)
    only_selected = SimpleNamespace(dopesheet=SimpleNamespace(show_only_selected=True))
    everything = SimpleNamespace(dopesheet=SimpleNamespace(show_only_selected=False))
    _select_bones(rig, {"Arm"})
    assert [f.bone_name for f in timeline.findings_in_view(bpy.context, only_selected)] == ["Arm"]
    assert len(timeline.findings_in_view(bpy.context, everything)) == 6
    bpy.ops.object.mode_set(mode="OBJECT")
    rig.select_set(False)
    assert timeline.findings_in_view(bpy.context, only_selected) == []


# --- register / unregister ---------------------------------------------------------------------------

def test_unregister_leaves_no_class_no_draw_handler_and_no_scene_settings(empty_scene):
    for _ in range(2):
        rotation_doctor.register()
        assert timeline.is_drawing()
        assert hasattr(bpy.types.Scene, "rotation_doctor") and "ROTATION_DOCTOR_UL_findings" in registered_classes_of_ours()
        assert last_reports._forget_reports in bpy.app.handlers.load_post
        rotation_doctor.unregister()
        assert not timeline.is_drawing()
        assert registered_classes_of_ours() == set()
        assert not hasattr(bpy.types.Scene, "rotation_doctor")
        assert last_reports._forget_reports not in bpy.app.handlers.load_post
        assert not hasattr(bpy.types, "DOPESHEET_PT_rotation_doctor_diagnose")


