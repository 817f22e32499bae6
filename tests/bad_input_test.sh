#!/usr/bin/env bash
# Bad input, degenerate geometry and output faults, end to end (issue 6). Argument: the dffd
# binary. Every subcommand but animate gets every bad file of tests/bad_input/ (listed, with the
# expected exit code and message, in tests/bad_input/cases.txt) in every input position where it
# is bad, plus a directory and a missing file in every input position, and bad output paths for
# every output. Each run must:
#   - exit with the expected code (never 0, never a signal: below 128; a hang of 20 s fails);
#   - say on stderr which file is wrong (its path) and what is wrong (the expected pattern);
#   - create no output and leave a pre-existing output as it was (every other run starts with
#     one), and leave nothing else in the output directory (no temporaries).
# Then the "must be accepted" variants (CRLF line ends, a UTF-8 BOM, both) of every text format,
# which must give the same bytes as the plain files; degenerate geometry (an error with the
# documented code and message, or the documented fallback with finite outputs); and write
# failures injected with a file-size limit. Each failure prints the command line.
set -uo pipefail
dffd=$1
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
corpus=$root/tests/bad_input
G=$corpus/good
X=$corpus/degenerate
M=$G/model.obj     # the good model (42 vertices), control mesh and points
C=$G/control.obj
P=$G/points.xyz
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out=$tmp/out       # every run's output directory, emptied before each run
mkdir -p "$out" "$tmp/adir"
# The good model with a texture map (vt per vertex, a material whose map_Kd the render.texmap
# position names), for an image read as `dffd render`'s texture.
awk 'BEGIN { print "mtllib tex.mtl" } /^v / { print; n++; printf "vt %.3f %.3f\n", (n % 7) / 7, (n % 5) / 5; next }
     /^f / { printf "usemtl m\nf"; for (i = 2; i <= NF; i++) printf " %s/%s", $i, $i; print ""; next } { print }' \
    "$corpus/good/model.obj" >"$tmp/tex.obj"
shopt -s nullglob dotglob
cases=0
fails=0
start=$SECONDS
precious=$'precious: written before the run\n'

fail() {
    echo "FAIL: $*"
    fails=$((fails + 1))
}

# The output directory: empty but for subdirectories to write to (adir.obj, adir.txt, ...: an
# output path that is a directory, with the extension its command wants).
dirs="adir.obj adir.txt adir.bind adir.json adir.png adir.ply"
reset_out() {
    local f
    for f in "$out"/*; do [[ ${f##*/} == adir.* ]] || rm -rf "$f"; done
    for f in $dirs; do [ -d "$out/$f" ] || mkdir "$out/$f"; done
}

