"""Edit the keys of a target's rotation curves in place, and sample rotations fast where frames are keys.

``writing.write_rotation_channels`` replaces a curve's keys wholesale (clear, then add): right for a
conversion, wrong for a filter, which must keep everything of a key it does not mean to change
(keyframe type, easing, back/amplitude/period, handle selection). ``edit_rotation_keys`` instead
overwrites the values and handles of the existing keys in bulk (``foreach_set`` on float32 buffers)
and can append new keys, which ``FCurve.update()`` sorts in.

``sample_rotation`` is ``evaluation.evaluate_rotation`` with a shortcut: where every frame asked
for is a key of every animating channel (motion capture keys every frame), the values are the keys'
own values (``FCurve.evaluate`` returns exactly those on a key), read with one ``foreach_get`` of
``co`` per curve; only otherwise does it evaluate the curves.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from . import action_compat
from ..curvemath.curve_eval import HANDLE_TYPE_VALUES, INTERPOLATION_VALUES, CurveKeys
from .errors import InvalidKeysError
from .evaluation import normalize_rotation_in_place, evaluate_rotation
from .reading import ENUM_BUFFER_DTYPE, rotation_fcurves
from .targets import RotationTarget, channel_count, rotation_property
from .writing import write_rotation_channels

__all__ = ["read_rotation_coordinates", "keyed_frames_of", "sample_rotation", "edit_rotation_keys"]


def _read_co(fcurve) -> np.ndarray:
    points = fcurve.keyframe_points
    buffer = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get("co", buffer)
    return buffer.reshape(-1, 2)


def read_rotation_coordinates(target: RotationTarget, mode: Optional[str] = None,
                              *, curves: Optional[Sequence] = None) -> list:
    """The (frame, value) of every key of the target's rotation curves, one ``foreach_get`` a curve.

    ``curves`` may pass ``rotation_fcurves(target, mode)`` if the caller has it.

    Returns
    -------
    list of ndarray of float32, shape (K, 2), or None, one per channel
        None where the channel has no curve.
    """
    if curves is None:
        curves = rotation_fcurves(target, mode or target.rotation_mode)
    return [None if fcurve is None else _read_co(fcurve) for fcurve in curves]


def keyed_frames_of(coordinates: Sequence[Optional[np.ndarray]]) -> np.ndarray:
    """Sorted unique keyed frames of any channel, float64, shape (M,), from ``read_rotation_coordinates``."""
    frames = [co[:, 0] for co in coordinates if co is not None and len(co)]
    if not frames:
        return np.zeros(0)
    # Elementwise comparisons rather than np.array_equal / np.diff: this runs once per target.
    first = frames[0]
    if all(len(f) == len(first) and (f == first).all() for f in frames[1:]) and (first[1:] > first[:-1]).all():
        return first.astype(np.float64)  # every channel keyed on the same frames: no sort needed
    merged = np.concatenate(frames).astype(np.float64)
    return np.unique(merged[np.isfinite(merged)])


def sample_rotation(target: RotationTarget, frames, mode: Optional[str] = None,
                    *, normalize: bool = True, coordinates: Optional[Sequence] = None,
                    curves: Optional[Sequence] = None) -> np.ndarray:
    """The target's rotation at many frames, as ``evaluate_rotation`` gives it, fast on keyed frames.

    Parameters
    ----------
    target, frames, mode, normalize
        As for ``evaluate_rotation``, which gives the same values (returned as it returns them).
    coordinates : list, optional
        ``read_rotation_coordinates(target, mode)`` if the caller has read it already.
    curves : list, optional
        ``rotation_fcurves(target, mode)`` if the caller has it.
    """
    mode = mode or target.rotation_mode
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    if curves is None:
        curves = rotation_fcurves(target, mode)
    if coordinates is None:
        coordinates = [None if fcurve is None else _read_co(fcurve) for fcurve in curves]
    # Channels without keys keep the property's current value; filled in at the end, only if any.
    values = np.empty((frames.shape[0], len(curves)))
    unkeyed = []
    frames32 = frames.astype(np.float32)
    for index, fcurve in enumerate(curves):
        if fcurve is None or fcurve.mute or len(coordinates[index]) == 0:
            if fcurve is not None and not fcurve.mute and len(fcurve.sampled_points):
                return evaluate_rotation(target, frames, mode, normalize=normalize)
            unkeyed.append(index)
            continue
        if len(fcurve.modifiers):
            return evaluate_rotation(target, frames, mode, normalize=normalize)
        co = coordinates[index]
        if co.shape[0] == frames32.shape[0] and (co[:, 0] == frames32).all():
            values[:, index] = co[:, 1]
            continue
        position = np.minimum(np.searchsorted(co[:, 0], frames32), co.shape[0] - 1)
        if not np.array_equal(co[position, 0], frames32):
            return evaluate_rotation(target, frames, mode, normalize=normalize)
        values[:, index] = co[position, 1]
    if unkeyed:
        values[:, unkeyed] = target.current_value(mode)[unkeyed]
    # `values` is ours (a fresh C-contiguous float64 array): normalized in place, without a copy.
    return normalize_rotation_in_place(values, mode) if normalize else values


def _check_same_length(array, count, name, where, width=None):
    if array is None:
        return
    array = np.asarray(array)
    shape = (count,) if width is None else (count, width)
    if array.shape != shape:
        raise InvalidKeysError(f"{where}: {name} needs shape {shape}; got {array.shape}.")
    if width is not None and not np.all(np.isfinite(array)):
        raise InvalidKeysError(f"{where}: {name} holds NaN or infinite values.")


def edit_rotation_keys(target: RotationTarget, mode: str, existing: Sequence[Optional[CurveKeys]],
                       added: Optional[Sequence[Optional[CurveKeys]]] = None) -> int:
    """Overwrite the keys of the target's rotation curves in place, and add keys.

    Parameters
    ----------
    target : RotationTarget
    mode : str
        The rotation mode whose curves are edited.
    existing : sequence of CurveKeys or None, length 3 (Euler) or 4
        Per channel, the new state of the curve's existing keys, in the curve's key order and with
        their frames unchanged: ``co`` (K, 2), ``handle_left`` and ``handle_right`` (K, 2) and,
        when given, ``handle_left_type`` / ``handle_right_type`` (K,). None leaves the keys as
        they are. Everything else of a key (type, easing, selection...) is kept.
    added : sequence of CurveKeys or None, optional
        Per channel, keys to add at frames the curve does not key yet: ``co`` (M, 2) and
        ``interpolation`` (M,); their handles are AUTO_CLAMPED, computed by Blender. A channel
        without a curve gets one (in the group of the target's rotation curves).

    Returns
    -------
    int
        Keys written (overwritten plus added).

    Raises
    ------
    NotEditableError
        The action is linked or not editable.
    InvalidKeysError
        A shape, a frame or a value is wrong; checked for every channel before the first change.
    """
    count = channel_count(rotation_property(mode))
    existing = list(existing)
    added = [None] * count if added is None else list(added)
    curves = _checked_edits(target, mode, existing, added)
    action_compat.require_editable_action(action_compat.action_of(target.owner))

    written = 0
    missing = [None] * count  # the keys of channels without a curve, written as new curves at the end
    for index, (fcurve, keys, extra) in enumerate(zip(curves, existing, added)):
        if fcurve is None:
            missing[index] = extra
            continue
        if keys is None and extra is None:
            continue
        if keys is not None:
            written += _overwrite_keys(fcurve.keyframe_points, keys)
        if extra is not None and len(extra.co):
            written += _append_keys(fcurve.keyframe_points, extra)
        fcurve.update()
    if any(keys is not None for keys in missing):
        result = write_rotation_channels(target, mode, missing, remove_other_modes=False)
        written += result.keys_written
    return written


def _checked_edits(target, mode, existing, added) -> list:
    """The rotation curves of `mode` (None where a channel has none), once every edit is known to fit
    them; raises InvalidKeysError at the first that does not."""
    prop = rotation_property(mode)
    count = channel_count(prop)
    if len(existing) != count or len(added) != count:
        raise InvalidKeysError(f"{mode} rotations have {count} channels; "
                               f"{len(existing)} and {len(added)} edits were given.")
    curves = rotation_fcurves(target, mode)
    for index in range(count):
        where = f"{target.label}: {prop}[{index}]"
        if existing[index] is not None:
            _check_existing_keys(where, curves[index], existing[index])
        if added[index] is not None:
            _check_added_keys(where, curves[index], added[index])
    return curves


_HANDLE_TYPES = set(HANDLE_TYPE_VALUES.values())


def _check_existing_keys(where, fcurve, keys):
    """The new state of an F-curve's keys: their frames and order kept, handles of the right shapes."""
    if fcurve is None:
        raise InvalidKeysError(f"{where}: there is no curve whose keys could be changed.")
    key_count = len(fcurve.keyframe_points)
    _check_same_length(keys.co, key_count, "co", where, 2)
    if not np.array_equal(np.asarray(keys.co)[:, 0].astype(np.float32), _read_co(fcurve)[:, 0]):
        raise InvalidKeysError(f"{where}: edited keys must keep their frames and order.")
    _check_same_length(keys.handle_left, key_count, "handle_left", where, 2)
    _check_same_length(keys.handle_right, key_count, "handle_right", where, 2)
    for name in ("handle_left_type", "handle_right_type"):
        array = getattr(keys, name)
        _check_same_length(array, key_count, name, where)
        if array is not None and not set(np.unique(array).tolist()) <= _HANDLE_TYPES:
            raise InvalidKeysError(f"{where}: {name} holds values outside {sorted(_HANDLE_TYPES)}.")


def _check_added_keys(where, fcurve, extra):
    """Keys to add (`fcurve` None: a new curve): finite (frame, value) pairs at frames not keyed yet."""
    co = np.asarray(extra.co, dtype=np.float64)
    if co.ndim != 2 or co.shape[1] != 2 or not np.all(np.isfinite(co)):
        raise InvalidKeysError(f"{where}: added keys need finite (frame, value) pairs of shape (M, 2).")
    _check_same_length(extra.interpolation, co.shape[0], "interpolation", where)
    if fcurve is not None and np.isin(co[:, 0].astype(np.float32), _read_co(fcurve)[:, 0]).any():
        raise InvalidKeysError(f"{where}: keys can only be added at frames the curve does not key.")


def _overwrite_keys(points, keys) -> int:
    """Set the existing keys' positions, handles and handle types (those given); returns their count."""
    # Types before positions: update() keeps FREE/ALIGNED handles and recomputes the rest.
    for name in ("handle_left_type", "handle_right_type"):
        if getattr(keys, name) is not None:
            points.foreach_set(name, np.ascontiguousarray(getattr(keys, name), dtype=ENUM_BUFFER_DTYPE))
    for name, array in (("co", keys.co), ("handle_left", keys.handle_left), ("handle_right", keys.handle_right)):
        if array is not None:
            points.foreach_set(name, np.ascontiguousarray(array, dtype=np.float32).reshape(-1))
    return len(points)


def _append_keys(points, extra) -> int:
    """Add `extra`'s keys after the existing ones (FCurve.update() sorts them in); returns their count."""
    key_count = len(points)
    co = np.empty((key_count + len(extra.co), 2), dtype=np.float32)
    interpolation = np.empty(co.shape[0], dtype=ENUM_BUFFER_DTYPE)
    points.foreach_get("co", co[:key_count].reshape(-1))
    points.foreach_get("interpolation", interpolation[:key_count])
    co[key_count:] = extra.co
    interpolation[key_count:] = (INTERPOLATION_VALUES["BEZIER"] if extra.interpolation is None
                                 else extra.interpolation)
    points.add(len(extra.co))
    points.foreach_set("co", co.reshape(-1))
    points.foreach_set("interpolation", interpolation)
    return len(extra.co)
