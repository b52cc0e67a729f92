#!/usr/bin/env bash
# Run the test suite once per bpy version ("leg"), each in its own virtual environment.
#
#   tools/run_tests.sh LEG...      LEG is 4.2 (.venv-4.2), 4.5 (.venv-4.5), 5.0 (.venv), 5.2 (.venv-5.2),
#                                  5.3 (.venv-5.3) or binary
#
# binary: tests/blender/test_blender_binary.py with .venv, against the real Blender binary of the trixie
# chroot (`blender -b -c rotation_doctor ...`); needs root, like 5.2 and 5.3.
#
# 4.2, 4.5 and 5.0 run on this machine with Python 3.11 (PYTHON311, default python3.11). 5.2 and 5.3 need
# Python 3.13: their venvs are made and run inside the trixie chroot of $SHARED/tools/trixie/py313.sh,
# which needs root. The LTS legs 4.5 and 5.2 run the Blender tests only (tests/blender: what differs
# between versions; the pure maths is covered by the others), to keep a full run short; FULL_LTS=1 runs
# the whole suite there too. Environment: SHARED (default ../shared beside the repository), SKIP_53=1
# (leave out the legs that need the chroot: 5.2, 5.3 and binary), PYTEST_ARGS (extra pytest arguments,
# e.g. "-x tests/core"). Every leg runs even when one fails; the exit status is non-zero when any leg
# failed, collected no tests, or could not be set up. The host legs and the chroot legs run at the same
# time (two streams) unless SERIAL_LEGS=1.
set -euo pipefail
REPO="$(cd "$(dirname "$0")/.." && pwd -P)"
cd "$REPO"
SHARED="${SHARED:-$REPO/../shared}"
PYTHON311="${PYTHON311:-python3.11}"
read -r -a PYTEST_EXTRA <<< "${PYTEST_ARGS:-}"

declare -A VENV=([4.2]=.venv-4.2 [4.5]=.venv-4.5 [5.0]=.venv [5.2]=.venv-5.2 [5.3]=.venv-5.3 [binary]=.venv)
declare -A REQUIREMENTS=([4.2]=4.2 [4.5]=4.5 [5.0]=5.0 [5.2]=5.2 [5.3]=5.3 [binary]=5.0)
# Legs made and run in the trixie chroot (Python 3.13), and what the LTS legs run by default.
declare -A IN_CHROOT=([5.2]=1 [5.3]=1)
declare -A DEFAULT_TESTS=([4.5]=tests/blender [5.2]=tests/blender)
[ "${FULL_LTS:-0}" != 1 ] || DEFAULT_TESTS=()
LEGS=()
for leg in "$@"; do
    [ -n "${VENV[$leg]:-}" ] || { echo "run_tests: unknown leg '$leg' (4.2, 4.5, 5.0, 5.2, 5.3 or binary)" >&2; exit 2; }
    if [ -n "${IN_CHROOT[$leg]:-}" ] || [ "$leg" = binary ]; then
        if [ "${SKIP_53:-0}" = 1 ]; then
            echo "== $leg: SKIPPED (SKIP_53=1) =="
            continue
        fi
        # Say it before spending minutes on the other legs.
        if [ "$(id -u)" != 0 ]; then
            echo "run_tests: the $leg leg needs root: it runs in a chroot (bind mounts) through" >&2
            echo "run_tests: $SHARED/tools/trixie/py313.sh. Run as root, or set SKIP_53=1 to leave it out." >&2
            exit 1
        fi
        if [ ! -f "$SHARED/tools/trixie/py313.sh" ]; then
            echo "run_tests: $SHARED/tools/trixie/py313.sh not found; set SHARED to the shared/ folder" >&2
            exit 1
        fi
        SHARED="$(cd "$SHARED" && pwd -P)"
    fi
    LEGS+=("$leg")
done

