#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# The objective motion cueing test (ICAO 9625) through the whole chain (issue 10): gustcue-omct's table
# through the ABI for every test and frequency, and on the closed loop (the plugin on the ODE platform's
# CiA 402 drives): heave, roll and pitch within 5 % in gain and 10 deg in phase of the configured
# washout's continuous design transfer function at every frequency up to 6.31 rad/s, for the shipped
# plugin.conf and for a conf with other washout parameters (the tool derives its reference from the conf:
# its whole table on the ABI loop, and the closed loop at 0.631, 2.512 and 6.31 rad/s).
# The checker is shown to fail on a table with one gain 6 % off and one phase 11 deg off.
# Under AddressSanitizer (BUILD ending in asan) the closed loop runs two of the frequencies (1 and 6.31
# rad/s: the sanitizer checks memory, the plain build the numbers), as it is 5x slower there.
# TAP; run from the top of the source tree by tests/run-tests.sh.
set -u
BUILD=${BUILD:-build}
OMCT=$BUILD/gustcue-omct
T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-omct-test.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
. "$(dirname "$0")/../tap.sh"

[ -x "$OMCT" ] || { notok "$OMCT is built (make check builds it)"; finish; }

FREQS=0.1,0.158,0.251,0.398,0.631,1,1.585,2.512,3.981,6.31
case $BUILD in *asan*) FREQS=1,6.31 ;; esac
NF=$(echo "$FREQS" | tr ',' '\n' | grep -c .)

# within CSV: prints the rows of heave, roll and pitch at w <= 6.31 rad/s that are off by more than 5 %
# in gain or 10 deg in phase (phase difference wrapped to [-180, 180)), and the count checked last.
within() {
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        ($c["test"] == "heave" || $c["test"] == "roll" || $c["test"] == "pitch") && $c["freq_radps"] <= 6.3101 {
            n++
            g = $c["gain"] / $c["ref_gain"] - 1
            d = $c["phase_deg"] - $c["ref_phase_deg"]
            while (d >= 180) d -= 360
            while (d < -180) d += 360
            if (g > 0.05 || g < -0.05 || d > 10 || d < -10) printf "%s at %s rad/s: gain %+.1f %%, phase %+.1f deg\n", $c["test"], $c["freq_radps"], 100 * g, d
            if (g < 0) g = -g; if (d < 0) d = -d
            if (g > wg) wg = g; if (d > wd) wd = d
        }
        END { printf "checked %d worst %.2f %% %.2f deg\n", n, 100 * wg, wd }' "$1"
}

# 1. the ABI loop: the whole table (10 tests x 12 frequencies), the header exactly as specified
if "$OMCT" --conf plugin.conf --loop abi --out "$T/abi.csv" --quiet 2>"$T/abi.err"; then
    hdr=$(head -n 1 "$T/abi.csv")
    rows=$(($(wc -l <"$T/abi.csv") - 1))
    tests=$(tail -n +2 "$T/abi.csv" | cut -d, -f1 | sort -u | tr '\n' ' ')
    if [ "$hdr" = "test,dof,freq_radps,gain,phase_deg,ref_gain,ref_phase_deg" ] && [ "$rows" -eq 120 ]; then
        ok "abi loop: 120 rows (tests: $tests), header test,dof,freq_radps,gain,phase_deg,ref_gain,ref_phase_deg"
    else
        notok "abi loop: the whole table" "header '$hdr', $rows rows, tests $tests"
    fi
    out=$(within "$T/abi.csv")
    case $(echo "$out" | tail -n 1) in "checked 30 "*) [ "$(echo "$out" | wc -l)" -eq 1 ] && good=1 || good= ;; *) good= ;; esac
    [ -n "$good" ] && ok "abi loop: heave, roll, pitch up to 6.31 rad/s within 5 % / 10 deg ($(echo "$out" | tail -n 1))" ||
        notok "abi loop: heave, roll, pitch within 5 % / 10 deg" "$out"
