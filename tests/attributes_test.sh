#!/usr/bin/env bash
# Attributes kept through fit, deform and animate (issue 15, part 3): a textured OBJ head (vt, vn,
# mtllib/usemtl, o/g/s, comments; made here from data/head_cgal.obj with a cylindrical mapping)
# and a PLY with extra properties and an extra element go through `dffd fit` and `dffd deform
# --model`; everything but the v (and vn) lines must come out byte for byte, the positions must
# be those of the plain fit, the normals the area-weighted normals of the fitted geometry (an
# independent computation here, to 1e-12), and `dffd render` must draw the texture (from a PNG
# written here by Python's zlib, and from the same texture as PPM: the same picture).
# Argument: the dffd binary. Every check prints what it tested when it fails.
set -uo pipefail
dffd=$(realpath "$1")
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
cd "$tmp" || exit 1

# --- a textured head ----------------------------------------------------------------------------
python3 - "$root/data/head_cgal.obj" <<'EOF' || fail "making the textured head"
import math, sys, zlib, struct
v = []; f = []
for line in open(sys.argv[1]):
    t = line.split()
    if not t: continue
    if t[0] == 'v': v.append(tuple(map(float, t[1:4])))
    if t[0] == 'f': f.append(tuple(int(x.split('/')[0]) for x in t[1:]))
cx = sum(p[0] for p in v) / len(v); cz = sum(p[2] for p in v) / len(v)
ylo = min(p[1] for p in v); yhi = max(p[1] for p in v)
with open('head_tex.obj', 'w') as o:
    o.write('# a textured head for the attributes test\n# second comment line\nmtllib head.mtl\no head\n')
    for p in v: o.write('v %r %r %r\n' % p)
    for p in v:  # cylindrical mapping about the vertical axis
        u = (math.atan2(p[2] - cz, p[0] - cx) + math.pi) / (2 * math.pi)
        o.write('vt %.6f %.6f\n' % (u, (p[1] - ylo) / (yhi - ylo)))
    for p in v: o.write('vn 0 0 1\n')
    o.write('vn 1 0 0\n')  # a normal no face uses: kept as it is
    o.write('g skin\nusemtl skin\ns 1\n')
    half = len(f) // 2
    for i, t in enumerate(f):
        if i == half: o.write('g back\n# the second half\n')
        o.write('f ' + ' '.join('%d/%d/%d' % (a, a, a) for a in t) + '\n')
open('head.mtl', 'w').write('newmtl skin\nKd 1 1 1\nmap_Kd tex/skin.png\n')
open('head_ppm.mtl', 'w').write('newmtl skin\nKd 1 1 1\nmap_Kd tex/skin.ppm\n')
# The texture: 64 x 32, red on the left half (u < 1/2), blue on the right, a green band in v.
W, H = 64, 32
px = []
for y in range(H):
    row = []
    for x in range(W):
        c = (220, 40, 30) if x < W // 2 else (30, 50, 220)
        if 12 <= y < 16: c = (40, 200, 60)
        row.append(c)
    px.append(row)
import os
os.makedirs('tex', exist_ok=True)
with open('tex/skin.ppm', 'wb') as o:
    o.write(b'P6\n%d %d\n255\n' % (W, H) + bytes(c for row in px for p in row for c in p))
raw = b''.join(b'\x00' + bytes(c for p in row for c in p) for row in px)
def chunk(k, d): return struct.pack('>I', len(d)) + k + d + struct.pack('>I', zlib.crc32(k + d) & 0xffffffff)
png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', W, H, 8, 2, 0, 0, 0)) + \
      chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b'')
open('tex/skin.png', 'wb').write(png)
EOF
sed 's/^mtllib head.mtl$/mtllib head_ppm.mtl/' head_tex.obj >head_ppm.obj
grep -v '^vt \|^vn \|^[gos] \|^usemtl\|^mtllib\|^#' head_tex.obj | sed 's|/[0-9]*/[0-9]*||g' >head_plain.obj

"$dffd" synth head_plain.obj -o scan.xyz --truth truth.obj --points 3000 --no-misalign --seed 5 2>/dev/null ||
    fail "synth"
"$dffd" controls head_plain.obj -n 40 -o c.obj 2>/dev/null || fail "controls"
fit_opts=(--levels 1 --iterations 2 --lambda 1 --weights exp --threads 1)

# --- fit: OBJ -----------------------------------------------------------------------------------
"$dffd" fit head_tex.obj c.obj scan.xyz -o fit_tex.obj "${fit_opts[@]}" --save-binding fit.bind \
    --displacements fit_disp.txt 2>err.txt || fail "fit of the textured head: $(cat err.txt)"
"$dffd" fit head_plain.obj c.obj scan.xyz -o fit_plain.obj "${fit_opts[@]}" 2>err.txt ||
    fail "fit of the plain head: $(cat err.txt)"
