// The same fit as dffd_fit_run (3D attractors, robust weights, cotangent stiffness), each outer
// iteration's linearised problem solved by Ceres Solver's Levenberg-Marquardt: one residual
// block per attractor (its orthogonal distance, point-to-plane, over the control points its
// facet's Sibson rows reach), and per control facet the element stiffness as residuals
// sqrt(lambda sigma) v^T S (its eigen-decomposition). Only built when libceres-dev is found.
#ifndef DFFD_BENCH_CERES_FIT_H
#define DFFD_BENCH_CERES_FIT_H

#include <cstdint>
#include <string>
#include <vector>

#include "fit_problem.h"

namespace bench {

struct CeresFitResult {
    std::vector<double> state;  // 3 per mesh control, normalised
    double cost_final = 0;      // cost of the last linearised problem at its solution (dffd's scaling)
    double median_final = 0;    // distances after the last iteration, input units
    double solve_s = 0;         // sum of Ceres' own Solve times
    uint32_t lm_iterations = 0; // Ceres iterations, all outer iterations
    std::string linear_solver;
};

// false with err on failure. final_figures false: no attachment after the last iteration
// (median_final 0), as dffd's options' final_figures 0.
bool ceres_fit(const FitScenario& s, const double* points, uint32_t n, double lambda, uint32_t iterations,
               bool exp_weights, const char* linear_solver, int max_iterations, int threads,
               CeresFitResult& out, std::string& err, bool final_figures = true);
const char* ceres_version();

}  // namespace bench

#endif