# expect_fail CODE PATTERN NAMED STDOUT OUTPUTS -- command...
#   CODE: the exit code expected. PATTERN: an extended regex stderr must match. NAMED: a string
#   stderr must contain (the offending path), or "". STDOUT: "quiet" if nothing may go to
#   standard output. OUTPUTS: the run's output file names in $out (space-separated, "" for
#   none): none may appear; on every other run the first exists beforehand and must keep its
#   content.
expect_fail() {
    local code=$1 pattern=$2 named=$3 quiet=$4 outputs=$5
    shift 6
    cases=$((cases + 1))
    reset_out
    local -a outs=($outputs)
    local keep=""
    if [ ${#outs[@]} -gt 0 ] && [ $((cases % 2)) = 0 ]; then
        keep=${outs[0]}
        printf '%s' "$precious" >"$out/$keep"
    fi
    timeout 20 "$@" >"$tmp/stdout" 2>"$tmp/stderr"
    local got=$? err
    err=$(<"$tmp/stderr")
    local what="$* (exit $got, stderr: ${err:0:300})"
    if [ "$got" -ge 124 ]; then
        fail "crashed, hung or was killed: $what"
    elif [ "$got" != "$code" ]; then
        fail "exit $got, expected $code: $what"
    fi
    [[ $err =~ $pattern ]] || fail "stderr lacks /$pattern/: $what"
    [ -z "$named" ] || [[ $err == *"$named"* ]] || fail "stderr does not name $named: $what"
    [ -n "$err" ] && [ "${#err}" -gt 12 ] || fail "no useful message: $what"
    [ "$quiet" != quiet ] || [ ! -s "$tmp/stdout" ] || fail "wrote to standard output: $what"
    local f left=""
    for f in "$out"/*; do
        f=${f##*/}
        [[ " $dirs " == *" $f "* ]] || [ "$f" = "$keep" ] || left="$left $f"
    done
    [ -z "$left" ] || fail "left files behind:$left: $what"
    if [ -n "$keep" ] && { [ ! -f "$out/$keep" ] || [ "$(<"$out/$keep")" != "${precious%$'\n'}" ]; }; then
        fail "removed or changed the existing output $keep: $what"
    fi
}

# ---------------------------------------------------------------------------------------------
# Input positions. position NAME FILE sets cmd (the command with FILE in that position, good
# files elsewhere), outs (its output files in $out, the main one first) and quiet.
position() {
    local f=$2
    quiet=quiet
    case $1 in
        delaunay) cmd=(delaunay "$f" -o "$out/o.txt") outs="o.txt" ;;
        sibson.controls) cmd=(sibson "$f" "$P") outs="" ;;
        sibson.queries) cmd=(sibson "$C" "$f") outs="" ;;
        controls) cmd=(controls "$f" -n 4 -o "$out/o.obj") outs="o.obj" ;;
        freeze.model) cmd=(freeze "$f" "$C" -o "$out/o.bind") outs="o.bind" ;;
        freeze.control) cmd=(freeze "$M" "$f" -o "$out/o.bind") outs="o.bind" ;;
        deform.binding) cmd=(deform "$f" --displacements "$G/disp.txt" -o "$out/o.obj") outs="o.obj" ;;
        deform.disp) cmd=(deform "$G/model.bind" --displacements "$f" -o "$out/o.obj") outs="o.obj" ;;
        align.model) cmd=(align "$f" --landmarks3d "$G/lm3.txt" -o "$out/o.obj" --matrix "$out/m.txt")
                     outs="o.obj m.txt" ;;
        align.points) cmd=(align "$M" --points "$f" -o "$out/o.obj" --matrix "$out/m.txt") outs="m.txt o.obj" ;;
        align.lm3) cmd=(align "$M" --landmarks3d "$f" -o "$out/o.ply" --matrix "$out/m.txt") outs="o.ply m.txt" ;;
        align.obs2d) cmd=(align "$M" --landmarks2d "$f" --cameras "$G/cams.txt" -o "$out/o.obj") outs="o.obj" ;;
        align.cams) cmd=(align "$M" --landmarks2d "$G/obs2d.txt" --cameras "$f" -o "$out/o.obj") outs="o.obj" ;;
        align.ppmodel) cmd=(align "$M" --pp-model "$f" --pp-target "$G/target.pp" -o "$out/o.obj") outs="o.obj" ;;
        align.pptarget) cmd=(align "$M" --pp-model "$G/model.pp" --pp-target "$f" -o "$out/o.obj") outs="o.obj" ;;
        fit.model) cmd=(fit "$f" "$C" "$P" -o "$out/o.obj" --report "$out/r.json") outs="o.obj r.json" ;;
        fit.control) cmd=(fit "$M" "$f" "$P" -o "$out/o.obj" --report "$out/r.json") outs="r.json o.obj" ;;
        fit.points) cmd=(fit "$M" "$C" "$f" -o "$out/o.ply") outs="o.ply" ;;
        fit.truth) cmd=(fit "$M" "$C" "$P" --truth "$f" -o "$out/o.obj") outs="o.obj" ;;
        fit.binding) cmd=(fit "$M" "$C" "$P" --binding "$f" -o "$out/o.obj") outs="o.obj" ;;
        fit.obs2d) cmd=(fit "$M" "$C" "$P" --observations2d "$f" --cameras "$G/cams.txt"
                        -o "$out/o.obj") outs="o.obj" ;;
        fit.cams) cmd=(fit "$M" "$C" "$P" --observations2d "$G/obs2d.txt" --cameras "$f"
                       -o "$out/o.obj" --report "$out/r.json") outs="o.obj r.json" ;;
        synth) cmd=(synth "$f" -o "$out/s.xyz" --truth "$out/t.obj" --points 100) outs="s.xyz t.obj" ;;
        compare.a) cmd=(compare "$f" "$M") outs="" ;;
        compare.b) cmd=(compare "$M" "$f") outs="" ;;
        patches) cmd=(patches "$f" -o "$out/o.xyz" --cell 0.5 --min-points 3) outs="o.xyz" ;;
        render.mesh) cmd=(render "$f" --size 64x48 -o "$out/o.png") outs="o.png" ;;
        render.points) cmd=(render "$M" --points "$f" --size 64x48 -o "$out/o.png") outs="o.png" ;;
        render.camera) cmd=(render "$M" --camera "$f" --size 64x48 -o "$out/o.png") outs="o.png" ;;
        render.colors) cmd=(render "$f" --colors --size 64x48 -o "$out/o.png") outs="o.png" ;;
        texture.model) cmd=(texture "$f" --images "$G/images.txt" --cameras "$G/view_cams.txt" -o "$out/o.ply")
                       outs="o.ply" ;;
        texture.list) cmd=(texture "$M" --images "$f" --cameras "$G/view_cams.txt" -o "$out/o.ply") outs="o.ply" ;;
        texture.image)  # the image second in a list beside a good one
            printf '%s\n%s\n' "$G/view.ppm" "$f" >"$tmp/images.txt"
            cmd=(texture "$M" --images "$tmp/images.txt" --cameras "$G/view_cams.txt" -o "$out/o.ply") outs="o.ply" ;;
        texture.cams) cmd=(texture "$M" --images "$G/images.txt" --cameras "$f" -o "$out/o.ply") outs="o.ply" ;;
        render.texmap)  # the texture of an OBJ's material
            printf 'newmtl m\nmap_Kd %s\n' "$f" >"$tmp/tex.mtl"
            cmd=(render "$tmp/tex.obj" --size 64x48 -o "$out/o.png") outs="o.png" ;;
        *) echo "unknown position $1" >&2; exit 2 ;;
    esac
}
points_positions="delaunay sibson.controls sibson.queries freeze.control align.points fit.control fit.points fit.truth
                  compare.a compare.b patches render.points"
