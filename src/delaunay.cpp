// dffd: incremental Bowyer-Watson 3D Delaunay triangulation (see include/dffd/delaunay.h).
//
// Bowyer, "Computing Dirichlet tessellations", Comput. J. 24(2), 1981; Watson, "Computing the
// n-dimensional Delaunay tessellation with application to Voronoi polytopes", same issue.
// Insertion order: BRIO + Hilbert (spatial_sort.h). Location: visibility walk with a randomized
// face order (Devillers, Pion & Teillaud, "Walking in a triangulation", IJFCS 13(2), 2002).
// Hull: one infinite vertex; a point coplanar with a hull facet is in conflict with the infinite
// tetrahedron iff it is in conflict with the finite tetrahedron behind that facet (its
// circumsphere cuts the facet's plane in the facet's circumcircle), which keeps the cavity
// consistent with the perturbed in-sphere test.
#include "dffd/delaunay.h"

#include <math.h>
#include <string.h>

#include "delaunay_internal.h"
#include "object.h"
#include "predicates_inline.h"
#include "spatial_sort.h"

namespace {

using dffd::kCodeMask;
using dffd::kFlag;

constexpr uint32_t INF = DFFD_INFINITE_VERTEX;
constexpr uint32_t FREE = DFFD_FREE_SLOT;
constexpr uint32_t kNone = 0xffffffffu;
constexpr uint32_t kMaxPoints = 0x7ffffffeu;  // indices stay below dffd::kQueryIndex
constexpr uint32_t kMaxTets = 0x1fffffffu;    // codes (slot << 2 | face) leave bit 31 free

// Cavities with at most this many boundary vertices are stitched through a direct table indexed
// by local vertex numbers (local_link); larger ones through the hash table (hash_link).
constexpr uint32_t kLocalMax = 64;

// Words of one boundary-face record in cav_faces.
constexpr uint32_t kFaceWords = 6;

// kFaceOriented[j]: slots (a, b, c) of the face opposite slot j, ordered so that
// orient3d(v[a], v[b], v[c], v[j]) > 0 in a positively oriented tetrahedron.
constexpr uint8_t kFaceOriented[4][3] = {{1, 3, 2}, {0, 2, 3}, {0, 3, 1}, {0, 1, 2}};

// kNewFaceEdges[j]: for a new tetrahedron whose new vertex is at slot j, its three faces through
// the new vertex as (slot opposite the face, from, to): the face holds the new vertex and the
// boundary edge from -> to, directed as the oriented boundary face (kFaceOriented[j]) runs.
constexpr uint8_t kNewFaceEdges[4][3][3] = {
    {{1, 3, 2}, {3, 2, 1}, {2, 1, 3}},
    {{0, 2, 3}, {2, 3, 0}, {3, 0, 2}},
    {{0, 3, 1}, {3, 1, 0}, {1, 0, 3}},
    {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}},
};

inline uint32_t* T(dffd_delaunay* dt, uint32_t t) { return dt->tets + 8 * (size_t)t; }
inline const double* P(const dffd_delaunay* dt, uint32_t v) { return dt->verts[v].xyz; }
inline uint32_t perturbation_index(const dffd_delaunay* dt, uint32_t v) {
    return dt->verts[v].input & ~DFFD_DUPLICATE_BIT;
}
// The neighbour word a code designates: slot code >> 2, face code & 3.
inline uint32_t* nword(dffd_delaunay* dt, uint32_t code) {
    return dt->tets + 8 * (size_t)(code >> 2) + 4 + (code & 3u);
}

uint32_t cavity_face_capacity(uint32_t max_cavity) {
    // A cavity is a ball whose vertices all lie on its boundary: F = 2V - 4 boundary faces and
    // at least V - 3 tetrahedra, hence F <= 2 T + 2.
    return 2 * max_cavity + 4;
}

uint32_t edge_table_buckets(uint32_t face_cap) {
    // 3 F directed edges (each boundary edge once in each direction): at most 3/4 full for the
    // largest cavity; a typical cavity uses only its first 12 F buckets (1/4 full).
    const uint64_t want = 4ull * face_cap;
    uint32_t b = 64;
    while (b < want) b <<= 1;
    return b;
}

bool limits_valid(const dffd_delaunay_limits* l) {
    return l && l->max_points >= 1 && l->max_points <= kMaxPoints && l->max_tets >= 1 &&
           l->max_tets <= kMaxTets && l->max_cavity >= 1 && l->max_cavity <= (1u << 24);
}

// Carves every array in a fixed order (object.h); on a measuring arena nothing is written.
dffd_status layout(dffd_delaunay* dt, dffd_arena* a, const dffd_delaunay_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const size_t np = l->max_points, nt = l->max_tets;
    const uint32_t face_cap = cavity_face_capacity(l->max_cavity);
    const uint32_t buckets = edge_table_buckets(face_cap);
    dffd::Carver carve(a);
    carve(dt->verts, np, 16);
    // 32-byte records; the array doubles as the spatial sort's scratch.
    carve(dt->tets, 8 * nt, 16);
    // 4 spare entries each: the cavity search writes one entry ahead in both lists.
    carve(dt->cav_tets, (size_t)l->max_cavity + 4, 4);
    carve(dt->cav_faces, (size_t)kFaceWords * (face_cap + 4), 4);
    carve(dt->cav_local, 4 * (size_t)face_cap, 4);
    carve(dt->cav_inner, (size_t)l->max_cavity + 4, 4);
    carve(dt->local_table, (size_t)kLocalMax * kLocalMax, 16);
    carve(dt->edge_table, 4 * (size_t)buckets, 16);
    if (carve.status != DFFD_OK) return carve.status;
    dt->cav_face_cap = face_cap;
    dt->edge_mask = buckets - 1;
    dt->free_head = FREE;
    if (!a->measuring) memset(dt->edge_table, 0, sizeof(uint32_t) * 4 * (size_t)buckets);
    return DFFD_OK;
}

