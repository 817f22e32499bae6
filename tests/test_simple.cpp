// The host layer's one-call fit (platform/include/dffd/simple.h, dffd/fitter.hpp): the same bits
// as the core's own calls for one level and for levels, the plan of `dffd fit`, the merged
// binding and its displacements, the refusals with their messages, no allocation inside the
// core's runs, and the same bits on any number of workers.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/fitter.hpp"
#include "dffd/heap_count.h"
#include "dffd/levels.h"
#include "dffd/simple.h"
#include "fit_fixture.h"
#include "test_util.h"

using namespace fit_fixture;

namespace {

// The head, a 60-vertex control mesh and 4000 points on the head warped (seed 21).
struct Scene {
    Model head, ctrl;
    std::vector<double> pts;
    double L = 0;
    Scene() {
        head = load_head();
        ctrl = control_mesh(head, 60);
        L = diagonal(head.xyz);
        Model w = head;
        for (size_t i = 0; i < w.xyz.size(); i += 3) w.xyz[i] += 0.02 * L * std::sin(3.0 * w.xyz[i + 1] / L);
        Rng r(21);
        pts = sample(w.xyz, w.tri, 2500, r);
    }
    uint32_t n() const { return (uint32_t)(head.xyz.size() / 3); }
    uint32_t nt() const { return (uint32_t)(head.tri.size() / 3); }
    uint32_t m() const { return (uint32_t)(ctrl.xyz.size() / 3); }
    uint32_t mt() const { return (uint32_t)(ctrl.tri.size() / 3); }
    uint32_t np() const { return (uint32_t)(pts.size() / 3); }
};

const Scene& scene() {
    static const Scene s;
    return s;
}

dffd_fit_data data_of(const Scene& s) { return fit_data(s.pts); }

}  // namespace

TEST_CASE("simple: one level is the core's freeze and fit, bit for bit") {
    const Scene& s = scene();
    dffd_simple_options o;
    dffd_simple_options_default(&o);
    o.n_levels = 1;
    o.threads = 1;
    o.lambda_auto = 0;
    o.fit.lambda = 0.5;
    o.fit.kernel = DFFD_FIT_KERNEL_EXP;
    o.n_iterations = 1;
    o.iterations[0] = 4;
    const dffd_fit_data d = data_of(s);
    std::vector<double> out(3 * (size_t)s.n(), -7.0);
    dffd_error e;
    REQUIRE(dffd_fit_simple(s.head.xyz.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(),
                            s.ctrl.tri.data(), s.mt(), &d, &o, out.data(), &e) == DFFD_OK);
    Setup S;
    make_setup(S, 60, s.np());
    dffd_fit_options fo = o.fit;
    fo.iterations = 4;
    std::vector<double> ref;
    dffd_fit_report rep;
    REQUIRE(run(S, s.pts, fo, ref, rep) == DFFD_OK);
    CHECK(std::memcmp(out.data(), ref.data(), sizeof(double) * out.size()) == 0);
}

TEST_CASE("simple: the defaults are dffd fit's plan, and the levels' run bit for bit") {
    const Scene& s = scene();
    dffd_simple_info plan;
    REQUIRE(dffd_simple_plan(s.n(), s.m(), s.mt(), nullptr, &plan, nullptr) == DFFD_OK);
    uint32_t controls[DFFD_LEVELS_MAX] = {s.m()}, its[DFFD_LEVELS_MAX] = {3, 3, 3, 3}, refine = 0;
    const uint32_t L = dffd_levels_default(s.n(), s.m(), controls, its, &refine);
    REQUIRE(L == 2);
    CHECK(plan.n_levels == 2);
    CHECK(plan.controls[0] == 60);
    CHECK(plan.controls[1] == 240);
    CHECK(plan.iterations[0] == its[0]);
    CHECK(plan.iterations[1] == its[1]);

    dffd::Fitter f;
    f.options().threads = 1;
    REQUIRE(f.run(s.head.xyz.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                  s.mt(), data_of(s)) == DFFD_OK);
    CHECK(f.info()->lambda == dffd_fit_lambda_default(s.np()));
    CHECK(f.report()->n_levels == 2);

    // The core's levels with the same plan.
    dffd_levels_limits ll{};
    ll.max_vertices = s.n();
    ll.max_triangles = s.nt();
    ll.n_levels = 2;
    ll.controls[0] = 60;
    ll.controls[1] = 240;
    ll.max_observations = s.np();
    ll.max_workers = 1;
    ll.refine = DFFD_LEVELS_SUBDIVIDE;
    test_util::ArenaBuffer mem(dffd_levels_size(&ll));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_levels lv;
    REQUIRE(dffd_levels_init(&lv, &a, &ll) == DFFD_OK);
    dffd_fit_options fo;
    dffd_fit_options_default(&fo);
    fo.lambda = dffd_fit_lambda_default(s.np());
    fo.more_iterations = DFFD_LEVELS_MORE_ITERATIONS;  // dffd fit's, with its default iterations
    std::vector<double> ref(3 * (size_t)s.n());
    dffd_levels_report rep;
    const dffd_fit_data d = data_of(s);
    REQUIRE(dffd_levels_run(&lv, s.head.xyz.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(),
                            s.ctrl.tri.data(), s.mt(), &d, &fo, its, nullptr, ref.data(), &rep, nullptr) == DFFD_OK);
    uint32_t nv = 0;
    const double* v = f.vertices(&nv);
    REQUIRE(nv == s.n());
    CHECK(std::memcmp(v, ref.data(), sizeof(double) * ref.size()) == 0);

    // The merged binding deforms the displacements into the fit.
    uint32_t nc = 0;
    const double* dP = f.displacements(&nc);
    const dffd_binding* b = f.binding();
    REQUIRE(b);
    CHECK(b->n_levels == 2);
    CHECK(nc == b->n_controls);
    std::vector<double> again(ref.size());
    REQUIRE(dffd_deform(b, dP, again.data()) == DFFD_OK);
    double worst = 0;
    for (size_t i = 0; i < again.size(); ++i) worst = std::fmax(worst, std::fabs(again[i] - v[i]));
    CHECK(worst < 1e-12 * s.L);
}

