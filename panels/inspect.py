# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Inspect" panel (in the 3D Viewport, the Graph Editor and the Dope Sheet): the active object's or pose bone's rotation at the current frame, shown in
every rotation mode at once, with how close each Euler order is to gimbal lock.

The numbers come from :func:`summarize_rotation` (numpy and rotmath, no bpy), so what the panel shows
can be checked without drawing it.
"""

from typing import NamedTuple

import bpy
import numpy as np

from .. import rotmath
from ..settings.choices import copied_rotation_label
from ..settings.targets import active_target
from .common import ClosedPanel, operator_button, panels_for_every_space, scene_settings

#: Below this gimbal margin (degrees) an Euler order is flagged: two of its axes almost line up.
GIMBAL_ALERT_DEGREES = 10.0

#: The Euler table's mark of the target's own order, and of the others (a filled and a hollow circle).
CURRENT_MARK, OTHER_MARK = "\u25cf", "\u25cb"


class EulerRow(NamedTuple):
    order: str
    degrees: tuple  # (x, y, z) angles in degrees, in Euler.x/.y/.z slots whatever the order
    margin: float  # degrees from gimbal lock (the middle axis of the order at +-90)
    is_current: bool  # the target's own mode: the stored values, extra turns included


class RotationSummary(NamedTuple):
    mode: str
    values: tuple  # as stored: (w, x, y, z), (x, y, z) radians or (angle, x, y, z)
    quaternion: tuple  # unit (w, x, y, z)
    eulers: tuple  # one EulerRow for each of rotmath.EULER_ORDERS
    axis_angle: tuple  # (angle in degrees, x, y, z)
    axes: tuple  # local X, Y and Z axes (the matrix columns), each (x, y, z) in the parent's frame


def summarize_rotation(values, mode):
    """The same rotation in every mode.

    Parameters
    ----------
    values : array_like, shape (3,) or (4,)
        The rotation as stored for ``mode``: Euler (x, y, z) radians, quaternion (w, x, y, z) or
        axis-angle (angle, x, y, z).
    mode : str
        One of ``rotmath.ROTATION_MODES``.

    Returns
    -------
    RotationSummary
    """
    stored = np.asarray(values, dtype=np.float64)
    quaternion = np.asarray(rotmath.to_quaternion(stored, mode), dtype=np.float64)
    matrix = np.asarray(rotmath.to_matrix(stored, mode), dtype=np.float64)
    eulers = []
    for order in rotmath.EULER_ORDERS:
        # Keep the stored angles for the target's own order: a fresh conversion would drop extra turns.
        euler = stored if order == mode else np.asarray(rotmath.from_quaternion(quaternion, order))
        margin = float(rotmath.gimbal_margin(euler, order))
        eulers.append(EulerRow(order, tuple(np.degrees(euler).tolist()), margin, order == mode))
    axis_angle = stored if mode == "AXIS_ANGLE" else np.asarray(rotmath.from_quaternion(quaternion, "AXIS_ANGLE"))
    return RotationSummary(
        mode=mode,
        values=tuple(stored.tolist()),
        quaternion=tuple(quaternion.tolist()),
        eulers=tuple(eulers),
        axis_angle=(float(np.degrees(axis_angle[0])), *axis_angle[1:].tolist()),
        axes=tuple(tuple(column) for column in matrix.T.tolist()),
    )


def _mode_name(rna, mode):
    """Blender's own name for a rotation mode, e.g. "Quaternion (WXYZ)" or "XYZ Euler"."""
    try:
        return rna.bl_rna.properties["rotation_mode"].enum_items[mode].name
    except (KeyError, AttributeError):
        return mode


def _inspect(context, layout):
    """``(animio.RotationTarget, summary)``, or ``(None, None)`` after saying in ``layout`` why there is none."""
    target, message = active_target(context)
    if target is None:
        layout.label(text=message, icon="INFO")
        return None, None
    try:
        return target, summarize_rotation(target.current_value(), target.rotation_mode)
    except Exception as ex:  # A draw() error would only reach the console: say it where it is seen.
        layout.label(text="Cannot compute this rotation:", icon="ERROR")
        layout.label(text=str(ex) or type(ex).__name__)
        return None, None


