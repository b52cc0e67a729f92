"""The real Blender binary (Debian trixie's 4.3, in the chroot): the CLI and the sidebar in a real GUI.

The extension is built, installed and enabled by ../shared/tools/trixie/blender-gui.sh the way a user
installs it; its command must print and report what `python -m rotation_doctor` does with the bpy
wheel. Runs in the `binary` leg of `make test` (root, RD_BLENDER_BINARY=1); skipped elsewhere.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("SHARED", REPO.parent / "shared"))
GUI_TOOL = SHARED / "tools" / "trixie" / "blender-gui.sh"

pytestmark = pytest.mark.skipif(os.environ.get("RD_BLENDER_BINARY") != "1",
                                reason="needs the trixie chroot's Blender: the `binary` leg of make test")


def _comparable(report):
    """A report without what differs between two Blenders and two runs."""
    report = json.loads(json.dumps(report))
    report.pop("blender")
    for entry in report["files"]:
        entry.pop("output", None)
        entry["path"] = Path(entry["path"]).name
        for target in entry["targets"]:
            target.pop("action")  # the glTF importer names actions differently in 4.3 and 5.0
            for key, value in target.items():
                if isinstance(value, float):
                    target[key] = round(value, 3)
    return report


def test_blender_c_rotation_doctor_reports_what_python_m_reports(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(SHARED / "data" / "AnimatedTriangle.gltf", data)
    arguments = ["convert", "AnimatedTriangle.gltf", "--to", "ZXY", "--method", "ADAPTIVE", "--quiet"]
    binary = subprocess.run(["bash", str(GUI_TOOL), "cmd", str(REPO), str(data), "--", "-b", "-c", "rotation_doctor",
                             *arguments, "-o", "binary.blend", "--json", "binary.json"],
                            capture_output=True, text=True, timeout=600)
    assert binary.returncode == 0, binary.stdout[-3000:] + binary.stderr[-3000:]
    module = subprocess.run([sys.executable, "-m", "rotation_doctor", *arguments, "-o", "module.blend",
                             "--json", "module.json"], cwd=data, capture_output=True, text=True, timeout=300)
    assert module.returncode == 0, module.stderr
    from_binary = json.loads((data / "binary.json").read_text())
    from_module = json.loads((data / "module.json").read_text())
    assert from_binary["blender"].startswith("4.3")
    assert _comparable(from_binary) == _comparable(from_module)
    summary = [line for line in module.stdout.splitlines() if line.startswith("AnimatedTriangle.gltf:")]
    assert summary and summary[0] in binary.stdout
    assert (data / "binary.blend").exists()


def test_blender_c_bad_usage_exits_2_with_one_line(tmp_path):
    done = subprocess.run(["bash", str(GUI_TOOL), "cmd", str(REPO), str(tmp_path), "--", "-b", "-c",
                           "rotation_doctor", "convert", "missing.blend", "--to", "XYZ", "--in-place"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 2
    assert "error: missing.blend: no such file" in done.stderr + done.stdout
    assert "Traceback" not in done.stderr + done.stdout


def test_the_sidebar_in_a_real_gui_analyzes_jumps_undoes_and_redoes_on_real_input(tmp_path):
    """tools/gui_screenshots.py in Blender 4.3 under Xvfb: real mouse clicks on Analyze and on findings, a
    finding beyond frame 900 scrolled into the Timeline's view, and for Fix, Convert and Re-bake a real
    Ctrl+Z that brings back the curves and the panels' texts, and a real Ctrl+Shift+Z the result; a
    conversion started as its button does and cancelled with a real Esc leaves everything as it was."""
    done = subprocess.run(["bash", str(GUI_TOOL), "run", str(REPO), str(REPO / "tools" / "gui_screenshots.py"),
                           str(tmp_path)], capture_output=True, text=True, timeout=900,
                          env={**os.environ, "SIZE": "1600x1300", "GUI_TIMEOUT": "600"})
    status = (tmp_path / "status.txt").read_text() if (tmp_path / "status.txt").exists() else ""
    log = (tmp_path / "blender.log").read_text(errors="replace") if (tmp_path / "blender.log").exists() else ""
    assert done.returncode == 0 and "DONE" in status, status + done.stderr[-2000:]
    assert "FAILED" not in status
    checks = ["analyze_clicked", "jump_went_to_frame", "jump_selected_bone", "timeline_bands_drawn",
              "graph_marks_drawn", "far_finding_went_to_frame", "far_finding_in_timeline_view",
              "cancel_convert_started", "cancel_convert_no_result", "cancel_convert_curves",
              "cancel_convert_modes", "cancel_convert_panel_texts"]
    for operation in ("fix", "convert", "rebake"):
        checks += [f"{operation}_{what}" for what in ("ran", "result_shown", "changed_curves", "undo_curves",
                                                      "undo_panel_texts", "undo_sidebar_pixels", "redo_curves",
                                                      "redo_panel_texts")]
    for check in checks:
        assert f"CHECK {check} ok" in status, status
    assert "Traceback" not in log
    assert (tmp_path / "sidebar.png").stat().st_size > 10_000
