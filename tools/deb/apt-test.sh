#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# apt-test.sh [OUTDIR]: the Debian packages as a simulator computer gets them (README, "Install"). As root,
# on a Debian 12 machine (CI runs it; it changes the machine: packages, a file source, the group gustcue):
#  1. builds the packages twice from this tree (tools/deb/build.sh: dpkg-buildpackage, lintian --pedantic,
#     blhc --all; the second build in another directory, without the build's tests) and requires
#     byte-identical .debs;
#  2. makes a local apt repository of them (dpkg-scanpackages, apt-ftparchive), adds it as a file source,
#     apt-get installs every package and prints dpkg -L of each;
#  3. runs the autopkgtests (debian/tests) against the installed files, each from an empty directory;
#     vcan, skipped where this kernel has no vcan, runs again in the qemu VM of the vcan tests
#     (tests/integration/vm/run-in-vm.sh; the guest sees this machine's installed files);
#  4. edits /etc/gustcue/plugin.conf, builds a higher version (tools/set-version VERSION+apt1 in a copy),
#     upgrades to it with apt-get and requires the edit kept and the plugin reporting the new version;
#  5. purges every package and requires nothing of theirs left but the system group gustcue (Debian keeps
#     system groups); removes the file source.
# Exit 0 only when every step passes; each prints what it checked. OUTDIR default build/deb-apt. The first
# build runs the build's tests (dh_auto_test) unless DEB_BUILD_OPTIONS says nocheck (CI: its make check has
# just run those suites, twice).
set -eu
TOP=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$TOP/build/deb-apt}
PKGS="gustcue gustcue-dev gustcue-tools gustcue-testbench gustcue-xplane"
LIST=/etc/apt/sources.list.d/gustcue-local.list
export DEBIAN_FRONTEND=noninteractive
step() { echo; echo "== apt-test [$(date -u +%T)]: $*"; }
fail() { echo "apt-test: FAIL: $*"; exit 1; }
ok() { echo "apt-test: ok: $*"; }
[ "$(id -u)" -eq 0 ] || fail "run as root (it installs and purges packages)"
for p in $PKGS; do
    if dpkg-query -W -f '${Status}' "$p" 2>/dev/null | grep -qv 'not-installed'; then
        fail "$p is already on this machine ($(dpkg-query -W -f '${Status} ${Version}' "$p")): purge it first"
    fi
