"""The headless front end: `python -m rotation_doctor ...` and `blender -b -c rotation_doctor ...`.

Both call :func:`main` with the same arguments, so they print the same and exit the same:
0 done (and clean), 1 findings (or skipped targets) with --strict, 2 bad usage, a file that cannot be
read or an output that cannot be written, with one line per problem on stderr and no traceback
(unless --verbose); 130 / 143 stopped by SIGINT / SIGTERM, with nothing written. The subcommands call
the library functions the operators call (conversion, analysis, fixes, rebake), never our own bpy.ops.

Files from others are opened with their scripts off (registered text blocks and Python drivers never
run, whatever the user's preference or ``-y``). Every output is checked before the first file is
loaded, written under a hidden temporary name, and renamed into place only when the whole run has
succeeded, so a failed or stopped run leaves inputs and outputs as they were.

The JSON report is versioned (``"schema": 1``) and documented in README.md; keys may be added in
later schema versions, the existing ones never change meaning.
"""

import argparse
import contextlib
import fnmatch
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import traceback
import uuid
from pathlib import Path

from ..rotmath import EULER_ORDERS, ROTATION_MODES
from . import export_check_cli, file_damage, translate_cli
from ..operations import identifiers
from ..operations.report import Code, Status, TakeLeftAlone, degrees_up, plural as _plural, takes_left_alone_in_short
from .errors import Stopped, UsageError
from . import farm, merge, outputs
from .reports import (EXIT_FINDINGS, EXIT_OK, EXIT_USAGE, SCHEMA, _analysis_status, _version, new_report,  # noqa: F401
                      report_text, summarize)

EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}  # 128 + the signal number, as shells report it
READABLE = (".blend", ".bvh", ".fbx", ".gltf", ".glb")
_IMPORTERS = {".bvh": "BVH", ".fbx": "FBX", ".gltf": "glTF", ".glb": "glTF"}


