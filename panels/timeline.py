# SPDX-License-Identifier: GPL-3.0-or-later
"""The findings on the Timeline and the Dope Sheet: a red band over each gimbal-lock region (a darker
line at its worst frame), a violet tick at each quaternion sign flip and a yellow tick at each Euler jump.

Which rectangles go where is :func:`timeline_rectangles`, plain arithmetic on frames and pixels that
tests check without a GPU; :func:`_draw` only hands them to the ``gpu`` module. The draw handler lives
from :func:`register` to :func:`unregister`, so the marks go when the add-on is disabled.
"""

import math
from typing import NamedTuple

import bpy

#: RGBA of each kind of mark. Bands are see-through so the keys under them stay readable.
COLORS = {
    "GIMBAL": (0.93, 0.22, 0.18, 0.22),
    "GIMBAL_PEAK": (0.93, 0.22, 0.18, 0.8),
    "FLIP": (0.72, 0.42, 1.0, 0.9),
    "DISCONTINUITY": (1.0, 0.78, 0.12, 0.9),
}
TICK_WIDTH = 2.0  # pixels, at UI scale 1
MIN_BAND_WIDTH = 6.0  # pixels, at UI scale 1: a 4-frame band in a 3,000-frame view would be under one
SCRUB_HEIGHT = 1.8 * 20  # Blender's time scrubbing strip at the top of the region, pixels at UI scale 1


class Rect(NamedTuple):
    kind: str  # a key of COLORS
    x0: float
    y0: float
    x1: float
    y1: float


def timeline_rectangles(findings, kinds, frame_to_x, width, height, top=SCRUB_HEIGHT, scale=1.0):
    """The rectangles that mark the findings in a region, in region pixels (origin bottom left).

    Parameters
    ----------
    findings : iterable
        Objects with ``kind`` ('GIMBAL', 'FLIP', 'DISCONTINUITY'), ``frame_start``, ``frame_end`` and
        ``peak_frame``.
    kinds : set of str
        The kinds to draw.
    frame_to_x : callable(frame) -> float
        The region's x of a frame (``region.view2d.view_to_region(frame, 0, clip=False)[0]``).
    width, height : float
        The region's size.
    top : float
        Pixels at the top left free (Blender's scrubbing strip with the frame numbers).
    scale : float
        The UI scale (line widths).

    Returns
    -------
    list of Rect
        Bands first, then ticks, so ticks draw on top; nothing outside ``0..width``; a tick once per
        kind and pixel column.
    """
    y1 = max(0.0, height - top)
    if y1 <= 0 or width <= 0:
        return []
    half_tick = TICK_WIDTH * scale / 2.0
    bands, ticks, seen = [], [], set()

    def clipped(kind, x0, x1):
        if x1 < 0 or x0 > width:
            return None
        return Rect(kind, max(0.0, x0), 0.0, min(float(width), x1), y1)

    for finding in findings:
        if finding.kind not in kinds:
            continue
        if finding.kind == "GIMBAL":
            # A region covers its frames: half a frame either side of the first and the last.
            x0, x1 = frame_to_x(finding.frame_start - 0.5), frame_to_x(finding.frame_end + 0.5)
            grow = max(0.0, MIN_BAND_WIDTH * scale - (x1 - x0)) / 2.0  # about its middle, to stay visible
            rect = clipped("GIMBAL", x0 - grow, x1 + grow)
            if rect is not None:
                bands.append(rect)
            marks = (("GIMBAL_PEAK", finding.peak_frame),)
        else:
            marks = ((finding.kind, finding.frame_end),)
        for kind, frame in marks:
            x = frame_to_x(frame)
            column = (kind, int(math.floor(x)))
            if column in seen:
                continue
            seen.add(column)
            rect = clipped(kind, x - half_tick, x + half_tick)
            if rect is not None:
                ticks.append(rect)
    return bands + ticks


def current_findings(scene):
    """The scene's findings whose target's curves are still those analysed (``freshness``)."""
    from ..settings import freshness

    changed = freshness.changed_targets(scene)
    return [f for f in scene.rotation_doctor.findings if (f.object_name, f.bone_name) not in changed]


def findings_in_view(context, space):
    """The scene's current findings the editor shows keys for.

    With the editor's "Only Show Selected" on (the Timeline's default), only those of selected objects,
    and in Pose Mode of selected bones; all of them otherwise. Findings of curves changed since the
    analysis are never drawn: they would mark problems that are gone, or hide new ones.
    """
    findings = current_findings(context.scene)
    dopesheet = getattr(space, "dopesheet", None)
    if dopesheet is None or not dopesheet.show_only_selected:
        return list(findings)
    objects = context.scene.objects
    shown = []
    for finding in findings:
        obj = objects.get(finding.object_name)
        if obj is None or not obj.select_get():
            continue
        if finding.bone_name and obj.mode == "POSE" and not _bone_selected(obj, finding.bone_name):
            continue
        shown.append(finding)
    return shown


