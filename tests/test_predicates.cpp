// Exact predicates: agreement with an independent reference (tests/ref_exact.h), filter soundness,
// symmetries, Simulation of Simplicity and the stage counters. Every random test has a fixed seed;
// a failure prints the seed, the case number and the points as hexadecimal floats.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dffd/predicates.h"
#include "predicates_inline.h"
#include "ref_exact.h"

namespace {

using P3 = std::array<double, 3>;
namespace pr = dffd::pred;

std::string hex(const double* p, int n) {
    std::string s = "(";
    char buf[64];
    for (int i = 0; i < n; ++i) {
        std::snprintf(buf, sizeof buf, "%s%a", i ? ", " : "", p[i]);
        s += buf;
    }
    return s + ")";
}

std::string describe(const std::vector<const double*>& pts, int dim) {
    std::string s;
    for (size_t i = 0; i < pts.size(); ++i) s += (i ? " " : "") + hex(pts[i], dim);
    return s;
}

struct Rng {
    std::mt19937_64 g;
    explicit Rng(uint64_t seed) : g(seed) {}
    double uni(double lo, double hi) {
        return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(g);
    }
    int64_t irange(int64_t lo, int64_t hi) {
        return std::uniform_int_distribution<int64_t>(lo, hi)(g);
    }
    P3 cube(double r) { return {uni(-r, r), uni(-r, r), uni(-r, r)}; }
    // random double with a random exponent over (almost) the whole range, random sign
    double wild() {
        int e = (int)irange(-1074, 1023);
        double m = uni(1.0, 2.0);
        double x = std::ldexp(m, e);
        if (!std::isfinite(x)) x = DBL_MAX;
        if (irange(0, 7) == 0) x = 0.0;
        return irange(0, 1) ? -x : x;
    }
};

int parity(const int* perm, int n) {
    int inv = 0;
    for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) inv += perm[i] > perm[j];
    return (inv & 1) ? -1 : 1;
}

dffd_predicate_stats zero_stats() {
    dffd_predicate_stats s = {0, 0, 0, 0, 0};
    return s;
}

uint64_t total(const dffd_predicate_stats& s) {
    return s.orient_filter + s.orient_exact + s.insphere_filter + s.insphere_exact +
           s.insphere_perturbed;
}

// ---- All implementations of one predicate against the reference --------------------------------
// Each returns the reference sign; any disagreement is a failed CHECK with the points printed.

int check_orient2d(const double* a, const double* b, const double* c, const std::string& tag) {
    const int r = ref::orient2d(a, b, c);
    dffd_predicate_stats st = zero_stats();
    const int got[7] = {pr::orient2d(a, b, c, &st), pr::exact::orient2d(a, b, c),
                        dffd_orient2d(a, b, c, nullptr), pr::exact::testing::orient2d_path(a, b, c, 1),
                        pr::exact::testing::orient2d_path(a, b, c, 2),
                        pr::exact::testing::orient2d_path(a, b, c, 4),
                        pr::exact::testing::orient2d_path(a, b, c, 5)};
    for (int k = 0; k < 7; ++k)
        if (got[k] != r) {
            INFO(tag, " variant ", k, ": ", describe({a, b, c}, 2));
            CHECK(got[k] == r);
        }
    const int f = pr::filter::orient2d(a, b, c);
    if (f != 0 && f != r) {
        INFO(tag, " filter: ", describe({a, b, c}, 2));
        CHECK(f == r);
    }
    return r;
}

int check_orient3d(const double* a, const double* b, const double* c, const double* d,
                   const std::string& tag) {
    const int r = ref::orient3d(a, b, c, d);
    dffd_predicate_stats st = zero_stats();
    const int got[7] = {pr::orient3d(a, b, c, d, &st), pr::exact::orient3d(a, b, c, d),
                        dffd_orient3d(a, b, c, d, nullptr),
                        pr::exact::testing::orient3d_path(a, b, c, d, 1),
                        pr::exact::testing::orient3d_path(a, b, c, d, 2),
                        pr::exact::testing::orient3d_path(a, b, c, d, 4),
                        pr::exact::testing::orient3d_path(a, b, c, d, 5)};
    for (int k = 0; k < 7; ++k)
        if (got[k] != r) {
            INFO(tag, " variant ", k, ": ", describe({a, b, c, d}, 3));
            CHECK(got[k] == r);
        }
    const int f = pr::filter::orient3d(a, b, c, d);
    if (f != 0 && f != r) {
        INFO(tag, " filter: ", describe({a, b, c, d}, 3));
        CHECK(f == r);
    }
    return r;
}

int check_insphere(const double* a, const double* b, const double* c, const double* d,
                   const double* e, const std::string& tag) {
    const int r = ref::insphere(a, b, c, d, e);
    dffd_predicate_stats st = zero_stats();
    const int got[7] = {pr::insphere(a, b, c, d, e, &st), pr::exact::insphere(a, b, c, d, e),
                        dffd_insphere(a, b, c, d, e, nullptr),
                        pr::exact::testing::insphere_path(a, b, c, d, e, 1),
                        pr::exact::testing::insphere_path(a, b, c, d, e, 2),
                        pr::exact::testing::insphere_path(a, b, c, d, e, 4),
                        pr::exact::testing::insphere_path(a, b, c, d, e, 5)};
    for (int k = 0; k < 7; ++k)
        if (got[k] != r) {
            INFO(tag, " variant ", k, ": ", describe({a, b, c, d, e}, 3));
            CHECK(got[k] == r);
        }
    const int f = pr::filter::insphere(a, b, c, d, e);
    if (f != 0 && f != r) {
        INFO(tag, " filter: ", describe({a, b, c, d, e}, 3));
        CHECK(f == r);
    }
    return r;
}

int check_sos(const double* a, const double* b, const double* c, const double* d,
              const double* e, const uint32_t* idx, const std::string& tag) {
    const int r = ref::insphere_sos(a, b, c, d, e, idx);
    dffd_predicate_stats st = zero_stats();
    const int got[3] = {
        pr::insphere_sos(a, b, c, d, e, idx[0], idx[1], idx[2], idx[3], idx[4], &st),
        pr::exact::insphere_sos(a, b, c, d, e, idx[0], idx[1], idx[2], idx[3], idx[4]),
        dffd_insphere_sos(a, b, c, d, e, idx[0], idx[1], idx[2], idx[3], idx[4], nullptr)};
    for (int k = 0; k < 3; ++k)
        if (got[k] != r) {
            INFO(tag, " variant ", k, ": ", describe({a, b, c, d, e}, 3), " idx ", idx[0], " ",
                 idx[1], " ", idx[2], " ", idx[3], " ", idx[4]);
            CHECK(got[k] == r);
        }
    return r;
}

