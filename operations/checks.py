"""What the library operations share before they touch anything: may a target be edited, and which
targets share their curves. Problems are ``report.Message``'s: a sentence for the user with its code."""

from typing import Optional

from .. import animio
from ..curvemath import keyplan
from .report import Code, Message, TakeLeftAlone

#: Why the other takes of the targets were left alone by an edit of the active actions only.
OTHER_TAKES_REASON = "other takes of the targets: turn on All Takes (--all-actions) to do them too"


def not_keyed_problem(info) -> Message:
    """Why a target without rotation keys (``animio.inspect_rotation``'s `info`) has nothing to work on:
    another mode's curves are keyed, its rotation curves have no keys, or it has none."""
    if info.animated_properties:
        return Message(Code.NOT_KEYED, f"its rotation mode is {info.mode} but only "
                       f"{', '.join(info.animated_properties)} is keyed: set the mode the curves were made for")
    empty = info.empty_curves
    if empty:
        one = len(empty) == 1
        return Message(Code.NOT_KEYED, f"its rotation curve{'' if one else 's'} {', '.join(empty)} "
                       f"{'has' if one else 'have'} no keys: delete the empty curve{'' if one else 's'} "
                       f"(Graph Editor: select, X), or key {'it' if one else 'them'}")
    target = info.target
    if animio.action_compat.takes_of(target.owner, [target.data_path(p) for p in animio.ROTATION_PROPERTIES]):
        return Message(Code.NOT_KEYED, ONLY_IN_OTHER_TAKES)
    return Message(Code.NOT_KEYED, "no rotation keys")


#: Why a target whose rotation is keyed only outside its active action (NLA strips, unused takes) is not
#: edited or analysed in a pass of the active actions.
ONLY_IN_OTHER_TAKES = ("its rotation is keyed only in other takes (NLA strips' or unused actions), not in its "
                       "active action: include every take (All Takes, --all-actions) or make that take active")


def mode_animated_problem(target) -> Optional[Message]:
    """Why a target whose ``rotation_mode`` is animated can be neither edited nor measured, or None."""
    animated_by = animio.rotation_mode_animation(target)
    if animated_by is None:
        return None
    return Message(Code.MODE_ANIMATED, f"its rotation mode is animated ({animated_by}): Blender plays the curves "
                   "of another mode at some frames, which no edit of one mode can keep; remove that curve (set "
                   "the mode the motion should have) or bake the motion into one mode first")


def edit_problem(target, new_mode: Optional[str] = None, nla_converted_too=False, keys=None) -> Optional[Message]:
    """Why `target`'s rotation curves cannot be edited (a sentence for the user, with its code), or None.

    Bad keys (``animio.bad_keys``: NaN or infinite values, frames or handles; keys out of time order
    or repeated) get a sentence that names the curve, the key, its frame and the fix; keys spread
    over more frames than one run samples (``keyplan.frame_range_problem``) are refused too.

    Parameters
    ----------
    target : animio.RotationTarget
    new_mode : str, optional
        The rotation mode the edit would set (conversion). A target already in it is not edited, and
        a mode change is refused where NLA strips animate the rotation too (it would stop them),
        unless `nla_converted_too` says the caller converts the strips' actions as well.
    keys : animio.RotationKeys, optional
        The target's keys, when the caller has read them already.
    """
    mode_animated = mode_animated_problem(target)
    if mode_animated is not None:
        return mode_animated
    info = animio.inspect_rotation(target, keys)
    if not info.is_keyed:
        return not_keyed_problem(info)
    if info.mode == new_mode:
        return already_problem(new_mode)
    if not info.editable:
        return Message(Code.NOT_EDITABLE, info.not_editable_reason or "its action cannot be edited")
    if not target.is_editable:
        return LINKED
    if info.driven_channels:
        return Message(Code.DRIVEN, "its rotation is driven by a driver (drivers override keys)")
    if info.bad_keys is not None:
        return Message(Code.BAD_KEYS, info.bad_keys)
    if info.key_frame_range:
        span = keyplan.frame_range_problem(*info.key_frame_range, what="its keys", plural=True)
        if span is not None:
            return Message(Code.BAD_KEYS, span)
    if info.channels_with_modifiers:
        return Message(Code.MODIFIERS, "its rotation curves have F-curve modifiers: apply or remove them first")
    if new_mode is not None and not nla_converted_too:
        nla = animio.action_compat.nla_animated_paths(target.owner)
        in_strips = sorted({name for prop in animio.ROTATION_PROPERTIES
                            for name in nla.get(target.data_path(prop), ())})
        if in_strips:
            return Message(Code.NLA, f"NLA strips also animate its rotation ({', '.join(in_strips)}): a new "
                           "rotation mode would stop them; bake the NLA into one action first")
    return None


