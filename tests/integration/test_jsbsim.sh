#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# Block 1 against an independent model: JSBSim's B747 (PyPI jsbsim) at 400 KTAS / 21,000 ft, a 1 m/s
# updraft step, pilot-station heave acceleration (TAP: "ok N - name" / "not ok N - name").
# Run from the top of the source tree by tests/run-tests.sh; environment: BUILD (default build),
# GUSTCUE_CONF (default plugin.conf), PYTHON (the python3 that makes the venv, default python3),
# JSBSIM_PIP_TIMEOUT (seconds for the install, default 300), GUSTCUE_STEP_T0 (the time of block 1's
# gust step when its CSV has no gust column, default 1 s). Exits non-zero when any check failed.
#
# 1. Makes (once) the venv $BUILD/jsbsim-venv and pip-installs jsbsim 1.3.3 into it (the newest
#    installable release if 1.3.3 does not install; tests/make-venv.sh). When the venv or the install
#    fails (no network, no wheel for this python), prints "ok 1 - # SKIP JSBSim cross-check: its venv cannot
#    be made here: REASON" and exits 0 (a failure where GC_REQUIRE names jsbsim, tests/run-tests.sh).
# 2. Runs tests/integration/jsbsim_gust_step.py --w 1 and checks JSBSim's own result against REFERENCE section 6:
#    a jump of -0.25..-0.50 m/s^2 at the pilot at once, under 30 % of the jump 1.5 s after the step.
# 3. Compares block 1 (gustcue-host --aircraft data/b747-cruise.ini --scenario gust-step:-1, an updraft:
#    gustcue's w_G > 0 is a downdraft) with it, the issue's acceptance: "The gust-step response at the
#    pilot station is within 30 % of an independent model's": the first sample after the step within
#    30 % of JSBSim's, and the peak-normalised histories over the first 1.5 s within 0.3 rms. Skipped
#    (ok # SKIP) while gustcue-host has no --aircraft option.
# POSIX sh and awk; python only inside the venv.
set -u
BUILD=${BUILD:-build}
CONF=${GUSTCUE_CONF:-plugin.conf}
HOST=$BUILD/gustcue-host
PLUGIN=$BUILD/gustcue.so
AIRCRAFT=data/b747-cruise.ini
VENV=$BUILD/jsbsim-venv
VPY=$VENV/bin/python
JSBSIM_PIN=1.3.3
PIP_TIMEOUT=${JSBSIM_PIP_TIMEOUT:-300}
W=1
STEP_T=1        # the JSBSim script's step time, s
WINDOW=1.5      # the compared part of the histories, s after the step

. "$(dirname "$0")/../tap.sh" # ok, notok, skip, skip_all, finish, use_venv
# comment FILE: the file's lines as TAP comments.
comment() { sed 's/^/#   /' "$1"; }

T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-jsbsim-test.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM

# ---- JSBSim in its venv (made once) --------------------------------------------------------------
use_venv "JSBSim cross-check" \
    env PIP_TIMEOUT_S="$PIP_TIMEOUT" sh tests/make-venv.sh "$VENV" jsbsim "jsbsim==$JSBSIM_PIN" jsbsim
JSBSIM_VERSION=$("$VPY" -c 'import jsbsim; print(jsbsim.__version__)' 2>/dev/null)

# ---- JSBSim's own gust-step response -------------------------------------------------------------
JCSV=$T/jsbsim.csv
"$VPY" tests/integration/jsbsim_gust_step.py --w "$W" --out "$JCSV" >"$T/jsbsim.out" 2>&1
rc=$?
if [ "$rc" -eq 0 ] && [ -s "$JCSV" ]; then
    ok "JSBSim $JSBSIM_VERSION B747 trims at 21,000 ft / 400 KTAS and flies a $W m/s updraft step"
    comment "$T/jsbsim.out"
else
    notok "JSBSim $JSBSIM_VERSION B747 trims at 21,000 ft / 400 KTAS and flies a $W m/s updraft step" \
        "tests/integration/jsbsim_gust_step.py exited $rc:"
    comment "$T/jsbsim.out"
    finish
fi

