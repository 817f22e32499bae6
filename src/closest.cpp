// dffd: exact closest point on a triangle mesh (see include/dffd/closest.h).
//
// Point-triangle: Ericson, "Real-Time Collision Detection" (2005), 5.1.5: the Voronoi regions of
// the vertices and edges are tested with dot products, the face last. Changed here: zero-length
// edges have no region; the face's barycentric coordinates come from triple products rather
// than from Ericson's va, vb, vc (one digit lost per digit of flatness instead of two); flat and
// zero-area triangles (smallest height below 2^-10 of the longest edge) are answered by the
// better of their boundary and that projection; the returned point is clamped into the
// triangle's axis-aligned box (the pruning argument below needs it).
//
// Hierarchy: a 4-wide BVH (the node shape of Wald, Benthin & Boulos, "Getting rid of packets",
// 2008), one triangle per leaf slot, over the triangles in Morton order of their box centres (a
// linear BVH: Lauterbach et al. 2009, Karras 2012): each node splits its range of the order
// twice where the codes first differ in their highest bit (the octree's midpoint split), so the
// depth is at most 30 and the build is a radix sort plus bisections; nodes are allocated
// breadth first, so the build needs no stack, and their boxes are filled bottom up. (A binned
// SAH build gave trees visited about 15% less by the head's queries but took 6 times as long as
// this whole build, more than the queries of one fit iteration gain.) The query is depth first,
// nearest child first, with the hint's distance as the first bound (branch and bound, as in
// Ericson 6.4 / 9.5 for distance queries). Child boxes are stored as floats rounded outward
// (half the memory traffic of doubles) and widened exactly to double.
//
// Why pruning cannot drop the answer. Let T be a triangle of the mesh and B a box of the tree
// that contains T (every ancestor's box contains T's box: boxes are exact min / max of vertex
// coordinates, rounded outward to float). The routine returns a point c clamped into T's box,
// hence into B, and dist2 = fl(fl(fl(dx^2) + fl(dy^2)) + fl(dz^2)) with dx = fl(q_x - c_x).
// The box distance is
// fl(fl(fl(gx^2) + fl(gy^2)) + fl(gz^2)) with gx = max(fl(lo_x - q_x), fl(q_x - hi_x), 0). On an
// axis where q_x < lo_x <= c_x, c_x - q_x >= lo_x - q_x, and rounding to nearest is monotone and
// odd, so |dx| = fl(c_x - q_x) >= fl(lo_x - q_x) = gx; symmetrically above hi_x; inside, gx = 0.
// Squaring and adding non-negative numbers in the same order are monotone too, so the computed
// box distance is <= the computed dist2 of every triangle in the box, exactly, whatever the
// rounding. A child is skipped only when its box distance is strictly greater than the best
// dist2 so far (which only decreases), so every triangle with the minimum dist2 (ties included)
// is evaluated, and the lowest index among them is kept: the brute-force answer. (This needs IEEE
// double arithmetic without contraction: the build uses -ffp-contract=off.)
//
// The plane lower bound (plane_excludes), tried on a triangle whose box passed, before the
// routine. u = 2^-53. Per triangle the build stores nh = fl(n * fl(1 / fl(sqrt(fl(n.n))))),
// n = fl(ab x ac) from the routine's rounded edges, and M' = 2^-10 M, M the largest |coordinate|
// of the three vertices -- only when the routine's face condition n.n > 2^-20 l2^2 holds (else
// zeros: the bound is then never used). The query computes w = fl(q - a), h~ = |fl(nh.w)|,
// S~ = fl(|w0| + |w1| + |w2|), d~ = fl(fl(S~ + M') 2^-34), g = fl(h~ - d~), and skips the triangle
// only when g > 2^-500 and fl(fl(g^2) (1 - 2^-40)) > best. Why that implies dist2 > best (dist2
// the routine's computed answer for this triangle), with P the exact plane of a, b, c, nu its
// exact unit normal and h = |nu.(q - a)| the exact distance from q to P:
//  1. Every point p the routine can return is within 2^-46 M (+ 2^-1060 of underflow) of P: a
//     vertex exactly; segment_point gives x0 + t e rounded (t in [0, 1]), within 6uM per
//     coordinate of the exact point x0 + t (x1 - x0) of the edge, and clamping into the edge's box
//     (which holds that point) only moves each coordinate toward it; the face and sliver formula
//     (a + ab v) + ac w with v, w in (0, 1] is within 17uM per coordinate of a + (b - a) v +
//     (c - a) w, a point of P (whatever v and w), and since v + w <= 1 + 3.1u that point is within
//     6.2uM of the triangle's box, so clamping moves p by at most 23uM more: in all 41uM per
//     coordinate, 72uM < 2^-46 M in distance.
//  2. |h~ - h| <= 2^-38 S, S = |q - a|_1: the face condition gives |n| > 2^-10 l2 >= 2^-10 |ab| |ac|
//     and fl(ab x ac) differs from the exact cross product by at most 12.1u |ab| |ac|, so n's
//     direction is off by at most 2^13.6 u, nh (one more sqrt, division and product) by at most
//     2^15 u from nu; w has relative error u per coordinate and the dot product 3u: |h~ - h| <=
//     (2^15 + 5) u |q - a|_2 <= 2^-38 S.
//  3. S~ >= (1 - 3u) S, so d~ >= 2^-34 S (1 - 4u) + 2^-44 M (1 - u) - (underflow of M', below
//     2^-1100), which exceeds 2^-38 S + 2^-46 M + 2^-1060 once S > 2^-501 -- and g > 2^-500
//     forces that, since h~ <= (1 + 4u) S. Hence 0 < g <= (1 + u)(h~ - d~) <= (1 + u)(h - dist(p, P))
//     <= (1 + u) |q - p| for every point p of 1.
//  4. dist2 = ((dx^2 + dy^2) + dz^2) rounded, dx = fl(q_x - p_x): dist2 >= (1 - 5u) |q - p|^2 (less
//     5 2^-1075 of underflow, negligible against g^2 > 2^-1000) >= (1 - 7.2u) g^2, while the
//     computed bound is at most (1 + 2.1u)(1 - 2^-40) g^2 < (1 - 7.2u) g^2. So bound > best gives
//     dist2 > best: the triangle cannot be the answer nor tie with it.
// On the head it removes about a third of the routine's calls (those far off the triangle's
// plane, mostly the outliers'), a few percent of the time.
//
// Packets (query_batch): see the Packet struct below; the pruning of each point is the one above.
#include "dffd/closest.h"

#include "spatial_sort.h"
#include "tasks.h"

