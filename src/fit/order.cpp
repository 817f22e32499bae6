// dffd: the fit's normal matrices: the controls' order, the envelope storage and its Cholesky
// factorisation (see fit_internal.h).
//
// The order of the controls in the factorisation and its envelope. Controls i and k are coupled
// (block (i, k) of the normal matrix may be non-zero) when some model facet's or vertex's Sibson
// rows hold both, or a control facet joins them (the stiffness). Up to kEnvelopeMin controls the
// natural order and the dense factorisation; beyond, reverse Cuthill-McKee (BFS from a vertex of
// least degree moved to a pseudo-peripheral one by George and Liu's search, neighbours by
// increasing degree then index, each component in turn, reversed), whose envelope is a small
// fraction of the dense triangle for surface-like coupling, and the
// envelope factorisation then costs sum over rows of (row width)^2 / 2 instead of n^3 / 6. The
// fit keeps the coupling as adjacency lists, built in the memory of its matrices before their
// assembly (no memory of its own, none growing with m^2: they are at most twice the envelope);
// the planner (dffd_fit_envelope_blocks) as bits in the caller's scratch.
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

// Which controls are coupled, for the controls [c0, c1): bit k of row i - c0 (W words a row) is
// set when controls i and k share a model facet's or vertex's Sibson rows or a control triangle
// (i with itself included). idx (m) and U (3 m) hold a facet's merged rows.
void couple_rows(const dffd_binding* b, uint32_t m, const uint32_t* control_triangles, uint32_t n_control_triangles,
                 uint64_t* bits, size_t W, uint32_t c0, uint32_t c1, uint32_t* idx, double* U) {
    memset(bits, 0, sizeof(uint64_t) * W * (c1 - c0));
    auto couple_all = [&](const uint32_t* id, uint32_t n) {
        for (uint32_t s = 0; s < n; ++s) {
            if (id[s] - c0 >= c1 - c0) continue;  // outside [c0, c1) (unsigned)
            uint64_t* row = bits + (size_t)(id[s] - c0) * W;
            for (uint32_t t = 0; t < n; ++t) row[id[t] >> 6] |= 1ull << (id[t] & 63);
        }
    };
    for (uint32_t t = 0; t < b->n_triangles; ++t)
        couple_all(idx, facet_union(b, m, b->triangles + 3 * (size_t)t, idx, U));
    for (uint32_t k = 0; k < b->n_vertices; ++k) {  // vertices in no facet (2D observations)
        uint32_t n = 0;
        for (uint32_t e = b->row_start[k]; e < b->row_start[k + 1]; ++e)
            if (b->col[e] < m) idx[n++] = b->col[e];
        couple_all(idx, n);
    }
    for (uint32_t t = 0; t < n_control_triangles; ++t) couple_all(control_triangles + 3 * (size_t)t, 3);
}

// The coupling graph as bits (the planner's: m rows of W words) or as adjacency lists (the fit's:
// control i's neighbours adj[start[i] .. start[i + 1]), increasing); either way each control's
// neighbours in increasing order, itself included, so the order below is the same.
struct BitGraph {
    const uint64_t* bits;
    size_t W;
    uint32_t degree(uint32_t i) const {
        uint32_t d = 0;
        for (size_t q = 0; q < W; ++q) d += (uint32_t)__builtin_popcountll(bits[i * W + q]);
        return d;
    }
    template <class F>
    void each(uint32_t i, F f) const {
        const uint64_t* row = bits + (size_t)i * W;
        for (size_t q = 0; q < W; ++q)
            for (uint64_t x = row[q]; x; x &= x - 1) f((uint32_t)(q * 64 + (size_t)__builtin_ctzll(x)));
    }
};

struct ListGraph {
    const uint32_t* start;
    const uint32_t* adj;
    uint32_t degree(uint32_t i) const { return start[i + 1] - start[i]; }
    template <class F>
    void each(uint32_t i, F f) const {
        for (uint32_t e = start[i]; e < start[i + 1]; ++e) f(adj[e]);
    }
};

