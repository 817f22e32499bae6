// libFuzzer target: the geometric core on small point sets: dffd_delaunay_build, dffd_sibson_build
// and queries, dffd_freeze. The oracle (issue 14) fails on a false failure: for finite input a
// call must succeed unless the input is degenerate in a way this harness checks on its own, and
// on DFFD_OK the results must be valid (a checked triangulation; Sibson coordinates that are
// finite, >= 0, sum to 1 and reproduce the query; a binding that checks out and round-trips).
//
// Statuses allowed, each checked independently of the call:
//   - DFFD_ERR_INVALID_ARGUMENT: exactly when a coordinate is not finite.
//   - DFFD_ERR_CAPACITY: never (the limits are sized for the worst case of n points:
//     n^2 / 2 + 4 n + 64 tetrahedron slots, the cavity as large, every site a neighbour).
//   - DFFD_ERR_DEGENERATE: the points have no 4 affinely independent ones (tests/ref_exact.h's
//     orient2d / orient3d, which share no code with src/); freeze with the corners: the model and
//     controls all at one point, or a box whose rounded corners do not enclose them strictly.
//   - DFFD_ERR_OUTSIDE (a Sibson query, freeze without the corners): exactly when the query is
//     not strictly inside the hull of the sites (dffd_orient3d against the hull facets of the
//     checked triangulation) and is not one of the sites; freeze names the first such vertex.
//   - DFFD_ERR_NUMERIC: only where the documentation allows it (README's exit codes, sibson.h):
//     coordinates or spacings outside [2^-212, 2^212] (about 1e-64 to 1e64), or an estimated
//     relative error of the volumes above 1e-9: eps (M + L) / h (L / d)^2, M the largest
//     coordinate, L the sites' extent, h the least distance between two distinct sites, d the
//     query's distance to the hull boundary (a query a rounding error inside the hull, sites a
//     few ulps apart). Delaunay builds never (they are exact for any finite input).
// And every Sibson query gives the same answer, bit for bit, with the cached circumspheres off
// (dffd_sibson_use_sphere_cache(s, 0): every in-sphere decision by the predicates).
//
// Input layout:
//   byte 0   mode. bit 0: points as doubles (24 bytes a point), else as int16 (6 bytes a point:
//            a grid, so coplanar, cospherical and repeated points are common); bit 1: freeze
//            without the corners; bits 2-4: the number of model vertices minus 1 (1 to 8);
//            bit 5, doubles only: the bytes' sign and mantissa with the exponent brought into
//            [2^-8, 2^8) (points in general position, decided by the predicates' filters),
//            else raw doubles as they come (NaN, infinities, subnormals, huge values: mostly
//            exponent spans that only the slow exact arithmetic decides).
//   byte 1   int16 points: the scale 2^e, from the byte b as int8: e = b for |b| <= 96, beyond
//            that in steps of 28 (to 2^964 and 2^-992). Most inputs keep the predicates'
//            floating-point filters working; at the extreme scales, whose products underflow or
//            overflow, every predicate is exact (and a build ten times slower).
//   byte 2   int16 points: an offset added to every coordinate before scaling, b 2^20 (int8):
//            a cluster far from the origin, relative to its size.
//   then the points (at most kMaxPoints). The first ones are the model, the rest the controls
//   (the Sibson sites).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/delaunay.h"
#include "dffd/dffd.h"
#include "dffd/sibson.h"
#include "fuzz_binding_check.h"
#include "fuzz_check.h"
#include "ref_delaunay.h"
#include "ref_exact.h"

