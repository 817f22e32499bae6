// dffd animate BINDING --displacements-dir DIR -o OUTDIR: one deformed model per displacement
// file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli.h"
#include "dffd/dffd.h"
#include "dffd/io/displacements.h"
#include "dffd/io/mesh.h"

namespace dffd_cli {

namespace {

const char* kAnimateHelp =
    "usage: dffd animate BINDING --displacements-dir DIR -o OUTDIR [--base FILE] [--model MODEL.obj]\n"
    "                    [--verbose]\n"
    "\n"
    "One deformed model per displacement file in DIR: every regular file whose name does not\n"
    "start with '.', in the byte order of the names, each in the format of 'dffd deform\n"
    "--displacements'. OUTDIR/<name>.obj (<name>: the file's name without its extension) is\n"
    "written atomically for each; OUTDIR is created when missing (its parent must exist).\n"
    "\n"
    "  --base FILE   displacements added to every frame, e.g. a fit's ('dffd fit\n"
    "                --displacements'): the frames then move the fitted model\n"
    "  --model MODEL.obj  the OBJ the binding was frozen from: every frame keeps what it has but\n"
    "                the positions (vt, vn recomputed, materials, groups, comments; as 'dffd\n"
    "                deform --model')\n"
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
    if (const int rc =
            parse_command(cmd, kAnimateHelp, argc, argv, {"-o", "--displacements-dir", "--base", "--model"}, {"--verbose"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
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

    LoadedBinding L;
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
    if (args.has("--model")) {
        dffd_io::Mesh model;
        dffd_io::ReadOptions ro;
        ro.keep_source = true;
        if (!dffd_io::read_mesh(args.get("--model"), model, err, ro)) return fail(cmd, kExitInput, err);
        if (model.vertex_count() != b.n_vertices || model.triangle_count() != b.n_triangles ||
            !std::equal(model.tri.begin(), model.tri.end(), b.triangles))
            return fail(cmd, kExitInput, args.get("--model") + ": not the binding's model (other vertex count or triangles)");
        note_attributes(cmd, args.get("--model"), model, "frame.obj");
        out.attributes.source = model.attributes.source;
    }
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
