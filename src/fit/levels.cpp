// dffd: coarse-to-fine fits by levels of control meshes (include/dffd/levels.h).
#include "dffd/levels.h"

#include "../object.h"

#include <math.h>
#include <string.h>

#include <new>

#include "dffd/simplify.h"
#include "error.h"

// The working memory: the simplifier, a binding per level, the freeze's Sibson workspace, one fit
// sized for the largest level, and per level its control mesh and displacements; the current
// shape between levels.
struct dffd_levels_work {
    dffd_simplify simplify;
    dffd_binding binding[DFFD_LEVELS_MAX];
    dffd_sibson sibson;
    dffd_fit fit;
    double* control[DFFD_LEVELS_MAX];           // 3 per control-mesh vertex
    uint32_t* control_tri[DFFD_LEVELS_MAX];     // 3 per control triangle (at most the model's)
    uint32_t n_control_tri[DFFD_LEVELS_MAX];
    double* displacement[DFFD_LEVELS_MAX];      // 3 per control point (corners included)
    double* shape;                              // 3 per vertex: the shape a level is frozen to
    // Subdivision's scratch: per vertex the head of its list of edges to higher vertices, per
    // half-edge the next in the list, the other end and the edge's midpoint vertex.
    uint32_t* edge_head;
    uint32_t* edge_next;
    uint32_t* edge_other;
    uint32_t* edge_mid;
    uint32_t levels_run;
};

