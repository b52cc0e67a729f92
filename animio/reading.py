"""Find and read rotation F-curves in bulk (``foreach_get`` on float32 buffers, no per-key loop)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import action_compat
from ..curvemath.curve_eval import (EASING_PARAMETER_NAMES, INTERPOLATION_VALUES, INTERPOLATIONS_WITH_PARAMETERS,
                                     CurveKeys)
from .targets import ROTATION_PROPERTIES, RotationTarget, channel_count, rotation_property

__all__ = [
    "read_fcurve_keys",
    "rotation_fcurves",
    "rotation_key_count",
    "RotationKeys",
    "read_rotation_keys",
    "RotationAnimationInfo",
    "inspect_rotation",
    "rotation_mode_animation",
    "bad_keys",
    "BadKeys",
]


# foreach_get and foreach_set copy an attribute stored as a plain DNA field straight from or to a buffer of
# the field's own type, and convert item by item through RNA otherwise. Keyframe enums (interpolation,
# easing, handle types) are one unsigned byte each: uint8 buffers move them about 10 times faster than
# int32 ones (measured on 4.2, 5.0, 5.3). co and the handles have accessor functions in RNA: float32
# buffers are their fastest (float64 ones work but are about 4 times slower).
ENUM_BUFFER_DTYPE = np.uint8


def _get(keyframe_points, attribute: str, count: int, width: int = 1, dtype=np.float32) -> np.ndarray:
    buffer = np.empty(count * width, dtype=dtype)
    keyframe_points.foreach_get(attribute, buffer)
    return buffer.reshape(count, width) if width > 1 else buffer


def read_key_enum(keyframe_points, attribute: str, count: int) -> np.ndarray:
    """An enum attribute of every key as int32 (read through a uint8 buffer)."""
    return _get(keyframe_points, attribute, count, dtype=ENUM_BUFFER_DTYPE).astype(np.int32)


def read_easing_parameters(keyframe_points, interpolation: np.ndarray) -> Optional[np.ndarray]:
    """``back``, ``amplitude``, ``period`` of every key, float32 (K, 3), where a segment plays with them
    (BACK or ELASTIC); None on every other curve, which is nearly all of them."""
    if not np.isin(interpolation, INTERPOLATIONS_WITH_PARAMETERS).any():
        return None
    count = len(interpolation)
    return np.stack([_get(keyframe_points, name, count) for name in EASING_PARAMETER_NAMES], axis=1)


def read_fcurve_keys(fcurve, *, with_types: bool = True) -> CurveKeys:
    """Read all keyframes of one F-curve in bulk.

    Parameters
    ----------
    fcurve : bpy.types.FCurve
    with_types : bool
        Also read handle types, easing and selection (not needed to evaluate).

    Returns
    -------
    CurveKeys
        ``co``, ``handle_left``, ``handle_right`` float64 of shape (K, 2); ``interpolation`` and,
        with ``with_types``, ``handle_left_type``, ``handle_right_type``, ``easing`` int of shape
        (K,) and ``selected`` bool of shape (K,).
    """
    points = fcurve.keyframe_points
    count = len(points)
    # co and both handles in one float32 buffer, made float64 in one pass: views of one (3, K, 2) array,
    # which bad_keys checks in one scan.
    positions = np.empty((3, count, 2), dtype=np.float32)
    for row, attribute in enumerate(("co", "handle_left", "handle_right")):
        points.foreach_get(attribute, positions[row].reshape(-1))
    co, left, right = positions.astype(np.float64)
    interpolation = read_key_enum(points, "interpolation", count)
    extras = {}
    if with_types:
        extras = dict(
            handle_left_type=read_key_enum(points, "handle_left_type", count),
            handle_right_type=read_key_enum(points, "handle_right_type", count),
            easing=read_key_enum(points, "easing", count),
            selected=_get(points, "select_control_point", count).astype(bool),
            easing_parameters=read_easing_parameters(points, interpolation),
        )
    return CurveKeys(co, left, right, interpolation, fcurve.extrapolation == 'LINEAR', **extras)


def rotation_fcurves(target: RotationTarget, mode_or_property: Optional[str] = None) -> list:
    """The target's F-curves of one rotation property, by channel index (None where missing).

    Parameters
    ----------
    target : RotationTarget
    mode_or_property : str, optional
        A rotation mode or a property name; defaults to the target's current mode.

    Returns
    -------
    list of bpy.types.FCurve or None, length 3 (Euler) or 4
    """
    mode_or_property = mode_or_property or target.rotation_mode
    data_path = target.data_path(mode_or_property)
    container = action_compat.channel_container(target.owner)
    return [action_compat.find_fcurve(container, data_path, index)
            for index in range(channel_count(mode_or_property))]


def rotation_key_count(target: RotationTarget) -> int:
    """Keys of the target's rotation curves of its current mode, all channels together (nothing is read)."""
    return sum(len(fc.keyframe_points) for fc in rotation_fcurves(target) if fc is not None)


