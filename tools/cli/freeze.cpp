// dffd freeze MODEL CONTROL -o BINDING, dffd deform BINDING --displacements FILE -o OUT and dffd
// animate BINDING --displacements-dir DIR -o OUTDIR.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli.h"
#include "dffd/dffd.h"
#include "dffd/platform.h"
#include "dffd/io/displacements.h"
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

const char* kDeformHelp =
    "usage: dffd deform BINDING --displacements FILE [--displacements FILE2 ...] -o OUT\n"
    "\n"
    "Moves the control points of BINDING by the displacements in FILE and writes the deformed\n"
    "model (OBJ or PLY by the extension of OUT). FILE has one line 'i dx dy dz' per moved control\n"
    "point (i: 0-based control index; the corners, when present, follow the control mesh's\n"
    "vertices); '#' starts a comment; control points not listed stay in place. Several\n"
    "--displacements add up: e.g. a fit's ('dffd fit --displacements') and an edit of a few\n"
    "control points, on the binding the fit saved ('dffd fit --save-binding').\n";

struct Loaded {
    Buffer* mem = nullptr;
    dffd_binding b{};
    ~Loaded() { delete mem; }
};

// Reads a binding file into `out`; on failure returns an exit code with the message printed.
int load_binding(const char* cmd, const std::string& path, Loaded& out) {
    dffd_io::FileBytes file;
    std::string err;
    if (!dffd_io::read_file(path, file, err)) return fail(cmd, kExitInput, err);
    const unsigned char* data = file.bytes();
    const size_t size = file.size();
    dffd_binding_limits need;
    const char* why = nullptr;
    dffd_status s = dffd_binding_peek(data, size, &need, &why);
    if (s != DFFD_OK) return fail(cmd, kExitInput, path + ": corrupt binding: " + (why ? why : "bad header"));
    if (need.max_entries == 0) need.max_entries = 1;
    // The header's counts agree with the file's size; they may still be ones no binding has
    // (fewer than 4 control points, ...): no size for them.
    const size_t bytes = dffd_binding_size(&need);
    if (bytes == 0) return fail(cmd, kExitInput, path + ": corrupt binding: inconsistent counts in the header");
    out.mem = new Buffer(bytes);
    if (!out.mem->data)
        return fail(cmd, kExitCapacity, path + ": cannot allocate " + std::to_string(bytes) + " bytes for the binding");
    dffd_arena a;
    dffd_arena_init(&a, out.mem->data, out.mem->size);
    why = nullptr;
    s = dffd_binding_init(&out.b, &a, &need);
    if (s == DFFD_OK) s = dffd_binding_load(&out.b, data, size, &why);
    if (s != DFFD_OK)
        return fail(cmd, exit_code_for(s), path + ": corrupt binding: " + (why ? why : dffd_status_str(s)));
    return kExitOk;
}

}  // namespace

int cmd_freeze(int argc, char** argv) {
    const char* cmd = "freeze";
    Args args;
    std::string err;
    if (!parse_args(argc, argv, 2, {"-o", "--box-scale"}, {"--stats", "--no-corners", "--help", "-h"}, args, err))
        return fail(cmd, kExitUsage, err + "\n" + kFreezeHelp);
    if (args.has("--help") || args.has("-h")) {
        std::fputs(kFreezeHelp, stdout);
        return kExitOk;
    }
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
    dffd_sibson_limits sl = dffd_freeze_sibson_limits(&bl);
    const uint64_t entries = (uint64_t)n * sl.max_neighbors;
    bl.max_entries = entries > 0x7fffffff ? 0x7fffffff : (uint32_t)entries;
    const size_t bytes = dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN;
    Buffer mem(bytes);
    if (!mem.data) return fail(cmd, kExitCapacity, "cannot allocate " + std::to_string(bytes) + " bytes");
    dffd_arena a;
    dffd_arena_init(&a, mem.data, mem.size);
    dffd_binding b;
    dffd_sibson sib;
    dffd_status s = dffd_binding_init(&b, &a, &bl);
    if (s == DFFD_OK) s = dffd_sibson_init(&sib, &a, &sl);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("init: ") + dffd_status_str(s));
    uint32_t bad = 0;
    const double t0 = now_seconds();
    s = dffd_freeze(&b, &sib, model.xyz.data(), n, model.tri.data(), nt, control.xyz.data(), m, &opt, &bad);
    const double freeze_s = now_seconds() - t0;
    if (s == DFFD_ERR_OUTSIDE)
        return fail(cmd, kExitGeometry, args.positional[0] + ": vertex " + std::to_string(bad) +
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
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("freeze: ") + dffd_status_str(s));
    if (sib.dt.n_duplicates)
        std::fprintf(stderr, "dffd freeze: %u duplicate control points get no weight\n", sib.dt.n_duplicates);

    std::vector<unsigned char> out(dffd_binding_serialized_size(&b));
    size_t written = 0;
    s = dffd_binding_save(&b, out.data(), out.size(), &written);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("save: ") + dffd_status_str(s));
    if (!dffd_io::write_file(args.get("-o"), out.data(), written, err)) return fail(cmd, kExitOutput, err);
    if (args.has("--stats")) {
        uint32_t maxn = 0;
        for (uint32_t k = 0; k < n; ++k) {
            const uint32_t c = b.row_start[k + 1] - b.row_start[k];
            if (c > maxn) maxn = c;
        }
        std::fprintf(stderr,
                     "freeze: vertices=%u controls=%u entries=%u freeze_s=%.6f mean_neighbors=%.2f "
                     "max_neighbors=%u tets=%u binding_bytes=%zu bytes_per_neighbor=%.2f arena_bytes=%zu\n",
                     n, b.n_controls, b.n_entries, freeze_s, (double)b.n_entries / n, maxn,
                     sib.dt.n_finite_tets, written, (double)written / b.n_entries, a.high_water);
    }
    return kExitOk;
}

