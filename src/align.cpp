// dffd: initial alignment of the generic model (see include/dffd/align.h): the similarity type,
// 3D landmarks in closed form, 2D picks by Levenberg-Marquardt. The ICP is in align_icp.cpp.
//
// Horn (JOSA A 1987) for the rotation of the closed form: with S = sum w x' y'^T (x' the centred
// model points, y' the centred targets), the rotation maximising sum w y'.R x' is that of the
// unit quaternion of the largest eigenvalue of Horn's symmetric 4x4 matrix N(S) (his section
// 4.A); it is a proper rotation by construction (no reflection case to repair, unlike the SVD
// route of Arun et al. 1987). The scale is Umeyama's (PAMI 1991, eq. 42)
// s = trace(R S) / sum w |x'|^2, which minimises the error measured at the targets.
//
// Picks: Levenberg-Marquardt (Marquardt 1963, diagonal scaling by diag(J^T J)) on the
// reprojection residuals with the pose X = s R (x - c) + T about the picks' model centroid c
// (which decouples rotation and translation), R updated as Exp([w]x) R (a rotation vector w),
// s as s exp(sigma). Starts are refined by the object-space iteration of Lu, Hager &
// Mjolsness (PAMI 2000): project every transformed point onto its line of sight, re-solve the
// absolute orientation (here with the scale held).
#include "align_internal.h"  // first: it configures Eigen
#include "lm.h"

namespace {

using namespace dffd_align_internal;

constexpr double kRotationTolerance = 1e-9;  // |R^T R - I| and |det R - 1| accepted from callers
constexpr double kSingularCamera = 1e-12;    // |det M| / |M|_F^3 below which a camera is refused
constexpr double kMaxCondition = 1e12;       // picks: scaled Gauss-Newton condition limit
constexpr double kZeroResidual = 1e-10;      // picks: rms residual (pixels) counted as zero

// ---------------------------------------------------------------------------------------------
// Picks.

struct Camera {
    Mat3 M;     // left 3x3, scaled so that det M > 0 and |row 2| = 1: w is the depth
    Vec3 p4;    // last column, same scaling
    Mat3 Minv;
    Vec3 C;     // centre: M C + p4 = 0
};

bool prepare_camera(const double* P, Camera& cam) {
    Mat3 M;
    Vec3 p4;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) M(i, j) = P[4 * i + j];
        p4(i) = P[4 * i + 3];
    }
    const double det = M.determinant(), norm = M.norm();
    if (!(fabs(det) > kSingularCamera * norm * norm * norm)) return false;
    const double k = (det > 0 ? 1.0 : -1.0) / M.row(2).norm();
    cam.M = k * M;
    cam.p4 = k * p4;
    cam.Minv = cam.M.inverse();
    cam.C = -(cam.Minv * cam.p4);
    return cam.Minv.allFinite() && cam.C.allFinite();
}

struct PickProblem {
    const double* model;
    const double* pixels;
    const uint32_t* cameras_of;
    uint32_t n;
    const double* cameras;
    int with_scale;
    Vec3 c;       // centroid of the model points
    double size;  // their rms distance to c
};

inline uint32_t camera_index(const PickProblem& pb, uint32_t i) {
    return pb.cameras_of ? pb.cameras_of[i] : 0u;
}

inline Camera camera_of(const PickProblem& pb, uint32_t i) {
    Camera cam;
    prepare_camera(pb.cameras + 12 * (size_t)camera_index(pb, i), cam);  // validated up front
    return cam;
}

// Pose about the model centroid: X = s R(q) (x - c) + T.
struct Pose {
    Vec4 q = Vec4(1, 0, 0, 0);
    double s = 1;
    Vec3 T = Vec3::Zero();
};

Pose pose_from(const PickProblem& pb, const Mat3& R, const Vec4& q, double s, const Vec3& t) {
    Pose p;
    p.q = q;
    p.s = s;
    p.T = s * (R * pb.c) + t;
    return p;
}

void pose_to(const PickProblem& pb, const Pose& p, dffd_similarity* T) {
    const Mat3 R = quaternion_rotation(p.q);
    set_similarity(R, p.s, p.T - p.s * (R * pb.c), T);
}

