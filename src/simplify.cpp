// dffd: quadric-error-metric edge collapse for control meshes (see include/dffd/simplify.h).
//
// Garland & Heckbert, "Surface simplification using quadric error metrics", SIGGRAPH 1997:
// the fundamental quadrics, optimal placement with its endpoint/midpoint fallback, boundary
// planes ("preserving boundaries") and the normal test ("preventing mesh inversion").
// Dey, Edelsbrunner, Guha & Nekhayev, "Topology preserving edge contraction", Publ. Inst.
// Math. (Beograd) 66, 1999: the link condition Lk(a) n Lk(b) = Lk(ab), with the
// boundary coned to a virtual vertex w so that it holds for surfaces with boundary.
//
// Mesh: triangles are corner triples (corner 3 t + k holds the vertex of corner k of t); each
// vertex keeps a singly linked list of its corners (corner_next). A collapse b -> a unlinks the
// dying triangles from the lists of their three vertices, relabels b's corners and splices b's
// list onto a's: no memory is needed beyond the input's corners.
//
// Candidates: a binary min-heap keyed by (cost, a, b). A candidate is valid while both its
// vertices are alive with the version stamps it was pushed with. After a collapse into a, the
// legality of every edge at a or at a one-ring vertex of a may have changed (their one-rings
// did), so those vertices get new stamps and all their edges are pushed again: every live edge
// has at most one valid candidate, and a full heap is compacted (stale entries dropped,
// re-heapified) into at most (live edges) entries.
#include "dffd/simplify.h"
#include "dffd/detmath.h"
#include "error.h"
#include "object.h"

#include <math.h>
#include <string.h>

