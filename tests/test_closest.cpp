// Closest point on a mesh: the BVH query against a brute-force scan (bit for bit) and against an
// independent nanoflann centroid kd-tree search; the point-triangle routine against a dense
// long-double minimisation; degenerate triangles; bad input, capacity sweeps, fault injection;
// determinism and hint independence.
#include <doctest/doctest.h>

#include <algorithm>
#include <cfloat>
#include <iomanip>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/closest.h"
#include "test_util.h"

#ifdef DFFD_WITH_NANOFLANN
#include <nanoflann.hpp>
#endif

namespace {

using test_util::Rng;

struct Mesh {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
    uint32_t nv() const { return (uint32_t)(xyz.size() / 3); }
    uint32_t nt() const { return (uint32_t)(tri.size() / 3); }
    const double* v(uint32_t t, int j) const { return xyz.data() + 3 * (size_t)tri[3 * (size_t)t + j]; }
};

bool load_obj(const char* path, Mesh& m) { return test_util::read_obj(path, m.xyz, m.tri); }

const Mesh& head() {
    static Mesh m;
    static bool loaded = false;
    if (!loaded) {
        loaded = true;
        REQUIRE(load_obj(DFFD_DATA_DIR "/head_cgal.obj", m));
    }
    return m;
}

struct Built {
    test_util::ArenaBuffer mem;
    dffd_closest c;
};

dffd_status build(Built& b, const Mesh& m, dffd_closest_limits l) {
    const size_t bytes = dffd_closest_size(&l);
    REQUIRE(bytes > 0);
    b.mem.assign(bytes, 0);
    REQUIRE(((uintptr_t)b.mem.data() & 15) == 0);
    dffd_arena arena;
    dffd_arena_init(&arena, b.mem.data(), b.mem.size());
    REQUIRE(dffd_closest_init(&b.c, &arena, &l) == DFFD_OK);
    CHECK(arena.used == bytes);
    return dffd_closest_build(&b.c, m.xyz.data(), m.nv(), m.tri.data(), m.nt());
}

dffd_status build(Built& b, const Mesh& m) { return build(b, m, dffd_closest_limits{m.nv(), m.nt()}); }

// The reference: every triangle, the same routine, ties to the lower index.
dffd_closest_hit brute(const Mesh& m, const double* q) {
    dffd_closest_hit best{};
    best.dist2 = INFINITY;
    best.triangle = DFFD_CLOSEST_NONE;
    for (uint32_t t = 0; t < m.nt(); ++t) {
        dffd_closest_hit h;
        dffd_closest_point_triangle(q, m.v(t, 0), m.v(t, 1), m.v(t, 2), &h);
        if (h.dist2 < best.dist2) {
            best = h;
            best.triangle = t;
        }
    }
    return best;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_hit(const dffd_closest_hit& a, const dffd_closest_hit& b) {
    if (a.triangle != b.triangle || a.feature != b.feature || !same_bits(a.dist2, b.dist2)) return false;
    for (int k = 0; k < 3; ++k)
        if (!same_bits(a.bary[k], b.bary[k]) || !same_bits(a.point[k], b.point[k])) return false;
    return true;
}

std::string describe(const char* what, uint64_t seed, size_t i, const double* q, const dffd_closest_hit& got,
                     const dffd_closest_hit& want) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%s seed=%llu query=%zu q=(%.17g, %.17g, %.17g): got tri %u dist2 %.17g, want tri %u dist2 %.17g",
                  what, (unsigned long long)seed, i, q[0], q[1], q[2], got.triangle, got.dist2, want.triangle,
                  want.dist2);
    return buf;
}

struct Box3 {
    double lo[3], hi[3];
    double diag() const {
        return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                         (hi[2] - lo[2]) * (hi[2] - lo[2]));
    }
};

Box3 bounds(const Mesh& m) {
    Box3 b{{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}};
    for (uint32_t i = 0; i < m.nv(); ++i)
        for (int k = 0; k < 3; ++k) {
            b.lo[k] = std::min(b.lo[k], m.xyz[3 * i + k]);
            b.hi[k] = std::max(b.hi[k], m.xyz[3 * i + k]);
        }
    return b;
}

// Query families around a mesh.
enum Family { kNear, kFar, kInBox, kOnVertex, kOnEdge, kFamilies };
const char* kFamilyName[kFamilies] = {"near", "far", "in-box", "on-vertex", "on-edge"};

void make_query(const Mesh& m, const Box3& bb, Family fam, Rng& r, double* q) {
    const double diag = bb.diag();
    const uint32_t t = r.below(m.nt());
    const double *a = m.v(t, 0), *b = m.v(t, 1), *c = m.v(t, 2);
    switch (fam) {
        case kNear: {
            // A point of a random facet, moved off the surface by ~1% of the size (the noise of
            // the data the fit attaches).
            double s = r.uniform(), u = r.uniform();
            if (s + u > 1) {
                s = 1 - s;
                u = 1 - u;
            }
            for (int k = 0; k < 3; ++k)
                q[k] = a[k] + s * (b[k] - a[k]) + u * (c[k] - a[k]) + 0.01 * diag * r.normal();
            break;
        }
        case kFar: {
            double d[3] = {r.normal(), r.normal(), r.normal()};
            const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) + 1e-300;
            const double dist = diag * std::pow(10.0, 3.0 * r.uniform());
            for (int k = 0; k < 3; ++k) q[k] = 0.5 * (bb.lo[k] + bb.hi[k]) + dist * d[k] / len;
            break;
        }
        case kInBox:
            for (int k = 0; k < 3; ++k) {
                const double w = bb.hi[k] - bb.lo[k];
                q[k] = bb.lo[k] - 0.2 * w + 1.4 * w * r.uniform();
            }
            break;
        case kOnVertex: {
            const double* x = m.xyz.data() + 3 * (size_t)r.below(m.nv());
            q[0] = x[0];
            q[1] = x[1];
            q[2] = x[2];
            break;
        }
        case kOnEdge: {
            const double* e0 = a;
            const double* e1 = r.below(2) ? b : c;
            const double s = r.below(4) == 0 ? 0.5 : r.uniform();
            for (int k = 0; k < 3; ++k) q[k] = e0[k] + s * (e1[k] - e0[k]);
            break;
        }
        default: break;
    }
}

// A smooth random displacement of amplitude `amp` (sum of three plane waves per axis).
Mesh deformed(const Mesh& m, uint64_t seed, double amp) {
    Rng r(seed);
    const Box3 bb = bounds(m);
    const double diag = bb.diag();
    double kv[3][3][3], ph[3][3];
    for (int ax = 0; ax < 3; ++ax)
        for (int w = 0; w < 3; ++w) {
            for (int k = 0; k < 3; ++k) kv[ax][w][k] = 2.0 * 3.141592653589793 * r.normal() / diag;
            ph[ax][w] = 6.283185307179586 * r.uniform();
        }
    Mesh d = m;
    for (uint32_t i = 0; i < m.nv(); ++i) {
        const double* x = m.xyz.data() + 3 * (size_t)i;
        for (int ax = 0; ax < 3; ++ax) {
            double s = 0;
            for (int w = 0; w < 3; ++w)
                s += std::sin(kv[ax][w][0] * x[0] + kv[ax][w][1] * x[1] + kv[ax][w][2] * x[2] + ph[ax][w]);
            d.xyz[3 * (size_t)i + ax] = x[ax] + amp * diag * s / 3.0;
        }
    }
    return d;
}

