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
        self.unmeasured = self._unmeasured(bones)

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
