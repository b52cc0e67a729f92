# SPDX-License-Identifier: GPL-3.0-or-later
"""What the Export panel keeps on the scene: its settings choice and tolerance, and the lines of the last
Export Check and Fix for Export (``scene.rotation_doctor_export``), undo-safe as every result the panels
show (``shown_results``). The lines: per take the worst angle, its frame and target, its cause and what
to do, and each take the export drops with the reason.
"""

import bpy

from ..operations.report import DEFAULT_TOLERANCE_DEG, degrees_up, plural
from . import option_properties
from .properties import RotationDoctorResult

SETTINGS_ITEMS = (
    ("scene", "Last Used", "The scene's last-used glTF export settings (kept by the exporter when Remember "
                           "Export Settings is on)"),
    ("default", "Default (Sampled)", "The glTF exporter's own defaults: every frame sampled"),
    ("unsampled", "Unsampled", "The exporter's defaults with Always Sample Animations off: the keys as stored, "
                               "converted by the exporter"),
)


class ROTATION_DOCTOR_PG_export(bpy.types.PropertyGroup):
    """The Export panel's settings and the results of its last check and fix, on the scene."""

    settings: bpy.props.EnumProperty(name="Exporter Settings", items=SETTINGS_ITEMS, default="default",
                                     description="The glTF exporter settings to check and fix the export with")
    tolerance: option_properties.tolerance_property(
        "the runtime may play away from Blender (and the fix move Blender's motion) at any time", DEFAULT_TOLERANCE_DEG)
    check: bpy.props.PointerProperty(type=RotationDoctorResult, name="Export Check Result",
                                     description="What the last Export Check found")
    fix: bpy.props.PointerProperty(type=RotationDoctorResult, name="Fix for Export Result",
                                   description="What the last Fix for Export did")


def check_lines(report) -> list:
    """Per take, (text, icon): its worst, frame, target and cause, then what to do; or why it is not exported."""
    lines = []
    for take in report.takes:
        if not take.exported:
            lines.append((f"{take.name}: not exported", "ERROR"))
            lines.append((take.reason, "BLANK1"))
            continue
        worst = take.worst
        if worst is None:
            continue
        name = worst.bone_name or worst.label
        where = f" at {worst.worst_frame:g} on {name}" if worst.worst_frame is not None else ""
        within = worst.worst_deviation_deg <= report.tolerance_deg
        lines.append((f"{take.name}: {degrees_up(worst.worst_deviation_deg)}°{where}",
                      "CHECKMARK" if within else "ERROR"))
        if not within:  # the advice ends with what to do, after its last colon: short enough for the sidebar
            lines.append((f"{worst.cause}: {worst.advice.rsplit(': ', 1)[-1]}", "BLANK1"))
        lines += [(str(note), "INFO") for note in take.notes]
    return lines or [("No exported take with rotation keys", "INFO")]


def fix_lines(report) -> list:
    """What the fix did (how far Blender's motion moved, where the export cannot follow), then the check after."""
    if not report.done:
        return [(report.summary(), "INFO")]
    worst = report.worst
    lines = [(f"Fixed {plural(len(report.done), 'target')}: moved {degrees_up(worst.worst_deviation_deg)}°"
              + (f" at {worst.worst_frame:g}" if worst.worst_frame is not None else ""), "CHECKMARK")]
    lines += [(str(warning), "INFO") for warning in report.warnings]
    lines += [(f"Skipped {r.label}: {r.reason}", "INFO") for r in report.skipped]
    return lines + (check_lines(report.after) if report.after is not None else [])


def store(scene, key, report, lines) -> None:
    """Keep `lines` of `report` as the panel's result `key` ('check' or 'fix'), replacing the last."""
    kept = getattr(scene, "rotation_doctor_export", None)
    if kept is None:
        return
    result = getattr(kept, key)
    result.lines.clear()
    for text, icon in lines:
        line = result.lines.add()
        line.text, line.icon = text, icon
    result.summary = report.summary()
    result.changed = len(report.done)
    result.skipped = len(report.skipped)
    result.has_result = True


def register():
    bpy.utils.register_class(ROTATION_DOCTOR_PG_export)
    bpy.types.Scene.rotation_doctor_export = bpy.props.PointerProperty(type=ROTATION_DOCTOR_PG_export)


def unregister():
    del bpy.types.Scene.rotation_doctor_export
    bpy.utils.unregister_class(ROTATION_DOCTOR_PG_export)