def _numbers(layout, names, values, digits, unit=""):
    """One row of labelled numbers, e.g. "W 0.7071  X 0.0000 ..."."""
    row = layout.row(align=True)
    for name, value in zip(names, values):
        row.label(text=f"{name} {value:.{digits}f}{unit}")


def _table_row(layout, alert=False):
    """Two layouts for a row of the Euler table: the order and its three angles, and the margin.

    Columns sized so that the default sidebar width (291 px at UI scale 1) shows "● XYZ", "-175.0" and
    "Margin" in full: the order gets 20%, the angles 21% each and the margin 17%. (The angles' degree
    sign is in the header, and the current order's mark is a character, not an icon: "-175.0°", or an
    icon beside "XYZ", would not fit.)
    """
    row = layout.split(factor=0.83, align=True)
    row.alert = alert
    cells = row.split(factor=0.241, align=True)
    cells.alert = alert
    margin = row.row(align=True)
    margin.alert = alert
    return cells, margin


class InspectPanel(ClosedPanel):  # last in the tab and closed: the clean-up starts at Diagnose
    """The rotation of the active object or bone at the current frame, in every rotation mode"""

    panel_name = "inspect"
    bl_label = "Inspect"
    bl_description = (
        "The rotation of the active object (or of the active bone in Pose Mode) at the current frame, "
        "in every rotation mode"
    )

    def draw(self, context):
        layout = self.layout
        target, summary = _inspect(context, layout)
        if summary is None:
            return
        is_bone = target.is_bone
        row = layout.row()
        row.label(text=target.bone_name or target.owner.name, icon="BONE_DATA" if is_bone else "OBJECT_DATA")
        scene = getattr(context, "scene", None)
        if scene is not None:
            row.label(text=f"Frame {scene.frame_current}")
        layout.label(text=f"Mode: {_mode_name(target.rna, summary.mode)}")
        if summary.mode == "QUATERNION":
            _numbers(layout, "WXYZ", summary.values, 4)
        elif summary.mode == "AXIS_ANGLE":
            layout.label(text=f"Angle {np.degrees(summary.values[0]):.2f}\u00b0")
            _numbers(layout, "XYZ", summary.values[1:], 3)
        else:
            _numbers(layout, "XYZ", np.degrees(summary.values), 2, "\u00b0")
        # One row of what the rotation is relative to, for a bone and an object alike: the panel keeps
        # its height when the active target changes between them (a click on a finding selects a bone),
        # so Blender does not slide the sub-panels to a new place (for a redraw or two its sub-panel
        # headers would be drawn over the last rows here).
        if is_bone:
            layout.label(text="Relative to the bone's rest pose")
        elif getattr(context, "mode", None) == "EDIT_ARMATURE":
            layout.label(text="Bone rotations show in Pose Mode", icon="INFO")
        else:
            layout.label(text="Relative to its parent" if target.owner.parent is not None else "Relative to the world")
        _draw_clipboard(layout, context)


def _draw_clipboard(layout, context):
    """Copy As / Paste From (operators/clipboard.py): the tool's convention, then the two buttons."""
    settings = scene_settings(context)
    if settings is None:
        return
    column = layout.column(align=True)
    column.prop(settings, "clipboard_convention", text="")
    row = column.row(align=True)
    convention = settings.clipboard_convention
    operator_button(row, "rotation_doctor.copy_rotation_as", "Copy As", "COPYDOWN", convention=convention)
    operator_button(row, "rotation_doctor.paste_rotation_from", "Paste From", "PASTEDOWN", convention=convention)
    target, _ = active_target(context)
    if target is not None:  # which rotation is copied: a bone's differs by tool
        column.label(text=copied_rotation_label(convention, target.is_bone))


class _InspectSubPanel:
    """A sub-panel of Inspect: shown while there is an active object or bone to inspect."""

    parent_name = "inspect"

    @classmethod
    def poll(cls, context):
        return active_target(context)[0] is not None