namespace {

constexpr uint32_t kNone = 0xffffffffu;
constexpr uint8_t kAlive = 1, kBoundary = 2;
constexpr uint32_t kMaxVertices = 0x7ffffffeu;
constexpr uint32_t kMaxTriangles = 0x2aaaaaa0u;  // 3 n + 16 heap slots fit in 32 bits
constexpr size_t kQ = 11;                        // doubles per quadric
// sin of the smallest angle below which a triangle counts as zero-area (~1.1e-4 degrees).
constexpr double kMinSinAlways = 2e-6;
// Frobenius condition number above which the quadric's minimiser is not trusted.
constexpr double kMaxCondition = 1e6;
constexpr double kPi = 3.14159265358979323846;

using Cand = dffd_simplify_candidate;

inline uint32_t heap_capacity_for(uint32_t max_triangles) {
    return 3 * max_triangles + 16;
}

bool limits_valid(const dffd_simplify_limits* l) {
    return l && l->max_vertices >= 1 && l->max_vertices <= kMaxVertices && l->max_triangles >= 1 &&
           l->max_triangles <= kMaxTriangles;
}

// Carves every array in a fixed order (object.h); on a measuring arena nothing is written.
dffd_status layout(dffd_simplify* s, dffd_arena* a, const dffd_simplify_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const size_t nv = l->max_vertices, nt = l->max_triangles;
    dffd::Carver carve(a);
    carve(s->pos, 3 * nv, alignof(double));
    carve(s->quadric, kQ * nv, alignof(double));
    carve(s->out_xyz, 3 * nv, alignof(double));
    carve(s->out_error, nv, alignof(double));
    carve(s->heap, heap_capacity_for(l->max_triangles), alignof(Cand));
    carve(s->version, nv, alignof(uint32_t));
    carve(s->origin, nv, alignof(uint32_t));
    carve(s->head, nv, alignof(uint32_t));
    carve(s->mark, nv, alignof(uint32_t));
    carve(s->mark2, nv, alignof(uint32_t));
    carve(s->list, nv, alignof(uint32_t));
    carve(s->out_source, nv, alignof(uint32_t));
    carve(s->tri, 3 * nt, alignof(uint32_t));
    carve(s->corner_next, 3 * nt, alignof(uint32_t));
    carve(s->out_tri, 3 * nt, alignof(uint32_t));
    carve(s->fmark, nt, alignof(uint32_t));
    carve(s->vflags, nv, alignof(uint8_t));
    carve(s->falive, nt, alignof(uint8_t));
    s->heap_capacity = heap_capacity_for(l->max_triangles);
    return carve.status;
}

// ---------------------------------------------------------------------------------------------
// Small geometry.

inline void sub3(const double* a, const double* b, double* o) {
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}
inline void cross3(const double* u, const double* v, double* o) {
    o[0] = u[1] * v[2] - u[2] * v[1];
    o[1] = u[2] * v[0] - u[0] * v[2];
    o[2] = u[0] * v[1] - u[1] * v[0];
}
inline double dot3(const double* u, const double* v) {
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
}

// Twice-area normal of (p0, p1, p2): (p1 - p0) x (p2 - p0).
inline void tri_normal(const double* p0, const double* p1, const double* p2, double* n) {
    double u[3], v[3];
    sub3(p1, p0, u);
    sub3(p2, p0, v);
    cross3(u, v, n);
}

// sin of the smallest angle: the smallest angle is opposite the shortest edge, between the two
// longest ones, and sin(angle) = 2 area / (product of its two edges). Its angle is <= 60
// degrees, so comparing sines compares angles. 0 for a zero-area triangle.
double sin_min_angle(const double* p0, const double* p1, const double* p2) {
    double e0[3], e1[3], e2[3], n[3];
    sub3(p1, p0, e0);
    sub3(p2, p1, e1);
    sub3(p0, p2, e2);
    cross3(e0, e2, n);
    const double l0 = dot3(e0, e0), l1 = dot3(e1, e1), l2 = dot3(e2, e2);
    // product of the two largest squared lengths = (l0 l1 l2) / smallest
    double lmin = l0 < l1 ? l0 : l1;
    if (l2 < lmin) lmin = l2;
    const double lmax = l0 > l1 ? (l0 > l2 ? l0 : l2) : (l1 > l2 ? l1 : l2);
    const double lmid = l0 + l1 + l2 - lmin - lmax;
    const double denom = sqrt(lmid) * sqrt(lmax);
    if (!(denom > 0)) return 0.0;
    const double sn = sqrt(dot3(n, n)) / denom;
    return sn > 1.0 ? 1.0 : sn;
}

// ---------------------------------------------------------------------------------------------
// Quadrics: E(p) = p^T A p + 2 b^T p + c, stored as A00 A01 A02 A11 A12 A22 b0 b1 b2 c W
// (W the summed plane weights, for the error in distance units).

void q_add_plane(double* q, const double* n, double d, double w) {
    q[0] += w * n[0] * n[0];
    q[1] += w * n[0] * n[1];
    q[2] += w * n[0] * n[2];
    q[3] += w * n[1] * n[1];
    q[4] += w * n[1] * n[2];
    q[5] += w * n[2] * n[2];
    q[6] += w * n[0] * d;
    q[7] += w * n[1] * d;
    q[8] += w * n[2] * d;
    q[9] += w * d * d;
    q[10] += w;
}

double q_eval(const double* q, const double* p) {
    const double x = p[0], y = p[1], z = p[2];
    const double e = x * (q[0] * x + 2.0 * q[1] * y + 2.0 * q[2] * z) + y * (q[3] * y + 2.0 * q[4] * z) +
                     q[5] * z * z + 2.0 * (q[6] * x + q[7] * y + q[8] * z) + q[9];
    return e > 0.0 ? e : 0.0;  // the exact value is >= 0; clamp the rounding
}

// The minimiser of E: A p = -b, solved by the adjugate when the Frobenius condition number
// |A| |A^-1| is below kMaxCondition and the solution lies within one edge length of the edge's
// midpoint (further out the plane set is nearly degenerate and the "optimum" is noise).
bool q_minimise(const double* q, const double* pa, const double* pb, double* out) {
    const double a00 = q[0], a01 = q[1], a02 = q[2], a11 = q[3], a12 = q[4], a22 = q[5];
    const double c00 = a11 * a22 - a12 * a12, c01 = a02 * a12 - a01 * a22, c02 = a01 * a12 - a02 * a11;
    const double c11 = a00 * a22 - a02 * a02, c12 = a01 * a02 - a00 * a12, c22 = a00 * a11 - a01 * a01;
    const double det = a00 * c00 + a01 * c01 + a02 * c02;
    if (!(det > 0.0)) return false;  // A is positive semi-definite: det <= 0 means singular
    const double na = a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12);
    const double nc = c00 * c00 + c11 * c11 + c22 * c22 + 2.0 * (c01 * c01 + c02 * c02 + c12 * c12);
    if (!(sqrt(na) * sqrt(nc) < kMaxCondition * det)) return false;
    const double b0 = q[6], b1 = q[7], b2 = q[8];
    double x[3] = {-(c00 * b0 + c01 * b1 + c02 * b2) / det, -(c01 * b0 + c11 * b1 + c12 * b2) / det,
                   -(c02 * b0 + c12 * b1 + c22 * b2) / det};
    double mid[3] = {0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), 0.5 * (pa[2] + pb[2])};
    double dm[3], e[3];
    sub3(x, mid, dm);
    sub3(pb, pa, e);
    if (!(dot3(dm, dm) <= dot3(e, e))) return false;  // also refuses NaN
    out[0] = x[0];
    out[1] = x[1];
    out[2] = x[2];
    return true;
}

// ---------------------------------------------------------------------------------------------
// Mesh access.

inline double* P(dffd_simplify* s, uint32_t v) {
    return s->pos + 3 * (size_t)v;
}
inline double* Qv(dffd_simplify* s, uint32_t v) {
    return s->quadric + kQ * (size_t)v;
}
inline uint32_t next_corner(uint32_t c) {
    return c % 3 == 2 ? c - 2 : c + 1;
}
inline uint32_t prev_corner(uint32_t c) {
    return c % 3 == 0 ? c + 2 : c - 1;
}
inline bool corner_sees(const dffd_simplify* s, uint32_t c, uint32_t w) {
    return s->tri[next_corner(c)] == w || s->tri[prev_corner(c)] == w;
}
// The vertex of c's triangle that is neither c's vertex nor w (w one of the other two).
inline uint32_t third(const dffd_simplify* s, uint32_t c, uint32_t w) {
    const uint32_t x = s->tri[next_corner(c)];
    return x == w ? s->tri[prev_corner(c)] : x;
}

