// Initial alignment: 3D landmarks (closed form), 2D picks (LM), ICP to a point cloud, the readers
// of the landmark, camera, observation and MeshLab .pp files, and the ICP's memory.
//
// Every random case prints its seed when it fails (doctest CAPTURE/INFO).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "dffd/align.h"
#include "dffd/platform.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/pp.h"
#include "test_util.h"

namespace {

using test_util::Rng;

struct M3 {
    double a[9];
};

// Rotation about a unit axis by an angle (Rodrigues), independent of src/.
M3 axis_angle(const double axis[3], double angle) {
    const double n = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    const double x = axis[0] / n, y = axis[1] / n, z = axis[2] / n;
    const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
    M3 R = {{t * x * x + c, t * x * y - s * z, t * x * z + s * y, t * x * y + s * z, t * y * y + c, t * y * z - s * x,
             t * x * z - s * y, t * y * z + s * x, t * z * z + c}};
    return R;
}

// A rotation by `angle` about a random axis.
M3 rotation_by(Rng& rng, double angle) {
    double axis[3];
    do {
        for (double& v : axis) v = rng.normal();
    } while (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2] < 1e-6);
    return axis_angle(axis, angle);
}

M3 random_rotation(Rng& rng, double max_angle) { return rotation_by(rng, max_angle * rng.uniform()); }

dffd_similarity make_similarity(const M3& R, double s, double tx, double ty, double tz) {
    dffd_similarity T;
    T.scale = s;
    std::memcpy(T.rotation, R.a, sizeof R.a);
    T.translation[0] = tx;
    T.translation[1] = ty;
    T.translation[2] = tz;
    return T;
}

void apply(const dffd_similarity& T, const double* p, double* out) {
    double r[3];
    for (int i = 0; i < 3; ++i)
        r[i] = T.scale * (T.rotation[3 * i] * p[0] + T.rotation[3 * i + 1] * p[1] + T.rotation[3 * i + 2] * p[2]) +
               T.translation[i];
    out[0] = r[0];
    out[1] = r[1];
    out[2] = r[2];
}

// Angle between the rotations of a and b (radians), from the Frobenius distance.
double rotation_error(const dffd_similarity& a, const dffd_similarity& b) {
    double f = 0;
    for (int k = 0; k < 9; ++k) f += (a.rotation[k] - b.rotation[k]) * (a.rotation[k] - b.rotation[k]);
    const double x = std::sqrt(f) / (2 * std::sqrt(2.0));
    return 2 * std::asin(x > 1 ? 1 : x);
}

double max_rotation_entry_error(const dffd_similarity& a, const dffd_similarity& b) {
    double e = 0;
    for (int k = 0; k < 9; ++k) e = std::fmax(e, std::fabs(a.rotation[k] - b.rotation[k]));
    return e;
}

double translation_error(const dffd_similarity& a, const dffd_similarity& b) {
    double e = 0;
    for (int k = 0; k < 3; ++k) e += (a.translation[k] - b.translation[k]) * (a.translation[k] - b.translation[k]);
    return std::sqrt(e);
}

// Largest |a(p) - b(p)| over the points.
double max_point_error(const dffd_similarity& a, const dffd_similarity& b, const std::vector<double>& xyz) {
    double e = 0;
    for (size_t i = 0; i < xyz.size(); i += 3) {
        double pa[3], pb[3];
        apply(a, &xyz[i], pa);
        apply(b, &xyz[i], pb);
        e = std::fmax(e, std::sqrt((pa[0] - pb[0]) * (pa[0] - pb[0]) + (pa[1] - pb[1]) * (pa[1] - pb[1]) +
                                   (pa[2] - pb[2]) * (pa[2] - pb[2])));
    }
    return e;
}

bool converged(uint32_t termination) {
    return termination == DFFD_ALIGN_CONVERGED_GRADIENT || termination == DFFD_ALIGN_CONVERGED_STEP ||
           termination == DFFD_ALIGN_CONVERGED_COST;
}

bool is_identity(const dffd_similarity& T) {
    dffd_similarity I;
    dffd_similarity_identity(&I);
    return std::memcmp(&I, &T, sizeof T) == 0;
}

struct Model {
    std::vector<double> xyz;
    std::vector<uint32_t> tri;
    double lo[3], hi[3];
    double diagonal() const {
        return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                         (hi[2] - lo[2]) * (hi[2] - lo[2]));
    }
};

// The bundled head (a minimal OBJ reader, independent of tools/).
const Model& head() {
    static Model m;
    if (!m.xyz.empty()) return m;
    REQUIRE(test_util::read_obj(DFFD_DATA_DIR "/head_cgal.obj", m.xyz, m.tri));
    REQUIRE(m.xyz.size() == 3 * 1487);
    for (int k = 0; k < 3; ++k) m.lo[k] = m.hi[k] = m.xyz[k];
    for (size_t i = 0; i < m.xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            m.lo[k] = std::fmin(m.lo[k], m.xyz[i + k]);
            m.hi[k] = std::fmax(m.hi[k], m.xyz[i + k]);
        }
    return m;
}

// ---------------------------------------------------------------------------------------------
// 3D landmarks.

