// Sibson coordinates benchmark: dffd's build and query times for the DFFD layout (random
// control points plus the 8 corners of an enclosing box), queries in random and in coherent
// (Morton-sorted) order, and CGAL 5.5's sibson_natural_neighbor_coordinates_3 on the same
// controls and queries when this binary is built with it (bench_sibson_cgal). Prints CSV.
//
//   bench_sibson [--quick] [--repeats R]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "bench_common.h"
#include "spatial_sort.h"
#include "dffd/sibson.h"

#ifdef DFFD_WITH_CGAL
namespace bench {
struct CgalSibson;
CgalSibson* cgal_sibson_build(const std::vector<double>& sites, double* seconds, size_t* bytes);
double cgal_sibson_queries(CgalSibson* c, const std::vector<double>& queries, uint64_t* neighbors,
                           uint32_t* max_neighbors, uint64_t* outside);
bool cgal_sibson_weights(CgalSibson* c, const double q[3], std::vector<std::pair<uint32_t, double>>& w);
void cgal_sibson_free(CgalSibson* c);
const char* cgal_sibson_version();
}  // namespace bench
#endif

namespace {

// The controls: n uniform points in [0,1)^3 and the corners of [-0.05, 1.05]^3, the layout of
// method.md section 1 (the model's box enlarged about its centre).
std::vector<double> controls(uint32_t n) {
    std::vector<double> c = bench::uniform_points(n, 4242 + n);
    for (int k = 0; k < 8; ++k) {
        c.push_back((k & 1) ? 1.05 : -0.05);
        c.push_back((k & 2) ? 1.05 : -0.05);
        c.push_back((k & 4) ? 1.05 : -0.05);
    }
    return c;
}

// The same points sorted along a Morton (Z-order) curve on a 2^21 grid over [0,1)^3: the
// "coherent" order, where consecutive queries are close (as the vertices of a mesh are).
std::vector<double> morton_sorted(const std::vector<double>& q) {
    const size_t n = q.size() / 3;
    std::vector<std::pair<uint64_t, size_t>> key(n);
    for (size_t i = 0; i < n; ++i) {
        uint64_t k = 0;
        for (int a = 0; a < 3; ++a) {
            const double x = std::min(std::max(q[3 * i + a], 0.0), 1.0);
            k |= dffd::morton_spread_21((uint64_t)(x * 2097151.0)) << a;
        }
        key[i] = {k, i};
    }
    std::sort(key.begin(), key.end());
    std::vector<double> out(q.size());
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) out[3 * i + a] = q[3 * key[i].second + a];
    return out;
}

struct Ours {
    std::vector<unsigned char> mem;
    dffd_sibson s{};
    dffd_sibson_limits limits{};
    size_t bytes = 0;
    dffd_status status = DFFD_ERR_STATE;
};

// init + build in a fresh buffer (page faults paid inside the timing, as the peer pays its
// allocations). Returns the seconds.
double build_ours(Ours& o, const std::vector<double>& sites) {
    const uint32_t n = (uint32_t)(sites.size() / 3);
    dffd_sibson_limits_default(&o.limits, n);
    o.bytes = dffd_sibson_size(&o.limits);
    std::vector<unsigned char>().swap(o.mem);
    const double t0 = bench::now();
    o.mem.resize(o.bytes + DFFD_ARENA_ALIGN);
    dffd_arena a;
    dffd_arena_init(&a, o.mem.data(), o.mem.size());
    o.status = dffd_sibson_init(&o.s, &a, &o.limits);
    if (o.status == DFFD_OK) o.status = dffd_sibson_build(&o.s, sites.data(), n);
    return bench::now() - t0;
}

struct QueryRun {
    double seconds = 0;
    uint64_t neighbors = 0, outside = 0, failed = 0;
    uint32_t max_neighbors = 0;
};

