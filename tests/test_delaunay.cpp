// Delaunay triangulation: brute-force references, invariants over input families, capacity
// sweeps, determinism, degenerate input.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "dffd/delaunay.h"
#include "ref_delaunay.h"
#include "test_util.h"

namespace {

struct Built {
    test_util::ArenaBuffer mem;
    dffd_delaunay dt;
    dffd_status status = DFFD_ERR_STATE;
};

// Builds with the given limits in an arena of exactly the size the query reports.
void build(Built& b, const std::vector<double>& xyz, dffd_delaunay_limits l) {
    const size_t bytes = dffd_delaunay_size(&l);
    REQUIRE(bytes > 0);
    b.mem.assign(bytes, 0);
    dffd_arena arena;
    dffd_arena_init(&arena, b.mem.data(), b.mem.size());
    REQUIRE(((uintptr_t)b.mem.data() & 15) == 0);
    REQUIRE(dffd_delaunay_init(&b.dt, &arena, &l) == DFFD_OK);
    CHECK(arena.used == bytes);
    b.status = dffd_delaunay_build(&b.dt, xyz.data(), (uint32_t)(xyz.size() / 3));
}

dffd_delaunay_limits default_limits(uint32_t n) {
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, n);
    return l;
}

void build(Built& b, const std::vector<double>& xyz) {
    build(b, xyz, default_limits((uint32_t)(xyz.size() / 3)));
}

std::vector<ref::Tet> sorted_tets(const dffd_delaunay& dt) {
    const uint32_t n = dffd_delaunay_finite_tets(&dt, nullptr, 0);
    std::vector<uint32_t> raw(4 * (size_t)n);
    REQUIRE(dffd_delaunay_finite_tets(&dt, raw.data(), n) == n);
    std::vector<ref::Tet> out(n);
    for (uint32_t t = 0; t < n; ++t) {
        ref::Tet x{raw[4 * t], raw[4 * t + 1], raw[4 * t + 2], raw[4 * t + 3]};
        std::sort(x.begin(), x.end());
        out[t] = x;
    }
    std::sort(out.begin(), out.end());
    return out;
}

uint64_t tets_hash(const dffd_delaunay& dt) {
    const uint32_t n = dffd_delaunay_finite_tets(&dt, nullptr, 0);
    std::vector<uint32_t> raw(4 * (size_t)n);
    dffd_delaunay_finite_tets(&dt, raw.data(), n);
    return test_util::fnv1a(raw.data(), raw.size() * sizeof(uint32_t));
}

void check_valid(const std::vector<double>& xyz, bool brute, long double expected_volume = -1) {
    Built b;
    build(b, xyz);
    REQUIRE(b.status == DFFD_OK);
    ref::Summary s;
    const std::string why = ref::check_triangulation(&b.dt, xyz, brute, &s);
    CHECK_MESSAGE(why.empty(), why);
    if (expected_volume >= 0) {
        const long double rel = std::fabs(s.volume - expected_volume) / expected_volume;
        CAPTURE((double)s.volume);
        CAPTURE((double)expected_volume);
        CHECK(rel < 1e-12L);
    }
}

}  // namespace

using test_util::Rng;

