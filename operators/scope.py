# SPDX-License-Identifier: GPL-3.0-or-later
"""What the operators share: the skeleton of an operation over a scope (poll, tooltip, options,
targets, the library call with progress, the end), the frame-range properties, and the progress."""

import time

import bpy

from ..operations import export_check, takes
from .recount import count_findings_again
from ..settings import choices, freshness, last_reports, shown_results
from ..settings import option_properties
from ..settings.targets import active_target, describe_scope, mode_problem, no_targets_message, targets_in_scope


def poll_active_target(operator_class, context):
    """Poll of an operator on the active object or bone: there is one; says why otherwise."""
    target, message = active_target(context)
    if target is None:
        operator_class.poll_message_set(message)
        return False
    return True


def poll_editable_mode(operator_class, context):
    """Common poll: Object or Pose Mode with a scene; says why otherwise."""
    if context.scene is None:
        operator_class.poll_message_set("No scene")
        return False
    problem = mode_problem(context)
    if problem:
        operator_class.poll_message_set(problem)
        return False
    return True


def refuse(operator, error):
    """Report a refused option or range (the library's sentence, capitalised) and cancel."""
    message = str(error)
    operator.report({"ERROR"}, message[:1].upper() + message[1:])
    return {"CANCELLED"}


def finish(operator, context, key, report, changed, export_said=False):
    """End an operator: keep its result for the panel and the script, say what it did, return its result set.

    `changed` lists what the operation changed (converted, fixed, re-baked targets). The result goes on
    the scene (``shown_results.store_result``), so that undo and redo bring back what the panel showed.
    When it changed something, the findings of an earlier analysis are counted again on the same
    targets (``recount``), so that the panel shows what is left; otherwise they are not touched: their
    fingerprints tell the panels whether they still describe the curves (``freshness``), which stays
    right through undo and redo.
    """
    last_reports.LAST_REPORTS[key] = report
    shown_results.store_result(context.scene, key, report)
    freshness.forget()
    if changed:  # the findings shown describe the curves before: count them again (fast), in this undo step
        count_findings_again(context.scene, operator.bl_label)
    for warning in report.warnings:
        operator.report({"WARNING"}, warning)
    # (`export_said`: the edit was made ready for the export, which it said: ``export_check.ForExport``)
    export_warning = export_check.changed_takes_warning(report, context.scene) if changed and not export_said else None
    if export_warning is not None:
        operator.report({"WARNING"}, export_warning)
    if not changed:
        nothing_to_do = bool(report.unchanged) or not report.results  # (no target the operation is for)
        operator.report({"INFO"} if nothing_to_do else {"WARNING"}, report.summary())
        return {"CANCELLED"}
    operator.report({"INFO"}, report.summary())
    return {"FINISHED"}


def redraw_editors(context):
    """Ask every editor of the context's window to redraw: an operation's result (its panel, the
    findings on the timeline) shows as soon as it ends."""
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", ()):
        area.tag_redraw()


class ScopedOperation:
    """The skeleton of an operator that runs a library function over targets.

    A subclass (also a ``bpy.types.Operator``) names its ``verb`` ("No selected bones to <verb>"), its
    ``progress_verb`` (the status bar's "Converting: target 3 of 21"), its ``report_key`` (its result
    on the scene), its ``library_call(targets, options, progress=)`` and the report's list of what it
    changed (``changes``), and writes :meth:`library_options` (properties to the library's options,
    ValueError when they are wrong); :meth:`draw_options` draws its redo panel above the scope. Options
    are checked before any target is read, and nothing is written when they are refused.
    """

    bl_options = {"REGISTER", "UNDO"}
    verb = progress_verb = report_key = changes = ""
    library_call = None

    @classmethod
    def poll(cls, context):
        return poll_editable_mode(cls, context)

    @classmethod
    def description(cls, context, properties):
        scope = getattr(properties, "scope", None)
        return "\n".join(filter(None, (cls.__doc__, scope and describe_scope(context, scope))))

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        self.draw_options(layout)
        if "scope" in self.properties.bl_rna.properties:
            layout.prop(self, "scope", expand=True)

    def draw_options(self, layout):
        pass

    def library_options(self, context):
        return None

    def targets(self, context):
        return targets_in_scope(context, self.scope)

    def no_targets(self, context):
        return no_targets_message(context, self.verb, self.scope)

    def run(self, context, targets, options, progress):
        return self.library_call(targets, options, progress=progress)

    def changed(self, report):
        return getattr(report, self.changes)

    def end(self, context, targets, report):
        return finish(self, context, self.report_key, report, self.changed(report))

    def prepare(self, context):
        """``(targets, options)`` for the library call, or the result set after saying why there is none."""
        try:
            options = self.library_options(context)
        except ValueError as error:  # bad options, refused before anything is read
            return refuse(self, error)
        targets = self.targets(context)
        if not targets:
            self.report({"ERROR"}, self.no_targets(context))
            return {"CANCELLED"}
        return targets, options

    def execute(self, context):
        prepared = self.prepare(context)
        if isinstance(prepared, set):
            return prepared
        targets, options = prepared
        try:
            with Progress(context, self.progress_verb, len(targets)) as progress:
                report = self.run(context, targets, options, progress)
        except ValueError as error:  # refused by the library before anything is written
            return refuse(self, error)
        result = self.end(context, targets, report)
        redraw_editors(context)
        return result


