"""Evaluate F-curves and whole rotations at many frames, in numpy, as Blender would.

The vectorized evaluator of ``curve_eval`` does the work; the few (curve, frame) pairs it cannot
reproduce exactly (easing interpolations, Bezier segments with overlapping handles, curves with
modifiers or baked samples) are evaluated with ``FCurve.evaluate``, one call each. Only the action's
F-curves are evaluated: drivers and the NLA stack are not (``inspect_rotation`` reports drivers).
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ..rotmath._blocks import NORMALIZE_BLOCK_ROWS
from ..curvemath.curve_eval import CONSTANT, LINEAR, CurveKeys, PreparedCurves, evaluate_curves, keyed_frames_union
from .reading import RotationKeys, read_key_enum, read_fcurve_keys, rotation_fcurves
from .targets import AXIS_ANGLE, QUATERNION, RotationTarget

__all__ = [
    "evaluate_fcurves",
    "evaluate_rotation",
    "normalize_rotation",
    "rotation_keyed_frames",
    "RotationSource",
    "RotationSourceGroup",
]

# Blender's normalize_v3 treats an axis with a squared length at or below this as zero.
_ZERO_AXIS_SQUARED = 1.0e-35


def evaluate_fcurves(fcurves: Sequence, frames, *, frame_major: bool = False) -> np.ndarray:
    """Evaluate F-curves at many frames, matching ``FCurve.evaluate``.

    Parameters
    ----------
    fcurves : sequence of bpy.types.FCurve, length C
    frames : array_like, shape (N,)
    frame_major : bool
        Return shape (N, C) instead (one row per frame; no copy when the curves share key frames).

    Returns
    -------
    ndarray of float64, shape (C, N)
    """
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    fcurves = list(fcurves)
    keys = []
    whole_curve_fallback = np.zeros(len(fcurves), dtype=bool)
    for i, fcurve in enumerate(fcurves):
        keys.append(_keys_to_evaluate(fcurve))
        # Modifiers reshape the curve and baked curves have samples instead of keys: Blender's job.
        if len(fcurve.modifiers) or (len(fcurve.keyframe_points) == 0 and len(fcurve.sampled_points)):
            whole_curve_fallback[i] = True
    if not frame_major:
        values, needs_fallback = evaluate_curves(keys, frames)
        needs_fallback[whole_curve_fallback] = True
        for curve_index, frame_index in zip(*np.nonzero(needs_fallback)):
            values[curve_index, frame_index] = fcurves[curve_index].evaluate(float(frames[frame_index]))
        return values
    values, needs_fallback = PreparedCurves(keys).evaluate(frames, frame_major=True)  # (N, C) each
    needs_fallback = needs_fallback.copy()
    needs_fallback[:, whole_curve_fallback] = True
    if needs_fallback.any():
        values = values.copy()
        for frame_index, curve_index in zip(*np.nonzero(needs_fallback)):
            values[frame_index, curve_index] = fcurves[curve_index].evaluate(float(frames[frame_index]))
    return values


def _keys_to_evaluate(fcurve) -> CurveKeys:
    """``read_fcurve_keys(fcurve, with_types=False)`` as far as evaluation can tell.

    Curves whose keys are all LINEAR or CONSTANT (dense bakes) never use their handles, so those are
    not read: the keys' own positions stand in for them.
    """
    points = fcurve.keyframe_points
    count = len(points)
    interpolation = read_key_enum(points, "interpolation", count)
    if count == 0:
        return read_fcurve_keys(fcurve, with_types=False)

    def get(attribute):
        buffer = np.empty(count * 2, dtype=np.float32)  # float32: the fast path of foreach_get
        points.foreach_get(attribute, buffer)
        return buffer.astype(np.float64).reshape(count, 2)

    co = get("co")
    if np.all((interpolation == LINEAR) | (interpolation == CONSTANT)):
        left = right = co
    else:
        left, right = get("handle_left"), get("handle_right")
    return CurveKeys(co, left, right, interpolation, fcurve.extrapolation == 'LINEAR')


def normalize_rotation(values: np.ndarray, mode: str) -> np.ndarray:
    """Normalize rotations the way Blender does when it evaluates an object or a bone.

    Quaternions are scaled to unit length, and an all-zero quaternion becomes (0, 1, 0, 0), a
    180-degree turn about X. An axis-angle's axis is scaled to unit length, and a zero axis gives
    the identity, written (0, 0, 1, 0). Euler angles are returned unchanged.

    Parameters
    ----------
    values : ndarray, shape (N, 4) or (N, 3)
    mode : str

    Returns
    -------
    ndarray of float64, same shape
    """
    return normalize_rotation_in_place(np.array(values, dtype=np.float64), mode)


def normalize_rotation_in_place(values: np.ndarray, mode: str) -> np.ndarray:
    """normalize_rotation on a C-contiguous float64 array of shape (N, C), in place; returns it."""
    if mode == QUATERNION or mode == AXIS_ANGLE:
        # by blocks of rows, whose temporaries stay in the processor's cache
        for start in range(0, values.shape[0], _NORMALIZE_BLOCK):
            _normalize_rows(values[start:start + _NORMALIZE_BLOCK], mode)
    return values


_NORMALIZE_BLOCK = NORMALIZE_BLOCK_ROWS


def _normalize_rows(values: np.ndarray, mode: str) -> None:
    """normalize_rotation_in_place of some rows, a quaternion or axis-angle mode."""
    if mode == QUATERNION:
        # |q| summed column by column (the order np.linalg.norm uses), without its slow reduction.
        norm = np.sqrt(values[:, 0] * values[:, 0] + values[:, 1] * values[:, 1]
                       + values[:, 2] * values[:, 2] + values[:, 3] * values[:, 3])
        zero = norm == 0.0
        if zero.any():
            norm[zero] = 1.0
            values /= norm[:, None]
            values[zero] = (0.0, 1.0, 0.0, 0.0)
        else:
            values /= norm[:, None]
    elif mode == AXIS_ANGLE:
        squared = values[:, 1] * values[:, 1] + values[:, 2] * values[:, 2] + values[:, 3] * values[:, 3]
        zero = squared <= _ZERO_AXIS_SQUARED
        squared[zero] = 1.0
        values[:, 1:] /= np.sqrt(squared)[:, None]
        values[zero] = (0.0, 0.0, 1.0, 0.0)


def evaluate_rotation(target: RotationTarget, frames, mode: Optional[str] = None,
                      *, normalize: bool = True) -> np.ndarray:
    """The target's rotation at many frames, from its curves of one mode.

    Each component is evaluated from its own curve, so channels keyed on different frames are
    fine. A component without a curve, with an empty curve or with a muted curve keeps the
    property's current value, as it does in Blender.

    Parameters
    ----------
    target : RotationTarget
    frames : array_like, shape (N,)
    mode : str, optional
        Which property's curves to evaluate; defaults to the target's rotation mode.
    normalize : bool
        Normalize quaternions and axis-angle axes as Blender does (see ``normalize_rotation``).
        False returns the raw property values.

    Returns
    -------
    ndarray of float64, shape (N, 4) for QUATERNION (w, x, y, z) and AXIS_ANGLE (angle, x, y, z),
    (N, 3) for the Euler orders (x, y, z angles in radians).
    """
    return RotationSource(target, mode).evaluate(frames, normalize=normalize)


class RotationSource:
    """A target's rotation curves of one mode, read once, then evaluated from memory.

    The keys are read in bulk once; :meth:`evaluate` then gives the rotation at any frames, as
    often as needed, also after the F-curves have been rewritten or removed (a conversion replaces
    them). Only the (curve, frame) pairs the numpy evaluator leaves to Blender (``curve_eval``:
    easings, overlapping handles; curves with modifiers or baked samples) need the F-curves: while
    attached, :meth:`evaluate` asks ``FCurve.evaluate`` for them; :meth:`prefetch` does that ahead
    for frames that will be needed later; after :meth:`detach` the F-curves are never touched again
    and pairs not fetched before are NaN. :class:`RotationSourceGroup` evaluates many at once.

    Parameters
    ----------
    target : RotationTarget
    mode : str, optional
        Which property's curves; defaults to the target's rotation mode.
    known_keys : sequence of (CurveKeys or None), optional
        Per component, keys already known to be what Blender holds (``WriteResult.stored`` of the
        write that made the curve): used instead of reading that curve again.
    with_types : bool
        Also read the keys' handle types, easing and selection (for a snapshot of the curves).

    Attributes
    ----------
    target : RotationTarget
    mode : str
    keys : RotationKeys
        The keys of every channel (muted ones too; None where there is no curve).
    current : ndarray, shape (3,) or (4,)
        The property's value, which channels without an animating curve keep.
    """

    def __init__(self, target: RotationTarget, mode: Optional[str] = None, known_keys: Sequence = (),
                 with_types: bool = False):
        self.target = target
        self.mode = mode or target.rotation_mode
        curves = rotation_fcurves(target, self.mode)
        known_keys = tuple(known_keys) + (None,) * (len(curves) - len(known_keys))
        channels = tuple(None if fc is None else read_fcurve_keys(fc, with_types=with_types) if known is None
                         else known for fc, known in zip(curves, known_keys))
        self.keys = RotationKeys(target, self.mode, channels)
        self.current = target.current_value(self.mode)
        self.animating = tuple(i for i, fc in enumerate(curves)
                               if fc is not None and not fc.mute
                               and (channels[i].key_count or len(fc.sampled_points)))
        self._fcurves = [curves[i] for i in self.animating]
        # Modifiers reshape the curve and baked curves have samples instead of keys: Blender's job.
        self.whole_curve_fallback = np.array(
            [bool(len(fc.modifiers)) or channels[i].key_count == 0
             for i, fc in zip(self.animating, self._fcurves)], dtype=bool)
        self._fetched = [dict() for _ in self.animating]  # per animating curve: float32 frame -> value
        self._keyed_frames = None
        self._group = None

    @property
    def attached(self) -> bool:
        """Whether the F-curves may still be asked (see :meth:`detach`)."""
        return self._fcurves is not None

    @property
    def keyed_frames(self) -> np.ndarray:
        """Sorted unique frames keyed on any component, shape (M,) (as ``rotation_keyed_frames``)."""
        if self._keyed_frames is None:
            self._keyed_frames = keyed_frames_union(self.keys.channels)
        return self._keyed_frames

    def detach(self) -> None:
        """Never touch the F-curves again: call before they are rewritten or removed."""
        self._fcurves = None  # a removed FCurve reads garbage on 4.5+; keep no reference

    def forget_evaluator(self) -> None:
        """Let go of the prepared evaluation of these keys (some tens of bytes per key): built again when
        next needed. For sources kept while many others are worked on (the keys stay, and what was fetched)."""
        self._group = None

    def prefetch(self, frames) -> None:
        """Evaluate with Blender, now, the pairs at `frames` that will need it (see the class)."""
        if not self.animating or not self.attached:
            return
        frames = np.asarray(frames, dtype=np.float64).reshape(-1)
        needed = self._single().prepared.structural_fallback(frames)
        needed[self.whole_curve_fallback] = True
        for curve_index, frame_index in zip(*np.nonzero(needed)):
            self.fetch(curve_index, frames[frame_index])

    def evaluate(self, frames, *, normalize: bool = True) -> np.ndarray:
        """The rotation at `frames`, shape (N, 4) or (N, 3), as :func:`evaluate_rotation` gives it.

        After :meth:`detach`, pairs that need Blender and were not fetched before are NaN.
        """
        return self._single().evaluate(frames, normalize=normalize)[:, 0]

    def fetch(self, curve_index: int, frame) -> float:
        """Blender's value of animating curve `curve_index` at `frame` (fetched once; NaN once detached)."""
        fetched = self._fetched[curve_index]
        key = float(np.float32(frame))
        if key not in fetched:
            if not self.attached:
                return np.nan
            fetched[key] = self._fcurves[curve_index].evaluate(float(frame))
        return fetched[key]

    def _single(self) -> "RotationSourceGroup":
        if self._group is None:
            self._group = RotationSourceGroup([self])
        return self._group


