// dffd fit MODEL CONTROL POINTS -o OUT: the least-squares DFFD fit of a model to 3D attractors
// (and optionally 2D observations and landmarks), coarse to fine by default (include/dffd/fit.h,
// include/dffd/levels.h).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/closest.h"
#include "dffd/fit.h"
#include "dffd/heap_count.h"
#include "dffd/io/displacements.h"
#include "dffd/io/file.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/lists.h"
#include "dffd/io/mesh.h"
#include "dffd/io/pp.h"
#include "dffd/levels.h"
#include "dffd/platform.h"
#include "dffd/simple.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd fit MODEL CONTROL POINTS -o OUT [--levels K] [--refine subdivide|simplify]\n"
    "                [--lambda L|auto] [--iterations I[,I2,...]] [--weights robust|exp|none]\n"
    "                [--lambda-final L] [--folds local|stiffen|halve|allow] [--binding B]\n"
    "                [--landmarks F] [--pp-model A.pp --pp-target B.pp] [--landmark-weight W]\n"
    "                [--columns SPEC] [--point-weights F] [--normal-angle DEG] [--mask F]\n"
    "                [--isolated F] [--isolated-k K] [--observations2d F --cameras F [--weight2d W]]\n"
    "                [--report REPORT.json] [--truth TRUTH] [--threads N] [--stats] [--verbose]\n"
    "                [--save-binding B] [--displacements D]\n"
    "                [--ply-format ascii|binary] [--ply-precision float|double]\n"
    "\n"
    "Deforms MODEL (OBJ/OFF/PLY) by moving the vertices of the control mesh CONTROL (its\n"
    "triangles carry the stiffness regulariser) so that it fits the 3D attractors POINTS (xyz or\n"
    "PLY). OUT (OBJ or PLY) has exactly MODEL's vertices, in order, and its faces, moved; an OUT\n"
    "of MODEL's format keeps everything else MODEL has (OBJ vt/vn and the faces' corner\n"
    "indices, materials, groups, comments; every PLY property), with the normals recomputed.\n"
    "The defaults are those the accuracy suite chose (README, 'Accuracy'): isolated attractors\n"
    "left out, the robust kernel, lambda 0.5 sqrt(n / 10^4) for n attractors, stiffened locally\n"
    "where a solve would fold the model, and two levels: CONTROL (3 iterations), then CONTROL\n"
    "subdivided (1 iteration, and up to 5 more while the fit still moves). The paper's method:\n"
    "--levels 1 --weights exp --lambda 1 --iterations 3 --folds allow --isolated 0.\n"
    "\n"
    "  --levels K         control meshes, coarse to fine (1..4; default: 2, or 1 when four times\n"
    "                     CONTROL's vertices would exceed a sixth of MODEL's): CONTROL, then each\n"
    "                     level refined from the one before as fitted\n"
    "  --refine R         subdivide (default: the fitted control mesh split 1-to-4) or simplify\n"
    "                     (the fitted model simplified to 4x the vertices)\n"
    "  --lambda L         regulariser weight, the paper's lambda (default auto: 0.5 sqrt(n / 10^4))\n"
    "  --iterations I     outer iterations per level, one number or one per level (default 3,1\n"
    "                     with two levels, 3 with one, and then at the last level up to 5 more,\n"
    "                     each while the last one lowered the median distance by over 10% or\n"
    "                     moved the model by over 0.004 of its size, RMS over its vertices)\n"
    "  --weights K        robust (default: exp(-d / s), s from the residuals' spread and the start),\n"
    "                     exp (the paper's: w = exp(-d / median d)) or none\n"
    "  --lambda-final L   lambda goes geometrically from --lambda to L over the iterations\n"
    "  --folds F          what to do when a fit would turn a model triangle over: local (default:\n"
    "                     redo the iteration's solve with the stiffness doubled around the folds,\n"
    "                     up to 6 times, then as stiffen), stiffen (redo it with lambda doubled\n"
    "                     until it does not, up to 256 lambda), halve (halve the LM steps; slower\n"
    "                     fits) or allow (nothing: the paper's); --fold-guard is --folds halve\n"
    "  --binding B        a binding from 'dffd freeze MODEL CONTROL' (skips the freeze; --levels 1)\n"
    "  --landmarks F      3D landmarks 'k x y z': model vertex k belongs at (x, y, z)\n"
    "  --pp-model A.pp --pp-target B.pp   MeshLab picked points matched by name: each model pick\n"
    "                     (its closest point on MODEL) belongs at the target pick\n"
    "  --landmark-weight W  weight of the landmark term (default 1)\n"
    "  --columns SPEC     what POINTS' columns after x y z are (an xyz file): names among w (a\n"
    "                     weight), nx,ny,nz (a normal, as 'dffd patches --normals' writes) and -\n"
    "                     (ignored), comma-separated, e.g. nx,ny,nz or -,-,-,w\n"
    "  --point-weights F  one weight >= 0 per point of POINTS, one per line\n"
    "  --normal-angle DEG attractors whose normal is further than DEG from their facet's get weight\n"
    "                     0 (default 60; needs normals in --columns)\n"
    "  --mask F           MODEL's triangles that may not attract data, one 0-based index per line\n"
    "                     (the eyes', the mouth's inside, ...)\n"
    "  --isolated F       leave out the attractors whose K-th nearest other attractor is further\n"
    "                     than F times the median of that distance: outliers away from the\n"
    "                     surfaces (default 2.5; 0 keeps every attractor; the report's\n"
    "                     'isolated' counts them). Regions of a scan sampled below 1 / F^2 of its\n"
    "                     typical density go too: raise F for very uneven sampling\n"
    "  --isolated-k K     the neighbour of --isolated (1..32, default 8)\n"
    "  --observations2d F model vertex k seen at pixel (u, v) in camera c: lines 'k c u v'\n"
    "  --cameras F        one 3x4 projection matrix per line (12 numbers, row-major)\n"
    "  --weight2d W       weight of the 2D term relative to the 3D term (default 1)\n"
    "  --report R         per-level and per-iteration figures as JSON (format 'dffd fit report 2')\n"
    "  --save-binding B   the binding the fit used (as 'dffd freeze' writes it; with levels, every\n"
    "                     level's in one file)\n"
    "  --displacements D  the fit's control displacements, 'i dx dy dz' per control vertex:\n"
    "                     'dffd deform B --displacements D' gives OUT again (to rounding), and\n"
    "                     a second --displacements with an edit moves the fitted model\n"
    "  --truth T          a mesh with MODEL's vertices in their true places: prints the error\n"
    "  --threads N        workers for the closest-point passes and the assembly (default: one\n"
    "                     per CPU); the result is the same bits with any number\n"
    "  --stats            'fit: vertices=.. controls=.. observations=.. ...' on stderr\n"
    "  --ply-format ascii|binary     a PLY OUT's encoding (default: MODEL's when it is a PLY with\n"
    "                                attributes, else binary)\n"
    "  --ply-precision float|double  a PLY OUT's coordinate type (default: likewise, else double)\n";