mesh_positions="controls freeze.model align.model fit.model synth render.mesh texture.model"
declare -A kind_positions=(
    [geom]="$points_positions $mesh_positions"
    [mesh]="$mesh_positions"
    [binding]="deform.binding fit.binding"
    [disp]="deform.disp"
    [lm3]="align.lm3"
    [obs2d]="align.obs2d fit.obs2d"
    [obs2d_align]="align.obs2d"
    [cams]="align.cams fit.cams render.camera texture.cams"
    [pp]="align.ppmodel align.pptarget"
    [image]="texture.image render.texmap"
    [list]="texture.list"
    [colors]="render.colors"
)
# Every position but those of the mesh and point files, for the loops below.
side_positions="deform.binding deform.disp align.lm3 align.obs2d align.cams align.ppmodel align.pptarget fit.binding
                fit.obs2d fit.cams render.camera render.colors texture.list texture.image texture.cams render.texmap"

# Sanity: the good files work in every position (else the failures below would prove nothing).
for p in $points_positions $mesh_positions $side_positions; do
    case $p in
        delaunay | sibson.queries | align.points | fit.points | patches | render.points) good=$G/points.xyz ;;
        sibson.controls | freeze.control | fit.control) good=$G/control.obj ;;
        deform.binding | fit.binding) good=$G/model.bind ;;
        deform.disp) good=$G/disp.txt ;;
        align.lm3) good=$G/lm3.txt ;;
        align.obs2d | fit.obs2d) good=$G/obs2d.txt ;;
        align.cams | fit.cams | render.camera) good=$G/cams.txt ;;
        texture.cams) good=$G/view_cams.txt ;;
        texture.list) good=$G/images.txt ;;
        texture.image | render.texmap) good=$G/view16.pgm ;;
        render.colors) good=$G/model_colors.ply ;;
        align.ppmodel) good=$G/model.pp ;;
        align.pptarget) good=$G/target.pp ;;
        *) good=$G/model.obj ;;
    esac
    position "$p" "$good"
    reset_out
    cases=$((cases + 1))
    timeout 20 "$dffd" "${cmd[@]}" >"$tmp/stdout" 2>"$tmp/stderr" ||
        fail "the good files fail in position $p (regenerate the corpus? see tests/bad_input/README.md):" \
            "dffd ${cmd[*]}: $(head -c 300 "$tmp/stderr")"
done