// Fresh values for the per-vertex stamp arrays (two consecutive values are reserved, so a
// caller may use st and st + 1); on wrap-around the arrays are cleared.
uint32_t vertex_stamp(dffd_simplify* s) {
    if (s->stamp >= 0xfffffff0u) {
        memset(s->mark, 0, sizeof(uint32_t) * s->n_vertices);
        s->stamp = 0;
    }
    s->stamp += 2;
    return s->stamp - 1;
}
uint32_t vertex_stamp2(dffd_simplify* s) {
    if (s->stamp2 >= 0xfffffff0u) {
        memset(s->mark2, 0, sizeof(uint32_t) * s->n_vertices);
        s->stamp2 = 0;
    }
    return ++s->stamp2;
}
uint32_t face_stamp(dffd_simplify* s) {
    if (s->fstamp >= 0xfffffff0u) {
        memset(s->fmark, 0, sizeof(uint32_t) * s->n_triangles);
        s->fstamp = 0;
    }
    return ++s->fstamp;
}

// Triangles at v that also hold w.
uint32_t edge_triangles(const dffd_simplify* s, uint32_t v, uint32_t w) {
    uint32_t n = 0;
    for (uint32_t c = s->head[v]; c != kNone; c = s->corner_next[c]) n += corner_sees(s, c, w) ? 1u : 0u;
    return n;
}

bool triangle_exists(const dffd_simplify* s, uint32_t v, uint32_t x, uint32_t y) {
    for (uint32_t c = s->head[v]; c != kNone; c = s->corner_next[c])
        if (corner_sees(s, c, x) && corner_sees(s, c, y)) return true;
    return false;
}

// Drops the corners of dead triangles from v's list.
void unlink_dead(dffd_simplify* s, uint32_t v) {
    uint32_t* link = &s->head[v];
    while (*link != kNone) {
        const uint32_t c = *link;
        if (s->falive[c / 3])
            link = &s->corner_next[c];
        else
            *link = s->corner_next[c];
    }
}

// ---------------------------------------------------------------------------------------------
// Heap of candidates, ordered by (cost, a, b).

inline bool before(const Cand& x, const Cand& y) {
    if (x.cost != y.cost) return x.cost < y.cost;
    if (x.a != y.a) return x.a < y.a;
    return x.b < y.b;
}

void sift_down(Cand* h, uint32_t n, uint32_t i) {
    const Cand e = h[i];
    for (;;) {
        uint64_t l = 2ull * i + 1;
        if (l >= n) break;
        uint32_t c = (uint32_t)l;
        if (c + 1 < n && before(h[c + 1], h[c])) ++c;
        if (!before(h[c], e)) break;
        h[i] = h[c];
        i = c;
    }
    h[i] = e;
}

void sift_up(Cand* h, uint32_t i) {
    const Cand e = h[i];
    while (i > 0) {
        const uint32_t p = (i - 1) / 2;
        if (!before(e, h[p])) break;
        h[i] = h[p];
        i = p;
    }
    h[i] = e;
}

inline bool cand_valid(const dffd_simplify* s, const Cand& e) {
    return (s->vflags[e.a] & kAlive) && (s->vflags[e.b] & kAlive) && s->version[e.a] == e.version_a &&
           s->version[e.b] == e.version_b;
}

void heap_compact(dffd_simplify* s) {
    uint32_t j = 0;
    for (uint32_t i = 0; i < s->heap_size; ++i)
        if (cand_valid(s, s->heap[i])) s->heap[j++] = s->heap[i];
    s->heap_size = j;
    for (uint32_t i = j / 2; i-- > 0;) sift_down(s->heap, j, i);
    s->report.heap_compactions++;
}

// False only if the heap is full of valid candidates, which the one-valid-candidate-per-edge
// invariant rules out (capacity 3 T + 16 > edges).
bool heap_push(dffd_simplify* s, const Cand& e) {
    if (s->heap_size == s->heap_capacity) {
        heap_compact(s);
        if (s->heap_size == s->heap_capacity) return false;
    }
    s->heap[s->heap_size] = e;
    sift_up(s->heap, s->heap_size);
    s->heap_size++;
    if (s->heap_size > s->report.heap_high_water) s->report.heap_high_water = s->heap_size;
    s->report.heap_pushes++;
    return true;
}

Cand heap_pop(dffd_simplify* s) {
    const Cand top = s->heap[0];
    s->heap_size--;
    if (s->heap_size > 0) {
        s->heap[0] = s->heap[s->heap_size];
        sift_down(s->heap, s->heap_size, 0);
    }
    return top;
}

// ---------------------------------------------------------------------------------------------
// Placements of one collapse, cheapest first: the quadric's minimiser (when trusted), then the
// endpoints and the midpoint (ties keep this order).

enum Kind { kOptimum, kEndA, kEndB, kMidpoint };

struct Placements {
    double p[4][3];
    double cost[4];
    int kind[4];
    int n;
};