class RotationSourceGroup:
    """Several :class:`RotationSource` of one mode, evaluated together in one vectorized pass.

    Parameters
    ----------
    sources : sequence of RotationSource, length B
        All of the same mode.
    """

    def __init__(self, sources: Sequence[RotationSource]):
        self.sources = list(sources)
        modes = {source.mode for source in self.sources}
        if len(modes) > 1:
            raise ValueError(f"sources of one mode only, got {sorted(modes)}")
        self.mode = modes.pop() if modes else QUATERNION
        self.channel_count = len(self.sources[0].current) if self.sources else 4
        curves, columns, owners = [], [], []
        for b, source in enumerate(self.sources):
            curves += [source.keys.channels[i] for i in source.animating]
            columns += [b * self.channel_count + i for i in source.animating]
            owners += [(source, local) for local in range(len(source.animating))]
        self.prepared = PreparedCurves(curves)
        self._columns = np.array(columns, dtype=np.int64)
        self._owners = owners
        self._whole_curve_fallback = (np.concatenate([source.whole_curve_fallback for source in self.sources])
                                      if curves else np.zeros(0, dtype=bool))
        self._current = (np.stack([source.current for source in self.sources]) if self.sources
                         else np.zeros((0, self.channel_count)))

    def evaluate(self, frames, *, normalize: bool = True) -> np.ndarray:
        """Every source's rotation at `frames`, shape (N, B, C); see :meth:`RotationSource.evaluate`."""
        frames = np.asarray(frames, dtype=np.float64).reshape(-1)
        frame_count, width = frames.shape[0], len(self.sources) * self.channel_count
        if not self.sources:
            return np.zeros((frame_count, 0, self.channel_count))
        if len(self._columns):
            curve_values, needs_fallback = self.prepared.evaluate(frames, frame_major=True)  # (N, curves)
            if self._whole_curve_fallback.any():
                needs_fallback[:, self._whole_curve_fallback] = True
            if needs_fallback.any():  # (rare: a scan for the pairs only then)
                for frame_index, curve_index in zip(*np.nonzero(needs_fallback)):
                    source, local = self._owners[curve_index]
                    curve_values[frame_index, curve_index] = source.fetch(local, frames[frame_index])
        if len(self._columns) == width:  # every channel animated: the curves' values are the rotation
            values = curve_values
        else:
            values = np.repeat(self._current.reshape(1, width), frame_count, axis=0)
            if len(self._columns):
                values[:, self._columns] = curve_values
        values = values.reshape(frame_count * len(self.sources), self.channel_count)
        if normalize:
            normalize_rotation_in_place(values, self.mode)
        return values.reshape(frame_count, len(self.sources), self.channel_count)


def rotation_keyed_frames(target: RotationTarget, mode: Optional[str] = None) -> np.ndarray:
    """Sorted unique frames keyed on any component of the target's rotation, shape (M,)."""
    curves = rotation_fcurves(target, mode or target.rotation_mode)
    return keyed_frames_union([None if fc is None else read_fcurve_keys(fc, with_types=False)
                               for fc in curves])