namespace {

// Enough for cavities of dozens of tetrahedra and the capacity retries; more points only slow
// each run down.
constexpr uint32_t kMaxPoints = 128;
// The brute-force empty-sphere check costs O(tets x points): only below this many points.
constexpr uint32_t kBruteForcePoints = 24;
std::vector<double> decode(const uint8_t* data, size_t size) {
    std::vector<double> xyz;
    if (size < 3) return xyz;
    if (data[0] & 1u) {
        const size_t n = std::min<size_t>((size - 3) / 24, kMaxPoints);
        xyz.resize(3 * n);
        if (n) std::memcpy(xyz.data(), data + 3, 24 * n);
        if (data[0] & 32u) {
            for (double& x : xyz) {
                uint64_t u;
                std::memcpy(&u, &x, 8);
                const uint64_t exponent = 1023 - 8 + ((u >> 52) & 15u);
                u = (u & 0x800fffffffffffffull) | (exponent << 52);
                std::memcpy(&x, &u, 8);
            }
        }
        return xyz;
    }
    const int b = (int8_t)data[1], mag = b < 0 ? -b : b;
    const int e = mag <= 96 ? b : (b < 0 ? -1 : 1) * (96 + 28 * (mag - 96));
    const double offset = (double)(int8_t)data[2] * 1048576.0;
    const size_t n = std::min<size_t>((size - 3) / 6, kMaxPoints);
    xyz.resize(3 * n);
    for (size_t i = 0; i < 3 * n; ++i) {
        const int16_t v = (int16_t)(uint16_t)(data[3 + 2 * i] | (data[4 + 2 * i] << 8));
        xyz[i] = std::ldexp((double)v + offset, e);
    }
    return xyz;
}

bool all_finite(const double* x, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(x[i])) return false;
    return true;
}

// ---------------------------------------------------------------------------------------------
// The independent checks.

// Limits no valid input can exceed: a triangulation of n points has at most (n^2 - 3n - 2) / 2
// finite tetrahedra and 2n - 4 hull facets, and slots are reused.
dffd_delaunay_limits worst_case_limits(uint32_t n) {
    dffd_delaunay_limits l;
    l.max_points = n ? n : 1;
    l.max_tets = n * n / 2 + 4 * n + 64;
    l.max_cavity = l.max_tets;
    return l;
}

bool same_point(const double* a, const double* b) { return a[0] == b[0] && a[1] == b[1] && a[2] == b[2]; }

// Three points collinear: every projection's orient2d is 0 (the cross product vanishes).
bool collinear_ref(const double* a, const double* b, const double* c) {
    for (int k = 0; k < 3; ++k) {
        const int i = k, j = (k + 1) % 3;
        const double pa[2] = {a[i], a[j]}, pb[2] = {b[i], b[j]}, pc[2] = {c[i], c[j]};
        if (ref::orient2d(pa, pb, pc) != 0) return false;
    }
    return true;
}

// Some 4 of the n points are affinely independent (ref_exact.h's exact predicates).
bool affinely_independent_ref(const double* p, uint32_t n) {
    uint32_t i1 = 1;
    while (i1 < n && same_point(p, p + 3 * (size_t)i1)) ++i1;
    if (i1 >= n) return false;
    uint32_t i2 = i1 + 1;
    while (i2 < n && collinear_ref(p, p + 3 * (size_t)i1, p + 3 * (size_t)i2)) ++i2;
    if (i2 >= n) return false;
    for (uint32_t i3 = i2 + 1; i3 < n; ++i3)
        if (ref::orient3d(p, p + 3 * (size_t)i1, p + 3 * (size_t)i2, p + 3 * (size_t)i3) != 0) return true;
    return false;
}

// The documented range: every nonzero coordinate and spacing within [2^-212, 2^212].
bool magnitude_ok(double x) { return x == 0.0 || (std::fabs(x) >= 0x1p-212 && std::fabs(x) <= 0x1p+212); }

// The conditioning of a set of sites: M the largest |coordinate|, L the extent (largest span of
// an axis), h the least max-norm distance between two distinct sites; in_range when all of
// those and every coordinate are in the documented range.
struct Conditioning {
    double M = 0, L = 0, h = INFINITY;
    bool in_range = true;
};

