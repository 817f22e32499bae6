// dffd: the least-squares DFFD fit (see include/dffd/fit.h for the cost and the method).
#include "dffd/fit.h"
#include "dffd/detmath.h"

#include "deform.h"
#include "sort_internal.h"
#include "spatial_sort.h"
#include "tasks.h"

#include <math.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace {

constexpr uint32_t kNone = 0xffffffffu;
constexpr uint32_t kBatch = 64;  // closest-point queries per batch
constexpr uint32_t kMaxWorkers = 256;
// From this many controls on, the factorisation is reordered (order_controls) and the passes
// over the matrices go to the workers (for_rows).
constexpr uint32_t kEnvelopeMin = 128;

struct Layout {
    size_t n3;  // 3 * max_controls
};

bool limits_valid(const dffd_fit_limits* l) {
    return l && l->max_vertices >= 3 && l->max_triangles >= 1 && l->max_controls >= 4 &&
           l->max_controls <= 4096 && l->max_vertices < (1u << 30) && l->max_triangles < (1u << 30) &&
           l->max_observations < (1u << 30) && l->max_observations2d < (1u << 30) &&
           l->max_cameras < (1u << 20) && l->max_control_triangles < (1u << 30) && l->max_workers <= kMaxWorkers;
}

inline uint32_t workers_of(const dffd_fit_limits* l) { return l->max_workers > 1 ? l->max_workers : 1; }

dffd_status layout(dffd_fit* f, dffd_arena* a, const dffd_fit_limits* l) {
    dffd_closest_limits cl{l->max_vertices, l->max_triangles};
    dffd_status st = dffd_closest_init(&f->closest, a, &cl);
    if (st != DFFD_OK) return st;
    const size_t n3 = 3 * (size_t)l->max_controls;
    const size_t no = l->max_observations;
    const size_t nw = workers_of(l);
    f->workers = (uint32_t)nw;
    void* p = nullptr;
#define DFFD_CARVE(field, type, count)                                                  \
    st = dffd_arena_carve(a, sizeof(type) * (size_t)(count), alignof(type) < 8 ? 8 : alignof(type), &p); \
    if (st != DFFD_OK) return st;                                                       \
    f->field = (type*)p;
    DFFD_CARVE(verts, double, 3 * (size_t)l->max_vertices);
    DFFD_CARVE(state, double, n3);
    DFFD_CARVE(trial, double, n3);
    // The matrices: 9 doubles a block at most (a block row I of width w holds 9 w - 3 entries).
    const uint64_t full = (uint64_t)l->max_controls * ((uint64_t)l->max_controls + 1) / 2;
    f->cap_blocks = l->max_envelope_blocks && l->max_envelope_blocks < full ? l->max_envelope_blocks : full;
    if (f->cap_blocks > (uint64_t)SIZE_MAX / 72) return DFFD_ERR_CAPACITY;
    DFFD_CARVE(H, double, 9 * (size_t)f->cap_blocks);
    DFFD_CARVE(A, double, 9 * (size_t)f->cap_blocks);
    DFFD_CARVE(row_off, uint64_t, n3 + 1);
    DFFD_CARVE(block_off, uint64_t, (size_t)l->max_controls + 1);
    DFFD_CARVE(bfirst, uint32_t, l->max_controls);
    DFFD_CARVE(cover_end, uint32_t, n3);
    DFFD_CARVE(gpos, uint32_t, (size_t)l->max_controls * nw);
    DFFD_CARVE(gbase, uint64_t, (size_t)l->max_controls * nw);
    DFFD_CARVE(dperm, double, n3);
    DFFD_CARVE(b, double, n3);
    DFFD_CARVE(g, double, n3);
    DFFD_CARVE(step, double, n3);
    DFFD_CARVE(k_start, uint32_t, (size_t)l->max_controls + 1);
    DFFD_CARVE(k_col, uint32_t, (size_t)l->max_controls + 6 * (size_t)l->max_control_triangles);
    DFFD_CARVE(k_val, double, (size_t)l->max_controls + 6 * (size_t)l->max_control_triangles);
    DFFD_CARVE(diag, double, n3);
    DFFD_CARVE(facet_m, double, 9 * (size_t)l->max_triangles);
    DFFD_CARVE(facet_list, uint32_t, l->max_triangles);
    DFFD_CARVE(facet_used, uint8_t, l->max_triangles);
    DFFD_CARVE(hit_tri, uint32_t, no);
    DFFD_CARVE(order, uint32_t, no);
    DFFD_CARVE(sort_tmp, uint32_t, 2 * no);
    DFFD_CARVE(batch_q, double, 3 * (size_t)kBatch * nw);
    DFFD_CARVE(batch_hint, uint32_t, kBatch * nw);
    DFFD_CARVE(batch_hit, dffd_closest_hit, kBatch * nw);
    DFFD_CARVE(worker_status, dffd_status, nw);
    DFFD_CARVE(bpart, double, 2 * n3);
    DFFD_CARVE(hit_face, uint8_t, no);
    DFFD_CARVE(hit_bary, double, 3 * no);
    DFFD_CARVE(hit_n, double, 3 * no);
    DFFD_CARVE(hit_r, double, no);
    DFFD_CARVE(hit_w, double, no);
    DFFD_CARVE(dist, double, no > l->max_vertices ? no : l->max_vertices);
    DFFD_CARVE(cam, double, 12 * (size_t)l->max_cameras);
    DFFD_CARVE(cam_scale, double, l->max_cameras);
    DFFD_CARVE(gsum, double, 3 * (size_t)l->max_controls * nw);
    DFFD_CARVE(gidx, uint32_t, (size_t)l->max_controls * nw);
    DFFD_CARVE(gmat, double, 3 * (size_t)l->max_controls * nw);
    DFFD_CARVE(perm, uint32_t, l->max_controls);
    DFFD_CARVE(pos, uint32_t, l->max_controls);
    DFFD_CARVE(degree, uint32_t, l->max_controls);
    DFFD_CARVE(fenv, uint32_t, n3);
    DFFD_CARVE(ptmp, double, n3);
    DFFD_CARVE(rowdot, double, n3);
    DFFD_CARVE(coupling, uint64_t, (size_t)l->max_controls * (((size_t)l->max_controls + 63) / 64));
#undef DFFD_CARVE
    return DFFD_OK;
}

// Entry (R, C), fenv[R] <= C <= R, of a matrix stored as H and A are (fit.h).
inline size_t at(const dffd_fit* f, uint32_t R, uint32_t C) { return (size_t)f->row_off[R] + (C - f->fenv[R]); }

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
            add(v[j], v[j], h);
            add(v[k], v[k], h);
            add(v[j], v[k], -h);
            add(v[k], v[j], -h);
        }
    }
    if (n_degenerate) *n_degenerate = bad;
    if (first_degenerate) *first_degenerate = first == kNone ? 0 : first;
    if (nt && bad == nt) return DFFD_ERR_DEGENERATE;
    return DFFD_OK;
}

// f->k_start, k_col, k_val for the control triangles (none: K = 0, no entries). Uses f->degree
// as scratch.
dffd_status sparse_stiffness(dffd_fit* f, const double* xyz, uint32_t m, const uint32_t* tri, uint32_t nt,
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
    uint32_t* cur = f->degree;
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
    for (uint32_t e = 0; e < out; ++e) f->k_val[e] = 0.0;
    const dffd_status st = stiffness_terms(xyz, m, tri, nt, n_degenerate, first_degenerate,
                                           [&](uint32_t r, uint32_t c, double v) {
                                               uint32_t e = f->k_start[r];
                                               while (f->k_col[e] != c) ++e;  // in the pattern by construction
                                               f->k_val[e] += v;
                                           });
    return st;
}

bool finite_all(const double* x, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(x[i])) return false;
    return true;
}

// ---------------------------------------------------------------------------------------------
// Dense symmetric solves: Cholesky of the lower triangle in place (row-major n x n), a fixed
// loop order (no reassociation: the same bits on every machine).
// A dot product in a fixed order (four running sums, then (s0 + s1) + (s2 + s3)): the same bits
// on every machine, and four independent chains instead of one.
inline double dot(const double* a, const double* b, uint32_t n) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    uint32_t p = 0;
    for (; p + 4 <= n; p += 4) {
        s0 += a[p] * b[p];
        s1 += a[p + 1] * b[p + 1];
        s2 += a[p + 2] * b[p + 2];
        s3 += a[p + 3] * b[p + 3];
    }
    for (; p < n; ++p) s0 += a[p] * b[p];
    return (s0 + s1) + (s2 + s3);
}

