#!/usr/bin/env bash
# dffd transfer (issue 15, part 4): a fit's binding applied to another mesh with the binding's own
# box corners. The model itself, transferred, must give the fit's vertices to 1e-12 (one level and
# a merged binding of two levels); a subdivided head (every face split 1-to-4, the model's
# vertices first, in their order: made here) must move its shared vertices as the fit moved them
# (1e-12) and its new vertices smoothly (within 2% of the head's size of the midpoint of the
# moved edge ends); OTHER outside the corners' box, a multi-level binding without displacements
# and bad options are refused with nothing written. Argument: the dffd binary.
set -uo pipefail
dffd=$(realpath "$1")
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
cd "$tmp" || exit 1
cp "$root/data/head_cgal.obj" head.obj

# max_diff A B [FIRST_N]: the largest coordinate difference of the first N (default all) vertices.
max_diff() {
    python3 - "$@" <<'EOF'
import sys
def verts(p):
    return [list(map(float, l.split()[1:4])) for l in open(p) if l.startswith('v ')]
a = verts(sys.argv[1]); b = verts(sys.argv[2])
n = int(sys.argv[3]) if len(sys.argv) > 3 else len(a)
if len(a) < n or len(b) < n: print('inf'); sys.exit()
print('%.3g' % max(abs(a[i][k] - b[i][k]) for i in range(n) for k in range(3)))
EOF
}
below() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a + 0 <= b + 0) }'; }

"$dffd" synth head.obj -o scan.xyz --truth truth.obj --points 4000 --no-misalign --seed 3 2>/dev/null || fail synth
"$dffd" controls head.obj -n 60 -o c.obj 2>/dev/null || fail controls

# A subdivided head: the model's vertices first, then one per edge at its midpoint.
python3 - <<'EOF' || fail "subdividing the head"
v = []; f = []
for line in open('head.obj'):
    t = line.split()
    if t and t[0] == 'v': v.append(list(map(float, t[1:4])))
    if t and t[0] == 'f': f.append([int(x) - 1 for x in t[1:4]])
n = len(v); mid = {}
def m(a, b):
    k = (min(a, b), max(a, b))
    if k not in mid:
        mid[k] = len(v); v.append([(v[a][i] + v[b][i]) / 2 for i in range(3)])
    return mid[k]
g = []
for a, b, c in f:
    ab, bc, ca = m(a, b), m(b, c), m(c, a)
    g += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
with open('dense.obj', 'w') as o:
    o.write('# the head subdivided 1-to-4\n')
    for p in v: o.write('v %r %r %r\n' % tuple(p))
    for t in g: o.write('f %d %d %d\n' % (t[0] + 1, t[1] + 1, t[2] + 1))
with open('edges.txt', 'w') as o:
    for (a, b), k in sorted(mid.items(), key=lambda x: x[1]): o.write('%d %d %d\n' % (k, a, b))
EOF

for levels in 1 2; do
    "$dffd" fit head.obj c.obj scan.xyz -o "fit$levels.obj" --levels $levels --threads 1 \
        --save-binding "fit$levels.bind" --displacements "disp$levels.txt" 2>err.txt || fail "fit --levels $levels: $(cat err.txt)"
    # The model itself.
    "$dffd" transfer "fit$levels.bind" head.obj --displacements "disp$levels.txt" -o "self$levels.obj" \
        --save-binding "self$levels.bind" --stats 2>err.txt || fail "transfer of the model ($levels levels): $(cat err.txt)"
    grep -q "^transfer: vertices=1487 levels=$levels " err.txt || fail "transfer --stats: $(cat err.txt)"
    d=$(max_diff "fit$levels.obj" "self$levels.obj")
    below "$d" 1e-12 || fail "the model transferred ($levels levels) is $d from the fit (1e-12 allowed)"
    "$dffd" deform "self$levels.bind" --displacements "disp$levels.txt" -o "self_deformed$levels.obj" 2>/dev/null ||
        fail "deform of the transferred binding"
    d=$(max_diff "fit$levels.obj" "self_deformed$levels.obj")
    below "$d" 1e-12 || fail "deform of the transferred binding ($levels levels) is $d from the fit"
    # The subdivided head: its first 1487 vertices are the model's.
    "$dffd" transfer "fit$levels.bind" dense.obj --displacements "disp$levels.txt" -o "dense$levels.obj" 2>err.txt ||
        fail "transfer of the subdivided head ($levels levels): $(cat err.txt)"
    d=$(max_diff "fit$levels.obj" "dense$levels.obj" 1487)
    below "$d" 1e-12 || fail "subdivided head ($levels levels): the shared vertices moved $d away from the fit's"
    python3 - "dense$levels.obj" <<'EOF' || fail "subdivided head ($levels levels): the midpoints do not follow"
import sys, math
v = [list(map(float, l.split()[1:4])) for l in open(sys.argv[1]) if l.startswith('v ')]
lo = [min(p[i] for p in v) for i in range(3)]; hi = [max(p[i] for p in v) for i in range(3)]
diag = math.sqrt(sum((hi[i] - lo[i]) ** 2 for i in range(3)))
worst = 0
for line in open('edges.txt'):
    k, a, b = map(int, line.split())
    mid = [(v[a][i] + v[b][i]) / 2 for i in range(3)]
    worst = max(worst, math.sqrt(sum((v[k][i] - mid[i]) ** 2 for i in range(3))) / diag)