def why_none_drawn(context):
    """Lines for the panel when the Timeline or Dope Sheet draws none of the findings it could, or None.

    That happens with the editor's "Only Show Selected" on (the Timeline's default) and none of the
    targets with findings selected, e.g. after analysing in Object Mode with nothing selected.
    """
    settings = context.scene.rotation_doctor
    kinds = set(settings.findings_filter)
    if not any(f.kind in kinds for f in current_findings(context.scene)):
        return None
    screen = getattr(context, "screen", None)
    editors = [area for area in (screen.areas if screen is not None else ()) if area.type == "DOPESHEET_EDITOR"]
    if not editors:
        return None
    for area in editors:
        space = area.spaces.active
        if any(f.kind in kinds for f in findings_in_view(context, space)):
            return None
    name = "Timeline" if editors[0].ui_type == "TIMELINE" else "Dope Sheet"
    what = "bones" if any(f.bone_name for f in settings.findings) else "objects"
    return [f"{name}: Only Show Selected", f"Select {what} to see their marks"]


def _bone_selected(rig, bone_name):
    pose_bone = rig.pose.bones.get(bone_name) if rig.pose is not None else None
    if pose_bone is None:
        return False
    return pose_bone.select if hasattr(pose_bone, "select") else pose_bone.bone.select


_shader = None


def region_rectangles(context):
    """The rectangles of the findings for the editor region being drawn (``context.region``), in its
    pixels: none when the marks are switched off, or for another region than the main one."""
    settings = getattr(context.scene, "rotation_doctor", None)
    if settings is None or not settings.show_timeline_bands or not len(settings.findings):
        return []
    region, space = context.region, context.space_data
    if region is None or region.type != "WINDOW":
        return []
    view2d = region.view2d
    scale = context.preferences.system.ui_scale
    return timeline_rectangles(findings_in_view(context, space), set(settings.findings_filter),
                               lambda frame: view2d.view_to_region(frame, 0.0, clip=False)[0],
                               region.width, region.height, top=SCRUB_HEIGHT * scale, scale=scale)


def _draw():
    """The draw handler of the Dope Sheet's (and Timeline's) main region, in region pixels."""
    draw_rectangles(region_rectangles(bpy.context))


def draw_rectangles(rects, to_drawn=None):
    """Fill each Rect in its kind's colour (see-through), a batch per kind.

    ``to_drawn(x, y) -> (x, y)`` maps region pixels to the coordinates the current matrices expect
    (the Graph Editor draws behind its curves in view coordinates); None: region pixels.
    """
    if not rects:
        return
    import gpu
    from gpu_extras.batch import batch_for_shader

    global _shader
    if _shader is None:
        _shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    by_kind = {}
    for rect in rects:
        by_kind.setdefault(rect.kind, []).append(rect)
    gpu.state.blend_set("ALPHA")
    for kind, group in by_kind.items():
        vertices, indices = [], []
        for rect in group:
            n = len(vertices)
            corners = [(rect.x0, rect.y0), (rect.x1, rect.y0), (rect.x1, rect.y1), (rect.x0, rect.y1)]
            vertices += corners if to_drawn is None else [to_drawn(x, y) for x, y in corners]
            indices += [(n, n + 1, n + 2), (n, n + 2, n + 3)]
        batch = batch_for_shader(_shader, "TRIS", {"pos": vertices}, indices=indices)
        _shader.bind()
        _shader.uniform_float("color", COLORS[kind])
        batch.draw(_shader)
    gpu.state.blend_set("NONE")


class RegionDrawing:
    """A draw handler of an editor's main region, installed by :meth:`add` and gone after :meth:`remove`
    (which redraws the editors, so their marks go at once)."""

    def __init__(self, space_type, area_type, draw, draw_type):
        self.space_type, self.area_type, self.draw, self.draw_type = space_type, area_type, draw, draw_type
        self.handle = None

    def is_drawing(self):
        """True while the draw handler is installed."""
        return self.handle is not None

    def add(self):
        if self.handle is None:
            self.handle = self.space_type.draw_handler_add(self.draw, (), "WINDOW", self.draw_type)

    def remove(self):
        if self.handle is not None:
            self.space_type.draw_handler_remove(self.handle, "WINDOW")
            self.handle = None
        for window in getattr(bpy.context.window_manager, "windows", ()):
            for area in window.screen.areas:
                if area.type == self.area_type:
                    area.tag_redraw()


_drawing = RegionDrawing(bpy.types.SpaceDopeSheetEditor, "DOPESHEET_EDITOR", _draw, "POST_PIXEL")
is_drawing = _drawing.is_drawing


def register():
    _drawing.add()


def unregister():
    global _shader
    _drawing.remove()
    _shader = None
