#!/usr/bin/env bash
# The command-line tool end to end: outputs, messages, exit codes, no half-written files.
# Argument: the dffd binary. Every check prints what it tested when it fails.
set -uo pipefail
dffd=$1
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }

# expect CODE PATTERN -- command...: exit code and a stderr pattern.
expect() {
    local code=$1 pattern=$2
    shift 3
    "$@" >"$tmp/out" 2>"$tmp/err"
    local got=$?
    [ "$got" = "$code" ] || fail "$* exited $got, expected $code ($(head -c 300 "$tmp/err"))"
    grep -qE "$pattern" "$tmp/err" || fail "$*: stderr lacks /$pattern/: $(head -c 300 "$tmp/err")"
}

# --- delaunay -------------------------------------------------------------------------------
head="$root/data/head_cgal.obj"
"$dffd" delaunay "$head" -o "$tmp/tets.txt" --stats 2>"$tmp/err" || fail "delaunay on the head failed"
grep -qE '^delaunay: points=1487 unique=1487 tets=[0-9]+ build_s=[0-9.]+ ' "$tmp/err" || fail "stats line: $(cat "$tmp/err")"
n=$(wc -l <"$tmp/tets.txt")
tets=$(sed -nE 's/.* tets=([0-9]+) .*/\1/p' "$tmp/err")
[ "$n" = "$tets" ] || fail "wrote $n lines, stats say $tets tets"
awk 'NF != 4 || $1 < 0 || $4 > 1486 { bad = 1 } END { exit bad }' "$tmp/tets.txt" || fail "malformed tet line"
# Standard output and -o agree; two runs give the same bytes.
"$dffd" delaunay "$head" >"$tmp/tets2.txt" 2>/dev/null || fail "delaunay to stdout failed"
cmp -s "$tmp/tets.txt" "$tmp/tets2.txt" || fail "stdout output differs from -o output"

printf '0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n1 0 0\n' >"$tmp/dup.xyz"
expect 0 'point 5 duplicates point 1$' -- "$dffd" delaunay "$tmp/dup.xyz" -o "$tmp/dup.tets"
# Many copies, some before the point they copy would be met in the insertion order: the lowest
# index of each set of equal points is kept, every other one is reported against it, and no
# tetrahedron uses a skipped copy.
# (Over 128 points the insertion order has several rounds, and copies fall into different ones.)
awk 'BEGIN { for (i = 0; i < 300; i++) { x[i] = i; y[i] = (i * i * 13) % 307; z[i] = (i * 7 + i * i) % 311 }
             for (i = 0; i < 300; i++) { print x[i], y[i], z[i]; if (i % 10 == 9) { j = (i * 71) % 300; print x[j], y[j], z[j] } } }' >"$tmp/dups.xyz"
"$dffd" delaunay "$tmp/dups.xyz" -o "$tmp/dups.tets" 2>"$tmp/err" || fail "delaunay with duplicates failed: $(cat "$tmp/err")"
grep -q '^dffd delaunay: 30 duplicate points skipped' "$tmp/err" || fail "duplicate count: $(cat "$tmp/err")"
awk 'NR == FNR { k = $1 " " $2 " " $3; if (!(k in first)) first[k] = FNR - 1; idx[FNR - 1] = k; next }
     /duplicates point/ { n++; j = $4; i = $7; if (i >= j || first[idx[j]] != i) bad = 1; skip[j] = 1 }
     END { exit !(n == 10 && !bad) }' "$tmp/dups.xyz" "$tmp/err" || fail "duplicate report: $(cat "$tmp/err")"
grep 'duplicates point' "$tmp/err" | awk '{ print $4 }' >"$tmp/skipped"
awk 'NR == FNR { s[$1] = 1; next } { for (k = 1; k <= 4; k++) if ($k in s) bad = 1 } END { exit bad }' \
    "$tmp/skipped" "$tmp/dups.tets" || fail "a tetrahedron uses a skipped duplicate"

# Bad input: exit 3 (input), a message naming the file, no output file.
printf '0 0 0\n1 0 0\nnan 1 0\n0 0 1\n' >"$tmp/nan.xyz"
expect 3 'nan.xyz:3' -- "$dffd" delaunay "$tmp/nan.xyz" -o "$tmp/nan.tets"
[ ! -e "$tmp/nan.tets" ] || fail "output written for bad input"
expect 3 'missing.xyz: cannot open' -- "$dffd" delaunay "$tmp/missing.xyz" -o "$tmp/x.tets"
expect 3 'is a directory' -- "$dffd" delaunay "$tmp" -o "$tmp/x.tets"
: >"$tmp/empty.xyz"
expect 3 'empty.xyz' -- "$dffd" delaunay "$tmp/empty.xyz"
# Degenerate geometry: exit 5.
printf '0 0 0\n1 0 0\n0 1 0\n1 1 0\n2 3 0\n' >"$tmp/flat.xyz"
expect 5 'flat.xyz: degenerate input' -- "$dffd" delaunay "$tmp/flat.xyz" -o "$tmp/flat.tets"
[ ! -e "$tmp/flat.tets" ] || fail "output written for degenerate input"
# Output into a missing directory: exit 7, nothing left behind.
expect 7 'cannot' -- "$dffd" delaunay "$head" -o "$tmp/no/such/dir/t.txt"
# Usage errors: exit 2.
expect 2 'usage' -- "$dffd"
expect 2 'unknown command' -- "$dffd" frobnicate
expect 2 'unknown option' -- "$dffd" delaunay "$head" --bogus
expect 2 'needs a value' -- "$dffd" delaunay "$head" -o
grep -q 'usage: dffd delaunay' <<< "$("$dffd" delaunay --help)" || fail "delaunay --help"
# The version, from project(dffd VERSION ...) in CMakeLists.txt (generated dffd/version.h).
want_version=$(sed -n 's/^project(dffd VERSION \([0-9.]*\) .*/\1/p' "$root/CMakeLists.txt")
[ "$("$dffd" --version)" = "dffd $want_version" ] || fail "dffd --version: '$("$dffd" --version)', not 'dffd $want_version'"
ls "$tmp" | grep -q '\.tmp' && fail "temporary files left behind: $(ls "$tmp")"

