#!/bin/sh
# TAP tests of tools/gustcue-fit (the describing-function fit): runs tests/python/test_gustcue_fit.py with
# Debian's /usr/bin/python3 (a python first on PATH may lack numpy) and passes its TAP lines on.
# Prints "ok N - name" / "not ok N - name"; exits non-zero if any failed. Skips (one "ok 1 - # SKIP")
# only when /usr/bin/python3 or its numpy/scipy is missing. Run from anywhere: sh tests/python/test_fit.sh
set -u
TOP=$(cd "$(dirname "$0")/../.." && pwd)
PY=/usr/bin/python3

if [ ! -x "$PY" ]; then
    reason="$PY not found (apt-get install python3 python3-numpy python3-scipy python3-matplotlib)"
elif ! missing=$("$PY" -c 'import numpy, scipy.signal, scipy.optimize' 2>&1); then
    reason="$PY lacks numpy/scipy: $(printf '%s\n' "$missing" | tail -n 1) (apt-get install python3-numpy python3-scipy)"
else
    reason=""
fi
if [ -n "$reason" ]; then
    echo "########################################################################" >&2
    echo "#### test_fit.sh SKIPPED: $reason" >&2
    echo "########################################################################" >&2
    echo "ok 1 - # SKIP $reason"
    exit 0
fi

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
