# Fuzz targets (tests/fuzz/fuzz_<name>.cpp, each defining LLVMFuzzerTestOneInput) and the replay
# of their kept corpus (tests/fuzz/corpus/<name>/).
#
# In every build with the tests: replay_<name> (the target's source with replay_main.cpp, built
# by the normal compiler) and the ctest fuzz_replay_<name>, which runs it on the corpus; under
# DFFD_SANITIZE that replay runs under ASan + UBSan.
# With DFFD_FUZZ (clang only, see the top-level CMakeLists.txt): fuzz_<name>, the libFuzzer
# binaries, e.g.
#     build-fuzz/tests/fuzz/fuzz_obj -max_total_time=600 -max_len=16384 NEW_DIR tests/fuzz/corpus/obj
# (tests/fuzz/campaign.sh runs one campaign and merges its finds into the corpus).
#
# Every fuzz_<name>.cpp here is a target: a new reader's target is its file, and its corpus
# directory (the seeds of make_seeds.py to start with).
file(GLOB DFFD_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(DFFD_FUZZ_TARGETS)
foreach(source IN LISTS DFFD_FUZZ_SOURCES)
  get_filename_component(stem ${source} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${stem})
  # The PNG and JPEG readers' targets need the libraries (found by the top-level CMakeLists.txt).
  if((name STREQUAL "png" AND NOT DFFD_HAVE_PNG) OR (name STREQUAL "jpeg" AND NOT DFFD_HAVE_JPEG))
    continue()
  endif()
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    message(FATAL_ERROR "tests/fuzz/${stem}.cpp has no corpus: add tests/fuzz/corpus/${name}/ "
                        "(python3 tests/fuzz/make_seeds.py writes seeds to start from)")
  endif()
  list(APPEND DFFD_FUZZ_TARGETS ${name})
endforeach()

foreach(name IN LISTS DFFD_FUZZ_TARGETS)
  set(sources fuzz_${name}.cpp)
  if(name STREQUAL "geometry")
    # The brute-force triangulation check of the Delaunay suite.
    list(APPEND sources ${PROJECT_SOURCE_DIR}/tests/ref_delaunay.cpp)
  endif()

  if(DFFD_BUILD_TESTS)
    add_executable(replay_${name} replay_main.cpp ${sources})
    target_link_libraries(replay_${name} PRIVATE dffd_core dffd_io dffd_platform)
    target_include_directories(replay_${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_compile_options(replay_${name} PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
    if(name STREQUAL "png")
      target_link_libraries(replay_${name} PRIVATE PNG::PNG)
    elseif(name STREQUAL "jpeg")
      target_link_libraries(replay_${name} PRIVATE JPEG::JPEG)
    endif()
    add_test(NAME fuzz_replay_${name}
             COMMAND replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()

  if(DFFD_FUZZ)
    add_executable(fuzz_${name} ${sources})
    target_link_libraries(fuzz_${name} PRIVATE dffd_core dffd_io dffd_platform)
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_compile_options(fuzz_${name} PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS} ${DFFD_FUZZ_FLAGS})
    target_link_options(fuzz_${name} PRIVATE ${DFFD_FUZZ_FLAGS})
    if(name STREQUAL "png")
      target_link_libraries(fuzz_${name} PRIVATE PNG::PNG)
    elseif(name STREQUAL "jpeg")
      target_link_libraries(fuzz_${name} PRIVATE JPEG::JPEG)
    endif()
  endif()
endforeach()