// ---- Exactly degenerate configurations -----------------------------------------------------------

// Integer points on the sphere x^2 + y^2 + z^2 = n (all of them).
std::vector<P3> sphere_points(int n) {
    std::vector<P3> v;
    int r = (int)std::sqrt((double)n) + 1;
    for (int x = -r; x <= r; ++x)
        for (int y = -r; y <= r; ++y)
            for (int z = -r; z <= r; ++z)
                if (x * x + y * y + z * z == n) v.push_back({(double)x, (double)y, (double)z});
    return v;
}

// k distinct random elements of v (k <= v.size()).
std::vector<P3> pick(Rng& rng, const std::vector<P3>& v, int k) {
    std::vector<P3> w = v;
    for (int i = 0; i < k; ++i) std::swap(w[i], w[(size_t)rng.irange(i, (int64_t)w.size() - 1)]);
    w.resize((size_t)k);
    return w;
}

// The 8 corners of the box [x0,x1] x [y0,y1] x [z0,z1]: cospherical by construction.
std::vector<P3> box(double x0, double x1, double y0, double y1, double z0, double z1) {
    std::vector<P3> v;
    for (int i = 0; i < 8; ++i) v.push_back({i & 1 ? x1 : x0, i & 2 ? y1 : y0, i & 4 ? z1 : z0});
    return v;
}

double bump(Rng& rng, double x) {
    return std::nextafter(x, rng.irange(0, 1) ? HUGE_VAL : -HUGE_VAL);
}

}  // namespace

// =================================================================================================

TEST_CASE("reference sanity: conventions on known configurations") {
    const double o[3] = {0, 0, 0}, x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 1};
    const double in[3] = {0.25, 0.25, 0.25}, out[3] = {2, 2, 2}, on[3] = {1, 1, 1};
    CHECK(ref::orient2d(o, x, y) == 1);
    CHECK(ref::orient2d(o, y, x) == -1);
    CHECK(ref::orient3d(o, x, y, z) == 1);  // det of the identity
    CHECK(ref::orient3d(o, y, x, z) == -1);
    CHECK(ref::insphere(o, x, y, z, in) == 1);
    CHECK(ref::insphere(o, x, y, z, out) == -1);
    CHECK(ref::insphere(o, x, y, z, on) == 0);  // (1,1,1) lies on the circumsphere
    CHECK(ref::insphere(o, y, x, z, in) == -1);
    // The big integers themselves: (2^64 + 1)(2^64 - 1) = 2^128 - 1.
    ref::Z a = ref::add(ref::shl(ref::from_u64(1, 1), 64), ref::from_u64(1, 1));
    ref::Z b = ref::sub(ref::shl(ref::from_u64(1, 1), 64), ref::from_u64(1, 1));
    ref::Z p = ref::sub(ref::mul(a, b), ref::shl(ref::from_u64(1, 1), 128));
    CHECK(p.s == -1);
    CHECK(p.d.size() == 1);
    CHECK(p.d[0] == 1);
    // dffd agrees on the same configurations.
    dffd_predicate_stats st = zero_stats();
    CHECK(pr::orient2d(o, x, y, &st) == 1);
    CHECK(pr::orient3d(o, x, y, z, &st) == 1);
    CHECK(pr::insphere(o, x, y, z, in, &st) == 1);
    CHECK(pr::insphere(o, x, y, z, out, &st) == -1);
    CHECK(pr::insphere(o, x, y, z, on, &st) == 0);
}

TEST_CASE("random points agree with the reference") {
    const uint64_t seed = 0x5eed0001;
    CAPTURE(seed);
    Rng rng(seed);
    for (int i = 0; i < 3000; ++i) {
        const std::string tag = "case " + std::to_string(i);
        // scales from tiny to huge, with an offset
        const double s = std::ldexp(1.0, (int)rng.irange(-60, 60));
        P3 off = rng.cube(s * 8);
        P3 p[5];
        for (auto& q : p) {
            q = rng.cube(s);
            for (int k = 0; k < 3; ++k) q[k] += off[k];
        }
        check_orient2d(p[0].data(), p[1].data(), p[2].data(), tag);
        check_orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data(), tag);
        check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), tag);
        uint32_t idx[5] = {(uint32_t)rng.irange(0, 9), (uint32_t)rng.irange(10, 19),
                           (uint32_t)rng.irange(20, 29), (uint32_t)rng.irange(30, 39),
                           (uint32_t)rng.irange(40, 49)};
        std::shuffle(idx, idx + 5, rng.g);
        check_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), idx, tag);
    }
}

TEST_CASE("integer lattices and big integers: every exact path agrees with the reference") {
    const uint64_t seed = 0x5eed0002;
    CAPTURE(seed);
    Rng rng(seed);
    // magnitudes chosen to hit the native (small), int64-difference and general paths
    // (around the native thresholds 2^11 (insphere), 2^20 (orient3d), 2^31 (orient2d) too)
    const int64_t mags[] = {3,          1023,           1024,         2047,
                            30000,      (1 << 19) - 1,  1 << 19,      (1 << 20) - 1,
                            (INT64_C(1) << 30) - 1,     INT64_C(1) << 30,
                            (INT64_C(1) << 31) - 1,     INT64_C(1) << 45,
                            INT64_C(1) << 52};
    const int nm = (int)(sizeof mags / sizeof mags[0]);
    for (int i = 0; i < 5200; ++i) {
        const std::string tag = "case " + std::to_string(i);
        const int64_t m = mags[i % nm];
        P3 p[5];
        const bool extremal = (i / nm) % 2 == 1;  // coordinates near +-m: maximal products
        for (auto& q : p)
            for (int k = 0; k < 3; ++k)
                if (extremal) {  // two draws, in this order (the operands of * are unsequenced)
                    const int64_t below_m = m - rng.irange(0, 2);
                    q[k] = (double)(below_m * (rng.irange(0, 1) ? 1 : -1));
                } else {
                    q[k] = (double)rng.irange(-m, m);
                }
        check_orient2d(p[0].data(), p[1].data(), p[2].data(), tag);
        check_orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data(), tag);
        check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), tag);
    }
}

