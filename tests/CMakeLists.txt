# doctest suites, one executable per module, registered with CTest.
find_package(doctest REQUIRED)

add_library(dffd_test_main OBJECT doctest_main.cpp)
target_link_libraries(dffd_test_main PUBLIC doctest::doctest)

# dffd_add_suite(name sources...): builds test_<name> and registers it.
function(dffd_add_suite name)
  add_executable(test_${name} ${ARGN} $<TARGET_OBJECTS:dffd_test_main>)
  target_link_libraries(test_${name} PRIVATE dffd_core dffd_io dffd_synth dffd_platform doctest::doctest)
  target_include_directories(test_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests)
  target_compile_options(test_${name} PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
  target_compile_definitions(test_${name} PRIVATE
    DFFD_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    DFFD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  add_test(NAME ${name} COMMAND test_${name})
endfunction()

dffd_add_suite(core test_core.cpp test_init_state.cpp)
dffd_add_suite(detmath test_detmath.cpp)
dffd_add_suite(predicates test_predicates.cpp test_insphere_dynamic.cpp)
dffd_add_suite(io test_io.cpp)
dffd_add_suite(delaunay test_delaunay.cpp test_delaunay_duplicates.cpp ref_delaunay.cpp)
dffd_add_suite(dffd test_dffd.cpp)
dffd_add_suite(fit test_fit.cpp)
# The fit's terms beyond the paper's: robust kernel, per-point weights, mask, normals, landmarks.
dffd_add_suite(fit_terms test_fit_terms.cpp)
target_link_libraries(test_fit_terms PRIVATE Eigen3::Eigen)
# Coarse-to-fine fits by levels of control meshes (dffd/levels.h), with the heap accounting.
dffd_add_suite(levels test_levels.cpp)
target_link_libraries(test_levels PRIVATE dffd_heap_count)
# The heap accounting of test_fit (platform/include/dffd/heap_count.h): every allocation of the program.
target_link_libraries(test_fit PRIVATE dffd_heap_count)
# Every module's init and run without a heap allocation (the same accounting).
# The host layer's one-call fit (platform/include/dffd/simple.h, fitter.hpp), with the heap accounting.
dffd_add_suite(simple test_simple.cpp)
target_link_libraries(test_simple PRIVATE dffd_heap_count)
dffd_add_suite(heap test_heap.cpp)
# The host platform layer's memory: blocks either side of the huge-page mapping size, file buffers.
dffd_add_suite(platform test_platform.cpp)
target_link_libraries(test_heap PRIVATE dffd_heap_count)
target_link_libraries(test_fit PRIVATE Eigen3::Eigen)
dffd_add_suite(simplify test_simplify.cpp)
dffd_add_suite(ref_voronoi test_ref_voronoi.cpp ref_voronoi.cpp)
# Its subject is a reference computed in long double with a significand of 64 bits or more: where
# long double is double (32-bit ARM), tools/run.sh cross armhf leaves it out by this label.
set_tests_properties(ref_voronoi PROPERTIES LABELS long_double_reference)
dffd_add_suite(sibson test_sibson.cpp ref_voronoi.cpp)
# The query's conflict cavity against exact predicates alone (the cached circumspheres off).
dffd_add_suite(sibson_exact test_sibson_exact.cpp)
dffd_add_suite(closest test_closest.cpp)
dffd_add_suite(align test_align.cpp)
dffd_add_suite(patches test_patches.cpp)
# Rendering and texturing (dffd/render), PNG, PGM/PPM and PLY colours (dffd/io).
dffd_add_suite(render test_render.cpp)
target_link_libraries(test_render PRIVATE dffd_render)
# Degenerate geometry: the documented statuses, or finite fallbacks (tests/bad_input_test.sh has
# the same cases through the command-line tool).
dffd_add_suite(degenerate test_degenerate.cpp)
# The closest-point suite's second reference: a nanoflann kd-tree (header-only, Debian's
# libnanoflann-dev); without it that reference is skipped.
find_path(DFFD_NANOFLANN_DIR nanoflann.hpp)
if(DFFD_NANOFLANN_DIR)
  target_include_directories(test_closest SYSTEM PRIVATE ${DFFD_NANOFLANN_DIR})
  target_compile_definitions(test_closest PRIVATE DFFD_WITH_NANOFLANN=1)
endif()

# The command-line tool, end to end. In a cross build (cmake/toolchain-*.cmake) ctest puts the
# emulator before the suites' binaries but not inside a shell script: the script gets a wrapper
# that runs build/dffd through the emulator, and the consumer is cross-built and emulated too.
set(DFFD_CLI_UNDER_TEST $<TARGET_FILE:dffd>)
set(DFFD_CONSUMER_CROSS)
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  if(DFFD_BUILD_CLI)
    string(REPLACE ";" "\" \"" dffd_emulator "${CMAKE_CROSSCOMPILING_EMULATOR}")
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/wrap/dffd
      "#!/bin/sh\nexec \"${dffd_emulator}\" \"${CMAKE_BINARY_DIR}/dffd\" \"$@\"\n")
    file(COPY ${CMAKE_CURRENT_BINARY_DIR}/wrap/dffd DESTINATION ${CMAKE_BINARY_DIR}/emulated
      FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    set(DFFD_CLI_UNDER_TEST ${CMAKE_BINARY_DIR}/emulated/dffd)
  endif()
  set(dffd_toolchain ${CMAKE_TOOLCHAIN_FILE})
  if(NOT IS_ABSOLUTE "${dffd_toolchain}")  # as CMake reads it: the build tree first
    if(EXISTS "${CMAKE_BINARY_DIR}/${dffd_toolchain}")
      set(dffd_toolchain "${CMAKE_BINARY_DIR}/${dffd_toolchain}")
    else()
      set(dffd_toolchain "${PROJECT_SOURCE_DIR}/${dffd_toolchain}")
    endif()
  endif()
  string(REPLACE ";" " " dffd_emulator "${CMAKE_CROSSCOMPILING_EMULATOR}")
  set(DFFD_CONSUMER_CROSS ${dffd_toolchain} "${dffd_emulator}")
endif()
if(DFFD_BUILD_CLI)
  add_test(NAME cli COMMAND bash ${PROJECT_SOURCE_DIR}/tests/cli_test.sh ${DFFD_CLI_UNDER_TEST})
  # Every subcommand against the bad-input corpus (tests/bad_input/), bad output paths, write
  # failures and degenerate geometry.
  add_test(NAME bad_input COMMAND bash ${PROJECT_SOURCE_DIR}/tests/bad_input_test.sh ${DFFD_CLI_UNDER_TEST})
  # render, texture, animate and the editing of a fitted model (fit --save-binding, deform + edit).
  add_test(NAME pipeline COMMAND bash ${PROJECT_SOURCE_DIR}/tests/pipeline_test.sh ${DFFD_CLI_UNDER_TEST})
  # A committed list of CLI runs whose outputs must hash as tests/golden/hashes.txt says, on
  # every machine (fits at 60 to 960 controls, 2D observations, align, sibson, freeze, deform, ...).
  add_test(NAME golden COMMAND bash ${PROJECT_SOURCE_DIR}/tests/golden_test.sh ${DFFD_CLI_UNDER_TEST})
  # Attributes kept through fit/deform/animate (a textured OBJ, a PLY with extras), rendered with
  # the texture.
  add_test(NAME attributes COMMAND bash ${PROJECT_SOURCE_DIR}/tests/attributes_test.sh ${DFFD_CLI_UNDER_TEST})
  # Whether this build reads PNG and JPEG (libpng, libjpeg found for the target): without them the
  # two tests check the message that says so instead (the cross builds have no target libpng).
  set_tests_properties(bad_input attributes PROPERTIES
                       ENVIRONMENT "DFFD_TEST_PNG=${DFFD_HAVE_PNG};DFFD_TEST_JPEG=${DFFD_HAVE_JPEG}")
  # dffd transfer: a fit's binding applied to the model itself (1e-12) and to a subdivided head.
  add_test(NAME transfer COMMAND bash ${PROJECT_SOURCE_DIR}/tests/transfer_test.sh ${DFFD_CLI_UNDER_TEST})
  # compare --colors and render --error-to: the documented colour scale on known distances.
  add_test(NAME heatmap COMMAND bash ${PROJECT_SOURCE_DIR}/tests/heatmap_test.sh ${DFFD_CLI_UNDER_TEST})
  # The fit report against docs/fit_report.schema.json (and broken reports against it); --json.
  add_test(NAME report_schema COMMAND bash ${PROJECT_SOURCE_DIR}/tests/report_schema_test.sh ${DFFD_CLI_UNDER_TEST})
endif()
# find_package(dffd) from an installed copy (not under the sanitizers: the consumer is built plain).
add_test(NAME consumer COMMAND bash ${PROJECT_SOURCE_DIR}/tests/consumer_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
  ${DFFD_CONSUMER_CROSS})
set_tests_properties(consumer PROPERTIES LABELS no_sanitize)
# The same install through pkg-config: the consumer above and the one-call C example, compiled
# with `pkg-config --cflags --libs dffd` alone (not in a cross build: the host's compiler).
if(NOT CMAKE_CROSSCOMPILING)
  add_test(NAME pkgconfig COMMAND bash ${PROJECT_SOURCE_DIR}/tests/pkgconfig_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(pkgconfig PROPERTIES LABELS no_sanitize)
endif()

# The Python module (python/, DFFD_PYTHON): the pytest suite (tests/python), against the CLI.
# It needs pytest: tools/run.sh installs it; without it this test fails, it is not skipped.
if(DFFD_PYTHON AND DFFD_BUILD_CLI)
  add_test(NAME python COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;DFFD_CLI=$<TARGET_FILE:dffd>;PYTHONDONTWRITEBYTECODE=1"
    LABELS no_sanitize)
  # examples/fit_demo.py: the demo's scan fitted through Python, rendered by the CLI.
  add_test(NAME python_demo COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/fit_demo.py
    --dffd $<TARGET_FILE:dffd> --out ${CMAKE_BINARY_DIR}/python_demo)
  set_tests_properties(python_demo PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1" LABELS no_sanitize)
  # The CMake install of the module into a scratch prefix, imported from there.
  add_test(NAME python_install COMMAND bash ${PROJECT_SOURCE_DIR}/tests/python_install_test.sh ${PROJECT_BINARY_DIR}
    ${Python3_EXECUTABLE} ${DFFD_PYTHON_INSTALL_DIR})
  set_tests_properties(python_install PROPERTIES LABELS no_sanitize)
endif()

# The core's worst-case stack (at most 64 KiB) and no recursion, from GCC's call graph with stack
# usage: tools/stack_report.sh rebuilds the core with -fcallgraph-info=su in its own directory.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 10 AND NOT DFFD_SANITIZE)
  add_test(NAME stack_report COMMAND bash ${PROJECT_SOURCE_DIR}/tools/stack_report.sh ${PROJECT_BINARY_DIR}/stack 65536)
  # host_only: it builds and analyses the core with the build machine's own compiler, so a cross
  # build (tools/run.sh cross) leaves it out: it is no test of the target's binaries.
  set_tests_properties(stack_report PROPERTIES LABELS "no_sanitize;host_only" TIMEOUT 900)
endif()

# The bare-metal example (platform/baremetal) built for this machine: it must fit its tiny
# problem; tools/baremetal.sh compares its output with the Cortex-M7 build's under QEMU.
add_executable(test_baremetal_example ${PROJECT_SOURCE_DIR}/platform/baremetal/example.cpp
  ${PROJECT_SOURCE_DIR}/platform/baremetal/platform_baremetal.cpp)
target_include_directories(test_baremetal_example PRIVATE ${PROJECT_SOURCE_DIR}/platform/include
  ${PROJECT_SOURCE_DIR}/platform/baremetal)
target_link_libraries(test_baremetal_example PRIVATE dffd_core)
target_compile_options(test_baremetal_example PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
# Its whole output (arena bytes, the RMS before and after, the fitted vertices' hash) must be
# platform/baremetal/example_expected.txt, and its exit status 0 (the fit lowered the error).
add_test(NAME baremetal_example COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:test_baremetal_example>
  "-DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR}" -DEXPECTED=${PROJECT_SOURCE_DIR}/platform/baremetal/example_expected.txt
  -P ${PROJECT_SOURCE_DIR}/tests/expect_output.cmake)
