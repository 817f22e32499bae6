#!/usr/bin/env bash
# dffd: one entry point for users and CI.
#
#   tools/run.sh demo           build, then run the main job on the bundled data
#   tools/run.sh test           build (warnings as errors), run the whole suite, then the suite
#                               again under AddressSanitizer + UndefinedBehaviorSanitizer
#   tools/run.sh bench [--quick] [--only NAMES] [--no-peers] [--out DIR]
#                               build, run the benchmarks: one CSV per experiment, SVG plots and
#                               summary.md in bench/results/ (--quick: a subset in bench/results/quick/)
#
# On a fresh Debian 12 machine, as root, it installs what is missing first (apt-get update once,
# then the packages). Without root it names the packages to install and stops.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

mode=${1:-}
shift || true
jobs=$(nproc 2>/dev/null || echo 2)

usage() {
    echo "usage: tools/run.sh demo | test | bench [--quick] [--only NAMES] [--no-peers] [--out DIR]" >&2
    exit 2
}

# --- packages -------------------------------------------------------------------------------
base_pkgs=(cmake make g++ libeigen3-dev libnanoflann-dev doctest-dev)
peer_pkgs=(libcgal-dev libceres-dev)  # bench only, optional

missing_pkgs() {
    local p out=()
    for p in "$@"; do
        if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
            out+=("$p")
        fi
    done
    echo "${out[@]:-}"
}

apt_updated=0
apt_install() {
    if [ "$apt_updated" = 0 ]; then
        echo "run.sh: apt-get update" >&2
        DEBIAN_FRONTEND=noninteractive apt-get update -qq
        apt_updated=1
    fi
    echo "run.sh: apt-get install $*" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@"
}

ensure_packages() {
    command -v dpkg-query >/dev/null 2>&1 || return 0  # not Debian: trust the environment
    local missing
    missing=$(missing_pkgs "${base_pkgs[@]}")
    if [ -n "$missing" ]; then
        if [ "$(id -u)" = 0 ]; then
            # shellcheck disable=SC2086
            apt_install $missing
        else
            echo "run.sh: missing Debian packages: $missing" >&2
            echo "run.sh: install them as root: apt-get install $missing" >&2
            exit 1
        fi
    fi
}

ensure_peers() {
    command -v dpkg-query >/dev/null 2>&1 || return 0
    local missing
    missing=$(missing_pkgs "${peer_pkgs[@]}")
    [ -n "$missing" ] || return 0
    if [ "$(id -u)" = 0 ]; then
        # shellcheck disable=SC2086
        apt_install $missing || echo "run.sh: could not install $missing; the peers are skipped" >&2
    else
        echo "run.sh: peers not installed ($missing): their comparisons are skipped" >&2
    fi
}

# --- build ----------------------------------------------------------------------------------
configure_build() {  # dir, extra cmake args...
    local dir=$1
    shift
    cmake -S "$root" -B "$root/$dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
    cmake --build "$root/$dir" -j "$jobs"
}

case "$mode" in
    demo)
        ensure_packages
        configure_build build
        exec bash "$root/tools/demo.sh" "$root/build/dffd" "$@"
        ;;
    test)
        ensure_packages
        configure_build build -DDFFD_WERROR=ON
        (cd "$root/build" && ctest --output-on-failure -j "$jobs")
        echo "run.sh: the suite again under ASan + UBSan" >&2
        configure_build build-asan -DDFFD_WERROR=ON -DDFFD_SANITIZE=ON -DDFFD_BUILD_BENCH=OFF \
            -DCMAKE_BUILD_TYPE=RelWithDebInfo
        (cd "$root/build-asan" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
            ctest --output-on-failure -j "$jobs" -LE no_sanitize)
        ;;
    bench)
        ensure_packages
        ensure_peers
        configure_build build
        exec bash "$root/bench/run_bench.sh" "$root/build" "$@"
        ;;
    *)
        usage
        ;;
esac
