"""The repository's own text files are whole: no merge left its conflict markers in them."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TEXT = {".py", ".md", ".toml", ".sh", ".txt", ".ini", ".cfg"}
SKIP = {".git", "dist", "build", "demo-output"}


def test_no_text_file_holds_merge_conflict_markers():
    found = []
    for path in ROOT.rglob("*"):
        parts = set(path.relative_to(ROOT).parts)
        if path.suffix not in TEXT or not path.is_file() or parts & SKIP or any(p.startswith(".venv") for p in parts):
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if line.startswith(("<<<<<<< ", ">>>>>>> ")) or line == "=======":
                found.append(f"{path.relative_to(ROOT)}:{number}: {line}")
    assert not found, "merge conflict markers:\n" + "\n".join(found)
