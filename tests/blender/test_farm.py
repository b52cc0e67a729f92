"""The command line on a farm: tasks that a manager may retry, kill or run twice, merged at the end.

The shipped Open Job Description template (farm/deadline-bundle/template.yaml, AWS Deadline Cloud's job
format) runs here with `openjd run` (openjd-cli, pinned in tools/requirements-5.0.txt); where openjd is
missing those tests are skipped with the reason, except in CI (CI=true) on a leg whose requirements pin
it (5.0), where that is a failure.
Every other case runs the real command line in a subprocess.
"""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import bpy
import numpy as np
import pytest

import rigs
from ci_policy import skip_or_fail_in_ci, skip_or_fail_without_node
from test_batch import InputsUntouched, SHARED_DATA, assert_one_error, error_lines, pause_at, run_module  # noqa: F401

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "farm" / "deadline-bundle" / "template.yaml"
OPENJD = shutil.which("openjd", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))


@pytest.fixture(autouse=True)
def scene(empty_scene):
    """Every test here starts from an empty scene (the files are made in it)."""
    yield empty_scene


def openjd_is_pinned_for_this_leg():
    """Whether the requirements of this bpy version's leg (tools/requirements-*.txt) install openjd-cli."""
    pin = f"bpy=={bpy.app.version_string.split()[0]}"
    for requirements in (ROOT / "tools").glob("requirements-*.txt"):
        lines = requirements.read_text().split()
        if pin in lines:
            return any(line.startswith("openjd-cli==") for line in lines)
    return False


def needs_openjd():
    if OPENJD is not None:
        return
    if not openjd_is_pinned_for_this_leg():  # one leg is enough for a template; the others do not install it
        pytest.skip(f"openjd-cli is not installed, nor pinned for bpy {bpy.app.version_string.split()[0]}'s leg "
                    "(tools/requirements-5.0.txt pins it)")
    skip_or_fail_in_ci("openjd-cli is not installed (tools/requirements-5.0.txt pins it): the job template "
                       "cannot run")


def make_shots(folder, count, unreadable=()):
    """`count` small .blend files (each a spin of its own), and the named files that are not .blend
    files inside; their paths, sorted."""
    folder.mkdir(parents=True, exist_ok=True)
    for index in range(count):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        spinner = rigs.new_empty(f"Spinner{index}")
        rigs.key_rotation(spinner, "XYZ", [1, 20, 40], np.radians([(10, 80 + index, 0), (20, 85, 180), (30, 89, 360)]))
        rig = rigs.new_armature(["Arm"])
        rigs.key_rotation(rig.pose.bones["Arm"], "QUATERNION", [1, 10, 20],
                          [(1, 0, 0, 0), (0.7, 0.7, 0, 0), (-0.7, -0.6, 0.1, 0)])
        bpy.ops.wm.save_as_mainfile(filepath=str(folder / f"shot{index:03d}.blend"))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    for name in unreadable:
        (folder / name).write_text("not a blend file\n")
    return sorted(folder.glob("*.blend"))


def openjd_run(params, *options, **popen):
    command = [OPENJD, "run", str(TEMPLATE), *options]
    for key, value in params.items():
        command += ["-p", f"{key}={value}"]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **popen)


def farm_params(tmp_path, shots, count, per_task=4, **more):
    return {"BlenderExecutable": sys.executable, "LaunchArgs": "-m rotation_doctor", "ShotsDir": shots,
            "ReportsDir": tmp_path / "parts", "MergedReport": tmp_path / "merged.json", "FileCount": count,
            "FilesPerTask": per_task, **more}