TEST_CASE("extremal integer configurations at the native-path thresholds") {
    // Alternate corners of the cube [-M, M]^3: the differences are (2M, 2M, 0)-like and
    // |orient3d det| = 2 (2M)^3, the largest for differences of that size; likewise for the 2D
    // square and, for insphere, corners plus a point near the center.
    for (int64_t m : {INT64_C(1023), INT64_C(1024), INT64_C(2047), (INT64_C(1) << 19) - 1,
                      INT64_C(1) << 19, (INT64_C(1) << 20) - 1, (INT64_C(1) << 30) - 1,
                      (INT64_C(1) << 31) - 1}) {
        CAPTURE(m);
        const double M = (double)m;
        for (int flip = 0; flip < 8; ++flip) {
            const double sx = flip & 1 ? -M : M, sy = flip & 2 ? -M : M, sz = flip & 4 ? -M : M;
            const double a[3] = {-sx, -sy, -sz}, b[3] = {sx, sy, -sz}, c[3] = {sx, -sy, sz},
                         d[3] = {-sx, sy, sz}, e[3] = {1, -1, 1};
            const std::string tag = "extremal " + std::to_string(m);
            CHECK(check_orient3d(a, b, c, d, tag) != 0);
            CHECK(check_orient2d(a, b, c, tag) != 0);
            CHECK(check_insphere(a, b, c, d, e, tag) != 0);
            const double f[3] = {sx, sy, sz};  // a fifth corner: cospherical
            CHECK(check_insphere(a, b, c, d, f, tag) == 0);
        }
    }
}

TEST_CASE("exactly degenerate configurations give 0") {
    const uint64_t seed = 0x5eed0003;
    CAPTURE(seed);
    Rng rng(seed);
    int zeros = 0;
    for (int i = 0; i < 1500; ++i) {
        const std::string tag = "case " + std::to_string(i);
        const double scale = std::ldexp(1.0, (int)rng.irange(-40, 40));
        // coplanar: d = a + s (b - a) + t (c - a), integer a, b, c, s and t multiples of 1/16
        P3 a, b, c, d;
        const int64_t m = (i & 1) ? 1 << 20 : 50;
        for (int k = 0; k < 3; ++k) {
            a[k] = (double)rng.irange(-m, m);
            b[k] = (double)rng.irange(-m, m);
            c[k] = (double)rng.irange(-m, m);
        }
        const double s = (double)rng.irange(-64, 64) / 16, t = (double)rng.irange(-64, 64) / 16;
        for (int k = 0; k < 3; ++k) d[k] = a[k] + s * (b[k] - a[k]) + t * (c[k] - a[k]);
        for (P3* q : {&a, &b, &c, &d})
            for (double& v : *q) v *= scale;
        zeros += check_orient3d(a.data(), b.data(), c.data(), d.data(), tag) == 0;
        CHECK(pr::exact::orient3d(a.data(), b.data(), c.data(), d.data()) == 0);
        // collinear in 2D
        double a2[2] = {a[0], a[1]}, b2[2] = {b[0], b[1]}, c2[2];
        for (int k = 0; k < 2; ++k) c2[k] = a2[k] + s * (b2[k] - a2[k]);
        CHECK(check_orient2d(a2, b2, c2, tag) == 0);
        // lattice plane z = p x + q y + r: five coplanar points, insphere 0 too
        const double pp = (double)rng.irange(-5, 5), qq = (double)rng.irange(-5, 5),
                     rr = (double)rng.irange(-100, 100);
        P3 l[5];
        for (auto& v : l) {
            v[0] = (double)rng.irange(-30, 30);
            v[1] = (double)rng.irange(-30, 30);
            v[2] = pp * v[0] + qq * v[1] + rr;
        }
        CHECK(check_orient3d(l[0].data(), l[1].data(), l[2].data(), l[3].data(), tag) == 0);
        CHECK(check_insphere(l[0].data(), l[1].data(), l[2].data(), l[3].data(), l[4].data(),
                             tag) == 0);
    }
    CHECK(zeros == 1500);
}

TEST_CASE("insphere with coplanar a, b, c, d: the side of their plane, 0 in it or if cocircular") {
    const uint64_t seed = 0x5eed000d;
    CAPTURE(seed);
    Rng rng(seed);
    int zeros = 0;
    for (int i = 0; i < 500; ++i) {
        CAPTURE(i);
        // a, b, c, d on the lattice plane z = p x + q y + r; e above, below and in that plane
        const double pp = (double)rng.irange(-3, 3), qq = (double)rng.irange(-3, 3),
                     rr = (double)rng.irange(-9, 9);
        P3 v[4];
        for (auto& w : v) {
            w[0] = (double)rng.irange(-3, 3);
            w[1] = (double)rng.irange(-3, 3);
            w[2] = pp * w[0] + qq * w[1] + rr;
        }
        const double x = (double)rng.irange(-20, 20), y = (double)rng.irange(-20, 20);
        const double h = (double)rng.irange(1, 9);
        const P3 up = {x, y, pp * x + qq * y + rr + h}, down = {x, y, pp * x + qq * y + rr - h},
                 in = {x, y, pp * x + qq * y + rr};
        const double* q[4] = {v[0].data(), v[1].data(), v[2].data(), v[3].data()};
        const int su = check_insphere(q[0], q[1], q[2], q[3], up.data(), "up");
        const int sd = check_insphere(q[0], q[1], q[2], q[3], down.data(), "down");
        CHECK(check_insphere(q[0], q[1], q[2], q[3], in.data(), "in") == 0);
        CHECK(su == -sd);  // opposite sides of the plane
        zeros += su == 0;  // a, b, c, d cocircular or collinear (or repeated)
    }
    CHECK(zeros > 10);
    CHECK(zeros < 450);
    // a square (cocircular) and a point above it: 0; a kite (not cocircular): nonzero
    const double s0[3] = {0, 0, 0}, s1[3] = {4, 0, 0}, s2[3] = {4, 4, 0}, s3[3] = {0, 4, 0},
                 k3[3] = {0, 5, 0}, top[3] = {1, 2, 7}, bottom[3] = {1, 2, -7};
    dffd_predicate_stats st = zero_stats();
    CHECK(pr::insphere(s0, s1, s2, s3, top, &st) == 0);
    CHECK(pr::insphere(s0, s1, s2, k3, top, &st) != 0);
    CHECK(pr::insphere(s0, s1, s2, k3, bottom, &st) == -pr::insphere(s0, s1, s2, k3, top, &st));
}

