#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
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
# the callers turn into a loud SKIP (tests/make-venv.sh does the work). Environment: BUILD (default
# build), PYTHON (the python3 that makes the venv, default python3), CAN_PIP_TIMEOUT (seconds for the
# install, default 300). POSIX sh.
set -u
BUILD=${BUILD:-build}
TOP=$(cd "$(dirname "$0")/.." && pwd)
PIP_TIMEOUT_S=${CAN_PIP_TIMEOUT:-300} exec sh "$TOP/tests/make-venv.sh" "$BUILD/can-venv" "can canopen" \
    "python-can==4.6.1 canopen==2.4.1" "python-can canopen" "$TOP/tools"