// 1/2 sum |r|^2 (and J^T J, J^T r when H is given). Returns false if a pick is at or behind its
// camera (the cost is then still computed where defined, for the report).
bool evaluate(const PickProblem& pb, const Pose& p, double* cost, Mat7* H, Vec7* g) {
    const Mat3 R = quaternion_rotation(p.q);
    double sum = 0;
    bool front = true;
    if (H) {
        H->setZero();
        g->setZero();
    }
    for (uint32_t i = 0; i < pb.n; ++i) {
        const Camera cam = camera_of(pb, i);
        const Vec3 v = p.s * (R * (load3(pb.model + 3 * (size_t)i) - pb.c));
        const Vec3 X = v + p.T;
        const Vec3 h = cam.M * X + cam.p4;
        if (!(h(2) > 0)) front = false;
        const double iw = 1.0 / h(2);
        const double u = h(0) * iw, w = h(1) * iw;
        const double r0 = u - pb.pixels[2 * (size_t)i], r1 = w - pb.pixels[2 * (size_t)i + 1];
        sum += r0 * r0 + r1 * r1;
        if (!H) continue;
        Eigen::Matrix<double, 2, 3> A;
        A.row(0) = (cam.M.row(0) - u * cam.M.row(2)) * iw;
        A.row(1) = (cam.M.row(1) - w * cam.M.row(2)) * iw;
        Mat3 minus_skew;  // d(Exp(w) v)/dw at 0 = -[v]x
        minus_skew << 0, v(2), -v(1), -v(2), 0, v(0), v(1), -v(0), 0;
        Eigen::Matrix<double, 2, 7> J;
        J.block<2, 3>(0, 0) = A * minus_skew;
        J.block<2, 3>(0, 3) = A;
        if (pb.with_scale)
            J.col(6) = A * v;
        else
            J.col(6).setZero();
        const Eigen::Matrix<double, 2, 1> r(r0, r1);
        *H += J.transpose() * J;
        *g += J.transpose() * r;
    }
    *cost = 0.5 * sum;
    return front && isfinite(sum);
}

Pose step_pose(const Pose& p, const Vec7& d) {
    Pose n;
    n.q = quaternion_product(quaternion_exp(d.head<3>()), p.q);
    n.q /= n.q.norm();
    n.T = p.T + d.segment<3>(3);
    n.s = p.s * dffd_exp(d(6));
    return n;
}

struct LmResult {
    Pose pose;
    double cost = 0;
    uint32_t iterations = 0;
    uint32_t termination = DFFD_ALIGN_FAILED;
    Mat7 H;
};

bool lm_converged(uint32_t t) {
    return t == DFFD_ALIGN_CONVERGED_GRADIENT || t == DFFD_ALIGN_CONVERGED_STEP ||
           t == DFFD_ALIGN_CONVERGED_COST;
}

// The pose as the LM loop (lm.h) sees it: 6 parameters (7 with the scale), a rotation vector, a
// translation and a log-scale, about the current pose; diagonal scaling by diag(J^T J).
struct PoseProblem {
    const PickProblem* pb;
    int np;        // parameters: 7 with the scale, else 6 (the scale's row and column held)
    Pose pose;     // the current pose, its cost, J^T J and J^T r
    double cost;
    Mat7 H;
    Vec7 g;
    double dmax;   // the largest diagonal entry of H
    Vec7 d;        // the step
    Pose next;     // the trial pose, its cost, J^T J and J^T r
    double next_cost;
    Mat7 H2;
    Vec7 g2;

    bool start(double* c) {
        if (!evaluate(*pb, pose, &cost, &H, &g)) return false;
        *c = cost;
        return true;
    }

    // The largest cosine between a Jacobian column and the residual vector, |J_k.r| / (|J_k| |r|);
    // 0 when the rms residual is below kZeroResidual.
    double gradient_norm() {
        if (sqrt(2 * cost / pb->n) <= kZeroResidual) return 0.0;
        double gmax = 0;
        dmax = 0;
        for (int k = 0; k < np; ++k) {
            if (H(k, k) > 0) gmax = fmax(gmax, fabs(g(k)) / sqrt(H(k, k) * 2 * cost));
            dmax = fmax(dmax, H(k, k));
        }
        return gmax;
    }

