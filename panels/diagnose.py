# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Diagnose" panel: run the analysis, count and list its findings (click one to go there), and the
Euler order ranking of the active object or bone with a button that converts it to the best order.

The findings live on the scene (``scene.rotation_doctor.findings``, filled by
``properties.store_analysis``); :func:`finding_counts` and :func:`ranking_rows` are the numbers the
panel shows, computed without drawing.
"""

from typing import NamedTuple

import bpy

from ..settings import freshness, properties
from ..settings.choices import KIND_ICONS, SORT_ITEMS
from ..settings.option_properties import draw_frame_range, frame_range_values
from ..settings.targets import active_target
from . import timeline
from .common import (RESULT_DETAILS, ClosedPanel, draws_settings, split_layout, mode_note, operator_button, panels_for_every_space,
                     plural, scope_and_button, settings_for, take_row)

ANALYZE = "rotation_doctor.analyze"
JUMP = "rotation_doctor.jump_to_finding"
CONVERT_TO_ORDER = "rotation_doctor.convert_to_order"
CLEAR = "rotation_doctor.clear_findings"
FIX_FLIPS = "rotation_doctor.fix_quaternion_flips"
#: A row of the findings list: the name's share of the row, then the frames' share of the rest (the
#: severity has the remainder); the real-window check (tools/gui_screenshots.py) measures them.
LIST_NAME_FACTOR, LIST_FRAMES_FACTOR = 0.3, 0.72
EULER_FILTER = "rotation_doctor.euler_filter"


def finding_counts(findings):
    """``{kind: count}`` for GIMBAL, FLIP and DISCONTINUITY, and the number of targets with findings."""
    counts = dict.fromkeys(KIND_ICONS, 0)
    targets = set()
    for finding in findings:
        counts[finding.kind] += 1
        targets.add((finding.object_name, finding.bone_name))
    return counts, len(targets)


def count_text(kind, count):
    """The text of a kind's filter toggle: the count alone; its icon says the kind, and its tooltip
    the kind's name and what it means (so that "30" fits where "30 Gimbal" did not)."""
    return f"{count:,}"


def short_severity(finding):
    """A few characters for the list: the margin of a gimbal region, the size of a jump."""
    if finding.kind == "FLIP":
        return ""  # the icon says it all; a flip has no size
    return f"{finding.severity:.0f}°" if finding.severity >= 10 else f"{finding.severity:.1f}°"


class RankingRow(NamedTuple):
    order: str
    margin_text: str
    frames_in_lock: int
    is_current: bool
    near_lock: bool


def ranking_rows(stored, current_mode, threshold):
    """The rows of the order table of one analysed target, best first."""
    return [RankingRow(score.order, f"{score.worst_margin_deg:.1f}°", score.frames_in_lock,
                       score.order == current_mode,
                       score.worst_margin_deg <= threshold)
            for score in stored.orders]


def severity_rank(finding):
    """Smaller is worse: a sign flip, then Euler jumps by size, then gimbal-lock regions by margin."""
    if finding.kind == "FLIP":
        return (0, 0.0)
    if finding.kind == "DISCONTINUITY":
        return (1, -finding.severity)
    return (2, finding.severity)


def sort_keys(sort_by):
    """The key function for each way of sorting the list (by name is Blender's own sort, A-Z)."""
    if sort_by == "FRAME":
        return lambda f: (f.frame_start, f.label.lower(), f.frame_end)
    if sort_by == "SEVERITY":
        return lambda f: (severity_rank(f), f.label.lower(), f.frame_start)
    if sort_by == "NAME":
        return lambda f: ((f.bone_name or f.object_name).lower(), f.label.lower(), f.frame_start)
    return lambda f: (f.label.lower(), f.frame_start, f.frame_end)


