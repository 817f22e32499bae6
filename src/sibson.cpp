// dffd: 3D Sibson coordinates from the exact conflict cavity (see include/dffd/sibson.h).
//
// The stolen region of a natural neighbour P is R_P = V+(q) ∩ V(P), a convex polytope. Its faces
// lie on the bisector of P and q (the new Voronoi face between them) and on the bisectors of P
// and its old Delaunay neighbours R. The volume of a polytope is the sum, over its faces oriented
// outwards, of the signed volumes of the pyramids from any one apex X; taking X = (P + q) / 2,
// which lies on the first face's plane, leaves only the faces on the bisectors of (P, R). Each
// such face is a polygon of Voronoi vertices around the Delaunay edge P -> R (right-hand order,
// hence counterclockwise seen from R, i.e. outward for R_P), fanned from the midpoint A of P
// and R. With everything relative to q (so A - X = R / 2 and X = P / 2):
//
//     vol(R_P) = sum over edges P -> R, sum over polygon edges (u -> v) of
//                det(R / 2, u - P / 2, v - P / 2) / 6
//              = sum ... of det(R, u, v) / 12  -  det(R, sum (u - v), P) / 24,
//
// and the last term vanishes because each polygon is closed (sum of u - v = 0). So every polygon
// edge u -> v on the face of P -> R contributes R . (u x v) / 12.
//
// The part of the old Voronoi face of P -> R inside V+(q) is a convex polygon: the circumcentres
// of the conflict tetrahedra around the edge (a contiguous run: a tetrahedron is in conflict iff
// its circumcentre is on q's side of the bisector of P and q), closed by the two points where
// the face's boundary leaves V+(q): the circumcentres of q with the two cavity boundary faces
// that contain P and R. Each polygon edge is emitted exactly once:
//   - between two conflict tetrahedra (an inner face F of the cavity): by the tetrahedron for
//     which F is the start face around P -> R;
//   - from a conflict tetrahedron T to a boundary face b it ends on (T -> c(b)), then along the
//     cut (c(b) -> c(b')), b' the other boundary face through P and R: by b;
//   - from a boundary face b' to the tetrahedron it starts (c(b') -> T'): by b'.
// A tetrahedron (v0, v1, v2, v3) positively oriented spans, around the edge va -> vb, the wedge
// from its face through vc to its face through vd when (a, b, c, d) is an even permutation.
//
// The circumcentres are computed in floating point relative to q; the combinatorics (which
// tetrahedra, which faces) are exact.
#include "dffd/sibson.h"

#include <math.h>
#include <string.h>

#include "delaunay_internal.h"
#include "double_double.h"
#include "object.h"
#include "predicates_inline.h"

