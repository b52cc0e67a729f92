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

Keys closer than ``MERGED_KEY_GAP`` (0.01 frame, compared in float32) on a curve that gets the writer's
``FCurve.update()`` (any handle Blender computes) are not written: update() merges them into one, so the
keys would not be what was written, nor what the edit measured. Of such a run of keys the first is
written (and a curve's last key, which ends its motion); ``WriteResult.stored`` says which. A curve
whose handles are all given and kept (FREE, ALIGNED) gets no update() and keeps them as written (a
visual bake keys a pose that jumps between two float32 frames that way).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np

from . import action_compat
from ..curvemath.curve_eval import (CurveKeys, EASING_PARAMETER_NAMES, EASING_VALUES, HANDLE_TYPE_VALUES,
                                     INTERPOLATION_VALUES)
from .errors import InvalidKeysError, NotEditableError
from .reading import ENUM_BUFFER_DTYPE, read_fcurve_keys, rotation_fcurves
from .targets import ROTATION_PROPERTIES, RotationTarget, channel_count, rotation_property

MERGED_KEY_GAP = np.float32(0.01)  # BEZT_BINARYSEARCH_THRESHOLD: keys this close are one to Blender

__all__ = ["MERGED_KEY_GAP", "WriteResult", "KeyBlock", "write_rotation", "write_rotation_channels", "write_rotation_block",
           "keys_from_arrays"]


@dataclass(frozen=True)
class WriteResult:
    """What a write did, for the operator's report.

    Attributes
    ----------
    keys_written : int
    stored : tuple of (CurveKeys or None)
        Per component, the keys of the written curve as Blender now holds them for evaluation
        (positions and handles as float32 arrays, the numbers Blender stores: the handles it kept or
        computed, and the curve's extrapolation);
        None for a component that was not written. ``RotationSource(..., known_keys=stored)``
        evaluates the new curves from these without reading them back.
    """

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
                            remove_other_modes: bool = True, extrapolation: Optional[str] = None) -> WriteResult:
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
    extrapolation : str, optional
        'CONSTANT' or 'LINEAR': set on every written curve. None keeps a rewritten curve's own and
        gives a new curve Blender's default (CONSTANT).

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
    channels = [keys if keys is None or _stored_as_written(keys) else _apart_as_blender_keeps_them(keys)
                for keys in channels]
    if extrapolation not in (None, 'CONSTANT', 'LINEAR'):
        raise InvalidKeysError(f"extrapolation must be 'CONSTANT' or 'LINEAR', got {extrapolation!r}.")
    _validate_editable(target, set_mode)
    return _write_ready(target, mode, [None if keys is None else _ready(keys) for keys in channels],
                        set_mode, remove_other_modes, extrapolation)


@dataclass(frozen=True)
class KeyBlock:
    """The keys of many targets' rotation curves with one key count, as stacked arrays, for
    :func:`write_rotation_block`: row [t, c] is channel c of target t.

    Attributes
    ----------
    co : ndarray, shape (T, C, K, 2)
        (frame, value) of each key; each curve's frames strictly increasing.
    handle_left, handle_right : ndarray, shape (T, C, K, 2), optional
    interpolation : ndarray of int, shape (K,) or (T, C, K), optional
        As ``INTERPOLATION_VALUES``; (K,) is the same for every curve. None: BEZIER.
    handle_left_type, handle_right_type : ndarray of int, shape (K,) or (T, C, K), optional
        As ``HANDLE_TYPE_VALUES``; one array may serve both sides. None: AUTO_CLAMPED.
    easing : ndarray of int, shape (K,) or (T, C, K), optional
        As ``EASING_VALUES``.
    selected : ndarray of bool, shape (K,) or (T, C, K), optional
    """

    co: np.ndarray
    handle_left: Optional[np.ndarray] = None
    handle_right: Optional[np.ndarray] = None
    interpolation: Optional[np.ndarray] = None
    handle_left_type: Optional[np.ndarray] = None
    handle_right_type: Optional[np.ndarray] = None
    easing: Optional[np.ndarray] = None
    selected: Optional[np.ndarray] = None

    def channel(self, target_index: int, channel_index: int) -> CurveKeys:
        """The keys of one curve of the block."""
        def row(array):
            return None if array is None else array if np.ndim(array) == 1 else array[target_index, channel_index]
        return CurveKeys(self.co[target_index, channel_index], row(self.handle_left), row(self.handle_right),
                         row(self.interpolation), handle_left_type=row(self.handle_left_type),
                         handle_right_type=row(self.handle_right_type), easing=row(self.easing),
                         selected=row(self.selected))


