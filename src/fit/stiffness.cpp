// dffd: the cotangent stiffness of the control mesh, the fit's regulariser (see fit_internal.h).
#include "fit_internal.h"

#include <math.h>
#include <string.h>

#include "sort_internal.h"

namespace dffd {
namespace fit {

namespace {

// The stiffness matrix's terms (dffd_stiffness), handed to add(row, column, value) in a fixed
// order: every entry is the same sum whichever storage adds them up.
template <class Add>
dffd_status stiffness_terms(const double* xyz, uint32_t m, const uint32_t* triangles, uint32_t nt,
                            uint32_t* n_degenerate, uint32_t* first_degenerate, Add add) {
    uint32_t bad = 0, first = kNone;
    double mean_area = 0.0;
    for (uint32_t t = 0; t < nt; ++t) {
        const uint32_t* v = triangles + 3 * (size_t)t;
        if (v[0] >= m || v[1] >= m || v[2] >= m) return DFFD_ERR_INVALID_ARGUMENT;
        const double* a = xyz + 3 * (size_t)v[0];
        const double* b = xyz + 3 * (size_t)v[1];
        const double* c = xyz + 3 * (size_t)v[2];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        mean_area += 0.5 * sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
    }
    if (nt) mean_area /= nt;
    for (uint32_t t = 0; t < nt; ++t) {
        const uint32_t* v = triangles + 3 * (size_t)t;
        const double* p[3] = {xyz + 3 * (size_t)v[0], xyz + 3 * (size_t)v[1], xyz + 3 * (size_t)v[2]};
        // Element matrix: K_e = 1/2 [cot at the opposite vertex] on each edge (cotangent form of
        // the integral of |grad s|^2 over the triangle for s linear).
        const double e1[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
        const double e2[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
        const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        const double twice_area = sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        if (!(twice_area > 2e-12 * mean_area) || v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
            if (first == kNone) first = t;
            ++bad;
            continue;
        }
        for (int i = 0; i < 3; ++i) {
            const int j = (i + 1) % 3, k = (i + 2) % 3;
            // cot of the angle at vertex i = (pj - pi).(pk - pi) / (2 area)
            const double u[3] = {p[j][0] - p[i][0], p[j][1] - p[i][1], p[j][2] - p[i][2]};
            const double w[3] = {p[k][0] - p[i][0], p[k][1] - p[i][1], p[k][2] - p[i][2]};
            const double cot = ((u[0] * w[0] + u[1] * w[1]) + u[2] * w[2]) / twice_area;
            // the edge (j, k) opposite vertex i
            const double h = 0.5 * cot;
            add(t, v[j], v[j], h);
            add(t, v[k], v[k], h);
            add(t, v[j], v[k], -h);
            add(t, v[k], v[j], -h);
        }
    }
    if (n_degenerate) *n_degenerate = bad;
    if (first_degenerate) *first_degenerate = first == kNone ? 0 : first;
    if (nt && bad == nt) return DFFD_ERR_DEGENERATE;
    return DFFD_OK;
}

}  // namespace

// f->k_val over the pattern k_start / k_col: the terms of dffd_stiffness, each control triangle's
// times scale[t] (NULL: as they are).
static dffd_status stiffness_values(dffd_fit_work* f, const double* xyz, uint32_t m, const uint32_t* tri, uint32_t nt,
                             const double* scale, uint32_t* n_degenerate, uint32_t* first_degenerate) {
    for (uint32_t e = 0; e < f->k_start[m]; ++e) f->k_val[e] = 0.0;
    return stiffness_terms(xyz, m, tri, nt, n_degenerate, first_degenerate,
                           [&](uint32_t t, uint32_t r, uint32_t c, double v) {
                               uint32_t e = f->k_start[r];
                               while (f->k_col[e] != c) ++e;  // in the pattern by construction
                               f->k_val[e] += scale ? scale[t] * v : v;
                           });
}

// f->k_start, k_col, k_val for the control triangles (none: K = 0, no entries). Uses f->ctrl_scratch
// as scratch.
dffd_status sparse_stiffness(dffd_fit_work* f, const double* xyz, uint32_t m, const uint32_t* tri, uint32_t nt,
                             uint32_t* n_degenerate, uint32_t* first_degenerate) {
    *n_degenerate = 0;
    *first_degenerate = 0;
    if (nt == 0) {
        memset(f->k_start, 0, sizeof(uint32_t) * ((size_t)m + 1));
        return DFFD_OK;
    }
    for (size_t q = 0; q < 3 * (size_t)nt; ++q)
        if (tri[q] >= m) return DFFD_ERR_INVALID_ARGUMENT;
    // Row sizes with repeats (the diagonal, two neighbours per corner of each triangle), then
    // each row's columns sorted, repeats dropped, the rows packed.
    uint32_t* cur = f->ctrl_scratch;
    for (uint32_t i = 0; i < m; ++i) cur[i] = 1;
    for (size_t q = 0; q < 3 * (size_t)nt; ++q) cur[tri[q]] += 2;
    uint32_t total = 0;
    for (uint32_t i = 0; i < m; ++i) {
        f->k_start[i] = total;
        total += cur[i];
        cur[i] = f->k_start[i];
    }
    f->k_start[m] = total;
    for (uint32_t i = 0; i < m; ++i) f->k_col[cur[i]++] = i;
    for (uint32_t t = 0; t < nt; ++t)
        for (int c = 0; c < 3; ++c) {
            const uint32_t v = tri[3 * (size_t)t + c];
            f->k_col[cur[v]++] = tri[3 * (size_t)t + (c + 1) % 3];
            f->k_col[cur[v]++] = tri[3 * (size_t)t + (c + 2) % 3];
        }
    uint32_t out = 0;
    for (uint32_t i = 0; i < m; ++i) {
        const uint32_t b0 = f->k_start[i], b1 = f->k_start[i + 1];
        dffd::heap_sort_u32(f->k_col + b0, b1 - b0);
        f->k_start[i] = out;
        for (uint32_t e = b0; e < b1; ++e)
            if (e == b0 || f->k_col[e] != f->k_col[e - 1]) f->k_col[out++] = f->k_col[e];
    }
    f->k_start[m] = out;
    return stiffness_values(f, xyz, m, tri, nt, nullptr, n_degenerate, first_degenerate);
}

void scaled_stiffness(dffd_fit_work* f, const double* xyz, uint32_t m, const uint32_t* tri, uint32_t nt,
                      const double* scale) {
    uint32_t bad, first;
    stiffness_values(f, xyz, m, tri, nt, scale, &bad, &first);
}

// Stiffness energy lambda / 2 sum_axis S^T K S; gradient (lambda K kron I) S added to g.
double regulariser(const FitRun& pr, const double* S, double* gout) {
    const dffd_fit_work* f = pr.w;
    const uint32_t m = pr.m;
    double e = 0.0;
    for (uint32_t i = 0; i < m; ++i) {
        double ks[3] = {0.0, 0.0, 0.0};
        for (uint32_t q = f->k_start[i]; q < f->k_start[i + 1]; ++q) {
            const double kv = f->k_val[q];
            const uint32_t k = f->k_col[q];
            if (kv == 0.0) continue;
            ks[0] += kv * S[3 * k];
            ks[1] += kv * S[3 * k + 1];
            ks[2] += kv * S[3 * k + 2];
        }
        e += (S[3 * i] * ks[0] + S[3 * i + 1] * ks[1]) + S[3 * i + 2] * ks[2];
        if (gout)
            for (int a = 0; a < 3; ++a) gout[3 * i + a] += pr.lambda * ks[a];
    }
    return 0.5 * pr.lambda * e;
}

void add_stiffness(const FitRun& pr, double* A) {
    const dffd_fit_work* f = pr.w;
    for (uint32_t i = 0; i < pr.m; ++i)
        for (uint32_t e = f->k_start[i]; e < f->k_start[i + 1]; ++e) {
            const uint32_t k = f->k_col[e];
            const double kv = pr.lambda * f->k_val[e];
            const uint32_t I = f->pos[i], J = f->pos[k];
            if (kv == 0.0 || J > I) continue;
            for (int a = 0; a < 3; ++a) A[at(f, 3 * I + a, 3 * J + a)] += kv;
        }
}

}  // namespace fit
}  // namespace dffd

using namespace dffd::fit;

extern "C" {

dffd_status dffd_stiffness(const double* xyz, uint32_t m, const uint32_t* triangles, uint32_t nt,
                           double* K, uint32_t* n_degenerate, uint32_t* first_degenerate) {
    if (!xyz || !K || (!triangles && nt)) return DFFD_ERR_INVALID_ARGUMENT;
    memset(K, 0, sizeof(double) * (size_t)m * m);
    return stiffness_terms(xyz, m, triangles, nt, n_degenerate, first_degenerate,
                           [&](uint32_t, uint32_t r, uint32_t c, double v) { K[(size_t)r * m + c] += v; });
}

}  // extern "C"
