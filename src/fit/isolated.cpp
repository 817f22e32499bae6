// dffd: the fit's isolated attractors (see fit_internal.h, drop_isolated): an attractor with
// fewer than k other attractors within factor times the typical distance to the k-th nearest
// one is an outlier away from every surface the data sample, and takes no part in the fit.
//
// Everything is decided on squared distances, each computed as (dx dx + dy dy) + dz dz, so the
// answer does not depend on what a search visits: the same bits on every machine.
//   1. The typical distance: the lower median, over a sample (the attractors of index 0 modulo
//      n / kSample; all of them below 2 kSample), of the squared distance to the k-th nearest
//      other attractor, m2. It is exact where it is at most about (2 h)^2 (h the first grid's cell
//      size); the others count as larger (they are), so the median is exact unless more than
//      half of the sample is further (then, and when m2 is 0, nothing is dropped).
//   2. The test: attractor j is isolated when fewer than k others are within T2 = factor^2 m2.
//
// The searches: a grid of cubic cells of side h over the attractors' bounding box, hashed into a
// power of two of buckets below 2 n by the low bits of the cells' Morton codes (neighbouring
// cells in nearby buckets) and counting-sorted by bucket into the work arrays (no memory
// of its own); each entry keeps its attractor, position and cell side by side, the cell telling
// the cells of a bucket apart. Around an attractor's cell the cells go in cubic shells: the
// shells 0 .. S hold every attractor nearer than (S - 2 kMargin) h (the margin covers the
// rounding of the cells), and a cell is skipped when its box is further than what is sought.
// For step 1, h is sized for data on surfaces: about 1.3 k attractors in a typical attractor's
// bucket (first measured with cells of the box's n-th part, then scaled as an area), so that the
// k-th neighbour is mostly in the first shell; for step 2 the cells are a little larger than T,
// so the first shell holds every attractor within T, and most attractors find k in their own
// cell. (The cell sizes change only the time.)
#include "fit_internal.h"

#include <math.h>
#include <string.h>

#include "sort_internal.h"
#include "spatial_sort.h"

namespace dffd {
namespace fit {

namespace {

constexpr uint32_t kMaxK = DFFD_FIT_ISOLATED_MAX_K;
// The median is taken over the attractors of index 0 modulo n / kSample (all below 2 kSample).
constexpr uint32_t kSample = 1024;

// The rounding margin, in cells: an attractor lies within this of its cell's box (the cell is
// computed as floor((x - lo) / h), whose rounding moves it across a face only for a point within
// a few 2^-52 (x - lo) of it, and the box's corner lo + c h is as close; with x - lo below
// kMaxIndex h, that is under 2^-20 of a cell), so every distance bound below gives it away.
constexpr double kMargin = 1e-5;
// The most cells per axis: a grid finer than this over the box is not built (the data are then
// near-duplicates at the scale sought, and nothing is dropped).
constexpr double kMaxIndex = 1073741824.0;  // 2^30

struct Grid {
    const double* p;  // the attractors, 3 each
    double lo[3];
    double h;
    uint64_t dim[3];
    uint32_t mask;          // buckets - 1 (a power of two)
    uint32_t* start;        // buckets + 1: each bucket's first entry
    // By entry (the attractors sorted by bucket): the attractor, its position and its cell
    // (integers, exact in a double), side by side for the searches.
    uint32_t* sorted;
    double* xyz;
    double* cell;

