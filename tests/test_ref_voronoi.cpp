// Tests of the Voronoi / Sibson reference itself (tests/ref_voronoi.*): clipping primitives,
// closed forms (lattice cells, trilinear weights of a box's corners), invariants over seeded
// random families, an independent second computation of the stolen volumes, and agreement
// with CGAL's exact Sibson coordinates (tests/data/sibson_ref/).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ref_voronoi.h"
#include "test_util.h"

namespace {

using Weights = std::vector<std::pair<uint32_t, long double>>;

long double weight_of(const Weights& w, uint32_t i) {
    for (const auto& p : w)
        if (p.first == i) return p.second;
    return 0;
}

// Largest |a_i - b_i| over the union of indices (a missing index counts as weight 0).
long double max_weight_diff(const Weights& a, const Weights& b) {
    long double m = 0;
    for (const auto& p : a) m = std::max(m, std::fabs(p.second - weight_of(b, p.first)));
    for (const auto& p : b) m = std::max(m, std::fabs(p.second - weight_of(a, p.first)));
    return m;
}

void push(std::vector<double>& xyz, double x, double y, double z) {
    xyz.push_back(x);
    xyz.push_back(y);
    xyz.push_back(z);
}

// A random point, drawn x, then y, then z: as the arguments of push(xyz, rng.uniform(), ...)
// the draws would come in an unspecified order (GCC for x86-64 and for AArch64 differ), and the
// test data would not be the same on every machine.
void push_uniform(std::vector<double>& xyz, test_util::Rng& rng) {
    const double x = rng.uniform(), y = rng.uniform(), z = rng.uniform();
    push(xyz, x, y, z);
}
void push_normal(std::vector<double>& xyz, test_util::Rng& rng, double centre, double sigma) {
    const double x = centre + sigma * rng.normal(), y = centre + sigma * rng.normal(),
                 z = centre + sigma * rng.normal();
    push(xyz, x, y, z);
}

// The 8 corners of [lo, hi]^3, corner k = (bit0 ? hi : lo, bit1 ..., bit2 ...).
void push_corners(std::vector<double>& xyz, double lo, double hi) {
    for (int k = 0; k < 8; ++k) push(xyz, (k & 1) ? hi : lo, (k & 2) ? hi : lo, (k & 4) ? hi : lo);
}

// Checks the invariants every Sibson coordinate vector must satisfy: positive weights sorted by
// index, partition of unity (1e-12) and linear precision (1e-12 x extent).
void check_invariants(const std::vector<double>& sites, const double q[3], const Weights& w,
                      double extent) {
    long double sum = 0, lx = 0, ly = 0, lz = 0;
    uint32_t prev = 0;
    bool first = true;
    for (const auto& p : w) {
        CHECK(p.second > 0);
        CHECK(p.second <= 1.0L + 1e-15L);
        if (!first) CHECK(p.first > prev);
        prev = p.first;
        first = false;
        sum += p.second;
        lx += p.second * ((long double)sites[3 * p.first] - q[0]);
        ly += p.second * ((long double)sites[3 * p.first + 1] - q[1]);
        lz += p.second * ((long double)sites[3 * p.first + 2] - q[2]);
    }
    CHECK(std::fabs(sum - 1) < 1e-12L);
    CHECK(std::fabs(lx) < 1e-12L * extent);
    CHECK(std::fabs(ly) < 1e-12L * extent);
    CHECK(std::fabs(lz) < 1e-12L * extent);
}

// Point files: "x y z" per line, '#' lines are comments.
std::vector<double> read_points(const std::string& path) {
    std::vector<double> xyz;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        double x, y, z;
        if (ls >> x >> y >> z) push(xyz, x, y, z);
    }
    return xyz;
}

struct CgalRow {
    int status = 0;
    long double volume = 0;
    Weights w;
};

