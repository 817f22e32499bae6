// The fit suites' shared fixture (test_fit.cpp, test_fit_terms.cpp): the bundled head, its
// automatic control mesh and binding, a fit object, samples, and a run of the fit.
#ifndef DFFD_TESTS_FIT_FIXTURE_H
#define DFFD_TESTS_FIT_FIXTURE_H

#include <doctest/doctest.h>

#include <cmath>
#include <vector>
#include <algorithm>

#include "dffd/closest.h"
#include "dffd/fit.h"
#include "dffd/simplify.h"
#include "test_util.h"

namespace fit_fixture {

using test_util::Rng;

struct Model {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
};

inline Model load_head() {
    Model m;
    REQUIRE(test_util::read_obj(DFFD_DATA_DIR "/head_cgal.obj", m.xyz, m.tri));
    REQUIRE(m.xyz.size() == 3 * 1487);
    return m;
}

// An automatic control mesh of the head (the same module the CLI uses).
inline Model control_mesh(const Model& head, uint32_t n) {
    dffd_simplify_limits sl{(uint32_t)(head.xyz.size() / 3), (uint32_t)(head.tri.size() / 3)};
    test_util::ArenaBuffer mem(dffd_simplify_size(&sl));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_simplify s;
    REQUIRE(dffd_simplify_init(&s, &a, &sl) == DFFD_OK);
    dffd_simplify_options o;
    dffd_simplify_options_default(&o);
    o.target_vertices = n;
    REQUIRE(dffd_simplify_run(&s, head.xyz.data(), sl.max_vertices, head.tri.data(), sl.max_triangles, &o, nullptr) == DFFD_OK);
    Model c;
    c.xyz.assign(s.out_xyz, s.out_xyz + 3 * (size_t)s.n_out_vertices);
    c.tri.assign(s.out_tri, s.out_tri + 3 * (size_t)s.n_out_triangles);
    return c;
}

inline double diagonal(const std::vector<double>& xyz) {
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = xyz[a];
    for (size_t i = 0; i < xyz.size(); i += 3)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::fmin(lo[a], xyz[i + a]);
            hi[a] = std::fmax(hi[a], xyz[i + a]);
        }
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

inline double rms(const std::vector<double>& a, const std::vector<double>& b) {
    double ss = 0;
    for (size_t i = 0; i < a.size(); ++i) ss += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(ss / (double)(a.size() / 3));
}

// Points sampled on a mesh: its vertices, then random barycentric points of its triangles.
inline std::vector<double> sample(const std::vector<double>& xyz, const std::vector<uint32_t>& tri, uint32_t extra, Rng& r,
                           bool (*keep)(const double*) = nullptr) {
    std::vector<double> p;
    for (size_t i = 0; i < xyz.size(); i += 3)
        if (!keep || keep(&xyz[i])) p.insert(p.end(), xyz.begin() + (long)i, xyz.begin() + (long)i + 3);
    for (uint32_t k = 0; k < extra; ++k) {
        const uint32_t t = r.below((uint32_t)(tri.size() / 3));
        double u = r.uniform(), v = r.uniform();
        if (u + v > 1) {
            u = 1 - u;
            v = 1 - v;
        }
        const double* a = &xyz[3 * tri[3 * t]];
        const double* b = &xyz[3 * tri[3 * t + 1]];
        const double* c = &xyz[3 * tri[3 * t + 2]];
        double q[3];
        for (int d = 0; d < 3; ++d) q[d] = a[d] + u * (b[d] - a[d]) + v * (c[d] - a[d]);
        if (!keep || keep(q)) p.insert(p.end(), q, q + 3);
    }
    return p;
}

struct Setup {
    Model head, ctrl;
    test_util::ArenaBuffer bmem, fmem;
    dffd_binding b;
    dffd_sibson s;
    dffd_fit f;
    double L = 0;
};

inline void make_setup(Setup& S, uint32_t controls, uint32_t max_points, uint32_t max_obs2d = 0, uint32_t max_cameras = 0,
                uint32_t max_workers = 1, uint32_t max_landmarks = 0) {
    S.head = load_head();
    S.ctrl = control_mesh(S.head, controls);
    S.L = diagonal(S.head.xyz);
    const uint32_t n = 1487, nt = (uint32_t)(S.head.tri.size() / 3), m = (uint32_t)(S.ctrl.xyz.size() / 3);
    dffd_binding_limits bl{n, m + 8, n * 128, nt};
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    S.bmem.assign(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 64, 0);
    dffd_arena a;
    dffd_arena_init(&a, S.bmem.data(), S.bmem.size());
    REQUIRE(dffd_binding_init(&S.b, &a, &bl) == DFFD_OK);
    REQUIRE(dffd_sibson_init(&S.s, &a, &sl) == DFFD_OK);
    REQUIRE(dffd_freeze(&S.b, &S.s, S.head.xyz.data(), n, S.head.tri.data(), nt, S.ctrl.xyz.data(), m, nullptr, nullptr) ==
            DFFD_OK);
    dffd_fit_limits fl{n, nt, m + 8, (uint32_t)(S.ctrl.tri.size() / 3), max_points, max_obs2d, max_cameras, max_workers,
                       0, max_landmarks};
    S.fmem.assign(dffd_fit_size(&fl), 0);
    dffd_arena_init(&a, S.fmem.data(), S.fmem.size());
    REQUIRE(dffd_fit_init(&S.f, &a, &fl) == DFFD_OK);
}

// The observations of a run: the attractors pts (3 each), and 2D observations with their cameras.
inline dffd_fit_data fit_data(const double* pts, uint32_t n, const dffd_obs2d* obs = nullptr, uint32_t n_obs = 0,
                       const double* cams = nullptr, uint32_t n_cams = 0) {
    dffd_fit_data d;
    dffd_fit_data_default(&d);
    d.points = pts;
    d.n_points = n;
    d.obs2d = obs;
    d.n_obs2d = n_obs;
    d.cameras = cams;
    d.n_cameras = n_cams;
    return d;
}

inline dffd_fit_data fit_data(const std::vector<double>& pts) { return fit_data(pts.data(), (uint32_t)(pts.size() / 3)); }

// Brute force: the closest point of q on the allowed triangles of (xyz, tri); its squared
// distance and triangle (the lowest index among equals).
inline double closest_brute(const std::vector<double>& xyz, const std::vector<uint32_t>& tri, const uint8_t* allowed,
                     const double* q, uint32_t* which) {
    double best = INFINITY;
    for (size_t t = 0; t < tri.size() / 3; ++t) {
        if (allowed && !allowed[t]) continue;
        dffd_closest_hit h;
        dffd_closest_point_triangle(q, &xyz[3 * (size_t)tri[3 * t]], &xyz[3 * (size_t)tri[3 * t + 1]],
                                    &xyz[3 * (size_t)tri[3 * t + 2]], &h);
        if (h.dist2 < best) {
            best = h.dist2;
            *which = (uint32_t)t;
        }
    }
    return best;
}

inline double lower_kth(std::vector<double> v, size_t k) {
    std::sort(v.begin(), v.end());
    return v[k];
}


inline dffd_status run(Setup& S, const std::vector<double>& pts, const dffd_fit_options& o, std::vector<double>& fitted,
                dffd_fit_report& rep, const std::vector<dffd_obs2d>& obs = {}, const std::vector<double>& cams = {}) {
    std::vector<double> dP(3 * (size_t)S.b.n_controls);
    fitted.assign(3 * (size_t)S.b.n_vertices, 0.0);
    const dffd_fit_data d = fit_data(pts.data(), (uint32_t)(pts.size() / 3), obs.data(), (uint32_t)obs.size(),
                                     cams.data(), (uint32_t)(cams.size() / 12));
    return dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(),
                        fitted.data(), &rep);
}


}  // namespace fit_fixture

#endif