// An empty triangulation of the vertices in place, before its first simplex: the counters, the
// free list, the walk's generator and the tags' epochs start again.
void restart(dffd_delaunay* dt) {
    memset(&dt->stats, 0, sizeof dt->stats);
    dt->n_duplicates = 0;
    dt->n_tets = 0;
    dt->slots_used = 0;
    dt->free_head = FREE;
    dt->free_count = 0;
    dt->rng = 0x2545f491u;
    dt->inf_tag = 0;
    dt->vert_epoch = 0;
}

inline uint32_t next_rng(dffd_delaunay* dt) {
    // xorshift32 (Marsaglia 2003): the walk's face order, reproducible.
    uint32_t x = dt->rng;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    dt->rng = x;
    return x;
}

// Side of p relative to face i of the finite tetrahedron t: orient3d with vertex i replaced.
inline int orient_replaced(dffd_delaunay* dt, uint32_t t, uint32_t i, const double* p) {
    const uint32_t* v = T(dt, t);
    const double* q[4] = {P(dt, v[0]), P(dt, v[1]), P(dt, v[2]), P(dt, v[3])};
    q[i] = p;
    return dffd::pred::orient3d(q[0], q[1], q[2], q[3], &dt->stats.predicates);
}

// Conflict test with a precomputed circumsphere sp = (k0, k1, k2, e) relative to the slot's vertex
// a (delaunay.h; built by src/sibson.cpp, which derives the bound |k_i - k*_i| <= e, k* = 2 (c* - a)
// from the exact circumcentre c*). p is strictly inside iff g* = |X|^2 - X . k* < 0, X = p - a
// exactly; on the sphere (g* = 0) the symbolic perturbation decides, never this test. Returns
// true with *inside when the computed g certifies the sign of g*, false to leave the decision to
// the in-sphere predicate (filter, then exact arithmetic).
//
// Forward error bound (u = 2^-53, g_n = n u / (1 - n u), as in predicates_inline.h):
//     x_i = fl(p_i - a_i) = X_i (1 + d)       (exact when subnormal),
//     xx = fl(fl(fl(x0 x0) + fl(x1 x1)) + fl(x2 x2)),  xk = fl(fl(fl(x0 k0) + fl(x1 k1)) + fl(x2 k2)),
//     g = fl(xx - xk).
// Each X_i^2 reaches xx through 5 factors (1 + d) (the difference twice, the square, 2 sums), so
// |xx - |X|^2| <= g_5 |X|^2. Each X_i k_i reaches xk through 4, and X_i k_i - X_i k*_i is at most
// |X_i| e, so |xk - X . k*| <= g_4 sum |X_i| |k_i| + e sum |X_i|. With |X_i| <= |x_i| / (1 - u):
//     |(xx - xk) - g*| <= (g_5 sum x_i^2 + g_4 sum |x_i| |k_i|) / (1 - u)^2 + e sum |x_i| / (1 - u).
// The last operation (predicates_inline.h, "key fact"): sign(g) = sign(xx - xk) and
// |xx - xk| >= |g| / (1 + u), so |g| > (1 + u) x [the bound] certifies sign(g*) = sign(g).
// The test evaluates E = fl(fl(fl(8u fl(xx + xa)) + fl(e l1)) + 2^-1060) with
// xa = fl(fl(fl(|x0| |k0|) + fl(|x1| |k1|)) + fl(|x2| |k2|)), l1 = fl(fl(|x0| + |x1|) + |x2|):
// sums and products of nonnegative numbers, each at least its exact value times (1 - u)^r.
//   - xx + xa: xx >= (1 - u)^3 sum x_i^2, xa >= (1 - u)^3 sum |x_i| |k_i|; then 8u x, +, +: 8u
//     (1 - u)^7 >= (1 + u) g_5 / (1 - u)^2 (about 5 (1 + 8u) u), which also covers g_4.
//   - e l1 >= (1 - u)^5 e sum |x_i| after the two final sums; the build's factor 1 + 2^-40 in e
//     (src/sibson.cpp) covers (1 + u) / (1 - u)^6.
//   - Underflow: each of the 6 products of g may carry an absolute error of 2^-1075 instead
//     (differences and sums are exact in the subnormal range), and the 8 products of E may lose
//     as much: 2^-1060 > (1 + u) 14 x 2^-1075 / (1 - u).
//   - Overflow makes E infinite (xx, xa or e l1 infinite) or NaN (inf x 0; the cache's "no fast
//     test" is e = inf), and |g| > E is then false. Only the last subtraction can overflow with E
//     finite; the exact xx - xk then exceeds DBL_MAX >= E and has g's sign.
// The bound is about 8u (|x|^2 + |x| |k|) + e |x|_1 with e about a few hundred u times the
// tetrahedron's size for a well-shaped one: the cache decides all but the queries within about
// 10^-13 relative of the sphere, which the predicates then decide.
constexpr double kSphereRel = 8.0 * 0x1p-53;
constexpr double kSphereAbs = 0x1p-1060;
inline bool sphere_decides(const double* sp, const double* a, const double* p, bool* inside) {
    const double x0 = p[0] - a[0], x1 = p[1] - a[1], x2 = p[2] - a[2];
    const double xx = (x0 * x0 + x1 * x1) + x2 * x2;
    const double xk = (x0 * sp[0] + x1 * sp[1]) + x2 * sp[2];
    const double g = xx - xk;
    const double ax0 = fabs(x0), ax1 = fabs(x1), ax2 = fabs(x2);
    const double xa = (ax0 * fabs(sp[0]) + ax1 * fabs(sp[1])) + ax2 * fabs(sp[2]);
    const double l1 = (ax0 + ax1) + ax2;
    const double bound = (kSphereRel * (xx + xa) + sp[3] * l1) + kSphereAbs;
    *inside = g < 0.0;
    return fabs(g) > bound;
}

