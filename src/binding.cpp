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
//   36      u32        reserved, 0
//   40      f64        box_scale (0 without corners)
//   48      u32[N+1]   row_start
//           u32/u16[E] col
//           0-7 zero bytes to the next multiple of 8
//           f64[E]     weight
//           f64[3N]    rest positions
//           f64[3M]    control rest positions
//           u32/u16[3T] triangles
//           0-7 zero bytes to the next multiple of 8
//   end-8   u64        FNV-1a 64 of every byte before it
//
// So a binding costs 10 bytes per natural neighbour (12 with 32-bit indices) plus 28 bytes per
// vertex and 6 (12) per triangle.
#include <math.h>
#include <string.h>

#include "dffd/dffd.h"

namespace {

constexpr char kMagic[8] = {'D', 'F', 'F', 'D', 'B', 'I', 'N', 'D'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kFlagCorners = 1u, kFlagTriangles = 2u, kFlagShort = 4u;
constexpr size_t kHeader = 48;

struct Counts {
    uint32_t flags, n, m, mesh_m, e, t;
    double box_scale;
};

uint64_t pad8(uint64_t x) { return (x + 7) & ~(uint64_t)7; }

bool short_indices(uint32_t n, uint32_t m) { return n <= 0xffffu && m <= 0xffffu; }

// Total stream size for these counts (64-bit: no overflow for 32-bit counts).
uint64_t stream_size(const Counts& c) {
    const uint64_t w = (c.flags & kFlagShort) ? 2 : 4;
    uint64_t s = kHeader + 4ull * ((uint64_t)c.n + 1) + w * c.e;
    s = pad8(s);
    s += 8ull * c.e + 24ull * c.n + 24ull * c.m + 3 * w * c.t;
    s = pad8(s);
    return s + 8;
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

dffd_status read_header(const unsigned char* data, size_t size, Counts* c, const char** why) {
    if (!data || size < kHeader + 8) {
        *why = "truncated: shorter than the header";
        return DFFD_ERR_CORRUPT;
    }
    if (memcmp(data, kMagic, 8) != 0) {
        *why = "not a dffd binding (bad magic)";
        return DFFD_ERR_CORRUPT;
    }
    Reader r{data + 8};
    if (r.u32() != kVersion) {
        *why = "unknown binding version";
        return DFFD_ERR_CORRUPT;
    }
    c->flags = r.u32();
    c->n = r.u32();
    c->m = r.u32();
    c->mesh_m = r.u32();
    c->e = r.u32();
    c->t = r.u32();
    const uint32_t reserved = r.u32();
    c->box_scale = r.f64();
    if (reserved != 0 || (c->flags & ~(kFlagCorners | kFlagTriangles | kFlagShort)) != 0) {
        *why = "unknown header fields";
        return DFFD_ERR_CORRUPT;
    }
    if (stream_size(*c) != size) {
        *why = stream_size(*c) > size ? "truncated: shorter than its counts say"
                                      : "longer than its counts say";
        return DFFD_ERR_CORRUPT;
    }
    return DFFD_OK;
}

}  // namespace

extern "C" {

size_t dffd_binding_serialized_size(const dffd_binding* b) {
    if (!b) return 0;
    const uint32_t flags = short_indices(b->n_vertices, b->n_controls) ? kFlagShort : 0u;
    Counts c{flags, b->n_vertices, b->n_controls, b->n_mesh_controls, b->n_entries,
             b->n_triangles, b->box_scale};
    return (size_t)stream_size(c);
}

dffd_status dffd_binding_save(const dffd_binding* b, unsigned char* out, size_t capacity,
                              size_t* written) {
    if (written) *written = 0;
    if (!b || !out) return DFFD_ERR_INVALID_ARGUMENT;
    if (b->n_vertices == 0) return DFFD_ERR_STATE;
    const size_t size = dffd_binding_serialized_size(b);
    if (capacity < size) return DFFD_ERR_CAPACITY;
    Writer w{out};
    memcpy(w.p, kMagic, 8);
    w.p += 8;
    w.u32(kVersion);
    const bool shorts = short_indices(b->n_vertices, b->n_controls);
    w.u32((b->flags & DFFD_BINDING_CORNERS ? kFlagCorners : 0u) |
          (b->n_triangles ? kFlagTriangles : 0u) | (shorts ? kFlagShort : 0u));
    w.u32(b->n_vertices);
    w.u32(b->n_controls);
    w.u32(b->n_mesh_controls);
    w.u32(b->n_entries);
    w.u32(b->n_triangles);
    w.u32(0);
    w.f64(b->box_scale);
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
                              const char** detail) {
    if (detail) *detail = "ok";
    if (!needed) return DFFD_ERR_INVALID_ARGUMENT;
    Counts c;
    const char* why = nullptr;
    const dffd_status st = read_header(data, size, &c, &why);
    if (st != DFFD_OK) {
        if (detail) *detail = why;
        return st;
    }
    needed->max_vertices = c.n;
    needed->max_controls = c.m;
    needed->max_entries = c.e;
    needed->max_triangles = c.t;
    return DFFD_OK;
}

dffd_status dffd_binding_load(dffd_binding* b, const unsigned char* data, size_t size,
                              const char** detail) {
    const char* why = "ok";
    if (detail) *detail = why;
    if (!b) return DFFD_ERR_INVALID_ARGUMENT;
    if (!b->row_start) return DFFD_ERR_STATE;
    b->n_vertices = b->n_controls = b->n_mesh_controls = b->n_entries = b->n_triangles = 0;
    Counts c;
    dffd_status st = read_header(data, size, &c, &why);
    if (st == DFFD_OK && fnv1a(data, size - 8) != Reader{data + size - 8}.u64()) {
        why = "checksum mismatch (the file is corrupt)";
        st = DFFD_ERR_CORRUPT;
    }
    if (st == DFFD_OK) {
        const bool corners = (c.flags & kFlagCorners) != 0;
        if (c.n == 0 || c.m < 4 || c.mesh_m > c.m || (corners ? c.m - c.mesh_m != 8 : c.m != c.mesh_m) ||
            ((c.flags & kFlagTriangles) != 0) != (c.t != 0) ||
            ((c.flags & kFlagShort) != 0) != short_indices(c.n, c.m) ||
            !(corners ? c.box_scale > 1.0 && isfinite(c.box_scale) : c.box_scale == 0.0)) {
            why = "inconsistent counts in the header";
            st = DFFD_ERR_CORRUPT;
        }
    }
    if (st == DFFD_OK && (c.n > b->limits.max_vertices || c.m > b->limits.max_controls ||
                          c.e > b->limits.max_entries || c.t > b->limits.max_triangles)) {
        why = "larger than the binding's limits";
        st = DFFD_ERR_CAPACITY;
    }
    if (st == DFFD_OK) {
        Reader r{data + kHeader};
        for (uint32_t k = 0; k <= c.n; ++k) b->row_start[k] = r.u32();
        const bool shorts = (c.flags & kFlagShort) != 0;
        for (uint32_t e = 0; e < c.e; ++e) b->col[e] = shorts ? r.u16() : r.u32();
        bool zero_padding = r.pad(data);
        for (uint32_t e = 0; e < c.e; ++e) b->weight[e] = r.f64();
        for (size_t i = 0; i < 3 * (size_t)c.n; ++i) b->rest[i] = r.f64();
        for (size_t i = 0; i < 3 * (size_t)c.m; ++i) b->control_rest[i] = r.f64();
        for (size_t i = 0; i < 3 * (size_t)c.t; ++i) b->triangles[i] = shorts ? r.u16() : r.u32();
        zero_padding &= r.pad(data);
        if (!zero_padding) {
            why = "nonzero padding bytes";
            st = DFFD_ERR_CORRUPT;
        }
        // Content checks: a stream with a valid checksum may still come from a buggy writer.
        if (st == DFFD_OK && (b->row_start[0] != 0 || b->row_start[c.n] != c.e)) {
            why = "row starts do not span the entries";
            st = DFFD_ERR_CORRUPT;
        }
        for (uint32_t k = 0; k < c.n && st == DFFD_OK; ++k) {
            const uint32_t a = b->row_start[k], z = b->row_start[k + 1];
            if (z < a || z > c.e) {
                why = "row starts out of order";
                st = DFFD_ERR_CORRUPT;
                break;
            }
            double sum = 0.0;
            for (uint32_t e = a; e < z; ++e) {
                if (b->col[e] >= c.m || (e > a && b->col[e] <= b->col[e - 1])) {
                    why = "column out of range or out of order";
                    st = DFFD_ERR_CORRUPT;
                    break;
                }
                if (!(b->weight[e] >= 0.0) || !(b->weight[e] <= 1.0)) {
                    why = "weight not in [0, 1]";
                    st = DFFD_ERR_CORRUPT;
                    break;
                }
                sum += b->weight[e];
            }
            if (st == DFFD_OK && !(fabs(sum - 1.0) <= 1e-9)) {
                why = "a row's weights do not sum to 1";
                st = DFFD_ERR_CORRUPT;
            }
        }
        for (size_t i = 0; i < 3 * (size_t)c.n && st == DFFD_OK; ++i)
            if (!isfinite(b->rest[i])) {
                why = "non-finite rest position";
                st = DFFD_ERR_CORRUPT;
            }
        for (size_t i = 0; i < 3 * (size_t)c.m && st == DFFD_OK; ++i)
            if (!isfinite(b->control_rest[i])) {
                why = "non-finite control position";
                st = DFFD_ERR_CORRUPT;
            }
        for (size_t i = 0; i < 3 * (size_t)c.t && st == DFFD_OK; ++i)
            if (b->triangles[i] >= c.n) {
                why = "triangle index out of range";
                st = DFFD_ERR_CORRUPT;
            }
    }
    if (st != DFFD_OK) {
        if (detail) *detail = why;
        b->row_start[0] = 0;
        return st;
    }
    b->n_vertices = c.n;
    b->n_controls = c.m;
    b->n_mesh_controls = c.mesh_m;
    b->n_entries = c.e;
    b->n_triangles = c.t;
    b->flags = (c.flags & kFlagCorners) ? DFFD_BINDING_CORNERS : 0u;
    b->box_scale = c.box_scale;
    return DFFD_OK;
}

}  // extern "C"
