#!/usr/bin/env bash
# The fit report's JSON schema (docs/fit_report.schema.json) against real reports and against
# reports that break it (issue 15, part 7): reports of a two-level fit with --truth, a one-level
# fit without robust weights and one with 3D landmarks must validate (tests/json_schema.py, the
# schema subset's validator); each of a dozen changed reports (a key missing, one too many, a
# wrong type, a string outside its enum, a negative count, a wrong format, a level beyond 4, an
# empty levels list, an integer given as 1.5) must be rejected, naming the place. The --json
# objects of the commands must parse as JSON. Argument: the dffd binary.
set -uo pipefail
dffd=$(realpath "$1")
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
schema=$root/docs/fit_report.schema.json
validate=$root/tests/json_schema.py
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
cd "$tmp" || exit 1
cp "$root/data/head_cgal.obj" head.obj

"$dffd" synth head.obj -o scan.xyz --truth truth.obj --points 3000 --seed 11 --no-misalign 2>/dev/null || fail synth
"$dffd" controls head.obj -n 50 -o c.obj 2>/dev/null || fail controls
awk '/^v / { k++; if (k % 300 == 1) printf "%d %s %s %s\n", k - 1, $2 + 0.01, $3, $4 }' head.obj >lm.txt
"$dffd" fit head.obj c.obj scan.xyz -o a.obj --report a.json --truth truth.obj --threads 1 2>/dev/null || fail "fit a"
"$dffd" fit head.obj c.obj scan.xyz -o b.obj --report b.json --levels 1 --weights none --iterations 4 2>/dev/null ||
    fail "fit b"
"$dffd" fit head.obj c.obj scan.xyz -o c2.obj --report c.json --landmarks lm.txt --levels 1 2>/dev/null || fail "fit c"
python3 "$validate" "$schema" a.json b.json c.json || fail "real reports do not validate"
grep -q '"truth"' a.json && grep -q '"level": 2' a.json || fail "report a lacks the truth or the second level"

# Reports that break the schema, each from a.json.
python3 - a.json <<'PYEOF' || fail "making the broken reports"
import json, sys
base = json.load(open(sys.argv[1]))
cases = {
    "missing_final": lambda d: d.pop("final"),
    "extra_key": lambda d: d.__setitem__("surprise", 1),
    "vertices_string": lambda d: d.__setitem__("vertices", "1487"),
    "vertices_fraction": lambda d: d.__setitem__("vertices", 1487.5),
    "weights_enum": lambda d: d.__setitem__("weights", "huber"),
    "format_const": lambda d: d.__setitem__("format", "dffd fit report 1"),
    "negative_observations": lambda d: d.__setitem__("observations", -1),
    "level_beyond_4": lambda d: d["levels"][0].__setitem__("level", 5),
    "levels_empty": lambda d: d.__setitem__("levels", []),
    "termination_enum": lambda d: d["iterations"][0].__setitem__("termination", "converged"),
    "iteration_missing_cost": lambda d: d["iterations"][1].pop("cost_after"),
    "final_extra": lambda d: d["final"].__setitem__("median", 0.1),
    "truth_negative": lambda d: d["truth"].__setitem__("rms_after", -0.5),
    "bool_as_number": lambda d: d.__setitem__("lambda", True),
}
for name, change in cases.items():
    d = json.loads(json.dumps(base))
    change(d)
    json.dump(d, open("bad_%s.json" % name, "w"))
PYEOF
n=0
for f in bad_*.json; do
    n=$((n + 1))
    out=$(python3 "$validate" "$schema" "$f")
    [ $? = 1 ] && [ -n "$out" ] || fail "$f was accepted"
done
[ "$n" = 14 ] || fail "$n broken reports, 14 expected"
{ python3 "$validate" "$schema" bad_vertices_fraction.json || true; } | grep -q '/vertices: 1487.5 is not of type integer' ||
    fail "the fraction's message"
{ python3 "$validate" "$schema" bad_termination_enum.json || true; } | grep -q '/iterations/0/termination' || fail "the enum's place"
# The validator refuses a schema keyword it does not implement rather than ignore it.
python3 -c "import json; s = json.load(open('$schema')); s['properties']['vertices']['multipleOf'] = 2; json.dump(s, open('odd.json', 'w'))"
python3 "$validate" odd.json a.json >/dev/null 2>&1 && fail "an unknown schema keyword was ignored"

# --json: one JSON object on standard output per command.
json_ok() { python3 -c "import json, sys; d = json.loads(sys.stdin.read()); assert d['command'] == sys.argv[1], d" "$1"; }
"$dffd" fit head.obj c.obj scan.xyz -o j.obj --levels 1 --json 2>/dev/null | json_ok fit || fail "fit --json"
"$dffd" align head.obj --points scan.xyz -o j.obj --json 2>/dev/null | json_ok align || fail "align --json"
"$dffd" controls head.obj -n 30 -o j.obj --json 2>/dev/null | json_ok controls || fail "controls --json"
"$dffd" freeze head.obj c.obj -o j.bind --json 2>/dev/null | json_ok freeze || fail "freeze --json"
"$dffd" compare a.obj truth.obj --json | json_ok compare || fail "compare --json"
"$dffd" synth head.obj -o j.xyz --truth j_t.obj --points 500 --json 2>/dev/null | json_ok synth || fail "synth --json"
"$dffd" delaunay scan.xyz -o j.txt --json 2>/dev/null | json_ok delaunay || fail "delaunay --json"
"$dffd" sibson c.obj head.obj --json 2>&1 >/dev/null | json_ok sibson || fail "sibson --json (on stderr)"
"$dffd" patches scan.xyz -o j_p.xyz --cell 2 --min-points 8 --json 2>/dev/null | json_ok patches || fail "patches --json"
"$dffd" render head.obj -o j.png --json 2>/dev/null | json_ok render || fail "render --json"
v=$("$dffd" fit head.obj c.obj scan.xyz -o j.obj --levels 1 --json 2>/dev/null |
    python3 -c "import json, sys; d = json.loads(sys.stdin.read()); print(d['vertices'], d['weights'], type(d['fit_s']).__name__)")
[ "$v" = "1487 robust float" ] || fail "fit --json: vertices, weights, fit_s: $v"

if [ "$fails" != 0 ]; then
    echo "report_schema_test: $fails failure(s) (KEEP=1 keeps $tmp)"
    exit 1
fi
echo "report_schema_test: all checks passed"
