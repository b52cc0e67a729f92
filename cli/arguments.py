# SPDX-License-Identifier: GPL-3.0-or-later
"""The arguments several subcommands share, declared once: the input file, where the edited file goes,
the options every file command has, and the tolerance, --keep-selected and --all-actions of the edits.
Each subcommand's module adds its own with these (``commands.py`` lists the subcommands)."""

import argparse
from pathlib import Path

from ..operations import identifiers
from .loading import READABLE


def input_files(sub):
    """FILE...: the files a reading command (analyze) goes through."""
    sub.add_argument("files", nargs="+", type=Path, metavar="FILE", help=f"{', '.join(READABLE)} files")


def edited_file(sub):
    """FILE: the file an editing command reads (its -o/--in-place and common options: :func:`edit_options`)."""
    sub.add_argument("file", type=Path, metavar="FILE")


def output(sub):
    where = sub.add_mutually_exclusive_group(required=True)
    where.add_argument("-o", "--output", metavar="OUT.blend", type=Path,
                       help="write the result here (an unchanged copy when nothing needs a change)")
    where.add_argument("--in-place", action="store_true", help="overwrite the input .blend")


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
    sub.add_argument("--bvh-rotate-mode", choices=identifiers.BVH_ROTATE_MODES,
                     default=identifiers.DEFAULT_BVH_ROTATE_MODE,
                     help=f"rotation mode for imported .bvh files (default {identifiers.DEFAULT_BVH_ROTATE_MODE})")


def edit_options(sub):
    """What every editing command ends with: -o OUT.blend or --in-place, then the common options."""
    output(sub)
    common(sub)


def tip_tolerance(sub, who_keeps_the_angle):
    sub.add_argument("--tolerance-cm", type=float, default=None, metavar="CM",
                     help="hold every bone's head and tail within this distance (centimetres in the scene) "
                          f"through its chain instead; {who_keeps_the_angle}")


def tolerance(sub, default=identifiers.DEFAULT_TOLERANCE_DEG, help_text=None):
    sub.add_argument("--tolerance", type=float, default=default, metavar="DEG",
                     help=help_text or f"largest angle the rotation may move, at any time (default {default:g})")


def keep_selected(sub):
    sub.add_argument("--keep-selected", action="store_true", help="keep the frames of selected keys")


def all_actions(sub, help_text="also every other take of each target (its NLA strips' actions, unused actions "
                               "made for it); default: the active actions"):
    sub.add_argument("--all-actions", action="store_true", help=help_text)


def keys_edit(sub):
    """FILE, --tolerance, --keep-selected, --all-actions, --for-export, then -o/--in-place and the common
    options: the arguments of an edit that keeps as few keys as hold the motion (simplify, cleanup)."""
    edited_file(sub)
    tolerance(sub)
    keep_selected(sub)
    all_actions(sub)
    for_export(sub)
    edit_options(sub)


def for_export(sub):
    """--for-export / --no-for-export (simplify, cleanup, convert): ``operations.export_safe``."""
    sub.add_argument("--for-export", action=argparse.BooleanOptionalAction, default=None,
                     help="the file will be exported to glTF with the scene's remembered export settings (the "
                          "exporter's defaults where it keeps none): after the edit, an unsampled export gets keys "
                          "it plays as Blender does (export-check --fix's), and a sampled one is checked, the "
                          "frames where it will play beyond --tolerance named (default: on when the file keeps "
                          "glTF export settings)")


def suppressed_worker_folder(sub):
    sub.add_argument("--worker-folder", type=Path, help=argparse.SUPPRESS)  # a --jobs worker's
