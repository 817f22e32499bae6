// dffd: the fit's normal equations, assembled from the attachments and the 2D observations, and
// the cost and gradient of the linearised problem (see fit_internal.h).
#include "fit_internal.h"

#include "closest_pass.h"

#include <math.h>
#include <string.h>

namespace dffd {
namespace fit {

namespace {

inline void normalise(const dffd_fit_work* f, const double* x, double* out) {
    const double inv = 1.0 / f->L;
    out[0] = (x[0] - f->centre[0]) * inv;
    out[1] = (x[1] - f->centre[1]) * inv;
    out[2] = (x[2] - f->centre[2]) * inv;
}

// Normalised deformed position of vertex k for state S.
void vertex_at(const FitRun& pr, uint32_t k, const double* S, double* out) {
    const dffd_binding* b = pr.b;
    normalise(pr.w, b->rest + 3 * (size_t)k, out);
    dffd::add_row(b, k, S, pr.m, out);
}

}  // namespace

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

namespace {

// A facet's rows (controls and U as facet_union's), merged into the scratch idx / U. (A cache
// of every facet's merged rows, kept through the fit, made no measurable difference: the block
// updates below dominate.)
struct FacetRows {
    const uint32_t* idx;
    const double* U;
    uint32_t n;
};

inline FacetRows facet_rows(const dffd_fit_work* f, const dffd_binding* b, uint32_t m, uint32_t t, uint32_t* idx, double* U) {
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
inline void positions(const dffd_fit_work* f, const uint32_t* idx, uint32_t n, uint32_t* P, uint64_t* Rb) {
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
    const FitRun* pr;
    uint32_t n_facets;
    uint32_t mid;  // the first half is items [0, mid)
};

// The halves' split: where the items' estimated costs reach half their sum. An item's block
// updates grow as the square of its merged row's length, estimated by the sum of the three
// vertices' row lengths, times the operations per block. Depends only on the attachments, not on the workers.
uint32_t balanced_mid(const FitRun& pr, uint32_t n_facets) {
    const dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    const uint32_t E = pr.n_edge_hits, items = E + n_facets;
    auto cost = [&](uint32_t item) -> double {
        const uint32_t t = item < E ? f->hit_tri[f->edge_hits[item]] : f->facet_list[item - E];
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
void accumulate(const FitRun& pr, uint32_t n_facets, double* H6, double* bp, uint32_t lo, uint32_t hi, uint32_t w) {
    dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    const uint32_t m = pr.m;
    const uint32_t mc = f->max_controls;
    uint32_t* idx = f->rows_ctrl + (size_t)mc * w;
    uint32_t* P = f->rows_pos + (size_t)mc * w;
    uint64_t* Rb = f->rows_base + (size_t)mc * w;
    const bool natural = pr.m < kEnvelopeMin;  // pos is the identity, bfirst zero
    double* val = f->rows_val + 3 * (size_t)mc * w;
    double* Us = f->rows_U + 3 * (size_t)mc * w;  // 3 per control
    const uint32_t E = pr.n_edge_hits;
    for (uint32_t e = lo; e < hi && e < E; ++e) {
        // The combined Sibson row of the attachment point: g = sum_v beta_v u_v.
        const uint32_t j = f->edge_hits[e];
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
            double c[3];
            const double len = facet_cross(f->verts, tri, c);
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

// The assembly's two tasks: task `part` takes half of the items, whole, into its own H6 (f->factor,
// or f->H, free until the expansion) and its own part of b, summed afterwards: always two
// halves, so the result does not depend on the number of workers. (Dealing the block rows to
// the workers instead, into one H6, made them share cache lines in the packed storage: slower.)
void assemble_task(void* ctx, uint32_t part, uint32_t w) {
    const AssembleCtx& ac = *(const AssembleCtx*)ctx;
    const FitRun& pr = *ac.pr;
    dffd_fit_work* f = pr.w;
    double* bp = f->b_half + (size_t)pr.n3 * part;
    memset(bp, 0, sizeof(double) * pr.n3);
    const uint32_t items = pr.n_edge_hits + ac.n_facets;
    double* H6 = part == 0 ? f->factor : f->H;
    memset(H6, 0, sizeof(double) * 6 * (size_t)f->block_off[pr.m]);
    accumulate(pr, ac.n_facets, H6, bp, part == 0 ? 0 : ac.mid, part == 0 ? ac.mid : items, w);
}

// The passes over the stored matrices (the expansion of H6 into H, the cost's and the
// gradient's products with H, the copy of H into the factorisation's matrix) go to the workers
// in runs of kRowRun rows from kEnvelopeMin controls on (below, they take microseconds); each
// row is computed as alone.
constexpr uint32_t kRowRun = 32;

void for_rows(const FitRun& pr, uint32_t rows, dffd_task_fn fn, void* ctx) {
    run_tasks(pr.m >= kEnvelopeMin ? pr.workers : kInline, (rows + kRowRun - 1) / kRowRun, fn, ctx);
}

// Block rows [t kRowRun, ...) of H from H6: block (i, k) is H6's (i, k) for k >= i, else its
// (k, i) (the blocks are symmetric 3 x 3). Each task writes only its own rows.
void expand_rows(void* ctx, uint32_t t, uint32_t) {
    const FitRun& pr = *(const FitRun*)ctx;
    const dffd_fit_work* f = pr.w;
    const uint32_t m = pr.m;
    const double* H6 = f->factor;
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

// Cost of the linearised problem at S = S0 + d (S0 the linearisation point, d = S - S0).

struct RowCtx {
    const FitRun* pr;
    const double* S0;
    const double* S;
    double* out;
};

// out[r] = H_r . (S - S0) for the rows with S_r != S0_r (the others are not read).
// s + (H d)_R for row R of the factorisation's order, d in that order (f->dperm): the row's
// stored entries (columns fenv[R] .. R), then its entries right of the diagonal, read down
// column R (the rows C > R whose envelope reaches R, up to cover_end[R]): one running sum in
// column order. With one worker, or below kEnvelopeMin controls, hd_rows_scatter adds the same
// terms in the same order.
inline double h_row(const dffd_fit_work* f, uint32_t R, double s) {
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
inline uint32_t spos(const dffd_fit_work* f, uint32_t r) { return 3 * f->pos[r / 3] + r % 3; }

// f->dperm = S - S0 in the factorisation's order.
void set_dperm(const FitRun& pr, const double* S0, const double* S) {
    dffd_fit_work* f = pr.w;
    for (uint32_t i = 0; i < pr.m; ++i)
        for (int a = 0; a < 3; ++a) f->dperm[3 * f->pos[i] + a] = S[3 * i + a] - S0[3 * i + a];
}

// Below kEnvelopeMin controls (the controls' own order, every entry stored), and with one worker
// beyond: out[r] += H_r . d for every row, in one pass down the stored rows (contiguous reads),
// where h_row reads each row's part right of the diagonal down a column, one cache line a term.
// In the factorisation's order (acc, the
// assembly's scratch b_half): row R's value is its start plus its stored part left of the
// diagonal, then the terms H[C][R] d[C] of the rows C > R that reach column R, added in
// increasing C -- the same operations in the same order as h_row, so the same bits. A block's
// three rows share their first column: their row parts run as three chains over it, then their
// entries go to the rows left of them (each element one product and one sum: vectorised
// without changing them).
void hd_rows_scatter(const dffd_fit_work* f, uint32_t n3, double* __restrict out, double* __restrict acc) {
    const double* __restrict dp = f->dperm;
    const uint32_t* perm = f->perm;
    for (uint32_t R = 0; R < n3; ++R) acc[R] = out[3 * perm[R / 3] + R % 3];
    for (uint32_t R0 = 0; R0 < n3; R0 += 3) {
        const uint32_t fr = f->fenv[R0];
        const double* __restrict r0 = f->H + f->row_off[R0];
        const double* __restrict r1 = f->H + f->row_off[R0 + 1];
        const double* __restrict r2 = f->H + f->row_off[R0 + 2];
        double s0 = acc[R0], s1 = acc[R0 + 1], s2 = acc[R0 + 2];
        for (uint32_t C = fr; C < R0; ++C) {
            const double d = dp[C];
            s0 += r0[C - fr] * d;
            s1 += r1[C - fr] * d;
            s2 += r2[C - fr] * d;
        }
        const uint32_t o = R0 - fr;  // the diagonal block's first column in the rows
        s0 += r0[o] * dp[R0];
        s1 += r1[o] * dp[R0];
        s1 += r1[o + 1] * dp[R0 + 1];
        s2 += r2[o] * dp[R0];
        s2 += r2[o + 1] * dp[R0 + 1];
        s2 += r2[o + 2] * dp[R0 + 2];
        acc[R0] = s0;
        acc[R0 + 1] = s1;
        acc[R0 + 2] = s2;
        // The rows' entries left of the diagonal, to the rows they stand for, in increasing R.
        for (uint32_t a = 0; a < 3; ++a) {
            const uint32_t R = R0 + a;
            const double* __restrict row = f->H + f->row_off[R];
            const double dr = dp[R];
            for (uint32_t C = fr; C < R; ++C) acc[C] += row[C - fr] * dr;
        }
    }
    for (uint32_t R = 0; R < n3; ++R) out[3 * perm[R / 3] + R % 3] = acc[R];
}

void h_rows(void* ctx, uint32_t t, uint32_t) {
    const RowCtx& rc = *(const RowCtx*)ctx;
    const uint32_t n3 = rc.pr->n3;
    const uint32_t end = (t + 1) * kRowRun < n3 ? (t + 1) * kRowRun : n3;
    for (uint32_t r = t * kRowRun; r < end; ++r) {
        if (rc.S[r] - rc.S0[r] == 0.0) continue;
        rc.out[r] = h_row(rc.pr->w, spos(rc.pr->w, r), 0.0);
    }
}

struct GradCtx {
    const FitRun* pr;
    const double* S0;
    const double* S;
    double* g;
};

// g_r = H_r . (S - S0) - b_r.
void grad_rows(void* ctx, uint32_t t, uint32_t) {
    const GradCtx& gc = *(const GradCtx*)ctx;
    const dffd_fit_work* f = gc.pr->w;
    const uint32_t n3 = gc.pr->n3;
    const uint32_t end = (t + 1) * kRowRun < n3 ? (t + 1) * kRowRun : n3;
    for (uint32_t r = t * kRowRun; r < end; ++r) gc.g[r] = h_row(f, spos(f, r), -f->rhs[r]);
}

// Block rows I of the factorisation's matrix (runs of kRowRun): H's, stored the same way.
void copy_rows(void* ctx, uint32_t t, uint32_t) {
    const FitRun& pr = *(const FitRun*)ctx;
    dffd_fit_work* f = pr.w;
    const uint32_t end = (t + 1) * kRowRun < pr.m ? (t + 1) * kRowRun : pr.m;
    const uint64_t b = f->row_off[3 * t * kRowRun], e = f->row_off[3 * end];
    memcpy(f->factor + b, f->H + b, sizeof(double) * (size_t)(e - b));
}

}  // namespace

// Assembles H3, b3 and E0 from the attachments: a serial pass over the attractors (E0, the face
// hits' per-facet sums, the list of edge and vertex hits), then the two halves in parallel.
void assemble(FitRun& pr) {
    dffd_fit_work* f = pr.w;
    const uint32_t n3 = pr.n3;
    const uint32_t m = pr.m;
    double* H6 = f->factor;  // scratch until the LM copies H into A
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
            f->edge_hits[n_edge++] = j;
        }
    }
    pr.E0 = E0;
    pr.n_edge_hits = n_edge;
    AssembleCtx ac{&pr, n_facets, balanced_mid(pr, n_facets)};
    run_tasks(pr.workers, 2, assemble_task, &ac);
    const double* H6b = f->H;
    for (size_t k = 0; k < 6 * (size_t)f->block_off[m]; ++k) H6[k] += H6b[k];
    for (uint32_t r = 0; r < n3; ++r) f->rhs[r] = f->b_half[r] + f->b_half[n3 + r];
    for (uint32_t q = 0; q < n_facets; ++q) f->facet_used[f->facet_list[q]] = 0;
    // Expand H6 into H (for_rows: on the workers from kEnvelopeMin controls on).
    for_rows(pr, m, expand_rows, &pr);
}

// 2D observations at state S: cost, and (if Hout / gout not NULL) the Gauss-Newton Hessian,
// added into the lower triangle of the reordered matrix (rows and columns by f->pos), and the
// gradient (in control order).
double obs2d_terms(const FitRun& pr, const double* S, double* Hout, double* gout) {
    const dffd_fit_work* f = pr.w;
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
        if (!Hout && !gout) continue;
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
            if (gout)
                for (int a = 0; a < 3; ++a) gout[3 * i + a] += pr.c2 * ui * Jte[a];
            if (!Hout) continue;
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

// Landmark pairs at state S: cost, and (if Hout / gout not NULL) their matrix, added into the
// lower envelope of the factorisation's matrix, and their gradient (control order). The model
// point of pair l is sum_v beta_v p_v(S), linear in S: e_l = (sum_v beta_v p_v - t_l) / L, and
// de_l / dS_i = g_i I with g_i = sum_v beta_v u_vi (the union of the three vertices' Sibson rows,
// facet_union's). Worker 0's row scratch holds the union (the LM loop runs on the caller's thread).
double landmark_terms(const FitRun& pr, const double* S, double* Hout, double* gout) {
    const dffd_fit_work* f = pr.w;
    const dffd_binding* b = pr.b;
    uint32_t* idx = f->rows_ctrl;
    double* U = f->rows_U;
    double* g = f->rows_val;
    double cost = 0.0;
    for (uint32_t l = 0; l < pr.n_landmarks; ++l) {
        const dffd_fit_landmark& lm = pr.landmarks[l];
        const double v = pr.landmark_w * lm.weight;
        if (v == 0.0) continue;
        double e[3], t[3];
        normalise(f, lm.target, t);
        for (int a = 0; a < 3; ++a) e[a] = -t[a];
        for (int k = 0; k < 3; ++k) {
            if (lm.bary[k] == 0.0) continue;
            double X[3];
            vertex_at(pr, lm.vertex[k], S, X);
            for (int a = 0; a < 3; ++a) e[a] += lm.bary[k] * X[a];
        }
        cost += 0.5 * v * ((e[0] * e[0] + e[1] * e[1]) + e[2] * e[2]);
        if (!Hout && !gout) continue;
        const uint32_t n = facet_union(b, pr.m, lm.vertex, idx, U);
        for (uint32_t s = 0; s < n; ++s)
            g[s] = (lm.bary[0] * U[3 * (size_t)s] + lm.bary[1] * U[3 * (size_t)s + 1]) + lm.bary[2] * U[3 * (size_t)s + 2];
        for (uint32_t s = 0; s < n; ++s) {
            const uint32_t i = idx[s];
            if (gout)
                for (int a = 0; a < 3; ++a) gout[3 * i + a] += v * g[s] * e[a];
            if (!Hout) continue;
            const uint32_t I = f->pos[i];
            for (uint32_t u = 0; u < n; ++u) {
                const uint32_t C = f->pos[idx[u]];
                if (C > I) continue;  // the lower triangle, what the factorisation reads
                const double gg = v * g[s] * g[u];
                for (int a = 0; a < 3; ++a) Hout[at(f, 3 * I + a, 3 * C + a)] += gg;
            }
        }
    }
    return cost;
}

// The landmarks' RMS distance to their targets at S, input units (0 without landmarks).
double landmark_rms(const FitRun& pr, const double* S) {
    if (pr.n_landmarks == 0) return 0.0;
    double ss = 0.0;
    for (uint32_t l = 0; l < pr.n_landmarks; ++l) {
        const dffd_fit_landmark& lm = pr.landmarks[l];
        double e[3], t[3];
        normalise(pr.w, lm.target, t);
        for (int a = 0; a < 3; ++a) e[a] = -t[a];
        for (int k = 0; k < 3; ++k) {
            if (lm.bary[k] == 0.0) continue;
            double X[3];
            vertex_at(pr, lm.vertex[k], S, X);
            for (int a = 0; a < 3; ++a) e[a] += lm.bary[k] * X[a];
        }
        ss += (e[0] * e[0] + e[1] * e[1]) + e[2] * e[2];
    }
    return sqrt(ss / pr.n_landmarks) * pr.w->L;
}

double cost_at(const FitRun& pr, const double* S0, const double* S) {
    const dffd_fit_work* f = pr.w;
    const uint32_t n3 = pr.n3;
    // 3D: 1/2 (E0 - 2 b.d + d^T H d)
    RowCtx rc{&pr, S0, S, f->Hd};
    set_dperm(pr, S0, S);
    if (pr.m < kEnvelopeMin || pr.workers.count <= 1) {
        memset(f->Hd, 0, sizeof(double) * n3);
        hd_rows_scatter(f, n3, f->Hd, pr.w->b_half);
    } else
        for_rows(pr, n3, h_rows, &rc);
    double bd = 0.0, dHd = 0.0;
    for (uint32_t r = 0; r < n3; ++r) {
        const double dr = S[r] - S0[r];
        if (dr == 0.0) continue;
        bd += f->rhs[r] * dr;
        dHd += dr * f->Hd[r];
    }
    double c = 0.5 * (pr.E0 - 2.0 * bd + dHd);
    c += regulariser(pr, S, nullptr);
    if (pr.n_obs2d) c += obs2d_terms(pr, S, nullptr, nullptr);
    if (pr.n_landmarks) c += landmark_terms(pr, S, nullptr, nullptr);
    return c;
}

void gradient_3d(const FitRun& pr, const double* S0, const double* S, double* g) {
    GradCtx gc{&pr, S0, S, g};
    set_dperm(pr, S0, S);
    if (pr.m < kEnvelopeMin || pr.workers.count <= 1) {
        for (uint32_t r = 0; r < pr.n3; ++r) g[r] = -pr.w->rhs[r];
        hd_rows_scatter(pr.w, pr.n3, g, pr.w->b_half);
    } else {
        for_rows(pr, pr.n3, grad_rows, &gc);
    }
}

void copy_normal_matrix(const FitRun& pr) { for_rows(pr, pr.m, copy_rows, (void*)&pr); }

}  // namespace fit
}  // namespace dffd
