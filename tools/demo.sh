#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# The newcomer's demo (make demo): the paper's evaluation as a report (issue 12). The B-747 (block 1, the
# driver host's flight model) flies GUSTCUE_DEMO_DURATION s (default 200) controls-fixed at 400 KTAS /
# 21,000 ft through the plugin's own frozen, patchy von Karman turbulence (GUSTCUE_DEMO_INTENSITY, default
# moderate, sigma 2.18 m/s) at 500 Hz, once with the motion augmentation as configured and once with it off;
# an elevator doublet (--scenario pilot-doublet, min(30, duration) s) with and without augmentation; both
# turbulence flights again through the plugin with [can] on, driving the ODE platform's six CiA 402 drives
# (gustcue-platform --replay); a reduced OMCT on the closed loop (heave at 5 frequencies; GUSTCUE_DEMO_OMCT=0
# skips it). A progress line (percent, simulated time, real-time factor) runs meanwhile. Then
# tools/gustcue-report (Debian's /usr/bin/python3 with numpy, scipy, matplotlib) writes BUILD_DIR/report:
# index.html, summary.json and the PNG figures, all from this run's CSVs (BUILD_DIR/demo), and prints the
# summary table; the last line names the report. Its Figs. 9-11 and fit.txt are gustcue-fit on the aug-off
# flight (the B-747's a_pilot_z_mps2 over gust_w_mps; tools/README-gustcue-fit.md, "The workflow today").
# A short try: GUSTCUE_DEMO_DURATION=20 GUSTCUE_DEMO_OMCT=0 make demo (20 s flights, no OMCT).
# With HOST jsbsim (make demo HOST=jsbsim) block 1 is JSBSim's B747 instead (gustcue-jsbsim, in the venv
# BUILD_DIR/jsbsim-venv, made by tests/make-venv.sh on first use), 60 s in light turbulence at JSBSim's
# 120 Hz with the plugin's [motion] rate_hz = 480, so that each frame is 4 whole motion steps; it prints the
# table of the earlier demo (no report); its CSVs go to BUILD_DIR/demo-jsbsim.
# Usage: sh tools/demo.sh BUILD_DIR [gustcue-host|jsbsim] | --help | --version   (POSIX sh, awk and sed only)
set -eu

case ${1:-} in
    -h | --help)
        # the header comment above is the help: from its second line to the usage line
        sed -n '3,/^# Usage:/s/^# \{0,1\}//p' "$0"
        exit 0
        ;;
    --version)
        echo "gustcue demo $(sed -n '/^[^#]/p' "$(dirname "$0")/../VERSION")"
        exit 0
        ;;
    -*)
        echo "demo: unknown option '$1' (sh tools/demo.sh --help)" >&2
        exit 2
        ;;
esac
BUILD=${1:-build}
DEMO_HOST=${2:-gustcue-host}
case $DEMO_HOST in
    gustcue-host | host) DEMO_HOST=gustcue-host ;;
    jsbsim | gustcue-jsbsim) DEMO_HOST=jsbsim ;;
    *)
        echo "demo: unknown host '$DEMO_HOST' (gustcue-host or jsbsim)" >&2
        exit 2
        ;;
esac
HOST=$BUILD/gustcue-host
PLUGIN=$BUILD/gustcue.so
PLATFORM=$BUILD/gustcue-platform
MECH=data/platform-large.ini
CONF=${GUSTCUE_DEMO_CONF:-plugin.conf}
AIRCRAFT=data/b747-cruise.ini
DUR=${GUSTCUE_DEMO_DURATION:-200}
INTENSITY=${GUSTCUE_DEMO_INTENSITY:-moderate}
RATE=500 # the motion rate: one motion step a frame, so the second difference of S_I_z is the platform's own
OUT=${GUSTCUE_DEMO_OUT:-$BUILD/demo} # the run's CSVs and confs (tests put them elsewhere)
AIRCRAFT_FILE=$AIRCRAFT
if [ "$DEMO_HOST" = jsbsim ]; then
    # JSBSim's B747 rate; with [motion] rate_hz = 480 each frame is 4 whole motion steps, so S_I_z at every
    # frame is a motion step's own (no beating) and its second difference at 120 Hz measures the platform's
    # acceleration (within 0.3 % of the same flight at 480 Hz). GUSTCUE_DEMO_JSBSIM_RATE=480 flies one
    # frame per motion step, which the ODE-platform rows need (gustcue-platform --replay differentiates the
    # plugin's poses at the motion step).
    RATE=${GUSTCUE_DEMO_JSBSIM_RATE:-120}
    MOTION_RATE=480
    case $RATE in
        120 | 160 | 240 | 480) ;;
        *)
            echo "demo: GUSTCUE_DEMO_JSBSIM_RATE=$RATE: use 120, 160, 240 or 480 (whole motion steps of 1/480 s)" >&2
            exit 2
            ;;
    esac
    OUT=$BUILD/demo-jsbsim
    DUR=60
    INTENSITY=${GUSTCUE_DEMO_INTENSITY:-light}
    VENV=$BUILD/jsbsim-venv
    HOST=tools/gustcue-jsbsim
    AIRCRAFT=B747 # a JSBSim model name
    AIRCRAFT_FILE=$CONF
    if ! sh tests/make-venv.sh "$VENV" jsbsim "jsbsim==1.3.3" jsbsim >"$BUILD/jsbsim-venv.log" 2>&1; then
        echo "demo: cannot make the JSBSim venv $VENV: $(tail -n 1 "$BUILD/jsbsim-venv.log")" >&2
        exit 1
    fi
