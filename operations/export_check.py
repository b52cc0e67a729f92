# SPDX-License-Identifier: GPL-3.0-or-later
"""Export Check: what a glTF runtime will play of each take, against what Blender plays.

Blender's own glTF exporter runs in-process with the user's settings (``animio.gltf_export``), its
rotation samplers are read back and played as the glTF specification and three.js do
(``curvemath.gltf_sampler``), and each animated node is compared, in the exporter's space, with what
Blender plays of the take: an object's rotation relative to its parent, a bone's joint rotation (rest
included, ``rotmath.from_blender_joint_quaternion``). Blender is sampled at every quarter frame of the
take and of the clip, at every exported key, and more finely where its motion turns fast
(``keyplan.refined_frames``); the worst of ``keyplan.deviation_envelope`` is reported with its frame and
a cause, and what to do about it. Takes the export leaves out are listed with the reason.

This is a check: it changes nothing in the file (the takes it plays are assigned for a while and put back).
"""

from __future__ import annotations

import fnmatch
from dataclasses import KW_ONLY, dataclass, field
from typing import ClassVar, Optional

import bpy
import numpy as np

from .. import animio, rotmath
from ..animio import action_compat, gltf_export
from ..animio.reading import inspect_rotation
from ..animio.targets import RotationTarget, object_and_bone_targets
from ..curvemath import gltf_sampler, keyplan
from . import checks
from .report import DEFAULT_TOLERANCE_DEG, Code, EditOutcome, EditReport, Message, degrees_up, plural

SAMPLES_PER_FRAME = 4  # every quarter frame, as every test of a motion samples
# Joints played from their curves (``_BlenderPlays``) are compared with Blender's own evaluation at every
# this many samples first, and must agree within this many degrees (float32 pose matrices: about 1e-5).
VERIFY_EVERY = 16
VERIFIED_WITHIN_DEG = 1e-3
# Joints played from their curves are compared a chunk of at most this many samples (frames times joints)
# at a time: what a chunk's comparison holds (some hundreds of bytes a sample) stays some tens of megabytes.
CHUNK_SAMPLES = 1 << 14

# Causes of a take's worst deviation on one target.
BETWEEN_SAMPLES, AT_KEYS, CLIP_RANGE, STEP_TIMING, EXPORTER_CONVERSION = (
    "between samples", "at keys", "clip range", "STEP timing", "exporter conversion")

ADVICE = {
    BETWEEN_SAMPLES: "Blender's path between the exported keys is not the runtime's (shortest-path slerp, or "
                     "the glTF cubic spline): fix sign flips, re-bake with SLERP, or key it more densely",
    AT_KEYS: "the exported keys are not Blender's pose at their own frames: check constraints and drivers "
             "the exporter does not sample, and report it to the exporter",
    CLIP_RANGE: "the exported clip does not cover the take's frames (the exporter cuts a take at whole frames "
                "of its range, and a runtime plays a clip from time 0 on): move the first and last keys onto whole "
                "frames, at frame 0 or later",
    STEP_TIMING: "a CONSTANT key switches later in the runtime (glTF stores its time as a 32-bit float): "
                 "put CONSTANT keys on whole frames or export sampled",
    EXPORTER_CONVERSION: "the exporter converted these keys to other rotations (non-XYZ Euler as XYZ, "
                         "axis-angle, turns of 180 degrees or more between keys, quaternion signs made w >= 0 "
                         "key by key): convert the take to sign-continuous quaternions, or export sampled",
}


@dataclass
class ExportCheckOptions:
    """settings: 'default', 'unsampled', a JSON file of exporter properties, or a dict of them;
    bones: an fnmatch pattern of the bones to check (None: all)."""

    settings: object = "default"
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    bones: Optional[str] = None


@dataclass
class TargetCheck(EditOutcome):
    """One target of one take: the worst angle between what the runtime and Blender play, where, and why."""

    _: KW_ONLY
    take: str = ""
    cause: Optional[str] = None  # None: within the tolerance
    advice: str = ""
    interpolation: str = ""
    frames_checked: int = 0
    beyond: list = field(default_factory=list)  # (first, last frame) of each stretch beyond the tolerance

    done_word: ClassVar[str] = "checked"


@dataclass
class TakeCheck:
    """One take of one owner: exported or not (with the reason), and its targets' checks.

    ``name`` is the exported animation's name (the action's where it is not exported), ``action`` the
    action's."""

    name: str
    owner: str
    exported: bool
    reason: str = ""
    action: str = ""
    frame_range: Optional[tuple] = None
    results: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def worst(self) -> Optional[TargetCheck]:
        return max(self.results, key=lambda r: r.worst_deviation_deg, default=None)