namespace {

using dffd::kCodeMask;
using dffd::kFlag;

constexpr uint32_t INF = DFFD_INFINITE_VERTEX;
constexpr uint32_t kQueryVertex = 0xfffffffdu;  // stands for q in boundary-face records
constexpr uint32_t kFaceWords = 6;              // as in delaunay.cpp
constexpr uint32_t kMaxNeighbors = 1024;
// s->rel's words per natural neighbour: its position relative to q, then its squared length.
constexpr uint32_t kRelWords = 4;
// Largest linear-precision residual |sum_i u_i (P_i - q)| accepted, relative to the farthest
// natural neighbour's distance (see dffd_sibson_query).
constexpr double kLinearPrecisionTol = 1e-6;

// kFaceOriented[j]: slots of the face opposite slot j, ordered so that (a, b, c, j) is an even
// permutation (orient3d(v[a], v[b], v[c], v[j]) > 0).
constexpr uint8_t kFaceOriented[4][3] = {{1, 3, 2}, {0, 2, 3}, {0, 3, 1}, {0, 1, 2}};
constexpr int kNext3[3] = {1, 2, 0};

inline const uint32_t* T(const dffd_delaunay* dt, uint32_t t) { return dt->tets + 8 * (size_t)t; }
inline const double* P(const dffd_delaunay* dt, uint32_t v) { return dt->verts[v].xyz; }

inline void sub3(const double* a, const double* b, double* out) {
    out[0] = a[0] - b[0];
    out[1] = a[1] - b[1];
    out[2] = a[2] - b[2];
}

inline double det3(const double* a, const double* b, const double* c) {
    return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// The circumcentre's numerator and determinant of (o, p1, p2, p3) in double-double, from the
// exact differences a = p1 - o, b = p2 - o, c = p3 - o: K = |a|^2 (b x c) + |b|^2 (c x a) +
// |c|^2 (a x b) and det[a, b, c] (the centre relative to o is K / (2 det)).
void centre_terms(const double* o, const double* p1, const double* p2, const double* p3, dffd::dd::DD* K,
                  dffd::dd::DD* det) {
    using namespace dffd::dd;
    DD A[3], B[3], C[3];
    for (int k = 0; k < 3; ++k) {
        A[k] = diff(p1[k], o[k]);
        B[k] = diff(p2[k], o[k]);
        C[k] = diff(p3[k], o[k]);
    }
    DD xbc[3], xca[3], xab[3];
    cross(B, C, xbc);
    cross(C, A, xca);
    cross(A, B, xab);
    const DD xla = dot(A, A), xlb = dot(B, B), xlc = dot(C, C);
    *det = dot(A, xbc);
    for (int k = 0; k < 3; ++k) K[k] = add(add(mul(xla, xbc[k]), mul(xlb, xca[k])), mul(xlc, xab[k]));
}

inline double len2(const double* a) { return a[0] * a[0] + a[1] * a[1] + a[2] * a[2]; }

// The circumcentre of (o, p1, p2, p3), relative to o:
// (|a|^2 (b x c) + |b|^2 (c x a) + |c|^2 (a x b)) / (2 det[a, b, c]) with a = p1 - o, ... A
// near-degenerate tetrahedron (its determinant small against the product of its edge lengths)
// has a circumcentre that plain doubles get wrong by up to eps / sin(flatness): such a centre
// is a vertex of the Voronoi cells all the same (e.g. a query a rounding error away from a site
// that is cocircular with a boundary face), and an error there breaks the closed polygons the
// volumes are summed over. Those are recomputed in double-double from the exact differences.
bool circumcentre_accurate(const double* o, const double* p1, const double* p2, const double* p3,
                           const double* a, const double* b, const double* c, double la, double lb, double lc,
                           double* out) {
    // a, b, c: p1 - o, p2 - o, p3 - o in doubles, la, lb, lc their squared lengths (len2). The
    // plain formula first.
    const double bc[3] = {b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]};
    const double ca[3] = {c[1] * a[2] - c[2] * a[1], c[2] * a[0] - c[0] * a[2], c[0] * a[1] - c[1] * a[0]};
    const double ab[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    const double det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2];
    // Well conditioned (|det| > 1e-3 |a| |b| |c|): doubles suffice.
    if (det * det > 1e-6 * ((la * lb) * lc)) {
        const double sc = 0.5 / det;
        for (int k = 0; k < 3; ++k) out[k] = (la * bc[k] + lb * ca[k] + lc * ab[k]) * sc;
        return isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]);
    }
    using namespace dffd::dd;
    DD num[3], xdet;
    centre_terms(o, p1, p2, p3, num, &xdet);
    const DD twice_det = mul(DD{2.0, 0.0}, xdet);
    if (twice_det.hi == 0.0) return false;
    for (int k = 0; k < 3; ++k) {
        const DD v = div(num[k], twice_det);
        out[k] = v.hi + v.lo;
    }
    return isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]);
}

