# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that finds gimbal lock, quaternion sign flips and Euler discontinuities; changes nothing."""

import bpy

from ..operations import analysis
from ..settings import last_reports
from ..settings import option_properties
from .long_work import StepwiseOperation
from .recount import keep_analysis
from .scope import FrameRange, ScopedOperation


class ROTATION_DOCTOR_OT_analyze(StepwiseOperation, FrameRange, ScopedOperation, bpy.types.Operator):
    """Find gimbal lock, quaternion sign flips and Euler jumps in rotation animation, and rank the
    Euler orders. Changes no animation"""

    bl_idname = "rotation_doctor.analyze"
    bl_label = "Analyze Rotations"
    # It changes no animation, but it replaces the scene's findings: an undo step of its own, so that
    # undoing a later Fix brings back these findings, not those of the analysis before.
    bl_options = {"REGISTER", "UNDO"}
    verb, progress_verb, report_key = "analyse", "Analysing", "analyze"
    library_call = staticmethod(analysis.analyze_targets)
    library_steps = staticmethod(analysis.analysis_steps)  # invoked: Esc cancels (long_work)
    cancel_message = "Analysis cancelled: the findings shown are those of before"
    first_tick_in_invoke = True  # it writes nothing: a short analysis shows its result with one redraw

    scope: option_properties.scope_property("analyse")
    threshold: option_properties.threshold_property("Gimbal Threshold")
    gimbal_order: option_properties.gimbal_order_property("Judge Quaternions As")
    all_takes: option_properties.all_takes_property("analyse")

    def draw_options(self, layout):
        layout.prop(self, "threshold", text="Threshold (°)")
        layout.prop(self, "gimbal_order")
        self.draw_frame_range(layout)
        layout.prop(self, "all_takes")

    def library_options(self, context):
        options = analysis.AnalysisOptions(frame_range=self.frames(context), threshold_deg=self.threshold,
                                           gimbal_order=self.gimbal_order)
        options.validate()
        return options

    def end(self, context, targets, report):
        """Keep the report for the sidebar: as the scene's findings (undone and redone with the scene),
        with the fingerprints of the curves analysed; and in LAST_REPORTS."""
        last_reports.LAST_REPORTS[self.report_key] = report
        keep_analysis(context.scene, targets, report, self.all_takes)
        for warning in report.warnings:
            self.report({"WARNING"}, warning)
        if not report.analyzed:
            self.report({"WARNING"}, report.summary())
            return {"CANCELLED"}
        self.report({"INFO"}, report.summary())
        return {"FINISHED"}


classes = (ROTATION_DOCTOR_OT_analyze,)
register, unregister = bpy.utils.register_classes_factory(classes)