# --- controls -------------------------------------------------------------------------------
"$dffd" controls "$head" -n 60 -o "$tmp/ctl.obj" --stats 2>"$tmp/err" || fail "controls on the head failed: $(cat "$tmp/err")"
grep -qE '^controls: vertices_in=1487 faces_in=2918 vertices_out=60 faces_out=[0-9]+ time_s=[0-9.]+ min_angle_deg=[0-9.]+ max_error=' "$tmp/err" || fail "controls stats line: $(cat "$tmp/err")"
[ "$(grep -c '^v ' "$tmp/ctl.obj")" = 60 ] || fail "control mesh does not have 60 vertices"
faces=$(sed -nE 's/.* faces_out=([0-9]+) .*/\1/p' "$tmp/err")
[ "$(grep -c '^f ' "$tmp/ctl.obj")" = "$faces" ] || fail "control mesh face count differs from the stats"
"$dffd" controls "$head" -n 60 -o "$tmp/ctl2.obj" 2>/dev/null || fail "controls rerun failed"
cmp -s "$tmp/ctl.obj" "$tmp/ctl2.obj" || fail "controls: two runs differ"
"$dffd" controls "$head" -n 30 -o "$tmp/ctl.ply" 2>/dev/null || fail "controls to PLY failed"
head -c 3 "$tmp/ctl.ply" | grep -q ply || fail "controls: PLY output is not PLY"
# The control mesh reads back as a model (and can be simplified again).
"$dffd" controls "$tmp/ctl.obj" -n 20 -o "$tmp/ctl3.obj" 2>/dev/null || fail "controls on a control mesh failed"
# Bad input: messages, exit codes, no output.
expect 3 'missing.obj: cannot open' -- "$dffd" controls "$tmp/missing.obj" -n 30 -o "$tmp/c.obj"
expect 2 "'abc' is not a vertex count" -- "$dffd" controls "$head" -n abc -o "$tmp/c.obj"
expect 2 'below 4' -- "$dffd" controls "$head" -n 3 -o "$tmp/c.obj"
expect 2 'has 1487 vertices, so N must be in 4..1486' -- "$dffd" controls "$head" -n 1487 -o "$tmp/c.obj"
expect 2 'missing -n' -- "$dffd" controls "$head" -o "$tmp/c.obj"
expect 2 'missing -o' -- "$dffd" controls "$head" -n 30
expect 2 'must end in .obj or .ply' -- "$dffd" controls "$head" -n 30 -o "$tmp/c.txt"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 2 4\nf 1 2 5\nf 4 5 6\n' >"$tmp/fin.obj"
expect 5 'fin.obj: degenerate input: non-manifold edge \(edge 0-1' -- "$dffd" controls "$tmp/fin.obj" -n 4 -o "$tmp/c.obj"
[ ! -e "$tmp/c.obj" ] || fail "controls wrote output for bad input"
expect 7 'cannot' -- "$dffd" controls "$head" -n 30 -o "$tmp/no/such/dir/c.obj"
grep -q 'usage: dffd controls' <<< "$("$dffd" controls --help)" || fail "controls --help"
ls "$tmp" | grep -q '\.tmp' && fail "temporary files left behind: $(ls "$tmp")"

# --- sibson ---------------------------------------------------------------------------------
ref="$root/tests/data/sibson_ref"
"$dffd" sibson "$ref/cube8_ctrl.txt" "$ref/cube8_query.txt" --stats >"$tmp/cube8.txt" 2>"$tmp/err" || fail "sibson on cube8 failed"
grep -qE '^sibson: controls=8 queries=5 build_s=[0-9.]+ query_s=[0-9.]+ ' "$tmp/err" || fail "sibson stats line: $(cat "$tmp/err")"
# The format of CGAL's file: same query numbers, statuses and neighbour counts, line by line.
grep -v '^#' "$ref/cube8_cgal.txt" | awk '{print $1, $2, $3}' >"$tmp/want"
awk '{print $1, $2, $3}' "$tmp/cube8.txt" >"$tmp/got"
cmp -s "$tmp/want" "$tmp/got" || fail "sibson: q/status/n differ from CGAL's cube8 file"
# The centre of the cube: exactly 1/8 each, printed as in the reference.
head -n 1 "$tmp/cube8.txt" | grep -qx '0 1 8 4.5 0 0.125 1 0.125 2 0.125 3 0.125 4 0.125 5 0.125 6 0.125 7 0.125' ||
    fail "sibson: cube centre line: $(head -n 1 "$tmp/cube8.txt")"
printf '5 5 5
0 0 0
1 1 1
' >"$tmp/q.xyz"
"$dffd" sibson "$ref/cube8_ctrl.txt" "$tmp/q.xyz" >"$tmp/q.txt" 2>/dev/null || fail "sibson with an outside query failed"
sed -n 1p "$tmp/q.txt" | grep -qx '0 0 0 0' || fail "sibson: outside query not '0 0 0 0': $(sed -n 1p "$tmp/q.txt")"
sed -n 3p "$tmp/q.txt" | grep -qx '2 1 1 1 7 1' || fail "sibson: query on a site not '2 1 1 1 7 1': $(sed -n 3p "$tmp/q.txt")"
printf '0 0 0
1 0 0
0 1 0
' >"$tmp/three.xyz"
expect 5 'three.xyz: degenerate input' -- "$dffd" sibson "$tmp/three.xyz" "$tmp/q.xyz"
printf '0 0 0
1 x 0
' >"$tmp/badq.xyz"
expect 3 'badq.xyz:2' -- "$dffd" sibson "$ref/cube8_ctrl.txt" "$tmp/badq.xyz"

