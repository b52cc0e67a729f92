"""One shape for what every operation reports, and the codes that decisions read instead of words.

- :class:`Status`: what an operation did with one target (done, unchanged, skipped);
- :class:`Code` and :class:`Message`: a sentence for the user (why a target was refused, a note, a
  warning) that carries what it is about as data, so that code decides on the code, never the wording;
- :class:`TargetOutcome`, :class:`EditOutcome`, :class:`KeyedOutcome`: a target's result, and for an
  edit its fidelity figures (the worst angle in degrees, where and when; keys before and after);
- :class:`Report`, :class:`EditReport`: a report's results by status, its worst and its one-line
  summary, built the same way for every operation; :class:`TargetsReport`, their lists as fields;
- the wording the summaries share (:func:`plural`, :func:`some_names`, :func:`degrees_up`).
"""

from __future__ import annotations

import copy
import enum
from dataclasses import KW_ONLY, dataclass, field
from typing import ClassVar, Optional

import numpy as np

from .identifiers import DEFAULT_TOLERANCE_DEG  # noqa: F401 (here for the operations that import it)


class Status(enum.Enum):
    """What an operation did with one target. The value is the word the command line writes, except
    for DONE, which each operation names with its own verb (``TargetOutcome.done_word``)."""

    DONE = "done"  # converted, fixed, re-baked, simplified, baked, analysed
    UNCHANGED = "unchanged"  # nothing to do (no sign flip to fix, every key needed)
    SKIPPED = "skipped"  # left alone: refused by the checks, or a write Blender refused (put back)


class Code(enum.Enum):
    """What a :class:`Message` is about."""

    OTHER = enum.auto()
    NOT_KEYED = enum.auto()  # no rotation keys (or only another mode's curves are keyed)
    ALREADY_IN_MODE = enum.auto()  # a conversion to the mode the target has
    NOT_EDITABLE = enum.auto()  # its action cannot be edited, or it is linked from a library
    DRIVEN = enum.auto()  # a driver overrides its rotation's keys
    BAD_KEYS = enum.auto()  # NaN, infinite, out of time order or repeated keys; keys over too many frames
    MODIFIERS = enum.auto()  # F-curve modifiers
    MUTED = enum.auto()  # muted rotation curves
    MODE_ANIMATED = enum.auto()  # an F-curve or driver animates its rotation_mode
    NLA = enum.auto()  # NLA strips animate or mix its rotation, or one of its NLA actions is refused
    SHARED_CURVES = enum.auto()  # others play its curves in a way the edit cannot keep
    SHARER_INCLUDED = enum.auto()  # a warning: another target plays the same curves and changes with it
    WIDENED = enum.auto()  # a warning: the re-bake's range was widened
    TURNS_KEPT = enum.auto()  # a warning: the original's own poses were kept to keep its extra turns
    EXTRAPOLATION = enum.auto()  # a warning: the motion outside the keys changed
    CONSTRAINT_LEFT = enum.auto()  # a warning: a constraint not baked still moves a baked bone
    UNKEYABLE_POSE = enum.auto()  # a visual pose no rotation key can show (shear, mirror, an inherit mode)
    TIPS_NOT_MEASURED = enum.auto()  # a warning: a tip tolerance could not be measured, the angle held instead
    TIPS_BEYOND = enum.auto()  # a warning: a bone's head or tail moved further than the tip tolerance


class Message(str):
    """A sentence for the user with what it is about as data: ``code`` (a :class:`Code`), ``label`` (the
    target the sentence is about and starts with, or None) and ``names`` (that target's (object name,
    bone name or None), or None): labels can collide (armature "Rig" with bone "A / B", armature "Rig / A"
    with bone "B"), so code tells targets apart by ``names``.

    It is a ``str``: wherever the sentence goes (the status bar, a tooltip, a table, JSON) it is the
    sentence, unchanged. Decisions read ``code`` and ``names``, never the words.
    """

    def __new__(cls, code: Code, text: str, label: Optional[str] = None, names: Optional[tuple] = None):
        message = super().__new__(cls, text)
        message.code, message.label, message.names = code, label, names
        return message

    @classmethod
    def about(cls, target, code: Code, text: str):
        """A sentence about `target` (an ``animio.RotationTarget``): its label and names."""
        return cls(code, text, target.label, target.names)

    def __reduce__(self):
        return Message, (self.code, str(self), self.label, self.names)

    def __repr__(self):
        return f"Message({self.code.name}, {str.__repr__(self)})"


