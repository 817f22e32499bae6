// dffd internal: what the control-mesh sources share (src/simplify/: simplify.cpp, the public
// calls, the input checks and the collapse loop; collapse.cpp, the quadrics, the candidates' heap,
// the placements, the guards and the collapse itself; output.cpp, the compacted output and the
// nearest input vertices). See include/dffd/simplify.h.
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
#ifndef DFFD_SIMPLIFY_INTERNAL_H
#define DFFD_SIMPLIFY_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/simplify.h"

namespace dffd {
namespace simplify_detail {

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

// The smallest angle's sine of the triangle (p0, p1, p2) (collapse.cpp).
double sin_min_angle(const double* p0, const double* p1, const double* p2);

// ---------------------------------------------------------------------------------------------
// Quadrics: E(p) = p^T A p + 2 b^T p + c, stored as A00 A01 A02 A11 A12 A22 b0 b1 b2 c W
// (W the summed plane weights, for the error in distance units).

void q_add_plane(double* q, const double* n, double d, double w);
double q_eval(const double* q, const double* p);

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

// Stamps, and the triangles at v that also hold w (collapse.cpp).
uint32_t vertex_stamp(dffd_simplify* s);
uint32_t vertex_stamp2(dffd_simplify* s);
uint32_t face_stamp(dffd_simplify* s);
uint32_t edge_triangles(const dffd_simplify* s, uint32_t v, uint32_t w);

// ---------------------------------------------------------------------------------------------
// Heap of candidates, ordered by (cost, a, b).

inline bool before(const Cand& x, const Cand& y) {
    if (x.cost != y.cost) return x.cost < y.cost;
    if (x.a != y.a) return x.a < y.a;
    return x.b < y.b;
}

inline bool cand_valid(const dffd_simplify* s, const Cand& e) {
    return (s->vflags[e.a] & kAlive) && (s->vflags[e.b] & kAlive) && s->version[e.a] == e.version_a &&
           s->version[e.b] == e.version_b;
}

bool heap_push(dffd_simplify* s, const Cand& e);
Cand heap_pop(dffd_simplify* s);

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

void placements(dffd_simplify* s, uint32_t a, uint32_t b, bool endpoints_only, Placements& out);
bool push_edge(dffd_simplify* s, uint32_t v, uint32_t w);

// Guards (collapse.cpp).
bool link_condition(dffd_simplify* s, uint32_t a, uint32_t b);
enum Verdict { kLegal, kFlip, kShape };
Verdict geometry(dffd_simplify* s, uint32_t a, uint32_t b, const double* p, double cos_turn,
                 double sin_bound);

// Collapses b into a at p (collapse.cpp).
bool collapse(dffd_simplify* s, uint32_t a, uint32_t b, const double* p, int kind);

// Compacted output in the caller's coordinates (output.cpp).
void write_output(dffd_simplify* s, const double* xyz);

}  // namespace simplify_detail
}  // namespace dffd

#endif