Conditioning conditioning(const double* p, uint32_t n) {
    Conditioning c;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double x = p[3 * (size_t)i + k];
            c.M = std::max(c.M, std::fabs(x));
            lo[k] = std::min(lo[k], x);
            hi[k] = std::max(hi[k], x);
            c.in_range = c.in_range && magnitude_ok(x);
        }
    for (int k = 0; k < 3 && n; ++k) c.L = std::max(c.L, hi[k] - lo[k]);
    for (uint32_t i = 0; i < n; ++i)
        for (uint32_t j = i + 1; j < n; ++j) {
            double d = 0;
            for (int k = 0; k < 3; ++k) d = std::max(d, std::fabs(p[3 * (size_t)i + k] - p[3 * (size_t)j + k]));
            if (d > 0) c.h = std::min(c.h, d);
        }
    c.in_range = c.in_range && magnitude_ok(c.L) && (c.h == INFINITY || magnitude_ok(c.h));
    return c;
}

// The hull facets of a checked triangulation: for each, the finite tetrahedron and the face on
// the hull; q is strictly inside the hull iff, for every facet, orient3d with q in place of the
// tetrahedron's vertex opposite the facet is > 0.
struct Hull {
    std::vector<const double*> facet;  // 4 points a facet: the tetrahedron's vertices
    std::vector<int> face;             // which of them the facet is opposite
};

Hull hull_of(const dffd_delaunay* dt) {
    Hull h;
    for (uint32_t t = 0; t < dt->slots_used; ++t) {
        if (dffd_delaunay_is_free(dt, t) || dffd_delaunay_is_infinite(dt, t)) continue;
        for (unsigned i = 0; i < 4; ++i) {
            if (!dffd_delaunay_is_infinite(dt, dffd_delaunay_tet_neighbor(dt, t, i) >> 2)) continue;
            for (unsigned k = 0; k < 4; ++k) h.facet.push_back(dffd_delaunay_point(dt, dffd_delaunay_tet_vertex(dt, t, k)));
            h.face.push_back((int)i);
        }
    }
    return h;
}

