# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators behind the Diagnose panel: jump to a finding, convert the active target to an Euler order,
clear the findings, and show the details of a result.
"""

import math

import bpy

from ..settings import last_reports
from ..settings import option_properties
from ..settings.choices import KIND_NAMES
from ..settings.properties import clear_analysis, finding_frames_text
from ..settings.shown_results import stored_result
from ..settings.targets import active_target
from .convert import Conversion
from .scope import poll_active_target, poll_editable_mode


def _select_bone(rig, bone_name):
    """Select only ``bone_name`` among the rig's bones and make it active (PoseBone.select on 5.0+)."""
    for pose_bone in rig.pose.bones:
        selected = pose_bone.name == bone_name
        if hasattr(pose_bone, "select"):
            pose_bone.select = selected
        else:
            pose_bone.bone.select = selected
    rig.data.bones.active = rig.data.bones[bone_name]


def view_change(view_start, view_end, width, start, end):
    """How an editor's view must move so that frames ``start`` to ``end`` are in it (as View Frame does).

    Parameters
    ----------
    view_start, view_end : float
        The frames at the left and right edges of the region.
    width : float
        The region's width in pixels.
    start, end : float
        The finding's first and last frame (a frame covers half a frame either side).

    Returns
    -------
    None, ('PAN', pixels) or ('ZOOM', (x0, x1))
        None when the frames are in view already; PAN by that many pixels (positive: to later frames)
        keeping the zoom, when they fit; otherwise ZOOM to the pixels x0..x1 of the current view (which
        may lie outside the region), the frames with a margin.
    """
    span = view_end - view_start
    if span <= 0 or width <= 0:
        return None
    low, high = start - 0.5, end + 0.5
    margin = max(2.0, 0.05 * span)
    pixels_per_frame = width / span
    if low >= view_start + 0.01 * span and high <= view_end - 0.01 * span:
        return None
    if high - low + 2.0 * margin <= span:
        middle = (low + high) / 2.0
        return ("PAN", (middle - (view_start + view_end) / 2.0) * pixels_per_frame)
    return ("ZOOM", ((low - margin - view_start) * pixels_per_frame,
                     (high + margin - view_start) * pixels_per_frame))


#: The Graph Editor's channel name filter while it shows a finding: the rotation channels alone, whose
#: values (+-1 for a quaternion) location curves (tens of units) would squash to a flat line.
ROTATION_CHANNELS_FILTER = "Rotation"


def graph_frames(start, end):
    """The frames a Graph Editor shows for a finding of frames `start`..`end`: the finding's frames
    (half a frame either side) with a margin of half their length each side, at least 3 frames.

    >>> graph_frames(12, 13)
    (8.5, 16.5)
    """
    low, high = start - 0.5, end + 0.5
    margin = max(3.0, 0.5 * (high - low))
    return low - margin, high + margin


def frame_in_graph_editor(context, window, area, region, start, end):
    """Show a finding in a Graph Editor: the selected targets' rotation channels only (Only Show
    Selected, the name filter "Rotation"), as high as their curves (View All), over the finding's frames
    with a margin (:func:`graph_frames`). View changes are made at once (no smooth view), so that the
    second one starts from the first."""
    dopesheet = area.spaces.active.dopesheet
    dopesheet.show_only_selected = True
    dopesheet.filter_text = ROTATION_CHANNELS_FILTER
    view = context.preferences.view
    smooth, view.smooth_view = view.smooth_view, 0
    try:
        with context.temp_override(window=window, screen=window.screen, area=area, region=region):
            bpy.ops.graph.view_all()
            low, high = graph_frames(start, end)
            for _ in range(2):  # the second box zoom corrects what rounding to whole pixels left
                x0 = region.view2d.view_to_region(low, 0, clip=False)[0]
                x1 = region.view2d.view_to_region(high, 0, clip=False)[0]
                bpy.ops.view2d.zoom_border(xmin=round(x0), xmax=round(x1), ymin=0, ymax=region.height,
                                           wait_for_input=False)
    finally:
        view.smooth_view = smooth


