/* dffd internal: the hot path of the geometric predicates (header-only).
 *
 *   dffd::pred::orient2d / orient3d / insphere / insphere_sos (a, ..., st)
 *       Sign conventions: include/dffd/predicates.h. `st` must not be NULL; every call increments
 *       exactly one of its counters (the stage that decided).
 *   dffd::pred::filter::*   the floating-point filters alone: +1 / -1 when certified, 0 when
 *       the filter cannot certify the sign (then the sign may be anything, including 0).
 *   dffd::pred::exact::*    the exact evaluations (src/predicates.cpp), no filter, no counting.
 *
 * ================================================================================================
 * Filter derivation (semi-static error bounds).
 *
 * Notation: u = 2^-53. Without underflow and overflow, IEEE-754 round-to-nearest gives for every
 * operation fl(x op y) = (x op y)(1 + d) = (x op y) / (1 + d'), |d|, |d'| <= u. A product of k
 * factors (1 + d_i) is written 1 + th_k, |th_k| <= g_k = k u / (1 - k u).
 *
 * Key fact (the last operation). Every filter ends with an addition or subtraction of two
 * doubles, r = fl(s). An addition never underflows inexactly (a subnormal sum is exact), and
 * rounding is monotone with fl(0) = 0, so sign(r) = sign(s) and |s| >= |r| / (1 + u). Hence, if
 * |s - D| <= E, where D is the exact determinant and E a bound, then |r| > (1 + u) E implies
 * |s| > E >= |s - D|, so sign(D) = sign(s) = sign(r). The last rounding is therefore not counted
 * below; it only contributes the factor (1 + u).
 *
 * Differences. The computed difference q^ = fl(p - e) of two coordinates satisfies
 * q^ = q (1 + d) and |q| <= (1 + u) |q^| (second model), q the exact difference. The bounds are
 * taken over computed differences: mx = max |q^_x| (exact: fabs and max do not round), etc.
 * Each monomial of the exact determinant is a product of exact differences (one per column), so
 * it is bounded by the product of the column bounds times (1 + u)^(number of difference factors).
 *
 * Error of the evaluation. With the differences rounded, the computed pre-final value s equals
 * sum over the monomials M of D of  +-M (1 + th_k(M)), where k(M) counts the roundings M passes
 * through (its difference factors included). Thus |s - D| <= sum g_k(M) |M|.
 *
 * orient2d: det = ux*vy - uy*vx, u = b - a, v = c - a.
 *   2 monomials, each: 2 differences + 1 product = 3 roundings.
 *   |s - D| <= 2 g_3 (1+u)^2 mx my = (6 + 2^-48) u mx my.
 * orient3d: det = uz*m(v,w) - vz*m(u,w) + wz*m(u,v), evaluated as (t1 - t2) + t3, with
 *   m(p,q) = px*qy - py*qx, u = b - a, v = c - a, w = d - a.
 *   Monomial in t1 or t2: 2 differences + product + subtraction (in m) + z difference + product
 *   + the first sum = 7 roundings (4 monomials); in t3: 6 (2 monomials).
 *   |s - D| <= (4 g_7 + 2 g_6)(1+u)^3 mx my mz = (40 + 2^-42) u mx my mz.
 * insphere: translate by e: rows q_i = p_i - e and lifts w_i = (qx^2 + qy^2) + qz^2 for
 *   i = a, b, c, d. The lift is a sum of nonnegative terms, each carrying at most 5 roundings
 *   (difference, difference, product, 2 sums), so w^ = w (1 + th_5) with a single th_5, and the
 *   exact w <= W / (1 - g_5) with W = max_i w^_i.
 *   D_ijk = (iz*m(j,k) - jz*m(i,k)) + kz*m(i,j)  (3x3 determinant of rows i, j, k),
 *   S = (w_a D_bcd - w_b D_acd) + (w_c D_abd - w_d D_abc)  (= -det[q_i, w_i], see predicates.h).
 *   A monomial of D_ijk in the first two terms carries 4 (in m) + 2 (z difference, product)
 *   + 2 (two sums) = 8 roundings (4 per D), in the last term 7 (2 per D); then 5 (the lift) + 1
 *   (product) + 1 (inner sum of S) more. So 16 monomials carry 15, 8 carry 14:
 *   |s - D| <= (16 g_15 + 8 g_14)(1+u)^3 / (1 - g_5) mx my mz W = (352 + 2^-40) u mx my mz W.
 *
 * The bound's own computation. eps = fl(fl(C*mx)*my) (and so on, multiplying one factor at a
 * time, left to right) is at least C*mx*my*...*(1-u)^k for k factors, provided nothing
 * underflows (the guards below ensure it). Certification needs eps/(1+u) >= E, i.e.
 * C >= (E/P) (1+u)/(1-u)^k where P is the product of the bounds. The minimal constants are
 * 6.0000000000000050 u, 40.000000000000064 u and 352.00000000000114 u (computed in exact
 * rational arithmetic, including the underflow terms below). Applied with a safety factor of
 * about 1.3:  C2 = 8 u,  C3 = 52 u,  CI = 460 u.
 *
 * Underflow and overflow (the guards). With underflow, fl(x*y) = xy(1+d) + h, |h| <= 2^-1075
 * (sums stay exact in the subnormal range). The filter requires every column bound to lie in
 * [L, H]: L = 2^-480, H = 2^480 (orient2d); 2^-320, 2^320 (orient3d); 2^-190, 2^190
 * (insphere). Then (a) no operation overflows (all intermediates stay below 2^970) and the bound
 * does not underflow (C*P >= 2^-1010); (b) each h is multiplied by at most the remaining
 * column bounds, so the absolute underflow error relative to P is at most 2 * 2^-1075 / L^2
 * (orient2d), 3 (2/L^2 + 1/L^3) 2^-1075 < 2^-113 (orient3d), and, summing the lift squares
 * (36/W), the xy products (24/(mx my)), the z products (12/(mx my mz)) and the lift products
 * (4/P), below 2^-122 (insphere; W >= L^2 (1 - 3u) since the row attaining mx has w >= qx^2).
 * These terms are included in the minimal constants above. Inputs outside the ranges (tiny or
 * huge extents, or an axis along which all the differences vanish) go to the exact path; so do
 * overflowed differences (inf fails the H test). The guard costs no extra branch: it is folded
 * into the single certification test.
 *
 * The dynamic in-sphere filter (the second stage, run only where the semi-static one failed).
 * The semi-static bound takes every monomial at the product of its columns' largest entries. A
 * query next to one of the points (a row of tiny differences: a Sibson query a few ulps from a
 * site) makes every monomial tiny, since each holds one entry of that row, while the bound stays
 * at the size of the tetrahedron. The second stage bounds the sum of |monomials| by the
 * permanent P~: the same expression tree evaluated on the entries' absolute values with every
 * subtraction turned into an addition,
 *   |m|(p,q) = |fl(px*qy)| + |fl(py*qx)|,  |D|_ijk = (|iz| |m|(j,k) + |jz| |m|(i,k)) + |kz| |m|(i,j),
 *   P~ = (w_a |D|_bcd + w_b |D|_acd) + (w_c |D|_abd + w_d |D|_abc),
 * on the same rows (the same products: |fl(x)| is |x| rounded alike). As above,
 * |s - D| <= g_15 sum |M| over the exact monomials M. Each |M| is at most (1+u)^3 / (1 - g_5)
 * times the same monomial of the computed entries (three differences, one lift), and the
 * computed P~ is at least the sum of those times (1 - u)^8 (8 roundings on a monomial's way:
 * the product in m, its sum, the product with z, 2 sums, the product with w, 2 sums). So
 * |s - D| <= g_15 (1+u)^3 / ((1 - g_5)(1-u)^8) P~, about 15 (1 + 31u) u P~, and with the last
 * rounding's factor (1 + u) and the rounding of the bound's own product, C = 16u suffices.
 * Underflow and overflow: the only guard is that every computed lift is at most 2^378, so every
 * entry is below 2^190 and nothing overflows (P~ < 2^957; an overflowed difference gives an
 * infinite lift, which fails the guard). An underflowing product errs by at most 2^-1075
 * absolutely instead (sums are exact there), and is later multiplied by at most 6 H^3 (a lift
 * square by |D|; an xy-product by a z entry and a lift, in two D's), 3 H^2 (a z-product, by a
 * lift) or 1 (a lift by D), H the largest entry: over the 40 products at most
 * 2^-1075 (144 H^3 + 36 H^2 + 4). The largest computed lift mw is at least (1 - u)^3 H^2, so
 * that is below 2^-1067 max(1, mw^2), which also bounds P~'s own losses (times 16u). The test:
 * |det| > 16u P~ + 2^-1066 max(1, mw^2): the absolute term stays far below the permanent at any
 * scale whose monomials do not underflow (entries above about 2^-200).
 * ================================================================================================
 */
