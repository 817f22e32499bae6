/* dffd: coarse-to-fine fits, a hierarchy of control meshes (issue "fits clearly better than the
 * paper's"; see the README's "Coarse to fine").
 *
 * A 60-vertex control mesh cannot represent another person's head: its DFFD moves the model
 * only smoothly. A fit by levels starts with a coarse control mesh and goes finer: level 0 is
 * frozen to the model and fitted; level l's control mesh is simplified from the shape that the
 * levels before it fitted (dffd_simplify), frozen to that shape, and fitted to the same data. Each
 * level is an ordinary DFFD fit (dffd_fit_run) with its own binding, so the final position of
 * every model vertex is its rest position plus every level's displacement through that level's
 * Sibson rows,
 *
 *   p'_k = p_k + sum over levels l of sum_i u^l_ki dP^l_i,
 *
 * linear in the displacements: deforming with every level's binding and displacements gives the
 * fit again, and moving one control point of any level edits it.
 *
 * Memory: dffd_levels_size tells the bytes from the limits alone; dffd_levels_init carves the
 * simplifier, a binding per level, the freeze's Sibson workspace and one fit object sized for the
 * largest level; the run allocates nothing. */
#ifndef DFFD_LEVELS_H
#define DFFD_LEVELS_H

#include <stddef.h>
#include <stdint.h>

#include "dffd/arena.h"
#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DFFD_LEVELS_MAX 4

typedef struct dffd_levels_limits {
    uint32_t max_vertices;          /* model vertices */
    uint32_t max_triangles;         /* model triangles */
    uint32_t n_levels;              /* 1 .. DFFD_LEVELS_MAX */
    uint32_t controls[DFFD_LEVELS_MAX]; /* control-mesh vertices of each level (at most; a level
                                           simplified automatically has exactly this many,
                                           4 .. max_vertices - 1) */
    uint32_t max_observations;      /* 3D attractors */
    uint32_t max_observations2d;    /* 2D observations */
    uint32_t max_cameras;
    uint32_t max_landmarks;
    uint32_t max_workers;           /* parallel workers (0 or 1: one) */
    uint32_t max_entries;           /* natural neighbours summed over the vertices, per level
                                       (0: 32 per vertex) */
    uint64_t max_envelope_blocks;   /* as dffd_fit_limits' (0: the whole lower triangle of the
                                       largest level) */
    uint32_t refine;                /* how a level's control mesh comes from the level before:
                                       dffd_levels_refine */
} dffd_levels_limits;

typedef enum dffd_levels_refine {
    /* Simplify the shape fitted so far to controls[l] vertices (dffd_simplify). */
    DFFD_LEVELS_SIMPLIFY = 0,
    /* Subdivide the previous level's fitted control mesh (its control points moved by its fit),
     * each triangle into four at its edges' midpoints: V + E vertices, about four times as many,
     * with no simplification to run. controls[l] must be at least that many (4 V is enough). */
    DFFD_LEVELS_SUBDIVIDE = 1
} dffd_levels_refine;

typedef struct dffd_levels_report {
    uint32_t n_levels;                  /* the levels run (all of them after a success) */
    uint32_t controls[DFFD_LEVELS_MAX]; /* each level's control-mesh vertices */
    double freeze_seconds[DFFD_LEVELS_MAX]; /* each level's refinement and freeze (the fit
                                               options' clock; 0 without one) */
    dffd_fit_report level[DFFD_LEVELS_MAX];
} dffd_levels_report;

struct dffd_levels_work;

typedef struct dffd_levels {
    dffd_levels_limits limits;      /* as given to dffd_levels_init */
    struct dffd_levels_work* work;  /* NULL before a successful dffd_levels_init */
    uint32_t initialised;           /* set by a successful init; a call on an object without it
                                       returns DFFD_ERR_STATE */
} dffd_levels;

/* Exact arena bytes dffd_levels_init carves (buffer aligned to DFFD_ARENA_ALIGN); 0 if the limits
 * are invalid. */
size_t dffd_levels_size(const dffd_levels_limits* limits);
dffd_status dffd_levels_init(dffd_levels* lv, dffd_arena* arena, const dffd_levels_limits* limits);

