# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Diagnose" panel: run the analysis, count and list its findings (click one to go there), and the
Euler order ranking of the active object or bone with a button that converts it to the best order.

The findings live on the scene (``scene.rotation_doctor.findings``, filled by
``properties.store_analysis``); :func:`finding_counts` and :func:`ranking_rows` are the numbers the
panel shows, computed without drawing.
"""

from typing import NamedTuple

import bpy

from .. import properties
from ..operators.findings import active_target
from .common import mode_note, operator_button, panels_for_every_space, plural

ANALYZE = "rotation_doctor.analyze"
JUMP = "rotation_doctor.jump_to_finding"
CONVERT_TO_ORDER = "rotation_doctor.convert_to_order"
CLEAR = "rotation_doctor.clear_findings"


def finding_counts(findings):
    """``{kind: count}`` for GIMBAL, FLIP and DISCONTINUITY, and the number of targets with findings."""
    counts = dict.fromkeys(properties.KIND_ICONS, 0)
    targets = set()
    for finding in findings:
        counts[finding.kind] += 1
        targets.add((finding.object_name, finding.bone_name))
    return counts, len(targets)


_COUNT_WORDS = {"GIMBAL": ("Gimbal", "Gimbal"), "FLIP": ("Flip", "Flips"), "DISCONTINUITY": ("Jump", "Jumps")}


def count_text(kind, count):
    """The text of a kind's filter toggle: "1 Gimbal", "4 Flips", "0 Jumps"."""
    singular, many = _COUNT_WORDS[kind]
    return f"{count} {singular if count == 1 else many}"


def frames_text(finding):
    """ "12–18" for a region, "12" for a one-frame region, "12→13" for a flip or a jump."""
    if finding.kind == "GIMBAL":
        if finding.frame_start == finding.frame_end:
            return f"{finding.frame_start:g}"
        return f"{finding.frame_start:g}–{finding.frame_end:g}"
    return f"{finding.frame_start:g}→{finding.frame_end:g}"


def short_severity(finding):
    """A few characters for the list: the margin of a gimbal region, the size of a jump."""
    if finding.kind == "FLIP":
        return ""  # the icon says it all; a flip has no size
    return f"{finding.severity:.0f}°" if finding.severity >= 10 else f"{finding.severity:.1f}°"


class RankingRow(NamedTuple):
    order: str
    margin_text: str
    frames_in_lock: int
    is_best: bool
    is_current: bool
    near_lock: bool


def ranking_rows(stored, current_mode, threshold):
    """The rows of the order table of one analysed target, best first."""
    return [RankingRow(score.order, f"{score.worst_margin_deg:.1f}°", score.frames_in_lock,
                       score.order == stored.best_order, score.order == current_mode,
                       score.worst_margin_deg <= threshold)
            for score in stored.orders]