// "q status n volume idx_1 w_1 ... idx_n w_n", '#' lines are comments.
std::vector<CgalRow> read_cgal(const std::string& path) {
    std::vector<CgalRow> rows;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        size_t q = 0, n = 0;
        CgalRow r;
        double vol = 0;
        ls >> q >> r.status >> n >> vol;
        r.volume = vol;
        REQUIRE(q == rows.size());
        for (size_t k = 0; k < n; ++k) {
            uint32_t idx = 0;
            double wk = 0;
            ls >> idx >> wk;
            r.w.push_back({idx, (long double)wk});
        }
        REQUIRE(!ls.fail());
        rows.push_back(r);
    }
    return rows;
}

}  // namespace

TEST_CASE("clip: box volumes and single cuts") {
    using refvor::Vec3;
    refvor::Polyhedron box = refvor::make_box({0, 0, 0}, {1, 2, 3});
    CHECK(refvor::volume(box) == doctest::Approx(6.0).epsilon(1e-18));
    CHECK(refvor::vertex_count(box) == 8);

    refvor::Polyhedron cube = refvor::make_box({0, 0, 0}, {1, 1, 1});
    SUBCASE("half") {
        CHECK(refvor::clip(cube, {1, 0, 0}, 0.5L) == refvor::ClipResult::cut);
        CHECK(std::fabs(refvor::volume(cube) - 0.5L) < 1e-18L);
        CHECK(refvor::vertex_count(cube) == 8);
    }
    SUBCASE("corner tetrahedron") {
        // x + y + z <= 2.5 cuts off a corner tetrahedron with legs 1/2.
        CHECK(refvor::clip(cube, {1, 1, 1}, 2.5L) == refvor::ClipResult::cut);
        CHECK(std::fabs(refvor::volume(cube) - (1.0L - 1.0L / 48)) < 1e-18L);
        CHECK(refvor::vertex_count(cube) == 10);
        // x + y + z >= 2 passes through three cube vertices: a frustum between two triangles.
        CHECK(refvor::clip(cube, {-1, -1, -1}, -2.0L) == refvor::ClipResult::cut);
        CHECK(std::fabs(refvor::volume(cube) - (1.0L / 6 - 1.0L / 48)) < 1e-18L);
        CHECK(refvor::vertex_count(cube) == 6);
    }
    SUBCASE("through an edge and through vertices exactly") {
        CHECK(refvor::clip(cube, {1, 1, 0}, 1.0L) == refvor::ClipResult::cut);  // diagonal
        CHECK(std::fabs(refvor::volume(cube) - 0.5L) < 1e-18L);
        CHECK(refvor::vertex_count(cube) == 6);  // a triangular prism
        CHECK(refvor::clip(cube, {1, 0, 0}, 1.0L) == refvor::ClipResult::unchanged);
        CHECK(refvor::clip(cube, {0, 0, 1}, 1.0L) == refvor::ClipResult::unchanged);
    }
    SUBCASE("unchanged, touching, emptied") {
        CHECK(refvor::clip(cube, {1, 0, 0}, 2.0L) == refvor::ClipResult::unchanged);
        CHECK(refvor::clip(cube, {1, 0, 0}, 1.0L) == refvor::ClipResult::unchanged);
        CHECK(refvor::clip(cube, {0, 0, 0}, -1.0L) == refvor::ClipResult::unchanged);
        CHECK(std::fabs(refvor::volume(cube) - 1) < 1e-18L);
        CHECK(refvor::clip(cube, {1, 0, 0}, 0.0L) == refvor::ClipResult::emptied);  // face only
        CHECK(cube.empty());
        CHECK(refvor::volume(cube) == 0);
    }
}

TEST_CASE("clip: a random plane and its complement split the volume") {
    using refvor::Vec3;
    for (uint64_t seed = 1; seed <= 40; ++seed) {
        CAPTURE(seed);
        test_util::Rng rng(seed);
        refvor::Polyhedron p = refvor::make_box({-1, -1, -1}, {1, 1, 1});
        // A random convex polyhedron: planes tangent to spheres of radius 0.5..1 around 0.
        for (int k = 0; k < 12; ++k) {
            const Vec3 n{rng.normal(), rng.normal(), rng.normal()};
            const long double len = std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
            refvor::clip(p, n, (0.5L + 0.5L * rng.uniform()) * len);
        }
        const long double v = refvor::volume(p);
        REQUIRE(v > 0.5L);  // contains the ball of radius 0.5
        CHECK(v < 8.0L);
        for (int k = 0; k < 10; ++k) {
            const Vec3 n{rng.normal(), rng.normal(), rng.normal()};
            const long double d = 0.6L * (rng.uniform() - 0.5);
            refvor::Polyhedron a = p, b = p;
            refvor::clip(a, n, d);
            refvor::clip(b, {-n.x, -n.y, -n.z}, -d);
            CHECK(std::fabs(refvor::volume(a) + refvor::volume(b) - v) < 1e-17L);
        }
    }
}

