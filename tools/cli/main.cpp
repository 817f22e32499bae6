// dffd command-line tool: dispatches to the subcommands.
#include <cstdio>
#include <cstring>

#include "cli.h"

namespace {

const char* kUsage =
    "usage: dffd <command> [arguments]\n"
    "\n"
    "commands:\n"
    "  delaunay POINTS [-o TETS] [--stats]   3D Delaunay triangulation of a point set\n"
    "  controls MODEL -n N -o CONTROL        control mesh of about N vertices (edge collapse)\n"
    "  sibson CONTROLS QUERIES [--stats]     3D Sibson coordinates of query points\n"
    "  freeze MODEL CONTROL -o BINDING       DFFD freeze: Sibson rows of the model's vertices\n"
    "  deform BINDING --displacements F -o OUT   move control points, write the deformed model\n"
    "  align MODEL (--points C | --landmarks3d F | --landmarks2d F --cameras F | --pp-model A.pp\n"
    "        --pp-target B.pp) -o OUT        initial similarity of the model to the data\n"
    "  fit MODEL CONTROL POINTS -o OUT       fit the model to 3D points (and 2D observations)\n"
    "  patches RAW -o ATTRACTORS [--cell S]  a raw stereo cloud to attractors (robust plane per cell)\n"
    "  synth MODEL -o SCAN --truth TRUTH     a synthetic noisy, incomplete scan with a known truth\n"
    "  compare A B                           RMS and largest distance of corresponding vertices\n"
    "  render MESH -o OUT.png [--view V]     a shaded picture (z-buffer, headlight), data points on it\n"
    "  texture MODEL --images L --cameras F -o OUT.ply   per-vertex colours from calibrated images\n"
    "  animate BINDING --displacements-dir D -o OUTDIR   one deformed mesh per displacement file\n"
    "\n"
    "Run 'dffd <command> --help' for a command's options. Exit codes: 0 ok, 2 usage,\n"
    "3 bad input, 4 capacity, 5 degenerate geometry, 6 numeric failure, 7 output not written.\n";

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
        !std::strcmp(argv[1], "help")) {
        std::fputs(kUsage, argc < 2 ? stderr : stdout);
        return argc < 2 ? dffd_cli::kExitUsage : 0;
    }
    const char* cmd = argv[1];
    if (!std::strcmp(cmd, "delaunay")) return dffd_cli::cmd_delaunay(argc, argv);
    if (!std::strcmp(cmd, "controls")) return dffd_cli::cmd_controls(argc, argv);
    if (!std::strcmp(cmd, "sibson")) return dffd_cli::cmd_sibson(argc, argv);
    if (!std::strcmp(cmd, "freeze")) return dffd_cli::cmd_freeze(argc, argv);
    if (!std::strcmp(cmd, "deform")) return dffd_cli::cmd_deform(argc, argv);
    if (!std::strcmp(cmd, "synth")) return dffd_cli::cmd_synth(argc, argv);
    if (!std::strcmp(cmd, "fit")) return dffd_cli::cmd_fit(argc, argv);
    if (!std::strcmp(cmd, "compare")) return dffd_cli::cmd_compare(argc, argv);
    if (!std::strcmp(cmd, "align")) return dffd_cli::cmd_align(argc, argv);
    if (!std::strcmp(cmd, "patches")) return dffd_cli::cmd_patches(argc, argv);
    if (!std::strcmp(cmd, "render")) return dffd_cli::cmd_render(argc, argv);
    if (!std::strcmp(cmd, "texture")) return dffd_cli::cmd_texture(argc, argv);
    if (!std::strcmp(cmd, "animate")) return dffd_cli::cmd_animate(argc, argv);
    std::fprintf(stderr, "dffd: unknown command '%s'\n%s", cmd, kUsage);
    return dffd_cli::kExitUsage;
}