# Everything but v and vn lines byte for byte.
cmp -s <(grep -v '^vn\? ' head_tex.obj) <(grep -v '^vn\? ' fit_tex.obj) ||
    fail "fit: the lines other than v/vn changed: $(diff <(grep -v '^vn\? ' head_tex.obj) <(grep -v '^vn\? ' fit_tex.obj) | head -5)"
# The positions: those of the plain fit, bit for bit (the same text, as both are shortest forms).
cmp -s <(grep '^v ' fit_plain.obj) <(grep '^v ' fit_tex.obj) ||
    fail "fit: the textured head's positions differ from the plain fit's"
cmp -s <(grep '^v ' head_tex.obj) <(grep '^v ' fit_tex.obj) && fail "fit: the positions did not move"
[ "$(grep -c '^vn ' fit_tex.obj)" = "$(grep -c '^vn ' head_tex.obj)" ] || fail "fit: vn count changed"

# The normals: area-weighted vertex normals of the fitted geometry, computed here independently;
# the unused vn kept as it was.
check_normals() {  # OBJ
    python3 - "$1" <<'EOF'
import sys, math
v = []; vn = []; f = []
for line in open(sys.argv[1]):
    t = line.split()
    if not t: continue
    if t[0] == 'v': v.append(list(map(float, t[1:4])))
    elif t[0] == 'vn': vn.append(list(map(float, t[1:4])))
    elif t[0] == 'f': f.append([int(x.split('/')[0]) - 1 for x in t[1:]])
acc = [[0.0, 0.0, 0.0] for _ in v]
for t in f:
    for k in range(1, len(t) - 1):
        a, b, c = v[t[0]], v[t[k]], v[t[k + 1]]
        e1 = [b[i] - a[i] for i in range(3)]; e2 = [c[i] - a[i] for i in range(3)]
        n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
        for i in (t[0], t[k], t[k + 1]):
            for j in range(3): acc[i][j] += n[j]
worst = 0.0
for i, n in enumerate(acc):
    l = math.sqrt(sum(x * x for x in n))
    want = [x / l for x in n] if l > 0 else [0, 0, 1]
    worst = max(worst, max(abs(want[j] - vn[i][j]) for j in range(3)))
if vn[len(v)] != [1.0, 0.0, 0.0]: print('the unused vn changed: %r' % vn[len(v)]); sys.exit(1)
if worst > 1e-12: print('vn differs from the area-weighted normal by %.3g' % worst); sys.exit(1)
EOF
}
check_normals fit_tex.obj || fail "fit: normals of fit_tex.obj"

# --- deform --model, animate --model -------------------------------------------------------------
"$dffd" deform fit.bind --displacements fit_disp.txt --model head_tex.obj -o deformed_tex.obj 2>err.txt ||
    fail "deform --model: $(cat err.txt)"
cmp -s <(grep -v '^vn\? ' head_tex.obj) <(grep -v '^vn\? ' deformed_tex.obj) || fail "deform --model: lines other than v/vn changed"
check_normals deformed_tex.obj || fail "deform --model: normals"
"$dffd" deform fit.bind --displacements fit_disp.txt --model head_plain.obj -o x.obj 2>/dev/null ||
    fail "deform --model with a plain model"
"$dffd" deform fit.bind --displacements fit_disp.txt --model c.obj -o bad.obj 2>err.txt
[ $? = 3 ] && grep -q "not the binding's model" err.txt && [ ! -e bad.obj ] ||
    fail "deform --model with another mesh: $(cat err.txt)"
mkdir frames && cp fit_disp.txt frames/000.txt
"$dffd" animate fit.bind --displacements-dir frames --model head_tex.obj -o anim 2>err.txt || fail "animate --model: $(cat err.txt)"
cmp -s anim/000.obj deformed_tex.obj || fail "animate --model: the frame differs from deform --model's output"

# --- render with the texture ----------------------------------------------------------------------
cp fit_tex.obj fit_ppm.obj && sed -i 's/^mtllib head.mtl$/mtllib head_ppm.mtl/' fit_ppm.obj
if [ "${DFFD_TEST_PNG:-1}" = 1 ]; then
    "$dffd" render fit_tex.obj --size 320x240 --stats -o tex.ppm 2>err.txt || fail "render textured: $(cat err.txt)"
    grep -q ' textures=1 ' err.txt || fail "render: the texture was not used: $(cat err.txt)"
    "$dffd" render fit_ppm.obj --size 320x240 -o tex_ppm.ppm 2>err.txt || fail "render with a PPM texture: $(cat err.txt)"
    cmp -s tex.ppm tex_ppm.ppm || fail "render: the PNG and the PPM texture give different pictures"
