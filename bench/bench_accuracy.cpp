// Accuracy benchmark: the fit's convergence on a head scenario with a known truth, iteration by
// iteration. Two experiments, the same columns:
//
//   bench_accuracy --experiment lambda [--lambdas 1,2,5,10] [--controls 60]
//       Ilic & Fua ECCV 2002, Fig. 6(a): the median data-to-model distance against the outer
//       iteration (0 = the start) for each lambda, and the RMS distance of the model's vertices to
//       the truth's, which the paper could not show (it had no truth).
//   bench_accuracy --experiment controls [--controls 30,60,120,240] [--lambdas 1]
//       The same against the number of control points (the paper found that more did not help).
//
//   common: [--observations N] (default 10^4) [--iterations I] (default 10) [--quick]
//
// The scenario is bench_fit's: the generic head warped by a smooth field (3% of its size L), sampled
// with noise 0.5% L, 20% outliers, the back missing, no misalignment (so the fit alone is seen).
// Rows are deterministic: the same numbers on every run and machine (no timing but seconds_total).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/fit.h"
#include "fit_problem.h"

#ifndef DFFD_BENCH_DATA_DIR
#define DFFD_BENCH_DATA_DIR "data"
#endif

namespace {

struct Trace {
    const bench::FitScenario* s = nullptr;
    const dffd_fit* f = nullptr;
    std::vector<double> vertex_rms;  // after each iteration
    std::vector<double> verts;
};

void on_iteration(void* user, uint32_t, const dffd_fit_iteration*) {
    Trace* t = (Trace*)user;
    bench::fit_vertices(t->f, &t->s->binding, t->verts);  // S after this iteration's solve
    t->vertex_rms.push_back(bench::vertex_rms_to_truth(*t->s, t->verts));
}


}  // namespace