TEST_CASE("simple: the plan's refusals") {
    dffd_simple_options o;
    dffd_simple_options_default(&o);
    dffd_simple_info plan;
    dffd_error e;
    // No control triangles: one level, whatever the default.
    REQUIRE(dffd_simple_plan(1487, 60, 0, &o, &plan, &e) == DFFD_OK);
    CHECK(plan.n_levels == 1);
    // A dense control mesh: one level of 3 iterations.
    REQUIRE(dffd_simple_plan(1487, 300, 500, &o, &plan, &e) == DFFD_OK);
    CHECK(plan.n_levels == 1);
    CHECK(plan.iterations[0] == 3);
    o.n_levels = 4;  // 60, 240, 960, 3840: the last is over 1024
    CHECK(dffd_simple_plan(1487, 60, 100, &o, &plan, &e) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(plan.stage == DFFD_SIMPLE_STAGE_INPUT);
    CHECK(e.item == DFFD_ITEM_VALUE);
    CHECK(e.index == 4);
    CHECK(plan.controls[3] == 3840);
    o.n_levels = 2;
    o.n_iterations = 3;
    CHECK(dffd_simple_plan(1487, 60, 100, &o, &plan, &e) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(std::string(e.message).find("n_iterations") != std::string::npos);
    o.n_iterations = 1;
    o.iterations[0] = 65;
    CHECK(dffd_simple_plan(1487, 60, 100, &o, &plan, &e) == DFFD_ERR_INVALID_ARGUMENT);
    o.iterations[0] = 2;
    CHECK(dffd_simple_plan(1487, 60, 0, &o, &plan, &e) == DFFD_ERR_INVALID_ARGUMENT);  // two levels, no triangles
    CHECK(std::string(e.message).find("no triangles") != std::string::npos);
    o.n_levels = 9;
    CHECK(dffd_simple_plan(1487, 60, 100, &o, &plan, &e) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("simple: refusals name the problem and leave the output alone") {
    const Scene& s = scene();
    dffd_fit_data d = data_of(s);
    std::vector<double> out(3 * (size_t)s.n(), -7.0);
    dffd_error e;
    auto call = [&](const double* model, uint32_t n, const dffd_fit_data* data, const dffd_simple_options* o) {
        return dffd_fit_simple(model, n, s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                               s.mt(), data, o, out.data(), &e);
    };
    CHECK(call(s.head.xyz.data(), s.n(), nullptr, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(call(nullptr, s.n(), &d, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    std::vector<double> pts = s.pts;
    pts[3 * 17 + 1] = NAN;
    dffd_fit_data dn = fit_data(pts);
    CHECK(call(s.head.xyz.data(), s.n(), &dn, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(e.item == DFFD_ITEM_POINT);
    CHECK(e.index == 17);
    CHECK(std::string(e.message).find("observed point") != std::string::npos);
    std::vector<double> flat(s.head.xyz.size(), 1.5);
    CHECK(call(flat.data(), s.n(), &d, nullptr) == DFFD_ERR_DEGENERATE);
    CHECK(std::string(e.message).find("same place") != std::string::npos);
    dffd_fit_data none;
    dffd_fit_data_default(&none);
    CHECK(call(s.head.xyz.data(), s.n(), &none, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_simple_options o;
    dffd_simple_options_default(&o);
    o.lambda_auto = 0;
    o.fit.lambda = -1;
    CHECK(call(s.head.xyz.data(), s.n(), &d, &o) == DFFD_ERR_INVALID_ARGUMENT);
    // A face index out of range: the core refuses it at the freeze.
    std::vector<uint32_t> tri = s.head.tri;
    tri[7] = 99999;
    CHECK(dffd_fit_simple(s.head.xyz.data(), s.n(), tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                          s.mt(), &d, nullptr, out.data(), &e) != DFFD_OK);
    CHECK(e.status != DFFD_OK);
    for (double v : out) REQUIRE(v == -7.0);

    // The handle: its stage and no results after a failure.
    dffd_simple* h = dffd_simple_create();
    REQUIRE(h);
    CHECK(dffd_simple_run(h, flat.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                          s.mt(), &d, nullptr, &e) == DFFD_ERR_DEGENERATE);
    CHECK(dffd_simple_get_info(h)->stage == DFFD_SIMPLE_STAGE_INPUT);
    uint32_t nv = 5;
    CHECK(dffd_simple_vertices(h, &nv) == nullptr);
    CHECK(nv == 0);
    CHECK(dffd_simple_binding(h) == nullptr);
    dffd_simple_destroy(h);
    dffd_simple_destroy(nullptr);
}

TEST_CASE("simple: a reused binding, and one for another model refused") {
    const Scene& s = scene();
    Setup S;
    make_setup(S, 60, s.np());
    dffd_simple_options o;
    dffd_simple_options_default(&o);
    o.threads = 1;
    o.binding = &S.b;
    dffd::Fitter f;
    f.options() = o;
    REQUIRE(f.run(S.head.xyz.data(), s.n(), S.head.tri.data(), s.nt(), S.ctrl.xyz.data(), s.m(), S.ctrl.tri.data(),
                  s.mt(), data_of(s)) == DFFD_OK);
    CHECK(f.binding() == &S.b);
    CHECK(f.report()->n_levels == 1);
    // Frozen without the fit freezing again: the same bits as a fresh freeze of one level.
    dffd::Fitter g;
    g.options().threads = 1;
    g.options().n_levels = 1;
    REQUIRE(g.run(S.head.xyz.data(), s.n(), S.head.tri.data(), s.nt(), S.ctrl.xyz.data(), s.m(), S.ctrl.tri.data(),
                  s.mt(), data_of(s)) == DFFD_OK);
    CHECK(std::memcmp(f.vertices(), g.vertices(), sizeof(double) * 3 * s.n()) == 0);
    std::vector<double> moved = S.head.xyz;
    moved[0] += 1e-3;
    CHECK(f.run(moved.data(), s.n(), S.head.tri.data(), s.nt(), S.ctrl.xyz.data(), s.m(), S.ctrl.tri.data(), s.mt(),
                data_of(s)) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(f.message().find("another model") != std::string::npos);
    f.options().n_levels = 2;
    CHECK(f.run(S.head.xyz.data(), s.n(), S.head.tri.data(), s.nt(), S.ctrl.xyz.data(), s.m(), S.ctrl.tri.data(),
                s.mt(), data_of(s)) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("simple: no allocation inside the core's runs; the same bits on 1 and 2 workers") {
    const Scene& s = scene();
    struct Count {
        uint64_t at = 0, inside = 0;
        int runs = 0;
    } c;
    dffd::Fitter f;
    f.options().threads = 1;
    f.options().hook = [](void* user, uint32_t, int after) {
        Count* k = static_cast<Count*>(user);
        if (!after) k->at = dffd_platform_heap_allocations();
        else {
            k->inside += dffd_platform_heap_allocations() - k->at;
            ++k->runs;
        }
    };
    f.options().hook_user = &c;
    REQUIRE(f.run(s.head.xyz.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                  s.mt(), data_of(s)) == DFFD_OK);
    CHECK(c.runs == 1);
    CHECK(c.inside == 0);
    std::vector<double> one(f.vertices(), f.vertices() + 3 * s.n());
    f.options().threads = 2;
    REQUIRE(f.run(s.head.xyz.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                  s.mt(), data_of(s)) == DFFD_OK);
    CHECK(f.info()->workers == 2);
    CHECK(std::memcmp(one.data(), f.vertices(), sizeof(double) * one.size()) == 0);
    // A moved-from Fitter says so instead of crashing.
    dffd::Fitter g(std::move(f));
    CHECK(g.vertices() != nullptr);
    CHECK(f.run(s.head.xyz.data(), s.n(), s.head.tri.data(), s.nt(), s.ctrl.xyz.data(), s.m(), s.ctrl.tri.data(),
                s.mt(), data_of(s)) == DFFD_ERR_CAPACITY);
}
