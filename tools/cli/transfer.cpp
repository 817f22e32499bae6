// dffd transfer BINDING OTHER [--displacements D] [-o OUT] [--save-binding B]: another mesh (or
// point set) frozen to the control points of a binding, corners included, level by level, so
// that the binding's displacements move it exactly as they moved the binding's model.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/dffd.h"
#include "dffd/io/displacements.h"
#include "dffd/io/file.h"
#include "dffd/io/mesh.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd transfer BINDING OTHER [--displacements D ...] [-o OUT] [--save-binding B]\n"
    "                     [--ply-format ascii|binary] [--ply-precision float|double] [--stats] [--json]\n"
    "\n"
    "Freezes OTHER (a mesh: OBJ/OFF/PLY, or a point set: xyz) to BINDING's control points as\n"
    "they are, the 8 box corners included (no new corners: they stay where BINDING's model and\n"
    "control mesh put them), so that BINDING's displacements move OTHER exactly as they moved\n"
    "BINDING's model: a fit made on a low-resolution model applied to a high-resolution mesh.\n"
    "BINDING may be a fit's merged binding of several levels ('dffd fit --save-binding'): level l\n"
    "is then frozen where levels 1..l-1 moved OTHER, which needs the fit's displacements.\n"
    "Every vertex of OTHER must lie inside the corners' box (else 5, naming the vertex).\n"
    "\n"
    "  --displacements D  the control displacements ('i dx dy dz', as 'dffd deform' reads them;\n"
    "                     several add up); needed with -o and for a binding of several levels\n"
    "  -o OUT             OTHER moved (OBJ or PLY; vertices only for a point set), keeping what\n"
    "                     OTHER has besides its positions when of its format ('dffd fit' -o)\n"
    "  --save-binding B   OTHER's binding (as 'dffd fit --save-binding' writes it): 'dffd deform\n"
    "                     B --displacements D --model OTHER' then gives OUT again\n"
    "  --stats            'transfer: vertices=.. levels=.. controls=.. entries=.. time_s=..'\n"
    "  --json             those figures as one JSON object on standard output\n"
    "  --ply-format, --ply-precision   a PLY OUT's encoding and coordinate type (as 'dffd fit')\n";

}  // namespace

