#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# Every program explains itself (issue 13): --help and --version of every program and tool; the man pages
# (clean under groff -ww and man --warnings, and what man/mkman.sh makes from today's --help); a truncated
# or corrupt plugin file is a message, not a SIGBUS; the tools' user errors are one line "PROG...: ..."
# and exit 2, never a traceback; the conf parser's messages; make install (the Python tools, the man
# pages, an edited plugin.conf kept and the new one beside it as plugin.conf.new) and make uninstall.
# Every run asserts its exit status, that it was not killed by a signal (rc < 128), no "Traceback" and
# the message. Run from the top of the source tree by tests/run-tests.sh; TAP. Environment: BUILD,
# DEBIAN_PYTHON (default /usr/bin/python3: numpy, scipy, matplotlib from Debian). POSIX sh.
set -u
BUILD=${BUILD:-build}
PY=${DEBIAN_PYTHON:-/usr/bin/python3}
TOP=$(pwd)
. "$(dirname "$0")/../tap.sh"

T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-cli-test.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM
export PYTHONDONTWRITEBYTECODE=1
HOST=$BUILD/gustcue-host
PLUGIN=$BUILD/gustcue.so
for f in "$HOST" "$PLUGIN" "$BUILD/gustcue-omct" "$BUILD/gustcue-platform"; do
    [ -f "$f" ] || { notok "$f exists (make first)"; finish; }
done
VERSION=$(sed -n '/^[^#]/p' VERSION)

# run CMD...: runs it; $rc, stdout in $T/out, stderr in $T/err.
run() { "$@" >"$T/out" 2>"$T/err" </dev/null; rc=$?; }
# err_is DESC RC NEEDLE CMD...: CMD exits RC (not a signal), no traceback, stderr exactly one line that
# contains NEEDLE (a fixed string), besides a "PROG: try 'PROG --help'" hint.
err_is() {
    d=$1 want=$2 needle=$3
    shift 3
    run "$@"
    lines=$(grep -v ": try '.* --help'$" "$T/err" | grep -c .)
    if [ "$rc" -eq "$want" ] && [ "$rc" -lt 128 ] && ! grep -q Traceback "$T/err" && [ "$lines" -eq 1 ] &&
        grep -qF -- "$needle" "$T/err"; then
        ok "$d: exit $want, one line: $(head -n 1 "$T/err" | cut -c1-150)"
    else
        notok "$d: want exit $want and one stderr line with '$needle'" "rc=$rc, $lines lines: $(head -c 600 "$T/err")"
    fi
}

# ---- 1. --help and --version ----------------------------------------------------------------------------------
# help_version NAME CMD...: --help exits 0 with a usage on stdout, nothing on stderr; --version prints
# "NAME VERSION" (the Makefile's) and exits 0.
help_version() {
    name=$1
    shift
    run "$@" --help
    if [ "$rc" -eq 0 ] && [ ! -s "$T/err" ] && grep -qi "usage" "$T/out" && [ "$(grep -c . "$T/out")" -ge 3 ]; then
        ok "$name --help: exit 0, $(grep -c . "$T/out") lines of usage on stdout"
    else
        notok "$name --help" "rc=$rc, stdout $(head -c 200 "$T/out"), stderr $(head -c 300 "$T/err")"
    fi
    run "$@" --version
    if [ "$rc" -eq 0 ] && [ ! -s "$T/err" ] && [ "$(cat "$T/out")" = "$name $VERSION" ]; then
        ok "$name --version: '$name $VERSION'"
    else
        notok "$name --version: want '$name $VERSION'" "rc=$rc, stdout '$(head -c 200 "$T/out")', stderr $(head -c 300 "$T/err")"
    fi
}
help_version gustcue-host "$HOST"
help_version gustcue-omct "$BUILD/gustcue-omct"
help_version gustcue-platform "$BUILD/gustcue-platform"
for t in canlog drives canopen-check fit jsbsim report; do
    help_version "gustcue-$t" "$PY" "tools/gustcue-$t"
