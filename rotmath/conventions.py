"""Rotation conventions of other tools: say one orientation in another tool's terms.

A rotation is only numbers plus a convention: where the tool's axes point in Blender's world (Z-up or
Y-up, right- or left-handed), and how it writes a rotation down (Euler angles: the axis sequence,
intrinsic or extrinsic, degrees or radians, which angle goes where and with which sign; quaternions:
the component order; or a 3x3 matrix). A :class:`Convention` states all of that, :data:`PRESETS`
holds those of common tools, and :func:`translate` turns values of one into values of another.

A convention's ``axes`` is a signed permutation: ``axes[i]`` is the Blender axis (with its sign) that
the tool's i-th axis points along, so ``("x", "z", "-y")`` (glTF) reads "the tool's X is Blender's X,
its Y (up) is Blender's Z, its Z (front) is Blender's -Y". Written as a matrix M whose row i is that
signed unit vector, a vector v in Blender's coordinates is ``M @ v`` in the tool's, and a rotation R
of Blender's world is ``M @ R @ M.T`` in the tool's. When M has determinant -1 the tool's frame is
left-handed; ``M @ R @ M.T`` is still a proper rotation of the tool's coordinate triples, and a
quaternion (w, v) becomes (w, -M v).

>>> import numpy as np
>>> (np.round(translate([0.0, 90.0, 0.0], "unity", "unreal"), 6) + 0.0).tolist()  # pitch, yaw, roll
[0.0, 90.0, 0.0]
>>> np.round(translate([0.0, 0.0, 90.0], "maya", "gltf"), 6).tolist()       # x, y, z, w
[0.0, 0.0, 0.707107, 0.707107]

Everything is float64 and batch-first: values of shape (..., n) (or (..., 3, 3) for matrices) in,
the same leading shape out. Quaternion signs are kept where they can be (q and -q are one rotation).
Euler results are on the principal branch (middle angle within +-90 degrees), so a track that must
stay continuous goes through :func:`rotmath.euler_continuous` afterwards.
"""

import re
from dataclasses import dataclass

import numpy as np

from ._checks import _ZERO_NORM, _first_bad_index
from .conversions import (
    euler_to_quaternion, matrix_to_quaternion, quaternion_multiply, quaternion_to_euler, quaternion_to_matrix,
)

REPRESENTATIONS = ("quaternion", "euler", "matrix")

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
_SIGNED_AXIS = re.compile(r"^([+-]?)([xyz])$")


def _parse_signed_axis(text, what, name):
    match = _SIGNED_AXIS.match(str(text).strip().lower())
    if match is None:
        raise ValueError(f"convention {name!r}: {what} {text!r} is not an axis such as 'x', '-y' or '+z'")
    return (-1.0 if match.group(1) == "-" else 1.0), _AXIS_INDEX[match.group(2)]


