// Heap accounting (dffd/heap_count.h): the wrapped C allocators forward to the real ones;
// operator new goes straight to the real malloc (counted once, not twice through the wrapper).
#include "dffd/heap_count.h"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
std::atomic<uint64_t> g_count{0};
inline void tick() { g_count.fetch_add(1, std::memory_order_relaxed); }
}  // namespace

extern "C" {
void* __real_malloc(size_t);
void* __real_calloc(size_t, size_t);
void* __real_realloc(void*, size_t);
void* __real_aligned_alloc(size_t, size_t);
int __real_posix_memalign(void**, size_t, size_t);
void* __real_memalign(size_t, size_t);

void* __wrap_malloc(size_t n) {
    tick();
    return __real_malloc(n);
}
void* __wrap_calloc(size_t a, size_t n) {
    tick();
    return __real_calloc(a, n);
}
void* __wrap_realloc(void* p, size_t n) {
    tick();
    return __real_realloc(p, n);
}
void* __wrap_aligned_alloc(size_t a, size_t n) {
    tick();
    return __real_aligned_alloc(a, n);
}
int __wrap_posix_memalign(void** p, size_t a, size_t n) {
    tick();
    return __real_posix_memalign(p, a, n);
}
void* __wrap_memalign(size_t a, size_t n) {
    tick();
    return __real_memalign(a, n);
}
}

namespace {
void* counted_new(size_t n) {
    tick();
    void* p = __real_malloc(n ? n : 1);
    if (!p) throw std::bad_alloc();
    return p;
}
void* counted_new_aligned(size_t n, std::align_val_t a) {
    tick();
    void* p = nullptr;
    const size_t al = (size_t)a < sizeof(void*) ? sizeof(void*) : (size_t)a;
    if (__real_posix_memalign(&p, al, n ? n : 1) != 0) throw std::bad_alloc();
    return p;
}
}  // namespace

void* operator new(size_t n) { return counted_new(n); }
void* operator new[](size_t n) { return counted_new(n); }
void* operator new(size_t n, const std::nothrow_t&) noexcept {
    tick();
    return __real_malloc(n ? n : 1);
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept {
    tick();
    return __real_malloc(n ? n : 1);
}
void* operator new(size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new[](size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { std::free(p); }

uint64_t dffd_platform_heap_allocations(void) { return g_count.load(std::memory_order_relaxed); }
