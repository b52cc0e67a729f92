"""An armature's bone chains as the tip measurement needs them: the rest pose (``Bone.matrix_local``,
parents, lengths), which bones the plain forward kinematics of ``rotmath.chains`` cannot pose as Blender
does (constraints, drivers, other inheritance), the scene's centimetres per armature unit, and the
location and scale each bone plays (its curves evaluated, else its current value)."""

from __future__ import annotations

from typing import Optional

import numpy as np

from . import action_compat
from .evaluation import evaluate_fcurves
from .playback import plays_through_nla


class ArmatureChains:
    """The bones of one armature object, in ``pose.bones`` order.

    Attributes
    ----------
    owner : bpy.types.Object
    names : list of str
    parents : ndarray of int, shape (B,)
        -1 for a root.
    rest : ndarray, shape (B, 4, 4)
        ``Bone.matrix_local`` (armature space).
    lengths : ndarray, shape (B,)
    unmeasured : dict
        Bone index -> why its head and tail cannot be posed here as Blender poses them (it, or a bone
        above it, has constraints, drivers on its transforms, or inherits other than the default way).
    cm_per_unit : float
        Centimetres in the scene per unit of armature space: 100 x ``unit_settings.scale_length`` (one
        Blender unit is that many metres) x the object's largest world scale.
    plays_through_nla : bool
        Its NLA strips play (the measurement evaluates its own action's curves: not measured then).
    scale_animated : bool
        Its world scale may change from frame to frame (scale curves or drivers, constraints, on it or on
        what it is parented to): the tips are then measured through :meth:`world_linear` at each frame.
    """

    def __init__(self, owner, scene):
        bones = owner.pose.bones
        self.owner = owner
        self.names = [bone.name for bone in bones]
        self.index = {name: i for i, name in enumerate(self.names)}
        self.parents = np.array([self.index[b.parent.name] if b.parent is not None else -1 for b in bones],
                                dtype=np.int64)
        self.rest = np.array([np.array(bone.bone.matrix_local) for bone in bones]).reshape(-1, 4, 4)
        self.lengths = np.array([bone.bone.length for bone in bones], dtype=np.float64)
        # Blender leaves out the location of a bone connected to its parent.
        self.connected = np.array([bone.bone.use_connect and bone.parent is not None for bone in bones], dtype=bool)
        world = np.array(owner.matrix_world)[:3, :3]
        self.cm_per_unit = 100.0 * scene.unit_settings.scale_length * float(np.linalg.norm(world, axis=0).max())
        self.plays_through_nla = plays_through_nla(owner)
        self.scale_animated = _placement_may_scale(owner)
        self.unmeasured = self._unmeasured(bones)

    def world_linear(self, frames, scene) -> np.ndarray:
        """(N, 3, 3): the armature's world matrix (its rotation and scale) at each of `frames`, through
        ``scene.frame_set`` (the scene's frame is put back)."""
        found = np.empty((len(frames), 3, 3))
        previous = scene.frame_current, scene.frame_subframe
        try:
            for i, frame in enumerate(frames):
                whole = int(np.floor(frame))
                scene.frame_set(whole, subframe=float(frame - whole))
                found[i] = np.array(self.owner.matrix_world)[:3, :3]
        finally:
            scene.frame_set(previous[0], subframe=previous[1])
        return found

    def _unmeasured(self, bones) -> dict:
        driven = _driven_bones(self.owner)
        own = {}
        for i, bone in enumerate(bones):
            reason = _own_reason(bone, bone.name in driven)
            if reason is not None:
                own[i] = reason
        found = {}
        for i in range(len(self.names)):
            ancestor = i
            while ancestor >= 0 and ancestor not in own:
                ancestor = self.parents[ancestor]
            if ancestor >= 0:
                found[i] = own[i] if ancestor == i else f"it is below {self.names[ancestor]}, which {own[ancestor]}"
        return found

    def locations_and_scales(self, frames) -> tuple:
        """(locations, scales), each (N, B, 3): what each bone plays at `frames` (its unmuted curves of
        the active action evaluated as Blender does, else the value it has now; none for a connected bone's
        location, which Blender leaves out)."""
        frames = np.asarray(frames, dtype=np.float64)
        found = []
        for prop in ("location", "scale"):
            values = np.empty((len(frames), len(self.names), 3))
            for i, bone in enumerate(self.owner.pose.bones):
                values[:, i] = np.array(getattr(bone, prop))
            found.append(values)
        curves, where = [], []
        for fcurve in action_compat.fcurves_of(self.owner) or ():
            name, prop = _bone_property(fcurve.data_path)
            if prop in ("location", "scale") and name in self.index and not fcurve.mute \
                    and 0 <= fcurve.array_index < 3 and len(fcurve.keyframe_points):
                curves.append(fcurve)
                where.append((0 if prop == "location" else 1, self.index[name], fcurve.array_index))
        if curves:
            values = evaluate_fcurves(curves, frames)  # (C, N)
            for (which, bone, axis), row in zip(where, values):
                found[which][:, bone, axis] = row
        found[0][:, self.connected] = 0.0
        return tuple(found)


def _bone_property(data_path) -> tuple:
    """('Bone', 'location') of 'pose.bones["Bone"].location'; (None, None) for another path."""
    prefix = 'pose.bones["'
    if not data_path.startswith(prefix) or '"].' not in data_path:
        return None, None
    name, prop = data_path[len(prefix):].rsplit('"].', 1)
    return name.replace('\\"', '"').replace("\\\\", "\\"), prop


def _placement_may_scale(obj) -> bool:
    """Whether `obj`'s world scale may change over time: curves or drivers of its scale, constraints, or a
    parent whose may (or, for a bone or vertex parent, any animation of the parent)."""
    paths = [fcurve.data_path for fcurve in action_compat.fcurves_of(obj) or () if not fcurve.mute]
    if obj.animation_data is not None:
        paths += [driver.data_path for driver in obj.animation_data.drivers]
    if any(path in ("scale", "delta_scale") for path in paths) \
            or any(not constraint.mute and constraint.influence > 0 for constraint in obj.constraints):
        return True
    parent = obj.parent
    if parent is None:
        return False
    if obj.parent_type != "OBJECT" and parent.animation_data is not None:
        return True
    return _placement_may_scale(parent)


def _driven_bones(owner) -> set:
    """Names of the pose bones a driver of `owner` drives any property of."""
    animation = owner.animation_data
    if animation is None:
        return set()
    return {name for name, _ in (_bone_property(driver.data_path) for driver in animation.drivers)
            if name is not None}


def _own_reason(bone, driven) -> Optional[str]:
    """Why `bone` itself is not posed here as Blender poses it, or None."""
    if any(not constraint.mute and constraint.influence > 0 for constraint in bone.constraints):
        return "has constraints"
    if driven:
        return "has drivers"
    data = bone.bone
    if not data.use_inherit_rotation or getattr(data, "inherit_scale", "FULL") != "FULL":
        return "does not inherit its parent's rotation and scale fully"
    if not data.use_local_location:
        return "has its location in its parent's space (Local Location off)"
    return None
