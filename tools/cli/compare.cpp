// dffd compare A B: the RMS and largest vertex-to-vertex distance of two meshes with the same
// vertices (a fitted model against its truth), and the distance to B's surface.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/closest.h"
#include "dffd/io/mesh.h"
#include "dffd/render/heatmap.h"

namespace dffd_cli {

namespace {

const char* kCompareHelp =
    "usage: dffd compare A B [--colors OUT.ply [--max D]] [--json]\n"
    "\n"
    "Prints 'compare: vertices=N rms=R max=M rms_relative=r surface_rms=S surface_max=X' for two\n"
    "meshes with the same vertex count: the RMS and largest distance between corresponding\n"
    "vertices (relative: to the bounding-box diagonal of B), and, when B has triangles, the RMS\n"
    "and largest distance from A's vertices to B's surface (which a surface fit can reach even\n"
    "where its vertices slid along the surface).\n"
    "\n"
    "  --colors OUT.ply  A's vertices (and faces) with a colour per vertex for its distance to\n"
    "                    B's surface (B must have triangles; A and B may then have different\n"
    "                    vertex counts, and only the surface figures are printed): the fixed\n"
    "                    scale of the README (dark blue 0 .. pale yellow at D and above)\n"
    "  --max D           the distance of the scale's top colour (default 1% of B's bounding-box\n"
    "                    diagonal); printed as colors_max=D\n"
    "  --json            the figures as one JSON object instead of key=value\n";

}  // namespace

int cmd_compare(int argc, char** argv) {
    const char* cmd = "compare";
    Args args;
    if (const int rc = parse_command(cmd, kCompareHelp, argc, argv, {"--colors", "--max"}, {"--json"}, args); rc != kGoOn) return rc;
    std::string err;
    if (args.positional.size() != 2) return fail(cmd, kExitUsage, std::string("expected A B\n") + kCompareHelp);
    const bool colors = args.has("--colors");
    if (args.has("--max") && !colors) return fail(cmd, kExitUsage, "--max needs --colors");
    const std::string colors_path = args.get("--colors");
    if (colors) {
        const dffd_io::MeshFormat* cf = dffd_io::mesh_format_for(colors_path);
        if (!cf || std::string(cf->name) != "PLY") return fail(cmd, kExitUsage, colors_path + ": --colors must end in .ply");
        if (const int rc = check_output(cmd, "--colors", colors_path); rc != kExitOk) return rc;
    }
    dffd_io::Mesh a, b;
    if (!dffd_io::read_points(args.positional[0], a, err)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_points(args.positional[1], b, err)) return fail(cmd, kExitInput, err);
    dffd_io::Mesh bm;
    std::string merr;
    const dffd_io::MeshFormat* b_format = dffd_io::mesh_format_for(args.positional[1]);
    const bool b_mesh = (!b_format || b_format->faces) && dffd_io::read_mesh(args.positional[1], bm, merr);
    if (colors && !b_mesh)
        return fail(cmd, kExitInput, (merr.empty() ? args.positional[1] + ": has no triangles" : merr) +
                                         ": --colors needs B's surface");
    const bool same = a.vertex_count() == b.vertex_count();
    if (!same && !colors)
        return fail(cmd, kExitInput, args.positional[0] + " has " + std::to_string(a.vertex_count()) + " vertices, " +
                                         args.positional[1] + " " + std::to_string(b.vertex_count()) +
                                         ": the meshes have different vertex counts");
    double ss = 0, mx = 0;
    for (size_t i = 0; same && i < a.xyz.size(); i += 3) {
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
    Stats stats("compare");
    stats.add("vertices", (uint64_t)a.vertex_count());
    if (same) {
        stats.add("rms", rms);
        stats.add("max", mx);
        stats.add("rms_relative", L2 > 0 ? rms / std::sqrt(L2) : 0.0);
    }
    if (b_mesh) {
        std::vector<double> dist;
        if (const int rc = surface_distances(cmd, args.positional[0], a.xyz, args.positional[1], bm, dist);
            rc != kExitOk)
            return rc;
        double s2 = 0, smax = 0;
        for (double d : dist) {
            s2 += d * d;
            smax = std::fmax(smax, d);
        }
        stats.add("surface_rms", std::sqrt(s2 / (double)a.vertex_count()));
        stats.add("surface_max", smax);
        if (colors) {
            double top = 0;
            if (!heat_scale(args, bm.xyz, top, err)) return fail(cmd, kExitUsage, err);
            dffd_io::Mesh heat;
            dffd_io::Mesh am;
            std::string e2;
            const dffd_io::MeshFormat* af = dffd_io::mesh_format_for(args.positional[0]);
            if ((!af || af->faces) && dffd_io::read_mesh(args.positional[0], am, e2)) heat.tri = am.tri;
            heat.xyz = a.xyz;
            heat.attributes.rgb.resize(a.xyz.size());
            for (size_t i = 0; i < dist.size(); ++i) dffd_render::heat_colour(dist[i], top, &heat.attributes.rgb[3 * i]);
            if (!dffd_io::write_mesh(colors_path, heat, err)) return fail(cmd, kExitOutput, err);
            stats.add("colors_max", top);
        }
    }
    std::string text = stats.text(args.has("--json"));
    std::fwrite(text.data(), 1, text.size(), stdout);
    // ferror too: a write that failed before the flush leaves nothing for fflush to fail on.
    if (std::fflush(stdout) != 0 || std::ferror(stdout))
        return fail(cmd, kExitOutput, "cannot write to standard output");
    return kExitOk;
}

}  // namespace dffd_cli
