#!/usr/bin/env bash
# Create (once) and reuse a virtual environment for Rotation Doctor.
#
#   tools/setup_venv.sh VENV PYTHON REQUIREMENTS
#
# VENV          folder of the virtual environment, e.g. .venv; created with PYTHON when missing.
# PYTHON        interpreter that creates it, e.g. python3.11 (python3 inside the trixie chroot).
# REQUIREMENTS  pinned requirements, e.g. tools/requirements-5.0.txt.
#
# pip runs only when the venv is new or REQUIREMENTS changed since the last successful install: a stamp
# in the venv keeps the file's SHA-256. Then a symlink named rotation_doctor in the venv's site-packages
# points at this repository, so that `VENV/bin/python -c "import rotation_doctor"` works from any folder,
# whatever the repository's folder is called.
set -euo pipefail

if [ $# -ne 3 ]; then
    sed -n '2,/^set -euo/p' "$0" | sed '$d' >&2
    exit 2
fi
VENV="$1" PYTHON="$2" REQUIREMENTS="$3"
REPO="$(cd "$(dirname "$0")/.." && pwd -P)"
STAMP="$VENV/.rotation-doctor-requirements.sha256"

[ -f "$REQUIREMENTS" ] || { echo "setup_venv: no requirements file $REQUIREMENTS" >&2; exit 2; }

if [ ! -e "$VENV/bin/python" ]; then
    command -v "$PYTHON" >/dev/null || { echo "setup_venv: $PYTHON not found (needed to create $VENV)" >&2; exit 2; }
    echo "setup_venv: creating $VENV with $PYTHON ($("$PYTHON" --version 2>&1))"
    "$PYTHON" -m venv "$VENV"
elif ! "$VENV/bin/python" -c "" 2>/dev/null; then
    # A venv made inside the chroot does not run on the host and vice versa; never delete it silently.
    echo "setup_venv: $VENV exists but its python does not run here (made on another system?)." >&2
    echo "setup_venv: remove it (rm -rf $VENV) and run again." >&2
    exit 2
fi

WANT="$(sha256sum "$REQUIREMENTS" | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$WANT" ]; then
    echo "setup_venv: installing $REQUIREMENTS into $VENV"
    "$VENV/bin/python" -m pip install --progress-bar off -r "$REQUIREMENTS"
    echo "$WANT" > "$STAMP"
else
    echo "setup_venv: $VENV is up to date with $REQUIREMENTS"
fi

SITE="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
LINK="$SITE/rotation_doctor"
if [ -e "$LINK" ] && [ ! -L "$LINK" ]; then
    echo "setup_venv: $LINK exists and is not a symlink; remove it and run again" >&2
    exit 2
fi
ln -sfn "$REPO" "$LINK"

# Prove it from a neutral folder: the current one could hold the package by accident.
VENV_PY="$(cd "$VENV" && pwd)/bin/python"
(cd / && "$VENV_PY" -c "import rotation_doctor") \
    || { echo "setup_venv: import rotation_doctor fails in $VENV" >&2; exit 1; }
echo "setup_venv: $VENV ready; rotation_doctor -> $REPO"
