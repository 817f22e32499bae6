// dffd: the fit's attachments: every attractor's closest facet of the current model, its residual
// direction and residual, its distance, and the robust weights (see fit_internal.h).
#include "fit_internal.h"

#include <math.h>
#include <string.h>

#include "closest_pass.h"
#include "dffd/detmath.h"
#include "sort_internal.h"
#include "spatial_sort.h"

namespace dffd {
namespace fit {

namespace {

// The attractors as a closest-point pass (closest_pass.h): position q is attractor order[q],
// hinted by its last triangle; its answer goes to entry q of the hit_* arrays and dist. Each task
// writes one contiguous range of them (written at the attractors' own indices, two workers'
// scattered writes shared cache lines and slowed both).
struct Attractors {
    const FitRun* pr;

    bool query(uint32_t q, double* x, uint32_t* hint) const {
        const dffd_fit_work* f = pr->w;
        memcpy(x, pr->points + 3 * (size_t)f->order[q], 3 * sizeof(double));
        const uint32_t t = f->hit_tri[q];
        *hint = !pr->masked || t == kNone ? t : f->mask_compact[t];
        return true;
    }

    void store(uint32_t q, const double*, const dffd_closest_hit& hit, const Residual& res) const {
        dffd_fit_work* f = pr->w;
        f->hit_tri[q] = pr->masked ? f->mask_model[hit.triangle] : hit.triangle;
        for (int a = 0; a < 3; ++a) {
            f->hit_bary[3 * (size_t)q + a] = hit.bary[a];
            f->hit_n[3 * (size_t)q + a] = res.n[a];
        }
        f->dist[q] = sqrt(hit.dist2);
        f->hit_face[q] = res.face;
        f->hit_r[q] = res.r;
    }
};

void attach_task(void* ctx, uint32_t t, uint32_t w) { pass_task<Attractors>(ctx, t, w); }

// The weights, in tasks of 1024 attractors: the kernel's of |r| / scale, times the attractor's
// own weight, zero where its normal is further than cos_max from its facet's. Each task's sum of
// weights goes to its slot of sums (added in task order: the same mean with any workers).
struct WeightCtx {
    const FitRun* pr;
    double scale;  // the kernel's scale, normalised
    bool exp_kernel;
    double* sums;  // one per task
};

void weight_range(void* ctx, uint32_t t, uint32_t) {
    const WeightCtx& wc = *(const WeightCtx*)ctx;
    const FitRun& pr = *wc.pr;
    dffd_fit_work* f = pr.w;
    const uint32_t end = (t + 1) * 1024 < pr.n_points ? (t + 1) * 1024 : pr.n_points;
    double sum = 0.0;
    for (uint32_t j = t * 1024; j < end; ++j) {
        double w = wc.exp_kernel ? dffd_exp(-fabs(f->hit_r[j]) / wc.scale) : 1.0;
        const uint32_t p = f->order[j];
        if (pr.point_weights) w *= pr.point_weights[p];
        if (pr.point_normals && w != 0.0) {
            const double* np = pr.point_normals + 3 * (size_t)p;
            const double nn = (np[0] * np[0] + np[1] * np[1]) + np[2] * np[2];
            if (nn > 0.0) {
                double nf[3];
                const double len = facet_cross(f->verts, pr.b->triangles + 3 * (size_t)f->hit_tri[j], nf);
                const double c = (nf[0] * np[0] + nf[1] * np[1]) + nf[2] * np[2];
                // cos(angle) < cos_max, without dividing: c < cos_max |nf| |np|.
                if (!(len > 0.0) || c < pr.cos_max * len * sqrt(nn)) w = 0.0;
            }
        }
        f->hit_w[j] = w;
        sum += w;
    }
    wc.sums[t] = sum;
}

}  // namespace

dffd_status attach(FitRun& pr, bool refit) {
    dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    // The first pass builds the hierarchy; later passes (the same facets, moved) refit it.
    dffd_status st = refit ? dffd_closest_refit_parallel(&f->closest, f->verts, b->n_vertices, pr.attach_tri,
                                                         pr.n_attach_tri, pr.workers.par, pr.workers.count)
                           : dffd_closest_build_parallel(&f->closest, f->verts, b->n_vertices, pr.attach_tri,
                                                         pr.n_attach_tri, pr.workers.par, pr.workers.count);
    f->warm_facets = 0;
    if (st != DFFD_OK) return st;
    const Attractors source{&pr};
    const Pass<Attractors> pass{&f->closest, f->verts, pr.attach_tri, 1.0 / f->L, &source,
                                PassBuffers{f->batch_q, f->batch_hint, f->batch_slot, f->batch_hit, f->worker_status,
                                            f->workers},
                                pr.n_points, kPassBatch};
    st = run_pass(pr.workers, pass, attach_task);
    if (st == DFFD_OK) {
        f->warm_points = pr.n_given;
        f->warm_kept = pr.n_points;
        f->warm_isolated_factor = pr.isolated_factor;
        f->warm_isolated_k = pr.isolated_k;
        f->warm_facets = pr.n_attach_tri;
        f->warm_vertices = b->n_vertices;
    }
    return st;
}

bool warm_usable(const FitRun& pr) {
    const dffd_fit_work* f = pr.w;
    return f->warm_facets && f->warm_facets == pr.n_attach_tri && f->warm_points == pr.n_given &&
           f->warm_isolated_factor == pr.isolated_factor && f->warm_isolated_k == pr.isolated_k &&
           f->warm_vertices == pr.b->n_vertices;
}

// f->order: the attractors in Morton order (spatial_sort.h), so that consecutive queries are
// close in space (f->hit_tri and f->sort_tmp are the sort's scratch); no hints yet.
void start_attachments(dffd_fit_work* f, const double* points, uint32_t n) {
    morton_order_3d(points, n, f->order, f->hit_tri, f->sort_tmp, f->sort_tmp + n);
    for (uint32_t j = 0; j < n; ++j) f->hit_tri[j] = kNone;
}

void distance_figures(dffd_fit_work* f, uint32_t n, double* median, double* rms) {
    if (n == 0) {
        *median = *rms = 0.0;
        return;
    }
    double ss = 0.0;
    for (uint32_t j = 0; j < n; ++j) ss += f->dist[j] * f->dist[j];
    *rms = sqrt(ss / n);
    *median = median_lower(f->dist, n);
}

double set_weights(FitRun& pr, double median, bool first) {
    dffd_fit_work* f = pr.w;
    const uint32_t n = pr.n_points;
    double scale = median > 0.0 ? median / f->L : 0.0;
    if (pr.kernel == DFFD_FIT_KERNEL_ROBUST) {
        if (first) pr.scale_floor = pr.floor_factor * scale;
        // sigma = 1.4826 MAD of the signed residuals (hit_w is the scratch until the weights).
        double sigma = 0.0;
        if (n) {
            for (uint32_t j = 0; j < n; ++j) f->hit_w[j] = f->hit_r[j];
            const double mid = median_lower(f->hit_w, n);
            for (uint32_t j = 0; j < n; ++j) f->hit_w[j] = fabs(f->hit_r[j] - mid);
            sigma = 1.4826 * median_lower(f->hit_w, n);
        }
        scale = fmax(pr.mad_factor * sigma, pr.scale_floor);
    }
    const uint32_t tasks = (n + 1023) / 1024;
    WeightCtx wc{&pr, scale, pr.kernel != DFFD_FIT_KERNEL_NONE && scale > 0.0, f->weight_sums};
    run_tasks(pr.workers, tasks, weight_range, &wc);
    double sum = 0.0;
    for (uint32_t t = 0; t < tasks; ++t) sum += f->weight_sums[t];
    return n ? sum / n : 0.0;
}

namespace {
bool turned_over(const FitRun& pr, const uint32_t* tri) {
    double n0[3], n1[3];
    if (!(facet_cross(pr.fold_rest, tri, n0) > 0.0)) return false;  // no normal at rest either
    facet_cross(pr.w->verts, tri, n1);
    return !((n0[0] * n1[0] + n0[1] * n1[1]) + n0[2] * n1[2] > 0.0);
}
}  // namespace

uint32_t inverted_triangles(const FitRun& pr, bool mark) {
    const dffd_binding* b = pr.b;
    uint32_t bad = 0;
    for (uint32_t t = 0; t < b->n_triangles; ++t) {
        const bool over = turned_over(pr, b->triangles + 3 * (size_t)t);
        bad += over;
        if (mark) pr.w->folded[t] = over;
    }
    return bad;
}

uint32_t new_folds(const FitRun& pr, bool mark_hot) {
    const dffd_binding* b = pr.b;
    dffd_fit_work* f = pr.w;
    if (mark_hot) memset(f->ctrl_hot, 0, pr.m);
    uint32_t bad = 0;
    for (uint32_t t = 0; t < b->n_triangles; ++t) {
        const uint32_t* tri = b->triangles + 3 * (size_t)t;
        if (f->folded[t] || !turned_over(pr, tri)) continue;
        ++bad;
        if (mark_hot)
            for (int c = 0; c < 3; ++c)
                for (uint32_t e = b->row_start[tri[c]]; e < b->row_start[tri[c] + 1]; ++e)
                    if (b->col[e] < pr.m) f->ctrl_hot[b->col[e]] = 1;
    }
    return bad;
}

void final_distances(dffd_fit_work* f, uint32_t n, double* mean, double* p90, double* p95, double* max) {
    *mean = *p90 = *p95 = *max = 0.0;
    if (n == 0) return;
    double s = 0.0, mx = 0.0;
    for (uint32_t j = 0; j < n; ++j) {
        s += f->dist[j];
        mx = fmax(mx, f->dist[j]);
    }
    *mean = s / n;
    *max = mx;
    *p95 = select_kth(f->dist, n, (uint32_t)(((uint64_t)(n - 1) * 95) / 100));
    *p90 = select_kth(f->dist, n, (uint32_t)(((uint64_t)(n - 1) * 90) / 100));
}

}  // namespace fit
}  // namespace dffd