def test_the_shipped_template_passes_openjd_check():
    needs_openjd()
    done = subprocess.run([OPENJD, "check", str(TEMPLATE)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_template_over_21_files_4_per_task_merges_into_the_report_of_one_analyze(tmp_path):
    needs_openjd()
    shots = make_shots(tmp_path / "shots", 20, unreadable=["broken.blend"])
    assert len(shots) == 21
    process = openjd_run(farm_params(tmp_path, tmp_path / "shots", len(shots)), "--step", "Merge",
                         "--run-dependencies", cwd=tmp_path)
    log, _ = process.communicate(timeout=900)
    assert process.returncode == 0, log
    # Six chunk tasks and the merge, each run once and each done: the unreadable file failed no task
    assert len(re.findall(r"exited with code: 0 ", log)) == 7 and "exited with code: 1" not in log, log
    parts = sorted(p.name for p in (tmp_path / "parts").iterdir())
    assert parts == [f"part-{index:05d}.json" for index in range(6)]

    single = tmp_path / "single.json"
    done = run_module("analyze", *shots, "--keep-going", "--json", single, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    merged, one = json.loads((tmp_path / "merged.json").read_text()), json.loads(single.read_text())
    assert merged == one  # (no timing field is in a report)
    broken = [file for file in merged["files"] if "error" in file]
    assert [Path(file["path"]).name for file in broken] == ["broken.blend"]
    assert merged["summary"]["files"] == 21 and merged["summary"]["files_with_errors"] == 1
    assert merged["summary"]["targets"] == 40


def test_a_task_killed_and_run_again_writes_the_same_part_byte_for_byte(tmp_path):
    needs_openjd()
    shots = make_shots(tmp_path / "shots", 8)
    params = farm_params(tmp_path, tmp_path / "shots", len(shots))
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    environment = {**os.environ, "TMPDIR": str(scratch)}
    first = openjd_run(params, "--step", "Chunks", "--task-param", "FirstFile=5", env=environment)
    assert first.communicate(timeout=600)[0] and first.returncode == 0
    part = tmp_path / "parts" / "part-00001.json"
    original = part.read_bytes()
    part.unlink()

    again = openjd_run(params, "--step", "Chunks", "--task-param", "FirstFile=5", env=environment)
    task = None
    for line in again.stdout:  # the farm kills the task when the first of its four files is done
        started = re.search(r"Command started as pid: (\d+)", line)
        task = int(started.group(1)) if started else task
        if "shot004.blend: " in line:  # as a farm cancels a task: its whole process group
            group = os.getpgid(task)
            assert group != os.getpgid(0)
            os.killpg(group, signal.SIGKILL)
            break
    again.communicate(timeout=600)
    assert again.returncode != 0 and not part.exists()  # killed before its part was whole: no part

    rerun = openjd_run(params, "--step", "Chunks", "--task-param", "FirstFile=5", env=environment)
    log, _ = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, log
    assert part.read_bytes() == original
    assert not [p for p in (tmp_path / "parts").iterdir() if p.name.startswith(".")]  # no temporary left
    # the killed task's folder (and its Blender's, inside it) went with the next run; OpenJD's own is the farm's
    assert [p.name for p in scratch.iterdir()] == ["OpenJD"]


def test_the_flamenco_job_type_s_commands_run_as_compiled_give_the_report_of_one_analyze(tmp_path):
    # No Flamenco Manager here: the job type compiled by the stand-in of its author API
    # (tests/core/test_flamenco_job_type.py), then each task's commands run in the order of their dependencies.
    node = shutil.which("node")
    if node is None:
        skip_or_fail_without_node("node is not installed: the Flamenco job type cannot be compiled here")
    shots = make_shots(tmp_path / "shots", 5, unreadable=["broken.blend"])
    settings = {"blender_executable": sys.executable, "launch_args": "-m rotation_doctor",
                "shots_dir": str(tmp_path / "shots"), "reports_dir": str(tmp_path / "parts"),
                "merged_report": str(tmp_path / "merged.json"), "file_count": len(shots), "files_per_task": 2}
    compiled = subprocess.run([node, str(ROOT / "tests" / "core" / "flamenco_stand_in.js"),
                               str(ROOT / "farm" / "flamenco" / "rotation-doctor.js"), json.dumps(settings)],
                              capture_output=True, text=True, timeout=60)
    assert compiled.returncode == 0, compiled.stderr
    tasks, done_tasks = json.loads(compiled.stdout)["tasks"], set()
    assert len(tasks) == 4  # three chunks of two, then the merge
    for task in tasks:
        assert set(task["dependencies"]) <= done_tasks
        for command in task["commands"]:
            assert command["name"] == "exec"
            done = subprocess.run([command["parameters"]["exe"], *command["parameters"]["args"]], cwd=tmp_path,
                                  capture_output=True, text=True, timeout=600)
            assert done.returncode == 0, done.stderr
        done_tasks.add(task["name"])
    single = tmp_path / "single.json"
    assert run_module("analyze", *shots, "--keep-going", "--json", single, "--quiet", cwd=tmp_path).returncode == 0
    assert json.loads((tmp_path / "merged.json").read_text()) == json.loads(single.read_text())


@pytest.mark.parametrize("command, extra", [
    ("convert", "--to QUATERNION --method KEYS"), ("fix", ""), ("rebake", "--interpolation SLERP"), ("simplify", ""),
    ("bake", ""), ("cleanup", "--tolerance 0.2")])
def test_every_editing_subcommand_runs_as_a_task_with_its_edited_files_beside_the_parts(tmp_path, command, extra):
    shots = make_shots(tmp_path / "shots", 2, unreadable=["broken.blend"])
    with InputsUntouched(*shots):
        done = run_module("task", command, tmp_path / "shots", tmp_path / "parts", "--first", 1, "--per-task", 4,
                          "--extra", extra, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    part = json.loads((tmp_path / "parts" / "part-00000.json").read_text())
    assert part["command"] == command and [Path(f["path"]).name for f in part["files"]] == [p.name for p in shots]
    assert "cannot be read" in part["files"][0]["error"] and part["summary"]["files_with_errors"] == 1
    assert [Path(f["output"]).name for f in part["files"][1:]] == [p.name for p in shots[1:]]
    assert sorted(p.name for p in (tmp_path / "parts" / "edited").iterdir()) == [p.name for p in shots[1:]]


def test_a_task_refuses_extra_arguments_that_would_move_its_outputs(tmp_path):
    make_shots(tmp_path / "shots", 1)
    refused = run_module("task", "fix", tmp_path / "shots", tmp_path / "parts", "--first", 1, "--per-task", 4,
                         "--extra", "--json x.json", cwd=tmp_path)
    assert_one_error(refused, "--extra may not hold --json")
    assert not (tmp_path / "parts" / "part-00000.json").exists()


# --- merge on a farm: a folder of parts, some missing ------------------------------------------------

@pytest.fixture
def parts(tmp_path):
    """A folder with the parts of tasks 0 and 2 of four (tasks 1 and 3 failed), from analyze runs."""
    shots = make_shots(tmp_path / "shots", 3)
    folder = tmp_path / "parts"
    folder.mkdir()
    for index, shot in zip((0, 2), shots):
        done = run_module("analyze", shot, "--json", folder / f"part-{index:05d}.json", "--quiet", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    (folder / ".part-00001.json.123-abcd.tmp.json").write_text("{half a part")  # a killed task's temporary
    return folder


def test_merge_of_a_folder_names_the_missing_parts_in_the_report_and_the_exit_status(parts, tmp_path):
    merged = tmp_path / "merged.json"
    done = run_module("merge", parts, "--expect", "7/2", "--json", merged, cwd=tmp_path)
    assert done.returncode == 3, done.stderr
    assert "2 parts of 4 missing" in done.stderr and "part-00001.json, part-00003.json" in done.stderr
    report = json.loads(merged.read_text())
    assert report["missing_parts"] == ["part-00001.json", "part-00003.json"]
    assert report["summary"]["files"] == 2
    whole = run_module("merge", parts, "--expect", "3", cwd=tmp_path)
    assert whole.returncode == 3 and "1 part of 3 missing (their tasks failed or did not run): part-00001.json" \
        in whole.stderr
    assert run_module("merge", parts, cwd=tmp_path).returncode == 0  # without --expect: what is there
    assert_one_error(run_module("merge", parts, "--expect", "many", cwd=tmp_path), "--expect takes a number")
    assert_one_error(run_module("merge", parts, "--json", parts / "merged.json", cwd=tmp_path),
                     "in a folder of parts being merged")


def test_merge_refuses_nan_and_infinity_naming_the_part(parts, tmp_path):
    text = (parts / "part-00000.json").read_text()
    for constant in ("NaN", "Infinity", "-Infinity"):
        bad = tmp_path / f"bad-{constant}.json"
        bad.write_text(re.sub(r'"keys": \d+', f'"keys": {constant}', text, count=1))
        merged = tmp_path / "merged.json"
        assert_one_error(run_module("merge", parts / "part-00000.json", bad, "--json", merged, cwd=tmp_path),
                         bad.name, f"{constant.lstrip('-')} is not a JSON number")
        assert not merged.exists()


@pytest.mark.parametrize("damage, words", [
    (lambda r: r["files"].append(7), "files[1] is not an object"),
    (lambda r: r["files"][0].pop("path"), "files[0] has no path"),
    (lambda r: r["files"][0].update(targets={"a": 1}), "files[0].targets is not a list of objects"),
    (lambda r: r["files"][0]["targets"][0].pop("quaternion_flips"), "targets[0].quaternion_flips is not a list"),
    (lambda r: r["files"][0]["targets"][0].update(euler_discontinuities=[3]), "an entry without a frame"),
    (lambda r: r.update(summary=[]), "its summary is not an object"),
])
def test_a_malformed_part_is_refused_naming_the_file_and_what_is_wrong(parts, tmp_path, damage, words):
    report = json.loads((parts / "part-00000.json").read_text())
    damage(report)
    bad = parts / "part-00001.json"
    bad.write_text(json.dumps(report))
    done = run_module("merge", parts, cwd=tmp_path)
    assert_one_error(done, "part-00001.json: a malformed report", words)
    assert "internal error" not in done.stderr


def test_a_fifo_among_the_parts_or_the_inputs_is_refused_before_anything_reads_it(parts, tmp_path):
    os.mkfifo(parts / "part-00001.json")
    assert_one_error(run_module("merge", parts, cwd=tmp_path), "part-00001.json", "not a regular file")
    fifo = tmp_path / "pipe.blend"
    os.mkfifo(fifo)
    for command in (["analyze", fifo], ["convert", fifo, "--to", "XYZ", "-o", tmp_path / "out.blend"]):
        done = run_module(*command, cwd=tmp_path)  # (would hang forever in the loader: the timeout fails it)
        assert_one_error(done, "pipe.blend: is a FIFO (named pipe), not a regular file: refused before loading")
    assert not (tmp_path / "out.blend").exists()


def test_keep_going_records_an_unreadable_file_and_exits_0_so_the_farm_does_not_retry(tmp_path):
    good, *_ = make_shots(tmp_path / "shots", 1)
    broken = tmp_path / "shots" / "broken.blend"
    broken.write_text("not a blend file")
    report = tmp_path / "r.json"
    assert run_module("analyze", good, broken, "--json", report, "--quiet", cwd=tmp_path).returncode == 2
    done = run_module("analyze", good, broken, "--keep-going", "--json", report, "--quiet", cwd=tmp_path)
    assert done.returncode == 0 and len(error_lines(done)) == 1, done.stderr
    assert json.loads(report.read_text())["summary"]["files_with_errors"] == 1
    for command in (["convert", broken, "--to", "XYZ"], ["fix", broken], ["simplify", broken]):
        done = run_module(*command, "-o", tmp_path / "out.blend", "--json", report, "--keep-going", cwd=tmp_path)
        assert done.returncode == 0 and "broken.blend: cannot be read" in done.stderr, done.stderr
        entry = json.loads(report.read_text())["files"][0]
        assert entry["path"] == str(broken) and "cannot be read" in entry["error"]
        assert not (tmp_path / "out.blend").exists()
    # the run itself broken (an output that cannot be written) still fails the task
    assert run_module("convert", good, "--to", "XYZ", "-o", tmp_path / "nowhere" / "out.blend", "--keep-going",
                      cwd=tmp_path).returncode == 2


# --- outputs are never written through a symbolic link --------------------------------------------

EDITS = {"convert": ["--to", "QUATERNION"], "fix": [], "rebake": ["--interpolation", "SLERP"], "simplify": [],
         "bake": [], "cleanup": []}
CASES = ([("analyze", [], "--json")] + [(name, extra, option) for name, extra in EDITS.items()
                                         for option in ("-o", "--json")] + [("merge", [], "--json")])


@pytest.mark.parametrize("command, extra, option", CASES)
def test_an_output_that_is_a_symbolic_link_is_refused_and_its_target_is_unchanged(tmp_path, command, extra, option):
    shot, *_ = make_shots(tmp_path / "shots", 1)
    precious = tmp_path / "precious.txt"
    precious.write_text("a studio's file, not a .blend\n")
    link = tmp_path / ("planted.json" if option == "--json" else "planted.blend")
    link.symlink_to(precious)
    arguments = [command, shot, *extra]
    if command == "merge":
        report = tmp_path / "r.json"
        assert run_module("analyze", shot, "--json", report, "--quiet", cwd=tmp_path).returncode == 0
        arguments = ["merge", report]
    elif command != "analyze" and option == "--json":
        arguments += ["-o", tmp_path / "out.blend"]
    with InputsUntouched(precious, shot):
        done = run_module(*arguments, option, link, cwd=tmp_path)
    assert_one_error(done, f"{link}: {option} is a symbolic link", "outputs are never written through a link")
    assert link.is_symlink() and precious.read_text() == "a studio's file, not a .blend\n"
    assert not (tmp_path / "out.blend").exists()


def test_a_farm_part_that_is_a_symbolic_link_is_refused(tmp_path):
    make_shots(tmp_path / "shots", 1)
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me\n")
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "part-00000.json").symlink_to(precious)
    done = run_module("task", "analyze", tmp_path / "shots", tmp_path / "parts", "--first", 1, "--per-task", 4,
                      cwd=tmp_path)
    assert_one_error(done, "part-00000.json: --json is a symbolic link")
    assert precious.read_text() == "keep me\n"


# --- a full disk ---------------------------------------------------------------------------------------

@pytest.fixture
def full_disk(tmp_path):
    """A 1 MiB tmpfs with 16 KB left (needs root to mount; skipped otherwise)."""
    folder = tmp_path / "full"
    folder.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(folder)],
                                           capture_output=True).returncode != 0:
        pytest.skip("mounting a small tmpfs needs root")
    try:
        (folder / "filler").write_bytes(b"\0" * (1024 * 1024 - 16 * 1024))
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


def fill_up(folder):
    try:
        with open(folder / "filler", "ab") as filler:
            while True:
                filler.write(b"\0" * 4096)
                filler.flush()
    except OSError:
        pass


def test_a_full_disk_says_no_space_left_and_where(tmp_path, full_disk):
    shot, *_ = make_shots(tmp_path / "shots", 1)
    # a save that starts and runs out of space (Blender 4.2 says "No such file or directory" then)
    done = run_module("convert", shot, "--to", "QUATERNION", "-o", full_disk / "out.blend", "--quiet", cwd=tmp_path)
    assert_one_error(done, f"out.blend: cannot be written (no space left on the device of {full_disk})")
    fill_up(full_disk)
    done = run_module("analyze", shot, "--json", full_disk / "r.json", "--quiet", cwd=tmp_path)
    assert_one_error(done, f"r.json: cannot be written (no space left on the device of {full_disk})")
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]


# --- --jobs workers stop when their parent dies ------------------------------------------------------

def workers_alive(folder_word):
    """Pids of our processes whose command line names `folder_word` (a --jobs worker's private folder)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes().split(b"\0")
                state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state != "Z" and any(folder_word.encode() in part for part in command):
                alive.append(int(entry.name))
    return alive


@pytest.mark.skipif(not (SHARED_DATA / "01_01.bvh").exists() and os.environ.get("CI") != "true",
                    reason="../shared/data is not here")
def test_a_jobs_parent_killed_with_sigkill_leaves_no_worker_and_the_next_run_no_folder(tmp_path, pause_at):
    copies = []
    for index in range(6):
        copies.append(tmp_path / f"take{index}.bvh")
        copies[-1].write_bytes((SHARED_DATA / "01_01.bvh").read_bytes())
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    environment = {**os.environ, "TMPDIR": str(scratch)}
    paused, wait_until_paused = pause_at("loaded:2")  # the parent or its worker, each with a file loaded
    parent = subprocess.Popen([sys.executable, "-m", "rotation_doctor", "analyze", *map(str, copies), "--jobs", "2"],
                              cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                              env={**paused, "TMPDIR": str(scratch)})
    wait_until_paused(parent)
    assert workers_alive(str(scratch)), "the worker should be running"
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 5.0
    while workers_alive(str(scratch)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not workers_alive(str(scratch)), "a worker ran on for nobody"
    assert list(scratch.iterdir())  # the killed parent could not remove its folder ...
    done = subprocess.run([sys.executable, "-m", "rotation_doctor", "analyze", *map(str, copies[:2]), "--jobs", "2",
                           "--quiet"], cwd=tmp_path, capture_output=True, text=True, env=environment, timeout=600)
    assert done.returncode == 0, done.stderr
    assert not list(scratch.iterdir())  # ... the next run did


def test_a_worker_whose_parent_is_gone_ends_by_itself_where_the_kernel_does_not_end_it(tmp_path):
    # The fallback of PR_SET_PDEATHSIG: a child started without it, told its parent's pid, ends when it dies.
    script = ("import os, subprocess, sys, time\n"
              "child = subprocess.Popen([sys.executable, '-c', 'from rotation_doctor.cli import farm; import time; "
              "farm.watch_parent(0.05); time.sleep(60)'], env={**os.environ, 'ROTATION_DOCTOR_PARENT': str(os.getpid())})\n"
              "print(child.pid, flush=True)\n"
              "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{child}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            break
        if state == "Z":
            break
        time.sleep(0.05)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the child ran on after its parent died")