# --- freeze and deform -----------------------------------------------------------------------
"$dffd" freeze "$head" "$tmp/ctl.obj" -o "$tmp/head.bind" --stats 2>"$tmp/err" || fail "freeze failed: $(cat "$tmp/err")"
grep -qE '^freeze: vertices=1487 controls=68 entries=[0-9]+ freeze_s=[0-9.]+ ' "$tmp/err" || fail "freeze stats line: $(cat "$tmp/err")"
"$dffd" freeze "$head" "$tmp/ctl.obj" -o "$tmp/head2.bind" 2>/dev/null || fail "freeze rerun failed"
cmp -s "$tmp/head.bind" "$tmp/head2.bind" || fail "freeze: two runs differ"
expect 5 'vertex [0-9]+ is outside the control points. convex hull' -- "$dffd" freeze "$head" "$tmp/ctl.obj" --no-corners -o "$tmp/nc.bind"
[ ! -e "$tmp/nc.bind" ] || fail "freeze wrote a binding for a failed freeze"
expect 2 'box-scale must be a number > 1' -- "$dffd" freeze "$head" "$tmp/ctl.obj" --box-scale 0.5 -o "$tmp/x.bind"
expect 2 'expected MODEL CONTROL -o BINDING' -- "$dffd" freeze "$head" "$tmp/ctl.obj"
# Deform: no displacement gives the rest positions bit for bit; one moved control point.
: >"$tmp/none.txt"
"$dffd" deform "$tmp/head.bind" --displacements "$tmp/none.txt" -o "$tmp/rest.obj" 2>/dev/null || fail "deform (none) failed"
[ "$(grep -c '^v ' "$tmp/rest.obj")" = 1487 ] && [ "$(grep -c '^f ' "$tmp/rest.obj")" = 2918 ] || fail "deform: wrong vertex or face count"
grep '^v ' "$head" | awk '{printf "%.17g %.17g %.17g\n", $2, $3, $4}' >"$tmp/a"
grep '^v ' "$tmp/rest.obj" | awk '{printf "%.17g %.17g %.17g\n", $2, $3, $4}' >"$tmp/b"
cmp -s "$tmp/a" "$tmp/b" || fail "deform with no displacement changed the model"
printf '# move one\n3 0.5 -0.25 1\n' >"$tmp/one.txt"
"$dffd" deform "$tmp/head.bind" --displacements "$tmp/one.txt" -o "$tmp/one.ply" 2>/dev/null || fail "deform (one) failed"
head -c 3 "$tmp/one.ply" | grep -q ply || fail "deform: PLY output is not PLY"
printf '3 0.5 0 0\n68 1 1 1\n' >"$tmp/range.txt"
expect 3 'range.txt:2: control index 68 out of range \(0..67\)' -- "$dffd" deform "$tmp/head.bind" --displacements "$tmp/range.txt" -o "$tmp/d.obj"
printf '3 0.5 0 0\n3 1 1 1\n' >"$tmp/twice.txt"
expect 3 'twice.txt:2: control 3 given twice' -- "$dffd" deform "$tmp/head.bind" --displacements "$tmp/twice.txt" -o "$tmp/d.obj"
printf '3 0.5 nan 0\n' >"$tmp/nan.txt"
expect 3 'nan.txt:1: expected' -- "$dffd" deform "$tmp/head.bind" --displacements "$tmp/nan.txt" -o "$tmp/d.obj"
head -c 1000 "$tmp/head.bind" >"$tmp/trunc.bind"
expect 3 'trunc.bind: corrupt binding: truncated' -- "$dffd" deform "$tmp/trunc.bind" --displacements "$tmp/one.txt" -o "$tmp/d.obj"
cp "$tmp/head.bind" "$tmp/flip.bind"
printf '\x55' | dd of="$tmp/flip.bind" bs=1 seek=5000 conv=notrunc 2>/dev/null
expect 3 'flip.bind: corrupt binding: checksum' -- "$dffd" deform "$tmp/flip.bind" --displacements "$tmp/one.txt" -o "$tmp/d.obj"
expect 3 'corrupt binding: not a dffd binding' -- "$dffd" deform "$head" --displacements "$tmp/one.txt" -o "$tmp/d.obj"
[ ! -e "$tmp/d.obj" ] || fail "deform wrote output for bad input"
grep -q 'usage: dffd freeze' <<< "$("$dffd" freeze --help)" || fail "freeze --help"
grep -q 'usage: dffd deform' <<< "$("$dffd" deform --help)" || fail "deform --help"
ls "$tmp" | grep -q '\.tmp' && fail "temporary files left behind: $(ls "$tmp")"

# --- align ----------------------------------------------------------------------------------
# A known similarity applied with awk: 30 degrees about y, scale S, shift (1, -2, 3).
similar() {  # similar S < OBJ > OBJ: moves the v lines, keeps the f lines
    awk -v S="$1" 'BEGIN { a = 0.5235987755982988; c = cos(a); s = sin(a) }
        /^v / { printf "v %.17g %.17g %.17g\n", S * (c * $2 + s * $4) + 1, S * $3 - 2, S * (-s * $2 + c * $4) + 3; next }
        /^f / { print }'
}
similar 1.2 <"$head" >"$tmp/want12.obj"
similar 1 <"$head" >"$tmp/want1.obj"
max_of() { sed -nE 's/.* max=([0-9.e+-]+) .*/\1/p' "$tmp/cmp"; }
# 3D landmarks: 5 model vertices and their moved positions.
awk '/^v / { k = n++; if (k % 300 == 7) print k, $2, $3, $4 }' "$tmp/want12.obj" >"$tmp/lm3.txt"
"$dffd" align "$head" --landmarks3d "$tmp/lm3.txt" -o "$tmp/al3.obj" --matrix "$tmp/al3.txt" --stats 2>"$tmp/err" ||
    fail "align --landmarks3d failed: $(cat "$tmp/err")"
grep -qE '^align: mode=landmarks3d pairs=5 scale=1.2 rms_before=[0-9.e+-]+ rms_after=[0-9.e+-]+ iterations=0 time_s=[0-9.]+ ' "$tmp/err" ||
    fail "align stats line: $(cat "$tmp/err")"
"$dffd" compare "$tmp/al3.obj" "$tmp/want12.obj" >"$tmp/cmp" 2>&1 || fail "compare failed: $(cat "$tmp/cmp")"
awk -v m="$(max_of)" 'BEGIN { exit !(m < 1e-9) }' || fail "align --landmarks3d: moved model off by $(max_of)"
[ "$(wc -l <"$tmp/al3.txt")" = 4 ] && tail -1 "$tmp/al3.txt" | grep -qx '0 0 0 1' || fail "matrix file: $(cat "$tmp/al3.txt")"
head -1 "$tmp/al3.txt" | awk '{ exit !($1 > 1.0392304845 && $1 < 1.0392304846 && $4 > 0.999999999 && $4 < 1.000000001) }' ||
    fail "matrix row 1: $(head -1 "$tmp/al3.txt")"
