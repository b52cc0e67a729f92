# SPDX-License-Identifier: GPL-3.0-or-later
"""The findings in the Graph Editor, behind the curves: the Timeline's marks (``timeline``), a red band
over each gimbal-lock region, a violet tick at each sign flip and a yellow one at each Euler jump.

The same switch (Show in Editors), the same kinds and the same rule for which targets' findings are
drawn (those the editor shows curves for, ``timeline.findings_in_view``) as on the Timeline. The draw
handler runs before the curves (``PRE_VIEW``), so the curves and keys stay on top; it lives from
:func:`register` to :func:`unregister`.
"""

import bpy

from . import timeline


def graph_rectangles(context):
    """The Timeline's rectangles for the Graph Editor region being drawn, in its pixels; none in the
    Drivers editor, whose horizontal axis is not frames."""
    if getattr(context.space_data, "mode", "FCURVES") != "FCURVES":
        return []
    return timeline.region_rectangles(context)


def _draw():
    """The draw handler of the Graph Editor's main region, in view coordinates (frames, values)."""
    context = bpy.context
    rects = graph_rectangles(context)
    if rects:
        timeline.draw_rectangles(rects, to_drawn=context.region.view2d.region_to_view)


# Before the curves (PRE_VIEW): the curves and their keys stay on top of the marks.
_drawing = timeline.RegionDrawing(bpy.types.SpaceGraphEditor, "GRAPH_EDITOR", _draw, "PRE_VIEW")
is_drawing = _drawing.is_drawing
register, unregister = _drawing.add, _drawing.remove
