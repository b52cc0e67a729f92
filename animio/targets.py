"""One abstraction over "an object or a pose bone" whose rotation is animated.

The rest of the code base deals with ``RotationTarget`` and never needs to know whether the rotation
belongs to an object (curves ``rotation_euler``...) or a pose bone (curves
``pose.bones["name"].rotation_euler``..., always on the armature object).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Iterator, Optional

import numpy as np

import bpy

from .. import rotmath
from . import action_compat

__all__ = [
    "QUATERNION",
    "AXIS_ANGLE",
    "EULER_ORDERS",
    "ROTATION_MODES",
    "OBJECT_TRANSFORMS_GROUP",
    "RotationTarget",
    "rotation_property",
    "channel_count",
    "object_and_bone_targets",
    "targets_with_rotation_animation",
    "rotation_paths",
    "TakesInFile",
    "takes_in_file",
]

QUATERNION = "QUATERNION"
AXIS_ANGLE = "AXIS_ANGLE"
EULER_ORDERS, ROTATION_MODES = rotmath.EULER_ORDERS, rotmath.ROTATION_MODES  # listed once, in rotmath
ROTATION_PROPERTIES = ("rotation_quaternion", "rotation_euler", "rotation_axis_angle")
# Blender's own group for an object's transform curves (keyframe_insert on 4.4+ uses it).
OBJECT_TRANSFORMS_GROUP = "Object Transforms"


def rotation_property(mode: str) -> str:
    """The RNA property that holds the rotation in ``mode``: 'rotation_quaternion', ... ."""
    if mode == QUATERNION:
        return "rotation_quaternion"
    if mode == AXIS_ANGLE:
        return "rotation_axis_angle"
    if mode in EULER_ORDERS:
        return "rotation_euler"
    raise ValueError(f"Unknown rotation mode {mode!r}; expected one of {', '.join(ROTATION_MODES)}.")


def channel_count(mode_or_property: str) -> int:
    """4 for quaternion and axis-angle (w/angle first), 3 for Euler."""
    prop = mode_or_property if mode_or_property in ROTATION_PROPERTIES else rotation_property(mode_or_property)
    return 3 if prop == "rotation_euler" else 4


@dataclass(frozen=True)
class RotationTarget:
    """An object, or one pose bone of an armature object, whose rotation may be animated.

    Holds the owner and the bone *name*, not a PoseBone reference: pose bone references go stale
    when the armature leaves edit mode, names do not.

    Parameters
    ----------
    owner : bpy.types.Object
        The ID that holds the animation (the armature object for a bone).
    bone_name : str or None
        The pose bone's name, None for the object itself.
    """

    owner: bpy.types.Object
    bone_name: Optional[str] = None

    @property
    def is_bone(self) -> bool:
        return self.bone_name is not None

    @property
    def pose_bone(self) -> Optional[bpy.types.PoseBone]:
        """The pose bone, or None for an object target."""
        if self.bone_name is None:
            return None
        return self.owner.pose.bones[self.bone_name]

    @property
    def rna(self):
        """The struct with the rotation properties: the pose bone or the object."""
        return self.owner if self.bone_name is None else self.pose_bone

    @property
    def label(self) -> str:
        """A name for users: "Armature / Bone" for a bone, the object's name otherwise."""
        if self.bone_name is None:
            return self.owner.name
        return f"{self.owner.name} / {self.bone_name}"

    @property
    def names(self) -> tuple:
        """(object name, bone name or None): unlike the label, unique ("Rig" with bone "A / B" and
        "Rig / A" with bone "B" have one label)."""
        return self.owner.name, self.bone_name

    @property
    def path_prefix(self) -> str:
        """Data-path prefix of the rotation curves: '' or 'pose.bones["name"].' (name escaped)."""
        if self.bone_name is None:
            return ""
        return f'pose.bones["{bpy.utils.escape_identifier(self.bone_name)}"].'

    def data_path(self, mode_or_property: str) -> str:
        """The F-curve data path of the rotation in a mode (or of a rotation property by name)."""
        prop = mode_or_property if mode_or_property in ROTATION_PROPERTIES else rotation_property(mode_or_property)
        return self.path_prefix + prop

    @property
    def group_name(self) -> str:
        """The conventional F-curve group: the bone's name, or "Object Transforms"."""
        return OBJECT_TRANSFORMS_GROUP if self.bone_name is None else self.bone_name

    @property
    def rotation_mode(self) -> str:
        """The target's rotation mode: 'QUATERNION', 'AXIS_ANGLE' or an Euler order."""
        return self.rna.rotation_mode

    def set_rotation_mode(self, mode: str) -> None:
        """Set ``rotation_mode``. Blender converts the current value only, never the curves."""
        rotation_property(mode)  # validates the name
        self.rna.rotation_mode = mode

    def current_value(self, mode: Optional[str] = None) -> np.ndarray:
        """The property's current (unevaluated) value for a mode, float64, shape (3,) or (4,).

        ``mode`` defaults to the target's rotation mode.
        """
        prop = rotation_property(mode or self.rotation_mode)
        return np.array(getattr(self.rna, prop), dtype=np.float64)

    @property
    def is_editable(self) -> bool:
        """False when the owner is linked from a library (its rotation mode cannot be set)."""
        return self.owner.library is None and getattr(self.owner, "is_editable", True)

    def __repr__(self) -> str:
        return f"RotationTarget({self.label!r})"

    # Dataclass equality would compare bpy structs; compare what identifies the target instead.
    def __eq__(self, other) -> bool:
        if not isinstance(other, RotationTarget):
            return NotImplemented
        return self.owner == other.owner and self.bone_name == other.bone_name

    def __hash__(self) -> int:
        return hash((self.owner.name, getattr(self.owner.library, "filepath", None), self.bone_name))


