# SPDX-License-Identifier: GPL-3.0-or-later
"""Whether the stored analysis still describes the curves: a fingerprint of each analysed target's
rotation curves, kept with its findings, compared with the curves as they are now.

A fingerprint is the target's rotation mode, the key count of each rotation curve (in every rotation
property, since a conversion moves the keys from one to another) and a CRC-32 of their keys' ``co`` and
handles. It changes when an operation or a hand edit changes the curves, and comes back when Ctrl+Z
brings the curves back, so the panels need no bookkeeping of what ran.

Reading the curves costs about 0.4 s per million keys (136 ms for CMU 01_01's 341,248 rotation keys),
too much for every redraw of a panel: :func:`changed_targets` caches its answer (then 1.5 ms) until an
undo or redo, a file load, an operation of ours (:func:`forget`), or an edit of an action. Edits come
in bursts (a key dragged in the Graph Editor updates the action at every mouse move), so in a window
an edit drops the answer only once the edits have paused for ``EDIT_PAUSE_SECONDS``.
"""

import zlib

import bpy
import numpy as np
from bpy.app.handlers import persistent

from .. import animio

_ROTATION_PROPERTIES = ("rotation_quaternion", "rotation_euler", "rotation_axis_angle")
GONE = "gone"
EDIT_PAUSE_SECONDS = 0.3


def curves_fingerprint(target):
    """The fingerprint of a target's rotation curves, a short string (``GONE`` if the target is gone)."""
    try:
        crc = zlib.crc32(target.rotation_mode.encode())
        counts = []
        for prop in _ROTATION_PROPERTIES:
            for fcurve in animio.rotation_fcurves(target, prop):
                if fcurve is None:
                    counts.append("-")
                    continue
                points = fcurve.keyframe_points
                count = len(points)
                counts.append(str(count))
                buffer = np.empty(2 * count, dtype=np.float32)
                for attribute in ("co", "handle_left", "handle_right"):
                    points.foreach_get(attribute, buffer)
                    crc = zlib.crc32(buffer.tobytes(), crc)
    except (KeyError, ReferenceError, AttributeError):  # the bone or object is gone
        return GONE
    return f"{crc:08x}/{'.'.join(counts)}"


def fingerprint_of(scene, object_name, bone_name):
    """:func:`curves_fingerprint` of a target named by its object and bone ("" for the object)."""
    obj = scene.objects.get(object_name)
    if obj is None or (bone_name and (obj.pose is None or obj.pose.bones.get(bone_name) is None)):
        return GONE
    return curves_fingerprint(animio.RotationTarget(obj, bone_name or None))


def changed_targets_now(scene):
    """(object name, bone name) of each analysed target whose curves no longer match the analysis."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None or not settings.has_analysis:
        return set()
    return {(stored.object_name, stored.bone_name) for stored in settings.analyzed_targets
            if stored.fingerprint != fingerprint_of(scene, stored.object_name, stored.bone_name)}


_cache = {"generation": 0, "key": None, "changed": frozenset()}


def changed_targets(scene):
    """:func:`changed_targets_now`, cached until the animation may have changed."""
    settings = getattr(scene, "rotation_doctor", None)
    if settings is None or not settings.has_analysis:
        return frozenset()
    key = (_cache["generation"], scene.as_pointer(),
           tuple(stored.fingerprint for stored in settings.analyzed_targets))
    if _cache["key"] != key:
        _cache["changed"] = frozenset(changed_targets_now(scene))
        _cache["key"] = key
    return _cache["changed"]


def forget():
    """Drop the cached answer: the next :func:`changed_targets` reads the curves again."""
    _cache["generation"] += 1
    _cache["key"] = None


def _forget_and_redraw():
    forget()
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type in {"VIEW_3D", "GRAPH_EDITOR", "DOPESHEET_EDITOR"}:
                area.tag_redraw()
    return None  # once


@persistent
def _after_depsgraph_update(_scene, depsgraph):
    if not depsgraph.id_type_updated("ACTION"):
        return
    if bpy.app.background:  # no event loop, no timers: at once
        forget()
        return
    if bpy.app.timers.is_registered(_forget_and_redraw):  # still editing: wait for the pause
        bpy.app.timers.unregister(_forget_and_redraw)
    bpy.app.timers.register(_forget_and_redraw, first_interval=EDIT_PAUSE_SECONDS)


@persistent
def _after_undo_redo_or_load(*_args):
    forget()


_HANDLERS = (("depsgraph_update_post", _after_depsgraph_update), ("undo_post", _after_undo_redo_or_load),
             ("redo_post", _after_undo_redo_or_load), ("load_post", _after_undo_redo_or_load))


classes = ()  # no Blender classes: handlers only


def register():
    for name, handler in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if handler not in handlers:
            handlers.append(handler)


def unregister():
    for name, handler in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if handler in handlers:
            handlers.remove(handler)
    if bpy.app.timers.is_registered(_forget_and_redraw):
        bpy.app.timers.unregister(_forget_and_redraw)
    forget()
