"""Speed and fidelity of ``conversion.convert_targets`` against Rigify, Blender's native converter and bare I/O.

One run, one process, one rig builder; every contender starts from a freshly built rig.

Part 1, speed: a 50-bone armature, quaternion keys on every frame 1..1000 (smooth random motion, fixed
seed), converted QUATERNION -> XYZ by

- Rigify's ``pose.convert_rotation`` (add-on enabled headless; pose mode, every bone selected), once;
- Blender's ``anim.rotation_mode_convert(mode='XYZ', bake=False)`` where it exists (5.2+);
- ours: ``conversion.convert_targets`` with method KEYS, and with ADAPTIVE;
- the bare bulk I/O of the same job, no maths, twice: with the attributes our conversion must read
  and write (source co, handles and interpolation read; co, handles and the handle types that keep
  those handles written), which the goal is measured against; and ``co`` alone (a lower bound:
  ``foreach_get('co')`` of the 4 source curves per bone, 3 new curves with ``keyframe_points.add`` +
  ``foreach_set('co')`` + ``update()``), the old ones removed.

Everything but Rigify is timed best of 3 (``time.perf_counter``, the operator or function call only).
Goal (issue 12): ours (KEYS), with its check of the played motion at any sub-frame, at least 1.3x faster
than the native converter without bake (where it exists; "n/a" elsewhere). Also printed, not goals
(issue 3 ended blocked on them): the ratios to Rigify and to the bare I/O of the same attributes; the
Rigify line says how much faster than Rigify the same-attribute I/O alone is: no conversion that reads
and writes those can be faster than that.

Part 2, fidelity: a second rig keyed every 5 frames (50 bones x 1000 frames, quaternion) converted to
XYZ by our ADAPTIVE (tolerance 0.1 degrees) and KEYS, and by the native converter with bake=False and
bake=True where it exists. For each: keys written and the worst angle from the original pose at every
frame and half frame, measured with Blender's own evaluation (``scene.frame_set(f, subframe=)`` and
``pose_bone.matrix_basis.to_quaternion()``), before and after. Goal: ADAPTIVE within its tolerance
everywhere, with fewer keys than the native bake.

Part 3, mocap: CMU's 01_01.bvh (120 fps, 31 bones, Euler ZYX keys on every frame, from ../shared/data)
converted to QUATERNION by ADAPTIVE, timed with the check refined wherever a motion turns fast (the
check since issue 12) and with the same conversion checked at frames and half frames only (the grid
before it), alternating, best of 3 each (CPU time). Goal (issue 12): at most 2x. The same for 120 fps
fingers that turn 60 to 178 degrees a frame (built in code), where the finer check does work.

When a goal about our speed fails (or with ``--profile``) our KEYS conversion is profiled with cProfile.
Exit status: 0 when every goal that applies passes, 1 otherwise.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_convert.py``
(options: ``--quick`` for 10 bones x 200 frames, ``--repeats R``, ``--profile``, ``--no-rigify``; ``--phases``
alone times our KEYS conversion of part 1 phase by phase, CPU time, best of R).
"""

import argparse
import collections
import contextlib
import cProfile
import inspect
import io
import math
import os
import pstats
import sys
import tempfile
import time

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402
import addon_utils  # noqa: E402  (on sys.path once bpy is imported)

from rotation_doctor import animio  # noqa: E402
from rotation_doctor.operations import conversion  # noqa: E402
from rigs_for_benchmarks import RIG_NAME, SEED, build_rig, clear_scene, select_bones_in_pose_mode  # noqa: E402,F401
from rotation_doctor.animio import action_compat  # noqa: E402

TARGET_MODE = "XYZ"
ADAPTIVE_TOLERANCE_DEG = 0.1
# Blender's pose matrices are float32: allowance for that noise when checking a tolerance, in degrees.
MEASUREMENT_NOISE_DEG = 1e-3

GOAL_RIGIFY_RATIO = 150.0  # issue 3 (ended blocked): printed, not a goal any more
GOAL_BARE_IO_RATIO = 2.0  # likewise
GOAL_NATIVE_RATIO = 1.3  # issue 12: ours KEYS this many times faster than the native converter (bake=False)
GOAL_MOCAP_RATIO = 2.0  # issue 12: adaptive conversion of mocap with the finer check, at most this x before
MOCAP = os.path.join(os.environ.get("SHARED", os.path.join(os.path.dirname(__file__), "..", "..", "shared")),
                     "data", "01_01.bvh")


