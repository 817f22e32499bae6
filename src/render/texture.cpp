// dffd texture: per-vertex colours from calibrated images. See texture.h.
#include "dffd/render/texture.h"

#include <cmath>

namespace dffd_render {

TextureAccumulator::TextureAccumulator(const dffd_io::Mesh& model, const TextureOptions& options) : model_(model) {
    const size_t n = model.vertex_count();
    vertex_normals(model.xyz.data(), n, model.tri.data(), model.triangle_count(), normals_);
    sum_.assign(3 * n, 0.0);
    weight_.assign(n, 0.0);
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double v = model.xyz[3 * i + (size_t)k];
            if (i == 0 || v < lo[k]) lo[k] = v;
            if (i == 0 || v > hi[k]) hi[k] = v;
        }
    const double diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                                  (hi[2] - lo[2]) * (hi[2] - lo[2]));
    tolerance_ = options.depth_tolerance * diag;
}

size_t TextureAccumulator::add_view(const Camera& cam, const dffd_io::PnmImage& image) {
    if (cam.width != image.width || cam.height != image.height || image.samples.empty()) return 0;
    const uint32_t w = image.width, h = image.height;
    fb_.reset(w, h, false, nullptr);
    RenderStyle style;
    style.shading = Shading::Unlit;
    const size_t n = model_.vertex_count();
    draw_mesh(cam, model_.xyz.data(), n, model_.tri.data(), model_.triangle_count(), nullptr, style, fb_);
    size_t taken = 0;
    for (size_t i = 0; i < n; ++i) {
        const double* X = model_.xyz.data() + 3 * i;
        double u, v, depth;
        if (!project(cam, X, u, v, depth)) continue;
        const double xn = std::floor(u + 0.5), yn = std::floor(v + 0.5);
        if (!(xn >= 0 && xn < (double)w && yn >= 0 && yn < (double)h)) continue;
        const double* nv = normals_.data() + 3 * i;
        const double to_cam[3] = {cam.centre[0] - X[0], cam.centre[1] - X[1], cam.centre[2] - X[2]};
        const double len = std::sqrt(to_cam[0] * to_cam[0] + to_cam[1] * to_cam[1] + to_cam[2] * to_cam[2]);
        const double cosine = len > 0 ? (nv[0] * to_cam[0] + nv[1] * to_cam[1] + nv[2] * to_cam[2]) / len : 0.0;
        if (!(cosine > 0)) continue;
        // A pixel shows the vertex's surface when the buffer holds a surface within the
        // tolerance of the vertex's depth there.
        auto shows = [&](double px, double py) {
            if (!(px >= 0 && px < (double)w && py >= 0 && py < (double)h)) return false;
            const float q = fb_.inv_depth[(size_t)py * w + (size_t)px];
            return q > 0 && std::fabs(depth - 1.0 / (double)q) <= tolerance_;
        };
        if (!shows(xn, yn)) continue;
        const double x0 = std::floor(u), y0 = std::floor(v), fx = u - x0, fy = v - y0;
        double value[3] = {0, 0, 0}, wsum = 0;
        for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 2; ++k) {
                const double wt = (k ? fx : 1 - fx) * (j ? fy : 1 - fy);
                const double px = x0 + k, py = y0 + j;
                if (!(wt > 0) || !shows(px, py)) continue;
                for (uint32_t c = 0; c < 3; ++c)
                    value[c] += wt * image.value((uint32_t)px, (uint32_t)py, image.channels == 3 ? c : 0);
                wsum += wt;
            }
        if (!(wsum > 0)) continue;  // cannot happen: the nearest pixel has weight >= 1/4
        for (int c = 0; c < 3; ++c) sum_[3 * i + (size_t)c] += cosine * value[c] / wsum;
        weight_[i] += cosine;
        ++taken;
    }
    return taken;
}

size_t TextureAccumulator::finish(const uint8_t fallback[3], std::vector<uint8_t>& rgb) const {
    const size_t n = model_.vertex_count();
    rgb.assign(3 * n, 0);
    size_t unseen = 0;
    for (size_t i = 0; i < n; ++i) {
        if (!(weight_[i] > 0)) {
            for (int c = 0; c < 3; ++c) rgb[3 * i + (size_t)c] = fallback[c];
            ++unseen;
            continue;
        }
        for (int c = 0; c < 3; ++c) {
            const double v = sum_[3 * i + (size_t)c] / weight_[i];
            rgb[3 * i + (size_t)c] = (uint8_t)std::lround(255.0 * (v < 0 ? 0 : v > 1 ? 1 : v));
        }
    }
    return unseen;
}

}  // namespace dffd_render
