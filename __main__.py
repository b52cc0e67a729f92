# SPDX-License-Identifier: GPL-3.0-or-later
"""`python -m rotation_doctor SUBCOMMAND ...` with the bpy wheel; see cli/main.py and README.md."""

import sys

from .cli.main import main

sys.exit(main())
