# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line's refusal: its subcommands (batch, translate) raise it, batch turns it into exit
status 2 and one line on stderr."""


class UsageError(Exception):
    """Bad arguments or an output that cannot be written: exit status 2 with this one-line message."""
