// The Sibson query's conflict cavity is exact: every in-sphere decision the query makes against a
// circumsphere cached at build (src/sibson.cpp, sphere_cache; src/delaunay.cpp, sphere_decides)
// is certified by a forward error bound, or left to the predicates. Reference: the same object
// with the cache switched off (dffd_sibson_use_sphere_cache, sibson.h), where every decision goes
// through the predicates' own filters and exact arithmetic. Both answers must then be the same
// bits: the cavity is the same set, searched in the same order.
//
// The family: queries 1 to 1000 ulps and 1e-15 to 1e-9 (relative to the sites' spacing) from a
// site, along axes, diagonals and random directions, among box-corner, axis-symmetric,
// cospherical, lattice and random neighbours, at several magnitudes and offsets from the origin;
// then the freeze of models whose vertices sit on or next to the control points. At least 10^6
// queries in a plain build (DFFD_EXACT_QUERIES overrides the count; under the sanitizers the
// default is an eighth). Every query must succeed or be outside the hull in both modes (no
// DFFD_ERR_NUMERIC), with the same status and the same bits. A failure prints the family's seed
// and the query.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/dffd.h"
#include "dffd/sibson.h"
#include "test_util.h"

#if defined(__SANITIZE_ADDRESS__)
#define DFFD_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define DFFD_TEST_SANITIZED 1
#endif
#endif