void placements(dffd_simplify* s, uint32_t a, uint32_t b, bool endpoints_only, Placements& out) {
    double q[kQ];
    const double* qa = Qv(s, a);
    const double* qb = Qv(s, b);
    for (size_t k = 0; k < kQ; ++k) q[k] = qa[k] + qb[k];
    const double* pa = P(s, a);
    const double* pb = P(s, b);
    out.n = 0;
    if (!endpoints_only && q_minimise(q, pa, pb, out.p[0])) out.kind[out.n++] = kOptimum;
    for (int k = 0; k < 3; ++k) {
        out.p[out.n][k] = pa[k];
        out.p[out.n + 1][k] = pb[k];
        out.p[out.n + 2][k] = 0.5 * (pa[k] + pb[k]);
    }
    out.kind[out.n] = kEndA;
    out.kind[out.n + 1] = kEndB;
    out.kind[out.n + 2] = kMidpoint;
    out.n += endpoints_only ? 2 : 3;
    for (int i = 0; i < out.n; ++i) out.cost[i] = q_eval(q, out.p[i]);
    for (int i = 1; i < out.n; ++i) {  // stable insertion sort by cost
        for (int j = i; j > 0 && out.cost[j] < out.cost[j - 1]; --j) {
            double t = out.cost[j];
            out.cost[j] = out.cost[j - 1];
            out.cost[j - 1] = t;
            const int kd = out.kind[j];
            out.kind[j] = out.kind[j - 1];
            out.kind[j - 1] = kd;
            for (int k = 0; k < 3; ++k) {
                t = out.p[j][k];
                out.p[j][k] = out.p[j - 1][k];
                out.p[j - 1][k] = t;
            }
        }
    }
}

bool push_edge(dffd_simplify* s, uint32_t v, uint32_t w) {
    const uint32_t a = v < w ? v : w, b = v < w ? w : v;
    Placements pl;
    placements(s, a, b, s->options.endpoints_only != 0, pl);
    Cand e;
    e.cost = pl.cost[0];
    e.a = a;
    e.b = b;
    e.version_a = s->version[a];
    e.version_b = s->version[b];
    return heap_push(s, e);
}

// ---------------------------------------------------------------------------------------------
// Guards.

// The link condition with the boundary coned to a virtual vertex w (Dey et al. 1999, and
// Garland-Heckbert's "valid pair" restricted to edges): the common neighbours of a and b must
// be exactly the apexes of the triangles on ab, and
//   - w is a common neighbour (a and b both on the boundary) only if ab is a boundary edge
//     (else the collapse pinches the surface into a non-manifold vertex);
//   - for an interior edge with apexes c, d, the triangles acd and bcd may not both exist
//     (the edge cd in both links: a tetrahedron, or two triangles that would coincide);
//   - for a boundary edge with apex c, ac and bc may not both be boundary edges (the edge wc in
//     both links: the hole is the triangle abc and would close).
bool link_condition(dffd_simplify* s, uint32_t a, uint32_t b) {
    uint32_t apex[2] = {kNone, kNone};
    uint32_t shared = 0;
    for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
        if (!corner_sees(s, c, b)) continue;
        if (shared < 2) apex[shared] = third(s, c, b);
        ++shared;
    }
    if (shared == 0 || shared > 2) return false;
    const bool both_boundary = (s->vflags[a] & kBoundary) && (s->vflags[b] & kBoundary);
    if (both_boundary && shared == 2) return false;
    const uint32_t st = vertex_stamp(s);
    for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
        s->mark[s->tri[next_corner(c)]] = st;
        s->mark[s->tri[prev_corner(c)]] = st;
    }
    uint32_t common = 0;
    for (uint32_t c = s->head[b]; c != kNone; c = s->corner_next[c]) {
        const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
        for (uint32_t w : ws) {
            if (w == a || s->mark[w] != st) continue;
            s->mark[w] = st + 1;  // count once
            ++common;
        }
    }
    if (common != shared) return false;
    if (shared == 2)
        return !(triangle_exists(s, a, apex[0], apex[1]) && triangle_exists(s, b, apex[0], apex[1]));
    return !(edge_triangles(s, a, apex[0]) == 1 && edge_triangles(s, b, apex[0]) == 1);
}

enum Verdict { kLegal, kFlip, kShape };

// Every triangle at a or b that survives the collapse (it does not hold both) gets its a or b
// moved to p: its normal may not turn by the limit or more, and its smallest angle must stay
// above min(bound, what it was) and above the zero-area bound.
Verdict geometry(dffd_simplify* s, uint32_t a, uint32_t b, const double* p, double cos_turn,
                 double sin_bound) {
    for (int side = 0; side < 2; ++side) {
        const uint32_t v = side ? b : a, other = side ? a : b;
        const double* pv = P(s, v);
        for (uint32_t c = s->head[v]; c != kNone; c = s->corner_next[c]) {
            const uint32_t x = s->tri[next_corner(c)], y = s->tri[prev_corner(c)];
            if (x == other || y == other) continue;
            const double* px = P(s, x);
            const double* py = P(s, y);
            const double sin_old = sin_min_angle(pv, px, py);
            const double sin_new = sin_min_angle(p, px, py);
            double need = sin_old < sin_bound ? sin_old : sin_bound;
            if (need < kMinSinAlways) need = kMinSinAlways;
            if (sin_new < need) return kShape;
            if (sin_old >= kMinSinAlways) {  // a zero-area triangle has no normal to keep
                double n_old[3], n_new[3];
                tri_normal(pv, px, py, n_old);
                tri_normal(p, px, py, n_new);
                const double l = sqrt(dot3(n_old, n_old)) * sqrt(dot3(n_new, n_new));
                if (dot3(n_old, n_new) <= cos_turn * l) return kFlip;
            }
        }
    }
    return kLegal;
}

// ---------------------------------------------------------------------------------------------
// Collapse b into a at p, then renew the candidates of a and of its one-ring.

