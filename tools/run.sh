#!/usr/bin/env bash
# dffd: one entry point for users and CI.
#
#   tools/run.sh demo           build, then run the main job on the bundled data
#   tools/run.sh test           build (warnings as errors, the Python module on), run the whole
#                               suite (the pytest suite included), a library-only build installed
#                               and consumed (find_package, pkg-config), then the suite again under
#                               AddressSanitizer + UndefinedBehaviorSanitizer
#   tools/run.sh bench [--quick] [--only NAMES] [--no-peers] [--out DIR]
#                               build, run the benchmarks: one CSV per experiment, SVG plots and
#                               summary.md in bench/results/ (--quick: a subset in bench/results/quick/)
#   tools/run.sh cross aarch64|armhf
#                               static cross build (cmake/toolchain-*.cmake) in build-cross-ARCH, the
#                               whole suite under qemu-user, then tools/cross_compare.sh: the CLI's
#                               outputs there and from an x86-64 build (build-cross-host) must hash
#                               the same
#   tools/run.sh figures        build, then write bench/results/readme_figures.txt: the README's
#                               figures that are not benchmarks (tools/readme_figures.sh)
#   tools/run.sh profile        build, then write bench/results/profile.txt: where the time of the
#                               fit, the closest-point passes, Delaunay and the freeze goes, by
#                               function (bench/profile.sh, perf from linux-perf)
#   tools/run.sh baremetal      the core for a Cortex-M7 with a double FPU (arm-none-eabi, newlib
#                               nano), its example run under qemu-system-arm (MPS2-AN500): the
#                               same output as the x86-64 build's (tools/baremetal.sh)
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
    echo "usage: tools/run.sh demo | test | bench [--quick] [--only NAMES] [--no-peers] [--out DIR] |" \
        "figures | profile | cross aarch64|armhf | baremetal" >&2
    exit 2
}

# --- packages -------------------------------------------------------------------------------
base_pkgs=(cmake make g++ libeigen3-dev libnanoflann-dev doctest-dev pkg-config libpng-dev libjpeg-dev
           python3-dev python3-numpy python3-pytest pybind11-dev)  # PNG, JPEG: image input; the last four: the Python module
peer_pkgs=(libcgal-dev libceres-dev libembree-dev)  # bench only, optional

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

ensure_packages() {  # [extra packages...]
    command -v dpkg-query >/dev/null 2>&1 || return 0  # not Debian: trust the environment
    local missing
    missing=$(missing_pkgs "${base_pkgs[@]}" "$@")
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
# The Python module is built for Debian's interpreter (the one python3-numpy and pybind11-dev
# serve), not for another python3 that may come first on the PATH (pyenv, a venv).
py_args=(-DDFFD_PYTHON=ON)
if [ -x /usr/bin/python3 ]; then
    py_args+=(-DPython3_EXECUTABLE=/usr/bin/python3)
fi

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
        configure_build build -DDFFD_WERROR=ON "${py_args[@]}"
        (cd "$root/build" && ctest --output-on-failure -j "$jobs")
        # The library alone, as a user building it for another project: no tests, benchmarks, CLI
        # or Python, and doctest, pybind11 and Python not even looked for (nanoflann is looked for
        # only by the tests and benchmarks: checked below). Installed, then consumed through
        # find_package and through pkg-config.
        echo "run.sh: the library-only build (needs only Eigen), installed and consumed" >&2
        configure_build build-lib -DDFFD_WERROR=ON -DDFFD_BUILD_TESTS=OFF -DDFFD_BUILD_BENCH=OFF \
            -DDFFD_BUILD_CLI=OFF -DDFFD_PYTHON=OFF -DCMAKE_DISABLE_FIND_PACKAGE_doctest=ON \
            -DCMAKE_DISABLE_FIND_PACKAGE_Python3=ON -DCMAKE_DISABLE_FIND_PACKAGE_pybind11=ON
        if grep -q '^DFFD_NANOFLANN_DIR' "$root/build-lib/CMakeCache.txt"; then
            echo "run.sh: the library-only build looked for nanoflann" >&2
            exit 1
        fi
        bash "$root/tests/consumer_test.sh" "$root/build-lib" "$root"
        bash "$root/tests/pkgconfig_test.sh" "$root/build-lib" "$root"
        echo "run.sh: the suite again under ASan + UBSan" >&2
        # Without the Python module: an ASan-built extension does not load into a plain python3.
        configure_build build-asan -DDFFD_WERROR=ON -DDFFD_SANITIZE=ON -DDFFD_BUILD_BENCH=OFF \
            -DDFFD_PYTHON=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
        (cd "$root/build-asan" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
            ctest --output-on-failure -j "$jobs" -LE no_sanitize)
        ;;
    figures)
        ensure_packages
        configure_build build
        mkdir -p "$root/bench/results"
        bash "$root/tools/readme_figures.sh" "$root/build" >"$root/bench/results/readme_figures.txt.tmp"
        mv "$root/bench/results/readme_figures.txt.tmp" "$root/bench/results/readme_figures.txt"
        cat "$root/bench/results/readme_figures.txt"
        ;;
    profile)
        ensure_packages linux-perf  # perf
        configure_build build
        mkdir -p "$root/bench/results"
        exec bash "$root/bench/profile.sh" "$root/build" --out "$root/bench/results/profile.txt"
        ;;
    bench)
        ensure_packages
        ensure_peers
        configure_build build "${py_args[@]}"
        exec bash "$root/bench/run_bench.sh" "$root/build" "$@"
        ;;
    cross)
        # The target's compiler and C/C++ libraries come with Debian's cross g++; Eigen, nanoflann
        # and doctest are header-only and taken from the build machine (base_pkgs).
        arch=${1:-}
        # Left out of the suite there: host_only, tests of the build machine's tools; on armhf,
        # long_double_reference, whose reference needs a long double wider than double.
        case "$arch" in
            aarch64) triple=aarch64-linux-gnu exclude=host_only ;;
            armhf) triple=arm-linux-gnueabihf exclude='host_only|long_double_reference' ;;
            *) usage ;;
        esac
        ensure_packages "g++-$triple" qemu-user-static
        [ "$(uname -m)" = x86_64 ] || echo "run.sh: the reference build is this machine's ($(uname -m))" >&2
        configure_build "build-cross-$arch" -DCMAKE_TOOLCHAIN_FILE="$root/cmake/toolchain-$triple.cmake" \
            -DDFFD_WERROR=ON -DDFFD_BUILD_BENCH=OFF -DDFFD_PYTHON=OFF
        echo "run.sh: the suite under qemu, without the tests labelled $exclude" >&2
        (cd "$root/build-cross-$arch" && ctest --output-on-failure -j "$jobs" -LE "$exclude")
        # The reference: the same CLI built for this machine (no tests, no benchmarks).
        cmake -S "$root" -B "$root/build-cross-host" -DCMAKE_BUILD_TYPE=Release -DDFFD_BUILD_BENCH=OFF \
            -DDFFD_BUILD_TESTS=OFF -DDFFD_PYTHON=OFF >/dev/null
        cmake --build "$root/build-cross-host" -j "$jobs" --target dffd
        echo "run.sh: the CLI's outputs, $(uname -m) against $arch under qemu" >&2
        bash "$root/tools/cross_compare.sh" "$root/build-cross-host/dffd" "$root/build-cross-$arch/emulated/dffd"
        ;;
    baremetal)
        ensure_packages gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm
        configure_build build
        bash "$root/tools/baremetal.sh" "$root/build"
        ;;
    *)
        usage
        ;;
esac
