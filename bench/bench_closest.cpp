// Closest-point benchmark: the bundled head (1487 vertices, 2918 triangles), queried by 10^3,
// 10^4 and 10^5 noisy points around its surface (a random facet point moved by a Gaussian of 1%
// of the bounding-box diagonal, in random order), as the fit's attachment step does once per
// outer iteration. Rows: our BVH build; queries without a hint and with the previous answer as
// hint after a small deformation (0.5% of the size, the structure rebuilt: one outer iteration
// of the fit); a brute-force scan of every triangle; a nanoflann kd-tree over the centroids
// (nearest centroid, then a radius search bounded by that triangle's distance plus the largest
// centroid-to-vertex radius, candidates scanned); and the fit's attachment budget (3 iterations
// of build + 10^4 hinted queries). Prints CSV; no assertion on time.
//
// The fit_pass rows replay the fit's own attachment passes (bench/fit_problem.cpp's scene: warped
// head, noise, outliers, Morton order, batches of 64, hints from the previous pass; --fit-only
// prints only them).
//
//   bench_closest [--repeats R] [--quick] [--fit-only]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/closest.h"
#include "dffd/io/mesh.h"
#include "dffd/synth/rng.h"
#include "dffd/synth/synth.h"

#ifdef DFFD_WITH_NANOFLANN
#include <nanoflann.hpp>
#endif
#ifdef DFFD_WITH_EMBREE
#include "embree_closest.h"
#endif

#ifndef DFFD_BENCH_DATA_DIR
#define DFFD_BENCH_DATA_DIR "data"
#endif

namespace {

using dffd_synth::Rng;


double diagonal(const std::vector<double>& xyz) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < xyz.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], xyz[i]);
        hi[i % 3] = std::max(hi[i % 3], xyz[i]);
    }
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

std::vector<double> noisy_points(const dffd_io::Mesh& m, uint32_t n, double sigma, uint64_t seed) {
    Rng r{seed};
    std::vector<double> q(3 * (size_t)n);
    const uint32_t nt = (uint32_t)m.triangle_count();
    for (uint32_t i = 0; i < n; ++i) {
        const uint32_t* t = m.tri.data() + 3 * (size_t)r.below(nt);
        double s = r.uniform(), u = r.uniform();
        if (s + u > 1) {
            s = 1 - s;
            u = 1 - u;
        }
        for (int k = 0; k < 3; ++k) {
            const double a = m.xyz[3 * t[0] + k], b = m.xyz[3 * t[1] + k], c = m.xyz[3 * t[2] + k];
            q[3 * (size_t)i + k] = a + s * (b - a) + u * (c - a) + sigma * r.normal();
        }
    }
    return q;
}

// A smooth displacement of amplitude amp (plane waves of the head's size).
std::vector<double> deform(const std::vector<double>& xyz, double diag, double amp, uint64_t seed) {
    Rng r{seed};
    double k[3][3], ph[3];
    for (int a = 0; a < 3; ++a) {
        for (int j = 0; j < 3; ++j) k[a][j] = 6.283185307179586 * r.normal() / diag;
        ph[a] = 6.283185307179586 * r.uniform();
    }
    std::vector<double> out = xyz;
    for (size_t i = 0; i < xyz.size() / 3; ++i) {
        const double* x = xyz.data() + 3 * i;
        for (int a = 0; a < 3; ++a)
            out[3 * i + a] = x[a] + amp * diag * std::sin(k[a][0] * x[0] + k[a][1] * x[1] + k[a][2] * x[2] + ph[a]);
    }
    return out;
}

dffd_closest_hit brute(const dffd_io::Mesh& m, const std::vector<double>& xyz, const double* q) {
    dffd_closest_hit best{};
    best.dist2 = INFINITY;
    for (uint32_t t = 0; t < (uint32_t)m.triangle_count(); ++t) {
        const uint32_t* v = m.tri.data() + 3 * (size_t)t;
        dffd_closest_hit h;
        dffd_closest_point_triangle(q, xyz.data() + 3 * v[0], xyz.data() + 3 * v[1], xyz.data() + 3 * v[2], &h);
        if (h.dist2 < best.dist2) {
            best = h;
            best.triangle = t;
        }
    }
    return best;
}

