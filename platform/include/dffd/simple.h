/* dffd host layer: the fit in one call, for desktop programs.
 *
 * The core's fit (dffd/fit.h, dffd/levels.h) takes limits, sizes, an arena, init, freeze, the
 * envelope and the run: right for a device, heavy for a desktop program. This layer does all of
 * that for the caller on the heap (the core stays allocation-free: the memory is sized and
 * allocated here, before the core's runs) and runs exactly the fit of `dffd fit` with the same
 * options: the command-line tool's fit is this function, so the tool, this layer and the Python
 * module give the same bits for the same inputs and options.
 *
 *   dffd_simple_options o;
 *   dffd_simple_options_default(&o);          (the CLI's defaults: robust kernel, lambda auto,
 *                                              levels by dffd_levels_default, one worker per CPU)
 *   dffd_fit_data d;
 *   dffd_fit_data_default(&d);
 *   d.points = scan; d.n_points = n_scan;
 *   dffd_error e;
 *   dffd_status s = dffd_fit_simple(model, n, tri, nt, control, m, ctri, mt, &d, &o, fitted, &e);
 *
 * For the binding, the displacements and the report of a fit, use a handle (dffd_simple_create,
 * dffd_simple_run and the accessors), or the C++ class dffd::Fitter (dffd/fitter.hpp).
 *
 * Host only (platform/host/simple_host.cpp, part of dffd::platform, which then needs dffd::core).
 */
#ifndef DFFD_SIMPLE_H
#define DFFD_SIMPLE_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/levels.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Where a run stopped (dffd_simple_stage): what its status refers to. */
typedef enum dffd_simple_stage {
    DFFD_SIMPLE_STAGE_NONE = 0,     /* no run yet, or a success */
    DFFD_SIMPLE_STAGE_INPUT = 1,    /* the arguments (sizes, coordinates, options) */
    DFFD_SIMPLE_STAGE_MEMORY = 2,   /* the heap refused the fit's memory (DFFD_ERR_CAPACITY) */
    DFFD_SIMPLE_STAGE_FREEZE = 3,   /* one level: the freeze of the control points to the model */
    DFFD_SIMPLE_STAGE_ENVELOPE = 4, /* one level: the normal matrices' envelope */
    DFFD_SIMPLE_STAGE_FIT = 5,      /* one level: dffd_fit_run */
    DFFD_SIMPLE_STAGE_LEVELS = 6,   /* levels: dffd_levels_run */
    DFFD_SIMPLE_STAGE_MERGE = 7,    /* levels: merging the levels' bindings */
    DFFD_SIMPLE_STAGE_REPORT = 8    /* a figure of the fit's report is not finite */
} dffd_simple_stage;

/* Called just before (after = 0) and just after (after = 1) each of the core's allocation-free
 * calls of a run (the freeze, the fit, the levels' run), with its stage: for heap accounting
 * or for timing. */
typedef void (*dffd_simple_hook_fn)(void* user, uint32_t stage, int after);

typedef struct dffd_simple_options {
    /* Every level's fit options (dffd_fit_options_default, the robust kernel, but
     * more_iterations DFFD_LEVELS_MORE_ITERATIONS). Their lambda is used only when lambda_auto
     * is 0; their iterations never (see below), their more_iterations only with the default
     * iterations (n_iterations 0), at the last level. parallel: the
     * caller's workers, or NULL for a pool of `threads` made by the run. */
    dffd_fit_options fit;
    int lambda_auto;        /* nonzero (default): lambda = dffd_fit_lambda_default(n_points) */
    uint32_t n_levels;      /* 0 (default): dffd_levels_default (two levels, or one for a dense
                               control mesh; one when the control mesh has no triangles);
                               1..DFFD_LEVELS_MAX: that many, each level's control mesh about
                               four times the one before (at most 1024 control points) */
    uint32_t refine;        /* dffd_levels_refine: DFFD_LEVELS_SUBDIVIDE (default) or _SIMPLIFY */
    uint32_t n_iterations;  /* 0 (default): 2 then 1 per level with levels, 3 with one level;
                               1: iterations[0] at every level; else one per level (n_levels) */
    uint32_t iterations[DFFD_LEVELS_MAX];
    uint32_t threads;       /* workers when fit.parallel is NULL: 0 (default) one per CPU */
    /* Optional: a binding frozen for this model and control mesh (dffd_freeze, or loaded), to
     * reuse instead of freezing (one level: n_levels must be 0 or 1). Not copied: it must live
     * through the run; the handle's binding is then this one. */
    const dffd_binding* binding;
    dffd_simple_hook_fn hook; /* optional (NULL) */
    void* hook_user;
} dffd_simple_options;

