# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Convert", "Fix" and "Re-bake" panels: each operator's main options (kept on the scene), its button
with its scope beside it, and the result of its last run (how many targets, the worst deviation in
degrees and where), as kept on the scene by ``shown_results`` so that undo and redo show the right one.
"""

import bpy
from bpy.app.handlers import persistent

from ..operators.findings import active_target, target_problem
from ..operators.scope import LAST_REPORTS
from .common import mode_note, panels_for_every_space, report_lines, scope_and_button, stored_lines

CONVERT = "rotation_doctor.convert_rotation_mode"
FIX_FLIPS = "rotation_doctor.fix_quaternion_flips"
EULER_FILTER = "rotation_doctor.euler_filter"
REBAKE = "rotation_doctor.rebake"


def _active_note(layout, context, scope):
    """With scope Selected, say what is wrong with the active object or bone, if anything."""
    if scope != "SELECTED":
        return
    target, message = active_target(context)
    if target is None:
        layout.label(text=message, icon="INFO")
        return
    try:
        problem = target_problem(target)
    except Exception as error:  # a draw() error would only reach the console
        problem = str(error) or type(error).__name__
    if problem:
        layout.label(text=f"{target.bone_name or target.owner.name}: {problem}", icon="INFO")


def _split(layout):
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout


class ConvertPanel:
    """Change the rotation mode and convert the animation with it, keeping the motion"""

    panel_name = "convert"
    bl_label = "Convert"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        settings = getattr(getattr(context, "scene", None), "rotation_doctor", None)
        if settings is None:
            return
        layout = _split(self.layout)
        layout.prop(settings, "convert_target_mode", text="To")
        layout.prop(settings, "convert_method")
        if settings.convert_method == "ADAPTIVE":
            layout.prop(settings, "convert_tolerance", text="Tolerance (°)")
        elif settings.convert_method == "BAKE":
            layout.prop(settings, "convert_step")
        if not mode_note(layout, context):
            _active_note(layout, context, settings.convert_scope)
        scope_and_button(layout, settings, "convert_scope", CONVERT, "Convert", "FILE_REFRESH",
                         target_mode=settings.convert_target_mode, method=settings.convert_method,
                         tolerance=settings.convert_tolerance, step=settings.convert_step,
                         scope=settings.convert_scope)
        report_lines(layout, stored_lines(context.scene, "convert"), "convert")


class FixPanel:
    """Make quaternion keys continuous, and filter Euler jumps in any order, keeping the pose at every key"""

    panel_name = "fix"
    bl_label = "Fix"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        settings = getattr(getattr(context, "scene", None), "rotation_doctor", None)
        if settings is None:
            return
        layout = _split(self.layout)
        if not mode_note(layout, context):
            _active_note(layout, context, settings.fix_scope)
        scope_and_button(layout, settings, "fix_scope", FIX_FLIPS, "Fix Sign Flips", "ARROW_LEFTRIGHT",
                         scale_y=1.0, scope=settings.fix_scope)
        report_lines(layout, stored_lines(context.scene, "fix_quaternion_flips"), "fix_quaternion_flips")
        layout.separator()
        layout.prop(settings, "fix_use_frame_range")
        if settings.fix_use_frame_range:
            column = layout.column(align=True)
            column.prop(settings, "fix_frame_start")
            column.prop(settings, "fix_frame_end", text="End")
        scope_and_button(layout, settings, "fix_scope", EULER_FILTER, "Euler Filter", "IPO_CONSTANT",
                         scale_y=1.0, scope=settings.fix_scope, use_frame_range=settings.fix_use_frame_range,
                         range_mode="CUSTOM" if settings.fix_use_frame_range else "ALL",
                         frame_start=settings.fix_frame_start, frame_end=settings.fix_frame_end)
        report_lines(layout, stored_lines(context.scene, "euler_filter"), "euler_filter")


class RebakePanel:
    """Re-bake rotations so that the in-betweens follow SLERP, NLERP or SQUAD, keeping the key poses"""

    panel_name = "rebake"
    bl_label = "Re-bake"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        settings = getattr(getattr(context, "scene", None), "rotation_doctor", None)
        if settings is None:
            return
        layout = _split(self.layout)
        layout.prop(settings, "rebake_interpolation")
        layout.prop(settings, "rebake_timing")
        layout.prop(settings, "rebake_adaptive")
        if settings.rebake_adaptive:
            layout.prop(settings, "rebake_tolerance", text="Tolerance (°)")
        else:
            layout.prop(settings, "rebake_step")
        if not mode_note(layout, context):
            _active_note(layout, context, settings.rebake_scope)
        scope_and_button(layout, settings, "rebake_scope", REBAKE, "Re-bake", "IPO_EASE_IN_OUT",
                         interpolation=settings.rebake_interpolation, timing=settings.rebake_timing,
                         adaptive=settings.rebake_adaptive, tolerance=settings.rebake_tolerance,
                         step=settings.rebake_step, scope=settings.rebake_scope)
        report_lines(layout, stored_lines(context.scene, "rebake"), "rebake")


@persistent
def _forget_reports(_filepath=None):
    """The last reports describe the file they were made in: forget them when another file opens."""
    LAST_REPORTS.clear()


_PANELS = panels_for_every_space(ConvertPanel, FixPanel, RebakePanel)
globals().update(_PANELS)
classes = tuple(_PANELS.values())

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.app.handlers.load_post.append(_forget_reports)


def unregister():
    if _forget_reports in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_forget_reports)
    _unregister_classes()
