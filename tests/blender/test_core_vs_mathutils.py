"""rotmath agrees with mathutils, Blender's own rotation maths, within float32 precision.

mathutils is an independent oracle that works in float32 on one rotation at a time, so each case loops
over a few thousand random rotations (fixed seeds) in Python and compares with one batched rotmath
call. Inputs are rounded to float32 before both sides see them, so the only differences left are
mathutils' float32 arithmetic.

Euler angles are compared angle by angle where the answer is unique, with a tolerance that grows
near gimbal lock (there float32 noise in the matrix moves the first and last angle by about
1e-7 / cos(middle)). Where mathutils has a free choice (exact lock, 180-degree turns, q or -q) the
results are compared as rotation matrices. Where two answers are equally good within float32 noise
(a tie between the two Euler branches, or an axis exactly half a turn from its compat value) the
sample is detected, counted and skipped: float32 may pick either answer there.
"""

import math

import bpy  # noqa: F401  (mathutils is a part of the bpy module; import bpy first)
import mathutils
import numpy as np
import pytest

from rotation_doctor import rotmath

ORDERS = rotmath.EULER_ORDERS
SAMPLES = 3000

# float32 noise of unit quantities computed in a handful of operations: matrices, quaternions.
UNIT_TOLERANCE = 1e-6
# Euler angles: an absolute floor, a part that grows like 1/cos(middle) near lock, and a relative part
# for angles of several turns (float32 has 7 digits whatever the magnitude).
ANGLE_FLOOR = 2e-6
ANGLE_NEAR_LOCK = 1e-6
ANGLE_RELATIVE = 2e-7
# Two candidate answers closer than this (radians of L1 distance, or of distance from a half turn)
# are a tie that float32 may resolve either way.
TIE_MARGIN = 1e-4
# Ties are rare on random input: more than this fraction skipped means the test no longer tests much.
MAX_TIE_FRACTION = 0.01


@pytest.fixture(autouse=True)
def _from_an_empty_scene(empty_scene):
    yield


# --- helpers ---------------------------------------------------------------------------------------

def float32(values):
    """Values rounded to float32 and back, so rotmath and mathutils start from the same numbers."""
    return np.asarray(values, dtype=np.float32).astype(np.float64)


def random_quaternions(seed, n=SAMPLES):
    """Unit quaternions uniform over rotations, with random signs of w, rounded to float32."""
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return float32(q / np.linalg.norm(q, axis=-1, keepdims=True))


def random_eulers(seed, n=SAMPLES, extent=2.0 * np.pi):
    """Euler triples uniform in [-extent, extent] on every axis (several branches and turns)."""
    return float32(np.random.default_rng(seed).uniform(-extent, extent, size=(n, 3)))


