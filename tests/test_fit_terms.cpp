// The fit's terms beyond the paper's: the robust kernel (its scale against a brute-force MAD, and
// no stall with more iterations), per-point weights, the triangle mask, attractor normals,
// landmark pairs, the stiffness schedule, and the report's new figures, each against an
// independent reference.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "dffd/closest.h"
#include "dffd/detmath.h"
#include "dffd/fit.h"
#include "fit/fit_internal.h"
#include "fit_fixture.h"
#include "test_util.h"

using namespace fit_fixture;
using test_util::Rng;

namespace {

// The head warped by a smooth field that no coarse DFFD reproduces (as the demo's synth does).
std::vector<double> warped(const Model& m, double L, double amp) {
    std::vector<double> out = m.xyz;
    for (size_t i = 0; i < out.size(); i += 3) {
        const double x = m.xyz[i] / L, y = m.xyz[i + 1] / L, z = m.xyz[i + 2] / L;
        out[i] += amp * L * std::sin(4.0 * y + 0.3);
        out[i + 1] += amp * L * 0.6 * std::sin(5.0 * z + 1.1);
        out[i + 2] += amp * L * 0.5 * std::cos(3.0 * x);
    }
    return out;
}

// Model triangles of out turned more than 90 degrees from rest (or to no area; those without an
// area at rest are skipped), counted here independently of the fit's own count.
uint32_t turned_over(const std::vector<double>& rest, const std::vector<double>& out, const std::vector<uint32_t>& tri) {
    uint32_t bad = 0;
    for (size_t t = 0; t < tri.size(); t += 3) {
        double n[2][3];
        const std::vector<double>* v[2] = {&rest, &out};
        for (int s = 0; s < 2; ++s) {
            const double* a = &(*v[s])[3 * (size_t)tri[t]];
            const double* b = &(*v[s])[3 * (size_t)tri[t + 1]];
            const double* c = &(*v[s])[3 * (size_t)tri[t + 2]];
            const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            n[s][0] = e1[1] * e2[2] - e1[2] * e2[1];
            n[s][1] = e1[2] * e2[0] - e1[0] * e2[2];
            n[s][2] = e1[0] * e2[1] - e1[1] * e2[0];
        }
        if (n[0][0] * n[0][0] + n[0][1] * n[0][1] + n[0][2] * n[0][2] == 0) continue;  // no normal at rest
        bad += !(n[0][0] * n[1][0] + n[0][1] * n[1][1] + n[0][2] * n[1][2] > 0);
    }
    return bad;
}

}  // namespace

TEST_CASE("robust kernel: w = exp(-|r| / max(3 sigma_MAD, median d0)), against a brute-force MAD") {
    Setup S;
    make_setup(S, 30, 4000);
    Rng r{11};
    std::vector<double> pts = sample(warped(S.head, S.L, 0.02), S.head.tri, 1500, r);
    for (int k = 0; k < 300; ++k)  // outliers in the box
        for (int a = 0; a < 3; ++a) pts.push_back((r.uniform() - 0.5) * S.L);
    const uint32_t n = (uint32_t)(pts.size() / 3);
    const dffd_fit_data d = fit_data(pts);
    for (double factor : {3.0, 1.0, 10.0}) {
        CAPTURE(factor);
        dffd_fit_options o;
        dffd_fit_options_default(&o);
        o.kernel = DFFD_FIT_KERNEL_ROBUST;
        o.robust_mad_factor = factor;
        o.isolated_factor = 0;  // every attractor attached: entry q of the arrays
        REQUIRE(dffd_fit_linearise(&S.f, &S.b, &d, nullptr, &o) == DFFD_OK);
        const dffd_fit_work* w = S.f.work;
        std::vector<double> res(w->hit_r, w->hit_r + n), dist(n);
        for (uint32_t q = 0; q < n; ++q) dist[q] = std::fabs(res[q]) * w->L;  // |r| is the distance here
        const double mid = lower_kth(res, (n - 1) / 2);
        std::vector<double> dev(n);
        for (uint32_t q = 0; q < n; ++q) dev[q] = std::fabs(res[q] - mid);
        const double sigma = 1.4826 * lower_kth(dev, (n - 1) / 2);
        const double med0 = lower_kth(dist, (n - 1) / 2) / w->L;
        const double s = std::max(factor * sigma, med0);
        double worst = 0;
        for (uint32_t q = 0; q < n; ++q) worst = std::max(worst, std::fabs(w->hit_w[q] - dffd_exp(-std::fabs(res[q]) / s)));
        CHECK(worst <= 1e-15);
        // The floor acts where the noise is small: the start's misfit is several sigmas here.
        MESSAGE("factor " << factor << ": sigma " << sigma << ", median d0 " << med0 << " (normalised)");
    }
}

TEST_CASE("robust kernel: on clean data more iterations keep improving (the paper's kernel stalls)") {
    Setup S;
    make_setup(S, 60, 12000);
    Rng r{5};
    const std::vector<double> truth = warped(S.head, S.L, 0.03);
    auto in_front = [](const double* p) { return p[0] < 0.5; };  // the back of the head missing
    const std::vector<double> pts = sample(truth, S.head.tri, 10000, r, in_front);
    std::vector<double> errs;
    for (uint32_t its : {3u, 6u, 10u}) {
        dffd_fit_options o;
        dffd_fit_options_default(&o);
        o.kernel = DFFD_FIT_KERNEL_ROBUST;
        o.iterations = its;
        std::vector<double> fitted;
        dffd_fit_report rep;
        REQUIRE(run(S, pts, o, fitted, rep) == DFFD_OK);
        errs.push_back(rms(fitted, truth) / S.L);
    }
    MESSAGE("robust, vertex RMS / L after 3, 6, 10 iterations: " << errs[0] << ", " << errs[1] << ", " << errs[2]);
    CHECK(errs[1] <= errs[0] * 1.001);
    CHECK(errs[2] <= errs[1] * 1.001);
}

