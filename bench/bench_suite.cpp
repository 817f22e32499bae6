// The accuracy suite: the generic head fitted to shapes it was not made from, judged on the
// surface the data covers. One CSV per target shape on stdout (tools/run.sh bench writes them as
// bench/results/accuracy_<shape>.csv; bench_report tabulates them in summary.md).
//
//   bench_suite --shape NAME [--sizes 1000,10000,100000] [--methods paper,default] [--quick] [--dump DIR]
//               [--scans noisy,clean,inliers] [--model-split]
//
// --scans: the kinds of scan at each size (default noisy; the warps add a clean one): clean has
// no noise and no outliers, inliers the noise without outliers (the back is missing in all).
// What a method reaches when the data are better than the suite's: ceilings for its figures.
// --model-split fits the generic head with every triangle split into four (the same surface,
// 4 times the triangles; not with the warps, whose truth is per vertex of the generic head): how
// much of a shape's error is the model's own resolution.
// --dump DIR writes, per scan, the target (target.obj), the scan (scan_N.xyz), the start
// (start_N.obj) and each method's last fit (fit_N_METHOD.obj), to look at.
//
// Targets (data/, data/PROVENANCE.md), each brought into the generic head's frame (y up, the
// face toward -x) by a fixed rotation, then scaled and moved to the generic head's bounding box:
//   warp       the generic head under synth's smooth warp (two waves and a bump, 0.03 L): not a DFFD
//   bumps      the generic head under four Gaussian bumps (0.04 L, width 0.2 L): not a DFFD either
//   head_man   a man's head cut from a whole-body model (ears included, open at the neck)
//   lion_head  a lion's head
//   devil      a bald mannequin head with horns and a third eye
//   nefertiti  a low-poly face mask
// Scans: `dffd synth`'s kind without the warp or the misalignment (the warps above are the
// truth's): uniform samples on the target, Gaussian noise 0.005 L, the back (+x) missing, 20%
// outliers in the box; the first N of a fixed shuffle, N = 10^3, 10^4, 10^5; and, for the warps, a
// clean scan of 10^4 points (no noise, no outliers). The start: the generic head itself for the
// warps (no misalignment); for the other shapes the generic head moved by the similarity that
// takes its five landmarks (the paper's picks: outer eye corners, nose tip, mouth corners;
// data/landmarks/*.pp) onto the target's. The control mesh: 60 vertices simplified from the
// start (dffd_simplify), as in the demo.
//
// Metrics, after each outer iteration (0: the start), L the start's bounding-box diagonal:
//   surf_mean, surf_p95  the symmetric surface distance over the region the data covers
//                        (surface_metrics.h: 20000 samples on each surface), over L
//   vertex_rms           for the warps: the RMS distance of the vertices to the truth's, over L
//   vertex_rms_covered   the same over the vertices whose truth lies in the covered region
//   inverted             model triangles whose normal turned by more than 90 degrees
//   median               the fit's median data-to-model distance, over L
//   seconds              the fit's wall time for that many iterations (its own untraced run), at
//                        3 and 10 iterations
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "bench_common.h"
#include "dffd/align.h"
#include "dffd/fit.h"
#include "dffd/levels.h"
#include "dffd/problem.h"
#include "fit_problem.h"
#include "surface_metrics.h"
#include "dffd/io/file.h"
#include "dffd/synth/synth.h"

