// dffd synth: a synthetic "scan" of a model with a known truth (the demo's data, and a tool to
// try the fit on): the model moved by a smooth warp that is not a DFFD and by a rigid
// misalignment, sampled on its surface, with noise, outliers and a missing region.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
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

}  // namespace

int cmd_synth(int argc, char** argv) {
    const char* cmd = "synth";
    Args args;
    if (const int rc =
            parse_command(cmd, kSynthHelp, argc, argv,
                          {"-o", "--truth", "--points", "--noise", "--outliers", "--missing", "--warp", "--seed"},
                          {"--no-misalign", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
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
    StatsLine line_out(args.has("--json"));
    line_out.printf("synth: points=%zu surface=%zu outliers=%zu noise=%.4g warp=%.4g L=%.6g\n", kept + n_out,
                 kept, n_out, noise * L, warp * L, L);
    line_out.end();
    return kExitOk;
}

}  // namespace dffd_cli
