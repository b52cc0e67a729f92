# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender's own glTF exporter run in-process, and its rotation samplers read back.

:func:`exported_animations` exports the scene with `bpy.ops.export_scene.gltf` to a temporary folder
(removed afterwards), parses the .gltf JSON and its .bin with numpy, and returns every animation's
rotation channels with the node each one drives, named as Blender named it (an object's name, or a
bone's under its armature's skin). :func:`sample_world_and_pose_matrices` reads what Blender plays
at sub-frames: every object's world matrix and every bone's pose matrix, in bulk per frame.
"""

import contextlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from typing import Optional

import bpy
import numpy as np

from . import action_compat
from .errors import AnimIOError

# Exporter settings by name: the exporter's defaults, and the same without forced sampling (the keys
# are then written as Blender holds them, converted by the exporter).
SETTINGS_PRESETS = {"default": {}, "unsampled": {"export_force_sampling": False}}
# The scene's last-used settings: the exporter keeps them here when Remember Export Settings is on.
SCENE_SETTINGS, SCENE_SETTINGS_KEY = "scene", "glTF2ExportSettings"
_OWN_PROPERTIES = ("filepath", "export_format")  # chosen here: the file goes to a temporary folder

_COMPONENTS = {5126: (np.float32, 1.0), 5120: (np.int8, 127.0), 5122: (np.int16, 32767.0),
               5121: (np.uint8, 255.0), 5123: (np.uint16, 65535.0)}


@dataclass
class RotationChannel:
    """One rotation channel of an exported animation: its node and its sampler's keys."""
    node: int
    node_name: str
    armature: Optional[str]  # the armature object's name when the node is one of its bones (a joint)
    is_root_joint: bool  # a joint whose parent node is the armature object's
    parent_name: Optional[str]  # the parent node's name (None at the scene's root)
    interpolation: str
    times: np.ndarray  # (K,) float32 seconds
    values: np.ndarray  # (K, 4), or (3 K, 4) for CUBICSPLINE: (x, y, z, w)


@dataclass
class ExportedAnimation:
    name: str
    channels: list = field(default_factory=list)


@dataclass
class Export:
    """What the exporter wrote: its animations and the settings it ran with."""
    animations: list
    settings: dict
    fps: float


def settings_from(choice) -> dict:
    """The exporter properties of a settings choice: a preset name, a dict, or a JSON file's path.

    Raises ValueError with a sentence naming what to do."""
    if isinstance(choice, dict):
        settings = dict(choice)
    elif str(choice) == SCENE_SETTINGS:
        settings = scene_settings()
        if settings is None:
            raise ValueError("exporter settings 'scene': the scene keeps no glTF export settings (export it once "
                             "with Remember Export Settings on), or choose 'default' or 'unsampled'")
    elif str(choice) in SETTINGS_PRESETS:
        settings = dict(SETTINGS_PRESETS[str(choice)])
    else:
        try:
            with open(choice, encoding="utf-8") as stream:
                settings = json.load(stream)
        except (OSError, ValueError) as error:
            raise ValueError(f"exporter settings {str(choice)!r}: not 'default', 'unsampled' or a readable JSON "
                             f"file of exporter properties ({error})") from None
        if not isinstance(settings, dict):
            raise ValueError(f"exporter settings {str(choice)!r}: the JSON must be an object of "
                             "export_scene.gltf properties, e.g. {\"export_force_sampling\": false}")
    unknown = sorted(set(settings) - set(_exporter_properties()) - set(_OWN_PROPERTIES))
    if unknown:
        raise ValueError(f"exporter settings: {', '.join(unknown)} {'is' if len(unknown) == 1 else 'are'} not "
                         "a property of Blender's glTF exporter (bpy.ops.export_scene.gltf)")
    return {key: value for key, value in settings.items() if key not in _OWN_PROPERTIES}