TEST_CASE("voronoi cells: lattice cells are unit cubes") {
    std::vector<double> sites;
    for (int x = 0; x < 5; ++x)
        for (int y = 0; y < 5; ++y)
            for (int z = 0; z < 5; ++z) push(sites, x, y, z);
    const size_t n = sites.size() / 3;
    {
        const double lo[3] = {-0.5, -0.5, -0.5}, hi[3] = {4.5, 4.5, 4.5};
        for (size_t i = 0; i < n; ++i) {
            CAPTURE(i);
            const refvor::Polyhedron c = refvor::voronoi_cell(sites, i, lo, hi);
            CHECK(std::fabs(refvor::volume(c) - 1) < 1e-15L);
            CHECK(refvor::vertex_count(c) == 8);
        }
    }
    {
        // A larger box: interior cells stay unit cubes, boundary cells grow, the sum is the box.
        const double lo[3] = {-2, -1, -3}, hi[3] = {6, 7, 5};
        long double sum = 0;
        for (size_t i = 0; i < n; ++i) {
            CAPTURE(i);
            const long double v = refvor::voronoi_cell_volume(sites, i, lo, hi);
            const double* s = &sites[3 * i];
            bool interior = true;
            for (int k = 0; k < 3; ++k) interior = interior && s[k] > 0 && s[k] < 4;
            if (interior) CHECK(std::fabs(v - 1) < 1e-15L);
            CHECK(v >= 1 - 1e-15L);
            sum += v;
        }
        CHECK(std::fabs(sum - 512) < 1e-12L);
    }
}

TEST_CASE("voronoi cells: random sites' cells tile the box") {
    for (uint64_t seed = 11; seed <= 13; ++seed) {
        CAPTURE(seed);
        test_util::Rng rng(seed);
        std::vector<double> sites;
        const bool clustered = seed == 13;
        for (int k = 0; k < 200; ++k) {
            if (clustered) push_normal(sites, rng, 0.5, 0.05);
            else push_uniform(sites, rng);
        }
        const double lo[3] = {-0.25, -0.125, -0.5}, hi[3] = {1.25, 1.125, 1.5};
        const long double box = 1.5L * 1.25L * 2.0L;
        long double sum = 0, smallest = box;
        for (size_t i = 0; i < sites.size() / 3; ++i) {
            const long double v = refvor::voronoi_cell_volume(sites, i, lo, hi);
            CHECK(v > 0);
            smallest = std::min(smallest, v);
            sum += v;
        }
        CHECK(std::fabs(sum - box) < 1e-13L * box);
        INFO("smallest cell " << (double)smallest);
    }
    // A duplicated site: the copy of lower index owns the cell.
    std::vector<double> sites;
    push_corners(sites, 0, 1);
    push(sites, 0.5, 0.5, 0.5);
    push(sites, 0.5, 0.5, 0.5);
    const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    CHECK(refvor::voronoi_cell_volume(sites, 8, lo, hi) > 0);
    CHECK(refvor::voronoi_cell_volume(sites, 9, lo, hi) == 0);
    long double sum = 0;
    for (size_t i = 0; i < 10; ++i) sum += refvor::voronoi_cell_volume(sites, i, lo, hi);
    CHECK(std::fabs(sum - 1) < 1e-15L);
}

TEST_CASE("sibson: the corners of a box give the trilinear weights") {
    std::vector<double> sites;
    push_corners(sites, -1, 1);
    Weights w;
    long double vol = 0;
    const double centre[3] = {0, 0, 0};
    REQUIRE(refvor::sibson_reference(sites, centre, w, &vol));
    CHECK(std::fabs(vol - 4.5L) < 1e-15L);  // the octahedron |x| + |y| + |z| <= 3/2
    REQUIRE(w.size() == 8);
    for (const auto& p : w) CHECK(std::fabs(p.second - 0.125L) < 1e-15L);

    test_util::Rng rng(7);
    for (int k = 0; k < 100; ++k) {
        CAPTURE(k);
        const double q[3] = {1.98 * rng.uniform() - 0.99, 1.98 * rng.uniform() - 0.99,
                             1.98 * rng.uniform() - 0.99};
        CAPTURE(q[0]);
        CAPTURE(q[1]);
        CAPTURE(q[2]);
        REQUIRE(refvor::sibson_reference(sites, q, w, &vol));
        for (uint32_t c = 0; c < 8; ++c) {
            long double t = 1;
            for (int a = 0; a < 3; ++a)
                t *= ((c >> a) & 1) ? (1 + (long double)q[a]) / 2 : (1 - (long double)q[a]) / 2;
            CHECK(std::fabs(weight_of(w, c) - t) < 1e-13L);
        }
    }
    // On the hull boundary (a face, an edge) and outside: no coordinates.
    const double on_face[3] = {1, 0.25, -0.5}, on_edge[3] = {1, -1, 0.3}, out[3] = {1.5, 0, 0};
    CHECK_FALSE(refvor::sibson_reference(sites, on_face, w, &vol));
    CHECK(w.empty());
    CHECK_FALSE(refvor::sibson_reference(sites, on_edge, w, &vol));
    CHECK_FALSE(refvor::sibson_reference(sites, out, w, &vol));
    // At a corner: weight 1 there.
    const double corner[3] = {1, 1, -1};
    REQUIRE(refvor::sibson_reference(sites, corner, w, &vol));
    REQUIRE(w.size() == 1);
    CHECK(w[0].first == 3);
    CHECK(w[0].second == 1);
}

TEST_CASE("sibson: invariants on random sites") {
    for (uint64_t seed = 21; seed <= 24; ++seed) {
        CAPTURE(seed);
        test_util::Rng rng(seed);
        // 60 sites in [0,1]^3 (uniform or clustered) or a 4x4x4 grid (cospherical
        // everywhere), plus the corners of [-0.05, 1.05]^3 so [0,1]^3 is inside the hull.
        std::vector<double> sites;
        if (seed == 23) {
            for (int x = 0; x < 4; ++x)
                for (int y = 0; y < 4; ++y)
                    for (int z = 0; z < 4; ++z) push(sites, x / 3.0, y / 3.0, z / 3.0);
        } else {
            for (int k = 0; k < 60; ++k) {
                if (seed == 22) push_normal(sites, rng, 0.5, 0.1);
                else push_uniform(sites, rng);
            }
        }
        push_corners(sites, -0.05, 1.05);
        const size_t n = sites.size() / 3;
        Weights w;
        long double vol = 0;
        for (int k = 0; k < 60; ++k) {
            CAPTURE(k);
            double q[3] = {rng.uniform(), rng.uniform(), rng.uniform()};
            if (seed == 23 && k < 10) {  // grid queries: on lattice faces, edges, centres
                for (int a = 0; a < 3; ++a) q[a] = (double)rng.below(7) / 6.0;
            }
            CAPTURE(q[0]);
            CAPTURE(q[1]);
            CAPTURE(q[2]);
            REQUIRE(refvor::sibson_reference(sites, q, w, &vol));
            CHECK(vol > 0);
            check_invariants(sites, q, w, 1.1);
        }
        // At every site: weight 1 there.
        for (size_t i = 0; i < n; i += 7) {
            CAPTURE(i);
            REQUIRE(refvor::sibson_reference(sites, &sites[3 * i], w, &vol));
            REQUIRE(w.size() == 1);
            CHECK(w[0].first == i);
            CHECK(w[0].second == 1);
        }
        // Outside the corners' box: no coordinates.
        for (int k = 0; k < 10; ++k) {
            const double q[3] = {rng.uniform(), 1.06 + rng.uniform(), rng.uniform()};
            CHECK_FALSE(refvor::sibson_reference(sites, q, w, &vol));
        }
    }
}