// ================================================================================================
// The cached circumspheres and their error bound.
//
// For each finite tetrahedron (v0, v1, v2, v3), positively oriented, build keeps 4 doubles
// (k0, k1, k2, e) with which the query's cavity search (src/delaunay.cpp, sphere_decides) may
// decide "p strictly inside / strictly outside the circumsphere" without the predicates:
//
//     k* = K* / O* = 2 (c* - v0)  (c* the exact circumcentre),     |k_i - k*_i| <= e,  i = 0, 1, 2,
//
// where, with the exact differences B = v1 - v0, C = v2 - v0, D = v3 - v0,
//     O* = det[B, C, D] = B . (C x D)   (> 0),
//     K* = |B|^2 (C x D) + |C|^2 (D x B) + |D|^2 (B x C).
// p is strictly inside iff g* = |X|^2 - X . k* < 0, X = p - v0 (|X - c*|^2 < |c* - v0|^2), and on
// the sphere iff g* = 0, a tie the cache never decides. e = +inf: no fast test (k = 0 then).
// The bound is derived from the input coordinates alone (through the rounded differences), so it
// holds whatever the cancellation in O or in any component of K; the cached test on the query's
// side is derived in src/delaunay.cpp.
//
// Notation: u = 2^-53; fl(x op y) = (x op y)(1 + d), |d| <= u (no underflow, no overflow);
// g_n = n u / (1 - n u) bounds |th_n| in a product of n factors (1 + d_i) = 1 + th_n.
//
// Evaluation (plain doubles; the same operations as the circumcentre kept for the volumes):
//     b = fl(v1 - v0), c = fl(v2 - v0), d = fl(v3 - v0)        (b_j = B_j (1 + d)),
//     cd_i = fl(fl(c_j d_k) - fl(c_k d_j)), (i, j, k) cyclic; db, bc alike,
//     O~ = fl(fl(fl(b0 cd0) + fl(b1 cd1)) + fl(b2 cd2)),
//     lb = fl(fl(fl(b0 b0) + fl(b1 b1)) + fl(b2 b2)); lc, ld alike,
//     K~_i = fl(fl(fl(lb cd_i) + fl(lc db_i)) + fl(ld bc_i)),
//     k_i = 2 fl(K~_i fl(0.5 / O~))     (the centre relative to v0 is k / 2, computed as before).
//
// Error of O~. O* has 6 monomials +-B_i C_j D_k. Through the evaluation each is multiplied by at
// most 8 factors (1 + d): 3 differences, the product c_j d_k, the subtraction in cd_i, the product
// with b_i, 2 additions. So |O~ - O*| <= g_8 TO with TO = sum_i |B_i| (|C_j D_k| + |C_k D_j|).
// Error of K~_i. Its monomials are B_m^2 C_j D_k and the like: 4 differences, the square, 2
// additions in lb, the product c_j d_k, the subtraction, the product with lb, 2 additions: at most
// 12 factors, so |K~_i - K*_i| <= g_12 TK_i with
//     TK_i = |B|^2 (|C_j D_k| + |C_k D_j|) + |C|^2 (|D_j B_k| + |D_k B_j|) + |D|^2 (|B_j C_k| + |B_k C_j|).
// Both are computed from the rounded pieces (TO~ from |b_i| and |fl(c_j d_k)|, TK~ from lb and
// the same products): a computed sum of products of nonnegative numbers is at least the exact one
// times (1 - u)^r, r the roundings on a monomial's way, and |b_j| >= |B_j| (1 - u). Counting the
// differences, products and sums as above, r <= 8 for TO~ and r <= 12 for TK~, so
// TO <= TO~ / (1 - u)^8 and TK_i <= TK~_i / (1 - u)^12. With eO = fl(fl(9u TO~) + 2^-960) and
// eK = fl(fl(13u max_i TK~_i) + 2^-860) (two roundings each):
//     eO >= 9u (1 - u)^10 TO >= g_8 TO,   eK >= 13u (1 - u)^14 max_i TK_i >= g_12 max_i TK_i.
// The quotient. With q_i = K~_i / O~ (exact quotient of the computed values) and O* >= O~ - eO > 0:
//     q_i - k*_i = (K~_i - K*_i) / O* - q_i (O~ - O*) / O*,
//     |q_i - k*_i| <= (eK + |q_i| eO) / (O~ - eO),
//     |k_i - q_i| <= g_2 |q_i|  (two roundings, the doubling is exact), |q_i| <= |k_i| / (1 - g_2).
// Hence |k_i - k*_i| <= (eK + kappa eO / (1 - g_2)) / (O~ - eO) + 2.0001 u kappa, kappa = max |k_i|.
// Computed as e = fl(fl(fl(fl(eK + fl(kappa eO)) / fl(O~ - eO)) + fl(4u kappa)) (1 + 2^-40)):
// every step is a sum, product or quotient of nonnegative numbers (the denominator, one rounded
// difference of two doubles, is at most (O~ - eO)(1 + u)), so the computed value is at least the
// exact expression times (1 - u)^6 / (1 + u); the factor 1 + 2^-40 = 1 + 8192 u covers that, the
// 1 / (1 - g_2) on the kappa eO term, and the query's own 7 roundings of e's product
// (src/delaunay.cpp). 4u kappa (1 - u)^2 >= 2.0001 u kappa covers the quotient's rounding.
//
// Underflow and overflow. The cache is kept only when the largest difference component
// M = max |b_j|, |c_j|, |d_j| lies in [2^-100, 2^100], O~ - eO > 0 and k and e are finite. Then no
// operation overflows (|K~|, TK~ <= 12 M^4 < 2^404; the quotient is checked). An underflowing
// product carries an absolute error of at most 2^-1075 instead (sums are exact in the subnormal
// range); at most 9 products feed O~ and TO~, each later multiplied by at most 2M (< 2^-970
// together), and at most 27 feed K~ and TK~, each later multiplied by at most 3 M^2 (< 2^-860
// together). The absolute terms 2^-960 in eO and 2^-860 in eK cover them.
// ================================================================================================
constexpr double kU = 0x1p-53;
constexpr double kSphereMinSpan = 0x1p-100, kSphereMaxSpan = 0x1p+100;