def _draws_summary(draw_summary):
    """Make ``draw_summary(layout, summary)`` a sub-panel's ``draw``, given the active target's
    :class:`RotationSummary`; without one, the panel says why."""
    def draw(self, context):
        _target, summary = _inspect(context, self.layout)
        if summary is not None:
            draw_summary(self.layout, summary)
    return draw


class InspectEulerPanel(_InspectSubPanel):
    panel_name = "inspect_euler"
    bl_label = "Euler Orders"
    bl_description = (
        "This rotation in each of the six Euler orders, in degrees. Margin: how far the order's middle "
        "axis is from +-90 degrees, where two axes line up (gimbal lock) and curves flip or jitter. "
        f"Orders under {GIMBAL_ALERT_DEGREES:g} degrees are shown in red"
    )

    def draw(self, context):
        layout = self.layout
        _target, summary = _inspect(context, layout)
        if summary is None:
            return
        column = layout.column(align=True)
        header_cells, header_margin = _table_row(column)
        for text in ("Order", "X\u00b0", "Y\u00b0", "Z\u00b0"):
            header_cells.label(text=text)
        header_margin.label(text="Margin")
        near_lock = False
        for euler in summary.eulers:
            alert = euler.margin < GIMBAL_ALERT_DEGREES
            near_lock |= alert
            cells, margin = _table_row(column, alert)
            cells.label(text=f"{CURRENT_MARK if euler.is_current else OTHER_MARK} {euler.order}")
            for angle in euler.degrees:
                cells.label(text=f"{angle:.1f}")
            margin.label(text=f"{euler.margin:.1f}\u00b0")  # the red row and the note below flag it
        if near_lock:
            layout.label(text=f"Red: within {GIMBAL_ALERT_DEGREES:g}\u00b0 of gimbal lock", icon="ERROR")


class InspectQuaternionPanel(_InspectSubPanel):
    panel_name = "inspect_quaternion"
    bl_label = "Quaternion"
    bl_description = (
        "This rotation as a unit quaternion (W, X, Y, Z). Q and -Q are the same pose, but keys of "
        "opposite sign make the bone swing the long way between them"
    )
    bl_options = {"DEFAULT_CLOSED"}

    @_draws_summary
    def draw(layout, summary):
        _numbers(layout, "WXYZ", summary.quaternion, 4)


class InspectAxisAnglePanel(_InspectSubPanel):
    panel_name = "inspect_axis_angle"
    bl_label = "Axis-Angle"
    bl_description = "This rotation as one turn by an angle (degrees) about an axis"
    bl_options = {"DEFAULT_CLOSED"}

    @_draws_summary
    def draw(layout, summary):
        layout.label(text=f"Angle {summary.axis_angle[0]:.2f}\u00b0")
        _numbers(layout, "XYZ", summary.axis_angle[1:], 3)


class InspectMatrixPanel(_InspectSubPanel):
    panel_name = "inspect_matrix"
    bl_label = "Local Axes"
    bl_description = (
        "Where the rotated local X, Y and Z axes point (the columns of the rotation matrix), in the "
        "parent's frame; for a bone, in its rest-pose frame (Y runs along the bone)"
    )
    bl_options = {"DEFAULT_CLOSED"}

    @_draws_summary
    def draw(layout, summary):
        column = layout.column(align=True)
        for name, axis in zip("XYZ", summary.axes):
            row = column.row(align=True)
            row.label(text=f"{name} axis")
            for value in axis:
                row.label(text=f"{value:.3f}")


_PANELS = panels_for_every_space(
    InspectPanel, InspectEulerPanel, InspectQuaternionPanel, InspectAxisAnglePanel, InspectMatrixPanel)
globals().update(_PANELS)  # VIEW3D_PT_rotation_doctor_inspect, GRAPH_PT_..., DOPESHEET_PT_...
classes = tuple(_PANELS.values())

register, unregister = bpy.utils.register_classes_factory(classes)
