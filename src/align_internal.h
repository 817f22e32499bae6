// dffd: pieces shared by the alignment sources (align.cpp: similarity, landmarks, picks;
// align_icp.cpp: ICP): fixed-size Eigen types, quaternions, and the weighted closed form of
// the absolute orientation (Horn 1987, Umeyama 1991; see align.cpp).
#ifndef DFFD_ALIGN_INTERNAL_H
#define DFFD_ALIGN_INTERNAL_H

// Eigen with fixed-size matrices only; EIGEN_NO_MALLOC turns any heap request inside Eigen into
// an assertion failure in builds with assertions. EIGEN_DONT_VECTORIZE: the same operations in
// the same order on every target (SSE2, NEON and plain VFP would otherwise group the sums
// differently), so the alignments are the same bits on x86-64 and ARM. Eigen's eigensolvers are
// not used: their tridiagonalisation works on run-time-sized blocks, through alloca (or malloc
// above a size); sym_eigen below is a fixed-size Jacobi method.
#define EIGEN_NO_MALLOC
#define EIGEN_MPL2_ONLY
#define EIGEN_DONT_VECTORIZE
#include <math.h>
#include <string.h>

// Every Eigen header the alignment uses, here, after the configuration above: a source that
// included one before would see differently laid-out matrices (an ODR violation).
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "dffd/align.h"
#include "dffd/detmath.h"
#include "jacobi.h"

namespace dffd_align_internal {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec4 = Eigen::Matrix<double, 4, 1>;
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat4 = Eigen::Matrix<double, 4, 4>;
using Mat7 = Eigen::Matrix<double, 7, 7>;

constexpr double kGapRatio = 1e-12;          // Horn's eigenvalue gap below which R is not unique

inline Vec3 load3(const double* p) { return Vec3(p[0], p[1], p[2]); }

inline bool finite_array(const double* p, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(p[i])) return false;
    return true;
}

inline Mat3 rotation_of(const dffd_similarity& T) {
    Mat3 R;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j) = T.rotation[3 * i + j];
    return R;
}

inline void set_similarity(const Mat3& R, double s, const Vec3& t, dffd_similarity* T) {
    T->scale = s;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) T->rotation[3 * i + j] = R(i, j);
        T->translation[i] = t(i);
    }
}

inline Vec3 apply(const dffd_similarity& T, const Vec3& p) {
    return T.scale * (rotation_of(T) * p) + load3(T.translation);
}

// Rotation of the unit quaternion q = (w, x, y, z) (Hamilton's convention: R(a b) = R(a) R(b)).
inline Mat3 quaternion_rotation(const Vec4& q) {
    const double w = q(0), x = q(1), y = q(2), z = q(3);
    Mat3 R;
    R(0, 0) = w * w + x * x - y * y - z * z;
    R(0, 1) = 2 * (x * y - w * z);
    R(0, 2) = 2 * (x * z + w * y);
    R(1, 0) = 2 * (y * x + w * z);
    R(1, 1) = w * w - x * x + y * y - z * z;
    R(1, 2) = 2 * (y * z - w * x);
    R(2, 0) = 2 * (z * x - w * y);
    R(2, 1) = 2 * (z * y + w * x);
    R(2, 2) = w * w - x * x - y * y + z * z;
    return R;
}

inline Vec4 quaternion_product(const Vec4& a, const Vec4& b) {
    Vec4 r;
    r(0) = a(0) * b(0) - a(1) * b(1) - a(2) * b(2) - a(3) * b(3);
    r(1) = a(0) * b(1) + b(0) * a(1) + a(2) * b(3) - a(3) * b(2);
    r(2) = a(0) * b(2) + b(0) * a(2) + a(3) * b(1) - a(1) * b(3);
    r(3) = a(0) * b(3) + b(0) * a(3) + a(1) * b(2) - a(2) * b(1);
    return r;
}

