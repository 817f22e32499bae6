// libFuzzer target: the binding stream loader (dffd_binding_peek, dffd_binding_load).
//
// Each input is loaded twice: as it is, and with its last 8 bytes replaced by the FNV-1a checksum
// of the rest. Without the second load almost every mutation would stop at the checksum and the
// content checks behind it would never run. A load that succeeds must give a binding that
// satisfies the documented invariants and saves back to exactly the bytes it was loaded from.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "dffd/dffd.h"
#include "fuzz_binding_check.h"
#include "fuzz_check.h"

namespace {

// Larger limits are refused before anything is allocated: the fuzzer is to find bugs, not the
// machine's memory size (the stream can claim up to 2^32 entries in its header).
constexpr size_t kMaxBindingBytes = 64u << 20;

// The stream's checksum (src/binding.cpp): FNV-1a 64 of every byte before the last 8.
uint64_t fnv1a(const unsigned char* p, size_t n) {
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

// The limits init accepts (at least 1 vertex, 4 controls, 1 entry) that cover `need`.
dffd_binding_limits usable(dffd_binding_limits l) {
    if (l.max_vertices < 1) l.max_vertices = 1;
    if (l.max_controls < 4) l.max_controls = 4;
    if (l.max_entries < 1) l.max_entries = 1;
    return l;
}

void load_one(const unsigned char* data, size_t size) {
    dffd_binding_limits need;
    dffd_error detail;
    const dffd_status peeked = dffd_binding_peek(data, size, &need, &detail);
    FUZZ_CHECK(detail.message != nullptr && detail.status == peeked);
    if (peeked != DFFD_OK) {
        FUZZ_CHECK(peeked == DFFD_ERR_CORRUPT);
        return;
    }
    const dffd_binding_limits lim = usable(need);
    const size_t bytes = dffd_binding_size(&lim);
    if (bytes == 0 || bytes > kMaxBindingBytes) return;
    fuzz::Arena a(bytes);
    dffd_binding b;
    FUZZ_CHECK(dffd_binding_init(&b, &a.arena, &lim) == DFFD_OK);
    const dffd_status st = dffd_binding_load(&b, data, size, &detail);
    FUZZ_CHECK(detail.message != nullptr && detail.status == st);
    if (st != DFFD_OK) {
        // The limits come from the stream itself, so only corruption can refuse it; a refused
        // load leaves the binding empty.
        FUZZ_CHECK(st == DFFD_ERR_CORRUPT);
        FUZZ_CHECK(b.n_vertices == 0 && b.n_entries == 0);
        return;
    }
    FUZZ_CHECK(b.n_vertices == need.max_vertices && b.n_controls == need.max_controls &&
               b.n_entries == need.max_entries && b.n_triangles == need.max_triangles);
    fuzz::check_binding(b);
    // Save gives back the very bytes that were loaded.
    const std::vector<unsigned char> saved = fuzz::check_round_trip(b);
    FUZZ_CHECK(saved.size() == size && std::memcmp(saved.data(), data, size) == 0);

    // One entry too few: the same stream must then be refused as too large, never overrun.
    if (need.max_entries > 1) {
        dffd_binding_limits small = lim;
        small.max_entries = need.max_entries - 1;
        fuzz::Arena a2(dffd_binding_size(&small));
        dffd_binding b2;
        FUZZ_CHECK(dffd_binding_init(&b2, &a2.arena, &small) == DFFD_OK);
        FUZZ_CHECK(dffd_binding_load(&b2, data, size, nullptr) == DFFD_ERR_CAPACITY);
        FUZZ_CHECK(b2.n_vertices == 0);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    load_one(data, size);
    if (size >= 8) {
        std::vector<unsigned char> fixed(data, data + size);
        const uint64_t h = fnv1a(fixed.data(), size - 8);
        for (int i = 0; i < 8; ++i) fixed[size - 8 + (size_t)i] = (unsigned char)(h >> (8 * i));
        if (std::memcmp(fixed.data(), data, size) != 0) load_one(fixed.data(), size);
    }
    return 0;
}