def write_rotation_block(targets: Sequence[RotationTarget], mode: str, block: KeyBlock, *,
                         set_mode: bool = False, remove_other_modes: bool = True,
                         extrapolation: Optional[str] = None) -> list:
    """``write_rotation_channels`` for many targets whose curves have one key count, in one pass.

    What the two write is the same; this validates and converts the keys of all the curves at once
    (numpy's cost per call, paid per curve, is most of a write of short curves), then makes only
    Blender's calls per curve. Every target is checked before the first is written.

    Parameters
    ----------
    targets : sequence of RotationTarget, length T
    mode : str
    block : KeyBlock
        Keys of shape (T, C, K, 2), C the channel count of `mode`.
    set_mode, remove_other_modes : bool
    extrapolation : str, optional
        As for ``write_rotation_channels``, for every target.

    Returns
    -------
    list of WriteResult, one per target, in order.

    Raises
    ------
    NotEditableError, InvalidKeysError
        As ``write_rotation_channels``, before anything is written.
    """
    targets = list(targets)
    prop = rotation_property(_checked_mode(mode))
    if extrapolation not in (None, 'CONSTANT', 'LINEAR'):
        raise InvalidKeysError(f"extrapolation must be 'CONSTANT' or 'LINEAR', got {extrapolation!r}.")
    readies = _ready_block(block, targets, prop)
    for target in targets:
        _validate_editable(target, set_mode)
    if any(ready is not None and not ready.explicit and _has_keys_blender_merges(ready.co[:, 0])
           for row in readies for ready in row):  # a row of another key count: one by one
        return [write_rotation_channels(target, mode, [block.channel(t, c) for c in range(len(readies[t]))],
                                        set_mode=set_mode, remove_other_modes=remove_other_modes,
                                        extrapolation=extrapolation)
                for t, target in enumerate(targets)]
    return [_write_ready(target, mode, list(row), set_mode, remove_other_modes, extrapolation)
            for target, row in zip(targets, readies)]


def _write_ready(target: RotationTarget, mode: str, readies: list, set_mode: bool,
                 remove_other_modes: bool, extrapolation: Optional[str] = None) -> WriteResult:
    """Write validated keys (_ReadyKeys or None per component) of one target; see write_rotation_channels."""
    prop = rotation_property(mode)
    count = len(readies)
    container = action_compat.ensure_channel_container(target.owner)
    data_path = target.data_path(prop)
    group = None  # looked up when a curve has to be created
    keys_written = 0
    stored = [None] * count
    for index, ready in enumerate(readies):
        if ready is None:
            continue
        fcurve = action_compat.find_fcurve(container, data_path, index)
        if fcurve is None:
            if group is None:
                group = _group_for_new_curves(target, container)
            fcurve = action_compat.new_fcurve(container, data_path, index, group)
        else:
            fcurve.keyframe_points.clear()
        if extrapolation is not None:
            fcurve.extrapolation = extrapolation
        stored[index] = _fill_keys(fcurve, ready)
        keys_written += ready.count

    if remove_other_modes:
        for other in ROTATION_PROPERTIES:
            if other == prop:
                continue
            other_path = target.data_path(other)
            for index in range(channel_count(other)):
                fcurve = action_compat.find_fcurve(container, other_path, index)
                if fcurve is not None:
                    action_compat.remove_fcurve(container, fcurve)
            del fcurve  # a removed FCurve reads garbage on 4.5+; keep no reference

    if set_mode:
        target.set_rotation_mode(mode)
    return WriteResult(keys_written, tuple(stored))


def _checked_mode(mode: str) -> str:
    try:
        rotation_property(mode)
    except ValueError as error:
        raise InvalidKeysError(str(error)) from None
    return mode


def _has_keys_blender_merges(frames) -> bool:
    """Whether any two neighbouring frames (last axis) are within ``MERGED_KEY_GAP``, in float32 as Blender
    compares them."""
    frames = np.asarray(frames, dtype=np.float32)
    return frames.shape[-1] > 1 and bool((np.diff(frames, axis=-1) <= MERGED_KEY_GAP).any())