#ifdef DFFD_WITH_NANOFLANN
struct Centroids {
    std::vector<double> c;
    size_t kdtree_get_point_count() const { return c.size() / 3; }
    double kdtree_get_pt(size_t i, size_t d) const { return c[3 * i + d]; }
    template <class B>
    bool kdtree_get_bbox(B&) const { return false; }
};
typedef nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Centroids>, Centroids, 3, uint32_t>
    CentroidTree;
#endif

// The fit's order of the attractors (src/fit/attach.cpp, start_attachments): Morton code of the
// position, 10 bits an axis over their bounding box, ties by index.
std::vector<uint32_t> morton_order(const std::vector<double>& p) {
    const uint32_t n = (uint32_t)(p.size() / 3);
    double lo[3] = {p[0], p[1], p[2]}, hi[3] = {p[0], p[1], p[2]};
    for (uint32_t j = 1; j < n; ++j)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[3 * (size_t)j + a]);
            hi[a] = std::max(hi[a], p[3 * (size_t)j + a]);
        }
    std::vector<std::pair<uint32_t, uint32_t>> key(n);
    for (uint32_t j = 0; j < n; ++j) {
        uint32_t c[3];
        for (int a = 0; a < 3; ++a) {
            const double sc = hi[a] > lo[a] ? 1023.0 / (hi[a] - lo[a]) : 0.0;
            const double t = (p[3 * (size_t)j + a] - lo[a]) * sc;
            c[a] = t <= 0.0 ? 0u : t >= 1023.0 ? 1023u : (uint32_t)t;
        }
        uint32_t k = 0;
        for (int bit = 9; bit >= 0; --bit)
            k = (k << 3) | (((c[0] >> bit) & 1u) << 2) | (((c[1] >> bit) & 1u) << 1) | ((c[2] >> bit) & 1u);
        key[j] = {k, j};
    }
    std::sort(key.begin(), key.end());
    std::vector<uint32_t> order(n);
    for (uint32_t j = 0; j < n; ++j) order[j] = key[j].second;
    return order;
}

// The fit's attachment pass (src/fit/attach.cpp, attach): build on the first model, refit on the later
// ones, then the attractors in Morton order, in batches of 64 hinted by the previous pass's
// answers.
void fit_pass(dffd_closest* c, const std::vector<double>& verts, const dffd_io::Mesh& m, const std::vector<double>& q,
              const std::vector<uint32_t>& order, std::vector<uint32_t>& tri, bool refit, dffd_closest_stats* st) {
    if (refit)
        dffd_closest_refit(c, verts.data(), (uint32_t)(verts.size() / 3), m.tri.data(), (uint32_t)m.triangle_count());
    else
        dffd_closest_build(c, verts.data(), (uint32_t)(verts.size() / 3), m.tri.data(), (uint32_t)m.triangle_count());
    const uint32_t n = (uint32_t)order.size();
    double bq[3 * 64];
    uint32_t bh[64];
    dffd_closest_hit hits[64];
    for (uint32_t i = 0; i < n; i += 64) {
        const uint32_t cnt = std::min(64u, n - i);
        for (uint32_t k = 0; k < cnt; ++k) {
            const uint32_t j = order[i + k];
            std::memcpy(bq + 3 * k, q.data() + 3 * (size_t)j, 3 * sizeof(double));
            bh[k] = tri[j];
        }
        dffd_closest_query_batch(c, cnt, bq, bh, hits, st);
        for (uint32_t k = 0; k < cnt; ++k) tri[order[i + k]] = hits[k].triangle;
    }
}

