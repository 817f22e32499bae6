// The one init check (src/object.h): every call on an object that no init succeeded on, a zeroed
// one or one a failed init left behind, returns DFFD_ERR_STATE, for every module.
#include <doctest/doctest.h>

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "dffd/align.h"
#include "dffd/closest.h"
#include "dffd/delaunay.h"
#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/levels.h"
#include "dffd/patches.h"
#include "dffd/problem.h"
#include "dffd/sibson.h"
#include "dffd/simplify.h"
#include "test_util.h"

namespace {

// Zeroed objects of every module, and well-formed arguments for their calls: a tetrahedron with
// a point inside, as a point set, a mesh and a model.
struct Objects {
    dffd_delaunay dt;
    dffd_sibson sibson;
    dffd_binding binding;
    dffd_closest closest;
    dffd_simplify simplify;
    dffd_icp icp;
    dffd_patches patches;
    dffd_fit fit;
    dffd_levels levels;
    Objects() {
        std::memset(&dt, 0, sizeof dt);
        std::memset(&sibson, 0, sizeof sibson);
        std::memset(&binding, 0, sizeof binding);
        std::memset(&closest, 0, sizeof closest);
        std::memset(&simplify, 0, sizeof simplify);
        std::memset(&icp, 0, sizeof icp);
        std::memset(&patches, 0, sizeof patches);
        std::memset(&fit, 0, sizeof fit);
        std::memset(&levels, 0, sizeof levels);
    }
};

const double kXyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.2, 0.2, 0.2};
const uint32_t kTri[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
const double kQ[3] = {0.1, 0.1, 0.1};

struct Call {
    const char* name;
    std::function<dffd_status(Objects&)> call;
};

std::vector<Call> calls() {
    static uint32_t idx[8];
    static double w[8], dP[3 * 16], out[3 * 16];
    static unsigned char bytes[256];
    static dffd_closest_hit hits[2];
    return {
        {"dffd_delaunay_build", [](Objects& o) { return dffd_delaunay_build(&o.dt, kXyz, 5); }},
        {"dffd_sibson_build", [](Objects& o) { return dffd_sibson_build(&o.sibson, kXyz, 5); }},
        {"dffd_sibson_query",
         [](Objects& o) {
             uint32_t count = 0;
             double volume = 0;
             return dffd_sibson_query(&o.sibson, kQ, idx, w, 8, &count, &volume);
         }},
        {"dffd_sibson_use_sphere_cache", [](Objects& o) { return dffd_sibson_use_sphere_cache(&o.sibson, 0); }},
        {"dffd_freeze", [](Objects& o) {
             return dffd_freeze(&o.binding, &o.sibson, kXyz, 5, kTri, 4, kXyz, 4, nullptr, nullptr);
         }},
        {"dffd_deform", [](Objects& o) { return dffd_deform(&o.binding, dP, out); }},
        {"dffd_deform_point", [](Objects& o) { return dffd_deform_point(&o.sibson, dP, kQ, out); }},
        {"dffd_binding_save",
         [](Objects& o) {
             size_t written = 0;
             return dffd_binding_save(&o.binding, bytes, sizeof bytes, &written);
         }},
        {"dffd_binding_load", [](Objects& o) { return dffd_binding_load(&o.binding, bytes, sizeof bytes, nullptr); }},
        {"dffd_closest_build", [](Objects& o) { return dffd_closest_build(&o.closest, kXyz, 5, kTri, 4); }},
        {"dffd_closest_build_parallel",
         [](Objects& o) { return dffd_closest_build_parallel(&o.closest, kXyz, 5, kTri, 4, nullptr, 1); }},
        {"dffd_closest_refit", [](Objects& o) { return dffd_closest_refit(&o.closest, kXyz, 5, kTri, 4); }},
        {"dffd_closest_refit_parallel",
         [](Objects& o) { return dffd_closest_refit_parallel(&o.closest, kXyz, 5, kTri, 4, nullptr, 1); }},
        {"dffd_closest_query",
         [](Objects& o) { return dffd_closest_query(&o.closest, kQ, DFFD_CLOSEST_NONE, &hits[0]); }},
        {"dffd_closest_query_stats",
         [](Objects& o) { return dffd_closest_query_stats(&o.closest, kQ, DFFD_CLOSEST_NONE, &hits[0], nullptr); }},
        {"dffd_closest_query_batch",
         [](Objects& o) { return dffd_closest_query_batch(&o.closest, 1, kQ, nullptr, hits, nullptr); }},
        {"dffd_simplify_run",
         [](Objects& o) {
             dffd_simplify_options so;
             dffd_simplify_options_default(&so);
             so.target_vertices = 4;
             dffd_error e;
             const dffd_status st = dffd_simplify_run(&o.simplify, kXyz, 5, kTri, 4, &so, &e);
             CHECK(e.status == st);
             return st;
         }},
        {"dffd_icp_run",
         [](Objects& o) {
             dffd_icp_options io;
             dffd_icp_options_default(&io);
             dffd_similarity T;
             return dffd_icp_run(&o.icp, kXyz, 5, kTri, 4, kXyz, 5, &io, nullptr, &T, nullptr);
         }},
        {"dffd_patches_run",
         [](Objects& o) {
             dffd_patches_options po;
             dffd_patches_options_default(&po);
             po.cell = 1.0;
             return dffd_patches_run(&o.patches, kXyz, 5, &po);
         }},
        {"dffd_fit_run",
         [](Objects& o) {
             dffd_fit_data data;
             dffd_fit_data_default(&data);
             data.points = kXyz;
             data.n_points = 5;
             dffd_fit_report report;
             return dffd_fit_run(&o.fit, &o.binding, kTri, 4, &data, nullptr, dP, out, &report);
         }},
        {"dffd_fit_linearise",
         [](Objects& o) {
             dffd_fit_data data;
             dffd_fit_data_default(&data);
             data.points = kXyz;
             data.n_points = 5;
             return dffd_fit_linearise(&o.fit, &o.binding, &data, nullptr, nullptr);
         }},
        {"dffd_fit_normal_matrix", [](Objects& o) { return dffd_fit_normal_matrix(&o.fit, out); }},
        {"dffd_levels_run",
         [](Objects& o) {
             dffd_fit_data data;
             dffd_fit_data_default(&data);
             data.points = kXyz;
             data.n_points = 5;
             dffd_levels_report report;
             return dffd_levels_run(&o.levels, kXyz, 5, kTri, 4, kXyz, 4, kTri, 4, &data, nullptr, nullptr,
                                    nullptr, out, &report, nullptr);
         }},
        {"dffd_levels_merged_limits",
         [](Objects& o) {
             dffd_binding_limits bl;
             return dffd_levels_merged_limits(&o.levels, &bl);
         }},
        {"dffd_levels_merged_displacements",
         [](Objects& o) { return dffd_levels_merged_displacements(&o.levels, out, 12); }},
    };
}

// Limits that fit the arguments above.
const dffd_delaunay_limits kDelaunay{5, 64, 64};
const dffd_sibson_limits kSibson{5, 64, 64, 5};
const dffd_binding_limits kBinding{5, 12, 64, 4};
const dffd_closest_limits kClosest{5, 4};
const dffd_simplify_limits kSimplify{5, 4};
const dffd_icp_limits kIcp{5, 5, 4, 1};
const dffd_patches_limits kPatches{5, 5};
const dffd_fit_limits kFit{5, 4, 12, 4, 5, 0, 0, 1, 0, 0};
dffd_levels_limits levels_limits() {
    dffd_levels_limits l{};
    l.max_vertices = 5;
    l.max_triangles = 4;
    l.max_observations = 5;
    l.n_levels = 1;
    l.controls[0] = 4;
    return l;
}

// Initialises every object of o from arenas one byte short of its size: every init fails.
void fail_every_init(Objects& o, std::vector<test_util::ArenaBuffer>& mem) {
    auto arena = [&](size_t bytes) {
        REQUIRE(bytes > 1);
        mem.emplace_back(bytes);
        dffd_arena a;
        dffd_arena_init(&a, mem.back().data(), bytes - 1);
        return a;
    };
    dffd_arena a = arena(dffd_delaunay_size(&kDelaunay));
    CHECK(dffd_delaunay_init(&o.dt, &a, &kDelaunay) == DFFD_ERR_CAPACITY);
    a = arena(dffd_sibson_size(&kSibson));
    CHECK(dffd_sibson_init(&o.sibson, &a, &kSibson) == DFFD_ERR_CAPACITY);
    a = arena(dffd_binding_size(&kBinding));
    CHECK(dffd_binding_init(&o.binding, &a, &kBinding) == DFFD_ERR_CAPACITY);
    a = arena(dffd_closest_size(&kClosest));
    CHECK(dffd_closest_init(&o.closest, &a, &kClosest) == DFFD_ERR_CAPACITY);
    a = arena(dffd_simplify_size(&kSimplify));
    CHECK(dffd_simplify_init(&o.simplify, &a, &kSimplify) == DFFD_ERR_CAPACITY);
    a = arena(dffd_icp_size(&kIcp));
    CHECK(dffd_icp_init(&o.icp, &a, &kIcp) == DFFD_ERR_CAPACITY);
    a = arena(dffd_patches_size(&kPatches));
    CHECK(dffd_patches_init(&o.patches, &a, &kPatches) == DFFD_ERR_CAPACITY);
    a = arena(dffd_fit_size(&kFit));
    CHECK(dffd_fit_init(&o.fit, &a, &kFit) == DFFD_ERR_CAPACITY);
    const dffd_levels_limits kLevels = levels_limits();
    a = arena(dffd_levels_size(&kLevels));
    CHECK(dffd_levels_init(&o.levels, &a, &kLevels) == DFFD_ERR_CAPACITY);
}

}  // namespace

