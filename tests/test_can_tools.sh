#!/bin/sh
# The CAN tools without vcan: tools/gustcue_drives.py (six emulated CiA 402 CSP drives),
# tools/gustcue-canlog (record / replay / verify) and tools/canopen_check.py (the independent check
# with the `canopen` package), all on python-can's in-process 'virtual' interface (TAP: "ok N - name"
# / "not ok N - name"). Run from the top of the source tree by tests/run-tests.sh; environment: BUILD
# (default build), PYTHON (the python3 that makes the venv, default python3), CAN_PIP_TIMEOUT
# (seconds for the install, default 300).
#
# 1. Makes (once) the venv $BUILD/can-venv and pip-installs python-can 4.6.1 and canopen 2.4.1 from
#    PyPI (the newest releases if the pins do not install). When the venv or the install is
#    impossible (no network, no venv module), prints "ok 1 - # SKIP ..." and exits 0.
# 2. Runs tools/test_can_tools.py with the venv's python: the six drives and a scripted master at
#    500 Hz, the recorded trace through `gustcue-canlog verify` (clean and corrupted copies) and
#    through canopen_check.py, fault injection (about 15-20 s in all). Also passes with Debian 12's
#    python-can 4.1.0 (BUILD pointing at a venv that has it).
# POSIX sh; python only inside the venv.
set -u
BUILD=${BUILD:-build}
PY=${PYTHON:-python3}
VENV=$BUILD/can-venv
VPY=$VENV/bin/python
PIP_TIMEOUT=${CAN_PIP_TIMEOUT:-300}
PINS="python-can==4.6.1 canopen==2.4.1"
UNPINNED="python-can canopen"

T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-can-test.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM

skip_all() {
    echo "#"
    echo "# *** SKIP: CAN tool tests not run: $1 ***"
    echo "#"
    echo "ok 1 - # SKIP python-can/canopen venv not available: $1"
    echo "1..1"
    exit 0
}

# pip_install SPEC...: installs quietly into the venv, within PIP_TIMEOUT s if timeout(1) exists.
pip_install() {
    to=""
    command -v timeout >/dev/null 2>&1 && to="timeout $PIP_TIMEOUT"
    # shellcheck disable=SC2086
    $to "$VPY" -m pip install --disable-pip-version-check --no-input -q --timeout 20 --retries 2 "$@" \
        >"$T/pip.log" 2>&1
    prc=$?
    if [ "$prc" -eq 124 ]; then pip_err="pip install $* timed out after $PIP_TIMEOUT s"
    elif [ "$prc" -ne 0 ]; then
        pip_err=$(grep -i 'error' "$T/pip.log" | tail -n 1)
        [ -n "$pip_err" ] || pip_err=$(tail -n 1 "$T/pip.log")
        pip_err="pip install $* failed (rc $prc): $pip_err"
    fi
    return "$prc"
}

venv_note=""
if ! "$VPY" -c 'import can, canopen' >/dev/null 2>&1; then
    command -v "$PY" >/dev/null 2>&1 || skip_all "no $PY on PATH"
    "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 8))' >/dev/null 2>&1 \
        || skip_all "$PY is not python >= 3.8"
    if [ ! -x "$VPY" ]; then
        "$PY" -m venv "$VENV" >"$T/venv.log" 2>&1 \
            || skip_all "$PY -m venv $VENV failed: $(tail -n 1 "$T/venv.log")"
    fi
    t_start=$(date +%s)
    # shellcheck disable=SC2086
    if ! pip_install $PINS; then
        if [ "$prc" -eq 124 ] || grep -qi 'connection\|timed out\|temporary failure\|name resolution' "$T/pip.log"
        then
            skip_all "$pip_err (network)"
        fi
        echo "# $pip_err; trying the newest releases"
        # shellcheck disable=SC2086
        pip_install $UNPINNED || skip_all "$pip_err"
    fi
    "$VPY" -c 'import can, canopen' >"$T/import.log" 2>&1 \
        || skip_all "installed but not importable: $(tail -n 1 "$T/import.log")"
    venv_note=" (installed in $(($(date +%s) - t_start)) s)"
fi
VERSIONS=$("$VPY" -c 'import can, canopen; print("python-can %s, canopen %s" % (can.__version__, canopen.__version__))')
echo "ok 1 - venv $VENV with $VERSIONS$venv_note"

to=""
command -v timeout >/dev/null 2>&1 && to="timeout 600"
$to "$VPY" tools/test_can_tools.py --tap-start 2 >"$T/out" 2>&1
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
    echo "not ok $n - tools/test_can_tools.py ran to the end (exit $rc, no summary)"
fi
if [ "$rc" -ne 0 ] && [ "$nfail" -eq 0 ]; then
    n=$((n + 1))
    nfail=1
    echo "not ok $n - tools/test_can_tools.py exited $rc"
fi
echo "1..$n"
[ "$nfail" -eq 0 ]