// The fit benchmark's scene (bench/fit_problem.cpp): the head warped by 0.03 L, noise 0.005 L,
// back missing, 20% outliers in the box; n points of a shuffled draw, in Morton order. The model
// moves from the head toward the truth over 4 passes (the fit's 3 outer iterations + 1), the
// first unhinted, the others hinted by the previous pass. Prints one row per pass and the sum.
void fit_scenario(dffd_closest* c, const dffd_io::Mesh& head, uint32_t n, int repeats) {
    dffd_synth::SynthOptions o;
    o.misalign = false;
    o.points = (uint32_t)std::ceil(n / (1.2 * 0.5)) + 1000;
    dffd_synth::SynthResult r;
    std::string err;
    if (!dffd_synth::synth_scan(head, o, r, err) || r.scan.size() / 3 < n) {
        std::fprintf(stderr, "synth: %s\n", err.c_str());
        return;
    }
    Rng rng{12345};
    const size_t np = r.scan.size() / 3;
    for (size_t i = np - 1; i > 0; --i) {
        const size_t j = (size_t)(rng.next() % (i + 1));
        for (int k = 0; k < 3; ++k) std::swap(r.scan[3 * i + k], r.scan[3 * j + k]);
    }
    r.scan.resize(3 * (size_t)n);
    const std::vector<uint32_t> order = morton_order(r.scan);
    const double ts[4] = {0.0, 0.6, 0.85, 0.95};
    std::vector<std::vector<double>> models(4, head.xyz);
    for (int it = 0; it < 4; ++it)
        for (size_t i = 0; i < head.xyz.size(); ++i)
            models[it][i] = head.xyz[i] + ts[it] * (r.truth.xyz[i] - head.xyz[i]);
    // Each pass twice: with the fit's hints (none, then the previous pass's answers), and with its
    // own answers as hints (the floor of this search: only the proof that nothing is closer is
    // left, the nodes and triangles within the answer's distance), the same build or refit first.
    std::vector<dffd_closest_stats> stp(4), ste(4);
    std::vector<std::vector<double>> times(4), times_exact(4);
    for (int rep = 0; rep < repeats; ++rep) {
        std::vector<uint32_t> tri(n, DFFD_CLOSEST_NONE);
        for (int it = 0; it < 4; ++it) {
            dffd_closest_stats st{};
            double t0 = bench::now();
            fit_pass(c, models[it], head, r.scan, order, tri, it > 0, &st);
            times[it].push_back(bench::now() - t0);
            stp[it] = st;
            std::vector<uint32_t> answers = tri;
            dffd_closest_stats se{};
            t0 = bench::now();
            fit_pass(c, models[it], head, r.scan, order, answers, it > 0, &se);
            times_exact[it].push_back(bench::now() - t0);
            ste[it] = se;
            if (answers != tri) {
                std::fprintf(stderr, "fit_pass: the exact hints changed an answer (pass %d)\n", it);
                std::exit(1);
            }
        }
    }
    double sum_med = 0, sum_min = 0, all_med = 0, all_exact = 0;
    for (int it = 0; it < 4; ++it) {
        const bench::Stats s = bench::summarize(times[it]);
        const bench::Stats e = bench::summarize(times_exact[it]);
        if (it > 0) {
            sum_med += s.median;
            sum_min += s.min;
        }
        all_med += s.median;
        all_exact += e.median;
        std::printf("fit_pass,%u,%s,%d,,,%.1f,%.1f,%.2f,%.2f,,\n", n, it == 0 ? "none" : "previous", repeats,
                    1e9 * s.median / n, 1e9 * s.min / n, (double)stp[it].nodes_visited / n,
                    (double)stp[it].triangles_tested / n);
        std::printf("fit_pass,%u,exact,%d,,,%.1f,%.1f,%.2f,%.2f,,\n", n, repeats, 1e9 * e.median / n,
                    1e9 * e.min / n, (double)ste[it].nodes_visited / n, (double)ste[it].triangles_tested / n);
    }
    std::printf("# fit scene (warp 0.03 L, noise 0.005 L, 20%% outliers, Morton order, batches of 64), %u points:"
                " refit + hinted queries, mean of passes 2-4: %.3f ms from the medians, %.3f ms from the minima"
                " (ns_per_query includes the build or refit)\n",
                n, 1e3 * sum_med / 3, 1e3 * sum_min / 3);
    std::printf("# fit_floor,%u,passes=4,hinted_ms=%.3f,exact_hints_ms=%.3f,passes3_exact_hints_ms=%.3f"
                " (the 4 passes from the medians with the fit's hints and with each pass's own answers as"
                " hints; passes3: the first 3, a fit without final figures)\n",
                n, 1e3 * all_med, 1e3 * all_exact,
                1e3 * (all_exact - bench::summarize(times_exact[3]).median));
}

double median(std::vector<double> v) { return bench::summarize(std::move(v)).median; }

}  // namespace