# ---------------------------------------------------------------------------------------------
# A. and B.: the corpus in every position where its files are bad.
n_listed=0
while read -r file kind code pattern; do
    case $file in "" | \#*) continue ;; esac
    n_listed=$((n_listed + 1))
    path=$corpus/$file
    [ -f "$path" ] || { fail "cases.txt lists a missing file $file"; continue; }
    [ -n "${kind_positions[$kind]+x}" ] || { fail "cases.txt: unknown kind $kind for $file"; continue; }
    for p in ${kind_positions[$kind]}; do
        position "$p" "$path"
        want=$pattern
        # A texture map is not named in a list.
        [ "$p" != render.texmap ] || want=${want%% \\(image 2,*}
        # A build without libpng / libjpeg says so for any PNG / JPEG file (DFFD_TEST_PNG,
        # DFFD_TEST_JPEG from CMake: the build's configuration).
        if [ "${DFFD_TEST_PNG:-1}" = 0 ] && [[ $file == *.png ]]; then want='PNG input needs libpng \(this build has none'; fi
        if [ "${DFFD_TEST_JPEG:-1}" = 0 ] && [[ $file == *.jpg || $file == *.jpeg ]]; then
            want='JPEG input needs libjpeg \(this build has none'
        fi
        # A mesh position refuses an xyz file before reading it.
        if [[ " $mesh_positions " == *" $p "* && $file == *.xyz ]]; then want='a point file \(xyz\) has no faces'; fi
        expect_fail "$code" "$want" "$path" "$quiet" "$outs" -- "$dffd" "${cmd[@]}"
    done
done <"$corpus/cases.txt"
[ "$n_listed" -gt 100 ] || fail "cases.txt lists only $n_listed files"

# Special paths in every input position: a directory, a missing file, an empty name (not for
# an image, which is named in a list: an empty line there is skipped).
for p in $points_positions $mesh_positions $side_positions; do
    position "$p" "$tmp/adir"
    expect_fail 3 ': is a directory' "$tmp/adir" "$quiet" "$outs" -- "$dffd" "${cmd[@]}"
    position "$p" "$tmp/no_such_file.obj"
    expect_fail 3 ': cannot open: No such file or directory' "$tmp/no_such_file.obj" "$quiet" "$outs" -- \
        "$dffd" "${cmd[@]}"
    [ "$p" != texture.image ] && [ "$p" != render.texmap ] || continue
    position "$p" ""
    expect_fail 2 'empty' "" "$quiet" "" -- "$dffd" "${cmd[@]}"
done

# ---------------------------------------------------------------------------------------------
# Outputs: each output path of each command made unwritable in turn (an existing directory, a
# directory that does not exist, a path below a regular file, an empty name); the run must
# write none of its outputs. output_cmd NAME BAD sets cmd and outs (the outputs other than the
# bad one).
output_cmd() {
    local b=$2
    case $1 in
        delaunay) cmd=(delaunay "$P" -o "$b") outs="" ;;
        controls) cmd=(controls "$M" -n 20 -o "$b") outs="" ;;
        freeze) cmd=(freeze "$M" "$C" -o "$b") outs="" ;;
        deform) cmd=(deform "$G/model.bind" --displacements "$G/disp.txt" -o "$b") outs="" ;;
        align.o) cmd=(align "$M" --landmarks3d "$G/lm3.txt" -o "$b" --matrix "$out/m.txt") outs="m.txt" ;;
        align.matrix) cmd=(align "$M" --landmarks3d "$G/lm3.txt" -o "$out/o.obj" --matrix "$b") outs="o.obj" ;;
        fit.o) cmd=(fit "$M" "$C" "$P" -o "$b" --report "$out/r.json") outs="r.json" ;;
        fit.report) cmd=(fit "$M" "$C" "$P" -o "$out/o.obj" --report "$b") outs="o.obj" ;;
        synth.o) cmd=(synth "$M" -o "$b" --truth "$out/t.obj" --points 100) outs="t.obj" ;;
        synth.truth) cmd=(synth "$M" -o "$out/s.xyz" --truth "$b" --points 100) outs="s.xyz" ;;
        render) cmd=(render "$M" --size 64x48 -o "$b") outs="" ;;
        texture) cmd=(texture "$M" --images "$G/images.txt" --cameras "$G/view_cams.txt" -o "$b") outs="" ;;
    esac
}
for o in delaunay controls freeze deform align.o align.matrix fit.o fit.report synth.o synth.truth render texture; do
    case $o in
        delaunay | align.matrix | synth.o) ext=txt ;;
        freeze) ext=bind ;;
        fit.report) ext=json ;;
        render) ext=png ;;
        texture) ext=ply ;;
        *) ext=obj ;;
    esac
    output_cmd "$o" "$out/adir.$ext"
    expect_fail 7 ': is a directory' "$out/adir.$ext" quiet "$outs" -- "$dffd" "${cmd[@]}"
    output_cmd "$o" "$out/no/such/dir/x.$ext"
    expect_fail 7 "directory '$out/no/such/dir' does not exist" "$out/no/such/dir/x.$ext" quiet "$outs" -- \
        "$dffd" "${cmd[@]}"
    output_cmd "$o" "$M/x.$ext"
    expect_fail 7 "is not a directory" "$M/x.$ext" quiet "$outs" -- "$dffd" "${cmd[@]}"
    output_cmd "$o" ""
    expect_fail 2 'empty value' "" quiet "" -- "$dffd" "${cmd[@]}"
done
# An output that exists and is no regular file (a pipe here; /dev/null alike): the rename of the
# atomic write would replace it, so it is refused and must still be a pipe afterwards.
mkfifo "$tmp/pipe.obj"
for o in delaunay freeze deform align.o fit.o synth.truth; do
    output_cmd "$o" "$tmp/pipe.obj"
    expect_fail 7 'not a regular file' "$tmp/pipe.obj" quiet "$outs" -- "$dffd" "${cmd[@]}"
    if [ ! -p "$tmp/pipe.obj" ]; then
        fail "dffd ${cmd[*]} replaced the pipe"
        rm -f "$tmp/pipe.obj" && mkfifo "$tmp/pipe.obj"
    fi