else
    notok "gustcue-omct --loop abi ran" "$(tail -n 3 "$T/abi.err")"
fi

# 2. the checker fails on a table 6 % and 11 deg off
if [ -s "$T/abi.csv" ]; then
    awk -F, -v OFS=, 'NR == 2 && $1 == "pitch" { $4 = $4 * 1.06 } NR == 3 && $1 == "pitch" { $5 = $5 + 11 } { print }' \
        "$T/abi.csv" >"$T/bad.csv"
    nbad=$(within "$T/bad.csv" | grep -c 'rad/s:')
    [ "$nbad" -eq 2 ] && ok "the check fails on a table with one gain 6 % off and one phase 11 deg off" ||
        notok "the check fails on a planted table" "$(within "$T/bad.csv")"
fi

# 3. the closed loop, the shipped conf and one with other washout parameters
closed() { # TAG NAME CONF [FREQS]
    tag=$1
    shift
    fr=${3:-$FREQS}
    nf=$(echo "$fr" | tr ',' '\n' | grep -c .)
    t0=$(date +%s)
    if "$OMCT" --conf "$2" --loop closed --platform data/platform-large.ini --dof heave,roll,pitch --freq "$fr" \
        --out "$T/$tag.csv" --quiet 2>"$T/$tag.err"; then
        out=$(within "$T/$tag.csv")
        want="checked $((3 * nf)) "
        if [ "$(echo "$out" | wc -l)" -eq 1 ] && case $out in "$want"*) true ;; *) false ;; esac; then
            ok "closed loop on the ODE platform, $1: heave, roll, pitch at $nf frequencies ($fr rad/s) within 5 % / 10 deg ($out; $(($(date +%s) - t0)) s)"
        else
            notok "closed loop, $1: heave, roll, pitch within 5 % / 10 deg" "$out"
        fi
    else
        notok "gustcue-omct --loop closed ran ($1)" "$(tail -n 3 "$T/$tag.err")"
    fi
}
closed shipped "shipped plugin.conf" plugin.conf
awk -f tests/integration/vcan/setconf.awk \
    -v set='washout.scale_z=0.3;washout.hp_z=2.0 0.7 0.5;washout.scale_p=0.4;washout.hp_p=1.5 0.8;washout.scale_q=0.8;washout.hp_q=0.5 1.0' \
    plugin.conf >"$T/other.conf"
# The other conf: the whole table on the ABI loop (2 s: the tool's reference follows the conf at every
# frequency), and the closed loop at three frequencies (a sixth of the shipped conf's run time: the platform's
# following is the shipped run's check; what this one adds is a reference that is not the shipped one).
OTHER="other washout (heave 0.3 and 2.0/0.7/0.5, roll 0.4 and 1.5/0.8, pitch 0.8 and 0.5/1.0)"
if "$OMCT" --conf "$T/other.conf" --loop abi --out "$T/other-abi.csv" --quiet 2>"$T/other-abi.err"; then
    out=$(within "$T/other-abi.csv")
    case $(echo "$out" | tail -n 1) in "checked 30 "*) [ "$(echo "$out" | wc -l)" -eq 1 ] && good=1 || good= ;; *) good= ;; esac
    [ -n "$good" ] && ok "abi loop, $OTHER: heave, roll, pitch up to 6.31 rad/s within 5 % / 10 deg ($(echo "$out" | tail -n 1))" ||
        notok "abi loop, $OTHER: within 5 % / 10 deg" "$out"
else
    notok "gustcue-omct --loop abi ran ($OTHER)" "$(tail -n 3 "$T/other-abi.err")"
fi
case $BUILD in *asan*) OFREQS=$FREQS ;; *) OFREQS=0.631,2.512,6.31 ;; esac
closed other "$OTHER" "$T/other.conf" "$OFREQS"
finish
