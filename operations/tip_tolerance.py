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

Bake Visual's (:class:`BakeTips`) gives its baked bones the same budgets and measures every head and tail as
Blender shows them (:class:`ShownTips`: ``frame_set``, the pose bones' heads and tails through the armature's
world matrix at each frame), since what it bakes is what constraints show.

Bones the plain chain cannot pose as Blender does (constraints, drivers, another inheritance, and the
bones below them), every bone of an armature whose NLA strips play, and objects keep the angle
tolerance, and a warning says so.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan
from ..rotmath import chains
from .report import Code, Message, at_frame_on, plural

#: No bone is given a wider angle than this, whatever little it reaches.
BUDGET_CAP_DEG = 5.0
#: The tips are posed at every this fraction of a frame at least (and at the edited bones' own samples).
SAMPLES_PER_FRAME = 4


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
        self.tolerance_cm, self.scene = tolerance_cm, scene
        index = self.chains.index
        self.measured = {name: job for name, job in jobs.items()
                         if not self.chains.plays_through_nla and index[name] not in self.chains.unmeasured}
        self.unmeasured = [job for name, job in jobs.items() if name not in self.measured]
        self.frames = self.before = self.locations = self.scales = self.before_points = self.world = None
        if self.measured:
            self._pose_before()
        self.budgets_deg = budgets_deg(self.chains, self.measured, tolerance_cm)

    def budget_deg(self, name) -> float:
        return float(self.budgets_deg[self.chains.index[name]])

    def _pose_before(self):
        """Sample every bone's rotation, location and scale, and pose the heads and tails, as played now."""
        sampled = [job.frames for job in self.measured.values()]
        start = min(float(frames[0]) for frames in sampled)
        end = max(float(frames[-1]) for frames in sampled)
        self.frames = np.union1d(keyplan.dense_frames(np.zeros(0), start, end, SAMPLES_PER_FRAME),
                                 np.concatenate(sampled))
        self.before = np.empty((len(self.frames), len(self.chains.names), 4))
        for i, name in enumerate(self.chains.names):
            job = self.measured.get(name)
            source = job.source if job is not None else animio.RotationSource(animio.RotationTarget(self.chains.owner, name))
            self.before[:, i] = rotmath.as_quaternions(source.evaluate(self.frames), source.mode)
        self.locations, self.scales = self.chains.locations_and_scales(self.frames)
        if self.chains.scale_animated:  # followed frame by frame; the budgets from its largest
            self.world = self.chains.world_linear(self.frames, self.scene)
            self.chains.cm_per_unit = 100.0 * self.scene.unit_settings.scale_length * float(
                np.linalg.norm(self.world, axis=-2).max())
        self.before_points = self._points(self.before)

    def _points(self, quaternions):
        """(N, B, 2, 3): the heads and tails in scene cm (oriented as the armature where its scale is still)."""
        points = chains.head_and_tail_points(self.chains.rest, self.chains.parents, self.chains.lengths,
                                             quaternions, self.locations, self.scales)
        if self.world is None:
            return points * self.chains.cm_per_unit
        return np.einsum("nij,nbkj->nbki", self.world, points) * (100.0 * self.scene.unit_settings.scale_length)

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
        drift = chains.point_drift(self.before_points, self._points(after))
        drift[:, list(self.chains.unmeasured)] = 0.0  # (posed here otherwise than Blender poses them)
        return keyplan.deviation_envelope(self.frames, drift)

    def tightening(self, drift) -> dict:
        """Bone name -> the factor its angle budget needs (below 1) for the tips below it to hold the
        tolerance, from a :meth:`drift_cm`: every edited bone above (and at) a bone that moved too far."""
        return tightening_above(self.chains, drift, self.tolerance_cm, self.measured)

    def worst_of(self, drift) -> dict:
        """Bone name -> (worst cm its head or tail moved, frame or None), of the bones measured."""
        found = {}
        for name in self.measured:
            column = drift[:, self.chains.index[name]] if len(drift) else np.zeros(0)
            found[name] = keyplan.worst_point(self.frames if len(drift) else np.zeros(0), column)
        return found


