# SPDX-License-Identifier: GPL-3.0-or-later
"""The targets a command works on (the file's rotation animation, narrowed by --objects / --bones), the
ones whose Python drivers are not run, and the report keys that say which rotation an entry is about.

A target and a result are told apart by their names, ``(object name, bone name)`` (``.names``), never
by their label: armature "Rig" with bone "A / B" and armature "Rig / A" with bone "B" share a label.
"""

import fnmatch

PYTHON_DRIVER_REASON = "its rotation is driven by a Python expression, not run in files from others: not measured"


def select_targets(objects_glob=None, bones_glob=None):
    """Every target with rotation animation in the open file (in any take: an object animated by NLA
    strips alone is one), narrowed by name patterns."""
    import bpy

    from .. import animio

    return [target for target in animio.targets_with_rotation_animation(bpy.data.objects, every_take=True)
            if name_matches(target, objects_glob, bones_glob)]


def name_matches(target, objects_glob, bones_glob):
    if objects_glob and not fnmatch.fnmatchcase(target.owner.name, objects_glob):
        return False
    if bones_glob and not (target.bone_name is not None and fnmatch.fnmatchcase(target.bone_name, bones_glob)):
        return False
    return True


def python_driven(targets):
    """The names (object, bone) of the targets whose rotation has a driver that needs Python (scripts
    are off)."""
    from .. import animio

    names = set()
    for target in targets:
        animation_data = target.owner.animation_data
        if animation_data is None or not len(animation_data.drivers):
            continue
        paths = {target.data_path(prop) for prop in animio.ROTATION_PROPERTIES}
        if any(fcurve.data_path in paths and _needs_python(fcurve.driver) for fcurve in animation_data.drivers):
            names.add(target.names)
    return names


def _needs_python(driver):
    return driver.type == "SCRIPTED" and not getattr(driver, "is_simple_expression", False)


def target_identity(target):
    """The report keys that say which rotation an entry is about."""
    from .. import animio

    action = animio.action_compat.action_of(target.owner)
    return {"object": target.owner.name, "bone": target.bone_name,
            "action": action.name if action is not None else None}


def identities(targets):
    """(object, bone) names -> the report keys of each of `targets` (``target_identity``)."""
    return {target.names: target_identity(target) for target in targets}


def identity_of(item, identities):
    """The report keys that say which rotation a result is about: a target that plays the same curves
    as a selected one may be in the results unselected (the action the one it shares)."""
    if item.names in identities:
        return dict(identities[item.names])
    shared = identities.get(item.shares_with_names) or {}
    return {"object": item.object_name, "bone": item.bone_name, "action": shared.get("action")}
