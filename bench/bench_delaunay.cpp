// Delaunay benchmark: dffd's build time against n for several distributions, and CGAL's on the
// same points when this binary is built with it (bench_delaunay_cgal). Prints CSV on stdout.
//
//   bench_delaunay [--quick] [--repeats R] [--max-n N] [--dists uniform,clustered,sphere]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/delaunay.h"

#ifdef DFFD_WITH_CGAL
namespace bench {
double cgal_delaunay_seconds(const std::vector<double>& xyz, uint64_t* finite_cells);
const char* cgal_version();
}
#endif

namespace {

struct OurRun {
    double seconds = 0;
    uint32_t finite_tets = 0;
    size_t arena_bytes = 0;
    dffd_delaunay_stats stats{};
    int status = 0;
};

// init + build in a fresh, untouched buffer: page faults are paid inside the timing, as the
// peer pays its own allocations.
OurRun run_ours(const std::vector<double>& xyz) {
    OurRun r;
    const uint32_t n = (uint32_t)(xyz.size() / 3);
    dffd_delaunay_limits l;
    dffd_delaunay_limits_default(&l, n);
    r.arena_bytes = dffd_delaunay_size(&l);
    void* mem = std::aligned_alloc(16, (r.arena_bytes + 15) / 16 * 16);
    if (!mem) {
        r.status = -100;
        return r;
    }
    const double t0 = bench::now();
    dffd_arena a;
    dffd_arena_init(&a, mem, r.arena_bytes);
    dffd_delaunay dt;
    r.status = dffd_delaunay_init(&dt, &a, &l);
    if (r.status == DFFD_OK) r.status = dffd_delaunay_build(&dt, xyz.data(), n);
    r.seconds = bench::now() - t0;
    r.finite_tets = dt.n_finite_tets;
    r.stats = dt.stats;
    std::free(mem);
    return r;
}

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    size_t b = 0;
    while (b <= s.size()) {
        size_t e = s.find(',', b);
        if (e == std::string::npos) e = s.size();
        if (e > b) out.push_back(s.substr(b, e - b));
        b = e + 1;
    }
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    bool quick = false;
    int repeats = 3;
    uint32_t max_n = 1000000, min_n = 0;
    std::string dists = "uniform,clustered,sphere";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) quick = true;
        else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--max-n") && i + 1 < argc) max_n = (uint32_t)std::atol(argv[++i]);
        else if (!std::strcmp(argv[i], "--min-n") && i + 1 < argc) min_n = (uint32_t)std::atol(argv[++i]);
        else if (!std::strcmp(argv[i], "--dists") && i + 1 < argc) dists = argv[++i];
        else {
            std::fprintf(stderr, "usage: %s [--quick] [--repeats R] [--min-n N] [--max-n N] [--dists a,b]\n", argv[0]);
            return 2;
        }
    }
    if (quick) {
        repeats = 1;
        if (max_n > 100000) max_n = 100000;
    }
    std::printf("%s\n", bench::header_line().c_str());
#ifdef DFFD_WITH_CGAL
    std::printf("# peer: CGAL %s Delaunay_triangulation_3, Epick, range insertion\n", bench::cgal_version());
#else
    std::printf("# peer: CGAL not built in: its columns are empty\n");
#endif
    // Both sides' memory comes from glibc's malloc: with GLIBC_TUNABLES=glibc.malloc.hugetlb=1 both
    // get transparent huge pages (run_bench.sh's delaunay_thp).
    const char* tun = std::getenv("GLIBC_TUNABLES");
    std::printf("# memory: both sides from glibc malloc, in the timing (page faults included); GLIBC_TUNABLES=%s\n",
                tun && *tun ? tun : "(unset)");
    std::printf("impl,distribution,n,repeats,median_s,min_s,max_s,points_per_s,finite_tets,"
                "orient_filter,orient_exact,insphere_filter,insphere_exact,insphere_perturbed,"
                "walk_steps_per_point,cavity_mean,arena_bytes_per_point,throughput_ratio_vs_cgal\n");
    std::fflush(stdout);
    const uint32_t sizes[] = {1000, 3000, 10000, 30000, 100000, 300000, 1000000};
    int failures = 0;
    for (const std::string& dist : split(dists)) {
        for (uint32_t n : sizes) {
            if (n > max_n || n < min_n) continue;
            const std::vector<double> xyz = bench::make_points(dist, n, 1234 + n);
            // Small sizes are repeated more so that their medians mean something.
            const int reps = n <= 10000 ? repeats * 5 : repeats;
            std::vector<double> ours, peer;
            OurRun last;
            uint64_t peer_cells = 0;
            for (int r = 0; r < reps; ++r) {
#ifdef DFFD_WITH_CGAL
                if (r % 2) peer.push_back(bench::cgal_delaunay_seconds(xyz, &peer_cells));
#endif
                last = run_ours(xyz);
                if (last.status != 0) break;
                ours.push_back(last.seconds);
#ifdef DFFD_WITH_CGAL
                if (!(r % 2)) peer.push_back(bench::cgal_delaunay_seconds(xyz, &peer_cells));
#endif
            }
            if (last.status != 0) {
                std::printf("dffd,%s,%u,0,,,,,,,,,,,,,,  # build failed: status %d\n", dist.c_str(), n, last.status);
                ++failures;
                continue;
            }
            const bench::Stats s = bench::summarize(ours);
            const dffd_predicate_stats& p = last.stats.predicates;
            std::string ratio;
            if (!peer.empty()) {
                const bench::Stats c = bench::summarize(peer);
                ratio = std::to_string(c.median / s.median);
                std::printf("cgal,%s,%u,%zu,%.6f,%.6f,%.6f,%.0f,%llu,,,,,,,,,\n", dist.c_str(), n,
                            peer.size(), c.median, c.min, c.max, n / c.median,
                            (unsigned long long)peer_cells);
            }
            std::printf("dffd,%s,%u,%zu,%.6f,%.6f,%.6f,%.0f,%u,%llu,%llu,%llu,%llu,%llu,%.2f,%.2f,%.1f,%s\n",
                        dist.c_str(), n, ours.size(), s.median, s.min, s.max, n / s.median,
                        last.finite_tets, (unsigned long long)p.orient_filter,
                        (unsigned long long)p.orient_exact, (unsigned long long)p.insphere_filter,
                        (unsigned long long)p.insphere_exact, (unsigned long long)p.insphere_perturbed,
                        (double)last.stats.walk_steps / n, (double)last.stats.cavity_tets / n,
                        (double)last.arena_bytes / n, ratio.c_str());
            std::fflush(stdout);
        }
    }
    return failures ? 1 : 0;
}