QueryRun query_ours(Ours& o, const std::vector<double>& q) {
    QueryRun r;
    const uint32_t cap = o.limits.max_neighbors;
    std::vector<uint32_t> idx(cap);
    std::vector<double> w(cap);
    const size_t n = q.size() / 3;
    const double t0 = bench::now();
    for (size_t i = 0; i < n; ++i) {
        uint32_t count = 0;
        double volume = 0;
        const dffd_status st = dffd_sibson_query(&o.s, &q[3 * i], idx.data(), w.data(), cap, &count, &volume);
        if (st == DFFD_OK) {
            r.neighbors += count;
            if (count > r.max_neighbors) r.max_neighbors = count;
        } else if (st == DFFD_ERR_OUTSIDE) {
            ++r.outside;
        } else {
            ++r.failed;
        }
    }
    r.seconds = bench::now() - t0;
    return r;
}

#ifdef DFFD_WITH_CGAL
// Largest weight difference between ours and CGAL's over the first `m` queries (a missing
// neighbour counts as weight 0): a check that both compute the same thing.
double max_weight_diff_vs_cgal(Ours& o, bench::CgalSibson* c, const std::vector<double>& q, size_t m) {
    const uint32_t cap = o.limits.max_neighbors;
    std::vector<uint32_t> idx(cap);
    std::vector<double> w(cap);
    std::vector<std::pair<uint32_t, double>> cw;
    std::vector<double> dense(o.s.dt.n_points, 0.0);
    double worst = 0;
    for (size_t i = 0; i < m && 3 * i < q.size(); ++i) {
        uint32_t count = 0;
        double volume = 0;
        const dffd_status st = dffd_sibson_query(&o.s, &q[3 * i], idx.data(), w.data(), cap, &count, &volume);
        const bool inside = bench::cgal_sibson_weights(c, &q[3 * i], cw);
        if ((st == DFFD_OK) != inside) return INFINITY;
        for (uint32_t k = 0; k < count; ++k) dense[idx[k]] += w[k];
        for (const auto& e : cw) dense[e.first] -= e.second;
        for (uint32_t k = 0; k < count; ++k) {
            worst = std::max(worst, std::fabs(dense[idx[k]]));
            dense[idx[k]] = 0;
        }
        for (const auto& e : cw) {
            worst = std::max(worst, std::fabs(dense[e.first]));
            dense[e.first] = 0;
        }
    }
    return worst;
}
#endif

}  // namespace

int main(int argc, char** argv) {
    bool quick = false;
    int repeats = -1;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) quick = true;
        else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
        else {
            std::fprintf(stderr, "usage: %s [--quick] [--repeats R]\n", argv[0]);
            return 2;
        }
    }
    if (repeats < 1) repeats = quick ? 3 : 5;
    const uint32_t n_queries = quick ? 10000 : 100000;
    std::printf("%s\n", bench::header_line().c_str());
#ifdef DFFD_WITH_CGAL
    std::printf("# peer: CGAL %s sibson_natural_neighbor_coordinates_3 on Delaunay_triangulation_3<Epick>"
                " (range insertion), each query's walk started in a cell of the previous query's"
                " first neighbour; its memory_bytes: cells + vertices of the triangulation"
                " (sizeof x count, a lower bound)\n",
                bench::cgal_sibson_version());
#else
    std::printf("# peer: CGAL not built in: its rows are missing\n");
