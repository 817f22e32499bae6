// libFuzzer target: the binding stream loader (dffd_binding_peek, dffd_binding_load).
//
// Each input is loaded twice: as it is, and with its last 8 bytes replaced by the FNV-1a checksum
// of the rest. Without the second load almost every mutation would stop at the checksum and the
// content checks behind it would never run. A load that succeeds must give a binding that
// satisfies the documented invariants and saves back to exactly the bytes it was loaded from.
//
// The oracle fails on a false failure too (issue 14): judge() decides from the bytes alone,
// by the stream format (src/binding.cpp's table) and the binding's documented invariants
// (dffd.h), whether the header is one peek must accept and whether the stream is one load must
// accept; peek and load must agree with it both ways. Then the input drives a generator of a
// valid binding, encoded here (not by dffd_binding_save): it must load, and save back to the
// same bytes.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "dffd/dffd.h"
#include "fuzz_binding_check.h"
#include "fuzz_check.h"
#include "fuzz_gen.h"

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

// ---------------------------------------------------------------------------------------------
// The independent verdict. Little-endian: magic "DFFDBIND", u32 version 1 or 2, u32 flags
// (1 corners, 2 triangles, 4 16-bit indices; no other bit), u32 N, M, mesh M, E, T, u32 reserved
// (version 1: 0; version 2: the level count L, 2 to 4), f64 box_scale; version 2: L times u32
// the level's control points, u32 its mesh controls; u32 row_start[N + 1], col[E] (u16 or u32), zeros to a multiple of 8, f64
// weight[E], rest[3N], control_rest[3M], triangles[3T] (u16 or u32), zeros to a multiple of 8,
// u64 FNV-1a of all that.

uint64_t le(const unsigned char* p, int n) {
    uint64_t v = 0;
    for (int i = n; i-- > 0;) v = v << 8 | p[i];
    return v;
}

double le_f64(const unsigned char* p) {
    const uint64_t u = le(p, 8);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
}

uint64_t round8(uint64_t x) { return (x + 7) / 8 * 8; }

struct Verdict {
    bool header = false;  // peek must accept
    bool stream = false;  // load must accept
    dffd_binding_limits need{};
};

