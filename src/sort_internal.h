// dffd: an in-place heapsort of 32-bit keys, for the core's few sorts: O(n log n) in the worst
// case, no recursion (std::sort's introsort recurses), no memory, the same order on every target.
#ifndef DFFD_SORT_INTERNAL_H
#define DFFD_SORT_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

namespace dffd {

inline void sift_down_u32(uint32_t* a, size_t root, size_t n) {
    for (;;) {
        size_t child = 2 * root + 1;
        if (child >= n) return;
        if (child + 1 < n && a[child + 1] > a[child]) ++child;
        if (!(a[child] > a[root])) return;
        const uint32_t t = a[root];
        a[root] = a[child];
        a[child] = t;
        root = child;
    }
}

// Sorts a[0 .. n) increasing.
inline void heap_sort_u32(uint32_t* a, size_t n) {
    if (n < 2) return;
    for (size_t i = n / 2; i-- > 0;) sift_down_u32(a, i, n);
    for (size_t end = n - 1; end > 0; --end) {
        const uint32_t t = a[0];
        a[0] = a[end];
        a[end] = t;
        sift_down_u32(a, 0, end);
    }
}

}  // namespace dffd

#endif
