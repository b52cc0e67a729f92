"""The 'gltf' preset is what Blender's own glTF exporter writes.

Objects with random rotations (quaternion and Euler modes) are exported by io_scene_gltf2 to a .gltf
file; each node's "rotation" (x, y, z, w) must be translate(..., 'blender', 'gltf') of the object's own
rotation, up to sign, within 1e-5 (Blender's maths is float32). A bone's Copy As glTF (and three.js)
is its joint node as the exporter writes the current pose, within 1e-3 degrees for every joint.
"""

import json
import os
from pathlib import Path

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
import rotation_doctor
from rotation_doctor import animio, rotmath
from rotation_doctor.operators import clipboard
from rotation_doctor.rotmath import Convention, parse_literal, translate

TOLERANCE = 1e-5
# ../shared beside the repository (CI lays it there); SHARED overrides.
SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")) / "data"

BLENDER_EULER = {order: Convention(f"Blender {order} Euler", "euler", euler_sequence=order)
                 for order in ("XYZ", "ZXY", "YZX")}


@pytest.fixture
def gltf_exporter(empty_scene):
    addon_utils.enable("io_scene_gltf2", default_set=False)
    yield empty_scene
    # bpy 4.2 as a module crashes at process exit (SIGSEGV) when the add-on is still enabled then
    addon_utils.disable("io_scene_gltf2", default_set=False)


def _export(path):
    bpy.ops.export_scene.gltf(filepath=str(path), export_format="GLTF_SEPARATE", export_animations=False,
                              export_yup=True)
    return {node["name"]: node for node in json.loads(path.read_text())["nodes"]}


def _same_up_to_sign(actual, expected):
    actual, expected = np.asarray(actual), np.asarray(expected)
    return np.abs(actual - np.sign(actual @ expected) * expected).max()


def test_gltf_node_rotations_are_the_gltf_preset(gltf_exporter, tmp_path):
    rng = np.random.default_rng(17)
    expected = {}
    for index in range(8):
        obj = rigs.new_empty(f"Quaternion {index}")
        obj.rotation_mode = "QUATERNION"
        q = rng.normal(size=4)
        obj.rotation_quaternion = tuple(q / np.linalg.norm(q))
        expected[obj.name] = translate(tuple(obj.rotation_quaternion), "blender", "gltf")
    for order, stated in BLENDER_EULER.items():
        obj = rigs.new_empty(f"Euler {order}")
        obj.rotation_mode = order
        obj.rotation_euler = tuple(rng.uniform(-np.pi, np.pi, size=3))
        expected[obj.name] = translate(tuple(obj.rotation_euler), stated, "gltf")

    nodes = _export(tmp_path / "rotations.gltf")

    assert set(expected) <= set(nodes)
    for name, rotation in expected.items():
        assert _same_up_to_sign(nodes[name]["rotation"], rotation) < TOLERANCE, name


def test_a_quarter_turn_about_blenders_up_axis_is_one_about_gltfs(gltf_exporter, tmp_path):
    obj = rigs.new_empty("Turned")
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = (0.0, 0.0, np.pi / 2)
    nodes = _export(tmp_path / "turned.gltf")
    half = np.sqrt(0.5)
    assert _same_up_to_sign(nodes["Turned"]["rotation"], [0.0, half, 0.0, half]) < TOLERANCE
    assert _same_up_to_sign(translate([half, 0.0, 0.0, half], "blender", "gltf"), [0.0, half, 0.0, half]) < 1e-15


# --- bones: what Copy As glTF copies is the joint node the exporter writes (issue 21, case 9) ----------

JOINT_TOLERANCE_DEG = 1e-3


def _export_pose(path):
    """The current pose as joint nodes (not the rest pose, the exporter's default), no animation."""
    bpy.ops.export_scene.gltf(filepath=str(path), export_format="GLTF_SEPARATE", export_animations=False,
                              export_yup=True, export_rest_position_armature=False)
    return json.loads(path.read_text())["nodes"]


def _joint_nodes(nodes, rig):
    """The node of each bone of `rig`, by name (bone nodes are named after their bones)."""
    by_name = {}
    for node in nodes:
        by_name.setdefault(node["name"], []).append(node)
    found = {}
    for bone in rig.pose.bones:
        candidates = [node for node in by_name.get(bone.name, ()) if "mesh" not in node and "camera" not in node]
        assert len(candidates) == 1, bone.name
        found[bone.name] = candidates[0].get("rotation", [0.0, 0.0, 0.0, 1.0])
    return found


def _angle_deg(a, b):
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return np.degrees(2.0 * np.arccos(min(1.0, abs(float(a @ b)))))


def _copied_joints(rig, convention="gltf"):
    return {bone.name: parse_literal(clipboard.literal_of(animio.RotationTarget(rig, bone.name), convention),
                                     convention)
            for bone in rig.pose.bones}


