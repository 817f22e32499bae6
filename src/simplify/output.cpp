// dffd: the control mesh's output (see src/simplify/simplify_internal.h): compacted, in the
// caller's coordinates, with each output vertex's error and nearest input vertex.
#include "simplify_internal.h"

#include <math.h>

#include "dffd/detmath.h"

namespace dffd {
namespace simplify_detail {

namespace {

// In-place heapsort of the vertex ids in order[0..n) by (x, id): no recursion, no memory.
void sort_by_x(uint32_t* order, uint32_t n, const double* xyz) {
    auto less = [xyz](uint32_t i, uint32_t j) {
        const double xi = xyz[3 * (size_t)i], xj = xyz[3 * (size_t)j];
        return xi < xj || (xi == xj && i < j);
    };
    auto sift = [&](uint32_t i, uint32_t m) {
        const uint32_t e = order[i];
        for (;;) {
            const uint64_t l = 2ull * i + 1;
            if (l >= m) break;
            uint32_t c = (uint32_t)l;
            if (c + 1 < m && less(order[c], order[c + 1])) ++c;
            if (!less(e, order[c])) break;
            order[i] = order[c];
            i = c;
        }
        order[i] = e;
    };
    for (uint32_t i = n / 2; i-- > 0;) sift(i, n);
    for (uint32_t m = n; m-- > 1;) {
        const uint32_t t = order[0];
        order[0] = order[m];
        order[m] = t;
        sift(0, m);
    }
}

// Nearest vertex of order[0..n) (sorted by x) to q: scan outwards from q's x until the gap in x
// alone exceeds the best distance. Ties go to the lower id.
uint32_t nearest_vertex(const uint32_t* order, uint32_t n, const double* xyz, const double* q) {
    uint32_t lo = 0, hi = n;
    while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (xyz[3 * (size_t)order[mid]] < q[0])
            lo = mid + 1;
        else
            hi = mid;
    }
    uint32_t best = kNone;
    double best_d = 0.0;
    auto consider = [&](uint32_t v) {
        const double* p = xyz + 3 * (size_t)v;
        double d[3];
        sub3(p, q, d);
        const double dd = dot3(d, d);
        if (best == kNone || dd < best_d || (dd == best_d && v < best)) {
            best = v;
            best_d = dd;
        }
    };
    uint32_t r = lo, l = lo;
    for (;;) {
        bool moved = false;
        if (r < n) {
            const double dx = xyz[3 * (size_t)order[r]] - q[0];
            if (best == kNone || dx * dx <= best_d) {
                consider(order[r++]);
                moved = true;
            } else {
                r = n;
            }
        }
        if (l > 0) {
            const double dx = q[0] - xyz[3 * (size_t)order[l - 1]];
            if (best == kNone || dx * dx <= best_d) {
                consider(order[--l]);
                moved = true;
            } else {
                l = 0;
            }
        }
        if (!moved) break;
    }
    return best;
}

}  // namespace

// Compacted output in the caller's coordinates, errors, angles, nearest input vertices.
void write_output(dffd_simplify* s, const double* xyz) {
    dffd_simplify_report& rep = s->report;
    uint32_t* remap = s->mark;  // the stamps are not needed any more in this run
    uint32_t nv = 0;
    double err_sum = 0.0, err_max = 0.0;
    uint32_t boundary = 0;
    for (uint32_t v = 0; v < s->n_vertices; ++v) {
        if (!(s->vflags[v] & kAlive)) {
            remap[v] = kNone;
            continue;
        }
        remap[v] = nv;
        const double* p = P(s, v);
        const uint32_t o = s->origin[v];
        for (int k = 0; k < 3; ++k)
            s->out_xyz[3 * (size_t)nv + k] =
                o != kNone ? xyz[3 * (size_t)o + k] : p[k] * s->scale + s->centre[k];
        const double* q = Qv(s, v);
        const double e = q[10] > 0.0 ? sqrt(q_eval(q, p) / q[10]) * s->scale : 0.0;
        s->out_error[nv] = e;
        err_sum += e;
        if (e > err_max) err_max = e;
        if (s->vflags[v] & kBoundary) ++boundary;
        ++nv;
    }
    uint32_t nt = 0;
    double sin_min = 1.0;
    for (uint32_t t = 0; t < s->n_triangles; ++t) {
        if (!s->falive[t]) continue;
        const uint32_t* v = s->tri + 3 * (size_t)t;
        for (int k = 0; k < 3; ++k) s->out_tri[3 * (size_t)nt + k] = remap[v[k]];
        const double sn = sin_min_angle(P(s, v[0]), P(s, v[1]), P(s, v[2]));
        if (sn < sin_min) sin_min = sn;
        ++nt;
    }
    // Nearest input vertex: the used input vertices sorted by x.
    uint32_t n_used = 0;
    for (uint32_t v = 0; v < s->n_vertices; ++v)
        if (s->version[v] != kNone) s->list[n_used++] = v;  // version == kNone marks unused
    sort_by_x(s->list, n_used, xyz);
    for (uint32_t i = 0; i < nv; ++i)
        s->out_source[i] = nearest_vertex(s->list, n_used, xyz, s->out_xyz + 3 * (size_t)i);
    s->n_out_vertices = nv;
    s->n_out_triangles = nt;
    rep.vertices_out = nv;
    rep.triangles_out = nt;
    rep.boundary_vertices_out = boundary;
    rep.max_error = err_max;
    rep.mean_error = nv ? err_sum / nv : 0.0;
    rep.min_angle_out_deg = dffd_asin(sin_min) * (180.0 / kPi);
}

}  // namespace simplify_detail
}  // namespace dffd
