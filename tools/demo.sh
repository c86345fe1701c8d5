#!/bin/sh
# The newcomer's demo flight (make demo): 60 s of level flight at 21,000 ft through moderate host
# turbulence (turb:2.18:7, sigma_w = 2.18 m/s) with a 3 s pilot pull-up (-1 m/s^2 on f_z from 20 s to
# 23 s), flown twice at 60 Hz on plugin.conf: once as configured (motion augmentation enabled) and once
# with [augmentation] enabled = false. Prints how much heave the augmentation adds.
# Usage: sh tools/demo.sh BUILD_DIR     (POSIX sh, awk and sed only)
set -eu

BUILD=${1:-build}
HOST=$BUILD/gustcue-host
PLUGIN=$BUILD/gustcue.so
CONF=${GUSTCUE_DEMO_CONF:-plugin.conf}
SPEC='turb:2.18:7+step:fz:-1.0:20+step:fz:1.0:23'
DUR=60
RATE=60
OUT=$BUILD/demo

for f in "$HOST" "$PLUGIN" "$CONF"; do
    if [ ! -f "$f" ]; then
        echo "demo: $f not found (run make first, from the top of the source tree)" >&2
        exit 1
    fi
done
mkdir -p "$OUT"

# A copy of the configuration with the augmentation switched off: 'enabled = ...' inside the
# [augmentation] section is rewritten (added right after the section header if it is missing).
NOAUG=$OUT/plugin-noaug.conf
awk '
    function flush_missing() { if (inaug && !done) { print "enabled = false"; done = 1 } }
    /^[ \t]*\[/ {
        flush_missing()
        name = $0; sub(/^[ \t]*\[[ \t]*/, "", name); sub(/[ \t]*\].*$/, "", name)
        inaug = (name == "augmentation"); seen = seen || inaug
        print; next
    }
    inaug && /^[ \t]*enabled[ \t]*[=:]/ { print "enabled = false"; done = 1; next }
    { print }
    END { flush_missing(); if (!seen) print "\n[augmentation]\nenabled = false" }
' "$CONF" >"$NOAUG"

echo "gustcue demo: ${DUR} s at ${RATE} Hz, level flight at 21,000 ft / 400 kt through host turbulence"
echo "  (Dryden sigma_w 2.18 m/s, seed 7) with a pilot pull-up of -1 m/s^2 (0.1 g) on f_z from 20 s to 23 s"
echo "  --input '$SPEC'"
echo

run() { # conf csv label
    if ! "$HOST" --plugin "$PLUGIN" --conf "$1" --rate "$RATE" --duration "$DUR" --input "$SPEC" \
        --out "$2" --quiet; then
        echo "demo: the $3 run failed (gustcue-host exited non-zero)" >&2
        exit 1
    fi
}
WITH=$OUT/with-augmentation.csv
WITHOUT=$OUT/without-augmentation.csv
run "$CONF" "$WITH" "augmented"
run "$NOAUG" "$WITHOUT" "unaugmented"

# Per run: rms and peak |.| of S_I_z and S_I2_z (m), leg-length range (m), LIMITED frames, rc != 0.
stats() {
    awk -F, '
        NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        {
            n++
            z = $c["S_I_z"]; z2 = $c["S_I2_z"]; z1 = $c["S_I1_z"]
            s += z * z; s2 += z2 * z2; s1 += z1 * z1
            if (z < 0) z = -z; if (z > pk) pk = z
            if (z2 < 0) z2 = -z2; if (z2 > pk2) pk2 = z2
            for (j = 1; j <= 6; j++) {
                l = $c["leg_" j "_m"] + 0
                if (n == 1 && j == 1) { lmin = l; lmax = l }
                if (l < lmin) lmin = l; if (l > lmax) lmax = l
            }
            if (int($c["faults"] / 4) % 2 == 1) lim++
            if ($c["rc"] != 0) bad++
        }
        END {
            if (n == 0) n = 1
            printf "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %d %d\n", \
                sqrt(s / n), pk, sqrt(s2 / n), pk2, sqrt(s1 / n), lmin, lmax, lim, bad
        }' "$1"
}
A=$(stats "$WITH")
B=$(stats "$WITHOUT")

echo "$A $B" | awk '{
    ra = $1; rb = $10
    printf "                                   with augmentation   without augmentation\n"
    printf "  rms heave S_I_z           (m)    %12.4f        %12.4f\n", $1, $10
    printf "  peak |S_I_z|              (m)    %12.4f        %12.4f\n", $2, $11
    printf "  rms augmentation S_I2_z   (m)    %12.4f        %12.4f\n", $3, $12
    printf "  rms primary S_I1_z        (m)    %12.4f        %12.4f\n", $5, $14
    printf "  leg length min .. max     (m)    %6.4f .. %6.4f    %6.4f .. %6.4f\n", $6, $7, $15, $16
    printf "  frames with a limited leg        %12d        %12d\n", $8, $17
    printf "  frames with rc != 0              %12d        %12d\n", $9, $18
    print ""
    if (rb > 0)
        printf "  rms heave ratio with / without augmentation: %.2f\n", ra / rb
    else
        printf "  rms heave without augmentation is 0 (ratio undefined)\n"
}'
echo
echo "CSVs (one row per 1/${RATE} s frame, inputs then outputs; replay with --input replay:FILE):"
echo "  $WITH"
echo "  $WITHOUT"
echo "  (the unaugmented run used $NOAUG)"