"$dffd" align "$head" --landmarks3d "$tmp/lm3.txt" --no-scale -o "$tmp/al3r.ply" --stats 2>"$tmp/err" || fail "align --no-scale failed"
grep -q 'scale=1 ' "$tmp/err" || fail "--no-scale: $(cat "$tmp/err")"
head -c 3 "$tmp/al3r.ply" | grep -q ply || fail "align: PLY output is not PLY"
# MeshLab picked points, matched by name (model picks snap to the nearest vertex); an inactive
# target point without a partner is ignored.
awk 'BEGIN { print "<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData/>" }
     { printf " <point x=\"%.17g\" y=\"%.17g\" z=\"%.17g\" active=\"1\" name=\"p%d\"/>\n", $2 + 1e-4, $3, $4, $1 }
     END { print "</PickedPoints>" }' <(awk '/^v / { k = n++; if (k % 300 == 7) print k, $2, $3, $4 }' "$head") >"$tmp/model.pp"
awk 'BEGIN { print "<PickedPoints>" }
     { printf " <point name=\"p%d\" x=\"%.17g\" y=\"%.17g\" z=\"%.17g\"/>\n", $1, $2, $3, $4 }
     END { print " <point name=\"extra\" x=\"0\" y=\"0\" z=\"0\" active=\"0\"/>\n</PickedPoints>" }' "$tmp/lm3.txt" >"$tmp/target.pp"
"$dffd" align "$head" --pp-model "$tmp/model.pp" --pp-target "$tmp/target.pp" -o "$tmp/alpp.obj" --stats 2>"$tmp/err" ||
    fail "align --pp-model failed: $(cat "$tmp/err")"
grep -q 'mode=pp pairs=5 ' "$tmp/err" || fail "pp stats: $(cat "$tmp/err")"
"$dffd" compare "$tmp/alpp.obj" "$tmp/want12.obj" >"$tmp/cmp" 2>&1
awk -v m="$(max_of)" 'BEGIN { exit !(m < 1e-9) }' || fail "align --pp-model: moved model off by $(max_of)"
# 2D picks in one camera 40 units in front of the face (f = 800 px): the rigid pose.
cam='320 0 800 12800 240 -800 0 19200 1 0 0 40'
printf '# P = K [R | t]\n%s\n' "$cam" >"$tmp/cams.txt"
awk -v P="$cam" 'BEGIN { split(P, p, " ") }
    /^v / { k = n++; if (k % 300 == 7) { w = p[9] * $2 + p[10] * $3 + p[11] * $4 + p[12];
            printf "%d 0 %.17g %.17g\n", k, (p[1] * $2 + p[2] * $3 + p[3] * $4 + p[4]) / w, (p[5] * $2 + p[6] * $3 + p[7] * $4 + p[8]) / w } }' \
    "$tmp/want1.obj" >"$tmp/picks.txt"
"$dffd" align "$head" --landmarks2d "$tmp/picks.txt" --cameras "$tmp/cams.txt" -o "$tmp/al2.obj" --stats 2>"$tmp/err" ||
    fail "align --landmarks2d failed: $(cat "$tmp/err")"
grep -qE 'mode=landmarks2d pairs=5 scale=1 .* termination=converged' "$tmp/err" || fail "2D stats: $(cat "$tmp/err")"
"$dffd" compare "$tmp/al2.obj" "$tmp/want1.obj" >"$tmp/cmp" 2>&1
awk -v m="$(max_of)" 'BEGIN { exit !(m < 1e-6) }' || fail "align --landmarks2d: moved model off by $(max_of)"
# ICP to a synthetic scan (noise, outliers, the back missing) of the head moved by synth's
# misalignment: the moved model lands within 0.5% of the diagonal of the truth.
"$dffd" synth "$head" -o "$tmp/scan.xyz" --truth "$tmp/truth.obj" --points 4000 --warp 0 2>/dev/null || fail "synth failed"
"$dffd" align "$head" --points "$tmp/scan.xyz" -o "$tmp/alp.obj" --stats 2>"$tmp/err" || fail "align --points failed: $(cat "$tmp/err")"
grep -qE '^align: mode=points pairs=[0-9]+ scale=[0-9.]+ rms_before=[0-9.e+-]+ rms_after=[0-9.e+-]+ iterations=[0-9]+ time_s=[0-9.]+ termination=' "$tmp/err" ||
    fail "points stats: $(cat "$tmp/err")"
