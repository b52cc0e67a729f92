"""Where an ID's F-curves live: the only module that knows how actions store them.

Blender 4.2 and 4.3 keep F-curves and groups on the Action itself (``action.fcurves``,
``action.groups``). From 4.4 on, actions are slotted: an ID animates through its
``animation_data.action_slot``, and that slot's F-curves and groups live in a *channelbag* of a
keyframe strip in the action's layers. 5.0 removed ``Action.fcurves``; 4.4/4.5 still have it, as a
legacy proxy that must never be used (curves made through it land in an unassigned "Legacy Slot"
and animate nothing).

Both layouts are presented here as a *channel container*: an object with ``.fcurves`` and
``.groups`` (the Action on 4.2/4.3, the channelbag on 4.4+). The slotted layout is detected with
``hasattr(action, "layers")``, never by comparing version numbers.

Rules this module follows, because the API punishes the other way:

- curves are created without a group argument (the signatures differ between versions) and then
  put in their group with ``fcurve.group = group``;
- on 4.4+ a group that becomes empty is deleted at once, so callers replacing curves create the new
  ones first and remove the old ones afterwards (``new_fcurve`` then ``remove_fcurve``);
- on 4.5/5.0 a removed FCurve reads garbage instead of raising: ``remove_fcurve`` is the last use
  of the reference;
- an action shared by several IDs holds one slot per ID: each ID only ever sees its own slot.
"""

from __future__ import annotations

import contextlib
import re
from typing import NamedTuple, Optional

import bpy

from .errors import AnimIOError, NotEditableError

__all__ = [
    "uses_slotted_actions",
    "action_of",
    "channel_container",
    "ensure_channel_container",
    "fcurves_of",
    "find_fcurve",
    "new_fcurve",
    "remove_fcurve",
    "groups_of",
    "find_group",
    "ensure_group",
    "action_not_editable_reason",
    "require_editable_action",
    "nla_actions",
    "action_assigned",
    "nla_animated_paths",
    "active_slot",
    "ids_playing",
    "TAKE_ACTIVE",
    "TAKE_NLA",
    "TAKE_UNUSED",
    "Take",
    "takes_of",
    "unused_actions",
    "action_slots",
    "fbx_take_owner_name",
]


def uses_slotted_actions(action: bpy.types.Action) -> bool:
    """True for the slotted-action layout of Blender 4.4 and newer."""
    return hasattr(action, "layers")


def action_of(id_data: bpy.types.ID) -> Optional[bpy.types.Action]:
    """The action assigned to the ID, or None."""
    animation_data = getattr(id_data, "animation_data", None)
    if animation_data is None:
        return None
    return animation_data.action


def _channelbag_for_slot(action, slot):
    """The first channelbag of ``slot`` in the action's layers and strips, or None."""
    if slot is None:
        return None
    for layer in action.layers:
        for strip in layer.strips:
            channelbag = strip.channelbag(slot)
            if channelbag is not None:
                return channelbag
    return None


def action_container(action, slot):
    """The container of `action`'s F-curves for `slot` (4.4+: its channelbag, None without one; 4.2: the
    action itself, whatever the slot)."""
    return _channelbag_for_slot(action, slot) if uses_slotted_actions(action) else action


def channel_container(id_data: bpy.types.ID):
    """The container (``.fcurves``, ``.groups``) of the F-curves animating the ID, or None.

    None when the ID has no action, or (4.4+) no slot assigned, or its slot has no channelbag
    yet: in all three cases nothing in an action animates it.
    """
    action = action_of(id_data)
    if action is None:
        return None
    return action_container(action, id_data.animation_data.action_slot if uses_slotted_actions(action) else None)


def fcurves_of(id_data: bpy.types.ID):
    """The F-curve collection animating the ID (``bpy_prop_collection`` of FCurve), or None."""
    container = channel_container(id_data)
    return None if container is None else container.fcurves


def groups_of(id_data: bpy.types.ID) -> list:
    """The ID's F-curve groups (ActionGroup), in their order in the action or channelbag."""
    container = channel_container(id_data)
    return [] if container is None else list(container.groups)


