// dffd: robust surface patches of a raw point cloud (see include/dffd/patches.h).
#include "dffd/patches.h"

#include <math.h>
#include <string.h>

#include <algorithm>

#include "jacobi.h"
#include "object.h"

namespace {

const uint32_t kAxisBits = 21;  // cells per axis < 2^21: three fit in a 64-bit key
const double kTukey = 4.685;    // the biweight's cut in robust sigmas (95% efficiency)
const double kMadToSigma = 1.4826;

bool limits_valid(const dffd_patches_limits* l) {
    return l && l->max_points >= 1 && l->max_points <= (1u << 28) && l->max_patches >= 1 &&
           l->max_patches <= l->max_points;
}

// Carves the arrays (object.h).
dffd_status layout(dffd_patches* p, dffd_arena* a, const dffd_patches_limits* l) {
    if (!limits_valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    const size_t n = l->max_points;
    dffd::Carver carve(a);
    carve(p->key, n, 0);
    carve(p->order, n, 0);
    carve(p->dist, n, 0);
    carve(p->sel, n, 0);
    carve(p->out, l->max_patches, 0);
    return carve.status;
}

// Heapsort of the point indices by (cell key, index): no recursion, no memory, one order.
inline bool before(const uint64_t* key, uint32_t a, uint32_t b) { return key[a] < key[b] || (key[a] == key[b] && a < b); }

void sift(const uint64_t* key, uint32_t* v, size_t root, size_t n) {
    for (;;) {
        size_t child = 2 * root + 1;
        if (child >= n) return;
        if (child + 1 < n && before(key, v[child], v[child + 1])) ++child;
        if (!before(key, v[root], v[child])) return;
        const uint32_t t = v[root];
        v[root] = v[child];
        v[child] = t;
        root = child;
    }
}

void sort_by_cell(const uint64_t* key, uint32_t* v, size_t n) {
    if (n < 2) return;
    for (size_t i = n / 2; i-- > 0;) sift(key, v, i, n);
    for (size_t end = n - 1; end > 0; --end) {
        const uint32_t t = v[0];
        v[0] = v[end];
        v[end] = t;
        sift(key, v, 0, end);
    }
}

uint64_t mix(uint64_t z) {  // splitmix64's finaliser
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// The lower median of v[0 .. n) (reorders v).
double median(double* v, uint32_t n) {
    const uint32_t k = (n - 1) / 2;
    std::nth_element(v, v + k, v + n);
    return v[k];
}

struct Plane {
    double n[3], p[3];
};

double signed_distance(const Plane& pl, const double* x) {
    return (pl.n[0] * (x[0] - pl.p[0]) + pl.n[1] * (x[1] - pl.p[1])) + pl.n[2] * (x[2] - pl.p[2]);
}

// Weighted (w NULL: unit weights) centroid and scatter of the cell's points, and the plane
// through the centroid normal to the scatter's least direction. ev: the scatter's eigenvalues
// (increasing). false if the weights vanish or the eigenproblem fails.
bool fit_plane(const double* xyz, const uint32_t* idx, uint32_t c, const double* w, Plane& pl, double ev[3],
               double* weight_sum) {
    double sw = 0.0, m[3] = {0.0, 0.0, 0.0};
    for (uint32_t i = 0; i < c; ++i) {
        const double wi = w ? w[i] : 1.0;
        if (wi == 0.0) continue;
        const double* x = xyz + 3 * (size_t)idx[i];
        sw += wi;
        for (int k = 0; k < 3; ++k) m[k] += wi * x[k];
    }
    if (!(sw > 0.0)) return false;
    for (int k = 0; k < 3; ++k) m[k] /= sw;
    double C[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (uint32_t i = 0; i < c; ++i) {
        const double wi = w ? w[i] : 1.0;
        if (wi == 0.0) continue;
        const double* x = xyz + 3 * (size_t)idx[i];
        const double d[3] = {x[0] - m[0], x[1] - m[1], x[2] - m[2]};
        for (int r = 0; r < 3; ++r)
            for (int s = 0; s <= r; ++s) C[3 * r + s] += wi * d[r] * d[s];
    }
    double V[9];
    if (!dffd::jacobi_eigen<3>(C, ev, V)) return false;
    for (int k = 0; k < 3; ++k) {
        pl.n[k] = V[3 * k];  // the first column: the least eigenvalue's vector
        pl.p[k] = m[k];
    }
    if (weight_sum) *weight_sum = sw;
    return true;
}

}  // namespace

extern "C" {

void dffd_patches_options_default(dffd_patches_options* o) {
    o->cell = 0.0;
    o->min_points = 16;
    o->min_inlier_fraction = 0.5;
    o->inlier_sigmas = 3.0;
    o->max_rms = 0.2;
    o->max_flatness = 0.5;
    o->start_planes = 32;
    o->iterations = 10;
}

size_t dffd_patches_size(const dffd_patches_limits* limits) {
    return dffd::measure<dffd_patches>(limits, layout);
}

dffd_status dffd_patches_init(dffd_patches* p, dffd_arena* arena, const dffd_patches_limits* limits) {
    return dffd::init(p, arena, limits, layout);
}

dffd_status dffd_patches_run(dffd_patches* p, const double* xyz, uint32_t n, const dffd_patches_options* o) {
    if (!p || !o || (!xyz && n)) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(p);
    p->n_out = 0;
    memset(&p->stats, 0, sizeof p->stats);
    if (!(o->cell > 0.0) || !isfinite(o->cell) || o->min_points < 3 || !(o->min_inlier_fraction > 0.0) ||
        !(o->min_inlier_fraction <= 1.0) || !(o->inlier_sigmas > 0.0) || !isfinite(o->inlier_sigmas) ||
        !(o->max_rms > 0.0) || !isfinite(o->max_rms) || !(o->max_flatness > 0.0) || !isfinite(o->max_flatness) || o->start_planes < 1 || o->start_planes > 10000 ||
        o->iterations > 1000)
        return DFFD_ERR_INVALID_ARGUMENT;
    if (n > p->limits.max_points) return DFFD_ERR_CAPACITY;
    double lo[3] = {0, 0, 0}, centroid[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double v = xyz[3 * (size_t)i + k];
            if (!isfinite(v)) return DFFD_ERR_INVALID_ARGUMENT;
            if (i == 0 || v < lo[k]) lo[k] = v;
            centroid[k] += v;
        }
    p->stats.points = n;
    if (n == 0) return DFFD_OK;
    for (int k = 0; k < 3; ++k) centroid[k] /= n;
    const double inv = 1.0 / o->cell, axis_cells = (double)(1u << kAxisBits);
    for (uint32_t i = 0; i < n; ++i) {
        uint64_t key = 0;
        for (int k = 0; k < 3; ++k) {
            const double q = floor((xyz[3 * (size_t)i + k] - lo[k]) * inv);
            if (!(q < axis_cells)) return DFFD_ERR_CAPACITY;  // also catches an infinite quotient
            key |= (uint64_t)q << (kAxisBits * (uint32_t)k);
        }
        p->key[i] = key;
        p->order[i] = i;
    }
    sort_by_cell(p->key, p->order, n);

    for (uint32_t s = 0; s < n;) {
        const uint64_t key = p->key[p->order[s]];
        uint32_t e = s + 1;
        while (e < n && p->key[p->order[e]] == key) ++e;
        const uint32_t c = e - s;
        const uint32_t* idx = p->order + s;
        s = e;
        ++p->stats.cells;
        if (c < o->min_points) {
            ++p->stats.rejected_few;
            continue;
        }
        // Least median of squares: the best of a fixed sequence of planes through three points.
        Plane best;
        double best_med = INFINITY;
        uint64_t state = mix(key ^ 0x9e3779b97f4a7c15ull);
        for (uint32_t t = 0; t < o->start_planes; ++t) {
            uint32_t pick[3];
            for (int j = 0; j < 3; ++j) {
                state = mix(state + 0x9e3779b97f4a7c15ull);
                pick[j] = (uint32_t)(state % c);
            }
            if (pick[0] == pick[1] || pick[1] == pick[2] || pick[0] == pick[2]) continue;
            const double* a = xyz + 3 * (size_t)idx[pick[0]];
            const double* b = xyz + 3 * (size_t)idx[pick[1]];
            const double* d = xyz + 3 * (size_t)idx[pick[2]];
            const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            const double v[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
            Plane pl;
            pl.n[0] = u[1] * v[2] - u[2] * v[1];
            pl.n[1] = u[2] * v[0] - u[0] * v[2];
            pl.n[2] = u[0] * v[1] - u[1] * v[0];
            const double len = sqrt((pl.n[0] * pl.n[0] + pl.n[1] * pl.n[1]) + pl.n[2] * pl.n[2]);
            const double uu = sqrt((u[0] * u[0] + u[1] * u[1]) + u[2] * u[2]);
            const double vv = sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]);
            if (!(len > 1e-9 * uu * vv)) continue;  // (nearly) collinear: no plane
            for (int k = 0; k < 3; ++k) {
                pl.n[k] /= len;
                pl.p[k] = a[k];
            }
            for (uint32_t i = 0; i < c; ++i) p->sel[i] = fabs(signed_distance(pl, xyz + 3 * (size_t)idx[i]));
            const double med = median(p->sel, c);
            if (med < best_med) {
                best_med = med;
                best = pl;
            }
        }
        if (!(best_med < INFINITY)) {
            ++p->stats.rejected_plane;
            continue;
        }
        // Reweighting: Tukey's biweight on the distances, the scale from their MAD.
        Plane pl = best;
        double ev[3];
        bool ok = true;
        double sigma = 0.0;
        const double sigma_floor = 1e-9 * o->cell;
        for (uint32_t it = 0; it <= o->iterations && ok; ++it) {
            for (uint32_t i = 0; i < c; ++i) {
                p->dist[i] = signed_distance(pl, xyz + 3 * (size_t)idx[i]);
                p->sel[i] = fabs(p->dist[i]);
            }
            sigma = kMadToSigma * median(p->sel, c);
            if (sigma < sigma_floor) sigma = sigma_floor;
            if (it == o->iterations) break;  // the last round only measures
            for (uint32_t i = 0; i < c; ++i) {
                const double u = p->dist[i] / (kTukey * sigma);
                p->sel[i] = fabs(u) < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
            }
            Plane next;
            ok = fit_plane(xyz, idx, c, p->sel, next, ev, nullptr);
            if (ok) pl = next;
        }
        if (!ok) {
            ++p->stats.rejected_plane;
            continue;
        }
        // Inliers, and the plane of the inliers alone.
        uint32_t k_in = 0;
        for (uint32_t i = 0; i < c; ++i) {
            const bool in = fabs(p->dist[i]) <= o->inlier_sigmas * sigma;
            p->sel[i] = in ? 1.0 : 0.0;
            k_in += in ? 1u : 0u;
        }
        if (k_in < o->min_points || (double)k_in < o->min_inlier_fraction * (double)c) {
            ++p->stats.rejected_plane;
            continue;
        }
        double sw = 0.0;
        if (!fit_plane(xyz, idx, c, p->sel, pl, ev, &sw) || !(ev[1] > 1e-12 * ev[2])) {
            ++p->stats.rejected_plane;  // collinear inliers: no plane
            continue;
        }
        const double rms = sqrt((ev[0] > 0.0 ? ev[0] : 0.0) / sw);
        // Flat: thin across the plane against the spread along it (a few scattered points in a
        // cell can lie near some plane by chance, but not thinly across a wide spread).
        if (rms > o->max_rms * o->cell || (ev[0] > 0.0 && ev[0] > o->max_flatness * o->max_flatness * ev[1])) {
            ++p->stats.rejected_rms;
            continue;
        }
        if (p->n_out == p->limits.max_patches) return DFFD_ERR_CAPACITY;
        dffd_patch& out = p->out[p->n_out++];
        const double away = (pl.n[0] * (pl.p[0] - centroid[0]) + pl.n[1] * (pl.p[1] - centroid[1])) +
                            pl.n[2] * (pl.p[2] - centroid[2]);
        const double sign = away < 0.0 ? -1.0 : 1.0;
        for (int k = 0; k < 3; ++k) {
            out.centre[k] = pl.p[k];
            out.normal[k] = sign * pl.n[k];
        }
        out.rms = rms;
        out.points = c;
        out.inliers = k_in;
        ++p->stats.kept;
        p->stats.inliers += k_in;
    }
    return DFFD_OK;
}

}  // extern "C"