// The rare in-sphere cases the semi-static filter cannot decide (the dynamic filter, the exact
// determinant, then the symbolic perturbation).
__attribute__((noinline)) bool finite_conflict_slow(dffd_delaunay* dt, const uint32_t* v,
                                                    const double* p, uint32_t p_index) {
    return dffd::pred::insphere_sos_unfiltered(P(dt, v[0]), P(dt, v[1]), P(dt, v[2]), P(dt, v[3]), p,
                                    perturbation_index(dt, v[0]), perturbation_index(dt, v[1]),
                                    perturbation_index(dt, v[2]), perturbation_index(dt, v[3]),
                                    p_index, &dt->stats.predicates) > 0;
}

inline bool finite_conflict(dffd_delaunay* dt, const uint32_t* v, const double* p, uint32_t p_index) {
    const int s = dffd::pred::filter::insphere(P(dt, v[0]), P(dt, v[1]), P(dt, v[2]), P(dt, v[3]), p);
    if (s != 0) {
        ++dt->stats.predicates.insphere_filter;
        return s > 0;
    }
    return finite_conflict_slow(dt, v, p, p_index);
}

inline bool in_conflict(dffd_delaunay* dt, uint32_t t, const double* p, uint32_t p_index) {
    const uint32_t* v = T(dt, t);
    if (v[3] != INF) return finite_conflict(dt, v, p, p_index);
    // Infinite tetrahedron: p replacing the vertex at infinity tells the side of the hull facet.
    const int o = dffd::pred::orient3d(P(dt, v[0]), P(dt, v[1]), P(dt, v[2]), p, &dt->stats.predicates);
    if (o != 0) return o > 0;
    const uint32_t behind = (v[7] & kCodeMask) >> 2;
    return finite_conflict(dt, T(dt, behind), p, p_index);
}

inline uint32_t alloc_slot(dffd_delaunay* dt) {
    if (dt->free_head != FREE) {
        const uint32_t s = dt->free_head;
        dt->free_head = T(dt, s)[4];
        dt->free_count--;
        return s;
    }
    return dt->slots_used++;
}

inline void free_slot(dffd_delaunay* dt, uint32_t s) {
    uint32_t* r = T(dt, s);
    r[0] = FREE;
    r[4] = dt->free_head;
    r[5] = 0;
    dt->free_head = s;
    dt->free_count++;
}

// The faces through the new vertex of the tetrahedra just created: each holds the new vertex
// and one edge of the cavity boundary, shared by exactly two new tetrahedra. The boundary faces
// are oriented consistently (the new vertex on the positive side of each), so the two traverse
// their common edge in opposite directions: pass 1 files every face under its directed edge
// (a -> b), pass 2 finds each face's partner under (b -> a). Buckets are valid for the current
// stamp only, so the table is never cleared; only as many buckets as the cavity needs are used,
// and they stay in the cache from one insertion to the next.
inline uint32_t edge_bucket(uint32_t a, uint32_t b, uint32_t mask) {
    return (uint32_t)(((((uint64_t)a << 32) | b) * 0x9e3779b97f4a7c15ull) >> 40) & mask;
}