int cmd_deform(int argc, char** argv) {
    const char* cmd = "deform";
    Args args;
    std::string err;
    if (!parse_args(argc, argv, 2, {"-o", "--displacements"}, {"--help", "-h"}, args, err))
        return fail(cmd, kExitUsage, err + "\n" + kDeformHelp);
    if (args.has("--help") || args.has("-h")) {
        std::fputs(kDeformHelp, stdout);
        return kExitOk;
    }
    if (args.positional.size() != 1 || !args.has("-o") || !args.has("--displacements"))
        return fail(cmd, kExitUsage, std::string("expected BINDING --displacements FILE -o OUT\n") + kDeformHelp);
    if (!dffd_io::can_write_mesh(args.get("-o")))
        return fail(cmd, kExitUsage, args.get("-o") + ": output must end in .obj or .ply");
    if (const int rc = check_output(cmd, "-o", args.get("-o")); rc != kExitOk) return rc;
    Loaded L;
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

    dffd_io::Mesh out;
    out.xyz.resize(3 * (size_t)b.n_vertices);
    const dffd_status s = dffd_deform(&b, dP.data(), out.xyz.data());
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), dffd_status_str(s));
    for (double v : out.xyz)
        if (!std::isfinite(v)) return fail(cmd, kExitNumeric, "deformed position is not finite (displacements too large)");
    out.tri.assign(b.triangles, b.triangles + 3 * (size_t)b.n_triangles);
    if (!dffd_io::write_mesh(args.get("-o"), out, err)) return fail(cmd, kExitOutput, err);
    return kExitOk;
}

namespace {

const char* kAnimateHelp =
    "usage: dffd animate BINDING --displacements-dir DIR -o OUTDIR [--base FILE] [--verbose]\n"
    "\n"
    "One deformed model per displacement file in DIR: every regular file whose name does not\n"
    "start with '.', in the byte order of the names, each in the format of 'dffd deform\n"
    "--displacements'. OUTDIR/<name>.obj (<name>: the file's name without its extension) is\n"
    "written atomically for each; OUTDIR is created when missing (its parent must exist).\n"
    "\n"
    "  --base FILE   displacements added to every frame, e.g. a fit's ('dffd fit\n"
    "                --displacements'): the frames then move the fitted model\n"
    "  --verbose     one line per frame (a run that passes 1 s reports every second anyway)\n"
    "\n"
    "A bad displacement file is named with its problem and skipped: nothing is written for it\n"
    "(an OUTDIR/<name>.obj from an earlier run stays as it was). The other frames are written,\n"
    "and the run then exits with the first bad file's code (3: bad input). A failed write stops\n"
    "the run at once (7).\n";

std::string join_path(const std::string& dir, const std::string& name) {
    return dir.empty() || dir.back() == '/' ? dir + name : dir + "/" + name;
}

}  // namespace

