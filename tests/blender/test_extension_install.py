"""The extension installs, enables, disables and re-enables the way a user's Blender does it.

Blender's own validator and builder (``bl_pkg/cli/blender_ext.py``, shipped in the bpy wheel) check and
zip the repository; a fresh Python of this venv then installs the zip into a temporary user extension
repository with ``extensions.package_install_files``, as "Install from Disk" does.
"""

import importlib.util
import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PANEL = "VIEW3D_PT_rotation_doctor_inspect"
# Kept out of the zip by blender_manifest.toml's [build] paths_exclude_pattern.
DEVELOPMENT_ONLY = ("tests/", "tools/", "benchmarks/", ".ci/", ".git", ".venv", "Makefile", "pytest.ini",
                    "DEVELOPERS.md", "dist/", "__pycache__/")


def blender_ext_cli():
    """Path of Blender's extension command line tool inside the installed bpy wheel."""
    spec = importlib.util.find_spec("bpy")
    assert spec is not None and spec.origin, "bpy is not installed"
    found = sorted(Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    assert len(found) == 1, f"expected one bl_pkg/cli/blender_ext.py in the bpy wheel, found {found}"
    return found[0]


def run(args, **kwargs):
    """Run a command; on failure show its output in the assertion."""
    done = subprocess.run(args, capture_output=True, text=True, timeout=600, **kwargs)
    shown = " ".join(arg if len(arg) < 200 else "<script>" for arg in map(str, args))
    assert done.returncode == 0, f"{shown} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory):
    """The zip that `make build` makes, built by Blender's builder after its validator passed."""
    cli = blender_ext_cli()
    run([sys.executable, str(cli), "validate", str(REPO)])
    dist = tmp_path_factory.mktemp("dist")
    run([sys.executable, str(cli), "build", "--source-dir", str(REPO), "--output-dir", str(dist)])
    zips = list(dist.glob("*.zip"))
    assert len(zips) == 1, zips
    return zips[0]


def test_zip_holds_the_add_on_and_no_development_files(built_zip):
    names = zipfile.ZipFile(built_zip).namelist()
    assert built_zip.name == "rotation_doctor-0.1.0.zip"
    for required in ("blender_manifest.toml", "__init__.py", "panels/inspect.py", "operators/__init__.py",
                     "rotmath/__init__.py"):
        assert required in names
    leaked = [name for name in names if name.startswith(DEVELOPMENT_ONLY) or "/__pycache__/" in name
              or name.endswith((".pyc", ".blend1"))]
    assert leaked == []


INSTALL_SCRIPT = textwrap.dedent(
    r'''
    import json, sys
    import bpy  # first: addon_utils lives in Blender's scripts, which bpy puts on sys.path
    import addon_utils

    zip_path, repo_dir, module = sys.argv[1:4]
    addon = f"bl_ext.{module}.rotation_doctor"
    result = {}

    def ours_registered():
        """Names of registered Blender classes defined in the installed add-on."""
        found, todo = set(), [bpy.types.bpy_struct]
        while todo:
            cls = todo.pop()
            todo.extend(cls.__subclasses__())
            if cls.__module__.startswith(addon) and getattr(cls, "is_registered", False):
                found.add(getattr(cls, "bl_idname", cls.__name__))
        return sorted(found)

    def state(label):
        result[label] = {
            "enabled": addon in bpy.context.preferences.addons,
            "panel": hasattr(bpy.types, "VIEW3D_PT_rotation_doctor_inspect"),
            "classes": ours_registered(),
        }

    errors = []
    prefs = bpy.context.preferences
    prefs.extensions.repos.new(name="Rotation Doctor test", module=module, custom_directory=repo_dir,
                               source="USER")
    result["install"] = sorted(bpy.ops.extensions.package_install_files(
        filepath=zip_path, repo=module, enable_on_install=True))
    state("installed")
    addon_utils.disable(addon, default_set=True, handle_error=lambda ex: errors.append(repr(ex)))
    state("disabled")
    addon_utils.enable(addon, default_set=True, handle_error=lambda ex: errors.append(repr(ex)))
    state("enabled_again")
    addon_utils.disable(addon, default_set=True, handle_error=lambda ex: errors.append(repr(ex)))
    state("disabled_again")
    result["errors"] = errors
    print("RESULT " + json.dumps(result))
    '''
)


def test_install_enable_disable_enable(built_zip, tmp_path):
    module = "rotation_doctor_test_repo"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    done = run([sys.executable, "-c", INSTALL_SCRIPT, str(built_zip), str(tmp_path / "repo"), module],
               env=env, cwd=tmp_path)
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    assert lines, f"no result from the install script\n{done.stdout}\n{done.stderr}"
    result = json.loads(lines[-1][len("RESULT "):])

    assert result["errors"] == []
    assert result["install"] == ["FINISHED"]
    # The operator says FINISHED even when it rejects a package: the add-on list tells the truth.
    installed = result["installed"]
    assert installed["enabled"], f"bl_ext.{module}.rotation_doctor is not enabled\n{done.stderr}"
    assert installed["panel"]
    assert PANEL in installed["classes"]
    assert result["disabled"] == {"enabled": False, "panel": False, "classes": []}
    assert result["enabled_again"] == installed
    assert result["disabled_again"] == {"enabled": False, "panel": False, "classes": []}
    assert (tmp_path / "repo" / "rotation_doctor" / "blender_manifest.toml").is_file()
