#!/usr/bin/env bash
# Remake the README's pictures of the sidebar and the timeline in a real Blender (4.3 under Xvfb, in the
# trixie chroot of ../shared/tools/trixie; run as root). Runs tools/gui_screenshots.py, which builds a
# demo rig, clicks Analyze and a finding with real input and checks what they did; then checks Blender's
# log for Python tracebacks and copies the pictures into docs/images/.
#   tools/make_screenshots.sh [OUT_DIR]      (default: a temporary folder, removed afterwards)
# Environment: SHARED (the shared/ folder, default ../shared), SIZE (window size, default 1600x1400: the
# sidebar then shows the Rotation Order panel to its last button).
set -euo pipefail
REPO="$(cd "$(dirname "$0")/.." && pwd -P)"
SHARED="${SHARED:-$REPO/../shared}"
OUT="${1:-$(mktemp -d)}"
[ -n "${1:-}" ] || trap 'rm -rf "$OUT"' EXIT
cd "$REPO"
bash tools/prepare_trixie_blender.sh "$SHARED"
SIZE="${SIZE:-1600x1400}" GUI_TIMEOUT="${GUI_TIMEOUT:-1500}" bash "$SHARED/tools/trixie/blender-gui.sh" run . tools/gui_screenshots.py "$OUT"
cat "$OUT/status.txt"
fail=0
grep -q "^DONE" "$OUT/status.txt" || { echo "make_screenshots: the GUI script did not finish" >&2; fail=1; }
if grep -q "FAILED\|^error" "$OUT/status.txt"; then echo "make_screenshots: a check failed" >&2; fail=1; fi
if grep -q "Traceback" "$OUT/blender.log"; then
    echo "make_screenshots: Python traceback in Blender's log:" >&2
    grep -n -A12 "Traceback" "$OUT/blender.log" >&2
    fail=1
fi
[ "$fail" = 0 ] || exit 1
mkdir -p docs/images
for name in sidebar timeline graph graph_finding; do
    cp "$OUT/$name.png" "docs/images/$name.png"
done
ls -l docs/images/