Verdict judge(const unsigned char* d, size_t size) {
    Verdict v;
    if (size < 56 || std::memcmp(d, "DFFDBIND", 8) != 0) return v;
    const uint64_t version = le(d + 8, 4), reserved = le(d + 36, 4);
    if (version != 1 && version != 2) return v;
    if (version == 1 ? reserved != 0 : reserved < 2 || reserved > DFFD_BINDING_MAX_LEVELS) return v;
    const uint64_t flags = le(d + 12, 4), n = le(d + 16, 4), m = le(d + 20, 4), mesh_m = le(d + 24, 4),
                   e = le(d + 28, 4), t = le(d + 32, 4);
    if ((flags & ~7ull) != 0) return v;
    // Version 2: the level table (control points, mesh controls per level) after the header.
    const uint64_t levels = version == 1 ? 1 : reserved, header = version == 1 ? 48 : 48 + 8 * levels;
    if (size < header + 8) return v;
    uint64_t level_m[DFFD_BINDING_MAX_LEVELS] = {m}, level_mesh[DFFD_BINDING_MAX_LEVELS] = {mesh_m};
    if (version == 2)
        for (uint64_t k = 0; k < levels; ++k) {
            level_m[k] = le(d + 48 + 8 * k, 4);
            level_mesh[k] = le(d + 52 + 8 * k, 4);
        }
    const uint64_t w = (flags & 4) ? 2 : 4;
    const uint64_t cols_end = header + 4 * (n + 1) + w * e, values = round8(cols_end);
    const uint64_t tris_end = values + 8 * e + 24 * n + 24 * m + 3 * w * t, sum_at = round8(tris_end);
    if (sum_at + 8 != size) return v;
    v.header = true;
    v.need.max_vertices = static_cast<uint32_t>(n);
    v.need.max_controls = static_cast<uint32_t>(m);
    v.need.max_entries = static_cast<uint32_t>(e);
    v.need.max_triangles = static_cast<uint32_t>(t);
    // The checksum, the counts' consistency, then the content.
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < size - 8; ++i) h = (h ^ d[i]) * 1099511628211ull;
    if (h != le(d + size - 8, 8)) return v;
    const bool corners = flags & 1;
    const double box_scale = le_f64(d + 40);
    if (n == 0 || m < 4 || mesh_m > m) return v;
    // Each level: at least 4 control points, its mesh's and (with corners) 8 more; the levels'
    // control points add up to M and level 0's mesh controls are the header's.
    uint64_t level_sum = 0;
    for (uint64_t k = 0; k < levels; ++k) {
        if (level_m[k] < 4 || level_mesh[k] > level_m[k]) return v;
        if (corners ? level_m[k] - level_mesh[k] != 8 : level_m[k] != level_mesh[k]) return v;
        level_sum += level_m[k];
    }
    if (level_sum != m || level_mesh[0] != mesh_m) return v;
    if (((flags & 2) != 0) != (t != 0) || ((flags & 4) != 0) != (n <= 65535 && m <= 65535)) return v;
    if (corners ? !(box_scale > 1.0 && std::isfinite(box_scale)) : box_scale != 0.0) return v;
    for (uint64_t i = cols_end; i < values; ++i)
        if (d[i]) return v;
    for (uint64_t i = tris_end; i < sum_at; ++i)
        if (d[i]) return v;
    const unsigned char* rows = d + header;
    const unsigned char* cols = rows + 4 * (n + 1);
    const unsigned char* weights = d + values;
    if (le(rows, 4) != 0 || le(rows + 4 * n, 4) != e) return v;
    for (uint64_t k = 0; k < n; ++k) {
        const uint64_t a = le(rows + 4 * k, 4), z = le(rows + 4 * (k + 1), 4);
        if (z < a || z > e) return v;
        for (uint64_t j = a; j < z; ++j) {
            const uint64_t col = le(cols + w * j, static_cast<int>(w));
            if (col >= m || (j > a && col <= le(cols + w * (j - 1), static_cast<int>(w)))) return v;
            const double wt = le_f64(weights + 8 * j);
            if (!(wt >= 0.0 && wt <= 1.0)) return v;
        }
        // Each level's entries of the row (its columns' range) sum to 1, added in row order.
        uint64_t first = 0;
        for (uint64_t l = 0; l < levels; ++l) {
            double sum = 0;
            for (uint64_t j = a; j < z; ++j) {
                const uint64_t col = le(cols + w * j, static_cast<int>(w));
                if (col >= first && col < first + level_m[l]) sum += le_f64(weights + 8 * j);
            }
            if (!(std::fabs(sum - 1.0) <= 1e-9)) return v;
            first += level_m[l];
        }
    }
    const unsigned char* positions = weights + 8 * e;
    for (uint64_t i = 0; i < 3 * (n + m); ++i)
        if (!std::isfinite(le_f64(positions + 8 * i))) return v;
    const unsigned char* tris = positions + 24 * (n + m);
    for (uint64_t i = 0; i < 3 * t; ++i)
        if (le(tris + w * i, static_cast<int>(w)) >= n) return v;
    v.stream = true;
    return v;
}

// The limits init accepts (at least 1 vertex, 4 controls, 1 entry) that cover `need`.
dffd_binding_limits usable(dffd_binding_limits l) {
    if (l.max_vertices < 1) l.max_vertices = 1;
    if (l.max_controls < 4) l.max_controls = 4;
    if (l.max_entries < 1) l.max_entries = 1;
    return l;
}

