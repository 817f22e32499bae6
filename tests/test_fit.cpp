// The least-squares DFFD fit: stiffness matrix, normal equations against central differences,
// recovery of known deformations, robust weights, 2D observations, no heap, determinism.
#include <doctest/doctest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "dffd/fit.h"
#include "dffd/problem.h"
#include "fit/fit_internal.h"
#include "dffd/platform.h"
#include "dffd/simplify.h"
#include "dffd/heap_count.h"
#include "fit_fixture.h"
#include "test_util.h"

// Heap accounting for the "no allocation after init" tests: every allocation of this program
// (platform/host/heap_count.cpp, linked in with the linker's --wrap; see tests/CMakeLists.txt).
static long allocations() { return (long)dffd_platform_heap_allocations(); }

using namespace fit_fixture;
using test_util::Rng;

TEST_CASE("stiffness: symmetric, positive semi-definite, zero on translations, the Dirichlet energy") {
    const Model head = load_head();
    const Model c = control_mesh(head, 60);
    const uint32_t m = (uint32_t)(c.xyz.size() / 3);
    std::vector<double> K((size_t)m * m);
    uint32_t bad = 0, first = 0;
    REQUIRE(dffd_stiffness(c.xyz.data(), m, c.tri.data(), (uint32_t)(c.tri.size() / 3), K.data(), &bad, &first) == DFFD_OK);
    CHECK(bad == 0);
    Eigen::MatrixXd E = Eigen::Map<Eigen::MatrixXd>(K.data(), m, m);
    CHECK((E - E.transpose()).cwiseAbs().maxCoeff() < 1e-13);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(E);
    CHECK(es.eigenvalues().minCoeff() > -1e-10 * es.eigenvalues().maxCoeff());
    CHECK((E * Eigen::VectorXd::Ones(m)).cwiseAbs().maxCoeff() < 1e-12);
    // One triangle: s^T K s = integral of |grad s|^2 for s linear = |a_tangential|^2 area.
    const double tri_xyz[] = {0, 0, 0, 2, 0, 0, 0.5, 1.5, 0.3};
    const uint32_t t[] = {0, 1, 2};
    double K3[9];
    REQUIRE(dffd_stiffness(tri_xyz, 3, t, 1, K3, nullptr, nullptr) == DFFD_OK);
    const double a[3] = {0.7, -1.2, 0.4};
    double s[3];
    for (int i = 0; i < 3; ++i) s[i] = a[0] * tri_xyz[3 * i] + a[1] * tri_xyz[3 * i + 1] + a[2] * tri_xyz[3 * i + 2];
    double e = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) e += s[i] * K3[3 * i + j] * s[j];
    Eigen::Vector3d e1(2, 0, 0), e2(0.5, 1.5, 0.3), av(a[0], a[1], a[2]);
    const Eigen::Vector3d n = e1.cross(e2).normalized();
    const double area = 0.5 * e1.cross(e2).norm();
    const Eigen::Vector3d at = av - av.dot(n) * n;
    CHECK(std::fabs(e - at.squaredNorm() * area) < 1e-12);
    // A zero-area facet is skipped and reported; all of them degenerate is an error.
    const double flat[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0};
    const uint32_t ft[] = {0, 1, 2, 0, 1, 3};
    double K4[16];
    REQUIRE(dffd_stiffness(flat, 4, ft, 2, K4, &bad, &first) == DFFD_OK);
    CHECK(bad == 1);
    CHECK(first == 0);
    for (double v : K4) CHECK(std::isfinite(v));
    CHECK(dffd_stiffness(flat, 4, ft, 1, K4, &bad, &first) == DFFD_ERR_DEGENERATE);
}

TEST_CASE("normal equations equal J^T W J from central differences of the residuals") {
    Setup S;
    make_setup(S, 30, 3000);
    Rng r(3);
    // Attractors near the head (some far off, on edges and vertices), a random state.
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 400, r);
    pts.resize(3 * 500);
    for (double& v : pts) v += 0.01 * S.L * (r.uniform() - 0.5);
    for (int i = 0; i < 40; ++i) pts.insert(pts.end(), {20 * r.uniform() - 10, 20 * r.uniform(), 20 * r.uniform() - 10});
    const uint32_t np = (uint32_t)(pts.size() / 3), m = S.b.n_mesh_controls, n3 = 3 * m;
    std::vector<double> state(n3);
    for (double& v : state) v = 0.01 * (r.uniform() - 0.5);
    for (uint32_t kernel : {(uint32_t)DFFD_FIT_KERNEL_NONE, (uint32_t)DFFD_FIT_KERNEL_EXP}) {
        CAPTURE(kernel);
        dffd_fit_options o;
        dffd_fit_options_default(&o);
        o.kernel = kernel;
        o.isolated_factor = 0;  // every attractor attached (the far ones are the point)
        const dffd_fit_data d = fit_data(pts);
        REQUIRE(dffd_fit_linearise(&S.f, &S.b, &d, state.data(), &o) == DFFD_OK);
        const dffd_fit_work& f = *S.f.work;
        // The residual of attachment j (attractor f.order[j]) with its attachment fixed, as a
        // function of the state: along the facet's normal (face hits) or the distance (edge and
        // vertex hits), over L.
        auto residual = [&](uint32_t j, const std::vector<double>& st) {
            std::vector<double> dP(3 * (size_t)S.b.n_controls, 0.0), v(3 * 1487);
            for (uint32_t i = 0; i < n3; ++i) dP[i] = st[i] * f.L;
            dffd_deform(&S.b, dP.data(), v.data());
            const uint32_t* t = S.b.triangles + 3 * (size_t)f.hit_tri[j];
            const double* beta = f.hit_bary + 3 * (size_t)j;
            Eigen::Vector3d p0(&v[3 * t[0]]), p1(&v[3 * t[1]]), p2(&v[3 * t[2]]), x(&pts[3 * (size_t)f.order[j]]);
            const Eigen::Vector3d c = beta[0] * p0 + beta[1] * p1 + beta[2] * p2;
            if (f.hit_face[j]) return (p1 - p0).cross(p2 - p0).normalized().dot(x - c) / f.L;
            return (x - c).norm() / f.L;
        };
        const double h = 1e-6;
        Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n3, n3);
        Eigen::VectorXd bvec = Eigen::VectorXd::Zero(n3);
        uint32_t faces = 0;
        for (uint32_t j = 0; j < np; ++j) {
            CHECK(std::fabs(residual(j, state) - f.hit_r[j]) < 1e-12);
            faces += f.hit_face[j];
            Eigen::VectorXd J(n3);
            std::vector<double> sp = state, sm = state;
            for (uint32_t i = 0; i < n3; ++i) {
                sp[i] += h;
                sm[i] -= h;
                J(i) = -(residual(j, sp) - residual(j, sm)) / (2 * h);  // r(S0 + d) = r0 - J d
                sp[i] = sm[i] = state[i];
            }
            H += f.hit_w[j] * J * J.transpose();
            bvec += f.hit_w[j] * f.hit_r[j] * J;
        }
        CHECK(faces > np / 2);       // both kinds of hits are exercised
        CHECK(faces < np);
        std::vector<double> Hfull((size_t)n3 * n3);
        REQUIRE(dffd_fit_normal_matrix(&S.f, Hfull.data()) == DFFD_OK);
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Hc(Hfull.data(), n3, n3);
        Eigen::Map<const Eigen::VectorXd> bc(f.rhs, n3);
        const double err = (Hc - H).cwiseAbs().maxCoeff() / H.cwiseAbs().maxCoeff();
        const double errb = (bc - bvec).cwiseAbs().maxCoeff() / bvec.cwiseAbs().maxCoeff();
        CAPTURE(err);
        CAPTURE(errb);
        CHECK(err < 1e-6);
        CHECK(errb < 1e-6);
        CHECK((Hc - Hc.transpose()).cwiseAbs().maxCoeff() == 0.0);
    }
}