TEST_CASE("every call on a zeroed, never initialised object returns DFFD_ERR_STATE") {
    for (const Call& c : calls()) {
        CAPTURE(std::string(c.name));
        Objects o;
        CHECK(c.call(o) == DFFD_ERR_STATE);
    }
    Objects o;
    CHECK(dffd_delaunay_finite_tets(&o.dt, nullptr, 0) == 0);
    CHECK(dffd_binding_serialized_size(&o.binding) == 0);
    CHECK(dffd_binding_peek(nullptr, 0, nullptr, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_levels_binding(&o.levels, 0) == nullptr);
    CHECK(dffd_levels_displacements(&o.levels, 0) == nullptr);
    CHECK(dffd_levels_control_triangles(&o.levels, 0, nullptr) == nullptr);
}

TEST_CASE("a failed init leaves an object that every call refuses with DFFD_ERR_STATE") {
    Objects o;
    std::vector<test_util::ArenaBuffer> mem;
    mem.reserve(16);
    fail_every_init(o, mem);
    for (const Call& c : calls()) {
        CAPTURE(std::string(c.name));
        CHECK(c.call(o) == DFFD_ERR_STATE);
    }
}

TEST_CASE("the problem's parts: zeroed or after a failed init, the freeze and the fit refuse them") {
    dffd_problem_limits pl;
    std::memset(&pl, 0, sizeof pl);
    pl.max_vertices = 5;
    pl.max_triangles = 4;
    pl.max_controls = 4;
    pl.max_control_triangles = 4;
    pl.max_observations = 5;
    const size_t bytes = dffd_problem_size(&pl);
    REQUIRE(bytes > 1);
    test_util::ArenaBuffer mem(bytes);
    for (size_t give : {(size_t)0, bytes - 1}) {
        CAPTURE(give);
        dffd_problem p;
        std::memset(&p, 0, sizeof p);
        if (give) {
            dffd_arena a;
            dffd_arena_init(&a, mem.data(), give);
            CHECK(dffd_problem_init(&p, &a, &pl) == DFFD_ERR_CAPACITY);
            CHECK(a.used == 0);  // the arena got its bytes back
        }
        CHECK(p.initialised == 0);
        CHECK(dffd_freeze(&p.binding, &p.sibson, kXyz, 5, kTri, 4, kXyz, 4, nullptr, nullptr) == DFFD_ERR_STATE);
        dffd_fit_data data;
        dffd_fit_data_default(&data);
        data.points = kXyz;
        data.n_points = 5;
        dffd_fit_report report;
        double dP[3 * 12], out[3 * 5];
        CHECK(dffd_fit_run(&p.fit, &p.binding, kTri, 4, &data, nullptr, dP, out, &report) == DFFD_ERR_STATE);
    }
}
