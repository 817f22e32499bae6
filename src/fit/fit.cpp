// dffd: the least-squares DFFD fit (see include/dffd/fit.h for the cost and the method, and
// fit_internal.h for its sources): the arena layout, the inputs' checks and normalisation, the
// outer iterations and their Levenberg-Marquardt steps, the public calls.
#include "fit_internal.h"

#include "closest_pass.h"
#include "dffd/detmath.h"
#include "lm.h"
#include "object.h"

#include <math.h>
#include <string.h>

#include <new>

namespace {

using namespace dffd::fit;
using dffd::kPassBatch;

// The stiffening fold guard's lambda doublings per outer iteration (at most 256 lambda).
constexpr uint32_t kStiffenings = 8;
// The local fold guard's doublings around the folds before it doubles lambda (at most 64 times
// the stiffness there). Chosen by the suite's lion, man and face mask at 10^4 and 10^5 points:
// 3, 4 and 5 local rounds each lose a case (worse than the paper's method, or under 1.5x), 8 is
// slower and no better.
constexpr uint32_t kLocalStiffenings = 6;
// A control triangle is stiffened by the local guard when at least this many of its corners are
// in the Sibson rows of a new fold's corners. One corner (the rule before) marks about half the
// control mesh on the lion's second level (215 to 245 of its triangles at every redo: the rows
// are wide), which is nearly the global guard. Two: the same or lower surface distance in all 20
// of the suite's cases (the lion at 10^5 10.09 -> 8.97, at 10^3 11.40 -> 10.27, the man at 10^5
// 4.44 -> 4.33), the same times, no fold. Three loses the man at 10^5 (4.89).
constexpr uint32_t kHotCorners = 2;

// The RMS over the model's vertices of their movement from state S0 to S (both normalised: the
// result is over L), for more_min_motion and the report.
double vertex_motion(const dffd_binding* b, const double* S, const double* S0, uint32_t m) {
    double sum = 0.0;
    for (uint32_t k = 0; k < b->n_vertices; ++k) {
        double p[3] = {0.0, 0.0, 0.0}, p0[3] = {0.0, 0.0, 0.0};
        dffd::add_row(b, k, S, m, p);
        dffd::add_row(b, k, S0, m, p0);
        const double dx = p[0] - p0[0], dy = p[1] - p0[1], dz = p[2] - p0[2];
        sum += (dx * dx + dy * dy) + dz * dz;
    }
    return b->n_vertices ? sqrt(sum / b->n_vertices) : 0.0;
}

bool limits_valid(const dffd_fit_limits* l) {
    return l && l->max_vertices >= 3 && l->max_triangles >= 1 && l->max_controls >= 4 &&
           l->max_controls <= DFFD_FIT_MAX_CONTROLS && l->max_vertices < (1u << 30) && l->max_triangles < (1u << 30) &&
           l->max_observations < (1u << 30) && l->max_observations2d < (1u << 30) &&
           l->max_cameras < (1u << 20) && l->max_control_triangles < (1u << 30) && l->max_workers <= kMaxWorkers &&
           l->max_landmarks < (1u << 24);
}

inline uint32_t worker_copies(const dffd_fit_limits* l) { return l->max_workers > 1 ? l->max_workers : 1; }

// The arrays of the working memory f (fit_internal.h), carved in this order.
dffd_status layout(dffd_fit_work* f, dffd_arena* a, const dffd_fit_limits* l) {
    dffd_closest_limits cl{l->max_vertices, l->max_triangles};
    dffd_status st = dffd_closest_init(&f->closest, a, &cl);
    if (st != DFFD_OK) return st;
    const size_t mc = l->max_controls;
    const size_t n3 = 3 * mc;
    const size_t no = l->max_observations;
    const size_t nw = worker_copies(l);
    f->max_controls = l->max_controls;
    f->workers = (uint32_t)nw;
    dffd::Carver carve(a);  // object.h; every array aligned to at least 8
#define DFFD_CARVE(field, type, count) carve(f->field, (size_t)(count), alignof(type) < 8 ? 8 : alignof(type))
    DFFD_CARVE(verts, double, 3 * (size_t)l->max_vertices);
    DFFD_CARVE(state, double, n3);
    DFFD_CARVE(lin_point, double, n3);
    DFFD_CARVE(gradient, double, n3);
    DFFD_CARVE(step, double, n3);
    DFFD_CARVE(candidate, double, n3);
    DFFD_CARVE(damping, double, n3);
    // The matrices: 9 doubles a block at most (a block row I of width w holds 9 w - 3 entries).
    const uint64_t full = (uint64_t)mc * ((uint64_t)mc + 1) / 2;
    f->cap_blocks = l->max_envelope_blocks && l->max_envelope_blocks < full ? l->max_envelope_blocks : full;
    if (f->cap_blocks > (uint64_t)SIZE_MAX / 72) return DFFD_ERR_CAPACITY;
    DFFD_CARVE(H, double, 9 * (size_t)f->cap_blocks);
    DFFD_CARVE(factor, double, 9 * (size_t)f->cap_blocks);
    DFFD_CARVE(rhs, double, n3);
    DFFD_CARVE(row_off, uint64_t, n3 + 1);
    DFFD_CARVE(block_off, uint64_t, mc + 1);
    DFFD_CARVE(bfirst, uint32_t, mc);
    DFFD_CARVE(fenv, uint32_t, n3);
    DFFD_CARVE(cover_end, uint32_t, n3);
    DFFD_CARVE(perm, uint32_t, mc);
    DFFD_CARVE(pos, uint32_t, mc);
    DFFD_CARVE(ctrl_scratch, uint32_t, mc);
    DFFD_CARVE(dperm, double, n3);
    DFFD_CARVE(perm_vec, double, n3);
    DFFD_CARVE(Hd, double, n3);
    DFFD_CARVE(k_start, uint32_t, mc + 1);
    DFFD_CARVE(k_col, uint32_t, mc + 6 * (size_t)l->max_control_triangles);
    DFFD_CARVE(k_val, double, mc + 6 * (size_t)l->max_control_triangles);
    DFFD_CARVE(facet_m, double, 9 * (size_t)l->max_triangles);
    DFFD_CARVE(facet_list, uint32_t, l->max_triangles);
    DFFD_CARVE(facet_used, uint8_t, l->max_triangles);
    DFFD_CARVE(folded, uint8_t, l->max_triangles);
    DFFD_CARVE(tri_stiff, double, l->max_control_triangles);
    DFFD_CARVE(ctrl_hot, uint8_t, mc);
    DFFD_CARVE(b_half, double, 2 * n3);
    DFFD_CARVE(rows_ctrl, uint32_t, mc * nw);
    DFFD_CARVE(rows_pos, uint32_t, mc * nw);
    DFFD_CARVE(rows_base, uint64_t, mc * nw);
    DFFD_CARVE(rows_val, double, 3 * mc * nw);
    DFFD_CARVE(rows_U, double, 3 * mc * nw);
    DFFD_CARVE(order, uint32_t, no);
    DFFD_CARVE(sort_tmp, uint32_t, 2 * no);
    f->edge_hits = f->sort_tmp;  // the sort is over by the assembly
    DFFD_CARVE(hit_tri, uint32_t, no);
    DFFD_CARVE(hit_face, uint8_t, no);
    DFFD_CARVE(hit_bary, double, 3 * no);
    DFFD_CARVE(hit_n, double, 3 * no);
    DFFD_CARVE(hit_r, double, no);
    DFFD_CARVE(hit_w, double, no);
    DFFD_CARVE(dist, double, no);
    DFFD_CARVE(batch_q, double, 3 * (size_t)kPassBatch * nw);
    DFFD_CARVE(batch_hint, uint32_t, kPassBatch * nw);
    DFFD_CARVE(batch_slot, uint32_t, kPassBatch * nw);
    DFFD_CARVE(batch_hit, dffd_closest_hit, kPassBatch * nw);
    DFFD_CARVE(worker_status, dffd_status, nw);
    DFFD_CARVE(cam, double, 12 * (size_t)l->max_cameras);
    DFFD_CARVE(cam_scale, double, l->max_cameras);
    DFFD_CARVE(mask_tri, uint32_t, 3 * (size_t)l->max_triangles);
    DFFD_CARVE(mask_model, uint32_t, l->max_triangles);
    DFFD_CARVE(mask_compact, uint32_t, l->max_triangles);
    DFFD_CARVE(weight_sums, double, (no + 1023) / 1024 + 1);
#undef DFFD_CARVE
    return carve.status;
}

// The working memory's struct, then its arrays (object.h); on the caller's arena f->work.
dffd_status fit_layout(dffd_fit* f, dffd_arena* a, const dffd_fit_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    dffd::Carver carve(a);
    dffd_fit_work scratch;
    dffd_fit_work* w = dffd::carve_work(carve, &scratch);
    if (!w) return carve.status;
    const dffd_status st = layout(w, a, l);
    if (st != DFFD_OK || a->measuring) return st;
    memset(w->facet_used, 0, l->max_triangles);
    w->warm_points = w->warm_facets = w->warm_vertices = 0;
    f->work = w;
    return DFFD_OK;
}

bool finite_all(const double* x, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(x[i])) return false;
    return true;
}

