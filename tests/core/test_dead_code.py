"""No dead code: vulture at 60% confidence finds nothing unused in the tree (tests/ and the virtual
environments aside) but what tools/vulture_whitelist.py lists as read by Blender or Python, each name
under its reason. A name of ours that nothing reads is removed, or wired to where it was meant to go.

vulture is a development tool, installed in the 5.0 environment: where it is missing this skips.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# (a pattern with a wildcard is matched against the whole path, "./.venv-4.2/...": the virtual environments
# that tools/run_tests.sh makes inside the repository)
COMMAND = ["-m", "vulture", ".", "--min-confidence", "60", "--exclude", "*/.venv*,tests"]


def test_vulture_finds_nothing_unused_outside_its_whitelist():
    pytest.importorskip("vulture", reason="vulture is not installed here (a development tool)")
    found = subprocess.run([sys.executable, *COMMAND], cwd=ROOT, capture_output=True, text=True)
    assert (found.returncode, found.stdout) == (0, ""), f"vulture {' '.join(COMMAND[2:])}:\n{found.stdout}"
