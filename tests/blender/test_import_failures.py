"""A file an importer fails on: Blender's importer is named as failing, with its own message and
Blender's version, unless the file itself is damaged (issue 21, case 11).

Importers fail on intact files too (Blender 5.0.1's FBX importer fails on a file with a light in it),
so "cut short or malformed" is said only where a check of the file's own structure finds it so.
"""

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from rotation_doctor.cli import batch, file_damage


@pytest.fixture
def fbx_with_a_light(empty_scene, tmp_path):
    """An intact FBX file written by Blender's own exporter: a light and a cube that turns."""
    bpy.ops.object.light_add(type="POINT")
    bpy.ops.mesh.primitive_cube_add()
    rigs.key_rotation(bpy.context.object, "XYZ", [1, 20], np.radians([(0, 0, 0), (0, 0, 90)]))
    addon_utils.enable("io_scene_fbx", default_set=False)
    path = tmp_path / "light.fbx"
    bpy.ops.export_scene.fbx(filepath=str(path))
    return path


def _error_of(capsys, path):
    status = batch.main(["analyze", str(path), "--quiet"])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error: ")]
    return status, lines


def test_an_intact_file_the_importer_fails_on_is_named_as_the_importers_failure(fbx_with_a_light, capsys):
    assert file_damage.damage_of(fbx_with_a_light) is None  # its structure is whole

    status, errors = _error_of(capsys, fbx_with_a_light)

    if status == 0:  # this Blender's importer reads it (5.0.1's does not)
        assert errors == []
        return
    assert status == 2 and len(errors) == 1, errors
    error = errors[0]
    assert error.startswith(f"error: {fbx_with_a_light}: cannot be read: "
                            f"Blender {bpy.app.version_string}'s FBX importer failed on it: ")
    last_line = error.split("failed on it: ")[1]
    assert last_line.split(":")[0].endswith("Error")  # the exception's own last line, kind included
    assert "cut short" not in error and "malformed" not in error and "Traceback" not in error


def test_blender_5_0_1s_fbx_importer_fails_on_a_light_and_is_named_for_it(fbx_with_a_light, capsys):
    if bpy.app.version_string != "5.0.1":
        pytest.skip("the light that trips the FBX importer is a bug of Blender 5.0.1's")

    _, errors = _error_of(capsys, fbx_with_a_light)

    assert errors == [f"error: {fbx_with_a_light}: cannot be read: Blender 5.0.1's FBX importer failed on it: "
                      "AttributeError: 'CyclesLightSettings' object has no attribute 'cast_shadow'"]


def test_the_same_file_cut_short_is_said_to_be_cut_short(fbx_with_a_light, capsys):
    cut = fbx_with_a_light.with_name("cut.fbx")
    whole = fbx_with_a_light.read_bytes()
    cut.write_bytes(whole[:len(whole) * 2 // 3])

    status, errors = _error_of(capsys, cut)

    assert status == 2 and len(errors) == 1, errors
    assert errors[0].startswith(f"error: {cut}: cannot be read: the file is cut short or malformed (FBX: the record "
                                "at byte ")
    assert f"but the file has {len(whole) * 2 // 3:,} bytes); the FBX importer says " in errors[0]


def test_a_binary_file_that_is_not_fbx_at_all_is_malformed(empty_scene, tmp_path, capsys):
    path = tmp_path / "random.fbx"
    path.write_bytes(np.random.default_rng(7).bytes(4096))

    status, errors = _error_of(capsys, path)

    assert status == 2
    assert "the file is cut short or malformed (FBX: it does not start with the binary FBX header" in errors[0]


@pytest.mark.parametrize("cut_to", [0.5, 0.9])
def test_a_glb_file_cut_short_is_said_to_be_cut_short(empty_scene, tmp_path, capsys, cut_to):
    bpy.ops.mesh.primitive_cube_add()
    rigs.key_rotation(bpy.context.object, "QUATERNION", [1, 20], [(1, 0, 0, 0), (0.7, 0, 0.7, 0)])
    addon_utils.enable("io_scene_gltf2", default_set=False)
    whole_path = tmp_path / "whole.glb"
    bpy.ops.export_scene.gltf(filepath=str(whole_path), export_format="GLB")
    assert file_damage.damage_of(whole_path) is None
    whole = whole_path.read_bytes()
    path = tmp_path / "cut.glb"
    path.write_bytes(whole[:int(len(whole) * cut_to)])

    status, errors = _error_of(capsys, path)

    assert status == 2
    said = f"the file is cut short or malformed (glTF: its header says {len(whole):,} bytes, but the file has"
    assert said in errors[0]


def test_a_gltf_file_with_broken_json_is_malformed(empty_scene, tmp_path, capsys):
    path = tmp_path / "broken.gltf"
    path.write_text('{"asset": {"version": "2.0"}, "nodes": [')

    status, errors = _error_of(capsys, path)

    assert status == 2
    assert "the file is cut short or malformed (glTF: it is not valid JSON: " in errors[0]