#include <math.h>
#include <string.h>

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace {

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

// Barycentric coordinates (u, v, w) and the point x into r.
inline void set_result(const double* x, double u, double v, double w, TriResult* r) {
    r->u = u;
    r->v = v;
    r->w = w;
    r->p[0] = x[0];
    r->p[1] = x[1];
    r->p[2] = x[2];
}

// x0 + t (x1 - x0), with e = x1 - x0 already rounded, clamped into the segment's box.
inline void segment_point(const double* x0, const double* x1, const double* e, double t, double* p) {
    for (int k = 0; k < 3; ++k)
        p[k] = clamp(x0[k] + t * e[k], std::min(x0[k], x1[k]), std::max(x0[k], x1[k]));
}

// Closest point of the segment x0 x1 to q as the parameter t in [0, 1]; a zero-length segment
// gives t = 0. NaN-free: the division only runs with a positive denominator and is clamped.
inline double segment_param(const double* q, const double* x0, const double* e) {
    const double den = ((e[0] * e[0]) + (e[1] * e[1])) + (e[2] * e[2]);
    if (!(den > 0.0)) return 0.0;
    const double num = ((e[0] * (q[0] - x0[0])) + (e[1] * (q[1] - x0[1]))) + (e[2] * (q[2] - x0[2]));
    if (!(num > 0.0)) return 0.0;
    if (num >= den) return 1.0;
    return num / den;
}

// The closest point of the triangle's boundary (its three edges; ties keep the earlier edge).
inline void boundary_closest(const double* q, const double* a, const double* b,
                             const double* c, TriResult* r) {
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
    const double ca[3] = {a[0] - c[0], a[1] - c[1], a[2] - c[2]};
    double p[3];
    const double t0 = segment_param(q, a, ab);
    segment_point(a, b, ab, t0, p);
    double best = sq_dist(q, p);
    set_result(p, 1.0 - t0, t0, 0.0, r);
    const double t1 = segment_param(q, b, bc);
    segment_point(b, c, bc, t1, p);
    double d = sq_dist(q, p);
    if (d < best) {  // ties keep the earlier edge
        best = d;
        set_result(p, 0.0, 1.0 - t1, t1, r);
    }
    const double t2 = segment_param(q, c, ca);
    segment_point(c, a, ca, t2, p);
    d = sq_dist(q, p);
    if (d < best) set_result(p, t2, 0.0, 1.0 - t2, r);
}

inline void cross(const double* x, const double* y, double* out) {
    out[0] = (x[1] * y[2]) - (x[2] * y[1]);
    out[1] = (x[2] * y[0]) - (x[0] * y[2]);
    out[2] = (x[0] * y[1]) - (x[1] * y[0]);
}

inline double dot(const double* x, const double* y) { return ((x[0] * y[0]) + (x[1] * y[1])) + (x[2] * y[2]); }

// Flat, zero-area, or rounding-confused triangles (the face test of the fast path failed). The
// answer is the better of two points of the triangle: the closest point of its boundary (exact
// for a zero-area triangle, off by at most the smallest height h otherwise) and, when the
// projection of q falls strictly inside, the projection from the triple products (relative
// error about 1e-16 L / h). Both are points of the triangle up to rounding, so the smaller
// distance is the more accurate one: the error is at most about min(h, 1e-16 L^2 / h).
__attribute__((noinline)) void sliver_closest(const double* q, const double* a, const double* b,
                                              const double* c, TriResult* r) {
    boundary_closest(q, a, b, c, r);
    r->d2 = sq_dist(q, r->p);
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
    const double ap[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
    const double bp[3] = {q[0] - b[0], q[1] - b[1], q[2] - b[2]};
    double n[3], x[3];
    cross(ab, ac, n);
    cross(bc, bp, x);
    const double ua = dot(n, x);
    cross(ap, ac, x);
    const double ub = dot(n, x);
    cross(ab, ap, x);
    const double uc = dot(n, x);
    if (!(ua > 0.0 && ub > 0.0 && uc > 0.0)) return;
    const double s = (ua + ub) + uc;
    const double v = ub / s, w = uc / s;
    double p[3];
    for (int k = 0; k < 3; ++k)
        p[k] = clamp((a[k] + ab[k] * v) + ac[k] * w, min3(a[k], b[k], c[k]), max3(a[k], b[k], c[k]));
    const double d2 = sq_dist(q, p);
    if (!(d2 < r->d2)) return;
    r->u = ua / s;
    r->v = v;
    r->w = w;
    r->p[0] = p[0];
    r->p[1] = p[1];
    r->p[2] = p[2];
    r->d2 = d2;
}

// The routine itself: one compiled function that the query and the public wrapper both call,
// so the brute-force reference and the search get the same bits for the same triangle. (Not
// inlined: two inlined copies made the search's loop spill registers and ran slower.)
__attribute__((noinline)) void closest_on_triangle(const double* q, const double* a,
                                                               const double* b, const double* c,
                                                               TriResult* r) {
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double ap[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
    const double d1 = ((ab[0] * ap[0]) + (ab[1] * ap[1])) + (ab[2] * ap[2]);
    const double d2 = ((ac[0] * ap[0]) + (ac[1] * ap[1])) + (ac[2] * ap[2]);
    // Vertex a: (q - a).(x - a) <= 0 for every x of the triangle, degenerate or not.
    if (d1 <= 0.0 && d2 <= 0.0) {
        set_result(a, 1.0, 0.0, 0.0, r);
        r->d2 = sq_dist(q, r->p);
        return;
    }
    const double bp[3] = {q[0] - b[0], q[1] - b[1], q[2] - b[2]};
    const double d3 = ((ab[0] * bp[0]) + (ab[1] * bp[1])) + (ab[2] * bp[2]);
    const double d4 = ((ac[0] * bp[0]) + (ac[1] * bp[1])) + (ac[2] * bp[2]);
    if (d3 >= 0.0 && d4 <= d3) {  // vertex b
        set_result(b, 0.0, 1.0, 0.0, r);
        r->d2 = sq_dist(q, r->p);
        return;
    }
    const double vc = (d1 * d4) - (d3 * d2);
    // Edge regions: den is the edge's squared length (d1 - d3 = |ab|^2 >= d1 >= 0 here, since
    // fl(d1 + |d3|) >= d1, so 0 <= t <= 1). A zero-length edge has no region of its own (with
    // a == b, vc = 0 says nothing): it falls through to the other edges.
    const double den_ab = d1 - d3;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 && den_ab > 0.0) {  // edge ab
        const double t = d1 / den_ab;
        r->u = 1.0 - t;
        r->v = t;
        r->w = 0.0;
        segment_point(a, b, ab, t, r->p);
        r->d2 = sq_dist(q, r->p);
        return;
    }
    const double cp[3] = {q[0] - c[0], q[1] - c[1], q[2] - c[2]};
    const double d5 = ((ab[0] * cp[0]) + (ab[1] * cp[1])) + (ab[2] * cp[2]);
    const double d6 = ((ac[0] * cp[0]) + (ac[1] * cp[1])) + (ac[2] * cp[2]);
    if (d6 >= 0.0 && d5 <= d6) {  // vertex c
        set_result(c, 0.0, 0.0, 1.0, r);
        r->d2 = sq_dist(q, r->p);
        return;
    }
    const double vb = (d5 * d2) - (d1 * d6);
    const double den_ac = d2 - d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 && den_ac > 0.0) {  // edge ac
        const double t = d2 / den_ac;
        r->u = 1.0 - t;
        r->v = 0.0;
        r->w = t;
        segment_point(a, c, ac, t, r->p);
        r->d2 = sq_dist(q, r->p);
        return;
    }
    const double va = (d3 * d6) - (d5 * d4);
    const double e43 = d4 - d3, e56 = d5 - d6;
    const double den_bc = e43 + e56;
    if (va <= 0.0 && e43 >= 0.0 && e56 >= 0.0 && den_bc > 0.0) {  // edge bc
        const double t = e43 / den_bc;
        const double bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
        r->u = 0.0;
        r->v = 1.0 - t;
        r->w = t;
        segment_point(b, c, bc, t, r->p);
        r->d2 = sq_dist(q, r->p);
        return;
    }
    // Face. Its barycentric coordinates come from triple products n.(e x (q - x)), n = ab x ac,
    // not from va, vb, vc: those are products of dot products and lose two digits per digit of
    // flatness (relative error about 1e-16 (L / h)^2, L the longest edge and h the smallest
    // height), the triple products only one (1e-16 L / h).
    const double bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
    double n[3], x[3];
    cross(ab, ac, n);
    cross(bc, bp, x);
    const double ua = dot(n, x);
    cross(ap, ac, x);
    const double ub = dot(n, x);
    cross(ab, ap, x);
    const double uc = dot(n, x);
    const double l2 = max3(dot(ab, ab), dot(ac, ac), dot(bc, bc));
    if (ua > 0.0 && ub > 0.0 && uc > 0.0 && dot(n, n) > kFaceCondition * (l2 * l2)) {
        // 0 < u, v, w <= 1: the sum is rounded from positive terms that include each of them.
        const double sum = (ua + ub) + uc;
        const double v = ub / sum, w = uc / sum;
        r->u = ua / sum;
        r->v = v;
        r->w = w;
        for (int k = 0; k < 3; ++k)
            r->p[k] = clamp((a[k] + ab[k] * v) + ac[k] * w, min3(a[k], b[k], c[k]), max3(a[k], b[k], c[k]));
        r->d2 = sq_dist(q, r->p);
    } else {
        sliver_closest(q, a, b, c, r);
    }
}

// The plane lower bound's data of the triangle v[0..8]: its unit normal, computed from the
// cross product of the same rounded edges as the routine's, and 2^-10 of its largest |coordinate|;
// zeros (a bound that never prunes) when the face condition of the routine fails (a flat
// triangle, whose computed normal can point anywhere).
void plane_of(const double* v, double* out) {
    const double* a = v;
    const double* b = v + 3;
    const double* c = v + 6;
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
    double n[3];
    cross(ab, ac, n);
    const double l2 = max3(dot(ab, ab), dot(ac, ac), dot(bc, bc));
    const double nn = dot(n, n);
    out[0] = out[1] = out[2] = out[3] = 0.0;
    if (!(nn > kFaceCondition * (l2 * l2))) return;
    const double inv = 1.0 / sqrt(nn);
    double m = 0.0;
    for (int k = 0; k < 9; ++k) m = std::max(m, fabs(v[k]));
    out[0] = n[0] * inv;
    out[1] = n[1] * inv;
    out[2] = n[2] * inv;
    out[3] = m * 0x1p-10;
}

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

bool limits_valid(const dffd_closest_limits* l) {
    return l && l->max_vertices >= 1 && l->max_vertices <= kMaxCount && l->max_triangles >= 1 &&
           l->max_triangles <= kMaxCount;
}

// Every internal node has at least two children, so a tree of n triangles has at most n - 1
// internal nodes (and the root, for n = 1). Nodes are 128 bytes, kept on 64-byte boundaries.
size_t node_capacity(uint32_t n) { return n > 1 ? (size_t)n - 1 : 1; }
constexpr size_t kNodeAlign = 64;

dffd_status layout(dffd_closest* c, dffd_arena* a, const dffd_closest_limits* l) {
    const size_t nt = l->max_triangles;
    void* p = nullptr;
    dffd_status s = dffd_arena_carve(a, sizeof(dffd_closest_node) * node_capacity(l->max_triangles) + kNodeAlign - 16, 16, &p);
    if (s != DFFD_OK) return s;
    c->nodes = (dffd_closest_node*)(void*)(((uintptr_t)p + (kNodeAlign - 1)) & ~(uintptr_t)(kNodeAlign - 1));
#define DFFD_CARVE(field, type, count)                                        \
    s = dffd_arena_carve(a, sizeof(type) * (size_t)(count), 16, &p);         \
    if (s != DFFD_OK) return s;                                              \
    c->field = (type*)p;
    DFFD_CARVE(tri_cache, double, 9 * nt);
    DFFD_CARVE(tri_plane, double, 4 * nt);
    DFFD_CARVE(order, uint32_t, nt);
    DFFD_CARVE(leaf_of, uint32_t, nt);
    DFFD_CARVE(scratch, uint32_t, 3 * nt);
#undef DFFD_CARVE
    return DFFD_OK;
}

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

// Splits the sorted range code[0, n), n >= 2, where its codes first differ in the highest bit
// (the octree's midpoint split, found by bisection); a range of equal codes splits in the
// middle. Each split lengthens the range's common code prefix or halves a range of equal
// codes, so a binary split depth is at most 30 + 31 and the 4-wide depth at most 30.
uint32_t morton_split(const uint32_t* code, uint32_t n) {
    const uint32_t x = code[0] ^ code[n - 1];
    if (x == 0) return (n + 1) / 2;
    const uint32_t bit = 1u << (31 - __builtin_clz(x));
    // The first code with the bit (code[n - 1] has it, code[0] not): a branch-free lower bound.
    uint32_t base = 0, len = n;
    while (len > 1) {
        const uint32_t half = len / 2;
        base = (code[base + half] & bit) ? base : base + half;
        len -= half;
    }
    return base + ((code[base] & bit) ? 0u : 1u);
}

// Slot k of nd gets the box [lo, hi] rounded outward to float (the query computes with the
// float bounds widened to double: a larger box, so the pruning argument still holds). Rounding
// outward is monotone, so the union of rounded boxes is the rounded union: parents are built
// from their children's float boxes without loss.
// Branch free (which way a coordinate rounds is a coin toss, and the build's boxes are 24
// roundings a node): the step is selected with masks.
inline float float_below(double x) {  // the largest float <= x (x finite)
    const float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    const uint32_t zero = (uint32_t)0 - (uint32_t)((u & 0x7fffffffu) == 0);  // all ones for +-0
    const uint32_t down = (0x80000001u & zero) | ((u + 2u * (u >> 31) - 1u) & ~zero);
    const uint32_t move = (uint32_t)0 - (uint32_t)((double)f > x);
    u = (down & move) | (u & ~move);
    float r;
    memcpy(&r, &u, sizeof r);
    return r;
}

inline float float_above(double x) {  // the smallest float >= x (x finite)
    const float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    const uint32_t zero = (uint32_t)0 - (uint32_t)((u & 0x7fffffffu) == 0);
    const uint32_t up = (0x00000001u & zero) | ((u + 1u - 2u * (u >> 31)) & ~zero);
    const uint32_t move = (uint32_t)0 - (uint32_t)((double)f < x);
    u = (up & move) | (u & ~move);
    float r;
    memcpy(&r, &u, sizeof r);
    return r;
}

void set_slot_box(dffd_closest_node* nd, int k, const double* lo, const double* hi) {
    for (int a = 0; a < 3; ++a) {
        nd->lo[a][k] = float_below(lo[a]);
        nd->hi[a][k] = float_above(hi[a]);
    }
}

// A node's four boxes widened to double (exact), for the box tests of one or many points.
struct WideNode {
#if defined(__SSE2__)
    __m128d lo[3][2], hi[3][2];
#else
    double lo[3][4], hi[3][4];
#endif
};

inline void widen(const dffd_closest_node* nd, WideNode* w) {
#if defined(__SSE2__)
    for (int a = 0; a < 3; ++a) {
        const __m128 lo = _mm_load_ps(nd->lo[a]), hi = _mm_load_ps(nd->hi[a]);
        w->lo[a][0] = _mm_cvtps_pd(lo);
        w->lo[a][1] = _mm_cvtps_pd(_mm_movehl_ps(lo, lo));
        w->hi[a][0] = _mm_cvtps_pd(hi);
        w->hi[a][1] = _mm_cvtps_pd(_mm_movehl_ps(hi, hi));
    }
#else
    for (int a = 0; a < 3; ++a)
        for (int k = 0; k < 4; ++k) {
            w->lo[a][k] = nd->lo[a][k];
            w->hi[a][k] = nd->hi[a][k];
        }
#endif
}

// Squared distances from q to the four child boxes of a widened node: per axis the gap
// max(lo - q, q - hi, 0), squared, summed as ((x + y) + z) exactly like sq_dist (the pruning
// argument at the top of this file). Returns the mask of slots whose distance is <= bound. Two
// SSE2 lanes at a time where available; the same IEEE operations lane by lane, so the same bits
// as the scalar loop.
inline uint32_t box_dist4w(const WideNode* w, const double* q, double bound, double* out) {
#if defined(__SSE2__)
    __m128d acc0 = _mm_setzero_pd(), acc1 = acc0;
    for (int a = 0; a < 3; ++a) {
        const __m128d zero = _mm_setzero_pd();
        const __m128d qa = _mm_set1_pd(q[a]);
        __m128d g0 = _mm_max_pd(_mm_sub_pd(w->lo[a][0], qa), _mm_sub_pd(qa, w->hi[a][0]));
        __m128d g1 = _mm_max_pd(_mm_sub_pd(w->lo[a][1], qa), _mm_sub_pd(qa, w->hi[a][1]));
        g0 = _mm_max_pd(g0, zero);
        g1 = _mm_max_pd(g1, zero);
        g0 = _mm_mul_pd(g0, g0);
        g1 = _mm_mul_pd(g1, g1);
        if (a == 0) {
            acc0 = g0;
            acc1 = g1;
        } else {
            acc0 = _mm_add_pd(acc0, g0);
            acc1 = _mm_add_pd(acc1, g1);
        }
    }
    _mm_storeu_pd(out, acc0);
    _mm_storeu_pd(out + 2, acc1);
    const __m128d b = _mm_set1_pd(bound);
    return (uint32_t)_mm_movemask_pd(_mm_cmple_pd(acc0, b)) | ((uint32_t)_mm_movemask_pd(_mm_cmple_pd(acc1, b)) << 2);
#else
    uint32_t mask = 0;
    for (int k = 0; k < 4; ++k) {
        double g[3];
        for (int a = 0; a < 3; ++a) {
            const double x = std::max(w->lo[a][k] - q[a], q[a] - w->hi[a][k]);
            g[a] = x > 0.0 ? x : 0.0;
        }
        out[k] = ((g[0] * g[0]) + (g[1] * g[1])) + (g[2] * g[2]);
        mask |= (uint32_t)(out[k] <= bound) << k;
    }
    return mask;
#endif
}

// The single search's box test: the node widened, then box_dist4w (the compiler keeps the
// widened boxes in registers).
inline uint32_t box_dist4(const dffd_closest_node* nd, const double* q, double bound, double* out) {
    WideNode w;
    widen(nd, &w);
    return box_dist4w(&w, q, bound, out);
}

__attribute__((always_inline)) inline void eval_leaf(const dffd_closest* c, uint32_t pos, const double* q, TriResult* r) {
    const double* v = c->tri_cache + 9 * (size_t)pos;
    closest_on_triangle(q, v, v + 3, v + 6, r);
}

// The plane lower bound (proof at the top of this file): true only when the triangle at leaf
// position pos cannot give q a computed dist2 <= best.
inline bool plane_excludes(const dffd_closest* c, uint32_t pos, const double* q, double best) {
    const double* pl = c->tri_plane + 4 * (size_t)pos;
    const double* a = c->tri_cache + 9 * (size_t)pos;
    const double w0 = q[0] - a[0], w1 = q[1] - a[1], w2 = q[2] - a[2];
    const double h = fabs(((pl[0] * w0) + (pl[1] * w1)) + (pl[2] * w2));
    const double s = (fabs(w0) + fabs(w1)) + fabs(w2);
    const double g = h - (s + pl[3]) * 0x1p-34;
    if (!(g > 0x1p-500)) return false;
    return (g * g) * (1.0 - 0x1p-40) > best;
}

struct Counters {
    uint64_t nodes = 0, tris = 0;
};

// No hint: the triangle next to q in Morton order (usually a near one) gives the first bound;
// it only speeds the search up.
inline uint32_t morton_neighbour(const dffd_closest* c, const double* q) {
    const double m[3] = {2.0 * q[0], 2.0 * q[1], 2.0 * q[2]};
    const uint32_t code = morton_code(m, c->morton_origin, c->morton_scale);
    const uint32_t* codes = c->scratch;
    uint32_t base = 0, len = c->n_triangles;
    while (len > 1) {
        const uint32_t half = len / 2;
        base = codes[base + half] <= code ? base + half : base;
        len -= half;
    }
    return c->order[base];
}

// One query in progress: depth first, nearest child first. step() visits one node and returns
// false when the search is over; two searches can be stepped in turn (query_batch), which lets
// the processor overlap their memory and dependency latencies.
struct Search {
    const dffd_closest* c;
    const double* q;
    TriResult best_r;
    double best;
    uint32_t best_tri, hint_pos, node, sp;
    uint64_t nodes, tris;
    uint32_t stack_node[kStack];
    double stack_d[kStack];

    __attribute__((always_inline)) inline void start(const dffd_closest* cc, const double* qq, uint32_t hint) {
        c = cc;
        q = qq;
        best = INFINITY;
        best_tri = kNone;
        hint_pos = kNone;
        nodes = tris = 0;
        sp = 0;
        node = 0;
        if (hint == kNone) hint = morton_neighbour(c, q);
        hint_pos = c->leaf_of[hint];
        eval_leaf(c, hint_pos, q, &best_r);
        ++tris;
        best = best_r.d2;
        best_tri = hint;
    }

    // Continues a search whose hint was evaluated elsewhere (query_packet).
    inline void resume(const dffd_closest* cc, const double* qq, uint32_t hpos, uint32_t tri, const TriResult& r) {
        c = cc;
        q = qq;
        best_r = r;
        best = r.d2;
        best_tri = tri;
        hint_pos = hpos;
        nodes = tris = 0;
        sp = 0;
        node = 0;
    }

    __attribute__((always_inline)) inline bool step() {
        const dffd_closest_node* nd = c->nodes + node;
        ++nodes;
        double d[4];
        const uint32_t mask = box_dist4(nd, q, best, d) & ((1u << nd->count) - 1u);
        // Triangles first (they may lower the bound for the rest), in slot order.
        uint32_t leaves = mask & nd->leaf_mask;
        while (leaves) {
            const uint32_t k = (uint32_t)__builtin_ctz(leaves);
            leaves &= leaves - 1;
            if (d[k] > best) continue;
            const uint32_t pos = nd->child[k] & ~kLeaf;
            if (pos == hint_pos || plane_excludes(c, pos, q, best)) continue;
            TriResult r;
            eval_leaf(c, pos, q, &r);
            ++tris;
            const uint32_t tri = c->order[pos];
            if (r.d2 < best || (r.d2 == best && tri < best_tri)) {
                best = r.d2;
                best_tri = tri;
                best_r = r;
            }
        }
        // Inner children still within the bound, by increasing box distance: continue with the
        // nearest, stack the others farthest first.
        uint32_t inner = mask & ~nd->leaf_mask;
        uint32_t near_node[4];
        double near_d[4];
        uint32_t nn = 0;
        while (inner) {
            const uint32_t k = (uint32_t)__builtin_ctz(inner);
            inner &= inner - 1;
            if (d[k] > best) continue;
            uint32_t i = nn++;
            while (i > 0 && near_d[i - 1] > d[k]) {
                near_d[i] = near_d[i - 1];
                near_node[i] = near_node[i - 1];
                --i;
            }
            near_d[i] = d[k];
            near_node[i] = nd->child[k];
        }
        if (nn > 0) {
            for (uint32_t i = nn - 1; i > 0; --i) {
                stack_node[sp] = near_node[i];
                stack_d[sp] = near_d[i];
                ++sp;
            }
            node = near_node[0];
            return true;
        }
        while (sp > 0) {
            --sp;
            if (stack_d[sp] <= best) {
                node = stack_node[sp];
                return true;
            }
        }
        return false;
    }

    void finish(dffd_closest_hit* hit, Counters* ctr) const {
        to_hit(best_r, best_tri, hit);
        ctr->nodes += nodes;
        ctr->tris += tris;
    }
};

inline void query_one(const dffd_closest* c, const double* q, uint32_t hint, dffd_closest_hit* hit,
                      Counters* ctr) {
    Search s;
    s.start(c, q, hint);
    while (s.step()) {
    }
    s.finish(hit, ctr);
}

// ---------------------------------------------------------------------------------------------
// Packet search (query_batch): up to 64 spatially coherent queries walk the tree together. Each
// point keeps its own bound and its own exact pruning, exactly as in Search: a point goes down
// into a child only when its own box distance to the child is <= its own best, and a triangle is
// evaluated for it under the same condition. The packet only shares the walk: a node is visited
// once for all the points still active in it (a 64-bit mask), its boxes widened to double once,
// the points' box tests done without branches, then each triangle child evaluated for the
// points that reach it. The set of triangles a point evaluates can differ from its single search
// (the order of the walk differs, so its bound when it reaches a box differs), but every
// triangle whose dist2 is <= the point's final best is evaluated (its boxes' distances are <=
// its dist2 <= the final best <= the bound at any time), and the same tie rule keeps the lowest
// index: the same answer, bit for bit.
constexpr uint32_t kPacket = 64;
// A packet is a run of consecutive points of the batch (at least kMinRun) whose box spans at
// most kRunExtent of the tree's box on every axis; the others search alone. (Measured on the
// fit's batches: larger runs are a little faster there, but a batch of scattered points with
// poor hints then does 3 to 4 times the work of single searches.)
constexpr double kRunExtent = 0.25;
constexpr uint32_t kMinRun = 4;


// The packet's tests of a widened node's four boxes against the box [plo, phi] of its points:
// dnear[k] the computed distance from the points' box to box k, which is <= the computed
// distance of every point of it (per axis, max(lo - phi, plo - hi, 0) <= max(lo - q, q - hi, 0)
// since rounding is monotone); *reach the boxes with dnear <= bmax; *all_in the boxes whose
// distance from the farthest corner of the points' box (max(lo - plo, phi - hi, 0) per axis,
// >= each point's) is <= bmin.
inline void box_range4(const WideNode* w, const double* plo, const double* phi, double bmax, double bmin,
                       double* dnear, uint32_t* reach, uint32_t* all_in) {
#if defined(__SSE2__)
    const __m128d zero = _mm_setzero_pd();
    __m128d n0 = zero, n1 = zero, f0 = zero, f1 = zero;
    for (int a = 0; a < 3; ++a) {
        const __m128d lq = _mm_set1_pd(plo[a]), hq = _mm_set1_pd(phi[a]);
        __m128d g0 = _mm_max_pd(_mm_max_pd(_mm_sub_pd(w->lo[a][0], hq), _mm_sub_pd(lq, w->hi[a][0])), zero);
        __m128d g1 = _mm_max_pd(_mm_max_pd(_mm_sub_pd(w->lo[a][1], hq), _mm_sub_pd(lq, w->hi[a][1])), zero);
        __m128d h0 = _mm_max_pd(_mm_max_pd(_mm_sub_pd(w->lo[a][0], lq), _mm_sub_pd(hq, w->hi[a][0])), zero);
        __m128d h1 = _mm_max_pd(_mm_max_pd(_mm_sub_pd(w->lo[a][1], lq), _mm_sub_pd(hq, w->hi[a][1])), zero);
        n0 = _mm_add_pd(n0, _mm_mul_pd(g0, g0));
        n1 = _mm_add_pd(n1, _mm_mul_pd(g1, g1));
        f0 = _mm_add_pd(f0, _mm_mul_pd(h0, h0));
        f1 = _mm_add_pd(f1, _mm_mul_pd(h1, h1));
    }
    _mm_storeu_pd(dnear, n0);
    _mm_storeu_pd(dnear + 2, n1);
    const __m128d bx = _mm_set1_pd(bmax), bn = _mm_set1_pd(bmin);
    *reach = (uint32_t)_mm_movemask_pd(_mm_cmple_pd(n0, bx)) | ((uint32_t)_mm_movemask_pd(_mm_cmple_pd(n1, bx)) << 2);
    *all_in = (uint32_t)_mm_movemask_pd(_mm_cmple_pd(f0, bn)) | ((uint32_t)_mm_movemask_pd(_mm_cmple_pd(f1, bn)) << 2);
#else
    uint32_t r = 0, al = 0;
    for (int k = 0; k < 4; ++k) {
        double n = 0.0, f = 0.0;
        for (int a = 0; a < 3; ++a) {
            const double g = std::max(std::max(w->lo[a][k] - phi[a], plo[a] - w->hi[a][k]), 0.0);
            const double h = std::max(std::max(w->lo[a][k] - plo[a], phi[a] - w->hi[a][k]), 0.0);
            n = n + g * g;
            f = f + h * h;
        }
        dnear[k] = n;
        r |= (uint32_t)(n <= bmax) << k;
        al |= (uint32_t)(f <= bmin) << k;
    }
    *reach = r;
    *all_in = al;
#endif
}

struct Packet {
    const dffd_closest* c;
    const double* q;  // 3 per point
    uint64_t nodes, tris;
    double best[kPacket];
    uint32_t best_tri[kPacket];
    uint32_t hint_pos[kPacket];
    TriResult best_r[kPacket];
    double dist[kPacket][4];  // the current node's box distances, per point

    // The point's first bound: its hint, or the triangle next to it in Morton order (as Search).
    inline void start(uint32_t i, uint32_t hint) {
        const double* qi = q + 3 * (size_t)i;
        if (hint == kNone) hint = morton_neighbour(c, qi);
        hint_pos[i] = c->leaf_of[hint];
        eval_leaf(c, hint_pos[i], qi, &best_r[i]);
        ++tris;
        best[i] = best_r[i].d2;
        best_tri[i] = hint;
    }

    // Depth first over the nodes, nearest child (by its smallest distance to an active point)
    // first; active: the points that take part.
    void search(uint64_t active) {
        uint32_t stack_node[kStack];
        uint64_t stack_mask[kStack];
        uint32_t sp = 0, node = 0;
        uint64_t mask = active;
        for (;;) {
            const dffd_closest_node* nd = c->nodes + node;
            const uint32_t used = (1u << nd->count) - 1u;
            const uint32_t leafm = nd->leaf_mask & used;
            WideNode w;
            widen(nd, &w);
            // The active points' box and bounds: children beyond every bound are dropped for all
            // of them, children within every bound from everywhere in the box are entered by all
            // of them, without their own tests (a conservative choice: never a wrong drop).
            double plo[3] = {INFINITY, INFINITY, INFINITY}, phi[3] = {-INFINITY, -INFINITY, -INFINITY};
            double bmin = INFINITY, bmax = 0.0;
            for (uint64_t m = mask; m;) {
                const uint32_t i = (uint32_t)__builtin_ctzll(m);
                m &= m - 1;
                const double* qi = q + 3 * (size_t)i;
                for (int a = 0; a < 3; ++a) {
                    plo[a] = std::min(plo[a], qi[a]);
                    phi[a] = std::max(phi[a], qi[a]);
                }
                bmin = std::min(bmin, best[i]);
                bmax = std::max(bmax, best[i]);
            }
            double dnear[4];
            uint32_t reach, all_in;
            box_range4(&w, plo, phi, bmax, bmin, dnear, &reach, &all_in);
            reach &= used;
            all_in &= reach;
            uint64_t cmask[4] = {0, 0, 0, 0};
            ++nodes;
            const bool own = reach != all_in;
            if (own) {
                // Box tests: per child, the points within their bound.
                nodes += (uint64_t)__builtin_popcountll(mask);
                for (uint64_t m = mask; m;) {
                    const uint32_t i = (uint32_t)__builtin_ctzll(m);
                    m &= m - 1;
                    const uint32_t bits = box_dist4w(&w, q + 3 * (size_t)i, best[i], dist[i]) & reach;
                    cmask[0] |= (uint64_t)(bits & 1u) << i;
                    cmask[1] |= (uint64_t)((bits >> 1) & 1u) << i;
                    cmask[2] |= (uint64_t)((bits >> 2) & 1u) << i;
                    cmask[3] |= (uint64_t)((bits >> 3) & 1u) << i;
                }
            } else {
                for (uint32_t k = 0; k < 4; ++k) cmask[k] = (all_in >> k) & 1u ? mask : 0;
            }
            // Triangle children, in slot order, each for the points that reach it (a point's
            // bound may have dropped since its box test: tested again).
            uint64_t lowered = 0;
            for (uint32_t leaves = leafm; leaves;) {
                const uint32_t k = (uint32_t)__builtin_ctz(leaves);
                leaves &= leaves - 1;
                const uint32_t pos = nd->child[k] & ~kLeaf;
                for (uint64_t m = cmask[k]; m;) {
                    const uint32_t i = (uint32_t)__builtin_ctzll(m);
                    m &= m - 1;
                    if ((own ? dist[i][k] : dnear[k]) > best[i] || pos == hint_pos[i]) continue;
                    const double* qi = q + 3 * (size_t)i;
                    if (plane_excludes(c, pos, qi, best[i])) continue;
                    TriResult r;
                    eval_leaf(c, pos, qi, &r);
                    ++tris;
                    const uint32_t tri = c->order[pos];
                    if (r.d2 < best[i] || (r.d2 == best[i] && tri < best_tri[i])) {
                        best[i] = r.d2;
                        best_tri[i] = tri;
                        best_r[i] = r;
                        lowered |= 1ull << i;
                    }
                }
            }
            // Inner children, nearest (smallest distance to one of its points) first.
            uint32_t near_node[4];
            uint64_t near_mask[4];
            double near_d[4];
            uint32_t nn = 0;
            for (uint32_t inner = used & ~leafm; inner;) {
                const uint32_t k = (uint32_t)__builtin_ctz(inner);
                inner &= inner - 1;
                uint64_t cm = cmask[k];
                for (uint64_t m = cm & lowered; m;) {
                    const uint32_t i = (uint32_t)__builtin_ctzll(m);
                    m &= m - 1;
                    if ((own ? dist[i][k] : dnear[k]) > best[i]) cm &= ~(1ull << i);
                }
                if (!cm) continue;
                const double dmin = dnear[k];
                uint32_t j = nn++;
                while (j > 0 && near_d[j - 1] > dmin) {
                    near_d[j] = near_d[j - 1];
                    near_node[j] = near_node[j - 1];
                    near_mask[j] = near_mask[j - 1];
                    --j;
                }
                near_d[j] = dmin;
                near_node[j] = nd->child[k];
                near_mask[j] = cm;
            }
            if (nn > 0) {
                for (uint32_t j = nn - 1; j > 0; --j) {
                    stack_node[sp] = near_node[j];
                    stack_mask[sp] = near_mask[j];
                    ++sp;
                }
                node = near_node[0];
                mask = near_mask[0];
                continue;
            }
            if (sp == 0) return;
            --sp;
            node = stack_node[sp];
            mask = stack_mask[sp];
        }
    }
};

void query_packet(const dffd_closest* c, uint32_t n, const double* q, const uint32_t* hints,
                  dffd_closest_hit* hits, Counters* ctr) {
    Packet P;
    P.c = c;
    P.q = q;
    P.nodes = P.tris = 0;
    for (uint32_t i = 0; i < n; ++i) P.start(i, hints ? hints[i] : kNone);
    // Runs of consecutive points that stay within a box of kRunExtent of the tree's size search
    // as packets; the others (incoherent batches) two at a time, interleaved.
    const dffd_closest_node* root = c->nodes;
    double ext = 0.0;
    for (int a = 0; a < 3; ++a) {
        float lo = root->lo[a][0], hi = root->hi[a][0];
        for (uint32_t k = 1; k < root->count; ++k) {
            lo = std::min(lo, root->lo[a][k]);
            hi = std::max(hi, root->hi[a][k]);
        }
        ext = std::max(ext, (double)hi - (double)lo);
    }
    const double limit = kRunExtent * ext;
    uint32_t far[kPacket], nf = 0;
    for (uint32_t i = 0; i < n;) {
        double lo[3], hi[3];
        for (int a = 0; a < 3; ++a) lo[a] = hi[a] = q[3 * (size_t)i + a];
        uint32_t j = i + 1;
        for (; j < n; ++j) {
            const double* qj = q + 3 * (size_t)j;
            double e = 0.0;
            double nlo[3], nhi[3];
            for (int a = 0; a < 3; ++a) {
                nlo[a] = std::min(lo[a], qj[a]);
                nhi[a] = std::max(hi[a], qj[a]);
                e = std::max(e, nhi[a] - nlo[a]);
            }
            if (!(e <= limit)) break;
            for (int a = 0; a < 3; ++a) {
                lo[a] = nlo[a];
                hi[a] = nhi[a];
            }
        }
        if (j - i >= kMinRun) {
            P.search((j - i == 64 ? ~0ull : ((1ull << (j - i)) - 1ull)) << i);
        } else {
            for (uint32_t k = i; k < j; ++k) far[nf++] = k;
        }
        i = j;
    }
    uint32_t f = 0;
    for (; f + 1 < nf; f += 2) {
        Search a, b;
        const uint32_t i = far[f], j = far[f + 1];
        a.resume(c, q + 3 * (size_t)i, P.hint_pos[i], P.best_tri[i], P.best_r[i]);
        b.resume(c, q + 3 * (size_t)j, P.hint_pos[j], P.best_tri[j], P.best_r[j]);
        bool ra = true, rb = true;
        while (ra && rb) {
            ra = a.step();
            rb = b.step();
        }
        while (ra) ra = a.step();
        while (rb) rb = b.step();
        P.best_tri[i] = a.best_tri;
        P.best_r[i] = a.best_r;
        P.best_tri[j] = b.best_tri;
        P.best_r[j] = b.best_r;
        P.nodes += a.nodes + b.nodes;
        P.tris += a.tris + b.tris;
    }
    if (f < nf) {
        Search a;
        const uint32_t i = far[f];
        a.resume(c, q + 3 * (size_t)i, P.hint_pos[i], P.best_tri[i], P.best_r[i]);
        while (a.step()) {
        }
        P.best_tri[i] = a.best_tri;
        P.best_r[i] = a.best_r;
        P.nodes += a.nodes;
        P.tris += a.tris;
    }
    for (uint32_t i = 0; i < n; ++i) to_hit(P.best_r[i], P.best_tri[i], hits + i);
    ctr->nodes += P.nodes;
    ctr->tris += P.tris;
}

inline bool query_args_ok(const dffd_closest* c, const double* q, uint32_t hint) {
    return coord_ok(q[0]) && coord_ok(q[1]) && coord_ok(q[2]) &&
           (hint == kNone || hint < c->n_triangles);
}

void add_stats(dffd_closest_stats* stats, uint64_t queries, const Counters& ctr) {
    if (!stats) return;
    stats->queries += queries;
    stats->nodes_visited += ctr.nodes;
    stats->triangles_tested += ctr.tris;
}

// Node i's four slot boxes, from its children's (nodes: their slots must be filled) or the
// triangles in tri_cache.
void fill_node(dffd_closest* c, uint32_t i) {
    dffd_closest_node* nd = c->nodes + i;
    for (uint32_t k = 0; k < 4; ++k) {
        double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};  // unused slots: a defined box, masked out by count
        if (k < nd->count) {
            const uint32_t ch = nd->child[k];
            if (ch & kLeaf) {
                const double* v = c->tri_cache + 9 * (size_t)(ch & ~kLeaf);
                for (int a = 0; a < 3; ++a) {
                    lo[a] = min3(v[a], v[3 + a], v[6 + a]);
                    hi[a] = max3(v[a], v[3 + a], v[6 + a]);
                }
            } else {
                const dffd_closest_node* cn = c->nodes + ch;
                for (int a = 0; a < 3; ++a) {
                    float l = cn->lo[a][0], h = cn->hi[a][0];
                    for (uint32_t j = 1; j < cn->count; ++j) {
                        l = std::min(l, cn->lo[a][j]);
                        h = std::max(h, cn->hi[a][j]);
                    }
                    lo[a] = l;
                    hi[a] = h;
                }
            }
        }
        set_slot_box(nd, (int)k, lo, hi);
    }
}

