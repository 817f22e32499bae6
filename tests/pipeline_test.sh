#!/usr/bin/env bash
# The picture, texture and animation commands end to end (issue 7): dffd render, dffd texture,
# dffd animate, and the editing of a fitted model (fit --save-binding --displacements, then
# deform with an edit). Outputs, messages, exit codes, no half-written files. Argument: the dffd
# binary. Every check prints what it tested when it fails.
set -uo pipefail
dffd=$1
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
head=$root/data/head_cgal.obj

# expect CODE PATTERN -- command...: exit code and a stderr pattern.
expect() {
    local code=$1 pattern=$2
    shift 3
    "$@" >"$tmp/out" 2>"$tmp/err"
    local got=$?
    [ "$got" = "$code" ] || fail "$* exited $got, expected $code ($(head -c 300 "$tmp/err"))"
    grep -qE "$pattern" "$tmp/err" || fail "$*: stderr lacks /$pattern/: $(head -c 300 "$tmp/err")"
}
no_leftovers() {  # DIR: no temporaries or staged outputs
    ls -a "$1" | grep -qE '\.tmp|\.partial' && fail "temporary files left behind in $1: $(ls -a "$1")"
}
# png_size FILE: "W H" from the IHDR chunk, after checking the signature.
png_size() {
    [ "$(od -An -tx1 -N8 "$1" | tr -d ' \n')" = 89504e470d0a1a0a ] || { echo "not-png"; return; }
    od -An -tu1 -j16 -N8 "$1" | awk '{ print $1 * 16777216 + $2 * 65536 + $3 * 256 + $4, $5 * 16777216 + $6 * 65536 + $7 * 256 + $8 }'
}
# A look-at camera (12 numbers): eye, target, image W H, focal f; image v down, "up" +y.
camera() {
    awk -v ex="$1" -v ey="$2" -v ez="$3" -v tx="$4" -v ty="$5" -v tz="$6" -v w="$7" -v h="$8" -v f="$9" 'BEGIN {
        fx = tx - ex; fy = ty - ey; fz = tz - ez; l = sqrt(fx*fx + fy*fy + fz*fz); fx /= l; fy /= l; fz /= l
        rx = -fz; ry = 0; rz = fx; l = sqrt(rx*rx + rz*rz); rx /= l; rz /= l      # right = f x (0,1,0)
        dx = fy*rz - fz*ry; dy = fz*rx - fx*rz; dz = fx*ry - fy*rx               # down = f x right
        cx = (w - 1) / 2; cy = (h - 1) / 2
        t0 = -(rx*ex + ry*ey + rz*ez); t1 = -(dx*ex + dy*ey + dz*ez); t2 = -(fx*ex + fy*ey + fz*ez)
        printf "%.17g %.17g %.17g %.17g ", f*rx + cx*fx, f*ry + cx*fy, f*rz + cx*fz, f*t0 + cx*t2
        printf "%.17g %.17g %.17g %.17g ", f*dx + cy*fx, f*dy + cy*fy, f*dz + cy*fz, f*t1 + cy*t2
        printf "%.17g %.17g %.17g %.17g\n", fx, fy, fz, t2 }'
}

# --- render ---------------------------------------------------------------------------------
for v in front side top; do
    "$dffd" render "$head" --view $v -o "$tmp/$v.png" --stats 2>"$tmp/err" || fail "render --view $v: $(cat "$tmp/err")"
    grep -qE '^render: size=800x600 triangles=2918 pixels=[0-9]{5,} ' "$tmp/err" || fail "render stats ($v): $(cat "$tmp/err")"
    [ "$(png_size "$tmp/$v.png")" = "800 600" ] || fail "render $v: not an 800x600 PNG: $(png_size "$tmp/$v.png")"
done
"$dffd" render "$head" -o "$tmp/front2.png" 2>/dev/null || fail "render rerun"
cmp -s "$tmp/front.png" "$tmp/front2.png" || fail "render: the default view is not front, or two runs differ"
"$dffd" synth "$head" -o "$tmp/scan.xyz" --truth "$tmp/truth.obj" --points 4000 2>/dev/null || fail "synth"
"$dffd" render "$head" --points "$tmp/scan.xyz" --wireframe --flat --size 320x240 --view side -o "$tmp/pts.ppm" \
    --stats 2>"$tmp/err" || fail "render with points: $(cat "$tmp/err")"
