// dffd freeze MODEL CONTROL -o BINDING: the Sibson coordinates of a model's vertices in its
// control points, saved as a binding.
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/dffd.h"
#include "dffd/io/file.h"
#include "dffd/io/mesh.h"

namespace dffd_cli {

namespace {

const char* kFreezeHelp =
    "usage: dffd freeze MODEL CONTROL -o BINDING [--box-scale S] [--no-corners] [--stats]\n"
    "\n"
    "Freezes the control points to the model: the control points are the vertices of CONTROL\n"
    "(a mesh or an xyz file) followed by the 8 corners of the bounding box of model and controls,\n"
    "scaled by S (default 1.1) about its centre; every vertex of MODEL (OBJ/OFF/PLY) gets its\n"
    "Sibson coordinates. BINDING (written atomically) holds them with the rest positions and the\n"
    "model's triangles, in dffd's versioned, checksummed binding format (see the README).\n"
    "\n"
    "  --box-scale S   enlargement of the corners' box (> 1)\n"
    "  --no-corners    use the control points alone: every model vertex must then be strictly\n"
    "                  inside their convex hull\n"
    "  --stats         print 'freeze: vertices=N controls=M entries=E freeze_s=S ...' on stderr\n";

}  // namespace

int cmd_freeze(int argc, char** argv) {
    const char* cmd = "freeze";
    Args args;
    if (const int rc =
            parse_command(cmd, kFreezeHelp, argc, argv, {"-o", "--box-scale"}, {"--stats", "--no-corners", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 2 || !args.has("-o"))
        return fail(cmd, kExitUsage, std::string("expected MODEL CONTROL -o BINDING\n") + kFreezeHelp);
    dffd_freeze_options opt;
    dffd_freeze_options_default(&opt);
    if (args.has("--box-scale") && (!parse_double(args.get("--box-scale"), opt.box_scale) || !(opt.box_scale > 1.0)))
        return fail(cmd, kExitUsage, "--box-scale must be a number > 1");
    opt.add_corners = args.has("--no-corners") ? 0 : 1;
    if (const int rc = check_output(cmd, "-o", args.get("-o")); rc != kExitOk) return rc;

    dffd_io::Mesh model, control;
    if (!dffd_io::read_mesh(args.positional[0], model, err)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_points(args.positional[1], control, err)) return fail(cmd, kExitInput, err);
    if (model.vertex_count() >= (1u << 30) || control.vertex_count() + 8 >= (1u << 30))
        return fail(cmd, kExitCapacity, "too many vertices");
    const uint32_t n = (uint32_t)model.vertex_count(), m = (uint32_t)control.vertex_count();
    const uint32_t nt = (uint32_t)model.triangle_count();
    if (!opt.add_corners && m < 4)
        return fail(cmd, kExitGeometry,
                    args.positional[1] + ": " + std::to_string(m) + " control point" + (m == 1 ? "" : "s") +
                        ": without the corners at least 4, spanning a volume, are needed");

    dffd_binding_limits bl;
    bl.max_vertices = n;
    bl.max_controls = m + (opt.add_corners ? 8 : 0);
    bl.max_triangles = nt;
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    const uint64_t entries = (uint64_t)n * sl.max_neighbors;
    bl.max_entries = entries > 0x7fffffff ? 0x7fffffff : (uint32_t)entries;
    const size_t bytes = dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN;
    ArenaMemory mem(bytes);
    if (!mem.ok()) return no_memory(cmd, bytes);
    dffd_arena& a = mem.arena;
    dffd_binding b;
    dffd_sibson sib;
    dffd_status s = dffd_binding_init(&b, &a, &bl);
    if (s == DFFD_OK) s = dffd_sibson_init(&sib, &a, &sl);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("init: ") + dffd_status_str(s));
    dffd_error e;
    const double t0 = now_seconds();
    s = dffd_freeze(&b, &sib, model.xyz.data(), n, model.tri.data(), nt, control.xyz.data(), m, &opt, &e);
    const double freeze_s = now_seconds() - t0;
    if (s == DFFD_ERR_OUTSIDE)
        return fail(cmd, kExitGeometry, args.positional[0] + ": vertex " + std::to_string(e.index) +
                                             " is outside the control points' convex hull (drop --no-corners)");
    if (s == DFFD_ERR_DEGENERATE && opt.add_corners)  // the corners' box is a point
        return fail(cmd, kExitGeometry, args.positional[0] + " and " + args.positional[1] +
                                             ": every vertex and control point is at the same place");
    if (s == DFFD_ERR_DEGENERATE)
        return fail(cmd, kExitGeometry, args.positional[1] + ": the control points span no volume (all coplanar, "
                                                             "collinear or identical)");
    if (s == DFFD_ERR_NUMERIC)
        return fail(cmd, kExitNumeric, args.positional[0] + ": the Sibson coordinates are not finite (coordinates "
                                                            "too large or too small in magnitude?)");
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), args.positional[0] + ": freeze: " + describe(e));
    if (sib.dt.n_duplicates)
        std::fprintf(stderr, "dffd freeze: %u duplicate control points get no weight\n", sib.dt.n_duplicates);

    std::vector<unsigned char> out(dffd_binding_serialized_size(&b));
    size_t written = 0;
    s = dffd_binding_save(&b, out.data(), out.size(), &written);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("save: ") + dffd_status_str(s));
    if (!dffd_io::write_file(args.get("-o"), out.data(), written, err)) return fail(cmd, kExitOutput, err);
    if (args.has("--stats") || args.has("--json")) {
        StatsLine line_out(args.has("--json"));
        uint32_t maxn = 0;
        for (uint32_t k = 0; k < n; ++k) {
            const uint32_t c = b.row_start[k + 1] - b.row_start[k];
            if (c > maxn) maxn = c;
        }
        line_out.printf(
                     "freeze: vertices=%u controls=%u entries=%u freeze_s=%.6f mean_neighbors=%.2f "
                     "max_neighbors=%u tets=%u binding_bytes=%zu bytes_per_neighbor=%.2f arena_bytes=%zu\n",
                     n, b.n_controls, b.n_entries, freeze_s, (double)b.n_entries / n, maxn,
                     sib.dt.n_finite_tets, written, (double)written / b.n_entries, a.high_water);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
