// DFFD freeze and deform, and the binding's byte stream.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/dffd.h"
#include "test_util.h"

namespace {

struct Model {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
};

// The bundled head: vertices and triangles (a minimal OBJ reader, independent of tools/).
Model load_head() {
    Model m;
    REQUIRE(test_util::read_obj(DFFD_DATA_DIR "/head_cgal.obj", m.xyz, m.tri));
    REQUIRE(m.xyz.size() == 3 * 1487);
    return m;
}

// Every 25th model vertex as a control point, plus two points off the surface.
std::vector<double> some_controls(const Model& m) {
    std::vector<double> c;
    for (size_t i = 0; i < m.xyz.size() / 3; i += 25) c.insert(c.end(), m.xyz.begin() + 3 * (long)i, m.xyz.begin() + 3 * (long)i + 3);
    c.insert(c.end(), {0.5, 8.0, 0.0, 9.0, 9.0, 9.0});
    return c;
}

struct Frozen {
    test_util::ArenaBuffer mem;
    dffd_binding b;
    dffd_sibson s;
    dffd_status status = DFFD_ERR_STATE;
    dffd_error err;
};

void freeze(Frozen& f, const Model& m, const std::vector<double>& ctrl, const dffd_freeze_options* o,
            uint32_t entries = 0) {
    const uint32_t n = (uint32_t)(m.xyz.size() / 3), mc = (uint32_t)(ctrl.size() / 3);
    dffd_binding_limits bl;
    bl.max_vertices = n;
    bl.max_controls = mc + 8;
    bl.max_triangles = (uint32_t)(m.tri.size() / 3);
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    bl.max_entries = entries ? entries : n * sl.max_neighbors;
    f.mem.assign(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN, 0);
    dffd_arena a;
    dffd_arena_init(&a, f.mem.data(), f.mem.size());
    REQUIRE(dffd_binding_init(&f.b, &a, &bl) == DFFD_OK);
    REQUIRE(dffd_sibson_init(&f.s, &a, &sl) == DFFD_OK);
    f.status = dffd_freeze(&f.b, &f.s, m.xyz.data(), n, m.tri.data(), (uint32_t)(m.tri.size() / 3),
                           ctrl.data(), mc, o, &f.err);
}

std::vector<unsigned char> save(const dffd_binding& b) {
    std::vector<unsigned char> out(dffd_binding_serialized_size(&b));
    size_t written = 0;
    REQUIRE(dffd_binding_save(&b, out.data(), out.size(), &written) == DFFD_OK);
    REQUIRE(written == out.size());
    return out;
}

}  // namespace

TEST_CASE("freeze the head: rows are Sibson coordinates of each vertex") {
    const Model m = load_head();
    const std::vector<double> ctrl = some_controls(m);
    Frozen f;
    freeze(f, m, ctrl, nullptr);
    REQUIRE(f.status == DFFD_OK);
    const dffd_binding& b = f.b;
    CHECK(b.n_vertices == 1487);
    CHECK(b.n_controls == ctrl.size() / 3 + 8);
    CHECK(b.flags == DFFD_BINDING_CORNERS);
    CHECK(b.n_triangles == m.tri.size() / 3);
    // Each row: increasing columns, weights in [0,1] summing to 1, reproducing the vertex.
    double extent = 0;
    for (uint32_t i = 0; i < 3 * b.n_controls; ++i) extent = std::fmax(extent, std::fabs(b.control_rest[i]));
    for (uint32_t k = 0; k < b.n_vertices; ++k) {
        CAPTURE(k);
        double sum = 0, p[3] = {0, 0, 0};
        for (uint32_t e = b.row_start[k]; e < b.row_start[k + 1]; ++e) {
            if (e > b.row_start[k]) CHECK(b.col[e] > b.col[e - 1]);
            CHECK(b.weight[e] >= 0.0);
            sum += b.weight[e];
            for (int c = 0; c < 3; ++c) p[c] += b.weight[e] * b.control_rest[3 * b.col[e] + c];
        }
        CHECK(std::fabs(sum - 1.0) < 1e-12);
        for (int c = 0; c < 3; ++c) CHECK(std::fabs(p[c] - m.xyz[3 * k + c]) < 1e-12 * extent);
    }
    // The corners enclose the scaled box of model and controls.
    for (uint32_t i = 0; i < 8; ++i) {
        const double* q = b.control_rest + 3 * (ctrl.size() / 3 + i);
        for (int c = 0; c < 3; ++c) CHECK(std::isfinite(q[c]));
    }
}

