"""Find and read rotation F-curves in bulk (``foreach_get`` on float32 buffers, no per-key loop)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import action_compat
from .curve_eval import CurveKeys
from .targets import ROTATION_PROPERTIES, RotationTarget, channel_count, rotation_property

__all__ = [
    "read_fcurve_keys",
    "rotation_fcurves",
    "RotationKeys",
    "read_rotation_keys",
    "RotationAnimationInfo",
    "inspect_rotation",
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
    co = _get(points, "co", count, 2).astype(np.float64)
    left = _get(points, "handle_left", count, 2).astype(np.float64)
    right = _get(points, "handle_right", count, 2).astype(np.float64)
    interpolation = read_key_enum(points, "interpolation", count)
    extras = {}
    if with_types:
        extras = dict(
            handle_left_type=read_key_enum(points, "handle_left_type", count),
            handle_right_type=read_key_enum(points, "handle_right_type", count),
            easing=read_key_enum(points, "easing", count),
            selected=_get(points, "select_control_point", count).astype(bool),
        )
    return CurveKeys(co.reshape(count, 2), left.reshape(count, 2), right.reshape(count, 2),
                     interpolation, fcurve.extrapolation == 'LINEAR', **extras)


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


def read_rotation_keys(target: RotationTarget, mode: Optional[str] = None,
                       *, with_types: bool = True) -> RotationKeys:
    """Read the keys of the target's rotation curves for ``mode`` (default: its current mode)."""
    mode = mode or target.rotation_mode
    channels = tuple(None if fc is None else read_fcurve_keys(fc, with_types=with_types)
                     for fc in rotation_fcurves(target, mode))
    return RotationKeys(target, mode, channels)


@dataclass(frozen=True)
class RotationAnimationInfo:
    """What a user (or an operator's validation) needs to know about a target's rotation animation.

    Attributes
    ----------
    target : RotationTarget
    mode : str
        The target's rotation mode.
    keyed_channels : tuple of bool
        For the current mode's property: which components have keys.
    animated_properties : tuple of str
        Rotation properties with curves, in any mode (a mode switch leaves stale curves behind).
    driven_channels : tuple of int
        Components of the current mode's property driven by a driver (drivers override keys).
    channels_with_modifiers : tuple of int
        Components whose curves have F-curve modifiers.
    muted_channels : tuple of int
        Components whose curves are muted.
    nan_key_count : int
        Keys of the current mode's curves whose frame or value is NaN.
    key_count : int
        Keys on the current mode's curves, all components together.
    editable : bool
        False when the action is linked or a non-editable override.
    not_editable_reason : str or None
        Why, in a sentence for the user.
    ungrouped_channels : tuple of int
        Components whose curves are in no group.
    """

    target: RotationTarget
    mode: str
    keyed_channels: tuple
    animated_properties: tuple
    driven_channels: tuple
    channels_with_modifiers: tuple
    muted_channels: tuple
    nan_key_count: int
    key_count: int
    editable: bool
    not_editable_reason: Optional[str]
    ungrouped_channels: tuple = field(default=())

    @property
    def is_keyed(self) -> bool:
        return any(self.keyed_channels)


def inspect_rotation(target: RotationTarget, keys: Optional[RotationKeys] = None) -> RotationAnimationInfo:
    """Describe the target's rotation animation without changing anything.

    Parameters
    ----------
    target : RotationTarget
    keys : RotationKeys, optional
        The keys of the target's current mode, when the caller has read them already (they are
        then not read again to count NaN keys).
    """
    mode = target.rotation_mode
    if keys is not None and keys.mode != mode:
        keys = None
    prop = rotation_property(mode)
    container = action_compat.channel_container(target.owner)
    curves = rotation_fcurves(target, mode)

    keyed, with_modifiers, muted, ungrouped = [], [], [], []
    nan_keys = key_count = 0
    for index, fcurve in enumerate(curves):
        count = 0 if fcurve is None else len(fcurve.keyframe_points)
        keyed.append(count > 0)
        if fcurve is None:
            continue
        key_count += count
        if len(fcurve.modifiers):
            with_modifiers.append(index)
        if fcurve.mute:
            muted.append(index)
        if fcurve.group is None:
            ungrouped.append(index)
        if count:
            known = None if keys is None else keys.channels[index]
            co = _get(fcurve.keyframe_points, "co", count, 2) if known is None or known.key_count != count \
                else known.co
            if np.isnan(co.sum()):  # one pass for the usual answer, none (+inf and -inf also sum to
                # NaN: the count then finds no NaN key)
                nan_keys += int(np.count_nonzero(np.isnan(co).any(axis=1)))

    animated = tuple(p for p in ROTATION_PROPERTIES
                     if (any(fcurve is not None for fcurve in curves) if p == prop else
                         any(action_compat.find_fcurve(container, target.data_path(p), i) is not None
                             for i in range(channel_count(p)))))

    driven = []
    animation_data = target.owner.animation_data
    if animation_data is not None:
        data_path = target.data_path(prop)
        driven = [i for i in range(channel_count(prop))
                  if animation_data.drivers.find(data_path, index=i) is not None]

    action = action_compat.action_of(target.owner)
    reason = action_compat.action_not_editable_reason(action)
    return RotationAnimationInfo(
        target=target, mode=mode, keyed_channels=tuple(keyed), animated_properties=animated,
        driven_channels=tuple(driven), channels_with_modifiers=tuple(with_modifiers),
        muted_channels=tuple(muted), nan_key_count=nan_keys, key_count=key_count,
        editable=reason is None, not_editable_reason=reason, ungrouped_channels=tuple(ungrouped))
