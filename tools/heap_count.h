// The heap accounting behind `dffd fit --stats`' heap_allocs_after_init and the tests' "no
// allocation after init" checks: every malloc, calloc, realloc, aligned_alloc, posix_memalign
// and memalign of the program (the linker's --wrap, see the dffd_heap_count target in
// CMakeLists.txt) and every operator new (replaced here), counted on all threads.
#ifndef DFFD_TOOLS_HEAP_COUNT_H
#define DFFD_TOOLS_HEAP_COUNT_H

#include <cstdint>

namespace dffd_io {

// Allocations so far (a running count: take differences around the code to watch).
uint64_t heap_allocations();

}  // namespace dffd_io

#endif