// Whether q is strictly inside, and its distance to the hull boundary (long double; 0 if not
// strictly inside).
bool strictly_inside(const Hull& h, const double* q, long double* dist) {
    long double best = INFINITY;
    for (size_t f = 0; f < h.face.size(); ++f) {
        const double* v[4] = {h.facet[4 * f], h.facet[4 * f + 1], h.facet[4 * f + 2], h.facet[4 * f + 3]};
        v[h.face[f]] = q;
        if (dffd_orient3d(v[0], v[1], v[2], v[3], nullptr) <= 0) {
            *dist = 0;
            return false;
        }
        const double* a = nullptr;
        const double* b = nullptr;
        const double* c = nullptr;
        for (int k = 0; k < 4; ++k) {
            if (k == h.face[f]) continue;
            const double* x = h.facet[4 * f + k];
            if (!a) a = x;
            else if (!b) b = x;
            else c = x;
        }
        long double u[3], w[3], r[3];
        for (int k = 0; k < 3; ++k) {
            u[k] = (long double)b[k] - a[k];
            w[k] = (long double)c[k] - a[k];
            r[k] = (long double)q[k] - a[k];
        }
        const long double nrm[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        const long double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        if (len > 0) best = std::min(best, std::fabs(nrm[0] * r[0] + nrm[1] * r[1] + nrm[2] * r[2]) / len);
    }
    *dist = best;
    return true;
}

// A NUMERIC answer for q is allowed: out of the documented range, or an estimated relative error
// of the volumes eps (M + L) / h (L / d)^2 above 1e-9 (see the top of the file).
bool numeric_allowed(const Conditioning& c, const double* q, long double dist) {
    for (int k = 0; k < 3; ++k)
        if (!magnitude_ok(q[k])) return true;
    if (!c.in_range) return true;
    const long double eps = 0x1p-53L;
    const long double M = std::max<long double>(c.M, std::max({std::fabs(q[0]), std::fabs(q[1]), std::fabs(q[2])}));
    const long double amp = dist > 0 ? std::max<long double>(1.0L, ((long double)c.L / dist) * ((long double)c.L / dist))
                                     : INFINITY;
    return eps * (M + c.L) / c.h * amp > 1e-9L;
}

// ---------------------------------------------------------------------------------------------

void delaunay(const std::vector<double>& xyz) {
    const uint32_t n = (uint32_t)(xyz.size() / 3);
    if (n == 0) return;
    const dffd_delaunay_limits l = worst_case_limits(n);
    const size_t bytes = dffd_delaunay_size(&l);
    FUZZ_CHECK(bytes > 0);
    fuzz::Arena a(bytes);
    dffd_delaunay dt;
    FUZZ_CHECK(dffd_delaunay_init(&dt, &a.arena, &l) == DFFD_OK);
    const dffd_status st = dffd_delaunay_build(&dt, xyz.data(), n);
    if (!all_finite(xyz.data(), xyz.size())) {
        FUZZ_CHECK(st == DFFD_ERR_INVALID_ARGUMENT);
        return;
    }
    if (st == DFFD_ERR_DEGENERATE) {
        FUZZ_CHECK(!affinely_independent_ref(xyz.data(), n));
        return;
    }
    FUZZ_CHECK(st == DFFD_OK);  // exact for any finite input: no capacity, no numeric failure
    FUZZ_CHECK(dt.n_vertices + dt.n_duplicates == n);
    const std::string why = ref::check_triangulation(&dt, xyz, n <= kBruteForcePoints, nullptr);
    if (!why.empty()) {
        std::fprintf(stderr, "triangulation: %s\n", why.c_str());
        FUZZ_CHECK(why.empty());
    }
    FUZZ_CHECK(dffd_delaunay_finite_tets(&dt, nullptr, 0) == dt.n_finite_tets);
    // Duplicates keep the lowest index of their set of equal points.
    for (uint32_t v = 0; v < n; ++v) {
        if (!dffd_delaunay_is_duplicate(&dt, v)) continue;
        const uint32_t w = dffd_delaunay_duplicate_of(&dt, v), i = dffd_delaunay_input_index(&dt, v);
        const uint32_t kept = dffd_delaunay_input_index(&dt, w);
        FUZZ_CHECK(w < n && !dffd_delaunay_is_duplicate(&dt, w) && kept < i);
        FUZZ_CHECK(same_point(&xyz[3 * (size_t)kept], &xyz[3 * (size_t)i]));
        for (uint32_t j = 0; j < kept; ++j) FUZZ_CHECK(!same_point(&xyz[3 * (size_t)j], &xyz[3 * (size_t)i]));
    }
}

// What sibson.h promises on DFFD_OK, and linear precision: sum_i w_i (p_i - q) = 0 (Sibson 1981).
// The weights are exact functions of the sites, computed from rounded geometry: circumcentres
// kept in absolute coordinates (error about eps M, M the largest coordinate of any site: a far
// site makes far Voronoi vertices) and the neighbours' positions relative to q (eps r, r the
// farthest neighbour's distance). Against the smallest feature h (the least distance between two
// neighbours or a neighbour and q) that is a relative error of eps (M + r) / h in the geometry,
// and so in the weights. The check allows 1e-6 r + 1e4 eps (M + r) r / h: a gross error where
// the input is well-conditioned, nothing where it is not (three sites a few units in the last
// place apart, or sites from 1e-300 to 1e84).
void check_coordinates(const double* sites, uint32_t m, const double* q, const uint32_t* idx, const double* w,
                       uint32_t count, double volume, uint32_t capacity, double sites_max) {
    FUZZ_CHECK(count >= 1 && count <= capacity);
    FUZZ_CHECK(std::isfinite(volume) && volume >= 0.0);
    double sum = 0.0, d[3] = {0.0, 0.0, 0.0}, r = 0.0;
    const double big = std::max({sites_max, std::fabs(q[0]), std::fabs(q[1]), std::fabs(q[2])});
    for (uint32_t i = 0; i < count; ++i) {
        FUZZ_CHECK(idx[i] < m && (i == 0 || idx[i] > idx[i - 1]));
        FUZZ_CHECK(std::isfinite(w[i]) && w[i] >= 0.0);
        sum += w[i];
        for (int k = 0; k < 3; ++k) {
            const double rel = sites[3 * (size_t)idx[i] + k] - q[k];
            d[k] += w[i] * rel;
            r = std::max(r, std::fabs(rel));
        }
    }
    FUZZ_CHECK(std::fabs(sum - 1.0) <= 1e-9);
    if (volume == 0.0) {  // q on a site
        FUZZ_CHECK(count == 1 && w[0] == 1.0);
        const double* p = sites + 3 * (size_t)idx[0];
        FUZZ_CHECK(p[0] == q[0] && p[1] == q[1] && p[2] == q[2]);
    }
    double h = r;
    for (uint32_t i = 0; i < count; ++i) {
        const double* a = sites + 3 * (size_t)idx[i];
        for (uint32_t j = i; j <= count; ++j) {  // j == count stands for q
            const double* b = j < count ? sites + 3 * (size_t)idx[j] : q;
            const double dist = std::max({std::fabs(a[0] - b[0]), std::fabs(a[1] - b[1]), std::fabs(a[2] - b[2])});
            if (dist > 0.0) h = std::min(h, dist);
        }
    }
    const double eps = std::ldexp(1.0, -53);
    const double tol = 1e-6 * r + 1e4 * eps * (big + r) * (r / h);
    if (std::isfinite(tol) && std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2])) {
        for (int k = 0; k < 3; ++k) {
            if (!(std::fabs(d[k]) <= tol)) {
                std::fprintf(stderr, "linear precision: axis %d, sum w (p - q) = %.17g, r = %.17g, M = %.17g\n", k,
                             d[k], r, big);
                FUZZ_CHECK(std::fabs(d[k]) <= tol);
            }
        }
    }
}