done
# Two outputs naming one file; a mesh output without a mesh extension.
expect_fail 2 'name the same file' "$out/o.obj" quiet "" -- \
    "$dffd" align "$M" --landmarks3d "$G/lm3.txt" -o "$out/o.obj" --matrix "$out/o.obj"
expect_fail 2 'name the same file' "$out/o.obj" quiet "" -- \
    "$dffd" fit "$M" "$C" "$P" -o "$out/o.obj" --report "$out/o.obj"
expect_fail 2 'name the same file' "$out/s.obj" quiet "" -- \
    "$dffd" synth "$M" -o "$out/s.obj" --truth "$out/s.obj"
expect_fail 2 'must end in .obj or .ply' "$out/o.xyz" quiet "" -- \
    "$dffd" deform "$G/model.bind" --displacements "$G/disp.txt" -o "$out/o.xyz"
expect_fail 2 'must end in .obj or .ply' "$out/o.txt" quiet "" -- \
    "$dffd" fit "$M" "$C" "$P" -o "$out/o.txt"
expect_fail 2 'must end in .obj or .ply' "$out/t.xyz" quiet "s.xyz" -- \
    "$dffd" synth "$M" -o "$out/s.xyz" --truth "$out/t.xyz"
# Standard output that cannot be written.
for c in "delaunay $G/points.xyz" "sibson $G/control.obj $G/points.xyz" "compare $G/model.obj $G/model.off"; do
    cases=$((cases + 1))
    timeout 20 "$dffd" $c >/dev/full 2>"$tmp/stderr"
    got=$?
    [ "$got" = 7 ] && grep -q 'cannot write to standard output' "$tmp/stderr" ||
        fail "dffd $c >/dev/full: exit $got, $(head -c 200 "$tmp/stderr")"
done

# Write failures part way (a file-size limit: the write fails with EFBIG, as on a full disk):
# single outputs, and the second output of a run whose first is small, which must leave the
# first as it was.
# "${limited[@]}" KBYTES command...: the command under a file-size limit, SIGXFSZ ignored.
limited=(bash -c 'trap "" XFSZ; ulimit -f "$0" && exec "$@"')
expect_fail 7 'File too large' "$out/o.txt" quiet "o.txt" -- "${limited[@]}" 1 "$dffd" delaunay "$P" -o "$out/o.txt"
expect_fail 7 'File too large' "$out/o.bind" quiet "o.bind" -- \
    "${limited[@]}" 2 "$dffd" freeze "$M" "$C" -o "$out/o.bind"
expect_fail 7 'File too large' "$out/o.png" quiet "o.png" -- "${limited[@]}" 1 "$dffd" render "$M" -o "$out/o.png"
expect_fail 7 'File too large' "$out/o.ply" quiet "o.ply" -- \
    "${limited[@]}" 1 "$dffd" texture "$M" --images "$G/images.txt" --cameras "$G/view_cams.txt" -o "$out/o.ply"
# Twice each: one of the two runs starts with the first output present (expect_fail alternates).
for k in 1 2; do
    expect_fail 7 'File too large' "$out/t.obj" quiet "s.xyz t.obj" -- \
        "${limited[@]}" 1 "$dffd" synth "$M" -o "$out/s.xyz" --truth "$out/t.obj" --points 10
    expect_fail 7 'File too large' "$out/r.json" quiet "o.obj r.json" -- \
        "${limited[@]}" 4 "$dffd" fit "$M" "$C" "$P" -o "$out/o.obj" --report "$out/r.json" --iterations 30
done

# ---------------------------------------------------------------------------------------------
# Finite outputs: every number in a text output is a number (no nan, no inf); a binding and a
# binary PLY are read back, which refuses non-finite values.
finite() {
    local f=$1
    case $f in
        *.obj) awk '/^v / { for (i = 2; i <= 4; ++i) if ($i !~ /^-?[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?$/) bad = 1 }
                    END { exit bad }' "$f" ;;
        *.txt | *.xyz) awk '!/^#/ { for (i = 1; i <= NF; ++i)
                                        if ($i !~ /^-?[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?$/) bad = 1 }
                           END { exit bad }' "$f" ;;
        *.json) ! grep -Eiq '": *-?(nan|inf)' "$f" ;;
        *.ply) "$dffd" compare "$f" "$f" >/dev/null 2>&1 ;;
        *.png) [ "$(head -c 8 "$f" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] ;;
        *.bind)
            : >"$tmp/none.txt"
            "$dffd" deform "$f" --displacements "$tmp/none.txt" -o "$tmp/check.obj" 2>/dev/null &&
                finite "$tmp/check.obj"
            ;;
        *) return 1 ;;
    esac
}