@dataclass(frozen=True)
class RotationKeys:
    """The keys of one rotation property of a target.

    Attributes
    ----------
    target : RotationTarget
    mode : str
        The rotation mode the keys were read for.
    channels : tuple of CurveKeys or None
        One per component (w/angle first for 4-channel modes); None for an unkeyed component.
    """

    target: RotationTarget
    mode: str
    channels: tuple

    @property
    def keyed_channels(self) -> tuple:
        """Per component: True when it has a curve with at least one key."""
        return tuple(c is not None and c.key_count > 0 for c in self.channels)

    @property
    def has_linear_extrapolation(self) -> bool:
        """Whether a keyed channel extrapolates linearly (the scene plays it beyond the keys, moving)."""
        return any(c is not None and c.key_count and c.linear_extrapolation for c in self.channels)

    def interpolation_at(self, frames) -> np.ndarray:
        """Per frame, the interpolation of the key at or before it (of the first keyed channel).

        Parameters
        ----------
        frames : ndarray, shape (N,)

        Returns
        -------
        ndarray of int32, shape (N,), as ``INTERPOLATION_VALUES``; BEZIER where nothing is keyed.
        """
        reference = next((channel for channel in self.channels if channel is not None and channel.key_count), None)
        if reference is None or reference.interpolation is None:
            return np.full(len(frames), INTERPOLATION_VALUES["BEZIER"], dtype=np.int32)
        key_frames = reference.frames
        index = np.clip(np.searchsorted(key_frames, frames + 1e-4, side="right") - 1, 0, len(key_frames) - 1)
        return np.asarray(reference.interpolation, dtype=np.int32)[index]


def read_rotation_keys(target: RotationTarget, mode: Optional[str] = None,
                       *, with_types: bool = True) -> RotationKeys:
    """Read the keys of the target's rotation curves for ``mode`` (default: its current mode)."""
    mode = mode or target.rotation_mode
    channels = tuple(None if fc is None else read_fcurve_keys(fc, with_types=with_types)
                     for fc in rotation_fcurves(target, mode))
    return RotationKeys(target, mode, channels)


@dataclass(frozen=True)
class BadKeys:
    """Keys of one curve that no edit may start from, and the first of them in a sentence.

    Attributes
    ----------
    count : int
        Keys with a NaN or infinite frame, value or handle coordinate, or (when none has) keys out of
        time order or on the frame of the key before.
    sentence : str
        Names the curve (data path and index), the first bad key (its index and frame) and the fix.
    """

    count: int
    sentence: str


# Blender stores an infinity set through RNA (``key.co[1] = float("inf")``) as the largest float32:
# that number counts as infinite too (no rotation curve means it, and evaluating it overflows).
_LARGEST_FLOAT32 = float(np.finfo(np.float32).max)