LINKED = Message(Code.NOT_EDITABLE, "it is linked from a library")
MUTED = Message(Code.MUTED, "some of its rotation curves are muted: unmute them first")


def already_problem(mode) -> Message:
    """A conversion's target already in the mode it would be converted to."""
    return Message(Code.ALREADY_IN_MODE, f"already {mode}")


def touched_properties(target, new_mode: Optional[str] = None) -> set:
    """The rotation properties whose curves an edit of `target` writes or removes: its own mode's, or
    for a conversion (`new_mode`) all three (the new mode's are written, the others removed)."""
    if new_mode is not None:
        return set(animio.ROTATION_PROPERTIES)
    return {animio.rotation_property(target.rotation_mode)}


def curve_players(target, new_mode: Optional[str] = None) -> tuple:
    """The other targets whose motion an edit of `target`'s curves changes: (followers, conflicts).

    Followers play the same curves in the same rotation mode: they play the same motion, so the edit
    changes them as it changes the target (a conversion sets their mode too). Conflicts play curves the
    edit rewrites or removes in another mode (or, for a conversion, are linked and cannot take the new
    mode): the edit cannot keep their motion.
    """
    touched = touched_properties(target, new_mode)
    new_property = None if new_mode is None else animio.rotation_property(new_mode)
    followers, conflicts = [], []
    for player, _how in animio.players_of_curves(target):
        mode = player.rotation_mode
        prop = animio.rotation_property(mode)
        if prop not in touched:
            continue
        # The player's curves are the target's (one action and slot), with the player's mode.
        plays_curves = any(fcurve is not None for fcurve in animio.rotation_fcurves(target, mode))
        if not plays_curves and prop != new_property:
            continue  # it plays none of these curves, before or after
        if mode == target.rotation_mode and (new_mode is None or player.is_editable):
            followers.append(player)
        else:
            conflicts.append(player)
    return followers, conflicts


def _sharing_problem(target, conflicts) -> Message:
    names = ", ".join(f"{player.label} ({player.rotation_mode})" for player in conflicts[:3])
    if len(conflicts) > 3:
        names += f" and {len(conflicts) - 3} more"
    return Message(Code.SHARED_CURVES, f"its action is also played by {names}, whose motion this would change: "
                   f"give {target.owner.name} its own copy of the action first (Object > Relations > Make Single "
                   "User > Object Animation)")


def nla_mixing_problem(targets, new_mode: Optional[str] = None) -> Optional[Message]:
    """Why an edit of these targets' curves cannot keep what their NLA stacks play, or None.

    Where a strip or the active action blends other than REPLACE, at an influence below 1 or with a
    blend in or out, Blender mixes the stored values of several actions channel by channel: the mix
    depends on the rotation mode and on each value's sign and turns, not only on the rotations.
    """
    for target in targets:
        paths = [target.data_path(prop) for prop in touched_properties(target, new_mode)]
        mixing = animio.nla_mixing(target.owner, paths)
        if mixing:
            return Message(Code.NLA, f"the NLA of {target.owner.name} mixes its rotation with other actions "
                           f"({'; '.join(mixing[:2])}): editing one action cannot keep the mix; bake the NLA into "
                           "one action first (Object > Animation > Bake Action) or make those strips REPLACE at "
                           "full influence")
    return None


def shared_curves_key(target):
    """Targets whose rotation curves are the same curves (a shared action and slot) share this key."""
    container = animio.action_compat.channel_container(target.owner)
    return (None if container is None else container.as_pointer(), target.path_prefix)