def object_and_bone_targets(obj: bpy.types.Object) -> list[RotationTarget]:
    """The object itself, then every pose bone if it is an armature (in pose-bone order)."""
    targets = [RotationTarget(obj)]
    if obj.type == 'ARMATURE' and obj.pose is not None:
        targets.extend(RotationTarget(obj, pose_bone.name) for pose_bone in obj.pose.bones)
    return targets


def rotation_paths(obj: bpy.types.Object) -> list:
    """The data paths of every rotation curve the object and its pose bones may have, in every mode."""
    return [target.data_path(prop) for target in object_and_bone_targets(obj) for prop in ROTATION_PROPERTIES]


def _paths_of_every_take(obj) -> set:
    """The data paths of the curves in the object's takes (active action, NLA strips' actions, unused
    actions made for it) that are rotation curves of it or its bones."""
    found = set()
    for take in action_compat.takes_of(obj, rotation_paths(obj)):
        container = action_compat.action_container(take.action, take.slot)
        found.update(fcurve.data_path for fcurve in (container.fcurves if container is not None else ()))
    return found


def targets_with_rotation_animation(objects: Iterable[bpy.types.Object], every_take: bool = False
                                    ) -> Iterator[RotationTarget]:
    """Targets among the objects and their pose bones that have a rotation F-curve in any mode.

    One pass over each object's F-curves; curves of bones that no longer exist are ignored. With
    `every_take`, curves in any take count (``action_compat.takes_of``: the actions of NLA strips, as
    after Push Down, and unused actions made for it), not only the active action's.
    """
    for obj in objects:
        if every_take:
            animated_paths = _paths_of_every_take(obj)
        else:
            fcurves = action_compat.fcurves_of(obj)
            if fcurves is None or len(fcurves) == 0:
                continue
            animated_paths = {fcurve.data_path for fcurve in fcurves}
        if not animated_paths:
            continue
        for target in object_and_bone_targets(obj):
            if any(target.data_path(prop) in animated_paths for prop in ROTATION_PROPERTIES):
                yield target


def _has_rotation_curves(container) -> bool:
    return container is not None and any(fcurve.data_path.endswith(ROTATION_PROPERTIES)
                                         for fcurve in container.fcurves)


@dataclass
class TakesInFile:
    """Whose the unused actions of a file are (``takes_in_file``).

    Attributes
    ----------
    owners : dict
        (action.name_full, slot identifier or None) of each unused take -> the objects it is a take of
        (``action_compat.takes_of``); more than one where nothing tells whose it is.
    orphans : list of (bpy.types.Action, str)
        Unused actions with rotation curves that are no object's take, each with why in words.
    """

    owners: dict
    orphans: list


def takes_in_file(objects: Optional[Iterable[bpy.types.Object]] = None) -> TakesInFile:
    """Which objects each unused action with rotation curves is a take of, and the ones of no object
    (an FBX file's takes of objects deleted since, for example)."""
    objects = list(bpy.data.objects if objects is None else objects)
    owners = {}
    for obj in objects:
        for take in action_compat.takes_of(obj, rotation_paths(obj)):
            if take.kind == action_compat.TAKE_UNUSED:
                key = (take.action.name_full, getattr(take.slot, "identifier", None))
                owners.setdefault(key, []).append(obj)
    claimed = {name for name, _slot in owners}
    orphans = []
    for action in action_compat.unused_actions():
        if action.name_full in claimed or not any(_has_rotation_curves(container)
                                                  for _slot, container in action_compat.action_slots(action)):
            continue
        made_for = action_compat.fbx_take_owner_name(action)
        if made_for is not None and bpy.data.objects.get(made_for) is None:
            reason = ("takes made for objects that are not in the file (deleted since): they play on nothing "
                      "here; delete them, or assign each to the object it is for")
        else:
            reason = "unused actions that no object here plays or is named by: assign each to its object first"
        orphans.append((action, reason))
    return TakesInFile(owners, orphans)
