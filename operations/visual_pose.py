"""What constraints, IK and drivers show, sampled through Blender, and the rotation keys that play it.

Used by ``visualbake``. Every sample sets the scene to a frame (``scene.frame_set``, sub-frames
included) and reads the poses in bulk: all pose bones of an armature with one
``pose.bones.foreach_get("matrix", ...)`` (armature space), each object's ``matrix_local`` (relative to
what it is parented to, ``matrix_parent_inverse`` included) and its delta rotation.

The local rotation to key is the one that, with the constraints gone, makes Blender show the same pose
(Blender's ``BKE_bone_parent_transform_calc_from_matrices`` and ``BKE_object_to_mat4``):

- a pose bone: ``pose = inherited @ offset @ basis``, where ``offset`` is its rest matrix relative to
  its parent's and ``inherited`` is its parent's pose matrix (scale and shear included) when it inherits
  rotation and scale fully; the parent's rest matrix (scaled by the parent's pose scale with
  ``inherit_scale`` FULL) when it does not inherit rotation (``use_inherit_rotation`` off); the parent's
  pose rotation for the other ``inherit_scale`` modes. Those modes differ only when the parent's pose
  scales unevenly or shears: such a bone is refused. So ``basis = (inherited @ offset)^-1 @ pose``.
- an object: ``matrix_world = parent @ matrix_parent_inverse @ basis``, ``matrix_local`` =
  ``matrix_parent_inverse @ basis``, and the basis rotation is ``delta @ rotation``; so ``rotation =
  delta^-1 @ rot(matrix_parent_inverse^-1 @ matrix_local)`` (``matrix_world`` without a parent).
  ``convert_space(to_space='LOCAL')`` is not that: for an object without a parent it is relative to
  the object's own basis rotation.

The basis may hold its own scale (kept out: only the rotation is keyed), never shear: a visual pose
whose basis columns are further from perpendicular than :data:`SHEAR_ALLOWANCE` is refused, as is a
mirrored one. Pose matrices are float32: composed through long chains they drift from orthonormal by
far less than that allowance, and the rotation is taken as the nearest one (the polar factor).

What Blender shows is also kept in a form that does not depend on that inverse (:func:`shown_rotations`):
each bone's pose rotation relative to its parent's where it inherits rotation, else its pose rotation;
each object's ``matrix_local`` rotation. The bake compares it with what Blender plays after the bake,
constraints muted, which checks the inverse itself.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from .. import rotmath
from .report import Code, Message

# Pose matrices are float32 (about 6e-8 relative error) and every constraint and parent in a chain
# composes them once more: 50 bones, each with a Copy Rotation (mix ADD) from the one before, drift their
# basis columns up to 3.7e-5 from perpendicular (rotmath's 1e-5 for a rotation would refuse them). Shear
# of this allowance (0.011 degrees) moves the nearest rotation by under 0.006 degrees, a sixteenth of the
# default tolerance, and what the keys play is measured afterwards anyway: beyond it, the pose really
# shears (or its parent scales unevenly where the bone's inheritance cannot follow).
SHEAR_ALLOWANCE = 2e-4

_FULL = "FULL"

#: :meth:`PoseSampler.rotations` reads a block of frames of about this many samples of targets at a time:
#: its pose matrices and their workings (some tens of 3x3 float64 matrices a sample) are a few tens of
#: megabytes at most, and a block is long enough that numpy's per-call cost stays small.
BLOCK_SAMPLES = 1 << 14


def rotation_parts(matrices):
    """The rotation of each 3x3 matrix and how far its columns are from perpendicular.

    Parameters
    ----------
    matrices : ndarray, shape (..., 3, 3)

    Returns
    -------
    rotations : ndarray, shape (..., 3, 3)
        The nearest orthogonal matrix (the polar factor) of the matrix with its columns normalised:
        exact for a rotation times a scale along its own axes (``R @ diag(s)`` gives R); the identity
        where the matrix is degenerate.
    shear : ndarray, shape (...)
        The largest cosine between two of its columns (inf where degenerate).
    mirrored : ndarray of bool, shape (...)
        Its determinant is not positive (or it is degenerate).
    """
    lengths = np.linalg.norm(matrices, axis=-2, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        columns = matrices / lengths
    gram = np.swapaxes(columns, -1, -2) @ columns
    shear = np.abs(gram - np.eye(3)).max(axis=(-2, -1))
    determinant = _determinant(columns)
    usable = np.isfinite(columns).all(axis=(-2, -1)) & (np.abs(determinant) > 1e-6)
    columns = np.where(usable[..., None, None], columns, np.eye(3))
    return _polar(columns), np.where(usable, shear, np.inf), ~usable | (determinant <= 0.0)


# Newton's iteration for the polar factor converges quadratically: from columns this close to
# perpendicular it is exact to float64 in 3 or 4 steps, from a strong shear in about 10.
_POLAR_STEPS = 30


def _polar(matrices):
    """The nearest orthogonal matrices of non-singular 3x3 matrices (X <- (X + X^-T) / 2)."""
    x = matrices
    for _ in range(_POLAR_STEPS):
        following = 0.5 * (x + np.swapaxes(inverse(x), -1, -2))
        change = np.abs(following - x).max(initial=0.0)
        x = following
        if change < 1e-14:
            break
    return x


def _determinant(m):
    return np.einsum("...i,...i->...", m[..., 0], np.cross(m[..., 1], m[..., 2]))


def inverse(m):
    """Inverses of 3x3 matrices (..., 3, 3) by their cofactors: for many small matrices far faster
    than numpy.linalg's loop over them."""
    rows = m[..., 0, :], m[..., 1, :], m[..., 2, :]
    cofactors = np.stack([np.cross(rows[1], rows[2]), np.cross(rows[2], rows[0]), np.cross(rows[0], rows[1])],
                         axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return cofactors / np.einsum("...i,...i->...", rows[0], cofactors[..., 0])[..., None, None]


def _uneven(matrices):
    """(...,) bool: the matrices scale their axes differently or shear (beyond the allowance)."""
    lengths = np.linalg.norm(matrices, axis=-2)
    spread = lengths.max(axis=-1) / lengths.min(axis=-1) - 1.0
    return (spread > SHEAR_ALLOWANCE) | (rotation_parts(matrices)[1] > SHEAR_ALLOWANCE)


class ArmatureBones:
    """The pose bones of one armature a bake reads: the chosen bones and their parents."""

    def __init__(self, owner, bone_names):
        bones = owner.pose.bones
        index = {bone.name: i for i, bone in enumerate(bones)}
        self.owner, self.count = owner, len(bones)
        self.chosen = np.array([index[name] for name in bone_names], dtype=np.int64)
        parent = np.array([index[bone.parent.name] if bone.parent is not None else -1 for bone in bones])
        self.parent = parent[self.chosen]  # (W,), -1 for a root
        self.read = np.union1d(self.chosen, self.parent[self.parent >= 0])  # bones whose matrices are kept
        rest = np.array([np.array(bone.bone.matrix_local)[:3, :3] for bone in bones])
        self.rest = rest
        self.inherits_rotation = np.array([bones[int(i)].bone.use_inherit_rotation for i in self.chosen])
        self.inherit_scale = [getattr(bones[int(i)].bone, "inherit_scale", _FULL) for i in self.chosen]
        self.buffer = np.empty(self.count * 16, dtype=np.float32)

    def read_now(self):
        """(R, 3, 3): the pose matrices (armature space) of the bones read, as Blender shows them now."""
        self.owner.pose.bones.foreach_get("matrix", self.buffer)
        # foreach_get gives each matrix column by column.
        matrices = self.buffer.reshape(self.count, 4, 4)[self.read, :3, :3]
        return np.swapaxes(matrices, -1, -2).astype(np.float64)

    def _of(self, poses, bones):
        return poses[:, np.searchsorted(self.read, bones)]

    def basis_matrices(self, poses):
        """The basis matrices (N, W, 3, 3) that would show `poses` (N, R, 3, 3) without constraints,
        and per chosen bone the reason it cannot be worked out (None where it can)."""
        own = self._of(poses, self.chosen)
        inherited = np.empty_like(own)
        problems = []
        for w, (bone, parent) in enumerate(zip(self.chosen, self.parent)):
            problems.append(None)
            if parent < 0:
                inherited[:, w] = self.rest[bone]
                continue
            offset = self.rest[parent].T @ self.rest[bone]
            parent_pose = poses[:, np.searchsorted(self.read, parent)]
            mode = self.inherit_scale[w]
            if mode != _FULL and _uneven(parent_pose).any():
                problems[w] = Message(Code.UNKEYABLE_POSE, f"it inherits its parent's scale as {mode} and its "
                                      "parent scales unevenly, which no rotation key can follow here: bake it "
                                      "with Object > Animation > Bake Action")
            if self.inherits_rotation[w]:
                parent_part = parent_pose if mode == _FULL else rotation_parts(parent_pose)[0]
            elif mode == _FULL:  # the parent's rest, scaled by its pose's scale (its column lengths)
                parent_part = self.rest[parent] * np.linalg.norm(parent_pose, axis=-2)[:, None, :]
            else:
                parent_part = np.broadcast_to(self.rest[parent], parent_pose.shape)
            inherited[:, w] = parent_part @ offset
        return inverse(inherited) @ own, problems

    def shown(self, poses):
        """(N, W, 3, 3): each chosen bone's pose rotation, relative to its parent's where it inherits it."""
        rotations = rotation_parts(poses)[0]
        own = self._of(rotations, self.chosen)
        relative = self.inherits_rotation & (self.parent >= 0)
        if relative.any():
            parents = self._of(rotations, self.parent[relative])
            own[:, relative] = np.swapaxes(parents, -1, -2) @ own[:, relative]
        return own


class ObjectPoses:
    """Objects a bake reads: their matrix_local (or matrix_world) and delta rotation at each sample."""

    def __init__(self, objects):
        self.objects = list(objects)

    def read_now(self):
        """(O, 2, 3, 3): per object the parent-relative matrix and the delta rotation matrix now."""
        result = np.empty((len(self.objects), 2, 3, 3))
        for j, obj in enumerate(self.objects):
            result[j, 0] = np.array(obj.matrix_local if obj.parent is not None else obj.matrix_world)[:3, :3]
            result[j, 1] = _delta_rotation(obj)
        return result

    def basis_matrices(self, samples):
        """(N, O, 3, 3): the rotation-and-scale part each object's basis would need, delta taken out."""
        local = samples[:, :, 0].copy()
        for j, obj in enumerate(self.objects):
            if obj.parent is not None:
                local[:, j] = inverse(np.array(obj.matrix_parent_inverse)[:3, :3]) @ local[:, j]
        return np.swapaxes(samples[:, :, 1], -1, -2) @ local

    @staticmethod
    def shown(samples):
        return rotation_parts(samples[:, :, 0])[0]


def _delta_rotation(obj):
    mode = obj.rotation_mode
    if mode == "QUATERNION":
        return rotmath.quaternion_to_matrix(np.array(obj.delta_rotation_quaternion))
    if mode == "AXIS_ANGLE":  # (Blender has no delta axis-angle property: none applies)
        return np.eye(3)
    return rotmath.euler_to_matrix(np.array(obj.delta_rotation_euler), mode)


def local_rotations(basis, frames):
    """Unit quaternions (N, T, 4) of basis matrices (N, T, 3, 3), and per target why not (None if fine):
    a basis that shears beyond the allowance or mirrors."""
    rotations, shear, mirrored = rotation_parts(basis)
    problems = []
    for t in range(basis.shape[1]):
        problem = None
        if mirrored[:, t].any():
            frame = frames[int(np.argmax(mirrored[:, t]))]
            problem = Message(Code.UNKEYABLE_POSE, f"its visual pose is mirrored (a negative scale) at frame "
                              f"{frame:g}, which no rotation key can show: bake it with Object > Animation > "
                              "Bake Action")
        elif (shear[:, t] > SHEAR_ALLOWANCE).any():
            worst = int(np.argmax(shear[:, t]))
            degrees = np.degrees(np.arcsin(min(1.0, float(shear[worst, t]))))
            problem = Message(Code.UNKEYABLE_POSE, f"its visual pose shears by {degrees:.2g}° at frame "
                              f"{frames[worst]:g} (its parents scale unevenly), which no rotation key can "
                              "show: bake it with Object > Animation > Bake Action")
        problems.append(problem)
    rotations = np.where(np.isfinite(rotations), rotations, np.eye(3))
    return rotmath.matrix_to_quaternion(rotations), problems


class PoseSampler:
    """Samples what a bake's targets (animio.RotationTarget, in columns) show, through Blender."""

    def __init__(self, targets, scene):
        self.scene, self.count = scene, len(targets)
        by_armature, object_columns, objects = {}, [], []
        for column, target in enumerate(targets):
            if target.is_bone:
                by_armature.setdefault(target.owner.name_full, (target.owner, []))[1].append((column, target.bone_name))
            else:
                object_columns.append(column)
                objects.append(target.owner)
        self.armatures = [(np.array([c for c, _ in wanted]), ArmatureBones(owner, [n for _, n in wanted]))
                          for owner, wanted in by_armature.values()]
        self.object_columns, self.objects = np.array(object_columns, dtype=np.int64), ObjectPoses(objects)

    def sample(self, frames):
        """Blender's poses at `frames` (N,): a list of arrays with the frame first (one per armature,
        then the objects'), for :meth:`local` and :meth:`shown`. The scene's frame is put back."""
        with self._frame_kept():
            return self._sampled(frames)

    def _sampled(self, frames):
        samples = [np.empty((len(frames), len(bones.read), 3, 3)) for _, bones in self.armatures]
        samples.append(np.empty((len(frames), len(self.objects.objects), 2, 3, 3)))
        for i, frame in enumerate(frames):
            whole = int(np.floor(frame))
            self.scene.frame_set(whole, subframe=float(frame - whole))
            for a, (_, bones) in enumerate(self.armatures):
                samples[a][i] = bones.read_now()
            if self.objects.objects:
                samples[-1][i] = self.objects.read_now()
        return samples

    @contextmanager
    def _frame_kept(self):
        previous = self.scene.frame_current, self.scene.frame_subframe
        try:
            yield
        finally:
            self.scene.frame_set(previous[0], subframe=previous[1])

    def rotations(self, frames, with_local=True):
        """What the targets show at `frames` (N,), sampled as :meth:`sample` does but a block of frames
        at a time (about :data:`BLOCK_SAMPLES` target samples), so that only one block's pose matrices
        and their workings are held whatever the rig and range: (the local rotations (N, T, 4) of
        :meth:`local`, None without `with_local`; float32 unit quaternions (N, T, 4) of what
        :meth:`shown` gives; per target the first block's reason it cannot be keyed, or None). The
        scene's frame is put back."""
        local = np.empty((len(frames), self.count, 4)) if with_local else None
        shown = np.empty((len(frames), self.count, 4), dtype=np.float32)
        problems = [None] * self.count
        size = max(1, BLOCK_SAMPLES // max(self.count, 1))
        with self._frame_kept():
            for start in range(0, len(frames), size):
                block = slice(start, start + size)
                samples = self._sampled(frames[block])
                if with_local:
                    local[block], found = self.local(frames[block], samples)
                    problems = [problem or later for problem, later in zip(problems, found)]
                shown[block] = rotmath.matrix_to_quaternion(self.shown(samples))
        return local, shown, problems

    @staticmethod
    def merged(frames, samples, more_frames, more_samples):
        """(frames, samples): two samplings as one, in frame order."""
        order = np.argsort(np.concatenate([frames, more_frames]), kind="stable")
        return (np.concatenate([frames, more_frames])[order],
                [np.concatenate([a, b])[order] for a, b in zip(samples, more_samples)])

    def local(self, frames, samples):
        """(N, T, 4) unit quaternions: the local rotation each target needs to show what it showed
        without constraints, and per target why it cannot be keyed (None where it can)."""
        basis = np.tile(np.eye(3), (len(frames), self.count, 1, 1))
        problems = [None] * self.count
        for (columns, bones), poses in zip(self.armatures, samples):
            basis[:, columns], inherit_problems = bones.basis_matrices(poses)
            for column, problem in zip(columns, inherit_problems):
                problems[column] = problem
        if len(self.object_columns):
            basis[:, self.object_columns] = self.objects.basis_matrices(samples[-1])
        q, pose_problems = local_rotations(basis, frames)
        return q, [first or second for first, second in zip(problems, pose_problems)]

    def shown(self, samples):
        """(N, T, 3, 3): what each target showed, in a form that needs none of :meth:`local`'s inverse."""
        result = np.tile(np.eye(3), (len(samples[0]), self.count, 1, 1))
        for (columns, bones), poses in zip(self.armatures, samples):
            result[:, columns] = bones.shown(poses)
        if len(self.object_columns):
            result[:, self.object_columns] = self.objects.shown(samples[-1])
        return result