// Runs `n_per_family` queries of each family against brute force with an absent, a bad (random)
// and a good (the answer itself) hint, and the answer of `previous` (the structure built on the
// mesh before a deformation: the hint of the fit's next iteration); checks every answer bit for
// bit. Returns the queries run.
size_t check_against_brute(const Mesh& m, const Built& b, uint64_t seed, uint32_t n_per_family,
                           const Built* previous = nullptr) {
    Rng r(seed);
    const Box3 bb = bounds(m);
    size_t i = 0, failures = 0;
    dffd_closest_stats st{};
    for (int f = 0; f < kFamilies; ++f) {
        for (uint32_t j = 0; j < n_per_family; ++j, ++i) {
            double q[3];
            make_query(m, bb, (Family)f, r, q);
            const dffd_closest_hit want = brute(m, q);
            uint32_t prev_hint = DFFD_CLOSEST_NONE;
            if (previous) {
                dffd_closest_hit ph;
                REQUIRE(dffd_closest_query(&previous->c, q, DFFD_CLOSEST_NONE, &ph) == DFFD_OK);
                prev_hint = ph.triangle;
            }
            const uint32_t hints[4] = {DFFD_CLOSEST_NONE, r.below(m.nt()), want.triangle, prev_hint};
            for (int h = 0; h < 4; ++h) {
                dffd_closest_hit got;
                memset(&got, 0xab, sizeof got);
                REQUIRE(dffd_closest_query_stats(&b.c, q, hints[h], &got, &st) == DFFD_OK);
                if (!same_hit(got, want) && failures++ < 5) {
                    const std::string msg = describe(kFamilyName[f], seed, i, q, got, want) + " hint " + std::to_string(hints[h]);
                    FAIL_CHECK(msg);
                }
            }
        }
    }
    CHECK(failures == 0);
    CHECK(st.queries == 4 * i);
    CHECK(st.nodes_visited >= st.queries);
    CHECK(st.triangles_tested >= st.queries);
    MESSAGE("seed " << seed << ": " << i << " queries x 4 hints, " << (double)st.nodes_visited / (double)st.queries
                    << " nodes and " << (double)st.triangles_tested / (double)st.queries << " triangles per query");
    return i;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The point-triangle routine.

namespace {

typedef long double LD;

LD ld_dist2(const double* q, const LD* p) {
    LD s = 0;
    for (int k = 0; k < 3; ++k) s += ((LD)q[k] - p[k]) * ((LD)q[k] - p[k]);
    return s;
}

// min over the closed segment x0 x1 of |q - x|^2, in long double.
LD ld_segment(const double* q, const double* x0, const double* x1) {
    LD e[3], w[3], ee = 0, ew = 0;
    for (int k = 0; k < 3; ++k) {
        e[k] = (LD)x1[k] - x0[k];
        w[k] = (LD)q[k] - x0[k];
        ee += e[k] * e[k];
        ew += e[k] * w[k];
    }
    LD t = ee > 0 ? ew / ee : 0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    LD p[3];
    for (int k = 0; k < 3; ++k) p[k] = x0[k] + t * e[k];
    return ld_dist2(q, p);
}

// The minimum in closed form, in long double: the projection on the plane (the 2 x 2 normal
// equations) when it falls inside, else the best of the three edges. Every candidate is a point
// of the triangle, so this is an upper bound of the true minimum, and within long-double rounding
// of it unless the triangle is flat (then the edges keep it within the smallest height squared).
LD closed_form_min(const double* q, const double* a, const double* b, const double* c) {
    LD e1[3], e2[3], w[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (LD)b[k] - a[k];
        e2[k] = (LD)c[k] - a[k];
        w[k] = (LD)q[k] - a[k];
    }
    LD m11 = 0, m12 = 0, m22 = 0, r1 = 0, r2 = 0;
    for (int k = 0; k < 3; ++k) {
        m11 += e1[k] * e1[k];
        m12 += e1[k] * e2[k];
        m22 += e2[k] * e2[k];
        r1 += e1[k] * w[k];
        r2 += e2[k] * w[k];
    }
    LD best = std::min(ld_segment(q, a, b), std::min(ld_segment(q, b, c), ld_segment(q, c, a)));
    const LD det = m11 * m22 - m12 * m12;
    if (det > 0) {
        const LD s = (r1 * m22 - r2 * m12) / det, t = (r2 * m11 - r1 * m12) / det;
        if (s >= 0 && t >= 0 && s + t <= 1) {
            LD p[3];
            for (int k = 0; k < 3; ++k) p[k] = a[k] + s * e1[k] + t * e2[k];
            best = std::min(best, ld_dist2(q, p));
        }
    }
    return best;
}

// Brute-force minimisation over a 64 x 64 barycentric grid (2145 points of the triangle): an
// upper bound of the minimum that checks the closed form.
LD grid_min(const double* q, const double* a, const double* b, const double* c) {
    LD best = INFINITY;
    const int n = 64;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) {
            const LD s = (LD)i / n, t = (LD)j / n;
            LD p[3];
            for (int k = 0; k < 3; ++k) p[k] = a[k] + s * ((LD)b[k] - a[k]) + t * ((LD)c[k] - a[k]);
            best = std::min(best, ld_dist2(q, p));
        }
    return best;
}

struct RoutineCheck {
    double worst_above = 0, worst_below = 0;  // in units of the tolerance
    size_t n = 0, nan = 0, bad_bary = 0, bad_point = 0, bad_feature = 0, bad_dist = 0;
};

// One routine call checked against the minimum.
void check_routine(const double* q, const double* a, const double* b, const double* c,
                   RoutineCheck& rc, uint64_t seed, size_t i) {
    dffd_closest_hit h;
    dffd_closest_point_triangle(q, a, b, c, &h);
    rc.n++;
    bool finite = std::isfinite(h.dist2);
    for (int k = 0; k < 3; ++k) finite = finite && std::isfinite(h.bary[k]) && std::isfinite(h.point[k]);
    if (!finite) {
        if (rc.nan++ < 3) FAIL_CHECK("non-finite result, seed " << seed << " case " << i);
        return;
    }
    CHECK(h.triangle == DFFD_CLOSEST_NONE);
    // Barycentric coordinates: >= 0, sum 1 up to rounding; the feature from their zeros.
    const double sum = h.bary[0] + h.bary[1] + h.bary[2];
    if (h.bary[0] < 0 || h.bary[1] < 0 || h.bary[2] < 0 || std::fabs(sum - 1) > 4e-16) {
        if (rc.bad_bary++ < 3) FAIL_CHECK("bary " << h.bary[0] << " " << h.bary[1] << " " << h.bary[2] << " seed " << seed << " case " << i);
    }
    const int zeros = (h.bary[0] == 0) + (h.bary[1] == 0) + (h.bary[2] == 0);
    const uint32_t want_feature = zeros == 0 ? DFFD_CLOSEST_FACE : zeros == 1 ? DFFD_CLOSEST_EDGE : DFFD_CLOSEST_VERTEX;
    if (h.feature != want_feature && rc.bad_feature++ < 3) FAIL_CHECK("feature, seed " << seed << " case " << i);
    // The point: inside the triangle's box (the lemma pruning rests on), equal to the
    // barycentric combination up to rounding, and dist2 is exactly its squared distance.
    LD scale = 0, lmax2 = 0;
    const double* v[3] = {a, b, c};
    for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) scale = std::max(scale, (LD)std::fabs(v[j][k]));
    for (int k = 0; k < 3; ++k) scale = std::max(scale, (LD)std::fabs(q[k]));
    for (int j = 0; j < 3; ++j) {
        LD e2 = 0;
        for (int k = 0; k < 3; ++k) e2 += ((LD)v[(j + 1) % 3][k] - v[j][k]) * ((LD)v[(j + 1) % 3][k] - v[j][k]);
        lmax2 = std::max(lmax2, e2);
    }
    bool point_ok = true;
    for (int k = 0; k < 3; ++k) {
        const double lo = std::min(a[k], std::min(b[k], c[k])), hi = std::max(a[k], std::max(b[k], c[k]));
        point_ok = point_ok && h.point[k] >= lo && h.point[k] <= hi;
        const LD comb = h.bary[0] * (LD)a[k] + h.bary[1] * (LD)b[k] + h.bary[2] * (LD)c[k];
        point_ok = point_ok && std::fabs((double)(comb - h.point[k])) <= 1e-14 * (double)scale + 1e-300;
    }
    const double dx = q[0] - h.point[0], dy = q[1] - h.point[1], dz = q[2] - h.point[2];
    point_ok = point_ok && same_bits(h.dist2, ((dx * dx) + (dy * dy)) + (dz * dz));
    if (!point_ok && rc.bad_point++ < 3) FAIL_CHECK("point, seed " << seed << " case " << i);
    // The distance: within rounding of the point (4e-16 of the largest coordinate in position)
    // of the closed-form minimum, both ways; flat triangles get the slack of their analysis (the
    // reference itself is then only that good). The grid minimum checks the closed form.
    const LD ref = closed_form_min(q, a, b, c);
    const LD grid = grid_min(q, a, b, c);
    // Error model: the point is off by rounding of the coordinates (4e-16 scale) plus that of
    // the face's barycentric coordinates (4e-16 L^2 / h for h / L > 2^-10, the fast path);
    // flatter triangles by min(h, 1e-16 L^2 / h) (sliver_closest), with a factor 4 of margin.
    LD area2 = 0;  // |ab x ac|^2
    {
        const LD e1[3] = {(LD)b[0] - a[0], (LD)b[1] - a[1], (LD)b[2] - a[2]};
        const LD e2[3] = {(LD)c[0] - a[0], (LD)c[1] - a[1], (LD)c[2] - a[2]};
        const LD n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        area2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    }
    const LD lmax = std::sqrt(lmax2);
    const LD hrel = lmax2 > 0 ? std::sqrt(area2) / lmax2 : 0;  // h / L
    LD pos_err = 4e-16L * scale;
    if (hrel > 1.0L / 1024) pos_err += 4 * 4e-16L * lmax / hrel;
    else if (hrel > 0) pos_err += 4 * std::min(hrel * lmax, 1e-16L * lmax / hrel);
    const LD d = std::sqrt(ref);
    const LD tol = 2 * d * pos_err + pos_err * pos_err + 1e-15L * ref + 1e-300L;
    if (!(ref <= grid * (1 + 1e-15L) + 1e-300L) && rc.bad_dist++ < 3)
        FAIL_CHECK("closed form " << (double)ref << " above the grid minimum " << (double)grid << " seed " << seed << " case " << i);
    const LD diff = (LD)h.dist2 - ref;
    const LD above = diff / tol, below = -diff / tol;
    rc.worst_above = std::max(rc.worst_above, (double)above);
    rc.worst_below = std::max(rc.worst_below, (double)below);
    if ((above > 1 || below > 1) && rc.bad_dist++ < 3)
        FAIL_CHECK(std::setprecision(17) << "q " << q[0] << "," << q[1] << "," << q[2] << " a " << a[0] << "," << a[1] << "," << a[2] << " b " << b[0] << "," << b[1] << "," << b[2] << " c " << c[0] << "," << c[1] << "," << c[2] << " feature " << h.feature << " dist2 " << h.dist2 << " vs minimum " << (double)ref << " (tol " << (double)tol << ") seed " << seed << " case " << i);
}