namespace {

const uint32_t kCorners = 8;
const uint64_t kDefaultEntriesPerVertex = 32;

uint32_t max_controls(const dffd_levels_limits* l) {
    uint32_t m = 0;
    for (uint32_t k = 0; k < l->n_levels; ++k) m = l->controls[k] > m ? l->controls[k] : m;
    return m;
}

bool valid(const dffd_levels_limits* l) {
    if (!l || l->max_vertices < 5 || l->max_triangles == 0 || l->n_levels == 0 || l->n_levels > DFFD_LEVELS_MAX)
        return false;
    for (uint32_t k = 0; k < l->n_levels; ++k)
        if (l->controls[k] < 4 || l->controls[k] > DFFD_FIT_MAX_CONTROLS - kCorners) return false;
    return l->refine <= DFFD_LEVELS_SUBDIVIDE;
}

dffd_binding_limits binding_limits(const dffd_levels_limits* l, uint32_t level) {
    const uint64_t e = l->max_entries ? l->max_entries : kDefaultEntriesPerVertex * l->max_vertices;
    dffd_binding_limits b{l->max_vertices, l->controls[level] + kCorners, e > UINT32_MAX ? UINT32_MAX : (uint32_t)e,
                          l->max_triangles};
    return b;
}

dffd_fit_limits fit_limits(const dffd_levels_limits* l) {
    dffd_fit_limits f{l->max_vertices, l->max_triangles, max_controls(l) + kCorners, l->max_triangles,
                      l->max_observations, l->max_observations2d, l->max_cameras, l->max_workers,
                      l->max_envelope_blocks, l->max_landmarks};
    return f;
}

dffd_sibson_limits sibson_limits(const dffd_levels_limits* l) {
    dffd_binding_limits b = binding_limits(l, 0);
    b.max_controls = max_controls(l) + kCorners;
    dffd_sibson_limits s;
    dffd_freeze_sibson_limits(&s, &b);
    return s;
}

// The levels' own arrays (control meshes, displacements, the shape), in this order.
dffd_status carve_arrays(dffd_levels_work* w, dffd_arena* a, const dffd_levels_limits* l) {
    void* p = nullptr;
    dffd_status st;
#define DFFD_CARVE(field, type, count)                                   \
    st = dffd_arena_carve(a, sizeof(type) * (size_t)(count), 8, &p);     \
    if (st != DFFD_OK) return st;                                        \
    field = (type*)p;
    for (uint32_t k = 0; k < l->n_levels; ++k) {
        DFFD_CARVE(w->control[k], double, 3 * (size_t)l->controls[k]);
        DFFD_CARVE(w->control_tri[k], uint32_t, 3 * (size_t)l->max_triangles);
        DFFD_CARVE(w->displacement[k], double, 3 * ((size_t)l->controls[k] + kCorners));
    }
    DFFD_CARVE(w->shape, double, 3 * (size_t)l->max_vertices);
    if (l->refine == DFFD_LEVELS_SUBDIVIDE) {
        DFFD_CARVE(w->edge_head, uint32_t, max_controls(l));
        DFFD_CARVE(w->edge_next, uint32_t, 3 * (size_t)l->max_triangles);
        DFFD_CARVE(w->edge_other, uint32_t, 3 * (size_t)l->max_triangles);
        DFFD_CARVE(w->edge_mid, uint32_t, 3 * (size_t)l->max_triangles);
    }
#undef DFFD_CARVE
    return DFFD_OK;
}

// Pads the arena to DFFD_ARENA_ALIGN, so that each part is laid out from an aligned base as its
// own size query assumes: the parts' sizes add up exactly.
dffd_status align_arena(dffd_arena* a) {
    void* unused = nullptr;
    return dffd_arena_carve(a, 0, DFFD_ARENA_ALIGN, &unused);
}

// The layout (src/object.h): the working struct, the levels' arrays, then the parts, each from an
// aligned base: the simplification, each level's binding, the Sibson object and the fit.
dffd_status levels_layout(dffd_levels* lv, dffd_arena* a, const dffd_levels_limits* l) {
    if (!valid(l)) return DFFD_ERR_INVALID_ARGUMENT;
    dffd::Carver carve(a);
    if ((carve.status = align_arena(a)) != DFFD_OK) return carve.status;
    dffd_levels_work scratch;
    dffd_levels_work* w = dffd::carve_work(carve, &scratch);
    if (!w) return carve.status;
    lv->work = w;
    dffd_status st = align_arena(a);
    if (st == DFFD_OK) st = carve_arrays(w, a, l);
    const dffd_simplify_limits sl{l->max_vertices, l->max_triangles};
    const dffd_sibson_limits sib = sibson_limits(l);
    const dffd_fit_limits fl = fit_limits(l);
    if (st == DFFD_OK) st = align_arena(a);
    if (st == DFFD_OK) st = dffd_simplify_init(&w->simplify, a, &sl);
    for (uint32_t k = 0; k < l->n_levels && st == DFFD_OK; ++k) {
        const dffd_binding_limits bl = binding_limits(l, k);
        st = align_arena(a);
        if (st == DFFD_OK) st = dffd_binding_init(&w->binding[k], a, &bl);
    }
    if (st == DFFD_OK) st = align_arena(a);
    if (st == DFFD_OK) st = dffd_sibson_init(&w->sibson, a, &sib);
    if (st == DFFD_OK) st = align_arena(a);
    if (st == DFFD_OK) st = dffd_fit_init(&w->fit, a, &fl);
    return st;
}

// Level k's control mesh from level k - 1's, fitted: its control points moved by their
// displacements, each triangle split into four at its edges' midpoints (orientation kept). The
// new vertices: the old ones, then one per edge in order of first use.
dffd_status subdivide(dffd_levels_work* w, const dffd_levels_limits& l, uint32_t k, uint32_t* m_out,
                      dffd_error* err) {
    const dffd_binding& pb = w->binding[k - 1];
    const uint32_t mp = pb.n_mesh_controls, ntp = w->n_control_tri[k - 1];
    const uint32_t* tp = w->control_tri[k - 1];
    double* x = w->control[k];
    if (mp > l.controls[k])
        return dffd::fail(err, DFFD_ERR_CAPACITY, "the subdivided control mesh has more vertices than the level's limit",
                          DFFD_ITEM_COUNT, mp, DFFD_ITEM_COUNT, l.controls[k]);
    if (4ull * ntp > l.max_triangles)
        return dffd::fail(err, DFFD_ERR_CAPACITY,
                          "the subdivided control mesh would have more triangles than the model (max_triangles)",
                          DFFD_ITEM_COUNT, 4ull * ntp, DFFD_ITEM_COUNT, l.max_triangles);
    for (uint32_t i = 0; i < mp; ++i)
        for (int a = 0; a < 3; ++a) x[3 * i + a] = pb.control_rest[3 * i + a] + w->displacement[k - 1][3 * i + a];
    for (uint32_t i = 0; i < mp; ++i) w->edge_head[i] = 0xffffffffu;
    uint32_t m = mp, half = 0;
    uint32_t* out = w->control_tri[k];
    for (uint32_t t = 0; t < ntp; ++t) {
        uint32_t mid[3];
        for (int e = 0; e < 3; ++e) {
            const uint32_t a0 = tp[3 * t + e], b0 = tp[3 * t + (e + 1) % 3];
            const uint32_t lo = a0 < b0 ? a0 : b0, hi = a0 < b0 ? b0 : a0;
            uint32_t h = w->edge_head[lo];
            while (h != 0xffffffffu && w->edge_other[h] != hi) h = w->edge_next[h];
            if (h == 0xffffffffu) {  // a new edge: its midpoint is a new control point
                if (m >= l.controls[k])
                    return dffd::fail(err, DFFD_ERR_CAPACITY,
                                      "the subdivided control mesh has more vertices than the level's limit",
                                      DFFD_ITEM_COUNT, m + 1ull, DFFD_ITEM_COUNT, l.controls[k]);
                h = half++;
                w->edge_other[h] = hi;
                w->edge_next[h] = w->edge_head[lo];
                w->edge_head[lo] = h;
                w->edge_mid[h] = m;
                for (int a = 0; a < 3; ++a) x[3 * (size_t)m + a] = 0.5 * (x[3 * (size_t)lo + a] + x[3 * (size_t)hi + a]);
                ++m;
            }
            mid[e] = w->edge_mid[h];
        }
        const uint32_t a = tp[3 * t], b = tp[3 * t + 1], c = tp[3 * t + 2];
        const uint32_t nt[12] = {a, mid[0], mid[2], mid[0], b, mid[1], mid[2], mid[1], c, mid[0], mid[1], mid[2]};
        for (int q = 0; q < 12; ++q) out[12 * (size_t)t + q] = nt[q];
    }
    w->n_control_tri[k] = 4 * ntp;
    *m_out = m;
    return DFFD_OK;
}

dffd_status run_levels(dffd_levels* lv, const double* model, uint32_t n_vertices, const uint32_t* triangles,
                            uint32_t n_triangles, const double* control, uint32_t n_control,
                            const uint32_t* control_triangles, uint32_t n_control_triangles,
                            const dffd_fit_data* data, const dffd_fit_options* options,
                            const uint32_t* iterations, const dffd_freeze_options* freeze, double* vertices,
                            dffd_levels_report* report, dffd_error* err) {
    if (!lv || !model || !triangles || !data || !vertices || !report) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(lv);
    if ((!control && n_control) || (!control_triangles && n_control_triangles)) return DFFD_ERR_INVALID_ARGUMENT;
    dffd_levels_work* w = lv->work;
    const dffd_levels_limits& l = lv->limits;
    memset(report, 0, sizeof *report);
    w->levels_run = 0;
    if (n_vertices > l.max_vertices || n_triangles > l.max_triangles)
        return dffd::fail(err, DFFD_ERR_CAPACITY, "the model exceeds the limits (max_vertices, max_triangles)");
    if (control && (n_control > l.controls[0] || n_control_triangles > l.max_triangles))
        return dffd::fail(err, DFFD_ERR_CAPACITY,
                          "the control mesh exceeds the limits (controls[0] vertices, max_triangles triangles)");
    dffd_fit_options defaults;
    dffd_fit_options_default(&defaults);
    const dffd_fit_options* o = options ? options : &defaults;
    memcpy(w->shape, model, sizeof(double) * 3 * (size_t)n_vertices);
    report->n_levels = 0;
    auto tick = [o]() { return o->clock ? o->clock(o->clock_user) : 0.0; };
    bool prev_skipped = false;  // the level before skipped its final pass
    for (uint32_t k = 0; k < l.n_levels; ++k) {
        const double t0 = tick();
        // The level's control mesh: the caller's (level 0), or simplified from the current shape.
        uint32_t m = 0;
        if (k == 0 && control) {
            m = n_control;
            memcpy(w->control[0], control, sizeof(double) * 3 * (size_t)m);
            memcpy(w->control_tri[0], control_triangles, sizeof(uint32_t) * 3 * (size_t)n_control_triangles);
            w->n_control_tri[0] = n_control_triangles;
        } else if (k > 0 && l.refine == DFFD_LEVELS_SUBDIVIDE) {
            const dffd_status st = subdivide(w, l, k, &m, err);
            if (st != DFFD_OK) return st;
        } else {
            dffd_simplify_options so;
            dffd_simplify_options_default(&so);
            so.target_vertices = l.controls[k];
            const dffd_status st =
                dffd_simplify_run(&w->simplify, w->shape, n_vertices, triangles, n_triangles, &so, err);
            if (st != DFFD_OK) return st;
            m = w->simplify.n_out_vertices;
            if (m > l.controls[k] || w->simplify.n_out_triangles > l.max_triangles)
                return dffd::fail(err, DFFD_ERR_CAPACITY, "the simplified control mesh exceeds the level's limits",
                                  DFFD_ITEM_COUNT, m, DFFD_ITEM_COUNT, l.controls[k]);
            memcpy(w->control[k], w->simplify.out_xyz, sizeof(double) * 3 * (size_t)m);
            memcpy(w->control_tri[k], w->simplify.out_tri, sizeof(uint32_t) * 3 * (size_t)w->simplify.n_out_triangles);
            w->n_control_tri[k] = w->simplify.n_out_triangles;
        }
        report->controls[k] = m;
        dffd_status st = dffd_freeze(&w->binding[k], &w->sibson, w->shape, n_vertices, triangles, n_triangles,
                                     w->control[k], m, freeze, err);
        if (st != DFFD_OK) return st;
        report->freeze_seconds[k] = tick() - t0;
        dffd_fit_options ok = *o;
        if (iterations) ok.iterations = iterations[k];
        if (!ok.fold_rest) ok.fold_rest = model;  // folds judged against the model as it came
        // A level followed by one that iterates needs no final pass of its own: the next level's
        // first attachment is to the same model (its binding's rest), and gives its figures.
        const bool next_iterates = k + 1 < l.n_levels && (iterations ? iterations[k + 1] : o->iterations) > 0;
        if (next_iterates) ok.final_figures = 0;
        ok.warm_start = k > 0;  // the same model triangles and data as the level before
        if (k + 1 < l.n_levels) ok.more_iterations = 0;  // at the last level only
        st = dffd_fit_run(&w->fit, &w->binding[k], w->control_tri[k], w->n_control_tri[k], data, &ok,
                          w->displacement[k], w->shape, &report->level[k]);
        if (st != DFFD_OK) return st;
        if (prev_skipped && report->level[k].iterations > 0) {
            dffd_fit_report& prev = report->level[k - 1];
            const dffd_fit_iteration& first = report->level[k].it[0];
            prev.median_final = first.median_distance;
            prev.rms_final = first.rms_distance;
            prev.mean_final = report->level[k].mean_start;
            prev.p90_final = report->level[k].p90_start;
            prev.p95_final = report->level[k].p95_start;
            prev.max_final = report->level[k].max_start;
            prev.landmark_rms_final = first.landmark_rms;
            prev.inverted_final = first.inverted;  // final_attach_seconds stays 0: no pass of its own
        }
        prev_skipped = next_iterates;
        w->levels_run = k + 1;
        report->n_levels = k + 1;
    }
    memcpy(vertices, w->shape, sizeof(double) * 3 * (size_t)n_vertices);
    return DFFD_OK;
}

}  // namespace