// The build's and the refit's work that the workers may share: the leaves' vertices and plane
// data (per leaf position, in chunks), then the nodes' boxes level by level from the deepest
// (a node's children are one level deeper), each level in chunks. Every item is computed as
// alone: the same bits however it is split.
constexpr uint32_t kLeafChunk = 512;
constexpr uint32_t kNodeChunk = 64;

struct FillCtx {
    dffd_closest* c;
    const double* xyz;
    const uint32_t* triangles;
    uint32_t n_triangles;
    uint32_t lo, hi;  // the current level's nodes
};

void leaves_task(void* ctx, uint32_t t, uint32_t) {
    const FillCtx& fc = *(const FillCtx*)ctx;
    dffd_closest* c = fc.c;
    const uint32_t end = (t + 1) * kLeafChunk < fc.n_triangles ? (t + 1) * kLeafChunk : fc.n_triangles;
    for (uint32_t p = t * kLeafChunk; p < end; ++p) {
        const uint32_t* v = fc.triangles + 3 * (size_t)c->order[p];
        double* dst = c->tri_cache + 9 * (size_t)p;
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) dst[3 * j + k] = fc.xyz[3 * (size_t)v[j] + k];
        plane_of(dst, c->tri_plane + 4 * (size_t)p);
    }
}

