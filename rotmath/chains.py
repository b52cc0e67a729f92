"""Bone chains: where an armature's bone heads and tips are for a local pose, as Blender poses them, and
how far a rotation error at one bone can move the tips below it.

Blender poses a bone from its parent (``BKE_armature_where_is_bone`` with the default inheritance:
rotation and full scale inherited, location in the bone's own space)::

    pose[root]  = rest[root] @ basis[root]
    pose[bone]  = pose[parent] @ inverse(rest[parent]) @ rest[bone] @ basis[bone]
    basis       = translation(location) @ rotation(quaternion) @ scale(scale)

where ``rest`` is each bone's ``matrix_local`` (armature space), and a bone's head is ``pose @ (0, 0, 0)``,
its tail ``pose @ (0, length, 0)`` (``PoseBone.head`` / ``PoseBone.tail``).

A rotation error of ``a`` radians at a bone moves a point ``r`` from its head by at most ``2 r sin(a / 2) <=
r a``, and the errors of a chain add at most (each rotation keeps distances). The angle budget of a bone
is ``tolerance / (reach * sqrt(depth))`` (its reach: the furthest head or tail below it; its depth: how many
edited bones the longest chain through it has): the errors of a chain, independent, add up as the root of
the sum of their squares, within the tolerance. Where they line up and add more, the measurement of the
tips finds it (``operations/tip_tolerance.py``: those bones are planned again tighter); budgets of
``tolerance / (reach * depth)`` could never add up past it, but keep far more keys than needed (on CMU
01_01 at 0.1 cm: 47.0% of the keys, the tips within 0.038 cm, where these keep 29.7% within 0.083 cm).
"""

from __future__ import annotations

import numpy as np

from .conversions import quaternion_to_matrix

# Frames posed at once: what a chunk holds stays bounded (a 4x4 float64 matrix per bone per frame).
_FRAMES_PER_CHUNK = 2048


def parents_first(parents) -> np.ndarray:
    """Bone indices in an order where every parent comes before its children.

    Parameters
    ----------
    parents : array_like of int, shape (B,)
        Each bone's parent index, -1 for a root.
    """
    parents = np.asarray(parents, dtype=np.int64)
    depth = np.zeros(len(parents), dtype=np.int64)
    for bone in range(len(parents)):
        parent, steps = parents[bone], 0
        while parent >= 0:
            parent, steps = parents[parent], steps + 1
            if steps > len(parents):
                raise ValueError("the bones' parents form a cycle")
        depth[bone] = steps
    return np.argsort(depth, kind="stable")


def basis_matrices(quaternions, locations, scales) -> np.ndarray:
    """Local pose matrices (..., 4, 4) from unit quaternions (..., 4) (w, x, y, z), locations (..., 3)
    and scales (..., 3): translation @ rotation @ scale, as Blender composes a pose bone's basis."""
    matrices = np.zeros(np.shape(quaternions)[:-1] + (4, 4))
    matrices[..., :3, :3] = quaternion_to_matrix(quaternions) * np.asarray(scales)[..., None, :]
    matrices[..., :3, 3] = locations
    matrices[..., 3, 3] = 1.0
    return matrices


