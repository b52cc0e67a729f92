# SPDX-License-Identifier: GPL-3.0-or-later
"""What every panel of the Rotation tab shares: the editors it appears in, and small drawing helpers.

A panel is written once, as a mixin with ``panel_name`` (and ``parent_name`` for a sub-panel), and
:func:`panels_for_every_space` makes one Blender Panel class of it per editor:
``VIEW3D_PT_rotation_doctor_<name>``, ``GRAPH_PT_rotation_doctor_<name>``,
``DOPESHEET_PT_rotation_doctor_<name>``.
"""

import bpy

from ..settings.shown_results import fidelity_lines, fix_lines, stored_result  # noqa: F401  (re-exported)
from ..operations.report import plural  # noqa: F401  (the panels' own)
from ..settings.targets import mode_problem, take_caption

CATEGORY = "Rotation"
RESULT_DETAILS = "rotation_doctor.result_details"

#: (space type, class-name prefix) of each editor whose sidebar has the Rotation tab.
SPACES = (
    ("VIEW_3D", "VIEW3D"),
    ("GRAPH_EDITOR", "GRAPH"),
    ("DOPESHEET_EDITOR", "DOPESHEET"),
)


#: The tab's panels top to bottom, for an animator's clean-up: find the trouble, fix it, then convert,
#: re-bake or clean up, and the rotation at one frame last (``bl_order``, lower first). A panel not
#: listed goes after Clean Up and before Inspect.
PANEL_ORDER = {"diagnose": 0, "fix": 10, "convert": 20, "rebake": 30, "cleanup": 40, "inspect": 100}
UNLISTED_PANEL_ORDER = 50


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
            else:
                attributes["bl_order"] = PANEL_ORDER.get(mixin.panel_name, UNLISTED_PANEL_ORDER)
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
    """``layout.operator`` with its properties set.

    Raises TypeError for a property the operator does not have (or an operator that is not registered),
    and whatever Blender raises for a value the property refuses: a button that quietly ran with its
    defaults would do something else than the panel shows. Returns what ``layout.operator`` returns.
    """
    unknown = sorted(set(properties) - set(operator_property_names(idname)))
    if unknown:
        raise TypeError(f"{idname} has no propert{'ies' if len(unknown) > 1 else 'y'} {', '.join(unknown)}")
    button = layout.operator(idname, text=text, icon=icon)
    for name, value in properties.items():
        setattr(button, name, value)
    return button


def scene_settings(context, name="rotation_doctor"):
    """The scene's settings group of the add-on (``scene.rotation_doctor``), or None without one."""
    return getattr(getattr(context, "scene", None), name, None)


def split_layout(layout):
    """The layout with labels beside their fields, as Blender's own sidebar panels draw options."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout


class ClosedPanel:
    """A panel of the tab that starts closed: the animator opens the operations they use."""

    bl_options = {"DEFAULT_CLOSED"}


def draws_settings(name="rotation_doctor"):
    """Make ``draw_settings(layout, context, settings)`` a panel's ``draw``: with the scene's settings
    group `name`, labels beside fields; nothing when the scene has none (the add-on half registered)."""
    def decorate(draw_settings):
        def draw(self, context):
            settings = scene_settings(context, name)
            if settings is not None:
                draw_settings(split_layout(self.layout), context, settings)
        draw.__doc__ = draw_settings.__doc__
        return draw
    return decorate


def settings_for(settings, prefix, names):
    """``{name: settings.<prefix><name>}``: the scene settings behind an operator's properties."""
    return {name: getattr(settings, prefix + name) for name in names}


def report_lines(layout, lines, details=None):
    """Draw ``[(text, icon), ...]`` as labels in a box, or nothing for no lines.

    ``details``: the key of a kept result (``shown_results``); an (i) button beside the first line
    then shows the long form as its tooltip, and in the status bar when clicked.
    """
    if not lines:
        return
    box = layout.box()
    column = box.column(align=True)
    for number, (text, icon) in enumerate(lines):
        if number == 0 and details:
            row = column.row(align=True)
            row.label(text=text, icon=icon)
            button = row.operator(RESULT_DETAILS, text="", icon="INFO", emboss=False)
            button.result = details
        else:
            column.label(text=text, icon=icon)


def stored_lines(scene, key):
    """The lines of the result kept on the scene for operation ``key``, [] when there is none."""
    result = stored_result(scene, key)
    return [] if result is None else stored_lines_of(result)


def stored_lines_of(result):
    """The lines of a kept result (a ``properties.RotationDoctorResult``), [] when it has none."""
    return [(line.text, line.icon) for line in result.lines] if result.has_result else []


def scope_and_button(layout, settings, scope_name, idname, text, icon, scale_y=1.2, **properties):
    """The operator's button with its scope beside it (a drop-down: All or Selected).

    Returns what ``layout.operator`` returns.
    """
    row = layout.row(align=True)
    row.scale_y = scale_y
    split = row.split(factor=0.68, align=True)
    button = operator_button(split, idname, text, icon, **properties)
    split.prop(settings, scope_name, text="")
    return button


def take_row(layout, context, settings, all_takes_name):
    """Which take the panel's buttons work on ("Action: Walk, 1 of 3 takes"), and the All Takes toggle
    (`settings.<all_takes_name>`) beside it: the same meaning as --all-actions on the command line."""
    layout.label(text=take_caption(context) or "No active object", icon="ACTION")
    layout.prop(settings, all_takes_name)


def mode_note(layout, context):
    """Say, in the panel, why its buttons are greyed out in a mode they cannot work in. True if so."""
    problem = mode_problem(context)
    if problem:
        layout.label(text=problem, icon="INFO")
        return True
    return False
