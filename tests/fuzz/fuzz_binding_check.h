// Invariants of a binding (dffd.h), shared by fuzz_binding (bindings loaded from a stream) and
// fuzz_geometry (bindings made by dffd_freeze).
#ifndef DFFD_TESTS_FUZZ_BINDING_CHECK_H
#define DFFD_TESTS_FUZZ_BINDING_CHECK_H

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "dffd/dffd.h"
#include "fuzz_check.h"

namespace fuzz {

// A byte buffer with an arena over it (the slack covers a misaligned start).
struct Arena {
    std::vector<unsigned char> mem;
    dffd_arena arena;
    explicit Arena(size_t bytes) : mem(bytes + DFFD_ARENA_ALIGN) { dffd_arena_init(&arena, mem.data(), mem.size()); }
    Arena(const Arena&) = delete;
    Arena& operator=(const Arena&) = delete;
};

// Rows in order and within the entries, columns increasing and below n_controls, weights finite,
// in [0, 1] and each level's (a freeze's binding has one; a merged one 2 to 4, dffd.h) summing to
// 1 (1e-9), the levels' control points adding up to n_controls, finite positions, triangle
// indices in range, and zero displacements giving the rest positions bit for bit.
inline void check_binding(const dffd_binding& b) {
    FUZZ_CHECK(b.n_vertices >= 1 && b.n_mesh_controls <= b.n_controls);
    FUZZ_CHECK(b.n_vertices <= b.limits.max_vertices && b.n_controls <= b.limits.max_controls &&
               b.n_entries <= b.limits.max_entries && b.n_triangles <= b.limits.max_triangles);
    FUZZ_CHECK(b.n_levels >= 1 && b.n_levels <= DFFD_BINDING_MAX_LEVELS);
    uint64_t level_sum = 0;
    for (uint32_t l = 0; l < b.n_levels; ++l) level_sum += b.level_controls[l];
    FUZZ_CHECK(level_sum == b.n_controls && b.level_mesh_controls[0] == b.n_mesh_controls);
    FUZZ_CHECK(b.row_start[0] == 0 && b.row_start[b.n_vertices] == b.n_entries);
    for (uint32_t k = 0; k < b.n_vertices; ++k) {
        const uint32_t a = b.row_start[k], z = b.row_start[k + 1];
        FUZZ_CHECK(a <= z && z <= b.n_entries);
        for (uint32_t e = a; e < z; ++e) {
            FUZZ_CHECK(b.col[e] < b.n_controls);
            FUZZ_CHECK(e == a || b.col[e] > b.col[e - 1]);
            FUZZ_CHECK(std::isfinite(b.weight[e]) && b.weight[e] >= 0.0 && b.weight[e] <= 1.0);
        }
        uint32_t first = 0;
        for (uint32_t l = 0; l < b.n_levels; ++l) {
            double sum = 0.0;
            for (uint32_t e = a; e < z; ++e)
                if (b.col[e] >= first && b.col[e] - first < b.level_controls[l]) sum += b.weight[e];
            FUZZ_CHECK(std::fabs(sum - 1.0) <= 1e-9);
            first += b.level_controls[l];
        }
    }
    for (size_t i = 0; i < 3 * (size_t)b.n_vertices; ++i) FUZZ_CHECK(std::isfinite(b.rest[i]));
    for (size_t i = 0; i < 3 * (size_t)b.n_controls; ++i) FUZZ_CHECK(std::isfinite(b.control_rest[i]));
    for (size_t i = 0; i < 3 * (size_t)b.n_triangles; ++i) FUZZ_CHECK(b.triangles[i] < b.n_vertices);

    std::vector<double> zero(3 * (size_t)b.n_controls, 0.0), out(3 * (size_t)b.n_vertices, 1.0);
    FUZZ_CHECK(dffd_deform(&b, zero.data(), out.data()) == DFFD_OK);
    FUZZ_CHECK(std::memcmp(out.data(), b.rest, sizeof(double) * out.size()) == 0);
}

// Saves b (which must check out), and checks that the stream peeks to b's counts, loads into a
// binding of exactly those limits and saves back to the same bytes. Returns the stream.
inline std::vector<unsigned char> check_round_trip(const dffd_binding& b) {
    const size_t bytes = dffd_binding_serialized_size(&b);
    std::vector<unsigned char> saved(bytes);
    size_t written = 0;
    FUZZ_CHECK(dffd_binding_save(&b, saved.data(), bytes, &written) == DFFD_OK && written == bytes);
    FUZZ_CHECK(dffd_binding_save(&b, saved.data(), bytes - 1, &written) == DFFD_ERR_CAPACITY && written == 0);
    dffd_binding_limits need;
    FUZZ_CHECK(dffd_binding_peek(saved.data(), bytes, &need, nullptr) == DFFD_OK);
    FUZZ_CHECK(need.max_vertices == b.n_vertices && need.max_controls == b.n_controls &&
               need.max_entries == b.n_entries && need.max_triangles == b.n_triangles);
    if (need.max_entries < 1) need.max_entries = 1;
    Arena a(dffd_binding_size(&need));
    dffd_binding c;
    FUZZ_CHECK(dffd_binding_init(&c, &a.arena, &need) == DFFD_OK);
    FUZZ_CHECK(dffd_binding_load(&c, saved.data(), bytes, nullptr) == DFFD_OK);
    std::vector<unsigned char> again(bytes);
    FUZZ_CHECK(dffd_binding_save(&c, again.data(), bytes, &written) == DFFD_OK && written == bytes);
    FUZZ_CHECK(again == saved);
    return saved;
}

}  // namespace fuzz

#endif
