# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor translate --from unity --to blender 10 20 30`: one rotation in another tool's terms.

Pure (rotmath only, no bpy), so it answers at once with the bpy wheel and inside Blender alike. cli/commands.py
declares the subcommand with :func:`add_arguments` and :func:`run`; bad input raises
UsageError (exit status 2, one line on stderr).

Output: one line per rotation with the target's numbers (``--literal``: as the tool's code; ``--json``:
one JSON object on stdout).
"""

import json

from ..operations import identifiers
from ..rotmath import conventions
from .errors import UsageError

PRESET_NAMES = identifiers.CONVENTIONS


DESCRIPTION = "Translate rotations between tools' conventions. Presets: " + "; ".join(
    f"{name}: {preset.describe()}" for name, preset in conventions.PRESETS.items())


def add_arguments(sub):
    """The ``translate`` subcommand's arguments (``commands.py`` declares it)."""
    sub.add_argument("--from", dest="source", required=True, type=str.lower, choices=PRESET_NAMES,
                     help="the convention the numbers are in")
    sub.add_argument("--to", dest="target", required=True, type=str.lower, choices=PRESET_NAMES,
                     help="the convention to write them in")
    shown = sub.add_mutually_exclusive_group()
    shown.add_argument("--json", dest="print_json", action="store_true",
                       help="print one JSON object (names, values) instead of lines of numbers")
    shown.add_argument("--literal", action="store_true", help="print each rotation as the target tool's code")
    sub.add_argument("values", nargs="+", metavar="VALUE",
                     help="numbers in the --from convention, several rotations one after another")
    sub.set_defaults(json=None, quiet=True)  # main writes no report file for this command


def _read_numbers(texts, source):
    numbers = []
    for position, text in enumerate(texts):
        try:
            numbers.append(float(text))
        except ValueError:
            name = source.names[position % source.size]
            raise UsageError(f"--from {source.name}: value {position + 1} ({name}) {text!r} is not a number") from None
    if len(numbers) % source.size:
        raise UsageError(f"--from {source.name} takes {source.size} numbers per rotation "
                         f"({', '.join(source.names)}), got {len(numbers)}")
    return numbers


def _number(value):
    text = f"{value:.10g}"
    return "0" if text == "-0" else text


def run(args):
    """Print the translated rotations; returns ``(None, 0)`` as every runner returns (report, status)."""
    source, target = conventions.convention(args.source), conventions.convention(args.target)
    numbers = _read_numbers(args.values, source)
    try:
        translated = conventions.translate(
            [numbers[start:start + source.size] for start in range(0, len(numbers), source.size)],
            source, target)
    except ValueError as error:
        raise UsageError(str(error)) from None
    rows = translated.reshape(len(translated), -1)
    if args.print_json:
        print(json.dumps({"from": source.name, "to": target.name, "names": list(target.names),
                          "values": rows.tolist()}))
    elif args.literal:
        for row in translated:
            print(conventions.format_literal(row, target, digits=10))
    else:
        for row in rows:
            print(" ".join(_number(value) for value in row))
    return None, 0
