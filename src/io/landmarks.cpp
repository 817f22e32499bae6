// dffd_io: 3D landmarks, 2D observations and cameras, one record per line (dffd/io/landmarks.h).
#include "dffd/io/landmarks.h"

#include <algorithm>
#include <cmath>

#include "text.h"

namespace dffd_io {

namespace {

using text::Tok;
using text::Where;

std::string at(const std::string& name, size_t line, const std::string& what) {
    return text::message(name, Where::line(line), what);
}

bool finite(const Tok& t, double& v) { return text::parse_real(t.b, t.e, v) == text::Num::Ok; }

// A record of 4 fields: "expected '<form>' (4 values), got <k>" for any other count.
bool four(size_t k, const char* form, size_t line, const text::Report& report) {
    return k == 4 || report.line(line, std::string("expected '") + form + "' (4 values), got " + text::num(k));
}

// Token t as an index: "'<t>' is not a <what> index" when it is none.
bool index(const Tok& t, const char* what, size_t line, const text::Report& report, uint32_t& v) {
    return text::parse_index(t.b, t.e, v) || report.line(line, t.q() + " is not a " + what + " index");
}

bool parse_landmarks_impl(const char* d, size_t n, const text::Report& report, std::vector<Landmark3d>& out) {
    return text::for_each_record<4>(d, n, report, [&](size_t line, const Tok* t, size_t k) {
        Landmark3d m;
        m.line = line;
        if (!four(k, "k x y z", line, report) || !index(t[0], "vertex", line, report, m.vertex)) return false;
        for (int c = 0; c < 3; ++c)
            if (!finite(t[1 + c], m.xyz[c])) return report.line(line, t[1 + c].q() + " is not a finite number");
        out.push_back(m);
        return true;
    });
}

bool parse_observations_impl(const char* d, size_t n, const text::Report& report, std::vector<Observation2d>& out) {
    return text::for_each_record<4>(d, n, report, [&](size_t line, const Tok* t, size_t k) {
        Observation2d o;
        o.line = line;
        if (!four(k, "k c u v", line, report) || !index(t[0], "vertex", line, report, o.vertex) ||
            !index(t[1], "camera", line, report, o.camera))
            return false;
        if (!finite(t[2], o.u) || !finite(t[3], o.v))
            return report.line(line, "pixel coordinates must be finite numbers");
        out.push_back(o);
        return true;
    });
}

bool parse_cameras_impl(const char* d, size_t n, const text::Report& report, std::vector<double>& cameras) {
    const bool ok = text::for_each_record<12>(d, n, report, [&](size_t line, const Tok* t, size_t k) {
        if (k != 12)
            return report.line(line, "a camera is 12 numbers (a 3x4 matrix, row-major), got " + text::num(k));
        double P[12];
        for (int c = 0; c < 12; ++c)
            if (!finite(t[c], P[c])) return report.line(line, t[c].q() + " is not a finite number");
        // The test is scale-free: it runs on the left 3x3 scaled by a power of two to a largest
        // entry in [1, 2), so that |M|_F^3 neither overflows (entries beyond about 1e102) nor
        // underflows (below about 1e-103), which refused such cameras as singular.
        double big = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) big = std::fmax(big, std::fabs(P[4 * i + j]));
        const int e = big > 0 ? std::ilogb(big) : 0;
        double M[9];
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) M[3 * i + j] = std::ldexp(P[4 * i + j], -e);
        const double det = M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) +
                           M[2] * (M[3] * M[7] - M[4] * M[6]);
        double f2 = 0;
        for (double m : M) f2 += m * m;
        const double f = std::sqrt(f2);
        if (!(std::fabs(det) > 1e-12 * f * f * f))
            return report.line(line, "the camera's left 3x3 is singular (not a finite projective camera)");
        cameras.insert(cameras.end(), P, P + 12);
        return true;
    });
    return ok && (!cameras.empty() || report.file("no cameras"));
}

}  // namespace

bool parse_landmarks3d(const char* data, size_t size, const std::string& name, std::vector<Landmark3d>& out,
                       std::string& err) {
    return text::parse_with(parse_landmarks_impl, data, size, name, out, err);
}

bool parse_observations2d(const char* data, size_t size, const std::string& name,
                          std::vector<Observation2d>& out, std::string& err) {
    return text::parse_with(parse_observations_impl, data, size, name, out, err);
}

bool parse_cameras(const char* data, size_t size, const std::string& name, std::vector<double>& cameras,
                   std::string& err) {
    return text::parse_with(parse_cameras_impl, data, size, name, cameras, err);
}

bool read_landmarks3d(const std::string& path, std::vector<Landmark3d>& out, std::string& err) {
    return text::read_with(parse_landmarks_impl, path, out, err);
}

bool read_observations2d(const std::string& path, std::vector<Observation2d>& out, std::string& err) {
    return text::read_with(parse_observations_impl, path, out, err);
}

bool read_cameras(const std::string& path, std::vector<double>& cameras, std::string& err) {
    return text::read_with(parse_cameras_impl, path, cameras, err);
}

bool check_landmarks3d(const std::string& name, const std::vector<Landmark3d>& l, size_t n_vertices,
                       std::string& err) {
    std::vector<size_t> first(n_vertices, 0);
    for (const Landmark3d& m : l) {
        if (m.vertex >= n_vertices) {
            err = at(name, m.line, "vertex " + text::num(m.vertex) + " out of range (0.." + text::num(n_vertices - 1) +
                                       ")");
            return false;
        }
        if (first[m.vertex]) {
            err = at(name, m.line, "vertex " + text::num(m.vertex) + " given twice (first at line " +
                                       text::num(first[m.vertex]) + ")");
            return false;
        }
        first[m.vertex] = m.line;
    }
    return true;
}

bool check_observations2d(const std::string& name, const std::vector<Observation2d>& o, size_t n_vertices,
                          size_t n_cameras, std::string& err) {
    for (const Observation2d& b : o) {
        if (b.vertex >= n_vertices) {
            err = at(name, b.line, "vertex " + text::num(b.vertex) + " out of range (0.." + text::num(n_vertices - 1) +
                                       ")");
            return false;
        }
        if (b.camera >= n_cameras) {
            err = at(name, b.line, "camera " + text::num(b.camera) + " out of range (" + text::num(n_cameras) +
                                       (n_cameras == 1 ? " camera)" : " cameras)"));
            return false;
        }
    }
    // Duplicates: sort the indices by (vertex, camera, line).
    std::vector<size_t> idx(o.size());
    for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) {
        if (o[a].vertex != o[b].vertex) return o[a].vertex < o[b].vertex;
        if (o[a].camera != o[b].camera) return o[a].camera < o[b].camera;
        return o[a].line < o[b].line;
    });
    for (size_t i = 1; i < idx.size(); ++i) {
        const Observation2d& a = o[idx[i - 1]];
        const Observation2d& b = o[idx[i]];
        if (a.vertex == b.vertex && a.camera == b.camera) {
            err = at(name, b.line, "vertex " + text::num(b.vertex) + " in camera " + text::num(b.camera) +
                                       " given twice (first at line " + text::num(a.line) + ")");
            return false;
        }
    }
    return true;
}

}  // namespace dffd_io
