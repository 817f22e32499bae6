// dffd: the fit's attachments: every attractor's closest facet of the current model, its residual
// direction and residual, its distance, and the robust weights (see fit_internal.h).
#include "fit_internal.h"

#include <math.h>
#include <string.h>

#include "dffd/detmath.h"
#include "sort_internal.h"
#include "spatial_sort.h"

namespace dffd {
namespace fit {

namespace {

// One batch of attractors (task t: positions t kBatch .. in f->order) attached to their closest
// facets of the current model; worker w's batch scratch. The per-attractor arrays (hit_*, dist)
// are indexed by Morton position q (attractor f->order[q]): each task writes one contiguous range
// of them (written at the attractors' own indices, two workers' scattered writes shared cache
// lines and slowed both).
void attach_batch(void* ctx, uint32_t t, uint32_t w) {
    const FitRun& pr = *(const FitRun*)ctx;
    dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    const double inv = 1.0 / f->L;
    const uint32_t q0 = t * kBatch;
    const uint32_t cnt = pr.n_points - q0 < kBatch ? pr.n_points - q0 : kBatch;
    double* bq = f->batch_q + 3 * (size_t)kBatch * w;
    uint32_t* bh = f->batch_hint + (size_t)kBatch * w;
    dffd_closest_hit* hits = f->batch_hit + (size_t)kBatch * w;
    for (uint32_t k = 0; k < cnt; ++k) {
        memcpy(bq + 3 * (size_t)k, pr.points + 3 * (size_t)f->order[q0 + k], 3 * sizeof(double));
        bh[k] = f->hit_tri[q0 + k];
    }
    const dffd_status st = dffd_closest_query_batch(&f->closest, cnt, bq, bh, hits, nullptr);
    if (st != DFFD_OK) {
        f->worker_status[w] = st;
        return;
    }
    for (uint32_t k = 0; k < cnt; ++k) {
        const uint32_t j = q0 + k;  // the attachment's entries: Morton position, not input index
        const dffd_closest_hit& hit = hits[k];
        f->hit_tri[j] = hit.triangle;
        double* beta = f->hit_bary + 3 * (size_t)j;
        beta[0] = hit.bary[0];
        beta[1] = hit.bary[1];
        beta[2] = hit.bary[2];
        const double* x = bq + 3 * (size_t)k;
        const double d[3] = {(x[0] - hit.point[0]) * inv, (x[1] - hit.point[1]) * inv, (x[2] - hit.point[2]) * inv};
        f->dist[j] = sqrt(hit.dist2);
        double* n = f->hit_n + 3 * (size_t)j;
        // The facet's unit normal.
        const uint32_t* tri = b->triangles + 3 * (size_t)hit.triangle;
        const double* p0 = f->verts + 3 * (size_t)tri[0];
        const double* p1 = f->verts + 3 * (size_t)tri[1];
        const double* p2 = f->verts + 3 * (size_t)tri[2];
        const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
        const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        double nf[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        const double len = sqrt(nf[0] * nf[0] + nf[1] * nf[1] + nf[2] * nf[2]);
        const bool has_normal = len > 0.0 && isfinite(len);
        if (has_normal)
            for (int a = 0; a < 3; ++a) nf[a] /= len;
        if (hit.feature == DFFD_CLOSEST_FACE && has_normal) {
            // Signed distance to the facet's plane: the orthogonal distance of the paper.
            f->hit_face[j] = 1;
            n[0] = nf[0];
            n[1] = nf[1];
            n[2] = nf[2];
            f->hit_r[j] = (d[0] * nf[0] + d[1] * nf[1]) + d[2] * nf[2];
        } else {
            // On an edge or a vertex: the distance itself, along the direction to the point.
            f->hit_face[j] = 0;
            const double dn = sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]);
            if (dn > 0.0) {
                n[0] = d[0] / dn;
                n[1] = d[1] / dn;
                n[2] = d[2] / dn;
                f->hit_r[j] = dn;
            } else {
                n[0] = has_normal ? nf[0] : 0.0;
                n[1] = has_normal ? nf[1] : 0.0;
                n[2] = has_normal ? nf[2] : 0.0;
                f->hit_r[j] = 0.0;
            }
        }
    }
}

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

// Attach every attractor to its closest facet of the current model (f->verts), with residual
// direction, normalised residual, distance (input units) into f->dist. The queries go in the
// points' Morton order (f->order, made once per fit), in batches, one task per batch.
dffd_status attach(FitRun& pr, bool refit) {
    dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    // The first pass builds the hierarchy; later passes (the same facets, moved) refit it.
    dffd_status st = refit ? dffd_closest_refit_parallel(&f->closest, f->verts, b->n_vertices, b->triangles,
                                                         b->n_triangles, pr.workers.par, pr.workers.count)
                           : dffd_closest_build_parallel(&f->closest, f->verts, b->n_vertices, b->triangles,
                                                         b->n_triangles, pr.workers.par, pr.workers.count);
    if (st != DFFD_OK) return st;
    for (uint32_t w = 0; w < f->workers; ++w) f->worker_status[w] = DFFD_OK;
    run_tasks(pr.workers, (pr.n_points + kBatch - 1) / kBatch, attach_batch, &pr);
    for (uint32_t w = 0; w < f->workers; ++w)
        if (f->worker_status[w] != DFFD_OK) return f->worker_status[w];
    return DFFD_OK;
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