TEST_CASE("sibson: inside / outside a tetrahedral hull") {
    // Hull: the tetrahedron x, y, z >= 0, x + y + z <= 1; the bounding box is [0,1]^3, so
    // queries in the box but beyond the slanted face must be caught by the unbounded cell.
    for (uint64_t seed = 31; seed <= 32; ++seed) {
        CAPTURE(seed);
        test_util::Rng rng(seed);
        std::vector<double> sites;
        push(sites, 0, 0, 0);
        push(sites, 1, 0, 0);
        push(sites, 0, 1, 0);
        push(sites, 0, 0, 1);
        for (int k = 0; k < 30; ++k) {
            double b[4], s = 0;
            for (double& x : b) s += (x = 0.05 + rng.uniform());
            push(sites, b[1] / s, b[2] / s, b[3] / s);
        }
        Weights w;
        long double vol = 0;
        int inside = 0, outside = 0;
        for (int k = 0; k < 80; ++k) {
            CAPTURE(k);
            const double q[3] = {rng.uniform(), rng.uniform(), rng.uniform()};
            const double t = q[0] + q[1] + q[2];
            if (std::fabs(t - 1) < 1e-3) continue;
            CAPTURE(q[0]);
            CAPTURE(q[1]);
            CAPTURE(q[2]);
            const bool ok = refvor::sibson_reference(sites, q, w, &vol);
            CHECK(ok == (t < 1));
            if (ok) {
                ++inside;
                check_invariants(sites, q, w, 1.0);
            } else {
                ++outside;
                CHECK(w.empty());
            }
        }
        CHECK(inside > 5);
        CHECK(outside > 5);
        // Exactly on the slanted face (these sums are exact in binary): outside.
        const double on1[3] = {0.25, 0.25, 0.5}, on2[3] = {0.125, 0.375, 0.5};
        CHECK_FALSE(refvor::sibson_reference(sites, on1, w, &vol));
        CHECK_FALSE(refvor::sibson_reference(sites, on2, w, &vol));
        // Just inside it (distance about 1e-4 / sqrt(3)): a huge but bounded cell.
        const double near1[3] = {0.25, 0.25, 0.5 - 1e-4};
        REQUIRE(refvor::sibson_reference(sites, near1, w, &vol));
        check_invariants(sites, near1, w, 1.0);
        const double beyond[3] = {0.25, 0.25, 0.5 + 1e-4};
        CHECK_FALSE(refvor::sibson_reference(sites, beyond, w, &vol));
    }
}

TEST_CASE("sibson: stolen volumes agree with cell volumes before and after inserting q") {
    // vol(V+(q) ∩ V(s_i)) = vol(V(s_i) ∩ B) - vol(V'(s_i) ∩ B) for a box B containing V+(q),
    // with V' the cells among the sites and q: a second computation through a different path.
    test_util::Rng rng(41);
    std::vector<double> sites;
    for (int k = 0; k < 40; ++k) push_uniform(sites, rng);
    push_corners(sites, -0.05, 1.05);
    const size_t n = sites.size() / 3;
    for (int k = 0; k < 6; ++k) {
        CAPTURE(k);
        const double q[3] = {rng.uniform(), rng.uniform(), rng.uniform()};
        Weights w;
        long double vol = 0;
        REQUIRE(refvor::sibson_reference(sites, q, w, &vol));
        std::vector<double> with_q = sites;
        push(with_q, q[0], q[1], q[2]);
        // B: [-3, 4]^3, grown where V+(q) (built in a far larger box, in q's frame) reaches
        // within 1 of it. A query near the hull has a long cell: here up to x = -3.05.
        double lo[3] = {-3, -3, -3}, hi[3] = {4, 4, 4};
        const double far_lo[3] = {-1e3, -1e3, -1e3}, far_hi[3] = {1e3, 1e3, 1e3};
        for (const auto& face : refvor::voronoi_cell(with_q, n, far_lo, far_hi).faces)
            for (const refvor::Vec3& v : face) {
                const double x[3] = {(double)v.x + q[0], (double)v.y + q[1], (double)v.z + q[2]};
                for (int a = 0; a < 3; ++a) {
                    REQUIRE(std::fabs(x[a]) < 900);  // bounded: q is inside the hull
                    lo[a] = std::min(lo[a], std::floor(x[a] - 1));
                    hi[a] = std::max(hi[a], std::ceil(x[a] + 1));
                }
            }
        CHECK(std::fabs(refvor::voronoi_cell_volume(with_q, n, lo, hi) - vol) < 1e-14L);
        for (size_t i = 0; i < n; ++i) {
            CAPTURE(i);
            const long double stolen = refvor::voronoi_cell_volume(sites, i, lo, hi) -
                                       refvor::voronoi_cell_volume(with_q, i, lo, hi);
            CHECK(std::fabs(stolen / vol - weight_of(w, (uint32_t)i)) < 1e-12L);
        }
    }
}

