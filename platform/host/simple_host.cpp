// The one-call fit (dffd/simple.h): sizes and allocates the core's objects on the heap and runs
// the fit of `dffd fit` (tools/cli/fit.cpp calls this). Compiled like the rest of the platform
// layer: no exceptions, no RTTI; every allocation is checked and reported as DFFD_ERR_CAPACITY.
#include "dffd/simple.h"

#include <cmath>
#include <cstring>
#include <new>

#include "dffd/closest.h"
#include "dffd/platform.h"
#include "dffd/sibson.h"

namespace {

// The finest level of a coarse-to-fine run holds the whole lower triangle of its normal matrix.
constexpr uint32_t kMaxLevelControls = 1024;

// Zero-filled heap memory with an arena over it.
struct Block {
    void* data = nullptr;
    size_t size = 0;
    dffd_arena arena{};
    Block() = default;
    Block(const Block&) = delete;
    Block& operator=(const Block&) = delete;
    ~Block() { dffd_platform_free(data); }
    bool reset(size_t bytes) {
        dffd_platform_free(data);
        data = bytes ? dffd_platform_alloc(bytes) : nullptr;
        size = data ? bytes : 0;
        dffd_arena_init(&arena, data, size);
        return data != nullptr || bytes == 0;
    }
    void clear() { reset(0); }
    double* doubles() { return static_cast<double*>(data); }
};

void set_error(dffd_error* e, dffd_status s, const char* message, uint32_t item = DFFD_ITEM_NONE, uint64_t index = 0) {
    if (!e) return;
    e->status = s;
    e->message = message;
    e->item = item;
    e->item2 = DFFD_ITEM_NONE;
    e->index = item == DFFD_ITEM_NONE ? 0 : index;
    e->index2 = 0;
}

bool finite_report(const dffd_fit_report& r) {
    bool ok = std::isfinite(r.median_final) && std::isfinite(r.rms_final) && std::isfinite(r.cost_final) &&
              std::isfinite(r.mean_final) && std::isfinite(r.max_final) && std::isfinite(r.landmark_rms_final);
    for (uint32_t i = 0; i < r.iterations; ++i) {
        const dffd_fit_iteration& it = r.it[i];
        ok = ok && std::isfinite(it.median_distance) && std::isfinite(it.rms_distance) &&
             std::isfinite(it.cost_before) && std::isfinite(it.cost_after) && std::isfinite(it.mean_weight) &&
             std::isfinite(it.landmark_rms);
    }
    return ok;
}

// The first coordinate that is not finite or beyond the closest-point queries' range, or -1.
int64_t bad_coordinate(const double* xyz, size_t count) {
    for (size_t i = 0; i < count; ++i)
        if (!(std::fabs(xyz[i]) <= DFFD_CLOSEST_MAX_COORD)) return (int64_t)(i / 3);
    return -1;
}

// The levels and iterations of a run, as `dffd fit` plans them: into info (n_levels, controls,
// iterations), filled as far as they go also when the options are refused.
dffd_status plan(uint32_t n, uint32_t m, uint32_t nct, const dffd_simple_options& so, dffd_simple_info& info,
                 dffd_error* err) {
    auto input_error = [&](dffd_status s, const char* message, uint32_t item = DFFD_ITEM_NONE, uint64_t index = 0) {
        info.stage = DFFD_SIMPLE_STAGE_INPUT;
        set_error(err, s, message, item, index);
        return s;
    };
    const uint32_t refine = so.refine;
    if (refine != DFFD_LEVELS_SUBDIVIDE && refine != DFFD_LEVELS_SIMPLIFY)
        return input_error(DFFD_ERR_INVALID_ARGUMENT, "refine must be DFFD_LEVELS_SUBDIVIDE or DFFD_LEVELS_SIMPLIFY",
                           DFFD_ITEM_VALUE, refine);
    uint32_t levels_wanted = so.n_levels;
    if (levels_wanted > DFFD_LEVELS_MAX)
        return input_error(DFFD_ERR_INVALID_ARGUMENT, "n_levels must be 0 (the default) or 1..4", DFFD_ITEM_VALUE,
                           levels_wanted);
    if (so.binding && levels_wanted > 1)
        return input_error(DFFD_ERR_INVALID_ARGUMENT, "a binding is reused with one level (n_levels 0 or 1)");
    if (so.binding) levels_wanted = 1;
    uint32_t controls[DFFD_LEVELS_MAX] = {m, 0, 0, 0}, its[DFFD_LEVELS_MAX] = {3, 3, 3, 3}, default_refine = refine;
    uint32_t L = dffd_levels_default(n, m, controls, its, &default_refine);
    if (nct == 0) L = 1;  // nothing to subdivide or to regularise finer levels with
    if (levels_wanted) {
        L = levels_wanted;
        its[0] = L == 1 ? 3 : 2;
        for (uint32_t k = 1; k < L; ++k) its[k] = 1;
    }
    info.n_levels = L;
    for (uint32_t k = 1; k < L; ++k) controls[k] = 4 * controls[k - 1];
    for (uint32_t k = 0; k < L; ++k) info.controls[k] = controls[k];
    for (uint32_t k = 0; k < L; ++k) info.iterations[k] = its[k];
    for (uint32_t k = 1; k < L; ++k)
        if (controls[k] > kMaxLevelControls || (refine == DFFD_LEVELS_SIMPLIFY && controls[k] >= n))
            return input_error(DFFD_ERR_INVALID_ARGUMENT,
                               "too many levels: a level would have more than 1024 control points (or not fewer "
                               "than the model's vertices)",
                               DFFD_ITEM_VALUE, k + 1);
    if (so.n_iterations) {
        if (so.n_iterations != 1 && so.n_iterations != L)
            return input_error(DFFD_ERR_INVALID_ARGUMENT,
                               "n_iterations must be 0, 1 or the number of levels (one per level)", DFFD_ITEM_VALUE,
                               so.n_iterations);
        for (uint32_t k = 0; k < L; ++k) its[k] = so.iterations[so.n_iterations == 1 ? 0 : k];
        for (uint32_t k = 0; k < L; ++k) info.iterations[k] = its[k];
    }
    for (uint32_t k = 0; k < L; ++k)
        if (its[k] > DFFD_FIT_MAX_ITERATIONS)
            return input_error(DFFD_ERR_INVALID_ARGUMENT, "iterations must be at most DFFD_FIT_MAX_ITERATIONS (64)",
                               DFFD_ITEM_VALUE, its[k]);
    for (uint32_t k = 0; k < L; ++k) info.iterations[k] = its[k];
    if (L > 1 && nct == 0)
        return input_error(DFFD_ERR_INVALID_ARGUMENT,
                           "the control mesh has no triangles to refine: coarse to fine needs one level");

    return DFFD_OK;
}

}  // namespace