struct Answer {
    dffd_status st = DFFD_ERR_STATE;
    uint32_t count = 0;
    double volume = 0;
    std::vector<uint32_t> idx;
    std::vector<double> w;
};

void query(dffd_sibson* s, const double* q, uint32_t cap, Answer& a) {
    a.idx.assign(cap, 0);
    a.w.assign(cap, 0.0);
    a.count = 12345;
    a.volume = -1.0;
    a.st = dffd_sibson_query(s, q, a.idx.data(), a.w.data(), cap, &a.count, &a.volume);
}

bool same_bits(const Answer& x, const Answer& y) {
    if (x.st != y.st || x.count != y.count || std::memcmp(&x.volume, &y.volume, sizeof x.volume) != 0) return false;
    if (x.st != DFFD_OK) return true;
    return std::memcmp(x.idx.data(), y.idx.data(), 4 * (size_t)x.count) == 0 &&
           std::memcmp(x.w.data(), y.w.data(), 8 * (size_t)x.count) == 0;
}

// The lowest index of a site equal to q, or m.
uint32_t site_at(const double* sites, uint32_t m, const double* q) {
    for (uint32_t i = 0; i < m; ++i)
        if (same_point(sites + 3 * (size_t)i, q)) return i;
    return m;
}

void numeric_report(const char* what, const Conditioning& c, const double* q, long double dist) {
    std::fprintf(stderr,
                 "%s: DFFD_ERR_NUMERIC at q = (%a, %a, %a): M = %g, L = %g, h = %g, distance to the hull %Lg, "
                 "estimate %Lg\n",
                 what, q[0], q[1], q[2], c.M, c.L, c.h, dist,
                 0x1p-53L * ((long double)c.M + c.L) / c.h * ((long double)c.L / dist) * ((long double)c.L / dist));
}

