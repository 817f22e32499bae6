#!/usr/bin/env bash
# Smoke test of the benchmark harness (bench/run_bench.sh --quick): it must write every CSV, the
# plots, memory.csv and summary.md, without the peers and (when they were built) with them. It
# asserts nothing about speed.
#
#   bench_smoke.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=$1
out=$2
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
rm -rf "$out"
mkdir -p "$out"
fails=0
fail() {
    echo "FAIL: $*" >&2
    fails=$((fails + 1))
}

experiments=(freeze fig6a fig6b scaling_freeze_model scaling_freeze_controls scaling_fit_controls delaunay
    accuracy_controls sibson closest)
# The Python module's overhead, when the module was built (DFFD_PYTHON).
[ -d "$build/python/dffd" ] && experiments+=(python_overhead)
plots=(fig6a_median fig6a_vertex_error fig6b scaling_freeze_model scaling_freeze_controls scaling_fit_controls
    scaling_delaunay accuracy_controls)

check_dir() {  # dir
    local d=$1 e rows
    for e in "${experiments[@]}" memory; do
        if [ ! -s "$d/$e.csv" ]; then
            fail "$d/$e.csv missing or empty"
            continue
        fi
        head -1 "$d/$e.csv" | grep -q '^# machine=.*compiler=.*flags=.*commit=.*date=' ||
            fail "$d/$e.csv: no machine/compiler/flags/commit/date header line"
        rows=$(grep -vc '^#' "$d/$e.csv" || true)
        [ "$rows" -ge 2 ] || fail "$d/$e.csv: no data rows under the column header"
    done
    for p in "${plots[@]}"; do
        if [ ! -s "$d/$p.svg" ]; then
            fail "$d/$p.svg missing"
            continue
        fi
        if command -v xmllint >/dev/null 2>&1; then
            xmllint --noout "$d/$p.svg" 2>/dev/null || fail "$d/$p.svg is not well-formed XML"
        else
            head -c 200 "$d/$p.svg" | grep -q '<svg' || fail "$d/$p.svg does not start an SVG"
            tail -c 20 "$d/$p.svg" | grep -q '</svg>' || fail "$d/$p.svg is not closed"
        fi
        grep -q 'no data' "$d/$p.svg" && fail "$d/$p.svg has no data"
    done
    grep -q '^## Headline ratios' "$d/summary.md" || fail "$d/summary.md: no headline table"
    grep -q '^## Memory' "$d/summary.md" || fail "$d/summary.md: no memory table"
    # The fit scene's floor: each pass with its own answers as hints, and the table built on it.
    grep -q '^fit_pass,[0-9]*,exact,' "$d/closest.csv" || fail "closest.csv: no fit_pass rows with exact hints"
    grep -q '^# fit_floor,[0-9]*,passes=4,hinted_ms=[0-9.]*,exact_hints_ms=[0-9.]*,' "$d/closest.csv" ||
        fail "closest.csv: no fit_floor line"
    grep -q '^| fit, 10^4 observations, 1 thread: <= 12 ms | the 4 closest-point passes' "$d/summary.md" ||
        fail "$d/summary.md: no row of what bounds the fit"
    ls "$d" | grep -q '\.tmp$' && fail "$d: a temporary file was left behind"
    # Fig. 6(a): every lambda starts from the same model, so iteration 0 is the same row but lambda.
    local starts
    starts=$(awk -F, '!/^#/ && $6 == "0" { print $7 "," $9 }' "$d/fig6a.csv" | sort -u | wc -l)
    [ "$starts" = 1 ] || fail "fig6a.csv: the lambdas do not share their start ($starts distinct)"
    # The distances fall from the start.
    awk -F, '!/^#/ && $6 ~ /^[0-9]+$/ { if ($6 == "0") s[$4] = $7; else if ($7 >= s[$4]) bad = 1 }
        END { exit bad }' "$d/fig6a.csv" || fail "fig6a.csv: a median distance did not fall below the start's"
    return 0
}

# Usage errors.
if bash "$root/bench/run_bench.sh" "$build" --bogus >/dev/null 2>&1; then fail "run_bench.sh accepted --bogus"; fi

# 1. Without the peers.
log="$out/no_peers.log"
if ! bash "$root/bench/run_bench.sh" "$build" --quick --no-peers --out "$out/no_peers" 2>"$log" >/dev/null; then
    cat "$log" >&2
    fail "run_bench.sh --quick --no-peers failed"
fi
grep -q 'peers skipped (--no-peers)' "$log" || fail "the skipped peers were not named"
check_dir "$out/no_peers"
grep -q '^cgal,' "$out/no_peers/freeze.csv" && fail "freeze.csv has CGAL rows with --no-peers"
grep -q '^ceres,' "$out/no_peers/fig6b.csv" && fail "fig6b.csv has Ceres rows with --no-peers"
grep -q 'not run' "$out/no_peers/summary.md" || fail "summary.md does not say the peers were not run"

# 2. With the peers, when their binaries were built.
if [ -x "$build/bench/bench_freeze_cgal" ] || [ -x "$build/bench/bench_fit_ceres" ]; then
    log="$out/peers.log"
    if ! bash "$root/bench/run_bench.sh" "$build" --quick --out "$out/peers" 2>"$log" >/dev/null; then
        cat "$log" >&2
        fail "run_bench.sh --quick failed"
    fi
    check_dir "$out/peers"
    if [ -x "$build/bench/bench_freeze_cgal" ]; then
        grep -q '^cgal,' "$out/peers/freeze.csv" || fail "freeze.csv has no CGAL rows"
    fi
    if [ -x "$build/bench/bench_fit_ceres" ]; then
        grep -q '^ceres,' "$out/peers/fig6b.csv" || fail "fig6b.csv has no Ceres rows"
    fi
    # The accuracy experiments are deterministic: the same numbers in both runs (but the time).
    for e in fig6a accuracy_controls; do
        if ! diff <(grep -v '^#' "$out/no_peers/$e.csv" | cut -d, -f1-13) \
            <(grep -v '^#' "$out/peers/$e.csv" | cut -d, -f1-13) >/dev/null; then
            fail "$e.csv differs between two runs"
        fi
    done
else
    echo "bench_smoke: no peer binaries built: the run with peers is skipped" >&2
fi

if [ "$fails" -gt 0 ]; then
    echo "bench_smoke: $fails failure(s)" >&2
    exit 1
fi
echo "bench_smoke: ok"