// Envelope (profile) Cholesky of the lower triangle in place: row i of A holds its entries from
// column env[i] (non-decreasing is not required; env[i] <= i) to the diagonal, and the factor L
// has no entry left of env[i] either (no fill outside the envelope). Only those entries are read
// or written. env = 0 everywhere is the dense factorisation. Entry (i, j), j < i, is
// (A_ij - dot(row i, row j over [lo, j))) / L_jj, lo = max(env[i], env[j]): it needs row i's
// entries left of j and row j up to its diagonal, nothing else.
//
// The columns go in panels of kPanel. For each panel, first (serially) the panel's own rows:
// their entries in the panel's columns, then their diagonals; then every later row's entries in
// the panel's columns, in column order, rows in groups of four (one task a group: dealt to the
// workers when there are some). Every entry is the same dot product whatever the order, so the
// same bits with any number of workers (and as the column-by-column loop this replaced); a
// panel is one hand-off to the workers instead of kPanel.
// Four dot products of a0 .. a3 with b, each exactly as dot() (the same four running sums, the
// same final adds): the same bits, with four times the independent chains (dot alone waits on
// its adds' latency).
inline void dot4(const double* a0, const double* a1, const double* a2, const double* a3, const double* b,
                 uint32_t n, double* out) {
    double s[4][4] = {{0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0}};
    const double* a[4] = {a0, a1, a2, a3};
    uint32_t p = 0;
#if defined(__SSE2__)
    // The running sums two to a register, lane by lane the same IEEE operations.
    __m128d x[4][2];
    for (int r = 0; r < 4; ++r) x[r][0] = x[r][1] = _mm_setzero_pd();
    for (; p + 4 <= n; p += 4) {
        const __m128d b0 = _mm_loadu_pd(b + p), b1 = _mm_loadu_pd(b + p + 2);
        for (int r = 0; r < 4; ++r) {
            x[r][0] = _mm_add_pd(x[r][0], _mm_mul_pd(_mm_loadu_pd(a[r] + p), b0));
            x[r][1] = _mm_add_pd(x[r][1], _mm_mul_pd(_mm_loadu_pd(a[r] + p + 2), b1));
        }
    }
    for (int r = 0; r < 4; ++r) {
        _mm_storeu_pd(s[r], x[r][0]);
        _mm_storeu_pd(s[r] + 2, x[r][1]);
    }
#else
    for (; p + 4 <= n; p += 4)
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) s[r][c] += a[r][p + c] * b[p + c];
#endif
    for (; p < n; ++p)
        for (int r = 0; r < 4; ++r) s[r][0] += a[r][p] * b[p];
    for (int r = 0; r < 4; ++r) out[r] = (s[r][0] + s[r][1]) + (s[r][2] + s[r][3]);
}

constexpr uint32_t kPanel = 32;

struct CholCtx {
    double* A;
    uint32_t n;
    const uint32_t* env;
    const uint64_t* off;  // row i's entries env[i] .. i start at A + off[i]
    uint32_t p0, p1;      // the panel's columns
};

// Row i's entries in the columns [j0, j1) (those right of env[i]), in column order.
inline void row_entries(double* A, const uint32_t* env, const uint64_t* off, uint32_t i, uint32_t j0, uint32_t j1) {
    double* ri = A + off[i];
    const uint32_t fi = env[i];
    for (uint32_t j = j0 > fi ? j0 : fi; j < j1; ++j) {
        const double* rj = A + off[j];
        const uint32_t fj = env[j];
        const uint32_t lo = fi > fj ? fi : fj;
        ri[j - fi] = (ri[j - fi] - dot(ri + (lo - fi), rj + (lo - fj), j - lo)) * (1.0 / rj[j - fj]);
    }
}

// Task g: rows p1 + 4 g .. + 3 (below the panel), their entries in the panel's columns; four
// rows that start at the same column for a given column share its dot4.
void panel_rows(void* ctx, uint32_t g, uint32_t) {
    const CholCtx& cc = *(const CholCtx*)ctx;
    const uint32_t n = cc.n;
    const uint32_t i0 = cc.p1 + 4 * g;
    const uint32_t cnt = n - i0 < 4 ? n - i0 : 4;
    if (cnt < 4) {
        for (uint32_t q = 0; q < cnt; ++q) row_entries(cc.A, cc.env, cc.off, i0 + q, cc.p0, cc.p1);
        return;
    }
    // r[q]: row i0 + q shifted so that r[q][j] is its column j (for j >= f[q] only).
    double* r[4];
    uint32_t f[4];
    for (uint32_t q = 0; q < 4; ++q) {
        f[q] = cc.env[i0 + q];
        r[q] = cc.A + cc.off[i0 + q];
    }
    for (uint32_t j = cc.p0; j < cc.p1; ++j) {
        const double* rj = cc.A + cc.off[j];
        const uint32_t fj = cc.env[j];
        uint32_t lo[4];
        bool same = true;
        for (uint32_t q = 0; q < 4; ++q) {
            lo[q] = f[q] > fj ? f[q] : fj;
            same = same && f[q] <= j && lo[q] == lo[0];
        }
        const double inv = 1.0 / rj[j - fj];
        if (same) {
            double d[4];
            const uint32_t l0 = lo[0];
            dot4(r[0] + (l0 - f[0]), r[1] + (l0 - f[1]), r[2] + (l0 - f[2]), r[3] + (l0 - f[3]), rj + (l0 - fj),
                 j - l0, d);
            for (uint32_t q = 0; q < 4; ++q) r[q][j - f[q]] = (r[q][j - f[q]] - d[q]) * inv;
        } else {
            for (uint32_t q = 0; q < 4; ++q)
                if (f[q] <= j)
                    r[q][j - f[q]] = (r[q][j - f[q]] - dot(r[q] + (lo[q] - f[q]), rj + (lo[q] - fj), j - lo[q])) * inv;
        }
    }
}

// From this order on, the panels' rows are dealt to the workers.
constexpr uint32_t kParallelCholesky = 128;

bool cholesky_env(double* A, uint32_t n, const uint32_t* env, const uint64_t* off, const dffd::Workers& workers) {
    CholCtx cc{A, n, env, off, 0, 0};
    for (uint32_t p0 = 0; p0 < n; p0 += kPanel) {
        const uint32_t p1 = n - p0 < kPanel ? n : p0 + kPanel;
        for (uint32_t k = p0; k < p1; ++k) {
            row_entries(A, env, off, k, p0, k);
            double* rk = A + off[k];
            const uint32_t w = k - env[k];  // the diagonal's place in the row
            const double d = rk[w] - dot(rk, rk, w);
            if (!(d > 0.0) || !isfinite(d)) return false;
            rk[w] = sqrt(d);
        }
        if (p1 == n) break;
        cc.p0 = p0;
        cc.p1 = p1;
        dffd::run_tasks(n >= kParallelCholesky ? workers : dffd::kInline, (n - p1 + 3) / 4, panel_rows, &cc);
    }
    return true;
}

// Solves L L^T x = x with the factor of cholesky_env.
void cholesky_env_solve(const double* L, uint32_t n, const uint32_t* env, const uint64_t* off, double* x) {
    for (uint32_t i = 0; i < n; ++i) {
        const double* ri = L + off[i];
        const uint32_t w = i - env[i];
        x[i] = (x[i] - dot(ri, x + env[i], w)) / ri[w];
    }
    for (uint32_t i = n; i-- > 0;) {
        const double* ri = L + off[i];
        const uint32_t w = i - env[i];
        const double xi = x[i] / ri[w];
        x[i] = xi;
        for (uint32_t p = 0; p < w; ++p) x[env[i] + p] -= ri[p] * xi;
    }
}

// ---------------------------------------------------------------------------------------------
struct Problem {
    dffd_fit* f;
    const dffd_binding* b;
    uint32_t m;        // control-mesh vertices (state: 3 m)
    uint32_t n3;
    const double* points;
    uint32_t n_points;
    const dffd_obs2d* obs2d;
    uint32_t n_obs2d;
    double c2;         // weight of the 2D term (the options' weight2d)
    double lambda;
    double E0;         // sum w r0^2 at the linearisation point
    dffd::Workers workers;  // the caller's, at most f->workers
    uint32_t n_edge_hits;  // assembly: attractors on an edge or a vertex (in f->sort_tmp)
};

inline void normalise(const dffd_fit* f, const double* x, double* out) {
    const double inv = 1.0 / f->L;
    out[0] = (x[0] - f->centre[0]) * inv;
    out[1] = (x[1] - f->centre[1]) * inv;
    out[2] = (x[2] - f->centre[2]) * inv;
}

// Deformed model in input units for the state S (normalised; corners fixed).
void deform(const Problem& pr, const double* S, double* out) { dffd::deform_rows(pr.b, S, pr.m, pr.f->L, out); }

// Normalised deformed position of vertex k for state S.
void vertex_at(const Problem& pr, uint32_t k, const double* S, double* out) {
    const dffd_binding* b = pr.b;
    normalise(pr.f, b->rest + 3 * (size_t)k, out);
    dffd::add_row(b, k, S, pr.m, out);
}

// The union of the Sibson rows of a triangle's three vertices over the mesh controls, in
// increasing control order (a three-way merge: each row is sorted, its corners last): writes the
// controls to idx and each vertex's weight to U[3 s + v] (0 where the vertex's row lacks that
// control); returns the count.
uint32_t facet_union(const dffd_binding* b, uint32_t m, const uint32_t* tri, uint32_t* idx, double* U) {
    uint32_t e[3], end[3];
    for (int v = 0; v < 3; ++v) {
        e[v] = b->row_start[tri[v]];
        end[v] = b->row_start[tri[v] + 1];
    }
    uint32_t n = 0;
    for (;;) {
        uint32_t c = m;  // the smallest head below m
        for (int v = 0; v < 3; ++v)
            if (e[v] < end[v] && b->col[e[v]] < c) c = b->col[e[v]];
        if (c == m) break;
        idx[n] = c;
        for (int v = 0; v < 3; ++v) {
            double w = 0.0;
            if (e[v] < end[v] && b->col[e[v]] == c) w = b->weight[e[v]++];
            U[3 * (size_t)n + v] = w;
        }
        ++n;
    }
    return n;
}

