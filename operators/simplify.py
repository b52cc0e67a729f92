# SPDX-License-Identifier: GPL-3.0-or-later
"""The operators of the Clean Up panel: Simplify (as few rotation keys as hold the motion within a
tolerance in degrees), Clean Up (fix sign flips, Euler filter, smooth when asked, then simplify) and
Bake Visual (what constraints show, keyed in each target's own mode)."""

import bpy

from ..operations import cleanup, simplify, smooth, visualbake
from ..settings import choices
from ..settings import option_properties
from .export_check import ForExport
from .scope import FrameRange, ScopedOperation


class _KeyReducing(ForExport, ScopedOperation):
    """What Simplify and Clean Up share: the tolerance, kept keys and scope, drawn in the redo panel."""

    tolerance: option_properties.simplify_tolerance_property()
    keep_selected: bpy.props.BoolProperty(
        name="Keep Selected Keys", default=False,
        description="Keep every frame where a rotation channel has a selected key, with its pose (contacts)")
    all_takes: option_properties.all_takes_property("clean up or simplify")

    def draw_options(self, layout):
        for name in ("tolerance", "keep_selected", "all_takes", "for_export"):
            layout.prop(self, name)

    def library_options(self, context):
        options = simplify.SimplifyOptions(self.tolerance, self.keep_selected, self.all_takes)
        options.validate()
        return options


class _Simplifying(_KeyReducing):
    """Simplify: the tolerance in degrees, or as a distance at the bones' tips."""

    tolerance_unit: option_properties.tolerance_unit_property()
    tolerance_cm: option_properties.tip_tolerance_property()

    def draw_options(self, layout):
        layout.row().prop(self, "tolerance_unit", expand=True)
        if self.tolerance_unit == "TIP_DISTANCE":
            layout.prop(self, "tolerance_cm")
        super().draw_options(layout)

    def library_options(self, context):
        at_tips = self.tolerance_unit == "TIP_DISTANCE"
        options = simplify.SimplifyOptions(self.tolerance, self.keep_selected, self.all_takes,
                                           tolerance_cm=self.tolerance_cm if at_tips else None)
        options.validate()
        return options


class _CleaningUp(_KeyReducing):
    """Clean Up: Simplify's options, and its smooth step (off unless Smooth is on)."""

    smooth: bpy.props.BoolProperty(
        name="Smooth", default=False,
        description="Smooth the rotations (Smooth Rotations, at the cutoff) after the fixes, before simplifying")
    smooth_cutoff: option_properties.smooth_cutoff_property(what="; Clean Up's smooth step")
    smooth_order: option_properties.smooth_order_property()
    smooth_cap: option_properties.smooth_cap_property()

    def draw_options(self, layout):
        super().draw_options(layout)
        layout.prop(self, "smooth")
        if self.smooth:
            for name in ("smooth_cutoff", "smooth_order", "smooth_cap"):
                layout.prop(self, name)

    def library_options(self, context):
        options = super().library_options(context)
        if not self.smooth:
            return options, None
        smoothing = smooth.SmoothOptions(cutoff_hz=self.smooth_cutoff, order=self.smooth_order,
                                         cap_deg=self.smooth_cap, keep_selected=self.keep_selected)
        smoothing.validate(context.scene.render.fps / context.scene.render.fps_base)
        return options, smoothing

    def run(self, context, targets, options, progress):
        return cleanup.clean_up(targets, options[0], progress=progress, smooth_options=options[1])


def _key_reducing_operator(name, label, verb, progress_verb, library_call, changes, doc, base=_KeyReducing):
    """A Blender operator class of :class:`_KeyReducing` (or `base`) named ``ROTATION_DOCTOR_OT_<name>``,
    whose `library_call(targets, options, progress=)` makes its report and whose report lists in `changes`
    what it changed."""
    return type(f"ROTATION_DOCTOR_OT_{name}", (base, bpy.types.Operator), {
        "__doc__": doc, "__module__": __name__, "__annotations__": {"scope": option_properties.scope_property(verb)},
        "bl_idname": f"rotation_doctor.{name}", "bl_label": label, "verb": verb, "progress_verb": progress_verb,
        "report_key": name, "library_call": staticmethod(library_call), "changes": changes})