// The finest level of a coarse-to-fine run: its fit object holds the whole lower triangle of the
// normal matrix (one run plans the levels' envelopes in advance only for one level).
constexpr uint32_t kMaxLevelControls = 1024;

struct Progress {
    double t0 = 0, last = 0;
    std::vector<double> seconds;  // per iteration, over the levels
    uint32_t total = 0;
    bool verbose = false;
};

void on_iteration(void* user, uint32_t, const dffd_fit_iteration* it) {
    Progress* p = (Progress*)user;
    const double now = now_seconds();
    if (p->seconds.size() < p->seconds.capacity()) p->seconds.push_back(now - p->last);  // never allocates
    p->last = now;
    // Long fits (over a second so far) report each iteration.
    if (p->verbose || now - p->t0 > 1.0)
        std::fprintf(stderr, "dffd fit: iteration %zu/%u median=%.6g rms=%.6g cost=%.6g steps=%u %.3fs\n",
                     p->seconds.size(), p->total, it->median_distance, it->rms_distance, it->cost_after, it->lm_steps,
                     p->seconds.empty() ? 0.0 : p->seconds.back());
}

double rms_distance(const std::vector<double>& a, const std::vector<double>& b) {
    double ss = 0;
    for (size_t i = 0; i < a.size(); ++i) ss += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(ss / (double)(a.size() / 3));
}

std::string json_escape(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\';
        if ((unsigned char)c < 0x20) continue;
        o += c;
    }
    return o;
}

// "a,b,c" -> parts.
std::vector<std::string> split_commas(const std::string& s) {
    std::vector<std::string> out;
    size_t p = 0;
    for (;;) {
        const size_t q = s.find(',', p);
        out.push_back(s.substr(p, q == std::string::npos ? std::string::npos : q - p));
        if (q == std::string::npos) return out;
        p = q + 1;
    }
}

// The closest point of q on the model, as a landmark's model point (brute force: a few landmarks).
dffd_fit_landmark landmark_on(const dffd_io::Mesh& model, const double q[3], const double target[3]) {
    dffd_fit_landmark l{};
    double best = INFINITY;
    for (size_t t = 0; t < model.triangle_count(); ++t) {
        const uint32_t* v = &model.tri[3 * t];
        dffd_closest_hit h;
        dffd_closest_point_triangle(q, &model.xyz[3 * (size_t)v[0]], &model.xyz[3 * (size_t)v[1]],
                                    &model.xyz[3 * (size_t)v[2]], &h);
        if (h.dist2 < best) {
            best = h.dist2;
            for (int k = 0; k < 3; ++k) {
                l.vertex[k] = v[k];
                l.bary[k] = h.bary[k];
            }
        }
    }
    // Barycentric coordinates summing to 1 exactly enough for the fit's check.
    const double s = l.bary[0] + l.bary[1] + l.bary[2];
    for (int k = 0; k < 3; ++k) l.bary[k] /= s;
    for (int k = 0; k < 3; ++k) l.target[k] = target[k];
    l.weight = 1.0;
    return l;
}

// What a level's fit, or the run, reports in JSON.
void json_iteration(std::string& j, const dffd_fit_iteration& it, uint32_t level, uint32_t i, double seconds,
                    bool first) {
    char buf[900];
    std::snprintf(buf, sizeof buf,
                  "%s\n    {\"level\": %u, \"iteration\": %u, \"median_distance\": %.17g, \"rms_distance\": %.17g, "
                  "\"mean_weight\": %.17g, \"landmark_rms\": %.17g, \"inverted\": %u, \"lambda\": %.17g, "
                  "\"cost_before\": %.17g, \"cost_after\": %.17g, \"lm_steps\": %u, \"lm_accepted\": %u, "
                  "\"fold_halvings\": %u, \"fold_stiffenings\": %u, \"motion\": %.17g, \"termination\": \"%s\", \"seconds\": %.6f, \"attach_s\": %.6f, "
                  "\"assemble_s\": %.6f, \"solve_s\": %.6f}",
                  first ? "" : ",", level, i, it.median_distance, it.rms_distance, it.mean_weight, it.landmark_rms,
                  it.inverted, it.lambda, it.cost_before, it.cost_after, it.lm_steps, it.lm_accepted,
                  it.fold_halvings, it.fold_stiffenings, it.motion, dffd_fit_termination_str(it.termination), seconds, it.attach_seconds,
                  it.assemble_seconds, it.solve_seconds);
    j += buf;
}

