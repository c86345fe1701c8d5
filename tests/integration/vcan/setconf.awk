# SPDX-License-Identifier: GPL-2.0-or-later
# setconf.awk: sets INI keys in a copy of plugin.conf. Usage:
#   awk -f tests/integration/vcan/setconf.awk -v set='can.enabled=true;can.interface=vcan0;motion.rate_hz=100' plugin.conf
# Each SECTION.KEY=VALUE replaces the key's line in that section (with its continuation lines, which
# are indented), or is added at the end of the section when the file does not have it. A section that
# the file does not have is an error (exit 1): the test confs only edit what plugin.conf ships.
BEGIN {
    n = split(set, items, ";")
    for (i = 1; i <= n; i++) {
        if (items[i] == "") continue
        eq = index(items[i], "="); dot = index(items[i], ".")
        if (eq == 0 || dot == 0 || dot > eq) { print "setconf: bad item '" items[i] "'" > "/dev/stderr"; exit 1 }
        sec = substr(items[i], 1, dot - 1); key = substr(items[i], dot + 1, eq - dot - 1)
        val[sec SUBSEP key] = substr(items[i], eq + 1)
        order[++nk] = sec SUBSEP key
        want[sec] = 1
    }
    cur = ""; skipping = 0
}
function flush_section(s,    j, sk) {
    for (j = 1; j <= nk; j++) {
        split(order[j], sk, SUBSEP)
        if (sk[1] == s && !(order[j] in done)) { print sk[2] " = " val[order[j]]; done[order[j]] = 1 }
    }
}
/^[ \t]*\[[^]]*\][ \t]*$/ {
    if (cur != "") flush_section(cur)
    cur = $0; gsub(/^[ \t]*\[|\][ \t]*$/, "", cur); seen[cur] = 1; skipping = 0
    print; next
}
skipping && /^[ \t]+[^ \t;]/ { next }   # continuation line of a replaced key
{ skipping = 0 }
/^[A-Za-z_][A-Za-z0-9_]*[ \t]*=/ {
    k = $0; sub(/[ \t]*=.*/, "", k)
    if ((cur SUBSEP k) in val) {
        print k " = " val[cur SUBSEP k]; done[cur SUBSEP k] = 1; skipping = 1; next
    }
}
{ print }
END {
    if (cur != "") flush_section(cur)
    for (s in want) if (!(s in seen)) { print "setconf: no section [" s "]" > "/dev/stderr"; exit 1 }
}