namespace {

using test_util::Rng;

constexpr uint32_t kMaxSites = 64;

uint64_t query_budget() {
    if (const char* e = std::getenv("DFFD_EXACT_QUERIES")) return std::strtoull(e, nullptr, 10);
#ifdef DFFD_TEST_SANITIZED
    return 1000000 / 8;
#else
    return 1000000;
#endif
}

// x moved by k units in the last place (k < 0: down), through zero and across binades.
double step_ulps(double x, int64_t k) {
    int64_t i;
    std::memcpy(&i, &x, 8);
    int64_t o = i < 0 ? -(i & INT64_MAX) : i;  // doubles in order as integers, -0 = +0
    o += k;
    const int64_t j = o < 0 ? ((-o) | INT64_MIN) : o;
    double y;
    std::memcpy(&y, &j, 8);
    return y;
}

// A built object; the cache can be switched off and on between queries.
struct Sib {
    test_util::ArenaBuffer mem;
    dffd_sibson s{};
    uint32_t n = 0;
    Sib() = default;
    Sib(const Sib&) = delete;
    Sib& operator=(const Sib&) = delete;
};

dffd_status build(Sib& b, const double* sites, uint32_t n) {
    dffd_sibson_limits l;
    dffd_sibson_limits_default(&l, n);
    l.max_neighbors = n;
    l.max_tets = 4 * l.max_tets;  // cospherical sets need more than 7 n slots
    l.max_cavity = l.max_tets;
    b.mem.assign(dffd_sibson_size(&l), 0);
    dffd_arena a;
    dffd_arena_init(&a, b.mem.data(), b.mem.size());
    dffd_status st = dffd_sibson_init(&b.s, &a, &l);
    if (st != DFFD_OK) return st;
    b.n = n;
    return dffd_sibson_build(&b.s, sites, n);
}

struct Answer {
    dffd_status st = DFFD_ERR_STATE;
    uint32_t count = 0;
    double volume = 0;
    uint32_t idx[kMaxSites];
    double w[kMaxSites];
};

void query(Sib& b, const double* q, bool cached, Answer& a) {
    REQUIRE(dffd_sibson_use_sphere_cache(&b.s, cached) == DFFD_OK);
    a.st = dffd_sibson_query(&b.s, q, a.idx, a.w, kMaxSites, &a.count, &a.volume);
    REQUIRE(dffd_sibson_use_sphere_cache(&b.s, 1) == DFFD_OK);
}

bool same(const Answer& x, const Answer& y) {
    if (x.st != y.st || x.count != y.count) return false;
    if (std::memcmp(&x.volume, &y.volume, sizeof x.volume) != 0) return false;
    for (uint32_t i = 0; i < x.count; ++i)
        if (x.idx[i] != y.idx[i] || std::memcmp(&x.w[i], &y.w[i], sizeof(double)) != 0) return false;
    return true;
}

// Largest weight difference (a missing neighbour has weight 0).
double weight_diff(const Answer& x, const Answer& y) {
    if (x.st != DFFD_OK || y.st != DFFD_OK) return 0;
    double worst = 0;
    uint32_t i = 0, j = 0;
    while (i < x.count || j < y.count) {
        if (j == y.count || (i < x.count && x.idx[i] < y.idx[j])) worst = std::max(worst, std::fabs(x.w[i++]));
        else if (i == x.count || y.idx[j] < x.idx[i]) worst = std::max(worst, std::fabs(y.w[j++]));
        else {
            worst = std::max(worst, std::fabs(x.w[i] - y.w[j]));
            ++i, ++j;
        }
    }
    return worst;
}

struct Tally {
    uint64_t queries = 0, ok = 0, outside = 0, numeric_cached = 0, numeric_exact = 0, other = 0;
    uint64_t mismatches = 0, on_site_low = 0;
    double max_dw = 0, worst_ratio = 0;
    int shown = 0;
    void fail(const char* family, uint64_t seed, const double* q, const Answer& c, const Answer& e) {
        if (shown++ >= 8) return;
        std::printf("  %s seed %llu: q = (%.17g, %.17g, %.17g): cached %s (%u), exact %s (%u)\n", family,
                    (unsigned long long)seed, q[0], q[1], q[2], dffd_status_str(c.st), c.count,
                    dffd_status_str(e.st), e.count);
    }
};

// One query in both modes, checked and counted. near: the site q was put next to (its index),
// at a distance that is a tiny fraction of the sites' spacing h (or of the distance to its
// nearest neighbour, if less): then the site's weight must be
// nearly 1 (1 - w is of the order of that fraction, plus the rounding of the volumes:
// 1 - w <= 16 |q - p|_inf / h + 1e-10 here).
void check_query(Sib& b, const double* q, const double* sites, double h, const char* family, uint64_t seed,
                 uint32_t near, Tally& t) {
    Answer c, e;
    query(b, q, true, c);
    query(b, q, false, e);
    ++t.queries;
    const bool bad_status = c.st != DFFD_OK && c.st != DFFD_ERR_OUTSIDE;
    t.numeric_cached += c.st == DFFD_ERR_NUMERIC;
    t.numeric_exact += e.st == DFFD_ERR_NUMERIC;
    t.other += bad_status && c.st != DFFD_ERR_NUMERIC;
    t.ok += c.st == DFFD_OK;
    t.outside += c.st == DFFD_ERR_OUTSIDE;
    t.max_dw = std::max(t.max_dw, weight_diff(c, e));
    bool fine = same(c, e) && !bad_status;
    if (fine && c.st == DFFD_OK) {
        double w = 0, dist = 0;
        for (uint32_t i = 0; i < c.count; ++i)
            if (c.idx[i] == near) w = c.w[i];
        for (int k = 0; k < 3; ++k) dist = std::max(dist, std::fabs(q[k] - sites[3 * near + k]));
        for (uint32_t j = 0; j < b.n; ++j) {  // h: at most the distance to the nearest other site
            double dj = 0;
            for (int k = 0; k < 3; ++k) dj = std::max(dj, std::fabs(sites[3 * j + k] - sites[3 * near + k]));
            if (j != near) h = std::min(h, dj);
        }
        t.worst_ratio = std::max(t.worst_ratio, (1.0 - w) - 16.0 * dist / h);
        if (!(1.0 - w <= 16.0 * dist / h + 1e-10)) {
            ++t.on_site_low;
            fine = false;
        }
    }
    if (!same(c, e)) ++t.mismatches;
    if (!fine) t.fail(family, seed, q, c, e);
}

// Offsets from a site p: k ulps on a random nonempty set of axes with random signs, or a
// relative step t h (t in [1e-15, 1e-9], log-uniform) along an axis, a diagonal or a random
// direction. Returns whether it was an ulp step.
bool offset_query(Rng& r, const double* p, double h, double* q) {
    if (r.below(2) == 0) {
        const int64_t k = (int64_t)std::llround(std::pow(1000.0, r.uniform()));  // 1 .. 1000
        uint32_t axes = 1 + r.below(7);
        for (int a = 0; a < 3; ++a)
            q[a] = (axes >> a) & 1u ? step_ulps(p[a], r.below(2) ? k : -k) : p[a];
        return true;
    }
    const double t = std::pow(10.0, -15.0 + 6.0 * r.uniform()) * h;
    double d[3] = {0, 0, 0};
    switch (r.below(3)) {
        case 0: d[r.below(3)] = r.below(2) ? 1.0 : -1.0; break;
        case 1:
            for (double& x : d) x = r.below(2) ? 1.0 : -1.0;
            break;
        default:
            for (double& x : d) x = 2.0 * r.uniform() - 1.0;
    }
    for (int a = 0; a < 3; ++a) q[a] = p[a] + t * d[a];
    return false;
}

void add(std::vector<double>& v, double x, double y, double z) {
    v.push_back(x);
    v.push_back(y);
    v.push_back(z);
}

// A site s: one of several magnitudes and offsets from the origin.
void random_centre(Rng& r, double* s) {
    static const double kLo[] = {-1, 0, 1, -100, 1e3, 1e6, -1e-3};
    static const double kSpan[] = {2, 1, 1, 200, 1, 1, 2e-3};
    const uint32_t c = r.below(7);
    for (int a = 0; a < 3; ++a) s[a] = kLo[c] + kSpan[c] * r.uniform();
}

double random_spacing(Rng& r, const double* s) {
    static const double kH[] = {6, 0.5, 1e-2, 3};
    double h = kH[r.below(4)] * (r.below(2) ? 1.0 : 0.5 + r.uniform());
    const double m = std::max({std::fabs(s[0]), std::fabs(s[1]), std::fabs(s[2])});
    return std::max(h, 1e-9 * m);  // well above the sites' rounding
}

// The site families. Each returns the sites; interior: the sites strictly inside the hull.
enum Family { kBoxCorners, kAxisSymmetric, kCospherical, kLattice, kRandom, kFamilies };
const char* kFamilyName[] = {"box corners", "axis-symmetric", "cospherical", "lattice", "random"};

std::vector<double> make_sites(Family f, Rng& r, double* h_out, std::vector<uint32_t>& interior) {
    std::vector<double> v;
    double s[3];
    random_centre(r, s);
    const double h = random_spacing(r, s);
    *h_out = h;
    interior.clear();
    auto corners = [&](double e) {
        for (int c = 0; c < 8; ++c)
            add(v, s[0] + ((c & 1) ? e : -e), s[1] + ((c & 2) ? e : -e), s[2] + ((c & 4) ? e : -e));
    };
    switch (f) {
        case kBoxCorners:  // the case: s and the 8 corners s +- h
            add(v, s[0], s[1], s[2]);
            interior.push_back(0);
            corners(h);
            break;
        case kAxisSymmetric:  // s, its 6 axis neighbours s +- h e_k, the corners s +- 2h
            add(v, s[0], s[1], s[2]);
            for (int a = 0; a < 3; ++a)
                for (double sg : {-1.0, 1.0}) {
                    double p[3] = {s[0], s[1], s[2]};
                    p[a] += sg * h;
                    add(v, p[0], p[1], p[2]);
                }
            for (uint32_t i = 0; i < 7; ++i) interior.push_back(i);
            corners(2 * h);
            break;
        case kCospherical: {  // s and the 24 points s + h (1, 2, 2) / 3 permuted and signed
            add(v, s[0], s[1], s[2]);
            interior.push_back(0);
            const int perm[3][3] = {{1, 2, 2}, {2, 1, 2}, {2, 2, 1}};
            for (const auto& pm : perm)
                for (int sg = 0; sg < 8; ++sg) {
                    interior.push_back((uint32_t)(v.size() / 3));
                    add(v, s[0] + ((sg & 1) ? -h : h) * pm[0] / 3.0, s[1] + ((sg & 2) ? -h : h) * pm[1] / 3.0,
                        s[2] + ((sg & 4) ? -h : h) * pm[2] / 3.0);
                }
            corners(2 * h);
            break;
        }
        case kLattice:  // the 3 x 3 x 3 lattice s + h (i, j, k)
            for (int i = -1; i <= 1; ++i)
                for (int j = -1; j <= 1; ++j)
                    for (int k = -1; k <= 1; ++k) {
                        if (!i && !j && !k) interior.push_back((uint32_t)(v.size() / 3));
                        add(v, s[0] + i * h, s[1] + j * h, s[2] + k * h);
                    }
            break;
        default:  // 16 random sites in s + [0, 4h)^3 and the corners of s + [-h/5, 4h + h/5]^3
            for (int i = 0; i < 16; ++i) {
                interior.push_back((uint32_t)i);
                add(v, s[0] + 4 * h * r.uniform(), s[1] + 4 * h * r.uniform(), s[2] + 4 * h * r.uniform());
            }
            for (int c = 0; c < 8; ++c)
                add(v, s[0] + ((c & 1) ? 4.2 * h : -0.2 * h), s[1] + ((c & 2) ? 4.2 * h : -0.2 * h),
                    s[2] + ((c & 4) ? 4.2 * h : -0.2 * h));
            break;
    }
    return v;
}

void report(const char* what, const Tally& t) {
    MESSAGE(std::string(what) << ": " << t.queries << " queries, " << t.ok << " ok, " << t.outside << " outside, "
                 << t.numeric_cached << " numeric (cached), " << t.numeric_exact << " numeric (exact), "
                 << t.other << " other errors, " << t.mismatches << " answers differing from the exact run, "
                 << t.on_site_low <<  " with a low weight on their site (largest 1 - w - 16 |q - p| / h: "
                 << t.worst_ratio << "); max |dw| " << t.max_dw);
}

void check(const Tally& t) {
    CHECK(t.numeric_cached == 0);
    CHECK(t.numeric_exact == 0);
    CHECK(t.other == 0);
    CHECK(t.mismatches == 0);
    CHECK(t.on_site_low == 0);
}

}  // namespace

