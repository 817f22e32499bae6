cmake_minimum_required(VERSION 3.16)
project(dffd VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the benchmarks and the demo are meant to be run as built.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

option(DFFD_WERROR "Treat warnings as errors" OFF)
option(DFFD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DFFD_BUILD_TESTS "Build the doctest suites" ON)
option(DFFD_BUILD_BENCH "Build the benchmarks" ON)
option(DFFD_BUILD_CLI "Build the dffd command-line tool" ON)
option(DFFD_STATIC_CLI "Link the dffd command-line tool statically" ON)
option(DFFD_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; everything under ASan + UBSan)" OFF)

include(GNUInstallDirs)

# dffd/version.h, from the project's version above (the one place it is written).
configure_file(cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/dffd/version.h @ONLY)

# Flags every dffd target gets: warnings, no FMA contraction (same bits on every machine),
# no fast-math.
set(DFFD_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(DFFD_WERROR)
  list(APPEND DFFD_WARNINGS -Werror)
endif()
set(DFFD_FP_FLAGS -ffp-contract=off -fno-fast-math)
if(DFFD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DFFD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DFFD_FUZZ needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}: "
                        "configure with CC=clang CXX=clang++")
  endif()
  # The fuzz targets get libFuzzer's main and the sanitizers; everything else is compiled with
  # the same sanitizers and libFuzzer's coverage instrumentation (fuzzer-no-link), so that the
  # fuzzer sees the branches of the library and the readers, not only those of its target.
  set(DFFD_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer
                      -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/coverage_ignore.txt)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# ---------------------------------------------------------------------------------------------
# The core: fixed memory, no exceptions, no RTTI, no I/O.
add_library(dffd_core STATIC
  src/status.cpp
  src/arena.cpp
  src/detmath.cpp
  src/predicates.cpp
  src/spatial_sort.cpp
  src/delaunay.cpp
  src/sibson.cpp
  src/dffd.cpp
  src/binding.cpp
  src/simplify/simplify.cpp
  src/simplify/collapse.cpp
  src/simplify/output.cpp
  src/closest/triangle.cpp
  src/closest/build.cpp
  src/closest/query.cpp
  src/fit/fit.cpp
  src/fit/attach.cpp
  src/fit/assemble.cpp
  src/fit/isolated.cpp
  src/fit/stiffness.cpp
  src/fit/order.cpp
  src/fit/levels.cpp
  src/problem.cpp
  src/patches.cpp
  src/align.cpp
  src/align_icp.cpp
)
add_library(dffd::core ALIAS dffd_core)
set_target_properties(dffd_core PROPERTIES OUTPUT_NAME dffd EXPORT_NAME core)
target_include_directories(dffd_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(dffd_core PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS} -fno-exceptions -fno-rtti)
# Eigen is header-only and used only inside the core: consumers of the installed package need not have it.
target_link_libraries(dffd_core PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen>)

# A bare-metal build (cmake/toolchain-arm-none-eabi.cmake sets DFFD_PLATFORM to baremetal): the
# core, the bare-metal platform layer and its example, nothing else (cmake/baremetal.cmake).
set(DFFD_PLATFORM host CACHE STRING "Platform layer: host (POSIX) or baremetal (no files, heap or threads)")
if(DFFD_PLATFORM STREQUAL "baremetal")
  include(cmake/baremetal.cmake)
  return()
endif()

# ---------------------------------------------------------------------------------------------
# Platform layer: the only code that knows about the OS. Host variant.
find_package(Threads REQUIRED)
add_library(dffd_platform STATIC platform/host/platform_host.cpp platform/host/pool_host.cpp
  platform/host/simple_host.cpp)
add_library(dffd::platform ALIAS dffd_platform)
set_target_properties(dffd_platform PROPERTIES OUTPUT_NAME dffd_platform EXPORT_NAME platform)
target_include_directories(dffd_platform PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/platform/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The one-call fit (platform/include/dffd/simple.h, fitter.hpp) sizes and runs the core's objects.
target_link_libraries(dffd_platform PUBLIC Threads::Threads dffd_core)
target_compile_options(dffd_platform PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS} -fno-exceptions -fno-rtti)

# Heap accounting (platform/include/dffd/heap_count.h) for the CLI's --stats and the tests: linked
# into a program, it counts every allocation, the C ones through the linker's --wrap.
add_library(dffd_heap_count OBJECT platform/host/heap_count.cpp)
target_include_directories(dffd_heap_count PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/platform/include)
target_compile_options(dffd_heap_count PRIVATE ${DFFD_WARNINGS})
target_link_options(dffd_heap_count INTERFACE
  -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=aligned_alloc,--wrap=posix_memalign,--wrap=memalign)

# ---------------------------------------------------------------------------------------------
# dffd::io, the file formats (src/io, include/dffd/io): meshes and point sets (xyz, OBJ, OFF,
# PLY), landmarks, observations, cameras, picked points, displacements, image lists, PNM and PNG.
# Outside the core; it needs only the platform layer. Every source of src/io is part of it, so a
# new format is its file and its entry in the table of src/io/mesh.cpp.
file(GLOB DFFD_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.cpp)
add_library(dffd_io STATIC ${DFFD_IO_SOURCES})
add_library(dffd::io ALIAS dffd_io)
set_target_properties(dffd_io PROPERTIES OUTPUT_NAME dffd_io EXPORT_NAME io)
target_include_directories(dffd_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dffd_io PUBLIC dffd_platform)
target_compile_options(dffd_io PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
# PNG and JPEG input (src/io/image.cpp) through the Debian libpng-dev and libjpeg-dev, when found;
# without them the build reads PNM only and says so for a PNG or JPEG file (DFFD_WITH_IMAGES=OFF
# leaves them out on purpose).
option(DFFD_WITH_IMAGES "PNG and JPEG input through libpng and libjpeg, when found" ON)
set(DFFD_HAVE_PNG 0)
set(DFFD_HAVE_JPEG 0)
if(DFFD_WITH_IMAGES)
  # The static CLI needs the static archives (libpng.a, libz.a, libjpeg.a of the same packages).
  set(dffd_saved_suffixes ${CMAKE_FIND_LIBRARY_SUFFIXES})
  if(DFFD_BUILD_CLI AND DFFD_STATIC_CLI AND NOT DFFD_SANITIZE AND NOT DFFD_FUZZ)
    set(CMAKE_FIND_LIBRARY_SUFFIXES .a)
  endif()
  find_package(PNG QUIET)
  find_package(JPEG QUIET)
  set(CMAKE_FIND_LIBRARY_SUFFIXES ${dffd_saved_suffixes})
  if(PNG_FOUND)
    set(DFFD_HAVE_PNG 1)
    target_link_libraries(dffd_io PRIVATE PNG::PNG)
  endif()
  if(JPEG_FOUND)
    set(DFFD_HAVE_JPEG 1)
    target_link_libraries(dffd_io PRIVATE JPEG::JPEG)
  endif()
endif()
message(STATUS "dffd: PNG input ${DFFD_HAVE_PNG}, JPEG input ${DFFD_HAVE_JPEG}")
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/io/image.cpp PROPERTIES
  COMPILE_DEFINITIONS "DFFD_HAVE_PNG=${DFFD_HAVE_PNG};DFFD_HAVE_JPEG=${DFFD_HAVE_JPEG}")

# dffd::render (src/render, include/dffd/render): cameras, the software rasteriser and texturing
# from calibrated images.
add_library(dffd_render STATIC src/render/render.cpp src/render/texture.cpp src/render/heatmap.cpp)
add_library(dffd::render ALIAS dffd_render)
set_target_properties(dffd_render PROPERTIES OUTPUT_NAME dffd_render EXPORT_NAME render)
target_link_libraries(dffd_render PUBLIC dffd_io)
target_compile_options(dffd_render PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})

