# SPDX-License-Identifier: GPL-3.0-or-later
"""Every choice the operators, the panels and the scene settings offer, listed once: the enum items
(one name and one tooltip per choice), and what a frame-range choice means in frames.

No bpy here: the items are plain tuples, built from the library's own identifiers and defaults
(``rotmath.ROTATION_MODES``, ``operations/identifiers.py``), which the command line's choices use too,
so they never disagree with what the library accepts; this module adds the names and tooltips.
"""

from .. import rotmath
from ..curvemath import keyplan
from ..operations import identifiers
from ..operations.identifiers import DEFAULT_SCOPE  # noqa: F401 (the panels and scene settings start with it)
from ..rotmath import conventions


def _items(identifiers_in_order, words):
    """(identifier, name, tooltip) per identifier, in the library's order; `words` maps each to
    (name, tooltip), and must name every one (KeyError otherwise)."""
    return tuple((identifier, *words[identifier]) for identifier in identifiers_in_order)


# --- rotation modes and Euler orders -----------------------------------------------------------------

def _euler_description(order):
    first, middle, last = order
    return (f"{first} first, then {middle}, then {last}, about the parent's axes; {middle} locks at "
            "+-90 degrees")


_MODE_NAMES = {"QUATERNION": "Quaternion (WXYZ)", "AXIS_ANGLE": "Axis Angle",
               **{order: f"{order} Euler" for order in rotmath.EULER_ORDERS}}
_MODE_DESCRIPTIONS = {
    "QUATERNION": "No gimbal lock; interpolates the shortest way between keys",
    "AXIS_ANGLE": "An angle about an axis (W is the angle)",
    **{order: _euler_description(order) for order in rotmath.EULER_ORDERS},
}

#: Blender's eight rotation modes, in Blender's order.
ROTATION_MODE_ITEMS = tuple((mode, _MODE_NAMES[mode], _MODE_DESCRIPTIONS[mode]) for mode in rotmath.ROTATION_MODES)
#: Convert's choice of "each object and bone to its own best Euler order", after the rotation modes.
BEST_ORDER = "BEST_ORDER"
CONVERT_MODE_ITEMS = ROTATION_MODE_ITEMS + (
    (BEST_ORDER, "Each to Its Best Order",
     "Each object and bone to the Euler order that keeps it farthest from gimbal lock (as the Rotation "
     "Order panel ranks them), in one click"),)
#: The six Euler orders, with the same names and tooltips.
EULER_ORDER_ITEMS = tuple(item for item in ROTATION_MODE_ITEMS if item[0] in rotmath.EULER_ORDERS)


# --- how an operation keys and plays -----------------------------------------------------------------

METHOD_ITEMS = _items(identifiers.METHODS, {
    "ADAPTIVE": ("Adaptive",
                 "Keep the keyed frames and add keys only where the motion would stray beyond the tolerance"),
    "KEYS": ("Keys Only",
             "Convert at the keyed frames only, keeping their timing and interpolation; in-betweens may move"),
    "BAKE": ("Bake", "Key every Step frames over the frame range; exact at the baked frames"),
})

INTERPOLATION_ITEMS = _items(identifiers.INTERPOLATIONS, {
    "SLERP": ("SLERP", "The shortest great arc between key poses, at an even angular speed with Uniform timing"),
    "NLERP": ("NLERP", "Normalized linear blend between key poses: the same arcs, the speed most game engines play"),
    "SQUAD": ("SQUAD", "A smooth spherical spline through the key poses: no change of angular velocity at the keys"),
})

TIMING_ITEMS = _items(identifiers.TIMINGS, {
    "UNIFORM": ("Uniform", "Even progress from key to key"),
    "ORIGINAL": ("Original", "Keep the original timing between keys (its ease-in and ease-out); only the path changes"),
})

TOLERANCE_UNIT_ITEMS = _items(identifiers.TOLERANCE_UNITS, {
    "DEGREES": ("Degrees", "Simplify: the largest angle each rotation may move, at any time"),
    "TIP_DISTANCE": ("Distance at Tips", "Simplify: the farthest any bone's head or tail may move (centimetres in "
                     "the scene), through its whole chain, at any time; objects, and bones with constraints or "
                     "drivers, keep the angle"),
})


# --- which targets -----------------------------------------------------------------------------------

