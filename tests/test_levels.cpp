// Coarse-to-fine fits (dffd/levels.h): one level is the plain fit bit for bit; each level is the
// fit of its own binding frozen to the shape before it; the final model is the rest plus every
// level's deformation; the size query is exact and the run allocates nothing.
#include <doctest/doctest.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/heap_count.h"
#include "dffd/levels.h"
#include "dffd/problem.h"
#include "fit_fixture.h"
#include "test_util.h"

using namespace fit_fixture;
using test_util::Rng;

namespace {

std::vector<double> warped(const Model& m, double L, double amp) {
    std::vector<double> out = m.xyz;
    for (size_t i = 0; i < out.size(); i += 3) {
        out[i] += amp * L * std::sin(4.0 * m.xyz[i + 1] / L + 0.3);
        out[i + 2] += amp * L * 0.5 * std::cos(3.0 * m.xyz[i] / L);
    }
    return out;
}

struct Levels {
    test_util::ArenaBuffer mem;
    dffd_levels lv;
    dffd_levels_limits l{};
};

void make_levels(Levels& L, std::initializer_list<uint32_t> controls, uint32_t n_obs) {
    L.l.max_vertices = 1487;
    L.l.max_triangles = 2918;
    L.l.n_levels = (uint32_t)controls.size();
    uint32_t k = 0;
    for (uint32_t c : controls) L.l.controls[k++] = c;
    L.l.max_observations = n_obs;
    L.l.max_workers = 1;
    const size_t bytes = dffd_levels_size(&L.l);
    REQUIRE(bytes > 0);
    L.mem.assign(bytes, 0);
    dffd_arena a;
    dffd_arena_init(&a, L.mem.data(), L.mem.size());
    REQUIRE(dffd_levels_init(&L.lv, &a, &L.l) == DFFD_OK);
    CHECK(a.high_water == bytes);  // the size query is exact
}

}  // namespace

TEST_CASE("levels: one level with the caller's control mesh is the plain fit, bit for bit") {
    const Model head = load_head();
    const Model ctrl = control_mesh(head, 60);
    const double L = diagonal(head.xyz);
    Rng r{7};
    const std::vector<double> pts = sample(warped(head, L, 0.02), head.tri, 6000, r);
    const uint32_t n = (uint32_t)(pts.size() / 3), m = (uint32_t)(ctrl.xyz.size() / 3),
                   nct = (uint32_t)(ctrl.tri.size() / 3);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_ROBUST;
    dffd_fit_data d = fit_data(pts);
    // The plain fit in one problem.
    dffd_problem_limits pl{};
    pl.max_vertices = 1487;
    pl.max_triangles = 2918;
    pl.max_controls = m;
    pl.max_control_triangles = 2918;
    pl.max_observations = n;
    pl.max_workers = 1;
    test_util::ArenaBuffer pmem(dffd_problem_size(&pl));
    dffd_arena a;
    dffd_arena_init(&a, pmem.data(), pmem.size());
    dffd_problem p;
    REQUIRE(dffd_problem_init(&p, &a, &pl) == DFFD_OK);
    REQUIRE(dffd_freeze(&p.binding, &p.sibson, head.xyz.data(), 1487, head.tri.data(), 2918, ctrl.xyz.data(), m, nullptr,
                        nullptr) == DFFD_OK);
    std::vector<double> dP(3 * (size_t)p.binding.n_controls), plain(3 * 1487);
    dffd_fit_report rep;
    REQUIRE(dffd_fit_run(&p.fit, &p.binding, ctrl.tri.data(), nct, &d, &o, dP.data(), plain.data(), &rep) == DFFD_OK);
    // The same through the levels.
    Levels lv;
    make_levels(lv, {m}, n);
    std::vector<double> out(3 * 1487);
    dffd_levels_report lrep;
    REQUIRE(dffd_levels_run(&lv.lv, head.xyz.data(), 1487, head.tri.data(), 2918, ctrl.xyz.data(), m, ctrl.tri.data(),
                            nct, &d, &o, nullptr, nullptr, out.data(), &lrep, nullptr) == DFFD_OK);
    CHECK(std::memcmp(out.data(), plain.data(), sizeof(double) * out.size()) == 0);
    CHECK(std::memcmp(dffd_levels_displacements(&lv.lv, 0), dP.data(), sizeof(double) * dP.size()) == 0);
    CHECK(lrep.level[0].rms_final == rep.rms_final);
    CHECK(dffd_levels_binding(&lv.lv, 1) == nullptr);
}

