// Degenerate geometry through the library (issue 6): control points that span no volume,
// fewer than 4 of them, a model outside their hull, zero-area control facets, observations all
// at one point, models of no size or no area, a camera behind the model. Each case gives its
// documented status, or the documented fallback with finite outputs: never a NaN. The same
// cases through the command-line tool are in tests/bad_input_test.sh.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/align.h"
#include "dffd/closest.h"
#include "dffd/delaunay.h"
#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/sibson.h"
#include "dffd/simplify.h"
#include "test_util.h"

namespace {

struct Mesh {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
    uint32_t n() const { return (uint32_t)(xyz.size() / 3); }
    uint32_t nt() const { return (uint32_t)(tri.size() / 3); }
};

Mesh icosahedron(double radius) {
    const double t = (1 + std::sqrt(5.0)) / 2, s = radius / std::sqrt(1 + t * t);
    const double v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                             {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    const uint32_t f[20][3] = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                               {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                               {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    Mesh m;
    for (const auto& p : v) m.xyz.insert(m.xyz.end(), {s * p[0], s * p[1], s * p[2]});
    for (const auto& q : f) m.tri.insert(m.tri.end(), {q[0], q[1], q[2]});
    return m;
}

// The unit icosphere of 42 vertices and 80 triangles (the icosahedron subdivided once).
Mesh icosphere() {
    Mesh ico = icosahedron(1.0), m;
    m.xyz = ico.xyz;
    std::vector<uint32_t> mid(12 * 12, 0);
    auto midpoint = [&](uint32_t a, uint32_t b) {
        uint32_t& k = mid[12 * (a < b ? a : b) + (a < b ? b : a)];
        if (k) return k;
        double p[3], len = 0;
        for (int c = 0; c < 3; ++c) {
            p[c] = 0.5 * (m.xyz[3 * a + c] + m.xyz[3 * b + c]);
            len += p[c] * p[c];
        }
        len = std::sqrt(len);
        m.xyz.insert(m.xyz.end(), {p[0] / len, p[1] / len, p[2] / len});
        return k = m.n() - 1;
    };
    for (uint32_t t = 0; t < ico.nt(); ++t) {
        const uint32_t a = ico.tri[3 * t], b = ico.tri[3 * t + 1], c = ico.tri[3 * t + 2];
        const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
        m.tri.insert(m.tri.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    return m;
}

// An octahedron's connectivity on given vertices (6 of them).
Mesh octahedron_on(const std::vector<double>& xyz) {
    Mesh m;
    m.xyz = xyz;
    m.tri = {0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4, 1, 0, 5, 2, 1, 5, 3, 2, 5, 0, 3, 5};
    return m;
}

bool finite(const double* x, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(x[i])) return false;
    return true;
}
bool finite(const std::vector<double>& x) { return finite(x.data(), x.size()); }

// Point sets that span no volume, each with its name.
struct Flat {
    const char* name;
    std::vector<double> xyz;
};
std::vector<Flat> flat_sets() {
    std::vector<Flat> s;
    Flat coplanar{"coplanar", {}}, collinear{"collinear", {}}, identical{"identical", {}};
    for (int i = 0; i < 9; ++i) coplanar.xyz.insert(coplanar.xyz.end(), {0.5 * (i % 3), 0.5 * (i / 3), 0.25});
    for (int i = 0; i < 6; ++i) collinear.xyz.insert(collinear.xyz.end(), {0.1 * i, 0.2 * i, -0.1 * i});
    for (int i = 0; i < 6; ++i) identical.xyz.insert(identical.xyz.end(), {0.5, 0.5, 0.5});
    s.push_back(coplanar);
    s.push_back(collinear);
    s.push_back(identical);
    s.push_back({"three points", {0, 0, 0, 1, 0, 0, 0, 1, 0}});
    s.push_back({"one point", {0.3, 0.2, 0.1}});
    return s;
}

dffd_status delaunay_of(const std::vector<double>& p) {
    const uint32_t n = (uint32_t)(p.size() / 3);
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, n);
    test_util::ArenaBuffer mem(dffd_delaunay_size(&l));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_delaunay dt;
    REQUIRE(dffd_delaunay_init(&dt, &a, &l) == DFFD_OK);
    return dffd_delaunay_build(&dt, p.data(), n);
}

dffd_status sibson_of(const std::vector<double>& p) {
    const uint32_t n = (uint32_t)(p.size() / 3);
    dffd_sibson_limits l;
    dffd_sibson_limits_default(&l, n);
    test_util::ArenaBuffer mem(dffd_sibson_size(&l));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_sibson s;
    REQUIRE(dffd_sibson_init(&s, &a, &l) == DFFD_OK);
    return dffd_sibson_build(&s, p.data(), n);
}

struct Frozen {
    test_util::ArenaBuffer mem;
    dffd_binding b;
    dffd_sibson s;
    dffd_status status = DFFD_ERR_STATE;
    dffd_error err;
};

// Freezes controls (at least 1 point) to the model, with or without the corners. The limits
// always leave room for 4 control points, the least a binding takes.
void freeze(Frozen& f, const Mesh& model, const std::vector<double>& controls, bool corners) {
    const uint32_t m = (uint32_t)(controls.size() / 3);
    dffd_binding_limits bl{model.n(), m + 8 > 4 ? m + 8 : 4, 0, model.nt()};
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    bl.max_entries = model.n() * sl.max_neighbors;
    f.mem.assign(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN, 0);
    dffd_arena a;
    dffd_arena_init(&a, f.mem.data(), f.mem.size());
    REQUIRE(dffd_binding_init(&f.b, &a, &bl) == DFFD_OK);
    REQUIRE(dffd_sibson_init(&f.s, &a, &sl) == DFFD_OK);
    dffd_freeze_options o;
    dffd_freeze_options_default(&o);
    o.add_corners = corners ? 1 : 0;
    f.status = dffd_freeze(&f.b, &f.s, model.xyz.data(), model.n(), model.tri.data(), model.nt(), controls.data(), m,
                           &o, &f.err);
}

// Every row of a frozen binding: finite weights in [0, 1] that sum to 1; and a deform by a
// displacement of every control point stays finite.
void check_binding(const dffd_binding& b) {
    REQUIRE(b.n_vertices > 0);
    for (uint32_t k = 0; k < b.n_vertices; ++k) {
        double sum = 0;
        for (uint32_t e = b.row_start[k]; e < b.row_start[k + 1]; ++e) {
            CHECK(std::isfinite(b.weight[e]));
            CHECK(b.weight[e] >= 0.0);
            sum += b.weight[e];
        }
        CHECK(std::fabs(sum - 1.0) < 1e-9);
    }
    std::vector<double> dP(3 * (size_t)b.n_controls), out(3 * (size_t)b.n_vertices);
    for (size_t i = 0; i < dP.size(); ++i) dP[i] = 0.01 * (double)(i % 7);
    REQUIRE(dffd_deform(&b, dP.data(), out.data()) == DFFD_OK);
    CHECK(finite(out));
}

struct FitResult {
    dffd_status status = DFFD_ERR_STATE;
    std::vector<double> fitted, dP;
    dffd_fit_report rep{};
};

FitResult fit(const dffd_binding& b, const Mesh& control, const std::vector<double>& points, const dffd_fit_options& o,
              const std::vector<dffd_obs2d>& obs = {}, const std::vector<double>& cams = {}) {
    const uint32_t np = (uint32_t)(points.size() / 3);
    dffd_fit_limits fl{b.n_vertices, b.n_triangles, b.n_controls, control.nt(), np, (uint32_t)obs.size(),
                       (uint32_t)(cams.size() / 12), 1, 0, 0};
    test_util::ArenaBuffer mem(dffd_fit_size(&fl));
    REQUIRE(!mem.empty());
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_fit f;
    REQUIRE(dffd_fit_init(&f, &a, &fl) == DFFD_OK);
    FitResult r;
    r.fitted.assign(3 * (size_t)b.n_vertices, 0.0);
    r.dP.assign(3 * (size_t)b.n_controls, 0.0);
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = points.data();
    data.n_points = np;
    data.obs2d = obs.data();
    data.n_obs2d = (uint32_t)obs.size();
    data.cameras = cams.data();
    data.n_cameras = (uint32_t)(cams.size() / 12);
    r.status = dffd_fit_run(&f, &b, control.tri.data(), control.nt(), &data, &o, r.dP.data(), r.fitted.data(), &r.rep);
    return r;
}

// A successful fit: finite vertices, displacements and report figures.
void check_fit(const FitResult& r) {
    REQUIRE(r.status == DFFD_OK);
    CHECK(finite(r.fitted));
    CHECK(finite(r.dP));
    CHECK(std::isfinite(r.rep.median_final));
    CHECK(std::isfinite(r.rep.rms_final));
    CHECK(std::isfinite(r.rep.cost_final));
    for (uint32_t i = 0; i < r.rep.iterations; ++i) {
        CHECK(std::isfinite(r.rep.it[i].cost_before));
        CHECK(std::isfinite(r.rep.it[i].cost_after));
        CHECK(std::isfinite(r.rep.it[i].median_distance));
    }
}

// Points near the unit sphere (radius 1.05) on a golden-angle spiral.
std::vector<double> sphere_points(uint32_t n) {
    std::vector<double> p;
    for (uint32_t i = 0; i < n; ++i) {
        const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z);
        const double a = i * 3.14159265358979 * (3 - std::sqrt(5.0));  // the golden angle
        p.insert(p.end(), {1.05 * r * std::cos(a), 1.05 * r * std::sin(a), 1.05 * z});
    }
    return p;
}

dffd_fit_options default_fit_options() {
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    return o;
}

}  // namespace

TEST_CASE("Delaunay and Sibson: point sets spanning no volume are DFFD_ERR_DEGENERATE") {
    for (const Flat& s : flat_sets()) {
        CAPTURE(s.name);
        CHECK(delaunay_of(s.xyz) == DFFD_ERR_DEGENERATE);
        CHECK(sibson_of(s.xyz) == DFFD_ERR_DEGENERATE);
    }
    // One point off the plane is enough.
    std::vector<double> p = flat_sets()[0].xyz;
    p.insert(p.end(), {0.5, 0.5, 1.0});
    CHECK(delaunay_of(p) == DFFD_OK);
    CHECK(sibson_of(p) == DFFD_OK);
}

TEST_CASE("freeze without the corners: controls spanning no volume, fewer than 4, a model outside their hull") {
    const Mesh model = icosphere();
    Frozen f;
    for (const Flat& s : flat_sets()) {
        CAPTURE(s.name);
        freeze(f, model, s.xyz, false);
        CHECK(f.status == DFFD_ERR_DEGENERATE);
        CHECK(f.b.n_vertices == 0);
    }
    // A control hull that does not hold the model: the first vertex outside is named.
    Mesh small = icosahedron(0.3);
    freeze(f, model, small.xyz, false);
    CHECK(f.status == DFFD_ERR_OUTSIDE);
    CHECK(f.err.item == DFFD_ITEM_VERTEX);
    CHECK(f.err.index == 0);
    CHECK(std::string(f.err.message) == "vertex outside the control points' convex hull");
    CHECK(f.b.n_vertices == 0);
    // A model vertex exactly on the hull is outside too (the hull must hold it strictly).
    Mesh cube;
    for (int i = 0; i < 8; ++i)
        cube.xyz.insert(cube.xyz.end(), {i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0, i & 4 ? 1.0 : -1.0});
    Mesh touching = octahedron_on({1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1});
    freeze(f, touching, cube.xyz, false);
    CHECK(f.status == DFFD_ERR_OUTSIDE);
    // ...and a larger hull holds everything.
    freeze(f, model, icosahedron(2.0).xyz, false);
    REQUIRE(f.status == DFFD_OK);
    check_binding(f.b);
}

TEST_CASE("freeze with the corners: any controls work (the corners span the box), unless all is one point") {
    const Mesh model = icosphere();
    Frozen f;
    for (const Flat& s : flat_sets()) {
        CAPTURE(s.name);
        freeze(f, model, s.xyz, true);
        REQUIRE(f.status == DFFD_OK);
        check_binding(f.b);
    }
    // Model and controls at one single place: no box for the corners.
    const Mesh point_model = octahedron_on(std::vector<double>(18, 0.5));
    freeze(f, point_model, flat_sets()[2].xyz, true);
    CHECK(f.status == DFFD_ERR_DEGENERATE);
    CHECK(f.b.n_vertices == 0);
    // A model of no size, of no area, or flat, with controls that have a size: fine.
    const Mesh zero_area = octahedron_on({1, 0, 0, -1, 0, 0, 0.5, 0, 0, -0.5, 0, 0, 0.2, 0, 0, -0.2, 0, 0});
    const Mesh flat = octahedron_on({1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0, 0.1, 0.1, 0, -0.1, 0.2, 0});
    for (const Mesh* m : {&point_model, &zero_area, &flat}) {
        freeze(f, *m, icosahedron(1.4).xyz, true);
        REQUIRE(f.status == DFFD_OK);
        check_binding(f.b);
        // The model's own vertices as controls: flat and collinear, duplicates skipped.
        if (m != &point_model) {
            freeze(f, *m, m->xyz, true);
            REQUIRE(f.status == DFFD_OK);
            check_binding(f.b);
        }
    }
}

TEST_CASE("stiffness: zero-area facets are skipped and counted, all of them degenerate is DFFD_ERR_DEGENERATE") {
    // A repeated vertex, a collinear triangle, and a good one.
    const double xyz[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0};
    const uint32_t tri[] = {0, 0, 1, 0, 1, 2, 0, 1, 3};
    double K[16];
    uint32_t bad = 0, first = 0;
    REQUIRE(dffd_stiffness(xyz, 4, tri, 3, K, &bad, &first) == DFFD_OK);
    CHECK(bad == 2);
    CHECK(first == 0);
    CHECK(finite(K, 16));
    CHECK(dffd_stiffness(xyz, 4, tri, 2, K, &bad, &first) == DFFD_ERR_DEGENERATE);
    CHECK(bad == 2);
    // Every vertex at one place.
    const double same[] = {1, 1, 1, 1, 1, 1, 1, 1, 1};
    const uint32_t one[] = {0, 1, 2};
    CHECK(dffd_stiffness(same, 3, one, 1, K, &bad, &first) == DFFD_ERR_DEGENERATE);
}

TEST_CASE("fit: zero-area control facets are left out of the regulariser; all of them is DFFD_ERR_DEGENERATE") {
    const Mesh model = icosphere();
    const std::vector<double> pts = sphere_points(300);
    Mesh control = icosahedron(1.4);
    Frozen f;
    freeze(f, model, control.xyz, true);
    REQUIRE(f.status == DFFD_OK);
    const dffd_fit_options o = default_fit_options();
    FitResult good = fit(f.b, control, pts, o);
    check_fit(good);
    CHECK(good.rep.degenerate_control_facets == 0);
    // The last facet with a repeated vertex.
    Mesh repeated = control;
    repeated.tri[3 * 19 + 2] = repeated.tri[3 * 19];
    FitResult r = fit(f.b, repeated, pts, o);
    check_fit(r);
    CHECK(r.rep.degenerate_control_facets == 1);
    CHECK(r.rep.first_degenerate_facet == 19);
    // A collinear facet: a new control point on the middle of an edge, in a triangle with the
    // edge's ends.
    Mesh collinear = control;
    for (int c = 0; c < 3; ++c) collinear.xyz.push_back(0.5 * (control.xyz[c] + control.xyz[3 + c]));
    collinear.tri.insert(collinear.tri.end(), {0, 12, 1});
    Frozen g;
    freeze(g, model, collinear.xyz, true);
    REQUIRE(g.status == DFFD_OK);
    r = fit(g.b, collinear, pts, o);
    check_fit(r);
    CHECK(r.rep.degenerate_control_facets == 1);
    CHECK(r.rep.first_degenerate_facet == 20);
    // Every facet degenerate: no regulariser to speak of.
    Mesh all_bad = control;
    all_bad.tri = {0, 0, 1, 2, 2, 3, 4, 5, 5};
    r = fit(f.b, all_bad, pts, o);
    CHECK(r.status == DFFD_ERR_DEGENERATE);
    CHECK(r.rep.degenerate_control_facets == 3);
    // No facets at all is no regulariser, and allowed.
    Mesh none = control;
    none.tri.clear();
    dffd_fit_options o0 = o;
    o0.lambda = 0;
    check_fit(fit(f.b, none, pts, o0));
}

TEST_CASE("fit: observations all at one point, with and without the robust weights and the regulariser") {
    const Mesh model = icosphere();
    const Mesh control = icosahedron(1.4);
    Frozen f;
    freeze(f, model, control.xyz, true);
    REQUIRE(f.status == DFFD_OK);
    const std::vector<double> one(3 * 50, 0.3);
    for (uint32_t kernel : {(uint32_t)DFFD_FIT_KERNEL_EXP, (uint32_t)DFFD_FIT_KERNEL_NONE})
        for (double lambda : {1.0, 0.0}) {
            CAPTURE(kernel);
            CAPTURE(lambda);
            dffd_fit_options o = default_fit_options();
            o.kernel = kernel;
            o.lambda = lambda;
            check_fit(fit(f.b, control, one, o));
        }
    // A single observation, on the model's surface: distance 0, so the median is 0 too.
    const std::vector<double> on = {model.xyz[0], model.xyz[1], model.xyz[2]};
    check_fit(fit(f.b, control, on, default_fit_options()));
    // 2D observations all at one pixel.
    const std::vector<double> cam = {500, 0, 320, 3200, 0, 500, 240, 2400, 0, 0, 1, 10};
    std::vector<dffd_obs2d> obs;
    for (uint32_t k : {0u, 5u, 9u, 13u, 21u, 33u}) obs.push_back({k, 0, 320.0, 240.0});
    check_fit(fit(f.b, control, sphere_points(100), default_fit_options(), obs, cam));
}

TEST_CASE("fit: a model of no size is DFFD_ERR_DEGENERATE; one of no area falls back to point distances") {
    const Mesh control = icosahedron(1.4);
    const std::vector<double> pts = sphere_points(200);
    Frozen f;
    const Mesh point_model = octahedron_on(std::vector<double>(18, 0.25));
    freeze(f, point_model, control.xyz, true);
    REQUIRE(f.status == DFFD_OK);
    CHECK(fit(f.b, control, pts, default_fit_options()).status == DFFD_ERR_DEGENERATE);
    const Mesh zero_area = octahedron_on({1, 0, 0, -1, 0, 0, 0.5, 0, 0, -0.5, 0, 0, 0.2, 0, 0, -0.2, 0, 0});
    freeze(f, zero_area, control.xyz, true);
    REQUIRE(f.status == DFFD_OK);
    check_fit(fit(f.b, control, pts, default_fit_options()));
    const Mesh flat = octahedron_on({1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0, 0.1, 0.1, 0, -0.1, 0.2, 0});
    freeze(f, flat, control.xyz, true);
    REQUIRE(f.status == DFFD_OK);
    check_fit(fit(f.b, control, pts, default_fit_options()));
}

TEST_CASE("fit: controls spanning no volume, duplicated or fewer than 4 (the corners carry the box)") {
    const Mesh model = icosphere();
    const std::vector<double> pts = sphere_points(200);
    Frozen f;
    for (const Flat& s : flat_sets()) {
        CAPTURE(s.name);
        freeze(f, model, s.xyz, true);
        REQUIRE(f.status == DFFD_OK);
        Mesh points_only;
        points_only.xyz = s.xyz;
        // Duplicated controls get no weight: their displacement is free, the damping keeps it
        // finite even without the regulariser.
        for (double lambda : {1.0, 0.0}) {
            CAPTURE(lambda);
            dffd_fit_options o = default_fit_options();
            o.lambda = lambda;
            check_fit(fit(f.b, points_only, pts, o));
        }
    }
}

TEST_CASE("fit: a camera with the model's centre behind it is DFFD_ERR_DEGENERATE") {
    const Mesh model = icosphere();
    const Mesh control = icosahedron(1.4);
    Frozen f;
    freeze(f, model, control.xyz, true);
    REQUIRE(f.status == DFFD_OK);
    const std::vector<double> behind = {500, 0, 320, 3200, 0, 500, 240, 2400, 0, 0, 1, -10};
    const std::vector<dffd_obs2d> obs = {{0, 0, 320.0, 240.0}, {5, 0, 300.0, 200.0}};
    CHECK(fit(f.b, control, sphere_points(50), default_fit_options(), obs, behind).status == DFFD_ERR_DEGENERATE);
}

TEST_CASE("align: coincident or collinear landmarks, ICP to one point or to a model of no area") {
    const Mesh model = icosphere();
    dffd_similarity T;
    dffd_align_report rep;
    // Landmarks: targets all at one point, model points all at one place, collinear targets.
    const std::vector<double> from = {model.xyz[0], model.xyz[1], model.xyz[2], model.xyz[9], model.xyz[10],
                                      model.xyz[11], model.xyz[24], model.xyz[25], model.xyz[26]};
    const std::vector<double> same(9, 1.0), line = {0, 0, 0, 1, 1, 1, 2, 2, 2};
    for (int scale = 0; scale < 2; ++scale) {
        CHECK(dffd_align_landmarks(from.data(), same.data(), nullptr, 3, scale, &T, &rep) == DFFD_ERR_DEGENERATE);
        CHECK(dffd_align_landmarks(same.data(), from.data(), nullptr, 3, scale, &T, &rep) == DFFD_ERR_DEGENERATE);
        CHECK(dffd_align_landmarks(from.data(), line.data(), nullptr, 3, scale, &T, &rep) == DFFD_ERR_DEGENERATE);
        CHECK(dffd_similarity_check(&T) == DFFD_OK);  // the identity on error
    }
    // ICP: data all at one point; a model of no area or no size.
    const Mesh zero_area = octahedron_on({1, 0, 0, -1, 0, 0, 0.5, 0, 0, -0.5, 0, 0, 0.2, 0, 0, -0.2, 0, 0});
    const Mesh point_model = octahedron_on(std::vector<double>(18, 0.25));
    const std::vector<double> one(3 * 40, 0.3), pts = sphere_points(200);
    struct Case {
        const Mesh* m;
        const std::vector<double>* p;
    } cases[] = {{&model, &one}, {&zero_area, &pts}, {&point_model, &pts}};
    for (const Case& c : cases) {
        dffd_icp_limits l{(uint32_t)(c.p->size() / 3), c.m->n(), c.m->nt(), 1};
        test_util::ArenaBuffer mem(dffd_icp_size(&l) + DFFD_ARENA_ALIGN);
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        dffd_icp icp;
        REQUIRE(dffd_icp_init(&icp, &a, &l) == DFFD_OK);
        dffd_icp_options o;
        dffd_icp_options_default(&o);
        CHECK(dffd_icp_run(&icp, c.m->xyz.data(), c.m->n(), c.m->tri.data(), c.m->nt(), c.p->data(),
                           (uint32_t)(c.p->size() / 3), &o, nullptr, &T, &rep) == DFFD_ERR_DEGENERATE);
        CHECK(dffd_similarity_check(&T) == DFFD_OK);
    }
}

TEST_CASE("align: 2D picks all at one pixel give a status and a finite pose, never NaN") {
    const Mesh model = icosphere();
    const std::vector<double> cam = {500, 0, 320, 3200, 0, 500, 240, 2400, 0, 0, 1, 10};
    std::vector<double> pts, pix;
    for (uint32_t k : {0u, 5u, 9u, 13u, 21u, 33u}) {
        pts.insert(pts.end(), model.xyz.begin() + 3 * k, model.xyz.begin() + 3 * k + 3);
        pix.insert(pix.end(), {320.0, 240.0});
    }
    dffd_pick_options o;
    dffd_pick_options_default(&o);
    dffd_similarity T;
    dffd_align_report rep;
    const dffd_status st = dffd_align_picks(pts.data(), pix.data(), nullptr, 6, cam.data(), 1, &o, nullptr, &T, &rep);
    CHECK((st == DFFD_OK || st == DFFD_ERR_NUMERIC || st == DFFD_ERR_DEGENERATE));
    CHECK(dffd_similarity_check(&T) == DFFD_OK);
    // The model points themselves all at one place: the pose is not determined.
    const std::vector<double> same(18, 0.5);
    CHECK(dffd_align_picks(same.data(), pix.data(), nullptr, 6, cam.data(), 1, &o, nullptr, &T, &rep) ==
          DFFD_ERR_DEGENERATE);
    CHECK(dffd_similarity_check(&T) == DFFD_OK);
}

TEST_CASE("simplify and closest: models of no size or no area give finite results") {
    const Mesh point_model = octahedron_on(std::vector<double>(18, 0.25));
    const Mesh zero_area = octahedron_on({1, 0, 0, -1, 0, 0, 0.5, 0, 0, -0.5, 0, 0, 0.2, 0, 0, -0.2, 0, 0});
    for (const Mesh* m : {&point_model, &zero_area}) {
        dffd_simplify_limits sl{m->n(), m->nt()};
        test_util::ArenaBuffer mem(dffd_simplify_size(&sl));
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        dffd_simplify s;
        REQUIRE(dffd_simplify_init(&s, &a, &sl) == DFFD_OK);
        dffd_simplify_options o;
        dffd_simplify_options_default(&o);
        o.target_vertices = 4;
        const dffd_status st = dffd_simplify_run(&s, m->xyz.data(), m->n(), m->tri.data(), m->nt(), &o, nullptr);
        CHECK((st == DFFD_OK || st == DFFD_ERR_DEGENERATE));
        if (st == DFFD_OK) CHECK(finite(s.out_xyz, 3 * (size_t)s.n_out_vertices));
        // Closest facets of degenerate triangles: finite distances.
        dffd_closest_limits cl{m->n(), m->nt()};
        test_util::ArenaBuffer cm(dffd_closest_size(&cl) + DFFD_ARENA_ALIGN);
        dffd_arena ca;
        dffd_arena_init(&ca, cm.data(), cm.size());
        dffd_closest c;
        REQUIRE(dffd_closest_init(&c, &ca, &cl) == DFFD_OK);
        REQUIRE(dffd_closest_build(&c, m->xyz.data(), m->n(), m->tri.data(), m->nt()) == DFFD_OK);
        const double q[3] = {0.3, 0.4, -0.2};
        dffd_closest_hit h;
        REQUIRE(dffd_closest_query(&c, q, DFFD_CLOSEST_NONE, &h) == DFFD_OK);
        CHECK(std::isfinite(h.dist2));
        CHECK(h.triangle < m->nt());
    }
}