def _stored_as_written(keys: CurveKeys) -> bool:
    """Whether a curve of these keys needs no ``FCurve.update()`` (both handles given, every type kept)."""
    types = (keys.handle_left_type, keys.handle_right_type)
    return (keys.handle_left is not None and keys.handle_right is not None and all(t is not None for t in types)
            and all(np.isin(np.asarray(t), _KEPT_HANDLE_TYPES).all() for t in types))


def _apart_as_blender_keeps_them(keys: CurveKeys) -> CurveKeys:
    """`keys` without those Blender would merge into their neighbour: of each run of keys within
    ``MERGED_KEY_GAP`` of the last one kept, the first is kept, and the curve's last key replaces the
    key kept before it when the two are that close (validated keys: frames increasing)."""
    frames = np.asarray(keys.co[:, 0], dtype=np.float32)
    if not _has_keys_blender_merges(frames):
        return keys
    kept = [0]
    for index in range(1, len(frames)):  # only curves with keys this close get here: rare and short runs
        if frames[index] - frames[kept[-1]] > MERGED_KEY_GAP:
            kept.append(index)
    if len(kept) > 1:
        kept[-1] = len(frames) - 1  # the last kept key, or one within the gap after it
    kept = np.asarray(kept)

    def rows(array):
        return None if array is None else np.asarray(array)[kept]
    return CurveKeys(rows(keys.co), rows(keys.handle_left), rows(keys.handle_right), rows(keys.interpolation),
                     keys.linear_extrapolation, rows(keys.handle_left_type), rows(keys.handle_right_type),
                     rows(keys.easing), rows(keys.selected), rows(keys.easing_parameters))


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
    _validate_easing_parameters(keys.easing_parameters, k, where)


def _validate_easing_parameters(parameters, k: int, where: str) -> None:
    if parameters is not None and (np.shape(parameters) != (k, 3) or not np.isfinite(parameters).all()):
        raise InvalidKeysError(f"{where}: easing_parameters needs finite (back, amplitude, period) of shape ({k}, 3).")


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


# What keyframe_points.add() gives new keys whatever the preferences (ED_keyframes_add, 4.2 to 5.3).
_NEW_KEY_HANDLE_TYPE = HANDLE_TYPE_VALUES["AUTO_CLAMPED"]
_NEW_KEY_INTERPOLATION = INTERPOLATION_VALUES["BEZIER"]
# Handle types that Blender keeps where they are written (update() re-aligns an ALIGNED pair when it
# runs, which a pair written collinear survives; curves with only these handles are not updated).
_KEPT_HANDLE_TYPES = (HANDLE_TYPE_VALUES["FREE"], HANDLE_TYPE_VALUES["ALIGNED"])


@dataclass(frozen=True)
class _ReadyKeys:
    """One curve's keys, validated, in the buffers ``foreach_set`` takes, with what the write needs
    to know about them. Arrays of a KeyBlock's curves are views of the block's buffers."""

    count: int
    co: np.ndarray  # float32 (K, 2)
    interpolation: np.ndarray  # int32 (K,), as Blender will hold it
    interpolation_buffer: Optional[np.ndarray]  # ENUM_BUFFER_DTYPE (K,); None: what add() gives new keys
    left_type: Optional[np.ndarray]  # ENUM_BUFFER_DTYPE (K,); None: not written (new keys' type or not given)
    right_type: Optional[np.ndarray]
    left: Optional[np.ndarray]  # float32 (K, 2) or None: not written
    right: Optional[np.ndarray]
    explicit: bool  # every handle given, of a type Blender keeps where it is written: no update()
    any_bezier: bool
    easing: Optional[np.ndarray] = None  # ENUM_BUFFER_DTYPE (K,)
    selected: Optional[np.ndarray] = None  # bool (K,)
    easing_parameters: Optional[np.ndarray] = None  # float32 (K, 3): back, amplitude, period