    void cell_at(const double* q, uint64_t c[3]) const {
        for (int a = 0; a < 3; ++a) {
            const double t = (q[a] - lo[a]) / h;
            c[a] = t > 0.0 ? (t < (double)(dim[a] - 1) ? (uint64_t)t : dim[a] - 1) : 0u;
        }
    }
    // The low bits of the cell's Morton code (21 bits an axis): neighbouring cells fall in
    // nearby buckets, and the attractors sorted by bucket are nearly in space order.
    uint32_t bucket(uint64_t x, uint64_t y, uint64_t z) const {
        return (uint32_t)(morton_spread_21(x) | morton_spread_21(y) << 1 | morton_spread_21(z) << 2) & mask;
    }
};

// The k smallest squared distances so far, increasing.
struct Best {
    double d2[kMaxK];
    uint32_t count, k;
    void add(double v) {
        if (count == k && !(v < d2[k - 1])) return;
        uint32_t i = count < k ? count++ : k - 1;
        while (i > 0 && d2[i - 1] > v) {
            d2[i] = d2[i - 1];
            --i;
        }
        d2[i] = v;
    }
    bool full() const { return count == k; }
};

// A lower bound of the squared distance from q to the attractors of cell c: to its box shrunk by
// the margin on each side.
inline double box_d2(const Grid& g, const double* q, const uint64_t c[3]) {
    const double m = kMargin * g.h;
    double s = 0.0;
    for (int a = 0; a < 3; ++a) {
        const double b0 = g.lo[a] + g.h * (double)c[a], b1 = b0 + g.h;
        double d = q[a] < b0 ? b0 - q[a] : q[a] > b1 ? q[a] - b1 : 0.0;
        d = d > m ? d - m : 0.0;
        s += d * d;
    }
    return s;
}

// Each attractor of cell c but entry self: take(squared distance to q), until it returns true
// (then true).
template <class Take>
inline bool scan_cell(const Grid& g, uint32_t self, const double* q, const uint64_t c[3], Take take) {
    const uint32_t b = g.bucket(c[0], c[1], c[2]);
    const double cx = (double)c[0], cy = (double)c[1], cz = (double)c[2];
    for (uint32_t e = g.start[b]; e < g.start[b + 1]; ++e) {
        const double* ci = g.cell + 3 * (size_t)e;
        if (e == self || ci[0] != cx || ci[1] != cy || ci[2] != cz) continue;
        const double* r = g.xyz + 3 * (size_t)e;
        const double dx = r[0] - q[0], dy = r[1] - q[1], dz = r[2] - q[2];
        if (take((dx * dx + dy * dy) + dz * dz)) return true;
    }
    return false;
}

// The attractors of cell c (but entry self) into best; the cell is skipped when its box is
// further than `prune` (squared) or than the k-th best.
inline void visit_cell(const Grid& g, uint32_t self, const double* q, const uint64_t c[3], double prune, Best& best) {
    const double bd = box_d2(g, q, c);
    if (bd > prune || (best.full() && bd > best.d2[best.k - 1])) return;
    scan_cell(g, self, q, c, [&](double d2) {
        best.add(d2);
        return best.full() && best.d2[best.k - 1] == 0.0;  // k duplicates: nothing nearer
    });
}

// Shell 0 (entry e's cell), then shells 1, 2, ... until done(s) (called after shell s) says so
// or the grid is covered.
template <class Done>
void search(const Grid& g, uint32_t j, double prune, Best& best, Done done) {
    const double* q = g.xyz + 3 * (size_t)j;
    const uint64_t c[3] = {(uint64_t)g.cell[3 * (size_t)j], (uint64_t)g.cell[3 * (size_t)j + 1],
                           (uint64_t)g.cell[3 * (size_t)j + 2]};
    uint64_t reach = g.dim[0] > g.dim[1] ? g.dim[0] : g.dim[1];
    reach = reach > g.dim[2] ? reach : g.dim[2];
    visit_cell(g, j, q, c, prune, best);
    for (uint64_t s = 1;; ++s) {
        if (done(s - 1) || s > reach) return;
        const uint64_t lo[3] = {c[0] >= s ? c[0] - s : 0, c[1] >= s ? c[1] - s : 0, c[2] >= s ? c[2] - s : 0};
        const uint64_t hi[3] = {c[0] + s < g.dim[0] ? c[0] + s : g.dim[0] - 1, c[1] + s < g.dim[1] ? c[1] + s : g.dim[1] - 1,
                                c[2] + s < g.dim[2] ? c[2] + s : g.dim[2] - 1};
        uint64_t v[3];
        for (v[2] = lo[2]; v[2] <= hi[2]; ++v[2])
            for (v[1] = lo[1]; v[1] <= hi[1]; ++v[1]) {
                const bool face = v[2] + s == c[2] || v[2] == c[2] + s || v[1] + s == c[1] || v[1] == c[1] + s;
                if (face) {
                    for (v[0] = lo[0]; v[0] <= hi[0]; ++v[0]) visit_cell(g, j, q, v, prune, best);
                } else {  // inside the shell's y and z range: its two faces in x only
                    if (c[0] >= s) {
                        v[0] = c[0] - s;
                        visit_cell(g, j, q, v, prune, best);
                    }
                    if (c[0] + s < g.dim[0]) {
                        v[0] = c[0] + s;
                        visit_cell(g, j, q, v, prune, best);
                    }
                }
            }
    }
}

// Whether k attractors (but entry self) are within T2 (squared distance) of entry self, in the
// shells 0 and 1 (all of them when the cells are larger than T), cells further than prune
// skipped.
bool k_within(const Grid& g, uint32_t self, double T2, double prune, uint32_t k) {
    const double* q = g.xyz + 3 * (size_t)self;
    const uint64_t c[3] = {(uint64_t)g.cell[3 * (size_t)self], (uint64_t)g.cell[3 * (size_t)self + 1],
                           (uint64_t)g.cell[3 * (size_t)self + 2]};
    uint32_t count = 0;
    uint64_t v[3];
    // The own cell first (most of the neighbours), then the 26 around it.
    for (int pass = 0; pass < 2; ++pass)
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const bool own = dx == 0 && dy == 0 && dz == 0;
                    if (own != (pass == 0)) continue;
                    const int d[3] = {dx, dy, dz};
                    bool inside = true;
                    for (int a = 0; a < 3; ++a) {
                        if ((d[a] < 0 && c[a] == 0) || (d[a] > 0 && c[a] + 1 >= g.dim[a])) inside = false;
                        v[a] = c[a] + (uint64_t)(int64_t)d[a];
                    }
                    if (!inside || box_d2(g, q, v) > prune) continue;
                    if (scan_cell(g, self, q, v, [&](double d2) { return d2 <= T2 && ++count >= k; })) return true;
                }
    return false;
}

// The grid for cell size h: its cells per axis, the buckets (start) and the entries.
void build(Grid& g, double h, const double ext[3], uint32_t n) {
    g.h = h;
    for (int a = 0; a < 3; ++a) {
        const double t = ext[a] / h;
        g.dim[a] = (t < kMaxIndex ? (uint64_t)t : (uint64_t)kMaxIndex) + 1;
    }
    const uint32_t buckets = g.mask + 1;
    uint32_t* start = g.start;
    memset(start, 0, sizeof(uint32_t) * ((size_t)buckets + 1));
    uint64_t c[3];
    for (uint32_t j = 0; j < n; ++j) {
        g.cell_at(g.p + 3 * (size_t)j, c);
        ++start[g.bucket(c[0], c[1], c[2]) + 1];
    }
    for (uint32_t b = 0; b < buckets; ++b) start[b + 1] += start[b];  // start[b + 1]: where bucket b ends
    for (uint32_t j = n; j-- > 0;) {  // each bucket filled from its end: start[b + 1] becomes its first
        const double* pj = g.p + 3 * (size_t)j;
        g.cell_at(pj, c);
        const uint32_t e = --start[g.bucket(c[0], c[1], c[2]) + 1];
        g.sorted[e] = j;
        for (int a = 0; a < 3; ++a) {
            g.xyz[3 * (size_t)e + a] = pj[a];
            g.cell[3 * (size_t)e + a] = (double)c[a];
        }
    }
    for (uint32_t b = 0; b < buckets; ++b) start[b] = start[b + 1];  // bucket b: [start[b], start[b + 1])
    start[buckets] = n;
}

}  // namespace

uint32_t drop_isolated(dffd_fit_work* f, const double* points, uint32_t n, double factor, uint32_t k) {
    if (!(factor > 0.0) || k == 0 || k > kMaxK || n <= 4 * k) return n;
    Grid g;
    g.p = points;
    double hi[3];
    for (int a = 0; a < 3; ++a) g.lo[a] = hi[a] = points[a];
    for (uint32_t j = 1; j < n; ++j)
        for (int a = 0; a < 3; ++a) {
            const double v = points[3 * (size_t)j + a];
            g.lo[a] = v < g.lo[a] ? v : g.lo[a];
            hi[a] = v > hi[a] ? v : hi[a];
        }
    const double ext[3] = {hi[0] - g.lo[0], hi[1] - g.lo[1], hi[2] - g.lo[2]};
    const double emax = ext[0] > ext[1] ? (ext[0] > ext[2] ? ext[0] : ext[2]) : (ext[1] > ext[2] ? ext[1] : ext[2]);
    if (!(emax > 0.0)) return n;  // all at one place
    // The first cell size: the smallest emax 2^-i 0.9^j (multiplications only: the same on every
    // machine) with at most n cells in the box (as many as attractors).
    auto cells_at = [&](double h) {
        double prod = 1.0;
        for (int a = 0; a < 3; ++a) prod *= (double)((uint64_t)(ext[a] / h) + 1);
        return prod;
    };
    double h = emax;
    while (cells_at(0.5 * h) <= (double)n) h *= 0.5;
    while (cells_at(0.9 * h) <= (double)n) h *= 0.9;
    if (!(emax / h < kMaxIndex)) return n;  // over 2^30 attractors along one axis
    // The buckets: the largest power of two below 2 n (their starts in sort_tmp, 2 n).
    uint32_t buckets = 1;
    while (buckets <= n - 1) buckets *= 2;
    g.mask = buckets - 1;
    g.start = f->sort_tmp;
    g.sorted = f->hit_tri;
    g.xyz = f->hit_n;
    g.cell = f->hit_bary;
    build(g, h, ext, n);
    // Smaller cells while the attractors' buckets are crowded: the mean over the attractors of
    // their bucket's count (buckets hold about one cell each), scaled as for a surface (counts as
    // h^2), at most 4 times (clustered data shrink the cells again).
    const double target = 1.3 * k;
    for (int round = 0; round < 4; ++round) {
        double occupancy = 0.0;
        for (uint32_t b = 0; b <= g.mask; ++b) {
            const double c = (double)(g.start[b + 1] - g.start[b]);
            occupancy += c * c;
        }
        occupancy /= n;
        if (occupancy <= 2.0 * target) break;
        double s = sqrt(target / occupancy);
        s = s > 1.0 / 16 ? s : 1.0 / 16;
        if (!(emax / (g.h * s) < kMaxIndex)) break;
        build(g, g.h * s, ext, n);
    }
    h = g.h;

    // Pass 1: the squared k-th distance of the sample (the attractors of index 0 mod stride, at
    // least kSample of them), exactly where it is at most ((2 - 2 kMargin) h)^2 (shells 0 .. 2),
    // else infinity (the true one is then larger than every resolved one), in dist.
    const uint32_t stride = n > kSample ? n / kSample : 1;
    double* kth2 = f->dist;
    uint32_t m = 0;
    for (uint32_t e = 0; e < n; ++e) {
        if (g.sorted[e] % stride) continue;
        Best best;
        best.count = 0;
        best.k = k;
        bool exact = false;
        search(g, e, INFINITY, best, [&](uint64_t s) {
            const double r = h * ((double)s - 2 * kMargin);  // every attractor nearer than r is found
            if (best.full() && best.d2[k - 1] <= r * r) {
                exact = true;
                return true;
            }
            return s >= 2;
        });
        kth2[m++] = exact ? best.d2[k - 1] : INFINITY;
    }
    const double med2 = median_lower(kth2, m);
    // Pass 2, every attractor: isolated unless k others are within T2 (squared), in cells a
    // little larger than T (shells 0 and 1 hold every attractor within it). Nothing is dropped
    // when more than half of the sample is unresolved (the data much sparser than the grid), or
    // with duplicates at the median, or a T below 2^-30 of the box (near-duplicates).
    const double T2 = (factor * factor) * med2;
    const double hT = sqrt(T2) * 1.001;
    uint32_t kept = n;
    if (med2 > 0.0 && isfinite(med2) && emax / hT < kMaxIndex) {
        build(g, hT, ext, n);
        const double prune = T2 * (1.0 + 1e-9);
        uint8_t* isolated = f->hit_face;  // by attractor
        for (uint32_t e = 0; e < n; ++e) isolated[g.sorted[e]] = !k_within(g, e, T2, prune, k);
        // The kept attractors keep their order.
        kept = 0;
        for (uint32_t q = 0; q < n; ++q)
            if (!isolated[f->order[q]]) f->order[kept++] = f->order[q];
    }
    for (uint32_t j = 0; j < n; ++j) f->hit_tri[j] = kNone;
    return kept;
}

}  // namespace fit
}  // namespace dffd
