"""What the library operations share before they touch anything: may a target be edited, which targets
share their curves, and the wording of their reports."""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import animio
from ..curvemath import keyplan


def edit_problem(target, new_mode: Optional[str] = None, nla_converted_too=False, keys=None) -> Optional[str]:
    """Why `target`'s rotation curves cannot be edited, in a sentence for the user, or None.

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
    info = animio.inspect_rotation(target, keys)
    if not info.is_keyed:
        if info.animated_properties:
            return (f"its rotation mode is {info.mode} but only "
                    f"{', '.join(info.animated_properties)} is keyed: set the mode the curves were made for")
        return "no rotation keys"
    if info.mode == new_mode:
        return f"already {new_mode}"
    if not info.editable:
        return info.not_editable_reason or "its action cannot be edited"
    if not target.is_editable:
        return "it is linked from a library"
    if info.driven_channels:
        return "its rotation is driven by a driver (drivers override keys)"
    if info.bad_keys is not None:
        return info.bad_keys
    if info.key_frame_range:
        span = keyplan.frame_range_problem(*info.key_frame_range, what="its keys", plural=True)
        if span is not None:
            return span
    if info.channels_with_modifiers:
        return "its rotation curves have F-curve modifiers: apply or remove them first"
    if new_mode is not None and not nla_converted_too:
        nla = animio.action_compat.nla_animated_paths(target.owner)
        in_strips = sorted({name for prop in animio.ROTATION_PROPERTIES
                            for name in nla.get(target.data_path(prop), ())})
        if in_strips:
            return (f"NLA strips also animate its rotation ({', '.join(in_strips)}): a new rotation mode "
                    "would stop them; bake the NLA into one action first")
    return None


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


def _sharing_problem(target, conflicts) -> str:
    names = ", ".join(f"{player.label} ({player.rotation_mode})" for player in conflicts[:3])
    if len(conflicts) > 3:
        names += f" and {len(conflicts) - 3} more"
    return (f"its action is also played by {names}, whose motion this would change: give "
            f"{target.owner.name} its own copy of the action first (Object > Relations > Make Single User > "
            "Object Animation)")


def nla_mixing_problem(targets, new_mode: Optional[str] = None) -> Optional[str]:
    """Why an edit of these targets' curves cannot keep what their NLA stacks play, or None.

    Where a strip or the active action blends other than REPLACE, at an influence below 1 or with a
    blend in or out, Blender mixes the stored values of several actions channel by channel: the mix
    depends on the rotation mode and on each value's sign and turns, not only on the rotations.
    """
    for target in targets:
        paths = [target.data_path(prop) for prop in touched_properties(target, new_mode)]
        mixing = animio.nla_mixing(target.owner, paths)
        if mixing:
            return (f"the NLA of {target.owner.name} mixes its rotation with other actions ({'; '.join(mixing[:2])}): "
                    "editing one action cannot keep the mix; bake the NLA into one action first (Object > "
                    "Animation > Bake Action) or make those strips REPLACE at full influence")
    return None


def shared_curves_key(target):
    """Targets whose rotation curves are the same curves (a shared action and slot) share this key."""
    container = animio.action_compat.channel_container(target.owner)
    return (None if container is None else container.as_pointer(), target.path_prefix)


def degrees_up(value, digits=3) -> str:
    """An angle for a message, rounded up (never below the value) to `digits` significant digits."""
    if not value > 0 or not np.isfinite(value):
        return f"{value:g}"
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return f"{np.ceil(value / scale - 1e-9) * scale:.{digits}g}"


@dataclass
class KeyedOutcome:
    """What an edit that rewrites a target's keys did to it (simplify, the visual bake).

    Attributes
    ----------
    label, mode : str
        The target and its rotation mode.
    status : str
        What happened ('SKIPPED' with a `reason`; the other statuses are the edit's).
    keys_after : int
        Keyed frames after.
    worst_deviation_deg : float
        Largest angle between the rotation before and after, measured (the edit says where).
    worst_frame : float or None
    """

    label: str
    mode: str = ""
    status: str = ""
    reason: str = ""
    keys_after: int = 0
    worst_deviation_deg: float = 0.0
    worst_frame: Optional[float] = None


class ResultsByStatus:
    """For a report dataclass with ``results`` whose items have a ``status``: its results by status."""

    def of_status(self, status) -> list:
        return [result for result in self.results if result.status == status]

    skipped = property(lambda self: self.of_status("SKIPPED"), doc="The results of the targets left alone.")
    unchanged = property(lambda self: self.of_status("UNCHANGED"), doc="The results with nothing to do.")


def plural(count, singular, plural_form=None):
    """'1 key', '3 keys', '2 Euler discontinuities'."""
    return f"{count} {singular if count == 1 else (plural_form or singular + 's')}"


def some_names(results, limit=3):
    """The labels of the first few results, 'and N more' for the rest."""
    names = [result.label for result in results[:limit]]
    more = len(results) - limit
    return ", ".join(names) + (f" and {more} more" if more > 0 else "")


def screen(targets, problem_of, new_mode: Optional[str] = None):
    """Check every target before anything is written, and group the targets that share their curves.

    An edit applies to every target that plays the edited curves, or to none: other objects (or
    bones of the same name) that play the same action and slot in the same mode join the group even
    when they were not asked for (a warning names them); where one plays them in another mode, or
    an NLA stack mixes them with other actions, the whole group is refused with the reason.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
    problem_of : callable(target) -> str or None
        Why a target cannot be edited (for example :func:`edit_problem`).
    new_mode : str, optional
        The rotation mode a conversion sets (it rewrites or removes the curves of every mode).

    Returns
    -------
    groups : list of lists of targets
        One list per set of curves, in order: the first target is the one to edit, the others play
        its curves (an action shared by several IDs).
    refused : list of (target, reason)
    warnings : list of str
        What the user should hear about even in a long list: refusals because of drivers, sharers that
        were included without being asked for.
    """
    groups, refused, warnings = {}, [], []
    targets = list(targets)
    for target in targets:
        problem = problem_of(target)
        if problem is not None:
            refused.append((target, problem))
            if "driver" in problem:
                warnings.append(f"{target.label} skipped: {problem}")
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
            warnings.append(f"{player.label} plays the same curves as {group[0].label}: changed with it"
                            + ("" if player in asked else " (it was not selected)"))
        screened.append(members)
    return screened, refused, warnings