@dataclass(frozen=True)
class Convention:
    """How a tool writes a rotation down, and where its axes point in Blender's world.

    Parameters
    ----------
    name : str
        Used in error messages and listings.
    representation : {'quaternion', 'euler', 'matrix'}
    axes : tuple of 3 str
        The Blender axis each of the tool's X, Y, Z axes points along, with a sign: ``("x", "y", "z")``
        is Blender's own frame, ``("x", "z", "-y")`` glTF's Y-up frame, ``("-x", "z", "-y")`` Unity's
        left-handed one. Must be a signed permutation.
    quaternion_order : str
        Quaternions only: the component order, a permutation of 'wxyz' ('xyzw' for glTF and scipy).
    euler_sequence : str
        Euler only: the tool's axes in the order the rotations are applied, e.g. 'XYZ'.
    intrinsic : bool
        Euler only: True when each rotation turns about the axes already rotated by the ones before it
        (three.js, scipy's upper-case sequences), False when about the fixed parent axes (Blender, Maya,
        Unity, scipy's lower-case sequences). Intrinsic 'XYZ' is extrinsic 'ZYX'.
    degrees : bool
        Euler only: angles in degrees (else radians).
    euler_components : tuple of 3 str
        Euler only: for each of the three values, in the order they are written, the axis it is an angle
        about, with a sign for tools whose positive angle turns the other way: ``("x", "y", "z")`` for
        ``Euler(x, y, z)``, ``("-y", "z", "-x")`` for Unreal's ``FRotator(pitch, yaw, roll)``.
    value_names : tuple of str, optional
        Names of the values for messages and listings (default: from the representation).
    source : str
        Where the definition comes from (documentation, source code), for people.
    joints : bool
        The tool's bones are nodes as Blender's glTF exporter writes them (glTF, and three.js, which
        loads glTF as it is): a bone's rotation is its joint's, relative to the parent joint, rest
        included (:func:`from_blender_joint_quaternion`). False: a bone's rotation is Blender's own
        (relative to its rest pose) read in the tool's axes, as an object's.
    literal : str
        A ``str.format`` template that writes one rotation as the tool's own code, e.g.
        ``"Quaternion.Euler({0}f, {1}f, {2}f)"``; empty for a plain list of numbers.
    """

    name: str
    representation: str
    axes: tuple = ("x", "y", "z")
    quaternion_order: str = "wxyz"
    euler_sequence: str = "XYZ"
    intrinsic: bool = False
    degrees: bool = False
    euler_components: tuple = ("x", "y", "z")
    value_names: tuple = ()
    source: str = ""
    literal: str = ""
    joints: bool = False

    def __post_init__(self):
        name = self.name
        if self.representation not in REPRESENTATIONS:
            raise ValueError(f"convention {name!r}: representation {self.representation!r} is not one of "
                             f"{', '.join(REPRESENTATIONS)}")
        axes = tuple(_parse_signed_axis(axis, "axis", name) for axis in self.axes)
        if len(axes) != 3 or sorted(index for _sign, index in axes) != [0, 1, 2]:
            raise ValueError(f"convention {name!r}: axes {self.axes!r} must name x, y and z once each "
                             "(a signed permutation)")
        if self.representation == "quaternion" and sorted(self.quaternion_order.lower()) != sorted("wxyz"):
            raise ValueError(f"convention {name!r}: quaternion order {self.quaternion_order!r} must be a "
                             "permutation of 'wxyz'")
        if self.representation == "euler":
            sequence = self.euler_sequence.lower()
            if len(sequence) != 3 or sorted(sequence) != ["x", "y", "z"]:
                raise ValueError(f"convention {name!r}: Euler sequence {self.euler_sequence!r} must name X, "
                                 "Y and Z once each (Tait-Bryan angles)")
            components = tuple(_parse_signed_axis(axis, "Euler component", name)
                               for axis in self.euler_components)
            if len(components) != 3 or sorted(index for _sign, index in components) != [0, 1, 2]:
                raise ValueError(f"convention {name!r}: Euler components {self.euler_components!r} must "
                                 "name x, y and z once each")
        if self.value_names and len(self.value_names) != self.size:
            raise ValueError(f"convention {name!r}: {len(self.value_names)} value names for "
                             f"{self.size} values")

    # --- derived facts ------------------------------------------------------------------------------

    @property
    def axis_matrix(self):
        """M, shape (3, 3): a Blender vector v is ``M @ v`` in this convention's coordinates."""
        matrix = np.zeros((3, 3))
        for row, axis in enumerate(self.axes):
            sign, column = _parse_signed_axis(axis, "axis", self.name)
            matrix[row, column] = sign
        return matrix

    @property
    def handedness(self):
        """'right' or 'left': the handedness of the tool's frame (Blender's is right-handed)."""
        return "right" if np.linalg.det(self.axis_matrix) > 0 else "left"

    @property
    def size(self):
        """Number of values of one rotation: 4, 3 or 9 (a matrix, read as shape (3, 3))."""
        return {"quaternion": 4, "euler": 3, "matrix": 9}[self.representation]

    @property
    def names(self):
        """Names of the values, in the order they are written."""
        if self.value_names:
            return tuple(self.value_names)
        if self.representation == "quaternion":
            return tuple(self.quaternion_order.lower())
        if self.representation == "euler":
            return tuple(_parse_axis_name(axis) for axis in self.euler_components)
        return tuple(f"m{row}{column}" for row in range(3) for column in range(3))

    @property
    def blender_order(self):
        """Euler only: Blender's order of the same angles (extrinsic, first applied first)."""
        sequence = self.euler_sequence.upper()
        return sequence[::-1] if self.intrinsic else sequence

    @property
    def unit(self):
        """'degrees', 'radians' or '' (not Euler)."""
        if self.representation != "euler":
            return ""
        return "degrees" if self.degrees else "radians"

    def describe(self):
        """One line for people, e.g. "Euler ZXY extrinsic (x, y, z) in degrees, left-handed axes (-x, z, -y)"."""
        if self.representation == "quaternion":
            what = f"quaternion ({', '.join(self.names)})"
        elif self.representation == "euler":
            kind = "intrinsic" if self.intrinsic else "extrinsic"
            what = f"Euler {self.euler_sequence.upper()} {kind} ({', '.join(self.names)}) in {self.unit}"
        else:
            what = "3x3 rotation matrix (row by row)"
        return f"{what}, {self.handedness}-handed axes ({', '.join(self.axes)})"