void sibson(const double* sites, uint32_t m, const double* model, uint32_t nm) {
    if (m == 0) return;
    const dffd_delaunay_limits dl = worst_case_limits(m);
    dffd_sibson_limits l;
    l.max_sites = m;
    l.max_tets = dl.max_tets;
    l.max_cavity = dl.max_cavity;
    l.max_neighbors = std::min<uint32_t>(m, 1024);  // every site may be a neighbour
    const size_t bytes = dffd_sibson_size(&l);
    FUZZ_CHECK(bytes > 0);
    fuzz::Arena a(bytes);
    dffd_sibson s;
    FUZZ_CHECK(dffd_sibson_init(&s, &a.arena, &l) == DFFD_OK);
    dffd_status st = dffd_sibson_build(&s, sites, m);
    if (!all_finite(sites, 3 * (size_t)m)) {
        FUZZ_CHECK(st == DFFD_ERR_INVALID_ARGUMENT);
        return;
    }
    const Conditioning cond = conditioning(sites, m);
    if (st == DFFD_ERR_DEGENERATE) {
        FUZZ_CHECK(!affinely_independent_ref(sites, m));
        return;
    }
    if (st == DFFD_ERR_NUMERIC) {  // a circumcentre not finite
        FUZZ_CHECK(!cond.in_range);
        return;
    }
    FUZZ_CHECK(st == DFFD_OK);
    const std::vector<double> sv(sites, sites + 3 * (size_t)m);
    const std::string why = ref::check_triangulation(&s.dt, sv, false, nullptr);
    if (!why.empty()) std::fprintf(stderr, "sites' triangulation: %s\n", why.c_str());
    FUZZ_CHECK(why.empty());
    const Hull hull = hull_of(&s.dt);

    // Queries: the model vertices, a site, midpoints of successive sites, the centroid of the
    // first four sites, a point beyond the first site (usually outside).
    std::vector<double> q(model, model + 3 * (size_t)nm);
    q.insert(q.end(), sites, sites + 3);
    for (uint32_t i = 0; i + 1 < m && i < 8; ++i)
        for (int k = 0; k < 3; ++k) q.push_back(0.5 * sites[3 * i + k] + 0.5 * sites[3 * i + 3 + k]);
    if (m >= 4)
        for (int k = 0; k < 3; ++k)
            q.push_back(0.25 * ((sites[k] + sites[3 + k]) + (sites[6 + k] + sites[9 + k])));
    const size_t last = q.size() - 3;
    for (int k = 0; k < 3; ++k) q.push_back(3.0 * sites[k] - 2.0 * q[last + (size_t)k]);
    double sites_max = 0.0;
    for (size_t i = 0; i < 3 * (size_t)m; ++i) sites_max = std::max(sites_max, std::fabs(sites[i]));
    Answer c, e;
    for (size_t j = 0; j + 3 <= q.size(); j += 3) {
        const double* x = q.data() + j;
        query(&s, x, l.max_neighbors, c);
        // Every in-sphere decision by the predicates: the same answer.
        FUZZ_CHECK(dffd_sibson_use_sphere_cache(&s, 0) == DFFD_OK);
        query(&s, x, l.max_neighbors, e);
        FUZZ_CHECK(dffd_sibson_use_sphere_cache(&s, 1) == DFFD_OK);
        if (!same_bits(c, e))
            std::fprintf(stderr, "cached spheres: %s (%u), predicates alone: %s (%u) at q = (%a, %a, %a)\n",
                         dffd_status_str(c.st), c.count, dffd_status_str(e.st), e.count, x[0], x[1], x[2]);
        FUZZ_CHECK(same_bits(c, e));
        if (!all_finite(x, 3)) {
            FUZZ_CHECK(c.st == DFFD_ERR_INVALID_ARGUMENT);
            continue;
        }
        long double dist = 0;
        const bool inside = strictly_inside(hull, x, &dist);
        const uint32_t on = site_at(sites, m, x);
        if (c.st == DFFD_OK) {
            FUZZ_CHECK(inside || on < m);
            check_coordinates(sites, m, x, c.idx.data(), c.w.data(), c.count, c.volume, l.max_neighbors,
                              sites_max);
            if (on < m) FUZZ_CHECK(c.count == 1 && c.idx[0] == on);
        } else if (c.st == DFFD_ERR_OUTSIDE) {
            FUZZ_CHECK(c.count == 0);
            FUZZ_CHECK(!inside && on == m);
        } else if (c.st == DFFD_ERR_NUMERIC) {
            FUZZ_CHECK(inside && on == m);
            if (!numeric_allowed(cond, x, dist)) {
                numeric_report("sibson", cond, x, dist);
                FUZZ_CHECK(numeric_allowed(cond, x, dist));
            }
        } else {
            std::fprintf(stderr, "sibson query: %s\n", dffd_status_str(c.st));
            FUZZ_CHECK(false);  // capacity cannot happen with these limits
        }
    }
}