@dataclass
class ExportCheckReport(EditReport):
    """Every take checked (``takes``), their targets' checks as ``results``, and the tolerance."""

    _: KW_ONLY
    takes: list = field(default_factory=list)
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    settings: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    nothing_done: ClassVar[str] = "Nothing checked"

    @property
    def results(self) -> list:
        return [result for take in self.takes for result in take.results]

    @property
    def beyond_tolerance(self) -> list:
        """The checks of exported takes whose runtime plays further from Blender than the tolerance."""
        return [r for r in self.results if r.worst_deviation_deg > self.tolerance_deg]

    @property
    def dropped(self) -> list:
        return [take for take in self.takes if not take.exported]

    def done_summary(self, done) -> str:
        exported = [take for take in self.takes if take.exported]
        line = f"Checked {plural(len(exported), 'exported take')}"
        worst, beyond = self.worst, self.beyond_tolerance
        if worst is not None:
            line += (f": worst {degrees_up(worst.worst_deviation_deg)} degrees{worst.where()} in "
                     f"'{worst.take}' ({worst.cause or 'within the tolerance'})")
        if beyond:
            line += f"; {plural(len(beyond), 'target')} beyond {self.tolerance_deg:g} degrees"
        if self.dropped:
            line += f"; {plural(len(self.dropped), 'take')} not exported"
        return line


def check_export(objects, options: Optional[ExportCheckOptions] = None) -> ExportCheckReport:
    """Export the scene with Blender's glTF exporter and check every take of `objects` against it.

    Raises ValueError (bad settings or tolerance) and AnimIOError (the exporter failed) with one
    sentence saying what to do; nothing in the file changes either way.
    """
    options = options or ExportCheckOptions()
    if not (np.isfinite(options.tolerance_deg) and options.tolerance_deg >= 0.0):
        raise ValueError(f"the tolerance must be a number of degrees >= 0, got {options.tolerance_deg}")
    settings = gltf_export.settings_from(options.settings)
    _refuse_unchecked_settings(settings)
    export = gltf_export.exported_animations(settings)
    report = ExportCheckReport(tolerance_deg=options.tolerance_deg, settings=settings)
    animations = {animation.name: animation for animation in export.animations}
    armature_count = sum(1 for obj in _scene_objects() if obj.type == "ARMATURE")
    for owner in objects:
        for take in _rotation_takes(owner):
            report.takes.append(_check_take(owner, take, animations, export, options, armature_count))
    return report


def _scene_objects():
    return bpy.context.scene.objects


def _refuse_unchecked_settings(settings):
    mode = settings.get("export_animation_mode", "ACTIONS")
    if mode != "ACTIONS":
        raise ValueError(f"exporter settings: export_animation_mode {mode!r} is not checked yet (only the default, "
                         "'ACTIONS', each action its own animation): check with 'ACTIONS'")


def _rotation_paths(owner) -> list:
    return [target.data_path(mode) for target in object_and_bone_targets(owner)
            for mode in ("rotation_quaternion", "rotation_euler", "rotation_axis_angle")]


def _rotation_takes(owner) -> list:
    """Every take of the owner with rotation curves (an object without animation data may still be
    named by an unused take)."""
    return action_compat.takes_of(owner, _rotation_paths(owner))


def _animation_names(owner, take) -> list:
    """The names the exporter may give the take's animation: the action's, "action-slot" (an action
    exported twice), and the name of an NLA track that plays it (Blender 4.2's exporter names a
    single-strip track's animation after the track)."""
    names = [take.action.name]
    if take.slot is not None:
        names.append(f"{take.action.name}-{getattr(take.slot, 'name_display', '')}")
    return names + gltf_export.nla_track_names(owner, take.action)


def _owner_channels(animation, owner) -> list:
    return [channel for channel in animation.channels
            if (channel.armature == owner.name) or (channel.armature is None and channel.node_name == owner.name)]


