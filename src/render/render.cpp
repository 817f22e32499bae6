// dffd software rendering: cameras, clipping, the exact-coverage rasteriser, shading and points.
// See render.h for the conventions.
#include "dffd/render/render.h"

#include <algorithm>
#include <cmath>

namespace dffd_render {

namespace {

// Screen positions are snapped to 1/256 pixel and the edge functions evaluated in 64-bit
// integers: exact, so the fill convention holds to the last pixel. Triangles are clipped to a
// guard band of +-2^20 pixels first; then every snapped coordinate is below 2^28 in magnitude,
// an edge function's products below 2^58 and their difference below 2^59.
constexpr int64_t kSub = 256;
constexpr double kGuard = 1048576.0;
constexpr int kAttrs = 6;  // r, g, b (0..255), the light intensity and the texture's u, v

// A bilinear texture sample (TextureMapping in render.h), channels 0..255.
void sample(const TextureImage& img, double u, double v, double out[3]) {
    const double x = (u - std::floor(u)) * img.width - 0.5, y = (1.0 - (v - std::floor(v))) * img.height - 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    const double ax = x - fx, ay = y - fy;
    auto wrap = [](int64_t i, uint32_t n) { return (size_t)(((i % (int64_t)n) + (int64_t)n) % (int64_t)n); };
    const size_t x0 = wrap((int64_t)fx, img.width), x1 = wrap((int64_t)fx + 1, img.width);
    const size_t y0 = wrap((int64_t)fy, img.height), y1 = wrap((int64_t)fy + 1, img.height);
    const uint8_t* p = img.rgb.data();
    const size_t w = img.width;
    for (int c = 0; c < 3; ++c) {
        const double a = p[3 * (y0 * w + x0) + (size_t)c], b = p[3 * (y0 * w + x1) + (size_t)c];
        const double d = p[3 * (y1 * w + x0) + (size_t)c], e = p[3 * (y1 * w + x1) + (size_t)c];
        out[c] = (1 - ay) * ((1 - ax) * a + ax * b) + ay * ((1 - ax) * d + ax * e);
    }
}

struct ClipVertex {
    double h[3];  // (u w, v w, w)
    double a[kAttrs];
};

struct ScreenVertex {
    int64_t x, y;       // snapped position, 1/256 pixel
    double q;           // 1 / depth
    double aq[kAttrs];  // attributes times q, which interpolate linearly in the image
};

int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int64_t ceil_div(int64_t a, int64_t b) { return -floor_div(-a, b); }

double det3(const double m[9]) {
    return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
}

// The triangle's pixels: vertices with their "edge is drawn in the wireframe" flag, the edge
// opposite each vertex.
template <class Fragment>
void raster_triangle(ScreenVertex v[3], bool wire_opp[3], uint32_t width, uint32_t height, Fragment&& fragment) {
    int64_t area = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x);
    if (area == 0) return;
    if (area < 0) {  // make the edge functions positive inside
        std::swap(v[1], v[2]);
        std::swap(wire_opp[1], wire_opp[2]);
        area = -area;
    }
    const int64_t minx = std::min({v[0].x, v[1].x, v[2].x}), maxx = std::max({v[0].x, v[1].x, v[2].x});
    const int64_t miny = std::min({v[0].y, v[1].y, v[2].y}), maxy = std::max({v[0].y, v[1].y, v[2].y});
    const int64_t x0 = std::max<int64_t>(ceil_div(minx, kSub), 0);
    const int64_t x1 = std::min<int64_t>(floor_div(maxx, kSub), (int64_t)width - 1);
    const int64_t y0 = std::max<int64_t>(ceil_div(miny, kSub), 0);
    const int64_t y1 = std::min<int64_t>(floor_div(maxy, kSub), (int64_t)height - 1);
    if (x0 > x1 || y0 > y1) return;
    // Edge i runs from a = v[i+1] to b = v[i+2]: E_i(p) = (b - a) x (p - a), the weight of v[i].
    // A centre with E_i = 0 is covered when moving it by (e, e^2) makes E_i positive: when
    // dE/dx = -(b.y - a.y) > 0, or dE/dx = 0 and dE/dy = b.x - a.x > 0 (render.h).
    int64_t row[3], step_x[3], step_y[3], min_e[3];
    double inv_len[3];
    for (int i = 0; i < 3; ++i) {
        const ScreenVertex& a = v[(i + 1) % 3];
        const ScreenVertex& b = v[(i + 2) % 3];
        const int64_t dx = b.x - a.x, dy = b.y - a.y;
        row[i] = dx * (y0 * kSub - a.y) - dy * (x0 * kSub - a.x);
        step_x[i] = -dy * kSub;
        step_y[i] = dx * kSub;
        min_e[i] = (dy < 0 || (dy == 0 && dx > 0)) ? 0 : 1;
        // E_i / |b - a| is the distance to the edge in 1/256 pixel.
        inv_len[i] = 1.0 / ((double)kSub * std::sqrt((double)dx * (double)dx + (double)dy * (double)dy));
    }
    const double inv_area = 1.0 / (double)area;
    for (int64_t y = y0; y <= y1; ++y) {
        int64_t e[3] = {row[0], row[1], row[2]};
        for (int64_t x = x0; x <= x1; ++x) {
            if (e[0] >= min_e[0] && e[1] >= min_e[1] && e[2] >= min_e[2]) {
                const double l[3] = {(double)e[0] * inv_area, (double)e[1] * inv_area, (double)e[2] * inv_area};
                double wire = 1e300;  // pixels to the nearest drawn edge
                for (int i = 0; i < 3; ++i)
                    if (wire_opp[i]) wire = std::min(wire, (double)e[i] * inv_len[i]);
                fragment((uint32_t)x, (uint32_t)y, l, v, wire);
            }
            for (int i = 0; i < 3; ++i) e[i] += step_x[i];
        }
        for (int i = 0; i < 3; ++i) row[i] += step_y[i];
    }
}

// Clips the triangle (homogeneous coordinates) against w >= near and the guard band, then
// rasterises the pieces. Clipping in homogeneous space keeps the attributes' interpolation
// right under perspective; the pieces' own edges on a clip plane or a fan diagonal are not edges
// of the triangle and get no wireframe.
template <class Fragment>
void clip_and_raster(const ClipVertex in[3], bool wireframe, double near, uint32_t width, uint32_t height,
                     Fragment&& fragment) {
    // Plane k: dist = n . (X, Y, W) + c >= 0.
    auto dist = [near](const ClipVertex& c, int k) {
        switch (k) {
            case 0:
                return c.h[2] - near;
            case 1:
                return kGuard * c.h[2] - c.h[0];
            case 2:
                return kGuard * c.h[2] + c.h[0];
            case 3:
                return kGuard * c.h[2] - c.h[1];
            default:
                return kGuard * c.h[2] + c.h[1];
        }
    };
    ClipVertex poly[2][9];
    bool flag[2][9];  // flag[k]: the edge poly[k] -> poly[k+1] is part of the triangle's edge
    int n = 3, cur = 0;
    for (int k = 0; k < 3; ++k) {
        poly[0][k] = in[k];
        flag[0][k] = wireframe;
    }
    for (int plane = 0; plane < 5 && n >= 3; ++plane) {
        bool all_in = true;
        for (int k = 0; k < n; ++k) all_in = all_in && dist(poly[cur][k], plane) >= 0;
        if (all_in) continue;
        const int nxt = 1 - cur;
        int m = 0;
        for (int k = 0; k < n; ++k) {
            const ClipVertex& a = poly[cur][k];
            const ClipVertex& b = poly[cur][(k + 1) % n];
            const double da = dist(a, plane), db = dist(b, plane);
            if (da >= 0) {
                poly[nxt][m] = a;
                flag[nxt][m++] = flag[cur][k];
            }
            if ((da >= 0) != (db >= 0)) {
                const double t = da / (da - db);
                ClipVertex& c = poly[nxt][m];
                for (int j = 0; j < 3; ++j) c.h[j] = a.h[j] + t * (b.h[j] - a.h[j]);
                for (int j = 0; j < kAttrs; ++j) c.a[j] = a.a[j] + t * (b.a[j] - a.a[j]);
                // Leaving: the next edge runs along the plane; entering: it is part of a -> b.
                flag[nxt][m++] = da >= 0 ? false : flag[cur][k];
            }
        }
        n = m;
        cur = nxt;
    }
    if (n < 3) return;
    ScreenVertex s[9];
    for (int k = 0; k < n; ++k) {
        const ClipVertex& c = poly[cur][k];
        const double q = 1.0 / c.h[2];
        const double x = c.h[0] * q * (double)kSub, y = c.h[1] * q * (double)kSub;
        // Inside the guard band by construction; a coordinate that is not (an overflow in P X)
        // would break the integer bounds, so the triangle is dropped.
        if (!(std::fabs(x) <= 2 * kGuard * (double)kSub && std::fabs(y) <= 2 * kGuard * (double)kSub)) return;
        s[k].x = (int64_t)std::llround(x);
        s[k].y = (int64_t)std::llround(y);
        s[k].q = q;
        for (int j = 0; j < kAttrs; ++j) s[k].aq[j] = c.a[j] * q;
    }
    for (int k = 1; k + 1 < n; ++k) {
        ScreenVertex t[3] = {s[0], s[k], s[k + 1]};
        bool opp[3] = {flag[cur][k], k + 1 == n - 1 && flag[cur][n - 1], k == 1 && flag[cur][0]};
        raster_triangle(t, opp, width, height, fragment);
    }
}

uint8_t to_byte(double v) {
    if (!(v > 0.0)) return 0;
    if (v >= 255.0) return 255;
    return (uint8_t)std::lround(v);
}

}  // namespace