class ROTATION_DOCTOR_UL_findings(bpy.types.UIList):
    """The findings of the last analysis; click one to select its object or bone, go to its frame and bring
    it into view. Sort by target, frame or severity, or A-Z by name, in the list's filter options"""

    sort_by: bpy.props.EnumProperty(
        name="Sort By", items=SORT_ITEMS, default="TARGET",
        description="The order of the list (Sort by Name, A-Z, wins when it is on)")

    def draw_item(self, context, layout, data, item, icon, _active_data, _active_propname, index=0):
        # At the default sidebar width (291 px), with the list's scroll bar, the frames ("12081–12095",
        # "12081.5→12082") and the severity ("340°") must fit whole: they are the information. A long
        # name is cut instead; its tooltip has it.
        split = layout.split(factor=LIST_NAME_FACTOR, align=True)
        name = split.row(align=True)
        name.alignment = "LEFT"
        button = name.operator(JUMP, text=item.bone_name or item.object_name,
                               icon=KIND_ICONS[item.kind], emboss=False)
        button.index = index
        right = split.split(factor=LIST_FRAMES_FACTOR, align=True)
        right.label(text=properties.finding_frames_text(item, short=True))
        right.label(text=short_severity(item))

    def draw_filter(self, context, layout):
        row = layout.row(align=True)
        row.prop(self, "filter_name", text="")
        row.prop(self, "use_filter_invert", text="", icon="ARROW_LEFTRIGHT")
        row = layout.row(align=True)
        row.prop(self, "sort_by", expand=True)
        row.prop(self, "use_filter_sort_alpha", text="", icon="SORTALPHA")
        row.prop(self, "use_filter_sort_reverse", text="", icon="SORT_DESC" if self.use_filter_sort_reverse
                 else "SORT_ASC")

    def filter_items(self, context, data, propname):
        """Flags: the kinds the count toggles show, the name filter. Order: a real one (Blender reverses it
        itself when Reverse is on)."""
        items = getattr(data, propname)
        kinds = data.findings_filter
        if self.filter_name:
            flags = bpy.types.UI_UL_list.filter_items_by_name(
                self.filter_name, self.bitflag_filter_item, items, "label")
        else:
            flags = [self.bitflag_filter_item] * len(items)
        flags = [flag if item.kind in kinds else 0 for flag, item in zip(flags, items)]
        key = sort_keys("NAME" if self.use_filter_sort_alpha else self.sort_by)
        order = bpy.types.UI_UL_list.sort_items_helper(
            [(index, item) for index, item in enumerate(items)], lambda pair: key(pair[1]))
        return flags, order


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
        take_row(split_layout(layout.column()), context, settings, "analysis_all_takes")
        scope_and_button(layout, settings, "analysis_scope", ANALYZE, "Analyze", "VIEWZOOM", scale_y=1.3,
                         **settings_for(settings, "analysis_", ("scope", "threshold", "gimbal_order", "all_takes")),
                         **frame_range_values(settings.analysis_frames))

        if not settings.has_analysis:
            layout.label(text="Not analysed yet", icon="INFO")
            return
        changed = freshness.changed_targets(scene)
        if changed:
            # The findings describe curves that are no longer there: show none of them.
            layout.label(text="Animation changed since the analysis", icon="ERROR")
            layout.label(text=f"{plural(len(changed), 'target')} changed: analyse again", icon="BLANK1")
            return
        counts, _ = finding_counts(settings.findings)
        analysed = sum(not t.skipped_reason for t in settings.analyzed_targets)
        skipped = len(settings.analyzed_targets) - analysed
        line = f"{plural(analysed, 'target')} analysed"
        if skipped:
            line += f", {skipped} skipped"
        row = layout.row(align=True)
        row.label(text=line, icon="CHECKMARK" if not any(counts.values()) else "ERROR")
        row.operator(RESULT_DETAILS, text="", icon="INFO", emboss=False).result = "analyze"
        if settings.analysis_counted_after:
            layout.label(text=f"Counted again after {settings.analysis_counted_after}", icon="FILE_REFRESH")
        if not settings.findings:
            layout.label(text="No lock, flips or jumps", icon="BLANK1")
        else:
            # The kind toggles are the list's filter and show the counts.
            row = layout.row(align=True)
            for kind, icon in KIND_ICONS.items():
                row.prop_enum(settings, "findings_filter", kind, text=count_text(kind, counts[kind]), icon=icon)
            fix_buttons(layout, context, settings, counts)
            layout.template_list("ROTATION_DOCTOR_UL_findings", "", settings, "findings",
                                 settings, "findings_index", rows=min(8, max(3, len(settings.findings))))
        for text in filter(None, settings.analysis_other_takes.split("\n")):
            layout.label(text=text, icon="ACTION")
        row = layout.row(align=True)
        row.prop(settings, "show_timeline_bands")
        row.operator(CLEAR, text="", icon="X")
        if settings.findings and settings.show_timeline_bands:
            why = timeline.why_none_drawn(context)
            if why:
                for number, text in enumerate(why):
                    layout.label(text=text, icon="INFO" if number == 0 else "BLANK1")