int cmd_transfer(int argc, char** argv) {
    const char* cmd = "transfer";
    Args args;
    if (const int rc = parse_command(cmd, kHelp, argc, argv,
                                     {"-o", "--displacements", "--save-binding", "--ply-format", "--ply-precision"},
                                     {"--stats", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 2 || (!args.has("-o") && !args.has("--save-binding")))
        return fail(cmd, kExitUsage, std::string("expected BINDING OTHER and -o OUT or --save-binding B\n") + kHelp);
    if (args.has("-o") && !args.has("--displacements"))
        return fail(cmd, kExitUsage, "-o needs --displacements (the moves to apply to OTHER)");
    const std::string out_path = args.get("-o"), bind_path = args.get("--save-binding");
    if (args.has("-o") && !dffd_io::can_write_mesh(out_path))
        return fail(cmd, kExitUsage, out_path + ": output must end in .obj or .ply");
    dffd_io::WriteOptions wopt;
    if (!parse_write_options(args, wopt, err)) return fail(cmd, kExitUsage, err);
    if (args.has("-o"))
        if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;
    if (args.has("--save-binding")) {
        if (const int rc = check_output(cmd, "--save-binding", bind_path); rc != kExitOk) return rc;
        if (args.has("-o"))
            if (const int rc = check_distinct(cmd, "-o", out_path, "--save-binding", bind_path); rc != kExitOk)
                return rc;
    }

    LoadedBinding L;
    if (const int rc = load_binding(cmd, args.positional[0], L); rc != kExitOk) return rc;
    const dffd_binding& like = L.b;
    const uint32_t levels = like.n_levels ? like.n_levels : 1;
    std::vector<double> dP(3 * (size_t)like.n_controls, 0.0), one;
    const bool have_disp = args.has("--displacements");
    for (const auto& o : args.options) {
        if (o.first != "--displacements") continue;
        if (!dffd_io::read_displacements(o.second, like.n_controls, one, err)) return fail(cmd, kExitInput, err);
        for (size_t k = 0; k < dP.size(); ++k) dP[k] += one[k];
    }
    if (levels > 1 && !have_disp)
        return fail(cmd, kExitUsage,
                    args.positional[0] + ": a binding of " + std::to_string(levels) +
                        " levels: levels 2.. are frozen where the levels before moved OTHER, which needs "
                        "--displacements (the fit's)");

    const std::string other_path = args.positional[1];
    const dffd_io::MeshFormat* of = dffd_io::mesh_format_for(other_path);
    dffd_io::Mesh other;
    dffd_io::ReadOptions ro;
    ro.keep_source = true;
    const bool points = of && !of->faces;
    if (points ? !dffd_io::read_points(other_path, other, err) : !dffd_io::read_mesh(other_path, other, err, ro))
        return fail(cmd, kExitInput, err);
    if (other.vertex_count() >= (1u << 30)) return fail(cmd, kExitCapacity, other_path + ": too many vertices");
    const uint32_t n = (uint32_t)other.vertex_count(), nt = (uint32_t)other.triangle_count();

    // Each level frozen to its control points as they are (no corners added).
    const double t0 = now_seconds();
    std::vector<std::unique_ptr<ArenaMemory>> mems;
    std::vector<dffd_binding> lb(levels);
    std::vector<double> at = other.xyz, moved(other.xyz.size());
    dffd_freeze_options fo;
    dffd_freeze_options_default(&fo);
    fo.add_corners = 0;
    uint32_t first = 0;
    uint64_t entries = 0;
    for (uint32_t l = 0; l < levels; ++l) {
        const uint32_t m = like.n_levels ? like.level_controls[l] : like.n_controls;
        dffd_binding_limits bl;
        bl.max_vertices = n;
        bl.max_controls = m;
        bl.max_triangles = nt;
        dffd_sibson_limits sl;
        dffd_freeze_sibson_limits(&sl, &bl);
        const uint64_t e = (uint64_t)n * sl.max_neighbors;
        bl.max_entries = e > 0x7fffffff ? 0x7fffffff : (uint32_t)e;
        const size_t bytes = dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN;
        mems.emplace_back(new ArenaMemory(bytes));
        if (!mems.back()->ok()) return no_memory(cmd, bytes);
        dffd_sibson sib;
        dffd_status s = dffd_binding_init(&lb[l], &mems.back()->arena, &bl);
        if (s == DFFD_OK) s = dffd_sibson_init(&sib, &mems.back()->arena, &sl);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("init: ") + dffd_status_str(s));
        dffd_error fe;
        s = dffd_freeze(&lb[l], &sib, at.data(), n, points ? nullptr : other.tri.data(), points ? 0 : nt,
                        like.control_rest + 3 * (size_t)first, m, &fo, &fe);
        const std::string level = levels > 1 ? " (level " + std::to_string(l + 1) + ")" : "";
        if (s == DFFD_ERR_OUTSIDE)
            return fail(cmd, kExitGeometry,
                        other_path + ": vertex " + std::to_string(fe.index) + " is outside the box of " +
                            args.positional[0] + "'s control points" + level +
                            ": OTHER must lie where the binding's model was (freeze the binding with a larger "
                            "--box-scale)");
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), other_path + ": freeze" + level + ": " + describe(fe));
        entries += lb[l].n_entries;
        if (l + 1 < levels || args.has("-o")) {
            // Where this level moves OTHER: the next level's rest (and, after the last, OUT).
            std::vector<double> d(dP.begin() + 3 * (ptrdiff_t)first, dP.begin() + 3 * (ptrdiff_t)(first + m));
            s = dffd_deform(&lb[l], d.data(), moved.data());
            if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("deform: ") + dffd_status_str(s));
            at.swap(moved);
        }
        first += m;
    }
    if (first != like.n_controls)
        return fail(cmd, kExitInput, args.positional[0] + ": its levels' control counts do not add up");

    // OTHER's binding: the levels stacked, with BINDING's corners flag and mesh-control counts.
    Buffer* bmem = nullptr;
    std::unique_ptr<Buffer> bmem_owner;
    dffd_binding stacked{};
    if (args.has("--save-binding")) {
        dffd_binding_limits sl;
        sl.max_vertices = n;
        sl.max_controls = like.n_controls;
        sl.max_entries = entries > 0x7fffffff ? 0x7fffffff : (uint32_t)entries;
        sl.max_triangles = points ? 0 : nt;
        const size_t bytes = dffd_binding_size(&sl) + DFFD_ARENA_ALIGN;
        bmem_owner.reset(bmem = new Buffer(bytes));
        if (!bmem->data) return no_memory(cmd, bytes);
        dffd_arena a;
        dffd_arena_init(&a, bmem->data, bmem->size);
        std::vector<const dffd_binding*> ptrs;
        for (const dffd_binding& b : lb) ptrs.push_back(&b);
        dffd_status s = dffd_binding_init(&stacked, &a, &sl);
        if (s == DFFD_OK) s = dffd_binding_stack(&stacked, ptrs.data(), levels, like.n_levels ? &like : nullptr);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("stacking the levels: ") + dffd_status_str(s));
    }
    const double transfer_s = now_seconds() - t0;

    // ---- outputs, staged and committed together
    Outputs outs(cmd);
    if (args.has("-o")) {
        for (double v : at)
            if (!std::isfinite(v)) return fail(cmd, kExitNumeric, "a moved position is not finite (displacements too large)");
        dffd_io::Mesh out;
        out.xyz = at;
        out.tri = other.tri;
        out.attributes.source = other.attributes.source;
        note_attributes(cmd, other_path, other, out_path);
        if (!dffd_io::write_mesh(outs.stage(out_path), out, wopt, err)) return outs.fail(err);
    }
    if (args.has("--save-binding")) {
        std::vector<unsigned char> bytes(dffd_binding_serialized_size(&stacked));
        size_t written = 0;
        const dffd_status s = dffd_binding_save(&stacked, bytes.data(), bytes.size(), &written);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("save: ") + dffd_status_str(s));
        if (!dffd_io::write_file(outs.stage(bind_path), bytes.data(), written, err)) return outs.fail(err);
    }
    if (const int rc = outs.commit(); rc != kExitOk) return rc;
    if (args.has("--stats") || args.has("--json")) {
        StatsLine line_out(args.has("--json"));
        line_out.printf("transfer: vertices=%u levels=%u controls=%u entries=%llu time_s=%.6f", n, levels, like.n_controls,
                  (unsigned long long)entries, transfer_s);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