// exp of the rotation vector w as a unit quaternion.
inline Vec4 quaternion_exp(const Vec3& w) {
    const double theta = w.norm();
    Vec4 q;
    if (theta < 1e-8) {  // cos and sin/theta by their series: exact to rounding below 1e-8
        q(0) = 1.0 - theta * theta / 8.0;
        const double k = 0.5 - theta * theta / 48.0;
        q.tail<3>() = k * w;
    } else {
        q(0) = dffd_cos(0.5 * theta);
        q.tail<3>() = (dffd_sin(0.5 * theta) / theta) * w;
    }
    return q / q.norm();
}

// Unit quaternion of a rotation matrix (Shepperd 1978: from the largest of the four squares).
inline Vec4 rotation_quaternion(const Mat3& R) {
    const double tr = R.trace();
    Vec4 q;
    if (tr >= R(0, 0) && tr >= R(1, 1) && tr >= R(2, 2)) {
        q(0) = 1 + tr;
        q(1) = R(2, 1) - R(1, 2);
        q(2) = R(0, 2) - R(2, 0);
        q(3) = R(1, 0) - R(0, 1);
    } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
        q(0) = R(2, 1) - R(1, 2);
        q(1) = 1 + 2 * R(0, 0) - tr;
        q(2) = R(0, 1) + R(1, 0);
        q(3) = R(0, 2) + R(2, 0);
    } else if (R(1, 1) >= R(2, 2)) {
        q(0) = R(0, 2) - R(2, 0);
        q(1) = R(0, 1) + R(1, 0);
        q(2) = 1 + 2 * R(1, 1) - tr;
        q(3) = R(1, 2) + R(2, 1);
    } else {
        q(0) = R(1, 0) - R(0, 1);
        q(1) = R(0, 2) + R(2, 0);
        q(2) = R(1, 2) + R(2, 1);
        q(3) = 1 + 2 * R(2, 2) - tr;
    }
    q /= q.norm();
    if (q(0) < 0) q = -q;
    return q;
}

// Eigen decomposition of a symmetric N x N matrix (its lower triangle is read): jacobi.h on
// Eigen's fixed-size types. Eigenvalues increasing, eigenvectors (if wanted) the matching
// columns of V. false if the entries are not finite or the sweeps do not converge.
template <int N>
inline bool sym_eigen(const Eigen::Matrix<double, N, N>& M, Eigen::Matrix<double, N, 1>& w,
                      Eigen::Matrix<double, N, N>* V) {
    double m[N * N], ev[N], vec[N * N];
    for (int i = 0; i < N; ++i)
        for (int j = 0; j < N; ++j) m[N * i + j] = M(i, j);
    if (!dffd::jacobi_eigen<N>(m, ev, V ? vec : nullptr)) return false;
    for (int i = 0; i < N; ++i) {
        w(i) = ev[i];
        if (V)
            for (int k = 0; k < N; ++k) (*V)(k, i) = vec[N * k + i];
    }
    return true;
}

// Collinear or coincident: the second eigenvalue of the scatter matrix is negligible.
inline bool collinear(const Mat3& C) {
    Vec3 ev;  // increasing
    if (!sym_eigen<3>(C, ev, nullptr)) return true;
    return !(ev(2) > 0) || !(ev(1) > DFFD_ALIGN_COLLINEAR_RATIO * ev(2));
}

// ---------------------------------------------------------------------------------------------
// Weighted moments of pairs x_i -> y_i about their weighted centroids (two passes, so that data
// far from the origin lose no digits). `pair(i, x, y)` fills pair i and returns its weight
// (<= 0: not a pair).
struct Moments {
    double w = 0;
    uint32_t count = 0;
    Vec3 cx = Vec3::Zero(), cy = Vec3::Zero();
    Mat3 S = Mat3::Zero();   // sum w (x - cx)(y - cy)^T
    Mat3 Cx = Mat3::Zero();  // sum w (x - cx)(x - cx)^T
    Mat3 Cy = Mat3::Zero();
};

