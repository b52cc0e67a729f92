#!/usr/bin/env bash
# Make the trixie chroot's real Blender (Debian's 4.3) able to run Rotation Doctor: build the chroot
# if needed (../shared/tools/trixie/make_chroot.sh) and add numpy, which Debian's blender package only
# recommends and the chroot is built without. Run as root. Idempotent; seconds once done.
#   tools/prepare_trixie_blender.sh [SHARED]
set -euo pipefail
SHARED="${1:-${SHARED:-$(cd "$(dirname "$0")/../.." && pwd -P)/shared}}"
C="${TRIXIE_CHROOT:-/var/cache/trixie/chroot}"
bash "$SHARED/tools/trixie/make_chroot.sh" "$C" >/dev/null
in_chroot() { chroot "$C" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 "$@"; }
if in_chroot python3 -c "import numpy" 2>/dev/null; then
    exit 0
fi
MOUNTED=()
cleanup() { for ((i=${#MOUNTED[@]}-1; i>=0; i--)); do umount "${MOUNTED[$i]}" || umount -l "${MOUNTED[$i]}" || true; done; }
trap cleanup EXIT
for d in /proc /sys /dev /dev/pts; do
    mountpoint -q "$C$d" || { mkdir -p "$C$d"; mount --bind "$d" "$C$d"; MOUNTED+=("$C$d"); }
done
cp -L /etc/resolv.conf "$C/etc/resolv.conf" 2>/dev/null || true
in_chroot env DEBIAN_FRONTEND=noninteractive sh -c \
    "apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends python3-numpy >/dev/null && apt-get clean"
in_chroot python3 -c "import numpy; print('trixie Blender: numpy', numpy.__version__)"
