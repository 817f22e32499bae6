// Shared by the fuzz targets: an invariant check that aborts. libFuzzer reports an abort as a
// crash and keeps the input; the corpus replay (replay_main.cpp) dies on it the same way, so a
// regression fails its ctest.
#ifndef DFFD_TESTS_FUZZ_CHECK_H
#define DFFD_TESTS_FUZZ_CHECK_H

#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(cond)                                                                      \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__,      \
                         __LINE__);                                                           \
            std::abort();                                                                     \
        }                                                                                     \
    } while (0)

// An invariant that failed where the code found it: the message says which.
#define FUZZ_FAIL(what)                                                                       \
    do {                                                                                      \
        std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", what, __FILE__, __LINE__); \
        std::abort();                                                                         \
    } while (0)

#endif
