// Sibson coordinates (src/sibson.cpp): CGAL's exact coordinates, the brute-force half-space
// reference (tests/ref_voronoi.h) on random, clustered, lattice and near-degenerate queries,
// the invariants of method.md section 2 over input families, outside / boundary / invalid
// queries, capacity and arena sweeps, determinism; last, the smallest inputs found for the
// failures, as regression cases named after the bug.
//
// Every query goes through run_query(), which checks what must hold of any answer: a finite
// volume, finite weights in [0, 1] sorted by strictly increasing site index, count 0 and
// volume 0 on every error.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "dffd/delaunay.h"
#include "dffd/sibson.h"
#include "ref_voronoi.h"
#include "test_util.h"

namespace {

using test_util::Rng;

constexpr uint32_t kCap = 1024;  // query capacity: the largest max_neighbors there is

// ---------------------------------------------------------------------------------------------
// An initialised, built object in an arena of exactly dffd_sibson_size bytes.

struct Sib {
    test_util::ArenaBuffer mem;
    dffd_sibson s{};
    dffd_status status = DFFD_ERR_STATE;
    uint32_t n = 0;
    Sib() = default;
    Sib(const Sib&) = delete;  // s points into mem
    Sib& operator=(const Sib&) = delete;
};

void init_only(Sib& b, const dffd_sibson_limits& l) {
    const size_t bytes = dffd_sibson_size(&l);
    REQUIRE(bytes > 0);
    b.mem.assign(bytes, 0);
    REQUIRE(((uintptr_t)b.mem.data() & (DFFD_ARENA_ALIGN - 1)) == 0);
    dffd_arena arena;
    dffd_arena_init(&arena, b.mem.data(), b.mem.size());
    REQUIRE(dffd_sibson_init(&b.s, &arena, &l) == DFFD_OK);
    CHECK(arena.used == bytes);  // the size query is exact
}

void build(Sib& b, const std::vector<double>& sites, const dffd_sibson_limits& l) {
    init_only(b, l);
    b.n = (uint32_t)(sites.size() / 3);
    b.status = dffd_sibson_build(&b.s, sites.data(), b.n);
}

// Default limits, but room for every site as a neighbour (the centre of the cospherical set has
// them all); degenerate sets may need more tetrahedron slots: doubled until the build fits.
void build(Sib& b, const std::vector<double>& sites) {
    const uint32_t n = (uint32_t)(sites.size() / 3);
    dffd_sibson_limits l;
    dffd_sibson_limits_default(&l, n);
    l.max_neighbors = std::min<uint32_t>(n, 1024);
    for (int attempt = 0; attempt < 6; ++attempt) {
        build(b, sites, l);
        if (b.status != DFFD_ERR_CAPACITY) break;
        l.max_tets *= 2;
        l.max_cavity *= 2;
    }
    REQUIRE(b.status == DFFD_OK);
}

// ---------------------------------------------------------------------------------------------
// One query's answer.

struct Result {
    dffd_status status = DFFD_ERR_STATE;
    std::vector<uint32_t> index;
    std::vector<double> weight;
    double volume = 0;
};

Result run_query(Sib& b, const double q[3], uint32_t capacity = kCap) {
    std::vector<uint32_t> idx(capacity + 1, 0xdeadbeefu);
    std::vector<double> w(capacity + 1, std::numeric_limits<double>::quiet_NaN());
    uint32_t count = 12345;
    double volume = std::numeric_limits<double>::quiet_NaN();
    Result r;
    r.status = dffd_sibson_query(&b.s, q, capacity ? idx.data() : nullptr,
                                 capacity ? w.data() : nullptr, capacity, &count, &volume);
    CHECK(std::isfinite(volume));
    if (r.status != DFFD_OK) {
        CHECK(count == 0);
        CHECK(volume == 0);
        return r;
    }
    REQUIRE(count >= 1);
    REQUIRE(count <= capacity);
    CHECK(w[capacity] != w[capacity]);  // nothing written past the capacity (still NaN)
    r.index.assign(idx.begin(), idx.begin() + count);
    r.weight.assign(w.begin(), w.begin() + count);
    r.volume = volume;
    for (uint32_t k = 0; k < count; ++k) {
        CHECK(std::isfinite(r.weight[k]));
        CHECK(r.weight[k] >= 0.0);
        CHECK(r.weight[k] <= 1.0);
        CHECK(r.index[k] < b.n);
        if (k) CHECK(r.index[k] > r.index[k - 1]);
    }
    CHECK(volume >= 0);
    return r;
}

bool same_bits(const Result& a, const Result& b) {
    if (a.status != b.status || a.index != b.index || a.weight.size() != b.weight.size()) return false;
    if (std::memcmp(&a.volume, &b.volume, sizeof a.volume)) return false;
    return a.weight.empty() ||
           !std::memcmp(a.weight.data(), b.weight.data(), a.weight.size() * sizeof(double));
}

// Largest |a_i - b_i| over both index sets; an index missing on one side counts as weight 0.
using Pairs = std::vector<std::pair<uint32_t, long double>>;

Pairs pairs_of(const Result& r) {
    Pairs p;
    for (size_t k = 0; k < r.index.size(); ++k) p.push_back({r.index[k], (long double)r.weight[k]});
    return p;
}

long double max_weight_diff(const Pairs& a, const Pairs& b) {
    std::map<uint32_t, long double> diff;
    for (const auto& e : a) diff[e.first] += e.second;
    for (const auto& e : b) diff[e.first] -= e.second;
    long double m = 0;
    for (const auto& e : diff) m = std::max(m, std::fabs(e.second));
    return m;
}

// ---------------------------------------------------------------------------------------------
// Site families.

void add(std::vector<double>& v, double x, double y, double z) {
    v.push_back(x);
    v.push_back(y);
    v.push_back(z);
}

// Corner k of the box [lo, hi]: bit a of k picks hi on axis a.
void add_box_corners(std::vector<double>& v, const double lo[3], const double hi[3]) {
    for (int k = 0; k < 8; ++k)
        add(v, (k & 1) ? hi[0] : lo[0], (k & 2) ? hi[1] : lo[1], (k & 4) ? hi[2] : lo[2]);
}

void add_cube_corners(std::vector<double>& v, double lo, double hi) {
    const double l[3] = {lo, lo, lo}, h[3] = {hi, hi, hi};
    add_box_corners(v, l, h);
}

// 60 uniform sites in [0,1]^3 and the corners of [-0.05, 1.05]^3 (the DFFD layout).
std::vector<double> random_sites(uint64_t seed, uint32_t n = 60) {
    Rng r(seed);
    std::vector<double> v;
    for (uint32_t i = 0; i < 3 * n; ++i) v.push_back(r.uniform());
    add_cube_corners(v, -0.05, 1.05);
    return v;
}

// 4 Gaussian blobs (sigma 0.03) of 15 sites each, and the corners of [-0.1, 1.1]^3.
std::vector<double> clustered_sites(uint64_t seed) {
    Rng r(seed);
    std::vector<double> v;
    for (int c = 0; c < 4; ++c) {
        const double cx = 0.2 + 0.6 * r.uniform(), cy = 0.2 + 0.6 * r.uniform(), cz = 0.2 + 0.6 * r.uniform();
        for (int i = 0; i < 15; ++i) {  // x, y, z in this order (not as unsequenced arguments)
            const double x = cx + 0.03 * r.normal(), y = cy + 0.03 * r.normal(), z = cz + 0.03 * r.normal();
            add(v, x, y, z);
        }
    }
    add_cube_corners(v, -0.1, 1.1);
    return v;
}

// The classic FFD layout: the lattice {0,1,2,3}^3 and the corners of [-1, 4]^3.
std::vector<double> lattice_sites() {
    std::vector<double> v;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) add(v, i, j, k);
    add_cube_corners(v, -1, 4);
    return v;
}