drawn=$(sed -nE 's/.* points_drawn=([0-9]+) .*/\1/p' "$tmp/err")
[ -n "$drawn" ] && [ "$drawn" -gt 500 ] && [ "$drawn" -lt 4000 ] || fail "render: points drawn $drawn of 4000 (some hidden, most shown)"
[ "$(head -c 15 "$tmp/pts.ppm")" = "$(printf 'P6\n320 240\n255\n')" ] || fail "render .ppm: header"
[ "$(wc -c <"$tmp/pts.ppm")" = $((15 + 320 * 240 * 3)) ] || fail "render .ppm: size"
camera -60 8.6 0 0 8.6 0 320 240 800 >"$tmp/cam1.txt"
"$dffd" render "$head" --camera "$tmp/cam1.txt" --size 320x240 -o "$tmp/cam.png" --stats 2>"$tmp/err" || fail "render --camera: $(cat "$tmp/err")"
grep -qE 'pixels=[0-9]{4,}' "$tmp/err" || fail "render --camera sees little of the head: $(cat "$tmp/err")"
expect 3 'missing.obj: cannot open' -- "$dffd" render "$tmp/missing.obj" -o "$tmp/x.png"
expect 2 'size must be WxH' -- "$dffd" render "$head" --size 800 -o "$tmp/x.png"
expect 2 'size must be WxH' -- "$dffd" render "$head" --size 0x10 -o "$tmp/x.png"
expect 2 'view must be front, side or top' -- "$dffd" render "$head" --view back -o "$tmp/x.png"
expect 2 'exclude each other' -- "$dffd" render "$head" --view front --camera "$tmp/cam1.txt" -o "$tmp/x.png"
expect 2 'must end in .png or .ppm' -- "$dffd" render "$head" -o "$tmp/x.jpg"
printf '1 0 0 0 0 1 0 0\n' >"$tmp/badcam.txt"
expect 3 'badcam.txt:1: a camera is 12 numbers' -- "$dffd" render "$head" --camera "$tmp/badcam.txt" -o "$tmp/x.png"
expect 3 'cam1.txt: has 1 camera, --camera-index is 4' -- "$dffd" render "$head" --camera "$tmp/cam1.txt" --camera-index 4 -o "$tmp/x.png"
expect 3 'head_cgal.obj: --colors needs a PLY' -- "$dffd" render "$head" --colors -o "$tmp/x.png"
expect 7 'cannot' -- "$dffd" render "$head" -o "$tmp/no/such/dir/x.png"
[ ! -e "$tmp/x.png" ] || fail "render wrote output for bad input"
grep -q 'usage: dffd render' <<< "$("$dffd" render --help)" || fail "render --help"
no_leftovers "$tmp"

# --- texture --------------------------------------------------------------------------------
# A head whose colours are a known function of the position (ascii PLY by awk), rendered unlit
# from three cameras into PPM images; texture must recover the colours from the images.
awk 'BEGIN { nv = 0; nf = 0 }
     $1 == "v" { x[nv] = $2; y[nv] = $3; z[nv] = $4; nv++ }
     $1 == "f" { for (k = 2; k <= NF; k++) { split($k, a, "/"); fi[nf, k - 2] = a[1] - 1 } fn[nf] = NF - 1; nf++ }
     END {
        print "ply\nformat ascii 1.0\nelement vertex " nv
        print "property double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue"
        print "element face " nf "\nproperty list uchar int vertex_indices\nend_header"
        for (i = 0; i < nv; i++)
            printf "%s %s %s %d %d %d\n", x[i], y[i], z[i], int(14 * y[i] + 0.5), int(20 * (z[i] + 5) + 0.5), int(12 * (x[i] + 8) + 0.5)
        for (f = 0; f < nf; f++) { s = fn[f]; for (k = 0; k < fn[f]; k++) s = s " " fi[f, k]; print s }
     }' "$head" >"$tmp/painted.ply"
"$dffd" render "$tmp/painted.ply" --colors --unlit --size 200x150 -o "$tmp/painted.png" 2>"$tmp/err" ||
    fail "render --colors: $(cat "$tmp/err")"
mkdir -p "$tmp/shots"
: >"$tmp/cams.txt"
: >"$tmp/shots/list.txt"
i=0
for eye in "-60 9 0" "-42 9 -42" "-42 9 42"; do
    # shellcheck disable=SC2086
    camera $eye 0 8.6 0 400 300 900 >"$tmp/c$i.txt"
    cat "$tmp/c$i.txt" >>"$tmp/cams.txt"
    "$dffd" render "$tmp/painted.ply" --colors --unlit --camera "$tmp/c$i.txt" --size 400x300 -o "$tmp/shots/v$i.ppm" \
        2>/dev/null || fail "render shot $i"
    echo "v$i.ppm" >>"$tmp/shots/list.txt"
    i=$((i + 1))
