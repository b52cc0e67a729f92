"""The Flamenco job type (farm/flamenco/rotation-doctor.js) compiles a folder job into chunk tasks and a
merge task after them, under Node against a stand-in of Flamenco's `author` API written from its
documentation (tests/core/flamenco_stand_in.js). No Flamenco Manager runs here.

Node is needed: where it is missing these tests are skipped with the reason, except in CI (CI=true),
where that is a failure.
"""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from ci_policy import skip_or_fail_without_node

ROOT = Path(__file__).resolve().parents[2]
JOB_TYPE = ROOT / "farm" / "flamenco" / "rotation-doctor.js"
STAND_IN = Path(__file__).with_name("flamenco_stand_in.js")
NODE = shutil.which("node")


@pytest.fixture(scope="module", autouse=True)
def node():
    if NODE is None:
        skip_or_fail_without_node("node is not installed: the Flamenco job type cannot be compiled here")


def compiled(**settings):
    """(status, the compiled job or the error line) of the job type given these settings."""
    done = subprocess.run([NODE, str(STAND_IN), str(JOB_TYPE), json.dumps(settings)], capture_output=True,
                          text=True, timeout=60)
    return done.returncode, (json.loads(done.stdout) if done.returncode == 0 else done.stderr.strip())


FOLDERS = dict(shots_dir="/farm/shots", reports_dir="/farm/reports", merged_report="/farm/merged.json")


def test_ten_files_four_per_task_are_three_chunk_tasks_then_a_merge_that_depends_on_them():
    status, job = compiled(**FOLDERS, file_count=10)
    assert status == 0, job
    tasks = job["tasks"]
    assert [(task["name"], task["type"]) for task in tasks] == [
        ("analyze-files-1-4", "blender"), ("analyze-files-5-8", "blender"), ("analyze-files-9-10", "blender"),
        ("merge", "misc")]
    launch = ["-b", "-c", "rotation_doctor"]
    for task, first in zip(tasks, (1, 5, 9)):
        assert task["commands"] == [{"name": "exec", "parameters": {
            "exe": "{blender}", "args": [*launch, "task", "analyze", "/farm/shots", "/farm/reports", "--first",
                                         str(first), "--per-task", "4", "--extra", ""]}}]
        assert task["dependencies"] == []
    assert tasks[-1]["commands"] == [{"name": "exec", "parameters": {
        "exe": "{blender}", "args": [*launch, "merge", "/farm/reports", "--expect", "10/4", "--keep-going",
                                     "--json", "/farm/merged.json"]}}]
    assert tasks[-1]["dependencies"] == ["analyze-files-1-4", "analyze-files-5-8", "analyze-files-9-10"]


def test_an_editing_subcommand_with_its_arguments_through_python():
    status, job = compiled(**FOLDERS, file_count=3, files_per_task=2, subcommand="convert",
                           extra_args="--to QUATERNION --objects 'Rig*'", blender_executable="/opt/venv/bin/python",
                           launch_args="-m  rotation_doctor")
    assert status == 0, job
    first = job["tasks"][0]["commands"][0]["parameters"]
    assert first["exe"] == "/opt/venv/bin/python"
    # ExtraArgs stay one argument: the command line splits it (shell rules) itself, no shell runs
    assert first["args"] == ["-m", "rotation_doctor", "task", "convert", "/farm/shots", "/farm/reports", "--first", "1",
                             "--per-task", "2", "--extra", "--to QUATERNION --objects 'Rig*'"]
    assert [task["name"] for task in job["tasks"]] == ["convert-files-1-2", "convert-files-3-3", "merge"]


@pytest.mark.parametrize("settings, words", [
    (dict(file_count=4), "shots_dir, a required setting"),
    (dict(**FOLDERS, file_count=0), "file_count and files_per_task must be at least 1"),
    (dict(**FOLDERS, file_count=4, files_per_task=0), "must be at least 1"),
    (dict(**FOLDERS, file_count=4, subcommand="render"), "not one of its choices"),
])
def test_a_job_without_its_folders_or_with_counts_below_one_is_refused(settings, words):
    status, error = compiled(**settings)
    assert status == 2 and words in error, error
