# SPDX-License-Identifier: GPL-3.0-or-later
"""Long work with Esc to cancel: an operation invoked from a button (or F3) runs its library steps
(``operations.steps``) one per timer tick, so that Blender draws the progress (the cursor and the
status bar's "Converting: target 3 of 21, Esc to cancel") and hears Esc between them. Esc closes the
steps, which put back everything they changed, and the operator ends CANCELLED with a message. Run to
its end, the work is what ``execute`` does at once (scripts, the redo panel), with one undo step.
"""

import time

import bpy

from .scope import Progress, redraw_editors, refuse

#: Seconds between two timer ticks: Blender handles the window's events (Esc, redraws) in between.
STEP_SECONDS = 0.01
#: Seconds of steps per tick: Blender redraws the window after each tick (0.16 s for a sidebar with a
#: long findings list in software OpenGL), so a tick per step would spend more time drawing than
#: working; Esc is still heard within this long.
TICK_BUDGET_SECONDS = 0.25


class Work:
    """What an operator runs in steps: the steps (a generator), their ``scope.Progress``, what makes
    the operator's result of the report (``conclude(context, report) -> result set``) and how long a
    timer tick may go on stepping (``tick_budget`` seconds; at least one step a tick)."""

    def __init__(self, steps, progress, conclude, tick_budget=None):
        self.steps, self.progress, self.conclude = steps, progress, conclude
        self.tick_budget = TICK_BUDGET_SECONDS if tick_budget is None else tick_budget  # 0: a step a tick
        self.ended = False


class StepwiseOperation:
    """A mixin for a ``scope.ScopedOperation`` whose library function also comes in steps:
    ``library_steps(targets, options, progress=)`` returns the generator (``operations.steps``).
    ``cancel_message`` says what Esc left as it was."""

    library_steps = None
    cancel_message = "Cancelled: nothing was changed"
    #: Run the first tick's worth of steps in invoke: work shorter than a tick (an analysis of 0.2 s)
    #: then ends with one redraw after the click, not one for its start and one per tick. For work that
    #: only reads; an edit starts on the timer, so that Esc is heard from its first step.
    first_tick_in_invoke = False

    def invoke(self, context, _event):
        if bpy.app.background or getattr(context, "window", None) is None:
            return self.execute(context)
        prepared = self.prepare(context)
        if isinstance(prepared, set):
            return prepared
        targets, options = prepared
        progress = Progress(context, self.progress_verb, len(targets))
        progress.window = None  # Blender draws between the steps: no forced redraw inside them
        progress.hint = ", Esc to cancel"
        try:
            steps = self.library_steps(targets, options, progress=progress)
        except ValueError as error:  # refused by the library before anything is read
            return refuse(self, error)
        self._work = Work(steps, progress, lambda context, report: self.end(context, targets, report))
        progress.__enter__()
        if self.first_tick_in_invoke:
            result = step_for_a_tick(self, context)
            if result != {"RUNNING_MODAL"}:
                return result
        window_manager = context.window_manager
        self._timer = window_manager.event_timer_add(STEP_SECONDS, window=context.window)
        window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        return handle_event(self, context, event)

    def cancel(self, context):
        """Blender ends the operator itself (a file loaded, the window closed): put back and stop."""
        _close_and_end(self, context)


def handle_event(operator, context, event):
    """One event for a stepping operator: Esc cancels, its timer runs the next step, anything else
    waits (nothing may change the file between two steps). Returns the operator's result set."""
    if event.type == "ESC" and event.value == "PRESS":
        _close_and_end(operator, context)
        operator.report({"WARNING"}, operator.cancel_message)
        return {"CANCELLED"}
    if event.type != "TIMER":
        return {"RUNNING_MODAL"}
    return step_for_a_tick(operator, context)


def step_for_a_tick(operator, context):
    """Run the operator's steps for its tick budget (at least one step); at their end, conclude and ask
    for a redraw. Returns the operator's result set ({"RUNNING_MODAL"} while steps remain)."""
    work = operator._work
    deadline = time.monotonic() + work.tick_budget
    try:
        next(work.steps)
        while time.monotonic() < deadline:
            next(work.steps)
    except StopIteration as end:
        _end(operator, context)
        result = work.conclude(context, end.value)
        redraw_editors(context)  # the result at once, not at the next redraw something else causes
        return result
    except ValueError as error:  # refused by the library before anything is written, as in execute
        _end(operator, context)
        return refuse(operator, error)
    except Exception:
        _end(operator, context)
        raise
    return {"RUNNING_MODAL"}


def _close_and_end(operator, context):
    """Close the steps (they put back what the finished ones changed), then :func:`_end`, even if
    putting back failed."""
    try:
        operator._work.steps.close()
    finally:
        _end(operator, context)


def _end(operator, context):
    """Stop the timer and the progress display (once)."""
    timer = getattr(operator, "_timer", None)
    if timer is not None:
        context.window_manager.event_timer_remove(timer)
        operator._timer = None
    if not operator._work.ended:
        operator._work.ended = True
        operator._work.progress.__exit__(None, None, None)