int cmd_animate(int argc, char** argv) {
    const char* cmd = "animate";
    Args args;
    std::string err;
    if (!parse_args(argc, argv, 2, {"-o", "--displacements-dir", "--base"}, {"--verbose", "--help", "-h"}, args, err))
        return fail(cmd, kExitUsage, err + "\n" + kAnimateHelp);
    if (args.has("--help") || args.has("-h")) {
        std::fputs(kAnimateHelp, stdout);
        return kExitOk;
    }
    if (args.positional.size() != 1 || !args.has("-o") || !args.has("--displacements-dir"))
        return fail(cmd, kExitUsage,
                    std::string("expected BINDING --displacements-dir DIR -o OUTDIR\n") + kAnimateHelp);
    namespace fs = std::filesystem;
    const std::string dir = args.get("--displacements-dir"), out_dir = args.get("-o");
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        return fail(cmd, kExitInput, dir + ": " + (fs::exists(dir, ec) ? "not a directory" : "no such directory"));
    // The frames: regular files (symbolic links followed), hidden ones left out, sorted by name.
    std::vector<std::string> names;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        std::error_code ec2;
        if (name.empty() || name[0] == '.' || !fs::is_regular_file(it->path(), ec2)) continue;
        names.push_back(name);
    }
    if (ec) return fail(cmd, kExitInput, dir + ": cannot read the directory: " + ec.message());
    if (names.empty()) return fail(cmd, kExitInput, dir + ": no displacement files in the directory");
    std::sort(names.begin(), names.end());
    std::vector<std::string> stems(names.size());
    for (size_t i = 0; i < names.size(); ++i) {
        const size_t dot = names[i].find_last_of('.');
        stems[i] = dot == std::string::npos || dot == 0 ? names[i] : names[i].substr(0, dot);
    }
    {
        // Two files with one stem would write one output: refuse before anything is written.
        std::vector<size_t> order(names.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::sort(order.begin(), order.end(),
                  [&](size_t a, size_t b) { return stems[a] < stems[b] || (stems[a] == stems[b] && a < b); });
        for (size_t k = 1; k < order.size(); ++k)
            if (stems[order[k]] == stems[order[k - 1]])
                return fail(cmd, kExitInput,
                            join_path(dir, names[order[k - 1]]) + " and " + names[order[k]] +
                                " would both be written to " + join_path(out_dir, stems[order[k]] + ".obj") +
                                " (rename one)");
    }
    if (fs::exists(out_dir, ec)) {
        if (!fs::is_directory(out_dir, ec))
            return fail(cmd, kExitOutput, out_dir + ": cannot write the frames: not a directory");
        if (fs::equivalent(out_dir, dir, ec))
            return fail(cmd, kExitUsage, "-o and --displacements-dir name the same directory, " + dir);
    }

    Loaded L;
    int rc = load_binding(cmd, args.positional[0], L);
    if (rc != kExitOk) return rc;
    const dffd_binding& b = L.b;
    std::vector<double> base(3 * (size_t)b.n_controls, 0.0), dP;
    if (args.has("--base") && !dffd_io::read_displacements(args.get("--base"), b.n_controls, base, err))
        return fail(cmd, kExitInput, err);
    if (!fs::exists(out_dir, ec) && !fs::create_directory(out_dir, ec))
        return fail(cmd, kExitOutput, out_dir + ": cannot create the directory: " + ec.message());
    if (const int r = check_output(cmd, "-o", join_path(out_dir, stems[0] + ".obj")); r != kExitOk) return r;

    dffd_io::Mesh out;
    out.xyz.resize(3 * (size_t)b.n_vertices);
    out.tri.assign(b.triangles, b.triangles + 3 * (size_t)b.n_triangles);
    const bool verbose = args.has("--verbose");
    const double t0 = now_seconds();
    double reported = t0;
    size_t bad = 0, written = 0;
    int first_bad = kExitOk;
    for (size_t i = 0; i < names.size(); ++i) {
        const std::string in = join_path(dir, names[i]);
        int code = kExitOk;
        std::string why;
        if (!dffd_io::read_displacements(in, b.n_controls, dP, why)) {
            code = kExitInput;
        } else {
            for (size_t k = 0; k < dP.size(); ++k) dP[k] += base[k];
            const dffd_status s = dffd_deform(&b, dP.data(), out.xyz.data());
            if (s != DFFD_OK) {
                code = exit_code_for(s);
                why = in + ": " + dffd_status_str(s);
            }
            for (size_t k = 0; code == kExitOk && k < out.xyz.size(); ++k)
                if (!std::isfinite(out.xyz[k])) {
                    code = kExitNumeric;
                    why = in + ": a deformed position is not finite (displacements too large)";
                }
        }
        if (code != kExitOk) {
            std::fprintf(stderr, "dffd animate: %s (skipped: nothing written for it)\n", why.c_str());
            if (bad++ == 0) first_bad = code;
            continue;
        }
        const std::string target = join_path(out_dir, stems[i] + ".obj");
        if (!dffd_io::write_obj(target, out, err))
            return fail(cmd, kExitOutput, err + " (" + std::to_string(written) + " frames were written before it)");
        ++written;
        const double now = now_seconds();
        if (verbose || (now - t0 > 1.0 && now - reported >= 1.0)) {
            std::fprintf(stderr, "dffd animate: frame %zu/%zu %s -> %s, %.2fs\n", i + 1, names.size(), names[i].c_str(),
                         target.c_str(), now - t0);
            reported = now;
        }
    }
    if (bad)
        return fail(cmd, first_bad,
                    std::to_string(bad) + " of " + std::to_string(names.size()) +
                        " displacement files were bad (named above) and skipped; " + std::to_string(written) +
                        " frames written to " + out_dir);
    if (verbose)
        std::fprintf(stderr, "animate: frames=%zu out=%s time_s=%.6f\n", written, out_dir.c_str(), now_seconds() - t0);
    return kExitOk;
}

}  // namespace dffd_cli