TEST_CASE("recovery: data from a known DFFD displacement, noise-free") {
    // 60 controls: the dense factorisation; 160: the reordered envelope factorisation.
    uint32_t controls = 0;
    SUBCASE("60 controls") { controls = 60; }
    SUBCASE("160 controls") { controls = 160; }
    CAPTURE(controls);
    Setup S;
    make_setup(S, controls, 20000);
    Rng r(11);
    // Control points moved along smooth random directions (corners fixed), about 1% of L.
    std::vector<double> dP(3 * (size_t)S.b.n_controls, 0.0);
    for (uint32_t i = 0; i < S.b.n_mesh_controls; ++i) {
        const double* P = S.b.control_rest + 3 * i;
        dP[3 * i] = 0.01 * S.L * std::sin(0.3 * P[1]);
        dP[3 * i + 1] = 0.01 * S.L * std::cos(0.25 * P[2]);
        dP[3 * i + 2] = 0.01 * S.L * std::sin(0.2 * P[0] + 1);
    }
    std::vector<double> truth(3 * 1487);
    REQUIRE(dffd_deform(&S.b, dP.data(), truth.data()) == DFFD_OK);
    const std::vector<double> pts = sample(truth, S.head.tri, 15000, r);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.lambda = 1e-4;
    o.kernel = DFFD_FIT_KERNEL_NONE;
    o.iterations = 8;
    std::vector<double> fitted;
    dffd_fit_report rep;
    REQUIRE(run(S, pts, o, fitted, rep) == DFFD_OK);
    const double before = rms(S.head.xyz, truth), after = rms(fitted, truth);
    CAPTURE(before / S.L);
    CAPTURE(after / S.L);
    CAPTURE(rep.median_final / S.L);
    CHECK(rep.median_final < 1e-4 * S.L);
    CHECK(after < 1e-3 * S.L);
    for (uint32_t i = 1; i < rep.iterations; ++i) CHECK(rep.it[i].cost_before <= rep.it[i - 1].cost_before * 1.0000001);
}

namespace {
bool front(const double* p) { return p[0] < 0.5; }  // the generic head faces -x: drop the back
}

TEST_CASE("recovery: smooth non-DFFD warp, noise, outliers, the back missing; weights help") {
    Setup S;
    make_setup(S, 60, 30000);
    Rng r(21);
    // Truth: two waves and a bump (not a DFFD of 60 controls).
    std::vector<double> truth = S.head.xyz;
    for (size_t i = 0; i < truth.size(); i += 3) {
        const double x = S.head.xyz[i] / S.L, y = S.head.xyz[i + 1] / S.L, z = S.head.xyz[i + 2] / S.L;
        const double bump = std::exp(-((y - 0.5) * (y - 0.5) + z * z) / 0.02);
        truth[i] += S.L * 0.02 * (std::sin(4 * y) - 0.8 * bump);
        truth[i + 1] += S.L * 0.012 * std::sin(5 * z + 1);
        truth[i + 2] += S.L * 0.01 * std::cos(3 * x);
    }
    std::vector<double> pts = sample(truth, S.head.tri, 12000, r, front);
    const size_t surface = pts.size() / 3;
    for (double& v : pts) v += 0.005 * S.L * r.normal();
    double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
    for (size_t i = 0; i < truth.size(); i += 3)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::fmin(lo[a], truth[i + a]);
            hi[a] = std::fmax(hi[a], truth[i + a]);
        }
    for (size_t k = 0; k < surface / 5; ++k)
        for (int a = 0; a < 3; ++a) pts.push_back(lo[a] + (hi[a] - lo[a]) * r.uniform());
    // lambda 0.1 and 10 iterations: the best of a sweep over lambda in [0.01, 3] and 3 to 10
    // iterations on these data (the default lambda 1 and 3 iterations give about 3.6x).
    // The paper's kernel (the default is the robust one: below).
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_EXP;
    o.lambda = 0.1;
    o.iterations = 10;
    std::vector<double> fitted, fitted_none, fitted_robust;
    dffd_fit_report rep, rep_none, rep_robust;
    REQUIRE(run(S, pts, o, fitted, rep) == DFFD_OK);
    o.kernel = DFFD_FIT_KERNEL_NONE;
    REQUIRE(run(S, pts, o, fitted_none, rep_none) == DFFD_OK);
    // The robust kernel at the default lambda for this many points (dffd/levels.h) and its 3
    // iterations.
    dffd_fit_options_default(&o);
    o.lambda = (double)(pts.size() / 3) / 10000.0;
    REQUIRE(run(S, pts, o, fitted_robust, rep_robust) == DFFD_OK);
    // The error where there are data (the front), and over the whole head.
    auto front_rms = [&](const std::vector<double>& a) {
        double ss = 0;
        size_t n = 0;
        for (size_t i = 0; i < a.size(); i += 3)
            if (front(&truth[i])) {
                for (int d = 0; d < 3; ++d) ss += (a[i + d] - truth[i + d]) * (a[i + d] - truth[i + d]);
                ++n;
            }
        return std::sqrt(ss / (double)n);
    };
    const double before = front_rms(S.head.xyz), after = front_rms(fitted), after_none = front_rms(fitted_none),
                 after_robust = front_rms(fitted_robust);
    CAPTURE(before / S.L);
    CAPTURE(after / S.L);
    CAPTURE(after_none / S.L);
    CAPTURE(after_robust / S.L);
    CHECK(after * 5 < before);
    CHECK(after < 0.85 * after_none);
    CHECK(after_robust * 4 < before);
    CHECK(after_robust < 0.85 * after_none);
    for (double v : fitted) CHECK(std::isfinite(v));
}

