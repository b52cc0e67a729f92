# SPDX-License-Identifier: GPL-3.0-or-later
"""What every panel of the Rotation tab shares: the editors it appears in, and small drawing helpers.

A panel is written once, as a mixin with ``panel_name`` (and ``parent_name`` for a sub-panel), and
:func:`panels_for_every_space` makes one Blender Panel class of it per editor:
``VIEW3D_PT_rotation_doctor_<name>``, ``GRAPH_PT_rotation_doctor_<name>``,
``DOPESHEET_PT_rotation_doctor_<name>``.
"""

import bpy

CATEGORY = "Rotation"

#: (space type, class-name prefix) of each editor whose sidebar has the Rotation tab.
SPACES = (
    ("VIEW_3D", "VIEW3D"),
    ("GRAPH_EDITOR", "GRAPH"),
    ("DOPESHEET_EDITOR", "DOPESHEET"),
)


def panel_idname(prefix, name):
    return f"{prefix}_PT_rotation_doctor_{name}"


def panels_for_every_space(*mixins):
    """One Panel class per editor for each mixin, editor by editor, parents before their children.

    Returns
    -------
    dict
        ``{class name: class}``, in registration order.
    """
    made = {}
    for space_type, prefix in SPACES:
        for mixin in mixins:
            idname = panel_idname(prefix, mixin.panel_name)
            attributes = {
                "bl_idname": idname,
                "bl_space_type": space_type,
                "bl_region_type": "UI",
                "bl_category": CATEGORY,
                "__module__": mixin.__module__,
                "__doc__": mixin.__doc__,
            }
            parent = getattr(mixin, "parent_name", None)
            if parent:
                attributes["bl_parent_id"] = panel_idname(prefix, parent)
            made[idname] = type(idname, (mixin, bpy.types.Panel), attributes)
    return made


def operator_property_names(idname):
    """The property names of a registered operator ("module.name"), or () when it is not registered."""
    module, _, name = idname.partition(".")
    try:
        return tuple(getattr(getattr(bpy.ops, module), name).get_rna_type().properties.keys())
    except (AttributeError, KeyError):
        return ()


def operator_button(layout, idname, text, icon="NONE", **properties):
    """``layout.operator`` with its properties set, leaving out those the operator does not have.

    Returns what ``layout.operator`` returns.
    """
    button = layout.operator(idname, text=text, icon=icon)
    known = operator_property_names(idname)
    for name, value in properties.items():
        if name in known:
            try:
                setattr(button, name, value)
            except (TypeError, ValueError):  # an enum item the operator does not have: keep its default
                pass
    return button


def report_lines(layout, lines):
    """Draw ``[(text, icon), ...]`` as labels in a box, or nothing for no lines."""
    if not lines:
        return
    box = layout.box()
    column = box.column(align=True)
    for text, icon in lines:
        column.label(text=text, icon=icon)


def plural(count, singular, plural_form=None):
    return f"{count} {singular if count == 1 else (plural_form or singular + 's')}"


def fidelity_lines(report, verb, path="the original"):
    """The last run of convert or re-bake in a few short lines: what, how many, the worst and where.

    Parameters
    ----------
    report : conversion.ConversionReport or rebake.RebakeReport, or None
    verb : str
        "Converted" or "Re-baked".

    Returns
    -------
    list of (text, icon)
    """
    if report is None:
        return []
    done = [r for r in report.results if r.status in {"CONVERTED", "REBAKED"}]
    skipped = [r for r in report.results if r.status == "SKIPPED"]
    lines = []
    if not done:
        lines.append((f"Nothing {verb.lower()}", "INFO"))
    else:
        lines.append((f"{verb} {plural(len(done), 'target')}", "CHECKMARK"))
        worst = max(done, key=lambda r: r.worst_deviation_deg)
        # Keys Only may move the in-betweens: say so where it shows.
        moved = (getattr(report.options, "method", "") == "KEYS" and worst.worst_deviation_deg > 0.01
                 and getattr(worst, "worst_between_keys", False))
        lines.append((f"Worst {worst.worst_deviation_deg:.3g}° from {path}", "ERROR" if moved else "NONE"))
        if worst.worst_frame is not None and worst.worst_deviation_deg > 0:
            where = f"at frame {worst.worst_frame:g}"
            if getattr(worst, "worst_between_keys", False):
                where += ", between keys"
            lines.append((f"{where} on {worst.label}", "BLANK1"))
        if moved:
            lines.append(("Use Adaptive or Bake for an exact result", "BLANK1"))
    if skipped:
        lines.append((f"Skipped {len(skipped)}: {skipped[0].reason}", "INFO"))
    for warning in report.warnings[:2]:
        lines.append((warning, "ERROR"))
    return lines


def fix_lines(report):
    """The last run of a fix (``fixes.FixReport``) in a few short lines: what was fixed, the pose kept.

    Returns
    -------
    list of (text, icon)
    """
    if report is None:
        return []
    fixed, unchanged, skipped = report.fixed, report.unchanged, report.skipped
    lines = []
    if not fixed:
        if unchanged:
            lines.append((f"Nothing to fix on {plural(len(unchanged), 'target')}", "CHECKMARK"))
        else:
            lines.append(("Nothing fixed", "INFO"))
    else:
        targets = plural(len(fixed), "target")
        if report.operation == "QUATERNION_FLIPS":
            flips = sum(r.problems_fixed for r in fixed)
            lines.append((f"Removed {plural(flips, 'sign flip')} on {targets}", "CHECKMARK"))
        else:
            wraps = sum(r.wraps_fixed for r in fixed)
            branch_flips = sum(r.branch_flips_fixed for r in fixed)
            lines.append((f"Filtered {targets}", "CHECKMARK"))
            lines.append((f"{plural(wraps, 'wrap')}, {plural(branch_flips, 'branch flip')}", "BLANK1"))
        worst = max(r.worst_pose_change_deg for r in fixed)
        lines.append((f"Pose at keys moved at most {worst:.2g}°", "BLANK1"))
    if skipped:
        lines.append((f"Skipped {len(skipped)}: {skipped[0].reason}", "INFO"))
    for warning in report.warnings[:2]:
        lines.append((warning, "ERROR"))
    return lines


def mode_note(layout, context):
    """Say, in the panel, why its buttons are greyed out in a mode they cannot work in. True if so."""
    mode = getattr(context, "mode", None)
    if mode not in {"OBJECT", "POSE"}:
        layout.label(text="Switch to Object Mode or Pose Mode", icon="INFO")
        return True
    return False