"$dffd" compare "$tmp/alp.obj" "$tmp/truth.obj" >"$tmp/cmp" 2>&1
rel=$(sed -nE 's/.* rms_relative=([0-9.e+-]+).*/\1/p' "$tmp/cmp")
awk -v r="$rel" 'BEGIN { exit !(r < 0.005) }' || fail "align --points: rms_relative $rel"
"$dffd" align "$head" --points "$tmp/scan.xyz" -o "$tmp/alp1.obj" --threads 1 2>/dev/null || fail "align --threads 1"
"$dffd" align "$head" --points "$tmp/scan.xyz" -o "$tmp/alp3.obj" --threads 3 2>/dev/null || fail "align --threads 3"
cmp -s "$tmp/alp.obj" "$tmp/alp1.obj" && cmp -s "$tmp/alp.obj" "$tmp/alp3.obj" || fail "align --points differs with --threads"
# Bad input: messages naming file and line, exit codes, no output files.
printf '7 0 0 0\n5000 1 1 1\n' >"$tmp/lmrange.txt"
expect 3 'lmrange.txt:2: vertex 5000 out of range \(0..1486\)' -- "$dffd" align "$head" --landmarks3d "$tmp/lmrange.txt" -o "$tmp/bad.obj" --matrix "$tmp/bad.txt"
head -2 "$tmp/lm3.txt" >"$tmp/lm2.txt"
expect 3 'lm2.txt: 2 landmark pairs, need at least 3' -- "$dffd" align "$head" --landmarks3d "$tmp/lm2.txt" -o "$tmp/bad.obj"
printf '7 1 1 1\n307 1 1 1\n607 1 1 1\n' >"$tmp/lmsame.txt"
expect 5 'degenerate landmarks' -- "$dffd" align "$head" --landmarks3d "$tmp/lmsame.txt" -o "$tmp/bad.obj" --matrix "$tmp/bad.txt"
printf '7 1 nan 1\n' >"$tmp/lmnan.txt"
expect 3 'lmnan.txt:1: .nan. is not a finite number' -- "$dffd" align "$head" --landmarks3d "$tmp/lmnan.txt" -o "$tmp/bad.obj"
printf '320 0 800 12800 240 -800 0 19200 1 0 0\n' >"$tmp/cams11.txt"
expect 3 'cams11.txt:1: a camera is 12 numbers' -- "$dffd" align "$head" --landmarks2d "$tmp/picks.txt" --cameras "$tmp/cams11.txt" -o "$tmp/bad.obj"
sed '3s/^\([0-9]*\) 0 /\1 1 /' "$tmp/picks.txt" >"$tmp/picks_cam.txt"
expect 3 'picks_cam.txt:3: camera 1 out of range \(1 camera\)' -- "$dffd" align "$head" --landmarks2d "$tmp/picks_cam.txt" --cameras "$tmp/cams.txt" -o "$tmp/bad.obj"
sed 's/<\/PickedPoints>//' "$tmp/target.pp" >"$tmp/open.pp"
expect 3 'open.pp:[0-9]+: file ends inside <PickedPoints>' -- "$dffd" align "$head" --pp-model "$tmp/model.pp" --pp-target "$tmp/open.pp" -o "$tmp/bad.obj"
sed 's/name="p307"/name="q307"/' "$tmp/target.pp" >"$tmp/renamed.pp"
expect 3 "model.pp:[0-9]+: picked point 'p307' has no active point of that name in" -- "$dffd" align "$head" --pp-model "$tmp/model.pp" --pp-target "$tmp/renamed.pp" -o "$tmp/bad.obj"
expect 2 'give exactly one of' -- "$dffd" align "$head" --points "$tmp/scan.xyz" --landmarks3d "$tmp/lm3.txt" -o "$tmp/bad.obj"
expect 2 'go together' -- "$dffd" align "$head" --landmarks2d "$tmp/picks.txt" -o "$tmp/bad.obj"
expect 2 'go together' -- "$dffd" align "$head" --pp-target "$tmp/target.pp" -o "$tmp/bad.obj"
expect 2 'must end in .obj or .ply' -- "$dffd" align "$head" --landmarks3d "$tmp/lm3.txt" -o "$tmp/bad.xyz"
expect 7 'cannot' -- "$dffd" align "$head" --landmarks3d "$tmp/lm3.txt" -o "$tmp/no/such/dir/m.obj" --matrix "$tmp/bad.txt"
[ ! -e "$tmp/bad.obj" ] && [ ! -e "$tmp/bad.txt" ] || fail "align wrote output for bad input"
grep -q 'usage: dffd align' <<< "$("$dffd" align --help)" || fail "align --help"
ls "$tmp" | grep -q '\.tmp' && fail "temporary files left behind: $(ls "$tmp")"

# --- synth, fit, compare ----------------------------------------------------------------------
"$dffd" synth "$head" -o "$tmp/fs.xyz" --truth "$tmp/ft.obj" --points 6000 --no-misalign 2>"$tmp/err" || fail "synth failed: $(cat "$tmp/err")"
grep -qE '^synth: points=[0-9]+ surface=[0-9]+ outliers=[0-9]+ ' "$tmp/err" || fail "synth stats: $(cat "$tmp/err")"
"$dffd" synth "$head" -o "$tmp/fs2.xyz" --truth "$tmp/ft2.obj" --points 6000 --no-misalign 2>/dev/null
cmp -s "$tmp/fs.xyz" "$tmp/fs2.xyz" && cmp -s "$tmp/ft.obj" "$tmp/ft2.obj" || fail "synth is not deterministic"
[ "$(grep -c '^v ' "$tmp/ft.obj")" = 1487 ] || fail "synth truth vertex count"
"$dffd" controls "$head" -n 30 -o "$tmp/fc.obj" 2>/dev/null || fail "controls -n 30"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fit.obj" --report "$tmp/fit.json" --truth "$tmp/ft.obj" \
    --stats 2>"$tmp/err" || fail "fit failed: $(cat "$tmp/err")"
grep -qE '^fit: vertices=1487 controls=[0-9]+ observations=[0-9]+ iterations=4 freeze_s=[0-9.]+ fit_s=[0-9.]+ median_initial=[0-9.e+-]+ median_final=[0-9.e+-]+ ' "$tmp/err" ||
    fail "fit stats line: $(cat "$tmp/err")"
# The defaults: two levels (the control mesh, then its subdivision), the robust kernel.
grep -qE ' levels=30,[0-9]+ weights=robust ' "$tmp/err" || fail "fit default levels and weights: $(cat "$tmp/err")"
mi=$(sed -nE 's/.* median_initial=([0-9.e+-]+) .*/\1/p' "$tmp/err")
mf=$(sed -nE 's/.* median_final=([0-9.e+-]+) .*/\1/p' "$tmp/err")
tb=$(sed -nE 's/.* truth_rms_before=([0-9.e+-]+) .*/\1/p' "$tmp/err")
ta=$(sed -nE 's/.* truth_rms_after=([0-9.e+-]+).*/\1/p' "$tmp/err")
awk -v a="$mi" -v b="$mf" 'BEGIN { exit !(b < 0.5 * a) }' || fail "fit: median distance $mi -> $mf"
# The phase times (from the options' clock) are positive and add up to no more than the fit.
fs=$(sed -nE 's/.* fit_s=([0-9.]+) .*/\1/p' "$tmp/err")
pa=$(sed -nE 's/.* attach_s=([0-9.]+) assemble_s=([0-9.]+) solve_s=([0-9.]+).*/\1 \2 \3/p' "$tmp/err")
[ -n "$pa" ] || fail "fit stats line: no phase times: $(cat "$tmp/err")"
echo "$pa" | awk -v f="$fs" '{ exit !($1 > 0 && $2 > 0 && $3 >= 0 && $1 + $2 + $3 <= f + 1e-6) }' ||
    fail "fit phase times $pa against fit_s=$fs"
