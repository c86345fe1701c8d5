#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# TAP checks of the source tree's shape (README, Layout): modules in block folders, includes only from a
# block the module may depend on (util <- motion/turb/flight <- drives <- core; the test platform
# src/platform/ on util, motion, drives and core; the X-Plane adapter src/xplane/ on util and flight, the core
# only through the public ABI), no function in src/ over
# 90 lines, an SPDX line on every file, a purpose comment on every C file, and clang-format clean.
# Run from the top of the source tree by tests/run-tests.sh (needs git; clang-format for the last check).
set -u
n=0
fails=0
ok() { n=$((n + 1)); echo "ok $n - $1"; }
not_ok() { n=$((n + 1)); fails=$((fails + 1)); echo "not ok $n - $1"; }
check() { # check NAME OUTPUT: ok when OUTPUT is empty, else not ok with OUTPUT as diagnostics
    if [ -z "$2" ]; then ok "$1"; else not_ok "$1"; printf '%s\n' "$2" | sed 's/^/# /'; fi
}
if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    echo "ok 1 - # SKIP not a git checkout (the tree checks read git ls-files)"
    exit 0
fi

check "no module directly under src/ (only gustcue.c and gustcue.map)" \
    "$(git ls-files 'src/*' | grep -E '^src/[^/]+$' | grep -Ev '^src/gustcue\.(c|map)$')"

blocks=$(git ls-files 'src/*/*.c' | cut -d/ -f2 | sort -u)
nb=$(printf '%s\n' "$blocks" | grep -c .)
[ "$nb" -ge 5 ] && ok "$nb block folders under src/: $(echo $blocks)" || not_ok "only $nb block folders under src/"

# The blocks each may include from (besides its own folder and the public gustcue/ header).
allowed() {
    case $1 in
    util) echo "" ;;
    motion | turb | flight) echo "util" ;;
    drives) echo "util motion turb flight" ;;
    core) echo "util motion turb flight drives" ;;
    platform) echo "util motion drives core" ;; # the test platform: not in the plugin, never included by it
    xplane) echo "util flight" ;; # the X-Plane adapter (gustcue.xpl): the core only through gustcue.h's ABI
    *) echo "?" ;;
    esac
}
bad=""
for f in $(git ls-files 'src/*/*.c' 'src/*/*.h'); do
    b=$(echo "$f" | cut -d/ -f2)
    ok_dirs="$b gustcue $(allowed "$b")"
    for inc in $(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$f"); do
        d=${inc%%/*}
        [ "$d" = "$inc" ] && { bad="$bad
$f includes \"$inc\" without its block folder"; continue; }
        case " $ok_dirs " in *" $d "*) ;; *) bad="$bad
$f ($b) includes \"$inc\" ($d is not below $b)" ;; esac
    done
done
check "includes follow util <- motion/turb/flight <- drives <- core" "${bad#?}"

# A function: from a '{' in column 0 to the next '}' in column 0 (the tree's style, clang-format kept).
long=$(for f in $(git ls-files 'src/*.c'); do
    awk -v f="$f" '/^\{/ { s = NR; name = prev } /^\}/ && s { if (NR - s + 1 > 90) printf "%s:%d: %d lines (%s)\n", f, s, NR - s + 1, name; s = 0 }
        /\(/ { prev = $0 }' "$f"
done)
check "no function in src/ over 90 lines" "$long"

nospdx=$(git ls-files src include host tests bench tools fuzz man data Makefile VERSION plugin.conf .ci debian 2>/dev/null | while read -r f; do
    [ -f "$f" ] || continue
    case $f in *.png | *.csv | *.bin | *.gz | fuzz/corpus/* | fuzz/regress/*) continue ;; esac
    # formats without comments (debian/copyright is the licence statement itself, its "Files: *" covers them)
    case $f in debian/changelog | debian/source/format | debian/copyright) continue ;; esac
    head -n 3 "$f" | grep -q 'SPDX-License-Identifier: GPL-2.0-or-later' || echo "$f"
done)
check "every file under src include host tests bench tools fuzz man data debian (and Makefile, VERSION, plugin.conf) carries SPDX-License-Identifier: GPL-2.0-or-later" "$nospdx"

nopurpose=$(for f in $(git ls-files '*.c' '*.h'); do
    # line 2 opens a comment, and it says something by line 3 ("/*" alone, then " * what it is")
    sed -n '2p' "$f" | grep -q '^/\*' && sed -n '2,3p' "$f" | grep -q '[A-Za-z]\{3\}' ||
        echo "$f: line 2 is not the opening of a purpose comment"
done)
check "every .c and .h opens with a purpose comment after its SPDX line" "$nopurpose"

if command -v clang-format >/dev/null 2>&1; then
    out=$(git ls-files '*.c' '*.h' | xargs clang-format --dry-run -Werror 2>&1 | grep -E '^[^ ].*(error|warning):' | head -n 20)
    check "clang-format --dry-run -Werror on every C file ($(clang-format --version | sed 's/.*version //'))" "$out"
else
    n=$((n + 1))
    echo "ok $n - # SKIP clang-format not installed (apt-get install clang-format)"
fi
[ "$fails" -eq 0 ]
