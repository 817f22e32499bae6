# dffd: the bare-metal build (DFFD_PLATFORM baremetal, e.g. cmake/toolchain-arm-none-eabi.cmake):
# the core, the platform layer without files, stdio, heap or threads, and a small example that
# freezes and fits a tiny problem from static arrays. Included by the top-level CMakeLists.txt
# after the core's target; nothing of the host build (files, CLI, tests, benchmarks) follows.
target_compile_options(dffd_core PRIVATE -ffunction-sections -fdata-sections)
add_library(dffd_platform STATIC platform/baremetal/platform_baremetal.cpp)
add_library(dffd::platform ALIAS dffd_platform)
target_include_directories(dffd_platform PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/platform/include ${CMAKE_CURRENT_SOURCE_DIR}/platform/baremetal
  ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(dffd_platform PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS} -fno-exceptions -fno-rtti
  -ffunction-sections -fdata-sections)

# The example, with the vector table of QEMU's MPS2-AN500 (Cortex-M7) at address 0 so that
# qemu-system-arm can run it (tools/run.sh baremetal); a real board brings its own start-up.
add_executable(dffd_baremetal_example platform/baremetal/example.cpp platform/baremetal/qemu_mps2.cpp)
target_link_options(dffd_baremetal_example PRIVATE -Wl,--section-start=.vectors=0 -Wl,--undefined=dffd_vectors)
target_link_libraries(dffd_baremetal_example PRIVATE dffd_core dffd_platform)
target_compile_options(dffd_baremetal_example PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS} -fno-exceptions -fno-rtti
  -ffunction-sections -fdata-sections)
set_target_properties(dffd_baremetal_example PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} SUFFIX .elf)