// Every integer point on x^2 + y^2 + z^2 = 25^2, and the centre.
std::vector<double> sphere25_sites() {
    std::vector<double> v;
    for (int x = -25; x <= 25; ++x)
        for (int y = -25; y <= 25; ++y)
            for (int z = -25; z <= 25; ++z)
                if (x * x + y * y + z * z == 625) add(v, x, y, z);
    add(v, 0, 0, 0);
    return v;
}

double extent_of(const std::vector<double>& s) {
    double e = 0;
    for (int a = 0; a < 3; ++a) {
        double lo = s[a], hi = s[a];
        for (size_t i = a; i < s.size(); i += 3) {
            lo = std::min(lo, s[i]);
            hi = std::max(hi, s[i]);
        }
        e = std::max(e, hi - lo);
    }
    return e;
}

struct Q {
    double x[3];
};

Q uniform_in(Rng& r, double lo, double hi) {
    return Q{{lo + (hi - lo) * r.uniform(), lo + (hi - lo) * r.uniform(), lo + (hi - lo) * r.uniform()}};
}

void unit_vector(Rng& r, double d[3]) {
    for (;;) {
        d[0] = r.normal();
        d[1] = r.normal();
        d[2] = r.normal();
        const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (l > 1e-3) {
            for (int a = 0; a < 3; ++a) d[a] /= l;
            return;
        }
    }
}

// Circumcentre and radius of the tetrahedron (a, b, c, d), in long double.
void circumsphere(const double* a, const double* b, const double* c, const double* d, long double ctr[3],
                  long double* radius) {
    long double u[3], v[3], w[3];
    for (int k = 0; k < 3; ++k) {
        u[k] = (long double)b[k] - a[k];
        v[k] = (long double)c[k] - a[k];
        w[k] = (long double)d[k] - a[k];
    }
    const long double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    const long double vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    const long double ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    const long double vw[3] = {v[1] * w[2] - v[2] * w[1], v[2] * w[0] - v[0] * w[2], v[0] * w[1] - v[1] * w[0]};
    const long double wu[3] = {w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]};
    const long double uv[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const long double det = u[0] * vw[0] + u[1] * vw[1] + u[2] * vw[2];
    long double rel[3];
    for (int k = 0; k < 3; ++k) rel[k] = (uu * vw[k] + vv * wu[k] + ww * uv[k]) / (2 * det);
    for (int k = 0; k < 3; ++k) ctr[k] = a[k] + rel[k];
    *radius = std::sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]);
}

// Points on the circumspheres of the triangulation's tetrahedra (rounded to double), inside
// [lo, hi]^3, up to `want` of them.
std::vector<Q> on_circumspheres(Sib& b, const std::vector<double>& sites, Rng& r, size_t want, double lo,
                                double hi) {
    const uint32_t nt = dffd_delaunay_finite_tets(&b.s.dt, nullptr, 0);
    std::vector<uint32_t> tets(4 * (size_t)nt);
    REQUIRE(dffd_delaunay_finite_tets(&b.s.dt, tets.data(), nt) == nt);
    std::vector<Q> out;
    for (int tries = 0; tries < 400 && out.size() < want; ++tries) {
        const uint32_t* t = &tets[4 * (size_t)r.below(nt)];
        long double c[3], rad;
        circumsphere(&sites[3 * t[0]], &sites[3 * t[1]], &sites[3 * t[2]], &sites[3 * t[3]], c, &rad);
        double d[3];
        unit_vector(r, d);
        Q q{{(double)(c[0] + rad * d[0]), (double)(c[1] + rad * d[1]), (double)(c[2] + rad * d[2])}};
        bool inside = true;
        for (double x : q.x) inside = inside && x > lo && x < hi;
        if (inside) out.push_back(q);
    }
    CHECK(out.size() == want);
    return out;
}

// Trilinear weight of corner k of [lo, hi] at q.
long double trilinear(const double lo[3], const double hi[3], int k, const double q[3]) {
    long double t = 1;
    for (int a = 0; a < 3; ++a) {
        const long double s = ((long double)q[a] - lo[a]) / ((long double)hi[a] - lo[a]);
        t *= ((k >> a) & 1) ? s : 1 - s;
    }
    return t;
}

// ---------------------------------------------------------------------------------------------
// CGAL reference files (tests/data/sibson_ref/PROVENANCE.md).

std::vector<double> load_points(const std::string& path) {
    std::ifstream f(path);
    REQUIRE_MESSAGE(f.good(), "cannot open " << path);
    std::vector<double> v;
    std::string line;
    while (std::getline(f, line)) {
        const size_t b = line.find_first_not_of(" \t\r");
        if (b == std::string::npos || line[b] == '#') continue;
        std::istringstream in(line);
        double x = 0, y = 0, z = 0;
        REQUIRE_MESSAGE(static_cast<bool>(in >> x >> y >> z), "bad point line in " << path << ": " << line);
        add(v, x, y, z);
    }
    return v;
}

struct CgalLine {
    int status = -1;
    double volume = 0;
    Pairs w;
};

std::vector<CgalLine> load_cgal(const std::string& path) {
    std::ifstream f(path);
    REQUIRE_MESSAGE(f.good(), "cannot open " << path);
    std::vector<CgalLine> out;
    std::string line;
    while (std::getline(f, line)) {
        const size_t b = line.find_first_not_of(" \t\r");
        if (b == std::string::npos || line[b] == '#') continue;
        std::istringstream in(line);
        size_t qi = 0, n = 0;
        CgalLine c;
        REQUIRE(static_cast<bool>(in >> qi >> c.status >> n >> c.volume));
        REQUIRE(qi == out.size());
        for (size_t k = 0; k < n; ++k) {
            uint32_t i = 0;
            double w = 0;
            REQUIRE(static_cast<bool>(in >> i >> w));
            c.w.push_back({i, (long double)w});
        }
        out.push_back(c);
    }
    return out;
}

// ---------------------------------------------------------------------------------------------
// Reference comparison of one query; returns the weight difference (0 when both are outside).

struct Agreement {
    long double max_weight = 0, max_volume_rel = 0;
    int inside = 0, outside = 0;
    std::map<std::string, long double> by_kind;  // max weight difference per kind of query
};

void compare_with_reference(Sib& b, const std::vector<double>& sites, const Q& q, Agreement& agg,
                            const char* what) {
    const std::string kind = what;  // CAPTURE shows a string's text, a char*'s address
    CAPTURE(kind);
    CAPTURE(q.x[0]);
    CAPTURE(q.x[1]);
    CAPTURE(q.x[2]);
    Pairs ref;
    long double ref_volume = 0;
    const bool ref_inside = refvor::sibson_reference(sites, q.x, ref, &ref_volume);
    const Result r = run_query(b, q.x);
    if (!ref_inside) {
        CHECK(r.status == DFFD_ERR_OUTSIDE);
        agg.outside++;
        return;
    }
    REQUIRE(r.status == DFFD_OK);
    agg.inside++;
    const long double d = max_weight_diff(pairs_of(r), ref);
    CHECK(d <= 1e-9L);
    agg.max_weight = std::max(agg.max_weight, d);
    agg.by_kind[kind] = std::max(agg.by_kind[kind], d);
    if (r.index.size() == 1 && r.volume == 0) {
        CHECK(ref.size() == 1);  // on a site (the reference's volume is then 1 by convention)
    } else {
        const long double rel = std::fabs(r.volume - ref_volume) / ref_volume;
        CHECK(rel <= 1e-9L);
        agg.max_volume_rel = std::max(agg.max_volume_rel, rel);
    }
}

