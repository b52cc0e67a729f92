# SPDX-License-Identifier: GPL-3.0-or-later
"""For glTF export: what Simplify, Clean Up and Convert do after their edit when the file will be exported.

Their keys (Bezier, in any mode) are what Blender plays, not what a glTF runtime plays of an export:

- an unsampled export converts the keys themselves (non-XYZ Euler as XYZ, each quaternion key made
  w >= 0 on its own, Bezier as a cubic spline): the takes of the edited objects that the export would play
  beyond the tolerance (the edited ones, and any other take of those objects) get Fix for Export's keys (``export_fix``: sign-continuous LINEAR quaternion keys
  planned with the runtime's slerp as the model), measured, and the export is checked again;
- a sampled export (the exporter's default) writes Blender's pose at every whole frame, so the keys stay
  as the edit made them, and the check names, per take and target, the frames where the runtime's
  slerp between those samples will play beyond the tolerance from Blender, its worst and its cause.

On by default where the file keeps glTF export settings (the exporter's Remember Export Settings), with
those settings; asked for in a file without them, the exporter's defaults (sampled).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from ..animio import gltf_export
from . import export_check, export_fix, pipeline
from .report import DEFAULT_TOLERANCE_DEG, Code, Message, degrees_up, plural


@dataclass
class ExportReadiness:
    """What the export plays after an edit: the check of the edited takes (after the fix, where one ran),
    the fix (unsampled exports), and a sentence per target that the export still plays beyond the
    tolerance, with its frames."""

    sampled: bool
    check: export_check.ExportCheckReport
    fix: Optional[export_fix.ExportFixReport] = None
    warnings: list = field(default_factory=list)

    @property
    def changed(self) -> bool:
        return bool(self.fix is not None and self.fix.done)

    def summary(self) -> str:
        kind = "sampled" if self.sampled else "unsampled"
        beyond = self.check.beyond_tolerance
        fixed = (f"{plural(len(self.fix.done), 'target')} given LINEAR quaternion keys the export plays as "
                 f"Blender does (moved at most {degrees_up(self.fix.worst.worst_deviation_deg)} degrees); "
                 if self.changed else "")
        worst = self.check.worst
        played = f"worst {degrees_up(worst.worst_deviation_deg)} degrees" if worst is not None else "nothing exported"
        return (f"For glTF export ({kind}): {fixed}the export plays {played}"
                + (f", {plural(len(beyond), 'target')} beyond {self.check.tolerance_deg:g} degrees" if beyond else
                   f", every target within {self.check.tolerance_deg:g} degrees"))


def for_export_by_default(scene=None) -> bool:
    """Whether the file will be exported, as far as it says: it keeps glTF export settings."""
    return gltf_export.scene_settings(scene) is not None


def export_settings(scene=None) -> dict:
    """The settings the export will run with: the scene's remembered ones, else the exporter's defaults.

    Raises ValueError, naming what to do, where the remembered ones are no exporter properties (asked
    before an edit, so that nothing is written)."""
    return gltf_export.settings_from(gltf_export.scene_settings(scene) or {})


@pipeline.edit_function  # (unsampled: Fix for Export's pipeline runs on the takes beyond the tolerance)
def ready_for_export(objects, tolerance_deg: float = DEFAULT_TOLERANCE_DEG, settings=None) -> ExportReadiness:
    """After an edit of `objects`' takes: fix them for an unsampled export, or check a sampled one.

    `settings`: the exporter's (``gltf_export.settings_from`` choices); None: :func:`export_settings`.
    Raises ValueError (bad settings) and AnimIOError (the exporter failed) before anything is written."""
    settings = export_settings() if settings is None else gltf_export.settings_from(settings)
    if export_check.settings_sampled(settings):
        check = export_check.check_export(objects, export_check.ExportCheckOptions(settings, tolerance_deg))
        readiness = ExportReadiness(True, check)
    else:
        fix = export_fix.fix_for_export(objects, export_fix.ExportFixOptions(settings, tolerance_deg))
        readiness = ExportReadiness(False, fix.after or fix.before, fix, list(fix.warnings))
    readiness.warnings.extend(_beyond_warnings(readiness.check))
    return readiness


def _beyond_warnings(check) -> list:
    """Per target the export plays beyond the tolerance: how far, where, why and what to do."""
    warnings = []
    for result in check.beyond_tolerance:
        stretches = ", ".join(f"{a:g}-{b:g}" if b > a else f"{a:g}" for a, b in result.beyond[:5])
        more = f" and {len(result.beyond) - 5} more" if len(result.beyond) > 5 else ""
        warnings.append(Message(Code.OTHER, f"{result.label}: '{result.take}' will play up to "
                                f"{degrees_up(result.worst_deviation_deg)} degrees from Blender in the export at "
                                f"frames {stretches}{more} (worst at {result.worst_frame:g}, {result.cause}): "
                                f"{result.advice}", result.label))
    return warnings


__all__ = ["ExportReadiness", "export_settings", "for_export_by_default", "ready_for_export"]