void json_final(std::string& j, const dffd_fit_report& r) {
    char buf[700];
    std::snprintf(buf, sizeof buf,
                  "{\"median_distance\": %.17g, \"rms_distance\": %.17g, \"mean_distance\": %.17g, "
                  "\"p90_distance\": %.17g, \"p95_distance\": %.17g, \"max_distance\": %.17g, "
                  "\"landmark_rms\": %.17g, \"inverted\": %u, \"cost\": %.17g, \"attach_s\": %.6f}",
                  r.median_final, r.rms_final, r.mean_final, r.p90_final, r.p95_final, r.max_final,
                  r.landmark_rms_final, r.inverted_final, r.cost_final, r.final_attach_seconds);
    j += buf;
}

}  // namespace

int cmd_fit(int argc, char** argv) {
    const char* cmd = "fit";
    Args args;
    if (const int rc = parse_command(cmd, kHelp, argc, argv,
                                     {"-o", "--binding", "--lambda", "--iterations", "--levels", "--refine", "--weights",
                                      "--lambda-final", "--landmarks", "--pp-model", "--pp-target", "--landmark-weight",
                                      "--columns", "--point-weights", "--normal-angle", "--mask", "--observations2d",
                                      "--cameras", "--weight2d", "--report", "--truth", "--threads", "--save-binding",
                                      "--displacements", "--ply-format", "--ply-precision", "--folds", "--isolated",
                                      "--isolated-k"},
                                     {"--stats", "--verbose", "--fold-guard", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 3 || !args.has("-o"))
        return fail(cmd, kExitUsage, std::string("expected MODEL CONTROL POINTS -o OUT\n") + kHelp);
    dffd_fit_options opt;
    {
        dffd_simple_options defaults;  // dffd fit's are the one-call fit's (added iterations included)
        dffd_simple_options_default(&defaults);
        opt = defaults.fit;
    }
    const std::string lambda_arg = args.get("--lambda", "auto");
    if (lambda_arg != "auto" && (!parse_double(lambda_arg, opt.lambda) || opt.lambda < 0))
        return fail(cmd, kExitUsage, "--lambda must be a number >= 0 or auto");
    const std::string weights = args.get("--weights", "robust");
    if (weights == "robust") opt.kernel = DFFD_FIT_KERNEL_ROBUST;
    else if (weights == "exp") opt.kernel = DFFD_FIT_KERNEL_EXP;
    else if (weights == "none") opt.kernel = DFFD_FIT_KERNEL_NONE;
    else return fail(cmd, kExitUsage, "--weights must be robust, exp or none");
    if (args.has("--lambda-final") &&
        (!parse_double(args.get("--lambda-final"), opt.lambda_final) || !(opt.lambda_final > 0)))
        return fail(cmd, kExitUsage, "--lambda-final must be a number > 0");
    if (args.has("--lambda-final") && lambda_arg != "auto" && !(opt.lambda > 0))
        return fail(cmd, kExitUsage, "--lambda-final needs --lambda > 0");
    const std::string folds = args.get("--folds", args.has("--fold-guard") ? "halve" : "local");
    if (args.has("--folds") && args.has("--fold-guard"))
        return fail(cmd, kExitUsage, "--fold-guard is --folds halve: give one of them");
    if (folds == "local") opt.fold_guard = DFFD_FIT_FOLDS_LOCAL;
    else if (folds == "stiffen") opt.fold_guard = DFFD_FIT_FOLDS_STIFFEN;
    else if (folds == "halve") opt.fold_guard = DFFD_FIT_FOLDS_HALVE;
    else if (folds == "allow") opt.fold_guard = DFFD_FIT_FOLDS_ALLOW;
    else return fail(cmd, kExitUsage, "--folds must be local, stiffen, halve or allow");
    if (args.has("--isolated") &&
        (!parse_double(args.get("--isolated"), opt.isolated_factor) ||
         !(opt.isolated_factor == 0 || (opt.isolated_factor >= 1 && std::isfinite(opt.isolated_factor)))))
        return fail(cmd, kExitUsage, "--isolated must be 0 (off) or a number >= 1");
    if (args.has("--isolated-k")) {
        double k = 0;
        if (!parse_double(args.get("--isolated-k"), k) || !(k >= 1 && k <= DFFD_FIT_ISOLATED_MAX_K) || k != std::floor(k))
            return fail(cmd, kExitUsage, "--isolated-k must be a whole number in 1..32");
        opt.isolated_k = (uint32_t)k;
    }
    // The final closest-point pass only gives the report's and the stats line's figures.
    opt.final_figures = args.has("--report") || args.has("--stats") || args.has("--json") ? 1 : 0;
    if (args.has("--weight2d") && (!parse_double(args.get("--weight2d"), opt.weight2d) || opt.weight2d < 0))
        return fail(cmd, kExitUsage, "--weight2d must be a number >= 0");
    if (args.has("--landmark-weight") &&
        (!parse_double(args.get("--landmark-weight"), opt.landmark_weight) || opt.landmark_weight < 0))
        return fail(cmd, kExitUsage, "--landmark-weight must be a number >= 0");
    if (args.has("--normal-angle") &&
        (!parse_double(args.get("--normal-angle"), opt.normal_max_angle) || opt.normal_max_angle < 0 ||
         opt.normal_max_angle > 180))
        return fail(cmd, kExitUsage, "--normal-angle must be a number of degrees in 0..180");
    if (args.has("--observations2d") != args.has("--cameras"))
        return fail(cmd, kExitUsage, "--observations2d and --cameras go together");
    if (args.has("--pp-model") != args.has("--pp-target"))
        return fail(cmd, kExitUsage, "--pp-model and --pp-target go together");
    // --columns: what the columns after x y z are.
    int col_w = -1, col_n[3] = {-1, -1, -1};
    size_t n_columns = 0;
    if (args.has("--columns")) {
        const std::vector<std::string> names = split_commas(args.get("--columns"));
        n_columns = names.size();
        for (size_t i = 0; i < names.size(); ++i) {
            const std::string& c = names[i];
            int* slot = c == "w" ? &col_w : c == "nx" ? &col_n[0] : c == "ny" ? &col_n[1] : c == "nz" ? &col_n[2] : nullptr;
            if (c == "-") continue;
            if (!slot) return fail(cmd, kExitUsage, "--columns: '" + c + "' is not w, nx, ny, nz or -");
            if (*slot >= 0) return fail(cmd, kExitUsage, "--columns: '" + c + "' given twice");
            *slot = (int)i;
        }
        if ((col_n[0] >= 0) != (col_n[1] >= 0) || (col_n[1] >= 0) != (col_n[2] >= 0))
            return fail(cmd, kExitUsage, "--columns: a normal needs nx, ny and nz");
    }
    if (args.has("--normal-angle") && col_n[0] < 0)
        return fail(cmd, kExitUsage, "--normal-angle needs the points' normals (--columns nx,ny,nz)");
    uint32_t levels_wanted = 0;  // 0: the default
    if (args.has("--levels") && (!parse_u32(args.get("--levels"), levels_wanted) || levels_wanted < 1 ||
                                 levels_wanted > DFFD_LEVELS_MAX))
        return fail(cmd, kExitUsage, "--levels must be an integer in 1.." + std::to_string(DFFD_LEVELS_MAX));
    uint32_t refine = DFFD_LEVELS_SUBDIVIDE;
    if (args.has("--refine")) {
        const std::string r = args.get("--refine");
        if (r == "simplify") refine = DFFD_LEVELS_SIMPLIFY;
        else if (r != "subdivide") return fail(cmd, kExitUsage, "--refine must be subdivide or simplify");
    }
    if (args.has("--binding") && levels_wanted > 1)
        return fail(cmd, kExitUsage, "--binding reuses one frozen binding: it goes with --levels 1");
    if (args.has("--binding")) levels_wanted = 1;
    std::vector<uint32_t> its_wanted;
    if (args.has("--iterations")) {
        for (const std::string& t : split_commas(args.get("--iterations"))) {
            uint32_t v = 0;
            if (!parse_u32(t, v) || v > DFFD_FIT_MAX_ITERATIONS)
                return fail(cmd, kExitUsage,
                            "--iterations must be integers in 0.." + std::to_string(DFFD_FIT_MAX_ITERATIONS) +
                                ", one or one per level");
            its_wanted.push_back(v);
        }
    }
    uint32_t threads = 1;
    if (!parse_threads(args, threads, err)) return fail(cmd, kExitUsage, err);
    const std::string out_path = args.get("-o");
    dffd_io::WriteOptions write_options;
    if (!parse_write_options(args, write_options, err)) return fail(cmd, kExitUsage, err);
    if (!dffd_io::can_write_mesh(out_path))
        return fail(cmd, kExitUsage, out_path + ": output must end in .obj or .ply");
    {
        // Every output checked before the work, and no two outputs may be one file.
        const std::pair<std::string, std::string> outputs[] = {{"-o", out_path},
                                                               {"--report", args.get("--report")},
                                                               {"--save-binding", args.get("--save-binding")},
                                                               {"--displacements", args.get("--displacements")}};
        for (size_t i = 0; i < 4; ++i) {
            if (i && !args.has(outputs[i].first)) continue;
            if (const int rc = check_output(cmd, outputs[i].first, outputs[i].second); rc != kExitOk) return rc;
            for (size_t j = 0; j < i; ++j)
                if (j == 0 || args.has(outputs[j].first))
                    if (const int rc = check_distinct(cmd, outputs[j].first, outputs[j].second, outputs[i].first,
                                                      outputs[i].second);
                        rc != kExitOk)
                        return rc;
        }
    }

    // ---- inputs ---------------------------------------------------------------------------
    const std::string model_path = args.positional[0], control_path = args.positional[1],
                      points_path = args.positional[2];
    dffd_io::Mesh model, control, points;
    dffd_io::ReadOptions model_options;
    model_options.keep_source = true;  // OUT keeps MODEL's attributes
    if (!dffd_io::read_mesh(model_path, model, err, model_options)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_points(control_path, control, err)) return fail(cmd, kExitInput, err);
    {
        dffd_io::Mesh with_faces;
        std::string e2;
        if (dffd_io::read_mesh(control_path, with_faces, e2)) control = with_faces;
        else std::fprintf(stderr, "dffd fit: %s has no triangles: no stiffness regulariser\n", control_path.c_str());
    }
    dffd_io::ReadOptions popt;
    popt.point_columns = args.has("--columns");
    if (!dffd_io::read_points(points_path, points, err, popt)) return fail(cmd, kExitInput, err);
    if (args.has("--columns") && points.attributes.columns != n_columns)
        return fail(cmd, kExitInput, points_path + ": has " + std::to_string(points.attributes.columns) +
                                         " columns after x y z, --columns names " + std::to_string(n_columns));
    const uint32_t np = (uint32_t)points.vertex_count();
    std::vector<double> point_weights, point_normals;
    if (col_w >= 0) {
        point_weights.resize(np);
        for (uint32_t j = 0; j < np; ++j) {
            point_weights[j] = points.attributes.extra[(size_t)j * n_columns + (size_t)col_w];
            if (!(point_weights[j] >= 0))
                return fail(cmd, kExitInput, points_path + ": point " + std::to_string(j) + " has a negative weight");
        }
    }
    if (args.has("--point-weights")) {
        std::vector<double> w;
        if (!dffd_io::read_value_list(args.get("--point-weights"), w, err)) return fail(cmd, kExitInput, err);
        if (w.size() != np)
            return fail(cmd, kExitInput, args.get("--point-weights") + ": " + std::to_string(w.size()) +
                                             " weights for the " + std::to_string(np) + " points of " + points_path);
        if (point_weights.empty()) point_weights = w;
        else
            for (uint32_t j = 0; j < np; ++j) point_weights[j] *= w[j];
    }
    if (col_n[0] >= 0) {
        point_normals.resize(3 * (size_t)np);
        for (uint32_t j = 0; j < np; ++j)
            for (int a = 0; a < 3; ++a)
                point_normals[3 * (size_t)j + a] = points.attributes.extra[(size_t)j * n_columns + (size_t)col_n[a]];
    }
    std::vector<dffd_obs2d> obs;
    std::vector<double> cameras;
    if (args.has("--observations2d")) {
        if (!dffd_io::read_cameras(args.get("--cameras"), cameras, err)) return fail(cmd, kExitInput, err);
        std::vector<dffd_io::Observation2d> o2;
        if (!dffd_io::read_observations2d(args.get("--observations2d"), o2, err)) return fail(cmd, kExitInput, err);
        if (!dffd_io::check_observations2d(args.get("--observations2d"), o2, model.vertex_count(), cameras.size() / 12, err))
            return fail(cmd, kExitInput, err);
        for (const auto& o : o2) obs.push_back({o.vertex, o.camera, o.u, o.v});
    }
    std::vector<dffd_fit_landmark> landmarks;
    if (args.has("--landmarks")) {
        std::vector<dffd_io::Landmark3d> l3;
        if (!dffd_io::read_landmarks3d(args.get("--landmarks"), l3, err)) return fail(cmd, kExitInput, err);
        if (!dffd_io::check_landmarks3d(args.get("--landmarks"), l3, model.vertex_count(), err))
            return fail(cmd, kExitInput, err);
        if (l3.empty()) return fail(cmd, kExitInput, args.get("--landmarks") + ": no landmarks");
        for (const auto& l : l3) {
            dffd_fit_landmark f{};
            f.vertex[0] = f.vertex[1] = f.vertex[2] = l.vertex;
            f.bary[0] = 1.0;
            for (int a = 0; a < 3; ++a) f.target[a] = l.xyz[a];
            f.weight = 1.0;
            landmarks.push_back(f);
        }
    }
    if (args.has("--pp-model")) {
        std::vector<dffd_io::PickedPoint> a, b;
        std::vector<std::pair<size_t, size_t>> pairs;
        if (!dffd_io::read_pp(args.get("--pp-model"), a, err) || !dffd_io::read_pp(args.get("--pp-target"), b, err) ||
            !dffd_io::match_pp(a, args.get("--pp-model"), b, args.get("--pp-target"), pairs, err))
            return fail(cmd, kExitInput, err);
        if (pairs.empty())
            return fail(cmd, kExitInput, args.get("--pp-model") + " and " + args.get("--pp-target") +
                                             ": no active picked points");
        for (const auto& pr : pairs) landmarks.push_back(landmark_on(model, a[pr.first].xyz, b[pr.second].xyz));
    }
    std::vector<uint8_t> mask;
    if (args.has("--mask")) {
        std::vector<uint32_t> excluded;
        if (!dffd_io::read_index_list(args.get("--mask"), (uint32_t)model.triangle_count(), excluded, err))
            return fail(cmd, kExitInput, err);
        mask.assign(model.triangle_count(), 1);
        for (uint32_t t : excluded) mask[t] = 0;
        if (excluded.size() == model.triangle_count())
            return fail(cmd, kExitInput, args.get("--mask") + ": every triangle of " + model_path +
                                             " is masked out: none may attract the data");
    }
    dffd_io::Mesh truth;
    if (args.has("--truth")) {
        if (!dffd_io::read_points(args.get("--truth"), truth, err)) return fail(cmd, kExitInput, err);
        if (truth.vertex_count() != model.vertex_count())
            return fail(cmd, kExitInput, args.get("--truth") + ": has " + std::to_string(truth.vertex_count()) +
                                             " vertices, the model " + std::to_string(model.vertex_count()));
    }
    if (control.vertex_count() + 8 > DFFD_FIT_MAX_CONTROLS)
        return fail(cmd, kExitCapacity, control_path + ": " + std::to_string(control.vertex_count()) +
                                            " control points, the fit takes at most " +
                                            std::to_string(DFFD_FIT_MAX_CONTROLS - 8) + " (and the 8 corners)");
    if (model.vertex_count() >= (1u << 30) || np >= (1u << 30))
        return fail(cmd, kExitCapacity, (model.vertex_count() >= (1u << 30) ? model_path : points_path) +
                                            ": too many vertices or points (at most 2^30)");
    // The closest-facet queries refuse huge coordinates; say so here, with the file.
    if (!check_coordinate_range(model_path, model.xyz, err) ||
        !check_coordinate_range(control_path, control.xyz, err) || !check_coordinate_range(points_path, points.xyz, err))
        return fail(cmd, kExitInput, err);
    {
        // The fit measures everything against the model's size (its bounding-box diagonal).
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) lo[k] = hi[k] = model.xyz[k];
        for (size_t i = 0; i < model.xyz.size(); i += 3)
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::fmin(lo[k], model.xyz[i + k]);
                hi[k] = std::fmax(hi[k], model.xyz[i + k]);
            }
        if (lo[0] == hi[0] && lo[1] == hi[1] && lo[2] == hi[2])
            return fail(cmd, kExitGeometry, model_path + ": every vertex is at the same place (the model has no size)");
    }
    const uint32_t n = (uint32_t)model.vertex_count(), nt = (uint32_t)model.triangle_count();
    const uint32_t m = (uint32_t)control.vertex_count(), nct = (uint32_t)control.triangle_count();
    // ---- levels and iterations: planned by the host layer (dffd/simple.h), the messages here ---
    dffd_simple_options so;
    dffd_simple_options_default(&so);
    so.lambda_auto = lambda_arg == "auto" ? 1 : 0;
    so.n_levels = levels_wanted;
    so.refine = refine;
    so.n_iterations = (uint32_t)its_wanted.size();
    for (size_t k = 0; k < its_wanted.size() && k < DFFD_LEVELS_MAX; ++k) so.iterations[k] = its_wanted[k];
    so.threads = threads;
    dffd_simple_info plan;
    dffd_simple_plan(n, m, nct, &so, &plan, nullptr);
    const uint32_t L = plan.n_levels;
    for (uint32_t k = 1; k < L; ++k)
        if (plan.controls[k] > kMaxLevelControls || (refine == DFFD_LEVELS_SIMPLIFY && plan.controls[k] >= n))
            return fail(cmd, kExitUsage, "--levels " + std::to_string(L) + ": level " + std::to_string(k + 1) +
                                             " would have about " + std::to_string(plan.controls[k]) +
                                             " control points; coarse to fine goes up to " +
                                             std::to_string(kMaxLevelControls) + " (and below the model's vertices)");
    if (!its_wanted.empty() && its_wanted.size() != 1 && its_wanted.size() != L)
        return fail(cmd, kExitUsage, "--iterations: " + std::to_string(its_wanted.size()) + " numbers for " +
                                         std::to_string(L) + " levels (give one, or one per level)");
    if (L > 1 && nct == 0)
        return fail(cmd, kExitUsage, control_path + ": no triangles to refine: coarse to fine needs --levels 1");

    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = points.xyz.data();
    data.n_points = np;
    data.obs2d = obs.data();
    data.n_obs2d = (uint32_t)obs.size();
    data.cameras = cameras.data();
    data.n_cameras = (uint32_t)(cameras.size() / 12);
    data.point_weights = point_weights.empty() ? nullptr : point_weights.data();
    data.point_normals = point_normals.empty() ? nullptr : point_normals.data();
    data.triangle_mask = mask.empty() ? nullptr : mask.data();
    data.landmarks = landmarks.data();
    data.n_landmarks = (uint32_t)landmarks.size();

    Progress prog;
    uint32_t total_its = 0;
    for (uint32_t k = 0; k < L; ++k) total_its += plan.iterations[k];
    if (!so.n_iterations) total_its += opt.more_iterations;  // at most that many more at the last level
    prog.total = total_its;
    prog.verbose = args.has("--verbose");
    prog.seconds.reserve(total_its);  // the callback must not allocate: it runs inside the fit
    opt.progress = on_iteration;
    opt.progress_user = &prog;
    opt.clock = [](void*) { return now_seconds(); };
    so.fit = opt;

    // ---- the binding to reuse (--binding), checked against the model -------------------------
    LoadedBinding loaded;
    if (args.has("--binding")) {
        if (const int rc = load_binding(cmd, args.get("--binding"), loaded); rc != kExitOk) return rc;
        dffd_binding* b = &loaded.b;
        if (b->n_levels > 1)
            return fail(cmd, kExitInput, args.get("--binding") + ": a coarse-to-fine fit's merged binding does "
                                                                 "not fit again (freeze the model anew)");
        if (b->n_vertices != n || b->n_mesh_controls != m ||
            std::memcmp(b->rest, model.xyz.data(), sizeof(double) * 3 * (size_t)n) != 0)
            return fail(cmd, kExitInput, args.get("--binding") + ": was frozen for another model or control mesh");
        if (b->n_triangles != nt ||
            (nt && std::memcmp(b->triangles, model.tri.data(), sizeof(uint32_t) * 3 * (size_t)nt) != 0)) {
            if (b->n_triangles != 0)
                return fail(cmd, kExitInput, args.get("--binding") + ": the model's faces differ");
            if (b->limits.max_triangles < nt)
                return fail(cmd, kExitInput, args.get("--binding") + ": was saved without the model's faces");
            std::memcpy(b->triangles, model.tri.data(), sizeof(uint32_t) * 3 * (size_t)nt);
            b->n_triangles = nt;
        }
        so.binding = b;
    }

    // ---- the fit: the host layer's one call (one level, or levels), as the library's users get it
    struct Hook {
        Progress* prog;
        uint64_t heap_after_init = 0;  // allocations inside the freeze and the fit (after their inits)
        uint64_t h0 = 0;
    } hk{&prog};
    so.hook = [](void* user, uint32_t stage, int after) {
        Hook* k = (Hook*)user;
        if (!after) {
            if (stage != DFFD_SIMPLE_STAGE_FREEZE) k->prog->t0 = k->prog->last = now_seconds();
            k->h0 = dffd_platform_heap_allocations();
        } else {
            k->heap_after_init += dffd_platform_heap_allocations() - k->h0;
        }
    };
    so.hook_user = &hk;
    struct Handle {
        dffd_simple* h = dffd_simple_create();
        ~Handle() { dffd_simple_destroy(h); }
    } handle;
    if (!handle.h) return fail(cmd, kExitCapacity, "cannot allocate the fit's memory");
    dffd_error e;
    dffd_status s = dffd_simple_run(handle.h, model.xyz.data(), n, model.tri.data(), nt, control.xyz.data(), m,
                                    control.tri.data(), nct, &data, &so, &e);
    const dffd_simple_info& info = *dffd_simple_get_info(handle.h);
    const dffd_levels_report& rep = *dffd_simple_report(handle.h);
    const double freeze_s = info.freeze_seconds, fit_s = info.fit_seconds;
    const size_t arena_bytes = info.arena_bytes;
    const uint64_t heap_after_init = hk.heap_after_init;
    opt.lambda = info.lambda;
    const dffd_fit_report& last = rep.level[rep.n_levels ? rep.n_levels - 1 : 0];
    if (s != DFFD_OK) {
        const dffd_error& ce = info.core_error;
        switch (info.stage) {
            case DFFD_SIMPLE_STAGE_MEMORY: return fail(cmd, kExitCapacity, std::string("fit: ") + e.message);
            case DFFD_SIMPLE_STAGE_FREEZE:
                if (s == DFFD_ERR_DEGENERATE)  // with the corners: model and controls are one point
                    return fail(cmd, kExitGeometry, model_path + " and " + control_path +
                                                         ": every vertex and control point is at the same place");
                if (s == DFFD_ERR_NUMERIC)
                    return fail(cmd, kExitNumeric, model_path + ": the Sibson coordinates are not finite (coordinates "
                                                                "too large or too small in magnitude?)");
                return fail(cmd, exit_code_for(s), std::string("freeze: ") + describe(ce));
            case DFFD_SIMPLE_STAGE_ENVELOPE:
                return fail(cmd, exit_code_for(s), std::string("envelope: ") + dffd_status_str(s));
            case DFFD_SIMPLE_STAGE_MERGE:
                return fail(cmd, exit_code_for(s), std::string("merging the levels: ") + dffd_status_str(s));
            case DFFD_SIMPLE_STAGE_REPORT:
                return fail(cmd, kExitNumeric, "fit: numeric failure: a distance or cost is not finite");
            case DFFD_SIMPLE_STAGE_INPUT: return fail(cmd, exit_code_for(s), std::string("fit: ") + describe(e));
            default: break;
        }
        if (info.stage == DFFD_SIMPLE_STAGE_LEVELS && rep.n_levels < L && ce.status != DFFD_OK && ce.status == s)
            return fail(cmd, exit_code_for(s), "level " + std::to_string(rep.n_levels + 1) + ": " + describe(ce));
        if (s == DFFD_ERR_DEGENERATE && nct && last.degenerate_control_facets >= nct)
            return fail(cmd, kExitGeometry,
                        control_path + ": every one of its " + std::to_string(nct) +
                            " triangles has zero area (repeated or collinear vertices): no regulariser");
        if (s == DFFD_ERR_DEGENERATE)  // what remains: a camera (the model's size was checked above)
            return fail(cmd, kExitGeometry, args.get("--cameras") + ": a camera has the model's centre behind it or "
                                                                    "cannot see the model");
        if (s == DFFD_ERR_NUMERIC)
            return fail(cmd, kExitNumeric, "fit: numeric failure: the normal equations could not be solved or the "
                                           "fitted model is not finite (try a larger --lambda)");
        return fail(cmd, exit_code_for(s), std::string("fit: ") + dffd_status_str(s));
    }
    const dffd_binding* out_binding = dffd_simple_binding(handle.h);
    uint32_t n_out_controls = 0;
    const double* out_disp = dffd_simple_displacements(handle.h, &n_out_controls);
    const std::vector<double> fitted(dffd_simple_vertices(handle.h, nullptr), dffd_simple_vertices(handle.h, nullptr) + 3 * (size_t)n);
    if (rep.level[0].degenerate_control_facets)
        std::fprintf(stderr, "dffd fit: %s: %u zero-area control facets skipped by the regulariser (the first: %u)\n",
                     control_path.c_str(), rep.level[0].degenerate_control_facets, rep.level[0].first_degenerate_facet);

    // ---- outputs, staged and committed together ---------------------------------------------
    dffd_io::Mesh out;
    out.xyz = fitted;
    out.tri = model.tri;
    out.attributes.source = model.attributes.source;  // MODEL's attributes, when OUT is of its format
    note_attributes(cmd, model_path, model, out_path);
    Outputs outs(cmd);
    if (!dffd_io::write_mesh(outs.stage(out_path), out, write_options, err)) return outs.fail(err);
    double truth_before = -1, truth_after = -1;
    if (args.has("--truth")) {
        truth_before = rms_distance(model.xyz, truth.xyz);
        truth_after = rms_distance(fitted, truth.xyz);
    }
    if (args.has("--report")) {
        char buf[900];
        std::string j = "{\n  \"format\": \"dffd fit report 2\",\n";
        j += "  \"model\": \"" + json_escape(model_path) + "\",\n  \"control\": \"" + json_escape(control_path) +
             "\",\n  \"points\": \"" + json_escape(points_path) + "\",\n";
        std::snprintf(buf, sizeof buf,
                      "  \"vertices\": %u,\n  \"controls\": %u,\n  \"observations\": %u,\n  \"isolated\": %u,\n"
                      "  \"observations2d\": %zu,\n"
                      "  \"landmarks\": %zu,\n  \"lambda\": %.17g,\n  \"weights\": \"%s\",\n  \"weight2d\": %.17g,\n"
                      "  \"scale\": %.17g,\n  \"freeze_s\": %.6f,\n  \"fit_s\": %.6f,\n"
                      "  \"degenerate_control_facets\": %u,\n",
                      n, out_binding->n_controls, np, rep.level[0].isolated, obs.size(), landmarks.size(), opt.lambda,
                      weights.c_str(),
                      opt.weight2d, rep.level[0].scale, freeze_s, fit_s, rep.level[0].degenerate_control_facets);
        j += buf;
        j += "  \"levels\": [";
        size_t at = 0;
        for (uint32_t k = 0; k < rep.n_levels; ++k) {
            const dffd_fit_report& r = rep.level[k];
            std::snprintf(buf, sizeof buf, "%s\n   {\"level\": %u, \"control_vertices\": %u, \"iterations\": %u, \"final\": ",
                          k ? "," : "", k + 1, rep.controls[k], r.iterations);
            j += buf;
            json_final(j, r);
            j += "}";
        }
        j += "\n  ],\n  \"iterations\": [";
        for (uint32_t k = 0; k < rep.n_levels; ++k)
            for (uint32_t i = 0; i < rep.level[k].iterations; ++i, ++at)
                json_iteration(j, rep.level[k].it[i], k + 1, i + 1, at < prog.seconds.size() ? prog.seconds[at] : 0.0,
                               at == 0);
        j += "\n  ],\n  \"final\": ";
        json_final(j, last);
        if (truth_before >= 0) {
            std::snprintf(buf, sizeof buf, ",\n  \"truth\": {\"rms_before\": %.17g, \"rms_after\": %.17g}", truth_before,
                          truth_after);
            j += buf;
        }
        j += "\n}\n";
        if (!dffd_io::write_text(outs.stage(args.get("--report")), j, err)) return outs.fail(err);
    }
    if (args.has("--save-binding")) {
        std::vector<unsigned char> bytes(dffd_binding_serialized_size(out_binding));
        size_t saved = 0;
        s = dffd_binding_save(out_binding, bytes.data(), bytes.size(), &saved);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("saving the binding: ") + dffd_status_str(s));
        if (!dffd_io::write_file(outs.stage(args.get("--save-binding")), bytes.data(), saved, err))
            return outs.fail(err);
    }
    if (args.has("--displacements")) {
        // Every control vertex of every level (they read back to the same doubles); a level's
        // corners are left out where they come last (the fit keeps them fixed, and deform leaves
        // unlisted ones put), written as zeros between levels.
        const dffd_binding& b = *out_binding;
        std::vector<std::string> comments = {"dffd fit: control displacements, 'i dx dy dz' (dffd deform --displacements)"};
        if (b.n_levels <= 1)
            comments.push_back("controls 0.." + std::to_string(b.n_mesh_controls - 1) + " are the vertices of " +
                               control_path + "; the box corners that follow stay fixed");
        uint32_t first = 0;
        for (uint32_t k = 0; b.n_levels > 1 && k < b.n_levels; ++k) {
            comments.push_back("level " + std::to_string(k + 1) + ": controls " + std::to_string(first) + ".." +
                               std::to_string(first + b.level_mesh_controls[k] - 1) +
                               (k == 0 ? " are the vertices of " + control_path : std::string(" its control mesh")) +
                               (b.flags & DFFD_BINDING_CORNERS ? ", the 8 box corners after them stay fixed" : ""));
            first += b.level_controls[k];
        }
        const uint32_t written = b.n_levels > 1 ? b.n_controls - (b.level_controls[b.n_levels - 1] -
                                                                 b.level_mesh_controls[b.n_levels - 1])
                                               : b.n_mesh_controls;
        if (!dffd_io::write_displacements(outs.stage(args.get("--displacements")), out_disp, written, comments,
                                          err))
            return outs.fail(err);
    }
    if (const int rc = outs.commit(); rc != kExitOk) return rc;
    if (args.has("--stats") || args.has("--json")) {
        StatsLine line_out(args.has("--json"));
        const dffd_fit_report& r0 = rep.level[0];
        uint32_t iterations = 0;
        double attach_s = 0, assemble_s = 0, solve_s = 0;
        for (uint32_t k = 0; k < rep.n_levels; ++k) {
            const dffd_fit_report& r = rep.level[k];
            iterations += r.iterations;
            attach_s += r.final_attach_seconds;
            for (uint32_t i = 0; i < r.iterations; ++i) {
                attach_s += r.it[i].attach_seconds;
                assemble_s += r.it[i].assemble_seconds;
                solve_s += r.it[i].solve_seconds;
            }
        }
        std::string lv;
        for (uint32_t k = 0; k < rep.n_levels; ++k) lv += (k ? "," : "") + std::to_string(rep.controls[k]);
        line_out.printf("fit: vertices=%u controls=%u observations=%u iterations=%u freeze_s=%.6f fit_s=%.6f "
                     "median_initial=%.6g median_final=%.6g rms_initial=%.6g rms_final=%.6g observations2d=%zu "
                     "lambda=%g arena_bytes=%zu threads=%u",
                     n, out_binding->n_controls, np, iterations, freeze_s, fit_s,
                     r0.iterations ? r0.it[0].median_distance : r0.median_final, last.median_final,
                     r0.iterations ? r0.it[0].rms_distance : r0.rms_final, last.rms_final, obs.size(), opt.lambda,
                     arena_bytes, info.workers);
        line_out.printf(" attach_s=%.6f assemble_s=%.6f solve_s=%.6f heap_allocs_after_init=%llu", attach_s,
                     assemble_s, solve_s, (unsigned long long)heap_after_init);
        line_out.printf(" levels=%s weights=%s mean_final=%.6g p95_final=%.6g inverted=%u isolated=%u", lv.c_str(),
                     weights.c_str(), last.mean_final, last.p95_final, last.inverted_final, rep.level[0].isolated);
        if (!landmarks.empty()) line_out.printf(" landmarks=%zu landmark_rms=%.6g", landmarks.size(), last.landmark_rms_final);
        if (truth_before >= 0) line_out.printf(" truth_rms_before=%.6g truth_rms_after=%.6g", truth_before, truth_after);
        line_out.end();
    }
    return kExitOk;
}

}  // namespace dffd_cli