TEST_CASE("cospherical configurations: integer spheres and boxes") {
    const uint64_t seed = 0x5eed0004;
    CAPTURE(seed);
    Rng rng(seed);
    std::vector<std::vector<P3>> spheres;
    for (int n : {9, 49, 81, 50, 101, 169, 225, 341}) spheres.push_back(sphere_points(n));
    for (size_t si = 0; si < spheres.size(); ++si) REQUIRE(spheres[si].size() >= 8);
    for (int i = 0; i < 2000; ++i) {
        const std::string tag = "case " + std::to_string(i);
        std::vector<P3> p;
        if (i % 3 == 2) {
            double x0 = (double)rng.irange(-100, 100), y0 = (double)rng.irange(-100, 100),
                   z0 = (double)rng.irange(-100, 100);
            // One draw per initialiser: the order of a call's arguments is unspecified.
            const double dx = (double)rng.irange(1, 50), dy = (double)rng.irange(1, 50),
                         dz = (double)rng.irange(1, 50);
            p = pick(rng, box(x0, x0 + dx, y0, y0 + dy, z0, z0 + dz), 5);
        } else {
            p = pick(rng, spheres[(size_t)i % spheres.size()], 5);
            const double cx = (double)rng.irange(-1000, 1000), cy = (double)rng.irange(-1000, 1000),
                         cz = (double)rng.irange(-1000, 1000);
            for (auto& q : p) {
                q[0] += cx;
                q[1] += cy;
                q[2] += cz;
            }
        }
        const double scale = std::ldexp(1.0, (int)rng.irange(-300, 300));
        for (auto& q : p)
            for (double& v : q) v *= scale;
        CHECK(check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(),
                             tag) == 0);
        uint32_t idx[5] = {0, 1, 2, 3, 4};
        std::shuffle(idx, idx + 5, rng.g);
        check_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), idx, tag);
    }
}

TEST_CASE("near-degenerate configurations (1 ulp away, scales 1e-9 and 1e9)") {
    const uint64_t seed = 0x5eed0005;
    CAPTURE(seed);
    Rng rng(seed);
    const auto sph = sphere_points(81);
    int nonzero = 0, cases = 0;
    for (int i = 0; i < 2000; ++i) {
        const std::string tag = "case " + std::to_string(i);
        // coplanar / cospherical, then scaled by 1e-9, 1 or 1e9 (rounding) and bumped by 1 ulp
        P3 a, b, c, d;
        for (int k = 0; k < 3; ++k) {
            a[k] = (double)rng.irange(-1000, 1000);
            b[k] = (double)rng.irange(-1000, 1000);
            c[k] = (double)rng.irange(-1000, 1000);
        }
        const double s = (double)rng.irange(-16, 16) / 8, t = (double)rng.irange(-16, 16) / 8;
        for (int k = 0; k < 3; ++k) d[k] = a[k] + s * (b[k] - a[k]) + t * (c[k] - a[k]);
        std::vector<P3> p = pick(rng, sph, 5);
        const double scales[3] = {1e-9, 1.0, 1e9};
        const double sc = scales[i % 3];
        for (P3* q : {&a, &b, &c, &d})
            for (double& v : *q) v *= sc;
        for (auto& q : p)
            for (double& v : q) v = v * sc + 0.5 * sc;
        const int k = (int)rng.irange(0, 2);
        if (i & 1) d[(size_t)k] = bump(rng, d[(size_t)k]);
        else a[(size_t)k] = bump(rng, a[(size_t)k]);
        const size_t pj = (size_t)rng.irange(0, 4);
        p[pj][(size_t)k] = bump(rng, p[pj][(size_t)k]);
        const double a2[2] = {a[0], a[1]}, b2[2] = {b[0], b[1]};
        double c2[2] = {a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])};
        c2[i & 1] = bump(rng, c2[i & 1]);
        nonzero += check_orient3d(a.data(), b.data(), c.data(), d.data(), tag) != 0;
        check_orient2d(a2, b2, c2, tag);
        nonzero += check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(),
                                  p[4].data(), tag) != 0;
        uint32_t idx[5] = {5, 1, 4, 2, 3};
        check_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), idx, tag);
        cases += 2;
    }
    CHECK(nonzero > cases / 2);  // the bumps mostly break the ties
}

TEST_CASE("extreme exponents: 1e-300 with 1e300, subnormals, near DBL_MAX") {
    const uint64_t seed = 0x5eed0006;
    CAPTURE(seed);
    Rng rng(seed);
    // fully random exponents
    for (int i = 0; i < 150; ++i) {
        const std::string tag = "wild " + std::to_string(i);
        P3 p[5];
        for (auto& q : p)
            for (double& v : q) v = rng.wild();
        check_orient2d(p[0].data(), p[1].data(), p[2].data(), tag);
        check_orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data(), tag);
        check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), tag);
    }
    // boxes whose sides span the exponent range: cospherical, faces coplanar, bumped ties
    const double xs[] = {1e300, -3e299, 1.5e-300, DBL_MAX / 4, 5e-324, 2.5e-320, 1.0, -7.0e-310};
    for (int i = 0; i < 150; ++i) {
        const std::string tag = "box " + std::to_string(i);
        double v[6];
        for (double& w : v) {
            const double x = xs[rng.irange(0, 7)];
            w = rng.irange(0, 1) ? x : -x;
        }
        if (v[0] == v[1] || v[2] == v[3] || v[4] == v[5]) continue;
        std::vector<P3> c = box(v[0], v[1], v[2], v[3], v[4], v[5]);
        std::vector<P3> p = pick(rng, c, 5);
        CHECK(check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(),
                             tag) == 0);
        uint32_t idx[5] = {9, 3, 7, 1, 5};
        check_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), idx, tag);
        // a face (x = v[0]) and a diagonal rectangle are coplanar
        CHECK(check_orient3d(c[0].data(), c[2].data(), c[4].data(), c[6].data(), tag) == 0);
        CHECK(check_orient3d(c[0].data(), c[3].data(), c[4].data(), c[7].data(), tag) == 0);
        check_orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data(), tag);
        // bump one coordinate by one ulp
        const size_t j = (size_t)rng.irange(0, 4), k = (size_t)rng.irange(0, 2);
        p[j][k] = bump(rng, p[j][k]);
        check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), tag);
        check_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), idx, tag);
        P3 f = c[6];
        f[1] = bump(rng, f[1]);
        CHECK(check_orient3d(c[0].data(), c[2].data(), c[4].data(), f.data(), tag) == 0);
        f = c[6];
        f[0] = bump(rng, f[0]);
        CHECK(check_orient3d(c[0].data(), c[2].data(), c[4].data(), f.data(), tag) != 0);
    }
    // collinear with mixed exponents, in 2D
    for (int i = 0; i < 100; ++i) {
        const std::string tag = "line " + std::to_string(i);
        const double X = xs[rng.irange(0, 7)] / 8, Y = xs[rng.irange(0, 7)] / 8;
        const double a[2] = {0, 0}, b[2] = {X, Y}, c[2] = {4 * X, 4 * Y};
        CHECK(check_orient2d(a, b, c, tag) == 0);
        if (X == 0 || Y == 0) continue;  // 5e-324 / 8 underflows to 0
        double d[2] = {4 * X, std::nextafter(4 * Y, HUGE_VAL)};
        CHECK(check_orient2d(a, b, d, tag) != 0);
    }
    // the subnormal range and its boundary with the normal range: k 2^-1074, k < 2^53
    for (int i = 0; i < 600; ++i) {
        const std::string tag = "subnormal " + std::to_string(i);
        const int bits = (int)rng.irange(1, 53);
        P3 p[5];
        for (auto& q : p)
            for (double& v : q)
                v = std::ldexp((double)rng.irange(-(INT64_C(1) << bits) + 1, (INT64_C(1) << bits) - 1),
                               -1074);
        if (i % 3 == 0) {  // exactly coplanar / on a lattice plane, then maybe one ulp off
            for (int k = 0; k < 3; ++k) p[3][k] = p[0][k] + (p[1][k] - p[0][k]) + (p[2][k] - p[0][k]);
            if (i % 2) p[3][2] = bump(rng, p[3][2]);
        }
        check_orient2d(p[0].data(), p[1].data(), p[2].data(), tag);
        check_orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data(), tag);
        check_insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), tag);
        uint32_t idx[5] = {4, 0, 3, 1, 2};
        check_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), idx, tag);
    }
    // near DBL_MAX: the differences overflow in floating point
    const double M = DBL_MAX;
    const double a[3] = {M, -M, M}, b[3] = {-M, M, M}, c[3] = {M, M, -M}, d[3] = {-M, -M, -M},
                 e[3] = {M / 2, M / 3, -M / 5};
    check_orient3d(a, b, c, d, "max");
    check_insphere(a, b, c, d, e, "max");
    const double a2[2] = {M, -M}, b2[2] = {-M, M}, c2[2] = {M, M};
    check_orient2d(a2, b2, c2, "max");
}