def _number(value) -> str:
    """A key coordinate for a message: 'NaN', 'inf', '-inf', or the number ('inf' for the largest float32)."""
    value = float(value)
    if np.isnan(value):
        return "NaN"
    if abs(value) >= _LARGEST_FLOAT32 and np.isfinite(value):
        return f"{'-' if value < 0 else ''}inf (stored as the largest float)"
    return f"{value:g}"


def _not_finite(array):
    """Per row of a (K, 2) array, shape (K,): a NaN, an infinity or the largest float32 in it."""
    return ~(np.abs(array) < _LARGEST_FLOAT32).all(axis=1)


def has_bad_number(array) -> bool:
    """Whether an array holds a NaN, an infinity or the largest float32: two reductions, no
    temporary array (a NaN makes max() NaN, and NaN compares False)."""
    if array is None or not len(array):
        return False
    return not (array.max() < _LARGEST_FLOAT32 and array.min() > -_LARGEST_FLOAT32)


def _any_bad_number(co, handles) -> bool:
    """has_bad_number of `co` or either handle: one scan where the three are the rows of one array (as
    read_fcurve_keys reads them)."""
    whole = co.base
    if (whole is not None and whole.shape == (3,) + co.shape and handles[0] is not None and handles[1] is not None
            and handles[0].base is whole and handles[1].base is whole):
        return has_bad_number(whole)
    return has_bad_number(co) or any(has_bad_number(h) for h in handles)


def bad_keys(curve_name: str, co, handle_left=None, handle_right=None) -> Optional[BadKeys]:
    """The keys of one curve that cannot be edited safely, or None when every key is fine.

    A key is bad when its frame, its value or a coordinate of one of its handles is NaN or infinite
    (Blender then plays NaN, or a curve shaped by the infinity; the largest float32 counts as
    infinite, as Blender stores an infinity set through RNA that way), or when its frame is not after the
    frame of the key before it: keys that scripts add with ``keyframe_points.add`` and ``foreach_set``
    stay in the order written until ``FCurve.update()``, and Blender plays them as stored, not in
    time order. A whole scan per array, no per-key Python loop.

    Parameters
    ----------
    curve_name : str
        How the message names the curve, e.g. ``pose.bones["Arm"].rotation_quaternion[2]``.
    co, handle_left, handle_right : array_like, shape (K, 2), optional handles

    Returns
    -------
    BadKeys or None
    """
    co = np.asarray(co)
    if not len(co):
        return None
    handles = [None if h is None else np.asarray(h) for h in (handle_left, handle_right)]
    if _any_bad_number(co, handles):
        bad = _not_finite(co)
        for handle in handles:
            if handle is not None:
                bad |= _not_finite(handle)
        key = int(np.argmax(bad))
        count = int(np.count_nonzero(bad))
        frame = float(co[key, 0])
        at = f"key {key} at frame {frame:g}" if abs(frame) < _LARGEST_FLOAT32 else f"key {key}"
        if _not_finite(co[key:key + 1])[0]:
            what = (f"has the frame {_number(frame)}" if not abs(frame) < _LARGEST_FLOAT32
                    else f"has the value {_number(co[key, 1])}")
            fix = "type a number into it (Graph Editor > Sidebar > F-Curve > Active Keyframe) or delete it"
        else:
            side = "left" if handles[0] is not None and _not_finite(handles[0][key:key + 1])[0] else "right"
            handle = handles[0 if side == "left" else 1][key]
            what = f"has its {side} handle at ({_number(handle[0])}, {_number(handle[1])})"
            fix = ("set its handle type to Auto Clamped (Graph Editor > Key > Handle Type) so that Blender "
                   "computes the handle again")
        more = f" ({count} keys of this curve are NaN or infinite)" if count > 1 else ""
        return BadKeys(count, f"{curve_name}: {at} {what}{more}: {fix}")
    frames = co[:, 0]
    increasing = frames[1:] > frames[:-1]
    if increasing.all():
        return None
    out = ~increasing
    first = int(np.argmax(out))
    previous, key = float(frames[first]), float(frames[first + 1])
    if key == previous:
        what = f"keys {first} and {first + 1} are both at frame {key:g}"
    else:
        what = f"key {first + 1} at frame {key:g} comes after key {first} at frame {previous:g}"
    count = int(np.count_nonzero(out))
    more = f" ({count} keys of this curve are out of order or repeated)" if count > 1 else ""
    return BadKeys(count, f"{curve_name}: {what}{more}; Blender plays such keys as stored, not in time order: "
                          "sort them first with fcurve.update() in Python (it sorts the keys, and of keys "
                          "on one frame keeps the last one stored)")