TEST_CASE("exact cavity: queries 1-1000 ulps and 1e-15-1e-9 from a site, cached spheres against exact predicates") {
    const uint64_t budget = query_budget();
    const uint64_t per_family = budget / kFamilies + 1;
    constexpr uint32_t kQueriesPerSet = 256;
    Tally all;
    for (int f = 0; f < kFamilies; ++f) {
        Tally t;
        for (uint64_t set = 0; t.queries < per_family; ++set) {
            const uint64_t seed = 1000003ull * (uint64_t)(f + 1) + set;
            Rng r(seed);
            double h = 0;
            std::vector<uint32_t> interior;
            const std::vector<double> sites = make_sites((Family)f, r, &h, interior);
            Sib b;
            const dffd_status st = build(b, sites.data(), (uint32_t)(sites.size() / 3));
            if (st != DFFD_OK) {
                std::printf("  %s seed %llu: build %s\n", kFamilyName[f], (unsigned long long)seed,
                            dffd_status_str(st));
                ++t.other;
                continue;
            }
            for (uint32_t k = 0; k < kQueriesPerSet; ++k) {
                const uint32_t i = interior[r.below((uint32_t)interior.size())];
                double q[3];
                offset_query(r, &sites[3 * i], h, q);
                check_query(b, q, sites.data(), h, kFamilyName[f], seed, i, t);
            }
        }
        report(kFamilyName[f], t);
        check(t);
        all.queries += t.queries;
        all.numeric_cached += t.numeric_cached;
        all.mismatches += t.mismatches;
        all.max_dw = std::max(all.max_dw, t.max_dw);
    }
    MESSAGE("all families: " << all.queries << " queries, " << all.numeric_cached << " numeric (cached), "
                             << all.mismatches << " differing; max |dw| " << all.max_dw);
    CHECK(all.queries >= budget);
}