done
help_version "gustcue demo" sh tools/demo.sh
help_version gustcue-xplane-link sh tools/gustcue-xplane-link
pv=$(sed -n 's/^version = "\(.*\)"$/\1/p' tools/pyproject.toml)
cv=$("$PY" -c 'import sys; sys.path.insert(0, "tools"); from gustcue_tools import cli; print(cli.VERSION)')
# debian/changelog's first entry: "gustcue (VERSION) ..." (a native package: no Debian revision)
dv=$(sed -n '1s/^gustcue (\([^)]*\)).*/\1/p' debian/changelog)
av=$("$HOST" --plugin "$PLUGIN" --conf plugin.conf --duration 0.02 2>&1 | sed -n 's/^gustcue-host: plugin \([^ ,]*\), .*/\1/p' | head -n 1)
check "one version: VERSION $VERSION, tools/pyproject.toml $pv, gustcue_tools.cli $cv, debian/changelog $dv, the plugin's version() $av" \
    '[ -n "$VERSION" ] && [ "$pv" = "$VERSION" ] && [ "$cv" = "$VERSION" ] && [ "$dv" = "$VERSION" ] && [ "$av" = "$VERSION" ]'
err_is "gustcue-host --bogus" 2 "unknown option '--bogus'" "$HOST" --bogus
err_is "demo.sh --bogus" 2 "unknown option '--bogus'" sh tools/demo.sh --bogus

# ---- 2. man pages --------------------------------------------------------------------------------------------
pages="gustcue-host gustcue-platform gustcue-omct gustcue-canlog gustcue-drives gustcue-canopen-check gustcue-fit
gustcue-jsbsim gustcue-report gustcue-xplane-link"
missing=""
warn=""
for p in $pages; do
    f=man/$p.1
    if [ ! -f "$f" ]; then missing="$missing $p"; continue; fi
    w=$( (groff -ww -z -man "$f" && MANWIDTH=80 man --warnings -l "$f" >/dev/null) 2>&1)
    [ -z "$w" ] || warn="$warn $p: $(echo "$w" | head -n 2)"
done
check "a man page for each of the 10 programs (man/*.1)${missing:+; missing:$missing}" '[ -z "$missing" ]'
check "groff -ww -z and man --warnings -l: no warning in any page${warn:+:$warn}" '[ -z "$warn" ]'
grep -q '^\.SH "COMMAND RECORD"' man/gustcue-canlog.1 && grep -q -- '--sync-period-us' man/gustcue-canlog.1 &&
    ok "gustcue-canlog.1 has its subcommands' options (COMMAND RECORD ... , verify's --sync-period-us)" ||
    notok "gustcue-canlog.1 lacks its subcommands' options"
if command -v help2man >/dev/null 2>&1; then
    mkdir "$T/man"
    if sh man/mkman.sh "$BUILD" "$T/man" 2>"$T/err"; then
        stale=""
        for p in $pages; do cmp -s "man/$p.1" "$T/man/$p.1" || stale="$stale $p"; done
        check "man/*.1 are what man/mkman.sh makes from today's --help${stale:+; out of date (make man):$stale}" \
            '[ -z "$stale" ]'
    else
        notok "man/mkman.sh failed" "$(head -c 400 "$T/err")"
    fi
else
    skip "man pages up to date: help2man is not installed (tools/install-deps installs it)"
fi

# ---- 3. the plugin file checked before dlopen ----------------------------------------------------------------
# the end of the last PT_LOAD segment's file extent, bytes
load_end=$("$PY" - "$PLUGIN" <<'EOF'
import struct, sys
d = open(sys.argv[1], "rb").read()
phoff, = struct.unpack("<Q", d[32:40]); n, = struct.unpack("<H", d[56:58])
print(max(o + s for t, _, o, _, _, s in (struct.unpack("<IIQQQQ", d[phoff + 56 * i:phoff + 56 * i + 40])
                                         for i in range(n)) if t == 1))
EOF
)
size=$(wc -c <"$PLUGIN" | tr -d ' ')
for cut in 0 40 64 2000 $((load_end / 2)) $((load_end - 1)); do
    head -c "$cut" "$PLUGIN" >"$T/cut$cut.so"
