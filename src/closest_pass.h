// dffd internal: one batched closest-point pass over a set of query points, and the residual of
// each answer. The fit's attachments (src/fit/attach.cpp) and ICP's matches (align_icp.cpp) are
// both this pass: the queries in the callers' Morton order, in ranges (one task a range, on the
// workers or inline: tasks.h), each range's queries in batches of up to kPassBatch
// (dffd_closest_query_batch: packets), every answer with its residual by the fit's rule.
#ifndef DFFD_CLOSEST_PASS_H
#define DFFD_CLOSEST_PASS_H

#include <math.h>
#include <stdint.h>

#include "dffd/closest.h"
#include "tasks.h"

namespace dffd {

constexpr uint32_t kPassBatch = 64;  // closest-point queries per batch

// The cross product of triangle tri's edges (p1 - p0) x (p2 - p0), vertices in xyz, into c; its
// length.
inline double facet_cross(const double* xyz, const uint32_t* tri, double c[3]) {
    const double* p0 = xyz + 3 * (size_t)tri[0];
    const double* p1 = xyz + 3 * (size_t)tri[1];
    const double* p2 = xyz + 3 * (size_t)tri[2];
    const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    c[0] = e1[1] * e2[2] - e1[2] * e2[1];
    c[1] = e1[2] * e2[0] - e1[0] * e2[2];
    c[2] = e1[0] * e2[1] - e1[1] * e2[0];
    return sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
}

// An answer's residual (the fit's rule, fit.h): on a face of a facet with a normal, the signed
// distance to the facet's plane along its unit normal (face = 1); on an edge or a vertex, or on a
// facet without a normal, the distance itself along the unit direction to the point; at zero
// distance there, the facet's normal (or zero) and 0. In units of 1 / inv: d = (x - point) inv.
struct Residual {
    double n[3];
    double r;
    uint8_t face;
};

inline void residual_of(const double* x, const dffd_closest_hit& hit, const double* xyz, const uint32_t* triangles,
                        double inv, Residual* out) {
    const double d[3] = {(x[0] - hit.point[0]) * inv, (x[1] - hit.point[1]) * inv, (x[2] - hit.point[2]) * inv};
    double nf[3];
    const double len = facet_cross(xyz, triangles + 3 * (size_t)hit.triangle, nf);
    const bool has_normal = len > 0.0 && isfinite(len);
    if (has_normal)
        for (int a = 0; a < 3; ++a) nf[a] /= len;
    if (hit.feature == DFFD_CLOSEST_FACE && has_normal) {
        out->face = 1;
        for (int a = 0; a < 3; ++a) out->n[a] = nf[a];
        out->r = (d[0] * nf[0] + d[1] * nf[1]) + d[2] * nf[2];
        return;
    }
    out->face = 0;
    const double dn = sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]);
    if (dn > 0.0) {
        for (int a = 0; a < 3; ++a) out->n[a] = d[a] / dn;
        out->r = dn;
    } else {
        for (int a = 0; a < 3; ++a) out->n[a] = has_normal ? nf[a] : 0.0;
        out->r = 0.0;
    }
}

// A caller's per-worker batch buffers (kPassBatch entries a worker) and the workers' statuses.
struct PassBuffers {
    double* q;              // 3 per entry: the queries' points
    uint32_t* hint;         // their hints
    uint32_t* slot;         // their positions in the pass
    dffd_closest_hit* hit;  // the answers
    dffd_status* status;    // per worker
    uint32_t workers;       // the workers the buffers are for
};

// A pass over positions 0 .. n - 1, in ranges of `span` positions (task t: [t span, (t + 1) span)).
// Source::query(p, x, &hint) says whether position p is queried and gives its point and hint;
// Source::store(p, x, hit, residual) takes its answer. Each range's stores write only what its
// positions own, so the result does not depend on the workers.
template <class Source>
struct Pass {
    const dffd_closest* closest;  // built from xyz and triangles
    const double* xyz;
    const uint32_t* triangles;
    double inv;  // the residuals' unit is 1 / inv
    const Source* source;
    PassBuffers buf;
    uint32_t n;
    uint64_t span;
};

template <class Source>
void pass_task(void* ctx, uint32_t t, uint32_t w) {
    const Pass<Source>& ps = *(const Pass<Source>*)ctx;
    double* bq = ps.buf.q + 3 * (size_t)kPassBatch * w;
    uint32_t* bh = ps.buf.hint + (size_t)kPassBatch * w;
    uint32_t* bs = ps.buf.slot + (size_t)kPassBatch * w;
    dffd_closest_hit* hits = ps.buf.hit + (size_t)kPassBatch * w;
    const uint64_t p0 = (uint64_t)t * ps.span;
    const uint64_t p1 = p0 + ps.span < ps.n ? p0 + ps.span : ps.n;
    uint32_t nb = 0;
    for (uint64_t p = p0; p <= p1; ++p) {
        if (p < p1) {
            if (!ps.source->query((uint32_t)p, bq + 3 * (size_t)nb, bh + nb)) continue;
            bs[nb++] = (uint32_t)p;
            if (nb < kPassBatch) continue;
        }
        if (nb == 0) break;
        const dffd_status st = dffd_closest_query_batch(ps.closest, nb, bq, bh, hits, nullptr);
        if (st != DFFD_OK) {
            ps.buf.status[w] = st;
            return;
        }
        for (uint32_t k = 0; k < nb; ++k) {
            Residual r;
            residual_of(bq + 3 * (size_t)k, hits[k], ps.xyz, ps.triangles, ps.inv, &r);
            ps.source->store(bs[k], bq + 3 * (size_t)k, hits[k], r);
        }
        nb = 0;
    }
}

// Runs the pass on the workers (or inline); the first failing worker's status. task: the caller's
// named task that calls pass_task<Source> (a plain function, so that tools/stack_report.sh, which
// charges every indirect call with the deepest task, counts it as one).
template <class Source>
dffd_status run_pass(const Workers& workers, const Pass<Source>& ps, dffd_task_fn task) {
    for (uint32_t k = 0; k < ps.buf.workers; ++k) ps.buf.status[k] = DFFD_OK;
    const uint32_t tasks = (uint32_t)(((uint64_t)ps.n + ps.span - 1) / ps.span);
    run_tasks(workers, tasks, task, (void*)&ps);
    for (uint32_t k = 0; k < ps.buf.workers; ++k)
        if (ps.buf.status[k] != DFFD_OK) return ps.buf.status[k];
    return DFFD_OK;
}

}  // namespace dffd

#endif