void hash_link(dffd_delaunay* dt, uint32_t n_faces) {
    if (++dt->edge_stamp == 0) {  // wrapped: forget every old bucket
        for (uint32_t b = 0; b <= dt->edge_mask; ++b) dt->edge_table[4 * (size_t)b + 3] = 0;
        dt->edge_stamp = 1;
    }
    const uint32_t stamp = dt->edge_stamp;
    uint32_t mask = dt->edge_mask < 63 ? dt->edge_mask : 63;
    while (mask < 12 * n_faces && mask < dt->edge_mask) mask = 2 * mask + 1;
    uint32_t* table = dt->edge_table;
    const uint32_t* faces = dt->cav_faces;
    // Pass 1: file each face through the new vertex under its directed boundary edge.
    for (uint32_t f = 0; f < n_faces; ++f) {
        const uint32_t code4 = faces[kFaceWords * (size_t)f + 4];
        const uint32_t s = code4 >> 2;
        const uint32_t* v = T(dt, s);
        const uint8_t(*edges)[3] = kNewFaceEdges[code4 & 3u];
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = v[edges[e][1]], b = v[edges[e][2]];
            uint32_t h = edge_bucket(a, b, mask);
            while (table[4 * (size_t)h + 3] == stamp) h = (h + 1) & mask;
            uint32_t* bk = table + 4 * (size_t)h;
            bk[0] = a;
            bk[1] = b;
            bk[2] = 4 * s + edges[e][0];
            bk[3] = stamp;
        }
    }
    // Pass 2: each face's partner is filed under the reversed edge.
    for (uint32_t f = 0; f < n_faces; ++f) {
        const uint32_t code4 = faces[kFaceWords * (size_t)f + 4];
        const uint32_t s = code4 >> 2;
        uint32_t* r = T(dt, s);
        const uint8_t(*edges)[3] = kNewFaceEdges[code4 & 3u];
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = r[edges[e][1]], b = r[edges[e][2]];
            uint32_t h = edge_bucket(b, a, mask);
            while (table[4 * (size_t)h] != b || table[4 * (size_t)h + 1] != a ||
                   table[4 * (size_t)h + 3] != stamp)
                h = (h + 1) & mask;
            r[4 + edges[e][0]] = table[4 * (size_t)h + 2];
        }
    }
}

// The same stitching for the usual small cavity, without hashing: the boundary vertices get
// local numbers 0..V-1, remembered in their tags for the current epoch (the vertex at infinity
// has its tag in the object), and the directed edge (a -> b) is the cell [a][b] of a
// kLocalMax^2 table. Each cell read in the second pass was written in the first, so the table
// needs no clearing. Returns false (nothing linked) when the cavity has more than kLocalMax
// boundary vertices.
bool local_link(dffd_delaunay* dt, uint32_t n_faces) {
    if (++dt->vert_epoch > 0xffffffu) dffd::dt_reset_tags(dt);  // 24-bit epochs wrapped
    const uint32_t epoch = dt->vert_epoch;
    const uint32_t* faces = dt->cav_faces;
    uint8_t* loc = dt->cav_local;
    uint32_t nv = 0;
    // Local numbers of the three vertices of each boundary face, in kFaceOriented order;
    // branch-free (the new/seen test is not predictable).
    for (uint32_t f = 0; f < n_faces; ++f) {
        const uint32_t code4 = faces[kFaceWords * (size_t)f + 4];
        const uint32_t* v = T(dt, code4 >> 2);
        const uint8_t* o = kFaceOriented[code4 & 3u];
        for (int k = 0; k < 3; ++k) {
            const uint32_t w = v[o[k]];
            uint32_t* tp = w == INF ? &dt->inf_tag : &dt->verts[w].tag;
            const uint32_t tag = *tp;
            // Bit masks rather than branches: whether a vertex was seen is not predictable.
            const uint32_t seen = 0u - (uint32_t)((tag >> 8) == epoch);
            const uint32_t fresh = (epoch << 8) | (nv & 0xffu);
            const uint32_t now = (tag & seen) | (fresh & ~seen);
            *tp = now;
            nv += 1u + seen;  // + 1 - 1 when seen
            loc[4 * (size_t)f + k] = (uint8_t)(now & 0xffu);
        }
    }
    if (nv > kLocalMax) return false;
    uint32_t* table = dt->local_table;
    for (uint32_t f = 0; f < n_faces; ++f) {
        const uint32_t code4 = faces[kFaceWords * (size_t)f + 4];
        const uint32_t base = 4 * (code4 >> 2);
        const uint8_t* o = kFaceOriented[code4 & 3u];
        const uint32_t l0 = loc[4 * (size_t)f], l1 = loc[4 * (size_t)f + 1], l2 = loc[4 * (size_t)f + 2];
        // The face opposite slot o[k] holds the new vertex and the edge o[k+1] -> o[k+2].
        table[l1 * kLocalMax + l2] = base + o[0];
        table[l2 * kLocalMax + l0] = base + o[1];
        table[l0 * kLocalMax + l1] = base + o[2];
    }
    for (uint32_t f = 0; f < n_faces; ++f) {
        const uint32_t code4 = faces[kFaceWords * (size_t)f + 4];
        uint32_t* r = T(dt, code4 >> 2);
        const uint8_t* o = kFaceOriented[code4 & 3u];
        const uint32_t l0 = loc[4 * (size_t)f], l1 = loc[4 * (size_t)f + 1], l2 = loc[4 * (size_t)f + 2];
        r[4 + o[0]] = table[l2 * kLocalMax + l1];
        r[4 + o[1]] = table[l0 * kLocalMax + l2];
        r[4 + o[2]] = table[l1 * kLocalMax + l0];
    }
    return true;
}

