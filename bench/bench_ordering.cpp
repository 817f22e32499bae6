// The fit's coupling graph and the orderings of its factorisation: how much the envelope of the
// reverse Cuthill-McKee order (what the fit stores and factorises, dffd_fit_envelope_blocks)
// holds and costs, against the factor of a minimum-degree order (Eigen's AMD, symbolic and
// numeric Cholesky of a positive definite matrix with the same block pattern), on the head or
// the head split 1-to-4. Counts, no timings: blocks are 3 x 3 blocks, operations the sum over the
// factor's block columns of (entries)^2 (for the envelope the lower bound blocks^2 / m, reached
// when every row is as wide). Also the breadth-first depth of the graph from a least-degree
// control (the order's start) and from a pseudo-peripheral one (George and Liu's search).
// Prints CSV.
//
//   bench_ordering [--controls n1,n2,...] [--subdivide K]
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "fit/fit_internal.h"
#include "fit_problem.h"

#ifndef DFFD_BENCH_DATA_DIR
#define DFFD_BENCH_DATA_DIR "data"
#endif

namespace {

// Breadth-first levels from s: the depth, and the least-degree control of the last level.
uint32_t depth_from(const std::vector<std::vector<uint32_t>>& g, uint32_t s, uint32_t* last_pick) {
    std::vector<int> level(g.size(), -1);
    std::vector<uint32_t> q{s};
    level[s] = 0;
    for (size_t h = 0; h < q.size(); ++h)
        for (uint32_t y : g[q[h]])
            if (level[y] < 0) {
                level[y] = level[q[h]] + 1;
                q.push_back(y);
            }
    const int deepest = level[q.back()];
    uint32_t pick = q.back();
    for (uint32_t v : q)
        if (level[v] == deepest && (g[v].size() < g[pick].size() || (g[v].size() == g[pick].size() && v < pick)))
            pick = v;
    *last_pick = pick;
    return (uint32_t)deepest + 1;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<uint32_t> counts = {240, 960};
    uint32_t subdivisions = 0;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--controls") && i + 1 < argc) counts = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--subdivide") && i + 1 < argc) subdivisions = (uint32_t)std::atoi(argv[++i]);
        else {
            std::fprintf(stderr, "usage: %s [--controls n1,n2,...] [--subdivide K]\n", argv[0]);
            return 2;
        }
    }
    std::printf("%s\n", bench::header_line().c_str());
    std::printf("# the head%s; coupled: block entries of the coupling (a control with itself included) per control;"
                " envelope: reverse Cuthill-McKee (the fit's); amd: Eigen's AMD; ops: sum of squared block-column"
                " counts of the factor (the envelope's: the lower bound blocks^2 / m)\n",
                subdivisions ? " split 1-to-4 at the midpoints" : "");
    std::printf("controls,vertices,coupled_per_control,bfs_depth_least_degree,bfs_depth_pseudo_peripheral,"
                "envelope_blocks,envelope_ops_lower_bound,amd_blocks,amd_ops,amd_over_envelope_blocks,"
                "amd_over_envelope_ops_at_most\n");
    for (uint32_t want : counts) {
        bench::FitScenario s;
        std::string err;
        if (!bench::make_fit_scenario(DFFD_BENCH_DATA_DIR "/head_cgal.obj", want, 1000, s, err, subdivisions)) {
            std::fprintf(stderr, "%s\n", err.c_str());
            return 1;
        }
        const dffd_binding* b = &s.binding;
        const uint32_t m = b->n_mesh_controls;
        // The coupling, as the fit has it (order.cpp): a facet's merged rows, a vertex's row, a
        // control triangle.
        std::vector<std::vector<uint32_t>> g(m);
        std::vector<uint32_t> idx(m);
        std::vector<double> U(3 * (size_t)m);
        auto couple = [&](const uint32_t* id, uint32_t n) {
            for (uint32_t a = 0; a < n; ++a)
                for (uint32_t c = 0; c < n; ++c) g[id[a]].push_back(id[c]);
        };
        for (uint32_t t = 0; t < b->n_triangles; ++t)
            couple(idx.data(), dffd::fit::facet_union(b, m, b->triangles + 3 * (size_t)t, idx.data(), U.data()));
        for (uint32_t k = 0; k < b->n_vertices; ++k) {
            uint32_t n = 0;
            for (uint32_t e = b->row_start[k]; e < b->row_start[k + 1]; ++e)
                if (b->col[e] < m) idx[n++] = b->col[e];
            couple(idx.data(), n);
        }
        for (size_t t = 0; t < s.control_tri.size(); t += 3) couple(&s.control_tri[t], 3);
        size_t entries = 0;
        for (auto& row : g) {
            std::sort(row.begin(), row.end());
            row.erase(std::unique(row.begin(), row.end()), row.end());
            entries += row.size();
        }
        // Depths: from the least-degree control (ties: the lowest index), then George and Liu.
        uint32_t start = 0;
        for (uint32_t i = 1; i < m; ++i)
            if (g[i].size() < g[start].size()) start = i;
        uint32_t pick = 0;
        const uint32_t d0 = depth_from(g, start, &pick);
        uint32_t dp = d0;
        for (int round = 0; round < 8; ++round) {
            uint32_t next = 0;
            const uint32_t d = depth_from(g, pick, &next);
            if (d <= dp) break;
            dp = d;
            pick = next;
        }
        // A positive definite matrix of the same pattern (diagonally dominant) for AMD.
        std::vector<Eigen::Triplet<double>> trip;
        trip.reserve(entries);
        for (uint32_t i = 0; i < m; ++i)
            for (uint32_t k : g[i]) trip.emplace_back((int)i, (int)k, i == k ? 2.0 * (double)g[i].size() : -1.0);
        Eigen::SparseMatrix<double> A((int)m, (int)m);
        A.setFromTriplets(trip.begin(), trip.end());
        Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> llt(A);
        if (llt.info() != Eigen::Success) {
            std::fprintf(stderr, "AMD factorisation failed\n");
            return 1;
        }
        const Eigen::SparseMatrix<double> L = llt.matrixL();
        double amd_ops = 0.0;
        for (int j = 0; j < L.outerSize(); ++j) {
            const double c = (double)L.col(j).nonZeros();
            amd_ops += c * c;
        }
        const double env = (double)bench::envelope_blocks(s), env_ops = env * env / m;
        std::printf("%u,%u,%.1f,%u,%u,%.0f,%.4g,%ld,%.4g,%.3f,%.3f\n", m, b->n_vertices, (double)entries / m, d0, dp,
                    env, env_ops, (long)L.nonZeros(), amd_ops, (double)L.nonZeros() / env, amd_ops / env_ops);
    }
    return 0;
}
