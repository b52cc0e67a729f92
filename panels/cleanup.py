# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Clean Up" panel: Simplify, Smooth Rotations, Bake Visual and Clean Up (fix flips, Euler filter,
smooth when asked, simplify), their main
options (kept on the scene, in a settings group of this panel's own) and the report of each one's last run.
"""

import bpy

from ..settings import option_properties
from ..settings.choices import DEFAULT_SCOPE
from .common import (ClosedPanel, draws_settings, mode_note, operator_button, panels_for_every_space, report_lines,
                     stored_lines, take_row)

SIMPLIFY = "rotation_doctor.simplify"
BAKE_VISUAL = "rotation_doctor.bake_visual"
CLEAN_UP = "rotation_doctor.clean_up"
SMOOTH = "rotation_doctor.smooth"


class ROTATION_DOCTOR_PG_cleanup(bpy.types.PropertyGroup):
    """The Clean Up panel's settings, on the scene."""

    tolerance: option_properties.simplify_tolerance_property(
        "the rotation may differ from the original (or from what constraints show) at any time: Simplify, "
        "Clean Up and the adaptive bake")
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False,
        description="Simplify and Clean Up keep every frame where a rotation channel has a selected key")
    scope: option_properties.scope_property("clean up, simplify or bake", DEFAULT_SCOPE)
    all_takes: option_properties.all_takes_property("clean up, simplify or smooth")
    bake_step: bpy.props.IntProperty(
        name="Bake Step", default=0, min=0, soft_max=10,
        description="Bake Visual: a key every this many frames; 0 keys only where the tolerance needs one")
    bake_clear_constraints: bpy.props.BoolProperty(
        name="Clear Constraints", default=False,
        description="Bake Visual: remove the constraints of the baked objects and bones afterwards")
    tolerance_unit: option_properties.tolerance_unit_property()
    tolerance_cm: option_properties.tip_tolerance_property()
    smooth_cutoff: option_properties.smooth_cutoff_property()
    smooth_order: option_properties.smooth_order_property()
    smooth_cap: option_properties.smooth_cap_property()
    smooth_cap_unit: option_properties.smooth_cap_unit_property()
    smooth_cap_cm: option_properties.smooth_cap_cm_property()
    cleanup_smooth: bpy.props.BoolProperty(
        name="Smooth in Clean Up", default=False,
        description="Clean Up also smooths the rotations (at the cutoff, within the cap) before simplifying")


class CleanupPanel(ClosedPanel):
    """Fewer keys within a tolerance in degrees, bake what constraints show, or both fixes and simplify in one"""

    panel_name = "cleanup"
    bl_label = "Clean Up"

    @draws_settings("rotation_doctor_cleanup")
    def draw(layout, context, settings):
        layout.prop(settings, "tolerance", text="Tolerance (°)")
        layout.prop(settings, "keep_selected")
        layout.row().prop(settings, "scope", expand=True)
        mode_note(layout, context)
        take_row(layout, context, settings, "all_takes")
        reducing = {"tolerance": settings.tolerance, "keep_selected": settings.keep_selected, "scope": settings.scope,
                    "all_takes": settings.all_takes}
        smoothing = {"cutoff": settings.smooth_cutoff, "order": settings.smooth_order, "cap": settings.smooth_cap}
        row = layout.row()
        row.scale_y = 1.2
        _button_and_result(row, layout, context, CLEAN_UP, "Clean Up", "BRUSH_DATA", "clean_up", **reducing,
                           smooth=settings.cleanup_smooth,
                           **{f"smooth_{name}": value for name, value in smoothing.items()})
        layout.row().prop(settings, "tolerance_unit", expand=True)
        if settings.tolerance_unit == "TIP_DISTANCE":
            layout.prop(settings, "tolerance_cm")
        _button_and_result(layout, layout, context, SIMPLIFY, "Simplify", "IPO_BEZIER", "simplify", **reducing,
                           tolerance_unit=settings.tolerance_unit, tolerance_cm=settings.tolerance_cm)
        layout.separator()
        column = layout.column(align=True)
        for name in ("smooth_cutoff", "smooth_order", "smooth_cap"):
            column.prop(settings, name)
        layout.prop(settings, "cleanup_smooth")
        layout.row().prop(settings, "smooth_cap_unit", expand=True)
        if settings.smooth_cap_unit == "TIP_DISTANCE":
            layout.prop(settings, "smooth_cap_cm")
        _button_and_result(layout, layout, context, SMOOTH, "Smooth Rotations", "SMOOTHCURVE", "smooth", **smoothing,
                           cap_unit=settings.smooth_cap_unit, cap_cm=settings.smooth_cap_cm,
                           keep_selected=settings.keep_selected, scope=settings.scope, all_takes=settings.all_takes)
        layout.separator()
        layout.prop(settings, "bake_step")
        layout.prop(settings, "bake_clear_constraints")
        _button_and_result(layout, layout, context, BAKE_VISUAL, "Bake Visual", "CONSTRAINT", "bake_visual",
                           tolerance=settings.tolerance, step=settings.bake_step,
                           tolerance_unit=settings.tolerance_unit, tolerance_cm=settings.tolerance_cm,
                           clear_constraints=settings.bake_clear_constraints, scope=settings.scope)


def _button_and_result(where, layout, context, idname, text, icon, key, **properties):
    """The operator's button (in `where`), then the result of its last run below it."""
    operator_button(where, idname, text, icon, **properties)
    report_lines(layout, stored_lines(context.scene, key), key)


_PANELS = panels_for_every_space(CleanupPanel)
globals().update(_PANELS)
classes = (ROTATION_DOCTOR_PG_cleanup,) + tuple(_PANELS.values())

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.rotation_doctor_cleanup = bpy.props.PointerProperty(type=ROTATION_DOCTOR_PG_cleanup)


def unregister():
    del bpy.types.Scene.rotation_doctor_cleanup
    _unregister_classes()
