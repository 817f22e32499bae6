// dffd: the control mesh's collapses (see src/simplify/simplify_internal.h): the quadrics, the
// candidates' heap, the placements, the guards and the collapse itself.
#include "simplify_internal.h"

#include <math.h>
#include <string.h>

namespace dffd {
namespace simplify_detail {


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

}  // namespace simplify_detail
}  // namespace dffd