struct dffd_simple {
    Block bmem, fmem, lmem, mmem, vertices, disp;
    dffd_binding single{}, merged{};
    const dffd_binding* binding = nullptr;
    uint32_t n_vertices = 0, n_controls = 0;
    bool ok = false;
    dffd_levels_report report{};
    dffd_simple_info info{};
};

extern "C" {

const char* dffd_simple_stage_str(uint32_t stage) {
    switch (stage) {
        case DFFD_SIMPLE_STAGE_NONE: return "none";
        case DFFD_SIMPLE_STAGE_INPUT: return "input";
        case DFFD_SIMPLE_STAGE_MEMORY: return "memory";
        case DFFD_SIMPLE_STAGE_FREEZE: return "freeze";
        case DFFD_SIMPLE_STAGE_ENVELOPE: return "envelope";
        case DFFD_SIMPLE_STAGE_FIT: return "fit";
        case DFFD_SIMPLE_STAGE_LEVELS: return "levels";
        case DFFD_SIMPLE_STAGE_MERGE: return "merge";
        case DFFD_SIMPLE_STAGE_REPORT: return "report";
    }
    return "unknown";
}

void dffd_simple_options_default(dffd_simple_options* o) {
    if (!o) return;
    std::memset(o, 0, sizeof *o);
    dffd_fit_options_default(&o->fit);
    o->lambda_auto = 1;
    o->refine = DFFD_LEVELS_SUBDIVIDE;
    o->fit.more_iterations = DFFD_LEVELS_MORE_ITERATIONS;
}

dffd_simple* dffd_simple_create(void) {
    void* p = dffd_platform_alloc(sizeof(dffd_simple));
    return p ? new (p) dffd_simple() : nullptr;
}

void dffd_simple_destroy(dffd_simple* h) {
    if (!h) return;
    h->~dffd_simple();
    dffd_platform_free(h);
}

const double* dffd_simple_vertices(const dffd_simple* h, uint32_t* n_vertices) {
    const bool ok = h && h->ok;
    if (n_vertices) *n_vertices = ok ? h->n_vertices : 0;
    return ok ? static_cast<const double*>(h->vertices.data) : nullptr;
}

const dffd_binding* dffd_simple_binding(const dffd_simple* h) { return h && h->ok ? h->binding : nullptr; }

const double* dffd_simple_displacements(const dffd_simple* h, uint32_t* n_controls) {
    const bool ok = h && h->ok;
    if (n_controls) *n_controls = ok ? h->n_controls : 0;
    return ok ? static_cast<const double*>(h->disp.data) : nullptr;
}

const dffd_levels_report* dffd_simple_report(const dffd_simple* h) { return h ? &h->report : nullptr; }

const dffd_simple_info* dffd_simple_get_info(const dffd_simple* h) { return h ? &h->info : nullptr; }

dffd_status dffd_simple_run(dffd_simple* h, const double* model, uint32_t n, const uint32_t* triangles, uint32_t nt,
                            const double* control, uint32_t m, const uint32_t* control_triangles, uint32_t nct,
                            const dffd_fit_data* data, const dffd_simple_options* options, dffd_error* err) {
    dffd_error scratch_err;
    if (!err) err = &scratch_err;
    set_error(err, DFFD_OK, "ok");
    if (!h) {
        set_error(err, DFFD_ERR_INVALID_ARGUMENT, "no handle (dffd_simple_create)");
        return DFFD_ERR_INVALID_ARGUMENT;
    }
    h->ok = false;
    h->binding = nullptr;
    h->n_vertices = h->n_controls = 0;
    std::memset(&h->report, 0, sizeof h->report);
    std::memset(&h->info, 0, sizeof h->info);
    dffd_simple_info& info = h->info;
    set_error(&info.core_error, DFFD_OK, "ok");
    dffd_simple_options defaults;
    dffd_simple_options_default(&defaults);
    const dffd_simple_options& so = options ? *options : defaults;
    auto input_error = [&](dffd_status s, const char* message, uint32_t item = DFFD_ITEM_NONE, uint64_t index = 0) {
        info.stage = DFFD_SIMPLE_STAGE_INPUT;
        set_error(err, s, message, item, index);
        return s;
    };

    // ---- the arguments ----------------------------------------------------------------------
    if (!data) return input_error(DFFD_ERR_INVALID_ARGUMENT, "no observations (data is NULL)");
    if (!model || n == 0) return input_error(DFFD_ERR_INVALID_ARGUMENT, "the model has no vertices");
    if (nt && !triangles) return input_error(DFFD_ERR_INVALID_ARGUMENT, "the model's triangles are NULL");
    if (!control || m == 0) return input_error(DFFD_ERR_INVALID_ARGUMENT, "the control mesh has no vertices");
    if (nct && !control_triangles) return input_error(DFFD_ERR_INVALID_ARGUMENT, "the control triangles are NULL");
    if (data->n_points && !data->points) return input_error(DFFD_ERR_INVALID_ARGUMENT, "the points are NULL");
    if (data->n_points == 0 && data->n_obs2d == 0)
        return input_error(DFFD_ERR_INVALID_ARGUMENT, "no observations: a fit needs 3D points or 2D observations");
    if ((uint64_t)m + 8 > DFFD_FIT_MAX_CONTROLS)
        return input_error(DFFD_ERR_CAPACITY,
                           "too many control points: the fit takes at most DFFD_FIT_MAX_CONTROLS (2^20), the 8 "
                           "corners included",
                           DFFD_ITEM_COUNT, m);
    if (n >= (1u << 30)) return input_error(DFFD_ERR_CAPACITY, "too many model vertices (at most 2^30)", DFFD_ITEM_COUNT, n);
    if (data->n_points >= (1u << 30))
        return input_error(DFFD_ERR_CAPACITY, "too many points (at most 2^30)", DFFD_ITEM_COUNT, data->n_points);
    int64_t bad = bad_coordinate(model, 3 * (size_t)n);
    if (bad >= 0)
        return input_error(DFFD_ERR_INVALID_ARGUMENT,
                           "a model vertex has a coordinate that is not finite or beyond 1e64 in magnitude",
                           DFFD_ITEM_VERTEX, (uint64_t)bad);
    if ((bad = bad_coordinate(control, 3 * (size_t)m)) >= 0)
        return input_error(DFFD_ERR_INVALID_ARGUMENT,
                           "a control point has a coordinate that is not finite or beyond 1e64 in magnitude",
                           DFFD_ITEM_POINT, (uint64_t)bad);
    if (data->n_points && (bad = bad_coordinate(data->points, 3 * (size_t)data->n_points)) >= 0)
        return input_error(DFFD_ERR_INVALID_ARGUMENT,
                           "an observed point has a coordinate that is not finite or beyond 1e64 in magnitude",
                           DFFD_ITEM_POINT, (uint64_t)bad);
    {
        // The fit measures everything against the model's size.
        bool same = true;
        for (uint32_t i = 1; i < n && same; ++i)
            same = model[3 * (size_t)i] == model[0] && model[3 * (size_t)i + 1] == model[1] &&
                   model[3 * (size_t)i + 2] == model[2];
        if (same) return input_error(DFFD_ERR_DEGENERATE, "every model vertex is at the same place (no size)");
    }

    {
        const dffd_status ps = plan(n, m, nct, so, info, err);
        if (ps != DFFD_OK) return ps;
    }
    const uint32_t L = info.n_levels, refine = so.refine;
    uint32_t controls[DFFD_LEVELS_MAX], its[DFFD_LEVELS_MAX];
    for (uint32_t k = 0; k < DFFD_LEVELS_MAX; ++k) {
        controls[k] = info.controls[k];
        its[k] = info.iterations[k];
    }

    dffd_fit_options opt = so.fit;
    if (so.n_iterations) opt.more_iterations = 0;  // iterations asked for: exactly those
    if (so.lambda_auto) opt.lambda = dffd_fit_lambda_default(data->n_points);
    if (!(opt.lambda >= 0) || !std::isfinite(opt.lambda))
        return input_error(DFFD_ERR_INVALID_ARGUMENT, "lambda must be a finite number >= 0");
    info.lambda = opt.lambda;

    // ---- workers --------------------------------------------------------------------------
    uint32_t threads = so.threads ? so.threads : dffd_platform_cpus();
    if (so.fit.parallel) threads = so.fit.parallel->workers ? so.fit.parallel->workers : 1;
    struct PoolGuard {
        dffd_platform_pool* p = nullptr;
        ~PoolGuard() { dffd_platform_pool_destroy(p); }
    } pool;
    dffd_parallel par{};
    if (!so.fit.parallel) {
        if (threads > 1) pool.p = dffd_platform_pool_create(threads);
        par = dffd_platform_pool_parallel(pool.p);
        opt.parallel = pool.p ? &par : nullptr;
        info.workers = pool.p ? par.workers : 1u;
    } else {
        info.workers = threads;
    }

    auto hook = [&](uint32_t stage, int after) {
        if (so.hook) so.hook(so.hook_user, stage, after);
    };
    auto memory_error = [&]() {
        info.stage = DFFD_SIMPLE_STAGE_MEMORY;
        set_error(err, DFFD_ERR_CAPACITY, "cannot allocate the fit's memory");
        return DFFD_ERR_CAPACITY;
    };
    if (!h->vertices.reset(sizeof(double) * 3 * (size_t)n)) return memory_error();
    double* fitted = h->vertices.doubles();
    dffd_status s = DFFD_OK;
    dffd_error e;
    set_error(&e, DFFD_OK, "ok");
    uint32_t stage = DFFD_SIMPLE_STAGE_NONE;
    h->mmem.clear();
    if (L == 1) {
        // ---- one level: a frozen or given binding, its exact envelope ----------------------
        h->lmem.clear();
        const dffd_binding* b = so.binding;
        if (b) {
            h->bmem.clear();
            if (!b->initialised || b->n_levels > 1)
                return input_error(DFFD_ERR_INVALID_ARGUMENT, "the binding is not a one-level frozen binding");
            if (b->n_vertices != n || b->n_mesh_controls != m ||
                std::memcmp(b->rest, model, sizeof(double) * 3 * (size_t)n) != 0)
                return input_error(DFFD_ERR_INVALID_ARGUMENT, "the binding was frozen for another model or control mesh");
            if (b->n_triangles != nt || (nt && std::memcmp(b->triangles, triangles, sizeof(uint32_t) * 3 * (size_t)nt) != 0))
                return input_error(DFFD_ERR_INVALID_ARGUMENT, "the binding's triangles differ from the model's");
        } else {
            dffd_binding_limits bl{n, m + 8, 0, nt};
            dffd_sibson_limits sl;
            dffd_freeze_sibson_limits(&sl, &bl);
            bl.max_entries = n * sl.max_neighbors;
            const size_t bytes = dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN;
            if (!h->bmem.reset(bytes)) return memory_error();
            std::memset(&h->single, 0, sizeof h->single);
            dffd_sibson sib;
            s = dffd_binding_init(&h->single, &h->bmem.arena, &bl);
            if (s == DFFD_OK) s = dffd_sibson_init(&sib, &h->bmem.arena, &sl);
            if (s != DFFD_OK) {
                info.stage = DFFD_SIMPLE_STAGE_MEMORY;
                set_error(err, s, "the freeze's objects could not be initialised");
                return s;
            }
            const double t0 = dffd_platform_seconds();
            hook(DFFD_SIMPLE_STAGE_FREEZE, 0);
            s = dffd_freeze(&h->single, &sib, model, n, triangles, nt, control, m, nullptr, &e);
            hook(DFFD_SIMPLE_STAGE_FREEZE, 1);
            info.freeze_seconds = dffd_platform_seconds() - t0;
            if (s != DFFD_OK) {
                info.stage = DFFD_SIMPLE_STAGE_FREEZE;
                info.core_error = e;
                if (s == DFFD_ERR_DEGENERATE)
                    set_error(err, s, "every vertex and control point is at the same place");
                else if (s == DFFD_ERR_NUMERIC)
                    set_error(err, s, "the Sibson coordinates are not finite (coordinates too large or too small in "
                                      "magnitude?)");
                else
                    *err = e;
                return s;
            }
            b = &h->single;
        }
        uint64_t blocks = 0;
        {
            Block scratch;
            if (!scratch.reset(dffd_fit_envelope_scratch(b->n_mesh_controls))) return memory_error();
            s = dffd_fit_envelope_blocks(b, control_triangles, nct, scratch.data, scratch.size, &blocks);
            if (s != DFFD_OK) {
                info.stage = DFFD_SIMPLE_STAGE_ENVELOPE;
                set_error(err, s, s == DFFD_ERR_INVALID_ARGUMENT ? "a control triangle is invalid (index out of range?)"
                                                                 : dffd_status_str(s));
                return s;
            }
        }
        dffd_fit_limits fl{n, nt, b->n_controls, nct, data->n_points, data->n_obs2d, data->n_cameras,
                           threads, blocks, data->n_landmarks};
        const size_t fbytes = dffd_fit_size(&fl);
        if (!fbytes || !h->fmem.reset(fbytes)) return memory_error();
        dffd_fit fit;
        s = dffd_fit_init(&fit, &h->fmem.arena, &fl);
        if (s != DFFD_OK) {
            info.stage = DFFD_SIMPLE_STAGE_MEMORY;
            set_error(err, s, "the fit's object could not be initialised");
            return s;
        }
        if (!h->disp.reset(sizeof(double) * 3 * (size_t)b->n_controls)) return memory_error();
        opt.iterations = its[0];
        const double t0 = dffd_platform_seconds();
        hook(DFFD_SIMPLE_STAGE_FIT, 0);
        s = dffd_fit_run(&fit, b, control_triangles, nct, data, &opt, h->disp.doubles(), fitted, &h->report.level[0]);
        hook(DFFD_SIMPLE_STAGE_FIT, 1);
        info.fit_seconds = dffd_platform_seconds() - t0;
        h->report.n_levels = 1;
        h->report.controls[0] = m;
        info.arena_bytes = h->fmem.arena.high_water;
        h->binding = b;
        h->n_controls = b->n_controls;
        stage = DFFD_SIMPLE_STAGE_FIT;
    } else {
        // ---- levels -------------------------------------------------------------------------
        h->bmem.clear();
        h->fmem.clear();
        dffd_levels_limits ll{};
        ll.max_vertices = n;
        ll.max_triangles = nt;
        ll.n_levels = L;
        for (uint32_t k = 0; k < L; ++k) ll.controls[k] = controls[k];
        ll.max_observations = data->n_points;
        ll.max_observations2d = data->n_obs2d;
        ll.max_cameras = data->n_cameras;
        ll.max_landmarks = data->n_landmarks;
        ll.max_workers = threads;
        ll.refine = refine;
        const size_t bytes = dffd_levels_size(&ll);
        if (!bytes) return input_error(DFFD_ERR_CAPACITY, "levels: the limits are out of range");
        if (!h->lmem.reset(bytes)) return memory_error();
        dffd_levels lv;
        s = dffd_levels_init(&lv, &h->lmem.arena, &ll);
        if (s != DFFD_OK) {
            info.stage = DFFD_SIMPLE_STAGE_MEMORY;
            set_error(err, s, "the levels' objects could not be initialised");
            return s;
        }
        const double t0 = dffd_platform_seconds();
        hook(DFFD_SIMPLE_STAGE_LEVELS, 0);
        s = dffd_levels_run(&lv, model, n, triangles, nt, control, m, control_triangles, nct, data, &opt, its, nullptr,
                            fitted, &h->report, &e);
        hook(DFFD_SIMPLE_STAGE_LEVELS, 1);
        info.fit_seconds = dffd_platform_seconds() - t0;
        for (uint32_t k = 0; k < h->report.n_levels; ++k) info.freeze_seconds += h->report.freeze_seconds[k];
        info.arena_bytes = h->lmem.arena.high_water;
        stage = DFFD_SIMPLE_STAGE_LEVELS;
        if (s == DFFD_OK) {
            // The levels' bindings as one, and their displacements in its order.
            dffd_binding_limits mbl;
            s = dffd_levels_merged_limits(&lv, &mbl);
            if (s == DFFD_OK && !h->mmem.reset(dffd_binding_size(&mbl) + DFFD_ARENA_ALIGN)) return memory_error();
            std::memset(&h->merged, 0, sizeof h->merged);
            if (s == DFFD_OK) s = dffd_binding_init(&h->merged, &h->mmem.arena, &mbl);
            if (s == DFFD_OK) s = dffd_levels_merge(&lv, &h->merged);
            if (s == DFFD_OK && !h->disp.reset(sizeof(double) * 3 * (size_t)h->merged.n_controls)) return memory_error();
            if (s == DFFD_OK) s = dffd_levels_merged_displacements(&lv, h->disp.doubles(), h->merged.n_controls);
            if (s != DFFD_OK) {
                info.stage = DFFD_SIMPLE_STAGE_MERGE;
                set_error(err, s, "merging the levels' bindings failed");
                return s;
            }
            h->binding = &h->merged;
            h->n_controls = h->merged.n_controls;
        } else if (h->report.n_levels < L && e.status != DFFD_OK && e.status == s) {
            // A level's simplification or freeze: the core's record says what.
            info.stage = stage;
            info.core_error = e;
            *err = e;
            return s;
        }
    }
    if (s != DFFD_OK) {
        info.stage = stage;
        info.core_error = e;
        const dffd_fit_report& last = h->report.level[h->report.n_levels ? h->report.n_levels - 1 : 0];
        if (s == DFFD_ERR_DEGENERATE && nct && last.degenerate_control_facets >= nct)
            set_error(err, s, "every control triangle has zero area (repeated or collinear vertices): no regulariser");
        else if (s == DFFD_ERR_DEGENERATE)
            set_error(err, s, "a camera has the model's centre behind it or cannot see the model");
        else if (s == DFFD_ERR_NUMERIC)
            set_error(err, s, "numeric failure: the normal equations could not be solved or the fitted model is not "
                              "finite (try a larger lambda)");
        else if (s == DFFD_ERR_INVALID_ARGUMENT)
            set_error(err, s, "invalid observations or options (an index out of range, a NaN, a negative weight?)");
        else
            set_error(err, s, dffd_status_str(s));
        return s;
    }
    // The report's figures must be finite: a fit whose own figures are not has failed.
    for (uint32_t k = 0; k < h->report.n_levels; ++k)
        if (!finite_report(h->report.level[k])) {
            info.stage = DFFD_SIMPLE_STAGE_REPORT;
            set_error(err, DFFD_ERR_NUMERIC, "numeric failure: a distance or cost is not finite");
            return DFFD_ERR_NUMERIC;
        }
    h->n_vertices = n;
    h->ok = true;
    return DFFD_OK;
}

dffd_status dffd_simple_plan(uint32_t n_vertices, uint32_t n_control, uint32_t n_control_triangles,
                             const dffd_simple_options* options, dffd_simple_info* out, dffd_error* err) {
    dffd_simple_options defaults;
    dffd_simple_options_default(&defaults);
    dffd_simple_info info;
    std::memset(&info, 0, sizeof info);
    set_error(err, DFFD_OK, "ok");
    const dffd_status s = plan(n_vertices, n_control, n_control_triangles, options ? *options : defaults, info, err);
    if (out) *out = info;
    return s;
}

dffd_status dffd_fit_simple(const double* model, uint32_t n_vertices, const uint32_t* triangles, uint32_t n_triangles,
                            const double* control, uint32_t n_control, const uint32_t* control_triangles,
                            uint32_t n_control_triangles, const dffd_fit_data* data,
                            const dffd_simple_options* options, double* vertices, dffd_error* err) {
    if (!vertices) {
        set_error(err, DFFD_ERR_INVALID_ARGUMENT, "no output array for the vertices");
        return DFFD_ERR_INVALID_ARGUMENT;
    }
    dffd_simple* h = dffd_simple_create();
    if (!h) {
        set_error(err, DFFD_ERR_CAPACITY, "cannot allocate the fit's memory");
        return DFFD_ERR_CAPACITY;
    }
    const dffd_status s = dffd_simple_run(h, model, n_vertices, triangles, n_triangles, control, n_control,
                                          control_triangles, n_control_triangles, data, options, err);
    if (s == DFFD_OK) std::memcpy(vertices, h->vertices.data, sizeof(double) * 3 * (size_t)n_vertices);
    dffd_simple_destroy(h);
    return s;
}

}  // extern "C"
