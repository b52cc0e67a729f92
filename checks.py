"""What the library operations share before they touch anything: may a target be edited, which targets
share their curves, and the wording of their reports."""

from typing import Optional

from . import animio, keyplan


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


def shared_curves_key(target):
    """Targets whose rotation curves are the same curves (a shared action and slot) share this key."""
    container = animio.action_compat.channel_container(target.owner)
    return (None if container is None else container.as_pointer(), target.path_prefix)


def plural(count, singular, plural_form=None):
    """'1 key', '3 keys', '2 Euler discontinuities'."""
    return f"{count} {singular if count == 1 else (plural_form or singular + 's')}"


def some_names(results, limit=3):
    """The labels of the first few results, 'and N more' for the rest."""
    names = [result.label for result in results[:limit]]
    more = len(results) - limit
    return ", ".join(names) + (f" and {more} more" if more > 0 else "")


def screen(targets, problem_of):
    """Check every target before anything is written, and group the targets that share their curves.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
    problem_of : callable(target) -> str or None
        Why a target cannot be edited (for example :func:`edit_problem`).

    Returns
    -------
    groups : list of lists of targets
        One list per set of curves, in order: the first target is the one to edit, the others share
        its curves (an action shared by several objects without slots).
    refused : list of (target, reason)
    warnings : list of str
        Refusals the user should hear about even in a long list (drivers override keys).
    """
    groups, refused, warnings = {}, [], []
    for target in targets:
        problem = problem_of(target)
        if problem is not None:
            refused.append((target, problem))
            if "driver" in problem:
                warnings.append(f"{target.label} skipped: {problem}")
            continue
        groups.setdefault(shared_curves_key(target), []).append(target)
    return list(groups.values()), refused, warnings
