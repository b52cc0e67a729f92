"""Speed of ``analyze --jobs 2`` against ``--jobs 1`` over several files, through the real command line.

Six copies of ../shared/data/01_01.bvh (CMU, 31 bones, 2752 frames) are analysed by
``python -m rotation_doctor analyze COPY... --json R --quiet`` once with ``--jobs 1`` (one by one, in
one process) and once with ``--jobs 2`` (two worker processes, each its own Python and bpy), in the
same run, interleaved over R rounds; each is timed best of R (wall clock, ``time.perf_counter``).
Both reports must be equal. Goal: ``--jobs 2`` at least 1.6 times faster than ``--jobs 1`` on two free
cores (the ratio cannot reach 2: each worker imports bpy, and the last file of an odd share waits).
The machine's own parallelism is printed alongside: two processes that only count, together against
one after the other (2.0 on two free cores; less when other work takes a core).

Run: ``PYTHONPATH=<folder holding rotation_doctor> .venv/bin/python benchmarks/bench_jobs.py``
(options: ``--copies N``, ``--repeats R``). Exit status 0 when the goal passes. Do not run it while the
machine is busy: it measures the spare cores.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_RATIO = 1.6
SHARED = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[2] / "shared")).resolve()
MOCAP = SHARED / "data" / "01_01.bvh"


def run(folder, copies, jobs):
    """Seconds of one command line, and its report."""
    report = folder / f"report-{jobs}.json"
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "rotation_doctor", "analyze", *map(str, copies),
                           "--jobs", str(jobs), "--json", str(report), "--quiet"],
                          cwd=folder, capture_output=True, text=True)
    seconds = time.perf_counter() - started
    if done.returncode not in (0, 1):
        sys.exit(f"--jobs {jobs} failed with status {done.returncode}: {done.stderr.strip()}")
    return seconds, json.loads(report.read_text())


def _count(n):
    total = 0
    for i in range(n):
        total += i
    return total


def machine_parallelism(n=10_000_000):
    """How much faster two CPU-bound processes run together than one after the other, now."""
    import multiprocessing

    started = time.perf_counter()
    _count(n)
    _count(n)
    one_after_the_other = time.perf_counter() - started
    with multiprocessing.Pool(2) as pool:
        started = time.perf_counter()
        pool.map(_count, [n, n])
        together = time.perf_counter() - started
    return one_after_the_other / together


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=2)
    options = parser.parse_args()
    if not MOCAP.exists():
        sys.exit(f"{MOCAP} is not here (set SHARED to the folder holding data/01_01.bvh)")
    folder = Path(tempfile.mkdtemp(prefix="rotation-doctor-bench-jobs-"))
    try:
        copies = [folder / f"take{index}.bvh" for index in range(options.copies)]
        for copy in copies:
            shutil.copyfile(MOCAP, copy)
        best = {1: float("inf"), 2: float("inf")}
        reports = {}
        for _ in range(options.repeats):
            for jobs in (1, 2):
                seconds, reports[jobs] = run(folder, copies, jobs)
                best[jobs] = min(best[jobs], seconds)
        if reports[1] != reports[2]:
            sys.exit("the reports of --jobs 1 and --jobs 2 differ")
        ratio = best[1] / best[2]
        print(f"machine: two counting processes together {machine_parallelism():.2f}x faster than one after the other")
        print(f"{options.copies} copies of {MOCAP.name}, best of {options.repeats}, {os.cpu_count()} cores: "
              f"--jobs 1 {best[1]:.2f} s, --jobs 2 {best[2]:.2f} s: {ratio:.2f}x "
              f"(goal >= {GOAL_RATIO}x) {'PASS' if ratio >= GOAL_RATIO else 'FAIL'}")
        return 0 if ratio >= GOAL_RATIO else 1
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
