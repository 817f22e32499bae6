// dffd compare A B: the RMS and largest vertex-to-vertex distance of two meshes with the same
// vertices (a fitted model against its truth), and the distance to B's surface.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/closest.h"
#include "dffd/io/mesh.h"

namespace dffd_cli {

namespace {

const char* kCompareHelp =
    "usage: dffd compare A B\n"
    "\n"
    "Prints 'compare: vertices=N rms=R max=M rms_relative=r surface_rms=S surface_max=X' for two\n"
    "meshes with the same vertex count: the RMS and largest distance between corresponding\n"
    "vertices (relative: to the bounding-box diagonal of B), and, when B has triangles, the RMS\n"
    "and largest distance from A's vertices to B's surface (which a surface fit can reach even\n"
    "where its vertices slid along the surface).\n";

}  // namespace

int cmd_compare(int argc, char** argv) {
    const char* cmd = "compare";
    Args args;
    if (const int rc = parse_command(cmd, kCompareHelp, argc, argv, {}, {}, args); rc != kGoOn) return rc;
    std::string err;
    if (args.positional.size() != 2) return fail(cmd, kExitUsage, std::string("expected A B\n") + kCompareHelp);
    dffd_io::Mesh a, b;
    if (!dffd_io::read_points(args.positional[0], a, err)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_points(args.positional[1], b, err)) return fail(cmd, kExitInput, err);
    dffd_io::Mesh bm;
    std::string merr;
    const dffd_io::MeshFormat* b_format = dffd_io::mesh_format_for(args.positional[1]);
    const bool b_mesh = (!b_format || b_format->faces) && dffd_io::read_mesh(args.positional[1], bm, merr);
    if (a.vertex_count() != b.vertex_count())
        return fail(cmd, kExitInput, args.positional[0] + " has " + std::to_string(a.vertex_count()) + " vertices, " +
                                         args.positional[1] + " " + std::to_string(b.vertex_count()) +
                                         ": the meshes have different vertex counts");
    double ss = 0, mx = 0;
    for (size_t i = 0; i < a.xyz.size(); i += 3) {
        double d2 = 0;
        for (int k = 0; k < 3; ++k) d2 += (a.xyz[i + k] - b.xyz[i + k]) * (a.xyz[i + k] - b.xyz[i + k]);
        ss += d2;
        mx = std::fmax(mx, std::sqrt(d2));
    }
    double lo[3], hi[3], L2 = 0;
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = b.xyz[k];
    for (size_t i = 0; i < b.xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::fmin(lo[k], b.xyz[i + k]);
            hi[k] = std::fmax(hi[k], b.xyz[i + k]);
        }
    for (int k = 0; k < 3; ++k) L2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    const double rms = std::sqrt(ss / (double)a.vertex_count());
    if (!std::isfinite(rms) || !std::isfinite(mx) || !std::isfinite(L2))
        return fail(cmd, kExitNumeric, args.positional[0] + " and " + args.positional[1] +
                                           ": the distances overflow (coordinates too large)");
    // The whole line is printed at the end: a failure leaves no partial line on standard output.
    char line[256];
    std::snprintf(line, sizeof line, "compare: vertices=%zu rms=%.6g max=%.6g rms_relative=%.6g", a.vertex_count(), rms,
                  mx, L2 > 0 ? rms / std::sqrt(L2) : 0.0);
    std::string text = line;
    if (b_mesh) {
        if (!check_coordinate_range(args.positional[0], a.xyz, err) ||
            !check_coordinate_range(args.positional[1], bm.xyz, err))
            return fail(cmd, kExitInput, err);
        dffd_closest_limits cl{(uint32_t)bm.vertex_count(), (uint32_t)bm.triangle_count()};
        std::vector<unsigned char> mem(dffd_closest_size(&cl) + DFFD_ARENA_ALIGN);
        dffd_arena ar;
        dffd_arena_init(&ar, mem.data(), mem.size());
        dffd_closest c;
        dffd_status st = dffd_closest_init(&c, &ar, &cl);
        if (st == DFFD_OK) st = dffd_closest_build(&c, bm.xyz.data(), cl.max_vertices, bm.tri.data(), cl.max_triangles);
        double s2 = 0, smax = 0;
        uint32_t hint = DFFD_CLOSEST_NONE;
        for (size_t i = 0; st == DFFD_OK && i < a.xyz.size(); i += 3) {
            dffd_closest_hit h;
            st = dffd_closest_query(&c, &a.xyz[i], hint, &h);
            if (st != DFFD_OK) break;
            hint = h.triangle;
            s2 += h.dist2;
            smax = std::fmax(smax, std::sqrt(h.dist2));
        }
        if (st != DFFD_OK)
            return fail(cmd, exit_code_for(st), args.positional[1] + ": surface distance: " + dffd_status_str(st));
        std::snprintf(line, sizeof line, " surface_rms=%.6g surface_max=%.6g", std::sqrt(s2 / (double)a.vertex_count()),
                      smax);
        text += line;
    }
    text += '\n';
    std::fwrite(text.data(), 1, text.size(), stdout);
    // ferror too: a write that failed before the flush leaves nothing for fflush to fail on.
    if (std::fflush(stdout) != 0 || std::ferror(stdout))
        return fail(cmd, kExitOutput, "cannot write to standard output");
    return kExitOk;
}

}  // namespace dffd_cli