done
err_is "plugin of 0 bytes" 1 "too short for an ELF header" "$HOST" --plugin "$T/cut0.so" --conf plugin.conf --duration 0.1
err_is "plugin of 40 bytes" 1 "too short for an ELF header" "$HOST" --plugin "$T/cut40.so" --conf plugin.conf --duration 0.1
err_is "plugin of 64 bytes (header only)" 1 "truncated or corrupt: program headers end at byte" \
    "$HOST" --plugin "$T/cut64.so" --conf plugin.conf --duration 0.1
for cut in 2000 $((load_end / 2)) $((load_end - 1)); do
    err_is "plugin cut to $cut of $size bytes (last PT_LOAD ends at $load_end): no SIGBUS" 1 "truncated: $cut bytes" \
        "$HOST" --plugin "$T/cut$cut.so" --conf plugin.conf --duration 0.1
done
head -c "$load_end" "$PLUGIN" >"$T/whole-load.so"
run "$HOST" --plugin "$T/whole-load.so" --conf plugin.conf --duration 0.1 --quiet
check "the plugin cut right after its last PT_LOAD ($load_end bytes, no section headers) still loads and runs: rc $rc" \
    '[ "$rc" -eq 0 ]'
err_is "a directory as the plugin" 1 "not a regular file (a directory)" "$HOST" --plugin "$T" --conf plugin.conf --duration 0.1
err_is "a text file as the plugin" 1 "not an ELF file" "$HOST" --plugin plugin.conf --conf plugin.conf --duration 0.1
# a corrupt header: the ELF class byte flipped, then e_phnum = 0xffff
"$PY" -c 'import sys; d = bytearray(open(sys.argv[1], "rb").read()); d[4] = 1; open(sys.argv[2], "wb").write(d)' \
    "$PLUGIN" "$T/class.so"
err_is "plugin with ELF class 1 (32-bit)" 1 "ELF class 1, this host is 64-bit" \
    "$HOST" --plugin "$T/class.so" --conf plugin.conf --duration 0.1
"$PY" -c 'import sys; d = bytearray(open(sys.argv[1], "rb").read()); d[56:58] = b"\xff\xff"; open(sys.argv[2], "wb").write(d)' \
    "$PLUGIN" "$T/phnum.so"
err_is "plugin with 65535 program headers" 1 "corrupt ELF header: 65535 program headers" \
    "$HOST" --plugin "$T/phnum.so" --conf plugin.conf --duration 0.1
# the Python hosts' loader (gustcue_tools.abi, gustcue-jsbsim's) checks the same before ctypes loads it
abi_check() {
    "$PY" -c 'import sys; sys.path.insert(0, "tools"); from gustcue_tools import abi
try:
    abi.elf_check(sys.argv[1]); print("ok")
except abi.PluginError as e:
    print(e)' "$1"
}
r1=$(abi_check "$T/cut$((load_end - 1)).so")
r2=$(abi_check "$PLUGIN")
check "abi.elf_check: a plugin 1 byte short is refused ('$r1'), the whole one passes ('$r2')" \
    'case $r1 in *"truncated: $((load_end - 1)) bytes"*) [ "$r2" = ok ] ;; *) false ;; esac'

# ---- 4. the tools' user errors: one line, exit 2, no traceback --------------------------------------------------
"$PY" -c '
import math
print("t_s,gust_w_mps,a_pilot_z_mps2")
for i in range(4000):
    t = i / 500
    print("%g,%g,%g" % (t, math.sin(3 * t) + 0.3 * math.sin(17 * t), 2 * math.sin(3 * t - 0.3) + 0.5 * math.sin(17 * t - 1)))