JHEAD=$(head -n 1 "$JCSV")
if [ "$JHEAD" = "t_s,a_pilot_z_mps2,da_pilot_z_mps2,a_cg_z_mps2,alt_m,tas_mps" ]; then
    ok "JSBSim CSV header"
else
    notok "JSBSim CSV header" "got: $JHEAD"
fi

# at FILE TIME: the da_pilot_z_mps2 (column 3) of the first row with t_s >= TIME.
at() { awk -F, -v t="$2" 'NR > 1 && $1 >= t - 1e-6 { print $3; exit }' "$1"; }
JUMP=$(at "$JCSV" "$STEP_T")
J15=$(awk -v a="$STEP_T" -v b="$WINDOW" 'BEGIN { print a + b }')
J15=$(at "$JCSV" "$J15")
if awk -v j="$JUMP" 'BEGIN { exit !(j != "" && j + 0 >= -0.50 && j + 0 <= -0.25) }'; then
    ok "JSBSim: pilot heave acceleration jumps by -0.25..-0.50 m/s^2 at a 1 m/s updraft step ($JUMP)"
else
    notok "JSBSim: pilot heave acceleration jumps by -0.25..-0.50 m/s^2 at a 1 m/s updraft step" \
        "jump = '$JUMP' m/s^2 (REFERENCE section 6: about -0.37)"
fi
if awk -v j="$JUMP" -v v="$J15" 'BEGIN { if (v < 0) v = -v; if (j < 0) j = -j; exit !(j > 0 && v < 0.3 * j) }'
then
    ok "JSBSim: below 30 % of the jump ${WINDOW} s after the step ($J15)"
else
    notok "JSBSim: below 30 % of the jump ${WINDOW} s after the step" "value $J15 m/s^2, jump $JUMP m/s^2"
fi

# ---- block 1 against JSBSim -----------------------------------------------------------------------
C1="block 1 runs the B-747 gust step (gustcue-host --aircraft $AIRCRAFT --scenario gust-step:-1)"
C2="block 1: first sample after the step within 30 % of JSBSim's"
C3="block 1: peak-normalised pilot heave history over ${WINDOW} s within 0.3 rms of JSBSim's"
if [ ! -x "$HOST" ] || ! "$HOST" --help 2>&1 | grep -q -- --aircraft; then
    for c in "$C1" "$C2" "$C3"; do skip "gustcue-host has no --aircraft yet ($c)"; done
    finish
fi
if [ ! -f "$AIRCRAFT" ] || [ ! -f "$PLUGIN" ] || [ ! -f "$CONF" ]; then
    notok "$C1" "missing:$([ -f "$AIRCRAFT" ] || echo " $AIRCRAFT")$([ -f "$PLUGIN" ] || echo " $PLUGIN")$([ -f "$CONF" ] || echo " $CONF")"
    finish
fi
OCSV=$T/ours.csv
"$HOST" --aircraft "$AIRCRAFT" --scenario gust-step:-$W --plugin "$PLUGIN" --conf "$CONF" --rate 120 \
    --duration 5 --out "$OCSV" >"$T/host.out" 2>"$T/host.err"
rc=$?
OHEAD=$(head -n 1 "$OCSV" 2>/dev/null | tr -d '\r')
has_col() { printf ',%s,\n' "$OHEAD" | grep -q ",$1,"; }
if [ "$rc" -ne 0 ] || [ ! -s "$OCSV" ]; then
    notok "$C1" "gustcue-host exited $rc; stderr:" "$(tail -n 5 "$T/host.err")"
    finish
elif ! has_col t_s || ! has_col a_pilot_z_mps2; then
    notok "$C1" "the CSV has no t_s and/or a_pilot_z_mps2 column (pilot-station heave acceleration," \
        "body z down, m/s^2); header: $OHEAD"
    finish
else
    ok "$C1"
fi