fi

for f in "$HOST" "$PLUGIN" "$PLATFORM" "$CONF" "$AIRCRAFT_FILE" "$MECH"; do
    if [ ! -f "$f" ]; then
        echo "demo: $f not found (run make first, from the top of the source tree)" >&2
        exit 1
    fi
done
mkdir -p "$OUT/cache"

# conf_set IN OUT SECTION KEY VALUE: a copy of IN with "KEY = VALUE" inside [SECTION].
conf_set() {
    awk -v sec="$3" -v key="$4" -v val="$5" '
        /^[ \t]*\[/ { name = $0; gsub(/^[ \t]*\[|\].*$/, "", name); cur = name }
        cur == sec && $1 == key && $2 == "=" { print key " = " val; next }
        { print }' "$1" >"$2"
}
AUG=$OUT/plugin-demo.conf
NOAUG=$OUT/plugin-demo-noaug.conf
conf_set "$CONF" "$AUG.1" turbulence source plugin
conf_set "$AUG.1" "$AUG.2" turbulence background false
conf_set "$AUG.2" "$AUG.3" turbulence cache_dir "$OUT/cache"
conf_set "$AUG.3" "$AUG" turbulence intensity "$INTENSITY"
if [ "$DEMO_HOST" = jsbsim ]; then
    mv "$AUG" "$AUG.4"
    conf_set "$AUG.4" "$AUG" motion rate_hz "$MOTION_RATE"
    rm -f "$AUG.4"
fi
conf_set "$AUG" "$NOAUG" augmentation enabled false
# The paper's Fig. 7 (the heave from w_G alone): block 2 as the full nonlinear equations of the same B-747
# block 1 flies ([augmentation] model = full), driven by w_G alone, trimmed, controls fixed; its a_G is
# a_aug_I_z / [augmentation] scale.
WG=$OUT/plugin-demo-wg.conf
conf_set "$AUG" "$WG.1" augmentation model full
conf_set "$WG.1" "$WG" augmentation aircraft "$(pwd)/$AIRCRAFT"
rm -f "$AUG.1" "$AUG.2" "$AUG.3" "$WG.1"

if [ "$DEMO_HOST" = gustcue-host ]; then
    # ---- the report demo (issue 12) ----
    DBL_DUR=$(awk -v d="$DUR" 'BEGIN { print (d < 30 ? d : 30) }') # the doublet flights, s
    OMCT=$BUILD/gustcue-omct
    OMCT_FREQ=0.5,1,2,5,10 # rad/s: 5 of ICAO 9625's 12 (make omct: all 12, every DOF)
    OMCT_DOF=heave
    RUN_OMCT=${GUSTCUE_DEMO_OMCT:-1}
    REPORT=${GUSTCUE_DEMO_REPORT:-$BUILD/report}
    mkdir -p "$OUT"
    PY=/usr/bin/python3
    if [ "$RUN_OMCT" = 1 ] && [ ! -f "$OMCT" ]; then
        echo "demo: $OMCT not found (run make first, from the top of the source tree)" >&2
        exit 1
    fi
    if ! "$PY" -c 'import numpy, scipy.signal, matplotlib' 2>/dev/null; then
        echo "demo: $PY lacks numpy, scipy or matplotlib (tools/install-deps installs python3-numpy," \
            "python3-scipy and python3-matplotlib)" >&2
        exit 1
    fi
    rm -f "$OUT/omct.csv" "$OUT/omct.how" "$OUT/tdelay.txt" "$OUT/bus-with-augmentation.csv"
    echo "gustcue demo: the B-747 (Roskam's data, CVODE), trimmed at 400 KTAS / 21,000 ft, controls fixed,"
    echo "  ${DUR} s at ${RATE} Hz through the plugin's frozen von Karman field ($INTENSITY turbulence, L 762 m, patchy),"
    echo "  with the motion augmentation (K/(s+10)^2, SCALE 2 0.5) and without, both also on the ODE platform;"
    echo "  an elevator doublet (${DBL_DUR} s) with and without; then the report ($REPORT)"

    # now: wall clock, s (GNU date's %N; elsewhere whole seconds)
    now() { date +%s.%N 2>/dev/null | sed 's/\.N$//; s/N$//'; }
    NSTAGES=8
    [ "$RUN_OMCT" = 1 ] && NSTAGES=9
    TOTAL_SIM=$(awk -v d="$DUR" -v b="$DBL_DUR" 'BEGIN { print 5 * d + 2 * b }')
    DONE_SIM=0 # simulated seconds of the stages done
    STAGE=0
    # stage LABEL SIM_S CSV CMD...: runs CMD in the background; while it runs, a progress line from the last
    # complete row of CSV (its first column is t_s): percent of all the flights, simulated time, real-time
    # factor; on a terminal it is redrawn every second, else printed once at the end of the stage.
    stage() {
        label=$1 sim=$2 csv=$3
        shift 3
        STAGE=$((STAGE + 1))
        t0=$(now)
        "$@" &
        pid=$!
        if [ -t 1 ]; then
            while kill -0 "$pid" 2>/dev/null; do
                t=$(tail -n 2 "$csv" 2>/dev/null | head -n 1 | cut -d, -f1)
                progress "$t" "\r"
                sleep 0.25 2>/dev/null || sleep 1 # a fraction where sleep takes one
            done
        fi
        if wait "$pid"; then rc=0; else rc=$?; fi
        if [ "$rc" -ne 0 ]; then
            [ -t 1 ] && echo
            echo "demo: $label failed (status $rc)" >&2
            exit 1
        fi
        progress "$sim" ""
        echo
        DONE_SIM=$(awk -v a="$DONE_SIM" -v b="$sim" 'BEGIN { print a + b }')
    }
    progress() { # T_S CR
        printf "%b  [%d/%d] %-40s %s" "$2" "$STAGE" "$NSTAGES" "$label" "$(awk -v t="$1" -v sim="$sim" \
            -v done="$DONE_SIM" -v tot="$TOTAL_SIM" -v t0="$t0" -v t1="$(now)" 'BEGIN {
            t += 0; if (t > sim) t = sim; if (t < 0) t = 0
            wall = t1 - t0
            pct = tot > 0 ? 100 * (done + (sim > 0 ? t : 0)) / tot : 100
            if (sim > 0) printf "%3.0f %%  t = %6.1f of %g s  %s", pct, t, sim,
                (wall > 0 && t > 0) ? sprintf("%5.1fx real time", t / wall) : ""
            else printf "%3.0f %%  %.1f s", pct, wall }')"
    }

    fly() { # conf csv scenario duration
        "$HOST" --plugin "$PLUGIN" --conf "$1" --rate "$RATE" --duration "$4" --aircraft "$AIRCRAFT" \
            --scenario "$3" --out "$2" --quiet
    }
    ride() { # host.csv conf cab.csv [bus.csv]: the flight on the ODE platform (and its bus log)
        "$PLATFORM" --conf "$2" --platform "$MECH" --replay "$1" --out "$3" ${4:+--bus-log "$4"} --quiet >"$3.sum"
    }
    omct() {
        "$OMCT" --conf "$CONF" --loop closed --platform "$MECH" --dof "$OMCT_DOF" --freq "$OMCT_FREQ" \
            --out "$OUT/omct.csv" --quiet
    }
    stage "turbulence, augmentation on" "$DUR" "$OUT/with-augmentation.csv" \
        fly "$AUG" "$OUT/with-augmentation.csv" level "$DUR"
    stage "turbulence, augmentation off" "$DUR" "$OUT/without-augmentation.csv" \
        fly "$NOAUG" "$OUT/without-augmentation.csv" level "$DUR"
    stage "w_G alone, full B-747 as block 2" "$DUR" "$OUT/wg-alone.csv" \
        fly "$WG" "$OUT/wg-alone.csv" level "$DUR"
    stage "pilot doublet, augmentation on" "$DBL_DUR" "$OUT/doublet-with-augmentation.csv" \
        fly "$AUG" "$OUT/doublet-with-augmentation.csv" pilot-doublet "$DBL_DUR"
    stage "pilot doublet, augmentation off" "$DBL_DUR" "$OUT/doublet-without-augmentation.csv" \
        fly "$NOAUG" "$OUT/doublet-without-augmentation.csv" pilot-doublet "$DBL_DUR"
    stage "ODE platform, augmentation on" "$DUR" "$OUT/cab-with-augmentation.csv" \
        ride "$OUT/with-augmentation.csv" "$AUG" "$OUT/cab-with-augmentation.csv" "$OUT/bus-with-augmentation.csv"
    stage "ODE platform, augmentation off" "$DUR" "$OUT/cab-without-augmentation.csv" \
        ride "$OUT/without-augmentation.csv" "$NOAUG" "$OUT/cab-without-augmentation.csv"
    stage "transport delay (a heave step, in process)" 0 /dev/null \
        sh -c '"$1" --conf "$2" --platform "$3" --transport-delay >"$4"' tdelay "$PLATFORM" "$AUG" "$MECH" "$OUT/tdelay.txt"
    if [ "$RUN_OMCT" = 1 ]; then
        stage "OMCT heave, closed loop, $OMCT_FREQ rad/s" 0 /dev/null omct
        echo "--loop closed (the ODE platform's drives) --dof $OMCT_DOF --freq $OMCT_FREQ rad/s" >"$OUT/omct.how"
    fi
    echo
    exec "$PY" tools/gustcue-report --run "$OUT" --conf "$AUG" --out "$REPORT"
