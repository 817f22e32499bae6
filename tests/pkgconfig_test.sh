#!/usr/bin/env bash
# Installs this build into a scratch prefix and compiles two consumers with nothing but
# `pkg-config --cflags --libs dffd`: tests/consumer/main.cpp (dffd::core and dffd::io; the
# package version from --modversion) and examples/fit_simple.c (the host layer's one-call fit, in
# C), then runs both. Arguments: the build directory and the source directory.
set -euo pipefail
build=$1
src=$2
command -v pkg-config >/dev/null || { echo "pkgconfig_test: pkg-config is not installed (apt-get install pkg-config)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" --component Unspecified >/dev/null
pc=$(dirname "$(find "$tmp/prefix" -name dffd.pc | head -1)")
[ -n "$pc" ] || { echo "pkgconfig_test: no dffd.pc installed" >&2; exit 1; }
export PKG_CONFIG_PATH=$pc
version=$(pkg-config --modversion dffd)
# shellcheck disable=SC2046
g++ -std=c++17 -o "$tmp/consumer" "$src/tests/consumer/main.cpp" -DDFFD_PACKAGE_VERSION="\"$version\"" \
    $(pkg-config --cflags --libs dffd)
"$tmp/consumer" "$src/data/head_cgal.obj"
# shellcheck disable=SC2046
gcc -std=c99 -o "$tmp/fit_simple_c" "$src/examples/fit_simple.c" $(pkg-config --cflags --libs dffd)
"$tmp/fit_simple_c"
echo "pkgconfig_test: dffd $version: both consumers built with pkg-config and ran"