// The circumsphere of (v0..v3) for the cavity search (above) into sphere[0..3], and the
// circumcentre relative to v0 into centre: from the plain doubles for a well-conditioned
// tetrahedron (its determinant at least 1e-3 of the size of its terms), else from the exact
// differences in double-double, rounded.
void sphere_and_centre(const double* v0, const double* v1, const double* v2, const double* v3,
                       double* sphere, double* centre) {
    double b[3], c[3], d[3];
    sub3(v1, v0, b);
    sub3(v2, v0, c);
    sub3(v3, v0, d);
    // The six products of each cross product, kept for the bounds.
    const double pc[6] = {c[1] * d[2], c[2] * d[1], c[2] * d[0], c[0] * d[2], c[0] * d[1], c[1] * d[0]};
    const double pd[6] = {d[1] * b[2], d[2] * b[1], d[2] * b[0], d[0] * b[2], d[0] * b[1], d[1] * b[0]};
    const double pb[6] = {b[1] * c[2], b[2] * c[1], b[2] * c[0], b[0] * c[2], b[0] * c[1], b[1] * c[0]};
    const double cd[3] = {pc[0] - pc[1], pc[2] - pc[3], pc[4] - pc[5]};
    const double db[3] = {pd[0] - pd[1], pd[2] - pd[3], pd[4] - pd[5]};
    const double bc[3] = {pb[0] - pb[1], pb[2] - pb[3], pb[4] - pb[5]};
    const double O = b[0] * cd[0] + b[1] * cd[1] + b[2] * cd[2];
    const double terms = fabs(b[0]) * (fabs(pc[0]) + fabs(pc[1])) + fabs(b[1]) * (fabs(pc[3]) + fabs(pc[2])) +
                         fabs(b[2]) * (fabs(pc[4]) + fabs(pc[5]));
    const double lb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    const double lc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    const double ld = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    double K[3], TK = 0.0;
    for (int i = 0; i < 3; ++i) {
        K[i] = (lb * cd[i] + lc * db[i]) + ld * bc[i];
        const double t = (lb * (fabs(pc[2 * i]) + fabs(pc[2 * i + 1])) + lc * (fabs(pd[2 * i]) + fabs(pd[2 * i + 1]))) +
                         ld * (fabs(pb[2 * i]) + fabs(pb[2 * i + 1]));
        TK = t > TK ? t : TK;
    }
    const double half_inv = 0.5 / O;
    double M = 0.0;
    for (int i = 0; i < 3; ++i) {
        M = fabs(b[i]) > M ? fabs(b[i]) : M;
        M = fabs(c[i]) > M ? fabs(c[i]) : M;
        M = fabs(d[i]) > M ? fabs(d[i]) : M;
    }
    // The cache (k, e), or no fast test.
    sphere[0] = sphere[1] = sphere[2] = 0.0;
    sphere[3] = INFINITY;
    if (M >= kSphereMinSpan && M <= kSphereMaxSpan) {
        const double eO = 9.0 * kU * terms + 0x1p-960;
        const double eK = 13.0 * kU * TK + 0x1p-860;
        const double den = O - eO;
        if (den > 0.0) {
            double k[3], kappa = 0.0;
            for (int i = 0; i < 3; ++i) {
                k[i] = 2.0 * (K[i] * half_inv);
                kappa = fabs(k[i]) > kappa ? fabs(k[i]) : kappa;
            }
            const double e = ((eK + kappa * eO) / den + 4.0 * kU * kappa) * (1.0 + 0x1p-40);
            if (isfinite(e) && isfinite(kappa)) {
                sphere[0] = k[0];
                sphere[1] = k[1];
                sphere[2] = k[2];
                sphere[3] = e;
            }
        }
    }
    if (fabs(O) > 1e-3 * terms && isfinite(terms)) {
        for (int k = 0; k < 3; ++k) centre[k] = K[k] * half_inv;
        return;
    }
    using namespace dffd::dd;
    DD xK[3], xO;
    centre_terms(v0, v1, v2, v3, xK, &xO);
    const DD twice = add(xO, xO);
    for (int k = 0; k < 3; ++k) {
        const DD cc = div(xK[k], twice);
        centre[k] = cc.hi + cc.lo;
    }
}

bool limits_valid(const dffd_sibson_limits* l) {
    return l && l->max_sites >= 1 && l->max_neighbors >= 1 && l->max_neighbors <= kMaxNeighbors &&
           l->max_tets >= 1 && l->max_cavity >= 1;
}

dffd_delaunay_limits dt_limits(const dffd_sibson_limits* l) {
    dffd_delaunay_limits d;
    d.max_points = l->max_sites;
    d.max_tets = l->max_tets;
    d.max_cavity = l->max_cavity;
    return d;
}

// Cells per axis of the start grid: about one cell per two tetrahedra, at most 32^3.
uint32_t grid_cells(uint32_t max_tets) {
    uint32_t g = 1;
    while (g < 32 && (uint64_t)(g + 1) * (g + 1) * (g + 1) * 2 <= max_tets) ++g;
    return g;
}

inline uint32_t grid_cell(const dffd_sibson* s, const double* q) {
    uint32_t idx[3];
    for (int k = 0; k < 3; ++k) {
        const double c = (q[k] - s->grid_lo[k]) * s->grid_inv[k];
        idx[k] = !(c > 0.0) ? 0u : (c >= (double)(s->grid_n - 1) ? s->grid_n - 1 : (uint32_t)c);
    }
    return (idx[0] * s->grid_n + idx[1]) * s->grid_n + idx[2];
}

