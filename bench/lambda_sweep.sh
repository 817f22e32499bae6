#!/bin/bash
# The default lambda's law, chosen by the accuracy suite: for each law lambda = C (n / 10^4)^P,
# every shape and scan size of bench_suite fitted with the defaults but that lambda (the robust
# kernel, the local stiffening fold guard, the 60-vertex mesh then its subdivision, 3 and 1 iterations),
# against the paper's method on the same scan. Prints one line per case (mean symmetric surface
# distance over the covered region, x1e-3 L; inverted triangles; paper / this; for the warps the
# covered region's vertex error to the truth, RMS over L, and the paper's) and, per law, the
# geometric mean of the ratios over all 20 cases and over the four real heads, and how many warp
# cases have a covered-region vertex error above the paper's.
#
#   bench/lambda_sweep.sh BUILD_DIR [C:P ...]     (default laws: 0.3:0.5 0.5:0.5 1:0.5 1:1)
set -euo pipefail
build=${1:?usage: bench/lambda_sweep.sh BUILD_DIR [C:P ...]}
shift
laws=("$@")
[ ${#laws[@]} -gt 0 ] || laws=(0.3:0.5 0.5:0.5 1:0.5 1:1)
suite="$build/bench/bench_suite"
[ -x "$suite" ] || { echo "lambda_sweep: no $suite (build the benchmarks first)" >&2; exit 1; }
for law in "${laws[@]}"; do
    c=${law%%:*} p=${law##*:}
    for n in 1000 10000 100000; do
        l=$(awk -v c="$c" -v p="$p" -v n="$n" 'BEGIN { printf "%.6g", c * exp(p * log(n / 1e4)) }')
        for shape in warp bumps head_man lion_head devil nefertiti; do
            # The clean warps only at 10^4 (bench_suite adds a clean scan of the single size asked).
            "$suite" --shape "$shape" --sizes "$n" --methods "paper,robust:$l:levels=60/240:its=3/1:sub" |
                awk -F, -v law="$law" -v lam="$l" -v big="$n" '
                    /^#/ || $1 == "shape" { next }
                    $2 == "clean" && big != 10000 { next }
                    $4 == "paper" && $5 == 3 { paper[$2] = $6; pc[$2] = $9 }
                    $4 != "paper" { last[$2] = $6; inv[$2] = $10; vc[$2] = $9 }
                    END { for (k in last) {
                              printf "%s %s %s %s lambda=%s mean=%.2f inv=%s ratio=%.3f", law, $1, k, big, lam,
                                     1000 * last[k], inv[k], paper[k] / last[k]
                              if (vc[k] != "") printf " covered_vertex_rms=%.4f paper=%.4f", vc[k], pc[k]
                              printf "\n" } }'
        done
    done
done | awk '{ print; split($8, r, "="); g[$1] += log(r[2]); n[$1]++
              if ($2 != "warp" && $2 != "bumps") { h[$1] += log(r[2]); m[$1]++; if (r[2] < 1.5) short[$1]++ }
              else { split($9, a, "="); split($10, b, "="); w[$1]++; if (a[2] > b[2]) worse[$1]++ } }
            END { for (k in g) printf "law %s (lambda = C (n / 10^4)^P as C:P): geometric mean of paper / this %.3f over %d cases, %.3f over the %d of the real heads (%d under 1.5x); warps with a covered-region vertex error above the paper method: %d of %d\n",
                  k, exp(g[k] / n[k]), n[k], exp(h[k] / m[k]), m[k], short[k] + 0, worse[k] + 0, w[k] }'