// Replaces the cavity by the tetrahedra joining the new vertex to its boundary faces.
dffd_status fill_cavity(dffd_delaunay* dt, uint32_t n_cav, uint32_t n_faces) {
    if (n_faces > n_cav) {
        const uint64_t avail = (uint64_t)dt->free_count + (dt->limits.max_tets - dt->slots_used);
        if (n_faces - n_cav > avail) {
            dffd::dt_clear_cavity_marks(dt, n_cav, n_faces);
            return DFFD_ERR_CAPACITY;
        }
    }
    uint32_t* faces = dt->cav_faces;
    uint32_t finite_new = kNone;
    for (uint32_t b = 0; b < n_faces; ++b) {
        uint32_t* f = faces + kFaceWords * (size_t)b;
        const uint32_t s = b < n_cav ? dt->cav_tets[b] : alloc_slot(dt);
        const uint32_t j = f[4] & 3u;
        uint32_t* r = T(dt, s);
        r[0] = f[0];
        r[1] = f[1];
        r[2] = f[2];
        r[3] = f[3];
        const uint32_t outside = f[5];
        T(dt, outside >> 2)[5] &= kCodeMask;  // its "tested, not in conflict" flag
        r[4 + j] = outside;
        *nword(dt, outside) = (s << 2) | j;
        f[4] = (s << 2) | j;  // the new slot, for the linking pass
        if (finite_new == kNone && f[3] != INF) finite_new = s;
    }
    for (uint32_t b = n_faces; b < n_cav; ++b) free_slot(dt, dt->cav_tets[b]);
    if (!local_link(dt, n_faces)) hash_link(dt, n_faces);
    dt->n_tets += n_faces - n_cav;
    if (finite_new != kNone) dt->last_tet = finite_new;
    return DFFD_OK;
}

inline bool same_point(const double* a, const double* b) {
    return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
}

bool collinear(const double* a, const double* b, const double* c, dffd_predicate_stats* st) {
    const double axy[2] = {a[0], a[1]}, bxy[2] = {b[0], b[1]}, cxy[2] = {c[0], c[1]};
    const double ayz[2] = {a[1], a[2]}, byz[2] = {b[1], b[2]}, cyz[2] = {c[1], c[2]};
    const double azx[2] = {a[2], a[0]}, bzx[2] = {b[2], b[0]}, czx[2] = {c[2], c[0]};
    return dffd::pred::orient2d(axy, bxy, cxy, st) == 0 && dffd::pred::orient2d(ayz, byz, cyz, st) == 0 &&
           dffd::pred::orient2d(azx, bzx, czx, st) == 0;
}

void swap_points(dffd_delaunay* dt, uint32_t i, uint32_t j) {
    if (i == j) return;
    const dffd_delaunay_vertex t = dt->verts[i];
    dt->verts[i] = dt->verts[j];
    dt->verts[j] = t;
}

// Picks 4 affinely independent points, moves them to the front of the insertion order and
// builds their tetrahedron with its 4 infinite neighbours.
dffd_status first_simplex(dffd_delaunay* dt) {
    const uint32_t n = dt->n_points;
    dffd_predicate_stats* st = &dt->stats.predicates;
    uint32_t i1 = 1;
    while (i1 < n && same_point(P(dt, 0), P(dt, i1))) ++i1;
    if (i1 == n) return DFFD_ERR_DEGENERATE;
    uint32_t i2 = i1 + 1;
    while (i2 < n && collinear(P(dt, 0), P(dt, i1), P(dt, i2), st)) ++i2;
    if (i2 >= n) return DFFD_ERR_DEGENERATE;
    uint32_t i3 = i2 + 1;
    while (i3 < n && dffd::pred::orient3d(P(dt, 0), P(dt, i1), P(dt, i2), P(dt, i3), st) == 0) ++i3;
    if (i3 >= n) return DFFD_ERR_DEGENERATE;
    swap_points(dt, 1, i1);
    swap_points(dt, 2, i2);
    swap_points(dt, 3, i3);
    uint32_t v[4] = {0, 1, 2, 3};
    if (dffd::pred::orient3d(P(dt, 0), P(dt, 1), P(dt, 2), P(dt, 3), st) < 0) {
        v[2] = 3;
        v[3] = 2;
    }
    // Slot 0: the finite tetrahedron. Slot 1 + i: the infinite one on its face i: that face's
    // vertices in the order that has the tetrahedron's vertex i on the negative side (the
    // hull facet seen from outside), the vertex at infinity at slot 3.
    for (uint32_t s = 0; s < 5; ++s) {
        const uint32_t t = alloc_slot(dt);
        uint32_t* w = T(dt, t);
        if (s == 0) {
            for (int k = 0; k < 4; ++k) w[k] = v[k];
            continue;
        }
        const uint8_t* o = kFaceOriented[s - 1];
        w[0] = v[o[0]];
        w[1] = v[o[2]];
        w[2] = v[o[1]];
        w[3] = INF;
    }
    // Neighbours by matching the vertex sets of faces (5 tetrahedra: brute force is fine).
    for (uint32_t t = 0; t < 5; ++t)
        for (uint32_t i = 0; i < 4; ++i) {
            const uint32_t* w = T(dt, t);
            uint32_t key = 0;
            for (uint32_t k = 0; k < 4; ++k)
                if (k != i) key |= 1u << (w[k] == INF ? 4 : w[k]);
            for (uint32_t u = 0; u < 5; ++u) {
                if (u == t) continue;
                const uint32_t* x = T(dt, u);
                for (uint32_t j = 0; j < 4; ++j) {
                    uint32_t key2 = 0;
                    for (uint32_t k = 0; k < 4; ++k)
                        if (k != j) key2 |= 1u << (x[k] == INF ? 4 : x[k]);
                    if (key2 == key) T(dt, t)[4 + i] = 4 * u + j;
                }
            }
        }
    dt->n_tets = 5;
    dt->last_tet = 0;
    return DFFD_OK;
}