// A facet's rows (controls and U as facet_union's), merged into the scratch idx / U. (A cache
// of every facet's merged rows, kept through the fit, made no measurable difference: the block
// updates below dominate.)
struct FacetRows {
    const uint32_t* idx;
    const double* U;
    uint32_t n;
};

inline FacetRows facet_rows(const dffd_fit* f, const dffd_binding* b, uint32_t m, uint32_t t, uint32_t* idx, double* U) {
    (void)f;
    const uint32_t n = facet_union(b, m, b->triangles + 3 * (size_t)t, idx, U);
    return FacetRows{idx, U, n};
}

// The 3D normal matrix is accumulated block by block: block (i, k) of H is a sum of
// scalar * (n n^T) terms, symmetric 3 x 3, kept as its 6 distinct entries (xx xy xz yy yz zz),
// contiguous per block (H6[(i m + k) 6 ..], upper blocks k >= i only), then expanded once.
inline void nn6(const double* n, double out[6]) {
    out[0] = n[0] * n[0];
    out[1] = n[0] * n[1];
    out[2] = n[0] * n[2];
    out[3] = n[1] * n[1];
    out[4] = n[1] * n[2];
    out[5] = n[2] * n[2];
}

// Adds c * (g g^T) kron (n n^T) to H6 and c * r g kron n to b.
// Block (i, k) of H (controls i <= k, at positions P_i, P_k of the factorisation's order) in the
// packed blocks: the lower one of the pair, (max, min) (the blocks are symmetric).
// Rb[s] = block_off[P[s]] - bfirst[P[s]] (block row P[s] starts at Rb[s] + its first column).
inline double* block_of(double* H6, const uint32_t* P, const uint64_t* Rb, uint32_t s, uint32_t u) {
    return H6 + 6 * (size_t)(P[u] >= P[s] ? Rb[u] + P[s] : Rb[s] + P[u]);
}

// P[s] = pos[idx[s]] and Rb (block_of) for a facet's merged rows.
inline void positions(const dffd_fit* f, const uint32_t* idx, uint32_t n, uint32_t* P, uint64_t* Rb) {
    for (uint32_t s = 0; s < n; ++s) {
        const uint32_t I = f->pos[idx[s]];
        P[s] = I;
        Rb[s] = f->block_off[I] - f->bfirst[I];
    }
}

// P, Rb: the controls' positions and block rows (positions()).
void add_rank1(double* H6, double* bvec, const uint32_t* idx, const uint32_t* P, const uint64_t* Rb, const double* val,
               uint32_t n, const double* nrm, double c, double r, bool natural) {
    double nn[6];
    nn6(nrm, nn);
    for (uint32_t s = 0; s < n; ++s) {
        const double gi = c * val[s];
        for (int a = 0; a < 3; ++a) bvec[3 * idx[s] + a] += gi * r * nrm[a];
    }
    // Blocks (idx[s], idx[t]), s <= t, each once: t outer, so that the writes run along a stored
    // block row where the order is the controls' own.
    for (uint32_t t = 0; t < n; ++t)
        for (uint32_t s = 0; s <= t; ++s) {
            const double gik = (c * val[s]) * val[t];
            double* blk = natural ? H6 + 6 * ((size_t)Rb[t] + P[s]) : block_of(H6, P, Rb, s, t);
            for (int q = 0; q < 6; ++q) blk[q] += gik * nn[q];
        }
}

struct AssembleCtx {
    const Problem* pr;
    uint32_t n_facets;
    uint32_t mid;  // the first half is items [0, mid)
};

// The halves' split: where the items' estimated costs reach half their sum. An item's block
// updates grow as the square of its merged row's length, estimated by the sum of the three
// vertices' row lengths, times the operations per block. Depends only on the attachments, not on the workers.
uint32_t balanced_mid(const Problem& pr, uint32_t n_facets) {
    const dffd_fit* f = pr.f;
    const dffd_binding* b = pr.b;
    const uint32_t E = pr.n_edge_hits, items = E + n_facets;
    auto cost = [&](uint32_t item) -> double {
        const uint32_t t = item < E ? f->hit_tri[f->sort_tmp[item]] : f->facet_list[item - E];
        const uint32_t* v = b->triangles + 3 * (size_t)t;
        double len = 0.0;
        for (int k = 0; k < 3; ++k) len += (double)(b->row_start[v[k] + 1] - b->row_start[v[k]]);
        // An edge or vertex hit's rank-one update does about 7 operations a block, a facet's
        // about 11 (its G entry, then the block).
        return (item < E ? 7.0 : 11.0) * len * len;
    };
    double total = 0.0;
    for (uint32_t q = 0; q < items; ++q) total += cost(q);
    double acc = 0.0;
    uint32_t mid = 0;
    for (; mid < items; ++mid) {
        const double c = cost(mid);
        if (!(acc + 0.5 * c < 0.5 * total)) break;
        acc += c;
    }
    return mid;
}