# dffd::synth (src/synth, include/dffd/synth): synthetic scans with a known truth and the RNG,
# the same data on every machine through the core's elementary functions (dffd/detmath.h).
add_library(dffd_synth STATIC src/synth/synth.cpp)
add_library(dffd::synth ALIAS dffd_synth)
set_target_properties(dffd_synth PROPERTIES OUTPUT_NAME dffd_synth EXPORT_NAME synth)
target_link_libraries(dffd_synth PUBLIC dffd_io dffd_core)
target_compile_options(dffd_synth PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})

if(DFFD_BUILD_CLI)
  # tools/cli: one file per command, named after it; main.cpp holds the table of commands.
  file(GLOB DFFD_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli/*.cpp)
  add_executable(dffd ${DFFD_CLI_SOURCES})
  target_include_directories(dffd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli)
  target_link_libraries(dffd PRIVATE dffd_core dffd_io dffd_render dffd_synth dffd_platform dffd_heap_count)
  target_compile_options(dffd PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
  if(DFFD_STATIC_CLI AND NOT DFFD_SANITIZE AND NOT DFFD_FUZZ)
    target_link_options(dffd PRIVATE -static)
  endif()
  # The binary lands at build/dffd.
  set_target_properties(dffd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()

# ---------------------------------------------------------------------------------------------
# The Python module (python/): on by default when pybind11, Python's headers and numpy are found
# (Debian: pybind11-dev, python3-dev, python3-numpy). Name the interpreter with
# -DPython3_EXECUTABLE=/usr/bin/python3 when another comes first on the PATH.
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
set(dffd_python_default OFF)
# Not by default under the sanitizers or libFuzzer: such a module does not load into a plain python3.
if(Python3_FOUND AND NOT DFFD_SANITIZE AND NOT DFFD_FUZZ)
  find_package(pybind11 CONFIG QUIET)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE dffd_numpy_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(pybind11_FOUND AND dffd_numpy_rc EQUAL 0)
    set(dffd_python_default ON)
  endif()
endif()
option(DFFD_PYTHON "Build the Python module dffd (pybind11, numpy)" ${dffd_python_default})
if(DFFD_PYTHON)
  if(NOT Python3_FOUND OR NOT pybind11_FOUND OR NOT dffd_numpy_rc EQUAL 0)
    message(FATAL_ERROR "DFFD_PYTHON=ON needs Python 3 with its headers and numpy, and pybind11 "
                        "(Debian: apt-get install python3-dev python3-numpy pybind11-dev); found: "
                        "Python3 ${Python3_FOUND} (${Python3_EXECUTABLE}), pybind11 ${pybind11_FOUND}, "
                        "numpy importable: ${dffd_numpy_rc}")
  endif()
  message(STATUS "dffd: the Python module for ${Python3_EXECUTABLE} (${Python3_VERSION}), pybind11 ${pybind11_VERSION}")
  # The module is a shared object: the libraries it links are built position-independent (the
  # same objects go into the static CLI; the golden test checks its outputs did not move).
  set_target_properties(dffd_core dffd_platform dffd_io PROPERTIES POSITION_INDEPENDENT_CODE ON)
  add_subdirectory(python)
endif()

# ---------------------------------------------------------------------------------------------
if(DFFD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(examples)
endif()
# The corpus replays (with the tests) and the libFuzzer targets (DFFD_FUZZ).
if(DFFD_BUILD_TESTS OR DFFD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(DFFD_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---------------------------------------------------------------------------------------------
# Install rules and an exported package: find_package(dffd) gives dffd::core, dffd::platform,
# dffd::io (the file formats), dffd::render and dffd::synth. The heap accounting is the build's
# own (its --wrap link options and operator new replace the program's allocator): not installed.
include(CMakePackageConfigHelpers)
install(TARGETS dffd_core dffd_platform dffd_io dffd_render dffd_synth EXPORT dffdTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/dffd platform/include/dffd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  PATTERN heap_count.h EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/dffd/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dffd)
if(DFFD_BUILD_CLI)
  install(TARGETS dffd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT dffdTargets NAMESPACE dffd:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dffd)
configure_package_config_file(cmake/dffdConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/dffdConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dffd)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dffdConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dffdConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/dffdConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dffd)
# pkg-config: dffd.pc in <libdir>/pkgconfig, its prefix relative to where it lies (so that an
# install with --prefix elsewhere finds its own headers and libraries).
file(RELATIVE_PATH DFFD_PC_PREFIX_REL ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(cmake/dffd.pc.in ${CMAKE_CURRENT_BINARY_DIR}/dffd.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dffd.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