// The adjacency lists of the coupling (ListGraph) in start (m + 1) and adj (cap entries), built
// from the coupling bits of as many controls at a time as bits (words) holds: false when adj
// cannot hold them or bits not one row.
bool coupling_lists(const dffd_binding* b, uint32_t m, const uint32_t* control_triangles,
                    uint32_t n_control_triangles, uint64_t* bits, size_t words, uint32_t* start, uint32_t* adj,
                    size_t cap, uint32_t* idx, double* U) {
    const size_t W = ((size_t)m + 63) / 64;
    const size_t chunk = words / W < m ? words / W : m;
    if (chunk == 0) return false;
    size_t nnz = 0;
    for (uint32_t c0 = 0; c0 < m; c0 += (uint32_t)chunk) {
        const uint32_t c1 = m - c0 < chunk ? m : c0 + (uint32_t)chunk;
        couple_rows(b, m, control_triangles, n_control_triangles, bits, W, c0, c1, idx, U);
        const BitGraph g{bits, W};
        for (uint32_t i = c0; i < c1; ++i) {
            start[i] = (uint32_t)nnz;
            if (nnz + g.degree(i - c0) > cap) return false;
            g.each(i - c0, [&](uint32_t k) { adj[nnz++] = k; });
        }
    }
    start[m] = (uint32_t)nnz;
    return true;
}

// Breadth-first levels from s over the controls not yet ordered (pos kNone), in q (free memory:
// the unfilled end of perm), marking the reached with `mark` in stamp: the number of levels;
// [*last, *end) in q is the last level.
template <class G>
uint32_t bfs_levels(const G& g, uint32_t s, const uint32_t* pos, uint32_t* q, uint32_t* stamp, uint32_t mark,
                    uint32_t* last, uint32_t* end) {
    uint32_t head = 0, tail = 0, levels = 0, level_start = 0;
    q[tail++] = s;
    stamp[s] = mark;
    while (head < tail) {
        level_start = head;
        const uint32_t level_end = tail;
        ++levels;
        for (; head < level_end; ++head)
            g.each(q[head], [&](uint32_t y) {
                if (pos[y] != kNone || stamp[y] == mark) return;
                stamp[y] = mark;
                q[tail++] = y;
            });
    }
    *last = level_start;
    *end = tail;
    return levels;
}

// A pseudo-peripheral control of s's component (George and Liu): from s, the least-degree control
// of the last breadth-first level, while that deepens the levels (narrower levels, a smaller
// envelope: -23% at 10^4 controls on the head split twice, bench_ordering). q: free memory for
// the levels; *mark: the last stamp used (each search takes the next).
template <class G>
uint32_t pseudo_peripheral(const G& g, uint32_t s, const uint32_t* degree, const uint32_t* pos, uint32_t* q,
                           uint32_t* stamp, uint32_t* mark) {
    uint32_t last = 0, end = 0;
    uint32_t depth = bfs_levels(g, s, pos, q, stamp, ++*mark, &last, &end);
    for (int round = 0; round < 8; ++round) {
        uint32_t x = kNone;
        for (uint32_t e = last; e < end; ++e) {
            const uint32_t y = q[e];
            if (x == kNone || degree[y] < degree[x] || (degree[y] == degree[x] && y < x)) x = y;
        }
        uint32_t l2 = 0, e2 = 0;
        const uint32_t d2 = bfs_levels(g, x, pos, q, stamp, ++*mark, &l2, &e2);
        if (d2 <= depth) break;
        s = x;
        depth = d2;
        last = l2;
        end = e2;
    }
    return s;
}