def _chain_rig(rng):
    """Bones with rest rotations (tilted, rolled) and parents three deep, in a rotated, moved object."""
    rig = rigs.new_armature(["Root", "Spine", "Neck", "Head", "Arm", "Hand", "Other"])
    bpy.ops.object.mode_set(mode="EDIT")
    bones = rig.data.edit_bones
    for bone in bones:
        bone.head = tuple(rng.normal(size=3))
        bone.tail = tuple(np.array(bone.head) + rng.normal(size=3))
        bone.roll = rng.uniform(-np.pi, np.pi)
    for child, parent in (("Spine", "Root"), ("Neck", "Spine"), ("Head", "Neck"), ("Arm", "Spine"), ("Hand", "Arm")):
        bones[child].parent = bones[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    rig.rotation_euler, rig.location, rig.scale = (0.4, -0.7, 1.9), (1.0, -2.0, 0.5), (1.5, 1.5, 1.5)
    return rig


def _pose_randomly(rig, rng, modes=("QUATERNION", "XYZ", "ZXY", "AXIS_ANGLE")):
    for index, bone in enumerate(rig.pose.bones):
        mode = modes[index % len(modes)]
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        bone.rotation_mode = "QUATERNION"
        bone.rotation_quaternion = tuple(q)
        bone.rotation_mode = mode  # Blender converts the value
    bpy.context.view_layer.update()


def test_copy_as_gltf_on_a_bone_is_its_joint_node_as_blenders_exporter_writes_it(gltf_exporter, tmp_path):
    rng = np.random.default_rng(21)
    rig = _chain_rig(rng)
    _pose_randomly(rig, rng)
    basis = {bone.name: np.array(bone.matrix_basis.to_quaternion()) for bone in rig.pose.bones}

    copied = _copied_joints(rig)
    exported = _joint_nodes(_export_pose(tmp_path / "pose.gltf"), rig)

    errors = {name: _angle_deg(copied[name], exported[name]) for name in exported}
    assert max(errors.values()) < JOINT_TOLERANCE_DEG, errors
    # the basis alone (what was copied before) is far from it: the rest and the parents count
    assert max(_angle_deg(translate(basis[name], "blender", "gltf"), exported[name]) for name in exported) > 20.0


def test_copy_as_threejs_on_a_bone_is_the_same_joint_node_in_threejs_terms(gltf_exporter, tmp_path):
    rng = np.random.default_rng(22)
    rig = _chain_rig(rng)
    _pose_randomly(rig, rng)

    copied = _copied_joints(rig, "threejs")
    exported = _joint_nodes(_export_pose(tmp_path / "pose.gltf"), rig)

    for name, rotation in exported.items():  # three.js's GLTFLoader keeps a node's rotation as it is
        assert _angle_deg(translate(copied[name], "threejs", "gltf"), rotation) < JOINT_TOLERANCE_DEG, name


def test_paste_from_gltf_on_a_bone_sets_the_joint_node_it_reads(gltf_exporter, tmp_path):
    rng = np.random.default_rng(23)
    rig = _chain_rig(rng)
    _pose_randomly(rig, rng)
    wanted = _copied_joints(rig)
    for bone in rig.pose.bones:  # another pose, and each bone's joint pasted back, parents first
        bone.rotation_mode = "QUATERNION"
        bone.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
    rotation_doctor.register()
    try:
        bpy.context.view_layer.objects.active = rig
        bpy.ops.object.mode_set(mode="POSE")
        for bone in rig.pose.bones:
            rig.data.bones.active = rig.data.bones[bone.name]
            literal = '"rotation": [' + ", ".join(f"{v:.9f}" for v in wanted[bone.name]) + "]"
            assert bpy.ops.rotation_doctor.paste_rotation_from(convention="gltf", text=literal) == {"FINISHED"}
        bpy.ops.object.mode_set(mode="OBJECT")
    finally:
        rotation_doctor.unregister()

    exported = _joint_nodes(_export_pose(tmp_path / "pasted.gltf"), rig)
    assert max(_angle_deg(wanted[name], exported[name]) for name in exported) < JOINT_TOLERANCE_DEG


@pytest.mark.parametrize("name", ["greenman.glb", "Fox.glb"])
def test_copy_as_gltf_agrees_with_the_exporter_on_every_joint_of_an_imported_rig(gltf_exporter, tmp_path, name):
    if not (SHARED_DATA / name).exists():
        pytest.skip(f"needs ../shared/data/{name}")
    bpy.ops.import_scene.gltf(filepath=str(SHARED_DATA / name))
    rig = next(obj for obj in bpy.data.objects if obj.type == "ARMATURE")
    bpy.context.scene.frame_set(12)  # mid-animation, and a random turn on top of it for every bone
    rig.animation_data.action = None  # (else the exporter plays the action again over the turns)
    rng = np.random.default_rng(24)
    for bone in rig.pose.bones:
        bone.rotation_mode = "QUATERNION"
        turn = rng.normal(size=4) * [8.0, 1.0, 1.0, 1.0]
        bone.rotation_quaternion = tuple(rotmath.quaternion_multiply(np.array(bone.rotation_quaternion),
                                                                     turn / np.linalg.norm(turn)))
    bpy.context.view_layer.update()

    copied = _copied_joints(rig)
    exported = _joint_nodes(_export_pose(tmp_path / "posed.gltf"), rig)

    assert len(exported) == len(rig.pose.bones) > 10
    errors = {name: _angle_deg(copied[name], exported[name]) for name in exported}
    assert max(errors.values()) < JOINT_TOLERANCE_DEG, sorted(errors.items(), key=lambda item: -item[1])[:3]
