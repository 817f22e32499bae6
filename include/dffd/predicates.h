/* dffd: exact geometric predicates with symbolic perturbation.
 *
 * Each predicate first evaluates a floating-point filter (a semi-static error bound, derived in
 * src/predicates_inline.h; for insphere, where it fails, a second, dynamic one: the bound from
 * the determinant's permanent, which certifies a fifth point next to one of the four); when the
 * filters cannot certify the sign, an exact evaluation decides
 * (the doubles' exact binary values in fixed-capacity integer arithmetic, see src/exact_int.h).
 * Results are exact for every finite input (mixed exponents, subnormals, differences that
 * overflow in floating point): no overflow or underflow can change a sign. The same bits on
 * every supported target (IEEE double evaluation, no FMA contraction). Non-finite inputs give an
 * unspecified sign (but no undefined behaviour). No allocation, no recursion, no global state;
 * a call uses at most about 12 KiB of stack (the exact in-sphere path with extreme exponents).
 *
 * Sign conventions (all values are -1, 0 or +1):
 *   orient2d(a,b,c) = sign det[b-a, c-a] on 2D points: > 0 iff a, b, c turn counterclockwise.
 *   orient3d(a,b,c,d) = sign det[b-a, c-a, d-a]   (rows b-a, c-a, d-a)
 *       > 0: d lies on the side of plane (a,b,c) where the tetrahedron (a,b,c,d) is positively
 *            oriented. A "positively oriented tetrahedron" means orient3d > 0 throughout dffd.
 *            0 iff the four points are coplanar.
 *   insphere(a,b,c,d,e) = -sign det[p_k, |p_k|^2, 1] (5x5, rows k = a..e; equivalently
 *       -sign det[q_k, |q_k|^2] with q_k = p_k - e, k = a..d).
 *       If orient3d(a,b,c,d) > 0: > 0 iff e is strictly inside the sphere through a,b,c,d,
 *       < 0 iff strictly outside; if orient3d(a,b,c,d) < 0 the sign flips.
 *       0 iff the five points lie on a common sphere or a common plane. (When a,b,c,d are
 *       coplanar the value is the side of their plane on which e lies, or 0 if e is in that
 *       plane or a,b,c,d are cocircular or collinear.) Swapping two arguments flips the sign.
 *   insphere_sos(a,...,e, ia,...,ie): Simulation of Simplicity (Edelsbrunner & Muecke, ACM TOG
 *       1990) on the lifting map: the lift of point k becomes |p_k|^2 + eps^(M - idx_k) (eps > 0
 *       infinitesimal, M larger than every index), so the point with the largest index receives
 *       the dominant perturbation. The determinant is linear in the lift column, so:
 *         - when insphere(a,...,e) != 0, insphere_sos returns it unchanged;
 *         - otherwise the sign is decided by the first nonzero cofactor of the lift column in
 *           decreasing index order; the cofactor of point k is (up to its sign (-1)^k) orient3d
 *           of the other four points in their argument order;
 *         - it returns 0 only if all five points are coplanar.
 *       Swapping two points together with their indices flips the sign; the answer does not
 *       depend on the order in which a caller happens to list or insert points, only on the
 *       indices. The indices must be distinct (the caller guarantees it for distinct points).
 *     Geometric meaning. Let k be the point of largest index among the five such that the
 *       other four are not coplanar (usually simply the point of largest index). insphere_sos
 *       answers as if k lay strictly, infinitesimally outside the sphere through the other four: its
 *       power with respect to that sphere is +eps, as if k had been moved radially outward
 *       (tests/test_predicates.cpp checks it against plain insphere with that point pushed
 *       out by a factor 1 + 2^-20 from the sphere's center). In particular, a query point e
 *       whose index exceeds ia, ib, ic, id and which lies exactly on the circumsphere of a
 *       non-degenerate tetrahedron (a,b,c,d) is outside it:
 *       insphere_sos(a,b,c,d,e, ...) = -orient3d(a,b,c,d).
 *
 * Counters: when st is not NULL, every call increments exactly one counter: the stage that
 * decided. orient2d/orient3d: orient_filter or orient_exact. insphere and insphere_sos:
 * insphere_filter (either filter stage), or insphere_exact (exact evaluation; for plain
 * insphere this includes an exact 0), or insphere_perturbed (insphere_sos only: the exact
 * determinant was 0). The orient3d evaluations inside the perturbation are not counted
 * separately.
 */
#ifndef DFFD_PREDICATES_H
#define DFFD_PREDICATES_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dffd_predicate_stats {
    uint64_t orient_filter;      /* orient3d / orient2d decided by the floating-point filter */
    uint64_t orient_exact;       /* ... decided by the exact evaluation */
    uint64_t insphere_filter;    /* insphere decided by the filter */
    uint64_t insphere_exact;     /* ... decided by exact evaluation (nonzero determinant; for
                                    plain insphere also an exact 0) */
    uint64_t insphere_perturbed; /* ... exact determinant was 0: decided by symbolic perturbation */
} dffd_predicate_stats;

int dffd_orient2d(const double a[2], const double b[2], const double c[2], dffd_predicate_stats* st);
int dffd_orient3d(const double a[3], const double b[3], const double c[3], const double d[3],
                  dffd_predicate_stats* st);
int dffd_insphere(const double a[3], const double b[3], const double c[3], const double d[3],
                  const double e[3], dffd_predicate_stats* st);
int dffd_insphere_sos(const double a[3], const double b[3], const double c[3], const double d[3],
                      const double e[3], uint32_t ia, uint32_t ib, uint32_t ic, uint32_t id,
                      uint32_t ie, dffd_predicate_stats* st);

#ifdef __cplusplus
}
#endif

#endif
