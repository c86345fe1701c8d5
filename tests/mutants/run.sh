#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# Mutation check: every tests/mutants/*.mut (format in tests/mutants/README) is applied, one at a time,
# to a scratch copy of the tree under $BUILD/mutants/tree; the unit tests it names are built there
# (incrementally: the copy and its build/ are kept between mutants and runs) and run. A mutant is KILLED
# when one of them fails (or runs over $MUTANT_TIMEOUT_S), SURVIVED when all pass; a mutant whose find
# text does not occur exactly once, or whose tree does not build, is an ERROR. Exit 0 only when every
# mutant was killed. Usage: sh tests/mutants/run.sh [FILE.mut ...]   (default: all of tests/mutants/)
# MUTANT_ALL=1 runs every named test of a mutant, not only up to the first that fails.
set -u
BUILD=${BUILD:-build}
PYTHON=${PYTHON:-python3}
MAKE=${MAKE:-make}
JOBS=${MUTANT_JOBS:-2}
TIMEOUT_S=${MUTANT_TIMEOUT_S:-120}
ALL=${MUTANT_ALL:-0}
ROOT=$(pwd)
SCRATCH=$ROOT/$BUILD/mutants/tree
LOGS=$ROOT/$BUILD/mutants/logs
TREE="Makefile VERSION src include tests plugin.conf data"

[ $# -gt 0 ] || set -- tests/mutants/*.mut
mkdir -p "$SCRATCH" "$LOGS"

# Bring the scratch copy up to date with the working tree; unchanged files keep their time stamps (so
# only what changed is rebuilt), files gone from the tree go from the copy too.
sync_tree() {
    for f in $(find $TREE -type f ! -name '*.pyc'); do
        if ! cmp -s "$f" "$SCRATCH/$f"; then
            mkdir -p "$SCRATCH/$(dirname "$f")"
            cp "$f" "$SCRATCH/$f"
        fi
    done
    (cd "$SCRATCH" && for f in $(find src include tests -type f); do [ -e "$ROOT/$f" ] || rm -f "$f"; done)
}

field() { sed -n "s/^$1: //p" "$2" | head -n 1; }

# Apply mutant $1 to its file in the scratch copy: each find:/replace: pair in turn (most mutants have
# one), each find text occurring exactly once ("\n" in find or replace stands for a newline).
apply() {
    "$PYTHON" - "$1" "$SCRATCH" <<'PY'
import os, sys
mut, root = sys.argv[1], sys.argv[2]
pairs, path = [], None
for line in open(mut):
    line = line.rstrip("\n")
    for key in ("file: ", "find: ", "replace: "):
        if line.startswith(key):
            val = line[len(key):].replace("\\n", "\n")
            if key == "file: ":
                path = val
            elif key == "find: ":
                pairs.append([val, None])
            elif pairs and pairs[-1][1] is None:
                pairs[-1][1] = val
if not path or not pairs or any(r is None for _, r in pairs):
    sys.exit("needs a file: line and find:/replace: pairs")
full = os.path.join(root, path)
text = open(full).read()
for find, repl in pairs:
    n = text.count(find)
    if n != 1:
        sys.exit("find text occurs %d times in %s (must be exactly once): %s" % (n, path, find[:60]))
    text = text.replace(find, repl)
open(full, "w").write(text)
PY
}

build_tests() { # test names...
    bins=build/gustcue.so # test_plugin dlopens it; relinking it costs little
    for t in "$@"; do bins="$bins build/tests/$t"; done
    (cd "$SCRATCH" && $MAKE -s -j"$JOBS" BUILD=build $bins)
}

run_tests() { # log test names...; 0 when every test passed, else prints the ones that failed
    log=$1
    shift
    rc=0
    for t in "$@"; do
        echo "== $t" >>"$log"
        if ! (cd "$SCRATCH" && timeout "$TIMEOUT_S" "build/tests/$t") >>"$log" 2>&1; then
            printf '%s ' "$t"
            rc=1
            [ "$ALL" = 1 ] || break # one failure kills it; MUTANT_ALL=1 runs the rest to see which else do
        fi
    done
    return $rc
}

start=$(date +%s)
sync_tree
# The unmutated tree first: every named test must pass there, or a kill would mean nothing.
all_tests=$(for m in "$@"; do field tests "$m"; done | tr ' ' '\n' | sed '/^$/d' | sort -u)
echo "mutants: baseline: building and running $(echo $all_tests | wc -w) unit tests on the unmutated copy"
if ! build_tests $all_tests >"$LOGS/baseline.log" 2>&1 || ! run_tests "$LOGS/baseline.log" $all_tests >/dev/null; then
    echo "mutants: the unmutated tree fails (see $LOGS/baseline.log): nothing to measure"
    exit 2
fi

killed=0 survived=0 errors=0 bad=
for m in "$@"; do
    name=$(basename "$m" .mut)
    file=$(field file "$m")
    tests=$(field tests "$m")
    log=$LOGS/$name.log
    : >"$log"
    if [ -z "$file" ] || [ -z "$tests" ]; then
        echo "ERROR    $name: needs file:, find:, replace: and tests: lines"
        errors=$((errors + 1)) bad="$bad $name"
        continue
    fi
    if ! apply "$m" >>"$log" 2>&1; then
        echo "ERROR    $name: does not apply: $(tail -n 1 "$log")"
        errors=$((errors + 1)) bad="$bad $name"
        continue
    fi
    t0=$(date +%s)
    if ! build_tests $tests >>"$log" 2>&1; then
        verdict="ERROR    $name: the mutated tree does not build (see $log)"
        errors=$((errors + 1)) bad="$bad $name"
    elif failed=$(run_tests "$log" $tests); then
        verdict="SURVIVED $name: $tests all pass"
        survived=$((survived + 1)) bad="$bad $name"
    else
        verdict="KILLED   $name: by ${failed% }"
        killed=$((killed + 1))
    fi
    # revert: the original text, with a new time stamp so that the next build recompiles it
    cp "$ROOT/$file" "$SCRATCH/$file"
    touch "$SCRATCH/$file"
    echo "$verdict ($(($(date +%s) - t0)) s)"
done
echo "mutants: $killed killed, $survived survived, $errors errors in $(($(date +%s) - start)) s"
if [ -n "$bad" ]; then
    echo "mutants: not killed:$bad"
    exit 1
fi
exit 0
