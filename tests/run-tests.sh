#!/bin/sh
# Runs every test program given on the command line (cmocka binaries, with TAP output) and every
# tests/*/test_*.sh script (which print TAP "ok N - name" / "not ok N - name" lines), then prints one
# closing line "N passed, N failed". Exits non-zero when anything failed or a program crashed.
# Environment: BUILD (the build tree, default build), PYTHON.
set -u
BUILD=${BUILD:-build}
export BUILD
passed=0
failed=0
crashed=""
log=$(mktemp)
trap 'rm -f "$log"' EXIT

run_one() {
    name=$1; shift
    CMOCKA_MESSAGE_OUTPUT=TAP "$@" >"$log" 2>&1
    rc=$?
    p=$(grep -c '^ok ' "$log")
    f=$(grep -c '^not ok ' "$log")
    # Show failures (and a crash's tail) in full, a one-line summary otherwise.
    if [ "$f" -gt 0 ] || [ "$rc" -ne 0 ]; then
        cat "$log"
    fi
    if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
        f=1
        crashed="$crashed $name(rc=$rc)"
    fi
    printf '%-28s %4d passed, %d failed\n' "$name" "$p" "$f"
    passed=$((passed + p))
    failed=$((failed + f))
}

for t in "$@"; do
    run_one "$(basename "$t")" "$t"
done
for s in tests/*/test_*.sh; do
    [ -e "$s" ] || continue
    run_one "$(basename "$s")" sh "$s"
done
[ -z "$crashed" ] || echo "crashed or exited non-zero:$crashed"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
