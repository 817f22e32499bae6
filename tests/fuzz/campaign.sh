#!/usr/bin/env bash
# One fuzzing campaign of one target (tests/fuzz/README.md), as the kept corpus's runs were made:
#
#     tests/fuzz/campaign.sh TARGET SECONDS [BUILD_DIR] [-- extra libFuzzer flags]
#
# Runs BUILD_DIR/tests/fuzz/fuzz_TARGET (default BUILD_DIR: build-fuzz, a -DDFFD_FUZZ=ON build)
# for SECONDS under nice, one job and one worker, from the kept corpus tests/fuzz/corpus/TARGET
# (read-only: new inputs go to a scratch directory), then merges what adds coverage into the kept
# corpus (-merge=1) and writes tests/fuzz/logs/TARGET.txt: the date, the commit, the seconds,
# executions and exec/s, libFuzzer's last cov / ft line, the corpus before and after, and the
# findings (crash-*, leak-*, timeout-*, oom-* files, kept in the scratch directory, whose path
# the summary names). A finding stops the run: fix it, add it as corpus/TARGET/regress_*, rerun.
set -euo pipefail
target=$1
seconds=$2
shift 2
build=build-fuzz
if [ $# -gt 0 ] && [ "$1" != "--" ]; then
    build=$1
    shift
fi
[ $# -gt 0 ] && [ "$1" = "--" ] && shift
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$root"
fuzzer=$build/tests/fuzz/fuzz_$target
corpus=tests/fuzz/corpus/$target
[ -x "$fuzzer" ] || { echo "no $fuzzer (configure with -DDFFD_FUZZ=ON and build fuzz_$target)" >&2; exit 2; }
[ -d "$corpus" ] || { echo "no corpus $corpus" >&2; exit 2; }
max_len=16384
[ "$target" = geometry ] && max_len=3100
work=$(mktemp -d "${TMPDIR:-/tmp}/dffd_campaign_${target}_XXXXXX")
mkdir -p "$work/new" tests/fuzz/logs
count() { find "$1" -maxdepth 1 -type f | wc -l; }
bytes() { find "$1" -maxdepth 1 -type f -printf '%s\n' | awk '{ s += $1 } END { print s + 0 }'; }
before_files=$(count "$corpus")
before_bytes=$(bytes "$corpus")
start=$(date -u +%Y-%m-%dT%H:%M:%SZ)
t0=$SECONDS
set +e
(cd "$work" && nice -n 10 "$root/$fuzzer" -max_total_time="$seconds" -max_len=$max_len -timeout=10 \
    -rss_limit_mb=2048 -jobs=1 -workers=1 -print_final_stats=1 -artifact_prefix="$work/" "$@" \
    "$work/new" "$root/$corpus" >"$work/driver.log" 2>&1)
rc=$?
set -e
elapsed=$((SECONDS - t0))
log=$work/fuzz-0.log
[ -f "$log" ] || log=$work/driver.log
last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
execs=$(grep -E '^stat::number_of_executed_units' "$log" | tail -1 | awk '{ print $2 }' || true)
rate=$(grep -E '^stat::average_exec_per_sec' "$log" | tail -1 | awk '{ print $2 }' || true)
findings=$(find "$work" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
    -o -name 'oom-*' -o -name 'slow-unit-*' \) -printf '%f\n' | sort)
new_files=$(count "$work/new")
# Merge what adds coverage into the kept corpus.
nice -n 10 "$fuzzer" -merge=1 -max_len=$max_len -timeout=10 -rss_limit_mb=2048 "$@" "$corpus" "$work/new" \
    >"$work/merge.log" 2>&1 || { echo "merge failed, see $work/merge.log" >&2; exit 1; }
after_files=$(count "$corpus")
after_bytes=$(bytes "$corpus")
{
    echo "target: fuzz_$target"
    echo "date: $start"
    dirty=$(git diff --name-only HEAD -- src include platform tests/fuzz tests/*.h tests/*.cpp | tr '\n' ' ')
    echo "commit: $(git rev-parse --short HEAD)${dirty:+ (uncommitted when the run ended: $dirty)}"
    echo "build: $build (clang $(clang --version | head -1 | sed 's/.*version \([0-9.]*\).*/\1/'), ASan + UBSan, libFuzzer)"
    echo "flags: -max_total_time=$seconds -max_len=$max_len -timeout=10 -rss_limit_mb=2048 -jobs=1 -workers=1 $*"
    echo "seconds: $elapsed (wall clock, nice 10, on a 2-core machine shared with other work)"
    echo "executions: ${execs:-?}"
    echo "exec/s: ${rate:-?}"
    echo "last stats line: ${last:-?}"
    echo "corpus before: $before_files files, $before_bytes bytes"
    echo "new inputs written during the run: $new_files"
    echo "corpus after -merge=1: $after_files files, $after_bytes bytes"
    echo "libFuzzer exit: $rc"
    if [ -n "$findings" ]; then
        echo "findings: $(echo "$findings" | wc -l) (in $work)"
        echo "$findings" | sed 's/^/  /'
    else
        echo "findings: none"
    fi
} >"tests/fuzz/logs/$target.txt"
cat "tests/fuzz/logs/$target.txt"
echo "scratch: $work"