# --------------------------------------------------------------------------------------------------
# The rig


def back_to_object_mode():
    if bpy.context.object is not None and bpy.context.object.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')


# --------------------------------------------------------------------------------------------------
# Contenders: each runs on a fresh rig; `pose_mode` contenders get every bone selected first.


def operator_exists(operator):
    """bpy.ops attributes always exist: ask for the RNA type, which only registered operators have."""
    try:
        operator.get_rna_type()
    except (KeyError, AttributeError, RuntimeError):
        return False
    return True


def enable_rigify():
    try:
        addon_utils.enable("rigify", default_set=True)
    except Exception as error:  # an add-on that fails to register: say so and carry on without it
        print(f"Rigify could not be enabled: {error}")
        return False
    return operator_exists(bpy.ops.pose.convert_rotation)


def rigify_convert(obj, names):
    action = action_compat.action_of(obj)
    bpy.ops.pose.convert_rotation('EXEC_DEFAULT', target_rotation_mode=TARGET_MODE, affected_bones='SELECT',
                                  affected_actions='SINGLE', selected_action=action.name)


def native_convert(bake):
    def run(obj, names):
        bpy.ops.anim.rotation_mode_convert('EXEC_DEFAULT', mode=TARGET_MODE, bake=bake)
    return run


def ours_convert(method, tolerance_deg=ADAPTIVE_TOLERANCE_DEG):
    def run(obj, names):
        targets = [animio.RotationTarget(obj, name) for name in names]
        report = conversion.convert_targets(
            targets, conversion.ConversionOptions(TARGET_MODE, method, tolerance_deg, 1, None))
        return report
    return run


def _bare_conversions(obj, names, read, write):
    """Per bone: `read(fcurve)` each of the 4 quaternion curves, `write(points, what was read)` 3 new
    Euler curves from the first 3 (then FCurve.update()), remove the 4 and set the target mode."""
    container = action_compat.channel_container(obj)
    for name in names:
        target = animio.RotationTarget(obj, name)
        source = animio.rotation_fcurves(target, 'QUATERNION')
        read_back = [read(fcurve) for fcurve in source]
        group = source[0].group
        euler_path = target.data_path('rotation_euler')
        for index in range(3):
            fcurve = action_compat.new_fcurve(container, euler_path, index, group)
            write(fcurve.keyframe_points, read_back[index])
            fcurve.update()
        for fcurve in source:
            action_compat.remove_fcurve(container, fcurve)
        del source, fcurve  # removed F-curves read garbage on 4.5+
        target.set_rotation_mode(TARGET_MODE)