void load_one(const unsigned char* data, size_t size) {
    const Verdict verdict = judge(data, size);
    dffd_binding_limits need;
    dffd_error detail;
    const dffd_status peeked = dffd_binding_peek(data, size, &need, &detail);
    FUZZ_CHECK(detail.message != nullptr && detail.status == peeked);
    FUZZ_CHECK((peeked == DFFD_OK) == verdict.header);
    if (peeked != DFFD_OK) {
        FUZZ_CHECK(peeked == DFFD_ERR_CORRUPT);
        return;
    }
    FUZZ_CHECK(need.max_vertices == verdict.need.max_vertices && need.max_controls == verdict.need.max_controls &&
               need.max_entries == verdict.need.max_entries && need.max_triangles == verdict.need.max_triangles);
    const dffd_binding_limits lim = usable(need);
    const size_t bytes = dffd_binding_size(&lim);
    if (bytes == 0 || bytes > kMaxBindingBytes) return;
    fuzz::Arena a(bytes);
    dffd_binding b;
    FUZZ_CHECK(dffd_binding_init(&b, &a.arena, &lim) == DFFD_OK);
    const dffd_status st = dffd_binding_load(&b, data, size, &detail);
    FUZZ_CHECK(detail.message != nullptr && detail.status == st);
    FUZZ_CHECK((st == DFFD_OK) == verdict.stream);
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

// ---------------------------------------------------------------------------------------------
// A valid binding from the choices, encoded by the format above: 1 to 12 vertices, 4 to 16
// controls (with or without the 8 corners), rows of 1 to 5 increasing columns whose weights are
// multiples of 2^-20 summing to exactly 1, finite positions, 0 to 6 triangles.

struct Stream {
    std::vector<unsigned char> b;
    void u(uint64_t v, int n) {
        for (int i = 0; i < n; ++i) b.push_back(static_cast<unsigned char>(v >> (8 * i)));
    }
    void f(double d) {
        uint64_t v;
        std::memcpy(&v, &d, 8);
        u(v, 8);
    }
    void pad() {
        while (b.size() % 8) b.push_back(0);
    }
};

std::vector<unsigned char> generate(fuzz::Choices& c) {
    const bool corners = c.one_in(2);
    const uint32_t n = 1 + c.below(12), mesh_m = (corners ? 0 : 4) + c.below(9), m = mesh_m + (corners ? 8 : 0);
    const uint32_t t = c.one_in(2) ? c.below(7) : 0;
    std::vector<uint32_t> rows{0}, cols;
    std::vector<double> weights;
    for (uint32_t k = 0; k < n; ++k) {
        std::vector<uint32_t> picked;
        for (uint32_t j = 0; j < m; ++j)
            if (c.one_in(4)) picked.push_back(j);
        if (picked.empty()) picked.push_back(c.below(m));
        if (picked.size() > 5) picked.resize(5);
        uint32_t left = 1u << 20;
        for (size_t j = 0; j < picked.size(); ++j) {
            const uint32_t part = j + 1 == picked.size() ? left : c.below(left + 1);
            left -= part;
            cols.push_back(picked[j]);
            weights.push_back(std::ldexp(static_cast<double>(part), -20));
        }
        rows.push_back(static_cast<uint32_t>(cols.size()));
    }
    const uint32_t e = static_cast<uint32_t>(cols.size());
    Stream s;
    for (char ch : std::string("DFFDBIND")) s.b.push_back(static_cast<unsigned char>(ch));
    s.u(1, 4);
    s.u((corners ? 1u : 0u) | (t ? 2u : 0u) | 4u, 4);  // n, m < 65536: 16-bit indices
    for (uint32_t v : {n, m, mesh_m, e, t, 0u}) s.u(v, 4);
    s.f(corners ? 1.0 + std::ldexp(static_cast<double>(1 + c.below(255)), -6) : 0.0);
    for (uint32_t r : rows) s.u(r, 4);
    for (uint32_t col : cols) s.u(col, 2);
    s.pad();
    for (double wt : weights) s.f(wt);
    for (uint32_t i = 0; i < 3 * (n + m); ++i) s.f(fuzz::real(c).value);
    for (uint32_t i = 0; i < 3 * t; ++i) s.u(c.below(n), 2);
    s.pad();
    uint64_t h = 1469598103934665603ull;
    for (unsigned char byte : s.b) h = (h ^ byte) * 1099511628211ull;
    s.u(h, 8);
    return s.b;
}

void check_generated(fuzz::Choices& c) {
    const std::vector<unsigned char> stream = generate(c);
    FUZZ_CHECK(judge(stream.data(), stream.size()).stream);
    dffd_binding_limits need;
    FUZZ_CHECK(dffd_binding_peek(stream.data(), stream.size(), &need, nullptr) == DFFD_OK);
    fuzz::Arena a(dffd_binding_size(&need));
    dffd_binding b;
    FUZZ_CHECK(dffd_binding_init(&b, &a.arena, &need) == DFFD_OK);
    if (dffd_binding_load(&b, stream.data(), stream.size(), nullptr) != DFFD_OK)
        FUZZ_FAIL("false failure: a valid binding stream refused");
    fuzz::check_binding(b);
    FUZZ_CHECK(fuzz::check_round_trip(b) == stream);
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
    fuzz::Choices c(data, size);
    check_generated(c);
    return 0;
}