TEST_CASE("similarity helpers: inverse, compose, matrix round trip, check") {
    Rng rng(11);
    for (int trial = 0; trial < 20; ++trial) {
        CAPTURE(trial);
        // One draw per statement or initialiser: the order of a call's arguments is unspecified
        // (GCC for x86-64 and for AArch64 differ), and the data must be the same everywhere.
        const M3 R = random_rotation(rng, 3.14159);
        const double s = 0.5 + 1.5 * rng.uniform();
        const double t[3] = {rng.normal(), rng.normal(), rng.normal()};
        const dffd_similarity T = make_similarity(R, s, t[0], t[1], t[2]);
        REQUIRE(dffd_similarity_check(&T) == DFFD_OK);
        dffd_similarity inv, id;
        dffd_similarity_inverse(&T, &inv);
        dffd_similarity_compose(&inv, &T, &id);
        dffd_similarity I;
        dffd_similarity_identity(&I);
        CHECK(max_rotation_entry_error(id, I) < 1e-14);
        CHECK(std::fabs(id.scale - 1) < 1e-14);
        CHECK(translation_error(id, I) < 1e-14);
        double m[16];
        dffd_similarity_to_matrix(&T, m);
        const double p[3] = {0.3, -1.2, 2.5};
        double a[3], b[4];
        apply(T, p, a);
        for (int i = 0; i < 3; ++i) b[i] = m[4 * i] * p[0] + m[4 * i + 1] * p[1] + m[4 * i + 2] * p[2] + m[4 * i + 3];
        for (int i = 0; i < 3; ++i) CHECK(std::fabs(a[i] - b[i]) < 1e-14);
        CHECK(m[12] == 0);
        CHECK(m[15] == 1);
        dffd_similarity back;
        REQUIRE(dffd_similarity_from_matrix(m, &back) == DFFD_OK);
        CHECK(max_rotation_entry_error(back, T) < 1e-14);
        CHECK(std::fabs(back.scale - T.scale) < 1e-14);
        // apply_points in place agrees with apply.
        double pts[6] = {1, 2, 3, -4, 5, 0.5};
        double want[6];
        apply(T, pts, want);
        apply(T, pts + 3, want + 3);
        dffd_similarity_apply_points(&T, pts, 2, pts);
        for (int k = 0; k < 6; ++k) CHECK(std::fabs(pts[k] - want[k]) < 1e-14 * (1 + std::fabs(want[k])));
    }
    dffd_similarity bad;
    dffd_similarity_identity(&bad);
    bad.rotation[0] = -1;  // a reflection
    CHECK(dffd_similarity_check(&bad) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_similarity_identity(&bad);
    bad.scale = 0;
    CHECK(dffd_similarity_check(&bad) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_similarity_identity(&bad);
    bad.translation[1] = NAN;
    CHECK(dffd_similarity_check(&bad) == DFFD_ERR_INVALID_ARGUMENT);
    double m[16] = {2, 0, 0, 1, 0, 2, 0, 2, 0, 0, 2, 3, 0, 0, 0, 1};
    dffd_similarity T;
    REQUIRE(dffd_similarity_from_matrix(m, &T) == DFFD_OK);
    CHECK(T.scale == doctest::Approx(2.0));
    m[1] = 1;  // shear
    CHECK(dffd_similarity_from_matrix(m, &T) == DFFD_ERR_INVALID_ARGUMENT);
    m[1] = 0;
    m[14] = 0.5;  // not affine
    CHECK(dffd_similarity_from_matrix(m, &T) == DFFD_ERR_INVALID_ARGUMENT);
}

TEST_CASE("landmarks: a known similarity from exact pairs to 1e-9, with and without scale") {
    for (uint64_t seed = 1; seed <= 60; ++seed) {
        CAPTURE(seed);
        Rng rng(seed);
        const int with_scale = (int)(seed & 1);
        const uint32_t n = 3 + rng.below(40);
        // Scales of the point sets from 1e-6 to 1e6, some far from the origin.
        const double unit = std::pow(10.0, -6.0 + 12.0 * rng.uniform());
        const double offset = (seed % 3 == 0) ? 1000 * unit : 0;
        std::vector<double> x(3 * n), y(3 * n);
        for (double& v : x) v = offset + unit * rng.normal();
        const double s = with_scale ? 0.5 + 1.5 * rng.uniform() : 1.0;
        const M3 R = random_rotation(rng, 3.14159);
        const double t[3] = {unit * 10 * rng.normal(), unit * 10 * rng.normal(), unit * 10 * rng.normal()};
        const dffd_similarity truth = make_similarity(R, s, t[0], t[1], t[2]);
        for (uint32_t i = 0; i < n; ++i) apply(truth, &x[3 * i], &y[3 * i]);
        dffd_similarity T;
        dffd_align_report rep;
        REQUIRE(dffd_align_landmarks(x.data(), y.data(), nullptr, n, with_scale, &T, &rep) == DFFD_OK);
        // Relative to the points' spread (the offset costs digits: 1000 x rounding).
        const double tol = 1e-9;
        CHECK(max_rotation_entry_error(T, truth) < tol);
        CHECK(std::fabs(T.scale - s) < tol * s);
        CHECK(translation_error(T, truth) < tol * (unit + offset) * 10);
        CHECK(max_point_error(T, truth, x) < tol * unit);
        CHECK(rep.pairs == n);
        CHECK(rep.termination == DFFD_ALIGN_CLOSED_FORM);
        CHECK(rep.rms_after < tol * unit);
        CHECK(dffd_similarity_check(&T) == DFFD_OK);
    }
}

TEST_CASE("landmarks: with noise the error is bounded in proportion to the noise") {
    // 30 pairs of unit spread, noise sigma per coordinate: the estimates' errors are about
    // sigma / sqrt(n); bound them by 5 sigma (rotation in radians, scale relative, points).
    for (double sigma : {1e-4, 1e-3, 1e-2}) {
        for (uint64_t seed = 100; seed < 120; ++seed) {
            CAPTURE(seed);
            CAPTURE(sigma);
            Rng rng(seed);
            const uint32_t n = 30;
            std::vector<double> x(3 * n), y(3 * n);
            for (double& v : x) v = rng.normal();
            const double s = 0.5 + 1.5 * rng.uniform();
            const M3 R = random_rotation(rng, 3.14159);
            const double t[3] = {rng.normal(), rng.normal(), rng.normal()};
            const dffd_similarity truth = make_similarity(R, s, t[0], t[1], t[2]);
            for (uint32_t i = 0; i < n; ++i) {
                apply(truth, &x[3 * i], &y[3 * i]);
                for (int k = 0; k < 3; ++k) y[3 * i + k] += sigma * rng.normal();
            }
            dffd_similarity T;
            dffd_align_report rep;
            REQUIRE(dffd_align_landmarks(x.data(), y.data(), nullptr, n, 1, &T, &rep) == DFFD_OK);
            CHECK(rotation_error(T, truth) < 5 * sigma / s);
            CHECK(std::fabs(T.scale - s) < 5 * sigma);
            CHECK(max_point_error(T, truth, x) < 5 * sigma);
            // The residual is the noise: rms over 3 coordinates is about sigma sqrt(3 (n-7)/n).
            CHECK(rep.rms_after > 0.5 * sigma);
            CHECK(rep.rms_after < 2.5 * sigma);
            CHECK(rep.rms_before > rep.rms_after);
        }
    }
}

TEST_CASE("landmarks: weights") {
    Rng rng(7);
    const uint32_t n = 12;
    std::vector<double> x(3 * n), y(3 * n), w(n, 1.0);
    for (double& v : x) v = rng.normal();
    const dffd_similarity truth = make_similarity(random_rotation(rng, 2.0), 1.3, 1, 2, 3);
    for (uint32_t i = 0; i < n; ++i) apply(truth, &x[3 * i], &y[3 * i]);
    // A wild pair with weight 0 changes nothing.
    y[0] += 100;
    w[0] = 0;
    dffd_similarity T, T2;
    dffd_align_report rep;
    REQUIRE(dffd_align_landmarks(x.data(), y.data(), w.data(), n, 1, &T, &rep) == DFFD_OK);
    CHECK(max_point_error(T, truth, x) < 1e-12);
    CHECK(rep.pairs == n - 1);
    // Scaling all weights changes nothing (to rounding); uneven weights still fit exact pairs.
    for (uint32_t i = 1; i < n; ++i) w[i] = 0.1 + rng.uniform();
    REQUIRE(dffd_align_landmarks(x.data(), y.data(), w.data(), n, 1, &T, nullptr) == DFFD_OK);
    CHECK(max_point_error(T, truth, x) < 1e-12);
    for (uint32_t i = 1; i < n; ++i) w[i] *= 7;
    REQUIRE(dffd_align_landmarks(x.data(), y.data(), w.data(), n, 1, &T2, nullptr) == DFFD_OK);
    CHECK(max_rotation_entry_error(T, T2) < 1e-13);
    // With noise, a heavier weight pulls the fit toward its pair.
    std::vector<double> yn = y;
    yn[0] -= 100;
    yn[3] += 0.5;
    for (uint32_t i = 0; i < n; ++i) w[i] = 1;
    REQUIRE(dffd_align_landmarks(x.data(), yn.data(), w.data(), n, 1, &T, nullptr) == DFFD_OK);
    w[1] = 50;
    REQUIRE(dffd_align_landmarks(x.data(), yn.data(), w.data(), n, 1, &T2, nullptr) == DFFD_OK);
    double a[3], b[3];
    apply(T, &x[3], a);
    apply(T2, &x[3], b);
    CHECK(std::fabs(b[0] - yn[3]) < std::fabs(a[0] - yn[3]));
}

TEST_CASE("landmarks: degenerate and invalid inputs give statuses, never NaN") {
    std::vector<double> x = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::vector<double> y = x;
    dffd_similarity T;
    dffd_align_report rep;
    // The minimal case: 3 pairs (coplanar) are enough.
    REQUIRE(dffd_align_landmarks(x.data(), y.data(), nullptr, 3, 1, &T, &rep) == DFFD_OK);
    CHECK(dffd_similarity_check(&T) == DFFD_OK);
    CHECK(rep.rms_after < 1e-15);
    CHECK(dffd_align_landmarks(x.data(), y.data(), nullptr, 2, 1, &T, &rep) == DFFD_ERR_DEGENERATE);
    CHECK(is_identity(T));
    CHECK(rep.termination == DFFD_ALIGN_FAILED);
    CHECK(dffd_align_landmarks(x.data(), y.data(), nullptr, 0, 1, &T, nullptr) == DFFD_ERR_DEGENERATE);
    // Collinear model points.
    std::vector<double> line = {0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3};
    CHECK(dffd_align_landmarks(line.data(), y.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_DEGENERATE);
    CHECK(dffd_align_landmarks(y.data(), line.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_DEGENERATE);
    CHECK(dffd_align_landmarks(y.data(), line.data(), nullptr, 4, 0, &T, nullptr) == DFFD_ERR_DEGENERATE);
    // Almost collinear (thickness 1e-8 of the length) is still refused; 1e-5 is accepted.
    std::vector<double> thin = line;
    thin[4] += 1e-8;
    CHECK(dffd_align_landmarks(thin.data(), y.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_DEGENERATE);
    thin[4] = 1 + 1e-5;
    CHECK(dffd_align_landmarks(thin.data(), y.data(), nullptr, 4, 1, &T, nullptr) == DFFD_OK);
    // Coincident targets.
    std::vector<double> same(12, 2.5);
    CHECK(dffd_align_landmarks(x.data(), same.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_DEGENERATE);
    CHECK(dffd_align_landmarks(same.data(), x.data(), nullptr, 4, 0, &T, nullptr) == DFFD_ERR_DEGENERATE);
    CHECK(is_identity(T));
    // NaN and infinity, negative weights: invalid.
    std::vector<double> bad = x;
    bad[5] = NAN;
    CHECK(dffd_align_landmarks(bad.data(), y.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_align_landmarks(x.data(), bad.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    bad[5] = INFINITY;
    CHECK(dffd_align_landmarks(bad.data(), y.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    std::vector<double> w = {1, 1, -1, 1};
    CHECK(dffd_align_landmarks(x.data(), y.data(), w.data(), 4, 1, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    w = {1, 1, NAN, 1};
    CHECK(dffd_align_landmarks(x.data(), y.data(), w.data(), 4, 1, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    // Fewer than 3 positive weights.
    w = {1, 0, 0, 1};
    CHECK(dffd_align_landmarks(x.data(), y.data(), w.data(), 4, 1, &T, nullptr) == DFFD_ERR_DEGENERATE);
    CHECK(dffd_align_landmarks(nullptr, y.data(), nullptr, 4, 1, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_align_landmarks(x.data(), y.data(), nullptr, 4, 1, nullptr, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    // A mirror image: the best proper rotation, finite, with the residual of a reflection.
    std::vector<double> mirror = x;
    for (size_t i = 0; i < mirror.size(); i += 3) mirror[i] = -mirror[i];
    REQUIRE(dffd_align_landmarks(x.data(), mirror.data(), nullptr, 4, 1, &T, &rep) == DFFD_OK);
    CHECK(dffd_similarity_check(&T) == DFFD_OK);
    CHECK(rep.rms_after > 0.1);
}

// ---------------------------------------------------------------------------------------------
// 2D picks.

struct Camera {
    double P[12];
};

// K [R | -R C] for a camera at C looking at `at` (image x to the right, y down, z forward).
Camera look_at(const double C[3], const double at[3], double f, double cx, double cy) {
    double z[3] = {at[0] - C[0], at[1] - C[1], at[2] - C[2]};
    double n = std::sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    for (double& v : z) v /= n;
    const double up[3] = {0, 1, 0};
    const double d = up[0] * z[0] + up[1] * z[1] + up[2] * z[2];
    double y[3] = {-(up[0] - d * z[0]), -(up[1] - d * z[1]), -(up[2] - d * z[2])};
    n = std::sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
    for (double& v : y) v /= n;
    const double x[3] = {y[1] * z[2] - y[2] * z[1], y[2] * z[0] - y[0] * z[2], y[0] * z[1] - y[1] * z[0]};
    const double* rows[3] = {x, y, z};
    const double K[3][3] = {{f, 0, cx}, {0, f, cy}, {0, 0, 1}};
    double Rt[3][4];
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) Rt[i][j] = rows[i][j];
        Rt[i][3] = -(rows[i][0] * C[0] + rows[i][1] * C[1] + rows[i][2] * C[2]);
    }
    Camera cam;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0;
            for (int k = 0; k < 3; ++k) s += K[i][k] * Rt[k][j];
            cam.P[4 * i + j] = s;
        }
    return cam;
}

void project(const Camera& cam, const double X[3], double uv[2]) {
    const double* P = cam.P;
    const double a = P[0] * X[0] + P[1] * X[1] + P[2] * X[2] + P[3];
    const double b = P[4] * X[0] + P[5] * X[1] + P[6] * X[2] + P[7];
    const double w = P[8] * X[0] + P[9] * X[1] + P[10] * X[2] + P[11];
    uv[0] = a / w;
    uv[1] = b / w;
}

// A synthetic pick problem on the head: k front vertices (the face looks toward -x), the head
// moved by `truth`, seen by 1 or 2 cameras at distance 40 (about 3 head heights), f = 800 px.
struct PickCase {
    dffd_similarity truth;
    std::vector<double> model, pixels, cameras;
    std::vector<uint32_t> cam_of;
};

PickCase make_picks(uint64_t seed, uint32_t k, uint32_t n_cameras, bool with_scale, double max_angle) {
    const Model& h = head();
    Rng rng(seed);
    PickCase pc;
    const double s = with_scale ? 0.8 + 0.45 * rng.uniform() : 1.0;
    const M3 R = random_rotation(rng, max_angle);
    const double t[3] = {20 * rng.normal(), 20 * rng.normal(), 20 * rng.normal()};
    pc.truth = make_similarity(R, s, t[0], t[1], t[2]);
    // Front vertices: x below the first quarter of the box.
    std::vector<uint32_t> front;
    for (uint32_t v = 0; v < h.xyz.size() / 3; ++v)
        if (h.xyz[3 * v] < h.lo[0] + 0.25 * (h.hi[0] - h.lo[0]) && h.xyz[3 * v + 1] > 8) front.push_back(v);
    REQUIRE(front.size() > 2 * k);
    std::vector<uint32_t> chosen;
    while (chosen.size() < k) {
        const uint32_t v = front[rng.below((uint32_t)front.size())];
        bool dup = false;
        for (uint32_t c : chosen) dup = dup || c == v;
        if (!dup) chosen.push_back(v);
    }
    const double centre[3] = {0.5 * (h.lo[0] + h.hi[0]), 12, 0.5 * (h.lo[2] + h.hi[2])};
    double at[3];
    apply(pc.truth, centre, at);
    std::vector<Camera> cams;
    for (uint32_t c = 0; c < n_cameras; ++c) {
        // Camera c sits 40 / s units in front of the face, turned by -30 or +30 degrees about y.
        const double ang = n_cameras == 1 ? 0.0 : (c == 0 ? -0.52 : 0.52);
        const double dir[3] = {-std::cos(ang), 0.1, std::sin(ang)};
        double local[3] = {centre[0] + 40 * dir[0], centre[1] + 40 * dir[1], centre[2] + 40 * dir[2]};
        double C[3];
        apply(pc.truth, local, C);
        cams.push_back(look_at(C, at, 800, 320, 240));
        pc.cameras.insert(pc.cameras.end(), cams.back().P, cams.back().P + 12);
    }
    for (uint32_t i = 0; i < k; ++i) {
        const uint32_t v = chosen[i];
        const uint32_t c = n_cameras == 1 ? 0 : (i % n_cameras);
        double X[3], uv[2];
        apply(pc.truth, &h.xyz[3 * v], X);
        project(cams[c], X, uv);
        pc.model.insert(pc.model.end(), h.xyz.begin() + 3 * v, h.xyz.begin() + 3 * v + 3);
        pc.pixels.insert(pc.pixels.end(), uv, uv + 2);
        pc.cam_of.push_back(c);
    }
    return pc;
}

TEST_CASE("picks: exact pixels give the pose to 1e-9 (1 and 2 cameras, rigid and with scale)") {
    dffd_pick_options o;
    dffd_pick_options_default(&o);
    for (uint64_t seed = 1; seed <= 60; ++seed) {
        CAPTURE(seed);
        const uint32_t k = 5 + (uint32_t)(seed % 6);
        const uint32_t nc = 1 + (uint32_t)(seed % 2);
        const bool scale = nc == 2 && (seed / 2) % 2 == 1;
        CAPTURE(k);
        CAPTURE(nc);
        CAPTURE(scale);
        const PickCase pc = make_picks(seed, k, nc, scale, 3.14159);
        o.with_scale = scale;
        dffd_similarity T;
        dffd_align_report rep;
        const dffd_status st = dffd_align_picks(pc.model.data(), pc.pixels.data(), pc.cam_of.data(), k,
                                                pc.cameras.data(), nc, &o, nullptr, &T, &rep);
        INFO("status " << st << " termination " << rep.termination << " cond " << rep.condition << " rms "
                       << rep.rms_after << " start " << rep.best_start << " it " << rep.iterations);
        REQUIRE(st == DFFD_OK);
        CHECK(converged(rep.termination));
        CHECK(max_rotation_entry_error(T, pc.truth) < 1e-9);
        CHECK(std::fabs(T.scale - pc.truth.scale) < 1e-9);
        CHECK(translation_error(T, pc.truth) < 1e-9 * 40);
        CHECK(max_point_error(T, pc.truth, pc.model) < 1e-9 * 40);
        CHECK(rep.rms_after < 1e-8);
        CHECK(rep.pairs == k);
    }
}


TEST_CASE("picks: noisy pixels and poor starts") {
    // Gaussian pixel noise sigma = 0.5 px on every coordinate, 5-10 picks. The result must be
    // the least-squares pose: its rms reprojection error is at most that of the true pose, and
    // the poor start ends where the default start does. Bounds (measured worst over these 60
    // seeds in brackets): rms <= 2.5 sigma (0.85 px); rotation <= 8 deg with 1 camera (5.5:
    // the tilt in depth is poorly seen from 3 head heights) and 3.5 deg with 2 (2.2); model
    // points within 2.5% of the camera distance 40 with 1 camera (1.6%), 0.8% with 2 (0.5%);
    // scale within 2% (2 cameras).
    dffd_pick_options o;
    dffd_pick_options_default(&o);
    double worst_rot[2] = {0, 0}, worst_pt[2] = {0, 0}, worst_rms = 0;
    for (uint64_t seed = 200; seed < 260; ++seed) {
        CAPTURE(seed);
        const uint32_t k = 5 + (uint32_t)(seed % 6);
        const uint32_t nc = 1 + (uint32_t)(seed % 2);
        const bool scale = nc == 2 && (seed / 2) % 2 == 1;
        PickCase pc = make_picks(seed, k, nc, scale, 3.14159);
        Rng noise(seed * 7919);
        for (double& p : pc.pixels) p += 0.5 * noise.normal();
        o.with_scale = scale;
        // A poor start: turned by 150 degrees, far away, and (when the scale is solved for)
        // twice too big. Rigid fits keep the start's scale.
        const double axis[3] = {0.3, -1, 0.4};
        const dffd_similarity poor = make_similarity(axis_angle(axis, 2.6), scale ? 2.0 : 1.0, 300, -200, 100);
        double rms_truth = 0;
        for (uint32_t i = 0; i < k; ++i) {
            Camera cam;
            std::memcpy(cam.P, &pc.cameras[12 * pc.cam_of[i]], sizeof cam.P);
            double X[3], uv[2];
            apply(pc.truth, &pc.model[3 * i], X);
            project(cam, X, uv);
            rms_truth += (uv[0] - pc.pixels[2 * i]) * (uv[0] - pc.pixels[2 * i]) +
                         (uv[1] - pc.pixels[2 * i + 1]) * (uv[1] - pc.pixels[2 * i + 1]);
        }
        rms_truth = std::sqrt(rms_truth / k);
        dffd_similarity first;
        for (int variant = 0; variant < 2; ++variant) {
            dffd_similarity T;
            dffd_align_report rep;
            const dffd_status st = dffd_align_picks(pc.model.data(), pc.pixels.data(), pc.cam_of.data(), k,
                                                    pc.cameras.data(), nc, &o, variant ? &poor : nullptr, &T, &rep);
            INFO("variant " << variant << " k " << k << " cameras " << nc << " scale " << scale << " start "
                            << rep.best_start << " rms " << rep.rms_after);
            REQUIRE(st == DFFD_OK);
            const double rot = rotation_error(T, pc.truth) * 180 / 3.14159265358979;
            const double pt = max_point_error(T, pc.truth, pc.model) / 40;
            worst_rot[nc - 1] = std::fmax(worst_rot[nc - 1], rot);
            worst_pt[nc - 1] = std::fmax(worst_pt[nc - 1], pt);
            worst_rms = std::fmax(worst_rms, rep.rms_after);
            CHECK(rep.rms_after <= rms_truth + 1e-12);
            CHECK(rep.rms_after < 2.5 * 0.5);
            CHECK(rot < (nc == 1 ? 8.0 : 3.5));
            CHECK(pt < (nc == 1 ? 0.025 : 0.008));
            if (variant == 0)
                first = T;
            else
                CHECK(max_point_error(T, first, pc.model) < 1e-6);
            if (scale) CHECK(std::fabs(T.scale / pc.truth.scale - 1) < 0.02);
        }
    }
    MESSAGE("noisy picks (sigma 0.5 px): worst rotation 1 cam " << worst_rot[0] << " deg, 2 cams " << worst_rot[1]
                                                                << " deg; worst point error / distance 1 cam "
                                                                << worst_pt[0] << ", 2 cams " << worst_pt[1]
                                                                << "; worst rms " << worst_rms << " px");
}

TEST_CASE("picks: degenerate and invalid inputs") {
    dffd_pick_options o;
    dffd_pick_options_default(&o);
    const PickCase pc = make_picks(5, 6, 1, false, 1.0);
    dffd_similarity T;
    dffd_align_report rep;
    const double* M = pc.model.data();
    const double* U = pc.pixels.data();
    const double* C = pc.cameras.data();
    REQUIRE(dffd_align_picks(M, U, nullptr, 6, C, 1, &o, nullptr, &T, &rep) == DFFD_OK);
    // Too few picks.
    CHECK(dffd_align_picks(M, U, nullptr, 3, C, 1, &o, nullptr, &T, &rep) == DFFD_ERR_DEGENERATE);
    CHECK(is_identity(T));
    CHECK(rep.termination == DFFD_ALIGN_FAILED);
    // Collinear model points.
    std::vector<double> line = {0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 5};
    CHECK(dffd_align_picks(line.data(), U, nullptr, 6, C, 1, &o, nullptr, &T, nullptr) == DFFD_ERR_DEGENERATE);
    // Scale with a single camera is not determined.
    o.with_scale = 1;
    CHECK(dffd_align_picks(M, U, nullptr, 6, C, 1, &o, nullptr, &T, nullptr) == DFFD_ERR_DEGENERATE);
    o.with_scale = 0;
    // Camera index out of range, NaN, a singular camera.
    std::vector<uint32_t> cams(6, 0);
    cams[3] = 1;
    CHECK(dffd_align_picks(M, U, cams.data(), 6, C, 1, &o, nullptr, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    std::vector<double> bad = pc.pixels;
    bad[4] = NAN;
    CHECK(dffd_align_picks(M, bad.data(), nullptr, 6, C, 1, &o, nullptr, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    std::vector<double> flat(12, 0.0);
    flat[3] = 1;
    CHECK(dffd_align_picks(M, U, nullptr, 6, flat.data(), 1, &o, nullptr, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    std::vector<double> cnan = pc.cameras;
    cnan[7] = INFINITY;
    CHECK(dffd_align_picks(M, U, nullptr, 6, cnan.data(), 1, &o, nullptr, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_similarity bad_start;
    dffd_similarity_identity(&bad_start);
    bad_start.scale = -1;
    CHECK(dffd_align_picks(M, U, nullptr, 6, C, 1, &o, &bad_start, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_align_picks(M, U, nullptr, 6, C, 0, &o, nullptr, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    dffd_pick_options bo = o;
    bo.gradient_tolerance = NAN;
    CHECK(dffd_align_picks(M, U, nullptr, 6, C, 1, &bo, nullptr, &T, nullptr) == DFFD_ERR_INVALID_ARGUMENT);
    // No iterations allowed: no start converges, a clear status and the best pose found (finite).
    bo = o;
    bo.max_iterations = 0;
    bo.object_iterations = 0;
    CHECK(dffd_align_picks(M, U, nullptr, 6, C, 1, &bo, nullptr, &T, &rep) == DFFD_ERR_NUMERIC);
    CHECK(rep.termination == DFFD_ALIGN_MAX_ITERATIONS);
    CHECK(dffd_similarity_check(&T) == DFFD_OK);
    // Picks whose pixels no pose can explain (all at one pixel but the model is not a point):
    // a status, not NaN.
    std::vector<double> onepix(12, 100.0);
    const dffd_status st = dffd_align_picks(M, onepix.data(), nullptr, 6, C, 1, &o, nullptr, &T, &rep);
    CHECK(st != DFFD_OK);
    CHECK(dffd_similarity_check(&T) == DFFD_OK);
}


// ---------------------------------------------------------------------------------------------
// ICP.

// n points uniformly on the head's surface (area-weighted triangles, uniform barycentrics),
// without those behind x > cut (the back of the head: the face looks toward -x).
std::vector<double> sample_surface(Rng& rng, uint32_t n, double cut) {
    const Model& h = head();
    std::vector<double> cum;
    double total = 0;
    for (size_t t = 0; t < h.tri.size(); t += 3) {
        const double* a = &h.xyz[3 * h.tri[t]];
        const double* b = &h.xyz[3 * h.tri[t + 1]];
        const double* c = &h.xyz[3 * h.tri[t + 2]];
        const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2], cz = u[0] * v[1] - u[1] * v[0];
        total += 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
        cum.push_back(total);
    }
    std::vector<double> out;
    while (out.size() < 3 * (size_t)n) {
        const double r = rng.uniform() * total;
        size_t lo = 0, hi = cum.size() - 1;
        while (lo < hi) {
            const size_t mid = (lo + hi) / 2;
            if (cum[mid] < r) lo = mid + 1; else hi = mid;
        }
        double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
        const double wa = 1 - r1, wb = r1 * (1 - r2), wc = r1 * r2;
        double p[3];
        for (int k = 0; k < 3; ++k)
            p[k] = wa * h.xyz[3 * h.tri[3 * lo] + k] + wb * h.xyz[3 * h.tri[3 * lo + 1] + k] + wc * h.xyz[3 * h.tri[3 * lo + 2] + k];
        if (p[0] > cut) continue;
        out.insert(out.end(), p, p + 3);
    }
    return out;
}

struct IcpCase {
    dffd_similarity truth;
    std::vector<double> points;
};

// The head moved by a known similarity (rotation between max_angle / 2 and max_angle, scale in
// [0.8, 1.25], shift `shift` per axis and sigma), sampled as a cloud: `inliers` surface points without
// the back (x beyond 60% of the depth), Gaussian noise of `noise` x the box diagonal per
// coordinate, and outliers (a fraction of the final cloud) uniform in the box enlarged by 20%.
IcpCase make_cloud(uint64_t seed, uint32_t inliers, double noise, double outlier_fraction, double max_angle,
                   bool missing_back, double shift = 5.0) {
    const Model& h = head();
    Rng rng(seed);
    IcpCase c;
    const double s = 0.8 + 0.45 * rng.uniform();
    // A rotation by between half of max_angle and max_angle.
    const M3 R = rotation_by(rng, max_angle * (0.5 + 0.5 * rng.uniform()));
    const double t[3] = {shift * rng.normal(), shift * rng.normal(), shift * rng.normal()};
    c.truth = make_similarity(R, s, t[0], t[1], t[2]);
    const double cut = missing_back ? h.lo[0] + 0.6 * (h.hi[0] - h.lo[0]) : 1e300;
    std::vector<double> p = sample_surface(rng, inliers, cut);
    const double sigma = noise * h.diagonal();
    for (double& v : p) v += sigma * rng.normal();
    const uint32_t outliers = (uint32_t)(outlier_fraction / (1 - outlier_fraction) * inliers + 0.5);
    for (uint32_t i = 0; i < outliers; ++i)
        for (int k = 0; k < 3; ++k) {
            const double ext = h.hi[k] - h.lo[k];
            p.push_back(h.lo[k] - 0.2 * ext + 1.4 * ext * rng.uniform());
        }
    // Shuffle (Fisher-Yates) so the outliers are not all at the end.
    const uint32_t n = (uint32_t)(p.size() / 3);
    for (uint32_t i = n - 1; i > 0; --i) {
        const uint32_t j = rng.below(i + 1);
        for (int k = 0; k < 3; ++k) std::swap(p[3 * i + k], p[3 * j + k]);
    }
    c.points.resize(p.size());
    for (uint32_t i = 0; i < n; ++i) apply(c.truth, &p[3 * i], &c.points[3 * i]);
    return c;
}

struct Icp {
    std::vector<unsigned char> mem;
    dffd_icp icp;
    explicit Icp(uint32_t max_points) {
        const Model& h = head();
        dffd_icp_limits l{max_points, (uint32_t)(h.xyz.size() / 3), (uint32_t)(h.tri.size() / 3), 3};
        mem.assign(dffd_icp_size(&l) + DFFD_ARENA_ALIGN, 0);
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        REQUIRE(dffd_icp_init(&icp, &a, &l) == DFFD_OK);
    }
    dffd_status run(const IcpCase& c, const dffd_icp_options& o, const dffd_similarity* start, dffd_similarity* T,
                    dffd_align_report* rep) {
        const Model& h = head();
        return dffd_icp_run(&icp, h.xyz.data(), (uint32_t)(h.xyz.size() / 3), h.tri.data(), (uint32_t)(h.tri.size() / 3),
                            c.points.data(), (uint32_t)(c.points.size() / 3), &o, start, T, rep);
    }
};

TEST_CASE("icp: exact surface samples give the transform back") {
    Icp icp(2000);
    dffd_icp_options o;
    dffd_icp_options_default(&o);
    o.tolerance = 1e-9;
    o.max_iterations = 300;
    const IcpCase c = make_cloud(3, 1500, 0.0, 0.0, 0.5, false);
    dffd_similarity T;
    dffd_align_report rep;
    REQUIRE(icp.run(c, o, nullptr, &T, &rep) == DFFD_OK);
    const double diag = head().diagonal();
    INFO("iterations " << rep.iterations << " termination " << rep.termination << " rms " << rep.rms_after);
    // The point-to-plane steps converge quadratically on exact data (measured: 1e-15 in 13
    // iterations; point-to-point ICP alone stopped at 1e-7 after 186).
    CHECK(rotation_error(T, c.truth) < 1e-9);
    CHECK(std::fabs(T.scale / c.truth.scale - 1) < 1e-9);
    CHECK(max_point_error(T, c.truth, head().xyz) < 1e-9 * diag);
    CHECK(rep.rms_after < 1e-9 * diag);
    CHECK(rep.iterations < 40);
    MESSAGE("icp exact: rotation " << rotation_error(T, c.truth) << " rad, scale " << T.scale / c.truth.scale - 1
                                   << ", vertices " << max_point_error(T, c.truth, head().xyz) / diag << " diag, "
                                   << rep.iterations << " iterations");
}

TEST_CASE("icp: the incomplete noisy head with outliers, from the identity and from far") {
    // 1200 surface points without the back of the head (40% of its depth), noise 0.5% of the
    // diagonal per coordinate, 20% outliers (300) in the box enlarged by 20%. Tolerances:
    // rotation 1 degree, scale 1%, every model vertex within 1% of the diagonal (measured worst
    // over these cases: about 0.3 degree, 0.5%, 0.4%: the noise and the missing back bias the
    // closest points; see the MESSAGE lines).
    Icp icp(2000);
    dffd_icp_options o;
    dffd_icp_options_default(&o);
    const double diag = head().diagonal();
    auto check = [&](const IcpCase& c, const dffd_icp_options& opt, const std::string& what, uint64_t seed) {
        dffd_similarity T;
        dffd_align_report rep;
        REQUIRE(icp.run(c, opt, nullptr, &T, &rep) == DFFD_OK);
        const double rot = rotation_error(T, c.truth) * 180 / 3.14159265358979;
        const double ds = std::fabs(T.scale / c.truth.scale - 1);
        const double dv = max_point_error(T, c.truth, head().xyz) / (diag * c.truth.scale);
        dffd_similarity I;
        dffd_similarity_identity(&I);
        INFO(what << ": misalignment " << rotation_error(c.truth, I) * 180 / 3.14159 << " deg; error: rotation " << rot
                  << " deg, scale " << ds << ", vertices " << dv << " diag, iterations " << rep.iterations
                  << ", start " << rep.best_start);
        CHECK(rot < 1.0);
        CHECK(ds < 0.01);
        CHECK(dv < 0.01);
        CHECK(rep.pairs > 1200 * 0.9);
        CHECK(rep.pairs < 1200 * 1.1);
        CHECK(rep.rms_after < rep.rms_before);
        CHECK(converged(rep.termination));
        MESSAGE(what << " seed " << seed << ": misalignment " << rotation_error(c.truth, I) * 180 / 3.14159
                     << " deg; error: rotation " << rot << " deg, scale " << ds << ", vertices " << dv
                     << " diag; " << rep.iterations << " iterations, start " << rep.best_start << ", pairs "
                     << rep.pairs);
    };
    // From the identity alone (no other start): up to 30 degrees and a shift of 4% of the diagonal.
    dffd_icp_options bare = o;
    bare.centroid_start = 0;
    bare.axis_starts = 0;
    for (uint64_t seed = 30; seed < 32; ++seed) {
        CAPTURE(seed);
        check(make_cloud(seed, 1200, 0.005, 0.2, 30 * 3.14159 / 180, true, 0.5), bare, "identity", seed);
    }
    // Up to 30 degrees and shifts of a third of the diagonal: the default starts.
    for (uint64_t seed = 40; seed < 43; ++seed) {
        CAPTURE(seed);
        check(make_cloud(seed, 1200, 0.005, 0.2, 30 * 3.14159 / 180, true), o, "default", seed);
    }
    // Large misalignments, 60 to 180 degrees: the principal-axes starts catch them.
    for (uint64_t seed = 50; seed < 54; ++seed) {
        CAPTURE(seed);
        IcpCase c = make_cloud(seed, 1200, 0.005, 0.2, 0.0, true);
        // Turn the cloud about its centroid by 60, 100, 140, 180 degrees about a random axis.
        Rng rng(seed + 1000);
        const double angle = (60.0 + 40.0 * (double)(seed - 50)) * 3.14159265358979 / 180;
        double axis[3] = {rng.normal(), rng.normal(), rng.normal()};
        const M3 R = axis_angle(axis, angle);
        double cen[3] = {0, 0, 0};
        const size_t m = c.points.size() / 3;
        for (size_t i = 0; i < m; ++i)
            for (int k = 0; k < 3; ++k) cen[k] += c.points[3 * i + k] / (double)m;
        const dffd_similarity turn = make_similarity(R, 1, 0, 0, 0);
        double rc[3];
        apply(turn, cen, rc);
        const dffd_similarity about = make_similarity(R, 1, cen[0] - rc[0], cen[1] - rc[1], cen[2] - rc[2]);
        for (size_t i = 0; i < m; ++i) apply(about, &c.points[3 * i], &c.points[3 * i]);
        dffd_similarity_compose(&about, &c.truth, &c.truth);
        check(c, o, "far", seed);
    }
}

TEST_CASE("icp: a rigid fit keeps the start's scale; errors and statuses") {
    Icp icp(2000);
    dffd_icp_options o;
    dffd_icp_options_default(&o);
    const Model& h = head();
    const uint32_t nv = (uint32_t)(h.xyz.size() / 3), nt = (uint32_t)(h.tri.size() / 3);
    // Rigid: the truth has scale 1, the fit keeps 1 exactly.
    IcpCase c = make_cloud(77, 1000, 0.002, 0.1, 0.4, true);
    {
        M3 R;
        std::memcpy(R.a, c.truth.rotation, sizeof R.a);
        const dffd_similarity unscaled =
            make_similarity(R, 1.0, c.truth.translation[0], c.truth.translation[1], c.truth.translation[2]);
        std::vector<double> p = c.points;
        dffd_similarity inv;
        dffd_similarity_inverse(&c.truth, &inv);
        for (size_t i = 0; i < p.size(); i += 3) {
            apply(inv, &p[i], &p[i]);
            apply(unscaled, &p[i], &p[i]);
        }
        c.points = p;
        c.truth = unscaled;
    }
    o.with_scale = 0;
    dffd_similarity T;
    dffd_align_report rep;
    REQUIRE(icp.run(c, o, nullptr, &T, &rep) == DFFD_OK);
    CHECK(T.scale == 1.0);
    CHECK(rotation_error(T, c.truth) < 0.5 * 3.14159 / 180);
    CHECK(rep.rms_after < rep.rms_before);
    CHECK(rep.median_after > 0);
    o.with_scale = 1;
    // Deterministic: the same bits twice.
    dffd_similarity T1, T2;
    REQUIRE(icp.run(c, o, nullptr, &T1, nullptr) == DFFD_OK);
    REQUIRE(icp.run(c, o, nullptr, &T2, nullptr) == DFFD_OK);
    CHECK(std::memcmp(&T1, &T2, sizeof T1) == 0);
    // And with workers: a pool of 2 and 3 threads (capped at the limits' 3), and a scheduler
    // that runs the tasks last first on shuffled workers.
    {
        dffd_align_report r1, r2;
        REQUIRE(icp.run(c, o, nullptr, &T1, &r1) == DFFD_OK);
        for (uint32_t threads : {2u, 3u, 4u}) {
            CAPTURE(threads);
            dffd_platform_pool* pool = dffd_platform_pool_create(threads);
            REQUIRE(pool != nullptr);
            const dffd_parallel par = dffd_platform_pool_parallel(pool);
            dffd_icp_options op = o;
            op.parallel = &par;
            REQUIRE(icp.run(c, op, nullptr, &T2, &r2) == DFFD_OK);
            CHECK(std::memcmp(&T1, &T2, sizeof T1) == 0);
            CHECK(std::memcmp(&r1, &r2, sizeof r1) == 0);
            dffd_platform_pool_destroy(pool);
        }
        struct Backwards {
            static void run(void* user, uint32_t n, uint32_t max_workers, dffd_task_fn fn, void* ctx) {
                ++*(uint32_t*)user;
                for (uint32_t t = n; t-- > 0;) fn(ctx, t, (t * 7) % max_workers);
            }
        };
        uint32_t calls = 0;
        const dffd_parallel fake{5, Backwards::run, &calls};
        dffd_icp_options op = o;
        op.parallel = &fake;
        REQUIRE(icp.run(c, op, nullptr, &T2, &r2) == DFFD_OK);
        CHECK(calls > 10);
        CHECK(std::memcmp(&T1, &T2, sizeof T1) == 0);
        CHECK(std::memcmp(&r1, &r2, sizeof r1) == 0);
    }
    const uint32_t n = (uint32_t)(c.points.size() / 3);
    const double* P = c.points.data();
    // Statuses.
    dffd_icp fresh;
    std::memset(&fresh, 0, sizeof fresh);
    CHECK(dffd_icp_run(&fresh, h.xyz.data(), nv, h.tri.data(), nt, P, n, &o, nullptr, &T, &rep) == DFFD_ERR_STATE);
    CHECK(is_identity(T));
    CHECK(rep.termination == DFFD_ALIGN_FAILED);
    Icp small(100);
    CHECK(small.run(c, o, nullptr, &T, nullptr) == DFFD_ERR_CAPACITY);
    std::vector<double> bad = c.points;
    bad[10] = NAN;
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, bad.data(), n, &o, nullptr, &T, nullptr) ==
          DFFD_ERR_INVALID_ARGUMENT);
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, P, 2, &o, nullptr, &T, nullptr) == DFFD_ERR_DEGENERATE);
    std::vector<uint32_t> badtri = h.tri;
    badtri[7] = nv;
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, badtri.data(), nt, P, n, &o, nullptr, &T, nullptr) ==
          DFFD_ERR_INVALID_ARGUMENT);
    dffd_icp_options bo = o;
    bo.axis_starts = 5;
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, P, n, &bo, nullptr, &T, nullptr) ==
          DFFD_ERR_INVALID_ARGUMENT);
    bo = o;
    bo.trim = 0.5;
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, P, n, &bo, nullptr, &T, nullptr) ==
          DFFD_ERR_INVALID_ARGUMENT);
    dffd_similarity bad_start;
    dffd_similarity_identity(&bad_start);
    bad_start.rotation[1] = 0.5;
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, P, n, &o, &bad_start, &T, nullptr) ==
          DFFD_ERR_INVALID_ARGUMENT);
    // All data points at one place: the update is not determined.
    std::vector<double> same(30, 1.5);
    CHECK(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, same.data(), 10, &o, nullptr, &T, nullptr) ==
          DFFD_ERR_DEGENERATE);
    CHECK(is_identity(T));
    // All 24 axis orders as starts (on a 300-point subsample while choosing): same answer.
    bo = o;
    bo.axis_starts = 24;
    bo.start_points = 300;
    REQUIRE(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, P, n, &bo, nullptr, &T, &rep) == DFFD_OK);
    CHECK(rep.starts == 26);
    CHECK(max_point_error(T, T1, h.xyz) < 0.002 * h.diagonal());
    // The iteration limit is not an error: the termination says so.
    bo = o;
    bo.max_iterations = 3;
    bo.axis_starts = 0;
    bo.centroid_start = 0;
    REQUIRE(dffd_icp_run(&icp.icp, h.xyz.data(), nv, h.tri.data(), nt, P, n, &bo, nullptr, &T, &rep) == DFFD_OK);
    CHECK(rep.termination == DFFD_ALIGN_MAX_ITERATIONS);
    CHECK(rep.iterations == 3);
    CHECK(rep.starts == 1);
}

TEST_CASE("icp memory: size query = carved bytes, smaller arenas fail, every carve can fail") {
    const Model& h = head();
    for (uint32_t points : {1u, 7u, 1000u}) {
        CAPTURE(points);
        dffd_icp_limits l{points, (uint32_t)(h.xyz.size() / 3), (uint32_t)(h.tri.size() / 3), 0};
        const size_t need = dffd_icp_size(&l);
        REQUIRE(need > 0);
        std::vector<unsigned char> buf(need + 2 * DFFD_ARENA_ALIGN);
        unsigned char* base = buf.data() + (DFFD_ARENA_ALIGN - ((uintptr_t)buf.data() % DFFD_ARENA_ALIGN)) % DFFD_ARENA_ALIGN;
        dffd_arena a;
        dffd_icp icp;
        dffd_arena_init(&a, base, need);
        REQUIRE(dffd_icp_init(&icp, &a, &l) == DFFD_OK);
        CHECK(a.used == need);
        CHECK(a.high_water == need);
        // Every size below the need fails and leaves the arena as it was (sampled: all of the
        // last 64 bytes, then every 997th).
        for (size_t bytes = need; bytes-- > 0;) {
            if (need - bytes > 64 && bytes % 997 != 0) continue;
            dffd_arena_init(&a, base, bytes);
            CHECK(dffd_icp_init(&icp, &a, &l) == DFFD_ERR_CAPACITY);
            CHECK(a.used == 0);
            CHECK(icp.initialised == 0);
        }
        // Fault injection: each carve in turn.
        for (uint32_t k = 1;; ++k) {
            dffd_arena_init(&a, base, need);
            a.fail_at_carve = k;
            const dffd_status st = dffd_icp_init(&icp, &a, &l);
            if (st == DFFD_OK) {
                CHECK(k > 4);
                break;
            }
            CHECK(st == DFFD_ERR_CAPACITY);
            CHECK(a.used == 0);
        }
    }
    dffd_icp_limits zero{0, 10, 10, 0};
    CHECK(dffd_icp_size(&zero) == 0);
    dffd_arena a;
    dffd_arena_init(&a, nullptr, 0);
    dffd_icp icp;
    CHECK(dffd_icp_init(&icp, &a, &zero) == DFFD_ERR_INVALID_ARGUMENT);
}

// ---------------------------------------------------------------------------------------------
// Readers (dffd/io/landmarks.h, dffd/io/pp.h).

template <class T, class Parse>
bool parse_text(Parse parse, const std::string& text, std::vector<T>& out, std::string& err) {
    return parse(text.data(), text.size(), "f.txt", out, err);
}

TEST_CASE("readers: landmarks, observations, cameras") {
    std::vector<dffd_io::Landmark3d> l;
    std::string err;
    REQUIRE(dffd_io::parse_landmarks3d("\xEF\xBB\xBF# head\r\n3 1 2 3\r\n\n 7  -1.5e0 0 +2 # nose\n", 42, "f.txt", l, err));
    REQUIRE(l.size() == 2);
    CHECK(l[0].vertex == 3);
    CHECK(l[1].xyz[0] == -1.5);
    CHECK(l[1].xyz[2] == 2);
    CHECK(l[1].line == 4);
    CHECK(dffd_io::check_landmarks3d("f.txt", l, 8, err));
    CHECK_FALSE(dffd_io::check_landmarks3d("f.txt", l, 7, err));
    CHECK(err == "f.txt:4: vertex 7 out of range (0..6)");
    const std::string twice = "1 0 0 0\n1 1 1 1\n";
    REQUIRE(dffd_io::parse_landmarks3d(twice.data(), twice.size(), "f.txt", l, err));
    CHECK_FALSE(dffd_io::check_landmarks3d("f.txt", l, 8, err));
    CHECK(err == "f.txt:2: vertex 1 given twice (first at line 1)");
    struct Bad {
        const char* text;
        const char* message;
    };
    for (const Bad& b : {Bad{"1 2 3\n", "f.txt:1: expected 'k x y z' (4 values), got 3"},
                         Bad{"0 0 0 0\n-1 2 3 4\n", "f.txt:2: '-1' is not a vertex index"},
                         Bad{"1 nan 0 0\n", "f.txt:1: 'nan' is not a finite number"},
                         Bad{"1 1e999 0 0\n", "f.txt:1: '1e999' is not a finite number"},
                         Bad{"1 1.0abc 0 0\n", "f.txt:1: '1.0abc' is not a finite number"},
                         Bad{"1 2 3 4 5\n", "f.txt:1: expected 'k x y z' (4 values), got 5"},
                         Bad{"1 2\x01 3 4\n", "f.txt:1: binary data (control byte 0x01)"},
                         Bad{"1 2 3 4 # \x01 in a comment is fine\n2 \x7f 1 1\n",
                             "f.txt:2: binary data (control byte 0x7f)"}}) {
        CAPTURE(b.text);
        CHECK_FALSE(dffd_io::parse_landmarks3d(b.text, std::strlen(b.text), "f.txt", l, err));
        CHECK(err == b.message);
        CHECK(l.empty());
    }
    const std::string tiny = "2 0 1e-400 0\n";
    REQUIRE(dffd_io::parse_landmarks3d(tiny.data(), tiny.size(), "f.txt", l, err));
    CHECK(l[0].xyz[1] == 0);
    // Out of range is an underflow or an overflow by the magnitude, not by the exponent's sign
    // (the sign alone read 1e390 as 0 and refused 1e-391); "+-" is no sign.
    const std::string huge = "2 1" + std::string(400, '0') + "e-10 0 0\n";
    CHECK_FALSE(dffd_io::parse_landmarks3d(huge.data(), huge.size(), "f.txt", l, err));
    CHECK(err.find("f.txt:1: '1000") == 0);
    const std::string small = "2 -0." + std::string(400, '0') + "1e10 0 0\n";
    REQUIRE(dffd_io::parse_landmarks3d(small.data(), small.size(), "f.txt", l, err));
    CHECK(l[0].xyz[0] == 0);
    CHECK(std::signbit(l[0].xyz[0]));
    const std::string plus_minus = "2 +-5 0 0\n";
    CHECK_FALSE(dffd_io::parse_landmarks3d(plus_minus.data(), plus_minus.size(), "f.txt", l, err));
    CHECK(err == "f.txt:1: '+-5' is not a finite number");

    std::vector<dffd_io::Observation2d> o;
    const std::string obs = "# k c u v\n5 0 100.5 200\n5 1 10 20\n9 1 0 0\n";
    REQUIRE(dffd_io::parse_observations2d(obs.data(), obs.size(), "o.txt", o, err));
    REQUIRE(o.size() == 3);
    CHECK(o[0].u == 100.5);
    CHECK(o[2].camera == 1);
    CHECK(dffd_io::check_observations2d("o.txt", o, 10, 2, err));
    CHECK_FALSE(dffd_io::check_observations2d("o.txt", o, 10, 1, err));
    CHECK(err == "o.txt:3: camera 1 out of range (1 camera)");
    CHECK_FALSE(dffd_io::check_observations2d("o.txt", o, 9, 2, err));
    CHECK(err == "o.txt:4: vertex 9 out of range (0..8)");
    const std::string dup = "5 0 1 1\n6 0 2 2\n5 0 3 3\n";
    REQUIRE(dffd_io::parse_observations2d(dup.data(), dup.size(), "o.txt", o, err));
    CHECK_FALSE(dffd_io::check_observations2d("o.txt", o, 10, 1, err));
    CHECK(err == "o.txt:3: vertex 5 in camera 0 given twice (first at line 1)");
    const std::string onan = "5 0 inf 1\n";
    CHECK_FALSE(dffd_io::parse_observations2d(onan.data(), onan.size(), "o.txt", o, err));
    CHECK(err == "o.txt:1: pixel coordinates must be finite numbers");
    const std::string ocam = "5 x 1 1\n";
    CHECK_FALSE(dffd_io::parse_observations2d(ocam.data(), ocam.size(), "o.txt", o, err));
    CHECK(err == "o.txt:1: 'x' is not a camera index");

    std::vector<double> cams;
    const std::string c2 = "# two cameras\n800 0 320 0 0 800 240 0 0 0 1 40\n\n1 0 0 0 0 1 0 0 0 0 1 0 # identity\n";
    REQUIRE(dffd_io::parse_cameras(c2.data(), c2.size(), "c.txt", cams, err));
    REQUIRE(cams.size() == 24);
    CHECK(cams[11] == 40);
    CHECK(cams[12] == 1);
    const std::string c11 = "800 0 320 0 0 800 240 0 0 0 1\n";
    CHECK_FALSE(dffd_io::parse_cameras(c11.data(), c11.size(), "c.txt", cams, err));
    CHECK(err == "c.txt:1: a camera is 12 numbers (a 3x4 matrix, row-major), got 11");
    const std::string cnan = "1 0 0 0 0 1 0 0 0 0 1 0\n800 0 320 0 0 NaN 240 0 0 0 1 40\n";
    CHECK_FALSE(dffd_io::parse_cameras(cnan.data(), cnan.size(), "c.txt", cams, err));
    CHECK(err == "c.txt:2: 'NaN' is not a finite number");
    const std::string csing = "1 0 0 0 2 0 0 0 0 0 1 5\n";
    CHECK_FALSE(dffd_io::parse_cameras(csing.data(), csing.size(), "c.txt", cams, err));
    CHECK(err == "c.txt:1: the camera's left 3x3 is singular (not a finite projective camera)");
    const std::string cnone = "# nothing\n";
    CHECK_FALSE(dffd_io::parse_cameras(cnone.data(), cnone.size(), "c.txt", cams, err));
    CHECK(err == "c.txt: no cameras");
    CHECK_FALSE(dffd_io::read_cameras("/nonexistent/cams.txt", cams, err));
    CHECK(err.find("/nonexistent/cams.txt: cannot open") == 0);
}

TEST_CASE("readers: MeshLab picked points") {
    const std::string good =
        "<!DOCTYPE PickedPoints>\n"
        "<PickedPoints>\n"
        " <DocumentData>\n"
        "  <DateTime time=\"16:00:00\" date=\"2024-01-01\"/>\n"
        "  <User name=\"me\"/>\n"
        "  <DataFileName name=\"head.obj\"/>\n"
        "  <templateName name=\"\"/>\n"
        " </DocumentData>\n"
        " <point x=\"-6.5\" y=\"12.25\" z=\"1\" active=\"1\" name=\"left eye\"/>\n"
        " <!-- a comment <point x='0'/> -->\n"
        " <point name='nose &amp; tip' z=\"0\" y=\"10\" x=\"-7\"/>\n"
        " <point x=\"1\" y=\"2\" z=\"3\" active=\"0\" name=\"off\"></point>\n"
        "</PickedPoints>\n";
    std::vector<dffd_io::PickedPoint> pts;
    std::string err;
    REQUIRE(dffd_io::parse_pp(good.data(), good.size(), "a.pp", pts, err));
    REQUIRE(pts.size() == 3);
    CHECK(pts[0].name == "left eye");
    CHECK(pts[0].xyz[1] == 12.25);
    CHECK(pts[0].active);
    CHECK(pts[0].line == 9);
    CHECK(pts[1].name == "nose & tip");
    CHECK(pts[1].active);
    CHECK(pts[1].xyz[0] == -7);
    CHECK_FALSE(pts[2].active);
    const std::string decl = "<?xml version=\"1.0\"?>\n<PickedPoints><point x=\"1\" y=\"2\" z=\"3\" name=\"&#65;&#x42;\"/></PickedPoints>";
    REQUIRE(dffd_io::parse_pp(decl.data(), decl.size(), "a.pp", pts, err));
    CHECK(pts[0].name == "AB");
    struct Bad {
        const char* text;
        const char* message;
    };
    for (const Bad& b :
         {Bad{"<PickedPoints>\n<point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/>\n", "a.pp:3: file ends inside <PickedPoints>"},
          Bad{"<PickedPoints>\n<point x=\"1\" y=\"2\" z=\"3\" name=\"a\"\n</PickedPoints>\n",
              "a.pp:2: unterminated tag <point>"},
          Bad{"<PickedPoints><point x=\"1\"y=\"2\" z=\"3\" name=\"a\"/></PickedPoints>",
              "a.pp:1: missing space between attributes of <point>"},
          Bad{"<PickedPoints>\n<point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/>\n</Picked>\n",
              "a.pp:3: end tag </Picked> does not match <PickedPoints>"},
          Bad{"<PickedPoints>\n<point x=1 y=\"2\" z=\"3\" name=\"a\"/></PickedPoints>", "a.pp:2: attribute 'x' value is not quoted"},
          Bad{"<PickedPoints><point x=\"1\" y=\"2\" name=\"a\"/></PickedPoints>", "a.pp:1: point without a 'z' attribute"},
          Bad{"<PickedPoints><point x=\"1\" y=\"2\" z=\"3\"/></PickedPoints>", "a.pp:1: point without a 'name' attribute"},
          Bad{"<PickedPoints><point x=\"1\" y=\"nan\" z=\"3\" name=\"a\"/></PickedPoints>",
              "a.pp:1: point: y=\"nan\" is not a finite number"},
          Bad{"<PickedPoints><point x=\"1\" x=\"2\" y=\"2\" z=\"3\" name=\"a\"/></PickedPoints>",
              "a.pp:1: attribute 'x' repeated in <point>"},
          Bad{"<PickedPoints><point x=\"1\" y=\"2\" z=\"3\" name=\"a&b;\"/></PickedPoints>", "a.pp:1: unknown entity '&b;'"},
          Bad{"<PickedPoints><point x=\"1\" y=\"2\" z=\"3\" name=\"a\" active=\"yes\"/></PickedPoints>",
              "a.pp:1: point: active=\"yes\" is not 0 or 1"},
          Bad{"<Points><point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/></Points>",
              "a.pp:1: root element is <Points>, not <PickedPoints> (not a MeshLab picked-points file)"},
          Bad{"<PickedPoints/>\n<PickedPoints/>", "a.pp:2: a second root element <PickedPoints>"},
          Bad{"<PickedPoints>\n<!-- open\n", "a.pp:2: unterminated comment"},
          Bad{"1 2 3\n", "a.pp:1: text outside the root element (not an XML picked-points file)"},
          Bad{"", "a.pp: no <PickedPoints> element (not a MeshLab picked-points file)"}}) {
        CAPTURE(b.text);
        pts.assign(1, dffd_io::PickedPoint{});  // a failed parse leaves nothing, not even old points
        CHECK_FALSE(dffd_io::parse_pp(b.text, std::strlen(b.text), "a.pp", pts, err));
        CHECK(err == b.message);
        CHECK(pts.empty());
    }
    // Points read before the error are dropped too.
    const std::string late = "<PickedPoints><point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/><point x=\"1\"/></PickedPoints>";
    CHECK_FALSE(dffd_io::parse_pp(late.data(), late.size(), "a.pp", pts, err));
    CHECK(err == "a.pp:1: point without a 'y' attribute");
    CHECK(pts.empty());
}

}  // namespace
