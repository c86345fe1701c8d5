# SPDX-License-Identifier: GPL-2.0-or-later
# tap.sh: the TAP helpers of the shell suites (tests/*/test_*.sh), sourced: . "$(dirname "$0")/../tap.sh"
# Prints "ok N - name" / "not ok N - name" lines numbered from 1, a skip as "ok N - # SKIP reason" (which
# tests/run-tests.sh counts as skipped, not passed), and the plan "1..N" last (finish). POSIX sh.

n=0     # TAP lines printed so far
nfail=0 # of which "not ok"

# ok DESC: a passed check.
ok() { n=$((n + 1)); echo "ok $n - $1"; }
# notok DESC [DETAIL...]: a failed check, each DETAIL on a "#   " line below it.
notok() {
    n=$((n + 1)); nfail=$((nfail + 1)); echo "not ok $n - $1"
    shift
    for d in "$@"; do printf '#   %s\n' "$d"; done
}
# check DESC COND: ok when the shell condition COND (a string, evaluated when check runs) is true.
check() { if eval "$2"; then ok "$1"; else notok "$1"; fi; }
# skip REASON: one check not run here.
skip() { n=$((n + 1)); echo "ok $n - # SKIP $1"; }
# finish: the plan, then exit 0 when nothing failed, else 1.
finish() { echo "1..$n"; [ "$nfail" -eq 0 ]; exit $?; }
# skip_all WHAT REASON: the rest of the suite cannot run here: a loud banner, one skip, the plan, exit 0.
skip_all() {
    echo "#"
    echo "# *** SKIP: $1 not run: $2 ***"
    echo "#"
    skip "$1: $2"
    finish
}
# use_venv WHAT CMD...: runs CMD, a venv maker (tests/make-venv.sh, tests/can-venv.sh), passing its
# "#" notes on. Its last line becomes an ok; exit 77 (the venv is impossible here) skips the rest of
# the suite (skip_all WHAT); any other failure is a not ok and ends the suite. Needs $T, a temporary dir.
use_venv() {
    what=$1
    shift
    "$@" >"$T/venv.out"
    vrc=$?
    grep '^#' "$T/venv.out"
    venv_line=$(grep -v '^#' "$T/venv.out" | tail -n 1)
    [ "$vrc" -eq 77 ] && skip_all "$what" "its venv cannot be made here: $venv_line"
    if [ "$vrc" -ne 0 ]; then
        notok "$* exited $vrc: $venv_line"
        finish
    fi
    ok "$venv_line"
}