def _parse_axis_name(axis):
    return str(axis).strip().lower().lstrip("+")


# --- the presets -------------------------------------------------------------------------------------

# Blender's glTF exporter (io_scene_gltf2, "+Y Up" on by default) and FBX exporter (axis_forward='-Z',
# axis_up='Y', its defaults) both write Blender's (x, y, z) as (x, z, -y).
_Y_UP = ("x", "z", "-y")

PRESETS = {
    "blender": Convention(
        "blender", "quaternion", ("x", "y", "z"), quaternion_order="wxyz",
        source="Blender: rotation_quaternion is stored (w, x, y, z); Z-up, right-handed",
        literal="Quaternion(({0}, {1}, {2}, {3}))"),
    "gltf": Convention(
        "gltf", "quaternion", _Y_UP, quaternion_order="xyzw",
        source="glTF 2.0 spec: node rotation is a unit quaternion (x, y, z, w), +Y up, +Z front; axes as "
               "Blender's glTF exporter writes them (checked against it in tests/blender)",
        literal='"rotation": [{0}, {1}, {2}, {3}]', joints=True),
    "threejs": Convention(
        "threejs", "euler", _Y_UP, euler_sequence="XYZ", intrinsic=True, degrees=False,
        source="three.js Euler docs and Quaternion.setFromEuler: order 'XYZ' is R = Rx Ry Rz (intrinsic), "
               "radians; Y-up as its GLTFLoader reads glTF",
        literal="new THREE.Euler({0}, {1}, {2}, 'XYZ')", joints=True),
    "unity": Convention(
        "unity", "euler", ("-x", "z", "-y"), euler_sequence="ZXY", intrinsic=False, degrees=True,
        source="Unity Quaternion.Euler docs: z about Z, then x about X, then y about Y, degrees; "
               "left-handed Y-up; axes as Unity's FBX import of Blender's default FBX export "
               "(FBX (x, z, -y), then Unity negates X)",
        literal="Quaternion.Euler({0}f, {1}f, {2}f)"),
    "unreal": Convention(
        "unreal", "euler", ("x", "-y", "z"), euler_sequence="XYZ", intrinsic=False, degrees=True,
        euler_components=("-y", "z", "-x"), value_names=("pitch", "yaw", "roll"),
        source="Unreal FRotator::Quaternion(): roll about X, then pitch about Y, then yaw about Z, degrees, "
               "pitch and roll negated; left-handed Z-up; axes as Unreal's FBX import (negates Y) of "
               "Blender's FBX export",
        literal="FRotator({0}, {1}, {2})"),
    "maya": Convention(
        "maya", "euler", _Y_UP, euler_sequence="XYZ", intrinsic=False, degrees=True,
        source="Maya rotateOrder xyz (X first, about the parent's axes), degrees; Y-up; axes as Blender's "
               "FBX export (-Z forward, Y up) that Maya reads",
        literal="cmds.xform(rotation=({0}, {1}, {2}))"),
    "scipy": Convention(
        "scipy", "quaternion", ("x", "y", "z"), quaternion_order="xyzw",
        source="scipy.spatial.transform.Rotation.from_quat: (x, y, z, w) unless scalar_first=True; "
               "Blender's own axes",
        literal="Rotation.from_quat([{0}, {1}, {2}, {3}])"),
}


def convention(name_or_convention):
    """A :class:`Convention` from a preset name (any case) or the convention itself."""
    if isinstance(name_or_convention, Convention):
        return name_or_convention
    key = str(name_or_convention).strip().lower()
    if key not in PRESETS:
        raise ValueError(f"unknown convention {name_or_convention!r}; expected a Convention or one of "
                         f"{', '.join(PRESETS)}")
    return PRESETS[key]


# --- translate ---------------------------------------------------------------------------------------

