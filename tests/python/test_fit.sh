#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# TAP tests of tools/gustcue-fit (the describing-function fit): runs tests/python/test_gustcue_fit.py with
# $PYTHON (default python3, as the other suites) and passes its TAP lines on. The script needs numpy and
# scipy: when $PYTHON lacks them (a pyenv or venv python first on PATH often does), Debian's
# /usr/bin/python3 is tried instead, and a "#" line says so. Prints "ok N - name" / "not ok N - name";
# exits non-zero if any failed. Skips (one "ok 1 - # SKIP reason", naming each python tried and what it
# lacks) only when no python with numpy/scipy is found. Run from anywhere: sh tests/python/test_fit.sh
set -u
TOP=$(cd "$(dirname "$0")/../.." && pwd)
FALLBACK=/usr/bin/python3

# has_numpy PY: true when PY runs and imports numpy, scipy.signal and scipy.optimize; else why in $why.
has_numpy() {
    if ! command -v "$1" >/dev/null 2>&1; then
        why="$1 not found"
        return 1
    fi
    if ! missing=$("$1" -c 'import numpy, scipy.signal, scipy.optimize' 2>&1); then
        why="$1 lacks numpy/scipy: $(printf '%s\n' "$missing" | tail -n 1)"
        return 1
    fi
    return 0
}

PY=${PYTHON:-python3}
reason=""
if ! has_numpy "$PY"; then
    reason=$why
    if [ "$(command -v "$PY" 2>/dev/null)" != "$FALLBACK" ] && has_numpy "$FALLBACK"; then
        echo "# $reason: using $FALLBACK"
        PY=$FALLBACK
        reason=""
    elif [ "$(command -v "$PY" 2>/dev/null)" != "$FALLBACK" ]; then
        reason="$reason; $why"
    fi
fi
if [ -n "$reason" ]; then
    reason="$reason (apt-get install python3-numpy python3-scipy, or PYTHON=a python that has them)"
    echo "########################################################################" >&2
    echo "#### test_fit.sh SKIPPED: $reason" >&2
    echo "########################################################################" >&2
    echo "ok 1 - # SKIP $reason"
    echo "1..1"
    exit 0
fi
echo "# python: $PY ($("$PY" -c 'import sys, numpy, scipy; print("Python %s, numpy %s, scipy %s" % (sys.version.split()[0], numpy.__version__, scipy.__version__))' 2>&1))"

log=$(mktemp)
trap 'rm -f "$log"' EXIT
"$PY" "$TOP/tests/python/test_gustcue_fit.py" >"$log" 2>&1
rc=$?
cat "$log"
n=$(grep -Ec '^(not )?ok ' "$log")
f=$(grep -c '^not ok ' "$log")
if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
    echo "not ok $((n + 1)) - tests/python/test_gustcue_fit.py exited with status $rc"
    exit 1
fi
[ "$f" -eq 0 ] && [ "$rc" -eq 0 ]