void nodes_task(void* ctx, uint32_t t, uint32_t) {
    const FillCtx& fc = *(const FillCtx*)ctx;
    const uint32_t b = fc.lo + t * kNodeChunk;
    const uint32_t e = b + kNodeChunk < fc.hi ? b + kNodeChunk : fc.hi;
    for (uint32_t i = b; i < e; ++i) fill_node(fc.c, i);
}

void fill_leaves(dffd_closest* c, const double* xyz, const uint32_t* triangles, uint32_t nt,
                 const dffd::Workers& workers) {
    FillCtx fc{c, xyz, triangles, nt, 0, 0};
    dffd::run_tasks(workers, (nt + kLeafChunk - 1) / kLeafChunk, leaves_task, &fc);
}

void fill_boxes(dffd_closest* c, const dffd::Workers& workers) {
    FillCtx fc{c, nullptr, nullptr, 0, 0, 0};
    for (uint32_t d = c->max_depth + 1; d-- > 0;) {
        fc.lo = c->level_start[d];
        fc.hi = c->level_start[d + 1];
        dffd::run_tasks(workers, (fc.hi - fc.lo + kNodeChunk - 1) / kNodeChunk, nodes_task, &fc);
    }
}

bool valid_parallel(const dffd_parallel* par) { return !par || par->run; }

}  // namespace