void report(const std::string& family, const Agreement& a) {
    std::string kinds;
    for (const auto& k : a.by_kind) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.3g", (double)k.second);
        kinds += "\n    " + k.first + ": " + buf;
    }
    MESSAGE(family << ": " << a.inside << " inside, " << a.outside << " outside; max |dw| = "
                   << (double)a.max_weight << ", max volume rel. diff = " << (double)a.max_volume_rel
                   << "; max |dw| by kind of query:" << kinds);
}

// Invariants of one inside answer: partition of unity (1e-12) and linear precision
// (1e-12 x extent); weights >= 0 are checked by run_query.
void check_invariants(const std::vector<double>& sites, const Q& q, const Result& r, double extent,
                      long double* worst_sum, long double* worst_lin) {
    long double sum = 0, lin[3] = {0, 0, 0};
    for (size_t k = 0; k < r.index.size(); ++k) {
        sum += r.weight[k];
        for (int a = 0; a < 3; ++a) lin[a] += r.weight[k] * ((long double)sites[3 * r.index[k] + a] - q.x[a]);
    }
    const long double lerr = std::max(std::fabs(lin[0]), std::max(std::fabs(lin[1]), std::fabs(lin[2])));
    CHECK(std::fabs(sum - 1) <= 1e-12L);
    CHECK(lerr <= 1e-12L * extent);
    *worst_sum = std::max(*worst_sum, std::fabs(sum - 1));
    *worst_lin = std::max(*worst_lin, lerr / extent);
}

}  // namespace

// =============================================================================================
// 1. CGAL's exact coordinates.

TEST_CASE("agrees with CGAL 5.5's exact Sibson coordinates (tests/data/sibson_ref)") {
    for (const std::string name : {"cube8", "random60"}) {
        CAPTURE(name);
        const std::string dir = DFFD_TEST_DATA_DIR "/sibson_ref/" + name;
        const std::vector<double> sites = load_points(dir + "_ctrl.txt");
        const std::vector<double> queries = load_points(dir + "_query.txt");
        const std::vector<CgalLine> cgal = load_cgal(dir + "_cgal.txt");
        REQUIRE(cgal.size() * 3 == queries.size());
        Sib b;
        build(b, sites);
        long double worst_w = 0, worst_v = 0;
        for (size_t i = 0; i < cgal.size(); ++i) {
            CAPTURE(i);
            const Q q{{queries[3 * i], queries[3 * i + 1], queries[3 * i + 2]}};
            const Result r = run_query(b, q.x);
            REQUIRE((cgal[i].status == 1 || cgal[i].status == 0));
            CHECK(r.status == (cgal[i].status == 1 ? DFFD_OK : DFFD_ERR_OUTSIDE));
            if (r.status != DFFD_OK || cgal[i].status != 1) continue;
            const long double d = max_weight_diff(pairs_of(r), cgal[i].w);
            CHECK(d <= 1e-9L);
            worst_w = std::max(worst_w, d);
            if (cgal[i].w.size() == 1 && cgal[i].volume == 1) {
                CHECK(r.volume == 0);  // on a site: CGAL prints 1, dffd returns 0
            } else {
                const long double rel = std::fabs((long double)r.volume - cgal[i].volume) / cgal[i].volume;
                CHECK(rel <= 1e-9L);
                worst_v = std::max(worst_v, rel);
            }
        }
        MESSAGE(name << ": " << cgal.size() << " queries, max |dw| vs CGAL = " << (double)worst_w
                     << ", max volume rel. diff = " << (double)worst_v);
    }
}

// =============================================================================================
// 2. The brute-force half-space reference.

TEST_CASE("agrees with the half-space reference: random and clustered sites") {
    for (int family = 0; family < 2; ++family) {
        const uint64_t seed = family == 0 ? 1001 : 1002;
        CAPTURE(family);
        CAPTURE(seed);
        Rng r(seed + 500);  // the queries' stream, not the sites'
        const std::vector<double> sites = family == 0 ? random_sites(seed) : clustered_sites(seed);
        const double lo = family == 0 ? -0.05 : -0.1, hi = family == 0 ? 1.05 : 1.1;
        Sib b;
        build(b, sites);
        Agreement agg;
        for (int k = 0; k < 50; ++k) compare_with_reference(b, sites, uniform_in(r, lo, hi), agg, "uniform");
        if (family == 1) {
            // Close to the cluster sites: small cells, large weight ratios.
            for (int k = 0; k < 20; ++k) {
                const double* p = &sites[3 * r.below(60)];
                const Q q{{p[0] + 1e-3 * r.normal(), p[1] + 1e-3 * r.normal(), p[2] + 1e-3 * r.normal()}};
                compare_with_reference(b, sites, q, agg, "near a cluster site");
            }
        }
        // Within 1e-12 of a site (not a box corner), in a random direction.
        for (int k = 0; k < 10; ++k) {
            const double* p = &sites[3 * r.below(60)];
            double d[3];
            unit_vector(r, d);
            const Q q{{p[0] + 1e-12 * d[0], p[1] + 1e-12 * d[1], p[2] + 1e-12 * d[2]}};
            compare_with_reference(b, sites, q, agg, "site + 1e-12");
        }
        // On circumspheres of Delaunay tetrahedra, to rounding: cavity membership is a tie.
        for (const Q& q : on_circumspheres(b, sites, r, 20, lo + 0.01, hi - 0.01))
            compare_with_reference(b, sites, q, agg, "on a circumsphere");
        // Outside the box hull.
        for (int k = 0; k < 8; ++k) {
            Q q = uniform_in(r, lo, hi);
            q.x[k % 3] = (k & 4) ? hi + 0.2 * r.uniform() + 1e-6 : lo - 0.2 * r.uniform() - 1e-6;
            compare_with_reference(b, sites, q, agg, "outside");
        }
        CHECK(agg.outside == 8);
        report(family == 0 ? "random 68" : "clustered 68", agg);
    }
}