bool make_camera(const double P[12], uint32_t width, uint32_t height, Camera& out, std::string& err) {
    if (width == 0 || height == 0 || width > kRenderMaxSide || height > kRenderMaxSide ||
        (uint64_t)width * height > kRenderMaxPixels) {
        err = "image size " + std::to_string(width) + "x" + std::to_string(height) +
              " is empty or too large (at most 16384 a side, 2^26 pixels)";
        return false;
    }
    const double M[9] = {P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10]};
    for (int k = 0; k < 12; ++k)
        if (!std::isfinite(P[k])) {
            err = "the camera matrix has a non-finite entry";
            return false;
        }
    const double det = det3(M);
    double f2 = 0;
    for (double m : M) f2 += m * m;
    const double n3 = std::sqrt(M[6] * M[6] + M[7] * M[7] + M[8] * M[8]);
    if (!(std::fabs(det) > 1e-12 * f2 * std::sqrt(f2)) || !(n3 > 0)) {
        err = "the camera's left 3x3 is singular (not a finite projective camera)";
        return false;
    }
    // P and -P, or any multiple, are the same camera; scaled by sign(det M) / |m3| the third row
    // gives the depth along the principal axis, positive in front (Hartley & Zisserman, 6.2.3).
    const double s = (det > 0 ? 1.0 : -1.0) / n3;
    for (int k = 0; k < 12; ++k) out.P[k] = s * P[k];
    // The centre C solves M C = -p4 (Cramer's rule).
    const double p4[3] = {-P[3], -P[7], -P[11]};
    for (int c = 0; c < 3; ++c) {
        double Mc[9];
        for (int r = 0; r < 3; ++r)
            for (int j = 0; j < 3; ++j) Mc[3 * r + j] = j == c ? p4[r] : M[3 * r + j];
        out.centre[c] = det3(Mc) / det;
    }
    out.width = width;
    out.height = height;
    return true;
}

