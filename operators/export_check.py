# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator that checks what a glTF runtime will play of each take; changes nothing.

The same library call as ``python -m rotation_doctor export-check``: Blender's own glTF exporter runs to
a temporary folder, and each take's worst angle against what Blender plays is reported (the status bar
has the summary; ``settings.last_reports.LAST_REPORTS["export_check"]`` the whole report).
``rotation_doctor.export_fix`` ("Fix for Export", ``export-check --fix``) fixes the takes beyond the
tolerance for that export and checks again (undoable; ``LAST_REPORTS["export_fix"]``).
"""

import bpy

from ..animio.errors import AnimIOError
from ..operations import export_check, export_fix, export_safe
from ..settings import export_results, last_reports
from ..settings import option_properties
from .scope import finish, poll_editable_mode, refuse

SETTINGS_ITEMS = export_results.SETTINGS_ITEMS


class ForExport:
    """A mixin (before ``ScopedOperation``) of Simplify, Clean Up and Convert: with ``for_export`` on, in a
    file that keeps glTF export settings, the takes the edit changed are made ready for that export
    (``operations.export_safe``: Fix for Export's keys for an unsampled export; for a sampled one, the
    frames where it will play beyond the tolerance, said as warnings), in the same undo step."""

    for_export: bpy.props.BoolProperty(
        name="For glTF Export", default=True,
        description="Where the file keeps glTF export settings (Remember Export Settings): for an unsampled "
                    "export, give the changed takes keys the export plays as Blender does (Fix for Export's); "
                    "for a sampled one, keep the keys and say the frames where the export will play beyond "
                    "the tolerance")

    def export_wanted(self, context) -> bool:
        return self.for_export and export_safe.for_export_by_default(context.scene)

    def prepare(self, context):
        if self.export_wanted(context):
            try:
                export_safe.export_settings(context.scene)
            except ValueError as error:  # (before anything is written)
                return refuse(self, error)
        return super().prepare(context)

    def end(self, context, targets, report):
        changed = self.changed(report)
        if not (changed and self.export_wanted(context)):
            return super().end(context, targets, report)
        owners = [bpy.data.objects[name] for name in dict.fromkeys(r.object_name for r in changed)]
        try:
            readiness = export_safe.ready_for_export(owners, self.tolerance)
        except AnimIOError as error:
            self.report({"WARNING"}, f"For glTF export: {error}")
            return super().end(context, targets, report)
        for warning in readiness.warnings:
            self.report({"WARNING"}, warning)
        self.report({"INFO"}, readiness.summary())
        return finish(self, context, self.report_key, report, changed, export_said=True)


class _ExportOperation:
    """What Check Export and Fix for Export share: poll, and an execute that runs the library call, keeps its
    report (for scripts and for the Export panel, on the scene) and says it; a subclass names its
    ``report_key``, its panel ``result_key``, ``run(objects)``, ``lines_of(report)`` and ``tell(report)``."""

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    def execute(self, context):
        try:
            report = self.run(list(context.scene.objects))
        except (ValueError, AnimIOError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        last_reports.LAST_REPORTS[self.report_key] = report
        export_results.store(context.scene, self.result_key, report, self.lines_of(report))
        return self.tell(report)


class ROTATION_DOCTOR_OT_export_check(_ExportOperation, bpy.types.Operator):
    """Check what a glTF viewer or engine will play of each take against what Blender plays (runs Blender's
    glTF exporter to a temporary folder). Changes no animation"""

    bl_idname = "rotation_doctor.export_check"
    bl_label = "Export Check (glTF)"
    bl_options = {"REGISTER"}  # it changes nothing: no undo step
    report_key, result_key = "export_check", "check"
    lines_of = staticmethod(export_results.check_lines)

    settings: bpy.props.EnumProperty(name="Exporter Settings", items=SETTINGS_ITEMS, default="default",
                                     description="The glTF exporter settings to check the export with")
    tolerance: option_properties.tolerance_property("the runtime may play away from Blender at any time",
                                         export_check.DEFAULT_TOLERANCE_DEG)

    def run(self, objects):
        return export_check.check_export(objects, export_check.ExportCheckOptions(self.settings, self.tolerance))

    def tell(self, report):
        for take in report.takes:
            for note in take.notes:
                self.report({"INFO"}, note)
        self.report({"WARNING"} if report.beyond_tolerance else {"INFO"}, report.summary())
        return {"FINISHED"}


class ROTATION_DOCTOR_OT_export_fix(_ExportOperation, bpy.types.Operator):
    """Change the takes an Export Check finds beyond the tolerance (sign-continuous LINEAR quaternion keys
    planned with the glTF runtime's slerp) so the export plays what Blender plays, then check again"""

    bl_idname = "rotation_doctor.export_fix"
    bl_label = "Fix for Export (glTF)"
    bl_options = {"REGISTER", "UNDO"}
    report_key, result_key = "export_fix", "fix"
    lines_of = staticmethod(export_results.fix_lines)

    settings: bpy.props.EnumProperty(name="Exporter Settings", items=SETTINGS_ITEMS, default="default",
                                     description="The glTF exporter settings to fix the takes for")
    tolerance: option_properties.tolerance_property("the runtime may play away from Blender, and Blender away from the "
                                         "original, at any time", export_check.DEFAULT_TOLERANCE_DEG)

    def run(self, objects):
        return export_fix.fix_for_export(objects, export_fix.ExportFixOptions(self.settings, self.tolerance))

    def tell(self, report):
        for warning in report.warnings:
            self.report({"WARNING"}, warning)
        self.report({"INFO"}, report.summary_with_check)
        return {"FINISHED"} if report.done else {"CANCELLED"}


classes = (ROTATION_DOCTOR_OT_export_check, ROTATION_DOCTOR_OT_export_fix)
register, unregister = bpy.utils.register_classes_factory(classes)