TEST_CASE("agrees with the half-space reference: 4x4x4 lattice + box corners (cospherical)") {
    const std::vector<double> sites = lattice_sites();
    Sib b;
    build(b, sites);
    const uint64_t seed = 2001;
    CAPTURE(seed);
    Rng r(seed + 500);  // the queries' stream, not the sites'
    Agreement agg;
    auto lattice_coord = [&]() { return (double)r.below(4); };
    auto in_range = [&]() { return 3.0 * r.uniform(); };
    for (int k = 0; k < 30; ++k) compare_with_reference(b, sites, uniform_in(r, -0.9, 3.9), agg, "uniform");
    for (int k = 0; k < 20; ++k) {  // on a lattice plane: on Delaunay faces
        Q q{{in_range(), in_range(), in_range()}};
        q.x[k % 3] = lattice_coord();
        compare_with_reference(b, sites, q, agg, "on a lattice plane");
    }
    for (int k = 0; k < 20; ++k) {  // on a lattice line: on Delaunay edges
        Q q{{lattice_coord(), lattice_coord(), lattice_coord()}};
        q.x[k % 3] = in_range();
        compare_with_reference(b, sites, q, agg, "on a lattice line");
    }
    for (int k = 0; k < 10; ++k) {  // centres of cells and of their faces: on every tet's sphere
        Q q{{r.below(3) + 0.5, r.below(3) + 0.5, r.below(3) + 0.5}};
        if (k >= 5) q.x[k % 3] = lattice_coord();
        compare_with_reference(b, sites, q, agg, "cell or face centre");
    }
    for (int k = 0; k < 20; ++k) {  // lattice points +- 1e-12 on some axes
        Q q{{lattice_coord(), lattice_coord(), lattice_coord()}};
        const uint32_t axes = 1 + r.below(7);
        for (int a = 0; a < 3; ++a)
            if ((axes >> a) & 1) q.x[a] += (r.next() & 1) ? 1e-12 : -1e-12;
        compare_with_reference(b, sites, q, agg, "lattice point +- 1e-12");
    }
    for (int k = 0; k < 5; ++k) {  // exactly on lattice points
        const Q q{{lattice_coord(), lattice_coord(), lattice_coord()}};
        compare_with_reference(b, sites, q, agg, "on a lattice point");
    }
    for (int k = 0; k < 15; ++k) {  // on the sphere through a lattice cell's 8 corners
        double d[3];
        unit_vector(r, d);
        const double rad = std::sqrt(3.0) / 2;
        const Q c{{r.below(3) + 0.5, r.below(3) + 0.5, r.below(3) + 0.5}};
        const Q q{{c.x[0] + rad * d[0], c.x[1] + rad * d[1], c.x[2] + rad * d[2]}};
        compare_with_reference(b, sites, q, agg, "on a cell's circumsphere");
    }
    for (const Q& q : on_circumspheres(b, sites, r, 10, -0.99, 3.99))
        compare_with_reference(b, sites, q, agg, "on a tet's circumsphere");
    CHECK(agg.outside == 0);
    report("lattice 4^3 + 8", agg);
}

TEST_CASE("agrees with the half-space reference: duplicated sites") {
    // 40 random sites, 10 of them given twice (later index), and the corners.
    const uint64_t seed = 2101;
    CAPTURE(seed);
    Rng r(seed + 500);  // the queries' stream, not the sites'
    std::vector<double> sites = random_sites(seed, 40);
    for (int k = 0; k < 10; ++k) {
        const uint32_t i = r.below(40);
        add(sites, sites[3 * i], sites[3 * i + 1], sites[3 * i + 2]);
    }
    Sib b;
    build(b, sites);
    Agreement agg;
    for (int k = 0; k < 30; ++k) compare_with_reference(b, sites, uniform_in(r, -0.05, 1.05), agg, "uniform");
    for (uint32_t i = 48; i < 58; ++i) {  // on a duplicated site: the lowest index gets 1
        const Q q{{sites[3 * i], sites[3 * i + 1], sites[3 * i + 2]}};
        compare_with_reference(b, sites, q, agg, "on a duplicated site");
        const Result res = run_query(b, q.x);
        REQUIRE(res.index.size() == 1);
        CHECK(res.index[0] < 40);
    }
    report("random 40 + 10 duplicates + 8", agg);
}

// =============================================================================================
// 3. Invariants.

TEST_CASE("invariants: u >= 0, partition of unity, linear precision, delta at the sites") {
    struct Family {
        std::string name;
        std::vector<double> sites;
        double lo, hi;  // queries uniform in [lo, hi]^3: inside the hull (radius < 20 on the sphere)
        bool lattice;   // also queries on lattice planes and lines
    };
    std::vector<Family> fams;
    fams.push_back({"random", random_sites(3001), -0.049, 1.049, false});
    fams.push_back({"clustered", clustered_sites(3002), -0.099, 1.099, false});
    fams.push_back({"lattice", lattice_sites(), -0.99, 3.99, true});
    fams.push_back({"sphere 25 + centre", sphere25_sites(), -11, 11, false});
    for (Family& f : fams) {
        const uint64_t seed = 3100 + (uint64_t)(&f - fams.data());
        CAPTURE(f.name);
        CAPTURE(seed);
        Rng r(seed + 500);  // the queries' stream, not the sites'
        Sib b;
        build(b, f.sites);
        const double extent = extent_of(f.sites);
        long double worst_sum = 0, worst_lin = 0;
        for (int k = 0; k < 150; ++k) {
            Q q = uniform_in(r, f.lo, f.hi);
            if (f.lattice && k % 3 == 1) q.x[k % 3] = (double)r.below(4);  // on a Delaunay face
            if (f.lattice && k % 3 == 2) {                                 // on a Delaunay edge
                q.x[0] = (double)r.below(4);
                q.x[1] = (double)r.below(4);
            }
            CAPTURE(k);
            CAPTURE(q.x[0]);
            CAPTURE(q.x[1]);
            CAPTURE(q.x[2]);
            const Result res = run_query(b, q.x);
            REQUIRE(res.status == DFFD_OK);
            check_invariants(f.sites, q, res, extent, &worst_sum, &worst_lin);
        }
        // Exactly on every site (box corners and sphere points on the hull included): weight 1.
        for (uint32_t i = 0; i < b.n; ++i) {
            CAPTURE(i);
            const Q q{{f.sites[3 * i], f.sites[3 * i + 1], f.sites[3 * i + 2]}};
            const Result res = run_query(b, q.x);
            REQUIRE(res.status == DFFD_OK);
            REQUIRE(res.index.size() == 1);
            CHECK(res.index[0] == i);
            CHECK(res.weight[0] == 1.0);
            CHECK(res.volume == 0.0);
        }
        MESSAGE(f.name << " (" << b.n << " sites): max |sum u - 1| = " << (double)worst_sum
                       << ", max |sum u P - q| / extent = " << (double)worst_lin);
    }
}

TEST_CASE("invariants: the 8 corners of a box alone give the trilinear weights") {
    const double boxes[2][2][3] = {{{-1, -1, -1}, {1, 1, 1}}, {{0, -1, 1}, {2, 3, 1.5}}};
    for (int bi = 0; bi < 2; ++bi) {
        const uint64_t seed = 3201 + (uint64_t)bi;
        CAPTURE(bi);
        CAPTURE(seed);
        Rng r(seed + 500);  // the queries' stream, not the sites'
        const double* lo = boxes[bi][0];
        const double* hi = boxes[bi][1];
        std::vector<double> sites;
        add_box_corners(sites, lo, hi);
        Sib b;
        build(b, sites);
        long double worst = 0;
        for (int k = 0; k < 100; ++k) {
            Q q;
            for (int a = 0; a < 3; ++a) q.x[a] = lo[a] + (hi[a] - lo[a]) * (0.005 + 0.99 * r.uniform());
            if (k < 6) q.x[k % 3] = 0.5 * (lo[k % 3] + hi[k % 3]);  // on the middle planes
            CAPTURE(k);
            CAPTURE(q.x[0]);
            CAPTURE(q.x[1]);
            CAPTURE(q.x[2]);
            const Result res = run_query(b, q.x);
            REQUIRE(res.status == DFFD_OK);
            long double d = 0;
            for (int c = 0; c < 8; ++c) {
                long double w = 0;
                for (size_t j = 0; j < res.index.size(); ++j)
                    if (res.index[j] == (uint32_t)c) w = res.weight[j];
                d = std::max(d, std::fabs(w - trilinear(lo, hi, c, q.x)));
            }
            CHECK(d <= 1e-13L);
            worst = std::max(worst, d);
        }
        MESSAGE("box " << bi << ": max |u - trilinear| = " << (double)worst);
    }
}