// Locates every cell's centre (a sweep: each walk starts where the last ended) and keeps a
// finite tetrahedron near it.
dffd_status build_grid(dffd_sibson* s) {
    dffd_delaunay* dt = &s->dt;
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = P(dt, 0)[k];
    for (uint32_t v = 1; v < dt->n_points; ++v)
        for (int k = 0; k < 3; ++k) {
            const double x = P(dt, v)[k];
            if (x < lo[k]) lo[k] = x;
            if (x > hi[k]) hi[k] = x;
        }
    const uint32_t g = s->grid_n;
    for (int k = 0; k < 3; ++k) {
        s->grid_lo[k] = lo[k];
        const double ext = hi[k] - lo[k];
        s->grid_inv[k] = ext > 0.0 && (double)g / ext < 1e300 ? (double)g / ext : 0.0;
    }
    uint32_t t = dt->last_tet;
    for (uint32_t i = 0; i < g; ++i)
        for (uint32_t j = 0; j < g; ++j)
            for (uint32_t k = 0; k < g; ++k) {
                const uint32_t jj = (i & 1u) ? g - 1 - j : j;  // boustrophedon: short walks
                const uint32_t kk = ((i * g + jj) & 1u) ? g - 1 - k : k;
                double c[3];
                const uint32_t ijk[3] = {i, jj, kk};
                for (int a = 0; a < 3; ++a)
                    c[a] = s->grid_inv[a] > 0.0 ? lo[a] + ((double)ijk[a] + 0.5) / s->grid_inv[a] : lo[a];
                uint32_t found = t;
                const dffd_status st = dffd::dt_locate(dt, c, t, &found, nullptr);
                if (st != DFFD_OK) return st;
                if (T(dt, found)[3] == INF) found = (T(dt, found)[7] & kCodeMask) >> 2;
                s->grid[(i * g + jj) * g + kk] = found;
                t = found;
            }
    return DFFD_OK;
}

// Carves the triangulation, then the arrays of the queries (object.h).
dffd_status layout(dffd_sibson* s, dffd_arena* a, const dffd_sibson_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const dffd_delaunay_limits dl = dt_limits(l);
    const dffd_status st = dffd_delaunay_init(&s->dt, a, &dl);
    if (st != DFFD_OK) return st;
    const size_t face_cap = s->dt.cav_face_cap;
    dffd::Carver carve(a);
    carve(s->circumcentre, 3 * (size_t)l->max_tets, 8);
    carve(s->sphere, 4 * (size_t)l->max_tets, 8);
    carve(s->face_centre, 3 * face_cap, 8);
    carve(s->pair_table, (size_t)l->max_neighbors * l->max_neighbors, 4);
    carve(s->stolen, l->max_neighbors, 8);
    carve(s->neighbor, l->max_neighbors, 4);
    carve(s->rel, kRelWords * (size_t)l->max_neighbors, 8);
    carve(s->face_local, 3 * face_cap, 4);
    carve(s->out_index, l->max_neighbors, 4);
    s->grid_n = grid_cells(l->max_tets);
    carve(s->grid, (size_t)s->grid_n * s->grid_n * s->grid_n, 4);
    carve(s->out_weight, l->max_neighbors, 8);
    return carve.status;
}

// Local number of vertex v in the current query (its tag holds (epoch << 10) | number).
inline bool local_number(dffd_sibson* s, uint32_t v, uint32_t* nv, uint32_t* out) {
    dffd_delaunay* dt = &s->dt;
    const uint32_t tag = dt->verts[v].tag;
    if ((tag >> 10) == dt->vert_epoch) {
        *out = tag & 0x3ffu;
        return true;
    }
    if (*nv == s->limits.max_neighbors) return false;
    *out = (*nv)++;
    dt->verts[v].tag = (dt->vert_epoch << 10) | *out;
    s->neighbor[*out] = v;
    s->stolen[*out] = 0.0;
    return true;
}