int main(int argc, char** argv) {
    int repeats = 11;
    bool fit_only = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--quick")) repeats = 3;
        else if (!std::strcmp(argv[i], "--fit-only")) fit_only = true;
        else {
            std::fprintf(stderr, "usage: %s [--repeats R] [--quick] [--fit-only]\n", argv[0]);
            return 2;
        }
    }
    if (repeats < 1) repeats = 1;
    dffd_io::Mesh head;
    std::string err;
    if (!dffd_io::read_mesh(DFFD_BENCH_DATA_DIR "/head_cgal.obj", head, err)) {
        std::fprintf(stderr, "%s\n", err.c_str());
        return 1;
    }
    const uint32_t nv = (uint32_t)head.vertex_count(), nt = (uint32_t)head.triangle_count();
    const double diag = diagonal(head.xyz);
    const std::vector<double> moved = deform(head.xyz, diag, 0.005, 7);

    const dffd_closest_limits lim{nv, nt};
    std::vector<unsigned char> mem(dffd_closest_size(&lim) + DFFD_ARENA_ALIGN);
    dffd_arena arena;
    dffd_arena_init(&arena, mem.data(), mem.size());
    dffd_closest c;
    if (dffd_closest_init(&c, &arena, &lim) != DFFD_OK) return 1;

    std::printf("%s\n", bench::header_line().c_str());
    std::printf("# mesh: head_cgal.obj, %u vertices, %u triangles; points: facet points + N(0, (0.01 diag)^2), "
                "random order; deformation 0.005 diag; arena %zu bytes\n",
                nv, nt, arena.used);
#ifdef DFFD_WITH_NANOFLANN
    std::printf("# peer: nanoflann %d.%d.%d kd-tree (leaf 10) over centroids: knn 1, radius d0 + rmax, scan\n",
                NANOFLANN_VERSION >> 8, (NANOFLANN_VERSION >> 4) & 15, NANOFLANN_VERSION & 15);
#else
    std::printf("# peer: nanoflann not found: its rows are missing\n");
#endif
#ifdef DFFD_WITH_EMBREE
    std::printf("# peer: Embree %s rtcPointQuery (one thread, float vertices and a float point-triangle callback);"
                " embree_vs_dffd: Embree's time per query over ours (unhinted batches; ratio_hinted: over ours hinted by the"
                " previous answers, as the fit queries), embree_max_disagreement:"
                " the largest |distance difference| to our exact answers over the diagonal\n",
                bench::embree_version().c_str());
#else
    std::printf("# peer: Embree not built (bench_closest_embree, libembree-dev): its rows are missing\n");