TEST_CASE("exhaustive empty-sphere enumeration equals the triangulation, n <= 10") {
    for (uint64_t seed = 1; seed <= 60; ++seed) {
        Rng r(seed);
        const uint32_t n = 5 + (uint32_t)(seed % 6);
        std::vector<double> xyz;
        const int family = (int)(seed % 3);
        for (uint32_t i = 0; i < n; ++i) {
            if (family == 0) {  // uniform
                for (int k = 0; k < 3; ++k) xyz.push_back(r.uniform());
            } else if (family == 1) {  // small integer grid: many exact ties
                for (int k = 0; k < 3; ++k) xyz.push_back((double)r.below(3));
            } else {  // integer points on the sphere x^2+y^2+z^2 = 9 (+ centre sometimes)
                static const int s9[][3] = {{3, 0, 0}, {-3, 0, 0}, {0, 3, 0}, {0, -3, 0}, {0, 0, 3},
                                            {0, 0, -3}, {1, 2, 2}, {-1, 2, 2}, {1, -2, 2}, {1, 2, -2},
                                            {-1, -2, 2}, {-1, 2, -2}, {1, -2, -2}, {-1, -2, -2},
                                            {2, 1, 2}, {2, 2, 1}, {-2, 1, 2}, {2, -1, 2}};
                const int* q = s9[r.below(18)];
                for (int k = 0; k < 3; ++k) xyz.push_back(q[k]);
            }
        }
        // The enumeration wants distinct points; drop repeats.
        std::vector<double> uniq;
        for (size_t i = 0; i < xyz.size() / 3; ++i) {
            bool seen = false;
            for (size_t j = 0; j < uniq.size() / 3 && !seen; ++j)
                seen = uniq[3 * j] == xyz[3 * i] && uniq[3 * j + 1] == xyz[3 * i + 1] &&
                       uniq[3 * j + 2] == xyz[3 * i + 2];
            if (!seen) uniq.insert(uniq.end(), xyz.begin() + 3 * (long)i, xyz.begin() + 3 * (long)i + 3);
        }
        CAPTURE(seed);
        CAPTURE(uniq.size() / 3);
        Built b;
        build(b, uniq);
        if (b.status == DFFD_ERR_DEGENERATE) continue;  // all coplanar: nothing to compare
        REQUIRE(b.status == DFFD_OK);
        std::vector<ref::Tet> expect = ref::empty_sphere_tets(uniq);
        std::sort(expect.begin(), expect.end());
        CHECK(sorted_tets(b.dt) == expect);
        CHECK(ref::check_triangulation(&b.dt, uniq, true, nullptr) == "");
    }
}

TEST_CASE("the 8 corners of a box: 5 or 6 tets filling the box") {
    std::vector<double> xyz;
    for (int i = 0; i < 8; ++i) {
        xyz.push_back(i & 1 ? 1.0 : -1.0);
        xyz.push_back(i & 2 ? 2.0 : -2.0);
        xyz.push_back(i & 4 ? 0.5 : -0.5);
    }
    Built b;
    build(b, xyz);
    REQUIRE(b.status == DFFD_OK);
    ref::Summary s;
    CHECK(ref::check_triangulation(&b.dt, xyz, true, &s) == "");
    CHECK((s.finite_tets == 5 || s.finite_tets == 6));
    CHECK(s.hull_facets == 12);
    CHECK(std::fabs((double)s.volume - 8.0) < 1e-14);
    std::vector<ref::Tet> expect = ref::empty_sphere_tets(xyz);
    std::sort(expect.begin(), expect.end());
    CHECK(sorted_tets(b.dt) == expect);
}

TEST_CASE("uniform points: brute-force empty spheres, hull volume") {
    for (uint64_t seed : {11u, 12u, 13u}) {
        CAPTURE(seed);
        Rng r(seed);
        std::vector<double> xyz;
        for (int i = 0; i < 3 * 120; ++i) xyz.push_back(r.uniform());
        check_valid(xyz, true, ref::hull_volume_general_position(xyz));
    }
    Rng r(14);
    std::vector<double> xyz;
    for (int i = 0; i < 3 * 2000; ++i) xyz.push_back(r.uniform());
    check_valid(xyz, true);
}

TEST_CASE("clustered points") {
    Rng r(21);
    std::vector<double> xyz;
    for (int c = 0; c < 6; ++c) {
        double centre[3] = {r.uniform(), r.uniform(), r.uniform()};
        const double sigma = 1e-3 * (1 + c * 10);
        for (int i = 0; i < 150; ++i)
            for (int k = 0; k < 3; ++k) xyz.push_back(centre[k] + sigma * r.normal());
    }
    check_valid(xyz, true);
    std::vector<double> small(xyz.begin(), xyz.begin() + 3 * 100);
    check_valid(small, true, ref::hull_volume_general_position(small));
}

TEST_CASE("integer lattice 10x10x10: massively cospherical") {
    std::vector<double> xyz;
    for (int i = 0; i < 10; ++i)
        for (int j = 0; j < 10; ++j)
            for (int k = 0; k < 10; ++k) {
                xyz.push_back(i);
                xyz.push_back(j);
                xyz.push_back(k);
            }
    Built b;
    build(b, xyz);
    REQUIRE(b.status == DFFD_OK);
    CHECK(b.dt.stats.predicates.insphere_perturbed > 0);
    ref::Summary s;
    CHECK(ref::check_triangulation(&b.dt, xyz, true, &s) == "");
    CHECK(std::fabs((double)s.volume - 729.0) < 1e-9);
    CHECK(s.hull_facets == 6 * 81 * 2);
}