fi

echo "gustcue demo on JSBSim: JSBSim's B747 (jsbsim $("$VENV/bin/python" -c 'import jsbsim; print(jsbsim.__version__)' 2>/dev/null)), trimmed at 400 KTAS / 21,000 ft, controls fixed,"
echo "  ${DUR} s at ${RATE} Hz (the plugin's motion chain at ${MOTION_RATE} Hz) through the plugin's frozen von Karman field"
echo "  ($INTENSITY turbulence, L 762 m, patchy), once with the motion augmentation (K/(s+10)^2, SCALE 2 0.5) and once without"
echo

# ---- the JSBSim demo (the earlier demo's table; no report) ----
run() { # conf csv label
    if ! "$VENV/bin/python" "$HOST" --plugin "$PLUGIN" --conf "$1" --rate "$RATE" --duration "$DUR" \
        --aircraft "$AIRCRAFT" --scenario level --out "$2" --quiet; then
        echo "demo: the $3 run failed (gustcue-jsbsim exited non-zero)" >&2
        exit 1
    fi
}
WITH=$OUT/with-augmentation.csv
WITHOUT=$OUT/without-augmentation.csv
run "$AUG" "$WITH" "augmented"
run "$NOAUG" "$WITHOUT" "unaugmented"

# Per run: rms of the aircraft's pilot heave acceleration, of the simulator's heave acceleration
# (second difference of S_I_z: the cue the platform gives), S_I1_z, S_I2_z, S_I_z; legs; LIMITED.
stats() {
    awk -F, -v dt="$(awk -v r="$RATE" 'BEGIN { print 1 / r }')" '
        NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        {
            n++; az = $c["a_pilot_z_mps2"]; s = $c["S_I_z"]
            saz += az * az; s1 += $c["S_I1_z"]^2; s2 += $c["S_I2_z"]^2; st += s * s
            if (n > 2) { a = (s - 2 * p1 + p2) / (dt * dt); sa += a * a; na++ }
            p2 = p1; p1 = s
            for (j = 1; j <= 6; j++) { L = $c["leg_" j "_m"]; if (lo == "" || L < lo) lo = L; if (L > hi) hi = L }
            if (int($c["faults"] / 4) % 2) lim++
        }
        END {
            printf "%.4f %.4f %.4f %.4f %.4f %.4f %.4f %d %d\n", sqrt(saz / n), sqrt(sa / na), sqrt(s1 / n),
                sqrt(s2 / n), sqrt(st / n), lo, hi, lim, n
        }' "$1"
}
set -- $(stats "$WITH")
A_AC=$1 A_SIM=$2 S1=$3 S2=$4 ST=$5 LO=$6 HI=$7 LIM=$8 N=$9
set -- $(stats "$WITHOUT")
A_SIM0=$2 S10=$3 S20=$4 ST0=$5 LO0=$6 HI0=$7 LIM0=$8