TEST_CASE("2D observations pull a region the 3D data do not reach") {
    Setup S;
    make_setup(S, 60, 20000, 400, 2);
    Rng r(31);
    // Truth: a bump that pushes the right cheek outward; no 3D data there.
    std::vector<double> truth = S.head.xyz;
    const double c[3] = {-2.0, 8.0, 3.5};
    auto in_region = [&](const double* p) {
        const double d2 = (p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) + (p[2] - c[2]) * (p[2] - c[2]);
        return d2 < 2.5 * 2.5;
    };
    for (size_t i = 0; i < truth.size(); i += 3) {
        const double d2 = (truth[i] - c[0]) * (truth[i] - c[0]) + (truth[i + 1] - c[1]) * (truth[i + 1] - c[1]) +
                          (truth[i + 2] - c[2]) * (truth[i + 2] - c[2]);
        truth[i] -= 0.03 * S.L * std::exp(-d2 / 4.0);
    }
    std::vector<double> pts;
    {
        const std::vector<double> all = sample(truth, S.head.tri, 8000, r);
        for (size_t i = 0; i < all.size(); i += 3)
            if (!in_region(&all[i])) pts.insert(pts.end(), all.begin() + (long)i, all.begin() + (long)i + 3);
    }
    // Two cameras looking at the face (toward +x), focal 800 px, 20 units away.
    std::vector<double> cams;
    for (double side : {-1.0, 1.0}) {
        const double th = side * 0.35;
        // R: rotation about y; camera at -20 along its view axis; P = K [R | t].
        const double R[9] = {std::cos(th), 0, -std::sin(th), 0, 1, 0, std::sin(th), 0, std::cos(th)};
        // view axis +x in world: rows of the camera frame: x_cam = (z_world side), y_cam = -y, z_cam = +x
        const double Rc[9] = {R[6], R[7], R[8], 0, -1, 0, R[0], R[1], R[2]};
        const double centre[3] = {-20 * R[0], 8 - 20 * R[1], -20 * R[2]};
        double t[3];
        for (int i = 0; i < 3; ++i) t[i] = -(Rc[3 * i] * centre[0] + Rc[3 * i + 1] * centre[1] + Rc[3 * i + 2] * centre[2]);
        const double f = 800, u0 = 320, v0 = 240;
        const double Kc[9] = {f, 0, u0, 0, f, v0, 0, 0, 1};
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j)
                cams.push_back(Kc[3 * i] * Rc[j] + Kc[3 * i + 1] * Rc[3 + j] + Kc[3 * i + 2] * Rc[6 + j]);
            cams.push_back(Kc[3 * i] * t[0] + Kc[3 * i + 1] * t[1] + Kc[3 * i + 2] * t[2]);
        }
    }
    std::vector<dffd_obs2d> obs;
    for (uint32_t k = 0; k < 1487; ++k) {
        if (!in_region(&S.head.xyz[3 * k])) continue;
        for (uint32_t cidx = 0; cidx < 2; ++cidx) {
            const double* P = &cams[12 * cidx];
            const double* X = &truth[3 * k];
            const double h0 = P[0] * X[0] + P[1] * X[1] + P[2] * X[2] + P[3];
            const double h1 = P[4] * X[0] + P[5] * X[1] + P[6] * X[2] + P[7];
            const double h2 = P[8] * X[0] + P[9] * X[1] + P[10] * X[2] + P[11];
            if (h2 > 0 && obs.size() < 400) obs.push_back({k, cidx, h0 / h2, h1 / h2});
        }
    }
    REQUIRE(obs.size() > 20);
    auto region_rms = [&](const std::vector<double>& a) {
        double ss = 0;
        size_t n = 0;
        for (uint32_t k = 0; k < 1487; ++k)
            if (in_region(&S.head.xyz[3 * k])) {
                for (int d = 0; d < 3; ++d) ss += (a[3 * k + d] - truth[3 * k + d]) * (a[3 * k + d] - truth[3 * k + d]);
                ++n;
            }
        return std::sqrt(ss / (double)n);
    };
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.iterations = 5;
    std::vector<double> fit3, fit32;
    dffd_fit_report rep;
    REQUIRE(run(S, pts, o, fit3, rep) == DFFD_OK);
    REQUIRE(run(S, pts, o, fit32, rep, obs, cams) == DFFD_OK);
    const double e0 = region_rms(S.head.xyz), e3 = region_rms(fit3), e32 = region_rms(fit32);
    CAPTURE(e0 / S.L);
    CAPTURE(e3 / S.L);
    CAPTURE(e32 / S.L);
    CHECK(e32 < 0.6 * e3);
}

TEST_CASE("LM reaches a known minimum: exact 2D observations of a known DFFD") {
    uint32_t controls = 0;
    SUBCASE("30 controls") { controls = 30; }
    SUBCASE("150 controls (reordered envelope factorisation)") { controls = 150; }
    CAPTURE(controls);
    Setup S;
    make_setup(S, controls, 10, 4000, 2);
    std::vector<double> dP(3 * (size_t)S.b.n_controls, 0.0);
    for (uint32_t i = 0; i < S.b.n_mesh_controls; ++i) {
        dP[3 * i] = 0.2 * std::sin((double)i);
        dP[3 * i + 1] = 0.2 * std::cos(1.3 * i);
        dP[3 * i + 2] = 0.2 * std::sin(0.7 * i + 1);
    }
    std::vector<double> truth(3 * 1487);
    REQUIRE(dffd_deform(&S.b, dP.data(), truth.data()) == DFFD_OK);
    // Two orthographic-like distant cameras (front and side): every vertex seen twice.
    std::vector<double> cams = {1000, 0, 0, 5000,  0, 1000, 0, 5000,  0, 0, 0, 1000,
                                0,    0, 1000, 5000, 0, 1000, 0, 5000, 0, 0, 0, 1000};
    // (the camera's w is constant: an affine camera; pixels per unit 1)
    std::vector<dffd_obs2d> obs;
    for (uint32_t k = 0; k < 1487; k += 1)
        for (uint32_t c = 0; c < 2; ++c) {
            const double* P = &cams[12 * c];
            const double* X = &truth[3 * k];
            const double h0 = P[0] * X[0] + P[1] * X[1] + P[2] * X[2] + P[3];
            const double h1 = P[4] * X[0] + P[5] * X[1] + P[6] * X[2] + P[7];
            const double h2 = P[8] * X[0] + P[9] * X[1] + P[10] * X[2] + P[11];
            if (obs.size() < 4000) obs.push_back({k, c, h0 / h2, h1 / h2});
        }
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.lambda = 0;
    o.iterations = 1;
    o.max_lm_steps = 50;
    std::vector<double> fitted;
    dffd_fit_report rep;
    std::vector<double> none;
    std::vector<double> dP2(3 * (size_t)S.b.n_controls);
    fitted.assign(3 * 1487, 0);
    const dffd_fit_data d = fit_data(nullptr, 0, obs.data(), (uint32_t)obs.size(), cams.data(), 2);
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP2.data(),
                         fitted.data(), &rep) == DFFD_OK);
    CAPTURE(rep.it[0].cost_before);
    CAPTURE(rep.it[0].cost_after);
    CHECK(rep.it[0].cost_after < 1e-20 + 1e-12 * rep.it[0].cost_before);
    CHECK(rms(fitted, truth) < 1e-6 * S.L);
}

