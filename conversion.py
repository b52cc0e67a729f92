"""Convert the rotation mode of animation without changing the motion.

The library function behind the ``rotation_doctor.convert_rotation_mode`` operator and the batch
front end. For each target the original rotation is evaluated densely (every frame and half frame of
its range, and every key), expressed in the new mode as one continuous track (no wraps, no branch or
sign flips, extra turns kept), and keyed:

- KEYS: at the original key frames, with their interpolation; quaternion targets also get a key
  wherever one interval turns by more than half a turn, which two quaternion keys cannot express;
- ADAPTIVE: those keys, then more keys where Blender's evaluation of the written curves strays from
  the original by more than the tolerance, until it stays within it at every sample;
- BAKE: every `step` frames over the range.

Then the written curves are evaluated at every sample again and compared with the original: the
worst angle and where it is, per target, is the fidelity report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

import numpy as np

from . import animio, keyplan, rotmath

METHODS = ("KEYS", "ADAPTIVE", "BAKE")
DEFAULT_TOLERANCE_DEG = 0.1
# Adaptive refinement adds at most one key per bad interval and pass; past this many passes the
# intervals still out of tolerance are keyed on every sample.
_MAX_REFINEMENT_PASSES = 12


@dataclass(frozen=True)
class ConversionOptions:
    """What to convert to and how.

    Attributes
    ----------
    target_mode : str
        One of rotmath.ROTATION_MODES.
    method : str
        'KEYS', 'ADAPTIVE' or 'BAKE'.
    tolerance_deg : float
        ADAPTIVE: the largest angle the result may differ from the original at any sample.
    step : int
        BAKE: frames between keys.
    frame_range : (float, float) or None
        BAKE: the frames to bake; None uses each target's own keyed range. KEYS and ADAPTIVE always
        convert the whole curves (one curve cannot be in two modes).
    """

    target_mode: str
    method: str = "ADAPTIVE"
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    step: int = 1
    frame_range: Optional[tuple] = None

    def validate(self):
        if self.target_mode not in rotmath.ROTATION_MODES:
            raise ValueError(f"unknown target mode {self.target_mode!r}; expected one of "
                             f"{', '.join(rotmath.ROTATION_MODES)}")
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; expected one of {', '.join(METHODS)}")
        if not self.tolerance_deg > 0:
            raise ValueError(f"the tolerance must be a positive number of degrees, got {self.tolerance_deg}")
        if int(self.step) != self.step or self.step < 1:
            raise ValueError(f"the bake step must be a whole number of frames >= 1, got {self.step}")
        if self.frame_range is not None and not self.frame_range[0] < self.frame_range[1]:
            raise ValueError(f"the frame range must start before it ends, got {tuple(self.frame_range)}")


@dataclass
class TargetResult:
    """What happened to one target.

    Attributes
    ----------
    label : str
        "Object" or "Armature / Bone".
    from_mode, to_mode : str
    status : str
        'CONVERTED' or 'SKIPPED'.
    reason : str
        Why a target was skipped.
    keys_before, keys_after : int
        Keyed frames of the rotation before and after (one count for all channels).
    worst_deviation_deg : float
        Largest angle between the original and the converted rotation over every sample.
    worst_frame : float or None
    worst_between_keys : bool
        The worst sample is not on a key of the result.
    worst_at_keys_deg : float
        Largest angle over the key frames of the result alone.
    """

    label: str
    from_mode: str
    to_mode: str
    status: str = "CONVERTED"
    reason: str = ""
    keys_before: int = 0
    keys_after: int = 0
    worst_deviation_deg: float = 0.0
    worst_frame: Optional[float] = None
    worst_between_keys: bool = False
    worst_at_keys_deg: float = 0.0
    frame_range: tuple = ()


@dataclass
class ConversionReport:
    """The outcome of one conversion run, for the operator's message, the panel and the batch report."""

    options: ConversionOptions
    results: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def converted(self) -> list:
        return [r for r in self.results if r.status == "CONVERTED"]

    @property
    def skipped(self) -> list:
        return [r for r in self.results if r.status == "SKIPPED"]

    @property
    def worst(self) -> Optional[TargetResult]:
        converted = self.converted
        return max(converted, key=lambda r: r.worst_deviation_deg) if converted else None

    def summary(self) -> str:
        """One line for the status bar."""
        converted = self.converted
        if not converted:
            reasons = "; ".join(f"{r.label}: {r.reason}" for r in self.skipped[:3])
            return "Nothing converted" + (f" ({reasons})" if reasons else "")
        worst = self.worst
        line = (f"Converted {len(converted)} target{'s' * (len(converted) != 1)} to "
                f"{self.options.target_mode} ({self.options.method.lower()}), "
                f"{sum(r.keys_after for r in converted)} keys; worst {worst.worst_deviation_deg:.3g}°")
        if worst.worst_frame is not None and worst.worst_deviation_deg > 0:
            line += f" at frame {worst.worst_frame:g} on {worst.label}"
            if worst.worst_between_keys and worst.worst_deviation_deg > 0.01:
                at_keys = max(r.worst_at_keys_deg for r in converted)
                line += f", between keys (at keys {at_keys:.2g}°)"
                if self.options.method == "KEYS":
                    line += ": use Adaptive or Bake for an exact result"
        if self.skipped:
            line += f"; skipped {len(self.skipped)}"
        return line


