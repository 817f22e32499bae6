#!/usr/bin/env bash
# Byte-identical outputs: runs a committed list of CLI commands on the bundled head and compares
# the SHA-256 of every output with tests/golden/hashes.txt. A restructuring that must not change
# a bit (a file moved, a phase split out) is checked by this test; a change that is meant to move
# the outputs updates the list in the same commit (--update), and says why.
#
#   tests/golden_test.sh DFFD [--update] [--keep DIR]
#
# Every command pins the options it depends on (lambda, weights, iterations, threads), so that a
# new default elsewhere does not move these hashes: they guard the code paths, not the defaults.
# The list: synth; controls at 60, 240 and 960 vertices; sibson of the head and of the scan;
# delaunay; freeze and deform; align by ICP and by 3D landmarks; fits at 60, 240 and 960
# controls; a fit with 2D observations; a fit without robust weights; fits on 1 and 2 workers;
# patches; compare; render. Fit reports are hashed without their timings (tools/canonical.sh).
set -uo pipefail
if [ $# -lt 1 ]; then
    echo "usage: tests/golden_test.sh DFFD [--update] [--keep DIR]" >&2
    exit 2
fi
dffd=$(realpath "$1")
shift
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
expected="$root/tests/golden/hashes.txt"
update=0
work=""
while [ $# -gt 0 ]; do
    case $1 in
        --update) update=1 ;;
        --keep) work=${2:?--keep needs a directory}; shift ;;
        *) echo "golden_test: unknown option $1" >&2; exit 2 ;;
    esac
    shift
done
if [ -n "$work" ]; then
    rm -rf "$work" && mkdir -p "$work"
else
    work=$(mktemp -d)
    trap 'rm -rf "$work"' EXIT
fi
# shellcheck source=tools/canonical.sh
source "$root/tools/canonical.sh"
cd "$work" || exit 1
cp "$root/data/head_cgal.obj" head.obj

failures=0
run() {  # NAME STDOUT|- -- ARGS...
    local name=$1 stdout=$2
    shift 3
    if [ "$stdout" = - ]; then
        "$dffd" "$@" >"$name.stdout" 2>"$name.stderr"
    else
        "$dffd" "$@" >"$stdout" 2>"$name.stderr"
    fi
    if [ $? != 0 ]; then
        echo "golden_test: $name FAILED: dffd $*: $(head -c 400 "$name.stderr")"
        failures=$((failures + 1))
    fi
}

# Inputs made by the tool itself (synth is deterministic on every machine).
run synth - -- synth head.obj -o scan.xyz --truth truth.obj --points 12000 --seed 7
run synth_small - -- synth head.obj -o small.xyz --truth small_truth.obj --points 2000 --no-misalign --seed 3
for n in 60 240 960; do
    run "controls$n" - -- controls head.obj -n "$n" -o "c$n.obj"
done
run sibson_head sibson_head.txt -- sibson c60.obj head.obj
run sibson_scan sibson_scan.txt -- sibson c60.obj small.xyz
run delaunay - -- delaunay small.xyz -o tets.txt
printf '# i dx dy dz\n0 0.5 -0.25 1\n7 -1 0.75 0.125\n33 0.3 0.3 -0.6\n61 2 0 0\n' >disp.txt
run freeze - -- freeze head.obj c60.obj -o head.bind
run deform - -- deform head.bind --displacements disp.txt -o deformed.obj
run align_icp - -- align head.obj --points scan.xyz -o aligned.obj --matrix align.txt --threads 1
# 3D landmarks: six head vertices moved by a known similarity, with a little noise.
awk '/^v / { k++; if (k % 240 == 1) { n++; printf "%d %.9f %.9f %.9f\n", k - 1,
        1.05 * (0.98 * $2 - 0.2 * $4) + 0.3 + 0.001 * n, 1.05 * $3 - 0.7, 1.05 * (0.2 * $2 + 0.98 * $4) + 1.1 } }' \
    head.obj >landmarks.txt
run align_landmarks - -- align head.obj --landmarks3d landmarks.txt -o aligned_lm.obj --matrix align_lm.txt
fit_opts=(--levels 1 --lambda 1 --weights exp --iterations 3)
run controls_aligned - -- controls aligned.obj -n 60 -o ca60.obj
run fit60 - -- fit aligned.obj ca60.obj scan.xyz -o fit60.obj "${fit_opts[@]}" --threads 1 --report fit60.json \
    --displacements fit60_disp.txt --save-binding fit60.bind