TEST_CASE("filter soundness: millions of near-degenerate certified cases, zero disagreements") {
    const uint64_t seed = 0x5eed0007;
    CAPTURE(seed);
    Rng rng(seed);
    auto jiggle = [&](double& x, int maxbits) {
        const int m = (int)rng.irange(0, maxbits);
        const int64_t j = rng.irange(-(INT64_C(1) << m), INT64_C(1) << m);
        const double ulp = std::nextafter(std::fabs(x), HUGE_VAL) - std::fabs(x);
        x += (double)j * ulp;
    };
    long certified[3] = {0, 0, 0}, uncertain[3] = {0, 0, 0}, wrong[3] = {0, 0, 0};
    std::string first_wrong;
    // orient3d: nearly coplanar quadruples at random scales and offsets
    for (long i = 0; i < 1500000; ++i) {
        const bool edge = i % 16 == 0;  // scales around the guard bounds
        const int ex = edge ? (int)rng.irange(-335, 335) : (int)rng.irange(-40, 40);
        const double s = std::ldexp(1.0, ex);
        const double o = s * std::ldexp(1.0, (int)rng.irange(0, 30));
        P3 off = rng.cube(o);
        P3 p[4];
        for (int k = 0; k < 3; ++k) {
            p[k] = rng.cube(s);
            for (int j = 0; j < 3; ++j) p[k][j] += off[j];
        }
        const double u = rng.uni(-2, 2), v = rng.uni(-2, 2);
        for (int j = 0; j < 3; ++j) p[3][j] = p[0][j] + u * (p[1][j] - p[0][j]) + v * (p[2][j] - p[0][j]);
        jiggle(p[3][(size_t)rng.irange(0, 2)], 26);
        std::shuffle(p, p + 4, rng.g);
        const int f = pr::filter::orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data());
        if (f == 0) {
            ++uncertain[0];
            continue;
        }
        ++certified[0];
        if (f != pr::exact::orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data())) {
            if (!wrong[0]++) first_wrong = "orient3d " + describe({p[0].data(), p[1].data(), p[2].data(), p[3].data()}, 3);
        }
    }
    // insphere: nearly cospherical 5-tuples
    for (long i = 0; i < 700000; ++i) {
        const bool edge = i % 16 == 0;
        const int ex = edge ? (int)rng.irange(-200, 200) : (int)rng.irange(-40, 40);
        const double s = std::ldexp(1.0, ex);
        P3 cen = rng.cube(s * std::ldexp(1.0, (int)rng.irange(0, 20)));
        const double rad = s * rng.uni(0.5, 2);
        P3 p[5];
        for (auto& q : p) {
            P3 dir = rng.cube(1);
            const double nrm = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
            for (int j = 0; j < 3; ++j) q[j] = cen[j] + rad * (dir[j] / nrm);
        }
        jiggle(p[rng.irange(0, 4)][(size_t)rng.irange(0, 2)], 26);
        const int f = pr::filter::insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data());
        if (f == 0) {
            ++uncertain[1];
            continue;
        }
        ++certified[1];
        if (f != pr::exact::insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data())) {
            if (!wrong[1]++) first_wrong = "insphere " + describe({p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data()}, 3);
        }
    }
    // orient2d: nearly collinear triples
    for (long i = 0; i < 1500000; ++i) {
        const bool edge = i % 16 == 0;
        const int ex = edge ? (int)rng.irange(-500, 500) : (int)rng.irange(-40, 40);
        const double s = std::ldexp(1.0, ex);
        const double o = s * std::ldexp(1.0, (int)rng.irange(0, 30));
        double p[3][2];
        const double ox = rng.uni(-o, o), oy = rng.uni(-o, o);
        for (int k = 0; k < 2; ++k) {
            p[k][0] = ox + rng.uni(-s, s);
            p[k][1] = oy + rng.uni(-s, s);
        }
        const double u = rng.uni(-2, 2);
        for (int j = 0; j < 2; ++j) p[2][j] = p[0][j] + u * (p[1][j] - p[0][j]);
        jiggle(p[2][rng.irange(0, 1)], 18);
        const int sh = (int)rng.irange(0, 2);
        const double* a = p[sh], *b = p[(sh + 1) % 3], *c = p[(sh + 2) % 3];
        const int f = pr::filter::orient2d(a, b, c);
        if (f == 0) {
            ++uncertain[2];
            continue;
        }
        ++certified[2];
        if (f != pr::exact::orient2d(a, b, c)) {
            if (!wrong[2]++) first_wrong = "orient2d " + describe({a, b, c}, 2);
        }
    }
    INFO("first disagreement: ", first_wrong);
    CAPTURE(certified[0]);
    CAPTURE(uncertain[0]);
    CAPTURE(certified[1]);
    CAPTURE(uncertain[1]);
    CAPTURE(certified[2]);
    CAPTURE(uncertain[2]);
    CHECK(wrong[0] == 0);
    CHECK(wrong[1] == 0);
    CHECK(wrong[2] == 0);
    // the cases straddle the filter's threshold: both outcomes are frequent
    for (int k = 0; k < 3; ++k) {
        CHECK(certified[k] > 200000);
        CHECK(uncertain[k] > 50000);
    }
    CHECK(certified[0] + certified[1] + certified[2] > 2000000);
}

