# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line's parser: one subparser per entry of ``commands.COMMANDS``, whose bad usage is a
:class:`UsageError` (exit status 2, one line), never argparse's own exit."""

import argparse

from .commands import COMMANDS
from .errors import UsageError


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def build_parser():
    parser = _Parser(prog="rotation_doctor",
                     description="Analyse, convert, fix and re-bake animated rotations in Blender files.")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    for command in COMMANDS:
        extra = {"description": command.description} if command.description else {}
        command.arguments(subparsers.add_parser(command.name, help=command.help, **extra))
    return parser