void random_point(Rng& r, double scale, double* p) {
    for (int k = 0; k < 3; ++k) p[k] = scale * (2 * r.uniform() - 1);
}

// A query around the triangle: near its plane, above it, or far.
// nt separate triangles of about `size`, their centres in a unit box.
Mesh random_soup(Rng& r, uint32_t nt, double size) {
    Mesh m;
    for (uint32_t t = 0; t < nt; ++t) {
        double centre[3];
        random_point(r, 1.0, centre);
        for (int j = 0; j < 3; ++j) {
            for (int k = 0; k < 3; ++k) m.xyz.push_back(centre[k] + size * r.normal());
            m.tri.push_back(3 * t + (uint32_t)j);
        }
    }
    return m;
}

void query_around(Rng& r, const double* a, const double* b, const double* c, double* q) {
    double centre[3], ext = 0;
    for (int k = 0; k < 3; ++k) {
        centre[k] = (a[k] + b[k] + c[k]) / 3;
        ext = std::max(ext, std::max(std::fabs(a[k] - centre[k]), std::max(std::fabs(b[k] - centre[k]), std::fabs(c[k] - centre[k]))));
    }
    if (ext == 0) ext = 1;
    const uint32_t kind = r.below(4);
    const double s = kind == 0 ? 0.01 : kind == 1 ? 1.0 : kind == 2 ? 3.0 : 1000.0;
    for (int k = 0; k < 3; ++k) q[k] = centre[k] + s * ext * (2 * r.uniform() - 1);
    if (kind == 0) {  // in the plane of the triangle, inside or just outside
        const double s1 = 1.4 * r.uniform() - 0.2, t1 = 1.4 * r.uniform() - 0.2;
        for (int k = 0; k < 3; ++k) q[k] = a[k] + s1 * (b[k] - a[k]) + t1 * (c[k] - a[k]);
    }
}

}  // namespace

TEST_CASE("point-triangle routine against dense minimisation: well-shaped triangles") {
    const uint64_t seed = 11;
    Rng r(seed);
    RoutineCheck rc;
    for (size_t i = 0; i < 1500; ++i) {
        double a[3], b[3], c[3], q[3];
        const double scale = i % 3 == 0 ? 1.0 : (i % 3 == 1 ? 1e-6 : 1e6);
        random_point(r, scale, a);
        random_point(r, scale, b);
        random_point(r, scale, c);
        if (i % 5 == 0) {  // far from the origin: translation by 1000 sizes
            for (int k = 0; k < 3; ++k) {
                a[k] += 1e3 * scale;
                b[k] += 1e3 * scale;
                c[k] += 1e3 * scale;
            }
        }
        query_around(r, a, b, c, q);
        check_routine(q, a, b, c, rc, seed, i);
    }
    MESSAGE("worst excess " << rc.worst_above << " / deficit " << rc.worst_below << " of tolerance over " << rc.n);
    CHECK(rc.nan == 0);
}

TEST_CASE("point-triangle routine: exact vertex, edge and face regions") {
    // A right triangle in z = 0 with exact arithmetic: every region and its closed-form answer.
    const double a[3] = {0, 0, 0}, b[3] = {4, 0, 0}, c[3] = {0, 4, 0};
    struct Case {
        double q[3];
        double point[3];
        uint32_t feature;
    } cases[] = {
        {{-1, -1, 3}, {0, 0, 0}, DFFD_CLOSEST_VERTEX}, {{5, -1, 0}, {4, 0, 0}, DFFD_CLOSEST_VERTEX},
        {{-1, 6, -2}, {0, 4, 0}, DFFD_CLOSEST_VERTEX}, {{2, -3, 1}, {2, 0, 0}, DFFD_CLOSEST_EDGE},
        {{-3, 1, 0}, {0, 1, 0}, DFFD_CLOSEST_EDGE},    {{3, 3, 5}, {2, 2, 0}, DFFD_CLOSEST_EDGE},
        {{1, 1, 7}, {1, 1, 0}, DFFD_CLOSEST_FACE},     {{1, 2, 0}, {1, 2, 0}, DFFD_CLOSEST_FACE},
        {{0, 0, 0}, {0, 0, 0}, DFFD_CLOSEST_VERTEX},   {{2, 0, 0}, {2, 0, 0}, DFFD_CLOSEST_EDGE},
    };
    for (const Case& k : cases) {
        dffd_closest_hit h;
        dffd_closest_point_triangle(k.q, a, b, c, &h);
        CAPTURE(k.q[0]);
        CAPTURE(k.q[1]);
        CAPTURE(k.q[2]);
        CHECK(h.feature == k.feature);
        for (int j = 0; j < 3; ++j) CHECK(h.point[j] == k.point[j]);
        double d2 = 0;
        for (int j = 0; j < 3; ++j) d2 += (k.q[j] - k.point[j]) * (k.q[j] - k.point[j]);
        CHECK(h.dist2 == d2);
    }
}

// The closed-form reference of flat triangles needs long double wider than double (x86-64:
// 64 bits, AArch64: 113); where it is double (32-bit ARM) the case is skipped, and says so.
TEST_CASE("point-triangle routine: degenerate and flat triangles" * doctest::skip(LDBL_MANT_DIG < 64)) {
    const uint64_t seed = 12;
    Rng r(seed);
    RoutineCheck exact, flat;
    for (size_t i = 0; i < 1200; ++i) {
        double a[3], b[3], c[3], q[3];
        random_point(r, 1.0, a);
        random_point(r, 1.0, b);
        const uint32_t kind = (uint32_t)(i % 8);
        switch (kind) {
            case 0:  // all three equal
                std::memcpy(b, a, sizeof a);
                std::memcpy(c, a, sizeof a);
                break;
            case 1:  // a == b
                random_point(r, 1.0, c);
                std::memcpy(b, a, sizeof a);
                break;
            case 2:  // b == c
                std::memcpy(c, b, sizeof b);
                break;
            case 3:  // a == c
                std::memcpy(c, a, sizeof a);
                break;
            case 4: {  // exactly collinear (small integers: every product exact)
                const double o[3] = {(double)r.below(8), (double)r.below(8), (double)r.below(8)};
                const double e[3] = {(double)r.below(5) - 2, (double)r.below(5) - 2, 1.0};
                const double s[3] = {0, (double)r.below(4) + 1, (double)r.below(9) - 4};
                for (int k = 0; k < 3; ++k) {
                    a[k] = o[k] + s[0] * e[k];
                    b[k] = o[k] + s[1] * e[k];
                    c[k] = o[k] + s[2] * e[k];
                }
                break;
            }
            case 5: {  // collinear up to rounding: c = a + t (b - a), t in (-1, 2)
                const double t = 3 * r.uniform() - 1;
                for (int k = 0; k < 3; ++k) c[k] = a[k] + t * (b[k] - a[k]);
                break;
            }
            default: {  // flat: height 10^-e of the size, e in 1..16 (caps and needles)
                const double e = 1 + (double)r.below(16);
                const double t = kind == 6 ? r.uniform() : 1 + 2 * r.uniform();
                double n[3];
                random_point(r, 1.0, n);
                for (int k = 0; k < 3; ++k) c[k] = a[k] + t * (b[k] - a[k]) + std::pow(10.0, -e) * n[k];
                break;
            }
        }
        query_around(r, a, b, c, q);
        check_routine(q, a, b, c, kind < 6 ? exact : flat, seed, i);
    }
    MESSAGE("degenerate: worst excess " << exact.worst_above << " deficit " << exact.worst_below << " of tolerance over " << exact.n);
    MESSAGE("flat: worst excess " << flat.worst_above << " deficit " << flat.worst_below << " of tolerance over " << flat.n);
    CHECK(exact.nan == 0);
    CHECK(flat.nan == 0);
}

// ---------------------------------------------------------------------------------------------
// The hierarchy against brute force.