def _check_take(owner, take, animations, export, options, armature_count) -> TakeCheck:
    name, channels = next(((name, chans) for name in _animation_names(owner, take) if name in animations
                           for chans in [_owner_channels(animations[name], owner)] if chans), (None, None))
    if channels is None:
        return TakeCheck(take.action.name, owner.name, False, _why_dropped(owner, take, armature_count),
                         action=take.action.name)
    if options.bones is not None:
        channels = [c for c in channels if c.armature is None or fnmatch.fnmatchcase(c.node_name, options.bones)]
    checked = TakeCheck(name, owner.name, True, action=take.action.name,
                        frame_range=tuple(float(f) for f in take.action.frame_range))
    if take.kind == action_compat.TAKE_NLA:
        checked.notes.append(_nla_timing_note(owner, take.action))
    sampled = settings_sampled(export.settings)
    clock = ClipClock(export.fps, _first_frame(take, export.settings, sampled))
    if clock.offset:
        checked.notes.append(Message(Code.OTHER, f"{owner.name}: the export moves '{name}' to start at time 0 "
                                     f"(frame {clock.offset:g} plays at 0 s)", owner.name))
    with gltf_export.take_played_alone(owner, take):
        checked.results = _compare_channels(owner, name, channels, checked.frame_range, clock,
                                            options.tolerance_deg, sampled)
    return checked


def strips_timed_otherwise(owner, action) -> list:
    """The NLA strips of `owner` that play `action` at other frames than its own (a start, scale, repeat or
    played range of their own): timing the default animation mode leaves out of the export."""
    first, last = (float(f) for f in action.frame_range)
    strips = [strip for track in owner.animation_data.nla_tracks for strip in track.strips if strip.action == action]
    return [strip for strip in strips
            if (strip.frame_start, strip.scale, strip.repeat, strip.action_frame_start, strip.action_frame_end)
            != (first, 1.0, 1.0, first, last)]


def _nla_timing_note(owner, action) -> Message:
    """NLA timing as a cause: the default animation mode exports the action at its own frames and drops
    its strips' timing (start, scale, repeat, the action range a strip plays), which is said with what to do."""
    first, last = (float(f) for f in action.frame_range)
    moved = strips_timed_otherwise(owner, action)
    timing = "; ".join(f"strip '{strip.name}' plays frames {strip.action_frame_start:g}-{strip.action_frame_end:g} "
                       f"from scene frame {strip.frame_start:g}, scale {strip.scale:g}, repeat {strip.repeat:g}"
                       for strip in moved[:3])
    where = (f"NLA timing: {timing}, but the export plays it at its own frames {first:g}-{last:g} (a strip's "
             "timing is not in the export; angles here are at the action's own frames): bake the NLA into one action "
             "(Object > Animation > Bake Action) to export what the scene plays" if moved else
             "NLA: the export plays it at its own frames, as its strips do")
    return Message(Code.NLA, f"{owner.name}: '{action.name}' plays in the scene through NLA strips; {where}",
                   owner.name)


def settings_sampled(settings) -> bool:
    return bool(settings.get("export_force_sampling", True))


@dataclass(frozen=True)
class ClipClock:
    """The exporter's time of a Blender frame: (frame - offset) / fps, fps being render.fps * fps_base
    as the exporter takes it."""

    fps: float
    offset: float = 0.0

    def frames_of(self, times):
        return np.asarray(times, dtype=np.float64) * self.fps + self.offset

    def times_of(self, frames):
        return (np.asarray(frames, dtype=np.float64) - self.offset) / self.fps

    def played_times_of(self, frames):
        """The clip time a runtime plays at each frame: a clip plays from time 0 (three.js's
        AnimationMixer holds time 0 before it), so keys at negative times never play."""
        return np.maximum(self.times_of(frames), 0.0)


def _first_frame(take, settings, sampled) -> float:
    """The frame a sampled export moves to time 0: the take's first whole frame (the exporter truncates
    it, as `int` does) with export_anim_slide_to_zero, or when it is negative and export_negative_frame is
    SLIDE (the default); CROP cuts negative frames instead. An unsampled export keeps the keys' times."""
    start = int(take.action.frame_range[0])
    if not sampled or (start < 0 and settings.get("export_negative_frame", "SLIDE") == "CROP"):
        return 0.0
    if settings.get("export_anim_slide_to_zero") or start < 0:
        return float(start)
    return 0.0


def _why_dropped(owner, take, armature_count) -> str:
    if take.kind == action_compat.TAKE_UNUSED:
        if owner.type == "ARMATURE" and armature_count > 1:
            return ("an unused take of an armature in a file with several armatures: the exporter adds unused "
                    "takes only when there is one armature; push it to an NLA track to export it")
        if owner.type != "ARMATURE":
            return ("an unused take of a plain object: the default animation mode exports only an object's "
                    "active action and its NLA strips' actions; push it to an NLA track to export it")
    if take.kind == action_compat.TAKE_NLA and any(n > 1 for n in gltf_export.nla_track_strip_counts(owner, take.action)):
        return ("its NLA track has more than one strip, and the default animation mode exports only "
                "single-strip tracks: give each take a track of its own")
    return "the export has no animation of it on this object (the exporter left it out)"