bool collapse(dffd_simplify* s, uint32_t a, uint32_t b, const double* p, int kind) {
    uint32_t apex[2] = {kNone, kNone};
    uint32_t n_apex = 0;
    for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
        if (!corner_sees(s, c, b)) continue;
        s->falive[c / 3] = 0;
        if (n_apex < 2) apex[n_apex++] = third(s, c, b);
    }
    unlink_dead(s, a);
    unlink_dead(s, b);
    for (uint32_t k = 0; k < n_apex; ++k) unlink_dead(s, apex[k]);
    uint32_t last = kNone;
    for (uint32_t c = s->head[b]; c != kNone; c = s->corner_next[c]) {
        s->tri[c] = a;
        last = c;
    }
    if (last != kNone) {
        s->corner_next[last] = s->head[a];
        s->head[a] = s->head[b];
    }
    s->head[b] = kNone;
    double* pa = P(s, a);
    pa[0] = p[0];
    pa[1] = p[1];
    pa[2] = p[2];
    s->origin[a] = kind == kEndA ? s->origin[a] : kind == kEndB ? s->origin[b] : kNone;
    double* qa = Qv(s, a);
    const double* qb = Qv(s, b);
    for (size_t k = 0; k < kQ; ++k) qa[k] += qb[k];
    s->vflags[a] = (uint8_t)(s->vflags[a] | (s->vflags[b] & kBoundary));
    s->vflags[b] = 0;

    // The renewed set: a and its one-ring, new stamps first, then each of their edges once.
    const uint32_t in_set = vertex_stamp(s);
    uint32_t n = 0;
    s->list[n++] = a;
    s->mark[a] = in_set;
    for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
        const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
        for (uint32_t w : ws)
            if (s->mark[w] != in_set) {
                s->mark[w] = in_set;
                s->list[n++] = w;
            }
    }
    for (uint32_t i = 0; i < n; ++i) s->version[s->list[i]]++;
    for (uint32_t i = 0; i < n; ++i) {
        const uint32_t v = s->list[i];
        const uint32_t seen = vertex_stamp2(s);
        for (uint32_t c = s->head[v]; c != kNone; c = s->corner_next[c]) {
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (s->mark2[w] == seen) continue;
                s->mark2[w] = seen;
                if (s->mark[w] == in_set && w < v) continue;  // pushed from w
                if (!push_edge(s, v, w)) return false;
            }
        }
    }
    return true;
}

// ---------------------------------------------------------------------------------------------
// Input checks.

// Every edge in at most two triangles; every vertex link one fan (a closed fan, or an open one
// whose ends are the only two boundary neighbours); no two triangles on the same vertices.
// Marks the boundary vertices. mark2 holds, per one-ring vertex, the triangles of the edge.
dffd_status check_manifold(dffd_simplify* s, dffd_error* err) {
    uint32_t* count = s->mark2;
    for (uint32_t a = 0; a < s->n_vertices; ++a) {
        if (!(s->vflags[a] & kAlive)) continue;
        const uint32_t st = vertex_stamp(s);
        uint32_t degree = 0;
        for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
            ++degree;
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (s->mark[w] != st) {
                    s->mark[w] = st;
                    count[w] = 0;
                }
                count[w]++;
            }
        }
        uint32_t boundary_nb = 0, start = s->head[a], start_in = s->tri[next_corner(s->head[a])];
        for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (s->mark[w] != st) continue;
                s->mark[w] = st + 1;  // once per neighbour
                if (count[w] > 2)
                    return dffd::fail(err, DFFD_ERR_DEGENERATE, "non-manifold edge", DFFD_ITEM_VERTEX,
                                      a < w ? a : w, DFFD_ITEM_VERTEX, a < w ? w : a);
                if (count[w] == 1) {
                    if (boundary_nb == 0) {
                        start = c;
                        start_in = w;
                    }
                    ++boundary_nb;
                }
            }
        }
        if (boundary_nb != 0 && boundary_nb != 2)
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "non-manifold vertex", DFFD_ITEM_VERTEX, a);
        if (boundary_nb) s->vflags[a] |= kBoundary;
        // Walk the fan from start (entered through start_in) and count its triangles.
        const uint32_t fst = face_stamp(s);
        uint32_t visited = 0, c = start, w_in = start_in;
        for (;;) {
            s->fmark[c / 3] = fst;
            ++visited;
            const uint32_t w_out = third(s, c, w_in);
            if (count[w_out] == 1) break;  // the other end of an open fan
            uint32_t g = kNone;
            for (uint32_t c2 = s->head[a]; c2 != kNone; c2 = s->corner_next[c2])
                if (c2 != c && corner_sees(s, c2, w_out)) {
                    g = c2;
                    break;
                }
            if (g == kNone || s->fmark[g / 3] == fst) break;  // closed fan
            if (third(s, g, w_out) == w_in)
                return dffd::fail(err, DFFD_ERR_DEGENERATE, "duplicate triangle", DFFD_ITEM_TRIANGLE, c / 3,
                                  DFFD_ITEM_TRIANGLE, g / 3);
            c = g;
            w_in = w_out;
        }
        if (visited != degree)
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "non-manifold vertex", DFFD_ITEM_VERTEX, a);
    }
    return DFFD_OK;
}

// The option out of range, named (NULL: all are valid).
const char* bad_option(const dffd_simplify_options* o) {
    if (!(o->min_angle_deg >= 0.0 && o->min_angle_deg <= 50.0)) return "min_angle_deg not in [0, 50]";
    if (!(o->max_normal_turn_deg > 0.0 && o->max_normal_turn_deg <= 180.0))
        return "max_normal_turn_deg not in (0, 180]";
    if (!(o->boundary_weight >= 0.0 && o->boundary_weight <= 1e12)) return "boundary_weight not in [0, 1e12]";
    if (!(o->endpoints_only == 0 || o->endpoints_only == 1)) return "endpoints_only not 0 or 1";
    return nullptr;
}