' >"$T/ok.csv"
head -c 3000 "$PLUGIN" >"$T/binary.csv"
printf 't_s,gust_w_mps,a_pilot_z_mps2\n0,1,\377\376\n' >"$T/latin1.csv"
: >"$T/afile"
mkdir "$T/adir"
FIT="$PY tools/gustcue-fit"
err_is "fit --rate-hz 0" 2 "argument --rate-hz: '0' is not a number > 0" $FIT "$T/ok.csv" --rate-hz 0
err_is "fit --rate-hz -5" 2 "'-5' is not a number > 0" $FIT "$T/ok.csv" --rate-hz -5
err_is "fit --segment 0" 2 "--segment: '0' is not a number > 0" $FIT "$T/ok.csv" --segment 0
err_is "fit --plots FILE" 2 "--plots: '$T/afile' is a file, not a directory" $FIT "$T/ok.csv" --plots "$T/afile"
err_is "fit on a binary file" 2 "binary.csv: not UTF-8 text" $FIT "$T/binary.csv"
err_is "fit on a non-UTF-8 CSV" 2 "latin1.csv: not UTF-8 text (byte 0xff" $FIT "$T/latin1.csv"
err_is "fit on a directory" 2 "adir: Is a directory" $FIT "$T/adir"
REPORT="$PY tools/gustcue-report"
err_is "report --out FILE" 2 "--out: '$T/afile' is a file, not a directory" $REPORT --run "$T/adir" --conf plugin.conf --out "$T/afile"
err_is "report --run FILE" 2 "--run: '$T/afile' is a file, not a directory" $REPORT --run "$T/afile" --conf plugin.conf --out "$T/o"
err_is "report --conf DIR" 2 "adir: a directory, not a plugin.conf" $REPORT --run "$T/adir" --conf "$T/adir" --out "$T/o"
err_is "report --conf binary" 2 "binary.csv: not UTF-8 text" $REPORT --run "$T/adir" --conf "$T/binary.csv" --out "$T/o"
cp "$T/binary.csv" "$T/adir/with-augmentation.csv"
err_is "report on a run with a binary CSV" 2 "with-augmentation.csv: not UTF-8 text" \
    $REPORT --run "$T/adir" --conf plugin.conf --out "$T/o"
rm "$T/adir/with-augmentation.csv"
DRIVES="$PY tools/gustcue-drives"
err_is "drives --duration 0" 2 "--duration: '0' is not a number > 0" $DRIVES --duration 0
err_is "drives --heartbeat-ms -1" 2 "--heartbeat-ms: '-1' is not an integer >= 0" $DRIVES --heartbeat-ms -1
err_is "canopen-check master --period-ms 0" 2 "--period-ms: '0' is not an integer > 0" \
    "$PY" tools/gustcue-canopen-check master --period-ms 0
