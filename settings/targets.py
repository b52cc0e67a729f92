# SPDX-License-Identifier: GPL-3.0-or-later
"""Which objects and bones a button works on, and the sentences that say why there are none.

The operators and the panels ask the same questions of the context (the targets of a scope, the active
object or bone, what is wrong with it); the answers and their wording live here once.
"""

import bpy

from .. import animio
from ..operations.checks import not_keyed_problem

NO_ACTIVE_BONE = "No active bone: click a bone first"
NO_ACTIVE_OBJECT = "No active object: select one first"
EDITABLE_MODES = {"OBJECT", "POSE"}


def mode_problem(context):
    """Why the operations cannot work in the context's mode, or None in Object and Pose Mode."""
    if getattr(context, "mode", None) not in EDITABLE_MODES:
        return "Switch to Object Mode or Pose Mode first"
    return None


def active_target(context):
    """The target the panels and the one-target operators work on: the active pose bone in Pose Mode,
    otherwise the active object.

    Returns
    -------
    (animio.RotationTarget, None) or (None, message)
        ``message`` says why there is none, for a label or a poll.
    """
    if getattr(context, "mode", None) == "POSE":
        pose_bone = getattr(context, "active_pose_bone", None)
        if pose_bone is None:
            return None, NO_ACTIVE_BONE
        return animio.RotationTarget(pose_bone.id_data, pose_bone.name), None
    obj = getattr(context, "active_object", None)
    if obj is None:
        return None, NO_ACTIVE_OBJECT
    return animio.RotationTarget(obj), None


def targets_in_scope(context, scope):
    """The rotation targets an operator should work on, as a list of animio.RotationTarget.

    SELECTED: in Pose Mode the selected pose bones, in Object Mode the selected objects (the
    objects' own rotation). ALL: every object of the scene and every bone with rotation animation (in
    any take: its active action, NLA strips, unused takes made for it).
    """
    if scope == "ALL":
        return list(animio.targets_with_rotation_animation(context.scene.objects, every_take=True))
    if context.mode == "POSE":
        return [animio.RotationTarget(pose_bone.id_data, pose_bone.name)
                for pose_bone in (context.selected_pose_bones or ())]
    return [animio.RotationTarget(obj) for obj in (context.selected_objects or ())]


def _selected_kind(context):
    return "bone" if getattr(context, "mode", None) == "POSE" else "object"


def no_targets_message(context, verb, scope="SELECTED"):
    """Why a button of this `scope` has nothing to work on, and what to do: "No selected bones to convert:
    select some, or set Scope to All"; with Scope All already, "Nothing to convert: no object or bone of
    the scene has rotation animation"."""
    if scope == "ALL":
        return f"Nothing to {verb}: no object or bone of the scene has rotation animation"
    return f"No selected {_selected_kind(context)}s to {verb}: select some, or set Scope to All"


def describe_scope(context, scope):
    """What a scope means right now, for a tooltip: "Scope All: 21 targets with rotation animation"."""
    try:
        count = len(targets_in_scope(context, scope))
    except (AttributeError, ReferenceError, KeyError):  # no scene or view layer in this context
        return ""
    if scope == "ALL":
        return f"Scope All: {count} target{'s' * (count != 1)} with rotation animation"
    return f"Scope Selected: {count} selected {_selected_kind(context)}{'s' * (count != 1)}"


def target_problem(target):
    """Why the target's rotation animation cannot be changed, in a sentence, or None if it can.

    Reading (Analyze) works where this says no; converting, fixing and re-baking do not.
    """
    animated_by = animio.rotation_mode_animation(target)
    if animated_by is not None:
        return f"Its rotation mode is animated ({animated_by}): remove that curve first"
    info = animio.inspect_rotation(target)
    if not info.key_count:
        problem = not_keyed_problem(info)
        return problem[:1].upper() + problem[1:]
    if not info.editable:
        return info.not_editable_reason or "Its action cannot be edited"
    if info.driven_channels:
        return "Its rotation is driven by a driver"
    return None


#: take_caption's last answers, by what they depend on (panels draw often; listing takes reads every action).
_CAPTIONS = {}


def take_caption(context):
    """Which take the panels work on, for a label: "Action: Robot_Dance, 1 of 14 takes" (the active
    action of the active object, or of the armature of the active bone, among its takes with rotation
    curves: ``animio.action_compat.takes_of``), "Action: Walk, its only take", or "" with no active
    object."""
    obj = getattr(context, "active_object", None)
    if obj is None:
        return ""
    action = animio.action_compat.action_of(obj)
    key = (obj.name_full, action and action.name_full, len(bpy.data.actions),
           len(animio.action_compat.fcurves_of(obj) or ()))
    if key not in _CAPTIONS:
        if len(_CAPTIONS) > 64:
            _CAPTIONS.clear()
        _CAPTIONS[key] = _caption(obj, action)
    return _CAPTIONS[key]


def _caption(obj, action):
    bones = obj.pose.bones if getattr(obj, "pose", None) is not None else ()
    targets = [animio.RotationTarget(obj)] + [animio.RotationTarget(obj, bone.name) for bone in bones]
    paths = [target.data_path(prop) for target in targets for prop in animio.ROTATION_PROPERTIES]
    takes = animio.action_compat.takes_of(obj, paths)
    count = len(takes)
    if action is None or not any(take.kind == animio.action_compat.TAKE_ACTIVE for take in takes):
        what = "No action" if action is None else f"Action: {action.name} (no rotation)"
        return f"{what}; {count} take{'s' * (count != 1)}" if count else what
    if count == 1:
        return f"Action: {action.name}, its only take"
    return f"Action: {action.name}, 1 of {count} takes"
