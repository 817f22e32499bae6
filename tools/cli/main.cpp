// dffd command-line tool: the table of commands, and the dispatch to them.
#include <cstdio>
#include <cstring>

#include "cli.h"
#include "dffd/version.h"

namespace {

using dffd_cli::kExitUsage;

// A new command: its file in tools/cli (defining dffd_cli::cmd_<name>, declared in cli.h) and
// one line here, in the order of the usage text.
struct Command {
    const char* name;
    int (*run)(int argc, char** argv);
    const char* usage;  // its lines in the usage text
};

const Command kCommands[] = {
    {"delaunay", dffd_cli::cmd_delaunay,
     "  delaunay POINTS [-o TETS] [--stats]   3D Delaunay triangulation of a point set\n"},
    {"controls", dffd_cli::cmd_controls,
     "  controls MODEL -n N -o CONTROL        control mesh of about N vertices (edge collapse)\n"},
    {"sibson", dffd_cli::cmd_sibson, "  sibson CONTROLS QUERIES [--stats]     3D Sibson coordinates of query points\n"},
    {"freeze", dffd_cli::cmd_freeze,
     "  freeze MODEL CONTROL -o BINDING       DFFD freeze: Sibson rows of the model's vertices\n"},
    {"deform", dffd_cli::cmd_deform,
     "  deform BINDING --displacements F -o OUT   move control points, write the deformed model\n"},
    {"align", dffd_cli::cmd_align,
     "  align MODEL (--points C | --landmarks3d F | --landmarks2d F --cameras F | --pp-model A.pp\n"
     "        --pp-target B.pp) -o OUT        initial similarity of the model to the data\n"},
    {"fit", dffd_cli::cmd_fit,
     "  fit MODEL CONTROL POINTS -o OUT       fit the model to 3D points (and 2D observations)\n"},
    {"patches", dffd_cli::cmd_patches,
     "  patches RAW -o ATTRACTORS [--cell S]  a raw stereo cloud to attractors (robust plane per cell)\n"},
    {"synth", dffd_cli::cmd_synth,
     "  synth MODEL -o SCAN --truth TRUTH     a synthetic noisy, incomplete scan with a known truth\n"},
    {"compare", dffd_cli::cmd_compare,
     "  compare A B                           RMS and largest distance of corresponding vertices\n"},
    {"render", dffd_cli::cmd_render,
     "  render MESH -o OUT.png [--view V]     a shaded picture (z-buffer, headlight), data points on it\n"},
    {"texture", dffd_cli::cmd_texture,
     "  texture MODEL --images L --cameras F -o OUT.ply   per-vertex colours from calibrated images\n"},
    {"transfer", dffd_cli::cmd_transfer,
     "  transfer BINDING OTHER --displacements D -o OUT   a fit applied to another mesh (same corners)\n"},
    {"animate", dffd_cli::cmd_animate,
     "  animate BINDING --displacements-dir D -o OUTDIR   one deformed mesh per displacement file\n"},
};

void print_usage(FILE* to) {
    std::fputs("usage: dffd <command> [arguments]\n\ncommands:\n", to);
    for (const Command& c : kCommands) std::fputs(c.usage, to);
    std::fputs(
        "\n"
        "Run 'dffd <command> --help' for a command's options, 'dffd --version' for the version.\n"
        "Exit codes: 0 ok, 2 usage, 3 bad input, 4 capacity, 5 degenerate geometry, 6 numeric\n"
        "failure, 7 output not written.\n",
        to);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
        print_usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? kExitUsage : 0;
    }
    if (!std::strcmp(argv[1], "--version")) {
        std::printf("dffd %s\n", DFFD_VERSION_STRING);
        return 0;
    }
    for (const Command& c : kCommands)
        if (!std::strcmp(argv[1], c.name)) return c.run(argc, argv);
    std::fprintf(stderr, "dffd: unknown command '%s'\n", argv[1]);
    print_usage(stderr);
    return kExitUsage;
}
