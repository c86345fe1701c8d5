#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# Runs every test program given on the command line (cmocka binaries, with TAP output) and every
# tests/*/test_*.sh script (which print TAP "ok N - name" / "not ok N - name" lines), each with its counts
# and the seconds it took, then prints one
# closing line, alone and last: "N passed, N failed, N skipped". Exits non-zero when anything failed, a
# program crashed, or a required suite skipped.
#
# A TAP line with a SKIP directive ("ok N - # SKIP reason", cmocka's "not ok N # SKIP name", or a
# plan "1..0 # SKIP reason") counts as skipped, not as passed; the reason is printed under the suite's
# line and again in a list before the closing line.
#
# Environment:
#   BUILD           the build tree (default build); PYTHON is passed on to the suites.
#   GC_SUITES       the shell suites to run, by short name (test_jsbsim.sh is "jsbsim") or path,
#                   separated by spaces (default: every tests/*/test_*.sh).
#   GC_OMIT         shell suites left out of this pass by design, by short name (make check-asan: the pure
#                   Python and lint suites, whose result a sanitized C build cannot change); printed, and
#                   GC_REQUIRE does not ask for them.
#   GC_REQUIRE      suites that must run: a skip in one of them counts as a failure, and so does one
#                   that did not run at all. Short names (jsbsim, vcan, can_tools, fit, host; a unit
#                   test binary test_can is "can") or file names, separated by spaces. CI sets it.
#   GC_REQUIRE_ALL  1: every suite and program run is required: a skip anywhere is a failure. With
#                   GC_REQUIRE too, the suites it names must also have run (.ci/run sets both).
set -u
BUILD=${BUILD:-build}
export BUILD
GC_REQUIRE=${GC_REQUIRE:-}
GC_REQUIRE_ALL=${GC_REQUIRE_ALL:-0}
passed=0
failed=0
skipped=0
crashed=""
skipnotes=""   # one "  SUITE: reason" line per skip, for the list before the closing line
reqnotes=""    # one line per required suite that skipped or did not run
ran=" "        # short names of the suites run, space-separated
log=$(mktemp)
trap 'rm -f "$log"' EXIT
NL='
'

# short NAME: test_jsbsim.sh -> jsbsim, test_can -> can.
short() {
    base=${1%.sh}
    echo "${base#test_}"
}

# required NAME: true when NAME (a file name) is a required suite.
required() {
    [ "$GC_REQUIRE_ALL" = 1 ] && return 0
    sn=$(short "$1")
    for r in $GC_REQUIRE; do
        [ "$r" = "$sn" ] || [ "$r" = "$1" ] && return 0
    done
    return 1
}

# The TAP lines of $log by kind. A SKIP directive: "#", optional blanks, "skip" in any case, after the
# test number (TAP 13); "1..0" with a comment is a plan that skips the whole file.
SKIP_RE='^(not )?ok([[:blank:]].*)?#[[:blank:]]*[Ss][Kk][Ii][Pp]'
PLAN0_RE='^1\.\.0([^0-9]|$)'

