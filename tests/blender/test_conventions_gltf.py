"""The 'gltf' preset is what Blender's own glTF exporter writes.

Objects with random rotations (quaternion and Euler modes) are exported by io_scene_gltf2 to a .gltf
file; each node's "rotation" (x, y, z, w) must be translate(..., 'blender', 'gltf') of the object's own
rotation, up to sign, within 1e-5 (Blender's maths is float32).
"""

import json

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor.rotmath import Convention, translate

TOLERANCE = 1e-5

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
