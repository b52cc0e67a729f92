# SPDX-License-Identifier: GPL-3.0-or-later
"""The files a run writes: every output checked before the first file is loaded, written under a
hidden temporary name, and renamed into place only when the whole run has succeeded, so a failed or
stopped run leaves inputs and outputs as they were. (``outputs.py`` says what may be written, in words.)
"""

import contextlib
import os
import sys
import tempfile
import uuid
from pathlib import Path

from . import outputs
from .errors import UsageError
from .loading import blender_output, reason_of
from .reports import report_text
from .safe_points import checkpoint


def _temporary_beside(path):
    """A hidden name in the same folder (so the final rename is atomic) that nothing uses yet."""
    return path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp{path.suffix}")


class Outputs:
    """The files a run writes: staged under hidden temporary names, renamed into place at the end.

    Nothing reaches its final name until :meth:`commit`, after the whole run succeeded; :meth:`discard`
    (on every way out) removes what is left of the temporaries, so a failed or stopped run leaves
    every input and output as it was.
    """

    def __init__(self):
        self.staged = []  # (temporary, final, message, stream)

    def stage_blend(self, path, note="", verbose=False):
        import bpy

        checkpoint()
        final = Path(os.path.abspath(path))  # never resolved: a link at the name is refused, not followed
        temporary = _temporary_beside(final)
        self.staged.append((temporary, final, f"wrote {path}{note}", sys.stdout))
        try:
            with blender_output(verbose, renamed=[(temporary, final), (temporary.name, final.name)]):
                bpy.ops.wm.save_as_mainfile(filepath=str(temporary), copy=True, check_existing=False)
        except RuntimeError as error:
            cause = outputs.full_disk_reason(final.parent, _size_of(bpy.data.filepath)) or reason_of(error, final)
            raise UsageError(f"{path}: cannot be written ({cause})") from None
        if not _blend_is_complete(temporary):
            cause = (outputs.full_disk_reason(final.parent, _size_of(bpy.data.filepath))
                     or "the saved file is incomplete: is the disk full?")
            raise UsageError(f"{path}: cannot be written ({cause})")
        checkpoint()

    def stage_json(self, report, path, quiet=False):
        checkpoint()
        final = Path(os.path.abspath(path))
        temporary = _temporary_beside(final)
        self.staged.append((temporary, final, None if quiet else f"report: {path}", sys.stderr))
        try:
            with open(temporary, "x", encoding="utf-8") as stream:  # "x": never through a link put there since
                stream.write(report_text(report))
        except OSError as error:
            raise UsageError(f"{path}: cannot be written ({outputs.write_problem(error, final)})") from None
        checkpoint()

    def commit(self):
        """Rename every staged file into place (the last safe point is just before)."""
        checkpoint()
        for temporary, final, message, stream in self.staged:  # a link put at a name during the run
            outputs.refuse_unsafe_output(final, "the output")
        for temporary, final, message, stream in self.staged:
            os.replace(temporary, final)  # replaces the name itself: never what a link there points at
        done, self.staged = self.staged, []
        for _, _, message, stream in done:
            if message:
                print(message, file=stream, flush=True)

    def discard(self):
        for temporary, *_ in self.staged:
            for leftover in (temporary, temporary.with_name(temporary.name + "@")):  # Blender's own temporary
                with contextlib.suppress(OSError):
                    leftover.unlink()
        self.staged = []


def _size_of(path):
    with contextlib.suppress(OSError, TypeError, ValueError):
        return os.path.getsize(path)
    return 0


_ZSTD_MAGIC, _ZSTD_SEEK_TABLE_FOOTER = b"\x28\xb5\x2f\xfd", b"\xb1\xea\x92\x8f"


def _blend_is_complete(path):
    """Whether a saved .blend ends as Blender ends one.

    Blender reports success even when a write came short (a full disk): an uncompressed file must end
    with its ENDB block, a compressed one with the footer of zstd's seek table.
    """
    try:
        with open(path, "rb") as stream:
            head = stream.read(7)
            stream.seek(max(0, os.path.getsize(path) - 64))
            tail = stream.read()
    except OSError:
        return False
    if head.startswith(b"BLENDER"):
        return b"ENDB" in tail
    if head.startswith(_ZSTD_MAGIC):
        return tail.endswith(_ZSTD_SEEK_TABLE_FOOTER)
    return bool(head)


def files_given(args):
    """The input files of a command that reads FILE or FILE...: what its outputs must never overwrite."""
    return list(getattr(args, "files", None) or [args.file])


def _outputs_of(args):
    """(option, path) of every file the run would write."""
    named = []
    if getattr(args, "in_place", False):
        named.append(("--in-place", args.file))
    elif getattr(args, "output", None) is not None:
        named.append(("-o", args.output))
    if getattr(args, "json", None) is not None:
        named.append(("--json", args.json))
    return named


def _same_file(first, second):
    if os.path.realpath(first) == os.path.realpath(second):
        return True
    with contextlib.suppress(OSError):
        return os.path.samefile(first, second)  # hard links
    return False


def check_outputs(args, inputs):
    """Refuse, before anything is loaded, every output that would overwrite one of `inputs` or another
    output, or that cannot be written."""
    inputs = [path for path in inputs if path.exists()]
    seen = []
    for option, path in _outputs_of(args):
        for source in inputs:
            if option != "--in-place" and _same_file(path, source):
                hint = "; use --in-place to overwrite it" if option == "-o" else ""
                raise UsageError(f"{path}: {option} points at the input {source}{hint}")
        for other_option, other in seen:
            if _same_file(path, other):
                raise UsageError(f"{path}: {option} and {other_option} point at the same file")
        seen.append((option, path))
        if option == "-o" and path.suffix.lower() != ".blend":
            raise UsageError(f"{path}: the output must be a .blend file")
        outputs.refuse_unsafe_output(path, option)
        _check_writable(path)


def _check_writable(path):
    real = Path(os.path.realpath(path))
    if real.exists() and not real.is_file():
        raise UsageError(f"{path}: cannot be written ({'is a directory' if real.is_dir() else 'not a regular file'})")
    folder = real.parent
    for above in (folder, *folder.parents):  # the nearest existing folder says why the folder is missing
        if above.exists():
            if not above.is_dir():
                raise UsageError(f"{path}: cannot be written ({above} is a file, not a folder)")
            break
    if not folder.is_dir():
        raise UsageError(f"{path}: cannot be written (its folder {folder} does not exist)")
    try:  # a real write tells more than permission bits (root, read-only mounts, ACLs)
        descriptor, probe = tempfile.mkstemp(dir=folder, prefix=f".{real.name}.", suffix=".probe")
    except OSError as error:
        raise UsageError(f"{path}: cannot be written ({outputs.write_problem(error, real)} in {folder})") from None
    os.close(descriptor)
    os.unlink(probe)


def output_path(args):
    """The .blend the edited file goes to (the checks are :func:`check_outputs`'s, before loading)."""
    if args.in_place:
        if args.file.suffix.lower() != ".blend":
            raise UsageError(f"{args.file}: --in-place needs a .blend input; use -o OUT.blend")
        return args.file
    return args.output