TEST_CASE("per-point weights: weight 0 is the same fit as leaving the point out") {
    Setup S;
    make_setup(S, 30, 6000);
    Rng r{21};
    const std::vector<double> pts = sample(warped(S.head, S.L, 0.02), S.head.tri, 4000, r);
    const uint32_t n = (uint32_t)(pts.size() / 3);
    std::vector<double> weights(n, 1.0), kept;
    for (uint32_t j = 0; j < n; ++j) {
        if (j % 3 == 1) weights[j] = 0.0;
        else kept.insert(kept.end(), pts.begin() + 3 * (long)j, pts.begin() + 3 * (long)j + 3);
    }
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_NONE;  // no kernel: the weighted sum is the whole story
    o.isolated_factor = 0;            // the same attractors attached in both
    std::vector<double> dP(3 * (size_t)S.b.n_controls), a(3 * 1487), b;
    dffd_fit_data d = fit_data(pts);
    d.point_weights = weights.data();
    dffd_fit_report ra, rb;
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), a.data(),
                         &ra) == DFFD_OK);
    REQUIRE(run(S, kept, o, b, rb) == DFFD_OK);
    const double diff = rms(a, b) / S.L;
    CAPTURE(diff);
    CHECK(diff < 1e-12);  // the same minimum, summed in another order
    CHECK(ra.it[0].mean_weight == doctest::Approx(2.0 / 3.0).epsilon(1e-3));
    // A negative or non-finite weight is refused.
    weights[5] = -1.0;
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), a.data(),
                       &ra) == DFFD_ERR_INVALID_ARGUMENT);
    weights[5] = NAN;
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), a.data(),
                       &ra) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("triangle mask: attractors attach to the closest allowed triangle, exactly (brute force)") {
    Setup S;
    make_setup(S, 30, 4000);
    Rng r{31};
    std::vector<double> pts = sample(warped(S.head, S.L, 0.01), S.head.tri, 2000, r);
    for (size_t i = 0; i < pts.size(); ++i) pts[i] += 0.01 * S.L * (r.uniform() - 0.5);
    const uint32_t n = (uint32_t)(pts.size() / 3), nt = (uint32_t)(S.head.tri.size() / 3);
    // Mask out the triangles of the face's front (x < -4: eyes, nose, mouth) and a random tenth.
    std::vector<uint8_t> mask(nt, 1);
    uint32_t masked = 0;
    for (uint32_t t = 0; t < nt; ++t) {
        const double x = S.head.xyz[3 * (size_t)S.head.tri[3 * t]];
        if (x < -4.0 || r.below(10) == 0) {
            mask[t] = 0;
            ++masked;
        }
    }
    REQUIRE(masked > 100);
    dffd_fit_data d = fit_data(pts);
    d.triangle_mask = mask.data();
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.iterations = 2;
    std::vector<double> dP(3 * (size_t)S.b.n_controls), out(3 * 1487);
    dffd_fit_report rep;
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), out.data(),
                         &rep) == DFFD_OK);
    // The last pass's attachments are to the final model (out): each the brute-force closest
    // allowed triangle, at the same distance.
    // (The attached ones: the first n - isolated entries.)
    const dffd_fit_work* w = S.f.work;
    uint32_t wrong = 0, on_masked = 0;
    double worst = 0;
    REQUIRE(rep.isolated < n / 10);
    for (uint32_t q = 0; q < n - rep.isolated; ++q) {
        const uint32_t t = w->hit_tri[q];
        on_masked += mask[t] == 0;
        uint32_t bt = 0;
        const double* x = &pts[3 * (size_t)w->order[q]];
        const double d2 = closest_brute(out, S.head.tri, mask.data(), x, &bt);
        // The attachment's point (w->dist is reordered by the figures): its barycentric point.
        double p[3] = {0, 0, 0}, e2 = 0;
        for (int v = 0; v < 3; ++v)
            for (int a = 0; a < 3; ++a) p[a] += w->hit_bary[3 * (size_t)q + v] * out[3 * (size_t)S.head.tri[3 * t + v] + a];
        for (int a = 0; a < 3; ++a) e2 += (x[a] - p[a]) * (x[a] - p[a]);
        worst = std::max(worst, std::fabs(std::sqrt(d2) - std::sqrt(e2)));
        wrong += bt != t && std::fabs(std::sqrt(d2) - std::sqrt(e2)) > 1e-12 * S.L;
    }
    CHECK(on_masked == 0);
    CHECK(wrong == 0);
    CHECK(worst <= 1e-12 * S.L);
    // Every triangle masked out is refused.
    std::fill(mask.begin(), mask.end(), 0);
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), out.data(),
                       &rep) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("attractor normals: an attachment whose facet normal is too far from the point's gets weight 0") {
    Setup S;
    make_setup(S, 30, 4000);
    Rng r{41};
    const std::vector<double> pts = sample(S.head.xyz, S.head.tri, 2000, r);
    const uint32_t n = (uint32_t)(pts.size() / 3);
    // Each point's normal: its closest facet's (brute force), flipped for every fourth point,
    // turned by 45 degrees for every fourth + 1, zero (no normal) for every fourth + 2.
    std::vector<double> normals(3 * (size_t)n, 0.0);
    std::vector<int> kind(n);
    for (uint32_t j = 0; j < n; ++j) {
        uint32_t t = 0;
        closest_brute(S.head.xyz, S.head.tri, nullptr, &pts[3 * (size_t)j], &t);
        double c[3];
        const uint32_t tri[3] = {S.head.tri[3 * t], S.head.tri[3 * t + 1], S.head.tri[3 * t + 2]};
        const double* p0 = &S.head.xyz[3 * (size_t)tri[0]];
        const double* p1 = &S.head.xyz[3 * (size_t)tri[1]];
        const double* p2 = &S.head.xyz[3 * (size_t)tri[2]];
        const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]}, e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        c[0] = e1[1] * e2[2] - e1[2] * e2[1];
        c[1] = e1[2] * e2[0] - e1[0] * e2[2];
        c[2] = e1[0] * e2[1] - e1[1] * e2[0];
        const double len = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        kind[j] = (int)(j % 4);
        for (int a = 0; a < 3; ++a) c[a] /= len;
        double* nj = &normals[3 * (size_t)j];
        if (kind[j] == 0) for (int a = 0; a < 3; ++a) nj[a] = -2.0 * c[a];  // opposite (any length)
        if (kind[j] == 1) {  // 45 degrees off: c cos 45 + (a unit vector orthogonal to c) sin 45
            double u[3] = {c[1], -c[0], 0.0};
            if (std::fabs(c[2]) > 0.9) u[0] = 0, u[1] = c[2], u[2] = -c[1];
            const double lu = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
            for (int a = 0; a < 3; ++a) nj[a] = std::sqrt(0.5) * (c[a] + u[a] / lu);
        }
        if (kind[j] == 3) for (int a = 0; a < 3; ++a) nj[a] = c[a];
    }
    dffd_fit_data d = fit_data(pts);
    d.point_normals = normals.data();
    for (double angle : {60.0, 30.0, 180.0}) {
        CAPTURE(angle);
        dffd_fit_options o;
        dffd_fit_options_default(&o);
        o.kernel = DFFD_FIT_KERNEL_NONE;
        o.normal_max_angle = angle;
        o.isolated_factor = 0;  // every attractor attached: entry q of the arrays
        // Not a run: the rest pose's attachments (the points are on the model: the facet found is
        // the brute-force one up to ties between neighbours, whose normals are close).
        dffd::fit::FitRun pr;
        REQUIRE(dffd::fit::attach_at(&S.f, &S.b, &d, nullptr, &o, &pr, nullptr, nullptr) == DFFD_OK);
        const dffd_fit_work* w = S.f.work;
        // attach_at passes the attractors only: weights must be set again with the normals.
        pr.point_normals = angle < 180.0 ? normals.data() : nullptr;  // as the run sets it
        pr.cos_max = dffd_cos(angle * 3.14159265358979323846 / 180.0);
        dffd::fit::set_weights(pr, 0.0, true);
        uint32_t bad = 0;
        for (uint32_t q = 0; q < n; ++q) {
            const int k = kind[w->order[q]];
            const double want = k == 2 || k == 3 ? 1.0 : k == 0 ? (angle >= 180.0 ? 1.0 : 0.0)
                                                              : (angle > 45.0 ? 1.0 : 0.0);
            bad += w->hit_w[q] != want;
        }
        CHECK(bad <= n / 200);  // ties on shared edges may pick a neighbour: at most 0.5%
        MESSAGE("normal_max_angle " << angle << ": " << bad << " of " << n << " weights differ from the brute force");
    }
}