namespace {

// Structural invariants: ranges partition, order / leaf_of inverse, boxes contain their
// triangles, depth within the proven bound.
void check_tree(const Built& b, const Mesh& m) {
    const dffd_closest& c = b.c;
    REQUIRE(c.built);
    REQUIRE(c.n_triangles == m.nt());
    CHECK(c.max_depth <= 30);
    CHECK(c.n_nodes <= std::max<uint32_t>(1, m.nt() - 1));
    CHECK(((uintptr_t)c.nodes & 63) == 0);
    std::vector<int> seen(m.nt(), 0);
    for (uint32_t p = 0; p < m.nt(); ++p) {
        REQUIRE(c.order[p] < m.nt());
        seen[c.order[p]]++;
        CHECK(c.leaf_of[c.order[p]] == p);
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) CHECK(c.tri_cache[9 * (size_t)p + 3 * j + k] == m.v(c.order[p], j)[k]);
    }
    for (uint32_t t = 0; t < m.nt(); ++t) CHECK(seen[t] == 1);
    size_t bad = 0;
    for (uint32_t i = 0; i < c.n_nodes; ++i) {
        const dffd_closest_node& nd = c.nodes[i];
        REQUIRE(nd.count >= 1);
        REQUIRE(nd.count <= 4);
        CHECK(nd.count >= (i == 0 && m.nt() == 1 ? 1u : 2u));
        uint32_t leaf_mask = 0;
        for (uint32_t k = 0; k < nd.count; ++k)
            if (nd.child[k] & DFFD_CLOSEST_LEAF_BIT) leaf_mask |= 1u << k;
        CHECK(nd.leaf_mask == leaf_mask);
        uint32_t next = nd.first;
        for (uint32_t k = 0; k < nd.count; ++k) {
            uint32_t first, n;
            if (nd.child[k] & DFFD_CLOSEST_LEAF_BIT) {
                first = nd.child[k] & ~DFFD_CLOSEST_LEAF_BIT;
                n = 1;
            } else {
                REQUIRE(nd.child[k] > i);
                REQUIRE(nd.child[k] < c.n_nodes);
                const dffd_closest_node& ch = c.nodes[nd.child[k]];
                first = ch.first;
                n = ch.n_tris;
            }
            CHECK(first == next);
            next = first + n;
            for (uint32_t p = first; p < first + n; ++p)
                for (int j = 0; j < 3; ++j)
                    for (int a = 0; a < 3; ++a) {
                        const double x = m.v(c.order[p], j)[a];
                        if (x < nd.lo[a][k] || x > nd.hi[a][k]) ++bad;
                    }
        }
        CHECK(next == nd.first + nd.n_tris);
    }
    CHECK(bad == 0);
}

Mesh scaled(const Mesh& m, double s, double shift) {
    Mesh r = m;
    for (double& x : r.xyz) x = x * s + shift;
    return r;
}

}  // namespace

TEST_CASE("head: BVH answers equal brute force bit for bit (near, far, in box, on vertices and edges)") {
    const Mesh& m = head();
    Built b;
    REQUIRE(build(b, m) == DFFD_OK);
    check_tree(b, m);
    MESSAGE("head: " << m.nt() << " triangles, " << b.c.n_nodes << " nodes, depth " << b.c.max_depth);
    check_against_brute(m, b, 101, 2000);
}

TEST_CASE("deformed heads: brute force, with the previous iteration's answers as hints") {
    const Mesh& m = head();
    Built prev;
    REQUIRE(build(prev, m) == DFFD_OK);
    const double amps[3] = {0.005, 0.03, 0.15};
    for (int i = 0; i < 3; ++i) {
        const uint64_t seed = 200 + (uint64_t)i;
        CAPTURE(seed);
        const Mesh d = deformed(m, seed, amps[i]);
        Built b;
        REQUIRE(build(b, d) == DFFD_OK);
        check_tree(b, d);
        check_against_brute(d, b, seed, 300, &prev);
    }
}

TEST_CASE("scaled and translated heads: brute force") {
    const Mesh& m = head();
    const double scales[3][2] = {{1e-9, 0}, {1e9, 0}, {1, 1e7}};
    for (int i = 0; i < 3; ++i) {
        const uint64_t seed = 300 + (uint64_t)i;
        CAPTURE(seed);
        const Mesh s = scaled(m, scales[i][0], scales[i][1]);
        Built b;
        REQUIRE(build(b, s) == DFFD_OK);
        check_against_brute(s, b, seed, 120);
    }
}

TEST_CASE("random triangle soups and tiny meshes: brute force") {
    for (uint64_t seed = 400; seed < 412; ++seed) {
        CAPTURE(seed);
        Rng r(seed);
        const uint32_t nt = seed < 406 ? (uint32_t)(seed - 399) : 50 + r.below(1500);  // 1..6, then larger
        const Mesh m = random_soup(r, nt, seed % 2 ? 0.05 : 0.5);
        Built b;
        REQUIRE(build(b, m) == DFFD_OK);
        check_tree(b, m);
        check_against_brute(m, b, seed, 40);
    }
}

namespace {

// An n x n grid of unit squares in z = 0, two triangles each, then every triangle again
// (duplicates, higher indices) with its vertices in another order: many exact ties.
Mesh tie_grid(int n) {
    Mesh m;
    for (int y = 0; y <= n; ++y)
        for (int x = 0; x <= n; ++x) {
            m.xyz.push_back(x);
            m.xyz.push_back(y);
            m.xyz.push_back(0);
        }
    auto id = [&](int x, int y) { return (uint32_t)(y * (n + 1) + x); };
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const uint32_t t[6] = {id(x, y), id(x + 1, y), id(x + 1, y + 1), id(x, y), id(x + 1, y + 1), id(x, y + 1)};
            m.tri.insert(m.tri.end(), t, t + 6);
        }
    const size_t base = m.tri.size();
    for (size_t i = 0; i < base; i += 3) {
        m.tri.push_back(m.tri[i + 1]);
        m.tri.push_back(m.tri[i + 2]);
        m.tri.push_back(m.tri[i]);
    }
    return m;
}

}  // namespace

TEST_CASE("exact ties resolve to the lower index: grid with duplicates, collapsed triangles") {
    // A 12 x 12 grid of unit squares in z = 0, two triangles each, then every triangle again
    // (duplicates, higher indices) with its vertices in another order. Queries on lattice and
    // half-lattice points at integer heights: many triangles at exactly the same distance.
    const int g = 12;
    Mesh m = tie_grid(g);
    const size_t base = m.tri.size() / 2;  // the duplicates' first index, times 3
    Built b;
    REQUIRE(build(b, m) == DFFD_OK);
    check_tree(b, m);
    Rng r(500);
    size_t bad = 0, n = 0;
    for (int y = -2; y <= 2 * g + 2; ++y)
        for (int x = -2; x <= 2 * g + 2; ++x) {
            const double q[3] = {0.5 * x, 0.5 * y, (double)r.below(3) - 1.0};
            const dffd_closest_hit want = brute(m, q);
            const uint32_t hints[3] = {DFFD_CLOSEST_NONE, r.below(m.nt()), (uint32_t)(base / 3) + want.triangle};
            for (uint32_t h : hints) {
                dffd_closest_hit got;
                REQUIRE(dffd_closest_query(&b.c, q, h, &got) == DFFD_OK);
                ++n;
                if (!same_hit(got, want) && bad++ < 5) FAIL_CHECK(describe("grid", 500, n, q, got, want));
            }
        }
    CHECK(bad == 0);

    // Every triangle collapsed to one point: every query ties, triangle 0 wins.
    Mesh p;
    for (int k = 0; k < 3; ++k) p.xyz.push_back(0.25);
    for (uint32_t t = 0; t < 40; ++t)
        for (int j = 0; j < 3; ++j) p.tri.push_back(0);
    Built bp;
    REQUIRE(build(bp, p) == DFFD_OK);
    for (int i = 0; i < 20; ++i) {
        double q[3];
        random_point(r, 2.0, q);
        dffd_closest_hit got;
        REQUIRE(dffd_closest_query(&bp.c, q, r.below(40), &got) == DFFD_OK);
        CHECK(got.triangle == 0);
        CHECK(same_hit(got, brute(p, q)));
    }
}

