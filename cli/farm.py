# SPDX-License-Identifier: GPL-3.0-or-later
"""What a farm's task needs of the command line: ``task``, private folders, workers that die with
their parent.

A farm manager (Flamenco, AWS Deadline Cloud through Open Job Description, OpenCue) runs each task
as a process that it may retry, kill or run twice. ``task SUBCOMMAND SHOTS PARTS --first F
--per-task C`` runs one subcommand over the F-th to (F + C - 1)-th .blend file of SHOTS (sorted by
name, counted from 1: an Open Job Description range ``1-{{FileCount}}:{{FilesPerTask}}`` gives the
F of each task) and writes the task's part, ``PARTS/part-KKKKK.json`` (K = (F - 1) / C), whole or not
at all. A file that cannot be read is an error entry of the part, not a failed task (the farm would
retry good work), and the part holds nothing that depends on timing or on which worker ran it: a
task killed and run again writes the same bytes. ``merge PARTS --expect FILES/PER_TASK`` then names
the parts of the tasks that never finished.
"""

import atexit
import contextlib
import os
import re
import shlex
import shutil
import signal
import tempfile
import threading
from pathlib import Path

from .errors import Stopped, UsageError
from .merge import merge_reports, part_name, read_report
from .reports import summarize

EDITING = ("convert", "fix", "rebake", "simplify", "bake", "cleanup", "smooth")
SUBCOMMANDS = ("analyze", *EDITING)
PARENT_VARIABLE = "ROTATION_DOCTOR_PARENT"  # a --jobs worker's parent, for the watchdog's fallback
_PR_SET_PDEATHSIG = 1


def add_arguments(task):
    """The ``task`` subcommand's arguments (``commands.py`` declares it)."""
    task.add_argument("subcommand", choices=SUBCOMMANDS, help="what to run on each file")
    task.add_argument("shots", type=Path, metavar="SHOTS_DIR", help="the folder of .blend files")
    task.add_argument("parts", type=Path, metavar="PARTS_DIR", help="where the task's part goes")
    task.add_argument("--first", type=int, required=True, metavar="F",
                      help="the task's first file, counted from 1 in name order")
    task.add_argument("--per-task", type=int, required=True, metavar="C", help="files per task")
    task.add_argument("--edited", type=Path, metavar="DIR",
                      help="where an editing subcommand writes each edited file (default PARTS_DIR/edited)")
    task.add_argument("--extra", default="", metavar="ARGS",
                      help="more arguments for the subcommand, as one string (a farm's ExtraArgs)")
    task.add_argument("--quiet", action="store_true", help="no progress on stderr")
    task.add_argument("--verbose", action="store_true", help="also Blender's own output")


def shots_of(folder):
    """The .blend files of a folder, sorted by name (hidden ones and folders left out)."""
    if not folder.is_dir():
        raise UsageError(f"{folder}: not a folder of .blend files")
    return sorted(path for path in folder.iterdir()
                  if path.suffix.lower() == ".blend" and not path.name.startswith(".") and not path.is_dir())


