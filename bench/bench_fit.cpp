// Fit benchmark (Ilic & Fua ECCV 2002, Fig. 6(b)): fit time of the generic head (1487 vertices,
// an automatic control mesh of about 60 vertices + 8 corners) against the number of observations,
// 3 outer iterations, lambda 1, with the arena bytes; and, when built with Ceres Solver
// (bench_fit_ceres), the same problem (same attachments, residuals, Jacobians and outer
// iterations) with each linearised problem solved by Ceres' Levenberg-Marquardt, interleaved in
// the same process, with the time ratio and both final costs. Prints CSV.
//
//   bench_fit [--quick] [--repeats R] [--controls N] [--lambda L] [--iterations I]
//             [--sizes n1,n2,...] [--ceres-solver DENSE_NORMAL_CHOLESKY|DENSE_QR|SPARSE_NORMAL_CHOLESKY]
//             [--ceres-iterations N]   (Ceres' LM iterations per outer iteration, default 20)
//             [--threads t1,t2,...]    (workers, default 1: each count gets its rows, Ceres too)
//             [--subdivide K]          (the head split 1-to-4 K times first: more controls than 1487)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/fit.h"
#include "dffd/platform.h"
#include "fit_problem.h"
#ifdef DFFD_WITH_CERES
#include "ceres_fit.h"
#endif

#ifndef DFFD_BENCH_DATA_DIR
#define DFFD_BENCH_DATA_DIR "data"
#endif

