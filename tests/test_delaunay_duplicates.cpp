// Duplicate points (include/dffd/delaunay.h): of each set of equal points the lowest input index
// is kept, every other copy is flagged and names the kept vertex, the tetrahedra use kept
// indices only, and the triangulation is the one of the input with the later copies removed (the
// same set of tetrahedra). Shuffled inputs with many copies, over 128 points so that the
// insertion order's rounds separate copies; random points, and lattices, whose cospherical ties
// go to the symbolic perturbation (then a kept copy can only be relabelled by building again).
// Part of the delaunay suite.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <vector>

#include "dffd/delaunay.h"
#include "dffd/sibson.h"
#include "ref_delaunay.h"
#include "test_util.h"

namespace {

using test_util::Rng;
using Key = std::array<double, 3>;

struct Tri {
    test_util::ArenaBuffer mem;
    dffd_delaunay dt{};
    dffd_status status = DFFD_ERR_STATE;
};

void build(Tri& b, const std::vector<double>& xyz) {
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, (uint32_t)(xyz.size() / 3));
    l.max_tets *= 4;  // lattices need more than 7 n slots
    l.max_cavity = l.max_tets;
    b.mem.assign(dffd_delaunay_size(&l), 0);
    dffd_arena a;
    dffd_arena_init(&a, b.mem.data(), b.mem.size());
    REQUIRE(dffd_delaunay_init(&b.dt, &a, &l) == DFFD_OK);
    b.status = dffd_delaunay_build(&b.dt, xyz.data(), (uint32_t)(xyz.size() / 3));
}

std::vector<ref::Tet> tet_set(const dffd_delaunay& dt, const std::vector<uint32_t>* map) {
    const uint32_t n = dffd_delaunay_finite_tets(&dt, nullptr, 0);
    std::vector<uint32_t> raw(4 * (size_t)n);
    dffd_delaunay_finite_tets(&dt, raw.data(), n);
    std::vector<ref::Tet> out(n);
    for (uint32_t t = 0; t < n; ++t) {
        for (int k = 0; k < 4; ++k) out[t][k] = map ? (*map)[raw[4 * t + k]] : raw[4 * t + k];
        std::sort(out[t].begin(), out[t].end());
    }
    std::sort(out.begin(), out.end());
    return out;
}

Key key(const std::vector<double>& xyz, uint32_t i) {
    // -0 and +0 are equal points: normalise the sign of zero for the map.
    Key k{xyz[3 * i] + 0.0, xyz[3 * i + 1] + 0.0, xyz[3 * i + 2] + 0.0};
    return k;
}

// Distinct points: random in the unit cube, or a g^3 lattice (cospherical everywhere).
std::vector<double> base_points(Rng& r, bool lattice, uint32_t m) {
    std::vector<double> v;
    if (lattice) {
        const uint32_t g = 6;
        for (uint32_t i = 0; i < g; ++i)
            for (uint32_t j = 0; j < g; ++j)
                for (uint32_t k = 0; k < g; ++k) {
                    v.push_back(i);
                    v.push_back(j);
                    v.push_back(k);
                }
        return v;
    }
    for (uint32_t i = 0; i < 3 * m; ++i) v.push_back(r.uniform());
    return v;
}

}  // namespace