def ensure_channel_container(id_data: bpy.types.ID, action_name: Optional[str] = None):
    """The ID's channel container, creating the action, slot, layer, strip and channelbag if needed.

    A new action is named ``action_name`` or ``"<ID name>Action"`` as Blender names them. On 4.4+,
    an ID whose action has no slot for it (an action shared with another ID, for example) gets a
    new slot of its own: the slots of the other IDs are never touched.

    Raises
    ------
    NotEditableError
        When the action (or, to create one, the ID) is linked from a library or not editable.
    """
    action = action_of(id_data)
    if action is None:
        if getattr(id_data, "library", None) is not None or not getattr(id_data, "is_editable", True):
            raise NotEditableError(
                f"'{id_data.name}' is linked from a library: an action cannot be added to it.")
        if id_data.animation_data is None:
            id_data.animation_data_create()
        action = bpy.data.actions.new(action_name or f"{id_data.name}Action")
        id_data.animation_data.action = action
    require_editable_action(action)
    if not uses_slotted_actions(action):
        return action

    animation_data = id_data.animation_data
    slot = animation_data.action_slot
    if slot is None:
        slot = action.slots.new(id_type=id_data.id_type, name=id_data.name)
        animation_data.action_slot = slot
    channelbag = _channelbag_for_slot(action, slot)
    if channelbag is not None:
        return channelbag
    layer = action.layers[0] if len(action.layers) else action.layers.new("Layer")
    strip = layer.strips[0] if len(layer.strips) else layer.strips.new(type='KEYFRAME')
    return strip.channelbags.new(slot)


def find_fcurve(container, data_path: str, index: int):
    """The F-curve for ``data_path[index]`` in the container, or None."""
    if container is None:
        return None
    return container.fcurves.find(data_path, index=index)


def find_group(container, name: str):
    """The group called ``name`` in the container, or None."""
    if container is None:
        return None
    return container.groups.get(name)


def ensure_group(container, name: str):
    """The group called ``name`` in the container, created (at the end) if missing."""
    group = container.groups.get(name)
    if group is None:
        group = container.groups.new(name)
    return group


def new_fcurve(container, data_path: str, index: int, group=None):
    """Create the F-curve ``data_path[index]`` in the container and put it in ``group``.

    The curve is created without a group argument and then assigned ``fcurve.group = group``:
    that works the same on 4.2 (Action) and 4.4+ (channelbag), where the ``new()`` signatures
    differ. ``group`` must belong to the same container (see ``ensure_group``).

    Raises
    ------
    AnimIOError
        If the curve already exists.
    """
    if container.fcurves.find(data_path, index=index) is not None:
        raise AnimIOError(f"An F-curve for {data_path}[{index}] already exists.")
    fcurve = container.fcurves.new(data_path, index=index)
    if group is not None:
        fcurve.group = group
    return fcurve


def remove_fcurve(container, fcurve) -> None:
    """Remove ``fcurve`` from the container. Do not touch the reference afterwards.

    On 4.4+ this deletes the curve's group if it was the group's last curve.
    """
    container.fcurves.remove(fcurve)


def action_not_editable_reason(action: Optional[bpy.types.Action]) -> Optional[str]:
    """Why the action's curves cannot be changed, as a sentence for a user, or None if they can."""
    if action is None:
        return None
    if action.library is not None:
        return (f"Action '{action.name}' is linked from the library '{action.library.filepath}': "
                "make it local first to change its keys.")
    if not getattr(action, "is_editable", True):
        return (f"Action '{action.name}' belongs to a library override that cannot be edited: "
                "make it local or editable first.")
    return None


def require_editable_action(action: Optional[bpy.types.Action]) -> None:
    """Raise NotEditableError with a clear message unless the action's curves may be changed."""
    reason = action_not_editable_reason(action)
    if reason is not None:
        raise NotEditableError(reason)