printf '                                            with augmentation   without augmentation\n'
printf '  aircraft cockpit heave accel, rms (m/s^2)       %8.4f            %8.4f\n' "$A_AC" "$A_AC"
printf '  simulator heave accel, rms (m/s^2)              %8.4f            %8.4f\n' "$A_SIM" "$A_SIM0"
printf '  ... as a share of the aircraft'"'"'s                %7.0f %%           %7.0f %%\n' \
    "$(awk -v a="$A_SIM" -v b="$A_AC" 'BEGIN { print 100 * a / b }')" \
    "$(awk -v a="$A_SIM0" -v b="$A_AC" 'BEGIN { print 100 * a / b }')"
printf '  rms primary S_I1_z (m)                          %8.4f            %8.4f\n' "$S1" "$S10"
printf '  rms augmentation S_I2_z (m)                     %8.4f            %8.4f\n' "$S2" "$S20"
printf '  rms heave S_I_z (m)                             %8.4f            %8.4f\n' "$ST" "$ST0"
printf '  leg length min .. max (m)                %.4f .. %.4f    %.4f .. %.4f\n' "$LO" "$HI" "$LO0" "$HI0"
printf '  frames with a limited leg                       %8d            %8d   (of %d)\n' "$LIM" "$LIM0" "$N"