done
printf '# comments and blank lines are skipped\n\n' >>"$tmp/shots/list.txt"
t0=$(date +%s.%N)
"$dffd" texture "$head" --images "$tmp/shots/list.txt" --cameras "$tmp/cams.txt" -o "$tmp/tex.ply" --ascii \
    --fallback 1,2,3 --verbose 2>"$tmp/err" || fail "texture: $(cat "$tmp/err")"
t1=$(date +%s.%N)
grep -qE '^dffd texture: image 3/3 .*v2.ppm \(400x300\): [0-9]+ vertices seen' "$tmp/err" || fail "texture progress: $(cat "$tmp/err")"
grep -qE '^texture: vertices=1487 seen=[0-9]+ unseen=[0-9]+ images=3 ' "$tmp/err" || fail "texture summary: $(cat "$tmp/err")"
seen=$(sed -nE 's/^texture: .* seen=([0-9]+) .*/\1/p' "$tmp/err")
unseen=$(sed -nE 's/^texture: .* unseen=([0-9]+) .*/\1/p' "$tmp/err")
[ "$seen" -gt 700 ] && [ "$unseen" -gt 100 ] || fail "texture: seen=$seen unseen=$unseen (the back of the head is in no image)"
# The recovered colours against the painted ones: within 4 levels on 97% of the seen vertices
# (sampling 8-bit renders of interpolated colours at the vertices' projections), never far off;
# the unseen ones have the fallback colour, and their count is the summary's.
paste -d' ' <(sed -n '/end_header/,$p' "$tmp/painted.ply" | sed 1d | head -n 1487) \
    <(sed -n '/end_header/,$p' "$tmp/tex.ply" | sed 1d | head -n 1487) |
    awk -v seen="$seen" -v unseen="$unseen" '
        function abs(v) { return v < 0 ? -v : v }
        { if ($10 == 1 && $11 == 2 && $12 == 3) { fb++; next }
          e = abs($4 - $10); if (abs($5 - $11) > e) e = abs($5 - $11); if (abs($6 - $12) > e) e = abs($6 - $12)
          n++; if (e <= 4) ok++; if (e > worst) worst = e }
        END { if (fb != unseen || n != seen || ok < 0.97 * n || worst > 40) {
                printf "fallback %d (summary %d), seen %d (summary %d), within 4: %d, worst %d\n", fb, unseen, n, seen, ok, worst; exit 1 } }' \
    >"$tmp/cmp.txt" || fail "texture colours: $(cat "$tmp/cmp.txt")"
"$dffd" render "$tmp/tex.ply" --colors -o "$tmp/tex.png" 2>/dev/null || fail "render of the textured head"
# Binary output reads back as a mesh (the colours are skipped by the mesh reader).
"$dffd" texture "$head" --images "$tmp/shots/list.txt" --cameras "$tmp/cams.txt" -o "$tmp/texb.ply" 2>/dev/null ||
    fail "texture (binary)"
"$dffd" compare "$head" "$tmp/texb.ply" | grep -q 'rms=0 max=0' || fail "texture: the textured mesh moved"
head -n 2 "$tmp/cams.txt" >"$tmp/cams2.txt"
expect 3 'list.txt lists 3 images but .*cams2.txt has 2 cameras' -- "$dffd" texture "$head" --images "$tmp/shots/list.txt" --cameras "$tmp/cams2.txt" -o "$tmp/t.ply"
printf 'v0.ppm\nmissing.ppm\n' >"$tmp/shots/list2.txt"
expect 3 'missing.ppm: cannot open.*list2.txt:2' -- "$dffd" texture "$head" --images "$tmp/shots/list2.txt" --cameras "$tmp/cams2.txt" -o "$tmp/t.ply"
printf 'P6\n400 300\n255\nshort' >"$tmp/shots/trunc.ppm"
printf 'v0.ppm\ntrunc.ppm\n' >"$tmp/shots/list3.txt"
expect 3 'trunc.ppm: byte 15: the raster' -- "$dffd" texture "$head" --images "$tmp/shots/list3.txt" --cameras "$tmp/cams2.txt" -o "$tmp/t.ply"
: >"$tmp/shots/empty.txt"
expect 3 'empty.txt: no images listed' -- "$dffd" texture "$head" --images "$tmp/shots/empty.txt" --cameras "$tmp/cams.txt" -o "$tmp/t.ply"
expect 2 'must end in .ply' -- "$dffd" texture "$head" --images "$tmp/shots/list.txt" --cameras "$tmp/cams.txt" -o "$tmp/t.obj"
expect 2 'fallback must be R,G,B' -- "$dffd" texture "$head" --images "$tmp/shots/list.txt" --cameras "$tmp/cams.txt" -o "$tmp/t.ply" --fallback 1,2
[ ! -e "$tmp/t.ply" ] || fail "texture wrote output for bad input"
ply_header='ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n'
printf "$ply_header"'property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n%b\n' \
    'property list uchar int vertex_indices\nend_header\n0 0 0 1 2 3\n1 0 0 1 2 300\n0 1 0 1 2 3\n3 0 1 2' >"$tmp/badcol.ply"