TEST_CASE("no heap allocation inside freeze and fit; the same bits twice") {
    Setup S;
    make_setup(S, 60, 5000);
    Rng r(41);
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 3000, r);
    for (double& v : pts) v += 0.01 * S.L * r.normal();
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    std::vector<double> fitted(3 * 1487), fitted2(3 * 1487), dP(3 * (size_t)S.b.n_controls);
    dffd_fit_report rep;
    const dffd_fit_data d = fit_data(pts);
    const long before = allocations();
    REQUIRE(dffd_freeze(&S.b, &S.s, S.head.xyz.data(), 1487, S.head.tri.data(), (uint32_t)(S.head.tri.size() / 3),
                        S.ctrl.xyz.data(), (uint32_t)(S.ctrl.xyz.size() / 3), nullptr, nullptr) == DFFD_OK);
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(),
                         fitted.data(), &rep) == DFFD_OK);
    const long during = allocations() - before;
    CHECK(during == 0);
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(),
                         fitted2.data(), &rep) == DFFD_OK);
    CHECK(std::memcmp(fitted.data(), fitted2.data(), fitted.size() * sizeof(double)) == 0);
    for (uint32_t i = 0; i < rep.iterations; ++i) {  // no clock: no phase times
        CHECK(rep.it[i].attach_seconds == 0.0);
        CHECK(rep.it[i].solve_seconds == 0.0);
    }
    // With a clock (here one that ticks once per reading), the phases read it in turn, and the
    // answer is the same bits.
    double ticks = 0.0;
    o.clock = [](void* u) { return ++*(double*)u; };
    o.clock_user = &ticks;
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(),
                         fitted2.data(), &rep) == DFFD_OK);
    CHECK(std::memcmp(fitted.data(), fitted2.data(), fitted.size() * sizeof(double)) == 0);
    REQUIRE(rep.iterations == 3);
    for (uint32_t i = 0; i < rep.iterations; ++i) {
        CHECK(rep.it[i].attach_seconds == 1.0);
        CHECK(rep.it[i].assemble_seconds == 1.0);
        CHECK(rep.it[i].solve_seconds == 1.0);
    }
    CHECK(rep.final_attach_seconds == 1.0);
    CHECK(ticks == 4.0 * 3 + 2.0);  // start, attached, assembled, solved per iteration; start, attached at the end
    // The allocation counter works (so the check above can fail).
    std::vector<int>* probe = new std::vector<int>(3);
    CHECK(allocations() > before);
    delete probe;
}

// A scheduler that runs the tasks last first, each on worker t % max_workers, and counts them:
// the answers must not depend on which worker runs which task, nor in what order.
struct Scrambler {
    uint32_t calls = 0, tasks = 0, max_seen = 0;
};
void scrambled_run(void* user, uint32_t n, uint32_t max_workers, dffd_task_fn fn, void* ctx) {
    Scrambler* s = (Scrambler*)user;
    ++s->calls;
    s->tasks += n;
    s->max_seen = std::max(s->max_seen, max_workers);
    for (uint32_t t = n; t-- > 0;) fn(ctx, t, t % max_workers);
}

TEST_CASE("workers: the same bits with 1, 2 and 3 threads and with scrambled tasks; no heap in a pooled fit") {
    // 60 controls: dense factorisation, the assembly in two halves; 160: the reordered envelope
    // factorisation with its columns on the workers, the assembly by block rows.
    uint32_t controls = 0;
    SUBCASE("60 controls") { controls = 60; }
    SUBCASE("160 controls") { controls = 160; }
    CAPTURE(controls);
    Setup S;
    make_setup(S, controls, 12000, 0, 0, 3);
    Rng r(57);
    std::vector<double> truth = S.head.xyz;
    for (size_t i = 0; i < truth.size(); i += 3) truth[i + 1] += S.L * 0.02 * std::sin(5 * S.head.xyz[i + 2] / S.L);
    std::vector<double> pts = sample(truth, S.head.tri, 6000, r, front);
    for (double& v : pts) v += 0.005 * S.L * r.normal();
    const size_t surface = pts.size() / 3;
    for (size_t k = 0; k < surface / 5; ++k)  // outliers: many edge and vertex hits
        for (int a = 0; a < 3; ++a) pts.push_back(S.L * (r.uniform() - 0.5));
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    std::vector<double> ref, got;
    dffd_fit_report rref, rgot;
    REQUIRE(run(S, pts, o, ref, rref) == DFFD_OK);
    auto same = [&](const char* what) {
        CAPTURE(what);
        CHECK(std::memcmp(ref.data(), got.data(), ref.size() * sizeof(double)) == 0);
        CHECK(std::memcmp(&rref, &rgot, sizeof rref) == 0);
    };
    Scrambler sc;
    dffd_parallel fake{4, scrambled_run, &sc};
    o.parallel = &fake;
    REQUIRE(run(S, pts, o, got, rgot) == DFFD_OK);
    same("scrambled");
    CHECK(sc.max_seen == 3);  // capped by the limits' max_workers
    // 4 closest-point passes, 3 weightings, 3 assemblies, and in each of the 3 factorisations one
    // job per panel of 32 columns but the last (3 m unknowns, m the mesh controls); from 128
    // controls on, the dense passes too.
    const uint32_t panel_jobs = 3 * ((3 * S.b.n_mesh_controls + 31) / 32 - 1);
    // And in each of the 4 builds or refits of the closest-point hierarchy, one job for the
    // leaves (2918 in chunks of 512) and one per level of more than 64 nodes (a chunk).
    uint32_t level_jobs = 0;
    for (uint32_t d = 0; d <= S.f.work->closest.max_depth; ++d)
        level_jobs += S.f.work->closest.level_start[d + 1] - S.f.work->closest.level_start[d] > 64 ? 1 : 0;
    CHECK(S.f.work->closest.level_start[S.f.work->closest.max_depth + 1] == S.f.work->closest.n_nodes);
    const uint32_t hierarchy_jobs = 4 * (1 + level_jobs);
    if (controls == 60) CHECK(sc.calls == 4 + 3 + 3 + panel_jobs + hierarchy_jobs);
    else CHECK(sc.calls > 4 + 3 + 3 + panel_jobs + hierarchy_jobs);
    CHECK(sc.tasks > 4 * (pts.size() / 3) / 64);
    for (uint32_t threads : {2u, 3u}) {
        dffd_platform_pool* pool = dffd_platform_pool_create(threads);
        REQUIRE(pool != nullptr);
        const dffd_parallel par = dffd_platform_pool_parallel(pool);
        CHECK(par.workers == threads);
        o.parallel = &par;
        std::vector<double> dP(3 * (size_t)S.b.n_controls);
        got.assign(ref.size(), 0.0);
        const long before = allocations();
        const dffd_fit_data d = fit_data(pts);
        REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(),
                             got.data(), &rgot) == DFFD_OK);
        CHECK(allocations() == before);
        same(threads == 2 ? "2 threads" : "3 threads");
        dffd_platform_pool_destroy(pool);
    }
}