def _ready(keys: CurveKeys) -> _ReadyKeys:
    """The buffers and flags of one validated CurveKeys: those of a block of one curve."""
    def pairs(array):  # (K, 2) -> (1, 1, K, 2); per-key arrays stay (K,), the form shared by all curves
        return None if array is None else np.asarray(array)[None, None]
    ready = _ready_rows(KeyBlock(pairs(keys.co), pairs(keys.handle_left), pairs(keys.handle_right),
                                 keys.interpolation, keys.handle_left_type, keys.handle_right_type,
                                 keys.easing, keys.selected))[0][0]
    if keys.easing_parameters is None:
        return ready
    return replace(ready, easing_parameters=np.ascontiguousarray(keys.easing_parameters, dtype=np.float32))


def _ready_block(block: KeyBlock, targets: list, prop: str) -> list:
    """Per target, per channel, the _ReadyKeys of a KeyBlock, validated as _validate_keys validates
    one curve's keys, for all curves at once."""
    co = np.asarray(block.co)
    count = channel_count(prop)
    if co.ndim != 4 or co.shape[:2] != (len(targets), count) or co.shape[3] != 2:
        raise InvalidKeysError(f"{prop} keys of {len(targets)} targets need shape ({len(targets)}, {count}, K, 2); "
                               f"got {co.shape}.")
    rows, keys = co.shape[:2], co.shape[2]
    for name, _ in _PER_KEY_ALLOWED:
        array = getattr(block, name)
        if array is not None and np.shape(array) not in ((keys,), rows + (keys,)):
            raise InvalidKeysError(f"{prop}: {name} needs shape ({keys},) or {rows + (keys,)}; got {np.shape(array)}.")
    for name in ("handle_left", "handle_right"):
        array = getattr(block, name)
        if array is not None and np.shape(array) != co.shape:
            raise InvalidKeysError(f"{prop}: {name} needs shape {co.shape}; got {np.shape(array)}.")
    if not _block_is_valid(block, co):
        # the slow way, curve by curve, says which curve is wrong and how
        for t, target in enumerate(targets):
            for c in range(count):
                _validate_keys(block.channel(t, c), f"{target.label}: {prop}[{c}]")
        raise InvalidKeysError(f"{prop}: the keys are not valid.")  # not reached: the checks are the same
    return _ready_rows(block)


def _ready_rows(block: KeyBlock) -> list:
    """Per target, per channel, the _ReadyKeys of a validated KeyBlock, for all curves at once: the
    arrays are views of block-wide buffers (copies of the block's arrays: the stored keys are these).

    Interpolations and handle types equal to what new keys get are left unwritten; a curve is
    `explicit` (needs no ``FCurve.update()``) when both its handles are given, with types Blender
    keeps, and then each handle's time is clamped to its side of the key, as
    ``BKE_fcurve_handles_recalc`` does before anything else.
    """
    co = np.asarray(block.co)
    rows, keys = co.shape[:2], co.shape[2]
    co32 = np.array(co, dtype=np.float32)
    bezier = INTERPOLATION_VALUES["BEZIER"]
    if block.interpolation is None:
        interpolation, write_interpolation = np.full(keys, _NEW_KEY_INTERPOLATION, dtype=np.int32), np.bool_(False)
    else:
        interpolation = np.ascontiguousarray(block.interpolation, dtype=np.int32)
        write_interpolation = ~(interpolation == _NEW_KEY_INTERPOLATION).all(axis=-1)
    interpolation_buffer = interpolation.astype(ENUM_BUFFER_DTYPE) if write_interpolation.any() else None
    any_bezier = (interpolation == bezier).any(axis=-1)
    explicit = np.full(rows, block.handle_left is not None and block.handle_right is not None)
    types, seen = [], {}  # per side: (types to write, whether they are what new keys get)
    for given in (block.handle_left_type, block.handle_right_type):
        if given is None:
            explicit[:] = False
            types.append((None, np.bool_(True)))
            continue
        if id(given) not in seen:
            array = np.ascontiguousarray(given, dtype=ENUM_BUFFER_DTYPE)  # validated: small values
            kept = ((array == _KEPT_HANDLE_TYPES[0]) | (array == _KEPT_HANDLE_TYPES[1])).all(axis=-1)
            seen[id(given)] = (array, (array == _NEW_KEY_HANDLE_TYPE).all(axis=-1), kept)
        array, as_new_keys_have, kept = seen[id(given)]
        explicit &= ~as_new_keys_have & kept
        types.append((array, as_new_keys_have))
    handles = []
    for given, side in ((block.handle_left, np.minimum), (block.handle_right, np.maximum)):
        if given is None:
            handles.append(None)
            continue
        handle = np.array(given, dtype=np.float32)  # a copy: clamped in place
        handle[..., 0] = np.where(explicit[..., None], side(handle[..., 0], co32[..., 0]), handle[..., 0])
        handles.append(handle)
    easing = None if block.easing is None else np.ascontiguousarray(block.easing, dtype=ENUM_BUFFER_DTYPE)
    selected = None if block.selected is None else np.ascontiguousarray(block.selected, dtype=bool)

    def of(array, t, c):
        return array if array.ndim < 3 else array[t, c]

    def flag(array, t, c):
        return bool(array if array.ndim == 0 else array[t, c])

    readies = []
    for t in range(rows[0]):
        row = []
        for c in range(rows[1]):
            is_explicit = bool(explicit[t, c])
            side_types = [None if flag(as_new, t, c) else of(array, t, c) for array, as_new in types]
            row.append(_ReadyKeys(
                keys, co32[t, c], of(interpolation, t, c),
                of(interpolation_buffer, t, c) if flag(write_interpolation, t, c) else None, side_types[0],
                side_types[1], None if handles[0] is None else handles[0][t, c],
                None if handles[1] is None else handles[1][t, c], is_explicit, flag(any_bezier, t, c),
                None if easing is None else of(easing, t, c), None if selected is None else of(selected, t, c)))
        readies.append(row)
    return readies


