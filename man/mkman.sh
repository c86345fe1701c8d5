#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# Writes the man pages man/*.1 from the programs' own --help and --version (help2man, Debian's help2man
# package), so that a page can never disagree with the program it documents: the --help text is the one
# source, kept where the options are parsed. man/gustcue.h2m adds what every page shares (SEE ALSO, the
# README, the licence); a subcommand's --help (gustcue-canlog record, ...) is appended as its own section.
# The pages are committed (a Debian package installs them without running anything) and
# tests/integration/test_cli.sh regenerates them and fails when one is out of date ("make man").
#
# Usage: sh man/mkman.sh BUILD_DIR OUT_DIR     (from the top of the source tree; BUILD_DIR has the programs)
set -eu
BUILD=${1:-build}
OUT=${2:-man}
PY=${GC_MAN_PYTHON:-/usr/bin/python3}
command -v help2man >/dev/null 2>&1 || { echo "mkman: help2man is not installed (apt-get install help2man)" >&2; exit 2; }
VERSION=$(sed -n '/^[^#]/p' VERSION)
# The pages' date: the version's, not the day they were made (help2man reads SOURCE_DATE_EPOCH), so that
# regenerating an unchanged page gives the same file. 2026-12-22 00:00 UTC for 0.1.0.
: "${SOURCE_DATE_EPOCH:=1797897600}"
export SOURCE_DATE_EPOCH
# argparse wraps its --help to the terminal's width: the same width everywhere
COLUMNS=80
export COLUMNS
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# page NAME COMMAND DESCRIPTION [SUBCOMMAND...]
page() {
    name=$1 cmd=$2 desc=$3
    shift 3
    inc=$tmp/$name.h2m
    cat man/gustcue.h2m >"$inc"
    for sub in "$@"; do
        printf '[COMMAND %s]\n.nf\n' "$(echo "$sub" | tr '[:lower:]' '[:upper:]')" >>"$inc"
        # the subcommand's --help, verbatim: roff's escape and control characters quoted
        $cmd "$sub" --help | sed 's/\\/\\e/g; s/^\([.'\'']\)/\\\&\1/' >>"$inc"
        printf '.fi\n' >>"$inc"
    done
    # help2man takes the program's name from the command's last word, the launcher
    help2man --no-info --section=1 --source="gustcue $VERSION" --manual="gustcue manual" --name="$desc" \
        --include="$inc" --no-discard-stderr "$cmd" >"$tmp/$name.1"
    # A long comma-joined word (a CSV column list) may break after each comma (\: is roff's break point):
    # man --warnings would otherwise say "can't break line".
    # The licence as every file of the tree carries it, on the second line.
    sed '/^[.'\'']/!s/,\([A-Za-z_]\)/,\\:\1/g
         1a\
.\\" SPDX-License-Identifier: GPL-2.0-or-later' "$tmp/$name.1" >"$OUT/$name.1"
}

mkdir -p "$OUT"
page gustcue-host "$BUILD/gustcue-host" "driver host that loads the gustcue plugin and flies it through scripted, replayed or simulated flight"
page gustcue-platform "$BUILD/gustcue-platform" "the virtual six-leg motion base: ODE dynamics behind six emulated CiA 402 drives"
page gustcue-omct "$BUILD/gustcue-omct" "objective motion cueing test (ICAO 9625) of a gustcue configuration"
page gustcue-canlog "$PY tools/gustcue-canlog" "record, replay, verify and plot gustcue's CANopen CiA 402 traffic" record replay verify plot dbc
page gustcue-drives "$PY tools/gustcue-drives" "six emulated CANopen CiA 402 drives in cyclic synchronous position mode"
page gustcue-canopen-check "$PY tools/gustcue-canopen-check" "check gustcue's CANopen traffic with the independent canopen package" replay master
page gustcue-fit "$PY tools/gustcue-fit" "describing function a_z/w_G of a flight log and its fits as plugin.conf lines"
page gustcue-jsbsim "$PY tools/gustcue-jsbsim" "JSBSim's aircraft as the host of the gustcue plugin"
page gustcue-report "$PY tools/gustcue-report" "the gustcue demo's report: Reid and Nahon's evaluation from a run's CSVs"
GUSTCUE_XPLANEDIR=XPLANEDIR page gustcue-xplane-link "tools/gustcue-xplane-link" "link gustcue's installed X-Plane plugin into an X-Plane installation"