def scene_settings(scene=None) -> Optional[dict]:
    """The glTF exporter's last-used settings the scene keeps (Remember Export Settings), or None."""
    kept = (scene or bpy.context.scene).get(SCENE_SETTINGS_KEY)
    if not kept:
        return None
    settings = kept.to_dict() if hasattr(kept, "to_dict") else dict(kept)
    return {key: list(value) if hasattr(value, "to_list") or isinstance(value, tuple) else value
            for key, value in settings.items()}


def _exporter_properties():
    return [prop.identifier for prop in bpy.ops.export_scene.gltf.get_rna_type().properties]


def exported_animations(settings: dict) -> Export:
    """Run Blender's glTF exporter with `settings` to a temporary folder and read its animations back.

    Raises AnimIOError when the exporter fails (its message included)."""
    folder = tempfile.mkdtemp(prefix="rotation_doctor_export_")
    path = os.path.join(folder, "export_check.gltf")
    scene = bpy.context.scene
    current_frame, current_subframe = scene.frame_current, scene.frame_subframe  # the exporter drops the sub-frame
    try:
        try:
            result = bpy.ops.export_scene.gltf(filepath=path, export_format="GLTF_SEPARATE", **settings)
        except (RuntimeError, TypeError) as error:
            raise AnimIOError(f"Blender's glTF exporter failed: {str(error).strip().splitlines()[-1]}") from None
        if "FINISHED" not in result or not os.path.exists(path):
            raise AnimIOError("Blender's glTF exporter wrote no file: check the export settings")
        animations = read_animations(path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        scene.frame_set(current_frame, subframe=current_subframe)
    render = bpy.context.scene.render
    # The exporter's own seconds of a frame (blender/exp/animation/keyframes.py): frame / (fps * fps_base).
    return Export(animations, dict(settings), float(render.fps * render.fps_base))


def read_animations(path) -> list:
    """The rotation channels of every animation of a .gltf file (buffers beside it or embedded)."""
    with open(path, encoding="utf-8") as stream:
        gltf = json.load(stream)
    buffers = [_buffer_bytes(buffer, os.path.dirname(path)) for buffer in gltf.get("buffers", [])]
    nodes = gltf.get("nodes", [])
    parents = {child: index for index, node in enumerate(nodes) for child in node.get("children", [])}
    joint_of = _joints(gltf, parents)
    animations = []
    for number, animation in enumerate(gltf.get("animations", [])):
        exported = ExportedAnimation(animation.get("name", f"animation_{number}"))
        for channel in animation["channels"]:
            target = channel["target"]
            if target.get("path") != "rotation" or "node" not in target:
                continue
            sampler = animation["samplers"][channel["sampler"]]
            node = target["node"]
            armature = joint_of.get(node)
            parent = parents.get(node)
            exported.channels.append(RotationChannel(
                node, nodes[node].get("name", f"node_{node}"), armature,
                armature is not None and parent is not None and parent not in joint_of,
                None if parent is None else nodes[parent].get("name"),
                sampler.get("interpolation", "LINEAR"),
                _accessor(gltf, buffers, sampler["input"]).reshape(-1),
                _accessor(gltf, buffers, sampler["output"]).reshape(-1, 4)))
        animations.append(exported)
    return animations


def _joints(gltf, parents) -> dict:
    """{joint node: name of its armature object}: the nearest ancestor of the joint that is no joint."""
    nodes = gltf.get("nodes", [])
    joints = {joint for skin in gltf.get("skins", []) for joint in skin.get("joints", [])}
    found = {}
    for joint in joints:
        ancestor = parents.get(joint)
        while ancestor is not None and ancestor in joints:
            ancestor = parents.get(ancestor)
        found[joint] = None if ancestor is None else nodes[ancestor].get("name")
    return found


def _buffer_bytes(buffer, folder) -> bytes:
    uri = buffer.get("uri", "")
    if uri.startswith("data:"):
        import base64
        return base64.b64decode(uri.split(",", 1)[1])
    from urllib.parse import unquote
    with open(os.path.join(folder, unquote(uri)), "rb") as stream:
        return stream.read()


def _accessor(gltf, buffers, index) -> np.ndarray:
    """An accessor's numbers as float32 (normalized integers mapped to [-1, 1] as the spec says)."""
    accessor = gltf["accessors"][index]
    size = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    dtype, scale = _COMPONENTS[accessor["componentType"]]
    view = gltf["bufferViews"][accessor["bufferView"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    item = np.dtype(dtype).itemsize * size
    stride = view.get("byteStride", item)
    data = np.frombuffer(buffers[view["buffer"]], dtype=np.uint8, count=stride * (accessor["count"] - 1) + item,
                         offset=start)
    rows = np.lib.stride_tricks.as_strided(data, (accessor["count"], item), (stride, 1)).copy()
    values = rows.view(dtype).reshape(accessor["count"], size)
    if dtype is np.float32:
        return values.astype(np.float32)
    return np.maximum(values.astype(np.float32) / scale, -1.0)


def sample_world_and_pose_matrices(objects, armatures, frames, scene=None):
    """What Blender plays at `frames` (sub-frames included): world matrices of `objects` and the pose
    matrices (armature space) of every bone of each of `armatures`.

    Returns
    -------
    (dict name -> ndarray (N, 4, 4), dict armature name -> ndarray (N, B, 4, 4))
    """
    scene = scene or bpy.context.scene
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    worlds = {obj.name: np.empty((len(frames), 4, 4)) for obj in objects}
    poses = {arm.name: np.empty((len(frames), len(arm.pose.bones), 4, 4)) for arm in armatures}
    buffers = {arm.name: np.empty(len(arm.pose.bones) * 16, dtype=np.float32) for arm in armatures}
    current_frame, current_subframe = scene.frame_current, scene.frame_subframe
    try:
        for i, frame in enumerate(frames):
            whole = int(np.floor(frame))
            scene.frame_set(whole, subframe=float(frame - whole))
            for obj in objects:
                worlds[obj.name][i] = obj.matrix_world
            for arm in armatures:
                arm.pose.bones.foreach_get("matrix", buffers[arm.name])
                # foreach_get gives Blender's column-major memory: transpose to rows.
                poses[arm.name][i] = buffers[arm.name].reshape(-1, 4, 4).transpose(0, 2, 1)
    finally:
        scene.frame_set(current_frame, subframe=current_subframe)
    return worlds, poses


@contextlib.contextmanager
def take_played_alone(owner, take):
    """Play `take` (an ``action_compat.Take``) on `owner` as the exporter bakes it: as the active action
    at its own frames, with every NLA track muted; everything is put back afterwards."""
    animation_data = owner.animation_data
    tracks = list(animation_data.nla_tracks) if animation_data is not None else []
    muted = [track.mute for track in tracks]
    try:
        for track in tracks:
            track.mute = True
        with action_compat.action_assigned(owner, take.action, take.slot):
            yield
    finally:
        for track, was_muted in zip(tracks, muted):
            track.mute = was_muted


def nla_track_strip_counts(owner, action) -> list:
    """For each NLA track of `owner` with a strip of `action`: how many unmuted strips with an action it has
    (the exporter's default mode skips a track with more than one)."""
    animation_data = owner.animation_data
    if animation_data is None:
        return []
    return [sum(1 for strip in track.strips if strip.action is not None and not strip.mute)
            for track in animation_data.nla_tracks if any(strip.action == action for strip in track.strips)]


def nla_track_names(owner, action) -> list:
    """The names of `owner`'s NLA tracks that have a strip of `action`."""
    animation_data = owner.animation_data
    if animation_data is None:
        return []
    return [track.name for track in animation_data.nla_tracks if any(strip.action == action for strip in track.strips)]
