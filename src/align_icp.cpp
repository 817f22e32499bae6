// dffd: ICP of the model to a point cloud (see include/dffd/align.h).
//
// Besl & McKay (PAMI 1992) with the model fixed and the data mapped by T^-1, so the model's
// closest-point hierarchy (closest.h) is built once per run; weights exp(-d / median d) and a
// cut-off at `trim` medians (Zhang, IJCV 1994, uses a similar adaptive distance threshold). The
// starts and the first iterations use the weighted closed form of align_internal.h
// (point-to-point) with Besl & McKay's acceleration (section IV.C); near the answer the
// iterations become point-to-plane Gauss-Newton steps (Chen & Medioni 1992; update_plane).
#include "align_internal.h"  // first: it configures Eigen
#include "closest_pass.h"
#include "object.h"
#include "sort_internal.h"
#include "spatial_sort.h"
#include "tasks.h"

namespace {

using namespace dffd_align_internal;

constexpr uint32_t kMaxIcpPoints = 1u << 28;

bool icp_limits_valid(const dffd_icp_limits* l) {
    return l && l->max_points >= 1 && l->max_points <= kMaxIcpPoints && l->max_vertices >= 1 &&
           l->max_triangles >= 1 && l->max_workers <= 256;
}

}  // namespace

// ICP's working memory (dffd_icp.work), carved by dffd_icp_init.
struct dffd_icp_work {
    dffd_closest closest; // the model's closest-point structure
    double* matched;      // 3 per data point: its closest model point (model frame)
    double* normal;       // 3 per data point: the distance's gradient there (model frame)
    double* dist;         // per data point: data-space distance to the model
    double* scratch;      // per data point: selection buffer for the median
    uint32_t* hint;       // per data point: its last closest triangle
    uint32_t* order;      // the data points in Morton order (the queries' order)
    uint32_t* sort_tmp;   // 2 per data point: the sort's scratch
    double* batch_q;      // per worker: a batch of 64 queries, their hints, positions and answers
    uint32_t* batch_hint;
    uint32_t* batch_idx;
    dffd_closest_hit* batch_hit;
    dffd_status* worker_status;
    uint32_t workers;     // per-worker batch copies (max_workers, at least 1)
};