else
    # A build without libpng (DFFD_TEST_PNG=0, from CMake) says so, writes nothing, and draws the
    # same texture from its PPM copy.
    "$dffd" render fit_tex.obj --size 320x240 -o tex.ppm 2>err.txt
    [ $? = 3 ] && grep -q 'PNG input needs libpng (this build has none' err.txt && [ ! -e tex.ppm ] ||
        fail "render of a PNG texture without libpng: $(cat err.txt)"
    "$dffd" render fit_ppm.obj --size 320x240 --stats -o tex.ppm 2>err.txt || fail "render with a PPM texture: $(cat err.txt)"
    grep -q ' textures=1 ' err.txt || fail "render: the PPM texture was not used: $(cat err.txt)"
fi
"$dffd" render fit_tex.obj --size 320x240 --no-texture -o plain.ppm 2>/dev/null || fail "render --no-texture"
python3 - tex.ppm plain.ppm <<'EOF' || fail "render: the texture's colours are not in the picture"
import sys
def load(p):
    d = open(p, 'rb').read()
    parts = d.split(b'\n', 3)
    return parts[3]
t = load(sys.argv[1]); p = load(sys.argv[2])
px = [t[i:i + 3] for i in range(0, len(t), 3)]
red = sum(1 for c in px if c[0] > 2 * c[2] + 20 and c[0] > 2 * c[1])
blue = sum(1 for c in px if c[2] > 2 * c[0] + 20)
green = sum(1 for c in px if c[1] > 2 * c[0] and c[1] > 2 * c[2])
pp = [p[i:i + 3] for i in range(0, len(p), 3)]
pred = sum(1 for c in pp if c[0] > 2 * c[2] + 20 and c[0] > 2 * c[1])
if not (red > 2000 and blue > 2000 and green > 200 and pred == 0):
    print('red %d blue %d green %d (plain: red %d)' % (red, blue, green, pred)); sys.exit(1)
EOF
# A texture that cannot be read: named, exit 3, no output.
printf 'newmtl skin\nmap_Kd tex/missing.png\n' >head.mtl
"$dffd" render fit_tex.obj -o missing.png 2>err.txt
[ $? = 3 ] && grep -q 'missing.png' err.txt && [ ! -e missing.png ] || fail "render with a missing texture: $(cat err.txt)"

# --- PLY: extra properties and elements, encodings and precisions ---------------------------------
python3 - head_plain.obj <<'EOF' || fail "making the PLY"
import sys
v = []; f = []
for line in open(sys.argv[1]):
    t = line.split()
    if t and t[0] == 'v': v.append(t[1:4])
    if t and t[0] == 'f': f.append([int(x) - 1 for x in t[1:]])
with open('head_attr.ply', 'w') as o:
    o.write('ply\nformat ascii 1.0\ncomment with extras\nobj_info kept too\nelement vertex %d\n' % len(v))
    o.write('property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n'
            'property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty float quality\n')
    o.write('element face %d\nproperty list uchar int vertex_indices\nproperty int flags\n' % len(f))
    o.write('element camera 1\nproperty double fx\nproperty list uchar float extra\nend_header\n')
    for i, p in enumerate(v):
        o.write('%s %s %s 0 0 1 %d %d %d %g\n' % (p[0], p[1], p[2], i % 256, (3 * i) % 256, 7, i * 0.25))
    for i, t in enumerate(f):
        o.write('3 %d %d %d %d\n' % (t[0], t[1], t[2], i % 5))
    o.write('512.5 2 0.25 -1.5\n')
with open('head_xyz.ply', 'w') as o:  # the same float positions, nothing else
    o.write('ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n'
            'element face %d\nproperty list uchar int vertex_indices\nend_header\n' % (len(v), len(f)))
    for p in v: o.write('%s %s %s\n' % tuple(p))
    for t in f: o.write('3 %d %d %d\n' % tuple(t))
EOF
"$dffd" fit head_xyz.ply c.obj scan.xyz -o fit_xyz.ply "${fit_opts[@]}" 2>err.txt || fail "fit of a plain PLY: $(cat err.txt)"
head -c 200 fit_xyz.ply | grep -aq '^format binary_little_endian 1.0' && grep -aq '^property double x$' fit_xyz.ply ||
    fail "a PLY without attributes: not written as before (binary, double)"
"$dffd" fit head_attr.ply c.obj scan.xyz -o fit_attr.ply "${fit_opts[@]}" 2>err.txt || fail "fit of a PLY: $(cat err.txt)"
# Default: ascii and float as the input; every value but x y z nx ny nz as it was.
python3 - head_attr.ply fit_attr.ply <<'EOF' || fail "fit of a PLY: attributes"
import sys, math
def read(p):
    lines = open(p).read().split('\n')
    e = lines.index('end_header')
    return lines[:e + 1], [l.split() for l in lines[e + 1:] if l]