if worst > 0.02: print('a midpoint is %.3g of the size from its moved edge' % worst); sys.exit(1)
EOF
done
# The transfer keeps OTHER's attributes (a comment line here) and writes PLY too.
head -1 dense2.obj | grep -q '^# the head subdivided 1-to-4$' || fail "transfer: OTHER's comment not kept"
"$dffd" transfer fit2.bind dense.obj --displacements disp2.txt -o dense2.ply 2>/dev/null || fail "transfer to PLY"
d=$("$dffd" compare dense2.obj dense2.ply 2>&1 | sed -nE 's/.* max=([^ ]+) .*/\1/p')
[ "$d" = 0 ] || fail "transfer to PLY: max difference $d to the OBJ output"
# A point set: its vertices, moved.
grep '^v ' dense.obj | cut -c3- >dense.xyz
"$dffd" transfer fit1.bind dense.xyz --displacements disp1.txt -o pts.obj 2>err.txt || fail "transfer of points: $(cat err.txt)"
d=$(max_diff dense1.obj pts.obj)
below "$d" 0 || fail "transfer of the points: $d from the mesh's"

# A crop (the face half: the triangles with every vertex at x below the median): through transfer
# its vertices move as the fit moved them; frozen with corners of its own box (freeze + deform)
# they do not (more than 1e-6 of the size off: the problem transfer solves).
python3 - <<'EOF' || fail "cropping the head"
v = []; f = []
for l in open('head.obj'):
    t = l.split()
    if t and t[0] == 'v': v.append(t[1:4])
    if t and t[0] == 'f': f.append([int(x) - 1 for x in t[1:4]])
xs = sorted(float(p[0]) for p in v); cx = xs[len(xs) // 2]
keep = [t for t in f if all(float(v[i][0]) < cx for i in t)]
used = sorted(set(i for t in keep for i in t)); idx = {o: n for n, o in enumerate(used)}
with open('crop.obj', 'w') as o:
    for i in used: o.write('v %s %s %s\n' % tuple(v[i]))
    for t in keep: o.write('f %d %d %d\n' % tuple(idx[i] + 1 for i in t))
with open('crop_fit.obj', 'w') as o:  # the fit's vertices of the crop, from fit1.obj
    fv = [l for l in open('fit1.obj') if l.startswith('v ')]
    for i in used: o.write(fv[i])
EOF
"$dffd" transfer fit1.bind crop.obj --displacements disp1.txt -o crop_moved.obj 2>err.txt || fail "transfer of the crop: $(cat err.txt)"
d=$(max_diff crop_fit.obj crop_moved.obj)
below "$d" 1e-12 || fail "the crop through transfer is $d from the fit"
"$dffd" freeze crop.obj c.obj -o crop.bind 2>/dev/null && "$dffd" deform crop.bind --displacements disp1.txt -o crop_naive.obj 2>/dev/null ||
    fail "freeze + deform of the crop"
d=$(max_diff crop_fit.obj crop_naive.obj)
below "$d" 2.5e-5 && fail "the crop frozen with its own corners is only $d from the fit (the corners should matter)"

# Refusals: nothing written.
"$dffd" transfer fit2.bind dense.obj -o x.obj 2>err.txt
[ $? = 2 ] && grep -q -- '-o needs --displacements' err.txt && [ ! -e x.obj ] || fail "-o without displacements: $(cat err.txt)"
"$dffd" transfer fit2.bind dense.obj --save-binding x.bind 2>err.txt
[ $? = 2 ] && grep -q 'levels 2.. are frozen where' err.txt && [ ! -e x.bind ] ||
    fail "a 2-level binding without displacements: $(cat err.txt)"
"$dffd" transfer fit1.bind dense.obj --save-binding dense1.bind 2>err.txt || fail "a one-level binding needs no displacements: $(cat err.txt)"
awk '/^v / { $2 = $2 * 3 } { print }' dense.obj >far.obj
"$dffd" transfer fit1.bind far.obj --displacements disp1.txt -o x.obj 2>err.txt
[ $? = 5 ] && grep -q 'is outside the box of' err.txt && [ ! -e x.obj ] || fail "OTHER outside the corners: $(cat err.txt)"
"$dffd" transfer fit1.bind dense.obj --displacements disp2.txt -o x.obj 2>err.txt
[ $? = 3 ] && [ ! -e x.obj ] || fail "displacements of another binding: $(cat err.txt)"
"$dffd" transfer fit1.bind dense.obj --displacements disp1.txt -o x.obj --save-binding x.obj 2>err.txt
[ $? = 2 ] && [ ! -e x.obj ] || fail "two outputs naming one file: $(cat err.txt)"

if [ "$fails" != 0 ]; then
    echo "transfer_test: $fails failure(s) (KEEP=1 keeps $tmp)"
    exit 1
fi
echo "transfer_test: all checks passed"