// Validates the inputs and prepares the problem: normalisation, stiffness, cameras.
dffd_status setup(FitRun& pr, dffd_fit* fit, const dffd_binding* b, const uint32_t* control_triangles,
                  uint32_t n_control_triangles, const dffd_fit_data* data, const dffd_fit_options* o,
                  dffd_fit_report* report) {
    if (!(o->lambda >= 0.0) || !isfinite(o->lambda) || o->iterations > DFFD_FIT_MAX_ITERATIONS ||
        !(o->weight2d >= 0.0) || !isfinite(o->weight2d) || o->kernel > DFFD_FIT_KERNEL_ROBUST ||
        o->max_lm_steps == 0 || !(o->robust_mad_factor > 0.0) || !isfinite(o->robust_mad_factor) ||
        !(o->robust_floor >= 0.0) || !isfinite(o->robust_floor) ||
        !(o->lambda_final >= 0.0) || !isfinite(o->lambda_final) || (o->lambda_final > 0.0 && !(o->lambda > 0.0)) ||
        !(o->landmark_weight >= 0.0) || !isfinite(o->landmark_weight) || !(o->normal_max_angle >= 0.0) ||
        !(o->normal_max_angle <= 180.0) || o->fold_guard < DFFD_FIT_FOLDS_ALLOW || o->fold_guard > DFFD_FIT_FOLDS_LOCAL ||
        o->more_iterations > DFFD_FIT_MAX_ITERATIONS || !(o->more_min_drop >= 0.0) || !(o->more_min_drop < 1.0) ||
        !(o->more_min_motion >= 0.0) || !isfinite(o->more_min_motion) ||
        !(o->isolated_factor == 0.0 || (o->isolated_factor >= 1.0 && isfinite(o->isolated_factor))) ||
        (o->isolated_factor > 0.0 && (o->isolated_k == 0 || o->isolated_k > DFFD_FIT_ISOLATED_MAX_K)))
        return DFFD_ERR_INVALID_ARGUMENT;
    if (b->n_vertices == 0 || b->n_triangles == 0 || b->n_mesh_controls == 0) return DFFD_ERR_INVALID_ARGUMENT;
    if (b->n_levels > 1) return DFFD_ERR_INVALID_ARGUMENT;  // a merged coarse-to-fine binding does not fit
    if (!data) return DFFD_ERR_INVALID_ARGUMENT;
    const double* points = data->points;
    const uint32_t n_points = data->n_points;
    const dffd_obs2d* obs2d = data->obs2d;
    const uint32_t n_obs2d = data->n_obs2d;
    const double* cameras = data->cameras;
    const uint32_t n_cameras = data->n_cameras;
    if ((!points && n_points) || (!obs2d && n_obs2d) || (!cameras && n_cameras) ||
        (!control_triangles && n_control_triangles))
        return DFFD_ERR_INVALID_ARGUMENT;
    const uint32_t n_landmarks = data->n_landmarks;
    if ((!data->landmarks && n_landmarks) || (n_points == 0 && n_obs2d == 0 && n_landmarks == 0))
        return DFFD_ERR_INVALID_ARGUMENT;
    const dffd_fit_limits& l = fit->limits;
    if (b->n_vertices > l.max_vertices || b->n_triangles > l.max_triangles || b->n_controls > l.max_controls ||
        n_points > l.max_observations || n_obs2d > l.max_observations2d || n_cameras > l.max_cameras ||
        n_control_triangles > l.max_control_triangles || n_landmarks > l.max_landmarks)
        return DFFD_ERR_CAPACITY;
    if (!finite_all(points, 3 * (size_t)n_points) || !finite_all(cameras, 12 * (size_t)n_cameras))
        return DFFD_ERR_INVALID_ARGUMENT;
    if (data->point_weights)
        for (uint32_t j = 0; j < n_points; ++j)
            if (!(data->point_weights[j] >= 0.0) || !isfinite(data->point_weights[j])) return DFFD_ERR_INVALID_ARGUMENT;
    if (data->point_normals && !finite_all(data->point_normals, 3 * (size_t)n_points)) return DFFD_ERR_INVALID_ARGUMENT;
    for (uint32_t q = 0; q < n_landmarks; ++q) {
        const dffd_fit_landmark& lm = data->landmarks[q];
        double sum = 0.0;
        for (int k = 0; k < 3; ++k) {
            if (lm.vertex[k] >= b->n_vertices || !isfinite(lm.bary[k]) || lm.bary[k] < 0.0)
                return DFFD_ERR_INVALID_ARGUMENT;
            sum += lm.bary[k];
        }
        if (!(fabs(sum - 1.0) <= 1e-9) || !finite_all(lm.target, 3) || !(lm.weight >= 0.0) || !isfinite(lm.weight))
            return DFFD_ERR_INVALID_ARGUMENT;
    }
    for (uint32_t q = 0; q < n_obs2d; ++q)
        if (obs2d[q].vertex >= b->n_vertices || obs2d[q].camera >= n_cameras || !isfinite(obs2d[q].u) ||
            !isfinite(obs2d[q].v))
            return DFFD_ERR_INVALID_ARGUMENT;

    dffd_fit_work* f = fit->work;
    pr = FitRun{};
    pr.w = f;
    pr.b = b;
    pr.m = b->n_mesh_controls;
    pr.n3 = 3 * pr.m;
    pr.points = points;
    pr.n_points = n_points;  // until drop_isolated
    pr.n_given = n_points;
    pr.isolated_factor = o->isolated_factor;
    pr.isolated_k = o->isolated_k;
    pr.obs2d = obs2d;
    pr.n_obs2d = n_obs2d;
    pr.lambda = o->lambda;
    pr.workers = dffd::workers_of(o->parallel, f->workers);
    pr.c2 = o->weight2d;
    pr.point_weights = data->point_weights;
    pr.point_normals = o->normal_max_angle < 180.0 ? data->point_normals : nullptr;  // 180: no test
    pr.cos_max = dffd_cos(o->normal_max_angle * (3.14159265358979323846 / 180.0));
    pr.kernel = o->kernel;
    pr.mad_factor = o->robust_mad_factor;
    pr.floor_factor = o->robust_floor;
    pr.landmarks = data->landmarks;
    pr.n_landmarks = n_landmarks;
    pr.landmark_w = o->landmark_weight;
    pr.folds = (uint32_t)o->fold_guard;
    pr.fold_rest = o->fold_rest ? o->fold_rest : b->rest;
    if (o->fold_rest && !finite_all(o->fold_rest, 3 * (size_t)b->n_vertices)) return DFFD_ERR_INVALID_ARGUMENT;
    f->m = pr.m;
    // The triangles attractors attach to: every one, or the mask's, compacted.
    pr.attach_tri = b->triangles;
    pr.n_attach_tri = b->n_triangles;
    if (data->triangle_mask) {
        uint32_t k = 0;
        for (uint32_t t = 0; t < b->n_triangles; ++t) {
            f->mask_compact[t] = kNone;
            if (!data->triangle_mask[t]) continue;
            memcpy(f->mask_tri + 3 * (size_t)k, b->triangles + 3 * (size_t)t, 3 * sizeof(uint32_t));
            f->mask_model[k] = t;
            f->mask_compact[t] = k++;
        }
        if (k == 0) return DFFD_ERR_INVALID_ARGUMENT;  // no triangle may attract
        pr.attach_tri = f->mask_tri;
        pr.n_attach_tri = k;
        pr.masked = true;
    }

    // Normalisation: the model's bounding box.
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = b->rest[a];
    for (uint32_t k = 1; k < b->n_vertices; ++k)
        for (int a = 0; a < 3; ++a) {
            const double x = b->rest[3 * (size_t)k + a];
            if (x < lo[a]) lo[a] = x;
            if (x > hi[a]) hi[a] = x;
        }
    const double diag2 = (hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                         (hi[2] - lo[2]) * (hi[2] - lo[2]);
    if (!(diag2 > 0.0) || !isfinite(diag2)) return DFFD_ERR_DEGENERATE;
    f->L = sqrt(diag2);
    for (int a = 0; a < 3; ++a) f->centre[a] = 0.5 * (lo[a] + hi[a]);
    report->scale = f->L;

    // Stiffness of the control mesh at rest (cotangent weights do not depend on the scale), by
    // rows: its pattern (the diagonal and the control mesh's edges), then the same terms as
    // dffd_stiffness adds into a dense matrix, in the same order.
    {
        const dffd_status st = sparse_stiffness(f, b->control_rest, pr.m, control_triangles, n_control_triangles,
                                                &report->degenerate_control_facets, &report->first_degenerate_facet);
        if (st != DFFD_OK) return st;
    }
    // Cameras, acting on normalised coordinates: P [L x + c; 1]; their pixels per unit at the
    // model's centre (RMS singular value of the projection's Jacobian there).
    for (uint32_t c = 0; c < n_cameras; ++c) {
        const double* P = cameras + 12 * (size_t)c;
        double* Q = f->cam + 12 * (size_t)c;
        for (int r = 0; r < 3; ++r) {
            for (int a = 0; a < 3; ++a) Q[4 * r + a] = P[4 * r + a] * f->L;
            Q[4 * r + 3] = ((P[4 * r] * f->centre[0] + P[4 * r + 1] * f->centre[1]) + P[4 * r + 2] * f->centre[2]) + P[4 * r + 3];
        }
        const double h2 = Q[11];
        if (!(h2 > 0.0)) return DFFD_ERR_DEGENERATE;  // the model's centre is behind this camera
        const double u = Q[3] / h2, v = Q[7] / h2;
        double s = 0.0;
        for (int a = 0; a < 3; ++a) {
            const double ju = (Q[a] - u * Q[8 + a]) / h2, jv = (Q[4 + a] - v * Q[8 + a]) / h2;
            s += ju * ju + jv * jv;
        }
        f->cam_scale[c] = sqrt(0.5 * s);
        if (!(f->cam_scale[c] > 0.0) || !isfinite(f->cam_scale[c])) return DFFD_ERR_DEGENERATE;
    }

    return DFFD_OK;
}

// The linearised problem of an outer iteration as the LM loop (lm.h) sees it: the point S, the 3D
// terms linearised at S0. Without 2D observations it is quadratic: an undamped step (mu = 0,
// Gauss-Newton) reaches its minimum at once; the damping only comes in if the normal matrix is
// singular, or with the nonlinear 2D term.
struct InnerProblem {
    const FitRun* pr;
    const double* S0;
    double* S;
    double smax;  // the step's largest component
    uint32_t halvings;  // by the fold guard

    bool start(double* cost) {
        *cost = cost_at(*pr, S0, S);
        return true;
    }

    // The gradient at S: the 3D terms', the stiffness', the 2D terms'.
    double gradient_norm() {
        double* g = pr->w->gradient;
        gradient_3d(*pr, S0, S, g);
        regulariser(*pr, S, g);
        if (pr->n_obs2d) obs2d_terms(*pr, S, nullptr, g);
        if (pr->n_landmarks) landmark_terms(*pr, S, nullptr, g);
        double gmax = 0.0;
        for (uint32_t r = 0; r < pr->n3; ++r) gmax = fmax(gmax, fabs(g[r]));
        return gmax;
    }

    // factor = H + lambda K + the 2D term + mu D, rows and columns in the factorisation's order
    // (f->perm), the lower envelope only, D its diagonal (floored at 1e-9 of its largest entry);
    // factorised, then the step.
    bool solve(double mu) {
        dffd_fit_work* f = pr->w;
        const uint32_t n3 = pr->n3;
        double* A = f->factor;
        copy_normal_matrix(*pr);
        add_stiffness(*pr, A);
        if (pr->n_obs2d) obs2d_terms(*pr, S, A, nullptr);
        if (pr->n_landmarks) landmark_terms(*pr, S, A, nullptr);
        double dmax = 0.0;
        // Not fmax(dmax, A[..]): GCC 12.2 for AArch64 (Debian 12's g++, native or cross) dies
        // vectorising that reduction over the envelope's scattered diagonal (internal compiler
        // error in vect_transform_reduction at -O3). The same value: a NaN is skipped, as by fmax.
        for (uint32_t r = 0; r < n3; ++r) {
            const double a = A[at(f, r, r)];
            if (a > dmax) dmax = a;
        }
        for (uint32_t r = 0; r < n3; ++r) {
            const double d = fmax(A[at(f, r, r)], 1e-9 * dmax + 1e-300);
            f->damping[r] = d;
            A[at(f, r, r)] += mu * d;
        }
        if (!cholesky_env(A, n3, f->fenv, f->row_off, pr->workers)) return false;
        const double* g = f->gradient;
        for (uint32_t I = 0; I < pr->m; ++I)
            for (int a = 0; a < 3; ++a) f->perm_vec[3 * I + a] = -g[3 * (size_t)f->perm[I] + a];
        cholesky_env_solve(A, n3, f->fenv, f->row_off, f->perm_vec);
        for (uint32_t I = 0; I < pr->m; ++I)
            for (int a = 0; a < 3; ++a) f->step[3 * (size_t)f->perm[I] + a] = f->perm_vec[3 * I + a];
        smax = 0.0;
        for (uint32_t r = 0; r < n3; ++r) smax = fmax(smax, fabs(f->step[r]));
        return true;
    }

    double step_norm() const { return smax; }

    // The fold guard: the step halved until the model it gives turns no more triangles over
    // than the iteration started with (f->verts is free during the steps: the attachments are
    // assembled, and the next iteration deforms it again).
    bool trial(double* cost) {
        dffd_fit_work* f = pr->w;
        for (uint32_t r = 0; r < pr->n3; ++r) f->candidate[r] = S[r] + f->step[r];
        if (pr->folds == DFFD_FIT_FOLDS_HALVE) {
            for (uint32_t k = 0;; ++k) {
                deform(f, pr->b, f->candidate, f->verts);
                if (new_folds(*pr) == 0) break;
                if (k == 12) return false;
                ++halvings;
                for (uint32_t r = 0; r < pr->n3; ++r) {
                    f->step[r] *= 0.5;
                    f->candidate[r] = S[r] + f->step[r];
                }
            }
        }
        *cost = cost_at(*pr, S0, f->candidate);
        return true;
    }

    void accept() { memcpy(S, pr->w->candidate, sizeof(double) * pr->n3); }
};

// The LM loop's options for the fit's options (with or without 2D observations).
// The gradient test only stops at an exact zero; mu from 1e-6 with the 2D term (else undamped),
// times 10 after a rejected step or a failed factorisation, times 0.1 after a taken one.
dffd::lm::Options inner_options(const dffd_fit_options& o, bool nonlinear) {
    const dffd::lm::Damping mu{nonlinear ? 1e-6 : 0.0, 1e-6, 1e-12, 1e16, 10.0, 10.0, 0.1, 1.0};
    return dffd::lm::Options{o.max_lm_steps, 1e-300, o.step_tolerance, o.cost_tolerance, !nonlinear, mu};
}

uint32_t fit_termination(dffd::lm::Termination t) {
    switch (t) {
        case dffd::lm::Termination::kGradient: return DFFD_FIT_LM_OPTIMUM;
        case dffd::lm::Termination::kStep: return DFFD_FIT_LM_STEP;
        case dffd::lm::Termination::kCost: return DFFD_FIT_LM_COST;
        case dffd::lm::Termination::kMaxIterations: return DFFD_FIT_LM_MAX_STEPS;
        case dffd::lm::Termination::kNoDecrease: return DFFD_FIT_LM_NO_DECREASE;
    }
    return DFFD_FIT_LM_MAX_STEPS;
}

}  // namespace

