# SPDX-License-Identifier: GPL-3.0-or-later
"""What a glTF runtime plays of a rotation sampler: the glTF 2.0 specification's interpolation, as
three.js's AnimationMixer does it. Pure numpy, no bpy.

- LINEAR: spherical linear interpolation along the shortest path between the two keys (three.js
  ``Quaternion.slerpFlat``: the second key is negated when the two are more than 180 degrees apart as
  quaternions).
- CUBICSPLINE: each of the four components on its own, a cubic Hermite spline through the key values
  with the in- and out-tangents scaled by the interval, then normalised; no sign handling (a key with
  the other sign makes the spline swing through the opposite pose).
- STEP: the value of the last key at or before the time, times compared as the float32 numbers the
  file stores (a key at 13/24 s is stored a little later than 13/24).
- Outside the keys the first or last value is held (clamped).

Quaternions here are in glTF's order (x, y, z, w): the sampler's own numbers.
"""

import numpy as np

from ..rotmath import slerp

INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")


def _key_values(values, interpolation, key_count):
    """(values, in_tangents, out_tangents) of a sampler's output, each shape (K, 4)."""
    values = np.asarray(values, dtype=np.float64).reshape(-1, 4)
    if interpolation != "CUBICSPLINE":
        return values, None, None
    triplets = values.reshape(key_count, 3, 4)  # glTF stores in-tangent, value, out-tangent per key
    return triplets[:, 1], triplets[:, 0], triplets[:, 2]


def _intervals(key_times, times):
    """Per time, the index i of the key interval [t_i, t_i+1) that holds it (clamped to the ends) and
    whether the time lies before the first or from the last key on (where the end value is held)."""
    last = len(key_times) - 1
    index = np.searchsorted(key_times, times, side="right") - 1  # key_times[index] <= t
    held = (index < 0) | (index >= last)
    return np.clip(index, 0, max(last - 1, 0)), held


def sample_rotation(key_times, values, interpolation, times):
    """The rotation a glTF runtime plays at `times` from one rotation sampler.

    Parameters
    ----------
    key_times : array_like, shape (K,)
        The sampler's input, in seconds (read as float32, as the file stores them), increasing.
    values : array_like, shape (K, 4) or, for CUBICSPLINE, (3 K, 4)
        The sampler's output, (x, y, z, w) per key (CUBICSPLINE: in-tangent, value, out-tangent).
    interpolation : {"LINEAR", "STEP", "CUBICSPLINE"}
    times : array_like, shape (N,)
        Seconds at which the clip is played.

    Returns
    -------
    ndarray, shape (N, 4)
        Unit quaternions (x, y, z, w).

    Examples
    --------
    Halfway between no turn and a 90-degree turn about z is 45 degrees; past the last key the last
    value is held; STEP holds a key's value until the next key:

    >>> import numpy as np
    >>> quarter = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> q = sample_rotation([0.0, 1.0], [[0, 0, 0, 1], quarter], "LINEAR", [0.5, 2.0])
    >>> np.round(np.degrees(2 * np.arctan2(q[:, 2], q[:, 3])), 4).tolist()
    [45.0, 90.0]
    >>> sample_rotation([0.0, 1.0], [[0, 0, 0, 1], quarter], "STEP", [0.99]).round(4).tolist()
    [[0.0, 0.0, 0.0, 1.0]]
    """
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"unknown glTF interpolation {interpolation!r}: one of {', '.join(INTERPOLATIONS)}")
    key_times = np.asarray(key_times, dtype=np.float32).astype(np.float64)
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if len(key_times) == 0:
        raise ValueError("a glTF sampler without keys plays nothing")
    key_values, in_tangents, out_tangents = _key_values(values, interpolation, len(key_times))
    index, held = _intervals(key_times, times)
    if len(key_times) == 1:
        return _normalised(np.repeat(key_values[:1], len(times), axis=0))
    start, end = key_times[index], key_times[index + 1]
    fraction = np.clip((times - start) / (end - start), 0.0, 1.0)
    if interpolation == "STEP":
        played = key_values[index].copy()
    elif interpolation == "LINEAR":
        played = slerp(key_values[index], key_values[index + 1], fraction)
    else:
        played = _hermite(key_values, in_tangents, out_tangents, index, fraction, (end - start)[:, None])
    after = held & (times >= key_times[-1])
    played[held] = np.where(after[held, None], key_values[-1], key_values[0])
    return _normalised(played)


def _hermite(key_values, in_tangents, out_tangents, index, fraction, span):
    """The glTF cubic spline per component (tangents times the interval), not yet normalised."""
    p, pp = fraction[:, None], fraction[:, None] ** 2
    ppp = pp * p
    s2 = -2.0 * ppp + 3.0 * pp
    s3 = ppp - pp
    s0 = 1.0 - s2
    s1 = s3 - pp + p
    return (s0 * key_values[index] + s1 * out_tangents[index] * span
            + s2 * key_values[index + 1] + s3 * in_tangents[index + 1] * span)


def _normalised(q):
    length = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.divide(q, length, out=np.tile([0.0, 0.0, 0.0, 1.0], (len(q), 1)), where=length > 0.0)