expect 3 "badcol.ply:14: value '300' out of range for uchar 'blue'" -- "$dffd" render "$tmp/badcol.ply" --colors -o "$tmp/x.png"
sed 's/uchar/int/' "$tmp/badcol.ply" >"$tmp/badcol2.ply"  # the mesh reader takes 300 as an int; the colours do not
expect 3 "badcol2.ply: vertex 1: colour 'blue' value 300 out of range \(0..255" -- "$dffd" render "$tmp/badcol2.ply" --colors \
    -o "$tmp/x.png"
printf "$ply_header"'element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' \
    >"$tmp/nocol.ply"
expect 3 'nocol.ply: has no per-vertex colours' -- "$dffd" render "$tmp/nocol.ply" --colors -o "$tmp/x.png"
[ ! -e "$tmp/x.png" ] || fail "render wrote output for bad input"
grep -q 'usage: dffd texture' <<< "$("$dffd" texture --help)" || fail "texture --help"
no_leftovers "$tmp"

# --- editing a fitted model, and animate -----------------------------------------------------
"$dffd" controls "$head" -n 40 -o "$tmp/ctl.obj" 2>/dev/null || fail "controls"
"$dffd" fit "$head" "$tmp/ctl.obj" "$tmp/scan.xyz" -o "$tmp/fitted.obj" --save-binding "$tmp/fit.bind" \
    --displacements "$tmp/fit_disp.txt" 2>"$tmp/err" || fail "fit --save-binding --displacements: $(cat "$tmp/err")"
# Two levels by default: the 40 control vertices, their 8 corners, the subdivided mesh's vertices
# (the last level's corners are left out).
nd=$(grep -vc '^#' "$tmp/fit_disp.txt")
ne=$(awk '/^f / { for (i = 2; i <= 4; i++) { a = $i; b = (i < 4 ? $(i + 1) : $2); if (a > b) { t = a; a = b; b = t }
        e[a " " b] = 1 } } END { print length(e) }' "$tmp/ctl.obj")
[ "$nd" = $((40 + 8 + 40 + ne)) ] || fail "fit --displacements: $nd lines, not one per control vertex of both levels (40 + 8 + 40 + $ne)"
grep -q '^# level 2: controls 48\.\.' "$tmp/fit_disp.txt" || fail "fit --displacements: the levels' ranges not named"
"$dffd" deform "$tmp/fit.bind" --displacements "$tmp/fit_disp.txt" -o "$tmp/refit.obj" 2>/dev/null || fail "deform the fit"
"$dffd" compare "$tmp/fitted.obj" "$tmp/refit.obj" | awk '{ sub("max=", "", $4); exit !($4 + 0 < 1e-9) }' ||
    fail "deform of the fit's binding and displacements is not the fitted model: $("$dffd" compare "$tmp/fitted.obj" "$tmp/refit.obj")"
printf '# pull control 7 outwards\n7 -0.8 0 0.3\n' >"$tmp/edit.txt"
"$dffd" deform "$tmp/fit.bind" --displacements "$tmp/fit_disp.txt" --displacements "$tmp/edit.txt" -o "$tmp/edited.obj" \
    2>/dev/null || fail "deform with an edit"
"$dffd" compare "$tmp/fitted.obj" "$tmp/edited.obj" | awk '{ sub("max=", "", $4); exit !($4 > 0.1 && $4 < 1) }' ||
    fail "the edit did not move the model by a fraction of its size: $("$dffd" compare "$tmp/fitted.obj" "$tmp/edited.obj")"