class JobsTips:
    """An edit's tip tolerance over the jobs of several armatures (an :class:`ArmatureTips` each): each bone's
    budget, the drift of every head and tail once some are written, the factors that tighten the bones above
    one that moved too far, and the figures of the report.

    Parameters
    ----------
    jobs : list
        The edit's jobs (``target``, ``source`` still attached, ``frames``); objects keep the angle.
    tolerance_cm : float
    scene : bpy.types.Scene
    """

    def __init__(self, jobs, tolerance_cm, scene):
        by_owner = {}
        for job in jobs:
            if job.target.is_bone:
                by_owner.setdefault(job.target.owner, {})[job.target.bone_name] = job
        self.armatures = [ArmatureTips(owner, bone_jobs, tolerance_cm, scene) for owner, bone_jobs in by_owner.items()]
        self.warnings = unmeasured_warning(self.armatures, [job.target.label for job in jobs if not job.target.is_bone])
        self.drifts = [np.zeros((0, len(tips.chains.names))) for tips in self.armatures]

    def budgets(self) -> list:
        """(job, its angle budget in degrees) of every bone measured at its tips."""
        return [(job, tips.budget_deg(name)) for tips in self.armatures for name, job in tips.measured.items()]

    def measure(self, written) -> dict:
        """id(job) -> the factor its budget needs (below 1), with the jobs whose id is in `written` playing
        their curves now (the others as before); the drifts kept for :meth:`figures` and :meth:`over`."""
        factors = {}
        for i, tips in enumerate(self.armatures):
            self.drifts[i] = tips.drift_cm([name for name, job in tips.measured.items() if id(job) in written])
            for name, factor in tips.tightening(self.drifts[i]).items():
                factors[id(tips.measured[name])] = factor
        return factors

    def over(self) -> list:
        """(job, worst cm, frame) of each measured bone whose head or tail is beyond the tolerance now."""
        found = []
        for tips, drift in zip(self.armatures, self.drifts):
            for name, (cm, frame) in tips.worst_of(drift).items():
                if cm > tips.tolerance_cm:
                    found.append((tips.measured[name], cm, frame))
        return found

    def figures(self, report, result_of) -> None:
        """Each measured bone's worst tip drift in its result (``result_of(job)``), the worst in `report`."""
        report.warnings.extend(self.warnings)
        for tips, drift in zip(self.armatures, self.drifts):
            for name, (cm, frame) in tips.worst_of(drift).items():
                result = result_of(tips.measured[name])
                result.worst_tip_cm, result.worst_tip_frame = cm, frame
            if drift.size and (report.worst_tip_cm is None or drift.max() > report.worst_tip_cm):
                sample, bone = np.unravel_index(int(np.argmax(drift)), drift.shape)
                report.worst_tip_cm, report.worst_tip_frame = float(drift[sample, bone]), float(tips.frames[sample])
                report.worst_tip_label = f"{tips.chains.owner.name} / {tips.chains.names[bone]}"


def budgets_deg(armature, edited, tolerance_cm) -> np.ndarray:
    """(B,): each bone's angle budget (degrees) for a tip tolerance of `tolerance_cm` on `armature` (an
    ``animio.ArmatureChains``) whose bones named in `edited` change (``rotmath.chains.angle_budgets_deg``)."""
    counted = np.zeros(len(armature.names), dtype=bool)
    counted[[armature.index[name] for name in edited]] = True
    return chains.angle_budgets_deg(tolerance_cm / armature.cm_per_unit, armature.parents, armature.lengths,
                                    armature.rest, counted, BUDGET_CAP_DEG)


def tightening_above(armature, drift, tolerance_cm, edited) -> dict:
    """Bone name -> the factor its angle budget needs (below 1), of the bones named in `edited` above (and
    at) each bone of `armature` whose head or tail moved further than `tolerance_cm` in `drift` (N, B)."""
    worst = drift.max(axis=0) if len(drift) else np.zeros(len(armature.names))
    factors = {}
    for bone in np.nonzero(worst > tolerance_cm)[0]:
        factor = 0.9 * tolerance_cm / worst[bone]
        ancestor = int(bone)
        while ancestor >= 0:
            name = armature.names[ancestor]
            if name in edited:
                factors[name] = min(factors.get(name, 1.0), factor)
            ancestor = int(armature.parents[ancestor])
    return factors


def tips_summary(worst_tip_cm, worst_tip_frame, worst_tip_label, tolerance_cm, word="tolerance") -> str:
    """"; tips moved at most 0.08 cm at frame 12 on Rig / Bone (tolerance 0.1 cm)": a report's tip figure."""
    return (f"; tips moved at most {worst_tip_cm:.3g} cm{at_frame_on(worst_tip_cm, worst_tip_frame, worst_tip_label)}"
            f" ({word} {tolerance_cm:g} cm)")


