# SPDX-License-Identifier: GPL-3.0-or-later
"""Every subcommand of the command line, each declared once: its name, help, arguments and runner.

A runner takes the parsed arguments and returns ``(report dict, exit status)``; ``main`` writes the
report (``--json``) and renames every output into place. To add a subcommand, write its module
(``add_arguments(sub)`` and ``run(args)``, see ``simplify_cli.py``) and add its line to
:data:`COMMANDS`; DEVELOPERS.md, *The command line*, says more.
"""

from dataclasses import dataclass
from typing import Callable, Optional

from . import (analyze_cli, arguments, bake_cli, cleanup_cli, convert_cli, export_check_cli, farm, fix_cli, merge, rebake_cli,
               simplify_cli, smooth_cli, translate_cli, workers)
from .reports import new_report
from .staging import files_given


@dataclass(frozen=True)
class Command:
    """One subcommand.

    Attributes
    ----------
    name, help : str
        As ``rotation_doctor --help`` lists it; `description` is its own --help's text.
    arguments : callable
        ``arguments(subparser)`` adds its arguments.
    run : callable
        ``run(args) -> (report dict or None, exit status)``.
    uses_blender : bool
        False for numbers in, numbers out (``translate``): no file, no output, no bpy.
    inputs : callable
        ``inputs(args)``: the files the outputs must never overwrite.
    prepare : callable or None
        ``prepare(args)`` before the outputs are checked (``task``: where its part goes).
    workers : callable or None
        ``workers(args)``: processes started before bpy is imported, or None (``analyze --jobs``).
    unreadable_file_in_report : bool
        A one-file command whose file cannot be read reports the error in its JSON (exit 2 unless
        --keep-going); False where the command says so itself (``analyze``, ``merge``).
    """

    name: str
    help: str
    arguments: Callable
    run: Callable
    description: Optional[str] = None
    uses_blender: bool = True
    inputs: Callable = files_given
    prepare: Optional[Callable] = None
    workers: Optional[Callable] = None
    unreadable_file_in_report: bool = True


def _run_task(args):
    return farm.run_task(args, args.command_line, new_report)


def _prepare_task(args):
    args.json = farm.part_path(args)


def _shots(args):
    return farm.shots_of(args.shots) if args.shots.is_dir() else []


COMMANDS = (
    Command("analyze", "find gimbal lock, sign flips and Euler discontinuities", analyze_cli.add_arguments,
            analyze_cli.run, workers=workers.start_for, unreadable_file_in_report=False),
    Command("convert", "change the rotation mode keeping the motion", convert_cli.add_arguments, convert_cli.run),
    Command("fix", "fix quaternion sign flips and Euler discontinuities", fix_cli.add_arguments, fix_cli.run),
    Command("rebake", "re-bake rotations along SLERP, NLERP or SQUAD", rebake_cli.add_arguments, rebake_cli.run),
    Command("simplify", "keep as few rotation keys as hold the motion within a tolerance", simplify_cli.add_arguments,
            simplify_cli.run),
    Command("bake", "bake what constraints show into each target's own rotation curves", bake_cli.add_arguments,
            bake_cli.run),
    Command("cleanup", "fix sign flips, Euler filter, smooth (with --smooth), then simplify", cleanup_cli.add_arguments, cleanup_cli.run),
    Command("smooth", "low-pass the rotations (zero phase) within a cap, pinned frames kept", smooth_cli.add_arguments,
            smooth_cli.run, smooth_cli.DESCRIPTION),
    Command("translate", "say a rotation in another tool's convention (no file needed)",
            translate_cli.add_arguments, translate_cli.run, translate_cli.DESCRIPTION, uses_blender=False),
    Command("export-check", "check what a glTF viewer or engine will play of each take (the file is not changed)",
            export_check_cli.add_arguments, export_check_cli.run, export_check_cli.DESCRIPTION),
    Command("merge", "combine the JSON reports of separate runs into one", merge.add_arguments, merge.run_merge,
            unreadable_file_in_report=False),
    Command("task", "one farm task: a chunk of a folder's .blend files, one part", farm.add_arguments, _run_task,
            inputs=_shots, prepare=_prepare_task),
)

BY_NAME = {command.name: command for command in COMMANDS}