// Planes of the triangles (area-weighted) and of the boundary edges (perpendicular to their
// triangle through the edge, weighted boundary_weight |e|^2: an area, like the triangle weights).
void init_quadrics(dffd_simplify* s, double boundary_weight) {
    memset(s->quadric, 0, sizeof(double) * kQ * s->n_vertices);
    for (uint32_t t = 0; t < s->n_triangles; ++t) {
        const uint32_t* v = s->tri + 3 * (size_t)t;
        double n[3];
        tri_normal(P(s, v[0]), P(s, v[1]), P(s, v[2]), n);
        const double len = sqrt(dot3(n, n));
        if (!(len > 0.0)) continue;
        const double u[3] = {n[0] / len, n[1] / len, n[2] / len};
        const double d = -dot3(u, P(s, v[0]));
        for (int k = 0; k < 3; ++k) q_add_plane(Qv(s, v[k]), u, d, 0.5 * len);
        if (boundary_weight <= 0.0) continue;
        for (int k = 0; k < 3; ++k) {
            const uint32_t i = v[k], j = v[(k + 1) % 3];
            if (!((s->vflags[i] & kBoundary) && (s->vflags[j] & kBoundary))) continue;
            if (edge_triangles(s, i, j) != 1) continue;
            double e[3], m[3];
            sub3(P(s, j), P(s, i), e);
            cross3(e, u, m);
            const double ml = sqrt(dot3(m, m));
            if (!(ml > 0.0)) continue;
            for (int r = 0; r < 3; ++r) m[r] /= ml;
            const double md = -dot3(m, P(s, i));
            const double w = boundary_weight * dot3(e, e);
            q_add_plane(Qv(s, i), m, md, w);
            q_add_plane(Qv(s, j), m, md, w);
        }
    }
}

// In-place heapsort of the vertex ids in order[0..n) by (x, id): no recursion, no memory.
void sort_by_x(uint32_t* order, uint32_t n, const double* xyz) {
    auto less = [xyz](uint32_t i, uint32_t j) {
        const double xi = xyz[3 * (size_t)i], xj = xyz[3 * (size_t)j];
        return xi < xj || (xi == xj && i < j);
    };
    auto sift = [&](uint32_t i, uint32_t m) {
        const uint32_t e = order[i];
        for (;;) {
            const uint64_t l = 2ull * i + 1;
            if (l >= m) break;
            uint32_t c = (uint32_t)l;
            if (c + 1 < m && less(order[c], order[c + 1])) ++c;
            if (!less(e, order[c])) break;
            order[i] = order[c];
            i = c;
        }
        order[i] = e;
    };
    for (uint32_t i = n / 2; i-- > 0;) sift(i, n);
    for (uint32_t m = n; m-- > 1;) {
        const uint32_t t = order[0];
        order[0] = order[m];
        order[m] = t;
        sift(0, m);
    }
}

// Nearest vertex of order[0..n) (sorted by x) to q: scan outwards from q's x until the gap in x
// alone exceeds the best distance. Ties go to the lower id.
uint32_t nearest_vertex(const uint32_t* order, uint32_t n, const double* xyz, const double* q) {
    uint32_t lo = 0, hi = n;
    while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (xyz[3 * (size_t)order[mid]] < q[0])
            lo = mid + 1;
        else
            hi = mid;
    }
    uint32_t best = kNone;
    double best_d = 0.0;
    auto consider = [&](uint32_t v) {
        const double* p = xyz + 3 * (size_t)v;
        double d[3];
        sub3(p, q, d);
        const double dd = dot3(d, d);
        if (best == kNone || dd < best_d || (dd == best_d && v < best)) {
            best = v;
            best_d = dd;
        }
    };
    uint32_t r = lo, l = lo;
    for (;;) {
        bool moved = false;
        if (r < n) {
            const double dx = xyz[3 * (size_t)order[r]] - q[0];
            if (best == kNone || dx * dx <= best_d) {
                consider(order[r++]);
                moved = true;
            } else {
                r = n;
            }
        }
        if (l > 0) {
            const double dx = q[0] - xyz[3 * (size_t)order[l - 1]];
            if (best == kNone || dx * dx <= best_d) {
                consider(order[--l]);
                moved = true;
            } else {
                l = 0;
            }
        }
        if (!moved) break;
    }
    return best;
}

