# SPDX-License-Identifier: GPL-3.0-or-later
"""How the command line opens a file: a .blend with its scripts off, or an import into an empty scene;
why a file could not be read, in words; and Blender's own output held while it works.
"""

import contextlib
import io
import os
import sys
import tempfile

from . import file_damage, outputs
from .errors import FileError
from .safe_points import checkpoint, pause_for_test

READABLE = (".blend", ".bvh", ".fbx", ".gltf", ".glb")
_IMPORTERS = {".bvh": "BVH", ".fbx": "FBX", ".gltf": "glTF", ".glb": "glTF"}


@contextlib.contextmanager
def blender_output(verbose=False, renamed=()):
    """Hold what Blender and the importers print (file reads, saves, tracebacks) while inside.

    Blender writes from C, past sys.stdout and sys.stderr, so both file descriptors are redirected to
    a temporary file. With `verbose` its content goes to stderr afterwards, with every ``(old, new)``
    of `renamed` replaced (the temporary names of outputs never show); otherwise nowhere. stdout holds
    only the report tables, which scripts can read.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    # Python's own streams too: some Blender versions (4.5) give them descriptors of their own.
    python_output = io.StringIO()
    with tempfile.TemporaryFile() as held:
        try:
            os.dup2(held.fileno(), 1)
            os.dup2(held.fileno(), 2)
            with contextlib.redirect_stdout(python_output), contextlib.redirect_stderr(python_output):
                yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            _flush_c_streams()  # what Blender printed from C may still sit in the C library's buffers
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            if verbose:
                held.seek(0)
                _show_held(held.read().decode("utf-8", "replace") + python_output.getvalue(), renamed)


def _show_held(text, renamed):
    for old, new in renamed:
        text = text.replace(str(old), str(new))
    if text and not text.endswith("\n"):
        text += "\n"  # our own lines after it start lines of their own
    sys.stderr.write(text)
    sys.stderr.flush()


def _flush_c_streams():
    """fflush(NULL): write out every C stdio buffer now (bpy 4.5 leaves an importer's traceback there)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask (not on this system): nothing held there
        pass


def _check_readable(path):
    problem = outputs.input_problem(path)
    if problem is not None:
        raise FileError(path, problem)
    if path.suffix.lower() not in READABLE:
        raise FileError(path, f"unsupported file type {path.suffix or '(none)'}; expected one of {', '.join(READABLE)}")
    if not os.access(path, os.R_OK):
        raise FileError(path, "cannot be read (permission denied)")


def load(path, bvh_rotate_mode="NATIVE", quiet=False, verbose=False):
    """Open a .blend with its scripts off, or import a .bvh / .fbx / .gltf / .glb into an empty scene.

    Raises FileError with the reason in words (the importer's own) when the file cannot be read.
    """
    _check_readable(path)
    try:
        with blender_output(verbose):
            _load(path, bvh_rotate_mode)
    except RuntimeError as error:
        raise FileError(path, f"cannot be read: {reason_of(error, path)}") from None
    checkpoint()
    pause_for_test("loaded")


_opened_blends = []  # .blend files opened by this run (see close_opened_blend)


def close_opened_blend():
    """Leave an empty file open at the end of a run that opened a .blend.

    bpy 4.2 crashes when the interpreter exits with a file that has Python drivers still open (exit
    status 139 instead of ours); an empty file is harmless.
    """
    if _opened_blends:
        import bpy

        _opened_blends.clear()
        with contextlib.suppress(RuntimeError), blender_output():
            bpy.ops.wm.read_homefile(use_empty=True)


def _load(path, bvh_rotate_mode):
    import bpy
    import addon_utils  # importable once bpy is

    suffix = path.suffix.lower()
    if suffix == ".blend":
        # Never the file's own Python: not its registered text blocks, not its Python drivers, whatever
        # the preference (Auto Run Python Scripts) or -y says.
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
        _opened_blends.append(path)
        return
    bpy.ops.wm.read_homefile(use_empty=True)
    if suffix == ".bvh":
        addon_utils.enable("io_anim_bvh", default_set=False)
        bpy.ops.import_anim.bvh(filepath=str(path), rotate_mode=bvh_rotate_mode)
    elif suffix == ".fbx":
        addon_utils.enable("io_scene_fbx", default_set=False)
        bpy.ops.import_scene.fbx(filepath=str(path))
    else:
        addon_utils.enable("io_scene_gltf2", default_set=False)
        bpy.ops.import_scene.gltf(filepath=str(path))


def reason_of(error, path):
    """The cause of a failed read in words: the importer's own message, not Blender's traceback.

    An importer's exception is said as Blender's (with its version): only a check of the file's own
    structure (``file_damage``) calls a file cut short or malformed, since importers fail on intact
    files too.
    """
    lines = [line.strip() for line in str(error).strip().splitlines()
             if line.strip() and not line.strip().startswith("Location:")]
    if not lines:
        return "unknown error"
    last = lines[-1].removeprefix("Error: ")
    importer = _IMPORTERS.get(path.suffix.lower())
    damage = file_damage.damage_of(path) if importer else None
    if damage is not None:
        return f"the file is cut short or malformed ({importer}: {damage}); the {importer} importer says {last}"
    if importer is None or not any("Traceback" in line for line in lines):
        return last  # Blender's or the importer's own report
    import bpy

    # The importer raised (its last line is "SomeError: what went wrong") on a file that looks intact.
    return f"Blender {bpy.app.version_string}'s {importer} importer failed on it: {last}"