class FileError(UsageError):
    """One input file cannot be read or processed: its report entry gets an ``error``, exit status 2."""

    def __init__(self, path, reason):
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def build_parser():
    parser = _Parser(prog="rotation_doctor",
                     description="Analyse, convert, fix and re-bake animated rotations in Blender files.")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True

    def common(sub, json_help="write the report as JSON to this file"):
        sub.add_argument("--json", metavar="OUT", type=Path, help=json_help)
        sub.add_argument("--objects", metavar="GLOB", help="only objects whose name matches (fnmatch)")
        sub.add_argument("--bones", metavar="GLOB", help="only bones whose name matches (fnmatch)")
        sub.add_argument("--quiet", action="store_true", help="no progress on stderr")
        sub.add_argument("--verbose", action="store_true",
                         help="also show Blender's and the importers' own output and tracebacks on stderr")
        sub.add_argument("--strict", action="store_true",
                         help="exit 1 when a target was skipped (analyze: also when anything is found)")
        sub.add_argument("--keep-going", action="store_true",
                         help="a file that cannot be read is an error entry in the report, not exit status 2 "
                              "(on a farm: the task is done, so it is not retried)")
        sub.add_argument("--bvh-rotate-mode", choices=("NATIVE", "QUATERNION"), default="NATIVE",
                         help="rotation mode for imported .bvh files (default NATIVE)")

    def output(sub):
        where = sub.add_mutually_exclusive_group(required=True)
        where.add_argument("-o", "--output", metavar="OUT.blend", type=Path,
                           help="write the result here (an unchanged copy when nothing needs a change)")
        where.add_argument("--in-place", action="store_true", help="overwrite the input .blend")

    analyze = commands.add_parser("analyze", help="find gimbal lock, sign flips and Euler discontinuities")
    analyze.add_argument("files", nargs="+", type=Path, metavar="FILE", help=f"{', '.join(READABLE)} files")
    analyze.add_argument("--threshold", type=float, default=identifiers.DEFAULT_THRESHOLD_DEG, metavar="DEG",
                         help="gimbal margin, in degrees, below which frames count as near lock (default "
                              f"{identifiers.DEFAULT_THRESHOLD_DEG:g})")
    analyze.add_argument("--order", choices=EULER_ORDERS, default=identifiers.DEFAULT_GIMBAL_ORDER,
                         help="Euler order in which quaternion and axis-angle targets are judged (default "
                              f"{identifiers.DEFAULT_GIMBAL_ORDER})")
    analyze.add_argument("--all-actions", action="store_true",
                         help="also analyze actions in NLA tracks and unused takes (an FBX file's other takes)")
    analyze.add_argument("--jobs", type=int, default=1, metavar="N",
                         help="analyse the files in N worker processes (default 1: one by one)")
    analyze.add_argument("--worker-folder", type=Path, help=argparse.SUPPRESS)  # a --jobs worker's
    common(analyze, json_help="write the report as JSON to this file")

    convert = commands.add_parser("convert", help="change the rotation mode keeping the motion")
    convert.add_argument("file", type=Path, metavar="FILE")
    convert.add_argument("--to", required=True, choices=ROTATION_MODES, dest="target_mode")
    convert.add_argument("--method", choices=identifiers.METHODS, default=identifiers.DEFAULT_METHOD)
    convert.add_argument("--tolerance", type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG")
    convert.add_argument("--step", type=int, default=identifiers.DEFAULT_STEP, metavar="N")
    convert.add_argument("--all-actions", action=argparse.BooleanOptionalAction, default=True,
                         help="convert every take of each target (its NLA strips' actions and unused actions "
                              "made for it), so they still play in the new mode (default); "
                              "--no-all-actions: the active action alone")
    output(convert)
    common(convert)

    fix = commands.add_parser("fix", help="fix quaternion sign flips and Euler discontinuities")
    fix.add_argument("file", type=Path, metavar="FILE")
    fix.add_argument("--flips", action="store_true", help="make quaternion keys continuous")
    fix.add_argument("--euler", action="store_true", help="order-aware Euler filter")
    fix.add_argument("--all-actions", action="store_true",
                     help="also fix every other take of each target (its NLA strips' actions, unused actions made "
                          "for it); default: the active actions")
    output(fix)
    common(fix)

    rebake = commands.add_parser("rebake", help="re-bake rotations along SLERP, NLERP or SQUAD")
    rebake.add_argument("file", type=Path, metavar="FILE")
    rebake.add_argument("--interpolation", required=True, choices=identifiers.INTERPOLATIONS)
    rebake.add_argument("--timing", choices=identifiers.TIMINGS, default=identifiers.DEFAULT_TIMING)
    rebake.add_argument("--step", type=int, default=identifiers.DEFAULT_STEP, metavar="N",
                        help=f"frames between keys (default {identifiers.DEFAULT_STEP})")
    rebake.add_argument("--adaptive", action="store_true", help="only as many keys as --tolerance needs")
    rebake.add_argument("--tolerance", type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG")
    rebake.add_argument("--all-actions", action="store_true",
                        help="also re-bake every other take of each target (its NLA strips' actions, unused actions "
                             "made for it); default: the active actions")
    output(rebake)
    common(rebake)

    def file_command(name, help_text, *arguments):
        """A subcommand that edits FILE: its own (flags, options) arguments, then -o/--in-place and the rest."""
        sub = commands.add_parser(name, help=help_text)
        sub.add_argument("file", type=Path, metavar="FILE")
        for flags, options in arguments:
            sub.add_argument(*flags, **options)
        output(sub)
        common(sub)

    tolerance = (("--tolerance",), dict(type=float, default=identifiers.DEFAULT_TOLERANCE_DEG, metavar="DEG",
                                         help="largest angle the rotation may move, at any time (default "
                                              f"{identifiers.DEFAULT_TOLERANCE_DEG:g})"))
    keep_selected = (("--keep-selected",), dict(action="store_true", help="keep the frames of selected keys"))
    all_actions = (("--all-actions",), dict(action="store_true", help="also every other take of each target (its NLA "
                                            "strips' actions, unused actions made for it); default: the active actions"))
    file_command("simplify", "keep as few rotation keys as hold the motion within a tolerance", tolerance, keep_selected,
                 all_actions)
    file_command("bake", "bake what constraints show into each target's own rotation curves", tolerance,
                 (("--step",), dict(type=int, default=None, metavar="N",
                                    help="a key every N frames (default: as few keys as --tolerance allows)")),
                 (("--frames",), dict(type=int, nargs=2, default=None, metavar=("START", "END"),
                                      help="frames to bake (default: every frame the scene plays: its range "
                                           "and, when it is on, its preview range)")),
                 (("--clear-constraints",), dict(action="store_true", help="remove the baked targets' constraints")))
    file_command("cleanup", "fix sign flips, Euler filter, then simplify", tolerance, keep_selected, all_actions)

    translate_cli.add_parser(commands)  # `translate --from unity --to blender 10 20 30`: no file, no bpy
    export_check_cli.add_parser(commands)  # `export-check FILE.blend`: what a glTF runtime plays, per take

    merge.add_parser(commands)  # `merge REPORT-or-FOLDER... [--expect N]`
    farm.add_parser(commands)  # `task SUBCOMMAND SHOTS_DIR PARTS_DIR --first F --per-task C`: one farm task
    return parser


# --- signals -----------------------------------------------------------------------------------------

_stop_requests = []  # the signals received, in order; handlers only append, safe points look


def checkpoint():
    """A safe point: raise :class:`Stopped` when SIGINT or SIGTERM arrived since the run started.

    The handlers only record the signal: Blender's callbacks (importers, savers) catch a
    KeyboardInterrupt raised inside them and go on, so the run stops here instead, between files,
    between targets and around every write.
    """
    if _stop_requests:
        raise Stopped(_stop_requests[0])


#: Test-only (DEVELOPERS.md, Testing): with TEST_PAUSE_FILE set, the run creates that file at the safe
#: point TEST_PAUSE_AT names ("loaded": a file was loaded, "progress": an operation is under way;
#: "loaded:2": the second time) and waits there for a signal, so that a test signals it at a known point.
TEST_PAUSE_FILE, TEST_PAUSE_AT = "ROTATION_DOCTOR_TEST_PAUSE_FILE", "ROTATION_DOCTOR_TEST_PAUSE_AT"
_TEST_PAUSE_LIMIT_S = 60.0  # a test that never signals gets a run that goes on, not one that hangs
_pause_points_reached = {}


def _test_pause(point):
    """Test-only: at the safe point `point`, when it is the one asked for, pause until a signal arrives
    (then stop, as at any safe point). One process of a run pauses: the first to create the file."""
    path = os.environ.get(TEST_PAUSE_FILE)
    name, _, nth = os.environ.get(TEST_PAUSE_AT, "loaded").partition(":")
    if not path or name != point:
        return
    _pause_points_reached[point] = _pause_points_reached.get(point, 0) + 1
    if _pause_points_reached[point] != int(nth or 1):
        return
    try:
        open(path, "x").close()
    except FileExistsError:  # another process of the run (a --jobs worker) paused there first
        return
    deadline = time.monotonic() + _TEST_PAUSE_LIMIT_S
    while not _stop_requests and time.monotonic() < deadline:
        time.sleep(0.01)
    checkpoint()


@contextlib.contextmanager
def _signals_recorded():
    """Install the recording handlers for SIGINT and SIGTERM (main thread only) for the run."""
    _stop_requests.clear()
    _pause_points_reached.clear()
    installed = {}
    try:
        for signum in EXIT_SIGNAL:
            installed[signum] = signal.signal(signum, lambda number, frame: _stop_requests.append(number))
    except ValueError:  # not the main thread (a handler called from elsewhere): no safe points then
        pass
    try:
        yield
    finally:
        for signum, previous in installed.items():
            # None: the handler was Blender's own, set from C (the binary's), which Python cannot put
            # back; the default is what a command-line run ends with then.
            signal.signal(signum, previous if previous is not None else signal.SIG_DFL)


# --- Blender's own output ----------------------------------------------------------------------------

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
                text = held.read().decode("utf-8", "replace") + python_output.getvalue()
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


# --- files -------------------------------------------------------------------------------------------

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
        raise FileError(path, f"cannot be read: {_reason_of(error, path)}") from None
    checkpoint()
    _test_pause("loaded")


_opened_blends = []  # .blend files opened by this run (see _close_opened_blend)


def _close_opened_blend():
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


def _reason_of(error, path):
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
            cause = outputs.full_disk_reason(final.parent, _size_of(bpy.data.filepath)) or _reason_of(error, final)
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


def _inputs_of(args):
    if args.command == "task":
        return farm.shots_of(args.shots) if args.shots.is_dir() else []
    return list(getattr(args, "files", None) or [args.file])


def _outputs_of(args):
    """(option, path) of every file the run would write."""
    outputs = []
    if getattr(args, "in_place", False):
        outputs.append(("--in-place", args.file))
    elif getattr(args, "output", None) is not None:
        outputs.append(("-o", args.output))
    if getattr(args, "json", None) is not None:
        outputs.append(("--json", args.json))
    return outputs


def _same_file(first, second):
    if os.path.realpath(first) == os.path.realpath(second):
        return True
    with contextlib.suppress(OSError):
        return os.path.samefile(first, second)  # hard links
    return False


def check_outputs(args):
    """Refuse, before anything is loaded, every output that would overwrite an input or another output,
    or that cannot be written."""
    inputs = [path for path in _inputs_of(args) if path.exists()]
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


def _output_path(args):
    """The .blend the edited file goes to (the checks are :func:`check_outputs`'s, before loading)."""
    if args.in_place:
        if args.file.suffix.lower() != ".blend":
            raise UsageError(f"{args.file}: --in-place needs a .blend input; use -o OUT.blend")
        return args.file
    return args.output


def _validated(options):
    """The options, checked by the same validation the operators use; bad ones are a usage error."""
    try:
        options.validate()
    except ValueError as error:
        raise UsageError(str(error)) from None
    return options


# --- targets and reports -----------------------------------------------------------------------------

def select_targets(objects_glob=None, bones_glob=None):
    """Every target with rotation animation in the open file (in any take: an object animated by NLA
    strips alone is one), narrowed by name patterns."""
    import bpy

    from .. import animio

    return [target for target in animio.targets_with_rotation_animation(bpy.data.objects, every_take=True)
            if _name_matches(target, objects_glob, bones_glob)]


def _name_matches(target, objects_glob, bones_glob):
    if objects_glob and not fnmatch.fnmatchcase(target.owner.name, objects_glob):
        return False
    if bones_glob and not (target.bone_name is not None and fnmatch.fnmatchcase(target.bone_name, bones_glob)):
        return False
    return True


PYTHON_DRIVER_REASON = "its rotation is driven by a Python expression, not run in files from others: not measured"


def python_driven(targets):
    """The names (object, bone) of the targets whose rotation has a driver that needs Python (scripts
    are off)."""
    from .. import animio

    names = set()
    for target in targets:
        animation_data = target.owner.animation_data
        if animation_data is None or not len(animation_data.drivers):
            continue
        paths = {target.data_path(prop) for prop in animio.ROTATION_PROPERTIES}
        for fcurve in animation_data.drivers:
            driver = fcurve.driver
            if (fcurve.data_path in paths and driver.type == "SCRIPTED"
                    and not getattr(driver, "is_simple_expression", False)):
                names.add(target.names)
                break
    return names


def _edited_file_report(args, out, entries, changed, takes_left_alone=(), **counts):
    """The end of a command that edits one file: stage `out` and build the report.

    `-o` always gets its file (an unchanged copy when nothing changed); `--in-place` leaves an
    unchanged input alone. `counts` go into the summary after the target count, in that order.
    `takes_left_alone` (``report.TakeLeftAlone``'s) are listed in the file's entry, each with why.
    """
    written = not (args.in_place and not changed)
    if written:
        note = "" if changed else " (an unchanged copy: nothing needed a change)"
        args.outputs.stage_blend(out, note, getattr(args, "verbose", False))
    file_entry = {"path": str(args.file), "output": str(out) if written else None, "changed": bool(changed),
                  "targets": entries}
    if getattr(args, "file_warnings", None):
        file_entry["warnings"] = args.file_warnings
    if takes_left_alone:
        file_entry["takes_left_alone"] = _takes_as_json(takes_left_alone)
    export_check_cli.warn_of_export(file_entry, changed)  # the file keeps glTF export settings: say to check it
    report = new_report([file_entry], args.command)
    report["summary"] = summarize(args.command, report["files"], counts)
    return report, (EXIT_FINDINGS if args.strict and report["summary"]["skipped"] else EXIT_OK)


def target_identity(target):
    """The report keys that say which rotation an entry is about."""
    from .. import animio

    action = animio.action_compat.action_of(target.owner)
    return {"object": target.owner.name, "bone": target.bone_name,
            "action": action.name if action is not None else None}


def _identities(targets):
    """(object, bone) names -> the report keys of each of `targets` (``target_identity``)."""
    return {target.names: target_identity(target) for target in targets}


def _progress(args, what="targets", label=None):
    """A progress callback: a safe point for signals, and a count on stderr.

    On a terminal the count is rewritten in place; in a log (not a terminal) it is a plain line at
    each tenth of the way, so a log holds no carriage returns. `label` names the pass when a command
    makes several (each take with --all-actions, each fix), so a count that starts again says why.
    """
    on_terminal = sys.stderr.isatty()
    last_tenth = [0]
    what = f"{what} ({label})" if label else what

    def show(done, total):
        checkpoint()
        if done:
            _test_pause("progress")
        if args.quiet or not total:
            return
        if on_terminal:
            print(f"\r  {done}/{total} {what}", end="" if done < total else "\n", file=sys.stderr, flush=True)
            return
        tenth = done * 10 // total
        if tenth > last_tenth[0]:
            last_tenth[0] = tenth
            print(f"  {done}/{total} {what}", file=sys.stderr, flush=True)
        elif done < total:
            last_tenth[0] = min(last_tenth[0], tenth)  # a new pass of the same count starts again
    return show


def _print_table(rows, header, stream=sys.stdout):
    if not rows:
        return
    widths = [max(len(str(cell)) for cell in column) for column in zip(header, *rows)]
    pattern = "  ".join(f"{{:<{width}}}" for width in widths)
    print("  " + pattern.format(*header).rstrip(), file=stream)
    for row in rows:
        print("  " + pattern.format(*(str(cell) for cell in row)).rstrip(), file=stream)


def _name_cells(entries):
    """The header cells and a function giving each entry's cells that say which rotation it is.

    An action column is there when some target appears with more than one action; each name once.
    """
    actions = {}
    for entry in entries:
        actions.setdefault((entry["object"], entry["bone"]), set()).add(entry.get("action"))
    with_action = any(len(names) > 1 for names in actions.values())

    def cells(entry):
        name = entry["object"] + (f" / {entry['bone']}" if entry["bone"] else "")
        return (name, entry.get("action") or "") if with_action else (name,)
    return (("target", "action") if with_action else ("target",)), cells


def _warnings_in_short(warnings, labels):
    """One line per distinct warning (``report.Message``'s): the same text for many of the `labels`
    targets once, with a count."""
    by_text = {}
    for warning in warnings:
        label = warning.label if warning.label in labels else None
        text = warning if label is None else warning[len(label):].lstrip(":").strip()
        by_text.setdefault(text, []).append(label)
    lines = []
    for text, owners in by_text.items():
        named = [name for name in owners if name is not None]
        if len(owners) == 1 or not named:
            lines.append(text if not named else f"{named[0]}: {text}")
        else:
            shown = ", ".join(named[:3]) + (f" and {len(named) - 3} more" if len(named) > 3 else "")
            lines.append(f"{len(owners)} targets ({shown}): {text}")
    return lines


def _warn(args, warnings, targets, python_driven_names=()):
    """Print the `warnings` about `targets` in short, and keep them for the file's report entry."""
    # A target whose Python driver is off has its own reason in the table: no second word on drivers.
    # (A warning is a sentence about a label: it is matched by label, its target's words.)
    driven_labels = {target.label for target in targets if target.names in python_driven_names}
    warnings = [w for w in warnings if not (w.code is Code.DRIVEN and w.label in driven_labels)]
    lines = _warnings_in_short(warnings, {target.label for target in targets})
    for line in lines:
        print(f"warning: {line}", file=sys.stderr)
    args.file_warnings = getattr(args, "file_warnings", []) + lines


def _blank_if_skipped(entry, value):
    return "" if entry["status"] == "skipped" or value is None else value


# --- subcommands -------------------------------------------------------------------------------------
# A subcommand that edits one file: its options dataclass through _validated() (before anything is
# loaded; check_outputs() has run already), load(), select_targets(), the library function with
# progress=_progress(args) (a safe point for signals), entries with status and reason for every
# target (_fidelity_entries), a table through _name_cells(), warnings through _warn(), and
# _edited_file_report(), which stages the output; main() writes the JSON and renames both into place.

def _run_convert(args):
    from ..operations import conversion

    options = _validated(conversion.ConversionOptions(args.target_mode, args.method, args.tolerance, args.step,
                                                      all_takes=args.all_actions))
    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    identities = _identities(targets)
    scripted = python_driven(targets)
    flips_in_source = _quaternion_flips_of(targets) if args.method == "KEYS" else {}
    result = conversion.convert_targets(targets, options, progress=_progress(args))
    entries = []
    for item in result.results:
        entry = _identity_of(item, identities)
        if item.action is not None:  # an action of the target's NLA strips, converted with it
            entry["action"] = item.action
        entry.update({"rotation_mode": item.to_mode if item.status is Status.DONE else item.from_mode,
                      "from_mode": item.from_mode, "status": item.status_word,
                      "reason": PYTHON_DRIVER_REASON if item.names in scripted and item.status is Status.SKIPPED
                      else item.reason,
                      "frame_range": list(item.frame_range), "keys": item.keys_after,
                      "keys_before": item.keys_before, "worst_deviation_deg": item.worst_deviation_deg,
                      "worst_frame": item.worst_frame, "worst_at_keys_deg": item.worst_at_keys_deg,
                      "shares_with": item.shares_with})
        entries.append(entry)
    print(f"{args.file}: {_keys_advice(result, flips_in_source)}")
    header, names = _name_cells(entries)
    _print_table([(*names(e), e["from_mode"], e["status"], _blank_if_skipped(e, e["keys_before"]),
                   _blank_if_skipped(e, e["keys"]), _blank_if_skipped(e, f"{e['worst_deviation_deg']:.3g}"),
                   "" if e["worst_frame"] is None else f"{e['worst_frame']:g}", _note(e))
                  for e in entries],
                 (*header, "from", "status", "keys before", "keys", "worst deg", "at frame", "note"))
    _warn(args, result.warnings, targets, scripted)
    return _edited_file_report(args, out, entries, bool(result.converted), result.takes_left_alone,
                               converted=len(result.converted))


def _quaternion_flips_of(targets):
    """(object, bone) names -> sign flips in the keys of each quaternion target (a KEYS conversion keeps them)."""
    from ..operations import analysis

    quaternions = [target for target in targets if target.rotation_mode == "QUATERNION"]
    if not quaternions:
        return {}
    report = analysis.analyze_targets(quaternions, analysis.AnalysisOptions())
    return {result.names: len(result.quaternion_flips) for result in report.analyzed if result.quaternion_flips}


def _keys_advice(result, flips_in_source):
    """The conversion's summary, with advice that fits the cause of a half-turn deviation.

    A KEYS conversion of quaternion keys with sign flips (q then -q) swings the long way between
    them: the deviation of about 180 degrees comes from the source, and Adaptive or Bake only hide it.
    """
    flipped = [item for item in result.converted
               if item.names in flips_in_source and item.worst_deviation_deg > 90.0]
    if not flipped:
        return result.summary()
    flips = sum(flips_in_source[item.names] for item in flipped)
    names = sorted({item.label for item in flipped})
    return result.summary(advice=f"the half turns come from {_plural(flips, 'quaternion sign flip')} in the source "
                          f"({', '.join(names[:3])}{f' and {len(names) - 3} more' if len(names) > 3 else ''}): "
                          "run `fix --flips` first, then convert")


def _analysis_passes(targets, all_actions):
    """(action name, targets) to analyse: the active actions, then with --all-actions each other take
    (NLA strip actions, and unused actions such as an FBX file's other takes); ``takes.take_passes``."""
    from ..operations import takes

    return takes.take_passes(targets, all_actions)


def _takes_as_json(takes):
    return [{"action": take.action, "reason": take.reason} for take in takes]


def _takes_left_alone(targets, all_actions):
    """The takes a run over `targets` leaves alone (``report.TakeLeftAlone``'s): the other takes, or
    with --all-actions those of no object or of several."""
    from .. import animio
    from ..operations import checks

    return checks.takes_left_alone(targets, all_actions, animio.takes_in_file() if all_actions else None)


def _analyze_file(path, args, options):
    """One file's report entry: its targets (analysed or skipped with a reason) and warnings."""
    from ..operations import analysis

    load(path, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    entries, warnings, labels = [], [], set()
    for action_name, pass_targets in _analysis_passes(targets, args.all_actions):
        labels.update(t.label for t in pass_targets)
        scripted = python_driven(pass_targets)
        report = analysis.analyze_targets([t for t in pass_targets if t.names not in scripted], options,
                                          progress=_progress(args, label=_pass_label(action_name, args)))
        results = {result.names: result for result in report.results}
        for target in pass_targets:
            result = results.get(target.names)
            if result is None:  # its Python driver is not run: nothing true can be said of its motion
                result = analysis.TargetAnalysis.of(target, action_name=target_identity(target)["action"],
                                                    rotation_mode=target.rotation_mode, status=Status.SKIPPED,
                                                    reason=PYTHON_DRIVER_REASON)
            entry = result.to_dict()
            entry.update({"status": result.status_word, "reason": result.reason})
            entries.append(entry)
        warnings.extend(report.warnings)
    entry = {"path": str(path), "targets": entries}
    left_alone = _takes_left_alone(targets, args.all_actions)
    if left_alone:
        entry["takes_left_alone"] = _takes_as_json(left_alone)
    short = _warnings_in_short(warnings, labels)
    if short:
        entry["warnings"] = short
    return entry


def _print_analyzed_file(entry):
    """What one file's analysis prints: the same one by one and from --jobs workers' reports."""
    if "error" in entry:
        print(f"error: {entry['path']}: {entry['error']}", file=sys.stderr, flush=True)
        return
    counts = summarize("analyze", [entry])
    line = (f"{entry['path']}: {_plural(counts['targets'], 'target')}; "
            f"{_plural(counts['gimbal_regions'], 'gimbal-lock region')}, "
            f"{_plural(counts['quaternion_flips'], 'quaternion sign flip')}, "
            f"{_plural(counts['euler_discontinuities'], 'Euler discontinuity', 'Euler discontinuities')}")
    if counts["skipped"]:
        line += f"; {counts['skipped']} skipped"
    left_alone = takes_left_alone_in_short([TakeLeftAlone(t["action"], t["reason"])
                                            for t in entry.get("takes_left_alone", ())])
    print(line + (f"; {left_alone}" if left_alone else ""))
    targets = entry["targets"]
    analyzed = [t for t in targets if t["status"] == "analyzed"]
    shown = [t for t in targets if t["status"] == "skipped" or len(analyzed) <= 12 or
             t["gimbal_regions"] or t["quaternion_flips"] or t["euler_discontinuities"]]
    header, names = _name_cells(targets)
    _print_table([(*names(t), t["rotation_mode"], _blank_if_skipped(t, t["keys"]),
                   _blank_if_skipped(t, len(t["gimbal_regions"])), _blank_if_skipped(t, len(t["quaternion_flips"])),
                   _blank_if_skipped(t, len({d["frame"] for d in t["euler_discontinuities"]})),
                   t["best_order"], t["reason"]) for t in shown],
                 (*header, "mode", "keys", "gimbal regions", "sign flips", "discontinuities", "best order", "note"))
    sys.stdout.flush()
    for warning in entry.get("warnings", ()):
        print(f"warning: {warning}", file=sys.stderr, flush=True)


def _run_analyze(args):
    from ..operations import analysis

    options = _validated(analysis.AnalysisOptions(threshold_deg=args.threshold, gimbal_order=args.order))
    if args.worker_folder is not None:
        farm.watch_parent()
        _work_as_worker(args, options)
        return new_report([], "analyze"), EXIT_OK
    if args.workers is not None:
        files = _analyze_in_workers(args, options, args.workers)
    else:
        files = []
        for path in args.files:
            checkpoint()
            files.append(_file_or_error(path, lambda: _analyze_file(path, args, options), args.verbose))
            _print_analyzed_file(files[-1])
    report = new_report(files, "analyze")
    report["summary"] = summarize("analyze", files)
    return report, _analysis_status(report, args.strict, args.keep_going)


def _file_or_error(path, work, verbose):
    """The report entry `work()` makes of a file, or an entry with the error when the file fails."""
    try:
        return work()
    except FileError as error:
        return {"path": str(path), "error": error.reason, "targets": []}
    except (Stopped, UsageError):
        raise
    except Exception as error:  # our bug or Blender's: this file fails, the others are still processed
        if verbose:
            traceback.print_exc()
        return {"path": str(path), "error": f"internal error ({type(error).__name__}: {error})", "targets": []}


def _worker_command():
    """The command line that starts this front end again: the Blender binary's handler, or python -m.

    Asked before bpy is imported (workers start while this process loads it): without bpy loaded,
    this is Python running ``-m``; inside the Blender binary bpy is always loaded.
    """
    bpy = sys.modules.get("bpy")
    binary = getattr(getattr(bpy, "app", None), "binary_path", "") if bpy is not None else ""
    if binary and Path(binary).name.lower().startswith("blender"):
        return [binary, "-b", "-c", "rotation_doctor"]
    return [sys.executable, "-m", __package__.rpartition(".")[0]]


def _wants_workers(args) -> bool:
    return (args.command == "analyze" and args.worker_folder is None and args.jobs > 1
            and len(args.files) > 1)


class _AnalysisWorkers:
    """The N - 1 worker processes of ``analyze --jobs N`` (this process is the N-th) and their folder.

    Started as soon as the command line is parsed and its outputs checked, before this process imports
    bpy: each worker is its own Python and bpy, and their start-up, the largest cost a worker adds,
    then overlaps this process's own. Each is this command line given every file and the private
    folder; they take the next file nobody has claimed (an exclusive create of ``N.claim``) and write
    its entry to ``N.json``. :meth:`close` stops them (at their next safe point) and removes the folder.
    """

    def __init__(self, args):
        options = ["--threshold", repr(args.threshold), "--order", args.order,
                   "--bvh-rotate-mode", args.bvh_rotate_mode, "--quiet",
                   *(["--all-actions"] if args.all_actions else []),
                   *(["--objects", args.objects] if args.objects else []),
                   *(["--bones", args.bones] if args.bones else []), *(["--verbose"] if args.verbose else [])]
        self.verbose = args.verbose
        self._folder = farm.private_folder("jobs")  # (a killed run's is removed by the next)
        self.folder = Path(self._folder.name)
        command = [*_worker_command(), "analyze", *map(str, args.files), "--worker-folder", str(self.folder),
                   *options]
        self.processes = []
        try:
            for number in range(min(args.jobs, len(args.files)) - 1):
                with open(self.folder / f"worker{number}.log", "wb") as log:
                    self.processes.append(subprocess.Popen(
                        command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log,
                        preexec_fn=farm.die_with_parent(os.getpid()),  # never working on for nobody
                        env={**os.environ, farm.PARENT_VARIABLE: str(os.getpid()),
                             "TMPDIR": str(self.folder)}))  # what a killed worker's Blender leaves goes with it
        except BaseException:
            self.close()
            raise

    def all_ended(self) -> bool:
        return all(process.poll() is not None for process in self.processes)

    def close(self):
        for process in self.processes:
            if process.poll() is None:
                with contextlib.suppress(OSError):
                    process.send_signal(_stop_requests[0] if _stop_requests else signal.SIGTERM)
        for process in self.processes:
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if self.verbose:
            for log in sorted(self.folder.glob("worker*.log")):
                sys.stderr.write(log.read_text(encoding="utf-8", errors="replace"))
        self.processes = []
        self._folder.cleanup()


def _analyze_in_workers(args, options_of_analysis, workers):
    """Analyse the files with `workers` and this process; the file entries in command-line order.

    The tables are printed here, from the entries, in command-line order: the output is the
    one-by-one output.
    """
    show = _progress(args, "files")
    folder = workers.folder
    finished = []

    def print_the_finished():
        while len(finished) < len(args.files) and (folder / f"{len(finished)}.json").exists():
            finished.append(json.loads((folder / f"{len(finished)}.json").read_text(encoding="utf-8")))
            _print_analyzed_file(finished[-1])
            show(len(finished), len(args.files))

    quietly = argparse.Namespace(**{**vars(args), "quiet": True})
    _work_as_worker(quietly, options_of_analysis, folder, after_each=print_the_finished)
    while len(finished) < len(args.files):
        checkpoint()
        print_the_finished()
        if len(finished) < len(args.files) and workers.all_ended():
            print_the_finished()
            if len(finished) < len(args.files):
                finished.append(_lost_entry(args.files[len(finished)], workers.processes, folder, args.verbose))
                _print_analyzed_file(finished[-1])
            continue
        time.sleep(0.02)
    return finished


def _lost_entry(path, workers, folder, verbose):
    """The entry of a file whose worker ended without writing it (it crashed, or was stopped)."""
    statuses = [worker.returncode for worker in workers]
    for status in statuses:
        if status in EXIT_SIGNAL.values() or (status is not None and status < 0 and -status in EXIT_SIGNAL):
            _stop_requests.append(signal.SIGTERM if status in (143, -signal.SIGTERM) else signal.SIGINT)
            checkpoint()
    lines = [line for log in sorted(folder.glob("worker*.log"))
             for line in log.read_text(encoding="utf-8", errors="replace").splitlines() if line.strip()]
    reason = (f"the worker analysing it ended with status {', '.join(map(str, sorted(set(statuses))))}"
              + (f" ({lines[-1].removeprefix('error: ')})" if lines and not verbose else ""))
    return {"path": str(path), "error": reason, "targets": []}


def _work_as_worker(args, options, folder=None, after_each=None):
    """--jobs worker: claim the next free file, write its entry to the folder, until none is left."""
    folder = folder or args.worker_folder
    for index, path in enumerate(args.files):
        checkpoint()
        try:
            os.close(os.open(folder / f"{index}.claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            continue  # another worker has it
        entry = _file_or_error(path, lambda: _analyze_file(path, args, options), args.verbose)
        temporary = folder / f".{index}.json.tmp"
        temporary.write_text(json.dumps(entry), encoding="utf-8")
        os.replace(temporary, folder / f"{index}.json")  # whole, or not there
        if after_each is not None:
            after_each()


def _fidelity_entries(results, identities, python_driven_names=()):
    """The report entries of an edit's results (``report.EditOutcome``'s): who, status, reason, the worst."""
    entries = []
    for item in results:
        entry = _identity_of(item, identities)
        reason = item.reason
        if item.status is Status.SKIPPED and item.names in python_driven_names:
            reason = PYTHON_DRIVER_REASON
        entry.update({"status": item.status_word, "reason": reason,
                      "worst_deviation_deg": item.worst_deviation_deg, "worst_frame": item.worst_frame,
                      "shares_with": item.shares_with})
        entries.append(entry)
    return entries


def _identity_of(item, identities):
    """The report keys that say which rotation a result is about: a target that plays the same curves
    as a selected one may be in the results unselected (the action the one it shares)."""
    if item.names in identities:
        return dict(identities[item.names])
    shared = identities.get(item.shares_with_names) or {}
    return {"object": item.object_name, "bone": item.bone_name, "action": shared.get("action")}


def _note(entry):
    """The table's note: why a target was skipped or left unchanged, or whose curves it plays."""
    if entry["reason"] or not entry.get("shares_with"):
        return entry["reason"]
    return f"plays the same curves as {entry['shares_with']}"


def _run_fix(args):
    from ..operations import fixes

    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    identities = _identities(targets)
    modes = {target.names: target.rotation_mode for target in targets}
    scripted = python_driven(targets)
    both = not (args.flips or args.euler)
    entries, changed, warnings, lines = [], False, [], []
    for action_name, pass_targets in _takes_passes(targets, args):
        for wanted, run in (("flips", fixes.fix_quaternion_flips), ("euler", fixes.euler_filter)):
            if not (both or getattr(args, wanted)):
                continue
            result = run(pass_targets, progress=_progress(args, label=_pass_label(action_name, args, wanted)))
            if not both or result.fixed or result.unchanged:  # by default, a fix speaks if it had something to do
                lines.append(result.summary() + (f" (in {action_name})" if action_name else ""))
            changed |= bool(result.fixed)
            warnings.extend(result.warnings)
            entries.extend(_fix_entries(result, wanted, identities, modes, scripted, action_name))
    if not lines:
        skipped = sum(e["status"] == "skipped" for e in entries)
        lines.append(f"Nothing to fix; skipped {_plural(skipped, 'target')}" if skipped
                     else "Not applicable: no quaternion or Euler targets" if targets
                     else "Nothing to fix: no rotation animation")
    left_alone = _takes_left_alone(targets, args.all_actions)
    if left_alone:
        lines.append(takes_left_alone_in_short(left_alone))
    for line in lines:
        print(f"{args.file}: {line}")
    header, names = _name_cells(entries)
    # A long list shows what was fixed or refused; the unchanged are counted (the report has them all).
    shown = [e for e in entries if len(entries) <= 12 or e["status"] != "unchanged"]
    _print_table([(*names(e), e["rotation_mode"], e["fix"], e["status"], _blank_if_skipped(e, e["problems_fixed"]),
                   _blank_if_skipped(e, e["keys_changed"]),
                   _blank_if_skipped(e, f"{e['worst_deviation_deg']:.2g}"), _note(e)) for e in shown],
                 (*header, "mode", "fix", "status", "fixed", "keys changed", "worst deg", "note"))
    if shown and len(shown) < len(entries):
        print(f"  and {_plural(len(entries) - len(shown), 'unchanged target')}")
    _warn(args, warnings, targets, scripted)
    return _edited_file_report(args, out, entries, changed, left_alone,
                               problems_fixed=sum(e["problems_fixed"] for e in entries))


def _pass_label(action_name, args, step=None):
    """What a progress count is of when a command makes several passes, or None for a single one."""
    take = (action_name or "active actions") if getattr(args, "all_actions", False) else None
    return ", ".join(part for part in (take, step) if part) or None


def _takes_passes(targets, args):
    """(action name, targets) per pass of an edit: the active actions (name None), then with
    --all-actions every other take of the targets' objects (each assigned for its pass)."""
    return _analysis_passes(targets, getattr(args, "all_actions", False))


def _fix_entries(result, wanted, identities, modes, scripted, action_name):
    """The report entries of one fix's results (a fix leaves out the targets of modes it is not for)."""
    entries = []
    for entry, item in zip(_fidelity_entries(result.results, identities, python_driven_names=scripted),
                           result.results):
        mode = modes.get(item.names, entry.get("rotation_mode"))
        if action_name is not None:
            entry["action"] = action_name
        entry.update({"fix": wanted, "rotation_mode": mode, "worst_at_keys_deg": item.worst_pose_change_deg,
                      "problems_fixed": item.problems_fixed,
                      "keys_changed": item.keys_changed, "keys_added": item.keys_added})
        entries.append(entry)
    return entries


def _run_rebake(args):
    from ..operations import rebake

    options = _validated(rebake.RebakeOptions(interpolation=args.interpolation, timing=args.timing, step=args.step,
                                              adaptive=args.adaptive, tolerance_deg=args.tolerance))
    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    identities = _identities(targets)
    scripted = python_driven(targets)
    entries, warnings, rebaked = [], [], 0
    for action_name, pass_targets in _takes_passes(targets, args):
        result = rebake.rebake_targets(pass_targets, options,
                                       progress=_progress(args, label=_pass_label(action_name, args)))
        print(f"{args.file}: {result.summary()}" + (f" (in {action_name})" if action_name else ""))
        warnings.extend(result.warnings)
        rebaked += len(result.rebaked)
        pass_entries = _fidelity_entries(result.results, identities, python_driven_names=scripted)
        for entry, item in zip(pass_entries, result.results):
            if action_name is not None:
                entry["action"] = action_name
            entry.update({"rotation_mode": item.mode, "frame_range": list(item.frame_range),
                          "keys": item.keys_after, "keys_before": item.keys_before,
                          "worst_at_keys_deg": item.worst_at_keys_deg,
                          "moved_deg": item.moved_deg, "moved_frame": item.moved_frame})
        entries.extend(pass_entries)
    left_alone = _takes_left_alone(targets, args.all_actions)
    if left_alone:
        print(f"{args.file}: {takes_left_alone_in_short(left_alone)}")
    header, names = _name_cells(entries)
    _print_table([(*names(e), e["rotation_mode"], e["status"], _blank_if_skipped(e, e["keys_before"]),
                   _blank_if_skipped(e, e["keys"]), _blank_if_skipped(e, degrees_up(e["moved_deg"])),
                   "" if e["moved_frame"] is None else f"{e['moved_frame']:g}",
                   _blank_if_skipped(e, f"{e['worst_deviation_deg']:.3g}"), _note(e)) for e in entries],
                 (*header, "mode", "status", "keys before", "keys", "moved deg", "at frame", "path deg", "note"))
    _warn(args, warnings, targets, scripted)
    # (worst_*: merge keeps the largest of each report's)
    return _edited_file_report(args, out, entries, bool(rebaked), left_alone, rebaked=rebaked,
                               worst_moved_deg=max((e["moved_deg"] for e in entries), default=0.0))


_COMMANDS = {"analyze": _run_analyze, "convert": _run_convert, "fix": _run_fix, "rebake": _run_rebake,
             "merge": merge.run_merge}
_COMMANDS["export-check"] = lambda args: export_check_cli.run(args, load, new_report, blender_output, _print_table)


def _failed_file_report(args, error):
    """The report of a one-file command whose file could not be read: the error, and nothing written."""
    print(f"error: {error}", file=sys.stderr)
    files = [{"path": str(error.path), "error": error.reason, "targets": []}]
    report = new_report(files, args.command)
    report["summary"] = summarize(args.command, files)
    return report


def _opened_for_edit(args, constrained=False):
    """Check the tolerance, load the file; (output path, targets, their report identities).
    `constrained`: the targets are what constraints move (``visualbake.constrained_targets``)."""
    import bpy

    from ..operations import visualbake

    if not args.tolerance > 0:
        raise UsageError("--tolerance must be positive")
    out = _output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = ([t for t in visualbake.constrained_targets(bpy.data.objects)
                if _name_matches(t, args.objects, args.bones)] if constrained
               else select_targets(args.objects, args.bones))
    return out, targets, _identities(targets)


def _said(args, result, step=None, summary=None):
    """Print a library report's summary line (of one `step`; `summary` if given) and its warnings."""
    print(f"{args.file}: {step + ': ' if step else ''}{summary or result.summary()}")
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)


def _keys_entries(results, identities):
    entries = _fidelity_entries(results, identities)
    for entry, item in zip(entries, results):
        if item.action is not None:  # a take other than the active action (--all-actions)
            entry["action"] = item.action
        entry.update({"rotation_mode": item.mode, "keys": item.keys_after})
        if item.keys_before is not None:  # (the visual bake replaces the keys: it does not count them)
            entry["keys_before"] = item.keys_before
    return entries


def _keys_table(entries, before=True):
    header, names = _name_cells(entries)
    rows = [(*names(e), e["rotation_mode"], e["status"])
            + ((e["keys_before"],) if before else ()) + (e["keys"], f"{e['worst_deviation_deg']:.3g}", _note(e))
            for e in entries]
    _print_table(rows, (*header, "mode", "status") + (("keys before",) if before else ())
                 + ("keys", "worst deg", "note"))


def _run_simplify(args):
    from ..operations import simplify

    out, targets, identities = _opened_for_edit(args)
    result = simplify.simplify_targets(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected,
                                                                         args.all_actions),
                                       progress=_progress(args))
    _said(args, result)
    entries = _keys_entries(result.results, identities)
    _keys_table(entries)
    return _edited_file_report(args, out, entries, bool(result.simplified), result.takes_left_alone,
                               simplified=len(result.simplified))


_COMMANDS["simplify"] = _run_simplify


def _run_bake(args):
    from ..operations import visualbake

    if args.step is not None and args.step < 1:
        raise UsageError("--step must be at least 1")
    out, targets, identities = _opened_for_edit(args, constrained=True)
    try:
        options = visualbake.BakeOptions(args.tolerance, args.step, tuple(args.frames) if args.frames else None,
                                         args.clear_constraints)
        result = visualbake.bake_visual(targets, options, progress=_progress(args))
    except ValueError as error:
        raise UsageError(str(error)) from None
    _said(args, result)
    entries = _keys_entries(result.results, identities)
    for entry, item in zip(entries, result.results):
        entry.update({"frames": item.frames_sampled, "constraints_removed": item.constraints_removed})
    _keys_table(entries, before=False)
    return _edited_file_report(args, out, entries, bool(result.baked), baked=len(result.baked))


_COMMANDS["bake"] = _run_bake


def _run_cleanup(args):
    from ..operations import cleanup, simplify

    out, targets, identities = _opened_for_edit(args)
    result = cleanup.clean_up(targets, simplify.SimplifyOptions(args.tolerance, args.keep_selected, args.all_actions),
                              progress=_progress(args))
    steps, entries = {}, []
    for name, report in result.steps:
        _said(args, report, name)
        if name == "simplify":
            step_entries = _keys_entries(report.results, identities)
        else:
            step_entries = _fidelity_entries(report.results, identities)
            for entry, item in zip(step_entries, report.results):
                if item.action is not None:
                    entry["action"] = item.action
                entry.update({"problems_fixed": item.problems_fixed, "keys_changed": item.keys_changed})
        for entry in step_entries:
            entry["step"] = name
        steps[name] = {"summary": report.summary(), "targets": step_entries}
        entries.extend(step_entries)
    _keys_table([e for e in steps["simplify"]["targets"] if e["status"] == "simplified"])
    report, status = _edited_file_report(args, out, entries, bool(result.changed), result.takes_left_alone,
                                         problems_fixed=sum(e.get("problems_fixed", 0) for e in entries),
                                         simplified=len(result.step("simplify").simplified))
    report["files"][0]["steps"] = steps
    return report, status


_COMMANDS["cleanup"] = _run_cleanup
_COMMANDS["task"] = lambda args: farm.run_task(args, main, new_report)


def main(argv=None):
    """Run one subcommand; returns the exit status (never raises for bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    outputs, args, workers = Outputs(), None, None
    with _signals_recorded():
        try:
            args = build_parser().parse_args(argv)
            if args.command == "translate":  # numbers in, numbers out: no file, no output, no bpy
                return translate_cli.run(args)[1]
            runner = _COMMANDS[args.command]  # every subcommand of build_parser but translate, run above
            if getattr(args, "jobs", 1) < 1:
                raise UsageError(f"--jobs must be at least 1, got {args.jobs}")
            if args.command == "task":
                args.json = farm.part_path(args)
            check_outputs(args)  # before anything is loaded
            if _wants_workers(args):
                workers = _AnalysisWorkers(args)  # they start while this process imports bpy
            if "bpy" not in sys.modules:
                with blender_output(getattr(args, "verbose", False)), farm.blender_temporaries_in_a_private_folder():
                    import bpy  # noqa: F401  (Blender 5.2+ logs its colour management to stdout as it starts)
            args.outputs, args.workers = outputs, workers
            try:
                report, status = runner(args)
            except FileError as error:
                if args.command in ("analyze", "merge"):
                    raise
                report = _failed_file_report(args, error)
                status = EXIT_OK if args.keep_going else EXIT_USAGE
            if args.json is not None:
                outputs.stage_json(report, args.json, args.quiet)
            outputs.commit()
            return status
        except Stopped as stop:
            outputs.discard()
            print(f"stopped by {stop}: no output was written", file=sys.stderr)
            return EXIT_SIGNAL[stop.signum]
        except UsageError as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_USAGE
        except BrokenPipeError:  # the reader of stdout went away (`| head`): stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return EXIT_FINDINGS
        except SystemExit as exit_request:  # --help
            return int(exit_request.code or 0)
        except Exception as error:  # a bug, ours or Blender's: one line; the traceback with --verbose
            if getattr(args, "verbose", False):
                traceback.print_exc()
            where = getattr(args, "file", None) or "rotation_doctor"
            print(f"error: {where}: internal error ({type(error).__name__}: {error})", file=sys.stderr)
            return EXIT_USAGE
        finally:
            if workers is not None:  # stopped, or failed: the workers stop too, at their next safe point
                workers.close()
            outputs.discard()
            _close_opened_blend()


def cli_command(argv):
    """Handler for ``bpy.utils.register_cli_command("rotation_doctor", ...)``."""
    return main(argv)
