# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Export" panel: what a glTF viewer or engine will play of each take (Check Export), with the
exporter settings to check with (the scene's last-used ones, where the exporter keeps them, the
defaults, or unsampled), each take's result (worst angle, frame, cause, what to do) and Fix for Export.
The settings and the results live on the scene (``settings.export_results``).
"""

import bpy

from ..animio import gltf_export
from .common import ClosedPanel, draws_settings, mode_note, operator_button, panels_for_every_space, report_lines, \
    stored_lines_of

CHECK = "rotation_doctor.export_check"
FIX = "rotation_doctor.export_fix"


class ExportPanel(ClosedPanel):
    """Check what a glTF viewer or engine will play of each take against Blender, and fix it for the export"""

    panel_name = "export"
    bl_label = "Export"

    @draws_settings("rotation_doctor_export")
    def draw(layout, context, settings):
        layout.prop(settings, "settings", text="Settings")
        if settings.settings == gltf_export.SCENE_SETTINGS and gltf_export.scene_settings(context.scene) is None:
            layout.label(text="No last-used glTF settings kept here", icon="INFO")
        layout.prop(settings, "tolerance", text="Tolerance (°)")
        mode_note(layout, context)
        chosen = {"settings": settings.settings, "tolerance": settings.tolerance}
        row = layout.row()
        row.scale_y = 1.2
        operator_button(row, CHECK, "Check Export", "VIEWZOOM", **chosen)
        report_lines(layout, stored_lines_of(settings.check))
        operator_button(layout, FIX, "Fix for Export", "MODIFIER", **chosen)
        report_lines(layout, stored_lines_of(settings.fix))


_PANELS = panels_for_every_space(ExportPanel)
globals().update(_PANELS)
classes = tuple(_PANELS.values())
register, unregister = bpy.utils.register_classes_factory(classes)
