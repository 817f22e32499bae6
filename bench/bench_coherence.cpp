// Whether the fit's closest triangles could be certified from one pass to the next instead of
// searched ("certified coherence"): the paper's fit (Fig. 6(b): the head, about 60 controls, lambda
// 1, exp weights, no fold guard) of n points, its model after each outer iteration, and for each
// pair of consecutive models (the passes of the fit), by brute force over every triangle with the
// library's own point-triangle routine: how many points keep their closest triangle; how many a
// certificate with the largest vertex movement d would keep (second-best distance minus best
// distance > 2 d), or with the new best distance evaluated (second best - d > new best); and how
// many the best possible per-triangle certificate would (every other triangle's old distance less
// the largest movement of its own vertices > the new best distance). Prints CSV.
//
//   bench_coherence [--points N] [--iterations I]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/closest.h"
#include "dffd/fit.h"
#include "fit_problem.h"

#ifndef DFFD_BENCH_DATA_DIR
#define DFFD_BENCH_DATA_DIR "data"
#endif

namespace {

std::vector<std::vector<double>> g_models;
const bench::FitScenario* g_scenario = nullptr;
const dffd_fit* g_fit = nullptr;

double tri_dist(const double* q, const double* X, const uint32_t* t) {
    dffd_closest_hit h;
    dffd_closest_point_triangle(q, X + 3 * (size_t)t[0], X + 3 * (size_t)t[1], X + 3 * (size_t)t[2], &h);
    return std::sqrt(h.dist2);
}

}  // namespace

int main(int argc, char** argv) {
    uint32_t n = 10000, iterations = 3;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--points") && i + 1 < argc) n = (uint32_t)std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = (uint32_t)std::atoi(argv[++i]);
        else {
            std::fprintf(stderr, "usage: %s [--points N] [--iterations I]\n", argv[0]);
            return 2;
        }
    }
    bench::FitScenario s;
    std::string err;
    if (!bench::make_fit_scenario(DFFD_BENCH_DATA_DIR "/head_cgal.obj", 60, n, s, err)) {
        std::fprintf(stderr, "%s\n", err.c_str());
        return 1;
    }
    const dffd_binding* b = &s.binding;
    dffd_fit_limits fl{b->n_vertices, b->n_triangles, b->n_controls, (uint32_t)(s.control_tri.size() / 3), n, 0, 0,
                       1, 0, 0};
    std::vector<unsigned char> mem(dffd_fit_size(&fl) + DFFD_ARENA_ALIGN);
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = DFFD_FIT_KERNEL_EXP;
    o.fold_guard = DFFD_FIT_FOLDS_ALLOW;
    o.isolated_factor = 0;
    o.lambda = 1.0;
    o.iterations = iterations;
    dffd_fit f;
    g_scenario = &s;
    g_fit = &f;
    g_models.push_back(s.model.xyz);
    o.progress = [](void*, uint32_t, const dffd_fit_iteration*) {
        std::vector<double> v;
        bench::fit_vertices(g_fit, &g_scenario->binding, v);
        g_models.push_back(v);
    };
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = s.scan.data();
    data.n_points = n;
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    std::vector<double> disp(3 * (size_t)b->n_controls), verts(3 * (size_t)b->n_vertices);
    dffd_fit_report rep;
    if (dffd_fit_init(&f, &a, &fl) != DFFD_OK ||
        dffd_fit_run(&f, b, s.control_tri.data(), (uint32_t)(s.control_tri.size() / 3), &data, &o, disp.data(),
                     verts.data(), &rep) != DFFD_OK) {
        std::fprintf(stderr, "fit failed\n");
        return 1;
    }
    const uint32_t nt = b->n_triangles;
    const uint32_t* T = b->triangles;
    std::printf("%s\n", bench::header_line().c_str());
    std::printf("# the head (%u triangles), %u points of the Fig. 6(b) scan, the paper's fit, %u iterations;"
                " pass k -> k+1: the model at the start of iteration k+1 (k = 0: the rest pose) and after it;"
                " move: the largest vertex movement over L; fractions of the points\n",
                nt, n, iterations);
    std::printf("pass,move_over_L,same_triangle,certified_global,certified_global_evaluated,certified_per_triangle\n");
    std::vector<double> dold(nt), mv(b->n_vertices);
    for (size_t k = 0; k + 1 < g_models.size(); ++k) {
        const double* X = g_models[k].data();
        const double* Y = g_models[k + 1].data();
        double dmax = 0.0;
        for (uint32_t v = 0; v < b->n_vertices; ++v) {
            double r = 0.0;
            for (int i = 0; i < 3; ++i) r += (Y[3 * v + i] - X[3 * v + i]) * (Y[3 * v + i] - X[3 * v + i]);
            mv[v] = std::sqrt(r);
            dmax = std::fmax(dmax, mv[v]);
        }
        uint64_t same = 0, global = 0, global_eval = 0, per_tri = 0;
        for (uint32_t q = 0; q < n; ++q) {
            const double* p = &s.scan[3 * (size_t)q];
            uint32_t best = 0;
            double d1 = INFINITY, d2 = INFINITY;
            for (uint32_t t = 0; t < nt; ++t) {
                const double d = tri_dist(p, X, T + 3 * (size_t)t);
                dold[t] = d;
                if (d < d1) {
                    d2 = d1;
                    d1 = d;
                    best = t;
                } else if (d < d2) {
                    d2 = d;
                }
            }
            const double dnew = tri_dist(p, Y, T + 3 * (size_t)best);
            uint32_t nb = 0;
            double e1 = INFINITY, low = INFINITY;
            for (uint32_t t = 0; t < nt; ++t) {
                const double d = tri_dist(p, Y, T + 3 * (size_t)t);
                if (d < e1) {
                    e1 = d;
                    nb = t;
                }
                if (t != best) {
                    const uint32_t* tv = T + 3 * (size_t)t;
                    low = std::fmin(low, dold[t] - std::fmax(mv[tv[0]], std::fmax(mv[tv[1]], mv[tv[2]])));
                }
            }
            same += nb == best;
            global += d2 - d1 > 2 * dmax;
            global_eval += d2 - dmax > dnew;
            per_tri += low > dnew;
        }
        std::printf("%zu->%zu,%.4f,%.3f,%.3f,%.3f,%.3f\n", k, k + 1, dmax / s.L, (double)same / n, (double)global / n,
                    (double)global_eval / n, (double)per_tri / n);
    }
    return 0;
}