extern "C" {

size_t dffd_levels_size(const dffd_levels_limits* l) { return dffd::measure<dffd_levels>(l, levels_layout); }

dffd_status dffd_levels_init(dffd_levels* lv, dffd_arena* arena, const dffd_levels_limits* l) {
    return dffd::init(lv, arena, l, levels_layout);
}

dffd_status dffd_levels_run(dffd_levels* lv, const double* model, uint32_t n_vertices, const uint32_t* triangles,
                            uint32_t n_triangles, const double* control, uint32_t n_control,
                            const uint32_t* control_triangles, uint32_t n_control_triangles,
                            const dffd_fit_data* data, const dffd_fit_options* options,
                            const uint32_t* iterations, const dffd_freeze_options* freeze, double* vertices,
                            dffd_levels_report* report, dffd_error* err) {
    dffd::error_clear(err);
    return dffd::error_finish(err, run_levels(lv, model, n_vertices, triangles, n_triangles, control, n_control,
                                              control_triangles, n_control_triangles, data, options, iterations,
                                              freeze, vertices, report, err));
}

dffd_status dffd_levels_merged_limits(const dffd_levels* lv, dffd_binding_limits* limits) {
    if (!lv || !limits) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(lv);
    if (lv->work->levels_run == 0) return DFFD_ERR_STATE;
    const dffd_levels_work* w = lv->work;
    uint64_t controls = 0, entries = 0;
    for (uint32_t k = 0; k < w->levels_run; ++k) {
        controls += w->binding[k].n_controls;
        entries += w->binding[k].n_entries;
    }
    if (controls > UINT32_MAX || entries > UINT32_MAX) return DFFD_ERR_CAPACITY;
    limits->max_vertices = w->binding[0].n_vertices;
    limits->max_controls = (uint32_t)controls;
    limits->max_entries = (uint32_t)entries;
    limits->max_triangles = w->binding[0].n_triangles;
    return DFFD_OK;
}

dffd_status dffd_levels_merge(const dffd_levels* lv, dffd_binding* out) {
    if (!lv || !out) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(out);
    dffd_binding_limits need;
    const dffd_status st = dffd_levels_merged_limits(lv, &need);
    if (st != DFFD_OK) return st;
    if (need.max_vertices > out->limits.max_vertices || need.max_controls > out->limits.max_controls ||
        need.max_entries > out->limits.max_entries || need.max_triangles > out->limits.max_triangles)
        return DFFD_ERR_CAPACITY;
    const dffd_levels_work* w = lv->work;
    const dffd_binding& b0 = w->binding[0];
    const uint32_t L = w->levels_run, n = b0.n_vertices;
    // Rows: each vertex's entries of level 0, then level 1's (their columns moved past the
    // controls of the levels before), ...
    uint32_t e = 0;
    out->row_start[0] = 0;
    for (uint32_t k = 0; k < n; ++k) {
        uint32_t first = 0;
        for (uint32_t l = 0; l < L; ++l) {
            const dffd_binding& b = w->binding[l];
            for (uint32_t q = b.row_start[k]; q < b.row_start[k + 1]; ++q, ++e) {
                out->col[e] = first + b.col[q];
                out->weight[e] = b.weight[q];
            }
            first += b.n_controls;
        }
        out->row_start[k + 1] = e;
    }
    uint32_t first = 0;
    for (uint32_t l = 0; l < L; ++l) {
        const dffd_binding& b = w->binding[l];
        memcpy(out->control_rest + 3 * (size_t)first, b.control_rest, sizeof(double) * 3 * (size_t)b.n_controls);
        out->level_controls[l] = b.n_controls;
        out->level_mesh_controls[l] = b.n_mesh_controls;
        first += b.n_controls;
    }
    for (uint32_t l = L; l < DFFD_BINDING_MAX_LEVELS; ++l) out->level_controls[l] = out->level_mesh_controls[l] = 0;
    memcpy(out->rest, b0.rest, sizeof(double) * 3 * (size_t)n);
    if (b0.n_triangles) memcpy(out->triangles, b0.triangles, sizeof(uint32_t) * 3 * (size_t)b0.n_triangles);
    out->n_vertices = n;
    out->n_controls = first;
    out->n_mesh_controls = b0.n_mesh_controls;
    out->n_entries = e;
    out->n_triangles = b0.n_triangles;
    out->flags = b0.flags;
    out->box_scale = b0.box_scale;
    out->n_levels = L;
    return DFFD_OK;
}

dffd_status dffd_levels_merged_displacements(const dffd_levels* lv, double* out, uint32_t n_controls) {
    if (!lv || !out) return DFFD_ERR_INVALID_ARGUMENT;
    DFFD_REQUIRE_INIT(lv);
    if (lv->work->levels_run == 0) return DFFD_ERR_STATE;
    const dffd_levels_work* w = lv->work;
    uint32_t first = 0;
    for (uint32_t l = 0; l < w->levels_run; ++l) first += w->binding[l].n_controls;
    if (n_controls < first) return DFFD_ERR_CAPACITY;
    first = 0;
    for (uint32_t l = 0; l < w->levels_run; ++l) {
        memcpy(out + 3 * (size_t)first, w->displacement[l], sizeof(double) * 3 * (size_t)w->binding[l].n_controls);
        first += w->binding[l].n_controls;
    }
    return DFFD_OK;
}

uint32_t dffd_levels_default(uint32_t model_vertices, uint32_t control_vertices, uint32_t* controls,
                             uint32_t* iterations, uint32_t* refine) {
    controls[0] = control_vertices;
    *refine = DFFD_LEVELS_SUBDIVIDE;
    const uint64_t finer = 4ull * control_vertices;
    // Levels size their matrices for the whole lower triangle of the largest level (its envelope
    // is not known before the level before it is fitted): the default stays within 4096 controls
    // (1.2 GB for those matrices) and gives one level beyond.
    if (finer > model_vertices / 6 || finer + kCorners > 4096) {
        iterations[0] = 3;  // one level: the single fit's iterations
        return 1;
    }
    iterations[0] = 3;
    controls[1] = (uint32_t)finer;
    iterations[1] = 1;
    return 2;
}

double dffd_fit_lambda_default(uint32_t n_observations) {
    const double l = 0.5 * sqrt((double)n_observations / 10000.0);
    return l > 1e-3 ? l : 1e-3;
}

const dffd_binding* dffd_levels_binding(const dffd_levels* lv, uint32_t level) {
    return dffd::init_state(lv) == DFFD_OK && level < lv->work->levels_run ? &lv->work->binding[level] : nullptr;
}

const uint32_t* dffd_levels_control_triangles(const dffd_levels* lv, uint32_t level, uint32_t* n_triangles) {
    if (dffd::init_state(lv) != DFFD_OK || level >= lv->work->levels_run) return nullptr;
    if (n_triangles) *n_triangles = lv->work->n_control_tri[level];
    return lv->work->control_tri[level];
}

const double* dffd_levels_displacements(const dffd_levels* lv, uint32_t level) {
    return dffd::init_state(lv) == DFFD_OK && level < lv->work->levels_run ? lv->work->displacement[level] : nullptr;
}

}  // extern "C"