extern "C" {

size_t dffd_closest_size(const dffd_closest_limits* limits) {
    if (!limits_valid(limits)) return 0;
    dffd_arena m;
    dffd_arena_init_measure(&m);
    dffd_closest scratch;
    if (layout(&scratch, &m, limits) != DFFD_OK) return 0;
    return m.high_water;
}

dffd_status dffd_closest_init(dffd_closest* c, dffd_arena* arena, const dffd_closest_limits* limits) {
    if (!c || !arena || !limits_valid(limits)) return DFFD_ERR_INVALID_ARGUMENT;
    memset(c, 0, sizeof *c);
    const size_t mark = dffd_arena_mark(arena);
    const dffd_status s = layout(c, arena, limits);
    if (s != DFFD_OK) {
        dffd_arena_release(arena, mark);
        memset(c, 0, sizeof *c);
        return s;
    }
    c->limits = *limits;
    return DFFD_OK;
}

dffd_status dffd_closest_build(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                               const uint32_t* triangles, uint32_t n_triangles) {
    return dffd_closest_build_parallel(c, xyz, n_vertices, triangles, n_triangles, nullptr, 1);
}

dffd_status dffd_closest_build_parallel(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                                        const uint32_t* triangles, uint32_t n_triangles,
                                        const dffd_parallel* par, uint32_t max_workers) {
    if (!c || !valid_parallel(par)) return DFFD_ERR_INVALID_ARGUMENT;
    if (!c->nodes) return DFFD_ERR_STATE;
    c->built = 0;
    c->n_nodes = 0;
    c->n_triangles = 0;
    c->max_depth = 0;
    if (!xyz || !triangles || n_triangles == 0) return DFFD_ERR_INVALID_ARGUMENT;
    if (n_vertices > c->limits.max_vertices || n_triangles > c->limits.max_triangles)
        return DFFD_ERR_CAPACITY;
    for (size_t i = 0; i < 3 * (size_t)n_vertices; ++i)
        if (!coord_ok(xyz[i])) return DFFD_ERR_INVALID_ARGUMENT;
    for (size_t i = 0; i < 3 * (size_t)n_triangles; ++i)
        if (triangles[i] >= n_vertices) return DFFD_ERR_INVALID_ARGUMENT;

    // Morton order of the box centres (the leaf order).
    uint32_t* code = c->scratch;
    uint32_t* code2 = c->scratch + n_triangles;
    uint32_t* order2 = c->scratch + 2 * (size_t)n_triangles;
    double cmin[3] = {INFINITY, INFINITY, INFINITY}, cmax[3] = {-INFINITY, -INFINITY, -INFINITY};
    double* centre = c->tri_cache;  // 3 per triangle, until the cache is filled
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = triangles + 3 * (size_t)t;
        const double* a = xyz + 3 * (size_t)v[0];
        const double* b = xyz + 3 * (size_t)v[1];
        const double* cc = xyz + 3 * (size_t)v[2];
        for (int k = 0; k < 3; ++k) {
            const double m = min3(a[k], b[k], cc[k]) + max3(a[k], b[k], cc[k]);
            centre[3 * (size_t)t + k] = m;
            cmin[k] = std::min(cmin[k], m);
            cmax[k] = std::max(cmax[k], m);
        }
    }
    const double extent = max3(cmax[0] - cmin[0], cmax[1] - cmin[1], cmax[2] - cmin[2]);
    const double scale = extent > 0.0 ? 1024.0 / extent : 0.0;
    for (uint32_t t = 0; t < n_triangles; ++t) {
        code[t] = morton_code(centre + 3 * (size_t)t, cmin, scale);
        c->order[t] = t;
    }
    dffd::radix_sort_30(code, c->order, code2, order2, n_triangles);  // codes below 2^30
    for (int k = 0; k < 3; ++k) c->morton_origin[k] = cmin[k];
    c->morton_scale = scale;
    for (uint32_t p = 0; p < n_triangles; ++p) c->leaf_of[c->order[p]] = p;
    fill_leaves(c, xyz, triangles, n_triangles, dffd::workers_of(par, max_workers));

    // Topology, breadth first: node i's children get the next free indices and the loop reaches
    // them in turn, so the node array is its own queue (no build stack); a level ends where the
    // nodes created by the previous one end.
    const size_t cap = node_capacity(c->limits.max_triangles);
    dffd_closest_node* root = c->nodes;
    memset(root, 0, sizeof *root);
    root->n_tris = n_triangles;
    uint32_t n_nodes = 1, depth = 0, level_end = 1;
    c->level_start[0] = 0;
    for (uint32_t i = 0; i < n_nodes; ++i) {
        if (i == level_end) {
            ++depth;
            c->level_start[depth] = i;  // level depth - 1 ended here
            level_end = n_nodes;
        }
        dffd_closest_node* nd = c->nodes + i;
        const uint32_t b = nd->first, n = nd->n_tris;
        uint32_t rb[4], rn[4], nr = 0;
        if (n == 1) {  // only a one-triangle root
            rb[0] = b;
            rn[0] = 1;
            nr = 1;
        } else {
            const uint32_t m = morton_split(code + b, n);
            const uint32_t half_b[2] = {b, b + m}, half_n[2] = {m, n - m};
            for (int h = 0; h < 2; ++h) {
                if (half_n[h] == 1) {
                    rb[nr] = half_b[h];
                    rn[nr++] = 1;
                } else {
                    const uint32_t m2 = morton_split(code + half_b[h], half_n[h]);
                    rb[nr] = half_b[h];
                    rn[nr++] = m2;
                    rb[nr] = half_b[h] + m2;
                    rn[nr++] = half_n[h] - m2;
                }
            }
        }
        nd->count = nr;
        nd->leaf_mask = 0;
        for (uint32_t k = 0; k < 4; ++k) {
            if (k >= nr) {
                nd->child[k] = 0;
            } else if (rn[k] == 1) {
                nd->child[k] = kLeaf | rb[k];
                nd->leaf_mask |= 1u << k;
            } else {
                if (n_nodes >= cap || depth + 1 > kMaxDepth) return DFFD_ERR_CAPACITY;  // cannot happen
                dffd_closest_node* ch = c->nodes + n_nodes;
                ch->first = rb[k];
                ch->n_tris = rn[k];
                nd->child[k] = n_nodes++;
            }
        }
    }

    c->level_start[depth + 1] = n_nodes;
    c->max_depth = depth;
    fill_boxes(c, dffd::workers_of(par, max_workers));
    c->n_nodes = n_nodes;
    c->n_triangles = n_triangles;
    c->built = 1;
    return DFFD_OK;
}

