// libFuzzer target: the geometric core on small point sets: dffd_delaunay_build, dffd_sibson_build
// and queries, dffd_freeze. Statuses other than DFFD_OK are fine; on DFFD_OK the results must be
// valid (a checked triangulation; Sibson coordinates that are finite, >= 0, sum to 1 and
// reproduce the query; a binding that checks out and round-trips).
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

namespace {

// Enough for cavities of dozens of tetrahedra and the capacity retries; more points only slow
// each run down.
constexpr uint32_t kMaxPoints = 128;
// The brute-force empty-sphere check costs O(tets x points): only below this many points.
constexpr uint32_t kBruteForcePoints = 24;
// Capacity errors from the default limits are retried with this many doublings of the
// tetrahedron slots (degenerate sets need more than 7 n).
constexpr int kGrowths = 2;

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

void delaunay(const std::vector<double>& xyz) {
    const uint32_t n = (uint32_t)(xyz.size() / 3);
    dffd_delaunay_limits l = dffd_delaunay_default_limits(n);
    for (int attempt = 0; attempt <= kGrowths; ++attempt) {
        const size_t bytes = dffd_delaunay_size(&l);
        if (bytes == 0) return;  // n = 0
        fuzz::Arena a(bytes);
        dffd_delaunay dt;
        FUZZ_CHECK(dffd_delaunay_init(&dt, &a.arena, &l) == DFFD_OK);
        const dffd_status st = dffd_delaunay_build(&dt, xyz.data(), n);
        if (!all_finite(xyz.data(), xyz.size())) {
            FUZZ_CHECK(st == DFFD_ERR_INVALID_ARGUMENT);
            return;
        }
        if (st == DFFD_ERR_CAPACITY) {
            l.max_tets *= 2;
            l.max_cavity = std::min(l.max_tets, 2 * l.max_cavity);
            continue;
        }
        if (st != DFFD_OK) {
            FUZZ_CHECK(st == DFFD_ERR_DEGENERATE);
            return;
        }
        FUZZ_CHECK(dt.n_vertices + dt.n_duplicates == n);
        const std::string why = ref::check_triangulation(&dt, xyz, n <= kBruteForcePoints, nullptr);
        if (!why.empty()) {
            std::fprintf(stderr, "triangulation: %s\n", why.c_str());
            FUZZ_CHECK(why.empty());
        }
        FUZZ_CHECK(dffd_delaunay_finite_tets(&dt, nullptr, 0) == dt.n_finite_tets);
        return;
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

void sibson(const double* sites, uint32_t m, const double* model, uint32_t nm) {
    dffd_sibson_limits l = dffd_sibson_default_limits(m);
    l.max_neighbors = m ? m : 1;  // every site may be a neighbour: no capacity error from that
    for (int attempt = 0; attempt <= kGrowths; ++attempt) {
        const size_t bytes = dffd_sibson_size(&l);
        if (bytes == 0) return;
        fuzz::Arena a(bytes);
        dffd_sibson s;
        FUZZ_CHECK(dffd_sibson_init(&s, &a.arena, &l) == DFFD_OK);
        dffd_status st = dffd_sibson_build(&s, sites, m);
        if (st == DFFD_ERR_CAPACITY) {
            l.max_tets *= 2;
            l.max_cavity = std::min(l.max_tets, 2 * l.max_cavity);
            continue;
        }
        if (st != DFFD_OK) return;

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
        std::vector<uint32_t> idx(l.max_neighbors);
        std::vector<double> w(l.max_neighbors);
        for (size_t j = 0; j + 3 <= q.size(); j += 3) {
            uint32_t count = 12345;
            double volume = -1.0;
            st = dffd_sibson_query(&s, q.data() + j, idx.data(), w.data(), l.max_neighbors, &count, &volume);
            if (!all_finite(q.data() + j, 3)) {
                FUZZ_CHECK(st == DFFD_ERR_INVALID_ARGUMENT);
                continue;
            }
            if (st == DFFD_OK)
                check_coordinates(sites, m, q.data() + j, idx.data(), w.data(), count, volume, l.max_neighbors,
                                  sites_max);
            else if (st == DFFD_ERR_OUTSIDE) FUZZ_CHECK(count == 0);
            else FUZZ_CHECK(st == DFFD_ERR_CAPACITY || st == DFFD_ERR_NUMERIC);
        }
        return;
    }
}

void freeze(const double* model, uint32_t nm, const double* controls, uint32_t m, bool corners) {
    dffd_binding_limits bl;
    bl.max_vertices = nm;
    bl.max_controls = m + 8 < 4 ? 4 : m + 8;
    bl.max_triangles = nm >= 3 ? nm - 2 : 0;
    dffd_sibson_limits sl = dffd_freeze_sibson_limits(&bl);
    bl.max_entries = nm * sl.max_neighbors;
    std::vector<uint32_t> tri;
    for (uint32_t i = 1; i + 1 < nm; ++i) tri.insert(tri.end(), {0u, i, i + 1});
    dffd_freeze_options o;
    dffd_freeze_options_default(&o);
    o.add_corners = corners ? 1 : 0;
    for (int attempt = 0; attempt <= kGrowths; ++attempt) {
        const size_t bb = dffd_binding_size(&bl), sb = dffd_sibson_size(&sl);
        FUZZ_CHECK(bb > 0 && sb > 0);
        fuzz::Arena a(bb + sb + DFFD_ARENA_ALIGN);
        dffd_binding b;
        dffd_sibson s;
        FUZZ_CHECK(dffd_binding_init(&b, &a.arena, &bl) == DFFD_OK);
        FUZZ_CHECK(dffd_sibson_init(&s, &a.arena, &sl) == DFFD_OK);
        uint32_t bad = 0xdeadu;
        const dffd_status st = dffd_freeze(&b, &s, model, nm, tri.empty() ? nullptr : tri.data(),
                                           (uint32_t)(tri.size() / 3), controls, m, &o, &bad);
        if (st == DFFD_ERR_CAPACITY) {
            sl.max_tets *= 2;
            sl.max_cavity = std::min(sl.max_tets, 2 * sl.max_cavity);
            continue;
        }
        if (st != DFFD_OK) {
            FUZZ_CHECK(b.n_vertices == 0);
            if (st == DFFD_ERR_OUTSIDE) FUZZ_CHECK(bad < nm);
            if (!all_finite(model, 3 * (size_t)nm) || !all_finite(controls, 3 * (size_t)m))
                FUZZ_CHECK(st == DFFD_ERR_INVALID_ARGUMENT);
            return;
        }
        FUZZ_CHECK(b.n_vertices == nm && b.n_mesh_controls == m && b.n_controls == m + (corners ? 8 : 0));
        FUZZ_CHECK(std::memcmp(b.rest, model, 3 * sizeof(double) * nm) == 0);
        FUZZ_CHECK(std::memcmp(b.control_rest, controls, 3 * sizeof(double) * m) == 0);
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
        return;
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
