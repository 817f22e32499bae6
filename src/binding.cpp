// dffd: the binding's byte stream (see include/dffd/dffd.h). Version 1, all little-endian:
//
//   offset  type       field
//   0       char[8]    magic "DFFDBIND"
//   8       u32        version (1)
//   12      u32        flags: bit 0 corners added, bit 1 triangles present, bit 2 16-bit
//                      indices (col and triangles as u16: set when N and M are below 65536)
//   16      u32        n_vertices (N)
//   20      u32        n_controls (M, corners included)
//   24      u32        n_mesh_controls
//   28      u32        n_entries (E)
//   32      u32        n_triangles (T)
//   36      u32        reserved, 0 (version 2: the number of levels L, 2 to 4)
//   40      f64        box_scale (0 without corners)
//           version 2 only, L times: u32 the level's control points, u32 its mesh controls
//   48 (+8L) u32[N+1]  row_start
//           u32/u16[E] col
//           0-7 zero bytes to the next multiple of 8
//           f64[E]     weight
//           f64[3N]    rest positions
//           f64[3M]    control rest positions
//           u32/u16[3T] triangles
//           0-7 zero bytes to the next multiple of 8
//   end-8   u64        FNV-1a 64 of every byte before it
//
// Version 2 is a coarse-to-fine fit's merged binding (dffd_levels_merge): L levels of control
// points one after the other, each vertex's row an entry range per level. A binding of one level
// is always written as version 1.
//
// So a binding costs 10 bytes per natural neighbour (12 with 32-bit indices) plus 28 bytes per
// vertex and 6 (12) per triangle.
#include <math.h>
#include <string.h>

#include "dffd/dffd.h"
#include "error.h"
#include "object.h"