def nla_actions(id_data: bpy.types.ID) -> list:
    """The actions of the ID's NLA strips, each once, as (action, slot) pairs (slot None before 4.4).

    The active action is not included. On 4.4+ a strip names the slot it plays.
    """
    animation_data = getattr(id_data, "animation_data", None)
    if animation_data is None:
        return []
    found, seen = [], set()
    for track in animation_data.nla_tracks:
        for strip in track.strips:
            action = strip.action
            if action is None:
                continue
            slot = getattr(strip, "action_slot", None)
            key = (action.name_full, getattr(slot, "identifier", None))
            if key not in seen:
                seen.add(key)
                found.append((action, slot))
    return found


@contextlib.contextmanager
def action_assigned(id_data: bpy.types.ID, action: bpy.types.Action, slot=None):
    """Make `action` (and on 4.4+ its `slot`) the ID's active action for a while, then put back what was.

    Used to read actions that sit in NLA tracks, and unused takes (``takes_of``), with the functions
    that read the active action. Without `slot` (4.4+) the slot naming the ID is taken if there is
    one, else the slot Blender assigns, else the first suitable one; pass a take's slot to be sure.
    Raises NotEditableError when the ID cannot take another action (linked from a library).
    """
    if getattr(id_data, "library", None) is not None:
        raise NotEditableError(f"'{id_data.name}' is linked from a library: its actions cannot be switched here.")
    animation_data = id_data.animation_data or id_data.animation_data_create()
    previous_action = animation_data.action
    previous_slot = getattr(animation_data, "action_slot", None)
    animation_data.action = action
    if uses_slotted_actions(action):
        if slot is None:
            # The slot naming the ID (an unused take's, see takes_of), else the one Blender picked on
            # assignment, else the first suitable one.
            suitable = list(animation_data.action_suitable_slots)
            slot = next((s for s in suitable if _slot_name(s) == id_data.name), None) or \
                animation_data.action_slot or (suitable[0] if suitable else None)
        animation_data.action_slot = slot
    try:
        yield
    finally:
        animation_data.action = previous_action
        if previous_action is not None and uses_slotted_actions(previous_action):
            animation_data.action_slot = previous_slot


def nla_animated_paths(id_data: bpy.types.ID) -> dict:
    """Data paths animated by the actions of the ID's NLA strips, each with the names of those actions.

    The active action is not included. Used to refuse edits that would change what the NLA plays (a
    new rotation mode stops the old mode's curves in every strip).
    """
    paths = {}
    active = action_of(id_data)
    for action, slot in nla_actions(id_data):
        if action == active:
            continue
        if uses_slotted_actions(action):
            container = _channelbag_for_slot(action, slot)
        else:
            container = action
        for fcurve in (container.fcurves if container is not None else ()):
            paths.setdefault(fcurve.data_path, set()).add(action.name)
    return paths


def _same_slot(a, b) -> bool:
    """Whether two action slots (or None, before 4.4) are the same slot of one action."""
    if a is None or b is None:
        return a is None and b is None
    return a.identifier == b.identifier


def active_slot(id_data):
    """The ID's action slot (4.4+), or None (no slot, or 4.2/4.3 where an action has no slots)."""
    animation_data = getattr(id_data, "animation_data", None)
    return None if animation_data is None else getattr(animation_data, "action_slot", None)


def ids_playing(action, slot, id_collection) -> list:
    """The IDs of `id_collection` that play `action` (and on 4.4+ its `slot`), as (id, how) pairs.

    `how` is 'ACTIVE' (the ID's action) or 'NLA' (one of its NLA strips plays it). On 4.2/4.3 an
    action has no slots: every ID that plays it plays all its curves.
    """
    slotted = uses_slotted_actions(action)
    found = []
    for id_data in id_collection:
        animation_data = getattr(id_data, "animation_data", None)
        if animation_data is None:
            continue
        if animation_data.action == action and (not slotted or _same_slot(animation_data.action_slot, slot)):
            found.append((id_data, "ACTIVE"))
            continue
        for track in animation_data.nla_tracks:
            if any(strip.action == action and (not slotted or _same_slot(getattr(strip, "action_slot", None), slot))
                   for strip in track.strips):
                found.append((id_data, "NLA"))
                break
    return found


# --- every take of an ID: the active action, its NLA strips' actions, unused actions naming it ------

TAKE_ACTIVE, TAKE_NLA, TAKE_UNUSED = "ACTIVE", "NLA", "UNUSED"

