// dffd: eigen decomposition of small symmetric matrices by the cyclic Jacobi method (Golub & Van
// Loan, Matrix Computations, section 8.5): rotations annihilate the off-diagonal entries one by
// one until they are negligible against the diagonal. Plain arrays, a fixed operation order, no
// allocation, no recursion: the same bits on every target. Used by the alignment (3, 4 and 7)
// and the patch fits (3).
#ifndef DFFD_JACOBI_H
#define DFFD_JACOBI_H

#include <math.h>

namespace dffd {

// a: N x N symmetric (row-major; the lower triangle is read). Eigenvalues increasing into w,
// eigenvectors (if v is not NULL) into the matching columns of v (row-major N x N),
// orthonormal. false if an entry is not finite or the sweeps do not converge (they converge
// quadratically: a 7 x 7 matrix takes 5 to 8 sweeps).
template <int N>
inline bool jacobi_eigen(const double* m, double* w, double* v_out) {
    double a[N][N], v[N][N];
    for (int i = 0; i < N; ++i)
        for (int j = 0; j < N; ++j) {
            a[i][j] = i >= j ? m[N * i + j] : m[N * j + i];
            v[i][j] = i == j ? 1.0 : 0.0;
            if (!isfinite(a[i][j])) return false;
        }
    bool converged = false;
    for (int sweep = 0; sweep < 64 && !converged; ++sweep) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < N; ++i) {
            diag += a[i][i] * a[i][i];
            for (int j = i + 1; j < N; ++j) off += a[i][j] * a[i][j];
        }
        // Negligible: the off-diagonal entries at about the diagonal's rounding (relative 1e-15;
        // rotations leave residues of that order, so a smaller bound might never be met).
        if (off == 0.0 || off <= 1e-30 * diag) {
            converged = true;
            break;
        }
        for (int p = 0; p < N - 1; ++p)
            for (int q = p + 1; q < N; ++q) {
                const double apq = a[p][q];
                if (apq == 0.0) continue;
                // The rotation that zeroes a[p][q]: t = tan(angle), the smaller root (stable).
                const double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                const double sign = theta >= 0.0 ? 1.0 : -1.0;
                const double t = fabs(theta) > 1e150 ? 0.5 / theta : sign / (fabs(theta) + sqrt(theta * theta + 1.0));
                const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < N; ++k) {  // columns p, q
                    const double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < N; ++k) {  // rows p, q
                    const double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                a[p][q] = a[q][p] = 0.0;
                for (int k = 0; k < N; ++k) {
                    const double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
    }
    if (!converged) return false;
    int order[N];
    for (int i = 0; i < N; ++i) order[i] = i;
    for (int i = 1; i < N; ++i)  // insertion sort by eigenvalue, stable
        for (int j = i; j > 0 && a[order[j]][order[j]] < a[order[j - 1]][order[j - 1]]; --j) {
            const int t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    for (int i = 0; i < N; ++i) {
        w[i] = a[order[i]][order[i]];
        if (v_out)
            for (int k = 0; k < N; ++k) v_out[N * k + i] = v[k][order[i]];
    }
    return true;
}

}  // namespace dffd

#endif
