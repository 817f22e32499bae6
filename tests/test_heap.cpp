// No heap allocation in the core: every module's init and run, on the bundled head, counted by
// platform/host/heap_count.cpp (every malloc, calloc, realloc, aligned allocation and operator
// new of the program, through the linker's --wrap). The fit has its own checks in test_fit.cpp; here the
// Delaunay triangulation, Sibson coordinates, freeze, deform, the binding file, the
// closest-point structure and ICP, on one thread and on a pool of two workers.
#include <doctest/doctest.h>

#include <cstring>
#include <vector>

#include "dffd/align.h"
#include "dffd/closest.h"
#include "dffd/delaunay.h"
#include "dffd/dffd.h"
#include "dffd/patches.h"
#include "dffd/platform.h"
#include "dffd/sibson.h"
#include "dffd/simplify.h"
#include "dffd/heap_count.h"
#include "test_util.h"

namespace {

struct Head {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
    uint32_t n() const { return (uint32_t)(xyz.size() / 3); }
    uint32_t nt() const { return (uint32_t)(tri.size() / 3); }
};

Head load_head() {
    Head h;
    REQUIRE(test_util::read_obj(DFFD_DATA_DIR "/head_cgal.obj", h.xyz, h.tri));
    return h;
}

// One buffer for an arena, allocated before the counting starts.
struct Buffer {
    std::vector<unsigned char> bytes;
    dffd_arena a{};
    explicit Buffer(size_t n) : bytes(n + DFFD_ARENA_ALIGN) { dffd_arena_init(&a, bytes.data(), bytes.size()); }
};

uint64_t count() { return dffd_platform_heap_allocations(); }

}  // namespace

TEST_CASE("the counter counts (so the checks below can fail)") {
    const uint64_t before = count();
    std::vector<int>* v = new std::vector<int>(5);
    void* volatile p = std::malloc(10);  // volatile: the compiler may not drop the pair
    CHECK(count() >= before + 3);  // the new, the vector's storage, the malloc
    std::free(p);
    delete v;
}

TEST_CASE("no heap allocation: Delaunay, Sibson, freeze, deform, binding save and load") {
    const Head h = load_head();
    test_util::Rng r(7);
    std::vector<double> sites;  // 60 points in the head's box, as a control set
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = h.xyz[k];
    for (size_t i = 0; i < h.xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], h.xyz[i + k]);
            hi[k] = std::max(hi[k], h.xyz[i + k]);
        }
    for (int i = 0; i < 60; ++i)
        for (int k = 0; k < 3; ++k) sites.push_back(lo[k] + (hi[k] - lo[k]) * r.uniform());

    dffd_delaunay_limits dl;
    dffd_delaunay_limits_default(&dl, h.n());
    Buffer dmem(dffd_delaunay_size(&dl));
    const dffd_binding_limits bl{h.n(), 68, h.n() * 68, h.nt()};
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    Buffer bmem(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + DFFD_ARENA_ALIGN);
    std::vector<double> dP(3 * 68), out(h.xyz.size());
    for (size_t i = 0; i < dP.size(); ++i) dP[i] = 0.01 * r.normal();
    std::vector<unsigned char> file(8u << 20), file2(8u << 20);
    dffd_binding b2{};
    Buffer b2mem(dffd_binding_size(&bl));

    const uint64_t before = count();
    dffd_delaunay dt;
    REQUIRE(dffd_delaunay_init(&dt, &dmem.a, &dl) == DFFD_OK);
    REQUIRE(dffd_delaunay_build(&dt, h.xyz.data(), h.n()) == DFFD_OK);
    dffd_binding b;
    dffd_sibson s;
    REQUIRE(dffd_binding_init(&b, &bmem.a, &bl) == DFFD_OK);
    REQUIRE(dffd_sibson_init(&s, &bmem.a, &sl) == DFFD_OK);
    REQUIRE(dffd_freeze(&b, &s, h.xyz.data(), h.n(), h.tri.data(), h.nt(), sites.data(), 60, nullptr, nullptr) ==
            DFFD_OK);
    REQUIRE(dffd_deform(&b, dP.data(), out.data()) == DFFD_OK);
    double q[3];
    REQUIRE(dffd_deform_point(&s, dP.data(), h.xyz.data(), q) == DFFD_OK);
    size_t written = 0;
    REQUIRE(dffd_binding_save(&b, file.data(), file.size(), &written) == DFFD_OK);
    dffd_error e;
    REQUIRE(dffd_binding_init(&b2, &b2mem.a, &bl) == DFFD_OK);
    REQUIRE(dffd_binding_load(&b2, file.data(), written, &e) == DFFD_OK);
    const uint64_t during = count() - before;
    CHECK(during == 0);
    size_t written2 = 0;
    REQUIRE(dffd_binding_save(&b2, file2.data(), file2.size(), &written2) == DFFD_OK);
    CHECK(written2 == written);
    CHECK(std::memcmp(file.data(), file2.data(), written) == 0);
}