def screen(targets, problem_of, new_mode: Optional[str] = None):
    """Check every target before anything is written, and group the targets that share their curves.

    An edit applies to every target that plays the edited curves, or to none: other objects (or
    bones of the same name) that play the same action and slot in the same mode join the group even
    when they were not asked for (a warning names them); where one plays them in another mode, or
    an NLA stack mixes them with other actions, the whole group is refused with the reason.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
    problem_of : callable(target) -> report.Message or None
        Why a target cannot be edited (for example :func:`edit_problem`).
    new_mode : str, optional
        The rotation mode a conversion sets (it rewrites or removes the curves of every mode).

    Returns
    -------
    groups : list of lists of targets
        One list per set of curves, in order: the first target is the one to edit, the others play
        its curves (an action shared by several IDs).
    refused : list of (target, reason)
    warnings : list of report.Message
        What the user should hear about even in a long list: refusals because of drivers (code DRIVEN),
        sharers that were included without being asked for (code SHARER_INCLUDED), each with its label.
    """
    groups, refused, warnings = {}, [], []
    targets = list(targets)
    for target in targets:
        problem = problem_of(target)
        if problem is not None:
            refused.append((target, problem))
            if problem.code is Code.DRIVEN:
                warnings.append(Message.about(target, Code.DRIVEN, f"{target.label} skipped: {problem}"))
            continue
        groups.setdefault(shared_curves_key(target), []).append(target)
    asked = set(targets)
    screened = []
    for group in groups.values():
        followers, conflicts = curve_players(group[0], new_mode)
        problem = _sharing_problem(group[0], conflicts) if conflicts else None
        members = group + [player for player in followers if player not in group]
        if problem is None:
            problem = nla_mixing_problem(members, new_mode)
        if problem is not None:
            refused.extend((target, problem) for target in group)
            continue
        for player in members[1:]:
            warnings.append(Message.about(player, Code.SHARER_INCLUDED,
                                          f"{player.label} plays the same curves as {group[0].label}: changed "
                                          "with it" + ("" if player in asked else " (it was not selected)")))
        screened.append(members)
    return screened, refused, warnings


def take_key(action, slot) -> tuple:
    """What identifies a take: the action and (4.4+) its slot."""
    return action.name_full, getattr(slot, "identifier", None)


def ambiguous_takes(file_takes) -> dict:
    """take_key -> TakeLeftAlone of each unused take that is a take of several objects (``animio.
    takes_in_file``): nothing tells whose it is, so no edit of one of them may change it."""
    found = {}
    for key, owners in file_takes.owners.items():
        if len(owners) > 1:
            names = ", ".join(owner.name for owner in owners[:3]) + (f" and {len(owners) - 3} more"
                                                                     if len(owners) > 3 else "")
            found[key] = TakeLeftAlone(key[0], f"unused takes that could be {names}'s: nothing tells whose; rename "
                                       "each \"<object>|<take>\" for the object it is for")
    return found


def takes_left_alone(targets, all_takes: bool, file_takes=None) -> list:
    """The takes an edit of `targets` leaves alone although they hold rotation curves: with `all_takes`
    off, the targets' other takes (``animio.action_compat.takes_of``); with it on, those that could be
    several objects' (:func:`ambiguous_takes`) and the file's takes of no object (`file_takes`, an
    ``animio.TakesInFile``). Each action once."""
    left = {}
    if not all_takes:
        paths_of = {}
        for target in targets:
            paths_of.setdefault(target.owner, []).extend(target.data_path(p) for p in animio.ROTATION_PROPERTIES)
        for owner, paths in paths_of.items():
            for take in animio.action_compat.takes_of(owner, paths):
                if take.kind != animio.action_compat.TAKE_ACTIVE:
                    left.setdefault(take.action.name_full, TakeLeftAlone(take.action.name_full, OTHER_TAKES_REASON))
        return list(left.values())
    owners = {target.owner for target in targets}
    for key, take in ambiguous_takes(file_takes).items():
        if any(owner in owners for owner in file_takes.owners[key]):
            left.setdefault(key[0], take)
    for action, reason in file_takes.orphans:
        left.setdefault(action.name_full, TakeLeftAlone(action.name_full, reason))
    return list(left.values())
