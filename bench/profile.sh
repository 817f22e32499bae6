#!/usr/bin/env bash
# Sampling profiles of the four workloads whose speed goals are not met (bench/results/summary.md,
# "Performance goals"): where each one's time goes, by function, from perf (Debian's linux-perf).
#
#   bash bench/profile.sh BUILD_DIR [--out FILE]
#
# Each case runs one benchmark under `perf record` (the cycles event, or the CPU clock where the
# machine has no hardware counters) and prints the functions above 0.5% of its samples, with the
# command. The percentages are of the whole process: each case repeats its timed work so that the
# setup (reading the head, the synthetic scan, the control mesh) is a small part; the setup's own
# functions (simplify_detail::*, synth) are printed like the others. Inlined code is charged to the
# function it is inlined into (e.g. the Sibson volumes, stolen_volumes, to dffd_sibson_query).
set -euo pipefail

build=${1:?usage: bench/profile.sh BUILD_DIR [--out FILE]}
shift
out=
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out=${2:?--out needs a file}; shift 2 ;;
        *) echo "profile.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
bin="$build/bench"
if ! command -v perf >/dev/null 2>&1; then
    echo "profile.sh: perf is not installed (Debian: apt-get install linux-perf)" >&2
    exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if ! perf record -q -o "$tmp/probe.data" -- true >/dev/null 2>&1; then
    echo "profile.sh: perf cannot record here (see /proc/sys/kernel/perf_event_paranoid)" >&2
    exit 1
fi

profile() {  # name, command...
    local name=$1
    shift
    local data="$tmp/$name.data"
    echo "## $name"
    echo "command: ${*#"$build/"}"
    perf record -q -F 2999 -o "$data" -- "$@" >"$tmp/$name.out" 2>"$tmp/$name.err" || {
        echo "profile.sh: $name failed:" >&2
        cat "$tmp/$name.err" >&2
        exit 1
    }
    local samples
    samples=$(perf report -i "$data" --stdio --no-children --sort sym 2>/dev/null |
        sed -n 's/^# Samples: \([0-9.]*[KM]*\).*/\1/p' | head -n 1)
    echo "samples: ${samples:-?}"
    echo "share,function"
    # Function names without their argument lists and template arguments, one line each.
    perf report -i "$data" --stdio --no-children --sort sym --percent-limit 0.5 2>/dev/null |
        grep -E '^ +[0-9]+\.[0-9]+%' |
        sed -E 's/^ +([0-9.]+%) +\[k\] +/\1,kernel:/; s/^ +([0-9.]+%) +\[\.\] +/\1,/; s/\(anonymous namespace\):://g; s/\(.*$//; s/<[^<>]*>//g; s/<[^<>]*>//g' |
        head -n 15
    echo
}

run() {
    echo "# Profiles (bench/profile.sh): the share of samples by function"
    echo "# $(uname -m), $(getconf _NPROCESSORS_ONLN 2>/dev/null || echo '?') CPUs, $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $(git -C "$(dirname "$0")" rev-parse --short HEAD 2>/dev/null || echo unknown)"
    echo
    # 1. The fit at 10^4 observations, 1 thread (bench_fit's scene, the paper's method, 3 iterations
    #    and the final figures): attach (the deform and the closest-point passes), assemble, LM.
    profile fit_10000 "$bin/bench_fit" --no-peer --sizes 10000 --threads 1 --repeats 60
    # 2. The closest-point passes of the fit's scene alone (bench_closest --fit-only), each pass
    #    with the fit's hints and with its own answers as hints.
    profile closest_fit_passes "$bin/bench_closest" --fit-only --repeats 40
    # 3. Delaunay, uniform points up to 10^6, 1 thread.
    profile delaunay_uniform "$bin/bench_delaunay" --max-n 1000000 --dists uniform --repeats 1
    # 4. The freeze of the head at 68 controls (the Sibson coordinates of its 1487 vertices).
    profile freeze_68 "$bin/bench_freeze" --experiment paper --controls 60 --repeats 400
}

if [ -n "$out" ]; then
    run >"$out.tmp"
    mv "$out.tmp" "$out"
    cat "$out"
else
    run
fi