TEST_CASE("invariants: continuity, queries 1e-9 apart differ by at most 1e-6 per weight") {
    struct Pair {
        Q a, b;
        std::string what;
    };
    for (int family = 0; family < 2; ++family) {
        const uint64_t seed = 3301 + (uint64_t)family;
        CAPTURE(family);
        CAPTURE(seed);
        Rng r(seed + 500);  // the queries' stream, not the sites'
        const std::vector<double> sites = family == 0 ? random_sites(seed) : lattice_sites();
        Sib b;
        build(b, sites);
        std::vector<Pair> pairs;
        auto offset = [&](const Q& q, double step) {
            double d[3];
            unit_vector(r, d);
            return Q{{q.x[0] + step * d[0], q.x[1] + step * d[1], q.x[2] + step * d[2]}};
        };
        const double lo = family == 0 ? -0.04 : -0.9, hi = family == 0 ? 1.04 : 3.9;
        for (int k = 0; k < 40; ++k) {
            const Q q = uniform_in(r, lo, hi);
            pairs.push_back({q, offset(q, 1e-9), "random pair"});
        }
        for (int k = 0; k < 10; ++k) {  // a site and a point 1e-9 from it
            const uint32_t i = r.below(family == 0 ? 60 : 64);
            const Q q{{sites[3 * i], sites[3 * i + 1], sites[3 * i + 2]}};
            pairs.push_back({q, offset(q, 1e-9), "site and 1e-9 off"});
        }
        if (family == 0) {
            // Just inside and just outside a tetrahedron's circumsphere (5e-10 each way).
            const uint32_t nt = dffd_delaunay_finite_tets(&b.s.dt, nullptr, 0);
            std::vector<uint32_t> tets(4 * (size_t)nt);
            dffd_delaunay_finite_tets(&b.s.dt, tets.data(), nt);
            for (int k = 0, found = 0; k < 200 && found < 20; ++k) {
                const uint32_t* t = &tets[4 * (size_t)r.below(nt)];
                long double c[3], rad;
                circumsphere(&sites[3 * t[0]], &sites[3 * t[1]], &sites[3 * t[2]], &sites[3 * t[3]], c, &rad);
                double d[3];
                unit_vector(r, d);
                Q qi, qo;
                bool inside = true;
                for (int a = 0; a < 3; ++a) {
                    qi.x[a] = (double)(c[a] + (rad - 5e-10L) * d[a]);
                    qo.x[a] = (double)(c[a] + (rad + 5e-10L) * d[a]);
                    inside = inside && qi.x[a] > lo && qi.x[a] < hi && qo.x[a] > lo && qo.x[a] < hi;
                }
                if (!inside) continue;
                ++found;
                pairs.push_back({qi, qo, "across a circumsphere"});
            }
        } else {
            // Across the lattice planes (Delaunay faces): q on the plane and 1e-9 on each side.
            for (int k = 0; k < 30; ++k) {
                Q q{{3 * r.uniform(), 3 * r.uniform(), 3 * r.uniform()}};
                const int a = k % 3;
                q.x[a] = 1.0 + r.below(2);
                if (k % 2) q.x[(a + 1) % 3] = (double)r.below(4);  // on a lattice line
                Q m = q, p = q;
                m.x[a] -= 1e-9;
                p.x[a] += 1e-9;
                pairs.push_back({m, q, "across a Delaunay face (below)"});
                pairs.push_back({q, p, "across a Delaunay face (above)"});
            }
        }
        long double worst = 0;
        for (const Pair& pq : pairs) {
            CAPTURE(pq.what);
            CAPTURE(pq.a.x[0]);
            CAPTURE(pq.a.x[1]);
            CAPTURE(pq.a.x[2]);
            CAPTURE(pq.b.x[0]);
            CAPTURE(pq.b.x[1]);
            CAPTURE(pq.b.x[2]);
            const Result ra = run_query(b, pq.a.x);
            const Result rb = run_query(b, pq.b.x);
            REQUIRE(ra.status == DFFD_OK);
            REQUIRE(rb.status == DFFD_OK);
            const long double d = max_weight_diff(pairs_of(ra), pairs_of(rb));
            CHECK(d <= 1e-6L);
            worst = std::max(worst, d);
        }
        MESSAGE(std::string(family == 0 ? "random" : "lattice") << ": " << pairs.size()
                                                      << " pairs, max weight change = " << (double)worst);
    }
}

TEST_CASE("invariants: scaling the sites and queries by 2^-30 or 2^30 changes no bit of the weights") {
    const std::vector<double> sites = lattice_sites();
    Rng r(3401);
    std::vector<Q> qs;
    for (int k = 0; k < 40; ++k) {
        Q q = uniform_in(r, -0.9, 3.9);
        if (k % 2) q.x[k % 3] = (double)r.below(4);
        qs.push_back(q);
    }
    Sib base;
    build(base, sites);
    std::vector<Result> expected;
    for (const Q& q : qs) expected.push_back(run_query(base, q.x));
    for (int e : {-30, 30}) {
        CAPTURE(e);
        std::vector<double> scaled = sites;
        for (double& x : scaled) x = std::ldexp(x, e);
        Sib b;
        build(b, scaled);
        for (size_t k = 0; k < qs.size(); ++k) {
            CAPTURE(k);
            Q q = qs[k];
            for (double& x : q.x) x = std::ldexp(x, e);
            const Result res = run_query(b, q.x);
            REQUIRE(res.status == DFFD_OK);
            CHECK(res.index == expected[k].index);
            CHECK(res.weight == expected[k].weight);
            CHECK(res.volume == std::ldexp(expected[k].volume, 3 * e));
        }
    }
}

// =============================================================================================
// 4. Outside, boundary, invalid, state.