def _curve_identity(target):
    """Targets whose rotation curves are the same curves (a shared action and slot) share this."""
    container = animio.action_compat.channel_container(target.owner)
    return (None if container is None else container.as_pointer(), target.path_prefix)


def _problem(target, to_mode) -> Optional[str]:
    """Why `target` cannot be converted, in a sentence, or None."""
    info = animio.inspect_rotation(target)
    if not info.is_keyed:
        if info.animated_properties:
            return (f"its rotation mode is {info.mode} but only "
                    f"{', '.join(info.animated_properties)} is keyed: set the mode the curves were made for")
        return "no rotation keys"
    if info.mode == to_mode:
        return f"already {to_mode}"
    if not info.editable:
        return info.not_editable_reason or "its action cannot be edited"
    if not target.is_editable:
        return "it is linked from a library"
    if info.driven_channels:
        return "its rotation is driven by a driver (drivers override keys)"
    if info.nan_key_count:
        return f"{info.nan_key_count} of its keys are NaN"
    if info.channels_with_modifiers:
        return "its rotation curves have F-curve modifiers: apply or remove them first"
    return None


def _interpolation_at(target, mode, frames):
    """Per frame, the interpolation of the original key at or before it (first keyed channel).

    Returns an int32 array of ``animio.INTERPOLATION_VALUES``.
    """
    keys = animio.read_rotation_keys(target, mode, with_types=False)
    reference = next((channel for channel in keys.channels if channel is not None and channel.key_count),
                     None)
    bezier = animio.INTERPOLATION_VALUES["BEZIER"]
    if reference is None or reference.interpolation is None:
        return np.full(len(frames), bezier, dtype=np.int32)
    key_frames = reference.frames
    index = np.clip(np.searchsorted(key_frames, frames + 1e-4, side="right") - 1, 0, len(key_frames) - 1)
    return np.asarray(reference.interpolation, dtype=np.int32)[index]


def _bezier_channels(key_frames, values, left_slope, right_slope, interpolation):
    """One animio.CurveKeys per channel, with handles along the given slopes.

    Handles are ALIGNED where the curve is smooth and FREE where it has a kink (the slopes on the
    two sides differ), so that Blender keeps them as written.
    """
    handle_left, handle_right = keyplan.hermite_handles(key_frames, values, left_slope, right_slope)
    smooth = np.isclose(left_slope, right_slope, rtol=1e-3, atol=1e-6)
    handle_type = np.where(smooth, animio.HANDLE_TYPE_VALUES["ALIGNED"], animio.HANDLE_TYPE_VALUES["FREE"])
    return [animio.CurveKeys(co=np.column_stack([key_frames, values[:, channel]]),
                             handle_left=handle_left[:, channel], handle_right=handle_right[:, channel],
                             interpolation=interpolation, handle_left_type=handle_type[:, channel],
                             handle_right_type=handle_type[:, channel])
            for channel in range(values.shape[1])]


def _evaluated_quaternions(target, mode, frames):
    return rotmath.to_quaternion(animio.evaluate_rotation(target, frames, mode), mode)


def _reference_value(mode):
    """Where a continuous track starts: the Euler triple closest to zero, like ``to_euler()``."""
    return np.zeros(3) if mode in rotmath.EULER_ORDERS else None