TEST_CASE("envelope Cholesky: the AVX and the build's kernels give the same bits, and L L^T = A") {
    // A random symmetric, strictly diagonally dominant matrix (hence positive definite) whose row
    // i has entries from column env[i] on: by 3 x 3 blocks of random block envelopes (as the fit's)
    // and, second, row by row; 600 rows (beyond kParallelCholesky: the panels go through
    // run_tasks). The factor must reproduce A to 1e-13 relative (an independent product, in long
    // double) and the two kernels must agree bit for bit.
    for (int by_blocks = 1; by_blocks >= 0; --by_blocks) {
        const uint32_t seed = 4242u + (uint32_t)by_blocks, n = 600;
        CAPTURE(seed);
        Rng r(seed);
        std::vector<uint32_t> env(n);
        for (uint32_t i = 0; i < n; ++i) {
            const uint32_t I = i / 3;
            if (by_blocks) {
                if (i % 3 == 0) env[i] = 3 * (I - std::min<uint32_t>(I, (uint32_t)(r.uniform() * 60)));
                else env[i] = env[i - 1];
            } else {
                env[i] = i - std::min<uint32_t>(i, (uint32_t)(r.uniform() * 200));
            }
        }
        std::vector<uint64_t> off(n + 1);
        for (uint32_t i = 0; i < n; ++i) off[i + 1] = off[i] + (i - env[i]) + 1;
        std::vector<double> A(off[n]);
        std::vector<double> absrow(n, 0.0);
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t j = env[i]; j < i; ++j) {
                const double v = 2.0 * r.uniform() - 1.0;
                A[off[i] + (j - env[i])] = v;
                absrow[i] += std::fabs(v);
                absrow[j] += std::fabs(v);
            }
        for (uint32_t i = 0; i < n; ++i) A[off[i] + (i - env[i])] = 1.0 + absrow[i];
        std::vector<double> L0 = A, L1 = A;
        REQUIRE(dffd::fit::cholesky_env_kernel(L0.data(), n, env.data(), off.data(), dffd::kInline, false));
        REQUIRE(dffd::fit::cholesky_env_kernel(L1.data(), n, env.data(), off.data(), dffd::kInline, true));
        CHECK(std::memcmp(L0.data(), L1.data(), L0.size() * sizeof(double)) == 0);
        // The entry points' own: the dispatching cholesky_env gives the same bits too.
        std::vector<double> L2 = A;
        REQUIRE(dffd::fit::cholesky_env(L2.data(), n, env.data(), off.data(), dffd::kInline));
        CHECK(std::memcmp(L0.data(), L2.data(), L0.size() * sizeof(double)) == 0);
        double worst = 0.0;
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t j = env[i]; j <= i; ++j) {
                long double s = 0.0L;
                const uint32_t lo = std::max(env[i], env[j]);
                for (uint32_t k = lo; k <= j; ++k)
                    s += (long double)L0[off[i] + (k - env[i])] * (long double)L0[off[j] + (k - env[j])];
                const double a = A[off[i] + (j - env[i])];
                worst = std::max(worst, (double)std::fabs(s - (long double)a) / A[off[i] + (i - env[i])]);
            }
        CHECK(worst < 1e-13);
        MESSAGE(std::string(by_blocks ? "block" : "row") << " envelopes: " << off[n] << " entries, largest |L L^T - A| / A_ii "
                                              << worst << ", AVX kernels "
                                              << std::string(dffd::fit::cholesky_env_avx_available() ? "taken" : "not available"));
    }
}

TEST_CASE("envelope products: one worker's pass down the rows gives the workers' row-by-row bits (cost, Hd, gradient)") {
    // cost_at and gradient_3d take H (S - S0) by rows on the workers, or, with one worker, in one
    // pass down the stored rows (hd_rows_scatter). Both must add the same terms in the same order:
    // the same bits, on a real linearisation of 240 controls (the envelope) and random states.
    Setup S;
    make_setup(S, 240, 8000);
    Rng r(91);
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 6000, r);  // the vertices and 6000 more
    for (double& v : pts) v += 0.01 * S.L * r.normal();
    const dffd_fit_data d = fit_data(pts);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    dffd::fit::FitRun pr;
    REQUIRE(dffd::fit::attach_at(&S.f, &S.b, &d, nullptr, &o, &pr, nullptr, nullptr) == DFFD_OK);
    REQUIRE(pr.m >= dffd::fit::kEnvelopeMin);
    dffd::fit::assemble(pr);
    const uint32_t n3 = pr.n3;
    dffd::fit::FitRun one = pr, two = pr;
    one.workers = dffd::kInline;            // one worker: the pass down the rows
    two.workers = dffd::Workers{nullptr, 2};  // two (run inline here): row by row
    std::vector<double> S0(n3, 0.0), S1(n3), g1(n3), g2(n3), h1(n3), h2(n3);
    for (int trial = 0; trial < 3; ++trial) {
        CAPTURE(trial);
        for (uint32_t k = 0; k < n3; ++k) S1[k] = 1e-3 * r.normal();
        if (trial == 2)
            for (uint32_t k = 0; k < n3; k += 7) S1[k] = 0.0;  // rows without a step (skipped by rows)
        const double c1 = dffd::fit::cost_at(one, S0.data(), S1.data());
        for (uint32_t k = 0; k < n3; ++k) h1[k] = S.f.work->Hd[k];
        const double c2 = dffd::fit::cost_at(two, S0.data(), S1.data());
        for (uint32_t k = 0; k < n3; ++k) h2[k] = S.f.work->Hd[k];
        CHECK(std::memcmp(&c1, &c2, sizeof c1) == 0);
        uint32_t differ = 0;
        for (uint32_t k = 0; k < n3; ++k)
            if (S1[k] != S0[k] && std::memcmp(&h1[k], &h2[k], sizeof(double)) != 0) ++differ;
        CHECK(differ == 0);
        dffd::fit::gradient_3d(one, S0.data(), S1.data(), g1.data());
        dffd::fit::gradient_3d(two, S0.data(), S1.data(), g2.data());
        CHECK(std::memcmp(g1.data(), g2.data(), sizeof(double) * n3) == 0);
        // And the product itself: H d against a plain sum over the symmetric matrix (long double).
        double worst = 0.0, scale = 0.0;
        const dffd_fit_work* f = S.f.work;
        for (uint32_t R = 0; R < n3; ++R) {
            long double s = -(long double)f->rhs[3 * f->perm[R / 3] + R % 3];
            for (uint32_t C = 0; C < n3; ++C) {
                const uint32_t hi = R > C ? R : C, lo = R > C ? C : R;
                if (lo < f->fenv[hi]) continue;
                s += (long double)f->H[dffd::fit::at(f, hi, lo)] * f->dperm[C];
            }
            const double got = g1[3 * f->perm[R / 3] + R % 3];
            worst = std::max(worst, (double)std::fabs((long double)got - s));
            scale = std::max(scale, std::fabs(got));
        }
        CHECK(worst <= 1e-12 * scale);
    }
}