def part_path(args):
    """The task's part: PARTS_DIR/part-KKKKK.json, K = (F - 1) / C (checked as every output is)."""
    if args.first < 1 or args.per_task < 1:
        raise UsageError(f"task: --first and --per-task count from 1, got {args.first} and {args.per_task}")
    try:  # a farm's output folder may not exist before its first task
        args.parts.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"{args.parts}: cannot be made ({error.strerror or error})") from None
    return args.parts / part_name((args.first - 1) // args.per_task)


def _task_commands(args):
    """(file, argv) of each file of the task's chunk."""
    try:
        extra = shlex.split(args.extra)
    except ValueError as error:
        raise UsageError(f"task: --extra {args.extra!r}: {error}") from None
    banned = {"--json", "-o", "--output", "--jobs", "--keep-going"}.intersection(extra)
    if banned:
        raise UsageError(f"task: --extra may not hold {', '.join(sorted(banned))}: the task sets where things go")
    shots = shots_of(args.shots)
    chunk = shots[args.first - 1:args.first - 1 + args.per_task]
    edited = args.edited or args.parts / "edited"
    commands = []
    for shot in chunk:
        argv = [args.subcommand, str(shot), *extra, "--keep-going", "--quiet"]
        if args.subcommand in EDITING and "--in-place" not in extra:
            argv += ["-o", str(edited / shot.name)]
        commands.append((shot, argv))
    if args.subcommand in EDITING and "--in-place" not in extra:
        edited.mkdir(parents=True, exist_ok=True)
    return commands


def run_task(args, run_one, new_report):
    """Run the chunk's files one by one (`run_one(argv)` is the command line's main) and return its
    part (main() writes it to ``args.json``, :func:`part_path`): their reports merged, in name order.
    A signal or a run that broke (no report: an output that cannot be written) raises."""
    commands = _task_commands(args)
    reports = []
    with private_folder("task") as name:
        folder = Path(name)
        for number, (shot, argv) in enumerate(commands):
            report_path = folder / f"{number}.json"
            status = run_one([*argv, "--json", str(report_path), *(["--verbose"] if args.verbose else [])])
            if status in (130, 143):
                raise Stopped(signal.SIGINT if status == 130 else signal.SIGTERM)
            if not report_path.is_file():  # the run itself broke (an output that cannot be written)
                raise UsageError(f"task: {shot}: {args.subcommand} ended with status {status} and no report")
            reports.append((report_path, *read_report(report_path)))
    if not reports:  # the folder has fewer files than when the job was submitted
        report = new_report([], args.subcommand)
        report["summary"] = summarize(args.subcommand, [])
        return report, 0
    return merge_reports(reports), 0


# --- private folders: --jobs workers' and tasks', gone even when their owner was killed -------------

_FOLDER_PATTERN = re.compile(r"rotation_doctor-(\w+)-(\d+)-")


def private_folder(kind):
    """A temporary folder named after this process; the folders of dead owners are removed first."""
    remove_stale_folders()
    return tempfile.TemporaryDirectory(prefix=f"rotation_doctor-{kind}-{os.getpid()}-")


@contextlib.contextmanager
def blender_temporaries_in_a_private_folder():
    """While bpy is imported: Blender's session folder goes inside a private folder of this process.

    Blender removes its own temporary folder at exit, but not when it is killed (a farm cancelling a
    task, SIGKILL); inside ours, the next run removes it with ours. Ours goes at exit.
    """
    folder = private_folder("run")
    previous = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = folder.name
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = previous
        atexit.register(folder.cleanup)


def remove_stale_folders():
    """Remove our temporary folders whose process is gone (killed with SIGKILL, say), ours alone."""
    root = Path(tempfile.gettempdir())
    with contextlib.suppress(OSError):
        for folder in root.iterdir():
            match = _FOLDER_PATTERN.match(folder.name)
            if match is None or _alive(int(match.group(2))):
                continue
            with contextlib.suppress(OSError):
                if folder.is_dir() and not folder.is_symlink() and folder.stat().st_uid == os.getuid():
                    shutil.rmtree(folder, ignore_errors=True)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's: alive
        return True
    return True


# --- workers that stop when their parent dies ----------------------------------------------------------

def die_with_parent(parent_pid):
    """A ``preexec_fn`` for a worker: killed by the kernel when its parent dies (Linux prctl
    PR_SET_PDEATHSIG); where that is not there, the worker's watchdog (:func:`watch_parent`) does it."""
    # Looked up here, in the parent: between fork and exec the child only calls it (an import there
    # could wait for ever on a lock another thread of the parent held at the fork).
    prctl = None
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        prctl = ctypes.CDLL(None).prctl

    def arrange():
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died before the line above
            os._exit(1)
    return arrange


def watch_parent(interval=0.5):
    """In a worker: end this process when its parent (named by the environment) is gone.

    The fallback of :func:`die_with_parent` for systems without prctl: os.getppid() changes when the
    parent dies (the worker is handed to init or a subreaper).
    """
    parent = os.environ.get(PARENT_VARIABLE)
    if not parent or not parent.isdigit():
        return

    def watch():
        while os.getppid() == int(parent):
            threading.Event().wait(interval)
        os._exit(1)

    threading.Thread(target=watch, name="parent watchdog", daemon=True).start()
