// dffd patches: a raw, noisy point cloud (a stereo rig's output, gross mismatches included)
// reduced to attractors for the fit by robust local plane fits (dffd/patches.h).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/io/file.h"
#include "dffd/io/mesh.h"
#include "dffd/patches.h"

namespace dffd_cli {

namespace {

const char* kPatchesHelp =
    "usage: dffd patches RAW -o ATTRACTORS.xyz [--cell SIZE] [--normals] [--min-points N]\n"
    "                    [--min-inliers F] [--max-rms R]\n"
    "\n"
    "Cuts the raw cloud RAW (xyz, or the vertices of a PLY/OBJ/OFF file) by a grid of cubic cells\n"
    "of edge SIZE (default: the cloud's bounding-box diagonal / 50) and fits a plane to each cell's\n"
    "points robustly (a least-median-of-squares start, then Tukey-reweighted least squares). Each\n"
    "cell holding a flat piece of surface gives one attractor: its inliers' centroid, on their plane\n"
    "('x y z' per line, with --normals 'x y z nx ny nz', the normal pointing away from the cloud's\n"
    "centre). A cell is rejected with fewer than N points or inliers (default 16: choose SIZE so that\n"
    "the surface's cells hold twice as many), with inliers fewer than F of its points (default 0.5),\n"
    "or with inliers farther than R x SIZE from their plane in RMS (default 0.2), or not thin across\n"
    "it. On stderr: 'patches: points=.. cells=.. kept=.. rejected_few=.. rejected_plane=..\n"
    "rejected_rms=.. inliers=.. cell=..'.\n";

}  // namespace

int cmd_patches(int argc, char** argv) {
    const char* cmd = "patches";
    Args args;
    if (const int rc =
            parse_command(cmd, kPatchesHelp, argc, argv, {"-o", "--cell", "--min-points", "--min-inliers", "--max-rms"},
                          {"--normals", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 1 || !args.has("-o"))
        return fail(cmd, kExitUsage, std::string("expected RAW -o ATTRACTORS\n") + kPatchesHelp);
    dffd_patches_options o;
    dffd_patches_options_default(&o);
    double cell = 0.0;
    if (args.has("--cell") && (!parse_double(args.get("--cell"), cell) || !(cell > 0.0) || !std::isfinite(cell)))
        return fail(cmd, kExitUsage, "--cell must be a number > 0");
    if (args.has("--min-points") && (!parse_u32(args.get("--min-points"), o.min_points) || o.min_points < 3))
        return fail(cmd, kExitUsage, "--min-points must be an integer >= 3");
    if (args.has("--min-inliers") &&
        (!parse_double(args.get("--min-inliers"), o.min_inlier_fraction) || !(o.min_inlier_fraction > 0.0) ||
         !(o.min_inlier_fraction <= 1.0)))
        return fail(cmd, kExitUsage, "--min-inliers must be a number in (0, 1]");
    if (args.has("--max-rms") &&
        (!parse_double(args.get("--max-rms"), o.max_rms) || !(o.max_rms > 0.0) || !std::isfinite(o.max_rms)))
        return fail(cmd, kExitUsage, "--max-rms must be a number > 0");
    const std::string raw_path = args.positional[0], out_path = args.get("-o");
    if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;

    dffd_io::Mesh raw;
    if (!dffd_io::read_points(raw_path, raw, err)) return fail(cmd, kExitInput, err);
    if (raw.vertex_count() == 0) return fail(cmd, kExitInput, raw_path + ": no points");
    if (raw.vertex_count() > (1u << 28)) return fail(cmd, kExitCapacity, raw_path + ": more than 2^28 points");
    const uint32_t n = (uint32_t)raw.vertex_count();
    if (cell == 0.0) {  // the default: a fiftieth of the diagonal
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) lo[k] = hi[k] = raw.xyz[k];
        for (size_t i = 0; i < raw.xyz.size(); i += 3)
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::fmin(lo[k], raw.xyz[i + k]);
                hi[k] = std::fmax(hi[k], raw.xyz[i + k]);
            }
        const double d = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                                   (hi[2] - lo[2]) * (hi[2] - lo[2]));
        if (!(d > 0.0) || !std::isfinite(d))
            return fail(cmd, kExitGeometry, raw_path + ": the points have no extent (give --cell)");
        cell = d / 50.0;
    }
    o.cell = cell;
    const dffd_patches_limits l{n, n};
    ArenaMemory mem(dffd_patches_size(&l));
    if (!mem.ok()) return no_memory(cmd, dffd_patches_size(&l));
    dffd_arena& a = mem.arena;
    dffd_patches p;
    dffd_status s = dffd_patches_init(&p, &a, &l);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("init: ") + dffd_status_str(s));
    s = dffd_patches_run(&p, raw.xyz.data(), n, &o);
    if (s == DFFD_ERR_CAPACITY)
        return fail(cmd, kExitCapacity, raw_path + ": --cell " + std::to_string(cell) +
                                            " makes more than 2^21 cells along an axis of the cloud");
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), raw_path + ": " + dffd_status_str(s));
    const dffd_patches_stats& st = p.stats;
    if (p.n_out == 0)
        return fail(cmd, kExitGeometry, raw_path + ": no cell holds a flat piece of surface (" +
                                            std::to_string(st.cells) + " cells, " + std::to_string(st.rejected_few) +
                                            " with fewer than " + std::to_string(o.min_points) +
                                            " points: try a larger --cell)");
    const bool normals = args.has("--normals");
    std::string text = "# dffd patches: " + std::to_string(p.n_out) + " attractors from " + std::to_string(n) +
                       " points, cell " + std::to_string(cell) + (normals ? "; x y z nx ny nz\n" : "\n");
    char buf[160];
    for (uint32_t i = 0; i < p.n_out; ++i) {
        const dffd_patch& q = p.out[i];
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(q.centre[k]) || !std::isfinite(q.normal[k]))
                return fail(cmd, kExitNumeric, raw_path + ": a patch is not finite");
        if (normals)
            std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %.17g %.17g\n", q.centre[0], q.centre[1],
                          q.centre[2], q.normal[0], q.normal[1], q.normal[2]);
        else
            std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", q.centre[0], q.centre[1], q.centre[2]);
        text += buf;
    }
    if (!dffd_io::write_text(out_path, text, err)) return fail(cmd, kExitOutput, err);
    StatsLine line_out(args.has("--json"));
    line_out.printf("patches: points=%u cells=%u kept=%u rejected_few=%u rejected_plane=%u rejected_rms=%u inliers=%u "
                 "cell=%.6g\n",
                 st.points, st.cells, st.kept, st.rejected_few, st.rejected_plane, st.rejected_rms, st.inliers, cell);
    line_out.end();
    return kExitOk;
}

}  // namespace dffd_cli
