// dffd internal: the envelope Cholesky's kernels (order.cpp), included twice by order.cpp: once
// for the build's own instruction set, once (DFFD_ENV_AVX 1, on x86-64 with GCC) compiled for
// AVX and taken when the processor has it. Both give the same bits: every entry is the same
// dot product, its four running sums in the same order, multiplied then added (no FMA), only
// their registers are wider. No include guard on purpose; order.cpp defines CholCtx, kPanel and
// kParallelCholesky before, and DFFD_ENV_AVX.

// R dot products of a[0] .. a[R - 1] with b, each in a fixed order: four running sums (element p
// into sum p mod 4; the tail's into sum 0), then (s0 + s1) + (s2 + s3). The same bits on every
// machine and for every R (R = 1 is the plain dot product); R rows share each load of b, and
// each row has four independent chains instead of one.
template <int R>
inline void dotn(const double* const* a, const double* b, uint32_t n, double* out) {
    double s[R][4];
    uint32_t p = 0;
#if DFFD_ENV_AVX
    // AVX: the four running sums of a row in one register, lane c holding sum c: the same IEEE
    // operations in the same order as the SSE2 and scalar loops (multiply, then add: no FMA).
    __m256d x[R];
    for (int r = 0; r < R; ++r) x[r] = _mm256_setzero_pd();
    for (; p + 4 <= n; p += 4) {
        const __m256d bv = _mm256_loadu_pd(b + p);
        for (int r = 0; r < R; ++r) x[r] = _mm256_add_pd(x[r], _mm256_mul_pd(_mm256_loadu_pd(a[r] + p), bv));
    }
    for (int r = 0; r < R; ++r) _mm256_storeu_pd(s[r], x[r]);
#elif defined(__SSE2__)
    // The running sums two to a register, lane by lane the same IEEE operations.
    __m128d x[R][2];
    for (int r = 0; r < R; ++r) x[r][0] = x[r][1] = _mm_setzero_pd();
    for (; p + 4 <= n; p += 4) {
        const __m128d b0 = _mm_loadu_pd(b + p), b1 = _mm_loadu_pd(b + p + 2);
        for (int r = 0; r < R; ++r) {
            x[r][0] = _mm_add_pd(x[r][0], _mm_mul_pd(_mm_loadu_pd(a[r] + p), b0));
            x[r][1] = _mm_add_pd(x[r][1], _mm_mul_pd(_mm_loadu_pd(a[r] + p + 2), b1));
        }
    }
    for (int r = 0; r < R; ++r) {
        _mm_storeu_pd(s[r], x[r][0]);
        _mm_storeu_pd(s[r] + 2, x[r][1]);
    }
#else
    for (int r = 0; r < R; ++r) s[r][0] = s[r][1] = s[r][2] = s[r][3] = 0.0;
    for (; p + 4 <= n; p += 4)
        for (int r = 0; r < R; ++r)
            for (int c = 0; c < 4; ++c) s[r][c] += a[r][p + c] * b[p + c];
#endif
    for (; p < n; ++p)
        for (int r = 0; r < R; ++r) s[r][0] += a[r][p] * b[p];
    for (int r = 0; r < R; ++r) out[r] = (s[r][0] + s[r][1]) + (s[r][2] + s[r][3]);
}

inline double dot(const double* a, const double* b, uint32_t n) {
    double d;
    dotn<1>(&a, b, n, &d);
    return d;
}

// Rows a task takes together: 8 with AVX (8 accumulator registers of 16), 4 otherwise.
constexpr uint32_t kGroup = DFFD_ENV_AVX ? 8 : 4;

// dotn for a count known only at run time (1 to kGroup).
inline void dot_rows(const double* const* a, uint32_t count, const double* b, uint32_t n, double* out) {
    switch (count) {
        case 1: dotn<1>(a, b, n, out); break;
        case 2: dotn<2>(a, b, n, out); break;
        case 3: dotn<3>(a, b, n, out); break;
        case 4: dotn<4>(a, b, n, out); break;
#if DFFD_ENV_AVX
        case 5: dotn<5>(a, b, n, out); break;
        case 6: dotn<6>(a, b, n, out); break;
        case 7: dotn<7>(a, b, n, out); break;
        default: dotn<8>(a, b, n, out); break;
#else
        default: break;
#endif
    }
}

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

// Task g: rows p1 + kGroup g .. + kGroup - 1 (below the panel), their entries in the panel's
// columns; the rows that start at the same column for a given column share its loads (dotn).
void panel_rows(void* ctx, uint32_t g, uint32_t) {
    const CholCtx& cc = *(const CholCtx*)ctx;
    const uint32_t n = cc.n;
    const uint32_t i0 = cc.p1 + kGroup * g;
    const uint32_t cnt = n - i0 < kGroup ? n - i0 : kGroup;
    if (cnt < kGroup) {
        for (uint32_t q = 0; q < cnt; ++q) row_entries(cc.A, cc.env, cc.off, i0 + q, cc.p0, cc.p1);
        return;
    }
    // r[q]: row i0 + q shifted so that r[q][j] is its column j (for j >= f[q] only).
    double* r[kGroup];
    uint32_t f[kGroup];
    for (uint32_t q = 0; q < kGroup; ++q) {
        f[q] = cc.env[i0 + q];
        r[q] = cc.A + cc.off[i0 + q];
    }
    for (uint32_t j = cc.p0; j < cc.p1; ++j) {
        const double* rj = cc.A + cc.off[j];
        const uint32_t fj = cc.env[j];
        const double inv = 1.0 / rj[j - fj];
        // The rows that reach column j, in runs of the same start lo = max(f, fj) (a group often
        // straddles two block rows of different envelopes); each run shares its loads of row j.
        uint32_t lo[kGroup];
        bool todo[kGroup];
        for (uint32_t q = 0; q < kGroup; ++q) {
            lo[q] = f[q] > fj ? f[q] : fj;
            todo[q] = f[q] <= j;
        }
        for (uint32_t q = 0; q < kGroup; ++q) {
            if (!todo[q]) continue;
            const double* a[kGroup];
            uint32_t rows[kGroup], nr = 0;
            for (uint32_t k = q; k < kGroup; ++k)
                if (todo[k] && lo[k] == lo[q]) {
                    todo[k] = false;
                    rows[nr] = k;
                    a[nr++] = r[k] + (lo[q] - f[k]);
                }
            double d[kGroup];
            dot_rows(a, nr, rj + (lo[q] - fj), j - lo[q], d);
            for (uint32_t k = 0; k < nr; ++k) {
                double& e = r[rows[k]][j - f[rows[k]]];
                e = (e - d[k]) * inv;
            }
        }
    }
}

// The factorisation (cholesky_env in fit_internal.h): the panels' own rows serially, then the
// later rows' entries in the panel's columns on the workers.
bool cholesky(double* A, uint32_t n, const uint32_t* env, const uint64_t* off, const Workers& workers) {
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
        // The rows after the last one whose envelope reaches the panel have nothing in its
        // columns: no tasks for them (in a reverse Cuthill-McKee order most rows are there).
        uint32_t last = n;
        while (last > p1 && env[last - 1] >= p1) --last;
        if (last == p1) continue;
        run_tasks(n >= kParallelCholesky ? workers : kInline, (last - p1 + kGroup - 1) / kGroup, panel_rows, &cc);
    }
    return true;
}