def _node_rotations(owner, channels, worlds, poses, bone_index) -> np.ndarray:
    """What Blender plays as each channel's glTF node rotation, (x, y, z, w), shape (N, C, 4): an object
    relative to its parent node, a joint relative to its parent joint (a root joint: its pose in the
    armature's space, turned to Y up); every bone of the armature in one batch."""
    result = np.empty((len(next(iter(worlds.values()))), len(channels), 4))
    objects = [i for i, c in enumerate(channels) if c.armature is None]
    for i in objects:
        world = worlds[owner.name][:, :3, :3]
        parent = channels[i].parent_name
        local, unplayed = _finite(world if parent is None else _inverse_3x3(worlds[parent][:, :3, :3]) @ world)
        result[:, i] = rotmath.from_blender_quaternion(_rotation_of(local), "gltf")
        result[unplayed, i] = np.nan
    joints = [i for i, c in enumerate(channels) if c.armature is not None]
    if joints:
        pose = poses[owner.name][:, :, :3, :3]
        bones = [bone_index[channels[i].node_name] for i in joints]
        parents = [None if channels[i].is_root_joint else bone_index.get(channels[i].parent_name) for i in joints]
        root = np.array([parent is None for parent in parents])
        relative = pose[:, bones].copy()
        children = np.flatnonzero(~root)
        if len(children):
            parent_pose = pose[:, [parents[k] for k in children]]
            relative[:, children] = _inverse_3x3(parent_pose) @ relative[:, children]
        relative, unplayed = _finite(relative)
        q = _rotation_of(relative)
        result[:, np.array(joints)[root]] = rotmath.from_blender_joint_quaternion(q[:, root], "gltf", root=True)
        result[:, np.array(joints)[~root]] = rotmath.from_blender_joint_quaternion(q[:, ~root], "gltf")
        result[:, joints] = np.where(unplayed[..., None], np.nan, result[:, joints])
    return result


def _finite(matrices):
    """(matrices, not finite): the matrices with identity where Blender played NaN or infinity (a NaN key),
    and where that was, shape matrices.shape[:-2]."""
    unplayed = ~np.isfinite(matrices).all(axis=(-2, -1))
    if unplayed.any():
        matrices = np.where(unplayed[..., None, None], np.eye(3), matrices)
    return matrices, unplayed


def _inverse_3x3(m) -> np.ndarray:
    """Inverses of 3x3 matrices (..., 3, 3) from cross products of their columns (numpy's inv goes
    through LAPACK one small matrix at a time, about 50 times slower on 10,000 of them)."""
    a, b, c = m[..., :, 0], m[..., :, 1], m[..., :, 2]
    rows = np.stack([np.cross(b, c), np.cross(c, a), np.cross(a, b)], axis=-2)
    determinant = np.einsum("...i,...i->...", a, rows[..., 0, :])
    return rows / determinant[..., None, None]


def _rotation_of(matrices) -> np.ndarray:
    """(w, x, y, z) of the rotation part of 3x3 matrices (..., 3, 3): the columns made unit (scale taken out,
    as Blender's Matrix.decompose does for the exporter); where shear leaves them not orthonormal, the
    nearest rotation (polar decomposition)."""
    rotation = matrices / np.linalg.norm(matrices, axis=-2, keepdims=True)
    rotation = np.where((np.linalg.det(rotation) < 0)[..., None, None], -rotation, rotation)
    error = np.abs(np.einsum("...ji,...jk->...ik", rotation, rotation) - np.eye(3)).max(axis=(-2, -1))
    sheared = error > 1e-6
    if sheared.any():
        u, _, vt = np.linalg.svd(rotation[sheared])
        polar = u @ vt
        rotation[sheared] = np.where((np.linalg.det(polar) < 0)[..., None, None], -polar, polar)
    return rotmath.matrix_to_quaternion(rotation)


def _check_frames(frame_range, channels, clock) -> np.ndarray:
    """Every quarter frame of the take's and the clip's range, every exported key's frame, and for a STEP
    track 1/256 frame before each key (where the held value is furthest from a motion that turns on)."""
    key_frames = np.concatenate([clock.frames_of(c.times) for c in channels])
    before_steps = [clock.frames_of(c.times) - 1.0 / 256 for c in channels if c.interpolation == "STEP"]
    start = min(frame_range[0], key_frames.min())
    end = max(frame_range[1], key_frames.max())
    grid = np.arange(np.floor(start * SAMPLES_PER_FRAME), np.ceil(end * SAMPLES_PER_FRAME) + 1) / SAMPLES_PER_FRAME
    grid = grid[(grid >= start) & (grid <= end)]
    # Blender evaluates at float32 frames: the exported keys' frames as Blender holds them.
    frames = np.concatenate([grid, key_frames, [start, end]] + before_steps)
    frames = frames[(frames >= start) & (frames <= end)].astype(np.float32).astype(np.float64)
    return np.unique(frames)