    bool solve(double mu) {
        Mat7 A = H;
        Vec7 b = -g;
        for (int k = 0; k < np; ++k) A(k, k) += mu * fmax(H(k, k), 1e-15 * dmax);
        if (!pb->with_scale) {
            A.row(6).setZero();
            A.col(6).setZero();
            A(6, 6) = 1;
            b(6) = 0;
        }
        const Eigen::LDLT<Mat7> ldlt(A);
        d = ldlt.solve(b);
        return ldlt.info() == Eigen::Success && d.allFinite();
    }

    // Radians, log-scale, and the translation relative to the model's size.
    double step_norm() const {
        return fmax(fmax(d.head<3>().norm(), d.segment<3>(3).norm() / (pose.s * pb->size)), fabs(d(6)));
    }

    bool trial(double* c) {
        next = step_pose(pose, d);
        const bool ok = evaluate(*pb, next, &next_cost, &H2, &g2);
        *c = next_cost;
        return ok;
    }

    void accept() {
        pose = next;
        cost = next_cost;
        H = H2;
        g = g2;
    }
};

uint32_t align_termination(dffd::lm::Termination t) {
    switch (t) {
        case dffd::lm::Termination::kGradient: return DFFD_ALIGN_CONVERGED_GRADIENT;
        case dffd::lm::Termination::kStep: return DFFD_ALIGN_CONVERGED_STEP;
        case dffd::lm::Termination::kCost: return DFFD_ALIGN_CONVERGED_COST;
        case dffd::lm::Termination::kMaxIterations: return DFFD_ALIGN_MAX_ITERATIONS;
        case dffd::lm::Termination::kNoDecrease: return DFFD_ALIGN_CONVERGED_COST;  // a minimum to rounding
    }
    return DFFD_ALIGN_FAILED;
}

// Levenberg-Marquardt from start (Marquardt's damping, mu from 1e-3: divided by 3 after a taken
// step, times 4 after a rejected one, times 10 after a failed solve). Returns false if the start
// has a pick behind its camera.
bool run_lm(const PickProblem& pb, const dffd_pick_options& o, const Pose& start, LmResult& res) {
    PoseProblem p;
    p.pb = &pb;
    p.np = pb.with_scale ? 7 : 6;
    p.pose = start;
    const dffd::lm::Damping mu{1e-3, 1e-3, 1e-12, 1e16, 4.0, 10.0, 1.0, 3.0};  // (mu never reaches 0)
    const dffd::lm::Options lo{o.max_iterations, o.gradient_tolerance, o.step_tolerance, o.cost_tolerance, false, mu};
    const dffd::lm::Summary sum = dffd::lm::solve(p, lo);
    if (sum.status != DFFD_OK) return false;
    res.pose = p.pose;
    res.cost = p.cost;
    res.iterations = sum.iterations;
    res.termination = align_termination(sum.termination);
    res.H = p.H;
    return true;
}

// Object-space iteration (Lu, Hager & Mjolsness 2000) with the scale held: every transformed
// point moves onto its line of sight (in front of the camera), then the rigid closed form.
bool object_space(const PickProblem& pb, Pose& p, uint32_t iterations) {
    for (uint32_t k = 0; k < iterations; ++k) {
        const Mat3 R = quaternion_rotation(p.q);
        const Pose cur = p;
        auto pair = [&](uint32_t i, Vec3& x, Vec3& y) -> double {
            const Camera cam = camera_of(pb, i);
            x = load3(pb.model + 3 * (size_t)i);
            const Vec3 X = cur.s * (R * (x - pb.c)) + cur.T;
            Vec3 e = cam.Minv * Vec3(pb.pixels[2 * (size_t)i], pb.pixels[2 * (size_t)i + 1], 1.0);
            e /= e.norm();
            const double lam = fmax(0.0, e.dot(X - cam.C));
            y = cam.C + lam * e;
            return 1.0;
        };
        Moments m;
        accumulate(pair, pb.n, m);
        Solved sv;
        if (solve_moments(m, 0, cur.s, sv) != DFFD_OK) return k > 0;
        p = pose_from(pb, sv.R, sv.q, sv.s, sv.t);
        const double move = fmax((p.T - cur.T).norm() / (cur.s * pb.size),
                                 1.0 - fabs(p.q.dot(cur.q)));
        if (move < 1e-12) break;
    }
    return true;
}

