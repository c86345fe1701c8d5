#!/bin/sh
# gustcue-host end-to-end checks against the real plugin (TAP: "ok N - name" / "not ok N - name").
# Run from the top of the source tree by tests/run-tests.sh; environment: BUILD (default build),
# GUSTCUE_CONF (default plugin.conf). Exits non-zero when any check failed. POSIX sh and awk only.
set -u
BUILD=${BUILD:-build}
CONF=${GUSTCUE_CONF:-plugin.conf}
HOST=$BUILD/gustcue-host
PLUGIN=$BUILD/gustcue.so
G=9.80665

n=0
nfail=0
ok() { n=$((n + 1)); echo "ok $n - $1"; }
notok() {
    n=$((n + 1)); nfail=$((nfail + 1)); echo "not ok $n - $1"
    shift
    for d in "$@"; do printf '#   %s\n' "$d"; done
}
# check DESC COND: ok when the shell condition COND (a string, evaluated when check runs) is true.
check() { if eval "$2"; then ok "$1"; else notok "$1"; fi; }
finish() { echo "1..$n"; [ "$nfail" -eq 0 ]; exit $?; }

T=$(mktemp -d "${TMPDIR:-/tmp}/gustcue-host-test.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM

for f in "$HOST" "$PLUGIN" "$CONF"; do
    if [ ! -f "$f" ]; then notok "$f exists"; finish; fi
done

# run_host ARGS...: runs the host on the plugin and configuration; exit status in $rc, stderr in $T/err.
run_host() { "$HOST" --plugin "$PLUGIN" --conf "$CONF" "$@" 2>"$T/err"; rc=$?; }
# col FILE NAME: the column NAME of a run CSV, one value a line (empty if there is no such column).
col() { awk -F, -v name="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == name) c = i; next }
                              c { print $c }' "$1"; }
# std FILE NAME: the population standard deviation of a column.
std() { col "$1" "$2" | awk '{ s += $1; q += $1 * $1; n++ } END { m = s / n; printf "%.6f\n", sqrt(q / n - m * m) }'; }
# nlines FILE: the number of lines.
nlines() { wc -l <"$1" | tr -d ' '; }
# positive X: X > 0.
positive() { awk -v x="$1" 'BEGIN { exit !(x > 0) }'; }
# within X REF REL: |X / REF - 1| <= REL.
within() { awk -v x="$1" -v r="$2" -v t="$3" 'BEGIN { d = x / r - 1; if (d < 0) d = -d; exit !(d <= t) }'; }

HEADER="t_s,dt_s,f_pilot_B_x,f_pilot_B_y,f_pilot_B_z,omega_B_p,omega_B_q,omega_B_r,euler_phi,euler_theta,\
euler_psi,pos_I_n,pos_I_e,pos_I_d,vel_I_n,vel_I_e,vel_I_d,tas_mps,host_gust_B_u,host_gust_B_v,host_gust_B_w,\
host_gust_B_p,host_gust_B_q,host_gust_B_r,flags,gust_B_u,gust_B_v,gust_B_w,gust_B_p,gust_B_q,gust_B_r,\
a_aug_I_x,a_aug_I_y,a_aug_I_z,S_I1_x,S_I1_y,S_I1_z,S_I2_x,S_I2_y,S_I2_z,S_I_x,S_I_y,S_I_z,beta_S_phi,\
beta_S_theta,beta_S_psi,leg_1_m,leg_2_m,leg_3_m,leg_4_m,leg_5_m,leg_6_m,state,faults,rc"

# ---- command line ------------------------------------------------------------------------------
"$HOST" --help >"$T/help" 2>&1; rc=$?
missing=""
for w in --plugin --conf --rate --duration --input --out --quiet --help level step: sine: turb: replay: \
         pause: reset: ground fx fy fz phi theta psi ug vg wg pg qg rg tas; do
    grep -q -- "$w" "$T/help" || missing="$missing $w"
done
if [ "$rc" -eq 0 ] && [ -z "$missing" ]; then ok "--help exits 0 and lists every option, term and axis"
else notok "--help exits 0 and lists every option, term and axis" "rc=$rc missing:$missing"; fi

for spec in 'step:fz:abc' 'step:zz:1' 'step:fz' 'sine:wg:1' 'turb:-1' 'turb:1:x' 'pause:3:2' 'reset' \
            'bogus' 'level+' 'level++step:fz:1' 'replay:' "replay:$T/none.csv" 'step:fz:1:2:3' 'sine:q:1:nan'; do
    run_host --duration 1 --input "$spec" >/dev/null
    term=${spec%%+*}
    if [ "$rc" -eq 2 ] && grep -q -- "--input" "$T/err" && grep -qF -- "$term" "$T/err"; then
        ok "bad spec '$spec' exits 2 with a message naming the term"
    else
        notok "bad spec '$spec' exits 2 with a message naming the term" "rc=$rc" "$(head -n 1 "$T/err")"
    fi
done

for args in '--rate 60x' '--rate 0' '--rate -5' '--duration abc' '--duration 0' '--duration' '--frobnicate' \
            'stray' '--rate='; do
    # shellcheck disable=SC2086
    run_host --duration 1 $args >/dev/null
    if [ "$rc" -eq 2 ] && [ -s "$T/err" ]; then ok "bad command line '$args' exits 2 with a message"
    else notok "bad command line '$args' exits 2 with a message" "rc=$rc"; fi
done
"$HOST" --conf "$CONF" --duration 1 >/dev/null 2>"$T/err"; rc=$?
check "missing --plugin exits 2" '[ "$rc" -eq 2 ]'
run_host --input level >/dev/null
check "missing --duration (without replay) exits 2" '[ "$rc" -eq 2 ]'

"$HOST" --plugin "$PLUGIN" --conf "$T/no/such.conf" --duration 1 >/dev/null 2>"$T/err"; rc=$?
if [ "$rc" -eq 1 ] && grep -qF "$T/no/such.conf" "$T/err"; then
    ok "a bad --conf path exits 1 with the plugin's message"
else
    notok "a bad --conf path exits 1 with the plugin's message" "rc=$rc" "$(head -n 1 "$T/err")"
fi
"$HOST" --plugin "$T/no-such.so" --conf "$CONF" --duration 1 >/dev/null 2>"$T/err"; rc=$?
check "a missing plugin library exits 1 with a message" '[ "$rc" -eq 1 ] && [ -s "$T/err" ]'

# ---- level flight ------------------------------------------------------------------------------
run_host --rate 500 --duration 2 --input level --out "$T/level.csv"
check "level for 2 s at 500 Hz exits 0" '[ "$rc" -eq 0 ]'
lines=$(nlines "$T/level.csv")
check "level for 2 s at 500 Hz writes 1001 lines (got $lines)" '[ "$lines" -eq 1001 ]'
check "the CSV header is exactly the documented one" '[ "$(head -n 1 "$T/level.csv")" = "$HEADER" ]'
check "the summary reports the frames run" 'grep -q "1000 frames" "$T/err"'

bad=$(awk -F, -v g=$G 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { k = NR - 2; t = k / 500
      if ($c["t_s"] != t || $c["dt_s"] != 1 / 500 || $c["f_pilot_B_x"] != 0 || $c["f_pilot_B_y"] != 0 ||
          $c["f_pilot_B_z"] != -g || $c["pos_I_n"] != 205.8 * t || $c["pos_I_e"] != 0 ||
          $c["pos_I_d"] != -6400.8 || $c["vel_I_n"] != 205.8 || $c["vel_I_d"] != 0 ||
          $c["tas_mps"] != 205.8 || $c["omega_B_q"] != 0 || $c["euler_theta"] != 0 ||
          $c["host_gust_B_w"] != 0 || $c["flags"] != 0) { print "row " k; exit } }' "$T/level.csv")
check "level rows carry the documented level-flight inputs${bad:+ (first bad: $bad)}" '[ -z "$bad" ]'

bad=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i ~ /^(S_I1?2?_|beta_S_)/) z[i] = $i; rc = NF; next }
    { for (i in z) if ($i != 0) { print z[i] " = " $i " at row " NR - 1; exit }
      if ($rc != 0) { print "rc = " $rc " at row " NR - 1; exit } }' "$T/level.csv")
check "level: every S_I1/S_I2/S_I and beta_S column is exactly 0 and rc is 0${bad:+ ($bad)}" '[ -z "$bad" ]'

# ---- the augmentation channel never feeds the primary one ---------------------------------------
run_host --rate 500 --duration 2 --input 'sine:wg:1:6.28' --out "$T/sine.csv"
check "sine:wg:1:6.28 exits 0 with 1000 rows" '[ "$rc" -eq 0 ] && [ "$(nlines "$T/sine.csv")" -eq 1001 ]'
bad=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { d = $c["host_gust_B_w"] - sin(6.28 * $c["t_s"]); if (d < 0) d = -d; if (d > 1e-12) { print NR - 1; exit } }' "$T/sine.csv")
check "sine:wg:1:6.28 puts sin(6.28 t) into host_gust_B_w${bad:+ (first bad row $bad)}" '[ -z "$bad" ]'
peak=$(col "$T/sine.csv" S_I2_z | awk '{ v = $1 < 0 ? -$1 : $1; if (v > p) p = v } END { printf "%.17g\n", p + 0 }')
check "sine:wg:1:6.28 gives a non-zero S_I2_z (peak |S_I2_z| = $peak m)" 'positive "$peak"'
for c in S_I1_x S_I1_y S_I1_z; do
    col "$T/level.csv" $c >"$T/a"; col "$T/sine.csv" $c >"$T/b"
    check "sine:wg:1:6.28 leaves $c identical to the level run" 'cmp -s "$T/a" "$T/b"'
done

# ---- scripted terms ----------------------------------------------------------------------------
run_host --rate 100 --duration 2 --input 'step:fz:-2:0.5+sine:q:0.1:3:1+step:tas:10' --out "$T/step.csv"
bad=$(awk -F, -v g=$G 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { t = $c["t_s"]; fz = t >= 0.5 ? -g + -2 : -g; q = t >= 1 ? 0.1 * sin(3 * (t - 1)) : 0
      tas = t >= 1 ? 205.8 + 10 : 205.8
      if ($c["f_pilot_B_z"] != fz || $c["omega_B_q"] != q || $c["tas_mps"] != tas) { print NR - 1; exit } }' "$T/step.csv")
check "step and sine terms add AMP from T0 on (step default T0 = 1 s)${bad:+ (first bad row $bad)}" '[ "$rc" -eq 0 ] && [ -z "$bad" ]'

run_host --rate 100 --duration 2 --input 'pause:0.5:1+reset:1.505+ground' --out "$T/flags.csv"
bad=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { t = $c["t_s"]; f = 2; if (t >= 0.5 && t < 1) f += 1; if (t >= 1.505 && !done) { f += 4; done = 1 }
      if ($c["flags"] != f) { print "row " NR - 1 " flags " $c["flags"] " expected " f; exit } }' "$T/flags.csv")
check "pause:T0:T1, reset:T0 (one frame) and ground set the documented flags${bad:+ ($bad)}" '[ "$rc" -eq 0 ] && [ -z "$bad" ]'

# ---- replay ------------------------------------------------------------------------------------
SPEC='turb:2.18:7+step:fz:-2:0.5+sine:q:0.05:3+sine:phi:0.02:1.3:0.2+pause:1.2:1.4+reset:1.7'
run_host --rate 60 --duration 3 --input "$SPEC" --out "$T/run.csv"
check "a mixed run exits 0" '[ "$rc" -eq 0 ]'
run_host --rate 60 --input "replay:$T/run.csv" --out "$T/replay.csv"
check "replaying a run's CSV (no --duration) exits 0" '[ "$rc" -eq 0 ]'
cut -d, -f26- "$T/run.csv" >"$T/a"; cut -d, -f26- "$T/replay.csv" >"$T/b"
check "replay:run.csv reproduces every output column byte for byte" 'cmp -s "$T/a" "$T/b"'
check "replay:run.csv reproduces the whole CSV byte for byte" 'cmp -s "$T/run.csv" "$T/replay.csv"'
run_host --rate 250 --input "replay:$T/run.csv" --out "$T/replay2.csv"
check "the replay follows the file's t_s and dt_s whatever --rate is" 'cmp -s "$T/run.csv" "$T/replay2.csv"'
run_host --input "replay:$T/run.csv" --duration 1 --out "$T/replay1.csv"
check "replay with --duration 1 runs the rows with t_s < 1 s (61 lines)" '[ "$(nlines "$T/replay1.csv")" -eq 61 ]'

# A partial replay file: only t_s (at 50 Hz), f_pilot_B_z with a non-finite value, and a foreign column.
awk -v g=$G 'BEGIN { print "comment,t_s,f_pilot_B_z"
                     for (k = 0; k < 100; k++) printf "x%d,%.17g,%s\n", k, k * 0.02, k == 40 ? "nan" : sprintf("%.17g", -g - 0.5) }' >"$T/part.csv"
run_host --input "replay:$T/part.csv" --out "$T/part-run.csv"
bad=$(awk -F, -v g=$G 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { k = NR - 2; t = $c["t_s"]; dt = k == 0 ? 1 / 60 : t - prev; prev = t
      if (t != k * 0.02 || $c["dt_s"] != dt || (k != 40 && $c["f_pilot_B_z"] != -g - 0.5) ||
          $c["pos_I_d"] != -6400.8 || $c["tas_mps"] != 205.8 || $c["pos_I_n"] != 205.8 * t) { print "row " k; exit } }' "$T/part-run.csv")
check "a partial replay file: 100 frames, dt_s from t_s (first 1/rate), level defaults elsewhere${bad:+ ($bad)}" \
    '[ "$rc" -eq 0 ] && [ "$(nlines "$T/part-run.csv")" -eq 101 ] && [ -z "$bad" ]'
bad=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { k = NR - 2; inv = (k == 40)
      if (inv != ($c["rc"] == -2) || inv != (int($c["faults"] / 1) % 2 == 1)) { print "row " k " rc " $c["rc"] " faults " $c["faults"]; exit } }' "$T/part-run.csv")
check "the non-finite replay row (only) returns GUSTCUE_ERR_INPUT with FAULT_INPUT${bad:+ ($bad)}" '[ -z "$bad" ]'
check "the summary counts the frame with rc != 0" 'grep -q "rc != 0: 1 " "$T/err"'
printf 't_s,f_pilot_B_z\n0,-9.8\n0.1,abc\n' >"$T/badrep.csv"
run_host --input "replay:$T/badrep.csv" --out "$T/x.csv"
check "a malformed replay file exits 2 naming the file, line and column" '[ "$rc" -eq 2 ] && grep -q "badrep.csv: line 3: column .f_pilot_B_z." "$T/err"'

# ---- output options ----------------------------------------------------------------------------
"$HOST" --plugin "$PLUGIN" --conf "$CONF" --rate 100 --duration 0.5 --out - --quiet >"$T/stdout.csv" 2>"$T/err"; rc=$?
check "--out - writes the CSV to stdout; --quiet leaves stderr empty" \
    '[ "$rc" -eq 0 ] && [ "$(nlines "$T/stdout.csv")" -eq 51 ] && [ ! -s "$T/err" ]'
run_host --duration 1 --out "$T/no/such/dir/x.csv"
check "an --out file that cannot be created exits 2" '[ "$rc" -eq 2 ]'

# ---- host turbulence ---------------------------------------------------------------------------
"$HOST" --plugin "$PLUGIN" --conf "$CONF" --rate 60 --duration 600 --input 'turb:2.18:7' --out - --quiet \
    >"$T/turb.csv" 2>"$T/err"; rc=$?
s=$(std "$T/turb.csv" host_gust_B_w)
check "turb:2.18:7 over 600 s at 60 Hz: std of w_G = $s m/s, within 5 % of 2.18" \
    '[ "$rc" -eq 0 ] && within "$s" 2.18 0.05'
col "$T/turb.csv" host_gust_B_w | head -n 600 >"$T/a"
run_host --rate 60 --duration 10 --input 'turb:2.18:7' --out "$T/turb7.csv"
col "$T/turb7.csv" host_gust_B_w >"$T/b"
check "turb is deterministic (same seed, same w_G)" 'cmp -s "$T/a" "$T/b"'
run_host --rate 60 --duration 10 --input 'turb:2.18:8' --out "$T/turb8.csv"
col "$T/turb8.csv" host_gust_B_w >"$T/b"
check "turb with another seed gives another w_G" '! cmp -s "$T/a" "$T/b"'
# The filter is discretised exactly, so its statistics do not depend on the frame rate: a long run
# at 2 Hz (frames longer than the plugin's catch-up; only the host's w_G column is looked at) has
# std within 2.5 % of sigma (the statistical spread over 20000 s is about 0.7 %).
"$HOST" --plugin "$PLUGIN" --conf "$CONF" --rate 2 --duration 20000 --input 'turb:1.5:3' --out - --quiet \
    >"$T/turb2.csv" 2>/dev/null
s=$(std "$T/turb2.csv" host_gust_B_w)
check "turb:1.5:3 over 20000 s at 2 Hz: std of w_G = $s m/s, within 2.5 % of 1.5" 'within "$s" 1.5 0.025'

finish
