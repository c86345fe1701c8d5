#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# compare.sh REV [ROUNDS]: the benchmarks of commit REV and of this tree, in one run on one machine.
# REV is exported with git archive into $BUILD/compare/REV and built there; then, ROUNDS times (default
# 3), each benchmark runs for REV and for this tree one after the other (alternating, so that drift in
# the machine's load falls on both), and the table gives per row the median over the rounds of each
# side's median and their ratio, and the best (lowest) of the rounds' medians and their ratio (the
# floor, which a VM's bursts of other load move least). Rows: the frame chain (bench_frame,
# plugin.conf), block 2 (bench_frame with model = full), the CAN cycle and the frame with CAN
# (bench_can) and the box (bench_turb: the generation's wall time). A report, not a test. Run from the
# top of the tree: sh bench/compare.sh HEAD~3 (make bench-compare REV=HEAD~3).
# Environment: BUILD (default build). POSIX sh, git, awk.
set -eu
[ $# -ge 1 ] || { echo "usage: sh bench/compare.sh REV [ROUNDS]" >&2; exit 2; }
REV=$1
ROUNDS=${2:-3}
BUILD=${BUILD:-build}
sha=$(git rev-parse --short "$REV")
OLD=$BUILD/compare/$sha
OUT=$BUILD/compare/out
mkdir -p "$OLD" "$OUT"
if [ ! -f "$OLD/Makefile" ]; then
    git archive "$sha" | tar -x -C "$OLD"
fi
benches="build/gustcue.so build/bench/bench_frame build/bench/bench_can build/bench/bench_turb"
echo "compare.sh: building $sha in $OLD and this tree in $BUILD" >&2
make -s -C "$OLD" -j2 BUILD=build $benches >/dev/null
make -s -j2 BUILD="$BUILD" $(echo "$benches" | sed "s#build/#$BUILD/#g") >/dev/null

# full.conf: plugin.conf with block 2 as the full flight equations (as make bench does), per tree.
full_conf() { # TREE OUT
    sed "s/^model = tf/model = full/; s|^aircraft = data/|aircraft = $(cd "$1" && pwd)/data/|" "$1/plugin.conf" >"$2"
}

# rows: "section|name value" lines from one benchmark's output (medians in ns or us, box wall in s).
rows() { # SECTION FILE
    awk -v sec="$1" '
    sec == "box" && /^[0-9]+x[0-9]+x[0-9]+ / { print sec "|" $1 " wall_s " $2; next }
    /^== part 1/ { part = " cycle" } /^== part 2/ { part = " frame" }  # bench_can: the bare cycle, the frame
    sec != "box" {
        # bench_frame: NAME frame|step MEDIAN ...; bench_can: NAME all N MEDIAN ...
        for (i = 2; i <= NF; i++) {
            if ($i == "frame" && $(i + 1) ~ /^[0-9.]+$/ && i > 1) { name = $1; for (j = 2; j < i; j++) name = name " " $j
                print sec "|" name " ns " $(i + 1); break }
            if ($i == "all" && $(i + 1) ~ /^[0-9]+$/ && $(i + 2) ~ /^[0-9.]+$/) { name = $1; for (j = 2; j < i; j++) name = name " " $j
                print sec part "|" name " us " $(i + 2); break }
        }
    }' "$2"
}

run_side() { # SIDE TREE BUILDDIR ROUND
    side=$1; tree=$2; b=$3; r=$4
    full_conf "$tree" "$OUT/$side-full.conf"
    "$b/bench/bench_frame" "$b/gustcue.so" "$tree/plugin.conf" >"$OUT/$side-frame-$r.txt" 2>&1
    "$b/bench/bench_frame" "$b/gustcue.so" "$OUT/$side-full.conf" >"$OUT/$side-full-$r.txt" 2>&1
    (cd "$tree" && "$b/bench/bench_can" plugin.conf) >"$OUT/$side-can-$r.txt" 2>&1
    "$b/bench/bench_turb" 2 >"$OUT/$side-box-$r.txt" 2>&1
    {
        rows chain "$OUT/$side-frame-$r.txt"
        rows "block 2" "$OUT/$side-full-$r.txt"
        rows can "$OUT/$side-can-$r.txt"
        rows box "$OUT/$side-box-$r.txt"
    } | sed "s/^/$side|/" >>"$OUT/rows.txt"
}

: >"$OUT/rows.txt"
oldabs=$(cd "$OLD" && pwd)
newabs=$(pwd)
newb=$(cd "$BUILD" && pwd)
r=1
while [ "$r" -le "$ROUNDS" ]; do
    echo "compare.sh: round $r of $ROUNDS" >&2
    run_side old "$oldabs" "$oldabs/build" "$r"
    run_side new "$newabs" "$newb" "$r"
    r=$((r + 1))
done

echo "benchmarks of $sha (old) and this tree (new), $ROUNDS alternating rounds, medians of the rounds' medians"
printf '%-10s %-16s %6s %10s %10s %8s %10s %10s %8s\n' "block" "scenario" "unit" "old" "new" "new/old" \
    "old best" "new best" "new/old"
awk -F'|' '
{ side = $1; sec = $2; n = split($3, a, " "); val = a[n]; unit = a[n - 1]; name = a[1]; for (i = 2; i < n - 1; i++) name = name " " a[i]
  key = sec "|" name "|" unit; if (!(key in seen)) { seen[key] = 1; order[++nk] = key }
  vals[key, side, ++cnt[key, side]] = val }
function med(key, side,   n, i, j, t, v) {
  n = cnt[key, side]; for (i = 1; i <= n; i++) v[i] = vals[key, side, i]
  for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++) if (v[j] < v[i]) { t = v[i]; v[i] = v[j]; v[j] = t }
  return n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2 }
function best(key, side,   n, i, b) { n = cnt[key, side]; b = vals[key, side, 1]
  for (i = 2; i <= n; i++) if (vals[key, side, i] < b) b = vals[key, side, i]; return b }
END { for (k = 1; k <= nk; k++) { split(order[k], p, "|"); o = med(order[k], "old"); nw = med(order[k], "new")
  bo = best(order[k], "old"); bn = best(order[k], "new")
  printf "%-10s %-16s %6s %10.4g %10.4g %8.3f %10.4g %10.4g %8.3f\n", p[1], p[2], p[3], o, nw, (o > 0 ? nw / o : 0),
      bo, bn, (bo > 0 ? bn / bo : 0) } }' "$OUT/rows.txt"
echo "(raw outputs in $OUT)"