grep -q '"attach_s"' "$tmp/fit.json" && grep -q '"solve_s"' "$tmp/fit.json" || fail "fit report: no phase times"
awk -v a="$tb" -v b="$ta" 'BEGIN { exit !(b < 0.6 * a) }' || fail "fit: truth rms $tb -> $ta"
# OUT: the model's vertices in order and its faces (the truth was written from the same faces).
[ "$(grep -c '^v ' "$tmp/fit.obj")" = 1487 ] || fail "fit output vertex count"
cmp -s <(grep '^f ' "$tmp/fit.obj") <(grep '^f ' "$tmp/ft.obj") || fail "fit output faces differ from the model's"
# The report: three iterations with their figures, then the final ones.
[ "$(grep -c '"iteration": ' "$tmp/fit.json")" = 4 ] || fail "report iterations"
for key in median_distance rms_distance cost_before cost_after lm_steps termination seconds; do
    [ "$(grep -o "\"$key\": " "$tmp/fit.json" | wc -l)" -ge 3 ] || fail "report lacks $key per iteration"
done
grep -q '"final": {"median_distance": ' "$tmp/fit.json" || fail "report final figures"
grep -q '"truth": {"rms_before": ' "$tmp/fit.json" || fail "report truth figures"
# The same bits twice, and from a binding.
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fit2.obj" 2>/dev/null || fail "fit rerun"
cmp -s "$tmp/fit.obj" "$tmp/fit2.obj" || fail "fit is not deterministic"
# Any number of threads: the same bits (the default is one per CPU).
for t in 1 3; do
    "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitt.obj" --threads $t --stats 2>"$tmp/err" ||
        fail "fit --threads $t: $(cat "$tmp/err")"
    grep -q " threads=$t" "$tmp/err" || fail "fit --threads $t stats: $(cat "$tmp/err")"
    # No heap allocation inside the freeze and the fit (dffd/heap_count.h counts them all).
    grep -q " heap_allocs_after_init=0" "$tmp/err" || fail "fit --threads $t allocated after init: $(cat "$tmp/err")"
    cmp -s "$tmp/fit.obj" "$tmp/fitt.obj" || fail "fit --threads $t differs from the default"
done
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitt.obj" --threads 0 2>"$tmp/err" && fail "fit --threads 0 accepted"
grep -q "threads must be" "$tmp/err" || fail "fit --threads 0 message: $(cat "$tmp/err")"
"$dffd" freeze "$head" "$tmp/fc.obj" -o "$tmp/fc.bind" 2>/dev/null || fail "freeze for fit"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fit3.obj" --binding "$tmp/fc.bind" 2>/dev/null || fail "fit --binding"
grep -q 'binding reuses one frozen binding' <("$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fit3.obj" \
    --binding "$tmp/fc.bind" --levels 2 2>&1) || fail "fit --binding --levels 2 accepted"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fit1.obj" --levels 1 --stats 2>"$tmp/err" || fail "fit --levels 1"
grep -qE '^fit: vertices=1487 controls=38 .* levels=30 ' "$tmp/err" || fail "fit --levels 1 stats: $(cat "$tmp/err")"
cmp -s "$tmp/fit1.obj" "$tmp/fit3.obj" || fail "fit --binding differs from the freeze in place"
# The paper's method and the defaults differ; the defaults fit the data closer (the mean distance
# of the attractors to the fitted model; the accuracy suite compares them on the surfaces).
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitp.obj" --levels 1 --weights exp --lambda 1 --iterations 3 \
    --truth "$tmp/ft.obj" --stats 2>"$tmp/errp" || fail "fit, the paper's method: $(cat "$tmp/errp")"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitd.obj" --stats 2>"$tmp/errd" || fail "fit, defaults"
tp=$(sed -nE 's/.* mean_final=([0-9.e+-]+) .*/\1/p' "$tmp/errp")
ta=$(sed -nE 's/.* mean_final=([0-9.e+-]+) .*/\1/p' "$tmp/errd")
awk -v d="$ta" -v p="$tp" 'BEGIN { exit !(d != "" && d < p) }' || fail "fit: the defaults ($ta) no closer than the paper's method ($tp)"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitn.obj" --weights none --lambda 2 --iterations 1 2>/dev/null ||
    fail "fit --weights none"
# 2D observations: a camera looking along +x at the face, observations of 3 vertices.
printf '0 -800 0 9600  0 0 -800 9600  -1 0 0 40\n' >"$tmp/fcam.txt"
awk 'BEGIN { srand(1) } /^v / { k++; if (k == 8 || k == 308 || k == 608) {
        w = -$2 + 40; printf "%d 0 %.6f %.6f\n", k - 1, (-800 * $3 + 9600 * 1) / w, (-800 * $4 + 9600) / w } }' "$head" >"$tmp/fobs.txt"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fit2d.obj" --observations2d "$tmp/fobs.txt" \
    --cameras "$tmp/fcam.txt" --weight2d 0.5 --stats 2>"$tmp/err" || fail "fit with 2D observations: $(cat "$tmp/err")"
grep -q 'observations2d=3' "$tmp/err" || fail "fit 2D stats: $(cat "$tmp/err")"
# A control "mesh" without triangles: no regulariser, said so.
grep '^v ' "$tmp/fc.obj" | cut -d' ' -f2- >"$tmp/fc.xyz"
expect 0 'no triangles: no stiffness regulariser' -- "$dffd" fit "$head" "$tmp/fc.xyz" "$tmp/fs.xyz" -o "$tmp/fitx.obj" --lambda 0
# Bad input.
{ head -5 "$tmp/fs.xyz"; echo '1 nan 2'; } >"$tmp/fnan.xyz"
expect 3 'fnan.xyz:6' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fnan.xyz" -o "$tmp/bad.obj"
expect 3 'missing.xyz: cannot open' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/missing.xyz" -o "$tmp/bad.obj"
expect 2 'lambda must be' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --lambda -1
expect 2 'weights must be' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --weights huber
expect 2 'iterations must be' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --iterations 1000
expect 2 'go together' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --observations2d "$tmp/fobs.txt"
printf '5000 0 1 1\n' >"$tmp/fobsbad.txt"
expect 3 'fobsbad.txt:1: vertex 5000 out of range' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" \
    --observations2d "$tmp/fobsbad.txt" --cameras "$tmp/fcam.txt"