@dataclass(frozen=True)
class RotationAnimationInfo:
    """What a user (or an operator's validation) needs to know about a target's rotation animation.

    Attributes
    ----------
    target : RotationTarget
        The target described.
    mode : str
        The target's rotation mode.
    keyed_channels : tuple of bool
        For the current mode's property: which components have keys.
    animated_properties : tuple of str
        Rotation properties with curves that animate (keys or F-curve modifiers), in any mode (a mode
        switch leaves stale curves behind).
    driven_channels : tuple of int
        Components of the current mode's property driven by a driver (drivers override keys).
    channels_with_modifiers : tuple of int
        Components whose curves have F-curve modifiers.
    muted_channels : tuple of int
        Components whose curves are muted.
    bad_keys : str or None
        The first key of the current mode's curves that no edit may start from (:func:`bad_keys`: a NaN
        or infinite frame, value or handle; or, on a curve without those, keys out of time order or
        repeated), in a sentence that names the curve, the key, its frame and the fix.
    key_frame_range : tuple
        (first, last) keyed frame of the current mode's curves; () without keys or with bad keys.
    key_count : int
        Keys on the current mode's curves, all components together.
    editable : bool
        False when the action is linked or a non-editable override.
    not_editable_reason : str or None
        Why, in a sentence for the user.
    empty_curves : tuple of str
        Rotation curves of any mode with no keys and no modifiers ("rotation_euler[0]"): Blender plays
        nothing from them (scripts leave them, with ``fcurves.new`` and no keys).
    """

    target: RotationTarget
    mode: str
    keyed_channels: tuple
    animated_properties: tuple
    driven_channels: tuple
    channels_with_modifiers: tuple
    muted_channels: tuple
    key_count: int
    editable: bool
    not_editable_reason: Optional[str]
    bad_keys: Optional[str] = None
    key_frame_range: tuple = ()
    empty_curves: tuple = ()

    @property
    def is_keyed(self) -> bool:
        return any(self.keyed_channels)


def rotation_mode_animation(target: RotationTarget) -> Optional[str]:
    """What animates the target's ``rotation_mode`` (a phrase: "the curve rotation_mode in its action
    Walk", "a driver"), or None when nothing does.

    Blender lets an F-curve or a driver key the mode itself: the played rotation then switches between
    the curves of two modes as the frames go by, which no edit of one mode's curves can keep. Looked
    for in the ID's active action, its NLA strips' actions and its drivers.
    """
    data_path = target.path_prefix + "rotation_mode"
    owner = target.owner
    action = action_compat.action_of(owner)
    if action_compat.find_fcurve(action_compat.channel_container(owner), data_path, 0) is not None:
        return f"the curve {data_path} in its action {action.name}"
    for strip_action, slot in action_compat.nla_actions(owner):
        if action_compat.find_fcurve(action_compat.action_container(strip_action, slot), data_path, 0) is not None:
            return f"the curve {data_path} in its NLA action {strip_action.name}"
    animation_data = owner.animation_data
    if animation_data is not None and animation_data.drivers.find(data_path) is not None:
        return f"a driver on {data_path}"
    return None


def _animates(fcurve) -> bool:
    """Whether Blender plays anything from an F-curve: it has keys, or modifiers (which need none)."""
    return fcurve is not None and bool(len(fcurve.keyframe_points) or len(fcurve.modifiers))


