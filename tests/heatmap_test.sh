#!/usr/bin/env bash
# Error heatmaps (issue 15, part 5): `dffd compare A B --colors OUT.ply` and `dffd render
# --error-to TARGET`. A grid of points at known heights over a flat square (B: two triangles at
# z = 0) has known distances: the colours must be the documented scale (five control colours,
# linear in between, rounded), computed here independently, with the default top at 1% of B's
# diagonal and --max, clipped above. The render's colour bar must hold the scale's end colours,
# and its numbers must be drawn. Refusals: B without faces, a bad --max, a non-PLY output.
# Argument: the dffd binary.
set -uo pipefail
dffd=$(realpath "$1")
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
cd "$tmp" || exit 1

# B: the square [-50, 50]^2 at z = 0 (diagonal 100 sqrt 2, so the default top is sqrt 2).
printf 'v -50 -50 0\nv 50 -50 0\nv 50 50 0\nv -50 50 0\nf 1 2 3\nf 1 3 4\n' >square.obj
# A: 11 x 11 points over its middle at heights from 0 to 3 (some above either top), as a mesh.
python3 - <<'EOF'
with open('grid.obj', 'w') as o:
    for j in range(11):
        for i in range(11):
            o.write('v %d %d %r\n' % (i * 4 - 20, j * 4 - 20, ((i + 11 * j) * 0.025) % 3.1))
    for j in range(10):
        for i in range(10):
            a = 1 + i + 11 * j
            o.write('f %d %d %d\nf %d %d %d\n' % (a, a + 1, a + 12, a, a + 12, a + 11))
EOF

check_colours() {  # PLY MAX
    python3 - "$1" "$2" <<'EOF'
import sys, struct, math
data = open(sys.argv[1], 'rb').read()
head, body = data.split(b'end_header\n', 1)
lines = head.decode().split('\n')
nv = int([l for l in lines if l.startswith('element vertex')][0].split()[2])
props = [l.split()[1:] for l in lines if l.startswith('property ') and not l.startswith('property list')]
assert props[:6] == [['double', 'x'], ['double', 'y'], ['double', 'z'], ['uchar', 'red'], ['uchar', 'green'], ['uchar', 'blue']], props
top = float(sys.argv[2])
C = [(36, 52, 130), (30, 125, 170), (60, 180, 130), (190, 210, 70), (250, 235, 170)]
def want(d):
    t = min(max(d / top, 0.0), 1.0)
    s = t * 4; i = min(int(math.floor(s)), 3); f = s - i
    # round half away from zero, as std::lround
    return tuple(int(math.floor((1 - f) * C[i][k] + f * C[i + 1][k] + 0.5)) for k in range(3))
bad = 0
for k in range(nv):
    x, y, z, r, g, b = struct.unpack_from('<dddBBB', body, k * 27)
    if (r, g, b) != want(abs(z)):
        bad += 1
        if bad < 4: print('vertex %d at height %r: colour %r, the scale says %r' % (k, z, (r, g, b), want(abs(z))))
if bad: sys.exit(1)
EOF
}

"$dffd" compare grid.obj square.obj --colors heat.ply >out.txt 2>err.txt || fail "compare --colors: $(cat err.txt)"
grep -qE '^compare: vertices=121 surface_rms=[0-9.e+-]+ surface_max=3(\.0[0-9]*)? colors_max=1\.41421$' out.txt ||
    fail "compare --colors: the figures: $(cat out.txt)"