def wrap(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def l1_from(euler, reference):
    """Sum of |euler - reference| over the three axes (no wrapping)."""
    return np.abs(euler - reference).sum(axis=-1)


def middle_of(euler, order):
    (_, j, _), _ = rotmath.euler_axes(order)
    return euler[..., j]


def angle_tolerance(euler, order):
    """Per-sample tolerance of Euler angles, shape (N, 1), from their middle angle and magnitude."""
    cos_middle = np.abs(np.cos(middle_of(euler, order)))
    near_lock = ANGLE_NEAR_LOCK / np.maximum(cos_middle, 1e-3)
    magnitude = np.abs(euler).max(axis=-1)
    return (ANGLE_FLOOR + near_lock + ANGLE_RELATIVE * magnitude)[:, None]


def assert_close(from_mathutils, from_rotmath, tolerance, what):
    """Every value from mathutils within `tolerance` (broadcast) of rotmath's, else a useful message."""
    from_mathutils, from_rotmath, tolerance = np.broadcast_arrays(
        np.asarray(from_mathutils, dtype=np.float64), np.asarray(from_rotmath, dtype=np.float64),
        np.asarray(tolerance, dtype=np.float64))
    error = np.abs(from_mathutils - from_rotmath)
    bad = error > tolerance
    if bad.any():
        bad_samples = bad.reshape(len(bad), -1).any(axis=-1) if bad.ndim else bad.reshape(1)
        worst = np.unravel_index(np.argmax(np.where(bad, error, -1.0)), error.shape)[:1]
        pytest.fail(f"{what}: {int(bad_samples.sum())} of {bad_samples.size} samples differ; worst "
                    f"(sample {worst}): mathutils {from_mathutils[worst]!r} vs rotmath "
                    f"{from_rotmath[worst]!r}, error {error.max():.3g} > tolerance {tolerance[worst]!r}")


def assert_same_rotation_matrices(from_mathutils, from_rotmath, what, tolerance=UNIT_TOLERANCE):
    assert_close(np.asarray(from_mathutils).reshape(-1, 3, 3), np.asarray(from_rotmath).reshape(-1, 3, 3),
                 tolerance, what)


def matrix_tolerance_of_eulers(euler, order):
    """Tolerance, shape (N, 1, 1), for matrices rebuilt from mathutils' float32 Euler angles."""
    return UNIT_TOLERANCE + angle_tolerance(euler, order)[..., None]


def assert_same_rotations_up_to_sign(from_mathutils, from_rotmath, what, tolerance=UNIT_TOLERANCE):
    """Quaternions equal as rotations: q or -q, whichever is closer."""
    from_mathutils, from_rotmath = np.asarray(from_mathutils), np.asarray(from_rotmath)
    sign = np.where((from_mathutils * from_rotmath).sum(axis=-1) < 0.0, -1.0, 1.0)[:, None]
    assert_close(from_mathutils * sign, from_rotmath, tolerance, what)


def mu_euler_matrices(eulers, order):
    return np.array([np.array(mathutils.Euler(e, order).to_matrix()) for e in eulers])


def mu_quaternion(values):
    return mathutils.Quaternion(values)


def as_tuples(mathutils_values):
    return np.array([tuple(value) for value in mathutils_values])


def branch_ties(principal, order, reference):
    """Samples (bool mask) where mathutils' choice of a triple near `reference` is a float32 coin toss.

    Both branches, each axis moved by whole turns to within half a turn of `reference`, are
    candidates; a tie is either an L1 distance difference below TIE_MARGIN, or an axis of the closer
    candidate within TIE_MARGIN of exactly half a turn from its reference (it may be put on either side).
    """
    other = rotmath.euler_other_branch(principal, order)
    candidates = [reference + wrap(branch - reference) for branch in (principal, other)]
    distances = [l1_from(candidate, reference) for candidate in candidates]
    closer = np.where((distances[1] < distances[0])[:, None], candidates[1], candidates[0])
    branch_tie = np.abs(distances[0] - distances[1]) < TIE_MARGIN
    half_turn_tie = (np.abs(np.abs(closer - reference) - np.pi) < TIE_MARGIN).any(axis=-1)
    return branch_tie | half_turn_tie


def assert_few_ties(ties, what):
    count = int(np.count_nonzero(ties))
    print(f"{what}: {count} of {ties.size} samples skipped")
    assert count <= MAX_TIE_FRACTION * ties.size, f"{what}: {count} of {ties.size} samples were ties"
    return count


# --- Euler to quaternion and matrix ----------------------------------------------------------------

@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_quaternion_is_mathutils_euler_to_quaternion_sign_included(order):
    eulers = random_eulers(seed=100 + ORDERS.index(order))
    expected = as_tuples(mathutils.Euler(e, order).to_quaternion() for e in eulers)
    assert_close(expected, rotmath.euler_to_quaternion(eulers, order), UNIT_TOLERANCE,
                 f"Euler {order} -> quaternion")


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrix_is_mathutils_euler_to_matrix(order):
    eulers = random_eulers(seed=200 + ORDERS.index(order))
    assert_same_rotation_matrices(mu_euler_matrices(eulers, order), rotmath.euler_to_matrix(eulers, order),
                                  f"Euler {order} -> matrix")


def test_euler_x_y_z_slots_hold_the_x_y_z_angles_whatever_the_order():
    # 30 degrees about X only is the same rotation in every order, and likewise for Y and Z.
    for slot in range(3):
        euler = np.zeros(3)
        euler[slot] = math.radians(30.0)
        for order in ORDERS:
            assert_same_rotation_matrices(mu_euler_matrices([euler], order),
                                          rotmath.euler_to_matrix(euler, order), f"{order} slot {slot}")


# --- quaternion to matrix and Euler ----------------------------------------------------------------

def test_quaternion_to_matrix_is_mathutils_to_matrix():
    quaternions = random_quaternions(seed=300)
    expected = np.array([np.array(mu_quaternion(q).to_matrix()) for q in quaternions])
    assert_same_rotation_matrices(expected, rotmath.quaternion_to_matrix(quaternions), "quaternion -> matrix")


@pytest.mark.parametrize("order", ORDERS)
def test_quaternion_to_euler_is_the_mathutils_branch_with_smaller_angles(order):
    """mathutils returns whichever branch has the smaller |x| + |y| + |z|; rotmath the principal one."""
    quaternions = random_quaternions(seed=400 + ORDERS.index(order))
    expected = as_tuples(mu_quaternion(q).to_euler(order) for q in quaternions)

    principal = rotmath.quaternion_to_euler(quaternions, order)
    assert np.all(np.abs(middle_of(principal, order)) <= np.pi / 2)
    assert np.all(np.abs(principal) <= np.pi)
    other = rotmath.euler_other_branch(principal, order)
    principal_size, other_size = np.abs(principal).sum(axis=-1), np.abs(other).sum(axis=-1)
    smaller = np.where((other_size < principal_size)[:, None], other, principal)
    ties = np.abs(principal_size - other_size) < TIE_MARGIN
    assert_few_ties(ties, f"{order} branch ties")
    # An angle at +-180 degrees may come out as either; compare those modulo a whole turn.
    keep = ~ties
    assert_close(wrap(expected[keep] - smaller[keep]), 0.0, angle_tolerance(smaller[keep], order),
                 f"quaternion -> Euler {order}")
    # The principal branch itself is the same rotation as mathutils' answer.
    assert_same_rotation_matrices(mu_euler_matrices(expected, order),
                                  rotmath.euler_to_matrix(principal, order),
                                  f"quaternion -> Euler {order}, as matrices",
                                  matrix_tolerance_of_eulers(principal, order))


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_is_the_mathutils_branch_with_smaller_angles(order):
    matrices = float32(rotmath.quaternion_to_matrix(random_quaternions(seed=450 + ORDERS.index(order))))
    expected = as_tuples(mathutils.Matrix(m).to_euler(order) for m in matrices)
    principal = rotmath.matrix_to_euler(matrices, order)
    other = rotmath.euler_other_branch(principal, order)
    principal_size, other_size = np.abs(principal).sum(axis=-1), np.abs(other).sum(axis=-1)
    smaller = np.where((other_size < principal_size)[:, None], other, principal)
    keep = np.abs(principal_size - other_size) >= TIE_MARGIN
    assert_few_ties(~keep, f"{order} branch ties")
    assert_close(wrap(expected[keep] - smaller[keep]), 0.0, angle_tolerance(smaller[keep], order),
                 f"matrix -> Euler {order}")


# --- compatible Euler angles -----------------------------------------------------------------------

@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("compat_kind", ["anywhere", "near the answer"])
def test_euler_compatible_is_mathutils_to_euler_with_compat(order, compat_kind):
    seed = 500 + 10 * ORDERS.index(order) + (compat_kind == "anywhere")
    rng = np.random.default_rng(seed)
    quaternions = random_quaternions(seed=seed)
    principal = rotmath.quaternion_to_euler(quaternions, order)
    if compat_kind == "anywhere":
        compat = float32(rng.uniform(-3.0 * np.pi, 3.0 * np.pi, size=principal.shape))
    else:  # what a continuous track looks like: the previous key is some turns and a little away
        turns = rng.integers(-2, 3, size=principal.shape) * 2.0 * np.pi
        compat = float32(principal + turns + rng.normal(scale=0.3, size=principal.shape))

    expected = as_tuples(mu_quaternion(q).to_euler(order, mathutils.Euler(c, order))
                         for q, c in zip(quaternions, compat))
    actual = rotmath.euler_compatible(principal, order, compat)

    ties = branch_ties(principal, order, compat)
    assert_few_ties(ties, f"{order} compat {compat_kind} ties")
    keep = ~ties
    assert_close(expected[keep], actual[keep], angle_tolerance(actual[keep], order),
                 f"to_euler({order}, compat) [{compat_kind}]")
    assert_same_rotation_matrices(mu_euler_matrices(expected, order), rotmath.euler_to_matrix(actual, order),
                                  f"to_euler({order}, compat), as matrices",
                                  matrix_tolerance_of_eulers(actual, order))


def random_track(seed, length=SAMPLES):
    """A continuous quaternion track: a steady spin plus a random wobble, several turns in all."""
    rng = np.random.default_rng(seed)
    spin = rng.normal(size=3)
    spin *= 0.05 / np.linalg.norm(spin)
    steps = spin + rng.normal(scale=0.04, size=(length - 1, 3))
    angles = np.linalg.norm(steps, axis=-1)
    step_q = np.concatenate([np.cos(0.5 * angles)[:, None],
                             (np.sin(0.5 * angles) / angles)[:, None] * steps], axis=-1)
    track = [random_quaternions(seed, n=1)[0]]
    for q in step_q:
        track.append(rotmath.quaternion_multiply(q, track[-1]))
    return float32(np.array(track))


def mathutils_compat_loop(track, order):
    """What a Blender script does: e = q.to_euler(order, previous e), sample after sample."""
    eulers = [mu_quaternion(track[0]).to_euler(order)]
    for q in track[1:]:
        eulers.append(mu_quaternion(q).to_euler(order, eulers[-1]))
    return as_tuples(eulers)


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("track_kind", ["smooth", "unrelated samples"])
def test_euler_continuous_is_the_mathutils_compat_loop(order, track_kind):
    seed = 600 + ORDERS.index(order)
    if track_kind == "smooth":
        track = random_track(seed)
    else:  # every step a random rotation: the branch flips at about half of the steps
        track = random_quaternions(seed)
    expected = mathutils_compat_loop(track, order)

    principal = rotmath.quaternion_to_euler(track, order)
    ties = np.zeros(len(track), dtype=bool)
    ties[1:] = branch_ties(principal[1:], order, expected[:-1])
    assert_few_ties(ties, f"{order} {track_kind} track ties")
    # After a tie mathutils' track may run on either branch: restart from its choice there.
    starts = [0] + list(np.flatnonzero(ties))
    actual = np.concatenate([
        rotmath.euler_continuous(principal[start:stop], order, reference=expected[start])
        for start, stop in zip(starts, starts[1:] + [len(track)])])
    if track_kind == "smooth":
        assert np.abs(actual).max() > 4.0 * np.pi, "the track should count some whole turns"
    assert_close(expected, actual, angle_tolerance(actual, order), f"continuous {order} {track_kind} track")


# --- axis-angle ------------------------------------------------------------------------------------

def test_quaternion_to_axis_angle_is_mathutils_to_axis_angle():
    quaternions = random_quaternions(seed=700)
    expected = np.array([(angle,) + tuple(axis) for axis, angle in
                         (mu_quaternion(q).to_axis_angle() for q in quaternions)])
    actual = rotmath.quaternion_to_axis_angle(quaternions)
    # mathutils takes 2 acos(w): float32 noise in w grows like 1 / sin(angle / 2) near a whole turn.
    sin_half = np.maximum(np.abs(np.sin(0.5 * actual[:, :1])), 1e-3)
    assert_close(expected, actual, ANGLE_FLOOR + ANGLE_NEAR_LOCK / sin_half, "quaternion -> axis-angle")


def test_axis_angle_to_quaternion_is_mathutils_quaternion_of_axis_and_angle():
    rng = np.random.default_rng(710)
    axes = float32(rng.normal(scale=3.0, size=(SAMPLES, 3)))  # not unit: both normalize
    angles = float32(rng.uniform(-2.0 * np.pi, 2.0 * np.pi, size=SAMPLES))
    expected = as_tuples(mathutils.Quaternion(axis, angle) for axis, angle in zip(axes, angles))
    actual = rotmath.axis_angle_to_quaternion(np.concatenate([angles[:, None], axes], axis=-1))
    # mathutils' constructor first wraps the angle into [-pi, pi] (giving -q beyond half a turn);
    # Blender's evaluation of axis-angle channels, like rotmath, does not.
    within_half_turn = np.abs(angles) < np.pi - 1e-6
    assert_close(expected[within_half_turn], actual[within_half_turn], UNIT_TOLERANCE, "axis-angle -> q")
    assert_same_rotations_up_to_sign(expected, actual, "axis-angle -> quaternion, as rotations")


# --- interpolation and measures --------------------------------------------------------------------

def test_slerp_is_mathutils_slerp_as_rotations():
    rng = np.random.default_rng(800)
    q0, q1 = random_quaternions(seed=801), random_quaternions(seed=802)
    fractions = float32(rng.uniform(0.0, 1.0, size=SAMPLES))
    expected = as_tuples(mu_quaternion(a).slerp(mu_quaternion(b), t) for a, b, t in zip(q0, q1, fractions))
    actual = rotmath.slerp(q0, q1, fractions)
    # mathutils may return -q (it flips the start instead of the end); rotmath stays in q0's hemisphere.
    assert np.all((actual * q0).sum(axis=-1) >= -1e-12)
    assert_same_rotations_up_to_sign(expected, actual, "slerp")


def test_slerp_ends_and_short_way_match_mathutils():
    q0, q1 = random_quaternions(seed=810, n=200), -random_quaternions(seed=811, n=200)
    for t in (0.0, 1.0, 0.5):
        expected = as_tuples(mu_quaternion(a).slerp(mu_quaternion(b), t) for a, b in zip(q0, q1))
        assert_same_rotations_up_to_sign(expected, rotmath.slerp(q0, q1, t), f"slerp at t={t}")


def test_angle_between_is_mathutils_rotation_difference_angle_in_degrees():
    q_a, q_b = random_quaternions(seed=900), random_quaternions(seed=901)
    # Quaternion.angle is 2 acos(w) in [0, 2 pi] (radians): the geodesic angle is the shorter way round.
    raw = np.array([mu_quaternion(a).rotation_difference(mu_quaternion(b)).angle for a, b in zip(q_a, q_b)])
    expected = np.degrees(np.minimum(raw, 2.0 * np.pi - raw))
    actual = rotmath.angle_between(q_a, q_b)
    assert np.all((0.0 <= actual) & (actual <= 180.0))
    sin_half = np.maximum(np.abs(np.sin(np.radians(0.5 * actual))), 1e-3)
    assert_close(expected, actual, np.degrees(ANGLE_FLOOR + ANGLE_NEAR_LOCK / sin_half), "angle between")


def test_quaternion_compatible_is_mathutils_make_compatible():
    q, reference = random_quaternions(seed=1000), random_quaternions(seed=1001)
    expected = []
    for a, b in zip(q, reference):
        made = mu_quaternion(a)
        assert made.make_compatible(mu_quaternion(b)) is None  # in place
        expected.append(tuple(made))
    expected = np.array(expected)
    actual = rotmath.quaternion_compatible(q, reference)
    assert_close(expected, actual, UNIT_TOLERANCE, "make_compatible")
    flipped = (actual * q).sum(axis=-1) < 0.0
    assert 0.3 < flipped.mean() < 0.7, "about half of the random pairs need a flip"


def test_matrix_to_quaternion_is_mathutils_to_quaternion_with_w_not_negative():
    matrices = float32(rotmath.quaternion_to_matrix(random_quaternions(seed=1100)))
    expected = as_tuples(mathutils.Matrix(m).to_quaternion() for m in matrices)
    actual = rotmath.matrix_to_quaternion(matrices)
    assert np.all(actual[:, 0] >= 0.0) and np.all(expected[:, 0] >= 0.0)
    assert_close(expected, actual, UNIT_TOLERANCE, "matrix -> quaternion")


# --- hard cases, compared as matrices --------------------------------------------------------------

@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("middle_degrees", [90.0, -90.0])
def test_gimbal_lock_exactly_at_plus_minus_90_degrees(order, middle_degrees):
    (i, j, k), _ = rotmath.euler_axes(order)
    rng = np.random.default_rng(1200 + ORDERS.index(order) + (middle_degrees > 0))
    eulers = rng.uniform(-np.pi, np.pi, size=(500, 3))
    eulers[:, j] = math.radians(middle_degrees)  # exact in float64; float32 rounds it by 4e-8
    matrices = mu_euler_matrices(eulers, order)
    assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(eulers, order),
                                  f"locked {order} -> matrix")

    quaternions = rotmath.euler_to_quaternion(eulers, order)
    principal = rotmath.quaternion_to_euler(quaternions, order)
    assert_close(middle_of(principal, order), math.radians(middle_degrees), 1e-7, "locked middle angle")
    assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(principal, order),
                                  f"locked {order} round trip")
    from_mathutils = as_tuples(mu_quaternion(q).to_euler(order) for q in float32(quaternions))
    assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(from_mathutils, order),
                                  f"locked {order}, mathutils to_euler",
                                  matrix_tolerance_of_eulers(from_mathutils, order))

    # With a compat Euler the free split of first and last angle may differ: the rotation may not.
    compat = rng.uniform(-2.0 * np.pi, 2.0 * np.pi, size=eulers.shape)
    compatible = rotmath.euler_compatible(principal, order, compat)
    assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(compatible, order),
                                  f"locked {order}, euler_compatible")
    mu_compatible = as_tuples(mu_quaternion(q).to_euler(order, mathutils.Euler(c, order))
                              for q, c in zip(float32(quaternions), compat))
    assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(mu_compatible, order),
                                  f"locked {order}, mathutils compat",
                                  matrix_tolerance_of_eulers(mu_compatible, order))
    assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(
        rotmath.euler_continuous(principal, order, reference=compat[0]), order), f"locked {order} track")