TEST_CASE("levels: each level frozen to the shape before it; the model is the rest plus every level's deformation") {
    const Model head = load_head();
    const double L = diagonal(head.xyz);
    Rng r{9};
    const std::vector<double> truth = warped(head, L, 0.03);
    std::vector<double> pts = sample(truth, head.tri, 8000, r);
    for (int k = 0; k < 800; ++k)
        for (int a = 0; a < 3; ++a) pts.push_back((r.uniform() - 0.5) * L);
    const uint32_t n = (uint32_t)(pts.size() / 3);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_ROBUST;
    o.iterations = 2;
    dffd_fit_data d = fit_data(pts);
    Levels lv;
    make_levels(lv, {30, 60, 240}, n);
    std::vector<double> out(3 * 1487);
    dffd_levels_report rep;
    const long h0 = (long)dffd_platform_heap_allocations();
    REQUIRE(dffd_levels_run(&lv.lv, head.xyz.data(), 1487, head.tri.data(), 2918, nullptr, 0, nullptr, 0, &d, &o, nullptr,
                            nullptr, out.data(), &rep, nullptr) == DFFD_OK);
    CHECK((long)dffd_platform_heap_allocations() == h0);  // nothing allocated in the run
    REQUIRE(rep.n_levels == 3);
    CHECK(rep.controls[0] == 30);
    CHECK(rep.controls[2] == 240);
    // Level l's binding rests on the shape level l-1 fitted, which its binding and displacements
    // give again (to rounding: the fit's vertices come from its normalised state); the model is
    // the rest plus every level's deformation.
    CHECK(std::memcmp(dffd_levels_binding(&lv.lv, 0)->rest, head.xyz.data(), sizeof(double) * head.xyz.size()) == 0);
    std::vector<double> next(3 * 1487), sum(3 * 1487, 0.0);
    double worst_rest = 0, worst_sum = 0;
    for (uint32_t k = 0; k < 3; ++k) {
        const dffd_binding* b = dffd_levels_binding(&lv.lv, k);
        REQUIRE(b != nullptr);
        REQUIRE(dffd_deform(b, dffd_levels_displacements(&lv.lv, k), next.data()) == DFFD_OK);
        const double* following = k < 2 ? dffd_levels_binding(&lv.lv, k + 1)->rest : out.data();
        for (size_t i = 0; i < sum.size(); ++i) {
            worst_rest = std::fmax(worst_rest, std::fabs(next[i] - following[i]));
            sum[i] += next[i] - b->rest[i];
        }
    }
    for (size_t i = 0; i < sum.size(); ++i) worst_sum = std::fmax(worst_sum, std::fabs(head.xyz[i] + sum[i] - out[i]));
    CAPTURE(worst_rest);
    CAPTURE(worst_sum);
    CHECK(worst_rest <= 1e-13 * L);
    CHECK(worst_sum <= 1e-13 * L);
    // Finer levels fit better here (a smooth warp the coarse mesh cannot follow).
    const double e0 = rms(head.xyz, truth) / L, e1 = rms(out, truth) / L;
    MESSAGE("vertex RMS / L: start " << e0 << ", after levels 30/60/240 " << e1 << "; level RMS distances "
                                     << rep.level[0].rms_final << ", " << rep.level[1].rms_final << ", "
                                     << rep.level[2].rms_final);
    CHECK(e1 < 0.5 * e0);
}