ROTATION_DOCTOR_OT_simplify = _key_reducing_operator(
    "simplify", "Simplify Rotation Keys", "simplify", "Simplifying", simplify.simplify_targets, "simplified",
    "Remove rotation keys that the motion does not need: the rotation Blender plays stays within the "
    "tolerance (degrees) of the original at any time, in each target's own rotation mode; the first and "
    "last keys (and, when asked, the selected ones) stay; or, with Distance at Tips, no bone's head or tail "
    "moves further than the tip tolerance (cm) through its chain", base=_Simplifying)
ROTATION_DOCTOR_OT_clean_up = _key_reducing_operator(
    "clean_up", "Clean Up Rotations", "clean up", "Cleaning up", cleanup.clean_up, "changed",
    "Fix quaternion sign flips, remove Euler discontinuities (in each rotation's own order), smooth when "
    "asked, then simplify within the tolerance: one click for motion capture", base=_CleaningUp)


class ROTATION_DOCTOR_OT_bake_visual(FrameRange, ScopedOperation, bpy.types.Operator):
    """Key the rotation Blender shows (constraints, IK, drivers) in each target's own rotation mode,
    continuous (no flips, no wraps), with as few keys as the tolerance allows or a key every Step frames"""

    bl_idname = "rotation_doctor.bake_visual"
    bl_label = "Bake Visual Rotation"
    verb, progress_verb, report_key, changes = "bake", "Baking", "bake_visual", "baked"

    scope: option_properties.scope_property("bake (All: those with constraints, and the bones IK moves)")
    step: bpy.props.IntProperty(
        name="Step", default=0, min=0, soft_max=10,
        description="A key every this many frames; 0 keys only where the tolerance needs one")
    tolerance: option_properties.simplify_tolerance_property(
        "the keys may differ from what is shown at a frame (with Step 0)")
    tolerance_unit: option_properties.tolerance_unit_property()
    tolerance_cm: option_properties.tip_tolerance_property()
    # What constraints show has no keys to take a range from: the scene's range, or Start to End.
    range_mode: option_properties.range_mode_property(choices.FRAME_RANGE_ITEMS_WITHOUT_KEYS, "SCENE")
    clear_constraints: bpy.props.BoolProperty(
        name="Clear Constraints", default=False,
        description="Remove the constraints of the baked objects and bones afterwards")

    def draw_options(self, layout):
        layout.prop(self, "step")
        adaptive = layout.column()
        adaptive.active = self.step == 0
        adaptive.row().prop(self, "tolerance_unit", expand=True)
        if self.tolerance_unit == "TIP_DISTANCE":
            adaptive.prop(self, "tolerance_cm")
        adaptive.prop(self, "tolerance")
        self.draw_frame_range(layout)
        layout.prop(self, "clear_constraints")

    def targets(self, context):
        if self.scope == "ALL":
            return visualbake.constrained_targets(context.scene.objects)
        return super().targets(context)

    def no_targets(self, context):
        if self.scope == "ALL":  # not "select some, or set Scope to All": it is All
            return "Nothing to bake: no object or bone has constraints"
        return super().no_targets(context)

    def library_options(self, context):
        at_tips = self.tolerance_unit == "TIP_DISTANCE" and not self.step  # (a Step keys every Step frames)
        options = visualbake.BakeOptions(self.tolerance, self.step or None, self.frames(context),
                                         self.clear_constraints, tolerance_cm=self.tolerance_cm if at_tips else None)
        options.validate()
        return options

    def run(self, context, targets, options, progress):
        return visualbake.bake_visual(targets, options, progress=progress, scene=context.scene)


classes = (ROTATION_DOCTOR_OT_simplify, ROTATION_DOCTOR_OT_clean_up, ROTATION_DOCTOR_OT_bake_visual)
register, unregister = bpy.utils.register_classes_factory(classes)
