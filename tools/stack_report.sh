#!/usr/bin/env bash
# The core's worst-case stack depth and a recursion check, from GCC's call graph with stack usage
# (-fcallgraph-info=su: one .ci file per translation unit, each function's frame size and its
# calls).
#
#   tools/stack_report.sh [BUILD_DIR [LIMIT_BYTES]]
#       (default build-stack; configures and builds the core there; exits 1 when the deepest chain
#       exceeds LIMIT_BYTES, default 65536)
#
# For every public entry point (an external dffd_* function of the core) it prints the deepest
# chain of frames below it and their sum, then the largest of all. Indirect calls (the core's own
# worker tasks, handed to the parallel hook by pointer) are charged with the deepest task of the
# core: every function whose signature is a task's, (void*, uint32_t, uint32_t). What the call
# graph cannot see is listed, not hidden: the C library functions called (memcpy, sqrt, exp, ...;
# their frames are not in the sum), the parallel hook and the options' callbacks (the caller's
# code), and frames GCC marks "dynamic" (alloca or variable-length arrays; "dynamic,bounded" frames
# have a known bound and are counted with it). Exits 1 on recursion (a cycle in the call graph)
# or an unbounded frame.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build-stack}
limit=${2:-65536}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DDFFD_BUILD_BENCH=OFF -DDFFD_BUILD_TESTS=OFF \
    -DDFFD_BUILD_CLI=OFF -DCMAKE_CXX_FLAGS="-fcallgraph-info=su" >/dev/null
cmake --build "$build" --target dffd_core -j "$(nproc 2>/dev/null || echo 2)" >/dev/null
mapfile -t files < <(find "$build/CMakeFiles/dffd_core.dir" -name '*.ci' | sort)
[ ${#files[@]} -gt 0 ] || { echo "stack_report: no .ci files in $build" >&2; exit 1; }

awk -v limit="$limit" '
function q(s, key,   i, r) {  # the quoted value after key: in a .ci line
    i = index(s, key ": \"")
    if (!i) return ""
    r = substr(s, i + length(key) + 3)
    return substr(r, 1, index(r, "\"") - 1)
}
/^node:/ {
    t = q($0, "title"); l = q($0, "label")
    name[t] = l; sub(/\\n.*/, "", name[t])
    if (match(l, /[0-9]+ bytes \([a-z,]+\)/)) {
        s = substr(l, RSTART, RLENGTH)
        frame[t] = s + 0
        kind[t] = s; sub(/^[0-9]+ bytes \(/, "", kind[t]); sub(/\)$/, "", kind[t])
        defined[t] = 1
        if (name[t] ~ /\(void\*, uint32_t, uint32_t\)$/) task[t] = 1
    }
}
/^edge:/ {
    s = q($0, "sourcename"); d = q($0, "targetname")
    key = s SUBSEP d
    if (!(key in seen)) { seen[key] = 1; ncallee[s]++; callee[s, ncallee[s]] = d }
}
# deepest(f): the largest sum of frames from f down; 0 for what the graph cannot see.
function deepest(f,   i, c, best, v, b) {
    if (f in memo) return memo[f]
    if (f in onstack) { cycle = cycle "\n  " name[f]; return 0 }
    onstack[f] = 1
    best = 0; next_of[f] = ""
    for (i = 1; i <= ncallee[f]; i++) {
        c = callee[f, i]
        if (c == "__indirect_call") { v = deepest_task(); if (v > best) { best = v; next_of[f] = worst_task } continue }
        if (!(c in defined)) { external[name[c] == "" ? c : name[c]] = 1; continue }
        v = deepest(c)
        if (v > best) { best = v; next_of[f] = c }
    }
    delete onstack[f]
    if (kind[f] == "dynamic") unbounded = unbounded "\n  " name[f]
    memo[f] = frame[f] + best
    return memo[f]
}
function deepest_task(   t, v) {
    if (task_done) return task_best
    task_done = 1; task_best = 0
    for (t in task) { v = deepest(t); if (v > task_best) { task_best = v; worst_task = t } }
    return task_best
}
function chain(f,   s, n) {
    s = ""; n = 0
    while (f != "" && n < 64) { s = s "\n      " frame[f] " B  " name[f]; f = next_of[f]; n++ }
    return s
}
END {
    for (t in defined) if (t !~ /:/ && t ~ /^dffd_/) entry[t] = deepest(t)
    m = 0
    for (t in entry) { printf "%7d B  %s\n", entry[t], t | "sort -rn"; if (entry[t] > m) { m = entry[t]; worst = t } }
    close("sort -rn")
    printf "\ndeepest: %d bytes, from %s:%s\n", m, worst, chain(worst)
    printf "deepest worker task: %d bytes (%s), charged at every indirect call\n", task_best, name[worst_task]
    ext = ""
    for (e in external) ext = ext " " e
    printf "not in the sums (C library, called from the core):%s\n", ext
    if (cycle != "") { printf "RECURSION: a cycle through:%s\n", cycle; bad = 1 } else print "recursion: none"
    if (unbounded != "") { printf "UNBOUNDED frames:%s\n", unbounded; bad = 1 } else print "unbounded frames: none"
    if (m > limit + 0) { printf "OVER THE LIMIT: %d > %d bytes\n", m, limit; bad = 1 }
    exit bad
}' "${files[@]}"