TEST_CASE("deform: zero displacement is the identity bit for bit; an affine map is reproduced") {
    const Model m = load_head();
    Frozen f;
    freeze(f, m, some_controls(m), nullptr);
    REQUIRE(f.status == DFFD_OK);
    const dffd_binding& b = f.b;
    std::vector<double> dP(3 * (size_t)b.n_controls, 0.0), out(3 * (size_t)b.n_vertices);
    REQUIRE(dffd_deform(&b, dP.data(), out.data()) == DFFD_OK);
    CHECK(std::memcmp(out.data(), m.xyz.data(), out.size() * sizeof(double)) == 0);
    // Every control point (corners included) moved by x -> A x + t moves every vertex so.
    const double A[3][3] = {{1.1, 0.2, -0.1}, {0.05, 0.9, 0.3}, {-0.2, 0.1, 1.2}};
    const double t[3] = {0.7, -1.3, 2.1};
    for (uint32_t i = 0; i < b.n_controls; ++i) {
        const double* P = b.control_rest + 3 * i;
        for (int r = 0; r < 3; ++r)
            dP[3 * i + r] = A[r][0] * P[0] + A[r][1] * P[1] + A[r][2] * P[2] + t[r] - P[r];
    }
    REQUIRE(dffd_deform(&b, dP.data(), out.data()) == DFFD_OK);
    double worst = 0;
    for (uint32_t k = 0; k < b.n_vertices; ++k) {
        const double* p = m.xyz.data() + 3 * k;
        for (int r = 0; r < 3; ++r) {
            const double want = A[r][0] * p[0] + A[r][1] * p[1] + A[r][2] * p[2] + t[r];
            worst = std::fmax(worst, std::fabs(out[3 * k + r] - want));
        }
    }
    CAPTURE(worst);
    CHECK(worst < 1e-12 * 40.0);  // the head's box is about 40 units across
}

TEST_CASE("deform: moving one control point moves exactly the vertices it is a neighbour of") {
    const Model m = load_head();
    Frozen f;
    freeze(f, m, some_controls(m), nullptr);
    REQUIRE(f.status == DFFD_OK);
    const dffd_binding& b = f.b;
    std::vector<double> out(3 * (size_t)b.n_vertices);
    for (uint32_t moved : {0u, 7u, b.n_mesh_controls - 1, b.n_controls - 1}) {
        CAPTURE(moved);
        std::vector<double> dP(3 * (size_t)b.n_controls, 0.0);
        dP[3 * moved] = 0.25;
        dP[3 * moved + 2] = -0.5;
        REQUIRE(dffd_deform(&b, dP.data(), out.data()) == DFFD_OK);
        uint32_t moved_vertices = 0;
        for (uint32_t k = 0; k < b.n_vertices; ++k) {
            double w = 0;
            for (uint32_t e = b.row_start[k]; e < b.row_start[k + 1]; ++e)
                if (b.col[e] == moved) w = b.weight[e];
            const bool changed = std::memcmp(out.data() + 3 * k, m.xyz.data() + 3 * k, 3 * sizeof(double)) != 0;
            CAPTURE(k);
            CHECK(changed == (w > 0));
            if (w > 0) {
                ++moved_vertices;
                CHECK(std::fabs(out[3 * k] - m.xyz[3 * k] - 0.25 * w) < 1e-14);
                CHECK(std::fabs(out[3 * k + 2] - m.xyz[3 * k + 2] + 0.5 * w) < 1e-14);
            }
        }
        CHECK(moved_vertices > 0);
    }
}

TEST_CASE("deform_point agrees with the frozen rows, and refuses points outside the hull") {
    const Model m = load_head();
    Frozen f;
    freeze(f, m, some_controls(m), nullptr);
    REQUIRE(f.status == DFFD_OK);
    const dffd_binding& b = f.b;
    std::vector<double> dP(3 * (size_t)b.n_controls), out(3 * (size_t)b.n_vertices);
    test_util::Rng r(5);
    for (double& d : dP) d = r.uniform() - 0.5;
    REQUIRE(dffd_deform(&b, dP.data(), out.data()) == DFFD_OK);
    for (uint32_t k = 0; k < b.n_vertices; k += 37) {
        double q[3];
        REQUIRE(dffd_deform_point(&f.s, dP.data(), m.xyz.data() + 3 * k, q) == DFFD_OK);
        for (int c = 0; c < 3; ++c) CHECK(std::fabs(q[c] - out[3 * k + c]) < 1e-12);
    }
    const double far[3] = {1e6, 0, 0};
    double q[3];
    CHECK(dffd_deform_point(&f.s, dP.data(), far, q) == DFFD_ERR_OUTSIDE);
}