TEST_CASE("exact cavity: freeze of models whose vertices sit on or next to the control points") {
    // Controls: one of the families above (the corners the freeze adds enclose them). Model: every
    // control point itself, and 1-1000 ulps and 1e-15-1e-9 away from it. The binding's rows must
    // be the exact-predicate queries' answers, bit for bit.
    const uint64_t budget = std::max<uint64_t>(query_budget() / 20, 1000);
    Tally t;
    for (uint64_t set = 0; t.queries < budget; ++set) {
        const uint64_t seed = 7000001ull + set;
        Rng r(seed);
        double h = 0;
        std::vector<uint32_t> interior;
        const Family f = (Family)(set % kFamilies);
        const std::vector<double> controls = make_sites(f, r, &h, interior);
        const uint32_t m = (uint32_t)(controls.size() / 3);
        std::vector<double> model;
        for (uint32_t i = 0; i < m; ++i) {
            add(model, controls[3 * i], controls[3 * i + 1], controls[3 * i + 2]);
            for (int k = 0; k < 4; ++k) {
                double q[3];
                offset_query(r, &controls[3 * i], h, q);
                add(model, q[0], q[1], q[2]);
            }
        }
        const uint32_t n = (uint32_t)(model.size() / 3);
        dffd_binding_limits bl{};
        bl.max_vertices = n;
        bl.max_controls = m + 8;
        bl.max_entries = n * (m + 8);
        bl.max_triangles = 1;
        dffd_sibson_limits sl;
        dffd_freeze_sibson_limits(&sl, &bl);
        sl.max_neighbors = m + 8;
        sl.max_tets *= 4;
        sl.max_cavity = sl.max_tets;
        test_util::ArenaBuffer mem(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN);
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        dffd_binding bind;
        dffd_sibson s;
        REQUIRE(dffd_binding_init(&bind, &a, &bl) == DFFD_OK);
        REQUIRE(dffd_sibson_init(&s, &a, &sl) == DFFD_OK);
        dffd_error err;
        const dffd_status st = dffd_freeze(&bind, &s, model.data(), n, nullptr, 0, controls.data(), m, nullptr, &err);
        const uint32_t bad = (uint32_t)err.index;
        t.queries += n;
        if (st != DFFD_OK) {
            std::printf("  freeze (%s) seed %llu: %s at vertex %u (%.17g, %.17g, %.17g)\n", kFamilyName[f],
                        (unsigned long long)seed, dffd_status_str(st), bad, model[3 * bad], model[3 * bad + 1],
                        model[3 * bad + 2]);
            t.numeric_cached += st == DFFD_ERR_NUMERIC;
            t.other += st != DFFD_ERR_NUMERIC;
            continue;
        }
        // The reference: the binding's control points, the cache off.
        Sib ref;
        REQUIRE(build(ref, bind.control_rest, bind.n_controls) == DFFD_OK);
        for (uint32_t k = 0; k < n; ++k) {
            Answer e;
            query(ref, &model[3 * k], false, e);
            Answer c;
            c.st = DFFD_OK;
            c.count = bind.row_start[k + 1] - bind.row_start[k];
            c.volume = e.volume;  // the binding keeps no volume
            for (uint32_t j = 0; j < c.count && j < kMaxSites; ++j) {
                c.idx[j] = bind.col[bind.row_start[k] + j];
                c.w[j] = bind.weight[bind.row_start[k] + j];
            }
            t.numeric_exact += e.st == DFFD_ERR_NUMERIC;
            t.ok += e.st == DFFD_OK;
            t.max_dw = std::max(t.max_dw, weight_diff(c, e));
            if (!same(c, e)) {
                ++t.mismatches;
                t.fail("freeze", seed, &model[3 * k], c, e);
            }
        }
    }
    report("freeze", t);
    check(t);
}

