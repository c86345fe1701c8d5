#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# The CAN tools of the package gustcue_tools without vcan: gustcue-drives (six emulated CiA 402 CSP
# drives), gustcue-canlog (record / replay / verify) and gustcue-canopen-check (the independent check
# with the `canopen` package), all on python-can's in-process 'virtual' interface (TAP: "ok N - name"
# / "not ok N - name"). Run from the top of the source tree by tests/run-tests.sh; environment: BUILD
# (default build), PYTHON (the python3 that makes the venv, default python3), CAN_PIP_TIMEOUT
# (seconds for the install, default 300).
#
# 1. Makes (once) the venv $BUILD/can-venv with python-can 4.6.1 and canopen 2.4.1 from PyPI
#    (tests/can-venv.sh, shared with tests/integration/test_vcan.sh). When the venv or the install is impossible
#    (no network, no venv module), prints "ok 1 - # SKIP ..." and exits 0.
# 2. Runs tests/python/test_can_tools.py with the venv's python: the six drives and a scripted master at
#    500 Hz, the recorded trace through `gustcue-canlog verify` (clean and corrupted copies) and
#    through gustcue-canopen-check, fault injection (about 15-20 s in all). Also passes with Debian 12's
#    python-can 4.1.0 (BUILD pointing at a venv that has it).
# POSIX sh; python only inside the venv.
set -u
BUILD=${BUILD:-build}
VPY=$BUILD/can-venv/bin/python
. "$(dirname "$0")/../tap.sh" # use_venv (ok, skip_all, notok, finish)

T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-can-test.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM

use_venv "CAN tool tests" sh tests/can-venv.sh

to=""
command -v timeout >/dev/null 2>&1 && to="timeout 600"
$to "$VPY" tests/python/test_can_tools.py --tap-start 2 >"$T/out" 2>&1
rc=$?
grep -v '^#TAPCOUNT' "$T/out"
count=$(sed -n 's/^#TAPCOUNT \([0-9]*\) \([0-9]*\)$/\1 \2/p' "$T/out")
if [ -n "$count" ]; then
    set -- $count
    n=$1
    nfail=$2
else  # it died before its summary: count what it printed, and fail
    n=$(($(grep -c '^\(not \)\{0,1\}ok [0-9]' "$T/out") + 2))
    nfail=1
    echo "not ok $n - tests/python/test_can_tools.py ran to the end (exit $rc, no summary)"
fi
if [ "$rc" -ne 0 ] && [ "$nfail" -eq 0 ]; then
    n=$((n + 1))
    nfail=1
    echo "not ok $n - tests/python/test_can_tools.py exited $rc"
fi
echo "1..$n"
[ "$nfail" -eq 0 ]