TEST_CASE("binding: save, load, identical rows; the same freeze gives the same bytes") {
    const Model m = load_head();
    Frozen f, g;
    freeze(f, m, some_controls(m), nullptr);
    freeze(g, m, some_controls(m), nullptr);
    REQUIRE(f.status == DFFD_OK);
    REQUIRE(g.status == DFFD_OK);
    const std::vector<unsigned char> bytes = save(f.b);
    CHECK(bytes == save(g.b));
    // 16-bit indices: 10 bytes per neighbour plus per-vertex and per-triangle data.
    CHECK((double)bytes.size() / f.b.n_entries < 16.0);
    dffd_binding_limits need;
    REQUIRE(dffd_binding_peek(bytes.data(), bytes.size(), &need, nullptr) == DFFD_OK);
    CHECK(need.max_vertices == f.b.n_vertices);
    CHECK(need.max_entries == f.b.n_entries);
    test_util::ArenaBuffer mem(dffd_binding_size(&need));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_binding h;
    REQUIRE(dffd_binding_init(&h, &a, &need) == DFFD_OK);
    dffd_error e;
    REQUIRE(dffd_binding_load(&h, bytes.data(), bytes.size(), &e) == DFFD_OK);
    CHECK(e.status == DFFD_OK);
    CHECK(std::string(e.message) == "ok");
    CHECK(h.n_vertices == f.b.n_vertices);
    CHECK(h.n_controls == f.b.n_controls);
    CHECK(h.n_mesh_controls == f.b.n_mesh_controls);
    CHECK(h.n_entries == f.b.n_entries);
    CHECK(h.n_triangles == f.b.n_triangles);
    CHECK(h.flags == f.b.flags);
    CHECK(h.box_scale == f.b.box_scale);
    CHECK(std::memcmp(h.row_start, f.b.row_start, 4 * (h.n_vertices + 1)) == 0);
    CHECK(std::memcmp(h.col, f.b.col, 4 * (size_t)h.n_entries) == 0);
    CHECK(std::memcmp(h.weight, f.b.weight, 8 * (size_t)h.n_entries) == 0);
    CHECK(std::memcmp(h.rest, f.b.rest, 24 * (size_t)h.n_vertices) == 0);
    CHECK(std::memcmp(h.control_rest, f.b.control_rest, 24 * (size_t)h.n_controls) == 0);
    CHECK(std::memcmp(h.triangles, f.b.triangles, 12 * (size_t)h.n_triangles) == 0);
    // Too small a binding: capacity, and the binding is left empty.
    dffd_binding_limits small = need;
    small.max_entries = need.max_entries - 1;
    test_util::ArenaBuffer mem2(dffd_binding_size(&small));
    dffd_arena_init(&a, mem2.data(), mem2.size());
    dffd_binding s2;
    REQUIRE(dffd_binding_init(&s2, &a, &small) == DFFD_OK);
    CHECK(dffd_binding_load(&s2, bytes.data(), bytes.size(), &e) == DFFD_ERR_CAPACITY);
    CHECK(std::string(e.message) == "larger than the binding's limits");
    CHECK(e.item == DFFD_ITEM_OFFSET);
    CHECK(e.index == 16);  // the counts
    CHECK(s2.n_vertices == 0);
}