// Compacted output in the caller's coordinates, errors, angles, nearest input vertices.
void write_output(dffd_simplify* s, const double* xyz) {
    dffd_simplify_report& rep = s->report;
    uint32_t* remap = s->mark;  // the stamps are not needed any more in this run
    uint32_t nv = 0;
    double err_sum = 0.0, err_max = 0.0;
    uint32_t boundary = 0;
    for (uint32_t v = 0; v < s->n_vertices; ++v) {
        if (!(s->vflags[v] & kAlive)) {
            remap[v] = kNone;
            continue;
        }
        remap[v] = nv;
        const double* p = P(s, v);
        const uint32_t o = s->origin[v];
        for (int k = 0; k < 3; ++k)
            s->out_xyz[3 * (size_t)nv + k] =
                o != kNone ? xyz[3 * (size_t)o + k] : p[k] * s->scale + s->centre[k];
        const double* q = Qv(s, v);
        const double e = q[10] > 0.0 ? sqrt(q_eval(q, p) / q[10]) * s->scale : 0.0;
        s->out_error[nv] = e;
        err_sum += e;
        if (e > err_max) err_max = e;
        if (s->vflags[v] & kBoundary) ++boundary;
        ++nv;
    }
    uint32_t nt = 0;
    double sin_min = 1.0;
    for (uint32_t t = 0; t < s->n_triangles; ++t) {
        if (!s->falive[t]) continue;
        const uint32_t* v = s->tri + 3 * (size_t)t;
        for (int k = 0; k < 3; ++k) s->out_tri[3 * (size_t)nt + k] = remap[v[k]];
        const double sn = sin_min_angle(P(s, v[0]), P(s, v[1]), P(s, v[2]));
        if (sn < sin_min) sin_min = sn;
        ++nt;
    }
    // Nearest input vertex: the used input vertices sorted by x.
    uint32_t n_used = 0;
    for (uint32_t v = 0; v < s->n_vertices; ++v)
        if (s->version[v] != kNone) s->list[n_used++] = v;  // version == kNone marks unused
    sort_by_x(s->list, n_used, xyz);
    for (uint32_t i = 0; i < nv; ++i)
        s->out_source[i] = nearest_vertex(s->list, n_used, xyz, s->out_xyz + 3 * (size_t)i);
    s->n_out_vertices = nv;
    s->n_out_triangles = nt;
    rep.vertices_out = nv;
    rep.triangles_out = nt;
    rep.boundary_vertices_out = boundary;
    rep.max_error = err_max;
    rep.mean_error = nv ? err_sum / nv : 0.0;
    rep.min_angle_out_deg = dffd_asin(sin_min) * (180.0 / kPi);
}

}  // namespace

extern "C" {

void dffd_simplify_options_default(dffd_simplify_options* o) {
    o->target_vertices = 0;
    o->min_angle_deg = 15.0;
    o->max_normal_turn_deg = 90.0;
    o->boundary_weight = 100.0;
    o->endpoints_only = 0;
}

size_t dffd_simplify_size(const dffd_simplify_limits* limits) {
    return dffd::measure<dffd_simplify>(limits, layout);
}

dffd_status dffd_simplify_init(dffd_simplify* s, dffd_arena* arena, const dffd_simplify_limits* limits) {
    if (!s || !arena || !limits_valid(limits)) return DFFD_ERR_INVALID_ARGUMENT;
    return dffd::init(s, arena, limits, layout);
}

}  // extern "C"

