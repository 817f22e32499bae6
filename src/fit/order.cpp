// dffd: the fit's normal matrices: the controls' order, the envelope storage and its Cholesky
// factorisation (see fit_internal.h).
//
// The order of the controls in the factorisation and its envelope. Controls i and k are coupled
// (block (i, k) of the normal matrix may be non-zero) when some model facet's or vertex's Sibson
// rows hold both, or a control facet joins them (the stiffness). Up to kEnvelopeMin controls the
// natural order and the dense factorisation; beyond, reverse Cuthill-McKee (BFS from a vertex of
// least degree, neighbours by increasing degree then index, each component in turn, reversed),
// whose envelope is a small fraction of the dense triangle for surface-like coupling, and the
// envelope factorisation then costs sum over rows of (row width)^2 / 2 instead of n^3 / 6.
//
// The factorisation keeps a fixed loop order (no reassociation: the same bits on every machine).
#include "fit_internal.h"

#include <math.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
// The AVX kernels: x86-64 with GCC (its target pragma), taken when the processor and the
// operating system have AVX (libgcc's __builtin_cpu_supports checks both).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(DFFD_NO_AVX)
#define DFFD_FIT_AVX_DISPATCH 1
#include <immintrin.h>
#else
#define DFFD_FIT_AVX_DISPATCH 0
#endif

namespace dffd {
namespace fit {

namespace {

constexpr uint32_t kPanel = 32;

struct CholCtx {
    double* A;
    uint32_t n;
    const uint32_t* env;
    const uint64_t* off;  // row i's entries env[i] .. i start at A + off[i]
    uint32_t p0, p1;      // the panel's columns
};

// From this order on, the panels' rows are dealt to the workers.
constexpr uint32_t kParallelCholesky = 128;

namespace base {
#define DFFD_ENV_AVX 0
#include "envelope_kernels.h"
#undef DFFD_ENV_AVX
}  // namespace base

#if DFFD_FIT_AVX_DISPATCH
#pragma GCC push_options
#pragma GCC target("avx")
namespace avx {
#define DFFD_ENV_AVX 1
#include "envelope_kernels.h"
#undef DFFD_ENV_AVX
}  // namespace avx
#pragma GCC pop_options
#endif

using base::dot;

#if DFFD_FIT_AVX_DISPATCH
inline bool cholesky_avx_usable() { return __builtin_cpu_supports("avx"); }
#endif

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

}  // namespace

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
bool cholesky_env(double* A, uint32_t n, const uint32_t* env, const uint64_t* off, const Workers& workers) {
#if DFFD_FIT_AVX_DISPATCH
    if (cholesky_avx_usable()) return avx::cholesky(A, n, env, off, workers);
#endif
    return base::cholesky(A, n, env, off, workers);
}

bool cholesky_env_avx_available() {
#if DFFD_FIT_AVX_DISPATCH
    return cholesky_avx_usable();
#else
    return false;
#endif
}

bool cholesky_env_kernel(double* A, uint32_t n, const uint32_t* env, const uint64_t* off, const Workers& workers,
                         bool avx_kernel) {
#if DFFD_FIT_AVX_DISPATCH
    if (avx_kernel && cholesky_avx_usable()) return avx::cholesky(A, n, env, off, workers);
#endif
    return base::cholesky(A, n, env, off, workers);
}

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

dffd_status order_controls(const FitRun& pr, const uint32_t* control_triangles, uint32_t n_control_triangles) {
    dffd_fit_work* f = pr.w;
    const uint32_t m = pr.m;
    const OrderArrays w{f->coupling, f->ctrl_scratch, f->perm, f->pos, f->bfirst, f->rows_ctrl, f->rows_U};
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

}  // namespace fit
}  // namespace dffd

using namespace dffd::fit;

extern "C" {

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

}  // extern "C"