TEST_CASE("landmarks: alone they move their points onto the targets; the term's gradient and matrix are exact") {
    Setup S;
    make_setup(S, 60, 100, 0, 0, 1, 8);
    // Five vertices and one barycentric point of a triangle, each moved by 2% of L.
    std::vector<dffd_fit_landmark> lm;
    const uint32_t verts[5] = {444, 533, 800, 611, 703};
    for (int k = 0; k < 5; ++k) {
        dffd_fit_landmark l{};
        l.vertex[0] = l.vertex[1] = l.vertex[2] = verts[k];
        l.bary[0] = 1.0;
        for (int a = 0; a < 3; ++a) l.target[a] = S.head.xyz[3 * (size_t)verts[k] + a] + 0.02 * S.L * (a == k % 3 ? 1 : 0);
        l.weight = 1.0;
        lm.push_back(l);
    }
    {
        dffd_fit_landmark l{};
        const uint32_t t = 1000;
        for (int v = 0; v < 3; ++v) l.vertex[v] = S.head.tri[3 * t + v];
        l.bary[0] = 0.2, l.bary[1] = 0.3, l.bary[2] = 0.5;
        for (int a = 0; a < 3; ++a) {
            double p = 0;
            for (int v = 0; v < 3; ++v) p += l.bary[v] * S.head.xyz[3 * (size_t)l.vertex[v] + a];
            l.target[a] = p - 0.015 * S.L;
        }
        l.weight = 2.0;
        lm.push_back(l);
    }
    dffd_fit_data d;
    dffd_fit_data_default(&d);
    d.landmarks = lm.data();
    d.n_landmarks = (uint32_t)lm.size();
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.lambda = 1e-4;
    o.iterations = 1;
    o.fold_guard = DFFD_FIT_FOLDS_ALLOW;  // the landmark term alone (at this lambda the pull folds the surface)
    std::vector<double> dP(3 * (size_t)S.b.n_controls), out(3 * 1487);
    dffd_fit_report rep;
    REQUIRE(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), out.data(),
                         &rep) == DFFD_OK);
    // The residual against the targets, recomputed from the output vertices.
    double ss = 0;
    for (const dffd_fit_landmark& l : lm)
        for (int a = 0; a < 3; ++a) {
            double p = 0;
            for (int v = 0; v < 3; ++v) p += l.bary[v] * out[3 * (size_t)l.vertex[v] + a];
            ss += (p - l.target[a]) * (p - l.target[a]);
        }
    const double after = std::sqrt(ss / (double)lm.size());
    MESSAGE("landmark RMS: before " << rep.it[0].landmark_rms / S.L << " L, after " << after / S.L << " L");
    CHECK(rep.landmark_rms_final == doctest::Approx(after).epsilon(1e-9));
    CHECK(rep.it[0].landmark_rms > 0.015 * S.L);
    CHECK(after < 0.05 * rep.it[0].landmark_rms);
    // The gradient at a random state against central differences of the cost.
    dffd::fit::FitRun pr;
    Rng r{3};
    const uint32_t n3 = 3 * S.b.n_mesh_controls;
    std::vector<double> st(n3);
    for (double& v : st) v = 0.01 * (r.uniform() - 0.5);
    // The term itself, through the run's own evaluation (fit_internal.h) on a prepared run.
    {
        dffd_fit_data d2 = d;
        std::vector<double> one_point = {0, 8, 0};
        d2.points = one_point.data();
        d2.n_points = 1;
        REQUIRE(dffd::fit::attach_at(&S.f, &S.b, &d2, nullptr, &o, &pr, nullptr, nullptr) == DFFD_OK);
        pr.landmarks = lm.data();
        pr.n_landmarks = (uint32_t)lm.size();
        pr.landmark_w = 1.5;
        std::vector<double> g(n3, 0.0);
        dffd::fit::landmark_terms(pr, st.data(), nullptr, g.data());
        double worst = 0, gmax = 0;
        const double h = 1e-6;
        for (uint32_t i = 0; i < n3; ++i) {
            std::vector<double> sp = st, sm = st;
            sp[i] += h;
            sm[i] -= h;
            const double fd = (dffd::fit::landmark_terms(pr, sp.data(), nullptr, nullptr) -
                               dffd::fit::landmark_terms(pr, sm.data(), nullptr, nullptr)) / (2 * h);
            worst = std::max(worst, std::fabs(fd - g[i]));
            gmax = std::max(gmax, std::fabs(g[i]));
        }
        CAPTURE(worst);
        CHECK(worst <= 1e-7 * gmax);
    }
    // Bad landmarks are refused, too many is the capacity status.
    lm[2].bary[1] = 0.5;  // sums to 1.5
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), out.data(),
                       &rep) == DFFD_ERR_INVALID_ARGUMENT);
    lm[2].bary[1] = 0.0;
    lm[2].vertex[1] = 1487;
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), out.data(),
                       &rep) == DFFD_ERR_INVALID_ARGUMENT);
    lm[2].vertex[1] = lm[2].vertex[0];
    std::vector<dffd_fit_landmark> many(9, lm[0]);
    d.landmarks = many.data();
    d.n_landmarks = 9;
    CHECK(dffd_fit_run(&S.f, &S.b, S.ctrl.tri.data(), (uint32_t)(S.ctrl.tri.size() / 3), &d, &o, dP.data(), out.data(),
                       &rep) == DFFD_ERR_CAPACITY);
}