/* The defaults above: those of `dffd fit` without options. */
void dffd_simple_options_default(dffd_simple_options* o);

/* The fit in one call. model: n_vertices x 3 doubles; triangles: n_triangles x 3 0-based
 * indices (n_triangles may be 0 only for a point set); control: the control mesh's n_control
 * vertices (x 3) and its triangles (which carry the stiffness regulariser; NULL and 0 for none,
 * then one level). data: the observations (dffd/fit.h). options: NULL for the defaults.
 * vertices: 3 x n_vertices doubles, the fitted model on success (untouched on failure). err
 * (may be NULL): the status and a static message naming the problem (dffd/status.h). */
dffd_status dffd_fit_simple(const double* model, uint32_t n_vertices, const uint32_t* triangles,
                            uint32_t n_triangles, const double* control, uint32_t n_control,
                            const uint32_t* control_triangles, uint32_t n_control_triangles,
                            const dffd_fit_data* data, const dffd_simple_options* options,
                            double* vertices, dffd_error* err);

/* A handle: the memory of a fit and its results, kept until the next run or destroy. */
typedef struct dffd_simple dffd_simple;
dffd_simple* dffd_simple_create(void); /* NULL when out of memory */
void dffd_simple_destroy(dffd_simple* h); /* NULL is fine */

/* As dffd_fit_simple, the results kept in the handle. */
dffd_status dffd_simple_run(dffd_simple* h, const double* model, uint32_t n_vertices,
                            const uint32_t* triangles, uint32_t n_triangles, const double* control,
                            uint32_t n_control, const uint32_t* control_triangles,
                            uint32_t n_control_triangles, const dffd_fit_data* data,
                            const dffd_simple_options* options, dffd_error* err);

/* After a successful run (NULL or 0 otherwise): */
const double* dffd_simple_vertices(const dffd_simple* h, uint32_t* n_vertices); /* 3 each */
/* The binding the fit used: one level's, or the levels' merged (dffd_levels_merge), which
 * deforms the model with the displacements below into the fitted vertices (to rounding) and
 * saves with dffd_binding_save. */
const dffd_binding* dffd_simple_binding(const dffd_simple* h);
/* 3 per control point of that binding (the corners' 0). */
const double* dffd_simple_displacements(const dffd_simple* h, uint32_t* n_controls);
/* Each level's report (one level: level[0]). Also after a failure: the levels finished. */
const dffd_levels_report* dffd_simple_report(const dffd_simple* h);

/* What the last run used and measured. */
typedef struct dffd_simple_info {
    uint32_t stage;        /* dffd_simple_stage where it failed (NONE after a success) */
    dffd_error core_error; /* the core's record of a freeze or levels failure (status.h) */
    uint32_t n_levels;     /* levels planned */
    uint32_t controls[DFFD_LEVELS_MAX];   /* control-mesh vertices planned per level */
    uint32_t iterations[DFFD_LEVELS_MAX]; /* outer iterations per level, as planned (the last level
                                             may run up to fit.more_iterations more: the report
                                             has the count run) */
    double lambda;         /* the lambda used (auto resolved) */
    uint32_t workers;      /* workers the fit had (1: the calling thread) */
    double freeze_seconds; /* the freezes (levels: each level's refinement and freeze) */
    double fit_seconds;    /* the core's fit run (levels: the whole run) */
    size_t arena_bytes;    /* the fit's arena high-water mark */
} dffd_simple_info;
const dffd_simple_info* dffd_simple_get_info(const dffd_simple* h);

/* The levels and iterations a run with these options would have (into plan's n_levels,
 * controls and iterations; the rest zero), without running it: DFFD_OK, or the problem with the
 * options (plan filled as far as it goes). */
dffd_status dffd_simple_plan(uint32_t n_vertices, uint32_t n_control, uint32_t n_control_triangles,
                             const dffd_simple_options* options, dffd_simple_info* plan, dffd_error* err);

/* Name of a stage ("input", "memory", "freeze", ...). Never NULL. */
const char* dffd_simple_stage_str(uint32_t stage);

#ifdef __cplusplus
}
#endif

#endif
