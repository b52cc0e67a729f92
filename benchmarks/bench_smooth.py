"""Smoothing real motion capture: ``smooth.smooth_targets`` against Blender's ``graph.butterworth_smooth``
and against per-channel Euler Butterworth, on the same curves, in one run.

``../shared/data/01_01.bvh`` (CMU, 120 fps, 31 bones, its own Euler orders, keys on every frame) is
imported fresh for each contender and jittered the same way (seeded: a random turn of ``--noise``
degrees on every frame of every bone, written back continuous with its keys), then smoothed at
``--cutoff`` Hz, order ``--order``:

- ours: ``smooth.smooth_targets`` (the rotation filtered, cap ``--cap`` degrees, keys every frame);
- Blender's: ``graph.butterworth_smooth`` on every rotation curve (a GRAPH_EDITOR area override);
- the baseline: each Euler channel filtered on its own, forwards and backwards (``curvemath.smoothing``'s
  filter, the per-channel way every other tool smooths), written back.

For each: the time of the call alone (best of ``--rounds``, each on a fresh import; the baseline's is
not timed, it is the figures' baseline; ours is also printed without its measurement, the time it spends
sampling the original and what each write plays, which Blender's smoother does not do), the worst angle between the played rotation before and after
measured with Blender's own evaluation (``scene.frame_set`` at every quarter frame and random sub-frames),
the angular acceleration's RMS after against before (jitter left, at the frames), and Euler
discontinuities (wraps, branch flips) added. Goals: ours within the cap, the jitter at least halved,
nothing added, and at least as fast as ``graph.butterworth_smooth``.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_smooth.py``.
Exit status 0 when every goal passes, 1 otherwise.
"""

import argparse
import contextlib
import functools
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rotation-doctor-bench-"))

import numpy as np  # noqa: E402

import bpy  # noqa: E402

from rotation_doctor import animio, rotmath  # noqa: E402
from rotation_doctor.curvemath import smoothing  # noqa: E402
from rotation_doctor.operations import smooth  # noqa: E402
from rigs_for_benchmarks import evaluated_rotations, run_on_rotation_keys  # noqa: E402

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "data" / "01_01.bvh"


def stored(target):
    keys = animio.read_rotation_keys(target)
    return keys.channels[0].frames.copy(), np.stack([channel.co[:, 1] for channel in keys.channels], axis=-1)