# On the ODE platform: the same flights (every host frame's inputs, from the CSVs: the platform's motion
# does not feed back into the flight) through the plugin (gustcue-platform --replay forces [can] on), its CiA 402 master driving the six
# drives of gustcue-platform over the in-process bus; the heave specific force at the pilot, commanded
# (REFERENCE 4's f_S from the plugin's pose) and measured on the ODE cab, over the ACTIVE frames.
cab() { # host.csv conf out.csv label
    if ! "$PLATFORM" --conf "$2" --platform "$MECH" --replay "$1" --out "$3" --quiet >"$3.sum"; then
        echo "demo: the $4 flight on the ODE platform failed (gustcue-platform exited non-zero)" >&2
        exit 1
    fi
    sed 's/^frames \([0-9]*\) active \([0-9]*\) heave_cmd_rms_mps2 \([0-9.]*\) heave_cab_rms_mps2 \([0-9.]*\) .*/\1 \2 \3 \4/' "$3.sum"
}
if [ "$DEMO_HOST" = jsbsim ] && [ "$RATE" != "$MOTION_RATE" ]; then
    echo
    echo "  (the ODE-platform rows need one host frame per motion step: GUSTCUE_DEMO_JSBSIM_RATE=480 make demo HOST=jsbsim)"
    echo
    echo "The primary channel S_I1 is the same in both runs: the augmentation adds to it, and changes"
    echo "nothing else. CSVs (inputs, outputs and JSBSim's B747 state per $(awk -v r="$RATE" 'BEGIN { printf "%.3g", 1000 / r }') ms frame):"
    echo "  $WITH"
    echo "  $WITHOUT"
    exit 0
fi
set -- $(cab "$WITH" "$AUG" "$OUT/cab-with-augmentation.csv" augmented)
C_N=$1 C_ACT=$2 C_CMD=$3 C_CAB=$4
set -- $(cab "$WITHOUT" "$NOAUG" "$OUT/cab-without-augmentation.csv" unaugmented)
C_ACT0=$2 C_CMD0=$3 C_CAB0=$4
echo
echo "  on the ODE platform ($MECH: the plugin's CAN master, six CiA 402 drives, the cab on ODE),"
echo "  heave specific force at the pilot, rms of its deviation from 1 g, ACTIVE frames:"
printf '    commanded (the plugin'"'"'s pose) (m/s^2)         %8.4f            %8.4f\n' "$C_CMD" "$C_CMD0"
printf '    measured on the cab (m/s^2)                   %8.4f            %8.4f\n' "$C_CAB" "$C_CAB0"
printf '    ACTIVE frames (the rest: start-up, engage)    %8d            %8d   (of %d)\n' "$C_ACT" "$C_ACT0" "$C_N"
echo
echo "The primary channel S_I1 is the same in both runs: the augmentation adds to it, and changes"
echo "nothing else. CSVs (inputs, outputs and the B-747's state per $(awk -v r="$RATE" 'BEGIN { printf "%.3g", 1000 / r }') ms frame):"
echo "  $WITH"
echo "  $WITHOUT"
echo "and on the platform (commanded and measured cue, legs, per frame):"
echo "  $OUT/cab-with-augmentation.csv"
echo "  $OUT/cab-without-augmentation.csv"
