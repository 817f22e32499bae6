# dffd: cross build for 32-bit ARM Linux, hard float (Debian's armhf), tests run under qemu-arm.
#   cmake -S . -B build-cross-armhf -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-arm-linux-gnueabihf.cmake
# Needs Debian's g++-arm-linux-gnueabihf and qemu-user-static (tools/run.sh cross armhf).
# Debian armhf's baseline, spelled out: ARMv7-A, Thumb-2, VFPv3-D16 with the hard-float ABI.
# Doubles are IEEE binary64 in VFP registers, long double is the same type as double, and the
# target's C and C++ libraries are built for exactly this. NEON would not change the double
# arithmetic (ARMv7 NEON has no double lanes) and is not in every armhf core.
set(CMAKE_SYSTEM_PROCESSOR arm)
set(DFFD_CROSS_TRIPLE arm-linux-gnueabihf)
set(DFFD_CROSS_QEMU qemu-arm-static)
set(CMAKE_C_FLAGS_INIT "-march=armv7-a -mfpu=vfpv3-d16 -mfloat-abi=hard -mthumb")
set(CMAKE_CXX_FLAGS_INIT "-march=armv7-a -mfpu=vfpv3-d16 -mfloat-abi=hard -mthumb")
include(${CMAKE_CURRENT_LIST_DIR}/toolchain-cross-linux.cmake)