# The edit moves only what control 7 influences (its natural neighbours' cells): a good part of
# the vertices stays exactly in place (about half on the head with 40 controls).
paste -d' ' <(grep '^v ' "$tmp/refit.obj") <(grep '^v ' "$tmp/edited.obj") |
    awk '$2 == $6 && $3 == $7 && $4 == $8 { same++ } END { exit !(same > 0.25 * NR && same < NR) }' ||
    fail "the edit is not local to control 7's neighbourhood"
expect 2 'name the same file' -- "$dffd" fit "$head" "$tmp/ctl.obj" "$tmp/scan.xyz" -o "$tmp/f2.obj" --save-binding "$tmp/f2.obj"
expect 7 'cannot' -- "$dffd" fit "$head" "$tmp/ctl.obj" "$tmp/scan.xyz" -o "$tmp/f2.obj" --displacements "$tmp/no/dir/d.txt"
[ ! -e "$tmp/f2.obj" ] || fail "fit wrote its mesh when another output was bound to fail"

mkdir -p "$tmp/frames.in/sub"
: >"$tmp/frames.in/a_rest.txt"
printf '7 -0.4 0 0.15\n' >"$tmp/frames.in/b_half.disp"
cp "$tmp/edit.txt" "$tmp/frames.in/c_full.txt"
printf '7 -0.8 0 nan\n' >"$tmp/frames.in/d_bad.txt"
printf 'junk' >"$tmp/frames.in/.hidden"
expect 3 'd_bad.txt:1: .*skipped: nothing written for it' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/frames.in" \
    -o "$tmp/frames" --base "$tmp/fit_disp.txt"
grep -q '1 of 4 displacement files were bad' "$tmp/err" || fail "animate summary: $(cat "$tmp/err")"
[ "$(ls "$tmp/frames" | tr '\n' ' ')" = "a_rest.obj b_half.obj c_full.obj " ] || fail "animate frames: $(ls -a "$tmp/frames")"
cmp -s "$tmp/frames/c_full.obj" "$tmp/edited.obj" || fail "animate: a frame differs from deform with the same displacements"
"$dffd" compare "$tmp/frames/a_rest.obj" "$tmp/fitted.obj" | awk '{ sub("max=", "", $4); exit !($4 + 0 < 1e-9) }' ||
    fail "animate: the empty frame on the base is not the fitted model"
rm "$tmp/frames.in/d_bad.txt"
"$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/frames.in" -o "$tmp/frames2" 2>"$tmp/err" || fail "animate: $(cat "$tmp/err")"
[ "$(ls "$tmp/frames2" | wc -l)" = 3 ] || fail "animate into a new directory"
"$dffd" compare "$head" "$tmp/frames2/a_rest.obj" | grep -q 'rms=0 max=0' || fail "animate without a base: the empty frame moved the model"
cp "$tmp/edit.txt" "$tmp/frames.in/c_full.obj"
expect 3 'c_full.obj and c_full.txt would both be written to .*frames3/c_full.obj' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/frames.in" -o "$tmp/frames3"
[ ! -e "$tmp/frames3" ] || fail "animate created its output directory for bad input"
expect 3 'nodir: no such directory' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/nodir" -o "$tmp/frames3"
mkdir -p "$tmp/emptydir"
expect 3 'no displacement files' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/emptydir" -o "$tmp/frames3"
rm "$tmp/frames.in/c_full.obj"
expect 7 'not a directory' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/frames.in" -o "$tmp/edit.txt"
expect 2 'same directory' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/frames.in" -o "$tmp/frames.in"
head -c 500 "$tmp/fit.bind" >"$tmp/trunc.bind"
expect 3 'trunc.bind: corrupt binding' -- "$dffd" animate "$tmp/trunc.bind" --displacements-dir "$tmp/frames.in" -o "$tmp/frames3"
[ ! -e "$tmp/frames3" ] || fail "animate created its output directory for a bad binding"
expect 7 'cannot create the directory' -- "$dffd" animate "$tmp/fit.bind" --displacements-dir "$tmp/frames.in" -o "$tmp/no/dir"
grep -q 'usage: dffd animate' <<< "$("$dffd" animate --help)" || fail "animate --help"
"$dffd" --help | grep -q 'render MESH' && "$dffd" --help | grep -q 'texture MODEL' && "$dffd" --help | grep -q 'animate BINDING' ||
    fail "dffd --help does not list render, texture and animate"
no_leftovers "$tmp"
no_leftovers "$tmp/frames"

echo "pipeline: texture of the 3-image head took $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }') s"
if [ "$fails" = 0 ]; then echo "pipeline: all checks passed"; else echo "pipeline: $fails checks failed"; exit 1; fi
