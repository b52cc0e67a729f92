"""Shared test set-up.

- Before anything imports bpy, BLENDER_USER_RESOURCES points at a temporary folder: importing bpy
  writes Blender's user configuration there instead of into ~/.config/blender (subprocesses inherit it).
- Tests under tests/blender/ need the bpy module. Where it cannot be imported they are skipped with the
  reason, except in CI (CI=true), where a missing bpy is an error.
- ``empty_scene``: every test module under tests/blender/ starts from Blender's empty factory scene.
- ``registered``: the extension registered for one test.
"""

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from ci_policy import skip_or_fail_in_ci  # tests/core (pytest.ini's pythonpath)

_USER_RESOURCES = tempfile.mkdtemp(prefix="rotation-doctor-blender-user-")
atexit.register(shutil.rmtree, _USER_RESOURCES, ignore_errors=True)
os.environ["BLENDER_USER_RESOURCES"] = _USER_RESOURCES

BLENDER_TESTS = Path(__file__).parent / "blender"
_bpy_import_error = []  # [] not tried yet; [None] bpy imports; [message] it does not


def _bpy_problem():
    """None when bpy imports, else why not (tried once, and only when a bpy test is collected)."""
    if not _bpy_import_error:
        try:
            import bpy  # noqa: F401
        except ImportError as ex:
            _bpy_import_error.append(f"bpy is not importable ({ex}); run them in a venv made by `make test`")
        else:
            _bpy_import_error.append(None)
    return _bpy_import_error[0]


class _BlenderModuleWithoutBpy(pytest.Module):
    """Stands in for a tests/blender/ module when bpy cannot be imported."""

    def collect(self):
        skip_or_fail_in_ci(f"tests under tests/blender/ need Blender: {_bpy_problem()}")


def pytest_pycollect_makemodule(module_path, parent):
    if BLENDER_TESTS in Path(module_path).parents and _bpy_problem() is not None:
        return _BlenderModuleWithoutBpy.from_parent(parent, path=Path(module_path))
    return None


@pytest.fixture
def empty_scene():
    """Blender's factory settings with an empty scene (no objects, no actions); yields the scene."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene


@pytest.fixture
def registered():
    """The extension registered (its operators, panels and scene settings) for the test, unregistered after;
    a module that needs more (a scene of its own, reports cleared) defines its own."""
    import rotation_doctor

    rotation_doctor.register()
    yield
    rotation_doctor.unregister()


# Add-ons that leave bpy 4.2.23 (as a module) crashing with SIGSEGV when the interpreter exits after
# they ran (a static destructor frees a class Python registered, once Python is gone): the glTF
# exporter, Rigify. The tests have passed by then; the crash would turn pytest's exit status into 139.
_CRASH_AT_EXIT_MODULES = ("io_scene_gltf2", "rigify")
_exit_status = []


def pytest_sessionfinish(session, exitstatus):
    _exit_status.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    import sys

    if not _exit_status or "bpy" not in sys.modules:
        return
    if not any(name == module or name.startswith(module + ".") for name in sys.modules
               for module in _CRASH_AT_EXIT_MODULES):
        return
    # Everything is reported: leave without the interpreter's teardown, keeping pytest's exit status.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_exit_status[-1])