TEST_CASE("filter guards: tiny, huge and overflowing extents go to the exact path") {
    // All differences subnormal: a relative bound would be meaningless.
    const double t = 0x1p-1070;
    const double a[3] = {0, 0, 0}, b[3] = {t, 0, 0}, c[3] = {0, t, 0}, d[3] = {0, 0, t},
                 e[3] = {t / 4, t / 4, t / 4};
    CHECK(pr::filter::orient3d(a, b, c, d) == 0);
    CHECK(pr::filter::insphere(a, b, c, d, e) == 0);
    CHECK(pr::filter::orient2d(a, b, c) == 0);
    CHECK(check_orient3d(a, b, c, d, "tiny") == 1);
    CHECK(check_insphere(a, b, c, d, e, "tiny") == 1);
    CHECK(check_orient2d(a, b, c, "tiny") == 1);
    // Products that would underflow: one axis tiny, the others huge.
    const double b2[3] = {0x1p+300, 0, 0}, c2[3] = {0, 0x1p+300, 0}, d2[3] = {0, 0, 0x1p-600};
    CHECK(pr::filter::orient3d(a, b2, c2, d2) == 0);
    CHECK(check_orient3d(a, b2, c2, d2, "mixed") == 1);
    // Overflowing differences.
    const double M = DBL_MAX;
    const double b3[3] = {M, 0, 0}, c3[3] = {0, M, 0}, d3[3] = {0, 0, M}, a3[3] = {-M, -M, -M};
    CHECK(pr::filter::orient3d(a3, b3, c3, d3) == 0);
    CHECK(check_orient3d(a3, b3, c3, d3, "huge") == ref::orient3d(a3, b3, c3, d3));
    // Per-axis scales far apart (products underflow to subnormals or overflow): near-degenerate
    // cases; whatever the filter certifies must be right.
    const uint64_t seed = 0x5eed000c;
    CAPTURE(seed);
    Rng rng(seed);
    long wrong = 0, certified = 0;
    std::string first;
    for (int i = 0; i < 200000; ++i) {
        const double sx = std::ldexp(1.0, (int)rng.irange(-560, 500));
        const double sy = std::ldexp(1.0, (int)rng.irange(-560, 500));
        const double sz = std::ldexp(1.0, (int)rng.irange(-560, 500));
        P3 p[5];
        for (auto& q : p) q = {rng.uni(-1, 1) * sx, rng.uni(-1, 1) * sy, rng.uni(-1, 1) * sz};
        const double u = rng.uni(-1, 1), v = rng.uni(-1, 1);
        for (int j = 0; j < 3; ++j) p[3][j] = p[0][j] + u * (p[1][j] - p[0][j]) + v * (p[2][j] - p[0][j]);
        const double* q[5] = {p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data()};
        int f = pr::filter::orient3d(q[0], q[1], q[2], q[3]);
        if (f != 0) {
            ++certified;
            if (f != pr::exact::orient3d(q[0], q[1], q[2], q[3]) && !wrong++) first = describe({q[0], q[1], q[2], q[3]}, 3);
        }
        const double m2[2] = {p[0][0] + u * (p[1][0] - p[0][0]), p[0][1] + u * (p[1][1] - p[0][1])};
        f = pr::filter::orient2d(q[0], q[1], m2);
        if (f != 0) {
            ++certified;
            if (f != pr::exact::orient2d(q[0], q[1], m2) && !wrong++) first = describe({q[0], q[1], m2}, 2);
        }
        f = pr::filter::insphere(q[0], q[1], q[2], q[3], q[4]);
        if (f != 0) {
            ++certified;
            if (f != pr::exact::insphere(q[0], q[1], q[2], q[3], q[4]) && !wrong++) first = describe({q[0], q[1], q[2], q[3], q[4]}, 3);
        }
    }
    INFO("first disagreement: ", first);
    CAPTURE(certified);
    CHECK(wrong == 0);
    CHECK(certified > 10000);
    // Inside the guard ranges the filter certifies the unit simplex at any scale.
    for (int ex = -300; ex <= 300; ex += 50) {
        const double s = std::ldexp(1.0, ex);
        const double bs[3] = {s, 0, 0}, cs[3] = {0, s, 0}, ds[3] = {0, 0, s};
        CHECK(pr::filter::orient3d(a, bs, cs, ds) == 1);
    }
    for (int ex = -180; ex <= 180; ex += 30) {
        const double s = std::ldexp(1.0, ex);
        const double bs[3] = {s, 0, 0}, cs[3] = {0, s, 0}, ds[3] = {0, 0, s},
                     es[3] = {s / 4, s / 4, s / 4};
        CHECK(pr::filter::insphere(a, bs, cs, ds, es) == 1);
    }
}