# One leg: set up its venv, run its tests, append its summary line to $2.
run_leg() {
    local leg="$1" summary_file="$2"
    local venv="${VENV[$leg]}"
    local requirements="tools/requirements-${REQUIREMENTS[$leg]}.txt"
    local label="bpy $(sed -n 's/^bpy==//p' "$requirements")"
    [ -z "${DEFAULT_TESTS[$leg]:-}" ] || label="$label (${DEFAULT_TESTS[$leg]})"
    [ "$leg" != binary ] || label="the Blender binary (trixie chroot) beside $label"
    echo
    echo "== $label =="
    local start=$SECONDS rc=0 setup=0 result
    if [ "$leg" = binary ]; then
        set_up_host_venv "$venv" "$requirements" || rc=$?
        [ "$rc" != 0 ] || bash tools/prepare_trixie_blender.sh "$SHARED" || rc=$?
        setup=$((SECONDS - start))
        # Its own temporary root: it runs on this machine beside the host legs' pytest.
        [ "$rc" != 0 ] || PYTEST_DEBUG_TEMPROOT="$WORK_DIR" RD_BLENDER_BINARY=1 SHARED="$SHARED" "$venv/bin/python" -m pytest \
            tests/blender/test_blender_binary.py "${PYTEST_EXTRA[@]}" || rc=$?
    elif [ -n "${IN_CHROOT[$leg]:-}" ]; then
        local chroot_run=(bash "$SHARED/tools/trixie/py313.sh" "$REPO" "$SHARED" --)
        "${chroot_run[@]}" bash tools/setup_venv.sh "$venv" python3 "$requirements" || rc=$?
        setup=$((SECONDS - start))
        # No Node in the chroot: the tests that need it (three.js, the Flamenco job type) run on the host legs.
        [ "$rc" != 0 ] || "${chroot_run[@]}" env SHARED="$SHARED" \
            RD_NODE_ELSEWHERE="no Node in the trixie chroot: the tests that need it run on the 4.2, 4.5 and 5.0 legs" \
            "$venv/bin/python" -m pytest \
            ${DEFAULT_TESTS[$leg]:-} "${PYTEST_EXTRA[@]}" || rc=$?
    else
        set_up_host_venv "$venv" "$requirements" || rc=$?
        setup=$((SECONDS - start))
        [ "$rc" != 0 ] || "$venv/bin/python" -m pytest ${DEFAULT_TESTS[$leg]:-} "${PYTEST_EXTRA[@]}" || rc=$?
    fi
    local took="$((SECONDS - start)) s, set-up $setup s"
    case "$rc" in
        0) result="passed ($took)" ;;
        5) result="FAILED: pytest collected no tests ($took)" ;;
        *) result="FAILED: exit status $rc ($took)" ;;
    esac
    echo "== $label: $result =="
    echo "$label: $result" >> "$summary_file"
}

# The binary leg runs with the 5.0 leg's .venv: whichever stream gets there first makes it, the other waits.
set_up_host_venv() {
    flock "$REPO/$1.setup-lock" bash tools/setup_venv.sh "$1" "$PYTHON311" "$2"
}

run_stream() {
    local summary_file="$1" leg
    shift
    for leg in "$@"; do run_leg "$leg" "$summary_file"; done
}

# Two streams at once where there are two cores: the legs on this machine, and the ones that use the
# trixie chroot (which must take turns: each mounts into the same chroot and unmounts when it ends).
# The chroot stream's output is kept and printed after the host stream's, so neither is interleaved.
# SERIAL_LEGS=1 runs every leg one after the other.
HOST_LEGS=() CHROOT_LEGS=()
for leg in "${LEGS[@]}"; do
    if [ -n "${IN_CHROOT[$leg]:-}" ] || [ "$leg" = binary ]; then CHROOT_LEGS+=("$leg"); else HOST_LEGS+=("$leg"); fi
done
WORK_DIR="$(mktemp -d)"
trap 'rm -rf "$WORK_DIR"' EXIT
STARTED=$SECONDS
if [ "${SERIAL_LEGS:-0}" != 1 ] && [ "${#HOST_LEGS[@]}" -gt 0 ] && [ "${#CHROOT_LEGS[@]}" -gt 0 ] \
        && [ "$(nproc)" -ge 2 ]; then
    echo "== running the host legs (${HOST_LEGS[*]}) and the chroot legs (${CHROOT_LEGS[*]}) at the same time =="
    run_stream "$WORK_DIR/chroot.summary" "${CHROOT_LEGS[@]}" > "$WORK_DIR/chroot.log" 2>&1 &
    chroot_stream=$!
    run_stream "$WORK_DIR/host.summary" "${HOST_LEGS[@]}"
    wait "$chroot_stream" || true
    echo
    echo "== output of the chroot legs (${CHROOT_LEGS[*]}) =="
    cat "$WORK_DIR/chroot.log"
else
    run_stream "$WORK_DIR/host.summary" "${LEGS[@]}"
fi

echo
echo "== summary ($((SECONDS - STARTED)) s) =="
FAILED=0
for leg_summary in "$WORK_DIR/host.summary" "$WORK_DIR/chroot.summary"; do
    [ -f "$leg_summary" ] || continue
    sed 's/^/  /' "$leg_summary"
    ! grep -q ': FAILED' "$leg_summary" || FAILED=1
done
# A leg that died before writing its line counts as failed.
written=$(cat "$WORK_DIR"/*.summary 2>/dev/null | wc -l)
[ "$written" -eq "${#LEGS[@]}" ] || { echo "  $(( ${#LEGS[@]} - written )) leg(s) ended without a result"; FAILED=1; }
exit "$FAILED"
