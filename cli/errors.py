# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line's refusal: its subcommands (batch, translate) raise it, batch turns it into exit
status 2 and one line on stderr; and its stop, at a safe point after SIGINT or SIGTERM."""

import signal


class UsageError(Exception):
    """Bad arguments or an output that cannot be written: exit status 2 with this one-line message."""


class Stopped(Exception):
    """SIGINT or SIGTERM arrived: stop at this safe point."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class FileError(UsageError):
    """One input file cannot be read or processed: its report entry gets an ``error``, exit status 2."""

    def __init__(self, path, reason):
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason
