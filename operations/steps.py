# SPDX-License-Identifier: GPL-3.0-or-later
"""Long operations in steps, so that a front end can stop between them.

An operation's ``..._steps`` function checks its options at once and returns a generator: each
``next()`` does one part of the work (a target, a batch of targets) and yields at a point where
stopping is safe; the operation's report is the generator's return value. Closing the generator
before its end (``close()``) cancels the operation: it puts back whatever it changed, so the file is
as it was before. :func:`run_steps` drives such a generator to its end, asking ``should_stop()``
between the steps: the sidebar's operators step from a timer and stop on Esc, the batch front end
and scripts run the steps at once.
"""

from typing import Callable, Generator, Optional


class Cancelled(Exception):
    """The operation was stopped before its end; everything it changed was put back."""


def run_steps(steps: Generator, should_stop: Optional[Callable[[], bool]] = None):
    """Run an operation's steps to their end and return its report.

    Parameters
    ----------
    steps : generator
        What an operation's ``..._steps`` function returns.
    should_stop : callable() -> bool, optional
        Asked after each step; True cancels the operation.

    Raises
    ------
    Cancelled
        When ``should_stop()`` said so; the operation has put back what it changed.
    """
    while True:
        try:
            next(steps)
        except StopIteration as end:
            return end.value
        if should_stop is not None and should_stop():
            steps.close()
            raise Cancelled("cancelled: nothing was changed")
