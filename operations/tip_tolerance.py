"""Simplify's tolerance at bone tips: a distance (centimetres in the scene) that no bone's head or tail may
move, at any time, through its whole chain, in place of an angle per bone.

Per armature whose bones are simplified (:class:`ArmatureTips`):

1. each edited bone gets an angle budget from its reach (``rotmath.chains.angle_budgets_deg``: the
   tolerance over the furthest head or tail below it, split among the edited bones of its longest
   chain), so that errors down a chain cannot add up past the tolerance; Simplify plans at those angles;
2. before anything is written, every bone's head and tail is posed at the samples (the edited bones'
   frames, every quarter frame at least) from what it plays: its rotation, location and scale
   (``animio.bone_chains``, ``rotmath.chains.head_and_tail_points``);
3. after the write, the same with the rotations now played: per sample and bone the distance its head or
   tail moved (the envelope: peaks between samples estimated); where a bone moved further than the
   tolerance, the edited bones above it are planned again tighter (Simplify's review), or put back.

Bones the plain chain cannot pose as Blender does (constraints, drivers, another inheritance, and the
bones below them), every bone of an armature whose NLA strips play, and objects keep the angle
tolerance, and a warning says so.
"""

from __future__ import annotations

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan
from ..rotmath import chains
from .report import Code, Message, plural

#: No bone is given a wider angle than this, whatever little it reaches.
BUDGET_CAP_DEG = 5.0
#: The tips are posed at every this fraction of a frame at least (and at the edited bones' own samples).
_SAMPLES_PER_FRAME = 4


class ArmatureTips:
    """The tip measurement of one armature's simplified bones.

    Parameters
    ----------
    owner : bpy.types.Object
    jobs : dict
        Bone name -> the job of each simplified bone (``source``, still attached, and ``frames``).
    tolerance_cm : float
    scene : bpy.types.Scene
    """

    def __init__(self, owner, jobs, tolerance_cm, scene):
        self.chains = animio.ArmatureChains(owner, scene)
        self.tolerance_cm = tolerance_cm
        index = self.chains.index
        self.measured = {name: job for name, job in jobs.items()
                         if not self.chains.plays_through_nla and index[name] not in self.chains.unmeasured}
        self.unmeasured = [job for name, job in jobs.items() if name not in self.measured]
        edited = np.zeros(len(index), dtype=bool)
        edited[[index[name] for name in self.measured]] = True
        self.budgets_deg = chains.angle_budgets_deg(tolerance_cm / self.chains.cm_per_unit, self.chains.parents,
                                                    self.chains.lengths, self.chains.rest, edited, BUDGET_CAP_DEG)
        self.frames = self.before = self.locations = self.scales = self.before_points = None
        if self.measured:
            self._pose_before()

    def budget_deg(self, name) -> float:
        return float(self.budgets_deg[self.chains.index[name]])

    def _pose_before(self):
        """Sample every bone's rotation, location and scale, and pose the heads and tails, as played now."""
        sampled = [job.frames for job in self.measured.values()]
        start = min(float(frames[0]) for frames in sampled)
        end = max(float(frames[-1]) for frames in sampled)
        self.frames = np.union1d(keyplan.dense_frames(np.zeros(0), start, end, _SAMPLES_PER_FRAME),
                                 np.concatenate(sampled))
        self.before = np.empty((len(self.frames), len(self.chains.names), 4))
        for i, name in enumerate(self.chains.names):
            job = self.measured.get(name)
            source = job.source if job is not None else animio.RotationSource(animio.RotationTarget(self.chains.owner, name))
            self.before[:, i] = rotmath.as_quaternions(source.evaluate(self.frames), source.mode)
        self.locations, self.scales = self.chains.locations_and_scales(self.frames)
        self.before_points = self._points(self.before)

    def _points(self, quaternions):
        return chains.head_and_tail_points(self.chains.rest, self.chains.parents, self.chains.lengths, quaternions,
                                           self.locations, self.scales)

    def drift_cm(self, written) -> np.ndarray:
        """(N, B): how far each bone's head or tail moved (cm) at each sample, the peaks between samples
        estimated, with the bones named in `written` playing their curves now and the others as before."""
        if not self.measured:
            return np.zeros((0, len(self.chains.names)))
        after = self.before.copy()
        for name in written:
            job = self.measured[name]
            source = animio.RotationSource(job.target)
            after[:, self.chains.index[name]] = rotmath.as_quaternions(source.evaluate(self.frames), source.mode)
        drift = chains.point_drift(self.before_points, self._points(after)) * self.chains.cm_per_unit
        drift[:, list(self.chains.unmeasured)] = 0.0  # (posed here otherwise than Blender poses them)
        return keyplan.deviation_envelope(self.frames, drift)

    def tightening(self, drift) -> dict:
        """Bone name -> the factor its angle budget needs (below 1) for the tips below it to hold the
        tolerance, from a :meth:`drift_cm`: every edited bone above (and at) a bone that moved too far."""
        worst = drift.max(axis=0) if len(drift) else np.zeros(len(self.chains.names))
        factors = {}
        for bone in np.nonzero(worst > self.tolerance_cm)[0]:
            factor = 0.9 * self.tolerance_cm / worst[bone]
            ancestor = int(bone)
            while ancestor >= 0:
                name = self.chains.names[ancestor]
                if name in self.measured:
                    factors[name] = min(factors.get(name, 1.0), factor)
                ancestor = int(self.chains.parents[ancestor])
        return factors

    def worst_of(self, drift) -> dict:
        """Bone name -> (worst cm its head or tail moved, frame or None), of the bones measured."""
        found = {}
        for name in self.measured:
            column = drift[:, self.chains.index[name]] if len(drift) else np.zeros(0)
            found[name] = keyplan.worst_point(self.frames if len(drift) else np.zeros(0), column)
        return found


def unmeasured_warning(tips, objects) -> list:
    """The warning that the tip tolerance did not apply to some targets (`tips`' unmeasured bones and the
    object targets `objects`), which kept the angle tolerance: a Message, or none."""
    reasons = []
    if objects:
        reasons.append(f"{', '.join(objects[:3])}{' and more' if len(objects) > 3 else ''} (objects: their "
                       "tolerance is the angle)")
    for armature in tips:
        if armature.chains.plays_through_nla and armature.unmeasured:
            reasons.append(f"the bones of {armature.chains.owner.name} (its NLA strips play)")
            continue
        for job in armature.unmeasured:
            index = armature.chains.index[job.target.bone_name]
            reasons.append(f"{job.target.label} ({armature.chains.unmeasured[index]})")
    if not reasons:
        return []
    count = len(objects) + sum(len(armature.unmeasured) for armature in tips)
    return [Message(Code.TIPS_NOT_MEASURED, f"Tip tolerance not measured for {plural(count, 'target')}, which kept "
                    f"the angle tolerance: {'; '.join(reasons[:3])}" + ("; ..." if len(reasons) > 3 else ""))]