TEST_CASE("outside or on the hull boundary: DFFD_ERR_OUTSIDE, count 0") {
    // A box hull (random sites inside), the lattice's own hull [0,3]^3 (no corners: the hull
    // faces are lattice squares, all cospherical), and a tetrahedral hull with exact facets.
    std::vector<double> boxed = random_sites(4001);
    std::vector<double> lattice;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) add(lattice, i, j, k);
    std::vector<double> tetra;
    add(tetra, 0, 0, 0);
    add(tetra, 1, 0, 0);
    add(tetra, 0, 1, 0);
    add(tetra, 0, 0, 1);
    Rng r(4002);
    for (int k = 0; k < 20; ++k) {
        const double a = 0.2 * r.uniform(), bb = 0.2 * r.uniform(), c = 0.2 * r.uniform();
        add(tetra, 0.05 + a, 0.05 + bb, 0.05 + c);
    }
    struct Case {
        std::string name;
        const std::vector<double>* sites;
        std::vector<Q> outside;  // all must give DFFD_ERR_OUTSIDE
    };
    std::vector<Case> cases;
    {
        Case c{"box hull", &boxed, {}};
        const double lo = -0.05, hi = 1.05;
        for (int k = 0; k < 12; ++k) {  // on a facet
            Q q = uniform_in(r, 0.0, 1.0);
            q.x[k % 3] = (k & 1) ? hi : lo;
            c.outside.push_back(q);
        }
        for (int k = 0; k < 12; ++k) {  // on an edge
            Q q = uniform_in(r, 0.0, 1.0);
            q.x[k % 3] = (k & 1) ? hi : lo;
            q.x[(k + 1) % 3] = (k & 2) ? hi : lo;
            c.outside.push_back(q);
        }
        for (int k = 0; k < 12; ++k) {  // just outside a facet, and far outside
            Q q = uniform_in(r, 0.0, 1.0);
            q.x[k % 3] = (k & 1) ? std::nextafter(hi, 2.0) : std::nextafter(lo, -2.0);
            c.outside.push_back(q);
            q.x[k % 3] = (k & 1) ? 10.0 : -10.0;
            c.outside.push_back(q);
        }
        c.outside.push_back(Q{{1e300, 0.5, 0.5}});
        c.outside.push_back(Q{{0.5, -1e300, 0.5}});
        c.outside.push_back(Q{{1e300, 1e300, 1e300}});
        c.outside.push_back(Q{{-1e300, -1e300, -1e300}});
        c.outside.push_back(Q{{0.5, 0.5, std::numeric_limits<double>::max()}});
        cases.push_back(c);
    }
    {
        Case c{"lattice hull", &lattice, {}};
        for (int k = 0; k < 12; ++k) {
            Q q = uniform_in(r, 0.0, 3.0);
            q.x[k % 3] = (k & 1) ? 3.0 : 0.0;  // on a facet
            if (k >= 6) q.x[(k + 1) % 3] = (double)r.below(4);  // on a lattice line of the facet
            c.outside.push_back(q);
        }
        for (int k = 0; k < 6; ++k) {  // on a hull edge
            Q q = uniform_in(r, 0.0, 3.0);
            q.x[k % 3] = (k & 1) ? 3.0 : 0.0;
            q.x[(k + 1) % 3] = (k & 2) ? 3.0 : 0.0;
            c.outside.push_back(q);
        }
        c.outside.push_back(Q{{1.5, 1.5, 0.0}});  // centre of a hull square: cospherical tie
        c.outside.push_back(Q{{1e300, 1.5, 1.5}});
        cases.push_back(c);
    }
    {
        Case c{"tetrahedral hull", &tetra, {}};
        c.outside.push_back(Q{{0.25, 0.25, 0.5}});  // on the facet x + y + z = 1, exactly
        c.outside.push_back(Q{{0.5, 0.25, 0.25}});
        c.outside.push_back(Q{{0.125, 0.375, 0.5}});
        c.outside.push_back(Q{{0.5, 0.5, 0.0}});   // on an edge
        c.outside.push_back(Q{{0.0, 0.25, 0.5}});  // on the facet x = 0
        c.outside.push_back(Q{{0.3, 0.0, 0.0}});   // on the edge y = z = 0
        c.outside.push_back(Q{{0.25, 0.25, 0.5000000000000001}});  // just beyond
        c.outside.push_back(Q{{-1e300, 0.1, 0.1}});
        cases.push_back(c);
    }
    for (Case& c : cases) {
        CAPTURE(c.name);
        Sib b;
        build(b, *c.sites);
        for (const Q& q : c.outside) {
            CAPTURE(q.x[0]);
            CAPTURE(q.x[1]);
            CAPTURE(q.x[2]);
            const Result res = run_query(b, q.x);
            CHECK(res.status == DFFD_ERR_OUTSIDE);
        }
        // Interleaved with inside queries (the walk starts from inside and from outside).
        const Q inside = c.sites == &tetra ? Q{{0.2, 0.2, 0.2}} : Q{{0.51, 0.52, 0.53}};
        for (const Q& q : c.outside) {
            CHECK(run_query(b, inside.x).status == DFFD_OK);
            CHECK(run_query(b, q.x).status == DFFD_ERR_OUTSIDE);
        }
        CHECK(b.s.stats.outside == 2 * c.outside.size());
    }
}

