# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that converts the rotation mode of animation without changing the motion."""

import bpy

import dataclasses

from ..operations import analysis, conversion
from ..operations.report import Status
from ..settings import choices
from ..settings import option_properties
from .long_work import StepwiseOperation
from .export_check import ForExport
from .scope import FrameRange, ScopedOperation


class Conversion(ForExport, ScopedOperation):
    """What Convert and Convert to Order share: the method and its tolerance or step, the library call."""

    verb, progress_verb, report_key, changes = "convert", "Converting", "convert", "converted"
    library_call = staticmethod(conversion.convert_targets)
    mode_property = "target_mode"

    method: option_properties.method_property()
    tolerance: option_properties.conversion_tolerance_property()
    step: option_properties.bake_step_property()

    def draw_options(self, layout):
        layout.prop(self, self.mode_property)
        layout.prop(self, "method")
        if self.method == "ADAPTIVE":
            layout.prop(self, "tolerance", text="Tolerance (°)")
        elif self.method == "BAKE":
            self.draw_bake_options(layout)

    def draw_bake_options(self, layout):
        layout.prop(self, "step")

    def conversion_options(self, **more):
        mode = getattr(self, self.mode_property)
        options = conversion.ConversionOptions(
            target_mode="XYZ" if mode == choices.BEST_ORDER else mode,  # (each group's order: its own)
            method=self.method, tolerance_deg=self.tolerance, step=self.step, **more)
        options.validate()
        return options


class ROTATION_DOCTOR_OT_convert_rotation_mode(StepwiseOperation, FrameRange, Conversion, bpy.types.Operator):
    """Change the rotation mode and convert the animation with it, keeping the motion"""

    bl_idname = "rotation_doctor.convert_rotation_mode"
    bl_label = "Convert Rotation Mode"
    # Invoked: a batch of targets per step, Esc cancels and puts everything back (long_work).
    library_steps = staticmethod(conversion.conversion_steps)
    cancel_message = "Conversion cancelled: every curve and rotation mode is as it was"

    target_mode: option_properties.target_mode_property()
    scope: option_properties.scope_property("convert")
    all_takes: option_properties.all_takes_property("convert", default=True)  # (so that they play in the new mode)

    def draw_options(self, layout):
        Conversion.draw_options(self, layout)
        layout.prop(self, "all_takes")
        layout.prop(self, "for_export")

    def draw_bake_options(self, layout):
        Conversion.draw_bake_options(self, layout)
        self.draw_frame_range(layout)

    def library_options(self, context):
        # Only Bake has a range: Keys Only and Adaptive convert whole curves (one curve, one mode).
        frames = self.frames(context) if self.method == "BAKE" else None
        return self.conversion_options(frame_range=frames, all_takes=self.all_takes)

    def invoke(self, context, event):
        if self.target_mode == choices.BEST_ORDER:  # a conversion per order: run at once (no Esc)
            return self.execute(context)
        return super().invoke(context, event)

    def run(self, context, targets, options, progress):
        if self.target_mode == choices.BEST_ORDER:
            return convert_each_to_best_order(targets, options, progress)
        return super().run(context, targets, options, progress)


def convert_each_to_best_order(targets, options, progress=None):
    """Each target converted to the Euler order the analysis ranks best for it (one conversion per
    order, with `options` but their mode), as one ``conversion.ConversionReport``; a target the
    analysis cannot read is skipped with its reason."""
    ranking = analysis.analyze_targets(targets, analysis.AnalysisOptions(frame_range=options.frame_range))
    by_order, merged = {}, conversion.ConversionReport(dataclasses.replace(options, target_mode="each one's best order"))
    for target, ranked in zip(targets, ranking.results):
        if ranked.status is Status.DONE:
            by_order.setdefault(ranked.best_order, []).append(target)
        else:
            skipped = conversion.TargetResult.of(target, target.rotation_mode, "")
            skipped.skip(ranked.reason)
            merged.results.append(skipped)
    for order, group in by_order.items():
        report = conversion.convert_targets(group, dataclasses.replace(options, target_mode=order), progress=progress)
        merged.results.extend(report.results)
        merged.warnings.extend(report.warnings)
        merged.takes_left_alone.extend(t for t in report.takes_left_alone if t not in merged.takes_left_alone)
    return merged


classes = (ROTATION_DOCTOR_OT_convert_rotation_mode,)
register, unregister = bpy.utils.register_classes_factory(classes)