def convert_target(target, options: ConversionOptions) -> TargetResult:
    """Convert one target's rotation animation; validation is the caller's (see convert_targets).

    Returns
    -------
    TargetResult
    """
    from_mode, to_mode = target.rotation_mode, options.target_mode
    keyed = animio.rotation_keyed_frames(target, from_mode)
    start, end = float(keyed[0]), float(keyed[-1])
    if options.method == "BAKE" and options.frame_range is not None:
        start, end = (float(frame) for frame in options.frame_range)
    if start == end:
        end = start + 1.0  # one key: a constant pose; sample a frame past it to have a range
    frames = keyplan.dense_frames(keyed, start, end)
    before = _evaluated_quaternions(target, from_mode, frames)
    track = rotmath.continuous_track(before, to_mode, _reference_value(to_mode))

    if options.method == "BAKE":
        key_index = keyplan.indices_of(frames, keyplan.bake_frames(start, end, options.step))
    else:
        key_index = keyplan.indices_of(frames, keyed)
        if to_mode == "QUATERNION":
            key_index = np.union1d(key_index, keyplan.split_long_turns(key_index, before))

    interpolation = _interpolation_at(target, from_mode, frames)
    if options.method == "BAKE":
        interpolation[:] = animio.INTERPOLATION_VALUES["BEZIER"]
    # The original's slopes at every sample, measured now: the source curves may be gone after the
    # first write. New keys get handles along those slopes, so that Blender's Bezier segments follow
    # the original motion instead of the shape auto handles would guess.
    offsets = keyplan.slope_offsets()
    around = _evaluated_quaternions(target, from_mode, (frames[None, :] + offsets[:, None]).ravel())
    around = rotmath.continuous_track(around.reshape(len(offsets), len(frames), 4), to_mode, track)
    left_slope, right_slope = keyplan.one_sided_slopes(around)

    def write(indices):
        animio.write_rotation_channels(target, to_mode, _bezier_channels(
            frames[indices], track[indices], left_slope[indices], right_slope[indices],
            interpolation[indices]), set_mode=True, remove_other_modes=True)
        return rotmath.angle_between(before, _evaluated_quaternions(target, to_mode, frames))

    deviation = write(key_index)
    if options.method == "ADAPTIVE":
        for _ in range(_MAX_REFINEMENT_PASSES):
            extra = keyplan.refinement(key_index, deviation, options.tolerance_deg)
            if len(extra) == 0:
                break
            key_index = np.union1d(key_index, extra)
            deviation = write(key_index)
        else:
            stubborn = keyplan.refinement(key_index, deviation, options.tolerance_deg)
            if len(stubborn):
                # Key every sample of the intervals that are still out: exact there by construction.
                interval = np.searchsorted(frames[key_index], frames, side="right") - 1
                bad_intervals = np.unique(interval[stubborn])
                key_index = np.union1d(key_index, np.flatnonzero(np.isin(interval, bad_intervals)))
                deviation = write(key_index)

    worst_deg, worst_frame = keyplan.worst_point(frames, deviation)
    worst_between = worst_frame is not None and not np.isin(np.argmax(deviation), key_index)
    return TargetResult(label=target.label, from_mode=from_mode, to_mode=to_mode,
                        keys_before=len(keyed), keys_after=len(key_index),
                        worst_deviation_deg=worst_deg, worst_frame=worst_frame,
                        worst_between_keys=bool(worst_between),
                        worst_at_keys_deg=float(deviation[key_index].max()), frame_range=(start, end))


def convert_targets(targets: Iterable, options: ConversionOptions,
                    progress: Optional[Callable[[int, int], None]] = None) -> ConversionReport:
    """Convert the rotation animation of many targets; the shared function of operator and batch.

    Every target is checked before the first one is written. Targets that cannot be converted are
    skipped with their reason in the report; targets whose curves are the same curves (an action
    shared by several objects without slots) are converted once and all get the new mode.

    Parameters
    ----------
    targets : iterable of animio.RotationTarget
    options : ConversionOptions
    progress : callable(done, total), optional

    Returns
    -------
    ConversionReport
    """
    options.validate()
    report = ConversionReport(options)
    to_convert, seen = [], {}
    for target in targets:
        problem = _problem(target, options.target_mode)
        if problem is not None:
            report.results.append(TargetResult(target.label, target.rotation_mode, options.target_mode,
                                               status="SKIPPED", reason=problem))
            if "driver" in problem:
                report.warnings.append(f"{target.label} skipped: {problem}")
            continue
        identity = _curve_identity(target)
        if identity in seen:
            seen[identity].append(target)
            continue
        seen[identity] = [target]
        to_convert.append(identity)

    for done, identity in enumerate(to_convert):
        if progress is not None:
            progress(done, len(to_convert))
        target, *sharers = seen[identity]
        try:
            report.results.append(convert_target(target, options))
        except animio.AnimIOError as error:  # checked before, so only a surprise gets here
            report.results.append(TargetResult(target.label, target.rotation_mode, options.target_mode,
                                               status="SKIPPED", reason=str(error)))
            continue
        for sharer in sharers:
            sharer.set_rotation_mode(options.target_mode)
            report.warnings.append(f"{sharer.label} shares its action with {target.label}: "
                                   "converted once, both now use the new mode")
    if progress is not None:
        progress(len(to_convert), len(to_convert))
    return report