TEST_CASE("levels: bad limits, a caller's control mesh too large, one byte too few") {
    dffd_levels_limits l{};
    l.max_vertices = 1487;
    l.max_triangles = 2918;
    l.n_levels = 0;
    l.max_observations = 10;
    CHECK(dffd_levels_size(&l) == 0);
    l.n_levels = DFFD_LEVELS_MAX + 1;
    CHECK(dffd_levels_size(&l) == 0);
    l.n_levels = 2;
    l.controls[0] = 30;
    l.controls[1] = 3;  // too few
    CHECK(dffd_levels_size(&l) == 0);
    l.controls[1] = 60;
    const size_t bytes = dffd_levels_size(&l);
    REQUIRE(bytes > 0);
    test_util::ArenaBuffer mem(bytes - 1);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_levels lv;
    CHECK(dffd_levels_init(&lv, &a, &l) == DFFD_ERR_CAPACITY);
    CHECK(lv.work == nullptr);
    const Model head = load_head();
    const Model ctrl = control_mesh(head, 60);
    test_util::ArenaBuffer ok(bytes);
    dffd_arena_init(&a, ok.data(), ok.size());
    REQUIRE(dffd_levels_init(&lv, &a, &l) == DFFD_OK);
    const std::vector<double> pts(30, 1.0);
    dffd_fit_data d = fit_data(pts);
    std::vector<double> out(3 * 1487);
    dffd_levels_report rep;
    CHECK(dffd_levels_run(&lv, head.xyz.data(), 1487, head.tri.data(), 2918, ctrl.xyz.data(),
                          (uint32_t)(ctrl.xyz.size() / 3), ctrl.tri.data(), (uint32_t)(ctrl.tri.size() / 3), &d, nullptr,
                          nullptr, nullptr, out.data(), &rep, nullptr) == DFFD_ERR_CAPACITY);  // 60 controls for a level of 30
    dffd_levels never{};
    CHECK(dffd_levels_run(&never, head.xyz.data(), 1487, head.tri.data(), 2918, nullptr, 0, nullptr, 0, &d, nullptr,
                          nullptr, nullptr, out.data(), &rep, nullptr) == DFFD_ERR_STATE);
}

TEST_CASE("levels: subdivision refines the fitted control mesh: V + E points, 4 T triangles, midpoints of the moved edges") {
    const Model head = load_head();
    const Model ctrl = control_mesh(head, 60);
    const double L = diagonal(head.xyz);
    Rng r{13};
    const std::vector<double> pts = sample(warped(head, L, 0.02), head.tri, 6000, r);
    const uint32_t m = (uint32_t)(ctrl.xyz.size() / 3), nct = (uint32_t)(ctrl.tri.size() / 3);
    uint32_t controls[DFFD_LEVELS_MAX], its[DFFD_LEVELS_MAX], refine = 99;
    REQUIRE(dffd_levels_default(1487, m, controls, its, &refine) == 2);
    CHECK(refine == DFFD_LEVELS_SUBDIVIDE);
    CHECK(controls[1] == 4 * m);
    CHECK(its[0] == 3);
    CHECK(its[1] == 1);
    CHECK(dffd_levels_default(1487, 100, controls, its, &refine) == 1);  // 400 > 1487 / 6
    Levels lv;
    lv.l.refine = DFFD_LEVELS_SUBDIVIDE;
    make_levels(lv, {m, 4 * m}, (uint32_t)(pts.size() / 3));
    const dffd_fit_data d = fit_data(pts);
    std::vector<double> out(3 * 1487);
    dffd_levels_report rep;
    REQUIRE(dffd_levels_run(&lv.lv, head.xyz.data(), 1487, head.tri.data(), 2918, ctrl.xyz.data(), m, ctrl.tri.data(),
                            nct, &d, nullptr, its, nullptr, out.data(), &rep, nullptr) == DFFD_OK);
    // Edges of the control mesh, counted by brute force.
    std::vector<std::pair<uint32_t, uint32_t>> edges;
    for (uint32_t t = 0; t < nct; ++t)
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = ctrl.tri[3 * t + e], b = ctrl.tri[3 * t + (e + 1) % 3];
            edges.push_back({std::min(a, b), std::max(a, b)});
        }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    CHECK(rep.controls[1] == m + edges.size());
    uint32_t nt1 = 0;
    const uint32_t* t1 = dffd_levels_control_triangles(&lv.lv, 1, &nt1);
    REQUIRE(t1 != nullptr);
    CHECK(nt1 == 4 * nct);
    // The new points are the midpoints of level 0's control edges moved by its fit.
    const dffd_binding* b0 = dffd_levels_binding(&lv.lv, 0);
    const dffd_binding* b1 = dffd_levels_binding(&lv.lv, 1);
    const double* d0 = dffd_levels_displacements(&lv.lv, 0);
    double worst = 0;
    std::vector<bool> seen(rep.controls[1], false);
    for (uint32_t i = 0; i < m; ++i)
        for (int a = 0; a < 3; ++a)
            worst = std::max(worst, std::fabs(b1->control_rest[3 * i + a] - (b0->control_rest[3 * i + a] + d0[3 * i + a])));
    for (const auto& e : edges) {
        // Its midpoint is one of the new points (found by brute force).
        double best = INFINITY;
        uint32_t at = 0;
        for (uint32_t j = m; j < rep.controls[1]; ++j) {
            double dd = 0;
            for (int a = 0; a < 3; ++a) {
                const double mid = 0.5 * ((b0->control_rest[3 * e.first + a] + d0[3 * e.first + a]) +
                                          (b0->control_rest[3 * e.second + a] + d0[3 * e.second + a]));
                dd += (b1->control_rest[3 * j + a] - mid) * (b1->control_rest[3 * j + a] - mid);
            }
            if (dd < best) best = dd, at = j;
        }
        worst = std::max(worst, std::sqrt(best));
        CHECK_FALSE(seen[at]);
        seen[at] = true;
    }
    CHECK(worst <= 1e-12 * L);
    for (uint32_t t = 0; t < nt1; ++t)
        for (int v = 0; v < 3; ++v) CHECK(t1[3 * t + v] < rep.controls[1]);
}

