"""Clean Up: the one-click treatment of dense rotation animation (motion capture, baked rigs).

Three steps, or four, each the library function its own operator calls: fix quaternion sign flips
(``fixes.fix_quaternion_flips``) on the quaternion targets, the order-aware Euler filter
(``fixes.euler_filter``) on the Euler ones, when asked Smooth Rotations (``smooth.smooth_targets``, off
by default, on with a cutoff), then ``simplify.simplify_targets`` within the tolerance on all of them. A fix that does not apply to a target (the sign-flip fix to an Euler rotation) leaves it
out of its report (``fixes.APPLIES_TO``): not applicable is not a skip, so that a clean file has no
skips (``cleanup --strict`` passes it). Each step checks its targets before it writes (a target one step refuses, such as one with
a NaN key, is that step's skip), and the report keeps each step's own report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

from . import fixes, pipeline, simplify, smooth, takes
from .report import EditReport


@dataclass
class CleanupReport(EditReport):
    """The reports of the steps, in order: (name, report), "smooth" only when asked; a
    ``report.EditReport`` of all their results and warnings."""

    steps: list = field(default_factory=list)

    @property
    def results(self) -> list:
        return [result for _, report in self.steps for result in report.results]

    @property
    def warnings(self) -> list:
        return [warning for _, report in self.steps for warning in report.warnings]

    changed = property(lambda self: self.done, doc="The results of every step that changed a target.")
    takes_left_alone = property(lambda self: self.step("simplify").takes_left_alone,
                                doc="The takes the steps left alone (the same for each).")

    def step(self, name):
        return next(report for step_name, report in self.steps if step_name == name)

    def has_step(self, name) -> bool:
        return any(step_name == name for step_name, _ in self.steps)

    @property
    def skipped_targets(self) -> list:
        """The labels of the targets some step skipped, each once (a NaN key is every step's skip)."""
        return list(dict.fromkeys(result.label for result in self.skipped))

    def summary(self) -> str:
        """One line: what each step did."""
        flips, euler, reduced = (self.step(name) for name in ("flips", "euler", "simplify"))
        parts = []
        parts.append(f"{sum(r.problems_fixed for r in flips.fixed)} sign flips fixed" if flips.fixed
                     else "no sign flips")
        parts.append(f"{sum(r.problems_fixed for r in euler.fixed)} Euler discontinuities fixed" if euler.fixed
                     else "no Euler discontinuities")
        if self.has_step("smooth"):
            smoothed = self.step("smooth")
            parts.append(smoothed.summary() if smoothed.done else "nothing smoothed")
        parts.append(reduced.summary())
        return "Clean Up: " + "; ".join(parts)


@pipeline.edit_function  # (its steps are the pipeline's: it composes the fixes and simplify)
def clean_up(targets: Iterable, options: simplify.SimplifyOptions = simplify.SimplifyOptions(),
             progress: Optional[Callable[[int, int], None]] = None,
             smooth_options: Optional[smooth.SmoothOptions] = None) -> CleanupReport:
    """Fix sign flips, filter Euler discontinuities, smooth when asked, then simplify; see the module docstring.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
    options : SimplifyOptions
        The simplify step's tolerance and whether selected keys stay; ``all_takes``: every step on
        every take of the targets (``takes``), each take's rows its own.
    progress : callable(done, total), optional
        Called with the step's own progress, scaled into thirds (quarters with the smooth step).
    smooth_options : SmoothOptions, optional
        Smooth between the fixes and simplify (its keys every frame: simplify comes next); None: no
        smoothing. Validated before anything is written.

    Returns
    -------
    CleanupReport
    """
    options.validate()
    if smooth_options is not None:
        import bpy  # (the frame rate the filter is designed for: validated before the first step writes)

        scene = bpy.context.scene
        smooth_options.validate(smooth_options.frame_rate or scene.render.fps / scene.render.fps_base)
    targets = list(targets)

    count = max(len(targets), 1)
    steps = 3 if smooth_options is None else 4

    def part(index):  # a step's own progress, in its share of the whole (steps take fewer targets)
        if progress is None:
            return None
        return lambda done, total: progress(index * count + round(done * count / max(total, 1)), steps * count)

    def over_takes(run, step_targets):
        return takes.over_takes(run, step_targets, options.all_takes)

    # (each fix leaves out the targets it does not apply to)
    report = CleanupReport()
    report.steps.append(("flips", over_takes(lambda ts: fixes.fix_quaternion_flips(ts, progress=part(0)), targets)))
    report.steps.append(("euler", over_takes(lambda ts: fixes.euler_filter(ts, progress=part(1)), targets)))
    if smooth_options is not None:
        report.steps.append(("smooth", over_takes(lambda ts: smooth.smooth_targets(ts, smooth_options, progress=part(2)),
                                                  targets)))
    report.steps.append(("simplify", simplify.simplify_targets(targets, options, progress=part(steps - 1))))
    return report
