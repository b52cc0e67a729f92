"""The findings behind the Graph Editor's curves: the Timeline's marks, under the same switch and rules,
drawn from register to unregister, and none in the Drivers editor."""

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
