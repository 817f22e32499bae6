// Freeze benchmark. Three experiments, one CSV each (same columns):
//
//   bench_freeze [--experiment paper] [--controls 30,60,120]
//       The bundled generic head (1487 vertices) frozen to automatic control meshes of 30, 60 and
//       120 vertices (+ the 8 corners), as in Ilic & Fua's timing (65 s on a 300 MHz R12000 for
//       their head), and, when built with CGAL (bench_freeze_cgal), CGAL 5.5's Sibson
//       coordinates of the same vertices with respect to the same control points, the two
//       interleaved repeat by repeat.
//   bench_freeze --experiment model [--levels 5]
//       Freeze time against the model's size: the head subdivided 0..levels times (1487 to
//       1.5 million vertices at 5), the same 60-vertex control mesh. CGAL beside ours up to 10^5
//       vertices.
//   bench_freeze --experiment controls [--controls 8,30,100,...]
//       Freeze time against the number of control points: the head (1487 vertices) frozen to
//       control meshes of 0 to 10^4 vertices (+ 8 corners; "8" is the corners alone), made by
//       simplifying the head (below 300) or the head subdivided twice and smoothed (23.7k
//       vertices), so that there are more control points than model vertices at the top. CGAL
//       beside ours. --flat: the subdivided head not smoothed (control points in the planes of
//       the head's facets, a degenerate stress case).
//
//   common: [--repeats R] (at most R timed runs per case, at least 3; fewer for slow cases)
//           [--quick] (fewer cases and repeats)
//
// The binding is sized exactly (its entries counted by an untimed freeze first), so arena_bytes
// is what a caller who knows the problem has to give: binding + Sibson workspace.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/dffd.h"
#include "dffd/io/mesh.h"

#ifdef DFFD_WITH_CGAL
namespace bench {
struct CgalSibson;
CgalSibson* cgal_sibson_build(const std::vector<double>& sites, double* seconds, size_t* bytes);
double cgal_sibson_queries(CgalSibson* c, const std::vector<double>& queries, uint64_t* neighbors,
                           uint32_t* max_neighbors, uint64_t* outside);
void cgal_sibson_free(CgalSibson* c);
const char* cgal_sibson_version();
}  // namespace bench
#endif

#ifndef DFFD_BENCH_DATA_DIR
#define DFFD_BENCH_DATA_DIR "data"
#endif

namespace {

const double kPaperSeconds = 65.0;  // Ilic & Fua 2002, section 4.4: their head's freeze

struct Case {
    const dffd_io::Mesh* model;
    std::vector<double> control;  // mesh control points (the corners are added by dffd_freeze)
};

struct Binder {
    std::vector<unsigned char> mem;
    dffd_binding_limits bl{};
    dffd_sibson_limits sl{};
    dffd_binding b{};
    dffd_sibson s{};
    size_t high_water = 0;

