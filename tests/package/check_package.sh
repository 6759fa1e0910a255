#!/usr/bin/env bash
# The install and the Debian package, checked as a user and Debian would:
#   check_package.sh BUILD_DIR WORK_DIR
# 1. `cmake --install` into WORK_DIR/root puts every file of a desktop program
#    under the prefix (the executables, the desktop entry, hicolor icons in
#    every size and scalable, the AppStream metainfo, the man page, the user
#    guide, Debian's copyright and changelog); the installed `stun` runs, hands
#    a command to the installed stun-full, `stun help CMD` equals `CMD --help`,
#    and man renders the page without a warning.
# 2. desktop-file-validate and `appstreamcli validate --strict` pass on the
#    installed files.
# 3. `cpack -G DEB` builds stun-studio_*.deb, whose Depends names the
#    libraries the executables link (LibTorch, Qt, OpenCV, HDF5) and
#    OpenBLAS, and lintian reports no error on it.
set -euo pipefail
build=$(cd "$1" && pwd)
work=$2
rm -rf "$work" && mkdir -p "$work"
root="$work/root"
fail() { echo "check_package: $*" >&2; exit 1; }

echo "== cmake --install"
cmake --install "$build" --prefix "$root" > "$work/install.log"
for f in bin/stun libexec/stun/stun-full share/applications/stun-studio.desktop \
         share/metainfo/org.stunstudio.StunStudio.metainfo.xml \
         share/icons/hicolor/scalable/apps/stun-studio.svg share/man/man1/stun.1.gz \
         share/doc/stun-studio/html/index.html share/doc/stun-studio/html/docs/metrics.html \
         share/doc/stun-studio/copyright share/doc/stun-studio/changelog.gz; do
  [ -s "$root/$f" ] || fail "cmake --install left no $f"
done
for size in 16 32 48 64 128 256; do
  [ -s "$root/share/icons/hicolor/${size}x${size}/apps/stun-studio.png" ] || fail "no ${size}px icon"
done
# Every image the installed guide shows is installed with it.
/usr/bin/python3 "$(dirname "$0")/../app/docs_links.py" "$(dirname "$0")/../.." \
  --site "$root/share/doc/stun-studio/html" | tail -1

"$root/bin/stun" --version | grep -q "^stun " || fail "installed stun --version"
diff <("$root/bin/stun" help eval) <("$root/bin/stun" eval --help) || fail "stun help eval differs"
# synth runs in stun-full: the installed stun must find it in libexec/stun.
diff <("$root/bin/stun" help synth) <("$root/bin/stun" synth --help) || fail "stun help synth differs"
"$root/bin/stun" help synth | grep -q -- "--preset" || fail "stun help synth: no --preset"

echo "== man"
warnings=$(MANWIDTH=100 man --warnings=all -l "$root/share/man/man1/stun.1.gz" 2>&1 >/dev/null || true)
[ -z "$warnings" ] || fail "man reports: $warnings"
page=$(MANWIDTH=100 man -l "$root/share/man/man1/stun.1.gz" 2>/dev/null)
for cmd in synth train-teacher train-student train-baseline embed eval decide verify export \
           report gui info bench experiment demo import help; do
  grep -q "^   $cmd\$" <<< "$page" || fail "the man page has no section for $cmd"
done
grep -q -- "--n-values" <<< "$page" || fail "the man page lacks the options of eval (--n-values)"

echo "== desktop-file-validate, appstreamcli"
desktop-file-validate "$root/share/applications/stun-studio.desktop"
appstreamcli validate --no-net --strict "$root/share/metainfo/org.stunstudio.StunStudio.metainfo.xml"

echo "== cpack -G DEB"
(cd "$build" && cpack -G DEB -B "$work/package" > "$work/cpack.log") || {
  cat "$work/cpack.log"; fail "cpack failed"; }
deb=$(ls "$work"/package/stun-studio_*.deb)
dpkg-deb --field "$deb" Package Version Architecture Depends Section Installed-Size
depends=$(dpkg-deb --field "$deb" Depends)
for lib in libtorch libqt6widgets6 libopencv-core libhdf5 libopenblas0-openmp; do
  grep -q "$lib" <<< "$depends" || fail "Depends does not name $lib: $depends"
done
contents=$(dpkg-deb --contents "$deb")
for f in usr/bin/stun usr/libexec/stun/stun-full usr/share/man/man1/stun.1.gz \
         usr/share/doc/stun-studio/html/index.html usr/share/applications/stun-studio.desktop; do
  grep -q "\./$f\$" <<< "$contents" || fail "the package has no /$f"
done

echo "== lintian"
lintian --fail-on error --tag-display-limit 0 "$deb" | tee "$work/lintian.log" || fail "lintian reports an error"
echo "check_package: $(basename "$deb") ($(du -h "$deb" | cut -f1)) passes; lintian:" \
     "$(grep -c '^E:' "$work/lintian.log" || true) errors, $(grep -c '^W:' "$work/lintian.log" || true) warnings"
