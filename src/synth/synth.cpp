// Synthetic scans with a known truth (synth.h).
#include "dffd/synth/synth.h"

#include "dffd/detmath.h"
#include "dffd/synth/rng.h"

#include <algorithm>
#include <cmath>

namespace dffd_synth {

namespace {

void bbox(const std::vector<double>& xyz, double lo[3], double hi[3]) {
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = xyz[a];
    for (size_t i = 0; i < xyz.size(); i += 3)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::fmin(lo[a], xyz[i + a]);
            hi[a] = std::fmax(hi[a], xyz[i + a]);
        }
}

}  // namespace

void synth_warp(const double c[3], double L, double warp, const double p[3], double out[3]) {
    // On coordinates normalised by L about the box centre.
    const double x = (p[0] - c[0]) / L, y = (p[1] - c[1]) / L, z = (p[2] - c[2]) / L;
    const double bump = dffd_exp(-((x + 0.25) * (x + 0.25) + (y - 0.15) * (y - 0.15) + z * z) / (0.2 * 0.2));
    const double d[3] = {warp * (dffd_sin(4.0 * y + 0.3) - 0.8 * bump), warp * 0.6 * dffd_sin(5.0 * z + 1.1),
                         warp * (0.5 * dffd_cos(3.0 * x) + 0.7 * bump)};
    for (int a = 0; a < 3; ++a) out[a] = p[a] + L * d[a];
}

bool synth_scan(const dffd_io::Mesh& model, const SynthOptions& o, SynthResult& out, std::string& err) {
    out = SynthResult{};
    if (model.vertex_count() == 0 || model.triangle_count() == 0) {
        err = "the model has no triangles";
        return false;
    }
    double lo[3], hi[3];
    bbox(model.xyz, lo, hi);
    double c[3], L2 = 0;
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5 * (lo[a] + hi[a]);
        L2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    }
    const double L = std::sqrt(L2);
    if (!std::isfinite(L)) {
        err = "the model's size is not finite (coordinates too large)";
        return false;
    }
    if (!(L > 0)) {
        err = "every vertex is at the same place (the model has no size)";
        return false;
    }
    // The scan samples the surface by area: a model whose triangles all have zero area has none
    // (its warped copy would have some, but sampling that would not be the model's surface).
    {
        double area = 0.0;
        for (size_t f = 0; f < model.triangle_count(); ++f) {
            const double* a = &model.xyz[3 * (size_t)model.tri[3 * f]];
            const double* b = &model.xyz[3 * (size_t)model.tri[3 * f + 1]];
            const double* d = &model.xyz[3 * (size_t)model.tri[3 * f + 2]];
            const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            const double e2[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
            const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                                  e1[0] * e2[1] - e1[1] * e2[0]};
            area += std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        }
        if (!(area > 0)) {
            err = "every triangle has zero area (the model has no surface to sample)";
            return false;
        }
    }
    out.L = L;
    // The misalignment: rotation of 8 degrees about a tilted axis, scale 1.04, translation.
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, scale = 1.0, t[3] = {0, 0, 0};
    if (o.misalign) {
        double ax[3] = {0.3, 1.0, 0.2};
        const double an = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
        for (double& v : ax) v /= an;
        const double th = 8.0 * 3.14159265358979323846 / 180.0, cs = dffd_cos(th), sn = dffd_sin(th);
        // R = cos I + (1 - cos) a a^T + sin [a]x
        const double X[9] = {0, -ax[2], ax[1], ax[2], 0, -ax[0], -ax[1], ax[0], 0};
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) R[3 * i + j] = (i == j ? cs : 0.0) + (1 - cs) * ax[i] * ax[j] + sn * X[3 * i + j];
        scale = 1.04;
        t[0] = 0.03 * L;
        t[1] = -0.02 * L;
        t[2] = 0.01 * L;
    }
    auto move = [&](const double* p, double* q) {
        const double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        for (int i = 0; i < 3; ++i) q[i] = c[i] + t[i] + scale * (R[3 * i] * d[0] + R[3 * i + 1] * d[1] + R[3 * i + 2] * d[2]);
    };
    std::vector<double> warped(model.xyz.size());
    for (size_t i = 0; i < model.xyz.size(); i += 3) synth_warp(c, L, o.warp, &model.xyz[i], &warped[i]);
    out.truth = model;
    for (size_t i = 0; i < model.xyz.size(); i += 3) move(&warped[i], &out.truth.xyz[i]);

    // Sampling on the warped (not yet moved) surface, so "the back" is the model's back.
    const size_t nt = model.triangle_count();
    std::vector<double> cum(nt + 1, 0.0);
    for (size_t f = 0; f < nt; ++f) {
        const double* a = &warped[3 * (size_t)model.tri[3 * f]];
        const double* b = &warped[3 * (size_t)model.tri[3 * f + 1]];
        const double* d = &warped[3 * (size_t)model.tri[3 * f + 2]];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
        const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        cum[f + 1] = cum[f] + 0.5 * std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
    }
    if (!(cum.back() > 0) || !std::isfinite(cum.back())) {
        err = "the model has no area";
        return false;
    }
    Rng rng{0x5eed0000ull + o.seed};
    out.scan.reserve(3 * (size_t)o.points * 2);
    for (uint32_t i = 0; i < o.points; ++i) {
        const double r = rng.uniform() * cum.back();
        size_t f = (size_t)(std::upper_bound(cum.begin(), cum.end(), r) - cum.begin());
        f = f == 0 ? 0 : f - 1;
        if (f >= nt) f = nt - 1;
        double u = rng.uniform(), v = rng.uniform();
        if (u + v > 1) {
            u = 1 - u;
            v = 1 - v;
        }
        const double* a = &warped[3 * (size_t)model.tri[3 * f]];
        const double* b = &warped[3 * (size_t)model.tri[3 * f + 1]];
        const double* d = &warped[3 * (size_t)model.tri[3 * f + 2]];
        double p[3];
        for (int k = 0; k < 3; ++k) p[k] = a[k] + u * (b[k] - a[k]) + v * (d[k] - a[k]);
        if (o.missing_back && (p[0] - c[0]) / L > 0.05) continue;  // the back of the head
        double q[3];
        move(p, q);
        for (int k = 0; k < 3; ++k) out.scan.push_back(q[k] + o.noise * L * rng.normal());
        ++out.surface;
    }
    double slo[3], shi[3];
    bbox(out.truth.xyz, slo, shi);
    out.outliers = (size_t)std::llround(o.outliers * (double)out.surface);
    for (size_t i = 0; i < out.outliers; ++i)
        for (int k = 0; k < 3; ++k) {
            const double ext = shi[k] - slo[k];
            out.scan.push_back(slo[k] - 0.05 * ext + 1.1 * ext * rng.uniform());
        }
    return true;
}

}  // namespace dffd_synth