// Reverse Cuthill-McKee of the graph g into perm and pos, and the envelope's first block column
// of each block row in the new order (degree, stamp: m each of scratch). Each component starts
// from a pseudo-peripheral control found from its least-degree one.
template <class G>
void rcm_order(const G& g, uint32_t m, uint32_t* degree, uint32_t* perm, uint32_t* pos, uint32_t* first_col,
               uint32_t* stamp) {
    for (uint32_t i = 0; i < m; ++i) degree[i] = g.degree(i);
    for (uint32_t i = 0; i < m; ++i) stamp[i] = 0;
    uint32_t mark = 0;
    // Cuthill-McKee into perm (perm doubles as the BFS queue); pos marks the visited.
    for (uint32_t i = 0; i < m; ++i) pos[i] = kNone;
    uint32_t head = 0, tail = 0;
    while (tail < m) {
        uint32_t start = kNone;
        for (uint32_t i = 0; i < m; ++i)
            if (pos[i] == kNone && (start == kNone || degree[i] < degree[start])) start = i;
        start = pseudo_peripheral(g, start, degree, pos, perm + tail, stamp, &mark);
        pos[start] = tail;
        perm[tail++] = start;
        while (head < tail) {
            const uint32_t x = perm[head++];
            const uint32_t first = tail;
            g.each(x, [&](uint32_t y) {
                if (pos[y] != kNone) return;
                // Insert y into [first, tail) by (degree, index).
                uint32_t at_q = tail++;
                while (at_q > first && (degree[perm[at_q - 1]] > degree[y] ||
                                        (degree[perm[at_q - 1]] == degree[y] && perm[at_q - 1] > y))) {
                    perm[at_q] = perm[at_q - 1];
                    --at_q;
                }
                perm[at_q] = y;
                pos[y] = 0;  // visited (the final positions are set below)
            });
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
        g.each(perm[I], [&](uint32_t k) { first = pos[k] < first ? pos[k] : first; });
        first_col[I] = first;
    }
}

// The natural order and the whole triangle (below kEnvelopeMin controls).
void natural_order(uint32_t m, uint32_t* perm, uint32_t* pos, uint32_t* first) {
    for (uint32_t i = 0; i < m; ++i) {
        perm[i] = pos[i] = i;
        first[i] = 0;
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
#else
    (void)avx_kernel;  // no AVX kernels in this build: the build's own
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
    if (m < kEnvelopeMin) {
        natural_order(m, f->perm, f->pos, f->bfirst);
    } else {
        // The coupling's lists in H and its bits in factor (both free until the assembly; each
        // 72 bytes a block). The lists need 2 entries a coupled pair, and each pair is a block of
        // the envelope: when they do not fit, neither does the envelope.
        if (18 * (size_t)f->cap_blocks <= (size_t)m + 1) return DFFD_ERR_CAPACITY;  // not even the offsets
        uint32_t* start = (uint32_t*)f->H;
        size_t cap = 18 * (size_t)f->cap_blocks - (m + 1);
        cap = cap < 0xffffffffu ? cap : 0xffffffffu;  // the lists' offsets are 32-bit
        if (!coupling_lists(pr.b, m, control_triangles, n_control_triangles, (uint64_t*)f->factor,
                            9 * (size_t)f->cap_blocks, start, start + m + 1, cap, f->rows_ctrl, f->rows_U))
            return DFFD_ERR_CAPACITY;
        rcm_order(ListGraph{start, start + m + 1}, m, f->ctrl_scratch, f->perm, f->pos, f->bfirst, f->rows_pos);
    }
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

bool order_from_lists(const dffd_binding* b, uint32_t m, const uint32_t* control_triangles,
                      uint32_t n_control_triangles, uint64_t* bits, size_t words, uint32_t* start, uint32_t* adj,
                      size_t cap, uint32_t* scratch, double* U, uint32_t* perm, uint32_t* pos, uint32_t* first) {
    if (!coupling_lists(b, m, control_triangles, n_control_triangles, bits, words, start, adj, cap, scratch, U))
        return false;
    rcm_order(ListGraph{start, adj}, m, scratch + m, perm, pos, first, scratch + 2 * (size_t)m);
    return true;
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
    uint64_t* bits = (uint64_t*)scratch;
    double* U = (double*)(bits + (size_t)m * W);
    uint32_t* degree = (uint32_t*)(U + 3 * (size_t)m);
    uint32_t* perm = degree + m;
    uint32_t* pos = perm + m;
    uint32_t* first = pos + m;
    uint32_t* idx = first + m;
    couple_rows(b, m, control_triangles, n_control_triangles, bits, W, 0, m, idx, U);
    rcm_order(BitGraph{bits, W}, m, degree, perm, pos, first, idx);
    *blocks = envelope_blocks(first, m);
    return DFFD_OK;
}

}  // extern "C"