def _read_values(values, conv):
    """`values` as a float64 array of this convention's trailing shape, finite; names the bad value."""
    trailing = (3, 3) if conv.representation == "matrix" else (conv.size,)
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{conv.name}: values cannot be read as numbers ({error})") from None
    if array.ndim < len(trailing) or array.shape[array.ndim - len(trailing):] != trailing:
        expected = ", ".join(["..."] + [str(d) for d in trailing])
        raise ValueError(f"{conv.name}: expected values of shape ({expected}) ({', '.join(conv.names)}), "
                         f"got shape {array.shape}")
    finite = np.isfinite(array).reshape(array.shape[:array.ndim - len(trailing)] + (conv.size,))
    if not finite.all():
        bad_sample = ~finite.all(axis=-1)
        where = "" if bad_sample.ndim == 0 else f" at index {_first_bad_index(bad_sample)}"
        first_bad_row = finite.reshape(-1, conv.size)[int(np.flatnonzero(bad_sample)[0])]
        name = conv.names[int(np.flatnonzero(~first_bad_row)[0])]
        raise ValueError(f"{conv.name}: value {name}{where} is NaN or infinite")
    return array


def _quaternion_in_own_frame(array, conv):
    """Unit (w, x, y, z) quaternions, in the convention's own coordinates, of values read by _read_values."""
    if conv.representation == "quaternion":
        slots = ["wxyz".index(letter) for letter in conv.quaternion_order.lower()]
        q = np.empty(array.shape)
        q[..., slots] = array
        norm = np.linalg.norm(q, axis=-1)
        zero = norm < _ZERO_NORM
        if zero.any():
            where = "" if zero.ndim == 0 else f" at index {_first_bad_index(zero)}"
            raise ValueError(f"{conv.name}: zero quaternion{where} is no rotation")
        return q / norm[..., None]
    if conv.representation == "euler":
        xyz = np.empty(array.shape)
        scale = np.pi / 180.0 if conv.degrees else 1.0
        for position, component in enumerate(conv.euler_components):
            sign, slot = _parse_signed_axis(component, "Euler component", conv.name)
            xyz[..., slot] = (sign * scale) * array[..., position]
        return euler_to_quaternion(xyz, conv.blender_order)
    try:
        return matrix_to_quaternion(array)
    except ValueError as error:
        raise ValueError(f"{conv.name}: {error}") from None


def _values_from_quaternion(q, conv):
    """Values in the convention's representation of unit quaternions in its own coordinates."""
    if conv.representation == "quaternion":
        return q[..., ["wxyz".index(letter) for letter in conv.quaternion_order.lower()]]
    if conv.representation == "euler":
        xyz = quaternion_to_euler(q, conv.blender_order)
        scale = 180.0 / np.pi if conv.degrees else 1.0
        values = np.empty(xyz.shape)
        for position, component in enumerate(conv.euler_components):
            sign, slot = _parse_signed_axis(component, "Euler component", conv.name)
            values[..., position] = (sign * scale) * xyz[..., slot]
        return values
    return quaternion_to_matrix(q)


def _change_frame(q, matrix):
    """Quaternion (w, x, y, z) of ``matrix @ R @ matrix.T`` for a signed permutation `matrix`.

    Exact (a permutation and sign changes): the vector part turns with the matrix, negated when the
    matrix is a reflection, because then ``-matrix`` is the proper rotation that conjugates alike.
    """
    sign = 1.0 if np.linalg.det(matrix) > 0 else -1.0
    out = np.empty(q.shape)
    out[..., 0] = q[..., 0]
    out[..., 1:] = sign * (q[..., 1:] @ matrix.T)
    return out


def to_blender_quaternion(values, source):
    """Unit quaternions (w, x, y, z) in Blender's frame of values written in `source`'s convention.

    Parameters
    ----------
    values : array_like, shape (..., n), or (..., 3, 3) for a matrix convention
    source : str or Convention

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    glTF writes (x, y, z, w) with Y up; Blender (w, x, y, z) with Z up:

    >>> import numpy as np
    >>> q = to_blender_quaternion([0.0, 0.0, 0.0, 1.0], 'gltf')
    >>> (np.round(q, 4) + 0.0).tolist()
    [1.0, 0.0, 0.0, 0.0]
    """
    conv = convention(source)
    q = _quaternion_in_own_frame(_read_values(values, conv), conv)
    return _change_frame(q, conv.axis_matrix.T)  # M^T R' M is the rotation in Blender's frame