TEST_CASE("duplicates: the lowest index of equal points is kept, the triangulation is the deduplicated one") {
    int relabelled_sets = 0;
    for (uint64_t seed = 1; seed <= 24; ++seed) {
        CAPTURE(seed);
        Rng r(seed * 7919);
        const bool lattice = seed % 2 == 0;
        const std::vector<double> base = base_points(r, lattice, 150 + r.below(200));
        const uint32_t m = (uint32_t)(base.size() / 3);
        // Every base point once, a third of them up to 4 more times (one as -0 where it is 0),
        // then shuffled: the first copy in input order is any of them.
        std::vector<double> xyz = base;
        for (uint32_t i = 0; i < m; ++i) {
            if (r.below(3) != 0) continue;
            const uint32_t copies = 1 + r.below(4);
            for (uint32_t c = 0; c < copies; ++c)
                for (int k = 0; k < 3; ++k) {
                    const double x = base[3 * i + k];
                    xyz.push_back(x == 0.0 && c == 0 ? -0.0 : x);
                }
        }
        const uint32_t n = (uint32_t)(xyz.size() / 3);
        for (uint32_t i = n - 1; i > 0; --i) {
            const uint32_t j = r.below(i + 1);
            for (int k = 0; k < 3; ++k) std::swap(xyz[3 * i + k], xyz[3 * j + k]);
        }
        std::map<Key, uint32_t> lowest;
        for (uint32_t i = 0; i < n; ++i) lowest.emplace(key(xyz, i), i);  // keeps the first (lowest)

        Tri b;
        build(b, xyz);
        REQUIRE(b.status == DFFD_OK);
        const dffd_delaunay& dt = b.dt;
        CHECK(dt.n_duplicates == n - m);
        CHECK(dt.n_vertices == m);
        CHECK(ref::check_triangulation(&b.dt, xyz, false, nullptr) == "");
        // Every record: a kept one carries its set's lowest index, a duplicate names it.
        std::vector<char> kept(n, 0);
        uint32_t dups = 0;
        for (uint32_t v = 0; v < n; ++v) {
            const uint32_t i = dffd_delaunay_input_index(&dt, v);
            const uint32_t low = lowest.at(key(xyz, i));
            if (dffd_delaunay_is_duplicate(&dt, v)) {
                ++dups;
                const uint32_t w = dffd_delaunay_duplicate_of(&dt, v);
                REQUIRE(w < n);
                CHECK(!dffd_delaunay_is_duplicate(&dt, w));
                CHECK(dffd_delaunay_input_index(&dt, w) == low);
                CHECK(low < i);
                const double* p = dffd_delaunay_point(&dt, v);
                const double* q = dffd_delaunay_point(&dt, w);
                CHECK((p[0] == q[0] && p[1] == q[1] && p[2] == q[2]));
            } else {
                CHECK(dffd_delaunay_duplicate_of(&dt, v) == v);
                CHECK(i == low);
                kept[i] = 1;
            }
        }
        CHECK(dups == n - m);
        // The tetrahedra use kept indices only, and are those of the input without the copies.
        const std::vector<ref::Tet> with = tet_set(dt, nullptr);
        for (const ref::Tet& t : with)
            for (uint32_t i : t) CHECK(kept[i]);
        std::vector<double> unique;
        std::vector<uint32_t> original;  // position in `unique` -> index in xyz
        for (uint32_t i = 0; i < n; ++i)
            if (lowest.at(key(xyz, i)) == i) {
                original.push_back(i);
                for (int k = 0; k < 3; ++k) unique.push_back(xyz[3 * i + k]);
            }
        Tri u;
        build(u, unique);
        REQUIRE(u.status == DFFD_OK);
        CHECK(u.dt.n_duplicates == 0);
        const std::vector<ref::Tet> without = tet_set(u.dt, &original);
        CHECK(with.size() == without.size());
        CHECK(with == without);
        // The same input built twice: the same bits (the relabelling is deterministic).
        Tri again;
        build(again, xyz);
        REQUIRE(again.status == DFFD_OK);
        CHECK(dffd_delaunay_finite_tets(&again.dt, nullptr, 0) == dffd_delaunay_finite_tets(&dt, nullptr, 0));
        CHECK(std::memcmp(again.dt.tets, dt.tets, 32 * (size_t)dt.slots_used) == 0);
        relabelled_sets += lattice && dt.stats.predicates.insphere_perturbed > 0;
    }
    CHECK(relabelled_sets > 0);  // the lattices' ties were broken by the perturbation
}

TEST_CASE("duplicates: a Sibson query on a duplicated site gives weight 1 to the lowest index") {
    Rng r(77);
    std::vector<double> sites;
    for (int i = 0; i < 3 * 200; ++i) sites.push_back(r.uniform());
    for (int c = 0; c < 8; ++c) {
        sites.push_back((c & 1) ? 1.1 : -0.1);
        sites.push_back((c & 2) ? 1.1 : -0.1);
        sites.push_back((c & 4) ? 1.1 : -0.1);
    }
    // 60 copies of random sites, inserted at random places before and after their originals.
    for (int c = 0; c < 60; ++c) {
        const uint32_t i = r.below(200);
        const uint32_t at = r.below((uint32_t)(sites.size() / 3) + 1);
        const double p[3] = {sites[3 * i], sites[3 * i + 1], sites[3 * i + 2]};
        sites.insert(sites.begin() + 3 * (size_t)at, p, p + 3);
    }
    const uint32_t n = (uint32_t)(sites.size() / 3);
    std::map<Key, uint32_t> lowest;
    for (uint32_t i = 0; i < n; ++i) lowest.emplace(key(sites, i), i);
    dffd_sibson_limits l;
    dffd_sibson_limits_default(&l, n);
    test_util::ArenaBuffer mem(dffd_sibson_size(&l));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_sibson s;
    REQUIRE(dffd_sibson_init(&s, &a, &l) == DFFD_OK);
    REQUIRE(dffd_sibson_build(&s, sites.data(), n) == DFFD_OK);
    std::vector<uint32_t> idx(l.max_neighbors);
    std::vector<double> w(l.max_neighbors);
    for (uint32_t i = 0; i < n; ++i) {
        uint32_t count = 0;
        double volume = 0;
        REQUIRE(dffd_sibson_query(&s, &sites[3 * i], idx.data(), w.data(), l.max_neighbors, &count, &volume) ==
                DFFD_OK);
        REQUIRE(count == 1);
        CHECK(idx[0] == lowest.at(key(sites, i)));
        // Off the site, no weight goes to a skipped copy.
        const double q[3] = {sites[3 * i] + 1e-3, sites[3 * i + 1] - 2e-3, sites[3 * i + 2] + 1.5e-3};
        if (dffd_sibson_query(&s, q, idx.data(), w.data(), l.max_neighbors, &count, &volume) == DFFD_OK)
            for (uint32_t k = 0; k < count; ++k) CHECK(lowest.at(key(sites, idx[k])) == idx[k]);
    }
}
