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
        *hint = f->hit_tri[q];
        return true;
    }

    void store(uint32_t q, const double*, const dffd_closest_hit& hit, const Residual& res) const {
        dffd_fit_work* f = pr->w;
        f->hit_tri[q] = hit.triangle;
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

// The robust weights w = exp(-|r| / (median / L)) (or 1), in tasks of 1024 attractors.
struct WeightCtx {
    const FitRun* pr;
    double scale;  // median distance, normalised
    bool exp_kernel;
};

void weight_range(void* ctx, uint32_t t, uint32_t) {
    const WeightCtx& wc = *(const WeightCtx*)ctx;
    dffd_fit_work* f = wc.pr->w;
    const uint32_t end = (t + 1) * 1024 < wc.pr->n_points ? (t + 1) * 1024 : wc.pr->n_points;
    for (uint32_t j = t * 1024; j < end; ++j)
        f->hit_w[j] = wc.exp_kernel ? dffd_exp(-fabs(f->hit_r[j]) / wc.scale) : 1.0;
}

}  // namespace

dffd_status attach(FitRun& pr, bool refit) {
    dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    // The first pass builds the hierarchy; later passes (the same facets, moved) refit it.
    dffd_status st = refit ? dffd_closest_refit_parallel(&f->closest, f->verts, b->n_vertices, b->triangles,
                                                         b->n_triangles, pr.workers.par, pr.workers.count)
                           : dffd_closest_build_parallel(&f->closest, f->verts, b->n_vertices, b->triangles,
                                                         b->n_triangles, pr.workers.par, pr.workers.count);
    if (st != DFFD_OK) return st;
    const Attractors source{&pr};
    const Pass<Attractors> pass{&f->closest, f->verts, b->triangles, 1.0 / f->L, &source,
                                PassBuffers{f->batch_q, f->batch_hint, f->batch_slot, f->batch_hit, f->worker_status,
                                            f->workers},
                                pr.n_points, kPassBatch};
    return run_pass(pr.workers, pass, attach_task);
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

void set_weights(const FitRun& pr, uint32_t kernel, double median) {
    const double scale = median > 0.0 ? median / pr.w->L : 0.0;
    WeightCtx wc{&pr, scale, kernel == DFFD_FIT_KERNEL_EXP && scale > 0.0};
    run_tasks(pr.workers, (pr.n_points + 1023) / 1024, weight_range, &wc);
}

}  // namespace fit
}  // namespace dffd