#ifdef DFFD_WITH_NANOFLANN
namespace {

// The second reference: a nanoflann kd-tree over the triangle centroids. The nearest centroid's
// triangle gives a distance d0; every triangle within d0 has its centroid within d0 + rmax (rmax
// the largest centroid-to-vertex distance), so a radius search of that radius (inflated by 1e-9
// against rounding) holds the answer; its candidates are scanned with the routine, ties to the
// lower index.
struct Centroids {
    std::vector<double> c;
    size_t kdtree_get_point_count() const { return c.size() / 3; }
    double kdtree_get_pt(size_t i, size_t d) const { return c[3 * i + d]; }
    template <class B>
    bool kdtree_get_bbox(B&) const { return false; }
};
typedef nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Centroids>, Centroids, 3, uint32_t>
    CentroidTree;

struct NanoRef {
    const Mesh& m;
    Centroids cloud;
    double rmax = 0;
    CentroidTree* tree = nullptr;
    explicit NanoRef(const Mesh& mesh) : m(mesh) {
        for (uint32_t t = 0; t < m.nt(); ++t) {
            double g[3];
            for (int k = 0; k < 3; ++k) g[k] = (m.v(t, 0)[k] + m.v(t, 1)[k] + m.v(t, 2)[k]) / 3;
            for (int j = 0; j < 3; ++j) {
                double d = 0;
                for (int k = 0; k < 3; ++k) d += (m.v(t, j)[k] - g[k]) * (m.v(t, j)[k] - g[k]);
                rmax = std::max(rmax, std::sqrt(d));
            }
            cloud.c.insert(cloud.c.end(), g, g + 3);
        }
        tree = new CentroidTree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(8));
        tree->buildIndex();
    }
    ~NanoRef() { delete tree; }
    dffd_closest_hit query(const double* q, size_t* candidates) const {
        uint32_t k0 = 0;
        double dk = 0;
        tree->knnSearch(q, 1, &k0, &dk);
        dffd_closest_hit h0;
        dffd_closest_point_triangle(q, m.v(k0, 0), m.v(k0, 1), m.v(k0, 2), &h0);
        const double rad = (std::sqrt(h0.dist2) + rmax) * (1 + 1e-9) + 1e-300;
        std::vector<std::pair<uint32_t, double>> found;
        tree->radiusSearch(q, rad * rad, found, nanoflann::SearchParams(32, 0, false));
        *candidates = found.size();
        dffd_closest_hit best{};
        best.dist2 = INFINITY;
        best.triangle = DFFD_CLOSEST_NONE;
        for (const auto& f : found) {
            dffd_closest_hit h;
            dffd_closest_point_triangle(q, m.v(f.first, 0), m.v(f.first, 1), m.v(f.first, 2), &h);
            if (h.dist2 < best.dist2 || (h.dist2 == best.dist2 && f.first < best.triangle)) {
                best = h;
                best.triangle = f.first;
            }
        }
        return best;
    }
};

}  // namespace

TEST_CASE("nanoflann centroid search agrees with brute force and with the BVH") {
    const Mesh& h = head();
    const Mesh d = deformed(h, 600, 0.05);
    const Mesh* meshes[2] = {&h, &d};
    for (int i = 0; i < 2; ++i) {
        const uint64_t seed = 600 + (uint64_t)i;
        CAPTURE(seed);
        const Mesh& m = *meshes[i];
        Built b;
        REQUIRE(build(b, m) == DFFD_OK);
        const NanoRef ref(m);
        Rng r(seed);
        const Box3 bb = bounds(m);
        size_t bad_brute = 0, bad_bvh = 0, cand = 0, n = 0;
        for (int f = 0; f < kFamilies; ++f)
            for (int j = 0; j < 300; ++j, ++n) {
                double q[3];
                make_query(m, bb, (Family)f, r, q);
                size_t c = 0;
                const dffd_closest_hit want = ref.query(q, &c);
                cand += c;
                if (!same_hit(brute(m, q), want) && bad_brute++ < 3) FAIL_CHECK(describe("nanoflann vs brute", seed, n, q, brute(m, q), want));
                dffd_closest_hit got;
                REQUIRE(dffd_closest_query(&b.c, q, DFFD_CLOSEST_NONE, &got) == DFFD_OK);
                if (!same_hit(got, want) && bad_bvh++ < 3) FAIL_CHECK(describe("bvh vs nanoflann", seed, n, q, got, want));
            }
        CHECK(bad_brute == 0);
        CHECK(bad_bvh == 0);
        MESSAGE("nanoflann: " << (double)cand / (double)n << " candidates per query (rmax " << ref.rmax << ")");
    }
}
#endif

// ---------------------------------------------------------------------------------------------
// API: batch, bad input, memory, determinism.