#endif
    std::printf("# controls: n uniform in [0,1)^3 + the 8 corners of [-0.05,1.05]^3; queries: uniform in"
                " [0,1)^3; order random = as generated, morton = the same queries sorted along a Morton"
                " (Z-order) curve; query times per query, median (min, max) of the repeats, ours and"
                " the peer's repeats interleaved; build time = init + build (peer: range insertion)\n");
    std::printf("impl,controls,order,queries,repeats,build_median_s,query_median_us,query_min_us,"
                "query_max_us,queries_per_s,mean_neighbors,max_neighbors,outside,memory_bytes,"
                "throughput_ratio_vs_cgal,max_dw_vs_cgal\n");
    std::fflush(stdout);
    int failures = 0;
    for (uint32_t n_random : {60u, 1000u}) {
        const std::vector<double> sites = controls(n_random);
        const uint32_t n_controls = (uint32_t)(sites.size() / 3);
        const std::vector<double> random_order = bench::uniform_points(n_queries, 777 + n_random);
        const std::vector<double> coherent = morton_sorted(random_order);
        for (int order = 0; order < 2; ++order) {
            const std::vector<double>& q = order == 0 ? random_order : coherent;
            const char* order_name = order == 0 ? "random" : "morton";
            std::vector<double> our_build, our_query, peer_build, peer_query;
            QueryRun ours_last;
            size_t our_bytes = 0;
            double max_dw = -1;
#ifdef DFFD_WITH_CGAL
            QueryRun peer_last;
            size_t peer_bytes = 0;
            auto run_peer = [&]() {
                double b = 0;
                bench::CgalSibson* c = bench::cgal_sibson_build(sites, &b, &peer_bytes);
                QueryRun r;
                r.seconds = bench::cgal_sibson_queries(c, q, &r.neighbors, &r.max_neighbors, &r.outside);
                peer_build.push_back(b);
                peer_query.push_back(r.seconds);
                peer_last = r;
                bench::cgal_sibson_free(c);
            };
#endif
            bool ok = true;
            for (int r = 0; r < repeats && ok; ++r) {
#ifdef DFFD_WITH_CGAL
                if (r % 2) run_peer();
#endif
                Ours o;
                const double b = build_ours(o, sites);
                if (o.status != DFFD_OK) {
                    std::printf("dffd,%u,%s,%u,0,,,,,,,,,,,  # build failed: %s\n", n_controls, order_name,
                                n_queries, dffd_status_str(o.status));
                    ok = false;
                    break;
                }
                const QueryRun qr = query_ours(o, q);
                our_build.push_back(b);
                our_query.push_back(qr.seconds);
                ours_last = qr;
                our_bytes = o.bytes;
#ifdef DFFD_WITH_CGAL
                if (!(r % 2)) run_peer();
#endif
            }
            if (!ok) {
                ++failures;
                continue;
            }
#ifdef DFFD_WITH_CGAL
            {  // Untimed: both compute the same weights (CGAL's constructions are inexact).
                Ours o;
                build_ours(o, sites);
                double unused = 0;
                size_t unused_bytes = 0;
                bench::CgalSibson* c = bench::cgal_sibson_build(sites, &unused, &unused_bytes);
                max_dw = max_weight_diff_vs_cgal(o, c, q, 2000);
                bench::cgal_sibson_free(c);
            }
#endif
            if (ours_last.failed) {
                std::printf("# dffd: %llu queries failed (neither ok nor outside)\n",
                            (unsigned long long)ours_last.failed);
                ++failures;
            }
            const bench::Stats sb = bench::summarize(our_build), sq = bench::summarize(our_query);
            const double per = 1e6 / n_queries;
            std::string ratio;
#ifdef DFFD_WITH_CGAL
            const bench::Stats cb = bench::summarize(peer_build), cq = bench::summarize(peer_query);
            ratio = std::to_string(cq.median / sq.median);
            std::printf("cgal,%u,%s,%u,%zu,%.6g,%.4f,%.4f,%.4f,%.0f,%.3f,%u,%llu,%zu,,\n", n_controls, order_name,
                        n_queries, peer_query.size(), cb.median, cq.median * per, cq.min * per, cq.max * per,
                        n_queries / cq.median,
                        (double)peer_last.neighbors / (double)(n_queries - peer_last.outside),
                        peer_last.max_neighbors, (unsigned long long)peer_last.outside, peer_bytes);
#endif
            std::string dw;
            if (max_dw >= 0) {
                char buf[32];
                std::snprintf(buf, sizeof buf, "%.3g", max_dw);
                dw = buf;
            }
            std::printf("dffd,%u,%s,%u,%zu,%.6g,%.4f,%.4f,%.4f,%.0f,%.3f,%u,%llu,%zu,%s,%s\n", n_controls,
                        order_name, n_queries, our_query.size(), sb.median, sq.median * per, sq.min * per,
                        sq.max * per, n_queries / sq.median,
                        (double)ours_last.neighbors / (double)(n_queries - ours_last.outside),
                        ours_last.max_neighbors, (unsigned long long)ours_last.outside, our_bytes,
                        ratio.c_str(), dw.c_str());
            std::fflush(stdout);
        }
    }
    return failures ? 1 : 0;
}
