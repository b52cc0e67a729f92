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
# failed, collected no tests, or could not be set up.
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

SUMMARY=()
FAILED=0
for leg in "${LEGS[@]}"; do
    venv="${VENV[$leg]}"
    requirements="tools/requirements-${REQUIREMENTS[$leg]}.txt"
    label="bpy $(sed -n 's/^bpy==//p' "$requirements")"
    [ -z "${DEFAULT_TESTS[$leg]:-}" ] || label="$label (${DEFAULT_TESTS[$leg]})"
    [ "$leg" != binary ] || label="the Blender binary (trixie chroot) beside $label"
    echo
    echo "== $label =="
    start=$SECONDS
    rc=0
    if [ "$leg" = binary ]; then
        bash tools/setup_venv.sh "$venv" "$PYTHON311" "$requirements" || rc=$?
        [ "$rc" != 0 ] || bash tools/prepare_trixie_blender.sh "$SHARED" || rc=$?
        setup=$((SECONDS - start))
        [ "$rc" != 0 ] || RD_BLENDER_BINARY=1 SHARED="$SHARED" "$venv/bin/python" -m pytest \
            tests/blender/test_blender_binary.py "${PYTEST_EXTRA[@]}" || rc=$?
    elif [ -n "${IN_CHROOT[$leg]:-}" ]; then
        chroot_run=(bash "$SHARED/tools/trixie/py313.sh" "$REPO" "$SHARED" --)
        "${chroot_run[@]}" bash tools/setup_venv.sh "$venv" python3 "$requirements" || rc=$?
        setup=$((SECONDS - start))
        # No Node in the chroot: the tests that need it (three.js, the Flamenco job type) run on the host legs.
        [ "$rc" != 0 ] || "${chroot_run[@]}" env SHARED="$SHARED" \
            RD_NODE_ELSEWHERE="no Node in the trixie chroot: the tests that need it run on the 4.2, 4.5 and 5.0 legs" \
            "$venv/bin/python" -m pytest \
            ${DEFAULT_TESTS[$leg]:-} "${PYTEST_EXTRA[@]}" || rc=$?
    else
        bash tools/setup_venv.sh "$venv" "$PYTHON311" "$requirements" || rc=$?
        setup=$((SECONDS - start))
        [ "$rc" != 0 ] || "$venv/bin/python" -m pytest ${DEFAULT_TESTS[$leg]:-} "${PYTEST_EXTRA[@]}" || rc=$?
    fi
    took="$((SECONDS - start)) s, set-up $setup s"
    case "$rc" in
        0) result="passed ($took)" ;;
        5) result="FAILED: pytest collected no tests ($took)" ;;
        *) result="FAILED: exit status $rc ($took)" ;;
    esac
    [ "$rc" = 0 ] || FAILED=1
    echo "== $label: $result =="
    SUMMARY+=("$label: $result")
done

echo
echo "== summary =="
printf '  %s\n' "${SUMMARY[@]}"
exit "$FAILED"
