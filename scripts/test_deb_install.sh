#!/usr/bin/env bash
# Installs the Debian package into a fresh Debian 12 root and runs it there,
# as a user with nothing else would:
#   scripts/test_deb_install.sh PACKAGE.deb [ROOT_DIR]
# 1. debootstrap a minimal bookworm root (ROOT_DIR, default
#    /var/tmp/stun-deb-root, replaced) from the machine's Debian mirror;
# 2. `apt install ./PACKAGE.deb` inside it, which fetches its dependencies;
# 3. `stun --help`, `man stun` and `stun demo --no-gui` inside it.
# Prints the time of every step. Needs root and access to Debian's archive;
# installs debootstrap when it is missing. Not part of ctest: it downloads
# the package's dependencies (about 1 GB) into the new root.
set -euo pipefail
deb=$(readlink -f "$1")
root=${2:-/var/tmp/stun-deb-root}
[ -f "$deb" ] || { echo "test_deb_install: $1: no such package" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || { echo "test_deb_install: run as root (debootstrap, chroot)" >&2; exit 1; }
mirror=$(sed -n 's/^URIs: *//p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -1)
mirror=${mirror:-http://deb.debian.org/debian}

step() { echo; echo "== $1"; step_start=$(date +%s); }
took() { echo "-- $1: $(( $(date +%s) - step_start )) s"; }
mounted=()
cleanup() { for m in "${mounted[@]}"; do umount -l "$m" 2>/dev/null || true; done; }
trap cleanup EXIT

command -v debootstrap >/dev/null || { apt-get update -qq && apt-get install -y -qq debootstrap; }

step "debootstrap bookworm into $root ($mirror)"
rm -rf "$root"
debootstrap --variant=minbase bookworm "$root" "$mirror" > /var/tmp/stun-debootstrap.log 2>&1 ||
  { tail -20 /var/tmp/stun-debootstrap.log; exit 1; }
took "fresh Debian 12 root"

for m in proc sys dev; do
  mount --bind "/$m" "$root/$m"
  mounted=("$root/$m" "${mounted[@]}")
done
cp /etc/resolv.conf "$root/etc/resolv.conf"
cp "$deb" "$root/tmp/"
in_root() { chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root \
            LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@"; }

step "apt install ./$(basename "$deb")"
in_root apt-get update -qq
in_root apt-get install -y -qq "/tmp/$(basename "$deb")" > /var/tmp/stun-deb-apt.log 2>&1 ||
  { tail -30 /var/tmp/stun-deb-apt.log; exit 1; }
echo "$(in_root dpkg-query -W -f='${binary:Package}\n' | wc -l) packages in the root"
took "install with its dependencies"

step "stun --help"
in_root stun --help | head -5
in_root stun help eval | head -3
in_root stun --version
took "stun --help"

step "man stun"
if in_root test -x /usr/bin/man; then
  in_root man -P cat stun | head -8
else
  in_root sh -c 'zcat /usr/share/man/man1/stun.1.gz | head -3'
  echo "(man-db is not in a minimal root; the page is installed)"
fi
took "man page"

step "stun demo --no-gui"
in_root sh -c 'cd /tmp && stun demo --no-gui --out /tmp/stun-demo' | tee /var/tmp/stun-deb-demo.log | tail -25
for f in run.h5 val_run.h5 metrics.json demo.json report/index.html; do
  [ -s "$root/tmp/stun-demo/$f" ] || { echo "test_deb_install: the demo left no $f" >&2; exit 1; }
done
took "stun demo --no-gui"
echo
echo "test_deb_install: $(basename "$deb") installs into a fresh Debian 12 root and runs its demo"
