/* dffd platform layer: heap accounting, behind `dffd fit --stats`' heap_allocs_after_init and the
 * tests' "no allocation after init" checks. Linked into a program (the dffd_heap_count target in
 * CMakeLists.txt: platform/host/heap_count.cpp and the linker's --wrap), it counts every malloc,
 * calloc, realloc, aligned_alloc, posix_memalign and memalign of the program and every operator
 * new (replaced there), on all threads. Host only; not part of the installed package.
 */
#ifndef DFFD_HEAP_COUNT_H
#define DFFD_HEAP_COUNT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Allocations so far (a running count: take differences around the code to watch). */
uint64_t dffd_platform_heap_allocations(void);

#ifdef __cplusplus
}
#endif

#endif
