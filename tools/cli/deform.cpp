// dffd deform BINDING --displacements FILE -o OUT: the model of a binding with its control points
// moved.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/dffd.h"
#include "dffd/io/displacements.h"
#include "dffd/io/mesh.h"

namespace dffd_cli {

namespace {

const char* kDeformHelp =
    "usage: dffd deform BINDING --displacements FILE [--displacements FILE2 ...] -o OUT\n"
    "                   [--model MODEL] [--ply-format ascii|binary] [--ply-precision float|double]\n"
    "\n"
    "Moves the control points of BINDING by the displacements in FILE and writes the deformed\n"
    "model (OBJ or PLY by the extension of OUT). FILE has one line 'i dx dy dz' per moved control\n"
    "point (i: 0-based control index; the corners, when present, follow the control mesh's\n"
    "vertices); '#' starts a comment; control points not listed stay in place. Several\n"
    "--displacements add up: e.g. a fit's ('dffd fit --displacements') and an edit of a few\n"
    "control points, on the binding the fit saved ('dffd fit --save-binding').\n"
    "\n"
    "  --model MODEL  the mesh the binding was frozen from: OUT keeps everything MODEL has but\n"
    "                 its positions (OBJ vt/vn and the faces' corner indices, mtllib/usemtl,\n"
    "                 g/o/s, comments; every PLY property and element), with the normals (OBJ\n"
    "                 vn, PLY nx ny nz) recomputed; OUT must then be of MODEL's format to keep\n"
    "                 them. MODEL must have the binding's vertices (count) and triangles\n";

}  // namespace

int cmd_deform(int argc, char** argv) {
    const char* cmd = "deform";
    Args args;
    if (const int rc = parse_command(cmd, kDeformHelp, argc, argv, {"-o", "--displacements", "--model", "--ply-format", "--ply-precision"}, {}, args); rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 1 || !args.has("-o") || !args.has("--displacements"))
        return fail(cmd, kExitUsage, std::string("expected BINDING --displacements FILE -o OUT\n") + kDeformHelp);
    if (!dffd_io::can_write_mesh(args.get("-o")))
        return fail(cmd, kExitUsage, args.get("-o") + ": output must end in .obj or .ply");
    dffd_io::WriteOptions wopt;
    if (!parse_write_options(args, wopt, err)) return fail(cmd, kExitUsage, err);
    if (const int rc = check_output(cmd, "-o", args.get("-o")); rc != kExitOk) return rc;
    LoadedBinding L;
    int rc = load_binding(cmd, args.positional[0], L);
    if (rc != kExitOk) return rc;
    const dffd_binding& b = L.b;

    // Several files add up (a fit's displacements plus an edit).
    std::vector<double> dP(3 * (size_t)b.n_controls, 0.0), one;
    for (const auto& o : args.options) {
        if (o.first != "--displacements") continue;
        if (!dffd_io::read_displacements(o.second, b.n_controls, one, err)) return fail(cmd, kExitInput, err);
        for (size_t k = 0; k < dP.size(); ++k) dP[k] += one[k];
    }

    dffd_io::Mesh model;
    if (args.has("--model")) {
        dffd_io::ReadOptions ro;
        ro.keep_source = true;
        if (!dffd_io::read_mesh(args.get("--model"), model, err, ro)) return fail(cmd, kExitInput, err);
        if (model.vertex_count() != b.n_vertices || model.triangle_count() != b.n_triangles ||
            !std::equal(model.tri.begin(), model.tri.end(), b.triangles))
            return fail(cmd, kExitInput,
                        args.get("--model") + ": not the binding's model (" + std::to_string(model.vertex_count()) +
                            " vertices and " + std::to_string(model.triangle_count()) + " triangles; the binding has " +
                            std::to_string(b.n_vertices) + " and " + std::to_string(b.n_triangles) +
                            ", or other triangles)");
        note_attributes(cmd, args.get("--model"), model, args.get("-o"));
    }

    dffd_io::Mesh out;
    out.attributes.source = model.attributes.source;
    out.xyz.resize(3 * (size_t)b.n_vertices);
    const dffd_status s = dffd_deform(&b, dP.data(), out.xyz.data());
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), dffd_status_str(s));
    for (double v : out.xyz)
        if (!std::isfinite(v)) return fail(cmd, kExitNumeric, "deformed position is not finite (displacements too large)");
    out.tri.assign(b.triangles, b.triangles + 3 * (size_t)b.n_triangles);
    if (!dffd_io::write_mesh(args.get("-o"), out, wopt, err)) return fail(cmd, kExitOutput, err);
    return kExitOk;
}

}  // namespace dffd_cli