def head_and_tail_points(rest, parents, lengths, quaternions, locations, scales) -> np.ndarray:
    """Every bone's head and tail in armature space at each sample, posed as Blender poses them.

    Parameters
    ----------
    rest : ndarray, shape (B, 4, 4)
        Each bone's ``matrix_local``.
    parents : array_like of int, shape (B,)
        -1 for a root.
    lengths : array_like, shape (B,)
    quaternions : ndarray, shape (N, B, 4)
        Each bone's local rotation (unit, w first) at each sample.
    locations, scales : ndarray, shape (N, B, 3)

    Returns
    -------
    ndarray, shape (N, B, 2, 3)
        [..., 0, :] the heads, [..., 1, :] the tails.
    """
    rest = np.asarray(rest, dtype=np.float64)
    parents = np.asarray(parents, dtype=np.int64)
    offsets = rest.copy()  # inverse(rest[parent]) @ rest[bone]; a root's is its rest
    has_parent = parents >= 0
    offsets[has_parent] = np.linalg.inv(rest[parents[has_parent]]) @ rest[has_parent]
    order = parents_first(parents)
    tips = np.zeros((len(parents), 4))
    tips[:, 1], tips[:, 3] = lengths, 1.0
    count = len(quaternions)
    points = np.empty((count, len(parents), 2, 3))
    for start in range(0, count, _FRAMES_PER_CHUNK):
        part = slice(start, min(start + _FRAMES_PER_CHUNK, count))
        local = offsets @ basis_matrices(quaternions[part], locations[part], scales[part])  # (n, B, 4, 4)
        poses = np.empty_like(local)
        for bone in order:
            parent = parents[bone]
            poses[:, bone] = local[:, bone] if parent < 0 else poses[:, parent] @ local[:, bone]
        points[part, :, 0] = poses[..., :3, 3]
        points[part, :, 1] = np.einsum("nbij,bj->nbi", poses[..., :3, :], tips)
    return points


def reaches(rest, parents, lengths) -> np.ndarray:
    """Per bone, the furthest any head or tail of it and the bones below it can be from its head, in any
    pose (scale 1): the longest path down its chain, each step the fixed distance from a bone's head to its
    child's head (it turns with the bone) and the last one the bone's length.

    Parameters
    ----------
    rest : ndarray, shape (B, 4, 4)
    parents : array_like of int, shape (B,)
    lengths : array_like, shape (B,)

    Returns
    -------
    ndarray, shape (B,)
    """
    rest = np.asarray(rest, dtype=np.float64)
    parents = np.asarray(parents, dtype=np.int64)
    heads = rest[:, :3, 3]
    step = np.zeros(len(parents))  # from its parent's head to its own
    has_parent = parents >= 0
    step[has_parent] = np.linalg.norm(heads[has_parent] - heads[parents[has_parent]], axis=-1)
    found = np.asarray(lengths, dtype=np.float64).copy()  # a bone reaches its own tail
    for bone in parents_first(parents)[::-1]:  # children first: each hands its reach to its parent
        parent = parents[bone]
        if parent >= 0:
            found[parent] = max(found[parent], step[bone] + found[bone])
    return found


def chain_depths(parents, counted) -> np.ndarray:
    """Per bone, how many `counted` bones (those whose rotation changes) the longest chain from a root to a
    leaf through it holds (at least 1).

    Parameters
    ----------
    parents : array_like of int, shape (B,)
    counted : array_like of bool, shape (B,)
    """
    parents = np.asarray(parents, dtype=np.int64)
    counted = np.asarray(counted, dtype=bool).astype(np.int64)
    order = parents_first(parents)
    above = counted.copy()  # counted bones from a root down to each bone, itself included
    for bone in order:
        if parents[bone] >= 0:
            above[bone] += above[parents[bone]]
    below = counted.copy()  # the most counted bones from each bone down to a leaf, itself included
    for bone in order[::-1]:
        parent = parents[bone]
        if parent >= 0:
            below[parent] = max(below[parent], below[bone] + counted[parent])
    return np.maximum(above + below - counted, 1)


def angle_budgets_deg(tolerance, parents, lengths, rest, counted, cap_deg) -> np.ndarray:
    """Per bone, the angle (degrees) it may stray so that the tips below it stay within `tolerance` (armature
    units) where the errors of its chain add up as independent ones do: ``tolerance / (reach * sqrt(depth))``
    (see the module), at most `cap_deg` (a bone that reaches nothing, or hardly anything)."""
    reach = reaches(rest, parents, lengths)
    depth = chain_depths(parents, counted)
    with np.errstate(divide="ignore"):
        budget = np.degrees(tolerance / (reach * np.sqrt(depth)))
    return np.minimum(budget, cap_deg)


def point_drift(before, after) -> np.ndarray:
    """(N, B): per sample and bone, how far its head or its tail moved, whichever further (points as
    :func:`head_and_tail_points` gives them)."""
    return np.linalg.norm(np.asarray(after) - np.asarray(before), axis=-1).max(axis=-1)