namespace {

// The working struct, the model's closest-point structure, then the per-point and per-worker
// arrays (object.h).
dffd_status icp_layout(dffd_icp* o, dffd_arena* a, const dffd_icp_limits* l) {
    if (!icp_limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    dffd::Carver carve(a);
    dffd_icp_work scratch;
    dffd_icp_work* icp = dffd::carve_work(carve, &scratch);
    if (!icp) return carve.status;
    const dffd_closest_limits cl{l->max_vertices, l->max_triangles};
    const dffd_status st = dffd_closest_init(&icp->closest, a, &cl);
    if (st != DFFD_OK) return st;
    const size_t n = l->max_points;
    const uint32_t workers = l->max_workers > 1 ? l->max_workers : 1;
    const size_t batch = (size_t)dffd::kPassBatch * workers;
    carve(icp->matched, 3 * n, alignof(double));
    carve(icp->normal, 3 * n, alignof(double));
    carve(icp->dist, n, alignof(double));
    carve(icp->scratch, n, alignof(double));
    carve(icp->hint, n, alignof(uint32_t));
    carve(icp->order, n, alignof(uint32_t));
    carve(icp->sort_tmp, 2 * n, alignof(uint32_t));
    carve(icp->batch_q, 3 * batch, alignof(double));
    carve(icp->batch_hint, batch, alignof(uint32_t));
    carve(icp->batch_idx, batch, alignof(uint32_t));
    carve(icp->batch_hit, batch, alignof(dffd_closest_hit));
    carve(icp->worker_status, workers, alignof(dffd_status));
    icp->workers = workers;
    if (carve.status == DFFD_OK && !a->measuring) o->work = icp;
    return carve.status;
}

struct IcpProblem {
    dffd_icp_work* icp;
    const double* model;         // vertices and triangles (the facet normals of the matches)
    const uint32_t* triangles;
    const double* points;
    uint32_t n;
    dffd::Workers workers;     // the caller's, at most icp->workers
    int with_scale;
    double trim;
    double diagonal;  // of the model's bounding box
    Vec3 lo, hi;      // the model's bounding box
};

struct Matched {
    double median = 0;
    uint32_t count = 0;
    double sum2 = 0;  // sum of squared distances
    double mse = 0;   // the robust objective: weighted mean of d^2 with this median's weights
};

inline double icp_weight(const IcpProblem& pr, double d, double median) {
    if (pr.trim > 0 && d > pr.trim * median) return 0.0;
    return dffd_exp(-d / median);
}

// The data points as a closest-point pass (closest_pass.h): position p is data point order[p],
// queried when j = order[p] is a multiple of stride, mapped to the model's frame by T^-1 and hinted
// by its last triangle; its answer gives its hint, matched point, normal and distance (in data
// units: the pose's scale times the model's). The residuals are in units of the model's diagonal.
struct DataPoints {
    const IcpProblem* pr;
    const dffd_similarity* inv;  // data -> model frame
    uint32_t stride;
    double scale;

    bool query(uint32_t p, double* x, uint32_t* hint) const {
        const dffd_icp_work* icp = pr->icp;
        const uint32_t j = icp->order[p];
        if (j % stride != 0) return false;
        const Vec3 y = apply(*inv, load3(pr->points + 3 * (size_t)j));
        for (int k = 0; k < 3; ++k) x[k] = y(k);
        *hint = icp->hint[j];
        return true;
    }

    // The normal is the pass's residual direction (the fit's rule, closest_pass.h): the distance's
    // gradient at the query (model frame), the facet's normal on a face (either side: the
    // residual's sign follows), the direction from the closest point on an edge or a vertex;
    // the facet's normal for a query on the surface, or a zero vector there for a zero-area facet
    // (that pair then pulls nothing).
    void store(uint32_t p, const double*, const dffd_closest_hit& h, const dffd::Residual& res) const {
        dffd_icp_work* icp = pr->icp;
        const uint32_t j = icp->order[p];
        icp->hint[j] = h.triangle;
        for (int k = 0; k < 3; ++k) {
            icp->matched[3 * (size_t)j + k] = h.point[k];
            icp->normal[3 * (size_t)j + k] = res.n[k];
        }
        icp->dist[j] = scale * sqrt(h.dist2);
    }
};

void match_task(void* ctx, uint32_t t, uint32_t w) { dffd::pass_task<DataPoints>(ctx, t, w); }

// Matches the data points 0, stride, 2 stride, ... at pose T: closest model points, distances.
dffd_status match(const IcpProblem& pr, const dffd_similarity& T, uint32_t stride, Matched& out) {
    dffd_similarity inv;
    dffd_similarity_inverse(&T, &inv);
    dffd_icp_work* icp = pr.icp;
    uint32_t m = 0;
    double sum2 = 0;
    // The points j = 0 mod stride, in the data's Morton order (icp->order: a similarity keeps
    // them coherent), queried in batches, a task per 64 stride positions; then the figures in
    // that order (the same bits with any number of workers).
    const DataPoints source{&pr, &inv, stride, T.scale};
    const dffd::Pass<DataPoints> pass{&icp->closest, pr.model, pr.triangles, 1.0 / pr.diagonal, &source,
                                      dffd::PassBuffers{icp->batch_q, icp->batch_hint, icp->batch_idx, icp->batch_hit,
                                                        icp->worker_status, icp->workers},
                                      pr.n, (uint64_t)dffd::kPassBatch * stride};
    const dffd_status st = dffd::run_pass(pr.workers, pass, match_task);
    if (st != DFFD_OK) return st;
    for (uint32_t p = 0; p < pr.n; ++p) {
        const uint32_t j = icp->order[p];
        if (j % stride != 0) continue;
        const double d = icp->dist[j];
        icp->scratch[m++] = d;
        sum2 += d * d;
    }
    if (m == 0) return DFFD_ERR_DEGENERATE;
    out.count = m;
    out.sum2 = sum2;
    out.median = dffd::median_lower(icp->scratch, m);
    // An exact fit has median 0: keep the kernel finite.
    const double floor_d = 1e-12 * pr.diagonal * T.scale;
    if (!(out.median > floor_d)) out.median = floor_d;
    double sw = 0, swd = 0;
    for (uint32_t j = 0; j < pr.n; j += stride) {
        const double d = icp->dist[j], w = icp_weight(pr, d, out.median);
        sw += w;
        swd += w * d * d;
        if (j > 0xffffffffu - stride) break;
    }
    out.mse = sw > 0 ? swd / sw : INFINITY;
    return isfinite(sum2) ? DFFD_OK : DFFD_ERR_NUMERIC;
}

// The weighted closed-form update from the current matches; *mse: its weighted mean square
// residual, sum w |y' - s R x'|^2 / sum w = (tr Cy - 2 s tr(R S) + s^2 tr Cx) / sum w.
dffd_status update(const IcpProblem& pr, const dffd_similarity& T, uint32_t stride, const Matched& mt,
                   dffd_similarity& next, double* mse) {
    const dffd_icp_work* icp = pr.icp;
    auto pair = [&](uint32_t i, Vec3& x, Vec3& y) -> double {
        const size_t j = (size_t)i * stride;
        x = load3(icp->matched + 3 * j);
        y = load3(pr.points + 3 * j);
        return icp_weight(pr, icp->dist[j], mt.median);
    };
    const uint32_t count = (pr.n - 1) / stride + 1;
    Moments m;
    accumulate(pair, count, m);
    Solved sv;
    const dffd_status st = solve_moments(m, pr.with_scale, T.scale, sv);
    if (st != DFFD_OK) return st;
    set_similarity(sv.R, sv.s, sv.t, &next);
    *mse = fmax(0.0, (m.Cy.trace() - 2 * sv.s * (sv.R * m.S).trace() + sv.s * sv.s * m.Cx.trace()) / m.w);
    return DFFD_OK;
}

// The point-to-plane update (Chen & Medioni, IVC 1992): one Gauss-Newton step on
// sum w (n . (T^-1 y - x))^2 over the pose, the matches x, their normals n (the distance's
// gradient) and the weights fixed. The data map to the model frame by T^-1; the step is a small
// similarity D about the model's box centre c, D(z) = c + e^sigma R(omega) (z - c) + tau,
// linearised as z + omega x (z - c) + sigma (z - c) + tau, and the new pose is T o D^-1. The
// rotation and scale unknowns are scaled by the box diagonal so that the 7 x 7 (rigid: 6 x 6)
// system is well conditioned; steps are capped at 0.25 rad, 10% of the diagonal and 10% of scale.
// At the distance's minimum the residual n . (z - x) is the distance itself, so its fixed points
// are those of point-to-point ICP; near them it converges in a few iterations where
// point-to-point ICP crawls (linear convergence along the surface).
dffd_status update_plane(const IcpProblem& pr, const dffd_similarity& T, const Matched& mt, dffd_similarity& next) {
    const dffd_icp_work* icp = pr.icp;
    dffd_similarity inv;
    dffd_similarity_inverse(&T, &inv);
    const Vec3 c = 0.5 * (pr.lo + pr.hi);
    const double D = pr.diagonal;
    Mat7 H = Mat7::Zero();
    Vec7 g = Vec7::Zero();
    uint32_t used = 0;
    for (uint32_t j = 0; j < pr.n; ++j) {
        const double w = icp_weight(pr, icp->dist[j], mt.median);
        if (!(w > 0)) continue;
        const Vec3 nv = load3(icp->normal + 3 * (size_t)j);
        const Vec3 z = apply(inv, load3(pr.points + 3 * (size_t)j));
        const Vec3 p = z - c;
        const double r = nv.dot(z - load3(icp->matched + 3 * (size_t)j));
        Vec7 J;
        J.head<3>() = p.cross(nv) / D;
        J.segment<3>(3) = nv;
        J(6) = pr.with_scale ? nv.dot(p) / D : 0.0;
        H.selfadjointView<Eigen::Lower>().rankUpdate(J, w);
        g += (w * r) * J;
        ++used;
    }
    if (used < 7) return DFFD_ERR_DEGENERATE;
    H = H.selfadjointView<Eigen::Lower>();
    if (!pr.with_scale) H(6, 6) = 1.0;  // the scale stays
    // A relative floor on the diagonal keeps the directions the data leave free (a planar cloud's
    // slide) at rest instead of singular.
    const double floor_d = 1e-12 * H.diagonal().maxCoeff() + 1e-300;
    for (int k = 0; k < 7; ++k) H(k, k) += floor_d;
    Eigen::LDLT<Mat7> ldlt(H);
    if (ldlt.info() != Eigen::Success) return DFFD_ERR_DEGENERATE;
    Vec7 x = -ldlt.solve(g);
    if (!x.allFinite()) return DFFD_ERR_NUMERIC;
    Vec3 omega = x.head<3>() / D, tau = x.segment<3>(3);
    double sigma = pr.with_scale ? x(6) / D : 0.0;
    double cap = 1.0;
    if (omega.norm() > 0.25) cap = fmin(cap, 0.25 / omega.norm());
    if (tau.norm() > 0.1 * D) cap = fmin(cap, 0.1 * D / tau.norm());
    if (fabs(sigma) > 0.1) cap = fmin(cap, 0.1 / fabs(sigma));
    omega *= cap;
    tau *= cap;
    sigma *= cap;
    const Mat3 R = quaternion_rotation(quaternion_exp(omega));
    const double s = dffd_exp(sigma);
    dffd_similarity step, step_inv;
    set_similarity(R, s, Vec3(c + tau - s * (R * c)), &step);
    dffd_similarity_inverse(&step, &step_inv);
    dffd_similarity_compose(&T, &step_inv, &next);
    return dffd_similarity_check(&next) == DFFD_OK ? DFFD_OK : DFFD_ERR_NUMERIC;
}

// Largest displacement of a corner of the model's box between a and b.
double motion(const IcpProblem& pr, const dffd_similarity& a, const dffd_similarity& b) {
    double worst = 0;
    for (int c = 0; c < 8; ++c) {
        const Vec3 p((c & 1) ? pr.hi(0) : pr.lo(0), (c & 2) ? pr.hi(1) : pr.lo(1), (c & 4) ? pr.hi(2) : pr.lo(2));
        worst = fmax(worst, (apply(a, p) - apply(b, p)).norm());
    }
    return worst;
}

// The registration vector of Besl & McKay (section III.C), made dimensionless: the rotation's
// unit quaternion, the position of the model's box centre over the diagonal, the log of s.
using Vec8 = Eigen::Matrix<double, 8, 1>;

Vec8 registration_vector(const IcpProblem& pr, const dffd_similarity& T, const Vec8* previous) {
    Vec8 x;
    Vec4 q = rotation_quaternion(rotation_of(T));
    if (previous && q.dot(previous->head<4>()) < 0) q = -q;  // the same rotation, continuous path
    x.head<4>() = q;
    x.segment<3>(4) = apply(T, 0.5 * (pr.lo + pr.hi)) / pr.diagonal;
    x(7) = dffd_log(T.scale);
    return x;
}

void similarity_of(const IcpProblem& pr, const Vec8& x, dffd_similarity* T) {
    const Vec4 q = x.head<4>() / x.head<4>().norm();
    const Mat3 R = quaternion_rotation(q);
    const double s = dffd_exp(x(7));
    set_similarity(R, s, Vec3(x.segment<3>(4) * pr.diagonal) - s * (R * (0.5 * (pr.lo + pr.hi))), T);
}

// Besl & McKay's accelerated ICP (section IV.C): when the last two steps of the registration
// vector turn by less than 10 degrees, fit a line and a parabola to the objective over the
// path length of the last three registrations and jump along the last step (at most 25 steps).
// Returns the length of the jump, 0 for none.
double acceleration(const Vec8 x[3], const double d[3]) {
    const Vec8 a = x[2] - x[1], b = x[1] - x[0];
    const double na = a.norm(), nb = b.norm();
    if (!(na > 0) || !(nb > 0)) return 0;
    const double cos10 = 0.98480775301220806;
    if (a.dot(b) < cos10 * na * nb) return 0;
    // Objective at path positions v = -(na + nb), -na, 0.
    const double v0 = -(na + nb), v1 = -na;
    // Line by least squares through the three points, and the parabola through them.
    const double vm = (v0 + v1) / 3, dm = (d[0] + d[1] + d[2]) / 3;
    const double sxx = (v0 - vm) * (v0 - vm) + (v1 - vm) * (v1 - vm) + vm * vm;
    const double sxy = (v0 - vm) * (d[0] - dm) + (v1 - vm) * (d[1] - dm) + (0 - vm) * (d[2] - dm);
    if (!(sxx > 0)) return 0;
    const double a1 = sxy / sxx, b1 = dm - a1 * vm;
    if (!(a1 < 0)) return 0;  // the objective is not falling along the path
    const double vline = -b1 / a1;
    // Parabola d = a2 v^2 + b2 v + c2 through (v0, d0), (v1, d1), (0, d2).
    const double c2 = d[2];
    const double r0 = (d[0] - c2) / v0, r1 = (d[1] - c2) / v1;  // = a2 v + b2
    const double a2 = (r0 - r1) / (v0 - v1), b2 = r0 - a2 * v0;
    const double vpar = a2 > 0 ? -b2 / (2 * a2) : INFINITY;  // no minimum ahead when concave
    // The nearest of the line's zero and the parabola's minimum ahead, at most 25 steps (the
    // paper's cases reduce to this when both are ahead).
    double v = 25 * na;
    if (vline > 0 && vline < v) v = vline;
    if (vpar > 0 && vpar < v) v = vpar;
    return isfinite(v) && v > 0 ? v : 0;
}

// Runs ICP iterations from T (every stride-th data point), accelerated; *done iterations.
// A jump whose objective turns out higher than before it is undone (a safeguard the paper
// does not need for its monotone unweighted objective; ours is reweighted).
// plane: once a point-to-point update moves the model's box by at most kPlaneSwitch of its
// diagonal, the remaining iterations are point-to-plane (update_plane; stride 1 only): the
// point-to-point steps, robust from far, bring the pose near; the point-to-plane steps finish.
// (Measured on the tests' noisy heads: switching at 1e-2 or from the first iteration gives the
// same poses, 25 to 33 iterations instead of 46 to 79; at 1e-3, 28 to 49.)
constexpr double kPlaneSwitch = 1e-2;

dffd_status icp_iterate(const IcpProblem& pr, dffd_similarity& T, uint32_t stride, uint32_t iterations,
                        double tolerance, bool plane, uint32_t* done, bool* converged) {
    bool plane_mode = false;
    *converged = false;
    *done = 0;
    Vec8 hist_x[3];
    double hist_d[3];
    uint32_t hist = 0, cooldown = 0;
    bool jumped = false;
    dffd_similarity before_jump = T;
    double d_before_jump = 0;
    for (uint32_t k = 0; k < iterations; ++k) {
        Matched mt;
        dffd_status st = match(pr, T, stride, mt);
        if (st != DFFD_OK) return st;
        if (jumped && !(mt.mse <= d_before_jump)) {
            T = before_jump;  // undo the jump
            jumped = false;
            hist = 0;
            cooldown = 3;
            st = match(pr, T, stride, mt);
            if (st != DFFD_OK) return st;
        }
        jumped = false;
        dffd_similarity next;
        double d = 0;
        st = plane_mode ? update_plane(pr, T, mt, next) : update(pr, T, stride, mt, next, &d);
        if (st != DFFD_OK) return st;
        ++*done;
        const double mv = motion(pr, T, next);
        T = next;
        if (mv <= tolerance * pr.diagonal * T.scale) {
            *converged = true;
            break;
        }
        if (plane_mode) continue;
        if (plane && stride == 1 && mv <= kPlaneSwitch * pr.diagonal * T.scale) {
            plane_mode = true;
            continue;
        }
        // History of (registration, objective after it).
        if (hist == 3) {
            hist_x[0] = hist_x[1];
            hist_x[1] = hist_x[2];
            hist_d[0] = hist_d[1];
            hist_d[1] = hist_d[2];
            hist = 2;
        }
        hist_x[hist] = registration_vector(pr, T, hist > 0 ? &hist_x[hist - 1] : nullptr);
        hist_d[hist] = d;
        ++hist;
        if (cooldown > 0) {
            --cooldown;
            continue;
        }
        if (hist == 3) {
            const double v = acceleration(hist_x, hist_d);
            if (v > 0) {
                const Vec8 step = hist_x[2] - hist_x[1];
                dffd_similarity J;
                similarity_of(pr, hist_x[2] + (v / step.norm()) * step, &J);
                if (dffd_similarity_check(&J) == DFFD_OK) {
                    before_jump = T;
                    d_before_jump = d;
                    T = J;
                    jumped = true;
                    hist = 0;
                }
            }
        }
    }
    return DFFD_OK;
}

bool icp_options_valid(const dffd_icp_options* o) {
    return o && (o->axis_starts == 0 || o->axis_starts == 4 || o->axis_starts == 24) &&
           o->max_iterations >= 1 && isfinite(o->tolerance) && o->tolerance >= 0 && isfinite(o->trim) &&
           (o->trim == 0 || o->trim >= 1);
}

// Area-weighted centroid and covariance of the model's surface: for a triangle (a, b, c) of
// area A, the integral of x x^T is A/12 (a a^T + b b^T + c c^T + s s^T) with s = a + b + c.
bool surface_moments(const double* xyz, uint32_t nv, const uint32_t* tri, uint32_t nt, Vec3& mean, Mat3& cov) {
    Vec3 ref = Vec3::Zero();
    for (uint32_t v = 0; v < nv; ++v) ref += load3(xyz + 3 * (size_t)v);
    ref /= nv;
    double area = 0;
    Vec3 first = Vec3::Zero();
    Mat3 second = Mat3::Zero();
    for (uint32_t t = 0; t < nt; ++t) {
        const Vec3 a = load3(xyz + 3 * (size_t)tri[3 * (size_t)t]) - ref;
        const Vec3 b = load3(xyz + 3 * (size_t)tri[3 * (size_t)t + 1]) - ref;
        const Vec3 c = load3(xyz + 3 * (size_t)tri[3 * (size_t)t + 2]) - ref;
        const double A = 0.5 * (b - a).cross(c - a).norm();
        const Vec3 s = a + b + c;
        area += A;
        first += (A / 3.0) * s;
        second += (A / 12.0) * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
    }
    if (!(area > 0)) return false;
    const Vec3 mu = first / area;
    cov = second / area - mu * mu.transpose();
    mean = mu + ref;
    return cov.allFinite();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
extern "C" {

void dffd_icp_options_default(dffd_icp_options* o) {
    o->with_scale = 1;
    o->centroid_start = 1;
    o->axis_starts = 4;
    o->start_iterations = 8;
    o->start_points = 1000;
    o->max_iterations = 100;
    o->tolerance = 1e-5;
    o->trim = 4.0;
    o->parallel = nullptr;
}

size_t dffd_icp_size(const dffd_icp_limits* limits) {
    return dffd::measure<dffd_icp>(limits, icp_layout);
}

dffd_status dffd_icp_init(dffd_icp* icp, dffd_arena* arena, const dffd_icp_limits* limits) {
    return dffd::init(icp, arena, limits, icp_layout);
}

dffd_status dffd_icp_run(dffd_icp* icp, const double* model, uint32_t n_vertices,
                         const uint32_t* triangles, uint32_t n_triangles, const double* points,
                         uint32_t n, const dffd_icp_options* options, const dffd_similarity* start,
                         dffd_similarity* out, dffd_align_report* report) {
    if (out) dffd_similarity_identity(out);
    report_failure(report);
    if (!out) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(icp);
    if (!model || !triangles || !points || !icp_options_valid(options) || n_vertices == 0 || n_triangles == 0)
        return DFFD_ERR_INVALID_ARGUMENT;
    if (start && dffd_similarity_check(start) != DFFD_OK) return DFFD_ERR_INVALID_ARGUMENT;
    if (n > icp->limits.max_points || n_vertices > icp->limits.max_vertices ||
        n_triangles > icp->limits.max_triangles)
        return DFFD_ERR_CAPACITY;
    if (!finite_array(points, 3 * (size_t)n)) return DFFD_ERR_INVALID_ARGUMENT;
    if (n < 3) return DFFD_ERR_DEGENERATE;
    dffd_icp_work* const work = icp->work;
    IcpProblem pr;
    pr.icp = work;
    pr.model = model;
    pr.triangles = triangles;
    pr.points = points;
    pr.n = n;
    pr.workers = dffd::workers_of(options->parallel, work->workers);
    dffd_status st = dffd_closest_build_parallel(&work->closest, model, n_vertices, triangles, n_triangles,
                                                 pr.workers.par, pr.workers.count);
    if (st != DFFD_OK) return st;
    pr.with_scale = options->with_scale ? 1 : 0;
    pr.trim = options->trim;
    pr.lo = pr.hi = load3(model);
    for (uint32_t v = 1; v < n_vertices; ++v) {
        const Vec3 p = load3(model + 3 * (size_t)v);
        pr.lo = pr.lo.cwiseMin(p);
        pr.hi = pr.hi.cwiseMax(p);
    }
    pr.diagonal = (pr.hi - pr.lo).norm();
    if (!(pr.diagonal > 0)) return DFFD_ERR_DEGENERATE;
    dffd::morton_order_3d(points, n, work->order, work->hint, work->sort_tmp, work->sort_tmp + n);
    for (uint32_t j = 0; j < n; ++j) work->hint[j] = 0xffffffffu;

    dffd_similarity T0;
    if (start)
        T0 = *start;
    else
        dffd_similarity_identity(&T0);

    // Candidate starts: the caller's, then the principal axes.
    Vec3 mm, md = Vec3::Zero();
    Mat3 cm, cd = Mat3::Zero();
    Mat3 Em, Ed;
    bool moments_ok = surface_moments(model, n_vertices, triangles, n_triangles, mm, cm);
    if (moments_ok) {
        for (uint32_t j = 0; j < n; ++j) md += load3(points + 3 * (size_t)j);
        md /= n;
        for (uint32_t j = 0; j < n; ++j) {
            const Vec3 d = load3(points + 3 * (size_t)j) - md;
            cd += d * d.transpose();
        }
        cd /= n;
        moments_ok = cm.trace() > 0 && cd.trace() > 0 && md.allFinite() && cd.allFinite();
    }
    bool axes = moments_ok && options->axis_starts > 0 && !collinear(cm) && !collinear(cd);
    if (axes) {
        Vec3 wm, wd;
        axes = sym_eigen<3>(cm, wm, &Em) && sym_eigen<3>(cd, wd, &Ed);
    }
    const bool centroid = moments_ok && options->centroid_start;
    const uint32_t n_starts = 1 + (centroid ? 1 : 0) + (axes ? options->axis_starts : 0);
    const double moment_scale = pr.with_scale && moments_ok ? sqrt(cd.trace() / cm.trace()) : T0.scale;
    // Start k: 0 the caller's; then (if enabled) the caller's rotation with the centroids (and,
    // with scale, the spreads) matched; then the principal axes R = Ed P Em^T with P a signed
    // permutation (6 orders x 8 signs), kept when R is proper.
    static const int kPerm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    auto make_start = [&](uint32_t index, dffd_similarity& T) {
        T = T0;
        if (index == 0) return;
        if (centroid && index == 1) {
            const Mat3 R = rotation_of(T0);
            set_similarity(R, moment_scale, md - moment_scale * (R * mm), &T);
            return;
        }
        const uint32_t axis_index = index - 1 - (centroid ? 1 : 0);
        uint32_t seen = 0;
        const int orders = options->axis_starts == 24 ? 6 : 1;
        for (int p = 0; p < orders; ++p) {
            for (int sgn = 0; sgn < 8; ++sgn) {
                Mat3 P = Mat3::Zero();
                for (int r = 0; r < 3; ++r) P(r, kPerm[p][r]) = (sgn >> r) & 1 ? -1.0 : 1.0;
                const Mat3 R = Ed * P * Em.transpose();
                if (!(R.determinant() > 0)) continue;
                if (seen++ != axis_index) continue;
                set_similarity(R, moment_scale, md - moment_scale * (R * mm), &T);
                return;
            }
        }
    };

    uint32_t total_iterations = 0;
    dffd_similarity T = T0;
    uint32_t best_index = 0;
    if (n_starts > 1 && options->start_iterations > 0) {
        const uint32_t stride =
            options->start_points > 0 && n > options->start_points ? (n + options->start_points - 1) / options->start_points : 1;
        double best_score = INFINITY;
        for (uint32_t s = 0; s < n_starts; ++s) {
            dffd_similarity Ts;
            make_start(s, Ts);
            dffd::morton_order_3d(points, n, work->order, work->hint, work->sort_tmp, work->sort_tmp + n);
            for (uint32_t j = 0; j < n; ++j) work->hint[j] = 0xffffffffu;
            uint32_t done = 0;
            bool conv = false;
            if (icp_iterate(pr, Ts, stride, options->start_iterations, options->tolerance, false, &done, &conv) != DFFD_OK)
                continue;
            Matched mt;
            if (match(pr, Ts, stride, mt) != DFFD_OK) continue;
            if (mt.median < best_score) {
                best_score = mt.median;
                best_index = s;
                T = Ts;
            }
        }
        if (!(best_score < INFINITY)) return DFFD_ERR_DEGENERATE;
        total_iterations = options->start_iterations;
        dffd::morton_order_3d(points, n, work->order, work->hint, work->sort_tmp, work->sort_tmp + n);
        for (uint32_t j = 0; j < n; ++j) work->hint[j] = 0xffffffffu;
    }
    uint32_t termination = DFFD_ALIGN_MAX_ITERATIONS;
    if (total_iterations < options->max_iterations) {
        uint32_t done = 0;
        bool conv = false;
        st = icp_iterate(pr, T, 1, options->max_iterations - total_iterations, options->tolerance, true, &done, &conv);
        if (st != DFFD_OK) return st;
        total_iterations += done;
        if (conv) termination = DFFD_ALIGN_CONVERGED_STEP;
    }
    if (dffd_similarity_check(&T) != DFFD_OK) return DFFD_ERR_NUMERIC;

    // The report: distances at the result, then at the start.
    Matched fin;
    st = match(pr, T, 1, fin);
    if (st != DFFD_OK) return st;
    uint32_t kept = 0;
    double cost = 0;
    for (uint32_t j = 0; j < n; ++j) {
        const double w = icp_weight(pr, work->dist[j], fin.median);
        if (w > 0) {
            ++kept;
            cost += w * work->dist[j] * work->dist[j];
        }
    }
    *out = T;
    if (report) {
        report->pairs = kept;
        report->iterations = total_iterations;
        report->termination = termination;
        report->starts = n_starts;
        report->best_start = best_index;
        report->rms_after = sqrt(fin.sum2 / n);
        report->median_after = fin.median;
        report->cost = cost;
        Matched b;
        if (match(pr, T0, 1, b) == DFFD_OK) report->rms_before = sqrt(b.sum2 / n);
    }
    return DFFD_OK;
}

}  // extern "C"
