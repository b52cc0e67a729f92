"""The package and its maths import without Blender: bpy is imported only inside register()."""

import subprocess
import sys
import textwrap


def test_package_and_rotmath_import_with_bpy_blocked(tmp_path):
    script = textwrap.dedent(
        """
        import sys
        sys.modules["bpy"] = None  # any `import bpy` now raises ImportError
        import rotation_doctor
        import rotation_doctor.rotmath
        assert callable(rotation_doctor.register) and callable(rotation_doctor.unregister)
        print("ok", rotation_doctor.rotmath.__name__)
        """
    )
    # From an unrelated folder: the package comes from the venv (tools/setup_venv.sh links it there).
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["ok", "rotation_doctor.rotmath"]