class ROTATION_DOCTOR_UL_findings(bpy.types.UIList):
    """The findings of the last analysis; click one to select its object or bone and go to its frame."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        split = layout.split(factor=0.56, align=True)
        button = split.operator(JUMP, text=item.bone_name or item.object_name,
                                icon=properties.KIND_ICONS[item.kind], emboss=False)
        button.index = index
        right = split.row(align=True)
        right.alignment = "RIGHT"
        right.label(text=frames_text(item))
        right.label(text=short_severity(item))

    def filter_items(self, context, data, propname):
        items = getattr(data, propname)
        kinds = data.findings_filter
        if self.filter_name:
            flags = bpy.types.UI_UL_list.filter_items_by_name(
                self.filter_name, self.bitflag_filter_item, items, "label")
        else:
            flags = [self.bitflag_filter_item] * len(items)
        return [flag if item.kind in kinds else 0 for flag, item in zip(flags, items)], []


class DiagnosePanel:
    """Find gimbal lock, quaternion sign flips and Euler jumps, and go to them"""

    panel_name = "diagnose"
    bl_label = "Diagnose"
    bl_description = ("Find where rotations are in trouble: gimbal lock, quaternion sign flips and Euler "
                      "jumps. Changes no animation")

    def draw(self, context):
        layout = self.layout
        scene = getattr(context, "scene", None)
        settings = getattr(scene, "rotation_doctor", None)
        if settings is None:
            layout.label(text="No scene", icon="INFO")
            return
        row = layout.row(align=True)
        row.scale_y = 1.3
        operator_button(row, ANALYZE, "Analyze", "VIEWZOOM", scope=settings.analysis_scope,
                        threshold=settings.analysis_threshold, gimbal_order=settings.analysis_gimbal_order,
                        use_frame_range=settings.analysis_use_frame_range,
                        range_mode="CUSTOM" if settings.analysis_use_frame_range else "KEYED",
                        frame_start=settings.analysis_frame_start, frame_end=settings.analysis_frame_end)
        layout.row().prop(settings, "analysis_scope", expand=True)

        if not settings.has_analysis:
            layout.label(text="Not analysed yet", icon="INFO")
            return
        counts, with_findings = finding_counts(settings.findings)
        analysed = sum(not t.skipped_reason for t in settings.analyzed_targets)
        skipped = len(settings.analyzed_targets) - analysed
        line = f"{plural(analysed, 'target')} analysed"
        if skipped:
            line += f", {skipped} skipped"
        layout.label(text=line, icon="CHECKMARK" if not any(counts.values()) else "ERROR")
        if not settings.findings:
            layout.label(text=f"No gimbal lock within {settings.analysis_threshold:g}°, no flips, no jumps")
        else:
            # The kind toggles are the list's filter and show the counts.
            row = layout.row(align=True)
            for kind, icon in properties.KIND_ICONS.items():
                row.prop_enum(settings, "findings_filter", kind, text=count_text(kind, counts[kind]), icon=icon)
            layout.template_list("ROTATION_DOCTOR_UL_findings", "", settings, "findings",
                                 settings, "findings_index", rows=6)
        row = layout.row(align=True)
        row.prop(settings, "show_timeline_bands")
        row.operator(CLEAR, text="", icon="X")


class DiagnoseOptionsPanel:
    """How the analysis judges gimbal lock, and over which frames"""

    panel_name = "diagnose_options"
    parent_name = "diagnose"
    bl_label = "Options"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        settings = getattr(getattr(context, "scene", None), "rotation_doctor", None)
        if settings is None:
            return
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(settings, "analysis_threshold", text="Threshold (°)")
        layout.prop(settings, "analysis_gimbal_order", text="Quaternions in")
        layout.prop(settings, "analysis_use_frame_range")
        if settings.analysis_use_frame_range:
            column = layout.column(align=True)
            column.prop(settings, "analysis_frame_start")
            column.prop(settings, "analysis_frame_end", text="End")


class DiagnoseOrderPanel:
    """How close the active object or bone comes to gimbal lock in each Euler order"""

    panel_name = "diagnose_order"
    parent_name = "diagnose"
    bl_label = "Rotation Order"

    def draw(self, context):
        layout = self.layout
        scene = getattr(context, "scene", None)
        settings = getattr(scene, "rotation_doctor", None)
        if settings is None:
            return
        target, message = active_target(context)
        if target is None:
            layout.label(text=message, icon="INFO")
            return
        stored = properties.analyzed_target(scene, target.owner.name, target.bone_name)
        layout.label(text=target.bone_name or target.owner.name,
                     icon="BONE_DATA" if target.is_bone else "OBJECT_DATA")
        if stored is None:
            layout.label(text="Not in the last analysis", icon="INFO")
            return
        if stored.skipped_reason:
            layout.label(text=f"Skipped: {stored.skipped_reason}", icon="INFO")
            return
        layout.label(text=f"Best order: {stored.best_order}", icon="CHECKMARK")
        mode = target.rotation_mode
        column = layout.column(align=True)
        header = column.row(align=True)
        for text in ("Order", "Worst Margin", "In Lock"):
            header.label(text=text)
        for row_data in ranking_rows(stored, mode, settings.analysis_threshold):
            row = column.row(align=True)
            row.alert = row_data.near_lock
            row.label(text=row_data.order, icon="RADIOBUT_ON" if row_data.is_current else "RADIOBUT_OFF")
            row.label(text=row_data.margin_text)
            row.label(text=plural(row_data.frames_in_lock, "frame"))
        if mode != stored.rotation_mode:
            layout.label(text=f"Now {mode}: analysed as {stored.rotation_mode}, analyse again", icon="INFO")
        if mode == stored.best_order:
            layout.label(text=f"Already in its best order, {mode}", icon="CHECKMARK")
            return
        if mode_note(layout, context):
            return
        row = layout.row()
        row.scale_y = 1.2
        operator_button(row, CONVERT_TO_ORDER, f"Convert to {stored.best_order}", "CON_ROTLIKE",
                        order=stored.best_order, method=settings.convert_method,
                        tolerance=settings.convert_tolerance, step=settings.convert_step)


_PANELS = panels_for_every_space(DiagnosePanel, DiagnoseOptionsPanel, DiagnoseOrderPanel)
globals().update(_PANELS)
classes = (ROTATION_DOCTOR_UL_findings, *_PANELS.values())

register, unregister = bpy.utils.register_classes_factory(classes)