// Inserts verts[4..n_points) after first_simplex. A point equal (==) to a vertex already inserted
// is a duplicate: flagged, its tag set to that vertex, and skipped. Each set of equal points keeps
// its lowest input index: when the duplicate's index is lower than the kept vertex's, the two
// records swap their input indices (same coordinates, so nothing geometric changes). The input
// index is also the vertex's rank in the symbolic perturbation, so the swap is only made while
// no perturbed decision has been taken in this build (until then every decision was an exact
// nonzero sign, which no relabelling changes); after one, *relabel is set instead and the caller
// builds again with the labels fixed.
dffd_status insert_points(dffd_delaunay* dt, bool* relabel) {
    const uint32_t n = dt->n_points;
    for (uint32_t k = 4; k < n; ++k) {
        const double* p = P(dt, k);
        uint32_t t = 0;
        dffd_status s = dffd::dt_locate(dt, p, dt->last_tet, &t, nullptr);
        if (s != DFFD_OK) return s;
        const uint32_t* v = T(dt, t);
        if (v[3] != INF) {
            uint32_t twin = kNone;
            for (int i = 0; i < 4; ++i)
                if (twin == kNone && same_point(p, P(dt, v[i]))) twin = v[i];
            if (twin != kNone) {
                dffd_delaunay_vertex* d = dt->verts + k;
                dffd_delaunay_vertex* w = dt->verts + twin;
                const uint32_t mine = d->input;
                d->tag = twin;
                d->input |= DFFD_DUPLICATE_BIT;
                dt->n_duplicates++;
                if (mine < w->input) {
                    if (dt->stats.predicates.insphere_perturbed == 0) {
                        d->input = w->input | DFFD_DUPLICATE_BIT;
                        w->input = mine;
                    } else {
                        *relabel = true;
                    }
                }
                continue;
            }
        } else {
            dt->stats.hull_insertions++;
        }
        uint32_t nc = 0, nf = 0;
        s = dffd::dt_conflict_cavity(dt, p, perturbation_index(dt, k), k, t, &nc, &nf, nullptr);
        if (s != DFFD_OK) return s;
        s = fill_cavity(dt, nc, nf);
        if (s != DFFD_OK) return s;
    }
    return DFFD_OK;
}

}  // namespace