namespace {

struct Target {
    std::string name;
    dffd_io::Mesh mesh;           // in the generic head's frame
    std::vector<double> truth;    // warps: the generic head's vertices moved (empty otherwise)
    uint32_t landmarks[5] = {0, 0, 0, 0, 0};  // real shapes: the five picks' vertices
};

// The paper's five picks (outer eye corners, nose tip, mouth corners), as vertex indices; the
// same points as data/landmarks/*.pp.
const uint32_t kGenericLandmarks[5] = {444, 533, 800, 611, 703};

void bbox(const std::vector<double>& xyz, double lo[3], double hi[3]) {
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = xyz[a];
    for (size_t i = 0; i < xyz.size(); i += 3)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], xyz[i + a]);
            hi[a] = std::max(hi[a], xyz[i + a]);
        }
}
double diagonal(const std::vector<double>& xyz) {
    double lo[3], hi[3];
    bbox(xyz, lo, hi);
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

// Four Gaussian bumps at fixed places of the box (normalised coordinates), fixed directions.
void bumps_warp(const double c[3], double L, const double p[3], double out[3]) {
    static const double kCentre[4][3] = {{-0.3, 0.1, 0.0}, {-0.1, 0.3, 0.15}, {0.0, -0.2, -0.2}, {-0.2, -0.05, 0.25}};
    static const double kDir[4][3] = {{-0.8, 0.2, 0.1}, {0.3, 0.9, -0.3}, {0.2, -0.4, 0.9}, {-0.5, 0.5, 0.7}};
    const double x[3] = {(p[0] - c[0]) / L, (p[1] - c[1]) / L, (p[2] - c[2]) / L};
    for (int a = 0; a < 3; ++a) out[a] = p[a];
    for (int k = 0; k < 4; ++k) {
        double r2 = 0, n2 = 0;
        for (int a = 0; a < 3; ++a) {
            r2 += (x[a] - kCentre[k][a]) * (x[a] - kCentre[k][a]);
            n2 += kDir[k][a] * kDir[k][a];
        }
        const double g = 0.04 * std::exp(-r2 / (2 * 0.2 * 0.2)) / std::sqrt(n2);
        for (int a = 0; a < 3; ++a) out[a] += L * g * kDir[k][a];
    }
}

// The target shape in the generic head's frame.
bool make_target(const std::string& name, const dffd_io::Mesh& generic, Target& t, std::string& err) {
    t.name = name;
    double lo[3], hi[3], c[3];
    bbox(generic.xyz, lo, hi);
    for (int a = 0; a < 3; ++a) c[a] = 0.5 * (lo[a] + hi[a]);
    const double L = diagonal(generic.xyz);
    if (name == "warp" || name == "bumps") {
        t.mesh = generic;
        for (size_t i = 0; i < generic.xyz.size(); i += 3) {
            if (name == "warp")
                dffd_synth::synth_warp(c, L, 0.03, &generic.xyz[i], &t.mesh.xyz[i]);
            else
                bumps_warp(c, L, &generic.xyz[i], &t.mesh.xyz[i]);
        }
        t.truth = t.mesh.xyz;
        return true;
    }
    // Real shapes: file, and the rotation taking it to y up with the face toward -x (rows).
    struct Source {
        const char* name;
        const char* file;
        int axis[3];  // new coordinate a = sign * old coordinate |axis[a]| - 1
        uint32_t landmarks[5];
    };
    static const Source kSources[] = {{"head_man", "head_man.obj", {2, 3, 1}, {715, 2987, 1994, 1083, 2655}},
                                      {"lion_head", "lion_head.obj", {-3, 2, 1}, {839, 6448, 7588, 3000, 7601}},
                                      {"devil", "mannequin_devil.off", {2, 3, 1}, {3256, 5229, 4236, 9061, 8782}},
                                      {"nefertiti", "face_nefertiti.obj", {-3, 2, 1}, {114, 215, 87, 59, 258}}};
    const Source* src = nullptr;
    for (const Source& s : kSources)
        if (name == s.name) src = &s;
    if (!src) {
        err = "unknown shape '" + name + "'";
        return false;
    }
    if (!dffd_io::read_mesh(std::string(DFFD_BENCH_DATA_DIR) + "/" + src->file, t.mesh, err)) return false;
    for (int k = 0; k < 5; ++k) {
        t.landmarks[k] = src->landmarks[k];
        if (t.landmarks[k] >= t.mesh.vertex_count()) {
            err = std::string(src->file) + ": landmark vertex out of range";
            return false;
        }
    }
    std::vector<double>& x = t.mesh.xyz;
    for (size_t i = 0; i < x.size(); i += 3) {
        const double p[3] = {x[i], x[i + 1], x[i + 2]};
        for (int a = 0; a < 3; ++a) {
            const int k = std::abs(src->axis[a]) - 1;
            x[i + a] = src->axis[a] < 0 ? -p[k] : p[k];
        }
    }
    double tlo[3], thi[3], tc[3];
    bbox(x, tlo, thi);
    for (int a = 0; a < 3; ++a) tc[a] = 0.5 * (tlo[a] + thi[a]);
    const double s = L / diagonal(x);
    for (size_t i = 0; i < x.size(); i += 3)
        for (int a = 0; a < 3; ++a) x[i + a] = c[a] + s * (x[i + a] - tc[a]);
    return true;
}

// A scan of the target: the first n points of a fixed shuffle of synth's samples.
// A scan of kind "noisy" (synth's noise and outliers), "clean" (neither) or "inliers" (the
// noise, no outliers).
bool make_scan(const Target& t, uint32_t n, const std::string& kind, std::vector<double>& scan, std::string& err) {
    dffd_synth::SynthOptions o;
    o.warp = 0;
    o.misalign = false;
    if (kind != "noisy") o.outliers = 0;
    if (kind == "clean") o.noise = 0;
    o.seed = 11;
    o.points = (uint32_t)std::ceil(n / (0.5 * (1 + o.outliers))) + 1000;
    dffd_synth::SynthResult r;
    for (;;) {
        if (!dffd_synth::synth_scan(t.mesh, o, r, err)) return false;
        if (r.scan.size() / 3 >= n) break;
        o.points *= 2;
    }
    const size_t np = r.scan.size() / 3;
    uint64_t x = 987654321;
    for (size_t i = np - 1; i > 0; --i) {
        uint64_t z = (x += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        z ^= z >> 31;
        const size_t j = (size_t)(z % (i + 1));
        for (int k = 0; k < 3; ++k) std::swap(r.scan[3 * i + k], r.scan[3 * j + k]);
    }
    scan.assign(r.scan.begin(), r.scan.begin() + 3 * (size_t)n);
    return true;
}

// The generic head brought onto the target as the paper does it: the similarity that takes its
// five picks onto the target's (Horn's closed form with the scale). A rigid ICP to the scan from
// there was tried and dropped: on shapes this different it slides to another pose (the lion's
// start went from 1.3% to 3.4% of L in mean surface distance after 3 iterations of the fit).
bool align_to(const dffd_io::Mesh& generic, const Target& t, dffd_io::Mesh& out, std::string& err) {
    double a[15], b[15];
    for (int k = 0; k < 5; ++k)
        for (int c = 0; c < 3; ++c) {
            a[3 * k + c] = generic.xyz[3 * (size_t)kGenericLandmarks[k] + c];
            b[3 * k + c] = t.mesh.xyz[3 * (size_t)t.landmarks[k] + c];
        }
    dffd_similarity T;
    dffd_status st = dffd_align_landmarks(a, b, nullptr, 5, 1, &T, nullptr);
    if (st != DFFD_OK) {
        err = std::string("landmarks: ") + dffd_status_str(st);
        return false;
    }
    out = generic;
    dffd_similarity_apply_points(&T, generic.xyz.data(), (uint32_t)generic.vertex_count(), out.xyz.data());
    return true;
}

// A method: KERNEL[:LAMBDA|auto][:lf=LAMBDA_FINAL][:levels=N1/N2/..][:its=I1/I2/..][:allow|:guard|:stiff]
// [:more=N][:drop=X][:motion=X][:mad=C][:floor=F][:iso=F][:isok=K]
// (the fold guard: none, halved steps, or the default stiffening), or
// "paper" (exp:1:allow:iso=0, one level, 3 iterations: the paper's method) or "default" (dffd fit's defaults:
// the core's kernel, dffd_levels_default's levels and iterations, dffd_fit_lambda_default's
// lambda). "auto" lambda: dffd_fit_lambda_default of the scan's size. With levels, a coarse-to-fine fit
// (dffd/levels.h): level 0 is the suite's control mesh when N1 is its size, else automatic; each
// level runs I iterations (default: the defaults' iterations).
struct Method {
    std::string name;
    uint32_t kernel = DFFD_FIT_KERNEL_EXP;
    double lambda = 1.0;
    double lambda_final = 0.0;
    std::vector<uint32_t> levels;
    std::vector<uint32_t> its;  // per level (one value: every level)
    int folds = DFFD_FIT_FOLDS_LOCAL;  // dffd_fit_folds (parse_method sets the core's default; the paper: ALLOW)
    bool auto_lambda = false;   // dffd_fit_lambda_default of the scan's size
    bool auto_levels = false;   // dffd_levels_default of the control mesh
    uint32_t refine = DFFD_LEVELS_SIMPLIFY;  // :sub for DFFD_LEVELS_SUBDIVIDE
    double mad = 0, floor = -1;              // :mad=C, :floor=F (the robust kernel's; default: the core's)
    uint32_t more = 0;                       // :more=N, more_iterations (default: 0; 'default': dffd fit's)
    double drop = -1;                        // :drop=X, more_min_drop (default: the core's)
    double motion = -1;                      // :motion=X, more_min_motion (default: the core's)
    double iso = -1;                         // :iso=F, isolated_factor (default: the core's; 0: off)
    uint32_t isok = 0;                       // :isok=K, isolated_k (default: the core's)
};

bool parse_method(const std::string& name, Method& m, std::string& err) {
    m = Method{};
    m.name = name;
    dffd_fit_options d;
    dffd_fit_options_default(&d);
    m.folds = d.fold_guard;
    std::vector<std::string> tok;
    for (size_t p = 0; p <= name.size();) {
        const size_t q = std::min(name.find(':', p), name.size());
        tok.push_back(name.substr(p, q - p));
        p = q + 1;
    }
    if (tok[0] == "paper") {
        m.kernel = DFFD_FIT_KERNEL_EXP;
        m.lambda = 1.0;
        m.folds = DFFD_FIT_FOLDS_ALLOW;
        m.iso = 0.0;  // every attractor attached
    } else if (tok[0] == "default") {  // dffd fit's defaults: the core's kernel, levels and lambda
        m.kernel = d.kernel;
        m.lambda_final = d.lambda_final;
        m.auto_lambda = true;
        m.auto_levels = true;
        m.more = DFFD_LEVELS_MORE_ITERATIONS;
    } else if (tok[0] == "none" || tok[0] == "exp" || tok[0] == "robust") {
        m.kernel = tok[0] == "none" ? DFFD_FIT_KERNEL_NONE : tok[0] == "exp" ? DFFD_FIT_KERNEL_EXP : DFFD_FIT_KERNEL_ROBUST;
    } else {
        err = "unknown method '" + name + "'";
        return false;
    }
    for (size_t k = 1; k < tok.size(); ++k) {
        const std::string& t = tok[k];
        std::string v = t.substr(t.find('=') + 1);
        std::replace(v.begin(), v.end(), '/', ',');
        if (t.rfind("levels=", 0) == 0) m.levels = bench::parse_list(v.c_str());
        else if (t.rfind("its=", 0) == 0) m.its = bench::parse_list(v.c_str());
        else if (t.rfind("lf=", 0) == 0) m.lambda_final = std::atof(v.c_str());
        else if (t == "guard") m.folds = DFFD_FIT_FOLDS_HALVE;
        else if (t == "stiff") m.folds = DFFD_FIT_FOLDS_STIFFEN;
        else if (t == "allow") m.folds = DFFD_FIT_FOLDS_ALLOW;
        else if (t == "local") m.folds = DFFD_FIT_FOLDS_LOCAL;
        else if (t == "sub") m.refine = DFFD_LEVELS_SUBDIVIDE;
        else if (t.rfind("mad=", 0) == 0) m.mad = std::atof(v.c_str());
        else if (t.rfind("more=", 0) == 0) m.more = (uint32_t)std::atoi(v.c_str());
        else if (t.rfind("drop=", 0) == 0) m.drop = std::atof(v.c_str());
        else if (t.rfind("motion=", 0) == 0) m.motion = std::atof(v.c_str());
        else if (t.rfind("floor=", 0) == 0) m.floor = std::atof(v.c_str());
        else if (t.rfind("iso=", 0) == 0) m.iso = std::atof(v.c_str());
        else if (t.rfind("isok=", 0) == 0) m.isok = (uint32_t)std::atoi(v.c_str());
        else if (k == 1 && t == "auto") m.auto_lambda = true;
        else if (k == 1) {
            const std::vector<double> l = bench::parse_doubles(t.c_str());
            if (l.size() != 1) {
                err = "bad lambda in method '" + name + "'";
                return false;
            }
            m.lambda = l[0];
        } else {
            err = "bad option '" + t + "' in method '" + name + "'";
            return false;
        }
    }
    if (m.levels.size() > DFFD_LEVELS_MAX) {
        err = "too many levels in '" + name + "'";
        return false;
    }
    return true;
}

void method_options(const Method& m, uint32_t iterations, dffd_fit_options& o) {
    dffd_fit_options_default(&o);
    o.lambda = m.lambda;
    o.kernel = m.kernel;
    o.lambda_final = m.lambda_final;
    o.iterations = iterations;
    o.fold_guard = m.folds;
    if (m.mad > 0) o.robust_mad_factor = m.mad;
    if (m.floor >= 0) o.robust_floor = m.floor;
    o.more_iterations = m.more;
    if (m.drop >= 0) o.more_min_drop = m.drop;
    if (m.motion >= 0) o.more_min_motion = m.motion;
    if (m.iso >= 0) o.isolated_factor = m.iso;
    if (m.isok > 0) o.isolated_k = m.isok;
}

// One fit: the model, its control mesh, the scan. With a trace, the vertices after every
// iteration.
struct Fit {
    std::vector<unsigned char> mem;
    dffd_problem p;
    std::vector<std::vector<double>> trace;
    bool tracing = false;
    const dffd_io::Mesh* model = nullptr;
    std::vector<double> disp, verts;
};

void on_iteration(void* user, uint32_t, const dffd_fit_iteration*) {
    Fit* f = (Fit*)user;
    if (!f->tracing) return;
    std::vector<double> v;
    bench::fit_vertices(&f->p.fit, &f->p.binding, v);  // the state after this iteration's solve
    f->trace.push_back(v);
}

bool run_fit(Fit& f, const dffd_io::Mesh& model, const std::vector<double>& cxyz, const std::vector<uint32_t>& ctri,
             const std::vector<double>& scan, const Method& m, uint32_t iterations, bool trace, double& seconds,
             dffd_fit_report& rep, std::string& err) {
    const uint32_t n = (uint32_t)(scan.size() / 3), mc = (uint32_t)(cxyz.size() / 3);
    dffd_problem_limits pl{};
    pl.max_vertices = (uint32_t)model.vertex_count();
    pl.max_triangles = (uint32_t)model.triangle_count();
    pl.max_controls = mc;
    pl.max_control_triangles = (uint32_t)(ctri.size() / 3);
    pl.max_observations = n;
    pl.max_workers = 1;
    const size_t bytes = dffd_problem_size(&pl);
    if (f.mem.size() < bytes + DFFD_ARENA_ALIGN) f.mem.assign(bytes + DFFD_ARENA_ALIGN, 0);
    f.trace.clear();
    f.tracing = trace;
    f.model = &model;
    const double t0 = bench::now();
    dffd_arena a;
    dffd_arena_init(&a, f.mem.data(), f.mem.size());
    dffd_status st = dffd_problem_init(&f.p, &a, &pl);
    if (st == DFFD_OK)
        st = dffd_freeze(&f.p.binding, &f.p.sibson, model.xyz.data(), pl.max_vertices, model.tri.data(),
                         pl.max_triangles, cxyz.data(), mc, nullptr, nullptr);
    dffd_fit_options o;
    method_options(m, iterations, o);
    o.progress = on_iteration;
    o.progress_user = &f;
    f.disp.assign(3 * (size_t)f.p.binding.n_controls + 24, 0.0);
    f.verts.assign(model.xyz.size(), 0.0);
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = scan.data();
    data.n_points = n;
    if (st == DFFD_OK)
        st = dffd_fit_run(&f.p.fit, &f.p.binding, ctri.data(), pl.max_control_triangles, &data, &o, f.disp.data(),
                          f.verts.data(), &rep);
    seconds = bench::now() - t0;
    if (st != DFFD_OK) {
        err = std::string("fit (") + m.name + "): " + dffd_status_str(st);
        return false;
    }
    return true;
}

// A coarse-to-fine fit (dffd_levels): the vertices after each level in trace, the outer iterations
// run up to each level in its, the whole run's time (simplifications, freezes and fits). The run
// with the first n levels stands for level n of the whole run: its last level adds no iteration
// (dffd_levels adds them at the last level only), except in the whole run itself.
bool run_levels(std::vector<unsigned char>& mem, const dffd_io::Mesh& model, const std::vector<double>& cxyz,
                const std::vector<uint32_t>& ctri, const std::vector<double>& scan, const Method& m,
                std::vector<std::vector<double>>& trace, std::vector<uint32_t>& its, double& seconds, std::string& err) {
    trace.clear();
    its.clear();
    dffd_fit_options o;
    method_options(m, 3, o);
    std::vector<uint32_t> per(m.levels.size(), 3);
    for (size_t k = 0; k < per.size(); ++k)
        if (!m.its.empty()) per[k] = m.its[k < m.its.size() ? k : m.its.size() - 1];
    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = scan.data();
    data.n_points = (uint32_t)(scan.size() / 3);
    const uint32_t mc = (uint32_t)(cxyz.size() / 3);
    std::vector<double> out(model.xyz.size());
    dffd_levels_report rep;
    const double t0 = bench::now();
    for (size_t n = 1; n <= m.levels.size(); ++n) {  // the run with the first n levels
        dffd_levels_limits l{};
        l.max_vertices = (uint32_t)model.vertex_count();
        l.max_triangles = (uint32_t)model.triangle_count();
        l.n_levels = (uint32_t)n;
        for (size_t k = 0; k < n; ++k) l.controls[k] = m.levels[k];
        l.max_observations = data.n_points;
        l.max_workers = 1;
        l.refine = m.refine;
        const size_t bytes = dffd_levels_size(&l);
        if (!bytes) {
            err = "levels: invalid limits";
            return false;
        }
        if (mem.size() < bytes + DFFD_ARENA_ALIGN) mem.assign(bytes + DFFD_ARENA_ALIGN, 0);
        const double t1 = bench::now();
        dffd_arena a;
        dffd_arena_init(&a, mem.data(), mem.size());
        dffd_levels lv;
        const bool given = m.levels[0] == mc;
        dffd_status st = dffd_levels_init(&lv, &a, &l);
        dffd_fit_options on = o;
        if (n < m.levels.size()) on.more_iterations = 0;
        if (st == DFFD_OK)
            st = dffd_levels_run(&lv, model.xyz.data(), l.max_vertices, model.tri.data(), l.max_triangles,
                                 given ? cxyz.data() : nullptr, given ? mc : 0, given ? ctri.data() : nullptr,
                                 given ? (uint32_t)(ctri.size() / 3) : 0, &data, &on, per.data(), nullptr, out.data(),
                                 &rep, nullptr);
        if (st != DFFD_OK) {
            err = std::string("levels (") + m.name + "): " + dffd_status_str(st);
            return false;
        }
        if (n == m.levels.size()) seconds = bench::now() - t1;  // the whole run alone
        trace.push_back(out);
        uint32_t total = 0;
        for (size_t k = 0; k < n; ++k) total += rep.level[k].iterations;  // as run (added ones included)
        its.push_back(total);
    }
    (void)t0;
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    std::string shape;
    std::vector<uint32_t> sizes{1000, 10000, 100000};
    std::vector<std::string> methods{"paper", "default"};
    uint32_t samples = 20000, iterations = 10;
    std::string dump;
    uint32_t controls = 60;
    std::vector<std::string> kinds;  // --scans (empty: the suite's)
    bool model_split = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--shape") && i + 1 < argc) shape = argv[++i];
        else if (!std::strcmp(argv[i], "--sizes") && i + 1 < argc) sizes = bench::parse_list(argv[++i]);
        else if (!std::strcmp(argv[i], "--methods") && i + 1 < argc) {
            methods.clear();
            std::string s = argv[++i];
            for (size_t p = 0; p <= s.size();) {
                const size_t q = std::min(s.find(',', p), s.size());
                if (q > p) methods.push_back(s.substr(p, q - p));
                p = q + 1;
            }
        } else if (!std::strcmp(argv[i], "--controls") && i + 1 < argc) {
            controls = (uint32_t)std::atoi(argv[++i]);
        } else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc) {
            dump = argv[++i];
        } else if (!std::strcmp(argv[i], "--scans") && i + 1 < argc) {
            const std::string v = argv[++i];
            for (size_t p = 0; p <= v.size();) {
                const size_t q = std::min(v.find(',', p), v.size());
                const std::string k = v.substr(p, q - p);
                if (k != "noisy" && k != "clean" && k != "inliers") {
                    std::fprintf(stderr, "bench_suite: unknown scan kind '%s' (noisy, clean, inliers)\n", k.c_str());
                    return 2;
                }
                kinds.push_back(k);
                p = q + 1;
            }
        } else if (!std::strcmp(argv[i], "--model-split")) {
            model_split = true;
        } else if (!std::strcmp(argv[i], "--quick")) {
            sizes = {2000};
            samples = 4000;
            iterations = 4;
        } else {
            std::fprintf(stderr, "usage: %s --shape warp|bumps|head_man|lion_head|devil|nefertiti"
                                 " [--sizes n1,n2,...] [--methods paper,default] [--quick] [--dump DIR] [--scans K,..] [--model-split]\n",
                         argv[0]);
            return 2;
        }
    }
    if (shape.empty() || sizes.empty()) {
        std::fprintf(stderr, "bench_suite: --shape is required\n");
        return 2;
    }
    dffd_io::Mesh generic;
    std::string err;
    if (!dffd_io::read_mesh(DFFD_BENCH_DATA_DIR "/head_cgal.obj", generic, err)) {
        std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
        return 1;
    }
    Target t;
    if (!make_target(shape, generic, t, err)) {
        std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
        return 1;
    }
    const bool warp = !t.truth.empty();
    if (warp && model_split) {
        std::fprintf(stderr, "bench_suite: --model-split is not for the warps (their truth is per vertex)\n");
        return 2;
    }
    std::printf("%s\n", bench::header_line().c_str());
    if (model_split) std::printf("# --model-split: the model is the generic head with every triangle split into four\n");
    std::printf("# accuracy suite, shape %s: the generic head (1487 vertices, 60 controls) fitted to scans of it"
                " (noise 0.005 L, 20%% outliers, back missing; 'clean': no noise, no outliers; 'inliers': no outliers); L = the start's"
                " bounding-box diagonal; %u surface samples each way\n",
                shape.c_str(), samples);
    std::printf("# method paper: lambda 1, weights exp (the paper's); default: dffd fit's defaults\n");
    std::printf("shape,scan,points,method,iteration,surf_mean_over_L,surf_p95_over_L,vertex_rms_over_L,"
                "vertex_rms_covered_over_L,inverted,"
                "median_over_L,seconds,surf_target_over_L,surf_model_over_L\n");
    std::fflush(stdout);

    bench::Surface target;
    if (!target.build(t.mesh.xyz, t.mesh.tri, err)) {
        std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
        return 1;
    }
    double tlo[3], thi[3];
    bbox(t.mesh.xyz, tlo, thi);
    const double cut = 0.5 * (tlo[0] + thi[0]) + 0.05 * diagonal(t.mesh.xyz);  // synth's missing back
    const std::function<bool(const double*)> covered = [cut](const double* p) { return p[0] <= cut; };

    struct Scan {
        std::string kind;
        uint32_t n;
    };
    std::vector<Scan> scans;
    if (kinds.empty()) {
        for (uint32_t n : sizes) scans.push_back({"noisy", n});
        if (warp) scans.push_back({"clean", sizes.size() > 1 ? 10000u : sizes[0]});
    } else {
        for (const std::string& k : kinds)
            for (uint32_t n : sizes) scans.push_back({k, n});
    }
    Fit fit;
    for (const Scan& sc : scans) {
        std::vector<double> scan;
        if (!make_scan(t, sc.n, sc.kind, scan, err)) {
            std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
            return 1;
        }
        dffd_io::Mesh start;
        if (warp)
            start = generic;
        else if (!align_to(generic, t, start, err)) {
            std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
            return 1;
        }
        if (model_split) start = bench::subdivide(start);  // every triangle split into four
        const double L = diagonal(start.xyz);
        const std::string tag = sc.kind + "_" + std::to_string(sc.n);
        auto write = [&](std::string file, const std::vector<double>& xyz, bool faces) {
            if (dump.empty()) return;
            std::replace(file.begin(), file.end(), '/', '-');  // a method's level list
            dffd_io::Mesh m;
            m.xyz = xyz;
            if (faces) m.tri = start.tri;
            std::string e;
            std::string text;
            char line[96];
            if (!faces)
                for (size_t i = 0; i < xyz.size(); i += 3) {
                    std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", xyz[i], xyz[i + 1], xyz[i + 2]);
                    text += line;
                }
            if (!(faces ? dffd_io::write_obj(dump + "/" + file, m, e) : dffd_io::write_text(dump + "/" + file, text, e)))
                std::fprintf(stderr, "bench_suite: %s\n", e.c_str());
        };
        if (!dump.empty()) {
            std::string e;
            dffd_io::write_obj(dump + "/target.obj", t.mesh, e);
        }
        write("scan_" + tag + ".xyz", scan, false);
        write("start_" + tag + ".obj", start.xyz, true);
        std::vector<double> cxyz;
        std::vector<uint32_t> ctri;
        if (!bench::control_mesh(start, controls, cxyz, ctri, err)) {
            std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
            return 1;
        }
        // mean_t, mean_m: each direction's mean alone (target -> model: high where the target has
        // parts the model lacks, such as the man's ears; model -> target: the model's own excess).
        auto measure = [&](const std::vector<double>& v, double& mean, double& p95, double& vrms, double& vrms_c,
                           uint32_t& inv, double& mean_t, double& mean_m) {
            bench::Surface model;
            std::string e;
            if (!model.build(v, start.tri, e)) return false;
            const bench::SurfaceDistance d = bench::surface_distance(model, target, covered, samples, 5);
            mean = d.mean / L;
            p95 = d.p95 / L;
            mean_t = d.mean_target / L;
            mean_m = d.mean_model / L;
            vrms = vrms_c = NAN;
            if (warp) {  // every vertex, and those whose truth lies in the covered region
                double all = 0, in = 0;
                size_t nc = 0;
                for (size_t i = 0; i < v.size(); i += 3) {
                    double d2 = 0;
                    for (int a = 0; a < 3; ++a) d2 += (v[i + a] - t.truth[i + a]) * (v[i + a] - t.truth[i + a]);
                    all += d2;
                    if (covered(&t.truth[i])) in += d2, ++nc;
                }
                vrms = std::sqrt(all / (double)(v.size() / 3)) / L;
                vrms_c = nc ? std::sqrt(in / (double)nc) / L : NAN;
            }
            inv = bench::inverted_triangles(start.xyz, v, start.tri);
            return true;
        };
        for (const std::string& mname : methods) {
            if (mname == "floor") {
                // Not a fit: the target itself simplified to the model's vertex count (free
                // connectivity, QEM positions), judged like a fit. What a mesh of that size can
                // reach, roughly: the fitted head keeps the generic head's connectivity.
                std::vector<double> fx;
                std::vector<uint32_t> ft;
                const uint32_t nv = (uint32_t)start.vertex_count();
                if (t.mesh.vertex_count() > nv) {
                    if (!bench::control_mesh(t.mesh, nv, fx, ft, err)) {
                        std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
                        return 1;
                    }
                } else {
                    fx = t.mesh.xyz;
                    ft = t.mesh.tri;
                }
                bench::Surface fm;
                if (!fm.build(fx, ft, err)) {
                    std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
                    return 1;
                }
                const bench::SurfaceDistance d = bench::surface_distance(fm, target, covered, samples, 5);
                std::printf("%s,%s,%u,floor,0,%.6g,%.6g,,,0,,,%.6g,%.6g\n", shape.c_str(), sc.kind.c_str(), sc.n,
                            d.mean / L, d.p95 / L, d.mean_target / L, d.mean_model / L);
                std::fflush(stdout);
                continue;
            }
            Method m;
            if (!parse_method(mname, m, err)) {
                std::fprintf(stderr, "bench_suite: %s\n", err.c_str());
                return 2;
            }
            if (m.auto_lambda) m.lambda = dffd_fit_lambda_default(sc.n);
            if (m.auto_levels) {
                uint32_t lv[DFFD_LEVELS_MAX], its[DFFD_LEVELS_MAX];
                const uint32_t k = dffd_levels_default((uint32_t)start.vertex_count(), (uint32_t)(cxyz.size() / 3), lv, its,
                                                       &m.refine);
                m.levels.assign(lv, lv + k);
                if (m.its.empty()) m.its.assign(its, its + k);  // default:its=.. keeps its own
            }
            auto row = [&](uint32_t it, const std::vector<double>& v, double med, double secs) {
                double mean, p95, vrms, vrms_c, mean_t, mean_m;
                uint32_t inv;
                if (!measure(v, mean, p95, vrms, vrms_c, inv, mean_t, mean_m)) return false;
                char secs_s[32] = "", vr[32] = "", vc[32] = "", med_s[32] = "";
                if (secs == secs) std::snprintf(secs_s, sizeof secs_s, "%.5f", secs);
                if (warp) std::snprintf(vr, sizeof vr, "%.6g", vrms);
                if (warp) std::snprintf(vc, sizeof vc, "%.6g", vrms_c);
                if (med == med) std::snprintf(med_s, sizeof med_s, "%.6g", med);
                std::printf("%s,%s,%u,%s,%u,%.6g,%.6g,%s,%s,%u,%s,%s,%.6g,%.6g\n", shape.c_str(), sc.kind.c_str(), sc.n,
                            mname.c_str(), it, mean, p95, vr, vc, inv, med_s, secs_s, mean_t, mean_m);
                return true;
            };
            if (!m.levels.empty()) {
                std::vector<std::vector<double>> trace;
                std::vector<uint32_t> its;
                double secs = NAN;
                std::vector<unsigned char> lmem;
                if (!run_levels(lmem, start, cxyz, ctri, scan, m, trace, its, secs, err)) {
                    std::fprintf(stderr, "bench_suite: %s, %s %u: %s\n", shape.c_str(), sc.kind.c_str(), sc.n, err.c_str());
                    return 1;
                }
                write("fit_" + tag + "_" + mname + ".obj", trace.back(), true);
                if (!row(0, start.xyz, NAN, NAN)) return 1;
                for (size_t k = 0; k < trace.size(); ++k)
                    if (!row(its[k], trace[k], NAN, k + 1 == trace.size() ? secs : NAN)) return 1;
                std::fflush(stdout);
                continue;
            }
            double secs;
            dffd_fit_report rep;
            if (!run_fit(fit, start, cxyz, ctri, scan, m, iterations, true, secs, rep, err)) {
                std::fprintf(stderr, "bench_suite: %s, %s %u: %s\n", shape.c_str(), sc.kind.c_str(), sc.n, err.c_str());
                return 1;
            }
            const std::vector<std::vector<double>> trace = fit.trace;
            write("fit_" + tag + "_" + mname + ".obj", trace.back(), true);
            double timed[2] = {NAN, NAN};
            const uint32_t timed_its[2] = {3, iterations};
            for (int k = 0; k < 2; ++k) {
                if (timed_its[k] > iterations) continue;
                dffd_fit_report r2;
                if (!run_fit(fit, start, cxyz, ctri, scan, m, timed_its[k], false, timed[k], r2, err)) return 1;
            }
            for (uint32_t it = 0; it <= iterations; ++it) {
                const double med = (it < rep.iterations ? rep.it[it].median_distance : rep.median_final) / L;
                const double t_it = it == timed_its[0] ? timed[0] : it == timed_its[1] ? timed[1] : NAN;
                if (!row(it, it == 0 ? start.xyz : trace[it - 1], med, t_it)) return 1;
            }
            std::fflush(stdout);
        }
    }
    return 0;
}