def half_turns():
    """Quaternions of 180-degree turns (w = 0): about the axes, diagonals and random axes."""
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1), (1, 1, 1), (-1, 1, 1)]
    axes = np.concatenate([np.array(axes, dtype=float),
                           np.random.default_rng(1300).normal(size=(200, 3))])
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    return float32(np.concatenate([np.zeros((len(axes), 1)), axes], axis=-1))


def test_half_turns_convert_like_mathutils():
    quaternions = half_turns()
    matrices = np.array([np.array(mu_quaternion(q).to_matrix()) for q in quaternions])
    assert_same_rotation_matrices(matrices, rotmath.quaternion_to_matrix(quaternions), "half turn -> matrix")
    # w is 0 within float noise: the sign of the matrix's quaternion is a free choice.
    assert_same_rotations_up_to_sign(as_tuples(mathutils.Matrix(m).to_quaternion() for m in matrices),
                                     rotmath.matrix_to_quaternion(float32(matrices)), "half turn matrix -> q")
    for order in ORDERS:
        from_mathutils = as_tuples(mu_quaternion(q).to_euler(order) for q in quaternions)
        assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(from_mathutils, order),
                                      f"half turn, mathutils -> Euler {order}",
                                      matrix_tolerance_of_eulers(from_mathutils, order))
        assert_same_rotation_matrices(matrices, rotmath.euler_to_matrix(
            rotmath.quaternion_to_euler(quaternions, order), order), f"half turn -> Euler {order}")
    axis_angles = rotmath.quaternion_to_axis_angle(quaternions)
    assert_close(axis_angles[:, 0], np.pi, 1e-7, "half turn angle")
    mu_axis_angles = np.array([(angle,) + tuple(axis) for axis, angle in
                               (mu_quaternion(q).to_axis_angle() for q in quaternions)])
    assert_close(mu_axis_angles, axis_angles, UNIT_TOLERANCE, "half turn -> axis-angle")
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    assert_close(rotmath.angle_between(identity, quaternions), 180.0, 1e-5, "half turn angle_between")
    mu_angles = np.array([mathutils.Quaternion(identity).rotation_difference(mu_quaternion(q)).angle
                          for q in quaternions])
    assert_close(np.degrees(mu_angles), 180.0, 1e-4, "half turn rotation_difference")