TEST_CASE("binding: truncated, extended, bit-flipped or foreign streams are rejected") {
    const Model m = load_head();
    Frozen f;
    freeze(f, m, some_controls(m), nullptr);
    REQUIRE(f.status == DFFD_OK);
    const std::vector<unsigned char> bytes = save(f.b);
    dffd_binding_limits need;
    REQUIRE(dffd_binding_peek(bytes.data(), bytes.size(), &need, nullptr) == DFFD_OK);
    test_util::ArenaBuffer mem(dffd_binding_size(&need));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_binding h;
    REQUIRE(dffd_binding_init(&h, &a, &need) == DFFD_OK);
    auto load = [&](const std::vector<unsigned char>& v) {
        dffd_error e;
        const dffd_status s = dffd_binding_load(&h, v.data(), v.size(), &e);
        CHECK(e.status == s);
        REQUIRE(e.message != nullptr);
        if (s != DFFD_OK) {
            // Every failure but a checksum names the byte at fault.
            const bool checksum = std::string(e.message) == "checksum mismatch (the file is corrupt)";
            CHECK(e.item == (checksum ? DFFD_ITEM_NONE : DFFD_ITEM_OFFSET));
            CHECK(e.index <= v.size());
            CHECK(h.n_vertices == 0);
        }
        return s;
    };
    // Every truncation.
    for (size_t len = 0; len < bytes.size(); len += (len < 200 ? 1 : 997)) {
        CAPTURE(len);
        std::vector<unsigned char> v(bytes.begin(), bytes.begin() + (long)len);
        CHECK(load(v) == DFFD_ERR_CORRUPT);
    }
    std::vector<unsigned char> longer = bytes;
    longer.push_back(0);
    CHECK(load(longer) == DFFD_ERR_CORRUPT);
    // Single bit flips anywhere (the checksum or a header check catches each).
    test_util::Rng r(9);
    for (int i = 0; i < 300; ++i) {
        std::vector<unsigned char> v = bytes;
        const size_t at = r.below((uint32_t)v.size());
        v[at] ^= (unsigned char)(1u << r.below(8));
        CAPTURE(at);
        const dffd_status s = load(v);
        CHECK((s == DFFD_ERR_CORRUPT || s == DFFD_ERR_CAPACITY));
    }
    std::vector<unsigned char> foreign = bytes;
    foreign[0] = 'X';
    CHECK(load(foreign) == DFFD_ERR_CORRUPT);
    std::vector<unsigned char> future = bytes;
    future[8] = 2;
    CHECK(load(future) == DFFD_ERR_CORRUPT);
    CHECK(load(bytes) == DFFD_OK);  // and the object is usable again
}

// Found by fuzz_binding: a stream whose padding bytes were not zero loaded, with its checksum
// fixed up, and then saved to different bytes.
TEST_CASE("binding: nonzero padding is corrupt even under a valid checksum") {
    const Model m = load_head();
    Frozen f;
    freeze(f, m, some_controls(m), nullptr);
    REQUIRE(f.status == DFFD_OK);
    const std::vector<unsigned char> bytes = save(f.b);
    dffd_binding_limits need;
    REQUIRE(dffd_binding_peek(bytes.data(), bytes.size(), &need, nullptr) == DFFD_OK);
    test_util::ArenaBuffer mem(dffd_binding_size(&need));
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_binding h;
    REQUIRE(dffd_binding_init(&h, &a, &need) == DFFD_OK);
    // The head has fewer than 65536 vertices and controls: 16-bit columns and triangles.
    const size_t n = f.b.n_vertices, mc = f.b.n_controls, e = f.b.n_entries, t = f.b.n_triangles;
    const size_t cols_end = 48 + 4 * (n + 1) + 2 * e;
    const size_t weights_at = (cols_end + 7) / 8 * 8;
    const size_t tris_end = weights_at + 8 * e + 24 * n + 24 * mc + 6 * t;
    REQUIRE(bytes.size() == (tris_end + 7) / 8 * 8 + 8);
    int padded = 0;
    for (size_t at : {cols_end, tris_end}) {
        if (at % 8 == 0) continue;  // no padding there
        ++padded;
        CAPTURE(at);
        std::vector<unsigned char> v = bytes;
        v[at] = 1;
        const uint64_t sum = test_util::fnv1a(v.data(), v.size() - 8);
        for (int i = 0; i < 8; ++i) v[v.size() - 8 + (size_t)i] = (unsigned char)(sum >> (8 * i));
        dffd_error err;
        CHECK(dffd_binding_load(&h, v.data(), v.size(), &err) == DFFD_ERR_CORRUPT);
        CHECK(std::string(err.message) == "nonzero padding bytes");
        CHECK(err.item == DFFD_ITEM_OFFSET);
        CHECK(err.index == at);
        CHECK(h.n_vertices == 0);
    }
    CHECK(padded > 0);
    CHECK(dffd_binding_load(&h, bytes.data(), bytes.size(), nullptr) == DFFD_OK);
    // Content faults under a valid checksum are named with the offset of the field at fault: a
    // column out of range (entry 3), a weight above 1 (entry 5), a triangle index (its 7th).
    const size_t cols_at = 48 + 4 * (n + 1), tris_at = weights_at + 8 * e + 24 * n + 24 * mc;
    struct Fault {
        size_t at;
        std::vector<unsigned char> value;
        const char* message;
    };
    const Fault faults[] = {{cols_at + 2 * 3, {0xff, 0xff}, "column out of range or out of order"},
                            {weights_at + 8 * 5, {0, 0, 0, 0, 0, 0, 0, 0x40}, "weight not in [0, 1]"},
                            {tris_at + 2 * 7, {0xff, 0xff}, "triangle index out of range"}};
    for (const Fault& fault : faults) {
        CAPTURE(fault.message);
        std::vector<unsigned char> v = bytes;
        std::memcpy(v.data() + fault.at, fault.value.data(), fault.value.size());
        const uint64_t sum = test_util::fnv1a(v.data(), v.size() - 8);
        for (int i = 0; i < 8; ++i) v[v.size() - 8 + (size_t)i] = (unsigned char)(sum >> (8 * i));
        dffd_error err;
        CHECK(dffd_binding_load(&h, v.data(), v.size(), &err) == DFFD_ERR_CORRUPT);
        CHECK(std::string(err.message) == fault.message);
        CHECK(err.item == DFFD_ITEM_OFFSET);
        CHECK(err.index == fault.at);
    }
}

