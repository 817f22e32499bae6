// dffd sibson CONTROLS QUERIES [--stats]: 3D Sibson coordinates of query points.
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/io/mesh.h"
#include "dffd/sibson.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd sibson CONTROLS QUERIES [--stats]\n"
    "\n"
    "Sibson (natural-neighbour) coordinates of every point of QUERIES with respect to the\n"
    "points of CONTROLS (xyz files or meshes' vertices; the controls are used as given, no\n"
    "corners are added). One line per query on standard output:\n"
    "    q status n volume idx_1 w_1 ... idx_n w_n\n"
    "status 1: inside the convex hull (n neighbours, weights sorted by control index, %.17g);\n"
    "status 0: outside or on the hull (n = 0). volume: the query's new Voronoi cell (1 for a\n"
    "query exactly on a control point, which gets weight 1).\n"
    "\n"
    "  --stats    print 'sibson: controls=K queries=M build_s=S query_s=S ...' on stderr\n";

void append_g17(std::string& s, double v) {
    char buf[32];
    const int n = std::snprintf(buf, sizeof buf, "%.17g", v);
    s.append(buf, (size_t)n);
}

}  // namespace

int cmd_sibson(int argc, char** argv) {
    const char* cmd = "sibson";
    Args args;
    if (const int rc = parse_command(cmd, kHelp, argc, argv, {}, {"--stats", "--json"}, args); rc != kGoOn) return rc;
    std::string err;
    if (args.positional.size() != 2)
        return fail(cmd, kExitUsage, std::string("expected CONTROLS and QUERIES\n") + kHelp);
    dffd_io::Mesh controls, queries;
    if (!dffd_io::read_points(args.positional[0], controls, err)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_points(args.positional[1], queries, err)) return fail(cmd, kExitInput, err);
    if (controls.vertex_count() > 0x7ffffffe)
        return fail(cmd, kExitCapacity, args.positional[0] + ": too many points");
    const uint32_t k = (uint32_t)controls.vertex_count();

    dffd_sibson_limits limits;
    dffd_sibson_limits_default(&limits, k);
    dffd_sibson sib;
    ArenaMemory mem;
    size_t arena_bytes = 0;
    dffd_status s = DFFD_OK;
    double build_s = 0.0, query_s = 0.0;
    const size_t m = queries.vertex_count();
    std::vector<uint32_t> idx, count(m, 0);
    std::vector<double> w, vol(m, 0.0);
    std::vector<dffd_status> status(m, DFFD_OK);
    // The default limits, grown when the triangulation or a query needs more (a query near a
    // surface of sites can have hundreds of natural neighbours and a large cavity): up to 6 tries.
    for (int attempt = 0; attempt < 6; ++attempt) {
        arena_bytes = dffd_sibson_size(&limits);
        if (!mem.reset(arena_bytes)) return no_memory(cmd, arena_bytes);
        s = dffd_sibson_init(&sib, &mem.arena, &limits);
        if (s != DFFD_OK) break;
        const double t0 = now_seconds();
        s = dffd_sibson_build(&sib, controls.xyz.data(), k);
        build_s = now_seconds() - t0;
        bool grow = s == DFFD_ERR_CAPACITY;
        if (s == DFFD_OK) {
            // All queries first (timed), then the formatting (not timed).
            const uint32_t cap = limits.max_neighbors;
            idx.assign(m * cap, 0);
            w.assign(m * cap, 0.0);
            const double t1 = now_seconds();
            for (size_t i = 0; i < m; ++i) {
                status[i] = dffd_sibson_query(&sib, queries.xyz.data() + 3 * i, idx.data() + i * cap,
                                              w.data() + i * cap, cap, &count[i], &vol[i]);
                if (status[i] == DFFD_ERR_CAPACITY) grow = true;
            }
            query_s = now_seconds() - t1;
        }
        if (!grow) break;
        const bool more = limits.max_neighbors < k || limits.max_tets < 0x1fffffff;
        if (!more || attempt == 5) break;
        limits.max_tets = limits.max_tets * 2 > 0x1fffffff ? 0x1fffffff : limits.max_tets * 2;
        limits.max_cavity = limits.max_cavity * 4 > limits.max_tets ? limits.max_tets : limits.max_cavity * 4;
        limits.max_neighbors = limits.max_neighbors * 4 > k ? k : limits.max_neighbors * 4;
    }
    if (s != DFFD_OK) {
        std::string why = args.positional[0] + ": " + dffd_status_str(s);
        if (s == DFFD_ERR_DEGENERATE) why += " (fewer than 4 affinely independent control points)";
        if (s == DFFD_ERR_NUMERIC) why += " (coordinates too large or too small in magnitude?)";
        return fail(cmd, exit_code_for(s), why);
    }
    const uint32_t cap = limits.max_neighbors;
    std::string out;
    out.reserve(m * 200);
    size_t outside = 0;
    for (size_t i = 0; i < m; ++i) {
        const dffd_status si = status[i];
        append_u32(out, (uint32_t)i);
        if (si == DFFD_ERR_OUTSIDE) {
            out += " 0 0 0\n";
            ++outside;
            continue;
        }
        if (si != DFFD_OK) {
            return fail(cmd, exit_code_for(si),
                        args.positional[1] + ": query " + std::to_string(i) + ": " + dffd_status_str(si) +
                            (si == DFFD_ERR_NUMERIC ? " (coordinates too large or too small in magnitude?)" : ""));
        }
        const uint32_t n = count[i];
        out += " 1 ";
        append_u32(out, n);
        out += ' ';
        // CGAL's convention, which this output follows: volume 1 for a query on a site.
        append_g17(out, vol[i] == 0.0 ? 1.0 : vol[i]);
        for (uint32_t j = 0; j < n; ++j) {
            out += ' ';
            append_u32(out, idx[i * cap + j]);
            out += ' ';
            append_g17(out, w[i * cap + j]);
        }
        out += '\n';
    }
    std::fwrite(out.data(), 1, out.size(), stdout);
    if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
        return fail(cmd, kExitOutput, "cannot write to standard output");
    }
    if (args.has("--stats") || args.has("--json")) {
        const dffd_sibson_stats& st = sib.stats;
        StatsLine line_out(args.has("--json"), stderr);  // the coordinates are on standard output
        line_out.printf(
                     "sibson: controls=%u queries=%zu build_s=%.6f query_s=%.6f us_per_query=%.3f "
                     "inside=%llu outside=%zu on_site=%llu mean_neighbors=%.2f max_neighbors=%u "
                     "mean_cavity=%.2f max_cavity=%u tets=%u arena_bytes=%zu\n",
                     k, m, build_s, query_s, m ? 1e6 * query_s / (double)m : 0.0,
                     (unsigned long long)st.inside, outside, (unsigned long long)st.on_site,
                     st.inside ? (double)st.neighbors / (double)st.inside : 0.0, st.max_neighbors_seen,
                     st.inside > st.on_site ? (double)st.cavity_tets / (double)(st.inside - st.on_site) : 0.0,
                     st.max_cavity_seen, sib.dt.n_finite_tets, arena_bytes);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