check_colours heat.ply 1.4142135623730951 || fail "compare --colors: the default scale (1% of the diagonal)"
"$dffd" compare grid.obj square.obj --colors heat2.ply --max 2.5 >out.txt 2>&1 || fail "compare --colors --max"
check_colours heat2.ply 2.5 || fail "compare --colors --max 2.5"
grep -q 'colors_max=2.5$' out.txt || fail "--max not printed: $(cat out.txt)"
[ "$(head -c 400 heat.ply | grep -ac '^element face 200$')" = 1 ] || fail "compare --colors: A's faces not kept"
"$dffd" compare grid.obj square.obj --colors heat3.ply --json >out.txt 2>&1 || fail "compare --json --colors"
grep -qE '^\{"command": "compare", "vertices": 121, "surface_rms": [0-9.e+-]+, "surface_max": [0-9.e+-]+, "colors_max": 1.41421\}$' out.txt ||
    fail "compare --json: $(cat out.txt)"

# Refusals, nothing written.
grep "^v " grid.obj | cut -c3- >grid.xyz
"$dffd" compare grid.obj grid.xyz --colors x.ply >out.txt 2>&1
[ $? = 3 ] && grep -q -- '--colors needs B' out.txt && [ ! -e x.ply ] || fail "--colors to points: $(cat out.txt)"
"$dffd" compare grid.obj square.obj --colors x.ply --max 0 >out.txt 2>&1
[ $? = 2 ] && [ ! -e x.ply ] || fail "--max 0: $(cat out.txt)"
"$dffd" compare grid.obj square.obj --colors x.obj >out.txt 2>&1
[ $? = 2 ] && [ ! -e x.obj ] || fail "--colors x.obj: $(cat out.txt)"
"$dffd" compare grid.obj square.obj --max 1 >out.txt 2>&1
[ $? = 2 ] || fail "--max without --colors: $(cat out.txt)"
"$dffd" compare grid.obj square.obj >out.txt 2>&1
[ $? = 3 ] && grep -q 'different vertex counts' out.txt || fail "compare without --colors and other counts: $(cat out.txt)"

# render --error-to: the bar's ends hold the scale's end colours; its numbers are drawn (light
# grey pixels right of the bar).
"$dffd" render grid.obj --error-to square.obj --view top --size 400x300 --stats -o heat.ppm 2>err.txt ||
    fail "render --error-to: $(cat err.txt)"
grep -qE 'error_max=3(\.0[0-9]*)? scale_max=1\.41421 ' err.txt || fail "render --error-to --stats: $(cat err.txt)"
python3 - heat.ppm <<'EOF' || fail "render --error-to: the colour bar"
import sys
d = open(sys.argv[1], 'rb').read()
w, h = 400, 300
px = d[len(b'P6\n400 300\n255\n'):]
def at(x, y): return tuple(px[3 * (y * w + x):3 * (y * w + x) + 3])
lo = [(x, y) for y in range(h) for x in range(w) if at(x, y) == (36, 52, 130)]
hi = [(x, y) for y in range(h) for x in range(w) if at(x, y) == (250, 235, 170)]
ink = [(x, y) for y in range(h) for x in range(w) if at(x, y) == (235, 235, 235)]
if len(lo) < 8 or len(hi) < 8: print('bar ends: %d and %d pixels' % (len(lo), len(hi))); sys.exit(1)
bar_x = max(x for x, y in hi)
right = [p for p in ink if p[0] > bar_x + 2]
if len(right) < 100: print('only %d pixels of numbers right of the bar' % len(right)); sys.exit(1)
if min(y for x, y in hi) > min(y for x, y in lo): print('the top colour is not at the top'); sys.exit(1)
EOF
"$dffd" render grid.obj --error-to grid.xyz -o x.png >out.txt 2>&1
[ $? = 3 ] && [ ! -e x.png ] || fail "render --error-to a point set: $(cat out.txt)"
"$dffd" render grid.obj --error-to square.obj --colors -o x.png >out.txt 2>&1
[ $? = 2 ] && [ ! -e x.png ] || fail "render --error-to --colors: $(cat out.txt)"

if [ "$fails" != 0 ]; then
    echo "heatmap_test: $fails failure(s) (KEEP=1 keeps $tmp)"
    exit 1
fi
echo "heatmap_test: all checks passed"