extern "C" {

const char* dffd_fit_termination_str(uint32_t t) {
    switch (t) {
        case DFFD_FIT_LM_MAX_STEPS: return "max_steps";
        case DFFD_FIT_LM_COST: return "cost";
        case DFFD_FIT_LM_STEP: return "step";
        case DFFD_FIT_LM_NO_DECREASE: return "no_decrease";
        case DFFD_FIT_LM_OPTIMUM: return "optimum";
    }
    return "unknown";
}

void dffd_fit_options_default(dffd_fit_options* o) {
    o->lambda = 1.0;
    o->iterations = 3;
    o->max_lm_steps = 20;
    o->kernel = DFFD_FIT_KERNEL_ROBUST;
    o->weight2d = 1.0;
    o->cost_tolerance = 1e-12;
    o->step_tolerance = 1e-12;
    o->progress = nullptr;
    o->parallel = nullptr;
    o->progress_user = nullptr;
    o->clock = nullptr;
    o->clock_user = nullptr;
    o->robust_mad_factor = 3.0;
    o->robust_floor = 1.0;
    o->lambda_final = 0.0;
    o->landmark_weight = 1.0;
    o->normal_max_angle = 60.0;
    o->fold_guard = DFFD_FIT_FOLDS_LOCAL;
    o->more_iterations = 0;
    o->more_min_drop = 0.1;
    o->more_min_motion = 0.004;
    o->fold_rest = nullptr;
    o->final_figures = 1;
    o->warm_start = 0;
    o->isolated_factor = 2.5;
    o->isolated_k = 8;
}

size_t dffd_fit_size(const dffd_fit_limits* limits) { return dffd::measure<dffd_fit>(limits, fit_layout); }

dffd_status dffd_fit_init(dffd_fit* f, dffd_arena* arena, const dffd_fit_limits* limits) {
    return dffd::init(f, arena, limits, fit_layout);
}

void dffd_fit_data_default(dffd_fit_data* data) { memset(data, 0, sizeof *data); }

dffd_status dffd_fit_run(dffd_fit* fit, const dffd_binding* b, const uint32_t* control_triangles,
                         uint32_t n_control_triangles, const dffd_fit_data* data,
                         const dffd_fit_options* options, double* displacements, double* vertices,
                         dffd_fit_report* report) {
    if (!fit || !b || !data || !displacements || !vertices || !report) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(fit);
    memset(report, 0, sizeof *report);
    dffd_fit_options defaults;
    dffd_fit_options_default(&defaults);
    const dffd_fit_options* o = options ? options : &defaults;
    FitRun pr;
    {
        const dffd_status st = setup(pr, fit, b, control_triangles, n_control_triangles, data, o, report);
        if (st != DFFD_OK) return st;
    }
    dffd_fit_work* f = pr.w;
    double* S = f->state;
    memset(S, 0, sizeof(double) * pr.n3);
    {
        const dffd_status st = order_controls(pr, control_triangles, n_control_triangles);
        if (st != DFFD_OK) return st;
    }
    // The attractors in Morton order, the isolated ones dropped (or as the last pass left them).
    const bool warm = o->warm_start && pr.n_given && warm_usable(pr);
    if (warm) {
        pr.n_points = f->warm_kept;
    } else {
        start_attachments(f, pr.points, pr.n_given);
        pr.n_points = drop_isolated(f, pr.points, pr.n_given, pr.isolated_factor, pr.isolated_k);
    }
    report->isolated = pr.n_given - pr.n_points;
    const uint32_t n_points = pr.n_points, n_obs2d = pr.n_obs2d;
    const uint32_t n3 = pr.n3;

    // The options' clock, if any (0 without one).
    auto tick = [o]() { return o->clock ? o->clock(o->clock_user) : 0.0; };
    // The iterations to run: o->iterations, and more while more_iterations allows (see fit.h).
    uint32_t n_its = o->iterations, more_left = o->more_iterations;
    double prev_med = 0.0, last_motion = 0.0;
    for (uint32_t it = 0; it <= n_its; ++it) {
        const double t_start = tick();
        deform(f, b, S, f->verts);
        const bool may_extend = more_left > 0 && it == n_its && it > 0 && n_points && n_its < DFFD_FIT_MAX_ITERATIONS;
        if (it == n_its && !o->final_figures && !may_extend) break;  // the model is deformed; no figures wanted
        if (n_points) {
            const dffd_status st = attach(pr, it > 0 || warm);
            if (st != DFFD_OK) return st;
        }
        double med = 0.0, rms = 0.0, mean_w = 0.0;
        // Weights from the distances (the median of the same distances the report shows).
        if (n_points) {
            distance_figures(f, n_points, &med, &rms);
            const bool moving = o->more_min_motion > 0.0 && last_motion > o->more_min_motion;
            if (may_extend && (med < (1.0 - o->more_min_drop) * prev_med || moving)) {
                ++n_its;
                --more_left;
            }
            // distance_figures reordered f->dist: the weights come from r (not after the last
            // attachment, which only gives the final figures).
            if (it < n_its) mean_w = set_weights(pr, med, it == 0);
        }
        const double t_attached = tick();
        if (it == n_its && !o->final_figures) break;  // measured for more_iterations only
        if (it == n_its) {
            report->median_final = med;
            report->rms_final = rms;
            report->final_attach_seconds = t_attached - t_start;
            final_distances(f, n_points, &report->mean_final, &report->p90_final, &report->p95_final,
                            &report->max_final);
            report->landmark_rms_final = landmark_rms(pr, S);
            report->inverted_final = inverted_triangles(pr);
            break;
        }
        dffd_fit_iteration& rep = report->it[it];
        rep.median_distance = med;
        prev_med = med;
        rep.rms_distance = rms;
        if (it == 0)
            final_distances(f, n_points, &report->mean_start, &report->p90_start, &report->p95_start,
                            &report->max_start);
        rep.attach_seconds = t_attached - t_start;
        rep.mean_weight = mean_w;
        rep.landmark_rms = landmark_rms(pr, S);
        rep.inverted = inverted_triangles(pr, true);
        // The stiffness schedule: lambda to lambda_final geometrically over the iterations.
        if (o->lambda_final > 0.0 && o->iterations > 1)
            pr.lambda = it >= o->iterations ? o->lambda_final
                                                : o->lambda * dffd_exp((double)it / (o->iterations - 1) *
                                                                       dffd_log(o->lambda_final / o->lambda));
        rep.lambda = pr.lambda;
        if (n_points) assemble(pr);
        else {
            memset(f->H, 0, sizeof(double) * (size_t)f->row_off[n3]);
            memset(f->rhs, 0, sizeof(double) * n3);
            pr.E0 = 0.0;
        }
        const double t_assembled = tick();
        rep.assemble_seconds = t_assembled - t_attached;
        // Levenberg-Marquardt on the linearised problem, from S0 = S.
        memcpy(f->lin_point, S, sizeof(double) * n3);
        InnerProblem inner{&pr, f->lin_point, S, 0.0, 0};
        dffd::lm::Summary sum = dffd::lm::solve(inner, inner_options(*o, n_obs2d > 0));
        // The stiffening guards: the solve again from the same start while the model it gives
        // folds a triangle that was not folded (f->verts is free here: the next iteration deforms
        // it again). STIFFEN doubles lambda each time; LOCAL first doubles, up to
        // kLocalStiffenings times, the stiffness of the control triangles with at least kHotCorners
        // corners in the rows of a new fold's corners (the rest of the control mesh keeps its
        // lambda), then, if folds remain,
        // goes on as STIFFEN. The multipliers are 1 again for the next iteration.
        if (pr.folds == DFFD_FIT_FOLDS_STIFFEN || pr.folds == DFFD_FIT_FOLDS_LOCAL) {
            const double lambda_it = pr.lambda;
            const bool local = pr.folds == DFFD_FIT_FOLDS_LOCAL && n_control_triangles;
            bool scaled = false;
            if (local)
                for (uint32_t t = 0; t < n_control_triangles; ++t) f->tri_stiff[t] = 1.0;
            for (uint32_t k = 0; k < (local ? kLocalStiffenings : 0) + kStiffenings; ++k) {
                deform(f, b, S, f->verts);
                if (local && k < kLocalStiffenings) {
                    if (new_folds(pr, true) == 0) break;
                    for (uint32_t t = 0; t < n_control_triangles; ++t) {
                        const uint32_t* c = control_triangles + 3 * (size_t)t;
                        if ((uint32_t)f->ctrl_hot[c[0]] + f->ctrl_hot[c[1]] + f->ctrl_hot[c[2]] >= kHotCorners) f->tri_stiff[t] *= 2.0;
                    }
                    scaled_stiffness(f, b->control_rest, pr.m, control_triangles, n_control_triangles, f->tri_stiff);
                    scaled = true;
                } else {
                    if (new_folds(pr) == 0) break;
                    pr.lambda *= 2.0;
                }
                memcpy(S, f->lin_point, sizeof(double) * n3);
                InnerProblem again{&pr, f->lin_point, S, 0.0, 0};
                sum = dffd::lm::solve(again, inner_options(*o, n_obs2d > 0));
                ++rep.fold_stiffenings;
            }
            rep.lambda = pr.lambda;
            pr.lambda = lambda_it;
            if (scaled)  // K at rest again: the same terms as at setup, the same bits
                scaled_stiffness(f, b->control_rest, pr.m, control_triangles, n_control_triangles, nullptr);
        }
        rep.solve_seconds = tick() - t_assembled;
        rep.motion = last_motion = vertex_motion(b, S, f->lin_point, pr.m);
        rep.cost_before = sum.initial_cost;
        rep.cost_after = sum.final_cost;
        rep.lm_steps = sum.iterations;
        rep.lm_accepted = sum.accepted;
        rep.termination = fit_termination(sum.termination);
        rep.fold_halvings = inner.halvings;
        report->iterations = it + 1;
        report->cost_final = sum.final_cost;
        if (o->progress) o->progress(o->progress_user, it, &rep);
    }
    // Outputs in input units: the state is normalised.
    for (uint32_t i = 0; i < b->n_controls; ++i)
        for (int a = 0; a < 3; ++a)
            displacements[3 * (size_t)i + a] = i < pr.m ? S[3 * i + a] * f->L : 0.0;
    memcpy(vertices, f->verts, sizeof(double) * 3 * (size_t)b->n_vertices);
    for (size_t i = 0; i < 3 * (size_t)b->n_vertices; ++i)
        if (!isfinite(vertices[i])) return DFFD_ERR_NUMERIC;
    return DFFD_OK;
}

dffd_status dffd_fit_normal_matrix(const dffd_fit* fit, double* out) {
    if (!fit || !out) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(fit);
    const dffd_fit_work* f = fit->work;
    if (f->m == 0) return DFFD_ERR_STATE;  // nothing run or linearised
    const uint32_t n3 = 3 * f->m;
    for (uint32_t r = 0; r < n3; ++r) {
        const uint32_t R = spos(f, r);
        for (uint32_t c = 0; c < n3; ++c) {
            const uint32_t C = spos(f, c);
            const uint32_t hi = R > C ? R : C, lo = R > C ? C : R;
            out[(size_t)r * n3 + c] = lo >= f->fenv[hi] ? f->H[at(f, hi, lo)] : 0.0;
        }
    }
    return DFFD_OK;
}

dffd_status dffd_fit_linearise(dffd_fit* fit, const dffd_binding* b, const dffd_fit_data* data,
                               const double* state, const dffd_fit_options* options) {
    FitRun pr;
    const dffd_status st = attach_at(fit, b, data, state, options, &pr, nullptr, nullptr);
    if (st != DFFD_OK) return st;
    assemble(pr);
    return DFFD_OK;
}

}  // extern "C"

