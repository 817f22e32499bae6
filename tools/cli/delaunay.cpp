// dffd delaunay POINTS [-o TETS] [--stats]: the 3D Delaunay triangulation of a point set.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "cli.h"
#include "dffd/delaunay.h"
#include "dffd/io/file.h"
#include "dffd/io/mesh.h"
#include "dffd/platform.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd delaunay POINTS [-o TETS] [--stats]\n"
    "\n"
    "Triangulates the points of POINTS (an xyz file, or the vertices of an OBJ/OFF/PLY mesh)\n"
    "and writes one line per finite tetrahedron: four 0-based point indices, positively\n"
    "oriented (det[b-a, c-a, d-a] > 0). Without -o the tetrahedra go to standard output.\n"
    "Of equal points the one of lowest index is kept; each later copy is reported on stderr\n"
    "('point J duplicates point I') and skipped.\n"
    "\n"
    "  -o TETS    write the tetrahedra to TETS (atomically)\n"
    "  --stats    print 'delaunay: points=N unique=U tets=T build_s=S ...' on stderr\n";

}  // namespace

int cmd_delaunay(int argc, char** argv) {
    const char* cmd = "delaunay";
    Args args;
    if (const int rc = parse_command(cmd, kHelp, argc, argv, {"-o"}, {"--stats", "--json"}, args); rc != kGoOn) return rc;
    std::string err;
    if (args.positional.size() != 1)
        return fail(cmd, kExitUsage, std::string("expected one POINTS file\n") + kHelp);
    const std::string in_path = args.positional[0];
    if (args.has("-o")) {
        const int rc = check_output(cmd, "-o", args.get("-o"));
        if (rc != kExitOk) return rc;
    }

    dffd_io::Mesh pts;
    if (!dffd_io::read_points(in_path, pts, err)) return fail(cmd, kExitInput, err);
    const size_t n64 = pts.vertex_count();
    if (n64 > 0x7ffffffe) return fail(cmd, kExitCapacity, in_path + ": too many points");
    const uint32_t n = (uint32_t)n64;

    // Default limits; on a capacity error (degenerate inputs can need more tetrahedra or a
    // larger cavity than the default guess) retry with larger ones.
    dffd_delaunay_limits limits;
    dffd_delaunay_limits_default(&limits, n);
    dffd_delaunay dt;
    dffd_status s = DFFD_OK;
    ArenaMemory mem;
    size_t arena_bytes = 0;
    double build_s = 0.0;
    for (int attempt = 0; attempt < 4; ++attempt) {
        arena_bytes = dffd_delaunay_size(&limits);
        if (!mem.reset(arena_bytes)) return no_memory(cmd, arena_bytes);
        s = dffd_delaunay_init(&dt, &mem.arena, &limits);
        if (s != DFFD_OK) break;
        const double t0 = now_seconds();
        s = dffd_delaunay_build(&dt, pts.xyz.data(), n);
        build_s = now_seconds() - t0;
        if (s != DFFD_ERR_CAPACITY) break;
        const uint64_t more_tets = 2ull * limits.max_tets;
        limits.max_tets = more_tets > 0x3fffffff ? 0x3fffffff : (uint32_t)more_tets;
        limits.max_cavity = limits.max_cavity * 4 > limits.max_tets ? limits.max_tets : limits.max_cavity * 4;
    }
    if (s != DFFD_OK) {
        std::string why = in_path + ": " + dffd_status_str(s);
        if (s == DFFD_ERR_DEGENERATE) why += " (fewer than 4 affinely independent points)";
        if (s == DFFD_ERR_INVALID_ARGUMENT) why += " (non-finite coordinate)";
        return fail(cmd, exit_code_for(s), why);
    }
    if (dt.n_duplicates > 0) {
        // Each skipped copy and the kept point it equals (the lowest index of its set), by index.
        std::vector<std::pair<uint32_t, uint32_t>> dups;
        for (uint32_t k = 0; k < dt.n_points; ++k)
            if (dffd_delaunay_is_duplicate(&dt, k))
                dups.emplace_back(dffd_delaunay_input_index(&dt, k),
                                  dffd_delaunay_input_index(&dt, dffd_delaunay_duplicate_of(&dt, k)));
        std::sort(dups.begin(), dups.end());
        std::fprintf(stderr, "dffd delaunay: %u duplicate point%s skipped (the lowest index of equal points is kept)\n",
                     dt.n_duplicates, dt.n_duplicates > 1 ? "s" : "");
        const size_t kShown = 10;
        for (size_t i = 0; i < dups.size() && i < kShown; ++i)
            std::fprintf(stderr, "dffd delaunay: point %u duplicates point %u\n", dups[i].first, dups[i].second);
        if (dups.size() > kShown) std::fprintf(stderr, "dffd delaunay: ... and %zu more\n", dups.size() - kShown);
    }

    // Output: one line per finite tetrahedron.
    std::string text;
    text.reserve((size_t)dt.n_finite_tets * 32);
    for (uint32_t t = 0; t < dt.slots_used; ++t) {
        if (dffd_delaunay_is_free(&dt, t) || dffd_delaunay_is_infinite(&dt, t)) continue;
        for (unsigned k = 0; k < 4; ++k) {
            append_u32(text, dffd_delaunay_input_index(&dt, dffd_delaunay_tet_vertex(&dt, t, k)));
            text.push_back(k == 3 ? '\n' : ' ');
        }
    }
    if (args.has("-o")) {
        if (!dffd_io::write_text(args.get("-o"), text, err)) return fail(cmd, kExitOutput, err);
    } else {
        std::fwrite(text.data(), 1, text.size(), stdout);
        if (std::fflush(stdout) != 0 || std::ferror(stdout))
            return fail(cmd, kExitOutput, "cannot write to standard output");
    }
    if (args.has("--stats") || args.has("--json")) {
        const dffd_predicate_stats& p = dt.stats.predicates;
        // The tetrahedra go to standard output without -o: the JSON then goes to stderr.
        StatsLine line_out(args.has("--json"), args.has("-o") ? stdout : stderr);
        line_out.printf(
                     "delaunay: points=%u unique=%u tets=%u build_s=%.6f duplicates=%u "
                     "infinite_tets=%u slots=%u points_per_s=%.0f orient_filter=%llu "
                     "orient_exact=%llu insphere_filter=%llu insphere_exact=%llu "
                     "insphere_perturbed=%llu walk_steps_per_point=%.2f cavity_mean=%.2f "
                     "cavity_max=%u arena_bytes=%zu arena_bytes_per_point=%.1f\n",
                     n, dt.n_vertices, dt.n_finite_tets, build_s, dt.n_duplicates,
                     dt.n_tets - dt.n_finite_tets, dt.slots_used, build_s > 0 ? n / build_s : 0.0,
                     (unsigned long long)p.orient_filter, (unsigned long long)p.orient_exact,
                     (unsigned long long)p.insphere_filter, (unsigned long long)p.insphere_exact,
                     (unsigned long long)p.insphere_perturbed,
                     n ? (double)dt.stats.walk_steps / n : 0.0,
                     dt.n_vertices > 4 ? (double)dt.stats.cavity_tets / (dt.n_vertices - 4) : 0.0,
                     dt.stats.max_cavity_seen, arena_bytes, n ? (double)arena_bytes / n : 0.0);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