bool parse_view(const std::string& name, View& out) {
    if (name == "front")
        out = View::Front;
    else if (name == "side")
        out = View::Side;
    else if (name == "top")
        out = View::Top;
    else
        return false;
    return true;
}

Camera view_camera(View view, const double lo[3], const double hi[3], uint32_t width, uint32_t height) {
    // Rows of the rotation: image right, image down, viewing direction (a right-handed frame).
    double r[3], d[3], f[3];
    switch (view) {
        case View::Front:
            r[0] = 0, r[1] = 0, r[2] = 1, d[0] = 0, d[1] = -1, d[2] = 0, f[0] = 1, f[1] = 0, f[2] = 0;
            break;
        case View::Side:
            r[0] = 1, r[1] = 0, r[2] = 0, d[0] = 0, d[1] = -1, d[2] = 0, f[0] = 0, f[1] = 0, f[2] = -1;
            break;
        default:
            r[0] = 0, r[1] = 0, r[2] = -1, d[0] = 1, d[1] = 0, d[2] = 0, f[0] = 0, f[1] = -1, f[2] = 0;
            break;
    }
    double c[3], half[3];
    for (int k = 0; k < 3; ++k) {
        c[k] = 0.5 * (lo[k] + hi[k]);
        half[k] = 0.5 * (hi[k] - lo[k]);
    }
    // The box's half extents along the camera axes (they are world axes here).
    auto extent = [&](const double* axis) {
        return std::fabs(axis[0]) * half[0] + std::fabs(axis[1]) * half[1] + std::fabs(axis[2]) * half[2];
    };
    const double hx = extent(r), hy = extent(d), hz = extent(f);
    const double tan_y = 2.0 - std::sqrt(3.0);  // tan(15 degrees), with no libm call: the same bits everywhere
    const double tan_x = tan_y * (double)width / (double)height;
    // The box's near face, the largest in the image, fits with a margin; a flat or point-like box
    // still gets a camera at a positive distance.
    double dist = hz + 1.08 * std::max(hx / tan_x, hy / tan_y);
    if (!(dist > 0)) dist = 1.0;
    const double focal = 0.5 * (double)height / tan_y;
    const double cx = 0.5 * ((double)width - 1.0), cy = 0.5 * ((double)height - 1.0);
    double C[3];
    for (int k = 0; k < 3; ++k) C[k] = c[k] - dist * f[k];
    // P = K [R | -R C], K = [focal 0 cx; 0 focal cy; 0 0 1].
    const double* R[3] = {r, d, f};
    double P[12];
    for (int i = 0; i < 3; ++i) {
        const double t = -(R[i][0] * C[0] + R[i][1] * C[1] + R[i][2] * C[2]);
        for (int j = 0; j < 3; ++j) P[4 * i + j] = R[i][j];
        P[4 * i + 3] = t;
    }
    for (int j = 0; j < 4; ++j) {
        P[j] = focal * P[j] + cx * P[8 + j];
        P[4 + j] = focal * P[4 + j] + cy * P[8 + j];
    }
    Camera cam;
    std::string unused;
    make_camera(P, width, height, cam, unused);  // R is a rotation: never singular
    return cam;
}