err_is "jsbsim --rate 0" 2 "--rate: '0.0' is not a frame rate" "$PY" tools/gustcue-jsbsim --plugin "$PLUGIN" --conf plugin.conf --duration 1 --rate 0
# the CAN tools' runs need python-can: the venv tests/can-venv.sh makes (test_canlog.sh / test_can_tools.sh
# make it too; 3 s when it is there)
if sh tests/can-venv.sh >"$T/venv.out" 2>&1; then
    VPY=$BUILD/can-venv/bin/python
    ok "can venv: $(grep -v '^#' "$T/venv.out" | tail -n 1)"
    printf '(0.000000) vcan0 080#\n(0.002000) vcan0 080#\n' >"$T/ok.log"
    CANLOG="$VPY tools/gustcue-canlog"
    err_is "canlog record -o DIR" 2 "is a directory" $CANLOG record -o "$T/adir" --interface virtual --channel x --duration 0.1
    err_is "canlog record --duration 0" 2 "--duration 0.0: must be positive" \
        $CANLOG record -o "$T/x.log" --interface virtual --channel x --duration 0
    err_is "canlog replay --speed 0" 2 "--speed 0.0: must be a positive number" \
        $CANLOG replay "$T/ok.log" --interface virtual --channel x --speed 0
    err_is "canlog verify --sync-period-us 0" 2 "--sync-period-us 0: must be a positive number" \
        $CANLOG verify "$T/ok.log" --sync-period-us 0
    err_is "canlog verify on a binary file" 2 "not text" $CANLOG verify "$T/binary.csv"
    err_is "canlog verify on non-UTF-8" 2 "not text (byte 0xFF)" $CANLOG verify "$T/latin1.csv"
    err_is "canlog verify --json DIR" 2 "is a directory" $CANLOG verify "$T/ok.log" --json "$T/adir"
    err_is "canlog verify --conf binary" 2 "binary.csv:1: not UTF-8 text" $CANLOG verify "$T/ok.log" --conf "$T/binary.csv"
    sed 's/^rate_hz = .*/& # Hz/' plugin.conf >"$T/hash.conf"
    err_is "canlog dbc --conf with '# Hz' after a value (as the plugin refuses it)" 2 \
        "'#' inline comments are not supported" $CANLOG dbc --conf "$T/hash.conf"
    err_is "canlog plot -o DIR" 2 "is a directory" $CANLOG plot "$T/ok.log" -o "$T/adir"
    err_is "canopen-check replay DIR" 2 "adir: a directory, not a trace" "$VPY" tools/gustcue-canopen-check replay "$T/adir"
    err_is "canopen-check replay binary" 2 "binary.csv: not UTF-8 text" "$VPY" tools/gustcue-canopen-check replay "$T/binary.csv"
    err_is "drives --control DIR" 2 "--control $T/adir: a directory" "$VPY" tools/gustcue-drives --interface virtual \
        --control "$T/adir" --duration 0.1
else
    skip "the CAN tools' runs: the can venv cannot be made here: $(tail -n 1 "$T/venv.out")"
fi

# ---- 5. conf messages (the plugin's parser, through gustcue-host) ------------------------------------------------
conf_err() { # conf_err DESC NEEDLE CONF
    err_is "conf: $1" 1 "$2" "$HOST" --plugin "$PLUGIN" --conf "$3" --duration 0.1 --quiet
}
: >"$T/empty.conf"
conf_err "an empty file" "empty.conf: empty file (no [section] or key = value line)" "$T/empty.conf"
printf '; only a comment\n\n' >"$T/comments.conf"
conf_err "only comments" "comments.conf: no [section] or key = value line (only blank and comment lines)" "$T/comments.conf"
conf_err "a directory" "adir: a directory, not an INI file" "$T/adir"
line=$(grep -n '^rate_hz = ' plugin.conf | cut -d: -f1)
sed 's/^rate_hz = .*/& # Hz/' plugin.conf >"$T/hash.conf"
conf_err "'rate_hz = ... # Hz'" "hash.conf:$line: [motion] rate_hz: '#' inline comments are not supported" "$T/hash.conf"
long=$(printf '%0300d' 0 | tr 0 x)
{ echo "; $long rate_hz = 7"; cat plugin.conf; } >"$T/long.conf"
run "$HOST" --plugin "$PLUGIN" --conf "$T/long.conf" --duration 0.1 --quiet
check "conf: a 302-character comment line is a comment: the conf loads (rc $rc$( [ "$rc" -eq 0 ] || echo ", $(head -c 200 "$T/err")"))" \
    '[ "$rc" -eq 0 ]'
line=$(grep -n '^thread = ' plugin.conf | cut -d: -f1)
sed 's/^thread = .*/thread = maybe/' plugin.conf >"$T/bool.conf"
conf_err "a boolean 'maybe'" "bool.conf:$line: [motion] thread: 'maybe' is not a boolean (true or false; also accepted: yes/no, on/off, 1/0)" \
    "$T/bool.conf"