done
# A make install into the system (or an earlier run's leftovers) would meet the packages' files: dpkg would
# ask about a conffile it does not own, and the purge check would find files that are not the packages'.
for d in /etc/gustcue /var/cache/gustcue /usr/share/gustcue /usr/lib/gustcue /usr/lib/*/gustcue; do
    [ -e "$d" ] && fail "$d exists (a make install into the system? an earlier run?): remove it first"
done
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
VERSION=$(sed -n '/^[^#]/p' "$TOP/VERSION")
cleanup() {
    rm -f "$LIST"
    rm -f /var/lib/apt/lists/*"$(echo "$OUT/repo" | tr / _)"* 2>/dev/null || true
}
trap cleanup EXIT

step "1. build $VERSION twice, compare"
sh "$TOP/tools/deb/build.sh" "$OUT/a" || fail "the build (or its lintian / blhc check) failed"
GC_DEB_CHECKS=0 DEB_BUILD_OPTIONS="nocheck parallel=$(nproc)" sh "$TOP/tools/deb/build.sh" "$OUT/b" >"$OUT/b.out" 2>&1 ||
    { cat "$OUT/b.out"; fail "the second build failed"; }
(cd "$OUT/a" && sha256sum ./*.deb) >"$OUT/a.sha256"
(cd "$OUT/b" && sha256sum ./*.deb) >"$OUT/b.sha256"
cat "$OUT/a.sha256"
cmp -s "$OUT/a.sha256" "$OUT/b.sha256" && ok "the two builds ($OUT/a, $OUT/b) give identical .debs ($(wc -l <"$OUT/a.sha256") packages)" ||
    { diff "$OUT/a.sha256" "$OUT/b.sha256"; fail "the two builds differ (diffoscope them)"; }

step "2. a local apt repository, apt-get install"
REPO=$OUT/repo
rm -rf "$REPO"
index() { # index DEB...: into the repository, then apt-get update of this source only (the machine's
    # others stay as they are)
    sh "$TOP/tools/deb/mkrepo.sh" "$REPO" "$@" || fail "cannot index $REPO"
    apt-get update -q -o Dir::Etc::sourcelist="$LIST" -o Dir::Etc::sourceparts=- -o APT::Get::List-Cleanup=0 ||
        fail "apt-get update of $LIST"
}
echo "deb [trusted=yes] file:$REPO ./" >"$LIST"
index "$OUT"/a/*.deb
# shellcheck disable=SC2086
apt-get install -y -q $PKGS </dev/null || fail "apt-get install $PKGS"
for p in $PKGS; do
    v=$(dpkg-query -W -f '${Version}' "$p")
    [ "$v" = "$VERSION" ] || fail "$p is at $v, want $VERSION"
    echo "-- dpkg -L $p ($v)"
    dpkg -L "$p" | tee "$OUT/files-$p.txt"
done
ok "installed: $PKGS at $VERSION"

step "3. the autopkgtests against the installed files"
TESTS=$OUT/tests
rm -rf "$TESTS"
mkdir -p "$TESTS"
cp "$TOP"/debian/tests/* "$TESTS"/
autopkgtest_run() { # NAME: runs debian/tests/NAME from an empty directory; its exit status
    d=$(mktemp -d)
    (cd / && AUTOPKGTEST_TMP=$d sh "$TESTS/$1")
    r=$?
    rm -rf "$d"
    return $r
}
for t in demo tools dev; do
    echo "-- autopkgtest $t"
    autopkgtest_run "$t" || fail "autopkgtest $t failed"
    ok "autopkgtest $t"
done
echo "-- autopkgtest vcan"
rc=0
autopkgtest_run vcan || rc=$?
if [ "$rc" -eq 77 ]; then
    echo "apt-test: vcan skipped here (exit 77): this kernel has no vcan; again in the VM (Debian's kernel)"
    # the guest mounts this machine's root read-only and runs the script there: the installed files
    rc=0
    # BUILD: the tree's, whose build/vm holds the kernel and initramfs once make check has made them
    (cd "$TOP" && BUILD="$TOP/build" GUSTCUE_VCAN_SLOW_STEP=0.005 AUTOPKGTEST_TMP=/tmp \
        sh tests/integration/vm/run-in-vm.sh sh "$TESTS/vcan") >"$OUT/vcan-vm.log" 2>&1 || rc=$?
    grep -E '^vcan: ' "$OUT/vcan-vm.log" || tail -n 30 "$OUT/vcan-vm.log"
    [ "$rc" -eq 0 ] || fail "autopkgtest vcan in the VM exited $rc (log $OUT/vcan-vm.log)"
    ok "autopkgtest vcan, in the VM"
elif [ "$rc" -eq 0 ]; then
    ok "autopkgtest vcan"
else
    fail "autopkgtest vcan exited $rc"
fi

step "4. upgrade to a higher version with an edited conffile"
CONF=/etc/gustcue/plugin.conf
sed -i 's/^threads = 2$/threads = 1/' "$CONF"
echo "; edited by this site (apt-test.sh)" >>"$CONF"
grep -qx 'threads = 1' "$CONF" || fail "could not edit $CONF"
sum_before=$(sha256sum <"$CONF")
NEW=$VERSION+apt1
rm -rf "$OUT/up"
mkdir -p "$OUT/up"
(cd "$TOP" && git ls-files --cached --others --exclude-standard | while IFS= read -r f; do
    [ -e "$f" ] && printf '%s\n' "$f"; done | tar --verbatim-files-from -T - -cf -) | tar -C "$OUT/up" -xf -
SOURCE_DATE_EPOCH=$(dpkg-parsechangelog -l "$TOP/debian/changelog" -STimestamp) \
    sh "$OUT/up/tools/set-version" "$NEW" "Rebuilt by tools/deb/apt-test.sh to test the upgrade." >/dev/null
GC_DEB_CHECKS=0 DEB_BUILD_OPTIONS="nocheck parallel=$(nproc)" sh "$OUT/up/tools/deb/build.sh" "$OUT/c" >"$OUT/c.out" 2>&1 ||
    { cat "$OUT/c.out"; fail "the build of $NEW failed"; }
index "$OUT"/c/*.deb
# shellcheck disable=SC2086
apt-get install -y -q $PKGS </dev/null || fail "apt-get install (upgrade to $NEW)"
for p in $PKGS; do
    v=$(dpkg-query -W -f '${Version}' "$p")
    [ "$v" = "$NEW" ] || fail "$p is at $v after the upgrade, want $NEW"
done
ok "upgraded: $PKGS at $NEW"
[ "$(sha256sum <"$CONF")" = "$sum_before" ] && ok "$CONF kept as edited ($(tail -n 1 "$CONF"))" ||
    fail "$CONF changed by the upgrade"
left=$(ls /etc/gustcue/ | grep -v '^plugin.conf$' || true)
[ -z "$left" ] && ok "no plugin.conf.dpkg-* beside it" || fail "beside $CONF: $left"
set -- /usr/lib/*/gustcue/gustcue.so
pv=$(gustcue-host --plugin "$1" --conf "$CONF" --duration 0.02 2>&1 | sed -n 's/^gustcue-host: plugin \([^ ,]*\), .*/\1/p')
[ "$pv" = "$NEW" ] && ok "the installed plugin reports $pv, with the edited conf" || fail "the plugin reports '$pv', want $NEW"
autopkgtest_run dev || fail "autopkgtest dev after the upgrade"