SCOPE_ITEMS = _items(identifiers.SCOPES, {
    "SELECTED": ("Selected", "In Pose Mode the selected bones, in Object Mode the selected objects"),
    "ALL": ("All", "Every object and bone in the scene that has rotation animation"),
})
# DEFAULT_SCOPE (identifiers): the scope every panel starts with, for every operation; clicking a
# finding selects one bone, which must not narrow the next Fix without a word. The operators called
# without the panel (F3, scripts) keep Blender's convention, the selection; each redo panel shows its scope.


# --- findings -----------------------------------------------------------------------------------------

FINDING_KIND_ITEMS = (
    ("GIMBAL", "Gimbal Lock",
     "Frames where the Euler order's middle axis is within the threshold of +-90 degrees: two axes "
     "line up and curves flip or jitter", "ORIENTATION_GIMBAL", 1),
    ("FLIP", "Sign Flip",
     "Two quaternion keys of opposite sign: the same poses, but Blender swings the long way between them",
     "ARROW_LEFTRIGHT", 2),
    ("DISCONTINUITY", "Euler Jump",
     "An Euler channel that jumps between adjacent keys (a whole-turn wrap or a branch flip)",
     "IPO_CONSTANT", 4),
)
KIND_ICONS = {identifier: icon for identifier, _name, _description, icon, _value in FINDING_KIND_ITEMS}
KIND_NAMES = {identifier: name for identifier, name, _description, _icon, _value in FINDING_KIND_ITEMS}

#: How the findings list sorts (by name is Blender's own A-Z sort, beside these).
SORT_ITEMS = (
    ("TARGET", "Target", "By target, then frame", "OUTLINER_OB_ARMATURE", 0),
    ("FRAME", "Frame", "By frame, then target", "TIME", 1),
    ("SEVERITY", "Severity", "Worst first: sign flips, then jumps by size, then gimbal lock by margin",
     "ERROR", 2),
)


# --- the clipboard's conventions ---------------------------------------------------------------------

_CONVENTION_LABELS = {"blender": "Blender", "gltf": "glTF", "threejs": "three.js", "unity": "Unity",
                      "unreal": "Unreal", "maya": "Maya", "scipy": "SciPy"}


def convention_label(name):
    """A convention's name for people: "three.js" for "threejs"."""
    return _CONVENTION_LABELS.get(name, name)


def copied_rotation_label(name, is_bone):
    """What Copy As copies (and Paste From sets) for a bone or an object in convention `name`, in a few
    words for the sidebar: a glTF node's rotation for a bone in glTF or three.js (as Blender's glTF
    exporter writes its joint: relative to the parent joint, rest included), else the stored rotation
    in the tool's axes (a bone's basis, relative to its rest pose)."""
    if not is_bone:
        return "Rotation relative to the parent"
    if conventions.PRESETS[name].joints:
        return "glTF node rotation (rest included)"
    return f"Blender basis, in {convention_label(name)} axes"


CONVENTION_ITEMS = tuple(
    (name, convention_label(name), f"{convention_label(name)}: {conventions.PRESETS[name].describe()}", index)
    for index, name in enumerate(identifiers.CONVENTIONS))


# --- which frames ------------------------------------------------------------------------------------

FRAME_RANGE_ITEMS = _items(identifiers.FRAME_RANGES, {
    "KEYED": ("Keyed Range", "From the first to the last key of each rotation"),
    "SCENE": ("Scene Range", "The scene's frame range (the preview range when it is on)"),
    "CUSTOM": ("Custom", "From Start to End"),
})
#: For an operation that has no keys to go by (Bake Visual bakes what constraints show).
FRAME_RANGE_ITEMS_WITHOUT_KEYS = FRAME_RANGE_ITEMS[1:]


def scene_frame_range(scene):
    """The scene's range as the Timeline plays it: the preview range when it is on."""
    if scene.use_preview_range:
        return (float(scene.frame_preview_start), float(scene.frame_preview_end))
    return (float(scene.frame_start), float(scene.frame_end))


def frames_of(range_mode, scene, frame_start, frame_end):
    """The (start, end) a frame-range choice means for a library call, None for 'KEYED'.

    Raises ValueError, with :func:`keyplan.validate_frame_range`'s sentence, for a range that ends
    before it starts or that cannot be sampled, before anything is read or written.
    """
    if range_mode == "KEYED":
        return None
    if range_mode == "SCENE":
        frames = scene_frame_range(scene)
    elif range_mode == "CUSTOM":
        frames = (float(frame_start), float(frame_end))
    else:
        raise ValueError(f"unknown frame range {range_mode!r}; expected one of "
                         f"{', '.join(item[0] for item in FRAME_RANGE_ITEMS)}")
    keyplan.validate_frame_range(frames)
    return frames
