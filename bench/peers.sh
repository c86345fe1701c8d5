#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# Times the peer turbulence-box generators hipersim and mannrs (PyPI) with bench/peers.py.
# Makes, once, a venv in ${BUILD:-build}/bench-venv with ${PYTHON:-python3} -m venv, pip-installs
# numpy, hipersim and mannrs into it (a failed install is reported and skipped), then runs
# bench/peers.py with the venv's python; arguments are passed on (e.g. --runs 1, --grid 8192x32x32).
# Needs PyPI only on the first run (or after a version change); exits 0 when a peer is unavailable.
# Environment: BUILD, PYTHON, HIPERSIM_SPEC (default hipersim==0.1.22), MANNRS_SPEC
# (default mannrs==2.0.0), NUMPY_SPEC (default numpy), PEERS_REINSTALL=1 to pip-install again.
set -u
BUILD=${BUILD:-build}
PYTHON=${PYTHON:-python3}
VENV=$BUILD/bench-venv
VPY=$VENV/bin/python
HERE=$(cd "$(dirname "$0")" && pwd)
NUMPY_SPEC=${NUMPY_SPEC:-numpy}
HIPERSIM_SPEC=${HIPERSIM_SPEC:-hipersim==0.1.22}
MANNRS_SPEC=${MANNRS_SPEC:-mannrs==2.0.0}

say() { echo "peers.sh: $*"; }

if [ ! -x "$VPY" ]; then
    if ! command -v "$PYTHON" >/dev/null 2>&1; then
        say "no $PYTHON on PATH: peer benchmark SKIPPED"
        exit 0
    fi
    # Debian's python3 has the venv module but not ensurepip unless python3-venv is installed.
    if ! "$PYTHON" -c 'import venv, ensurepip' >/dev/null 2>&1; then
        say "'$PYTHON -m venv' is unavailable (on Debian: apt-get install python3-venv): peer benchmark SKIPPED"
        exit 0
    fi
    say "creating venv $VENV with $("$PYTHON" -c 'import sys; print(sys.executable, sys.version.split()[0])')"
    mkdir -p "$BUILD"
    if ! "$PYTHON" -m venv "$VENV"; then
        rm -rf "$VENV"
        say "'$PYTHON -m venv' failed (on Debian it needs python3-venv): peer benchmark SKIPPED"
        exit 0
    fi
fi

# One pip install per package, so one failure does not stop the others. A stamp file per package
# records the spec that was installed, so later runs do not touch the network.
t0=$(date +%s)
installed_any=0
failed=""
for spec in "$NUMPY_SPEC" "$HIPERSIM_SPEC" "$MANNRS_SPEC"; do
    name=$(echo "$spec" | sed 's/[<>=!~ ;[].*//')
    stamp=$VENV/.installed-$name
    if [ "${PEERS_REINSTALL:-0}" != 1 ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$spec" ]; then
        continue
    fi
    installed_any=1
    log=$VENV/pip-$name.log
    say "pip install $spec (quiet; log in $log) ..."
    t1=$(date +%s)
    if "$VPY" -m pip install --disable-pip-version-check -q "$spec" >"$log" 2>&1; then
        echo "$spec" >"$stamp"
        say "  $spec installed in $(( $(date +%s) - t1 )) s"
    else
        rm -f "$stamp"
        failed="$failed $name"
        say "  pip install $spec FAILED after $(( $(date +%s) - t1 )) s; last lines of $log:"
        tail -n 5 "$log" | sed 's/^/    /'
    fi
done
if [ "$installed_any" = 1 ]; then
    say "install step took $(( $(date +%s) - t0 )) s"
else
    say "venv $VENV is up to date ($NUMPY_SPEC, $HIPERSIM_SPEC, $MANNRS_SPEC)"
fi
[ -n "$failed" ] && say "WARNING: could not install:$failed (a version already in the venv, if any, is used; otherwise peers.py reports it unavailable)"

if ! "$VPY" -c 'import sys' >/dev/null 2>&1; then
    say "venv python $VPY does not run: peer benchmark SKIPPED (remove $VENV to rebuild it)"
    exit 0
fi
say "running bench/peers.py (each run in a fresh process; a few minutes)"
exec "$VPY" "$HERE/peers.py" "$@"