line=$(grep -n '^aircraft = ' plugin.conf | cut -d: -f1)
sed 's/^model = tf/model = full/; s|^aircraft = .*|aircraft = no-such.ini|' plugin.conf >"$T/air.conf"
conf_err "model = full, aircraft file missing" "air.conf:$line: [augmentation] aircraft: $T/no-such.ini: cannot open: No such file" \
    "$T/air.conf"
err_is "--aircraft a directory" 2 "--aircraft: $T/adir: a directory, not an INI file" \
    "$HOST" --plugin "$PLUGIN" --conf plugin.conf --duration 0.1 --aircraft "$T/adir"

# ---- 6. gustcue-fit's a_aug_I_z route prints the lines that reproduce the measured chain -------------------------
# a_aug_I_z is the plugin's block 2, SCALE 2 x K/(s+a)^2 x w_G (plugin.conf: scale 0.5, K 65, a 10). Fitted
# with --conf, tf_gain must come back as K (not SCALE 2 x K = 32.5); without it, as 32.5 with scale = 1. The
# no-conf lines pasted into the conf must give the same a_aug_I_z (rms) as the conf they were measured on.
. "$(dirname "$0")/../confset.sh"
"$HOST" --plugin "$PLUGIN" --conf plugin.conf --duration 300 --input turb:2.18:7 --out "$T/aug.csv" --quiet 2>"$T/err"
# val FILE KEY: the value of the last "KEY = V" line of a fit's output
val() { sed -n "s/^$2 = //p" "$1" | tail -n 1; }
$FIT "$T/aug.csv" --output a_aug_I_z --conf plugin.conf >"$T/fit1" 2>"$T/err"
k1=$(val "$T/fit1" tf_gain) a1=$(val "$T/fit1" tf_pole_radps) s1=$(val "$T/fit1" scale)
check "fit a_aug_I_z --conf plugin.conf: tf_gain $k1 (65), tf_pole_radps $a1 (10), scale $s1 (0.5), within 5 %"     'awk -v k="$k1" -v a="$a1" -v s="$s1" "BEGIN { exit !(k / 65 > 0.95 && k / 65 < 1.05 && a / 10 > 0.95 && a / 10 < 1.05 && s == 0.5) }"'
$FIT "$T/aug.csv" --output a_aug_I_z >"$T/fit2" 2>"$T/err"
k2=$(val "$T/fit2" tf_gain) a2=$(val "$T/fit2" tf_pole_radps) s2=$(val "$T/fit2" scale)
check "fit a_aug_I_z without --conf: tf_gain $k2 (SCALE 2 x K = 32.5) with scale $s2 (1), said in the comment"     'awk -v k="$k2" -v s="$s2" "BEGIN { exit !(k / 32.5 > 0.95 && k / 32.5 < 1.05 && s == 1) }" && grep -q "SCALE 2 is not known here" "$T/fit2"'
conf_set plugin.conf "$T/refit.conf" augmentation "tf_gain = $k2;tf_pole_radps = $a2;scale = $s2"
"$HOST" --plugin "$PLUGIN" --conf "$T/refit.conf" --duration 300 --input turb:2.18:7 --out "$T/aug2.csv" --quiet 2>"$T/err"
rms() { awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "a_aug_I_z") c = i; next } { s += $c * $c; n++ }
                 END { printf "%.5f\n", sqrt(s / n) }' "$1"; }
r1=$(rms "$T/aug.csv") r2=$(rms "$T/aug2.csv")
check "the printed lines reproduce the chain: a_aug_I_z rms $r2 m/s^2 with them, $r1 with plugin.conf (within 3 %)" \
    'awk -v x="$r2" -v r="$r1" "BEGIN { exit !(r > 0 && x / r > 0.97 && x / r < 1.03) }"'

