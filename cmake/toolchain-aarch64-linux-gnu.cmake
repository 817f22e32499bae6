# dffd: cross build for 64-bit ARM Linux (Debian's arm64), tests run under qemu-aarch64.
#   cmake -S . -B build-cross-aarch64 -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake
# Needs Debian's g++-aarch64-linux-gnu and qemu-user-static (tools/run.sh cross aarch64 installs
# them). The target's defaults (ARMv8-A, IEEE double in the FP/SIMD unit); the FMA contraction
# that AArch64 would otherwise do is off for every dffd target (DFFD_FP_FLAGS).
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(DFFD_CROSS_TRIPLE aarch64-linux-gnu)
set(DFFD_CROSS_QEMU qemu-aarch64-static)
include(${CMAKE_CURRENT_LIST_DIR}/toolchain-cross-linux.cmake)
