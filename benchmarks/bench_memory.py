"""Peak memory of each subcommand above the open file, per rotation key, on a crowd-sized rig.

For each size (bones x frames) a rig is built in its own process (chains of 5 bones, smooth
quaternion keys on every frame: 4 keyframe points per bone per frame) and saved; then each
subcommand runs alone through the real command line, ``python -m rotation_doctor SUB FILE -o OUT``,
under ``/usr/bin/time -f %M`` (peak resident set size of the process), and so does a process that only
opens the file. The figure of interest is the peak above the open file, divided by the keyframe
points of the rig. Goal: at most 64 bytes per key for every subcommand (issue 26), whatever the size.

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_memory.py``
(options: ``--sizes 200x5000,1000x2000``, ``--commands analyze,convert,"export-check --fix"``). The default sizes take
several minutes and up to a few GB; ``--sizes 50x1000`` is a quick look. Exit status 0 when every
figure meets the goal.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_BYTES_PER_KEY = 64
BENCHMARKS = Path(__file__).resolve().parent

#: Each subcommand and its arguments after FILE; every one writes to OUT.
COMMANDS = {
    "analyze": ["--json", "{out}.json"],
    "convert": ["--to", "XYZ", "-o", "{out}.blend"],
    "fix": ["-o", "{out}.blend"],
    "rebake": ["--interpolation", "SLERP", "-o", "{out}.blend"],
    "simplify": ["-o", "{out}.blend"],
    "cleanup": ["-o", "{out}.blend"],
    "smooth": ["-o", "{out}.blend"],
    "bake": ["-o", "{out}.blend"],
    "export-check": ["--json", "{out}.json"],
    "export-check --fix": ["--fix", "-o", "{out}.blend"],
}

#: Bake Visual bakes what constraints show: in the file it opens, every bone of the rig also has a Limit
#: Rotation constraint (limits it never reaches, so the baked motion is the keyed one), and the bake
#: replaces the rig's keys with its own. Its figure is per rotation key of the rig it bakes (the source
#: keys, 4 per bone and frame, as every other row's), not per key it writes (adaptive: far fewer).
CONSTRAINED = {"bake"}

_BUILD = """
import sys
sys.path.insert(0, {benchmarks!r})
import bpy
from rigs_for_benchmarks import build_rig
rig, names = build_rig({bones}, {frames}, 1)
for name in names if {constrained} else ():
    limit = rig.pose.bones[name].constraints.new("LIMIT_ROTATION")
    limit.use_limit_x = True
    limit.min_x, limit.max_x = -3.0, 3.0
bpy.ops.wm.save_as_mainfile(filepath={path!r})
"""

_OPEN_ONLY = "import sys, bpy; bpy.ops.wm.open_mainfile(filepath=sys.argv[1])"


def peak_kb(argv, cwd):
    """Peak resident memory in kB of one command, and its seconds and exit status."""
    started = time.perf_counter()
    done = subprocess.run(["/usr/bin/time", "-f", "PEAK %M", *argv], cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - started
    peak_lines = [line for line in done.stderr.splitlines() if line.startswith("PEAK ")]
    if not peak_lines:
        sys.exit(f"no peak memory for {argv[:4]}: {done.stderr.strip()[-400:]}")
    return int(peak_lines[-1].split()[1]), seconds, done.returncode


def build(folder, bones, frames, constrained=False):
    path = str(folder / f"rig_{bones}x{frames}{'_constrained' if constrained else ''}.blend")
    code = _BUILD.format(benchmarks=str(BENCHMARKS), bones=bones, frames=frames, path=path,
                         constrained=constrained)
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return path


def measure(folder, bones, frames, commands):
    """Print one table of the size; return whether every figure met the goal."""
    keys = bones * frames * 4
    print(f"\n{bones} bones x {frames} frames: {keys:,} rotation keys")
    print(f"{'subcommand':<18} {'peak GB':>8} {'above open GB':>14} {'B per key':>10} {'seconds':>8}  goal")
    met, opened = True, {}
    for name in commands:
        constrained = name in CONSTRAINED
        if constrained not in opened:
            path = build(folder, bones, frames, constrained)
            open_kb, open_s, _ = peak_kb([sys.executable, "-c", _OPEN_ONLY, path], folder)
            opened[constrained] = path, open_kb
            print(f"{'(constrained) ' if constrained else ''}{os.path.getsize(path) / 1e6:.0f} MB; the file "
                  f"opened alone: {open_kb / 1e6:.2f} GB, {open_s:.1f} s")
        path, open_kb = opened[constrained]
        out = str(folder / f"out_{name.replace(' ', '_')}")
        arguments = [part.format(out=out) for part in COMMANDS[name]]
        kb, seconds, status = peak_kb([sys.executable, "-m", "rotation_doctor", name.split()[0], path, *arguments,
                                       "--quiet"], folder)
        if status not in (0, 1):
            sys.exit(f"{name} failed with status {status}")
        per_key = max(kb - open_kb, 0) * 1024 / keys
        ok = per_key <= GOAL_BYTES_PER_KEY
        met &= ok
        print(f"{name:<18} {kb / 1e6:>8.2f} {(kb - open_kb) / 1e6:>14.2f} {per_key:>10.0f} {seconds:>8.1f}  "
              f"{'met' if ok else 'NOT met'}")
    return met


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="200x5000,1000x2000", help="bones x frames, comma separated")
    parser.add_argument("--commands", default=",".join(COMMANDS), help="subcommands, comma separated")
    options = parser.parse_args()
    commands = [name for name in options.commands.split(",") if name]
    unknown = sorted(set(commands) - set(COMMANDS))
    if unknown:
        parser.error(f"unknown subcommands: {', '.join(unknown)}")
    met = True
    with tempfile.TemporaryDirectory(prefix="rd_memory_") as folder:
        for size in options.sizes.split(","):
            bones, frames = (int(part) for part in size.lower().split("x"))
            met &= measure(Path(folder), bones, frames, commands)
    print(f"\ngoal: at most {GOAL_BYTES_PER_KEY} bytes per key above the open file: {'met' if met else 'NOT met'}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