def _block_is_valid(block: KeyBlock, co: np.ndarray) -> bool:
    """Whether every curve of a block of the right shapes passes _validate_keys."""
    if not np.isfinite(co).all():
        return False
    if co.shape[2] > 1 and not (co[:, :, 1:, 0] > co[:, :, :-1, 0]).all():
        return False
    checked = []
    for name, allowed in _PER_KEY_ALLOWED:
        array = getattr(block, name)
        if array is None or allowed is None or any(array is done and allowed == rule for done, rule in checked):
            continue
        if not _only_allowed(np.asarray(array), allowed):
            return False
        checked.append((array, allowed))
    return all(getattr(block, name) is None or getattr(block, name) is block.co
               or np.isfinite(getattr(block, name)).all() for name in ("handle_left", "handle_right"))


def _fill_keys(fcurve, ready: _ReadyKeys) -> CurveKeys:
    """Add the keys to an empty curve in bulk; returns them as Blender now holds them for evaluation.

    A curve whose every handle is given, with a type Blender keeps where it is written (FREE or
    ALIGNED), is stored as written, float32-rounded: it needs no ``FCurve.update()`` (the keys are
    validated strictly increasing, so there is nothing to sort; each handle's time is kept on its
    side of the key, as update() would; adding keys tags the animation for re-evaluation). Any
    other curve gets update(), which computes its auto and vector handles, and those are read back.
    """
    points = fcurve.keyframe_points
    count = ready.count
    points.add(count)
    points.foreach_set("co", ready.co.reshape(-1))
    if ready.interpolation_buffer is not None:
        points.foreach_set("interpolation", ready.interpolation_buffer)
    if ready.easing is not None:
        points.foreach_set("easing", ready.easing)
    if ready.easing_parameters is not None:  # add() gives zeros: a BACK or ELASTIC key would play otherwise
        for column, name in enumerate(EASING_PARAMETER_NAMES):
            points.foreach_set(name, np.ascontiguousarray(ready.easing_parameters[:, column]))
    # Types before positions: update() keeps FREE/ALIGNED handles and recomputes the auto ones.
    if ready.left_type is not None:
        points.foreach_set("handle_left_type", ready.left_type)
    if ready.right_type is not None:
        points.foreach_set("handle_right_type", ready.right_type)
    if ready.left is not None:
        points.foreach_set("handle_left", ready.left.reshape(-1))
    if ready.right is not None:
        points.foreach_set("handle_right", ready.right.reshape(-1))
    if ready.selected is not None:
        points.foreach_set("select_control_point", ready.selected)
    if not ready.explicit:
        fcurve.update()

    co = ready.co
    if count == 0 or not ready.any_bezier:
        left = right = co  # no Bezier segment: the handles are never evaluated
    elif ready.explicit:
        left, right = ready.left, ready.right
    else:  # Blender's own handles (auto, auto-clamped, vector): only Blender knows them
        left, right = (_read_pairs(points, attribute, count) for attribute in ("handle_left", "handle_right"))
    return CurveKeys(co, left, right, ready.interpolation, fcurve.extrapolation == 'LINEAR')


