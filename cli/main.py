# SPDX-License-Identifier: GPL-3.0-or-later
"""The headless front end: `python -m rotation_doctor ...` and `blender -b -c rotation_doctor ...`.

Both call :func:`main` with the same arguments, so they print the same and exit the same
(``exit_codes.py``): 0 done (and clean), 1 findings (or skipped targets) with --strict, 2 bad usage, a
file that cannot be read or an output that cannot be written, with one line per problem on stderr and
no traceback (unless --verbose); 130 / 143 stopped by SIGINT / SIGTERM, with nothing written. The
subcommands (``commands.py``, a module each) call the library functions the operators call, never our
own bpy.ops.

Files from others are opened with their scripts off (registered text blocks and Python drivers never
run, whatever the user's preference or ``-y``). Every output is checked before the first file is
loaded, written under a hidden temporary name, and renamed into place only when the whole run has
succeeded (``staging.py``), so a failed or stopped run leaves inputs and outputs as they were.

The JSON report is versioned (``"schema": 1``) and documented in README.md; keys may be added in
later schema versions, the existing ones never change meaning.
"""

import os
import sys
import traceback

from . import farm
from .commands import BY_NAME
from .edits import failed_file_report
from .errors import FileError, Stopped, UsageError
from .exit_codes import EXIT_FINDINGS, EXIT_OK, EXIT_SIGNAL, EXIT_USAGE
from .loading import blender_output, close_opened_blend
from .parser import build_parser
from .safe_points import signals_recorded
from .staging import Outputs, check_outputs


def main(argv=None):
    """Run one subcommand; returns the exit status (never raises for bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    outputs, args, workers = Outputs(), None, None
    with signals_recorded():
        try:
            args = build_parser().parse_args(argv)
            command = BY_NAME[args.command]
            if not command.uses_blender:  # numbers in, numbers out: no file, no output, no bpy
                return command.run(args)[1]
            if getattr(args, "jobs", 1) < 1:
                raise UsageError(f"--jobs must be at least 1, got {args.jobs}")
            if command.prepare is not None:
                command.prepare(args)
            check_outputs(args, command.inputs(args))  # before anything is loaded
            workers = command.workers(args) if command.workers is not None else None  # before bpy loads
            _import_bpy(args)
            args.outputs, args.workers, args.command_line = outputs, workers, main
            report, status = _run(command, args)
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
            close_opened_blend()


def _import_bpy(args):
    if "bpy" not in sys.modules:
        with blender_output(getattr(args, "verbose", False)), farm.blender_temporaries_in_a_private_folder():
            import bpy  # noqa: F401  (Blender 5.2+ logs its colour management to stdout as it starts)


def _run(command, args):
    """The command's (report, status); a file it cannot read is its report's error where it has one."""
    try:
        return command.run(args)
    except FileError as error:
        if not command.unreadable_file_in_report:
            raise
        print(f"error: {error}", file=sys.stderr)
        return failed_file_report(args, error), (EXIT_OK if args.keep_going else EXIT_USAGE)


def cli_command(argv):
    """Handler for ``bpy.utils.register_cli_command("rotation_doctor", ...)``."""
    return main(argv)