bool project(const Camera& cam, const double X[3], double& u, double& v, double& depth) {
    const double* P = cam.P;
    const double w = P[8] * X[0] + P[9] * X[1] + P[10] * X[2] + P[11];
    if (!(w > 0)) return false;
    u = (P[0] * X[0] + P[1] * X[1] + P[2] * X[2] + P[3]) / w;
    v = (P[4] * X[0] + P[5] * X[1] + P[6] * X[2] + P[7]) / w;
    depth = w;
    return true;
}

void vertex_normals(const double* xyz, size_t n_vertices, const uint32_t* tri, size_t n_triangles,
                    std::vector<double>& normals) {
    normals.assign(3 * n_vertices, 0.0);
    for (size_t t = 0; t < n_triangles; ++t) {
        const uint32_t* f = tri + 3 * t;
        if (f[0] >= n_vertices || f[1] >= n_vertices || f[2] >= n_vertices) continue;
        const double* a = xyz + 3 * (size_t)f[0];
        const double* b = xyz + 3 * (size_t)f[1];
        const double* c = xyz + 3 * (size_t)f[2];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        // The cross product's length is twice the area: summing it weights each face by its area.
        const double nrm[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                               e1[0] * e2[1] - e1[1] * e2[0]};
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) normals[3 * (size_t)f[k] + j] += nrm[j];
    }
    for (size_t i = 0; i < n_vertices; ++i) {
        double* nv = normals.data() + 3 * i;
        const double len = std::sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
        for (int j = 0; j < 3; ++j) nv[j] = len > 0 && std::isfinite(len) ? nv[j] / len : 0.0;
    }
}