class AllTakes:
    """A mixin (before ``ScopedOperation``) for an edit of one action at a time: with ``all_takes`` its
    library call runs once per take of the targets (``operations.takes.over_takes``, what --all-actions
    does on the command line); its report then has every take's results and the takes left alone."""

    all_takes: option_properties.all_takes_property("change")

    def run(self, context, targets, options, progress):
        run_one_take = super().run
        return takes.over_takes(lambda pass_targets: run_one_take(context, pass_targets, options, progress),
                                targets, self.all_takes)


class FrameRange:
    """The frame-range properties of every operator that takes one: the keys' range, the scene's range
    (the preview range when it is on), or a custom Start to End; the panels keep the same three."""

    range_mode: option_properties.range_mode_property()
    frame_start: option_properties.frame_start_property()
    frame_end: option_properties.frame_end_property()

    def frames(self, context):
        """The (start, end) for the library call, None for the keyed range; ValueError when refused."""
        return choices.frames_of(self.range_mode, context.scene, self.frame_start, self.frame_end)

    def draw_frame_range(self, layout):
        option_properties.draw_frame_range(layout, self)


class Progress:
    """The progress cursor and a status-bar line ("Converting: target 3 of 21") while an operator works.

    Use as a context manager around a library call, passing the object as its ``progress(done, total)``
    callback. The library counts its own steps (a fix checks every target, then writes): they are
    turned into the target being worked on. Blender does not redraw while Python runs, so the status
    bar is redrawn at most every ``REDRAW_SECONDS``; in the background nothing is drawn.
    """

    REDRAW_SECONDS = 0.2
    hint = ""  # after the step, e.g. ", Esc to cancel"

    def __init__(self, context, verb, target_count):
        self.window_manager = context.window_manager
        self.workspace = getattr(context, "workspace", None)
        self.window = getattr(context, "window", None)
        self.verb, self.target_count = verb, max(1, target_count)
        self.text = ""
        self._last_redraw = self._redraw_cost = 0.0

    def __enter__(self):
        self.window_manager.progress_begin(0, self.target_count)
        self(0, self.target_count)
        return self

    def __call__(self, done, total):
        count = self.target_count
        if total == 2 * count and total:  # a fix: every target checked first, then written
            phase, done = ("checking", done) if done < count else ("writing", done - count)
            step = f"{phase} target {min(done + 1, count)} of {count}"
        else:
            at = min(count, int(done * count / total) + 1) if total else count
            step = f"target {at} of {count}"
        self.text = f"{self.verb}: {step}{self.hint}"
        self.window_manager.progress_update(min(count, done if total == count else done * count / max(total, 1)))
        if self.workspace is not None:
            self.workspace.status_text_set(self.text)
        self._redraw()

    def _redraw(self):
        if bpy.app.background or self.window is None:
            return
        now = time.monotonic()
        # At most a fifth of the time drawing: a window with long curves can take a second to draw, and
        # a redraw per target would then cost more than the work (24 redraws for a 0.2 s analysis).
        if now - self._last_redraw < max(self.REDRAW_SECONDS, 4.0 * self._redraw_cost):
            return
        try:  # Blender's way to draw the window now, while the operator still runs
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
        except RuntimeError:
            pass
        self._last_redraw = time.monotonic()
        self._redraw_cost = self._last_redraw - now

    def __exit__(self, *_exc):
        self.window_manager.progress_end()
        if self.workspace is not None:
            self.workspace.status_text_set(None)
        return False