dffd_status dffd_closest_refit(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                               const uint32_t* triangles, uint32_t n_triangles) {
    return dffd_closest_refit_parallel(c, xyz, n_vertices, triangles, n_triangles, nullptr, 1);
}

dffd_status dffd_closest_refit_parallel(dffd_closest* c, const double* xyz, uint32_t n_vertices,
                                        const uint32_t* triangles, uint32_t n_triangles,
                                        const dffd_parallel* par, uint32_t max_workers) {
    if (!c || !valid_parallel(par)) return DFFD_ERR_INVALID_ARGUMENT;
    if (!c->built) return DFFD_ERR_STATE;
    if (!xyz || !triangles || n_triangles != c->n_triangles) return DFFD_ERR_INVALID_ARGUMENT;
    if (n_vertices > c->limits.max_vertices) return DFFD_ERR_CAPACITY;
    for (size_t i = 0; i < 3 * (size_t)n_vertices; ++i)
        if (!coord_ok(xyz[i])) return DFFD_ERR_INVALID_ARGUMENT;
    for (size_t i = 0; i < 3 * (size_t)n_triangles; ++i)
        if (triangles[i] >= n_vertices) return DFFD_ERR_INVALID_ARGUMENT;
    fill_leaves(c, xyz, triangles, n_triangles, dffd::workers_of(par, max_workers));
    fill_boxes(c, dffd::workers_of(par, max_workers));
    return DFFD_OK;
}