void freeze(const double* model, uint32_t nm, const double* controls, uint32_t m, bool corners) {
    dffd_binding_limits bl;
    bl.max_vertices = nm;
    bl.max_controls = m + 8 < 4 ? 4 : m + 8;
    bl.max_triangles = nm >= 3 ? nm - 2 : 0;
    const dffd_delaunay_limits dl = worst_case_limits(m + 8);
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    sl.max_tets = dl.max_tets;
    sl.max_cavity = dl.max_cavity;
    sl.max_neighbors = std::min<uint32_t>(bl.max_controls, 1024);
    bl.max_entries = nm * sl.max_neighbors;
    std::vector<uint32_t> tri;
    for (uint32_t i = 1; i + 1 < nm; ++i) tri.insert(tri.end(), {0u, i, i + 1});
    dffd_freeze_options o;
    dffd_freeze_options_default(&o);
    o.add_corners = corners ? 1 : 0;
    const size_t bb = dffd_binding_size(&bl), sb = dffd_sibson_size(&sl);
    FUZZ_CHECK(bb > 0 && sb > 0);
    fuzz::Arena a(bb + sb + DFFD_ARENA_ALIGN);
    dffd_binding b;
    dffd_sibson s;
    FUZZ_CHECK(dffd_binding_init(&b, &a.arena, &bl) == DFFD_OK);
    FUZZ_CHECK(dffd_sibson_init(&s, &a.arena, &sl) == DFFD_OK);
    dffd_error err;
    const dffd_status st = dffd_freeze(&b, &s, model, nm, tri.empty() ? nullptr : tri.data(),
                                       (uint32_t)(tri.size() / 3), controls, m, &o, &err);
    FUZZ_CHECK(err.status == st);
    const uint32_t bad = (uint32_t)err.index;
    if (!all_finite(model, 3 * (size_t)nm) || !all_finite(controls, 3 * (size_t)m)) {
        FUZZ_CHECK(st == DFFD_ERR_INVALID_ARGUMENT && b.n_vertices == 0);
        return;
    }
    if (st != DFFD_OK) FUZZ_CHECK(b.n_vertices == 0);
    FUZZ_CHECK(st != DFFD_ERR_CAPACITY);

    // The sites the freeze uses, computed here the same way: the controls, then the corners of
    // the box of model and controls scaled about its centre, thin axes widened (dffd.h).
    std::vector<double> sites(controls, controls + 3 * (size_t)m);
    bool enclosed = true;  // every point strictly inside the rounded box
    if (corners) {
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) lo[k] = hi[k] = model[k];
        for (size_t i = 0; i < (size_t)nm + m; ++i) {
            const double* p = i < nm ? model + 3 * i : controls + 3 * (i - nm);
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], p[k]);
                hi[k] = std::max(hi[k], p[k]);
            }
        }
        double c[3], h[3], hmax = 0.0;
        for (int k = 0; k < 3; ++k) {
            c[k] = 0.5 * (lo[k] + hi[k]);
            h[k] = 0.5 * (hi[k] - lo[k]);
            hmax = std::max(hmax, h[k]);
        }
        if (!(hmax > 0.0)) {  // model and controls at one point
            FUZZ_CHECK(st == DFFD_ERR_DEGENERATE);
            return;
        }
        for (int k = 0; k < 3; ++k) {
            if (h[k] < 0.1 * hmax) h[k] = 0.1 * hmax;
            h[k] *= o.box_scale;
        }
        for (uint32_t i = 0; i < 8; ++i) {
            sites.push_back(c[0] + ((i & 1u) ? h[0] : -h[0]));
            sites.push_back(c[1] + ((i & 2u) ? h[1] : -h[1]));
            sites.push_back(c[2] + ((i & 4u) ? h[2] : -h[2]));
        }
        const double* box_lo = &sites[3 * (size_t)m];
        const double* box_hi = &sites[3 * (size_t)m + 21];
        for (int k = 0; k < 3; ++k) enclosed = enclosed && box_lo[k] < lo[k] && hi[k] < box_hi[k];
    }
    const uint32_t ns = (uint32_t)(sites.size() / 3);
    const Conditioning cond = conditioning(sites.data(), ns);
    bool in_range = cond.in_range;  // the corners too (a box beyond DBL_MAX is not finite)
    for (size_t i = 0; i < 3 * (size_t)nm; ++i) in_range = in_range && magnitude_ok(model[i]);
    if (st != DFFD_OK && !in_range) return;  // outside the documented range: any failure
    if (st == DFFD_ERR_INVALID_ARGUMENT) std::fprintf(stderr, "freeze: invalid argument in range\n");
    FUZZ_CHECK(st != DFFD_ERR_INVALID_ARGUMENT);
    if (!affinely_independent_ref(sites.data(), ns)) {
        FUZZ_CHECK(st == DFFD_ERR_DEGENERATE);
        return;
    }
    FUZZ_CHECK(st != DFFD_ERR_DEGENERATE);
    // The first vertex not strictly inside the sites' hull (and not on a site): from a checked
    // triangulation of the sites.
    const dffd_delaunay_limits hl = worst_case_limits(ns);
    fuzz::Arena ha(dffd_delaunay_size(&hl));
    dffd_delaunay dt;
    FUZZ_CHECK(dffd_delaunay_init(&dt, &ha.arena, &hl) == DFFD_OK);
    FUZZ_CHECK(dffd_delaunay_build(&dt, sites.data(), ns) == DFFD_OK);
    FUZZ_CHECK(ref::check_triangulation(&dt, sites, false, nullptr).empty());
    const Hull hull = hull_of(&dt);
    uint32_t first_out = nm;
    std::vector<long double> dist(nm, 0);
    for (uint32_t k = 0; k < nm; ++k) {
        const bool in = strictly_inside(hull, model + 3 * (size_t)k, &dist[k]);
        if (!in && site_at(sites.data(), ns, model + 3 * (size_t)k) == ns && first_out == nm) first_out = k;
    }
    if (corners && enclosed) FUZZ_CHECK(first_out == nm);
    if (st == DFFD_ERR_OUTSIDE) {
        FUZZ_CHECK(bad == first_out);
        return;
    }
    if (st == DFFD_ERR_NUMERIC) {
        FUZZ_CHECK(bad < first_out);
        const double* x = model + 3 * (size_t)bad;
        if (!numeric_allowed(cond, x, dist[bad])) {
            numeric_report("freeze", cond, x, dist[bad]);
            FUZZ_CHECK(numeric_allowed(cond, x, dist[bad]));
        }
        return;
    }
    FUZZ_CHECK(st == DFFD_OK);
    FUZZ_CHECK(first_out == nm);
    FUZZ_CHECK(b.n_vertices == nm && b.n_mesh_controls == m && b.n_controls == m + (corners ? 8 : 0));
    FUZZ_CHECK(std::memcmp(b.rest, model, 3 * sizeof(double) * nm) == 0);
    FUZZ_CHECK(std::memcmp(b.control_rest, controls, 3 * sizeof(double) * m) == 0);
    FUZZ_CHECK(std::memcmp(b.control_rest, sites.data(), 3 * sizeof(double) * ns) == 0);
    fuzz::check_binding(b);
    fuzz::check_round_trip(b);
    // The Sibson object is left built on the binding's control points: a model vertex moved
    // by zero displacements stays where it is.
    std::vector<double> zero(3 * (size_t)b.n_controls, 0.0);
    for (uint32_t k = 0; k < nm; ++k) {
        double out[3];
        FUZZ_CHECK(dffd_deform_point(&s, zero.data(), model + 3 * k, out) == DFFD_OK);
        FUZZ_CHECK(std::memcmp(out, model + 3 * k, sizeof out) == 0);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size < 3) return 0;
    const bool corners = (data[0] & 2u) == 0;
    const std::vector<double> xyz = decode(data, size);
    const uint32_t n = (uint32_t)(xyz.size() / 3);
    delaunay(xyz);
    const uint32_t nm = std::min<uint32_t>(1u + ((data[0] >> 2) & 7u), n);
    if (nm == 0) return 0;
    const double* model = xyz.data();
    const double* controls = xyz.data() + 3 * (size_t)nm;
    sibson(controls, n - nm, model, nm);
    freeze(model, nm, controls, n - nm, corners);
    return 0;
}