void Framebuffer::reset(uint32_t w, uint32_t h, bool colour, const uint8_t background[3]) {
    width = w;
    height = h;
    inv_depth.assign((size_t)w * h, 0.0f);
    rgb.clear();
    if (colour) {
        rgb.resize(3 * (size_t)w * h);
        for (size_t i = 0; i < (size_t)w * h; ++i)
            for (int k = 0; k < 3; ++k) rgb[3 * i + (size_t)k] = background[k];
    }
}

void draw_mesh(const Camera& cam, const double* xyz, size_t n_vertices, const uint32_t* tri, size_t n_triangles,
               const uint8_t* colors, const RenderStyle& style, Framebuffer& fb) {
    if (n_vertices == 0 || fb.width != cam.width || fb.height != cam.height) return;
    const bool colour = !fb.rgb.empty();
    std::vector<double> h(3 * n_vertices);
    double max_w = 0;
    for (size_t i = 0; i < n_vertices; ++i) {
        const double* X = xyz + 3 * i;
        for (int r = 0; r < 3; ++r) {
            const double* p = cam.P + 4 * r;
            h[3 * i + (size_t)r] = p[0] * X[0] + p[1] * X[1] + p[2] * X[2] + p[3];
        }
        if (h[3 * i + 2] > max_w) max_w = h[3 * i + 2];
    }
    if (!(max_w > 0)) return;  // everything behind the camera
    // One near plane for the whole mesh (per-triangle planes would open cracks between
    // neighbours): 1e-5 of the farthest vertex, so that 1 / depth stays in range.
    const double near = 1e-5 * max_w;
    std::vector<double> intensity;
    std::vector<double> normals;
    const double amb = std::min(std::max(style.ambient, 0.0), 1.0);
    auto light = [&](const double* X, const double* nrm) {
        double l[3] = {cam.centre[0] - X[0], cam.centre[1] - X[1], cam.centre[2] - X[2]};
        const double len = std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
        const double nl = len > 0 ? std::fabs(nrm[0] * l[0] + nrm[1] * l[1] + nrm[2] * l[2]) / len : 1.0;
        return amb + (1.0 - amb) * std::min(nl, 1.0);
    };
    if (colour && style.shading == Shading::Gouraud) {
        vertex_normals(xyz, n_vertices, tri, n_triangles, normals);
        intensity.resize(n_vertices);
        for (size_t i = 0; i < n_vertices; ++i) {
            const double* nv = normals.data() + 3 * i;
            // A vertex of no triangle with area has no normal: light it fully.
            intensity[i] = (nv[0] == 0 && nv[1] == 0 && nv[2] == 0) ? 1.0 : light(xyz + 3 * i, nv);
        }
    }
    const uint8_t* base = style.base;
    for (size_t t = 0; t < n_triangles; ++t) {
        const uint32_t* f = tri + 3 * t;
        if (f[0] >= n_vertices || f[1] >= n_vertices || f[2] >= n_vertices) continue;
        const double w0 = h[3 * (size_t)f[0] + 2], w1 = h[3 * (size_t)f[1] + 2], w2 = h[3 * (size_t)f[2] + 2];
        if (w0 < near && w1 < near && w2 < near) continue;  // wholly behind the near plane
        bool finite = true;
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) finite = finite && std::isfinite(h[3 * (size_t)f[k] + (size_t)j]);
        if (!finite) continue;  // P X overflowed: coordinates beyond any sensible camera
        double flat = 1.0;
        if (colour && style.shading == Shading::Flat) {
            const double* a = xyz + 3 * (size_t)f[0];
            const double* b = xyz + 3 * (size_t)f[1];
            const double* c = xyz + 3 * (size_t)f[2];
            const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]},
                         e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            double nrm[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                             e1[0] * e2[1] - e1[1] * e2[0]};
            const double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
            const double mid[3] = {(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3, (a[2] + b[2] + c[2]) / 3};
            if (len > 0) {
                for (double& x : nrm) x /= len;
                flat = light(mid, nrm);
            }
        }
        ClipVertex cv[3];
        const TextureImage* timg = nullptr;
        if (style.texture && style.texture->triangle_image && style.texture->corner_uv) {
            const int32_t ti = style.texture->triangle_image[t];
            const double* uv = style.texture->corner_uv + 6 * t;
            bool ok = ti >= 0 && (size_t)ti < style.texture->n_images;
            for (int k = 0; k < 6 && ok; ++k) ok = std::isfinite(uv[k]);
            if (ok) {
                timg = style.texture->images + ti;
                if (timg->width == 0 || timg->height == 0 || timg->rgb.size() < 3 * (size_t)timg->width * timg->height)
                    timg = nullptr;
            }
            for (int k = 0; k < 3; ++k) {
                cv[k].a[4] = timg ? uv[2 * k] : 0.0;
                cv[k].a[5] = timg ? uv[2 * k + 1] : 0.0;
            }
        } else {
            for (int k = 0; k < 3; ++k) cv[k].a[4] = cv[k].a[5] = 0.0;
        }
        for (int k = 0; k < 3; ++k) {
            const size_t i = f[k];
            for (int j = 0; j < 3; ++j) cv[k].h[j] = h[3 * i + (size_t)j];
            const uint8_t* col = colors ? colors + 3 * i : base;
            for (int j = 0; j < 3; ++j) cv[k].a[j] = col[j];
            cv[k].a[3] = style.shading == Shading::Gouraud && colour ? intensity[i]
                         : style.shading == Shading::Flat            ? flat
                                                                     : 1.0;
        }
        const bool wire = colour && style.wireframe;
        clip_and_raster(cv, wire, near, fb.width, fb.height,
                        [&](uint32_t x, uint32_t y, const double l[3], const ScreenVertex v[3], double wire_px) {
                            const double q = l[0] * v[0].q + l[1] * v[1].q + l[2] * v[2].q;
                            const size_t p = (size_t)y * fb.width + x;
                            const float qf = (float)q;
                            if (!(qf > fb.inv_depth[p])) return;
                            fb.inv_depth[p] = qf;
                            if (!colour) return;
                            double a[kAttrs];
                            for (int j = 0; j < kAttrs; ++j)
                                a[j] = (l[0] * v[0].aq[j] + l[1] * v[1].aq[j] + l[2] * v[2].aq[j]) / q;
                            // The wire: a line about one pixel wide, half of it on each side of
                            // a shared edge, darkened so that it shows on any colour.
                            const double dim = wire_px < 0.5 ? 0.3 : 1.0;
                            if (timg) sample(*timg, a[4], a[5], a);
                            for (int j = 0; j < 3; ++j) fb.rgb[3 * p + (size_t)j] = to_byte(a[j] * a[3] * dim);
                        });
    }
}

