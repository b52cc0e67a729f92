"""Write a target's rotation as F-curves, in bulk, without disturbing any other curve.

Everything is validated before the first change: a linked or non-editable action, malformed keys
or an unknown mode raise an ``AnimIOError`` subclass and leave the file as it was.

Order of the work, and why:

1. the curves of the mode being written are created (in the group the target's rotation curves
   already use, or the conventional one) or, when they exist, have their keys replaced in place,
   keeping the curve's group, colour, modifiers, extrapolation and flags;
2. only then are the rotation curves of the other properties removed: on 4.4+ a group that
   becomes empty is deleted at once, so removing first would lose the group's place and colour;
3. ``rotation_mode`` is set only when asked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import action_compat
from .curve_eval import CurveKeys, EASING_VALUES, HANDLE_TYPE_VALUES, INTERPOLATION_VALUES
from .errors import InvalidKeysError, NotEditableError
from .targets import ROTATION_PROPERTIES, RotationTarget, channel_count, rotation_property

__all__ = ["WriteResult", "write_rotation", "write_rotation_channels", "keys_from_arrays"]


@dataclass(frozen=True)
class WriteResult:
    """What a write did, for the operator's report.

    Attributes
    ----------
    curves_created, curves_rewritten, curves_removed, keys_written : int
    stored : tuple of (CurveKeys or None)
        Per component, the keys of the written curve as Blender now holds them for evaluation
        (float32-rounded positions, the handles Blender kept or computed, the curve's extrapolation);
        None for a component that was not written. ``RotationSource(..., known_keys=stored)``
        evaluates the new curves from these without reading them back.
    """

    curves_created: int
    curves_rewritten: int
    curves_removed: int
    keys_written: int
    stored: tuple = ()


def keys_from_arrays(frames, values, interpolation="BEZIER") -> CurveKeys:
    """Keys for one channel from plain arrays, for ``write_rotation_channels``.

    Handles are left to Blender (AUTO_CLAMPED, computed by ``FCurve.update()``).

    Parameters
    ----------
    frames, values : array_like, shape (K,)
    interpolation : str or array_like of int, shape (K,)
        One interpolation name for all keys, or ``INTERPOLATION_VALUES`` per key.
    """
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    if frames.shape != values.shape:
        raise InvalidKeysError(f"{frames.shape[0]} frames but {values.shape[0]} values were given.")
    if isinstance(interpolation, str):
        interpolation = np.full(frames.shape[0], _interpolation_value(interpolation), dtype=np.int32)
    return CurveKeys(np.column_stack([frames, values]), None, None,
                     np.asarray(interpolation, dtype=np.int32))


def write_rotation(target: RotationTarget, mode: str, frames, values, *,
                   interpolation="BEZIER", set_mode: bool = False,
                   remove_other_modes: bool = True) -> WriteResult:
    """Key every component of the target's rotation in ``mode`` on the same frames.

    Parameters
    ----------
    target : RotationTarget
    mode : str
        'QUATERNION', 'AXIS_ANGLE' or an Euler order.
    frames : array_like, shape (N,)
        Strictly increasing.
    values : array_like, shape (N, 4) or (N, 3)
        (w, x, y, z), (angle, x, y, z) or Euler (x, y, z) radians, as stored by Blender.
    interpolation : str or array_like of int, shape (N,)
    set_mode : bool
        Also set the target's ``rotation_mode`` to ``mode``.
    remove_other_modes : bool
        Remove the target's rotation curves of the other rotation properties.
    """
    values = np.asarray(values, dtype=np.float64)
    count = channel_count(_checked_mode(mode))
    if values.ndim != 2 or values.shape[1] != count:
        raise InvalidKeysError(
            f"{mode} rotations need values of shape (N, {count}); got shape {values.shape}.")
    channels = [keys_from_arrays(frames, values[:, i], interpolation) for i in range(count)]
    return write_rotation_channels(target, mode, channels, set_mode=set_mode,
                                   remove_other_modes=remove_other_modes)


def write_rotation_channels(target: RotationTarget, mode: str,
                            channels: Sequence[Optional[CurveKeys]], *, set_mode: bool = False,
                            remove_other_modes: bool = True) -> WriteResult:
    """Write the keys of each component of the target's rotation in ``mode``.

    Parameters
    ----------
    target : RotationTarget
    mode : str
    channels : sequence of CurveKeys or None, length 3 (Euler) or 4
        The keys of each component; channels may be keyed on different frames. None leaves that
        component's existing curve (if any) as it is. Of each ``CurveKeys`` only ``co`` (K, 2) is
        required; ``interpolation``, ``easing``, handle types (then handle positions) and
        ``selected`` are written when given, and ``linear_extrapolation`` is not written. Handles of
        AUTO, AUTO_CLAMPED and VECTOR keys are computed by Blender (``FCurve.update()``).
    set_mode : bool
        Also set the target's ``rotation_mode``.
    remove_other_modes : bool
        Remove the rotation curves of the other rotation properties after the new ones exist.

    Returns
    -------
    WriteResult

    Raises
    ------
    NotEditableError
        The action (or the object, for a mode change or a new action) is linked or not editable.
    InvalidKeysError
        Wrong channel count, shapes, NaN or infinite keys, frames not strictly increasing.
    """
    prop = rotation_property(_checked_mode(mode))
    count = channel_count(prop)
    channels = list(channels)
    if len(channels) != count:
        raise InvalidKeysError(f"{mode} rotations have {count} channels; {len(channels)} were given.")
    for index, keys in enumerate(channels):
        if keys is not None:
            _validate_keys(keys, f"{target.label}: {prop}[{index}]")
    _validate_editable(target, set_mode)

    container = action_compat.ensure_channel_container(target.owner)
    data_path = target.data_path(prop)
    group = None  # looked up when a curve has to be created
    created = rewritten = keys_written = 0
    stored = [None] * count
    for index, keys in enumerate(channels):
        if keys is None:
            continue
        fcurve = action_compat.find_fcurve(container, data_path, index)
        if fcurve is None:
            if group is None:
                group = _group_for_new_curves(target, container)
            fcurve = action_compat.new_fcurve(container, data_path, index, group)
            created += 1
        else:
            fcurve.keyframe_points.clear()
            rewritten += 1
        stored[index] = _fill_keys(fcurve, keys)
        keys_written += keys.key_count

    removed = 0
    if remove_other_modes:
        for other in ROTATION_PROPERTIES:
            if other == prop:
                continue
            other_path = target.data_path(other)
            for index in range(channel_count(other)):
                fcurve = action_compat.find_fcurve(container, other_path, index)
                if fcurve is not None:
                    action_compat.remove_fcurve(container, fcurve)
                    removed += 1
            del fcurve  # a removed FCurve reads garbage on 4.5+; keep no reference

    if set_mode:
        target.set_rotation_mode(mode)
    return WriteResult(created, rewritten, removed, keys_written, tuple(stored))


def _checked_mode(mode: str) -> str:
    try:
        rotation_property(mode)
    except ValueError as error:
        raise InvalidKeysError(str(error)) from None
    return mode


def _interpolation_value(name: str) -> int:
    try:
        return INTERPOLATION_VALUES[name]
    except KeyError:
        raise InvalidKeysError(
            f"Unknown interpolation {name!r}; expected one of {', '.join(INTERPOLATION_VALUES)}.") from None


def _validate_keys(keys: CurveKeys, where: str) -> None:
    co = np.asarray(keys.co)
    if co.ndim != 2 or co.shape[1] != 2:
        raise InvalidKeysError(f"{where}: keys need (frame, value) pairs of shape (K, 2); got {co.shape}.")
    k = co.shape[0]
    if not np.isfinite(co).all():
        bad = int(np.count_nonzero(~np.isfinite(co).all(axis=1)))
        raise InvalidKeysError(f"{where}: {bad} of {k} keys have a NaN or infinite frame or value.")
    if k > 1:
        frames = co[:, 0]
        if not (frames[1:] > frames[:-1]).all():
            raise InvalidKeysError(f"{where}: key frames must be strictly increasing.")
    checked = []  # an array shared by fields with one rule (a type array for both handles): checked once
    for name, allowed in _PER_KEY_ALLOWED:
        array = getattr(keys, name)
        if array is None or any(array is done and allowed == rule for done, rule in checked):
            continue
        array = np.asarray(array)
        if array.shape != (k,):
            raise InvalidKeysError(f"{where}: {name} needs shape ({k},); got {array.shape}.")
        if allowed is not None and not _only_allowed(array, allowed):
            raise InvalidKeysError(f"{where}: {name} holds values outside {sorted(allowed)}.")
        checked.append((getattr(keys, name), allowed))
    for name in ("handle_left", "handle_right"):
        array = getattr(keys, name)
        if array is None or array is keys.co:  # handles at the keys: checked as the keys were
            continue
        array = np.asarray(array)
        if array.shape != (k, 2) or not np.isfinite(array).all():
            raise InvalidKeysError(f"{where}: {name} needs finite values of shape ({k}, 2).")


_PER_KEY_ALLOWED = (
    ("interpolation", frozenset(INTERPOLATION_VALUES.values())),
    ("handle_left_type", frozenset(HANDLE_TYPE_VALUES.values())),
    ("handle_right_type", frozenset(HANDLE_TYPE_VALUES.values())),
    ("easing", frozenset(EASING_VALUES.values())),
    ("selected", None),
)
_ALLOWED_TABLES = {}


def _only_allowed(array: np.ndarray, allowed: frozenset) -> bool:
    """Whether every value of `array` is in `allowed` (small non-negative integers)."""
    if array.size == 0:
        return True
    if array.dtype.kind not in "iu":  # floats, bools, objects: compare the values themselves
        return set(np.unique(array).tolist()) <= allowed
    first = array.flat[0]
    if (array == first).all():  # the usual case: one interpolation or handle type for every key
        return int(first) in allowed
    table = _ALLOWED_TABLES.get(allowed)
    if table is None:
        table = _ALLOWED_TABLES[allowed] = np.zeros(max(allowed) + 1, dtype=bool)
        table[sorted(allowed)] = True
    low, high = int(array.min()), int(array.max())
    if low < 0 or high >= table.shape[0]:
        return False
    return bool(table[array].all())


def _validate_editable(target: RotationTarget, set_mode: bool) -> None:
    action = action_compat.action_of(target.owner)
    action_compat.require_editable_action(action)
    if (set_mode or action is None) and not target.is_editable:
        raise NotEditableError(
            f"'{target.owner.name}' is linked from a library: its rotation cannot be changed here.")


def _group_for_new_curves(target: RotationTarget, container):
    """The group the target's rotation curves already use, else the conventional one."""
    for prop in ROTATION_PROPERTIES:
        data_path = target.data_path(prop)
        for index in range(channel_count(prop)):
            fcurve = action_compat.find_fcurve(container, data_path, index)
            if fcurve is not None and fcurve.group is not None:
                return fcurve.group
    return action_compat.ensure_group(container, target.group_name)


def _set(points, attribute: str, array, dtype=np.float32) -> None:
    # float32 buffers of the exact length: the fast path of foreach_set.
    points.foreach_set(attribute, np.ascontiguousarray(array, dtype=dtype).reshape(-1))


# What keyframe_points.add() gives new keys whatever the preferences (ED_keyframes_add, 4.2 to 5.3).
_NEW_KEY_HANDLE_TYPE = HANDLE_TYPE_VALUES["AUTO_CLAMPED"]
_NEW_KEY_INTERPOLATION = INTERPOLATION_VALUES["BEZIER"]
# Handle types that Blender keeps where they are written (update() re-aligns an ALIGNED pair when it
# runs, which a pair written collinear survives; curves with only these handles are not updated).
_KEPT_HANDLE_TYPES = (HANDLE_TYPE_VALUES["FREE"], HANDLE_TYPE_VALUES["ALIGNED"])


def _float32(array) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=np.float32)