    dffd_status freeze(const Case& c) {
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        const uint32_t n = (uint32_t)c.model->vertex_count(), nt = (uint32_t)c.model->triangle_count();
        dffd_status st = dffd_binding_init(&b, &a, &bl);
        if (st == DFFD_OK) st = dffd_sibson_init(&s, &a, &sl);
        if (st == DFFD_OK)
            st = dffd_freeze(&b, &s, c.model->xyz.data(), n, c.model->tri.data(), nt, c.control.data(),
                             (uint32_t)(c.control.size() / 3), nullptr, nullptr);
        high_water = a.high_water;
        return st;
    }
    void size(const Case& c, uint64_t entries) {
        bl = dffd_binding_limits{(uint32_t)c.model->vertex_count(), (uint32_t)(c.control.size() / 3) + 8,
                                 (uint32_t)entries, (uint32_t)c.model->triangle_count()};
        dffd_freeze_sibson_limits(&sl, &bl);
        mem.assign(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN, 0);
    }
    // Counts the entries with an untimed freeze (growing the guess), then sizes exactly.
    bool plan(const Case& c, std::string& err) {
        uint64_t guess = 24 * (uint64_t)c.model->vertex_count();
        for (;;) {
            size(c, guess);
            const dffd_status st = freeze(c);
            if (st == DFFD_OK) break;
            if (st != DFFD_ERR_CAPACITY || guess >= 0x7fffffffu) {
                err = std::string("freeze failed: ") + dffd_status_str(st);
                return false;
            }
            guess = guess * 2 > 0x7fffffffu ? 0x7fffffffu : guess * 2;
        }
        size(c, b.n_entries);
        return true;
    }
};

void print_row(const char* impl, const char* experiment, uint32_t n, uint32_t controls, uint32_t mesh_controls,
               const std::vector<double>& t, const Binder* ours, double ratio_cgal, bool paper) {
    const bench::Stats st = bench::summarize(t);
    std::printf("%s,%s,%u,%u,%u,%zu,%.4f,%.4f,%.4f", impl, experiment, n, controls, mesh_controls, t.size(),
                1e3 * st.median, 1e3 * st.min, 1e3 * st.max);
    if (ours) {
        std::printf(",%u,%zu,%.1f,", ours->b.n_entries, ours->high_water, (double)ours->high_water / n);
        if (ratio_cgal > 0.0) std::printf("%.3f", ratio_cgal);
        std::printf(",");
        if (paper) std::printf("%.0f", kPaperSeconds / st.median);
        std::printf("\n");
    } else {
        std::printf(",,,,,\n");
    }
}

// Times one case: ours and (when built in and wanted) CGAL's, interleaved; prints the rows.
bool run_case(const char* experiment, const Case& c, int max_repeats, bool with_peer, bool paper,
              std::string& err) {
    Binder bd;
    if (!bd.plan(c, err)) return false;
    const uint32_t n = (uint32_t)c.model->vertex_count();
    double t0 = bench::now();
    if (bd.freeze(c) != DFFD_OK) {  // warm, and the repeats' estimate
        err = "freeze failed";
        return false;
    }
    double first = bench::now() - t0;
    std::vector<double> ours, peer;
#ifdef DFFD_WITH_CGAL
    auto run_peer = [&]() {
        const std::vector<double> sites(bd.b.control_rest, bd.b.control_rest + 3 * (size_t)bd.b.n_controls);
        double build_s = 0;
        size_t peer_bytes = 0;
        uint64_t nb = 0, outside = 0;
        uint32_t maxn = 0;
        bench::CgalSibson* cg = bench::cgal_sibson_build(sites, &build_s, &peer_bytes);
        const double q = bench::cgal_sibson_queries(cg, c.model->xyz, &nb, &maxn, &outside);
        bench::cgal_sibson_free(cg);
        return build_s + q;
    };
    if (with_peer) first += run_peer();
#else
    (void)with_peer;
#endif
    const int repeats = bench::repeats_for(first, 2.0, 3, max_repeats);
    for (int r = 0; r < repeats; ++r) {
        t0 = bench::now();
        const dffd_status st = bd.freeze(c);
        const double t1 = bench::now();
        if (st != DFFD_OK) {
            err = std::string("freeze failed: ") + dffd_status_str(st);
            return false;
        }
        ours.push_back(t1 - t0);
#ifdef DFFD_WITH_CGAL
        if (with_peer) peer.push_back(run_peer());
#endif
    }
    const uint32_t m = (uint32_t)(c.control.size() / 3);
    double ratio = 0.0;
    if (!peer.empty()) {
        ratio = bench::summarize(peer).median / bench::summarize(ours).median;
        print_row("cgal", experiment, n, m + 8, m, peer, nullptr, 0.0, false);
    }
    print_row("dffd", experiment, n, m + 8, m, ours, &bd, ratio, paper);
    std::fflush(stdout);
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    int repeats = 21;
    bool quick = false;
    std::string experiment = "paper";
    std::vector<uint32_t> controls;
    uint32_t levels = 5;
    bool flat = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--controls") && i + 1 < argc) controls = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--experiment") && i + 1 < argc) experiment = argv[++i];
        else if (!std::strcmp(argv[i], "--levels") && i + 1 < argc) levels = (uint32_t)std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--quick")) quick = true;
        else if (!std::strcmp(argv[i], "--flat")) flat = true;
        else {
            std::fprintf(stderr,
                         "usage: %s [--experiment paper|model|controls] [--controls n1,n2,...] [--levels L]"
                         " [--repeats R] [--quick] [--flat]\n",
                         argv[0]);
            return 2;
        }
    }
    if (experiment != "paper" && experiment != "model" && experiment != "controls") {
        std::fprintf(stderr, "bench_freeze: unknown experiment '%s'\n", experiment.c_str());
        return 2;
    }
    if (quick) {
        repeats = repeats < 5 ? repeats : 5;
        if (levels > 2) levels = 2;
    }
    if (repeats < 1 || levels > 7) return 2;
    if (controls.empty()) {
        if (experiment == "controls")
            controls = quick ? std::vector<uint32_t>{0, 100, 1000}
                             : std::vector<uint32_t>{0, 30, 100, 300, 1000, 3000, 10000};
        else if (experiment == "paper")
            controls = {30, 60, 120};
        else
            controls = {60};
    }
    for (uint32_t& k : controls) k = k >= 8 && experiment == "controls" ? k - 8 : k;  // "8" = corners only

    dffd_io::Mesh head;
    std::string err;
    if (!dffd_io::read_mesh(DFFD_BENCH_DATA_DIR "/head_cgal.obj", head, err)) {
        std::fprintf(stderr, "%s\n", err.c_str());
        return 1;
    }
    std::printf("%s\n", bench::header_line().c_str());
