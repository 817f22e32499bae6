#!/usr/bin/env bash
# Installs this build into a scratch prefix and builds a separate project against it with
# find_package(dffd) (dffd::core and dffd::io), then runs it on the bundled head. Arguments: the
# build directory, the source directory and, for a cross build, the toolchain file and the
# emulator command (one word list).
set -euo pipefail
build=$1
src=$2
toolchain=${3:-}
emulator=${4:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" --component Unspecified >/dev/null
cross=()
if [ -n "$toolchain" ]; then
    # The toolchain confines package searches to the target's sysroot: name the package directly.
    cross=(-DCMAKE_TOOLCHAIN_FILE="$toolchain" -Ddffd_DIR="$(dirname "$(find "$tmp/prefix" -name dffdConfig.cmake)")")
fi
cmake -S "$src/tests/consumer" -B "$tmp/consumer" -DCMAKE_PREFIX_PATH="$tmp/prefix" "${cross[@]}" >/dev/null
cmake --build "$tmp/consumer" >/dev/null
# shellcheck disable=SC2086
$emulator "$tmp/consumer/consumer" "$src/data/head_cgal.obj"
