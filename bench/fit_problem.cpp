// The fit benchmarks' scenario and attachment step (fit_problem.h).
#include "fit_problem.h"

#include <cmath>
#include <cstring>
#include <utility>

#include "bench_common.h"
#include "dffd/fit.h"
#include "dffd/simplify.h"
#include "dffd/synth/synth.h"
#include "fit/fit_internal.h"

namespace bench {

bool make_fit_scenario(const std::string& model_path, uint32_t controls, uint32_t max_points, FitScenario& s,
                       std::string& err, uint32_t subdivisions) {
    if (!dffd_io::read_mesh(model_path, s.model, err)) return false;
    for (uint32_t k = 0; k < subdivisions; ++k) s.model = subdivide(s.model);  // bench_common.h
    const uint32_t n = (uint32_t)s.model.vertex_count(), nt = (uint32_t)s.model.triangle_count();
    dffd_simplify_limits sl{n, nt};
    std::vector<unsigned char> smem(dffd_simplify_size(&sl));
    dffd_arena a;
    dffd_arena_init(&a, smem.data(), smem.size());
    dffd_simplify simp;
    dffd_simplify_options so;
    dffd_simplify_options_default(&so);
    so.target_vertices = controls;
    if (dffd_simplify_init(&simp, &a, &sl) != DFFD_OK ||
        dffd_simplify_run(&simp, s.model.xyz.data(), n, s.model.tri.data(), nt, &so, nullptr) != DFFD_OK) {
        err = "control mesh failed";
        return false;
    }
    const uint32_t m = simp.n_out_vertices;
    s.control.assign(simp.out_xyz, simp.out_xyz + 3 * (size_t)m);
    s.control_tri.assign(simp.out_tri, simp.out_tri + 3 * (size_t)simp.n_out_triangles);

    dffd_binding_limits bl{n, m + 8, 0, nt};
    dffd_sibson_limits sib_l;
    dffd_freeze_sibson_limits(&sib_l, &bl);
    bl.max_entries = n * sib_l.max_neighbors;
    dffd_freeze_sibson_limits(&sib_l, &bl);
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

void fit_vertices(const dffd_fit* f, const dffd_binding* b, std::vector<double>& verts) {
    verts.resize(3 * (size_t)b->n_vertices);
    dffd::fit::deform(f->work, b, f->work->state, verts.data());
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

bool Attacher::init(const FitScenario& s, uint32_t max_points) {
    const dffd_binding* b = &s.binding;
    const dffd_fit_limits fl{b->n_vertices, b->n_triangles, b->n_controls, (uint32_t)(s.control_tri.size() / 3),
                             max_points, 0, 0, 1, 0, 0};
    mem.resize(dffd_fit_size(&fl) + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, mem.data(), mem.size());
    return dffd_fit_init(&fit, &a, &fl) == DFFD_OK;
}

bool Attacher::attach(const FitScenario& s, const double* S, const double* points, uint32_t n, bool exp_weights,
                      Attachments& at) {
    const dffd_binding* b = &s.binding;
    dffd_fit_options o;
    dffd_fit_options_default(&o);
    o.kernel = exp_weights ? DFFD_FIT_KERNEL_EXP : DFFD_FIT_KERNEL_NONE;
    o.isolated_factor = 0;  // every attractor attached (the peers' attachments)
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = points;
    data.n_points = n;
    if (dffd::fit::attach_at(&fit, b, &data, S, &o, nullptr, &at.median, &at.rms) != DFFD_OK) return false;
    // The fit's entries are in the points' Morton order (entry q is point order[q]): back to theirs.
    const dffd_fit_work* f = fit.work;
    at.verts.assign(f->verts, f->verts + 3 * (size_t)b->n_vertices);
    at.tri.resize(n);
    at.bary.resize(3 * (size_t)n);
    at.normal.resize(3 * (size_t)n);
    at.r.resize(n);
    at.w.resize(n);
    for (uint32_t q = 0; q < n; ++q) {
        const uint32_t j = f->order[q];
        at.tri[j] = f->hit_tri[q];
        for (int k = 0; k < 3; ++k) {
            at.bary[3 * (size_t)j + k] = f->hit_bary[3 * (size_t)q + k];
            at.normal[3 * (size_t)j + k] = f->hit_n[3 * (size_t)q + k];
        }
        at.r[j] = f->hit_r[q];
        at.w[j] = f->hit_w[q];
    }
    return true;
}

}  // namespace bench
