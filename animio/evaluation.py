"""Evaluate F-curves and whole rotations at many frames, in numpy, as Blender would.

The vectorized evaluator of ``curve_eval`` does the work; the few (curve, frame) pairs it cannot
reproduce exactly (easing interpolations, Bezier segments with overlapping handles, curves with
modifiers or baked samples) are evaluated with ``FCurve.evaluate``, one call each. Only the action's
F-curves are evaluated: drivers and the NLA stack are not (``inspect_rotation`` reports drivers).
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from .curve_eval import evaluate_curves, keyed_frames_union
from .reading import read_fcurve_keys, rotation_fcurves
from .targets import AXIS_ANGLE, QUATERNION, RotationTarget

__all__ = [
    "evaluate_fcurves",
    "evaluate_rotation",
    "normalize_rotation",
    "rotation_keyed_frames",
]

# Blender's normalize_v3 treats an axis with a squared length at or below this as zero.
_ZERO_AXIS_SQUARED = 1.0e-35


def evaluate_fcurves(fcurves: Sequence, frames) -> np.ndarray:
    """Evaluate F-curves at many frames, matching ``FCurve.evaluate``.

    Parameters
    ----------
    fcurves : sequence of bpy.types.FCurve, length C
    frames : array_like, shape (N,)

    Returns
    -------
    ndarray of float64, shape (C, N)
    """
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    fcurves = list(fcurves)
    keys = []
    whole_curve_fallback = np.zeros(len(fcurves), dtype=bool)
    for i, fcurve in enumerate(fcurves):
        keys.append(read_fcurve_keys(fcurve, with_types=False))
        # Modifiers reshape the curve and baked curves have samples instead of keys: Blender's job.
        if len(fcurve.modifiers) or (len(fcurve.keyframe_points) == 0 and len(fcurve.sampled_points)):
            whole_curve_fallback[i] = True
    values, needs_fallback = evaluate_curves(keys, frames)
    needs_fallback[whole_curve_fallback] = True
    for curve_index, frame_index in zip(*np.nonzero(needs_fallback)):
        values[curve_index, frame_index] = fcurves[curve_index].evaluate(float(frames[frame_index]))
    return values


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
    values = np.array(values, dtype=np.float64)
    if mode == QUATERNION:
        norm = np.linalg.norm(values, axis=1)
        zero = norm == 0.0
        values[~zero] /= norm[~zero, None]
        values[zero] = (0.0, 1.0, 0.0, 0.0)
    elif mode == AXIS_ANGLE:
        squared = np.einsum("ij,ij->i", values[:, 1:], values[:, 1:])
        zero = squared <= _ZERO_AXIS_SQUARED
        values[~zero, 1:] /= np.sqrt(squared[~zero])[:, None]
        values[zero] = (0.0, 0.0, 1.0, 0.0)
    return values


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
    mode = mode or target.rotation_mode
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    current = target.current_value(mode)
    values = np.repeat(current[None, :], frames.shape[0], axis=0)
    curves = rotation_fcurves(target, mode)
    animating = [i for i, fc in enumerate(curves)
                 if fc is not None and not fc.mute and len(fc.keyframe_points) + len(fc.sampled_points)]
    if animating:
        values[:, animating] = evaluate_fcurves([curves[i] for i in animating], frames).T
    return normalize_rotation(values, mode) if normalize else values


def rotation_keyed_frames(target: RotationTarget, mode: Optional[str] = None) -> np.ndarray:
    """Sorted unique frames keyed on any component of the target's rotation, shape (M,)."""
    curves = rotation_fcurves(target, mode or target.rotation_mode)
    return keyed_frames_union([None if fc is None else read_fcurve_keys(fc, with_types=False)
                               for fc in curves])