#endif
    std::printf("impl,points,hint,repeats,build_us,build_us_min,ns_per_query,ns_per_query_min,nodes_per_query,"
                "triangles_per_query,candidates_per_query,speedup_vs_brute\n");

    fit_scenario(&c, head, 10000, repeats);
    if (fit_only) return 0;

    // Build.
    std::vector<double> bt;
    for (int r = 0; r < 5 * repeats; ++r) {
        const double t0 = bench::now();
        dffd_closest_build(&c, moved.data(), nv, head.tri.data(), nt);
        bt.push_back(bench::now() - t0);
    }
    const double build_us = 1e6 * median(bt);
    const double build_us_min = 1e6 * bench::summarize(bt).min;
    std::printf("dffd_build,,,%d,%.1f,%.1f,,,,,,\n", 5 * repeats, build_us, build_us_min);

    // Brute force, on the first 1000 points (its per-query time does not depend on N).
    const std::vector<double> q1k = noisy_points(head, 1000, 0.01 * diag, 1);
    double brute_ns = 0;
    {
        std::vector<double> t;
        volatile double sink = 0;
        for (int r = 0; r < std::max(1, repeats / 3); ++r) {
            const double t0 = bench::now();
            for (uint32_t i = 0; i < 1000; ++i) sink = sink + brute(head, moved, q1k.data() + 3 * i).dist2;
            t.push_back((bench::now() - t0) / 1000);
        }
        brute_ns = 1e9 * median(t);
        std::printf("brute,1000,none,%zu,,,%.1f,%.1f,,%u,,1.0\n", t.size(), brute_ns, 1e9 * bench::summarize(t).min, nt);
    }

    double fit_query_s = 0, fit_query_min_s = 0;
    for (uint32_t n : {1000u, 10000u, 100000u}) {
        const std::vector<double> q = noisy_points(head, n, 0.01 * diag, n);
        std::vector<dffd_closest_hit> prev(n), hits(n);
        std::vector<uint32_t> hints(n);
        // The previous iteration: answers on the undeformed head.
        dffd_closest_build(&c, head.xyz.data(), nv, head.tri.data(), nt);
        dffd_closest_query_batch(&c, n, q.data(), nullptr, prev.data(), nullptr);
        for (uint32_t i = 0; i < n; ++i) hints[i] = prev[i].triangle;
        dffd_closest_build(&c, moved.data(), nv, head.tri.data(), nt);
        const int reps = n >= 100000 ? std::max(1, repeats / 3) : repeats;
        // Modes: batch without hints; batch with the previous answers; the same one query at a
        // time (dffd_closest_query_stats); batch with the answers themselves (the least work a
        // proof of the answer needs).
        std::vector<uint32_t> exact(n);
        dffd_closest_query_batch(&c, n, q.data(), nullptr, hits.data(), nullptr);
        for (uint32_t i = 0; i < n; ++i) exact[i] = hits[i].triangle;
        [[maybe_unused]] double hinted_ns = 0;  // mode 1, for the Embree comparison
        for (int mode = 0; mode < 4; ++mode) {
            const uint32_t* h = mode == 0 ? nullptr : mode == 3 ? exact.data() : hints.data();
            std::vector<double> t;
            dffd_closest_stats st{};
            for (int r = 0; r < reps; ++r) {
                dffd_closest_stats s1{};
                const double t0 = bench::now();
                if (mode == 2) {
                    for (uint32_t i = 0; i < n; ++i)
                        dffd_closest_query_stats(&c, q.data() + 3 * (size_t)i, h[i], hits.data() + i, &s1);
                } else {
                    dffd_closest_query_batch(&c, n, q.data(), h, hits.data(), &s1);
                }
                t.push_back((bench::now() - t0) / n);
                st = s1;
            }
            const bench::Stats ts = bench::summarize(t);
            const double ns = 1e9 * ts.median;
            if (mode == 1) hinted_ns = ns;
            if (mode == 1 && n == 10000) {
                fit_query_s = ns * 1e-9 * n;
                fit_query_min_s = ts.min * n;
            }
            const char* name = mode == 0 ? "none" : mode == 1 ? "previous" : mode == 2 ? "previous_single" : "exact";
            std::printf("dffd,%u,%s,%d,%.1f,%.1f,%.1f,%.1f,%.2f,%.2f,,%.1f\n", n, name, reps, build_us, build_us_min, ns, 1e9 * ts.min,
                        (double)st.nodes_visited / n, (double)st.triangles_tested / n, brute_ns / ns);
        }
#ifdef DFFD_WITH_NANOFLANN
        {
            Centroids cloud;
            double rmax = 0;
            std::vector<double> tb, tq;
            double cand = 0;
            for (int r = 0; r < reps; ++r) {
                const double t0 = bench::now();
                cloud.c.resize(3 * (size_t)nt);
                rmax = 0;
                for (uint32_t t = 0; t < nt; ++t) {
                    const uint32_t* v = head.tri.data() + 3 * (size_t)t;
                    double g[3];
                    for (int k = 0; k < 3; ++k)
                        g[k] = (moved[3 * v[0] + k] + moved[3 * v[1] + k] + moved[3 * v[2] + k]) / 3;
                    for (int j = 0; j < 3; ++j) {
                        double d = 0;
                        for (int k = 0; k < 3; ++k) d += (moved[3 * v[j] + k] - g[k]) * (moved[3 * v[j] + k] - g[k]);
                        rmax = std::max(rmax, d);
                    }
                    for (int k = 0; k < 3; ++k) cloud.c[3 * (size_t)t + k] = g[k];
                }
                rmax = std::sqrt(rmax);
                CentroidTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
                tree.buildIndex();
                const double t1 = bench::now();
                std::vector<std::pair<uint32_t, double>> found;
                found.reserve(512);
                size_t total = 0;
                volatile double sink = 0;
                for (uint32_t i = 0; i < n; ++i) {
                    const double* x = q.data() + 3 * (size_t)i;
                    uint32_t k0 = 0;
                    double dk = 0;
                    tree.knnSearch(x, 1, &k0, &dk);
                    const uint32_t* v = head.tri.data() + 3 * (size_t)k0;
                    dffd_closest_hit h0;
                    dffd_closest_point_triangle(x, moved.data() + 3 * v[0], moved.data() + 3 * v[1], moved.data() + 3 * v[2], &h0);
                    const double rad = (std::sqrt(h0.dist2) + rmax) * (1 + 1e-9);
                    found.clear();
                    tree.radiusSearch(x, rad * rad, found, nanoflann::SearchParams(32, 0, false));
                    total += found.size();
                    double best = INFINITY;
                    for (const auto& f : found) {
                        const uint32_t* w = head.tri.data() + 3 * (size_t)f.first;
                        dffd_closest_hit hh;
                        dffd_closest_point_triangle(x, moved.data() + 3 * w[0], moved.data() + 3 * w[1], moved.data() + 3 * w[2], &hh);
                        best = std::min(best, hh.dist2);
                    }
                    sink = sink + best;
                }
                tb.push_back(t1 - t0);
                tq.push_back((bench::now() - t1) / n);
                cand = (double)total / n;
            }
            const double ns = 1e9 * median(tq);
            std::printf("nanoflann,%u,none,%d,%.1f,%.1f,%.1f,%.1f,,,%.1f,%.1f\n", n, reps, 1e6 * median(tb),
                        1e6 * bench::summarize(tb).min, ns, 1e9 * bench::summarize(tq).min, cand, brute_ns / ns);
        }
#endif
#ifdef DFFD_WITH_EMBREE
        {
            // The same queries on the same deformed head; ours unhinted (mode none) measured again
            // beside it, interleaved repeat by repeat, so that the ratio holds under load.
            std::string eerr;
            std::vector<double> tb, tq, tours;
            std::vector<uint32_t> etri(n);
            std::vector<double> edist(n);
            bool built = true;
            for (int r = 0; r < reps && built; ++r) {
                const double t0 = bench::now();
                bench::EmbreeScene* es = bench::embree_build(moved.data(), nv, head.tri.data(), nt, eerr);
                tb.push_back(bench::now() - t0);
                built = es != nullptr;
                if (!built) break;
                const double t1 = bench::now();
                bench::embree_closest(es, q.data(), n, etri.data(), edist.data());
                tq.push_back((bench::now() - t1) / n);
                const double t2 = bench::now();
                dffd_closest_query_batch(&c, n, q.data(), nullptr, hits.data(), nullptr);
                tours.push_back((bench::now() - t2) / n);
                bench::embree_free(es);
            }
            if (!built) {
                std::fprintf(stderr, "bench_closest: Embree: %s\n", eerr.c_str());
                return 1;
            }
            double worst = 0;
            uint32_t other_triangle = 0;
            for (uint32_t i = 0; i < n; ++i) {
                worst = std::max(worst, std::fabs(std::sqrt(hits[i].dist2) - edist[i]));
                other_triangle += etri[i] != hits[i].triangle;
            }
            const double ns = 1e9 * median(tq), ours = 1e9 * median(tours);
            std::printf("embree,%u,none,%d,%.1f,%.1f,%.1f,%.1f,,,,%.1f\n", n, (int)tq.size(), 1e6 * median(tb),
                        1e6 * bench::summarize(tb).min, ns, 1e9 * bench::summarize(tq).min, brute_ns / ns);
            std::printf("# embree_vs_dffd,%u,dffd_ns=%.1f,embree_ns=%.1f,ratio=%.2f,dffd_hinted_ns=%.1f,"
                        "ratio_hinted=%.2f,embree_max_disagreement=%.3g,other_triangle=%u\n",
                        n, ours, ns, ns / ours, hinted_ns, ns / hinted_ns, worst / diag, other_triangle);
        }
#endif
    }
    std::printf("# fit attachment, 3 iterations of (build + 10^4 batch queries hinted by the previous answer):"
                " %.3f ms from the medians, %.3f ms from the minima\n",
                3 * (build_us * 1e-3 + fit_query_s * 1e3), 3 * (build_us_min * 1e-3 + fit_query_min_s * 1e3));
    return 0;
}
