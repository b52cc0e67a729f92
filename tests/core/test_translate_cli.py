"""`python -m rotation_doctor translate`: a rotation in another tool's terms, from the command line, without a file.

Run in a fresh interpreter, as a user would; it needs no Blender (bpy is blocked in the child).
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from rotation_doctor.rotmath import PRESETS, translate

# Block bpy in the child, then run the front end exactly as `python -m rotation_doctor` does.
_LAUNCH = ("import runpy, sys; sys.modules['bpy'] = None; sys.argv[0] = 'rotation_doctor'; "
           "runpy.run_module('rotation_doctor', run_name='__main__')")


def run(*args):
    return subprocess.run([sys.executable, "-c", _LAUNCH, "translate", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def numbers(stdout):
    return np.array([[float(value) for value in line.split()] for line in stdout.splitlines()])


def test_unity_euler_to_blender_quaternion():
    done = run("--from", "unity", "--to", "blender", 10, 20, 30)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    np.testing.assert_allclose(numbers(done.stdout), [translate([10, 20, 30], "unity", "blender")], atol=1e-9)


@pytest.mark.parametrize("target", list(PRESETS))
def test_any_target_and_several_rotations_one_line_each(target):
    done = run("--from", "unreal", "--to", target, -10, 20.5, 30, 0, 90, 0)
    assert done.returncode == 0, done.stderr
    expected = translate([[-10, 20.5, 30], [0, 90, 0]], "unreal", target)
    np.testing.assert_allclose(numbers(done.stdout), expected, atol=1e-7)


def test_json_and_literal_output():
    done = run("--from", "blender", "--to", "gltf", "--json", 1, 0, 0, 0)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == {"from": "blender", "to": "gltf", "names": ["x", "y", "z", "w"],
                                       "values": [[0.0, 0.0, 0.0, 1.0]]}
    done = run("--from", "gltf", "--to", "unity", "--literal", 0, 0.7071067811865476, 0, 0.7071067811865476)
    assert (done.returncode, done.stdout) == (0, "Quaternion.Euler(0f, -90f, 0f)\n")  # a left turn


@pytest.mark.parametrize("args, message", [
    (("--from", "unity", "--to", "blender", 10, 20),
     "error: --from unity takes 3 numbers per rotation (x, y, z), got 2"),
    (("--from", "unreal", "--to", "blender", 10, "abc", 30),
     "error: --from unreal: value 2 (yaw) 'abc' is not a number"),
    (("--from", "gltf", "--to", "blender", 0, 0, 0, 0),
     "error: gltf: zero quaternion at index 0 is no rotation"),
    (("--from", "unity", "--to", "blender", "nan", 0, 0),
     "error: unity: value x at index 0 is NaN or infinite"),
    (("--from", "godot", "--to", "blender", 1, 2, 3),
     "error: rotation_doctor translate: argument --from: invalid choice: 'godot' (choose from 'blender', "
     "'gltf', 'threejs', 'unity', 'unreal', 'maya', 'scipy')"),
])
def test_bad_input_exits_2_with_one_line_on_stderr(args, message):
    done = run(*args)
    assert (done.returncode, done.stdout) == (2, "")
    # (argparse quotes the choices it lists up to Python 3.12, not from 3.13 on)
    choices = message.split("(choose from ")
    lines = done.stderr.splitlines()
    if len(choices) == 2 and len(lines) == 1:
        lines = [lines[0].replace(choices[1].replace("'", ""), choices[1])]
    assert lines == [message]