TEST_CASE("exactly cospherical integer points") {
    // Every integer point with x^2 + y^2 + z^2 = 25^2 (and with the centre added).
    std::vector<double> xyz;
    for (int x = -25; x <= 25; ++x)
        for (int y = -25; y <= 25; ++y)
            for (int z = -25; z <= 25; ++z)
                if (x * x + y * y + z * z == 625) {
                    xyz.push_back(x);
                    xyz.push_back(y);
                    xyz.push_back(z);
                }
    CAPTURE(xyz.size() / 3);
    REQUIRE(xyz.size() / 3 > 100);
    check_valid(xyz, true);
    xyz.push_back(0);
    xyz.push_back(0);
    xyz.push_back(0);
    check_valid(xyz, true);
}

TEST_CASE("points on a few planes") {
    Rng r(31);
    std::vector<double> xyz;
    for (int i = 0; i < 200; ++i) {
        const int plane = i % 3;
        double p[3] = {r.uniform(), r.uniform(), r.uniform()};
        if (plane == 0) p[2] = 0.0;
        if (plane == 1) p[2] = 1.0;
        if (plane == 2) p[0] = 0.5;
        xyz.insert(xyz.end(), p, p + 3);
    }
    check_valid(xyz, true);
}

TEST_CASE("20% duplicates are reported and skipped") {
    Rng r(41);
    std::vector<double> xyz;
    for (int i = 0; i < 3 * 400; ++i) xyz.push_back(r.uniform());
    for (int i = 0; i < 100; ++i) {
        const uint32_t j = r.below(400 + (uint32_t)i);
        const double p[3] = {xyz[3 * j], xyz[3 * j + 1], xyz[3 * j + 2]};
        xyz.insert(xyz.end(), p, p + 3);
    }
    Built b;
    build(b, xyz);
    REQUIRE(b.status == DFFD_OK);
    CHECK(b.dt.n_duplicates == 100);
    CHECK(b.dt.n_vertices == 400);
    CHECK(ref::check_triangulation(&b.dt, xyz, true, nullptr) == "");
}

TEST_CASE("scales 1e-9 and 1e9, and a lattice perturbed by 1e-12") {
    for (double scale : {1e-9, 1e9}) {
        CAPTURE(scale);
        Rng r(51);
        std::vector<double> xyz;
        for (int i = 0; i < 3 * 300; ++i) xyz.push_back(scale * r.uniform());
        check_valid(xyz, true);
        // The lattice at that scale, exactly scaled by a power of two near it.
        const double s2 = std::ldexp(1.0, (int)std::lround(std::log2(scale)));
        std::vector<double> lat;
        for (int i = 0; i < 5; ++i)
            for (int j = 0; j < 5; ++j)
                for (int k = 0; k < 5; ++k) {
                    lat.push_back(s2 * i);
                    lat.push_back(s2 * j);
                    lat.push_back(s2 * k);
                }
        check_valid(lat, true, (long double)64 * s2 * s2 * s2);
    }
    Rng r(52);
    std::vector<double> xyz;
    for (int i = 0; i < 7; ++i)
        for (int j = 0; j < 7; ++j)
            for (int k = 0; k < 7; ++k) {
                xyz.push_back(i + 1e-12 * r.uniform());
                xyz.push_back(j + 1e-12 * r.uniform());
                xyz.push_back(k + 1e-12 * r.uniform());
            }
    check_valid(xyz, true);
}