dffd_status dffd_closest_query_stats(const dffd_closest* c, const double q[3], uint32_t hint,
                                     dffd_closest_hit* hit, dffd_closest_stats* stats) {
    if (!c || !q || !hit) return DFFD_ERR_INVALID_ARGUMENT;
    if (!c->built) return DFFD_ERR_STATE;
    if (!query_args_ok(c, q, hint)) return DFFD_ERR_INVALID_ARGUMENT;
    Counters ctr;
    query_one(c, q, hint, hit, &ctr);
    add_stats(stats, 1, ctr);
    return DFFD_OK;
}

dffd_status dffd_closest_query(const dffd_closest* c, const double q[3], uint32_t hint,
                               dffd_closest_hit* hit) {
    return dffd_closest_query_stats(c, q, hint, hit, nullptr);
}

dffd_status dffd_closest_query_batch(const dffd_closest* c, uint32_t n, const double* q,
                                     const uint32_t* hints, dffd_closest_hit* hits,
                                     dffd_closest_stats* stats) {
    if (!c || ((!q || !hits) && n > 0)) return DFFD_ERR_INVALID_ARGUMENT;
    if (!c->built) return DFFD_ERR_STATE;
    for (uint32_t i = 0; i < n; ++i)
        if (!query_args_ok(c, q + 3 * (size_t)i, hints ? hints[i] : kNone)) return DFFD_ERR_INVALID_ARGUMENT;
    // Packets of up to kPacket coherent points (about 6.5 KB of stack each), the rest two
    // searches at a time; the answers are those of single queries either way.
    Counters ctr;
    for (uint32_t i = 0; i < n; i += kPacket) {
        const uint32_t m = n - i < kPacket ? n - i : kPacket;
        query_packet(c, m, q + 3 * (size_t)i, hints ? hints + i : nullptr, hits + i, &ctr);
    }
    add_stats(stats, n, ctr);
    return DFFD_OK;
}

void dffd_closest_point_triangle(const double q[3], const double a[3], const double b[3],
                                 const double c[3], dffd_closest_hit* hit) {
    TriResult r;
    closest_on_triangle(q, a, b, c, &r);
    to_hit(r, kNone, hit);
}

}  // extern "C"
