#!/usr/bin/env bash
# The README's figures that are not benchmarks: each printed by the command that makes it, so that
# the README can cite one committed output (bench/results/readme_figures.txt, written by
# `tools/run.sh figures`) made at a clean commit.
#
#   tools/readme_figures.sh BUILD_DIR
#
# Sections: the demo's error table; the patches example (a raw synthetic cloud to attractors and
# the fits to both); the deform round trip of a fit's binding and displacements; the alignment on
# the demo's scan; the problem's arena bytes (test_fit); the core's deepest stack chain
# (tools/stack_report.sh); the static CLI's size.
set -euo pipefail
build=${1:?usage: readme_figures.sh BUILD_DIR}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$(cd "$build" && pwd)
dffd="$build/dffd"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dffd_figures_XXXXXX")
trap 'rm -rf "$tmp"' EXIT
commit=$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)
[ -z "$(git -C "$root" status --porcelain --untracked-files=no -- . ':!bench/results' 2>/dev/null)" ] ||
    commit="$commit+changes"
echo "# readme figures: commit=$commit date=$(date -u +%Y-%m-%dT%H:%M:%SZ) machine=$(uname -m)" \
    "cpus=$(nproc 2>/dev/null || echo ?)"

echo "== demo (tools/demo.sh): the error table"
bash "$root/tools/demo.sh" "$dffd" | sed -n '/== 6\./,/== 7\./p' | sed '$d'

echo "== patches: synth --points 300000 --noise 0.002 --outliers 0.3 --no-misalign, then patches and fits"
model="$root/data/head_cgal.obj"
"$dffd" synth "$model" -o "$tmp/raw.xyz" --truth "$tmp/truth.obj" --points 300000 --noise 0.002 --outliers 0.3 \
    --no-misalign 2>&1
"$dffd" controls "$model" -n 60 -o "$tmp/c60.obj"
TIMEFORMAT='patches_wall_s=%R'
{ time "$dffd" patches "$tmp/raw.xyz" -o "$tmp/att.xyz" --normals 2>&1; } 2>&1
echo "raw points: $(grep -vc '^#' "$tmp/raw.xyz")"
for input in att raw; do
    cols=()
    if [ "$input" = att ]; then
        echo "-- fit to the attractors (the defaults, with the attractors' normals: --columns nx,ny,nz)"
        cols=(--columns nx,ny,nz)
    else
        echo "-- fit to the raw cloud (the defaults)"
    fi
    "$dffd" fit "$model" "$tmp/c60.obj" "$tmp/$input.xyz" -o "$tmp/fit_$input.obj" "${cols[@]}" \
        --truth "$tmp/truth.obj" --stats --threads 1 2>&1 | tr ' ' '\n' |
        grep -E "^(observations|isolated|fit_s|truth_rms_after)=" | tr '\n' ' '
    echo
    "$dffd" compare "$tmp/fit_$input.obj" "$tmp/truth.obj"
done

echo "== deform round trip: dffd fit --save-binding B --displacements D, then dffd deform B --displacements D"
out="$root/out"
"$dffd" fit "$out/head_aligned.obj" "$out/control60.obj" "$out/scan.xyz" -o "$tmp/fit.obj" \
    --save-binding "$tmp/fit.bind" --displacements "$tmp/fit_disp.txt"
"$dffd" deform "$tmp/fit.bind" --displacements "$tmp/fit_disp.txt" -o "$tmp/deformed.obj"
"$dffd" compare "$tmp/deformed.obj" "$tmp/fit.obj"

echo "== align on the demo's scan (--threads 2)"
"$dffd" align "$model" --points "$out/scan.xyz" -o "$tmp/al.obj" --threads 2 --stats 2>&1

echo "== fit your own scan (README): data/head_man.obj and its picks, steps 1, 2 and 4"
scan="$root/data/head_man.obj"
"$dffd" align "$model" --pp-model "$root/data/landmarks/head_cgal.pp" --pp-target "$root/data/landmarks/head_man.pp" \
    -o "$tmp/own_start.obj" --stats 2>&1
"$dffd" align "$tmp/own_start.obj" --points "$scan" -o "$tmp/own_aligned.obj" --stats 2>&1
"$dffd" controls "$tmp/own_aligned.obj" -n 60 -o "$tmp/own_control.obj"
"$dffd" fit "$tmp/own_aligned.obj" "$tmp/own_control.obj" "$scan" -o "$tmp/own_fitted.obj" --threads 1 --stats 2>&1 |
    tr ' ' '\n' | grep -E '^(observations|isolated|fit_s|freeze_s|median_initial|median_final)=' | tr '\n' ' '
echo
"$dffd" compare "$tmp/own_fitted.obj" "$scan" --colors "$tmp/own_heatmap.ply"

echo "== the problem's arena bytes (test_fit -tc='problem: the head*')"
"$build/tests/test_fit" -tc="problem: the head*" -s 2>&1 | sed -n 's/.*MESSAGE: //p' | sort -u

echo "== the core's deepest stack chain (tools/stack_report.sh)"
bash "$root/tools/stack_report.sh" "$build-stack" 2>&1 | grep -E '^(deepest|recursion|unbounded)' 

echo "== the static CLI"
file -b "$dffd" | tr ',' '\n' | grep -E 'ELF|statically' | paste -sd, -
echo "bytes: $(stat -c %s "$dffd")"
size "$dffd" | tail -1 | awk '{ print "text: " $1 ", data: " $2 ", bss: " $3 }'
