#!/usr/bin/env bash
# The demo: the whole pipeline on the bundled generic head (data/head_cgal.obj), with a known
# truth. Called by tools/run.sh demo with the path of the built binary. Writes into out/.
#
#   1. a synthetic scan: the head moved by a smooth warp that is not a DFFD and by a rigid
#      misalignment, sampled with noise 0.5% of its size, 20% outliers, the back missing;
#   2. align: a robust ICP (rigid + scale) of the generic head to the scan;
#   3. an automatic control mesh of 60 vertices on the aligned head;
#   4. fit with the defaults: coarse to fine (the control mesh, 3 iterations, then its
#      subdivision, 1 iteration), the robust kernel, lambda 0.5 sqrt(n / 10^4), the local stiffening fold guard;
#   5. the paper's method on the same inputs (one level, exp weights, lambda 1, 3 iterations);
#   6. the error to the truth before and after;
#   7. pictures of the head before and after the fit, the scan's points on the first;
#   8. the fit's error heatmap: each vertex's distance to the truth's surface, as a coloured PLY
#      and as a picture with its colour bar (docs/demo_heatmap.png is this picture:
#      tools/demo.sh BINARY --docs copies it there).
set -euo pipefail
dffd=$1
docs=0
[ "${2:-}" = --docs ] && docs=1
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out="$root/out"
mkdir -p "$out"
model="$root/data/head_cgal.obj"

echo "== 1. A synthetic scan of the head with a known truth"
"$dffd" synth "$model" -o "$out/scan.xyz" --truth "$out/truth.obj" 2>&1 | sed 's/^/   /'
echo "   wrote out/scan.xyz (the data) and out/truth.obj (the head in its true shape and place)"

echo "== 2. Align the generic head to the scan (robust ICP, rigid + scale)"
"$dffd" align "$model" --points "$out/scan.xyz" -o "$out/head_aligned.obj" --matrix "$out/align_matrix.txt" \
    --stats 2>&1 | sed 's/^/   /'
echo "   wrote out/head_aligned.obj and out/align_matrix.txt"

echo "== 3. An automatic control mesh of 60 vertices (quadric edge collapse of the aligned head)"
"$dffd" controls "$out/head_aligned.obj" -n 60 -o "$out/control60.obj" --stats 2>&1 | sed 's/^/   /'

echo "== 4. Fit with the defaults: coarse to fine (60 controls, 3 iterations; subdivided, 1), robust weights, lambda auto"
"$dffd" fit "$out/head_aligned.obj" "$out/control60.obj" "$out/scan.xyz" -o "$out/head_fitted.obj" \
    --report "$out/report.json" --stats 2>&1 | sed 's/^/   /'
echo "   wrote out/head_fitted.obj and out/report.json"

echo "== 5. The paper's method on the same inputs: one level, exp weights, lambda 1, 3 iterations"
"$dffd" fit "$out/head_aligned.obj" "$out/control60.obj" "$out/scan.xyz" -o "$out/head_fitted_paper.obj" \
    --levels 1 --weights exp --lambda 1 --iterations 3 --folds allow --isolated 0 --report "$out/report_paper.json" --stats 2>&1 |
    sed 's/^/   /'
echo "   wrote out/head_fitted_paper.obj and out/report_paper.json"

echo "== 6. Error to the truth over the 1487 vertices (the back of the head had no data)"
echo "   vertex: RMS distance to the same vertex of the truth; surface: RMS distance to the truth's surface"
row() {  # label mesh
    local line
    line=$("$dffd" compare "$2" "$out/truth.obj")
    printf '   %-32s vertex %-9s surface %s\n' "$1" "$(sed -n 's/.* rms=\([^ ]*\).*/\1/p' <<< "$line")" \
        "$(sed -n 's/.* surface_rms=\([^ ]*\).*/\1/p' <<< "$line")"
}
row "generic head as given" "$model"
row "after align" "$out/head_aligned.obj"
row "after fit (the defaults)" "$out/head_fitted.obj"
row "after fit (the paper's method)" "$out/head_fitted_paper.obj"

echo "== 7. Pictures: the aligned head with the scan's points (red; hidden where behind the surface), and the fit"
"$dffd" render "$out/head_aligned.obj" --points "$out/scan.xyz" --point-radius 0.8 -o "$out/render_before.png"
"$dffd" render "$out/head_fitted.obj" -o "$out/render_after.png"
echo "   wrote $out/render_before.png and $out/render_after.png (800x600, front view)"

echo "== 8. The fit's error heatmap: each vertex's distance to the truth's surface (scale: 0 .. 1% of its size)"
"$dffd" compare "$out/head_fitted.obj" "$out/truth.obj" --colors "$out/heatmap.ply" | sed 's/^/   /'
"$dffd" render "$out/head_fitted.obj" --error-to "$out/truth.obj" -o "$out/render_heatmap.png"
echo "   wrote out/heatmap.ply (per-vertex colours) and out/render_heatmap.png (with its colour bar)"
if [ "$docs" = 1 ]; then
    cp "$out/render_before.png" "$root/docs/demo_before.png"
    cp "$out/render_after.png" "$root/docs/demo_after.png"
    cp "$out/render_heatmap.png" "$root/docs/demo_heatmap.png"
    echo "   copied the pictures to docs/"
fi