h0, d0 = read(sys.argv[1]); h1, d1 = read(sys.argv[2])
if h0 != h1: print('header changed:', [l for l in h1 if l not in h0]); sys.exit(1)
if len(d0) != len(d1): print('line count changed'); sys.exit(1)
nv = int([l for l in h0 if l.startswith('element vertex')][0].split()[2])
for i in range(len(d0)):
    if i < nv:
        if d0[i][6:] != d1[i][6:]: print('vertex %d: properties changed' % i); sys.exit(1)
        n = list(map(float, d1[i][3:6]))
        if abs(math.sqrt(sum(x * x for x in n)) - 1) > 1e-6: print('vertex %d: normal not unit' % i); sys.exit(1)
    elif d0[i] != d1[i]: print('line %d changed: %r -> %r' % (i, d0[i], d1[i])); sys.exit(1)
if all(d0[i][:3] == d1[i][:3] for i in range(nv)): print('positions did not move'); sys.exit(1)
EOF
for fmt in ascii binary; do
    for prec in float double; do
        "$dffd" fit head_attr.ply c.obj scan.xyz -o "fit_${fmt}_$prec.ply" "${fit_opts[@]}" --ply-format $fmt \
            --ply-precision $prec 2>err.txt || fail "fit --ply-format $fmt --ply-precision $prec: $(cat err.txt)"
        grep -aq "^format $( [ $fmt = ascii ] && echo ascii || echo binary_little_endian) 1.0" "fit_${fmt}_$prec.ply" ||
            fail "$fmt/$prec: format line"
        grep -aq "^property $prec x$" "fit_${fmt}_$prec.ply" || fail "$fmt/$prec: x type"
        grep -aq "^property $prec nz$" "fit_${fmt}_$prec.ply" || fail "$fmt/$prec: nz type"
        grep -aq "^property uchar red$" "fit_${fmt}_$prec.ply" || fail "$fmt/$prec: red type"
    done
done
# The double outputs hold the positions of the fit of the same PLY without attributes exactly; the float ones to float rounding.
"$dffd" compare fit_xyz.ply fit_binary_double.ply >cmp.txt 2>&1 || fail "compare: $(cat cmp.txt)"
grep -q ' rms=0 max=0 ' cmp.txt || fail "binary double PLY: positions differ from the plain fit: $(cat cmp.txt)"
"$dffd" compare fit_ascii_double.ply fit_binary_double.ply >cmp.txt 2>&1
grep -q ' rms=0 max=0 ' cmp.txt || fail "ascii and binary double PLY differ: $(cat cmp.txt)"
"$dffd" compare fit_ascii_float.ply fit_binary_float.ply >cmp.txt 2>&1
grep -q ' rms=0 max=0 ' cmp.txt || fail "ascii and binary float PLY differ: $(cat cmp.txt)"
"$dffd" compare fit_xyz.ply fit_binary_float.ply >cmp.txt 2>&1
max=$(sed -nE 's/.* max=([^ ]+) .*/\1/p' cmp.txt)
awk -v m="$max" 'BEGIN { exit !(m > 0 && m < 2e-6) }' || fail "binary float PLY: max error $max (float rounding of ~10 expected < 2e-6)"
# A binary PLY with extras keeps binary by default, and a plain PLY keeps the old default.
"$dffd" fit fit_binary_float.ply c.obj scan.xyz -o again.ply "${fit_opts[@]}" 2>/dev/null || fail "fit of a binary PLY"
grep -aq '^format binary_little_endian 1.0' again.ply && grep -aq '^property float x$' again.ply &&
    grep -aq '^element camera 1$' again.ply || fail "fit of a binary float PLY: its encoding, type or elements not kept"
"$dffd" fit head_plain.obj c.obj scan.xyz -o plain.ply "${fit_opts[@]}" --ply-precision float 2>/dev/null &&
    grep -aq '^property float x$' plain.ply || fail "--ply-precision float on a mesh without attributes"
"$dffd" fit head_attr.ply c.obj scan.xyz -o x.ply "${fit_opts[@]}" --ply-format text 2>err.txt
[ $? = 2 ] && grep -q 'ascii or binary' err.txt || fail "--ply-format text: $(cat err.txt)"
# Across formats: the geometry, and a note.
"$dffd" fit head_tex.obj c.obj scan.xyz -o cross.ply "${fit_opts[@]}" 2>err.txt || fail "fit OBJ -> PLY"
grep -q "attributes (OBJ) are kept only in a .obj output" err.txt || fail "fit OBJ -> PLY: no note: $(cat err.txt)"

if [ "$fails" != 0 ]; then
    echo "attributes_test: $fails failure(s) (KEEP=1 keeps $tmp)"
    exit 1
fi
echo "attributes_test: all checks passed"