# expect_ok PATTERN OUTPUTS -- command...: exit 0, stderr matching PATTERN (a documented note, or
# ""), every output written and finite.
expect_ok() {
    local pattern=$1 outputs=$2
    shift 3
    cases=$((cases + 1))
    reset_out
    timeout 20 "$@" >"$tmp/stdout" 2>"$tmp/stderr"
    local got=$? err f
    err=$(<"$tmp/stderr")
    local what="$* (exit $got, stderr: ${err:0:300})"
    [ "$got" = 0 ] || { fail "exit $got, expected 0: $what"; return; }
    [ -z "$pattern" ] || [[ $err =~ $pattern ]] || fail "stderr lacks /$pattern/: $what"
    for f in $outputs; do
        [ -s "$out/$f" ] || { fail "no output $f: $what"; continue; }
        finite "$out/$f" || fail "output $f has a non-finite number: $what"
    done
    grep -Eiq '(^|[ =])-?(nan|inf)' "$tmp/stdout" && fail "standard output has a non-finite number: $what"
    return 0
}

# ---------------------------------------------------------------------------------------------
# Accepted: the CRLF, BOM and BOM + CRLF variants of each text format give the bytes of the
# plain file's run.
accept_cmd() {  # accept_cmd BASE FILE: sets cmd and outs
    local f=$2
    case $1 in
        model.obj | model.off | model_ascii.ply) cmd=(freeze "$f" "$C" -o "$out/o.bind") outs="o.bind" ;;
        points.xyz) cmd=(delaunay "$f" -o "$out/o.txt") outs="o.txt" ;;
        disp.txt) cmd=(deform "$G/model.bind" --displacements "$f" -o "$out/o.obj") outs="o.obj" ;;
        lm3.txt) cmd=(align "$M" --landmarks3d "$f" -o "$out/o.obj" --matrix "$out/m.txt") outs="o.obj m.txt" ;;
        obs2d.txt) cmd=(fit "$M" "$C" "$P" --observations2d "$f" --cameras "$G/cams.txt"
                        -o "$out/o.obj") outs="o.obj" ;;
        cams.txt) cmd=(align "$M" --landmarks2d "$G/obs2d.txt" --cameras "$f" -o "$out/o.obj") outs="o.obj" ;;
        model.pp) cmd=(align "$M" --pp-model "$f" --pp-target "$G/target.pp" -o "$out/o.obj") outs="o.obj" ;;
        target.pp) cmd=(align "$M" --pp-model "$G/model.pp" --pp-target "$f" -o "$out/o.obj") outs="o.obj" ;;
        images.txt) cmd=(texture "$M" --images "$f" --cameras "$G/view_cams.txt" -o "$out/o.ply") outs="o.ply" ;;
    esac
}
n_accept=0
for f in "$corpus"/accept/*; do
    name=${f##*/}
    ext=.${name##*.}
    stem=${name%.*}
    base=${stem%_bom_crlf}
    base=${base%_crlf}
    base=${base%_bom}$ext
    accept_cmd "$base" "$G/$base"
    reset_out
    "$dffd" "${cmd[@]}" >/dev/null 2>&1 || fail "plain $base: dffd ${cmd[*]}"
    mkdir -p "$tmp/plain"
    for o in $outs; do cp "$out/$o" "$tmp/plain/$o"; done
    accept_cmd "$base" "$f"
    expect_ok "" "$outs" -- "$dffd" "${cmd[@]}"
    for o in $outs; do
        cmp -s "$out/$o" "$tmp/plain/$o" || fail "$name: $o differs from the plain file's: dffd ${cmd[*]}"
    done
    n_accept=$((n_accept + 1))
done
[ "$n_accept" = 33 ] || fail "expected 33 accepted variants, found $n_accept"

# The colour files are bad only for --colors: as meshes they are good.
while read -r file kind code pattern; do
    case $file in "" | \#*) continue ;; esac
    [ "$kind" = colors ] || continue
    expect_ok '' "o.png" -- "$dffd" render "$corpus/$file" --size 64x48 -o "$out/o.png"
done <"$corpus/cases.txt"

# ---------------------------------------------------------------------------------------------
# C. Degenerate geometry: the documented error, or the documented fallback with finite outputs.
for c in coplanar collinear identical three; do
    expect_fail 5 'degenerate input \(fewer than 4 affinely independent points\)' "$X/$c.xyz" quiet "o.txt" -- \
        "$dffd" delaunay "$X/$c.xyz" -o "$out/o.txt"
    expect_fail 5 'degenerate input \(fewer than 4 affinely independent control points\)' "$X/$c.xyz" quiet "" -- \
        "$dffd" sibson "$X/$c.xyz" "$P"
    # Without the corners the controls must span a volume; with them (the default) any
    # controls do: the corners alone span the box.
    want='the control points span no volume'
    [ $c != three ] || want='3 control points: without the corners at least 4'
    expect_fail 5 "$want" "$X/$c.xyz" quiet "o.bind" -- "$dffd" freeze "$M" "$X/$c.xyz" --no-corners -o "$out/o.bind"
    if [ $c = identical ]; then want='5 duplicate control points get no weight'; else want=''; fi
    expect_ok "$want" "o.bind" -- "$dffd" freeze "$M" "$X/$c.xyz" -o "$out/o.bind"
    expect_ok 'no triangles: no stiffness regulariser' "o.obj" -- "$dffd" fit "$M" "$X/$c.xyz" "$P" -o "$out/o.obj"
done
expect_fail 5 'vertex 0 is outside the control points. convex hull' "$M" quiet "o.bind" -- \
    "$dffd" freeze "$M" "$X/control_small.obj" --no-corners -o "$out/o.bind"
# Zero-area control facets: skipped by the regulariser (said so), or all of them: an error.
expect_ok '1 zero-area control facets skipped by the regulariser \(the first: 19\)' "o.obj r.json" -- \
    "$dffd" fit "$M" "$X/control_repeated.obj" "$P" -o "$out/o.obj" --report "$out/r.json"
expect_ok '1 zero-area control facets skipped by the regulariser \(the first: 20\)' "o.obj" -- \
    "$dffd" fit "$M" "$X/control_collinear.obj" "$P" -o "$out/o.obj"
expect_fail 5 'every one of its 3 triangles has zero area' "$X/control_all_degenerate.obj" quiet "o.obj r.json" -- \
    "$dffd" fit "$M" "$X/control_all_degenerate.obj" "$P" -o "$out/o.obj" --report "$out/r.json"
expect_ok '' "o.bind" -- "$dffd" freeze "$M" "$X/control_all_degenerate.obj" -o "$out/o.bind"
# Observations all at one point: the fit runs (robust weights of equal distances); ICP and
# Delaunay cannot.
expect_ok '' "o.obj r.json" -- "$dffd" fit "$M" "$C" "$X/one_point.xyz" -o "$out/o.obj" --report "$out/r.json"
expect_ok '' "o.obj" -- "$dffd" fit "$M" "$C" "$X/one_point.xyz" -o "$out/o.obj" --lambda 0 --weights none
expect_fail 5 'degenerate input: fewer than 3 points' "$X/one_point.xyz" quiet "o.obj" -- \
    "$dffd" align "$M" --points "$X/one_point.xyz" -o "$out/o.obj"
expect_fail 5 'degenerate landmarks' "$X/lm3_same_target.txt" quiet "o.obj m.txt" -- \
    "$dffd" align "$M" --landmarks3d "$X/lm3_same_target.txt" -o "$out/o.obj" --matrix "$out/m.txt"
expect_ok '' "o.obj m.txt" -- "$dffd" align "$M" --landmarks2d "$X/obs2d_same_pixel.txt" --cameras "$G/cams.txt" \
    -o "$out/o.obj" --matrix "$out/m.txt"
expect_ok '' "o.obj" -- "$dffd" fit "$M" "$C" "$P" --observations2d "$X/obs2d_same_pixel.txt" \
    --cameras "$G/cams.txt" -o "$out/o.obj"
expect_fail 5 "a camera has the model's centre behind it" "$X/cams_behind.txt" quiet "o.obj" -- \
    "$dffd" fit "$M" "$C" "$P" --observations2d "$G/obs2d.txt" --cameras "$X/cams_behind.txt" \
    -o "$out/o.obj"
# A model with every vertex at one place.
pm=$X/point_model.obj
expect_fail 5 'every vertex is at the same place \(the model has no size\)' "$pm" quiet "o.obj" -- \
    "$dffd" fit "$pm" "$C" "$P" -o "$out/o.obj"
expect_fail 5 'every vertex is at the same place \(the model has no size\)' "$pm" quiet "s.xyz t.obj" -- \
    "$dffd" synth "$pm" -o "$out/s.xyz" --truth "$out/t.obj"
expect_fail 5 'every vertex and control point is at the same place' "$pm" quiet "o.bind" -- \
    "$dffd" freeze "$pm" "$pm" -o "$out/o.bind"
expect_fail 5 'degenerate input' "$P" quiet "o.obj" -- "$dffd" align "$pm" --points "$P" -o "$out/o.obj"
expect_ok '' "o.bind" -- "$dffd" freeze "$pm" "$C" -o "$out/o.bind"
expect_ok 'stopped at 6 vertices, not 4: no legal collapse left' "o.obj" -- "$dffd" controls "$pm" -n 4 -o "$out/o.obj"
expect_ok '' "" -- "$dffd" compare "$pm" "$pm"
# A model of zero area (every triangle collinear), and a flat one.
za=$X/zero_area_model.obj
expect_fail 5 'every triangle has zero area' "$za" quiet "s.xyz t.obj" -- \
    "$dffd" synth "$za" -o "$out/s.xyz" --truth "$out/t.obj"
expect_fail 5 'degenerate input' "$P" quiet "o.obj" -- "$dffd" align "$za" --points "$P" -o "$out/o.obj"
expect_ok '' "o.obj" -- "$dffd" fit "$za" "$C" "$P" -o "$out/o.obj"
expect_ok '' "o.bind" -- "$dffd" freeze "$za" "$za" -o "$out/o.bind"
expect_ok 'no legal collapse left' "o.obj" -- "$dffd" controls "$za" -n 4 -o "$out/o.obj"
expect_ok '' "" -- "$dffd" compare "$za" "$za"
fm=$X/flat_model.obj
expect_ok '' "o.bind" -- "$dffd" freeze "$fm" "$fm" -o "$out/o.bind"
expect_ok '' "o.obj" -- "$dffd" fit "$fm" "$C" "$P" -o "$out/o.obj"
expect_ok '' "s.xyz t.obj" -- "$dffd" synth "$fm" -o "$out/s.xyz" --truth "$out/t.obj" --points 200
expect_ok '' "o.obj" -- "$dffd" controls "$fm" -n 4 -o "$out/o.obj"
# Models too small to simplify.
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' >"$tmp/triangle.obj"
expect_fail 3 'only 3 vertices in its triangles, too few to simplify' "$tmp/triangle.obj" quiet "o.obj" -- \
    "$dffd" controls "$tmp/triangle.obj" -n 4 -o "$out/o.obj"
# Coordinates beyond what the closest-point queries take (1e64): refused with the vertex.
awk '/^v / { printf "v %.17g %.17g %.17g\n", $2 * 1e70, $3 * 1e70, $4 * 1e70; next } { print }' "$M" >"$tmp/huge.obj"
expect_fail 3 'vertex 0 has the coordinate .* beyond the supported range' "$tmp/huge.obj" quiet "o.obj" -- \
    "$dffd" fit "$tmp/huge.obj" "$C" "$P" -o "$out/o.obj"
expect_fail 3 'beyond the supported range' "$tmp/huge.obj" quiet "o.obj" -- \
    "$dffd" align "$tmp/huge.obj" --points "$P" -o "$out/o.obj"
expect_fail 3 'beyond the supported range' "$tmp/huge.obj" quiet "" -- "$dffd" compare "$tmp/huge.obj" "$tmp/huge.obj"

# Capacity (exit 4): more control points than the fit takes (DFFD_FIT_MAX_CONTROLS, 2^20, with the
# 8 corners).
awk 'BEGIN { for (i = 0; i < 1048569; ++i) printf "%.6f %.6f %.6f\n", sin(i), cos(1.3 * i), sin(0.7 * i + 1) }' >"$tmp/many.xyz"
expect_fail 4 '1048569 control points, the fit takes at most 1048568' "$tmp/many.xyz" quiet "o.obj" -- \
    "$dffd" fit "$M" "$tmp/many.xyz" "$P" -o "$out/o.obj"
# Numeric failure (exit 6): coordinates so large that the Sibson volumes overflow.
awk '/^v / { printf "v %.17g %.17g %.17g\n", $2 * 1e100, $3 * 1e100, $4 * 1e100; next } { print }' "$M" >"$tmp/vast.obj"
awk '/^v / { printf "v %.17g %.17g %.17g\n", $2 * 1e100, $3 * 1e100, $4 * 1e100; next } { print }' "$C" >"$tmp/vastc.obj"
expect_fail 6 'Sibson coordinates are not finite' "$tmp/vast.obj" quiet "o.bind" -- \
    "$dffd" freeze "$tmp/vast.obj" "$tmp/vastc.obj" -o "$out/o.bind"
expect_fail 6 'numeric failure' "$tmp/vastc.obj" quiet "" -- "$dffd" sibson "$tmp/vastc.obj" "$P"

echo "bad_input: $cases runs in $((SECONDS - start)) s"
if [ "$fails" = 0 ]; then echo "bad_input: all checks passed"; else echo "bad_input: $fails checks failed"; exit 1; fi