namespace {

dffd_status run(dffd_simplify* s, const double* xyz, uint32_t n_vertices, const uint32_t* tri, uint32_t n_triangles,
                const dffd_simplify_options* options, dffd_error* err) {
    if (!s) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer");
    DFFD_REQUIRE_INIT(s);
    memset(&s->report, 0, sizeof s->report);
    s->n_out_vertices = s->n_out_triangles = 0;
    if (!xyz || !tri || !options) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "null pointer");
    if (n_vertices == 0 || n_triangles == 0) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "empty mesh");
    if (n_vertices > s->limits.max_vertices || n_triangles > s->limits.max_triangles)
        return dffd::fail(err, DFFD_ERR_CAPACITY, "mesh larger than the limits");
    if (const char* why = bad_option(options)) return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, why);
    for (uint32_t v = 0; v < n_vertices; ++v)
        for (int k = 0; k < 3; ++k)
            if (!isfinite(xyz[3 * (size_t)v + k]))
                return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "non-finite vertex coordinate", DFFD_ITEM_VERTEX, v);
    memset(s->vflags, 0, n_vertices);
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = tri + 3 * (size_t)t;
        for (int k = 0; k < 3; ++k) {
            if (v[k] >= n_vertices)
                return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "vertex index out of range", DFFD_ITEM_TRIANGLE, t,
                                  DFFD_ITEM_VALUE, v[k]);
            s->vflags[v[k]] = kAlive;
        }
    }
    uint32_t n_used = 0;
    for (uint32_t v = 0; v < n_vertices; ++v) n_used += s->vflags[v] ? 1u : 0u;
    if (options->target_vertices < 4 || options->target_vertices >= n_used)
        return dffd::fail(err, DFFD_ERR_INVALID_ARGUMENT, "target vertex count out of range", DFFD_ITEM_VALUE,
                          options->target_vertices, DFFD_ITEM_COUNT, n_used);
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = tri + 3 * (size_t)t;
        if (v[0] == v[1] || v[1] == v[2] || v[2] == v[0])
            return dffd::fail(err, DFFD_ERR_DEGENERATE, "triangle with a repeated vertex", DFFD_ITEM_TRIANGLE, t);
    }
    s->n_vertices = n_vertices;
    s->n_triangles = n_triangles;
    s->options = *options;

    // Internal coordinates: centred on the box of the used vertices, divided by a power of two
    // at least the box diagonal (exact scaling), so thresholds and costs are unit-free.
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    bool first = true;
    for (uint32_t v = 0; v < n_vertices; ++v) {
        if (!s->vflags[v]) continue;
        for (int k = 0; k < 3; ++k) {
            const double x = xyz[3 * (size_t)v + k];
            if (first || x < lo[k]) lo[k] = x;
            if (first || x > hi[k]) hi[k] = x;
        }
        first = false;
    }
    double diag2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        s->centre[k] = 0.5 * lo[k] + 0.5 * hi[k];
        diag2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    }
    const double diag = sqrt(diag2);
    int e2 = 0;
    if (diag > 0.0 && isfinite(diag)) frexp(diag, &e2);
    s->scale = ldexp(1.0, e2);
    const double inv = 1.0 / s->scale;
    for (uint32_t v = 0; v < n_vertices; ++v)
        for (int k = 0; k < 3; ++k) s->pos[3 * (size_t)v + k] = (xyz[3 * (size_t)v + k] - s->centre[k]) * inv;

    // Corner lists, stamps, versions (kNone marks a vertex no triangle uses).
    memcpy(s->tri, tri, sizeof(uint32_t) * 3 * (size_t)n_triangles);
    memset(s->falive, 1, n_triangles);
    memset(s->mark, 0, sizeof(uint32_t) * n_vertices);
    memset(s->mark2, 0, sizeof(uint32_t) * n_vertices);
    memset(s->fmark, 0, sizeof(uint32_t) * n_triangles);
    s->stamp = s->stamp2 = s->fstamp = 0;
    for (uint32_t v = 0; v < n_vertices; ++v) {
        s->head[v] = kNone;
        s->version[v] = s->vflags[v] ? 0u : kNone;
        s->origin[v] = v;
    }
    for (uint32_t c = 3 * n_triangles; c-- > 0;) {
        s->corner_next[c] = s->head[s->tri[c]];
        s->head[s->tri[c]] = c;
    }
    dffd_status st = check_manifold(s, err);
    if (st != DFFD_OK) return st;
    memset(s->mark2, 0, sizeof(uint32_t) * n_vertices);  // held edge counts, not stamps
    s->stamp2 = 0;

    dffd_simplify_report& rep = s->report;
    rep.vertices_in = n_used;
    rep.triangles_in = n_triangles;
    double sin_in = 1.0;
    for (uint32_t t = 0; t < n_triangles; ++t) {
        const uint32_t* v = s->tri + 3 * (size_t)t;
        const double sn = sin_min_angle(P(s, v[0]), P(s, v[1]), P(s, v[2]));
        if (sn < sin_in) sin_in = sn;
    }
    rep.min_angle_in_deg = dffd_asin(sin_in) * (180.0 / kPi);
    init_quadrics(s, options->boundary_weight);

    // Every edge once, from its lower vertex.
    s->heap_size = 0;
    for (uint32_t a = 0; a < n_vertices; ++a) {
        if (!s->vflags[a]) continue;
        const uint32_t seen = vertex_stamp2(s);
        for (uint32_t c = s->head[a]; c != kNone; c = s->corner_next[c]) {
            const uint32_t ws[2] = {s->tri[next_corner(c)], s->tri[prev_corner(c)]};
            for (uint32_t w : ws) {
                if (w < a || s->mark2[w] == seen) continue;
                s->mark2[w] = seen;
                if (!push_edge(s, a, w)) return DFFD_ERR_CAPACITY;  // cannot happen: 3 T + 16 slots
            }
        }
    }

    const double cos_turn = dffd_cos(options->max_normal_turn_deg * (kPi / 180.0));
    const double sin_bound = dffd_sin(options->min_angle_deg * (kPi / 180.0));
    uint32_t alive = n_used;
    rep.outcome = DFFD_SIMPLIFY_REACHED_TARGET;
    while (alive > options->target_vertices) {
        if (s->heap_size == 0) {
            rep.outcome = DFFD_SIMPLIFY_STUCK;
            break;
        }
        const Cand e = heap_pop(s);
        if (!cand_valid(s, e)) {
            rep.stale_pops++;
            continue;
        }
        if (!link_condition(s, e.a, e.b)) {
            rep.rejected_topology++;
            continue;
        }
        Placements pl;
        placements(s, e.a, e.b, s->options.endpoints_only != 0, pl);
        int pick = -1;
        for (int i = 0; i < pl.n && pick < 0; ++i) {
            const Verdict v = geometry(s, e.a, e.b, pl.p[i], cos_turn, sin_bound);
            if (v == kLegal)
                pick = i;
            else if (v == kFlip)
                rep.rejected_flip++;
            else
                rep.rejected_shape++;
        }
        if (pick < 0) continue;  // renewed when a neighbour collapses
        // A fallback placement costs more than the key it was queued with: queue it again with
        // its true cost unless it is still the cheapest candidate.
        Cand again = e;
        again.cost = pl.cost[pick];
        if (again.cost > e.cost && s->heap_size > 0 && before(s->heap[0], again)) {
            heap_push(s, again);  // the pop freed a slot
            rep.deferred++;
            continue;
        }
        if (!collapse(s, e.a, e.b, pl.p[pick], pl.kind[pick])) return DFFD_ERR_CAPACITY;  // cannot happen
        rep.collapses++;
        --alive;
    }
    write_output(s, xyz);
    return DFFD_OK;
}

}  // namespace

extern "C" dffd_status dffd_simplify_run(dffd_simplify* s, const double* xyz, uint32_t n_vertices,
                                         const uint32_t* tri, uint32_t n_triangles,
                                         const dffd_simplify_options* options, dffd_error* err) {
    dffd::error_clear(err);
    return dffd::error_finish(err, run(s, xyz, n_vertices, tri, n_triangles, options, err));
}