inline void cross3(const double* a, const double* b, double* out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

inline double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Insertion sort of key[0, n) in increasing order, each val[i] moving with its key (stable; the
// lists are a query's, short).
template <class Key, class Val>
void sort_with(Key* key, Val* val, uint32_t n) {
    for (uint32_t i = 1; i < n; ++i) {
        const Key k = key[i];
        const Val v = val[i];
        uint32_t j = i;
        while (j > 0 && key[j - 1] > k) {
            key[j] = key[j - 1];
            val[j] = val[j - 1];
            --j;
        }
        key[j] = k;
        val[j] = v;
    }
}

// The natural neighbours in increasing index order. Their indices are distinct: each is a vertex
// of the triangulation, and equal points are kept once (the lowest input index), so no two
// vertices share an input index. Up to kRankSortMax of them by rank, without a data-dependent
// branch: each one's place is the count of smaller indices (the usual 10 to 20 neighbours'
// insertion sort mispredicts about once an element; counting equal ones too, for safety, cost 1%
// of the freeze); more by insertion. The same order either way.
constexpr uint32_t kRankSortMax = 32;
void sort_by_index(uint32_t* index, double* weight, uint32_t n) {
    if (n > kRankSortMax) {
        sort_with(index, weight, n);
        return;
    }
    uint32_t key[kRankSortMax];
    double val[kRankSortMax];
    for (uint32_t i = 0; i < n; ++i) {
        key[i] = index[i];
        val[i] = weight[i];
    }
    for (uint32_t i = 0; i < n; ++i) {
        uint32_t rank = 0;
        for (uint32_t j = 0; j < n; ++j) rank += (uint32_t)(key[j] < key[i]);
        index[rank] = key[i];
        weight[rank] = val[i];
    }
}

void sort_cavity(dffd_delaunay* dt, uint32_t nc, uint32_t nf) {
    sort_with(dt->cav_tets, dt->cav_inner, nc);  // the inner-face bits move with their tetrahedron
    uint32_t* f = dt->cav_faces;
    for (uint32_t i = 1; i < nf; ++i) {
        uint32_t rec[kFaceWords];
        memcpy(rec, f + kFaceWords * (size_t)i, sizeof rec);
        uint32_t j = i;
        while (j > 0 && f[kFaceWords * (size_t)(j - 1) + 4] > rec[4]) {
            memcpy(f + kFaceWords * (size_t)j, f + kFaceWords * (size_t)(j - 1), sizeof rec);
            --j;
        }
        memcpy(f + kFaceWords * (size_t)j, rec, sizeof rec);
    }
}

// Volumes of the stolen regions, given the cavity in s->dt's scratch. *nv receives the number of
// natural neighbours (their vertex ids in s->neighbor, 12 x volumes in s->stolen, positions
// relative to q in s->rel).
dffd_status stolen_volumes(dffd_sibson* s, const double* q, uint32_t nc, uint32_t nf, uint32_t* nv_out) {
    dffd_delaunay* dt = &s->dt;
    if (++dt->vert_epoch >= (1u << 22)) dffd::dt_reset_tags(dt);
    const uint32_t nmax = s->limits.max_neighbors;
    uint32_t nv = 0;
    const uint32_t* faces = dt->cav_faces;
    // Local numbers of the boundary vertices (their positions relative to q in s->rel),
    // circumcentres of q with the boundary faces, and the faces filed under their directed
    // edges (oriented with q on the positive side, two faces sharing an edge run it in
    // opposite directions).
    for (uint32_t b = 0; b < nf; ++b) {
        const uint32_t* f = faces + kFaceWords * (size_t)b;
        const uint8_t* o = kFaceOriented[f[4] & 3u];
        uint32_t l[3];
        for (int k = 0; k < 3; ++k) {
            const uint32_t v = f[o[k]];
            const uint32_t before = nv;
            if (!local_number(s, v, &nv, &l[k])) return DFFD_ERR_CAPACITY;
            if (nv != before) {
                double* r = s->rel + kRelWords * (size_t)l[k];
                sub3(P(dt, v), q, r);
                r[3] = len2(r);
            }
        }
        const double* r0 = s->rel + kRelWords * (size_t)l[0];
        const double* r1 = s->rel + kRelWords * (size_t)l[1];
        const double* r2 = s->rel + kRelWords * (size_t)l[2];
        if (!circumcentre_accurate(q, P(dt, f[o[0]]), P(dt, f[o[1]]), P(dt, f[o[2]]), r0, r1, r2, r0[3], r1[3],
                                   r2[3], s->face_centre + 3 * (size_t)b))
            return DFFD_ERR_NUMERIC;
        for (int k = 0; k < 3; ++k) s->pair_table[l[k] * (size_t)nmax + l[kNext3[k]]] = b;
        s->face_local[3 * (size_t)b] = l[0];
        s->face_local[3 * (size_t)b + 1] = l[1];
        s->face_local[3 * (size_t)b + 2] = l[2];
    }
    // Inner faces, each once (from the tetrahedron with the smaller slot): the polygon edge
    // c_u -> c_t lies on the faces of t's three forward pairs P -> R, and c_t -> c_u on those of
    // the reverse pairs R -> P (u's forward pairs), with the opposite sign.
    for (uint32_t i = 0; i < nc; ++i) {
        const uint32_t t = dt->cav_tets[i];
        const uint32_t* v = T(dt, t);
        uint32_t mask = 0;
        for (uint32_t j = 0; j < 4; ++j)
            mask |= ((dt->cav_inner[i] >> j) & 1u & (uint32_t)(t < ((v[4 + j] & kCodeMask) >> 2))) << j;
        if (!mask) continue;
        double ct[3];
        sub3(s->circumcentre + 3 * (size_t)t, q, ct);
        uint32_t lt[4];
        for (int k = 0; k < 4; ++k) local_number(s, v[k], &nv, &lt[k]);  // numbered above
        while (mask) {
            const uint32_t j = (uint32_t)__builtin_ctz(mask);
            mask &= mask - 1;
            const uint32_t u = (v[4 + j] & kCodeMask) >> 2;
            double cu[3], w[3];
            sub3(s->circumcentre + 3 * (size_t)u, q, cu);
            cross3(cu, ct, w);
            // Around the face's pairs P -> R (its vertices o[k] -> o[k + 1]): stolen[P] gains
            // R . w and stolen[R] loses P . w; each vertex's product is computed once, and each
            // entry receives its terms in the order k = 0, 1, 2 (the same sums, bit for bit).
            const uint8_t* o = kFaceOriented[j];
            const uint32_t l0 = lt[o[0]], l1 = lt[o[1]], l2 = lt[o[2]];
            const double d0 = dot3(s->rel + kRelWords * (size_t)l0, w);
            const double d1 = dot3(s->rel + kRelWords * (size_t)l1, w);
            const double d2 = dot3(s->rel + kRelWords * (size_t)l2, w);
            double* st = s->stolen;
            st[l0] += d1;
            st[l1] -= d0;
            st[l1] += d2;
            st[l2] -= d1;
            st[l2] += d0;
            st[l0] -= d2;
        }
    }
    // Boundary faces: around a forward pair P -> R the polygon enters t from c(b); around the
    // reverse pair it leaves t to c(b) and follows the cut to the partner face's centre.
    for (uint32_t b = 0; b < nf; ++b) {
        const uint32_t* f = faces + kFaceWords * (size_t)b;
        const uint32_t t = f[4] >> 2;
        double ct[3], w1[3];
        sub3(s->circumcentre + 3 * (size_t)t, q, ct);
        const double* cb = s->face_centre + 3 * (size_t)b;
        cross3(cb, ct, w1);
        const uint32_t* l = s->face_local + 3 * (size_t)b;
        // Each vertex's product with w1 once (e[k]); the terms in the order k = 0, 1, 2, as
        // before, so the same sums bit for bit.
        double e[3];
        for (int k = 0; k < 3; ++k) e[k] = dot3(s->rel + kRelWords * (size_t)l[k], w1);
        for (int k = 0; k < 3; ++k) {
            const uint32_t la = l[k], lc = l[kNext3[k]];
            const double* a = s->rel + kRelWords * (size_t)la;
            const uint32_t partner = s->pair_table[lc * (size_t)nmax + la];
            double w3[3];
            cross3(cb, s->face_centre + 3 * (size_t)partner, w3);
            s->stolen[la] += e[kNext3[k]];            // a -> c: c(b) -> c_t
            s->stolen[lc] += dot3(a, w3) - e[k];  // c -> a: c_t -> c(b), c(b) -> c(b')
        }
    }
    *nv_out = nv;
    return DFFD_OK;
}

}  // namespace

extern "C" {

void dffd_sibson_limits_default(dffd_sibson_limits* l, uint32_t n_sites) {
    dffd_delaunay_limits d;
    dffd_delaunay_limits_default(&d, n_sites);
    l->max_sites = n_sites;
    l->max_tets = d.max_tets;
    l->max_cavity = d.max_cavity;
    l->max_neighbors = n_sites < 128 ? (n_sites ? n_sites : 1) : 128;
}

size_t dffd_sibson_size(const dffd_sibson_limits* limits) {
    return dffd::measure<dffd_sibson>(limits, layout);
}

dffd_status dffd_sibson_init(dffd_sibson* s, dffd_arena* arena, const dffd_sibson_limits* limits) {
    return dffd::init(s, arena, limits, layout);
}

dffd_status dffd_sibson_use_sphere_cache(dffd_sibson* s, int enabled) {
    DFFD_REQUIRE_INIT(s);
    s->no_sphere_cache = enabled ? 0u : 1u;
    return DFFD_OK;
}

dffd_status dffd_sibson_build(dffd_sibson* s, const double* sites, uint32_t n) {
    DFFD_REQUIRE_INIT(s);
    s->built = 0;
    memset(&s->stats, 0, sizeof s->stats);
    dffd_status st = dffd_delaunay_build(&s->dt, sites, n);
    if (st != DFFD_OK) return st;
    dffd_delaunay* dt = &s->dt;
    for (uint32_t t = 0; t < dt->slots_used; ++t) {
        const uint32_t* v = T(dt, t);
        double* c = s->circumcentre + 3 * (size_t)t;
        c[0] = c[1] = c[2] = 0.0;
        double* sp = s->sphere + 4 * (size_t)t;
        sp[0] = sp[1] = sp[2] = 0.0;
        sp[3] = INFINITY;  // no fast test (never asked for a free or infinite slot)
        if (v[0] == DFFD_FREE_SLOT || v[3] == INF) continue;
        double rel[3];
        sphere_and_centre(P(dt, v[0]), P(dt, v[1]), P(dt, v[2]), P(dt, v[3]), s->sphere + 4 * (size_t)t, rel);
        for (int k = 0; k < 3; ++k) c[k] = P(dt, v[0])[k] + rel[k];
        if (!isfinite(c[0]) || !isfinite(c[1]) || !isfinite(c[2])) return DFFD_ERR_NUMERIC;
    }
    // Local numbering below uses its own tag encoding: start from clean tags.
    dffd::dt_reset_tags(dt);
    s->hint = dt->last_tet;
    st = build_grid(s);
    if (st != DFFD_OK) return st;
    s->built = 1;
    return DFFD_OK;
}

dffd_status dffd_sibson_query(dffd_sibson* s, const double q[3], uint32_t* index, double* weight,
                              uint32_t capacity, uint32_t* count, double* volume) {
    if (!s || !q || !count || !volume || (capacity && (!index || !weight)))
        return DFFD_ERR_INVALID_ARGUMENT;
    *count = 0;
    *volume = 0.0;
    DFFD_REQUIRE_INIT(s);
    if (!s->built) return DFFD_ERR_STATE;
    if (!isfinite(q[0]) || !isfinite(q[1]) || !isfinite(q[2])) return DFFD_ERR_INVALID_ARGUMENT;
    dffd_delaunay* dt = &s->dt;
    s->stats.queries++;
    uint32_t t = 0;
    // Start from whichever is nearer q: the last walk's end or q's grid cell's tetrahedron.
    uint32_t start = s->hint;
    {
        const uint32_t from_grid = s->grid[grid_cell(s, q)];
        const uint32_t* a = T(dt, start);
        const uint32_t* b = T(dt, from_grid);
        const double* pa = P(dt, a[0]);
        const double* pb = P(dt, b[0]);
        const double da = (pa[0] - q[0]) * (pa[0] - q[0]) + (pa[1] - q[1]) * (pa[1] - q[1]) + (pa[2] - q[2]) * (pa[2] - q[2]);
        const double db = (pb[0] - q[0]) * (pb[0] - q[0]) + (pb[1] - q[1]) * (pb[1] - q[1]) + (pb[2] - q[2]) * (pb[2] - q[2]);
        if (db < da) start = from_grid;
    }
    // Strictly inside t, the walk ends at t whatever its start; on a face or an edge it may end
    // in any tetrahedron around it (on_boundary).
    bool on_boundary = false;
    dffd_status st = dffd::dt_locate(dt, q, start, &t, &on_boundary);
    if (st != DFFD_OK) return st;
    const uint32_t* v = T(dt, t);
    if (v[3] == INF) {
        s->stats.outside++;
        return DFFD_ERR_OUTSIDE;
    }
    s->hint = t;
    for (int k = 0; k < 4; ++k) {
        const double* p = P(dt, v[k]);
        if (p[0] == q[0] && p[1] == q[1] && p[2] == q[2]) {
            if (capacity < 1) return DFFD_ERR_CAPACITY;
            index[0] = dffd_delaunay_input_index(dt, v[k]);
            weight[0] = 1.0;
            *count = 1;
            s->stats.inside++;
            s->stats.on_site++;
            s->stats.neighbors++;
            return DFFD_OK;
        }
    }
    uint32_t nc = 0, nf = 0;
    st = dffd::dt_conflict_cavity(dt, q, dffd::kQueryIndex, kQueryVertex, t, &nc, &nf,
                                  s->no_sphere_cache ? nullptr : s->sphere);
    if (st != DFFD_OK) return st;
    // A conflict with an infinite tetrahedron: q is outside the hull or on its boundary.
    if (dt->cav_infinite) {
        dffd::dt_clear_cavity_marks(dt, nc, nf);
        s->stats.outside++;
        return DFFD_ERR_OUTSIDE;
    }
    // The cavity is the same whichever tetrahedron the walk ended in (a query on a Delaunay
    // face or edge lies in several), but its search order is not: sort both lists so the
    // volumes are summed in one order and the result bits do not depend on earlier queries.
    if (on_boundary) sort_cavity(dt, nc, nf);
    uint32_t nv = 0;
    st = stolen_volumes(s, q, nc, nf, &nv);
    dffd::dt_clear_cavity_marks(dt, nc, nf);
    if (st != DFFD_OK) return st;
    if (nv > capacity) return DFFD_ERR_CAPACITY;
    // Tiny negative volumes are rounding of regions that are empty (cospherical ties): 0.
    double total = 0.0;
    for (uint32_t i = 0; i < nv; ++i) {
        if (!(s->stolen[i] > 0.0)) s->stolen[i] = 0.0;
        total += s->stolen[i];
    }
    if (!(total > 0.0) || !isfinite(total)) return DFFD_ERR_NUMERIC;
    // Exact Sibson coordinates reproduce q: sum_i u_i (P_i - q) = 0 (linear precision). Rounding
    // breaks that only where the volumes cancel catastrophically: q within rounding distance of
    // the hull's boundary (V+(q) then reaches about L^2 / dist away), or sites whose spread is
    // near the rounding of their coordinates. Found by fuzz_geometry: weights off by whole
    // percents behind DFFD_OK. Such a result is refused rather than returned.
    double residual[3] = {0.0, 0.0, 0.0}, reach = 0.0;
    for (uint32_t i = 0; i < nv; ++i) {
        index[i] = dffd_delaunay_input_index(dt, s->neighbor[i]);
        weight[i] = s->stolen[i] / total;
        const double* r = s->rel + kRelWords * (size_t)i;
        for (int k = 0; k < 3; ++k) {
            residual[k] += weight[i] * r[k];
            if (fabs(r[k]) > reach) reach = fabs(r[k]);
        }
    }
    for (int k = 0; k < 3; ++k)
        if (!(fabs(residual[k]) <= kLinearPrecisionTol * reach)) return DFFD_ERR_NUMERIC;
    sort_by_index(index, weight, nv);
    *count = nv;
    *volume = total / 12.0;  // stolen_volumes sums 12 x the volumes
    s->stats.inside++;
    s->stats.neighbors += nv;
    s->stats.cavity_tets += nc;
    if (nv > s->stats.max_neighbors_seen) s->stats.max_neighbors_seen = nv;
    if (nc > s->stats.max_cavity_seen) s->stats.max_cavity_seen = nc;
    return DFFD_OK;
}

}  // extern "C"