TEST_CASE("batch queries equal single queries; stats add up") {
    const Mesh& m = head();
    Built b;
    REQUIRE(build(b, m) == DFFD_OK);
    Rng r(700);
    const Box3 bb = bounds(m);
    const uint32_t n = 501;  // odd: the batch's pairs and its last single query
    std::vector<double> q(3 * n);
    std::vector<uint32_t> hints(n);
    for (uint32_t i = 0; i < n; ++i) {
        make_query(m, bb, (Family)(i % kFamilies), r, q.data() + 3 * i);
        hints[i] = i % 3 == 0 ? DFFD_CLOSEST_NONE : r.below(m.nt());
    }
    std::vector<dffd_closest_hit> hits(n), nohint(n);
    dffd_closest_stats st{}, st1{};
    REQUIRE(dffd_closest_query_batch(&b.c, n, q.data(), hints.data(), hits.data(), &st) == DFFD_OK);
    REQUIRE(dffd_closest_query_batch(&b.c, n, q.data(), nullptr, nohint.data(), nullptr) == DFFD_OK);
    for (uint32_t i = 0; i < n; ++i) {
        dffd_closest_hit one;
        REQUIRE(dffd_closest_query_stats(&b.c, q.data() + 3 * i, hints[i], &one, &st1) == DFFD_OK);
        CHECK(same_hit(one, hits[i]));
        CHECK(same_hit(one, nohint[i]));
    }
    // Scattered points: every run is below the packet minimum, so the batch does the single
    // searches' work.
    CHECK(st.queries == n);
    CHECK(st.nodes_visited == st1.nodes_visited);
    CHECK(st.triangles_tested == st1.triangles_tested);
    // A bad entry anywhere: nothing is written.
    std::vector<dffd_closest_hit> untouched(n);
    memset(untouched.data(), 0x5a, n * sizeof(dffd_closest_hit));
    const std::vector<dffd_closest_hit> copy = untouched;
    q[3 * 400 + 1] = NAN;
    CHECK(dffd_closest_query_batch(&b.c, n, q.data(), hints.data(), untouched.data(), nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(std::memcmp(untouched.data(), copy.data(), n * sizeof(dffd_closest_hit)) == 0);
    q[3 * 400 + 1] = 0;
    hints[17] = m.nt();
    CHECK(dffd_closest_query_batch(&b.c, n, q.data(), hints.data(), untouched.data(), nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query_batch(&b.c, 0, nullptr, nullptr, nullptr, nullptr) == DFFD_OK);
}

TEST_CASE("bad input is reported, the structure left unbuilt") {
    Mesh m;
    const double v[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    m.xyz.assign(v, v + 12);
    const uint32_t t[] = {0, 1, 2, 0, 2, 3, 0, 3, 1};
    m.tri.assign(t, t + 9);
    const dffd_closest_limits l{4, 3};
    Built b;
    REQUIRE(build(b, m, l) == DFFD_OK);
    const double q[3] = {0.2, 0.2, 0.2};
    dffd_closest_hit h;
    REQUIRE(dffd_closest_query(&b.c, q, DFFD_CLOSEST_NONE, &h) == DFFD_OK);

    // Queries.
    const double nanq[3] = {0.0, NAN, 0.0}, infq[3] = {INFINITY, 0, 0}, hugeq[3] = {0, 0, 1e65};
    CHECK(dffd_closest_query(&b.c, nanq, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query(&b.c, infq, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query(&b.c, hugeq, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query(&b.c, q, 3, &h) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query(&b.c, q, 2, &h) == DFFD_OK);
    CHECK(dffd_closest_query(nullptr, q, 0, &h) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query(&b.c, nullptr, 0, &h) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_query(&b.c, q, 0, nullptr) == DFFD_ERR_INVALID_ARGUMENT);

    // Builds that fail leave it unbuilt: queries then report the state.
    auto fails_with = [&](const std::vector<double>& xyz, uint32_t nv, const std::vector<uint32_t>& tri,
                          uint32_t nt, dffd_status want) {
        REQUIRE(dffd_closest_build(&b.c, m.xyz.data(), 4, m.tri.data(), 3) == DFFD_OK);
        CHECK(dffd_closest_build(&b.c, xyz.empty() ? nullptr : xyz.data(), nv, tri.empty() ? nullptr : tri.data(), nt) == want);
        CHECK(b.c.built == 0);
        CHECK(dffd_closest_query(&b.c, q, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_STATE);
    };
    std::vector<double> bad = m.xyz;
    bad[4] = NAN;
    fails_with(bad, 4, m.tri, 3, DFFD_ERR_INVALID_ARGUMENT);
    bad[4] = -INFINITY;
    fails_with(bad, 4, m.tri, 3, DFFD_ERR_INVALID_ARGUMENT);
    bad[4] = 2e64;
    fails_with(bad, 4, m.tri, 3, DFFD_ERR_INVALID_ARGUMENT);
    std::vector<uint32_t> badt = m.tri;
    badt[5] = 4;
    fails_with(m.xyz, 4, badt, 3, DFFD_ERR_INVALID_ARGUMENT);
    badt[5] = 0xffffffffu;
    fails_with(m.xyz, 4, badt, 3, DFFD_ERR_INVALID_ARGUMENT);
    fails_with(m.xyz, 3, m.tri, 3, DFFD_ERR_INVALID_ARGUMENT);  // vertex 3 beyond n_vertices
    fails_with(m.xyz, 4, m.tri, 0, DFFD_ERR_INVALID_ARGUMENT);  // nothing to search
    fails_with({}, 4, m.tri, 3, DFFD_ERR_INVALID_ARGUMENT);
    fails_with(m.xyz, 4, {}, 3, DFFD_ERR_INVALID_ARGUMENT);
    // Capacity: more vertices or triangles than the limits.
    std::vector<double> more = m.xyz;
    more.insert(more.end(), {0.5, 0.5, 0.5});
    fails_with(more, 5, m.tri, 3, DFFD_ERR_CAPACITY);
    std::vector<uint32_t> moret = m.tri;
    moret.insert(moret.end(), {1, 2, 3});
    fails_with(m.xyz, 4, moret, 4, DFFD_ERR_CAPACITY);
    CHECK(dffd_closest_build(nullptr, m.xyz.data(), 4, m.tri.data(), 3) == DFFD_ERR_INVALID_ARGUMENT);

    // Query before any build; build before init.
    Built fresh;
    const dffd_closest_limits l2{4, 3};
    fresh.mem.assign(dffd_closest_size(&l2), 0);
    dffd_arena a;
    dffd_arena_init(&a, fresh.mem.data(), fresh.mem.size());
    REQUIRE(dffd_closest_init(&fresh.c, &a, &l2) == DFFD_OK);
    CHECK(dffd_closest_query(&fresh.c, q, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_STATE);
    CHECK(dffd_closest_query_batch(&fresh.c, 1, q, nullptr, &h, nullptr) == DFFD_ERR_STATE);
    dffd_closest zero;
    std::memset(&zero, 0, sizeof zero);
    CHECK(dffd_closest_build(&zero, m.xyz.data(), 4, m.tri.data(), 3) == DFFD_ERR_STATE);
    CHECK(dffd_closest_query(&zero, q, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_STATE);

    // Invalid limits.
    const dffd_closest_limits none{4, 0}, nov{0, 3}, huge{4, 0x80000000u};
    CHECK(dffd_closest_size(&none) == 0);
    CHECK(dffd_closest_size(&nov) == 0);
    CHECK(dffd_closest_size(&huge) == 0);
    CHECK(dffd_closest_size(nullptr) == 0);
    CHECK(dffd_closest_init(&fresh.c, &a, &none) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_init(nullptr, &a, &l2) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_closest_init(&fresh.c, nullptr, &l2) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("size query equals the carved bytes; every smaller arena and every failed carve fails") {
    const dffd_closest_limits lims[] = {{3, 1}, {4, 3}, {50, 97}, {1487, 2918}};
    for (const dffd_closest_limits& l : lims) {
        CAPTURE(l.max_triangles);
        const size_t need = dffd_closest_size(&l);
        REQUIRE(need > 0);
        test_util::ArenaBuffer mem(need + 64);
        unsigned char* base = mem.data() + ((16 - ((uintptr_t)mem.data() & 15)) & 15);
        dffd_closest c;
        dffd_arena a;
        dffd_arena_init(&a, base, need);
        REQUIRE(dffd_closest_init(&c, &a, &l) == DFFD_OK);
        CHECK(a.used == need);
        const uint32_t carves = a.carves;
        // Every smaller arena (all sizes for the small limits, a stride for the head's).
        const size_t step = need > 20000 ? 61 : 1;
        size_t wrong = 0;
        for (size_t bytes = 0; bytes < need; bytes += step) {
            dffd_arena_init(&a, base, bytes);
            std::memset(&c, 0x77, sizeof c);
            if (dffd_closest_init(&c, &a, &l) != DFFD_ERR_CAPACITY || a.used != 0 || c.nodes != nullptr) ++wrong;
        }
        CHECK(wrong == 0);
        // Fault injection at each carve: fails cleanly, the arena unchanged.
        for (uint32_t k = 1; k <= carves; ++k) {
            dffd_arena_init(&a, base, need);
            a.fail_at_carve = k;
            CHECK(dffd_closest_init(&c, &a, &l) == DFFD_ERR_CAPACITY);
            CHECK(a.used == 0);
            CHECK(c.built == 0);
            const double q[3] = {0, 0, 0};
            dffd_closest_hit h;
            CHECK(dffd_closest_query(&c, q, DFFD_CLOSEST_NONE, &h) == DFFD_ERR_STATE);
            const double tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
            const uint32_t idx[3] = {0, 1, 2};
            CHECK(dffd_closest_build(&c, tri, 3, idx, 1) == DFFD_ERR_STATE);
        }
        // A misaligned buffer needs at most DFFD_ARENA_ALIGN - 1 more bytes.
        dffd_arena_init(&a, base + 1, need + 15);
        CHECK(dffd_closest_init(&c, &a, &l) == DFFD_OK);
        // Build at full capacity (the head's limits: the head itself).
        if (l.max_triangles == 2918) {
            dffd_arena_init(&a, base, need);
            REQUIRE(dffd_closest_init(&c, &a, &l) == DFFD_OK);
            const Mesh& m = head();
            REQUIRE(m.nt() == 2918);
            CHECK(dffd_closest_build(&c, m.xyz.data(), m.nv(), m.tri.data(), m.nt()) == DFFD_OK);
        }
    }
}

TEST_CASE("determinism: same structure and answers from separate builds; rebuild after deformation") {
    const Mesh& m = head();
    Built b1, b2;
    REQUIRE(build(b1, m) == DFFD_OK);
    const Mesh d = deformed(m, 800, 0.05);
    REQUIRE(build(b2, d) == DFFD_OK);
    REQUIRE(dffd_closest_build(&b2.c, m.xyz.data(), m.nv(), m.tri.data(), m.nt()) == DFFD_OK);  // back
    REQUIRE(b1.c.n_nodes == b2.c.n_nodes);
    CHECK(std::memcmp(b1.c.nodes, b2.c.nodes, sizeof(dffd_closest_node) * b1.c.n_nodes) == 0);
    CHECK(std::memcmp(b1.c.tri_cache, b2.c.tri_cache, sizeof(double) * 9 * m.nt()) == 0);
    CHECK(std::memcmp(b1.c.order, b2.c.order, sizeof(uint32_t) * m.nt()) == 0);
    Rng r(801);
    const Box3 bb = bounds(m);
    uint64_t h1 = 0, h2 = 0;
    for (int i = 0; i < 500; ++i) {
        double q[3];
        make_query(m, bb, (Family)(i % kFamilies), r, q);
        dffd_closest_hit x, y;
        REQUIRE(dffd_closest_query(&b1.c, q, DFFD_CLOSEST_NONE, &x) == DFFD_OK);
        REQUIRE(dffd_closest_query(&b2.c, q, r.below(m.nt()), &y) == DFFD_OK);
        h1 = h1 * 31 + test_util::fnv1a(&x, sizeof x);
        h2 = h2 * 31 + test_util::fnv1a(&y, sizeof y);
    }
    CHECK(h1 == h2);
    MESSAGE("answers hash " << h1);
}

namespace {
// Runs the tasks last first, on worker t % max_workers, and counts the calls.
struct Backwards {
    uint32_t calls = 0;
};
void backwards_run(void* user, uint32_t n, uint32_t max_workers, dffd_task_fn fn, void* ctx) {
    ++((Backwards*)user)->calls;
    for (uint32_t t = n; t-- > 0;) fn(ctx, t, t % max_workers);
}
bool same_structure(const dffd_closest& a, const dffd_closest& b, uint32_t nt) {
    return a.n_nodes == b.n_nodes && a.max_depth == b.max_depth &&
           std::memcmp(a.level_start, b.level_start, sizeof a.level_start) == 0 &&
           std::memcmp(a.nodes, b.nodes, sizeof(dffd_closest_node) * a.n_nodes) == 0 &&
           std::memcmp(a.tri_cache, b.tri_cache, sizeof(double) * 9 * nt) == 0 &&
           std::memcmp(a.tri_plane, b.tri_plane, sizeof(double) * 4 * nt) == 0 &&
           std::memcmp(a.order, b.order, sizeof(uint32_t) * nt) == 0;
}
}  // namespace

TEST_CASE("parallel build and refit: the same structure, bit for bit, with the tasks run backwards") {
    const Mesh& m = head();
    const Mesh d = deformed(m, 810, 0.03);
    Built serial, par;
    REQUIRE(build(serial, m) == DFFD_OK);
    REQUIRE(build(par, d) == DFFD_OK);  // a different start: every array is rewritten below
    Backwards bw;
    const dffd_parallel hook{3, backwards_run, &bw};
    REQUIRE(dffd_closest_build_parallel(&par.c, m.xyz.data(), m.nv(), m.tri.data(), m.nt(), &hook, 3) == DFFD_OK);
    CHECK(same_structure(serial.c, par.c, m.nt()));
    CHECK(bw.calls > 1);  // the leaves and the larger levels went to the hook
    // The levels partition the nodes, deepest last.
    CHECK(par.c.level_start[0] == 0);
    CHECK(par.c.level_start[1] == 1);
    CHECK(par.c.level_start[par.c.max_depth + 1] == par.c.n_nodes);
    for (uint32_t k = 0; k <= par.c.max_depth; ++k) CHECK(par.c.level_start[k] < par.c.level_start[k + 1]);
    // Refit both to the deformed head.
    REQUIRE(dffd_closest_refit(&serial.c, d.xyz.data(), d.nv(), d.tri.data(), d.nt()) == DFFD_OK);
    const uint32_t before = bw.calls;
    REQUIRE(dffd_closest_refit_parallel(&par.c, d.xyz.data(), d.nv(), d.tri.data(), d.nt(), &hook, 3) == DFFD_OK);
    CHECK(bw.calls > before);
    CHECK(same_structure(serial.c, par.c, m.nt()));
    // A hook without a run function is refused.
    const dffd_parallel broken{2, nullptr, nullptr};
    CHECK(dffd_closest_refit_parallel(&par.c, d.xyz.data(), d.nv(), d.tri.data(), d.nt(), &broken, 2) ==
          DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("regression: float boxes must round outward (a vertex just beyond the nearest float)") {
    // T0 has a vertex at x = 1 + 2^-40, which rounds to the float 1.0 below it: a box rounded to
    // nearest would leave that vertex outside, its box distance 2^-80 would exceed the bound of
    // T1 (2^-100, the hint), and the query at the vertex would wrongly answer T1.
    for (int side = 0; side < 2; ++side) {
        CAPTURE(side);
        const double s = side ? -1.0 : 1.0;
        const double vx = s * (1 + 0x1p-40), e = 0x1p-50;
        Mesh m;
        const double v[] = {vx, 0, 0, 0, 1, 0, 0, -1, 0,  // T0
                            vx, e, -1, vx, e, 1, vx + s, e, 0};  // T1, at distance 2^-50
        m.xyz.assign(v, v + 18);
        const uint32_t t[] = {0, 1, 2, 3, 4, 5};
        m.tri.assign(t, t + 6);
        Built b;
        REQUIRE(build(b, m) == DFFD_OK);
        const double q[3] = {vx, 0, 0};
        const dffd_closest_hit want = brute(m, q);
        CHECK(want.triangle == 0);
        CHECK(want.dist2 == 0.0);
        for (uint32_t hint : {DFFD_CLOSEST_NONE, 0u, 1u}) {
            dffd_closest_hit got;
            REQUIRE(dffd_closest_query(&b.c, q, hint, &got) == DFFD_OK);
            CHECK(same_hit(got, want));
        }
    }
}

TEST_CASE("the point stays in the triangle's box where rounding would push it out (the pruning lemma)") {
    // Two vertices share the largest coordinate on one axis and the query projects onto the
    // face within rounding of that edge: a + ab v + ac w, computed, can land an ulp beyond the
    // edge; the routine must clamp it (the BVH's pruning argument needs the point in the box).
    const uint64_t seed = 900;
    Rng r(seed);
    size_t outside = 0, face = 0;
    for (int i = 0; i < 20000; ++i) {
        double a[3], b[3], c[3];
        random_point(r, 1.0, a);
        random_point(r, 1.0, b);
        random_point(r, 1.0, c);
        const int k = (int)r.below(3);
        const double x = std::max(a[k], std::max(b[k], c[k])) + r.uniform();
        b[k] = c[k] = (i & 1) ? x : -x;
        if (i & 1) a[k] = std::min(a[k], x - 0.1);
        else a[k] = std::max(a[k], -x + 0.1);
        const double u = std::ldexp(1.0, -(int)(30 + r.below(24))), v = (1 - u) * r.uniform();
        double n[3];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
        const double off = 0.1 * (2 * r.uniform() - 1);
        double q[3];
        for (int j = 0; j < 3; ++j) q[j] = u * a[j] + v * b[j] + (1 - u - v) * c[j] + off * n[j];
        dffd_closest_hit h;
        dffd_closest_point_triangle(q, a, b, c, &h);
        face += h.feature == DFFD_CLOSEST_FACE;
        for (int j = 0; j < 3; ++j) {
            const double lo = std::min(a[j], std::min(b[j], c[j])), hi = std::max(a[j], std::max(b[j], c[j]));
            if (h.point[j] < lo || h.point[j] > hi) ++outside;
        }
    }
    MESSAGE("seed " << seed << ": " << face << " of 20000 on the face");
    CHECK(face > 1000);
    CHECK(outside == 0);
}

// ---------------------------------------------------------------------------------------------
// Batch queries (packets of coherent points, the plane lower bound) against brute force, on the
// fit's kind of data: points sorted in Morton order, in batches of 64, hinted by the previous
// iteration's answers.

namespace {

// Points in Morton order of their position (10 bits an axis over their box), as the fit sorts.
std::vector<double> morton_sorted(const std::vector<double>& p) {
    const size_t n = p.size() / 3;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[3 * i + a]);
            hi[a] = std::max(hi[a], p[3 * i + a]);
        }
    std::vector<std::pair<uint32_t, uint32_t>> key(n);
    for (size_t i = 0; i < n; ++i) {
        uint32_t code = 0;
        for (int a = 0; a < 3; ++a) {
            const double t = hi[a] > lo[a] ? (p[3 * i + a] - lo[a]) / (hi[a] - lo[a]) * 1023.0 : 0.0;
            const uint32_t cell = t <= 0 ? 0u : t >= 1023 ? 1023u : (uint32_t)t;
            for (int bit = 0; bit < 10; ++bit) code |= ((cell >> bit) & 1u) << (3 * bit + 2 - a);
        }
        key[i] = {code, (uint32_t)i};
    }
    std::sort(key.begin(), key.end());
    std::vector<double> out(p.size());
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) out[3 * i + a] = p[3 * (size_t)key[i].second + a];
    return out;
}

// A scan of m: facet points with Gaussian noise (noise x diagonal), plus outliers uniform in the
// box grown by 5% (some inside the surface) and a few far away; Morton order.
std::vector<double> scan_points(const Mesh& m, uint64_t seed, uint32_t n, double noise, double outliers) {
    Rng r(seed);
    const Box3 bb = bounds(m);
    const double diag = bb.diag();
    std::vector<double> p;
    for (uint32_t i = 0; i < n; ++i) {
        double q[3];
        const double u = r.uniform();
        if (u < outliers * 0.9) {
            for (int k = 0; k < 3; ++k) {
                const double w = bb.hi[k] - bb.lo[k];
                q[k] = bb.lo[k] - 0.05 * w + 1.1 * w * r.uniform();
            }
        } else if (u < outliers) {
            double d[3];
            random_point(r, 1.0, d);
            for (int k = 0; k < 3; ++k) q[k] = 0.5 * (bb.lo[k] + bb.hi[k]) + 3.0 * diag * d[k];
        } else {
            const uint32_t t = r.below(m.nt());
            double s = r.uniform(), v = r.uniform();
            if (s + v > 1) {
                s = 1 - s;
                v = 1 - v;
            }
            for (int k = 0; k < 3; ++k)
                q[k] = m.v(t, 0)[k] + s * (m.v(t, 1)[k] - m.v(t, 0)[k]) + v * (m.v(t, 2)[k] - m.v(t, 0)[k]) +
                       noise * diag * r.normal();
        }
        p.insert(p.end(), q, q + 3);
    }
    return morton_sorted(p);
}

// Batch answers (in batches of `batch`) against brute force, bit for bit, with no hints, the
// given hints and random hints; also against single queries. Returns the batch stats of the
// given hints' run.
dffd_closest_stats check_batch(const Mesh& m, const Built& b, const std::vector<double>& q,
                               const std::vector<uint32_t>& hints, uint32_t batch, uint64_t seed, const char* what) {
    const uint32_t n = (uint32_t)(q.size() / 3);
    std::vector<dffd_closest_hit> want(n);
    for (uint32_t i = 0; i < n; ++i) want[i] = brute(m, q.data() + 3 * (size_t)i);
    Rng r(seed);
    std::vector<uint32_t> rnd(n);
    for (uint32_t i = 0; i < n; ++i) rnd[i] = r.below(m.nt());
    dffd_closest_stats given{};
    size_t bad = 0;
    for (int mode = 0; mode < 3; ++mode) {
        const uint32_t* h = mode == 0 ? nullptr : mode == 1 ? hints.data() : rnd.data();
        std::vector<dffd_closest_hit> got(n);
        memset(got.data(), 0xab, n * sizeof(dffd_closest_hit));
        dffd_closest_stats st{};
        for (uint32_t i = 0; i < n; i += batch) {
            const uint32_t cnt = std::min(batch, n - i);
            REQUIRE(dffd_closest_query_batch(&b.c, cnt, q.data() + 3 * (size_t)i, h ? h + i : nullptr, got.data() + i,
                                             &st) == DFFD_OK);
        }
        CHECK(st.queries == n);
        CHECK(st.triangles_tested >= n);
        if (mode == 1) given = st;
        for (uint32_t i = 0; i < n; ++i)
            if (!same_hit(got[i], want[i]) && bad++ < 5)
                FAIL_CHECK((describe(what, seed, i, q.data() + 3 * (size_t)i, got[i], want[i]) + " mode " + std::to_string(mode)));
    }
    CHECK(bad == 0);
    return given;
}

}  // namespace

TEST_CASE("batch packets equal brute force: fit-like scans of the head, deformed heads, outliers") {
    const Mesh& m = head();
    Built b0;
    REQUIRE(build(b0, m) == DFFD_OK);
    const std::vector<double> q = scan_points(m, 900, 3000, 0.005, 0.2);
    const uint32_t n = (uint32_t)(q.size() / 3);
    // The previous iteration: answers on the undeformed head.
    std::vector<dffd_closest_hit> prev(n);
    REQUIRE(dffd_closest_query_batch(&b0.c, n, q.data(), nullptr, prev.data(), nullptr) == DFFD_OK);
    std::vector<uint32_t> hints(n);
    for (uint32_t i = 0; i < n; ++i) hints[i] = prev[i].triangle;
    const dffd_closest_stats s0 = check_batch(m, b0, q, hints, 64, 901, "head");
    // The packets ran: a batch's work differs from its single searches'.
    dffd_closest_stats single{};
    for (uint32_t i = 0; i < n; ++i) {
        dffd_closest_hit h;
        REQUIRE(dffd_closest_query_stats(&b0.c, q.data() + 3 * (size_t)i, hints[i], &h, &single) == DFFD_OK);
    }
    CHECK(s0.nodes_visited != single.nodes_visited);
    MESSAGE("head scan: batch " << (double)s0.nodes_visited / n << " nodes, " << (double)s0.triangles_tested / n
                                << " triangles per query; single " << (double)single.nodes_visited / n << ", "
                                << (double)single.triangles_tested / n);
    const double amps[3] = {0.005, 0.03, 0.15};
    for (int i = 0; i < 3; ++i) {
        const uint64_t seed = 910 + (uint64_t)i;
        CAPTURE(seed);
        const Mesh d = deformed(m, seed, amps[i]);
        Built b;
        REQUIRE(build(b, d) == DFFD_OK);
        // Batch sizes other than 64: short tails, single points, runs below the packet minimum.
        const uint32_t batch = i == 0 ? 64 : i == 1 ? 7 : 200;
        check_batch(d, b, q, hints, batch, seed, "deformed head");
    }
    // Noise-free points (on the surface: ties between neighbours on shared edges and vertices).
    const std::vector<double> on = scan_points(m, 920, 1500, 0.0, 0.0);
    std::vector<uint32_t> none(on.size() / 3, DFFD_CLOSEST_NONE);
    check_batch(m, b0, on, none, 64, 921, "head surface");
}

TEST_CASE("batch packets equal brute force: scaled and translated heads, soups, tie grid") {
    const Mesh& m = head();
    const double scales[3][2] = {{1e-9, 0}, {1e9, 0}, {1, 1e7}};
    for (int i = 0; i < 3; ++i) {
        const uint64_t seed = 930 + (uint64_t)i;
        CAPTURE(seed);
        const Mesh s = scaled(m, scales[i][0], scales[i][1]);
        Built b;
        REQUIRE(build(b, s) == DFFD_OK);
        const std::vector<double> q = scan_points(s, seed, 800, 0.005, 0.2);
        std::vector<uint32_t> hints(q.size() / 3, DFFD_CLOSEST_NONE);
        check_batch(s, b, q, hints, 64, seed, "scaled head");
    }
    for (uint64_t seed = 940; seed < 946; ++seed) {
        CAPTURE(seed);
        Rng r(seed);
        const uint32_t nt = seed < 942 ? 1 + r.below(5) : 50 + r.below(1500);
        const Mesh m2 = random_soup(r, nt, seed % 2 ? 0.05 : 0.5);
        Built b;
        REQUIRE(build(b, m2) == DFFD_OK);
        const std::vector<double> q = scan_points(m2, seed, 600, 0.01, 0.3);
        std::vector<uint32_t> hints(q.size() / 3);
        for (size_t i = 0; i < hints.size(); ++i) hints[i] = r.below(m2.nt());
        check_batch(m2, b, q, hints, 64, seed, "soup");
    }
    // The tie grid (see above): lattice and half-lattice points in scan order, so that whole
    // packets tie.
    const int n = 12;
    const Mesh g = tie_grid(n);
    Built b;
    REQUIRE(build(b, g) == DFFD_OK);
    std::vector<double> q;
    for (int z = -1; z <= 1; ++z)
        for (int y = -2; y <= 2 * n + 2; ++y)
            for (int x = -2; x <= 2 * n + 2; ++x) {
                q.push_back(0.5 * x);
                q.push_back(0.5 * y);
                q.push_back(z);
            }
    std::vector<uint32_t> hints(q.size() / 3);
    for (size_t i = 0; i < hints.size(); ++i) hints[i] = (uint32_t)((i * 7919) % g.nt());
    check_batch(g, b, q, hints, 64, 950, "grid");
    check_batch(g, b, morton_sorted(q), hints, 64, 951, "grid, Morton order");
}

TEST_CASE("refit after deformation equals brute force on the moved mesh, and a fresh build's answers") {
    const Mesh& m = head();
    const std::vector<double> q = scan_points(m, 960, 2500, 0.005, 0.2);
    const uint32_t n = (uint32_t)(q.size() / 3);
    Built b;
    REQUIRE(build(b, m) == DFFD_OK);
    std::vector<dffd_closest_hit> prev(n);
    REQUIRE(dffd_closest_query_batch(&b.c, n, q.data(), nullptr, prev.data(), nullptr) == DFFD_OK);
    std::vector<uint32_t> hints(n);
    for (uint32_t i = 0; i < n; ++i) hints[i] = prev[i].triangle;
    // Small moves (a fit's iterations), then large ones (far beyond the build's layout), each
    // refitted from the previous refit.
    const double amps[4] = {0.003, 0.02, 0.1, 0.4};
    for (int i = 0; i < 4; ++i) {
        const uint64_t seed = 961 + (uint64_t)i;
        CAPTURE(seed);
        const Mesh d = deformed(m, seed, amps[i]);
        REQUIRE(dffd_closest_refit(&b.c, d.xyz.data(), d.nv(), d.tri.data(), d.nt()) == DFFD_OK);
        check_batch(d, b, q, hints, 64, seed, "refitted head");
        Built fresh;
        REQUIRE(build(fresh, d) == DFFD_OK);
        size_t differ = 0;
        for (uint32_t k = 0; k < n; k += 7) {
            dffd_closest_hit h1, h2;
            REQUIRE(dffd_closest_query(&b.c, q.data() + 3 * (size_t)k, hints[k], &h1) == DFFD_OK);
            REQUIRE(dffd_closest_query(&fresh.c, q.data() + 3 * (size_t)k, DFFD_CLOSEST_NONE, &h2) == DFFD_OK);
            differ += !same_hit(h1, h2);
        }
        CHECK(differ == 0);
        check_tree(b, d);  // every box holds its triangles
    }
    // Misuse: a different triangle count, a non-finite vertex, an unbuilt structure.
    const Mesh d = deformed(m, 970, 0.01);
    CHECK(dffd_closest_refit(&b.c, d.xyz.data(), d.nv(), d.tri.data(), d.nt() - 1) == DFFD_ERR_INVALID_ARGUMENT);
    Mesh bad = d;
    bad.xyz[5] = std::nan("");
    CHECK(dffd_closest_refit(&b.c, bad.xyz.data(), bad.nv(), bad.tri.data(), bad.nt()) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_closest_limits l{m.nv(), m.nt()};
    test_util::ArenaBuffer mem(dffd_closest_size(&l));
    dffd_arena arena;
    dffd_arena_init(&arena, mem.data(), mem.size());
    dffd_closest c2;
    REQUIRE(dffd_closest_init(&c2, &arena, &l) == DFFD_OK);
    CHECK(dffd_closest_refit(&c2, d.xyz.data(), d.nv(), d.tri.data(), d.nt()) == DFFD_ERR_STATE);
}