def bare_io(obj, names):
    """The same job without maths: read 4 curves per bone, write 3, remove the 4."""
    def read(fcurve):
        buffer = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
        fcurve.keyframe_points.foreach_get("co", buffer)
        return buffer

    def write(points, coordinates):
        points.add(len(coordinates) // 2)
        points.foreach_set("co", coordinates)

    _bare_conversions(obj, names, read, write)


def bare_io_same_attributes(obj, names):
    """The I/O our conversion cannot do without, and no maths: per bone, read the 4 source curves as
    they must be read to evaluate them between keys (co, both handles, interpolation), write 3 curves
    as ours are written (co, both handles, both handle types so that Blender keeps those handles;
    BEZIER is what new keys have already), remove the 4. The written values are the source's own."""
    aligned = animio.HANDLE_TYPE_VALUES["ALIGNED"]

    def read(fcurve):
        points = fcurve.keyframe_points
        count = len(points)
        arrays = {attribute: np.empty(2 * count, dtype=np.float32)
                  for attribute in ("co", "handle_left", "handle_right")}
        for attribute, buffer in arrays.items():
            points.foreach_get(attribute, buffer)
        interpolation = np.empty(count, dtype=np.uint8)  # enums: uint8 buffers are fastest
        points.foreach_get("interpolation", interpolation)
        return count, arrays

    def write(points, read_back):
        count, arrays = read_back
        points.add(count)
        points.foreach_set("co", arrays["co"])
        types = np.full(count, aligned, dtype=np.uint8)
        points.foreach_set("handle_left_type", types)
        points.foreach_set("handle_right_type", types)
        points.foreach_set("handle_left", arrays["handle_left"])
        points.foreach_set("handle_right", arrays["handle_right"])

    _bare_conversions(obj, names, read, write)


def outcome(obj, names):
    """What a conversion left behind: bones in the target mode, key points and keyed frames on the
    target curves, quaternion curves still there."""
    in_mode = key_points = keyed_frames = quaternion_left = 0
    for name in names:
        target = animio.RotationTarget(obj, name)
        in_mode += target.rotation_mode == TARGET_MODE
        curves = animio.rotation_fcurves(target, TARGET_MODE)
        key_points += sum(len(fc.keyframe_points) for fc in curves if fc is not None)
        keyed_frames += len(animio.rotation_keyed_frames(target, TARGET_MODE))
        quaternion_left += sum(fc is not None for fc in animio.rotation_fcurves(target, 'QUATERNION'))
    return dict(in_mode=in_mode, key_points=key_points, keyed_frames=keyed_frames,
                quaternion_left=quaternion_left, bones=len(names))


def run_contender(rig, function, pose_mode, repeats):
    """Best time of `repeats` runs, each on a fresh rig; the outcome and return value of the last."""
    best, result, state = math.inf, None, None
    for _ in range(repeats):
        obj, names = build_rig(*rig)
        if pose_mode:
            select_bones_in_pose_mode(obj, names)
        start = time.perf_counter()
        result = function(obj, names)
        best = min(best, time.perf_counter() - start)
        back_to_object_mode()
        state = outcome(obj, names)
    return best, result, state, (obj, names)


# --------------------------------------------------------------------------------------------------
# Blender's own evaluation


def sample_frames(last_frame):
    """Every frame and half frame from 1 to last_frame."""
    return 1.0 + np.arange(2 * (last_frame - 1) + 1) / 2.0


def blender_pose(obj, names, frames):
    """Each bone's rotation as Blender evaluates it: ``matrix_basis.to_quaternion()`` after
    ``frame_set``. Returns float64, shape (N, B, 4), unit quaternions."""
    scene = bpy.context.scene
    pose_bones = [obj.pose.bones[name] for name in names]
    poses = np.empty((len(frames), len(names), 4))
    for s, frame in enumerate(frames.tolist()):
        whole = math.floor(frame)
        scene.frame_set(whole, subframe=frame - whole)
        poses[s] = [tuple(pose_bone.matrix_basis.to_quaternion()) for pose_bone in pose_bones]
    scene.frame_set(1)
    return poses / np.linalg.norm(poses, axis=-1, keepdims=True)


def angle_deg(a, b):
    """Angle between the rotations of unit quaternions, accurate near zero: 4 atan2(|a-b|, |a+b|)
    with b in a's hemisphere. Shapes (..., 4) -> (...)."""
    sign = np.where(np.einsum("...i,...i->...", a, b) < 0, -1.0, 1.0)[..., None]
    return np.degrees(4.0 * np.arctan2(np.linalg.norm(a - sign * b, axis=-1),
                                       np.linalg.norm(a + sign * b, axis=-1)))


# --------------------------------------------------------------------------------------------------
# Profiling


def profile_ours(rig, method="KEYS", top=18):
    obj, names = build_rig(*rig)
    profiler = cProfile.Profile()
    profiler.enable()
    ours_convert(method)(obj, names)
    profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    total = stats.total_tt
    stats.sort_stats("tottime").print_stats(top)
    print(f"\ncProfile of ours ({method}) on a fresh rig: {total:.3f} s under the profiler; "
          f"top {top} by own time:")
    print("\n".join(line for line in text.getvalue().splitlines()[4:] if line.strip()))
    stats.sort_stats("cumulative")
    text = io.StringIO()
    stats.stream = text
    stats.print_stats("rotation_doctor|conversion|animio|keyplan|rotmath", 15)
    print(f"\nours ({method}), our functions by cumulative time:")
    print("\n".join(line for line in text.getvalue().splitlines()[4:] if line.strip()))


#: The phases of a conversion `--phases` times, one a line: module, attribute path, label ("of which": a part
#: of the phase above it). Inclusive CPU time (``time.process_time``), summed over the calls.
PHASES = [line.split(None, 2) for line in """
pipeline _screened validate and screen (reads every target's curves)
pipeline SourcesRead.read of which reading the curves
checks edit_problem of which the checks of the keys read
pipeline _plans plan (targets past the first chunk read again)
conversion _ConversionJob.__init__ per target: its frames to sample
conversion _sampled_batches the original sampled, its continuous track, the samples refined
conversion _Batch.__init__ key samples and interpolations
conversion _Batch.slopes slopes at the keys (the original evaluated around them)
conversion _Batch._write_many write (the keys' handles and validation, Blender's calls)
writing _fill_keys of which Blender's keyframe_points.add and foreach_set
conversion _Batch._measure_deviation the check: the written curves evaluated at every sample
pipeline _reviewed review
conversion _Conversion.finish report
""".strip().splitlines()]


def _timed(function, label, spent):
    """`function` adding its CPU seconds to spent[label] (a generator's only inside its steps: the caller
    works between them)."""
    def call(*args, **kwargs):
        start = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            spent[label] += time.process_time() - start
    if not inspect.isgeneratorfunction(function):
        return call

    def steps(*args, **kwargs):
        step = _timed(function(*args, **kwargs).__next__, label, spent)
        while True:
            try:
                value = step()
            except StopIteration as end:
                return end.value
            yield value
    return steps


def phase_times(rig, repeats):
    """Print where ours (KEYS) spends its CPU time, phase by phase (:data:`PHASES`), best of `repeats`."""
    from rotation_doctor.animio import writing
    from rotation_doctor.operations import checks, pipeline
    modules = {"pipeline": pipeline, "checks": checks, "conversion": conversion, "writing": writing}
    originals, spent = [], collections.defaultdict(float)
    for module, path, label in PHASES:
        *owner_path, name = path.split(".")
        owner = modules[module]
        for part in owner_path:
            owner = getattr(owner, part)
        originals.append((owner, name, getattr(owner, name)))
        setattr(owner, name, _timed(getattr(owner, name), label, spent))
    best, best_spent = math.inf, {}
    try:
        for _ in range(repeats):
            obj, names = build_rig(*rig)
            spent.clear()
            start = time.process_time()
            ours_convert("KEYS")(obj, names)
            total = time.process_time() - start
            if total < best:
                best, best_spent = total, dict(spent)
    finally:
        for owner, name, original in originals:
            setattr(owner, name, original)
    print(f"\nours (KEYS) phase by phase, CPU ms of the best of {repeats} ({best * 1e3:.1f} ms in all):")
    for _, _, label in PHASES:
        indent = "    " if label.startswith("of which") else "  "
        print(f"{indent}{label:<{74 - len(indent)}}{best_spent.get(label, 0.0) * 1e3:8.1f}")


# --------------------------------------------------------------------------------------------------


def verdict(passed):
    return "PASS" if passed else "FAIL"


def left_behind(state):
    """A note on what a contender did not convert, or ""."""
    if state["in_mode"] != state["bones"] or state["quaternion_left"]:
        return (f" [{state['in_mode']}/{state['bones']} bones in {TARGET_MODE}, "
                f"{state['quaternion_left']} quaternion curves left]")
    return ""


def speed_part(args, bone_count, last_frame, dense_rig, has_native, has_rigify, failures):
    """Part 1, speed; returns whether a speed goal failed."""
    print(f"\n1. Speed: {bone_count} bones x {last_frame} frames, quaternion keys on every frame "
          f"({bone_count * last_frame * 4} keys), QUATERNION -> {TARGET_MODE}; best of {args.repeats} "
          "unless said")
    contenders = []
    if has_rigify:
        contenders.append(("Rigify pose.convert_rotation (once)", rigify_convert, True, 1))
    if has_native:
        contenders.append(("native rotation_mode_convert bake=False", native_convert(False), True, args.repeats))
    contenders += [("ours KEYS", ours_convert("KEYS"), False, args.repeats),
                   ("ours ADAPTIVE 0.1 deg", ours_convert("ADAPTIVE"), False, args.repeats),
                   ("bare bulk I/O, same attributes (no maths)", bare_io_same_attributes, False, args.repeats),
                   ("bare bulk I/O, co only (no maths)", bare_io, False, args.repeats)]
    timings = {}
    rows = []
    for label, function, pose_mode, repeats in contenders:
        seconds, result, state, _ = run_contender(dense_rig, function, pose_mode, repeats)
        timings[label] = seconds
        note = ""
        if isinstance(result, conversion.ConversionReport):
            skipped = len(result.skipped)
            worst = result.worst
            note = f"own report: worst {worst.worst_deviation_deg:.2g} deg" if worst else "nothing converted"
            if skipped:
                note += f", {skipped} skipped"
                failures.append(f"{label}: {skipped} targets skipped")
        note += left_behind(state)
        rows.append((label, seconds, state, note.strip()))

    ours = timings["ours KEYS"]
    print(f"  {'contender':<42}{'seconds':>9}{'vs ours KEYS':>14}{'keyed frames':>14}  notes")
    for label, seconds, state, note in rows:
        print(f"  {label:<42}{seconds:9.3f}{seconds / ours:13.2f}x{state['keyed_frames']:14d}  {note}")
    bare = timings["bare bulk I/O, same attributes (no maths)"]
    bare_co = timings["bare bulk I/O, co only (no maths)"]
    print(f"  ours KEYS / bare bulk I/O of the same attributes: {ours / bare:.2f}x "
          f"(/ co-only I/O: {ours / bare_co:.2f}x; the same attributes cost {bare / bare_co:.2f}x co only)")

    print("\n  Goals" + (" (set for the full 50 bones x 1000 frames; --quick is a smoke test)" if args.quick else ""))
    speed_goal_failed = False
    if has_native:
        native = timings["native rotation_mode_convert bake=False"]
        passed = ours * GOAL_NATIVE_RATIO <= native
        print(f"  ours KEYS >= {GOAL_NATIVE_RATIO:g}x faster than the native converter (bake=False): ours "
              f"{ours:.3f} s, native {native:.3f} s ({native / ours:.2f}x)  {verdict(passed)}")
        speed_goal_failed |= not passed
    else:
        print(f"  ours KEYS >= {GOAL_NATIVE_RATIO:g}x faster than the native converter: n/a (no "
              f"anim.rotation_mode_convert in bpy {bpy.app.version_string})")
    print("  Not goals (issue 3 ended blocked on them), for the record:")
    if has_rigify:
        rigify = timings["Rigify pose.convert_rotation (once)"]
        print(f"    ours KEYS vs Rigify: {rigify / ours:.1f}x faster (the same-attribute I/O alone is "
              f"{rigify / bare:.0f}x faster than Rigify; issue 3 asked {GOAL_RIGIFY_RATIO:g}x)")
    print(f"    ours KEYS / the bare bulk I/O of the same attributes: {ours / bare:.2f}x "
          f"(issue 3 asked {GOAL_BARE_IO_RATIO:g}x)")
    if speed_goal_failed:
        failures.append("a speed goal")
    return speed_goal_failed


def fidelity_part(bone_count, last_frame, sparse_rig, has_native, failures):
    """Part 2, fidelity."""
    print(f"\n2. Fidelity: {bone_count} bones x {last_frame} frames, quaternion keys every 5 frames, "
          f"QUATERNION -> {TARGET_MODE}; deviation from the original at every frame and half frame, "
          "by Blender's evaluation (frame_set + matrix_basis)")
    frames = sample_frames(last_frame)
    obj, names = build_rig(*sparse_rig)
    start = time.perf_counter()
    before = blender_pose(obj, names, frames)
    measure_seconds = time.perf_counter() - start
    print(f"  ({len(names)} bones x {len(frames)} samples measured in {measure_seconds:.2f} s; "
          f"{outcome_keys(obj, names)} quaternion keyed frames before)")
    fidelity = [("ours ADAPTIVE 0.1 deg", ours_convert("ADAPTIVE"), False),
                ("ours KEYS", ours_convert("KEYS"), False)]
    if has_native:
        fidelity += [("native bake=False", native_convert(False), True),
                     ("native bake=True", native_convert(True), True)]
    print(f"  {'contender':<26}{'seconds':>9}{'key points':>12}{'keyed frames':>14}{'worst deg':>12}"
          f"{'at frame':>10}{'mean deg':>11}  notes")
    measured = {}
    for label, function, pose_mode in fidelity:
        seconds, result, state, (obj, names) = run_contender(sparse_rig, function, pose_mode, 1)
        after = blender_pose(obj, names, frames)
        deviation = angle_deg(before, after)  # (N, B)
        worst_sample, worst_bone = np.unravel_index(np.argmax(deviation), deviation.shape)
        worst = float(deviation[worst_sample, worst_bone])
        measured[label] = (worst, state)
        note = f"worst on {names[worst_bone]}"
        if isinstance(result, conversion.ConversionReport) and result.worst is not None:
            note += f"; own report {result.worst.worst_deviation_deg:.3g} deg"
        note += left_behind(state)
        print(f"  {label:<26}{seconds:9.3f}{state['key_points']:12d}{state['keyed_frames']:14d}{worst:12.4g}"
              f"{frames[worst_sample]:10g}{float(deviation.mean()):11.3g}  {note}")

    adaptive_worst, adaptive_state = measured["ours ADAPTIVE 0.1 deg"]
    within = adaptive_worst <= ADAPTIVE_TOLERANCE_DEG + MEASUREMENT_NOISE_DEG
    goal = "ADAPTIVE within its tolerance everywhere with fewer keys than the native bake"
    detail = (f"worst {adaptive_worst:.4g} deg (tolerance {ADAPTIVE_TOLERANCE_DEG:g}, "
              f"+{MEASUREMENT_NOISE_DEG:g} float32 allowance)")
    if has_native:
        native_points = measured["native bake=True"][1]["key_points"]
        fewer = adaptive_state["key_points"] < native_points
        passed = within and fewer
        detail += f", {adaptive_state['key_points']} key points vs {native_points}"
    else:
        passed = within
        detail += (f", {adaptive_state['key_points']} key points; no native converter here, "
                   "so only the tolerance is checked")
    print(f"\n  {goal}: {verdict(passed)} ({detail})")
    if not passed:
        failures.append("the fidelity goal")


def mocap_part(args, failures):
    """Part 3, mocap: the finer check against the grid before it."""
    if os.path.exists(MOCAP) and not args.quick:
        print(f"\n3. Mocap: ADAPTIVE {ADAPTIVE_TOLERANCE_DEG:g} deg to QUATERNION, checked where motion turns "
              "fast vs at frames and half frames only; CPU seconds, best of 3, alternating")
        for label, load in (("01_01.bvh (CMU, 120 fps, 31 bones, ZYX)", load_mocap),
                            ("fingers turning 60-178 deg a frame (8 bones, 120 frames)", fast_fingers)):
            fine, coarse, report = mocap_times(load, "QUATERNION")
            if load is load_mocap:
                passed = fine <= GOAL_MOCAP_RATIO * coarse
                judged = f"(goal <= {GOAL_MOCAP_RATIO:g}x)  {verdict(passed)}"
                if not passed:
                    failures.append("the mocap goal")
            else:
                judged = "(not a goal: checked at half frames only, this stayed 20-37 degrees off between them)"
            print(f"  {label}: finer check {fine:.3f} s, half frames only {coarse:.3f} s: {fine / coarse:.2f}x "
                  f"{judged}; {report}")
    else:
        print(f"\n3. Mocap: skipped ({MOCAP} not here, or --quick)")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 bones x 200 frames")
    parser.add_argument("--repeats", type=int, default=3, help="best of R for all but Rigify")
    parser.add_argument("--profile", action="store_true", help="always profile our KEYS conversion")
    parser.add_argument("--phases", action="store_true", help="only time our KEYS conversion phase by phase")
    parser.add_argument("--no-rigify", action="store_true", help="skip Rigify (its goal is then n/a)")
    args = parser.parse_args(argv)

    bone_count, last_frame = (10, 200) if args.quick else (50, 1000)
    dense_rig = (bone_count, last_frame, 1)
    sparse_rig = (bone_count, last_frame, 5)
    has_native = operator_exists(bpy.ops.anim.rotation_mode_convert)
    has_rigify = not args.no_rigify and enable_rigify()
    failures = []
    if args.phases:
        phase_times(dense_rig, args.repeats)
        return 0

    print(f"bpy {bpy.app.version_string}, Python {sys.version.split()[0]}, numpy {np.__version__}; "
          f"native anim.rotation_mode_convert: {'yes' if has_native else 'no'}; "
          f"Rigify pose.convert_rotation: {'yes' if has_rigify else 'no'}")

    speed_goal_failed = speed_part(args, bone_count, last_frame, dense_rig, has_native, has_rigify, failures)
    fidelity_part(bone_count, last_frame, sparse_rig, has_native, failures)
    mocap_part(args, failures)

    if args.profile or speed_goal_failed:
        profile_ours(dense_rig)

    clear_scene()
    sys.stdout.flush()
    if failures:
        print(f"\nFAILED: {', '.join(failures)}", file=sys.stderr)
        return 1
    return 0


def load_mocap():
    """CMU 01_01 as the BVH importer makes it (Euler ZYX on every frame); its animated targets."""
    clear_scene()
    with contextlib.redirect_stdout(io.StringIO()):  # the importer's progress lines
        bpy.ops.import_anim.bvh(filepath=MOCAP, rotate_mode='NATIVE')
    obj = bpy.context.selected_objects[0]
    return list(animio.targets_with_rotation_animation([obj]))


def fast_fingers():
    """8 bones keyed on every frame of 120, each turning 60 to 178 degrees from one frame to the next."""
    from rotation_doctor import rotmath

    rng = np.random.default_rng(SEED)
    frame_count, bone_count = 120, 8
    obj, names = build_rig(bone_count, frame_count, 1)
    targets = [animio.RotationTarget(obj, name) for name in names]
    for target in targets:
        axes = rng.normal(size=(frame_count, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        half = np.radians(rng.uniform(60.0, 178.0, frame_count)) / 2.0
        steps = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axes], axis=1)
        q = np.empty((frame_count, 4))
        q[0] = (1.0, 0.0, 0.0, 0.0)
        for i in range(1, frame_count):
            q[i] = rotmath.quaternion_multiply(steps[i], q[i - 1])
        animio.write_rotation(target, "QUATERNION", np.arange(1, frame_count + 1, dtype=float),
                              rotmath.continuous_track(q, "QUATERNION"))
        target.set_rotation_mode("QUATERNION")
    return targets


def mocap_times(load, to_mode, rounds=3):
    """(CPU s with the finer check, CPU s at half frames only, the finer run's summary), best of `rounds`."""
    from rotation_doctor.curvemath import keyplan

    limit = keyplan.MAX_SAMPLE_TURN_DEG
    best = {True: math.inf, False: math.inf}
    summary = ""
    try:
        for _ in range(rounds):
            for finer in (True, False):
                targets = load()
                if targets[0].rotation_mode == to_mode:
                    to_mode = "XYZ"
                keyplan.MAX_SAMPLE_TURN_DEG = limit if finer else math.inf
                start = time.process_time()
                report = conversion.convert_targets(targets, conversion.ConversionOptions(to_mode, "ADAPTIVE"))
                best[finer] = min(best[finer], time.process_time() - start)
                if finer:
                    summary = report.summary()
    finally:
        keyplan.MAX_SAMPLE_TURN_DEG = limit
    return best[True], best[False], summary


def outcome_keys(obj, names):
    return sum(len(animio.rotation_keyed_frames(animio.RotationTarget(obj, name), 'QUATERNION'))
               for name in names)


if __name__ == "__main__":
    status = main()
    if "rigify" in sys.modules or any(name.startswith("rigify.") for name in sys.modules):
        # bpy 4.2.23 as a module crashes (SIGSEGV) at process exit once Rigify has been enabled: a
        # static SpaceType destructor frees a Python-registered class after Python is gone. Leave
        # without running exit handlers, the output flushed first, so the exit status stays ours.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)
