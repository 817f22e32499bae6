#!/usr/bin/env bash
# Same input, same bits on two machines: runs the CLI's commands with the same arguments through
# two dffd binaries (the build machine's, and a cross-built one run under qemu) and compares the
# SHA-256 of every output. Called by tools/run.sh cross ARCH after the cross build's tests.
#
#   tools/cross_compare.sh HOST_DFFD TARGET_DFFD [WORK_DIR]
#
# TARGET_DFFD is any command that runs the other binary, e.g. build-cross-aarch64/emulated/dffd
# (a wrapper that calls qemu). The pipeline is the demo's (tools/demo.sh) on the bundled head:
# synth, controls, sibson (the head's vertices and the scan in the control points), delaunay
# (of the scan), freeze, deform, align (--threads 1 and 2), controls on the aligned head, fit
# (--threads 1 and 2, and the demo's softer fit) and compare. Every command of both binaries
# reads the build machine's outputs of the earlier steps, so a difference is charged to the
# command that made it, not to everything downstream.
#
# One line per output: its name, both hashes and "identical" or "DIFFERENT"; the fit reports
# are hashed without their timings and file names. Then a line per command that was run with 1
# and 2 workers: the two outputs must be the same bits on each machine. Exits 1 on any
# difference or failed command. WORK_DIR (default: a temporary directory, removed) keeps the
# files for inspection.
set -uo pipefail
if [ $# -lt 2 ]; then
    echo "usage: tools/cross_compare.sh HOST_DFFD TARGET_DFFD [WORK_DIR]" >&2
    exit 2
fi
host=$(realpath "$1")
target=$(realpath "$2")
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -n "${3:-}" ]; then
    work=$3
    rm -rf "$work"
    mkdir -p "$work"
else
    work=$(mktemp -d)
    trap 'rm -rf "$work"' EXIT
fi
mkdir -p "$work/in" "$work/host" "$work/target"
cp "$root/data/head_cgal.obj" "$work/in/head.obj"
# deform's displacements: a few control points moved (0-based; the corners follow the 60).
printf '# i dx dy dz\n0 0.5 -0.25 1\n7 -1 0.75 0.125\n33 0.3 0.3 -0.6\n61 2 0 0\n' >"$work/in/disp.txt"

differences=0
failures=0

# canonical FILE and digest FILE: the bytes that are hashed (fit reports without their timings).
# shellcheck source=tools/canonical.sh
source "$root/tools/canonical.sh"

# step NAME STDOUT OUTPUTS -- ARGS...: runs `dffd ARGS` in host/ and in target/ (STDOUT: a file
# for standard output, or - for none), compares OUTPUTS (space-separated), then copies the host's
# outputs to in/ for the later steps.
step() {
    local name=$1 stdout=$2 outputs=$3
    shift 4
    local side bin ok=1 o
    for side in host target; do
        bin=$host
        [ "$side" = target ] && bin=$target
        if [ "$stdout" = - ]; then
            (cd "$work/$side" && "$bin" "$@") >"$work/$side/$name.stdout" 2>"$work/$side/$name.stderr"
        else
            (cd "$work/$side" && "$bin" "$@") >"$work/$side/$stdout" 2>"$work/$side/$name.stderr"
        fi
        if [ $? != 0 ]; then
            printf '%-24s FAILED on the %s: dffd %s: %s\n' "$name" "$side" "$*" "$(head -c 300 "$work/$side/$name.stderr")"
            failures=$((failures + 1))
            ok=0
        fi
    done
    [ "$ok" = 1 ] || return 0
    for o in $outputs; do
        local a b verdict=identical
        a=$(digest "$work/host/$o")
        b=$(digest "$work/target/$o")
        if [ "$a" != "$b" ]; then
            verdict=DIFFERENT
            differences=$((differences + 1))
        fi
        printf '%-24s %s %s %s\n' "$o" "$a" "$b" "$verdict"
        cp "$work/host/$o" "$work/in/$o"
    done
}

# same_bits A B: the outputs of 1 and 2 workers on each machine.
same_bits() {
    local side verdict
    for side in host target; do
        verdict=identical
        if ! cmp -s <(canonical "$work/$side/$1") <(canonical "$work/$side/$2"); then
            verdict=DIFFERENT
            differences=$((differences + 1))
        fi
        printf '%-24s %s vs %s on the %s: %s\n' "threads" "$1" "$2" "$side" "$verdict"
    done
}

echo "cross_compare: host   $host (run on this $(uname -m) machine)"
echo "cross_compare: target $target"
printf '%-24s %-64s %-64s %s\n' output host target verdict
step synth - "scan.xyz truth.obj" -- synth ../in/head.obj -o scan.xyz --truth truth.obj
step controls - "control60.obj" -- controls ../in/head.obj -n 60 -o control60.obj
step sibson_controls sibson_controls.txt "sibson_controls.txt" -- sibson ../in/control60.obj ../in/head.obj
step sibson_scan sibson_scan.txt "sibson_scan.txt" -- sibson ../in/control60.obj ../in/scan.xyz
step delaunay - "tets.txt" -- delaunay ../in/scan.xyz -o tets.txt
step freeze - "head.bind" -- freeze ../in/head.obj ../in/control60.obj -o head.bind
step deform - "deformed.obj" -- deform ../in/head.bind --displacements ../in/disp.txt -o deformed.obj
for t in 1 2; do
    step "align_t$t" - "aligned_t$t.obj align_t$t.txt" -- \
        align ../in/head.obj --points ../in/scan.xyz -o "aligned_t$t.obj" --matrix "align_t$t.txt" --threads "$t"
done
cp "$work/host/aligned_t1.obj" "$work/in/aligned.obj"
step controls_aligned - "control60_aligned.obj" -- controls ../in/aligned.obj -n 60 -o control60_aligned.obj
for t in 1 2; do
    step "fit_t$t" - "fitted_t$t.obj report_t$t.json" -- \
        fit ../in/aligned.obj ../in/control60_aligned.obj ../in/scan.xyz -o "fitted_t$t.obj" \
        --report "report_t$t.json" --threads "$t"
done
step fit_soft - "fitted_soft.obj report_soft.json" -- \
    fit ../in/aligned.obj ../in/control60_aligned.obj ../in/scan.xyz -o fitted_soft.obj \
    --lambda 0.1 --iterations 10 --report report_soft.json --threads 2
step compare compare.txt "compare.txt" -- compare ../in/fitted_soft.obj ../in/truth.obj
same_bits aligned_t1.obj aligned_t2.obj
same_bits fitted_t1.obj fitted_t2.obj
same_bits report_t1.json report_t2.json

if [ "$differences" != 0 ] || [ "$failures" != 0 ]; then
    echo "cross_compare: $differences DIFFERENT, $failures failed"
    exit 1
fi
echo "cross_compare: every output identical"