# The bpy.data collection of each ID type whose slots may name another ID (see _id_named).
_COLLECTION_OF_ID_TYPE = {
    "OBJECT": "objects", "ARMATURE": "armatures", "MESH": "meshes", "KEY": "shape_keys",
    "MATERIAL": "materials", "CAMERA": "cameras", "LIGHT": "lights", "WORLD": "worlds",
    "SCENE": "scenes", "NODETREE": "node_groups",
}


class Take(NamedTuple):
    """One action that an ID plays or was made for (an FBX or glTF take, for example).

    Attributes
    ----------
    action : bpy.types.Action
    slot : bpy.types.ActionSlot or None
        The slot the ID plays (ACTIVE, NLA) or would play (UNUSED); None before 4.4.
    kind : str
        TAKE_ACTIVE (the ID's active action), TAKE_NLA (an action of one of its NLA strips) or
        TAKE_UNUSED (an action nothing uses, a fake user aside, whose slot or curves name the ID).
    """

    action: object
    slot: object
    kind: str


def _animates_any(container, wanted) -> bool:
    if container is None:
        return False
    fcurves = container.fcurves
    # Looked up by path first (rotations have at most 4 channels): a scan of every curve for each target
    # of a rig grows with the rig's square. The scan then finds a curve of any other index.
    if any(fcurves.find(path, index=index) is not None for path in wanted for index in range(_LOOKED_UP_INDICES)):
        return True
    return any(fcurve.data_path in wanted for fcurve in fcurves)


_LOOKED_UP_INDICES = 4


def unused_actions() -> list:
    """The actions of the file that nothing uses (a fake user aside), by name: where takes may wait."""
    return [action for action in sorted(bpy.data.actions, key=lambda a: a.name_full) if _is_unused(action)]


def action_slots(action) -> list:
    """(slot, container of its curves) of each slot of the action (4.4+); before 4.4 [(None, action)]."""
    if not uses_slotted_actions(action):
        return [(None, action)]
    return [(slot, _channelbag_for_slot(action, slot)) for slot in action.slots]


def _is_unused(action) -> bool:
    """Nothing uses the action (no ID assigns it, no NLA strip plays it); a fake user does not count."""
    return action.users - int(action.use_fake_user) == 0


def _slot_name(slot) -> str:
    name = getattr(slot, "name_display", None)
    return name if name is not None else slot.identifier[2:]  # the identifier is a 2-letter type + name


def _id_named(name, id_data):
    """'SELF' when `name` is the ID's name, 'OTHER' when it is another existing ID's of its type, else None."""
    if name == id_data.name:
        return "SELF"
    collection = getattr(bpy.data, _COLLECTION_OF_ID_TYPE.get(id_data.id_type, ""), None)
    if collection is not None and collection.get(name) is not None:
        return "OTHER"
    return None


# Action names that name the ID they were made for: the FBX importer's "<ID>|<take>", and Blender's
# own "<ID>Action" (with a ".001" suffix when the name was taken).
_ACTION_NAMED_FOR = re.compile(r"(?P<fbx>.+?)\|.*|(?P<blender>.+?)Action(\.\d{3})?")


def fbx_take_owner_name(action) -> Optional[str]:
    """The object the FBX importer named the action for ("<object>|<take>"), or None."""
    match = _ACTION_NAMED_FOR.fullmatch(action.name)
    return None if match is None else match.group("fbx")


def _action_names(action, id_data):
    """'SELF', 'OTHER', 'GONE' or None: which ID the action's name says it was made for (see
    _ACTION_NAMED_FOR). 'GONE': the FBX importer's name of an ID of that name that is not in the file
    (deleted since): the take plays on nothing here. Blender's "<ID>Action" names an ID that is gone
    less surely (a name the user typed may end so): None then."""
    match = _ACTION_NAMED_FOR.fullmatch(action.name)
    if match is None:
        return None
    named = _id_named(match.group("fbx") or match.group("blender"), id_data)
    return "GONE" if named is None and match.group("fbx") is not None else named