TEST_CASE("tet capacity sweep: every capacity below the need fails cleanly, the need succeeds") {
    for (int family = 0; family < 2; ++family) {
        CAPTURE(family);
        Rng r(61);
        std::vector<double> xyz;
        if (family == 0) {
            for (int i = 0; i < 3 * 150; ++i) xyz.push_back(r.uniform());
        } else {
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j)
                    for (int k = 0; k < 4; ++k) {
                        xyz.push_back(i);
                        xyz.push_back(j);
                        xyz.push_back(k);
                    }
        }
        const uint32_t n = (uint32_t)(xyz.size() / 3);
        Built ample;
        build(ample, xyz);
        REQUIRE(ample.status == DFFD_OK);
        const uint32_t need = ample.dt.slots_used;
        const uint64_t hash = tets_hash(ample.dt);
        const uint32_t cavity_need = ample.dt.stats.max_cavity_seen;
        for (uint32_t cap = 1; cap <= need; ++cap) {
            dffd_delaunay_limits l;
            dffd_delaunay_limits_default(&l, n);
            l.max_tets = cap;
            Built b;
            build(b, xyz, l);
            CAPTURE(cap);
            if (cap < need) {
                CHECK(b.status == DFFD_ERR_CAPACITY);
            } else {
                REQUIRE(b.status == DFFD_OK);
                CHECK(tets_hash(b.dt) == hash);
            }
        }
        for (uint32_t cav = 1; cav <= cavity_need; ++cav) {
            dffd_delaunay_limits l;
            dffd_delaunay_limits_default(&l, n);
            l.max_cavity = cav;
            Built b;
            build(b, xyz, l);
            CAPTURE(cav);
            CHECK(b.status == (cav < cavity_need ? DFFD_ERR_CAPACITY : DFFD_OK));
        }
    }
}

TEST_CASE("arena sweep: every buffer smaller than the size query fails at init") {
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, 20);
    const size_t need = dffd_delaunay_size(&l);
    test_util::ArenaBuffer mem(need);
    for (size_t bytes = 0; bytes <= need; bytes += (bytes < need - 64 ? 97 : 1)) {
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), bytes);
        dffd_delaunay dt;
        const dffd_status s = dffd_delaunay_init(&dt, &a, &l);
        CAPTURE(bytes);
        CHECK(s == (bytes < need ? DFFD_ERR_CAPACITY : DFFD_OK));
        if (s != DFFD_OK) CHECK(a.used == 0);
    }
    // Fault injection at every carve (their number read off a measuring arena).
    dffd_arena measure;
    dffd_arena_init_measure(&measure);
    dffd_delaunay probe;
    REQUIRE(dffd_delaunay_init(&probe, &measure, &l) == DFFD_OK);
    const uint32_t carves = measure.carves;
    CHECK(carves >= 4);
    for (uint32_t k = 1; k <= carves + 2; ++k) {
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        a.fail_at_carve = k;
        dffd_delaunay dt;
        const dffd_status s = dffd_delaunay_init(&dt, &a, &l);
        CAPTURE(k);
        CHECK(s == (k <= carves ? DFFD_ERR_CAPACITY : DFFD_OK));
    }
}

TEST_CASE("determinism: same input, same bits; shuffled input, same triangulation") {
    Rng r(71);
    std::vector<double> xyz;
    for (int i = 0; i < 3 * 3000; ++i) xyz.push_back(r.uniform());
    Built a, b;
    build(a, xyz);
    build(b, xyz);
    REQUIRE(a.status == DFFD_OK);
    REQUIRE(b.status == DFFD_OK);
    CHECK(tets_hash(a.dt) == tets_hash(b.dt));
    CHECK(std::memcmp(a.dt.tets, b.dt.tets, 32 * (size_t)a.dt.slots_used) == 0);
    // A permutation of the input gives the same set of tets (general position: unique DT).
    const uint32_t n = 3000;
    std::vector<uint32_t> perm(n);
    for (uint32_t i = 0; i < n; ++i) perm[i] = i;
    for (uint32_t i = n - 1; i > 0; --i) std::swap(perm[i], perm[r.below(i + 1)]);
    std::vector<double> shuffled(3 * (size_t)n);
    for (uint32_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) shuffled[3 * i + k] = xyz[3 * perm[i] + k];
    Built c;
    build(c, shuffled);
    REQUIRE(c.status == DFFD_OK);
    std::vector<ref::Tet> mapped = sorted_tets(c.dt);
    for (auto& t : mapped) {
        for (auto& v : t) v = perm[v];
        std::sort(t.begin(), t.end());
    }
    std::sort(mapped.begin(), mapped.end());
    CHECK(mapped == sorted_tets(a.dt));
}

