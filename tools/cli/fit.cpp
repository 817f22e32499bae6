// dffd fit MODEL CONTROL POINTS -o OUT: the least-squares DFFD fit of a model to 3D attractors
// (and optionally 2D observations), see include/dffd/fit.h.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/fit.h"
#include "dffd/heap_count.h"
#include "dffd/io/displacements.h"
#include "dffd/io/file.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/mesh.h"
#include "dffd/platform.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd fit MODEL CONTROL POINTS -o OUT [--binding B] [--lambda L] [--iterations I]\n"
    "                [--weights exp|none] [--observations2d F --cameras F [--weight2d W]]\n"
    "                [--report REPORT.json] [--truth TRUTH] [--threads N] [--stats]\n"
    "                [--save-binding B] [--displacements D]\n"
    "\n"
    "Deforms MODEL (OBJ/OFF/PLY) by moving the vertices of the control mesh CONTROL (its\n"
    "triangles carry the stiffness regulariser) so that it fits the 3D attractors POINTS (xyz or\n"
    "PLY). OUT (OBJ or PLY) has exactly MODEL's vertices, in order, and its faces, moved.\n"
    "\n"
    "  --binding B        a binding from 'dffd freeze MODEL CONTROL' (skips the freeze)\n"
    "  --lambda L         regulariser weight, dimensionless (default 1)\n"
    "  --iterations I     outer iterations: attach, weight, solve, deform (default 3)\n"
    "  --weights K        robust weights: exp (w = exp(-d / median d), default) or none\n"
    "  --observations2d F model vertex k seen at pixel (u, v) in camera c: lines 'k c u v'\n"
    "  --cameras F        one 3x4 projection matrix per line (12 numbers, row-major)\n"
    "  --weight2d W       weight of the 2D term relative to the 3D term (default 1)\n"
    "  --report R         per-iteration figures as JSON\n"
    "  --save-binding B   the binding the fit used (as 'dffd freeze' writes it)\n"
    "  --displacements D  the fit's control displacements, 'i dx dy dz' per control vertex:\n"
    "                     'dffd deform B --displacements D' gives OUT again (to rounding), and\n"
    "                     a second --displacements with an edit moves the fitted model\n"
    "  --truth T          a mesh with MODEL's vertices in their true places: prints the error\n"
    "  --threads N        workers for the closest-point passes and the assembly (default: one\n"
    "                     per CPU); the result is the same bits with any number\n"
    "  --stats            'fit: vertices=.. controls=.. observations=.. ...' on stderr\n";

const char* termination_name(uint32_t t) {
    switch (t) {
        case DFFD_FIT_LM_MAX_STEPS: return "max_steps";
        case DFFD_FIT_LM_COST: return "cost";
        case DFFD_FIT_LM_STEP: return "step";
        case DFFD_FIT_LM_NO_DECREASE: return "no_decrease";
        case DFFD_FIT_LM_OPTIMUM: return "optimum";
    }
    return "unknown";
}

struct Progress {
    double t0 = 0, last = 0;
    std::vector<double> seconds;
    uint32_t total = 0;
    bool verbose = false;
};

void on_iteration(void* user, uint32_t i, const dffd_fit_iteration* it) {
    Progress* p = (Progress*)user;
    const double now = now_seconds();
    p->seconds.push_back(now - p->last);
    p->last = now;
    // Long fits (over a second so far) report each iteration.
    if (p->verbose || now - p->t0 > 1.0)
        std::fprintf(stderr, "dffd fit: iteration %u/%u median=%.6g rms=%.6g cost=%.6g steps=%u %.3fs\n", i + 1,
                     p->total, it->median_distance, it->rms_distance, it->cost_after, it->lm_steps,
                     p->seconds.back());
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

}  // namespace