TEST_CASE("report: inverted triangles, final distance figures and the stiffness schedule against brute force") {
    Setup S;
    make_setup(S, 60, 5000);
    Rng r{51};
    std::vector<double> pts = sample(warped(S.head, S.L, 0.04), S.head.tri, 3000, r);
    for (int k = 0; k < 400; ++k)
        for (int a = 0; a < 3; ++a) pts.push_back((r.uniform() - 0.5) * S.L);
    const uint32_t n = (uint32_t)(pts.size() / 3);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_ROBUST;
    o.lambda = 2.0;
    o.lambda_final = 0.02;  // low enough that some triangles may fold
    o.isolated_factor = 0;  // the figures over every attractor (the isolated test: over the kept)
    o.iterations = 5;
    std::vector<double> fitted;
    dffd_fit_report rep;
    REQUIRE(run(S, pts, o, fitted, rep) == DFFD_OK);
    for (uint32_t k = 0; k < 5; ++k)
        CHECK(rep.it[k].lambda == doctest::Approx(2.0 * std::pow(0.01, k / 4.0)).epsilon(1e-12));
    const uint32_t inverted = turned_over(S.head.xyz, fitted, S.head.tri);
    CHECK(rep.inverted_final == inverted);
    MESSAGE("inverted triangles after a fit down to lambda 0.02: " << inverted);
    std::vector<double> d(n);
    for (uint32_t j = 0; j < n; ++j) {
        uint32_t t;
        d[j] = std::sqrt(closest_brute(fitted, S.head.tri, nullptr, &pts[3 * (size_t)j], &t));
    }
    double mean = 0, mx = 0;
    for (double v : d) mean += v, mx = std::max(mx, v);
    mean /= n;
    CHECK(rep.mean_final == doctest::Approx(mean).epsilon(1e-12));
    CHECK(rep.max_final == doctest::Approx(mx).epsilon(1e-12));
    CHECK(rep.p95_final == doctest::Approx(lower_kth(d, (size_t)((uint64_t)(n - 1) * 95 / 100))).epsilon(1e-12));
    CHECK(rep.p90_final == doctest::Approx(lower_kth(d, (size_t)((uint64_t)(n - 1) * 90 / 100))).epsilon(1e-12));
    CHECK(rep.median_final == doctest::Approx(lower_kth(d, (n - 1) / 2)).epsilon(1e-12));
}

