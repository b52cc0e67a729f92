# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that finds gimbal lock, quaternion sign flips and Euler discontinuities; changes nothing."""

import bpy

from ..operations import analysis
from .scope import LAST_REPORTS, SCOPE_ITEMS, Progress, describe_scope, poll_editable_mode, targets_in_scope

ORDER_ITEMS = (
    ("XYZ", "XYZ", "Judge quaternion and axis-angle rotations as XYZ Euler (Y locks)"),
    ("XZY", "XZY", "Judge quaternion and axis-angle rotations as XZY Euler (Z locks)"),
    ("YXZ", "YXZ", "Judge quaternion and axis-angle rotations as YXZ Euler (X locks)"),
    ("YZX", "YZX", "Judge quaternion and axis-angle rotations as YZX Euler (Z locks)"),
    ("ZXY", "ZXY", "Judge quaternion and axis-angle rotations as ZXY Euler (X locks)"),
    ("ZYX", "ZYX", "Judge quaternion and axis-angle rotations as ZYX Euler (Y locks)"),
)



RANGE_ITEMS = (
    ("KEYED", "Keyed Range", "From the first to the last key of each rotation"),
    ("SCENE", "Scene Range", "The scene's frame range (the preview range when it is on)"),
    ("CUSTOM", "Custom", "From Start to End below"),
)


def frame_range_of(operator, context):
    """The (start, end) an operator's range properties ask for; None for 'KEYED' and 'ALL'."""
    if operator.range_mode == "SCENE":
        scene = context.scene
        if scene.use_preview_range:
            return (float(scene.frame_preview_start), float(scene.frame_preview_end))
        return (float(scene.frame_start), float(scene.frame_end))
    if operator.range_mode == "CUSTOM":
        return (float(operator.frame_start), float(operator.frame_end))
    return None


def draw_range(operator, layout):
    layout.prop(operator, "range_mode")
    if operator.range_mode == "CUSTOM":
        column = layout.column(align=True)
        column.prop(operator, "frame_start", text="Start")
        column.prop(operator, "frame_end", text="End")


def _store_for_the_panel(scene, report, fingerprints):
    """Keep the report for the sidebar: as the scene's findings where the add-on's scene settings are
    registered (``properties.store_analysis``), undone and redone with the scene; and in LAST_REPORTS."""
    LAST_REPORTS["analyze"] = report
    if hasattr(scene, "rotation_doctor"):
        from ..settings.properties import store_analysis
        store_analysis(scene, report, fingerprints)


class ROTATION_DOCTOR_OT_analyze(bpy.types.Operator):
    """Find gimbal lock, quaternion sign flips and Euler jumps in rotation animation, and rank the
    Euler orders. Changes no animation"""

    bl_idname = "rotation_doctor.analyze"
    bl_label = "Analyze Rotations"
    # It changes no animation, but it replaces the scene's findings: an undo step of its own, so that
    # undoing a later Fix brings back these findings, not those of the analysis before.
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Scope", items=SCOPE_ITEMS, default="SELECTED",
        description="Which objects and bones to analyse")
    threshold: bpy.props.FloatProperty(
        name="Gimbal Threshold", default=analysis.DEFAULT_THRESHOLD_DEG, min=0.0, max=90.0, soft_max=30.0,
        precision=1,
        description="A frame counts as gimbal lock when the middle Euler angle is within this many "
                    "degrees of +-90 (two rotation axes almost line up)")
    gimbal_order: bpy.props.EnumProperty(
        name="Judge Quaternions As", items=ORDER_ITEMS, default=analysis.DEFAULT_GIMBAL_ORDER,
        description="The Euler order in which quaternion and axis-angle rotations are checked for "
                    "gimbal lock (Euler rotations always use their own order)")
    range_mode: bpy.props.EnumProperty(
        name="Frames", items=RANGE_ITEMS, default="KEYED",
        description="Which frames to analyse; every frame is checked, not only keys")
    frame_start: bpy.props.IntProperty(name="Start", default=1, description="First frame to analyse")
    frame_end: bpy.props.IntProperty(name="End", default=250, description="Last frame to analyse")

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    @classmethod
    def description(cls, context, properties):
        return "\n".join(filter(None, (cls.__doc__, describe_scope(context, properties.scope))))

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "threshold", text="Threshold (°)")
        layout.prop(self, "gimbal_order")
        draw_range(self, layout)
        layout.prop(self, "scope", expand=True)

    def execute(self, context):
        targets = targets_in_scope(context, self.scope)
        if not targets:
            where = "selected bones" if context.mode == "POSE" else "selected objects"
            self.report({"ERROR"}, f"No {where} to analyse: select some, or set Scope to All")
            return {"CANCELLED"}
        try:
            options = analysis.AnalysisOptions(frame_range=frame_range_of(self, context),
                                               threshold_deg=self.threshold, gimbal_order=self.gimbal_order)
            with Progress(context, "Analysing", len(targets)) as progress:
                report = analysis.analyze_targets(targets, options, progress=progress)
        except ValueError as error:  # bad options, refused before anything is read
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        report.scene_name = context.scene.name
        from ..settings.freshness import curves_fingerprint
        fingerprints = {(t.owner.name, t.bone_name or ""): curves_fingerprint(t) for t in targets}
        _store_for_the_panel(context.scene, report, fingerprints)
        for warning in report.warnings:
            self.report({"WARNING"}, warning)
        if not report.analyzed:
            self.report({"WARNING"}, report.summary())
            return {"CANCELLED"}
        self.report({"INFO"}, report.summary())
        return {"FINISHED"}


classes = (ROTATION_DOCTOR_OT_analyze,)
register, unregister = bpy.utils.register_classes_factory(classes)