TEST_CASE("levels: the merged binding deforms to the fit, saves as version 2, loads back the same bytes, does not fit") {
    const Model head = load_head();
    const Model ctrl = control_mesh(head, 60);
    const double L = diagonal(head.xyz);
    Rng r{17};
    const std::vector<double> pts = sample(warped(head, L, 0.02), head.tri, 6000, r);
    const uint32_t m = (uint32_t)(ctrl.xyz.size() / 3), nct = (uint32_t)(ctrl.tri.size() / 3);
    Levels lv;
    lv.l.refine = DFFD_LEVELS_SUBDIVIDE;
    make_levels(lv, {m, 4 * m}, (uint32_t)(pts.size() / 3));
    const dffd_fit_data d = fit_data(pts);
    const uint32_t its[2] = {2, 1};
    std::vector<double> out(3 * 1487);
    dffd_levels_report rep;
    REQUIRE(dffd_levels_run(&lv.lv, head.xyz.data(), 1487, head.tri.data(), 2918, ctrl.xyz.data(), m, ctrl.tri.data(),
                            nct, &d, nullptr, its, nullptr, out.data(), &rep, nullptr) == DFFD_OK);
    dffd_binding_limits bl;
    REQUIRE(dffd_levels_merged_limits(&lv.lv, &bl) == DFFD_OK);
    CHECK(bl.max_controls == rep.controls[0] + rep.controls[1] + 16);
    test_util::ArenaBuffer mem(dffd_binding_size(&bl) * 2 + 64);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_binding merged, loaded;
    REQUIRE(dffd_binding_init(&merged, &a, &bl) == DFFD_OK);
    REQUIRE(dffd_binding_init(&loaded, &a, &bl) == DFFD_OK);
    REQUIRE(dffd_levels_merge(&lv.lv, &merged) == DFFD_OK);
    CHECK(merged.n_levels == 2);
    CHECK(merged.level_controls[0] == rep.controls[0] + 8);
    std::vector<double> dP(3 * (size_t)merged.n_controls), again(3 * 1487);
    REQUIRE(dffd_levels_merged_displacements(&lv.lv, dP.data(), merged.n_controls) == DFFD_OK);
    REQUIRE(dffd_deform(&merged, dP.data(), again.data()) == DFFD_OK);
    double worst = 0;
    for (size_t i = 0; i < again.size(); ++i) worst = std::max(worst, std::fabs(again[i] - out[i]));
    CAPTURE(worst);
    CHECK(worst <= 1e-13 * L);
    // Saved: version 2 with its level table; loaded back: the same bytes saved again.
    std::vector<unsigned char> bytes(dffd_binding_serialized_size(&merged)), bytes2(bytes.size());
    size_t w1 = 0, w2 = 0;
    REQUIRE(dffd_binding_save(&merged, bytes.data(), bytes.size(), &w1) == DFFD_OK);
    CHECK(bytes[8] == 2);
    dffd_error err;
    REQUIRE(dffd_binding_load(&loaded, bytes.data(), w1, &err) == DFFD_OK);
    CHECK(loaded.n_levels == 2);
    REQUIRE(dffd_binding_save(&loaded, bytes2.data(), bytes2.size(), &w2) == DFFD_OK);
    CHECK(w1 == w2);
    CHECK(std::memcmp(bytes.data(), bytes2.data(), w1) == 0);
    // A level table that does not add up is refused (the checksum recomputed, so the content
    // check is reached).
    std::vector<unsigned char> bad(bytes.begin(), bytes.begin() + (long)w1);
    bad[48] ^= 1;  // level 0's control count
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i + 8 < bad.size(); ++i) h = (h ^ bad[i]) * 1099511628211ull;
    for (int i = 0; i < 8; ++i) bad[bad.size() - 8 + i] = (unsigned char)(h >> (8 * i));
    CHECK(dffd_binding_load(&loaded, bad.data(), bad.size(), &err) == DFFD_ERR_CORRUPT);
    CHECK(std::string(err.message) == "inconsistent counts in the header");
    // A merged binding does not fit.
    dffd_fit_limits fl{1487, 2918, merged.n_controls, 2918, (uint32_t)(pts.size() / 3), 0, 0, 1, 0, 0};
    test_util::ArenaBuffer fmem(dffd_fit_size(&fl));
    dffd_arena_init(&a, fmem.data(), fmem.size());
    dffd_fit f;
    REQUIRE(dffd_fit_init(&f, &a, &fl) == DFFD_OK);
    dffd_fit_report frep;
    std::vector<double> disp(3 * (size_t)merged.n_controls);
    CHECK(dffd_fit_run(&f, &merged, ctrl.tri.data(), nct, &d, nullptr, disp.data(), again.data(), &frep) ==
          DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("levels: a level before another has no final pass of its own, and its final figures are exact") {
    // Level 0's final figures come from level 1's first attachment (the same model): they must be
    // the distances of the data to level 0's model, recomputed here by brute force from its
    // binding and displacements; the vertices must not depend on whether the last pass is run.
    const Model head = load_head();
    const double L = diagonal(head.xyz);
    Rng r{17};
    std::vector<double> pts = sample(warped(head, L, 0.03), head.tri, 1500, r);
    for (int k = 0; k < 150; ++k)
        for (int a = 0; a < 3; ++a) pts.push_back((r.uniform() - 0.5) * L);
    const uint32_t n = (uint32_t)(pts.size() / 3);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.iterations = 2;
    o.isolated_factor = 0;  // the figures over every attractor
    dffd_fit_data d = fit_data(pts);
    Levels lv;
    make_levels(lv, {30, 120}, n);
    std::vector<double> out(3 * 1487), out2(3 * 1487);
    dffd_levels_report rep, rep2;
    REQUIRE(dffd_levels_run(&lv.lv, head.xyz.data(), 1487, head.tri.data(), 2918, nullptr, 0, nullptr, 0, &d, &o, nullptr,
                            nullptr, out.data(), &rep, nullptr) == DFFD_OK);
    std::vector<double> shape0(3 * 1487);
    REQUIRE(dffd_deform(dffd_levels_binding(&lv.lv, 0), dffd_levels_displacements(&lv.lv, 0), shape0.data()) == DFFD_OK);
    std::vector<double> dist(n);
    double sum2 = 0, sum = 0, mx = 0;
    for (uint32_t j = 0; j < n; ++j) {
        uint32_t t;
        dist[j] = std::sqrt(closest_brute(shape0, head.tri, nullptr, &pts[3 * (size_t)j], &t));
        sum += dist[j];
        sum2 += dist[j] * dist[j];
        mx = std::fmax(mx, dist[j]);
    }
    const dffd_fit_report& r0 = rep.level[0];
    CAPTURE(r0.median_final);
    CHECK(r0.final_attach_seconds == 0.0);
    CHECK(r0.median_final == doctest::Approx(lower_kth(dist, (n - 1) / 2)).epsilon(1e-9));
    CHECK(r0.rms_final == doctest::Approx(std::sqrt(sum2 / n)).epsilon(1e-9));
    CHECK(r0.mean_final == doctest::Approx(sum / n).epsilon(1e-9));
    CHECK(r0.max_final == doctest::Approx(mx).epsilon(1e-9));
    CHECK(r0.p95_final == doctest::Approx(lower_kth(dist, (size_t)((uint64_t)(n - 1) * 95 / 100))).epsilon(1e-9));
    CHECK(r0.median_final > 0.0);
    // Without the last level's final pass: the same vertices, bit for bit, and no figures.
    o.final_figures = 0;
    REQUIRE(dffd_levels_run(&lv.lv, head.xyz.data(), 1487, head.tri.data(), 2918, nullptr, 0, nullptr, 0, &d, &o, nullptr,
                            nullptr, out2.data(), &rep2, nullptr) == DFFD_OK);
    CHECK(std::memcmp(out.data(), out2.data(), sizeof(double) * out.size()) == 0);
    CHECK(rep2.level[1].median_final == 0.0);
    CHECK(rep2.level[0].median_final == rep.level[0].median_final);  // level 0's still from level 1's start
}