def from_blender_quaternion(q, target):
    """Values in `target`'s convention of quaternions (w, x, y, z) in Blender's frame.

    Parameters
    ----------
    q : array_like, shape (..., 4)
    target : str or Convention

    Returns
    -------
    ndarray, shape (..., n), or (..., 3, 3) for a matrix convention

    Examples
    --------
    Blender's identity written as glTF stores it, (x, y, z, w):

    >>> import numpy as np
    >>> (np.round(from_blender_quaternion([1.0, 0.0, 0.0, 0.0], 'gltf'), 4) + 0.0).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    conv = convention(target)
    q = _quaternion_in_own_frame(_read_values(q, PRESETS["blender"]), PRESETS["blender"])
    return _values_from_quaternion(_change_frame(q, conv.axis_matrix), conv)


# --- bones as glTF joints -----------------------------------------------------------------------------
#
# Blender's glTF exporter (io_scene_gltf2, blender/exp/tree.py and joints.py) gives each joint the world
# matrix  A @ P @ M  (A the armature object's world matrix, P the pose bone's matrix in the armature's
# space, M the axis change to +Y up) and writes a joint's local matrix relative to its parent's node:
# for a child joint  (A Pp M)^-1 (A P M) = M^T (Pp^-1 P) M,  for a root joint, whose parent is the
# armature object's node (world matrix A),  A^-1 A P M = P M.  Its rotations then get the axis change
# M R M^T of every node, so a child joint's rotation is  Pp^-1 P  in Blender's own numbers (M cancels),
# and a root joint's is  M P.

def _joint_axis_change(conv):
    """The quaternion of the convention's axis change M (a proper rotation for joint conventions)."""
    matrix = conv.axis_matrix
    if np.linalg.det(matrix) < 0:
        raise ValueError(f"{conv.name}: joints need right-handed axes, got {conv.axes}")
    return matrix_to_quaternion(matrix)


def from_blender_joint_quaternion(q, target, root=False):
    """Values in `target`'s convention of a bone as Blender's glTF exporter writes its joint node.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        (w, x, y, z): for a child joint, its rotation relative to the parent joint in the armature's
        space (``parent.matrix^-1 @ pose_bone.matrix``: rest included); for a root joint, the pose
        bone's rotation in the armature's space (``pose_bone.matrix``), since the armature object is
        its parent node.
    target : str or Convention
        A convention with ``joints`` (glTF, three.js).
    root : bool

    Returns
    -------
    ndarray, shape (..., n)

    Examples
    --------
    A child joint keeps Blender's numbers; a root joint turns from Z up to Y up:

    >>> import numpy as np
    >>> (np.round(from_blender_joint_quaternion([1.0, 0.0, 0.0, 0.0], 'gltf'), 4) + 0.0).tolist()
    [0.0, 0.0, 0.0, 1.0]
    >>> (np.round(from_blender_joint_quaternion([1.0, 0.0, 0.0, 0.0], 'gltf', root=True), 4) + 0.0).tolist()
    [-0.7071, 0.0, 0.0, 0.7071]
    """
    conv = convention(target)
    q = _quaternion_in_own_frame(_read_values(q, PRESETS["blender"]), PRESETS["blender"])
    if root:
        q = quaternion_multiply(_joint_axis_change(conv), q)
    return _values_from_quaternion(q, conv)


def to_blender_joint_quaternion(values, source, root=False):
    """The inverse of :func:`from_blender_joint_quaternion`: unit (w, x, y, z) of a joint's values.

    Examples
    --------
    >>> import numpy as np
    >>> (np.round(to_blender_joint_quaternion([-0.7071068, 0.0, 0.0, 0.7071068], 'gltf', root=True), 4)
    ...  + 0.0).tolist()
    [1.0, 0.0, 0.0, 0.0]
    """
    conv = convention(source)
    q = _quaternion_in_own_frame(_read_values(values, conv), conv)
    if root:
        change = _joint_axis_change(conv)
        q = quaternion_multiply(change * np.array([1.0, -1.0, -1.0, -1.0]), q)
    return q