def frame_in_editors(context, start, end):
    """Scroll every Timeline and Dope Sheet so that frames ``start``..``end`` are in view, and frame
    them in every Graph Editor with the rotation channels alone (:func:`frame_in_graph_editor`).

    Returns the ``ui_type`` of each editor that moved. Blender's view operators need a window that
    draws: in the background (tests, batch) nothing moves.
    """
    if bpy.app.background:
        return []
    moved = []
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type not in {"DOPESHEET_EDITOR", "GRAPH_EDITOR"}:
                continue
            region = next((r for r in area.regions if r.type == "WINDOW"), None)
            if region is None or region.width < 2:
                continue
            if area.ui_type == "FCURVES":
                frame_in_graph_editor(context, window, area, region, start, end)
                moved.append(area.ui_type)
                continue
            view2d = region.view2d
            change = view_change(view2d.region_to_view(0, 0)[0], view2d.region_to_view(region.width, 0)[0],
                                 region.width, start, end)
            if change is None:
                continue
            with context.temp_override(window=window, screen=window.screen, area=area, region=region):
                if change[0] == "PAN":
                    bpy.ops.view2d.pan(deltax=round(change[1]), deltay=0)
                else:
                    x0, x1 = change[1]
                    bpy.ops.view2d.zoom_border(xmin=round(x0), xmax=round(x1), ymin=0, ymax=region.height,
                                               wait_for_input=False)
            moved.append(area.ui_type)
    return moved


class ROTATION_DOCTOR_OT_jump_to_finding(bpy.types.Operator):
    """Select the finding's object or bone, go to its frame and bring its frames into view in the
    Timeline, the Dope Sheet and the Graph Editor"""

    bl_idname = "rotation_doctor.jump_to_finding"
    bl_label = "Jump to Finding"
    bl_options = {"REGISTER", "UNDO"}

    index: bpy.props.IntProperty(
        name="Finding", default=0, min=0,
        description="Which finding of the scene's last analysis (its row in the list, from 0)")

    @classmethod
    def description(cls, context, properties):
        findings = getattr(getattr(context.scene, "rotation_doctor", None), "findings", ())
        if not 0 <= properties.index < len(findings):
            return cls.__doc__
        finding = findings[properties.index]
        frames = finding_frames_text(finding)
        return (f"{KIND_NAMES[finding.kind]} on {finding.label}, {frames}: {finding.severity_text}.\n"
                f"Click to select it and go to frame {finding.peak_frame:g}")

    @classmethod
    def poll(cls, context):
        scene = context.scene
        if scene is None or not len(scene.rotation_doctor.findings):
            cls.poll_message_set("No findings: run Analyze first")
            return False
        return poll_editable_mode(cls, context)

    def draw(self, context):
        self.layout.prop(self, "index")

    def execute(self, context):
        scene = context.scene
        settings = scene.rotation_doctor
        if not self.index < len(settings.findings):
            self.report({"ERROR"}, f"There is no finding {self.index}: run Analyze again")
            return {"CANCELLED"}
        finding = settings.findings[self.index]
        obj = scene.objects.get(finding.object_name)
        problem = _cannot_select(context, obj, finding)
        if problem:
            self.report({"ERROR"}, problem)
            return {"CANCELLED"}

        settings.findings_index = self.index
        if finding.bone_name:
            if not (context.mode == "POSE" and context.active_object == obj):
                self._make_active(context, obj)
                bpy.ops.object.mode_set(mode="POSE")
            _select_bone(obj, finding.bone_name)
        else:
            self._make_active(context, obj)
        whole = math.floor(finding.peak_frame)
        scene.frame_set(int(whole), subframe=float(finding.peak_frame - whole))
        frame_in_editors(context, finding.frame_start, finding.frame_end)
        self.report({"INFO"}, f"{finding.label}: {KIND_NAMES[finding.kind].lower()} at frame "
                              f"{finding.peak_frame:g} ({finding.severity_text})")
        return {"FINISHED"}

    @staticmethod
    def _make_active(context, obj):
        """Object Mode, ``obj`` the only selected object and the active one."""
        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        for other in context.view_layer.objects:
            if other.select_get():
                other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj


