// dffd controls MODEL -n N -o CONTROL [--stats]: the control mesh, by quadric edge collapse.
#include <cstdio>
#include <string>

#include "cli.h"
#include "dffd/io/mesh.h"
#include "dffd/simplify.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd controls MODEL -n N -o CONTROL [--min-angle DEG] [--stats]\n"
    "\n"
    "Simplifies the triangle mesh MODEL (OBJ, OFF or PLY; a 2-manifold, possibly with\n"
    "boundary) to about N vertices by quadric-error edge collapse (Garland & Heckbert 1997) and\n"
    "writes the result, the control mesh, to CONTROL (OBJ or PLY by extension, atomically).\n"
    "Open boundaries and the topology (genus, holes) are kept; no collapse flips a triangle or\n"
    "makes one with an angle below the bound. If no legal collapse is left before N, the mesh\n"
    "is written with more vertices and a note says so.\n"
    "\n"
    "  -n N             target vertex count, 4 .. (vertices of MODEL - 1)\n"
    "  -o CONTROL       output mesh (.obj or .ply)\n"
    "  --min-angle DEG  smallest triangle angle a collapse may create (0..50, default 15)\n"
    "  --stats          print 'controls: vertices_in=.. faces_in=.. vertices_out=.. ...' on stderr\n";

}  // namespace

int cmd_controls(int argc, char** argv) {
    const char* cmd = "controls";
    Args args;
    if (const int rc = parse_command(cmd, kHelp, argc, argv, {"-n", "-o", "--min-angle"}, {"--stats", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 1)
        return fail(cmd, kExitUsage, std::string("expected one MODEL file\n") + kHelp);
    if (!args.has("-n")) return fail(cmd, kExitUsage, std::string("missing -n N\n") + kHelp);
    if (!args.has("-o")) return fail(cmd, kExitUsage, std::string("missing -o CONTROL\n") + kHelp);
    const std::string in_path = args.positional[0], out_path = args.get("-o");
    uint32_t target = 0;
    if (!parse_u32(args.get("-n"), target))
        return fail(cmd, kExitUsage, "-n: '" + args.get("-n") + "' is not a vertex count");
    if (target < 4) return fail(cmd, kExitUsage, "-n: " + args.get("-n") + " is below 4");
    dffd_simplify_options opt;
    dffd_simplify_options_default(&opt);
    opt.target_vertices = target;
    if (args.has("--min-angle")) {
        double deg = 0;
        if (!parse_double(args.get("--min-angle"), deg) || deg < 0 || deg > 50)
            return fail(cmd, kExitUsage, "--min-angle: '" + args.get("--min-angle") + "' is not in 0..50");
        opt.min_angle_deg = deg;
    }
    if (!dffd_io::can_write_mesh(out_path))
        return fail(cmd, kExitUsage, out_path + ": output must end in .obj or .ply");
    if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;

    dffd_io::Mesh model;
    if (!dffd_io::read_mesh(in_path, model, err)) return fail(cmd, kExitInput, err);
    if (model.vertex_count() > 0x7ffffffe || model.triangle_count() > 0x2aaaaaa0)
        return fail(cmd, kExitCapacity, in_path + ": mesh too large");
    const uint32_t nv = (uint32_t)model.vertex_count(), nt = (uint32_t)model.triangle_count();

    const double t0 = now_seconds();
    dffd_simplify_limits limits = {nv, nt};
    const size_t bytes = dffd_simplify_size(&limits);
    ArenaMemory mem(bytes);
    if (!mem.ok()) return no_memory(cmd, bytes);
    dffd_simplify s;
    dffd_error e;
    dffd_status st = dffd_simplify_init(&s, &mem.arena, &limits);
    if (st != DFFD_OK) return fail(cmd, exit_code_for(st), std::string("init: ") + dffd_status_str(st));
    st = dffd_simplify_run(&s, model.xyz.data(), nv, model.tri.data(), nt, &opt, &e);
    const double elapsed = now_seconds() - t0;
    if (st != DFFD_OK) {
        // The target out of range (the one refusal naming a count): with fewer than 5 vertices no
        // N is in range, so the model, not the option, is the problem.
        const bool out_of_range = e.item == DFFD_ITEM_VALUE && e.item2 == DFFD_ITEM_COUNT;
        const std::string used = std::to_string(e.index2);
        if (out_of_range && e.index2 < 5)
            return fail(cmd, kExitInput,
                        in_path + ": only " + used +
                            " vertices in its triangles, too few to simplify (a control mesh needs at least 4, and "
                            "fewer than the model)");
        if (out_of_range)
            return fail(cmd, kExitUsage,
                        "-n " + std::to_string(target) + ": " + in_path + " has " + used +
                            " vertices, so N must be in 4.." + std::to_string(e.index2 - 1));
        return fail(cmd, exit_code_for(st), in_path + ": " + dffd_status_str(st) + ": " + describe(e));
    }

    dffd_io::Mesh out;
    out.xyz.assign(s.out_xyz, s.out_xyz + 3 * (size_t)s.n_out_vertices);
    out.tri.assign(s.out_tri, s.out_tri + 3 * (size_t)s.n_out_triangles);
    if (!dffd_io::write_mesh(out_path, out, err)) return fail(cmd, kExitOutput, err);
    const dffd_simplify_report& r = s.report;
    if (r.outcome == DFFD_SIMPLIFY_STUCK)
        std::fprintf(stderr, "dffd controls: %s: stopped at %u vertices, not %u: no legal collapse left\n",
                     in_path.c_str(), r.vertices_out, target);
    if (args.has("--stats") || args.has("--json")) {
        StatsLine line_out(args.has("--json"));
        line_out.printf("controls: vertices_in=%u faces_in=%u vertices_out=%u faces_out=%u time_s=%.6f "
                     "min_angle_deg=%.3f max_error=%.6g mean_error=%.6g min_angle_in_deg=%.3f "
                     "boundary_vertices=%u collapses=%u outcome=%s arena_bytes=%zu\n",
                     r.vertices_in, r.triangles_in, r.vertices_out, r.triangles_out, elapsed,
                     r.min_angle_out_deg, r.max_error, r.mean_error, r.min_angle_in_deg,
                     r.boundary_vertices_out, r.collapses,
                     r.outcome == DFFD_SIMPLIFY_STUCK ? "stuck" : "target", bytes);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