dffd_status dffd::fit::attach_at(dffd_fit* fit, const dffd_binding* b, const dffd_fit_data* data, const double* state,
                                 const dffd_fit_options* options, FitRun* run, double* median, double* rms) {
    if (!fit || !b || !data) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(fit);
    dffd_fit_options defaults;
    dffd_fit_options_default(&defaults);
    const dffd_fit_options* o = options ? options : &defaults;
    dffd_fit_report report;
    memset(&report, 0, sizeof report);
    FitRun pr;
    dffd_fit_data attractors;  // the 3D attractors only
    dffd_fit_data_default(&attractors);
    attractors.points = data->points;
    attractors.n_points = data->n_points;
    dffd_status st = setup(pr, fit, b, nullptr, 0, &attractors, o, &report);
    if (st != DFFD_OK) return st;
    dffd_fit_work* f = pr.w;
    if (state) memcpy(f->state, state, sizeof(double) * pr.n3);
    else memset(f->state, 0, sizeof(double) * pr.n3);
    st = order_controls(pr, nullptr, 0);
    if (st != DFFD_OK) return st;
    deform(f, b, f->state, f->verts);
    start_attachments(f, pr.points, pr.n_given);
    pr.n_points = drop_isolated(f, pr.points, pr.n_given, pr.isolated_factor, pr.isolated_k);
    st = attach(pr, false);
    if (st != DFFD_OK) return st;
    double med = 0.0, r = 0.0;
    distance_figures(f, pr.n_points, &med, &r);
    set_weights(pr, med, true);
    if (run) *run = pr;
    if (median) *median = med;
    if (rms) *rms = r;
    return DFFD_OK;
}
