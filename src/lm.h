// dffd internal: the core's Levenberg-Marquardt loop, shared by the fit's inner problem
// (src/fit/fit.cpp: the linearised fit of an outer iteration) and the pose from 2D picks
// (align.cpp). Its shape is that of Ceres' TinySolver: options in, a summary out, and why the
// loop stopped (Termination) kept apart from whether it could run at all (the status). The
// problem supplies the algebra; the loop owns the damping and the stopping rules:
//
//   (H + mu D) dx = -g   (H, g, D: the problem's; mu: the damping, Options::mu)
//
// A step is taken only when it lowers the cost. ICP's point-to-plane rounds (align_icp.cpp) are
// not this loop: each round is one Gauss-Newton step with new correspondences, and no cost is
// compared across rounds.
#ifndef DFFD_LM_H
#define DFFD_LM_H

#include <math.h>
#include <stdint.h>

#include "dffd/status.h"

namespace dffd {
namespace lm {

// Why the loop stopped: one enum for the core (fit.h and align.h map it onto their public
// values, which their reports print).
enum class Termination : uint32_t {
    kGradient,       // the gradient's norm is at most gradient_tolerance; or the residuals are
                     // linear and an undamped step was taken (the quadratic's minimum)
    kStep,           // the step's norm is at most step_tolerance (the step is not taken)
    kCost,           // a step was taken that lowered the cost by at most cost_tolerance of it
    kMaxIterations,  // max_iterations steps were tried
    kNoDecrease,     // no step lowers the cost: the damping passed mu_max
};

// The damping mu's schedule.
struct Damping {
    double initial;      // at the start (0: the first step undamped, Gauss-Newton)
    double restart;      // after a failed or rejected step at mu = 0
    double min;          // the floor after a taken step
    double max;          // beyond it: kNoDecrease
    double up_rejected;  // mu times this after a step that does not lower the cost
    double up_singular;  // mu times this after a solve that fails
    double down_times;   // after a taken step: mu * down_times / down_over (two numbers, so that
    double down_over;    // a factor like 1/3 is exact)
};

struct Options {
    uint32_t max_iterations;    // steps tried, failed solves included
    double gradient_tolerance;  // on the problem's gradient norm
    double step_tolerance;      // on the problem's step norm
    double cost_tolerance;      // on a taken step's decrease, relative to the cost before it
    bool linear;                // the residuals are linear: a taken undamped step is the minimum
    Damping mu;
};

struct Summary {
    dffd_status status;  // DFFD_OK; DFFD_ERR_NUMERIC: the start could not be evaluated (nothing else holds)
    Termination termination;
    uint32_t iterations;  // steps tried
    uint32_t accepted;    // steps taken
    double initial_cost;
    double final_cost;
};

// Problem, a class with:
//   bool start(double* cost)  the cost at the start; false if it cannot be evaluated;
//   double gradient_norm()    the gradient (and what the solve needs of it) at the current point,
//                             after the start and after every taken step: its norm;
//   bool solve(double mu)     the damped step from the current point; false if the system cannot
//                             be solved;
//   double step_norm()        that step's norm;
//   bool trial(double* cost)  the cost at the current point plus the step; false if it cannot be
//                             evaluated (the step is then rejected);
//   void accept()             the current point moves by the step.
template <class Problem>
Summary solve(Problem& p, const Options& o) {
    Summary s{DFFD_OK, Termination::kMaxIterations, 0, 0, 0.0, 0.0};
    double cost = 0.0;
    if (!p.start(&cost)) {
        s.status = DFFD_ERR_NUMERIC;
        return s;
    }
    s.initial_cost = cost;
    double mu = o.mu.initial;
    double gnorm = p.gradient_norm();
    for (;;) {
        if (gnorm <= o.gradient_tolerance) {
            s.termination = Termination::kGradient;
            break;
        }
        if (s.iterations >= o.max_iterations) {
            s.termination = Termination::kMaxIterations;
            break;
        }
        ++s.iterations;
        if (!p.solve(mu)) {
            mu = mu == 0.0 ? o.mu.restart : mu * o.mu.up_singular;
            if (mu > o.mu.max) {
                s.termination = Termination::kNoDecrease;
                break;
            }
            continue;
        }
        if (p.step_norm() <= o.step_tolerance) {
            s.termination = Termination::kStep;
            break;
        }
        double c = 0.0;
        if (p.trial(&c) && c < cost) {
            ++s.accepted;
            const double drop = cost - c, before = cost;
            p.accept();
            cost = c;
            if (o.linear && mu == 0.0) {
                s.termination = Termination::kGradient;
                break;
            }
            mu = fmax(mu * o.mu.down_times / o.mu.down_over, o.mu.min);
            if (drop <= o.cost_tolerance * before) {
                s.termination = Termination::kCost;
                break;
            }
            gnorm = p.gradient_norm();
        } else {
            mu = mu == 0.0 ? o.mu.restart : mu * o.mu.up_rejected;
            if (mu > o.mu.max) {
                s.termination = Termination::kNoDecrease;
                break;
            }
        }
    }
    s.final_cost = cost;
    return s;
}

}  // namespace lm
}  // namespace dffd

#endif