@dataclass
class TargetOutcome:
    """What an operation did with one target.

    Attributes
    ----------
    label : str
        "Object" or "Armature / Bone", for people only: two targets may share one (armature "Rig" with
        bone "A / B", armature "Rig / A" with bone "B"), so code tells them apart by ``names``.
    status : Status
    reason : str
        Why the target was skipped or left unchanged (a :class:`Message` where it comes from the checks).
    object_name : str
        The object (the armature for a bone).
    bone_name : str or None
        The pose bone, None for the object itself.
    """

    label: str
    _: KW_ONLY
    status: Status = Status.DONE
    reason: str = ""
    object_name: str = ""
    bone_name: Optional[str] = None

    #: The operation's word for DONE, as the command line writes it ("converted").
    done_word: ClassVar[str] = "done"

    @classmethod
    def of(cls, target, *args, **kwargs):
        """The outcome for `target` (an ``animio.RotationTarget``): its label and names, then `args`."""
        return cls(target.label, *args, object_name=target.owner.name, bone_name=target.bone_name, **kwargs)

    @property
    def names(self) -> tuple:
        """(object name, bone name or None): which target this is about, unlike the label unique."""
        return self.object_name, self.bone_name

    @property
    def status_word(self) -> str:
        """The status as the command line's table and JSON write it: "converted", "unchanged", "skipped"."""
        return self.done_word if self.status is Status.DONE else self.status.value

    def skip(self, reason):
        self.status, self.reason = Status.SKIPPED, reason

    def leave_unchanged(self, reason):
        self.status, self.reason = Status.UNCHANGED, reason


@dataclass
class EditOutcome(TargetOutcome):
    """What an edit did to one target, with its fidelity figures.

    Attributes
    ----------
    worst_deviation_deg : float
        Largest angle between the rotation before and after (or the path asked for), measured; each
        operation says over which frames.
    worst_frame : float or None
        Where it is.
    keys_before, keys_after : int or None
        Keyed frames of the rotation before and after (one count for all channels); None where the
        operation does not count them.
    action : str or None
        The take edited, when it is not the target's active action (one of its NLA strips' actions or
        an unused take made for it); None: the active action.
    shares_with : str or None
        For a target that plays the same curves as another one (a shared action), changed with it:
        that one's label. Its figures are measured on what it plays itself.
    shares_with_names : tuple or None
        That one's ``names``.
    """

    _: KW_ONLY
    keys_before: Optional[int] = None
    keys_after: Optional[int] = None
    worst_deviation_deg: float = 0.0
    worst_frame: Optional[float] = None
    action: Optional[str] = None
    shares_with: Optional[str] = None
    shares_with_names: Optional[tuple] = None

    def shares_curves_of(self, first) -> None:
        """Say that this target plays the curves of `first` (another outcome), changed with them."""
        self.shares_with, self.shares_with_names = first.label, first.names

    def where(self, label=None) -> str:
        """" at frame 12 on Rig / Bone" (`label` in place of the target's), "" where no frame moved."""
        return at_frame_on(self.worst_deviation_deg, self.worst_frame, self.label if label is None else label)


@dataclass
class KeyedOutcome(EditOutcome):
    """What an edit that rewrites a target's keys in its own mode did to it (re-bake, simplify, the
    visual bake): an :class:`EditOutcome` with the target's rotation mode, and the keys after counted."""

    mode: str = ""
    _: KW_ONLY
    keys_after: int = 0


@dataclass(frozen=True)
class TakeLeftAlone:
    """A take (an action) that an operation did not touch although it holds rotation curves, and why:
    the other takes of its targets when asked for the active actions only, an FBX file's takes made for
    objects deleted since, an unused action that could be the take of several objects.

    Attributes
    ----------
    action : str
        The action's name.
    reason : str
        Why, in words that say what to do (the same for every take left alone for the same cause).
    """

    action: str
    reason: str


def takes_left_alone_in_short(takes) -> str:
    """ "13 other takes left alone: turn on All Takes (--all-actions)", each reason once; "" for none."""
    by_reason = {}
    for take in takes:
        by_reason.setdefault(take.reason, []).append(take.action)
    return "; ".join(f"{plural(len(actions), 'take')} left alone ({reason})" for reason, actions in by_reason.items())