step "5. purge"
# what the packages had, before they go
cat "$OUT"/files-*.txt | sort -u >"$OUT/files-all.txt"
# shellcheck disable=SC2086
apt-get purge -y -q $PKGS </dev/null || fail "apt-get purge"
for p in $PKGS; do
    st=$(dpkg-query -W -f '${db:Status-Abbrev}' "$p" 2>/dev/null || true)
    case $st in "" | "un "*) ;; *) fail "$p still known to dpkg after the purge: '$st'" ;; esac
done
ok "dpkg knows none of $PKGS (no 'rc' left)"
# every path the packages shipped is gone, but directories other packages share (/usr/bin, ...)
still=""
while IFS= read -r f; do
    [ -e "$f" ] || [ -L "$f" ] || continue
    [ -d "$f" ] && [ ! -L "$f" ] && [ -n "$(dpkg -S "$f" 2>/dev/null)" ] && continue
    [ -d "$f" ] && case $f in /. | /etc | /usr | /usr/* | /var | /var/cache) continue ;; esac
    still="$still $f"
done <"$OUT/files-all.txt"
# gustcue's own directories, and the turbulence cache and python bytecode made after installation
for d in /etc/gustcue /var/cache/gustcue /usr/share/gustcue /usr/lib/gustcue /usr/lib/*/gustcue \
    /usr/lib/python3/dist-packages/gustcue_tools /usr/share/doc/gustcue*; do
    [ -e "$d" ] && still="$still $d"
done
[ -z "$still" ] && ok "nothing of the packages is left (all $(wc -l <"$OUT/files-all.txt") paths checked)" ||
    fail "left after the purge:$still"
getent group gustcue >/dev/null && ok "the system group gustcue stays (Debian leaves system groups on purge; README.Debian)"
step "PASS (built twice identically, installed, autopkgtests, upgraded keeping the edited conffile, purged)"
