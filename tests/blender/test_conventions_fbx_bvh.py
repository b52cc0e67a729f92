"""Conventions that Blender's FBX and BVH exporters write, stated as Convention objects and checked.

- FBX with Apply Transform (bake_space_transform): an object's "Lcl Rotation" is Euler XYZ (FBX's default
  rotation order: X first, about the parent's axes) in degrees, on the axes (x, z, -y) that the Y-up
  presets assume. Without it (the default) the axis change is put into each root object's own rotation
  (M R, not M R M^T): that is no change of convention, and is checked as such.
- BVH: "Zrotation Xrotation Yrotation" channels are intrinsic Z, X, Y angles in degrees, in channel
  order, on Blender's own axes (the exporter has no axis setting).

The FBX file is read with the FBX importer's own parser (io_scene_fbx.parse_fbx).
"""

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor import rotmath
from rotation_doctor.rotmath import Convention, translate

TOLERANCE = 1e-5
Y_UP = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)

FBX_APPLY_TRANSFORM = Convention("FBX (Apply Transform)", "euler", axes=("x", "z", "-y"), euler_sequence="XYZ",
                                 degrees=True)
FBX_LOCAL = Convention("FBX Lcl Rotation", "euler", euler_sequence="XYZ", degrees=True)
BVH_ZXY = Convention("BVH Zrotation Xrotation Yrotation", "euler", euler_sequence="ZXY", intrinsic=True,
                     degrees=True, euler_components=("z", "x", "y"))


def _random_unit_quaternions(count, seed):
    q = np.random.default_rng(seed).normal(size=(count, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _fbx_local_rotations(path):
    """{object name: Lcl Rotation (degrees)} of every Model in a binary FBX file."""
    from io_scene_fbx import parse_fbx

    root, _version = parse_fbx.parse(str(path))
    rotations = {}
    objects = next(element for element in root.elems if element.id == b"Objects")
    for model in (element for element in objects.elems if element.id == b"Model"):
        name = model.props[1].split(b"\x00\x01")[0].decode()
        rotations[name] = np.zeros(3)  # FBX leaves out a zero rotation
        for group in (element for element in model.elems if element.id == b"Properties70"):
            for prop in group.elems:
                if prop.props[0] == b"Lcl Rotation":
                    rotations[name] = np.array(prop.props[4:7], dtype=float)
    return rotations


@pytest.fixture
def quaternion_empties(empty_scene):
    addon_utils.enable("io_scene_fbx", default_set=False)
    objects = []
    for index, q in enumerate(_random_unit_quaternions(6, seed=23)):
        obj = rigs.new_empty(f"Empty {index}")
        obj.rotation_mode = "QUATERNION"
        obj.rotation_quaternion = tuple(q)
        objects.append(obj)
    return objects


def test_fbx_with_apply_transform_writes_xyz_degrees_on_y_up_axes(quaternion_empties, tmp_path):
    path = tmp_path / "applied.fbx"
    bpy.ops.export_scene.fbx(filepath=str(path), object_types={"EMPTY"}, bake_anim=False,
                             bake_space_transform=True)
    written = _fbx_local_rotations(path)
    for obj in quaternion_empties:
        expected = translate(tuple(obj.rotation_quaternion), "blender", FBX_APPLY_TRANSFORM)
        # As matrices: two Euler triples can be one rotation.
        np.testing.assert_allclose(rotmath.euler_to_matrix(np.radians(written[obj.name]), "XYZ"),
                                   rotmath.euler_to_matrix(np.radians(expected), "XYZ"), atol=TOLERANCE)


def test_fbx_by_default_puts_the_axis_change_into_root_rotations(quaternion_empties, tmp_path):
    path = tmp_path / "default.fbx"
    bpy.ops.export_scene.fbx(filepath=str(path), object_types={"EMPTY"}, bake_anim=False)
    written = _fbx_local_rotations(path)
    for obj in quaternion_empties:
        rotation = rotmath.quaternion_to_matrix(tuple(obj.rotation_quaternion))
        stored = rotmath.euler_to_matrix(np.radians(written[obj.name]), "XYZ")
        np.testing.assert_allclose(stored, Y_UP @ rotation, atol=TOLERANCE)
        # ... which is the Y-up axes' own rotation M R M^T followed by M: not a change of convention alone.
        in_y_up = rotmath.euler_to_matrix(np.radians(translate(tuple(obj.rotation_quaternion), "blender",
                                                               FBX_LOCAL)), "XYZ")
        np.testing.assert_allclose(stored, Y_UP @ in_y_up, atol=TOLERANCE)


def test_bvh_channels_are_intrinsic_in_channel_order_on_blenders_axes(empty_scene, tmp_path):
    addon_utils.enable("io_anim_bvh", default_set=False)
    rig = rigs.new_armature([])
    bpy.ops.object.mode_set(mode="EDIT")
    bone = rig.data.edit_bones.new("Root")
    bone.head, bone.tail = (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)  # rest pose = Blender's axes
    bpy.ops.object.mode_set(mode="OBJECT")
    quaternions = _random_unit_quaternions(5, seed=29)
    rigs.key_rotation(rig.pose.bones["Root"], "QUATERNION", range(1, 6), quaternions)
    empty_scene.frame_start, empty_scene.frame_end = 1, 5
    path = tmp_path / "motion.bvh"
    bpy.context.view_layer.objects.active = rig
    bpy.ops.export_anim.bvh(filepath=str(path), frame_start=1, frame_end=5, rotate_mode="ZXY")

    lines = path.read_text().splitlines()
    assert "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" in [l.strip() for l in lines]
    motion = np.array([[float(v) for v in line.split()] for line in lines[lines.index("MOTION") + 3:]])
    assert motion.shape == (5, 6)
    for written, q in zip(motion[:, 3:6], quaternions):
        np.testing.assert_allclose(rotmath.quaternion_to_matrix(translate(written, BVH_ZXY, "blender")),
                                   rotmath.quaternion_to_matrix(q), atol=TOLERANCE)
