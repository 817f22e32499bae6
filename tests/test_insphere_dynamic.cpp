// The in-sphere predicate's second filter stage (src/predicates_inline.h, filter::insphere_dynamic:
// the determinant certified against its permanent) against the independent exact reference
// (tests/ref_exact.h): every sign it certifies must be the exact one. The cases are those it
// exists for, where the semi-static filter fails: a fifth point 1 to 2^40 ulps or 1e-15 to
// 1e-3 (relative) from one of the four, at scales 2^-200 to 2^200 (its guard), offsets far from
// the origin, a fifth point next to the sphere but away from the points (where it must fail and
// leave the decision to the exact path), and rows that underflow. Part of the predicates suite.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>

#include "predicates_inline.h"
#include "ref_exact.h"

namespace {

namespace pr = dffd::pred;

double step_ulps(double x, int64_t k) {
    int64_t i;
    std::memcpy(&i, &x, 8);
    int64_t o = i < 0 ? -(i & INT64_MAX) : i;
    o += k;
    const int64_t j = o < 0 ? ((-o) | INT64_MIN) : o;
    double y;
    std::memcpy(&y, &j, 8);
    return y;
}

struct Gen {
    std::mt19937_64 g;
    explicit Gen(uint64_t seed) : g(seed) {}
    double uni() { return std::uniform_real_distribution<double>(0.0, 1.0)(g); }
    uint32_t below(uint32_t n) { return (uint32_t)(g() % n); }
};

}  // namespace

TEST_CASE("insphere_dynamic: every certified sign is the exact one (near-vertex, near-sphere, extreme scales)") {
    const uint64_t seed = 0x1457;
    CAPTURE(seed);
    Gen r(seed);
    int certified = 0, semistatic = 0, cases = 0, wrong = 0, total_wrong = 0;
    static const int kScales[] = {0, -30, 30, -180, 180, -195, 195, -520, 400};
    for (int it = 0; it < 10000; ++it) {
        const int e = kScales[r.below(9)];
        const double offset = r.below(3) == 0 ? std::ldexp(1e6 * (r.uni() - 0.5), e) : 0.0;
        double p[5][3];
        for (int i = 0; i < 4; ++i)
            for (int k = 0; k < 3; ++k) {
                // sometimes a lattice (exact ties with the sphere), mostly random
                const double v = r.below(4) == 0 ? (double)(int)(4 * r.uni()) : r.uni();
                p[i][k] = offset + std::ldexp(v, e);
            }
        const uint32_t near = r.below(4);
        switch (r.below(4)) {
            case 0: {  // ulps from a vertex, on a random subset of axes
                const int64_t steps = (int64_t)std::ldexp(1.0, (int)r.below(41));
                const uint32_t axes = 1 + r.below(7);
                for (int k = 0; k < 3; ++k)
                    p[4][k] = (axes >> k) & 1u ? step_ulps(p[near][k], r.below(2) ? steps : -steps) : p[near][k];
                break;
            }
            case 1: {  // a relative step from a vertex, along an axis or a random direction
                const double t = std::pow(10.0, -15.0 + 12.0 * r.uni());
                const bool axis = r.below(2) == 0;
                const uint32_t a = r.below(3);
                for (int k = 0; k < 3; ++k) {
                    const double d = axis ? (k == (int)a ? 1.0 : 0.0) : 2.0 * r.uni() - 1.0;
                    p[4][k] = p[near][k] + std::ldexp(t * d, e);
                }
                break;
            }
            case 2: {  // a vertex at the origin and the fifth point a subnormal step from it: a
                       // row whose products underflow
                for (int k = 0; k < 3; ++k) {
                    p[near][k] = 0.0;
                    p[4][k] = (r.below(2) ? 1 : -1) * std::ldexp(r.uni(), -1060);
                }
                break;
            }
            default:  // a random point
                for (int k = 0; k < 3; ++k) p[4][k] = offset + std::ldexp(r.uni(), e);
        }
        ++cases;
        if (pr::filter::insphere(p[0], p[1], p[2], p[3], p[4]) != 0) {
            ++semistatic;
            continue;
        }
        const int s = pr::filter::insphere_dynamic(p[0], p[1], p[2], p[3], p[4]);
        if (s == 0) continue;
        ++certified;
        const int x = ref::insphere(p[0], p[1], p[2], p[3], p[4]);
        if (s != x) {
            ++total_wrong;
            if (wrong++ < 5)
                std::printf("  case %d: dynamic %d, exact %d: %a %a %a | %a %a %a | %a %a %a | %a %a %a | %a %a %a\n",
                            it, s, x, p[0][0], p[0][1], p[0][2], p[1][0], p[1][1], p[1][2], p[2][0], p[2][1],
                            p[2][2], p[3][0], p[3][1], p[3][2], p[4][0], p[4][1], p[4][2]);
        }
        // The predicate as a whole agrees too (and counts the decision as the filter's).
        dffd_predicate_stats st = {0, 0, 0, 0, 0};
        CHECK(pr::insphere(p[0], p[1], p[2], p[3], p[4], &st) == x);
        CHECK(st.insphere_filter == 1);
    }
    MESSAGE(cases << " cases: " << semistatic << " decided by the semi-static filter, " << certified
                  << " of the rest certified by the dynamic stage, " << total_wrong << " wrong");
    CHECK(total_wrong == 0);
    CHECK(certified > 1200);  // it does decide the near-vertex cases
}

TEST_CASE("insphere_dynamic: a point next to the sphere, away from the four, is left to the exact path") {
    // The unit tetrahedron's circumsphere passes through (1, 1, 1): one ulp off it the determinant
    // is of the order of an ulp while its permanent is of order 1.
    const double a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0}, d[3] = {0, 0, 1};
    const double near[3] = {1, 1, std::nextafter(1.0, 2.0)};
    CHECK(pr::filter::insphere(a, b, c, d, near) == 0);
    CHECK(pr::filter::insphere_dynamic(a, b, c, d, near) == 0);
    // One ulp from vertex d, along z: the semi-static filter fails, the dynamic one decides.
    const double by_d[3] = {0, 0, std::nextafter(1.0, 2.0)};
    CHECK(pr::filter::insphere(a, b, c, d, by_d) == 0);
    CHECK(pr::filter::insphere_dynamic(a, b, c, d, by_d) == ref::insphere(a, b, c, d, by_d));
    CHECK(ref::insphere(a, b, c, d, by_d) == -1);
    // Beyond the guard (lifts above 2^378) it declines.
    const double s = 0x1p+200;
    const double A[3] = {0, 0, 0}, B[3] = {s, 0, 0}, C[3] = {0, s, 0}, D[3] = {0, 0, s};
    const double E[3] = {0, 0, std::nextafter(s, INFINITY)};
    CHECK(pr::filter::insphere_dynamic(A, B, C, D, E) == 0);
}