namespace {

constexpr char kMagic[8] = {'D', 'F', 'F', 'D', 'B', 'I', 'N', 'D'};
constexpr uint32_t kVersion = 1, kVersionLevels = 2;
constexpr uint32_t kFlagCorners = 1u, kFlagTriangles = 2u, kFlagShort = 4u;
constexpr size_t kHeader = 48;

struct Counts {
    uint32_t flags, n, m, mesh_m, e, t;
    double box_scale;
    uint32_t levels = 1;  // version 2: the level table
    uint32_t level_m[DFFD_BINDING_MAX_LEVELS] = {0, 0, 0, 0};
    uint32_t level_mesh[DFFD_BINDING_MAX_LEVELS] = {0, 0, 0, 0};
};

uint64_t pad8(uint64_t x) { return (x + 7) & ~(uint64_t)7; }

bool short_indices(uint32_t n, uint32_t m) { return n <= 0xffffu && m <= 0xffffu; }

// Where each section of a stream with these counts starts (64-bit: no overflow for 32-bit counts).
struct Offsets {
    uint64_t index_bytes;  // of a column or a triangle's vertex: 2 or 4
    uint64_t rows, cols, weights, rest, control_rest, triangles, checksum, size;
    explicit Offsets(const Counts& c) {
        index_bytes = (c.flags & kFlagShort) ? 2 : 4;
        rows = kHeader + (c.levels > 1 ? 8ull * c.levels : 0);
        cols = rows + 4ull * ((uint64_t)c.n + 1);
        weights = pad8(cols + index_bytes * c.e);
        rest = weights + 8ull * c.e;
        control_rest = rest + 24ull * c.n;
        triangles = control_rest + 24ull * c.m;
        checksum = pad8(triangles + 3 * index_bytes * c.t);
        size = checksum + 8;
    }
};

// Total stream size for these counts.
uint64_t stream_size(const Counts& c) { return Offsets(c).size; }

// Header fields (offsets in the stream).
constexpr uint64_t kAtVersion = 8, kAtFlags = 12, kAtCounts = 16, kAtReserved = 36, kAtBoxScale = 40;

dffd_status corrupt(dffd_error* err, const char* why, uint64_t offset) {
    return dffd::fail(err, DFFD_ERR_CORRUPT, why, DFFD_ITEM_OFFSET, offset);
}

uint64_t fnv1a(const unsigned char* p, size_t n) {
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

struct Writer {
    unsigned char* p;
    void u16(uint32_t v) {
        *p++ = (unsigned char)v;
        *p++ = (unsigned char)(v >> 8);
    }
    void u32(uint32_t v) {
        for (int i = 0; i < 4; ++i) *p++ = (unsigned char)(v >> (8 * i));
    }
    void u64(uint64_t v) {
        for (int i = 0; i < 8; ++i) *p++ = (unsigned char)(v >> (8 * i));
    }
    void f64(double d) {
        uint64_t v;
        memcpy(&v, &d, 8);
        u64(v);
    }
    void pad(const unsigned char* base) {
        while ((size_t)(p - base) % 8) *p++ = 0;
    }
};

struct Reader {
    const unsigned char* p;
    uint32_t u16() {
        const uint32_t v = (uint32_t)p[0] | ((uint32_t)p[1] << 8);
        p += 2;
        return v;
    }
    uint32_t u32() {
        uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v |= (uint32_t)p[i] << (8 * i);
        p += 4;
        return v;
    }
    uint64_t u64() {
        uint64_t v = 0;
        for (int i = 0; i < 8; ++i) v |= (uint64_t)p[i] << (8 * i);
        p += 8;
        return v;
    }
    double f64() {
        const uint64_t v = u64();
        double d;
        memcpy(&d, &v, 8);
        return d;
    }
    // Skips to the next multiple of 8. The writer pads with zeros and the checksum covers the
    // padding, so any other byte there is a corrupt stream (a load must reproduce on save the
    // very bytes it read). Returns false on a nonzero byte.
    bool pad(const unsigned char* base) {
        bool zero = true;
        while ((size_t)(p - base) % 8) zero &= *p++ == 0;
        return zero;
    }
};

dffd_status read_header(const unsigned char* data, size_t size, Counts* c, dffd_error* err) {
    if (!data || size < kHeader + 8) return corrupt(err, "truncated: shorter than the header", data ? size : 0);
    if (memcmp(data, kMagic, 8) != 0) return corrupt(err, "not a dffd binding (bad magic)", 0);
    Reader r{data + kAtVersion};
    const uint32_t version = r.u32();
    if (version != kVersion && version != kVersionLevels) return corrupt(err, "unknown binding version", kAtVersion);
    c->flags = r.u32();
    c->n = r.u32();
    c->m = r.u32();
    c->mesh_m = r.u32();
    c->e = r.u32();
    c->t = r.u32();
    const uint32_t reserved = r.u32();
    c->box_scale = r.f64();
    if (version == kVersion && reserved != 0) return corrupt(err, "unknown header fields", kAtReserved);
    if (version == kVersionLevels && (reserved < 2 || reserved > DFFD_BINDING_MAX_LEVELS))
        return corrupt(err, "a merged binding's level count not in 2..4", kAtReserved);
    if ((c->flags & ~(kFlagCorners | kFlagTriangles | kFlagShort)) != 0)
        return corrupt(err, "unknown header fields", kAtFlags);
    c->levels = version == kVersion ? 1 : reserved;
    if (c->levels > 1) {
        if (size < kHeader + 8ull * c->levels + 8) return corrupt(err, "truncated: shorter than the header", size);
        for (uint32_t k = 0; k < c->levels; ++k) {
            c->level_m[k] = r.u32();
            c->level_mesh[k] = r.u32();
        }
    } else {
        c->level_m[0] = c->m;
        c->level_mesh[0] = c->mesh_m;
    }
    const uint64_t want = stream_size(*c);
    if (want > size) return corrupt(err, "truncated: shorter than its counts say", size);
    if (want < size) return corrupt(err, "longer than its counts say", want);
    return DFFD_OK;
}

// The checks of a load after the header: the checksum, the counts' consistency and the limits,
// then the content (read into b).
dffd_status load(dffd_binding* b, const unsigned char* data, size_t size, Counts& c, dffd_error* err) {
    dffd_status st = read_header(data, size, &c, err);
    if (st != DFFD_OK) return st;
    const Offsets at(c);
    if (fnv1a(data, size - 8) != Reader{data + size - 8}.u64())
        return dffd::fail(err, DFFD_ERR_CORRUPT, "checksum mismatch (the file is corrupt)");  // somewhere
    const bool corners = (c.flags & kFlagCorners) != 0;
    if (c.n == 0 || c.m < 4 || c.mesh_m > c.m || ((c.flags & kFlagTriangles) != 0) != (c.t != 0) ||
        ((c.flags & kFlagShort) != 0) != short_indices(c.n, c.m))
        return corrupt(err, "inconsistent counts in the header", kAtFlags);
    {
        // Each level: its control mesh and, with the corners, 8 more; the levels fill the controls.
        uint64_t sum = 0;
        for (uint32_t k = 0; k < c.levels; ++k) {
            if (c.level_m[k] < 4 || c.level_mesh[k] > c.level_m[k] ||
                (corners ? c.level_m[k] - c.level_mesh[k] != 8 : c.level_m[k] != c.level_mesh[k]))
                return corrupt(err, "inconsistent counts in the header", c.levels > 1 ? kHeader + 8ull * k : kAtFlags);
            sum += c.level_m[k];
        }
        if (sum != c.m || c.level_mesh[0] != c.mesh_m)
            return corrupt(err, "inconsistent counts in the header", c.levels > 1 ? kHeader : kAtFlags);
    }
    if (!(corners ? c.box_scale > 1.0 && isfinite(c.box_scale) : c.box_scale == 0.0))
        return corrupt(err, "inconsistent counts in the header", kAtBoxScale);
    if (c.n > b->limits.max_vertices || c.m > b->limits.max_controls || c.e > b->limits.max_entries ||
        c.t > b->limits.max_triangles)
        return dffd::fail(err, DFFD_ERR_CAPACITY, "larger than the binding's limits", DFFD_ITEM_OFFSET, kAtCounts);
    Reader r{data + at.rows};
    for (uint32_t k = 0; k <= c.n; ++k) b->row_start[k] = r.u32();
    const bool shorts = (c.flags & kFlagShort) != 0;
    for (uint32_t e = 0; e < c.e; ++e) b->col[e] = shorts ? r.u16() : r.u32();
    const uint64_t pad1 = at.cols + at.index_bytes * c.e;
    const bool zero1 = r.pad(data);
    for (uint32_t e = 0; e < c.e; ++e) b->weight[e] = r.f64();
    for (size_t i = 0; i < 3 * (size_t)c.n; ++i) b->rest[i] = r.f64();
    for (size_t i = 0; i < 3 * (size_t)c.m; ++i) b->control_rest[i] = r.f64();
    for (size_t i = 0; i < 3 * (size_t)c.t; ++i) b->triangles[i] = shorts ? r.u16() : r.u32();
    const uint64_t pad2 = at.triangles + 3 * at.index_bytes * c.t;
    const bool zero2 = r.pad(data);
    if (!zero1 || !zero2) return corrupt(err, "nonzero padding bytes", zero1 ? pad2 : pad1);
    // Content checks: a stream with a valid checksum may still come from a buggy writer.
    if (b->row_start[0] != 0 || b->row_start[c.n] != c.e)
        return corrupt(err, "row starts do not span the entries", at.rows + (b->row_start[0] != 0 ? 0 : 4ull * c.n));
    for (uint32_t k = 0; k < c.n; ++k) {
        const uint32_t a = b->row_start[k], z = b->row_start[k + 1];
        if (z < a || z > c.e) return corrupt(err, "row starts out of order", at.rows + 4ull * (k + 1));
        // The row's entries of each level (its control points' range) sum to 1.
        double sum = 0.0;
        uint32_t level = 0, level_end = c.level_m[0];
        for (uint32_t e = a; e <= z; ++e) {
            if (e < z && (b->col[e] >= c.m || (e > a && b->col[e] <= b->col[e - 1])))
                return corrupt(err, "column out of range or out of order", at.cols + at.index_bytes * e);
            while (e == z ? level < c.levels : b->col[e] >= level_end) {
                if (!(fabs(sum - 1.0) <= 1e-9))
                    return corrupt(err, "a row's weights do not sum to 1", at.weights + 8ull * (e > a ? e - 1 : a));
                sum = 0.0;
                if (++level < c.levels) level_end += c.level_m[level];
            }
            if (e == z) break;
            if (!(b->weight[e] >= 0.0) || !(b->weight[e] <= 1.0))
                return corrupt(err, "weight not in [0, 1]", at.weights + 8ull * e);
            sum += b->weight[e];
        }
    }
    for (size_t i = 0; i < 3 * (size_t)c.n; ++i)
        if (!isfinite(b->rest[i])) return corrupt(err, "non-finite rest position", at.rest + 8ull * i);
    for (size_t i = 0; i < 3 * (size_t)c.m; ++i)
        if (!isfinite(b->control_rest[i]))
            return corrupt(err, "non-finite control position", at.control_rest + 8ull * i);
    for (size_t i = 0; i < 3 * (size_t)c.t; ++i)
        if (b->triangles[i] >= c.n)
            return corrupt(err, "triangle index out of range", at.triangles + at.index_bytes * i);
    return DFFD_OK;
}

}  // namespace

extern "C" {

size_t dffd_binding_serialized_size(const dffd_binding* b) {
    if (dffd::init_state(b) != DFFD_OK) return 0;
    const uint32_t flags = short_indices(b->n_vertices, b->n_controls) ? kFlagShort : 0u;
    Counts c{flags, b->n_vertices, b->n_controls, b->n_mesh_controls, b->n_entries,
             b->n_triangles, b->box_scale};
    c.levels = b->n_levels > 1 ? b->n_levels : 1;
    return (size_t)stream_size(c);
}

dffd_status dffd_binding_save(const dffd_binding* b, unsigned char* out, size_t capacity,
                              size_t* written) {
    if (written) *written = 0;
    if (!b || !out) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(b);
    if (b->n_vertices == 0) return DFFD_ERR_STATE;  // empty: nothing frozen or loaded
    const size_t size = dffd_binding_serialized_size(b);
    if (capacity < size) return DFFD_ERR_CAPACITY;
    Writer w{out};
    memcpy(w.p, kMagic, 8);
    w.p += 8;
    const bool levels = b->n_levels > 1;
    if (levels && b->n_levels > DFFD_BINDING_MAX_LEVELS) return DFFD_ERR_INVALID_ARGUMENT;
    w.u32(levels ? kVersionLevels : kVersion);
    const bool shorts = short_indices(b->n_vertices, b->n_controls);
    w.u32((b->flags & DFFD_BINDING_CORNERS ? kFlagCorners : 0u) |
          (b->n_triangles ? kFlagTriangles : 0u) | (shorts ? kFlagShort : 0u));
    w.u32(b->n_vertices);
    w.u32(b->n_controls);
    w.u32(b->n_mesh_controls);
    w.u32(b->n_entries);
    w.u32(b->n_triangles);
    w.u32(levels ? b->n_levels : 0);
    w.f64(b->box_scale);
    if (levels)
        for (uint32_t k = 0; k < b->n_levels; ++k) {
            w.u32(b->level_controls[k]);
            w.u32(b->level_mesh_controls[k]);
        }
    for (uint32_t k = 0; k <= b->n_vertices; ++k) w.u32(b->row_start[k]);
    for (uint32_t e = 0; e < b->n_entries; ++e) shorts ? w.u16(b->col[e]) : w.u32(b->col[e]);
    w.pad(out);
    for (uint32_t e = 0; e < b->n_entries; ++e) w.f64(b->weight[e]);
    for (size_t i = 0; i < 3 * (size_t)b->n_vertices; ++i) w.f64(b->rest[i]);
    for (size_t i = 0; i < 3 * (size_t)b->n_controls; ++i) w.f64(b->control_rest[i]);
    for (size_t i = 0; i < 3 * (size_t)b->n_triangles; ++i)
        shorts ? w.u16(b->triangles[i]) : w.u32(b->triangles[i]);
    w.pad(out);
    w.u64(fnv1a(out, (size_t)(w.p - out)));
    if (written) *written = (size_t)(w.p - out);
    return DFFD_OK;
}

dffd_status dffd_binding_peek(const unsigned char* data, size_t size, dffd_binding_limits* needed,
                              dffd_error* err) {
    dffd::error_clear(err);
    if (!needed) return dffd::error_finish(err, dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer"));
    Counts c;
    const dffd_status st = read_header(data, size, &c, err);
    if (st != DFFD_OK) return dffd::error_finish(err, st);
    needed->max_vertices = c.n;
    needed->max_controls = c.m;
    needed->max_entries = c.e;
    needed->max_triangles = c.t;
    return DFFD_OK;
}

dffd_status dffd_binding_load(dffd_binding* b, const unsigned char* data, size_t size, dffd_error* err) {
    dffd::error_clear(err);
    if (!b) return dffd::error_finish(err, dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer"));
    if (const dffd_status st = dffd::init_state(b); st != DFFD_OK) return dffd::error_finish(err, st);
    b->n_vertices = b->n_controls = b->n_mesh_controls = b->n_entries = b->n_triangles = 0;
    Counts c;
    const dffd_status st = load(b, data, size, c, err);
    if (st != DFFD_OK) {
        b->row_start[0] = 0;
        return dffd::error_finish(err, st);
    }
    b->n_vertices = c.n;
    b->n_controls = c.m;
    b->n_mesh_controls = c.mesh_m;
    b->n_entries = c.e;
    b->n_triangles = c.t;
    b->flags = (c.flags & kFlagCorners) ? DFFD_BINDING_CORNERS : 0u;
    b->box_scale = c.box_scale;
    b->n_levels = c.levels;
    for (uint32_t k = 0; k < DFFD_BINDING_MAX_LEVELS; ++k) {
        b->level_controls[k] = k < c.levels ? c.level_m[k] : 0;
        b->level_mesh_controls[k] = k < c.levels ? c.level_mesh[k] : 0;
    }
    return DFFD_OK;
}

}  // extern "C"