#ifndef DFFD_PREDICATES_INLINE_H
#define DFFD_PREDICATES_INLINE_H

#include <float.h>
#include <stdint.h>
#if !defined(__GNUC__) && !defined(__clang__)
#include <math.h>
#endif

#include "dffd/predicates.h"

/* The error analysis (and the exact path's integer test) assume every double operation is
 * rounded to double: no x87 excess precision. (FMA contraction is disabled by the build flags.) */
#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "dffd predicates need FLT_EVAL_METHOD == 0 (IEEE double evaluation, e.g. SSE2 / NEON / VFP)"
#endif

namespace dffd {
namespace pred {

namespace exact {
/* Exact signs (src/predicates.cpp), same conventions as the public API; no counting. */
int orient2d(const double* a, const double* b, const double* c);
int orient3d(const double* a, const double* b, const double* c, const double* d);
int insphere(const double* a, const double* b, const double* c, const double* d,
             const double* e);
/* The Simulation-of-Simplicity decision alone: the sign insphere_sos returns when the exact
 * insphere determinant is 0 (meaningless otherwise). 0 iff the five points are coplanar. */
int insphere_perturbed(const double* a, const double* b, const double* c, const double* d,
                       const double* e, uint32_t ia, uint32_t ib, uint32_t ic, uint32_t id,
                       uint32_t ie);
/* Full exact insphere_sos (exact determinant, then the perturbation). */
int insphere_sos(const double* a, const double* b, const double* c, const double* d,
                 const double* e, uint32_t ia, uint32_t ib, uint32_t ic, uint32_t id,
                 uint32_t ie);
/* Test hooks: the same evaluation with the path forced; path is a set of flags, 0 = automatic,
 * 1 = skip the native int64 determinants, 2 = always the general big-integer path, 4 = skip the
 * integer-input front end (decompose every double into m * 2^e). */
namespace testing {
int orient2d_path(const double* a, const double* b, const double* c, int path);
int orient3d_path(const double* a, const double* b, const double* c, const double* d, int path);
int insphere_path(const double* a, const double* b, const double* c, const double* d,
                  const double* e, int path);
}  // namespace testing
}  // namespace exact

namespace filter {

#if defined(__GNUC__) || defined(__clang__)
static inline double fabs_(double x) { return __builtin_fabs(x); }
#else
static inline double fabs_(double x) { return fabs(x); }
#endif
static inline double max_(double x, double y) { return x > y ? x : y; }
static inline double min_(double x, double y) { return x < y ? x : y; }

/* Error-bound constants (units of 2^-53) and guard ranges; see the derivation above. */
static const double kU = 0x1p-53;
static const double kC2 = 8.0 * kU, kLo2 = 0x1p-480, kHi2 = 0x1p+480;
static const double kC3 = 52.0 * kU, kLo3 = 0x1p-320, kHi3 = 0x1p+320;
static const double kCI = 460.0 * kU, kLoI = 0x1p-190, kHiI = 0x1p+190;

static inline int orient2d(const double* a, const double* b, const double* c) {
    const double ux = b[0] - a[0], uy = b[1] - a[1];
    const double vx = c[0] - a[0], vy = c[1] - a[1];
    const double det = ux * vy - uy * vx;
    const double mx = max_(fabs_(ux), fabs_(vx));
    const double my = max_(fabs_(uy), fabs_(vy));
    const double eps = (kC2 * mx) * my;
    const double lo = min_(mx, my), hi = max_(mx, my);
    const int ok = (fabs_(det) > eps) & (lo >= kLo2) & (hi <= kHi2);
    return ok ? (det > 0 ? 1 : -1) : 0;
}

static inline int orient3d(const double* a, const double* b, const double* c, const double* d) {
    const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    const double wx = d[0] - a[0], wy = d[1] - a[1], wz = d[2] - a[2];
    const double mvw = vx * wy - vy * wx;
    const double muw = ux * wy - uy * wx;
    const double muv = ux * vy - uy * vx;
    const double det = (uz * mvw - vz * muw) + wz * muv;
    const double mx = max_(max_(fabs_(ux), fabs_(vx)), fabs_(wx));
    const double my = max_(max_(fabs_(uy), fabs_(vy)), fabs_(wy));
    const double mz = max_(max_(fabs_(uz), fabs_(vz)), fabs_(wz));
    const double eps = ((kC3 * mx) * my) * mz;
    const double lo = min_(min_(mx, my), mz), hi = max_(max_(mx, my), mz);
    const int ok = (fabs_(det) > eps) & (lo >= kLo3) & (hi <= kHi3);
    return ok ? (det > 0 ? 1 : -1) : 0;
}

/* The in-sphere filter on lifted rows r = (x - e_x, y - e_y, z - e_z, |.|^2), each row exactly
 * as lifted_row computes it: insphere() below is this on the rows of a, b, c, d, so the bound
 * derived above covers both. Callers that test many tetrahedra against the same e reuse rows. */
static inline void lifted_row(const double* v, const double* e, double* r) {
    r[0] = v[0] - e[0];
    r[1] = v[1] - e[1];
    r[2] = v[2] - e[2];
    r[3] = (r[0] * r[0] + r[1] * r[1]) + r[2] * r[2];
}

static inline int insphere_lifted(const double* ra, const double* rb, const double* rc,
                                  const double* rd) {
    const double ax = ra[0], ay = ra[1], az = ra[2], wa = ra[3];
    const double bx = rb[0], by = rb[1], bz = rb[2], wb = rb[3];
    const double cx = rc[0], cy = rc[1], cz = rc[2], wc = rc[3];
    const double dx = rd[0], dy = rd[1], dz = rd[2], wd = rd[3];
    const double mab = ax * by - ay * bx, mac = ax * cy - ay * cx, mad = ax * dy - ay * dx;
    const double mbc = bx * cy - by * cx, mbd = bx * dy - by * dx, mcd = cx * dy - cy * dx;
    const double dbcd = (bz * mcd - cz * mbd) + dz * mbc;
    const double dacd = (az * mcd - cz * mad) + dz * mac;
    const double dabd = (az * mbd - bz * mad) + dz * mab;
    const double dabc = (az * mbc - bz * mac) + cz * mab;
    const double det = (wa * dbcd - wb * dacd) + (wc * dabd - wd * dabc);
    const double mx = max_(max_(fabs_(ax), fabs_(bx)), max_(fabs_(cx), fabs_(dx)));
    const double my = max_(max_(fabs_(ay), fabs_(by)), max_(fabs_(cy), fabs_(dy)));
    const double mz = max_(max_(fabs_(az), fabs_(bz)), max_(fabs_(cz), fabs_(dz)));
    const double mw = max_(max_(wa, wb), max_(wc, wd));
    const double eps = (((kCI * mx) * my) * mz) * mw;
    const double lo = min_(min_(mx, my), mz), hi = max_(max_(mx, my), mz);
    const int ok = (fabs_(det) > eps) & (lo >= kLoI) & (hi <= kHiI);
    return ok ? (det > 0 ? 1 : -1) : 0;
}

/* The four lifted rows of a, b, c, d relative to e (lifted_row): both filters' input. */
static inline void lifted_rows(const double* a, const double* b, const double* c, const double* d,
                               const double* e, double r[4][4]) {
    lifted_row(a, e, r[0]);
    lifted_row(b, e, r[1]);
    lifted_row(c, e, r[2]);
    lifted_row(d, e, r[3]);
}

static inline int insphere(const double* a, const double* b, const double* c, const double* d,
                           const double* e) {
    double r[4][4];
    lifted_rows(a, b, c, d, e, r);
    return insphere_lifted(r[0], r[1], r[2], r[3]);
}

/* The dynamic second stage (derivation above): the same determinant, certified against its
 * permanent. Meant for the calls the semi-static filter left undecided. */
static const double kCID = 16.0 * kU, kAbsID = 0x1p-1066, kMaxLiftID = 0x1p+378;
static inline int insphere_dynamic(const double* a, const double* b, const double* c, const double* d,
                                   const double* e) {
    double r[4][4];
    lifted_rows(a, b, c, d, e, r);
    const double *ra = r[0], *rb = r[1], *rc = r[2], *rd = r[3];
    const double ax = ra[0], ay = ra[1], az = ra[2], wa = ra[3];
    const double bx = rb[0], by = rb[1], bz = rb[2], wb = rb[3];
    const double cx = rc[0], cy = rc[1], cz = rc[2], wc = rc[3];
    const double dx = rd[0], dy = rd[1], dz = rd[2], wd = rd[3];
    // xy-minors m(p, q) = px*qy - py*qx and their permanents |px*qy| + |py*qx|.
    const double ab0 = ax * by, ab1 = ay * bx, ac0 = ax * cy, ac1 = ay * cx, ad0 = ax * dy, ad1 = ay * dx;
    const double bc0 = bx * cy, bc1 = by * cx, bd0 = bx * dy, bd1 = by * dx, cd0 = cx * dy, cd1 = cy * dx;
    const double mab = ab0 - ab1, mac = ac0 - ac1, mad = ad0 - ad1;
    const double mbc = bc0 - bc1, mbd = bd0 - bd1, mcd = cd0 - cd1;
    const double pab = fabs_(ab0) + fabs_(ab1), pac = fabs_(ac0) + fabs_(ac1), pad = fabs_(ad0) + fabs_(ad1);
    const double pbc = fabs_(bc0) + fabs_(bc1), pbd = fabs_(bd0) + fabs_(bd1), pcd = fabs_(cd0) + fabs_(cd1);
    const double dbcd = (bz * mcd - cz * mbd) + dz * mbc;
    const double dacd = (az * mcd - cz * mad) + dz * mac;
    const double dabd = (az * mbd - bz * mad) + dz * mab;
    const double dabc = (az * mbc - bz * mac) + cz * mab;
    const double abz = fabs_(az), bbz = fabs_(bz), cbz = fabs_(cz), dbz = fabs_(dz);
    const double qbcd = (bbz * pcd + cbz * pbd) + dbz * pbc;
    const double qacd = (abz * pcd + cbz * pad) + dbz * pac;
    const double qabd = (abz * pbd + bbz * pad) + dbz * pab;
    const double qabc = (abz * pbc + bbz * pac) + cbz * pab;
    const double det = (wa * dbcd - wb * dacd) + (wc * dabd - wd * dabc);
    const double perm = (wa * qbcd + wb * qacd) + (wc * qabd + wd * qabc);
    const double mw = max_(max_(wa, wb), max_(wc, wd));
    const double eps = kCID * perm + kAbsID * max_(1.0, mw * mw);
    const int ok = (fabs_(det) > eps) & (mw <= kMaxLiftID);
    return ok ? (det > 0 ? 1 : -1) : 0;
}


}  // namespace filter

/* ---------------------------------------------------------------------------------------------
 * The predicates: filter inline, exact out of line.
 */
static inline int orient2d(const double* a, const double* b, const double* c,
                           dffd_predicate_stats* st) {
    const int s = filter::orient2d(a, b, c);
    if (s != 0) {
        ++st->orient_filter;
        return s;
    }
    ++st->orient_exact;
    return exact::orient2d(a, b, c);
}

static inline int orient3d(const double* a, const double* b, const double* c, const double* d,
                           dffd_predicate_stats* st) {
    const int s = filter::orient3d(a, b, c, d);
    if (s != 0) {
        ++st->orient_filter;
        return s;
    }
    ++st->orient_exact;
    return exact::orient3d(a, b, c, d);
}

static inline int insphere(const double* a, const double* b, const double* c, const double* d,
                           const double* e, dffd_predicate_stats* st) {
    int s = filter::insphere(a, b, c, d, e);
    if (s == 0) s = filter::insphere_dynamic(a, b, c, d, e);
    if (s != 0) {
        ++st->insphere_filter;
        return s;
    }
    ++st->insphere_exact;  // also counts an exact 0 (cospherical)
    return exact::insphere(a, b, c, d, e);
}

/* insphere_sos for a call whose semi-static filter already failed: the dynamic filter, the exact
 * determinant, the perturbation. */
static inline int insphere_sos_unfiltered(const double* a, const double* b, const double* c,
                                          const double* d, const double* e, uint32_t ia, uint32_t ib,
                                          uint32_t ic, uint32_t id, uint32_t ie, dffd_predicate_stats* st) {
    int s = filter::insphere_dynamic(a, b, c, d, e);
    if (s != 0) {
        ++st->insphere_filter;
        return s;
    }
    s = exact::insphere(a, b, c, d, e);
    if (s != 0) {
        ++st->insphere_exact;
        return s;
    }
    ++st->insphere_perturbed;
    return exact::insphere_perturbed(a, b, c, d, e, ia, ib, ic, id, ie);
}

static inline int insphere_sos(const double* a, const double* b, const double* c,
                               const double* d, const double* e, uint32_t ia, uint32_t ib,
                               uint32_t ic, uint32_t id, uint32_t ie, dffd_predicate_stats* st) {
    const int s = filter::insphere(a, b, c, d, e);
    if (s != 0) {
        ++st->insphere_filter;
        return s;
    }
    return insphere_sos_unfiltered(a, b, c, d, e, ia, ib, ic, id, ie, st);
}

}  // namespace pred
}  // namespace dffd

#endif
