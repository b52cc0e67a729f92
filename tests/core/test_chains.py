"""rotmath.chains: bone heads and tails posed down a chain as Blender poses them, how far each bone reaches,
and the angle budgets that keep the tips within a distance (scipy's rotations as the oracle)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rotation_doctor.rotmath import chains


def rest_chain(count, length=1.0):
    """`count` bones in a line along +Y, each the child of the one before: rest matrices, parents, lengths."""
    rest = np.tile(np.eye(4), (count, 1, 1))
    rest[:, 1, 3] = np.arange(count) * length
    return rest, np.arange(count) - 1, np.full(count, length)


def random_rest(rng, parents):
    """Rest matrices of bones with random rest rotations, each head at its parent's tail or nearby."""
    rest = np.tile(np.eye(4), (len(parents), 1, 1))
    rest[:, :3, :3] = Rotation.random(len(parents), random_state=rng.integers(1 << 30)).as_matrix()
    lengths = rng.uniform(0.2, 1.5, len(parents))
    for bone in chains.parents_first(parents):
        parent = parents[bone]
        head = np.zeros(3) if parent < 0 else rest[parent, :3, 3] + rest[parent, :3, 1] * lengths[parent]
        rest[bone, :3, 3] = head + rng.normal(scale=0.1, size=3)
    return rest, lengths


def wxyz(rotation):
    xyzw = rotation.as_quat()
    return np.concatenate([xyzw[..., 3:], xyzw[..., :3]], axis=-1)


def test_a_chain_is_posed_bone_by_bone_from_its_parent_as_blender_composes_it():
    rng = np.random.default_rng(0)
    parents = np.array([-1, 0, 1, 1, 3, 0])
    rest, lengths = random_rest(rng, parents)
    frames = 5
    rotations = Rotation.random(frames * len(parents), random_state=1)
    quaternions = wxyz(rotations).reshape(frames, len(parents), 4)
    locations = rng.normal(size=(frames, len(parents), 3))
    scales = rng.uniform(0.5, 1.5, size=(frames, len(parents), 3))
    points = chains.head_and_tail_points(rest, parents, lengths, quaternions, locations, scales)
    for n in range(frames):
        poses = {}
        for bone in [0, 1, 2, 3, 4, 5]:  # parents first
            basis = np.eye(4)
            basis[:3, :3] = rotations[n * len(parents) + bone].as_matrix() @ np.diag(scales[n, bone])
            basis[:3, 3] = locations[n, bone]
            parent = parents[bone]
            above = np.eye(4) if parent < 0 else poses[parent] @ np.linalg.inv(rest[parent])
            poses[bone] = above @ rest[bone] @ basis
            np.testing.assert_allclose(points[n, bone, 0], poses[bone][:3, 3], atol=1e-12)
            np.testing.assert_allclose(points[n, bone, 1], (poses[bone] @ [0, lengths[bone], 0, 1])[:3], atol=1e-12)


def test_at_rest_the_heads_and_tails_are_the_rest_poses():
    rest, parents, lengths = rest_chain(4)
    count = 3
    points = chains.head_and_tail_points(rest, parents, lengths, np.tile([1.0, 0, 0, 0], (count, 4, 1)),
                                         np.zeros((count, 4, 3)), np.ones((count, 4, 3)))
    np.testing.assert_allclose(points[:, :, 0, 1], np.tile(np.arange(4.0), (count, 1)), atol=1e-12)
    np.testing.assert_allclose(points[:, :, 1, 1], np.tile(np.arange(1.0, 5.0), (count, 1)), atol=1e-12)


def test_a_bone_reaches_the_furthest_head_or_tail_below_it():
    rest, parents, lengths = rest_chain(4, length=0.5)
    np.testing.assert_allclose(chains.reaches(rest, parents, lengths), [2.0, 1.5, 1.0, 0.5])
    branched = np.array([-1, 0, 0, 2])  # two children of the root, the second one longer
    rest = np.tile(np.eye(4), (4, 1, 1))
    rest[1, :3, 3], rest[2, :3, 3], rest[3, :3, 3] = [0, 1, 0], [0, 1, 0], [0, 2, 0]
    np.testing.assert_allclose(chains.reaches(rest, branched, np.ones(4)), [3.0, 1.0, 2.0, 1.0])


def test_a_chains_depth_counts_the_bones_that_change_on_its_longest_path():
    parents = np.array([-1, 0, 1, 0, 3, 4, 5])  # a root with a short branch (1, 2) and a long one (3..6)
    everything = chains.chain_depths(parents, np.ones(7, dtype=bool))
    np.testing.assert_array_equal(everything, [5, 3, 3, 5, 5, 5, 5])
    some = chains.chain_depths(parents, np.array([False, True, True, False, False, True, False]))
    np.testing.assert_array_equal(some, [2, 2, 2, 1, 1, 1, 1])


def test_the_budgets_give_more_angle_to_bones_that_reach_less():
    rest, parents, lengths = rest_chain(4)
    budgets = chains.angle_budgets_deg(0.01, parents, lengths, rest, np.ones(4, dtype=bool), cap_deg=5.0)
    np.testing.assert_allclose(budgets, np.degrees(0.01 / (np.array([4.0, 3.0, 2.0, 1.0]) * 2.0)))
    assert chains.angle_budgets_deg(10.0, parents, lengths, rest, np.ones(4, dtype=bool), cap_deg=5.0).max() == 5.0


@pytest.mark.parametrize("seed", range(5))
def test_a_single_bone_within_its_budget_moves_no_tip_further_than_the_tolerance(seed):
    rng = np.random.default_rng(seed)
    parents = np.array([-1, 0, 1, 2, 1])
    rest, lengths = random_rest(rng, parents)
    tolerance = 0.01
    edited = np.zeros(5, dtype=bool)
    bone = int(rng.integers(5))
    edited[bone] = True  # alone in its chain: its budget is the tolerance over its reach
    budget = np.radians(chains.angle_budgets_deg(tolerance, parents, lengths, rest, edited, cap_deg=5.0)[bone])
    frames = 200
    before = wxyz(Rotation.random(frames * 5, random_state=seed)).reshape(frames, 5, 4)
    axes = rng.normal(size=(frames, 3))
    error = Rotation.from_rotvec(budget * axes / np.linalg.norm(axes, axis=1, keepdims=True))
    after = before.copy()
    after[:, bone] = wxyz(Rotation.from_quat(np.roll(before[:, bone], -1, axis=-1)) * error)
    still, ones = np.zeros((frames, 5, 3)), np.ones((frames, 5, 3))
    drift = chains.point_drift(chains.head_and_tail_points(rest, parents, lengths, before, still, ones),
                               chains.head_and_tail_points(rest, parents, lengths, after, still, ones))
    assert drift.max() <= tolerance * (1 + 1e-9)
    assert drift.max() > 0.5 * tolerance  # (the budget is not far below what it allows)


def test_parents_in_a_cycle_are_refused():
    with pytest.raises(ValueError, match="cycle"):
        chains.parents_first([1, 0])