TEST_CASE("envelope storage: the planner's count is the run's, fits exactly, one block less is the capacity status") {
    uint32_t controls = 0;
    SUBCASE("60 controls (the whole lower triangle)") { controls = 60; }
    SUBCASE("200 controls (reverse Cuthill-McKee envelope)") { controls = 200; }
    CAPTURE(controls);
    Setup S;
    make_setup(S, controls, 6000);
    Rng r(61);
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 4000, r);  // the vertices and 4000 more
    for (double& v : pts) v += 0.005 * S.L * r.normal();
    const uint32_t m = S.b.n_mesh_controls, nct = (uint32_t)(S.ctrl.tri.size() / 3);
    std::vector<uint64_t> scratch(dffd_fit_envelope_scratch(m) / 8 + 1);
    uint64_t blocks = 0;
    REQUIRE(dffd_fit_envelope_blocks(&S.b, S.ctrl.tri.data(), nct, scratch.data(), scratch.size() * 8, &blocks) ==
            DFFD_OK);
    const uint64_t full = (uint64_t)m * (m + 1) / 2;
    CHECK(blocks <= full);
    if (m >= 128) CHECK(blocks < full * 3 / 4);  // the envelope of a surface's coupling is a fraction
    else CHECK(blocks == full);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    std::vector<double> ref, got;
    dffd_fit_report rref, rgot;
    REQUIRE(run(S, pts, o, ref, rref) == DFFD_OK);  // limits: the whole triangle
    CHECK(S.f.work->block_off[m] == blocks);
    // The same fit in a fit sized for exactly the planner's blocks: the same bits, less memory;
    // one block fewer does not fit.
    dffd_fit_limits fl = S.f.limits;
    const size_t whole = dffd_fit_size(&fl);
    fl.max_envelope_blocks = blocks;
    const size_t exact = dffd_fit_size(&fl);
    CHECK(exact <= whole);
    if (m >= 128) CHECK(exact < whole);
    test_util::ArenaBuffer mem(exact);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    REQUIRE(dffd_fit_init(&S.f, &a, &fl) == DFFD_OK);
    REQUIRE(run(S, pts, o, got, rgot) == DFFD_OK);
    CHECK(std::memcmp(ref.data(), got.data(), ref.size() * sizeof(double)) == 0);
    CHECK(rgot.cost_final == rref.cost_final);
    if (m >= 128) {
        fl.max_envelope_blocks = blocks - 1;
        dffd_arena_init(&a, mem.data(), mem.size());
        REQUIRE(dffd_fit_init(&S.f, &a, &fl) == DFFD_OK);
        CHECK(run(S, pts, o, got, rgot) == DFFD_ERR_CAPACITY);
    }
    // The planner's own errors.
    CHECK(dffd_fit_envelope_blocks(nullptr, nullptr, 0, scratch.data(), scratch.size() * 8, &blocks) ==
          DFFD_ERR_INVALID_ARGUMENT);
    if (m >= 128) CHECK(dffd_fit_envelope_blocks(&S.b, S.ctrl.tri.data(), nct, scratch.data(), 64, &blocks) == DFFD_ERR_CAPACITY);
    const uint32_t bad_tri[3] = {0, 1, m};
    CHECK(dffd_fit_envelope_blocks(&S.b, bad_tri, 1, scratch.data(), scratch.size() * 8, &blocks) == DFFD_ERR_INVALID_ARGUMENT);
    MESSAGE(controls << " controls: " << blocks << " blocks of " << full << ", arena " << exact << " bytes against "
                     << whole << " for the whole triangle");
}