# ---- 7. make install / uninstall ---------------------------------------------------------------------------------
# The inner make gets only the variables given here: not those of a make (dh_auto_test's PREFIX, LIBDIR, ...)
# above, which reach it through the environment and MAKEFLAGS.
mk() { env -i PATH="$PATH" HOME="${HOME:-/}" make -s BUILD="$BUILD" "$@"; }
D=$T/dest
U=$D/usr/local
E=$U/etc/gustcue
mk install DESTDIR="$D" PREFIX=/usr/local >"$T/inst1" 2>&1
rc1=$?
# installed, plugin.conf differs from the tree's in its aircraft line only, which names the installed data
dif=$(diff plugin.conf "$E/plugin.conf" 2>&1 | grep '^[<>]' | tr '\n' ' ')
check "make install DESTDIR PREFIX=/usr/local: rc $rc1; plugin.conf as the tree's but its aircraft line ($dif)" \
    '[ "$rc1" -eq 0 ] && [ "$dif" = "< aircraft = data/b747-cruise.ini > aircraft = /usr/local/share/gustcue/data/b747-cruise.ini " ] &&
     cmp -s data/b747-cruise.ini "$U/share/gustcue/data/b747-cruise.ini"'
nman=$(ls "$U/share/man/man1/" 2>/dev/null | grep -c '\.1$')
ntool=0
for t in canlog drives canopen-check fit jsbsim report; do [ -x "$U/bin/gustcue-$t" ] && ntool=$((ntool + 1)); done
check "make install: $nman man pages in share/man/man1, $ntool of 6 Python tools in bin, the package in share/gustcue/python" \
    '[ "$nman" -eq 10 ] && [ "$ntool" -eq 6 ] && [ -f "$U/share/gustcue/python/gustcue_tools/fit.py" ]'
pcv=$(PKG_CONFIG_PATH=$U/lib/pkgconfig pkg-config --modversion gustcue 2>&1)
pcp=$(PKG_CONFIG_PATH=$U/lib/pkgconfig pkg-config --variable=plugin gustcue 2>&1)
pcc=$(PKG_CONFIG_PATH=$U/lib/pkgconfig pkg-config --cflags gustcue 2>&1 | sed 's/ *$//')
check "make install: gustcue.pc: version $pcv, plugin $pcp, cflags $pcc; the header and the X-Plane tree installed" \
    '[ "$pcv" = "$VERSION" ] && [ "$pcp" = /usr/local/lib/gustcue/gustcue.so ] && [ "$pcc" = -I/usr/local/include ] &&
     [ -f "$D$pcp" ] && cmp -s include/gustcue/gustcue.h "$U/include/gustcue/gustcue.h" &&
     [ -f "$U/lib/gustcue/xplane/lin_x64/gustcue.xpl" ] && [ -x "$U/bin/gustcue-xplane-link" ]'
echo "; edited by the site" >>"$E/plugin.conf"
cp "$E/plugin.conf" "$T/edited.conf"
mk install DESTDIR="$D" PREFIX=/usr/local >"$T/inst2" 2>&1
rc2=$?
check "second make install with plugin.conf edited: rc $rc2, the edit kept, this release's as plugin.conf.new" \
    '[ "$rc2" -eq 0 ] && cmp -s "$T/edited.conf" "$E/plugin.conf" && cmp -s "$BUILD/install/plugin.conf" "$E/plugin.conf.new"'
check "... and it says so: $(grep -F 'plugin.conf.new' "$T/inst2" | head -n 1)" \
    'grep -qF "$E/plugin.conf differs from this release'"'"'s (edited?): kept; the new one is $E/plugin.conf.new" "$T/inst2"'
mk uninstall DESTDIR="$D" PREFIX=/usr/local >"$T/uninst" 2>&1
rc3=$?
left=$(cd "$D" && find . -type f | sort | tr '\n' ' ')
dleft=$(cd "$D" && find . -type d -path '*gustcue*' | sort | tr '\n' ' ')
check "make uninstall: rc $rc3, only the edited plugin.conf left ($left; gustcue's directories: $dleft)" \
    '[ "$rc3" -eq 0 ] && [ "$left" = "./usr/local/etc/gustcue/plugin.conf " ] && cmp -s "$T/edited.conf" "$E/plugin.conf" &&
     [ "$dleft" = "./usr/local/etc/gustcue " ]'
