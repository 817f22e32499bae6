// dffd: the closest point of a triangle (see include/dffd/closest.h), the routine every query of
// the hierarchy and the brute-force reference use, and the plane bound's per-triangle data.
//
// Point-triangle: Ericson, "Real-Time Collision Detection" (2005), 5.1.5: the Voronoi regions of
// the vertices and edges are tested with dot products, the face last. Changed here: zero-length
// edges have no region; the face's barycentric coordinates come from triple products rather
// than from Ericson's va, vb, vc (one digit lost per digit of flatness instead of two); flat and
// zero-area triangles (smallest height below 2^-10 of the longest edge) are answered by the
// better of their boundary and that projection; the returned point is clamped into the
// triangle's axis-aligned box (the pruning argument of query.cpp needs it).
#include "closest_internal.h"

namespace dffd {
namespace closest_detail {

namespace {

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

}  // namespace

// The routine itself: one compiled function that the query and the public wrapper both call,
// so the brute-force reference and the search get the same bits for the same triangle. (Not
// inlined: two inlined copies made the search's loop spill registers and ran slower.)
__attribute__((noinline)) void closest_on_triangle(const double* q, const double* a, const double* b,
                                                   const double* c, TriResult* r) {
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

// The plane lower bound's data of the triangle v[0..8] (the bound and its proof: query.cpp): its
// unit normal, computed from the cross product of the same rounded edges as the routine's, and
// 2^-10 of its largest |coordinate|; zeros (a bound that never prunes) when the face condition of
// the routine fails (a flat triangle, whose computed normal can point anywhere).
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

}  // namespace closest_detail
}  // namespace dffd

using namespace dffd::closest_detail;

extern "C" {

void dffd_closest_point_triangle(const double q[3], const double a[3], const double b[3],
                                 const double c[3], dffd_closest_hit* hit) {
    TriResult r;
    closest_on_triangle(q, a, b, c, &r);
    to_hit(r, kNone, hit);
}

}  // extern "C"
