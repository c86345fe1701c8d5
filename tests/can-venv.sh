#!/bin/sh
# can-venv.sh: makes (once) the venv $BUILD/can-venv with python-can and canopen from PyPI, for the CAN
# tool tests (tests/python/test_can_tools.sh) and the vcan integration tests (tests/integration/test_vcan.sh),
# and installs the tools' package into it (pip install ./tools: gustcue_tools and its console scripts
# gustcue-canlog, gustcue-drives, gustcue-canopen-check, gustcue-fit in $BUILD/can-venv/bin), again whenever
# its files (tools/pyproject.toml, tools/README.md, tools/gustcue_tools/*.py) differ from the installed
# ones (a checksum in $BUILD/can-venv/gustcue-tools.stamp). pip builds from a copy of those files, so
# nothing is written into the source tree; with setuptools and wheel in the venv that needs no network.
#
# Pins python-can 4.6.1 and canopen 2.4.1 (the newest releases when the pins do not install). Nothing
# is installed when the venv already imports both. Prints "# ..." notes, then one last line: on
# success "venv DIR with python-can X, canopen Y[ (installed in N s)], gustcue_tools V" and exit 0; when the venv or the
# install is impossible (no network, no venv module, no python >= 3.8) the reason and exit 77, which
# the callers turn into a loud SKIP. Environment: BUILD (default build), PYTHON (the python3 that
# makes the venv, default python3), CAN_PIP_TIMEOUT (seconds for the install, default 300).
# POSIX sh.
set -u
BUILD=${BUILD:-build}
PY=${PYTHON:-python3}
TOP=$(cd "$(dirname "$0")/.." && pwd)
VENV=$BUILD/can-venv
VPY=$VENV/bin/python
PIP_TIMEOUT=${CAN_PIP_TIMEOUT:-300}
PINS="python-can==4.6.1 canopen==2.4.1"
UNPINNED="python-can canopen"

T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-can-venv.XXXXXX") || { echo "mktemp failed"; exit 77; }
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM

impossible() {
    echo "$1"
    exit 77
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

note=""
if ! "$VPY" -c 'import can, canopen' >/dev/null 2>&1; then
    command -v "$PY" >/dev/null 2>&1 || impossible "no $PY on PATH"
    "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 8))' >/dev/null 2>&1 \
        || impossible "$PY is not python >= 3.8"
    if [ ! -x "$VPY" ]; then
        "$PY" -m venv "$VENV" >"$T/venv.log" 2>&1 \
            || impossible "$PY -m venv $VENV failed: $(tail -n 1 "$T/venv.log")"
    fi
    t_start=$(date +%s)
    # shellcheck disable=SC2086
    if ! pip_install $PINS; then
        if [ "$prc" -eq 124 ] || grep -qi 'connection\|timed out\|temporary failure\|name resolution' "$T/pip.log"
        then
            impossible "$pip_err (network)"
        fi
        echo "# $pip_err; trying the newest releases"
        # shellcheck disable=SC2086
        pip_install $UNPINNED || impossible "$pip_err"
    fi
    "$VPY" -c 'import can, canopen' >"$T/import.log" 2>&1 \
        || impossible "installed but not importable: $(tail -n 1 "$T/import.log")"
    note=" (installed in $(($(date +%s) - t_start)) s)"
fi
# The tools' package: reinstalled (no dependencies: they are pinned above) when its files changed.
tools_sum=$(cat "$TOP/tools/pyproject.toml" "$TOP/tools/README.md" "$TOP"/tools/gustcue_tools/*.py | cksum)
if [ "$(cat "$VENV/gustcue-tools.stamp" 2>/dev/null)" != "$tools_sum" ] ||
    ! "$VPY" -c 'import gustcue_tools' >/dev/null 2>&1; then
    mkdir "$T/tools" && cp -R "$TOP/tools/pyproject.toml" "$TOP/tools/README.md" "$TOP/tools/gustcue_tools" \
        "$T/tools/" || impossible "cannot copy tools/ to $T/tools"
    rm -rf "$T/tools/gustcue_tools/__pycache__"
    # Offline with the venv's setuptools and wheel (fetched once, into the venv); else pip fetches them
    # into a build environment.
    "$VPY" -c 'import setuptools, wheel' >/dev/null 2>&1 || pip_install setuptools wheel \
        || echo "# $pip_err: pip will fetch setuptools for each build of the tools' package"
    if ! { "$VPY" -c 'import setuptools, wheel' >/dev/null 2>&1 &&
        pip_install --no-deps --no-build-isolation --no-index --force-reinstall "$T/tools"; }; then
        if ! pip_install --no-deps --force-reinstall "$T/tools"; then
            if [ "$prc" -eq 124 ] || grep -qi 'connection\|timed out\|temporary failure\|name resolution' "$T/pip.log"
            then
                impossible "$pip_err (network)"
            fi
            echo "$pip_err"
            exit 1
        fi
    fi
    echo "$tools_sum" >"$VENV/gustcue-tools.stamp"
fi
versions=$("$VPY" -c 'import can, canopen; print("python-can %s, canopen %s" % (can.__version__, canopen.__version__))' 2>&1) \
    || impossible "$VPY cannot report the versions: $versions"
tools_version=$("$VPY" -c 'import importlib.metadata as m; print(m.version("gustcue-tools"))' 2>&1) \
    || { echo "the gustcue-tools package is not installed in $VENV: $tools_version"; exit 1; }
echo "venv $VENV with $versions$note, gustcue_tools $tools_version"
exit 0
