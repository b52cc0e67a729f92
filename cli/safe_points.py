# SPDX-License-Identifier: GPL-3.0-or-later
"""Where a run may stop: SIGINT and SIGTERM are recorded, and the run stops at its next safe point
(between files, between targets, around every write), with nothing written; and the progress count
on stderr, which is a safe point too.

Also the test-only pause (DEVELOPERS.md, *Testing*): with ``TEST_PAUSE_FILE`` set, the run creates
that file at the safe point ``TEST_PAUSE_AT`` names and waits there for a signal.
"""

import contextlib
import os
import signal
import sys
import time

from .errors import Stopped
from .exit_codes import EXIT_SIGNAL

_stop_requests = []  # the signals received, in order; handlers only append, safe points look


def checkpoint():
    """A safe point: raise :class:`Stopped` when SIGINT or SIGTERM arrived since the run started.

    The handlers only record the signal: Blender's callbacks (importers, savers) catch a
    KeyboardInterrupt raised inside them and go on, so the run stops here instead, between files,
    between targets and around every write.
    """
    if _stop_requests:
        raise Stopped(_stop_requests[0])


def first_stop_request():
    """The first signal received since the run started, or None."""
    return _stop_requests[0] if _stop_requests else None


def stop_as(signum):
    """Stop here as if `signum` had arrived (a worker of this run was stopped by it)."""
    _stop_requests.append(signum)
    checkpoint()


#: Test-only (DEVELOPERS.md, Testing): with TEST_PAUSE_FILE set, the run creates that file at the safe
#: point TEST_PAUSE_AT names ("loaded": a file was loaded, "progress": an operation is under way;
#: "loaded:2": the second time) and waits there for a signal, so that a test signals it at a known point.
TEST_PAUSE_FILE, TEST_PAUSE_AT = "ROTATION_DOCTOR_TEST_PAUSE_FILE", "ROTATION_DOCTOR_TEST_PAUSE_AT"
_TEST_PAUSE_LIMIT_S = 60.0  # a test that never signals gets a run that goes on, not one that hangs
_pause_points_reached = {}


def pause_for_test(point):
    """Test-only: at the safe point `point`, when it is the one asked for, pause until a signal arrives
    (then stop, as at any safe point). One process of a run pauses: the first to create the file."""
    path = os.environ.get(TEST_PAUSE_FILE)
    name, _, nth = os.environ.get(TEST_PAUSE_AT, "loaded").partition(":")
    if not path or name != point:
        return
    _pause_points_reached[point] = _pause_points_reached.get(point, 0) + 1
    if _pause_points_reached[point] != int(nth or 1):
        return
    try:
        open(path, "x").close()
    except FileExistsError:  # another process of the run (a --jobs worker) paused there first
        return
    deadline = time.monotonic() + _TEST_PAUSE_LIMIT_S
    while not _stop_requests and time.monotonic() < deadline:
        time.sleep(0.01)
    checkpoint()


@contextlib.contextmanager
def signals_recorded():
    """Install the recording handlers for SIGINT and SIGTERM (main thread only) for the run."""
    _stop_requests.clear()
    _pause_points_reached.clear()
    installed = {}
    try:
        for signum in EXIT_SIGNAL:
            installed[signum] = signal.signal(signum, lambda number, frame: _stop_requests.append(number))
    except ValueError:  # not the main thread (a handler called from elsewhere): no safe points then
        pass
    try:
        yield
    finally:
        for signum, previous in installed.items():
            # None: the handler was Blender's own, set from C (the binary's), which Python cannot put
            # back; the default is what a command-line run ends with then.
            signal.signal(signum, previous if previous is not None else signal.SIG_DFL)


def progress(args, what="targets", label=None):
    """A progress callback: a safe point for signals, and a count on stderr.

    On a terminal the count is rewritten in place; in a log (not a terminal) it is a plain line at
    each tenth of the way, so a log holds no carriage returns. `label` names the pass when a command
    makes several (each take with --all-actions, each fix), so a count that starts again says why.
    """
    on_terminal = sys.stderr.isatty()
    last_tenth = [0]
    what = f"{what} ({label})" if label else what

    def show(done, total):
        checkpoint()
        if done:
            pause_for_test("progress")
        if args.quiet or not total:
            return
        if on_terminal:
            print(f"\r  {done}/{total} {what}", end="" if done < total else "\n", file=sys.stderr, flush=True)
            return
        tenth = done * 10 // total
        if tenth > last_tenth[0]:
            last_tenth[0] = tenth
            print(f"  {done}/{total} {what}", file=sys.stderr, flush=True)
        elif done < total:
            last_tenth[0] = min(last_tenth[0], tenth)  # a new pass of the same count starts again
    return show
