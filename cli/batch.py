# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line's entry point under its first name, for scripts and farm set-ups that import it
(``from rotation_doctor.cli import batch; batch.main([...])``); the command line itself is the
``cli`` package (``main.py``, ``commands.py``: DEVELOPERS.md, *The command line*)."""

from .exit_codes import EXIT_FINDINGS, EXIT_OK, EXIT_USAGE  # noqa: F401
from .main import cli_command, main  # noqa: F401
from .parser import build_parser  # noqa: F401