# skip_reasons: one reason per skip line of $log: the text after SKIP, else the test's description
# (cmocka's "not ok 3 # SKIP test_name" has only the name).
skip_reasons() {
    grep -E "$SKIP_RE|$PLAN0_RE" "$log" | awk '
        { line = $0 }
        /^1\.\.0/ {
            sub(/^1\.\.0[ \t]*#?[ \t]*/, "", line)
            sub(/^[Ss][Kk][Ii][Pp]([Pp][Ee][Dd])?:?[ \t]*/, "", line)
            print (line == "" ? "(no reason given)" : line)
            next
        }
        {
            sub(/^(not )?ok[ \t]*[0-9]*[ \t]*(-[ \t]*)?/, "", line)
            i = match(line, /#[ \t]*[Ss][Kk][Ii][Pp]/)
            desc = substr(line, 1, i - 1)
            sub(/[ \t]+$/, "", desc)
            why = substr(line, i + RLENGTH)
            sub(/^([Pp][Ee][Dd])?:?[ \t]*/, "", why)
            print (why != "" ? why : (desc != "" ? desc : "(no reason given)"))
        }'
}

run_one() {
    name=$1; shift
    t0=$(date +%s)
    CMOCKA_MESSAGE_OUTPUT=TAP "$@" >"$log" 2>&1
    rc=$?
    secs=$(($(date +%s) - t0))
    sk=$(grep -cE "$SKIP_RE" "$log")
    p=$(grep -E '^ok([[:blank:]]|$)' "$log" | grep -cvE "$SKIP_RE")
    f=$(grep -E '^not ok([[:blank:]]|$)' "$log" | grep -cvE "$SKIP_RE")
    if [ "$sk" -eq 0 ] && [ "$p" -eq 0 ] && [ "$f" -eq 0 ] && grep -qE "$PLAN0_RE" "$log"; then
        sk=1 # "1..0 # SKIP reason": the whole file skipped
    fi
    # Show failures (and a crash's tail) in full, a one-line summary otherwise.
    if [ "$f" -gt 0 ] || [ "$rc" -ne 0 ]; then
        cat "$log"
    fi
    if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
        f=1
        crashed="$crashed $name(rc=$rc)"
    fi
    reasons=""
    [ "$sk" -gt 0 ] && reasons=$(skip_reasons)
    req=""
    if [ "$sk" -gt 0 ] && required "$name"; then
        # A suite that is meant to run skipped: its skips are failures.
        f=$((f + sk))
        sk=0
        req=" (REQUIRED but skipped: the skips count as failures)"
        reqnotes="$reqnotes  $name is required but skipped:$NL"
        reqnotes="$reqnotes$(printf '%s\n' "$reasons" | sed "s/^/    /")$NL"
    fi
    printf '%-28s %4d passed, %d failed, %d skipped%s (%d s)\n' "$name" "$p" "$f" "$sk" "$req" "$secs"
    if [ -n "$reasons" ]; then
        printf '%s\n' "$reasons" | sed 's/^/    SKIP: /'
        [ -n "$req" ] || skipnotes="$skipnotes$(printf '%s\n' "$reasons" | sed "s|^|  $name: |")$NL"
    fi
    passed=$((passed + p))
    failed=$((failed + f))
    skipped=$((skipped + sk))
    ran="$ran$(short "$name") $name "
}

for t in "$@"; do
    run_one "$(basename "$t")" "$t"
done
if [ -n "${GC_SUITES+set}" ]; then
    suites=""
    for w in $GC_SUITES; do
        if [ -f "$w" ]; then suites="$suites $w"
        else
            found=$(ls tests/*/"test_$w.sh" tests/*/"$w" 2>/dev/null | head -n 1)
            if [ -n "$found" ]; then suites="$suites $found"
            else
                echo "GC_SUITES: no suite '$w' (tests/*/test_$w.sh)"
                failed=$((failed + 1))
            fi
        fi
    done
else
    suites=$(ls tests/*/test_*.sh 2>/dev/null)
fi
GC_OMIT=${GC_OMIT:-}
omitted=""
for suite in $suites; do
    [ -e "$suite" ] || continue
    case " $GC_OMIT " in
    *" $(short "$(basename "$suite")") "*) omitted="$omitted $(basename "$suite")"; continue ;;
    esac
    run_one "$(basename "$suite")" sh "$suite"
done
[ -z "$omitted" ] || echo "omitted in this pass (GC_OMIT):$omitted"
# A required suite that never ran (not selected, or a misspelt name) cannot pass for one that did.
for r in $GC_REQUIRE; do
    case " $GC_OMIT " in *" $r "*) continue ;; esac
    case $ran in
        *" $r "*) ;;
        *)
            reqnotes="$reqnotes  $r is required but did not run (no suite or program of that name ran)$NL"
            failed=$((failed + 1))
            ;;
    esac
done
[ -z "$crashed" ] || echo "crashed or exited non-zero:$crashed"
if [ -n "$skipnotes" ]; then
    printf 'skipped:\n%s' "$skipnotes"
fi
if [ -n "$reqnotes" ]; then
    printf 'FAILED: required suites skipped or not run (GC_REQUIRE="%s" GC_REQUIRE_ALL=%s):\n%s' \
        "$GC_REQUIRE" "$GC_REQUIRE_ALL" "$reqnotes"
fi
echo "$passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