def _unused_take_slot(action, id_data, wanted):
    """The slot of an unused slotted action that the ID would play, or None.

    A slot qualifies when it is for the ID's type (or not yet for any type), its channelbag has
    curves on the wanted paths, and it does not name another existing ID. The slot naming the ID
    comes first; then a generic one (the FBX importer's "Slot", or one named after an ID that is
    gone), in the action's slot order, unless the action's name says it was made for another ID.
    """
    generic = None
    for slot in action.slots:
        if slot.target_id_type not in (id_data.id_type, "UNSPECIFIED"):
            continue
        owner = _id_named(_slot_name(slot), id_data)
        if owner == "OTHER" or not _animates_any(_channelbag_for_slot(action, slot), wanted):
            continue
        if owner == "SELF":
            return slot
        if generic is None:
            generic = slot
    if generic is not None and _action_names(action, id_data) in ("OTHER", "GONE"):
        return None
    return generic


def _unused_take_fits(action, id_data, wanted) -> bool:
    """Before 4.4: the action's curves are on the wanted paths, it is for the ID's type (or for no
    type yet: the FBX importer leaves id_root unset on the takes it does not assign), and its name
    does not say it was made for another ID."""
    named = _action_names(action, id_data)
    if named in ("OTHER", "GONE") or not _animates_any(action, wanted):
        return False
    # An action named for the ID is the ID's whatever its id_root; only the others have it read (an
    # unset id_root warns on stderr when read).
    return named == "SELF" or action.id_root in ("", id_data.id_type)


def takes_of(id_data: bpy.types.ID, data_paths) -> list:
    """Every take of the ID that has curves on any of `data_paths`, as Take records in a stable order.

    First the active action (TAKE_ACTIVE), then the actions of its NLA strips in track and strip
    order (TAKE_NLA; an action and slot that is also the active one is listed once, as active), then
    the unused actions (TAKE_UNUSED), by name: actions nothing uses (a fake user aside, as importers
    leave the takes they do not assign) that name the ID. On 4.4+ such an action names the ID by a
    slot for the ID's type, with curves on the paths, whose name is the ID's (preferred), or by a
    generic slot (the FBX importer names them "Slot") that no other existing ID is named after.
    Before 4.4 it names the ID by its curves on the paths and an id_root of the ID's type (or unset).
    A generic slot or a 4.2 action whose name says it was made for another existing ID (the FBX
    importer's "<object>|<take>", Blender's "<object>Action") is not the ID's, nor is one the FBX
    importer named for an object that is not in the file (deleted since); one whose name names no ID is
    listed for every ID with those paths, as nothing tells them apart (an edit leaves such a take alone
    where it is a take of several objects: ``animio.takes_in_file``).

    To read or edit an UNUSED take, assign it for a while: ``action_assigned(id_data, take.action,
    take.slot)`` (pass the slot: on 4.4+ it is the one this function chose).

    Parameters
    ----------
    id_data : bpy.types.ID
        An object, for example; for a pose bone pass its armature object and the bone's paths.
    data_paths : iterable of str
        F-curve data paths, e.g. ``["rotation_euler", 'pose.bones["Arm"].rotation_quaternion']``.

    Returns
    -------
    list of Take
    """
    wanted = set(data_paths)
    takes, seen = [], set()
    active = action_of(id_data)
    if active is not None:
        slot = getattr(id_data.animation_data, "action_slot", None)
        if _animates_any(channel_container(id_data), wanted):
            takes.append(Take(active, slot, TAKE_ACTIVE))
        seen.add((active.name_full, getattr(slot, "identifier", None)))
    for action, slot in nla_actions(id_data):
        key = (action.name_full, getattr(slot, "identifier", None))
        if key in seen:
            continue
        seen.add(key)
        container = _channelbag_for_slot(action, slot) if uses_slotted_actions(action) else action
        if _animates_any(container, wanted):
            takes.append(Take(action, slot, TAKE_NLA))
    for action in unused_actions():
        if uses_slotted_actions(action):
            slot = _unused_take_slot(action, id_data, wanted)
            if slot is not None:
                takes.append(Take(action, slot, TAKE_UNUSED))
        elif _unused_take_fits(action, id_data, wanted):
            takes.append(Take(action, None, TAKE_UNUSED))
    return takes