TEST_CASE("sibson: scaling by powers of two changes nothing") {
    test_util::Rng rng(51);
    std::vector<double> sites;
    for (int k = 0; k < 30; ++k) push_uniform(sites, rng);
    push_corners(sites, -0.05, 1.05);
    for (double s : {0x1p-30, 0x1p30}) {
        CAPTURE(s);
        std::vector<double> scaled = sites;
        for (double& x : scaled) x *= s;
        for (int k = 0; k < 10; ++k) {
            CAPTURE(k);
            const double q[3] = {rng.uniform(), rng.uniform(), rng.uniform()};
            const double qs[3] = {q[0] * s, q[1] * s, q[2] * s};
            Weights a, b;
            long double va = 0, vb = 0;
            REQUIRE(refvor::sibson_reference(sites, q, a, &va));
            REQUIRE(refvor::sibson_reference(scaled, qs, b, &vb));
            CHECK(max_weight_diff(a, b) < 1e-15L);
            CHECK(std::fabs(vb / (va * s * s * s) - 1) < 1e-15L);
        }
    }
}

namespace {

void compare_with_cgal(const char* name, double* max_diff_out) {
    const std::string dir = std::string(DFFD_TEST_DATA_DIR) + "/sibson_ref/";
    const std::vector<double> sites = read_points(dir + name + "_ctrl.txt");
    const std::vector<double> queries = read_points(dir + name + "_query.txt");
    const std::vector<CgalRow> rows = read_cgal(dir + name + "_cgal.txt");
    REQUIRE(!sites.empty());
    REQUIRE(rows.size() == queries.size() / 3);
    long double max_diff = 0, max_vol_rel = 0;
    Weights w;
    for (size_t k = 0; k < rows.size(); ++k) {
        CAPTURE(name);
        CAPTURE(k);
        long double vol = 0;
        const bool ok = refvor::sibson_reference(sites, &queries[3 * k], w, &vol);
        CHECK((ok ? 1 : 0) == rows[k].status);
        if (!ok || rows[k].status != 1) continue;
        const long double diff = max_weight_diff(w, rows[k].w);
        const long double vol_rel = std::fabs(vol / rows[k].volume - 1);
        CHECK(diff < 1e-9L);
        CHECK(vol_rel < 1e-9L);
        max_diff = std::max(max_diff, diff);
        max_vol_rel = std::max(max_vol_rel, vol_rel);
    }
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s: %zu queries, max |w - w_cgal| = %.3g, max volume rel. diff = %.3g",
                  name, rows.size(), (double)max_diff, (double)max_vol_rel);
    MESSAGE(buf);
    *max_diff_out = (double)max_diff;
}

}  // namespace

TEST_CASE("sibson: agrees with CGAL's exact coordinates") {
    double d = 1;
    compare_with_cgal("cube8", &d);
    CHECK(d < 1e-15);
    compare_with_cgal("random60", &d);
}