template <class Pair>
inline void accumulate(const Pair& pair, uint32_t n, Moments& m) {
    Vec3 sx = Vec3::Zero(), sy = Vec3::Zero();
    Vec3 x, y;
    for (uint32_t i = 0; i < n; ++i) {
        const double w = pair(i, x, y);
        if (!(w > 0)) continue;
        m.w += w;
        m.count++;
        sx += w * x;
        sy += w * y;
    }
    if (!(m.w > 0)) return;
    m.cx = sx / m.w;
    m.cy = sy / m.w;
    for (uint32_t i = 0; i < n; ++i) {
        const double w = pair(i, x, y);
        if (!(w > 0)) continue;
        const Vec3 dx = x - m.cx, dy = y - m.cy;
        m.S += w * dx * dy.transpose();
        m.Cx += w * dx * dx.transpose();
        m.Cy += w * dy * dy.transpose();
    }
}

struct Solved {
    Mat3 R;
    Vec4 q;
    double s;
    Vec3 t;
};

// The closed form of the header: rotation (Horn), scale (Umeyama) or the fixed scale, translation.
inline dffd_status solve_moments(const Moments& m, int with_scale, double fixed_scale, Solved& out) {
    if (m.count < 3 || !(m.w > 0)) return DFFD_ERR_DEGENERATE;
    if (collinear(m.Cx) || collinear(m.Cy)) return DFFD_ERR_DEGENERATE;
    const Mat3& S = m.S;
    Mat4 N;
    N(0, 0) = S(0, 0) + S(1, 1) + S(2, 2);
    N(1, 1) = S(0, 0) - S(1, 1) - S(2, 2);
    N(2, 2) = -S(0, 0) + S(1, 1) - S(2, 2);
    N(3, 3) = -S(0, 0) - S(1, 1) + S(2, 2);
    N(0, 1) = N(1, 0) = S(1, 2) - S(2, 1);
    N(0, 2) = N(2, 0) = S(2, 0) - S(0, 2);
    N(0, 3) = N(3, 0) = S(0, 1) - S(1, 0);
    N(1, 2) = N(2, 1) = S(0, 1) + S(1, 0);
    N(1, 3) = N(3, 1) = S(2, 0) + S(0, 2);
    N(2, 3) = N(3, 2) = S(1, 2) + S(2, 1);
    Vec4 ev;  // increasing
    Mat4 vectors;
    if (!sym_eigen<4>(N, ev, &vectors)) return DFFD_ERR_NUMERIC;
    const double ref = sqrt(m.Cx.trace() * m.Cy.trace());  // bounds |eigenvalues of N|
    if (!(ev(3) - ev(2) > kGapRatio * ref)) return DFFD_ERR_DEGENERATE;
    Vec4 q = vectors.col(3);
    q /= q.norm();
    // q and -q are the same rotation: pick the one with the first nonzero component positive.
    for (int k = 0; k < 4; ++k) {
        if (q(k) != 0) {
            if (q(k) < 0) q = -q;
            break;
        }
    }
    out.q = q;
    out.R = quaternion_rotation(q);
    if (with_scale) {
        out.s = (out.R * S).trace() / m.Cx.trace();
        if (!(out.s > 0)) return DFFD_ERR_DEGENERATE;
    } else {
        out.s = fixed_scale;
    }
    out.t = m.cy - out.s * (out.R * m.cx);
    if (!out.R.allFinite() || !isfinite(out.s) || !out.t.allFinite()) return DFFD_ERR_NUMERIC;
    return DFFD_OK;
}

inline void report_failure(dffd_align_report* r) {
    if (!r) return;
    memset(r, 0, sizeof *r);
    r->termination = DFFD_ALIGN_FAILED;
}

}  // namespace dffd_align_internal

#endif