namespace {

struct OurRun {
    double seconds = 0, cost = 0, median = 0;
    double attach = 0, assemble = 0, lm = 0;  // the report's phase times, summed over the iterations
    uint32_t lm_steps = 0;
    std::vector<double> state;
};


// --no-final-figures: neither side runs the closest-point pass after the last iteration.
int g_final_figures = 1;

// blocks: the scenario's envelope (bench::envelope_blocks).
bool run_ours(const bench::FitScenario& s, uint64_t blocks, const double* pts, uint32_t n, double lambda,
              uint32_t iterations, const dffd_parallel* par, std::vector<unsigned char>& mem, size_t* arena_bytes,
              OurRun& out) {
    const dffd_binding* b = &s.binding;
    dffd_fit_limits fl{b->n_vertices, b->n_triangles, b->n_controls, (uint32_t)(s.control_tri.size() / 3), n, 0, 0,
                       par ? par->workers : 1, blocks, 0};
    const size_t bytes = dffd_fit_size(&fl);
    if (mem.size() < bytes + DFFD_ARENA_ALIGN) mem.resize(bytes + DFFD_ARENA_ALIGN);
    std::vector<double> disp(3 * (size_t)b->n_controls), verts(3 * (size_t)b->n_vertices);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_EXP;  // the paper's weights (what Ceres is given; the core's default is the robust kernel)
    o.fold_guard = DFFD_FIT_FOLDS_ALLOW;  // and its unguarded steps
    o.isolated_factor = 0;                // and every attractor attached
    o.lambda = lambda;
    o.iterations = iterations;
    o.final_figures = g_final_figures;
    o.parallel = par;
    o.clock = [](void*) { return bench::now(); };
    dffd_fit_report rep;
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = pts;
    data.n_points = n;
    const double t0 = bench::now();
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    dffd_fit f;
    dffd_status st = dffd_fit_init(&f, &a, &fl);
    if (st == DFFD_OK)
        st = dffd_fit_run(&f, b, s.control_tri.data(), (uint32_t)(s.control_tri.size() / 3), &data, &o, disp.data(),
                          verts.data(), &rep);
    out.seconds = bench::now() - t0;
    if (st != DFFD_OK) {
        std::fprintf(stderr, "fit failed: %s\n", dffd_status_str(st));
        return false;
    }
    *arena_bytes = a.high_water;
    out.cost = rep.cost_final;
    out.median = rep.median_final;
    out.lm_steps = 0;
    out.attach = rep.final_attach_seconds;
    out.assemble = out.lm = 0.0;
    for (uint32_t i = 0; i < rep.iterations; ++i) {
        out.lm_steps += rep.it[i].lm_steps;
        out.attach += rep.it[i].attach_seconds;
        out.assemble += rep.it[i].assemble_seconds;
        out.lm += rep.it[i].solve_seconds;
    }
    out.state.assign(3 * (size_t)b->n_mesh_controls, 0.0);
    for (size_t i = 0; i < out.state.size(); ++i) out.state[i] = disp[i] / rep.scale;
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    int repeats = 7;
    std::vector<uint32_t> control_counts = {60};
    uint32_t iterations = 3;
    uint32_t subdivisions = 0;  // --subdivide K: the head's triangles split 1-to-4 K times (more controls)
    bool use_peer = true;
    double lambda = 1.0;
    std::vector<uint32_t> sizes = {1000, 2000, 5000, 10000, 20000, 50000, 100000};
    std::vector<uint32_t> thread_counts = {1};
    std::string solver = "DENSE_NORMAL_CHOLESKY";
    int ceres_its = 20;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--controls") && i + 1 < argc) control_counts = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-peer")) use_peer = false;
        else if (!std::strcmp(argv[i], "--subdivide") && i + 1 < argc) subdivisions = (uint32_t)std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-final-figures")) g_final_figures = 0;
        else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = (uint32_t)std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--lambda") && i + 1 < argc) lambda = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--sizes") && i + 1 < argc) sizes = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--ceres-solver") && i + 1 < argc) solver = argv[++i];
        else if (!std::strcmp(argv[i], "--ceres-iterations") && i + 1 < argc) ceres_its = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) thread_counts = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--quick")) {
            repeats = 3;
            sizes = {1000, 10000};
        } else {
            std::fprintf(stderr,
                         "usage: %s [--quick] [--repeats R] [--controls n1,n2,...] [--lambda L] [--iterations I]"
                         " [--sizes n1,n2,...] [--ceres-solver NAME] [--ceres-iterations N] [--threads t1,t2,...]"
                         " [--no-peer] [--no-final-figures] [--subdivide K]\n",
                         argv[0]);
            return 2;
        }
    }
    if (repeats < 1 || sizes.empty() || thread_counts.empty() || control_counts.empty()) return 2;
    for (uint32_t t : thread_counts)
        if (t < 1 || t > 256) return 2;
    (void)ceres_its;  // only with Ceres
    (void)use_peer;
    uint32_t max_n = 0;
    for (uint32_t n : sizes) max_n = n > max_n ? n : max_n;
    // One scenario per control count (the same scan: it depends on the model only).
    std::vector<bench::FitScenario> scenarios(control_counts.size());
    std::vector<uint64_t> envelopes(control_counts.size());
    std::string err;
    for (size_t k = 0; k < control_counts.size(); ++k) {
        if (!bench::make_fit_scenario(DFFD_BENCH_DATA_DIR "/head_cgal.obj", control_counts[k], max_n, scenarios[k],
                                      err, subdivisions)) {
            std::fprintf(stderr, "%s\n", err.c_str());
            return 1;
        }
        envelopes[k] = bench::envelope_blocks(scenarios[k]);
    }
    std::printf("%s\n", bench::header_line().c_str());
    for (const bench::FitScenario& s : scenarios)
        std::printf(
            "# scenario: generic head%s %u vertices %u triangles, automatic control mesh %u vertices %zu triangles"
            " + 8 corners; scan = head warped (0.03 L), noise 0.005 L, back missing, 20%% outliers; lambda %g,"
            " %u iterations, robust weights exp\n",
            subdivisions ? " (triangles split 1-to-4 at the midpoints)" : "", s.binding.n_vertices, s.binding.n_triangles,
            s.binding.n_mesh_controls, s.control_tri.size() / 3, lambda,
            iterations);
#ifdef DFFD_WITH_CERES
    if (use_peer)
        std::printf(
            "# peer: Ceres Solver %s, Levenberg-Marquardt, linear solver %s, as many threads as ours, tolerances"
            " 1e-12, at most %d LM iterations per outer iteration; same attachments (dffd_closest), one residual"
            " block per attractor, the stiffness as per-facet residuals; time = attachments + problem"
            " construction + Solve (solve_ms: Solve alone)\n",
            bench::ceres_version(), solver.c_str(), ceres_its);
    else
        std::printf("# peer: Ceres Solver not run here (--no-peer)\n");
#else
    std::printf("# peer: Ceres Solver not built in (libceres-dev missing): its rows are skipped\n");