expect 3 'nonexistent.bind: cannot open' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --binding "$tmp/nonexistent.bind"
expect 3 'fc.bind: was frozen for another model' -- "$dffd" fit "$tmp/ft.obj" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --binding "$tmp/fc.bind"
expect 7 'cannot' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/no/such/dir/f.obj"
# Landmarks, picked points, masks, per-point weights and normals, levels (issue: fits better
# than the paper's).
awk '/^v / { k++; if (k % 300 == 1) printf "%d %.9g %.9g %.9g\n", k - 1, $2 + 0.4, $3, $4 }' "$head" >"$tmp/lm.txt"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitl.obj" --landmarks "$tmp/lm.txt" --landmark-weight 50 \
    --stats 2>"$tmp/err" || fail "fit --landmarks: $(cat "$tmp/err")"
lr=$(sed -nE 's/.* landmarks=5 landmark_rms=([0-9.e+-]+).*/\1/p' "$tmp/err")
awk -v r="$lr" 'BEGIN { exit !(r != "" && r < 0.2) }' || fail "fit --landmarks: landmark RMS '$lr' (moved by 0.4): $(cat "$tmp/err")"
printf '1 0 0 0\n1 1 1 1\n' >"$tmp/lmdup.txt"
expect 3 'lmdup.txt:2: .*vertex 1' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --landmarks "$tmp/lmdup.txt"
cp "$root/data/landmarks/head_cgal.pp" "$tmp/model.pp"
awk '{ if (match($0, /x="[^"]*"/)) { x = substr($0, RSTART + 3, RLENGTH - 4); sub(/x="[^"]*"/, "x=\"" (x + 0.3) "\"") } print }' \
    "$root/data/landmarks/head_cgal.pp" >"$tmp/target.pp"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitpp.obj" --pp-model "$tmp/model.pp" --pp-target "$tmp/target.pp" \
    --stats 2>"$tmp/err" || fail "fit --pp-model --pp-target: $(cat "$tmp/err")"
grep -q ' landmarks=5 ' "$tmp/err" || fail "fit --pp-model: five landmarks expected: $(cat "$tmp/err")"
expect 2 'pp-target go together' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --pp-model "$tmp/model.pp"
seq 0 3 600 >"$tmp/mask.txt"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitm.obj" --mask "$tmp/mask.txt" 2>"$tmp/err" ||
    fail "fit --mask: $(cat "$tmp/err")"
printf '5\n99999\n' >"$tmp/maskbad.txt"
expect 3 'maskbad.txt:2: index 99999 out of range \(0..2917\)' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" \
    --mask "$tmp/maskbad.txt"
awk '!/^#/ && NF { k++; print $0, (k % 2 ? 1 : 0) }' "$tmp/fs.xyz" >"$tmp/fsw.xyz"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fsw.xyz" -o "$tmp/fitw.obj" --columns w 2>"$tmp/err" || fail "fit --columns w: $(cat "$tmp/err")"
awk 'NR % 2 { print $1, $2, $3 }' "$tmp/fs.xyz" >"$tmp/fsodd.xyz"
awk '!/^#/ && NF { k++; print (k % 2 ? 1 : 0) }' "$tmp/fs.xyz" >"$tmp/fsw.txt"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fitw2.obj" --point-weights "$tmp/fsw.txt" 2>"$tmp/err" ||
    fail "fit --point-weights: $(cat "$tmp/err")"
cmp -s "$tmp/fitw.obj" "$tmp/fitw2.obj" || fail "fit: the weight column and --point-weights differ"
expect 3 'fs.xyz: has 0 columns after x y z, --columns names 1' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --columns w
expect 2 "columns: 'q' is not w, nx, ny, nz or -" -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fsw.xyz" -o "$tmp/bad.obj" --columns q
expect 2 'a normal needs nx, ny and nz' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fsw.xyz" -o "$tmp/bad.obj" --columns nx
expect 2 'normal-angle needs' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --normal-angle 30
head -3 "$tmp/fsw.txt" >"$tmp/fsw3.txt"
expect 3 'fsw3.txt: 3 weights for the [0-9]+ points' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" \
    --point-weights "$tmp/fsw3.txt"
expect 2 'levels must be an integer in 1..4' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --levels 5
expect 2 'iterations: 3 numbers for 2 levels' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --iterations 2,1,1
expect 2 'weights must be robust, exp or none' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --weights tukey
expect 2 'folds must be local, stiffen, halve or allow' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --folds never
expect 2 'give one of them' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --folds halve --fold-guard
expect 2 'isolated must be 0 \(off\) or a number >= 1' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --isolated 0.5
expect 2 'isolated-k must be a whole number in 1..32' -- "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --isolated-k 33
# The isolated attractors: the report and the stats line count them; --isolated 0 keeps them all.
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/iso.obj" --report "$tmp/iso.json" --stats 2>"$tmp/iso.err" ||
    fail "fit (isolated): $(cat "$tmp/iso.err")"
n_iso=$(sed -n 's/^  "isolated": \([0-9]*\),$/\1/p' "$tmp/iso.json")
[ -n "$n_iso" ] && [ "$n_iso" -gt 0 ] || fail "the report's isolated is '$n_iso' (synth's outliers: expected some)"
grep -q " isolated=$n_iso" "$tmp/iso.err" || fail "the stats line lacks isolated=$n_iso"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/iso0.obj" --report "$tmp/iso0.json" --isolated 0 2>/dev/null ||
    fail "fit --isolated 0"