def _cannot_select(context, obj, finding):
    if obj is None:
        return f"'{finding.object_name}' is no longer in the scene: run Analyze again"
    if context.view_layer.objects.get(obj.name) is None or not obj.visible_get():
        return f"'{obj.name}' is hidden or not in this view layer: show it first"
    if finding.bone_name:
        if obj.type != "ARMATURE" or obj.pose is None or obj.pose.bones.get(finding.bone_name) is None:
            return f"'{obj.name}' has no bone '{finding.bone_name}' any more: run Analyze again"
    return None


class ROTATION_DOCTOR_OT_convert_to_order(Conversion, bpy.types.Operator):
    """Convert the active object's or bone's rotation animation to this Euler order, keeping the motion.
    Only the active one, whatever else is selected"""

    bl_idname = "rotation_doctor.convert_to_order"
    bl_label = "Convert to Order"
    mode_property = "order"

    order: option_properties.euler_order_property("Order", "The Euler order to convert to")

    @classmethod
    def poll(cls, context):
        return super().poll(context) and poll_active_target(cls, context)

    def targets(self, context):
        target, _message = active_target(context)
        return [] if target is None else [target]

    def no_targets(self, context):
        return active_target(context)[1]

    def library_options(self, context):
        return self.conversion_options()


class ROTATION_DOCTOR_OT_clear_findings(bpy.types.Operator):
    """Forget the findings of the last analysis (the list and the timeline marks)"""

    bl_idname = "rotation_doctor.clear_findings"
    bl_label = "Clear Findings"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None or not context.scene.rotation_doctor.has_analysis:
            cls.poll_message_set("Nothing to clear: no analysis stored")
            return False
        return True

    def execute(self, context):
        count = len(context.scene.rotation_doctor.findings)
        clear_analysis(context.scene)
        last_reports.LAST_REPORTS.pop("analyze", None)
        self.report({"INFO"}, f"Cleared {count} finding{'s' * (count != 1)}")
        return {"FINISHED"}


class ROTATION_DOCTOR_OT_result_details(bpy.types.Operator):
    """The whole result of the last run: every target, what was skipped and why, the warnings"""

    bl_idname = "rotation_doctor.result_details"
    bl_label = "Result Details"
    bl_options = {"REGISTER", "INTERNAL"}

    result: bpy.props.StringProperty(
        name="Result", description="Which operation's result: convert, fix_quaternion_flips, euler_filter, "
                                   "rebake, or analyze for the last analysis",
        options={"SKIP_SAVE"})

    @classmethod
    def description(cls, context, properties):
        return _details_text(context.scene, properties.result) or cls.__doc__

    def execute(self, context):
        text = _details_text(context.scene, self.result)
        if not text:
            self.report({"WARNING"}, "No result to show")
            return {"CANCELLED"}
        for line in text.splitlines():
            self.report({"INFO"}, line)
        return {"FINISHED"}


def _details_text(scene, key):
    if key == "analyze":
        settings = getattr(scene, "rotation_doctor", None)
        return settings.analysis_summary if settings is not None and settings.has_analysis else ""
    result = stored_result(scene, key)
    return result.summary if result is not None else ""


classes = (
    ROTATION_DOCTOR_OT_result_details,
    ROTATION_DOCTOR_OT_jump_to_finding,
    ROTATION_DOCTOR_OT_convert_to_order,
    ROTATION_DOCTOR_OT_clear_findings,
)
register, unregister = bpy.utils.register_classes_factory(classes)