TEST_CASE("coupling lists: the same order in any chunks, an envelope that holds every coupling, capacity errors") {
    Setup S;
    make_setup(S, 200, 2000);
    const uint32_t m = S.b.n_mesh_controls, nct = (uint32_t)(S.ctrl.tri.size() / 3);
    REQUIRE(m >= 128);
    const size_t W = ((size_t)m + 63) / 64;
    // Every coupled pair, independently: the union of a triangle's corners' rows, a vertex's row, a
    // control triangle.
    std::vector<std::vector<uint8_t>> coupled(m, std::vector<uint8_t>(m, 0));
    auto couple = [&](const std::vector<uint32_t>& ids) {
        for (uint32_t i : ids)
            for (uint32_t k : ids) coupled[i][k] = 1;
    };
    for (uint32_t t = 0; t < S.b.n_triangles; ++t) {
        std::vector<uint32_t> ids;
        for (int c = 0; c < 3; ++c) {
            const uint32_t v = S.b.triangles[3 * t + c];
            for (uint32_t e = S.b.row_start[v]; e < S.b.row_start[v + 1]; ++e)
                if (S.b.col[e] < m) ids.push_back(S.b.col[e]);
        }
        couple(ids);
    }
    for (size_t t = 0; t < S.ctrl.tri.size(); t += 3) couple({S.ctrl.tri[t], S.ctrl.tri[t + 1], S.ctrl.tri[t + 2]});
    size_t entries = 0;
    for (uint32_t i = 0; i < m; ++i)
        for (uint32_t k = 0; k < m; ++k) entries += coupled[i][k];
    std::vector<uint64_t> scratch(dffd_fit_envelope_scratch(m) / 8 + 1);
    uint64_t planned = 0;
    REQUIRE(dffd_fit_envelope_blocks(&S.b, S.ctrl.tri.data(), nct, scratch.data(), scratch.size() * 8, &planned) ==
            DFFD_OK);
    std::vector<uint32_t> perm0;
    for (uint32_t chunk : {m, 64u, 7u, 1u}) {
        CAPTURE(chunk);
        std::vector<uint64_t> bits(chunk * W);
        std::vector<uint32_t> start(m + 1), adj(entries), sc(3 * (size_t)m), perm(m), pos(m), first(m);
        std::vector<double> U(3 * (size_t)m);
        REQUIRE(dffd::fit::order_from_lists(&S.b, m, S.ctrl.tri.data(), nct, bits.data(), bits.size(), start.data(),
                                            adj.data(), adj.size(), sc.data(), U.data(), perm.data(), pos.data(),
                                            first.data()));
        CHECK(start[m] == entries);
        uint64_t blocks = 0;
        bool is_perm = true, covered = true;
        std::vector<uint8_t> seen(m, 0);
        for (uint32_t I = 0; I < m; ++I) {
            blocks += (uint64_t)(I - first[I]) + 1;
            is_perm = is_perm && perm[I] < m && !seen[perm[I]] && pos[perm[I]] == I;
            if (perm[I] < m) seen[perm[I]] = 1;
        }
        for (uint32_t i = 0; i < m && is_perm; ++i)
            for (uint32_t k = 0; k < m; ++k)
                if (coupled[i][k]) {
                    const uint32_t hi = std::max(pos[i], pos[k]), lo = std::min(pos[i], pos[k]);
                    covered = covered && first[hi] <= lo;
                }
        CHECK(is_perm);
        CHECK(covered);
        CHECK(blocks == planned);  // the planner's bits give the same order
        if (perm0.empty()) perm0 = perm;
        CHECK(perm == perm0);
        // One entry short: the lists do not fit.
        CHECK_FALSE(dffd::fit::order_from_lists(&S.b, m, S.ctrl.tri.data(), nct, bits.data(), bits.size(),
                                                start.data(), adj.data(), entries - 1, sc.data(), U.data(),
                                                perm.data(), pos.data(), first.data()));
    }
    {
        // Less than one row of bits.
        std::vector<uint64_t> bits(W - 1 ? W - 1 : 1);
        std::vector<uint32_t> start(m + 1), adj(entries), sc(3 * (size_t)m), perm(m), pos(m), first(m);
        std::vector<double> U(3 * (size_t)m);
        CHECK_FALSE(dffd::fit::order_from_lists(&S.b, m, S.ctrl.tri.data(), nct, bits.data(), W - 1, start.data(),
                                                adj.data(), adj.size(), sc.data(), U.data(), perm.data(), pos.data(),
                                                first.data()));
    }
    // A fit whose limits give the matrices almost nothing: the capacity status, nothing written
    // beyond them (the sanitizer builds check).
    Rng r(77);
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 500, r);
    for (uint64_t tiny : {uint64_t{1}, uint64_t{m / 18}, uint64_t{m}}) {
        CAPTURE(tiny);
        dffd_fit_limits fl = S.f.limits;
        fl.max_envelope_blocks = tiny;
        test_util::ArenaBuffer mem(dffd_fit_size(&fl));
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        dffd_fit f;
        REQUIRE(dffd_fit_init(&f, &a, &fl) == DFFD_OK);
        dffd_fit_options o;
        dffd_fit_options_default(&o);
        std::vector<double> dP(3 * (size_t)S.b.n_controls), fitted(3 * (size_t)S.b.n_vertices);
        dffd_fit_report rep;
        const dffd_fit_data d = fit_data(pts);
        CHECK(dffd_fit_run(&f, &S.b, S.ctrl.tri.data(), nct, &d, &o, dP.data(), fitted.data(), &rep) ==
              DFFD_ERR_CAPACITY);
    }
    MESSAGE(m << " controls: " << entries << " coupled entries, " << planned << " envelope blocks");
}

TEST_CASE("the controls' limit: DFFD_FIT_MAX_CONTROLS") {
    dffd_fit_limits fl{1487, 2918, 4097, 100, 1000, 0, 0, 1, 1u << 20, 0};
    CHECK(dffd_fit_size(&fl) > 0);  // beyond the old 4096
    fl.max_controls = DFFD_FIT_MAX_CONTROLS;
    CHECK(dffd_fit_size(&fl) > 0);
    fl.max_controls = DFFD_FIT_MAX_CONTROLS + 1;
    CHECK(dffd_fit_size(&fl) == 0);
}

TEST_CASE("bad input and limits") {
    Setup S;
    make_setup(S, 30, 100, 10, 1);
    std::vector<double> pts(3 * 50, 1.0), fitted(3 * 1487), dP(3 * (size_t)S.b.n_controls);
    dffd_fit_report rep;
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    const uint32_t nct = (uint32_t)(S.ctrl.tri.size() / 3);
    auto go = [&](const double* p, uint32_t n, const dffd_fit_options* oo) {
        const dffd_fit_data d = fit_data(p, n);
        return dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), nct, &d, oo, dP.data(), fitted.data(), &rep);
    };
    CHECK(go(pts.data(), 50, &o) == DFFD_OK);
    CHECK(go(pts.data(), 0, &o) == DFFD_ERR_INVALID_ARGUMENT);  // no data at all
    std::vector<double> many(3 * 101, 1.0);
    CHECK(go(many.data(), 101, &o) == DFFD_ERR_CAPACITY);
    pts[7] = NAN;
    CHECK(go(pts.data(), 50, &o) == DFFD_ERR_INVALID_ARGUMENT);
    pts[7] = 1.0;
    dffd_fit_options bad = o;
    bad.lambda = -1;
    CHECK(go(pts.data(), 50, &bad) == DFFD_ERR_INVALID_ARGUMENT);
    bad = o;
    bad.iterations = DFFD_FIT_MAX_ITERATIONS + 1;
    CHECK(go(pts.data(), 50, &bad) == DFFD_ERR_INVALID_ARGUMENT);
    // Observations all on one point: a clear result, no NaN.
    std::vector<double> one(3 * 50);
    for (size_t i = 0; i < one.size(); i += 3) {
        one[i] = S.head.xyz[0];
        one[i + 1] = S.head.xyz[1] + 1.0;
        one[i + 2] = S.head.xyz[2];
    }
    CHECK(go(one.data(), 50, &o) == DFFD_OK);
    for (double v : fitted) CHECK(std::isfinite(v));
    // A 2D observation of a vertex out of range, or a camera behind the model.
    dffd_obs2d ob{5000, 0, 1, 1};
    const double cam[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, -1};
    const dffd_fit_data d2 = fit_data(pts.data(), 50, &ob, 1, cam, 1);
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), nct, &d2, &o, dP.data(), fitted.data(), &rep) ==
          DFFD_ERR_INVALID_ARGUMENT);
    ob.vertex = 3;
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), nct, &d2, &o, dP.data(), fitted.data(), &rep) ==
          DFFD_ERR_DEGENERATE);
    // No data: NULL is refused like an empty set.
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), nct, nullptr, &o, dP.data(), fitted.data(), &rep) ==
          DFFD_ERR_INVALID_ARGUMENT);
    // Arena: the size query is exact, smaller buffers fail at init.
    dffd_fit_limits fl = S.f.limits;
    const size_t need = dffd_fit_size(&fl);
    test_util::ArenaBuffer mem(need);
    for (size_t bytes : {need - 1, need / 2, (size_t)100, (size_t)0}) {
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), bytes);
        dffd_fit f;
        CHECK(dffd_fit_init(&f, &a, &fl) == DFFD_ERR_CAPACITY);
    }
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), need);
    dffd_fit f;
    CHECK(dffd_fit_init(&f, &a, &fl) == DFFD_OK);
}