def _compare_channels(owner, take_name, channels, frame_range, clock, tolerance_deg, sampled) -> list:
    bone_index = {bone.name: i for i, bone in enumerate(owner.pose.bones)} if owner.type == "ARMATURE" else {}
    channels = [c for c in channels if c.armature is None or c.node_name in bone_index]
    refused = [c for c in channels if _parent_problem(owner, c)]
    skipped = []
    for channel in refused:
        skipped.append(TargetCheck(owner.name, take=take_name, interpolation=channel.interpolation))
        skipped[-1].skip(Message(Code.OTHER, _parent_problem(owner, channel), owner.name))
    channels = [c for c in channels if c not in refused]
    if not channels:
        return skipped
    frames = _check_frames(frame_range, channels, clock)
    checks_made = []
    for blender in _BlenderPlays(owner, channels, bone_index).in_chunks(frames):
        chunk_skipped, chunk_checks = _compare_chunk(owner, take_name, blender, frames, clock, tolerance_deg,
                                                     sampled)
        skipped += chunk_skipped
        checks_made += chunk_checks
        blender.curves = None  # (a chunk's curves go with it)
    return skipped + checks_made


def _compare_chunk(owner, take_name, blender, frames, clock, tolerance_deg, sampled) -> tuple:
    """(skipped, checked): the TargetChecks of the channels of `blender` (a ``_BlenderPlays``), sampled at
    `frames` and wherever one of them turns fast."""
    channels, bone_index, skipped = blender.channels, blender.bone_index, []
    played = blender.at(frames)
    keep, unplayable = _unplayable(owner, take_name, channels, frames, played)
    if unplayable:
        skipped += unplayable
        channels, played = [channels[i] for i in keep], played[:, keep]
        if not channels:
            return skipped, []
        blender = _BlenderPlays(owner, channels, bone_index)
    runtime = _runtime_rotations(channels, clock, frames)
    # Refined wherever either motion turns fast: Blender's, or the runtime's (a cubic spline that swings
    # through the opposite pose between two keys while Blender holds still).
    travel = np.maximum(keyplan.rotation_travel_deg(played), keyplan.rotation_travel_deg(runtime))
    refined = keyplan.refined_frames(frames, travel)
    if len(refined) > len(frames):
        extra = np.setdiff1d(refined, frames)
        frames, (played, runtime) = _merged(frames, (played, runtime), extra,
                                            (blender.at(extra), _runtime_rotations(channels, clock, extra)))
        keep, unplayable = _unplayable(owner, take_name, channels, frames, played)
        if unplayable:  # (NaN only between the first samples: rare)
            skipped += unplayable
            channels, played, runtime = [channels[i] for i in keep], played[:, keep], runtime[:, keep]
    deviations = rotmath.unit_angle_between(played, runtime)  # (both unit quaternions, (N, C))
    return skipped, [_target_check(owner, take_name, channel, frames, deviations[:, column], played[:, column],
                                   clock, tolerance_deg, sampled) for column, channel in enumerate(channels)]


def _runtime_rotations(channels, clock, frames) -> np.ndarray:
    """What the runtime plays of each channel at `frames`, (x, y, z, w), shape (N, C, 4)."""
    times = clock.played_times_of(frames)
    return np.stack([gltf_sampler.sample_rotation(c.times, c.values, c.interpolation, times) for c in channels],
                    axis=1)


def _unplayable(owner, take_name, channels, frames, played):
    """(columns to keep, skipped TargetChecks): the channels Blender plays as NaN or infinity at some frame (a
    NaN or infinite key of the node's own transform, or of a parent's) are skipped, with the reason."""
    unplayable = ~np.isfinite(played).all(axis=(0, 2))
    if not unplayable.any():
        return np.arange(len(channels)), []
    bad_keys = {target.label: info.bad_keys for target in object_and_bone_targets(owner)
                for info in [inspect_rotation(target)] if info.bad_keys}
    skipped = []
    for column in np.flatnonzero(unplayable):
        channel = channels[column]
        label = owner.name if channel.armature is None else f"{owner.name} / {channel.node_name}"
        frame = float(frames[np.argmax(~np.isfinite(played[:, column]).all(axis=1))])
        why = bad_keys.get(label) or (f"Blender plays NaN or infinity for it at frame {frame:g} (a NaN or infinite "
                                      "key of its own transform or of a parent's): fix that key, then check again")
        skipped.append(TargetCheck(label, take=take_name, interpolation=channel.interpolation))
        skipped[-1].skip(Message(Code.BAD_KEYS, why, label))
    return np.flatnonzero(~unplayable), skipped


