#!/usr/bin/env bash
# examples/fit_simple.cpp against the command-line tool: on a synthetic scan of the head (no
# misalignment, 5000 points) and a 60-vertex control mesh, the example's one-call fit must write
# the same bytes as `dffd fit` with its defaults (both run the host layer's dffd_simple_run), and
# the fit must bring the head closer to the scan's truth than it was.
# The README's copy of the example must be the example's lines (each README line, in order).
#   tests/example_test.sh DFFD FIT_SIMPLE DATA_DIR SOURCE_DIR
set -euo pipefail
dffd=$1
example=$2
data=$3
src=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
awk '/^```cpp$/ { getline l; if (l == "#include \"dffd/fitter.hpp\"") { on = 1; print l; next } }
     on && /^```$/ { exit } on { print }' "$src/README.md" >"$tmp/readme.cpp"
[ "$(wc -l <"$tmp/readme.cpp")" -ge 15 ] || { echo "example_test: the README has no copy of examples/fit_simple.cpp" >&2; exit 1; }
if ! grep -vxF -f "$src/examples/fit_simple.cpp" "$tmp/readme.cpp" >"$tmp/extra.txt" && [ ! -s "$tmp/extra.txt" ]; then
    :
else
    echo "example_test: README lines not in examples/fit_simple.cpp:" >&2
    cat "$tmp/extra.txt" >&2
    exit 1
fi
"$dffd" synth "$data/head_cgal.obj" -o "$tmp/scan.xyz" --truth "$tmp/truth.obj" --points 5000 --no-misalign --seed 7 2>/dev/null
"$dffd" controls "$data/head_cgal.obj" -n 60 -o "$tmp/c60.obj"
"$example" "$data/head_cgal.obj" "$tmp/c60.obj" "$tmp/scan.xyz" "$tmp/example.obj"
"$dffd" fit "$data/head_cgal.obj" "$tmp/c60.obj" "$tmp/scan.xyz" -o "$tmp/cli.obj"
if ! cmp "$tmp/example.obj" "$tmp/cli.obj"; then
    echo "example_test: the example's fit and dffd fit's differ (seed 7)" >&2
    exit 1
fi
rms() { "$dffd" compare "$1" "$tmp/truth.obj" | sed -n 's/.* rms=\([^ ]*\) .*/\1/p'; }
before=$(rms "$data/head_cgal.obj")
after=$(rms "$tmp/example.obj")
echo "example_test: rms vertex error to the truth: before $before after $after"
awk -v b="$before" -v a="$after" 'BEGIN { exit !(a < 0.7 * b) }' || {
    echo "example_test: the fit did not cut the error to the truth below 0.7 of its start (seed 7)" >&2
    exit 1
}
