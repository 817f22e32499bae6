// The accuracy suite's surface metrics (surface_metrics.h).
#include "surface_metrics.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace bench {

namespace {

uint64_t splitmix(uint64_t& x) {
    uint64_t z = (x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
double uniform01(uint64_t& x) { return (double)(splitmix(x) >> 11) * (1.0 / 9007199254740992.0); }

void normal_of(const double* xyz, const uint32_t* t, double n[3]) {
    const double* a = xyz + 3 * (size_t)t[0];
    const double* b = xyz + 3 * (size_t)t[1];
    const double* c = xyz + 3 * (size_t)t[2];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    n[0] = u[1] * v[2] - u[2] * v[1];
    n[1] = u[2] * v[0] - u[0] * v[2];
    n[2] = u[0] * v[1] - u[1] * v[0];
}

}  // namespace

bool Surface::build(const std::vector<double>& xyz, const std::vector<uint32_t>& tri, std::string& err) {
    xyz_ = xyz;
    tri_ = tri;
    const uint32_t nv = (uint32_t)(xyz.size() / 3), nt = (uint32_t)(tri.size() / 3);
    dffd_closest_limits l{nv, nt};
    mem_.assign(dffd_closest_size(&l) + DFFD_ARENA_ALIGN, 0);
    dffd_arena a;
    dffd_arena_init(&a, mem_.data(), mem_.size());
    dffd_status st = dffd_closest_init(&closest_, &a, &l);
    if (st == DFFD_OK) st = dffd_closest_build(&closest_, xyz_.data(), nv, tri_.data(), nt);
    if (st != DFFD_OK) {
        err = std::string("closest-point structure: ") + dffd_status_str(st);
        return false;
    }
    // Open boundary: the edges of one triangle only.
    std::vector<std::pair<uint64_t, uint32_t>> edges;  // (key, 3 t + k)
    edges.reserve(3 * (size_t)nt);
    for (uint32_t t = 0; t < nt; ++t)
        for (uint32_t k = 0; k < 3; ++k) {
            const uint64_t a0 = tri_[3 * (size_t)t + k], b0 = tri_[3 * (size_t)t + (k + 1) % 3];
            edges.push_back({a0 < b0 ? (a0 << 32 | b0) : (b0 << 32 | a0), 3 * t + k});
        }
    std::sort(edges.begin(), edges.end());
    boundary_edge_.assign(3 * (size_t)nt, 0);
    boundary_vertex_.assign(nv, 0);
    for (size_t i = 0; i < edges.size();) {
        size_t j = i;
        while (j < edges.size() && edges[j].first == edges[i].first) ++j;
        if (j - i == 1) {
            const uint32_t e = edges[i].second;
            boundary_edge_[e] = 1;
            boundary_vertex_[tri_[e - e % 3 + e % 3]] = 1;
            boundary_vertex_[tri_[e - e % 3 + (e % 3 + 1) % 3]] = 1;
        }
        i = j;
    }
    return true;
}

void Surface::closest(const double q[3], double point[3], double& distance, bool& on_boundary) const {
    dffd_closest_hit h;
    dffd_closest_query(&closest_, q, DFFD_CLOSEST_NONE, &h);
    for (int k = 0; k < 3; ++k) point[k] = h.point[k];
    distance = std::sqrt(h.dist2);
    on_boundary = false;
    if (h.feature == DFFD_CLOSEST_EDGE) {
        uint32_t zero = 0;  // the vertex opposite the edge
        for (uint32_t k = 1; k < 3; ++k)
            if (h.bary[k] < h.bary[zero]) zero = k;
        on_boundary = boundary_edge_[3 * (size_t)h.triangle + (zero + 1) % 3] != 0;
    } else if (h.feature == DFFD_CLOSEST_VERTEX) {
        uint32_t one = 0;
        for (uint32_t k = 1; k < 3; ++k)
            if (h.bary[k] > h.bary[one]) one = k;
        on_boundary = boundary_vertex_[tri_[3 * (size_t)h.triangle + one]] != 0;
    }
}

std::vector<double> Surface::sample(uint32_t n, uint64_t seed) const {
    const size_t nt = tri_.size() / 3;
    std::vector<double> cum(nt);
    double total = 0;
    for (size_t t = 0; t < nt; ++t) {
        double nn[3];
        normal_of(xyz_.data(), &tri_[3 * t], nn);
        total += 0.5 * std::sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
        cum[t] = total;
    }
    std::vector<double> out;
    out.reserve(3 * (size_t)n);
    uint64_t x = seed;
    for (uint32_t i = 0; i < n; ++i) {
        const double pick = uniform01(x) * total;
        size_t t = (size_t)(std::upper_bound(cum.begin(), cum.end(), pick) - cum.begin());
        if (t >= nt) t = nt - 1;
        const double r1 = std::sqrt(uniform01(x)), r2 = uniform01(x);
        const double w0 = 1 - r1, w1 = r1 * (1 - r2), w2 = r1 * r2;
        const double* a = &xyz_[3 * (size_t)tri_[3 * t]];
        const double* b = &xyz_[3 * (size_t)tri_[3 * t + 1]];
        const double* c = &xyz_[3 * (size_t)tri_[3 * t + 2]];
        for (int k = 0; k < 3; ++k) out.push_back(w0 * a[k] + w1 * b[k] + w2 * c[k]);
    }
    return out;
}

SurfaceDistance surface_distance(const Surface& model, const Surface& target,
                                 const std::function<bool(const double*)>& covered, uint32_t samples,
                                 uint64_t seed) {
    std::vector<double> d;
    SurfaceDistance out;
    double st = 0, sm = 0;
    size_t nt = 0, nm = 0;
    const std::vector<double> ts = target.sample(samples, seed);
    for (size_t i = 0; i < ts.size(); i += 3) {
        if (!covered(&ts[i])) continue;
        double p[3], dist;
        bool rim;
        model.closest(&ts[i], p, dist, rim);
        if (rim) continue;
        d.push_back(dist);
        st += dist;
        ++nt;
    }
    const std::vector<double> ms = model.sample(samples, seed + 1);
    for (size_t i = 0; i < ms.size(); i += 3) {
        double p[3], dist;
        bool rim;
        target.closest(&ms[i], p, dist, rim);
        if (rim || !covered(p)) continue;
        d.push_back(dist);
        sm += dist;
        ++nm;
    }
    if (d.empty()) return out;
    out.counted = (uint32_t)d.size();
    out.mean_target = nt ? st / (double)nt : 0;
    out.mean_model = nm ? sm / (double)nm : 0;
    out.mean = (st + sm) / (double)d.size();
    const size_t k = (size_t)std::floor(0.95 * (double)(d.size() - 1));
    std::nth_element(d.begin(), d.begin() + (long)k, d.end());
    out.p95 = d[k];
    return out;
}

uint32_t inverted_triangles(const std::vector<double>& rest, const std::vector<double>& fitted,
                            const std::vector<uint32_t>& tri) {
    uint32_t bad = 0;
    for (size_t t = 0; t < tri.size(); t += 3) {
        double a[3], b[3];
        normal_of(rest.data(), &tri[t], a);
        normal_of(fitted.data(), &tri[t], b);
        const double la = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (!(la > 0)) continue;  // a degenerate triangle of the model itself
        if (!(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] > 0)) ++bad;
    }
    return bad;
}

}  // namespace bench
