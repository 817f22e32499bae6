// Robust surface patches (dffd/patches.h): a noisy sampled sphere with 30% gross outliers gives
// patch centres within the noise of the surface and normals along it, where the cells' plain
// centroids are pulled off by the outliers; scattered points give no patch; bad input and
// capacities give their statuses.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "dffd/patches.h"
#include "test_util.h"

namespace {

using test_util::Rng;

struct Cloud {
    std::vector<double> xyz;
    std::vector<unsigned char> outlier;
};

// n points on the unit sphere with N(0, sigma^2) noise per coordinate; a fraction of them moved
// along the radius by +-U(0.03, 0.3) (gross stereo mismatches: off the surface, near it).
Cloud noisy_sphere(uint32_t n, double sigma, double outliers, Rng& r) {
    Cloud c;
    for (uint32_t i = 0; i < n; ++i) {
        double d[3] = {r.normal(), r.normal(), r.normal()};
        const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        const bool out = r.uniform() < outliers;
        const double radius = out ? 1.0 + (r.uniform() < 0.5 ? -1 : 1) * (0.03 + 0.27 * r.uniform()) : 1.0;
        for (int k = 0; k < 3; ++k) c.xyz.push_back(radius * d[k] / len + sigma * r.normal());
        c.outlier.push_back(out ? 1 : 0);
    }
    return c;
}

struct Runner {
    std::vector<unsigned char> mem;
    dffd_patches p{};
    Runner(uint32_t max_points, uint32_t max_patches) {
        const dffd_patches_limits l{max_points, max_patches};
        mem.assign(dffd_patches_size(&l) + DFFD_ARENA_ALIGN, 0);
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        REQUIRE(dffd_patches_init(&p, &a, &l) == DFFD_OK);
    }
};

double norm(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

}  // namespace

TEST_CASE("patches: a noisy sphere with 30% outliers gives centres on the surface, normals along the radius") {
    const uint64_t seed = 2024;
    CAPTURE(seed);
    Rng r(seed);
    const double sigma = 0.003, cell = 0.1;
    const Cloud c = noisy_sphere(80000, sigma, 0.3, r);
    const uint32_t n = (uint32_t)(c.xyz.size() / 3);
    Runner run(n, n);
    dffd_patches_options o;
    dffd_patches_options_default(&o);
    o.cell = cell;
    REQUIRE(dffd_patches_run(&run.p, c.xyz.data(), n, &o) == DFFD_OK);
    const dffd_patches_stats& s = run.p.stats;
    MESSAGE("points " << s.points << ", cells " << s.cells << ", kept " << s.kept << ", rejected: few " << s.rejected_few
                      << ", no plane " << s.rejected_plane << ", rms " << s.rejected_rms << "; inliers " << s.inliers);
    CHECK(s.kept + s.rejected_few + s.rejected_plane + s.rejected_rms == s.cells);
    REQUIRE(s.kept > 800);  // the sphere crosses about 1.5k cells of 0.1; most hold enough surface
    // Centres: within the noise of the surface (a plane fitted to a cap of the unit sphere sits
    // at most about cell^2 / 4 = 0.0025 inside it; the noise averages down over ~40 inliers).
    double worst = 0.0, worst_angle = 0.0, mean_abs = 0.0, mean_angle = 0.0;
    for (uint32_t i = 0; i < run.p.n_out; ++i) {
        const dffd_patch& q = run.p.out[i];
        const double err = std::fabs(norm(q.centre) - 1.0);
        worst = std::fmax(worst, err);
        mean_abs += err;
        const double cosang = (q.normal[0] * q.centre[0] + q.normal[1] * q.centre[1] + q.normal[2] * q.centre[2]) /
                              norm(q.centre);
        const double angle = std::acos(std::fmin(1.0, cosang)) * 180.0 / M_PI;
        worst_angle = std::fmax(worst_angle, angle);
        mean_angle += angle;
        CHECK(std::fabs(norm(q.normal) - 1.0) < 1e-12);
        CHECK(q.inliers <= q.points);
        CHECK(q.rms <= o.max_rms * cell);
    }
    mean_abs /= run.p.n_out;
    mean_angle /= run.p.n_out;
    MESSAGE("centre distance to the sphere: worst " << worst << ", mean " << mean_abs << "; normal angle: worst "
                                                     << worst_angle << " deg, mean " << mean_angle << " deg");
    CHECK(worst < 0.01);
    CHECK(mean_abs < 0.002);
    CHECK(mean_angle < 5.0);
    CHECK(worst_angle < 45.0);  // oriented outwards too (acos of a negative cosine is > 90)
    // The reference without robustness: every cell's plain centroid, for the same cells (at
    // least min_points points). The outliers pull them off the surface by far more.
    std::vector<std::pair<uint64_t, uint32_t>> cells;
    for (uint32_t i = 0; i < n; ++i) {
        uint64_t key = 0;
        for (int k = 0; k < 3; ++k) key = key * 4096 + (uint64_t)std::floor((c.xyz[3 * i + k] + 2.0) / cell);
        cells.push_back({key, i});
    }
    std::sort(cells.begin(), cells.end());
    double naive_mean = 0.0;
    uint32_t naive_cells = 0;
    for (size_t s0 = 0; s0 < cells.size();) {
        size_t e = s0;
        double m[3] = {0, 0, 0};
        while (e < cells.size() && cells[e].first == cells[s0].first) {
            for (int k = 0; k < 3; ++k) m[k] += c.xyz[3 * cells[e].second + k];
            ++e;
        }
        if (e - s0 >= o.min_points) {
            for (double& v : m) v /= (double)(e - s0);
            naive_mean += std::fabs(norm(m) - 1.0);
            ++naive_cells;
        }
        s0 = e;
    }
    naive_mean /= naive_cells;
    MESSAGE("plain cell centroids: mean distance to the sphere " << naive_mean);
    CHECK(naive_mean > 3.0 * mean_abs);
    // The same bits twice.
    std::vector<dffd_patch> first(run.p.out, run.p.out + run.p.n_out);
    REQUIRE(dffd_patches_run(&run.p, c.xyz.data(), n, &o) == DFFD_OK);
    REQUIRE(run.p.n_out == first.size());
    CHECK(std::memcmp(first.data(), run.p.out, first.size() * sizeof(dffd_patch)) == 0);
}

TEST_CASE("patches: scattered points make no patch; a plane makes exact patches") {
    Rng r(5);
    std::vector<double> xyz;
    for (int i = 0; i < 20000; ++i)  // uniform in a 0.5 cube: about 160 points in each cell of 0.1
        for (int k = 0; k < 3; ++k) xyz.push_back(3.0 + 0.5 * r.uniform());
    Runner run(40000, 40000);
    dffd_patches_options o;
    dffd_patches_options_default(&o);
    o.cell = 0.1;
    REQUIRE(dffd_patches_run(&run.p, xyz.data(), 20000, &o) == DFFD_OK);
    CHECK(run.p.stats.kept == 0);
    CHECK(run.p.stats.cells >= 125);
    // Points exactly on the plane z = 0.25 (in the middle of a cell layer): every cell's patch lies
    // on it, its normal is +-z, its rms 0.
    xyz.clear();
    for (int i = 0; i < 20000; ++i) xyz.insert(xyz.end(), {r.uniform(), r.uniform(), 0.25});
    xyz.insert(xyz.end(), {0.0, 0.0, 0.0});  // the grid's origin below the plane
    REQUIRE(dffd_patches_run(&run.p, xyz.data(), 20001, &o) == DFFD_OK);
    CHECK(run.p.stats.kept == 100);
    for (uint32_t i = 0; i < run.p.n_out; ++i) {
        CHECK(run.p.out[i].centre[2] == doctest::Approx(0.25).epsilon(1e-12));
        CHECK(std::fabs(run.p.out[i].normal[2]) == doctest::Approx(1.0).epsilon(1e-12));
        CHECK(run.p.out[i].rms < 1e-12);
    }
}

TEST_CASE("patches: bad input, options and capacities") {
    Runner run(1000, 2);
    dffd_patches_options o;
    dffd_patches_options_default(&o);
    std::vector<double> xyz;
    Rng r(9);
    for (int i = 0; i < 1000; ++i) xyz.insert(xyz.end(), {r.uniform(), r.uniform(), 0.5});
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &o) == DFFD_ERR_INVALID_ARGUMENT);  // no cell given
    o.cell = 0.25;
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &o) == DFFD_ERR_CAPACITY);  // 16 patches of ~62 points > 2
    o.cell = 1.0;
    REQUIRE(dffd_patches_run(&run.p, xyz.data(), 1000, &o) == DFFD_OK);
    CHECK(run.p.n_out == 1);
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1001, &o) == DFFD_ERR_CAPACITY);  // more than max_points
    o.cell = 1e-300;
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &o) == DFFD_ERR_CAPACITY);  // 2^21 cells per axis
    o.cell = 1.0;
    xyz[7] = NAN;
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &o) == DFFD_ERR_INVALID_ARGUMENT);
    xyz[7] = INFINITY;
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &o) == DFFD_ERR_INVALID_ARGUMENT);
    xyz[7] = 0.5;
    for (double bad : {0.0, -1.0, (double)NAN, (double)INFINITY}) {
        dffd_patches_options b = o;
        b.cell = bad;
        CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &b) == DFFD_ERR_INVALID_ARGUMENT);
        b = o;
        b.max_rms = bad;
        CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &b) == DFFD_ERR_INVALID_ARGUMENT);
    }
    dffd_patches_options b = o;
    b.min_points = 2;
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &b) == DFFD_ERR_INVALID_ARGUMENT);
    b = o;
    b.min_inlier_fraction = 1.5;
    CHECK(dffd_patches_run(&run.p, xyz.data(), 1000, &b) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_patches_run(&run.p, nullptr, 1000, &o) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_patches_run(&run.p, xyz.data(), 0, &o) == DFFD_OK);
    CHECK(run.p.n_out == 0);
    dffd_patches fresh{};
    CHECK(dffd_patches_run(&fresh, xyz.data(), 1000, &o) == DFFD_ERR_STATE);
    // Invalid limits; the exact size; every carve failing in turn, then a working retry.
    const dffd_patches_limits zero{0, 1}, over{10, 11};
    CHECK(dffd_patches_size(&zero) == 0);
    CHECK(dffd_patches_size(&over) == 0);
    const dffd_patches_limits l{1000, 2};
    std::vector<unsigned char> mem(dffd_patches_size(&l) + DFFD_ARENA_ALIGN);
    for (uint32_t k = 1; k <= 5; ++k) {
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        a.fail_at_carve = k;
        dffd_patches q;
        CHECK(dffd_patches_init(&q, &a, &l) == DFFD_ERR_CAPACITY);
        CHECK(dffd_patches_run(&q, xyz.data(), 1000, &o) == DFFD_ERR_STATE);
    }
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_patches q;
    REQUIRE(dffd_patches_init(&q, &a, &l) == DFFD_OK);
    CHECK(a.high_water == dffd_patches_size(&l));
    REQUIRE(dffd_patches_run(&q, xyz.data(), 1000, &o) == DFFD_OK);
    CHECK(q.n_out == 1);
}