namespace dffd {

dffd_status dt_locate(dffd_delaunay* dt, const double* p, uint32_t start, uint32_t* tet,
                      bool* on_face) {
    uint32_t t = start;
    uint32_t from = 4;  // face of t we entered through (4: none)
    bool zero = false;  // some face of the current tet has p on its plane
    // A visibility walk with exact predicates cannot cycle in a Delaunay triangulation; the
    // bound only turns a bug into an error instead of a hang.
    const uint64_t limit = 4ull * dt->slots_used + 64;
    uint64_t steps = 0;
    for (;;) {
        const uint32_t r = next_rng(dt) >> 30;
        uint32_t next = kNone;
        zero = false;
        for (uint32_t m = 0; m < 4; ++m) {
            const uint32_t i = (r + m) & 3u;
            if (i == from) continue;  // p is strictly on the inner side of the face we came in by
            const int o = orient_replaced(dt, t, i, p);
            if (o < 0) {
                next = T(dt, t)[4 + i] & kCodeMask;
                break;
            }
            zero |= o == 0;
        }
        if (next == kNone) {
            *tet = t;
            break;
        }
        t = next >> 2;
        from = next & 3u;
        if (++steps > limit) return DFFD_ERR_NUMERIC;
        if (T(dt, t)[3] == INF) {
            *tet = t;
            break;
        }
    }
    dt->stats.walk_steps += steps + 1;
    if (on_face) *on_face = zero;
    return DFFD_OK;
}

void dt_reset_tags(dffd_delaunay* dt) {
    // A duplicate's tag is not scratch: it names the vertex it duplicates.
    for (uint32_t v = 0; v < dt->n_points; ++v)
        if (!(dt->verts[v].input & DFFD_DUPLICATE_BIT)) dt->verts[v].tag = 0;
    dt->inf_tag = 0;
    dt->vert_epoch = 1;
}

void dt_clear_cavity_marks(dffd_delaunay* dt, uint32_t n_tets, uint32_t n_faces) {
    for (uint32_t q = 0; q < n_tets; ++q) T(dt, dt->cav_tets[q])[4] &= kCodeMask;
    for (uint32_t f = 0; f < n_faces; ++f)
        T(dt, dt->cav_faces[kFaceWords * (size_t)f + 5] >> 2)[5] &= kCodeMask;
}

dffd_status dt_conflict_cavity(dffd_delaunay* dt, const double* p, uint32_t p_index,
                               uint32_t new_vertex, uint32_t seed, uint32_t* n_tets,
                               uint32_t* n_faces, const double* spheres) {
    // Marks live in bit 31 of the neighbour words: word 4 "in the cavity", word 5 "tested, not
    // in conflict"; they are cleared when the cavity is filled (or by dt_clear_cavity_marks).
    const uint32_t max_cav = dt->limits.max_cavity, face_cap = dt->cav_face_cap;
    uint32_t* cav = dt->cav_tets;
    uint32_t nc = 1, nf = 0;
    uint32_t n_inf = T(dt, seed)[3] == INF ? 1u : 0u;  // infinite tetrahedra in the cavity
    cav[0] = seed;
    T(dt, seed)[4] |= kFlag;
    dffd_status status = DFFD_OK;
    for (uint32_t q = 0; q < nc && status == DFFD_OK; ++q) {
        const uint32_t t = cav[q];
        // First the neighbours' in-sphere tests, all of them, then the branches on their
        // results: the tests are independent, so the processor overlaps them instead of
        // waiting for each one behind a hard-to-predict branch.
        uint32_t cand_face[4], cand_code[4];
        bool conflict[4];
        uint32_t n_cand = 0;
        const uint32_t nc_before = nc;
        // Neighbours not yet in the cavity; compacted without branching (whether a neighbour
        // is already in is a coin toss for the branch predictor).
        for (uint32_t j = 0; j < 4; ++j) {
            const uint32_t code = T(dt, t)[4 + j] & kCodeMask;
            const uint32_t* u = T(dt, code >> 2);
            cand_face[n_cand] = j;
            cand_code[n_cand] = code;
            n_cand += (u[4] & kFlag) ? 0u : 1u;
        }
        const uint32_t* tv = T(dt, t);
        if (tv[3] != INF) {
            // The candidates share three vertices with t: lift t's vertices relative to p once.
            // The test across face j runs on t's rows with row j replaced by the neighbour's
            // far vertex: that tetrahedron is negatively oriented (the far vertex is on the
            // other side of face j), so p is inside the neighbour's sphere iff the sign is < 0.
            double rows[4][4];
            for (int k = 0; k < 4; ++k) dffd::pred::filter::lifted_row(P(dt, tv[k]), p, rows[k]);
            for (uint32_t c = 0; c < n_cand; ++c) {
                const uint32_t code = cand_code[c];
                const uint32_t* u = T(dt, code >> 2);
                if (u[5] & kFlag) {
                    conflict[c] = false;
                } else if (u[3] == INF) {
                    conflict[c] = in_conflict(dt, code >> 2, p, p_index);
                } else if (spheres && sphere_decides(spheres + 4 * (size_t)(code >> 2), P(dt, u[0]), p, &conflict[c])) {
                    ++dt->stats.predicates.insphere_filter;
                } else {
                    const uint32_t j = cand_face[c];
                    double far[4];
                    dffd::pred::filter::lifted_row(P(dt, u[code & 3u]), p, far);
                    const double* r[4] = {rows[0], rows[1], rows[2], rows[3]};
                    r[j] = far;
                    const int sgn = dffd::pred::filter::insphere_lifted(r[0], r[1], r[2], r[3]);
                    if (sgn != 0) {
                        ++dt->stats.predicates.insphere_filter;
                        conflict[c] = sgn < 0;
                    } else {
                        conflict[c] = finite_conflict_slow(dt, u, p, p_index);
                    }
                }
            }
        } else {
            for (uint32_t c = 0; c < n_cand; ++c) {
                uint32_t* u = T(dt, cand_code[c] >> 2);
                conflict[c] = !(u[5] & kFlag) && in_conflict(dt, cand_code[c] >> 2, p, p_index);
            }
        }
        // Faces of t whose neighbour is in the cavity (the Sibson volumes need them), gathered
        // in the loop below.
        uint32_t inner = 0xfu;
        // Both lists get an entry written for every candidate and advance by the outcome,
        // again without a branch on it (the arrays have 4 spare entries for these writes).
        const uint32_t* tv4 = T(dt, t);
        for (uint32_t c = 0; c < n_cand; ++c) {
            const uint32_t code = cand_code[c], j = cand_face[c];
            uint32_t* u = T(dt, code >> 2);
            const uint32_t in_cav = conflict[c] ? 1u : 0u;
            cav[nc] = code >> 2;
            uint32_t* f = dt->cav_faces + kFaceWords * (size_t)nf;
            f[0] = tv4[0];
            f[1] = tv4[1];
            f[2] = tv4[2];
            f[3] = tv4[3];
            f[j] = new_vertex;
            f[4] = (t << 2) | j;
            f[5] = code;
            u[4] |= kFlag & (0u - in_cav);
            u[5] |= kFlag & (in_cav - 1u);
            inner &= ~((1u - in_cav) << j);
            n_inf += in_cav & (u[3] == INF ? 1u : 0u);
            nc += in_cav;
            nf += 1u - in_cav;
        }
        dt->cav_inner[q] = (uint8_t)inner;
        // Prefetch the neighbours of the tetrahedra that just joined (tested when they come
        // out of the queue).
        for (uint32_t i = nc_before; i < nc; ++i) {
            const uint32_t* u = T(dt, cav[i]);
            for (int k = 0; k < 4; ++k) __builtin_prefetch(T(dt, (u[4 + k] & kCodeMask) >> 2));
        }
        if (nc > max_cav || nf > face_cap) status = DFFD_ERR_CAPACITY;
    }
    *n_tets = nc;
    *n_faces = nf;
    dt->cav_infinite = n_inf;
    if (status != DFFD_OK) {
        dt_clear_cavity_marks(dt, nc, nf);
        return status;
    }
    dt->stats.cavity_tets += nc;
    if (nc > dt->stats.max_cavity_seen) dt->stats.max_cavity_seen = nc;
    return DFFD_OK;
}

}  // namespace dffd