run fit60_t2 - -- fit aligned.obj ca60.obj scan.xyz -o fit60_t2.obj "${fit_opts[@]}" --threads 2 --report fit60_t2.json
run fit240 - -- fit head.obj c240.obj small.xyz -o fit240.obj "${fit_opts[@]}" --threads 2 --report fit240.json
run fit960 - -- fit head.obj c960.obj small.xyz -o fit960.obj "${fit_opts[@]}" --threads 2 --report fit960.json
# 2D observations: a camera looking along +x at the face, and three vertices seen in it.
printf '0 -800 0 9600  0 0 -800 9600  -1 0 0 40\n' >cam.txt
awk '/^v / { k++; if (k == 8 || k == 308 || k == 608) {
        w = -$2 + 40; printf "%d 0 %.6f %.6f\n", k - 1, (-800 * $3 + 9600) / w + 3, (-800 * $4 + 9600) / w - 2 } }' \
    head.obj >obs2d.txt
run fit2d - -- fit head.obj c60.obj small.xyz -o fit2d.obj "${fit_opts[@]}" --threads 1 --observations2d obs2d.txt \
    --cameras cam.txt --weight2d 0.5 --report fit2d.json
run fit_none - -- fit head.obj c60.obj small.xyz -o fit_none.obj --levels 1 --lambda 0.1 --weights none --iterations 5 --threads 1
run synth_dense - -- synth head.obj -o dense.xyz --truth dense_truth.obj --points 80000 --noise 0.002 --outliers 0.3 --seed 5
run patches patches.txt -- patches dense.xyz -o attractors.xyz --normals
run compare compare.txt -- compare fit60.obj truth.obj
run render - -- render fit60.obj --size 160x120 -o fit60.png

outputs=(scan.xyz truth.obj small.xyz small_truth.obj c60.obj c240.obj c960.obj sibson_head.txt sibson_scan.txt
    tets.txt head.bind deformed.obj aligned.obj align.txt aligned_lm.obj align_lm.txt ca60.obj fit60.obj fit60.json
    fit60_disp.txt fit60.bind fit60_t2.obj fit240.obj fit240.json fit960.obj fit960.json fit2d.obj fit2d.json
    fit_none.obj dense.xyz attractors.xyz patches.txt compare.txt fit60.png)
: >hashes.txt
for o in "${outputs[@]}"; do
    if [ -f "$o" ]; then
        printf '%s %s\n' "$o" "$(digest "$o")" >>hashes.txt
    else
        printf '%s missing\n' "$o" >>hashes.txt
    fi
done
# The same bits on 1 and 2 workers.
cmp -s fit60.obj fit60_t2.obj || { echo "golden_test: fit60 differs between 1 and 2 threads"; failures=$((failures + 1)); }

if [ "$update" = 1 ]; then
    [ "$failures" = 0 ] || { echo "golden_test: not updating: $failures commands failed"; exit 1; }
    {
        echo "# SHA-256 of the outputs of tests/golden_test.sh (written by its --update)."
        cat hashes.txt
    } >"$expected"
    echo "golden_test: wrote $(wc -l <hashes.txt) hashes to tests/golden/hashes.txt"
    exit 0
fi
[ -f "$expected" ] || { echo "golden_test: $expected is missing"; exit 1; }
differences=0
while read -r name hash; do
    want=$(awk -v n="$name" '$1 == n { print $2 }' "$expected")
    if [ -z "$want" ]; then
        echo "golden_test: $name has no expected hash"
        differences=$((differences + 1))
    elif [ "$want" != "$hash" ]; then
        echo "golden_test: $name DIFFERENT: $hash, expected $want"
        differences=$((differences + 1))
    fi
done <hashes.txt
n=$(wc -l <hashes.txt)
if [ "$differences" != 0 ] || [ "$failures" != 0 ]; then
    echo "golden_test: $differences of $n outputs differ, $failures commands failed"
    exit 1
fi
echo "golden_test: all $n outputs identical to tests/golden/hashes.txt"