TEST_CASE("fold guards: an unweighted fit to outliers folds triangles; halving or stiffening (global or local), none turns over") {
    Setup S;
    make_setup(S, 60, 6000);
    Rng r{61};
    std::vector<double> pts = sample(warped(S.head, S.L, 0.03), S.head.tri, 3000, r);
    for (int k = 0; k < 1000; ++k)
        for (int a = 0; a < 3; ++a) pts.push_back((r.uniform() - 0.5) * S.L);
    uint32_t inverted[4];
    double err[4];
    const std::vector<double> truth = warped(S.head, S.L, 0.03);
    for (int guard = DFFD_FIT_FOLDS_ALLOW; guard <= DFFD_FIT_FOLDS_LOCAL; ++guard) {
        dffd_fit_options o;
        dffd_fit_options_default(&o);
        o.kernel = DFFD_FIT_KERNEL_NONE;
        o.lambda = 0.05;
        o.iterations = 4;
        o.fold_guard = guard;
        o.isolated_factor = 0;  // the outliers' pull is the point
        std::vector<double> fitted;
        dffd_fit_report rep;
        REQUIRE(run(S, pts, o, fitted, rep) == DFFD_OK);
        inverted[guard] = turned_over(S.head.xyz, fitted, S.head.tri);
        CHECK(rep.inverted_final == inverted[guard]);
        double e = 0;
        for (size_t i = 0; i < fitted.size(); ++i) e += (fitted[i] - truth[i]) * (fitted[i] - truth[i]);
        err[guard] = std::sqrt(e / (double)(fitted.size() / 3)) / S.L;
        uint32_t halvings = 0, stiffenings = 0;
        for (uint32_t k = 0; k < rep.iterations; ++k) {
            if (guard != DFFD_FIT_FOLDS_ALLOW) CHECK(rep.it[k].inverted == 0);  // each iteration starts without a fold
            halvings += rep.it[k].fold_halvings;
            stiffenings += rep.it[k].fold_stiffenings;
            const int s = (int)rep.it[k].fold_stiffenings;
            CHECK(s <= (guard == DFFD_FIT_FOLDS_LOCAL ? 14 : 8));
            // The iteration's lambda: the options' doubled once per stiffening, exactly (LOCAL:
            // once per stiffening after its 6 local ones).
            const int doublings = guard == DFFD_FIT_FOLDS_STIFFEN ? s : guard == DFFD_FIT_FOLDS_LOCAL ? std::max(0, s - 6) : 0;
            CHECK(rep.it[k].lambda == std::ldexp(o.lambda, doublings));
        }
        CHECK((halvings > 0) == (guard == DFFD_FIT_FOLDS_HALVE));
        CHECK((stiffenings > 0) == (guard == DFFD_FIT_FOLDS_STIFFEN || guard == DFFD_FIT_FOLDS_LOCAL));
    }
    MESSAGE("inverted triangles without a guard " << inverted[0] << ", halving " << inverted[1] << ", stiffening "
                                                  << inverted[2] << ", local " << inverted[3] << "; vertex RMS to the truth "
                                                  << err[0] << ", " << err[1] << ", " << err[2] << ", " << err[3] << " L");
    CHECK(inverted[0] > 0);  // the case folds: the guards have something to prevent
    CHECK(inverted[1] == 0);
    CHECK(inverted[2] == 0);
    CHECK(inverted[3] == 0);
    CHECK(err[2] < err[0]);  // the stiffened fits are closer to the truth than the folded one
    CHECK(err[3] < err[0]);
}

TEST_CASE("fold guards: an invalid mode or a non-finite rest is an invalid argument") {
    Setup S;
    make_setup(S, 60, 2000);
    Rng r{62};
    std::vector<double> pts = sample(S.head.xyz, S.head.tri, 500, r);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    CHECK(o.fold_guard == DFFD_FIT_FOLDS_LOCAL);
    std::vector<double> fitted;
    dffd_fit_report rep;
    o.fold_guard = 4;
    CHECK(run(S, pts, o, fitted, rep) == DFFD_ERR_INVALID_ARGUMENT);
    o.fold_guard = -1;
    CHECK(run(S, pts, o, fitted, rep) == DFFD_ERR_INVALID_ARGUMENT);
    o.fold_guard = DFFD_FIT_FOLDS_STIFFEN;
    std::vector<double> rest = S.head.xyz;
    rest[7] = NAN;
    o.fold_rest = rest.data();
    CHECK(run(S, pts, o, fitted, rep) == DFFD_ERR_INVALID_ARGUMENT);
    rest[7] = S.head.xyz[7];
    CHECK(run(S, pts, o, fitted, rep) == DFFD_OK);
}