class Report:
    """What every report has: ``results`` (a :class:`TargetOutcome` per target), ``warnings`` (each a
    :class:`Message`: the command line groups them by label and leaves out some by code), the results
    by status, the takes it left alone (``takes_left_alone``, :class:`TakeLeftAlone`'s) and the summary
    line.

    A report names what it did (``nothing_done``: "Nothing converted") and says it in
    :meth:`done_summary`; :meth:`nothing_to_do_summary` speaks for targets that needed nothing.
    """

    nothing_done: ClassVar[str] = "Nothing done"
    takes_left_alone: tuple = ()

    def of_status(self, status: Status) -> list:
        return [result for result in self.results if result.status is status]

    done = property(lambda self: self.of_status(Status.DONE), doc="The results of the targets it changed.")
    unchanged = property(lambda self: self.of_status(Status.UNCHANGED), doc="The results with nothing to do.")
    skipped = property(lambda self: self.of_status(Status.SKIPPED), doc="The results of the targets left alone.")

    def done_summary(self, done) -> str:
        raise NotImplementedError

    def nothing_to_do_summary(self, unchanged) -> Optional[str]:
        """The summary's start when nothing was done and these targets needed nothing; None: say why
        nothing was done instead."""
        return None

    def summary(self) -> str:
        """One line for the status bar: what was done (or why nothing was), then how many were skipped."""
        done, unchanged = self.done, self.unchanged
        line = self.done_summary(done) if done else self.nothing_to_do_summary(unchanged) if unchanged else None
        if line is None:
            reasons = reasons_in_short([r for r in self.results if r.status is not Status.DONE])
            return self.with_takes(self.nothing_done + (f" ({reasons})" if reasons else ""))
        return self.with_skipped(line)

    def with_skipped(self, line) -> str:
        """`line`, then how many targets were skipped and which takes were left alone."""
        skipped = self.skipped
        return self.with_takes(line + (f"; skipped {len(skipped)}" if skipped else ""))

    def with_takes(self, line) -> str:
        """`line`, then how many takes were left alone and why."""
        takes = takes_left_alone_in_short(self.takes_left_alone)
        return line + (f"; {takes}" if takes else "")


class EditReport(Report):
    """A report of an edit: its results are :class:`EditOutcome`'s."""

    @property
    def worst(self) -> Optional[EditOutcome]:
        """The changed target whose rotation moved the most, or None."""
        return max(self.done, key=lambda r: r.worst_deviation_deg, default=None)

    @property
    def in_betweens_moved(self) -> bool:
        """Whether the worst is between keys where the operation keeps only the keys (say so, with the
        way to an exact result)."""
        return False


@dataclass
class TargetsReport(Report):
    """A report as the operations keep it: its results and warnings as lists (Clean Up's are its steps')."""

    _: KW_ONLY
    results: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    takes_left_alone: list = field(default_factory=list)


def sharer_outcomes(first, sharers) -> list:
    """Per target in `sharers` (that play `first`'s curves and changed with them) a copy of `first`'s
    outcome under its own label, ``shares_with`` `first`; each operation then puts in its own figures."""
    outcomes = []
    for sharer in sharers:
        outcome = copy.copy(first)
        outcome.label, outcome.object_name, outcome.bone_name = sharer.label, sharer.owner.name, sharer.bone_name
        outcome.shares_curves_of(first)
        outcomes.append(outcome)
    return outcomes


def at_frame_on(degrees, frame, label) -> str:
    """" at frame 12 on Rig / Bone" for a worst of `degrees` at `frame`, "" where nothing moved."""
    if frame is None or not degrees > 0:
        return ""
    return f" at frame {frame:g} on {label}"


def plural(count, singular, plural_form=None):
    """'1 key', '3 keys', '2 Euler discontinuities'."""
    return f"{count} {singular if count == 1 else (plural_form or singular + 's')}"


def reasons_in_short(results, limit=3) -> str:
    """Why these targets were left alone, each reason once: "A: reason" for a reason of one target,
    "reason: 31 targets" for one that many share (a rig in Euler angles asked to fix quaternion flips)."""
    by_reason = {}
    for result in results:
        if result.reason:
            by_reason.setdefault(str(result.reason), []).append(result.label)
    parts = [f"{labels[0]}: {reason}" if len(labels) == 1 else f"{reason}: {plural(len(labels), 'target')}"
             for reason, labels in list(by_reason.items())[:limit]]
    more = len(by_reason) - limit
    return "; ".join(parts) + (f"; {plural(more, 'other reason')}" if more > 0 else "")


def some_names(results, limit=3):
    """The labels of the first few results, 'and N more' for the rest."""
    names = [result.label for result in results[:limit]]
    more = len(results) - limit
    return ", ".join(names) + (f" and {more} more" if more > 0 else "")


def degrees_up(value, digits=3) -> str:
    """An angle for a message, rounded up (never below the value) to `digits` significant digits."""
    if not value > 0 or not np.isfinite(value):
        return f"{value:g}"
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return f"{np.ceil(value / scale - 1e-9) * scale:.{digits}g}"