def _parent_problem(owner, channel) -> Optional[str]:
    """Why an object's node cannot be compared (its parent node is not an object's: a bone, say), or None."""
    if channel.armature is not None or channel.parent_name is None or channel.parent_name in bpy.data.objects:
        return None
    return (f"{owner.name}: its parent node in the export, '{channel.parent_name}', is no object (an object "
            "parented to a bone, for example): not checked yet")


def _played(owner, channels, frames, bone_index) -> np.ndarray:
    parents = {c.parent_name for c in channels if c.armature is None and c.parent_name is not None}
    objects = [owner] + [bpy.data.objects[name] for name in sorted(parents)]
    armatures = [owner] if bone_index else []
    worlds, poses = gltf_export.sample_world_and_pose_matrices(objects, armatures, frames)
    return _node_rotations(owner, channels, worlds, poses, bone_index)


class _BlenderPlays:
    """What Blender plays of the channels' nodes at any frames, (x, y, z, w), shape (N, C, 4).

    A scene evaluation per sample (``gltf_export.sample_world_and_pose_matrices``) costs more than the
    export itself on a long take. Where every channel is a joint that only its own rotation curves turn
    relative to its parent joint (:func:`_joints_play_their_curves`: no constraints, drivers, blending or
    other inheritance), the joint's rotation is its rest relative to the parent's times its curves'
    rotation, which the numpy evaluator gives (``animio.RotationSourceGroup``, as ``FCurve.evaluate``
    does, modifiers through Blender): that is used, after it agrees with Blender's own evaluation within
    ``VERIFIED_WITHIN_DEG`` at every ``VERIFY_EVERY``-th sample of the first frames asked for; where it does
    not, every sample goes through Blender."""

    def __init__(self, owner, channels, bone_index):
        self.owner, self.channels, self.bone_index = owner, channels, bone_index
        self.uses_curves = _joints_play_their_curves(owner, channels)
        self.curves = None  # (their _JointCurves, read when first played)
        self.verified = False

    def in_chunks(self, frames) -> list:
        """This one as ``_BlenderPlays`` of consecutive chunks of its channels, of at most
        :data:`CHUNK_SAMPLES` samples at `frames` each, where it plays them from their curves: each chunk
        verified against Blender and its curves let go of, read again when it is played, so that what the
        check holds does not grow with the rig. All of them at once where Blender plays them (every chunk
        would set every frame of the scene again)."""
        size = max(1, CHUNK_SAMPLES // max(len(frames), 1))
        if not self.uses_curves or len(self.channels) <= size:
            return [self]
        sample = _verification_frames(frames)
        through_blender = _played(self.owner, self.channels, sample, self.bone_index)
        chunks = []
        for start in range(0, len(self.channels), size):
            chunk = _BlenderPlays(self.owner, self.channels[start:start + size], self.bone_index)
            if not chunk._verified_against(sample, through_blender[:, start:start + size]):
                self.uses_curves = False
                return [self]  # (Blender plays every one, in one pass over the frames)
            chunk.curves = None
            chunks.append(chunk)
        return chunks

    def at(self, frames) -> np.ndarray:
        if self.uses_curves and not self.verified:
            sample = _verification_frames(frames)
            self._verified_against(sample, _played(self.owner, self.channels, sample, self.bone_index))
        played = self._from_curves(frames) if self.uses_curves else None
        return _played(self.owner, self.channels, frames, self.bone_index) if played is None else played

    def _verified_against(self, sample, through_blender) -> bool:
        """Whether the curves play what Blender played at `sample` (else Blender plays them from now on)."""
        self.verified = True
        from_curves = self._from_curves(sample)
        if from_curves is None or not np.isfinite(through_blender).all() or \
                rotmath.angle_between(from_curves, through_blender).max() > VERIFIED_WITHIN_DEG:
            self.uses_curves, self.curves = False, None
        return self.uses_curves

    def _from_curves(self, frames):
        """The curves' rotations at `frames`, or None (and Blender from then on) where a key is NaN or
        infinite: Blender's own evaluation says which nodes it plays as NaN."""
        try:
            if self.curves is None:
                self.curves = _JointCurves(self.owner, self.channels)
            return self.curves.at(frames)
        except ValueError:
            self.uses_curves, self.curves = False, None
            return None


def _verification_frames(frames) -> np.ndarray:
    """The frames at which curves are checked against Blender's own evaluation: every ``VERIFY_EVERY``-th, and
    the last."""
    return np.unique(np.append(frames[::VERIFY_EVERY], frames[-1]))


def _joints_play_their_curves(owner, channels) -> bool:
    """Whether each channel is a joint whose rotation relative to its parent joint (the bone's Blender
    parent) is its rest and its own rotation curves alone."""
    if owner.type != "ARMATURE" or any(c.armature is None for c in channels) or not _rig_plays_its_curves(owner):
        return False
    return all(_joint_plays_its_curves(owner, channel) for channel in channels)


def _rig_plays_its_curves(owner) -> bool:
    """No rest position, blending, driver or bone constraint between the armature's action and its pose."""
    data = owner.animation_data
    if owner.data.pose_position != "POSE" or data is None:
        return False
    if data.action_influence != 1.0 or data.action_blend_type != "REPLACE":
        return False
    if any(len(ad.drivers) for ad in (data, owner.data.animation_data) if ad is not None):
        return False
    return not any(len(pose_bone.constraints) for pose_bone in owner.pose.bones)


def _joint_plays_its_curves(owner, channel) -> bool:
    """The joint's glTF parent is its Blender parent, whose rotation it inherits in full, and its rotation
    mode is not animated."""
    bone = owner.data.bones[channel.node_name]
    parent = bone.parent.name if bone.parent is not None else None
    if (parent is None) != channel.is_root_joint or (parent is not None and parent != channel.parent_name):
        return False
    if parent is not None and (not bone.use_inherit_rotation or bone.inherit_scale != "FULL"):
        return False
    return checks.mode_animated_problem(RotationTarget(owner, channel.node_name)) is None


class _JointCurves:
    """The joints' rotation from their curves: (rest relative to the parent) times (the curves' rotation),
    in glTF's convention (a root joint's turned from Z up to Y up, which is folded into its rest)."""

    def __init__(self, owner, channels):
        targets = [RotationTarget(owner, channel.node_name) for channel in channels]
        sources = [animio.RotationSource(target) for target in targets]
        modes = sorted({source.mode for source in sources})
        self.groups = [(np.array([i for i, s in enumerate(sources) if s.mode == mode]),
                        animio.RotationSourceGroup([s for s in sources if s.mode == mode])) for mode in modes]
        bones = [owner.data.bones[channel.node_name] for channel in channels]
        rests = [np.array(bone.matrix_local)[:3, :3] if bone.parent is None else
                 np.array(bone.parent.matrix_local)[:3, :3].T @ np.array(bone.matrix_local)[:3, :3] for bone in bones]
        rest = rotmath.matrix_to_quaternion(_rotation_columns(np.array(rests)))
        root = np.array([bone.parent is None for bone in bones])
        # (w, x, y, z) of the glTF node rotation at the rest pose: the axis change is on the left of
        # the product, so it is the rest's alone.
        rest[root] = rotmath.from_blender_joint_quaternion(rest[root], "gltf", root=True)[:, [3, 0, 1, 2]]
        self.rest = rest

    def at(self, frames) -> np.ndarray:
        local = np.empty((len(frames), len(self.rest), 4))
        for columns, group in self.groups:
            local[:, columns] = rotmath.to_quaternion(group.evaluate(frames), group.mode)
        return rotmath.quaternion_multiply(self.rest, local)[..., [1, 2, 3, 0]]  # glTF's (x, y, z, w)


def _rotation_columns(matrices) -> np.ndarray:
    """3x3 matrices with unit columns (a rest matrix's float32 rounding taken out)."""
    return matrices / np.linalg.norm(matrices, axis=-2, keepdims=True)


def _merged(frames, values, extra_frames, extra_values):
    """`frames` and `extra_frames` in order, with each of `values` (arrays along the frames) and its
    `extra_values` in the same order."""
    order = np.argsort(np.concatenate([frames, extra_frames]), kind="stable")
    return (np.concatenate([frames, extra_frames])[order],
            tuple(np.concatenate([a, b])[order] for a, b in zip(values, extra_values)))


def _target_check(owner, take_name, channel, frames, deviation, played, clock, tolerance_deg, sampled) -> TargetCheck:
    # A STEP track jumps at its keys: its deviation is flat between them, no parabola's peak, and the
    # samples at and just before each key hold its extremes (see _check_frames).
    envelope = deviation if channel.interpolation == "STEP" else \
        np.minimum(keyplan.deviation_envelope(frames, deviation), 180.0)
    worst = int(np.argmax(envelope))
    label = owner.name if channel.armature is None else f"{owner.name} / {channel.node_name}"
    check = TargetCheck(label, take=take_name, worst_deviation_deg=float(envelope[worst]),
                        worst_frame=float(frames[worst]), interpolation=channel.interpolation,
                        frames_checked=len(frames))
    if check.worst_deviation_deg > tolerance_deg:
        check.beyond = _stretches_beyond(frames, envelope > tolerance_deg)
        check.cause = _cause(channel, frames, deviation, played, worst, clock, tolerance_deg, sampled)
        check.advice = ADVICE[check.cause]
    return check


def _stretches_beyond(frames, mask) -> list:
    """(first, last frame) of each run of samples where `mask` holds."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(float(frames[a]), float(frames[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def _cause(channel, frames, deviation, played, worst, clock, tolerance_deg, sampled) -> str:
    """Why the runtime and Blender part most at sample `worst` (`played`: Blender's rotations, (N, 4))."""
    key_frames = clock.frames_of(channel.times)
    frame = frames[worst]
    if frame < max(key_frames[0], clock.offset) - 1e-4 or frame > key_frames[-1] + 1e-4:
        return CLIP_RANGE
    nearest_key = np.min(np.abs(key_frames - frame))
    if channel.interpolation == "STEP" and nearest_key < 0.01:
        return STEP_TIMING
    at_keys = np.isin(frames.astype(np.float32), key_frames.astype(np.float32))
    if at_keys.any() and deviation[at_keys].max() > tolerance_deg:
        return AT_KEYS if sampled else EXPORTER_CONVERSION
    if not sampled and (_sign_changes_around(channel, clock.times_of(frame))
                        or _turn_between_keys_deg(key_frames, frames, played, frame) >= 180.0):
        return EXPORTER_CONVERSION
    return BETWEEN_SAMPLES


def _turn_between_keys_deg(key_frames, frames, played, frame) -> float:
    """How far Blender turns between the two exported keys around `frame`: from 180 degrees on, two
    keys cannot say which way (the exporter writes the poses, the runtime takes the short way)."""
    after = int(np.clip(np.searchsorted(key_frames, frame, side="right"), 1, len(key_frames) - 1))
    inside = (frames >= key_frames[after - 1] - 1e-4) & (frames <= key_frames[after] + 1e-4)
    return float(keyplan.rotation_travel_deg(played[inside]).sum()) if inside.sum() > 1 else 0.0


def _sign_changes_around(channel, time) -> bool:
    """Whether the two keys around `time` are on opposite sides of the quaternion sphere (a CUBICSPLINE
    then swings through the opposite pose; the exporter made each key w >= 0 on its own)."""
    values = channel.values if channel.interpolation != "CUBICSPLINE" else channel.values.reshape(-1, 3, 4)[:, 1]
    index = int(np.clip(np.searchsorted(channel.times, time, side="right") - 1, 0, max(len(values) - 2, 0)))
    return len(values) > 1 and float(np.dot(values[index], values[index + 1])) < 0.0


def changed_takes_warning(report, scene=None) -> Optional[Message]:
    """For an edit's report: when the file keeps glTF export settings (it will be exported) and the edit
    changed takes, which ones will now play differently in the export (not checked here: that takes an
    export), and to run Export Check; None otherwise."""
    if not report.done or gltf_export.scene_settings(scene) is None:
        return None
    takes = sorted({_take_name(result) for result in report.done} - {None})
    named = ", ".join(f"'{name}'" for name in takes[:3]) + (f" and {len(takes) - 3} more" if len(takes) > 3 else "")
    return Message(Code.OTHER, f"this file keeps glTF export settings: {plural(len(takes), 'take')} changed "
                   f"({named}) will play differently in the export; run Export Check before exporting (Fix "
                   "for Export makes keys the export plays as Blender does)")


def _take_name(result) -> Optional[str]:
    if result.action:
        return result.action
    owner = bpy.data.objects.get(result.object_name)
    action = action_compat.action_of(owner) if owner is not None else None
    return action.name if action is not None else None


__all__ = ["ExportCheckOptions", "changed_takes_warning", "ExportCheckReport", "TakeCheck", "TargetCheck", "check_export",
           "BETWEEN_SAMPLES", "AT_KEYS", "CLIP_RANGE", "STEP_TIMING", "EXPORTER_CONVERSION"]