def _fill_keys(fcurve, keys: CurveKeys) -> CurveKeys:
    """Add the keys to an empty curve in bulk; returns them as Blender now holds them for evaluation.

    A curve whose every handle is given, with a type Blender keeps where it is written (FREE or
    ALIGNED), is stored as written, float32-rounded: it needs no ``FCurve.update()`` (the keys are
    validated strictly increasing, so there is nothing to sort; each handle's time is kept on its
    side of the key here, as update() would; adding keys tags the animation for re-evaluation). Any
    other curve gets update(), which computes its auto and vector handles, and those are read back.
    """
    points = fcurve.keyframe_points
    count = keys.key_count
    points.add(count)
    co = _float32(keys.co)
    points.foreach_set("co", co.reshape(-1))
    interpolation = keys.interpolation
    if interpolation is None:
        interpolation = np.full(count, _NEW_KEY_INTERPOLATION, dtype=np.int32)
    else:
        interpolation = np.ascontiguousarray(interpolation, dtype=np.int32)
        if not (interpolation == _NEW_KEY_INTERPOLATION).all():
            points.foreach_set("interpolation", interpolation)
    if keys.easing is not None:
        _set(points, "easing", keys.easing, np.int32)
    # Types before positions: update() keeps FREE/ALIGNED handles and recomputes the auto ones.
    explicit = keys.handle_left is not None and keys.handle_right is not None
    seen = {}  # one array for both sides (the usual case) is looked at once
    for attribute, types in (("handle_left_type", keys.handle_left_type),
                             ("handle_right_type", keys.handle_right_type)):
        if types is None:
            explicit = False
            continue
        if id(types) not in seen:
            array = np.ascontiguousarray(types, dtype=np.int32)
            seen[id(types)] = (array, bool((array == _NEW_KEY_HANDLE_TYPE).all()),
                               bool(((array == _KEPT_HANDLE_TYPES[0]) | (array == _KEPT_HANDLE_TYPES[1])).all()))
        array, as_new_keys_have, kept = seen[id(types)]
        if as_new_keys_have:
            explicit = False
            continue
        points.foreach_set(attribute, array)
        explicit &= kept
    left = right = None
    if keys.handle_left is not None:
        left = _float32(keys.handle_left)
        if explicit:
            left = _kept_on_its_side(left, co, np.minimum)
        points.foreach_set("handle_left", left.reshape(-1))
    if keys.handle_right is not None:
        right = _float32(keys.handle_right)
        if explicit:
            right = _kept_on_its_side(right, co, np.maximum)
        points.foreach_set("handle_right", right.reshape(-1))
    if keys.selected is not None:
        _set(points, "select_control_point", keys.selected, bool)
    if not explicit:
        fcurve.update()

    co = co.astype(np.float64)
    if count == 0 or not (interpolation == INTERPOLATION_VALUES["BEZIER"]).any():
        left = right = co  # no Bezier segment: the handles are never evaluated
    elif explicit:
        left, right = left.astype(np.float64), right.astype(np.float64)
    else:  # Blender's own handles (auto, auto-clamped, vector): only Blender knows them
        left, right = (_read_pairs(points, attribute, count) for attribute in ("handle_left", "handle_right"))
    return CurveKeys(co, left, right, interpolation, fcurve.extrapolation == 'LINEAR')


def _kept_on_its_side(handle, co, side):
    """A handle's time clamped to its side of the key (``side`` np.minimum on the left), as
    ``BKE_fcurve_handles_recalc`` does before anything else; the same array when nothing moves."""
    on_its_side = handle[:, 0] <= co[:, 0] if side is np.minimum else handle[:, 0] >= co[:, 0]
    if on_its_side.all():
        return handle
    handle = handle.copy()
    handle[:, 0] = side(handle[:, 0], co[:, 0])
    return handle


def _read_pairs(points, attribute: str, count: int) -> np.ndarray:
    buffer = np.empty(2 * count, dtype=np.float32)
    points.foreach_get(attribute, buffer)
    return buffer.astype(np.float64).reshape(count, 2)
