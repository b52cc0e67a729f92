# SPDX-License-Identifier: GPL-3.0-or-later
"""``analyze --jobs N``: N - 1 worker processes and this one analyse the files, each file once.

Workers are this command line again, given every file and a private folder; each takes the next file
nobody has claimed (an exclusive create of ``N.claim``) and writes its entry to ``N.json``. The
parent prints the entries in command-line order, so the output is the one-by-one output.
"""

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import farm
from .exit_codes import EXIT_SIGNAL
from .safe_points import checkpoint, first_stop_request, progress, stop_as


def worker_command():
    """The command line that starts this front end again: the Blender binary's handler, or python -m.

    Asked before bpy is imported (workers start while this process loads it): without bpy loaded,
    this is Python running ``-m``; inside the Blender binary bpy is always loaded.
    """
    bpy = sys.modules.get("bpy")
    binary = getattr(getattr(bpy, "app", None), "binary_path", "") if bpy is not None else ""
    if binary and Path(binary).name.lower().startswith("blender"):
        return [binary, "-b", "-c", "rotation_doctor"]
    return [sys.executable, "-m", __package__.rpartition(".")[0]]


def _worker_options(args):
    """The options a worker is given: the parent's, quiet."""
    return ["--threshold", repr(args.threshold), "--order", args.order,
            "--bvh-rotate-mode", args.bvh_rotate_mode, "--quiet",
            *(["--all-actions"] if args.all_actions else []),
            *(["--objects", args.objects] if args.objects else []),
            *(["--bones", args.bones] if args.bones else []), *(["--verbose"] if args.verbose else [])]


class AnalysisWorkers:
    """The N - 1 worker processes of ``analyze --jobs N`` (this process is the N-th) and their folder.

    Started as soon as the command line is parsed and its outputs checked, before this process imports
    bpy: each worker is its own Python and bpy, and their start-up, the largest cost a worker adds,
    then overlaps this process's own. :meth:`close` stops them (at their next safe point) and removes
    the folder.
    """

    def __init__(self, args):
        self.verbose = args.verbose
        self._folder = farm.private_folder("jobs")  # (a killed run's is removed by the next)
        self.folder = Path(self._folder.name)
        command = [*worker_command(), "analyze", *map(str, args.files), "--worker-folder", str(self.folder),
                   *_worker_options(args)]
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
                    process.send_signal(first_stop_request() or signal.SIGTERM)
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


def start_for(args):
    """The workers of ``analyze --jobs N`` over several files, or None (one process does it all)."""
    if args.worker_folder is None and args.jobs > 1 and len(args.files) > 1:
        return AnalysisWorkers(args)
    return None


def analyze_in_workers(args, workers, entry_of, print_entry):
    """Analyse the files with `workers` and this process; the file entries in command-line order.

    `entry_of(path, args)` is one file's entry; `print_entry(entry)` prints it, here, in command-line
    order: the output is the one-by-one output.
    """
    show = progress(args, "files")
    folder = workers.folder
    finished = []

    def print_the_finished():
        while len(finished) < len(args.files) and (folder / f"{len(finished)}.json").exists():
            finished.append(json.loads((folder / f"{len(finished)}.json").read_text(encoding="utf-8")))
            print_entry(finished[-1])
            show(len(finished), len(args.files))

    quietly = argparse.Namespace(**{**vars(args), "quiet": True})
    work_as_worker(quietly, folder, entry_of, after_each=print_the_finished)
    while len(finished) < len(args.files):
        checkpoint()
        print_the_finished()
        if len(finished) < len(args.files) and workers.all_ended():
            print_the_finished()
            if len(finished) < len(args.files):
                finished.append(_lost_entry(args.files[len(finished)], workers.processes, folder, args.verbose))
                print_entry(finished[-1])
            continue
        time.sleep(0.02)
    return finished


def _lost_entry(path, workers, folder, verbose):
    """The entry of a file whose worker ended without writing it (it crashed, or was stopped)."""
    statuses = [worker.returncode for worker in workers]
    for status in statuses:
        if status in EXIT_SIGNAL.values() or (status is not None and status < 0 and -status in EXIT_SIGNAL):
            stop_as(signal.SIGTERM if status in (143, -signal.SIGTERM) else signal.SIGINT)
    lines = [line for log in sorted(folder.glob("worker*.log"))
             for line in log.read_text(encoding="utf-8", errors="replace").splitlines() if line.strip()]
    reason = (f"the worker analysing it ended with status {', '.join(map(str, sorted(set(statuses))))}"
              + (f" ({lines[-1].removeprefix('error: ')})" if lines and not verbose else ""))
    return {"path": str(path), "error": reason, "targets": []}


def work_as_worker(args, folder, entry_of, after_each=None):
    """A --jobs worker: claim the next free file, write its entry (`entry_of(path, args)`) to the
    folder, until none is left."""
    for index, path in enumerate(args.files):
        checkpoint()
        try:
            os.close(os.open(folder / f"{index}.claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            continue  # another worker has it
        entry = entry_of(path, args)
        temporary = folder / f".{index}.json.tmp"
        temporary.write_text(json.dumps(entry), encoding="utf-8")
        os.replace(temporary, folder / f"{index}.json")  # whole, or not there
        if after_each is not None:
            after_each()