def _read_pairs(points, attribute: str, count: int) -> np.ndarray:
    buffer = np.empty(2 * count, dtype=np.float32)
    points.foreach_get(attribute, buffer)
    return buffer.reshape(count, 2)


@dataclass(frozen=True)
class RotationSnapshot:
    """A target's rotation curves of every rotation property and its mode, as they were (see
    :func:`snapshot_rotation`).

    Attributes
    ----------
    target : RotationTarget
    rotation_mode : str
    curves : dict
        Rotation property -> per channel, CurveKeys with types (None where there was no curve).
    extrapolation : dict
        Rotation property -> per channel, 'CONSTANT' or 'LINEAR' (None where there was no curve).
    """

    target: RotationTarget
    rotation_mode: str
    curves: dict
    extrapolation: dict


# A mode that reads and writes each rotation property (the Euler order does not change its curves).
_MODE_OF_PROPERTY = {"rotation_quaternion": "QUATERNION", "rotation_euler": "XYZ",
                     "rotation_axis_angle": "AXIS_ANGLE"}


def snapshot_rotation(target: RotationTarget, known_keys=None) -> RotationSnapshot:
    """Everything :func:`restore_rotation` needs to put the target's rotation curves back as they are now.

    Of the target's active action (and slot): see ``action_compat.action_assigned`` to take one of
    another action. `known_keys` (a RotationKeys read with types, of the curves as they are now)
    spares reading that property's curves again.
    """
    curves, extrapolation = {}, {}
    for prop in ROTATION_PROPERTIES:
        fcurves = rotation_fcurves(target, prop)
        known = None
        if known_keys is not None and rotation_property(known_keys.mode) == prop:
            known = known_keys.channels
            if any(keys is not None and keys.handle_left_type is None for keys in known):
                known = None  # read without types: not enough to restore
        curves[prop] = tuple(None if keys is None else _compact(keys) for keys in (known if known is not None else (
            None if fc is None else read_fcurve_keys(fc, with_types=True) for fc in fcurves)))
        extrapolation[prop] = tuple(None if fc is None else fc.extrapolation for fc in fcurves)
    return RotationSnapshot(target, target.rotation_mode, curves, extrapolation)


def _compact(keys: CurveKeys) -> CurveKeys:
    """`keys` in the types Blender stores them in (float32 coordinates, one byte per enum): the same
    values, 29 bytes a key instead of 65, for a snapshot kept while the rest of a rig is edited."""
    def enum(array):
        return None if array is None else np.asarray(array, dtype=ENUM_BUFFER_DTYPE)
    return CurveKeys(np.asarray(keys.co, dtype=np.float32), np.asarray(keys.handle_left, dtype=np.float32),
                     np.asarray(keys.handle_right, dtype=np.float32), enum(keys.interpolation),
                     keys.linear_extrapolation, enum(keys.handle_left_type), enum(keys.handle_right_type),
                     enum(keys.easing), keys.selected,
                     None if keys.easing_parameters is None else np.asarray(keys.easing_parameters, dtype=np.float32))


def restore_rotation(snapshot: RotationSnapshot) -> None:
    """Put back the rotation curves and mode of :func:`snapshot_rotation`: curves that were there get
    their keys, handles, types and extrapolation again; curves made since are removed."""
    target = snapshot.target
    container = action_compat.ensure_channel_container(target.owner)
    for prop in ROTATION_PROPERTIES:
        mode = _MODE_OF_PROPERTY[prop]
        for index, (keys, extrapolation) in enumerate(zip(snapshot.curves[prop], snapshot.extrapolation[prop])):
            if keys is None:
                fcurve = action_compat.find_fcurve(container, target.data_path(prop), index)
                if fcurve is not None:
                    action_compat.remove_fcurve(container, fcurve)
                del fcurve  # a removed FCurve reads garbage on 4.5+; keep no reference
                continue
            channels = [None] * channel_count(prop)
            channels[index] = keys
            write_rotation_channels(target, mode, channels, set_mode=False, remove_other_modes=False,
                                    extrapolation=extrapolation)
    target.set_rotation_mode(snapshot.rotation_mode)