TEST_CASE("invalid queries and state: NaN / Inf, NULL pointers, before build") {
    const std::vector<double> sites = random_sites(4101);
    dffd_sibson_limits l;
    dffd_sibson_limits_default(&l, 68);
    Sib b;
    init_only(b, l);
    b.n = 68;
    const double inside[3] = {0.5, 0.5, 0.5};
    CHECK(run_query(b, inside).status == DFFD_ERR_STATE);  // initialised, not built
    b.status = dffd_sibson_build(&b.s, sites.data(), 68);
    REQUIRE(b.status == DFFD_OK);
    CHECK(run_query(b, inside).status == DFFD_OK);
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const double bad[][3] = {{nan, 0.5, 0.5}, {0.5, nan, 0.5}, {0.5, 0.5, nan}, {inf, 0.5, 0.5},
                             {0.5, -inf, 0.5}, {0.5, 0.5, inf}, {nan, nan, nan}};
    for (const auto& q : bad) {
        CAPTURE(q[0]);
        CAPTURE(q[1]);
        CAPTURE(q[2]);
        CHECK(run_query(b, q).status == DFFD_ERR_INVALID_ARGUMENT);
    }
    uint32_t idx[68], count = 7;
    double w[68], vol = 3;
    CHECK(dffd_sibson_query(nullptr, inside, idx, w, 68, &count, &vol) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_sibson_query(&b.s, nullptr, idx, w, 68, &count, &vol) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_sibson_query(&b.s, inside, nullptr, w, 68, &count, &vol) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_sibson_query(&b.s, inside, idx, nullptr, 68, &count, &vol) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_sibson_query(&b.s, inside, idx, w, 68, nullptr, &vol) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_sibson_query(&b.s, inside, idx, w, 68, &count, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_sibson_build(nullptr, sites.data(), 68) == DFFD_ERR_INVALID_ARGUMENT);
    // A failed build (a NaN site) leaves the object unbuilt: queries report the state.
    std::vector<double> broken = sites;
    broken[10] = nan;
    CHECK(dffd_sibson_build(&b.s, broken.data(), 68) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(run_query(b, inside).status == DFFD_ERR_STATE);
    // Degenerate sites (all coplanar): no triangulation, no queries.
    std::vector<double> flat;
    for (int k = 0; k < 10; ++k) add(flat, k % 3, k / 3, 0);
    CHECK(dffd_sibson_build(&b.s, flat.data(), 10) == DFFD_ERR_DEGENERATE);
    CHECK(run_query(b, inside).status == DFFD_ERR_STATE);
    // Rebuilt: fine again.
    REQUIRE(dffd_sibson_build(&b.s, sites.data(), 68) == DFFD_OK);
    CHECK(run_query(b, inside).status == DFFD_OK);
    // A zeroed, never initialised object.
    dffd_sibson zero;
    std::memset(&zero, 0, sizeof zero);
    CHECK(dffd_sibson_build(&zero, sites.data(), 68) == DFFD_ERR_STATE);
    CHECK(dffd_sibson_query(&zero, inside, idx, w, 68, &count, &vol) == DFFD_ERR_STATE);
    // Invalid limits.
    dffd_sibson_limits bad_l = l;
    bad_l.max_neighbors = 0;
    CHECK(dffd_sibson_size(&bad_l) == 0);
    bad_l.max_neighbors = 1025;
    CHECK(dffd_sibson_size(&bad_l) == 0);
    test_util::ArenaBuffer mem(dffd_sibson_size(&l));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_sibson s2;
    CHECK(dffd_sibson_init(&s2, &a, &bad_l) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(a.used == 0);
}

// =============================================================================================
// 5. Capacity and memory.

TEST_CASE("capacity sweep: max_neighbors, max_cavity and the query's capacity") {
    const uint64_t seed = 5012;  // its queries need a larger cavity than its build
    CAPTURE(seed);
    const std::vector<double> sites = random_sites(seed);
    Rng r(seed + 500);  // the queries' stream, not the sites'
    std::vector<Q> qs;
    for (int k = 0; k < 120; ++k) qs.push_back(uniform_in(r, -0.049, 1.049));
    for (int k = 0; k < 8; ++k) qs.push_back(Q{{sites[3 * k], sites[3 * k + 1], sites[3 * k + 2]}});
    Sib ample;
    build(ample, sites);
    std::vector<Result> expected;
    for (const Q& q : qs) {
        expected.push_back(run_query(ample, q.x));
        REQUIRE(expected.back().status == DFFD_OK);
    }
    const uint32_t need_nb = ample.s.stats.max_neighbors_seen;
    const uint32_t need_cav = ample.s.stats.max_cavity_seen;
    MESSAGE("random 68: " << qs.size() << " queries need " << need_nb << " neighbours, a cavity of " << need_cav);
    REQUIRE(need_nb >= 8);
    REQUIRE(need_nb < 68);

    // Every query: the ample answer, bit for bit, or DFFD_ERR_CAPACITY.
    auto sweep = [&](const dffd_sibson_limits& l, bool expect_failure) {
        Sib b;
        build(b, sites, l);
        if (b.status == DFFD_ERR_CAPACITY) return false;  // the triangulation itself did not fit
        REQUIRE(b.status == DFFD_OK);
        int failures = 0;
        for (size_t k = 0; k < qs.size(); ++k) {
            CAPTURE(k);
            const Result res = run_query(b, qs[k].x);
            if (res.status == DFFD_ERR_CAPACITY) {
                ++failures;
                continue;
            }
            CHECK(same_bits(res, expected[k]));
        }
        if (expect_failure) CHECK(failures > 0);
        else CHECK(failures == 0);
        return true;
    };
    for (uint32_t nb = 1; nb <= need_nb; ++nb) {
        CAPTURE(nb);
        dffd_sibson_limits l;
        dffd_sibson_limits_default(&l, 68);
        l.max_neighbors = nb;
        CHECK(sweep(l, nb < need_nb));
    }
    uint32_t built_from = 0;
    for (uint32_t cav = 1; cav <= need_cav; ++cav) {
        CAPTURE(cav);
        dffd_sibson_limits l;
        dffd_sibson_limits_default(&l, 68);
        l.max_cavity = cav;
        const bool built = sweep(l, cav < need_cav);
        if (built && !built_from) built_from = cav;
        if (built_from) CHECK(built);  // once the triangulation fits, it keeps fitting
    }
    CHECK(built_from >= 1);
    CHECK(built_from < need_cav);  // some limits exercised the query's own cavity check
    MESSAGE("the triangulation needs a cavity of " << built_from);

    // The caller's capacity: below the neighbour count fails, at it succeeds.
    for (size_t k = 0; k < qs.size(); ++k) {
        CAPTURE(k);
        const uint32_t c = (uint32_t)expected[k].index.size();
        CHECK(run_query(ample, qs[k].x, c - 1).status == DFFD_ERR_CAPACITY);
        if (c > 2) CHECK(run_query(ample, qs[k].x, 1).status == DFFD_ERR_CAPACITY);
        CHECK(same_bits(run_query(ample, qs[k].x, c), expected[k]));
    }
}

TEST_CASE("arena: the size query is exact, smaller buffers and failed carves fail at init") {
    const std::vector<double> sites = random_sites(5101);
    dffd_sibson_limits l;
    dffd_sibson_limits_default(&l, 68);
    const size_t need = dffd_sibson_size(&l);
    REQUIRE(need > 0);
    // Buffers one byte larger than needed so that a misaligned start can be tried too.
    test_util::ArenaBuffer mem(need + DFFD_ARENA_ALIGN);
    REQUIRE(((uintptr_t)mem.data() & (DFFD_ARENA_ALIGN - 1)) == 0);
    std::vector<size_t> sizes;
    for (size_t bytes = 0; bytes < 256; ++bytes) sizes.push_back(bytes);
    for (size_t bytes = 256; bytes + 256 < need; bytes += need / 700 + 1) sizes.push_back(bytes);
    for (size_t bytes = need - 256; bytes <= need; ++bytes) sizes.push_back(bytes);
    for (size_t bytes : sizes) {
        CAPTURE(bytes);
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), bytes);
        dffd_sibson s;
        const dffd_status st = dffd_sibson_init(&s, &a, &l);
        CHECK(st == (bytes < need ? DFFD_ERR_CAPACITY : DFFD_OK));
        if (st != DFFD_OK) CHECK(a.used == 0);  // released what it had carved
        else CHECK(a.used == need);
    }
    {  // A misaligned buffer costs at most DFFD_ARENA_ALIGN - 1 bytes more.
        dffd_arena a;
        dffd_arena_init(&a, mem.data() + 1, need + DFFD_ARENA_ALIGN - 1);
        dffd_sibson s;
        CHECK(dffd_sibson_init(&s, &a, &l) == DFFD_OK);
    }
    // Fault injection at every carve; the number of carves read off a measuring arena.
    dffd_arena measure;
    dffd_arena_init_measure(&measure);
    dffd_sibson probe;
    REQUIRE(dffd_sibson_init(&probe, &measure, &l) == DFFD_OK);
    CHECK(measure.high_water == need);
    const uint32_t carves = measure.carves;
    CHECK(carves >= 6);  // the triangulation's arrays and the five of sibson
    MESSAGE("dffd_sibson_size(68 sites, default limits) = " << need << " bytes in " << carves << " carves");
    const double q[3] = {0.4, 0.5, 0.6};
    for (uint32_t k = 1; k <= carves + 1; ++k) {
        CAPTURE(k);
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), need);
        a.fail_at_carve = k;
        Sib b;  // not through init_only: the failure is the point
        const dffd_status st = dffd_sibson_init(&b.s, &a, &l);
        CHECK(st == (k <= carves ? DFFD_ERR_CAPACITY : DFFD_OK));
        if (st != DFFD_OK) {
            CHECK(a.used == 0);
            // A fresh init of the same object in the same arena then works end to end.
            a.fail_at_carve = 0;
            REQUIRE(dffd_sibson_init(&b.s, &a, &l) == DFFD_OK);
        }
        b.n = 68;
        REQUIRE(dffd_sibson_build(&b.s, sites.data(), 68) == DFFD_OK);
        CHECK(run_query(b, q).status == DFFD_OK);
    }
}

// =============================================================================================
// 6. Determinism.

