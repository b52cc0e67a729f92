"""Rotation conventions: each preset says a rotation the way its tool does, and translate keeps the rotation.

The oracles are written here, independently of rotmath: scipy's Rotation (from_quat with and without
scalar_first, from_euler intrinsic and extrinsic), three.js's Quaternion.setFromEuler, Unity's documented
Quaternion.Euler order (Z, then X, then Y) and Unreal's FRotator::Quaternion() from its source. Each
tool's axes relative to Blender's are stated here again as matrices, from the same sources as the presets.
"""

import itertools
import math
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rotation_doctor import rotmath
from rotation_doctor.rotmath import PRESETS, Convention, format_literal, parse_literal, translate

COUNT = 10_000
TOLERANCE = 1e-9

# A Blender vector v is AXES[tool] @ v in the tool's coordinates.
IDENTITY = np.eye(3)
Y_UP = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)  # Blender's glTF and FBX exporters
UNITY = np.array([[-1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)  # FBX (x, z, -y), then X negated
UNREAL = np.diag([1.0, -1.0, 1.0])  # FBX converted back to Z-up, then Y negated
AXES = {"blender": IDENTITY, "gltf": Y_UP, "threejs": Y_UP, "unity": UNITY, "unreal": UNREAL,
        "maya": Y_UP, "scipy": IDENTITY}


# --- oracles, in each tool's own coordinates ---------------------------------------------------------

def threejs_quaternion(euler):
    """three.js Quaternion.setFromEuler for order 'XYZ' (radians), as (x, y, z, w)."""
    x, y, z = np.moveaxis(np.asarray(euler, dtype=float), -1, 0)
    c1, c2, c3 = np.cos(x / 2), np.cos(y / 2), np.cos(z / 2)
    s1, s2, s3 = np.sin(x / 2), np.sin(y / 2), np.sin(z / 2)
    return np.stack([s1 * c2 * c3 + c1 * s2 * s3,
                     c1 * s2 * c3 - s1 * c2 * s3,
                     c1 * c2 * s3 + s1 * s2 * c3,
                     c1 * c2 * c3 - s1 * s2 * s3], axis=-1)


def _hamilton_xyzw(a, b):
    """a * b for quaternions stored (x, y, z, w), as Unity and Unreal store them."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def _angle_axis_xyzw(degrees, axis):
    """Unity's Quaternion.AngleAxis: (axis sin(a/2), cos(a/2))."""
    half = np.radians(degrees) / 2
    q = np.zeros(np.shape(degrees) + (4,))
    q[..., axis] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def unity_quaternion(euler_degrees):
    """Unity Quaternion.Euler(x, y, z): z about Z, then x about X, then y about Y; (x, y, z, w)."""
    e = np.asarray(euler_degrees, dtype=float)
    qx, qy, qz = (_angle_axis_xyzw(e[..., i], i) for i in range(3))
    return _hamilton_xyzw(qy, _hamilton_xyzw(qx, qz))


def unreal_quaternion(rotator):
    """Unreal FRotator(Pitch, Yaw, Roll).Quaternion(), degrees, as FQuat (X, Y, Z, W); from UnrealMath.cpp."""
    pitch, yaw, roll = np.moveaxis(np.asarray(rotator, dtype=float), -1, 0)
    sp, cp = np.sin(np.radians(pitch) / 2), np.cos(np.radians(pitch) / 2)
    sy, cy = np.sin(np.radians(yaw) / 2), np.cos(np.radians(yaw) / 2)
    sr, cr = np.sin(np.radians(roll) / 2), np.cos(np.radians(roll) / 2)
    return np.stack([cr * sp * sy - sr * cp * cy,
                     -cr * sp * cy - sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=-1)


def tool_matrix(values, preset):
    """The rotation matrix, in the tool's own coordinates, of values as the tool writes them."""
    values = np.asarray(values, dtype=float)
    if preset == "blender":
        return Rotation.from_quat(values, scalar_first=True).as_matrix()
    if preset in ("gltf", "scipy"):
        return Rotation.from_quat(values).as_matrix()
    if preset == "threejs":
        return Rotation.from_quat(threejs_quaternion(values)).as_matrix()
    if preset == "unity":
        return Rotation.from_quat(unity_quaternion(values)).as_matrix()
    if preset == "unreal":
        return Rotation.from_quat(unreal_quaternion(values)).as_matrix()
    if preset == "maya":  # rotate order xyz: X first, about the parent's axes
        return Rotation.from_euler("xyz", values, degrees=True).as_matrix()
    raise KeyError(preset)


def blender_matrix(values, preset):
    """The same rotation in Blender's frame: M^T R M."""
    m = AXES[preset]
    return m.T @ tool_matrix(values, preset) @ m


def tool_values(rotation, preset):
    """Values as the tool writes them, for a scipy Rotation of Blender's world (through the oracles only)."""
    m = AXES[preset]
    in_tool = Rotation.from_matrix(m @ rotation.as_matrix() @ m.T)
    if preset == "blender":
        return rotation.as_quat(scalar_first=True)
    if preset in ("gltf", "scipy"):
        return in_tool.as_quat()
    if preset == "threejs":
        return in_tool.as_euler("XYZ")
    if preset == "unity":
        return in_tool.as_euler("zxy", degrees=True)[..., [1, 2, 0]]  # extrinsic; scipy gives z, x, y
    if preset == "maya":
        return in_tool.as_euler("xyz", degrees=True)
    if preset == "unreal":  # R = Rz(yaw) Ry(-pitch) Rx(-roll), read back from the formula's own terms
        x, y, z = in_tool.as_euler("xyz", degrees=True).T
        return np.stack([-y, z, -x], axis=-1)
    raise KeyError(preset)


def assert_same_quaternion(actual, expected, atol=TOLERANCE):
    """Equal up to sign (q and -q are one rotation), sample by sample."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    sign = np.where(np.sum(actual * expected, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(actual * sign, expected, atol=atol)


@pytest.fixture(scope="module")
def rotations():
    return Rotation.random(COUNT, random_state=20261222)


# --- the presets as their tools define them ----------------------------------------------------------

def test_every_preset_names_its_axes_handedness_and_source():
    for name, preset in PRESETS.items():
        assert preset.name == name and preset.source
        np.testing.assert_array_equal(preset.axis_matrix, AXES[name])
        assert preset.handedness == ("left" if name in ("unity", "unreal") else "right")
    assert PRESETS["unreal"].names == ("pitch", "yaw", "roll")
    assert PRESETS["gltf"].names == ("x", "y", "z", "w")
    assert PRESETS["unity"].describe() == \
        "Euler ZXY extrinsic (x, y, z) in degrees, left-handed axes (-x, z, -y)"


@pytest.mark.parametrize("preset", list(PRESETS))
def test_each_preset_matches_its_tools_own_formula(rotations, preset):
    """Blender's quaternions written in each tool's terms are, by the tool's own formula, the same rotation."""
    blender = rotations.as_quat(scalar_first=True)
    values = translate(blender, "blender", preset)
    assert values.shape == (COUNT, PRESETS[preset].size)
    np.testing.assert_allclose(blender_matrix(values, preset), rotations.as_matrix(), atol=TOLERANCE)


def test_scipy_quaternions_are_scalar_last_and_blenders_scalar_first(rotations):
    xyzw = rotations.as_quat()
    blender = translate(xyzw, "scipy", "blender")
    assert_same_quaternion(blender, rotations.as_quat(scalar_first=True))
    np.testing.assert_allclose(Rotation.from_quat(blender, scalar_first=True).as_matrix(),
                               rotations.as_matrix(), atol=TOLERANCE)
    np.testing.assert_allclose(blender, xyzw[:, [3, 0, 1, 2]], atol=1e-15)  # the sign is kept


@pytest.mark.parametrize("intrinsic", [False, True])
@pytest.mark.parametrize("sequence", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_euler_conventions_match_scipys_from_euler(rotations, sequence, intrinsic):
    scipy_sequence = sequence.upper() if intrinsic else sequence.lower()
    stated = Convention(f"scipy {scipy_sequence}", "euler", euler_sequence=sequence, intrinsic=intrinsic,
                        degrees=True, euler_components=tuple(sequence.lower()))
    angles = rotations.as_euler(scipy_sequence, degrees=True)
    assert_same_quaternion(translate(angles, stated, "scipy"), rotations.as_quat())
    back = translate(rotations.as_quat(), "scipy", stated)
    np.testing.assert_allclose(Rotation.from_euler(scipy_sequence, back, degrees=True).as_matrix(),
                               rotations.as_matrix(), atol=TOLERANCE)


def test_gltf_is_blenders_rotation_conjugated_by_its_exporters_axis_change(rotations):
    expected = Rotation.from_matrix(Y_UP @ rotations.as_matrix() @ Y_UP.T).as_quat()
    assert_same_quaternion(translate(rotations.as_quat(scalar_first=True), "blender", "gltf"), expected)


def test_threejs_xyz_is_intrinsic_and_behaves_like_blenders_zyx():
    rng = np.random.default_rng(3)
    euler = rng.uniform(-np.pi, np.pi, size=(COUNT, 3))
    gltf = translate(euler, "threejs", "gltf")  # glTF and three.js share their axes
    assert_same_quaternion(gltf, threejs_quaternion(euler))
    # The same three angles mean the same rotation as Blender's ZYX Euler.
    np.testing.assert_allclose(rotmath.euler_to_matrix(euler, "ZYX"),
                               Rotation.from_quat(threejs_quaternion(euler)).as_matrix(), atol=TOLERANCE)
    three_on_blender_axes = Convention("three.js angles on Blender's axes", "euler", euler_sequence="XYZ",
                                       intrinsic=True)
    blender_zyx = Convention("Blender ZYX Euler", "euler", euler_sequence="ZYX")
    principal = translate(euler, three_on_blender_axes, three_on_blender_axes)
    np.testing.assert_allclose(translate(principal, three_on_blender_axes, blender_zyx), principal, atol=TOLERANCE)


def test_unity_applies_z_then_x_then_y_in_its_left_handed_frame():
    rng = np.random.default_rng(4)
    euler = rng.uniform(-180, 180, size=(COUNT, 3))
    unity_quaternions = Convention("Unity Quaternion", "quaternion", axes=("-x", "z", "-y"), quaternion_order="xyzw")
    assert_same_quaternion(translate(euler, "unity", unity_quaternions), unity_quaternion(euler))


def test_a_left_turn_in_blender_is_negative_yaw_in_unity_and_unreal():
    left_turn = [math.cos(math.radians(45)), 0.0, 0.0, math.sin(math.radians(45))]  # +90 about Blender's Z
    np.testing.assert_allclose(translate(left_turn, "blender", "unity"), [0.0, -90.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(translate(left_turn, "blender", "unreal"), [0.0, -90.0, 0.0], atol=1e-12)
    # A point in front of a Blender character (-Y) is in front in Unity (+Z) and keeps its place when turned.
    front = np.array([0.0, -1.0, 0.0])
    np.testing.assert_allclose(UNITY @ front, [0.0, 0.0, 1.0])
    turned = blender_matrix([0.0, -90.0, 0.0], "unity") @ front
    np.testing.assert_allclose(turned, [1.0, 0.0, 0.0], atol=1e-12)  # turned to Blender's +X: a left turn


def test_unreal_rotator_is_its_source_formula():
    rng = np.random.default_rng(5)
    rotators = rng.uniform(-180, 180, size=(COUNT, 3))
    unreal_quaternions = Convention("Unreal FQuat", "quaternion", axes=("x", "-y", "z"), quaternion_order="xyzw")
    assert_same_quaternion(translate(rotators, "unreal", unreal_quaternions), unreal_quaternion(rotators))
    # FRotator(0, 90, 0) turns Unreal's forward (+X) to its right (+Y).
    np.testing.assert_allclose(tool_matrix([0, 90, 0], "unreal") @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_maya_xyz_applies_x_first_about_the_parents_axes():
    rng = np.random.default_rng(6)
    euler = rng.uniform(-180, 180, size=(COUNT, 3))
    maya_quaternions = Convention("Maya quaternion", "quaternion", axes=("x", "z", "-y"), quaternion_order="xyzw")
    assert_same_quaternion(translate(euler, "maya", maya_quaternions),
                           Rotation.from_euler("xyz", euler, degrees=True).as_quat())


# --- every pair, round trips, near gimbal lock -------------------------------------------------------

# The value that locks at +-90 degrees (pi/2) in each Euler preset: the middle axis of its order.
LOCKING_VALUE = {"threejs": 1, "unity": 0, "unreal": 0, "maya": 1}
LOCKING_STATED = {"intrinsic YXZ": 1}
STATED = {  # conventions a user might state, translated with the presets
    "intrinsic YXZ": Convention("intrinsic YXZ radians", "euler", euler_sequence="YXZ",
                                               intrinsic=True, euler_components=("y", "x", "z")),
    "matrix": Convention("Blender matrix", "matrix"),
}


def near_lock_rotations(count_per_preset=400, seed=8):
    """Blender rotations that some Euler preset holds within 1e-12 to 1e-3 radians of lock (or exactly at it)."""
    rng = np.random.default_rng(seed)
    matrices = []
    for preset, locking in LOCKING_VALUE.items():
        full_turn = 360.0 if PRESETS[preset].degrees else 2 * np.pi
        values = rng.uniform(-full_turn / 2, full_turn / 2, size=(count_per_preset, 3))
        offsets = np.concatenate([[0.0], 10.0 ** rng.uniform(-12, -3, size=count_per_preset - 1)])
        offsets *= rng.choice([-1.0, 1.0], size=count_per_preset)
        scale = 1.0 if not PRESETS[preset].degrees else 180.0 / np.pi
        values[:, locking] = rng.choice([-1.0, 1.0], size=count_per_preset) * full_turn / 4 + offsets * scale
        matrices.append(blender_matrix(values, preset))
    return Rotation.from_matrix(np.concatenate(matrices))


@pytest.fixture(scope="module")
def samples(rotations):
    return Rotation.concatenate([rotations, near_lock_rotations()])


def _values_in(rotation, name):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Gimbal lock detected")
        return _values_in_unwarned(rotation, name)


def _values_in_unwarned(rotation, name):
    if name in PRESETS:
        return tool_values(rotation, name)
    conv = STATED[name]
    if conv.representation == "matrix":
        return rotation.as_matrix()
    return rotation.as_euler("YXZ")  # intrinsic YXZ, angles in sequence order


def _matrix_of(values, name):
    if name in PRESETS:
        return blender_matrix(values, name)
    if STATED[name].representation == "matrix":
        return np.asarray(values)
    return Rotation.from_euler("YXZ", values).as_matrix()


ALL = list(PRESETS) + list(STATED)


def _convention(name):
    return name if name in PRESETS else STATED[name]


@pytest.mark.parametrize("source, target", list(itertools.product(ALL, ALL)))
def test_every_pair_keeps_the_rotation_and_round_trips(samples, source, target):
    values = _values_in(samples, source)
    translated = translate(values, _convention(source), _convention(target))
    # What the values say (scipy's as_euler is off by up to 1e-7 within 1e-7 of lock, where it warns).
    expected = _matrix_of(values, source)
    np.testing.assert_allclose(_matrix_of(translated, target), expected, atol=TOLERANCE)
    back = translate(translated, _convention(target), _convention(source))
    np.testing.assert_allclose(_matrix_of(back, source), expected, atol=TOLERANCE)
    representation = PRESETS[source].representation if source in PRESETS else STATED[source].representation
    if representation == "quaternion":
        assert_same_quaternion(back, values)
    elif representation == "euler":
        # Away from lock the angles themselves come back (both sides on the principal branch); at lock only
        # the matrix is defined, which was checked above.
        conv = PRESETS[source] if source in PRESETS else STATED[source]
        locking = {**LOCKING_VALUE, **LOCKING_STATED}[source]
        middle = np.abs(values[:, locking]) * (np.pi / 180.0 if conv.degrees else 1.0)
        margin = np.abs(middle - np.pi / 2)
        clear = margin > 1e-3
        assert clear.sum() > 0.9 * COUNT
        full_turn = 360.0 if conv.degrees else 2 * np.pi  # -180 and 180 degrees are one angle
        difference = (back[clear] - values[clear] + full_turn / 2) % full_turn - full_turn / 2
        np.testing.assert_allclose(difference, 0.0, atol=TOLERANCE * full_turn / (2 * np.pi))


def test_the_docstring_examples_hold():
    import doctest

    assert doctest.testmod(rotmath.conventions).failed == 0


def test_values_keep_any_leading_shape():
    q = Rotation.random(24, random_state=1).as_quat().reshape(2, 3, 4, 4)
    assert translate(q, "gltf", "unity").shape == (2, 3, 4, 3)
    assert translate(q, "gltf", Convention("m", "matrix")).shape == (2, 3, 4, 3, 3)
    assert translate(q[0, 0, 0], "gltf", "blender").shape == (4,)


# --- errors say which convention and which value -----------------------------------------------------

@pytest.mark.parametrize("values, source, message", [
    ([1.0, 2.0], "unity", r"unity: expected values of shape \(\.\.\., 3\) \(x, y, z\), got shape \(2,\)"),
    ([[0, 0, 0], [0, np.nan, 0]], "unity", r"unity: value y at index 1 is NaN or infinite"),
    ([[0, 0, 0], [0, 0, np.inf]], "unreal", r"unreal: value roll at index 1 is NaN or infinite"),
    ([[0, 0, 0, 1], [0, 0, 0, 0]], "gltf", r"gltf: zero quaternion at index 1 is no rotation"),
    (["a", "b", "c"], "maya", r"maya: values cannot be read as numbers"),
    (np.diag([1.0, 1.0, -1.0]), Convention("mine", "matrix"), r"mine: not a rotation matrix"),
])
def test_bad_values_are_refused_naming_the_convention_and_the_value(values, source, message):
    with pytest.raises(ValueError, match=message):
        translate(values, source, "blender")


def test_unknown_presets_and_bad_conventions_are_refused():
    with pytest.raises(ValueError, match=r"unknown convention 'godot'; expected a Convention or one of "
                                         r"blender, gltf, threejs, unity, unreal, maya, scipy"):
        translate([0, 0, 0], "godot", "blender")
    with pytest.raises(ValueError, match=r"convention 'odd': axes \('x', 'x', 'z'\) must name x, y and z"):
        Convention("odd", "quaternion", axes=("x", "x", "z"))
    with pytest.raises(ValueError, match=r"convention 'odd': axis 'w' is not an axis"):
        Convention("odd", "quaternion", axes=("x", "y", "w"))
    with pytest.raises(ValueError, match=r"convention 'odd': quaternion order 'xyz' must be a permutation"):
        Convention("odd", "quaternion", quaternion_order="xyz")
    with pytest.raises(ValueError, match=r"convention 'odd': Euler sequence 'XYX' must name X, Y and Z"):
        Convention("odd", "euler", euler_sequence="XYX")
    with pytest.raises(ValueError, match=r"convention 'odd': representation 'rotor'"):
        Convention("odd", "rotor")
    assert rotmath.conventions.convention("Unity") is PRESETS["unity"]


# --- literals ----------------------------------------------------------------------------------------

def test_each_preset_writes_its_tools_literal():
    assert format_literal([10, 20, 30], "unity") == "Quaternion.Euler(10f, 20f, 30f)"
    assert format_literal([0.1, 0.2, 0.3], "threejs") == "new THREE.Euler(0.1, 0.2, 0.3, 'XYZ')"
    assert format_literal([0, 0, 0.5, 0.8660254], "scipy") == "Rotation.from_quat([0, 0, 0.5, 0.8660254])"
    assert format_literal([-20, 45.5, 0], "unreal") == "FRotator(-20, 45.5, 0)"
    assert format_literal([1, 0, 0, 0], "blender") == "Quaternion((1, 0, 0, 0))"
    assert format_literal([0, 0, 0, 1], "gltf") == '"rotation": [0, 0, 0, 1]'
    assert format_literal([1, 2, 3], "maya") == "cmds.xform(rotation=(1, 2, 3))"
    assert format_literal([1 / 3, 0, 0], "threejs", digits=3) == "new THREE.Euler(0.333, 0, 0, 'XYZ')"
    assert format_literal(np.eye(3), Convention("m", "matrix")) == "1, 0, 0, 0, 1, 0, 0, 0, 1"


@pytest.mark.parametrize("preset", list(PRESETS))
def test_each_literal_reads_back(preset):
    values = tool_values(Rotation.from_rotvec([0.3, -1.2, 0.4]), preset)
    np.testing.assert_allclose(parse_literal(format_literal(values, preset), preset), values, atol=1e-6)


def test_literals_and_plain_numbers_are_read():
    assert parse_literal("Quaternion.Euler(10f, -20.5f, 3e1f)", "unity").tolist() == [10.0, -20.5, 30.0]
    assert parse_literal("10 20 30", "unity").tolist() == [10.0, 20.0, 30.0]
    assert parse_literal("new Vector3(1, 2, 3)", "maya").tolist() == [1.0, 2.0, 3.0]  # not the 3 of Vector3
    assert parse_literal("[0.0, 0.0, .5, -0.5]", "gltf").tolist() == [0.0, 0.0, 0.5, -0.5]
    assert parse_literal("FRotator(1, 2, 3)", "unreal").tolist() == [1.0, 2.0, 3.0]


def test_unreadable_literals_say_which_convention_and_what_was_found():
    with pytest.raises(ValueError, match=r"unity: expected 3 numbers \(x, y, z\), found 2 in "
                                         r"'Quaternion.Euler\(10f, 20f\)'"):
        parse_literal("Quaternion.Euler(10f, 20f)", "unity")
    with pytest.raises(ValueError, match=r"threejs: the literal's Euler order 'YXZ' is not the convention's 'XYZ'"):
        parse_literal("new THREE.Euler(0.1, 0.2, 0.3, 'YXZ')", "threejs")
    with pytest.raises(ValueError, match=r"gltf: zero quaternion is no rotation"):
        translate(parse_literal("[0, 0, 0, 0]", "gltf"), "gltf", "blender")