int main(int argc, char** argv) {
    std::string experiment = "lambda";
    std::vector<uint32_t> controls;
    std::vector<double> lambdas;
    uint32_t n = 10000, iterations = 10;
    bool quick = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--experiment") && i + 1 < argc) experiment = argv[++i];
        else if (!std::strcmp(argv[i], "--controls") && i + 1 < argc) controls = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--lambdas") && i + 1 < argc) lambdas = bench::parse_doubles(argv[++i]);
        else if (!std::strcmp(argv[i], "--observations") && i + 1 < argc) n = (uint32_t)std::atol(argv[++i]);
        else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = (uint32_t)std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--quick")) quick = true;
        else {
            std::fprintf(stderr,
                         "usage: %s [--experiment lambda|controls] [--controls n1,n2,...] [--lambdas l1,l2,...]"
                         " [--observations N] [--iterations I] [--quick]\n",
                         argv[0]);
            return 2;
        }
    }
    if (experiment != "lambda" && experiment != "controls") {
        std::fprintf(stderr, "bench_accuracy: unknown experiment '%s'\n", experiment.c_str());
        return 2;
    }
    if (controls.empty())
        controls = experiment == "lambda" ? std::vector<uint32_t>{60} : std::vector<uint32_t>{30, 60, 120, 240};
    if (lambdas.empty()) lambdas = experiment == "lambda" ? std::vector<double>{1, 2, 5, 10} : std::vector<double>{1};
    if (quick) {
        if (iterations > 4) iterations = 4;
        if (n > 2000) n = 2000;
    }
    if (n == 0 || iterations < 1 || iterations > DFFD_FIT_MAX_ITERATIONS) return 2;
    for (double l : lambdas)
        if (!(l >= 0.0)) return 2;

    std::printf("%s\n", bench::header_line().c_str());
    std::printf("# experiment %s: the generic head's fit to a scan of the head warped by a smooth field (0.03 L), noise"
                " 0.005 L, 20%% outliers, back missing, no misalignment; %u observations, %u outer iterations, robust"
                " weights exp; L = the model's bounding-box diagonal\n",
                experiment.c_str(), n, iterations);
    std::printf(
        "# iteration 0: the start; row k: after k outer iterations. median_distance, rms_distance: data-to-model"
        " distances at the attachment (input units); vertex_rms: RMS distance of the model's vertices to the"
        " truth's; *_over_L: divided by L; seconds_total: the whole fit of `iterations` iterations\n");
    std::printf("experiment,controls,mesh_controls,lambda,observations,iteration,median_distance,rms_distance,"
                "vertex_rms,median_over_L,vertex_rms_over_L,cost_after,arena_bytes,seconds_total\n");
    std::fflush(stdout);
    std::vector<unsigned char> mem;
    for (uint32_t c : controls) {
        bench::FitScenario s;
        std::string err;
        if (!bench::make_fit_scenario(DFFD_BENCH_DATA_DIR "/head_cgal.obj", c, n, s, err)) {
            std::fprintf(stderr, "%s\n", err.c_str());
            return 1;
        }
        const dffd_binding* b = &s.binding;
        const uint32_t nct = (uint32_t)(s.control_tri.size() / 3);
        dffd_fit_limits fl{b->n_vertices, b->n_triangles, b->n_controls, nct, n, 0, 0, 1, bench::envelope_blocks(s), 0};
        mem.assign(dffd_fit_size(&fl) + DFFD_ARENA_ALIGN, 0);
        std::vector<double> disp(3 * (size_t)b->n_controls), verts(3 * (size_t)b->n_vertices);
        for (double lambda : lambdas) {
            dffd_arena a;
            dffd_arena_init(&a, mem.data(), mem.size());
            dffd_fit f;
            Trace t;
            t.s = &s;
            t.f = &f;
            dffd_fit_options o;
            dffd_fit_options_default(&o);
            o.kernel = DFFD_FIT_KERNEL_EXP;  // the paper's weights (what Ceres is given; the core's default is the robust kernel)
            o.fold_guard = DFFD_FIT_FOLDS_ALLOW;  // and its unguarded steps
            o.isolated_factor = 0;                // and every attractor attached
            o.lambda = lambda;
            o.iterations = iterations;
            o.progress = on_iteration;
            o.progress_user = &t;
            dffd_fit_report rep;
            dffd_fit_data data;
            dffd_fit_data_default(&data);
            data.points = s.scan.data();
            data.n_points = n;
            const double t0 = bench::now();
            dffd_status st = dffd_fit_init(&f, &a, &fl);
            if (st == DFFD_OK)
                st = dffd_fit_run(&f, b, s.control_tri.data(), nct, &data, &o, disp.data(), verts.data(), &rep);
            const double seconds = bench::now() - t0;
            if (st != DFFD_OK || t.vertex_rms.size() != iterations) {
                std::fprintf(stderr, "fit failed (%u controls, lambda %g): %s\n", c, lambda, dffd_status_str(st));
                return 1;
            }
            if (bench::vertex_rms_to_truth(s, verts) != t.vertex_rms.back()) {
                std::fprintf(stderr, "bench_accuracy: the traced state is not the fit's output\n");
                return 1;
            }
            std::vector<double> rest(b->rest, b->rest + 3 * (size_t)b->n_vertices);
            for (uint32_t k = 0; k <= iterations; ++k) {
                const double med = k < iterations ? rep.it[k].median_distance : rep.median_final;
                const double rms = k < iterations ? rep.it[k].rms_distance : rep.rms_final;
                const double vr = k == 0 ? bench::vertex_rms_to_truth(s, rest) : t.vertex_rms[k - 1];
                const double cost = k == 0 ? rep.it[0].cost_before : rep.it[k - 1].cost_after;
                std::printf("%s,%u,%u,%g,%u,%u,%.6g,%.6g,%.6g,%.6g,%.6g,%.9g,%zu,%.4f\n", experiment.c_str(),
                            b->n_controls, b->n_mesh_controls, lambda, n, k, med, rms, vr, med / s.L, vr / s.L, cost,
                            a.high_water, seconds);
            }
            std::fflush(stdout);
        }
    }
    return 0;
}