TEST_CASE("regression: cached circumspheres decided a query 1 ulp from a site wrongly (a sphere component cancelled to 0)") {
    // Issue 14: 9 sites, a random point s and the 8 corners s +- 6; the query s + 1 ulp in x.
    // The cached circumsphere's test took its bound from the computed centre's components; one
    // cancelled to exactly 0 while its true value was not, and the bound missed that error: 510
    // of 1000 such queries came back DFFD_ERR_NUMERIC. Exact predicates alone give every one of
    // them weight 1 on s.
    Tally t;
    Rng r(14);
    for (int it = 0; it < 1000; ++it) {
        double s[3];
        for (double& x : s) x = 2.0 * r.uniform() - 1.0;
        std::vector<double> sites(s, s + 3);
        for (int c = 0; c < 8; ++c)
            for (int k = 0; k < 3; ++k) sites.push_back(s[k] + (((c >> k) & 1) ? 6.0 : -6.0));
        Sib b;
        REQUIRE(build(b, sites.data(), 9) == DFFD_OK);
        const double q[3] = {std::nextafter(s[0], 2.0), s[1], s[2]};
        check_query(b, q, sites.data(), 6.0, "regression", 14, 0, t);
    }
    report("s and the corners s +- 6, q = s + 1 ulp in x", t);
    CHECK(t.ok == 1000);
    check(t);
}
