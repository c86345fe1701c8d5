#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# build.sh OUTDIR: builds gustcue's Debian packages (make deb). Copies the source tree (git's files,
# committed or not, when this is a git checkout; else everything but build/) to OUTDIR/src/gustcue-VERSION, runs
# dpkg-buildpackage -us -uc -b there with a clean PATH (a pyenv python first on PATH would break pybuild),
# and leaves the .debs, the .changes and the build log (OUTDIR/build.log) in OUTDIR. Then checks them:
# lintian --pedantic on the .changes (no error, no warning) and blhc --all on the log (nothing). Exit 0
# only when the build and both checks pass.
#
# Environment: DEB_BUILD_OPTIONS (default parallel=<CPUs>; nocheck skips the tests of the build),
# GC_DEB_CHECKS=0 skips lintian and blhc (a rebuild whose result the caller checks otherwise).
# Needs dpkg-dev, debhelper, dh-python and the Build-Depends of debian/control (tools/deb/deps.sh
# installs them), lintian and blhc.
set -eu
OUT=${1:?usage: build.sh OUTDIR}
TOP=$(cd "$(dirname "$0")/../.." && pwd -P)
VERSION=$(sed -n '/^[^#]/p' "$TOP/VERSION")
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
SRC=$OUT/src/gustcue-$VERSION
rm -rf "$OUT/src" "$OUT"/*.deb "$OUT"/*.ddeb "$OUT"/*.changes "$OUT"/*.buildinfo
mkdir -p "$SRC"
# a git checkout of its own (not a copy inside another checkout's build/, as apt-test.sh's upgrade tree)
if [ "$(git -C "$TOP" rev-parse --show-toplevel 2>/dev/null)" = "$TOP" ]; then
    # the files git knows and the new ones it does not ignore, as they are in the work tree
    (cd "$TOP" && git ls-files --cached --others --exclude-standard | while IFS= read -r f; do
        [ -e "$f" ] && printf '%s\n' "$f"; done | tar --verbatim-files-from -T - -cf -) | tar -C "$SRC" -xf -
else
    (cd "$TOP" && tar --exclude=./build --exclude=./.git -cf - .) | tar -C "$SRC" -xf -
fi
: "${DEB_BUILD_OPTIONS:=parallel=$(nproc 2>/dev/null || echo 1)}"
export DEB_BUILD_OPTIONS
echo "build.sh: dpkg-buildpackage -us -uc -b in $SRC (DEB_BUILD_OPTIONS=$DEB_BUILD_OPTIONS); log $OUT/build.log"
rc=0
(cd "$SRC" && env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME="$OUT" LANG=C.UTF-8 \
    DEB_BUILD_OPTIONS="$DEB_BUILD_OPTIONS" ${SOURCE_DATE_EPOCH:+SOURCE_DATE_EPOCH="$SOURCE_DATE_EPOCH"} \
    dpkg-buildpackage -us -uc -b) >"$OUT/build.log" 2>&1 || rc=$?
# dpkg-buildpackage puts its results beside the source tree
mv "$OUT"/src/*.deb "$OUT"/src/*.changes "$OUT"/src/*.buildinfo "$OUT"/ 2>/dev/null || true
mv "$OUT"/src/*.ddeb "$OUT"/ 2>/dev/null || true
if [ "$rc" -ne 0 ]; then
    tail -n 60 "$OUT/build.log"
    echo "build.sh: dpkg-buildpackage failed (exit $rc); the whole log is $OUT/build.log"
    exit 1
fi
grep -E '^[0-9]+ passed, [0-9]+ failed, [0-9]+ skipped$' "$OUT/build.log" | sed 's/^/build.sh: the build'"'"'s tests: /' || true
ls -l "$OUT"/*.deb
[ "${GC_DEB_CHECKS:-1}" = 0 ] && exit 0
changes=$(ls "$OUT"/gustcue_*.changes)
echo "build.sh: lintian --pedantic $(basename "$changes")"
lintian --pedantic --info --display-experimental --fail-on error,warning "$changes" >"$OUT/lintian.txt" 2>&1 || rc=$?
# (lintian's "running with root privileges is not recommended!" is not a tag)
grep -v '^running with root privileges' "$OUT/lintian.txt" || true
[ "$rc" -eq 0 ] && echo "build.sh: lintian: no errors, no warnings ($(grep -c '^[EWIPXO]: ' "$OUT/lintian.txt") other tags, above)" ||
    { echo "build.sh: lintian failed (exit $rc)"; exit 1; }
echo "build.sh: blhc --all build.log"
blhc --all "$OUT/build.log" >"$OUT/blhc.txt" 2>&1 || rc=$?
cat "$OUT/blhc.txt"
if [ "$rc" -ne 0 ] || [ -s "$OUT/blhc.txt" ]; then echo "build.sh: blhc found something (exit $rc)"; exit 1; fi
echo "build.sh: blhc: nothing"