def translate(values, source, target):
    """The same rotations written in `target`'s convention.

    Parameters
    ----------
    values : array_like, shape (..., n)
        Rotations as `source` writes them: n = 4 for a quaternion (in its component order), 3 for Euler
        angles (in its value order and unit); shape (..., 3, 3) for a matrix.
    source, target : str or Convention
        Preset names (see :data:`PRESETS`) or conventions.

    Returns
    -------
    ndarray, shape (..., m)
        Quaternions are unit length and keep the source's sign where both are quaternions; Euler angles
        are on the principal branch.

    Raises
    ------
    ValueError
        Naming the convention and the value that cannot be read (wrong count, NaN, a zero quaternion,
        a matrix that is no rotation), or an unknown preset.

    Examples
    --------
    >>> np.round(translate([1.0, 0.0, 0.0, 0.0], "blender", "gltf"), 6).tolist()
    [0.0, 0.0, 0.0, 1.0]
    >>> (np.round(translate([0.0, 90.0, 0.0], "unity", "blender"), 6) + 0.0).tolist()  # a turn to the right
    [0.707107, 0.0, 0.0, -0.707107]
    """
    source_conv, target_conv = convention(source), convention(target)
    q = _quaternion_in_own_frame(_read_values(values, source_conv), source_conv)
    # From the source's frame to Blender's (M_s^T) then to the target's (M_t): one signed permutation.
    change = target_conv.axis_matrix @ source_conv.axis_matrix.T
    return _values_from_quaternion(_change_frame(q, change), target_conv)


# --- literals ----------------------------------------------------------------------------------------

_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?:[fFdD](?![\w.]))?(?![\w.])")
_QUOTED_ORDER = re.compile(r"""['"]([XYZxyz]{3})['"]""")


def format_literal(values, target, digits=None):
    """One rotation, already in `target`'s convention, written as the tool's code.

    Parameters
    ----------
    values : array_like, shape (n,) (or (3, 3) for a matrix)
    target : str or Convention
    digits : int, optional
        Digits after the point, trailing zeros dropped; by default 6 for degrees (about 1e-8 radians)
        and 8 otherwise.

    Returns
    -------
    str

    Examples
    --------
    >>> format_literal([10, 20, 30], "unity")
    'Quaternion.Euler(10f, 20f, 30f)'
    """
    conv = convention(target)
    array = _read_values(values, conv).reshape(-1)
    if array.size != conv.size:
        raise ValueError(f"{conv.name}: a literal is one rotation of {conv.size} values, got {array.size}")
    if digits is None:
        digits = 6 if conv.representation == "euler" and conv.degrees else 8
    numbers = [_format_number(value, digits) for value in array]
    if conv.literal:
        return conv.literal.format(*numbers)
    return ", ".join(numbers)


def _format_number(value, digits):
    text = f"{value:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def parse_literal(text, source):
    """The values of one rotation read from a tool's literal or from plain numbers.

    Every number in `text` is read in order (a C# ``f`` suffix is allowed; digits inside names such as
    ``Vector3`` are not numbers), and there must be exactly as many as `source` has values. A quoted
    Euler order (three.js) must be the convention's own.

    Parameters
    ----------
    text : str
        For example ``"Quaternion.Euler(10f, 20f, 30f)"``, ``"[0, 0, 0, 1]"`` or ``"10 20 30"``.
    source : str or Convention

    Returns
    -------
    ndarray, shape (n,) (or (3, 3) for a matrix)

    Examples
    --------
    >>> parse_literal("new THREE.Euler(0.1, -0.2, 3e-1, 'XYZ')", "threejs").tolist()
    [0.1, -0.2, 0.3]
    """
    conv = convention(source)
    numbers = [float(match.group(0).rstrip("fFdD")) for match in _NUMBER.finditer(text)]
    if len(numbers) != conv.size:
        shown = text.strip() if len(text.strip()) <= 60 else text.strip()[:57] + "..."
        raise ValueError(f"{conv.name}: expected {conv.size} numbers ({', '.join(conv.names)}), found "
                         f"{len(numbers)} in {shown!r}")
    if conv.representation == "euler":
        for match in _QUOTED_ORDER.finditer(text):
            if match.group(1).upper() != conv.euler_sequence.upper():
                raise ValueError(f"{conv.name}: the literal's Euler order {match.group(1)!r} is not the "
                                 f"convention's {conv.euler_sequence.upper()!r}")
    array = np.array(numbers).reshape((3, 3) if conv.representation == "matrix" else (conv.size,))
    return _read_values(array, conv)


__all__ = [
    "REPRESENTATIONS", "Convention", "PRESETS", "convention", "translate", "to_blender_quaternion",
    "from_blender_quaternion", "from_blender_joint_quaternion", "to_blender_joint_quaternion", "format_literal",
    "parse_literal",
]