TEST_CASE("problem: one buffer of dffd_problem_size holds the freeze and the fit; the same answer as separate arenas") {
    Setup S;
    make_setup(S, 60, 5000);
    Rng r(43);
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 3000, r);
    for (double& v : pts) v += 0.01 * S.L * r.normal();
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    std::vector<double> ref;
    dffd_fit_report rep;
    REQUIRE(run(S, pts, o, ref, rep) == DFFD_OK);

    const uint32_t n = 1487, nt = (uint32_t)(S.head.tri.size() / 3), m = (uint32_t)(S.ctrl.xyz.size() / 3);
    const uint32_t nct = (uint32_t)(S.ctrl.tri.size() / 3), np = (uint32_t)(pts.size() / 3);
    const dffd_problem_limits pl{n, nt, m, nct, 5000, 0, 0, 1, 0, 0, 0};
    const size_t bytes = dffd_problem_size(&pl);
    REQUIRE(bytes > 0);
    MESSAGE("head, " << m << " controls, 5000 observations: " << bytes << " arena bytes");
    test_util::ArenaBuffer buf(bytes + DFFD_ARENA_ALIGN);
    std::vector<double> dP(3 * (size_t)(m + 8)), fitted(3 * (size_t)n);
    const dffd_fit_data d = fit_data(pts.data(), np);
    auto freeze_and_fit = [&](dffd_problem& p) {
        dffd_status st = dffd_freeze(&p.binding, &p.sibson, S.head.xyz.data(), n, S.head.tri.data(), nt,
                                     S.ctrl.xyz.data(), m, nullptr, nullptr);
        if (st == DFFD_OK)
            st = dffd_fit_run(&p.fit, &p.binding, S.ctrl.tri.data(), nct, &d, &o, dP.data(), fitted.data(), &rep);
        return st;
    };
    {  // exactly the size: it fits, carves all of it, and gives the same bits
        dffd_arena a;
        dffd_arena_init(&a, buf.data(), buf.size());
        dffd_problem p;
        REQUIRE(dffd_problem_init(&p, &a, &pl) == DFFD_OK);
        CHECK(a.high_water == bytes);
        REQUIRE(freeze_and_fit(p) == DFFD_OK);
        CHECK(std::memcmp(fitted.data(), ref.data(), ref.size() * sizeof(double)) == 0);
    }
    {  // one byte less (from an aligned start): the capacity status
        dffd_arena a;
        unsigned char* base = buf.data() + ((DFFD_ARENA_ALIGN - (uintptr_t)buf.data() % DFFD_ARENA_ALIGN) % DFFD_ARENA_ALIGN);
        dffd_arena_init(&a, base, bytes - 1);
        dffd_problem p;
        CHECK(dffd_problem_init(&p, &a, &pl) == DFFD_ERR_CAPACITY);
    }
    // Fault injection: the k-th carve fails, for every k. Each failure is the capacity status,
    // and the same objects, initialised again in a fresh arena, give the same answer.
    uint32_t carves = 0;
    {
        dffd_arena a;
        dffd_arena_init(&a, buf.data(), buf.size());
        dffd_problem p;
        REQUIRE(dffd_problem_init(&p, &a, &pl) == DFFD_OK);
        carves = a.carves;
    }
    REQUIRE(carves > 10);
    dffd_problem p;
    for (uint32_t k = 1; k <= carves; ++k) {
        CAPTURE(k);
        dffd_arena a;
        dffd_arena_init(&a, buf.data(), buf.size());
        a.fail_at_carve = k;
        REQUIRE(dffd_problem_init(&p, &a, &pl) == DFFD_ERR_CAPACITY);
        // A run on what failed to initialise is refused, not undefined.
        if (k <= 2) CHECK(dffd_freeze(&p.binding, &p.sibson, S.head.xyz.data(), n, S.head.tri.data(), nt,
                                      S.ctrl.xyz.data(), m, nullptr, nullptr) != DFFD_OK);
    }
    dffd_arena a;
    dffd_arena_init(&a, buf.data(), buf.size());
    REQUIRE(dffd_problem_init(&p, &a, &pl) == DFFD_OK);
    REQUIRE(freeze_and_fit(p) == DFFD_OK);
    CHECK(std::memcmp(fitted.data(), ref.data(), ref.size() * sizeof(double)) == 0);
    // Invalid limits.
    dffd_problem_limits bad = pl;
    bad.max_vertices = 0;
    CHECK(dffd_problem_size(&bad) == 0);
    CHECK(dffd_problem_init(&p, &a, &bad) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_problem_size(nullptr) == 0);
}

TEST_CASE("problem: the head's arena at 10^3, 10^4 and 10^5 observations (the limits alone)") {
    // The paper's head problem: 1487 vertices, 2918 triangles, a 60-vertex control mesh (107
    // triangles), one worker, the default entries bound and the whole envelope.
    for (uint32_t obs : {1000u, 10000u, 100000u}) {
        const dffd_problem_limits pl{1487, 2918, 60, 107, obs, 0, 0, 1, 0, 0, 0};
        const size_t bytes = dffd_problem_size(&pl);
        MESSAGE(obs << " observations: " << bytes << " bytes");
        CHECK(bytes > 0);
        if (obs == 10000) CHECK(bytes <= 4u * 1024 * 1024);  // the memory target: 4 MiB
    }
}