TEST_CASE("more iterations: each one added follows a drop of the median beyond more_min_drop, and equals asking for it") {
    Setup S;
    make_setup(S, 60, 6000);  // the head's 1487 vertices and 3000 points on its triangles
    Rng r{63};
    // A large warp: the fit still moves after one iteration, so there is something to add.
    const std::vector<double> pts = sample(warped(S.head, S.L, 0.08), S.head.tri, 3000, r);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    CHECK(o.more_iterations == 0);  // the core adds none unless asked (dffd fit asks: DFFD_LEVELS_MORE_ITERATIONS)
    CHECK(o.more_min_drop == 0.1);
    CHECK(o.more_min_motion == 0.004);
    o.iterations = 1;
    o.more_iterations = 5;
    o.more_min_drop = 0.05;
    o.more_min_motion = 0.0;  // the median's rule alone (the motion's: below)
    std::vector<double> fitted;
    dffd_fit_report rep;
    REQUIRE(run(S, pts, o, fitted, rep) == DFFD_OK);
    MESSAGE("iterations run " << rep.iterations << " (1 asked, up to 5 more)");
    REQUIRE(rep.iterations >= 2);  // seed 63: the first iteration drops the median by far more than 5%
    REQUIRE(rep.iterations <= 6);
    // Iteration k >= 1 exists only because the median at its start fell by more than 5% from
    // the one before; a stop before the cap means the last drop was not enough.
    for (uint32_t k = 1; k < rep.iterations; ++k)
        CHECK(rep.it[k].median_distance < 0.95 * rep.it[k - 1].median_distance);
    if (rep.iterations < 6) CHECK(!(rep.median_final < 0.95 * rep.it[rep.iterations - 1].median_distance));
    // A higher bar stops before the cap: the last drop was not enough.
    {
        dffd_fit_options high = o;
        high.more_min_drop = 0.3;
        std::vector<double> fh;
        dffd_fit_report rh;
        REQUIRE(run(S, pts, high, fh, rh) == DFFD_OK);
        MESSAGE("with more_min_drop 0.3: " << rh.iterations << " iterations");
        CHECK(rh.iterations >= 2);
        CHECK(rh.iterations < 6);
        for (uint32_t k = 1; k < rh.iterations; ++k) CHECK(rh.it[k].median_distance < 0.7 * rh.it[k - 1].median_distance);
        CHECK(!(rh.median_final < 0.7 * rh.it[rh.iterations - 1].median_distance));
    }
    // The same bits as a fit asked for that many iterations outright.
    dffd_fit_options same = o;
    same.iterations = rep.iterations;
    same.more_iterations = 0;
    std::vector<double> fitted2;
    dffd_fit_report rep2;
    REQUIRE(run(S, pts, same, fitted2, rep2) == DFFD_OK);
    CHECK(rep2.iterations == rep.iterations);
    CHECK(std::memcmp(fitted.data(), fitted2.data(), sizeof(double) * fitted.size()) == 0);
    CHECK(rep2.median_final == rep.median_final);
    // Without the final figures the same iterations run (their pass measures the drop).
    dffd_fit_options quiet = o;
    quiet.final_figures = 0;
    REQUIRE(run(S, pts, quiet, fitted2, rep2) == DFFD_OK);
    CHECK(rep2.iterations == rep.iterations);
    CHECK(std::memcmp(fitted.data(), fitted2.data(), sizeof(double) * fitted.size()) == 0);
    CHECK(rep2.median_final == 0.0);
    // A schedule stays at lambda_final in the added iterations.
    dffd_fit_options sched = o;
    sched.iterations = 2;
    sched.lambda = 1.0;
    sched.lambda_final = 0.25;
    sched.more_min_drop = 0.0;  // any drop adds one
    REQUIRE(run(S, pts, sched, fitted2, rep2) == DFFD_OK);
    for (uint32_t k = 2; k < rep2.iterations; ++k) CHECK(rep2.it[k].lambda == 0.25);
    // Bad values are refused.
    dffd_fit_options bad = o;
    bad.more_min_drop = 1.0;
    CHECK(run(S, pts, bad, fitted2, rep2) == DFFD_ERR_INVALID_ARGUMENT);
    bad.more_min_drop = NAN;
    CHECK(run(S, pts, bad, fitted2, rep2) == DFFD_ERR_INVALID_ARGUMENT);
    bad = o;
    bad.more_iterations = DFFD_FIT_MAX_ITERATIONS + 1;
    CHECK(run(S, pts, bad, fitted2, rep2) == DFFD_ERR_INVALID_ARGUMENT);
    bad = o;
    bad.more_min_motion = -1e-3;
    CHECK(run(S, pts, bad, fitted2, rep2) == DFFD_ERR_INVALID_ARGUMENT);
    bad.more_min_motion = INFINITY;
    CHECK(run(S, pts, bad, fitted2, rep2) == DFFD_ERR_INVALID_ARGUMENT);
    bad.more_min_motion = NAN;
    CHECK(run(S, pts, bad, fitted2, rep2) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("more iterations by motion: the report's motion is the model's RMS movement over L, and an iteration is added while it exceeds more_min_motion") {
    Setup S;
    make_setup(S, 60, 6000);
    Rng r{63};
    const std::vector<double> pts = sample(warped(S.head, S.L, 0.08), S.head.tri, 3000, r);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    std::vector<double> f3, f4;
    dffd_fit_report r3, r4;
    // The motion of iteration k against the two outputs (k and k + 1 iterations asked for): the
    // RMS of the vertices' movement between them over the model's bounding-box diagonal.
    o.iterations = 3;
    REQUIRE(run(S, pts, o, f3, r3) == DFFD_OK);
    o.iterations = 4;
    REQUIRE(run(S, pts, o, f4, r4) == DFFD_OK);
    double sum = 0.0;
    for (size_t i = 0; i < f3.size(); ++i) sum += (f4[i] - f3[i]) * (f4[i] - f3[i]);
    const double brute = std::sqrt(sum / (double)(f3.size() / 3)) / S.L;
    MESSAGE("motion of the 4th iteration: reported " << r4.it[3].motion << ", from the outputs " << brute);
    REQUIRE(brute > 0.0);
    CHECK(std::fabs(r4.it[3].motion - brute) <= 1e-9 * brute);
    for (uint32_t k = 0; k < 3; ++k) CHECK(r4.it[k].motion == r3.it[k].motion);  // the same iterations
    // The motion's rule alone (a drop of the median no iteration reaches): each added iteration
    // follows one that moved the model by more than the threshold, a stop before the cap one
    // that did not. The threshold: between the first and the fourth iteration's motion.
    REQUIRE(r4.it[0].motion > r4.it[3].motion);
    dffd_fit_options m = o;
    m.iterations = 1;
    m.more_iterations = 6;
    m.more_min_drop = 0.99;
    m.more_min_motion = 0.5 * (r4.it[0].motion + r4.it[3].motion);
    std::vector<double> fm;
    dffd_fit_report rm;
    REQUIRE(run(S, pts, m, fm, rm) == DFFD_OK);
    MESSAGE("more_min_motion " << m.more_min_motion << ": " << rm.iterations << " iterations");
    CHECK(rm.iterations >= 2);
    CHECK(rm.iterations < 7);
    for (uint32_t k = 1; k < rm.iterations; ++k) CHECK(rm.it[k - 1].motion > m.more_min_motion);
    if (rm.iterations < 7) CHECK(!(rm.it[rm.iterations - 1].motion > m.more_min_motion));
    // 0 turns the rule off: no iteration added (the median's drop is out of reach).
    m.more_min_motion = 0.0;
    REQUIRE(run(S, pts, m, fm, rm) == DFFD_OK);
    CHECK(rm.iterations == 1);
}

namespace {

// Brute force, as the isolated filter is specified (dffd/fit.h, isolated_factor): the squared
// distance of each attractor to its k-th nearest other one, the lower median of those over the
// attractors of index 0 modulo max(1, n / 1024), and the attractors with fewer than k others
// within factor^2 times that median (squared), flagged.
std::vector<uint8_t> isolated_brute(const std::vector<double>& p, double factor, uint32_t k) {
    const uint32_t n = (uint32_t)(p.size() / 3);
    const uint32_t stride = n > 1024 ? n / 1024 : 1;
    std::vector<double> kth;
    std::vector<double> d2(n);
    for (uint32_t j = 0; j < n; j += stride) {
        uint32_t c = 0;
        for (uint32_t i = 0; i < n; ++i) {
            if (i == j) continue;
            const double dx = p[3 * i] - p[3 * j], dy = p[3 * i + 1] - p[3 * j + 1], dz = p[3 * i + 2] - p[3 * j + 2];
            d2[c++] = (dx * dx + dy * dy) + dz * dz;
        }
        std::nth_element(d2.begin(), d2.begin() + (k - 1), d2.begin() + c);
        kth.push_back(d2[k - 1]);
    }
    std::vector<double> s = kth;
    std::nth_element(s.begin(), s.begin() + (s.size() - 1) / 2, s.end());
    const double med2 = s[(s.size() - 1) / 2];
    std::vector<uint8_t> out(n, 0);
    if (!(med2 > 0.0)) return out;
    const double T2 = (factor * factor) * med2;
    for (uint32_t j = 0; j < n; ++j) {
        uint32_t within = 0;
        for (uint32_t i = 0; i < n && within < k; ++i) {
            if (i == j) continue;
            const double dx = p[3 * i] - p[3 * j], dy = p[3 * i + 1] - p[3 * j + 1], dz = p[3 * i + 2] - p[3 * j + 2];
            within += (dx * dx + dy * dy) + dz * dz <= T2;
        }
        out[j] = within < k;
    }
    return out;
}

// The core's filter on pts (f's work arrays, as a run starts): the kept attractors in their order.
std::vector<uint32_t> isolated_core(dffd_fit& f, const std::vector<double>& pts, double factor, uint32_t k,
                                    std::vector<uint32_t>* morton = nullptr) {
    dffd_fit_work* w = f.work;
    const uint32_t n = (uint32_t)(pts.size() / 3);
    dffd::fit::start_attachments(w, pts.data(), n);
    if (morton) morton->assign(w->order, w->order + n);
    const uint32_t kept = dffd::fit::drop_isolated(w, pts.data(), n, factor, k);
    return std::vector<uint32_t>(w->order, w->order + kept);
}

// Points on the head's surface, uniform in area (a scan's sampling; the fixture's sample() takes
// every triangle alike), and uniform outliers in its box, seeded.
std::vector<double> head_with_outliers(const Model& head, uint32_t surface, uint32_t outliers, uint64_t seed,
                                       uint32_t* n_surface) {
    Rng r{seed};
    const size_t nt = head.tri.size() / 3;
    std::vector<double> cum(nt + 1, 0.0);
    for (size_t t = 0; t < nt; ++t) {
        const double* a = &head.xyz[3 * (size_t)head.tri[3 * t]];
        const double* b = &head.xyz[3 * (size_t)head.tri[3 * t + 1]];
        const double* c = &head.xyz[3 * (size_t)head.tri[3 * t + 2]];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double x = e1[1] * e2[2] - e1[2] * e2[1], y = e1[2] * e2[0] - e1[0] * e2[2], z = e1[0] * e2[1] - e1[1] * e2[0];
        cum[t + 1] = cum[t] + std::sqrt(x * x + y * y + z * z);
    }
    std::vector<double> p;
    for (uint32_t j = 0; j < surface; ++j) {
        const double u0 = r.uniform() * cum[nt];
        size_t t = (size_t)(std::upper_bound(cum.begin(), cum.end(), u0) - cum.begin());
        t = t == 0 ? 0 : std::min(t - 1, nt - 1);
        double u = r.uniform(), v = r.uniform();
        if (u + v > 1) {
            u = 1 - u;
            v = 1 - v;
        }
        for (int d = 0; d < 3; ++d) {
            const double a = head.xyz[3 * (size_t)head.tri[3 * t] + d], b = head.xyz[3 * (size_t)head.tri[3 * t + 1] + d],
                         c = head.xyz[3 * (size_t)head.tri[3 * t + 2] + d];
            p.push_back(a + u * (b - a) + v * (c - a));
        }
    }
    *n_surface = (uint32_t)(p.size() / 3);
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = p[a];
    for (size_t i = 0; i < p.size(); i += 3)
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[i + a]), hi[a] = std::max(hi[a], p[i + a]);
    for (uint32_t j = 0; j < outliers; ++j)
        for (int a = 0; a < 3; ++a) p.push_back(lo[a] + (hi[a] - lo[a]) * r.uniform());
    return p;
}

}  // namespace

TEST_CASE("isolated attractors: exactly those with fewer than k others within factor x the median k-th distance (brute force)") {
    Setup S;
    make_setup(S, 30, 12000);
    struct Case {
        uint32_t surface, outliers;
        double factor;
        uint32_t k;
        uint64_t seed;
    };
    // From 2048 attractors on, the median is over every (n / 1024)-th: every second one here
    // (2600 attractors), every eighth in the last case (8800); all of them in the fourth (1300).
    const Case cases[] = {{2000, 600, 2.0, 8, 1}, {2000, 600, 1.5, 4, 2}, {2000, 600, 3.0, 16, 3},
                          {1000, 300, 1.0, 1, 4}, {2000, 600, 2.0, 32, 5}, {7000, 1800, 2.0, 8, 6}};
    for (const Case& c : cases) {
        uint32_t ns;
        const std::vector<double> p = head_with_outliers(S.head, c.surface, c.outliers, c.seed, &ns);
        const uint32_t n = (uint32_t)(p.size() / 3);
        CAPTURE(c.seed);
        CAPTURE(c.factor);
        CAPTURE(c.k);
        const std::vector<uint8_t> want = isolated_brute(p, c.factor, c.k);
        std::vector<uint32_t> morton;
        const std::vector<uint32_t> kept = isolated_core(S.f, p, c.factor, c.k, &morton);
        // The same set, and the kept ones in the Morton order of all of them.
        std::vector<uint8_t> got(n, 1);
        for (uint32_t j : kept) got[j] = 0;
        uint32_t differ = 0, dropped = 0, out_caught = 0, in_dropped = 0;
        for (uint32_t j = 0; j < n; ++j) {
            differ += got[j] != want[j];
            dropped += want[j];
            if (j >= ns) out_caught += want[j];
            else in_dropped += want[j];
        }
        CHECK(differ == 0);
        size_t q = 0;
        for (uint32_t j : morton)
            if (q < kept.size() && kept[q] == j) ++q;
        CHECK(q == kept.size());
        CHECK(kept.size() + dropped == n);
        // What it is for, at the default (factor 2, k 8): hardly any surface point goes, and with
        // 7000 on the head most outliers do (at 2000 the surface is too sparse to tell them
        // apart well: about a third).
        if (c.factor == 2.0 && c.k == 8) {
            CHECK(in_dropped < 0.01 * ns);
            CHECK(out_caught > (c.surface >= 7000 ? 0.6 : 0.2) * c.outliers);
        }
    }
}

TEST_CASE("isolated attractors: flat data, duplicates, few attractors, off; the fit leaves them out and counts them") {
    Setup S;
    make_setup(S, 30, 6000);
    Rng r{77};
    // Flat: every attractor in the plane z = 1 (one axis without extent), a few far off in x.
    std::vector<double> flat;
    for (uint32_t j = 0; j < 1500; ++j) {
        flat.push_back(r.uniform());
        flat.push_back(r.uniform());
        flat.push_back(1.0);
    }
    for (uint32_t j = 0; j < 20; ++j) {
        flat.push_back(2.0 + 3.0 * r.uniform());
        flat.push_back(r.uniform());
        flat.push_back(1.0);
    }
    {
        const std::vector<uint8_t> want = isolated_brute(flat, 2.0, 8);
        const std::vector<uint32_t> kept = isolated_core(S.f, flat, 2.0, 8);
        std::vector<uint8_t> got(flat.size() / 3, 1);
        for (uint32_t j : kept) got[j] = 0;
        CHECK(got == want);
        CHECK(kept.size() < flat.size() / 3);
    }
    // Duplicates at the median (every attractor three times): the median is 0, nothing dropped.
    std::vector<double> dup;
    for (uint32_t j = 0; j < 400; ++j) {
        const double q[3] = {r.uniform(), r.uniform(), r.uniform()};
        for (int t = 0; t < 3; ++t) dup.insert(dup.end(), q, q + 3);
    }
    CHECK(isolated_core(S.f, dup, 2.0, 2).size() == 1200);
    // All at one place; at most 4 k attractors; the filter off.
    const std::vector<double> same(3 * 500, 0.25);
    CHECK(isolated_core(S.f, same, 2.0, 8).size() == 500);
    const std::vector<double> few(flat.begin(), flat.begin() + 3 * 32);
    CHECK(isolated_core(S.f, few, 2.0, 8).size() == 32);
    CHECK(isolated_core(S.f, flat, 0.0, 8).size() == flat.size() / 3);

    // Through the fit: the report counts them, and the fit is the one without them (to rounding:
    // the kept attractors' order differs).
    uint32_t ns;
    const std::vector<double> p = head_with_outliers(S.head, 3000, 900, 9, &ns);
    const std::vector<uint8_t> iso = isolated_brute(p, 2.5, 8);  // the defaults'
    std::vector<double> kept;
    uint32_t n_iso = 0;
    for (size_t j = 0; j < iso.size(); ++j) {
        if (iso[j]) ++n_iso;
        else kept.insert(kept.end(), p.begin() + 3 * (long)j, p.begin() + 3 * (long)j + 3);
    }
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    REQUIRE(o.isolated_factor == 2.5);
    REQUIRE(o.isolated_k == 8);
    std::vector<double> a, b;
    dffd_fit_report ra, rb;
    REQUIRE(run(S, p, o, a, ra) == DFFD_OK);
    CHECK(ra.isolated == n_iso);
    CHECK(n_iso > 0);
    dffd_fit_options off = o;
    off.isolated_factor = 0.0;
    REQUIRE(run(S, kept, off, b, rb) == DFFD_OK);
    CHECK(rb.isolated == 0);
    const double diff = rms(a, b) / S.L;
    CAPTURE(diff);
    CHECK(diff < 1e-9);
    CHECK(ra.median_final == doctest::Approx(rb.median_final).epsilon(1e-9));
    // Bad options are refused.
    for (double bad : {0.5, -1.0, (double)NAN, (double)INFINITY}) {
        dffd_fit_options x = o;
        x.isolated_factor = bad;
        CHECK(run(S, p, x, a, ra) == DFFD_ERR_INVALID_ARGUMENT);
    }
    for (uint32_t bad : {0u, 33u}) {
        dffd_fit_options x = o;
        x.isolated_k = bad;
        CHECK(run(S, p, x, a, ra) == DFFD_ERR_INVALID_ARGUMENT);
    }
}