size_t draw_points(const Camera& cam, const double* xyz, size_t n_points, double radius, double tolerance,
                   const uint8_t color[3], Framebuffer& fb) {
    if (fb.rgb.empty() || fb.width != cam.width || fb.height != cam.height) return 0;
    size_t drawn = 0;
    const double r2 = radius * radius;
    for (size_t i = 0; i < n_points; ++i) {
        double u, v, depth;
        if (!project(cam, xyz + 3 * i, u, v, depth)) continue;
        if (!(u > -radius - 1 && u < (double)fb.width + radius && v > -radius - 1 && v < (double)fb.height + radius))
            continue;
        const int64_t x0 = std::max<int64_t>((int64_t)std::ceil(u - radius), 0);
        const int64_t x1 = std::min<int64_t>((int64_t)std::floor(u + radius), (int64_t)fb.width - 1);
        const int64_t y0 = std::max<int64_t>((int64_t)std::ceil(v - radius), 0);
        const int64_t y1 = std::min<int64_t>((int64_t)std::floor(v + radius), (int64_t)fb.height - 1);
        bool any = false;
        for (int64_t y = y0; y <= y1; ++y)
            for (int64_t x = x0; x <= x1; ++x) {
                const double dx = (double)x - u, dy = (double)y - v;
                if (dx * dx + dy * dy > r2) continue;
                const size_t p = (size_t)y * fb.width + (size_t)x;
                const float q = fb.inv_depth[p];
                if (q > 0 && depth > 1.0 / (double)q + tolerance) continue;  // behind the surface
                for (int k = 0; k < 3; ++k) fb.rgb[3 * p + (size_t)k] = color[k];
                any = true;
            }
        if (any) ++drawn;
    }
    return drawn;
}

}  // namespace dffd_render
