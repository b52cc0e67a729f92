"""The findings behind the Graph Editor's curves: the Timeline's marks, under the same switch and rules,
drawn from register to unregister, and none in the Drivers editor."""

import pytest

from types import SimpleNamespace

import bpy
import numpy as np

import rigs
import rotation_doctor
from rotation_doctor import animio
from rotation_doctor.operations import analysis
from rotation_doctor.panels import graph_overlay, timeline
from rotation_doctor.settings import properties


def _analysed_rig(scene):
    rig = rigs.new_armature(["Arm"])
    d = np.radians
    rigs.key_rotation(rig.pose.bones["Arm"], "XYZ", [1, 20, 40],
                      [(0, 0, 0), (d(30), d(88), d(20)), (0, 0, 0)])  # through gimbal lock about frame 20
    target = animio.RotationTarget(rig, "Arm")
    from rotation_doctor.settings.freshness import curves_fingerprint
    properties.store_analysis(scene, analysis.analyze_targets([target]),
                              {("Rig", "Arm"): curves_fingerprint(target)})
    return rig


def _context(scene, mode):
    def view_to_region(frame, _value, clip=False):
        return (10.0 * frame, 0.0)
    region = SimpleNamespace(type="WINDOW", width=600, height=300, view2d=SimpleNamespace(view_to_region=view_to_region))
    space = SimpleNamespace(mode=mode, dopesheet=SimpleNamespace(show_only_selected=False))
    return SimpleNamespace(scene=scene, region=region, space_data=space, preferences=bpy.context.preferences)


def test_the_graph_editor_marks_what_the_timeline_marks_and_nothing_for_drivers(empty_scene):
    rotation_doctor.register()
    try:
        assert graph_overlay.is_drawing()
        _analysed_rig(empty_scene)
        graph = graph_overlay.graph_rectangles(_context(empty_scene, "FCURVES"))
        assert graph and graph == timeline.region_rectangles(_context(empty_scene, "FCURVES"))
        assert graph[0].kind == "GIMBAL"
        assert graph_overlay.graph_rectangles(_context(empty_scene, "DRIVERS")) == []
        empty_scene.rotation_doctor.show_timeline_bands = False  # one switch for every editor
        assert graph_overlay.graph_rectangles(_context(empty_scene, "FCURVES")) == []
    finally:
        rotation_doctor.unregister()
    assert not graph_overlay.is_drawing()


@pytest.fixture
def graph_editor():
    """(window, area, its main region): the startup screen's first area, made a real Graph Editor."""
    window = bpy.context.window_manager.windows[0]
    area = window.screen.areas[0]
    area.type = "GRAPH_EDITOR"
    area.spaces.active.dopesheet.show_only_selected = False
    return window, area, next(region for region in area.regions if region.type == "WINDOW")


def test_the_installed_draw_handler_fills_each_finding_in_the_view_coordinates_of_the_curves(
        empty_scene, graph_editor, monkeypatch):
    window, area, region = graph_editor
    rotation_doctor.register()
    try:
        _analysed_rig(empty_scene)
        finding = empty_scene.rotation_doctor.findings[0]
        filled = []  # the bpy module has no GPU to draw with: what the handler hands to be filled, in its coordinates
        monkeypatch.setattr(timeline, "draw_rectangles", lambda rects, to_drawn=None: filled.append(
            [(rect.kind, *to_drawn(rect.x0, rect.y0), *to_drawn(rect.x1, rect.y1)) for rect in rects]))
        with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
            graph_overlay._drawing.draw()  # the function the Graph Editor calls before its curves
        assert len(filled) == 1 and [kind for kind, *_ in filled[0]] == ["GIMBAL", "GIMBAL_PEAK"]
        (_, band_start, _, band_end, _), (_, peak, _, _, _) = filled[0]
        pixel = 1.0 / (region.view2d.view_to_region(1.0, 0.0, clip=False)[0]
                       - region.view2d.view_to_region(0.0, 0.0, clip=False)[0])  # frames per pixel
        assert band_start == pytest.approx(finding.frame_start, abs=2 * pixel)
        assert band_end == pytest.approx(finding.frame_end, abs=2 * pixel)
        assert peak == pytest.approx(finding.peak_frame, abs=2 * pixel)
    finally:
        rotation_doctor.unregister()