int cmd_fit(int argc, char** argv) {
    const char* cmd = "fit";
    Args args;
    if (const int rc =
            parse_command(cmd, kHelp, argc, argv,
                          {"-o", "--binding", "--lambda", "--iterations", "--weights", "--observations2d", "--cameras",
                           "--weight2d", "--report", "--truth", "--threads", "--save-binding", "--displacements"},
                          {"--stats", "--verbose"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 3 || !args.has("-o"))
        return fail(cmd, kExitUsage, std::string("expected MODEL CONTROL POINTS -o OUT\n") + kHelp);
    dffd_fit_options opt;
    dffd_fit_options_default(&opt);
    if (args.has("--lambda") && (!parse_double(args.get("--lambda"), opt.lambda) || opt.lambda < 0))
        return fail(cmd, kExitUsage, "--lambda must be a number >= 0");
    if (args.has("--iterations") &&
        (!parse_u32(args.get("--iterations"), opt.iterations) || opt.iterations > DFFD_FIT_MAX_ITERATIONS))
        return fail(cmd, kExitUsage, "--iterations must be an integer in 0.." + std::to_string(DFFD_FIT_MAX_ITERATIONS));
    const std::string weights = args.get("--weights", "exp");
    if (weights == "exp") opt.kernel = DFFD_FIT_KERNEL_EXP;
    else if (weights == "none") opt.kernel = DFFD_FIT_KERNEL_NONE;
    else return fail(cmd, kExitUsage, "--weights must be exp or none");
    if (args.has("--weight2d") && (!parse_double(args.get("--weight2d"), opt.weight2d) || opt.weight2d < 0))
        return fail(cmd, kExitUsage, "--weight2d must be a number >= 0");
    if (args.has("--observations2d") != args.has("--cameras"))
        return fail(cmd, kExitUsage, "--observations2d and --cameras go together");
    uint32_t threads = 1;
    if (!parse_threads(args, threads, err)) return fail(cmd, kExitUsage, err);
    const std::string out_path = args.get("-o");
    if (!dffd_io::can_write_mesh(out_path))
        return fail(cmd, kExitUsage, out_path + ": output must end in .obj or .ply");
    if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;
    if (args.has("--report")) {
        if (const int rc = check_output(cmd, "--report", args.get("--report")); rc != kExitOk) return rc;
        if (const int rc = check_distinct(cmd, "-o", out_path, "--report", args.get("--report")); rc != kExitOk)
            return rc;
    }
    {
        // The binding and the displacements, for editing the fitted model with 'dffd deform':
        // checked like the other outputs, and no two outputs may be one file.
        const std::pair<std::string, std::string> outputs[] = {{"-o", out_path},
                                                               {"--report", args.get("--report")},
                                                               {"--save-binding", args.get("--save-binding")},
                                                               {"--displacements", args.get("--displacements")}};
        for (size_t i = 2; i < 4; ++i) {
            if (!args.has(outputs[i].first)) continue;
            if (const int rc = check_output(cmd, outputs[i].first, outputs[i].second); rc != kExitOk) return rc;
            for (size_t j = 0; j < i; ++j)
                if (j == 0 || args.has(outputs[j].first))
                    if (const int rc = check_distinct(cmd, outputs[j].first, outputs[j].second, outputs[i].first,
                                                      outputs[i].second);
                        rc != kExitOk)
                        return rc;
        }
    }

    const std::string model_path = args.positional[0], control_path = args.positional[1],
                      points_path = args.positional[2];
    dffd_io::Mesh model, control, points;
    if (!dffd_io::read_mesh(model_path, model, err)) return fail(cmd, kExitInput, err);
    if (!dffd_io::read_points(control_path, control, err)) return fail(cmd, kExitInput, err);
    {
        dffd_io::Mesh with_faces;
        std::string e2;
        if (dffd_io::read_mesh(control_path, with_faces, e2)) control = with_faces;
        else std::fprintf(stderr, "dffd fit: %s has no triangles: no stiffness regulariser\n", control_path.c_str());
    }
    if (!dffd_io::read_points(points_path, points, err)) return fail(cmd, kExitInput, err);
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
    dffd_io::Mesh truth;
    if (args.has("--truth")) {
        if (!dffd_io::read_points(args.get("--truth"), truth, err)) return fail(cmd, kExitInput, err);
        if (truth.vertex_count() != model.vertex_count())
            return fail(cmd, kExitInput, args.get("--truth") + ": has " + std::to_string(truth.vertex_count()) +
                                             " vertices, the model " + std::to_string(model.vertex_count()));
    }
    if (control.vertex_count() + 8 >= 4096)
        return fail(cmd, kExitCapacity, control_path + ": " + std::to_string(control.vertex_count()) +
                                            " control points, the fit takes at most 4087 (and the 8 corners)");
    if (model.vertex_count() >= (1u << 30) || points.vertex_count() >= (1u << 30))
        return fail(cmd, kExitCapacity, (model.vertex_count() >= (1u << 30) ? model_path : points_path) +
                                            ": too many vertices or points (at most 2^30)");
    // The closest-facet queries refuse huge coordinates; say so here, with the file.
    if (!check_coordinate_range(model_path, model.xyz, err) ||
        !check_coordinate_range(control_path, control.xyz, err) ||
        !check_coordinate_range(points_path, points.xyz, err))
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
    const uint32_t np = (uint32_t)points.vertex_count();

    // The binding: loaded, or frozen here.
    dffd_binding_limits bl{n, m + 8, 0, nt};
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    bl.max_entries = n * sl.max_neighbors;
    Buffer bmem(dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN);
    if (!bmem.data) return fail(cmd, kExitCapacity, "cannot allocate the binding");
    dffd_arena ba;
    dffd_arena_init(&ba, bmem.data, bmem.size);
    dffd_binding b;
    dffd_sibson sib;
    dffd_status s = dffd_binding_init(&b, &ba, &bl);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("binding: ") + dffd_status_str(s));
    double freeze_s = 0.0;
    uint64_t heap_after_init = 0;  // allocations inside the freeze and the fit (after their inits)
    if (args.has("--binding")) {
        dffd_io::FileBytes file;
        if (!dffd_io::read_file(args.get("--binding"), file, err)) return fail(cmd, kExitInput, err);
        const unsigned char* data = file.bytes();
        const size_t size = file.size();
        dffd_error e;
        // A binding for a larger model would not fit the limits: tell that apart from corruption.
        dffd_binding_limits need;
        s = dffd_binding_peek(data, size, &need, &e);
        if (s == DFFD_OK && (need.max_vertices != n || need.max_controls > m + 8))
            return fail(cmd, kExitInput, args.get("--binding") + ": was frozen for another model or control mesh (" +
                                             std::to_string(need.max_vertices) + " vertices, " +
                                             std::to_string(need.max_controls) + " control points; " + model_path +
                                             " has " + std::to_string(n) + " vertices)");
        if (s == DFFD_OK) s = dffd_binding_load(&b, data, size, &e);
        if (s != DFFD_OK)
            return fail(cmd, exit_code_for(s),
                        args.get("--binding") + ": corrupt binding or not for this model: " + describe(e));
        if (b.n_vertices != n || b.n_mesh_controls != m ||
            std::memcmp(b.rest, model.xyz.data(), sizeof(double) * 3 * (size_t)n) != 0)
            return fail(cmd, kExitInput, args.get("--binding") + ": was frozen for another model or control mesh");
        if (b.n_triangles != nt ||
            (nt && std::memcmp(b.triangles, model.tri.data(), sizeof(uint32_t) * 3 * (size_t)nt) != 0)) {
            // A binding saved without faces: take the model's.
            if (b.n_triangles != 0) return fail(cmd, kExitInput, args.get("--binding") + ": the model's faces differ");
            std::memcpy(b.triangles, model.tri.data(), sizeof(uint32_t) * 3 * (size_t)nt);
            b.n_triangles = nt;
        }
    } else {
        s = dffd_sibson_init(&sib, &ba, &sl);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("init: ") + dffd_status_str(s));
        dffd_error e;
        const double t0 = now_seconds();
        const uint64_t h0 = dffd_platform_heap_allocations();
        s = dffd_freeze(&b, &sib, model.xyz.data(), n, model.tri.data(), nt, control.xyz.data(), m, nullptr, &e);
        heap_after_init += dffd_platform_heap_allocations() - h0;
        freeze_s = now_seconds() - t0;
        if (s == DFFD_ERR_DEGENERATE)  // with the corners: model and controls are one point
            return fail(cmd, kExitGeometry, model_path + " and " + control_path +
                                                 ": every vertex and control point is at the same place");
        if (s == DFFD_ERR_NUMERIC)
            return fail(cmd, kExitNumeric, model_path + ": the Sibson coordinates are not finite (coordinates too "
                                                        "large or too small in magnitude?)");
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), model_path + ": freeze: " + describe(e));
    }

    // The normal matrices' envelope for this binding: the limits hold exactly that many blocks.
    uint64_t blocks = 0;
    {
        Buffer scratch(dffd_fit_envelope_scratch(b.n_mesh_controls));
        if (!scratch.data) return fail(cmd, kExitCapacity, "cannot allocate the envelope's scratch");
        s = dffd_fit_envelope_blocks(&b, control.tri.data(), nct, scratch.data, scratch.size, &blocks);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("envelope: ") + dffd_status_str(s));
    }
    dffd_fit_limits fl{n, nt, b.n_controls, nct, np, (uint32_t)obs.size(), (uint32_t)(cameras.size() / 12), threads,
                       blocks, 0};
    const size_t fbytes = dffd_fit_size(&fl);
    Buffer fmem(fbytes);
    if (!fmem.data) return fail(cmd, kExitCapacity, "cannot allocate " + std::to_string(fbytes) + " bytes");
    dffd_arena fa;
    dffd_arena_init(&fa, fmem.data, fmem.size);
    dffd_fit fit;
    s = dffd_fit_init(&fit, &fa, &fl);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("init: ") + dffd_status_str(s));
    std::vector<double> dP(3 * (size_t)b.n_controls), fitted(3 * (size_t)n);
    dffd_fit_report rep;
    Progress prog;
    prog.total = opt.iterations;
    prog.verbose = args.has("--verbose");
    prog.t0 = prog.last = now_seconds();
    prog.seconds.reserve(opt.iterations);  // the callback must not allocate: it runs inside the fit
    opt.progress = on_iteration;
    opt.progress_user = &prog;
    opt.clock = [](void*) { return now_seconds(); };
    Pool pool(threads);
    opt.parallel = pool.hook();
    const double t0 = now_seconds();
    const uint64_t h0 = dffd_platform_heap_allocations();
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = points.xyz.data();
    data.n_points = np;
    data.obs2d = obs.data();
    data.n_obs2d = (uint32_t)obs.size();
    data.cameras = cameras.data();
    data.n_cameras = (uint32_t)(cameras.size() / 12);
    s = dffd_fit_run(&fit, &b, control.tri.data(), nct, &data, &opt, dP.data(), fitted.data(), &rep);
    heap_after_init += dffd_platform_heap_allocations() - h0;
    const double fit_s = now_seconds() - t0;
    if (s == DFFD_ERR_DEGENERATE && nct && rep.degenerate_control_facets == nct)
        return fail(cmd, kExitGeometry,
                    control_path + ": every one of its " + std::to_string(nct) +
                        " triangles has zero area (repeated or collinear vertices): no regulariser");
    if (s == DFFD_ERR_DEGENERATE)  // what remains: a camera (the model's size was checked above)
        return fail(cmd, kExitGeometry, args.get("--cameras") + ": a camera has the model's centre behind it or "
                                                                "cannot see the model");
    if (s == DFFD_ERR_NUMERIC)
        return fail(cmd, kExitNumeric, "fit: numeric failure: the normal equations could not be solved or the "
                                       "fitted model is not finite (try a larger --lambda)");
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("fit: ") + dffd_status_str(s));
    {
        // The report's figures go into JSON, which has no NaN: a fit whose own figures are not
        // finite has failed, whatever its vertices.
        bool finite = std::isfinite(rep.median_final) && std::isfinite(rep.rms_final) && std::isfinite(rep.cost_final);
        for (uint32_t i = 0; i < rep.iterations; ++i) {
            const dffd_fit_iteration& it = rep.it[i];
            finite = finite && std::isfinite(it.median_distance) && std::isfinite(it.rms_distance) &&
                     std::isfinite(it.cost_before) && std::isfinite(it.cost_after);
        }
        if (!finite) return fail(cmd, kExitNumeric, "fit: numeric failure: a distance or cost is not finite");
    }
    if (rep.degenerate_control_facets)
        std::fprintf(stderr, "dffd fit: %s: %u zero-area control facets skipped by the regulariser (the first: %u)\n",
                     control_path.c_str(), rep.degenerate_control_facets, rep.first_degenerate_facet);

    dffd_io::Mesh out;
    out.xyz = fitted;
    out.tri = model.tri;
    // The mesh and the report are staged and committed together.
    Outputs outs(cmd);
    if (!dffd_io::write_mesh(outs.stage(out_path), out, err)) return outs.fail(err);
    double truth_before = -1, truth_after = -1;
    if (args.has("--truth")) {
        truth_before = rms_distance(model.xyz, truth.xyz);
        truth_after = rms_distance(fitted, truth.xyz);
    }
    if (args.has("--report")) {
        char buf[512];
        std::string j = "{\n  \"format\": \"dffd fit report 1\",\n";
        j += "  \"model\": \"" + json_escape(model_path) + "\",\n  \"control\": \"" + json_escape(control_path) +
             "\",\n  \"points\": \"" + json_escape(points_path) + "\",\n";
        std::snprintf(buf, sizeof buf,
                      "  \"vertices\": %u,\n  \"controls\": %u,\n  \"observations\": %u,\n  \"observations2d\": %zu,\n"
                      "  \"lambda\": %.17g,\n  \"weights\": \"%s\",\n  \"weight2d\": %.17g,\n  \"scale\": %.17g,\n"
                      "  \"freeze_s\": %.6f,\n  \"fit_s\": %.6f,\n  \"degenerate_control_facets\": %u,\n",
                      n, b.n_controls, np, obs.size(), opt.lambda, weights.c_str(), opt.weight2d, rep.scale, freeze_s,
                      fit_s, rep.degenerate_control_facets);
        j += buf;
        j += "  \"iterations\": [";
        for (uint32_t i = 0; i < rep.iterations; ++i) {
            const dffd_fit_iteration& it = rep.it[i];
            std::snprintf(buf, sizeof buf,
                          "%s\n    {\"iteration\": %u, \"median_distance\": %.17g, \"rms_distance\": %.17g, "
                          "\"cost_before\": %.17g, \"cost_after\": %.17g, \"lm_steps\": %u, \"lm_accepted\": %u, "
                          "\"termination\": \"%s\", \"seconds\": %.6f, \"attach_s\": %.6f, \"assemble_s\": %.6f, "
                          "\"solve_s\": %.6f}",
                          i ? "," : "", i + 1, it.median_distance, it.rms_distance, it.cost_before, it.cost_after,
                          it.lm_steps, it.lm_accepted, termination_name(it.termination),
                          i < prog.seconds.size() ? prog.seconds[i] : 0.0, it.attach_seconds, it.assemble_seconds,
                          it.solve_seconds);
            j += buf;
        }
        std::snprintf(buf, sizeof buf,
                      "\n  ],\n  \"final\": {\"median_distance\": %.17g, \"rms_distance\": %.17g, \"cost\": %.17g, "
                      "\"attach_s\": %.6f}",
                      rep.median_final, rep.rms_final, rep.cost_final, rep.final_attach_seconds);
        j += buf;
        if (truth_before >= 0) {
            std::snprintf(buf, sizeof buf, ",\n  \"truth\": {\"rms_before\": %.17g, \"rms_after\": %.17g}", truth_before,
                          truth_after);
            j += buf;
        }
        j += "\n}\n";
        if (!dffd_io::write_text(outs.stage(args.get("--report")), j, err)) return outs.fail(err);
    }
    if (args.has("--save-binding")) {
        std::vector<unsigned char> bytes(dffd_binding_serialized_size(&b));
        size_t saved = 0;
        s = dffd_binding_save(&b, bytes.data(), bytes.size(), &saved);
        if (s != DFFD_OK) return fail(cmd, exit_code_for(s), std::string("saving the binding: ") + dffd_status_str(s));
        if (!dffd_io::write_file(outs.stage(args.get("--save-binding")), bytes.data(), saved, err))
            return outs.fail(err);
    }
    if (args.has("--displacements")) {
        // Every control vertex (they read back to the same doubles); the corners are left out: the
        // fit keeps them fixed, and deform leaves unlisted ones put.
        const std::vector<std::string> comments = {
            "dffd fit: control displacements, 'i dx dy dz' (dffd deform --displacements)",
            "controls 0.." + std::to_string(b.n_mesh_controls - 1) + " are the vertices of " + control_path +
                "; the box corners that follow stay fixed"};
        if (!dffd_io::write_displacements(outs.stage(args.get("--displacements")), dP.data(), b.n_mesh_controls,
                                          comments, err))
            return outs.fail(err);
    }
    if (const int rc = outs.commit(); rc != kExitOk) return rc;
    if (args.has("--stats")) {
        std::fprintf(stderr,
                     "fit: vertices=%u controls=%u observations=%u iterations=%u freeze_s=%.6f fit_s=%.6f "
                     "median_initial=%.6g median_final=%.6g rms_initial=%.6g rms_final=%.6g observations2d=%zu "
                     "lambda=%g arena_bytes=%zu threads=%u",
                     n, b.n_controls, np, rep.iterations, freeze_s, fit_s,
                     rep.iterations ? rep.it[0].median_distance : rep.median_final, rep.median_final,
                     rep.iterations ? rep.it[0].rms_distance : rep.rms_final, rep.rms_final, obs.size(), opt.lambda,
                     fa.high_water, pool.workers());
        double attach_s = rep.final_attach_seconds, assemble_s = 0, solve_s = 0;
        for (uint32_t i = 0; i < rep.iterations; ++i) {
            attach_s += rep.it[i].attach_seconds;
            assemble_s += rep.it[i].assemble_seconds;
            solve_s += rep.it[i].solve_seconds;
        }
        std::fprintf(stderr, " attach_s=%.6f assemble_s=%.6f solve_s=%.6f heap_allocs_after_init=%llu", attach_s,
                     assemble_s, solve_s, (unsigned long long)heap_after_init);
        if (truth_before >= 0) std::fprintf(stderr, " truth_rms_before=%.6g truth_rms_after=%.6g", truth_before, truth_after);
        std::fputc('\n', stderr);
    }
    return kExitOk;
}

}  // namespace dffd_cli