def jittered_mocap(path, noise_deg, seed):
    """A fresh scene with the file imported, every bone jittered (seeded), and its targets."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=str(path), rotate_mode="NATIVE", update_scene_fps=True)
    rig = bpy.context.view_layer.objects.active
    rng = np.random.default_rng(seed)
    targets = list(animio.targets_with_rotation_animation([rig]))
    for target in targets:
        frames, values = stored(target)
        noise = rng.normal(scale=np.radians(noise_deg), size=(len(frames), 3))
        angle = np.linalg.norm(noise, axis=-1, keepdims=True)
        turn = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * noise / angle], axis=-1)
        q = rotmath.quaternion_multiply(turn, rotmath.to_quaternion(values, target.rotation_mode))
        animio.write_rotation(target, target.rotation_mode, frames,
                              smoothing.values_near(q, values, target.rotation_mode), remove_other_modes=False)
    return rig, targets


def played(rnas, frames):
    return evaluated_rotations(rnas, frames)


@contextlib.contextmanager
def time_spent_measuring(spent):
    """Add to spent[0] the seconds smooth_targets spends measuring: sampling the original, then what each
    write plays (``smooth._sampled_before``, ``smooth._measured``), and ``played.PlayedMotion`` (NLA, sharers)."""
    patched = [(smooth, "_sampled_before"), (smooth, "_measured"), (smooth.pipeline, "_played_motion")]
    originals = [getattr(owner, name) for owner, name in patched]

    def timed(function):
        @functools.wraps(function)
        def call(*args, **kwargs):
            started = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[0] += time.perf_counter() - started
        return call

    for (owner, name), original in zip(patched, originals):
        setattr(owner, name, timed(original))
    try:
        yield
    finally:
        for (owner, name), original in zip(patched, originals):
            setattr(owner, name, original)


def run_blender(rig, cutoff, order):
    seconds, _ = run_on_rotation_keys(rig, "butterworth_smooth", cutoff_frequency=cutoff, filter_order=order,
                                      blend=1.0, blend_in_out=0)
    return seconds


def run_per_channel(targets, cutoff, order):
    scene = bpy.context.scene
    sos = smoothing.butterworth_sos(order, cutoff, scene.render.fps / scene.render.fps_base)
    for target in targets:
        frames, values = stored(target)
        animio.write_rotation(target, target.rotation_mode, frames, smoothing.filtfilt(sos, values),
                              remove_other_modes=False)


def contender(name, args, call):
    """(best seconds or None, figures) of `call(rig, targets)` over fresh jittered imports."""
    best, figures = None, None
    for _ in range(args.rounds if name != "per-channel Euler" else 1):
        rig, targets = jittered_mocap(args.file, args.noise, args.seed)
        rnas = [target.rna for target in targets]
        keyed, _ = stored(targets[0])
        rng = np.random.default_rng(0)
        frames = np.unique(np.concatenate([np.arange(keyed[0], keyed[-1] + 1e-9, 0.25),
                                           rng.uniform(keyed[0], keyed[-1], args.random)]))
        before, at_keys = played(rnas, frames), played(rnas, keyed)
        discontinuities = {t.label: len(rotmath.euler_discontinuities(stored(t)[1], t.rotation_mode, keyed).index)
                           for t in targets}
        seconds = call(rig, targets)
        best = seconds if best is None or (seconds is not None and seconds < best) else best
        worst = rotmath.angle_between(before, played(rnas, frames)).max()
        ratio = smoothing.angular_acceleration_rms(played(rnas, keyed)) / smoothing.angular_acceleration_rms(at_keys)
        added = sum(max(0, len(rotmath.euler_discontinuities(stored(t)[1], t.rotation_mode, keyed).index)
                        - discontinuities[t.label]) for t in targets)
        figures = (worst, ratio, added, len(targets), len(keyed))
    return best, figures


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--file", type=Path, default=MOCAP)
    parser.add_argument("--cutoff", type=float, default=6.0)
    parser.add_argument("--order", type=int, default=2)
    parser.add_argument("--cap", type=float, default=3.0)
    parser.add_argument("--noise", type=float, default=0.7, help="jitter added, degrees (default 0.7)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--random", type=int, default=2000, help="random sub-frames checked")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    splits = []  # per round of ours: (seconds, of which measuring)

    def ours(rig, targets):
        spent = [0.0]
        with time_spent_measuring(spent):
            started = time.perf_counter()
            report = smooth.smooth_targets(targets, smooth.SmoothOptions(cutoff_hz=args.cutoff, order=args.order,
                                                                         cap_deg=args.cap))
            seconds = time.perf_counter() - started
        assert len(report.smoothed) == len(targets), report.summary()
        splits.append((seconds, spent[0]))
        return seconds

    results = {}
    for name, call in (("smooth_targets", ours),
                       ("graph.butterworth_smooth", lambda rig, targets: run_blender(rig, args.cutoff, args.order)),
                       ("per-channel Euler", lambda rig, targets: run_per_channel(targets, args.cutoff, args.order))):
        results[name] = contender(name, args, call)
    bones, frames = results["smooth_targets"][1][3:]
    print(f"{args.file.name}: {bones} bones, {frames} frames, jitter {args.noise:g}°, cutoff {args.cutoff:g} Hz, "
          f"order {args.order}, cap {args.cap:g}°")
    print(f"{'':26} {'seconds':>8} {'worst deg':>10} {'jitter left':>12} {'Euler discontinuities added':>28}")
    for name, (seconds, (worst, ratio, added, _, _)) in results.items():
        timing = "-" if seconds is None else f"{seconds:.3f}"
        print(f"{name:26} {timing:>8} {worst:10.3f} {ratio:12.3f} {added:28d}")
        if name == "smooth_targets":
            seconds, measuring = min(splits)
            print(f"{'  without its measurement':26} {seconds - measuring:8.3f}   (measuring {measuring:.3f} s of "
                  f"{seconds:.3f})")
    ours_seconds, (worst, ratio, added, _, _) = results["smooth_targets"]
    blender_seconds = results["graph.butterworth_smooth"][0]
    unmeasured = min(splits)[0] - min(splits)[1]
    print(f"without its measurement: {blender_seconds / unmeasured:.2f}x the speed of graph.butterworth_smooth "
          "(which neither measures nor caps)")
    goals = {f"within the cap ({worst:.3f} <= {args.cap:g} degrees)": worst <= args.cap + 2e-3,
             f"jitter at least halved (x{ratio:.3f})": ratio <= 0.5,
             f"no Euler discontinuity added ({added})": added == 0,
             f"at least as fast as graph.butterworth_smooth ({blender_seconds / ours_seconds:.2f}x)":
                 ours_seconds <= blender_seconds}
    for goal, passed in goals.items():
        print(f"{'PASS' if passed else 'FAIL'}: {goal}")
    return 0 if all(goals.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
