// The fit benchmarks' scenario and attachment step (fit_problem.h).
#include "fit_problem.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dffd/fit.h"
#include "dffd/simplify.h"
#include "dffd/synth/synth.h"

namespace bench {

bool make_fit_scenario(const std::string& model_path, uint32_t controls, uint32_t max_points, FitScenario& s,
                       std::string& err) {
    if (!dffd_io::read_mesh(model_path, s.model, err)) return false;
    const uint32_t n = (uint32_t)s.model.vertex_count(), nt = (uint32_t)s.model.triangle_count();
    dffd_simplify_limits sl{n, nt};
    std::vector<unsigned char> smem(dffd_simplify_size(&sl));
    dffd_arena a;
    dffd_arena_init(&a, smem.data(), smem.size());
    dffd_simplify simp;
    dffd_simplify_options so = dffd_simplify_default_options(controls);
    if (dffd_simplify_init(&simp, &a, &sl) != DFFD_OK ||
        dffd_simplify_run(&simp, s.model.xyz.data(), n, s.model.tri.data(), nt, &so) != DFFD_OK) {
        err = "control mesh failed";
        return false;
    }
    const uint32_t m = simp.n_out_vertices;
    s.control.assign(simp.out_xyz, simp.out_xyz + 3 * (size_t)m);
    s.control_tri.assign(simp.out_tri, simp.out_tri + 3 * (size_t)simp.n_out_triangles);

    dffd_binding_limits bl{n, m + 8, 0, nt};
    dffd_sibson_limits sib_l = dffd_freeze_sibson_limits(&bl);
    bl.max_entries = n * sib_l.max_neighbors;
    sib_l = dffd_freeze_sibson_limits(&bl);
    std::vector<unsigned char> tmp(dffd_sibson_size(&sib_l) + DFFD_ARENA_ALIGN);
    s.binding_mem.resize(dffd_binding_size(&bl) + DFFD_ARENA_ALIGN);
    dffd_arena ab, as;
    dffd_arena_init(&ab, s.binding_mem.data(), s.binding_mem.size());
    dffd_arena_init(&as, tmp.data(), tmp.size());
    dffd_sibson sib;
    dffd_status st = dffd_binding_init(&s.binding, &ab, &bl);
    if (st == DFFD_OK) st = dffd_sibson_init(&sib, &as, &sib_l);
    if (st == DFFD_OK)
        st = dffd_freeze(&s.binding, &sib, s.model.xyz.data(), n, s.model.tri.data(), nt, s.control.data(), m,
                         nullptr, nullptr);
    if (st != DFFD_OK) {
        err = std::string("freeze: ") + dffd_status_str(st);
        return false;
    }
    // The scan: the demo's kind, without the misalignment, at least max_points points.
    dffd_synth::SynthOptions o;
    o.misalign = false;
    // The same scan whatever the sizes asked for (a prefix of one fixed draw): 10^5 points or more.
    const uint32_t want = max_points > 100000 ? max_points : 100000;
    o.points = (uint32_t)std::ceil(want / (1.2 * 0.5)) + 1000;
    dffd_synth::SynthResult r;
    for (;;) {
        if (!dffd_synth::synth_scan(s.model, o, r, err)) return false;
        if (r.scan.size() / 3 >= want) break;
        o.points *= 2;
    }
    s.truth = r.truth;
    s.L = r.L;
    // Shuffle (Fisher-Yates, splitmix64) so that a prefix is a fair subsample.
    const size_t np = r.scan.size() / 3;
    uint64_t x = 12345;
    for (size_t i = np - 1; i > 0; --i) {
        uint64_t z = (x += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        z ^= z >> 31;
        const size_t j = (size_t)(z % (i + 1));
        for (int k = 0; k < 3; ++k) std::swap(r.scan[3 * i + k], r.scan[3 * j + k]);
    }
    s.scan = std::move(r.scan);
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = s.model.xyz[k];
    for (size_t i = 0; i < s.model.xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::fmin(lo[k], s.model.xyz[i + k]);
            hi[k] = std::fmax(hi[k], s.model.xyz[i + k]);
        }
    for (int k = 0; k < 3; ++k) s.centre[k] = 0.5 * (lo[k] + hi[k]);
    return true;
}

uint64_t envelope_blocks(const FitScenario& s) {
    std::vector<uint64_t> scratch(dffd_fit_envelope_scratch(s.binding.n_mesh_controls) / 8 + 1);
    uint64_t blocks = 0;
    if (dffd_fit_envelope_blocks(&s.binding, s.control_tri.data(), (uint32_t)(s.control_tri.size() / 3),
                                 scratch.data(), scratch.size() * 8, &blocks) != DFFD_OK)
        return 0;
    return blocks;
}

void deform_state(const FitScenario& s, const double* S, std::vector<double>& verts) {
    const dffd_binding* b = &s.binding;
    const uint32_t m = b->n_mesh_controls;
    verts.resize(3 * (size_t)b->n_vertices);
    for (uint32_t k = 0; k < b->n_vertices; ++k) {  // as deform() in src/fit.cpp
        double d[3] = {0.0, 0.0, 0.0};
        for (uint32_t e = b->row_start[k]; e < b->row_start[k + 1]; ++e) {
            const uint32_t c = b->col[e];
            if (c >= m) continue;
            const double w = b->weight[e];
            d[0] += w * S[3 * c];
            d[1] += w * S[3 * c + 1];
            d[2] += w * S[3 * c + 2];
        }
        for (int a = 0; a < 3; ++a) {
            const double r = b->rest[3 * (size_t)k + a];
            verts[3 * (size_t)k + a] = d[a] == 0.0 ? r : r + s.L * d[a];
        }
    }
}

double vertex_rms_to_truth(const FitScenario& s, const std::vector<double>& verts) {
    const size_t n = s.truth.xyz.size() / 3;
    if (n == 0 || verts.size() != s.truth.xyz.size()) return std::nan("");
    double ss = 0.0;
    for (size_t i = 0; i < 3 * n; ++i) {
        const double d = verts[i] - s.truth.xyz[i];
        ss += d * d;
    }
    return std::sqrt(ss / (double)n);
}

bool Attacher::init(uint32_t n_vertices, uint32_t n_triangles) {
    dffd_closest_limits cl{n_vertices, n_triangles};
    mem.resize(dffd_closest_size(&cl) + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    return dffd_closest_init(&closest, &a, &cl) == DFFD_OK;
}

bool Attacher::attach(const FitScenario& s, const double* S, const double* points, uint32_t n, bool exp_weights,
                      Attachments& at) {
    const dffd_binding* b = &s.binding;
    const double L = s.L;
    deform_state(s, S, at.verts);
    if (dffd_closest_build(&closest, at.verts.data(), b->n_vertices, b->triangles, b->n_triangles) != DFFD_OK)
        return false;
    if (at.tri.size() != n) at.tri.assign(n, DFFD_CLOSEST_NONE);
    at.bary.resize(3 * (size_t)n);
    at.normal.resize(3 * (size_t)n);
    at.r.resize(n);
    at.w.resize(n);
    std::vector<double> dist(n);
    const double inv = 1.0 / L;
    for (uint32_t j = 0; j < n; ++j) {  // as attach() in src/fit.cpp
        dffd_closest_hit hit;
        if (dffd_closest_query(&closest, points + 3 * (size_t)j, at.tri[j], &hit) != DFFD_OK) return false;
        at.tri[j] = hit.triangle;
        for (int k = 0; k < 3; ++k) at.bary[3 * (size_t)j + k] = hit.bary[k];
        const double* x = points + 3 * (size_t)j;
        const double d[3] = {(x[0] - hit.point[0]) * inv, (x[1] - hit.point[1]) * inv, (x[2] - hit.point[2]) * inv};
        dist[j] = std::sqrt(hit.dist2);
        const uint32_t* tri = b->triangles + 3 * (size_t)hit.triangle;
        const double* p0 = &at.verts[3 * (size_t)tri[0]];
        const double* p1 = &at.verts[3 * (size_t)tri[1]];
        const double* p2 = &at.verts[3 * (size_t)tri[2]];
        const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
        const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        double nf[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        const double len = std::sqrt(nf[0] * nf[0] + nf[1] * nf[1] + nf[2] * nf[2]);
        const bool has_normal = len > 0.0 && std::isfinite(len);
        if (has_normal)
            for (double& v : nf) v /= len;
        double* nn = &at.normal[3 * (size_t)j];
        if (hit.feature == DFFD_CLOSEST_FACE && has_normal) {
            for (int k = 0; k < 3; ++k) nn[k] = nf[k];
            at.r[j] = (d[0] * nf[0] + d[1] * nf[1]) + d[2] * nf[2];
        } else {
            const double dn = std::sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]);
            if (dn > 0.0) {
                for (int k = 0; k < 3; ++k) nn[k] = d[k] / dn;
                at.r[j] = dn;
            } else {
                for (int k = 0; k < 3; ++k) nn[k] = has_normal ? nf[k] : 0.0;
                at.r[j] = 0.0;
            }
        }
    }
    double ss = 0.0;
    for (uint32_t j = 0; j < n; ++j) ss += dist[j] * dist[j];
    at.rms = n ? std::sqrt(ss / n) : 0.0;
    std::nth_element(dist.begin(), dist.begin() + (n - 1) / 2, dist.end());
    at.median = n ? dist[(n - 1) / 2] : 0.0;
    const double scale = at.median > 0.0 ? at.median / L : 0.0;
    for (uint32_t j = 0; j < n; ++j) at.w[j] = exp_weights && scale > 0.0 ? std::exp(-std::fabs(at.r[j]) / scale) : 1.0;
    return true;
}

}  // namespace bench