# The comparison, in one awk pass over both files. Our step time: the first row where a gust column
# (w_G, body z, m/s) reaches half the step, if the CSV has one; otherwise 1 s (gustcue-host's default
# step time), or GUSTCUE_STEP_T0. Our change is taken from the last row before the step (0 if none).
# Prints: step_t gust_col jump_js jump_ours ratio rms peak_js peak_ours onset_t npts
awk -F, -v js_t0="$STEP_T" -v win="$WINDOW" -v w="$W" -v t0_env="${GUSTCUE_STEP_T0:-}" '
    FNR == 1 { file++ }
    file == 1 && FNR > 1 { nj++; jt[nj] = $1 - js_t0; jd[nj] = $3; next }
    file == 2 && FNR == 1 {
        for (i = 1; i <= NF; i++) { h[$i] = i }
        ct = h["t_s"]; ca = h["a_pilot_z_mps2"]
        split("host_gust_B_w w_G_mps w_g_mps wg_mps gust_w_mps", cand, " ")
        for (k = 1; k in cand; k++) if (cand[k] in h) { cg = h[cand[k]]; gname = cand[k]; break }
        next
    }
    file == 2 { no++; ot[no] = $ct + 0; oa[no] = $ca + 0; if (cg) og[no] = $cg + 0 }
    function abs(x) { return x < 0 ? -x : x }
    END {
        t0 = 1; src = "default"
        if (t0_env != "") { t0 = t0_env + 0; src = "GUSTCUE_STEP_T0" }
        else if (cg) {
            for (i = 1; i <= no; i++) if (abs(og[i]) >= 0.5 * abs(w)) { t0 = ot[i]; src = gname; break }
        }
        first = 0; pre = 0
        for (i = 1; i <= no; i++) {
            if (ot[i] < t0 - 1e-6) pre = oa[i]
            else if (!first) first = i
        }
        if (!first) { print "nostep"; exit }
        # where our response first leaves its pre-step value by 5 % of JSBSim s jump (a diagnostic)
        onset = "none"
        for (i = 1; i <= no; i++) if (abs(oa[i] - oa[1]) > 0.05 * abs(jumpj())) { onset = ot[i]; break }
        # our change at JSBSim s times after the step (linear between our post-step rows)
        np = 0; pj = 0; po = 0; k = first
        for (j = 1; j <= nj; j++) {
            if (jt[j] < -1e-6 || jt[j] > win + 1e-6) continue
            tt = t0 + jt[j]
            while (k < no && ot[k + 1] <= tt) k++
            if (tt <= ot[first] || k >= no) v = oa[k]
            else v = oa[k] + (oa[k + 1] - oa[k]) * (tt - ot[k]) / (ot[k + 1] - ot[k])
            np++; xj[np] = jd[j]; xo[np] = v - pre
            if (abs(xj[np]) > pj) pj = abs(xj[np])
            if (abs(xo[np]) > po) po = abs(xo[np])
        }
        s = 0
        for (i = 1; i <= np; i++) { d = (po > 0 ? xo[i] / po : 0) - xj[i] / pj; s += d * d }
        jo = oa[first] - pre; jjs = jumpj()
        printf "%.4f %s %.5f %.5f %.4f %.4f %.5f %.5f %s %d\n", t0, src, jjs, jo, jo / jjs, sqrt(s / np), pj, po, onset, np
    }
    function jumpj(   j) { for (j = 1; j <= nj; j++) if (jt[j] >= -1e-6) return jd[j] }
' "$JCSV" "$OCSV" >"$T/cmp" 2>"$T/cmp.err"
set -- $(cat "$T/cmp")
if [ "$#" -ne 10 ]; then
    notok "$C2" "comparison failed: $(cat "$T/cmp") $(cat "$T/cmp.err")"
    notok "$C3" "comparison failed"
    finish
fi
step_t=$1 src=$2 jj=$3 jo=$4 ratio=$5 rms=$6 pj=$7 po=$8 onset=$9
shift 9
np=$1
info="our step at t = $step_t s ($src), response onset at $onset s; jump: ours $jo, JSBSim $jj m/s^2 (ratio $ratio); peaks over ${WINDOW} s: ours $po, JSBSim $pj; rms $rms over $np samples"
if awk -v r="$ratio" 'BEGIN { d = r - 1; if (d < 0) d = -d; exit !(d <= 0.30) }'; then
    ok "$C2 ($jo vs $jj m/s^2)"
else
    notok "$C2" "$info"
fi
if awk -v r="$rms" 'BEGIN { exit !(r <= 0.3) }'; then
    ok "$C3 ($rms)"
else
    notok "$C3" "$info"
fi
echo "# $info"
finish