grep -q '^  "isolated": 0,$' "$tmp/iso0.json" || fail "--isolated 0: the report's isolated is not 0"
# --fold-guard is --folds halve, byte for byte; the report names each iteration's stiffenings.
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fg1.obj" --fold-guard --report "$tmp/fg1.json" 2>/dev/null &&
    "$dffd" fit "$head" "$tmp/fc.obj" "$tmp/fs.xyz" -o "$tmp/fg2.obj" --folds halve 2>/dev/null || fail "fit --fold-guard / --folds halve"
cmp -s "$tmp/fg1.obj" "$tmp/fg2.obj" || fail "--fold-guard and --folds halve differ"
grep -q '"fold_stiffenings": 0' "$tmp/fg1.json" || fail "the report lacks fold_stiffenings"
# The added iterations: a scan of a large warp still moves after the last level's iteration, so
# the defaults run more there (at most 5), each one exactly as asking for it with --iterations;
# given --iterations, exactly those run.
"$dffd" synth "$head" -o "$tmp/big.xyz" --truth "$tmp/bigt.obj" --points 6000 --warp 0.08 --no-misalign 2>/dev/null ||
    fail "synth of the large warp"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/big.xyz" -o "$tmp/more.obj" --report "$tmp/more.json" 2>/dev/null ||
    fail "fit of the large warp"
more_its=$(sed -n 's/.*"level": 2, "control_vertices": [0-9]*, "iterations": \([0-9]*\).*/\1/p' "$tmp/more.json")
[ -n "$more_its" ] && [ "$more_its" -ge 2 ] && [ "$more_its" -le 6 ] ||
    fail "the large warp's last level ran '$more_its' iterations (expected 2 to 6: 1 and up to 5 more)"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/big.xyz" -o "$tmp/more2.obj" --iterations "3,$more_its" 2>/dev/null &&
    cmp -s "$tmp/more.obj" "$tmp/more2.obj" || fail "the added iterations differ from --iterations 3,$more_its"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/big.xyz" -o "$tmp/more3.obj" --iterations 3,1 --report "$tmp/more3.json" 2>/dev/null ||
    fail "fit --iterations 3,1"
grep -q '"level": 2, "control_vertices": [0-9]*, "iterations": 1,' "$tmp/more3.json" || fail "--iterations 3,1 ran other than 1 at level 2"
# A model too small for the subdivided level: the error names the counts.
"$dffd" controls "$head" -n 24 -o "$tmp/m24.obj" 2>/dev/null && "$dffd" controls "$head" -n 6 -o "$tmp/c6.obj" 2>/dev/null ||
    fail "controls for the small level test"
expect 4 'level 2: the subdivided control mesh would have more triangles than the model \(max_triangles\) \([0-9]+ against [0-9]+\)' \
    -- "$dffd" fit "$tmp/m24.obj" "$tmp/c6.obj" "$tmp/fs.xyz" -o "$tmp/bad.obj" --levels 2
[ ! -e "$tmp/bad.obj" ] || fail "fit wrote output for bad input"
expect 3 'vertices' -- "$dffd" compare "$head" "$tmp/fc.obj"
"$dffd" compare "$tmp/fit.obj" "$tmp/ft.obj" | grep -qE '^compare: vertices=1487 rms=[0-9.e+-]+ max=[0-9.e+-]+ rms_relative=[0-9.e+-]+ surface_rms=[0-9.e+-]+ surface_max=' ||
    fail "compare output"
grep -q 'usage: dffd fit' <<< "$("$dffd" fit --help)" || fail "fit --help"

# patches: a dense raw cloud (a synthetic scan with 30% outliers) to attractors, and the fit to
# them about as good as the fit to the raw cloud.
"$dffd" synth "$head" -o "$tmp/raw.xyz" --truth "$tmp/rawtruth.obj" --points 100000 --noise 0.002 --outliers 0.3 \
    --no-misalign 2>/dev/null || fail "synth for patches"
"$dffd" patches "$tmp/raw.xyz" -o "$tmp/att.xyz" --normals 2>"$tmp/err" || fail "patches: $(cat "$tmp/err")"
grep -qE '^patches: points=[0-9]+ cells=[0-9]+ kept=[1-9][0-9]* rejected_few=[0-9]+ rejected_plane=[0-9]+ rejected_rms=[0-9]+ inliers=[0-9]+ cell=' \
    "$tmp/err" || fail "patches stats line: $(cat "$tmp/err")"
kept=$(sed -nE 's/.* kept=([0-9]+) .*/\1/p' "$tmp/err")
[ "$(grep -vc '^#' "$tmp/att.xyz")" = "$kept" ] || fail "patches wrote a line count other than kept=$kept"
awk '!/^#/ && NF != 6 { bad = 1 } END { exit bad }' "$tmp/att.xyz" || fail "patches --normals: not 6 columns"
"$dffd" fit "$head" "$tmp/fc.obj" "$tmp/att.xyz" -o "$tmp/fitatt.obj" --truth "$tmp/rawtruth.obj" --stats 2>"$tmp/err" ||
    fail "fit to the patches: $(cat "$tmp/err")"
after=$(sed -nE 's/.* truth_rms_after=([0-9.e+-]+).*/\1/p' "$tmp/err")
before=$(sed -nE 's/.* truth_rms_before=([0-9.e+-]+) .*/\1/p' "$tmp/err")
awk -v a="$after" -v b="$before" 'BEGIN { exit !(a < 0.6 * b) }' || fail "fit to the patches: truth rms $before -> $after"
expect 5 'no cell holds a flat piece' -- "$dffd" patches "$tmp/raw.xyz" -o "$tmp/bad.xyz" --cell 0.01
expect 2 'cell must be' -- "$dffd" patches "$tmp/raw.xyz" -o "$tmp/bad.xyz" --cell -1
expect 3 'nonexistent.xyz' -- "$dffd" patches "$tmp/nonexistent.xyz" -o "$tmp/bad.xyz"
[ ! -e "$tmp/bad.xyz" ] || fail "patches wrote output for bad input"
grep -q 'usage: dffd patches' <<< "$("$dffd" patches --help)" || fail "patches --help"
ls "$tmp" | grep -q '\.tmp' && fail "temporary files left behind: $(ls "$tmp")"

if [ "$fails" = 0 ]; then echo "cli: all checks passed"; else echo "cli: $fails checks failed"; exit 1; fi