def test_identity_converts_like_mathutils():
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    mu_identity = mathutils.Quaternion()
    assert_close(np.array(mu_identity.to_matrix()), rotmath.quaternion_to_matrix(identity), 0.0, "identity")
    assert_close(tuple(mathutils.Matrix.Identity(3).to_quaternion()), rotmath.matrix_to_quaternion(np.eye(3)),
                 0.0, "identity matrix -> quaternion")
    for order in ORDERS:
        assert_close(tuple(mathutils.Euler((0.0, 0.0, 0.0), order).to_quaternion()),
                     rotmath.euler_to_quaternion(np.zeros(3), order), 0.0, f"zero {order} -> q")
        assert_close(tuple(mu_identity.to_euler(order)), rotmath.quaternion_to_euler(identity, order), 0.0,
                     f"identity -> {order}")
        assert_close(tuple(mu_identity.to_euler(order, mathutils.Euler((7.0, -7.0, 13.0)))),
                     rotmath.euler_compatible(np.zeros(3), order, [7.0, -7.0, 13.0]), 1e-6,
                     f"identity -> {order} near (7, -7, 13)")
    # A zero angle has no axis: both say +Y, Blender's default; -identity is a whole turn about it.
    for q in (identity, -identity):
        axis, angle = mathutils.Quaternion(q).to_axis_angle()
        assert_close((angle,) + tuple(axis), rotmath.quaternion_to_axis_angle(q), 1e-6, f"axis-angle of {q}")
    assert_close(tuple(mathutils.Quaternion((0.0, 1.0, 0.0), 0.0)),
                 rotmath.axis_angle_to_quaternion([0.0, 0.0, 1.0, 0.0]), 0.0, "zero angle -> q")
    assert_close(mu_identity.rotation_difference(mu_identity).angle,
                 rotmath.angle_between(identity, identity), 0.0, "angle between identities")