// Depth at which camera `cam`'s picks, back-projected, spread like their model points times s.
bool spread_depth(const PickProblem& pb, uint32_t cam, double s, double* depth) {
    Camera C;
    bool have = false;
    Vec3 mx = Vec3::Zero(), me = Vec3::Zero();
    uint32_t count = 0;
    for (uint32_t i = 0; i < pb.n; ++i) {
        if (camera_index(pb, i) != cam) continue;
        if (!have) {
            C = camera_of(pb, i);
            have = true;
        }
        mx += load3(pb.model + 3 * (size_t)i);
        me += C.Minv * Vec3(pb.pixels[2 * (size_t)i], pb.pixels[2 * (size_t)i + 1], 1.0);
        ++count;
    }
    if (count < 2) return false;
    mx /= count;
    me /= count;
    double sx = 0, se = 0;
    for (uint32_t i = 0; i < pb.n; ++i) {
        if (camera_index(pb, i) != cam) continue;
        sx += (load3(pb.model + 3 * (size_t)i) - mx).squaredNorm();
        se += (C.Minv * Vec3(pb.pixels[2 * (size_t)i], pb.pixels[2 * (size_t)i + 1], 1.0) - me).squaredNorm();
    }
    if (!(se > 0) || !(sx > 0)) return false;
    *depth = s * sqrt(sx / se);
    return isfinite(*depth) && *depth > 0;
}

// A closed-form start from the picks back-projected along their lines of sight: at the depth
// of the start's centroid in each camera (centroid_depth), or at the spread-matching depth.
bool backprojected_start(const PickProblem& pb, const Pose& start, bool centroid_depth, int free_scale,
                         Pose& out) {
    uint32_t memo_cam = 0xffffffffu;
    double memo_depth = 0;
    bool ok = true;
    auto depth_of = [&](uint32_t i, const Camera& cam) -> double {
        const double dc = (cam.M * start.T + cam.p4)(2);
        if (centroid_depth) return dc;
        const uint32_t ci = camera_index(pb, i);
        if (ci != memo_cam) {
            memo_cam = ci;
            if (!spread_depth(pb, ci, start.s, &memo_depth)) memo_depth = dc;
        }
        return memo_depth;
    };
    auto pair = [&](uint32_t i, Vec3& x, Vec3& y) -> double {
        const Camera cam = camera_of(pb, i);
        const double d = depth_of(i, cam);
        if (!(d > 0)) ok = false;
        x = load3(pb.model + 3 * (size_t)i);
        y = cam.C + d * (cam.Minv * Vec3(pb.pixels[2 * (size_t)i], pb.pixels[2 * (size_t)i + 1], 1.0));
        return 1.0;
    };
    Moments m;
    accumulate(pair, pb.n, m);
    if (!ok) return false;
    Solved sv;
    if (solve_moments(m, free_scale, start.s, sv) != DFFD_OK) return false;
    out = pose_from(pb, sv.R, sv.q, sv.s, sv.t);
    return true;
}

double scaled_condition(const Mat7& H, int np) {
    Mat7 A = H;
    for (int k = 0; k < 7; ++k) {
        if (k >= np) {
            A.row(k).setZero();
            A.col(k).setZero();
        }
    }
    for (int k = np; k < 7; ++k) A(k, k) = 1;
    Vec7 d;
    for (int k = 0; k < 7; ++k) {
        if (!(A(k, k) > 0)) return INFINITY;
        d(k) = 1.0 / sqrt(A(k, k));
    }
    const Mat7 B = d.asDiagonal() * A * d.asDiagonal();
    Vec7 ev;
    if (!sym_eigen<7>(B, ev, nullptr)) return INFINITY;
    const double lo = ev(0), hi = ev(6);
    if (!(lo > 0)) return INFINITY;
    return hi / lo;
}