# CACHEDIR: the installed conf names it as its turbulence cache, and install makes it
mk install DESTDIR="$T/dest2" PREFIX=/usr CACHEDIR=/var/cache/gustcue >"$T/inst4" 2>&1
rc4=$?
cl=$(grep '^cache_dir' "$T/dest2/usr/etc/gustcue/plugin.conf" 2>&1)
check "make install CACHEDIR=/var/cache/gustcue: rc $rc4, the conf says '$cl', the directory made" \
    '[ "$rc4" -eq 0 ] && [ "$cl" = "cache_dir = /var/cache/gustcue" ] && [ -d "$T/dest2/var/cache/gustcue" ]'
# installed with a real PREFIX, the launchers find their package, and the installed plugin, conf and data fly
mk install PREFIX="$T/p" >"$T/inst3" 2>&1
run "$T/p/bin/gustcue-fit" --version
v1=$(cat "$T/out")
run "$T/p/bin/gustcue-canlog" dbc
check "installed (PREFIX): bin/gustcue-fit --version '$v1', bin/gustcue-canlog dbc = tools/gustcue.dbc" \
    '[ "$v1" = "gustcue-fit $VERSION" ] && [ "$rc" -eq 0 ] && cmp -s "$T/out" tools/gustcue.dbc'
sed 's/^model = tf$/model = full/' "$T/p/etc/gustcue/plugin.conf" >"$T/full.conf"
run "$T/p/bin/gustcue-host" --plugin "$T/p/lib/gustcue/gustcue.so" --conf "$T/full.conf" --duration 1 --rate 100 \
    --aircraft "$T/p/share/gustcue/data/b747-cruise.ini"
check "installed (PREFIX): gustcue-host flies the installed plugin with the installed conf's aircraft file (model = full): rc $rc" \
    '[ "$rc" -eq 0 ] && grep -q "^model = full$" "$T/full.conf"'

# ---- 8. gustcue-xplane-link ---------------------------------------------------------------------------------------
XP=$T/X-Plane
mkdir -p "$XP/Resources/plugins"
LN=$T/p/bin/gustcue-xplane-link
run "$LN" "$XP"
tgt=$(readlink "$XP/Resources/plugins/gustcue")
check "gustcue-xplane-link XPLANE: rc $rc, Resources/plugins/gustcue -> $tgt, which holds lin_x64/gustcue.xpl" \
    '[ "$rc" -eq 0 ] && [ "$tgt" = "$T/p/lib/gustcue/xplane" ] && [ -f "$XP/Resources/plugins/gustcue/lin_x64/gustcue.xpl" ]'
run "$LN" "$XP"
check "... again: rc $rc, 'already links'" '[ "$rc" -eq 0 ] && grep -q "already links" "$T/out"'
run "$LN" --remove "$XP"
check "... --remove: rc $rc, the link gone" '[ "$rc" -eq 0 ] && [ ! -e "$XP/Resources/plugins/gustcue" ] && [ ! -L "$XP/Resources/plugins/gustcue" ]'
mkdir "$XP/Resources/plugins/gustcue"
err_is "gustcue-xplane-link with a gustcue folder there (a copy)" 1 "is not a link to" "$LN" "$XP"
err_is "gustcue-xplane-link --remove with a gustcue folder there" 1 "left alone" "$LN" --remove "$XP"
check "... the folder left alone" '[ -d "$XP/Resources/plugins/gustcue" ] && [ ! -L "$XP/Resources/plugins/gustcue" ]'
err_is "gustcue-xplane-link on a folder without Resources/plugins" 2 "is not an X-Plane installation" "$LN" "$T"
err_is "gustcue-xplane-link without a folder" 2 "no XPLANE_DIR given" "$LN"
finish