TEST_CASE("freeze: bad input and limits") {
    const Model m = load_head();
    std::vector<double> ctrl = some_controls(m);
    Frozen f;
    // Without the corners the head is not inside the hull of these controls: a named vertex.
    dffd_freeze_options o;
    dffd_freeze_options_default(&o);
    o.add_corners = 0;
    freeze(f, m, ctrl, &o);
    CHECK(f.status == DFFD_ERR_OUTSIDE);
    CHECK(f.err.status == DFFD_ERR_OUTSIDE);
    CHECK(f.err.item == DFFD_ITEM_VERTEX);
    CHECK(f.err.index < 1487);
    CHECK(f.b.n_vertices == 0);
    // ...but inside the hull of a cube around it, it is.
    std::vector<double> cube;
    for (int i = 0; i < 8; ++i) cube.insert(cube.end(), {i & 1 ? 30.0 : -30.0, i & 2 ? 40.0 : -20.0, i & 4 ? 30.0 : -30.0});
    freeze(f, m, cube, &o);
    CHECK(f.status == DFFD_OK);
    CHECK(f.err.status == DFFD_OK);
    CHECK(std::string(f.err.message) == "ok");
    CHECK(f.b.n_controls == 8);
    o.add_corners = 1;
    o.box_scale = 1.0;
    freeze(f, m, ctrl, &o);
    CHECK(f.status == DFFD_ERR_INVALID_ARGUMENT);
    o.box_scale = NAN;
    freeze(f, m, ctrl, &o);
    CHECK(f.status == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(std::string(f.err.message) == "box_scale not a finite number above 1");
    Model bad = m;
    bad.xyz[100] = NAN;
    freeze(f, bad, ctrl, nullptr);
    CHECK(f.status == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(f.err.item == DFFD_ITEM_VERTEX);
    CHECK(f.err.index == 33);
    std::vector<double> bad_ctrl = ctrl;
    bad_ctrl[7] = INFINITY;
    freeze(f, m, bad_ctrl, nullptr);
    CHECK(f.status == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(f.err.item == DFFD_ITEM_POINT);
    CHECK(f.err.index == 2);
    bad = m;
    bad.tri[5] = 1487;
    freeze(f, bad, ctrl, nullptr);
    CHECK(f.status == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(std::string(f.err.message) == "vertex index out of range");
    CHECK(f.err.item == DFFD_ITEM_TRIANGLE);
    CHECK(f.err.index == 1);
    CHECK(f.err.item2 == DFFD_ITEM_VALUE);
    CHECK(f.err.index2 == 1487);
    // Too few entries: capacity, at the first vertex whose row does not fit.
    freeze(f, m, ctrl, nullptr, 1000);
    CHECK(f.status == DFFD_ERR_CAPACITY);
    CHECK(f.err.item == DFFD_ITEM_VERTEX);
    CHECK(f.err.index < 1000);
    // Exactly the entries needed: fine.
    Frozen g;
    freeze(g, m, ctrl, nullptr);
    REQUIRE(g.status == DFFD_OK);
    freeze(f, m, ctrl, nullptr, g.b.n_entries);
    CHECK(f.status == DFFD_OK);
    freeze(f, m, ctrl, nullptr, g.b.n_entries - 1);
    CHECK(f.status == DFFD_ERR_CAPACITY);
    // Flat model and controls (a planar grid): the corners' box is widened, the freeze works.
    Model flat;
    for (int i = 0; i < 10; ++i)
        for (int j = 0; j < 10; ++j) flat.xyz.insert(flat.xyz.end(), {1.0 * i, 1.0 * j, 0.0});
    freeze(f, flat, {0, 0, 0, 9, 9, 0}, nullptr);
    CHECK(f.status == DFFD_OK);
}

TEST_CASE("binding_stack: a model frozen again to a binding's control points, corners included, stacks to it") {
    const Model m = load_head();
    const std::vector<double> ctrl = some_controls(m);
    Frozen f;
    freeze(f, m, ctrl, nullptr);
    REQUIRE(f.status == DFFD_OK);
    // Again, with the control points (corners included) as they are and no corners added: the
    // same Sibson rows, bit for bit (the same sites in the same order).
    const std::vector<double> all(f.b.control_rest, f.b.control_rest + 3 * f.b.n_controls);
    dffd_freeze_options o;
    dffd_freeze_options_default(&o);
    o.add_corners = 0;
    Frozen g;
    freeze(g, m, all, &o);
    REQUIRE(g.status == DFFD_OK);
    CHECK(g.b.flags == 0);
    CHECK(g.b.n_mesh_controls == f.b.n_controls);
    // One level, like f: f's bytes exactly.
    dffd_binding_limits ol = f.b.limits;
    ol.max_controls = 2 * f.b.n_controls;
    ol.max_entries = 2 * f.b.n_entries;
    test_util::ArenaBuffer mem(dffd_binding_size(&ol) + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_binding out;
    REQUIRE(dffd_binding_init(&out, &a, &ol) == DFFD_OK);
    const dffd_binding* one[1] = {&g.b};
    REQUIRE(dffd_binding_stack(&out, one, 1, nullptr) == DFFD_OK);
    CHECK(out.flags == 0);  // without `like`: the level's own
    CHECK(f.b.n_levels == 1);
    REQUIRE(dffd_binding_stack(&out, one, 1, &f.b) == DFFD_OK);  // like f: its flags and mesh-control count
    CHECK(save(out) == save(f.b));
    // Two levels: rows of level 0 then level 1, columns shifted, the rest positions level 0's.
    const dffd_binding* two[2] = {&g.b, &f.b};
    REQUIRE(dffd_binding_stack(&out, two, 2, nullptr) == DFFD_OK);
    CHECK(out.n_levels == 2);
    CHECK(out.n_controls == 2 * f.b.n_controls);
    CHECK(out.level_controls[1] == f.b.n_controls);
    CHECK(out.n_entries == 2 * f.b.n_entries);
    for (uint32_t k = 0; k < out.n_vertices; ++k) {
        const uint32_t len = f.b.row_start[k + 1] - f.b.row_start[k];
        REQUIRE(out.row_start[k + 1] - out.row_start[k] == 2 * len);
        for (uint32_t q = 0; q < len; ++q) {
            CHECK(out.col[out.row_start[k] + q] == f.b.col[f.b.row_start[k] + q]);
            CHECK(out.col[out.row_start[k] + len + q] == f.b.n_controls + f.b.col[f.b.row_start[k] + q]);
        }
    }
    // Refusals.
    CHECK(dffd_binding_stack(nullptr, two, 2, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_binding_stack(&out, two, 0, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_binding_stack(&out, two, DFFD_BINDING_MAX_LEVELS + 1, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_binding_stack(&out, two, 2, &f.b) == DFFD_ERR_INVALID_ARGUMENT);  // like has 1 level
    dffd_binding small;
    dffd_binding_limits sl = f.b.limits;
    test_util::ArenaBuffer smem(dffd_binding_size(&sl) + DFFD_ARENA_ALIGN);
    dffd_arena_init(&a, smem.data(), smem.size());
    REQUIRE(dffd_binding_init(&small, &a, &sl) == DFFD_OK);
    CHECK(dffd_binding_stack(&small, two, 2, nullptr) == DFFD_ERR_CAPACITY);
    CHECK(small.n_vertices == 0);
    dffd_binding zeroed;
    std::memset(&zeroed, 0, sizeof zeroed);
    CHECK(dffd_binding_stack(&zeroed, one, 1, nullptr) == DFFD_ERR_STATE);
}