bool options_valid(const dffd_pick_options* o) {
    return o && o->gradient_tolerance >= 0 && o->step_tolerance >= 0 && o->cost_tolerance >= 0 &&
           isfinite(o->gradient_tolerance) && isfinite(o->step_tolerance) && isfinite(o->cost_tolerance);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
extern "C" {

void dffd_similarity_identity(dffd_similarity* T) {
    T->scale = 1.0;
    for (int k = 0; k < 9; ++k) T->rotation[k] = (k % 4 == 0) ? 1.0 : 0.0;
    T->translation[0] = T->translation[1] = T->translation[2] = 0.0;
}

void dffd_similarity_apply(const dffd_similarity* T, const double p[3], double out[3]) {
    const Vec3 r = apply(*T, load3(p));
    out[0] = r(0);
    out[1] = r(1);
    out[2] = r(2);
}

void dffd_similarity_apply_points(const dffd_similarity* T, const double* xyz, uint32_t n, double* out) {
    for (uint32_t i = 0; i < n; ++i) dffd_similarity_apply(T, xyz + 3 * (size_t)i, out + 3 * (size_t)i);
}

void dffd_similarity_to_matrix(const dffd_similarity* T, double m[16]) {
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) m[4 * i + j] = T->scale * T->rotation[3 * i + j];
        m[4 * i + 3] = T->translation[i];
    }
    m[12] = m[13] = m[14] = 0.0;
    m[15] = 1.0;
}

dffd_status dffd_similarity_from_matrix(const double m[16], dffd_similarity* T) {
    if (!m || !T) return DFFD_ERR_INVALID_ARGUMENT;
    if (!finite_array(m, 16) || m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1)
        return DFFD_ERR_INVALID_ARGUMENT;
    Mat3 A;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) A(i, j) = m[4 * i + j];
    const double det = A.determinant();
    if (!(det > 0)) return DFFD_ERR_INVALID_ARGUMENT;
    const double s = dffd_cbrt(det);
    const Mat3 R0 = A / s;
    if ((R0.transpose() * R0 - Mat3::Identity()).cwiseAbs().maxCoeff() > kRotationTolerance)
        return DFFD_ERR_INVALID_ARGUMENT;
    const Eigen::JacobiSVD<Mat3> svd(R0, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Mat3 R = svd.matrixU() * svd.matrixV().transpose();
    set_similarity(R, s, Vec3(m[3], m[7], m[11]), T);
    return DFFD_OK;
}

void dffd_similarity_inverse(const dffd_similarity* T, dffd_similarity* inv) {
    const Mat3 Rt = rotation_of(*T).transpose();
    const double s = 1.0 / T->scale;
    const Vec3 t = -s * (Rt * load3(T->translation));
    set_similarity(Rt, s, t, inv);
}

void dffd_similarity_compose(const dffd_similarity* a, const dffd_similarity* b, dffd_similarity* out) {
    const Mat3 Ra = rotation_of(*a), Rb = rotation_of(*b);
    const Mat3 R = Ra * Rb;
    const double s = a->scale * b->scale;
    const Vec3 t = a->scale * (Ra * load3(b->translation)) + load3(a->translation);
    set_similarity(R, s, t, out);
}

