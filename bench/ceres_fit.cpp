// The fit solved with Ceres Solver (ceres_fit.h).
#include "ceres_fit.h"

#include <ceres/ceres.h>
#include <ceres/version.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "dffd/fit.h"

namespace bench {

namespace {

// r(S) = s (r0 - n . sum_i g_i (S_i - S0_i)): the point-to-plane residual, linear in S.
class AttractorCost final : public ceres::CostFunction {
public:
    AttractorCost(double s, double r0, const double* n, std::vector<double> g, std::vector<const double*> s0)
        : s_(s), r0_(r0), g_(std::move(g)), s0_(std::move(s0)) {
        n_[0] = n[0];
        n_[1] = n[1];
        n_[2] = n[2];
        set_num_residuals(1);
        for (size_t i = 0; i < g_.size(); ++i) mutable_parameter_block_sizes()->push_back(3);
    }
    bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
        double acc = 0.0;
        for (size_t i = 0; i < g_.size(); ++i) {
            const double* S0 = s0_[i];
            acc += g_[i] * ((n_[0] * (p[i][0] - S0[0]) + n_[1] * (p[i][1] - S0[1])) + n_[2] * (p[i][2] - S0[2]));
        }
        residuals[0] = s_ * (r0_ - acc);
        if (jacobians)
            for (size_t i = 0; i < g_.size(); ++i)
                if (jacobians[i])
                    for (int a = 0; a < 3; ++a) jacobians[i][a] = -s_ * g_[i] * n_[a];
        return true;
    }

private:
    double s_, r0_, n_[3];
    std::vector<double> g_;
    std::vector<const double*> s0_;
};

// The element stiffness of one control facet: rows c_e^T (per axis) of K_f = sum_e c_e c_e^T.
class StiffnessCost final : public ceres::SizedCostFunction<6, 3, 3, 3> {
public:
    explicit StiffnessCost(const double c[2][3]) {
        for (int e = 0; e < 2; ++e)
            for (int v = 0; v < 3; ++v) c_[e][v] = c[e][v];
    }
    bool Evaluate(double const* const* p, double* r, double** J) const override {
        for (int e = 0; e < 2; ++e)
            for (int a = 0; a < 3; ++a)
                r[3 * e + a] = (c_[e][0] * p[0][a] + c_[e][1] * p[1][a]) + c_[e][2] * p[2][a];
        if (J)
            for (int v = 0; v < 3; ++v)
                if (J[v])
                    for (int e = 0; e < 2; ++e)
                        for (int a = 0; a < 3; ++a)
                            for (int q = 0; q < 3; ++q) J[v][(3 * e + a) * 3 + q] = q == a ? c_[e][v] : 0.0;
        return true;
    }

private:
    double c_[2][3];
};

}  // namespace

const char* ceres_version() { return CERES_VERSION_STRING; }