TEST_CASE("no heap allocation: closest points and ICP, on one thread and on two workers") {
    const Head h = load_head();
    test_util::Rng r(11);
    std::vector<double> pts;  // the head's vertices moved a little, and some points off it
    for (size_t i = 0; i < h.xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) pts.push_back(h.xyz[i + k] + 0.02 * r.normal());
    const uint32_t np = (uint32_t)(pts.size() / 3);
    const dffd_closest_limits cl{h.n(), h.nt()};
    Buffer cmem(dffd_closest_size(&cl));
    std::vector<dffd_closest_hit> hits(64);
    std::vector<uint32_t> hints(64, DFFD_CLOSEST_NONE);
    for (uint32_t workers : {1u, 2u}) {
        CAPTURE(workers);
        dffd_platform_pool* pool = workers > 1 ? dffd_platform_pool_create(workers) : nullptr;
        const dffd_parallel par = dffd_platform_pool_parallel(pool);
        const dffd_icp_limits il{np, h.n(), h.nt(), workers};
        Buffer imem(dffd_icp_size(&il));
        dffd_icp_options o;
        dffd_icp_options_default(&o);
        o.parallel = pool ? &par : nullptr;
        dffd_similarity T;
        dffd_align_report rep;
        dffd_arena_init(&cmem.a, cmem.bytes.data(), cmem.bytes.size());

        const uint64_t before = count();
        dffd_closest c;
        REQUIRE(dffd_closest_init(&c, &cmem.a, &cl) == DFFD_OK);
        REQUIRE(dffd_closest_build_parallel(&c, h.xyz.data(), h.n(), h.tri.data(), h.nt(), o.parallel, workers) ==
                DFFD_OK);
        dffd_closest_hit hit;
        REQUIRE(dffd_closest_query(&c, pts.data(), DFFD_CLOSEST_NONE, &hit) == DFFD_OK);
        REQUIRE(dffd_closest_query_batch(&c, 64, pts.data(), hints.data(), hits.data(), nullptr) == DFFD_OK);
        REQUIRE(dffd_closest_refit_parallel(&c, h.xyz.data(), h.n(), h.tri.data(), h.nt(), o.parallel, workers) ==
                DFFD_OK);
        dffd_icp icp;
        REQUIRE(dffd_icp_init(&icp, &imem.a, &il) == DFFD_OK);
        REQUIRE(dffd_icp_run(&icp, h.xyz.data(), h.n(), h.tri.data(), h.nt(), pts.data(), np, &o, nullptr, &T,
                             &rep) == DFFD_OK);
        const uint64_t during = count() - before;
        CHECK(during == 0);
        dffd_platform_pool_destroy(pool);
    }
}

TEST_CASE("no heap allocation: the automatic control mesh") {
    const Head h = load_head();
    const dffd_simplify_limits sl{h.n(), h.nt()};
    Buffer mem(dffd_simplify_size(&sl));
    dffd_simplify_options so;
    dffd_simplify_options_default(&so);
    so.target_vertices = 60;
    const uint64_t before = count();
    dffd_simplify s;
    REQUIRE(dffd_simplify_init(&s, &mem.a, &sl) == DFFD_OK);
    REQUIRE(dffd_simplify_run(&s, h.xyz.data(), h.n(), h.tri.data(), h.nt(), &so, nullptr) == DFFD_OK);
    CHECK(count() - before == 0);
    CHECK(s.n_out_vertices == 60);
}

TEST_CASE("no heap allocation: the patches of a raw cloud") {
    test_util::Rng r(3);
    std::vector<double> xyz;
    for (int i = 0; i < 20000; ++i) xyz.insert(xyz.end(), {r.uniform(), r.uniform(), 0.05 + 0.002 * r.normal()});
    const dffd_patches_limits pl{20000, 20000};
    Buffer mem(dffd_patches_size(&pl));
    dffd_patches_options o;
    dffd_patches_options_default(&o);
    o.cell = 0.1;
    const uint64_t before = count();
    dffd_patches p;
    REQUIRE(dffd_patches_init(&p, &mem.a, &pl) == DFFD_OK);
    REQUIRE(dffd_patches_run(&p, xyz.data(), 20000, &o) == DFFD_OK);
    CHECK(count() - before == 0);
    CHECK(p.n_out > 0);
}
