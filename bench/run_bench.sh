#!/usr/bin/env bash
# Runs the benchmarks built in $1 (tools/run.sh bench calls it), one CSV per experiment, then
# bench_report draws the plots and writes memory.csv and summary.md beside them.
#
#   run_bench.sh BUILD_DIR [--quick] [--out DIR] [--no-peers] [--only NAME,NAME...]
#
# --only: run just these experiments (the CSVs' names: freeze, fig6a, fig6b, ...), keeping the
# other CSVs already in the directory; the report is redrawn from all of them.
# Full run: bench/results/ (what the README quotes). --quick: a subset in bench/results/quick/,
# well under a minute: a smoke test that the harness works (it asserts nothing about speed).
# The peers (CGAL, Ceres) are used when their benchmark binaries were built (and not
# --no-peers); without them our rows are still written and the skipped peers are named at the end.
set -euo pipefail

# The whole script is one function, read before it runs: editing this file during a run (it
# takes minutes) cannot change what the run executes.
main() {
    build=$1
    shift
    root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
    quick=()
    out=""
    peers=1
    only=""
    while [ $# -gt 0 ]; do
        case $1 in
            --quick) quick=(--quick) ;;
            --out) out=${2:?--out needs a directory}; shift ;;
            --no-peers) peers=0 ;;
            --only) only=",${2:?--only needs names},"; shift ;;
            *) echo "usage: run_bench.sh BUILD_DIR [--quick] [--out DIR] [--no-peers] [--only NAMES]" >&2; exit 2 ;;
        esac
        shift
    done
    if [ -z "$out" ]; then
        out="$root/bench/results"
        [ ${#quick[@]} -gt 0 ] && out="$root/bench/results/quick"
    fi
    mkdir -p "$out"
    DFFD_COMMIT=$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)
    if [ -n "$(git -C "$root" status --porcelain --untracked-files=no -- . ':!bench/results' 2>/dev/null)" ]; then
        DFFD_COMMIT="$DFFD_COMMIT+changes"
    fi
    export DFFD_COMMIT
    bin="$build/bench"
    skipped=()

    pick() {  # binary with the peer, binary without: the first if it was built (and wanted)
        if [ "$peers" = 1 ] && [ -x "$bin/$1" ]; then
            echo "$bin/$1"
        else
            echo "$bin/$2"
        fi
    }
    peer_missing() {  # binary, peer description
        [ "$peers" = 1 ] && [ -x "$bin/$1" ] && return 0
        case " ${skipped[*]:-} " in *" $2 "*) ;; *) skipped+=("$2") ;; esac
    }

    run() {  # name binary args...: writes NAME.csv atomically, timing the step
        local name=$1 exe=$2 t0
        shift 2
        case "$only" in "" | *",$name,"*) ;; *) return 0 ;; esac
        echo "== $name: $(basename "$exe") $*" >&2
        t0=$(date +%s.%N)
        "$exe" "$@" >"$out/$name.csv.tmp"
        mv "$out/$name.csv.tmp" "$out/$name.csv"
        echo "   $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s" >&2
    }

    cpus=$(getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1)
    threads=1
    [ "$cpus" -gt 1 ] && threads="1,$cpus"

    freeze=$(pick bench_freeze_cgal bench_freeze)
    peer_missing bench_freeze_cgal "CGAL (libcgal-dev)"
    fit=$(pick bench_fit_ceres bench_fit)
    peer_missing bench_fit_ceres "Ceres (libceres-dev)"
    delaunay=$(pick bench_delaunay_cgal bench_delaunay)
    sibson=$(pick bench_sibson_cgal bench_sibson)
    t_start=$(date +%s)

    # 1. The paper's freeze: the head with 30, 60 and 120 control points, against CGAL and 65 s.
    run freeze "$freeze" --experiment paper "${quick[@]}"
    # 2. Fig. 6(a): convergence for lambda 1, 2, 5, 10, with the vertex error to the truth.
    run fig6a "$bin/bench_accuracy" --experiment lambda "${quick[@]}"
    # 3. Fig. 6(b): fit time against the observations, on one thread and on every CPU, beside Ceres.
    run fig6b "$fit" "${quick[@]}" --threads "$threads"
    # 4. Scaling: freeze against model size and control points, fit against control points,
    #    Delaunay against n.
    run scaling_freeze_model "$freeze" --experiment model "${quick[@]}"
    run scaling_freeze_controls "$freeze" --experiment controls "${quick[@]}"
    run freeze_flat "$freeze" --experiment controls --flat "${quick[@]}"
    if [ ${#quick[@]} -gt 0 ]; then
        run scaling_fit_controls "$bin/bench_fit" --quick --no-peer --controls 30,120 --sizes 10000 --threads "$threads"
    else
        run scaling_fit_controls "$bin/bench_fit" --no-peer --controls 30,60,120,240,480,960 --sizes 10000 \
            --repeats 5 --threads "$threads"
        # Many controls: the head split 1-to-4 twice (23459 vertices), 960 and 3000 controls, then
        # 10^4 (one run of about a minute and a half, 1.7 GiB of arena).
        run many_controls "$bin/bench_fit" --no-peer --subdivide 2 --controls 960,3000 --sizes 10000 --repeats 3 \
            --threads 1
        run many_controls_10000 "$bin/bench_fit" --no-peer --subdivide 2 --controls 10000 --sizes 10000 --repeats 1 \
            --threads 1
        # Their orderings: the envelope against a minimum-degree factor (counts, a few seconds).
        run ordering_head "$bin/bench_ordering" --controls 240,960
        run ordering_split "$bin/bench_ordering" --subdivide 2 --controls 960,3000,10000
        # Certified coherence of the fit's attachments, by brute force (a few seconds).
        run coherence "$bin/bench_coherence" --points 10000
    fi
    run delaunay "$delaunay" "${quick[@]}"
    # The same at 10^6 with transparent huge pages for both sides (glibc's malloc asks for them:
    # Debian's default serves only those who ask), the memory setting the CLI's large arenas use.
    if [ ${#quick[@]} -eq 0 ]; then
        run delaunay_thp env GLIBC_TUNABLES=glibc.malloc.hugetlb=1 "$delaunay" --min-n 1000000
    fi
    # 6. Accuracy against the number of control points.
    run accuracy_controls "$bin/bench_accuracy" --experiment controls "${quick[@]}"
    # 7. The accuracy suite: held-out shapes, the paper's method, the robust kernel, the default.
    if [ ${#quick[@]} -gt 0 ]; then
        run accuracy_warp "$bin/bench_suite" --shape warp --quick --methods paper,robust:auto,default
    else
        for shape in warp bumps head_man lion_head devil nefertiti; do
            run "accuracy_$shape" "$bin/bench_suite" --shape "$shape" --methods paper,robust:auto,default
        done
        # What bounds the man's fit: better data, a third level, the fold guard off, a finer model.
        c3=none:auto:levels=60/240/960:its=3/3/8:sub
        run accuracy_ceiling "$bin/bench_suite" --shape head_man --sizes 10000,100000 --scans clean,inliers \
            --methods "paper,default,$c3,$c3:allow"
        run accuracy_ceiling_split "$bin/bench_suite" --shape head_man --sizes 100000 --scans clean --model-split \
            --methods "default,$c3"
    fi
    # Components: Sibson queries against CGAL's, closest-point queries against brute force and nanoflann.
    run sibson "$sibson" "${quick[@]}"
    closest=$(pick bench_closest_embree bench_closest)
    peer_missing bench_closest_embree "Embree (libembree-dev)"
    run closest "$closest" "${quick[@]}"
    # The Python module's overhead on the fit against the C API's one call, when it was built.
    py=$(sed -n 's/^Python3_EXECUTABLE:[A-Z]*=//p' "$build/CMakeCache.txt" 2>/dev/null || true)
    if [ -n "$py" ] && [ -d "$build/python/dffd" ] && [ -x "$bin/bench_fit_simple" ]; then
        PYTHONPATH="$build/python${PYTHONPATH:+:$PYTHONPATH}"
        export PYTHONPATH
        run python_overhead "$py" "$root/bench/bench_python.py" --build "$build" "${quick[@]}"
    else
        skipped+=("the Python module (DFFD_PYTHON=ON)")
    fi

    # 5. Memory, the plots and the summary.
    "$bin/bench_report" "$out"
    echo "bench: $(($(date +%s) - t_start)) s; results in $out" >&2
    if [ ${#skipped[@]} -gt 0 ]; then
        if [ "$peers" = 1 ]; then
            echo "bench: peers skipped (not installed): ${skipped[*]}" >&2
        else
            echo "bench: peers skipped (--no-peers): ${skipped[*]}" >&2
        fi
    fi
}

main "$@"
exit