class ShownTips:
    """Every bone's head and tail of some armatures as Blender shows them (``frame_set``, then
    ``PoseBone.head`` / ``tail``), in scene centimetres: each armature's world matrix at each frame applied
    (an animated object scale followed) and the scene's unit scale.

    Parameters
    ----------
    owners : list of bpy.types.Object
        Armature objects.
    scene : bpy.types.Scene
    """

    def __init__(self, owners, scene):
        self.owners, self.scene = list(owners), scene
        self.cm_per_unit = 100.0 * scene.unit_settings.scale_length
        self.buffers = [np.empty(len(owner.pose.bones) * 3, dtype=np.float32) for owner in self.owners]

    def sample(self, frames) -> list:
        """Per armature, (N, B, 2, 3): its heads ([..., 0, :]) and tails at `frames` in scene cm, world space.
        The scene's frame is put back."""
        found = [np.empty((len(frames), len(owner.pose.bones), 2, 3)) for owner in self.owners]
        previous = self.scene.frame_current, self.scene.frame_subframe
        try:
            for i, frame in enumerate(frames):
                whole = int(np.floor(frame))
                self.scene.frame_set(whole, subframe=float(frame - whole))
                for owner, buffer, points in zip(self.owners, self.buffers, found):
                    world = np.array(owner.matrix_world)
                    for end, name in enumerate(("head", "tail")):
                        owner.pose.bones.foreach_get(name, buffer)
                        points[i, :, end] = buffer.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3]
        finally:
            self.scene.frame_set(previous[0], subframe=previous[1])
        return [points * self.cm_per_unit for points in found]


class BakeTips:
    """A visual bake's tolerance at bone tips: each baked bone's angle budget (:func:`budgets_deg`), and every
    head and tail of the baked bones' armatures as Blender shows them before the bake and plays them after
    it (:class:`ShownTips`, so constraints on bones not baked, and an animated object scale, are measured as
    they act), at the bake's samples and every quarter frame at least.

    Parameters
    ----------
    targets : list of animio.RotationTarget
        The targets baked; objects keep the angle tolerance.
    tolerance_cm : float
    scene : bpy.types.Scene
    """

    def __init__(self, targets, tolerance_cm, scene):
        baked = {}
        for target in targets:
            if target.is_bone:
                baked.setdefault(target.owner, set()).add(target.bone_name)
        self.armatures = [animio.ArmatureChains(owner, scene) for owner in baked]
        self.baked = [baked[armature.owner] for armature in self.armatures]
        self.tolerance_cm = tolerance_cm
        self.budgets = {}  # (owner, bone name) -> degrees
        for armature, names in zip(self.armatures, self.baked):
            budgets = budgets_deg(armature, names, tolerance_cm)
            self.budgets.update({(armature.owner, name): float(budgets[armature.index[name]]) for name in names})
        self.shown = ShownTips([armature.owner for armature in self.armatures], scene)
        self.objects = [target.label for target in targets if not target.is_bone]
        self.frames = self.before = None

    def budget_deg(self, target) -> Optional[float]:
        """The angle budget of a baked bone, None for an object (its tolerance is the angle)."""
        return self.budgets.get((target.owner, target.bone_name)) if target.is_bone else None

    def sample_before(self, frames, start, end) -> None:
        """Every head and tail as Blender shows them now, at `frames` and every quarter frame of [start, end]."""
        self.frames = np.union1d(keyplan.dense_frames(np.zeros(0), start, end, SAMPLES_PER_FRAME), frames)
        self.before = self.shown.sample(self.frames)

    def drift_cm(self) -> list:
        """Per armature, (N, B): how far each head or tail is now from where it was shown before (cm), the
        peaks between samples estimated."""
        return [keyplan.deviation_envelope(self.frames, chains.point_drift(before, after))
                for before, after in zip(self.before, self.shown.sample(self.frames))]

    def tightening(self, drifts) -> dict:
        """(owner, bone name) -> the factor its budget needs (below 1), of the baked bones above a head or tail
        that moved too far."""
        return {(armature.owner, name): factor for armature, names, drift in zip(self.armatures, self.baked, drifts)
                for name, factor in tightening_above(armature, drift, self.tolerance_cm, names).items()}

    def worst_of(self, drifts, target) -> tuple:
        """(worst cm the head or tail of a baked bone moved, frame or None); (None, None) for an object."""
        for armature, drift in zip(self.armatures, drifts):
            if target.is_bone and armature.owner == target.owner:
                return keyplan.worst_point(self.frames, drift[:, armature.index[target.bone_name]])
        return None, None

    def worst(self, drifts) -> tuple:
        """(cm, frame, "Rig / Bone") of the head or tail of any bone that moved furthest; Nones without bones."""
        found = (None, None, None)
        for armature, drift in zip(self.armatures, drifts):
            if drift.size and (found[0] is None or drift.max() > found[0]):
                sample, bone = np.unravel_index(int(np.argmax(drift)), drift.shape)
                found = (float(drift[sample, bone]), float(self.frames[sample]),
                         f"{armature.owner.name} / {armature.names[bone]}")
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