TEST_CASE("determinism: same queries, same bits; in a fresh object; in any order") {
    for (int family = 0; family < 3; ++family) {
        const uint64_t seed = 6001 + (uint64_t)family;
        CAPTURE(family);
        CAPTURE(seed);
        Rng r(seed + 500);  // the queries' stream, not the sites'
        const std::vector<double> sites = family == 0 ? random_sites(seed)
                                          : family == 1 ? clustered_sites(seed)
                                                        : lattice_sites();
        const double lo = family == 0 ? -0.05 : family == 1 ? -0.1 : -1, hi = family == 0 ? 1.05 : family == 1 ? 1.1 : 4;
        std::vector<Q> qs;
        for (int k = 0; k < 150; ++k) qs.push_back(uniform_in(r, lo, hi));
        for (int k = 0; k < 10; ++k) {
            Q q = uniform_in(r, lo, hi);
            q.x[k % 3] = 2 * hi;  // outside
            qs.push_back(q);
        }
        Sib a;
        build(a, sites);
        std::vector<Result> first;
        for (const Q& q : qs) first.push_back(run_query(a, q.x));
        Sib fresh;
        build(fresh, sites);
        std::vector<uint32_t> order(qs.size());
        for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
        for (int pass = 0; pass < 4; ++pass) {
            CAPTURE(pass);
            if (pass == 2) std::reverse(order.begin(), order.end());
            if (pass == 3)
                for (uint32_t i = (uint32_t)order.size() - 1; i > 0; --i) std::swap(order[i], order[r.below(i + 1)]);
            Sib& b = pass == 0 ? a : fresh;
            for (uint32_t i : order) {
                CAPTURE(i);
                CHECK(same_bits(run_query(b, qs[i].x), first[i]));
            }
        }
    }
}

TEST_CASE("determinism: queries on Delaunay faces and edges do not depend on the walk's start") {
    // Lattice + corners, queries on lattice planes and lines (Delaunay faces and edges), each
    // alone in a fresh object and after a random other query in a second object.
    const std::vector<double> sites = lattice_sites();
    Rng r(6101);
    Sib a, b;
    build(a, sites);
    build(b, sites);
    int differing = 0, total = 0;
    long double worst = 0;
    for (int k = 0; k < 100; ++k) {
        Q q{{3 * r.uniform(), 3 * r.uniform(), 3 * r.uniform()}};
        q.x[k % 3] = (double)r.below(4);
        if (k % 2) q.x[(k + 1) % 3] = (double)r.below(4);
        const Q other = uniform_in(r, -0.9, 3.9);
        const Result ra = run_query(a, q.x);
        run_query(b, other.x);
        const Result rb = run_query(b, q.x);
        REQUIRE(ra.status == DFFD_OK);
        REQUIRE(rb.status == DFFD_OK);
        ++total;
        if (!same_bits(ra, rb)) ++differing;
        worst = std::max(worst, max_weight_diff(pairs_of(ra), pairs_of(rb)));
    }
    CAPTURE(differing);
    CAPTURE(total);
    CHECK(worst <= 1e-14L);  // the same up to rounding
    CHECK(differing == 0);   // and bit for bit
}

// =============================================================================================
// Regressions: the smallest inputs found for the failures above, named after the bug.

TEST_CASE("regression: weights 1e-12 from a site among cospherical sites (sliver new tetrahedra)") {
    // Sites: (0,0,0), (0,1,0) and the corners of [-1,2]^3 (10 sites; the corners and the two
    // sites are cospherical in many ways). The query sits 1e-12 from site 0, so some tetrahedra
    // q forms with the cavity's boundary faces are slivers (nearly coplanar and cocircular):
    // their circumcentres, computed in double relative to q, carry errors of about
    // 2^-53 / 1e-12. CGAL 5.5.1 (Epeck, exact) gives u_0 = 0.99999999999783173 and
    // vol(V+(q)) = 4.4583333333390005; the half-space reference agrees with it to 1e-16.
    std::vector<double> sites;
    add(sites, 0, 0, 0);
    add(sites, 0, 1, 0);
    add_cube_corners(sites, -1, 2);
    Sib b;
    build(b, sites);
    for (double d : {1e-8, 1e-10, 1e-12, 1e-14}) {
        CAPTURE(d);
        const Q q{{0, d, d}};
        Agreement agg;
        compare_with_reference(b, sites, q, agg, "1e-8 .. 1e-14 from site 0");
        MESSAGE("d = " << d << ": max |dw| vs the reference = " << (double)agg.max_weight);
    }
    const Q q{{0, 1e-12, 1e-12}};
    const Result r = run_query(b, q.x);
    REQUIRE(r.status == DFFD_OK);
    REQUIRE(r.index[0] == 0);
    CHECK(std::fabs(r.weight[0] - 0.99999999999783173) <= 1e-9);
    CHECK(std::fabs(r.volume - 4.4583333333390005) <= 1e-9 * 4.5);
}

TEST_CASE("regression: result bits depend on the walk's start for a query on a Delaunay edge") {
    // Sites: the unit cube's corners and the corners of [-1,2]^3 (16 sites). The query lies on
    // the cube edge x = y = 0. Alone, the walk ends in one of the tetrahedra around that edge;
    // after another query it ends in another, the (exact, identical) conflict cavity is then
    // searched in another order and the stolen volumes are summed in another order.
    std::vector<double> sites;
    add_cube_corners(sites, 0, 1);
    add_cube_corners(sites, -1, 2);
    const Q q{{0, 0, 0.06596019314557644}};
    const Q other{{-0.83717069199307836, -0.008240096821591214, -0.75378222612389578}};
    Sib a, b;
    build(a, sites);
    build(b, sites);
    const Result alone = run_query(a, q.x);
    REQUIRE(run_query(b, other.x).status == DFFD_OK);
    const Result after = run_query(b, q.x);
    REQUIRE(alone.status == DFFD_OK);
    REQUIRE(after.status == DFFD_OK);
    CAPTURE(alone.volume);
    CAPTURE(after.volume);
    CHECK(max_weight_diff(pairs_of(alone), pairs_of(after)) <= 1e-14L);
    CHECK(same_bits(alone, after));
}

TEST_CASE("regression: weights that break linear precision are refused, not returned (fuzz_geometry)") {
    // fuzz_geometry: q, the rounded midpoint of two sites whose segment is a hull edge, lies
    // strictly inside the hull by a rounding error. V+(q) then reaches some 1e24 x the sites'
    // extent, its volumes cancel, and the weights came back with DFFD_OK but off by whole
    // percents: sum_i u_i (P_i - q) was 11.7 for neighbours up to 128 away.
    const double c = 0.05514705882352941, e = 0.00390625;
    const std::vector<double> sites = {c, c, c,
                                       c, c, c,
                                       c, c, c,
                                       25.598575367647058, 0.00390625016298145, 0.003906261187876287,
                                       e, e, e,
                                       0.00390625093041308, e, e,
                                       e, e, 0.00610351655541308,
                                       e, e, e,
                                       128, 128, 128};
    Sib b;
    build(b, sites);
    REQUIRE(b.status == DFFD_OK);
    double q[3];
    for (int k = 0; k < 3; ++k) q[k] = 0.5 * sites[6 + k] + 0.5 * sites[9 + k];
    const Result r = run_query(b, q);
    CAPTURE(r.status);
    CHECK((r.status == DFFD_ERR_NUMERIC || r.status == DFFD_ERR_OUTSIDE || r.status == DFFD_OK));
    if (r.status == DFFD_OK) {
        // Only if accurate: linear precision to 1e-6 of the farthest neighbour.
        double d[3] = {0, 0, 0}, reach = 0;
        for (size_t i = 0; i < r.index.size(); ++i)
            for (int k = 0; k < 3; ++k) {
                d[k] += r.weight[i] * (sites[3 * r.index[i] + k] - q[k]);
                reach = std::max(reach, std::fabs(sites[3 * r.index[i] + k] - q[k]));
            }
        for (int k = 0; k < 3; ++k) CHECK(std::fabs(d[k]) <= 1e-6 * reach);
    }
}
