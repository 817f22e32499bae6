// dffd synth: a synthetic "scan" of a model with a known truth (the demo's data, and a tool to
// try the fit on): the model moved by a smooth warp that is not a DFFD and by a rigid
// misalignment, sampled on its surface, with noise, outliers and a missing region.
// dffd compare: the RMS and largest vertex-to-vertex distance of two meshes with the same
// vertices (a fitted model against its truth).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/closest.h"
#include "dffd/io/file.h"
#include "dffd/io/mesh.h"
#include "dffd/synth/synth.h"

namespace dffd_cli {

namespace {

const char* kSynthHelp =
    "usage: dffd synth MODEL -o SCAN.xyz --truth TRUTH.obj [--points N] [--noise F]\n"
    "                  [--outliers F] [--missing back|none] [--warp A] [--no-misalign] [--seed S]\n"
    "\n"
    "Makes a synthetic scan of MODEL with a known truth. The truth is MODEL deformed by a smooth\n"
    "warp that no DFFD of a coarse control mesh reproduces (two waves and a bump, amplitude A of\n"
    "the model's bounding-box diagonal L, default 0.03) and moved by a rigid misalignment (8 degrees\n"
    "about a tilted axis, 3% of L, scale 1.04; --no-misalign keeps it in place). SCAN holds N points\n"
    "(default 20000) sampled uniformly on the truth's surface, with Gaussian noise of standard\n"
    "deviation F L per coordinate (default 0.005), the back half removed (+x, the generic head\n"
    "faces -x; --missing none keeps it), then a fraction F of outliers (default 0.2 of the points\n"
    "kept) uniform in the box. TRUTH has MODEL's vertices and faces, moved.\n";

const char* kCompareHelp =
    "usage: dffd compare A B\n"
    "\n"
    "Prints 'compare: vertices=N rms=R max=M rms_relative=r surface_rms=S surface_max=X' for two\n"
    "meshes with the same vertex count: the RMS and largest distance between corresponding\n"
    "vertices (relative: to the bounding-box diagonal of B), and, when B has triangles, the RMS\n"
    "and largest distance from A's vertices to B's surface (which a surface fit can reach even\n"
    "where its vertices slid along the surface).\n";

}  // namespace

int cmd_synth(int argc, char** argv) {
    const char* cmd = "synth";
    Args args;
    std::string err;
    if (!parse_args(argc, argv, 2, {"-o", "--truth", "--points", "--noise", "--outliers", "--missing", "--warp", "--seed"},
                    {"--no-misalign", "--help", "-h"}, args, err))
        return fail(cmd, kExitUsage, err + "\n" + kSynthHelp);
    if (args.has("--help") || args.has("-h")) {
        std::fputs(kSynthHelp, stdout);
        return kExitOk;
    }
    if (args.positional.size() != 1 || !args.has("-o") || !args.has("--truth"))
        return fail(cmd, kExitUsage, std::string("expected MODEL -o SCAN --truth TRUTH\n") + kSynthHelp);
    uint32_t n_points = 20000, seed = 1;
    double noise = 0.005, outliers = 0.2, warp = 0.03;
    if (args.has("--points") && (!parse_u32(args.get("--points"), n_points) || n_points == 0))
        return fail(cmd, kExitUsage, "--points must be a positive integer");
    if (args.has("--seed") && !parse_u32(args.get("--seed"), seed)) return fail(cmd, kExitUsage, "--seed must be an integer");
    if (args.has("--noise") && (!parse_double(args.get("--noise"), noise) || noise < 0))
        return fail(cmd, kExitUsage, "--noise must be a number >= 0");
    if (args.has("--outliers") && (!parse_double(args.get("--outliers"), outliers) || outliers < 0 || outliers > 10))
        return fail(cmd, kExitUsage, "--outliers must be a number in [0, 10]");
    if (args.has("--warp") && (!parse_double(args.get("--warp"), warp) || warp < 0 || warp > 1))
        return fail(cmd, kExitUsage, "--warp must be a number in [0, 1]");
    const std::string missing = args.get("--missing", "back");
    if (missing != "back" && missing != "none") return fail(cmd, kExitUsage, "--missing must be back or none");
    const std::string scan_path = args.get("-o"), truth_path = args.get("--truth");
    if (!dffd_io::can_write_mesh(truth_path))
        return fail(cmd, kExitUsage, truth_path + ": --truth must end in .obj or .ply");
    if (const int rc = check_output(cmd, "-o", scan_path); rc != kExitOk) return rc;
    if (const int rc = check_output(cmd, "--truth", truth_path); rc != kExitOk) return rc;
    if (const int rc = check_distinct(cmd, "-o", scan_path, "--truth", truth_path); rc != kExitOk) return rc;

    dffd_io::Mesh model;
    if (!dffd_io::read_mesh(args.positional[0], model, err)) return fail(cmd, kExitInput, err);
    dffd_synth::SynthOptions so;
    so.points = n_points;
    so.noise = noise;
    so.outliers = outliers;
    so.warp = warp;
    so.missing_back = missing == "back";
    so.misalign = !args.has("--no-misalign");
    so.seed = seed;
    dffd_synth::SynthResult res;
    if (!dffd_synth::synth_scan(model, so, res, err)) return fail(cmd, kExitGeometry, args.positional[0] + ": " + err);
    const std::vector<double>& scan = res.scan;
    const dffd_io::Mesh& truth = res.truth;
    const size_t kept = res.surface, n_out = res.outliers;
    const double L = res.L;
    std::string text = "# dffd synth: " + std::to_string(kept) + " surface points, " + std::to_string(n_out) +
                       " outliers\n";
    char buf[96];
    for (double v : scan)
        if (!std::isfinite(v)) return fail(cmd, kExitNumeric, args.positional[0] + ": a scan point is not finite");
    for (double v : truth.xyz)
        if (!std::isfinite(v)) return fail(cmd, kExitNumeric, args.positional[0] + ": a truth vertex is not finite");
    for (size_t i = 0; i < scan.size(); i += 3) {
        std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", scan[i], scan[i + 1], scan[i + 2]);
        text += buf;
    }
    // The scan and the truth are staged and committed together.
    Outputs outs(cmd);
    if (!dffd_io::write_text(outs.stage(scan_path), text, err)) return outs.fail(err);
    if (!dffd_io::write_mesh(outs.stage(truth_path), truth, err)) return outs.fail(err);
    if (const int rc = outs.commit(); rc != kExitOk) return rc;
    std::fprintf(stderr, "synth: points=%zu surface=%zu outliers=%zu noise=%.4g warp=%.4g L=%.6g\n", kept + n_out,
                 kept, n_out, noise * L, warp * L, L);
    return kExitOk;
}

int cmd_compare(int argc, char** argv) {
    const char* cmd = "compare";
    Args args;
    std::string err;
    if (!parse_args(argc, argv, 2, {}, {"--help", "-h"}, args, err)) return fail(cmd, kExitUsage, err + "\n" + kCompareHelp);
    if (args.has("--help") || args.has("-h")) {
        std::fputs(kCompareHelp, stdout);
        return kExitOk;
    }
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