// Accumulates items [lo, hi) (the edge and vertex hits 0 .. E - 1 in attractor order, then the
// facets E .. E + F - 1 in f->facet_list order) into H6 and bp; w: the worker (its scratch).
void accumulate(const Problem& pr, uint32_t n_facets, double* H6, double* bp, uint32_t lo, uint32_t hi, uint32_t w) {
    dffd_fit* f = pr.f;
    const dffd_binding* b = pr.b;
    const uint32_t m = pr.m;
    const uint32_t mc = f->limits.max_controls;
    uint32_t* idx = f->gidx + (size_t)mc * w;
    uint32_t* P = f->gpos + (size_t)mc * w;
    uint64_t* Rb = f->gbase + (size_t)mc * w;
    const bool natural = pr.m < kEnvelopeMin;  // pos is the identity, bfirst zero
    double* val = f->gsum + 3 * (size_t)mc * w;
    double* Us = f->gmat + 3 * (size_t)mc * w;  // 3 per control
    const uint32_t E = pr.n_edge_hits;
    for (uint32_t e = lo; e < hi && e < E; ++e) {
        // The combined Sibson row of the attachment point: g = sum_v beta_v u_v.
        const uint32_t j = f->sort_tmp[e];
        const FacetRows fr = facet_rows(f, b, m, f->hit_tri[j], idx, Us);
        const double* beta = f->hit_bary + 3 * (size_t)j;
        for (uint32_t s = 0; s < fr.n; ++s) {
            const double* u = fr.U + 3 * (size_t)s;
            val[s] = (beta[0] * u[0] + beta[1] * u[1]) + beta[2] * u[2];
        }
        positions(f, fr.idx, fr.n, P, Rb);
        add_rank1(H6, bp, fr.idx, P, Rb, val, fr.n, f->hit_n + 3 * (size_t)j, f->hit_w[j], f->hit_r[j],
                  natural);
    }
    // Per facet: (U^T M U) kron (n n^T), U the facet vertices' Sibson rows.
    const uint32_t q0 = lo > E ? lo - E : 0, q1 = hi > E ? hi - E : 0;
    for (uint32_t q = q0; q < q1 && q < n_facets; ++q) {
        const uint32_t t = f->facet_list[q];
        const double* M = f->facet_m + 9 * (size_t)t;
        const uint32_t* tri = b->triangles + 3 * (size_t)t;
        // The union of the three rows (increasing), and U (n x 3).
        const FacetRows fr = facet_rows(f, b, m, t, idx, Us);
        const uint32_t n = fr.n;
        const uint32_t* ix = fr.idx;
        const double* U = fr.U;
        // The facet's unit normal (every face hit on it carries this one).
        double n_f[3];
        {
            const double* p0 = f->verts + 3 * (size_t)tri[0];
            const double* p1 = f->verts + 3 * (size_t)tri[1];
            const double* p2 = f->verts + 3 * (size_t)tri[2];
            const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
            const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
            double c[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
            const double len = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
            if (!(len > 0.0)) continue;  // cannot happen: a face hit needs a facet with area
            n_f[0] = c[0] / len;
            n_f[1] = c[1] / len;
            n_f[2] = c[2] / len;
        }
        double nn[6];
        nn6(n_f, nn);
        const double Ms[3][3] = {{M[0], M[1], M[2]}, {M[1], M[3], M[4]}, {M[2], M[4], M[5]}};
        // MU = M U (3 x n), then G = U^T (M U) (n x n): G kron nn into H6, and b += (U^T v) kron n.
        double* MU = val;  // 3 x n packed
        for (int v = 0; v < 3; ++v)
            for (uint32_t s = 0; s < n; ++s)
                MU[(size_t)v * n + s] = Ms[v][0] * U[3 * s] + Ms[v][1] * U[3 * s + 1] + Ms[v][2] * U[3 * s + 2];
        positions(f, ix, n, P, Rb);
        for (uint32_t s = 0; s < n; ++s) {
            const double ub = (M[6] * U[3 * s] + M[7] * U[3 * s + 1]) + M[8] * U[3 * s + 2];
            for (int a = 0; a < 3; ++a) bp[3 * ix[s] + a] += ub * n_f[a];
        }
        // Blocks (ix[s], ix[u]), s <= u, each once: u outer, so that the writes run along a
        // stored block row where the order is the controls' own.
        for (uint32_t u = 0; u < n; ++u) {
            const double mu0 = MU[u], mu1 = MU[n + u], mu2 = MU[2 * (size_t)n + u];
            if (natural) {  // the controls' own order: block (s, u) is in row u
                double* row = H6 + 6 * (size_t)Rb[u];
                for (uint32_t s = 0; s <= u; ++s) {
                    const double G = (U[3 * s] * mu0 + U[3 * s + 1] * mu1) + U[3 * s + 2] * mu2;
                    double* blk = row + 6 * (size_t)P[s];
                    for (int e = 0; e < 6; ++e) blk[e] += G * nn[e];
                }
            } else {
                for (uint32_t s = 0; s <= u; ++s) {
                    const double G = (U[3 * s] * mu0 + U[3 * s + 1] * mu1) + U[3 * s + 2] * mu2;
                    double* blk = block_of(H6, P, Rb, s, u);
                    for (int e = 0; e < 6; ++e) blk[e] += G * nn[e];
                }
            }
        }
    }
}

// The assembly's two tasks: task `part` takes half of the items, whole, into its own H6 (f->A,
// or f->H, free until the expansion) and its own part of b, summed afterwards: always two
// halves, so the result does not depend on the number of workers. (Dealing the block rows to
// the workers instead, into one H6, made them share cache lines in the packed storage: slower.)
void assemble_task(void* ctx, uint32_t part, uint32_t w) {
    const AssembleCtx& ac = *(const AssembleCtx*)ctx;
    const Problem& pr = *ac.pr;
    dffd_fit* f = pr.f;
    double* bp = f->bpart + (size_t)pr.n3 * part;
    memset(bp, 0, sizeof(double) * pr.n3);
    const uint32_t items = pr.n_edge_hits + ac.n_facets;
    double* H6 = part == 0 ? f->A : f->H;
    memset(H6, 0, sizeof(double) * 6 * (size_t)f->block_off[pr.m]);
    accumulate(pr, ac.n_facets, H6, bp, part == 0 ? 0 : ac.mid, part == 0 ? ac.mid : items, w);
}

// The passes over the stored matrices (the expansion of H6 into H, the cost's and the
// gradient's products with H, the copy of H into the factorisation's matrix) go to the workers
// in runs of kRowRun rows from kEnvelopeMin controls on (below, they take microseconds); each
// row is computed as alone.
constexpr uint32_t kRowRun = 32;

void for_rows(const Problem& pr, uint32_t rows, dffd_task_fn fn, void* ctx) {
    dffd::run_tasks(pr.m >= kEnvelopeMin ? pr.workers : dffd::kInline, (rows + kRowRun - 1) / kRowRun, fn, ctx);
}

// Block rows [t kRowRun, ...) of H from H6: block (i, k) is H6's (i, k) for k >= i, else its
// (k, i) (the blocks are symmetric 3 x 3). Each task writes only its own rows.
void expand_rows(void* ctx, uint32_t t, uint32_t) {
    const Problem& pr = *(const Problem*)ctx;
    const dffd_fit* f = pr.f;
    const uint32_t m = pr.m;
    const double* H6 = f->A;
    const uint32_t end = (t + 1) * kRowRun < m ? (t + 1) * kRowRun : m;
    for (uint32_t I = t * kRowRun; I < end; ++I)
        for (uint32_t J = f->bfirst[I]; J <= I; ++J) {
            const double* blk = H6 + 6 * ((size_t)f->block_off[I] + (J - f->bfirst[I]));
            const double B[3][3] = {{blk[0], blk[1], blk[2]}, {blk[1], blk[3], blk[4]}, {blk[2], blk[4], blk[5]}};
            for (int a = 0; a < 3; ++a) {
                const uint32_t R = 3 * I + a;
                double* row = f->H + f->row_off[R] - f->fenv[R];  // row[C] for C >= fenv[R]
                const int cmax = J == I ? a : 2;
                for (int c = 0; c <= cmax; ++c) row[3 * J + c] = B[a][c];
            }
        }
}

// Assembles H3, b3 and E0 from the attachments: a serial pass over the attractors (E0, the face
// hits' per-facet sums, the list of edge and vertex hits), then the two halves in parallel.
void assemble(Problem& pr) {
    dffd_fit* f = pr.f;
    const uint32_t n3 = pr.n3;
    const uint32_t m = pr.m;
    double* H6 = f->A;  // scratch until the LM copies H into A
    uint32_t n_facets = 0, n_edge = 0;
    double E0 = 0.0;
    for (uint32_t j = 0; j < pr.n_points; ++j) {
        const double w = f->hit_w[j];
        const double r = f->hit_r[j];
        E0 += w * r * r;
        // Attractors 35 medians away (w < 1e-15) change nothing a double can hold: skip them.
        if (w < 1e-15) continue;
        const uint32_t t = f->hit_tri[j];
        const double* beta = f->hit_bary + 3 * (size_t)j;
        if (f->hit_face[j]) {
            // Face hit: the facet's normal; gather sum w beta beta^T and sum w r beta per facet.
            double* M = f->facet_m + 9 * (size_t)t;
            if (!f->facet_used[t]) {
                f->facet_used[t] = 1;
                f->facet_list[n_facets++] = t;
                for (int q = 0; q < 9; ++q) M[q] = 0.0;
            }
            M[0] += w * beta[0] * beta[0];
            M[1] += w * beta[0] * beta[1];
            M[2] += w * beta[0] * beta[2];
            M[3] += w * beta[1] * beta[1];
            M[4] += w * beta[1] * beta[2];
            M[5] += w * beta[2] * beta[2];
            M[6] += w * r * beta[0];
            M[7] += w * r * beta[1];
            M[8] += w * r * beta[2];
        } else {
            f->sort_tmp[n_edge++] = j;
        }
    }
    pr.E0 = E0;
    pr.n_edge_hits = n_edge;
    AssembleCtx ac{&pr, n_facets, balanced_mid(pr, n_facets)};
    dffd::run_tasks(pr.workers, 2, assemble_task, &ac);
    const double* H6b = f->H;
    for (size_t k = 0; k < 6 * (size_t)f->block_off[m]; ++k) H6[k] += H6b[k];
    for (uint32_t r = 0; r < n3; ++r) f->b[r] = f->bpart[r] + f->bpart[n3 + r];
    for (uint32_t q = 0; q < n_facets; ++q) f->facet_used[f->facet_list[q]] = 0;
    // Expand H6 into H (for_rows: on the workers from kEnvelopeMin controls on).
    for_rows(pr, m, expand_rows, &pr);
}

// 2D observations at state S: cost, and (if Hout / gout not NULL) the Gauss-Newton Hessian,
// added into the lower triangle of the reordered matrix (rows and columns by f->pos), and the
// gradient (in control order).
double obs2d_terms(const Problem& pr, const double* S, double* Hout, double* gout) {
    const dffd_fit* f = pr.f;
    const dffd_binding* b = pr.b;
    double cost = 0.0;
    for (uint32_t q = 0; q < pr.n_obs2d; ++q) {
        const dffd_obs2d& o = pr.obs2d[q];
        double X[3];
        vertex_at(pr, o.vertex, S, X);
        const double* P = f->cam + 12 * (size_t)o.camera;
        const double h0 = ((P[0] * X[0] + P[1] * X[1]) + P[2] * X[2]) + P[3];
        const double h1 = ((P[4] * X[0] + P[5] * X[1]) + P[6] * X[2]) + P[7];
        const double h2 = ((P[8] * X[0] + P[9] * X[1]) + P[10] * X[2]) + P[11];
        if (!(h2 > 0.0)) {
            cost += 1e30;  // behind the camera: forbidden
            continue;
        }
        const double inv = 1.0 / h2;
        const double u = h0 * inv, v = h1 * inv;
        const double sc = 1.0 / f->cam_scale[o.camera];
        const double e[2] = {(u - o.u) * sc, (v - o.v) * sc};
        cost += 0.5 * pr.c2 * (e[0] * e[0] + e[1] * e[1]);
        if (!Hout) continue;
        // de/dX (2 x 3)
        double J[2][3];
        for (int a = 0; a < 3; ++a) {
            J[0][a] = (P[a] - u * P[8 + a]) * inv * sc;
            J[1][a] = (P[4 + a] - v * P[8 + a]) * inv * sc;
        }
        double JtJ[3][3], Jte[3];
        for (int a = 0; a < 3; ++a) {
            Jte[a] = J[0][a] * e[0] + J[1][a] * e[1];
            for (int c = 0; c < 3; ++c) JtJ[a][c] = J[0][a] * J[0][c] + J[1][a] * J[1][c];
        }
        const uint32_t k = o.vertex;
        for (uint32_t e1 = b->row_start[k]; e1 < b->row_start[k + 1]; ++e1) {
            const uint32_t i = b->col[e1];
            if (i >= pr.m) continue;
            const double ui = b->weight[e1];
            for (int a = 0; a < 3; ++a) gout[3 * i + a] += pr.c2 * ui * Jte[a];
            for (uint32_t e2 = b->row_start[k]; e2 < b->row_start[k + 1]; ++e2) {
                const uint32_t c2i = b->col[e2];
                if (c2i >= pr.m) continue;
                const double uu = pr.c2 * ui * b->weight[e2];
                // Into the reordered matrix (f->pos), lower triangle only (what the factorisation reads).
                const uint32_t I = f->pos[i], C = f->pos[c2i];
                if (C > I) continue;
                for (int a = 0; a < 3; ++a)
                    for (int c = 0; c < 3; ++c)
                        if (I > C || c <= a) Hout[at(f, 3 * I + a, 3 * C + c)] += uu * JtJ[a][c];
            }
        }
    }
    return cost;
}

// Stiffness energy lambda / 2 sum_axis S^T K S; gradient (lambda K kron I) S added to g.
double regulariser(const Problem& pr, const double* S, double* gout) {
    const dffd_fit* f = pr.f;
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

// Cost of the linearised problem at S = S0 + d (S0 the linearisation point, d = S - S0).

struct RowCtx {
    const Problem* pr;
    const double* S0;
    const double* S;
    double* out;
};

// out[r] = H_r . (S - S0) for the rows with S_r != S0_r (the others are not read).
// s + (H d)_R for row R of the factorisation's order, d in that order (f->dperm): the row's
// stored entries (columns fenv[R] .. R), then its entries right of the diagonal, read down
// column R (the rows C > R whose envelope reaches R, up to cover_end[R]): one running sum in
// column order. (Below kEnvelopeMin controls the order is the controls' own and every entry is
// stored: the same sum, term by term, as over a full row.)
inline double h_row(const dffd_fit* f, uint32_t R, double s) {
    const double* dp = f->dperm;
    const double* row = f->H + f->row_off[R];
    const uint32_t fr = f->fenv[R];
    for (uint32_t C = fr; C <= R; ++C) s += row[C - fr] * dp[C];
    for (uint32_t C = R + 1; C <= f->cover_end[R]; ++C) {
        const uint32_t fc = f->fenv[C];
        if (fc > R) continue;
        s += f->H[f->row_off[C] + (R - fc)] * dp[C];
    }
    return s;
}

// Row r of the controls' order in the factorisation's.
inline uint32_t spos(const dffd_fit* f, uint32_t r) { return 3 * f->pos[r / 3] + r % 3; }

// f->dperm = S - S0 in the factorisation's order.
void set_dperm(const Problem& pr, const double* S0, const double* S) {
    dffd_fit* f = pr.f;
    for (uint32_t i = 0; i < pr.m; ++i)
        for (int a = 0; a < 3; ++a) f->dperm[3 * f->pos[i] + a] = S[3 * i + a] - S0[3 * i + a];
}

// Below kEnvelopeMin controls (the controls' own order, every entry stored): out += H d in one
// pass down the stored rows, each out[r] summed term by term in column order as over a full
// row (row c adds its entries left of the diagonal to the rows they stand for), reading the
// rows contiguously.
void hd_rows_small(const dffd_fit* f, uint32_t n3, double* __restrict out) {
    const double* __restrict dp = f->dperm;
    for (uint32_t c = 0; c < n3; ++c) {
        const double* __restrict row = f->H + f->row_off[c];
        double s = out[c];
        for (uint32_t k = 0; k <= c; ++k) s += row[k] * dp[k];
        out[c] = s;
        const double dc = dp[c];
        for (uint32_t k = 0; k < c; ++k) out[k] += row[k] * dc;
    }
}

void h_rows(void* ctx, uint32_t t, uint32_t) {
    const RowCtx& rc = *(const RowCtx*)ctx;
    const uint32_t n3 = rc.pr->n3;
    const uint32_t end = (t + 1) * kRowRun < n3 ? (t + 1) * kRowRun : n3;
    for (uint32_t r = t * kRowRun; r < end; ++r) {
        if (rc.S[r] - rc.S0[r] == 0.0) continue;
        rc.out[r] = h_row(rc.pr->f, spos(rc.pr->f, r), 0.0);
    }
}

double cost_at(const Problem& pr, const double* S0, const double* S) {
    const dffd_fit* f = pr.f;
    const uint32_t n3 = pr.n3;
    // 3D: 1/2 (E0 - 2 b.d + d^T H d)
    RowCtx rc{&pr, S0, S, f->rowdot};
    set_dperm(pr, S0, S);
    if (pr.m < kEnvelopeMin) {
        memset(f->rowdot, 0, sizeof(double) * n3);
        hd_rows_small(f, n3, f->rowdot);
    } else
        for_rows(pr, n3, h_rows, &rc);
    double bd = 0.0, dHd = 0.0;
    for (uint32_t r = 0; r < n3; ++r) {
        const double dr = S[r] - S0[r];
        if (dr == 0.0) continue;
        bd += f->b[r] * dr;
        dHd += dr * f->rowdot[r];
    }
    double c = 0.5 * (pr.E0 - 2.0 * bd + dHd);
    c += regulariser(pr, S, nullptr);
    if (pr.n_obs2d) c += obs2d_terms(pr, S, nullptr, nullptr);
    return c;
}

struct GradCtx {
    const Problem* pr;
    const double* S0;
    const double* S;
    double* g;
};

// g_r = H_r . (S - S0) - b_r.
void grad_rows(void* ctx, uint32_t t, uint32_t) {
    const GradCtx& gc = *(const GradCtx*)ctx;
    const dffd_fit* f = gc.pr->f;
    const uint32_t n3 = gc.pr->n3;
    const uint32_t end = (t + 1) * kRowRun < n3 ? (t + 1) * kRowRun : n3;
    for (uint32_t r = t * kRowRun; r < end; ++r) gc.g[r] = h_row(f, spos(f, r), -f->b[r]);
}

// Block rows I of the factorisation's matrix (runs of kRowRun): H's, stored the same way.
void copy_rows(void* ctx, uint32_t t, uint32_t) {
    const Problem& pr = *(const Problem*)ctx;
    dffd_fit* f = pr.f;
    const uint32_t end = (t + 1) * kRowRun < pr.m ? (t + 1) * kRowRun : pr.m;
    const uint64_t b = f->row_off[3 * t * kRowRun], e = f->row_off[3 * end];
    memcpy(f->A + b, f->H + b, sizeof(double) * (size_t)(e - b));
}

// One batch of attractors (task t: positions t kBatch .. in f->order) attached to their closest
// facets of the current model; worker w's batch scratch. The per-attractor arrays (hit_*, dist)
// are indexed by Morton position q (attractor f->order[q]): each task writes one contiguous range
// of them (written at the attractors' own indices, two workers' scattered writes shared cache
// lines and slowed both).
void attach_batch(void* ctx, uint32_t t, uint32_t w) {
    const Problem& pr = *(const Problem*)ctx;
    dffd_fit* f = pr.f;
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

// Attach every attractor to its closest facet of the current model (f->verts), with residual
// direction, normalised residual, distance (input units) into f->dist. The queries go in the
// points' Morton order (f->order, made once per fit), in batches, one task per batch.
dffd_status attach(Problem& pr, bool refit) {
    dffd_fit* f = pr.f;
    const dffd_binding* b = pr.b;
    // The first pass builds the hierarchy; later passes (the same facets, moved) refit it.
    dffd_status st = refit ? dffd_closest_refit_parallel(&f->closest, f->verts, b->n_vertices, b->triangles,
                                                         b->n_triangles, pr.workers.par, pr.workers.count)
                           : dffd_closest_build_parallel(&f->closest, f->verts, b->n_vertices, b->triangles,
                                                         b->n_triangles, pr.workers.par, pr.workers.count);
    if (st != DFFD_OK) return st;
    for (uint32_t w = 0; w < f->workers; ++w) f->worker_status[w] = DFFD_OK;
    dffd::run_tasks(pr.workers, (pr.n_points + kBatch - 1) / kBatch, attach_batch, &pr);
    for (uint32_t w = 0; w < f->workers; ++w)
        if (f->worker_status[w] != DFFD_OK) return f->worker_status[w];
    return DFFD_OK;
}

// The order of the controls in the factorisation and its envelope. Controls i and k are coupled
// (block (i, k) of the normal matrix may be non-zero) when some model facet's or vertex's Sibson
// rows hold both, or a control facet joins them (the stiffness). Up to kEnvelopeMin controls the
// natural order and the dense factorisation; beyond, reverse Cuthill-McKee (BFS from a vertex of
// least degree, neighbours by increasing degree then index, each component in turn, reversed),
// whose envelope is a small fraction of the dense triangle for surface-like coupling, and the
// envelope factorisation then costs sum over rows of (row width)^2 / 2 instead of n^3 / 6.

// The working arrays of envelope_order (m controls): the coupling bits (m ceil(m / 64) words),
// degree, perm, pos, first (m each), and a facet's merged rows (idx: m, U: 3 m).
struct OrderArrays {
    uint64_t* adj;
    uint32_t* degree;
    uint32_t* perm;
    uint32_t* pos;
    uint32_t* first;  // per block row of the new order: its first coupled block column
    uint32_t* idx;
    double* U;
};

void envelope_order(const dffd_binding* b, uint32_t m, const uint32_t* control_triangles,
                    uint32_t n_control_triangles, const OrderArrays& w) {
    if (m < kEnvelopeMin) {
        for (uint32_t i = 0; i < m; ++i) {
            w.perm[i] = w.pos[i] = i;
            w.first[i] = 0;
        }
        return;
    }
    const size_t W = ((size_t)m + 63) / 64;
    uint64_t* adj = w.adj;
    memset(adj, 0, sizeof(uint64_t) * W * m);
    auto couple_all = [&](const uint32_t* idx, uint32_t n) {
        for (uint32_t s = 0; s < n; ++s) {
            uint64_t* row = adj + (size_t)idx[s] * W;
            for (uint32_t t = 0; t < n; ++t) row[idx[t] >> 6] |= 1ull << (idx[t] & 63);
        }
    };
    uint32_t* idx = w.idx;
    for (uint32_t t = 0; t < b->n_triangles; ++t)
        couple_all(idx, facet_union(b, m, b->triangles + 3 * (size_t)t, idx, w.U));
    for (uint32_t k = 0; k < b->n_vertices; ++k) {  // vertices in no facet (2D observations)
        uint32_t n = 0;
        for (uint32_t e = b->row_start[k]; e < b->row_start[k + 1]; ++e)
            if (b->col[e] < m) idx[n++] = b->col[e];
        couple_all(idx, n);
    }
    for (uint32_t t = 0; t < n_control_triangles; ++t) couple_all(control_triangles + 3 * (size_t)t, 3);
    uint32_t* degree = w.degree;
    uint32_t* perm = w.perm;
    uint32_t* pos = w.pos;
    for (uint32_t i = 0; i < m; ++i) {
        uint32_t d = 0;
        for (size_t q = 0; q < W; ++q) d += (uint32_t)__builtin_popcountll(adj[i * W + q]);
        degree[i] = d;
    }
    // Cuthill-McKee into perm (perm doubles as the BFS queue); pos marks the visited.
    for (uint32_t i = 0; i < m; ++i) pos[i] = kNone;
    uint32_t head = 0, tail = 0;
    while (tail < m) {
        uint32_t start = kNone;
        for (uint32_t i = 0; i < m; ++i)
            if (pos[i] == kNone && (start == kNone || degree[i] < degree[start])) start = i;
        pos[start] = tail;
        perm[tail++] = start;
        while (head < tail) {
            const uint32_t x = perm[head++];
            const uint32_t first = tail;
            const uint64_t* row = adj + (size_t)x * W;
            for (size_t q = 0; q < W; ++q)
                for (uint64_t bits = row[q]; bits; bits &= bits - 1) {
                    const uint32_t y = (uint32_t)(q * 64 + (size_t)__builtin_ctzll(bits));
                    if (pos[y] != kNone) continue;
                    // Insert y into [first, tail) by (degree, index).
                    uint32_t at_q = tail++;
                    while (at_q > first && (degree[perm[at_q - 1]] > degree[y] ||
                                            (degree[perm[at_q - 1]] == degree[y] && perm[at_q - 1] > y))) {
                        perm[at_q] = perm[at_q - 1];
                        --at_q;
                    }
                    perm[at_q] = y;
                    pos[y] = 0;  // visited (the final positions are set below)
                }
        }
    }
    for (uint32_t i = 0, j = m - 1; i < j; ++i, --j) {  // reversed
        const uint32_t t = perm[i];
        perm[i] = perm[j];
        perm[j] = t;
    }
    for (uint32_t I = 0; I < m; ++I) pos[perm[I]] = I;
    // Envelope: the first coupled block of each block row, in the new order.
    for (uint32_t I = 0; I < m; ++I) {
        uint32_t first = I;
        const uint64_t* row = adj + (size_t)perm[I] * W;
        for (size_t q = 0; q < W; ++q)
            for (uint64_t bits = row[q]; bits; bits &= bits - 1) {
                const uint32_t J = pos[(uint32_t)(q * 64 + (size_t)__builtin_ctzll(bits))];
                first = J < first ? J : first;
            }
        w.first[I] = first;
    }
}

uint64_t envelope_blocks(const uint32_t* first, uint32_t m) {
    uint64_t n = 0;
    for (uint32_t I = 0; I < m; ++I) n += (uint64_t)(I - first[I]) + 1;
    return n;
}

// The order and the storage of the normal matrices for this run (fit.h): perm, pos, bfirst, fenv,
// block_off, row_off, cover_end. DFFD_ERR_CAPACITY when the envelope exceeds the limits' blocks.
dffd_status order_controls(const Problem& pr, const uint32_t* control_triangles, uint32_t n_control_triangles) {
    dffd_fit* f = pr.f;
    const uint32_t m = pr.m;
    const OrderArrays w{f->coupling, f->degree, f->perm, f->pos, f->bfirst, f->gidx, f->gmat};
    envelope_order(pr.b, m, control_triangles, n_control_triangles, w);
    if (envelope_blocks(f->bfirst, m) > f->cap_blocks) return DFFD_ERR_CAPACITY;
    uint64_t bo = 0, ro = 0;
    for (uint32_t I = 0; I < m; ++I) {
        f->block_off[I] = bo;
        bo += (uint64_t)(I - f->bfirst[I]) + 1;
        for (uint32_t a = 0; a < 3; ++a) {
            const uint32_t R = 3 * I + a;
            f->fenv[R] = 3 * f->bfirst[I];
            f->row_off[R] = ro;
            ro += (uint64_t)(R - f->fenv[R]) + 1;
            f->cover_end[R] = R;
        }
    }
    f->block_off[m] = bo;
    f->row_off[pr.n3] = ro;
    // The last row whose envelope reaches each column: block row I reaches the block columns
    // bfirst[I] .. I.
    for (uint32_t I = 0; I < m; ++I)
        for (uint32_t J = f->bfirst[I]; J <= I; ++J)
            for (uint32_t a = 0; a < 3; ++a) {
                uint32_t& e = f->cover_end[3 * J + a];
                e = e > 3 * I + 2 ? e : 3 * I + 2;
            }
    return DFFD_OK;
}

// f->order: the attractors in Morton order (spatial_sort.h), so that consecutive queries are
// close in space. Uses f->hit_tri and f->sort_tmp as scratch.
void morton_order(dffd_fit* f, const double* points, uint32_t n) {
    dffd::morton_order_3d(points, n, f->order, f->hit_tri, f->sort_tmp, f->sort_tmp + n);
}

void distance_figures(const dffd_fit* f, uint32_t n, double* median, double* rms) {
    if (n == 0) {
        *median = *rms = 0.0;
        return;
    }
    double ss = 0.0;
    for (uint32_t j = 0; j < n; ++j) ss += f->dist[j] * f->dist[j];
    *rms = sqrt(ss / n);
    *median = dffd::median_lower(f->dist, n);
}

// The robust weights w = exp(-|r| / (median / L)) (or 1), in tasks of 1024 attractors.
struct WeightCtx {
    const Problem* pr;
    double scale;  // median distance, normalised
    bool exp_kernel;
};

void weight_range(void* ctx, uint32_t t, uint32_t) {
    const WeightCtx& wc = *(const WeightCtx*)ctx;
    dffd_fit* f = wc.pr->f;
    const uint32_t end = (t + 1) * 1024 < wc.pr->n_points ? (t + 1) * 1024 : wc.pr->n_points;
    for (uint32_t j = t * 1024; j < end; ++j)
        f->hit_w[j] = wc.exp_kernel ? dffd_exp(-fabs(f->hit_r[j]) / wc.scale) : 1.0;
}

void set_weights(const Problem& pr, const dffd_fit_options* o, double median) {
    const double scale = median > 0.0 ? median / pr.f->L : 0.0;
    WeightCtx wc{&pr, scale, o->kernel == DFFD_FIT_KERNEL_EXP && scale > 0.0};
    dffd::run_tasks(pr.workers, (pr.n_points + 1023) / 1024, weight_range, &wc);
}

// Validates the inputs and prepares the problem: normalisation, stiffness, cameras.
dffd_status setup(Problem& pr, dffd_fit* f, const dffd_binding* b, const uint32_t* control_triangles,
                  uint32_t n_control_triangles, const double* points, uint32_t n_points,
                  const dffd_obs2d* obs2d, uint32_t n_obs2d, const double* cameras, uint32_t n_cameras,
                  const dffd_fit_options* o, dffd_fit_report* report) {
    if (!(o->lambda >= 0.0) || !isfinite(o->lambda) || o->iterations > DFFD_FIT_MAX_ITERATIONS ||
        !(o->weight2d >= 0.0) || !isfinite(o->weight2d) || o->kernel > DFFD_FIT_KERNEL_EXP ||
        o->max_lm_steps == 0)
        return DFFD_ERR_INVALID_ARGUMENT;
    if (b->n_vertices == 0 || b->n_triangles == 0 || b->n_mesh_controls == 0) return DFFD_ERR_INVALID_ARGUMENT;
    if ((!points && n_points) || (!obs2d && n_obs2d) || (!cameras && n_cameras) ||
        (!control_triangles && n_control_triangles))
        return DFFD_ERR_INVALID_ARGUMENT;
    if (n_points == 0 && n_obs2d == 0) return DFFD_ERR_INVALID_ARGUMENT;
    const dffd_fit_limits& l = f->limits;
    if (b->n_vertices > l.max_vertices || b->n_triangles > l.max_triangles || b->n_controls > l.max_controls ||
        n_points > l.max_observations || n_obs2d > l.max_observations2d || n_cameras > l.max_cameras ||
        n_control_triangles > l.max_control_triangles)
        return DFFD_ERR_CAPACITY;
    if (!finite_all(points, 3 * (size_t)n_points) || !finite_all(cameras, 12 * (size_t)n_cameras))
        return DFFD_ERR_INVALID_ARGUMENT;
    for (uint32_t q = 0; q < n_obs2d; ++q)
        if (obs2d[q].vertex >= b->n_vertices || obs2d[q].camera >= n_cameras || !isfinite(obs2d[q].u) ||
            !isfinite(obs2d[q].v))
            return DFFD_ERR_INVALID_ARGUMENT;

    pr = Problem{};
    pr.f = f;
    pr.b = b;
    pr.m = b->n_mesh_controls;
    pr.n3 = 3 * pr.m;
    pr.points = points;
    pr.n_points = n_points;
    pr.obs2d = obs2d;
    pr.n_obs2d = n_obs2d;
    pr.lambda = o->lambda;
    pr.workers = dffd::workers_of(o->parallel, f->workers);
    pr.c2 = o->weight2d;
    f->m = pr.m;

    // Normalisation: the model's bounding box.
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = b->rest[a];
    for (uint32_t k = 1; k < b->n_vertices; ++k)
        for (int a = 0; a < 3; ++a) {
            const double x = b->rest[3 * (size_t)k + a];
            if (x < lo[a]) lo[a] = x;
            if (x > hi[a]) hi[a] = x;
        }
    const double diag2 = (hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                         (hi[2] - lo[2]) * (hi[2] - lo[2]);
    if (!(diag2 > 0.0) || !isfinite(diag2)) return DFFD_ERR_DEGENERATE;
    f->L = sqrt(diag2);
    for (int a = 0; a < 3; ++a) f->centre[a] = 0.5 * (lo[a] + hi[a]);
    report->scale = f->L;

    // Stiffness of the control mesh at rest (cotangent weights do not depend on the scale), by
    // rows: its pattern (the diagonal and the control mesh's edges), then the same terms as
    // dffd_stiffness adds into a dense matrix, in the same order.
    {
        const dffd_status st = sparse_stiffness(f, b->control_rest, pr.m, control_triangles, n_control_triangles,
                                                &report->degenerate_control_facets, &report->first_degenerate_facet);
        if (st != DFFD_OK) return st;
    }
    // Cameras, acting on normalised coordinates: P [L x + c; 1]; their pixels per unit at the
    // model's centre (RMS singular value of the projection's Jacobian there).
    for (uint32_t c = 0; c < n_cameras; ++c) {
        const double* P = cameras + 12 * (size_t)c;
        double* Q = f->cam + 12 * (size_t)c;
        for (int r = 0; r < 3; ++r) {
            for (int a = 0; a < 3; ++a) Q[4 * r + a] = P[4 * r + a] * f->L;
            Q[4 * r + 3] = ((P[4 * r] * f->centre[0] + P[4 * r + 1] * f->centre[1]) + P[4 * r + 2] * f->centre[2]) + P[4 * r + 3];
        }
        const double h2 = Q[11];
        if (!(h2 > 0.0)) return DFFD_ERR_DEGENERATE;  // the model's centre is behind this camera
        const double u = Q[3] / h2, v = Q[7] / h2;
        double s = 0.0;
        for (int a = 0; a < 3; ++a) {
            const double ju = (Q[a] - u * Q[8 + a]) / h2, jv = (Q[4 + a] - v * Q[8 + a]) / h2;
            s += ju * ju + jv * jv;
        }
        f->cam_scale[c] = sqrt(0.5 * s);
        if (!(f->cam_scale[c] > 0.0) || !isfinite(f->cam_scale[c])) return DFFD_ERR_DEGENERATE;
    }

    return DFFD_OK;
}

}  // namespace

extern "C" {

void dffd_fit_options_default(dffd_fit_options* o) {
    o->lambda = 1.0;
    o->iterations = 3;
    o->max_lm_steps = 20;
    o->kernel = DFFD_FIT_KERNEL_EXP;
    o->weight2d = 1.0;
    o->cost_tolerance = 1e-12;
    o->step_tolerance = 1e-12;
    o->progress = nullptr;
    o->parallel = nullptr;
    o->progress_user = nullptr;
    o->clock = nullptr;
    o->clock_user = nullptr;
}

dffd_status dffd_stiffness(const double* xyz, uint32_t m, const uint32_t* triangles, uint32_t nt,
                           double* K, uint32_t* n_degenerate, uint32_t* first_degenerate) {
    if (!xyz || !K || (!triangles && nt)) return DFFD_ERR_INVALID_ARGUMENT;
    memset(K, 0, sizeof(double) * (size_t)m * m);
    return stiffness_terms(xyz, m, triangles, nt, n_degenerate, first_degenerate,
                           [&](uint32_t r, uint32_t c, double v) { K[(size_t)r * m + c] += v; });
}

size_t dffd_fit_size(const dffd_fit_limits* limits) {
    if (!limits_valid(limits)) return 0;
    dffd_arena m;
    dffd_arena_init_measure(&m);
    dffd_fit scratch;
    memset(&scratch, 0, sizeof scratch);
    if (layout(&scratch, &m, limits) != DFFD_OK) return 0;
    return m.high_water;
}

dffd_status dffd_fit_init(dffd_fit* f, dffd_arena* arena, const dffd_fit_limits* limits) {
    if (!f || !arena || !limits_valid(limits)) return DFFD_ERR_INVALID_ARGUMENT;
    memset(f, 0, sizeof *f);
    const size_t mark = dffd_arena_mark(arena);
    const dffd_status st = layout(f, arena, limits);
    if (st != DFFD_OK) {
        dffd_arena_release(arena, mark);
        memset(f, 0, sizeof *f);
        return st;
    }
    f->limits = *limits;
    if (!arena->measuring) memset(f->facet_used, 0, limits->max_triangles);
    return DFFD_OK;
}

dffd_status dffd_fit_run(dffd_fit* f, const dffd_binding* b, const uint32_t* control_triangles,
                         uint32_t n_control_triangles, const double* points, uint32_t n_points,
                         const dffd_obs2d* obs2d, uint32_t n_obs2d, const double* cameras,
                         uint32_t n_cameras, const dffd_fit_options* options,
                         double* displacements, double* vertices, dffd_fit_report* report) {
    if (!f || !b || !displacements || !vertices || !report) return DFFD_ERR_INVALID_ARGUMENT;
    if (!f->H) return DFFD_ERR_STATE;
    memset(report, 0, sizeof *report);
    dffd_fit_options defaults;
    dffd_fit_options_default(&defaults);
    const dffd_fit_options* o = options ? options : &defaults;
    Problem pr;
    {
        const dffd_status st = setup(pr, f, b, control_triangles, n_control_triangles, points, n_points, obs2d,
                                     n_obs2d, cameras, n_cameras, o, report);
        if (st != DFFD_OK) return st;
    }
    double* S = f->state;
    memset(S, 0, sizeof(double) * pr.n3);
    {
        const dffd_status st = order_controls(pr, control_triangles, n_control_triangles);
        if (st != DFFD_OK) return st;
    }
    morton_order(f, points, n_points);
    for (uint32_t j = 0; j < n_points; ++j) f->hit_tri[j] = kNone;
    const uint32_t n3 = pr.n3;

    // The options' clock, if any (0 without one).
    auto tick = [o]() { return o->clock ? o->clock(o->clock_user) : 0.0; };
    for (uint32_t it = 0; it <= o->iterations; ++it) {
        const double t_start = tick();
        deform(pr, S, f->verts);
        if (n_points) {
            const dffd_status st = attach(pr, it > 0);
            if (st != DFFD_OK) return st;
        }
        double med = 0.0, rms = 0.0;
        // Weights from the distances (the median of the same distances the report shows).
        if (n_points) {
            distance_figures(f, n_points, &med, &rms);
            // distance_figures reordered f->dist: the weights come from r (not after the last
            // attachment, which only gives the final figures).
            if (it < o->iterations) set_weights(pr, o, med);
        }
        const double t_attached = tick();
        if (it == o->iterations) {
            report->median_final = med;
            report->rms_final = rms;
            report->final_attach_seconds = t_attached - t_start;
            break;
        }
        dffd_fit_iteration& rep = report->it[it];
        rep.median_distance = med;
        rep.rms_distance = rms;
        rep.attach_seconds = t_attached - t_start;
        if (n_points) assemble(pr);
        else {
            memset(f->H, 0, sizeof(double) * (size_t)f->row_off[n3]);
            memset(f->b, 0, sizeof(double) * n3);
            pr.E0 = 0.0;
        }
        const double t_assembled = tick();
        rep.assemble_seconds = t_assembled - t_attached;
        // Levenberg-Marquardt on the linearised problem, from S0 = S.
        double* S0 = f->trial;  // keep the linearisation point
        memcpy(S0, S, sizeof(double) * n3);
        double cost = cost_at(pr, S0, S);
        rep.cost_before = cost;
        // Without 2D observations the linearised problem is quadratic: an undamped step (mu = 0,
        // Gauss-Newton) reaches its minimum at once; the damping only comes in if the normal
        // matrix is singular, or with the nonlinear 2D term.
        double mu = n_obs2d ? 1e-6 : 0.0;
        uint32_t steps = 0, accepted = 0;
        uint32_t why = DFFD_FIT_LM_MAX_STEPS;
        while (steps < o->max_lm_steps) {
            // Gradient and Hessian at S.
            double* A = f->A;
            double* g = f->step;  // gradient, then the step
            {
                GradCtx gc{&pr, S0, S, g};
                set_dperm(pr, S0, S);
                if (pr.m < kEnvelopeMin) {
                    for (uint32_t r = 0; r < n3; ++r) g[r] = -f->b[r];
                    hd_rows_small(f, n3, g);
                } else {
                    for_rows(pr, n3, grad_rows, &gc);
                }
            }
            // A = H + lambda K (+ the 2D term below), rows and columns in the factorisation's
            // order (f->perm), the lower envelope only.
            for_rows(pr, pr.m, copy_rows, &pr);
            for (uint32_t i = 0; i < pr.m; ++i)
                for (uint32_t e = f->k_start[i]; e < f->k_start[i + 1]; ++e) {
                    const uint32_t k = f->k_col[e];
                    const double kv = pr.lambda * f->k_val[e];
                    const uint32_t I = f->pos[i], J = f->pos[k];
                    if (kv == 0.0 || J > I) continue;
                    for (int a = 0; a < 3; ++a) A[at(f, 3 * I + a, 3 * J + a)] += kv;
                }
            regulariser(pr, S, g);
            if (n_obs2d) obs2d_terms(pr, S, A, g);
            double gmax = 0.0;
            for (uint32_t r = 0; r < n3; ++r) gmax = fmax(gmax, fabs(g[r]));
            if (!(gmax > 1e-300)) {
                why = DFFD_FIT_LM_OPTIMUM;
                break;
            }
            double dmax = 0.0;
            // Not fmax(dmax, A[..]): GCC 12.2 for AArch64 (Debian 12's g++, native or cross) dies
            // vectorising that reduction over the envelope's scattered diagonal (internal compiler
            // error in vect_transform_reduction at -O3). The same value: a NaN is skipped, as by fmax.
            for (uint32_t r = 0; r < n3; ++r) {
                const double a = A[at(f, r, r)];
                if (a > dmax) dmax = a;
            }
            for (uint32_t r = 0; r < n3; ++r) {
                const double d = fmax(A[at(f, r, r)], 1e-9 * dmax + 1e-300);
                f->diag[r] = d;
                A[at(f, r, r)] += mu * d;
            }
            ++steps;
            if (!cholesky_env(A, n3, f->fenv, f->row_off, pr.workers)) {
                mu = mu == 0.0 ? 1e-6 : mu * 10.0;
                if (mu > 1e16) {
                    why = DFFD_FIT_LM_NO_DECREASE;
                    break;
                }
                continue;
            }
            for (uint32_t I = 0; I < pr.m; ++I)
                for (int a = 0; a < 3; ++a) f->ptmp[3 * I + a] = -g[3 * (size_t)f->perm[I] + a];
            cholesky_env_solve(A, n3, f->fenv, f->row_off, f->ptmp);
            for (uint32_t I = 0; I < pr.m; ++I)  // g is now the step
                for (int a = 0; a < 3; ++a) g[3 * (size_t)f->perm[I] + a] = f->ptmp[3 * I + a];
            double* C = f->g;  // the candidate S + step
            double smax = 0.0;
            for (uint32_t r = 0; r < n3; ++r) {
                C[r] = S[r] + g[r];
                smax = fmax(smax, fabs(g[r]));
            }
            const double c_new = cost_at(pr, S0, C);
            if (c_new < cost) {
                ++accepted;
                const double rel = (cost - c_new) / (cost > 0.0 ? cost : 1.0);
                memcpy(S, C, sizeof(double) * n3);
                cost = c_new;
                if (mu == 0.0) {  // the exact minimum of the quadratic
                    why = DFFD_FIT_LM_OPTIMUM;
                    break;
                }
                mu = fmax(mu * 0.1, 1e-12);
                if (rel < o->cost_tolerance) {
                    why = DFFD_FIT_LM_COST;
                    break;
                }
                if (smax < o->step_tolerance) {
                    why = DFFD_FIT_LM_STEP;
                    break;
                }
            } else {
                if (smax < o->step_tolerance) {
                    why = DFFD_FIT_LM_STEP;
                    break;
                }
                mu = mu == 0.0 ? 1e-6 : mu * 10.0;
                if (mu > 1e16) {
                    why = DFFD_FIT_LM_NO_DECREASE;
                    break;
                }
            }
        }
        rep.solve_seconds = tick() - t_assembled;
        rep.cost_after = cost;
        rep.lm_steps = steps;
        rep.lm_accepted = accepted;
        rep.termination = why;
        report->iterations = it + 1;
        report->cost_final = cost;
        if (o->progress) o->progress(o->progress_user, it, &rep);
    }
    // Outputs in input units: the state is normalised.
    for (uint32_t i = 0; i < b->n_controls; ++i)
        for (int a = 0; a < 3; ++a)
            displacements[3 * (size_t)i + a] = i < pr.m ? S[3 * i + a] * f->L : 0.0;
    memcpy(vertices, f->verts, sizeof(double) * 3 * (size_t)b->n_vertices);
    for (size_t i = 0; i < 3 * (size_t)b->n_vertices; ++i)
        if (!isfinite(vertices[i])) return DFFD_ERR_NUMERIC;
    return DFFD_OK;
}

size_t dffd_fit_envelope_scratch(uint32_t n_controls) {
    const size_t m = n_controls, W = (m + 63) / 64;
    return sizeof(uint64_t) * m * W + sizeof(double) * 3 * m + sizeof(uint32_t) * 5 * m;
}

dffd_status dffd_fit_envelope_blocks(const dffd_binding* b, const uint32_t* control_triangles,
                                     uint32_t n_control_triangles, void* scratch, size_t scratch_bytes,
                                     uint64_t* blocks) {
    if (!b || !blocks || (!control_triangles && n_control_triangles) || ((uintptr_t)scratch & 7)) return DFFD_ERR_INVALID_ARGUMENT;
    const uint32_t m = b->n_mesh_controls;
    for (size_t i = 0; i < 3 * (size_t)n_control_triangles; ++i)
        if (control_triangles[i] >= m) return DFFD_ERR_INVALID_ARGUMENT;
    if (m < kEnvelopeMin) {
        *blocks = (uint64_t)m * (m + 1) / 2;
        return DFFD_OK;
    }
    if (!scratch || scratch_bytes < dffd_fit_envelope_scratch(m)) return DFFD_ERR_CAPACITY;
    const size_t W = ((size_t)m + 63) / 64;
    OrderArrays w;
    w.adj = (uint64_t*)scratch;
    w.U = (double*)(w.adj + (size_t)m * W);
    w.degree = (uint32_t*)(w.U + 3 * (size_t)m);
    w.perm = w.degree + m;
    w.pos = w.perm + m;
    w.first = w.pos + m;
    w.idx = w.first + m;
    envelope_order(b, m, control_triangles, n_control_triangles, w);
    *blocks = envelope_blocks(w.first, m);
    return DFFD_OK;
}

dffd_status dffd_fit_normal_matrix(const dffd_fit* f, double* out) {
    if (!f || !out) return DFFD_ERR_INVALID_ARGUMENT;
    if (!f->H || f->m == 0) return DFFD_ERR_STATE;
    const uint32_t n3 = 3 * f->m;
    for (uint32_t r = 0; r < n3; ++r) {
        const uint32_t R = spos(f, r);
        for (uint32_t c = 0; c < n3; ++c) {
            const uint32_t C = spos(f, c);
            const uint32_t hi = R > C ? R : C, lo = R > C ? C : R;
            out[(size_t)r * n3 + c] = lo >= f->fenv[hi] ? f->H[at(f, hi, lo)] : 0.0;
        }
    }
    return DFFD_OK;
}

dffd_status dffd_fit_linearise(dffd_fit* f, const dffd_binding* b, const double* points, uint32_t n_points,
                               const double* state, const dffd_fit_options* options) {
    if (!f || !b) return DFFD_ERR_INVALID_ARGUMENT;
    if (!f->H) return DFFD_ERR_STATE;
    dffd_fit_options defaults;
    dffd_fit_options_default(&defaults);
    const dffd_fit_options* o = options ? options : &defaults;
    dffd_fit_report report;
    memset(&report, 0, sizeof report);
    Problem pr;
    dffd_status st = setup(pr, f, b, nullptr, 0, points, n_points, nullptr, 0, nullptr, 0, o, &report);
    if (st != DFFD_OK) return st;
    if (state) memcpy(f->state, state, sizeof(double) * pr.n3);
    else memset(f->state, 0, sizeof(double) * pr.n3);
    st = order_controls(pr, nullptr, 0);
    if (st != DFFD_OK) return st;
    deform(pr, f->state, f->verts);
    morton_order(f, points, n_points);
    for (uint32_t j = 0; j < n_points; ++j) f->hit_tri[j] = kNone;
    st = attach(pr, false);
    if (st != DFFD_OK) return st;
    double med = 0.0, rms = 0.0;
    distance_figures(f, n_points, &med, &rms);
    set_weights(pr, o, med);
    assemble(pr);
    return DFFD_OK;
}

}  // extern "C"