TEST_CASE("antisymmetry under permutations, invariance under exact translation and 2^k scaling") {
    const uint64_t seed = 0x5eed0008;
    CAPTURE(seed);
    Rng rng(seed);
    const auto sph = sphere_points(49);
    dffd_predicate_stats st = zero_stats();
    for (int i = 0; i < 300; ++i) {
        CAPTURE(i);
        std::vector<P3> p;
        const int kind = i % 3;  // random, lattice (ties), cospherical (ties)
        if (kind == 0) {
            for (int k = 0; k < 5; ++k) p.push_back(rng.cube(1));
        } else if (kind == 1) {
            for (int k = 0; k < 5; ++k)
                p.push_back({(double)rng.irange(-2, 2), (double)rng.irange(-2, 2),
                             (double)rng.irange(-2, 2)});
        } else {
            p = pick(rng, sph, 5);
        }
        const double* q[5] = {p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data()};
        const uint32_t idx[5] = {17, 3, 42, 8, 25};
        const int o3 = pr::orient3d(q[0], q[1], q[2], q[3], &st);
        const int o2 = pr::orient2d(q[0], q[1], q[2], &st);
        const int is = pr::insphere(q[0], q[1], q[2], q[3], q[4], &st);
        const int so = pr::insphere_sos(q[0], q[1], q[2], q[3], q[4], idx[0], idx[1], idx[2],
                                        idx[3], idx[4], &st);
        int perm[5] = {0, 1, 2, 3, 4};
        do {  // all 120 permutations of the five points
            const int par = parity(perm, 5);
            const double* r[5] = {q[perm[0]], q[perm[1]], q[perm[2]], q[perm[3]], q[perm[4]]};
            const uint32_t ri[5] = {idx[perm[0]], idx[perm[1]], idx[perm[2]], idx[perm[3]],
                                    idx[perm[4]]};
            CHECK(pr::insphere(r[0], r[1], r[2], r[3], r[4], &st) == par * is);
            CHECK(pr::exact::insphere(r[0], r[1], r[2], r[3], r[4]) == par * is);
            CHECK(pr::insphere_sos(r[0], r[1], r[2], r[3], r[4], ri[0], ri[1], ri[2], ri[3], ri[4],
                                   &st) == par * so);
            if (perm[4] == 4) {
                const int par4 = parity(perm, 4);
                CHECK(pr::orient3d(r[0], r[1], r[2], r[3], &st) == par4 * o3);
                CHECK(pr::exact::orient3d(r[0], r[1], r[2], r[3]) == par4 * o3);
            }
            if (perm[3] == 3 && perm[4] == 4)
                CHECK(pr::orient2d(r[0], r[1], r[2], &st) == parity(perm, 3) * o2);
        } while (std::next_permutation(perm, perm + 5));
        // translation by an exactly representable offset and scaling by 2^k
        const double tr[3] = {std::ldexp((double)rng.irange(-1000, 1000), (int)rng.irange(-20, 30)),
                              (double)rng.irange(-1000000, 1000000),
                              std::ldexp(1.0, (int)rng.irange(-10, 20))};
        const int sk = (int)rng.irange(-900, 900);
        std::vector<P3> t = p, s = p;
        for (int k = 0; k < 5; ++k)
            for (int j = 0; j < 3; ++j) {
                s[(size_t)k][(size_t)j] = std::ldexp(p[(size_t)k][(size_t)j], sk);
                if (kind != 0) t[(size_t)k][(size_t)j] += tr[j];  // integers: exact
            }
        for (const auto* w : {&t, &s}) {
            const double* r[5] = {(*w)[0].data(), (*w)[1].data(), (*w)[2].data(), (*w)[3].data(),
                                  (*w)[4].data()};
            CHECK(pr::orient3d(r[0], r[1], r[2], r[3], &st) == o3);
            CHECK(pr::orient2d(r[0], r[1], r[2], &st) == o2);
            CHECK(pr::insphere(r[0], r[1], r[2], r[3], r[4], &st) == is);
            CHECK(pr::insphere_sos(r[0], r[1], r[2], r[3], r[4], idx[0], idx[1], idx[2], idx[3],
                                   idx[4], &st) == so);
        }
        // scaling the integer configurations by the odd integer 2^21 + 1 (and translating by
        // 2^40) moves exact ties from the native path to the int64-difference path; the forced
        // general path must agree as well
        if (kind != 0) {
            for (double tr2 : {0.0, 0x1p40}) {
                std::vector<P3> u = p;
                for (auto& w : u)
                    for (double& v : w) v = v * 2097153.0 + tr2;
                const double* r[5] = {u[0].data(), u[1].data(), u[2].data(), u[3].data(), u[4].data()};
                CHECK(pr::exact::orient3d(r[0], r[1], r[2], r[3]) == o3);
                CHECK(pr::exact::insphere(r[0], r[1], r[2], r[3], r[4]) == is);
                CHECK(pr::exact::testing::orient3d_path(r[0], r[1], r[2], r[3], 2) == o3);
                CHECK(pr::exact::testing::insphere_path(r[0], r[1], r[2], r[3], r[4], 2) == is);
                CHECK(pr::exact::insphere_sos(r[0], r[1], r[2], r[3], r[4], idx[0], idx[1], idx[2],
                                              idx[3], idx[4]) == so);
            }
        }
    }
}

TEST_CASE("Simulation of Simplicity: never 0 unless coplanar, agrees with insphere") {
    const uint64_t seed = 0x5eed0009;
    CAPTURE(seed);
    Rng rng(seed);
    dffd_predicate_stats st = zero_stats();
    int ties = 0, coplanar = 0;
    for (int i = 0; i < 4000; ++i) {
        CAPTURE(i);
        // small lattice: many cospherical and coplanar 5-tuples
        P3 p[5];
        for (auto& q : p)
            for (double& v : q) v = (double)rng.irange(-1, 1);
        bool distinct = true;
        for (int a = 0; a < 5; ++a)
            for (int b = a + 1; b < 5; ++b) distinct &= p[a] != p[b];
        if (!distinct) continue;
        uint32_t idx[5] = {(uint32_t)i, (uint32_t)i + 7, (uint32_t)i + 13, (uint32_t)i + 21,
                           (uint32_t)i + 34};
        std::shuffle(idx, idx + 5, rng.g);
        const double* q[5] = {p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data()};
        const int is = pr::insphere(q[0], q[1], q[2], q[3], q[4], &st);
        const int so = check_sos(q[0], q[1], q[2], q[3], q[4], idx, "lattice " + std::to_string(i));
        bool all_coplanar = true;  // every 4-subset coplanar
        for (int k = 0; k < 5; ++k) {
            const double* o[4];
            int n = 0;
            for (int j = 0; j < 5; ++j)
                if (j != k) o[n++] = q[j];
            all_coplanar &= ref::orient3d(o[0], o[1], o[2], o[3]) == 0;
        }
        if (is != 0) CHECK(so == is);
        if (is == 0) ++ties;
        CHECK((so == 0) == all_coplanar);
        coplanar += all_coplanar;
    }
    CHECK(ties > 300);
    CHECK(coplanar > 30);
}

