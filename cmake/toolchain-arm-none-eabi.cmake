# dffd: bare-metal build for a Cortex-M7 with a double-precision FPU (Debian's gcc-arm-none-eabi,
# libnewlib-arm-none-eabi, libstdc++-arm-none-eabi-newlib):
#   cmake -S . -B build-baremetal -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-arm-none-eabi.cmake
# It builds the core, the bare-metal platform layer (platform/baremetal) and its example, linked
# with newlib-nano and semihosting (rdimon), so that qemu-arm can run it (tools/run.sh baremetal).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
# No operating system to link a test program against: the compiler checks build a library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(DFFD_MCU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${DFFD_MCU_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${DFFD_MCU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "--specs=nano.specs --specs=rdimon.specs -Wl,--gc-sections")
set(DFFD_PLATFORM baremetal CACHE STRING "Platform layer" FORCE)