#ifdef DFFD_WITH_CGAL
    std::printf("# peer: CGAL %s sibson_natural_neighbor_coordinates_3 (Epick) of the same vertices, in mesh"
                " order, with respect to the same control points (the corners dffd adds included);"
                " time = triangulation + queries\n",
                bench::cgal_sibson_version());
#else
    std::printf("# peer: CGAL not built in (libcgal-dev missing): its rows are skipped\n");
#endif
    std::printf(
        "# paper: Ilic & Fua ECCV 2002: 65 s for their head's freeze (1396 vertices) on a 300 MHz SGI R12000\n");
    if (experiment == "paper")
        std::printf("# experiment paper: the generic head (%zu vertices) frozen to automatic control meshes\n",
                    head.vertex_count());
    else if (experiment == "model")
        std::printf("# experiment model: the head subdivided 0..%u times (midpoints), frozen to the same %u-vertex"
                    " control mesh (+ 8 corners); CGAL up to 1e5 vertices\n",
                    levels, controls[0]);
    else
        std::printf("# experiment controls: the head (%zu vertices) frozen to control meshes simplified from the head"
                    " itself (below 300 controls) or from the head subdivided twice (23.7k vertices)%s; controls ="
                    " mesh controls + the 8 corners\n",
                    head.vertex_count(), flat ? ", not smoothed (--flat: control points in the head's facet planes)"
                                              : " and smoothed once");
    std::printf("# arena_bytes: high-water mark of one arena holding the binding (sized exactly) and the Sibson"
                " workspace; bytes_per_vertex = arena_bytes / vertices\n");
    std::printf("impl,experiment,vertices,controls,mesh_controls,repeats,median_ms,min_ms,max_ms,entries,arena_bytes,"
                "bytes_per_vertex,speedup_vs_cgal,speedup_vs_paper\n");
    std::fflush(stdout);

    if (experiment == "paper" || experiment == "controls") {
        // Below 300 control points they are simplified from the head itself (simplifying a dense
        // mesh to very few vertices gets stuck above its target), from 300 on from the head
        // subdivided twice and smoothed (--flat: not smoothed, so that the control points lie in
        // the planes of the head's facets, the model's vertices among them: a degenerate stress
        // case for the predicates).
        dffd_io::Mesh fine = head;
        if (experiment == "controls") {
            fine = bench::subdivide(bench::subdivide(head));
            if (!flat) fine = bench::smooth(fine);
        }
        for (uint32_t k : controls) {
            Case c{&head, {}};
            std::vector<uint32_t> tri;
            if (k > 0 && !bench::control_mesh(k + 8 >= 300 ? fine : head, k, c.control, tri, err)) {
                std::fprintf(stderr, "%s\n", err.c_str());
                return 1;
            }
            if (!run_case(experiment.c_str(), c, repeats, true, experiment == "paper", err)) {
                std::fprintf(stderr, "%s\n", err.c_str());
                return 1;
            }
        }
        return 0;
    }
    Case c{&head, {}};
    std::vector<uint32_t> tri;
    if (!bench::control_mesh(head, controls[0], c.control, tri, err)) {
        std::fprintf(stderr, "%s\n", err.c_str());
        return 1;
    }
    dffd_io::Mesh model = head;
    for (uint32_t level = 0; level <= levels; ++level) {
        if (level > 0) model = bench::subdivide(model);
        c.model = &model;
        if (!run_case("model", c, repeats, model.vertex_count() <= 100000, false, err)) {
            std::fprintf(stderr, "%s\n", err.c_str());
            return 1;
        }
    }
    return 0;
}
