#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# vcan-smoke.sh: checks that vcan0 works, for a VM (tests/integration/vm/run-in-vm.sh) or a native vcan:
# vcan0 exists and is up, and a frame sent with can-utils' cansend comes back to candump.
# Prints TAP; exits 0 only when every check passed. Environment: CAN_IF (default vcan0).
set -u
IF=${CAN_IF:-vcan0}
n=0
failed=0
ok() { n=$((n + 1)); echo "ok $n - $1"; }
not_ok() { n=$((n + 1)); failed=$((failed + 1)); echo "not ok $n - $1"; }
tmp=$(mktemp -d)
dump_pid=
trap '[ -n "$dump_pid" ] && kill "$dump_pid" 2>/dev/null; rm -rf "$tmp"' EXIT

echo "1..4"
if ip link show dev "$IF" >/dev/null 2>&1; then ok "$IF exists"; else not_ok "$IF exists"; fi
if ip link show dev "$IF" 2>/dev/null | grep -q '[<,]UP[,>]'; then ok "$IF is up"; else not_ok "$IF is up"; fi

if command -v cansend >/dev/null 2>&1 && command -v candump >/dev/null 2>&1; then
    # candump -n 1 exits after one frame; -T 10000 is its own give-up timeout (ms).
    candump -L -n 1 -T 10000 "$IF" >"$tmp/dump" 2>"$tmp/dump.err" &
    dump_pid=$!
    # Send until candump has bound its socket and seen the frame (a frame sent before it listens is lost).
    sent=0
    i=0
    while [ $i -lt 50 ] && kill -0 "$dump_pid" 2>/dev/null; do
        if cansend "$IF" 123#DEADBEEF 2>"$tmp/send.err"; then sent=1; fi
        sleep 0.2
        i=$((i + 1))
    done
    wait "$dump_pid"
    dump_pid=
    if [ $sent -eq 1 ]; then ok "cansend $IF 123#DEADBEEF"; else not_ok "cansend $IF 123#DEADBEEF: $(cat "$tmp/send.err")"; fi
    if grep -q "$IF 123#DEADBEEF" "$tmp/dump"; then
        ok "candump received 123#DEADBEEF"
    else
        not_ok "candump received 123#DEADBEEF (got: $(cat "$tmp/dump" "$tmp/dump.err" | tr '\n' ' '))"
    fi
else
    not_ok "cansend $IF 123#DEADBEEF (can-utils not installed)"
    not_ok "candump received 123#DEADBEEF (can-utils not installed)"
fi
[ $failed -eq 0 ]