dffd_status dffd_similarity_check(const dffd_similarity* T) {
    if (!T || !isfinite(T->scale) || !(T->scale > 0) || !finite_array(T->rotation, 9) ||
        !finite_array(T->translation, 3))
        return DFFD_ERR_INVALID_ARGUMENT;
    const Mat3 R = rotation_of(*T);
    if ((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() > kRotationTolerance ||
        fabs(R.determinant() - 1.0) > kRotationTolerance)
        return DFFD_ERR_INVALID_ARGUMENT;
    return DFFD_OK;
}

// ---------------------------------------------------------------------------------------------
dffd_status dffd_align_landmarks(const double* model, const double* target, const double* weights,
                                 uint32_t n, int with_scale, dffd_similarity* out,
                                 dffd_align_report* report) {
    if (out) dffd_similarity_identity(out);
    report_failure(report);
    if (!out || (n > 0 && (!model || !target))) return DFFD_ERR_INVALID_ARGUMENT;
    if (!finite_array(model, 3 * (size_t)n) || !finite_array(target, 3 * (size_t)n))
        return DFFD_ERR_INVALID_ARGUMENT;
    if (weights)
        for (uint32_t i = 0; i < n; ++i)
            if (!isfinite(weights[i]) || weights[i] < 0) return DFFD_ERR_INVALID_ARGUMENT;
    auto pair = [&](uint32_t i, Vec3& x, Vec3& y) -> double {
        x = load3(model + 3 * (size_t)i);
        y = load3(target + 3 * (size_t)i);
        return weights ? weights[i] : 1.0;
    };
    Moments m;
    accumulate(pair, n, m);
    Solved sv;
    const dffd_status st = solve_moments(m, with_scale, 1.0, sv);
    if (st != DFFD_OK) return st;
    dffd_similarity T;
    set_similarity(sv.R, sv.s, sv.t, &T);
    double before = 0, after = 0;
    Vec3 x, y;
    for (uint32_t i = 0; i < n; ++i) {
        const double w = pair(i, x, y);
        if (!(w > 0)) continue;
        before += w * (x - y).squaredNorm();
        after += w * (apply(T, x) - y).squaredNorm();
    }
    *out = T;
    if (report) {
        report->pairs = m.count;
        report->termination = DFFD_ALIGN_CLOSED_FORM;
        report->starts = 1;
        report->rms_before = sqrt(before / m.w);
        report->rms_after = sqrt(after / m.w);
        report->cost = after;
    }
    return DFFD_OK;
}

// ---------------------------------------------------------------------------------------------
void dffd_pick_options_default(dffd_pick_options* o) {
    o->with_scale = 0;
    o->max_iterations = 100;
    o->object_iterations = 30;
    o->gradient_tolerance = 1e-10;
    o->step_tolerance = 1e-12;
    o->cost_tolerance = 1e-14;
}

dffd_status dffd_align_picks(const double* model, const double* pixels, const uint32_t* cameras_of,
                             uint32_t n, const double* cameras, uint32_t n_cameras,
                             const dffd_pick_options* options, const dffd_similarity* start,
                             dffd_similarity* out, dffd_align_report* report) {
    if (out) dffd_similarity_identity(out);
    report_failure(report);
    if (!out || !options_valid(options) || !cameras || n_cameras == 0 || (n > 0 && (!model || !pixels)))
        return DFFD_ERR_INVALID_ARGUMENT;
    if (start && dffd_similarity_check(start) != DFFD_OK) return DFFD_ERR_INVALID_ARGUMENT;
    if (!finite_array(model, 3 * (size_t)n) || !finite_array(pixels, 2 * (size_t)n) ||
        !finite_array(cameras, 12 * (size_t)n_cameras))
        return DFFD_ERR_INVALID_ARGUMENT;
    for (uint32_t c = 0; c < n_cameras; ++c) {
        Camera cam;
        if (!prepare_camera(cameras + 12 * (size_t)c, cam)) return DFFD_ERR_INVALID_ARGUMENT;
    }
    if (cameras_of)
        for (uint32_t i = 0; i < n; ++i)
            if (cameras_of[i] >= n_cameras) return DFFD_ERR_INVALID_ARGUMENT;
    if (n < 4) return DFFD_ERR_DEGENERATE;
    // One camera cannot tell a scene from its copy scaled about the camera's centre.
    if (options->with_scale) {
        bool several = false;
        for (uint32_t i = 1; i < n && cameras_of; ++i) several = several || cameras_of[i] != cameras_of[0];
        if (!several) return DFFD_ERR_DEGENERATE;
    }

    PickProblem pb;
    pb.model = model;
    pb.pixels = pixels;
    pb.cameras_of = cameras_of;
    pb.n = n;
    pb.cameras = cameras;
    pb.with_scale = options->with_scale ? 1 : 0;
    Mat3 model_scatter = Mat3::Zero();
    {
        Vec3 c = Vec3::Zero();
        for (uint32_t i = 0; i < n; ++i) c += load3(model + 3 * (size_t)i);
        pb.c = c / n;
        for (uint32_t i = 0; i < n; ++i) {
            const Vec3 d = load3(model + 3 * (size_t)i) - pb.c;
            model_scatter += d * d.transpose();
        }
        if (collinear(model_scatter)) return DFFD_ERR_DEGENERATE;
        pb.size = sqrt(model_scatter.trace() / n);
    }
    dffd_similarity T0;
    if (start)
        T0 = *start;
    else
        dffd_similarity_identity(&T0);
    const Mat3 R0 = rotation_of(T0);
    const Pose p0 = pose_from(pb, R0, rotation_quaternion(R0), T0.scale, load3(T0.translation));

    // The starts: 0 the caller's pose, 1 that refined in object space, 2 and 3 the closed forms
    // from the picks back-projected at the centroid depth and at the spread-matching depth.
    LmResult best;
    bool have = false, have_converged = false;
    uint32_t best_index = 0, tried = 0;
    for (uint32_t k = 0; k < 4; ++k) {
        Pose p = p0;
        bool ok = true;
        if (k == 1) {
            if (options->object_iterations == 0) continue;
            ok = object_space(pb, p, options->object_iterations);
        } else if (k >= 2) {
            ok = backprojected_start(pb, p0, k == 2, k == 2 ? pb.with_scale : 0, p) &&
                 object_space(pb, p, options->object_iterations);
        }
        if (!ok) continue;
        ++tried;
        LmResult r;
        if (!run_lm(pb, *options, p, r)) continue;
        const bool conv = lm_converged(r.termination);
        if (!have || (conv && !have_converged) || (conv == have_converged && r.cost < best.cost)) {
            best = r;
            best_index = k;
            have = true;
            have_converged = conv;
        }
    }
    // The mirror start: near-planar picks seen from afar have a second, mirrored minimum (the
    // pose ambiguity of weak perspective; Oberkampf, DeMenthon & Davis, CVIU 1996). With D the
    // reflection of depth along the first pick's line of sight and H the reflection of the model
    // points across their best plane, R' = D R H is proper and images the points almost alike.
    if (have) {
        const Camera cam = camera_of(pb, 0);
        Vec3 v = best.pose.T - cam.C;
        Vec3 ev;
        Mat3 vectors;
        if (v.norm() > 0 && sym_eigen<3>(model_scatter, ev, &vectors)) {
            v /= v.norm();
            const Vec3 m = vectors.col(0);
            const Mat3 D = Mat3::Identity() - 2 * v * v.transpose();
            const Mat3 Hm = Mat3::Identity() - 2 * m * m.transpose();
            const Mat3 R = D * quaternion_rotation(best.pose.q) * Hm;
            Pose p = best.pose;
            p.q = rotation_quaternion(R);
            ++tried;
            LmResult r;
            if (run_lm(pb, *options, p, r)) {
                const bool conv = lm_converged(r.termination);
                if ((conv && !have_converged) || (conv == have_converged && r.cost < best.cost)) {
                    best = r;
                    best_index = 4;
                    have_converged = conv;
                }
            }
        }
    }
    if (report) {
        double c0;
        evaluate(pb, p0, &c0, nullptr, nullptr);
        report->rms_before = isfinite(c0) ? sqrt(2 * c0 / n) : 0.0;
        report->starts = tried;
        report->pairs = n;
    }
    if (!have) return DFFD_ERR_NUMERIC;
    dffd_similarity T;
    pose_to(pb, best.pose, &T);
    const double cond = scaled_condition(best.H, pb.with_scale ? 7 : 6);
    if (report) {
        report->iterations = best.iterations;
        report->termination = best.termination;
        report->best_start = best_index;
        report->rms_after = sqrt(2 * best.cost / n);
        report->cost = best.cost;
        report->condition = cond;
    }
    if (!have_converged) {
        *out = T;
        return DFFD_ERR_NUMERIC;
    }
    if (!(cond <= kMaxCondition)) {
        if (report) report->termination = DFFD_ALIGN_FAILED;
        return DFFD_ERR_DEGENERATE;
    }
    *out = T;
    return DFFD_OK;
}

}  // extern "C"
