"""What Blender plays: who plays a target's rotation curves, and how.

An edit of a target's curves changes what every ID that plays those curves plays: the target itself,
other objects (or bones of the same name in other armatures) that play the same action and slot, as
their active action or in an NLA strip. And an ID with NLA strips does not play its active action's
curves as they are: the NLA stack blends them with its strips' actions, in an order, with blend types
and influences; where it mixes several actions, the mix depends on the stored values (quaternion
signs, Euler turns, the rotation mode), not only on the rotations they stand for.

This module finds the players (:func:`players_of_curves`), says where an NLA stack mixes a rotation
(:func:`nla_mixing`), and samples the rotation as Blender plays it through ``scene.frame_set``
(:func:`sample_played_rotations`), for IDs whose playback is not their active action's curves alone
(:func:`plays_through_nla`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

import bpy

from .. import rotmath
from . import action_compat
from .evaluation import normalize_rotation_in_place
from .targets import RotationTarget, rotation_property

__all__ = [
    "plays_through_nla",
    "nla_mixing",
    "players_of_curves",
    "played_frame_range",
    "sample_played_rotations",
    "sample_played_channels",
    "played_rotations",
    "other_players_of_action",
]


def plays_through_nla(id_data) -> bool:
    """True when the ID's animation is evaluated by its NLA stack (it has NLA strips and the NLA is on).

    Then even its active action is blended into the stack (with its blend type and influence);
    without strips Blender plays the active action's curves as they are.
    """
    animation_data = getattr(id_data, "animation_data", None)
    if animation_data is None or not animation_data.use_nla:
        return False
    if getattr(animation_data, "use_tweak_mode", False):
        return True
    return any(len(track.strips) for track in animation_data.nla_tracks)


def _container_paths(action, slot) -> set:
    container = action_compat.action_container(action, slot)
    return set() if container is None else {fcurve.data_path for fcurve in container.fcurves}


def nla_mixing(id_data, data_paths: Sequence[str]) -> list:
    """How the ID's NLA stack mixes the curves on `data_paths` with others, in phrases; [] when it does not.

    A rotation is mixed where a strip or the active action that animates it blends other than
    REPLACE, plays at an influence below 1, or blends in or out (a cross-fade blends two actions'
    stored values channel by channel). Where nothing mixes, every frame plays one action's curves.
    """
    if not plays_through_nla(id_data):
        return []
    wanted = set(data_paths)
    animation_data = id_data.animation_data
    found = []
    action = animation_data.action
    if action is not None and wanted & _container_paths(action, action_compat.active_slot(id_data)):
        found.extend(_active_action_mixing(animation_data, action))
    for strip in _playing_strips(animation_data):
        if wanted & _container_paths(strip.action, getattr(strip, "action_slot", None)):
            found.extend(_strip_mixing(strip))
    return found


def _active_action_mixing(animation_data, action) -> list:
    if animation_data.action_blend_type != 'REPLACE':
        return [f"its action {action.name} blends as {animation_data.action_blend_type}"]
    if animation_data.action_influence < 1.0:
        return [f"its action {action.name} plays at influence {animation_data.action_influence:.2g}"]
    return []


def _playing_strips(animation_data):
    """The strips with an action that play: not muted, on a track that is not muted (or not soloed
    away by another)."""
    solo = any(track.is_solo for track in animation_data.nla_tracks)
    for track in animation_data.nla_tracks:
        if track.mute or (solo and not track.is_solo):
            continue
        yield from (strip for strip in track.strips if not strip.mute and strip.action is not None)


def _strip_mixing(strip) -> list:
    where = f"strip {strip.name} ({strip.action.name})"
    if strip.blend_type != 'REPLACE':
        return [f"{where} blends as {strip.blend_type}"]
    if strip.use_animated_influence and (strip.influence < 1.0 or _influence_is_animated(strip)):
        return [f"{where} has an animated influence"]
    if strip.blend_in > 0.0 or strip.blend_out > 0.0 or strip.use_auto_blend:
        return [f"{where} blends in or out"]
    return []


def _influence_is_animated(strip) -> bool:
    fcurves = getattr(strip, "fcurves", None)
    return bool(fcurves) and any(fcurve.data_path == "influence" for fcurve in fcurves)


def players_of_curves(target: RotationTarget) -> list:
    """Other targets that play `target`'s active rotation curves: (RotationTarget, how) pairs.

    The same action and slot (on 4.2/4.3 the same action), as another object's active action or in
    one of its NLA strips (`how` 'ACTIVE' or 'NLA'); for a bone, the bone of the same name in another
    armature that plays it. The target's own owner is not listed.
    """
    action = action_compat.action_of(target.owner)
    if action is None:
        return []
    slot = action_compat.active_slot(target.owner)
    players = []
    for id_data, how in action_compat.ids_playing(action, slot, bpy.data.objects):
        if id_data == target.owner:
            continue
        if target.bone_name is None:
            players.append((RotationTarget(id_data), how))
        elif id_data.type == 'ARMATURE' and id_data.pose is not None and target.bone_name in id_data.pose.bones:
            players.append((RotationTarget(id_data, target.bone_name), how))
    return players


def played_frame_range(targets: Sequence[RotationTarget], scene=None) -> tuple:
    """(start, end): every frame the scene plays, negative ones included: its frame range and, when it
    is on, its preview range (which may start below frame 0 where the scene's range cannot), widened
    to the NLA strips of the targets' owners (which may sit at negative frames too)."""
    scene = scene or bpy.context.scene
    start, end = float(scene.frame_start), float(scene.frame_end)
    if scene.use_preview_range:  # what the Timeline plays then
        start, end = min(start, float(scene.frame_preview_start)), max(end, float(scene.frame_preview_end))
    for owner in {target.owner for target in targets}:
        animation_data = getattr(owner, "animation_data", None)
        if animation_data is None:
            continue
        for track in animation_data.nla_tracks:
            for strip in track.strips:
                start, end = min(start, float(strip.frame_start)), max(end, float(strip.frame_end))
    return start, end


def sample_played_channels(targets: Sequence[RotationTarget], frames, scene=None) -> list:
    """The rotation channels each target plays at each frame, as Blender evaluates the scene.

    Every frame is set with ``scene.frame_set`` (sub-frames included), which evaluates everything
    (the NLA stack, drivers, extrapolation, modifiers) and writes the animated values to the
    targets' properties; the scene's frame is put back afterwards.

    Parameters
    ----------
    targets : sequence of RotationTarget, length T
    frames : array_like, shape (N,)

    Returns
    -------
    list of ndarray, one per target, shape (N, C)
        The values of the target's rotation property in its mode, as Blender holds them: quaternions
        and axis-angle not normalized (their channels blended one by one, which shows a sign flip
        between two keys that the rotations alone hide).
    """
    scene = scene or bpy.context.scene
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    targets = list(targets)
    properties = [rotation_property(target.rotation_mode) for target in targets]
    raw = [np.empty((len(frames), 3 if prop == "rotation_euler" else 4)) for prop in properties]
    rnas = [target.rna for target in targets]
    current_frame, current_subframe = scene.frame_current, scene.frame_subframe
    try:
        for i, frame in enumerate(frames):
            whole = int(np.floor(frame))
            scene.frame_set(whole, subframe=float(frame - whole))
            for j, (rna, prop) in enumerate(zip(rnas, properties)):
                raw[j][i] = getattr(rna, prop)
    finally:
        scene.frame_set(current_frame, subframe=current_subframe)
    return raw


def played_rotations(targets: Sequence[RotationTarget], channels) -> np.ndarray:
    """Unit quaternions, shape (N, T, 4), of the channels :func:`sample_played_channels` gave."""
    targets = list(targets)
    result = np.empty((len(channels[0]) if channels else 0, len(targets), 4))
    for j, (target, values) in enumerate(zip(targets, channels)):
        mode = target.rotation_mode
        values = normalize_rotation_in_place(np.array(values, dtype=np.float64), mode)
        result[:, j] = values if mode == "QUATERNION" else rotmath.to_quaternion(values, mode)
    return result


def sample_played_rotations(targets: Sequence[RotationTarget], frames, scene=None) -> np.ndarray:
    """The local rotation each target plays at each frame, as Blender evaluates the scene
    (:func:`sample_played_channels`), as unit quaternions (w, x, y, z), shape (N, T, 4)."""
    return played_rotations(targets, sample_played_channels(targets, frames, scene))


def other_players_of_action(action, slot, id_data) -> list:
    """The IDs other than `id_data` that play `action` (and on 4.4+ its `slot`), as active action or
    in NLA strips."""
    return [other for other, _how in action_compat.ids_playing(action, slot, bpy.data.objects) if other != id_data]