bool ceres_fit(const FitScenario& s, const double* points, uint32_t n, double lambda, uint32_t iterations,
               bool exp_weights, const char* linear_solver, int max_iterations, int threads,
               CeresFitResult& out, std::string& err, bool final_figures) {
    const dffd_binding* b = &s.binding;
    const uint32_t m = b->n_mesh_controls;
    // Element stiffness factors, once (the control mesh at rest).
    std::vector<std::array<double, 6>> factors;
    std::vector<uint32_t> ftri;
    for (size_t t = 0; t < s.control_tri.size(); t += 3) {
        double xyz[9];
        for (int v = 0; v < 3; ++v)
            for (int a = 0; a < 3; ++a) xyz[3 * v + a] = s.control[3 * (size_t)s.control_tri[t + v] + a];
        const uint32_t tri[3] = {0, 1, 2};
        double K[9];
        uint32_t nd = 0, fd = 0;
        if (dffd_stiffness(xyz, 3, tri, 1, K, &nd, &fd) != DFFD_OK || nd) continue;
        Eigen::Matrix3d Km;
        for (int i = 0; i < 9; ++i) Km(i / 3, i % 3) = K[i];
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Km);
        // Eigenvalues ascending: the first is the constant mode (0); keep the other two.
        std::array<double, 6> c{};
        for (int e = 0; e < 2; ++e) {
            const double sig = std::max(0.0, es.eigenvalues()(e + 1));
            for (int v = 0; v < 3; ++v) c[3 * e + v] = std::sqrt(lambda * sig) * es.eigenvectors()(v, e + 1);
        }
        factors.push_back(c);
        ftri.insert(ftri.end(), s.control_tri.begin() + (long)t, s.control_tri.begin() + (long)t + 3);
    }
    Attacher att;
    if (!att.init(s, n)) {
        err = "attacher init";
        return false;
    }
    Attachments at;
    out.state.assign(3 * (size_t)m, 0.0);
    std::vector<double> S0(3 * (size_t)m);
    std::vector<double> slot_val(m);
    std::vector<int> slot(m, -1);
    std::vector<uint32_t> idx;
    out.solve_s = 0;
    out.lm_iterations = 0;
    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    if (!ceres::StringToLinearSolverType(linear_solver, &so.linear_solver_type)) {
        err = std::string("unknown linear solver ") + linear_solver;
        return false;
    }
    out.linear_solver = linear_solver;
    so.num_threads = threads;
    so.max_num_iterations = max_iterations;  // per outer iteration (dffd's max_lm_steps is 20)
    so.function_tolerance = 1e-12;
    so.gradient_tolerance = 1e-14;
    so.parameter_tolerance = 1e-12;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    for (uint32_t it = 0; it <= iterations; ++it) {
        if (it == iterations && !final_figures) break;
        if (!att.attach(s, out.state.data(), points, n, exp_weights, at)) {
            err = "attach failed";
            return false;
        }
        if (it == iterations) {
            out.median_final = at.median;
            break;
        }
        S0 = out.state;
        ceres::Problem problem;
        double constant = 0.0;  // residuals of attractors with negligible weight (skipped as dffd does)
        for (uint32_t j = 0; j < n; ++j) {
            const double w = at.w[j];
            if (w < 1e-15) {
                constant += 0.5 * w * at.r[j] * at.r[j];
                continue;
            }
            // Combined Sibson row of the attachment: g_i = sum_v beta_v u_vi over mesh controls.
            idx.clear();
            const uint32_t* tri = b->triangles + 3 * (size_t)at.tri[j];
            for (int v = 0; v < 3; ++v)
                for (uint32_t e = b->row_start[tri[v]]; e < b->row_start[tri[v] + 1]; ++e) {
                    const uint32_t c = b->col[e];
                    if (c >= m) continue;
                    if (slot[c] < 0) {
                        slot[c] = (int)idx.size();
                        idx.push_back(c);
                        slot_val[idx.size() - 1] = 0.0;
                    }
                    slot_val[(size_t)slot[c]] += at.bary[3 * (size_t)j + v] * b->weight[e];
                }
            std::vector<double> g(idx.size());
            std::vector<const double*> s0(idx.size());
            std::vector<double*> blocks(idx.size());
            for (size_t q = 0; q < idx.size(); ++q) {
                g[q] = slot_val[q];
                s0[q] = &S0[3 * (size_t)idx[q]];
                blocks[q] = &out.state[3 * (size_t)idx[q]];
                slot[idx[q]] = -1;
            }
            if (idx.empty()) {
                constant += 0.5 * w * at.r[j] * at.r[j];
                continue;
            }
            problem.AddResidualBlock(new AttractorCost(std::sqrt(w), at.r[j], &at.normal[3 * (size_t)j],
                                                       std::move(g), std::move(s0)),
                                     nullptr, blocks);
        }
        for (size_t f = 0; f < factors.size(); ++f) {
            const double c[2][3] = {{factors[f][0], factors[f][1], factors[f][2]},
                                    {factors[f][3], factors[f][4], factors[f][5]}};
            problem.AddResidualBlock(new StiffnessCost(c), nullptr, &out.state[3 * (size_t)ftri[3 * f]],
                                     &out.state[3 * (size_t)ftri[3 * f + 1]], &out.state[3 * (size_t)ftri[3 * f + 2]]);
        }
        ceres::Solver::Summary sum;
        ceres::Solve(so, &problem, &sum);
        if (!sum.IsSolutionUsable()) {
            err = "ceres: " + sum.message;
            return false;
        }
        out.solve_s += sum.total_time_in_seconds;
        out.lm_iterations += (uint32_t)sum.iterations.size() - 1;
        out.cost_final = sum.final_cost + constant;
    }
    return true;
}

}  // namespace bench
