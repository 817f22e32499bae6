// dffd align MODEL (--points CLOUD | --landmarks3d F | --landmarks2d F --cameras F |
//                   --pp-model A.pp --pp-target B.pp) [--no-scale] -o MOVED [--matrix M] [--stats]
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/align.h"
#include "dffd/io/file.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/mesh.h"
#include "dffd/io/pp.h"
#include "dffd/platform.h"

namespace dffd_cli {

namespace {

const char* kAlignHelp =
    "usage: dffd align MODEL (--points CLOUD | --landmarks3d FILE | --landmarks2d FILE --cameras FILE |\n"
    "                         --pp-model A.pp --pp-target B.pp) -o MOVED [--no-scale] [--matrix M.txt]\n"
    "                  [--threads N] [--stats]\n"
    "\n"
    "Brings the generic MODEL (OBJ/OFF/PLY) close to the data by a similarity x' = s R x + t and\n"
    "writes the moved model (every vertex transformed, same faces; OBJ or PLY by the extension).\n"
    "\n"
    "  --points CLOUD       robust ICP to a point cloud (xyz or a mesh's vertices): starts from the\n"
    "                       centroids and the principal axes, weights exp(-d / median d)\n"
    "  --landmarks3d FILE   lines 'k x y z': model vertex k (0-based) goes to target point (x, y, z);\n"
    "                       at least 3 pairs, not collinear; least squares in closed form\n"
    "  --landmarks2d FILE   lines 'k c u v': model vertex k is seen at pixel (u, v) in camera c\n"
    "  --cameras FILE       one camera per line: 12 numbers, the 3x4 projection matrix (row-major)\n"
    "                       mapping (X, 1) to (u w, v w, w); camera c is the c-th camera line.\n"
    "                       At least 4 picks; the pose minimises the reprojection error. The scale\n"
    "                       is solved for only when the picks span two cameras or more (one camera\n"
    "                       cannot see it): with one camera the fit is rigid, as in the paper\n"
    "  --pp-model A.pp --pp-target B.pp   MeshLab picked points on the model and on the data,\n"
    "                       matched by name (active points only); each model pick is moved to its\n"
    "                       nearest model vertex; at least 3 pairs; then as --landmarks3d\n"
    "  --no-scale           rigid transform (s = 1)\n"
    "  --matrix M.txt       also write the 4x4 matrix [s R | t; 0 0 0 1], 4 lines of 4 numbers\n"
    "  --threads N          workers for the ICP's closest points (default: one per CPU; the same\n"
    "                       result with any number)\n"
    "  --stats              print 'align: mode=.. pairs=.. scale=.. rms_before=.. rms_after=..\n"
    "                       iterations=.. time_s=..' on stderr (rms_*: landmark or data distance,\n"
    "                       or reprojection error in pixels; before = with the model as given)\n"
    "\n"
    "'#' starts a comment in the text files.\n";

const char* termination_name(uint32_t t) {
    switch (t) {
        case DFFD_ALIGN_CLOSED_FORM: return "closed_form";
        case DFFD_ALIGN_CONVERGED_GRADIENT: return "converged_gradient";
        case DFFD_ALIGN_CONVERGED_STEP: return "converged_step";
        case DFFD_ALIGN_CONVERGED_COST: return "converged_cost";
        case DFFD_ALIGN_MAX_ITERATIONS: return "max_iterations";
    }
    return "failed";
}

void append_double(std::string& s, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s.append(buf, (size_t)(r.ptr - buf));
}

// Pairs of MeshLab picks by name: model picks snapped to their nearest model vertex.
int pp_pairs(const char* cmd, const std::string& a_path, const std::string& b_path, const dffd_io::Mesh& model,
             std::vector<double>& from, std::vector<double>& to) {
    std::vector<dffd_io::PickedPoint> a, b;
    std::string err;
    if (!dffd_io::read_pp(a_path, a, err)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_pp(b_path, b, err)) return fail(cmd, kExitInput, err);
    std::vector<std::pair<size_t, size_t>> pairs;
    if (!dffd_io::match_pp(a, a_path, b, b_path, pairs, err)) return fail(cmd, kExitInput, err);
    for (const auto& pr : pairs) {
        const dffd_io::PickedPoint& p = a[pr.first];
        // Nearest model vertex (ties: the lowest index).
        size_t best = 0;
        double best_d = INFINITY;
        for (size_t v = 0; v < model.vertex_count(); ++v) {
            double d = 0;
            for (int k = 0; k < 3; ++k) d += (model.xyz[3 * v + k] - p.xyz[k]) * (model.xyz[3 * v + k] - p.xyz[k]);
            if (d < best_d) {
                best_d = d;
                best = v;
            }
        }
        from.insert(from.end(), model.xyz.begin() + 3 * (long)best, model.xyz.begin() + 3 * (long)best + 3);
        to.insert(to.end(), b[pr.second].xyz, b[pr.second].xyz + 3);
    }
    if (from.size() < 9)
        return fail(cmd, kExitInput, a_path + " and " + b_path + ": " + std::to_string(from.size() / 3) +
                                         " matched picked points, need at least 3");
    return kExitOk;
}

}  // namespace

int cmd_align(int argc, char** argv) {
    const char* cmd = "align";
    Args args;
    if (const int rc = parse_command(cmd, kAlignHelp, argc, argv,
                                     {"-o", "--points", "--landmarks3d", "--landmarks2d", "--cameras", "--pp-model",
                                      "--pp-target", "--matrix", "--threads"},
                                     {"--no-scale", "--stats", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 1)
        return fail(cmd, kExitUsage, std::string("expected one MODEL\n") + kAlignHelp);
    if (!args.has("-o")) return fail(cmd, kExitUsage, "missing -o MOVED");
    const std::string out_path = args.get("-o");
    if (!dffd_io::can_write_mesh(out_path))
        return fail(cmd, kExitUsage, out_path + ": output must end in .obj or .ply");
    const int modes = (args.has("--points") ? 1 : 0) + (args.has("--landmarks3d") ? 1 : 0) +
                      (args.has("--landmarks2d") || args.has("--cameras") ? 1 : 0) +
                      (args.has("--pp-model") || args.has("--pp-target") ? 1 : 0);
    if (modes != 1)
        return fail(cmd, kExitUsage,
                    "give exactly one of --points, --landmarks3d, --landmarks2d with --cameras, "
                    "--pp-model with --pp-target");
    if (args.has("--landmarks2d") != args.has("--cameras"))
        return fail(cmd, kExitUsage, "--landmarks2d and --cameras go together");
    if (args.has("--pp-model") != args.has("--pp-target"))
        return fail(cmd, kExitUsage, "--pp-model and --pp-target go together");
    const bool with_scale = !args.has("--no-scale");
    uint32_t threads = 1;
    if (!parse_threads(args, threads, err)) return fail(cmd, kExitUsage, err);
    const std::string model_path = args.positional[0];
    if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;
    if (args.has("--matrix")) {
        if (const int rc = check_output(cmd, "--matrix", args.get("--matrix")); rc != kExitOk) return rc;
        if (const int rc = check_distinct(cmd, "-o", out_path, "--matrix", args.get("--matrix")); rc != kExitOk)
            return rc;
    }

    dffd_io::Mesh model;
    if (!dffd_io::read_mesh(model_path, model, err)) return fail(cmd, kExitInput, err);
    if (model.vertex_count() >= 0xffffffffu || model.triangle_count() >= 0xffffffffu)
        return fail(cmd, kExitCapacity, model_path + ": too many vertices");
    const uint32_t nv = (uint32_t)model.vertex_count();

    dffd_similarity T;
    dffd_align_report rep;
    dffd_status st = DFFD_OK;
    std::string mode, where;
    double t0 = 0, elapsed = 0;
    if (args.has("--points")) {
        mode = "points";
        where = args.get("--points");
        dffd_io::Mesh cloud;
        if (!dffd_io::read_points(where, cloud, err)) return fail(cmd, kExitInput, err);
        if (!check_coordinate_range(model_path, model.xyz, err) || !check_coordinate_range(where, cloud.xyz, err))
            return fail(cmd, kExitInput, err);
        if (cloud.vertex_count() > (1u << 28)) return fail(cmd, kExitCapacity, where + ": too many points");
        Pool pool(threads);
        dffd_icp_limits l{(uint32_t)cloud.vertex_count(), nv, (uint32_t)model.triangle_count(), pool.workers()};
        const size_t bytes = dffd_icp_size(&l);
        if (bytes == 0) return fail(cmd, kExitInput, where + ": no points");
        ArenaMemory mem(bytes + DFFD_ARENA_ALIGN);
        if (!mem.ok()) return no_memory(cmd, bytes);
        dffd_arena& a = mem.arena;
        dffd_icp icp;
        st = dffd_icp_init(&icp, &a, &l);
        if (st != DFFD_OK) return fail(cmd, exit_code_for(st), std::string("init: ") + dffd_status_str(st));
        dffd_icp_options o;
        dffd_icp_options_default(&o);
        o.with_scale = with_scale;
        o.parallel = pool.hook();
        t0 = now_seconds();
        st = dffd_icp_run(&icp, model.xyz.data(), nv, model.tri.data(), (uint32_t)model.triangle_count(),
                          cloud.xyz.data(), (uint32_t)cloud.vertex_count(), &o, nullptr, &T, &rep);
        elapsed = now_seconds() - t0;
        if (st == DFFD_ERR_INVALID_ARGUMENT)
            return fail(cmd, kExitInput, model_path + ": invalid model for ICP (a face index out of range?)");
        if (st == DFFD_ERR_DEGENERATE)
            return fail(cmd, kExitGeometry, where + ": degenerate input: fewer than 3 points, the points or the model "
                                                    "collinear, or too few points near the model");
    } else if (args.has("--landmarks3d") || args.has("--pp-model")) {
        std::vector<double> from, to;
        if (args.has("--landmarks3d")) {
            mode = "landmarks3d";
            where = args.get("--landmarks3d");
            std::vector<dffd_io::Landmark3d> lm;
            if (!dffd_io::read_landmarks3d(where, lm, err)) return fail(cmd, kExitInput, err);
            if (!dffd_io::check_landmarks3d(where, lm, nv, err)) return fail(cmd, kExitInput, err);
            if (lm.size() < 3)
                return fail(cmd, kExitInput, where + ": " + std::to_string(lm.size()) + " landmark pairs, need at least 3");
            for (const auto& m : lm) {
                from.insert(from.end(), model.xyz.begin() + 3 * (long)m.vertex, model.xyz.begin() + 3 * (long)m.vertex + 3);
                to.insert(to.end(), m.xyz, m.xyz + 3);
            }
        } else {
            mode = "pp";
            where = args.get("--pp-model") + " and " + args.get("--pp-target");
            const int rc = pp_pairs(cmd, args.get("--pp-model"), args.get("--pp-target"), model, from, to);
            if (rc != kExitOk) return rc;
        }
        t0 = now_seconds();
        st = dffd_align_landmarks(from.data(), to.data(), nullptr, (uint32_t)(from.size() / 3), with_scale, &T, &rep);
        elapsed = now_seconds() - t0;
        if (st == DFFD_ERR_DEGENERATE)
            return fail(cmd, kExitGeometry, where + ": degenerate landmarks: the model points or the targets are "
                                                    "collinear or coincident");
    } else {
        mode = "landmarks2d";
        where = args.get("--landmarks2d");
        const std::string cam_path = args.get("--cameras");
        std::vector<double> cameras;
        if (!dffd_io::read_cameras(cam_path, cameras, err)) return fail(cmd, kExitInput, err);
        std::vector<dffd_io::Observation2d> obs;
        if (!dffd_io::read_observations2d(where, obs, err)) return fail(cmd, kExitInput, err);
        const size_t nc = cameras.size() / 12;
        if (!dffd_io::check_observations2d(where, obs, nv, nc, err)) return fail(cmd, kExitInput, err);
        if (obs.size() < 4)
            return fail(cmd, kExitInput, where + ": " + std::to_string(obs.size()) + " picks, need at least 4");
        std::vector<double> pts, pix;
        std::vector<uint32_t> cam_of;
        bool several = false;
        for (const auto& o : obs) {
            pts.insert(pts.end(), model.xyz.begin() + 3 * (long)o.vertex, model.xyz.begin() + 3 * (long)o.vertex + 3);
            pix.push_back(o.u);
            pix.push_back(o.v);
            cam_of.push_back(o.camera);
            several = several || o.camera != obs[0].camera;
        }
        dffd_pick_options o;
        dffd_pick_options_default(&o);
        o.with_scale = with_scale && several;
        t0 = now_seconds();
        st = dffd_align_picks(pts.data(), pix.data(), cam_of.data(), (uint32_t)obs.size(), cameras.data(),
                              (uint32_t)nc, &o, nullptr, &T, &rep);
        elapsed = now_seconds() - t0;
        if (st == DFFD_ERR_DEGENERATE)
            return fail(cmd, kExitGeometry, where + ": degenerate picks: the model points are collinear, or the picks "
                                                    "do not determine the pose (condition " +
                                                    std::to_string(rep.condition) + ")");
        if (st == DFFD_ERR_NUMERIC)
            return fail(cmd, kExitNumeric, where + ": the pose did not converge with every pick in front of its "
                                                   "camera (rms " + std::to_string(rep.rms_after) + " px)");
    }
    if (st != DFFD_OK) return fail(cmd, exit_code_for(st), where + ": " + dffd_status_str(st));

    dffd_io::Mesh moved;
    moved.xyz.resize(model.xyz.size());
    dffd_similarity_apply_points(&T, model.xyz.data(), nv, moved.xyz.data());
    moved.tri = model.tri;
    for (double v : moved.xyz)
        if (!std::isfinite(v)) return fail(cmd, kExitNumeric, "a moved vertex is not finite");

    // Both outputs are staged and committed together: a failure leaves neither file new or changed.
    Outputs outs(cmd);
    const std::string moved_tmp = outs.stage(out_path);
    if (!dffd_io::write_mesh(moved_tmp, moved, err)) return outs.fail(err);
    if (args.has("--matrix")) {
        double m[16];
        dffd_similarity_to_matrix(&T, m);
        for (double v : m)
            if (!std::isfinite(v)) return fail(cmd, kExitNumeric, "the transform is not finite");
        std::string text;
        for (int i = 0; i < 4; ++i) {
            for (int j = 0; j < 4; ++j) {
                if (j) text += ' ';
                append_double(text, m[4 * i + j] == 0 ? 0.0 : m[4 * i + j]);
            }
            text += '\n';
        }
        if (!dffd_io::write_text(outs.stage(args.get("--matrix")), text, err)) return outs.fail(err);
    }
    if (const int rc = outs.commit(); rc != kExitOk) return rc;
    if (args.has("--stats") || args.has("--json")) {
        StatsLine line_out(args.has("--json"));
        line_out.printf("align: mode=%s pairs=%u scale=%.9g rms_before=%.6g rms_after=%.6g iterations=%u time_s=%.6f "
                     "termination=%s starts=%u",
                     mode.c_str(), rep.pairs, T.scale, rep.rms_before, rep.rms_after, rep.iterations, elapsed,
                     termination_name(rep.termination), rep.starts);
        if (mode == "points") line_out.printf(" median_after=%.6g", rep.median_after);
        if (mode == "landmarks2d") line_out.printf(" condition=%.3g", rep.condition);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
