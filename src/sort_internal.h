// dffd: an in-place heapsort of 32-bit keys, for the core's few sorts: O(n log n) in the worst
// case, no recursion (std::sort's introsort recurses), no memory, the same order on every target;
// and the core's one selection and median (the fit's and ICP's robust weights).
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

// The k-th smallest of a[0 .. m) (m >= 1, k < m, no NaN), reordering a: Hoare's selection with a
// median-of-three pivot, iterative. (The value does not depend on the algorithm; the order a is
// left in does.)
inline double select_kth(double* a, uint32_t m, uint32_t k) {
    int64_t lo = 0, hi = (int64_t)m - 1;
    const int64_t kk = k;
    while (lo < hi) {
        const int64_t mid = lo + (hi - lo) / 2;
        if (a[mid] < a[lo]) { const double t = a[mid]; a[mid] = a[lo]; a[lo] = t; }
        if (a[hi] < a[lo]) { const double t = a[hi]; a[hi] = a[lo]; a[lo] = t; }
        if (a[hi] < a[mid]) { const double t = a[hi]; a[hi] = a[mid]; a[mid] = t; }
        const double pivot = a[mid];
        int64_t i = lo, j = hi;
        while (i <= j) {
            while (a[i] < pivot) ++i;
            while (a[j] > pivot) --j;
            if (i <= j) {
                const double t = a[i];
                a[i] = a[j];
                a[j] = t;
                ++i;
                --j;
            }
        }
        if (kk <= j)
            hi = j;
        else if (kk >= i)
            lo = i;
        else
            return a[kk];
    }
    return a[kk];
}

// The median of the core: the lower middle value, element (m - 1) / 2 of a[0 .. m) sorted (m >= 1),
// reordering a.
inline double median_lower(double* a, uint32_t m) { return select_kth(a, m, (m - 1) / 2); }

}  // namespace dffd

#endif