TEST_CASE("degenerate and invalid input get a status, not a crash") {
    auto status_of = [](const std::vector<double>& xyz) {
        Built b;
        build(b, xyz, default_limits(64));
        return b.status;
    };
    CHECK(status_of({}) == DFFD_ERR_DEGENERATE);
    CHECK(status_of({0, 0, 0, 1, 0, 0, 0, 1, 0}) == DFFD_ERR_DEGENERATE);
    CHECK(status_of({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}) == DFFD_ERR_DEGENERATE);
    std::vector<double> line, plane;
    for (int i = 0; i < 20; ++i) {
        line.insert(line.end(), {1.0 * i, 2.0 * i, 3.0 * i});
        plane.insert(plane.end(), {1.0 * (i % 5), 1.0 * (i / 5), 0.0});
    }
    CHECK(status_of(line) == DFFD_ERR_DEGENERATE);
    CHECK(status_of(plane) == DFFD_ERR_DEGENERATE);
    std::vector<double> bad = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.5, NAN, 0.5};
    CHECK(status_of(bad) == DFFD_ERR_INVALID_ARGUMENT);
    bad[13] = INFINITY;
    CHECK(status_of(bad) == DFFD_ERR_INVALID_ARGUMENT);
    // More points than the limit.
    std::vector<double> many(3 * 65, 0.0);
    CHECK(status_of(many) == DFFD_ERR_CAPACITY);
    // Not initialised / bad arguments.
    dffd_delaunay dt;
    std::memset(&dt, 0, sizeof dt);
    CHECK(dffd_delaunay_build(&dt, bad.data(), 4) == DFFD_ERR_STATE);
    CHECK(dffd_delaunay_build(nullptr, bad.data(), 4) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, 0);
    CHECK(dffd_delaunay_size(&l) == 0);
    dffd_arena a;
    dffd_arena_init(&a, nullptr, 0);
    CHECK(dffd_delaunay_init(&dt, &a, &l) == DFFD_ERR_INVALID_ARGUMENT);
    // A triangulation can be rebuilt with other points after a failure.
    Built b;
    std::vector<double> ok = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.2, 0.2, 0.2};
    build(b, bad, default_limits(64));
    CHECK(b.status == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_delaunay_build(&b.dt, ok.data(), 5) == DFFD_OK);
    CHECK(ref::check_triangulation(&b.dt, ok, true, nullptr) == "");
}

TEST_CASE("the bundled head's vertices") {
    std::vector<double> xyz;
    REQUIRE_MESSAGE(test_util::load_vertices(DFFD_DATA_DIR "/head_cgal.obj", xyz), "missing data/head_cgal.obj");
    CHECK(xyz.size() / 3 == 1487);
    check_valid(xyz, true);
}

#include "spatial_sort.h"

TEST_CASE("Hilbert index: a bijection of the grid whose consecutive cells are face neighbours") {
    for (unsigned bits : {1u, 2u, 3u, 4u}) {
        CAPTURE(bits);
        const uint32_t n = 1u << bits;
        std::vector<int> cell_of(n * n * n, -1);
        for (uint32_t x = 0; x < n; ++x)
            for (uint32_t y = 0; y < n; ++y)
                for (uint32_t z = 0; z < n; ++z) {
                    const uint32_t h = dffd::hilbert_index_3d(x, y, z, bits);
                    REQUIRE(h < n * n * n);
                    CHECK(cell_of[h] == -1);
                    cell_of[h] = (int)((x * n + y) * n + z);
                }
        for (uint32_t h = 1; h < n * n * n; ++h) {
            const int a = cell_of[h - 1], b = cell_of[h];
            const int dx = std::abs(a / (int)(n * n) - b / (int)(n * n));
            const int dy = std::abs(a / (int)n % (int)n - b / (int)n % (int)n);
            const int dz = std::abs(a % (int)n - b % (int)n);
            CAPTURE(h);
            CHECK(dx + dy + dz == 1);
        }
    }
}

TEST_CASE("insertion order: a permutation of the input, the same for the same points") {
    test_util::Rng r(81);
    for (uint32_t n : {1u, 2u, 100u, 5000u}) {
        std::vector<double> xyz(3 * (size_t)n);
        for (double& v : xyz) v = r.uniform();
        std::vector<uint32_t> order(n), again(n);
        std::vector<uint64_t> a(n), b(n);
        dffd::brio_hilbert_order(xyz.data(), n, order.data(), a.data(), b.data());
        dffd::brio_hilbert_order(xyz.data(), n, again.data(), a.data(), b.data());
        CHECK(order == again);
        std::vector<uint32_t> sorted = order;
        std::sort(sorted.begin(), sorted.end());
        for (uint32_t i = 0; i < n; ++i) CHECK(sorted[i] == i);
    }
}