def fix_buttons(layout, context, settings, counts):
    """The fixes of what was found, right under the counts ("Fix 12 Flips", "Filter 3 Jumps"), on the
    targets and takes that were analysed (the analysis's scope and All Takes)."""
    wanted = [(FIX_FLIPS, "flip", "ARROW_LEFTRIGHT", counts["FLIP"]),
              (EULER_FILTER, "jump", "IPO_CONSTANT", counts["DISCONTINUITY"])]
    wanted = [(idname, noun, icon, count) for idname, noun, icon, count in wanted if count]
    if not wanted or mode_note(layout, context):
        return
    row = layout.row(align=True)
    for idname, noun, icon, count in wanted:
        verb = "Fix" if idname == FIX_FLIPS else "Filter"
        text = f"{verb} {plural(count, noun.title())}"
        operator_button(row, idname, text, icon, scope=settings.analysis_scope,
                        all_takes=settings.analysis_all_takes)


class DiagnoseOptionsPanel(ClosedPanel):
    """How the analysis judges gimbal lock, and over which frames"""

    panel_name = "diagnose_options"
    parent_name = "diagnose"
    bl_label = "Options"

    @draws_settings()
    def draw(layout, context, settings):
        layout.prop(settings, "analysis_threshold", text="Threshold (°)")
        layout.prop(settings, "analysis_gimbal_order", text="Quaternions in")
        draw_frame_range(layout, settings.analysis_frames)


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
        if stored is None and not target.is_bone and _analysed_bones_of(settings, target.owner.name):
            # The rig's bones were analysed, its own rotation not: the animator wants a bone.
            layout.label(text="Select a bone in Pose Mode", icon="INFO")
            layout.label(text="to rank its Euler orders", icon="BLANK1")
            return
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
            # A conversion keeps the motion, so the ranking still holds; the findings do not.
            layout.label(text=f"Analysed as {stored.rotation_mode}, now {mode}", icon="INFO")
        if mode == stored.best_order:
            layout.label(text=f"Already in its best order, {mode}", icon="CHECKMARK")
            return
        if mode_note(layout, context):
            return
        row = layout.row()
        row.scale_y = 1.2
        operator_button(row, CONVERT_TO_ORDER, f"Convert to {stored.best_order}", "CON_ROTLIKE",
                        order=stored.best_order, **settings_for(settings, "convert_", ("method", "tolerance", "step")))


def _analysed_bones_of(settings, object_name):
    return any(t.object_name == object_name and t.bone_name for t in settings.analyzed_targets)


_PANELS = panels_for_every_space(DiagnosePanel, DiagnoseOptionsPanel, DiagnoseOrderPanel)
globals().update(_PANELS)
classes = (ROTATION_DOCTOR_UL_findings, *_PANELS.values())

register, unregister = bpy.utils.register_classes_factory(classes)