TEST_CASE("Simulation of Simplicity: the highest-index point is treated as slightly outside") {
    // For five cospherical points whose other four are not coplanar, insphere_sos equals plain
    // insphere with the highest-index point pushed radially outward off the common sphere
    // (exactly: center + (p - center)(1 + 2^-20)), and the opposite of pushing it inward. When
    // that point is the query e: insphere_sos = -orient3d(a, b, c, d), "outside".
    const uint64_t seed = 0x5eed000a;
    CAPTURE(seed);
    Rng rng(seed);
    dffd_predicate_stats st = zero_stats();
    std::vector<std::vector<P3>> spheres;
    for (int n : {9, 50, 81, 101, 169}) spheres.push_back(sphere_points(n));
    int checked = 0;
    for (int i = 0; i < 3000; ++i) {
        CAPTURE(i);
        const P3 cen = {(double)rng.irange(-1000, 1000), (double)rng.irange(-1000, 1000),
                        (double)rng.irange(-1000, 1000)};
        std::vector<P3> p = pick(rng, spheres[(size_t)i % spheres.size()], 5);
        std::vector<P3> pw = p;
        for (auto& q : pw)
            for (int j = 0; j < 3; ++j) q[(size_t)j] += cen[(size_t)j];
        uint32_t idx[5] = {11, 22, 33, 44, 55};
        std::shuffle(idx, idx + 5, rng.g);
        const int top = (int)(std::max_element(idx, idx + 5) - idx);
        const double* q[5] = {pw[0].data(), pw[1].data(), pw[2].data(), pw[3].data(), pw[4].data()};
        const double* o[4];
        int n = 0;
        for (int j = 0; j < 5; ++j)
            if (j != top) o[n++] = q[j];
        if (ref::orient3d(o[0], o[1], o[2], o[3]) == 0) continue;  // rule falls to the next index
        REQUIRE(pr::insphere(q[0], q[1], q[2], q[3], q[4], &st) == 0);
        const int so = pr::insphere_sos(q[0], q[1], q[2], q[3], q[4], idx[0], idx[1], idx[2], idx[3],
                                        idx[4], &st);
        P3 out = pw[(size_t)top], in = pw[(size_t)top];
        for (int j = 0; j < 3; ++j) {
            out[(size_t)j] = cen[(size_t)j] + p[(size_t)top][(size_t)j] * (1 + 0x1p-20);
            in[(size_t)j] = cen[(size_t)j] + p[(size_t)top][(size_t)j] * (1 - 0x1p-20);
        }
        const double* qo[5] = {q[0], q[1], q[2], q[3], q[4]};
        const double* qi[5] = {q[0], q[1], q[2], q[3], q[4]};
        qo[top] = out.data();
        qi[top] = in.data();
        const int so_out = ref::insphere(qo[0], qo[1], qo[2], qo[3], qo[4]);
        const int so_in = ref::insphere(qi[0], qi[1], qi[2], qi[3], qi[4]);
        REQUIRE(so_out != 0);
        CHECK(so == so_out);
        CHECK(so == -so_in);
        if (top == 4) CHECK(so == -pr::orient3d(q[0], q[1], q[2], q[3], &st));
        ++checked;
    }
    CHECK(checked > 1000);
    // The query point as the last (highest-index) point, on the sphere through a unit-cube
    // tetrahedron: outside, whatever the orientation of the tetrahedron.
    const double a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0}, d[3] = {0, 0, 1},
                 e[3] = {1, 1, 1};
    CHECK(pr::insphere_sos(a, b, c, d, e, 0, 1, 2, 3, 4, &st) == -1);  // orient3d(a,b,c,d) > 0
    CHECK(pr::insphere_sos(b, a, c, d, e, 1, 0, 2, 3, 4, &st) == 1);   // orient3d < 0: flipped
}

TEST_CASE("counters: one per call, filter on generic input, exact on ties, perturbed on SoS") {
    dffd_predicate_stats st = zero_stats();
    const double a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0}, d[3] = {0, 0, 1};
    const double in[3] = {0.25, 0.25, 0.3}, on[3] = {1, 1, 1}, flat[3] = {1, 1, 0};
    CHECK(pr::orient3d(a, b, c, d, &st) == 1);
    CHECK(st.orient_filter == 1);
    CHECK(total(st) == 1);
    CHECK(pr::orient2d(a, b, c, &st) == 1);
    CHECK(st.orient_filter == 2);
    CHECK(pr::orient3d(a, b, c, flat, &st) == 0);  // coplanar tie
    CHECK(st.orient_exact == 1);
    CHECK(pr::orient2d(a, b, on, &st) == 1);
    const double col[2] = {2, 0};
    CHECK(pr::orient2d(a, b, col, &st) == 0);
    CHECK(st.orient_exact == 2);
    CHECK(total(st) == 5);
    CHECK(pr::insphere(a, b, c, d, in, &st) == 1);
    CHECK(st.insphere_filter == 1);
    CHECK(pr::insphere(a, b, c, d, on, &st) == 0);  // cospherical: counted as exact
    CHECK(st.insphere_exact == 1);
    CHECK(pr::insphere_sos(a, b, c, d, in, 0, 1, 2, 3, 4, &st) == 1);
    CHECK(st.insphere_filter == 2);
    CHECK(pr::insphere_sos(a, b, c, d, on, 0, 1, 2, 3, 4, &st) == -1);
    CHECK(st.insphere_perturbed == 1);
    // one ulp off the sphere: the filter cannot decide, the exact determinant is nonzero
    const double near[3] = {1, 1, std::nextafter(1.0, 2.0)};
    CHECK(pr::filter::insphere(a, b, c, d, near) == 0);
    CHECK(pr::insphere_sos(a, b, c, d, near, 0, 1, 2, 3, 4, &st) == -1);
    CHECK(st.insphere_exact == 2);
    CHECK(st.insphere_perturbed == 1);
    CHECK(total(st) == 10);
    CHECK(st.orient_filter + st.orient_exact == 5);  // SoS does not count its orient3d calls
    // the public API counts the same way and accepts NULL
    dffd_predicate_stats ps = zero_stats();
    CHECK(dffd_insphere_sos(a, b, c, d, on, 0, 1, 2, 3, 4, &ps) == -1);
    CHECK(dffd_orient3d(a, b, c, d, &ps) == 1);
    CHECK(dffd_insphere(a, b, c, d, on, &ps) == 0);
    CHECK(dffd_orient2d(a, b, col, &ps) == 0);
    CHECK(ps.insphere_perturbed == 1);
    CHECK(ps.orient_filter == 1);
    CHECK(ps.insphere_exact == 1);
    CHECK(ps.orient_exact == 1);
    CHECK(total(ps) == 4);
    CHECK(dffd_insphere_sos(a, b, c, d, on, 0, 1, 2, 3, 4, nullptr) == -1);
    // every call increments exactly one counter, over a mixed random batch
    const uint64_t seed = 0x5eed000b;
    CAPTURE(seed);
    Rng rng(seed);
    dffd_predicate_stats bs = zero_stats();
    for (int i = 0; i < 2000; ++i) {
        P3 p[5];
        for (auto& q : p)
            for (double& v : q) v = (i & 1) ? (double)rng.irange(-1, 1) : rng.uni(-1, 1);
        if (i % 3 == 1) p[4][2] = bump(rng, p[4][2]);  // lattice ties broken by one ulp
        const uint64_t before = total(bs);
        switch (i % 4) {
            case 0: pr::orient3d(p[0].data(), p[1].data(), p[2].data(), p[3].data(), &bs); break;
            case 1: pr::orient2d(p[0].data(), p[1].data(), p[2].data(), &bs); break;
            case 2: pr::insphere(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), &bs); break;
            default:
                pr::insphere_sos(p[0].data(), p[1].data(), p[2].data(), p[3].data(), p[4].data(), 1,
                                 2, 3, 4, 5, &bs);
        }
        CHECK(total(bs) == before + 1);
    }
    CHECK(bs.orient_exact > 0);
    CHECK(bs.orient_filter > 0);
    CHECK(bs.insphere_filter > 0);
    CHECK(bs.insphere_exact > 0);
    CHECK(bs.insphere_perturbed > 0);
}
