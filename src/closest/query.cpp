// dffd: the closest-point queries: single searches and packets (see include/dffd/closest.h).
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
#include "closest_internal.h"

#include <string.h>

#include "object.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace {

using namespace dffd::closest_detail;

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

}  // namespace

extern "C" {

dffd_status dffd_closest_query_stats(const dffd_closest* c, const double q[3], uint32_t hint,
                                     dffd_closest_hit* hit, dffd_closest_stats* stats) {
    if (!c || !q || !hit) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(c);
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
    DFFD_REQUIRE_INIT(c);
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

}  // extern "C"
