#!/usr/bin/env bash
# The bare-metal build (tools/run.sh baremetal calls this after installing the packages): the core
# and platform/baremetal for a Cortex-M7 with a double-precision FPU (arm-none-eabi), its example
# run under QEMU's MPS2-AN500 model, and the same example built for this machine: both must print
# the same lines (the fitted vertices' hash included: the same bits on both).
#
#   tools/baremetal.sh HOST_BUILD_DIR     (the host build that has test_baremetal_example)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
host_build=${1:?usage: tools/baremetal.sh HOST_BUILD_DIR}
dir="$root/build-baremetal"
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S "$root" -B "$dir" -DCMAKE_TOOLCHAIN_FILE="$root/cmake/toolchain-arm-none-eabi.cmake" \
    -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$dir" -j "$jobs" >/dev/null
elf="$dir/dffd_baremetal_example.elf"
echo "baremetal: $(arm-none-eabi-gcc --version | head -1), -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard"
echo "baremetal: sizes (bytes; text = code + constants, data + bss = RAM; bss includes the example's"
echo "           160 KiB static arena):"
arm-none-eabi-size "$elf" "$dir/libdffd.a" | awk 'NR == 1 || /example|\.elf/ { print "  " $0 }'
arm-none-eabi-size -t "$dir/libdffd.a" | tail -1 | awk '{ printf "  %s %s %s  (the core library, all objects: libdffd.a)\n", $1, $2, $3 }'
out_arm=$(mktemp)
out_host=$(mktemp)
trap 'rm -f "$out_arm" "$out_host"' EXIT
timeout 300 qemu-system-arm -M mps2-an500 -nographic -semihosting -kernel "$elf" >"$out_arm" 2>&1 ||
    { cat "$out_arm"; echo "baremetal: the example failed under qemu-system-arm" >&2; exit 1; }
"$host_build/tests/test_baremetal_example" >"$out_host"
echo "baremetal: Cortex-M7 (qemu-system-arm -M mps2-an500):"
sed 's/^/  /' "$out_arm"
expected="$root/platform/baremetal/example_expected.txt"
if ! cmp -s "$out_arm" "$expected"; then
    echo "baremetal: DIFFERENT from the committed expected output (platform/baremetal/example_expected.txt):" >&2
    diff "$expected" "$out_arm" >&2 || true
    exit 1
fi
if cmp -s "$out_arm" "$out_host"; then
    echo "baremetal: identical to the x86-64 build's output and to platform/baremetal/example_expected.txt"
else
    echo "baremetal: DIFFERENT from the x86-64 build's output:" >&2
    diff "$out_host" "$out_arm" >&2 || true
    exit 1
fi