class _CurveFacts:
    """What :func:`inspect_rotation` learns from one mode's curves, channel by channel."""

    def __init__(self):
        self.keyed, self.with_modifiers, self.muted = [], [], []
        self.key_count = 0
        self.first_bad, self.first_frame, self.last_frame = None, np.inf, -np.inf

    def add(self, index, fcurve, known):
        """Take in channel `index`'s curve (or None) with its keys if the caller read them (or None)."""
        count = 0 if fcurve is None else len(fcurve.keyframe_points)
        self.keyed.append(count > 0)
        if fcurve is None:
            return
        self.key_count += count
        for flagged, applies in ((self.with_modifiers, len(fcurve.modifiers)), (self.muted, fcurve.mute)):
            if applies:
                flagged.append(index)
        if count:
            self._add_keys(index, fcurve, count, known)

    def _add_keys(self, index, fcurve, count, known):
        if known is None or known.key_count != count:
            points = fcurve.keyframe_points
            known = CurveKeys(_get(points, "co", count, 2), _get(points, "handle_left", count, 2),
                              _get(points, "handle_right", count, 2), None)
        bad = bad_keys(f"{fcurve.data_path}[{index}]", known.co, known.handle_left, known.handle_right)
        if bad is not None:
            self.first_bad = self.first_bad or bad.sentence
        else:
            self.first_frame = min(self.first_frame, float(known.co[0, 0]))
            self.last_frame = max(self.last_frame, float(known.co[-1, 0]))

    @property
    def key_frame_range(self) -> tuple:
        return () if self.first_bad is not None or self.first_frame > self.last_frame else (self.first_frame,
                                                                                             self.last_frame)


def _animated_and_empty(target, prop, curves):
    """(properties whose curves Blender plays, 'prop[i]' of curves that exist but play nothing)."""
    container = action_compat.channel_container(target.owner)
    curves_of = {p: curves if p == prop else [action_compat.find_fcurve(container, target.data_path(p), i)
                                              for i in range(channel_count(p))] for p in ROTATION_PROPERTIES}
    animated = tuple(p for p, found in curves_of.items() if any(_animates(fcurve) for fcurve in found))
    empty = tuple(f"{p}[{i}]" for p, found in curves_of.items() for i, fcurve in enumerate(found)
                  if fcurve is not None and not _animates(fcurve))
    return animated, empty


def _driven_channels(target, prop) -> tuple:
    animation_data = target.owner.animation_data
    if animation_data is None:
        return ()
    data_path = target.data_path(prop)
    return tuple(i for i in range(channel_count(prop)) if animation_data.drivers.find(data_path, index=i) is not None)


def inspect_rotation(target: RotationTarget, keys: Optional[RotationKeys] = None) -> RotationAnimationInfo:
    """Describe the target's rotation animation without changing anything.

    Parameters
    ----------
    target : RotationTarget
    keys : RotationKeys, optional
        The keys of the target's current mode, when the caller has read them already (they are
        then not read again to look for bad keys).
    """
    mode = target.rotation_mode
    if keys is not None and keys.mode != mode:
        keys = None
    prop = rotation_property(mode)
    curves = rotation_fcurves(target, mode)
    facts = _CurveFacts()
    for index, fcurve in enumerate(curves):
        facts.add(index, fcurve, None if keys is None else keys.channels[index])
    animated, empty = _animated_and_empty(target, prop, curves)
    reason = action_compat.action_not_editable_reason(action_compat.action_of(target.owner))
    return RotationAnimationInfo(
        target=target, mode=mode, keyed_channels=tuple(facts.keyed), animated_properties=animated,
        driven_channels=_driven_channels(target, prop), channels_with_modifiers=tuple(facts.with_modifiers),
        muted_channels=tuple(facts.muted), key_count=facts.key_count,
        editable=reason is None, not_editable_reason=reason,
        bad_keys=facts.first_bad, empty_curves=empty, key_frame_range=facts.key_frame_range)
