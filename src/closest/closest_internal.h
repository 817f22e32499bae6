// dffd internal: the pieces the closest-point sources share (src/closest/: triangle.cpp, the
// point-triangle routine and the plane bound's data; build.cpp, the hierarchy; query.cpp, the
// searches). See include/dffd/closest.h.
#ifndef DFFD_CLOSEST_INTERNAL_H
#define DFFD_CLOSEST_INTERNAL_H

#include <math.h>
#include <stdint.h>

#include <algorithm>

#include "dffd/closest.h"

namespace dffd {
namespace closest_detail {

constexpr uint32_t kNone = DFFD_CLOSEST_NONE;
constexpr uint32_t kLeaf = DFFD_CLOSEST_LEAF_BIT;
constexpr uint32_t kMaxCount = 0x7fffffffu;
// The deepest internal node (see morton_split).
constexpr uint32_t kMaxDepth = 30;
// Each visit continues with one child and pushes at most 3: 3 per level of depth.
constexpr uint32_t kStack = 3 * (kMaxDepth + 1) + 4;
constexpr double kMaxCoord = DFFD_CLOSEST_MAX_COORD;
// The face formula of the fast path is used only when |ab x ac|^2 = (2 area)^2 = (L h)^2, L the
// longest edge and h the smallest height, is above this fraction of L^4, that is for
// h / L > 2^-10; flatter triangles (and projections that rounding puts on an edge) go to
// sliver_closest, which also weighs the boundary.
constexpr double kFaceCondition = 0x1p-20;

// The result of the point-triangle routine before it goes into a hit.
struct TriResult {
    double u, v, w;
    double p[3];
    double d2;
};

inline double sq_dist(const double* q, const double* p) {
    const double dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
    return ((dx * dx) + (dy * dy)) + (dz * dz);
}

inline double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }
inline double min3(double a, double b, double c) { return std::min(a, std::min(b, c)); }
inline double max3(double a, double b, double c) { return std::max(a, std::max(b, c)); }

inline void cross(const double* x, const double* y, double* out) {
    out[0] = (x[1] * y[2]) - (x[2] * y[1]);
    out[1] = (x[2] * y[0]) - (x[0] * y[2]);
    out[2] = (x[0] * y[1]) - (x[1] * y[0]);
}

inline double dot(const double* x, const double* y) { return ((x[0] * y[0]) + (x[1] * y[1])) + (x[2] * y[2]); }

// The point-triangle routine (triangle.cpp): the closest point of the triangle (a, b, c) to q.
void closest_on_triangle(const double* q, const double* a, const double* b, const double* c, TriResult* r);

// The plane lower bound's data of the triangle v[0 .. 8] (triangle.cpp; the bound: query.cpp).
void plane_of(const double* v, double* out);

inline uint32_t feature_of(double u, double v, double w) {
    const uint32_t zeros = (u == 0.0 ? 1u : 0u) + (v == 0.0 ? 1u : 0u) + (w == 0.0 ? 1u : 0u);
    return zeros == 0 ? DFFD_CLOSEST_FACE : (zeros == 1 ? DFFD_CLOSEST_EDGE : DFFD_CLOSEST_VERTEX);
}

inline void to_hit(const TriResult& r, uint32_t triangle, dffd_closest_hit* hit) {
    hit->triangle = triangle;
    hit->feature = feature_of(r.u, r.v, r.w);
    hit->bary[0] = r.u;
    hit->bary[1] = r.v;
    hit->bary[2] = r.w;
    hit->point[0] = r.p[0];
    hit->point[1] = r.p[1];
    hit->point[2] = r.p[2];
    hit->dist2 = r.d2;
}

inline bool coord_ok(double x) { return fabs(x) <= kMaxCoord; }  // false for NaN too

// Morton (Z-order) codes of the triangles' box centres, 10 bits per axis on a cubic grid over
// their bounds (Morton 1966; as used for linear BVHs by Lauterbach et al., "Fast BVH
// construction on GPUs", 2009, and Karras, "Maximizing parallelism in the construction of BVHs,
// octrees, and k-d trees", 2012).
inline uint32_t spread_bits(uint32_t x) {  // 10 bits -> every third of 30
    x &= 0x3ffu;
    x = (x | (x << 16)) & 0x030000ffu;
    x = (x | (x << 8)) & 0x0300f00fu;
    x = (x | (x << 4)) & 0x030c30c3u;
    x = (x | (x << 2)) & 0x09249249u;
    return x;
}

// The code of a (doubled) centre m on the grid (origin, scale); points outside the grid clamp to
// its border cells.
inline uint32_t morton_code(const double* m, const double* origin, double scale) {
    uint32_t code = 0;
    for (int k = 0; k < 3; ++k) {
        const double x = (m[k] - origin[k]) * scale;
        const uint32_t cell = x >= 1023.0 ? 1023u : (x > 0.0 ? (uint32_t)x : 0u);
        code |= spread_bits(cell) << (2 - k);
    }
    return code;
}

struct Counters {
    uint64_t nodes = 0, tris = 0;
};

}  // namespace closest_detail
}  // namespace dffd

#endif