extern "C" {

void dffd_delaunay_limits_default(dffd_delaunay_limits* l, uint32_t n_points) {
    l->max_points = n_points;
    const uint64_t t = 7ull * n_points + 64;
    l->max_tets = t > kMaxTets ? kMaxTets : (uint32_t)t;
    l->max_cavity = l->max_tets < 4096 ? l->max_tets : 4096;
}

size_t dffd_delaunay_size(const dffd_delaunay_limits* limits) {
    return dffd::measure<dffd_delaunay>(limits, layout);
}

dffd_status dffd_delaunay_init(dffd_delaunay* dt, dffd_arena* arena,
                               const dffd_delaunay_limits* limits) {
    return dffd::init(dt, arena, limits, layout);
}

dffd_status dffd_delaunay_build(dffd_delaunay* dt, const double* xyz, uint32_t n) {
    DFFD_REQUIRE_INIT(dt);
    dt->built = 0;
    if (!xyz && n) return DFFD_ERR_INVALID_ARGUMENT;
    for (size_t i = 0; i < 3 * (size_t)n; ++i)
        if (!isfinite(xyz[i])) return DFFD_ERR_INVALID_ARGUMENT;
    if (n > dt->limits.max_points) return DFFD_ERR_CAPACITY;
    if (n < 4) return DFFD_ERR_DEGENERATE;
    // The sort's scratch (two arrays of 8 bytes a point and the order, 4 bytes a point) lives in
    // the tetrahedron array; any triangulation of n points needs more than n slots anyway.
    if (32ull * dt->limits.max_tets < 20ull * n) return DFFD_ERR_CAPACITY;

    restart(dt);
    dt->n_points = n;
    dt->n_vertices = 0;
    dt->n_finite_tets = 0;

    uint64_t* scratch = (uint64_t*)(void*)dt->tets;
    uint32_t* order = (uint32_t*)(void*)(scratch + 2 * (size_t)n);
    dffd::brio_hilbert_order(xyz, n, order, scratch, scratch + n);
    for (uint32_t k = 0; k < n; ++k) {
        const double* src = xyz + 3 * (size_t)order[k];
        dffd_delaunay_vertex* d = dt->verts + k;
        d->xyz[0] = src[0];
        d->xyz[1] = src[1];
        d->xyz[2] = src[2];
        d->input = order[k];
        d->tag = 0;
    }
    if (dt->limits.max_tets < 5) return DFFD_ERR_CAPACITY;
    dffd_status s = first_simplex(dt);
    if (s != DFFD_OK) return s;
    bool relabel = false;
    s = insert_points(dt, &relabel);
    if (s != DFFD_OK) return s;
    if (relabel) {
        // Some set of equal points kept a copy other than its lowest index after a symbolic
        // perturbation had been used: give every kept copy its set's lowest index (the running
        // minimum over its duplicates, in insertion order) and build again in the same order,
        // which finds the same copies first; no label moves a second time.
        for (uint32_t k = 4; k < n; ++k) {
            dffd_delaunay_vertex* d = dt->verts + k;
            if (!(d->input & DFFD_DUPLICATE_BIT)) continue;
            dffd_delaunay_vertex* w = dt->verts + d->tag;
            const uint32_t mine = d->input & ~DFFD_DUPLICATE_BIT;
            if (mine < w->input) {
                d->input = w->input | DFFD_DUPLICATE_BIT;
                w->input = mine;
            }
        }
        for (uint32_t k = 0; k < n; ++k) {
            dt->verts[k].input &= ~DFFD_DUPLICATE_BIT;
            dt->verts[k].tag = 0;
        }
        restart(dt);
        s = first_simplex(dt);  // the same first four points, already in front
        if (s != DFFD_OK) return s;
        relabel = false;
        s = insert_points(dt, &relabel);
        if (s != DFFD_OK) return s;
        if (relabel) return DFFD_ERR_NUMERIC;  // cannot happen: every kept copy has its minimum
    }
    uint32_t finite = 0;
    for (uint32_t t = 0; t < dt->slots_used; ++t) {
        const uint32_t* v = T(dt, t);
        if (v[0] != FREE && v[3] != INF) ++finite;
    }
    dt->n_finite_tets = finite;
    dt->n_vertices = n - dt->n_duplicates;
    dt->built = 1;
    return DFFD_OK;
}

uint32_t dffd_delaunay_finite_tets(const dffd_delaunay* dt, uint32_t* out, uint32_t max_tets) {
    if (!dt || !dt->built) return 0;
    uint32_t count = 0;
    for (uint32_t t = 0; t < dt->slots_used; ++t) {
        const uint32_t* v = dt->tets + 8 * (size_t)t;
        if (v[0] == FREE || v[3] == INF) continue;
        if (out && count < max_tets)
            for (int k = 0; k < 4; ++k)
                out[4 * (size_t)count + k] = dt->verts[v[k]].input & ~DFFD_DUPLICATE_BIT;
        ++count;
    }
    return count;
}

}  // extern "C"
