# Benchmarks: print CSV lines; never assert on time. The peers (CGAL, Ceres) are optional and
# only ever linked into separate benchmark binaries (CGAL is GPL: never in the library or CLI).
add_library(dffd_bench_common STATIC bench_common.cpp)
target_link_libraries(dffd_bench_common PUBLIC dffd_core dffd_io dffd_synth dffd_platform)
target_include_directories(dffd_bench_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(dffd_bench_common PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_compile_definitions(dffd_bench_common PRIVATE
  DFFD_BENCH_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE} -ffp-contract=off")

add_executable(bench_delaunay bench_delaunay.cpp)
target_link_libraries(bench_delaunay PRIVATE dffd_bench_common)
target_compile_options(bench_delaunay PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})

add_executable(bench_sibson bench_sibson.cpp)
target_link_libraries(bench_sibson PRIVATE dffd_bench_common)
target_compile_options(bench_sibson PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_include_directories(bench_sibson PRIVATE ${PROJECT_SOURCE_DIR}/src)

add_executable(bench_freeze bench_freeze.cpp)
target_link_libraries(bench_freeze PRIVATE dffd_bench_common)
target_compile_options(bench_freeze PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_compile_definitions(bench_freeze PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# Closest point on the head: ours vs brute force vs a nanoflann centroid kd-tree (header-only,
# Debian's libnanoflann-dev; the nanoflann rows are skipped without it).
add_executable(bench_closest bench_closest.cpp)
target_link_libraries(bench_closest PRIVATE dffd_bench_common)
target_compile_options(bench_closest PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_compile_definitions(bench_closest PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
find_path(DFFD_NANOFLANN_DIR nanoflann.hpp)
if(DFFD_NANOFLANN_DIR)
  target_include_directories(bench_closest SYSTEM PRIVATE ${DFFD_NANOFLANN_DIR})
  target_compile_definitions(bench_closest PRIVATE DFFD_WITH_NANOFLANN=1)
endif()
# bench_closest_embree adds Embree 3's rtcPointQuery (Debian's libembree-dev, Apache-2.0; a peer,
# linked into this benchmark binary only) on the same mesh and queries, in the same run.
find_package(embree 3 QUIET)
if(embree_FOUND)
  message(STATUS "dffd bench: Embree ${embree_VERSION} found: building the Embree comparison")
  add_executable(bench_closest_embree bench_closest.cpp embree_closest.cpp)
  target_link_libraries(bench_closest_embree PRIVATE dffd_bench_common embree)
  target_compile_options(bench_closest_embree PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
  target_compile_definitions(bench_closest_embree PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                          DFFD_WITH_EMBREE=1)
  if(DFFD_NANOFLANN_DIR)
    target_include_directories(bench_closest_embree SYSTEM PRIVATE ${DFFD_NANOFLANN_DIR})
    target_compile_definitions(bench_closest_embree PRIVATE DFFD_WITH_NANOFLANN=1)
  endif()
else()
  message(STATUS "dffd bench: Embree 3 not found: its comparison is skipped")
endif()

find_package(CGAL QUIET)
if(CGAL_FOUND)
  message(STATUS "dffd bench: CGAL ${CGAL_VERSION} found: building the CGAL comparisons")
  add_executable(bench_delaunay_cgal bench_delaunay.cpp cgal_delaunay.cpp)
  target_link_libraries(bench_delaunay_cgal PRIVATE dffd_bench_common CGAL::CGAL)
  target_compile_definitions(bench_delaunay_cgal PRIVATE DFFD_WITH_CGAL=1)
  add_executable(bench_sibson_cgal bench_sibson.cpp cgal_sibson.cpp)
  target_link_libraries(bench_sibson_cgal PRIVATE dffd_bench_common CGAL::CGAL)
  target_compile_definitions(bench_sibson_cgal PRIVATE DFFD_WITH_CGAL=1)
  target_include_directories(bench_sibson_cgal PRIVATE ${PROJECT_SOURCE_DIR}/src)
  add_executable(bench_freeze_cgal bench_freeze.cpp cgal_sibson.cpp)
  target_link_libraries(bench_freeze_cgal PRIVATE dffd_bench_common CGAL::CGAL)
  target_compile_definitions(bench_freeze_cgal PRIVATE DFFD_WITH_CGAL=1
    DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
else()
  message(STATUS "dffd bench: CGAL not found: its comparisons are skipped")
endif()

# Fit against the number of observations (Fig. 6(b)); bench_fit_ceres adds Ceres Solver's LM on
# the same problem when libceres-dev is installed.
add_library(dffd_bench_fit STATIC fit_problem.cpp)
target_link_libraries(dffd_bench_fit PUBLIC dffd_bench_common)
target_compile_options(dffd_bench_fit PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
# fit_problem.cpp uses the fit's own pieces (src/fit/fit_internal.h).
target_include_directories(dffd_bench_fit PRIVATE ${PROJECT_SOURCE_DIR}/src)
add_executable(bench_fit bench_fit.cpp)
target_link_libraries(bench_fit PRIVATE dffd_bench_fit)
target_compile_options(bench_fit PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_compile_definitions(bench_fit PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# Whether the fit's closest triangles could be certified from pass to pass (brute force).
add_executable(bench_coherence bench_coherence.cpp)
target_link_libraries(bench_coherence PRIVATE dffd_bench_fit)
target_compile_options(bench_coherence PRIVATE ${DFFD_WARNINGS})
target_compile_definitions(bench_coherence PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# The coupling graph's orderings: the fit's envelope against a minimum-degree factor (counts).
add_executable(bench_ordering bench_ordering.cpp)
target_link_libraries(bench_ordering PRIVATE dffd_bench_fit Eigen3::Eigen)
target_compile_options(bench_ordering PRIVATE ${DFFD_WARNINGS})
target_include_directories(bench_ordering PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(bench_ordering PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# The fit's convergence against the truth (Fig. 6(a), and against the number of control points).
add_executable(bench_accuracy bench_accuracy.cpp)
target_link_libraries(bench_accuracy PRIVATE dffd_bench_fit)
target_compile_options(bench_accuracy PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_compile_definitions(bench_accuracy PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# The report: SVG plots, memory.csv and summary.md from the CSVs (no plotting dependency).
add_executable(bench_report bench_report.cpp svg_plot.cpp)
target_link_libraries(bench_report PRIVATE dffd_bench_common)
target_compile_options(bench_report PRIVATE ${DFFD_WARNINGS})

find_package(Ceres QUIET)
if(Ceres_FOUND)
  message(STATUS "dffd bench: Ceres ${Ceres_VERSION} found: building the Ceres comparison")
  add_executable(bench_fit_ceres bench_fit.cpp ceres_fit.cpp)
  target_link_libraries(bench_fit_ceres PRIVATE dffd_bench_fit Ceres::ceres)
  target_compile_definitions(bench_fit_ceres PRIVATE DFFD_WITH_CERES=1
    DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
else()
  message(STATUS "dffd bench: Ceres not found: its comparison is skipped")
endif()

# The harness end to end (--quick, with and without the peers): every CSV, plot and summary.
if(DFFD_BUILD_TESTS)
  add_test(NAME bench_smoke COMMAND bash ${PROJECT_SOURCE_DIR}/tests/bench_smoke.sh ${PROJECT_BINARY_DIR}
    ${PROJECT_BINARY_DIR}/bench-smoke)
  set_tests_properties(bench_smoke PROPERTIES LABELS no_sanitize TIMEOUT 900)
endif()

# The accuracy suite (issue: fits better than the paper's on held-out shapes): the generic head
# fitted to warps of itself and to other real heads, judged by the symmetric surface distance.
add_executable(bench_suite bench_suite.cpp surface_metrics.cpp)
target_link_libraries(bench_suite PRIVATE dffd_bench_fit)
target_compile_options(bench_suite PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
target_compile_definitions(bench_suite PRIVATE DFFD_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# The C API's side of the Python overhead benchmark (bench/bench_python.py, python_overhead.csv).
add_executable(bench_fit_simple bench_fit_simple.cpp)
target_link_libraries(bench_fit_simple PRIVATE dffd_bench_common dffd_platform)
target_compile_options(bench_fit_simple PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