#endif
    std::printf("# attach_ms, assemble_ms, lm_ms: medians of the fit report's phase times (options' clock), summed over"
                " the iterations: the deforms and closest-point passes with the distances and weights (the final pass"
                " included unless --no-final-figures; here final figures %s), the assemblies of the normal equations, the Levenberg-Marquardt steps\n",
                g_final_figures ? "on" : "off");
    std::printf("# threads: workers of the host thread pool (platform/), the caller's thread included; the machine has"
                " %u CPUs\n", dffd_platform_cpus());
    std::printf(
        "impl,threads,observations,controls,iterations,lambda,repeats,median_ms,min_ms,max_ms,solve_ms,lm_steps,"
        "cost_final,median_final,arena_bytes,bytes_per_observation,speedup_vs_ceres,cost_rel_diff,attach_ms,assemble_"
        "ms,"
        "lm_ms\n");
    std::vector<unsigned char> mem;
    for (size_t k = 0; k < scenarios.size(); ++k)
    for (uint32_t n : sizes)
      for (uint32_t threads : thread_counts) {
        const bench::FitScenario& s = scenarios[k];
        const dffd_binding* b = &s.binding;
        const uint64_t blocks = envelopes[k];
        dffd_platform_pool* pool = threads > 1 ? dffd_platform_pool_create(threads) : nullptr;
        if (threads > 1 && !pool) {
            std::fprintf(stderr, "cannot start %u threads\n", threads);
            return 1;
        }
        const dffd_parallel par = dffd_platform_pool_parallel(pool);
        if ((size_t)n * 3 > s.scan.size()) continue;
        const double* pts = s.scan.data();
        std::vector<double> ours, peer, peer_solve, t_attach, t_assemble, t_lm;
        OurRun o;
        size_t arena = 0;
#ifdef DFFD_WITH_CERES
        bench::CeresFitResult cr;
#endif
        for (int r = 0; r < repeats; ++r) {
            if (!run_ours(s, blocks, pts, n, lambda, iterations, pool ? &par : nullptr, mem, &arena, o)) return 1;
            ours.push_back(o.seconds);
            t_attach.push_back(o.attach);
            t_assemble.push_back(o.assemble);
            t_lm.push_back(o.lm);
#ifdef DFFD_WITH_CERES
            if (!use_peer) continue;
            const double t0 = bench::now();
            if (!bench::ceres_fit(s, pts, n, lambda, iterations, true, solver.c_str(), ceres_its, (int)threads, cr,
                                  err, g_final_figures != 0)) {
                std::fprintf(stderr, "%s\n", err.c_str());
                return 1;
            }
            peer.push_back(bench::now() - t0);
            peer_solve.push_back(cr.solve_s);
#endif
        }
        dffd_platform_pool_destroy(pool);
        dffd_fit_limits l1{b->n_vertices, b->n_triangles, b->n_controls, (uint32_t)(s.control_tri.size() / 3), n, 0, 0,
                           threads, blocks, 0};
        dffd_fit_limits l2 = l1;
        l2.max_observations += 1000;
        const double per_obs = (double)(dffd_fit_size(&l2) - dffd_fit_size(&l1)) / 1000.0;
        const bench::Stats so = bench::summarize(ours);
        std::string speed, rel;
#ifdef DFFD_WITH_CERES
        if (use_peer) {
            const bench::Stats sp = bench::summarize(peer), ss = bench::summarize(peer_solve);
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.2f", sp.median / so.median);
            speed = buf;
            std::snprintf(buf, sizeof buf, "%.2e", (o.cost - cr.cost_final) / cr.cost_final);
            rel = buf;
            std::printf("ceres,%u,%u,%u,%u,%g,%zu,%.3f,%.3f,%.3f,%.3f,%u,%.12g,%.6g,,,,,,,\n", threads, n,
                        b->n_controls, iterations, lambda, peer.size(), 1e3 * sp.median, 1e3 * sp.min, 1e3 * sp.max,
                        1e3 * ss.median, cr.lm_iterations, cr.cost_final, cr.median_final);
        }
#endif
        std::printf("dffd,%u,%u,%u,%u,%g,%zu,%.3f,%.3f,%.3f,,%u,%.12g,%.6g,%zu,%.1f,%s,%s,%.3f,%.3f,%.3f\n", threads, n,
                    b->n_controls, iterations, lambda, ours.size(), 1e3 * so.median, 1e3 * so.min, 1e3 * so.max,
                    o.lm_steps, o.cost, o.median, arena, per_obs, speed.c_str(), rel.c_str(),
                    1e3 * bench::summarize(t_attach).median, 1e3 * bench::summarize(t_assemble).median,
                    1e3 * bench::summarize(t_lm).median);
        std::fflush(stdout);
    }
    return 0;
}