/* Fits the model (vertices, triangles) to the data level by level. control / control_triangles:
 * level 0's control mesh (the caller's, as dffd_fit takes it), or NULL and 0 for an automatic
 * one of limits.controls[0] vertices; the later levels are simplified from the fitted shape.
 * options: each level's fit (the progress callback's iteration numbers start again at each
 * level); iterations: each level's outer iterations (NULL: options' iterations at every level). freeze: the freezes' options (NULL: the defaults). On
 * success vertices (3 per model vertex) hold the fitted model, and the report each level's fit.
 * Errors: those of dffd_simplify_run, dffd_freeze and dffd_fit_run, and DFFD_ERR_CAPACITY when
 * the caller's control mesh exceeds controls[0] or a level's exceeds its limit. err (may be NULL):
 * the simplification's or the freeze's record (status.h), with report->n_levels the levels
 * finished before the failure. */
dffd_status dffd_levels_run(dffd_levels* lv, const double* model, uint32_t n_vertices, const uint32_t* triangles,
                            uint32_t n_triangles, const double* control, uint32_t n_control,
                            const uint32_t* control_triangles, uint32_t n_control_triangles,
                            const dffd_fit_data* data, const dffd_fit_options* options,
                            const uint32_t* iterations, const dffd_freeze_options* freeze, double* vertices,
                            dffd_levels_report* report, dffd_error* err);

/* The defaults of `dffd fit` (and of the Python module and the one-call fit), chosen by the
 * accuracy suite (bench/bench_suite.cpp, the README's "Accuracy"): two levels, the caller's
 * control mesh of control_vertices and its subdivision (DFFD_LEVELS_SUBDIVIDE: about four times
 * as many control points, bounded by 4 control_vertices), with 3 and then 1 outer iterations; one
 * level of 3 iterations when four times the control mesh would be more than a sixth of the
 * model's vertices or, with the corners, more than 4096 controls (levels size their matrices for
 * the whole lower triangle of the largest level: 1.2 GB at 4096). Fills controls and iterations (DFFD_LEVELS_MAX each) and *refine, and returns
 * the number of levels. With these iterations, `dffd fit` also lets its last level run up to
 * DFFD_LEVELS_MORE_ITERATIONS more while the fit still moves (dffd_fit_options.more_iterations,
 * more_min_drop 0.1, more_min_motion 0.004). */
#define DFFD_LEVELS_MORE_ITERATIONS 5
uint32_t dffd_levels_default(uint32_t model_vertices, uint32_t control_vertices, uint32_t* controls,
                             uint32_t* iterations, uint32_t* refine);

/* The default stiffness for n_observations 3D attractors, the paper's lambda (the data term is a
 * sum over them): 0.5 sqrt(n / 10^4), not below 10^-3 (0.16 at 10^3, 0.5 at 10^4, 1.58 at 10^5).
 * More data earn a softer fit, but less than in proportion (n / 10^4 would keep the balance of
 * data and regulariser, and gain nothing from more points); chosen by the accuracy suite with the
 * default fold guard, which stiffens an iteration whose solve would turn a triangle over. */
double dffd_fit_lambda_default(uint32_t n_observations);

/* After a run: level l's binding (frozen to the shape the levels before it fitted), its control
 * mesh (its vertices are the binding's first n_mesh_controls control points) and its control
 * displacements (3 per control point of the binding, corners 0). NULL before a run or for a
 * level not run. */
const dffd_binding* dffd_levels_binding(const dffd_levels* lv, uint32_t level);
const uint32_t* dffd_levels_control_triangles(const dffd_levels* lv, uint32_t level, uint32_t* n_triangles);
const double* dffd_levels_displacements(const dffd_levels* lv, uint32_t level);

/* The levels' bindings as one (dffd_binding's levels): the limits it needs after a run, and the
 * merge into a binding initialised with at least those limits. Level l's control points follow
 * those of the levels before it; deforming the merged binding with the levels' displacements
 * concatenated (dffd_levels_merged_displacements) gives the fitted model again (to rounding), and
 * it saves as one file (dffd_binding_save). DFFD_ERR_STATE before a run, DFFD_ERR_CAPACITY when
 * out's limits are too small. */
dffd_status dffd_levels_merged_limits(const dffd_levels* lv, dffd_binding_limits* limits);
dffd_status dffd_levels_merge(const dffd_levels* lv, dffd_binding* out);
/* The levels' displacements in the merged binding's order: 3 per control point of it. */
dffd_status dffd_levels_merged_displacements(const dffd_levels* lv, double* out, uint32_t n_controls);

#ifdef __cplusplus
}
#endif

#endif
