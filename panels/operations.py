# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Convert", "Fix" and "Re-bake" panels: each operator's main options (kept on the scene), its button
with its scope beside it, and the result of its last run (how many targets, the worst deviation in
degrees and where), as kept on the scene by ``shown_results`` so that undo and redo show the right one.
"""

import bpy

from ..settings.option_properties import draw_frame_range, frame_range_values
from ..settings.targets import active_target, target_problem
from .common import (ClosedPanel, draws_settings, mode_note, panels_for_every_space, report_lines,
                     scope_and_button, settings_for, stored_lines, take_row)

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


def _button_and_result(layout, context, settings, prefix, idname, text, icon, key, note=True, scale_y=1.2,
                       **properties):
    """Why the button cannot work here (once per panel: `note`), the button with its scope (the setting
    ``<prefix>scope``) beside it, and the result of its last run."""
    scope_name = prefix + "scope"
    if note and not mode_note(layout, context):
        _active_note(layout, context, getattr(settings, scope_name))
    scope_and_button(layout, settings, scope_name, idname, text, icon, scale_y=scale_y,
                     scope=getattr(settings, scope_name), **properties)
    report_lines(layout, stored_lines(context.scene, key), key)


class ConvertPanel(ClosedPanel):
    """Change the rotation mode and convert the animation with it, keeping the motion"""

    panel_name = "convert"
    bl_label = "Convert"

    @draws_settings()
    def draw(layout, context, settings):
        layout.prop(settings, "convert_target_mode", text="To")
        layout.prop(settings, "convert_method")
        if settings.convert_method == "ADAPTIVE":
            layout.prop(settings, "convert_tolerance", text="Tolerance (°)")
        elif settings.convert_method == "BAKE":
            layout.prop(settings, "convert_step")
            draw_frame_range(layout, settings.convert_frames)
        take_row(layout, context, settings, "convert_all_takes")
        _button_and_result(layout, context, settings, "convert_", CONVERT, "Convert", "FILE_REFRESH", "convert",
                           **settings_for(settings, "convert_", ("target_mode", "method", "tolerance", "step",
                                                                 "all_takes")),
                           **frame_range_values(settings.convert_frames))


class FixPanel:  # open: the second step of a clean-up, right after Diagnose
    """Make quaternion keys continuous, and filter Euler jumps in any order, keeping the pose at every key"""

    panel_name = "fix"
    bl_label = "Fix"

    @draws_settings()
    def draw(layout, context, settings):
        take_row(layout, context, settings, "fix_all_takes")
        _button_and_result(layout, context, settings, "fix_", FIX_FLIPS, "Fix Sign Flips", "ARROW_LEFTRIGHT",
                           "fix_quaternion_flips", scale_y=1.0, all_takes=settings.fix_all_takes)
        layout.separator()
        draw_frame_range(layout, settings.fix_frames)
        _button_and_result(layout, context, settings, "fix_", EULER_FILTER, "Euler Filter", "IPO_CONSTANT",
                           "euler_filter", note=False, scale_y=1.0, all_takes=settings.fix_all_takes,
                           **frame_range_values(settings.fix_frames))


class RebakePanel(ClosedPanel):
    """Re-bake rotations so that the in-betweens follow SLERP, NLERP or SQUAD, keeping the key poses"""

    panel_name = "rebake"
    bl_label = "Re-bake"

    @draws_settings()
    def draw(layout, context, settings):
        for name in ("interpolation", "timing", "adaptive"):
            layout.prop(settings, f"rebake_{name}")
        if settings.rebake_adaptive:
            layout.prop(settings, "rebake_tolerance", text="Tolerance (°)")
        else:
            layout.prop(settings, "rebake_step")
        draw_frame_range(layout, settings.rebake_frames)
        take_row(layout, context, settings, "rebake_all_takes")
        _button_and_result(layout, context, settings, "rebake_", REBAKE, "Re-bake", "IPO_EASE_IN_OUT", "rebake",
                           **settings_for(settings, "rebake_", ("interpolation", "timing", "adaptive",
                                                                "tolerance", "step", "all_takes")),
                           **frame_range_values(settings.rebake_frames))


_PANELS = panels_for_every_space(ConvertPanel, FixPanel, RebakePanel)
globals().update(_PANELS)
classes = tuple(_PANELS.values())

register, unregister = bpy.utils.register_classes_factory(classes)
